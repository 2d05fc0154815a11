/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Outliers and disturbances (fit.h, calibrate.h): clean readings keep
 * everything and today's accuracy; spikes, bursts and passing disturbances
 * neither pull the batch fit nor the filter; what was set aside is said, to
 * the reading; too much of it is a refusal. */
#include "support.h"

#include "scenario.h"

#define FIELD 50000.0

typedef struct acquisition {
    scenario s;
    scenario_run run;
} acquisition;

static acquisition acquire(uint64_t seed, size_t n, int order, double noise)
{
    acquisition a;
    scenario_rng rng;
    scenario_rng_seed(&rng, seed);
    a.s.n = n;
    a.s.order = order;
    a.s.field_nT = FIELD;
    a.s.drift_nT = 0.0;
    a.s.noise_nT = noise;
    a.s.reference_noise_nT = 0.0;
    scenario_random_truth(&rng, 3000.0, 0.05, 1.0 * DEG, &a.s.truth);
    assert_int_equal(scenario_make(&a.s, &rng, &a.run), 0);
    return a;
}

static int run(int method, int keep, size_t n, const double *raw, fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.method = method;
    o.field_nT = FIELD;
    o.keep_outliers = keep;
    return calibrate_with(&o, n, raw, NULL, r);
}

static double modulus(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static double true_modulus(const acquisition *a, const double *raw, size_t k)
{
    double u[3];
    assert_status(fluxcal_correct(&a->s.truth, raw + 3 * k, u), FLUXCAL_OK);
    return modulus(u);
}

static size_t *outlier_list(const fluxcal_calibrate_result *r, size_t n, const double *raw,
                            const double *reference)
{
    size_t *list = malloc((r->outliers + 1) * sizeof *list), count = 0;
    assert_non_null(list);
    assert_status(fluxcal_calibrate_outliers(r, n, raw, reference, list, r->outliers, &count),
                  FLUXCAL_OK);
    assert_int_equal(count, r->outliers);
    return list;
}

/* A's readings contaminated by `kind` (seeded by seed), and those it left
 * untouched, in order. */
typedef struct contaminated {
    double *dirty, *untouched;
    size_t untouched_n;
} contaminated;

static contaminated contaminate(const acquisition *a, int kind, uint64_t seed)
{
    contaminated d;
    scenario_rng rng;
    unsigned char *touched = calloc(a->run.n, 1);
    size_t k;
    d.dirty = malloc(3 * a->run.n * sizeof *d.dirty);
    d.untouched = malloc(3 * a->run.n * sizeof *d.untouched);
    d.untouched_n = 0;
    assert_true(d.dirty != NULL && d.untouched != NULL && touched != NULL);
    memcpy(d.dirty, a->run.raw, 3 * a->run.n * sizeof *d.dirty);
    scenario_rng_seed(&rng, seed);
    scenario_contaminate(kind, &a->s.truth, 1.0, &rng, a->run.n, d.dirty, touched);
    for (k = 0; k < a->run.n; k++)
        if (!touched[k])
            memcpy(d.untouched + 3 * d.untouched_n++, a->run.raw + 3 * k, 3 * sizeof(double));
    free(touched);
    return d;
}

static void contaminated_free(contaminated *d)
{
    free(d->dirty);
    free(d->untouched);
}

/* Every reading whose field modulus (the truth's correction) the
 * contamination moved by 10 sigma is named among r's outliers (a
 * disturbance across the field moves it by |d|^2 / 2|B|: a burst's
 * readings need not all be). */
static void assert_moved_named(const acquisition *a, const double *dirty,
                               const fluxcal_calibrate_result *r)
{
    size_t *list = outlier_list(r, a->run.n, dirty, NULL), i, j;
    for (i = 0, j = 0; i < a->run.n; i++)
        if (fabs(true_modulus(a, dirty, i) - true_modulus(a, a->run.raw, i)) > 10.0) {
            while (j < r->outliers && list[j] < i)
                j++;
            assert_true(j < r->outliers && list[j] == i);
        }
    free(list);
}

/* At 80 clean readings nothing is set aside in at least 99 % of runs, and
 * the calibration error is within 2 % of the fit that keeps everything. */
static void test_clean_readings_keep_everything(void **state)
{
    double robust_sq = 0.0, keep_sq = 0.0;
    size_t flagged = 0, seed, runs = 300;
    (void)state;
    for (seed = 1; seed <= runs; seed++) {
        acquisition a = acquire(seed, 80, SCENARIO_RANDOM, 1.0);
        fluxcal_calibrate_result robust, keep;
        assert_status(run(FLUXCAL_METHOD_BATCH, 0, a.run.n, a.run.raw, &robust), FLUXCAL_OK);
        assert_status(run(FLUXCAL_METHOD_BATCH, 1, a.run.n, a.run.raw, &keep), FLUXCAL_OK);
        assert_int_equal(keep.outliers, 0);
        assert_true(keep.outlier_limit_nT == 0.0);
        assert_true(robust.outlier_limit_nT > 4.0 * robust.sigma_nT / 1.04);
        flagged += robust.outliers > 0;
        if (robust.outliers == 0)
            assert_int_equal(robust.warnings & FLUXCAL_WARN_OUTLIERS, 0);
        robust_sq += pow(scenario_field_error(&a.s.truth, &robust.params, FIELD), 2);
        keep_sq += pow(scenario_field_error(&a.s.truth, &keep.params, FIELD), 2);
        scenario_run_free(&a.run);
    }
    print_message("clean, 80 readings: %zu of %zu runs set something aside; error ratio %.4f\n",
                  flagged, runs, sqrt(robust_sq / keep_sq));
    assert_true(100 * flagged <= runs);
    assert_true(fabs(sqrt(robust_sq / keep_sq) - 1.0) <= 0.02);
}

/* The cases, each against the same estimator on the readings the
 * contamination did not touch: the batch fit within 1.25x, the filter
 * within 2x, over 200 seeds (as bench_robust). */
static void test_contamination_does_not_pull(void **state)
{
    static const struct {
        const char *name;
        int order, kind;
    } cases[] = {{"spikes, random", SCENARIO_RANDOM, SCENARIO_SPIKES},
                 {"spikes, hand-turned", SCENARIO_WALK, SCENARIO_SPIKES},
                 {"burst", SCENARIO_WALK, SCENARIO_BURST},
                 {"passing disturbance", SCENARIO_WALK, SCENARIO_PASSING}};
    size_t c, seed;
    (void)state;
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double clean_sq[2] = {0, 0}, dirty_sq[2] = {0, 0}, keep_sq = 0.0, ratio[2];
        int m;
        for (seed = 1; seed <= 200; seed++) {
            acquisition a = acquire(9000 + 1000 * c + seed, 400, cases[c].order, 1.0);
            contaminated d = contaminate(&a, cases[c].kind, seed);
            fluxcal_calibrate_result r;
            for (m = 0; m < 2; m++) {
                assert_status(run(m, 0, d.untouched_n, d.untouched, &r), FLUXCAL_OK);
                clean_sq[m] += pow(scenario_field_error(&a.s.truth, &r.params, FIELD), 2);
                assert_status(run(m, 0, a.run.n, d.dirty, &r), FLUXCAL_OK);
                dirty_sq[m] += pow(scenario_field_error(&a.s.truth, &r.params, FIELD), 2);
                assert_true(r.warnings & FLUXCAL_WARN_OUTLIERS);
                if (m == FLUXCAL_METHOD_BATCH)
                    assert_moved_named(&a, d.dirty, &r);
            }
            assert_status(run(FLUXCAL_METHOD_BATCH, 1, a.run.n, d.dirty, &r), FLUXCAL_OK);
            keep_sq += pow(scenario_field_error(&a.s.truth, &r.params, FIELD), 2);
            contaminated_free(&d);
            scenario_run_free(&a.run);
        }
        for (m = 0; m < 2; m++)
            ratio[m] = sqrt(dirty_sq[m] / clean_sq[m]);
        print_message("%s: batch %.3f, filter %.3f, batch keeping everything %.3g\n", cases[c].name,
                      ratio[0], ratio[1], sqrt(keep_sq / clean_sq[0]));
        assert_true(ratio[0] <= 1.25);
        assert_true(ratio[1] <= 2.0);
        assert_true(sqrt(keep_sq / clean_sq[0]) > 10.0); /* the harm there was to prevent */
    }
}

