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

void write_pairs(std::uint32_t pairs_of, char *p) // 4 digits of n < 10^4
{
    std::memcpy(p, two_digits + 2 * (pairs_of / 100), 2);
    std::memcpy(p + 2, two_digits + 2 * (pairs_of % 100), 2);
}

void write_eight(std::uint32_t n, char *p) // n < 10^8, with leading zeros
{
    write_pairs(n / 10000, p);
    write_pairs(n % 10000, p + 4);
}

int digit_count(std::uint32_t n) // n < 10^9
{
    int count = 1;
    for (std::uint32_t limit = 10; count < 9 && n >= limit; limit *= 10)
        count++;
    return count;
}

// The decimal digits of n < 10^17, most significant first, without the
// trailing zeros (which *exponent then counts); returns how many. In 32-bit
// pieces of eight digits: a 64-bit division by 10 at a time is what made
// this slower than Dragonbox itself.
int write_digits(std::uint64_t n, char *out, int *exponent)
{
    char low[8];
    std::uint32_t high = static_cast<std::uint32_t>(n / 100000000u);
    int count;
    if (high != 0) {
        char lead[8];
        count = digit_count(high);
        if (count == 9) {
            out[0] = static_cast<char>('0' + high / 100000000u);
            write_eight(high % 100000000u, out + 1);
        } else {
            write_eight(high, lead);
            std::memcpy(out, lead + 8 - count, static_cast<size_t>(count));
        }
        write_eight(static_cast<std::uint32_t>(n % 100000000u), out + count);
        count += 8;
    } else {
        std::uint32_t small = static_cast<std::uint32_t>(n);
        count = digit_count(small);
        write_eight(small, low);
        std::memcpy(out, low + 8 - count, static_cast<size_t>(count));
    }
    while (count > 1 && out[count - 1] == '0') {
        count--;
        ++*exponent;
    }
    return count;
}

} // namespace

// Plain notation while the leading digit's power of ten is in [-6, 21),
// "d.ddde+XX" beyond; no trailing ".0"; "-0" kept. (The form
// double-conversion's ToShortest wrote before, so no file changes.)
extern "C" size_t num_format(double v, char out[NUM_TEXT_MAX])
{
    char *p = out;
    if (std::signbit(v))
        *p++ = '-';
    if (v == 0.0) {
        *p++ = '0';
        *p = '\0';
        return static_cast<size_t>(p - out);
    }
    // Dragonbox's own trailing-zero removal costs as much as its digits:
    // the written digits are trimmed instead.
    auto decimal = jkj::dragonbox::to_decimal(v, jkj::dragonbox::policy::sign::ignore,
                                              jkj::dragonbox::policy::trailing_zero::ignore);
    char digits[20];
    int exponent10 = decimal.exponent;
    int count = write_digits(decimal.significand, digits, &exponent10);
    int point = count + exponent10; // value = 0.digits * 10^point
    if (point - 1 >= -6 && point - 1 < 21) {
        if (point <= 0) {
            *p++ = '0';
            *p++ = '.';
            std::memset(p, '0', static_cast<size_t>(-point));
            p += -point;
            std::memcpy(p, digits, static_cast<size_t>(count));
            p += count;
        } else if (point >= count) {
            std::memcpy(p, digits, static_cast<size_t>(count));
            p += count;
            std::memset(p, '0', static_cast<size_t>(point - count));
            p += point - count;
        } else {
            std::memcpy(p, digits, static_cast<size_t>(point));
            p += point;
            *p++ = '.';
            std::memcpy(p, digits + point, static_cast<size_t>(count - point));
            p += count - point;
        }
    } else {
        int exponent = point - 1;
        *p++ = digits[0];
        if (count > 1) {
            *p++ = '.';
            std::memcpy(p, digits + 1, static_cast<size_t>(count - 1));
            p += count - 1;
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
    *p = '\0';
    return static_cast<size_t>(p - out);
}

// Overflow gives infinity (whether or not this fast_float also says
// result_out_of_range), which num_parse reports as out of range. The sign is
// ours: fast_float refuses a leading '+'.
extern "C" double num_convert(const char *text, size_t length)
{
    const char *end = text + length;
    bool negative = false;
    if (text < end && (*text == '+' || *text == '-'))
        negative = *text++ == '-';
    double value = 0.0;
    fast_float::from_chars(text, end, value);
    return negative ? -value : value;
}
