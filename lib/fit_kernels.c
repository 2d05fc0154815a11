/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit's passes over the readings: the scan that validates them,
 * the pass that gathers the robust cost, J^T J and J^T r, the histogram and
 * the coverage, and the algebraic start's rows. Each loop over readings is
 * a kernel over a run of 32 (lib/README.md, "Vector kernels"). */
#include <float.h>

#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__)) &&     \
    !defined(FLUXCAL_PORTABLE)
#include <cpuid.h>
#endif

#include "fit_internal.h"
#include "quadric.h"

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

int fit_wide_kernels(size_t n)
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
    double e_sum = 0.0, e_sum_sq = 0.0, shift, least_sq = HUGE_VAL, most_sq = 0.0;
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
        least_sq = fmin(least_sq, modulus_sq);
        most_sq = fmax(most_sq, modulus_sq);
        e = sqrt(modulus_sq) - target;
        e_sum += e;
        e_sum_sq += e * e;
    }
    if (!valid) {
        /* nothing the caller reads, but every output set */
        mean[0] = mean[1] = mean[2] = *spread = *mean_reference = 0.0;
        moduli->shift = moduli->sum = moduli->sum_sq = moduli->least_sq = moduli->most_sq = 0.0;
        return first_invalid(n, raw, reference);
    }
    moduli->shift = shift;
    moduli->sum = e_sum;
    moduli->sum_sq = e_sum_sq;
    moduli->least_sq = least_sq;
    moduli->most_sq = most_sq;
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

int fit_scan_samples(int wide, size_t n, const double *raw, const double *reference, double field,
                     double mean[3], double *spread, double *mean_reference, raw_moduli *moduli)
{
#ifdef FIT_AVX_KERNELS
    if (wide)
        return scan_samples_avx(n, raw, reference, field, mean, spread, mean_reference, moduli);
#endif
    (void)wide;
    return scan_samples_body(n, raw, reference, field, mean, spread, mean_reference, moduli);
}

/* Readings whose normalised gradients a pass gathers before it adds them
 * to J^T J and J^T r: the sums then run along contiguous columns in
 * independent pairs, which the compiler turns into vector arithmetic, where
 * one rank-1 update per reading costs a load and a store per entry. */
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

/* The run's readings one at a time: those the rule sets aside (judge)
 * cost limit^2 and count in the runs when they lie in one; the others go
 * into the sums, the histogram and the coverage. counts[j]: whether the
 * j-th adds its gradient. */
FIT_KERNEL void judge_run(const reading_run *run, const sample_set *s, keep_rule *keep, int judge,
                          double limit_sq, histogram_fill *histogram, unsigned char *hit,
                          unsigned char *counts, pass_sums *t)
{
    double unit = 1.0 / s->constant;
    size_t j;
    for (j = 0; j < run->used; j++) {
        size_t at = run->first + j * s->stride;
        double r = RUN_RESIDUAL(run)[j], r_sq = r * r;
        counts[j] = 0;
        if (judge && !keeps(keep, s, at)) {
            t->cost += limit_sq;
            t->in_runs += (size_t)in_run(keep, at);
            continue;
        }
        counts[j] = run->norm[j] > 0.0;
        if (histogram)
            fill_add(histogram, fabs(r) * unit);
        t->cost += r_sq;
        t->kept_squares += r_sq;
        t->kept++;
        if (hit && t->cells < FLUXCAL_COVERAGE_CELLS) { /* all hit: nothing to add */
            double u[3];
            int cell;
            u[0] = run->u[0][j];
            u[1] = run->u[1][j];
            u[2] = run->u[2][j];
            cell = fluxcal_coverage_cell(u);
            if (cell >= 0 && !hit[cell]) {
                hit[cell] = 1;
                t->cells++;
            }
        }
    }
}

/* One pass under the rule (fit_accumulate); 0 when it hoped to meet no
 * reading beyond the limit and met one. The readings are corrected a run at
 * a time; every sum still adds them one by one in the set's order. */
