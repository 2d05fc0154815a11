/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libfluxcal-device's public door, on the back-ends that need no hardware
 * (sim, file): readings in columns, the temperature among them, the same
 * readings as fluxcal_device_read() gives. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include <fluxcal/device.h>
#include <fluxcal/fluxcal.h>

#define CHAMBER "sim:seed=5,count=41,temperature=10/40,bias_tempco=1/-0.6/0.8"

typedef struct columns_block {
    double t_s[64], b_nT[192], ref_nT[64], temperature_C[64];
    fluxcal_device_columns columns;
} columns_block;

static void columns_point(columns_block *c)
{
    assert_int_equal(fluxcal_device_columns_init(&c->columns, FLUXCAL_DEVICE_COLUMNS_VERSION),
                     FLUXCAL_DEVICE_OK);
    c->columns.t_s = c->t_s;
    c->columns.b_nT = c->b_nT;
    c->columns.ref_nT = c->ref_nT;
    c->columns.temperature_C = c->temperature_C;
}

static fluxcal_device *open_device(const char *uri)
{
    fluxcal_device *dev = NULL;
    char message[256] = "";
    int status = fluxcal_device_open(uri, NULL, &dev, message, sizeof message);
    if (status != FLUXCAL_DEVICE_OK)
        fail_msg("%s: %s", uri, message);
    return dev;
}

/* Every reading of the run, in blocks of up to max. */
static size_t read_all(fluxcal_device *dev, columns_block *into, size_t max)
{
    size_t total = 0;
    for (;;) {
        columns_block part;
        size_t got = 0, k;
        char message[256];
        int status;
        columns_point(&part);
        status = fluxcal_device_read_columns(dev, &part.columns, max, 100, &got, message,
                                             sizeof message);
        if (status == FLUXCAL_DEVICE_END)
            return total;
        assert_int_equal(status, FLUXCAL_DEVICE_OK);
        assert_true(total + got <= 64);
        for (k = 0; k < got; k++) {
            into->t_s[total + k] = part.t_s[k];
            memcpy(into->b_nT + 3 * (total + k), part.b_nT + 3 * k, 3 * sizeof(double));
            into->ref_nT[total + k] = part.ref_nT[k];
            into->temperature_C[total + k] = part.temperature_C[k];
        }
        total += got;
    }
}

static void test_the_simulated_chamber_reports_its_temperature(void **state)
{
    fluxcal_device *dev = open_device(CHAMBER), *plain;
    fluxcal_reading readings[64];
    columns_block c;
    size_t n, got = 0, k;
    (void)state;
    assert_true(fluxcal_device_has_temperature(dev));
    assert_false(fluxcal_device_has_reference(dev));
    n = read_all(dev, &c, 7);
    assert_int_equal(n, 41);
    assert_true(c.temperature_C[0] == 10.0);
    assert_true(fabs(c.temperature_C[20] - 40.0) < 1e-12);
    assert_true(fabs(c.temperature_C[40] - 10.0) < 1e-12);
    for (k = 0; k < n; k++)
        assert_true(isnan(c.ref_nT[k]));
    assert_int_equal(fluxcal_device_counter(dev, FLUXCAL_DEVICE_READINGS), 41);
    fluxcal_device_close(dev);
    /* the plain read of the same run: the same readings, bit for bit */
    plain = open_device(CHAMBER);
    assert_int_equal(fluxcal_device_read(plain, readings, 64, 100, &got, NULL, 0),
                     FLUXCAL_DEVICE_OK);
    assert_int_equal(got, 41);
    for (k = 0; k < got; k++) {
        assert_memory_equal(readings[k].b_nT, c.b_nT + 3 * k, 3 * sizeof(double));
        assert_true(readings[k].t_s == c.t_s[k]);
    }
    fluxcal_device_close(plain);
}