/* A scalar reference has spikes of its own: a reference reading 2 uT off
 * is an outlier of the modulus residual |u| - |B_ref| like any other, named
 * and set aside, and the fit is the one without them. */
static void test_reference_spikes_are_set_aside(void **state)
{
    scenario s;
    scenario_rng rng;
    scenario_run run;
    fluxcal_calibrate_result clean, spiky;
    fluxcal_calibrate_options o;
    double x_clean[9], x_spiky[9];
    size_t k, *list;
    int i;
    (void)state;
    scenario_rng_seed(&rng, 4242);
    s.n = 400;
    s.order = SCENARIO_RASTER;
    s.field_nT = FIELD;
    s.drift_nT = 300.0;
    s.noise_nT = 1.0;
    s.reference_noise_nT = 0.1;
    scenario_random_truth(&rng, 500.0, 0.01, 0.5 * DEG, &s.truth);
    assert_int_equal(scenario_make(&s, &rng, &run), 0);
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.reference_noise_nT = 0.1;
    assert_status(calibrate_with(&o, run.n, run.raw, run.reference, &clean), FLUXCAL_OK);
    for (k = 13; k < run.n; k += 50)
        run.reference[k] += 2000.0;
    assert_status(calibrate_with(&o, run.n, run.raw, run.reference, &spiky), FLUXCAL_OK);
    assert_true(spiky.outliers >= 8);
    list = outlier_list(&spiky, run.n, run.raw, run.reference);
    for (k = 13, i = 0; k < run.n; k += 50) {
        while ((size_t)i < spiky.outliers && list[i] < k)
            i++;
        assert_true((size_t)i < spiky.outliers && list[i] == k);
    }
    free(list);
    fluxcal_params_to_vector(&clean.params, x_clean);
    fluxcal_params_to_vector(&spiky.params, x_spiky);
    for (i = 0; i < 9; i++)
        assert_true(fabs(x_spiky[i] - x_clean[i]) <= clean.stddev[i]);
    scenario_run_free(&run);
}

