/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit's parts (fit.c, fit_start.c, fit_lm.c, fit_kernels.c,
 * outliers.c, jackknife.c): what they share. Private to lib/. */
#ifndef FLUXCAL_FIT_INTERNAL_H
#define FLUXCAL_FIT_INTERNAL_H

#include "sensor_map.h"

enum { NP = FLUXCAL_NPARAMS, NQ = 9, NS = 4 };

/* Readings a pass corrects together (fit_kernels.c), and the start's
 * blocks of kept readings. */
enum { GRADIENT_BLOCK = 32 };

/* Residual histogram: |r| / unit in 32 linear steps per octave from 2^-40
 * to 2^8, plus a bin below and one above; a median read off it is within
 * 1.6 % of the true one, in memory that does not grow with n. */
enum {
    HIST_LOW_OCTAVE = -40,
    HIST_OCTAVES = 48,
    HIST_STEPS = 32,
    HIST_BINS = FLUXCAL_HISTOGRAM_BINS
};

/* Readings the start and the robust scale are found on, at most: every
 * stride-th reading of a longer recording. */
#define FIT_WORKING_SET 4096
/* Readings a half of which is still five times the unknowns of the
 * closed-form fit: the least for the concentration of the robust start. */
#define CONCENTRATION_MIN 100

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
    size_t histogram[HIST_BINS];
    unsigned int held; /* the options' held parameters (fluxcal_fit_options.held) */
};

/* The readings a pass runs over: every stride-th of n, from the first, with
 * |B_k| from the reference array or the constant. */
typedef struct sample_set {
    size_t n, stride;
    const double *raw;
    const double *reference;
    double constant;
    int wide; /* the passes take the AVX kernels (fit_wide_kernels()) */
} sample_set;

/* Every reading of n, in order, with |B_k| from reference or field, on the
 * baseline kernels (the iterators and the jackknife outside a fit). */
static inline sample_set fit_every_reading(size_t n, const double *raw, const double *reference,
                                           double field)
{
    sample_set s;
    s.n = n;
    s.stride = 1;
    s.raw = raw;
    s.wide = 0;
    s.reference = reference;
    s.constant = field;
    return s;
}

static inline double field_at(const sample_set *s, size_t k)
{
    return s->reference ? s->reference[k] : s->constant;
}

static inline size_t set_size(const sample_set *s)
{
    return (s->n + s->stride - 1) / s->stride;
}

/* Which readings a fit sets aside: those whose modulus residual exceeds
 * limit, and with each the unbroken run of its neighbours (in the set's
 * order) whose residuals exceed run_limit, widened on either side by a
 * quarter of the run's length, so that a disturbance goes with its rise and
 * fall and the shoulders lost in the noise, not only its peak (a lone spike
 * takes nothing more with it). HUGE_VAL: none. */
typedef struct outlier_rule {
    double limit, run_limit;
    int beyond_seen; /* a pass under it met a reading beyond limit (accumulate) */
} outlier_rule;

/* Which readings count, asked in increasing order: all, those the outlier
 * rule under map keeps, or, before there is a map, those within radius of
 * centre. The rule looks ahead for the next stretch it sets aside. */
typedef struct keep_rule {
    int by_residual;
    sensor_map map;
    outlier_rule outliers;
    double centre[3], radius;
    size_t scanned;                /* the look-ahead has judged every run before */
    size_t aside_begin, aside_end; /* the next stretch set aside */
    size_t core_begin, core_end;   /* its run, without the widening */
} keep_rule;

/* The next stretch set aside after rule->scanned (outliers.c). */
void fit_next_stretch(keep_rule *rule, const sample_set *s);

static inline int keeps(keep_rule *rule, const sample_set *s, size_t k)
{
    const double *r = s->raw + 3 * k;
    double dx, dy, dz;
    if (rule->by_residual) {
        while (k >= rule->aside_end && rule->scanned < s->n)
            fit_next_stretch(rule, s);
        return !(k >= rule->aside_begin && k < rule->aside_end);
    }
    if (rule->radius == HUGE_VAL)
        return 1;
    dx = r[0] - rule->centre[0];
    dy = r[1] - rule->centre[1];
    dz = r[2] - rule->centre[2];
    return sqrt(dx * dx + dy * dy + dz * dz) <= rule->radius;
}

/* Whether a reading keeps() set aside lies in the run itself: what looks
 * like an outlier, as the refusal counts them, not the widening. */
static inline int in_run(const keep_rule *rule, size_t k)
{
    return k >= rule->core_begin && k < rule->core_end;
}

static inline size_t histogram_bin(double t)
{
    uint64_t bits;
    int octave;
    if (!(t >= 0x1p-40))
        return 0;
    if (!(t < 0x1p8))
        return HIST_BINS - 1;
    memcpy(&bits, &t, sizeof bits);
    octave = (int)((bits >> 52) & 0x7ff) - 1023;
    return 1 + (size_t)(octave - HIST_LOW_OCTAVE) * HIST_STEPS +
           (size_t)((bits >> (52 - 5)) & (HIST_STEPS - 1));
}

