/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

enum { NT = 15 }; /* b0, k0, angles, b1, k1 */

#define ROBUST_SCALE 1.4826

/* theta (NT) at T0 as the nine at temperature t. */
static void params_at(const double theta[NT], double t0, double t, double x[9])
{
    double dt = t - t0;
    int i;
    for (i = 0; i < 3; i++) {
        x[i] = theta[i] + theta[9 + i] * dt;
        x[3 + i] = theta[3 + i] * (1.0 + theta[12 + i] * dt);
        x[6 + i] = theta[6 + i];
    }
}

static void theta_from(const fluxcal_thermal_params *p, double theta[NT])
{
    int i;
    fluxcal_params_to_vector(&p->at_t0, theta);
    for (i = 0; i < 3; i++) {
        theta[9 + i] = p->bias_tempco_nT_per_K[i];
        theta[12 + i] = p->scale_tempco_per_K[i];
    }
}

static void theta_to(const double theta[NT], double t0, fluxcal_thermal_params *p)
{
    int i;
    fluxcal_params_from_vector(&p->at_t0, theta);
    p->t0_C = t0;
    for (i = 0; i < 3; i++) {
        p->bias_tempco_nT_per_K[i] = theta[9 + i];
        p->scale_tempco_per_K[i] = theta[12 + i];
    }
}

/* The data of one fit: readings, their |B| and temperatures. */
typedef struct thermal_set {
    size_t n;
    const double *raw, *reference, *t;
    double field, t0;
} thermal_set;

/* The modulus residual at reading k and, when g is not NULL, its gradient
 * by theta. 0 when the parameters are no model there (a scale factor not
 * positive) or the corrected field is zero. */
static int residual_at(const thermal_set *s, const double theta[NT], size_t k, double *r,
                       double g[NT])
{
    fluxcal_params p;
    sensor_map m;
    double x[9], u[3], g9[9], norm, dt = s->t[k] - s->t0;
    int i;
    params_at(theta, s->t0, s->t[k], x);
    fluxcal_params_from_vector(&p, x);
    if (!(p.scale[0] > 0.0 && p.scale[1] > 0.0 && p.scale[2] > 0.0))
        return 0;
    sensor_map_from_params(&m, &p);
    sensor_map_gradient(&m, s->raw + 3 * k, u, g9);
    norm = sensor_map_modulus(u);
    if (!(norm > 0.0))
        return 0;
    *r = norm - (s->reference ? s->reference[k] : s->field);
    if (g != NULL)
        for (i = 0; i < 3; i++) {
            g[i] = g9[i] / norm;
            g[9 + i] = g9[i] * dt / norm;
            g[3 + i] = g9[3 + i] * (1.0 + theta[12 + i] * dt) / norm;
            g[12 + i] = g9[3 + i] * theta[3 + i] * dt / norm;
            g[6 + i] = g9[6 + i] / norm;
        }
    return 1;
}

static int kept(const thermal_set *s, const double rule[NT], double limit, size_t k)
{
    double r;
    if (!residual_at(s, rule, k, &r, NULL))
        return 0;
    return limit == HUGE_VAL || !(fabs(r) > limit);
}

/* The normal equations and cost over the readings kept under (rule, limit). */
static size_t gather(const thermal_set *s, const double theta[NT], const double rule[NT],
                     double limit, double *jtj, double *jtr, double *cost)
{
    size_t k, i, j, count = 0;
    *cost = 0.0;
    if (jtj != NULL) {
        memset(jtj, 0, NT * NT * sizeof *jtj);
        memset(jtr, 0, NT * sizeof *jtr);
    }
    for (k = 0; k < s->n; k++) {
        double r, g[NT];
        if (!kept(s, rule, limit, k) || !residual_at(s, theta, k, &r, g))
            continue;
        *cost += r * r;
        count++;
        if (jtj == NULL)
            continue;
        for (i = 0; i < NT; i++) {
            jtr[i] += g[i] * r;
            for (j = 0; j < NT; j++)
                jtj[i * NT + j] += g[i] * g[j];
        }
    }
    return count;
}

