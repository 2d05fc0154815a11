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

static int digits(const char *s, size_t n, int *value)
{
    size_t i;
    *value = 0;
    for (i = 0; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return -1;
        *value = *value * 10 + (s[i] - '0');
    }
    return 0;
}

/* Days from 1970-01-01 to y-m-d in the proleptic Gregorian calendar (H.
 * Hinnant's days_from_civil). */
static long days_from_civil(long y, int m, int d)
{
    long era, yoe, doy, doe;
    y -= m <= 2;
    era = (y >= 0 ? y : y - 399) / 400;
    yoe = y - era * 400;
    doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

int num_parse_time(const char *text, size_t len, double *seconds, int *zoned)
{
    static const int month_days[12] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    int year, month, day, hour = 0, minute = 0, second = 0, zone_h = 0, zone_m = 0;
    double fraction = 0.0, scale = 0.1;
    size_t i;
    while (len > 0 && (*text == ' ' || *text == '\t')) {
        text++;
        len--;
    }
    while (len > 0 && (text[len - 1] == ' ' || text[len - 1] == '\t'))
        len--;
    *zoned = 0;
    if (len < 10 || digits(text, 4, &year) < 0 || text[4] != '-' ||
        digits(text + 5, 2, &month) < 0 || text[7] != '-' || digits(text + 8, 2, &day) < 0 ||
        month < 1 || month > 12 || day < 1 || day > month_days[month - 1] ||
        (month == 2 && day == 29 && !(year % 4 == 0 && (year % 100 != 0 || year % 400 == 0))))
        return -1;
    i = 10;
    if (i < len) {
        if ((text[i] != 'T' && text[i] != 't' && text[i] != ' ') || len < i + 6 ||
            digits(text + i + 1, 2, &hour) < 0 || text[i + 3] != ':' ||
            digits(text + i + 4, 2, &minute) < 0 || hour > 23 || minute > 59)
            return -1;
        i += 6;
        if (i < len && text[i] == ':') {
            if (len < i + 3 || digits(text + i + 1, 2, &second) < 0 || second > 60)
                return -1;
            i += 3;
            if (i < len && (text[i] == '.' || text[i] == ',')) {
                if (++i >= len || text[i] < '0' || text[i] > '9')
                    return -1;
                for (; i < len && text[i] >= '0' && text[i] <= '9'; i++, scale /= 10.0)
                    fraction += (text[i] - '0') * scale;
            }
        }
        if (i < len && (text[i] == 'Z' || text[i] == 'z')) {
            *zoned = 1;
            i++;
        } else if (i < len && (text[i] == '+' || text[i] == '-')) {
            int sign = text[i] == '-' ? -1 : 1;
            size_t rest = len - i - 1;
            if (rest < 2 || digits(text + i + 1, 2, &zone_h) < 0)
                return -1;
            if (rest == 5 && text[i + 3] == ':' && digits(text + i + 4, 2, &zone_m) == 0)
                i += 6;
            else if (rest == 4 && digits(text + i + 3, 2, &zone_m) == 0)
                i += 5;
            else if (rest == 2)
                i += 3;
            else
                return -1;
            if (zone_h > 23 || zone_m > 59)
                return -1;
            zone_h *= sign;
            zone_m *= sign;
            *zoned = 1;
        }
        if (i != len)
            return -1;
    }
    *seconds = (double)days_from_civil(year, month, day) * 86400.0 +
               (double)(hour * 3600 + minute * 60 + second) - (zone_h * 3600.0 + zone_m * 60.0) +
               fraction;
    return 0;
}
