/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The calibration pipeline (fluxcal_calibrate, fluxcal_evaluate): its
 * contract, its figures, and uncertainty that holds for the readings as
 * they are (repeated rows, few readings). */
#include "support.h"

static void test_contract(void **state)
{
    fluxcal_sim_options so = sim_defaults(3, 80);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    char ws[64];
    (void)state;
    assert_status(fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION + 1),
                  FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_calibrate_result_init(&r, 0), FLUXCAL_ERR_VERSION);
    assert_true(fluxcal_calibrate_workspace_size() >= fluxcal_fit_workspace_size());
    assert_true(fluxcal_calibrate_workspace_size() >= fluxcal_ekf_workspace_size());
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(&o, run.n, run.raw, NULL, ws, sizeof ws, &r),
                  FLUXCAL_ERR_WORKSPACE_TOO_SMALL);
    assert_status(calibrate(FLUXCAL_METHOD_EKF, 0.0, run.n, run.raw, NULL, 0.0, &r),
                  FLUXCAL_ERR_NO_FIELD);
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, 50000.0, 9, run.raw, NULL, 0.0, &r),
                  FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_int_equal(r.unobservable, FLUXCAL_PARAM_ALL);
    assert_status(calibrate(7, 50000.0, run.n, run.raw, NULL, 0.0, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, -1.0, run.n, run.raw, NULL, 0.0, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    /* relative: the batch fit says so */
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, 0.0, run.n, run.raw, NULL, 0.0, &r), FLUXCAL_OK);
    assert_int_equal(r.reference, FLUXCAL_REFERENCE_RELATIVE);
    assert_true(r.warnings & FLUXCAL_WARN_RELATIVE);
    /* a noise given and exceeded by the residuals is said */
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, 50000.0, run.n, run.raw, NULL, 0.2, &r),
                  FLUXCAL_OK);
    assert_true(r.warnings & FLUXCAL_WARN_NOISE_ABOVE_SIGMA);
    assert_near(r.sigma_nT, 0.2, 0.0);
    assert_near(r.noise_dof, 0.0, 0.0);
    sim_run_free(&run);
}

/* The figures are the same whichever way they are asked for, and
 * fluxcal_evaluate refuses what it cannot measure. */
