/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Numbers as text, the same in every locale: a strict decimal syntax for
 * reading (no hex, no "nan", no "inf", no decimal comma) and the shortest
 * text that reads back to the same double for writing. */
#ifndef FLUXCAL_CLI_NUMTEXT_H
#define FLUXCAL_CLI_NUMTEXT_H

#include <stddef.h>

typedef enum num_status {
    NUM_OK = 0,
    NUM_EMPTY,         /* nothing but blanks */
    NUM_SYNTAX,        /* not a decimal number */
    NUM_DECIMAL_COMMA, /* "1,5": a decimal comma where a point belongs */
    NUM_NONFINITE,     /* "nan", "inf", "infinity" in any case and sign */
    NUM_RANGE          /* overflows a double */
} num_status;

/* Parse text[0..len) (blanks around it allowed) into *value. */
num_status num_parse(const char *text, size_t len, double *value);

/* The same answer by the strict scan alone, which num_parse falls back on
 * for what fast_float does not read whole: the reference the fuzzers hold
 * the fast path to. */
num_status num_parse_scan(const char *text, size_t len, double *value);

/* An ISO 8601 / RFC 3339 date and time, text[0..len) (blanks around it
 * allowed): YYYY-MM-DD, then 'T' or a blank and hh:mm[:ss[.fraction]],
 * then 'Z', +hh:mm, +hhmm, +hh (or '-'), or nothing. *seconds is the time
 * since 1970-01-01T00:00:00Z; *zoned says whether a zone was given (UTC is
 * assumed when not). 0, or -1 for text that is not one (or not a real
 * date and time: 2026-02-30, 25:00). */
int num_parse_time(const char *text, size_t len, double *seconds, int *zoned);

/* A sentence for a failed parse of 'text', for messages. */
const char *num_status_reason(num_status status);

/* The shortest decimal text (at most 17 significant digits) that reads back
 * as exactly v; v must be finite. Writes a NUL-terminated string of at most
 * 25 characters and returns its length; the rest of out's NUM_TEXT_MAX bytes
 * may be overwritten. (decimal.cc) */
#define NUM_TEXT_MAX 40
#define NUM_TEXT_LONGEST 25
#ifdef __cplusplus
extern "C" {
#endif
size_t num_format(double v, char out[NUM_TEXT_MAX]);
/* Text num_parse has checked, to the correctly rounded double (infinite on
 * overflow). (decimal.cc) */
double num_convert(const char *text, size_t length);
/* 1 when text (a sign, then fast_float's decimal grammar) is a number
 * whole, with the correctly rounded double (infinite on overflow) in
 * *value; else 0. (decimal.cc) */
int num_read(const char *text, size_t length, double *value);
#ifdef __cplusplus
}
#endif

#endif
