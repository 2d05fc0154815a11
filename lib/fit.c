/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit, fluxcal_fit(): its options and result, and the run that
 * takes the readings from the start through Levenberg-Marquardt to the
 * analysis. The parts are in fit_start.c, fit_lm.c, fit_kernels.c and
 * outliers.c (fit_internal.h). */
#include "fit_internal.h"

/* The parts a version 1 caller's structs hold. */
#define FIT_OPTIONS_V1_SIZE offsetof(fluxcal_fit_options, keep_outliers)
#define FIT_OPTIONS_V2_SIZE offsetof(fluxcal_fit_options, held)
#define FIT_RESULT_V1_SIZE offsetof(fluxcal_fit_result, outliers)

int fluxcal_fit_options_init(fluxcal_fit_options *options, unsigned int version)
{
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_FIT_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0,
           version == 1   ? FIT_OPTIONS_V1_SIZE
           : version == 2 ? FIT_OPTIONS_V2_SIZE
                          : sizeof *options);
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
    if (version != 1 && version != FLUXCAL_FIT_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0, version == 1 ? FIT_RESULT_V1_SIZE : sizeof *result);
    result->version = version;
    fluxcal_params_identity(&result->params);
    return FLUXCAL_OK;
}

size_t fluxcal_fit_workspace_size(void)
{
    return FLUXCAL_ALIGN_UP(sizeof(struct fit_workspace));
}

/* The caller's options as a current struct: a version 1 struct is read only
 * up to its size and keeps every reading, as version 1 did. */
