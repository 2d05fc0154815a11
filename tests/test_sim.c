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

/* Readings, temperatures and the truth of a run with temperature terms. */
static void sim_thermal_run(const fluxcal_sim_options *o, double *raw, double *t_C)
{
    void *ws = malloc(fluxcal_sim_workspace_size());
    fluxcal_sim_columns columns;
    fluxcal_sim *sim;
    size_t got = 0;
    assert_status(fluxcal_sim_init(ws, fluxcal_sim_workspace_size(), o, &sim), FLUXCAL_OK);
    assert_status(fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION), FLUXCAL_OK);
    columns.raw_nT = raw;
    columns.temperature_C = t_C;
    assert_status(fluxcal_sim_read_columns(sim, o->count, &columns, &got), FLUXCAL_OK);
    assert_int_equal(got, o->count);
    free(ws);
}

/* A version 1 caller, and a version 2 one that asks for no temperature,
 * get the readings version 1 always gave; the temperature is constant. */
static void test_version_1_and_constant_temperature(void **state)
{
    fluxcal_sim_options v1, v2 = sim_defaults(9, 50);
    double raw1[150], raw2[150], t_C[50];
    size_t k;
    (void)state;
    assert_status(fluxcal_sim_options_init(&v1, 1), FLUXCAL_OK);
    v1.seed = 9;
    v1.count = 50;
    {
        sim_run r = sim_run_make(&v1);
        memcpy(raw1, r.raw, sizeof raw1);
        sim_run_free(&r);
    }
    sim_thermal_run(&v2, raw2, t_C);
    assert_memory_equal(raw1, raw2, sizeof raw1);
    for (k = 0; k < 50; k++)
        assert_near(t_C[k], 25.0, 0.0);
}

/* The temperature climbs from low to high over the first half and back;
 * the readings follow thermal.h's model of it exactly (no noise). */
static void test_temperature_cycle_follows_the_model(void **state)
{
    fluxcal_sim_options o = sim_defaults(4, 101);
    fluxcal_thermal_params truth;
    double raw[3 * 101], t_C[101], true_nT[3 * 101], plain[3 * 101];
    void *ws = malloc(fluxcal_sim_workspace_size());
    fluxcal_sim_columns columns;
    fluxcal_sim *sim;
    size_t got, k;
    int i;
    (void)state;
    o.noise_nT = 0.0;
    o.temperature_low_C = -10.0;
    o.temperature_high_C = 40.0;
    o.t0_C = 20.0;
    o.bias_tempco_nT_per_K[0] = 2.0;
    o.scale_tempco_per_K[2] = -5e-5;
    assert_status(fluxcal_sim_init(ws, fluxcal_sim_workspace_size(), &o, &sim), FLUXCAL_OK);
    fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION);
    columns.raw_nT = raw;
    columns.temperature_C = t_C;
    columns.true_nT = true_nT;
    assert_status(fluxcal_sim_read_columns(sim, 101, &columns, &got), FLUXCAL_OK);
    assert_int_equal(got, 101);
    assert_near(t_C[0], -10.0, 0.0);
    assert_near(t_C[50], 40.0, 1e-12);
    assert_near(t_C[100], -10.0, 1e-12);
    assert_near(t_C[25], 15.0, 1e-12);
    assert_near(t_C[75], 15.0, 1e-12);
    memset(&truth, 0, sizeof truth);
    truth.at_t0 = o.truth;
    truth.t0_C = 20.0;
    truth.bias_tempco_nT_per_K[0] = 2.0;
    truth.scale_tempco_per_K[2] = -5e-5;
    assert_status(fluxcal_thermal_correct_n(&truth, 101, raw, t_C, plain), FLUXCAL_OK);
    for (k = 0; k < 101; k++)
        for (i = 0; i < 3; i++)
            assert_near(plain[3 * k + i], true_nT[3 * k + i], 1e-7);
    /* the columns' version is checked, and raw is required */
    columns.version = 0;
    assert_status(fluxcal_sim_read_columns(sim, 1, &columns, &got), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION + 1),
                  FLUXCAL_ERR_VERSION);
    fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION);
    assert_status(fluxcal_sim_read_columns(sim, 1, &columns, &got), FLUXCAL_ERR_INVALID_ARGUMENT);
    free(ws);
}

/* What the simulator makes, the pipeline takes apart again: the tempcos of
 * a chamber run come back within four of their 1-sigma. */
