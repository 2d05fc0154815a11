/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_MODEL_H
#define FLUXCAL_MODEL_H

#include <stddef.h>
#include "export.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The fluxgate error model (Li, Wu & Lu):
 *
 *     B2 = A K (B + b + eps)
 *     A  = [[1, alpha, beta], [0, 1, gamma], [0, 0, 1]]   (small angles, rad)
 *     K  = diag(kx, ky, kz)
 *
 * B is the true field, B2 the reading, b the zero bias in nT (on the true
 * field's side of the scale factors), eps the sensor noise.
 *
 * This struct is frozen: its layout is part of the ABI forever. Its nine
 * doubles are, in order, the paper's x = [bx by bz kx ky kz alpha beta gamma],
 * which is also the order of every 9x9 covariance in this library. */
typedef struct fluxcal_params {
    double bias_nT[3];     /* bx, by, bz (nT) */
    double scale[3];       /* kx, ky, kz (dimensionless, > 0) */
    double nonorth_rad[3]; /* alpha, beta, gamma (rad) */
} fluxcal_params;

#define FLUXCAL_NPARAMS 9

/* Index of each parameter in x (and in covariance rows/columns). */
enum fluxcal_param_index {
    FLUXCAL_P_BX = 0,
    FLUXCAL_P_BY = 1,
    FLUXCAL_P_BZ = 2,
    FLUXCAL_P_KX = 3,
    FLUXCAL_P_KY = 4,
    FLUXCAL_P_KZ = 5,
    FLUXCAL_P_ALPHA = 6,
    FLUXCAL_P_BETA = 7,
    FLUXCAL_P_GAMMA = 8
};

/* Bit for parameter i in a parameter mask (e.g. the unobservable set). */
#define FLUXCAL_PARAM_BIT(i) (1u << (i))
#define FLUXCAL_PARAM_ALL 0x1FFu

/* The small-angle model stops meaning anything well before this. */
#define FLUXCAL_MAX_ANGLE_RAD 0.5

/* Zero bias, unit scale, orthogonal axes. */
FLUXCAL_API void fluxcal_params_identity(fluxcal_params *params);

/* FLUXCAL_OK when the parameters describe an invertible sensor model: all
 * finite (FLUXCAL_ERR_NONFINITE otherwise), scales positive and angles within
 * +-FLUXCAL_MAX_ANGLE_RAD, with a finite inverse (FLUXCAL_ERR_BAD_PARAMS). */
FLUXCAL_API int fluxcal_params_check(const fluxcal_params *params);

/* x[9] <-> struct, in the order documented above. */
FLUXCAL_API void fluxcal_params_to_vector(const fluxcal_params *params, double x[9]);
FLUXCAL_API void fluxcal_params_from_vector(fluxcal_params *params, const double x[9]);

/* The forward model without noise: the reading a sensor with these errors
 * gives for the true field. */
FLUXCAL_API int fluxcal_forward(const fluxcal_params *params, const double true_nT[3],
                                double raw_nT[3]);

/* The correction: B = K^-1 A^-1 B2 - b. */
FLUXCAL_API int fluxcal_correct(const fluxcal_params *params, const double raw_nT[3],
                                double true_nT[3]);

/* The same for n samples stored as n consecutive x,y,z triples (an (n,3)
 * row-major array). in and out may be the same array. The parameters are
 * checked once; samples are not checked, and a non-finite sample gives a
 * non-finite result for that sample only. */
FLUXCAL_API int fluxcal_forward_n(const fluxcal_params *params, size_t n, const double *in,
                                  double *out);
FLUXCAL_API int fluxcal_correct_n(const fluxcal_params *params, size_t n, const double *in,
                                  double *out);

#ifdef __cplusplus
}
#endif

#endif
