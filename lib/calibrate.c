/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

/* The parts a version 1 caller's structs hold. */
#define OPTIONS_V1_SIZE offsetof(fluxcal_calibrate_options, keep_outliers)
#define OPTIONS_V2_SIZE offsetof(fluxcal_calibrate_options, field_sigma_nT)
#define RESULT_V1_SIZE offsetof(fluxcal_calibrate_result, outliers)
#define RESULT_V2_SIZE offsetof(fluxcal_calibrate_result, model)

#define HELD_ANGLES (FLUXCAL_PARAM_BIT(6) | FLUXCAL_PARAM_BIT(7) | FLUXCAL_PARAM_BIT(8))
#define HELD_SCALES (FLUXCAL_PARAM_BIT(3) | FLUXCAL_PARAM_BIT(4) | FLUXCAL_PARAM_BIT(5))

const char *fluxcal_model_name(int model)
{
    static const char *const names[] = {"full",     "diagonal", "offsets", "planar-x",
                                        "planar-y", "planar-z", "auto"};
    return model >= 0 && model <= FLUXCAL_MODEL_AUTO ? names[model] : NULL;
}

unsigned int fluxcal_model_held(int model)
{
    switch (model) {
    case FLUXCAL_MODEL_FULL:
    case FLUXCAL_MODEL_AUTO:
        return 0;
    case FLUXCAL_MODEL_DIAGONAL:
        return HELD_ANGLES;
    case FLUXCAL_MODEL_OFFSETS:
        return HELD_ANGLES | HELD_SCALES;
    case FLUXCAL_MODEL_PLANAR_X: /* alpha (x-y) and beta (x-z) tie x in */
        return FLUXCAL_PARAM_BIT(FLUXCAL_P_BX) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KX) |
               FLUXCAL_PARAM_BIT(FLUXCAL_P_ALPHA) | FLUXCAL_PARAM_BIT(FLUXCAL_P_BETA);
    case FLUXCAL_MODEL_PLANAR_Y: /* alpha (x-y) and gamma (y-z) */
        return FLUXCAL_PARAM_BIT(FLUXCAL_P_BY) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KY) |
               FLUXCAL_PARAM_BIT(FLUXCAL_P_ALPHA) | FLUXCAL_PARAM_BIT(FLUXCAL_P_GAMMA);
    case FLUXCAL_MODEL_PLANAR_Z: /* beta (x-z) and gamma (y-z) */
        return FLUXCAL_PARAM_BIT(FLUXCAL_P_BZ) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KZ) |
               FLUXCAL_PARAM_BIT(FLUXCAL_P_BETA) | FLUXCAL_PARAM_BIT(FLUXCAL_P_GAMMA);
    default:
        return FLUXCAL_PARAM_ALL;
    }
}

int fluxcal_calibrate_options_init(fluxcal_calibrate_options *options, unsigned int version)
{
    fluxcal_fit_options fit;
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_CALIBRATE_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_fit_options_init(&fit, FLUXCAL_FIT_OPTIONS_VERSION);
    memset(options, 0,
           version == 1   ? OPTIONS_V1_SIZE
           : version == 2 ? OPTIONS_V2_SIZE
                          : sizeof *options);
    options->version = version;
    options->method = FLUXCAL_METHOD_BATCH;
    options->max_iterations = fit.max_iterations;
    options->tolerance = fit.tolerance;
    options->unobservable_limit = fit.unobservable_limit;
    options->coverage_warning = 0.5;
    options->consistency_limit = 1.5;
    return FLUXCAL_OK;
}

int fluxcal_calibrate_result_init(fluxcal_calibrate_result *result, unsigned int version)
{
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0,
           version == 1   ? RESULT_V1_SIZE
           : version == 2 ? RESULT_V2_SIZE
                          : sizeof *result);
    result->version = version;
    fluxcal_params_identity(&result->params);
    if (version >= 2)
        result->correlation_widening = 1.0;
    if (version >= 3)
        result->determinable_model = -1;
    return FLUXCAL_OK;
}

/* The filter is followed by the histogram its robust re-run needs. */
size_t fluxcal_calibrate_workspace_size(void)
{
    size_t fit = fluxcal_fit_workspace_size();
    size_t ekf = FLUXCAL_ALIGN_UP(fluxcal_ekf_workspace_size()) +
                 FLUXCAL_ALIGN_UP(FLUXCAL_HISTOGRAM_BINS * sizeof(size_t));
    return fit > ekf ? fit : ekf;
}

int fluxcal_figures_init(fluxcal_figures *figures, unsigned int version)
{
    if (figures == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_FIGURES_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(figures, 0, sizeof *figures);
    figures->version = version;
    return FLUXCAL_OK;
}

/* |v| without overflow or underflow on the way: the plain expression where
 * it is exact enough, scaled by the largest component outside that range.
 * HUGE_VAL when the modulus itself is beyond the doubles. */
static double modulus(const double v[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2]))), a, b, c;
    if (m > 1e-150 && m < 1e150)
        return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (m == 0.0)
        return 0.0;
    a = v[0] / m;
    b = v[1] / m;
    c = v[2] / m;
    return m * sqrt(a * a + b * b + c * c);
}

