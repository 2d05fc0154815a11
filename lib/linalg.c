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

void fluxcal_cholesky_solve(size_t n, const double *l, const double *b, double *x)
{
    size_t i, j;
    for (i = 0; i < n; i++) {
        double acc = b[i];
        for (j = 0; j < i; j++)
            acc -= l[i * n + j] * x[j];
        x[i] = acc / l[i * n + i];
    }
    for (i = n; i-- > 0;) {
        double acc = x[i];
        for (j = i + 1; j < n; j++)
            acc -= l[j * n + i] * x[j];
        x[i] = acc / l[i * n + i];
    }
}

/* GSL's symmetric QR eigensolver has no error path but dimension checks
 * (its SVD routines report non-convergence through the aborting handler),
 * and its workspace is a plain struct, pointed here at caller memory. It
 * has no iteration bound either: an off-diagonal entry that is subnormal
 * beside zero diagonal entries is never deflated, and the sweep never ends.
 * So the matrix is first scaled by a power of two (exact) to a largest
 * entry in [0.5, 1), and entries below the rounding of that (DBL_EPSILON)
 * are set to zero: a perturbation within the backward error the solver has
 * anyway, and no entry left is subnormal. The eigenvalues are scaled back. */
int fluxcal_symmetric_eigen(size_t n, double *a, double *eval, double *evec, double *scratch)
{
    gsl_matrix_view a_view = gsl_matrix_view_array(a, n, n);
    gsl_matrix_view v_view = gsl_matrix_view_array(evec, n, n);
    gsl_vector_view e_view = gsl_vector_view_array(eval, n);
    gsl_eigen_symmv_workspace w;
    double largest = 0.0, scale_a, scale_b;
    size_t i;
    int exponent;
    if (!fluxcal_all_finite(a, n * n))
        return -1;
    for (i = 0; i < n * n; i++)
        largest = fmax(largest, fabs(a[i]));
    if (largest == 0.0) {
        for (i = 0; i < n * n; i++)
            evec[i] = i % (n + 1) == 0 ? 1.0 : 0.0;
        for (i = 0; i < n; i++)
            eval[i] = 0.0;
        return 0;
    }
    /* in two halves, as 2^-exponent alone overflows for a subnormal largest */
    frexp(largest, &exponent);
    scale_a = ldexp(1.0, -exponent / 2);
    scale_b = ldexp(1.0, -exponent - (-exponent / 2));
    for (i = 0; i < n * n; i++) {
        a[i] = a[i] * scale_a * scale_b;
        if (fabs(a[i]) < DBL_EPSILON)
            a[i] = 0.0;
    }
    w.size = n;
    w.d = scratch;
    w.sd = scratch + n;
    w.gc = scratch + 2 * n;
    w.gs = scratch + 3 * n;
    if (gsl_eigen_symmv(&a_view.matrix, &e_view.vector, &v_view.matrix, &w) != GSL_SUCCESS)
        return -1;
    gsl_eigen_symmv_sort(&e_view.vector, &v_view.matrix, GSL_EIGEN_SORT_VAL_DESC);
    for (i = 0; i < n; i++)
        eval[i] = eval[i] / scale_a / scale_b;
    return 0;
}

int fluxcal_scaled_spd(size_t n, const double *a, double lambda, const double *b, double *x,
                       double *inv)
{
    double s[FLUXCAL_SPD_MAX * FLUXCAL_SPD_MAX], l[FLUXCAL_SPD_MAX * FLUXCAL_SPD_MAX];
    double d[FLUXCAL_SPD_MAX];
    size_t i, j;
    if (n == 0 || n > FLUXCAL_SPD_MAX)
        return -1;
    for (i = 0; i < n; i++) {
        if (!(a[i * n + i] > 0.0))
            return -1;
        d[i] = sqrt(a[i * n + i]);
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            s[i * n + j] = a[i * n + j] / (d[i] * d[j]) + (i == j ? lambda : 0.0);
    if (fluxcal_cholesky_lower(n, s, l) != 0)
        return -1;
    if (b != NULL) {
        double y[FLUXCAL_SPD_MAX], z[FLUXCAL_SPD_MAX];
        for (i = 0; i < n; i++)
            y[i] = b[i] / d[i];
        fluxcal_cholesky_solve(n, l, y, z);
        for (i = 0; i < n; i++)
            x[i] = z[i] / d[i];
        return fluxcal_all_finite(x, n) ? 0 : -1;
    }
    for (j = 0; j < n; j++) {
        double unit[FLUXCAL_SPD_MAX] = {0}, col[FLUXCAL_SPD_MAX];
        unit[j] = 1.0;
        fluxcal_cholesky_solve(n, l, unit, col);
        for (i = 0; i < n; i++)
            inv[i * n + j] = col[i] / (d[i] * d[j]);
    }
    return fluxcal_all_finite(inv, n * n) ? 0 : -1;
}
