/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a sample file, through common/'s streaming
 * reader (the one fit, apply and the file: back-end read with). It ends in
 * an end or an error with a message naming the file; every row it hands out
 * has its bx, by, bz, and every value within what a sample file holds. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "samples.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    FILE *fp;
    sample_reader r;
    sample_item item;
    unsigned long rows = 0;
    if (size == 0)
        return 0;
    fp = fmemopen((void *)data, size, "rb");
    if (fp == NULL)
        return 0;
    if (sample_reader_init(&r, fp, "fuzz.csv") < 0)
        abort();
    for (;;) {
        sample_kind kind = sample_reader_next(&r, &item);
        int k;
        if (kind == SAMPLE_ERROR) {
            if (strncmp(r.message, "fuzz.csv", 8) != 0)
                abort();
            break;
        }
        if (kind == SAMPLE_END)
            break;
        if (kind != SAMPLE_ROW)
            continue;
        rows++;
        for (k = 0; k < COL_KNOWN; k++) {
            int present = r.column[k] >= 0;
            if (present ? !sample_value_ok(k, item.value[k]) : !isnan(item.value[k]))
                abort();
        }
        if (r.column[COL_BX] < 0 || r.column[COL_BY] < 0 || r.column[COL_BZ] < 0)
            abort();
    }
    if (rows != r.rows)
        abort();
    sample_reader_free(&r);
    fclose(fp);
    return 0;
}