/* One reading at 15 fields among 400 decides neither the start, nor the
 * coverage, nor the verdict: the result is the fit without it. */
static void test_one_wild_reading_decides_nothing(void **state)
{
    acquisition a = acquire(77, 400, SCENARIO_WALK, 1.0);
    fluxcal_calibrate_result with, without;
    double x_with[9], x_without[9];
    int i;
    (void)state;
    assert_status(run(FLUXCAL_METHOD_BATCH, 0, a.run.n - 1, a.run.raw + 3, &without), FLUXCAL_OK);
    a.run.raw[0] = 15.0 * FIELD;
    a.run.raw[1] = -3.0 * FIELD;
    assert_status(run(FLUXCAL_METHOD_BATCH, 0, a.run.n, a.run.raw, &with), FLUXCAL_OK);
    assert_int_equal(with.outliers, 1 + without.outliers);
    assert_true(with.coverage == without.coverage);
    fluxcal_params_to_vector(&with.params, x_with);
    fluxcal_params_to_vector(&without.params, x_without);
    for (i = 0; i < 9; i++)
        assert_true(fabs(x_with[i] - x_without[i]) <= 1e-3 * without.stddev[i]);
    scenario_run_free(&a.run);
}

/* Sets of 20 000 readings, whose passes run on the fit's AVX kernels where
 * the processor has AVX (4096 readings and more) and on a working set of
 * every fifth: spikes and a passing disturbance are named and cost the
 * batch fit no more than 1.25x its error on the untouched readings. */
