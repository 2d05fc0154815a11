/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Gyro-aided calibration (calibrate.h, options version 8): the field is
 * fixed in space, so the gyro's rates say how it turns in the sensor's
 * frame. The simulator's vehicles carry Table 1's sensor, mounted at
 * MOUNT_RAD from the gyro's (body) frame, with a gyro whose bias is
 * GYRO_BIAS: the nine, the rotation and the bias are recovered within
 * their 1-sigma, which holds over seeds; what the motion cannot tell is
 * refused, and bad rates or times are named. */
#include "support.h"

#include "scenario.h"

static const double MOUNT_RAD[3] = {0.03, -0.02, 0.05};
static const double GYRO_BIAS[3] = {0.01, -0.005, 0.0};

typedef struct ride {
    size_t n;
    double *raw, *t, *gyro;
} ride;

static ride drive(unsigned long seed, size_t n, int vehicle, double gyro_noise)
{
    fluxcal_sim_options so;
    fluxcal_sim_columns col;
    ride v;
    size_t k;
    int i;
    fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
    so.count = n;
    so.seed = seed;
    so.vehicle = vehicle;
    so.gyro_noise_rad_s = gyro_noise;
    memcpy(so.mount_rad, MOUNT_RAD, sizeof so.mount_rad);
    v.n = n;
    v.raw = malloc(3 * n * sizeof *v.raw);
    v.t = malloc(n * sizeof *v.t);
    v.gyro = malloc(3 * n * sizeof *v.gyro);
    assert_true(v.raw != NULL && v.t != NULL && v.gyro != NULL);
    fluxcal_sim_columns_init(&col, FLUXCAL_SIM_COLUMNS_VERSION);
    col.raw_nT = v.raw;
    col.t_s = v.t;
    col.gyro_rad_s = v.gyro;
    assert_int_equal(scenario_flight(&so, &col), 0);
    for (k = 0; k < n; k++)
        for (i = 0; i < 3; i++)
            v.gyro[3 * k + i] += GYRO_BIAS[i];
    return v;
}

static void park(ride *v)
{
    free(v->raw);
    free(v->t);
    free(v->gyro);
}

static int fit_ride(const ride *v, double field, fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.gyro_rad_s = v->gyro;
    o.times_s = v->t;
    o.field_nT = field;
    return calibrate_with(&o, v->n, v->raw, NULL, r);
}

/* A tumble: the record is a vector calibration into the gyro's frame, the
 * twelve and the bias within 4 sigma. */
static void test_gyro_recovers(void **state)
{
    ride v = drive(3, 1500, FLUXCAL_SIM_TUMBLE, 0.001);
    fluxcal_calibrate_result r;
    fluxcal_params truth;
    int i;
    (void)state;
    fluxcal_params_paper_table1(&truth);
    assert_status(fit_ride(&v, 50000.0, &r), FLUXCAL_OK);
    assert_int_equal(r.method, FLUXCAL_METHOD_GYRO);
    assert_int_equal(r.calibration.method, FLUXCAL_METHOD_GYRO);
    assert_int_equal(r.calibration.kind, FLUXCAL_KIND_VECTOR);
    assert_int_equal(r.reference, FLUXCAL_REFERENCE_CONSTANT);
    assert_string_equal(fluxcal_method_name(FLUXCAL_METHOD_GYRO), "gyro");
    assert_status(fluxcal_calibration_check(&r.calibration), FLUXCAL_OK);
    assert_within_sigma(&truth, &r.params, r.covariance, 4.0);
    for (i = 0; i < 3; i++) {
        assert_near(r.calibration.rotation_rad[i], MOUNT_RAD[i],
                    4.0 * r.calibration.rotation_stddev_rad[i]);
        assert_near(r.gyro_bias_rad_s[i], GYRO_BIAS[i], 4.0 * r.gyro_bias_stddev_rad_s[i]);
        assert_true(r.gyro_bias_stddev_rad_s[i] > 0.0);
    }
    /* the readings' noise is the simulator's 1 nT */
    assert_near(r.sigma_nT, 1.0, 0.1);
    assert_true(r.residual_rms_nT < r.raw_rms_nT);
    park(&v);
}

