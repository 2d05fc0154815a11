/* SPDX-License-Identifier: GPL-3.0-or-later */
/* An attitude-aided calibration's readings lagging the attitude: each
 * reading's attitude interpolated at its time less the lag, from the
 * readings' own attitudes or a log of them on its own clock, and the lag
 * itself, when asked, from the vector fit's profile over it. */
#include "calibrate_stages.h"

#define GOLDEN 0.6180339887498949
#define GOLDEN_STEPS 24
#define STRETCHES 4

/* The lag part of the workspace, past the body-frame references. */
typedef struct lag_space {
    double *raw, *q, *ned, *at;
    size_t *index;
} lag_space;

/* Where the attitudes come from: the readings' own, at their times, or a
 * log's, whose clock plus offset is the readings'; readings in a gap of
 * it longer than max_gap have none. */
typedef struct attitude_source {
    size_t n;
    const double *t, *q;
    double offset, max_gap;
} attitude_source;

/* One lag tried: the readings kept at it and the vector fit's cost. */
typedef struct lag_trial {
    const calibrate_job *job;
    attitude_source source;
    fluxcal_calibrate_options *lagged;
    const lag_space *space;
    size_t first, count;           /* the stretch of the kept readings fitted */
    size_t skip_first, skip_count; /* and the part of it left out (jackknife) */
} lag_trial;

size_t calibrate_lag_space_per_reading(void)
{
    return 14 * sizeof(double) + sizeof(size_t);
}

static lag_space space_of(const calibrate_job *job)
{
    lag_space s;
    size_t given = job->given;
    s.raw = job->body + 3 * given;
    s.q = s.raw + 3 * given;
    s.ned = s.q + 4 * given;
    s.at = s.ned + 3 * given;
    s.index = (size_t *)(void *)(s.at + given);
    return s;
}

/* The readings lagged by lag (and, for a trial, its stretch but its
 * skipped part) into the space's front, their attitudes at their times less
 * lag and their body-frame references; m gets how many. */
static int gather(const lag_trial *t, double lag, size_t *m)
{
    const calibrate_job *job = t->job;
    const fluxcal_calibrate_options *o = job->o;
    const lag_space *s = t->space;
    size_t k, kept = 0;
    int rc;
    for (k = t->first; k < t->first + t->count; k++) {
        size_t at = s->index[k];
        if (k >= t->skip_first && k < t->skip_first + t->skip_count)
            continue;
        memcpy(s->raw + 3 * kept, job->raw + 3 * at, 3 * sizeof(double));
        if (o->field_ned_per_reading_nT != NULL)
            memcpy(s->ned + 3 * kept, o->field_ned_per_reading_nT + 3 * at, 3 * sizeof(double));
        s->at[kept] = o->times_s[at] - lag - t->source.offset;
        kept++;
    }
    rc = fluxcal_attitudes_at(t->source.n, t->source.t, t->source.q, kept, s->at, s->q);
    t->lagged->attitude_q = s->q;
    t->lagged->field_ned_per_reading_nT = o->field_ned_per_reading_nT != NULL ? s->ned : NULL;
    if (rc == FLUXCAL_OK)
        rc = calibrate_body_references(t->lagged, kept, t->lagged->field_ned_nT, job->body);
    *m = kept;
    return rc;
}

/* The vector fit at a lag, every reading kept: its cost (the residuals'
 * sum of squares) and the twelve. */
static int try_lag(const lag_trial *t, double lag, double *cost, double x[12])
{
    fluxcal_vector_options vo;
    fluxcal_vector_result v;
    size_t m;
    int rc = gather(t, lag, &m);
    if (rc != FLUXCAL_OK)
        return rc;
    fluxcal_vector_options_init(&vo, FLUXCAL_VECTOR_OPTIONS_VERSION);
    vo.keep_outliers = 1;
    vo.max_iterations = t->job->o->max_iterations;
    vo.unobservable_limit = 1e10; /* only the cost is wanted */
    fluxcal_vector_result_init(&v, FLUXCAL_VECTOR_RESULT_VERSION);
    /* a lag far from the readings' may be no sensor of the model at all:
     * that lag costs the most there is */
    *cost = HUGE_VAL;
    if (fluxcal_vector_fit(&vo, m, t->space->raw, t->job->body, &v) != FLUXCAL_OK)
        return FLUXCAL_OK;
    *cost = v.residual_rms_nT * v.residual_rms_nT * (double)v.samples;
    if (x != NULL) {
        fluxcal_params_to_vector(&v.params, x);
        memcpy(x + 9, v.rotation_rad, sizeof v.rotation_rad);
    }
    return FLUXCAL_OK;
}

