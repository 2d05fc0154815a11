/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What fluxcal_calibrate() finds before the fit (options version 5): gross
 * readings that must not move the start, saturated axes, stray
 * temperatures, and readings in another unit than the field. Each case
 * failed in 1.5: refused for the wrong reason, or accepted with errors of
 * tens of sigma and no warning. */
#include "support.h"

/* The calibration of run's readings against 50000 nT. */
static int fit_run(size_t n, const double *raw, const double *t_C, fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.temperature_C = t_C;
    return calibrate_with(&o, n, raw, NULL, r);
}

/* One reading at 1e8 nT among 600 (a corrupted line): the fit is the
 * clean one's within its 1-sigma, and the reading is set aside, for the
 * batch fit and the filter. 1.5 refused it as unobservable ("8 % of the
 * sphere"). */
static void test_one_gross_reading_moves_nothing(void **state)
{
    fluxcal_sim_options so = sim_defaults(3, 600);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_result r;
    int method;
    (void)state;
    run.raw[3 * 19] = 1e8;
    for (method = 0; method < 2; method++) {
        assert_status(calibrate(method, 50000.0, run.n, run.raw, NULL, 0.0, &r), FLUXCAL_OK);
        assert_within_sigma(&so.truth, &r.params, r.covariance, 4.0);
        assert_true(r.outliers >= 1);
        assert_true(r.correlation_widening < 3.0);
    }
    /* a fifth of the readings such, however large */
    {
        size_t k;
        for (k = 0; k < 120; k++)
            run.raw[3 * (5 * k + 1)] = 1e8 * (1.0 + (double)k);
        assert_status(calibrate(0, 50000.0, run.n, run.raw, NULL, 0.0, &r), FLUXCAL_OK);
        assert_within_sigma(&so.truth, &r.params, r.covariance, 4.0);
        assert_true(r.outliers >= 120);
    }
    sim_run_free(&run);
}

/* bz clipped at +-35000 nT: 28 % of the readings. They are found, counted
 * per axis with the level, set aside and warned about, and kz comes out
 * within 4 sigma (1.5: 24 sigma off, "warnings none"). */
static void test_saturated_axis_is_set_aside(void **state)
{
    fluxcal_sim_options so = sim_defaults(5, 600);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_result r;
    size_t k, clipped = 0;
    (void)state;
    for (k = 0; k < run.n; k++)
        if (fabs(run.raw[3 * k + 2]) > 35000.0) {
            run.raw[3 * k + 2] = copysign(35000.0, run.raw[3 * k + 2]);
            clipped++;
        }
    assert_true(clipped > 100);
    assert_status(fit_run(run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated, clipped);
    assert_int_equal(r.calibration.saturated_axis[2], clipped);
    assert_int_equal(r.calibration.saturated_axis[0], 0);
    assert_near(r.calibration.saturation_high_nT[2], 35000.0, 0.0);
    assert_near(r.calibration.saturation_low_nT[2], -35000.0, 0.0);
    assert_false(r.calibration.screened_kept);
    assert_true(r.warnings & FLUXCAL_WARN_SATURATED);
    assert_int_equal(r.samples, run.n - clipped);
    assert_within_sigma(&so.truth, &r.params, r.covariance, 4.0);
    sim_run_free(&run);
}

/* The device's over-range flag sets a reading aside whatever its value;
 * asked to keep them, or without room in the workspace, they are kept and
 * it is said. */
static void test_over_range_flag_and_kept(void **state)
{
    fluxcal_sim_options so = sim_defaults(6, 300);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    unsigned char *flag = calloc(run.n, 1);
    size_t small = fluxcal_calibrate_workspace_size();
    void *ws = malloc(small);
    (void)state;
    assert_non_null(flag);
    assert_non_null(ws);
    flag[7] = flag[70] = flag[170] = 1;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.over_range = flag;
    assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated, 3);
    assert_int_equal(r.samples, run.n - 3);
    o.keep_saturated = 1;
    assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated, 3);
    assert_true(r.calibration.screened_kept);
    assert_int_equal(r.samples, run.n);
    /* with reference vectors, which the workspace's part does not hold */
    o.keep_saturated = 0;
    o.field_nT = 0.0;
    o.reference_vectors_nT = run.truth;
    assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated, 3);
    assert_true(r.calibration.screened_kept);
    assert_int_equal(r.samples, run.n);
    o.reference_vectors_nT = NULL;
    o.field_nT = 50000.0;
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(&o, run.n, run.raw, NULL, ws, small, &r), FLUXCAL_OK);
    assert_true(r.calibration.screened_kept && (r.warnings & FLUXCAL_WARN_SATURATED));
    free(ws);
    free(flag);
    sim_run_free(&run);
}

