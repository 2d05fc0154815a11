/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The stages around the nine parameters: the reference log before the fit,
 * the vector calibration instead of it, the temperature terms after it. */
#include "calibrate_stages.h"

/* The smallest and the largest of n > 0 values. */
static void span(size_t n, const double *v, double *low, double *high)
{
    size_t k;
    *low = *high = v[0];
    for (k = 1; k < n; k++) {
        *low = fmin(*low, v[k]);
        *high = fmax(*high, v[k]);
    }
}

/* The readings' temperature range. */
static void temperature_range(const calibrate_job *job, fluxcal_calibration *c)
{
    c->has_temperature_range = 1;
    span(job->n, job->temperature, &c->temperature_range_C[0], &c->temperature_range_C[1]);
}

/* The span of the readings' times and of the log on their clock. */
static void log_spans(const fluxcal_calibrate_options *o, size_t n, fluxcal_reference_log *log)
{
    span(n, o->times_s, &log->first_s, &log->last_s);
    log->log_first_s = o->log_t_s[0] + o->log_offset_s;
    log->log_last_s = o->log_t_s[o->log_count - 1] + o->log_offset_s;
}

int stage_reference_log(calibrate_job *job, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_reference_log *log = &r->calibration.reference_log;
    size_t given = job->given, kept, k;
    double *raw = (double *)(void *)((char *)job->ws + FLUXCAL_ALIGN_UP(job->ws_size));
    double *reference = raw + 3 * given, *temperature = reference + given;
    size_t *index = (size_t *)(void *)(temperature + given);
    int rc =
        fluxcal_reference_at(o->log_count, o->log_t_s, o->log_nT, o->log_offset_s, o->log_max_gap_s,
                             given, o->times_s, job->raw, raw, reference, index, &kept);
    log->used = 1;
    log->entries = o->log_count;
    log->offset_s = o->log_offset_s;
    log->max_gap_s = o->log_max_gap_s;
    fluxcal_copy_name(log->file, sizeof log->file, o->reference_log_name);
    if (rc != FLUXCAL_OK)
        return rc;
    log_spans(o, given, log);
    log->dropped = given - kept;
    if (log->dropped > 0)
        r->warnings |= FLUXCAL_WARN_REFERENCE_GAPS;
    if (job->temperature != NULL) {
        for (k = 0; k < kept; k++)
            temperature[k] = job->temperature[index[k]];
        job->temperature = temperature;
    }
    job->raw = raw;
    job->reference = reference;
    job->kept_index = index;
    job->n = kept;
    r->samples = kept;
    return kept < FLUXCAL_FIT_MIN_SAMPLES ? FLUXCAL_ERR_TOO_FEW_SAMPLES : FLUXCAL_OK;
}

void calibrate_map_outliers(const calibrate_job *job, size_t count)
{
    size_t i, listed = count < job->o->outlier_capacity ? count : job->o->outlier_capacity;
    if (job->kept_index == NULL || job->o->outlier_indices == NULL)
        return;
    for (i = 0; i < listed; i++)
        job->o->outlier_indices[i] = job->kept_index[job->o->outlier_indices[i]];
}

/* The vector fit's numbers into the result's nine-parameter fields and the
 * record's rotation. */
static void take_vector(const calibrate_job *job, const fluxcal_vector_result *v,
                        fluxcal_calibrate_result *r)
{
    fluxcal_calibration *c = &r->calibration;
    fluxcal_params identity;
    int i, j;
    r->params = v->params;
    for (i = 0; i < 9; i++) {
        r->stddev[i] = v->stddev[i];
        for (j = 0; j < 9; j++)
            r->covariance[9 * i + j] = v->covariance[12 * i + j];
    }
    r->raw_rms_nT = v->raw_rms_nT;
    r->residual_rms_nT = v->residual_rms_nT;
    r->sigma_nT = v->sigma_nT;
    r->field_nT = v->field_nT;
    r->iterations = v->iterations;
    r->outlier_limit_nT = v->outlier_limit_nT;
    r->correlation_widening = 0.0; /* not judged: the jackknife is the modulus fit's */
    fluxcal_params_identity(&identity);
    fluxcal_coverage(&identity, job->n, job->raw, &r->coverage_raw);
    fluxcal_coverage(&v->params, job->n, job->raw, &r->coverage);
    memcpy(c->rotation, v->rotation, sizeof c->rotation);
    memcpy(c->rotation_rad, v->rotation_rad, sizeof c->rotation_rad);
    memcpy(c->rotation_stddev_rad, v->stddev + 9, sizeof c->rotation_stddev_rad);
}

