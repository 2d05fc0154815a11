/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <float.h>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_permutation.h>
#include <gsl/gsl_vector.h>

#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__)) &&     \
    !defined(FLUXCAL_PORTABLE)
#include <cpuid.h>
#endif

#include "quadric.h"
#include "sensor_map.h"

enum { NP = FLUXCAL_NPARAMS, NQ = 9, NS = 4 };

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
    int wide; /* the passes take the AVX kernels (wide_kernels()) */
} sample_set;

static double field_at(const sample_set *s, size_t k)
{
    return s->reference ? s->reference[k] : s->constant;
}

static size_t set_size(const sample_set *s)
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

/* Neighbours beyond this many sigmas go with an outlier. */
#define RUN_SIGMAS 2.0

static outlier_rule no_outliers(void)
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

static outlier_rule outliers_beyond(double limit, double level)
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

/* The next stretch set aside after rule->scanned: [begin, end) in the
 * set's indices, begin = end = n when there is none. */
static void next_stretch(keep_rule *rule, const sample_set *s)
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

static int keeps(keep_rule *rule, const sample_set *s, size_t k)
{
    const double *r = s->raw + 3 * k;
    double dx, dy, dz;
    if (rule->by_residual) {
        while (k >= rule->aside_end && rule->scanned < s->n)
            next_stretch(rule, s);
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
static int in_run(const keep_rule *rule, size_t k)
{
    return k >= rule->core_begin && k < rule->core_end;
}

/* Before each pass: the runs are judged afresh. */
static void rewind_rule(keep_rule *rule)
{
    rule->scanned = rule->aside_begin = rule->aside_end = 0;
    rule->core_begin = rule->core_end = 0;
}

static void keep_all(keep_rule *rule)
{
    memset(rule, 0, sizeof *rule);
    rule->radius = HUGE_VAL;
}

static void keep_inliers(keep_rule *rule, const double x[NP], const outlier_rule *outliers)
{
    fluxcal_params p;
    fluxcal_params_from_vector(&p, x);
    memset(rule, 0, sizeof *rule);
    rule->by_residual = 1;
    sensor_map_from_params(&rule->map, &p);
    rule->outliers = *outliers;
}

static size_t histogram_bin(double t)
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
 * and every fill ends in take_median(). */
typedef struct histogram_fill {
    size_t *bins;
    size_t lo, hi, count;
} histogram_fill;

static void fill_begin(histogram_fill *f, size_t *bins)
{
    f->bins = bins;
    f->lo = HIST_BINS;
    f->hi = 0;
    f->count = 0;
}

static void fill_add(histogram_fill *f, double t)
{
    size_t b = histogram_bin(t);
    f->bins[b]++;
    f->count++;
    if (b < f->lo)
        f->lo = b;
    if (b > f->hi)
        f->hi = b;
}

/* The median of the values filled in (in units of `unit`), interpolated
 * within its bin; 0 for an empty histogram. Clears the histogram. */
static double take_median(histogram_fill *f, double unit)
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
static double truncated_sd(double k)
{
    double phi, inside;
    if (k == HUGE_VAL)
        return 1.0;
    phi = exp(-0.5 * k * k) / sqrt(2.0 * 3.14159265358979323846);
    inside = 1.0 - 2.0 * gsl_cdf_ugaussian_Q(k);
    return sqrt(fmax(1.0 - 2.0 * k * phi / inside, 1e-6));
}

static void mirror_upper(double *a, size_t n)
{
    size_t i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < i; j++)
            a[i * n + j] = a[j * n + i];
}

/* Normal equations with the held parameters taken out: their rows and
 * columns zero, a unit diagonal, no gradient, so every solve and every
 * inverse leaves them where they are and the rest as if they were fixed. */
static void hold_normal_equations(unsigned int held, double *a, double *b)
{
    size_t i, j;
    for (i = 0; i < NP; i++) {
        if (!(held & FLUXCAL_PARAM_BIT(i)))
            continue;
        for (j = 0; j < NP; j++)
            a[i * NP + j] = a[j * NP + i] = 0.0;
        a[i * NP + i] = 1.0;
        if (b != NULL)
            b[i] = 0.0;
    }
}

/* The held parameters at their nominal values (fluxcal_fit_options.held):
 * biases and angles 0, scale factors 1 (which a relative fit's rescaling
 * then turns into its common value). */
static void hold_parameters(unsigned int held, double x[NP])
{
    size_t i;
    for (i = 0; i < NP; i++)
        if (held & FLUXCAL_PARAM_BIT(i))
            x[i] = i >= 3 && i < 6 ? 1.0 : 0.0;
}

/* The raw moduli's departure from a field, as sums about `shift` (the
 * constant field, else the first reading's modulus, so the sums stay well
 * conditioned), or, with a reference, about it directly. */
typedef struct raw_moduli {
    double shift, sum, sum_sq;
} raw_moduli;

/* RMS of |B2_k| - field over the n readings the sums cover. */
static double raw_rms(const raw_moduli *m, size_t n, int by_reference, double field)
{
    double d = field - m->shift;
    if (by_reference)
        return sqrt(m->sum_sq / (double)n);
    return sqrt(fmax(m->sum_sq - 2.0 * d * m->sum + (double)n * d * d, 0.0) / (double)n);
}

/* The passes' kernels are compiled twice on x86 with GCC or Clang: for the
 * baseline instruction set, and for AVX, taken at run time when the
 * processor and the system support it. AVX without FMA: the same
 * operations in the same order, so the same results to the bit, four
 * readings to an instruction instead of two. FLUXCAL_PORTABLE leaves only
 * the baseline (CI builds it so, and the same golden outputs hold). */
#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__)) &&     \
    !defined(FLUXCAL_PORTABLE)
#define FIT_AVX_KERNELS 1
#define FIT_KERNEL static inline __attribute__((always_inline))
#else
#define FIT_KERNEL static inline
#endif
#if defined(__GNUC__) || defined(__clang__)
#define FIT_NOINLINE static __attribute__((noinline))
#else
#define FIT_NOINLINE static
#endif

/* name(wide, params...): kernel name_body(args), or its AVX build name_avx
 * when wide. */
#define FIT_UNPAREN(...) __VA_ARGS__
#ifdef FIT_AVX_KERNELS
#define FIT_KERNEL_CHOICE(name, params, args)                                                      \
    __attribute__((target("avx"))) static void name##_avx params                                   \
    {                                                                                              \
        name##_body args;                                                                          \
    }                                                                                              \
    static void name(int wide, FIT_UNPAREN params)                                                 \
    {                                                                                              \
        if (wide)                                                                                  \
            name##_avx args;                                                                       \
        else                                                                                       \
            name##_body args;                                                                      \
    }
#else
#define FIT_KERNEL_CHOICE(name, params, args)                                                      \
    static void name(int wide, FIT_UNPAREN params)                                                 \
    {                                                                                              \
        (void)wide;                                                                                \
        name##_body args;                                                                          \
    }
#endif

/* Sets at least this large take the AVX kernels where there are some: below
 * it asking the processor (a trap to the hypervisor on a virtual machine)
 * would cost more than it saves. */
#define WIDE_KERNELS_MIN 4096

static int wide_kernels(size_t n)
{
#ifdef FIT_AVX_KERNELS
    unsigned int eax, ebx, ecx, edx, xcr0_low, xcr0_high;
    if (n < WIDE_KERNELS_MIN || !__get_cpuid(1, &eax, &ebx, &ecx, &edx))
        return 0;
    if (!(ecx & bit_OSXSAVE) || !(ecx & bit_AVX))
        return 0;
    /* the system saves the AVX registers (XCR0: SSE and AVX state) */
    __asm__ volatile("xgetbv" : "=a"(xcr0_low), "=d"(xcr0_high) : "c"(0));
    (void)xcr0_high;
    return (xcr0_low & 6) == 6;
#else
    (void)n;
    return 0;
#endif
}

/* The first problem with the samples, in their order: a value that is not
 * finite, or a reference that is not positive. */
static int first_invalid(size_t n, const double *raw, const double *reference)
{
    size_t k;
    for (k = 0; k < n; k++) {
        if (!fluxcal_all_finite(raw + 3 * k, 3))
            return FLUXCAL_ERR_NONFINITE;
        if (reference) {
            if (!isfinite(reference[k]))
                return FLUXCAL_ERR_NONFINITE;
            if (!(reference[k] > 0.0))
                return FLUXCAL_ERR_BAD_REFERENCE;
        }
    }
    return FLUXCAL_OK;
}

/* One pass: validates the samples and gathers their mean and spread, the
 * mean of the reference and the raw moduli's sums. The loop only notes
 * that some value is bad (no early return, so the compiler can turn it
 * into vector arithmetic); first_invalid() then says which problem comes
 * first. The sums are in locals, added in order. */
FIT_KERNEL int scan_samples_body(size_t n, const double *raw, const double *reference, double field,
                                 double mean[3], double *spread, double *mean_reference,
                                 raw_moduli *moduli)
{
    double sum0 = 0.0, sum1 = 0.0, sum2 = 0.0, sum_sq = 0.0, sum_ref = 0.0, mean_sq;
    double e_sum = 0.0, e_sum_sq = 0.0, shift;
    size_t k;
    int i, valid = 1;
    shift = field > 0.0 ? field
            : n > 0     ? sqrt(raw[0] * raw[0] + raw[1] * raw[1] + raw[2] * raw[2])
                        : 0.0;
    for (k = 0; k < n; k++) {
        const double *r = raw + 3 * k;
        double modulus_sq, e, target = shift;
        /* finite: within the largest double (NaN compares false) */
        valid &= (fabs(r[0]) <= DBL_MAX) & (fabs(r[1]) <= DBL_MAX) & (fabs(r[2]) <= DBL_MAX);
        if (reference) {
            valid &= (fabs(reference[k]) <= DBL_MAX) & (reference[k] > 0.0);
            sum_ref += reference[k];
            target = reference[k];
        }
        sum0 += r[0];
        sum1 += r[1];
        sum2 += r[2];
        modulus_sq = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        sum_sq += modulus_sq;
        e = sqrt(modulus_sq) - target;
        e_sum += e;
        e_sum_sq += e * e;
    }
    if (!valid) {
        /* nothing the caller reads, but every output set */
        mean[0] = mean[1] = mean[2] = *spread = *mean_reference = 0.0;
        moduli->shift = moduli->sum = moduli->sum_sq = 0.0;
        return first_invalid(n, raw, reference);
    }
    moduli->shift = shift;
    moduli->sum = e_sum;
    moduli->sum_sq = e_sum_sq;
    mean[0] = sum0 / (double)n;
    mean[1] = sum1 / (double)n;
    mean[2] = sum2 / (double)n;
    mean_sq = 0.0;
    for (i = 0; i < 3; i++)
        mean_sq += mean[i] * mean[i];
    *spread = sqrt(fmax(sum_sq / (double)n - mean_sq, 0.0));
    *mean_reference = sum_ref / (double)n;
    return FLUXCAL_OK;
}

#ifdef FIT_AVX_KERNELS
__attribute__((target("avx"))) static int
scan_samples_avx(size_t n, const double *raw, const double *reference, double field, double mean[3],
                 double *spread, double *mean_reference, raw_moduli *moduli)
{
    return scan_samples_body(n, raw, reference, field, mean, spread, mean_reference, moduli);
}
#endif

static int scan_samples(int wide, size_t n, const double *raw, const double *reference,
                        double field, double mean[3], double *spread, double *mean_reference,
                        raw_moduli *moduli)
{
#ifdef FIT_AVX_KERNELS
    if (wide)
        return scan_samples_avx(n, raw, reference, field, mean, spread, mean_reference, moduli);
#endif
    (void)wide;
    return scan_samples_body(n, raw, reference, field, mean, spread, mean_reference, moduli);
}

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

/* Readings whose normalised gradients a pass gathers before it adds them
 * to J^T J and J^T r: the sums then run along contiguous columns in
 * independent pairs, which the compiler turns into vector arithmetic, where
 * one rank-1 update per reading costs a load and a store per entry. */
enum { GRADIENT_BLOCK = 32 };
typedef struct gradient_block {
    double column[NP + 1][GRADIENT_BLOCK]; /* dr_k/dx_i for each i, then r_k */
    size_t used;
} gradient_block;

FIT_KERNEL double column_dot_body(const double *a, const double *b)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    size_t k;
    for (k = 0; k < GRADIENT_BLOCK; k += 4) {
        s0 += a[k] * b[k];
        s1 += a[k + 1] * b[k + 1];
        s2 += a[k + 2] * b[k + 2];
        s3 += a[k + 3] * b[k + 3];
    }
    return (s0 + s1) + (s2 + s3);
}

