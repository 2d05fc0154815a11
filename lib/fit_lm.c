/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit's iterations and analysis: the normal equations solved and
 * inverted, Levenberg-Marquardt on the robust cost, the covariance,
 * condition and observability verdict, and the result. */
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_permutation.h>
#include <gsl/gsl_vector.h>

#include "fit_internal.h"

void fit_mirror_upper(double *a, size_t n)
{
    size_t i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < i; j++)
            a[i * n + j] = a[j * n + i];
}

/* Normal equations with the held parameters taken out: their rows and
 * columns zero, a unit diagonal, no gradient, so every solve and every
 * inverse leaves them where they are and the rest as if they were fixed. */
void fit_hold_normal_equations(unsigned int held, double *a, double *b)
{
    size_t i, j;
    for (i = 0; i < NP; i++) {
        if (!(held & FLUXCAL_PARAM_BIT(i)))
            continue;
        for (j = 0; j < NP; j++)
            a[i * NP + j] = a[j * NP + i] = 0.0;
        a[i * NP + i] = 1.0;
        if (b != NULL)
            b[i] = 0.0;
    }
}

int fit_valid_state(const double x[NP])
{
    fluxcal_params p;
    fluxcal_params_from_vector(&p, x);
    return fluxcal_params_check(&p) == FLUXCAL_OK;
}

/* Square roots of the diagonal, with 1 standing in for an empty column so
 * that scaling never divides by zero. */
static void column_scales(const double *a, size_t n, double *d)
{
    size_t i;
    for (i = 0; i < n; i++)
        d[i] = a[i * n + i] > 0.0 ? sqrt(a[i * n + i]) : 1.0;
}

/* h = D^-1 a D^-1 for the n x n matrix a and its scales d (column_scales):
 * unit diagonal. h may be a. */
static void unit_diagonal(size_t n, const double *a, const double *d, double *h)
{
    size_t i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            h[i * n + j] = a[i * n + j] / (d[i] * d[j]);
}

/* Inverse of the symmetric positive definite n x n matrix a scaled to unit
 * diagonal (d: the scales), into inv; -1 when it is not. */
int fit_scaled_inverse(const double *a, const double *d, double *inv)
{
    double m[NP * NP], l[NP * NP], y[NP];
    size_t i, c;
    unit_diagonal(NP, a, d, m);
    if (fluxcal_cholesky_lower(NP, m, l) != 0)
        return -1;
    for (c = 0; c < NP; c++) {
        double unit[NP];
        for (i = 0; i < NP; i++)
            unit[i] = i == c ? 1.0 : 0.0;
        fluxcal_cholesky_solve(NP, l, unit, y);
        for (i = 0; i < NP; i++)
            inv[i * NP + c] = y[i] / (d[i] * d[c]);
    }
    return 0;
}

/* Solve the symmetric normal equations a theta = b (n unknowns, a
 * destroyed) by eigen-decomposition after scaling to unit diagonal.
 * Returns -1 when some combination of unknowns is not determined. */
int fit_solve_normal_equations(struct fit_workspace *ws, size_t n, double *a, const double *b,
                               double *theta)
{
    double *d = ws->quad_scale, *v = ws->quad_evec, *e = ws->quad_eval, *l = ws->quad_evec;
    size_t i, j;
    column_scales(a, n, d);
    unit_diagonal(n, a, d, a);
    /* Cholesky first: with every pivot above 1e-7 (squared, against the unit
     * diagonal) the condition is below ~1e13 / n, inside the eigen test's
     * bound, and the solve is the same to rounding at a fraction of its
     * cost; otherwise the eigen-decomposition judges (and solves) as before. */
    if (fluxcal_cholesky_lower(n, a, l) == 0) {
        double min_pivot = HUGE_VAL;
        for (i = 0; i < n; i++)
            min_pivot = fmin(min_pivot, l[i * n + i]);
        if (min_pivot * min_pivot > 1e-7) {
            double scaled[NQ];
            for (i = 0; i < n; i++)
                scaled[i] = b[i] / d[i];
            fluxcal_cholesky_solve(n, l, scaled, theta);
            for (j = 0; j < n; j++)
                theta[j] /= d[j];
            return fluxcal_all_finite(theta, n) ? 0 : -1;
        }
    }
    if (fluxcal_symmetric_eigen(n, a, e, v, ws->eigen_scratch) != 0)
        return -1;
    if (!(e[0] > 0.0) || !(e[n - 1] > 1e-13 * e[0]))
        return -1;
    /* theta = D^-1 V L^-1 V^T D^-1 b */
    for (j = 0; j < n; j++)
        theta[j] = 0.0;
    for (i = 0; i < n; i++) {
        double acc = 0.0, coef;
        for (j = 0; j < n; j++)
            acc += v[j * n + i] * b[j] / d[j];
        coef = acc / e[i];
        for (j = 0; j < n; j++)
            theta[j] += v[j * n + i] * coef;
    }
    for (j = 0; j < n; j++)
        theta[j] /= d[j];
    return fluxcal_all_finite(theta, n) ? 0 : -1;
}

