/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit's models, chosen by evidence (docs/models.md): the model
 * asked for, or for auto every candidate, each judged on the same readings
 * by a robust information criterion; a reduced model is refused when a
 * model that fits what it holds puts that far from the value it holds. */
#include "calibrate_stages.h"

/* The candidates, most parameters first. */
static const int candidates[FLUXCAL_MODEL_CANDIDATES] = {
    FLUXCAL_MODEL_FULL,     FLUXCAL_MODEL_DIAGONAL, FLUXCAL_MODEL_PLANAR_Z,
    FLUXCAL_MODEL_PLANAR_X, FLUXCAL_MODEL_PLANAR_Y, FLUXCAL_MODEL_OFFSETS};

/* A held value is far off when it lies this many of the freeing model's
 * 1-sigma from the estimate, and also further than the observability rule's
 * share of the field (fit.h's unobservable_limit), so that a small misfit of
 * a simpler model refuses nothing. */
#define HELD_SIGMAS 5.0
/* ... and only by a model whose criterion is lower by this much: very
 * strong evidence on the BIC scale (Kass and Raftery). Readings in a plane
 * fit the offsets model and a planar one about equally (one holds the
 * scale factors, the other the normal offset): neither then says the
 * other's held value is wrong. */
#define DECISIVE 10.0

typedef struct trial {
    int model, rc;
    unsigned int held;
    fluxcal_fit_result fr;
    int mismatch;        /* the held parameter the readings reject, or -1 */
    int judged_by;       /* the model that says so */
    double estimate, sd; /* what it puts it at */
    double criterion;    /* over the readings, before the best's is taken off */
    double clipped_rms;
} trial;

/* The batch fit holding `held` (fluxcal_fit_options.held). */
static int run_batch(const fluxcal_calibrate_options *o, unsigned int held, size_t n,
                     const double *raw, const double *reference, void *ws, size_t ws_size,
                     fluxcal_fit_result *fr)
{
    fluxcal_fit_options fo;
    fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
    fo.field_nT = reference != NULL ? 0.0 : o->field_nT;
    fo.noise_nT = o->noise_nT;
    fo.max_iterations = o->max_iterations;
    fo.tolerance = o->tolerance;
    fo.unobservable_limit = o->unobservable_limit;
    fo.keep_outliers = o->keep_outliers;
    fo.outlier_sigmas = o->outlier_sigmas;
    fo.held = held;
    fluxcal_fit_result_init(fr, FLUXCAL_FIT_RESULT_VERSION);
    return fluxcal_fit(&fo, n, raw, reference, ws, ws_size, fr);
}

/* A batch fit of `model` into the result. The fit's own figures are the
 * ones calibrate_figures would compute (the same corrections, sums and
 * order), so they are taken as they are. */
static void take_batch(const fluxcal_fit_result *fr, int model, fluxcal_calibrate_result *res)
{
    res->model = model;
    res->held = fluxcal_model_held(model);
    res->params = fr->params;
    memcpy(res->covariance, fr->covariance, sizeof fr->covariance);
    memcpy(res->stddev, fr->stddev, sizeof fr->stddev);
    res->raw_rms_nT = fr->raw_rms_nT;
    res->residual_rms_nT = fr->residual_rms_nT;
    res->sigma_nT = fr->sigma_nT;
    res->field_nT = fr->field_nT;
    res->condition = fr->condition;
    res->coverage = fr->coverage;
    res->iterations = fr->iterations;
    res->stop = fr->stop;
    res->unobservable = fr->unobservable;
    res->outliers = fr->outliers;
    res->outlier_limit_nT = fr->outlier_limit_nT;
    res->outlier_run_limit_nT = fr->outlier_run_limit_nT;
}

static unsigned int free_count(unsigned int held)
{
    unsigned int count = 0;
    int i;
    for (i = 0; i < 9; i++)
        count += (held & FLUXCAL_PARAM_BIT(i)) == 0;
    return count;
}

static int accepted(const trial *t)
{
    return t->rc == FLUXCAL_OK && t->mismatch < 0;
}

/* The nominal value a model holds parameter i at. */
static double nominal(int i)
{
    return i >= 3 && i < 6 ? 1.0 : 0.0;
}

/* Whether a model that fits the readings decisively better and
 * frees a parameter t holds puts that far from its nominal value (the one
 * with the fewest parameters of them says); it is then t's mismatch.
 * Scale factors are not judged for a relative fit, which holds them at a
 * common value. */