static void test_large_sets_set_aside_the_same(void **state)
{
    static const int kinds[] = {SCENARIO_SPIKES, SCENARIO_PASSING};
    size_t c, seed;
    (void)state;
    for (c = 0; c < sizeof kinds / sizeof kinds[0]; c++) {
        double clean_sq = 0.0, dirty_sq = 0.0;
        for (seed = 1; seed <= 6; seed++) {
            acquisition a = acquire(40000 + 100 * c + seed, 20000, SCENARIO_WALK, 1.0);
            contaminated d = contaminate(&a, kinds[c], seed);
            fluxcal_calibrate_result r;
            assert_status(run(FLUXCAL_METHOD_BATCH, 0, d.untouched_n, d.untouched, &r), FLUXCAL_OK);
            clean_sq += pow(scenario_field_error(&a.s.truth, &r.params, FIELD), 2);
            assert_status(run(FLUXCAL_METHOD_BATCH, 0, a.run.n, d.dirty, &r), FLUXCAL_OK);
            dirty_sq += pow(scenario_field_error(&a.s.truth, &r.params, FIELD), 2);
            assert_true(r.warnings & FLUXCAL_WARN_OUTLIERS);
            assert_moved_named(&a, d.dirty, &r);
            contaminated_free(&d);
            scenario_run_free(&a.run);
        }
        print_message("20 000 readings, %s: batch %.3f of its error on the untouched\n",
                      c == 0 ? "spikes" : "passing disturbance", sqrt(dirty_sq / clean_sq));
        assert_true(sqrt(dirty_sq / clean_sq) <= 1.25);
    }
}

/* A third of the readings 5 uT off: more than a quarter beyond the level is
 * a refusal, with the count, by both methods; keeping them fits them. */
static void test_too_many_outliers_is_a_refusal(void **state)
{
    acquisition a = acquire(5, 300, SCENARIO_RANDOM, 1.0);
    fluxcal_calibrate_result r;
    fluxcal_params identity;
    size_t k, count = 7;
    int m;
    (void)state;
    fluxcal_params_identity(&identity);
    for (k = 0; k < a.run.n; k += 3)
        a.run.raw[3 * k] += 5000.0;
    for (m = 0; m < 2; m++) {
        assert_status(run(m, 0, a.run.n, a.run.raw, &r), FLUXCAL_ERR_OUTLIERS);
        assert_true(4 * r.outliers > a.run.n);
        assert_memory_equal(&r.params, &identity, sizeof identity);
        assert_true(r.outlier_limit_nT == 0.0);
        assert_status(fluxcal_calibrate_outliers(&r, a.run.n, a.run.raw, NULL, NULL, 0, &count),
                      FLUXCAL_OK);
        assert_int_equal(count, 0);
    }
    assert_status(run(FLUXCAL_METHOD_BATCH, 1, a.run.n, a.run.raw, &r), FLUXCAL_OK);
    assert_true(r.sigma_nT > 500.0); /* and says how badly they fit */
    scenario_run_free(&a.run);
}

