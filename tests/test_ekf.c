/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The online extended Kalman filter. */
#include "support.h"

typedef struct filter {
    double mem[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];
    fluxcal_ekf *ekf;
} filter;

static fluxcal_ekf_options options_for(double field, double noise)
{
    fluxcal_ekf_options o;
    int i;
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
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
    char before[sizeof f.mem];
    double bad[3] = {1000.0, NAN, 2000.0}, inf[3] = {INFINITY, 0.0, 0.0};
    double zero = 0.0, negative = -50000.0, nan_ref = NAN;
    size_t processed = 99;
    (void)state;
    filter_init(&f, &o);
    assert_status(fluxcal_ekf_update_n(f.ekf, 20, run.raw, NULL, NULL), FLUXCAL_OK);
    memcpy(before, f.mem, sizeof before);
    assert_status(fluxcal_ekf_update(f.ekf, bad, NULL), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_ekf_update(f.ekf, inf, NULL), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, &zero), FLUXCAL_ERR_BAD_REFERENCE);
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, &negative), FLUXCAL_ERR_BAD_REFERENCE);
    assert_status(fluxcal_ekf_update(f.ekf, run.raw, &nan_ref), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_ekf_update(f.ekf, NULL, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_memory_equal(before, f.mem, sizeof before);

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
    char before[sizeof f.mem];
    double wild[3] = {1e6, 1e3, 0.0};
    int i;
    (void)state;
    for (i = 0; i < 9; i++)
        o.initial_stddev[i] = i < 3 ? 1.0 : i < 6 ? 1e-6 : 10.0;
    filter_init(&f, &o);
    memcpy(before, f.mem, sizeof before);
    assert_status(fluxcal_ekf_update(f.ekf, wild, NULL), FLUXCAL_ERR_NUMERICAL);
    assert_memory_equal(before, f.mem, sizeof before);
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
    o.version = 2;
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, &o, &f.ekf), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_ekf_init(f.mem, sizeof f.mem, NULL, &f.ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
