/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LIB_INTERNAL_H
#define FLUXCAL_LIB_INTERNAL_H

#include "deps.h"
#include "fluxcal/fluxcal.h"

/* Handles carry a tag so a stray or uninitialised pointer is refused rather
 * than trusted. */
#define FLUXCAL_TAG_EKF 0x464c5845u /* "FLXE" */
#define FLUXCAL_TAG_SIM 0x464c5853u /* "FLXS" */

/* The part of a record an older caller's struct holds. */
#define FLUXCAL_CALIBRATION_V1_SIZE offsetof(fluxcal_calibration, screened_kept)
#define FLUXCAL_CALIBRATION_V2_SIZE offsetof(fluxcal_calibration, has_lag)
#define FLUXCAL_CALIBRATION_V3_SIZE offsetof(fluxcal_calibration, attitude_log)
size_t fluxcal_calibration_size(unsigned int version);

/* A name into a record's fixed buffer of size bytes: NUL-terminated, cut
 * at a UTF-8 character boundary when it is longer; NULL gives "". */
void fluxcal_copy_name(char *to, size_t size, const char *from);
/* FLUXCAL_ERR_NONFINITE or _INVALID_ARGUMENT for a temperature that is not
 * one a reading may have (calibration.h), else FLUXCAL_OK. */
int fluxcal_check_temperatures(size_t n, const double *t_C);
/* 1 when r (row-major) is a rotation: finite, rows orthonormal to 1e-9,
 * determinant +1. */
int fluxcal_is_rotation(const double r[9]);
/* A quaternion (qw qx qy qz) as an attitude: FLUXCAL_OK for unit length to
 * 1e-6, _NONFINITE, _INVALID_ARGUMENT otherwise; and its rotation matrix
 * (row-major), the one fluxcal_rotate_by_quaternions() applies. */
int fluxcal_quaternion_check(const double q[4]);
void fluxcal_quaternion_matrix(const double q[4], double c[9]);

/* Validate a caller buffer for an object of need bytes and zero it. */
int fluxcal_workspace_claim(void *workspace, size_t have, size_t need);
int fluxcal_all_finite(const double *v, size_t n);

/* Round a struct size up so whatever follows it in a workspace stays aligned. */
#define FLUXCAL_ALIGN_UP(n)                                                                        \
    (((n) + FLUXCAL_WORKSPACE_ALIGNMENT - 1) / FLUXCAL_WORKSPACE_ALIGNMENT *                       \
     FLUXCAL_WORKSPACE_ALIGNMENT)

/* Lower Cholesky factor L (row-major n x n) of the symmetric matrix a.
 * Returns 0, or -1 when a is not (numerically) positive definite. */
int fluxcal_cholesky_lower(size_t n, const double *a, double *l);
/* x = (L L^T)^-1 b for that factor (x may not be b). */
void fluxcal_cholesky_solve(size_t n, const double *l, const double *b, double *x);
/* For a symmetric positive definite n x n matrix a (n <= FLUXCAL_SPD_MAX),
 * scaled to a unit diagonal so its condition is what the problem gives and
 * not its units: x solving (D^-1 a D^-1 + lambda I) D x = b when b is not
 * NULL, else the inverse of a into inv (lambda 0). -1 when it is not
 * positive definite or the answer is not finite. */
#define FLUXCAL_SPD_MAX 16
int fluxcal_scaled_spd(size_t n, const double *a, double lambda, const double *b, double *x,
                       double *inv);

/* Roll, pitch, yaw of a rotation r = Rz(yaw) Ry(pitch) Rx(roll). */
void fluxcal_euler_of_rotation(const double r[9], double rpy[3]);
/* The last of m rising times at or before t (t within [times[0],
 * times[m - 1]], m >= 2), by bisection. */
size_t fluxcal_entry_before(const double *times, size_t m, double t);
/* exp([t]x), the turn by |t| about t (Rodrigues), row-major. */
void fluxcal_rotation_exp(const double t[3], double out[9]);
/* The parameters whose K^-1 A^-1 is the upper-triangular w (row-major,
 * positive diagonal), with bias b: A K = w^-1. */
void fluxcal_params_from_upper(const double w[9], const double b[3], fluxcal_params *p);

/* The rotation nearest h (Kabsch, vector.c): 0, or -1 when h has no
 * definite nearest one. */
int fluxcal_nearest_rotation(const double h[9], double r[9]);

/* Eigenvalues (descending) and eigenvectors (columns of evec, row-major) of
 * the symmetric matrix a, which is destroyed. scratch holds 4 n doubles.
 * Returns 0, or -1 for non-finite input. */
int fluxcal_symmetric_eigen(size_t n, double *a, double *eval, double *evec, double *scratch);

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

/* Student's t quantile at the normal quantile z (t_nu(Phi(z))), by the
 * Cornish-Fisher expansion: within 1.5 % from nu = 5 at z = 5. */
double fluxcal_student_quantile(double z, double nu);

/* The outlier level in sigmas (fit.h): HUGE_VAL for none. */
double fluxcal_outlier_level(int keep_outliers, double sigmas, size_t n);