/* One 999 degC reading in a 0-50 degC cycle: set aside and counted; the
 * temperature terms stay within 4 sigma (1.5: 14-39 sigma off). */
static void test_stray_temperature_is_set_aside(void **state)
{
    enum { N = 3000 };
    static const double bias_tempco[3] = {1.5, -0.8, 0.6}, scale_tempco[3] = {3e-5, -2e-5, 1e-5};
    fluxcal_sim_options so = sim_defaults(21, N);
    fluxcal_sim_columns columns;
    fluxcal_sim *sim;
    fluxcal_calibrate_result *r = malloc(sizeof *r);
    double *raw = malloc(3 * N * sizeof *raw), *t_C = malloc(N * sizeof *t_C);
    void *ws = malloc(fluxcal_sim_workspace_size());
    size_t got;
    int i;
    (void)state;
    so.temperature_low_C = 0.0;
    so.temperature_high_C = 50.0;
    memcpy(so.bias_tempco_nT_per_K, bias_tempco, sizeof bias_tempco);
    memcpy(so.scale_tempco_per_K, scale_tempco, sizeof scale_tempco);
    assert_status(fluxcal_sim_init(ws, fluxcal_sim_workspace_size(), &so, &sim), FLUXCAL_OK);
    fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION);
    columns.raw_nT = raw;
    columns.temperature_C = t_C;
    assert_status(fluxcal_sim_read_columns(sim, N, &columns, &got), FLUXCAL_OK);
    t_C[1234] = 999.0;
    assert_status(fit_run(N, raw, t_C, r), FLUXCAL_OK);
    assert_int_equal(r->calibration.kind, FLUXCAL_KIND_THERMAL);
    assert_int_equal(r->calibration.temperature_outliers, 1);
    assert_true(r->warnings & FLUXCAL_WARN_TEMPERATURE_OUTLIERS);
    assert_true(r->calibration.temperature_range_C[1] < 50.1);
    for (i = 0; i < 3; i++) {
        assert_near(r->calibration.bias_tempco_nT_per_K[i], bias_tempco[i],
                    4.0 * r->calibration.thermal_stddev[i]);
        assert_near(r->calibration.scale_tempco_per_K[i], scale_tempco[i],
                    4.0 * r->calibration.thermal_stddev[3 + i]);
    }
    /* the clean cycle sets nothing aside */
    t_C[1234] = t_C[1233];
    assert_status(fit_run(N, raw, t_C, r), FLUXCAL_OK);
    assert_int_equal(r->calibration.temperature_outliers, 0);
    free(ws);
    free(raw);
    free(t_C);
    free(r);
}

/* Readings in uT against a field in nT, or a field 1000 times off: refused
 * with the ratio in the record (1.5 fitted scale factors near 0.001 or
 * 1000); with the unit said, fitted with a warning. A hard-iron offset of
 * twice the field is no unit problem. */
static void test_units_are_judged(void **state)
{
    fluxcal_sim_options so = sim_defaults(8, 300);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    double *scaled = malloc(3 * run.n * sizeof(double));
    size_t k;
    (void)state;
    assert_non_null(scaled);
    for (k = 0; k < 3 * run.n; k++)
        scaled[k] = run.raw[k] / 1000.0;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    assert_status(calibrate_with(&o, run.n, scaled, NULL, &r), FLUXCAL_ERR_UNIT_MISMATCH);
    assert_near(r.calibration.radius_ratio, 1e-3, 5e-5);
    o.field_nT = 50.0;
    assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_ERR_UNIT_MISMATCH);
    assert_near(r.calibration.radius_ratio, 1e3, 50.0);
    o.field_nT = 50000.0;
    o.unit_name = "nT";
    assert_status(calibrate_with(&o, run.n, scaled, NULL, &r), FLUXCAL_OK);
    assert_true(r.warnings & FLUXCAL_WARN_UNIT_MISMATCH);
    o.unit_name = NULL;
    for (k = 0; k < 3 * run.n; k++)
        scaled[k] = run.raw[k] + (k % 3 == 0 ? 100000.0 : 0.0);
    assert_status(calibrate_with(&o, run.n, scaled, NULL, &r), FLUXCAL_OK);
    assert_false(r.warnings & FLUXCAL_WARN_UNIT_MISMATCH);
    assert_near(r.params.bias_nT[0], so.truth.bias_nT[0] + 100000.0 / so.truth.scale[0], 5.0);
    free(scaled);
    sim_run_free(&run);
}