static void test_a_device_without_temperature_gives_nan(void **state)
{
    fluxcal_device *dev = open_device("sim:count=5,ref=0.1");
    columns_block c;
    size_t n, k;
    (void)state;
    assert_false(fluxcal_device_has_temperature(dev));
    n = read_all(dev, &c, 64);
    assert_int_equal(n, 5);
    for (k = 0; k < n; k++) {
        assert_true(isnan(c.temperature_C[k]));
        assert_true(c.ref_nT[k] > 49000.0);
    }
    fluxcal_device_close(dev);
}

/* A sample file's temp column comes back as the device's temperature;
 * columns left NULL are not written. */
static void test_a_file_replays_its_temperature(void **state)
{
    char path[] = "/tmp/fluxcal-columns-XXXXXX";
    char uri[64];
    int fd = mkstemp(path);
    FILE *fp = fdopen(fd, "w");
    fluxcal_device *dev;
    fluxcal_device_columns only;
    double b[9], temperature[3] = {0, 0, 0};
    size_t got = 0;
    (void)state;
    fputs("# a chamber log\nt,bx,by,bz,temp\n0,1,2,3,20.5\n1,4,5,6,21\n2,7,8,9,-3.25\n", fp);
    fclose(fp);
    snprintf(uri, sizeof uri, "file:%s", path);
    dev = open_device(uri);
    assert_true(fluxcal_device_has_temperature(dev));
    fluxcal_device_columns_init(&only, FLUXCAL_DEVICE_COLUMNS_VERSION);
    only.b_nT = b;
    only.temperature_C = temperature;
    assert_int_equal(fluxcal_device_read_columns(dev, &only, 3, 100, &got, NULL, 0),
                     FLUXCAL_DEVICE_OK);
    assert_int_equal(got, 3);
    assert_true(b[4] == 5.0 && b[8] == 9.0);
    assert_true(temperature[0] == 20.5 && temperature[1] == 21.0 && temperature[2] == -3.25);
    fluxcal_device_close(dev);
    unlink(path);
}

/* A simulated vehicle's attitude comes with each reading, the same as the
 * core simulator's; a file's roll, pitch, yaw come back as quaternions; a
 * device without an attitude gives NaN, a version 2 caller none; a
 * vehicle's options without a vehicle are refused in words. */
