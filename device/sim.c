/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The built-in simulator: the paper's set-up by default (80 random
 * attitudes, |B| = 50000 nT, 1 nT noise, Table 1's errors), every part of
 * it an option: sim:seed=7,count=500,field=48000,noise=2,bias=100/-50/20,
 * scale=1/1/1,nonorth_deg=0/0/0,ref=0.05,drift=30,rate=10,realtime=1; and a
 * sensor whose temperature cycles from 10 to 40 degC and back with
 * temperature=10/40 (a reading's temperature then comes with it; one
 * number: constant), its biases and scale factors following it by
 * bias_tempco=1/-0.6/0.8 (nT/K) and scale_tempco=2e-5/-1e-5/3e-5 (1/K)
 * about t0=25 (degC; the errors above are at t0). A vehicle carries the
 * sensor with vehicle=aircraft (roll +-30, pitch -5 to 10 deg, all
 * headings) or vehicle=tumble (all attitudes), in the field field_ned=N/E/D
 * (nT; default field at 60 deg inclination), mounted at mount=R/P/Y (deg:
 * u = Rz(yaw) Ry(pitch) Rx(roll) b), its readings lagging the attitude by
 * lag=S seconds; the vehicle reports its attitude (qw qx qy qz) with
 * attitude_noise=DEG per angle, its accelerometer, at accel_mount=R/P/Y
 * (deg) from the body, reads gravity (m/s^2), and its gyro, in the body
 * frame, the body's rates (rad/s) with gyro_noise=RAD_S. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <fluxcal/fluxcal.h>

#include "angles.h"
#include "backend.h"
#include "numtext.h"

typedef struct sim_device {
    void *workspace;
    fluxcal_sim *sim;
    int has_reference, has_temperature, has_attitude;
    int realtime;
    double rate_hz;
    size_t count, produced; /* count 0: endless */
    struct timespec start;
} sim_device;

static const char sim_keys[] =
    "seed, count, rate, field, noise, bias, scale, nonorth_deg, ref, drift, realtime, "
    "temperature, t0, bias_tempco, scale_tempco, vehicle, field_ned, mount, lag, attitude_noise, "
    "accel_mount, gyro_noise, second, second_mount, second_noise";

static int parse_numbers(const char *text, size_t len, double *out, size_t n)
{
    size_t i = 0;
    const char *p = text, *end = text + len;
    for (;;) {
        const char *slash = memchr(p, '/', (size_t)(end - p));
        const char *stop = slash != NULL ? slash : end;
        if (i == n || num_parse(p, (size_t)(stop - p), &out[i]) != NUM_OK)
            return -1;
        i++;
        if (slash == NULL)
            break;
        p = slash + 1;
    }
    return i == n ? 0 : -1;
}

static void meta_number(fluxcal_device *dev, const char *key, double v)
{
    char text[32];
    snprintf(text, sizeof text, "%.12g", v);
    device_add_metadata(dev, key, text);
}

/* degrees: v is in radians and is shown in degrees. */
static void meta_triple(fluxcal_device *dev, const char *key, const double v[3], int degrees)
{
    char text[3 * 32];
    snprintf(text, sizeof text, "%.12g %.12g %.12g", degrees ? angle_deg(v[0]) : v[0],
             degrees ? angle_deg(v[1]) : v[1], degrees ? angle_deg(v[2]) : v[2]);
    device_add_metadata(dev, key, text);
}

/* item: "key=value" as given, for the message. */
static int bad(char *message, size_t size, const char *item, size_t len, const char *why)
{
    return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE, "sim: option '%.*s': %s", (int)len,
                       item, why);
}

