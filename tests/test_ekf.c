/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The online extended Kalman filter: the paper's filter from a given start
 * (START_INITIAL, the noise as given, no gate), then the default filter
 * that starts from nothing. */
#include "support.h"

#include <stddef.h>

#include "scenario.h"

typedef struct filter {
    double mem[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];
    fluxcal_ekf *ekf;
} filter;

/* The paper's filter as version 1 of the options had it. */
static fluxcal_ekf_options options_for(double field, double noise)
{
    fluxcal_ekf_options o;
    int i;
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.start = FLUXCAL_EKF_START_INITIAL;
    o.estimate_noise = 0;
    o.skip_refused = 0;
    o.gate = 0.0;
    o.field_nT = field;
    for (i = 0; i < 3; i++)
        o.noise_nT[i] = noise;
    return o;
}

static void filter_init(filter *f, const fluxcal_ekf_options *o)
{
    assert_status(fluxcal_ekf_init(f->mem, sizeof f->mem, o, &f->ekf), FLUXCAL_OK);
}

static void assert_covariance_healthy(const fluxcal_ekf *ekf)
{
    double cov[81], l[81];
    int i, j, k;
    assert_status(fluxcal_ekf_covariance(ekf, cov), FLUXCAL_OK);
    for (i = 0; i < 9; i++)
        for (j = 0; j < 9; j++)
            assert_true(cov[i * 9 + j] == cov[j * 9 + i]);
    /* positive definite: a Cholesky factorisation exists */
    for (i = 0; i < 9; i++)
        for (j = 0; j <= i; j++) {
            double s = cov[i * 9 + j];
            for (k = 0; k < j; k++)
                s -= l[i * 9 + k] * l[j * 9 + k];
            if (i == j) {
                assert_true(s > 0.0);
                l[i * 9 + i] = sqrt(s);
            } else {
                l[i * 9 + j] = s / l[j * 9 + j];
            }
        }
}

static void test_recovers_within_its_covariance(void **state)
{
    unsigned long seed;
    (void)state;
    for (seed = 1; seed <= 20; seed++) {
        fluxcal_sim_options so = sim_defaults(seed, 400);
        sim_run run = sim_run_make(&so);
        fluxcal_ekf_options o = options_for(so.field_nT, so.noise_nT);
        filter f;
        fluxcal_params est;
        double cov[81];
        size_t processed;
        filter_init(&f, &o);
        assert_status(fluxcal_ekf_update_n(f.ekf, run.n, run.raw, NULL, &processed), FLUXCAL_OK);
        assert_int_equal(processed, run.n);
        assert_int_equal(fluxcal_ekf_count(f.ekf), run.n);
        assert_status(fluxcal_ekf_estimate(f.ekf, &est), FLUXCAL_OK);
        assert_status(fluxcal_ekf_covariance(f.ekf, cov), FLUXCAL_OK);
        assert_within_sigma(&so.truth, &est, cov, 4.5);
        assert_covariance_healthy(f.ekf);
        sim_run_free(&run);
    }
}

