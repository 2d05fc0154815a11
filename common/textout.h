/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Text built into a caller's buffer, snprintf's way: what does not fit is
 * counted, not written, so the caller learns the size it needs. Numbers
 * come out with a point for the decimal separator in every locale. */
#ifndef FLUXCAL_COMMON_TEXTOUT_H
#define FLUXCAL_COMMON_TEXTOUT_H

#include <stdarg.h>
#include <stddef.h>

typedef struct text_out {
    char *buffer; /* the caller's, size bytes (may be NULL when size is 0) */
    size_t size;
    size_t length; /* bytes produced so far, written or not */
} text_out;

void text_out_init(text_out *out, char *buffer, size_t size);
void text_out_bytes(text_out *out, const char *bytes, size_t n);
void text_out_str(text_out *out, const char *text);
/* printf's conversions d i u x c s % with the z and l length modifiers, and
 * e f g with their flags, width and precision, each number written in the
 * C locale's form whatever the process's locale is. */
void text_out_format(text_out *out, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void text_out_vformat(text_out *out, const char *format, va_list args);
/* The shortest text that reads back as v (numtext.h's num_format). */
void text_out_number(text_out *out, double v);
/* A name inside a "#" comment line of a text file: control characters and
 * the backslash escaped (\n, \t, \r, \\, \xHH), so it stays on one line. */
void text_out_comment(text_out *out, const char *text);
/* The same inside a C comment: control characters as \xHH and no
 * comment end. */
void text_out_c_comment(text_out *out, const char *text);
/* 1 when name is a C identifier of 1 to max characters (the c-header
 * export's names). */
int text_is_identifier(const char *name, size_t max);
/* NUL-terminate. *needed (may be NULL) gets length + 1; 0 when it fitted,
 * -1 when the buffer was too small (what fitted is terminated, if size > 0,
 * without the half of a UTF-8 character the cut would leave). */
int text_out_finish(text_out *out, size_t *needed);

#endif
