/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Which readings the batch fit sets aside (fit.h): the outlier rule and its
 * runs, the level, the residuals' median in fixed memory, and the
 * iterators the pipeline lists outliers with. */
#include <gsl/gsl_cdf.h>

#include "fit_internal.h"

/* Neighbours beyond this many sigmas go with an outlier. */
#define RUN_SIGMAS 2.0

outlier_rule fit_no_outliers(void)
{
    outlier_rule r;
    r.limit = r.run_limit = HUGE_VAL;
    r.beyond_seen = 0;
    return r;
}

double fluxcal_run_limit(double limit, double level)
{
    return limit == HUGE_VAL ? HUGE_VAL : limit * fmin(1.0, RUN_SIGMAS / level);
}

outlier_rule fit_outliers_beyond(double limit, double level)
{
    outlier_rule r;
    r.limit = limit;
    r.run_limit = fluxcal_run_limit(limit, level);
    r.beyond_seen = 0;
    return r;
}

static double residual_at(const sensor_map *m, const sample_set *s, size_t k)
{
    double w[3], u[3];
    sensor_map_correct(m, s->raw + 3 * k, w, u);
    return sensor_map_modulus(u) - field_at(s, k);
}

/* The end (the first reading after it) of the run of readings beyond
 * run_limit that starts at k, and whether any of them is beyond limit. */
static size_t run_end(const sensor_map *m, const sample_set *s, size_t k, const outlier_rule *rule,
                      int *seeded)
{
    *seeded = 0;
    for (; k < s->n; k += s->stride) {
        double r = residual_at(m, s, k);
        if (!beyond_limit(r, rule->run_limit))
            break;
        if (beyond_limit(r, rule->limit))
            *seeded = 1;
    }
    return k;
}

/* The next stretch set aside after rule->scanned: [begin, end) in the
 * set's indices, begin = end = n when there is none. */
void fit_next_stretch(keep_rule *rule, const sample_set *s)
{
    size_t k = rule->scanned;
    while (k < s->n) {
        int seeded;
        size_t end, guard;
        if (!beyond_limit(residual_at(&rule->map, s, k), rule->outliers.run_limit)) {
            k += s->stride;
            continue;
        }
        end = run_end(&rule->map, s, k, &rule->outliers, &seeded);
        if (!seeded) {
            k = end;
            continue;
        }
        guard = (end - k) / s->stride / 4 * s->stride;
        rule->aside_begin = k >= guard ? k - guard : 0;
        rule->aside_end = end + guard < s->n ? end + guard : s->n;
        rule->core_begin = k;
        rule->core_end = end;
        rule->scanned = end;
        return;
    }
    rule->scanned = rule->aside_begin = rule->aside_end = s->n;
    rule->core_begin = rule->core_end = s->n;
}

/* Before each pass: the runs are judged afresh. */
void fit_rewind_rule(keep_rule *rule)
{
    rule->scanned = rule->aside_begin = rule->aside_end = 0;
    rule->core_begin = rule->core_end = 0;
}

void fit_keep_all(keep_rule *rule)
{
    memset(rule, 0, sizeof *rule);
    rule->radius = HUGE_VAL;
}

void fit_keep_inliers(keep_rule *rule, const double x[NP], const outlier_rule *outliers)
{
    fluxcal_params p;
    fluxcal_params_from_vector(&p, x);
    memset(rule, 0, sizeof *rule);
    rule->by_residual = 1;
    sensor_map_from_params(&rule->map, &p);
    rule->outliers = *outliers;
}

void fit_fill_begin(histogram_fill *f, size_t *bins)
{
    f->bins = bins;
    f->lo = HIST_BINS;
    f->hi = 0;
    f->count = 0;
}

/* The median of the values filled in (in units of `unit`), interpolated
 * within its bin; 0 for an empty histogram. Clears the histogram. */
double fit_take_median(histogram_fill *f, double unit)
{
    const size_t *h = f->bins;
    double half = 0.5 * (double)f->count, below = 0.0, median;
    size_t b;
    if (f->count == 0)
        return 0.0;
    for (b = f->lo; b < f->hi; b++) {
        if (below + (double)h[b] >= half && h[b] > 0)
            break;
        below += (double)h[b];
    }
    if (b == 0) {
        median = 0x1p-40 * unit;
    } else if (b >= HIST_BINS - 1) {
        median = 0x1p8 * unit;
    } else {
        int octave = (int)((b - 1) / HIST_STEPS) + HIST_LOW_OCTAVE;
        double step = (double)((b - 1) % HIST_STEPS), base = ldexp(1.0, octave);
        double lo = base * (1.0 + step / HIST_STEPS), hi = base * (1.0 + (step + 1.0) / HIST_STEPS);
        median = unit * (lo + (hi - lo) * (half - below) / (double)h[b]);
    }
    memset(f->bins + f->lo, 0, (f->hi - f->lo + 1) * sizeof *f->bins);
    return median;
}

double fluxcal_outlier_level(int keep_outliers, double sigmas, size_t n)
{
    if (keep_outliers)
        return HUGE_VAL;
    if (sigmas > 0.0)
        return sigmas;
    if (n < NP + 5)
        return HUGE_VAL;
    return fluxcal_student_quantile(gsl_cdf_ugaussian_Qinv(0.001 / (double)n), (double)(n - NP));
}

