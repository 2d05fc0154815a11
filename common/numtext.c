/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The strict syntax check is ours; the conversions are Dragonbox's and
 * fast_float's (decimal.cc), which know no locale. */
#include "numtext.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

static int is_blank(char c)
{
    return c == ' ' || c == '\t';
}
static int is_digit(char c)
{
    return c >= '0' && c <= '9';
}
static char lower(char c)
{
    return (c >= 'A' && c <= 'Z') ? (char)(c - 'A' + 'a') : c;
}

static int equals_word(const char *s, size_t len, const char *word)
{
    size_t i;
    if (strlen(word) != len)
        return 0;
    for (i = 0; i < len; i++)
        if (lower(s[i]) != word[i])
            return 0;
    return 1;
}

/* Exact powers of ten: every one up to 1e22 is a double. */
static const double exact_pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                     1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                     1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

num_status num_parse(const char *text, size_t len, double *value)
{
    const char *s = text, *end = text + len, *p;
    while (s < end && is_blank(*s))
        s++;
    while (end > s && is_blank(end[-1]))
        end--;
    /* Most numbers are plain decimals that fast_float reads whole: its
     * grammar is ours once a second sign, "inf" and "nan" are kept out, and
     * its conversion is exact for any length. Anything else, the scan below
     * reads or says what is wrong with. */
    p = s < end && (*s == '+' || *s == '-') ? s + 1 : s;
    if (p < end && (is_digit(*p) || *p == '.') && num_read(s, (size_t)(end - s), value))
        return isinf(*value) ? NUM_RANGE : NUM_OK;
    return num_parse_scan(s, (size_t)(end - s), value);
}

num_status num_parse_scan(const char *text, size_t len, double *value)
{
    const char *s = text, *end = text + len, *p;
    int negative = 0, digits = 0, significant = 0, exp10 = 0, exp_sign = 1, exp_value = 0;
    int seen_point = 0;
    uint64_t mantissa = 0;

    while (s < end && is_blank(*s))
        s++;
    while (end > s && is_blank(end[-1]))
        end--;
    if (s == end)
        return NUM_EMPTY;
    p = s;
    if (*p == '+' || *p == '-')
        negative = *p++ == '-';
    if (p < end && !is_digit(*p) && *p != '.' &&
        (equals_word(p, (size_t)(end - p), "nan") || equals_word(p, (size_t)(end - p), "inf") ||
         equals_word(p, (size_t)(end - p), "infinity")))
        return NUM_NONFINITE;
    for (; p < end; p++) {
        if (is_digit(*p)) {
            digits++;
            if (mantissa == 0 && *p == '0') {
                if (seen_point)
                    exp10--;
                continue;
            }
            if (significant < 19) {
                mantissa = mantissa * 10u + (uint64_t)(*p - '0');
                if (seen_point)
                    exp10--;
            } else if (!seen_point) {
                exp10++;
            }
            significant++;
        } else if (*p == '.' && !seen_point) {
            seen_point = 1;
        } else {
            break;
        }
    }
    if (digits == 0)
        return NUM_SYNTAX;
    if (p < end && *p == ',' && p + 1 < end && is_digit(p[1])) {
        const char *q = p + 1;
        while (q < end && is_digit(*q))
            q++;
        return q == end ? NUM_DECIMAL_COMMA : NUM_SYNTAX;
    }
    if (p < end && (*p == 'e' || *p == 'E')) {
        int exp_digits = 0;
        p++;
        if (p < end && (*p == '+' || *p == '-'))
            exp_sign = *p++ == '-' ? -1 : 1;
        /* saturates far beyond any double, yet within an int */
        for (; p < end && is_digit(*p); p++, exp_digits++)
            if (exp_value < 100000000)
                exp_value = exp_value * 10 + (*p - '0');
        if (exp_digits == 0)
            return NUM_SYNTAX;
    }
    if (p != end)
        return NUM_SYNTAX;

    /* The leading digit's order of magnitude decides before any
     * conversion: leading zeros and the exponent may cancel over any
     * length, and no converter's own exponent limit must cut that short. */
    if (mantissa != 0) {
        long long magnitude = (long long)exp10 + (long long)exp_sign * exp_value +
                              (significant < 19 ? significant : 19) - 1;
        if (magnitude > 308)
            return NUM_RANGE;
        if (magnitude < -330) {
            *value = negative ? -0.0 : 0.0;
            return NUM_OK;
        }
    }
    exp10 += exp_sign * exp_value;
    /* Clinger's fast path: an exact mantissa times an exact power of ten is
     * rounded once, so the result is the correctly rounded value. */
    if (significant <= 19 && mantissa <= (UINT64_C(1) << 53) && exp10 >= -22 && exp10 <= 22) {
        double v = (double)mantissa;
        v = exp10 < 0 ? v / exact_pow10[-exp10] : v * exact_pow10[exp10];
        *value = negative ? -v : v;
        return NUM_OK;
    }
    if (mantissa == 0) {
        *value = negative ? -0.0 : 0.0;
        return NUM_OK;
    }
    *value = num_convert(s, (size_t)(end - s));
    return isinf(*value) ? NUM_RANGE : NUM_OK;
}

const char *num_status_reason(num_status status)
{
    switch (status) {
    case NUM_OK:
        return "a number";
    case NUM_EMPTY:
        return "empty";
    case NUM_SYNTAX:
        return "not a number";
    case NUM_DECIMAL_COMMA:
        return "a decimal comma (numbers use '.')";
    case NUM_NONFINITE:
        return "not finite";
    case NUM_RANGE:
        return "out of range";
    }
    return "not a number";
}