/* The 1-sigma holds: over 60 seeds of a tumble and of an aircraft's
 * flight (roll +-30 deg, pitch -5..10 deg, every heading), each of the
 * twelve's and the bias's errors over its 1-sigma has an RMS of 0.6 to
 * 1.3 (60 seeds: a standard error of 0.09). Weighting the intervals by
 * their noise would be tighter on the tumble, but its weights follow the
 * estimate, and where the field's directions are few (the aircraft's)
 * they biased the rotation by 10 to 30 sigma: the fit is least squares
 * with the noise in the covariance instead. */
static void test_gyro_sigma_holds(void **state)
{
    int vehicle;
    fluxcal_params truth;
    double t[9];
    (void)state;
    fluxcal_params_paper_table1(&truth);
    fluxcal_params_to_vector(&truth, t);
    for (vehicle = FLUXCAL_SIM_TUMBLE; vehicle <= FLUXCAL_SIM_AIRCRAFT; vehicle++) {
        double z2[15] = {0.0};
        const int seeds = 60;
        int s, i;
        for (s = 1; s <= seeds; s++) {
            ride v = drive((unsigned long)s, 600, vehicle, 0.001);
            fluxcal_calibrate_result r;
            double x[9];
            assert_status(fit_ride(&v, 50000.0, &r), FLUXCAL_OK);
            fluxcal_params_to_vector(&r.params, x);
            for (i = 0; i < 9; i++)
                z2[i] += pow((x[i] - t[i]) / r.stddev[i], 2.0);
            for (i = 0; i < 3; i++) {
                z2[9 + i] += pow((r.calibration.rotation_rad[i] - MOUNT_RAD[i]) /
                                     r.calibration.rotation_stddev_rad[i],
                                 2.0);
                z2[12 + i] +=
                    pow((r.gyro_bias_rad_s[i] - GYRO_BIAS[i]) / r.gyro_bias_stddev_rad_s[i], 2.0);
            }
            park(&v);
        }
        for (i = 0; i < 15; i++) {
            double rms = sqrt(z2[i] / seeds);
            if (!(rms > 0.6 && rms < 1.3))
                fail_msg("vehicle %d, parameter %d: RMS z %.2f", vehicle, i, rms);
        }
    }
}

/* Without a field the scale is the readings' spread's, and said. */
static void test_gyro_relative(void **state)
{
    ride v = drive(5, 800, FLUXCAL_SIM_TUMBLE, 0.001);
    fluxcal_calibrate_result r;
    (void)state;
    assert_status(fit_ride(&v, 0.0, &r), FLUXCAL_OK);
    assert_int_equal(r.reference, FLUXCAL_REFERENCE_RELATIVE);
    assert_true(r.warnings & FLUXCAL_WARN_RELATIVE);
    /* the shape is the sensor's: the scale factors' ratios */
    assert_near(r.params.scale[0] / r.params.scale[2], 1.002 / 0.998,
                4.0 * hypot(r.stddev[3], r.stddev[5]));
    park(&v);
}

/* A spike in one reading spoils its two intervals: the reading is set
 * aside, listed, and the estimate stands. */
