/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fluxcal_calibrate(): the whole calibration in one call, as a list of
 * stages (calibrate_stages.h), and the record it fills. */
#include "calibrate_stages.h"

/* The parts an older caller's structs hold. */
#define OPTIONS_V1_SIZE offsetof(fluxcal_calibrate_options, keep_outliers)
#define OPTIONS_V2_SIZE offsetof(fluxcal_calibrate_options, field_sigma_nT)
#define OPTIONS_V3_SIZE offsetof(fluxcal_calibrate_options, temperature_C)
#define RESULT_V1_SIZE offsetof(fluxcal_calibrate_result, outliers)
#define RESULT_V2_SIZE offsetof(fluxcal_calibrate_result, model)
#define OPTIONS_V4_SIZE offsetof(fluxcal_calibrate_options, over_range)
#define OPTIONS_V5_SIZE offsetof(fluxcal_calibrate_options, attitude_q)
#define OPTIONS_V6_SIZE offsetof(fluxcal_calibrate_options, estimate_lag)
#define OPTIONS_V7_SIZE offsetof(fluxcal_calibrate_options, gyro_rad_s)
/* FLUXCAL_WARN_* up to 0x8000: the results of version 4 and before */
#define WARNINGS_BEFORE_1_6 0xFFFFu
/* and up to 0x80000: version 5's */
#define WARNINGS_BEFORE_1_8 0xFFFFFu
/* and up to 0x200000: version 6's */
#define WARNINGS_BEFORE_1_9 0x3FFFFFu
#define RESULT_V3_SIZE offsetof(fluxcal_calibrate_result, calibration)
#define RESULT_V4_SIZE (RESULT_V3_SIZE + FLUXCAL_CALIBRATION_V1_SIZE)
#define RESULT_V5_SIZE (RESULT_V3_SIZE + FLUXCAL_CALIBRATION_V2_SIZE)
#define RESULT_V6_SIZE (RESULT_V3_SIZE + FLUXCAL_CALIBRATION_V3_SIZE)

static size_t options_size(unsigned int version)
{
    return version == 1   ? OPTIONS_V1_SIZE
           : version == 2 ? OPTIONS_V2_SIZE
           : version == 3 ? OPTIONS_V3_SIZE
           : version == 4 ? OPTIONS_V4_SIZE
           : version == 5 ? OPTIONS_V5_SIZE
           : version == 6 ? OPTIONS_V6_SIZE
           : version == 7 ? OPTIONS_V7_SIZE
                          : sizeof(fluxcal_calibrate_options);
}

static size_t result_size(unsigned int version)
{
    return version == 1   ? RESULT_V1_SIZE
           : version == 2 ? RESULT_V2_SIZE
           : version == 3 ? RESULT_V3_SIZE
           : version == 4 ? RESULT_V4_SIZE
           : version == 5 ? RESULT_V5_SIZE
           : version == 6 ? RESULT_V6_SIZE
                          : sizeof(fluxcal_calibrate_result);
}

int fluxcal_calibrate_options_init(fluxcal_calibrate_options *options, unsigned int version)
{
    fluxcal_fit_options fit;
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_CALIBRATE_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_fit_options_init(&fit, FLUXCAL_FIT_OPTIONS_VERSION);
    memset(options, 0, options_size(version));
    options->version = version;
    options->method = FLUXCAL_METHOD_BATCH;
    options->max_iterations = fit.max_iterations;
    options->tolerance = fit.tolerance;
    options->unobservable_limit = fit.unobservable_limit;
    options->coverage_warning = 0.5;
    options->consistency_limit = 1.5;
    if (version >= 4) {
        options->field_sigma_nT = -1.0;
        options->log_max_gap_s = 5.0;
        options->unit_nT = 1.0;
    }
    if (version >= 7)
        options->max_lag_s = 2.0;
    if (version >= 8)
        options->attitude_log_max_gap_s = options->against_log_max_gap_s = 1.0;
    return FLUXCAL_OK;
}

