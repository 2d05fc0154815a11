/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Real recordings (../shared/realdata; skipped when absent): phone
 * magnetometers with ~400 uT hard-iron offsets around a ~47 uT field. The
 * fit must converge from nothing, and a calibration fitted on the even rows
 * must bring the odd rows' modulus error down by well over an order of
 * magnitude. Then every recording there through the online filter and the
 * batch fit alike. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>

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

/* The next recording in dir (its name), loaded in nT, or NULL at the end. */
static const char *next_recording(DIR *dir, double **raw, size_t *n)
{
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        const char *name = entry->d_name;
        size_t len = strlen(name), k;
        if (len < 5 || strcmp(name + len - 4, ".csv") != 0)
            continue;
        *n = load(name, raw);
        /* the two recordings kept in their sources' units, gauss */
        if (strstr(name, "ck_explorer") != NULL || strstr(name, "sunsided") != NULL)
            for (k = 0; k < 3 * *n; k++)
                (*raw)[k] *= 1e5;
        return name;
    }
    return NULL;
}

/* The even and the odd rows of n readings, each n / 2 of them (malloc'd). */
static size_t split_rows(const double *raw, size_t n, double **even, double **odd)
{
    size_t half = n / 2, k;
    *even = malloc(3 * half * sizeof(double));
    *odd = malloc(3 * half * sizeof(double));
    assert_true(*even != NULL && *odd != NULL);
    for (k = 0; k < half; k++) {
        memcpy(*even + 3 * k, raw + 6 * k, 3 * sizeof(double));
        memcpy(*odd + 3 * k, raw + 6 * k + 3, 3 * sizeof(double));
    }
    return half;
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

/* The RMS distance of the readings from their centroid: a field for the
 * recordings that state none and that no relative fit accepts. */
static double spread_of(const double *raw, size_t n)
{
    double mean[3] = {0, 0, 0}, sum = 0.0;
    size_t k;
    int i;
    for (k = 0; k < n; k++)
        for (i = 0; i < 3; i++)
            mean[i] += raw[3 * k + i] / (double)n;
    for (k = 0; k < n; k++)
        for (i = 0; i < 3; i++)
            sum += (raw[3 * k + i] - mean[i]) * (raw[3 * k + i] - mean[i]);
    return sqrt(sum / (double)n);
}

static double held_out(const fluxcal_params *p, const double *odd, size_t n, double field)
{
    fluxcal_figures fig;
    fluxcal_figures_init(&fig, FLUXCAL_FIGURES_VERSION);
    assert_status(fluxcal_evaluate(p, n, odd, NULL, field, &fig), FLUXCAL_OK);
    return fig.residual_rms_nT;
}

/* Every recording, fitted on its even rows by the online filter and the
 * batch fit with the same field (the stated one, else the batch fit's
 * relative radius): where the batch fit accepts, the filter accepts and
 * its held-out modulus error is within 1.5x the batch fit's; where the
 * batch fit refuses, so does the filter. */
static void test_filter_against_batch_on_every_recording(void **state)
{
    DIR *dir = opendir(FLUXCAL_REALDATA_DIR);
    const char *name;
    double *raw = NULL;
    size_t n;
    int files = 0, compared = 0;
    (void)state;
    if (dir == NULL)
        skip();
    while ((name = next_recording(dir, &raw, &n)) != NULL) {
        size_t half;
        double *even, *odd, field, batch_error, ekf_error;
        fluxcal_calibrate_result batch, ekf;
        int rc_batch, rc_ekf;
        assert_true(n >= 20);
        half = split_rows(raw, n, &even, &odd);
        field = TYREX_FIELD_NT;
        if (strncmp(name, "tyrex", 5) != 0)
            field =
                calibrate(FLUXCAL_METHOD_BATCH, 0.0, half, even, NULL, 0.0, &batch) == FLUXCAL_OK
                    ? batch.field_nT
                    : spread_of(even, half);
        rc_batch = calibrate(FLUXCAL_METHOD_BATCH, field, half, even, NULL, 0.0, &batch);
        rc_ekf = calibrate(FLUXCAL_METHOD_EKF, field, half, even, NULL, 0.0, &ekf);
        files++;
        if (rc_batch == FLUXCAL_OK && rc_ekf == FLUXCAL_ERR_OUTLIERS) {
            /* A recording of several regimes (a phone that recalibrated
             * itself on the way): the batch fit's compromise describes them
             * all equally badly, while the filter locks onto one and then
             * gates more than a quarter of the readings; it refuses rather
             * than describe a part as the whole. */
            print_message("%s: the filter gated %zu of %zu readings and refuses; the batch fit "
                          "compromises, sigma %.0f nT\n",
                          name, ekf.outliers, half, batch.sigma_nT);
            assert_true(4 * ekf.outliers > half);
        } else if (rc_batch == FLUXCAL_OK) {
            if (rc_ekf != FLUXCAL_OK) {
                print_error("%s: the batch fit accepts, the filter says %s\n", name,
                            fluxcal_strerror(rc_ekf));
                fail();
            }
            batch_error = held_out(&batch.params, odd, half, field);
            ekf_error = held_out(&ekf.params, odd, half, field);
            print_message("%s: held-out modulus RMS, batch %.1f nT, filter %.1f nT (%.3fx); "
                          "filter refused %zu, handover at %zu, consistency %.2f\n",
                          name, batch_error, ekf_error, ekf_error / batch_error, ekf.refused,
                          ekf.handover, ekf.consistency);
            assert_true(ekf_error <= 1.5 * batch_error);
            compared++;
        } else {
            print_message("%s: refused by both (%s)\n", name, fluxcal_strerror(rc_batch));
            /* (the files of a phone's own bias estimates are no readings: 417 000 nT
             * against a 47 000 nT field is refused for its size) */
            assert_true(rc_batch == FLUXCAL_ERR_UNOBSERVABLE || rc_batch == FLUXCAL_ERR_OUTLIERS ||
                        rc_batch == FLUXCAL_ERR_UNIT_MISMATCH);
            assert_int_equal(rc_ekf, rc_batch);
        }
        free(even);
        free(odd);
        free(raw);
    }
    closedir(dir);
    if (files == 0)
        skip();
    assert_true(compared >= 10);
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

/* Real recordings with spikes injected into 2 % of their readings (one
 * axis, 20 to 200 times the recording's noise): the robust fit names every
 * one that shows, and its held-out error is within 1.25x the fit of the
 * recording as it was; keeping them, it is far worse. */
static void test_injected_spikes_are_set_aside(void **state)
{
    static const char *const names[] = {"bazhin_mag_out.csv", "freeimucal_mag_data.csv",
                                        "tyrex_calib_mag_Nexus5_d2.csv"};
    size_t f, found = 0;
    (void)state;
    for (f = 0; f < sizeof names / sizeof names[0]; f++) {
        double *raw = NULL, *even, *odd, field, clean_error, robust_error, keep_error;
        fluxcal_calibrate_result clean, spiky, keep;
        fluxcal_calibrate_options o;
        size_t n = load(names[f], &raw), half, k, *list, count = 0, spikes = 0;
        unsigned long state_rng = 12345;
        int rc;
        if (n == 0)
            continue;
        found++;
        half = split_rows(raw, n, &even, &odd);
        field = strncmp(names[f], "tyrex", 5) == 0 ? TYREX_FIELD_NT : 0.0;
        assert_status(calibrate(FLUXCAL_METHOD_BATCH, field, half, even, NULL, 0.0, &clean),
                      FLUXCAL_OK);
        field = clean.field_nT;
        clean_error = held_out(&clean.params, odd, half, field);
        for (k = 25; k < half; k += 50) {
            /* a small linear congruential generator: the same spikes anywhere */
            double size;
            state_rng = state_rng * 1103515245ul + 12345ul;
            size = clean.sigma_nT * (20.0 + 180.0 * (double)(state_rng >> 16 & 0x7fff) / 32767.0);
            even[3 * k + (state_rng >> 8) % 3] += state_rng & 1 ? size : -size;
            spikes++;
        }
        assert_status(calibrate(FLUXCAL_METHOD_BATCH, field, half, even, NULL, 0.0, &spiky),
                      FLUXCAL_OK);
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        o.field_nT = field;
        o.keep_outliers = 1;
        rc = calibrate_with(&o, half, even, NULL, &keep);
        /* keeping them, the fit is far worse, or sees nothing it can trust */
        assert_true(rc == FLUXCAL_OK || rc == FLUXCAL_ERR_UNOBSERVABLE);
        robust_error = held_out(&spiky.params, odd, half, field);
        keep_error = rc == FLUXCAL_OK ? held_out(&keep.params, odd, half, field) : HUGE_VAL;
        list = malloc((spiky.outliers + 1) * sizeof *list);
        assert_non_null(list);
        assert_status(
            fluxcal_calibrate_outliers(&spiky, half, even, NULL, list, spiky.outliers, &count),
            FLUXCAL_OK);
        for (k = 25; k < half; k += 50) {
            /* named when it moved the corrected modulus by 10 sigma (one
             * across the field moves it by only size^2 / 2|B|) */
            double before[3], after[3];
            size_t i = 0;
            assert_status(fluxcal_correct(&clean.params, raw + 6 * k, before), FLUXCAL_OK);
            assert_status(fluxcal_correct(&clean.params, even + 3 * k, after), FLUXCAL_OK);
            if (fabs(sqrt(after[0] * after[0] + after[1] * after[1] + after[2] * after[2]) -
                     sqrt(before[0] * before[0] + before[1] * before[1] + before[2] * before[2])) <
                10.0 * clean.sigma_nT)
                continue;
            while (i < count && list[i] < k)
                i++;
            assert_true(i < count && list[i] == k);
        }
        print_message("%s: %zu spikes in %zu readings, %zu set aside; held-out modulus RMS "
                      "%.4g nT clean, %.4g nT robust, %.4g nT keeping them\n",
                      names[f], spikes, half, count, clean_error, robust_error, keep_error);
        assert_true(robust_error <= 1.25 * clean_error);
        assert_true(keep_error > 1.5 * clean_error);
        free(list);
        free(even);
        free(odd);
        free(raw);
    }
    if (found == 0)
        skip();
}

/* The case: a real 16 000-reading recording with one reading at 15
 * times the field. 1.1 refused it (the attitudes "do not determine" the
 * parameters); the robust fit sets that reading aside and gives the fit
 * without it. */
static void test_one_wild_reading_in_a_real_recording(void **state)
{
    double *raw = NULL, x_clean[9], x_wild[9];
    size_t n = load("freeimucal_Officemag.csv", &raw), k;
    fluxcal_calibrate_result clean, wild;
    (void)state;
    if (n == 0)
        skip();
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, 0.0, n, raw, NULL, 0.0, &clean), FLUXCAL_OK);
    for (k = 0; k < 3; k++)
        raw[3 * 7000 + k] *= 15.0 * clean.field_nT /
                             sqrt(raw[3 * 7000] * raw[3 * 7000] + raw[3 * 7001] * raw[3 * 7001] +
                                  raw[3 * 7002] * raw[3 * 7002]);
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, clean.field_nT, n, raw, NULL, 0.0, &wild),
                  FLUXCAL_OK);
    print_message("one reading at 15 fields: coverage %.2f (clean %.2f), %zu set aside (clean "
                  "%zu)\n",
                  wild.coverage, clean.coverage, wild.outliers, clean.outliers);
    assert_true(wild.coverage == clean.coverage);
    assert_true(wild.outliers >= clean.outliers + 1);
    fluxcal_params_to_vector(&clean.params, x_clean);
    fluxcal_params_to_vector(&wild.params, x_wild);
    for (k = 0; k < 9; k++)
        assert_true(fabs(x_wild[k] - x_clean[k]) <= 0.5 * clean.stddev[k]);
    free(raw);
}

