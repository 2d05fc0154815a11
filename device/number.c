/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "number.h"

#include <locale.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NUMBER_MAX 64

/* Past the decimal digits at text[*i]; how many there were. */
static size_t skip_digits(const char *text, size_t *i)
{
    size_t start = *i;
    while (text[*i] >= '0' && text[*i] <= '9')
        (*i)++;
    return *i - start;
}

int number_parse(const char *text, size_t len, double *out)
{
    char buffer[NUMBER_MAX + 1];
    size_t i = 0, end = len, digits;
    locale_t c_locale, previous;
    double value;
    char *stop;
    while (i < end && (text[i] == ' ' || text[i] == '\t'))
        i++;
    while (end > i && (text[end - 1] == ' ' || text[end - 1] == '\t' || text[end - 1] == '\r'))
        end--;
    if (end - i == 0 || end - i > NUMBER_MAX)
        return -1;
    memcpy(buffer, text + i, end - i);
    buffer[end - i] = '\0';
    /* The grammar, checked before strtod sees it (strtod takes hex, inf, nan). */
    i = 0;
    if (buffer[i] == '+' || buffer[i] == '-')
        i++;
    digits = skip_digits(buffer, &i);
    if (buffer[i] == '.') {
        i++;
        digits += skip_digits(buffer, &i);
    }
    if (digits == 0)
        return -1;
    if (buffer[i] == 'e' || buffer[i] == 'E') {
        i++;
        if (buffer[i] == '+' || buffer[i] == '-')
            i++;
        if (skip_digits(buffer, &i) == 0)
            return -1;
    }
    if (buffer[i] != '\0')
        return -1;
    c_locale = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
    if (c_locale == (locale_t)0)
        return -1;
    previous = uselocale(c_locale);
    value = strtod(buffer, &stop);
    uselocale(previous);
    freelocale(c_locale);
    if (*stop != '\0' || !isfinite(value))
        return -1;
    *out = value;
    return 0;
}
