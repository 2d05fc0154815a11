/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_THERMAL_H
#define FLUXCAL_THERMAL_H

#include <stddef.h>

#include "export.h"
#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Temperature terms (PX4's thermal calibration, the Swarm and Oersted
 * fluxgates' tempcos): the biases and scale factors linear in temperature
 * around a reference temperature T0,
 *
 *     b(T) = b0 + b1 (T - T0),   k(T) = k0 (1 + k1 (T - T0)),
 *
 * the angles constant: fifteen parameters. T0 is the fit's mean
 * temperature, so b0 and k0 are the parameters where the data are densest
 * and least correlated with the tempcos. */
typedef struct fluxcal_thermal_params {
    fluxcal_params at_t0;           /* b0, k0 and the angles */
    double t0_C;                    /* T0 */
    double bias_tempco_nT_per_K[3]; /* b1 */
    double scale_tempco_per_K[3];   /* k1, relative: k changes by k0 k1 per kelvin */
} fluxcal_thermal_params;

/* The nine parameters at temperature t_C. FLUXCAL_ERR_BAD_PARAMS when they
 * are not a usable model there (a scale factor no longer positive). */
FLUXCAL_API int fluxcal_thermal_at(const fluxcal_thermal_params *params, double t_C,
                                   fluxcal_params *out);

/* The corrected field for n readings (3 each) at temperatures t_C (one
 * each): fluxcal_correct with the parameters at each reading's temperature.
 * out may be raw. */
FLUXCAL_API int fluxcal_thermal_correct_n(const fluxcal_thermal_params *params, size_t n,
                                          const double *raw_nT, const double *t_C, double *out_nT);

#define FLUXCAL_THERMAL_OPTIONS_VERSION 1
#define FLUXCAL_THERMAL_RESULT_VERSION 1
/* The fewest kelvin of temperature spread (max - min) the tempcos are
 * fitted from at all; below it the fit says FLUXCAL_ERR_UNOBSERVABLE. */
#define FLUXCAL_THERMAL_MIN_SPREAD_K 1.0

typedef struct fluxcal_thermal_options {
    unsigned int version;        /* FLUXCAL_THERMAL_OPTIONS_VERSION */
    double field_nT;             /* constant |B| (> 0), or 0 with the reference
                                    array (or, with neither, the data's mean
                                    radius: relative) */
    double noise_nT;             /* the modulus residual's 1-sigma, fixed; 0 =
                                    estimate it (default) */
    unsigned int max_iterations; /* default 200 */
    double unobservable_limit;   /* fit.h's, for the nine at T0; a tempco is
                                  * undetermined when its 1-sigma over half the
                                  * spread exceeds it too; default 0.01 */
    int keep_outliers;           /* 1: set no reading aside; default 0 */
    double outlier_sigmas;       /* the rejection level; default 5 */
} fluxcal_thermal_options;

typedef struct fluxcal_thermal_result {
    unsigned int version; /* set by fluxcal_thermal_result_init */
    fluxcal_thermal_params params;
    /* 15 x 15 in the order b0 (3), k0 (3), angles (3), b1 (3), k1 (3):
     * nT, 1, rad, nT/K, 1/K */
    double covariance[225];
    double stddev[15];
    double raw_rms_nT, residual_rms_nT, sigma_nT;
    double field_nT;         /* the constant, the reference's mean or the
                                relative radius */
    double t_min_C, t_max_C; /* the readings' temperature range */
    size_t samples, outliers;
    double outlier_limit_nT; /* 0 with keep_outliers */
    unsigned int iterations;
    unsigned int unobservable; /* bits 0-8 the nine, 9-11 b1, 12-14 k1 */
} fluxcal_thermal_result;

FLUXCAL_API int fluxcal_thermal_options_init(fluxcal_thermal_options *options,
                                             unsigned int version);
FLUXCAL_API int fluxcal_thermal_result_init(fluxcal_thermal_result *result, unsigned int version);

/* The fifteen parameters by maximum likelihood on the modulus residual
 * |u_k| - |B_k| from the nine-parameter start (the caller's, e.g.
 * fluxcal_calibrate's at the same readings; tempcos 0), readings beyond
 * outlier_sigmas robust sigmas set aside. reference_nT: per-sample |B| or
 * NULL. FLUXCAL_ERR_UNOBSERVABLE (unobservable names them) when the spread
 * is below FLUXCAL_THERMAL_MIN_SPREAD_K or a 1-sigma exceeds the limit;
 * FLUXCAL_ERR_TOO_FEW_SAMPLES, FLUXCAL_ERR_NONFINITE, FLUXCAL_ERR_OUTLIERS
 * as fluxcal_calibrate. */
FLUXCAL_API int fluxcal_thermal_fit(const fluxcal_thermal_options *options,
                                    const fluxcal_params *start, size_t n, const double *raw_nT,
                                    const double *reference_nT, const double *t_C,
                                    fluxcal_thermal_result *result);

/* The readings a result set aside, in order, up to capacity; *count gets
 * how many there are. */
FLUXCAL_API int fluxcal_thermal_outliers(const fluxcal_thermal_result *result, size_t n,
                                         const double *raw_nT, const double *reference_nT,
                                         const double *t_C, size_t *indices, size_t capacity,
                                         size_t *count);

#ifdef __cplusplus
}
#endif

#endif