static int sim_open(fluxcal_device *dev, void *priv, const char *options, size_t count_hint,
                    char *message, size_t size)
{
    sim_device *s = priv;
    fluxcal_sim_options o;
    const char *cursor = options, *key, *value;
    size_t key_len, value_len;
    int count_given = 0, status, item;
    fluxcal_sim_options_init(&o, FLUXCAL_SIM_OPTIONS_VERSION);
    while ((item = device_next_option(&cursor, &key, &key_len, &value, &value_len)) != 0) {
        size_t len = item > 0 ? key_len + 1 + value_len : key_len;
        double v[3];
#define KEY(name) device_key_is(key, key_len, name)
        if (item < 0)
            return bad(message, size, key, len, "expected key=value");
        if (KEY("vehicle")) {
            if (value_len == 8 && memcmp(value, "aircraft", 8) == 0)
                o.vehicle = FLUXCAL_SIM_AIRCRAFT;
            else if (value_len == 6 && memcmp(value, "tumble", 6) == 0)
                o.vehicle = FLUXCAL_SIM_TUMBLE;
            else
                return bad(message, size, key, len, "expected aircraft or tumble");
            s->has_attitude = 1;
        } else if (KEY("second")) {
            if (!(value_len == 1 && (value[0] == '0' || value[0] == '1')))
                return bad(message, size, key, len, "expected 1 (a second magnetometer) or 0");
            o.second = value[0] == '1';
        } else if (KEY("field_ned") || KEY("mount") || KEY("accel_mount") || KEY("second_mount")) {
            int k;
            if (parse_numbers(value, value_len, v, 3) < 0)
                return bad(message, size, key, len,
                           !KEY("field_ned") ? "expected roll/pitch/yaw in degrees"
                                             : "expected the field's north/east/down in nT");
            for (k = 0; k < 3; k++) {
                if (KEY("mount"))
                    o.mount_rad[k] = angle_rad(v[k]);
                else if (KEY("accel_mount"))
                    o.accel_mount_rad[k] = angle_rad(v[k]);
                else if (KEY("second_mount"))
                    o.second_mount_rad[k] = angle_rad(v[k]);
                else
                    o.field_ned_nT[k] = v[k];
            }
        } else if (KEY("temperature")) {
            if (parse_numbers(value, value_len, v, 2) == 0) {
                o.temperature_low_C = v[0];
                o.temperature_high_C = v[1];
            } else if (parse_numbers(value, value_len, v, 1) == 0) {
                o.temperature_low_C = o.temperature_high_C = v[0];
            } else {
                return bad(message, size, key, len,
                           "expected a temperature range LOW/HIGH or one temperature, degC");
            }
            s->has_temperature = 1;
        } else if (KEY("bias") || KEY("scale") || KEY("nonorth_deg") || KEY("bias_tempco") ||
                   KEY("scale_tempco")) {
            if (parse_numbers(value, value_len, v, 3) < 0)
                return bad(message, size, key, len, "expected three numbers x/y/z");
            if (KEY("bias"))
                memcpy(o.truth.bias_nT, v, sizeof v);
            else if (KEY("scale"))
                memcpy(o.truth.scale, v, sizeof v);
            else if (KEY("bias_tempco"))
                memcpy(o.bias_tempco_nT_per_K, v, sizeof v);
            else if (KEY("scale_tempco"))
                memcpy(o.scale_tempco_per_K, v, sizeof v);
            else {
                int k;
                for (k = 0; k < 3; k++)
                    o.truth.nonorth_rad[k] = angle_rad(v[k]);
            }
        } else {
            if (num_parse(value, value_len, &v[0]) != NUM_OK)
                return bad(message, size, key, len, "expected a number");
            if (KEY("seed") || KEY("count") || KEY("realtime")) {
                if (!(v[0] >= 0.0 && v[0] == floor(v[0]) && v[0] <= 4294967295.0))
                    return bad(message, size, key, len, "expected a whole number");
                if (KEY("seed"))
                    o.seed = (unsigned long)v[0];
                else if (KEY("count")) {
                    o.count = (size_t)v[0];
                    count_given = 1;
                } else
                    s->realtime = v[0] != 0.0;
            } else if (KEY("rate")) {
                o.rate_hz = v[0];
            } else if (KEY("field")) {
                o.field_nT = v[0];
            } else if (KEY("noise")) {
                o.noise_nT = v[0];
            } else if (KEY("ref")) {
                if (!(v[0] >= 0.0))
                    return bad(message, size, key, len, "the reference noise must be >= 0");
                o.reference_noise_nT = v[0];
                s->has_reference = 1;
            } else if (KEY("drift")) {
                o.drift_nT = v[0];
            } else if (KEY("t0")) {
                o.t0_C = v[0];
            } else if (KEY("lag")) {
                o.lag_s = v[0];
            } else if (KEY("attitude_noise")) {
                if (!(v[0] >= 0.0))
                    return bad(message, size, key, len, "the attitude noise must be >= 0 deg");
                o.attitude_noise_rad = angle_rad(v[0]);
            } else if (KEY("second_noise")) {
                if (!(v[0] >= 0.0))
                    return bad(message, size, key, len, "the noise must be >= 0 nT");
                o.second_noise_nT = v[0];
            } else if (KEY("gyro_noise")) {
                if (!(v[0] >= 0.0))
                    return bad(message, size, key, len, "the gyro noise must be >= 0 rad/s");
                o.gyro_noise_rad_s = v[0];
            } else {
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "sim: unknown option '%.*s' (options: %s)", (int)key_len, key,
                                   sim_keys);
            }
        }
#undef KEY
    }
    if (!count_given && count_hint > 0)
        o.count = count_hint;
    s->count = o.count;
    if (o.count == 0) {
        if (o.drift_nT != 0.0 || o.temperature_low_C != o.temperature_high_C) {
            snprintf(message, size, "sim: %s needs a finite count",
                     o.drift_nT != 0.0 ? "drift" : "a temperature cycle");
            return FLUXCAL_DEVICE_ERR_USAGE;
        }
        o.count = SIZE_MAX; /* endless */
    }
    s->workspace = malloc(fluxcal_sim_workspace_size());
    if (s->workspace == NULL) {
        snprintf(message, size, "out of memory");
        return FLUXCAL_DEVICE_ERR_MEMORY;
    }
    status = fluxcal_sim_init(s->workspace, fluxcal_sim_workspace_size(), &o, &s->sim);
    if (status != FLUXCAL_OK) {
        free(s->workspace);
        s->workspace = NULL;
        snprintf(message, size, "sim: %s%s", fluxcal_strerror(status),
                 o.vehicle == FLUXCAL_SIM_NO_VEHICLE &&
                         (o.second || o.lag_s != 0.0 || o.attitude_noise_rad != 0.0 ||
                          o.mount_rad[0] != 0.0 || o.mount_rad[1] != 0.0 || o.mount_rad[2] != 0.0 ||
                          o.field_ned_nT[0] != 0.0 || o.field_ned_nT[1] != 0.0 ||
                          o.field_ned_nT[2] != 0.0)
                     ? " (field_ned, mount, lag, attitude_noise and second are a vehicle's: give "
                       "vehicle=aircraft or vehicle=tumble)"
                     : "");
        return FLUXCAL_DEVICE_ERR_USAGE;
    }
    s->rate_hz = o.rate_hz;
    clock_gettime(CLOCK_MONOTONIC, &s->start);
    device_set_reference(dev, s->has_reference);
    device_set_temperature(dev, s->has_temperature);
    device_set_attitude(dev, s->has_attitude);
    device_set_accel(dev, s->has_attitude); /* a vehicle's accelerometer */
    device_set_gyro(dev, s->has_attitude);  /* and gyro */
    device_set_second(dev, o.second);
    {
        char text[32];
        snprintf(text, sizeof text, "%lu", o.seed);
        device_add_metadata(dev, "sim.seed", text);
    }
    if (s->count > 0) {
        char text[32];
        snprintf(text, sizeof text, "%zu", s->count);
        device_add_metadata(dev, "sim.count", text);
    }
    meta_number(dev, "sim.rate_hz", o.rate_hz);
    meta_number(dev, "sim.field_nT", o.field_nT);
    meta_number(dev, "sim.drift_nT", o.drift_nT);
    meta_number(dev, "sim.noise_nT", o.noise_nT);
    if (s->has_reference)
        meta_number(dev, "sim.reference_noise_nT", o.reference_noise_nT);
    meta_triple(dev, "sim.true_bias_nT", o.truth.bias_nT, 0);
    meta_triple(dev, "sim.true_scale", o.truth.scale, 0);
    meta_triple(dev, "sim.true_nonorthogonality_deg", o.truth.nonorth_rad, 1);
    if (s->has_attitude) {
        double ned[3];
        device_add_metadata(dev, "sim.vehicle",
                            o.vehicle == FLUXCAL_SIM_AIRCRAFT ? "aircraft" : "tumble");
        ned[0] = o.field_ned_nT[0], ned[1] = o.field_ned_nT[1], ned[2] = o.field_ned_nT[2];
        if (ned[0] == 0.0 && ned[1] == 0.0 && ned[2] == 0.0)
            ned[0] = 0.5 * o.field_nT, ned[2] = 0.8660254037844386 * o.field_nT;
        meta_triple(dev, "sim.field_ned_nT", ned, 0);
        meta_triple(dev, "sim.true_mount_deg", o.mount_rad, 1);
        meta_number(dev, "sim.true_lag_s", o.lag_s);
        meta_number(dev, "sim.attitude_noise_deg", angle_deg(o.attitude_noise_rad));
        meta_number(dev, "sim.gyro_noise_rad_s", o.gyro_noise_rad_s);
    }
    if (o.second) {
        meta_triple(dev, "sim.second_true_bias_nT", o.second_truth.bias_nT, 0);
        meta_triple(dev, "sim.second_true_scale", o.second_truth.scale, 0);
        meta_triple(dev, "sim.second_true_nonorthogonality_deg", o.second_truth.nonorth_rad, 1);
        meta_triple(dev, "sim.second_true_mount_deg", o.second_mount_rad, 1);
        meta_number(dev, "sim.second_noise_nT", o.second_noise_nT);
    }
    if (s->has_temperature) {
        double range[3] = {o.temperature_low_C, o.temperature_high_C, o.t0_C};
        meta_triple(dev, "sim.temperature_low_high_t0_C", range, 0);
        meta_triple(dev, "sim.true_bias_tempco_nT_per_K", o.bias_tempco_nT_per_K, 0);
        meta_triple(dev, "sim.true_scale_tempco_per_K", o.scale_tempco_per_K, 0);
    }
    return FLUXCAL_DEVICE_OK;
}

