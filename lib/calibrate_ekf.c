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

/* The batch fit's observability rule at the filter's estimate, after its
 * widening: the information the readings hold at that estimate, with the
 * noise the residuals show. The filter's own covariance carries its prior
 * and its forgetting: on attitudes that determine little (a survey
 * aircraft's 17 % of the sphere) it said a bias 1-sigma of a few nT where
 * the readings hold 16.9 uT. */
static int judge_as_batch(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                          const double *reference, fluxcal_calibrate_result *r)
{
    double per_sigma[9], sd[9], x[9];
    int i;
    if (fluxcal_information_stddev(&r->params, n, raw, reference, r->field_nT, r->outlier_limit_nT,
                                   0, per_sigma) != 0) {
        r->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    for (i = 0; i < 9; i++)
        sd[i] = per_sigma[i] * r->sigma_nT;
    fluxcal_params_to_vector(&r->params, x);
    r->unobservable = fluxcal_unobservable_mask(sd, x, r->field_nT, o->unobservable_limit);
    return r->unobservable != 0 ? FLUXCAL_ERR_UNOBSERVABLE : FLUXCAL_OK;
}

/* One calibration by the filter, between its stages. */
typedef struct ekf_job {
    const fluxcal_calibrate_options *o;
    size_t n;
    const double *raw, *reference;
    void *ws;
    size_t ws_size;
    fluxcal_ekf_options eo;
    fluxcal_ekf *ekf;
    double unit;    /* the field: the constant, or the usable references' mean */
    double level;   /* the outlier level (fit.h) */
    size_t skipped; /* readings the last pass left out */
    size_t crowd;   /* readings beyond the level, when too many for a calibration */
} ekf_job;

static void start_job(ekf_job *j)
{
    size_t k, usable = 0;
    int i;
    j->unit = j->o->field_nT;
    if (j->reference != NULL) {
        for (j->unit = 0.0, k = 0; k < j->n; k++)
            if (calibrate_usable(j->raw, j->reference, k)) {
                j->unit += j->reference[k];
                usable++;
            }
        j->unit = usable > 0 ? j->unit / (double)usable : 0.0;
    }
    j->level = fluxcal_outlier_level(j->o->keep_outliers, j->o->outlier_sigmas, j->n);
    j->crowd = 0;
    fluxcal_ekf_options_init(&j->eo, FLUXCAL_EKF_OPTIONS_VERSION);
    j->eo.field_nT = j->reference != NULL ? 0.0 : j->o->field_nT;
    j->eo.reference_noise_nT = j->o->reference_noise_nT;
    if (j->o->noise_nT > 0.0) {
        for (i = 0; i < 3; i++)
            j->eo.noise_nT[i] = j->o->noise_nT;
        j->eo.estimate_noise = 0;
    }
}

/* Readings the batch fit would set aside under the filter's estimate, taken
 * in anyway before it had a solve to gate them by, are in its statistics
 * for good (and may have pulled it so far that they pass its gate): the
 * readings are here, so it runs again without them, until it took in none. */
static int run_without_early_outliers(ekf_job *j)
{
    size_t *histogram =
        (size_t *)(void *)((char *)j->ws + FLUXCAL_ALIGN_UP(fluxcal_ekf_workspace_size()));
    fluxcal_ekf_stats stats;
    skip_rule skip[2];
    int pass, rc;
    rc = filter_pass(&j->eo, j->n, j->raw, j->reference, j->ws, j->ws_size, NULL, &j->skipped,
                     &j->ekf);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    for (pass = 0; rc == FLUXCAL_OK && pass < 4 && j->level != HUGE_VAL; pass++) {
        skip_rule *now = &skip[pass % 2];
        size_t fresh, total;
        fluxcal_ekf_get_stats(j->ekf, &stats);
        if (!stats.has_estimate)
            break;
        fluxcal_ekf_estimate(j->ekf, &now->params);
        now->field = j->unit;
        now->limit = fluxcal_robust_limit(&now->params, j->n, j->raw, j->reference, j->unit,
                                          j->level, histogram);
        /* the first estimate may be pulled far enough that whole stretches
         * of good readings lie beyond the run limit: runs only from then on */
        now->run_limit = pass > 0 ? fluxcal_run_limit(now->limit, j->level) : now->limit;
        fresh = newly_set_aside(now, pass > 0 ? &skip[(pass + 1) % 2] : NULL, j->n, j->raw,
                                j->reference, &total);
        if (fluxcal_too_many_outliers(total, j->n)) {
            j->crowd = total; /* the batch fit's refusal, on the filter's estimate */
            break;
        }
        if (fresh == 0)
            break;
        rc = filter_pass(&j->eo, j->n, j->raw, j->reference, j->ws, j->ws_size, now, &j->skipped,
                         &j->ekf);
    }
    return rc;
}

/* Too many readings beyond the level for any calibration: what the gate
 * and the re-run left out, or, since a compromise between two populations
 * looks like noise to the filter, what the batch fit's concentration from
 * its estimate finds. The filter is done with: its workspace becomes the
 * fit's. */
static void count_crowd(ekf_job *j, const fluxcal_ekf_stats *stats, const fluxcal_params *estimate)
{
    size_t beyond;
    if (j->crowd == 0 && fluxcal_too_many_outliers(stats->gated + j->skipped, j->n))
        j->crowd = stats->gated + j->skipped;
    if (j->crowd != 0 || !stats->has_estimate)
        return;
    beyond =
        fluxcal_majority_outliers(estimate, j->n, j->raw, j->reference, j->unit, j->level, j->ws);
    if (fluxcal_too_many_outliers(beyond, j->n))
        j->crowd = beyond;
}

/* The figures over the readings the filter could look at (the field among
 * them is the one the observability rule judges by), the verdict and the
 * filter's warnings. The mean of m normalised squared innovations has a
 * standard error of sqrt(2 / m) for a consistent filter: a departure must
 * be both outside the limits and beyond four of those to be called one. */
static void judge_filter(const ekf_job *j, const fluxcal_ekf_stats *stats,
                         fluxcal_calibrate_result *res)
{
    const fluxcal_calibrate_options *o = j->o;
    fluxcal_figures fig;
    double x[9];
    int measured = calibrate_figures(&res->params, j->n, j->raw, j->reference, o->field_nT, 1,
                                     &fig) == FLUXCAL_OK;
    if (measured) {
        res->raw_rms_nT = fig.raw_rms_nT;
        res->residual_rms_nT = fig.residual_rms_nT;
        res->field_nT = fig.field_nT;
        res->coverage_raw = fig.coverage_raw;
        res->coverage = fig.coverage;
    }
    fluxcal_params_to_vector(&res->params, x);
    res->unobservable =
        measured && stats->has_estimate && stats->accepted >= FLUXCAL_FIT_MIN_SAMPLES
            ? fluxcal_unobservable_mask(res->stddev, x, res->field_nT, o->unobservable_limit)
            : FLUXCAL_PARAM_ALL;
    if (stats->refused > 0)
        res->warnings |= FLUXCAL_WARN_REFUSED;
    if (stats->stage != FLUXCAL_EKF_STAGE_PAPER)
        res->warnings |= FLUXCAL_WARN_NO_HANDOVER;
    if (stats->consistency_samples > 0 &&
        !(stats->consistency <= o->consistency_limit &&
          stats->consistency >= 1.0 / o->consistency_limit) &&
        fabs(stats->consistency - 1.0) > 4.0 * sqrt(2.0 / (double)stats->consistency_samples))
        res->warnings |= FLUXCAL_WARN_INCONSISTENT;
}

int calibrate_ekf(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                  const double *reference, void *ws, size_t ws_size, fluxcal_calibrate_result *res)
{
    ekf_job j;
    fluxcal_ekf_stats stats;
    int i, rc;
    j.o = o;
    j.n = n;
    j.raw = raw;
    j.reference = reference;
    j.ws = ws;
    j.ws_size = ws_size;
    start_job(&j);
    rc = run_without_early_outliers(&j);
    if (rc != FLUXCAL_OK)
        return rc;
    fluxcal_ekf_estimate(j.ekf, &res->params);
    fluxcal_ekf_covariance(j.ekf, res->covariance);
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    fluxcal_ekf_get_stats(j.ekf, &stats);
    {
        fluxcal_params estimate = res->params;
        count_crowd(&j, &stats, &estimate);
    }
    stats.refused += j.skipped;
    for (i = 0; i < 9; i++)
        res->stddev[i] = sqrt(fmax(res->covariance[10 * i], 0.0));
    res->sigma_nT = stats.sigma_nT;
    res->noise_dof = stats.dof;
    res->refused = stats.refused;
    res->handover = stats.handover;
    res->consistency = stats.consistency;
    judge_filter(&j, &stats, res);
    if (res->unobservable != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    if (j.crowd > 0) {
        res->outliers = j.crowd;
        return FLUXCAL_ERR_OUTLIERS;
    }
    rc = widen_to_residuals(o, n, raw, reference, res);
    return rc == FLUXCAL_OK ? judge_as_batch(o, n, raw, reference, res) : rc;
}
