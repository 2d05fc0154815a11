/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_permutation.h>
#include <gsl/gsl_vector.h>

#include "quadric.h"
#include "sensor_map.h"

enum { NP = FLUXCAL_NPARAMS, NQ = 9, NS = 4 };

/* Everything the fit needs besides the samples: nothing here depends on n. */
struct fit_workspace {
    double quad_ata[NQ * NQ]; /* algebraic fit normal equations (destroyed) */
    double quad_atb[NQ];
    double quad_evec[NQ * NQ];
    double quad_eval[NQ];
    double quad_scale[NQ];
    double sphere_ata[NS * NS], sphere_atb[NS];
    double eigen_scratch[4 * NQ];
    double jtj[NP * NP], jtr[NP]; /* normal equations at the current iterate */
    double trial_jtj[NP * NP], trial_jtr[NP];
    double system[NP * NP]; /* damped scaled system, then its LDL^T */
    double system_e[NP];
    size_t system_perm[NP];
    double rhs[NP], step[NP];
    double info_evec[NP * NP], info_eval[NP], info_scale[NP];
};

/* |B_k| for sample k: a reference array or one constant. */
typedef struct field_source {
    const double *reference;
    double constant;
} field_source;

static double field_at(const field_source *f, size_t k)
{
    return f->reference ? f->reference[k] : f->constant;
}

int fluxcal_fit_options_init(fluxcal_fit_options *options, unsigned int version)
{
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_FIT_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, sizeof *options);
    options->version = version;
    options->field_nT = 0.0;
    options->noise_nT = 0.0;
    options->max_iterations = 200;
    options->tolerance = 1e-9;
    options->unobservable_limit = 0.01;
    return FLUXCAL_OK;
}

int fluxcal_fit_result_init(fluxcal_fit_result *result, unsigned int version)
{
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_FIT_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0, sizeof *result);
    result->version = version;
    fluxcal_params_identity(&result->params);
    return FLUXCAL_OK;
}

size_t fluxcal_fit_workspace_size(void)
{
    return FLUXCAL_ALIGN_UP(sizeof(struct fit_workspace));
}

