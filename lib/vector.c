/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

enum { NV = 12 }; /* the nine and roll, pitch, yaw */

/* The estimate as the refinement holds it: W = K^-1 A^-1 (upper
 * triangular, row-major), b, and R. */
typedef struct vector_state {
    double w[9], b[3], r[9];
} vector_state;

/* Median of chi with 3 degrees of freedom: the length of an isotropic
 * Gaussian residual is sigma times this at its median. */
#define CHI3_MEDIAN 1.5381722

static void residual(const vector_state *s, const double raw[3], const double ref[3], double e[3],
                     double w_ref[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        int j;
        double u = -s->b[i], rv = 0.0;
        for (j = i; j < 3; j++)
            u += s->w[3 * i + j] * raw[j];
        for (j = 0; j < 3; j++)
            rv += s->r[3 * i + j] * ref[j];
        if (w_ref != NULL)
            w_ref[i] = rv;
        e[i] = u - rv;
    }
}

static double length3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* Whether reading k counts under limit (HUGE_VAL: all do). */
static int kept(const vector_state *s, const double *raw, const double *ref, size_t k, double limit)
{
    double e[3];
    if (limit == HUGE_VAL)
        return 1;
    residual(s, raw + 3 * k, ref + 3 * k, e, NULL);
    return !(length3(e) > limit);
}

/* The linear least-squares start: B2 = M B_ref + c row by row, then
 * M = U Q (U upper triangular, Q a rotation, by Gram-Schmidt from the last
 * row), so A K = U, R = Q and b = U^-1 c. */
static int linear_start(size_t n, const double *raw, const double *ref, vector_state *s)
{
    double nmat[16] = {0}, rhs[3][4] = {{0}}, row[3][4], u[9] = {0}, q[9], c[3], det;
    size_t k, i, j;
    for (k = 0; k < n; k++) {
        const double *v = ref + 3 * k;
        double a[4];
        a[0] = v[0];
        a[1] = v[1];
        a[2] = v[2];
        a[3] = 1.0;
        for (i = 0; i < 4; i++) {
            for (j = 0; j < 4; j++)
                nmat[i * 4 + j] += a[i] * a[j];
            for (j = 0; j < 3; j++)
                rhs[j][i] += raw[3 * k + j] * a[i];
        }
    }
    for (j = 0; j < 3; j++)
        if (fluxcal_scaled_spd(4, nmat, 0.0, rhs[j], row[j], NULL) != 0)
            return -1;
    for (i = 3; i-- > 0;) {
        double m[3], norm;
        for (j = 0; j < 3; j++)
            m[j] = row[i][j];
        for (j = i + 1; j < 3; j++) {
            double dot = m[0] * q[3 * j] + m[1] * q[3 * j + 1] + m[2] * q[3 * j + 2];
            int t;
            u[3 * i + j] = dot;
            for (t = 0; t < 3; t++)
                m[t] -= dot * q[3 * j + t];
        }
        norm = length3(m);
        if (!(norm > 0.0))
            return -1;
        u[3 * i + i] = norm;
        for (j = 0; j < 3; j++)
            q[3 * i + j] = m[j] / norm;
        c[i] = row[i][3];
    }
    det = q[0] * (q[4] * q[8] - q[5] * q[7]) - q[1] * (q[3] * q[8] - q[5] * q[6]) +
          q[2] * (q[3] * q[7] - q[4] * q[6]);
    if (!(det > 0.0))
        return -2;
    /* W = U^-1, upper triangular */
    memset(s->w, 0, sizeof s->w);
    s->w[0] = 1.0 / u[0];
    s->w[4] = 1.0 / u[4];
    s->w[8] = 1.0 / u[8];
    s->w[1] = -u[1] * s->w[0] * s->w[4];
    s->w[5] = -u[5] * s->w[4] * s->w[8];
    s->w[2] = -(u[1] * s->w[5] + u[2] * s->w[8]) * s->w[0];
    for (i = 0; i < 3; i++) {
        s->b[i] = 0.0;
        for (j = i; j < 3; j++)
            s->b[i] += s->w[3 * i + j] * c[j];
    }
    memcpy(s->r, q, sizeof q);
    return 0;
}

/* The rotation nearest H = sum u v^T (Kabsch): H (H^T H)^-1/2, the
 * smallest direction flipped when det H < 0 so it stays a rotation. */