static int usable_sample(const double *raw, const double *reference, size_t k)
{
    return fluxcal_all_finite(raw + 3 * k, 3) && isfinite(modulus(raw + 3 * k)) &&
           (reference == NULL || (isfinite(reference[k]) && reference[k] > 0.0));
}

/* The figures over the usable samples (all of them, unless skip_unusable
 * lets the filter's refusals pass). The sums run in sample order; when one
 * overflows, a second pass sums the residuals scaled by the largest. */
static int figures_over(const fluxcal_params *params, size_t n, const double *raw,
                        const double *reference, double field, int skip_unusable,
                        fluxcal_figures *fig)
{
    fluxcal_params identity;
    sensor_map m;
    double largest_before = 0.0, largest_after = 0.0;
    size_t k, used = 0;
    int pass;
    sensor_map_from_params(&m, params);
    for (pass = 0; pass < 2; pass++) {
        double before = 0.0, after = 0.0, ref_sum = 0.0;
        double scale_b = pass && largest_before > 0.0 ? largest_before : 1.0;
        double scale_a = pass && largest_after > 0.0 ? largest_after : 1.0;
        used = 0;
        for (k = 0; k < n; k++) {
            const double *b = raw + 3 * k;
            double w[3], u[3], ref, eb, ea;
            if (!usable_sample(raw, reference, k)) {
                if (!skip_unusable)
                    return reference != NULL && isfinite(reference[k]) && fluxcal_all_finite(b, 3)
                               ? FLUXCAL_ERR_BAD_REFERENCE
                               : FLUXCAL_ERR_NONFINITE;
                continue;
            }
            ref = reference != NULL ? reference[k] : field;
            sensor_map_correct(&m, b, w, u);
            if (!isfinite(modulus(u))) { /* the correction overflows */
                if (!skip_unusable)
                    return FLUXCAL_ERR_NONFINITE;
                continue;
            }
            eb = (modulus(b) - ref) / scale_b;
            ea = (modulus(u) - ref) / scale_a;
            before += eb * eb;
            after += ea * ea;
            largest_before = fmax(largest_before, fabs(eb));
            largest_after = fmax(largest_after, fabs(ea));
            ref_sum += pass ? ref / (double)n : ref;
            used++;
        }
        if (used == 0)
            return FLUXCAL_ERR_NONFINITE;
        fig->raw_rms_nT = scale_b * sqrt(before / (double)used);
        fig->residual_rms_nT = scale_a * sqrt(after / (double)used);
        fig->field_nT = reference == NULL ? field
                        : pass            ? ref_sum * ((double)n / (double)used)
                                          : ref_sum / (double)used;
        if (isfinite(fig->raw_rms_nT) && isfinite(fig->residual_rms_nT) && isfinite(fig->field_nT))
            break;
    }
    fluxcal_params_identity(&identity);
    fluxcal_coverage(&identity, n, raw, &fig->coverage_raw);
    fluxcal_coverage(params, n, raw, &fig->coverage);
    return FLUXCAL_OK;
}