/* Sample by sample equals the array call to the bit. */
static void test_single_and_array_updates_agree(void **state)
{
    fluxcal_sim_options so = sim_defaults(4, 120);
    sim_run run = sim_run_make(&so);
    fluxcal_ekf_options o = options_for(so.field_nT, 1.0);
    filter a, b;
    fluxcal_params pa, pb;
    size_t k;
    (void)state;
    filter_init(&a, &o);
    filter_init(&b, &o);
    for (k = 0; k < run.n; k++)
        assert_status(fluxcal_ekf_update(a.ekf, run.raw + 3 * k, NULL), FLUXCAL_OK);
    assert_status(fluxcal_ekf_update_n(b.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(a.ekf, &pa);
    fluxcal_ekf_estimate(b.ekf, &pb);
    assert_memory_equal(&pa, &pb, sizeof pa);
    sim_run_free(&run);
}

/* A drifting field measured by a scalar reference. */
static void test_per_sample_reference(void **state)
{
    fluxcal_sim_options so = sim_defaults(9, 600);
    fluxcal_ekf_options o;
    filter f;
    fluxcal_params est;
    double cov[81];
    sim_run run;
    (void)state;
    so.drift_nT = 1000.0;
    so.reference_noise_nT = 0.1;
    run = sim_run_make(&so);
    o = options_for(0.0, so.noise_nT);
    o.reference_noise_nT = so.reference_noise_nT;
    filter_init(&f, &o);
    /* without a constant field, a missing reference is a usage error */
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_update_n(f.ekf, run.n, run.raw, run.reference, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(f.ekf, &est);
    fluxcal_ekf_covariance(f.ekf, cov);
    assert_within_sigma(&so.truth, &est, cov, 4.5);
    sim_run_free(&run);
}

/* The measurement-noise mean: with 1000 nT of noise, tr(Sigma) = 3e6 nT^2.
 * Getting its sign wrong moves the |u|^2 the filter aims for by
 * 2 tr(Sigma), a common scale error of 1.2e-3; 80000 samples resolve the
 * scales to 1.7e-4, so the wrong sign lands about 7 sigma off. */
static void test_noise_mean_is_unbiased(void **state)
{
    fluxcal_sim_options so = sim_defaults(13, 80000);
    fluxcal_ekf_options o;
    filter f;
    fluxcal_params est;
    double cov[81], mean_error = 0.0, mean_sd = 0.0;
    sim_run run;
    int i;
    (void)state;
    so.noise_nT = 1000.0;
    run = sim_run_make(&so);
    o = options_for(so.field_nT, so.noise_nT);
    o.initial = so.truth;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_update_n(f.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(f.ekf, &est);
    fluxcal_ekf_covariance(f.ekf, cov);
    for (i = 0; i < 3; i++) {
        mean_error += (est.scale[i] - so.truth.scale[i]) / 3.0;
        mean_sd += sqrt(cov[(3 + i) * 9 + 3 + i]) / 3.0;
    }
    assert_true(mean_sd < 2e-4);
    assert_true(fabs(mean_error) < 3.0 * mean_sd);
    sim_run_free(&run);
}

static void test_bad_samples_leave_the_state_untouched(void **state)
{
    fluxcal_sim_options so = sim_defaults(6, 50);
    sim_run run = sim_run_make(&so);
    fluxcal_ekf_options o = options_for(so.field_nT, 1.0);
    filter f;
    fluxcal_params p_before, p_after;
    fluxcal_ekf_stats stats;
    double cov_before[81], cov_after[81];
    double bad[3] = {1000.0, NAN, 2000.0}, inf[3] = {INFINITY, 0.0, 0.0};
    double zero = 0.0, negative = -50000.0, nan_ref = NAN;
    size_t processed = 99;
    (void)state;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_update_n(f.ekf, 20, run.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(f.ekf, &p_before);
    fluxcal_ekf_covariance(f.ekf, cov_before);
    assert_status(fluxcal_ekf_update(f.ekf, bad, NULL), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_ekf_update(f.ekf, inf, NULL), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, &zero), FLUXCAL_ERR_BAD_REFERENCE);
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, &negative), FLUXCAL_ERR_BAD_REFERENCE);
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, &nan_ref), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_ekf_update(f.ekf, NULL, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    fluxcal_ekf_estimate(f.ekf, &p_after);
    fluxcal_ekf_covariance(f.ekf, cov_after);
    assert_memory_equal(&p_before, &p_after, sizeof p_before);
    assert_memory_equal(cov_before, cov_after, sizeof cov_before);
    assert_int_equal(fluxcal_ekf_count(f.ekf), 20);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    assert_status(fluxcal_ekf_get_stats(f.ekf, &stats), FLUXCAL_OK);
    assert_int_equal(stats.refused, 5); /* the NULL is an argument error, not a sample */

    /* an array call stops at the bad sample and says how far it got */
    run.raw[3 * 25 + 1] = NAN;
    assert_status(fluxcal_ekf_update_n(f.ekf, 30, run.raw + 3 * 20, NULL, &processed),
                  FLUXCAL_ERR_NONFINITE);
    assert_int_equal(processed, 5);
    assert_int_equal(fluxcal_ekf_count(f.ekf), 25);
    assert_status(fluxcal_ekf_update_n(f.ekf, 3, NULL, NULL, &processed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_int_equal(processed, 0);
    sim_run_free(&run);
}

/* A reading that would throw the state out of the model (here: an angle
 * far beyond the small-angle range, with a prior that lets only the angles
 * move and a reading whose modulus alpha barely touches) is refused with
 * FLUXCAL_ERR_NUMERICAL and changes nothing. */
static void test_wild_sample_rejected(void **state)
{
    fluxcal_ekf_options o = options_for(50000.0, 1.0);
    filter f;
    fluxcal_params p;
    double wild[3] = {1e6, 1e3, 0.0};
    int i;
    (void)state;
    for (i = 0; i < 9; i++)
        o.initial_stddev[i] = i < 3 ? 1.0 : i < 6 ? 1e-6 : 10.0;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_update(f.ekf, wild, NULL), FLUXCAL_ERR_NUMERICAL);
    fluxcal_ekf_estimate(f.ekf, &p);
    for (i = 0; i < 3; i++) {
        assert_true(p.bias_nT[i] == 0.0 && p.scale[i] == 1.0 && p.nonorth_rad[i] == 0.0);
    }
    assert_int_equal(fluxcal_ekf_count(f.ekf), 0);
}

static void test_initial_covariance(void **state)
{
    fluxcal_sim_options so = sim_defaults(8, 300);
    sim_run run = sim_run_make(&so);
    fluxcal_ekf_options o = options_for(so.field_nT, 1.0);
    filter f;
    double p0[81], cov[81];
    fluxcal_params est;
    int i;
    (void)state;
    memset(p0, 0, sizeof p0);
    for (i = 0; i < 9; i++)
        p0[i * 9 + i] = i < 3 ? 1e6 : 2.5e-3;
    p0[0 * 9 + 3] = p0[3 * 9 + 0] = 10.0; /* a correlated prior */
    o.initial_covariance = p0;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_covariance(f.ekf, cov), FLUXCAL_OK);
    for (i = 0; i < 81; i++)
        assert_near(cov[i], p0[i], 1e-9 * fabs(p0[i]) + 1e-15);
    assert_status(fluxcal_ekf_update_n(f.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(f.ekf, &est);
    fluxcal_ekf_covariance(f.ekf, cov);
    assert_within_sigma(&so.truth, &est, cov, 4.5);

    p0[0 * 9 + 3] = 11.0; /* asymmetric */
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf),
                  FLUXCAL_ERR_NOT_POSITIVE_DEFINITE);
    assert_null(f.ekf);
    p0[0 * 9 + 3] = p0[3 * 9 + 0] = 1e3; /* symmetric but indefinite */
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf),
                  FLUXCAL_ERR_NOT_POSITIVE_DEFINITE);
    p0[0 * 9 + 3] = p0[3 * 9 + 0] = NAN;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_NONFINITE);
    sim_run_free(&run);
}

