/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>

#include "internal.h"

/* GSL's Cholesky reports an indefinite matrix through its error handler,
 * which aborts by default and is global; the core may reach neither, so this
 * small factorisation answers with a status instead. */
int fluxcal_cholesky_lower(size_t n, const double *a, double *l)
{
    size_t i, j, k;
    for (i = 0; i < n; i++) {
        for (j = 0; j <= i; j++) {
            double s = a[i * n + j];
            for (k = 0; k < j; k++)
                s -= l[i * n + k] * l[j * n + k];
            if (i == j) {
                if (!(s > DBL_EPSILON * fabs(a[i * n + i])) || !isfinite(s))
                    return -1;
                l[i * n + i] = sqrt(s);
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
        for (j = i + 1; j < n; j++)
            l[i * n + j] = 0.0;
    }
    return 0;
}

/* GSL's symmetric QR eigensolver has no error path but dimension checks
 * (its SVD routines report non-convergence through the aborting handler),
 * and its workspace is a plain struct, pointed here at caller memory. */
int fluxcal_symmetric_eigen(size_t n, double *a, double *eval, double *evec, double *scratch)
{
    gsl_matrix_view a_view = gsl_matrix_view_array(a, n, n);
    gsl_matrix_view v_view = gsl_matrix_view_array(evec, n, n);
    gsl_vector_view e_view = gsl_vector_view_array(eval, n);
    gsl_eigen_symmv_workspace w;
    if (!fluxcal_all_finite(a, n * n))
        return -1;
    w.size = n;
    w.d = scratch;
    w.sd = scratch + n;
    w.gc = scratch + 2 * n;
    w.gs = scratch + 3 * n;
    if (gsl_eigen_symmv(&a_view.matrix, &e_view.vector, &v_view.matrix, &w) != GSL_SUCCESS)
        return -1;
    gsl_eigen_symmv_sort(&e_view.vector, &v_view.matrix, GSL_EIGEN_SORT_VAL_DESC);
    return 0;
}