int fluxcal_calibrate_result_init(fluxcal_calibrate_result *result, unsigned int version)
{
    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(result, 0, result_size(version));
    result->version = version;
    fluxcal_params_identity(&result->params);
    if (version >= 2)
        result->correlation_widening = 1.0;
    if (version >= 3)
        result->determinable_model = -1;
    if (version >= 4)
        fluxcal_calibration_init(&result->calibration, version == 4   ? 1
                                                       : version == 5 ? 2
                                                       : version == 6 ? 3
                                                                      : 4);
    return FLUXCAL_OK;
}

/* The filter is followed by the histogram its robust re-run needs. */
size_t calibrate_fit_workspace_size(void)
{
    size_t fit = fluxcal_fit_workspace_size();
    size_t ekf = FLUXCAL_ALIGN_UP(fluxcal_ekf_workspace_size()) +
                 FLUXCAL_ALIGN_UP(FLUXCAL_HISTOGRAM_BINS * sizeof(size_t));
    return fit > ekf ? fit : ekf;
}

size_t fluxcal_calibrate_workspace_size(void)
{
    return calibrate_fit_workspace_size();
}

/* Where an accelerometer's part of the workspace starts: past the rest
 * (SIZE_MAX when that does not fit in memory). */
static size_t accel_offset(const fluxcal_calibrate_options *options, size_t n)
{
    size_t base = FLUXCAL_ALIGN_UP(calibrate_fit_workspace_size());
    size_t per_reading = 5 * sizeof(double) + sizeof(size_t) + 1;
    if (options->version >= 8 && options->against_log_count > 0)
        per_reading += calibrate_against_log_space_per_reading();
    if (options->version >= 7 && options->times_s != NULL &&
        (options->attitude_q != NULL || (options->version >= 8 && options->attitude_log_count > 0)))
        per_reading += calibrate_lag_space_per_reading();
    if (n > (SIZE_MAX - base - 8) / per_reading)
        return SIZE_MAX;
    return (base + n * per_reading + 7) / 8 * 8;
}

/* The readings a stage keeps (a log's, those not set aside), their |B| and
 * temperatures (doubles), their places (size_t) and a flag each follow the
 * fit's part; then a lag's attitudes and an accelerometer's directions. */
size_t fluxcal_calibrate_workspace_size_for(const fluxcal_calibrate_options *options, size_t n)
{
    size_t before;
    /* from version 5 any reading may be set aside before the fit */
    if (options == NULL || options->version < 4 ||
        (options->version == 4 && options->log_count == 0))
        return calibrate_fit_workspace_size();
    before = accel_offset(options, n);
    if (options->version < 7 || options->accel == NULL || before == SIZE_MAX)
        return before;
    if (n > (SIZE_MAX - before) / calibrate_accel_space_per_reading())
        return SIZE_MAX;
    return before + n * calibrate_accel_space_per_reading();
}

/* The caller's options as a current struct: an older version's struct is
 * read only up to its size, with the later versions' defaults after it
 * (and an exact field, as they had). */