/* The body-frame field C^T f for one attitude q (body to NED). */
static void body_field(const double q[4], const double f[3], double out[3])
{
    double c[9];
    int i;
    fluxcal_quaternion_matrix(q, c);
    for (i = 0; i < 3; i++)
        out[i] = c[i] * f[0] + c[3 + i] * f[1] + c[6 + i] * f[2];
}

int calibrate_body_references(const fluxcal_calibrate_options *o, size_t n, const double ned[3],
                              double *body)
{
    size_t k;
    for (k = 0; k < n; k++) {
        const double *q = o->attitude_q + 4 * k;
        const double *f =
            o->field_ned_per_reading_nT != NULL ? o->field_ned_per_reading_nT + 3 * k : ned;
        int rc = fluxcal_quaternion_check(q);
        if (rc == FLUXCAL_OK && !(isfinite(f[0]) && isfinite(f[1]) && isfinite(f[2])))
            rc = FLUXCAL_ERR_NONFINITE;
        if (rc != FLUXCAL_OK)
            return rc;
        body_field(q, f, body + 3 * k);
    }
    return FLUXCAL_OK;
}

/* Reading k's residual under a fit against the field f: the corrected
 * field less R C^T f. */
static void attitude_residual(const calibrate_job *job, const fluxcal_vector_result *v,
                              const double f[3], size_t k, double out[3])
{
    double u[3], b[3];
    int i;
    fluxcal_correct(&v->params, job->raw + 3 * k, u);
    body_field(job->o->attitude_q + 4 * k, f, b);
    for (i = 0; i < 3; i++)
        out[i] = u[i] - (v->rotation[3 * i] * b[0] + v->rotation[3 * i + 1] * b[1] +
                         v->rotation[3 * i + 2] * b[2]);
}

static int fit_against(const calibrate_job *job, const fluxcal_vector_options *vo,
                       const double f[3], fluxcal_vector_result *v)
{
    int rc = calibrate_body_references(job->o, job->n, f, job->body);
    fluxcal_vector_result_init(v, FLUXCAL_VECTOR_RESULT_VERSION);
    return rc != FLUXCAL_OK ? rc : fluxcal_vector_fit(vo, job->n, job->raw, job->body, v);
}

static void twelve_of(const fluxcal_vector_result *v, double x[12])
{
    fluxcal_params_to_vector(&v->params, x);
    memcpy(x + 9, v->rotation_rad, sizeof v->rotation_rad);
}

#define FIELD_ITERATIONS 8

/* The field moved from the one given by a along the directions d. */
static void moved_field(const double given[3], double d[3][3], const double a[3], double f[3])
{
    int i;
    for (i = 0; i < 3; i++)
        f[i] = given[i] + a[0] * d[0][i] + a[1] * d[1][i] + a[2] * d[2][i];
}

/* A NED field known only to field_sigma_nT per component is one error
 * shared by every reading: the fit's noise cannot hold it, and taken as
 * noise it both biases the estimate and inflates its 1-sigma. Its length
 * the readings cannot tell from the scale factors (the modulus fit's case:
 * it goes into the covariance as the field's share). Its two components
 * across the field they can, with varied attitudes: those are estimated
 * with the fit under a prior of field_sigma_nT, by Gauss-Newton over the
 * fit's profile (each step the fit again at the field moved a little
 * along each, the residuals' change per nT from it), and the fit is then
 * the one at the field found. The twelve's covariance is widened by
 * J P J^T, J their change per nT of field, P the three components'
 * covariance (their posterior across the field, the prior along it). *v
 * becomes that final fit; extra the widening (12 x 12). */