/* Levenberg-Marquardt on the readings kept under the start's residuals
 * and limit. */
static void refine(const thermal_set *s, double theta[NT], double limit, unsigned int max,
                   unsigned int *iterations)
{
    double rule[NT], jtj[NT * NT], jtr[NT], cost, lambda = 1e-3;
    unsigned int it;
    memcpy(rule, theta, sizeof rule);
    gather(s, theta, rule, limit, jtj, jtr, &cost);
    for (it = 0; it < max; it++) {
        double step[NT], trial[NT], b[NT], trial_cost = HUGE_VAL;
        size_t i;
        for (i = 0; i < NT; i++)
            b[i] = -jtr[i];
        if (fluxcal_scaled_spd(NT, jtj, lambda, b, step, NULL) == 0) {
            for (i = 0; i < NT; i++)
                trial[i] = theta[i] + step[i];
            if (gather(s, trial, rule, limit, NULL, NULL, &trial_cost) == 0)
                trial_cost = HUGE_VAL;
        }
        if (trial_cost < cost) {
            double reduction = cost - trial_cost;
            memcpy(theta, trial, sizeof trial);
            gather(s, theta, rule, limit, jtj, jtr, &cost);
            lambda = fmax(lambda / 3.0, 1e-12);
            *iterations = it + 1;
            if (reduction <= 1e-12 * trial_cost)
                return;
        } else {
            lambda *= 4.0;
            if (lambda > 1e12)
                return;
        }
    }
}

static double median_residual(const thermal_set *s, const double theta[NT])
{
    fluxcal_median m;
    size_t k;
    fluxcal_median_reset(&m);
    for (k = 0; k < s->n; k++) {
        double r;
        if (residual_at(s, theta, k, &r, NULL))
            fluxcal_median_add(&m, fabs(r));
    }
    return fluxcal_median_value(&m);
}

int fluxcal_thermal_at(const fluxcal_thermal_params *params, double t_C, fluxcal_params *out)
{
    double theta[NT], x[9];
    if (params == NULL || out == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!isfinite(t_C) || !isfinite(params->t0_C))
        return FLUXCAL_ERR_NONFINITE;
    theta_from(params, theta);
    if (!fluxcal_all_finite(theta, NT))
        return FLUXCAL_ERR_NONFINITE;
    params_at(theta, params->t0_C, t_C, x);
    fluxcal_params_from_vector(out, x);
    return fluxcal_params_check(out);
}

int fluxcal_thermal_correct_n(const fluxcal_thermal_params *params, size_t n, const double *raw_nT,
                              const double *t_C, double *out_nT)
{
    size_t k;
    if (n > 0 && (raw_nT == NULL || t_C == NULL || out_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        fluxcal_params p;
        int rc = fluxcal_thermal_at(params, t_C[k], &p);
        if (rc != FLUXCAL_OK)
            return rc;
        rc = fluxcal_correct(&p, raw_nT + 3 * k, out_nT + 3 * k);
        if (rc != FLUXCAL_OK)
            return rc;
    }
    return FLUXCAL_OK;
}

int fluxcal_thermal_options_init(fluxcal_thermal_options *options, unsigned int version)
{
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_THERMAL_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, sizeof *options);
    options->version = version;
    options->max_iterations = 200;
    options->unobservable_limit = 0.01;
    options->outlier_sigmas = 5.0;
    return FLUXCAL_OK;
}

int fluxcal_thermal_result_init(fluxcal_thermal_result *result, unsigned int version)
{
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_THERMAL_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0, sizeof *result);
    result->version = version;
    fluxcal_params_identity(&result->params.at_t0);
    return FLUXCAL_OK;
}

