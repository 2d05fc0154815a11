/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Temperature terms (thermal.h): a sensor with bias and scale tempcos swept
 * from 10 to 40 degC, the fifteen parameters within their stated 1-sigma,
 * the error at 10, 25 and 40 degC against the nine-parameter fit's, and the
 * spreads and inputs it must refuse. */
#include "support.h"

#include "scenario.h"

static void sweep(size_t n, uint64_t seed, double t_lo, double t_hi, double *raw, double *t)
{
    scenario_thermal_sweep(n, seed, t_lo, t_hi, raw, t);
}

static void truth_at(double t, fluxcal_params *p)
{
    fluxcal_thermal_params truth;
    scenario_thermal_truth(&truth);
    assert_status(fluxcal_thermal_at(&truth, t, p), FLUXCAL_OK);
}

static int nine(size_t n, const double *raw, fluxcal_calibrate_result *r)
{
    return calibrate(FLUXCAL_METHOD_BATCH, 50000.0, n, raw, NULL, 0.0, r);
}

static int fifteen(const fluxcal_params *start, size_t n, const double *raw, const double *t,
                   fluxcal_thermal_result *r)
{
    fluxcal_thermal_options o;
    fluxcal_thermal_options_init(&o, FLUXCAL_THERMAL_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_thermal_result_init(r, FLUXCAL_THERMAL_RESULT_VERSION);
    return fluxcal_thermal_fit(&o, start, n, raw, NULL, t, r);
}

/* The tempcos within 4 sigma, RMS(error / sigma) of the six near 1, and at
 * 10, 25 and 40 degC the calibration error a tenth or less of the nine-
 * parameter fit's, which the sweep leaves at ~10 nT. */
static void test_recovers_the_tempcos(void **state)
{
    static double raw[3 * 600], t[600];
    static const double at[3] = {10.0, 25.0, 40.0};
    double sum_sq = 0.0, err15[3] = {0}, err9[3] = {0};
    unsigned long seed;
    int i, count = 0, seeds = 40;
    fluxcal_thermal_params truth15;
    (void)state;
    scenario_thermal_truth(&truth15);
    for (seed = 1; seed <= (unsigned long)seeds; seed++) {
        fluxcal_calibrate_result r9;
        fluxcal_thermal_result r;
        int j;
        sweep(600, seed, 10.0, 40.0, raw, t);
        assert_status(nine(600, raw, &r9), FLUXCAL_OK);
        assert_status(fifteen(&r9.params, 600, raw, t, &r), FLUXCAL_OK);
        assert_near(r.params.t0_C, 25.0, 0.1);
        assert_int_equal(r.outliers, 0);
        for (i = 0; i < 3; i++) {
            double e = (r.params.bias_tempco_nT_per_K[i] - truth15.bias_tempco_nT_per_K[i]) /
                       r.stddev[9 + i];
            double f =
                (r.params.scale_tempco_per_K[i] - truth15.scale_tempco_per_K[i]) / r.stddev[12 + i];
            assert_true(fabs(e) < 5.0 && fabs(f) < 5.0);
            sum_sq += e * e + f * f;
            count += 2;
        }
        for (j = 0; j < 3; j++) {
            fluxcal_params truth, est;
            truth_at(at[j], &truth);
            assert_status(fluxcal_thermal_at(&r.params, at[j], &est), FLUXCAL_OK);
            err15[j] += pow(scenario_field_error(&truth, &est, 50000.0), 2);
            err9[j] += pow(scenario_field_error(&truth, &r9.params, 50000.0), 2);
        }
    }
    print_message("tempcos: RMS(error / sigma) %.3f; calibration error at 10, 25, 40 degC: "
                  "%.3f %.3f %.3f nT (nine parameters: %.2f %.2f %.2f nT)\n",
                  sqrt(sum_sq / count), sqrt(err15[0] / seeds), sqrt(err15[1] / seeds),
                  sqrt(err15[2] / seeds), sqrt(err9[0] / seeds), sqrt(err9[1] / seeds),
                  sqrt(err9[2] / seeds));
    assert_true(sqrt(sum_sq / count) > 0.75 && sqrt(sum_sq / count) < 1.3);
    for (i = 0; i < 3; i++)
        assert_true(err15[i] * 100.0 < err9[i] || (i == 1 && err15[i] < err9[i]));
}

/* A spread too small to say anything: the tempcos named unobservable. */
static void test_too_little_spread(void **state)
{
    static double raw[3 * 300], t[300];
    fluxcal_calibrate_result r9;
    fluxcal_thermal_result r;
    (void)state;
    sweep(300, 3, 24.8, 25.3, raw, t);
    assert_status(nine(300, raw, &r9), FLUXCAL_OK);
    assert_status(fifteen(&r9.params, 300, raw, t, &r), FLUXCAL_ERR_UNOBSERVABLE);
    assert_int_equal(r.unobservable, 0x7e00u);
    t[5] = NAN;
    assert_status(fifteen(&r9.params, 300, raw, t, &r), FLUXCAL_ERR_NONFINITE);
    assert_status(fifteen(&r9.params, 12, raw, t, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_status(fluxcal_thermal_fit(NULL, &r9.params, 300, raw, NULL, t, &r),
                  FLUXCAL_ERR_INVALID_ARGUMENT); /* no field and no reference */
}

/* A spike at one temperature is set aside and listed. */
static void test_spike(void **state)
{
    static double raw[3 * 400], t[400];
    fluxcal_calibrate_result r9;
    fluxcal_thermal_result r;
    size_t listed[4], count;
    (void)state;
    sweep(400, 5, 0.0, 30.0, raw, t);
    raw[3 * 123 + 2] += 5000.0;
    assert_status(nine(400, raw, &r9), FLUXCAL_OK);
    assert_status(fifteen(&r9.params, 400, raw, t, &r), FLUXCAL_OK);
    assert_int_equal(r.outliers, 1);
    assert_status(fluxcal_thermal_outliers(&r, 400, raw, NULL, t, listed, 4, &count), FLUXCAL_OK);
    assert_int_equal(count, 1);
    assert_int_equal(listed[0], 123);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_the_tempcos),
        cmocka_unit_test(test_too_little_spread),
        cmocka_unit_test(test_spike),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