/* The stated uncertainty holds on real recordings: on each one the batch
 * fit accepts, the first and the second half of the readings (in time)
 * are fitted apart, with the whole recording's field; the difference of
 * their biases over the combined stated 1-sigma has an RMS over the
 * recordings and axes between 0.5 and 2. (White-noise 1-sigma values put
 * it at 2 to 28 on these recordings: their residuals are correlated in
 * time.) */
static void test_halves_agree_within_their_uncertainty(void **state)
{
    DIR *dir = opendir(FLUXCAL_REALDATA_DIR);
    const char *name;
    double sum_sq = 0.0, *raw = NULL;
    size_t terms = 0, n;
    (void)state;
    if (dir == NULL)
        skip();
    while ((name = next_recording(dir, &raw, &n)) != NULL) {
        size_t half;
        double field, file_sq = 0.0;
        fluxcal_calibrate_result whole, first, second;
        int i;
        field = strncmp(name, "tyrex", 5) == 0 ? TYREX_FIELD_NT : 0.0;
        half = n / 2;
        if (calibrate(FLUXCAL_METHOD_BATCH, field, n, raw, NULL, 0.0, &whole) != FLUXCAL_OK ||
            calibrate(FLUXCAL_METHOD_BATCH, whole.field_nT, half, raw, NULL, 0.0, &first) !=
                FLUXCAL_OK ||
            calibrate(FLUXCAL_METHOD_BATCH, whole.field_nT, n - half, raw + 3 * half, NULL, 0.0,
                      &second) != FLUXCAL_OK) {
            free(raw);
            continue;
        }
        for (i = 0; i < 3; i++) {
            double z =
                (first.params.bias_nT[i] - second.params.bias_nT[i]) /
                sqrt(first.stddev[i] * first.stddev[i] + second.stddev[i] * second.stddev[i]);
            file_sq += z * z;
            sum_sq += z * z;
            terms++;
        }
        print_message("%s: halves differ by %.2f combined sigma (RMS over axes); widening %.2f "
                      "and %.2f\n",
                      name, sqrt(file_sq / 3.0), first.correlation_widening,
                      second.correlation_widening);
        free(raw);
    }
    closedir(dir);
    if (terms == 0)
        skip();
    print_message("RMS over %zu recordings and axes: %.3f\n", terms / 3,
                  sqrt(sum_sq / (double)terms));
    assert_true(sqrt(sum_sq / (double)terms) >= 0.5 && sqrt(sum_sq / (double)terms) <= 2.0);
}

