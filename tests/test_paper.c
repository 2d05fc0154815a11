/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The paper's Table 1 simulation: 80 random attitudes, 50000 nT, sigma 1 nT,
 * non-orthogonality 0.15, 0.08, -0.03 deg, scale 1.002, 1.001, 0.998, bias
 * 53, 26, 81 nT. The paper's EKF ended 4.06 nT off in bx; we must stay under
 * 1 nT on every axis, with the batch fit and with the one-pass EKF, on every
 * one of 50 runs. */
#include "support.h"

#define RUNS 50

static void test_table1_batch(void **state)
{
    char *ws = malloc(fluxcal_fit_workspace_size());
    unsigned long seed;
    (void)state;
    for (seed = 1; seed <= RUNS; seed++) {
        fluxcal_sim_options so = sim_defaults(seed, 80);
        sim_run run = sim_run_make(&so);
        fluxcal_fit_options o;
        fluxcal_fit_result r;
        int i;
        fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
        o.field_nT = so.field_nT;
        fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
        assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, ws, fluxcal_fit_workspace_size(), &r),
                      FLUXCAL_OK);
        for (i = 0; i < 3; i++) {
            assert_near(r.params.bias_nT[i], so.truth.bias_nT[i], 1.0);
            /* Table 1 prints scales to 1e-3 and angles to 1e-4 deg (alpha) */
            assert_near(r.params.scale[i], so.truth.scale[i], 5e-5);
            assert_near(r.params.nonorth_rad[i], so.truth.nonorth_rad[i], 0.005 * DEG);
        }
        assert_within_sigma(&so.truth, &r.params, r.covariance, 4.5);
        /* Fig. 2: the modulus error falls from ~100 nT to the noise */
        assert_true(r.raw_rms_nT > 50.0);
        assert_true(r.residual_rms_nT > 0.6 && r.residual_rms_nT < 1.4);
        sim_run_free(&run);
    }
    free(ws);
}

static void test_table1_ekf(void **state)
{
    double mem[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];
    unsigned long seed;
    (void)state;
    for (seed = 1; seed <= RUNS; seed++) {
        fluxcal_sim_options so = sim_defaults(seed, 80);
        sim_run run = sim_run_make(&so);
        fluxcal_ekf_options o;
        fluxcal_ekf *ekf;
        fluxcal_params est;
        double cov[81];
        int i;
        fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
        o.field_nT = so.field_nT;
        assert_status(fluxcal_ekf_init(mem, sizeof mem, &o, &ekf), FLUXCAL_OK);
        assert_status(fluxcal_ekf_update_n(ekf, run.n, run.raw, NULL, NULL), FLUXCAL_OK);
        fluxcal_ekf_estimate(ekf, &est);
        fluxcal_ekf_covariance(ekf, cov);
        for (i = 0; i < 3; i++)
            assert_near(est.bias_nT[i], so.truth.bias_nT[i], 1.0);
        assert_within_sigma(&so.truth, &est, cov, 4.5);
        sim_run_free(&run);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table1_batch),
        cmocka_unit_test(test_table1_ekf),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
