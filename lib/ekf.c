/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "quadric.h"
#include "sensor_map.h"

enum { NP = FLUXCAL_NPARAMS, NQ = 10, NQ_PACKED = NQ * (NQ + 1) / 2 };

/* The noise estimate gates samples and the innovations count towards the
 * consistency figure once it has this many degrees of freedom. */
#define SETTLED_DOF 20.0
/* After this many gated samples in a row the next one is taken; the paper's
 * filter, refusing this many in a row, has lost the data and falls back on
 * the quadric. */
#define GATE_RUN_LIMIT 25
/* So has it when its normalised innovations average this much over some
 * 32 samples (1 is consistent). */
#define LOST_NIS 25.0
/* In the quadric stage, readings this many fields (the first sample's)
 * from the first sample are refused as no sensor's. */
#define FAR_FROM_ORIGIN 64.0
/* Prior 1-sigma of each quadric coefficient in its normalised coordinates,
 * where the true values are of order one: diffuse, yet finite. */
#define QUADRIC_PRIOR_SD 1e3

/* The quadric stage. |u|^2 = |B|^2 reads y^T Q y + g^T y + c = t in
 * y = (B2 - origin) / scale, t = |B|^2 / scale^2, linear in theta = (Q00 Q11
 * Q22 Q01 Q02 Q12 g0 g1 g2 c). Least squares on it is kept as its sufficient
 * statistics (information matrix, vector and the targets' square sum), so
 * every solve is the exact solution over all samples so far, from any
 * order of attitudes. For a constant field, (Q, g, c - t) scaled by any
 * factor fits as well (a constant quadric fits the data exactly): the
 * estimate is pinned by tr(Q) = tau, with tau the trace of the last
 * physically normalised solution, so that the constraint holds for the true
 * quadric and a varying reference stays exact too. */
struct quadric_stage {
    double info[NQ_PACKED]; /* sum phi phi^T / r, packed upper rows */
    double info_target[NQ]; /* sum phi t / r */
    double target_sq;       /* sum t^2 / r */
    double target_sum;      /* sum t, for the normalisation */
    double theta[NQ];       /* its solution */
    double trace;           /* tau */
    double level;           /* mean target of the samples in the solution */
    double target_mean;     /* level plus the noise's tr(Sigma) / scale^2:
                               |u|^2 / scale^2 on the surface phi.theta = level */
    double rss;             /* residual sum of squares of the solution */
    double origin[3], scale, inv_scale;
    double equation_var; /* r |B|^-2 scale^4: the variance's part that is fixed */
    size_t solved_at;    /* samples in the last solution; 0: none */
    int surrounded;      /* the readings surround the last solution's centre */
};

struct paper_stage {
    /* P = f S S^T, f the noise factor. Potter's square-root form keeps P
     * symmetric and positive semi-definite by construction. */
    double x[NP];
    double sqrt_cov[NP * NP];
};

struct fluxcal_ekf {
    uint32_t tag;
    int stage;
    int estimate_noise, skip_refused, has_quadric, global;
    double gate;
    /* With a global start the quadric's statistics go on gathering every
     * accepted reading after the handover too, so the filter can fall back
     * on them when the paper's filter loses the data. */
    struct quadric_stage q;
    union {
        double chol[NP * NP]; /* quadric stage: the lower factor of T^T A T */
        struct paper_stage p;
    } s;
    double prior_x[NP], prior_sd[NP];
    double noise_var[3];
    double noise_trace;    /* tr(Sigma) at unit factor */
    double noise_trace_sq; /* tr(Sigma^2) at unit factor */
    double field_nT;
    double reference_var;
    double forgetting;
    double forgetting_gain; /* 1/sqrt(forgetting), applied to S */
    double dof_offset;      /* parameters the data have to determine */
    double rss;             /* paper stage: the quadric's rss, then + innovation^2 / variance */
    double nis_sum;
    double recent_nis; /* paper stage: a running mean over some 32 samples */
    size_t count, refused, gated, gated_run, refused_run, handover, handover_floor, nis_count;
    /* the per-sample references of the readings taken in, for the record */
    double reference_sum;
    size_t reference_count;
};

static void quadric_reset(struct quadric_stage *q)
{
    size_t i, k;
    memset(q, 0, sizeof *q);
    for (i = 0, k = 0; i < NQ; k += NQ - i, i++)
        q->info[k] = 1.0 / (QUADRIC_PRIOR_SD * QUADRIC_PRIOR_SD);
    q->trace = 3.0;
}

/* The part of the options a version 1 caller's struct holds. */
#define EKF_OPTIONS_V1_SIZE offsetof(fluxcal_ekf_options, start)

int fluxcal_ekf_options_init(fluxcal_ekf_options *options, unsigned int version)
{
    int i;
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != 1 && version != FLUXCAL_EKF_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, version == 1 ? EKF_OPTIONS_V1_SIZE : sizeof *options);
    options->version = version;
    fluxcal_params_identity(&options->initial);
    for (i = 0; i < 3; i++) {
        options->initial_stddev[i] = 1000.0;
        options->initial_stddev[3 + i] = 0.05;
        options->initial_stddev[6 + i] = 0.05;
        options->noise_nT[i] = 1.0;
    }
    options->initial_covariance = NULL;
    options->field_nT = 0.0;
    options->reference_noise_nT = 0.0;
    options->forgetting = 1.0;
    if (version >= 2) {
        options->start = FLUXCAL_EKF_START_GLOBAL;
        options->estimate_noise = 1;
        options->skip_refused = 1;
        options->gate = 8.0;
    }
    return FLUXCAL_OK;
}

size_t fluxcal_ekf_workspace_size(void)
{
    return FLUXCAL_ALIGN_UP(sizeof(struct fluxcal_ekf));
}

/* The caller's options as a current struct: a version 1 struct is read only
 * up to its size and behaves as version 1 did. */
