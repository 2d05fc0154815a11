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

int stage_vector(const calibrate_job *job, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_vector_options vo;
    fluxcal_vector_result v;
    size_t listed;
    int rc;
    r->method = FLUXCAL_METHOD_VECTOR;
    r->reference = FLUXCAL_REFERENCE_VECTOR;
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
    take_vector(job, &v, r);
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
