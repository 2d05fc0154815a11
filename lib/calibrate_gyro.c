/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Gyro-aided calibration: the field is fixed in space, so in the gyro's
 * frame it turns against the body, dB/dt = -w x B. Over one interval of
 * the readings, B(t1) = exp(-[phi]x) B(t0) with phi the body's turn, the
 * rates less the gyro's bias integrated over it. With u = C B2 - e the
 * corrected field in the gyro's frame (C = R^T K^-1 A^-1, e = R^T b) the
 * residual of an interval,
 *
 *     r = u1 - exp(-[phi]x) u0,
 *
 * is linear in C and e and leaves their common scale free: the kinematics
 * see the field's direction turn, not its size. That is the constraint of
 * MAGYC (S. Rodriguez-Martinez and G. Troni, IEEE J. Ocean. Eng. 2024; the
 * magyc project's MAGYC-LS and -NLS), here with the nine parameters, the
 * rotation into the gyro's frame and the gyro's bias together, |C|_F = 1
 * holding the scale (the readings' noise then adds the same to the cost
 * for every C: the total least-squares start is not biased by it), and the
 * scale taken from the field (or, relative, from the readings' spread).
 *
 * The fit is least squares, unweighted: weights from the noise follow the
 * estimate and bias it where the field's directions are few. The
 * covariance is the sandwich with each interval's noise and its
 * neighbour's (a reading and a rate each sit in two intervals), the two
 * noises estimated from the residuals, widened to a delete-a-stretch
 * jackknife's where the residuals are correlated in time beyond chance.
 * docs/attitude.md has the argument and the figures. */
#include "calibrate_stages.h"

#define NP 15 /* C (9, row-major), e (3), the gyro's bias (3) */
#define NT 12 /* C and e */
#define STEPS 40
#define ROUNDS 3
#define BLOCKS 4
/* The median length of an isotropic Gaussian 3-vector, in its sigmas. */
#define CHI3_MEDIAN 1.5381722
/* A jackknife's variance beyond white residuals' by more than chance: its
 * 90 % point (widen to it) and its 99.99 % point (a warning), as the
 * nine's (calibrate.h). */
#define JACKKNIFE_WIDEN 2.08
#define JACKKNIFE_WARN 7.03
#define MIN_INTERVALS 16

/* What an interval's residual covariance is made of: the field turned,
 * phi [u0]x (the residual's change per turn error), phi and dt. */
typedef struct noise_parts {
    double phi[9], turned[9], dt;
    double ahead[3]; /* phi u0: what the rates' noise turns, and leaves its length */
    double rule;     /* the integration rule's variance of a turn, per (rate dt)^2 */
} noise_parts;

typedef struct gyro_fit {
    const calibrate_job *job;
    double scale; /* 1 / the readings' mean modulus: the fit's numbers near 1 */
    double limit; /* an interval whose residual is longer is set aside; HUGE_VAL: none */
    size_t skip_from, skip_to; /* intervals left out (a jackknife's stretch) */
    double theta[NT], bias[3];
    unsigned int steps; /* Levenberg-Marquardt steps taken */
    /* The noise the residuals show (the fit's units): a reading's variance
     * per axis and a rate's per axis, (rad/s)^2. */
    double reading_variance, rate_variance;
} gyro_fit;

static size_t given_index(const calibrate_job *job, size_t k)
{
    return job->kept_index != NULL ? job->kept_index[k] : k;
}

/* Whether readings k and k + 1 are consecutive among those given: an
 * interval the gyro's rates span. */
static int interval_exists(const calibrate_job *job, size_t k)
{
    return given_index(job, k + 1) == given_index(job, k) + 1;
}

static double length3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* Whether the readings' interval from given reading g is as long as the
 * one from h, to a tenth: a rate's neighbours then lie on one grid. */
static int even_step(const double *t, size_t g, size_t h)
{
    double dt = t[g + 1] - t[g], other = t[h + 1] - t[h];
    return fabs(other - dt) <= 0.1 * dt;
}

/* The body's turn over the interval from given reading g (its rotation
 * vector): the rates less the bias, integrated by the four-point rule
 * where the neighbours are on the same grid (else the trapezoid), with the
 * coning term of two rates, (dt^2 / 12) w0 x w1. */
static void body_turn(const calibrate_job *job, size_t g, const double bias[3], double turn[3],
                      double *rule)
{
    const double *rate = job->o->gyro_rad_s, *t = job->o->times_s;
    double dt = t[g + 1] - t[g], w0[3], w1[3];
    int four = g > 0 && g + 2 < job->given && even_step(t, g, g - 1) && even_step(t, g, g + 1);
    int a;
    for (a = 0; a < 3; a++) {
        w0[a] = rate[3 * g + a] - bias[a];
        w1[a] = rate[3 * g + 3 + a] - bias[a];
        turn[a] = four ? dt *
                             (13.0 * (w0[a] + w1[a]) - (rate[3 * g - 3 + a] - bias[a]) -
                              (rate[3 * g + 6 + a] - bias[a])) /
                             24.0
                       : 0.5 * dt * (w0[a] + w1[a]);
    }
    /* (13^2 + 13^2 + 1 + 1) / 24^2, and the trapezoid's 1/2 */
    *rule = four ? 340.0 / 576.0 : 0.5;
    turn[0] += dt * dt / 12.0 * (w0[1] * w1[2] - w0[2] * w1[1]);
    turn[1] += dt * dt / 12.0 * (w0[2] * w1[0] - w0[0] * w1[2]);
    turn[2] += dt * dt / 12.0 * (w0[0] * w1[1] - w0[1] * w1[0]);
}

/* The interval from reading k: its residual r, and with jac (3 x NP,
 * row-major) its Jacobian in C, e and the bias. */
static void interval(const gyro_fit *f, const double theta[NT], const double bias[3], size_t k,
                     double r[3], double *jac, noise_parts *parts)
{
    const calibrate_job *job = f->job;
    size_t g0 = given_index(job, k), g1 = g0 + 1;
    double dt = job->o->times_s[g1] - job->o->times_s[g0], x0[3], x1[3], u0[3], u1[3];
    double turn[3], phi[9], rule;
    int a, b, m;
    for (a = 0; a < 3; a++) {
        x0[a] = job->raw[3 * k + a] * f->scale;
        x1[a] = job->raw[3 * k + 3 + a] * f->scale;
    }
    body_turn(job, g0, bias, turn, &rule);
    for (a = 0; a < 3; a++)
        turn[a] = -turn[a];
    fluxcal_rotation_exp(turn, phi);
    for (a = 0; a < 3; a++) {
        u0[a] = -theta[9 + a];
        u1[a] = -theta[9 + a];
        for (b = 0; b < 3; b++) {
            u0[a] += theta[3 * a + b] * x0[b];
            u1[a] += theta[3 * a + b] * x1[b];
        }
    }
    for (a = 0; a < 3; a++) {
        r[a] = u1[a];
        for (m = 0; m < 3; m++)
            r[a] -= phi[3 * a + m] * u0[m];
    }
    if (parts != NULL) {
        parts->dt = dt;
        parts->rule = rule;
        memcpy(parts->phi, phi, sizeof phi);
        for (a = 0; a < 3; a++)
            parts->ahead[a] = phi[3 * a] * u0[0] + phi[3 * a + 1] * u0[1] + phi[3 * a + 2] * u0[2];
        for (a = 0; a < 3; a++) {
            parts->turned[3 * a + 0] = phi[3 * a + 1] * u0[2] - phi[3 * a + 2] * u0[1];
            parts->turned[3 * a + 1] = phi[3 * a + 2] * u0[0] - phi[3 * a + 0] * u0[2];
            parts->turned[3 * a + 2] = phi[3 * a + 0] * u0[1] - phi[3 * a + 1] * u0[0];
        }
    }
    if (jac == NULL)
        return;
    for (a = 0; a < 3; a++) {
        double *row = jac + NP * a;
        for (m = 0; m < 3; m++)
            for (b = 0; b < 3; b++)
                row[3 * m + b] = (a == m ? x1[b] : 0.0) - phi[3 * a + m] * x0[b];
        for (m = 0; m < 3; m++)
            row[9 + m] = (a == m ? -1.0 : 0.0) + phi[3 * a + m];
    }
    /* in the bias by central differences: the turn's rule and its coning
     * term make the exact derivative long, and an approximate one would
     * move the answer along the directions the motion leaves flat (a
     * steady turn ties the gyro's bias to the rotation) */
    for (m = 0; m < 3; m++) {
        double up[3], down[3], t_up[3], t_down[3], p_up[9], p_down[9], h = 1e-7, ignored;
        memcpy(up, bias, sizeof up);
        memcpy(down, bias, sizeof down);
        up[m] += h;
        down[m] -= h;
        body_turn(job, g0, up, t_up, &ignored);
        body_turn(job, g0, down, t_down, &ignored);
        for (a = 0; a < 3; a++) {
            t_up[a] = -t_up[a];
            t_down[a] = -t_down[a];
        }
        fluxcal_rotation_exp(t_up, p_up);
        fluxcal_rotation_exp(t_down, p_down);
        for (a = 0; a < 3; a++) {
            double d = 0.0;
            for (b = 0; b < 3; b++)
                d -= (p_up[3 * a + b] - p_down[3 * a + b]) * u0[b];
            jac[NP * a + 12 + m] = d / (2.0 * h);
        }
    }
}

/* Whether the fit takes the interval from reading k. */
static int counted(const gyro_fit *f, size_t k)
{
    double r[3];
    if (!interval_exists(f->job, k) || (k >= f->skip_from && k < f->skip_to))
        return 0;
    if (f->limit == HUGE_VAL)
        return 1;
    interval(f, f->theta, f->bias, k, r, NULL, NULL);
    return !(length3(r) > f->limit);
}

/* C over its Frobenius norm, e with it, and C's determinant positive. */
static int normalise(double theta[NT])
{
    double norm = 0.0, det;
    int i;
    for (i = 0; i < 9; i++)
        norm += theta[i] * theta[i];
    norm = sqrt(norm);
    det = theta[0] * (theta[4] * theta[8] - theta[5] * theta[7]) -
          theta[1] * (theta[3] * theta[8] - theta[5] * theta[6]) +
          theta[2] * (theta[3] * theta[7] - theta[4] * theta[6]);
    if (!(norm > 0.0) || !isfinite(norm))
        return -1;
    if (det < 0.0)
        norm = -norm;
    for (i = 0; i < NT; i++)
        theta[i] /= norm;
    return 0;
}

/* The total least-squares start with no bias: the smallest direction of
 * the C block's Schur complement, e following from C. */
static int linear_start(gyro_fit *f)
{
    double normal[NT * NT], nee[9], nee_inv[9], reduced[81], eval[9], evec[81], scratch[36];
    double jac[3 * NP], r[3], zero[NT], c[9];
    size_t k;
    int i, j, m;
    memset(normal, 0, sizeof normal);
    memset(zero, 0, sizeof zero);
    for (k = 0; k + 1 < f->job->n; k++) {
        if (!counted(f, k))
            continue;
        interval(f, zero, f->bias, k, r, jac, NULL);
        for (i = 0; i < NT; i++)
            for (j = 0; j < NT; j++)
                for (m = 0; m < 3; m++)
                    normal[NT * i + j] += jac[NP * m + i] * jac[NP * m + j];
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            nee[3 * i + j] = normal[NT * (9 + i) + 9 + j];
    if (fluxcal_scaled_spd(3, nee, 0.0, NULL, NULL, nee_inv) != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    for (i = 0; i < 9; i++)
        for (j = 0; j < 9; j++) {
            double s = normal[NT * i + j];
            int a, b;
            for (a = 0; a < 3; a++)
                for (b = 0; b < 3; b++)
                    s -= normal[NT * i + 9 + a] * nee_inv[3 * a + b] * normal[NT * (9 + b) + j];
            reduced[9 * i + j] = s;
        }
    if (fluxcal_symmetric_eigen(9, reduced, eval, evec, scratch) != 0)
        return FLUXCAL_ERR_NUMERICAL;
    for (i = 0; i < 9; i++)
        c[i] = evec[9 * i + 8];
    for (i = 0; i < 9; i++)
        f->theta[i] = c[i];
    for (i = 0; i < 3; i++) {
        double s = 0.0;
        int a, b;
        for (a = 0; a < 3; a++)
            for (b = 0; b < 9; b++)
                s -= nee_inv[3 * i + a] * normal[NT * (9 + a) + b] * c[b];
        f->theta[9 + i] = s;
    }
    return normalise(f->theta) == 0 ? FLUXCAL_OK : FLUXCAL_ERR_UNOBSERVABLE;
}

/* The residuals' own moments, for the noise: the rates' noise turns the
 * field and leaves its length, so the residual along phi u0 is the
 * readings' alone. Over the intervals counted: that part squared and what
 * it is per unit reading variance; |r|^2, and what it is per unit reading
 * variance and per unit rate variance. */
typedef struct noise_moments {
    double along_sq, along_per_reading, square, square_per_reading, square_per_rate;
} noise_moments;

/* An interval's covariance under the noise, and its covariance with the
 * interval before (prev; a reading sits in two intervals, a rate in two). */
static void noise_blocks(const gyro_fit *f, const noise_parts *p, const noise_parts *prev,
                         double own[9], double cross[9])
{
    const double *c = f->theta;
    double cct[9];
    int i, j, m, n2;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            cct[3 * i + j] = 0.0;
            for (m = 0; m < 3; m++)
                cct[3 * i + j] += c[3 * i + m] * c[3 * j + m];
        }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double pcp = 0.0, tt = 0.0, pc = 0.0, tp = 0.0;
            for (m = 0; m < 3; m++) {
                pc += p->phi[3 * i + m] * cct[3 * m + j];
                tt += p->turned[3 * i + m] * p->turned[3 * j + m];
                tp += p->turned[3 * i + m] * prev->turned[3 * j + m];
                for (n2 = 0; n2 < 3; n2++)
                    pcp += p->phi[3 * i + m] * cct[3 * m + n2] * p->phi[3 * j + n2];
            }
            own[3 * i + j] = f->reading_variance * (cct[3 * i + j] + pcp) +
                             f->rate_variance * p->dt * p->dt * p->rule * tt;
            /* the rules share a rate's noise with weights 13 13 - 1 - 1 over 24:
             * 143 / 576 of dt dt' */
            cross[3 * i + j] = -f->reading_variance * pc +
                               f->rate_variance * p->dt * prev->dt * 143.0 / 576.0 * tp;
        }
}

/* One interval's share of the moments. */
static void add_moments(const gyro_fit *f, const noise_parts *p, const double r[3],
                        noise_moments *mo)
{
    const double *c = f->theta;
    double size = length3(p->ahead), along = 0.0, cct_along = 0.0, turned_sq = 0.0;
    double trace = 0.0;
    int i, m;
    if (!(size > 0.0))
        return;
    for (i = 0; i < 3; i++)
        along += r[i] * p->ahead[i] / size;
    /* a^T (C C^T + phi C C^T phi^T) a, a the unit along phi u0 */
    for (m = 0; m < 3; m++) {
        double ca = 0.0, cpa = 0.0;
        for (i = 0; i < 3; i++) {
            ca += c[3 * i + m] * p->ahead[i] / size;
        }
        for (i = 0; i < 3; i++) {
            int j;
            double phit_a = 0.0;
            for (j = 0; j < 3; j++)
                phit_a += p->phi[3 * j + i] * p->ahead[j] / size;
            cpa += c[3 * i + m] * phit_a;
        }
        cct_along += ca * ca + cpa * cpa;
    }
    for (i = 0; i < 9; i++) {
        turned_sq += p->turned[i] * p->turned[i];
        trace += c[i] * c[i];
    }
    mo->along_sq += along * along;
    mo->along_per_reading += cct_along;
    mo->square += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    mo->square_per_reading += 2.0 * trace;
    mo->square_per_rate += p->rule * p->dt * p->dt * turned_sq;
}

/* The fit's sums at its state: the normal matrix (NP x NP), the gradient
 * and the cost; with meat (may be NULL) the scores' covariance under the
 * noise, J^T Sigma J over the intervals and their neighbours; with moments
 * (may be NULL) the residuals' for the noise. The intervals counted. */
static size_t accumulate(const gyro_fit *f, double normal[NP * NP], double gradient[NP],
                         double *cost, double *meat, noise_moments *moments)
{
    double jac[3 * NP], previous_jac[3 * NP], r[3];
    noise_parts parts, previous;
    size_t k, used = 0;
    int last_counted = 0;
    int i, j, m, n2;
    memset(normal, 0, NP * NP * sizeof *normal);
    memset(gradient, 0, NP * sizeof *gradient);
    if (meat != NULL)
        memset(meat, 0, NP * NP * sizeof *meat);
    if (moments != NULL)
        memset(moments, 0, sizeof *moments);
    *cost = 0.0;
    for (k = 0; k + 1 < f->job->n; k++) {
        /* (whether the interval before was counted, from the last turn) */
        int after_last = last_counted;
        last_counted = counted(f, k);
        if (!last_counted)
            continue;
        interval(f, f->theta, f->bias, k, r, jac, &parts);
        if (moments != NULL)
            add_moments(f, &parts, r, moments);
        if (meat != NULL) {
            double own[9], cross[9];
            noise_blocks(f, &parts, after_last ? &previous : &parts, own, cross);
            for (i = 0; i < NP; i++)
                for (j = 0; j < NP; j++) {
                    double acc = 0.0;
                    for (m = 0; m < 3; m++)
                        for (n2 = 0; n2 < 3; n2++) {
                            acc += jac[NP * m + i] * own[3 * m + n2] * jac[NP * n2 + j];
                            if (after_last)
                                acc +=
                                    jac[NP * m + i] * cross[3 * m + n2] *
                                        previous_jac[NP * n2 + j] +
                                    previous_jac[NP * n2 + i] * cross[3 * m + n2] * jac[NP * m + j];
                        }
                    meat[NP * i + j] += acc;
                }
            memcpy(previous_jac, jac, sizeof jac);
            previous = parts;
        }
        for (i = 0; i < NP; i++) {
            for (m = 0; m < 3; m++)
                gradient[i] -= jac[NP * m + i] * r[m];
            for (j = 0; j <= i; j++)
                for (m = 0; m < 3; m++)
                    normal[NP * i + j] += jac[NP * m + i] * jac[NP * m + j];
        }
        *cost += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        used++;
    }
    for (i = 0; i < NP; i++)
        for (j = 0; j < i; j++)
            normal[NP * j + i] = normal[NP * i + j];
    return used;
}

/* The two noises from the residuals' moments at a consistent estimate:
 * the reading's variance per axis from the residuals along the field
 * (given: held), the rate's from the rest. Each at least 0, the reading's
 * above a millionth of the residuals' so that every block is definite. */
static void estimate_noise(gyro_fit *f, double given)
{
    double normal[NP * NP], gradient[NP], cost, s, g;
    noise_moments mo;
    accumulate(f, normal, gradient, &cost, NULL, &mo);
    if (!(mo.along_per_reading > 0.0) || !(mo.square_per_rate > 0.0))
        return;
    s = given > 0.0 ? given * given : mo.along_sq / mo.along_per_reading;
    g = (mo.square - s * mo.square_per_reading) / mo.square_per_rate;
    f->reading_variance = fmax(s, 1e-6 * mo.square / mo.square_per_reading);
    f->rate_variance = fmax(g, 0.0);
}

/* The normal matrix with C's scale direction pinned: the step then keeps
 * |C|_F (to first order), and the inverse is the covariance's along the
 * rest. */
static void pin_scale(const gyro_fit *f, double normal[NP * NP], double gradient[NP])
{
    double unit[NP], along[NP], trace = 0.0, cross = 0.0, g = 0.0;
    int i, j;
    memset(unit, 0, sizeof unit);
    for (i = 0; i < 9; i++)
        unit[i] = f->theta[i]; /* |C|_F = 1 */
    for (i = 0; i < NP; i++) {
        along[i] = 0.0;
        for (j = 0; j < NP; j++)
            along[i] += normal[NP * i + j] * unit[j];
        cross += unit[i] * along[i];
        trace += normal[NP * i + i];
        g += unit[i] * (gradient != NULL ? gradient[i] : 0.0);
    }
    /* P N P + (trace / NP) u u^T, P = I - u u^T */
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++)
            normal[NP * i + j] +=
                -unit[i] * along[j] - along[i] * unit[j] + (cross + trace / NP) * unit[i] * unit[j];
    if (gradient != NULL)
        for (i = 0; i < NP; i++)
            gradient[i] -= g * unit[i];
}

/* Levenberg-Marquardt from the fit's state, at most steps of it: a step
 * is taken only when it lowers the cost (the weights' directions make the
 * cost far from quadratic away from the answer). */
static int refine(gyro_fit *f, int steps)
{
    double lambda = 1e-4, normal[NP * NP], gradient[NP], cost;
    int step, i;
    if (accumulate(f, normal, gradient, &cost, NULL, NULL) < MIN_INTERVALS)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    for (step = 0; step < steps; step++) {
        double delta[NP], size = 0.0, trial_cost, trial_normal[NP * NP], trial_gradient[NP];
        gyro_fit trial = *f;
        pin_scale(f, normal, gradient);
        if (fluxcal_scaled_spd(NP, normal, lambda, gradient, delta, NULL) != 0)
            return FLUXCAL_ERR_UNOBSERVABLE;
        for (i = 0; i < NT; i++) {
            trial.theta[i] += delta[i];
            size += delta[i] * delta[i];
        }
        for (i = 0; i < 3; i++)
            trial.bias[i] += delta[NT + i];
        if (normalise(trial.theta) != 0)
            return FLUXCAL_ERR_UNOBSERVABLE;
        f->steps++;
        if (accumulate(&trial, trial_normal, trial_gradient, &trial_cost, NULL, NULL) >=
                MIN_INTERVALS &&
            trial_cost <= cost) {
            int small = sqrt(size) < 1e-12 || cost - trial_cost <= 1e-12 * cost;
            *f = trial;
            cost = trial_cost;
            memcpy(normal, trial_normal, sizeof normal);
            memcpy(gradient, trial_gradient, sizeof gradient);
            lambda = fmax(lambda * 0.1, 1e-12);
            if (small)
                break;
        } else {
            accumulate(f, normal, gradient, &cost, NULL, NULL);
            lambda *= 10.0;
            if (lambda > 1e8)
                break;
        }
    }
    return FLUXCAL_OK;
}

/* The median residual length of the intervals, by bisection on a count
 * (fixed memory). */
static double median_residual(const gyro_fit *f)
{
    double low = 0.0, high = 0.0;
    size_t k, total = 0;
    int step;
    for (k = 0; k + 1 < f->job->n; k++) {
        double r[3];
        if (!interval_exists(f->job, k))
            continue;
        interval(f, f->theta, f->bias, k, r, NULL, NULL);
        high = fmax(high, length3(r));
        total++;
    }
    for (step = 0; step < 64; step++) {
        double mid = 0.5 * (low + high);
        size_t below = 0;
        for (k = 0; k + 1 < f->job->n; k++) {
            double r[3];
            if (!interval_exists(f->job, k))
                continue;
            interval(f, f->theta, f->bias, k, r, NULL, NULL);
            below += length3(r) <= mid;
        }
        if (2 * below >= total)
            high = mid;
        else
            low = mid;
    }
    return high;
}

/* The corrected field's mean modulus at the state (the fit's units), and
 * the raw readings' mean distance from the centre it puts them about (nT). */
static void moduli(const gyro_fit *f, double *corrected, double *about_centre)
{
    const calibrate_job *job = f->job;
    double centre[3], inverse[9], det;
    const double *c = f->theta;
    size_t k;
    int i, a, b;
    det = c[0] * (c[4] * c[8] - c[5] * c[7]) - c[1] * (c[3] * c[8] - c[5] * c[6]) +
          c[2] * (c[3] * c[7] - c[4] * c[6]);
    for (a = 0; a < 3; a++)
        for (b = 0; b < 3; b++) {
            int a1 = (b + 1) % 3, a2 = (b + 2) % 3, b1 = (a + 1) % 3, b2 = (a + 2) % 3;
            inverse[3 * a + b] =
                (c[3 * a1 + b1] * c[3 * a2 + b2] - c[3 * a1 + b2] * c[3 * a2 + b1]) / det;
        }
    for (i = 0; i < 3; i++) {
        centre[i] = 0.0;
        for (b = 0; b < 3; b++)
            centre[i] += inverse[3 * i + b] * c[9 + b] / f->scale;
    }
    *corrected = *about_centre = 0.0;
    for (k = 0; k < job->n; k++) {
        double u[3], d[3];
        for (a = 0; a < 3; a++) {
            u[a] = -c[9 + a];
            for (b = 0; b < 3; b++)
                u[a] += c[3 * a + b] * job->raw[3 * k + b] * f->scale;
            d[a] = job->raw[3 * k + a] - centre[a];
        }
        *corrected += length3(u);
        *about_centre += length3(d);
    }
    *corrected /= (double)job->n;
    *about_centre /= (double)job->n;
}

/* The corrected readings' moduli's spread over their mean at the state. */
static double modulus_spread(const gyro_fit *f)
{
    const calibrate_job *job = f->job;
    double sum = 0.0, sum_sq = 0.0, mean;
    size_t k;
    int a, b;
    for (k = 0; k < job->n; k++) {
        double u[3], size;
        for (a = 0; a < 3; a++) {
            u[a] = -f->theta[9 + a];
            for (b = 0; b < 3; b++)
                u[a] += f->theta[3 * a + b] * job->raw[3 * k + b] * f->scale;
        }
        size = length3(u);
        sum += size;
        sum_sq += size * size;
    }
    mean = sum / (double)job->n;
    return mean > 0.0 ? sqrt(fmax(sum_sq / (double)job->n - mean * mean, 0.0)) / mean : 0.0;
}

/* The calibration a state makes, scaled to the field (0: relative, the
 * readings' own spread): the nine and roll, pitch, yaw into q, R, and the
 * field it was scaled to. C s = R^T W with W upper triangular (QR by
 * Gram-Schmidt on C's columns), b = R e s. */
static int state_calibration(const gyro_fit *f, const double theta[NT], double field, double q[12],
                             double rotation[9], fluxcal_params *p, double *scaled_to)
{
    gyro_fit at = *f;
    double corrected, about_centre, s, c[9], qm[9], w[9], e[3], b[3];
    int i, j, m;
    memcpy(at.theta, theta, sizeof at.theta);
    moduli(&at, &corrected, &about_centre);
    if (!(corrected > 0.0))
        return -1;
    *scaled_to = field > 0.0 ? field : about_centre;
    s = *scaled_to / corrected;
    for (i = 0; i < 9; i++)
        c[i] = theta[i] * s * f->scale;
    for (i = 0; i < 3; i++)
        e[i] = theta[9 + i] * s;
    memset(w, 0, sizeof w);
    for (j = 0; j < 3; j++) {
        double v[3], norm;
        for (i = 0; i < 3; i++)
            v[i] = c[3 * i + j];
        for (m = 0; m < j; m++) {
            double dot = qm[m] * c[j] + qm[3 + m] * c[3 + j] + qm[6 + m] * c[6 + j];
            w[3 * m + j] = dot;
            for (i = 0; i < 3; i++)
                v[i] -= dot * qm[3 * i + m];
        }
        norm = length3(v);
        if (!(norm > 0.0))
            return -1;
        w[4 * j] = norm;
        for (i = 0; i < 3; i++)
            qm[3 * i + j] = v[i] / norm;
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            rotation[3 * i + j] = qm[3 * j + i];
    for (i = 0; i < 3; i++)
        b[i] = rotation[3 * i] * e[0] + rotation[3 * i + 1] * e[1] + rotation[3 * i + 2] * e[2];
    fluxcal_params_from_upper(w, b, p);
    fluxcal_params_to_vector(p, q);
    fluxcal_euler_of_rotation(rotation, q + 9);
    return 0;
}

/* The twelve's covariance from the state's (NT x NT), by the Jacobian of
 * state_calibration (central differences). */
static int carry(const gyro_fit *f, double field, const double *theta_cov, double cov[144])
{
    double jac[12 * NT], q0[12], rot[9], scaled;
    fluxcal_params p;
    int i, j, a, b;
    if (state_calibration(f, f->theta, field, q0, rot, &p, &scaled) != 0)
        return -1;
    for (j = 0; j < NT; j++) {
        double up[NT], down[NT], qu[12], qd[12], h = 1e-6;
        memcpy(up, f->theta, sizeof up);
        memcpy(down, f->theta, sizeof down);
        up[j] += h;
        down[j] -= h;
        if (state_calibration(f, up, field, qu, rot, &p, &scaled) != 0 ||
            state_calibration(f, down, field, qd, rot, &p, &scaled) != 0)
            return -1;
        for (i = 0; i < 12; i++) {
            double d = qu[i] - qd[i];
            if (i >= 9)
                d = remainder(d, 2.0 * 3.14159265358979323846);
            jac[NT * i + j] = d / (2.0 * h);
        }
    }
    for (i = 0; i < 12; i++)
        for (j = 0; j < 12; j++) {
            double s = 0.0;
            for (a = 0; a < NT; a++)
                for (b = 0; b < NT; b++)
                    s += jac[NT * i + a] * theta_cov[NP * a + b] * jac[NT * j + b];
            cov[12 * i + j] = s;
        }
    return 0;
}

/* The state's covariance, the sandwich A^-1 (J^T Sigma J) A^-1 with A
 * the normal matrix, the scale pinned, and Sigma the intervals' noise with
 * their neighbours' (least squares unweighted: weights that follow the
 * estimate bias it where the field's directions are few, as an aircraft's
 * are), then C's scale direction taken out (P V P, P = I - u u^T): the
 * state lies on |C|_F = 1, and the calibration it makes does not move
 * along it. */
static int state_covariance(const gyro_fit *f, double cov[NP * NP], size_t *used, double *cost)
{
    double normal[NP * NP], gradient[NP], unit[NP], v[NP * NP], vu[NP], uvu = 0.0;
    double meat[NP * NP], inverse[NP * NP], left[NP * NP];
    int i, j, m;
    *used = accumulate(f, normal, gradient, cost, meat, NULL);
    if (*used < MIN_INTERVALS)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    pin_scale(f, normal, NULL);
    if (fluxcal_scaled_spd(NP, normal, 0.0, NULL, NULL, inverse) != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++) {
            left[NP * i + j] = 0.0;
            for (m = 0; m < NP; m++)
                left[NP * i + j] += inverse[NP * i + m] * meat[NP * m + j];
        }
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++) {
            v[NP * i + j] = 0.0;
            for (m = 0; m < NP; m++)
                v[NP * i + j] += left[NP * i + m] * inverse[NP * m + j];
        }
    memset(unit, 0, sizeof unit);
    for (i = 0; i < 9; i++)
        unit[i] = f->theta[i];
    for (i = 0; i < NP; i++) {
        vu[i] = 0.0;
        for (j = 0; j < NP; j++)
            vu[i] += v[NP * i + j] * unit[j];
        uvu += unit[i] * vu[i];
    }
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++)
            cov[NP * i + j] =
                v[NP * i + j] - unit[i] * vu[j] - vu[i] * unit[j] + uvu * unit[i] * unit[j];
    return fluxcal_all_finite(cov, NP * NP) ? FLUXCAL_OK : FLUXCAL_ERR_UNOBSERVABLE;
}