static int read_options(const fluxcal_ekf_options *in, fluxcal_ekf_options *o)
{
    if (in->version == 1) {
        memcpy(o, in, EKF_OPTIONS_V1_SIZE);
        o->start = FLUXCAL_EKF_START_INITIAL;
        o->estimate_noise = 0;
        o->skip_refused = 0;
        o->gate = 0.0;
        return FLUXCAL_OK;
    }
    if (in->version != FLUXCAL_EKF_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    *o = *in;
    return FLUXCAL_OK;
}

static int check_options(const fluxcal_ekf_options *o)
{
    int i;
    if (!fluxcal_all_finite(o->initial_stddev, 9) || !fluxcal_all_finite(o->noise_nT, 3) ||
        !isfinite(o->field_nT) || !isfinite(o->reference_noise_nT) || !isfinite(o->forgetting) ||
        !isfinite(o->gate))
        return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < 3; i++)
        if (o->noise_nT[i] < 0.0)
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->field_nT < 0.0 || o->reference_noise_nT < 0.0 || o->gate < 0.0)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->start != FLUXCAL_EKF_START_GLOBAL && o->start != FLUXCAL_EKF_START_INITIAL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!(o->forgetting > 0.0 && o->forgetting <= 1.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    /* A factor on no noise at all estimates nothing; the quadric needs a
     * noise to weigh its equations by. */
    if ((o->estimate_noise || o->start == FLUXCAL_EKF_START_GLOBAL) &&
        !(o->noise_nT[0] + o->noise_nT[1] + o->noise_nT[2] + o->reference_noise_nT > 0.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->initial_covariance == NULL) {
        for (i = 0; i < 9; i++) {
            if (!(o->initial_stddev[i] > 0.0))
                return FLUXCAL_ERR_NOT_POSITIVE_DEFINITE;
            /* the covariance it makes must be a number too */
            if (!isfinite(o->initial_stddev[i] * o->initial_stddev[i] * 1e3))
                return FLUXCAL_ERR_INVALID_ARGUMENT;
        }
    }
    return fluxcal_params_check(&o->initial);
}

static int initial_sqrt_cov(const fluxcal_ekf_options *o, double *s)
{
    const size_t n = FLUXCAL_NPARAMS;
    size_t i, j;
    if (o->initial_covariance == NULL) {
        memset(s, 0, n * n * sizeof *s);
        for (i = 0; i < n; i++)
            s[i * n + i] = o->initial_stddev[i];
        return FLUXCAL_OK;
    }
    if (!fluxcal_all_finite(o->initial_covariance, n * n))
        return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < n; i++)
        for (j = 0; j < i; j++) {
            double a = o->initial_covariance[i * n + j], b = o->initial_covariance[j * n + i];
            if (fabs(a - b) > 1e-12 * (fabs(a) + fabs(b)))
                return FLUXCAL_ERR_NOT_POSITIVE_DEFINITE;
        }
    if (fluxcal_cholesky_lower(n, o->initial_covariance, s) != 0)
        return FLUXCAL_ERR_NOT_POSITIVE_DEFINITE;
    return FLUXCAL_OK;
}

int fluxcal_ekf_init(void *workspace, size_t workspace_size, const fluxcal_ekf_options *options,
                     fluxcal_ekf **ekf)
{
    double s[NP * NP];
    fluxcal_ekf_options o;
    struct fluxcal_ekf *f;
    size_t i, k;
    int rc;
    if (ekf == NULL || options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *ekf = NULL;
    rc = read_options(options, &o);
    if (rc == FLUXCAL_OK)
        rc = check_options(&o);
    if (rc == FLUXCAL_OK)
        rc = initial_sqrt_cov(&o, s);
    if (rc == FLUXCAL_OK)
        rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_ekf_workspace_size());
    if (rc != FLUXCAL_OK)
        return rc;
    f = (struct fluxcal_ekf *)workspace;
    fluxcal_params_to_vector(&o.initial, f->prior_x);
    for (i = 0; i < NP; i++) {
        double acc = 0.0;
        for (k = 0; k <= i; k++)
            acc += s[i * NP + k] * s[i * NP + k];
        f->prior_sd[i] = sqrt(acc);
    }
    if (o.start == FLUXCAL_EKF_START_INITIAL) {
        f->stage = FLUXCAL_EKF_STAGE_PAPER;
        memcpy(f->s.p.x, f->prior_x, sizeof f->prior_x);
        memcpy(f->s.p.sqrt_cov, s, sizeof s);
        f->dof_offset = 0.0;
    } else {
        /* The origin and scale are set by the first sample. */
        f->stage = FLUXCAL_EKF_STAGE_QUADRIC;
        f->global = 1;
        quadric_reset(&f->q);
        f->dof_offset = NP;
    }
    f->noise_trace = 0.0;
    f->noise_trace_sq = 0.0;
    for (i = 0; i < 3; i++) {
        f->noise_var[i] = o.noise_nT[i] * o.noise_nT[i];
        f->noise_trace += f->noise_var[i];
        f->noise_trace_sq += f->noise_var[i] * f->noise_var[i];
    }
    f->field_nT = o.field_nT;
    f->reference_var = o.reference_noise_nT * o.reference_noise_nT;
    f->forgetting = o.forgetting;
    f->forgetting_gain = 1.0 / sqrt(o.forgetting);
    f->estimate_noise = o.estimate_noise != 0;
    f->skip_refused = o.skip_refused != 0;
    f->gate = o.gate;
    f->tag = FLUXCAL_TAG_EKF;
    *ekf = f;
    return FLUXCAL_OK;
}

static int valid_handle(const fluxcal_ekf *ekf)
{
    return ekf != NULL && ekf->tag == FLUXCAL_TAG_EKF;
}

/* Degrees of freedom of the noise estimate and its residual sum. */
static double noise_dof(const struct fluxcal_ekf *f)
{
    if (f->stage == FLUXCAL_EKF_STAGE_QUADRIC)
        return f->q.solved_at > 0 ? (double)f->q.solved_at - NP : 0.0;
    return (double)f->count - f->dof_offset;
}