/* The lag of least cost in [low, high], by golden section. */
static int golden_search(const lag_trial *t, double low, double high, double *best)
{
    double a = high - GOLDEN * (high - low), b = low + GOLDEN * (high - low), fa, fb;
    int step, rc;
    if ((rc = try_lag(t, a, &fa, NULL)) != FLUXCAL_OK ||
        (rc = try_lag(t, b, &fb, NULL)) != FLUXCAL_OK)
        return rc;
    for (step = 0; step < GOLDEN_STEPS; step++) {
        if (fa < fb) {
            high = b, b = a, fb = fa;
            a = high - GOLDEN * (high - low);
            rc = try_lag(t, a, &fa, NULL);
        } else {
            low = a, a = b, fa = fb;
            b = low + GOLDEN * (high - low);
            rc = try_lag(t, b, &fb, NULL);
        }
        if (rc != FLUXCAL_OK)
            return rc;
    }
    *best = fa < fb ? a : b;
    return FLUXCAL_OK;
}

/* The readings' median interval. */
static double typical_interval(size_t n, const double *t)
{
    double lo = 0.0, hi = 0.0;
    size_t k, below;
    /* the interval below which half of them lie, by bisection on a count */
    for (k = 1; k < n; k++)
        hi = fmax(hi, t[k] - t[k - 1]);
    for (below = 0; below < 60; below++) {
        double mid = 0.5 * (lo + hi);
        size_t count = 0;
        for (k = 1; k < n; k++)
            count += t[k] - t[k - 1] <= mid;
        if (2 * count >= n - 1)
            hi = mid;
        else
            lo = mid;
    }
    return hi;
}

/* The lag estimated: the grid's best, refined, with its 1-sigma (the larger
 * of the profile's curvature and the jackknife over four stretches) and the
 * twelve's change per second of lag. */
static int estimate(lag_trial *t, double center, double reach, double interval, double *lag,
                    double *sigma, double jacobian[12])
{
    size_t steps = (size_t)ceil(reach / interval), i, whole = t->count;
    double step = reach / (double)(steps > 0 ? steps : 1), best = center, least = HUGE_VAL;
    double h = 0.25 * step, c0, cp, cm, xp[12], xm[12], curvature, noise, spread = 0.0, mean = 0.0;
    double part[STRETCHES];
    int rc, j;
    for (i = 0; i <= 2 * steps; i++) {
        double at = center - reach + (double)i * step, cost;
        if ((rc = try_lag(t, at, &cost, NULL)) != FLUXCAL_OK)
            return rc;
        if (cost < least)
            least = cost, best = at;
    }
    if (!(least < HUGE_VAL))
        return FLUXCAL_ERR_BAD_PARAMS; /* no lag within reach fits the model */
    if ((rc = golden_search(t, best - step, best + step, lag)) != FLUXCAL_OK)
        return rc;
    /* the profile's curvature: var = 2 sigma^2 / S'' */
    if ((rc = try_lag(t, *lag, &c0, NULL)) != FLUXCAL_OK ||
        (rc = try_lag(t, *lag + h, &cp, xp)) != FLUXCAL_OK ||
        (rc = try_lag(t, *lag - h, &cm, xm)) != FLUXCAL_OK)
        return rc;
    for (j = 0; j < 12; j++)
        jacobian[j] = (xp[j] - xm[j]) / (2.0 * h);
    curvature = (cp - 2.0 * c0 + cm) / (h * h);
    noise = c0 / fmax(3.0 * (double)whole - 13.0, 1.0);
    *sigma = curvature > 0.0 ? sqrt(2.0 * noise / curvature) : HUGE_VAL;
    /* the jackknife: the lag again without each quarter */
    for (j = 0; j < STRETCHES; j++) {
        t->skip_first = t->first + (size_t)j * whole / STRETCHES;
        t->skip_count = (size_t)(j + 1) * whole / STRETCHES - (size_t)j * whole / STRETCHES;
        if ((rc = golden_search(t, *lag - step, *lag + step, &part[j])) != FLUXCAL_OK)
            return rc;
        mean += part[j] / STRETCHES;
    }
    t->skip_count = 0;
    for (j = 0; j < STRETCHES; j++)
        spread += (part[j] - mean) * (part[j] - mean);
    *sigma = fmax(*sigma, sqrt((STRETCHES - 1.0) / STRETCHES * spread));
    return FLUXCAL_OK;
}

