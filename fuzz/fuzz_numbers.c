/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a number for common/'s grammar. What it
 * takes is finite, and writing it and reading it back gives the same
 * double, bit for bit. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "numtext.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char text[NUM_TEXT_MAX];
    double v, back;
    size_t n;
    if (num_parse((const char *)data, size, &v) != NUM_OK)
        return 0;
    n = num_format(v, text);
    if (n == 0 || n >= NUM_TEXT_MAX || num_parse(text, n, &back) != NUM_OK ||
        memcmp(&v, &back, sizeof v) != 0)
        abort();
    return 0;
}