int fluxcal_nearest_rotation(const double h[9], double r[9])
{
    double hth[9], eval[3], evec[9], scratch[12], inv_sqrt[9], det;
    int i, j, k;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            hth[3 * i + j] = 0.0;
            for (k = 0; k < 3; k++)
                hth[3 * i + j] += h[3 * k + i] * h[3 * k + j];
        }
    if (fluxcal_symmetric_eigen(3, hth, eval, evec, scratch) != 0 || !(eval[2] > 0.0))
        return -1;
    det = h[0] * (h[4] * h[8] - h[5] * h[7]) - h[1] * (h[3] * h[8] - h[5] * h[6]) +
          h[2] * (h[3] * h[7] - h[4] * h[6]);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            inv_sqrt[3 * i + j] = 0.0;
            for (k = 0; k < 3; k++) {
                double f = 1.0 / sqrt(eval[k]);
                if (k == 2 && det < 0.0)
                    f = -f;
                inv_sqrt[3 * i + j] += evec[3 * i + k] * f * evec[3 * j + k];
            }
        }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            r[3 * i + j] = 0.0;
            for (k = 0; k < 3; k++)
                r[3 * i + j] += h[3 * i + k] * inv_sqrt[3 * k + j];
        }
    return fluxcal_all_finite(r, 9) ? 0 : -1;
}

/* Maximum likelihood by alternating least squares: W and b row by row for
 * the current R (linear), then R for the current W and b (Procrustes), to
 * convergence. Returns the readings kept; *cost their squared residuals. */
static size_t refine(size_t n, const double *raw, const double *ref, double limit,
                     unsigned int max_iterations, vector_state *s, double *cost,
                     unsigned int *iterations)
{
    double previous = HUGE_VAL;
    size_t count = 0;
    unsigned int it;
    vector_state rule = *s; /* the readings kept are judged at the start's state */
    for (it = 0; it < max_iterations; it++) {
        double a0[16] = {0}, a1[9] = {0}, a2[4] = {0}, b0[4] = {0}, b1[3] = {0}, b2[2] = {0};
        double x0[4], x1[3], x2[2], h[9] = {0}, sum = 0.0;
        size_t k, i, j;
        count = 0;
        for (k = 0; k < n; k++) {
            const double *p = raw + 3 * k;
            double rv[3], e[3];
            double g0[4] = {p[0], p[1], p[2], -1.0}, g1[3] = {p[1], p[2], -1.0};
            double g2[2] = {p[2], -1.0};
            if (!kept(&rule, raw, ref, k, limit))
                continue;
            residual(s, p, ref + 3 * k, e, rv);
            sum += e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
            count++;
            for (i = 0; i < 4; i++) {
                b0[i] += g0[i] * rv[0];
                for (j = 0; j < 4; j++)
                    a0[4 * i + j] += g0[i] * g0[j];
            }
            for (i = 0; i < 3; i++) {
                b1[i] += g1[i] * rv[1];
                for (j = 0; j < 3; j++)
                    a1[3 * i + j] += g1[i] * g1[j];
            }
            for (i = 0; i < 2; i++) {
                b2[i] += g2[i] * rv[2];
                for (j = 0; j < 2; j++)
                    a2[2 * i + j] += g2[i] * g2[j];
            }
        }
        *cost = sum;
        *iterations = it;
        if (count < FLUXCAL_FIT_MIN_SAMPLES || !(sum <= previous * (1.0 - 1e-13)))
            break;
        previous = sum;
        if (fluxcal_scaled_spd(4, a0, 0.0, b0, x0, NULL) != 0 ||
            fluxcal_scaled_spd(3, a1, 0.0, b1, x1, NULL) != 0 ||
            fluxcal_scaled_spd(2, a2, 0.0, b2, x2, NULL) != 0)
            break;
        s->w[0] = x0[0];
        s->w[1] = x0[1];
        s->w[2] = x0[2];
        s->b[0] = x0[3];
        s->w[4] = x1[0];
        s->w[5] = x1[1];
        s->b[1] = x1[2];
        s->w[8] = x2[0];
        s->b[2] = x2[1];
        for (k = 0; k < n; k++) {
            double e[3], u[3];
            if (!kept(&rule, raw, ref, k, limit))
                continue;
            residual(s, raw + 3 * k, ref + 3 * k, e, u);
            for (i = 0; i < 3; i++)
                u[i] += e[i]; /* W raw - b */
            for (i = 0; i < 3; i++)
                for (j = 0; j < 3; j++)
                    h[3 * i + j] += u[i] * ref[3 * k + j];
        }
        if (fluxcal_nearest_rotation(h, s->r) != 0)
            break;
    }
    return count;
}

