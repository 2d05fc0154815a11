/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch maximum-likelihood fit. */
#include "support.h"

static char *workspace(void)
{
    char *ws = malloc(fluxcal_fit_workspace_size());
    assert_non_null(ws);
    return ws;
}

static int run_fit(const fluxcal_fit_options *o, const sim_run *run, const double *reference,
                   fluxcal_fit_result *r)
{
    char *ws = workspace();
    int rc;
    fluxcal_fit_result_init(r, FLUXCAL_FIT_RESULT_VERSION);
    rc = fluxcal_fit(o, run->n, run->raw, reference, ws, fluxcal_fit_workspace_size(), r);
    free(ws);
    return rc;
}

static fluxcal_fit_options constant_field(double field)
{
    fluxcal_fit_options o;
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    o.field_nT = field;
    return o;
}

static void test_recovers_within_reported_covariance(void **state)
{
    unsigned long seed;
    (void)state;
    for (seed = 1; seed <= 20; seed++) {
        fluxcal_sim_options so = sim_defaults(seed, 300);
        sim_run run = sim_run_make(&so);
        fluxcal_fit_options o = constant_field(so.field_nT);
        fluxcal_fit_result r;
        assert_status(run_fit(&o, &run, NULL, &r), FLUXCAL_OK);
        assert_int_equal(r.reference, FLUXCAL_REFERENCE_CONSTANT);
        assert_int_equal(r.unobservable, 0);
        assert_int_equal(r.samples, 300);
        assert_true(r.stop == FLUXCAL_STOP_SMALL_STEP || r.stop == FLUXCAL_STOP_NO_IMPROVEMENT);
        /* 4.5 sigma over 9 x 20 parameters: a false alarm about once in 800 runs
         * of the suite were the seeds not fixed; with them it is deterministic. */
        assert_within_sigma(&so.truth, &r.params, r.covariance, 4.5);
        /* The residual is the sensor noise: sigma 1 nT along the field. */
        assert_near(r.residual_rms_nT, 1.0, 0.15);
        /* ... over 291 degrees of freedom, and corrected for the truncation
         * at the outlier level (4.6 sigma here: 6e-5) */
        assert_int_equal(r.outliers, 0);
        assert_near(r.sigma_nT, r.residual_rms_nT * sqrt(300.0 / 291.0), 1e-4);
        assert_true(r.raw_rms_nT > 50.0);
        assert_true(r.condition >= 1.0 && r.condition < 100.0);
        assert_true(r.coverage > 0.95);
        sim_run_free(&run);
    }
}

/* From nothing: scale +-10 %, angles +-5 deg, biases many times the field. */
static void test_converges_from_identity_for_large_errors(void **state)
{
    static const double signs[4][3] = {{1, 1, 1}, {-1, 1, -1}, {1, -1, -1}, {-1, -1, 1}};
    int c;
    (void)state;
    for (c = 0; c < 4; c++) {
        fluxcal_sim_options so = sim_defaults(100 + (unsigned long)c, 500);
        fluxcal_fit_options o;
        fluxcal_fit_result r;
        sim_run run;
        int i;
        for (i = 0; i < 3; i++) {
            so.truth.scale[i] = 1.0 + 0.10 * signs[c][i] * (i == 1 ? -1.0 : 1.0);
            so.truth.nonorth_rad[i] = 5.0 * DEG * signs[c][(i + 1) % 3];
            so.truth.bias_nT[i] = 400000.0 * signs[c][(i + 2) % 3] * (0.5 + 0.25 * i);
        }
        run = sim_run_make(&so);
        o = constant_field(so.field_nT);
        assert_status(run_fit(&o, &run, NULL, &r), FLUXCAL_OK);
        assert_within_sigma(&so.truth, &r.params, r.covariance, 4.5);
        assert_true(r.raw_rms_nT > 100000.0);
        assert_near(r.residual_rms_nT, 1.0, 0.15);
        sim_run_free(&run);
    }
}