/* Solve (D^-1 JTJ D^-1 + lambda I) D step = -D^-1 JTr with GSL's modified
 * Cholesky, which factors any symmetric matrix without reaching the error
 * handler. */
static int damped_step(struct fit_workspace *ws, double lambda, const double *d)
{
    gsl_matrix_view a = gsl_matrix_view_array(ws->system, NP, NP);
    gsl_vector_view e = gsl_vector_view_array(ws->system_e, NP);
    gsl_vector_view b = gsl_vector_view_array(ws->rhs, NP);
    gsl_vector_view s = gsl_vector_view_array(ws->step, NP);
    gsl_permutation perm;
    size_t i, j;
    perm.size = NP;
    perm.data = ws->system_perm;
    for (i = 0; i < NP; i++) {
        for (j = 0; j < NP; j++)
            ws->system[i * NP + j] = ws->jtj[i * NP + j] / (d[i] * d[j]);
        ws->system[i * NP + i] += lambda;
        ws->rhs[i] = -ws->jtr[i] / d[i];
    }
    fit_hold_normal_equations(ws->held, ws->system, ws->rhs);
    if (gsl_linalg_mcholesky_decomp(&a.matrix, &perm, &e.vector) != GSL_SUCCESS)
        return -1;
    if (gsl_linalg_mcholesky_solve(&a.matrix, &perm, &b.vector, &s.vector) != GSL_SUCCESS)
        return -1;
    for (i = 0; i < NP; i++)
        ws->step[i] /= d[i];
    return fluxcal_all_finite(ws->step, NP) ? 0 : -1;
}

/* Covariance, standard deviations, condition and the unobservable set from
 * J^T J at the solution. The information matrix is scaled to unit diagonal
 * and eigen-decomposed; directions with a negligible eigenvalue get
 * infinite variance, and any parameter they touch is unobservable, as is
 * any whose 1-sigma exceeds the limit as a field error. */
static void analyse(struct fit_workspace *ws, const double *information, const double x[NP],
                    double sigma, double field, double limit, fluxcal_fit_result *res)
{
    double *h = ws->system, *d = ws->info_scale, *v = ws->info_evec, *e = ws->info_eval;
    double e_max, e_min, null_weight[NP], jtj[NP * NP];
    unsigned int mask = 0;
    size_t i, j, k;

    memcpy(jtj, information, sizeof jtj);
    fit_hold_normal_equations(ws->held, jtj, NULL);
    for (i = 0; i < NP; i++)
        if (!(jtj[i * NP + i] > 0.0))
            mask |= FLUXCAL_PARAM_BIT(i);
    column_scales(jtj, NP, d);
    unit_diagonal(NP, jtj, d, h);
    if (fluxcal_symmetric_eigen(NP, h, e, v, ws->eigen_scratch) != 0 || !(e[0] > 0.0)) {
        res->unobservable = FLUXCAL_PARAM_ALL;
        res->condition = HUGE_VAL;
        return;
    }
    e_max = e[0];
    e_min = e[NP - 1];
    res->condition = e_min > 0.0 ? e_max / e_min : HUGE_VAL;
    for (i = 0; i < NP; i++)
        null_weight[i] = 0.0;
    for (i = 0; i < NP; i++)
        for (j = 0; j <= i; j++) {
            double acc = 0.0;
            for (k = 0; k < NP; k++) {
                double vk_i = v[i * NP + k], vk_j = v[j * NP + k];
                if (e[k] > 1e-14 * e_max)
                    acc += vk_i * vk_j / e[k];
                else if (i == j)
                    null_weight[i] += vk_i * vk_i;
            }
            acc *= sigma * sigma / (d[i] * d[j]);
            res->covariance[i * NP + j] = acc;
            res->covariance[j * NP + i] = acc;
        }
    for (i = 0; i < NP; i++)
        res->stddev[i] =
            null_weight[i] > 1e-6 ? HUGE_VAL : sqrt(fmax(res->covariance[i * NP + i], 0.0));
    for (i = 0; i < NP; i++)
        if (ws->held & FLUXCAL_PARAM_BIT(i)) {
            res->stddev[i] = 0.0;
            for (j = 0; j < NP; j++)
                res->covariance[i * NP + j] = res->covariance[j * NP + i] = 0.0;
        }
    mask |= fluxcal_unobservable_mask(res->stddev, x, field, limit);
    res->unobservable = mask & ~ws->held;
}

/* Sigma of the readings kept: the caller's, or their RMS over the
 * residual degrees of freedom, corrected for the truncation at c. */
