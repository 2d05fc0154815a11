/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The delete-a-stretch jackknife (calibrate.h): how far the estimate moves
 * with the stretch of the readings it comes from, against what white
 * residuals would give. */
#include "fit_internal.h"

/* The kept readings' normalised gradient dr/dx at k under the rule, and r;
 * 0 when the reading is set aside or has no gradient. judged = 0 asks
 * about every reading as if the rule set none aside (r is then set even
 * without a gradient; fit_accumulate() says why). */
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

/* Each stretch's information H_b and score s_b, and the kept readings'
 * squares, at the estimate. */
typedef struct stretch_sums {
    double h[MAX_BLOCKS][NP * NP], score[MAX_BLOCKS][NP];
    double squares;
    size_t kept;
} stretch_sums;

/* One pass over the readings into the stretches' sums; 0 when a reading
 * beyond the limit turns up in a hopeful pass (one that judged none, as
 * fit_accumulate() first does), which must then be run judging them. */
static int gather_pass(keep_rule *rule, const sample_set *s, unsigned int held, size_t blocks,
                       int hopeful, stretch_sums *sums)
{
    double g[NP], r;
    size_t k, b, i, j;
    memset(sums, 0, sizeof *sums);
    for (k = 0; k < s->n; k++) {
        int usable = kept_gradient(rule, s, k, !hopeful, g, &r);
        if (hopeful && beyond_limit(r, rule->outliers.limit))
            return 0;
        if (!usable)
            continue;
        for (i = 0; i < NP; i++)
            if (held & FLUXCAL_PARAM_BIT(i))
                g[i] = 0.0;
        b = k * blocks / s->n;
        sums->squares += r * r;
        sums->kept++;
        for (i = 0; i < NP; i++) {
            sums->score[b][i] += g[i] * r;
            for (j = i; j < NP; j++)
                sums->h[b][i * NP + j] += g[i] * g[j];
        }
    }
    for (b = 0; b < blocks; b++)
        fit_mirror_upper(sums->h[b], NP);
    return 1;
}

/* The stretches' sums at params, the readings beyond the limits left out
 * (0: none): one pass, or two when the hopeful one meets such a reading. */
static void gather_at(const fluxcal_params *params, size_t n, const double *raw,
                      const double *reference, double field, double limit, double run_limit,
                      unsigned int held, size_t blocks, stretch_sums *sums)
{
    sample_set s = fit_every_reading(n, raw, reference, field);
    keep_rule rule;
    outlier_rule outliers;
    double x[NP];
    outliers.limit = limit > 0.0 ? limit : HUGE_VAL;
    outliers.run_limit = run_limit > 0.0 ? run_limit : HUGE_VAL;
    outliers.beyond_seen = 0;
    fluxcal_params_to_vector(params, x);
    fit_keep_inliers(&rule, x, &outliers);
    if (!gather_pass(&rule, &s, held, blocks, outliers.limit != HUGE_VAL, sums))
        gather_pass(&rule, &s, held, blocks, 0, sums);
}

/* The estimate without stretch b, one Newton step away: x - A_b s_b with
 * A_b = (H - H_b)^-1 (into a[b]); delta[b] = A_b s_b. -1 when one stretch
 * holds all there is on some direction: the estimate rests on it alone. */
static int leave_out_each(const double *h, const double *d, const stretch_sums *sums, size_t blocks,
                          double a[][NP * NP], double delta[][NP])
{
    double without[NP * NP];
    size_t b, i, j;
    for (b = 0; b < blocks; b++) {
        for (i = 0; i < NP * NP; i++)
            without[i] = h[i] - sums->h[b][i];
        if (fit_scaled_inverse(without, d, a[b]) != 0)
            return -1;
        for (i = 0; i < NP; i++) {
            delta[b][i] = 0.0;
            for (j = 0; j < NP; j++)
                delta[b][i] += a[b][i * NP + j] * sums->score[b][j];
        }
    }
    return 0;
}

/* What the jackknife comes to for white residuals (fitted ones: the
 * stretches' scores are correlated through the fit, cov(s_b, s_c) =
 * sigma^2 (H_b [b = c] - H_b H^-1 H_c)), per sigma^2: with E_b = A_b H_b,
 * (B - 1) / B [sum_b (E_b A_b - E_b H^-1 E_b^T) - (sum_b E_b A_b - U H^-1
 * U^T) / B], U = sum_b E_b. Its ratio to the jackknife itself is the
 * evidence, whatever the stretches' leverage (a turntable's rows, a
 * hand-turned sensor's sweep). */
