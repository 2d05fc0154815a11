/* SPDX-License-Identifier: GPL-3.0-or-later */
/* IGRF-14 (geomag.h) against an independent implementation, ppigrf 2.1.0, at
 * 400 places and dates from 1900 to 2030 (tests/data/igrf14_reference.csv),
 * and its input checks. */
#include "support.h"

#ifndef FLUXCAL_TEST_DATA_DIR
#error "FLUXCAL_TEST_DATA_DIR must name tests/data"
#endif

typedef struct reference_row {
    double lat, lon, alt, field[3], total;
    int year, month, day;
} reference_row;

/* Rows of igrf14_reference.csv; the count. */
static size_t read_reference(reference_row *rows, size_t capacity)
{
    FILE *fp = fopen(FLUXCAL_TEST_DATA_DIR "/igrf14_reference.csv", "r");
    char line[512];
    size_t n = 0;
    assert_non_null(fp);
    while (fgets(line, sizeof line, fp) != NULL) {
        reference_row r;
        if (line[0] == '#' || strncmp(line, "lat,", 4) == 0)
            continue;
        assert_int_equal(sscanf(line, "%lf,%lf,%lf,%d-%d-%d,%lf,%lf,%lf,%lf", &r.lat, &r.lon,
                                &r.alt, &r.year, &r.month, &r.day, &r.field[0], &r.field[1],
                                &r.field[2], &r.total),
                         10);
        assert_true(n < capacity);
        rows[n++] = r;
    }
    fclose(fp);
    return n;
}

/* The target (within 1 nT of the published model anywhere, 1900 to 2030)
 * with room to spare: the two implementations agree to a millinanotesla on
 * the epochs, and between them differ only by how a date becomes a fraction
 * of the interval (ppigrf in days between 1 January dates, IGRF in decimal
 * years): a fifth of a nanotesla at most. */
static void matches_independent_implementation(void **state)
{
    static reference_row rows[512];
    size_t n = read_reference(rows, 512), i, on_epochs = 0;
    double worst_epoch = 0.0, worst = 0.0;
    (void)state;
    assert_true(n >= 400);
    for (i = 0; i < n; i++) {
        const reference_row *r = &rows[i];
        double year, field[3], total, error = 0.0;
        int k;
        assert_status(fluxcal_decimal_year(r->year, r->month, r->day, &year), FLUXCAL_OK);
        assert_status(fluxcal_igrf(r->lat, r->lon, r->alt, year, field, &total), FLUXCAL_OK);
        for (k = 0; k < 3; k++)
            error = fmax(error, fabs(field[k] - r->field[k]));
        error = fmax(error, fabs(total - r->total));
        if (r->month == 1 && r->day == 1 && r->year % 5 == 0) {
            on_epochs++;
            worst_epoch = fmax(worst_epoch, error);
        } else {
            worst = fmax(worst, error);
        }
    }
    print_message("IGRF-14 vs ppigrf: %zu rows, worst %.2g nT on the %zu epochs, %.2g nT "
                  "between\n",
                  n, worst_epoch, on_epochs, worst);
    assert_true(on_epochs >= 50);
    assert_true(worst_epoch < 0.01);
    assert_true(worst < 0.5);
}

/* The poles: finite, and |B| continuous as the pole is approached. */
static void poles_are_finite(void **state)
{
    double field[3], at_pole, near_pole;
    int sign;
    (void)state;
    for (sign = -1; sign <= 1; sign += 2) {
        assert_status(fluxcal_igrf(90.0 * sign, 0.0, 0.0, 2020.0, field, &at_pole), FLUXCAL_OK);
        assert_true(isfinite(field[0]) && isfinite(field[1]) && isfinite(field[2]));
        assert_status(fluxcal_igrf(89.99999 * sign, 0.0, 0.0, 2020.0, NULL, &near_pole),
                      FLUXCAL_OK);
        assert_near(at_pole, near_pole, 0.01);
    }
}

/* Longitude wraps; a component can be asked alone. */
static void longitude_wraps(void **state)
{
    double a[3], b[3], total;
    (void)state;
    assert_status(fluxcal_igrf(-33.9, 18.4, 0.0, 2026.5, a, NULL), FLUXCAL_OK);
    assert_status(fluxcal_igrf(-33.9, 18.4 + 360.0, 0.0, 2026.5, b, &total), FLUXCAL_OK);
    assert_near(a[0], b[0], 1e-6);
    assert_near(a[1], b[1], 1e-6);
    assert_near(a[2], b[2], 1e-6);
    assert_near(total, sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), 1e-6);
}

static void refuses_what_it_does_not_model(void **state)
{
    double total, year;
    (void)state;
    assert_status(fluxcal_igrf(0.0, 0.0, 0.0, 2020.0, NULL, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_igrf(90.001, 0.0, 0.0, 2020.0, NULL, &total),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_igrf(0.0, 0.0, 0.0, 1899.999, NULL, &total),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_igrf(0.0, 0.0, 0.0, 2030.001, NULL, &total),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_igrf(0.0, 0.0, -1000.5, 2020.0, NULL, &total),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_igrf(NAN, 0.0, 0.0, 2020.0, NULL, &total), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_igrf(0.0, INFINITY, 0.0, 2020.0, NULL, &total), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_igrf(0.0, 0.0, 0.0, 1900.0, NULL, &total), FLUXCAL_OK);
    assert_status(fluxcal_igrf(0.0, 0.0, 0.0, 2030.0, NULL, &total), FLUXCAL_OK);
    assert_status(fluxcal_decimal_year(2025, 2, 29, &year), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_decimal_year(2025, 13, 1, &year), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_decimal_year(2025, 4, 31, &year), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_decimal_year(0, 1, 1, &year), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_decimal_year(2025, 1, 1, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
}

static void decimal_years(void **state)
{
    double year;
    (void)state;
    assert_status(fluxcal_decimal_year(2025, 1, 1, &year), FLUXCAL_OK);
    assert_near(year, 2025.0, 0.0);
    assert_status(fluxcal_decimal_year(2024, 2, 29, &year), FLUXCAL_OK);
    assert_near(year, 2024.0 + 59.0 / 366.0, 1e-12);
    assert_status(fluxcal_decimal_year(2023, 12, 31, &year), FLUXCAL_OK);
    assert_near(year, 2023.0 + 364.0 / 365.0, 1e-12);
    assert_status(fluxcal_decimal_year(1900, 3, 1, &year), FLUXCAL_OK); /* 1900: not leap */
    assert_near(year, 1900.0 + 59.0 / 365.0, 1e-12);
    assert_status(fluxcal_decimal_year(2000, 3, 1, &year), FLUXCAL_OK); /* 2000: leap */
    assert_near(year, 2000.0 + 60.0 / 366.0, 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(matches_independent_implementation),
        cmocka_unit_test(poles_are_finite),
        cmocka_unit_test(longitude_wraps),
        cmocka_unit_test(refuses_what_it_does_not_model),
        cmocka_unit_test(decimal_years),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