static void test_attitude_columns(void **state)
{
    char path[] = "/tmp/fluxcal-attitude-XXXXXX", uri[64], message[256] = "";
    int fd = mkstemp(path);
    FILE *fp = fdopen(fd, "w");
    fluxcal_device *dev;
    fluxcal_device_columns columns;
    fluxcal_sim_options o;
    fluxcal_sim_columns sc;
    fluxcal_sim *sim;
    double b[3 * 20], q[4 * 20], raw[3 * 20], expect[4 * 20], rpy[3] = {10.0, -5.0, 200.0};
    double accel[3 * 20], accel_expect[3 * 20], gyro[3 * 20], gyro_expect[3 * 20];
    double b2[3 * 20], b2_expect[3 * 20];
    size_t got = 0, k, size = fluxcal_sim_workspace_size();
    void *ws = malloc(size);
    (void)state;
    assert_non_null(ws);
    dev = open_device(
        "sim:vehicle=tumble,mount=1/2/3,lag=0.05,count=20,seed=9,gyro_noise=0.002,second=1");
    assert_true(fluxcal_device_has_attitude(dev));
    assert_true(fluxcal_device_has_accel(dev));
    assert_true(fluxcal_device_has_gyro(dev));
    assert_true(fluxcal_device_has_second_sensor(dev));
    fluxcal_device_columns_init(&columns, FLUXCAL_DEVICE_COLUMNS_VERSION);
    columns.b_nT = b;
    columns.attitude_q = q;
    columns.accel = accel;
    columns.gyro_rad_s = gyro;
    columns.b2_nT = b2;
    assert_int_equal(fluxcal_device_read_columns(dev, &columns, 20, 100, &got, NULL, 0),
                     FLUXCAL_DEVICE_OK);
    assert_int_equal(got, 20);
    fluxcal_device_close(dev);
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    o.vehicle = FLUXCAL_SIM_TUMBLE;
    o.count = 20;
    o.seed = 9;
    o.lag_s = 0.05;
    o.gyro_noise_rad_s = 0.002;
    o.second = 1;
    for (k = 0; k < 3; k++)
        o.mount_rad[k] = (double)(k + 1) * 3.14159265358979323846 / 180.0;
    assert_int_equal(fluxcal_sim_init(ws, size, &o, &sim), FLUXCAL_OK);
    fluxcal_sim_columns_init(&sc, FLUXCAL_SIM_COLUMNS_VERSION);
    sc.raw_nT = raw;
    sc.attitude_q = expect;
    sc.accel_m_s2 = accel_expect;
    sc.gyro_rad_s = gyro_expect;
    sc.raw2_nT = b2_expect;
    assert_int_equal(fluxcal_sim_read_columns(sim, 20, &sc, &got), FLUXCAL_OK);
    assert_memory_equal(q, expect, sizeof q);
    assert_memory_equal(accel, accel_expect, sizeof accel);
    assert_memory_equal(gyro, gyro_expect, sizeof gyro);
    assert_memory_equal(b2, b2_expect, sizeof b2);
    for (k = 0; k < 3 * 20; k++) /* (the mounting in degrees, as parsed, to the last bit) */
        assert_true(fabs(b[k] - raw[k]) < 1e-6);
    free(ws);
    /* a file's Euler angles */
    fputs("t,bx,by,bz,roll,pitch,yaw,gx,gy,gz\n0,1,2,3,10,-5,200,0.25,-0.5,1.5\n", fp);
    fclose(fp);
    snprintf(uri, sizeof uri, "file:%s", path);
    dev = open_device(uri);
    assert_true(fluxcal_device_has_attitude(dev));
    assert_int_equal(fluxcal_device_read_columns(dev, &columns, 20, 100, &got, NULL, 0),
                     FLUXCAL_DEVICE_OK);
    assert_int_equal(got, 1);
    assert_int_equal(fluxcal_quaternions_from_euler_deg(1, rpy, expect), FLUXCAL_OK);
    assert_memory_equal(q, expect, 4 * sizeof(double));
    assert_true(fluxcal_device_has_gyro(dev));
    assert_true(gyro[0] == 0.25 && gyro[1] == -0.5 && gyro[2] == 1.5);
    fluxcal_device_close(dev);
    unlink(path);
    /* none: NaN; a version 2 caller's struct ends before the column */
    dev = open_device("sim:count=2");
    assert_false(fluxcal_device_has_attitude(dev));
    assert_int_equal(fluxcal_device_read_columns(dev, &columns, 2, 100, &got, NULL, 0),
                     FLUXCAL_DEVICE_OK);
    assert_true(isnan(q[0]) && isnan(q[7]));
    assert_false(fluxcal_device_has_accel(dev));
    assert_true(isnan(accel[0]) && isnan(accel[5]));
    assert_false(fluxcal_device_has_gyro(dev));
    assert_true(isnan(gyro[0]) && isnan(gyro[5]));
    assert_false(fluxcal_device_has_second_sensor(dev));
    assert_true(isnan(b2[0]) && isnan(b2[5]));
    fluxcal_device_close(dev);
    assert_int_equal(fluxcal_device_open("sim:mount=0/0/90", NULL, &dev, message, sizeof message),
                     FLUXCAL_DEVICE_ERR_USAGE);
    assert_non_null(strstr(message, "give vehicle=aircraft or vehicle=tumble"));
    assert_int_equal(fluxcal_device_open("sim:vehicle=boat", NULL, &dev, message, sizeof message),
                     FLUXCAL_DEVICE_ERR_USAGE);
    assert_non_null(strstr(message, "expected aircraft or tumble"));
}

/* A version 1 caller's columns end before over_range: they read as before,
 * and a file's over_range column reaches a version 2 caller's. */
