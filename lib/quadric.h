/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LIB_QUADRIC_H
#define FLUXCAL_LIB_QUADRIC_H

/* The quadric y^T Q y + g^T y + c in the coefficient order both the batch
 * fit's closed-form start and the filter's quadric stage use: Q00 Q11 Q22
 * Q01 Q02 Q12, then g, then c. */

/* The equation's row for y: y0^2 y1^2 y2^2 2y0y1 2y0y2 2y1y2 y0 y1 y2. */
static inline void quadric_row9(const double y[3], double row[9])
{
    row[0] = y[0] * y[0];
    row[1] = y[1] * y[1];
    row[2] = y[2] * y[2];
    row[3] = 2.0 * y[0] * y[1];
    row[4] = 2.0 * y[0] * y[2];
    row[5] = 2.0 * y[1] * y[2];
    row[6] = y[0];
    row[7] = y[1];
    row[8] = y[2];
}

/* Q, row-major 3x3, from its six coefficients. */
static inline void quadric_matrix(const double coef[6], double q[9])
{
    q[0] = coef[0];
    q[4] = coef[1];
    q[8] = coef[2];
    q[1] = q[3] = coef[3];
    q[2] = q[6] = coef[4];
    q[5] = q[7] = coef[5];
}

#endif