static int attitude_field_solve(const calibrate_job *job, const fluxcal_vector_options *vo,
                                fluxcal_vector_result *v, double extra[144])
{
    const fluxcal_calibrate_options *o = job->o;
    const double *given = o->field_ned_nT;
    double sigma_f = o->field_sigma_nT, length = o->field_nT, step = fmax(1.0, 1e-4 * length);
    double dir[3][3], across[3] = {0.0, 0.0, 0.0}, posterior[4] = {0.0, 0.0, 0.0, 0.0};
    double jac[12][3], x0[12];
    int iteration, a, i, j, rc;
    memset(extra, 0, 144 * sizeof *extra);
    if (!(sigma_f > 0.0) || o->field_ned_per_reading_nT != NULL || !(length > 0.0))
        return FLUXCAL_OK;
    /* along the field, and two directions across it */
    for (i = 0; i < 3; i++)
        dir[0][i] = given[i] / length;
    {
        int least = fabs(dir[0][0]) < fabs(dir[0][1]) ? (fabs(dir[0][0]) < fabs(dir[0][2]) ? 0 : 2)
                                                      : (fabs(dir[0][1]) < fabs(dir[0][2]) ? 1 : 2);
        double e[3] = {0.0, 0.0, 0.0}, norm;
        e[least] = 1.0;
        dir[1][0] = dir[0][1] * e[2] - dir[0][2] * e[1];
        dir[1][1] = dir[0][2] * e[0] - dir[0][0] * e[2];
        dir[1][2] = dir[0][0] * e[1] - dir[0][1] * e[0];
        norm = sqrt(dir[1][0] * dir[1][0] + dir[1][1] * dir[1][1] + dir[1][2] * dir[1][2]);
        for (i = 0; i < 3; i++)
            dir[1][i] /= norm;
        dir[2][0] = dir[0][1] * dir[1][2] - dir[0][2] * dir[1][1];
        dir[2][1] = dir[0][2] * dir[1][0] - dir[0][0] * dir[1][2];
        dir[2][2] = dir[0][0] * dir[1][1] - dir[0][1] * dir[1][0];
    }
    for (iteration = 0; iteration <= FIELD_ITERATIONS; iteration++) {
        fluxcal_vector_result moved[3]; /* [0] unused: along the field is exact */
        double f[3], normal[4], gradient[2], det, noise = fmax(v->sigma_nT, 1e-9);
        double limit = v->outlier_limit_nT;
        size_t k;
        moved_field(given, dir, across, f);
        for (a = 1; a < 3; a++) {
            double shift[3], g[3];
            memcpy(shift, across, sizeof shift);
            shift[a] += step;
            moved_field(given, dir, shift, g);
            if ((rc = fit_against(job, vo, g, &moved[a])) != FLUXCAL_OK)
                return rc;
        }
        twelve_of(v, x0);
        for (a = 1; a < 3; a++) {
            double x[12];
            twelve_of(&moved[a], x);
            for (i = 0; i < 12; i++)
                jac[i][a] = (x[i] - x0[i]) / step;
        }
        /* along the field exactly (a refit's own rounding, times the prior,
         * would pass for an effect): a field longer by e is the same
         * readings with the scale factors larger by 1 + e / |B| and the
         * offsets smaller by it, nothing else */
        for (i = 0; i < 12; i++)
            jac[i][0] = i < 3 ? -x0[i] / length : i < 6 ? x0[i] / length : 0.0;
        if (iteration == FIELD_ITERATIONS)
            break;
        /* the two across: the readings' normal equations and the prior's */
        normal[0] = normal[3] = 1.0 / (sigma_f * sigma_f);
        normal[1] = normal[2] = 0.0;
        gradient[0] = across[1] / (sigma_f * sigma_f);
        gradient[1] = across[2] / (sigma_f * sigma_f);
        for (k = 0; k < job->n; k++) {
            double r0[3], d[2][3];
            attitude_residual(job, v, f, k, r0);
            if (limit > 0.0 && sqrt(r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]) > limit)
                continue; /* the fit set it aside */
            for (a = 0; a < 2; a++) {
                double shift[3], g[3], r1[3];
                memcpy(shift, across, sizeof shift);
                shift[a + 1] += step;
                moved_field(given, dir, shift, g);
                attitude_residual(job, &moved[a + 1], g, k, r1);
                for (i = 0; i < 3; i++)
                    d[a][i] = (r1[i] - r0[i]) / step;
            }
            for (i = 0; i < 2; i++) {
                for (j = 0; j < 2; j++)
                    normal[2 * i + j] +=
                        (d[i][0] * d[j][0] + d[i][1] * d[j][1] + d[i][2] * d[j][2]) /
                        (noise * noise);
                gradient[i] +=
                    (d[i][0] * r0[0] + d[i][1] * r0[1] + d[i][2] * r0[2]) / (noise * noise);
            }
        }
        det = normal[0] * normal[3] - normal[1] * normal[2];
        if (!(det > 0.0))
            break;
        posterior[0] = normal[3] / det;
        posterior[1] = posterior[2] = -normal[1] / det;
        posterior[3] = normal[0] / det;
        {
            double move1 = posterior[0] * gradient[0] + posterior[1] * gradient[1];
            double move2 = posterior[2] * gradient[0] + posterior[3] * gradient[1];
            across[1] -= move1;
            across[2] -= move2;
            /* converged: one more pass for the change per nT at the field found */
            if (fabs(move1) < 1e-3 && fabs(move2) < 1e-3)
                iteration = FIELD_ITERATIONS - 1;
        }
        moved_field(given, dir, across, f);
        if ((rc = fit_against(job, vo, f, v)) != FLUXCAL_OK)
            return rc;
    }
    /* the references back at the field found (the steps moved them), for
     * the outliers' list */
    {
        double f[3];
        moved_field(given, dir, across, f);
        if ((rc = calibrate_body_references(o, job->n, f, job->body)) != FLUXCAL_OK)
            return rc;
    }
    /* the covariance of the three: the prior along, the posterior across */
    for (i = 0; i < 12; i++)
        for (j = 0; j < 12; j++)
            extra[12 * i + j] = jac[i][0] * jac[j][0] * sigma_f * sigma_f +
                                jac[i][1] * (posterior[0] * jac[j][1] + posterior[1] * jac[j][2]) +
                                jac[i][2] * (posterior[2] * jac[j][1] + posterior[3] * jac[j][2]);
    return FLUXCAL_OK;
}

