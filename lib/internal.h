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

#endif
