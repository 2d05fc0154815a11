/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a number for common/'s grammar. The fast
 * path (fast_float) and the strict scan agree on every input; what they
 * take is finite and the C library's strtod reads it as the same double;
 * writing it (Dragonbox) and reading it back gives the same double, bit for
 * bit, and one significant digit fewer would not. */
#include <stdint.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "numtext.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* From the first non-zero digit to the last ("1500" has two). */
static size_t significant_digits(const char *text)
{
    size_t position = 0, first = 0, last = 0;
    for (; *text != '\0' && *text != 'e'; text++) {
        if (*text < '0' || *text > '9')
            continue;
        position++;
        if (*text != '0') {
            if (first == 0)
                first = position;
            last = position;
        }
    }
    return first == 0 ? 0 : last - first + 1;
}

/* A time column's text: a time is finite, within the years 0000-9999, and
 * with "Z" after it a zone-less time (hh:mm at least) is the same instant,
 * zoned. */
static void check_time(const char *text, size_t size)
{
    double t, again;
    int zoned, zoned_again;
    char *with_zone;
    if (num_parse_time(text, size, &t, &zoned) != 0)
        return;
    if (!isfinite(t) || t < -62167219200.0 - 86400.0 || t > 253402300800.0 + 86400.0 ||
        (zoned != 0 && zoned != 1))
        abort();
    if (zoned || memchr(text, ':', size) == NULL) /* a date alone takes no zone */
        return;
    with_zone = malloc(size + 1);
    if (with_zone == NULL)
        abort();
    memcpy(with_zone, text, size);
    while (size > 0 && (with_zone[size - 1] == ' ' || with_zone[size - 1] == '\t'))
        size--;
    with_zone[size] = 'Z';
    if (num_parse_time(with_zone, size + 1, &again, &zoned_again) != 0 || again != t ||
        zoned_again != 1)
        abort();
    free(with_zone);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char text[NUM_TEXT_MAX], shorter[64], *copy;
    double v, scanned, back, reference;
    size_t n, digits;
    num_status status = num_parse((const char *)data, size, &v);
    check_time((const char *)data, size);
    if (num_parse_scan((const char *)data, size, &scanned) != status)
        abort();
    if (status != NUM_OK)
        return 0;
    if (memcmp(&v, &scanned, sizeof v) != 0)
        abort();
    /* strtod, on the text without the blanks the grammar allows around it
     * (the fuzzer runs in the C locale) */
    copy = malloc(size + 1);
    if (copy == NULL)
        abort();
    memcpy(copy, data, size);
    copy[size] = '\0';
    reference = strtod(copy, NULL);
    free(copy);
    if (memcmp(&v, &reference, sizeof v) != 0)
        abort();
    n = num_format(v, text);
    if (n == 0 || n > NUM_TEXT_LONGEST || strlen(text) != n ||
        num_parse(text, n, &back) != NUM_OK || memcmp(&v, &back, sizeof v) != 0)
        abort();
    digits = significant_digits(text);
    if (digits > 17)
        abort();
    if (digits > 1) {
        snprintf(shorter, sizeof shorter, "%.*e", (int)digits - 2, v);
        if (strtod(shorter, NULL) == v)
            abort();
    }
    return 0;
}