/* The readings kept at the state and their squared residuals: the figures
 * and the covariance are those of the readings the final state keeps, the
 * same that fluxcal_vector_outliers() lists the rest of. */
static size_t kept_at(size_t n, const double *raw, const double *ref, double limit,
                      const vector_state *s, double *cost)
{
    size_t k, count = 0;
    *cost = 0.0;
    for (k = 0; k < n; k++) {
        double e[3], len;
        residual(s, raw + 3 * k, ref + 3 * k, e, NULL);
        len = length3(e);
        if (limit != HUGE_VAL && len > limit)
            continue;
        *cost += len * len;
        count++;
    }
    return count;
}

/* The median residual length over all readings. */
static double median_length(size_t n, const double *raw, const double *ref, const vector_state *s)
{
    fluxcal_median m;
    size_t k;
    fluxcal_median_reset(&m);
    for (k = 0; k < n; k++) {
        double e[3];
        residual(s, raw + 3 * k, ref + 3 * k, e, NULL);
        fluxcal_median_add(&m, length3(e));
    }
    return fluxcal_median_value(&m);
}

/* The parameters of the state: A K = W^-1, and roll, pitch, yaw of R. */
static void state_to_q(const vector_state *s, double q[NV], fluxcal_params *p)
{
    fluxcal_params_from_upper(s->w, s->b, p);
    fluxcal_params_to_vector(p, q);
    fluxcal_euler_of_rotation(s->r, q + 9);
}

/* The state moved by delta in the refinement's coordinates: W's six
 * entries, b, and a small rotation theta (R -> exp([theta]x) R). */
static void move_state(const vector_state *s, const double delta[NV], vector_state *out)
{
    static const int w_index[6] = {0, 1, 2, 4, 5, 8};
    double rot[9];
    int i, j, m;
    *out = *s;
    for (i = 0; i < 6; i++)
        out->w[w_index[i]] += delta[i];
    for (i = 0; i < 3; i++)
        out->b[i] += delta[6 + i];
    fluxcal_rotation_exp(delta + 9, rot);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            out->r[3 * i + j] = 0.0;
            for (m = 0; m < 3; m++)
                out->r[3 * i + j] += rot[3 * i + m] * s->r[3 * m + j];
        }
}

/* The covariance of q: sigma^2 (J^T J)^-1 in the refinement's
 * coordinates, carried to q by the Jacobian of state_to_q (central
 * differences: the map is smooth and its terms of one scale). */
static int covariance(size_t n, const double *raw, const double *ref, double limit,
                      const vector_state *s, double variance, double cov[NV * NV])
{
    static const double step[NV] = {1e-7, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7,
                                    1e-3, 1e-3, 1e-3, 1e-7, 1e-7, 1e-7};
    double jtj[NV * NV] = {0}, inv[NV * NV], g[NV * NV];
    size_t k, i, j, m;
    for (k = 0; k < n; k++) {
        const double *p = raw + 3 * k;
        double e[3], w[3], rows[3][NV];
        if (!kept(s, raw, ref, k, limit))
            continue;
        residual(s, p, ref + 3 * k, e, w);
        memset(rows, 0, sizeof rows);
        rows[0][0] = p[0];
        rows[0][1] = p[1];
        rows[0][2] = p[2];
        rows[1][3] = p[1];
        rows[1][4] = p[2];
        rows[2][5] = p[2];
        rows[0][6] = rows[1][7] = rows[2][8] = -1.0;
        rows[0][10] = -w[2];
        rows[0][11] = w[1];
        rows[1][9] = w[2];
        rows[1][11] = -w[0];
        rows[2][9] = -w[1];
        rows[2][10] = w[0];
        for (m = 0; m < 3; m++)
            for (i = 0; i < NV; i++)
                for (j = 0; j < NV; j++)
                    jtj[i * NV + j] += rows[m][i] * rows[m][j];
    }
    if (fluxcal_scaled_spd(NV, jtj, 0.0, NULL, NULL, inv) != 0)
        return -1;
    for (i = 0; i < NV * NV; i++)
        inv[i] *= variance;
    for (j = 0; j < NV; j++) {
        double delta[NV] = {0}, plus[NV], minus[NV];
        vector_state moved;
        fluxcal_params unused;
        delta[j] = step[j];
        move_state(s, delta, &moved);
        state_to_q(&moved, plus, &unused);
        delta[j] = -step[j];
        move_state(s, delta, &moved);
        state_to_q(&moved, minus, &unused);
        for (i = 0; i < NV; i++) {
            double diff = plus[i] - minus[i];
            if (i == 9 || i == 11) /* the angles wrap at pi */
                diff = remainder(diff, 2.0 * 3.14159265358979323846);
            g[i * NV + j] = diff / (2.0 * step[j]);
        }
    }
    for (i = 0; i < NV; i++)
        for (j = 0; j < NV; j++) {
            double acc = 0.0;
            size_t a, b;
            for (a = 0; a < NV; a++)
                for (b = 0; b < NV; b++)
                    acc += g[i * NV + a] * inv[a * NV + b] * g[j * NV + b];
            cov[i * NV + j] = acc;
        }
    return fluxcal_all_finite(cov, NV * NV) ? 0 : -1;
}