int fluxcal_evaluate(const fluxcal_params *params, size_t n, const double *raw_nT,
                     const double *reference_nT, double field_nT, fluxcal_figures *figures)
{
    int rc;
    if (figures == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (figures->version != FLUXCAL_FIGURES_VERSION)
        return FLUXCAL_ERR_VERSION;
    rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n == 0 || raw_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (reference_nT == NULL) {
        if (!isfinite(field_nT))
            return FLUXCAL_ERR_NONFINITE;
        if (!(field_nT > 0.0))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    }
    return figures_over(params, n, raw_nT, reference_nT, field_nT, 0, figures);
}

/* The caller's options as a current struct: an older version's struct is
 * read only up to its size, with the later versions' defaults after it. */
static int read_options(const fluxcal_calibrate_options *in, fluxcal_calibrate_options *o)
{
    if (in->version == 1 || in->version == 2) {
        fluxcal_calibrate_options_init(o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        memcpy(o, in, in->version == 1 ? OPTIONS_V1_SIZE : OPTIONS_V2_SIZE);
        o->version = FLUXCAL_CALIBRATE_OPTIONS_VERSION;
    } else if (in->version == FLUXCAL_CALIBRATE_OPTIONS_VERSION) {
        *o = *in;
    } else {
        return FLUXCAL_ERR_VERSION;
    }
    if (!isfinite(o->outlier_sigmas))
        return FLUXCAL_ERR_NONFINITE;
    if (!isfinite(o->field_nT) || !isfinite(o->noise_nT) || !isfinite(o->reference_noise_nT) ||
        !isfinite(o->tolerance) || !isfinite(o->unobservable_limit) ||
        !isfinite(o->coverage_warning) || !isfinite(o->consistency_limit) ||
        !isfinite(o->field_sigma_nT))
        return FLUXCAL_ERR_NONFINITE;
    if (o->method != FLUXCAL_METHOD_BATCH && o->method != FLUXCAL_METHOD_EKF)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (fluxcal_model_held(o->model) == FLUXCAL_PARAM_ALL ||
        (o->method == FLUXCAL_METHOD_EKF && o->model != FLUXCAL_MODEL_FULL &&
         o->model != FLUXCAL_MODEL_AUTO))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->field_nT < 0.0 || o->noise_nT < 0.0 || o->reference_noise_nT < 0.0 ||
        o->field_sigma_nT < 0.0 || o->coverage_warning < 0.0 || !(o->consistency_limit > 1.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    /* max_iterations, tolerance, unobservable_limit, keep_outliers and
     * outlier_sigmas: fluxcal_fit's checks */
    return FLUXCAL_OK;
}

/* The uncertainty of the constant field as |B| at the site, in the
 * covariance: the fit scales the corrected field to the field it is given,
 * so a field off by e moves x along v = (b, -k, 0) by e / |B|. */
static void add_field_uncertainty(const fluxcal_calibrate_options *o, fluxcal_calibrate_result *r)
{
    double x[9], v[9], share;
    int i, j;
    if (!(o->field_sigma_nT > 0.0) || r->reference != FLUXCAL_REFERENCE_CONSTANT)
        return;
    share = o->field_sigma_nT / r->field_nT;
    fluxcal_params_to_vector(&r->params, x);
    for (i = 0; i < 9; i++)
        v[i] = i < 3 ? x[i] : i < 6 ? -x[i] : 0.0;
    for (i = 0; i < 9; i++) {
        for (j = 0; j < 9; j++)
            r->covariance[9 * i + j] += share * share * v[i] * v[j];
        r->stddev[i] = hypot(r->stddev[i], share * v[i]);
    }
}

/* The covariance times variance (the 1-sigma values times its root), held
 * to the observability rule again: a refusal when it then says nothing. */
static int widen(const fluxcal_calibrate_options *o, fluxcal_calibrate_result *r, double variance)
{
    double x[9];
    int i;
    if (variance != 1.0) {
        for (i = 0; i < 81; i++)
            r->covariance[i] *= variance;
        for (i = 0; i < 9; i++)
            r->stddev[i] *= sqrt(variance);
    }
    fluxcal_params_to_vector(&r->params, x);
    r->unobservable = fluxcal_unobservable_mask(r->stddev, x, r->field_nT, o->unobservable_limit);
    if (r->unobservable == 0 && fluxcal_all_finite(r->covariance, 81))
        return FLUXCAL_OK;
    if (r->unobservable == 0)
        r->unobservable = FLUXCAL_PARAM_ALL;
    fluxcal_params_identity(&r->params);
    return FLUXCAL_ERR_UNOBSERVABLE;
}

/* Whether a usable reading, corrected to u, is an outlier: its modulus
 * residual exceeds limit (fit.h's rule, sensor_map.h). */
static int outlier_under(const double u[3], double field, double limit)
{
    return beyond_limit(sensor_map_modulus(u) - field, limit);
}

/* The filter's covariance assumes its noise estimate. Its final estimate's
 * modulus residuals must not be larger than that noise allows (the batch
 * fit's sigma is its residuals' by construction). Readings beyond the
 * filter's gate (8 sigma) are left out, as the filter left them out, and
 * are its outliers; if more than a quarter lie there, the estimate does not
 * describe the readings, all of them count and none is an outlier. Beyond 1.25 times the noise, the
 * covariance is widened to the residuals, the filter is said to be
 * inconsistent, and the observability rule is applied again. */
static int widen_to_residuals(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                              const double *reference, fluxcal_calibrate_result *r)
{
    sensor_map m;
    double sum = 0.0, ratio, limit = 8.0 * r->sigma_nT;
    size_t k, inside = 0, usable = 0;
    if (!(r->sigma_nT > 0.0))
        return FLUXCAL_OK;
    sensor_map_from_params(&m, &r->params);
    r->outlier_limit_nT = r->outlier_run_limit_nT = limit;
    for (k = 0; k < n; k++) {
        double w[3], u[3], e, field = reference != NULL ? reference[k] : r->field_nT;
        if (!usable_sample(raw, reference, k))
            continue;
        sensor_map_correct(&m, raw + 3 * k, w, u);
        r->outliers += (size_t)outlier_under(u, field, limit);
        e = modulus(u) - field;
        if (!isfinite(e))
            continue;
        usable++;
        if (fabs(e) <= limit) {
            sum += e * e;
            inside++;
        }
    }
    if (fluxcal_too_many_outliers(usable - inside, usable) || inside == 0) {
        r->outliers = 0;
        r->outlier_limit_nT = r->outlier_run_limit_nT = 0.0;
        ratio = r->residual_rms_nT / r->sigma_nT;
    } else {
        ratio = sqrt(sum / (double)inside) / r->sigma_nT;
    }
    if (ratio <= 1.25)
        return FLUXCAL_OK;
    r->sigma_nT *= ratio;
    r->warnings |= FLUXCAL_WARN_INCONSISTENT;
    return widen(o, r, ratio * ratio);
}

/* Readings identical to the one before them, reference included. */
static size_t repeats(size_t n, const double *raw, const double *reference)
{
    size_t k, count = 0;
    for (k = 1; k < n; k++)
        if (raw[3 * k] == raw[3 * k - 3] && raw[3 * k + 1] == raw[3 * k - 2] &&
            raw[3 * k + 2] == raw[3 * k - 1] &&
            (reference == NULL || reference[k] == reference[k - 1]))
            count++;
    return count;
}

/* The widening calibrate.h describes, and the observability rule on the
 * result. */
/* Readings cut into this many stretches for the correlation's sandwich:
 * enough that its noise stays near 1 / sqrt(CORRELATION_BLOCKS) for white
 * residuals, few enough that a stretch outlasts a hand-turned sensor's
 * drift through its attitudes. */
#define CORRELATION_BLOCKS 4
#define CORRELATION_EVIDENCE 2.08
#define CORRELATION_WARNING 7.03

static double free_parameters(unsigned int held)
{
    double count = 9.0;
    int i;
    for (i = 0; i < 9; i++)
        count -= (held & FLUXCAL_PARAM_BIT(i)) != 0;
    return count;
}

/* The jackknife (fit.c) at the result: each parameter's jackknife variance
 * over the result's (factor), and over what the jackknife comes to for
 * white residuals (evidence). */
static void correlation_factors(size_t n, const double *raw, const double *reference,
                                const fluxcal_calibrate_result *r, double factor[9],
                                double evidence[9])
{
    int batch = r->method == FLUXCAL_METHOD_BATCH, i;
    double variance[9];
    fluxcal_block_jackknife(
        &r->params, n, raw, reference, r->field_nT, batch ? r->outlier_limit_nT : 0.0,
        batch ? r->outlier_run_limit_nT : 0.0, r->held, CORRELATION_BLOCKS, variance, evidence);
    for (i = 0; i < 9; i++) {
        double white = r->covariance[10 * i];
        factor[i] = r->held & FLUXCAL_PARAM_BIT(i)       ? 1.0
                    : white > 0.0 && !isnan(variance[i]) ? variance[i] / white
                                                         : HUGE_VAL;
        if (isnan(evidence[i]))
            evidence[i] = HUGE_VAL;
    }
}

/* The widening calibrate.h describes, the observability rule on the
 * result, and then the jackknife's: readings that repeat are correlated
 * readings, so the repeats' factor comes out of the jackknife's before it is
 * judged and applied, and what is left comes after the rule (it says how
 * well the noise averages out, not what the attitudes determine). With
 * CORRELATION_BLOCKS stretches each evidence ratio has 3 degrees of freedom
 * (chi^2_3 / 3 for white residuals): one below its 90 % point is no
 * evidence, and widening by it would only make white-noise fits look worse
 * than they are; beyond its 99.99 % point it is a warning. */
static int widen_for_information(const fluxcal_calibrate_options *o, size_t taken, double dof,
                                 const double correlation[9], const double evidence[9],
                                 fluxcal_calibrate_result *r)
{
    /* the filter's refusals may hold repeats too: the repeats among the
     * readings taken in are estimated pro rata */
    double repeated = (double)r->repeated * (double)taken / (double)r->samples;
    double variance = 1.0, beyond[9];
    int i, j, rc, strong = 0;
    /* the noise estimate counted the repeats' residuals as degrees of
     * freedom too: (taken - 9) / (taken - repeats - 9) undoes both */
    if (repeated > 0.0 && (double)taken - repeated > 9.0)
        variance = ((double)taken - 9.0) / ((double)taken - repeated - 9.0);
    else if (repeated > 0.0)
        variance = HUGE_VAL;
    r->correlation_widening = 1.0;
    for (i = 0; i < 9; i++) {
        beyond[i] = evidence[i] / variance > CORRELATION_EVIDENCE
                        ? sqrt(fmax(correlation[i] / variance, 1.0))
                        : 1.0;
        r->correlation_widening = fmax(r->correlation_widening, beyond[i]);
        if (evidence[i] / variance > CORRELATION_WARNING)
            strong = 1;
    }
    if (o->noise_nT == 0.0) {
        double t;
        r->noise_dof = fmax(dof - repeated, 0.0);
        t = fluxcal_dof_widening(r->noise_dof);
        variance *= t * t;
    }
    if (r->repeated >= 2 && 20 * r->repeated > r->samples)
        r->warnings |= FLUXCAL_WARN_REPEATED;
    rc = widen(o, r, variance);
    if (rc != FLUXCAL_OK)
        return rc;
    for (i = 0; i < 9; i++) {
        for (j = 0; j < 9; j++)
            r->covariance[i * 9 + j] *= beyond[i] * beyond[j];
        r->stddev[i] *= beyond[i];
        if (!isfinite(r->stddev[i]))
            r->unobservable |= FLUXCAL_PARAM_BIT(i);
    }
    if (r->unobservable != 0) {
        /* one stretch of the readings holds all there is on these */
        fluxcal_params_identity(&r->params);
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    if (strong)
        r->warnings |= FLUXCAL_WARN_CORRELATED;
    return FLUXCAL_OK;
}

static int run_batch(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                     const double *reference, void *ws, size_t ws_size,
                     fluxcal_calibrate_result *res)
{
    fluxcal_fit_options fo;
    fluxcal_fit_result fr;
    int rc;
    fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
    fo.field_nT = reference != NULL ? 0.0 : o->field_nT;
    fo.noise_nT = o->noise_nT;
    fo.max_iterations = o->max_iterations;
    fo.tolerance = o->tolerance;
    fo.unobservable_limit = o->unobservable_limit;
    fo.keep_outliers = o->keep_outliers;
    fo.outlier_sigmas = o->outlier_sigmas;
    fo.held = res->held;
    fluxcal_fit_result_init(&fr, FLUXCAL_FIT_RESULT_VERSION);
    rc = fluxcal_fit(&fo, n, raw, reference, ws, ws_size, &fr);
    res->params = fr.params;
    memcpy(res->covariance, fr.covariance, sizeof fr.covariance);
    memcpy(res->stddev, fr.stddev, sizeof fr.stddev);
    /* The fit's own figures are the ones figures_over would compute (the
     * same corrections, sums and order), so they are taken as they are. */
    res->raw_rms_nT = fr.raw_rms_nT;
    res->residual_rms_nT = fr.residual_rms_nT;
    res->sigma_nT = fr.sigma_nT;
    res->field_nT = fr.field_nT;
    res->condition = fr.condition;
    res->coverage = fr.coverage;
    res->iterations = fr.iterations;
    res->stop = fr.stop;
    res->unobservable = fr.unobservable;
    res->outliers = fr.outliers;
    res->outlier_limit_nT = fr.outlier_limit_nT;
    res->outlier_run_limit_nT = fr.outlier_run_limit_nT;
    return rc;
}

/* Reduced models, richest first: the attitudes that leave the full model
 * undetermined may still determine one of these. */
static const int reduced_models[] = {FLUXCAL_MODEL_DIAGONAL, FLUXCAL_MODEL_PLANAR_Z,
                                     FLUXCAL_MODEL_PLANAR_X, FLUXCAL_MODEL_PLANAR_Y,
                                     FLUXCAL_MODEL_OFFSETS};

/* The batch fit of the model asked for, or for auto the richest the
 * attitudes determine. When the model asked for is refused as
 * undetermined, the reduced models that hold more are tried for the
 * message's sake (determinable_model), and none of their figures stay. */
static int run_models(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                      const double *reference, void *ws, size_t ws_size,
                      fluxcal_calibrate_result *res)
{
    fluxcal_calibrate_result trial;
    int model = o->model == FLUXCAL_MODEL_AUTO ? FLUXCAL_MODEL_FULL : o->model, rc;
    size_t i;
    res->model = model;
    res->held = fluxcal_model_held(model);
    rc = run_batch(o, n, raw, reference, ws, ws_size, res);
    res->determinable_model = rc == FLUXCAL_ERR_UNOBSERVABLE ? -1 : model;
    if (rc != FLUXCAL_ERR_UNOBSERVABLE)
        return rc;
    for (i = 0; i < sizeof reduced_models / sizeof reduced_models[0]; i++) {
        unsigned int held = fluxcal_model_held(reduced_models[i]);
        int trial_rc;
        if ((held & res->held) != res->held || held == res->held)
            continue; /* not a reduction of the model asked for */
        trial = *res;
        trial.model = reduced_models[i];
        trial.held = held;
        trial_rc = run_batch(o, n, raw, reference, ws, ws_size, &trial);
        if (trial_rc == FLUXCAL_ERR_UNOBSERVABLE)
            continue;
        if (o->model == FLUXCAL_MODEL_AUTO) {
            *res = trial;
            res->determinable_model = trial.model;
            return trial_rc;
        }
        res->determinable_model = trial.model;
        return rc;
    }
    return rc;
}

/* What the filter's re-run leaves out: what the batch fit would set aside
 * under params (fit.h). */
typedef struct skip_rule {
    fluxcal_params params;
    double field, limit, run_limit;
} skip_rule;

/* The filter over the readings in order, leaving out (and counting in
 * *skipped) those skip sets aside when it is not NULL. */
static int filter_pass(const fluxcal_ekf_options *eo, size_t n, const double *raw,
                       const double *reference, void *ws, size_t ws_size, const skip_rule *skip,
                       size_t *skipped, fluxcal_ekf **ekf)
{
    size_t k = 0, next = n, end = n, scanned = 0, run;
    int rc = fluxcal_ekf_init(ws, ws_size, eo, ekf);
    *skipped = 0;
    while (rc == FLUXCAL_OK && k < n) {
        if (skip != NULL)
            next = fluxcal_next_outlier(&skip->params, n, raw, reference, skip->field, skip->limit,
                                        skip->run_limit, k, &scanned, &end, &run);
        rc = fluxcal_ekf_update_n(*ekf, next - k, raw + 3 * k,
                                  reference != NULL ? reference + k : NULL, NULL);
        *skipped += end - next;
        k = end;
    }
    return rc;
}

/* The readings `now` sets aside that `before` (NULL: none) did not; in
 * *in_runs, how many of all it sets aside are in their runs themselves. */
static size_t newly_set_aside(const skip_rule *now, const skip_rule *before, size_t n,
                              const double *raw, const double *reference, size_t *in_runs)
{
    size_t from = 0, next, end, k, count = 0, was = n, was_end = n, scanned = 0, was_scanned = 0;
    size_t run, was_run;
    *in_runs = 0;
    if (before != NULL)
        was = fluxcal_next_outlier(&before->params, n, raw, reference, before->field, before->limit,
                                   before->run_limit, 0, &was_scanned, &was_end, &was_run);
    while ((next = fluxcal_next_outlier(&now->params, n, raw, reference, now->field, now->limit,
                                        now->run_limit, from, &scanned, &end, &run)) < n) {
        for (k = next; k < end; k++) {
            while (k >= was_end && was < n)
                was = fluxcal_next_outlier(&before->params, n, raw, reference, before->field,
                                           before->limit, before->run_limit, was_end, &was_scanned,
                                           &was_end, &was_run);
            count += !(k >= was && k < was_end);
        }
        *in_runs += run;
        from = end;
    }
    return count;
}

static int run_ekf(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                   const double *reference, void *ws, size_t ws_size, fluxcal_calibrate_result *res)
{
    fluxcal_ekf_options eo;
    fluxcal_ekf_stats stats;
    fluxcal_figures fig;
    fluxcal_ekf *ekf;
    double x[9], unit = o->field_nT;
    double level = fluxcal_outlier_level(o->keep_outliers, o->outlier_sigmas, n);
    size_t *histogram =
        (size_t *)(void *)((char *)ws + FLUXCAL_ALIGN_UP(fluxcal_ekf_workspace_size()));
    size_t skipped, k, usable = 0, crowd = 0;
    skip_rule skip[2];
    int i, rc, measured, pass;
    if (reference != NULL) {
        for (unit = 0.0, k = 0; k < n; k++)
            if (usable_sample(raw, reference, k)) {
                unit += reference[k];
                usable++;
            }
        unit = usable > 0 ? unit / (double)usable : 0.0;
    }
    fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION);
    eo.field_nT = reference != NULL ? 0.0 : o->field_nT;
    eo.reference_noise_nT = o->reference_noise_nT;
    if (o->noise_nT > 0.0) {
        for (i = 0; i < 3; i++)
            eo.noise_nT[i] = o->noise_nT;
        eo.estimate_noise = 0;
    }
    rc = filter_pass(&eo, n, raw, reference, ws, ws_size, NULL, &skipped, &ekf);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    for (pass = 0; rc == FLUXCAL_OK && pass < 4 && level != HUGE_VAL; pass++) {
        /* Readings the batch fit would set aside under the filter's
         * estimate, taken in anyway before it had a solve to gate them by,
         * are in its statistics for good (and may have pulled it so far
         * that they pass its gate): the readings are here, so run it again
         * without them, until it took in none. */
        skip_rule *now = &skip[pass % 2];
        size_t fresh, total;
        fluxcal_ekf_get_stats(ekf, &stats);
        if (!stats.has_estimate)
            break;
        fluxcal_ekf_estimate(ekf, &now->params);
        now->field = unit;
        now->limit = fluxcal_robust_limit(&now->params, n, raw, reference, unit, level, histogram);
        /* the first estimate may be pulled far enough that whole stretches
         * of good readings lie beyond the run limit: runs only from then on */
        now->run_limit = pass > 0 ? fluxcal_run_limit(now->limit, level) : now->limit;
        fresh = newly_set_aside(now, pass > 0 ? &skip[(pass + 1) % 2] : NULL, n, raw, reference,
                                &total);
        if (fluxcal_too_many_outliers(total, n)) {
            crowd = total; /* the batch fit's refusal, on the filter's estimate */
            break;
        }
        if (fresh == 0)
            break;
        rc = filter_pass(&eo, n, raw, reference, ws, ws_size, now, &skipped, &ekf);
    }
    if (rc != FLUXCAL_OK)
        return rc;
    fluxcal_ekf_estimate(ekf, &res->params);
    fluxcal_ekf_covariance(ekf, res->covariance);
    fluxcal_ekf_get_stats(ekf, &stats);
    if (crowd == 0 && fluxcal_too_many_outliers(stats.gated + skipped, n))
        crowd = stats.gated + skipped; /* its gate and the re-run left out as many */
    if (crowd == 0 && stats.has_estimate) {
        /* a compromise between two populations looks like noise to the
         * filter; the batch fit's concentration, from its estimate, tells */
        fluxcal_params estimate = res->params;
        size_t beyond;
        /* (the filter is done with: its workspace becomes the fit's) */
        beyond = fluxcal_majority_outliers(&estimate, n, raw, reference, unit, level, ws);
        if (fluxcal_too_many_outliers(beyond, n))
            crowd = beyond;
    }
    stats.refused += skipped;
    for (i = 0; i < 9; i++)
        res->stddev[i] = sqrt(fmax(res->covariance[10 * i], 0.0));
    res->sigma_nT = stats.sigma_nT;
    res->noise_dof = stats.dof;
    res->refused = stats.refused;
    res->handover = stats.handover;
    res->consistency = stats.consistency;
    /* The figures over the readings the filter could look at; the field
     * among them is the one the observability rule judges by. */
    measured = figures_over(&res->params, n, raw, reference, o->field_nT, 1, &fig) == FLUXCAL_OK;
    if (measured) {
        res->raw_rms_nT = fig.raw_rms_nT;
        res->residual_rms_nT = fig.residual_rms_nT;
        res->field_nT = fig.field_nT;
        res->coverage_raw = fig.coverage_raw;
        res->coverage = fig.coverage;
    }
    fluxcal_params_to_vector(&res->params, x);
    res->unobservable =
        measured && stats.has_estimate && stats.accepted >= FLUXCAL_FIT_MIN_SAMPLES
            ? fluxcal_unobservable_mask(res->stddev, x, res->field_nT, o->unobservable_limit)
            : FLUXCAL_PARAM_ALL;
    if (stats.refused > 0)
        res->warnings |= FLUXCAL_WARN_REFUSED;
    if (stats.stage != FLUXCAL_EKF_STAGE_PAPER)
        res->warnings |= FLUXCAL_WARN_NO_HANDOVER;
    /* The mean of m normalised squared innovations has a standard error of
     * sqrt(2 / m) for a consistent filter: a departure must be both outside
     * the limits and beyond four of those to be called one. */
    if (stats.consistency_samples > 0 &&
        !(stats.consistency <= o->consistency_limit &&
          stats.consistency >= 1.0 / o->consistency_limit) &&
        fabs(stats.consistency - 1.0) > 4.0 * sqrt(2.0 / (double)stats.consistency_samples))
        res->warnings |= FLUXCAL_WARN_INCONSISTENT;
    if (res->unobservable != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    if (crowd > 0) {
        res->outliers = crowd;
        return FLUXCAL_ERR_OUTLIERS;
    }
    return widen_to_residuals(o, n, raw, reference, res);
}

static int calibrate_run(const fluxcal_calibrate_options *o, size_t n, const double *raw_nT,
                         const double *reference_nT, void *workspace, size_t workspace_size,
                         fluxcal_calibrate_result *result)
{
    fluxcal_figures fig;
    fluxcal_params identity;
    double correlation[9], evidence[9];
    int rc;

    result->method = o->method;
    result->samples = n;
    result->reference = reference_nT != NULL ? FLUXCAL_REFERENCE_PER_SAMPLE
                        : o->field_nT > 0.0  ? FLUXCAL_REFERENCE_CONSTANT
                                             : FLUXCAL_REFERENCE_RELATIVE;
    if (n < FLUXCAL_FIT_MIN_SAMPLES) {
        result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    }
    if (o->method == FLUXCAL_METHOD_EKF && result->reference == FLUXCAL_REFERENCE_RELATIVE)
        return FLUXCAL_ERR_NO_FIELD;
    if (result->reference == FLUXCAL_REFERENCE_RELATIVE)
        result->warnings |= FLUXCAL_WARN_RELATIVE;

    result->model = FLUXCAL_MODEL_FULL;
    rc = o->method == FLUXCAL_METHOD_EKF
             ? run_ekf(o, n, raw_nT, reference_nT, workspace, workspace_size, result)
             : run_models(o, n, raw_nT, reference_nT, workspace, workspace_size, result);
    if (o->method == FLUXCAL_METHOD_EKF && rc != FLUXCAL_ERR_UNOBSERVABLE)
        result->determinable_model = FLUXCAL_MODEL_FULL;
    fluxcal_params_identity(&identity);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE || rc == FLUXCAL_ERR_OUTLIERS) {
        fluxcal_params_identity(&result->params);
        fluxcal_coverage(&identity, n, raw_nT, &result->coverage_raw);
        return rc;
    }
    if (rc != FLUXCAL_OK)
        return rc;

    /* The batch fit's figures, unless they overflowed (readings of absurd
     * size): then figures_over's, which do not. */
    if (o->method == FLUXCAL_METHOD_BATCH) {
        if (isfinite(result->raw_rms_nT) && isfinite(result->residual_rms_nT)) {
            fluxcal_coverage(&identity, n, raw_nT, &result->coverage_raw);
        } else if (figures_over(&result->params, n, raw_nT, reference_nT, result->field_nT, 0,
                                &fig) == FLUXCAL_OK) {
            result->raw_rms_nT = fig.raw_rms_nT;
            result->residual_rms_nT = fig.residual_rms_nT;
            result->field_nT = fig.field_nT;
            result->coverage_raw = fig.coverage_raw;
            result->coverage = fig.coverage;
        } else {
            result->unobservable = FLUXCAL_PARAM_ALL;
            fluxcal_params_identity(&result->params);
            return FLUXCAL_ERR_UNOBSERVABLE;
        }
    }
    result->repeated = repeats(n, raw_nT, reference_nT);
    if (result->outliers > 0)
        result->warnings |= FLUXCAL_WARN_OUTLIERS;
    correlation_factors(n, raw_nT, reference_nT, result, correlation, evidence);
    if (widen_for_information(o, n - result->refused,
                              o->method == FLUXCAL_METHOD_EKF
                                  ? result->noise_dof
                                  : (double)(n - result->outliers) - free_parameters(result->held),
                              correlation, evidence, result) != FLUXCAL_OK)
        return FLUXCAL_ERR_UNOBSERVABLE;
    add_field_uncertainty(o, result);
    if (result->held != 0)
        result->warnings |= FLUXCAL_WARN_REDUCED;
    if (result->coverage < o->coverage_warning)
        result->warnings |= FLUXCAL_WARN_LOW_COVERAGE;
    if (o->noise_nT > 0.0 && result->residual_rms_nT > 2.0 * o->noise_nT)
        result->warnings |= FLUXCAL_WARN_NOISE_ABOVE_SIGMA;
    return FLUXCAL_OK;
}

int fluxcal_calibrate(const fluxcal_calibrate_options *options, size_t n, const double *raw_nT,
                      const double *reference_nT, void *workspace, size_t workspace_size,
                      fluxcal_calibrate_result *result)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result full;
    unsigned int version;
    int rc;

    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    version = result->version;
    if (version < 1 || version > FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_calibrate_result_init(&full, FLUXCAL_CALIBRATE_RESULT_VERSION);
    if (options == NULL)
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    rc = options != NULL ? read_options(options, &o) : FLUXCAL_OK;
    if (rc == FLUXCAL_OK && raw_nT == NULL && n > 0)
        rc = FLUXCAL_ERR_INVALID_ARGUMENT;
    if (rc == FLUXCAL_OK)
        rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_calibrate_workspace_size());
    if (rc == FLUXCAL_OK)
        rc = calibrate_run(&o, n, raw_nT, reference_nT, workspace, workspace_size, &full);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE || rc == FLUXCAL_ERR_OUTLIERS) {
        /* the parameters the limit applies under are withheld: the count of
         * outliers stays for a refusal on their account, the rule goes */
        if (rc == FLUXCAL_ERR_UNOBSERVABLE)
            full.outliers = 0;
        full.outlier_limit_nT = full.outlier_run_limit_nT = 0.0;
    }
    memcpy(result, &full,
           version == 1   ? RESULT_V1_SIZE
           : version == 2 ? RESULT_V2_SIZE
                          : sizeof full);
    result->version = version;
    return rc;
}

int fluxcal_calibrate_outliers(const fluxcal_calibrate_result *result, size_t n,
                               const double *raw_nT, const double *reference_nT, size_t *indices,
                               size_t capacity, size_t *count)
{
    sensor_map m;
    size_t k, found = 0;
    if (result == NULL || count == NULL || (capacity > 0 && indices == NULL) ||
        (n > 0 && raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version < 2 || result->version > FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (n != result->samples)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *count = 0;
    if (!(result->outlier_limit_nT > 0.0))
        return FLUXCAL_OK;
    if (result->method == FLUXCAL_METHOD_BATCH) {
        size_t from = 0, next, end, scanned = 0, run;
        while (
            (next = fluxcal_next_outlier(&result->params, n, raw_nT, reference_nT, result->field_nT,
                                         result->outlier_limit_nT, result->outlier_run_limit_nT,
                                         from, &scanned, &end, &run)) < n) {
            for (k = next; k < end; k++, found++)
                if (found < capacity)
                    indices[found] = k;
            from = end;
        }
        *count = found;
        return FLUXCAL_OK;
    }
    sensor_map_from_params(&m, &result->params);
    for (k = 0; k < n; k++) {
        double w[3], u[3];
        if (!usable_sample(raw_nT, reference_nT, k))
            continue;
        sensor_map_correct(&m, raw_nT + 3 * k, w, u);
        if (outlier_under(u, reference_nT != NULL ? reference_nT[k] : result->field_nT,
                          result->outlier_limit_nT)) {
            if (found < capacity)
                indices[found] = k;
            found++;
        }
    }
    *count = found;
    return FLUXCAL_OK;
}