static int upgrade_options(const fluxcal_calibrate_options *in, fluxcal_calibrate_options *o)
{
    if (in->version < 1 || in->version > FLUXCAL_CALIBRATE_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_calibrate_options_init(o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    memcpy(o, in, options_size(in->version));
    if (in->version < 3)
        o->field_sigma_nT = 0.0;
    o->version = FLUXCAL_CALIBRATE_OPTIONS_VERSION;
    return FLUXCAL_OK;
}

/* The vehicle's attitude, per reading or from a log of its own. */
static int has_attitude(const fluxcal_calibrate_options *o)
{
    return o->attitude_q != NULL || o->attitude_log_count > 0;
}

static int field_ned_given(const fluxcal_calibrate_options *o)
{
    return o->field_ned_nT[0] != 0.0 || o->field_ned_nT[1] != 0.0 || o->field_ned_nT[2] != 0.0 ||
           o->field_ned_per_reading_nT != NULL;
}

static int first_not_finite(const fluxcal_calibrate_options *o, const char **member)
{
    const struct {
        const char *name;
        double value;
    } numbers[] = {{"field_nT", o->field_nT},
                   {"noise_nT", o->noise_nT},
                   {"reference_noise_nT", o->reference_noise_nT},
                   {"tolerance", o->tolerance},
                   {"unobservable_limit", o->unobservable_limit},
                   {"coverage_warning", o->coverage_warning},
                   {"consistency_limit", o->consistency_limit},
                   {"field_sigma_nT", o->field_sigma_nT},
                   {"outlier_sigmas", o->outlier_sigmas},
                   {"log_offset_s", o->log_offset_s},
                   {"unit_nT", o->unit_nT},
                   {"field_ned_nT", o->field_ned_nT[0]},
                   {"field_ned_nT", o->field_ned_nT[1]},
                   {"field_ned_nT", o->field_ned_nT[2]},
                   {"lag_s", o->lag_s},
                   {"max_lag_s", o->max_lag_s},
                   {"attitude_log_offset_s", o->attitude_log_offset_s},
                   {"against_log_offset_s", o->against_log_offset_s}};
    size_t i;
    for (i = 0; i < sizeof numbers / sizeof numbers[0]; i++)
        if (!isfinite(numbers[i].value)) {
            *member = numbers[i].name;
            return 1;
        }
    if (isnan(o->log_max_gap_s) || isnan(o->attitude_log_max_gap_s) ||
        isnan(o->against_log_max_gap_s)) {
        *member = isnan(o->log_max_gap_s)            ? "log_max_gap_s"
                  : isnan(o->attitude_log_max_gap_s) ? "attitude_log_max_gap_s"
                                                     : "against_log_max_gap_s";
        return 1;
    }
    return 0;
}

static int first_negative(const fluxcal_calibrate_options *o, unsigned int caller_version,
                          const char **member)
{
    *member = o->field_nT < 0.0                               ? "field_nT"
              : o->noise_nT < 0.0                             ? "noise_nT"
              : o->reference_noise_nT < 0.0                   ? "reference_noise_nT"
              : o->coverage_warning < 0.0                     ? "coverage_warning"
              : o->unit_nT < 0.0                              ? "unit_nT"
              : o->max_lag_s < 0.0                            ? "max_lag_s"
              : o->attitude_log_max_gap_s < 0.0               ? "attitude_log_max_gap_s"
              : o->against_log_max_gap_s < 0.0                ? "against_log_max_gap_s"
              : o->field_sigma_nT < 0.0 && caller_version < 4 ? "field_sigma_nT"
                                                              : NULL;
    return *member != NULL;
}

/* The first of the options' problems (FLUXCAL_OPTIONS_*), current options
 * from a caller of caller_version. The field is given once; a vector
 * reference (reference vectors or an attitude) takes no log (a per-sample
 * array beside it is not used, and a warning says so). */
static int options_problem(const fluxcal_calibrate_options *o, unsigned int caller_version,
                           int with_reference, const char **member)
{
    int from_model = o->field_model.source == FLUXCAL_FIELD_IGRF;
    int ned_given = field_ned_given(o);
    int scalar_reference = with_reference || o->log_count > 0;
    int reduced = o->model != FLUXCAL_MODEL_FULL;
    int is_ekf = o->method == FLUXCAL_METHOD_EKF;
    int lagged = o->estimate_lag || o->lag_s != 0.0;
    /* (max_iterations, tolerance, unobservable_limit, keep_outliers and
     * outlier_sigmas: fluxcal_fit's checks) */
    *member = NULL;
    if (first_not_finite(o, member))
        return FLUXCAL_OPTIONS_NOT_FINITE;
    if (first_negative(o, caller_version, member))
        return FLUXCAL_OPTIONS_NEGATIVE;
    if (o->method != FLUXCAL_METHOD_BATCH && !is_ekf)
        return FLUXCAL_OPTIONS_METHOD;
    if (fluxcal_model_held(o->model) == FLUXCAL_PARAM_ALL)
        return FLUXCAL_OPTIONS_MODEL;
    if (is_ekf && reduced && o->model != FLUXCAL_MODEL_AUTO)
        return FLUXCAL_OPTIONS_EKF_MODEL;
    if (!(o->consistency_limit > 1.0))
        return FLUXCAL_OPTIONS_CONSISTENCY;
    if (o->outlier_capacity > 0 && o->outlier_indices == NULL)
        return FLUXCAL_OPTIONS_OUTLIER_LIST;
    if (o->field_model.source != FLUXCAL_FIELD_GIVEN && !from_model)
        return FLUXCAL_OPTIONS_FIELD_MODEL;
    if ((o->field_nT > 0.0 && (from_model || (has_attitude(o) && ned_given))) ||
        (from_model && has_attitude(o) && ned_given))
        return FLUXCAL_OPTIONS_FIELD_TWICE;
    if (with_reference && o->log_count > 0)
        return FLUXCAL_OPTIONS_REFERENCE_TWICE;
    if (o->log_count > 0 && o->times_s == NULL)
        return FLUXCAL_OPTIONS_LOG_TIMES;
    if (o->against_log_count > 0 &&
        (o->against_raw_nT != NULL || o->against == NULL || o->times_s == NULL))
        return FLUXCAL_OPTIONS_AGAINST_LOG;
    if ((o->against == NULL) != (o->against_raw_nT == NULL && o->against_log_count == 0))
        return FLUXCAL_OPTIONS_AGAINST_INCOMPLETE;
    if (o->against != NULL &&
        (o->field_nT > 0.0 || from_model || scalar_reference || o->reference_vectors_nT != NULL ||
         has_attitude(o) || is_ekf || reduced))
        return FLUXCAL_OPTIONS_AGAINST_ALONE;
    if (o->attitude_q != NULL && o->attitude_log_count > 0)
        return FLUXCAL_OPTIONS_ATTITUDE_TWICE;
    if (o->attitude_log_count > 0 && o->times_s == NULL)
        return FLUXCAL_OPTIONS_ATTITUDE_LOG_TIMES;
    if (o->gyro_rad_s != NULL && o->times_s == NULL)
        return FLUXCAL_OPTIONS_GYRO_WITHOUT_TIMES;
    if (o->gyro_rad_s != NULL &&
        (scalar_reference || o->reference_vectors_nT != NULL || has_attitude(o) ||
         o->against != NULL || is_ekf || reduced || lagged))
        return FLUXCAL_OPTIONS_GYRO_ALONE;
    if (lagged && !has_attitude(o))
        return FLUXCAL_OPTIONS_LAG_WITHOUT_ATTITUDE;
    if (lagged && o->times_s == NULL)
        return FLUXCAL_OPTIONS_LAG_WITHOUT_TIMES;
    if (o->log_count == 0 && o->times_s != NULL && !has_attitude(o) && o->gyro_rad_s == NULL &&
        o->against_log_count == 0)
        return FLUXCAL_OPTIONS_TIMES_WITHOUT_LOG;
    if (o->reference_vectors_nT != NULL && has_attitude(o))
        return FLUXCAL_OPTIONS_VECTOR_TWICE;
    if (o->reference_vectors_nT != NULL &&
        (o->field_nT > 0.0 || from_model || o->log_count > 0 || is_ekf || reduced))
        return FLUXCAL_OPTIONS_VECTOR_ALONE;
    if (has_attitude(o) && (o->log_count > 0 || is_ekf || reduced))
        return FLUXCAL_OPTIONS_ATTITUDE_ALONE;
    if (!has_attitude(o) && ned_given)
        return FLUXCAL_OPTIONS_NED_WITHOUT_ATTITUDE;
    if (has_attitude(o) && !from_model && !ned_given)
        return FLUXCAL_OPTIONS_ATTITUDE_NO_FIELD;
    if (caller_version >= 4 && o->field_sigma_nT >= 0.0 && !(o->field_nT > 0.0) && !from_model &&
        !ned_given)
        return FLUXCAL_OPTIONS_SIGMA_WITHOUT_FIELD;
    if (is_ekf && !scalar_reference && !(o->field_nT > 0.0) && !from_model)
        return FLUXCAL_OPTIONS_EKF_NO_FIELD;
    return FLUXCAL_OPTIONS_OK;
}

int fluxcal_calibrate_options_problem(const fluxcal_calibrate_options *options, int with_reference,
                                      const char **member)
{
    fluxcal_calibrate_options o;
    const char *ignored;
    if (member == NULL)
        member = &ignored;
    *member = NULL;
    if (options == NULL)
        return FLUXCAL_OPTIONS_OK;
    if (upgrade_options(options, &o) != FLUXCAL_OK)
        return FLUXCAL_OPTIONS_VERSION;
    return options_problem(&o, options->version, with_reference != 0, member);
}

/* A problem's status for fluxcal_calibrate(). */
static int problem_status(int problem)
{
    return problem == FLUXCAL_OPTIONS_OK           ? FLUXCAL_OK
           : problem == FLUXCAL_OPTIONS_VERSION    ? FLUXCAL_ERR_VERSION
           : problem == FLUXCAL_OPTIONS_NOT_FINITE ? FLUXCAL_ERR_NONFINITE
           : problem == FLUXCAL_OPTIONS_ATTITUDE_NO_FIELD || problem == FLUXCAL_OPTIONS_EKF_NO_FIELD
               ? FLUXCAL_ERR_NO_FIELD
               : FLUXCAL_ERR_INVALID_ARGUMENT;
}

/* A model's field: IGRF-14's |B| at the place and date. And the constant's
 * uncertainty when the caller left it to the source. */
static int resolve_field(fluxcal_calibrate_options *o)
{
    int from_model = o->field_model.source == FLUXCAL_FIELD_IGRF;
    int ned_given = field_ned_given(o);
    if (from_model) {
        double ned[3];
        int rc = fluxcal_igrf(o->field_model.latitude_deg, o->field_model.longitude_deg,
                              o->field_model.altitude_km, o->field_model.decimal_year, ned,
                              &o->field_nT);
        if (rc != FLUXCAL_OK)
            return rc;
        if (has_attitude(o) && !ned_given)
            memcpy(o->field_ned_nT, ned, sizeof ned);
    }
    if (has_attitude(o)) {
        /* the field is the vector's: the record's |B| is its length */
        if (o->field_ned_per_reading_nT == NULL)
            o->field_nT = sqrt(o->field_ned_nT[0] * o->field_ned_nT[0] +
                               o->field_ned_nT[1] * o->field_ned_nT[1] +
                               o->field_ned_nT[2] * o->field_ned_nT[2]);
    }
    if (o->field_sigma_nT < 0.0)
        o->field_sigma_nT = from_model ? FLUXCAL_IGRF_TOTAL_SIGMA_NT : 0.0;
    return FLUXCAL_OK;
}

/* What the record says of the fit before its stages' own: the caller's
 * choices and names, and the nine-parameter fields of the result. */
static void record_from_result(const calibrate_job *job, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_calibration *c = &r->calibration;
    c->method = r->method;
    c->reference = r->reference;
    c->model = r->model;
    c->held = r->held;
    c->params = r->params;
    memcpy(c->covariance, r->covariance, sizeof c->covariance);
    memcpy(c->stddev, r->stddev, sizeof c->stddev);
    c->field_nT = r->field_nT;
    if (r->reference == FLUXCAL_REFERENCE_CONSTANT || r->reference == FLUXCAL_REFERENCE_ATTITUDE) {
        c->field_sigma_nT = o->field_sigma_nT;
        c->field_model = o->field_model;
    }
    c->unit_nT = o->unit_nT > 0.0 ? o->unit_nT : 1.0;
    fluxcal_copy_name(c->unit, sizeof c->unit, o->unit_name != NULL ? o->unit_name : "nT");
    fluxcal_copy_name(c->input, sizeof c->input, o->input_name);
    c->raw_radius_nT = calibrate_raw_radius(job->n, job->raw);
    c->samples = r->samples;
    c->raw_rms_nT = r->raw_rms_nT;
    c->residual_rms_nT = r->residual_rms_nT;
    c->coverage_raw = r->coverage_raw;
    c->coverage = r->coverage;
    c->sigma_nT = r->sigma_nT;
    c->noise_nT = o->noise_nT;
    c->iterations = r->iterations;
    c->stop = r->method == FLUXCAL_METHOD_BATCH ? r->stop : FLUXCAL_STOP_NONE;
    c->condition = r->method == FLUXCAL_METHOD_BATCH ? r->condition : 0.0;
    c->correlation_widening = r->correlation_widening;
    c->refused = r->refused;
    c->handover = r->handover;
    c->consistency = r->consistency;
    c->repeated = r->repeated;
    c->keep_outliers = o->keep_outliers != 0;
    c->outliers_count = r->outliers;
    c->outlier_limit_nT = r->outlier_limit_nT;
    c->outlier_run_limit_nT = r->outlier_run_limit_nT;
    c->warnings = r->warnings;
}

/* The nine-parameter fit's outliers into the caller's list. */
static void list_nine_outliers(const calibrate_job *job, const fluxcal_calibrate_result *r)
{
    size_t listed;
    if (job->o->outlier_indices == NULL || r->outliers == 0 ||
        calibrate_nine_outliers(r, job->n, job->raw, job->reference, job->o->outlier_indices,
                                job->o->outlier_capacity, &listed) != FLUXCAL_OK)
        return;
    calibrate_map_outliers(job, listed);
}

/* The stages, in order; the record as far as they went. */
static int calibrate_run(const calibrate_job *given, fluxcal_calibrate_result *r)
{
    calibrate_job job = *given;
    const fluxcal_calibrate_options *o = job.o;
    int rc =
        job.temperature != NULL ? fluxcal_check_temperatures(job.n, job.temperature) : FLUXCAL_OK;
    r->method = o->method;
    r->samples = job.n;
    r->calibration.kind =
        job.vectors != NULL || o->gyro_rad_s != NULL ? FLUXCAL_KIND_VECTOR : FLUXCAL_KIND_SENSOR;
    if (rc == FLUXCAL_OK && job.n < FLUXCAL_FIT_MIN_SAMPLES)
        rc = FLUXCAL_ERR_TOO_FEW_SAMPLES;
    if (rc == FLUXCAL_OK && o->log_count > 0)
        rc = stage_reference_log(&job, r);
    if (rc == FLUXCAL_OK && job.caller_version >= 5)
        rc = stage_screen(&job, r);
    r->reference = job.reference != NULL || o->log_count > 0 ? FLUXCAL_REFERENCE_PER_SAMPLE
                   : o->field_nT > 0.0                       ? FLUXCAL_REFERENCE_CONSTANT
                                                             : FLUXCAL_REFERENCE_RELATIVE;
    /* (older callers were told nothing of it) */
    if (r->reference == FLUXCAL_REFERENCE_PER_SAMPLE && o->field_nT > 0.0 &&
        job.caller_version >= 4 && job.vectors == NULL)
        r->warnings |= FLUXCAL_WARN_FIELD_UNUSED;
    if (rc == FLUXCAL_OK)
        rc = o->gyro_rad_s != NULL ? stage_gyro(&job, r)
             : job.vectors != NULL ? stage_vector(&job, r)
                                   : stage_nine(&job, r);
    if (rc == FLUXCAL_ERR_TOO_FEW_SAMPLES)
        r->unobservable = FLUXCAL_PARAM_ALL;
    if ((job.vectors != NULL || o->gyro_rad_s != NULL) && job.temperature != NULL)
        r->warnings |= FLUXCAL_WARN_TEMPERATURE_UNUSED;
    if (rc == FLUXCAL_OK && job.vectors == NULL && o->gyro_rad_s == NULL)
        list_nine_outliers(&job, r);
    if (rc == FLUXCAL_OK && o->accel != NULL)
        rc = stage_accel(&job, r);
    record_from_result(&job, r);
    if (rc == FLUXCAL_OK && job.temperature != NULL && job.vectors == NULL && o->gyro_rad_s == NULL)
        rc = stage_thermal(&job, r);
    if (r->calibration.outliers_count > 0 && o->outlier_indices != NULL)
        r->calibration.outliers = o->outlier_indices;
    return rc;
}

static unsigned int job_version(const fluxcal_calibrate_options *options)
{
    return options != NULL ? options->version : FLUXCAL_CALIBRATE_OPTIONS_VERSION;
}

/* On a refusal the record keeps what was tried, with no parameters. */
static void withhold(fluxcal_calibrate_result *r, int rc)
{
    fluxcal_calibration *c = &r->calibration;
    /* the parameters the limit applies under are withheld: the count of
     * outliers stays for a refusal on their account, the rule goes */
    if (rc == FLUXCAL_ERR_UNOBSERVABLE)
        r->outliers = 0;
    r->outlier_limit_nT = r->outlier_run_limit_nT = 0.0;
    fluxcal_params_identity(&c->params);
    memset(c->covariance, 0, sizeof c->covariance);
    memset(c->stddev, 0, sizeof c->stddev);
    c->outliers_count = r->outliers;
    c->outlier_limit_nT = c->outlier_run_limit_nT = 0.0;
    c->outliers = NULL;
}

int fluxcal_calibrate(const fluxcal_calibrate_options *options, size_t n, const double *raw_nT,
                      const double *reference_nT, void *workspace, size_t workspace_size,
                      fluxcal_calibrate_result *result)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result older, *r;
    calibrate_job job;
    fluxcal_calibrate_options lagged;
    const char *ignored;
    unsigned int version;
    int rc;

    if (result == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    version = result->version;
    if (version < 1 || version > FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    /* a current result is filled in place; an older one through a copy */
    r = version == FLUXCAL_CALIBRATE_RESULT_VERSION ? result : &older;
    fluxcal_calibrate_result_init(r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    if (options == NULL)
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    rc = options != NULL ? upgrade_options(options, &o) : FLUXCAL_OK;
    if (rc == FLUXCAL_OK)
        rc = problem_status(
            options_problem(&o, job_version(options), reference_nT != NULL, &ignored));
    if (rc == FLUXCAL_OK && raw_nT == NULL && n > 0)
        rc = FLUXCAL_ERR_INVALID_ARGUMENT;
    if (rc == FLUXCAL_OK)
        rc = resolve_field(&o);
    if (rc == FLUXCAL_OK)
        rc = fluxcal_workspace_claim(workspace, workspace_size,
                                     o.log_count > 0 ? fluxcal_calibrate_workspace_size_for(&o, n)
                                                     : calibrate_fit_workspace_size());
    memset(&job, 0, sizeof job);
    job.o = &o;
    job.caller_version = job_version(options);
    job.given = job.n = n;
    job.raw = raw_nT;
    job.reference = reference_nT;
    job.temperature = o.temperature_C;
    job.vectors = o.reference_vectors_nT;
    if (rc == FLUXCAL_OK && has_attitude(&o)) {
        /* the body-frame references go where a log's or the screen's readings
         * would (neither is taken with an attitude) */
        if (workspace_size < fluxcal_calibrate_workspace_size_for(&o, n))
            rc = FLUXCAL_ERR_WORKSPACE_TOO_SMALL;
        else {
            job.body =
                (double *)((char *)workspace + FLUXCAL_ALIGN_UP(calibrate_fit_workspace_size()));
            rc = o.times_s != NULL ? calibrate_lag(&job, &lagged, r)
                                   : calibrate_body_references(&o, n, o.field_ned_nT, job.body);
            job.vectors = job.body;
        }
    }
    job.ws = workspace;
    job.ws_size = calibrate_fit_workspace_size();
    job.room_to_set_aside =
        rc == FLUXCAL_OK && workspace_size >= fluxcal_calibrate_workspace_size_for(&o, n);
    if (rc == FLUXCAL_OK && o.against != NULL) {
        /* the other sensor's corrected field, where an attitude's would go */
        if (workspace_size < fluxcal_calibrate_workspace_size_for(&o, n))
            rc = FLUXCAL_ERR_WORKSPACE_TOO_SMALL;
        else {
            double *refs =
                (double *)((char *)workspace + FLUXCAL_ALIGN_UP(calibrate_fit_workspace_size()));
            job.against = 1;
            if (o.against_log_count > 0)
                rc = calibrate_against_log(&job, refs, r);
            else {
                rc = fluxcal_calibration_correct_n(
                    o.against, n, o.against_raw_nT,
                    fluxcal_calibration_needs_temperature(o.against) ? o.temperature_C : NULL,
                    refs);
                job.vectors = refs;
                job.against_raw = o.against_raw_nT;
            }
        }
    }
    if (rc == FLUXCAL_OK && o.accel != NULL) {
        if (!job.room_to_set_aside)
            rc = FLUXCAL_ERR_WORKSPACE_TOO_SMALL;
        job.accel_space = (char *)workspace + accel_offset(&o, n);
    }
    if (rc == FLUXCAL_OK)
        rc = calibrate_run(&job, r);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE || rc == FLUXCAL_ERR_OUTLIERS ||
        rc == FLUXCAL_ERR_TOO_FEW_SAMPLES || rc == FLUXCAL_ERR_BAD_PARAMS ||
        rc == FLUXCAL_ERR_UNIT_MISMATCH || rc == FLUXCAL_ERR_MODEL_MISMATCH)
        withhold(r, rc);
    if (r != result) {
        memcpy(result, r, result_size(version));
        result->version = version;
        /* an older caller knows the warnings of its time only */
        result->warnings &= version >= 6   ? WARNINGS_BEFORE_1_9
                            : version == 5 ? WARNINGS_BEFORE_1_8
                                           : WARNINGS_BEFORE_1_6;
        if (version == 4) {
            result->calibration.version = 1;
            result->calibration.warnings &= WARNINGS_BEFORE_1_6;
        }
        if (version == 6) {
            result->calibration.version = 3;
            result->calibration.warnings &= WARNINGS_BEFORE_1_9;
        }
        if (version == 5) {
            result->calibration.version = 2;
            result->calibration.warnings &= WARNINGS_BEFORE_1_8;
        }
    }
    return rc;
}

int fluxcal_calibrate_outliers(const fluxcal_calibrate_result *result, size_t n,
                               const double *raw_nT, const double *reference_nT, size_t *indices,
                               size_t capacity, size_t *count)
{
    if (result == NULL || count == NULL || (capacity > 0 && indices == NULL) ||
        (n > 0 && raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (result->version < 2 || result->version > FLUXCAL_CALIBRATE_RESULT_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (n != result->samples || result->method == FLUXCAL_METHOD_VECTOR ||
        (result->version >= 4 && (result->calibration.kind != FLUXCAL_KIND_SENSOR ||
                                  result->calibration.reference_log.used)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return calibrate_nine_outliers(result, n, raw_nT, reference_nT, indices, capacity, count);
}