static int accumulate_pass(keep_rule *keep, const sample_set *s, const outlier_rule *rule,
                           int hopeful, double *jtj, double *jtr, histogram_fill *histogram,
                           unsigned char *hit, pass_sums *out)
{
    gradient_block block;
    reading_run run;
    double limit_sq = rule->limit == HUGE_VAL ? HUGE_VAL : rule->limit * rule->limit;
    int judged = rule->limit != HUGE_VAL;
    /* the sums in locals: through out and jtr, which may alias the readings
     * as far as the compiler knows, every reading would wait on the last
     * one's store */
    pass_sums t;
    double gradient[NP];
    size_t k, j;
    memset(&t, 0, sizeof t);
    memset(gradient, 0, sizeof gradient);
    block.used = 0;
    if (hit)
        memset(hit, 0, FLUXCAL_COVERAGE_CELLS);
    if (jtj)
        memset(jtj, 0, NP * NP * sizeof *jtj);
    for (k = 0; k < s->n; k = run.first + run.used * s->stride) {
        unsigned char counts[GRADIENT_BLOCK]; /* which readings count, with a gradient */
        correct_run(s->wide, &keep->map, s, k, &run);
        if (hopeful) {
            int beyond = 0;
            for (j = 0; j < GRADIENT_BLOCK; j++)
                beyond |= beyond_limit(RUN_RESIDUAL(&run)[j], rule->limit);
            if (beyond)
                return 0;
        }
        t.count += run.used;
        if ((!judged || hopeful) && !histogram && !hit) {
            /* every reading counts: no call in the loop, so the sums
             * stay in registers (a call would spill them) */
            double sum = t.kept_squares;
            for (j = 0; j < run.used; j++) {
                counts[j] = run.norm[j] > 0.0;
                sum += RUN_RESIDUAL(&run)[j] * RUN_RESIDUAL(&run)[j];
            }
            t.cost = t.kept_squares = sum;
            t.kept += run.used;
        } else {
            judge_run(&run, s, keep, judged && !hopeful, limit_sq, histogram, hit, counts, &t);
        }
        if (!jtj && !jtr)
            continue;
        run_gradients(s->wide, &keep->map, &run, jtj != NULL);
        if (jtj)
            add_run(s->wide, &run, counts, &block, jtj, gradient);
        else
            add_run_gradient(s->wide, &run, counts, gradient);
    }
    if (jtj) {
        add_gradients(s->wide, &block, jtj, gradient);
        fit_mirror_upper(jtj, NP);
    }
    if (jtr)
        memcpy(jtr, gradient, sizeof gradient);
    *out = t;
    return 1;
}

/* The pass first runs as if no reading were beyond the rule's limit: then
 * the rule sets nothing aside (a stretch needs a reading beyond the limit
 * in its run), so its look-ahead, which computes every residual a second
 * time (a third of a fit on clean data), is not needed, and the sums are
 * the same to the bit. The first reading beyond the limit starts the pass
 * again with the look-ahead, and the rule remembers it: the next passes
 * under it take the look-ahead from the start, instead of perhaps running
 * most of the way again (outliers near the end). */
void fit_accumulate(const double x[NP], const sample_set *s, outlier_rule *rule, double *jtj,
                    double *jtr, histogram_fill *histogram, unsigned char *hit, pass_sums *out)
{
    keep_rule keep;
    int hopeful = rule->limit != HUGE_VAL && histogram == NULL && !rule->beyond_seen;
    fit_keep_inliers(&keep, x, rule);
    if (!accumulate_pass(&keep, s, rule, hopeful, jtj, jtr, histogram, hit, out)) {
        rule->beyond_seen = 1;
        accumulate_pass(&keep, s, rule, 0, jtj, jtr, histogram, hit, out);
    }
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

void fit_add_quadric_rows(int wide, double raw[][3], const double *field, size_t count,
                          const double mean[3], double spread, double ata[NQ * NQ], double atb[NQ],
                          double *mean_target)
{
    add_quadric_rows(wide, raw, field, count, mean, spread, ata, atb, mean_target);
}