/* The readings whose attitude the source holds at every lag within reach
 * of lag, outside its gaps, into the space's index; their count. */
static size_t within_reach(const calibrate_job *job, const lag_space *space,
                           const attitude_source *src, double lag, double reach)
{
    const double *t = job->o->times_s;
    size_t k, kept = 0;
    for (k = 0; k < job->given; k++) {
        double low = t[k] - lag - reach - src->offset, high = t[k] - lag + reach - src->offset;
        size_t i;
        int inside = low >= src->t[0] && high <= src->t[src->n - 1];
        if (inside && src->max_gap < HUGE_VAL)
            for (i = fluxcal_entry_before(src->t, src->n, low); i + 1 < src->n && src->t[i] < high;
                 i++)
                if (src->t[i + 1] - src->t[i] > src->max_gap) {
                    inside = 0;
                    break;
                }
        if (inside)
            space->index[kept++] = k;
    }
    return kept;
}

/* No lag asked for: whether the readings lag all the same, by one Newton
 * step of the profile from none (two more fits). */
static int suspect_lag(lag_trial *t, double interval, fluxcal_calibrate_result *r)
{
    double h = 0.25 * interval, c0, cp, cm, slope, curvature, noise, lag, sigma;
    int rc;
    t->count = within_reach(t->job, t->space, &t->source, 0.0, h);
    if (t->count < FLUXCAL_FIT_MIN_SAMPLES)
        return FLUXCAL_OK;
    if ((rc = try_lag(t, 0.0, &c0, NULL)) != FLUXCAL_OK ||
        (rc = try_lag(t, h, &cp, NULL)) != FLUXCAL_OK ||
        (rc = try_lag(t, -h, &cm, NULL)) != FLUXCAL_OK)
        return rc;
    slope = (cp - cm) / (2.0 * h);
    curvature = (cp - 2.0 * c0 + cm) / (h * h);
    if (!(curvature > 0.0) || !isfinite(c0 + cp + cm))
        return FLUXCAL_OK;
    noise = c0 / fmax(3.0 * (double)t->count - 13.0, 1.0);
    lag = -slope / curvature;
    sigma = sqrt(2.0 * noise / curvature);
    if (fabs(lag) > 4.0 * sigma && fabs(lag) > 0.1 * interval) {
        r->warnings |= FLUXCAL_WARN_LAG;
        r->calibration.lag_s = lag;
        r->calibration.lag_stddev_s = sigma;
    }
    return FLUXCAL_OK;
}

/* The options' attitude source, a log's checked: finite, times rising,
 * unit quaternions (to 1e-6). */
