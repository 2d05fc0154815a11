/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_EKF_H
#define FLUXCAL_EKF_H

#include <stddef.h>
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
 * With u = K^-1 A^-1 B2 - b, the measurement noise has mean -tr(Sigma) and
 * variance 4 u^T Sigma u + 2 tr(Sigma^2) (Crassidis, Lai & Harman 2005);
 * a noisy reference adds 4 |B_k|^2 sigma_ref^2.
 *
 * The covariance is carried as a square root (Potter's form), so it stays
 * symmetric and positive semi-definite whatever the data; an update costs
 * O(81) operations and no allocation, which makes the filter fit for firmware.
 *
 * Like any EKF it is a local method: start it within a few percent in scale,
 * a few degrees in angle and a few thousand nT in bias of the truth. For a
 * sensor with large hard-iron offsets, seed `initial` from fluxcal_fit() on
 * the first samples. */

typedef struct fluxcal_ekf fluxcal_ekf;

#define FLUXCAL_EKF_OPTIONS_VERSION 1

/* An upper bound of fluxcal_ekf_workspace_size() for every 1.x release, so
 * firmware can reserve the filter statically. */
#define FLUXCAL_EKF_WORKSPACE_MAX 2048

typedef struct fluxcal_ekf_options {
    unsigned int version;       /* FLUXCAL_EKF_OPTIONS_VERSION */
    fluxcal_params initial;     /* initial state; default identity */
    double initial_stddev[9];   /* prior 1-sigma per parameter (x order);
                                   default 1000 nT, 0.05, 0.05 rad */
    const double *initial_covariance; /* 9x9 row-major; when not NULL it is
                                   used instead of initial_stddev and must be
                                   symmetric positive definite */
    double noise_nT[3];         /* sensor noise sigma per axis; default 1 nT */
    double field_nT;            /* constant |B|; 0 = every update gives a reference */
    double reference_noise_nT;  /* sigma of the per-sample reference; default 0 */
    double forgetting;          /* in (0, 1]; the covariance is divided by it
                                   before each update, so < 1 tracks slowly
                                   drifting parameters; default 1 (none) */
} fluxcal_ekf_options;

/* Fill defaults. FLUXCAL_ERR_VERSION for a version this library does not know. */
FLUXCAL_API int fluxcal_ekf_options_init(fluxcal_ekf_options *options, unsigned int version);

FLUXCAL_API size_t fluxcal_ekf_workspace_size(void);

/* Lay the filter out in workspace (at least fluxcal_ekf_workspace_size()
 * bytes, aligned to FLUXCAL_WORKSPACE_ALIGNMENT) and set *ekf. Options are
 * copied; initial_covariance is read only during this call. */
FLUXCAL_API int fluxcal_ekf_init(void *workspace, size_t workspace_size,
                                 const fluxcal_ekf_options *options, fluxcal_ekf **ekf);

/* One sample. reference_nT points to this sample's |B| or is NULL to use the
 * constant field_nT. On any error the filter is left exactly as it was. */
FLUXCAL_API int fluxcal_ekf_update(fluxcal_ekf *ekf, const double raw_nT[3],
                                   const double *reference_nT);

/* n samples (an (n,3) array), with n references or NULL. Stops at the first
 * sample that fails and returns its status; *processed (may be NULL) tells
 * how many samples were taken in before it. */
FLUXCAL_API int fluxcal_ekf_update_n(fluxcal_ekf *ekf, size_t n, const double *raw_nT,
                                     const double *reference_nT, size_t *processed);

FLUXCAL_API int fluxcal_ekf_estimate(const fluxcal_ekf *ekf, fluxcal_params *params);
/* The 9x9 state covariance, row-major, in x order (nT^2, 1, rad^2). */
FLUXCAL_API int fluxcal_ekf_covariance(const fluxcal_ekf *ekf, double covariance[81]);
/* Samples taken in since init. */
FLUXCAL_API size_t fluxcal_ekf_count(const fluxcal_ekf *ekf);

#ifdef __cplusplus
}
#endif

#endif
