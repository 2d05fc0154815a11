/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fit's --field: a magnitude in nT, or igrf:LAT,LON[,ALT_KM[,DATE]], the
 * total intensity of IGRF-14 (fluxcal/geomag.h) at a place and date. */
#ifndef FLUXCAL_CLI_FIELD_H
#define FLUXCAL_CLI_FIELD_H

#include <stddef.h>
#include <time.h>

#include <fluxcal/fluxcal.h>

typedef struct field_choice {
    double nT;      /* the magnitude given (a number) */
    int from_model; /* igrf:...: model holds the place and, once resolved, the date */
    fluxcal_field_model model;
} field_choice;

/* Parse --field's text; 0, or -1 with message set (a usage error). */
int field_parse(const char *text, field_choice *field, char *message, size_t size);

/* The model's date, when DATE was not given: the sample file's "acquired"
 * comment (its YYYY-MM-DD; NULL when it has none), else now. 0, or -1 with
 * message set: a date outside the model's span. The core takes the field
 * from the model (fluxcal_calibrate_options.field_model). */
int field_resolve(field_choice *field, const char *acquired, time_t now, char *message,
                  size_t size);

/* "IGRF-14 at 52.52 N, 13.405 E, 0.034 km, 2026-12-16 (the file's
 * acquisition date)", for the summary and the report. */
void field_describe(const fluxcal_field_model *model, char *text, size_t size);

#endif