/* The standard deviation of a unit normal truncated to [-k, k]: the RMS of
 * the readings kept underestimates sigma by this factor. */
double fit_truncated_sd(double k)
{
    double phi, inside;
    if (k == HUGE_VAL)
        return 1.0;
    phi = exp(-0.5 * k * k) / sqrt(2.0 * 3.14159265358979323846);
    inside = 1.0 - 2.0 * gsl_cdf_ugaussian_Q(k);
    return sqrt(fmax(1.0 - 2.0 * k * phi / inside, 1e-6));
}

/* c, from level times the residuals' scale (ROBUST_SCALE times their median
 * |r| until the fit has settled, then the sigma of the readings kept):
 * never below a part in 10^9 of the field, since exact synthetic readings
 * would otherwise make rounding an outlier. */
#define ROBUST_SCALE 1.4826
double fit_outlier_limit(double level_times_scale, double field)
{
    return fmax(level_times_scale, 1e-9 * field);
}

/* The median |r| at st->x. */
double fit_median_residual(struct fit_workspace *ws, const sample_set *s, const fit_state *st)
{
    outlier_rule none = fit_no_outliers();
    histogram_fill residuals;
    pass_sums sums;
    fit_fill_begin(&residuals, ws->histogram);
    fit_accumulate(st->x, s, &none, NULL, NULL, &residuals, NULL, &sums);
    return fit_take_median(&residuals, s->constant);
}

/* c for the residuals at st->x, from their median. */
double fit_robust_limit(struct fit_workspace *ws, const sample_set *s, const fit_state *st)
{
    return fit_outlier_limit(st->level * ROBUST_SCALE * fit_median_residual(ws, s, st),
                             s->constant);
}

size_t fluxcal_next_outlier(const fluxcal_params *params, size_t n, const double *raw,
                            const double *reference, double field, double limit, double run_limit,
                            size_t from, size_t *scanned, size_t *stretch_end, size_t *in_runs)
{
    sample_set s;
    keep_rule rule;
    outlier_rule outliers;
    double x[NP];
    size_t k;
    s = fit_every_reading(n, raw, reference, field);
    outliers.limit = limit;
    outliers.run_limit = run_limit;
    outliers.beyond_seen = 0;
    fluxcal_params_to_vector(params, x);
    fit_keep_inliers(&rule, x, &outliers);
    rule.scanned = *scanned;
    for (k = from; k < n; k++)
        if (!keeps(&rule, &s, k))
            break;
    *scanned = rule.scanned;
    *stretch_end = k < n ? rule.aside_end : n;
    *in_runs = k < n ? rule.core_end - rule.core_begin : 0;
    return k;
}

double fluxcal_robust_limit(const fluxcal_params *params, size_t n, const double *raw,
                            const double *reference, double field, double level, size_t *histogram)
{
    sensor_map m;
    histogram_fill residuals;
    size_t k;
    if (level == HUGE_VAL || !(field > 0.0))
        return HUGE_VAL;
    sensor_map_from_params(&m, params);
    fit_fill_begin(&residuals, histogram);
    for (k = 0; k < n; k++) {
        double w[3], u[3], r;
        if (!fluxcal_all_finite(raw + 3 * k, 3) ||
            (reference != NULL && !(isfinite(reference[k]) && reference[k] > 0.0)))
            continue;
        sensor_map_correct(&m, raw + 3 * k, w, u);
        r = sensor_map_modulus(u) - (reference != NULL ? reference[k] : field);
        fill_add(&residuals, fabs(r) / field);
    }
    return fit_outlier_limit(level * ROBUST_SCALE * fit_take_median(&residuals, field), field);
}

size_t fluxcal_majority_outliers(const fluxcal_params *start, size_t n, const double *raw,
                                 const double *reference, double field, double level,
                                 void *workspace)
{
    struct fit_workspace *ws = (struct fit_workspace *)workspace;
    sample_set s;
    fit_state st;
    pass_sums sums;
    double mean[3], spread, mean_reference, x[NP];
    raw_moduli moduli;
    if (level == HUGE_VAL || n < FLUXCAL_FIT_MIN_SAMPLES ||
        fit_scan_samples(0, n, raw, reference, field, mean, &spread, &mean_reference, &moduli) !=
            FLUXCAL_OK ||
        !(spread > 0.0))
        return 0;
    s.n = n;
    s.stride = n > FIT_WORKING_SET ? (n + FIT_WORKING_SET - 1) / FIT_WORKING_SET : 1;
    s.raw = raw;
    s.wide = fit_wide_kernels(n);
    s.reference = reference;
    s.constant = reference != NULL ? mean_reference : field;
    memset(&st, 0, sizeof st);
    st.level = level;
    fluxcal_params_to_vector(start, st.x);
    memcpy(x, st.x, sizeof x);
    fit_concentrate(ws, &s, mean, spread, &st);
    if (memcmp(x, st.x, sizeof x) == 0)
        return 0;
    fit_accumulate(st.x, &s, &st.rule, NULL, NULL, NULL, NULL, &sums);
    return (size_t)((double)sums.in_runs * (double)n / (double)set_size(&s) + 0.5);
}