static void judge_held(trial *t, const trial *all, size_t count, const fluxcal_calibrate_options *o,
                       int relative)
{
    int i;
    size_t j;
    for (i = 0; i < 9 && t->mismatch < 0; i++) {
        const trial *by = NULL;
        double x[9], deviation;
        if (!(t->held & FLUXCAL_PARAM_BIT(i)) || (relative && i >= 3 && i < 6))
            continue;
        for (j = 0; j < count; j++)
            if (all[j].rc == FLUXCAL_OK && all[j].criterion < t->criterion - DECISIVE &&
                !(all[j].held & FLUXCAL_PARAM_BIT(i)) &&
                (by == NULL || free_count(all[j].held) < free_count(by->held)))
                by = &all[j];
        if (by == NULL)
            continue;
        fluxcal_params_to_vector(&by->fr.params, x);
        deviation = fabs(x[i] - nominal(i));
        if (deviation > HELD_SIGMAS * by->fr.stddev[i] &&
            fluxcal_field_error(i, deviation, x, by->fr.field_nT) >
                o->unobservable_limit * by->fr.field_nT) {
            t->mismatch = i;
            t->judged_by = by->model;
            t->estimate = x[i];
            t->sd = by->fr.stddev[i];
        }
    }
}

/* A planar model holds its axis' bias at 0 and scale factor at 1, so the
 * readings along that axis must not exceed the field: when their mean does
 * (by more than the observability rule's share), the bias is at least the
 * excess, whatever the fit made of it (a MEMS sensor's 52 uT hard iron
 * along z of a turn about z), and the model is refused for it, as the one
 * that says so. */
static void judge_normal_offset(trial *t, size_t n, const double *raw, const double *reference,
                                const fluxcal_calibrate_options *o)
{
    int a = t->model - FLUXCAL_MODEL_PLANAR_X;
    double sum = 0.0, field = 0.0, along;
    size_t k, used = 0;
    if (a < 0 || a > 2 || t->mismatch >= 0)
        return;
    for (k = 0; k < n; k++)
        if (calibrate_usable(raw, reference, k)) {
            sum += raw[3 * k + a];
            field += reference != NULL ? reference[k] : o->field_nT;
            used++;
        }
    if (used == 0 || !(field > 0.0))
        return;
    along = sum / (double)used;
    field /= (double)used;
    if (fabs(along) > field * (1.0 + o->unobservable_limit)) {
        t->mismatch = a;
        t->judged_by = t->model;
        t->estimate = along - copysign(field, along);
        t->sd = 0.0;
    }
}

/* The readings' modulus residuals under the trial, each squared and clipped
 * at limit: what a robust likelihood makes of them (Huber's skipped mean). */
static double clipped_squares(const trial *t, size_t n, const double *raw, const double *reference,
                              double limit)
{
    sensor_map m;
    double sum = 0.0, limit_sq = limit * limit;
    size_t k;
    sensor_map_from_params(&m, &t->fr.params);
    for (k = 0; k < n; k++) {
        double w[3], u[3], e;
        if (!calibrate_usable(raw, reference, k))
            continue;
        sensor_map_correct(&m, raw + 3 * k, w, u);
        e = calibrate_modulus(u) - (reference != NULL ? reference[k] : t->fr.field_nT);
        sum += isfinite(e) ? fmin(e * e, limit_sq) : limit_sq;
    }
    return sum;
}

/* Each fitted trial's criterion: its sum of clipped squares over sigma^2
 * plus its parameters times ln n (BIC), with the sigma and the clip of the
 * one that fits best, so that every model is judged on the same readings
 * by the same rule. */
static void score(trial *all, size_t count, size_t n, const double *raw, const double *reference)
{
    const trial *ruler = NULL;
    double sigma, limit;
    size_t j;
    for (j = 0; j < count; j++)
        if (all[j].rc == FLUXCAL_OK && (ruler == NULL || all[j].fr.sigma_nT < ruler->fr.sigma_nT))
            ruler = &all[j];
    if (ruler == NULL)
        return;
    sigma = ruler->fr.sigma_nT > 0.0 ? ruler->fr.sigma_nT : 1.0;
    limit = ruler->fr.outlier_limit_nT > 0.0 ? ruler->fr.outlier_limit_nT : HUGE_VAL;
    for (j = 0; j < count; j++) {
        double squares;
        all[j].criterion = HUGE_VAL;
        if (all[j].rc != FLUXCAL_OK)
            continue;
        squares = clipped_squares(&all[j], n, raw, reference, limit);
        all[j].clipped_rms = sqrt(squares / (double)n);
        all[j].criterion =
            squares / (sigma * sigma) + (double)free_count(all[j].held) * log((double)n);
    }
}

/* The accepted trial with the lowest criterion, or -1. */
static int best_of(const trial *all, size_t count)
{
    size_t j;
    int best = -1;
    for (j = 0; j < count; j++)
        if (accepted(&all[j]) && (best < 0 || all[j].criterion < all[best].criterion))
            best = (int)j;
    return best;
}

/* The comparison into the record: the chosen first (when there is one),
 * then the accepted by their criterion, then the refused. */
