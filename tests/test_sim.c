/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The simulated sensor. */
#include "support.h"

static void test_defaults_are_the_papers(void **state)
{
    fluxcal_sim_options o;
    (void)state;
    assert_status(fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION), FLUXCAL_OK);
    assert_int_equal(o.count, 80);
    assert_near(o.field_nT, 50000.0, 0.0);
    assert_near(o.noise_nT, 1.0, 0.0);
    assert_near(o.drift_nT, 0.0, 0.0);
    assert_near(o.truth.nonorth_rad[0], 0.15 * DEG, 1e-15);
    assert_near(o.truth.nonorth_rad[1], 0.08 * DEG, 1e-15);
    assert_near(o.truth.nonorth_rad[2], -0.03 * DEG, 1e-15);
    assert_near(o.truth.scale[0], 1.002, 0.0);
    assert_near(o.truth.scale[1], 1.001, 0.0);
    assert_near(o.truth.scale[2], 0.998, 0.0);
    assert_near(o.truth.bias_nT[0], 53.0, 0.0);
    assert_near(o.truth.bias_nT[1], 26.0, 0.0);
    assert_near(o.truth.bias_nT[2], 81.0, 0.0);
}

static void test_seed_determines_the_run(void **state)
{
    fluxcal_sim_options a = sim_defaults(42, 200), c = sim_defaults(43, 200);
    sim_run r1 = sim_run_make(&a), r2 = sim_run_make(&a), r3 = sim_run_make(&c);
    (void)state;
    assert_memory_equal(r1.raw, r2.raw, 3 * 200 * sizeof(double));
    assert_memory_not_equal(r1.raw, r3.raw, 3 * 200 * sizeof(double));
    sim_run_free(&r1);
    sim_run_free(&r2);
    sim_run_free(&r3);
}

/* Chunked reads and the optional outputs do not change the readings. */
static void test_reads_are_consistent(void **state)
{
    fluxcal_sim_options o = sim_defaults(5, 100);
    sim_run whole = sim_run_make(&o);
    char *ws = malloc(fluxcal_sim_workspace_size());
    fluxcal_sim *sim;
    double raw[300], t[100];
    size_t got, total = 0;
    (void)state;
    assert_status(fluxcal_sim_init(ws, fluxcal_sim_workspace_size(), &o, &sim), FLUXCAL_OK);
    while (total < 100) {
        assert_status(fluxcal_sim_read(sim, 7, raw + 3 * total, NULL, t + total, NULL, &got),
                      FLUXCAL_OK);
        assert_true(got > 0);
        total += got;
    }
    assert_memory_equal(raw, whole.raw, sizeof raw);
    assert_near(t[0], 0.0, 0.0);
    assert_near(t[99], 99.0 / o.rate_hz, 1e-12);
    /* the run is over */
    assert_status(fluxcal_sim_read(sim, 7, raw, NULL, NULL, NULL, &got), FLUXCAL_OK);
    assert_int_equal(got, 0);
    free(ws);
    sim_run_free(&whole);
}

static void test_drift_and_reference(void **state)
{
    fluxcal_sim_options o = sim_defaults(9, 101);
    sim_run run;
    size_t k;
    (void)state;
    o.drift_nT = 300.0;
    run = sim_run_make(&o);
    assert_near(run.reference[0], 50000.0, 0.0);
    assert_near(run.reference[50], 50150.0, 1e-9);
    assert_near(run.reference[100], 50300.0, 1e-9);
    for (k = 0; k < run.n; k++) {
        const double *b = run.truth + 3 * k;
        assert_near(sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]), run.reference[k], 1e-8);
    }
    sim_run_free(&run);
}

/* Readings corrected with the true parameters differ from the true field by
 * Gaussian noise of the configured sigma on each axis. */
static void test_noise_statistics(void **state)
{
    enum { N = 30000 };
    fluxcal_sim_options o = sim_defaults(3, N);
    sim_run run;
    double *u = malloc(3 * N * sizeof(double)), sum = 0.0, sum_sq = 0.0, ref_sq = 0.0;
    size_t k;
    (void)state;
    o.noise_nT = 2.5;
    o.reference_noise_nT = 0.5;
    o.truth.bias_nT[2] = -30000.0;
    run = sim_run_make(&o);
    assert_status(fluxcal_correct_n(&o.truth, N, run.raw, u), FLUXCAL_OK);
    for (k = 0; k < 3 * N; k++) {
        double e = u[k] - run.truth[k];
        sum += e;
        sum_sq += e * e;
    }
    for (k = 0; k < N; k++)
        ref_sq += (run.reference[k] - o.field_nT) * (run.reference[k] - o.field_nT);
    /* mean 0 within 5 standard errors; sigma within 3 % (sd of the estimate ~0.4 %) */
    assert_near(sum / (3.0 * N), 0.0, 5.0 * 2.5 / sqrt(3.0 * N));
    assert_near(sqrt(sum_sq / (3.0 * N)), 2.5, 0.03 * 2.5);
    assert_near(sqrt(ref_sq / N), 0.5, 0.03 * 0.5);
    free(u);
    sim_run_free(&run);
}

/* Uniform attitudes: every coverage cell is reached and the directions average out. */
static void test_attitudes_are_uniform(void **state)
{
    fluxcal_sim_options o = sim_defaults(12, 5000);
    sim_run run;
    double mean[3] = {0.0, 0.0, 0.0}, fraction;
    fluxcal_params identity;
    size_t k;
    int i;
    (void)state;
    run = sim_run_make(&o);
    for (k = 0; k < run.n; k++)
        for (i = 0; i < 3; i++)
            mean[i] += run.truth[3 * k + i] / o.field_nT / (double)run.n;
    for (i = 0; i < 3; i++) /* sd of the mean ~ 1/sqrt(3 n) = 0.008 */
        assert_near(mean[i], 0.0, 0.04);
    fluxcal_params_identity(&identity);
    assert_status(fluxcal_coverage(&identity, run.n, run.truth, &fraction), FLUXCAL_OK);
    assert_near(fraction, 1.0, 0.0);
    sim_run_free(&run);
}

static void test_bad_options(void **state)
{
    char *ws = malloc(fluxcal_sim_workspace_size());
    size_t size = fluxcal_sim_workspace_size();
    fluxcal_sim *sim;
    fluxcal_sim_options o;
    (void)state;
    o = sim_defaults(1, 0);
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = sim_defaults(1, 10);
    o.field_nT = 0.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = sim_defaults(1, 10);
    o.drift_nT = -60000.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = sim_defaults(1, 10);
    o.noise_nT = -1.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = sim_defaults(1, 10);
    o.rate_hz = NAN;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_NONFINITE);
    o = sim_defaults(1, 10);
    o.truth.scale[0] = 0.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_BAD_PARAMS);
    o = sim_defaults(1, 10);
    o.version = 0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_sim_init(ws, size, NULL, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_are_the_papers),
        cmocka_unit_test(test_seed_determines_the_run),
        cmocka_unit_test(test_reads_are_consistent),
        cmocka_unit_test(test_drift_and_reference),
        cmocka_unit_test(test_noise_statistics),
        cmocka_unit_test(test_attitudes_are_uniform),
        cmocka_unit_test(test_bad_options),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