static double kept_sigma(const fluxcal_fit_options *o, const fit_state *st)
{
    if (o->noise_nT > 0.0)
        return o->noise_nT;
    if (st->at_x.kept <= NP)
        return HUGE_VAL;
    return sqrt(st->at_x.kept_squares / (double)(st->at_x.kept - NP)) / fit_truncated_sd(st->level);
}

/* The verdict alone, when the information matrix is plainly of full rank:
 * its unit-diagonal scaling H has a Cholesky factor, the trace of H^-1 is
 * below 1e13 (so no eigenvalue is below 1e-14 of the largest, the
 * analysis' null test: lambda_min >= 1 / trace(H^-1), lambda_max <=
 * trace(H) = 9), and no 1-sigma, sigma sqrt((J^T J)^-1_ii), lies beyond
 * the limit. 1 when that shows every parameter observable; 0 when the
 * eigen-decomposition must judge. */
static int plainly_observable(struct fit_workspace *ws, const double *information,
                              const double x[NP], double sigma, double field, double limit)
{
    double *inv = ws->info_evec, *d = ws->info_scale, stddev[NP], trace = 0.0, jtj[NP * NP];
    size_t i;
    memcpy(jtj, information, sizeof jtj);
    fit_hold_normal_equations(ws->held, jtj, NULL);
    for (i = 0; i < NP; i++)
        if (!(jtj[i * NP + i] > 0.0))
            return 0;
    column_scales(jtj, NP, d);
    if (fit_scaled_inverse(jtj, d, inv) != 0)
        return 0;
    for (i = 0; i < NP; i++) {
        double diagonal = fmax(inv[i * NP + i], 0.0);
        trace += diagonal * d[i] * d[i];
        stddev[i] = ws->held & FLUXCAL_PARAM_BIT(i) ? 0.0 : sigma * sqrt(diagonal);
    }
    return trace < 1e13 && fluxcal_unobservable_mask(stddev, x, field, limit) == 0;
}

/* Residuals, sigma and the observability analysis of the state, with J^T J
 * (in ws->jtj) scaled by `weight` when it was gathered on a subset. For the
 * verdict on a start (verdict_only), an information matrix plainly of full
 * rank skips the eigen-decomposition: the fit goes on, and the analysis at
 * its end gives every figure. */
void fit_assess(struct fit_workspace *ws, const fluxcal_fit_options *o, const fit_state *st,
                double weight, double field, int verdict_only, fluxcal_fit_result *result)
{
    double sigma = kept_sigma(o, st);
    size_t i;
    result->residual_rms_nT =
        st->at_x.kept ? sqrt(st->at_x.kept_squares / (double)st->at_x.kept) : HUGE_VAL;
    result->sigma_nT = sigma;
    result->outliers = (size_t)((double)(st->at_x.count - st->at_x.kept) * weight + 0.5);
    result->outlier_limit_nT = st->rule.limit == HUGE_VAL ? 0.0 : st->rule.limit;
    result->outlier_run_limit_nT = st->rule.run_limit == HUGE_VAL ? 0.0 : st->rule.run_limit;
    if (weight != 1.0) {
        for (i = 0; i < NP * NP; i++)
            ws->trial_jtj[i] = ws->jtj[i] * weight;
    }
    {
        const double *jtj = weight != 1.0 ? ws->trial_jtj : ws->jtj;
        if (verdict_only &&
            plainly_observable(ws, jtj, st->x, sigma, field, o->unobservable_limit)) {
            result->unobservable = 0;
            return;
        }
        analyse(ws, jtj, st->x, sigma, field, o->unobservable_limit, result);
    }
}

/* The result at the state of the last pass over every reading (whose
 * coverage it counted); on a refusal, the parameters are withheld. */