/* One dot a call, not inlined: inlined into the loops below, the compiler
 * vectorised across the dots, with a shuffle for every product. */
FIT_NOINLINE double column_dot(const double *a, const double *b)
{
    return column_dot_body(a, b);
}

#ifdef FIT_AVX_KERNELS
__attribute__((target("avx"))) FIT_NOINLINE double column_dot_avx(const double *a, const double *b)
{
    return column_dot_body(a, b);
}
#endif

/* Add the first `used` entries of the columns (dr_k/dx_i for each i, then
 * r_k) to the upper triangle of jtj and to jtr; the unused tail is zeroed
 * so every sum runs the block's full length. */
static void add_columns(int wide, double column[NP + 1][GRADIENT_BLOCK], size_t used, double *jtj,
                        double *jtr)
{
    double (*dot)(const double *, const double *) = column_dot;
    size_t i, j;
    if (used == 0)
        return;
#ifdef FIT_AVX_KERNELS
    if (wide)
        dot = column_dot_avx;
#endif
    (void)wide;
    for (i = 0; i <= NP; i++)
        memset(column[i] + used, 0, (GRADIENT_BLOCK - used) * sizeof(double));
    for (i = 0; i < NP; i++) {
        jtr[i] += dot(column[i], column[NP]);
        for (j = i; j < NP; j++)
            jtj[i * NP + j] += dot(column[i], column[j]);
    }
}

/* Add the block to the sums and empty it. */
static void add_gradients(int wide, gradient_block *b, double *jtj, double *jtr)
{
    add_columns(wide, b->column, b->used, jtj, jtr);
    b->used = 0;
}

/* A run of up to GRADIENT_BLOCK consecutive readings of a set (in its
 * order), corrected together by loops over the whole run without branches,
 * which the compiler turns into vector arithmetic (at -O2 too: the count is
 * fixed, so there is no remainder to handle). Entries past `used` are
 * padding, never summed. */
typedef struct reading_run {
    double raw[3][GRADIENT_BLOCK], w[3][GRADIENT_BLOCK], u[3][GRADIENT_BLOCK];
    double norm[GRADIENT_BLOCK];
    /* sensor_map_gradient's g for each i when asked (normalised by |u| for
     * J^T J: then a gradient block's columns), and r */
    double column[NP + 1][GRADIENT_BLOCK];
    size_t first, used; /* set index of the first; how many */
} reading_run;

#define RUN_RESIDUAL(run) ((run)->column[NP])

FIT_KERNEL void correct_run_body(const sensor_map *m, const sample_set *s, size_t first,
                                 reading_run *run)
{
    /* a copy the run's stores cannot alias: no overlap checks in the loop */
    const sensor_map map = *m;
    double *r = RUN_RESIDUAL(run);
    size_t j, k, used = 0;
    if (s->stride == 1 && s->n - first >= GRADIENT_BLOCK) {
        /* a whole run of consecutive readings: a fixed count, which the
         * compiler copies apart with vector loads and shuffles */
        const double *from = s->raw + 3 * first;
        for (j = 0; j < GRADIENT_BLOCK; j++) {
            run->raw[0][j] = from[3 * j];
            run->raw[1][j] = from[3 * j + 1];
            run->raw[2][j] = from[3 * j + 2];
        }
        if (s->reference)
            memcpy(r, s->reference + first, GRADIENT_BLOCK * sizeof *r);
        else
            for (j = 0; j < GRADIENT_BLOCK; j++)
                r[j] = s->constant;
        used = GRADIENT_BLOCK;
    } else {
        for (k = first; k < s->n && used < GRADIENT_BLOCK; k += s->stride, used++) {
            run->raw[0][used] = s->raw[3 * k];
            run->raw[1][used] = s->raw[3 * k + 1];
            run->raw[2][used] = s->raw[3 * k + 2];
            r[used] = field_at(s, k);
        }
    }
    for (j = used; j < GRADIENT_BLOCK; j++)
        run->raw[0][j] = run->raw[1][j] = run->raw[2][j] = r[j] = 0.0;
    run->first = first;
    run->used = used;
    for (j = 0; j < GRADIENT_BLOCK; j++) {
        double raw_j[3], w[3], u[3];
        raw_j[0] = run->raw[0][j];
        raw_j[1] = run->raw[1][j];
        raw_j[2] = run->raw[2][j];
        sensor_map_correct(&map, raw_j, w, u);
        run->w[0][j] = w[0];
        run->w[1][j] = w[1];
        run->w[2][j] = w[2];
        run->u[0][j] = u[0];
        run->u[1][j] = u[1];
        run->u[2][j] = u[2];
        run->norm[j] = sensor_map_modulus(u);
        r[j] = run->norm[j] - r[j];
    }
    for (j = used; j < GRADIENT_BLOCK; j++)
        r[j] = 0.0;
}

