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

/* A second magnetometer calibrated against the first's corrected field
 * (options' against): turned into its frame (90 deg about z here) within
 * its 1-sigma over 20 seeds (the first's own uncertainty carried in), the
 * two then agreeing to the noise; readings where a motor's field reverses
 * it are set aside and warned about. */
static void test_second_magnetometer_against_the_first(void **state)
{
    fluxcal_params second;
    double z2 = 0.0;
    int s;
    (void)state;
    second.bias_nT[0] = 10.0, second.bias_nT[1] = -40.0, second.bias_nT[2] = 25.0;
    second.scale[0] = 0.999, second.scale[1] = 1.003, second.scale[2] = 1.001;
    second.nonorth_rad[0] = 0.05 * DEG, second.nonorth_rad[1] = -0.02 * DEG;
    second.nonorth_rad[2] = 0.1 * DEG;
    for (s = 0; s < 20; s++) {
        fluxcal_sim_options so = sim_defaults(40 + (unsigned long)s, 600);
        sim_run run = sim_run_make(&so);
        fluxcal_calibrate_options o;
        fluxcal_calibrate_result first, r;
        fluxcal_calibration other;
        scenario_rng rng;
        double *raw2 = malloc(3 * 600 * sizeof(double)), yaw;
        size_t k;
        assert_non_null(raw2);
        scenario_rng_seed(&rng, 900 + (uint64_t)s);
        for (k = 0; k < 600; k++) {
            const double *b = run.truth + 3 * k;
            double turned[3] = {-b[1] + scenario_gaussian(&rng), b[0] + scenario_gaussian(&rng),
                                b[2] + scenario_gaussian(&rng)};
            fluxcal_forward(&second, turned, raw2 + 3 * k);
        }
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        o.field_nT = 50000.0;
        assert_status(calibrate_with(&o, 600, run.raw, NULL, &first), FLUXCAL_OK);
        other = first.calibration;
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        o.against = &other;
        o.against_raw_nT = run.raw;
        assert_status(calibrate_with(&o, 600, raw2, NULL, &r), FLUXCAL_OK);
        assert_int_equal(r.calibration.reference, FLUXCAL_REFERENCE_SENSOR);
        /* the first's triangular frame is turned from its axes by a little: its
         * own affine rotation, of the order of its angles */
        for (k = 0; k < 3; k++) {
            yaw = (r.calibration.rotation_rad[k] - (k == 2 ? 90.0 * DEG : 0.0)) /
                  r.calibration.rotation_stddev_rad[k];
            z2 += yaw * yaw / 3.0;
        }
        assert_true(r.calibration.consistency_angle_max_rad < 0.05 * DEG);
        assert_false(r.calibration.warnings & FLUXCAL_WARN_SENSORS_DISAGREE);
        if (s == 0) {
            for (k = 100; k < 106; k++) {
                raw2[3 * k] = -raw2[3 * k];
                raw2[3 * k + 1] = -raw2[3 * k + 1];
                raw2[3 * k + 2] = -raw2[3 * k + 2];
            }
            assert_status(calibrate_with(&o, 600, raw2, NULL, &r), FLUXCAL_OK);
            assert_true(r.calibration.warnings & FLUXCAL_WARN_SENSORS_DISAGREE);
            assert_true(r.calibration.consistency_angle_max_rad > 170.0 * DEG);
            assert_true(r.calibration.outliers_count >= 6);
        }
        free(raw2);
        sim_run_free(&run);
    }
    print_message("second magnetometer into the first's frame: roll, pitch, yaw RMS z %.2f\n",
                  sqrt(z2 / 20));
    assert_true(sqrt(z2 / 20) > 0.5 && sqrt(z2 / 20) < 1.6);
}

/* The two magnetometers' recordings in two files, each on its own clock
 * and rate: the simulator's vehicle (a seed moves it alike at any rate)
 * read at 10 Hz by the second sensor and at 25 Hz by the first, whose
 * recording runs 50 s ahead and ends early. The second is turned into the
 * first's frame as with the readings side by side, within both 1-sigmas;
 * the readings past the first's recording are left out and said. */
