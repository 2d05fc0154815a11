// SPDX-License-Identifier: GPL-3.0-or-later
// Decimal text <-> double by Google's double-conversion (Debian's
// libdouble-conversion): correctly rounded both ways and several times
// faster than strtod() and trying printf() precisions. C linkage for
// numtext.c, which checks the syntax first.
#include <double-conversion/double-conversion.h>

#include "numtext.h"

extern "C" size_t num_format(double v, char out[NUM_TEXT_MAX])
{
    // Plain notation from 1e-6 up to 1e21, exponents beyond; "-0" kept.
    static const double_conversion::DoubleToStringConverter converter(
        double_conversion::DoubleToStringConverter::EMIT_POSITIVE_EXPONENT_SIGN, "inf", "nan", 'e',
        -6, 21, 0, 0);
    double_conversion::StringBuilder builder(out, NUM_TEXT_MAX);
    converter.ToShortest(v, &builder);
    int length = builder.position();
    builder.Finalize();
    return static_cast<size_t>(length);
}

extern "C" double num_convert(const char *text, size_t length)
{
    // Overflow gives infinity, which num_parse reports as out of range.
    static const double_conversion::StringToDoubleConverter converter(
        double_conversion::StringToDoubleConverter::NO_FLAGS, 0.0, 0.0, nullptr, nullptr);
    int processed = 0;
    return converter.StringToDouble(text, static_cast<int>(length), &processed);
}
