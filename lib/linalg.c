/* SPDX-License-Identifier: GPL-3.0-or-later */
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