/* The measurement noise is the nominal one times this factor. */
static double factor_from(const struct fluxcal_ekf *f, double rss, double dof)
{
    if (!f->estimate_noise || dof < 1.0)
        return 1.0;
    return fmax(rss / dof, 1e-30);
}

static double noise_factor(const struct fluxcal_ekf *f)
{
    return factor_from(f, f->stage == FLUXCAL_EKF_STAGE_QUADRIC ? f->q.rss : f->rss, noise_dof(f));
}

static double quadric_target(const struct quadric_stage *q, size_t count)
{
    return count > 0 ? q->target_sum / (double)count : 1.0;
}

static void quadric_row(const struct quadric_stage *q, const double raw[3], double phi[NQ])
{
    double y[3];
    int i;
    for (i = 0; i < 3; i++)
        y[i] = (raw[i] - q->origin[i]) * q->inv_scale;
    quadric_row9(y, phi);
    phi[9] = 1.0;
}

/* The parameters of theta, whose surface phi.theta = level is where
 * |u|^2 / scale^2 = target. */
static int quadric_params_for(const struct quadric_stage *q, const double theta[NQ], double target,
                              double x[NP])
{
    double m[9];
    quadric_matrix(theta, m);
    return fluxcal_params_from_quadric(m, theta + 6, theta[9] - q->level, target, q->origin,
                                       q->scale, x);
}

static int quadric_params_at(const struct quadric_stage *q, const double theta[NQ], double x[NP])
{
    return quadric_params_for(q, theta, q->target_mean, x);
}

/* The constraint tr(Q) = tau is eliminated exactly: theta = tau e2 + T psi
 * with psi = (theta0 theta1 theta3 ... theta9) and theta2 = tau - theta0 -
 * theta1. T^T v for a vector v over theta: */
static void reduce(const double v[NQ], double out[NP])
{
    int i;
    out[0] = v[0] - v[2];
    out[1] = v[1] - v[2];
    for (i = 3; i < NQ; i++)
        out[i - 1] = v[i];
}

static void expand(const double psi[NP], double tau, double theta[NQ])
{
    int i;
    theta[0] = psi[0];
    theta[1] = psi[1];
    theta[2] = tau - psi[0] - psi[1];
    for (i = 3; i < NQ; i++)
        theta[i] = psi[i - 1];
}

/* L^-1 v in place (L lower, NP x NP). */
static void forward_solve(const double *l, double *v)
{
    int i, k;
    for (i = 0; i < NP; i++) {
        for (k = 0; k < i; k++)
            v[i] -= l[i * NP + k] * v[k];
        v[i] /= l[i * NP + i];
    }
}

static void backward_solve(const double *l, double *v)
{
    int i, k;
    for (i = NP - 1; i >= 0; i--) {
        for (k = i + 1; k < NP; k++)
            v[i] -= l[k * NP + i] * v[k];
        v[i] /= l[i * NP + i];
    }
}

/* Element (i, j) of a packed symmetric NQ x NQ matrix. */
static double packed_at(const double *packed, int i, int j)
{
    int lo = i < j ? i : j, hi = i < j ? j : i;
    return packed[lo * NQ - lo * (lo - 1) / 2 + (hi - lo)];
}

static void unpack(const double *packed, double *a)
{
    size_t i, j, k;
    for (i = 0, k = 0; i < NQ; i++)
        for (j = i; j < NQ; j++, k++)
            a[i * NQ + j] = a[j * NQ + i] = packed[k];
}

/* The centre -Q^-1 g / 2 of the quadric theta; -1 unless Q is positive
 * definite. */
static int quadric_centre(const double theta[NQ], double centre[3])
{
    double qm[9], l3[9];
    int i;
    quadric_matrix(theta, qm);
    if (fluxcal_cholesky_lower(3, qm, l3) != 0)
        return -1;
    for (i = 0; i < 3; i++)
        centre[i] = -0.5 * theta[6 + i];
    centre[0] /= l3[0];
    centre[1] = (centre[1] - l3[3] * centre[0]) / l3[4];
    centre[2] = (centre[2] - l3[6] * centre[0] - l3[7] * centre[1]) / l3[8];
    centre[2] /= l3[8];
    centre[1] = (centre[1] - l3[7] * centre[2]) / l3[4];
    centre[0] = (centre[0] - l3[3] * centre[1] - l3[6] * centre[2]) / l3[0];
    return 0;
}

/* The quadric's value at its centre, relative to the surface's level:
 * level / (level - c + g^T Q^-1 g / 4) is the factor lambda^-1 by which
 * the gauge tr(Q) = tau scaled the physical quadric (lambda = 1 puts |u| = 0
 * at the centre). -1 unless Q is positive definite. */
static int gauge_ratio(const double theta[NQ], double level, double *ratio)
{
    double centre[3], depth;
    if (quadric_centre(theta, centre) != 0)
        return -1;
    /* level - (the quadric's value at its centre) = level - c + g^T Q^-1 g / 4 */
    depth = level - theta[9] -
            0.5 * (theta[6] * centre[0] + theta[7] * centre[1] + theta[8] * centre[2]);
    *ratio = level / depth;
    return *ratio > 0.0 && isfinite(*ratio) ? 0 : -1;
}

/* Adjusted least squares (Kukush, Markovsky & Van Huffel 2004): with
 * isotropic noise of variance v on y, E[phi phi^T] of a noisy reading has
 * terms in v and v^2 beyond phi phi^T of the true one, which bias the plain
 * solution at high noise and partial coverage. Each term is a polynomial of
 * degree two in y, so its weighted sum over the samples is read off the
 * information matrix's last column (sum phi / r); this subtracts them. Index
 * order: 0-2 y_i^2, 3-5 2 y0 y1, 2 y0 y2, 2 y1 y2, 6-8 y_i, 9 the constant. */
static const int cross_of[3][3] = {{-1, 3, 4}, {3, -1, 5}, {4, 5, -1}};