/* ArduPilot's consistency limits (AP_Compass.h: AP_COMPASS_MAX_XYZ_ANG_DIFF,
 * _XY_ANG_DIFF, _XY_LENGTH_DIFF in mG) and PX4's (COM_ARM_MAG_ANG's default). */
#define ARDUPILOT_XYZ_ANGLE_RAD (90.0 * PI_CONSISTENCY / 180.0)
#define ARDUPILOT_XY_ANGLE_RAD (60.0 * PI_CONSISTENCY / 180.0)
#define ARDUPILOT_XY_LENGTH_NT (200.0 * 100.0)
#define PX4_ANGLE_RAD (60.0 * PI_CONSISTENCY / 180.0)
#define PI_CONSISTENCY 3.14159265358979323846

static double angle_of(const double *a, const double *b, int n)
{
    double dot = 0.0, aa = 0.0, bb = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        dot += a[i] * b[i];
        aa += a[i] * a[i];
        bb += b[i] * b[i];
    }
    if (!(aa > 0.0 && bb > 0.0))
        return 0.0;
    return acos(fmax(-1.0, fmin(1.0, dot / sqrt(aa * bb))));
}

/* The two sensors' agreement after the alignment, over every reading
 * (set aside or not: what the vehicle would see), and the warning. */
static void sensors_consistency(const calibrate_job *job, const fluxcal_vector_result *v,
                                fluxcal_calibrate_result *r)
{
    fluxcal_calibration *c = &r->calibration;
    double sum = 0.0, worst = 0.0, xy_worst = 0.0, xy_length = 0.0;
    size_t k;
    for (k = 0; k < job->n; k++) {
        const double *other = job->vectors + 3 * k;
        double u[3], mine[3], d[2], a;
        int i;
        fluxcal_correct(&v->params, job->raw + 3 * k, u);
        for (i = 0; i < 3; i++) /* into the other's frame: R^T u */
            mine[i] = v->rotation[i] * u[0] + v->rotation[3 + i] * u[1] + v->rotation[6 + i] * u[2];
        a = angle_of(mine, other, 3);
        sum += a * a;
        worst = fmax(worst, a);
        xy_worst = fmax(xy_worst, angle_of(mine, other, 2));
        d[0] = mine[0] - other[0];
        d[1] = mine[1] - other[1];
        xy_length = fmax(xy_length, sqrt(d[0] * d[0] + d[1] * d[1]));
    }
    c->consistency_angle_rms_rad = job->n > 0 ? sqrt(sum / (double)job->n) : 0.0;
    c->consistency_angle_max_rad = worst;
    c->consistency_xy_angle_max_rad = xy_worst;
    c->consistency_xy_length_max_nT = xy_length;
    if (worst > ARDUPILOT_XYZ_ANGLE_RAD || worst > PX4_ANGLE_RAD ||
        xy_worst > ARDUPILOT_XY_ANGLE_RAD || xy_length > ARDUPILOT_XY_LENGTH_NT)
        r->warnings |= FLUXCAL_WARN_SENSORS_DISAGREE;
}