/* level times the robust scale (1.4826 times the median absolute modulus
 * residual, fit.h) of the usable readings under params, field the constant
 * |B| or the reference's mean; histogram holds FLUXCAL_HISTOGRAM_BINS counts,
 * all zero (a claimed workspace), and is left so.
 * HUGE_VAL when level is. */
#define FLUXCAL_HISTOGRAM_BINS (48 * 32 + 2)
double fluxcal_robust_limit(const fluxcal_params *params, size_t n, const double *raw,
                            const double *reference, double field, double level, size_t *histogram);

/* The limit an outlier's neighbours are set aside with it beyond, for
 * an outlier limit at level sigmas (fit.h). */
double fluxcal_run_limit(double limit, double level);

/* The first reading at or after `from` that a batch fit with these
 * parameters and outlier limits sets aside (fit.h), and in *stretch_end
 * the end of the stretch set aside with it, in *in_runs how many of the
 * stretch are its run itself (the refusal counts those, not the widening);
 * n when there is none. Walk the readings in order: `from` 0 and *scanned 0
 * at first, then `from` the last stretch's end and *scanned as the last
 * call left it. */
size_t fluxcal_next_outlier(const fluxcal_params *params, size_t n, const double *raw,
                            const double *reference, double field, double limit, double run_limit,
                            size_t from, size_t *scanned, size_t *stretch_end, size_t *in_runs);

/* The readings beyond the outlier level (at level sigmas), in their runs,
 * of the fit the batch fit's concentration (fit.c) finds from start, when it finds a
 * majority that start's compromise hid; 0 when it does not, or the
 * readings are not all finite. workspace is a fit workspace. */
size_t fluxcal_majority_outliers(const fluxcal_params *start, size_t n, const double *raw,
                                 const double *reference, double field, double level,
                                 void *workspace);

/* What fluxcal_block_jackknife() also gives, from the same pass, for an
 * even number of stretches (halves not NULL): the first and second halves of the readings in
 * time, each fitted alone one Newton step from params, the second's
 * estimate less the first's and its variance per unit noise (the sum of
 * the halves' white variances), x order, the held parameters 0; has 0
 * when a half holds too little. */
typedef struct fluxcal_halves {
    int has;
    double difference[9], variance_per_sigma[9];
} fluxcal_halves;

/* How much the estimate rests on which stretch of the readings: the
 * readings are cut into `blocks` (at most 8) stretches of consecutive ones,
 * and the delete-a-stretch jackknife (each estimate without a stretch one
 * Newton step from params, x - (H - H_b)^-1 s_b, with s_b the stretch's
 * score sum (dr/dx) r) gives each parameter's variance[i]; ratio[i] is that
 * over what the same jackknife comes to for white residuals of the same
 * sigma with the same stretches (fit.c): about 1 (chi^2 over blocks - 1
 * degrees of freedom, whatever the stretches' leverage) for white
 * residuals, more for residuals correlated in time or a model that fits
 * some attitudes worse than others. HUGE_VAL for both when one stretch
 * holds all there is on some direction; ratio 1 and variance 0 when the
 * stretches would be too short to say. Readings the outlier limits set
 * aside (0: none) are left out; the parameters held (a reduced model's,
 * fluxcal_fit_options.held) stay where they are: variance 0, ratio 1. */
void fluxcal_block_jackknife(const fluxcal_params *params, size_t n, const double *raw,
                             const double *reference, double field, double limit, double run_limit,
                             unsigned int held, size_t blocks, double variance[9], double ratio[9],
                             fluxcal_halves *halves);

/* The batch fit's 1-sigma per unit noise at params (the information
 * matrix of the modulus residuals, the readings beyond limit left out, the
 * held parameters fixed): what the batch fit's observability rule judges,
 * for an estimate found otherwise (the filter). -1 when it is singular. */
int fluxcal_information_stddev(const fluxcal_params *params, size_t n, const double *raw,
                               const double *reference, double field, double limit,
                               unsigned int held, double stddev[9]);

/* The refusal both estimators share: more than a quarter of the readings
 * beyond the outlier level. */
int fluxcal_too_many_outliers(size_t outliers, size_t n);

/* The median of non-negative values (residual lengths, nT) in fixed
 * memory, from eighth-octave bins: within 5 % of the true one, enough for
 * an outlier level (median.c). */
enum { FLUXCAL_MEDIAN_BINS = 512 };
typedef struct fluxcal_median {
    size_t bins[FLUXCAL_MEDIAN_BINS];
    size_t count;
} fluxcal_median;
void fluxcal_median_reset(fluxcal_median *m);
void fluxcal_median_add(fluxcal_median *m, double v);
double fluxcal_median_value(const fluxcal_median *m);

/* The parameters of the quadric y^T Q y + g^T y + h = 0 in coordinates
 * y = (B2 - origin) / scale, scaled so that the corrected field's squared
 * modulus is `target` (in scale^2 units) on it: Q = M^T M with M upper
 * triangular is exactly the model's K^-1 A^-1 (fit.c's start and the
 * filter's quadric stage both read their parameters off it). Returns 0, or
 * -1 unless the quadric is an ellipsoid giving a usable model. */

int fluxcal_params_from_quadric(const double q[9], const double g[3], double h, double target,
                                const double origin[3], double scale, double x[9]);

#endif