/* g into the run's columns, divided by |u| when `normalise` (J^T J's). */
FIT_KERNEL void run_gradients_body(const sensor_map *m, reading_run *run, int normalise)
{
    const sensor_map map = *m; /* as in correct_run() */
    size_t i, j;
    for (j = 0; j < GRADIENT_BLOCK; j++) {
        /* from the w and u correct_run() found */
        double raw_j[3], w[3], u[3];
        raw_j[0] = run->raw[0][j];
        raw_j[1] = run->raw[1][j];
        raw_j[2] = run->raw[2][j];
        w[0] = run->w[0][j];
        w[1] = run->w[1][j];
        w[2] = run->w[2][j];
        u[0] = run->u[0][j];
        u[1] = run->u[1][j];
        u[2] = run->u[2][j];
        sensor_map_gradient_at(&map, raw_j, w, u, &run->column[0][j], GRADIENT_BLOCK);
    }
    if (normalise) {
        double inv[GRADIENT_BLOCK];
        for (j = 0; j < GRADIENT_BLOCK; j++)
            /* d + 0 is d: the form the compiler turns into vector division */
            inv[j] = 1.0 / (run->norm[j] + (run->norm[j] > 0.0 ? 0.0 : 1.0));
        for (i = 0; i < NP; i++)
            for (j = 0; j < GRADIENT_BLOCK; j++)
                run->column[i][j] *= inv[j];
    }
}

FIT_KERNEL_CHOICE(correct_run,
                  (const sensor_map *m, const sample_set *s, size_t first, reading_run *run),
                  (m, s, first, run))
FIT_KERNEL_CHOICE(run_gradients, (const sensor_map *m, reading_run *run, int normalise),
                  (m, run, normalise))

/* Add the run's readings that count to J^T J and J^T r: a whole run
 * straight from its columns when the block is empty, else one at a time
 * through the block, in the same order either way. */
static void add_run(int wide, reading_run *run, const unsigned char *counts, gradient_block *b,
                    double *jtj, double *jtr)
{
    size_t i, j;
    int every = run->used == GRADIENT_BLOCK;
    for (j = 0; j < run->used; j++)
        every &= counts[j];
    if (every && b->used == 0) {
        add_columns(wide, run->column, GRADIENT_BLOCK, jtj, jtr);
        return;
    }
    for (j = 0; j < run->used; j++) {
        if (!counts[j])
            continue;
        for (i = 0; i <= NP; i++)
            b->column[i][b->used] = run->column[i][j];
        if (++b->used == GRADIENT_BLOCK)
            add_gradients(wide, b, jtj, jtr);
    }
}

/* J^T r alone: each reading's g r / |u| added in order, the nine sums side
 * by side in registers (through an array indexed in a loop, at -O2 each
 * waited on its store). */
FIT_KERNEL void add_run_gradient_body(const reading_run *run, const unsigned char *counts,
                                      double gradient[NP])
{
    double scaled[GRADIENT_BLOCK];
    double s0 = gradient[0], s1 = gradient[1], s2 = gradient[2], s3 = gradient[3];
    double s4 = gradient[4], s5 = gradient[5], s6 = gradient[6], s7 = gradient[7];
    double s8 = gradient[8];
    size_t j;
    for (j = 0; j < GRADIENT_BLOCK; j++)
        scaled[j] = RUN_RESIDUAL(run)[j] / (run->norm[j] + (run->norm[j] > 0.0 ? 0.0 : 1.0));
    for (j = 0; j < run->used; j++) {
        double f = scaled[j];
        if (!counts[j])
            continue;
        s0 += run->column[0][j] * f;
        s1 += run->column[1][j] * f;
        s2 += run->column[2][j] * f;
        s3 += run->column[3][j] * f;
        s4 += run->column[4][j] * f;
        s5 += run->column[5][j] * f;
        s6 += run->column[6][j] * f;
        s7 += run->column[7][j] * f;
        s8 += run->column[8][j] * f;
    }
    gradient[0] = s0;
    gradient[1] = s1;
    gradient[2] = s2;
    gradient[3] = s3;
    gradient[4] = s4;
    gradient[5] = s5;
    gradient[6] = s6;
    gradient[7] = s7;
    gradient[8] = s8;
}

FIT_KERNEL_CHOICE(add_run_gradient,
                  (const reading_run *run, const unsigned char *counts, double gradient[NP]),
                  (run, counts, gradient))

/* The pass first runs as if no reading were beyond the rule's limit: then
 * the rule sets nothing aside (a stretch needs a reading beyond the limit
 * in its run), so its look-ahead, which computes every residual a second
 * time (a third of a fit on clean data), is not needed, and the sums are
 * the same to the bit. The first reading beyond the limit starts the pass
 * again with the look-ahead, and the rule remembers it: the next passes
 * under it take the look-ahead from the start, instead of perhaps running
 * most of the way again (outliers near the end). The readings are
 * corrected a run at a time; every sum still adds them one by one in the
 * set's order. */