static void adjust_for_noise(double *a, double *b, double v)
{
    const double *one = a + 9 * NQ; /* sum phi_c / r by the symmetry of a */
    double corr[NQ * NQ];
    int i, j, k;
    memset(corr, 0, sizeof corr);
    for (i = 0; i < 3; i++) {
        /* y_i^2 y_i^2: 6 v y_i^2 + 3 v^2 -> subtract 6 v sq - 3 v^2 one */
        corr[i * NQ + i] = 6.0 * v * one[i] - 3.0 * v * v * one[9];
        for (j = i + 1; j < 3; j++)
            corr[i * NQ + j] = v * (one[i] + one[j]) - v * v * one[9];
        for (j = 0; j < 3; j++)
            for (k = j + 1; k < 3; k++)
                corr[i * NQ + cross_of[j][k]] =
                    (i == j || i == k ? 3.0 : 1.0) * v * one[cross_of[j][k]];
        for (j = 0; j < 3; j++)
            corr[i * NQ + 6 + j] = (i == j ? 3.0 : 1.0) * v * one[6 + j];
        corr[i * NQ + 9] = v * one[9];
        corr[(6 + i) * NQ + 6 + i] = v * one[9];
    }
    for (i = 0; i < 3; i++)
        for (j = i + 1; j < 3; j++) {
            int c = cross_of[i][j], m = 3 - i - j; /* the third index */
            corr[c * NQ + c] = 4.0 * v * (one[i] + one[j]) - 4.0 * v * v * one[9];
            /* the pairs sharing one index: (i,j)(i,m) and (i,j)(j,m) */
            if (cross_of[i][m] > c)
                corr[c * NQ + cross_of[i][m]] = 2.0 * v * one[cross_of[j][m]];
            if (cross_of[j][m] > c)
                corr[c * NQ + cross_of[j][m]] = 2.0 * v * one[cross_of[i][m]];
            corr[c * NQ + 6 + i] = 2.0 * v * one[6 + j];
            corr[c * NQ + 6 + j] = 2.0 * v * one[6 + i];
        }
    for (i = 0; i < NQ; i++)
        for (j = i; j < NQ; j++) {
            a[i * NQ + j] -= corr[i * NQ + j];
            if (j != i)
                a[j * NQ + i] -= corr[i * NQ + j];
        }
    for (i = 0; i < 3; i++)
        b[i] -= v * b[9];
}

/* sum_k |grad_y F(y_k)|^2 / r_k for F = phi.theta, without the samples: each
 * component of grad phi is linear in (y0 y1 y2 1), so the sum is a
 * quadratic form in the moments sum Y Y^T / r, which the information
 * matrix holds. In the gauge lambda it scales as lambda^2, like the
 * residuals, so rss / this is the noise variance in y whatever the gauge and
 * the ellipsoid's shape (to first order, as Sampson's distance). */
static double gradient_sum(const double *a, const double theta[NQ])
{
    double coef[3][4], moments[4][4], total = 0.0;
    int d, i, j, m, n;
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++)
            moments[i][j] = a[(i < 3 ? 6 + i : 9) * NQ + (j < 3 ? 6 + j : 9)];
    for (d = 0; d < 3; d++) {
        /* dF/dy_d = sum_m coef[d][m] Y_m */
        memset(coef[d], 0, sizeof coef[d]);
        coef[d][d] += 2.0 * theta[d];
        for (i = 0; i < 3; i++)
            for (j = i + 1; j < 3; j++) {
                if (i == d)
                    coef[d][j] += 2.0 * theta[cross_of[i][j]];
                if (j == d)
                    coef[d][i] += 2.0 * theta[cross_of[i][j]];
            }
        coef[d][3] += theta[6 + d];
        for (m = 0; m < 4; m++)
            for (n = 0; n < 4; n++)
                total += coef[d][m] * coef[d][n] * moments[m][n];
    }
    return total;
}

/* One solution under tr(Q) = tau with the noise variance v (y units)
 * adjusted for: theta, the factor of its reduced information, the residual
 * sum as the physical gauge would have it and the gauge's ratio. */
static int quadric_pass(const struct quadric_stage *q, double v, double samples_per_var,
                        double theta[NQ], double chol[NP * NP], double *rss, double *ratio)
{
    double a[NQ * NQ], b[NQ], reduced[NP * NP], column[NQ * NP], rhs[NQ], psi[NP], sum;
    size_t i, j, k;
    unpack(q->info, a);
    memcpy(b, q->info_target, sizeof b);
    if (v > 0.0)
        adjust_for_noise(a, b, v);
    /* T^T A T */
    for (i = 0; i < NQ; i++)
        reduce(a + i * NQ, column + i * NP);
    for (j = 0; j < NP; j++) {
        double col[NQ], out[NP];
        for (i = 0; i < NQ; i++)
            col[i] = column[i * NP + j];
        reduce(col, out);
        for (i = 0; i < NP; i++)
            reduced[i * NP + j] = out[i];
    }
    if (fluxcal_cholesky_lower(NP, reduced, chol) != 0)
        return -1;
    /* T^T (b - A tau e2) */
    for (i = 0; i < NQ; i++)
        rhs[i] = b[i] - a[i * NQ + 2] * q->trace;
    reduce(rhs, psi);
    forward_solve(chol, psi);
    backward_solve(chol, psi);
    expand(psi, q->trace, theta);
    if (!fluxcal_all_finite(theta, NQ) || gauge_ratio(theta, q->level, ratio) != 0)
        return -1;
    /* sum (phi.theta - t)^2 / r = theta^T A theta - 2 theta^T b + target_sq,
     * from the readings as they are: the noise is what it measures */
    sum = q->target_sq;
    for (i = 0, k = 0; i < NQ; i++) {
        sum -= 2.0 * theta[i] * q->info_target[i];
        for (j = i; j < NQ; j++, k++)
            sum += (i == j ? 1.0 : 2.0) * theta[i] * theta[j] * q->info[k];
    }
    /* as if every equation had the physical gradient, |grad F|^2 sigma_y^2 = r,
     * so that sum |grad F|^2 / r = n / sigma_y^2 */
    unpack(q->info, a);
    *rss = fmax(sum, 0.0) * samples_per_var / gradient_sum(a, theta);
    return isfinite(*rss) ? 0 : -1;
}

