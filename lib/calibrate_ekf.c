/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The nine parameters by the online filter, as fluxcal_calibrate() runs it:
 * the filter over the readings in order, again without what it took in
 * before it could judge it, then its covariance held to its residuals. */
#include "calibrate_stages.h"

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
        if (!calibrate_usable(raw, reference, k))
            continue;
        sensor_map_correct(&m, raw + 3 * k, w, u);
        r->outliers += (size_t)calibrate_outlier_under(u, field, limit);
        e = calibrate_modulus(u) - field;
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
    return calibrate_widen(o, r, ratio * ratio);
}

int calibrate_ekf(const fluxcal_calibrate_options *o, size_t n, const double *raw,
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
            if (calibrate_usable(raw, reference, k)) {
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
    measured =
        calibrate_figures(&res->params, n, raw, reference, o->field_nT, 1, &fig) == FLUXCAL_OK;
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