/* The record's own halves check (record version 2) on every recording the
 * batch fit accepts: the normalised differences have an RMS between 0.5
 * and 2 over the recordings, and a recording with one beyond 3 sigma
 * carries the drift warning. */
static void test_recorded_halves(void **state)
{
    DIR *dir = opendir(FLUXCAL_REALDATA_DIR);
    const char *name;
    double sum_sq = 0.0, *raw = NULL;
    size_t terms = 0, n, drifting = 0;
    (void)state;
    if (dir == NULL)
        skip();
    while ((name = next_recording(dir, &raw, &n)) != NULL) {
        fluxcal_calibrate_result r;
        double field = strncmp(name, "tyrex", 5) == 0 ? TYREX_FIELD_NT : 0.0, worst = 0.0;
        int i;
        if (calibrate(FLUXCAL_METHOD_BATCH, field, n, raw, NULL, 0.0, &r) == FLUXCAL_OK &&
            r.calibration.has_halves) {
            for (i = 0; i < 9; i++) {
                double z = r.calibration.halves_sigmas[i];
                sum_sq += z * z;
                terms++;
                worst = fmax(worst, fabs(z));
            }
            assert_int_equal(worst > 3.0, (r.warnings & FLUXCAL_WARN_DRIFT) != 0);
            drifting += worst > 3.0;
            print_message("%s: halves worst %.2f sigma%s\n", name, worst,
                          worst > 3.0 ? " (drift warned)" : "");
        }
        free(raw);
    }
    closedir(dir);
    if (terms == 0)
        skip();
    print_message("RMS over %zu recordings and parameters: %.3f; %zu warned of drift\n", terms / 9,
                  sqrt(sum_sq / (double)terms), drifting);
    assert_true(sqrt(sum_sq / (double)terms) >= 0.5 && sqrt(sum_sq / (double)terms) <= 2.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nexus5),
        cmocka_unit_test(test_iphone4s),
        cmocka_unit_test(test_filter_against_batch_on_every_recording),
        cmocka_unit_test(test_recorded_halves),
        cmocka_unit_test(test_injected_spikes_are_set_aside),
        cmocka_unit_test(test_one_wild_reading_in_a_real_recording),
        cmocka_unit_test(test_halves_agree_within_their_uncertainty),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