static void test_outlier_list_contract(void **state)
{
    acquisition a = acquire(11, 300, SCENARIO_RANDOM, 1.0);
    fluxcal_calibrate_result r, v1;
    size_t list[4], count = 0, k;
    (void)state;
    for (k = 10; k < 300; k += 30)
        a.run.raw[3 * k + 1] += 8000.0;
    assert_status(run(FLUXCAL_METHOD_BATCH, 0, a.run.n, a.run.raw, &r), FLUXCAL_OK);
    assert_true(r.outliers >= 10);
    /* a short buffer gets the first, the count is all of them */
    assert_status(fluxcal_calibrate_outliers(&r, a.run.n, a.run.raw, NULL, list, 4, &count),
                  FLUXCAL_OK);
    assert_int_equal(count, r.outliers);
    for (k = 1; k < 4; k++)
        assert_true(list[k] > list[k - 1]);
    assert_status(fluxcal_calibrate_outliers(&r, a.run.n - 1, a.run.raw, NULL, list, 4, &count),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_calibrate_outliers(&r, a.run.n, a.run.raw, NULL, NULL, 4, &count),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_calibrate_outliers(&r, a.run.n, a.run.raw, NULL, list, 4, NULL),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    /* a version 1 result holds no outlier fields, so it cannot be asked */
    fluxcal_calibrate_result_init(&v1, 1);
    assert_status(fluxcal_calibrate_outliers(&v1, a.run.n, a.run.raw, NULL, list, 4, &count),
                  FLUXCAL_ERR_VERSION);
    scenario_run_free(&a.run);
}

/* Version 1 structs: fit options keep every reading as 1.0 did (version 2
 * with keep_outliers, but for the bias correction); calibrate options get
 * the robust fit; results are written no further than version 1 reaches. */
static void test_version1_structs(void **state)
{
    acquisition a = acquire(12, 200, SCENARIO_RANDOM, 1.0);
    fluxcal_fit_options o1, o2;
    fluxcal_fit_result r1, r2;
    fluxcal_calibrate_options c1;
    struct {
        fluxcal_calibrate_result r;
        unsigned char guard[64];
    } v1;
    void *ws = malloc(fluxcal_calibrate_workspace_size());
    size_t k;
    (void)state;
    assert_non_null(ws);
    a.run.raw[3 * 50] += 9000.0;
    fluxcal_fit_options_init(&o1, 1);
    fluxcal_fit_options_init(&o2, FLUXCAL_FIT_OPTIONS_VERSION);
    o1.field_nT = o2.field_nT = FIELD;
    o2.keep_outliers = 1;
    fluxcal_fit_result_init(&r1, FLUXCAL_FIT_RESULT_VERSION);
    fluxcal_fit_result_init(&r2, FLUXCAL_FIT_RESULT_VERSION);
    assert_status(fluxcal_fit(&o1, a.run.n, a.run.raw, NULL, ws, fluxcal_fit_workspace_size(), &r1),
                  FLUXCAL_OK);
    assert_status(fluxcal_fit(&o2, a.run.n, a.run.raw, NULL, ws, fluxcal_fit_workspace_size(), &r2),
                  FLUXCAL_OK);
    /* version 2 keeping everything is version 1 but for the noise's
     * modulus bias (fit.h), undone by scaling the correction by
     * 1 + sigma^2 / |B|^2 */
    assert_memory_equal(r1.params.nonorth_rad, r2.params.nonorth_rad, sizeof r1.params.nonorth_rad);
    for (k = 0; k < 3; k++) {
        double grow = 1.0 + r1.sigma_nT * r1.sigma_nT / (FIELD * FIELD);
        assert_near(r2.params.scale[k], r1.params.scale[k] / grow, 1e-15);
        assert_near(r2.params.bias_nT[k], r1.params.bias_nT[k] * grow, 1e-9);
    }
    assert_int_equal(r1.outliers, 0);
    assert_int_equal(r2.outliers, 0);
    fluxcal_calibrate_options_init(&c1, 1);
    c1.field_nT = FIELD;
    memset(&v1, 0xa5, sizeof v1);
    fluxcal_calibrate_result_init(&v1.r, 1);
    assert_status(fluxcal_calibrate(&c1, a.run.n, a.run.raw, NULL, ws,
                                    fluxcal_calibrate_workspace_size(), &v1.r),
                  FLUXCAL_OK);
    assert_true(v1.r.warnings & FLUXCAL_WARN_OUTLIERS);
    for (k = offsetof(fluxcal_calibrate_result, outliers); k < sizeof v1; k++)
        assert_int_equal(((unsigned char *)&v1)[k], 0xa5);
    free(ws);
    scenario_run_free(&a.run);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clean_readings_keep_everything),
        cmocka_unit_test(test_contamination_does_not_pull),
        cmocka_unit_test(test_one_wild_reading_decides_nothing),
        cmocka_unit_test(test_large_sets_set_aside_the_same),
        cmocka_unit_test(test_reference_spikes_are_set_aside),
        cmocka_unit_test(test_too_many_outliers_is_a_refusal),
        cmocka_unit_test(test_outlier_list_contract),
        cmocka_unit_test(test_version1_structs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