/* The readings whose every interval was set aside (a spike in one reading
 * spoils both of its intervals, and only those): their count, and the
 * first capacity of them listed (places among the fitted readings). */
static size_t aside_readings(const gyro_fit *f, size_t *list, size_t capacity)
{
    size_t k, count = 0, n = f->job->n;
    for (k = 0; k < n; k++) {
        int before = k > 0 && interval_exists(f->job, k - 1);
        int after = k + 1 < n && interval_exists(f->job, k);
        if ((!before && !after) || (before && counted(f, k - 1)) || (after && counted(f, k)))
            continue;
        if (list != NULL && count < capacity)
            list[count] = k;
        count++;
    }
    return count;
}

/* The inputs the kinematics need: rates and readings finite, times
 * rising; the intervals there are. */
static int check_inputs(const calibrate_job *job, size_t *intervals)
{
    const fluxcal_calibrate_options *o = job->o;
    size_t k;
    if (!fluxcal_all_finite(o->gyro_rad_s, 3 * job->given) ||
        !fluxcal_all_finite(o->times_s, job->given) || !fluxcal_all_finite(job->raw, 3 * job->n))
        return FLUXCAL_ERR_NONFINITE;
    for (k = 1; k < job->given; k++)
        if (!(o->times_s[k] > o->times_s[k - 1]))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    *intervals = 0;
    for (k = 0; k + 1 < job->n; k++)
        *intervals += (size_t)interval_exists(job, k);
    return *intervals < MIN_INTERVALS ? FLUXCAL_ERR_TOO_FEW_SAMPLES : FLUXCAL_OK;
}