static int sim_read(fluxcal_device *dev, void *priv, fluxcal_reading *out, double *temperature_C,
                    size_t max, int timeout_ms, size_t *got, char *message, size_t size)
{
    sim_device *s = priv;
    double raw[3 * 64], ref[64], t[64], temperature[64], attitude[4 * 64], accel[3 * 64];
    double gyro[3 * 64], *gyro_out = device_gyro(dev), raw2[3 * 64], *raw2_out = device_second(dev);
    double *attitude_out = device_attitude(dev), *accel_out = device_accel(dev);
    size_t want = max < 64 ? max : 64, produced = 0, k;
    fluxcal_sim_columns columns;
    int status;
    if (s->count > 0 && s->produced >= s->count)
        return FLUXCAL_DEVICE_END;
    if (s->realtime) {
        /* Readings come when their time is due, as from an instrument. */
        if (!device_wait_until(&s->start, (double)s->produced / s->rate_hz, timeout_ms))
            return FLUXCAL_DEVICE_TIMEOUT;
        k = (size_t)(device_elapsed_s(&s->start) * s->rate_hz) + 1 - s->produced;
        if (k < want)
            want = k;
    }
    fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION);
    columns.raw_nT = raw;
    columns.reference_nT = ref;
    columns.t_s = t;
    columns.temperature_C = temperature;
    columns.attitude_q = attitude;
    columns.accel_m_s2 = accel;
    columns.gyro_rad_s = gyro;
    columns.raw2_nT = raw2;
    status = fluxcal_sim_read_columns(s->sim, want, &columns, &produced);
    if (status != FLUXCAL_OK) {
        snprintf(message, size, "sim: %s", fluxcal_strerror(status));
        return FLUXCAL_DEVICE_ERR_IO;
    }
    if (produced == 0)
        return FLUXCAL_DEVICE_END;
    for (k = 0; k < produced; k++) {
        out[k].t_s = t[k];
        memcpy(out[k].b_nT, raw + 3 * k, sizeof out[k].b_nT);
        out[k].ref_nT = s->has_reference ? ref[k] : NAN;
        if (temperature_C != NULL)
            temperature_C[k] = temperature[k];
        if (attitude_out != NULL)
            memcpy(attitude_out + 4 * k, attitude + 4 * k, 4 * sizeof(double));
        if (accel_out != NULL)
            memcpy(accel_out + 3 * k, accel + 3 * k, 3 * sizeof(double));
        if (gyro_out != NULL)
            memcpy(gyro_out + 3 * k, gyro + 3 * k, 3 * sizeof(double));
        if (raw2_out != NULL)
            memcpy(raw2_out + 3 * k, raw2 + 3 * k, 3 * sizeof(double));
    }
    s->produced += produced;
    *got = produced;
    return FLUXCAL_DEVICE_OK;
}

static void sim_close(void *priv)
{
    sim_device *s = priv;
    free(s->workspace);
}

static void sim_enumerate(void (*found)(void *context, const char *uri, const char *description),
                          void *context)
{
    found(context, "sim", "built-in simulator (the paper's set-up; options: sim:seed=N,...)");
}

const device_backend device_backend_sim = {"sim",    sizeof(sim_device), sim_open,
                                           sim_read, sim_close,          sim_enumerate};
