/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_TESTS_SCENARIO_H
#define FLUXCAL_TESTS_SCENARIO_H

/* Simulated acquisitions beyond the core simulator's uniformly random
 * attitudes: a sensor turned by hand (a smooth walk of the field direction)
 * and a turntable raster, with truth drawn over a whole range of sensors.
 * Shared by the tests and the bench, so both judge the same cases. */

#include <stddef.h>
#include <stdint.h>

#include <fluxcal/fluxcal.h>

typedef enum scenario_order {
    SCENARIO_RANDOM = 0, /* independent uniform directions */
    SCENARIO_WALK = 1,   /* a smooth random walk of the direction */
    SCENARIO_RASTER = 2  /* turntable: rows of elevation, azimuth sweeps */
} scenario_order;

typedef struct scenario {
    size_t n;
    int order;                 /* scenario_order */
    double field_nT;           /* |B| at the first sample */
    double drift_nT;           /* |B| changes linearly by this over the run */
    double noise_nT;           /* sensor noise per axis */
    double reference_noise_nT; /* of the reference channel */
    fluxcal_params truth;
} scenario;

typedef struct scenario_run {
    size_t n;
    double *raw;       /* (n,3) */
    double *reference; /* (n) |B_k| + reference noise */
    double *field;     /* (n,3) the true field */
} scenario_run;

/* splitmix64: small, seedable, the same everywhere. */
typedef struct scenario_rng {
    uint64_t state;
} scenario_rng;

void scenario_rng_seed(scenario_rng *rng, uint64_t seed);
double scenario_uniform(scenario_rng *rng); /* [0, 1) */
double scenario_gaussian(scenario_rng *rng);
void scenario_direction(scenario_rng *rng, double d[3]);

/* A sensor drawn uniformly from: offsets of magnitude up to max_offset_nT in
 * a uniform direction, scale factors within 1 +- max_scale_error, angles
 * within +-max_angle_rad. */
void scenario_random_truth(scenario_rng *rng, double max_offset_nT, double max_scale_error,
                           double max_angle_rad, fluxcal_params *truth);

/* Fill run (malloc'd arrays; free with scenario_run_free). Returns 0, or -1
 * out of memory. */
int scenario_make(const scenario *s, scenario_rng *rng, scenario_run *run);
void scenario_run_free(scenario_run *run);

/* Contamination of an acquisition, in the words: spikes (a bit
 * error, a cable knocked), a burst (a door, a person with keys) and a
 * passing disturbance (a vehicle). */
typedef enum scenario_contamination {
    SCENARIO_CLEAN = 0,
    SCENARIO_SPIKES = 1, /* 2 % of the readings: one axis off by 2-20 uT */
    SCENARIO_BURST = 2,  /* 20 consecutive readings in a 300 nT field disturbance */
    SCENARIO_PASSING = 3 /* a 300 nT field disturbance rising and falling, 1/e
                            half-width 15 readings */
} scenario_contamination;

/* Contaminate the n readings raw of a sensor with truth (the disturbances
 * pass through its model: the sensor sees B + d), marking in touched (n
 * flags, zeroed by the caller) the readings changed by more than a tenth
 * of the noise. */
void scenario_contaminate(int kind, const fluxcal_params *truth, double noise, scenario_rng *rng,
                          size_t n, double *raw, unsigned char *touched);

/* A fluxgate read at rate_hz beside a scalar magnetometer that logs |B| at
 * log_hz on its own clock, offset_s behind (its time t_log is t - offset_s
 * on the fluxgate's clock), through a field that varies: field_nT plus a
 * sine of amplitude_nT and period_s. The log covers the whole run but for a
 * gap (no entries) from gap_from_s to gap_to_s (fluxgate time; equal: none).
 * Directions uniformly random. */
typedef struct log_scenario {
    size_t n;
    double rate_hz, log_hz, offset_s;
    double field_nT, amplitude_nT, period_s;
    double noise_nT, log_noise_nT;
    double gap_from_s, gap_to_s;
    fluxcal_params truth;
} log_scenario;

typedef struct log_run {
    size_t n, m;
    double *t, *raw, *field_nT; /* per reading: its time, (n,3), the true |B| */
    double *log_t, *log_nT;     /* the log's m entries, on its own clock */
} log_run;

/* The survey the log tests share: 3000 readings at 10 Hz in a field
 * wandering by 20 nT over 300 s, a 1 Hz log 2.5 s ahead with a gap from
 * 100 to 110 s, the paper's sensor (1 nT noise, the log's 0.05 nT). */
void log_scenario_survey(log_scenario *s);
int log_scenario_make(const log_scenario *s, scenario_rng *rng, log_run *run);
void log_run_free(log_run *run);

/* A coil facility (the vector calibration): n applied fields of 20 to 80 uT
 * in uniform directions (ref, 3 each) and the readings (raw) of the paper's
 * sensor mounted at scenario_mount_deg (roll, pitch, yaw: R = Rz Ry Rx),
 * noise per axis. */
extern const double scenario_mount_deg[3];
void scenario_rotation(const double rpy[3], double r[9]);
void scenario_coil(size_t n, uint64_t seed, double noise, double *raw, double *ref);
/* The core simulator's run of options (a vehicle's, options version 3 or
 * later): options->count readings into the columns given (their raw_nT
 * required, the others where not NULL). 0, or -1. */
int scenario_flight(const fluxcal_sim_options *options, const fluxcal_sim_columns *columns);
/* The plain linear least-squares fit of B2 = M B_ref + c to n readings, as
 * a peer would write it, and its mean squared held-out vector error
 * |M^-1 (B2 - c) - B_ref|^2 over m others. */
double scenario_linear_vector_error(size_t n, const double *raw, const double *ref, size_t m,
                                    const double *test_raw, const double *test_ref);

/* A sensor with temperature terms: the paper's at 25 degC with bias
 * tempcos 1, -0.6, 0.8 nT/K and scale tempcos 20, -10, 30 ppm/K; and n of
 * its readings in uniform attitudes as the temperature ramps from t_lo to
 * t_hi and back (t, one each), in 50000 nT with 1 nT of noise per axis. */
void scenario_thermal_truth(fluxcal_thermal_params *truth);
void scenario_thermal_sweep(size_t n, uint64_t seed, double t_lo, double t_hi, double *raw,
                            double *t);

/* The calibration error of params for a sensor with truth: the RMS over
 * `directions` uniformly spread field directions of |B| = field_nT of the
 * corrected field's vector error (nT). */
double scenario_field_error(const fluxcal_params *truth, const fluxcal_params *params,
                            double field_nT);

#endif