/* The other sensor's calibration is known only to its covariance, one
 * error shared by every reference: the twelve's covariance is widened by
 * J P J^T, P the other's nine's covariance and J the twelve's change per
 * unit of each (a refit with the references corrected by the nine moved by
 * their 1-sigma, one at a time). The references are put back after. */
static int reference_uncertainty(const calibrate_job *job, const fluxcal_vector_options *vo,
                                 const fluxcal_vector_result *v, double extra[144])
{
    const fluxcal_calibration *other = job->o->against;
    double *refs = (double *)job->vectors, x0[12], jac[12][9], moved_x[9];
    int i, j, a, rc = FLUXCAL_OK;
    size_t k;
    memset(extra, 0, 144 * sizeof *extra);
    if (other->kind != FLUXCAL_KIND_SENSOR) /* (its other terms' covariance is not the nine's) */
        return FLUXCAL_OK;
    twelve_of(v, x0);
    for (a = 0; a < 9 && rc == FLUXCAL_OK; a++) {
        fluxcal_params moved;
        fluxcal_vector_result refit;
        double h = sqrt(other->covariance[10 * a]), x[12];
        if (!(h > 0.0)) {
            for (i = 0; i < 12; i++)
                jac[i][a] = 0.0;
            continue;
        }
        fluxcal_params_to_vector(&other->params, moved_x);
        moved_x[a] += h;
        fluxcal_params_from_vector(&moved, moved_x);
        for (k = 0; k < job->n; k++)
            fluxcal_correct(&moved, job->against_raw + 3 * k, refs + 3 * k);
        fluxcal_vector_result_init(&refit, FLUXCAL_VECTOR_RESULT_VERSION);
        rc = fluxcal_vector_fit(vo, job->n, job->raw, refs, &refit);
        twelve_of(&refit, x);
        for (i = 0; i < 12; i++)
            jac[i][a] = (x[i] - x0[i]) / h;
    }
    for (k = 0; k < job->n; k++) /* the references as they were */
        fluxcal_correct(&other->params, job->against_raw + 3 * k, refs + 3 * k);
    if (rc != FLUXCAL_OK)
        return rc;
    for (i = 0; i < 12; i++)
        for (j = 0; j < 12; j++)
            for (a = 0; a < 9; a++) {
                int b;
                for (b = 0; b < 9; b++)
                    extra[12 * i + j] += jac[i][a] * other->covariance[9 * a + b] * jac[j][b];
            }
    return FLUXCAL_OK;
}

