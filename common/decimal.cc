// SPDX-License-Identifier: GPL-3.0-or-later
// Decimal text <-> double, correctly rounded both ways and in no locale:
// Dragonbox (Debian's libdragonbox-dev) finds the shortest digits that read
// back as the same double, fast_float (libfast-float-dev) converts what
// numtext.c's strict syntax check has let through. Both are exact, and
// several times faster than printf() and strtod(), which apply and fit on
// big files spend most of their time in. C linkage for numtext.c.
#include <cmath>
#include <cstdint>
#include <cstring>

#include <dragonbox/dragonbox.h>
#include <fast_float/fast_float.h>

#include "numtext.h"

namespace
{

const char two_digits[] = "00010203040506070809101112131415161718192021222324252627282930313233"
                          "34353637383940414243444546474849505152535455565758596061626364656667"
                          "6869707172737475767778798081828384858687888990919293949596979899";

void write_four(std::uint32_t n, char *p) // n < 10^4, with leading zeros
{
    std::memcpy(p, two_digits + 2 * (n / 100), 2);
    std::memcpy(p + 2, two_digits + 2 * (n % 100), 2);
}

void write_eight(std::uint32_t n, char *p) // n < 10^8, with leading zeros
{
    write_four(n / 10000, p);
    write_four(n % 10000, p + 4);
}

const char zeros[] = "00000000000000000000";

} // namespace

// Plain notation while the leading digit's power of ten is in [-6, 21),
// "d.ddde+XX" beyond; no trailing ".0"; "-0" kept. (The form
// double-conversion's ToShortest wrote before, so no file changes.)
//
// Every copy has a fixed size (variable-length copies cost more than
// Dragonbox itself), so the text's 25 characters at most may be followed by
// scratch up to out[38].
extern "C" size_t num_format(double v, char out[NUM_TEXT_MAX])
{
    char digits[40]; // 17 digits, then room for fixed-size reads past them
    char *p = out;
    if (std::signbit(v))
        *p++ = '-';
    if (v == 0.0) {
        *p++ = '0';
    } else {
        // Dragonbox's own trailing-zero removal costs as much as its digits:
        // the written digits are trimmed instead.
        auto decimal = jkj::dragonbox::to_decimal(v, jkj::dragonbox::policy::sign::ignore,
                                                  jkj::dragonbox::policy::trailing_zero::ignore);
        std::uint64_t significand = decimal.significand; // < 10^17
        std::uint32_t high = static_cast<std::uint32_t>(significand / 100000000u);
        digits[0] = static_cast<char>('0' + high / 100000000u);
        write_eight(high % 100000000u, digits + 1);
        write_eight(static_cast<std::uint32_t>(significand % 100000000u), digits + 9);
        std::memset(digits + 17, '0', sizeof digits - 17);
        int lead = 0, count = 17, exponent10 = decimal.exponent;
        while (digits[lead] == '0')
            lead++;
        while (digits[count - 1] == '0') {
            count--;
            exponent10++;
        }
        const char *d = digits + lead;
        count -= lead;
        int point = count + exponent10; // v = 0.d * 10^point
        if (point - 1 >= -6 && point - 1 < 21) {
            if (point <= 0) {
                std::memcpy(p, "0.000000", 8);
                p += 2 - point;
                std::memcpy(p, d, 17);
                p += count;
            } else if (point >= count) {
                std::memcpy(p, d, 17);
                p += count;
                std::memcpy(p, zeros, 20);
                p += point - count;
            } else {
                std::memcpy(p, d, 16);
                p[point] = '.';
                std::memcpy(p + point + 1, d + point, 16);
                p += count + 1;
            }
        } else {
            int exponent = point - 1;
            *p++ = d[0];
            if (count > 1) {
                *p = '.';
                std::memcpy(p + 1, d + 1, 16);
                p += count;
            }
            *p++ = 'e';
            *p++ = exponent < 0 ? '-' : '+';
            if (exponent < 0)
                exponent = -exponent;
            if (exponent >= 100) {
                *p++ = static_cast<char>('0' + exponent / 100);
                exponent %= 100;
                std::memcpy(p, two_digits + 2 * exponent, 2);
                p += 2;
            } else if (exponent >= 10) {
                std::memcpy(p, two_digits + 2 * exponent, 2);
                p += 2;
            } else {
                *p++ = static_cast<char>('0' + exponent);
            }
        }
    }
    *p = '\0';
    return static_cast<size_t>(p - out);
}

namespace
{

// fast_float on text after a sign of ours (it refuses a leading '+'): the
// correctly rounded double, infinite on overflow (whether or not this
// fast_float also says result_out_of_range), and whether it read the text
// whole.
bool read_decimal(const char *text, size_t length, double *value)
{
    const char *end = text + length;
    bool negative = false;
    if (text < end && (*text == '+' || *text == '-'))
        negative = *text++ == '-';
    double v = 0.0;
    auto answer = fast_float::from_chars(text, end, v);
    *value = negative ? -v : v;
    return answer.ptr == end && answer.ec != std::errc::invalid_argument;
}

} // namespace

extern "C" int num_read(const char *text, size_t length, double *value)
{
    double v;
    if (!read_decimal(text, length, &v))
        return 0;
    *value = v;
    return 1;
}

// Text the strict scan has checked, which num_parse then reports as out of
// range when it overflows.
extern "C" double num_convert(const char *text, size_t length)
{
    double value;
    read_decimal(text, length, &value);
    return value;
}