static int thermal_run(const fluxcal_thermal_options *o, const fluxcal_params *start,
                       thermal_set *s, fluxcal_thermal_result *res)
{
    double theta[NT], jtj[NT * NT], jtr[NT], cost, sum_t = 0.0, raw_sq = 0.0, sigma, half;
    double limit = HUGE_VAL, x[9];
    size_t k, count;
    int i;
    res->samples = s->n;
    if (s->n < FLUXCAL_FIT_MIN_SAMPLES || s->n <= NT)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    if (!fluxcal_all_finite(s->raw, 3 * s->n) || !fluxcal_all_finite(s->t, s->n))
        return FLUXCAL_ERR_NONFINITE;
    res->t_min_C = res->t_max_C = s->t[0];
    for (k = 0; k < s->n; k++) {
        const double *b = s->raw + 3 * k;
        double f = s->reference ? s->reference[k] : s->field;
        if (s->reference != NULL && !(isfinite(f) && f > 0.0))
            return isfinite(f) ? FLUXCAL_ERR_BAD_REFERENCE : FLUXCAL_ERR_NONFINITE;
        sum_t += s->t[k];
        res->t_min_C = fmin(res->t_min_C, s->t[k]);
        res->t_max_C = fmax(res->t_max_C, s->t[k]);
        raw_sq += pow(sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]) - f, 2);
    }
    s->t0 = sum_t / (double)s->n;
    res->raw_rms_nT = sqrt(raw_sq / (double)s->n);
    fluxcal_params_to_vector(start, theta);
    for (i = 9; i < NT; i++)
        theta[i] = 0.0;
    half = 0.5 * (res->t_max_C - res->t_min_C);
    if (2.0 * half < FLUXCAL_THERMAL_MIN_SPREAD_K) {
        res->unobservable = 0x7e00u; /* bits 9-14 */
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    refine(s, theta, HUGE_VAL, o->max_iterations, &res->iterations);
    if (!o->keep_outliers) {
        limit = fmax(o->outlier_sigmas * ROBUST_SCALE * median_residual(s, theta), 1e-9 * s->field);
        refine(s, theta, limit, o->max_iterations, &res->iterations);
        count = gather(s, theta, theta, limit, NULL, NULL, &cost);
        if (count > NT)
            limit = fmax(o->outlier_sigmas * sqrt(cost / (double)(count - NT)), 1e-9 * s->field);
        refine(s, theta, limit, o->max_iterations, &res->iterations);
    }
    count = gather(s, theta, theta, limit, jtj, jtr, &cost);
    res->outliers = s->n - count;
    res->outlier_limit_nT = limit == HUGE_VAL ? 0.0 : limit;
    if (!o->keep_outliers && fluxcal_too_many_outliers(res->outliers, s->n))
        return FLUXCAL_ERR_OUTLIERS;
    if (count <= NT)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    res->residual_rms_nT = sqrt(cost / (double)count);
    sigma = o->noise_nT > 0.0
                ? o->noise_nT
                : sqrt(cost / (double)(count - NT)) * fluxcal_dof_widening((double)(count - NT));
    res->sigma_nT = sigma;
    theta_to(theta, s->t0, &res->params);
    if (fluxcal_params_check(&res->params.at_t0) != FLUXCAL_OK)
        return FLUXCAL_ERR_BAD_PARAMS;
    if (fluxcal_scaled_spd(NT, jtj, 0.0, NULL, NULL, res->covariance) != 0) {
        res->unobservable = FLUXCAL_PARAM_ALL | 0x7e00u;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    for (i = 0; i < NT * NT; i++)
        res->covariance[i] *= sigma * sigma;
    for (i = 0; i < NT; i++)
        res->stddev[i] = sqrt(fmax(res->covariance[i * NT + i], 0.0));
    fluxcal_params_to_vector(&res->params.at_t0, x);
    res->unobservable = fluxcal_unobservable_mask(res->stddev, x, s->field, o->unobservable_limit);
    for (i = 0; i < 3; i++) {
        /* a tempco's uncertainty over half the spread, as a field error */
        if (!(res->stddev[9 + i] * half <= o->unobservable_limit * s->field))
            res->unobservable |= FLUXCAL_PARAM_BIT(9 + i);
        if (!(res->stddev[12 + i] * half <= o->unobservable_limit))
            res->unobservable |= FLUXCAL_PARAM_BIT(12 + i);
    }
    return res->unobservable != 0 ? FLUXCAL_ERR_UNOBSERVABLE : FLUXCAL_OK;
}

int fluxcal_thermal_fit(const fluxcal_thermal_options *options, const fluxcal_params *start,
                        size_t n, const double *raw_nT, const double *reference_nT,
                        const double *t_C, fluxcal_thermal_result *result)
{
    fluxcal_thermal_options o;
    thermal_set s;
    int rc;
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version != FLUXCAL_THERMAL_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_thermal_result_init(result, FLUXCAL_THERMAL_RESULT_VERSION);
    if (options == NULL)
        fluxcal_thermal_options_init(&o, FLUXCAL_THERMAL_OPTIONS_VERSION);
    else if (options->version != FLUXCAL_THERMAL_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    else
        o = *options;
    if (start == NULL || (n > 0 && (raw_nT == NULL || t_C == NULL)) || o.max_iterations == 0 ||
        (o.keep_outliers != 0 && o.keep_outliers != 1))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!isfinite(o.field_nT) || !isfinite(o.noise_nT) || !isfinite(o.unobservable_limit) ||
        !isfinite(o.outlier_sigmas))
        return FLUXCAL_ERR_NONFINITE;
    if (o.noise_nT < 0.0 || !(o.unobservable_limit > 0.0) || !(o.outlier_sigmas > 2.0) ||
        (reference_nT == NULL && !(o.field_nT > 0.0)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = fluxcal_params_check(start);
    if (rc != FLUXCAL_OK)
        return rc;
    s.n = n;
    s.raw = raw_nT;
    s.reference = reference_nT;
    s.t = t_C;
    s.field = o.field_nT;
    if (reference_nT != NULL) {
        size_t k;
        double sum = 0.0;
        for (k = 0; k < n; k++)
            sum += reference_nT[k];
        s.field = n > 0 ? sum / (double)n : 0.0;
    }
    result->field_nT = s.field;
    rc = thermal_run(&o, start, &s, result);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE || rc == FLUXCAL_ERR_BAD_PARAMS ||
        rc == FLUXCAL_ERR_OUTLIERS) {
        memset(&result->params, 0, sizeof result->params);
        fluxcal_params_identity(&result->params.at_t0);
        if (rc != FLUXCAL_ERR_OUTLIERS)
            result->outlier_limit_nT = 0.0;
    }
    return rc;
}

int fluxcal_thermal_outliers(const fluxcal_thermal_result *result, size_t n, const double *raw_nT,
                             const double *reference_nT, const double *t_C, size_t *indices,
                             size_t capacity, size_t *count)
{
    thermal_set s;
    double theta[NT];
    size_t k, found = 0;
    if (result == NULL || count == NULL || (capacity > 0 && indices == NULL) ||
        (n > 0 && (raw_nT == NULL || t_C == NULL)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version != FLUXCAL_THERMAL_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    *count = 0;
    if (!(result->outlier_limit_nT > 0.0))
        return FLUXCAL_OK;
    s.n = n;
    s.raw = raw_nT;
    s.reference = reference_nT;
    s.t = t_C;
    s.field = result->field_nT;
    s.t0 = result->params.t0_C;
    theta_from(&result->params, theta);
    for (k = 0; k < n; k++)
        if (!kept(&s, theta, result->outlier_limit_nT, k)) {
            if (found < capacity)
                indices[found] = k;
            found++;
        }
    *count = found;
    return FLUXCAL_OK;
}