/* The field drifts by 1000 nT during the run; a scalar reference tracks it.
 * Using the reference recovers the sensor; assuming a constant field does not. */
static void test_drifting_field_needs_the_reference(void **state)
{
    fluxcal_sim_options so = sim_defaults(7, 200);
    fluxcal_fit_options o;
    fluxcal_fit_result with_ref, without;
    sim_run run;
    double mean_ref = 0.0, worst = 0.0;
    size_t k;
    int i;
    (void)state;
    so.drift_nT = 1000.0;
    so.reference_noise_nT = 0.05;
    run = sim_run_make(&so);
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    assert_status(run_fit(&o, &run, run.reference, &with_ref), FLUXCAL_OK);
    assert_int_equal(with_ref.reference, FLUXCAL_REFERENCE_PER_SAMPLE);
    assert_within_sigma(&so.truth, &with_ref.params, with_ref.covariance, 4.5);
    for (i = 0; i < 3; i++)
        assert_near(with_ref.params.bias_nT[i], so.truth.bias_nT[i], 1.0);
    for (k = 0; k < run.n; k++)
        mean_ref += run.reference[k] / (double)run.n;
    assert_near(with_ref.field_nT, mean_ref, 1e-6);

    o = constant_field(mean_ref);
    assert_status(run_fit(&o, &run, NULL, &without), FLUXCAL_OK);
    for (i = 0; i < 3; i++) {
        double e = fabs(without.params.bias_nT[i] - so.truth.bias_nT[i]);
        worst = e > worst ? e : worst;
    }
    assert_true(worst > 10.0);
    assert_true(without.residual_rms_nT > 100.0);
    sim_run_free(&run);
}