/* The set-aside limit from the residuals' median, rounds times, refitting
 * after each. */
static int robust_rounds(gyro_fit *f, double level)
{
    int round, rc = FLUXCAL_OK;
    for (round = 0; round < ROUNDS && rc == FLUXCAL_OK; round++) {
        double median = median_residual(f);
        f->limit = fmax(level * median / CHI3_MEDIAN, 1e-15);
        rc = refine(f, STEPS);
    }
    return rc;
}

/* The delete-a-stretch jackknife of the twelve (a few Levenberg-Marquardt steps
 * from the whole fit without each stretch), and the covariance widened to
 * it where it exceeds the sandwich beyond chance; the largest widening of
 * a 1-sigma (1 when none). */
static double jackknife_widen(const gyro_fit *f, double field, double cov[144], double *evidence)
{
    double q[BLOCKS][12], mean[12], widen[12], rot[9], scaled, largest = 1.0;
    fluxcal_params p;
    size_t intervals = f->job->n - 1;
    int b, i, j;
    *evidence = 1.0;
    if (intervals < BLOCKS * MIN_INTERVALS)
        return 1.0;
    for (b = 0; b < BLOCKS; b++) {
        gyro_fit g = *f;
        g.skip_from = (size_t)b * intervals / BLOCKS;
        g.skip_to = (size_t)(b + 1) * intervals / BLOCKS;
        if (refine(&g, 3) != FLUXCAL_OK ||
            state_calibration(&g, g.theta, field, q[b], rot, &p, &scaled) != 0)
            return 1.0;
    }
    for (i = 0; i < 12; i++) {
        double v = 0.0, ratio;
        mean[i] = 0.0;
        for (b = 0; b < BLOCKS; b++)
            mean[i] += q[b][i] / BLOCKS;
        for (b = 0; b < BLOCKS; b++) {
            double d = q[b][i] - mean[i];
            if (i >= 9)
                d = remainder(d, 2.0 * 3.14159265358979323846);
            v += d * d * (BLOCKS - 1.0) / BLOCKS;
        }
        ratio = cov[13 * i] > 0.0 ? v / cov[13 * i] : 1.0;
        *evidence = fmax(*evidence, ratio);
        widen[i] = ratio > JACKKNIFE_WIDEN ? sqrt(ratio) : 1.0;
        largest = fmax(largest, widen[i]);
    }
    for (i = 0; i < 12; i++)
        for (j = 0; j < 12; j++)
            cov[12 * i + j] *= widen[i] * widen[j];
    return largest;
}

