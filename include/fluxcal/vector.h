/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_VECTOR_H
#define FLUXCAL_VECTOR_H

#include <stddef.h>

#include "export.h"
#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A full vector calibration against a vector reference: each reading comes
 * with the field in a reference frame (a coil facility's applied field, or
 * a known attitude times a known field; the magnitudes may differ from
 * reading to reading), and the fit finds the nine parameters and the
 * rotation R from the reference frame to the sensor's orthogonalised frame:
 *
 *     B2 = A K (R B_ref + b + eps)
 *
 * by maximum likelihood on the vector residual K^-1 A^-1 B2 - b - R B_ref
 * (white, isotropic noise), started from the linear least-squares fit of
 * B2 = M B_ref + c (twelve parameters) split into A K R. Readings whose
 * residual lies beyond outlier_sigmas robust sigmas are set aside unless
 * keep_outliers. No workspace: everything it keeps is of fixed size. */
#define FLUXCAL_VECTOR_OPTIONS_VERSION 1
#define FLUXCAL_VECTOR_RESULT_VERSION 1

typedef struct fluxcal_vector_options {
    unsigned int version;        /* FLUXCAL_VECTOR_OPTIONS_VERSION */
    double noise_nT;             /* per-axis 1-sigma of the residual, fixed; 0 =
                                    estimate it (default) */
    unsigned int max_iterations; /* default 200 */
    double unobservable_limit;   /* as fit.h's, for the nine and the angles
                                    (rad); default 0.01 */
    int keep_outliers;           /* 1: set no reading aside; default 0 */
    double outlier_sigmas;       /* the rejection level on the residual's
                                    length in sigmas; default 5 */
} fluxcal_vector_options;

typedef struct fluxcal_vector_result {
    unsigned int version; /* set by fluxcal_vector_result_init */
    fluxcal_params params;
    double rotation[9];     /* R, row-major: u = R B_ref in the sensor's
                               orthogonalised frame */
    double rotation_rad[3]; /* roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll) */
    double covariance[144]; /* 12 x 12: x order (nT^2, 1, rad^2), then roll,
                               pitch, yaw (rad^2) */
    double stddev[12];
    double raw_rms_nT;      /* RMS of |B2 - B_ref| */
    double residual_rms_nT; /* RMS of |K^-1 A^-1 B2 - b - R B_ref| over the kept */
    double sigma_nT;        /* per-axis 1-sigma the covariance assumes */
    double field_nT;        /* mean |B_ref| */
    size_t samples, outliers;
    double outlier_limit_nT;   /* the residual length beyond which a reading
                                  was set aside; 0 with keep_outliers */
    unsigned int iterations;   /* of the alternating refinement */
    unsigned int unobservable; /* FLUXCAL_PARAM_BIT(0..8) for x, bits 9, 10, 11
                                  for roll, pitch, yaw */
} fluxcal_vector_result;

FLUXCAL_API int fluxcal_vector_options_init(fluxcal_vector_options *options, unsigned int version);
FLUXCAL_API int fluxcal_vector_result_init(fluxcal_vector_result *result, unsigned int version);

/* n readings raw_nT (3 each) and the reference field reference_nT (3 each,
 * its frame). FLUXCAL_ERR_TOO_FEW_SAMPLES below FLUXCAL_FIT_MIN_SAMPLES;
 * FLUXCAL_ERR_NONFINITE; FLUXCAL_ERR_UNOBSERVABLE when the reference
 * vectors do not span space (all in a plane or on a line: the result's
 * unobservable is then FLUXCAL_PARAM_ALL) or a parameter's 1-sigma exceeds
 * the limit; FLUXCAL_ERR_BAD_PARAMS when the readings are a mirror image of
 * the reference (an axis wired reversed) or need angles beyond the model;
 * FLUXCAL_ERR_OUTLIERS when more than a quarter of them lie beyond the
 * level. */
FLUXCAL_API int fluxcal_vector_fit(const fluxcal_vector_options *options, size_t n,
                                   const double *raw_nT, const double *reference_nT,
                                   fluxcal_vector_result *result);

/* The field in the reference frame: out = R^T (K^-1 A^-1 B2 - b) for n
 * readings (3 each; out may be raw). */
FLUXCAL_API int fluxcal_vector_correct_n(const fluxcal_params *params, const double rotation[9],
                                         size_t n, const double *raw_nT, double *out_nT);

/* The readings a result set aside (residual beyond its limit), in order,
 * up to capacity; *count gets how many there are. */
FLUXCAL_API int fluxcal_vector_outliers(const fluxcal_vector_result *result, size_t n,
                                        const double *raw_nT, const double *reference_nT,
                                        size_t *indices, size_t capacity, size_t *count);

#ifdef __cplusplus
}
#endif

#endif