/* Options of version 4 are screened for nothing: their results are 1.5's. */
static void test_version_4_options_screen_nothing(void **state)
{
    fluxcal_sim_options so = sim_defaults(5, 300);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    size_t k;
    (void)state;
    for (k = 0; k < run.n; k++)
        if (fabs(run.raw[3 * k + 2]) > 48000.0)
            run.raw[3 * k + 2] = copysign(48000.0, run.raw[3 * k + 2]);
    assert_status(fluxcal_calibrate_options_init(&o, 4), FLUXCAL_OK);
    o.field_nT = 50000.0;
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    {
        size_t size = fluxcal_calibrate_workspace_size_for(&o, run.n);
        void *ws = malloc(size);
        assert_int_equal(size, fluxcal_calibrate_workspace_size());
        assert_status(fluxcal_calibrate(&o, run.n, run.raw, NULL, ws, size, &r), FLUXCAL_OK);
        free(ws);
    }
    assert_int_equal(r.calibration.saturated, 0);
    assert_int_equal(r.samples, run.n);
    sim_run_free(&run);
}

/* Readings on caps of 5 to 90 degrees: the filter is judged by the batch
 * fit's rule at its own estimate, after its widening, so it never accepts
 * what the batch fit refuses, and what it accepts holds its 1-sigma. */
static void test_filter_judged_as_the_batch_fit(void **state)
{
    enum { N = 600 };
    static double raw[3 * N];
    fluxcal_params truth;
    int cap;
    (void)state;
    fluxcal_params_paper_table1(&truth);
    for (cap = 5; cap <= 90; cap += 17) {
        fluxcal_calibrate_result batch, ekf;
        size_t k;
        srand((unsigned int)cap);
        for (k = 0; k < N; k++) {
            double psi = 14.0 * 3.14159265358979 * (double)k / N;
            double th = cap * DEG * sqrt((double)(k % 97) / 96.0), b[3];
            int i;
            b[0] = 50000.0 * sin(th) * cos(psi);
            b[1] = 50000.0 * sin(th) * sin(psi);
            b[2] = 50000.0 * cos(th);
            for (i = 0; i < 3; i++)
                b[i] += (double)rand() / RAND_MAX - 0.5;
            fluxcal_forward(&truth, b, raw + 3 * k);
        }
        int rc_batch = calibrate(FLUXCAL_METHOD_BATCH, 50000.0, N, raw, NULL, 0.0, &batch);
        if (calibrate(FLUXCAL_METHOD_EKF, 50000.0, N, raw, NULL, 0.0, &ekf) == FLUXCAL_OK) {
            assert_int_equal(rc_batch, FLUXCAL_OK);
            assert_within_sigma(&truth, &ekf.params, ekf.covariance, 4.5);
        }
    }
}

/* A field that drifts by 2 uT over a constant-field fit: the stated
 * uncertainty grows until the halves agree within it, or the drift is
 * said; without the drift the halves agree and nothing is said. */