static int read_options(const fluxcal_fit_options *in, fluxcal_fit_options *o)
{
    if (in->version == 1) {
        memcpy(o, in, FIT_OPTIONS_V1_SIZE);
        o->keep_outliers = 1;
        o->outlier_sigmas = 0.0;
        o->held = 0;
    } else if (in->version == 2) {
        memcpy(o, in, FIT_OPTIONS_V2_SIZE);
        o->held = 0;
    } else if (in->version == FLUXCAL_FIT_OPTIONS_VERSION) {
        *o = *in;
    } else {
        return FLUXCAL_ERR_VERSION;
    }
    if (!isfinite(o->field_nT) || !isfinite(o->noise_nT) || !isfinite(o->tolerance) ||
        !isfinite(o->unobservable_limit) || !isfinite(o->outlier_sigmas))
        return FLUXCAL_ERR_NONFINITE;
    if (o->field_nT < 0.0 || o->noise_nT < 0.0 || o->max_iterations == 0 ||
        !(o->tolerance > 0.0 && o->tolerance < 1.0) || !(o->unobservable_limit > 0.0) ||
        (o->keep_outliers != 0 && o->keep_outliers != 1) || (o->held & ~FLUXCAL_PARAM_ALL) != 0 ||
        o->held == FLUXCAL_PARAM_ALL || !(o->outlier_sigmas == 0.0 || o->outlier_sigmas > 2.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return FLUXCAL_OK;
}

/* RMS of |B2_k| - field over the n readings the sums cover. */
static double raw_rms(const raw_moduli *m, size_t n, int by_reference, double field)
{
    double d = field - m->shift;
    if (by_reference)
        return sqrt(m->sum_sq / (double)n);
    return sqrt(fmax(m->sum_sq - 2.0 * d * m->sum + (double)n * d * d, 0.0) / (double)n);
}

/* One fit, between its stages: the readings as a whole (all) and the
 * working set the start and the first iterations take (work). */
typedef struct fit_job {
    const fluxcal_fit_options *o;
    struct fit_workspace *ws;
    fluxcal_fit_result *result;
    sample_set all, work;
    double mean[3], spread;
    raw_moduli moduli;
    fit_state st;
} fit_job;

#define HELD_SCALES (FLUXCAL_PARAM_BIT(3) | FLUXCAL_PARAM_BIT(4) | FLUXCAL_PARAM_BIT(5))

/* How many times the readings' median modulus a reading's modulus may be
 * before it cannot be a reading of the field at all: far beyond any offset
 * and scale error a sensor has, and far inside a stuck ADC's full scale or a
 * 1e8 from a corrupted line. */
#define GROSS_MODULUS_FACTOR 10.0

/* The centroid and spread of the readings without the gross ones: the
 * start centres on them, and one reading at 1e8 nT among 600 would move a
 * plain mean by 1.7e5 nT and make every start fail. The median modulus does
 * not move for any share of gross readings below a half, so below the
 * outlier refusal they cannot move the start; the outlier rule then sets
 * them aside with the rest. Readings with none leave the scan's figures as
 * they are, to the bit. */
static void centre_without_gross(fit_job *j, size_t n, const double *raw)
{
    fluxcal_median moduli;
    double limit_sq, sum[3] = {0.0, 0.0, 0.0}, sum_sq = 0.0, mean_sq = 0.0;
    size_t k, kept = 0;
    int i;
    /* The scan's extremes settle it for nearly every recording, with no
     * pass of its own: the median read off the histogram is within 4.5 %
     * of the true one, so at least the least modulus over 1.045, and no
     * modulus is gross while the largest is within 9 of the least. */
    if (j->moduli.most_sq <=
        (GROSS_MODULUS_FACTOR - 1.0) * (GROSS_MODULUS_FACTOR - 1.0) * j->moduli.least_sq)
        return;
    fluxcal_median_reset(&moduli);
    for (k = 0; k < n; k++)
        fluxcal_median_add(&moduli, sqrt(raw[3 * k] * raw[3 * k] + raw[3 * k + 1] * raw[3 * k + 1] +
                                         raw[3 * k + 2] * raw[3 * k + 2]));
    limit_sq = GROSS_MODULUS_FACTOR * fluxcal_median_value(&moduli);
    limit_sq *= limit_sq;
    for (k = 0; k < n; k++) {
        const double *r = raw + 3 * k;
        double modulus_sq = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        if (modulus_sq > limit_sq)
            continue;
        for (i = 0; i < 3; i++)
            sum[i] += r[i];
        sum_sq += modulus_sq;
        kept++;
    }
    if (kept == n || kept < NP)
        return;
    for (i = 0; i < 3; i++) {
        j->mean[i] = sum[i] / (double)kept;
        mean_sq += j->mean[i] * j->mean[i];
    }
    j->spread = sqrt(fmax(sum_sq / (double)kept - mean_sq, 0.0));
}

/* The readings checked and summed, and the field they are fitted against:
 * the reference, the constant, or their own spread (relative). */
static int take_readings(fit_job *j, size_t n, const double *raw_nT, const double *reference_nT)
{
    sample_set *all = &j->all;
    double mean_reference;
    int rc;
    all->wide = fit_wide_kernels(n);
    rc = fit_scan_samples(all->wide, n, raw_nT, reference_nT, reference_nT ? 0.0 : j->o->field_nT,
                          j->mean, &j->spread, &mean_reference, &j->moduli);
    if (rc != FLUXCAL_OK)
        return rc;
    centre_without_gross(j, n, raw_nT);
    all->n = n;
    all->stride = 1;
    all->raw = raw_nT;
    all->reference = reference_nT;
    if (reference_nT) {
        j->result->reference = FLUXCAL_REFERENCE_PER_SAMPLE;
        all->constant = mean_reference;
    } else if (j->o->field_nT > 0.0) {
        j->result->reference = FLUXCAL_REFERENCE_CONSTANT;
        all->constant = j->o->field_nT;
    } else {
        /* Fit the shape against the data's own spread, then fix the scale. */
        j->result->reference = FLUXCAL_REFERENCE_RELATIVE;
        all->constant = j->spread > 0.0 ? j->spread : 1.0;
    }
    if (!(j->spread >
          1e-12 * (fabs(j->mean[0]) + fabs(j->mean[1]) + fabs(j->mean[2]) + all->constant))) {
        j->result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    return FLUXCAL_OK;
}

/* No ellipsoid through the data: linearise at their centroid, so the
 * analysis can name what the attitudes leave undetermined. */
static void centroid_start(fit_job *j)
{
    fluxcal_params start;
    int i;
    fluxcal_params_identity(&start);
    for (i = 0; i < 3; i++)
        start.bias_nT[i] = j->mean[i];
    fluxcal_params_to_vector(&start, j->st.x);
    if (j->st.level != HUGE_VAL)
        j->st.rule = fit_outliers_beyond(fit_robust_limit(j->ws, &j->work, &j->st), j->st.level);
}

/* The offsets model determines the offsets of readings in a plane too,
 * from their circle, where the ellipsoid and the sphere are any surface
 * through it: that start is taken when it fits the readings better (by
 * their median residual) than the one found, or when none was. */
static int plane_offsets_start(fit_job *j, int started)
{
    fit_state *st = &j->st, plane = *st, found = *st;
    if (fit_plane_offsets_start(j->ws, &j->work, j->mean, j->spread, plane.x) != 0)
        return started;
    /* the start found, as the model will hold it */
    fit_hold_start(j->ws, &j->work, &found);
    if (started == 0 && !(fit_median_residual(j->ws, &j->work, &plane) <
                          fit_median_residual(j->ws, &j->work, &found)))
        return started;
    *st = plane;
    if (st->level != HUGE_VAL)
        st->rule = fit_outliers_beyond(fit_robust_limit(j->ws, &j->work, st), st->level);
    return 0;
}

/* The start (fit_start.c) on the working set, with the outlier level and
 * its first limit. */
static void start(fit_job *j)
{
    fit_state *st = &j->st;
    keep_rule rule;
    int started;
    memset(st, 0, sizeof *st);
    st->level = fluxcal_outlier_level(j->o->keep_outliers, j->o->outlier_sigmas, j->all.n);
    st->rule = fit_no_outliers();
    j->work = j->all;
    if (st->level != HUGE_VAL && j->all.n > FIT_WORKING_SET)
        j->work.stride = (j->all.n + FIT_WORKING_SET - 1) / FIT_WORKING_SET;
    fit_keep_all(&rule);
    if (fit_planar_axis(j->ws->held) >= 0) {
        started = fit_planar_start(j->ws, &j->work, &rule, fit_planar_axis(j->ws->held), j->mean,
                                   j->spread, st->x);
        if (started == 0 && st->level != HUGE_VAL)
            st->rule = fit_outliers_beyond(fit_robust_limit(j->ws, &j->work, st), st->level);
    } else {
        started = st->level != HUGE_VAL
                      ? fit_robust_start(j->ws, &j->work, j->mean, j->spread, st)
                      : fit_algebraic_start(j->ws, &j->all, &rule, j->mean, j->spread, st->x);
    }
    if ((j->ws->held & HELD_SCALES) == HELD_SCALES)
        started = plane_offsets_start(j, started);
    if (started != 0)
        centroid_start(j);
    fit_hold_start(j->ws, &j->work, st);
}

/* A relative calibration's start scaled to the readings' mean distance
 * from its centre, which becomes the field. */
static int scale_relative_start(fit_job *j)
{
    fit_state *st = &j->st;
    double corrected, about_centre;
    keep_rule rule;
    fit_keep_inliers(&rule, st->x, &st->rule);
    fit_mean_moduli(st->x, &j->work, &rule, &corrected, &about_centre);
    if (!(about_centre > 0.0) || !isfinite(about_centre) || !(corrected > 0.0)) {
        j->result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    fit_rescale_to_field(st->x, corrected, about_centre);
    if (st->rule.limit != HUGE_VAL)
        st->rule = fit_outliers_beyond(st->rule.limit * about_centre / corrected, st->level);
    j->all.constant = j->work.constant = about_centre;
    return FLUXCAL_OK;
}

/* The working set's pass at the state, and the verdict on it scaled to
 * every reading. */
static void judge_on_work(fit_job *j)
{
    fit_accumulate(j->st.x, &j->work, &j->st.rule, j->ws->jtj, j->ws->jtr, NULL, NULL, &j->st.at_x);
    fit_assess(j->ws, j->o, &j->st, (double)j->all.n / (double)set_size(&j->work), j->all.constant,
               1, j->result);
}

/* Degenerate attitudes show at the start already; iterating would only
 * wander along the undetermined directions, so they are judged here, where
 * the linearisation is still the closed-form one (or the centroid). A few
 * wild readings can leave a start so poor that its residuals make every
 * parameter look undetermined: the concentrated start is judged then too,
 * and the plain one's verdict stands only when both are refused. */
static void judge_start(fit_job *j)
{
    fit_state plain;
    unsigned int verdict;
    judge_on_work(j);
    if (j->st.level == HUGE_VAL)
        return;
    plain = j->st;
    verdict = j->result->unobservable;
    /* the start's pass (J^T J, J^T r, sums) still holds when it kept the plain one */
    if (fit_concentrate(j->ws, &j->work, j->mean, j->spread, &j->st)) {
        fit_hold_start(j->ws, &j->work, &j->st);
        fit_accumulate(j->st.x, &j->work, &j->st.rule, j->ws->jtj, j->ws->jtr, NULL, NULL,
                       &j->st.at_x);
    }
    if (verdict == 0)
        return;
    fit_assess(j->ws, j->o, &j->st, (double)j->all.n / (double)set_size(&j->work), j->all.constant,
               1, j->result);
    if (j->result->unobservable != 0) {
        j->st = plain;
        judge_on_work(j);
    }
}

/* Iterate on the working set, then finish on every reading, from the
 * normal equations of all of them: the working set's J^T J, scaled up, is
 * within a percent or so, but a step taken with it leaves a percent of
 * itself, and at 10^5 readings that is still above the tolerance. */
static void iterate(fit_job *j)
{
    fit_iterate_robustly(j->ws, j->o, &j->work, 0.02, 5, &j->st);
    if (j->work.stride > 1 && j->st.stop != FLUXCAL_STOP_MAX_ITERATIONS) {
        fit_accumulate(j->st.x, &j->all, &j->st.rule, j->ws->jtj, j->ws->jtr, NULL, NULL,
                       &j->st.at_x);
        fit_iterate_robustly(j->ws, j->o, &j->all, 0.05, 2, &j->st);
    }
}

/* |B + eps| exceeds |B| by |eps_perp|^2 / 2|B| = sigma^2 / |B| on average,
 * so least squares on the modulus shrinks the corrected field by that:
 * 0.25 % at a noise of 5 % of the field, negligible at the usual noise.
 * Scaling the correction up by 1 + sigma^2 / |B|^2 undoes it. A relative
 * calibration's arbitrary scale is pinned instead: mean corrected modulus
 * = field. */
static void finish_scale(fit_job *j, int debias)
{
    fit_state *st = &j->st;
    unsigned int scales = FLUXCAL_PARAM_BIT(3) | FLUXCAL_PARAM_BIT(4) | FLUXCAL_PARAM_BIT(5);
    if (debias && j->result->reference != FLUXCAL_REFERENCE_RELATIVE && st->at_x.kept > NP &&
        (j->ws->held & scales) == 0) {
        double sigma_sq = st->at_x.kept_squares / (double)(st->at_x.kept - NP);
        double grow = 1.0 + sigma_sq / (j->all.constant * j->all.constant);
        if (grow > 1.0 + 1e-12)
            fit_rescale_to_field(st->x, 1.0, grow);
    }
    if (j->result->reference == FLUXCAL_REFERENCE_RELATIVE) {
        double current, unused;
        keep_rule rule;
        fit_keep_inliers(&rule, st->x, &st->rule);
        fit_mean_moduli(st->x, &j->all, &rule, &current, &unused);
        if (current > 0.0 && isfinite(current))
            fit_rescale_to_field(st->x, current, j->all.constant);
    }
}

static int fit_run(const fluxcal_fit_options *o, int debias, size_t n, const double *raw_nT,
                   const double *reference_nT, struct fit_workspace *ws, fluxcal_fit_result *result)
{
    unsigned char hit[FLUXCAL_COVERAGE_CELLS];
    fit_job j;
    int rc;
    result->samples = n;
    ws->held = o->held;
    if (n < FLUXCAL_FIT_MIN_SAMPLES) {
        result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    }
    j.o = o;
    j.ws = ws;
    j.result = result;
    rc = take_readings(&j, n, raw_nT, reference_nT);
    if (rc != FLUXCAL_OK)
        return rc;
    start(&j);
    if (result->reference == FLUXCAL_REFERENCE_RELATIVE && scale_relative_start(&j) != FLUXCAL_OK)
        return FLUXCAL_ERR_UNOBSERVABLE;
    result->field_nT = j.all.constant;
    result->raw_rms_nT = raw_rms(&j.moduli, n, reference_nT != NULL, j.all.constant);
    judge_start(&j);
    if (result->unobservable != 0) {
        pass_sums coverage;
        fit_accumulate(j.st.x, &j.all, &j.st.rule, NULL, NULL, NULL, hit, &coverage);
        j.st.at_x.cells = coverage.cells;
        return fit_conclude(&j.st, result);
    }
    iterate(&j);
    finish_scale(&j, debias);
    /* The figures, the outliers and the coverage at the parameters handed
     * out, in one pass; the covariance keeps the last pass's J^T J (the
     * rescalings above move it by parts in 10^4 at most). */
    fit_accumulate(j.st.x, &j.all, &j.st.rule, NULL, NULL, NULL, hit, &j.st.at_x);
    result->iterations = j.st.iterations;
    result->stop = j.st.stop;
    fit_assess(ws, o, &j.st, 1.0, j.all.constant, 0, result);
    return fit_conclude(&j.st, result);
}

int fluxcal_fit(const fluxcal_fit_options *options, size_t n, const double *raw_nT,
                const double *reference_nT, void *workspace, size_t workspace_size,
                fluxcal_fit_result *result)
{
    fluxcal_fit_options o;
    fluxcal_fit_result full;
    unsigned int version;
    int rc;

    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    version = result->version;
    if (version != 1 && version != FLUXCAL_FIT_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_fit_result_init(&full, FLUXCAL_FIT_RESULT_VERSION);
    if (options == NULL)
        fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    rc = options != NULL ? read_options(options, &o) : FLUXCAL_OK;
    if (rc == FLUXCAL_OK && raw_nT == NULL && n > 0)
        rc = FLUXCAL_ERR_INVALID_ARGUMENT;
    if (rc == FLUXCAL_OK)
        rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_fit_workspace_size());
    if (rc == FLUXCAL_OK)
        rc = fit_run(&o, options == NULL || options->version >= 2, n, raw_nT, reference_nT,
                     (struct fit_workspace *)workspace, &full);
    memcpy(result, &full, version == 1 ? FIT_RESULT_V1_SIZE : sizeof full);
    result->version = version;
    return rc;
}