static void white_expectation(const double *h_inv, const stretch_sums *sums, size_t blocks,
                              double a[][NP * NP], double expect[NP])
{
    double u[NP * NP], t1[NP * NP], t2[NP * NP];
    size_t b, i, j;
    memset(expect, 0, NP * sizeof *expect);
    memset(u, 0, sizeof u);
    for (b = 0; b < blocks; b++) {
        double e[NP * NP];
        product(a[b], sums->h[b], e);
        for (i = 0; i < NP * NP; i++)
            u[i] += e[i];
        product(e, a[b], t1);  /* E_b A_b */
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
}

/* The jackknife's variance of each parameter, and its ratio to the white
 * expectation scaled by the residuals' variance. */
static void jackknife_ratio(double delta[][NP], size_t blocks, const double expect[NP],
                            const stretch_sums *sums, double variance[NP], double ratio[NP])
{
    double sum[NP] = {0.0}, sum_sq[NP] = {0.0};
    size_t b, i;
    for (b = 0; b < blocks; b++)
        for (i = 0; i < NP; i++) {
            sum[i] += delta[b][i];
            sum_sq[i] += delta[b][i] * delta[b][i];
        }
    for (i = 0; i < NP; i++) {
        double jack =
            (double)(blocks - 1) / (double)blocks * (sum_sq[i] - sum[i] * sum[i] / (double)blocks);
        double white = expect[i] * sums->squares / (double)(sums->kept - NP);
        variance[i] = jack;
        ratio[i] = white > 0.0 ? jack / white : 1.0;
    }
}

/* The first and second halves (stretches 0 .. blocks/2 - 1 and the rest,
 * the same readings a two-stretch pass would split) each one Newton step
 * from the whole estimate, x - H_h^-1 s_h: their difference and its
 * variance per unit noise. -1 when a half holds too little. */
static int halves_of(const stretch_sums *sums, size_t blocks, unsigned int held,
                     fluxcal_halves *halves)
{
    double h[NP * NP], score[NP], step[2][NP], inv[2][NP * NP], d[NP];
    size_t half, b, i, j;
    for (half = 0; half < 2; half++) {
        memset(h, 0, sizeof h);
        memset(score, 0, sizeof score);
        for (b = half * blocks / 2; b < (half + 1) * blocks / 2; b++) {
            for (i = 0; i < NP * NP; i++)
                h[i] += sums->h[b][i];
            for (i = 0; i < NP; i++)
                score[i] += sums->score[b][i];
        }
        fit_hold_normal_equations(held, h, NULL);
        for (i = 0; i < NP; i++) {
            if (!(h[i * NP + i] > 0.0))
                return -1;
            d[i] = sqrt(h[i * NP + i]);
        }
        if (fit_scaled_inverse(h, d, inv[half]) != 0)
            return -1;
        for (i = 0; i < NP; i++) {
            step[half][i] = 0.0;
            if (!(held & FLUXCAL_PARAM_BIT(i)))
                for (j = 0; j < NP; j++)
                    if (!(held & FLUXCAL_PARAM_BIT(j)))
                        step[half][i] += inv[half][i * NP + j] * score[j];
        }
    }
    for (i = 0; i < NP; i++) {
        int fixed = (held & FLUXCAL_PARAM_BIT(i)) != 0;
        halves->difference[i] = fixed ? 0.0 : step[0][i] - step[1][i];
        halves->variance_per_sigma[i] = fixed ? 0.0 : inv[0][i * NP + i] + inv[1][i * NP + i];
    }
    return 0;
}

void fluxcal_block_jackknife(const fluxcal_params *params, size_t n, const double *raw,
                             const double *reference, double field, double limit, double run_limit,
                             unsigned int held, size_t blocks, double variance[9], double ratio[9],
                             fluxcal_halves *halves)
{
    stretch_sums sums;
    double h[NP * NP], h_inv[NP * NP], d[NP], expect[NP];
    double a[MAX_BLOCKS][NP * NP], delta[MAX_BLOCKS][NP];
    size_t b, i;
    for (i = 0; i < NP; i++) {
        ratio[i] = 1.0;
        variance[i] = 0.0;
    }
    if (halves != NULL)
        halves->has = 0;
    if (blocks < 2 || blocks > MAX_BLOCKS || n < 2 * blocks)
        return;
    gather_at(params, n, raw, reference, field, limit, run_limit, held, blocks, &sums);
    if (halves != NULL && blocks % 2 == 0 && n >= 2 * (NP + 1))
        halves->has = halves_of(&sums, blocks, held, halves) == 0;
    memset(h, 0, sizeof h);
    for (b = 0; b < blocks; b++)
        for (i = 0; i < NP * NP; i++)
            h[i] += sums.h[b][i];
    fit_hold_normal_equations(held, h, NULL);
    if (sums.kept <= NP)
        return;
    for (i = 0; i < NP; i++) {
        if (!(h[i * NP + i] > 0.0))
            return;
        d[i] = sqrt(h[i * NP + i]);
    }
    if (fit_scaled_inverse(h, d, h_inv) != 0)
        return;
    if (leave_out_each(h, d, &sums, blocks, a, delta) != 0) {
        for (i = 0; i < NP; i++)
            ratio[i] = variance[i] = HUGE_VAL;
        return;
    }
    white_expectation(h_inv, &sums, blocks, a, expect);
    jackknife_ratio(delta, blocks, expect, &sums, variance, ratio);
}

int fluxcal_information_stddev(const fluxcal_params *params, size_t n, const double *raw,
                               const double *reference, double field, double limit,
                               unsigned int held, double stddev[9])
{
    stretch_sums sums;
    double h[NP * NP], h_inv[NP * NP], d[NP];
    size_t i;
    gather_at(params, n, raw, reference, field, limit, limit, held, 1, &sums);
    memcpy(h, sums.h[0], sizeof h);
    fit_hold_normal_equations(held, h, NULL);
    if (sums.kept <= NP)
        return -1;
    for (i = 0; i < NP; i++) {
        if (!(h[i * NP + i] > 0.0))
            return -1;
        d[i] = sqrt(h[i * NP + i]);
    }
    if (fit_scaled_inverse(h, d, h_inv) != 0)
        return -1;
    for (i = 0; i < NP; i++)
        stddev[i] = held & FLUXCAL_PARAM_BIT(i) ? 0.0 : sqrt(fmax(h_inv[i * NP + i], 0.0));
    return 0;
}