/* Plain least squares first; it gives the noise estimate and the physical
 * trace; then the adjusted solution with that noise, kept when it is an
 * ellipsoid (a poorly covered sphere may make the adjusted information
 * indefinite; the plain solution stands then). When the quadric is no
 * ellipsoid yet, tau starts over. */
static int quadric_solve(struct fluxcal_ekf *f)
{
    struct quadric_stage *q = &f->q;
    double theta[NQ], chol[NP * NP], x[NP], rss, ratio, target, v;
    double dof = (double)f->count - NP, s2 = q->scale * q->scale;
    int pass;
    q->level = quadric_target(q, f->count);
    for (pass = 0; pass < 2; pass++) {
        if (pass == 0) {
            v = 0.0;
        } else {
            v = factor_from(f, q->rss, dof) * f->noise_trace / 3.0 / s2;
        }
        if (quadric_pass(q, v, (double)f->count * s2 / (f->noise_trace / 3.0), theta, chol, &rss,
                         &ratio) != 0) {
            if (pass == 0)
                break;
            continue;
        }
        /* The targets leave out E|eps|^2 = tr(Sigma), a constant that c takes
         * up: on the surface phi.theta = level, |u|^2 = |B|^2 + tr(Sigma) on
         * average. */
        target = q->level + factor_from(f, rss, dof) * f->noise_trace / s2;
        if (quadric_params_for(q, theta, target, x) != 0) {
            if (pass == 0)
                break;
            continue;
        }
        q->target_mean = target;
        memcpy(q->theta, theta, sizeof theta);
        memcpy(f->s.chol, chol, sizeof chol);
        q->rss = rss;
        q->solved_at = f->count;
        q->trace = ratio * q->target_mean / q->level * (theta[0] + theta[1] + theta[2]);
    }
    if (pass == 2)
        return 0;
    q->trace = 3.0;
    return -1;
}

/* The quadric's parameters and, through the Jacobian of that map (central
 * differences: twenty 3x3 Cholesky factorisations), their covariance per unit
 * noise factor. */
static int quadric_estimate(const struct fluxcal_ekf *f, double x[NP], double cov[NP * NP])
{
    const struct quadric_stage *q = &f->q;
    double theta[NQ], plus[NP], minus[NP], jt[NQ * NP], z[NP * NP];
    size_t i, j, k;
    if (q->solved_at == 0 || quadric_params_at(q, q->theta, x) != 0)
        return -1;
    if (cov == NULL)
        return 0;
    memcpy(theta, q->theta, sizeof theta);
    for (j = 0; j < NQ; j++) {
        double h = 1e-6 * (fabs(theta[j]) + 0.01);
        theta[j] = q->theta[j] + h;
        if (quadric_params_at(q, theta, plus) != 0)
            return -1;
        theta[j] = q->theta[j] - h;
        if (quadric_params_at(q, theta, minus) != 0)
            return -1;
        theta[j] = q->theta[j];
        for (i = 0; i < NP; i++)
            jt[j * NP + i] = (plus[i] - minus[i]) / (2.0 * h); /* J^T */
    }
    /* J T (T^T A T)^-1 T^T J^T = Z^T Z with L Z = T^T J^T */
    for (j = 0; j < NP; j++) {
        double v[NQ], out[NP];
        for (i = 0; i < NQ; i++)
            v[i] = jt[i * NP + j];
        reduce(v, out);
        forward_solve(f->s.chol, out);
        for (i = 0; i < NP; i++)
            z[i * NP + j] = out[i];
    }
    for (i = 0; i < NP; i++)
        for (j = 0; j <= i; j++) {
            double acc = 0.0;
            for (k = 0; k < NP; k++)
                acc += z[k * NP + i] * z[k * NP + j];
            cov[i * NP + j] = cov[j * NP + i] = acc;
        }
    return fluxcal_all_finite(cov, NP * NP) ? 0 : -1;
}

/* Whether the readings surround the fitted centre: a fit on part of the
 * sphere can be far off with a small covariance (its bias is not in it), so
 * the handover waits until the readings' mean lies within 0.3 R of the
 * centre and their spread along every direction is at least 0.1 R^2 (a
 * uniform sphere has 0 and 1/3, a hemisphere 0.5 R and 1/12 R^2 along its
 * axis). The moments come from the information matrix. */
static int surrounds_centre(const struct quadric_stage *q, const double theta[NQ])
{
    double centre[3], mean[3], cov[9], lcov[9], weight, radius_sq = 0.0, offset_sq = 0.0;
    int i, j;
    if (quadric_centre(theta, centre) != 0)
        return 0;
    weight = q->info[NQ_PACKED - 1];
    for (i = 0; i < 3; i++)
        mean[i] = packed_at(q->info, 6 + i, 9) / weight;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            cov[i * 3 + j] = packed_at(q->info, 6 + i, 6 + j) / weight - mean[i] * mean[j];
    for (i = 0; i < 3; i++) {
        offset_sq += (mean[i] - centre[i]) * (mean[i] - centre[i]);
        radius_sq += cov[i * 3 + i];
    }
    radius_sq += offset_sq; /* the mean squared distance from the centre */
    if (!(offset_sq <= 0.09 * radius_sq))
        return 0;
    for (i = 0; i < 3; i++)
        cov[i * 3 + i] -= 0.1 * radius_sq;
    return fluxcal_cholesky_lower(3, cov, lcov) == 0;
}

/* Hand over to the paper's filter when the readings surround the centre and
 * every parameter's 1-sigma, as a field error, is within a tenth of
 * sqrt(sigma |B|): the neglected second order term of |u|^2 is then below
 * 1 % of the noise term 2 |B| sigma. */