int fluxcal_vector_options_init(fluxcal_vector_options *options, unsigned int version)
{
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_VECTOR_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, sizeof *options);
    options->version = version;
    options->max_iterations = 200;
    options->unobservable_limit = 0.01;
    options->outlier_sigmas = 5.0;
    return FLUXCAL_OK;
}

int fluxcal_vector_result_init(fluxcal_vector_result *result, unsigned int version)
{
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_VECTOR_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0, sizeof *result);
    result->version = version;
    fluxcal_params_identity(&result->params);
    result->rotation[0] = result->rotation[4] = result->rotation[8] = 1.0;
    return FLUXCAL_OK;
}

static int vector_run(const fluxcal_vector_options *o, size_t n, const double *raw,
                      const double *ref, fluxcal_vector_result *res)
{
    vector_state s;
    double cost = 0.0, field = 0.0, raw_sq = 0.0, sigma, limit = HUGE_VAL, q[NV];
    size_t k, count;
    int i, rc;
    res->samples = n;
    if (n < FLUXCAL_FIT_MIN_SAMPLES)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    if (!fluxcal_all_finite(raw, 3 * n) || !fluxcal_all_finite(ref, 3 * n))
        return FLUXCAL_ERR_NONFINITE;
    for (k = 0; k < n; k++) {
        double d[3];
        for (i = 0; i < 3; i++)
            d[i] = raw[3 * k + i] - ref[3 * k + i];
        field += length3(ref + 3 * k);
        raw_sq += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    }
    res->field_nT = field / (double)n;
    res->raw_rms_nT = sqrt(raw_sq / (double)n);
    rc = linear_start(n, raw, ref, &s);
    if (rc == -1) {
        res->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    if (rc == -2)
        return FLUXCAL_ERR_BAD_PARAMS;
    count = refine(n, raw, ref, HUGE_VAL, o->max_iterations, &s, &cost, &res->iterations);
    if (!o->keep_outliers) {
        /* from the median, then once more from the sigma of those kept */
        limit = fmax(o->outlier_sigmas * median_length(n, raw, ref, &s) / CHI3_MEDIAN,
                     1e-9 * res->field_nT);
        count = refine(n, raw, ref, limit, o->max_iterations, &s, &cost, &res->iterations);
        if (count > 4)
            limit = fmax(o->outlier_sigmas * sqrt(cost / (3.0 * (double)count - 12.0)),
                         1e-9 * res->field_nT);
        refine(n, raw, ref, limit, o->max_iterations, &s, &cost, &res->iterations);
        count = kept_at(n, raw, ref, limit, &s, &cost);
        res->outliers = n - count;
        res->outlier_limit_nT = limit;
        if (fluxcal_too_many_outliers(res->outliers, n))
            return FLUXCAL_ERR_OUTLIERS;
    }
    if (count < FLUXCAL_FIT_MIN_SAMPLES || 3 * count <= NV)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    res->residual_rms_nT = sqrt(cost / (double)count);
    if (o->noise_nT > 0.0) {
        sigma = o->noise_nT;
    } else {
        /* the residual degrees of freedom, and a Student t for few of them */
        double dof = 3.0 * (double)count - NV;
        sigma = sqrt(cost / dof) * fluxcal_dof_widening(dof);
    }
    res->sigma_nT = sigma;
    state_to_q(&s, q, &res->params);
    memcpy(res->rotation, s.r, sizeof s.r);
    for (i = 0; i < 3; i++)
        res->rotation_rad[i] = q[9 + i];
    if (fluxcal_params_check(&res->params) != FLUXCAL_OK)
        return FLUXCAL_ERR_BAD_PARAMS;
    if (covariance(n, raw, ref, limit, &s, sigma * sigma, res->covariance) != 0) {
        res->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    for (i = 0; i < NV; i++)
        res->stddev[i] = sqrt(fmax(res->covariance[i * NV + i], 0.0));
    {
        double nine[9];
        for (i = 0; i < 9; i++)
            nine[i] = res->stddev[i];
        res->unobservable =
            fluxcal_unobservable_mask(nine, q, res->field_nT, o->unobservable_limit);
        for (i = 9; i < NV; i++)
            if (!(res->stddev[i] <= o->unobservable_limit))
                res->unobservable |= FLUXCAL_PARAM_BIT(i);
    }
    return res->unobservable != 0 ? FLUXCAL_ERR_UNOBSERVABLE : FLUXCAL_OK;
}

int fluxcal_vector_fit(const fluxcal_vector_options *options, size_t n, const double *raw_nT,
                       const double *reference_nT, fluxcal_vector_result *result)
{
    fluxcal_vector_options o;
    int rc;
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version != FLUXCAL_VECTOR_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_vector_result_init(result, FLUXCAL_VECTOR_RESULT_VERSION);
    if (options == NULL)
        fluxcal_vector_options_init(&o, FLUXCAL_VECTOR_OPTIONS_VERSION);
    else if (options->version != FLUXCAL_VECTOR_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    else
        o = *options;
    if ((n > 0 && (raw_nT == NULL || reference_nT == NULL)) || o.max_iterations == 0 ||
        (o.keep_outliers != 0 && o.keep_outliers != 1))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!isfinite(o.noise_nT) || !isfinite(o.unobservable_limit) || !isfinite(o.outlier_sigmas))
        return FLUXCAL_ERR_NONFINITE;
    if (o.noise_nT < 0.0 || !(o.unobservable_limit > 0.0) || !(o.outlier_sigmas > 2.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = vector_run(&o, n, raw_nT, reference_nT, result);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE || rc == FLUXCAL_ERR_BAD_PARAMS) {
        fluxcal_params_identity(&result->params);
        memset(result->rotation, 0, sizeof result->rotation);
        result->rotation[0] = result->rotation[4] = result->rotation[8] = 1.0;
        memset(result->rotation_rad, 0, sizeof result->rotation_rad);
        result->outlier_limit_nT = 0.0;
    }
    return rc;
}

int fluxcal_vector_correct_n(const fluxcal_params *params, const double rotation[9], size_t n,
                             const double *raw_nT, double *out_nT)
{
    sensor_map m;
    size_t k;
    int rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (rotation == NULL || (n > 0 && (raw_nT == NULL || out_nT == NULL)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!fluxcal_all_finite(rotation, 9))
        return FLUXCAL_ERR_NONFINITE;
    sensor_map_from_params(&m, params);
    for (k = 0; k < n; k++) {
        double w[3], u[3];
        int i;
        sensor_map_correct(&m, raw_nT + 3 * k, w, u);
        for (i = 0; i < 3; i++)
            out_nT[3 * k + i] =
                rotation[i] * u[0] + rotation[3 + i] * u[1] + rotation[6 + i] * u[2];
    }
    return FLUXCAL_OK;
}

int fluxcal_vector_outliers(const fluxcal_vector_result *result, size_t n, const double *raw_nT,
                            const double *reference_nT, size_t *indices, size_t capacity,
                            size_t *count)
{
    double corrected[3];
    size_t k, found = 0;
    if (result == NULL || count == NULL || (capacity > 0 && indices == NULL) ||
        (n > 0 && (raw_nT == NULL || reference_nT == NULL)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version != FLUXCAL_VECTOR_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    *count = 0;
    if (!(result->outlier_limit_nT > 0.0))
        return FLUXCAL_OK;
    for (k = 0; k < n; k++) {
        double e[3], rv[3];
        int i, j;
        if (fluxcal_vector_correct_n(&result->params, result->rotation, 1, raw_nT + 3 * k,
                                     corrected) != FLUXCAL_OK)
            return FLUXCAL_ERR_BAD_PARAMS;
        /* the residual in the sensor's frame, R (R^T u - B_ref) */
        for (i = 0; i < 3; i++)
            rv[i] = corrected[i] - reference_nT[3 * k + i];
        for (i = 0; i < 3; i++) {
            e[i] = 0.0;
            for (j = 0; j < 3; j++)
                e[i] += result->rotation[3 * i + j] * rv[j];
        }
        if (length3(e) > result->outlier_limit_nT) {
            if (found < capacity)
                indices[found] = k;
            found++;
        }
    }
    *count = found;
    return FLUXCAL_OK;
}