int stage_vector(const calibrate_job *job, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_vector_options vo;
    fluxcal_vector_result v;
    double extra[144];
    size_t listed;
    int rc;
    r->method = FLUXCAL_METHOD_VECTOR;
    r->reference = job->body != NULL ? FLUXCAL_REFERENCE_ATTITUDE
                   : job->against    ? FLUXCAL_REFERENCE_SENSOR
                                     : FLUXCAL_REFERENCE_VECTOR;
    r->calibration.kind = FLUXCAL_KIND_VECTOR;
    if (job->reference != NULL)
        r->warnings |= FLUXCAL_WARN_REFERENCE_UNUSED;
    fluxcal_vector_options_init(&vo, FLUXCAL_VECTOR_OPTIONS_VERSION);
    vo.noise_nT = o->noise_nT;
    vo.max_iterations = o->max_iterations;
    vo.unobservable_limit = o->unobservable_limit;
    vo.keep_outliers = o->keep_outliers;
    if (o->outlier_sigmas > 0.0)
        vo.outlier_sigmas = o->outlier_sigmas;
    fluxcal_vector_result_init(&v, FLUXCAL_VECTOR_RESULT_VERSION);
    rc = fluxcal_vector_fit(&vo, job->n, job->raw, job->vectors, &v);
    r->unobservable = v.unobservable;
    r->outliers = v.outliers;
    r->outlier_limit_nT = v.outlier_limit_nT;
    if (rc != FLUXCAL_OK)
        return rc;
    if (job->body != NULL && (rc = attitude_field_solve(job, &vo, &v, extra)) != FLUXCAL_OK)
        return rc;
    if (job->against && (rc = reference_uncertainty(job, &vo, &v, extra)) != FLUXCAL_OK)
        return rc;
    take_vector(job, &v, r);
    if (job->body != NULL || job->against) {
        fluxcal_calibration *c = &r->calibration;
        int i, j;
        if (job->body != NULL)
            r->field_nT = o->field_nT;
        /* a lag estimated is one more uncertainty the twelve share */
        for (i = 0; i < 12; i++)
            for (j = 0; j < 12; j++)
                extra[12 * i + j] +=
                    job->lag_jacobian[i] * job->lag_jacobian[j] * job->lag_variance;
        for (i = 0; i < 9; i++) {
            for (j = 0; j < 9; j++)
                r->covariance[9 * i + j] += extra[12 * i + j];
            r->stddev[i] = sqrt(r->covariance[10 * i]);
        }
        for (i = 0; i < 3; i++)
            c->rotation_stddev_rad[i] =
                sqrt(c->rotation_stddev_rad[i] * c->rotation_stddev_rad[i] + extra[13 * (9 + i)]);
    }
    if (job->against)
        sensors_consistency(job, &v, r);
    if (v.outliers > 0) {
        r->warnings |= FLUXCAL_WARN_OUTLIERS;
        if (o->outlier_indices != NULL &&
            fluxcal_vector_outliers(&v, job->n, job->raw, job->vectors, o->outlier_indices,
                                    o->outlier_capacity, &listed) == FLUXCAL_OK)
            calibrate_map_outliers(job, listed);
    }
    return FLUXCAL_OK;
}

/* The field's own uncertainty in the fifteen's covariance and 1-sigma
 * values, as the nine got it (calibrate_nine.c): a field off by e scales
 * the corrected field by 1 + e / |B|, that is b0 and b1 by it and k0 by its
 * inverse. */
static void thermal_field_uncertainty(const calibrate_job *job, fluxcal_calibration *c,
                                      double stddev[15])
{
    double x[9], v[15];
    int i;
    if (!(job->o->field_sigma_nT > 0.0) || c->reference != FLUXCAL_REFERENCE_CONSTANT)
        return;
    fluxcal_params_to_vector(&c->params, x);
    for (i = 0; i < 15; i++)
        v[i] = i < 3    ? x[i]
               : i < 6  ? -x[i]
               : i < 9  ? 0.0
               : i < 12 ? c->bias_tempco_nT_per_K[i - 9]
                        : 0.0;
    calibrate_add_field_share(15, v, job->o->field_sigma_nT / c->field_nT, c->thermal_covariance,
                              stddev);
}