static void test_gyro_spike(void **state)
{
    ride v = drive(7, 800, FLUXCAL_SIM_TUMBLE, 0.001);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    fluxcal_params truth;
    size_t list[8];
    (void)state;
    fluxcal_params_paper_table1(&truth);
    v.raw[3 * 400] += 3000.0;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.gyro_rad_s = v.gyro;
    o.times_s = v.t;
    o.field_nT = 50000.0;
    o.outlier_indices = list;
    o.outlier_capacity = 8;
    assert_status(calibrate_with(&o, v.n, v.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.outliers, 1);
    assert_int_equal(list[0], 400);
    assert_true(r.warnings & FLUXCAL_WARN_OUTLIERS);
    assert_within_sigma(&truth, &r.params, r.covariance, 4.0);
    park(&v);
}

/* Turning about one axis leaves the bias along it and the parameters
 * that tie that axis to the others undetermined: a refusal naming them.
 * Rates that are not numbers, times that do not rise and rates without
 * times are refused before any fit. */
static void test_gyro_refusals(void **state)
{
    const size_t n = 400;
    double *raw = malloc(3 * n * sizeof *raw), *gyro = malloc(3 * n * sizeof *gyro);
    double *t = malloc(n * sizeof *t);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    fluxcal_params truth;
    size_t k;
    (void)state;
    assert_true(raw != NULL && gyro != NULL && t != NULL);
    fluxcal_params_paper_table1(&truth);
    /* a turntable about z at 0.5 rad/s, 10 Hz, the field at 60 deg dip */
    for (k = 0; k < n; k++) {
        double a = 0.05 * (double)k, b[3];
        b[0] = 25000.0 * cos(a);
        b[1] = -25000.0 * sin(a);
        b[2] = 43301.27;
        assert_status(fluxcal_forward(&truth, b, raw + 3 * k), FLUXCAL_OK);
        t[k] = 0.1 * (double)k;
        gyro[3 * k] = gyro[3 * k + 1] = 0.0;
        gyro[3 * k + 2] = 0.5;
    }
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.gyro_rad_s = gyro;
    o.times_s = t;
    o.field_nT = 50000.0;
    assert_status(calibrate_with(&o, n, raw, NULL, &r), FLUXCAL_ERR_UNOBSERVABLE);
    assert_true(r.unobservable != 0);
    assert_int_equal(r.method, FLUXCAL_METHOD_GYRO);

    gyro[30] = NAN;
    assert_status(calibrate_with(&o, n, raw, NULL, &r), FLUXCAL_ERR_NONFINITE);
    gyro[30] = 0.0;
    t[50] = t[49];
    assert_status(calibrate_with(&o, n, raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.times_s = NULL;
    assert_int_equal(fluxcal_calibrate_options_problem(&o, 0, NULL),
                     FLUXCAL_OPTIONS_GYRO_WITHOUT_TIMES);
    o.times_s = t;
    o.model = FLUXCAL_MODEL_DIAGONAL;
    assert_int_equal(fluxcal_calibrate_options_problem(&o, 0, NULL), FLUXCAL_OPTIONS_GYRO_ALONE);
    assert_int_equal(fluxcal_calibrate_options_problem(&o, 1, NULL), FLUXCAL_OPTIONS_GYRO_ALONE);
    free(raw);
    free(gyro);
    free(t);
}

/* An older caller's result (version 6) is filled to its size only. */
static void test_gyro_older_result(void **state)
{
    ride v = drive(9, 600, FLUXCAL_SIM_TUMBLE, 0.001);
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    void *ws;
    size_t size;
    (void)state;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.gyro_rad_s = v.gyro;
    o.times_s = v.t;
    o.field_nT = 50000.0;
    size = fluxcal_calibrate_workspace_size_for(&o, v.n);
    ws = malloc(size);
    assert_non_null(ws);
    memset(&r, 0x5a, sizeof r);
    fluxcal_calibrate_result_init(&r, 6);
    assert_status(fluxcal_calibrate(&o, v.n, v.raw, NULL, ws, size, &r), FLUXCAL_OK);
    assert_int_equal(r.version, 6);
    assert_int_equal(r.method, FLUXCAL_METHOD_GYRO);
    {
        unsigned char beyond[sizeof r.gyro_bias_rad_s];
        memset(beyond, 0x5a, sizeof beyond);
        assert_memory_equal(r.gyro_bias_rad_s, beyond, sizeof beyond);
    }
    free(ws);
    park(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gyro_recovers), cmocka_unit_test(test_gyro_sigma_holds),
        cmocka_unit_test(test_gyro_relative), cmocka_unit_test(test_gyro_spike),
        cmocka_unit_test(test_gyro_refusals), cmocka_unit_test(test_gyro_older_result),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
