/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LIB_INTERNAL_H
#define FLUXCAL_LIB_INTERNAL_H

#include "deps.h"
#include "fluxcal/fluxcal.h"

/* Handles carry a tag so a stray or uninitialised pointer is refused rather
 * than trusted. */
#define FLUXCAL_TAG_EKF 0x464c5845u /* "FLXE" */
#define FLUXCAL_TAG_SIM 0x464c5853u /* "FLXS" */

/* Validate a caller buffer for an object of need bytes and zero it. */
int fluxcal_workspace_claim(void *workspace, size_t have, size_t need);
int fluxcal_all_finite(const double *v, size_t n);

/* Round a struct size up so whatever follows it in a workspace stays aligned. */
#define FLUXCAL_ALIGN_UP(n) \
    (((n) + FLUXCAL_WORKSPACE_ALIGNMENT - 1) / FLUXCAL_WORKSPACE_ALIGNMENT * FLUXCAL_WORKSPACE_ALIGNMENT)

/* Lower Cholesky factor L (row-major n x n) of the symmetric matrix a.
 * Returns 0, or -1 when a is not (numerically) positive definite. */
int fluxcal_cholesky_lower(size_t n, const double *a, double *l);

/* Eigenvalues (descending) and eigenvectors (columns of evec, row-major) of
 * the symmetric matrix a, which is destroyed. scratch holds 4 n doubles.
 * Returns 0, or -1 for non-finite input. */
int fluxcal_symmetric_eigen(size_t n, double *a, double *eval, double *evec, double *scratch);

/* The parameters of the quadric y^T Q y + g^T y + h = 0 in coordinates
 * y = (B2 - origin) / scale, scaled so that the corrected field's squared
 * modulus is `target` (in scale^2 units) on it: Q = M^T M with M upper
 * triangular is exactly the model's K^-1 A^-1 (fit.c's start and the
 * filter's quadric stage both read their parameters off it). Returns 0, or
 * -1 unless the quadric is an ellipsoid giving a usable model. */
/* A parameter's 1-sigma as a field error (nT): scale and angle times |B|;
 * the bias against max(|B|, |b|), because a hard-iron offset ties the bias
 * to the scales (db ~ |b| dk) without making the corrected field uncertain. */
double fluxcal_field_error(int i, double sd, const double x[9], double field);
/* The observability rule both estimators are held to: the parameters whose
 * field error exceeds limit |B| (or whose 1-sigma is not finite). */
unsigned int fluxcal_unobservable_mask(const double stddev[9], const double x[9], double field,
                                       double limit);

/* With the noise estimated from dof residual degrees of freedom, the
 * parameters' errors over their stated 1-sigma follow Student's t: this
 * factor, t_dof(Phi(3)) / 3, widens the 1-sigma so that 3-sigma keeps the
 * normal coverage (99.73 %). 1.036 at 71, 78.6 at 1; HUGE_VAL below 1. */
double fluxcal_dof_widening(double dof);

int fluxcal_params_from_quadric(const double q[9], const double g[3], double h, double target,
                                const double origin[3], double scale, double x[9]);

#endif