static int check_options(const fluxcal_fit_options *o)
{
    if (o->version != FLUXCAL_FIT_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (!isfinite(o->field_nT) || !isfinite(o->noise_nT) || !isfinite(o->tolerance) ||
        !isfinite(o->unobservable_limit))
        return FLUXCAL_ERR_NONFINITE;
    if (o->field_nT < 0.0 || o->noise_nT < 0.0 || o->max_iterations == 0 ||
        !(o->tolerance > 0.0 && o->tolerance < 1.0) || !(o->unobservable_limit > 0.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return FLUXCAL_OK;
}

static void mirror_upper(double *a, size_t n)
{
    size_t i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < i; j++)
            a[i * n + j] = a[j * n + i];
}

/* One pass: validates the samples and gathers their mean and spread, and
 * the mean of the reference. */
static int scan_samples(size_t n, const double *raw, const double *reference, double mean[3],
                        double *spread, double *mean_reference)
{
    double sum[3] = {0.0, 0.0, 0.0}, sum_sq = 0.0, sum_ref = 0.0, mean_sq;
    size_t k;
    int i;
    for (k = 0; k < n; k++) {
        const double *r = raw + 3 * k;
        if (!isfinite(r[0]) || !isfinite(r[1]) || !isfinite(r[2]))
            return FLUXCAL_ERR_NONFINITE;
        if (reference) {
            if (!isfinite(reference[k]))
                return FLUXCAL_ERR_NONFINITE;
            if (!(reference[k] > 0.0))
                return FLUXCAL_ERR_BAD_REFERENCE;
            sum_ref += reference[k];
        }
        for (i = 0; i < 3; i++)
            sum[i] += r[i];
        sum_sq += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    }
    mean_sq = 0.0;
    for (i = 0; i < 3; i++) {
        mean[i] = sum[i] / (double)n;
        mean_sq += mean[i] * mean[i];
    }
    *spread = sqrt(fmax(sum_sq / (double)n - mean_sq, 0.0));
    *mean_reference = sum_ref / (double)n;
    return FLUXCAL_OK;
}

/* Sum of squared modulus residuals at x, optionally with the Gauss-Newton
 * normal equations J^T J (full) and J^T r. */
static double accumulate(const double x[NP], size_t n, const double *raw, const field_source *f,
                         double *jtj, double *jtr)
{
    fluxcal_params p;
    sensor_map m;
    double cost = 0.0;
    size_t k, i, j;
    fluxcal_params_from_vector(&p, x);
    sensor_map_from_params(&m, &p);
    if (jtj) {
        memset(jtj, 0, NP * NP * sizeof *jtj);
        memset(jtr, 0, NP * sizeof *jtr);
    }
    for (k = 0; k < n; k++) {
        double u[3], g[NP], norm, r;
        sensor_map_gradient(&m, raw + 3 * k, u, g);
        norm = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        r = norm - field_at(f, k);
        cost += r * r;
        if (jtj && norm > 0.0) {
            double inv = 1.0 / norm;
            for (i = 0; i < NP; i++)
                g[i] *= inv;
            for (i = 0; i < NP; i++) {
                double gi = g[i];
                jtr[i] += gi * r;
                for (j = i; j < NP; j++)
                    jtj[i * NP + j] += gi * g[j];
            }
        }
    }
    if (jtj)
        mirror_upper(jtj, NP);
    return cost;
}

static int valid_state(const double x[NP])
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

/* Solve the symmetric normal equations a theta = b (n unknowns, a
 * destroyed) by eigen-decomposition after scaling to unit diagonal.
 * Returns -1 when some combination of unknowns is not determined. */
static int solve_normal_equations(struct fit_workspace *ws, size_t n, double *a, const double *b,
                                  double *theta)
{
    double *d = ws->quad_scale, *v = ws->quad_evec, *e = ws->quad_eval;
    size_t i, j;
    column_scales(a, n, d);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            a[i * n + j] /= d[i] * d[j];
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

/* Closed-form start: the algebraic ellipsoid y^T Q y + g^T y = 1 in
 * coordinates y = (B2 - mean) / spread, least squares through its normal
 * equations, then scaled to the field. (With a free constant term instead
 * of the 1, a constant field makes Q = 0, g = 0 an exact solution.) Partial
 * coverage often fits a hyperboloid as well as an ellipsoid; then the
 * sphere q |y|^2 + g^T y = 1, whose normal equations are a fixed combination
 * of the same sums, gives the start. A per-sample reference enters only
 * through its mean here; the iterations use every value. Returns -1 when
 * neither surface is an ellipsoid. */
static int algebraic_start(struct fit_workspace *ws, size_t n, const double *raw,
                           const field_source *f, const double mean[3], double spread,
                           double x[NP])
{
    /* sphere unknown i collects ellipsoid unknowns sphere_of[i] */
    static const int sphere_of[NQ] = {0, 0, 0, -1, -1, -1, 1, 2, 3};
    double *ata = ws->quad_ata, *atb = ws->quad_atb;
    double theta[NQ], q[9], mean_target = 0.0;
    size_t k, i, j;

    memset(ata, 0, sizeof ws->quad_ata);
    memset(atb, 0, sizeof ws->quad_atb);
    for (k = 0; k < n; k++) {
        double y[3], fk = field_at(f, k) / spread, row[NQ];
        for (i = 0; i < 3; i++)
            y[i] = (raw[3 * k + i] - mean[i]) / spread;
        quadric_row9(y, row);
        mean_target += fk * fk;
        for (i = 0; i < NQ; i++) {
            atb[i] += row[i];
            for (j = i; j < NQ; j++)
                ata[i * NQ + j] += row[i] * row[j];
        }
    }
    mean_target /= (double)n;
    mirror_upper(ata, NQ);

    memset(ws->sphere_ata, 0, sizeof ws->sphere_ata);
    memset(ws->sphere_atb, 0, sizeof ws->sphere_atb);
    for (i = 0; i < NQ; i++) {
        if (sphere_of[i] < 0)
            continue;
        ws->sphere_atb[sphere_of[i]] += atb[i];
        for (j = 0; j < NQ; j++)
            if (sphere_of[j] >= 0)
                ws->sphere_ata[sphere_of[i] * NS + sphere_of[j]] += ata[i * NQ + j];
    }

    if (solve_normal_equations(ws, NQ, ata, atb, theta) == 0) {
        quadric_matrix(theta, q);
        if (fluxcal_params_from_quadric(q, theta + 6, -1.0, mean_target, mean, spread, x) == 0)
            return 0;
    }
    if (solve_normal_equations(ws, NS, ws->sphere_ata, ws->sphere_atb, theta) == 0) {
        memset(q, 0, sizeof q);
        q[0] = q[4] = q[8] = theta[0];
        if (fluxcal_params_from_quadric(q, theta + 1, -1.0, mean_target, mean, spread, x) == 0)
            return 0;
    }
    return -1;
}

/* The mean of |u_k| at x, and the mean distance of the readings from the
 * centre x puts them about (A K b, the reading of a zero field): the field
 * of a relative calibration. */
static void mean_moduli(const double x[NP], size_t n, const double *raw, double *corrected,
                        double *about_centre)
{
    fluxcal_params p;
    sensor_map m;
    double centre[3], zero[3] = {0.0, 0.0, 0.0}, sum_u = 0.0, sum_c = 0.0;
    size_t k;
    fluxcal_params_from_vector(&p, x);
    sensor_map_from_params(&m, &p);
    fluxcal_forward(&p, zero, centre);
    for (k = 0; k < n; k++) {
        const double *r = raw + 3 * k;
        double w[3], u[3], dx = r[0] - centre[0], dy = r[1] - centre[1], dz = r[2] - centre[2];
        sensor_map_correct(&m, r, w, u);
        sum_u += sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        sum_c += sqrt(dx * dx + dy * dy + dz * dz);
    }
    *corrected = sum_u / (double)n;
    *about_centre = sum_c / (double)n;
}

/* Scale the correction so the mean corrected modulus is `field`: u -> c u
 * means K -> K / c and b -> c b. */
static void rescale_to_field(double x[NP], double current_mean, double field)
{
    double c = field / current_mean;
    int i;
    for (i = 0; i < 3; i++) {
        x[i] *= c;
        x[3 + i] /= c;
    }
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
static void analyse(struct fit_workspace *ws, const double x[NP], double sigma, double field,
                    double limit, fluxcal_fit_result *res)
{
    double *h = ws->system, *d = ws->info_scale, *v = ws->info_evec, *e = ws->info_eval;
    double e_max, e_min, null_weight[NP];
    unsigned int mask = 0;
    size_t i, j, k;

    for (i = 0; i < NP; i++)
        if (!(ws->jtj[i * NP + i] > 0.0))
            mask |= FLUXCAL_PARAM_BIT(i);
    column_scales(ws->jtj, NP, d);
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++)
            h[i * NP + j] = ws->jtj[i * NP + j] / (d[i] * d[j]);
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
        res->stddev[i] = null_weight[i] > 1e-6 ? HUGE_VAL
                                               : sqrt(fmax(res->covariance[i * NP + i], 0.0));
    mask |= fluxcal_unobservable_mask(res->stddev, x, field, limit);
    res->unobservable = mask;
}

/* Residuals, sigma and the observability analysis of a result at x. */
static void assess(struct fit_workspace *ws, const fluxcal_fit_options *o, const double x[NP],
                   double cost, size_t n, double field, fluxcal_fit_result *result)
{
    double sigma = o->noise_nT > 0.0 ? o->noise_nT : sqrt(cost / (double)(n - NP));
    result->residual_rms_nT = sqrt(cost / (double)n);
    result->sigma_nT = sigma;
    analyse(ws, x, sigma, field, o->unobservable_limit, result);
}

/* Coverage as seen through x; on a refusal, the parameters are withheld. */
static int conclude(const double x[NP], size_t n, const double *raw, fluxcal_fit_result *result)
{
    fluxcal_params_from_vector(&result->params, x);
    if (fluxcal_coverage(&result->params, n, raw, &result->coverage) != FLUXCAL_OK)
        result->coverage = 0.0;
    if (result->unobservable != 0) {
        fluxcal_params_identity(&result->params);
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    return result->stop == FLUXCAL_STOP_MAX_ITERATIONS ? FLUXCAL_ERR_NO_CONVERGENCE : FLUXCAL_OK;
}

int fluxcal_fit(const fluxcal_fit_options *options, size_t n, const double *raw_nT,
                const double *reference_nT, void *workspace, size_t workspace_size,
                fluxcal_fit_result *result)
{
    fluxcal_fit_options defaults;
    const fluxcal_fit_options *o = options;
    struct fit_workspace *ws;
    field_source field;
    double mean[3], spread, mean_reference, x[NP], trial[NP], d[NP];
    double cost, lambda = 1e-3, lambda_growth = 2.0;
    fluxcal_params start;
    unsigned int iterations = 0;
    int stop = FLUXCAL_STOP_MAX_ITERATIONS, rc;
    size_t i;

    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version != FLUXCAL_FIT_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_fit_result_init(result, FLUXCAL_FIT_RESULT_VERSION);
    if (o == NULL) {
        fluxcal_fit_options_init(&defaults, FLUXCAL_FIT_OPTIONS_VERSION);
        o = &defaults;
    }
    rc = check_options(o);
    if (rc != FLUXCAL_OK)
        return rc;
    if (raw_nT == NULL && n > 0)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_fit_workspace_size());
    if (rc != FLUXCAL_OK)
        return rc;
    ws = (struct fit_workspace *)workspace;
    result->samples = n;
    if (n < FLUXCAL_FIT_MIN_SAMPLES) {
        result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    }
    rc = scan_samples(n, raw_nT, reference_nT, mean, &spread, &mean_reference);
    if (rc != FLUXCAL_OK)
        return rc;

    field.reference = reference_nT;
    if (reference_nT) {
        result->reference = FLUXCAL_REFERENCE_PER_SAMPLE;
        field.constant = mean_reference;
    } else if (o->field_nT > 0.0) {
        result->reference = FLUXCAL_REFERENCE_CONSTANT;
        field.constant = o->field_nT;
    } else {
        /* Fit the shape against the data's own spread, then fix the scale. */
        result->reference = FLUXCAL_REFERENCE_RELATIVE;
        field.constant = spread > 0.0 ? spread : 1.0;
    }
    if (!(spread > 1e-12 * (fabs(mean[0]) + fabs(mean[1]) + fabs(mean[2]) + field.constant))) {
        result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }

    if (algebraic_start(ws, n, raw_nT, &field, mean, spread, x) != 0) {
        /* No ellipsoid through the data: linearise at their centroid, so
         * the analysis can name what the attitudes leave undetermined. */
        fluxcal_params_identity(&start);
        for (i = 0; i < 3; i++)
            start.bias_nT[i] = mean[i];
        fluxcal_params_to_vector(&start, x);
    }
    if (result->reference == FLUXCAL_REFERENCE_RELATIVE) {
        double corrected;
        mean_moduli(x, n, raw_nT, &corrected, &field.constant);
        if (!(field.constant > 0.0) || !isfinite(field.constant) || !(corrected > 0.0)) {
            result->unobservable = FLUXCAL_PARAM_ALL;
            return FLUXCAL_ERR_UNOBSERVABLE;
        }
        rescale_to_field(x, corrected, field.constant);
    }
    result->field_nT = field.constant;
    {
        double identity[NP];
        fluxcal_params_identity(&start);
        fluxcal_params_to_vector(&start, identity);
        result->raw_rms_nT = sqrt(accumulate(identity, n, raw_nT, &field, NULL, NULL) / (double)n);
    }

    /* Degenerate attitudes show at the start already; iterating would only
     * wander along the undetermined directions, so judge them here, where
     * the linearisation is still the closed-form one (or the centroid). */
    cost = accumulate(x, n, raw_nT, &field, ws->jtj, ws->jtr);
    assess(ws, o, x, cost, n, field.constant, result);
    if (result->unobservable != 0)
        return conclude(x, n, raw_nT, result);

    /* Levenberg-Marquardt with Marquardt's diagonal scaling and Nielsen's
     * damping update, which steers along narrow valleys (partial coverage)
     * far better than fixed factors of ten. */
    while (iterations < o->max_iterations) {
        double predicted = 0.0, trial_cost = HUGE_VAL;
        column_scales(ws->jtj, NP, d);
        if (damped_step(ws, lambda, d) == 0) {
            for (i = 0; i < NP; i++) {
                size_t j;
                double jtj_step = 0.0;
                for (j = 0; j < NP; j++)
                    jtj_step += ws->jtj[i * NP + j] * ws->step[j];
                predicted -= ws->step[i] * (2.0 * ws->jtr[i] + jtj_step);
                trial[i] = x[i] + ws->step[i];
            }
            if (lambda <= 1e-3 && predicted <= 2.0 * o->tolerance * cost) {
                stop = FLUXCAL_STOP_SMALL_STEP;
                break;
            }
            if (valid_state(trial))
                trial_cost = accumulate(trial, n, raw_nT, &field, ws->trial_jtj, ws->trial_jtr);
        }
        if (trial_cost < cost && predicted > 0.0) {
            double reduction = cost - trial_cost, rho = reduction / predicted;
            double shrink = 1.0 - pow(2.0 * rho - 1.0, 3);
            memcpy(x, trial, sizeof x);
            memcpy(ws->jtj, ws->trial_jtj, sizeof ws->jtj);
            memcpy(ws->jtr, ws->trial_jtr, sizeof ws->jtr);
            cost = trial_cost;
            iterations++;
            lambda = fmax(lambda * fmax(shrink, 1.0 / 3.0), 1e-12);
            lambda_growth = 2.0;
            if (reduction <= 2.0 * o->tolerance * (cost + reduction)) {
                stop = FLUXCAL_STOP_SMALL_STEP;
                break;
            }
        } else {
            /* no usable step (unsolvable, outside the model, or uphill) */
            lambda *= lambda_growth;
            lambda_growth *= 2.0;
            if (lambda > 1e12) {
                stop = FLUXCAL_STOP_NO_IMPROVEMENT;
                break;
            }
        }
    }

    if (result->reference == FLUXCAL_REFERENCE_RELATIVE) {
        /* Pin the arbitrary overall scale: mean corrected modulus = field. */
        double current, unused;
        mean_moduli(x, n, raw_nT, &current, &unused);
        if (current > 0.0 && isfinite(current)) {
            rescale_to_field(x, current, field.constant);
            cost = accumulate(x, n, raw_nT, &field, ws->jtj, ws->jtr);
        }
    }

    result->iterations = iterations;
    result->stop = stop;
    assess(ws, o, x, cost, n, field.constant, result);
    return conclude(x, n, raw_nT, result);
}
