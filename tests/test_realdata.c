/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Real recordings (../shared/realdata; skipped when absent): phone
 * magnetometers with ~400 uT hard-iron offsets around a ~47 uT field. The
 * fit must converge from nothing, and a calibration fitted on the even rows
 * must bring the odd rows' modulus error down by well over an order of
 * magnitude. */
#include "support.h"

#ifndef FLUXCAL_REALDATA_DIR
#define FLUXCAL_REALDATA_DIR "../shared/realdata"
#endif
#define TYREX_FIELD_NT 47055.9 /* WMM-2015, Grenoble, 2016-05-31 (the files' comments) */

/* The files' own simple format: '#' comments, a header "t,bx,by,bz", rows. */
static size_t load(const char *name, double **out)
{
    char path[512], line[512];
    size_t n = 0, cap = 1024;
    double *raw;
    FILE *f;
    snprintf(path, sizeof path, "%s/%s", FLUXCAL_REALDATA_DIR, name);
    f = fopen(path, "r");
    if (f == NULL)
        return 0;
    raw = malloc(3 * cap * sizeof(double));
    assert_non_null(raw);
    while (fgets(line, sizeof line, f)) {
        double t, v[3];
        if (line[0] == '#' || sscanf(line, "%lf,%lf,%lf,%lf", &t, &v[0], &v[1], &v[2]) != 4)
            continue;
        if (n == cap) {
            cap *= 2;
            raw = realloc(raw, 3 * cap * sizeof(double));
            assert_non_null(raw);
        }
        memcpy(raw + 3 * n++, v, sizeof v);
    }
    fclose(f);
    *out = raw;
    return n;
}

static double modulus_rms(const fluxcal_params *p, const double *raw, size_t n, size_t first,
                          size_t step)
{
    double sum = 0.0;
    size_t k, count = 0;
    for (k = first; k < n; k += step) {
        double u[3], e;
        assert_status(fluxcal_correct(p, raw + 3 * k, u), FLUXCAL_OK);
        e = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) - TYREX_FIELD_NT;
        sum += e * e;
        count++;
    }
    return sqrt(sum / (double)count);
}

static void check_recording(const char *name)
{
    double *raw = NULL, *even;
    fluxcal_fit_options o;
    fluxcal_fit_result r;
    fluxcal_params identity;
    char *ws = malloc(fluxcal_fit_workspace_size());
    size_t n = load(name, &raw), half, k;
    double before, after;
    if (n == 0) {
        free(ws);
        skip();
    }
    half = n / 2;
    even = malloc(3 * half * sizeof(double));
    for (k = 0; k < half; k++)
        memcpy(even + 3 * k, raw + 6 * k, 3 * sizeof(double));
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    o.field_nT = TYREX_FIELD_NT;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    assert_status(fluxcal_fit(&o, half, even, NULL, ws, fluxcal_fit_workspace_size(), &r),
                  FLUXCAL_OK);
    fluxcal_params_identity(&identity);
    before = modulus_rms(&identity, raw, n, 1, 2);
    after = modulus_rms(&r.params, raw, n, 1, 2);
    print_message("%s: %zu samples, bias %.0f %.0f %.0f nT, held-out modulus RMS %.0f -> %.0f nT "
                  "(%.0fx), coverage %.2f\n",
                  name, n, r.params.bias_nT[0], r.params.bias_nT[1], r.params.bias_nT[2], before,
                  after, before / after, r.coverage);
    assert_true(sqrt(r.params.bias_nT[0] * r.params.bias_nT[0] +
                     r.params.bias_nT[1] * r.params.bias_nT[1] +
                     r.params.bias_nT[2] * r.params.bias_nT[2]) > 100000.0);
    assert_true(before / after > 50.0);
    free(even);
    free(raw);
    free(ws);
}

static void test_nexus5(void **state)
{
    (void)state;
    check_recording("tyrex_calib_mag_Nexus5_d1.csv");
}

static void test_iphone4s(void **state)
{
    (void)state;
    check_recording("tyrex_calib_mag_iPhone4S_d2.csv");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nexus5),
        cmocka_unit_test(test_iphone4s),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