static void test_figures(void **state)
{
    fluxcal_sim_options so = sim_defaults(4, 200);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_result r;
    fluxcal_figures fig;
    double bad_ref[200];
    size_t k;
    (void)state;
    assert_status(calibrate(FLUXCAL_METHOD_BATCH, 50000.0, run.n, run.raw, NULL, 0.0, &r),
                  FLUXCAL_OK);
    assert_status(fluxcal_figures_init(&fig, 9), FLUXCAL_ERR_VERSION);
    fluxcal_figures_init(&fig, FLUXCAL_FIGURES_VERSION);
    assert_status(fluxcal_evaluate(&r.params, run.n, run.raw, NULL, 50000.0, &fig), FLUXCAL_OK);
    assert_true(fig.raw_rms_nT == r.raw_rms_nT);
    assert_true(fig.residual_rms_nT == r.residual_rms_nT);
    assert_true(fig.coverage == r.coverage && fig.coverage_raw == r.coverage_raw);
    assert_true(r.residual_rms_nT < 1.5 && r.raw_rms_nT > 50.0);
    assert_status(fluxcal_evaluate(&r.params, run.n, run.raw, NULL, 0.0, &fig),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_evaluate(&r.params, 0, run.raw, NULL, 50000.0, &fig),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    for (k = 0; k < 200; k++)
        bad_ref[k] = k == 17 ? -1.0 : 50000.0;
    assert_status(fluxcal_evaluate(&r.params, run.n, run.raw, bad_ref, 0.0, &fig),
                  FLUXCAL_ERR_BAD_REFERENCE);
    run.raw[3 * 5 + 1] = NAN;
    assert_status(fluxcal_evaluate(&r.params, run.n, run.raw, NULL, 50000.0, &fig),
                  FLUXCAL_ERR_NONFINITE);
    /* readings of absurd size do not overflow the figures */
    run.raw[3 * 5 + 1] = 1e300;
    assert_status(fluxcal_evaluate(&r.params, run.n, run.raw, NULL, 50000.0, &fig), FLUXCAL_OK);
    assert_true(isfinite(fig.raw_rms_nT) && fig.raw_rms_nT > 1e298);
    sim_run_free(&run);
}

/* A logger that writes each reading ten times (the sensor had not updated)
 * gives no more information than the readings once: the stated 1-sigma is
 * the once-only fit's, not 3.2 times smaller, and it is said. */
static void test_repeated_rows_do_not_shrink_sigma(void **state)
{
    fluxcal_sim_options so = sim_defaults(5, 80);
    sim_run run = sim_run_make(&so);
    double *tenfold = malloc(3 * 800 * sizeof(double));
    fluxcal_calibrate_result once, repeated;
    size_t k;
    int i, method;
    (void)state;
    assert_non_null(tenfold);
    for (k = 0; k < 800; k++)
        memcpy(tenfold + 3 * k, run.raw + 3 * (k / 10), 3 * sizeof(double));
    for (method = 0; method < 2; method++) {
        assert_status(calibrate(method, 50000.0, 80, run.raw, NULL, 0.0, &once), FLUXCAL_OK);
        assert_status(calibrate(method, 50000.0, 800, tenfold, NULL, 0.0, &repeated), FLUXCAL_OK);
        assert_int_equal(repeated.repeated, 720);
        assert_true(repeated.warnings & FLUXCAL_WARN_REPEATED);
        assert_false(once.warnings & FLUXCAL_WARN_REPEATED);
        for (i = 0; i < 9; i++) {
            double ratio = repeated.stddev[i] / once.stddev[i];
            if (!(ratio > 0.8 && ratio < 1.25)) {
                print_error("method %d, parameter %d: 1-sigma %.3g with the repeats, %.3g "
                            "without\n",
                            method, i, repeated.stddev[i], once.stddev[i]);
                fail();
            }
        }
    }
    free(tenfold);
    sim_run_free(&run);
}

/* With 10 to 20 readings the noise estimate has 1 to 11 degrees of
 * freedom; the stated 1-sigma must allow for that: of the parameters the
 * pipeline hands out, fewer than 1 % lie beyond 3 sigma (a normal's 0.27 %;
 * the first release, 9-21 %). */
static void test_few_readings_keep_three_sigma(void **state)
{
    static const size_t counts[] = {10, 11, 12, 15, 20};
    size_t c;
    (void)state;
    for (c = 0; c < sizeof counts / sizeof counts[0]; c++) {
        int beyond = 0, given = 0, refused = 0;
        unsigned long seed;
        for (seed = 1; seed <= 400; seed++) {
            fluxcal_sim_options so = sim_defaults(seed, counts[c]);
            sim_run run;
            fluxcal_calibrate_result r;
            double x[9], xt[9];
            int i;
            so.noise_nT = 20.0; /* a cheap sensor: the noise dominates */
            run = sim_run_make(&so);
            if (calibrate(FLUXCAL_METHOD_BATCH, so.field_nT, run.n, run.raw, NULL, 0.0, &r) !=
                FLUXCAL_OK) {
                refused++;
                sim_run_free(&run);
                continue;
            }
            fluxcal_params_to_vector(&r.params, x);
            fluxcal_params_to_vector(&so.truth, xt);
            for (i = 0; i < 9; i++) {
                beyond += fabs(x[i] - xt[i]) > 3.0 * r.stddev[i];
                given++;
            }
            sim_run_free(&run);
        }
        print_message("%zu readings: %d of %d parameters beyond 3 sigma (%.2f %%), %d of 400 "
                      "refused\n",
                      counts[c], beyond, given, given ? 100.0 * beyond / given : 0.0, refused);
        assert_true(100 * beyond < given || given == 0);
    }
}

/* A constant field that may lie off |B| at the site by field_sigma_nT
 * (a model's): fitted to fields off by that much, the scale factors' and
 * biases' errors over their stated 1-sigma have unit RMS, for both methods;
 * without it the stated 1-sigma misses the error by orders of magnitude. An
 * older options struct (version 2) knows nothing of it. */
static void test_field_uncertainty_holds(void **state)
{
    const double field_sigma = 150.0;
    int method;
    (void)state;
    for (method = 0; method < 2; method++) {
        double sum_sq = 0.0, sum_sq_plain = 0.0;
        int count = 0;
        unsigned long seed;
        for (seed = 1; seed <= 80; seed++) {
            fluxcal_sim_options so = sim_defaults(seed, 200);
            sim_run run = sim_run_make(&so);
            fluxcal_calibrate_options o;
            fluxcal_calibrate_result r, plain;
            /* off by +-1.5 sigma in turn: RMS 1.12 sigma, deterministic */
            double off = field_sigma * (seed % 2 ? 1.5 : -0.5);
            double x[9], xt[9];
            int i;
            fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
            o.method = method;
            o.field_nT = so.field_nT + off;
            assert_status(calibrate_with(&o, run.n, run.raw, NULL, &plain), FLUXCAL_OK);
            o.field_sigma_nT = field_sigma;
            assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_OK);
            fluxcal_params_to_vector(&r.params, x);
            fluxcal_params_to_vector(&so.truth, xt);
            for (i = 3; i < 6; i++) {
                double e = (x[i] - xt[i]) / r.stddev[i];
                sum_sq += e * e;
                e = (x[i] - xt[i]) / plain.stddev[i];
                sum_sq_plain += e * e;
                count++;
            }
            for (i = 6; i < 9; i++) /* the angles do not depend on the field */
                assert_near(r.stddev[i], plain.stddev[i], 1e-12 * plain.stddev[i] + 1e-300);
            sim_run_free(&run);
        }
        print_message("method %d: RMS scale error / sigma %.2f with the field's uncertainty, "
                      "%.0f without\n",
                      method, sqrt(sum_sq / count), sqrt(sum_sq_plain / count));
        /* sqrt((1.5^2 + 0.5^2) / 2) = 1.12 from the field, on top of the fit's own */
        assert_true(sqrt(sum_sq / count) > 0.8 && sqrt(sum_sq / count) < 1.4);
        assert_true(sqrt(sum_sq_plain / count) > 10.0);
    }
    {
        fluxcal_calibrate_options o;
        fluxcal_calibrate_result r;
        fluxcal_sim_options so = sim_defaults(3, 80);
        sim_run run = sim_run_make(&so);
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        o.field_nT = 50000.0;
        o.field_sigma_nT = -1.0;
        assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
        o.field_sigma_nT = NAN;
        assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_ERR_NONFINITE);
        /* version 2: the struct ends before field_sigma_nT; what lies beyond is not read */
        assert_status(fluxcal_calibrate_options_init(&o, 2), FLUXCAL_OK);
        o.field_nT = 50000.0;
        o.field_sigma_nT = NAN;
        assert_status(calibrate_with(&o, run.n, run.raw, NULL, &r), FLUXCAL_OK);
        sim_run_free(&run);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_contract),
        cmocka_unit_test(test_figures),
        cmocka_unit_test(test_repeated_rows_do_not_shrink_sigma),
        cmocka_unit_test(test_few_readings_keep_three_sigma),
        cmocka_unit_test(test_field_uncertainty_holds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