static void try_handover(struct fluxcal_ekf *f)
{
    double x[NP], p[NP * NP], s[NP * NP];
    double factor = noise_factor(f), field, sigma, limit, rss = f->q.rss;
    size_t i;
    if (quadric_estimate(f, x, p) != 0)
        return;
    f->has_quadric = 1;
    f->q.surrounded = surrounds_centre(&f->q, f->q.theta);
    if (noise_dof(f) < SETTLED_DOF || !f->q.surrounded || f->count < f->handover_floor)
        return;
    field = f->q.scale * sqrt(f->q.target_mean);
    sigma = sqrt(factor * f->noise_trace / 3.0 + factor * f->reference_var);
    limit = 0.1 * sqrt(sigma * field);
    for (i = 0; i < NP; i++)
        if (!(fluxcal_field_error((int)i, sqrt(factor * p[i * NP + i]), x, field) <= limit))
            return;
    if (fluxcal_cholesky_lower(NP, p, s) != 0)
        return;
    memcpy(f->s.p.x, x, sizeof x);
    memcpy(f->s.p.sqrt_cov, s, sizeof s);
    f->rss = rss;
    f->stage = FLUXCAL_EKF_STAGE_PAPER;
    f->handover = f->count;
    f->recent_nis = 1.0;
}

/* Solve after every sample at first, then at every eighth of the count. */
static int quadric_due(const struct quadric_stage *q, size_t count)
{
    size_t every = count / 8;
    return count >= NQ && count - q->solved_at >= (every > 0 ? every : 1);
}

static int refuse(struct fluxcal_ekf *f, int status)
{
    f->refused++;
    if (status == FLUXCAL_ERR_GATED || status == FLUXCAL_ERR_NUMERICAL)
        f->refused_run++;
    if (status == FLUXCAL_ERR_GATED) {
        f->gated++;
        f->gated_run++;
    }
    return status;
}

static int gated(const struct fluxcal_ekf *f, double nu, double variance)
{
    return f->gate > 0.0 && noise_dof(f) >= SETTLED_DOF && f->gated_run < GATE_RUN_LIMIT &&
           nu * nu > f->gate * f->gate * variance;
}

static int quadric_update(struct fluxcal_ekf *f, const double raw[3], double field);

/* The reading's quadric row phi, target t and equation variance r (the
 * equation error |u|^2 - |B|^2 has variance 4 u^T Sigma u, + the
 * reference's; the direction of B is not known to the quadric, so u^T
 * Sigma u is taken as |B|^2 tr(Sigma) / 3). -1 when they are not finite. */
