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

#define FLUXCAL_SIM_OPTIONS_VERSION 2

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
} fluxcal_sim_options;

/* Defaults for that version (1 or 2); a version 1 struct is written only up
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

#define FLUXCAL_SIM_COLUMNS_VERSION 1

/* Where fluxcal_sim_read_columns() puts each column; NULL for one not
 * wanted but raw_nT. Later versions add columns at the end. */
typedef struct fluxcal_sim_columns {
    unsigned int version;  /* FLUXCAL_SIM_COLUMNS_VERSION */
    double *raw_nT;        /* (n,3), required */
    double *reference_nT;  /* n */
    double *t_s;           /* n */
    double *true_nT;       /* (n,3) */
    double *temperature_C; /* n: the sensor's temperature, degC */
} fluxcal_sim_columns;

/* Every column NULL. */
FLUXCAL_API int fluxcal_sim_columns_init(fluxcal_sim_columns *columns, unsigned int version);

/* fluxcal_sim_read() with the columns named: the same readings, and the
 * temperature. */
FLUXCAL_API int fluxcal_sim_read_columns(fluxcal_sim *sim, size_t n,
                                         const fluxcal_sim_columns *columns, size_t *produced);

#ifdef __cplusplus
}
#endif

#endif