static void test_thermal_run_is_recovered(void **state)
{
    enum { N = 3000 };
    static const double bias_tempco[3] = {1.5, -0.8, 0.6}, scale_tempco[3] = {3e-5, -2e-5, 1e-5};
    fluxcal_sim_options o = sim_defaults(21, N);
    fluxcal_calibrate_options co;
    fluxcal_calibrate_result *r = malloc(sizeof *r);
    double *raw = malloc(3 * N * sizeof *raw), *t_C = malloc(N * sizeof *t_C);
    void *ws = malloc(fluxcal_calibrate_workspace_size());
    int i;
    (void)state;
    o.temperature_low_C = 0.0;
    o.temperature_high_C = 50.0;
    memcpy(o.bias_tempco_nT_per_K, bias_tempco, sizeof bias_tempco);
    memcpy(o.scale_tempco_per_K, scale_tempco, sizeof scale_tempco);
    sim_thermal_run(&o, raw, t_C);
    fluxcal_calibrate_options_init(&co, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    co.field_nT = o.field_nT;
    co.temperature_C = t_C;
    fluxcal_calibrate_result_init(r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(&co, N, raw, NULL, ws, fluxcal_calibrate_workspace_size(), r),
                  FLUXCAL_OK);
    assert_int_equal(r->calibration.kind, FLUXCAL_KIND_THERMAL);
    assert_near(r->calibration.temperature_range_C[0], 0.0, 0.02);
    assert_near(r->calibration.temperature_range_C[1], 50.0, 0.02);
    for (i = 0; i < 3; i++) {
        double sb = r->calibration.thermal_stddev[i], sk = r->calibration.thermal_stddev[3 + i];
        assert_true(sb > 0.0 && sk > 0.0);
        assert_near(r->calibration.bias_tempco_nT_per_K[i], bias_tempco[i], 4.0 * sb);
        assert_near(r->calibration.scale_tempco_per_K[i], scale_tempco[i], 4.0 * sk);
    }
    free(r);
    free(raw);
    free(t_C);
    free(ws);
}

static void test_bad_temperature_options(void **state)
{
    char *ws = malloc(fluxcal_sim_workspace_size());
    size_t size = fluxcal_sim_workspace_size();
    fluxcal_sim *sim;
    fluxcal_sim_options o;
    (void)state;
    o = sim_defaults(1, 10);
    o.temperature_low_C = -300.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o = sim_defaults(1, 10);
    o.temperature_high_C = NAN;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_NONFINITE);
    o = sim_defaults(1, 10);
    o.bias_tempco_nT_per_K[1] = INFINITY;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_NONFINITE);
    /* a scale factor that reaches zero within the range is no sensor */
    o = sim_defaults(1, 10);
    o.temperature_high_C = 125.0;
    o.scale_tempco_per_K[0] = -0.01;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_BAD_PARAMS);
    assert_status(fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION + 1),
                  FLUXCAL_ERR_VERSION);
    free(ws);
}

/* A vehicle run's columns. */
typedef struct vehicle_run {
    size_t n;
    double *raw, *t, *truth, *q, *accel, *gyro, *ned, *raw2;
} vehicle_run;

static vehicle_run vehicle_make(const fluxcal_sim_options *o)
{
    vehicle_run v;
    fluxcal_sim_columns c;
    size_t size = fluxcal_sim_workspace_size(), got;
    void *ws = malloc(size);
    fluxcal_sim *sim;
    v.n = o->count;
    v.raw = malloc(3 * v.n * sizeof(double));
    v.t = malloc(v.n * sizeof(double));
    v.truth = malloc(3 * v.n * sizeof(double));
    v.q = malloc(4 * v.n * sizeof(double));
    v.accel = malloc(3 * v.n * sizeof(double));
    v.gyro = malloc(3 * v.n * sizeof(double));
    v.ned = malloc(3 * v.n * sizeof(double));
    v.raw2 = malloc(3 * v.n * sizeof(double));
    assert_true(ws && v.raw && v.t && v.truth && v.q && v.accel && v.gyro && v.ned && v.raw2);
    assert_status(fluxcal_sim_init(ws, size, o, &sim), FLUXCAL_OK);
    fluxcal_sim_columns_init(&c, FLUXCAL_SIM_COLUMNS_VERSION);
    c.raw_nT = v.raw;
    c.t_s = v.t;
    c.true_nT = v.truth;
    c.attitude_q = v.q;
    c.accel_m_s2 = v.accel;
    c.gyro_rad_s = v.gyro;
    c.field_ned_nT = v.ned;
    c.raw2_nT = v.raw2;
    assert_status(fluxcal_sim_read_columns(sim, v.n, &c, &got), FLUXCAL_OK);
    assert_int_equal(got, v.n);
    free(ws);
    return v;
}

static void vehicle_free(vehicle_run *v)
{
    free(v->raw);
    free(v->t);
    free(v->truth);
    free(v->q);
    free(v->accel);
    free(v->gyro);
    free(v->ned);
    free(v->raw2);
}