static int quadric_equation(const struct fluxcal_ekf *f, const double raw[3], double field,
                            double phi[NQ], double *t, double *w)
{
    const struct quadric_stage *q = &f->q;
    double check;
    quadric_row(q, raw, phi);
    *t = field * field * q->inv_scale * q->inv_scale;
    *w = 1.0 / (q->equation_var * field * field);
    /* every product quadric_take forms is finite when this is */
    check = *w * (*t * *t + phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    return isfinite(check) && *w > 0.0 ? 0 : -1;
}

static void quadric_take(struct fluxcal_ekf *f, const double phi[NQ], double t, double w)
{
    struct quadric_stage *q = &f->q;
    size_t i, j, k;
    if (f->forgetting < 1.0) {
        for (k = 0; k < NQ_PACKED; k++)
            q->info[k] *= f->forgetting;
        for (i = 0; i < NQ; i++)
            q->info_target[i] *= f->forgetting;
        q->target_sq *= f->forgetting;
    }
    for (i = 0, k = 0; i < NQ; i++) {
        double wi = w * phi[i];
        for (j = i; j < NQ; j++, k++)
            q->info[k] += wi * phi[j];
        q->info_target[i] += wi * t;
    }
    q->target_sq += w * t * t;
    q->target_sum += t;
}

/* Drop everything the quadric stage has taken in, counting it as refused,
 * and begin again at this reading. */
static void restart_quadric(struct fluxcal_ekf *f, const double raw[3], double field)
{
    quadric_reset(&f->q);
    f->refused += f->count; /* the readings taken so far are thrown away */
    f->count = 0;
    f->has_quadric = 0;
    f->gated_run = 0;
    f->refused_run = 0;
    quadric_update(f, raw, field);
}

static int quadric_update(struct fluxcal_ekf *f, const double raw[3], double field)
{
    struct quadric_stage *q = &f->q;
    double phi[NQ], t, w;
    size_t i;
    if (f->count == 0) {
        memcpy(q->origin, raw, sizeof q->origin);
        q->scale = field;
        q->inv_scale = 1.0 / field;
        q->equation_var =
            4.0 * (f->noise_trace / 3.0 + f->reference_var) / (field * field * field * field);
    }
    if (quadric_equation(f, raw, field, phi, &t, &w) != 0)
        return refuse(f, FLUXCAL_ERR_NUMERICAL);
    if (f->gate > 0.0 && f->count > 0 &&
        phi[0] + phi[1] + phi[2] > FAR_FROM_ORIGIN * FAR_FROM_ORIGIN) {
        /* Whatever the quadric, what no sensor could read is refused: a
         * reading this many fields from the first one. When that goes on,
         * the first reading was the odd one: start over. */
        if (f->gated_run + 1 < GATE_RUN_LIMIT)
            return refuse(f, FLUXCAL_ERR_GATED);
        restart_quadric(f, raw, field);
        return FLUXCAL_OK;
    }
    if (q->solved_at > 0 && q->surrounded) {
        /* the innovation gate, once the quadric can be trusted */
        double nu = t, v[NP], spread = 0.0;
        for (i = 0; i < NQ; i++)
            nu -= phi[i] * q->theta[i];
        /* phi^T T (T^T A T)^-1 T^T phi through the factor */
        reduce(phi, v);
        forward_solve(f->s.chol, v);
        for (i = 0; i < NP; i++)
            spread += v[i] * v[i];
        if (gated(f, nu, noise_factor(f) * (1.0 / w + spread)))
            return refuse(f, FLUXCAL_ERR_GATED);
    }
    quadric_take(f, phi, t, w);
    f->gated_run = 0;
    f->refused_run = 0;
    f->count++;
    if (quadric_due(q, f->count)) {
        if (quadric_solve(f) == 0)
            try_handover(f);
        else
            q->solved_at = 0, f->has_quadric = 0;
    }
    return FLUXCAL_OK;
}

/* The paper's filter has lost the data: back to the quadric, which has
 * every reading, and hand over again only when twice as many are in. */
static void fall_back(struct fluxcal_ekf *f)
{
    f->stage = FLUXCAL_EKF_STAGE_QUADRIC;
    f->handover_floor = 2 * f->count;
    f->gated_run = 0;
    f->refused_run = 0;
    f->recent_nis = 0.0;
    if (quadric_solve(f) != 0)
        f->q.solved_at = 0, f->has_quadric = 0;
    else
        f->has_quadric = 1;
}

/* Potter's scalar update of the paper's filter. z - h(x) = |u|^2 - |B|^2 -
 * tr(Sigma), H = dh/dx = -2 g; phi = S^T H^T, a = phi.phi + R, K = S phi / a,
 * S' = S - gamma K phi^T, gamma = 1 / (1 + sqrt(R / a)). Forgetting divides
 * P, i.e. multiplies S by 1/sqrt(forgetting). */
static int paper_update(struct fluxcal_ekf *f, const double raw[3], double field)
{
    struct paper_stage *p = &f->s.p;
    fluxcal_params current, next;
    sensor_map m;
    double u[3], g[NP], phi[NP], gain[NP], x_new[NP], s_new[NP * NP];
    double field_sq = field * field, factor = noise_factor(f), gain_s = f->forgetting_gain;
    double u_sq, nu, r, a, gamma, inv_a, nis;
    size_t i, j;

    fluxcal_params_from_vector(&current, p->x);
    sensor_map_from_params(&m, &current);
    sensor_map_gradient(&m, raw, u, g);
    u_sq = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    nu = u_sq - field_sq - factor * f->noise_trace;
    r = 4.0 * (f->noise_var[0] * u[0] * u[0] + f->noise_var[1] * u[1] * u[1] +
               f->noise_var[2] * u[2] * u[2] + field_sq * f->reference_var) +
        2.0 * factor * f->noise_trace_sq;
    a = r;
    for (j = 0; j < NP; j++) {
        double acc = 0.0;
        for (i = 0; i < NP; i++)
            acc += p->sqrt_cov[i * NP + j] * g[i];
        phi[j] = -2.0 * gain_s * acc;
        a += phi[j] * phi[j];
    }
    if (!(a > 0.0) || !isfinite(a) || !isfinite(nu))
        return refuse(f, FLUXCAL_ERR_NUMERICAL);
    if (gated(f, nu, factor * a))
        return refuse(f, FLUXCAL_ERR_GATED);
    gamma = 1.0 / (1.0 + sqrt(r / a));
    inv_a = gain_s / a;
    for (i = 0; i < NP; i++) {
        double acc = 0.0;
        for (j = 0; j < NP; j++)
            acc += p->sqrt_cov[i * NP + j] * phi[j];
        gain[i] = acc * inv_a;
        x_new[i] = p->x[i] + gain[i] * nu;
    }
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++)
            s_new[i * NP + j] = gain_s * p->sqrt_cov[i * NP + j] - gamma * gain[i] * phi[j];
    fluxcal_params_from_vector(&next, x_new);
    if (fluxcal_params_check(&next) != FLUXCAL_OK || !fluxcal_all_finite(s_new, NP * NP) ||
        !isfinite(f->rss + nu * nu / a))
        return refuse(f, FLUXCAL_ERR_NUMERICAL);
    memcpy(p->x, x_new, sizeof x_new);
    memcpy(p->sqrt_cov, s_new, sizeof s_new);
    if (noise_dof(f) >= SETTLED_DOF) {
        nis = nu * nu / (factor * a);
        f->nis_sum += nis;
        f->nis_count++;
        f->recent_nis += (nis - f->recent_nis) * (1.0 / 32.0);
    }
    f->rss += nu * nu / a;
    f->gated_run = 0;
    f->refused_run = 0;
    f->count++;
    if (f->global) {
        double row[NQ], t, w;
        if (quadric_equation(f, raw, field, row, &t, &w) == 0)
            quadric_take(f, row, t, w);
    }
    return FLUXCAL_OK;
}

static int paper_stage_update(struct fluxcal_ekf *f, const double raw[3], double field)
{
    int rc = paper_update(f, raw, field);
    if (f->global && (f->refused_run >= GATE_RUN_LIMIT ||
                      (f->count >= f->handover + 32 && f->recent_nis > LOST_NIS)))
        fall_back(f);
    return rc;
}

