/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "field.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#include "numtext.h"
#include "samples.h"

#define SPEC "igrf:LAT,LON[,ALT_KM[,DATE]]"

/* YYYY-MM-DD exactly: 0 with the date's decimal year, else -1. */
static int parse_date(const char *text, size_t len, double *year)
{
    int y, m, d;
    size_t i;
    if (len != 10 || text[4] != '-' || text[7] != '-')
        return -1;
    for (i = 0; i < 10; i++)
        if (i != 4 && i != 7 && (text[i] < '0' || text[i] > '9'))
            return -1;
    y = (text[0] - '0') * 1000 + (text[1] - '0') * 100 + (text[2] - '0') * 10 + (text[3] - '0');
    m = (text[5] - '0') * 10 + (text[6] - '0');
    d = (text[8] - '0') * 10 + (text[9] - '0');
    return fluxcal_decimal_year(y, m, d, year) == FLUXCAL_OK ? 0 : -1;
}

static int in_span(double year)
{
    return year >= FLUXCAL_IGRF_FIRST_YEAR && year <= FLUXCAL_IGRF_LAST_YEAR;
}

int field_parse(const char *text, field_choice *f, char *message, size_t size)
{
    const char *p, *fields[4];
    size_t lengths[4], count = 0, i;
    double values[3];
    memset(f, 0, sizeof *f);
    f->model.decimal_year = NAN;
    if (strncmp(text, "igrf:", 5) != 0) {
        num_status st = num_parse(text, strlen(text), &f->nT);
        if (st != NUM_OK) {
            snprintf(message, size, "--field: '%.40s' is %s (a magnitude in nT, or " SPEC ")", text,
                     num_status_reason(st));
            return -1;
        }
        if (!(f->nT > 0.0 && f->nT <= SAMPLE_LIMIT_NT)) {
            snprintf(message, size, "--field must be a field magnitude in nT (> 0)");
            return -1;
        }
        return 0;
    }
    f->from_model = 1;
    for (p = text + 5;; p++) {
        const char *end = strchr(p, ',');
        if (count == 4) {
            snprintf(message, size, "--field " SPEC ": more than four values in '%.60s'", text);
            return -1;
        }
        fields[count] = p;
        lengths[count] = end ? (size_t)(end - p) : strlen(p);
        count++;
        if (end == NULL)
            break;
        p = end;
    }
    if (count < 2) {
        snprintf(message, size, "--field " SPEC ": give at least the latitude and longitude");
        return -1;
    }
    values[2] = 0.0;
    for (i = 0; i < count && i < 3; i++) {
        static const char *const names[] = {"latitude", "longitude", "altitude"};
        num_status st = num_parse(fields[i], lengths[i], &values[i]);
        if (st != NUM_OK) {
            snprintf(message, size, "--field " SPEC ": the %s '%.*s' is %s", names[i],
                     (int)(lengths[i] > 40 ? 40 : lengths[i]), fields[i], num_status_reason(st));
            return -1;
        }
    }
    if (!(fabs(values[0]) <= 90.0)) {
        snprintf(message, size, "--field " SPEC ": latitude %g is outside -90 to 90 degrees",
                 values[0]);
        return -1;
    }
    if (!(fabs(values[1]) <= 360.0)) {
        snprintf(message, size, "--field " SPEC ": longitude %g is outside -360 to 360 degrees",
                 values[1]);
        return -1;
    }
    if (!(values[2] >= FLUXCAL_IGRF_MIN_ALTITUDE_KM && values[2] <= 1e6)) {
        snprintf(message, size, "--field " SPEC ": altitude %g km is outside %g to 1e6 km",
                 values[2], FLUXCAL_IGRF_MIN_ALTITUDE_KM);
        return -1;
    }
    f->model.source = FLUXCAL_FIELD_IGRF;
    f->model.latitude_deg = values[0];
    f->model.longitude_deg = values[1];
    f->model.altitude_km = values[2];
    if (count == 4) {
        const char *date = fields[3];
        size_t len = lengths[3];
        if (parse_date(date, len, &f->model.decimal_year) == 0) {
            memcpy(f->model.date, date, 10);
            f->model.date[10] = '\0';
        } else if (num_parse(date, len, &f->model.decimal_year) != NUM_OK) {
            snprintf(message, size,
                     "--field " SPEC ": the date '%.*s' is neither YYYY-MM-DD (a real day) nor "
                     "a decimal year",
                     (int)(len > 40 ? 40 : len), date);
            return -1;
        }
        if (!in_span(f->model.decimal_year)) {
            snprintf(message, size,
                     "--field " SPEC ": the date %.*s is outside " FLUXCAL_IGRF_NAME
                     "'s span, %.1f to %.1f",
                     (int)(len > 40 ? 40 : len), date, FLUXCAL_IGRF_FIRST_YEAR,
                     FLUXCAL_IGRF_LAST_YEAR);
            return -1;
        }
        f->model.date_source = f->model.date[0] != '\0' ? FLUXCAL_DATE_GIVEN : FLUXCAL_DATE_NONE;
    }
    return 0;
}

static const char *date_words(int source)
{
    return source == FLUXCAL_DATE_ACQUIRED ? "the file's acquisition date"
           : source == FLUXCAL_DATE_TODAY  ? "today"
                                           : "given";
}

int field_resolve(field_choice *f, const char *acquired, time_t now, char *message, size_t size)
{
    fluxcal_field_model *m = &f->model;
    if (!f->from_model || !isnan(m->decimal_year))
        return 0;
    if (acquired != NULL && strlen(acquired) >= 10 &&
        parse_date(acquired, 10, &m->decimal_year) == 0) {
        m->date_source = FLUXCAL_DATE_ACQUIRED;
        memcpy(m->date, acquired, 10);
    } else {
        struct tm utc;
        gmtime_r(&now, &utc);
        strftime(m->date, sizeof m->date, "%Y-%m-%d", &utc);
        m->date_source = FLUXCAL_DATE_TODAY;
        if (parse_date(m->date, 10, &m->decimal_year) < 0) {
            snprintf(message, size, "--field igrf: today's date %s cannot be read", m->date);
            return -1;
        }
    }
    m->date[10] = '\0';
    if (!in_span(m->decimal_year)) {
        snprintf(message, size,
                 "--field igrf: %s, %s, is outside " FLUXCAL_IGRF_NAME
                 "'s span, %.1f to %.1f: give the date as igrf:LAT,LON,ALT_KM,DATE",
                 date_words(m->date_source), m->date, FLUXCAL_IGRF_FIRST_YEAR,
                 FLUXCAL_IGRF_LAST_YEAR);
        return -1;
    }
    return 0;
}

void field_describe(const fluxcal_field_model *m, char *text, size_t size)
{
    char when[64];
    if (m->date[0] != '\0')
        snprintf(when, sizeof when, "%s (%s)", m->date, date_words(m->date_source));
    else
        snprintf(when, sizeof when, "%.4f", m->decimal_year);
    snprintf(text, size, FLUXCAL_IGRF_NAME " at %.6g %c, %.6g %c, %g km, %s", fabs(m->latitude_deg),
             m->latitude_deg < 0.0 ? 'S' : 'N', fabs(m->longitude_deg),
             m->longitude_deg < 0.0 ? 'W' : 'E', m->altitude_km, when);
}