/* x turned by q's inverse (NED into the body frame). */
static void to_body(const double q[4], const double x[3], double out[3])
{
    double inverse[4];
    inverse[0] = q[0];
    inverse[1] = -q[1];
    inverse[2] = -q[2];
    inverse[3] = -q[3];
    assert_status(fluxcal_rotate_by_quaternions(1, inverse, x, out), FLUXCAL_OK);
}

/* The vehicle's sensor sees the NED field through its attitude and its
 * mounting, lagging the attitude by lag_s; the accelerometer sees gravity
 * through its own mounting; the gyro's rates turn one reported attitude
 * into the next; an aircraft keeps to its envelope and turns through all
 * headings. */
static void test_vehicle_run_is_the_model(void **state)
{
    fluxcal_sim_options o;
    vehicle_run v, lagged;
    double mount[4], accel_mount[4], lowest_pitch = 90.0, highest_pitch = -90.0, widest_roll = 0.0;
    int headings[36] = {0}, covered = 0;
    size_t k, n = 3000;
    int i;
    (void)state;
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.vehicle = FLUXCAL_SIM_AIRCRAFT;
    o.count = n;
    o.noise_nT = 0.0;
    o.accel_noise_m_s2 = o.gyro_noise_rad_s = 0.0;
    o.mount_rad[0] = 2.0 * DEG;
    o.mount_rad[1] = -1.5 * DEG;
    o.mount_rad[2] = 93.0 * DEG;
    o.accel_mount_rad[2] = 0.5 * DEG;
    v = vehicle_make(&o);
    fluxcal_quaternion_from_euler(o.mount_rad[0], o.mount_rad[1], o.mount_rad[2], mount);
    fluxcal_quaternion_from_euler(0.0, 0.0, 0.5 * DEG, accel_mount);
    for (k = 0; k < n; k++) {
        const double down[3] = {0.0, 0.0, -9.80665};
        double body[3], sensor[3], corrected[3], accel[3];
        double qw = v.q[4 * k], qx = v.q[4 * k + 1], qy = v.q[4 * k + 2], qz = v.q[4 * k + 3];
        double roll = atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)) / DEG;
        double pitch = asin(2.0 * (qw * qy - qz * qx)) / DEG;
        double yaw = atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)) / DEG;
        /* the field at inclination 60 deg by default */
        assert_near(v.ned[3 * k], 25000.0, 1e-9);
        assert_near(v.ned[3 * k + 2], 25000.0 * sqrt(3.0), 1e-9);
        to_body(v.q + 4 * k, v.ned + 3 * k, body);
        fluxcal_rotate_by_quaternions(1, mount, body, sensor);
        fluxcal_correct(&o.truth, v.raw + 3 * k, corrected);
        for (i = 0; i < 3; i++) {
            assert_near(corrected[i], sensor[i], 1e-6);
            assert_near(v.truth[3 * k + i], sensor[i], 1e-6);
        }
        to_body(v.q + 4 * k, down, body);
        fluxcal_rotate_by_quaternions(1, accel_mount, body, accel);
        for (i = 0; i < 3; i++)
            assert_near(v.accel[3 * k + i], accel[i], 1e-12);
        widest_roll = fmax(widest_roll, fabs(roll));
        lowest_pitch = fmin(lowest_pitch, pitch);
        highest_pitch = fmax(highest_pitch, pitch);
        if (!headings[(int)((yaw + 180.0) / 10.0) % 36]++)
            covered++;
        if (k + 1 < n) {
            /* q(t + dt) = q(t) (1, w dt / 2): the gyro's rates, to second order */
            double dt = v.t[k + 1] - v.t[k], half[4], w[3], next[4];
            for (i = 0; i < 3; i++)
                w[i] = 0.5 * (v.gyro[3 * k + i] + v.gyro[3 * (k + 1) + i]) * dt / 2.0;
            half[0] = qw - qx * w[0] - qy * w[1] - qz * w[2];
            half[1] = qw * w[0] + qx + qy * w[2] - qz * w[1];
            half[2] = qw * w[1] - qx * w[2] + qy + qz * w[0];
            half[3] = qw * w[2] + qx * w[1] - qy * w[0] + qz;
            memcpy(next, v.q + 4 * (k + 1), sizeof next);
            if (next[0] * half[0] + next[1] * half[1] + next[2] * half[2] + next[3] * half[3] < 0)
                for (i = 0; i < 4; i++)
                    next[i] = -next[i];
            for (i = 0; i < 4; i++)
                assert_near(half[i], next[i], 2e-4);
        }
    }
    assert_true(widest_roll > 29.0 && widest_roll <= 30.0 + 1e-9);
    assert_true(lowest_pitch < -4.9 && lowest_pitch >= -5.0 - 1e-9);
    assert_true(highest_pitch > 9.9 && highest_pitch <= 10.0 + 1e-9);
    assert_int_equal(covered, 36);
    /* the readings lag: 0.3 s at 10 Hz is the attitude three readings before */
    o.lag_s = 0.3;
    lagged = vehicle_make(&o);
    for (k = 3; k < n; k++)
        for (i = 0; i < 3; i++)
            assert_near(lagged.truth[3 * k + i], v.truth[3 * (k - 3) + i], 1e-6);
    assert_memory_equal(lagged.q, v.q, 4 * n * sizeof(double));
    vehicle_free(&v);
    vehicle_free(&lagged);
}

