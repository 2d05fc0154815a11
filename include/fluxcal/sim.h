/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_SIM_H
#define FLUXCAL_SIM_H

#include <stddef.h>
#include "export.h"
#include "model.h"
#include "workspace.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A simulated sensor: the paper's simulation by default (80 uniformly
 * random attitudes, |B| = 50000 nT, sigma 1 nT, the Table 1 presets:
 * non-orthogonality 0.15, 0.08, -0.03 deg, scale 1.002, 1.001, 0.998,
 * bias 53, 26, 81 nT). Random numbers come from GSL's MT19937, laid out in
 * the caller's workspace, so a seed gives the same samples everywhere. */

typedef struct fluxcal_sim fluxcal_sim;

#define FLUXCAL_SIM_OPTIONS_VERSION 4

/* What carries the sensor (options version 3). The values are fixed. */
enum {
    FLUXCAL_SIM_NO_VEHICLE = 0, /* the paper's: a random attitude per reading */
    FLUXCAL_SIM_TUMBLE = 1,     /* a vehicle turning smoothly through all attitudes */
    FLUXCAL_SIM_AIRCRAFT = 2    /* an aircraft's: roll +-30, pitch -5 to 10 deg, all headings */
};

typedef struct fluxcal_sim_options {
    unsigned int version;      /* FLUXCAL_SIM_OPTIONS_VERSION */
    unsigned long seed;        /* default 1 */
    size_t count;              /* samples in the run; default 80 */
    double rate_hz;            /* sample rate for timestamps; default 10 */
    double field_nT;           /* |B| at the start; default 50000 */
    double drift_nT;           /* |B| changes linearly by this much over the
                                  run; default 0 */
    double noise_nT;           /* sensor noise sigma per axis; default 1 */
    fluxcal_params truth;      /* the sensor's errors; default Table 1 */
    double reference_noise_nT; /* sigma of the scalar reference; default 0 */
    /* version 2: the sensor's temperature. It rises from temperature_low_C
     * at the first reading to temperature_high_C at the middle one and falls
     * back by the last (a chamber's cycle; default 25 and 25: constant), and
     * the biases and scale factors follow it as thermal.h's model has them,
     * truth holding at t0_C (default 25): b(T) = b + bias_tempco (T - t0),
     * k(T) = k (1 + scale_tempco (T - t0)); default no tempcos. The
     * temperature takes no random numbers: a seed gives the same readings
     * in every version. */
    double temperature_low_C, temperature_high_C;
    double t0_C;
    double bias_tempco_nT_per_K[3];
    double scale_tempco_per_K[3];
    /* version 3: a vehicle (FLUXCAL_SIM_TUMBLE or _AIRCRAFT; default none)
     * carries the sensor through a smooth attitude history in a field of
     * fixed direction, field_ned_nT (default all 0: field_nT at an
     * inclination of 60 deg, north and down; drift scales it). The sensor
     * sits in it at mount_rad (roll, pitch, yaw: u = R b, R = Rz(yaw)
     * Ry(pitch) Rx(roll), b the field in the body frame, as the vector
     * calibration's R); its readings lag the attitude by lag_s (the reading
     * at t sees the attitude at t - lag_s). The vehicle reports its attitude
     * with attitude_noise_rad per Euler angle (1-sigma), an accelerometer at
     * accel_mount_rad from the body reads gravity (9.80665 m/s^2, the vehicle
     * at rest or flying straight and level: no other acceleration) with
     * accel_noise_m_s2, and a gyro in the body frame its rate with
     * gyro_noise_rad_s. Defaults 0 but accel 0.01 m/s^2 and gyro
     * 0.001 rad/s. The motion and these draws are the vehicle's own: a seed
     * gives the paper's readings without a vehicle in every version. */
    int vehicle;
    double field_ned_nT[3];
    double mount_rad[3];
    double lag_s;
    double attitude_noise_rad;
    double accel_mount_rad[3];
    double accel_noise_m_s2;
    double gyro_noise_rad_s;
    /* version 4: a second magnetometer on the vehicle (second 1; a vehicle
     * needed), seeing the same field through its own errors second_truth
     * (default: biases -40, 60, 25 nT, scale factors 0.998, 1.003, 1.001,
     * angles -0.1, 0.05, 0.12 deg) from its mounting second_mount_rad (as
     * mount_rad) with second_noise_nT per axis (default 1), lagging as the
     * first. Its noise has a generator of its own: the first sensor's
     * readings are the same with or without it. */
    int second;
    fluxcal_params second_truth;
    double second_mount_rad[3];
    double second_noise_nT;
} fluxcal_sim_options;

/* Defaults for that version (1 to 4); an older struct is written only up
 * to its own size. */
FLUXCAL_API int fluxcal_sim_options_init(fluxcal_sim_options *options, unsigned int version);
/* The Table 1 presets. */
FLUXCAL_API void fluxcal_params_paper_table1(fluxcal_params *params);

FLUXCAL_API size_t fluxcal_sim_workspace_size(void);
FLUXCAL_API int fluxcal_sim_init(void *workspace, size_t workspace_size,
                                 const fluxcal_sim_options *options, fluxcal_sim **sim);

/* Up to n more samples of the run into raw_nT ((n,3), required) and, when not
 * NULL, reference_nT (n: the true |B| plus reference noise), t_s (n:
 * timestamps) and true_nT ((n,3): the noise-free true field). *produced is
 * set to the number written; 0 once the run's count is reached. */
FLUXCAL_API int fluxcal_sim_read(fluxcal_sim *sim, size_t n, double *raw_nT, double *reference_nT,
                                 double *t_s, double *true_nT, size_t *produced);

#define FLUXCAL_SIM_COLUMNS_VERSION 3

/* Where fluxcal_sim_read_columns() puts each column; NULL for one not
 * wanted but raw_nT. Later versions add columns at the end. */
typedef struct fluxcal_sim_columns {
    unsigned int version;  /* FLUXCAL_SIM_COLUMNS_VERSION */
    double *raw_nT;        /* (n,3), required */
    double *reference_nT;  /* n */
    double *t_s;           /* n */
    double *true_nT;       /* (n,3) */
    double *temperature_C; /* n: the sensor's temperature, degC */
    /* version 2: a vehicle's (NaN without one) */
    double *attitude_q;   /* (n,4): the attitude it reports, body to NED, qw qx qy qz */
    double *accel_m_s2;   /* (n,3): the accelerometer, in its own frame */
    double *gyro_rad_s;   /* (n,3): the gyro, in the body frame */
    double *field_ned_nT; /* (n,3): the field's vector in NED */
    /* version 3 */
    double *raw2_nT; /* (n,3): the second magnetometer's readings (NaN without one) */
} fluxcal_sim_columns;

/* Every column NULL (version 1 to 3). */
FLUXCAL_API int fluxcal_sim_columns_init(fluxcal_sim_columns *columns, unsigned int version);

/* fluxcal_sim_read() with the columns named: the same readings, and the
 * temperature. */
FLUXCAL_API int fluxcal_sim_read_columns(fluxcal_sim *sim, size_t n,
                                         const fluxcal_sim_columns *columns, size_t *produced);

#ifdef __cplusplus
}
#endif

#endif