/* The fit itself: the start, the refinement, the rounds of setting
 * aside and the noise; the readings set aside counted (r). */
static int fit_state(gyro_fit *f, fluxcal_calibrate_result *r, double *level)
{
    const calibrate_job *job = f->job;
    const fluxcal_calibrate_options *o = job->o;
    double field = o->field_nT > 0.0 ? o->field_nT : 0.0, corrected, about_centre;
    size_t intervals, aside;
    int rc;
    if ((rc = check_inputs(job, &intervals)) != FLUXCAL_OK)
        return rc;
    f->job = job;
    f->scale = 1.0 / calibrate_raw_radius(job->n, job->raw);
    f->limit = HUGE_VAL;
    if (!(f->scale > 0.0) || !isfinite(f->scale))
        return FLUXCAL_ERR_UNOBSERVABLE;
    if ((rc = linear_start(f)) != FLUXCAL_OK || (rc = refine(f, STEPS)) != FLUXCAL_OK)
        return rc;
    *level = fluxcal_outlier_level(o->keep_outliers, o->outlier_sigmas, intervals);
    if (*level != HUGE_VAL && (rc = robust_rounds(f, *level)) != FLUXCAL_OK)
        return rc;
    estimate_noise(f, o->noise_nT * f->scale);
    if (*level == HUGE_VAL)
        return FLUXCAL_OK;
    /* the limit on the corrected field's turn residual, in nT */
    moduli(f, &corrected, &about_centre);
    aside = aside_readings(f, NULL, 0);
    r->outliers = aside;
    r->outlier_limit_nT = f->limit * (field > 0.0 ? field : about_centre) / corrected;
    return fluxcal_too_many_outliers(aside, job->n) ? FLUXCAL_ERR_OUTLIERS : FLUXCAL_OK;
}