/* A vehicle's options are refused without a vehicle, out of range, or not
 * numbers; the paper's readings do not change with version 3. */
static void test_vehicle_options(void **state)
{
    fluxcal_sim_options o, old = sim_defaults(11, 50);
    size_t size = fluxcal_sim_workspace_size();
    void *ws = malloc(size);
    fluxcal_sim *sim;
    sim_run a, b;
    (void)state;
    assert_non_null(ws);
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.mount_rad[1] = 0.1;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.vehicle = 7;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.vehicle = FLUXCAL_SIM_TUMBLE;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_OK);
    o.gyro_noise_rad_s = -1.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.gyro_noise_rad_s = 0.0;
    o.lag_s = NAN;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_NONFINITE);
    /* version 2's struct and version 3's give the same readings */
    old.version = 2;
    a = sim_run_make(&old);
    old.version = FLUXCAL_SIM_OPTIONS_VERSION;
    b = sim_run_make(&old);
    assert_memory_equal(a.raw, b.raw, 3 * 50 * sizeof(double));
    sim_run_free(&a);
    sim_run_free(&b);
    free(ws);
}

/* A second magnetometer: its readings are its own errors on the body field
 * through its mounting, the first sensor's readings are the same with or
 * without it, it needs a vehicle, and without it the column is NaN. */
static void test_second_magnetometer(void **state)
{
    fluxcal_sim_options o;
    vehicle_run one, two;
    double mount2[4];
    size_t k, n = 500, size = fluxcal_sim_workspace_size();
    void *ws = malloc(size);
    fluxcal_sim *sim;
    double noise2 = 0.0;
    int i;
    (void)state;
    assert_non_null(ws);
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.vehicle = FLUXCAL_SIM_TUMBLE;
    o.count = n;
    o.mount_rad[2] = 10.0 * DEG;
    one = vehicle_make(&o);
    for (k = 0; k < 3 * n; k++)
        assert_true(isnan(one.raw2[k]));
    o.second = 1;
    o.second_mount_rad[0] = 180.0 * DEG;
    o.second_mount_rad[2] = -90.0 * DEG;
    two = vehicle_make(&o);
    assert_memory_equal(one.raw, two.raw, 3 * n * sizeof(double));
    fluxcal_quaternion_from_euler(o.second_mount_rad[0], 0.0, o.second_mount_rad[2], mount2);
    for (k = 0; k < n; k++) {
        double body[3], sensor[3], corrected[3];
        to_body(two.q + 4 * k, two.ned + 3 * k, body);
        fluxcal_rotate_by_quaternions(1, mount2, body, sensor);
        fluxcal_correct(&o.second_truth, two.raw2 + 3 * k, corrected);
        for (i = 0; i < 3; i++)
            noise2 += (corrected[i] - sensor[i]) * (corrected[i] - sensor[i]);
    }
    /* its noise is 1 nT per axis */
    assert_near(sqrt(noise2 / (3.0 * (double)n)), 1.0, 0.06);
    o.vehicle = FLUXCAL_SIM_NO_VEHICLE;
    o.second_mount_rad[0] = o.second_mount_rad[2] = 0.0;
    o.mount_rad[2] = 0.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.vehicle = FLUXCAL_SIM_TUMBLE;
    o.second_truth.scale[1] = -1.0;
    assert_status(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_ERR_BAD_PARAMS);
    vehicle_free(&one);
    vehicle_free(&two);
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
        cmocka_unit_test(test_version_1_and_constant_temperature),
        cmocka_unit_test(test_temperature_cycle_follows_the_model),
        cmocka_unit_test(test_thermal_run_is_recovered),
        cmocka_unit_test(test_bad_temperature_options),
        cmocka_unit_test(test_vehicle_run_is_the_model),
        cmocka_unit_test(test_vehicle_options),
        cmocka_unit_test(test_second_magnetometer),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