static void test_over_range_columns(void **state)
{
    FILE *fp = fopen("over_range_columns.csv", "w");
    fluxcal_device *dev;
    fluxcal_device_columns v1, v2;
    double b[3 * 4];
    unsigned char flags[4];
    char message[128] = "";
    size_t got = 0;
    (void)state;
    assert_non_null(fp);
    fputs("bx,by,bz,over_range\n1,2,3,0\n4,5,6,1\n7,8,9,0\n", fp);
    fclose(fp);
    dev = open_device("file:over_range_columns.csv");
    assert_true(fluxcal_device_has_over_range(dev));
    assert_int_equal(fluxcal_device_columns_init(&v1, 1), FLUXCAL_DEVICE_OK);
    v1.b_nT = b;
    assert_int_equal(fluxcal_device_read_columns(dev, &v1, 1, 0, &got, message, sizeof message),
                     FLUXCAL_DEVICE_OK);
    assert_int_equal(got, 1);
    fluxcal_device_columns_init(&v2, FLUXCAL_DEVICE_COLUMNS_VERSION);
    v2.b_nT = b;
    v2.over_range = flags;
    assert_int_equal(fluxcal_device_read_columns(dev, &v2, 4, 0, &got, message, sizeof message),
                     FLUXCAL_DEVICE_OK);
    assert_int_equal(got, 2);
    assert_int_equal(flags[0], 1);
    assert_int_equal(flags[1], 0);
    fluxcal_device_close(dev);
    remove("over_range_columns.csv");
    dev = open_device("sim:count=5");
    assert_false(fluxcal_device_has_over_range(dev));
    fluxcal_device_close(dev);
}

static void test_bad_columns(void **state)
{
    fluxcal_device *dev = open_device("sim:count=5");
    fluxcal_device_columns columns;
    char message[128] = "";
    size_t got = 9;
    (void)state;
    assert_int_equal(fluxcal_device_columns_init(&columns, FLUXCAL_DEVICE_COLUMNS_VERSION + 1),
                     FLUXCAL_DEVICE_ERR_USAGE);
    assert_int_equal(fluxcal_device_columns_init(NULL, 1), FLUXCAL_DEVICE_ERR_USAGE);
    fluxcal_device_columns_init(&columns, FLUXCAL_DEVICE_COLUMNS_VERSION);
    assert_int_equal(
        fluxcal_device_read_columns(dev, &columns, 5, 0, &got, message, sizeof message),
        FLUXCAL_DEVICE_ERR_USAGE);
    assert_int_equal(got, 0);
    assert_non_null(strstr(message, "no buffer"));
    columns.version = 7;
    assert_int_equal(
        fluxcal_device_read_columns(dev, &columns, 5, 0, &got, message, sizeof message),
        FLUXCAL_DEVICE_ERR_USAGE);
    assert_non_null(strstr(message, "version"));
    assert_int_equal(fluxcal_device_read_columns(dev, NULL, 5, 0, &got, NULL, 0),
                     FLUXCAL_DEVICE_ERR_USAGE);
    assert_false(fluxcal_device_has_temperature(NULL));
    fluxcal_device_close(dev);
}

static void test_sim_temperature_options_are_checked(void **state)
{
    static const char *const bad[] = {"sim:temperature=warm",          "sim:temperature=1/2/3",
                                      "sim:bias_tempco=1/2",           "sim:t0=hot",
                                      "sim:count=0,temperature=10/40", "sim:temperature=-300/20"};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        fluxcal_device *dev = NULL;
        char message[256] = "";
        assert_int_equal(fluxcal_device_open(bad[i], NULL, &dev, message, sizeof message),
                         FLUXCAL_DEVICE_ERR_USAGE);
        assert_null(dev);
        assert_non_null(strstr(message, "sim:"));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_simulated_chamber_reports_its_temperature),
        cmocka_unit_test(test_a_device_without_temperature_gives_nan),
        cmocka_unit_test(test_a_file_replays_its_temperature),
        cmocka_unit_test(test_attitude_columns),
        cmocka_unit_test(test_bad_columns),
        cmocka_unit_test(test_over_range_columns),
        cmocka_unit_test(test_sim_temperature_options_are_checked),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