/* A histogram being filled, with the span of bins it touched: reading its
 * median and clearing it then cost that span, not all HIST_BINS (at 80
 * readings, clearing and scanning empty bins took a tenth of the fit). The
 * counts are zero between fills: every workspace is zeroed when claimed,
 * and every fill ends in fit_take_median(). */
typedef struct histogram_fill {
    size_t *bins;
    size_t lo, hi, count;
} histogram_fill;

static inline void fill_add(histogram_fill *f, double t)
{
    size_t b = histogram_bin(t);
    f->bins[b]++;
    f->count++;
    if (b < f->lo)
        f->lo = b;
    if (b > f->hi)
        f->hi = b;
}

/* The raw moduli's departure from a field, as sums about `shift` (the
 * constant field, else the first reading's modulus, so the sums stay well
 * conditioned), or, with a reference, about it directly. */
typedef struct raw_moduli {
    double shift, sum, sum_sq;
    double least_sq, most_sq; /* the smallest and largest |B2_k|^2 */
} raw_moduli;

/* What one pass gathers at x: the robust cost sum min(r_k^2, limit^2), the
 * kept readings' (|r_k| <= limit) sum of squares and count, and, when asked,
 * their Gauss-Newton normal equations J^T J (full) and J^T r (or J^T r
 * alone, jtj NULL), the histogram of every |r_k| in units of the set's
 * constant and the coverage cells they hit. */
typedef struct pass_sums {
    double cost, kept_squares;
    size_t kept, count;
    size_t in_runs; /* of those set aside, in the runs themselves */
    size_t cells;   /* coverage cells the kept readings hit, when asked */
} pass_sums;

/* The fit's state between its stages. */
typedef struct fit_state {
    double x[NP];
    outlier_rule rule; /* c and its run limit; HUGE_VAL: none */
    double level;      /* c in sigmas */
    pass_sums at_x;    /* over the set last iterated on, at x and c */
    unsigned int iterations;
    int stop;
} fit_state;

/* ---- outliers.c: the rule, the histogram median ---- */
double fit_outlier_limit(double level_times_scale, double field);
outlier_rule fit_no_outliers(void);
outlier_rule fit_outliers_beyond(double limit, double level);
void fit_rewind_rule(keep_rule *rule);
void fit_keep_all(keep_rule *rule);
void fit_keep_inliers(keep_rule *rule, const double x[NP], const outlier_rule *outliers);
void fit_fill_begin(histogram_fill *f, size_t *bins);
double fit_take_median(histogram_fill *f, double unit);
double fit_truncated_sd(double k);
double fit_median_residual(struct fit_workspace *ws, const sample_set *s, const fit_state *st);
double fit_robust_limit(struct fit_workspace *ws, const sample_set *s, const fit_state *st);

/* ---- fit_kernels.c: the passes over the readings ---- */
int fit_wide_kernels(size_t n);
int fit_scan_samples(int wide, size_t n, const double *raw, const double *reference, double field,
                     double mean[3], double *spread, double *mean_reference, raw_moduli *moduli);
void fit_accumulate(const double x[NP], const sample_set *s, outlier_rule *rule, double *jtj,
                    double *jtr, histogram_fill *histogram, unsigned char *hit, pass_sums *out);

void fit_add_quadric_rows(int wide, double raw[][3], const double *field, size_t count,
                          const double mean[3], double spread, double ata[NQ * NQ], double atb[NQ],
                          double *mean_target);

/* ---- fit_start.c: the closed-form starts ---- */
int fit_algebraic_start(struct fit_workspace *ws, const sample_set *s, keep_rule *rule,
                        const double mean[3], double spread, double x[NP]);
void fit_mean_moduli(const double x[NP], const sample_set *s, keep_rule *rule, double *corrected,
                     double *about_centre);
void fit_rescale_to_field(double x[NP], double current_mean, double field);
int fit_robust_start(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                     double spread, fit_state *st);
int fit_planar_axis(unsigned int held);
int fit_plane_offsets_start(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                            double spread, double x[NP]);
int fit_planar_start(struct fit_workspace *ws, const sample_set *s, keep_rule *rule, int a,
                     const double mean[3], double spread, double x[NP]);
void fit_hold_start(struct fit_workspace *ws, const sample_set *s, fit_state *st);
int fit_concentrate(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                    double spread, fit_state *st);

/* ---- fit_lm.c: the normal equations, Levenberg-Marquardt, the analysis ---- */
void fit_mirror_upper(double *a, size_t n);
void fit_hold_normal_equations(unsigned int held, double *a, double *b);
int fit_valid_state(const double x[NP]);
int fit_scaled_inverse(const double *a, const double *d, double *inv);
int fit_solve_normal_equations(struct fit_workspace *ws, size_t n, double *a, const double *b,
                               double *theta);
void fit_assess(struct fit_workspace *ws, const fluxcal_fit_options *o, const fit_state *st,
                double weight, double field, int verdict_only, fluxcal_fit_result *result);
int fit_conclude(const fit_state *st, fluxcal_fit_result *result);
void fit_iterate_robustly(struct fit_workspace *ws, const fluxcal_fit_options *o,
                          const sample_set *s, double settle, int rounds, fit_state *st);

#endif