static int source_of(const fluxcal_calibrate_options *o, size_t given, attitude_source *src)
{
    size_t k;
    if (o->attitude_log_count == 0) {
        src->n = given;
        src->t = o->times_s;
        src->q = o->attitude_q;
        src->offset = 0.0;
        src->max_gap = HUGE_VAL;
        return FLUXCAL_OK;
    }
    src->n = o->attitude_log_count;
    src->t = o->attitude_log_t_s;
    src->q = o->attitude_log_q;
    src->offset = o->attitude_log_offset_s;
    src->max_gap = o->attitude_log_max_gap_s;
    if (src->t == NULL || src->q == NULL || src->n < 2)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!fluxcal_all_finite(src->t, src->n) || !fluxcal_all_finite(src->q, 4 * src->n))
        return FLUXCAL_ERR_NONFINITE;
    for (k = 0; k < src->n; k++)
        if ((k > 0 && !(src->t[k] > src->t[k - 1])) ||
            fluxcal_quaternion_check(src->q + 4 * k) != FLUXCAL_OK)
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    return FLUXCAL_OK;
}

int calibrate_lag(calibrate_job *job, fluxcal_calibrate_options *lagged,
                  fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    lag_space space = space_of(job);
    lag_trial trial;
    fluxcal_calibration *c = &r->calibration;
    double reach = o->estimate_lag ? (o->max_lag_s > 0.0 ? o->max_lag_s : 2.0) : 0.0;
    double lag = o->lag_s, sigma = 0.0, interval;
    size_t k, m;
    int rc;
    if (job->given < 2)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    for (k = 1; k < job->given; k++)
        if (!(o->times_s[k] > o->times_s[k - 1])) {
            /* times that do not rise cannot take a lag; without one asked
             * for, the readings are fitted as they are */
            if (!o->estimate_lag && o->lag_s == 0.0 && o->attitude_log_count == 0)
                return calibrate_body_references(o, job->given, o->field_ned_nT, job->body);
            r->calibration.has_lag = -1;
            return isfinite(o->times_s[k]) && isfinite(o->times_s[k - 1])
                       ? FLUXCAL_ERR_INVALID_ARGUMENT
                       : FLUXCAL_ERR_NONFINITE;
        }
    if ((rc = source_of(o, job->given, &trial.source)) != FLUXCAL_OK)
        return rc;
    interval = typical_interval(job->given, o->times_s);
    *lagged = *o;
    trial.job = job;
    trial.lagged = lagged;
    trial.space = &space;
    trial.first = trial.skip_first = trial.skip_count = 0;
    if (!o->estimate_lag && o->lag_s == 0.0 &&
        (rc = suspect_lag(&trial, interval, r)) != FLUXCAL_OK)
        return rc;
    trial.count = within_reach(job, &space, &trial.source, lag, reach);
    if (o->attitude_log_count > 0) {
        fluxcal_reference_log *log = &c->attitude_log;
        log->used = 1;
        fluxcal_copy_name(log->file, sizeof log->file, o->attitude_log_name);
        log->entries = o->attitude_log_count;
        log->dropped = job->given - trial.count;
        log->offset_s = o->attitude_log_offset_s;
        log->max_gap_s = o->attitude_log_max_gap_s;
        log->first_s = o->times_s[0];
        log->last_s = o->times_s[job->given - 1];
        log->log_first_s = o->attitude_log_t_s[0] + o->attitude_log_offset_s;
        log->log_last_s = o->attitude_log_t_s[o->attitude_log_count - 1] + o->attitude_log_offset_s;
        if (log->dropped > 0)
            r->warnings |= FLUXCAL_WARN_ATTITUDE_GAPS;
    }
    if (trial.count < FLUXCAL_FIT_MIN_SAMPLES)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    if (o->estimate_lag) {
        rc = estimate(&trial, o->lag_s, reach, fmin(interval, reach), &lag, &sigma,
                      job->lag_jacobian);
        if (rc != FLUXCAL_OK)
            return rc;
        job->lag_variance = sigma * sigma;
    }
    /* the readings at the lag found, for the fit and the stages after it */
    if ((rc = gather(&trial, lag, &m)) != FLUXCAL_OK)
        return rc;
    job->raw = space.raw;
    job->n = m;
    job->kept_index = space.index;
    job->o = lagged;
    r->samples = m;
    if (o->estimate_lag || o->lag_s != 0.0) {
        c->has_lag = 1;
        c->lag_estimated = o->estimate_lag != 0;
        c->lag_s = lag;
        c->lag_stddev_s = sigma;
    }
    return FLUXCAL_OK;
}