/* No field known: shape and offsets are right, the overall scale is a convention. */
static void test_relative_calibration(void **state)
{
    fluxcal_sim_options so = sim_defaults(11, 400);
    fluxcal_fit_result r;
    sim_run run;
    double c;
    int i;
    (void)state;
    so.truth.bias_nT[0] = -300000.0;
    so.truth.bias_nT[1] = 150000.0;
    so.truth.bias_nT[2] = 420000.0;
    so.truth.scale[1] = 0.95;
    run = sim_run_make(&so);
    assert_status(run_fit(NULL, &run, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.reference, FLUXCAL_REFERENCE_RELATIVE);
    /* u_rel = c u: K_rel = K / c, b_rel = c b */
    c = so.truth.scale[0] / r.params.scale[0];
    assert_near(c, 1.0, 0.1);
    for (i = 0; i < 3; i++) {
        assert_near(so.truth.scale[i] / r.params.scale[i], c, 1e-4);
        assert_near(r.params.bias_nT[i], c * so.truth.bias_nT[i],
                    5.0 + 1e-4 * fabs(so.truth.bias_nT[i]));
        assert_near(r.params.nonorth_rad[i], so.truth.nonorth_rad[i], 5.0 * r.stddev[6 + i]);
    }
    /* the mean corrected modulus is the reported relative field */
    {
        double *u = malloc(3 * run.n * sizeof(double)), mean = 0.0;
        size_t k;
        assert_status(fluxcal_correct_n(&r.params, run.n, run.raw, u), FLUXCAL_OK);
        for (k = 0; k < run.n; k++)
            mean += sqrt(u[3 * k] * u[3 * k] + u[3 * k + 1] * u[3 * k + 1] +
                         u[3 * k + 2] * u[3 * k + 2]) /
                    (double)run.n;
        assert_near(mean, r.field_nT, 1e-6 * r.field_nT);
        free(u);
    }
    assert_near(r.field_nT, so.field_nT, 0.1 * so.field_nT);
    sim_run_free(&run);
}

static void test_given_noise_sets_the_covariance_scale(void **state)
{
    fluxcal_sim_options so = sim_defaults(5, 200);
    sim_run run = sim_run_make(&so);
    fluxcal_fit_options o = constant_field(so.field_nT);
    fluxcal_fit_result estimated, given;
    int i;
    (void)state;
    assert_status(run_fit(&o, &run, NULL, &estimated), FLUXCAL_OK);
    o.noise_nT = 2.0;
    assert_status(run_fit(&o, &run, NULL, &given), FLUXCAL_OK);
    assert_near(given.sigma_nT, 2.0, 0.0);
    assert_memory_equal(&given.params, &estimated.params, sizeof given.params);
    for (i = 0; i < 9; i++)
        assert_near(given.stddev[i] / estimated.stddev[i], 2.0 / estimated.sigma_nT, 1e-9);
    sim_run_free(&run);
}

static void test_iteration_limit(void **state)
{
    fluxcal_sim_options so = sim_defaults(21, 300);
    fluxcal_fit_options o;
    fluxcal_fit_result r;
    sim_run run;
    unsigned int needed;
    (void)state;
    /* The closed-form start sees only the mean of a per-sample reference,
     * so a field that drifts by 10 % leaves work for the iterations. */
    so.drift_nT = 5000.0;
    run = sim_run_make(&so);
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    assert_status(run_fit(&o, &run, run.reference, &r), FLUXCAL_OK);
    needed = r.iterations;
    assert_true(needed >= 2);
    o.max_iterations = needed - 1;
    assert_status(run_fit(&o, &run, run.reference, &r), FLUXCAL_ERR_NO_CONVERGENCE);
    assert_int_equal(r.stop, FLUXCAL_STOP_MAX_ITERATIONS);
    assert_int_equal(r.iterations, needed - 1);
    assert_status(fluxcal_params_check(&r.params), FLUXCAL_OK);
    sim_run_free(&run);
}

static void test_bad_input(void **state)
{
    fluxcal_sim_options so = sim_defaults(2, 50);
    sim_run run = sim_run_make(&so);
    fluxcal_fit_options o = constant_field(so.field_nT);
    fluxcal_fit_result r;
    char *ws = workspace();
    size_t size = fluxcal_fit_workspace_size();
    double saved;
    (void)state;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    assert_status(fluxcal_fit(&o, run.n, NULL, NULL, ws, size, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, NULL),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, NULL, size, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT);

    saved = run.raw[40];
    run.raw[40] = NAN;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r), FLUXCAL_ERR_NONFINITE);
    run.raw[40] = INFINITY;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r), FLUXCAL_ERR_NONFINITE);
    run.raw[40] = saved;

    run.reference[3] = 0.0;
    assert_status(fluxcal_fit(&o, run.n, run.raw, run.reference, ws, size, &r),
                  FLUXCAL_ERR_BAD_REFERENCE);
    run.reference[3] = -5.0;
    assert_status(fluxcal_fit(&o, run.n, run.raw, run.reference, ws, size, &r),
                  FLUXCAL_ERR_BAD_REFERENCE);
    run.reference[3] = NAN;
    assert_status(fluxcal_fit(&o, run.n, run.raw, run.reference, ws, size, &r),
                  FLUXCAL_ERR_NONFINITE);

    o.field_nT = -1.0;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o.field_nT = NAN;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r), FLUXCAL_ERR_NONFINITE);
    o = constant_field(so.field_nT);
    o.tolerance = 0.0;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o = constant_field(so.field_nT);
    o.max_iterations = 0;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o = constant_field(so.field_nT);
    o.version = 7;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r), FLUXCAL_ERR_VERSION);
    o = constant_field(so.field_nT);
    r.version = 0;
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, size, &r), FLUXCAL_ERR_VERSION);
    free(ws);
    sim_run_free(&run);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_within_reported_covariance),
        cmocka_unit_test(test_converges_from_identity_for_large_errors),
        cmocka_unit_test(test_drifting_field_needs_the_reference),
        cmocka_unit_test(test_relative_calibration),
        cmocka_unit_test(test_given_noise_sets_the_covariance_scale),
        cmocka_unit_test(test_iteration_limit),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