static void record_selection(const trial *all, size_t count, int chosen, fluxcal_calibration *c)
{
    size_t order[FLUXCAL_MODEL_CANDIDATES], used = 0, j, i;
    int best = best_of(all, count);
    double base = chosen >= 0 ? all[chosen].criterion : best >= 0 ? all[best].criterion : 0.0;
    if (chosen >= 0)
        order[used++] = (size_t)chosen;
    for (j = 0; j < count; j++) {
        if ((int)j == chosen)
            continue;
        for (i = used; i > (chosen >= 0) &&
                       !(accepted(&all[order[i - 1]]) &&
                         (!accepted(&all[j]) || all[order[i - 1]].criterion <= all[j].criterion));
             i--)
            order[i] = order[i - 1];
        order[i] = j;
        used++;
    }
    c->model_candidates = used;
    for (i = 0; i < used; i++) {
        const trial *t = &all[order[i]];
        fluxcal_model_score *s = &c->model_selection[i];
        s->model = t->model;
        s->status = t->mismatch >= 0 ? FLUXCAL_ERR_MODEL_MISMATCH : t->rc;
        s->free_parameters = free_count(t->held);
        s->residual_rms_nT = accepted(t) ? t->clipped_rms : 0.0;
        s->criterion = accepted(t) ? t->criterion - base : HUGE_VAL;
        s->held_parameter = t->mismatch;
        s->held_judged_by = t->mismatch >= 0 ? t->judged_by : -1;
        s->held_estimate = t->mismatch >= 0 ? t->estimate : 0.0;
        s->held_stddev = t->mismatch >= 0 ? t->sd : 0.0;
    }
}

/* Every candidate fitted and judged: the fits (all[0] holds the full
 * model's already when full_fitted), the held values, the criterion.
 * Returns the best accepted one's index, or -1. */
static int compare_all(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                       const double *reference, void *ws, size_t ws_size, int full_fitted,
                       trial *all)
{
    size_t j;
    int relative = reference == NULL && !(o->field_nT > 0.0);
    for (j = 0; j < FLUXCAL_MODEL_CANDIDATES; j++) {
        all[j].model = candidates[j];
        all[j].held = fluxcal_model_held(candidates[j]);
        all[j].mismatch = -1;
        if (j > 0 || !full_fitted) /* (the full model's fit may be there already) */
            all[j].rc = run_batch(o, all[j].held, n, raw, reference, ws, ws_size, &all[j].fr);
    }
    score(all, FLUXCAL_MODEL_CANDIDATES, n, raw, reference);
    for (j = 1; j < FLUXCAL_MODEL_CANDIDATES; j++) {
        judge_normal_offset(&all[j], n, raw, reference, o);
        if (all[j].rc == FLUXCAL_OK)
            judge_held(&all[j], all, FLUXCAL_MODEL_CANDIDATES, o, relative);
    }
    return best_of(all, FLUXCAL_MODEL_CANDIDATES);
}

static size_t index_of(int model)
{
    size_t j;
    for (j = 0; j < FLUXCAL_MODEL_CANDIDATES && candidates[j] != model; j++)
        ;
    return j;
}

int calibrate_models(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                     const double *reference, void *ws, size_t ws_size,
                     fluxcal_calibrate_result *res)
{
    trial all[FLUXCAL_MODEL_CANDIDATES];
    int asked = o->model == FLUXCAL_MODEL_AUTO ? FLUXCAL_MODEL_FULL : o->model, best;
    trial *mine;
    /* the full model, when it is accepted, needs no comparison */
    if (o->model == FLUXCAL_MODEL_FULL) {
        all[0].rc = run_batch(o, 0, n, raw, reference, ws, ws_size, &all[0].fr);
        take_batch(&all[0].fr, FLUXCAL_MODEL_FULL, res);
        res->determinable_model = all[0].rc == FLUXCAL_ERR_UNOBSERVABLE ? -1 : FLUXCAL_MODEL_FULL;
        if (all[0].rc != FLUXCAL_ERR_UNOBSERVABLE)
            return all[0].rc;
    }
    best = compare_all(o, n, raw, reference, ws, ws_size, o->model == FLUXCAL_MODEL_FULL, all);
    mine = &all[index_of(o->model == FLUXCAL_MODEL_AUTO && best >= 0 ? candidates[best] : asked)];
    record_selection(all, FLUXCAL_MODEL_CANDIDATES,
                     o->model == FLUXCAL_MODEL_AUTO ? best
                                                    : (accepted(mine) ? (int)(mine - all) : -1),
                     &res->calibration);
    take_batch(&mine->fr, mine->model, res);
    if (o->model != FLUXCAL_MODEL_AUTO && mine->mismatch >= 0) {
        res->determinable_model = best >= 0 ? candidates[best] : -1;
        return FLUXCAL_ERR_MODEL_MISMATCH;
    }
    if (o->model == FLUXCAL_MODEL_AUTO && best < 0 && mine->rc != FLUXCAL_ERR_UNOBSERVABLE)
        return mine->rc; /* refused for another reason than the attitudes */
    if (mine->rc == FLUXCAL_ERR_UNOBSERVABLE || (o->model == FLUXCAL_MODEL_AUTO && best < 0)) {
        /* what the readings would determine, by the same evidence, and how
         * much of the sphere they cover as the best of them sees it (the
         * full model's try when none is accepted): the same whatever model
         * was asked for */
        res->determinable_model = best >= 0 ? candidates[best] : -1;
        res->coverage = best >= 0 ? all[best].fr.coverage : all[0].fr.coverage;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    res->determinable_model = mine->model;
    return mine->rc;
}
