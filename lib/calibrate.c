/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

int fluxcal_calibrate_options_init(fluxcal_calibrate_options *options, unsigned int version)
{
    fluxcal_fit_options fit;
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_CALIBRATE_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_fit_options_init(&fit, FLUXCAL_FIT_OPTIONS_VERSION);
    memset(options, 0, sizeof *options);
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
    if (version != FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0, sizeof *result);
    result->version = version;
    fluxcal_params_identity(&result->params);
    return FLUXCAL_OK;
}

size_t fluxcal_calibrate_workspace_size(void)
{
    size_t fit = fluxcal_fit_workspace_size(), ekf = fluxcal_ekf_workspace_size();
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
                    return reference != NULL && isfinite(reference[k]) &&
                                   fluxcal_all_finite(b, 3)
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
        if (isfinite(fig->raw_rms_nT) && isfinite(fig->residual_rms_nT) &&
            isfinite(fig->field_nT))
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

static int check_options(const fluxcal_calibrate_options *o)
{
    if (o->version != FLUXCAL_CALIBRATE_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (!isfinite(o->field_nT) || !isfinite(o->noise_nT) || !isfinite(o->reference_noise_nT) ||
        !isfinite(o->tolerance) || !isfinite(o->unobservable_limit) ||
        !isfinite(o->coverage_warning) || !isfinite(o->consistency_limit))
        return FLUXCAL_ERR_NONFINITE;
    if (o->method != FLUXCAL_METHOD_BATCH && o->method != FLUXCAL_METHOD_EKF)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->field_nT < 0.0 || o->noise_nT < 0.0 || o->reference_noise_nT < 0.0 ||
        o->coverage_warning < 0.0 || !(o->consistency_limit > 1.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    /* max_iterations, tolerance and unobservable_limit: fluxcal_fit's checks */
    return FLUXCAL_OK;
}

/* The covariance times variance (the 1-sigma values times its root), held
 * to the observability rule again: a refusal when it then says nothing. */
static int widen(const fluxcal_calibrate_options *o, fluxcal_calibrate_result *r,
                 double variance)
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

/* The filter's covariance assumes its noise estimate. Its final estimate's
 * modulus residuals must not be larger than that noise allows (the batch
 * fit's sigma is its residuals' by construction). Readings beyond the
 * filter's gate (8 sigma) are left out, as the filter left them out; if
 * more than a quarter lie there, the estimate does not describe the
 * readings and all of them count. Beyond 1.25 times the noise, the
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
    for (k = 0; k < n; k++) {
        double w[3], u[3], e;
        if (!usable_sample(raw, reference, k))
            continue;
        sensor_map_correct(&m, raw + 3 * k, w, u);
        e = modulus(u) - (reference != NULL ? reference[k] : r->field_nT);
        if (!isfinite(e))
            continue;
        usable++;
        if (fabs(e) <= limit) {
            sum += e * e;
            inside++;
        }
    }
    ratio = 4 * inside >= 3 * usable && inside > 0
                ? sqrt(sum / (double)inside) / r->sigma_nT
                : r->residual_rms_nT / r->sigma_nT;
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
static int widen_for_information(const fluxcal_calibrate_options *o, size_t taken,
                                 double dof, fluxcal_calibrate_result *r)
{
    /* the filter's refusals may hold repeats too: the repeats among the
     * readings taken in are estimated pro rata */
    double repeated = (double)r->repeated * (double)taken / (double)r->samples;
    double variance = 1.0;
    if (repeated > 0.0 && (double)taken > repeated)
        variance = (double)taken / ((double)taken - repeated);
    if (o->noise_nT == 0.0) {
        double t;
        r->noise_dof = fmax(dof - repeated, 0.0);
        t = fluxcal_dof_widening(r->noise_dof);
        variance *= t * t;
    }
    if (r->repeated >= 2 && 20 * r->repeated > r->samples)
        r->warnings |= FLUXCAL_WARN_REPEATED;
    return widen(o, r, variance);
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
    return rc;
}

static int run_ekf(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                   const double *reference, void *ws, size_t ws_size,
                   fluxcal_calibrate_result *res)
{
    fluxcal_ekf_options eo;
    fluxcal_ekf_stats stats;
    fluxcal_figures fig;
    fluxcal_ekf *ekf;
    double x[9];
    int i, rc, measured;
    fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION);
    eo.field_nT = reference != NULL ? 0.0 : o->field_nT;
    eo.reference_noise_nT = o->reference_noise_nT;
    if (o->noise_nT > 0.0) {
        for (i = 0; i < 3; i++)
            eo.noise_nT[i] = o->noise_nT;
        eo.estimate_noise = 0;
    }
    rc = fluxcal_ekf_init(ws, ws_size, &eo, &ekf);
    if (rc == FLUXCAL_OK)
        rc = fluxcal_ekf_update_n(ekf, n, raw, reference, NULL);
    if (rc != FLUXCAL_OK)
        return rc;
    fluxcal_ekf_estimate(ekf, &res->params);
    fluxcal_ekf_covariance(ekf, res->covariance);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    fluxcal_ekf_get_stats(ekf, &stats);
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
    res->unobservable = measured && stats.has_estimate &&
                                stats.accepted >= FLUXCAL_FIT_MIN_SAMPLES
                            ? fluxcal_unobservable_mask(res->stddev, x, res->field_nT,
                                                        o->unobservable_limit)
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
    return widen_to_residuals(o, n, raw, reference, res);
}

int fluxcal_calibrate(const fluxcal_calibrate_options *options, size_t n, const double *raw_nT,
                      const double *reference_nT, void *workspace, size_t workspace_size,
                      fluxcal_calibrate_result *result)
{
    fluxcal_calibrate_options defaults;
    const fluxcal_calibrate_options *o = options;
    fluxcal_figures fig;
    fluxcal_params identity;
    int rc;

    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version != FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_calibrate_result_init(result, FLUXCAL_CALIBRATE_RESULT_VERSION);
    if (o == NULL) {
        fluxcal_calibrate_options_init(&defaults, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        o = &defaults;
    }
    rc = check_options(o);
    if (rc != FLUXCAL_OK)
        return rc;
    if (raw_nT == NULL && n > 0)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_calibrate_workspace_size());
    if (rc != FLUXCAL_OK)
        return rc;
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

    rc = o->method == FLUXCAL_METHOD_EKF
             ? run_ekf(o, n, raw_nT, reference_nT, workspace, workspace_size, result)
             : run_batch(o, n, raw_nT, reference_nT, workspace, workspace_size, result);
    fluxcal_params_identity(&identity);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE) {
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
    if (widen_for_information(o, n - result->refused,
                              o->method == FLUXCAL_METHOD_EKF ? result->noise_dof
                                                              : (double)n - 9.0,
                              result) != FLUXCAL_OK)
        return FLUXCAL_ERR_UNOBSERVABLE;
    if (result->coverage < o->coverage_warning)
        result->warnings |= FLUXCAL_WARN_LOW_COVERAGE;
    if (o->noise_nT > 0.0 && result->residual_rms_nT > 2.0 * o->noise_nT)
        result->warnings |= FLUXCAL_WARN_NOISE_ABOVE_SIGMA;
    return FLUXCAL_OK;
}
