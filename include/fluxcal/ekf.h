/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_EKF_H
#define FLUXCAL_EKF_H

#include <stddef.h>
#include "calibration.h"
#include "export.h"
#include "model.h"
#include "workspace.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The paper's extended Kalman filter, online: the state is the nine model
 * parameters (constant between samples), the measurement for sample k is
 *
 *     z_k = |B2_k|^2 - |B_k|^2,
 *
 * with |B_k| the field magnitude (a constant or a scalar reference reading).
 * With u = K^-1 A^-1 B2 - b = B + eps, z - h(x) = 2 B.eps + |eps|^2 has mean
 * +tr(Sigma) (the paper's -tr(Sigma) treats u as if it held no noise) and
 * variance 4 u^T Sigma u + 2 tr(Sigma^2) (Crassidis, Lai & Harman 2005); a
 * noisy reference adds 4 |B_k|^2 sigma_ref^2.
 *
 * The covariance is carried as a square root (Potter's form), so it stays
 * symmetric and positive semi-definite whatever the data; an update costs
 * O(81) operations and no allocation, which makes the filter fit for firmware.
 *
 * Starting (FLUXCAL_EKF_START_GLOBAL, the default of options version 2).
 * An EKF is a local method: from no error it diverges on a sensor whose
 * offsets are of the order of the field. So the filter first solves the
 * problem where it is linear: |B|^2 = B2^T Q B2 + g^T B2 + c holds exactly
 * for the true quadric (Q = M^T M, M = K^-1 A^-1, centre A K b), and least
 * squares on those ten numbers, kept as its sufficient statistics (66
 * numbers) and adjusted for the noise's bias, is the exact solution over all
 * readings so far, whatever the offsets, scales, angles or the order of the
 * attitudes. Once the quadric is an ellipsoid whose parameters are known
 * well enough for the linearisation to hold (the readings surround its
 * centre, and every 1-sigma, as a field error, is within a tenth of
 * sqrt(sigma |B|), where the neglected second-order term falls below 1 % of
 * the noise), the mean and covariance are
 * mapped through the Cholesky factor of Q to the nine parameters and the
 * paper's filter takes over. FLUXCAL_EKF_START_INITIAL is the paper's filter
 * from options->initial, as in version 1 (seed it from fluxcal_fit() then).
 *
 * Honesty. With estimate_noise (the default of version 2) the measurement
 * noise is noise_nT (and reference_noise_nT) times a variance factor
 * estimated from the innovations: the covariance is carried per unit factor,
 * so the gain does not depend on it, and the sum of squared normalised
 * innovations over the degrees of freedom estimates it exactly as a
 * recursive least-squares residual does. The normalised innovations of the
 * samples after that estimate has settled are averaged into a consistency
 * figure (1 for a filter whose covariance describes its errors). A sample
 * the filter cannot take -- non-finite, a non-positive reference, a step that
 * would leave the model, an innovation beyond `gate` standard deviations,
 * or, in the quadric stage, a reading more than 64 fields from the first --
 * is refused, counted and leaves the state as it was; the state never
 * becomes non-finite. With a global start the quadric goes on gathering
 * every reading, and the filter falls back on it when the paper's filter
 * loses the data (25 refusals in a row, or normalised innovations averaging
 * over 25). docs/online-filter.md has the details. */

typedef struct fluxcal_ekf fluxcal_ekf;

/* Version 1 callers keep version 1 behaviour (the paper's filter from
 * `initial`, the noise as given, update_n stopping at a refused sample). */
#define FLUXCAL_EKF_OPTIONS_VERSION 2

/* An upper bound of fluxcal_ekf_workspace_size() for every 1.x release, so
 * firmware can reserve the filter statically. */
#define FLUXCAL_EKF_WORKSPACE_MAX 2048

typedef enum fluxcal_ekf_start {
    FLUXCAL_EKF_START_GLOBAL = 0, /* the quadric stage, then the paper's filter */
    FLUXCAL_EKF_START_INITIAL = 1 /* the paper's filter from `initial` */
} fluxcal_ekf_start;

typedef enum fluxcal_ekf_stage {
    FLUXCAL_EKF_STAGE_QUADRIC = 0, /* linear least squares on the quadric */
    FLUXCAL_EKF_STAGE_PAPER = 1    /* the nine-parameter EKF */
} fluxcal_ekf_stage;

typedef struct fluxcal_ekf_options {
    unsigned int version;             /* FLUXCAL_EKF_OPTIONS_VERSION */
    fluxcal_params initial;           /* initial state (START_INITIAL); default identity */
    double initial_stddev[9];         /* prior 1-sigma per parameter (x order);
                                         default 1000 nT, 0.05, 0.05 rad */
    const double *initial_covariance; /* 9x9 row-major; when not NULL it is
                                   used instead of initial_stddev and must be
                                   symmetric positive definite */
    double noise_nT[3];               /* sensor noise sigma per axis; default 1 nT.
                                         With estimate_noise only their ratios and
                                         the starting value matter */
    double field_nT;                  /* constant |B|; 0 = every update gives a reference */
    double reference_noise_nT;        /* sigma of the per-sample reference; default 0 */
    double forgetting;                /* in (0, 1]; the covariance is divided by it
                                         before each update, so < 1 tracks slowly
                                         drifting parameters; default 1 (none) */
    /* version 2 */
    int start;          /* fluxcal_ekf_start; default GLOBAL */
    int estimate_noise; /* non-zero: estimate the noise variance
                           factor from the innovations; default 1 */
    int skip_refused;   /* non-zero: update_n passes over refused
                           samples (counted) instead of stopping at
                           the first; default 1 */
    double gate;        /* refuse a sample whose innovation exceeds
                           this many of its standard deviations,
                           once the noise estimate has 20 degrees of
                           freedom; 0 = never; default 8 (a Gaussian
                           innovation passes but for 1 in 10^15).
                           After 25 refusals in a row the next sample
                           is taken, so a changed sensor is followed */
} fluxcal_ekf_options;

/* Fill defaults for that version (1 or 2). FLUXCAL_ERR_VERSION for a
 * version this library does not know. A version 1 struct is only written
 * up to its own size. */
FLUXCAL_API int fluxcal_ekf_options_init(fluxcal_ekf_options *options, unsigned int version);

FLUXCAL_API size_t fluxcal_ekf_workspace_size(void);

/* Lay the filter out in workspace (at least fluxcal_ekf_workspace_size()
 * bytes, aligned to FLUXCAL_WORKSPACE_ALIGNMENT) and set *ekf. Options are
 * copied; initial_covariance is read only during this call. */
FLUXCAL_API int fluxcal_ekf_init(void *workspace, size_t workspace_size,
                                 const fluxcal_ekf_options *options, fluxcal_ekf **ekf);

/* One sample. reference_nT points to this sample's |B| or is NULL to use the
 * constant field_nT. A refused sample returns its reason
 * (FLUXCAL_ERR_NONFINITE, FLUXCAL_ERR_BAD_REFERENCE, FLUXCAL_ERR_NUMERICAL,
 * FLUXCAL_ERR_GATED), is counted in the statistics and leaves the filter as
 * it was. */
FLUXCAL_API int fluxcal_ekf_update(fluxcal_ekf *ekf, const double raw_nT[3],
                                   const double *reference_nT);

/* n samples (an (n,3) array), with n references or NULL. With skip_refused
 * the refused samples are passed over and FLUXCAL_OK returned; otherwise it
 * stops at the first refused sample and returns its status. *processed (may
 * be NULL) tells how many samples were looked at. */
FLUXCAL_API int fluxcal_ekf_update_n(fluxcal_ekf *ekf, size_t n, const double *raw_nT,
                                     const double *reference_nT, size_t *processed);

/* The current estimate. In the quadric stage it is mapped from the quadric;
 * before the quadric is an ellipsoid it is the prior (stats.has_estimate 0). */
FLUXCAL_API int fluxcal_ekf_estimate(const fluxcal_ekf *ekf, fluxcal_params *params);
/* The 9x9 state covariance, row-major, in x order (nT^2, 1, rad^2), with the
 * estimated noise factor applied. An entry too large for a double (readings
 * of absurd size) is infinite; none is NaN. */
FLUXCAL_API int fluxcal_ekf_covariance(const fluxcal_ekf *ekf, double covariance[81]);
/* Samples taken in since init. */
FLUXCAL_API size_t fluxcal_ekf_count(const fluxcal_ekf *ekf);

#define FLUXCAL_EKF_STATS_VERSION 1

typedef struct fluxcal_ekf_stats {
    unsigned int version; /* FLUXCAL_EKF_STATS_VERSION */
    size_t accepted;      /* samples taken in */
    size_t refused;       /* samples refused, for any reason, or thrown
                             away when the quadric started over (so
                             accepted + refused counts every sample
                             update was given) */
    size_t gated;         /* of those, refused by the gate */
    int stage;            /* fluxcal_ekf_stage */
    size_t handover;      /* accepted samples when the paper's filter took
                             over; 0 while in the quadric stage or with
                             START_INITIAL */
    int has_estimate;     /* 0 until the quadric is an ellipsoid */
    double noise_factor;  /* variance factor: 1, or its estimate */
    double sigma_nT;      /* sqrt(factor) times the RMS of noise_nT */
    double dof;           /* degrees of freedom of that estimate */
    double consistency;   /* mean normalised innovation squared of the
                             samples after the noise estimate settled
                             (1: consistent); 0 when there are none */
    size_t consistency_samples;
} fluxcal_ekf_stats;

FLUXCAL_API int fluxcal_ekf_stats_init(fluxcal_ekf_stats *stats, unsigned int version);
FLUXCAL_API int fluxcal_ekf_get_stats(const fluxcal_ekf *ekf, fluxcal_ekf_stats *stats);

/* The current estimate as a calibration record (calibration.h), into one
 * fluxcal_calibration_init() made (of any version; it is cleared first):
 * method EKF, the parameters, covariance and 1-sigma, the readings taken
 * in, the noise and consistency figures, the handover and the readings
 * refused; the constant field, or the mean of the references it took in.
 * The filter keeps no readings: the modulus figures and the coverage are
 * 0 until fluxcal_evaluate() is run on readings. FLUXCAL_ERR_VERSION for
 * a record of an unknown version. */
FLUXCAL_API int fluxcal_ekf_calibration(const fluxcal_ekf *ekf, fluxcal_calibration *calibration);

#ifdef __cplusplus
}
#endif

#endif