static void accumulate(const double x[NP], const sample_set *s, outlier_rule *rule, double *jtj,
                       double *jtr, histogram_fill *histogram, unsigned char *hit, pass_sums *out)
{
    keep_rule keep;
    sensor_map *m = &keep.map;
    gradient_block block;
    reading_run run;
    double limit_sq = rule->limit == HUGE_VAL ? HUGE_VAL : rule->limit * rule->limit;
    double unit = 1.0 / s->constant;
    int judged = rule->limit != HUGE_VAL;
    int hopeful = judged && histogram == NULL && !rule->beyond_seen;
    /* the sums in locals: through out and jtr, which may alias the readings
     * as far as the compiler knows, every reading would wait on the last
     * one's store */
    double cost, kept_squares, gradient[NP];
    size_t count, kept, in_runs, cells, k, j;
    keep_inliers(&keep, x, rule);
again:
    cost = kept_squares = 0.0;
    memset(gradient, 0, sizeof gradient);
    count = kept = in_runs = cells = 0;
    block.used = 0;
    if (hit)
        memset(hit, 0, FLUXCAL_COVERAGE_CELLS);
    if (jtj)
        memset(jtj, 0, NP * NP * sizeof *jtj);
    for (k = 0; k < s->n; k = run.first + run.used * s->stride) {
        /* which readings of the run count, with a gradient */
        unsigned char counts[GRADIENT_BLOCK];
        correct_run(s->wide, m, s, k, &run);
        if (hopeful) {
            int beyond = 0;
            for (j = 0; j < GRADIENT_BLOCK; j++)
                beyond |= beyond_limit(RUN_RESIDUAL(&run)[j], rule->limit);
            if (beyond) {
                hopeful = 0;
                rule->beyond_seen = 1;
                goto again;
            }
        }
        count += run.used;
        if ((!judged || hopeful) && !histogram && !hit) {
            /* every reading counts: no call in the loop, so the sums
             * stay in registers (a call would spill them) */
            double sum = kept_squares;
            for (j = 0; j < run.used; j++) {
                counts[j] = run.norm[j] > 0.0;
                sum += RUN_RESIDUAL(&run)[j] * RUN_RESIDUAL(&run)[j];
            }
            cost = kept_squares = sum;
            kept += run.used;
        } else {
            for (j = 0; j < run.used; j++) {
                size_t at = run.first + j * s->stride;
                double r = RUN_RESIDUAL(&run)[j], r_sq = r * r;
                counts[j] = 0;
                if (judged && !hopeful && !keeps(&keep, s, at)) {
                    cost += limit_sq;
                    in_runs += (size_t)in_run(&keep, at);
                    continue;
                }
                counts[j] = run.norm[j] > 0.0;
                if (histogram)
                    fill_add(histogram, fabs(r) * unit);
                cost += r_sq;
                kept_squares += r_sq;
                kept++;
                if (hit && cells < FLUXCAL_COVERAGE_CELLS) { /* all hit: nothing to add */
                    double u[3];
                    int cell;
                    u[0] = run.u[0][j];
                    u[1] = run.u[1][j];
                    u[2] = run.u[2][j];
                    cell = fluxcal_coverage_cell(u);
                    if (cell >= 0 && !hit[cell]) {
                        hit[cell] = 1;
                        cells++;
                    }
                }
            }
        }
        if (!jtj && !jtr)
            continue;
        run_gradients(s->wide, m, &run, jtj != NULL);
        if (jtj) {
            add_run(s->wide, &run, counts, &block, jtj, gradient);
        } else {
            add_run_gradient(s->wide, &run, counts, gradient);
        }
    }
    if (jtj) {
        add_gradients(s->wide, &block, jtj, gradient);
        mirror_upper(jtj, NP);
    }
    if (jtr)
        memcpy(jtr, gradient, sizeof gradient);
    out->cost = cost;
    out->kept_squares = kept_squares;
    out->count = count;
    out->kept = kept;
    out->in_runs = in_runs;
    out->cells = cells;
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

/* h = D^-1 a D^-1 for the n x n matrix a and its scales d (column_scales):
 * unit diagonal. h may be a. */
static void unit_diagonal(size_t n, const double *a, const double *d, double *h)
{
    size_t i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            h[i * n + j] = a[i * n + j] / (d[i] * d[j]);
}

/* Inverse of the symmetric positive definite n x n matrix a scaled to unit
 * diagonal (d: the scales), into inv; -1 when it is not. */
static int scaled_inverse(const double *a, const double *d, double *inv)
{
    double m[NP * NP], l[NP * NP], y[NP];
    size_t i, c;
    unit_diagonal(NP, a, d, m);
    if (fluxcal_cholesky_lower(NP, m, l) != 0)
        return -1;
    for (c = 0; c < NP; c++) {
        double unit[NP];
        for (i = 0; i < NP; i++)
            unit[i] = i == c ? 1.0 : 0.0;
        fluxcal_cholesky_solve(NP, l, unit, y);
        for (i = 0; i < NP; i++)
            inv[i * NP + c] = y[i] / (d[i] * d[c]);
    }
    return 0;
}

/* Solve the symmetric normal equations a theta = b (n unknowns, a
 * destroyed) by eigen-decomposition after scaling to unit diagonal.
 * Returns -1 when some combination of unknowns is not determined. */
static int solve_normal_equations(struct fit_workspace *ws, size_t n, double *a, const double *b,
                                  double *theta)
{
    double *d = ws->quad_scale, *v = ws->quad_evec, *e = ws->quad_eval, *l = ws->quad_evec;
    size_t i, j;
    column_scales(a, n, d);
    unit_diagonal(n, a, d, a);
    /* Cholesky first: with every pivot above 1e-7 (squared, against the unit
     * diagonal) the condition is below ~1e13 / n, inside the eigen test's
     * bound, and the solve is the same to rounding at a fraction of its
     * cost; otherwise the eigen-decomposition judges (and solves) as before. */
    if (fluxcal_cholesky_lower(n, a, l) == 0) {
        double min_pivot = HUGE_VAL;
        for (i = 0; i < n; i++)
            min_pivot = fmin(min_pivot, l[i * n + i]);
        if (min_pivot * min_pivot > 1e-7) {
            double scaled[NQ];
            for (i = 0; i < n; i++)
                scaled[i] = b[i] / d[i];
            fluxcal_cholesky_solve(n, l, scaled, theta);
            for (j = 0; j < n; j++)
                theta[j] /= d[j];
            return fluxcal_all_finite(theta, n) ? 0 : -1;
        }
    }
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

/* The kept readings' rows of the algebraic fit (quadric_row9 of y = (B2 -
 * mean) / spread), added to its normal equations and the mean square
 * target in the readings' order. */
FIT_KERNEL void add_quadric_rows_body(double raw[][3], const double *field, size_t count,
                                      const double mean[3], double spread, double ata[NQ * NQ],
                                      double atb[NQ], double *mean_target)
{
    size_t k, i, j;
    for (k = 0; k < count; k++) {
        double y[3], fk = field[k] / spread, row[NQ];
        for (i = 0; i < 3; i++)
            y[i] = (raw[k][i] - mean[i]) / spread;
        quadric_row9(y, row);
        *mean_target += fk * fk;
        for (i = 0; i < NQ; i++) {
            atb[i] += row[i];
            for (j = i; j < NQ; j++)
                ata[i * NQ + j] += row[i] * row[j];
        }
    }
}

FIT_KERNEL_CHOICE(add_quadric_rows,
                  (double raw[][3], const double *field, size_t count, const double mean[3],
                   double spread, double ata[NQ * NQ], double atb[NQ], double *mean_target),
                  (raw, field, count, mean, spread, ata, atb, mean_target))

/* Closed-form start: the algebraic ellipsoid y^T Q y + g^T y = 1 in
 * coordinates y = (B2 - mean) / spread, least squares through its normal
 * equations over the readings the rule keeps, then scaled to the field.
 * (With a free constant term instead of the 1, a constant field makes
 * Q = 0, g = 0 an exact solution.) Partial coverage often fits a
 * hyperboloid as well as an ellipsoid; then the sphere q |y|^2 + g^T y = 1,
 * whose normal equations are a fixed combination of the same sums, gives
 * the start. A per-sample reference enters only through its mean here; the
 * iterations use every value. Returns -1 when neither surface is an
 * ellipsoid. */
static int algebraic_start(struct fit_workspace *ws, const sample_set *s, keep_rule *rule,
                           const double mean[3], double spread, double x[NP])
{
    /* sphere unknown i collects ellipsoid unknowns sphere_of[i] */
    static const int sphere_of[NQ] = {0, 0, 0, -1, -1, -1, 1, 2, 3};
    double *ata = ws->quad_ata, *atb = ws->quad_atb;
    /* the sums in locals, which the readings cannot alias: pairs of them
     * then add as vectors, where through the workspace every entry waited
     * on its store */
    double sum_ata[NQ * NQ] = {0.0}, sum_atb[NQ] = {0.0};
    double theta[NQ], q[9], mean_target = 0.0, kept_raw[GRADIENT_BLOCK][3];
    double kept_field[GRADIENT_BLOCK];
    size_t k, i, j, kept = 0, queued = 0;

    rewind_rule(rule);
    for (k = 0; k < s->n; k += s->stride) {
        if (!keeps(rule, s, k))
            continue;
        memcpy(kept_raw[queued], s->raw + 3 * k, sizeof kept_raw[queued]);
        kept_field[queued] = field_at(s, k);
        kept++;
        if (++queued == GRADIENT_BLOCK) {
            add_quadric_rows(s->wide, kept_raw, kept_field, queued, mean, spread, sum_ata, sum_atb,
                             &mean_target);
            queued = 0;
        }
    }
    add_quadric_rows(s->wide, kept_raw, kept_field, queued, mean, spread, sum_ata, sum_atb,
                     &mean_target);
    memcpy(ata, sum_ata, sizeof sum_ata);
    memcpy(atb, sum_atb, sizeof sum_atb);
    if (kept < NQ)
        return -1;
    mean_target /= (double)kept;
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
 * centre x puts them about (A K b, the reading of a zero field), over the
 * readings the rule keeps: the field of a relative calibration. */
static void mean_moduli(const double x[NP], const sample_set *s, keep_rule *rule, double *corrected,
                        double *about_centre)
{
    fluxcal_params p;
    sensor_map m;
    double centre[3], zero[3] = {0.0, 0.0, 0.0}, sum_u = 0.0, sum_c = 0.0;
    size_t k, kept = 0;
    fluxcal_params_from_vector(&p, x);
    sensor_map_from_params(&m, &p);
    fluxcal_forward(&p, zero, centre);
    rewind_rule(rule);
    for (k = 0; k < s->n; k += s->stride) {
        const double *r = s->raw + 3 * k;
        double w[3], u[3], dx = r[0] - centre[0], dy = r[1] - centre[1], dz = r[2] - centre[2];
        if (!keeps(rule, s, k))
            continue;
        sensor_map_correct(&m, r, w, u);
        sum_u += sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        sum_c += sqrt(dx * dx + dy * dy + dz * dz);
        kept++;
    }
    *corrected = kept ? sum_u / (double)kept : 0.0;
    *about_centre = kept ? sum_c / (double)kept : 0.0;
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
    hold_normal_equations(ws->held, ws->system, ws->rhs);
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
static void analyse(struct fit_workspace *ws, const double *information, const double x[NP],
                    double sigma, double field, double limit, fluxcal_fit_result *res)
{
    double *h = ws->system, *d = ws->info_scale, *v = ws->info_evec, *e = ws->info_eval;
    double e_max, e_min, null_weight[NP], jtj[NP * NP];
    unsigned int mask = 0;
    size_t i, j, k;

    memcpy(jtj, information, sizeof jtj);
    hold_normal_equations(ws->held, jtj, NULL);
    for (i = 0; i < NP; i++)
        if (!(jtj[i * NP + i] > 0.0))
            mask |= FLUXCAL_PARAM_BIT(i);
    column_scales(jtj, NP, d);
    unit_diagonal(NP, jtj, d, h);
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
        res->stddev[i] =
            null_weight[i] > 1e-6 ? HUGE_VAL : sqrt(fmax(res->covariance[i * NP + i], 0.0));
    for (i = 0; i < NP; i++)
        if (ws->held & FLUXCAL_PARAM_BIT(i)) {
            res->stddev[i] = 0.0;
            for (j = 0; j < NP; j++)
                res->covariance[i * NP + j] = res->covariance[j * NP + i] = 0.0;
        }
    mask |= fluxcal_unobservable_mask(res->stddev, x, field, limit);
    res->unobservable = mask & ~ws->held;
}

/* The fit's state between its stages. */
typedef struct fit_state {
    double x[NP];
    outlier_rule rule; /* c and its run limit; HUGE_VAL: none */
    double level;      /* c in sigmas */
    pass_sums at_x;    /* over the set last iterated on, at x and c */
    unsigned int iterations;
    int stop;
} fit_state;

/* Sigma of the readings kept: the caller's, or their RMS over the
 * residual degrees of freedom, corrected for the truncation at c. */
static double kept_sigma(const fluxcal_fit_options *o, const fit_state *st)
{
    if (o->noise_nT > 0.0)
        return o->noise_nT;
    if (st->at_x.kept <= NP)
        return HUGE_VAL;
    return sqrt(st->at_x.kept_squares / (double)(st->at_x.kept - NP)) / truncated_sd(st->level);
}

/* c, from level times the residuals' scale (ROBUST_SCALE times their median
 * |r| until the fit has settled, then the sigma of the readings kept):
 * never below a part in 10^9 of the field, since exact synthetic readings
 * would otherwise make rounding an outlier. */
#define ROBUST_SCALE 1.4826
static double outlier_limit(double level_times_scale, double field)
{
    return fmax(level_times_scale, 1e-9 * field);
}

/* The verdict alone, when the information matrix is plainly of full rank:
 * its unit-diagonal scaling H has a Cholesky factor, the trace of H^-1 is
 * below 1e13 (so no eigenvalue is below 1e-14 of the largest, the
 * analysis' null test: lambda_min >= 1 / trace(H^-1), lambda_max <=
 * trace(H) = 9), and no 1-sigma, sigma sqrt((J^T J)^-1_ii), lies beyond
 * the limit. 1 when that shows every parameter observable; 0 when the
 * eigen-decomposition must judge. */
static int plainly_observable(struct fit_workspace *ws, const double *information,
                              const double x[NP], double sigma, double field, double limit)
{
    double *inv = ws->info_evec, *d = ws->info_scale, stddev[NP], trace = 0.0, jtj[NP * NP];
    size_t i;
    memcpy(jtj, information, sizeof jtj);
    hold_normal_equations(ws->held, jtj, NULL);
    for (i = 0; i < NP; i++)
        if (!(jtj[i * NP + i] > 0.0))
            return 0;
    column_scales(jtj, NP, d);
    if (scaled_inverse(jtj, d, inv) != 0)
        return 0;
    for (i = 0; i < NP; i++) {
        double diagonal = fmax(inv[i * NP + i], 0.0);
        trace += diagonal * d[i] * d[i];
        stddev[i] = ws->held & FLUXCAL_PARAM_BIT(i) ? 0.0 : sigma * sqrt(diagonal);
    }
    return trace < 1e13 && fluxcal_unobservable_mask(stddev, x, field, limit) == 0;
}

/* Residuals, sigma and the observability analysis of the state, with J^T J
 * (in ws->jtj) scaled by `weight` when it was gathered on a subset. For the
 * verdict on a start (verdict_only), an information matrix plainly of full
 * rank skips the eigen-decomposition: the fit goes on, and the analysis at
 * its end gives every figure. */
static void assess(struct fit_workspace *ws, const fluxcal_fit_options *o, const fit_state *st,
                   double weight, double field, int verdict_only, fluxcal_fit_result *result)
{
    double sigma = kept_sigma(o, st);
    size_t i;
    result->residual_rms_nT =
        st->at_x.kept ? sqrt(st->at_x.kept_squares / (double)st->at_x.kept) : HUGE_VAL;
    result->sigma_nT = sigma;
    result->outliers = (size_t)((double)(st->at_x.count - st->at_x.kept) * weight + 0.5);
    result->outlier_limit_nT = st->rule.limit == HUGE_VAL ? 0.0 : st->rule.limit;
    result->outlier_run_limit_nT = st->rule.run_limit == HUGE_VAL ? 0.0 : st->rule.run_limit;
    if (weight != 1.0) {
        for (i = 0; i < NP * NP; i++)
            ws->trial_jtj[i] = ws->jtj[i] * weight;
    }
    {
        const double *jtj = weight != 1.0 ? ws->trial_jtj : ws->jtj;
        if (verdict_only &&
            plainly_observable(ws, jtj, st->x, sigma, field, o->unobservable_limit)) {
            result->unobservable = 0;
            return;
        }
        analyse(ws, jtj, st->x, sigma, field, o->unobservable_limit, result);
    }
}

/* The result at the state of the last pass over every reading (whose
 * coverage it counted); on a refusal, the parameters are withheld. */
static int conclude(const fit_state *st, fluxcal_fit_result *result)
{
    fluxcal_params_from_vector(&result->params, st->x);
    result->coverage = (double)st->at_x.cells / FLUXCAL_COVERAGE_CELLS;
    /* A refusal withholds the parameters the limit applies under: the
     * count of outliers stays, the rule that would list them goes. */
    if (result->unobservable != 0) {
        fluxcal_params_identity(&result->params);
        result->outliers = 0;
        result->outlier_limit_nT = result->outlier_run_limit_nT = 0.0;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }
    if (fluxcal_too_many_outliers(st->at_x.in_runs, result->samples)) {
        fluxcal_params_identity(&result->params);
        result->outliers = st->at_x.in_runs;
        result->outlier_limit_nT = result->outlier_run_limit_nT = 0.0;
        return FLUXCAL_ERR_OUTLIERS;
    }
    return result->stop == FLUXCAL_STOP_MAX_ITERATIONS ? FLUXCAL_ERR_NO_CONVERGENCE : FLUXCAL_OK;
}

/* Whether a step moves J^T J by too little to gather it again: by at most
 * a part in 10^4 (each bias by 10^-4 of the field, each scale factor and
 * angle by 10^-4), where the sigma it is scaled by is uncertain by a part
 * in sqrt(2 n), 2e-3 at 10^5 readings. A fit that already converged on the
 * working set takes such a step first on all the readings. */
static int negligible_step(const double step[NP], double field)
{
    size_t i;
    for (i = 0; i < NP; i++)
        if (!(fabs(step[i]) <= 1e-4 * (i < 3 ? field : 1.0)))
            return 0;
    return 1;
}

/* Levenberg-Marquardt on sum min(r^2, c^2) over the set from st->x, whose
 * pass (ws->jtj, jtr, st->at_x) the caller has gathered, with Marquardt's
 * diagonal scaling and Nielsen's damping update, which steers along narrow
 * valleys (partial coverage) far better than fixed factors of ten. The
 * readings beyond c at an iterate do not move it: c is fixed here, so the
 * cost compares between iterates. */
static void levenberg_marquardt(struct fit_workspace *ws, const fluxcal_fit_options *o,
                                const sample_set *s, fit_state *st)
{
    double trial[NP], d[NP], lambda = 1e-3, lambda_growth = 2.0;
    pass_sums trial_sums;
    size_t i;
    st->stop = FLUXCAL_STOP_MAX_ITERATIONS;
    while (st->iterations < o->max_iterations) {
        double cost = st->at_x.cost, predicted = 0.0, trial_cost = HUGE_VAL;
        int fresh_jtj = 0;
        column_scales(ws->jtj, NP, d);
        if (damped_step(ws, lambda, d) == 0) {
            for (i = 0; i < NP; i++) {
                size_t j;
                double jtj_step = 0.0;
                for (j = 0; j < NP; j++)
                    jtj_step += ws->jtj[i * NP + j] * ws->step[j];
                predicted -= ws->step[i] * (2.0 * ws->jtr[i] + jtj_step);
                trial[i] = st->x[i] + ws->step[i];
            }
            if (lambda <= 1e-3 && predicted <= 2.0 * o->tolerance * cost) {
                st->stop = FLUXCAL_STOP_SMALL_STEP;
                return;
            }
            if (valid_state(trial)) {
                fresh_jtj = !negligible_step(ws->step, s->constant);
                accumulate(trial, s, &st->rule, fresh_jtj ? ws->trial_jtj : NULL, ws->trial_jtr,
                           NULL, NULL, &trial_sums);
                trial_cost = trial_sums.cost;
            }
        }
        if (trial_cost < cost && predicted > 0.0) {
            double reduction = cost - trial_cost, rho = reduction / predicted;
            double shrink = 1.0 - pow(2.0 * rho - 1.0, 3);
            memcpy(st->x, trial, sizeof trial);
            if (fresh_jtj)
                memcpy(ws->jtj, ws->trial_jtj, sizeof ws->jtj);
            memcpy(ws->jtr, ws->trial_jtr, sizeof ws->jtr);
            st->at_x = trial_sums;
            st->iterations++;
            lambda = fmax(lambda * fmax(shrink, 1.0 / 3.0), 1e-12);
            lambda_growth = 2.0;
            if (reduction <= 2.0 * o->tolerance * cost) {
                st->stop = FLUXCAL_STOP_SMALL_STEP;
                return;
            }
        } else {
            /* no usable step (unsolvable, outside the model, or uphill) */
            lambda *= lambda_growth;
            lambda_growth *= 2.0;
            if (lambda > 1e12) {
                st->stop = FLUXCAL_STOP_NO_IMPROVEMENT;
                return;
            }
        }
    }
}

/* The median |r| at st->x. */
static double median_residual(struct fit_workspace *ws, const sample_set *s, const fit_state *st)
{
    outlier_rule none = no_outliers();
    histogram_fill residuals;
    pass_sums sums;
    fill_begin(&residuals, ws->histogram);
    accumulate(st->x, s, &none, NULL, NULL, &residuals, NULL, &sums);
    return take_median(&residuals, s->constant);
}

/* c for the residuals at st->x, from their median. */
static double robust_limit(struct fit_workspace *ws, const sample_set *s, const fit_state *st)
{
    return outlier_limit(st->level * ROBUST_SCALE * median_residual(ws, s, st), s->constant);
}

/* Refit the closed form on the readings the outlier rule keeps at st->x,
 * while that changes how many it keeps (`kept`: how many the last rule
 * kept, if known, else 0). Leaves st->rule at the last start's. */
static void refit_on_inliers(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                             double spread, size_t kept, fit_state *st)
{
    keep_rule rule;
    pass_sums sums;
    double refit[NP];
    int round;
    for (round = 0; round < 3; round++) {
        st->rule = outliers_beyond(robust_limit(ws, s, st), st->level);
        accumulate(st->x, s, &st->rule, NULL, NULL, NULL, NULL, &sums);
        keep_inliers(&rule, st->x, &st->rule);
        if (sums.kept == kept || algebraic_start(ws, s, &rule, mean, spread, refit) != 0)
            break;
        memcpy(st->x, refit, sizeof refit);
        kept = sums.kept;
    }
}

/* The robust start on the working set (fit.h): the closed-form fit of the
 * readings near the centroid, refitted on those the outlier rule keeps.
 * Returns -1 when no ellipsoid fits. */
static int robust_start(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                        double spread, fit_state *st)
{
    keep_rule rule;
    histogram_fill distances;
    size_t k, near = 0;
    double unit = 1.0 / spread;
    fill_begin(&distances, ws->histogram);
    for (k = 0; k < s->n; k += s->stride) {
        const double *r = s->raw + 3 * k;
        double dx = r[0] - mean[0], dy = r[1] - mean[1], dz = r[2] - mean[2];
        fill_add(&distances, sqrt(dx * dx + dy * dy + dz * dz) * unit);
    }
    /* wide first, for a small cap of attitudes whose centroid lies near its
     * surface; narrower while wild readings still leave no ellipsoid */
    static const double radii[] = {4.0, 2.5, 1.6};
    double median;
    size_t i;
    keep_all(&rule);
    memcpy(rule.centre, mean, sizeof rule.centre);
    median = take_median(&distances, spread);
    for (i = 0; i < sizeof radii / sizeof radii[0]; i++) {
        rule.radius = radii[i] * median;
        if (algebraic_start(ws, s, &rule, mean, spread, st->x) == 0)
            break;
    }
    if (i == sizeof radii / sizeof radii[0])
        return -1;
    for (k = 0; k < s->n; k += s->stride)
        near += (size_t)keeps(&rule, s, k);
    refit_on_inliers(ws, s, mean, spread, near, st);
    return 0;
}

/* The axis a planar model turns the sensor about (its bias and scale factor
 * held, the other scale factors free), or -1 for another model. */
static int planar_axis(unsigned int held)
{
    int a;
    for (a = 0; a < 3; a++) {
        unsigned int own = FLUXCAL_PARAM_BIT(a) | FLUXCAL_PARAM_BIT(3 + a);
        unsigned int scales = FLUXCAL_PARAM_BIT(3) | FLUXCAL_PARAM_BIT(4) | FLUXCAL_PARAM_BIT(5);
        if ((held & own) == own && (held & scales) == FLUXCAL_PARAM_BIT(3 + a))
            return a;
    }
    return -1;
}

/* Closed-form start of a planar model (the sensor turned about axis a): a
 * circle through the in-plane components, p^2 + q^2 = 2 c_p p + 2 c_q q + d
 * by least squares, whose radius is the in-plane part of |B| once the
 * out-of-plane component (the axis' reading, its bias and scale held at 0
 * and 1) is taken out; one scale factor for both in-plane axes, angles 0.
 * Neither the ellipsoid nor the sphere of algebraic_start exists for
 * readings on a circle. -1 when the readings do not make one. */
static int planar_start(struct fit_workspace *ws, const sample_set *s, keep_rule *rule, int a,
                        const double mean[3], double spread, double x[NP])
{
    int p = (a + 1) % 3, q = (a + 2) % 3;
    double *ata = ws->sphere_ata, *atb = ws->sphere_atb, theta[3], sum_field_sq = 0.0;
    double sum_axis_sq = 0.0, r_sq, target_sq, k_in;
    size_t k, i, j, kept = 0;
    memset(ata, 0, sizeof ws->sphere_ata);
    memset(atb, 0, sizeof ws->sphere_atb);
    rewind_rule(rule);
    for (k = 0; k < s->n; k += s->stride) {
        const double *r = s->raw + 3 * k;
        double yp = (r[p] - mean[p]) / spread, yq = (r[q] - mean[q]) / spread;
        double row[3] = {2.0 * yp, 2.0 * yq, 1.0}, rhs = yp * yp + yq * yq;
        if (!keeps(rule, s, k))
            continue;
        kept++;
        sum_field_sq += field_at(s, k) * field_at(s, k);
        sum_axis_sq += r[a] * r[a];
        for (i = 0; i < 3; i++) {
            atb[i] += row[i] * rhs;
            for (j = 0; j < 3; j++)
                ata[i * 3 + j] += row[i] * row[j];
        }
    }
    if (kept < 3 || solve_normal_equations(ws, 3, ata, atb, theta) != 0)
        return -1;
    r_sq = (theta[2] + theta[0] * theta[0] + theta[1] * theta[1]) * spread * spread;
    target_sq = (sum_field_sq - sum_axis_sq) / (double)kept;
    if (!(r_sq > 0.0) || !(target_sq > 0.0))
        return -1;
    k_in = sqrt(r_sq / target_sq);
    for (i = 0; i < NP; i++)
        x[i] = i >= 3 && i < 6 ? 1.0 : 0.0;
    x[3 + p] = x[3 + q] = k_in;
    x[p] = (mean[p] + theta[0] * spread) / k_in;
    x[q] = (mean[q] + theta[1] * spread) / k_in;
    return valid_state(x) ? 0 : -1;
}

/* A start of a reduced model: the held parameters at their nominal values,
 * and the robust limit judged afresh at them (the model's own misfit is
 * in every residual, and is no reading's fault). */
static void hold_start(struct fit_workspace *ws, const sample_set *s, fit_state *st)
{
    if (ws->held == 0)
        return;
    hold_parameters(ws->held, st->x);
    if (st->level != HUGE_VAL)
        st->rule = outliers_beyond(robust_limit(ws, s, st), st->level);
}

/* Concentration, as in least trimmed squares: refit on the half of the
 * readings nearest the fit (1 when that changed the start). A third of the readings from elsewhere
 * (a disturbed stretch, a second sensor, a field that changed) pull the fit on all of them to a
 * compromise from which both groups' residuals look alike; the nearer half is mostly the
 * majority's, and each refit moves further its way. The result is taken only when it halves the
 * median residual over all the readings: it then found a majority the compromise hid, and clean
 * readings keep the plain start. Only with enough readings that half of them are still many. */
static int concentrate(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                       double spread, fit_state *st)
{
    keep_rule rule;
    double plain, x[NP], refit[NP];
    int round;
    if (set_size(s) < CONCENTRATION_MIN)
        return 0;
    plain = median_residual(ws, s, st);
    memcpy(x, st->x, sizeof x);
    for (round = 0; round < 4; round++) {
        outlier_rule half;
        /* the first round's is the plain start's, just found */
        half.limit = half.run_limit = round == 0 ? plain : median_residual(ws, s, st);
        half.beyond_seen = 0;
        keep_inliers(&rule, st->x, &half);
        if (algebraic_start(ws, s, &rule, mean, spread, refit) != 0)
            break;
        memcpy(st->x, refit, sizeof refit);
    }
    if (median_residual(ws, s, st) < 0.5 * plain) {
        refit_on_inliers(ws, s, mean, spread, 0, st);
        return 1;
    }
    memcpy(st->x, x, sizeof x);
    return 0;
}

/* Iterate on the set to convergence, re-deriving c from the sigma of the
 * readings kept until it settles to within `settle` (relative). */
static void iterate_robustly(struct fit_workspace *ws, const fluxcal_fit_options *o,
                             const sample_set *s, double settle, int rounds, fit_state *st)
{
    int round;
    for (round = 0; round < rounds; round++) {
        double limit;
        levenberg_marquardt(ws, o, s, st);
        if (st->rule.limit == HUGE_VAL || st->stop == FLUXCAL_STOP_MAX_ITERATIONS ||
            st->at_x.kept <= NP)
            return;
        limit =
            outlier_limit(st->level * sqrt(st->at_x.kept_squares / (double)(st->at_x.kept - NP)) /
                              truncated_sd(st->level),
                          s->constant);
        if (fabs(limit - st->rule.limit) <= settle * st->rule.limit)
            return;
        st->rule = outliers_beyond(limit, st->level);
        accumulate(st->x, s, &st->rule, ws->jtj, ws->jtr, NULL, NULL, &st->at_x);
    }
}

static int fit_run(const fluxcal_fit_options *o, int debias, size_t n, const double *raw_nT,
                   const double *reference_nT, struct fit_workspace *ws, fluxcal_fit_result *result)
{
    sample_set all, work;
    keep_rule rule;
    fit_state st;
    raw_moduli moduli;
    unsigned char hit[FLUXCAL_COVERAGE_CELLS];
    double mean[3], spread, mean_reference;
    fluxcal_params start;
    size_t i;
    int rc, started;

    result->samples = n;
    ws->held = o->held;
    if (n < FLUXCAL_FIT_MIN_SAMPLES) {
        result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    }
    all.wide = wide_kernels(n);
    rc = scan_samples(all.wide, n, raw_nT, reference_nT, reference_nT ? 0.0 : o->field_nT, mean,
                      &spread, &mean_reference, &moduli);
    if (rc != FLUXCAL_OK)
        return rc;

    all.n = n;
    all.stride = 1;
    all.raw = raw_nT;
    all.reference = reference_nT;
    if (reference_nT) {
        result->reference = FLUXCAL_REFERENCE_PER_SAMPLE;
        all.constant = mean_reference;
    } else if (o->field_nT > 0.0) {
        result->reference = FLUXCAL_REFERENCE_CONSTANT;
        all.constant = o->field_nT;
    } else {
        /* Fit the shape against the data's own spread, then fix the scale. */
        result->reference = FLUXCAL_REFERENCE_RELATIVE;
        all.constant = spread > 0.0 ? spread : 1.0;
    }
    if (!(spread > 1e-12 * (fabs(mean[0]) + fabs(mean[1]) + fabs(mean[2]) + all.constant))) {
        result->unobservable = FLUXCAL_PARAM_ALL;
        return FLUXCAL_ERR_UNOBSERVABLE;
    }

    memset(&st, 0, sizeof st);
    st.level = fluxcal_outlier_level(o->keep_outliers, o->outlier_sigmas, n);
    st.rule = no_outliers();
    work = all;
    if (st.level != HUGE_VAL && n > FIT_WORKING_SET)
        work.stride = (n + FIT_WORKING_SET - 1) / FIT_WORKING_SET;
    keep_all(&rule);
    if (planar_axis(ws->held) >= 0) {
        started = planar_start(ws, &work, &rule, planar_axis(ws->held), mean, spread, st.x);
        if (started == 0 && st.level != HUGE_VAL)
            st.rule = outliers_beyond(robust_limit(ws, &work, &st), st.level);
    } else {
        started = st.level != HUGE_VAL ? robust_start(ws, &work, mean, spread, &st)
                                       : algebraic_start(ws, &all, &rule, mean, spread, st.x);
    }
    if (started != 0) {
        /* No ellipsoid through the data: linearise at their centroid, so
         * the analysis can name what the attitudes leave undetermined. */
        fluxcal_params_identity(&start);
        for (i = 0; i < 3; i++)
            start.bias_nT[i] = mean[i];
        fluxcal_params_to_vector(&start, st.x);
        if (st.level != HUGE_VAL)
            st.rule = outliers_beyond(robust_limit(ws, &work, &st), st.level);
    }
    hold_start(ws, &work, &st);
    if (result->reference == FLUXCAL_REFERENCE_RELATIVE) {
        double corrected, about_centre;
        keep_inliers(&rule, st.x, &st.rule);
        mean_moduli(st.x, &work, &rule, &corrected, &about_centre);
        if (!(about_centre > 0.0) || !isfinite(about_centre) || !(corrected > 0.0)) {
            result->unobservable = FLUXCAL_PARAM_ALL;
            return FLUXCAL_ERR_UNOBSERVABLE;
        }
        rescale_to_field(st.x, corrected, about_centre);
        if (st.rule.limit != HUGE_VAL)
            st.rule = outliers_beyond(st.rule.limit * about_centre / corrected, st.level);
        all.constant = work.constant = about_centre;
    }
    result->field_nT = all.constant;
    result->raw_rms_nT = raw_rms(&moduli, n, reference_nT != NULL, all.constant);

    /* Degenerate attitudes show at the start already; iterating would only
     * wander along the undetermined directions, so judge them here, where
     * the linearisation is still the closed-form one (or the centroid). */
    accumulate(st.x, &work, &st.rule, ws->jtj, ws->jtr, NULL, NULL, &st.at_x);
    assess(ws, o, &st, (double)n / (double)set_size(&work), all.constant, 1, result);
    if (st.level != HUGE_VAL) {
        /* A few wild readings can leave a start so poor that its residuals
         * make every parameter look undetermined: the concentrated start is
         * judged then too, and the plain one's verdict stands only when
         * both are refused. */
        fit_state plain = st;
        unsigned int verdict = result->unobservable;
        /* the start's pass (J^T J, J^T r, sums) still holds when it kept the plain one */
        if (concentrate(ws, &work, mean, spread, &st)) {
            hold_start(ws, &work, &st);
            accumulate(st.x, &work, &st.rule, ws->jtj, ws->jtr, NULL, NULL, &st.at_x);
        }
        if (verdict != 0) {
            assess(ws, o, &st, (double)n / (double)set_size(&work), all.constant, 1, result);
            if (result->unobservable != 0) {
                st = plain;
                accumulate(st.x, &work, &st.rule, ws->jtj, ws->jtr, NULL, NULL, &st.at_x);
                assess(ws, o, &st, (double)n / (double)set_size(&work), all.constant, 1, result);
            }
        }
    }
    if (result->unobservable != 0) {
        pass_sums coverage;
        accumulate(st.x, &all, &st.rule, NULL, NULL, NULL, hit, &coverage);
        st.at_x.cells = coverage.cells;
        return conclude(&st, result);
    }

    iterate_robustly(ws, o, &work, 0.02, 5, &st);
    if (work.stride > 1 && st.stop != FLUXCAL_STOP_MAX_ITERATIONS) {
        /* Finish on every reading, from the normal equations of all of
         * them: the working set's J^T J, scaled up, is within a percent or
         * so, but a step taken with it leaves a percent of itself, and at
         * 10^5 readings that is still above the tolerance: one more pass. */
        accumulate(st.x, &all, &st.rule, ws->jtj, ws->jtr, NULL, NULL, &st.at_x);
        iterate_robustly(ws, o, &all, 0.05, 2, &st);
    }

    if (debias && result->reference != FLUXCAL_REFERENCE_RELATIVE && st.at_x.kept > NP &&
        (ws->held & (FLUXCAL_PARAM_BIT(3) | FLUXCAL_PARAM_BIT(4) | FLUXCAL_PARAM_BIT(5))) == 0) {
        /* |B + eps| exceeds |B| by |eps_perp|^2 / 2|B| = sigma^2 / |B| on
         * average, so least squares on the modulus shrinks the corrected
         * field by that: 0.25 % at a noise of 5 % of the field, negligible
         * at the usual noise. Scaling the correction up by 1 + sigma^2 /
         * |B|^2 undoes it (a relative calibration's scale is pinned to the
         * data instead). */
        double sigma_sq = st.at_x.kept_squares / (double)(st.at_x.kept - NP);
        double grow = 1.0 + sigma_sq / (all.constant * all.constant);
        if (grow > 1.0 + 1e-12)
            rescale_to_field(st.x, 1.0, grow);
    }
    if (result->reference == FLUXCAL_REFERENCE_RELATIVE) {
        /* Pin the arbitrary overall scale: mean corrected modulus = field. */
        double current, unused;
        keep_inliers(&rule, st.x, &st.rule);
        mean_moduli(st.x, &all, &rule, &current, &unused);
        if (current > 0.0 && isfinite(current))
            rescale_to_field(st.x, current, all.constant);
    }

    /* The figures, the outliers and the coverage at the parameters handed
     * out, in one pass; the covariance keeps the last pass's J^T J (the
     * rescalings above move it by parts in 10^4 at most). */
    accumulate(st.x, &all, &st.rule, NULL, NULL, NULL, hit, &st.at_x);
    result->iterations = st.iterations;
    result->stop = st.stop;
    assess(ws, o, &st, 1.0, all.constant, 0, result);
    return conclude(&st, result);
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

size_t fluxcal_next_outlier(const fluxcal_params *params, size_t n, const double *raw,
                            const double *reference, double field, double limit, double run_limit,
                            size_t from, size_t *scanned, size_t *stretch_end, size_t *in_runs)
{
    sample_set s;
    keep_rule rule;
    outlier_rule outliers;
    double x[NP];
    size_t k;
    s.n = n;
    s.stride = 1;
    s.raw = raw;
    s.wide = 0;
    s.reference = reference;
    s.constant = field;
    outliers.limit = limit;
    outliers.run_limit = run_limit;
    outliers.beyond_seen = 0;
    fluxcal_params_to_vector(params, x);
    keep_inliers(&rule, x, &outliers);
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
    fill_begin(&residuals, histogram);
    for (k = 0; k < n; k++) {
        double w[3], u[3], r;
        if (!fluxcal_all_finite(raw + 3 * k, 3) ||
            (reference != NULL && !(isfinite(reference[k]) && reference[k] > 0.0)))
            continue;
        sensor_map_correct(&m, raw + 3 * k, w, u);
        r = sensor_map_modulus(u) - (reference != NULL ? reference[k] : field);
        fill_add(&residuals, fabs(r) / field);
    }
    return outlier_limit(level * ROBUST_SCALE * take_median(&residuals, field), field);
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
        scan_samples(0, n, raw, reference, field, mean, &spread, &mean_reference, &moduli) !=
            FLUXCAL_OK ||
        !(spread > 0.0))
        return 0;
    s.n = n;
    s.stride = n > FIT_WORKING_SET ? (n + FIT_WORKING_SET - 1) / FIT_WORKING_SET : 1;
    s.raw = raw;
    s.wide = wide_kernels(n);
    s.reference = reference;
    s.constant = reference != NULL ? mean_reference : field;
    memset(&st, 0, sizeof st);
    st.level = level;
    fluxcal_params_to_vector(start, st.x);
    memcpy(x, st.x, sizeof x);
    concentrate(ws, &s, mean, spread, &st);
    if (memcmp(x, st.x, sizeof x) == 0)
        return 0;
    accumulate(st.x, &s, &st.rule, NULL, NULL, NULL, NULL, &sums);
    return (size_t)((double)sums.in_runs * (double)n / (double)set_size(&s) + 0.5);
}

/* The kept readings' normalised gradient dr/dx at k under the rule, and r;
 * 0 when the reading is set aside or has no gradient. judged = 0 asks
 * about every reading as if the rule set none aside (r is then set even
 * without a gradient; accumulate() says why). */
static int kept_gradient(keep_rule *rule, const sample_set *s, size_t k, int judged, double g[NP],
                         double *r)
{
    double u[3], norm;
    size_t i;
    if (judged && rule->outliers.limit != HUGE_VAL && !keeps(rule, s, k))
        return 0;
    sensor_map_gradient(&rule->map, s->raw + 3 * k, u, g);
    norm = sensor_map_modulus(u);
    *r = norm - field_at(s, k);
    if (!(norm > 0.0) || !isfinite(norm))
        return 0;
    for (i = 0; i < NP; i++)
        g[i] /= norm;
    return 1;
}

/* c = a b, NP x NP */
static void product(const double *a, const double *b, double *c)
{
    size_t i, j, k;
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++) {
            double acc = 0.0;
            for (k = 0; k < NP; k++)
                acc += a[i * NP + k] * b[k * NP + j];
            c[i * NP + j] = acc;
        }
}

enum { MAX_BLOCKS = 8 };

void fluxcal_block_jackknife(const fluxcal_params *params, size_t n, const double *raw,
                             const double *reference, double field, double limit, double run_limit,
                             unsigned int held, size_t blocks, double variance[9], double ratio[9])
{
    sample_set s;
    keep_rule rule;
    outlier_rule outliers;
    double x[NP], h[NP * NP], h_inv[NP * NP], d[NP], g[NP], r;
    double hb[MAX_BLOCKS][NP * NP], sb[MAX_BLOCKS][NP], ab[MAX_BLOCKS][NP * NP];
    double delta[MAX_BLOCKS][NP], t1[NP * NP], t2[NP * NP], u[NP * NP];
    double expect[NP], sum[NP], sum_sq[NP], squares = 0.0;
    size_t k, b, i, j, kept = 0;
    int hopeful;
    for (i = 0; i < NP; i++) {
        ratio[i] = 1.0;
        variance[i] = 0.0;
    }
    if (blocks < 2 || blocks > MAX_BLOCKS || n < 2 * blocks)
        return;
    s.n = n;
    s.stride = 1;
    s.raw = raw;
    s.wide = 0;
    s.reference = reference;
    s.constant = field;
    outliers.limit = limit > 0.0 ? limit : HUGE_VAL;
    outliers.run_limit = run_limit > 0.0 ? run_limit : HUGE_VAL;
    outliers.beyond_seen = 0;
    fluxcal_params_to_vector(params, x);
    keep_inliers(&rule, x, &outliers);
    /* first as if no reading were beyond the limit, as accumulate() does */
    hopeful = outliers.limit != HUGE_VAL;
again:
    memset(hb, 0, sizeof hb);
    memset(sb, 0, sizeof sb);
    squares = 0.0;
    kept = 0;
    for (k = 0; k < n; k++) {
        int usable = kept_gradient(&rule, &s, k, !hopeful, g, &r);
        if (hopeful && beyond_limit(r, outliers.limit)) {
            hopeful = 0;
            goto again;
        }
        if (!usable)
            continue;
        for (i = 0; i < NP; i++)
            if (held & FLUXCAL_PARAM_BIT(i))
                g[i] = 0.0;
        b = k * blocks / n;
        squares += r * r;
        kept++;
        for (i = 0; i < NP; i++) {
            sb[b][i] += g[i] * r;
            for (j = i; j < NP; j++)
                hb[b][i * NP + j] += g[i] * g[j];
        }
    }
    for (b = 0; b < blocks; b++)
        mirror_upper(hb[b], NP);
    memset(h, 0, sizeof h);
    for (b = 0; b < blocks; b++)
        for (i = 0; i < NP * NP; i++)
            h[i] += hb[b][i];
    hold_normal_equations(held, h, NULL);
    if (kept <= NP)
        return;
    for (i = 0; i < NP; i++) {
        if (!(h[i * NP + i] > 0.0))
            return;
        d[i] = sqrt(h[i * NP + i]);
    }
    if (scaled_inverse(h, d, h_inv) != 0)
        return;
    /* The estimate without stretch b, one Newton step away: x - A_b s_b,
     * A_b = (H - H_b)^-1. */
    for (b = 0; b < blocks; b++) {
        for (i = 0; i < NP * NP; i++)
            t1[i] = h[i] - hb[b][i];
        if (scaled_inverse(t1, d, ab[b]) != 0) {
            /* one stretch holds all there is on some direction: the
             * estimate rests on it alone */
            for (i = 0; i < NP; i++)
                ratio[i] = variance[i] = HUGE_VAL;
            return;
        }
        for (i = 0; i < NP; i++) {
            delta[b][i] = 0.0;
            for (j = 0; j < NP; j++)
                delta[b][i] += ab[b][i * NP + j] * sb[b][j];
        }
    }
    /* What the jackknife comes to for white residuals (fitted ones: the
     * stretches' scores are correlated through the fit, cov(s_b, s_c) =
     * sigma^2 (H_b [b = c] - H_b H^-1 H_c)), per sigma^2: with
     * E_b = A_b H_b, (B - 1) / B [sum_b (E_b A_b - E_b H^-1 E_b^T)
     * - (sum_b E_b A_b - U H^-1 U^T) / B], U = sum_b E_b. Its ratio to
     * the jackknife itself is the evidence, whatever the stretches'
     * leverage (a turntable's rows, a hand-turned sensor's sweep). */
    memset(expect, 0, sizeof expect);
    memset(u, 0, sizeof u);
    for (b = 0; b < blocks; b++) {
        double e[NP * NP];
        product(ab[b], hb[b], e);
        for (i = 0; i < NP * NP; i++)
            u[i] += e[i];
        product(e, ab[b], t1); /* E_b A_b */
        product(e, h_inv, t2); /* E_b H^-1 */
        for (i = 0; i < NP; i++) {
            double quad = 0.0;
            for (j = 0; j < NP; j++)
                quad += t2[i * NP + j] * e[i * NP + j]; /* (E_b H^-1 E_b^T)_ii */
            expect[i] += (1.0 - 1.0 / (double)blocks) * t1[i * NP + i] - quad;
        }
    }
    product(u, h_inv, t2);
    for (i = 0; i < NP; i++) {
        double quad = 0.0;
        for (j = 0; j < NP; j++)
            quad += t2[i * NP + j] * u[i * NP + j]; /* (U H^-1 U^T)_ii */
        expect[i] = (double)(blocks - 1) / (double)blocks * (expect[i] + quad / (double)blocks);
    }
    memset(sum, 0, sizeof sum);
    memset(sum_sq, 0, sizeof sum_sq);
    for (b = 0; b < blocks; b++)
        for (i = 0; i < NP; i++) {
            sum[i] += delta[b][i];
            sum_sq[i] += delta[b][i] * delta[b][i];
        }
    for (i = 0; i < NP; i++) {
        double jack =
            (double)(blocks - 1) / (double)blocks * (sum_sq[i] - sum[i] * sum[i] / (double)blocks);
        double white = expect[i] * squares / (double)(kept - NP);
        variance[i] = jack;
        ratio[i] = white > 0.0 ? jack / white : 1.0;
    }
}