int fluxcal_ekf_update(fluxcal_ekf *ekf, const double raw_nT[3], const double *reference_nT)
{
    double field;
    int rc;
    if (!valid_handle(ekf) || raw_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (reference_nT == NULL && !(ekf->field_nT > 0.0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!fluxcal_all_finite(raw_nT, 3))
        return refuse(ekf, FLUXCAL_ERR_NONFINITE);
    if (reference_nT != NULL) {
        if (!isfinite(*reference_nT))
            return refuse(ekf, FLUXCAL_ERR_NONFINITE);
        if (!(*reference_nT > 0.0))
            return refuse(ekf, FLUXCAL_ERR_BAD_REFERENCE);
        field = *reference_nT;
    } else {
        field = ekf->field_nT;
    }
    rc = ekf->stage == FLUXCAL_EKF_STAGE_QUADRIC ? quadric_update(ekf, raw_nT, field)
                                                 : paper_stage_update(ekf, raw_nT, field);
    if (rc == FLUXCAL_OK && reference_nT != NULL) {
        ekf->reference_sum += field;
        ekf->reference_count++;
    }
    return rc;
}

static int is_refusal(int status)
{
    return status == FLUXCAL_ERR_NONFINITE || status == FLUXCAL_ERR_BAD_REFERENCE ||
           status == FLUXCAL_ERR_NUMERICAL || status == FLUXCAL_ERR_GATED;
}

int fluxcal_ekf_update_n(fluxcal_ekf *ekf, size_t n, const double *raw_nT,
                         const double *reference_nT, size_t *processed)
{
    size_t k;
    int rc = FLUXCAL_OK;
    if (processed != NULL)
        *processed = 0;
    if (!valid_handle(ekf) || (n > 0 && raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        rc = fluxcal_ekf_update(ekf, raw_nT + 3 * k, reference_nT ? reference_nT + k : NULL);
        if (rc != FLUXCAL_OK && !(ekf->skip_refused && is_refusal(rc)))
            break;
        rc = FLUXCAL_OK;
    }
    if (processed != NULL)
        *processed = k;
    return rc;
}

int fluxcal_ekf_estimate(const fluxcal_ekf *ekf, fluxcal_params *params)
{
    double x[NP];
    if (!valid_handle(ekf) || params == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (ekf->stage == FLUXCAL_EKF_STAGE_PAPER)
        memcpy(x, ekf->s.p.x, sizeof x);
    else if (!ekf->has_quadric || quadric_estimate(ekf, x, NULL) != 0)
        memcpy(x, ekf->prior_x, sizeof x);
    fluxcal_params_from_vector(params, x);
    return FLUXCAL_OK;
}

int fluxcal_ekf_covariance(const fluxcal_ekf *ekf, double covariance[81])
{
    double x[NP], factor;
    size_t i, j, k;
    if (!valid_handle(ekf) || covariance == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    factor = noise_factor(ekf);
    if (ekf->stage == FLUXCAL_EKF_STAGE_PAPER) {
        const double *s = ekf->s.p.sqrt_cov;
        for (i = 0; i < NP; i++)
            for (j = 0; j <= i; j++) {
                double acc = 0.0;
                for (k = 0; k < NP; k++)
                    acc += s[i * NP + k] * s[j * NP + k];
                covariance[i * NP + j] = factor * acc;
                covariance[j * NP + i] = factor * acc;
            }
    } else if (ekf->has_quadric && quadric_estimate(ekf, x, covariance) == 0) {
        for (i = 0; i < NP * NP; i++)
            covariance[i] *= factor;
    } else {
        memset(covariance, 0, NP * NP * sizeof *covariance);
        for (i = 0; i < NP; i++)
            covariance[i * NP + i] = ekf->prior_sd[i] * ekf->prior_sd[i];
    }
    return FLUXCAL_OK;
}

size_t fluxcal_ekf_count(const fluxcal_ekf *ekf)
{
    return valid_handle(ekf) ? ekf->count : 0;
}

int fluxcal_ekf_stats_init(fluxcal_ekf_stats *stats, unsigned int version)
{
    if (stats == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_EKF_STATS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(stats, 0, sizeof *stats);
    stats->version = version;
    return FLUXCAL_OK;
}

int fluxcal_ekf_get_stats(const fluxcal_ekf *ekf, fluxcal_ekf_stats *stats)
{
    double factor;
    if (!valid_handle(ekf) || stats == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (stats->version != FLUXCAL_EKF_STATS_VERSION)
        return FLUXCAL_ERR_VERSION;
    factor = noise_factor(ekf);
    fluxcal_ekf_stats_init(stats, FLUXCAL_EKF_STATS_VERSION);
    stats->accepted = ekf->count;
    stats->refused = ekf->refused;
    stats->gated = ekf->gated;
    stats->stage = ekf->stage;
    stats->handover = ekf->handover;
    stats->has_estimate = ekf->stage == FLUXCAL_EKF_STAGE_PAPER || ekf->has_quadric;
    stats->noise_factor = factor;
    stats->sigma_nT = sqrt(factor * ekf->noise_trace / 3.0);
    stats->dof = ekf->estimate_noise ? fmax(noise_dof(ekf), 0.0) : 0.0;
    stats->consistency = ekf->nis_count > 0 ? ekf->nis_sum / (double)ekf->nis_count : 0.0;
    stats->consistency_samples = ekf->nis_count;
    return FLUXCAL_OK;
}

int fluxcal_ekf_calibration(const fluxcal_ekf *ekf, fluxcal_calibration *calibration)
{
    fluxcal_ekf_stats stats;
    fluxcal_calibration *c = calibration;
    int i, rc;
    if (!valid_handle(ekf) || c == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = fluxcal_calibration_init(c, c->version);
    if (rc != FLUXCAL_OK)
        return rc;
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    fluxcal_ekf_get_stats(ekf, &stats);
    fluxcal_ekf_estimate(ekf, &c->params);
    fluxcal_ekf_covariance(ekf, c->covariance);
    for (i = 0; i < NP; i++)
        c->stddev[i] = sqrt(fmax(c->covariance[i * NP + i], 0.0));
    c->method = FLUXCAL_METHOD_EKF;
    if (ekf->field_nT > 0.0) {
        c->reference = FLUXCAL_REFERENCE_CONSTANT;
        c->field_nT = ekf->field_nT;
    } else {
        c->reference = FLUXCAL_REFERENCE_PER_SAMPLE;
        c->field_nT =
            ekf->reference_count > 0 ? ekf->reference_sum / (double)ekf->reference_count : 0.0;
    }
    c->samples = ekf->count;
    c->sigma_nT = stats.sigma_nT;
    c->consistency = stats.consistency;
    c->handover = stats.handover;
    c->refused = stats.refused;
    /* the noise it was given, when one number and not estimated; sqrt of a
     * square is the number again in binary floating point */
    if (!ekf->estimate_noise && ekf->noise_var[0] == ekf->noise_var[1] &&
        ekf->noise_var[1] == ekf->noise_var[2])
        c->noise_nT = sqrt(ekf->noise_var[0]);
    return FLUXCAL_OK;
}
