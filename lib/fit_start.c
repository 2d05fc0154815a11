/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit's closed-form starts: the algebraic ellipsoid (a sphere
 * when partial coverage fits a hyperboloid), its robust form on the readings
 * near the centroid, the circle of a planar model, the concentration on the
 * majority, and the held parameters. */
#include "fit_internal.h"
#include "quadric.h"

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
int fit_algebraic_start(struct fit_workspace *ws, const sample_set *s, keep_rule *rule,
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

    fit_rewind_rule(rule);
    for (k = 0; k < s->n; k += s->stride) {
        if (!keeps(rule, s, k))
            continue;
        memcpy(kept_raw[queued], s->raw + 3 * k, sizeof kept_raw[queued]);
        kept_field[queued] = field_at(s, k);
        kept++;
        if (++queued == GRADIENT_BLOCK) {
            fit_add_quadric_rows(s->wide, kept_raw, kept_field, queued, mean, spread, sum_ata,
                                 sum_atb, &mean_target);
            queued = 0;
        }
    }
    fit_add_quadric_rows(s->wide, kept_raw, kept_field, queued, mean, spread, sum_ata, sum_atb,
                         &mean_target);
    memcpy(ata, sum_ata, sizeof sum_ata);
    memcpy(atb, sum_atb, sizeof sum_atb);
    if (kept < NQ)
        return -1;
    mean_target /= (double)kept;
    fit_mirror_upper(ata, NQ);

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

    if (fit_solve_normal_equations(ws, NQ, ata, atb, theta) == 0) {
        quadric_matrix(theta, q);
        if (fluxcal_params_from_quadric(q, theta + 6, -1.0, mean_target, mean, spread, x) == 0)
            return 0;
    }
    if (fit_solve_normal_equations(ws, NS, ws->sphere_ata, ws->sphere_atb, theta) == 0) {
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
void fit_mean_moduli(const double x[NP], const sample_set *s, keep_rule *rule, double *corrected,
                     double *about_centre)
{
    fluxcal_params p;
    sensor_map m;
    double centre[3], zero[3] = {0.0, 0.0, 0.0}, sum_u = 0.0, sum_c = 0.0;
    size_t k, kept = 0;
    fluxcal_params_from_vector(&p, x);
    sensor_map_from_params(&m, &p);
    fluxcal_forward(&p, zero, centre);
    fit_rewind_rule(rule);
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
void fit_rescale_to_field(double x[NP], double current_mean, double field)
{
    double c = field / current_mean;
    int i;
    for (i = 0; i < 3; i++) {
        x[i] *= c;
        x[3 + i] /= c;
    }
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
        st->rule = fit_outliers_beyond(fit_robust_limit(ws, s, st), st->level);
        fit_accumulate(st->x, s, &st->rule, NULL, NULL, NULL, NULL, &sums);
        fit_keep_inliers(&rule, st->x, &st->rule);
        if (sums.kept == kept || fit_algebraic_start(ws, s, &rule, mean, spread, refit) != 0)
            break;
        memcpy(st->x, refit, sizeof refit);
        kept = sums.kept;
    }
}

/* The robust start on the working set (fit.h): the closed-form fit of the
 * readings near the centroid, refitted on those the outlier rule keeps.
 * Returns -1 when no ellipsoid fits. */
int fit_robust_start(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                     double spread, fit_state *st)
{
    keep_rule rule;
    histogram_fill distances;
    size_t k, near = 0;
    double unit = 1.0 / spread;
    fit_fill_begin(&distances, ws->histogram);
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
    fit_keep_all(&rule);
    memcpy(rule.centre, mean, sizeof rule.centre);
    median = fit_take_median(&distances, spread);
    for (i = 0; i < sizeof radii / sizeof radii[0]; i++) {
        rule.radius = radii[i] * median;
        if (fit_algebraic_start(ws, s, &rule, mean, spread, st->x) == 0)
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
int fit_planar_axis(unsigned int held)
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

/* The circle through the readings' components across axis a, p^2 + q^2 =
 * 2 c_p p + 2 c_q q + d by least squares over those the rule keeps: its
 * centre and squared radius (raw units), and the mean square of the axis'
 * own readings and of the field. -1 when the readings make none. */
typedef struct circle_fit {
    double centre[2], r_sq, axis_sq, field_sq;
} circle_fit;

static int fit_circle(struct fit_workspace *ws, const sample_set *s, keep_rule *rule, int a,
                      const double mean[3], double spread, circle_fit *c)
{
    int p = (a + 1) % 3, q = (a + 2) % 3;
    double *ata = ws->sphere_ata, *atb = ws->sphere_atb, theta[3], sum_field_sq = 0.0;
    double sum_axis_sq = 0.0;
    size_t k, i, j, kept = 0;
    memset(ata, 0, sizeof ws->sphere_ata);
    memset(atb, 0, sizeof ws->sphere_atb);
    fit_rewind_rule(rule);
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
    if (kept < 3 || fit_solve_normal_equations(ws, 3, ata, atb, theta) != 0)
        return -1;
    c->r_sq = (theta[2] + theta[0] * theta[0] + theta[1] * theta[1]) * spread * spread;
    c->centre[0] = mean[p] + theta[0] * spread;
    c->centre[1] = mean[q] + theta[1] * spread;
    c->axis_sq = sum_axis_sq / (double)kept;
    c->field_sq = sum_field_sq / (double)kept;
    return c->r_sq > 0.0 ? 0 : -1;
}

/* Closed-form start of a planar model (the sensor turned about axis a):
 * the circle, whose radius is the in-plane part of |B| once the
 * out-of-plane component (the axis' reading, its bias and scale held at 0
 * and 1) is taken out; one scale factor for both in-plane axes, angles 0.
 * Neither the ellipsoid nor the sphere of algebraic_start exists for
 * readings on a circle. -1 when the readings do not make one. */
int fit_planar_start(struct fit_workspace *ws, const sample_set *s, keep_rule *rule, int a,
                     const double mean[3], double spread, double x[NP])
{
    int p = (a + 1) % 3, q = (a + 2) % 3;
    circle_fit c;
    double target_sq, k_in;
    size_t i;
    if (fit_circle(ws, s, rule, a, mean, spread, &c) != 0)
        return -1;
    target_sq = c.field_sq - c.axis_sq;
    if (!(target_sq > 0.0))
        return -1;
    k_in = sqrt(c.r_sq / target_sq);
    for (i = 0; i < NP; i++)
        x[i] = i >= 3 && i < 6 ? 1.0 : 0.0;
    x[3 + p] = x[3 + q] = k_in;
    x[p] = c.centre[0] / k_in;
    x[q] = c.centre[1] / k_in;
    return fit_valid_state(x) ? 0 : -1;
}

/* Closed-form start of the offsets model on readings in a plane, where the
 * ellipsoid and the sphere do not exist: the plane is the one across the
 * axis the readings spread least along, the in-plane offsets the circle's
 * centre, and the normal offset where the field's magnitude puts it, the
 * readings' mean along the axis less the out-of-plane component
 * sqrt(|B|^2 - r^2) on the side nearer zero (both fit the modulus; the
 * smaller offset is a sensor's). -1 when they make no circle. */
int fit_plane_offsets_start(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                            double spread, double x[NP])
{
    keep_rule rule;
    circle_fit c;
    double second[3] = {0.0, 0.0, 0.0};
    size_t k;
    int a = 0, i;
    for (k = 0; k < s->n; k += s->stride)
        for (i = 0; i < 3; i++) {
            double d = s->raw[3 * k + i] - mean[i];
            second[i] += d * d;
        }
    for (i = 1; i < 3; i++)
        if (second[i] < second[a])
            a = i;
    fit_keep_all(&rule);
    if (fit_circle(ws, s, &rule, a, mean, spread, &c) != 0)
        return -1;
    for (i = 0; i < NP; i++)
        x[i] = i >= 3 && i < 6 ? 1.0 : 0.0;
    x[(a + 1) % 3] = c.centre[0];
    x[(a + 2) % 3] = c.centre[1];
    x[a] = mean[a] - copysign(sqrt(fmax(c.field_sq - c.r_sq, 0.0)), mean[a]);
    return fit_valid_state(x) ? 0 : -1;
}

/* A start of a reduced model: the held parameters at their nominal values,
 * and the robust limit judged afresh at them (the model's own misfit is
 * in every residual, and is no reading's fault). */
void fit_hold_start(struct fit_workspace *ws, const sample_set *s, fit_state *st)
{
    if (ws->held == 0)
        return;
    hold_parameters(ws->held, st->x);
    if (st->level != HUGE_VAL)
        st->rule = fit_outliers_beyond(fit_robust_limit(ws, s, st), st->level);
}

/* Concentration, as in least trimmed squares: refit on the half of the
 * readings nearest the fit (1 when that changed the start). A third of the readings from elsewhere
 * (a disturbed stretch, a second sensor, a field that changed) pull the fit on all of them to a
 * compromise from which both groups' residuals look alike; the nearer half is mostly the
 * majority's, and each refit moves further its way. The result is taken only when it halves the
 * median residual over all the readings: it then found a majority the compromise hid, and clean
 * readings keep the plain start. Only with enough readings that half of them are still many. */
int fit_concentrate(struct fit_workspace *ws, const sample_set *s, const double mean[3],
                    double spread, fit_state *st)
{
    keep_rule rule;
    double plain, x[NP], refit[NP];
    int round;
    if (set_size(s) < CONCENTRATION_MIN)
        return 0;
    plain = fit_median_residual(ws, s, st);
    memcpy(x, st->x, sizeof x);
    for (round = 0; round < 4; round++) {
        outlier_rule half;
        /* the first round's is the plain start's, just found */
        half.limit = half.run_limit = round == 0 ? plain : fit_median_residual(ws, s, st);
        half.beyond_seen = 0;
        fit_keep_inliers(&rule, st->x, &half);
        if (fit_algebraic_start(ws, s, &rule, mean, spread, refit) != 0)
            break;
        memcpy(st->x, refit, sizeof refit);
    }
    if (fit_median_residual(ws, s, st) < 0.5 * plain) {
        refit_on_inliers(ws, s, mean, spread, 0, st);
        return 1;
    }
    memcpy(st->x, x, sizeof x);
    return 0;
}