static void test_second_magnetometer_from_its_own_recording(void **state)
{
    const size_t n = 2000, m = 4000; /* 200 s at 10 Hz; 160 s at 25 Hz */
    fluxcal_sim_options so;
    fluxcal_sim_columns c;
    size_t k;
    double *raw1 = malloc(3 * n * sizeof(double)), *raw2 = malloc(3 * n * sizeof(double));
    double *t = malloc(n * sizeof(double)), *log_raw = malloc(3 * m * sizeof(double));
    double *log_t = malloc(m * sizeof(double));
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result first, side, joined;
    fluxcal_calibration other;
    int i;
    (void)state;
    assert_true(raw1 && raw2 && t && log_raw && log_t);
    fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
    so.vehicle = FLUXCAL_SIM_TUMBLE;
    so.seed = 21;
    so.count = n;
    so.second = 1;
    so.second_mount_rad[2] = 90.0 * DEG;
    fluxcal_sim_columns_init(&c, FLUXCAL_SIM_COLUMNS_VERSION);
    c.raw_nT = raw1;
    c.raw2_nT = raw2;
    c.t_s = t;
    assert_int_equal(scenario_flight(&so, &c), 0);
    so.second = 0;
    so.rate_hz = 25.0;
    so.count = m;
    fluxcal_sim_columns_init(&c, FLUXCAL_SIM_COLUMNS_VERSION);
    c.raw_nT = log_raw;
    c.t_s = log_t;
    assert_int_equal(scenario_flight(&so, &c), 0);
    for (k = 0; k < m; k++)
        log_t[k] += 50.0;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    assert_status(calibrate_with(&o, m, log_raw, NULL, &first), FLUXCAL_OK);
    other = first.calibration;
    /* side by side (the first's own readings at the same times) */
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.against = &other;
    o.against_raw_nT = raw1;
    assert_status(calibrate_with(&o, n, raw2, NULL, &side), FLUXCAL_OK);
    /* and from the first's recording, joined by time */
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.against = &other;
    o.times_s = t;
    o.against_log_count = m;
    o.against_log_t_s = log_t;
    o.against_log_raw_nT = log_raw;
    o.against_log_offset_s = -50.0;
    o.against_log_name = "first.csv";
    assert_status(calibrate_with(&o, n, raw2, NULL, &joined), FLUXCAL_OK);
    assert_int_equal(joined.calibration.reference, FLUXCAL_REFERENCE_SENSOR);
    assert_true(joined.calibration.against_log.used);
    assert_string_equal(joined.calibration.against_log.file, "first.csv");
    /* the recording ends at 159.96 s: the readings after it are left out */
    assert_true(joined.calibration.against_log.dropped >= 400 &&
                joined.calibration.against_log.dropped <= 401);
    assert_true(joined.warnings & FLUXCAL_WARN_SENSOR_GAPS);
    for (i = 0; i < 3; i++) {
        double expect = i == 2 ? 90.0 * DEG : 0.0;
        assert_near(joined.calibration.rotation_rad[i], expect,
                    4.0 * joined.calibration.rotation_stddev_rad[i] + 0.05 * DEG);
        assert_near(joined.calibration.rotation_rad[i], side.calibration.rotation_rad[i],
                    4.0 * joined.calibration.rotation_stddev_rad[i]);
    }
    assert_true(joined.calibration.consistency_angle_rms_rad < 0.01 * DEG);
    print_message("joined by time: rotation %.5f %.5f %.5f deg (side by side %.5f %.5f %.5f)\n",
                  joined.calibration.rotation_rad[0] / DEG,
                  joined.calibration.rotation_rad[1] / DEG,
                  joined.calibration.rotation_rad[2] / DEG, side.calibration.rotation_rad[0] / DEG,
                  side.calibration.rotation_rad[1] / DEG, side.calibration.rotation_rad[2] / DEG);
    /* a recording that misses the readings: refused, its span kept */
    o.against_log_offset_s = 1000.0;
    assert_status(calibrate_with(&o, n, raw2, NULL, &joined), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_int_equal(joined.calibration.against_log.dropped, n);
    o.against_log_offset_s = -50.0;
    log_t[10] = log_t[9];
    assert_status(calibrate_with(&o, n, raw2, NULL, &joined), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.against_raw_nT = raw1;
    assert_int_equal(fluxcal_calibrate_options_problem(&o, 0, NULL), FLUXCAL_OPTIONS_AGAINST_LOG);
    free(raw1);
    free(raw2);
    free(t);
    free(log_raw);
    free(log_t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_sensor_and_mounting),
        cmocka_unit_test(test_held_out_error_against_linear_least_squares),
        cmocka_unit_test(test_spikes_are_set_aside),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_second_magnetometer_against_the_first),
        cmocka_unit_test(test_second_magnetometer_from_its_own_recording),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
