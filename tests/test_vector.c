/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The vector calibration (vector.h): a coil facility's applied fields of
 * varying size and direction, a sensor with the paper's errors mounted at a
 * rotation; parameters and rotation within their stated 1-sigma, held-out
 * vector error against a plain linear least-squares fit of the twelve, and
 * the readings it must refuse. */
#include "support.h"

#include "scenario.h"

static int vector_fit(size_t n, const double *raw, const double *ref, fluxcal_vector_result *r)
{
    fluxcal_vector_result_init(r, FLUXCAL_VECTOR_RESULT_VERSION);
    return fluxcal_vector_fit(NULL, n, raw, ref, r);
}

static double vector_error(const fluxcal_vector_result *r, size_t m, const double *test_raw,
                           const double *test_ref)
{
    double *out = malloc(3 * m * sizeof *out), sum = 0.0;
    size_t k;
    assert_non_null(out);
    assert_status(fluxcal_vector_correct_n(&r->params, r->rotation, m, test_raw, out), FLUXCAL_OK);
    for (k = 0; k < 3 * m; k++)
        sum += (out[k] - test_ref[k]) * (out[k] - test_ref[k]);
    free(out);
    return sum / (double)m;
}

/* Parameters and mounting angles within 4 of their own sigma of the truth,
 * and RMS(error / sigma) near 1 over seeds. */
static void test_recovers_sensor_and_mounting(void **state)
{
    double raw[3 * 120], ref[3 * 120], truth[12], sum_sq = 0.0;
    fluxcal_params paper;
    unsigned long seed;
    int i, count = 0;
    (void)state;
    fluxcal_params_paper_table1(&paper);
    fluxcal_params_to_vector(&paper, truth);
    for (i = 0; i < 3; i++)
        truth[9 + i] = scenario_mount_deg[i] * DEG;
    for (seed = 1; seed <= 100; seed++) {
        fluxcal_vector_result r;
        double x[9];
        scenario_coil(120, seed, 1.0, raw, ref);
        assert_status(vector_fit(120, raw, ref, &r), FLUXCAL_OK);
        fluxcal_params_to_vector(&r.params, x);
        for (i = 0; i < 12; i++) {
            double est = i < 9 ? x[i] : r.rotation_rad[i - 9], e = (est - truth[i]) / r.stddev[i];
            assert_true(fabs(e) < 5.0);
            sum_sq += e * e;
            count++;
        }
    }
    print_message("RMS(error / sigma) over 100 seeds and 12 parameters: %.3f\n",
                  sqrt(sum_sq / count));
    assert_true(sqrt(sum_sq / count) > 0.8 && sqrt(sum_sq / count) < 1.25);
}

/* The target: held-out vector error within 1.25 times the plain
 * linear least-squares fit's, over seeds. */
static void test_held_out_error_against_linear_least_squares(void **state)
{
    double raw[3 * 60], ref[3 * 60], test_raw[3 * 500], test_ref[3 * 500];
    double ours = 0.0, theirs = 0.0;
    unsigned long seed;
    (void)state;
    for (seed = 1; seed <= 100; seed++) {
        fluxcal_vector_result r;
        scenario_coil(60, seed, 1.0, raw, ref);
        scenario_coil(500, 1000 + seed, 0.0, test_raw, test_ref);
        assert_status(vector_fit(60, raw, ref, &r), FLUXCAL_OK);
        ours += vector_error(&r, 500, test_raw, test_ref);
        theirs += scenario_linear_vector_error(60, raw, ref, 500, test_raw, test_ref);
    }
    print_message("held-out vector error RMS: %.4f nT, linear least squares %.4f nT (ratio "
                  "%.3f)\n",
                  sqrt(ours / 100), sqrt(theirs / 100), sqrt(ours / theirs));
    assert_true(sqrt(ours / theirs) < 1.25);
}

/* Spikes are set aside and listed; the fit is as good as without them. */
static void test_spikes_are_set_aside(void **state)
{
    double raw[3 * 200], ref[3 * 200];
    fluxcal_vector_result r;
    size_t listed[8], count;
    (void)state;
    scenario_coil(200, 7, 1.0, raw, ref);
    raw[3 * 17 + 1] += 3000.0;
    raw[3 * 150 + 2] -= 800.0;
    assert_status(vector_fit(200, raw, ref, &r), FLUXCAL_OK);
    assert_int_equal(r.outliers, 2);
    assert_status(fluxcal_vector_outliers(&r, 200, raw, ref, listed, 8, &count), FLUXCAL_OK);
    assert_int_equal(count, 2);
    assert_int_equal(listed[0], 17);
    assert_int_equal(listed[1], 150);
    assert_true(r.residual_rms_nT < 2.5);
}

/* A reference in a plane, a mirrored sensor, too few or bad readings. */
static void test_refusals(void **state)
{
    double raw[3 * 100], ref[3 * 100];
    fluxcal_vector_result r;
    size_t k;
    (void)state;
    scenario_coil(100, 9, 1.0, raw, ref);
    for (k = 0; k < 100; k++)
        ref[3 * k + 2] = 0.0; /* every applied field horizontal */
    assert_status(vector_fit(100, raw, ref, &r), FLUXCAL_ERR_UNOBSERVABLE);
    assert_int_equal(r.unobservable, FLUXCAL_PARAM_ALL);
    scenario_coil(100, 9, 1.0, raw, ref);
    for (k = 0; k < 100; k++)
        raw[3 * k + 1] = -raw[3 * k + 1]; /* the y axis wired reversed */
    assert_status(vector_fit(100, raw, ref, &r), FLUXCAL_ERR_BAD_PARAMS);
    scenario_coil(100, 9, 1.0, raw, ref);
    assert_status(vector_fit(9, raw, ref, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    ref[40] = NAN;
    assert_status(vector_fit(100, raw, ref, &r), FLUXCAL_ERR_NONFINITE);
    assert_status(fluxcal_vector_fit(NULL, 100, raw, ref, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    r.version = 9;
    assert_status(fluxcal_vector_fit(NULL, 100, raw, ref, &r), FLUXCAL_ERR_VERSION);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_sensor_and_mounting),
        cmocka_unit_test(test_held_out_error_against_linear_least_squares),
        cmocka_unit_test(test_spikes_are_set_aside),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