static void test_bad_options(void **state)
{
    fluxcal_ekf_options o;
    filter f;
    (void)state;
    o = options_for(50000.0, 1.0);
    o.initial_stddev[4] = 0.0;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf),
                  FLUXCAL_ERR_NOT_POSITIVE_DEFINITE);
    o = options_for(50000.0, 1.0);
    o.noise_nT[1] = -1.0;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = options_for(50000.0, 1.0);
    o.forgetting = 0.0;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.forgetting = 1.5;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = options_for(NAN, 1.0);
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_NONFINITE);
    o = options_for(50000.0, 1.0);
    o.initial.scale[0] = -1.0;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_BAD_PARAMS);
    o = options_for(50000.0, 1.0);
    o.start = 7;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = options_for(50000.0, 1.0);
    o.gate = -1.0;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = options_for(50000.0, 0.0);
    o.estimate_noise = 1; /* a factor of no noise */
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = options_for(50000.0, 1.0);
    o.initial_stddev[0] = 1e160; /* its square overflows */
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = options_for(50000.0, 1.0);
    o.version = 3;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_ekf_options_init(&o, 0), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, NULL, &f.ekf),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
}

/* With forgetting the filter follows a sensor whose bias jumps; without it
 * the old data pin the estimate. */
static void test_forgetting_tracks_a_change(void **state)
{
    fluxcal_sim_options first = sim_defaults(31, 1500), second;
    sim_run a, b;
    fluxcal_ekf_options o;
    filter fixed, fading;
    fluxcal_params pf, pd;
    (void)state;
    second = first;
    second.seed = 32;
    second.truth.bias_nT[0] += 40.0;
    a = sim_run_make(&first);
    b = sim_run_make(&second);
    o = options_for(first.field_nT, 1.0);
    filter_init(&fixed, &o);
    o.forgetting = 0.99;
    filter_init(&fading, &o);
    assert_status(fluxcal_ekf_update_n(fixed.ekf, a.n, a.raw, NULL, NULL), FLUXCAL_OK);
    assert_status(fluxcal_ekf_update_n(fading.ekf, a.n, a.raw, NULL, NULL), FLUXCAL_OK);
    assert_status(fluxcal_ekf_update_n(fixed.ekf, b.n, b.raw, NULL, NULL), FLUXCAL_OK);
    assert_status(fluxcal_ekf_update_n(fading.ekf, b.n, b.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(fixed.ekf, &pf);
    fluxcal_ekf_estimate(fading.ekf, &pd);
    assert_near(pd.bias_nT[0], second.truth.bias_nT[0], 2.0);
    assert_true(fabs(pf.bias_nT[0] - second.truth.bias_nT[0]) > 10.0);
    assert_covariance_healthy(fading.ekf);
    sim_run_free(&a);
    sim_run_free(&b);
}

/* Long runs keep the covariance symmetric and positive definite. */
static void test_long_run_stays_healthy(void **state)
{
    fluxcal_sim_options so = sim_defaults(17, 200000);
    sim_run run;
    fluxcal_ekf_options o = options_for(so.field_nT, 1.0);
    filter f;
    (void)state;
    so.noise_nT = 0.01;
    run = sim_run_make(&so);
    o.noise_nT[0] = o.noise_nT[1] = o.noise_nT[2] = 0.01;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_update_n(f.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    assert_covariance_healthy(f.ekf);
    sim_run_free(&run);
}

/* A version 1 caller's struct is read only up to its own size and gives the
 * paper's filter exactly as before. */
static void test_version1_options_keep_version1_behaviour(void **state)
{
    fluxcal_sim_options so = sim_defaults(12, 200);
    sim_run run = sim_run_make(&so);
    fluxcal_ekf_options v1, v2 = options_for(so.field_nT, 1.0);
    filter a, b;
    fluxcal_params pa, pb;
    double ca[81], cb[81];
    (void)state;
    memset(&v1, 0x7f, sizeof v1); /* what lies beyond a version 1 struct */
    assert_status(fluxcal_ekf_options_init(&v1, 1), FLUXCAL_OK);
    assert_int_equal(v1.start, 0x7f7f7f7f);
    v1.field_nT = so.field_nT;
    filter_init(&a, &v1);
    filter_init(&b, &v2);
    assert_status(fluxcal_ekf_update_n(a.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    assert_status(fluxcal_ekf_update_n(b.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_estimate(a.ekf, &pa);
    fluxcal_ekf_estimate(b.ekf, &pb);
    fluxcal_ekf_covariance(a.ekf, ca);
    fluxcal_ekf_covariance(b.ekf, cb);
    assert_memory_equal(&pa, &pb, sizeof pa);
    assert_memory_equal(ca, cb, sizeof ca);
    sim_run_free(&run);
}

static scenario scenario_of(size_t n, int order, double field, double drift, double noise,
                            double reference_noise)
{
    scenario s;
    s.n = n;
    s.order = order;
    s.field_nT = field;
    s.drift_nT = drift;
    s.noise_nT = noise;
    s.reference_noise_nT = reference_noise;
    fluxcal_params_identity(&s.truth);
    return s;
}

/* The default filter, fed sample by sample from its default start. */
static void run_default_filter(const scenario_run *run, const double *reference, double field,
                               filter *f, fluxcal_params *est, double cov[81],
                               fluxcal_ekf_stats *stats)
{
    fluxcal_ekf_options o;
    size_t processed = 0;
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.field_nT = reference != NULL ? 0.0 : field;
    filter_init(f, &o);
    assert_status(fluxcal_ekf_update_n(f->ekf, run->n, run->raw, reference, &processed),
                  FLUXCAL_OK);
    assert_int_equal(processed, run->n);
    assert_status(fluxcal_ekf_estimate(f->ekf, est), FLUXCAL_OK);
    assert_status(fluxcal_ekf_covariance(f->ekf, cov), FLUXCAL_OK);
    fluxcal_ekf_stats_init(stats, FLUXCAL_EKF_STATS_VERSION);
    assert_status(fluxcal_ekf_get_stats(f->ekf, stats), FLUXCAL_OK);
}

/* Squared errors over stated variances, summed into *z_sq (count in *z_n). */
static void add_z(const fluxcal_params *truth, const fluxcal_params *est, const double cov[81],
                  double *z_sq, int *z_n)
{
    double xt[9], xe[9];
    int i;
    fluxcal_params_to_vector(truth, xt);
    fluxcal_params_to_vector(est, xe);
    for (i = 0; i < 9; i++) {
        *z_sq += (xe[i] - xt[i]) * (xe[i] - xt[i]) / cov[i * 9 + i];
        (*z_n)++;
    }
}

/* Over the whole range: offsets up to 10x the field, scales within 20 %,
 * angles within 10 deg, noise from 1 nT to 5 % of the field, in each order
 * of attitudes; from the default start. Each run hands over to the paper's
 * filter, lands within 5 sigma, within 1.5x the batch fit's error, and the
 * stated sigmas hold over the set. */
static void test_converges_over_the_range_in_every_order(void **state)
{
    static const int orders[] = {SCENARIO_RANDOM, SCENARIO_WALK, SCENARIO_RASTER};
    size_t ws_size = fluxcal_calibrate_workspace_size();
    void *ws = malloc(ws_size);
    int o, seed;
    (void)state;
    assert_non_null(ws);
    for (o = 0; o < 3; o++) {
        double z_sq = 0.0, ekf_err_sq = 0.0, batch_err_sq = 0.0;
        int z_n = 0;
        for (seed = 1; seed <= 8; seed++) {
            scenario s;
            scenario_rng rng;
            scenario_run run;
            filter f;
            fluxcal_params est;
            fluxcal_ekf_stats stats;
            fluxcal_calibrate_options co;
            fluxcal_calibrate_result cr;
            double cov[81];
            scenario_rng_seed(&rng, 100u * (unsigned)o + (unsigned)seed);
            /* noise log-uniform from 1 nT to 5 % of the field */
            s = scenario_of(2000, orders[o], 50000.0, 0.0,
                            exp(scenario_uniform(&rng) * log(2500.0)), 0.0);
            scenario_random_truth(&rng, 500000.0, 0.2, 10.0 * DEG, &s.truth);
            assert_int_equal(scenario_make(&s, &rng, &run), 0);
            run_default_filter(&run, NULL, s.field_nT, &f, &est, cov, &stats);
            assert_int_equal(stats.stage, FLUXCAL_EKF_STAGE_PAPER);
            assert_int_equal(stats.refused, 0);
            assert_within_sigma(&s.truth, &est, cov, 5.0);
            add_z(&s.truth, &est, cov, &z_sq, &z_n);
            ekf_err_sq += pow(scenario_field_error(&s.truth, &est, s.field_nT), 2);
            fluxcal_calibrate_options_init(&co, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
            co.field_nT = s.field_nT;
            fluxcal_calibrate_result_init(&cr, FLUXCAL_CALIBRATE_RESULT_VERSION);
            assert_status(fluxcal_calibrate(&co, run.n, run.raw, NULL, ws, ws_size, &cr),
                          FLUXCAL_OK);
            batch_err_sq += pow(scenario_field_error(&s.truth, &cr.params, s.field_nT), 2);
            scenario_run_free(&run);
        }
        if (!(sqrt(z_sq / z_n) > 0.6 && sqrt(z_sq / z_n) < 1.5) ||
            !(ekf_err_sq <= 1.5 * 1.5 * batch_err_sq)) {
            print_error("order %d: RMS(error/sigma) %.3f, error %.4g nT against the batch fit's "
                        "%.4g nT\n",
                        orders[o], sqrt(z_sq / z_n), sqrt(ekf_err_sq / 8.0),
                        sqrt(batch_err_sq / 8.0));
            fail();
        }
    }
    free(ws);
}

/* The noise is estimated from the innovations: a 7 nT sensor described as
 * 1 nT is found at 7 nT, and the figure of consistency stays near 1; told
 * to keep the 1 nT, the filter says its innovations are 49 times too big. */
static void test_estimates_its_noise_and_knows_when_it_is_wrong(void **state)
{
    scenario s;
    scenario_rng rng;
    scenario_run run;
    filter f;
    fluxcal_params est;
    fluxcal_ekf_stats stats;
    fluxcal_ekf_options o;
    double cov[81];
    (void)state;
    scenario_rng_seed(&rng, 77);
    s = scenario_of(1500, SCENARIO_WALK, 48000.0, 0.0, 7.0, 0.0);
    scenario_random_truth(&rng, 3000.0, 0.05, 2.0 * DEG, &s.truth);
    assert_int_equal(scenario_make(&s, &rng, &run), 0);
    run_default_filter(&run, NULL, s.field_nT, &f, &est, cov, &stats);
    assert_near(stats.sigma_nT, 7.0, 0.5);
    assert_true(stats.consistency > 0.85 && stats.consistency < 1.2);
    assert_true(stats.consistency_samples > 1000);
    assert_within_sigma(&s.truth, &est, cov, 4.5);

    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.field_nT = s.field_nT;
    o.estimate_noise = 0;
    o.gate = 0.0;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_update_n(f.ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    fluxcal_ekf_get_stats(f.ekf, &stats);
    assert_near(stats.sigma_nT, 1.0, 1e-12);
    assert_true(stats.consistency > 30.0);
    scenario_run_free(&run);
}

/* A turntable raster with a scalar reference on a drifting field. */
static void test_turntable_with_reference(void **state)
{
    scenario s;
    scenario_rng rng;
    scenario_run run;
    filter f;
    fluxcal_params est;
    fluxcal_ekf_stats stats;
    double cov[81];
    (void)state;
    scenario_rng_seed(&rng, 5);
    s = scenario_of(600, SCENARIO_RASTER, 50000.0, 400.0, 1.0, 0.1);
    scenario_random_truth(&rng, 800.0, 0.01, 0.5 * DEG, &s.truth);
    assert_int_equal(scenario_make(&s, &rng, &run), 0);
    run_default_filter(&run, run.reference, 0.0, &f, &est, cov, &stats);
    assert_int_equal(stats.stage, FLUXCAL_EKF_STAGE_PAPER);
    assert_within_sigma(&s.truth, &est, cov, 4.5);
    assert_true(scenario_field_error(&s.truth, &est, s.field_nT) < 1.0);
    scenario_run_free(&run);
}

/* NaN, infinities, values near the largest double and wild spikes mixed
 * into the stream (the first reading among them) are refused and counted;
 * the state stays finite and the estimate is what the clean readings give. */
static void test_hostile_stream(void **state)
{
    scenario s;
    scenario_rng rng;
    scenario_run run;
    filter f;
    fluxcal_params est;
    fluxcal_ekf_stats stats;
    double cov[81], x[9];
    size_t k, bad = 0;
    int i;
    (void)state;
    scenario_rng_seed(&rng, 9);
    s = scenario_of(1200, SCENARIO_RANDOM, 50000.0, 0.0, 5.0, 0.0);
    scenario_random_truth(&rng, 100000.0, 0.05, 2.0 * DEG, &s.truth);
    assert_int_equal(scenario_make(&s, &rng, &run), 0);
    for (k = 0; k < run.n; k += 29) {
        static const double wild[] = {5e8, NAN, INFINITY, -INFINITY, 1e300, -1.7e308};
        run.raw[3 * k + k % 3] = wild[(k / 29) % 6];
        bad++;
    }
    run_default_filter(&run, NULL, s.field_nT, &f, &est, cov, &stats);
    /* The spike at 0 became the origin; the 24 readings after it were
     * refused as too far from it, then the quadric started over at the
     * 25th, throwing the spike away too. */
    assert_int_equal(stats.refused, bad + 24);
    assert_int_equal(stats.accepted, run.n - stats.refused);
    assert_int_equal(stats.stage, FLUXCAL_EKF_STAGE_PAPER);
    fluxcal_params_to_vector(&est, x);
    for (i = 0; i < 9; i++)
        assert_true(isfinite(x[i]) && isfinite(cov[i * 9 + i]));
    assert_within_sigma(&s.truth, &est, cov, 4.5);
    assert_covariance_healthy(f.ekf);
    scenario_run_free(&run);
}

/* Attitudes in one plane (a vehicle on the ground) never make a trusted
 * ellipsoid: the filter stays in its quadric stage and its covariance says
 * what is not determined. */
static void test_planar_attitudes_are_not_trusted(void **state)
{
    fluxcal_params truth, est;
    filter f;
    fluxcal_ekf_stats stats;
    fluxcal_ekf_options o;
    double cov[81], b[3], raw[3];
    int k;
    (void)state;
    fluxcal_params_paper_table1(&truth);
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    filter_init(&f, &o);
    for (k = 0; k < 500; k++) {
        double a = 0.0123 * k * k;
        b[0] = 50000.0 * cos(a);
        b[1] = 50000.0 * sin(a);
        b[2] = 0.0;
        fluxcal_forward(&truth, b, raw);
        fluxcal_ekf_update(f.ekf, raw, NULL);
    }
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    fluxcal_ekf_get_stats(f.ekf, &stats);
    assert_int_equal(stats.stage, FLUXCAL_EKF_STAGE_QUADRIC);
    fluxcal_ekf_estimate(f.ekf, &est);
    fluxcal_ekf_covariance(f.ekf, cov);
    /* kz and bz are out of the plane: at least a percent of the field */
    assert_true(sqrt(cov[5 * 9 + 5]) > 0.01 || sqrt(cov[2 * 9 + 2]) > 500.0);
}

/* The filter's estimate as a record: its numbers, the field it was given
 * or the mean of the references it took in, and nothing it cannot know. */
static void test_estimate_as_a_record(void **state)
{
    fluxcal_sim_options so = sim_defaults(12, 300);
    fluxcal_ekf_options o;
    fluxcal_ekf_stats stats;
    fluxcal_calibration c;
    fluxcal_params p;
    sim_run run;
    filter f, g;
    double cov[81], sum = 0.0;
    size_t k;
    int i;
    (void)state;
    so.reference_noise_nT = 0.2;
    so.drift_nT = 500.0;
    run = sim_run_make(&so);
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    filter_init(&f, &o);
    fluxcal_ekf_update_n(f.ekf, run.n, run.raw, NULL, NULL);
    fluxcal_calibration_init(&c, FLUXCAL_CALIBRATION_VERSION);
    c.samples = 999; /* cleared */
    assert_status(fluxcal_ekf_calibration(f.ekf, &c), FLUXCAL_OK);
    fluxcal_ekf_estimate(f.ekf, &p);
    fluxcal_ekf_covariance(f.ekf, cov);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    fluxcal_ekf_get_stats(f.ekf, &stats);
    assert_memory_equal(&c.params, &p, sizeof p);
    assert_memory_equal(c.covariance, cov, sizeof cov);
    for (i = 0; i < 9; i++)
        assert_true(c.stddev[i] == sqrt(cov[10 * i]));
    assert_int_equal(c.method, FLUXCAL_METHOD_EKF);
    assert_int_equal(c.kind, FLUXCAL_KIND_SENSOR);
    assert_int_equal(c.reference, FLUXCAL_REFERENCE_CONSTANT);
    assert_true(c.field_nT == 50000.0 && c.samples == run.n && c.sigma_nT == stats.sigma_nT);
    assert_true(c.handover == stats.handover && c.handover > 0);
    assert_true(c.noise_nT == 0.0); /* estimated, not given */
    assert_true(c.raw_rms_nT == 0.0 && c.coverage == 0.0);
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_OK);

    /* per-sample references: their mean; a noise given is recorded */
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.estimate_noise = 0;
    for (i = 0; i < 3; i++)
        o.noise_nT[i] = 1.5;
    filter_init(&g, &o);
    fluxcal_ekf_update_n(g.ekf, run.n, run.raw, run.reference, NULL);
    assert_status(fluxcal_ekf_calibration(g.ekf, &c), FLUXCAL_OK);
    for (k = 0; k < run.n; k++)
        sum += run.reference[k];
    assert_int_equal(c.reference, FLUXCAL_REFERENCE_PER_SAMPLE);
    assert_near(c.field_nT, sum / (double)run.n, 1e-9);
    assert_true(c.noise_nT == 1.5);

    c.version = 99;
    assert_status(fluxcal_ekf_calibration(g.ekf, &c), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_ekf_calibration(NULL, &c), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_calibration(g.ekf, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    sim_run_free(&run);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_within_its_covariance),
        cmocka_unit_test(test_single_and_array_updates_agree),
        cmocka_unit_test(test_per_sample_reference),
        cmocka_unit_test(test_noise_mean_is_unbiased),
        cmocka_unit_test(test_bad_samples_leave_the_state_untouched),
        cmocka_unit_test(test_wild_sample_rejected),
        cmocka_unit_test(test_initial_covariance),
        cmocka_unit_test(test_bad_options),
        cmocka_unit_test(test_forgetting_tracks_a_change),
        cmocka_unit_test(test_long_run_stays_healthy),
        cmocka_unit_test(test_version1_options_keep_version1_behaviour),
        cmocka_unit_test(test_converges_over_the_range_in_every_order),
        cmocka_unit_test(test_estimates_its_noise_and_knows_when_it_is_wrong),
        cmocka_unit_test(test_turntable_with_reference),
        cmocka_unit_test(test_hostile_stream),
        cmocka_unit_test(test_planar_attitudes_are_not_trusted),
        cmocka_unit_test(test_estimate_as_a_record),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