/* The fifteen's result into the record, which then describes them. */
static void take_thermal(const calibrate_job *job, const fluxcal_thermal_result *t,
                         fluxcal_calibration *c)
{
    double stddev[15];
    int i, j;
    c->kind = FLUXCAL_KIND_THERMAL;
    c->params = t->params.at_t0;
    c->t0_C = t->params.t0_C;
    memcpy(c->bias_tempco_nT_per_K, t->params.bias_tempco_nT_per_K, sizeof c->bias_tempco_nT_per_K);
    memcpy(c->scale_tempco_per_K, t->params.scale_tempco_per_K, sizeof c->scale_tempco_per_K);
    memcpy(c->thermal_covariance, t->covariance, sizeof c->thermal_covariance);
    memcpy(stddev, t->stddev, sizeof stddev);
    thermal_field_uncertainty(job, c, stddev);
    for (i = 0; i < 9; i++) {
        c->stddev[i] = stddev[i];
        for (j = 0; j < 9; j++)
            c->covariance[9 * i + j] = c->thermal_covariance[15 * i + j];
    }
    memcpy(c->thermal_stddev, stddev + 9, sizeof c->thermal_stddev);
    c->residual_rms_nT = t->residual_rms_nT;
    c->sigma_nT = t->sigma_nT;
    c->correlation_widening = 0.0; /* not judged: the jackknife is the nine's */
    c->condition = 0.0;
    c->outlier_limit_nT = t->outlier_limit_nT;
    c->outlier_run_limit_nT = 0.0;
    c->outliers_count = t->outliers;
    /* the nine's findings on their residuals no longer stand */
    c->warnings &= ~(FLUXCAL_WARN_OUTLIERS | FLUXCAL_WARN_CORRELATED);
    if (t->outliers > 0)
        c->warnings |= FLUXCAL_WARN_OUTLIERS;
}

int stage_thermal(const calibrate_job *job, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_calibration *c = &r->calibration;
    fluxcal_thermal_options to;
    fluxcal_thermal_result t;
    size_t listed;
    int rc;
    temperature_range(job, c);
    if (o->method != FLUXCAL_METHOD_BATCH || c->held != 0) {
        c->warnings |= FLUXCAL_WARN_TEMPERATURE_UNUSED;
        return FLUXCAL_OK;
    }
    fluxcal_thermal_options_init(&to, FLUXCAL_THERMAL_OPTIONS_VERSION);
    to.field_nT = job->reference != NULL ? 0.0 : r->field_nT;
    to.noise_nT = o->noise_nT;
    to.max_iterations = o->max_iterations;
    to.unobservable_limit = o->unobservable_limit;
    to.keep_outliers = o->keep_outliers;
    if (o->outlier_sigmas > 0.0)
        to.outlier_sigmas = o->outlier_sigmas;
    fluxcal_thermal_result_init(&t, FLUXCAL_THERMAL_RESULT_VERSION);
    rc = fluxcal_thermal_fit(&to, &r->params, job->n, job->raw, job->reference, job->temperature,
                             &t);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE) {
        c->warnings |= FLUXCAL_WARN_TEMPERATURE_UNDETERMINED;
        return FLUXCAL_OK;
    }
    if (rc != FLUXCAL_OK) {
        c->warnings |= FLUXCAL_WARN_TEMPERATURE_FAILED;
        c->temperature_status = rc;
        return FLUXCAL_OK;
    }
    take_thermal(job, &t, c);
    if (t.outliers > 0 && o->outlier_indices != NULL &&
        fluxcal_thermal_outliers(&t, job->n, job->raw, job->reference, job->temperature,
                                 o->outlier_indices, o->outlier_capacity, &listed) == FLUXCAL_OK)
        calibrate_map_outliers(job, listed);
    return FLUXCAL_OK;
}
