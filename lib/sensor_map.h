/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LIB_SENSOR_MAP_H
#define FLUXCAL_LIB_SENSOR_MAP_H

#include "internal.h"

/* The correction u = K^-1 A^-1 B2 - b with its divisions done once, shared by
 * the correction, the EKF and the batch fit so all three agree to the bit.
 * A^-1 = [[1, -alpha, alpha gamma - beta], [0, 1, -gamma], [0, 0, 1]]. */
typedef struct sensor_map {
    double bias[3];
    double inv_scale[3];
    double alpha, beta, gamma;
    double alpha_gamma_minus_beta;
} sensor_map;

static inline void sensor_map_from_params(sensor_map *m, const fluxcal_params *p)
{
    int i;
    for (i = 0; i < 3; i++) {
        m->bias[i] = p->bias_nT[i];
        m->inv_scale[i] = 1.0 / p->scale[i];
    }
    m->alpha = p->nonorth_rad[0];
    m->beta = p->nonorth_rad[1];
    m->gamma = p->nonorth_rad[2];
    m->alpha_gamma_minus_beta = m->alpha * m->gamma - m->beta;
}

/* w = A^-1 raw; u = K^-1 w - b */
static inline void sensor_map_correct(const sensor_map *m, const double raw[3], double w[3],
                                      double u[3])
{
    w[0] = raw[0] - m->alpha * raw[1] + m->alpha_gamma_minus_beta * raw[2];
    w[1] = raw[1] - m->gamma * raw[2];
    w[2] = raw[2];
    u[0] = w[0] * m->inv_scale[0] - m->bias[0];
    u[1] = w[1] * m->inv_scale[1] - m->bias[1];
    u[2] = w[2] * m->inv_scale[2] - m->bias[2];
}

/* g = (du/dx)^T u from the correction's w and u at raw, so that d|u|^2/dx =
 * 2 g: the one Jacobian both estimators linearise with (x in the order of
 * fluxcal_params), g_i at g[i * stride] (the batch fit fills columns of many
 * readings at once, from the w and u it corrected them with). */
static inline void sensor_map_gradient_at(const sensor_map *m, const double raw[3],
                                          const double w[3], const double u[3], double *g,
                                          size_t stride)
{
    double ux = u[0] * m->inv_scale[0], uy = u[1] * m->inv_scale[1];
    g[0 * stride] = -u[0];
    g[1 * stride] = -u[1];
    g[2 * stride] = -u[2];
    g[3 * stride] = -ux * w[0] * m->inv_scale[0];
    g[4 * stride] = -uy * w[1] * m->inv_scale[1];
    g[5 * stride] = -u[2] * w[2] * m->inv_scale[2] * m->inv_scale[2];
    g[6 * stride] = ux * (m->gamma * raw[2] - raw[1]);
    g[7 * stride] = -ux * raw[2];
    g[8 * stride] = ux * m->alpha * raw[2] - uy * raw[2];
}

/* u as sensor_map_correct() gives it, and g at raw. */
static inline void sensor_map_gradient(const sensor_map *m, const double raw[3], double u[3],
                                       double g[9])
{
    double w[3];
    sensor_map_correct(m, raw, w, u);
    sensor_map_gradient_at(m, raw, w, u, g, 1);
}

/* |u|, and the outlier rule on the modulus residual |u| - |B|: one
 * expression for the batch fit's rejection and for the list of what it set
 * aside, so the two agree to the bit. */
static inline double sensor_map_modulus(const double u[3])
{
    return sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
}

static inline int beyond_limit(double residual, double limit)
{
    return fabs(residual) > limit; /* NaN (a reading no estimator takes) is not one */
}

#endif