int fit_conclude(const fit_state *st, fluxcal_fit_result *result)
{
    fluxcal_params_from_vector(&result->params, st->x);
    result->coverage = (double)st->at_x.cells / FLUXCAL_COVERAGE_CELLS;
    /* A refusal withholds the parameters the limit applies under: the
     * count of outliers stays, the rule that would list them goes. */
    if (result->unobservable != 0) {
        fluxcal_params_identity(&result->params);
        result->outliers = 0;
        result->outlier_limit_nT = result->outlier_run_limit_nT = 0.0;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    if (fluxcal_too_many_outliers(st->at_x.in_runs, result->samples)) {
        fluxcal_params_identity(&result->params);
        result->outliers = st->at_x.in_runs;
        result->outlier_limit_nT = result->outlier_run_limit_nT = 0.0;
        return FLUXCAL_ERR_OUTLIERS;
    }
    return result->stop == FLUXCAL_STOP_MAX_ITERATIONS ? FLUXCAL_ERR_NO_CONVERGENCE : FLUXCAL_OK;
}

/* Whether a step moves J^T J by too little to gather it again: by at most
 * a part in 10^4 (each bias by 10^-4 of the field, each scale factor and
 * angle by 10^-4), where the sigma it is scaled by is uncertain by a part
 * in sqrt(2 n), 2e-3 at 10^5 readings. A fit that already converged on the
 * working set takes such a step first on all the readings. */
static int negligible_step(const double step[NP], double field)
{
    size_t i;
    for (i = 0; i < NP; i++)
        if (!(fabs(step[i]) <= 1e-4 * (i < 3 ? field : 1.0)))
            return 0;
    return 1;
}

/* Levenberg-Marquardt on sum min(r^2, c^2) over the set from st->x, whose
 * pass (ws->jtj, jtr, st->at_x) the caller has gathered, with Marquardt's
 * diagonal scaling and Nielsen's damping update, which steers along narrow
 * valleys (partial coverage) far better than fixed factors of ten. The
 * readings beyond c at an iterate do not move it: c is fixed here, so the
 * cost compares between iterates. */
static void levenberg_marquardt(struct fit_workspace *ws, const fluxcal_fit_options *o,
                                const sample_set *s, fit_state *st)
{
    double trial[NP], d[NP], lambda = 1e-3, lambda_growth = 2.0;
    pass_sums trial_sums;
    size_t i;
    st->stop = FLUXCAL_STOP_MAX_ITERATIONS;
    while (st->iterations < o->max_iterations) {
        double cost = st->at_x.cost, predicted = 0.0, trial_cost = HUGE_VAL;
        int fresh_jtj = 0;
        column_scales(ws->jtj, NP, d);
        if (damped_step(ws, lambda, d) == 0) {
            for (i = 0; i < NP; i++) {
                size_t j;
                double jtj_step = 0.0;
                for (j = 0; j < NP; j++)
                    jtj_step += ws->jtj[i * NP + j] * ws->step[j];
                predicted -= ws->step[i] * (2.0 * ws->jtr[i] + jtj_step);
                trial[i] = st->x[i] + ws->step[i];
            }
            if (lambda <= 1e-3 && predicted <= 2.0 * o->tolerance * cost) {
                st->stop = FLUXCAL_STOP_SMALL_STEP;
                return;
            }
            if (fit_valid_state(trial)) {
                fresh_jtj = !negligible_step(ws->step, s->constant);
                fit_accumulate(trial, s, &st->rule, fresh_jtj ? ws->trial_jtj : NULL, ws->trial_jtr,
                               NULL, NULL, &trial_sums);
                trial_cost = trial_sums.cost;
            }
        }
        if (trial_cost < cost && predicted > 0.0) {
            double reduction = cost - trial_cost, rho = reduction / predicted;
            double shrink = 1.0 - pow(2.0 * rho - 1.0, 3);
            memcpy(st->x, trial, sizeof trial);
            if (fresh_jtj)
                memcpy(ws->jtj, ws->trial_jtj, sizeof ws->jtj);
            memcpy(ws->jtr, ws->trial_jtr, sizeof ws->jtr);
            st->at_x = trial_sums;
            st->iterations++;
            lambda = fmax(lambda * fmax(shrink, 1.0 / 3.0), 1e-12);
            lambda_growth = 2.0;
            if (reduction <= 2.0 * o->tolerance * cost) {
                st->stop = FLUXCAL_STOP_SMALL_STEP;
                return;
            }
        } else {
            /* no usable step (unsolvable, outside the model, or uphill) */
            lambda *= lambda_growth;
            lambda_growth *= 2.0;
            if (lambda > 1e12) {
                st->stop = FLUXCAL_STOP_NO_IMPROVEMENT;
                return;
            }
        }
    }
}

/* Iterate on the set to convergence, re-deriving c from the sigma of the
 * readings kept until it settles to within `settle` (relative). */
void fit_iterate_robustly(struct fit_workspace *ws, const fluxcal_fit_options *o,
                          const sample_set *s, double settle, int rounds, fit_state *st)
{
    int round;
    for (round = 0; round < rounds; round++) {
        double limit;
        levenberg_marquardt(ws, o, s, st);
        if (st->rule.limit == HUGE_VAL || st->stop == FLUXCAL_STOP_MAX_ITERATIONS ||
            st->at_x.kept <= NP)
            return;
        limit = fit_outlier_limit(st->level *
                                      sqrt(st->at_x.kept_squares / (double)(st->at_x.kept - NP)) /
                                      fit_truncated_sd(st->level),
                                  s->constant);
        if (fabs(limit - st->rule.limit) <= settle * st->rule.limit)
            return;
        st->rule = fit_outliers_beyond(limit, st->level);
        fit_accumulate(st->x, s, &st->rule, ws->jtj, ws->jtr, NULL, NULL, &st->at_x);
    }
}