/* The twelve (q: the nine and roll, pitch, yaw; rot) and their covariance
 * and 1-sigma, the state's covariance (for the gyro's bias) into
 * state_cov; the intervals used. */
static int twelve_of(gyro_fit *f, fluxcal_calibrate_result *r, double q[12], double rot[9],
                     double *scaled_to, double state_cov[NP * NP], double cov[144],
                     double stddev[12])
{
    const fluxcal_calibrate_options *o = f->job->o;
    double field = o->field_nT > 0.0 ? o->field_nT : 0.0, cost, t, evidence, v[12], share;
    size_t used;
    int rc, i;
    if ((rc = state_covariance(f, state_cov, &used, &cost)) != FLUXCAL_OK)
        return rc;
    if (state_calibration(f, f->theta, field, q, rot, &r->params, scaled_to) != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    /* a Student t for few intervals, as the nine's noise */
    t = fluxcal_dof_widening(3.0 * (double)used - NP);
    for (i = 0; i < NP * NP; i++)
        state_cov[i] *= t * t;
    if (carry(f, field, state_cov, cov) != 0)
        return FLUXCAL_ERR_UNOBSERVABLE;
    r->correlation_widening = jackknife_widen(f, field, cov, &evidence);
    if (evidence > JACKKNIFE_WARN)
        r->warnings |= FLUXCAL_WARN_CORRELATED;
    for (i = 0; i < 12; i++)
        stddev[i] = sqrt(fmax(cov[13 * i], 0.0));
    /* the scale comes from the corrected readings' mean modulus, whose own
     * spread over the readings is one more error along (b, -k, 0), as a
     * field off by as much; then the field's own 1-sigma */
    for (i = 0; i < 12; i++)
        v[i] = i < 3 ? q[i] : i < 6 ? -q[i] : 0.0;
    share = modulus_spread(f) / sqrt((double)f->job->n);
    if (field > 0.0 && o->field_sigma_nT > 0.0)
        share = hypot(share, o->field_sigma_nT / field);
    calibrate_add_field_share(12, v, share, cov, stddev);
    return FLUXCAL_OK;
}

/* The figures in nT: the raw readings' own turn residual (no correction,
 * no bias) and the fit's, the noise and the outlier limit. */
static void figures(const gyro_fit *f, double scaled_to, double level, fluxcal_calibrate_result *r)
{
    double corrected, about_centre, to_nT, identity[NT], cost = 0.0, raw_cost = 0.0;
    size_t k, used = 0;
    moduli(f, &corrected, &about_centre);
    to_nT = scaled_to / corrected;
    memset(identity, 0, sizeof identity);
    identity[0] = identity[4] = identity[8] = 1.0;
    for (k = 0; k + 1 < f->job->n; k++) {
        double res[3], zero[3] = {0.0, 0.0, 0.0};
        if (!counted(f, k))
            continue;
        interval(f, identity, zero, k, res, NULL, NULL);
        raw_cost += res[0] * res[0] + res[1] * res[1] + res[2] * res[2];
        interval(f, f->theta, f->bias, k, res, NULL, NULL);
        cost += res[0] * res[0] + res[1] * res[1] + res[2] * res[2];
        used++;
    }
    r->raw_rms_nT = sqrt(raw_cost / (double)used) / f->scale;
    r->residual_rms_nT = sqrt(cost / (double)used) * to_nT;
    /* the readings' noise per axis, as the covariance took it */
    r->sigma_nT = sqrt(f->reading_variance) / f->scale;
    if (level != HUGE_VAL)
        r->outlier_limit_nT = f->limit * to_nT;
    r->field_nT = scaled_to;
}

int stage_gyro(const calibrate_job *job, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_calibration *cal = &r->calibration;
    gyro_fit f;
    double state_cov[NP * NP], cov[144], stddev[12], q[12], rot[9], scaled_to, level = HUGE_VAL;
    int rc, i, j;
    r->method = FLUXCAL_METHOD_GYRO;
    r->reference = o->field_nT > 0.0 ? FLUXCAL_REFERENCE_CONSTANT : FLUXCAL_REFERENCE_RELATIVE;
    cal->kind = FLUXCAL_KIND_VECTOR;
    memset(&f, 0, sizeof f);
    f.job = job;
    rc = fit_state(&f, r, &level);
    if (rc == FLUXCAL_OK)
        rc = twelve_of(&f, r, q, rot, &scaled_to, state_cov, cov, stddev);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE)
        r->unobservable = FLUXCAL_PARAM_ALL;
    if (rc != FLUXCAL_OK)
        return rc;
    for (i = 0; i < 9; i++) {
        r->stddev[i] = stddev[i];
        for (j = 0; j < 9; j++)
            r->covariance[9 * i + j] = cov[12 * i + j];
    }
    for (i = 0; i < 3; i++) {
        r->gyro_bias_rad_s[i] = f.bias[i];
        r->gyro_bias_stddev_rad_s[i] = sqrt(fmax(state_cov[NP * (NT + i) + NT + i], 0.0));
    }
    memcpy(cal->rotation, rot, sizeof rot);
    memcpy(cal->rotation_rad, q + 9, sizeof cal->rotation_rad);
    memcpy(cal->rotation_stddev_rad, stddev + 9, sizeof cal->rotation_stddev_rad);
    figures(&f, scaled_to, level, r);
    r->samples = job->n;
    r->iterations = f.steps;
    {
        fluxcal_params none;
        fluxcal_params_identity(&none);
        fluxcal_coverage(&none, job->n, job->raw, &r->coverage_raw);
        fluxcal_coverage(&r->params, job->n, job->raw, &r->coverage);
    }
    if (r->reference == FLUXCAL_REFERENCE_RELATIVE)
        r->warnings |= FLUXCAL_WARN_RELATIVE;
    if (o->noise_nT > 0.0 && r->sigma_nT > 2.0 * o->noise_nT)
        r->warnings |= FLUXCAL_WARN_NOISE_ABOVE_SIGMA;
    if (r->outliers > 0) {
        r->warnings |= FLUXCAL_WARN_OUTLIERS;
        if (o->outlier_indices != NULL)
            calibrate_map_outliers(job,
                                   aside_readings(&f, o->outlier_indices, o->outlier_capacity));
    }
    if (fluxcal_params_check(&r->params) != FLUXCAL_OK)
        return FLUXCAL_ERR_BAD_PARAMS;
    r->unobservable = fluxcal_unobservable_mask(stddev, q, scaled_to, o->unobservable_limit);
    for (i = 9; i < 12; i++)
        if (!(stddev[i] <= o->unobservable_limit))
            r->unobservable |= FLUXCAL_PARAM_BIT(i);
    return r->unobservable != 0 ? FLUXCAL_ERR_UNOBSERVABLE : FLUXCAL_OK;
}