static void test_drift_between_halves(void **state)
{
    fluxcal_sim_options so = sim_defaults(11, 600);
    sim_run run;
    fluxcal_calibrate_result r;
    (void)state;
    run = sim_run_make(&so);
    assert_status(fit_run(run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_true(r.calibration.has_halves);
    assert_false(r.warnings & FLUXCAL_WARN_DRIFT);
    sim_run_free(&run);
    so.drift_nT = 2000.0;
    run = sim_run_make(&so);
    assert_status(fit_run(run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_true(r.correlation_widening > 2.0);
    {
        int i, within = 1;
        for (i = 0; i < 9; i++)
            within &= fabs(r.calibration.halves_sigmas[i]) <= 3.0;
        assert_true(within || (r.warnings & FLUXCAL_WARN_DRIFT));
        assert_int_equal(!within, (r.warnings & FLUXCAL_WARN_DRIFT) != 0);
    }
    sim_run_free(&run);
}

/* Gross readings among the first the filter takes in, before it has a
 * solve to gate them by: its quadric stage is re-run without them, and the
 * estimate is the clean one's within its 1-sigma (1.5 refused a real
 * recording for two such spikes). */
static void test_filter_start_survives_early_spikes(void **state)
{
    fluxcal_sim_options so = sim_defaults(9, 3000);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_result r;
    size_t k;
    (void)state;
    run.raw[3 * 2] *= 4.0;
    run.raw[3 * 10 + 1] *= -3.0;
    for (k = 6; k < 40; k += 7)
        run.raw[3 * k] += 150000.0;
    assert_status(calibrate(FLUXCAL_METHOD_EKF, 50000.0, run.n, run.raw, NULL, 0.0, &r),
                  FLUXCAL_OK);
    assert_within_sigma(&so.truth, &r.params, r.covariance, 4.0);
    assert_true(r.outliers >= 7);
    sim_run_free(&run);
}

/* A phone's coarse steps (150 nT) leave many readings at each axis's
 * extreme level without any clipping: no saturation is called, and the fit
 * is within its 1-sigma. The same readings clipped at 40000 nT on by are
 * still found. */
static void test_coarse_steps_are_not_saturation(void **state)
{
    fluxcal_sim_options so = sim_defaults(9, 2000);
    sim_run run;
    fluxcal_calibrate_result r;
    size_t k, clipped = 0;
    (void)state;
    so.noise_nT = 45.0; /* 150 nT steps: the quantisation's own 1-sigma, 150 / sqrt(12) */
    run = sim_run_make(&so);
    for (k = 0; k < 3 * run.n; k++)
        run.raw[k] = 150.0 * floor(run.raw[k] / 150.0 + 0.5);
    assert_status(fit_run(run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated, 0);
    assert_false(r.warnings & FLUXCAL_WARN_SATURATED);
    assert_within_sigma(&so.truth, &r.params, r.covariance, 4.0);
    for (k = 0; k < run.n; k++)
        if (fabs(run.raw[3 * k + 1]) > 40000.0) {
            run.raw[3 * k + 1] = copysign(40000.0, run.raw[3 * k + 1]);
            clipped++;
        }
    assert_status(fit_run(run.n, run.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated_axis[1], clipped);
    assert_true(r.warnings & FLUXCAL_WARN_SATURATED);
    sim_run_free(&run);
}

/* A turn in the plane: z holds a handful of levels, each as full as the
 * next. Not saturation (before the pile-up rule, 115 of the 400 readings,
 * those at z's two extreme levels, were set aside as saturated). */
static void test_few_levels_are_not_saturation(void **state)
{
    double raw[3 * 400];
    fluxcal_calibrate_result r;
    fluxcal_calibrate_options o;
    size_t k;
    (void)state;
    for (k = 0; k < 400; k++) {
        double a = 2.0 * 3.14159265358979 * (double)k / 400.0;
        raw[3 * k] = 50500.0 * cos(a) + 300.0;
        raw[3 * k + 1] = 49500.0 * sin(a) - 200.0;
        raw[3 * k + 2] = 40.0 + 0.5 * ((double)(k % 7) - 3.0);
    }
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.model = FLUXCAL_MODEL_PLANAR_Z;
    assert_status(calibrate_with(&o, 400, raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.saturated, 0);
    assert_int_equal(r.samples, 400);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_one_gross_reading_moves_nothing),
        cmocka_unit_test(test_saturated_axis_is_set_aside),
        cmocka_unit_test(test_coarse_steps_are_not_saturation),
        cmocka_unit_test(test_few_levels_are_not_saturation),
        cmocka_unit_test(test_over_range_flag_and_kept),
        cmocka_unit_test(test_stray_temperature_is_set_aside),
        cmocka_unit_test(test_units_are_judged),
        cmocka_unit_test(test_version_4_options_screen_nothing),
        cmocka_unit_test(test_filter_judged_as_the_batch_fit),
        cmocka_unit_test(test_drift_between_halves),
        cmocka_unit_test(test_filter_start_survives_early_spikes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
