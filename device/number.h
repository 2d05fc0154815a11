/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Decimal numbers in device text (serial lines, replayed files, URI
 * options): an optional sign, digits with an optional point, an optional
 * exponent; surrounding blanks allowed; nothing else (no hex, nan, inf,
 * decimal commas). Read with the C locale whatever the process set. */
#ifndef FLUXCAL_DEVICE_NUMBER_H
#define FLUXCAL_DEVICE_NUMBER_H

#include <stddef.h>

/* 0 with *out set, -1 when text[0..len) is not such a finite number. */
int number_parse(const char *text, size_t len, double *out);

#endif
