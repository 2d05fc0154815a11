/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The calibration file's text for a record (docs/formats.md), with jansson:
 * the keys in the order fluxcal has always written them, new ones beside
 * their kin, numbers as jansson's %.17g. */
#include <stdlib.h>

#include <jansson.h>

#include "file_internal.h"

static const char *const parameter_units[9] = {"nT", "nT",  "nT",  "1",  "1",
                                               "1",  "deg", "deg", "deg"};

const char *file_date_source_name(int source)
{
    switch (source) {
    case FLUXCAL_DATE_GIVEN:
        return "given";
    case FLUXCAL_DATE_ACQUIRED:
        return "the file's acquisition date";
    case FLUXCAL_DATE_TODAY:
        return "today";
    default:
        return NULL;
    }
}

/* A document being built; ok turns 0 at the first value JSON cannot hold
 * (a number not finite) or the first allocation that fails. */
typedef struct doc {
    json_t *root;
    int finite, allocated;
} doc;

static json_t *real(doc *d, double v)
{
    json_t *j;
    if (!isfinite(v)) {
        d->finite = 0;
        return json_real(0.0);
    }
    j = json_real(v);
    if (j == NULL)
        d->allocated = 0;
    return j;
}

/* The length of the well-formed UTF-8 sequence at p (RFC 3629: no
 * overlong forms, no surrogates, nothing past U+10FFFF), 0 for none. */
static int utf8_length(const unsigned char *p)
{
    int length, i;
    if (p[0] < 0x80)
        return 1;
    length = p[0] >= 0xC2 && p[0] <= 0xDF   ? 2
             : p[0] >= 0xE0 && p[0] <= 0xEF ? 3
             : p[0] >= 0xF0 && p[0] <= 0xF4 ? 4
                                            : 0;
    for (i = 1; i < length; i++)
        if ((p[i] & 0xC0) != 0x80)
            return 0;
    if ((p[0] == 0xE0 && p[1] < 0xA0) || (p[0] == 0xED && p[1] >= 0xA0) ||
        (p[0] == 0xF0 && p[1] < 0x90) || (p[0] == 0xF4 && p[1] >= 0x90))
        return 0;
    return length;
}

/* A string as JSON may hold it: bytes that are not UTF-8 (a file name's)
 * as U+FFFD, so that what is written reads back. */
static json_t *text(doc *d, const char *s)
{
    char clean[FLUXCAL_NOTES_MAX * 3];
    size_t n = 0;
    const unsigned char *p = (const unsigned char *)s;
    json_t *j;
    while (*p != '\0' && n + 4 < sizeof clean) {
        int length = utf8_length(p);
        if (length > 0) {
            memcpy(clean + n, p, (size_t)length);
            n += (size_t)length;
            p += length;
        } else {
            memcpy(clean + n, "\xEF\xBF\xBD", 3);
            n += 3;
            p++;
        }
    }
    j = json_stringn(clean, n);
    if (j == NULL)
        d->allocated = 0;
    return j;
}

static void set(doc *d, json_t *object, const char *key, json_t *value)
{
    if (value == NULL || json_object_set_new(object, key, value) != 0)
        d->allocated = 0;
}

static void append(doc *d, json_t *array, json_t *value)
{
    if (value == NULL || json_array_append_new(array, value) != 0)
        d->allocated = 0;
}

static json_t *reals(doc *d, const double *v, size_t n, int degrees)
{
    json_t *a = json_array();
    size_t i;
    for (i = 0; a != NULL && i < n; i++)
        append(d, a, real(d, degrees ? angle_deg(v[i]) : v[i]));
    if (a == NULL)
        d->allocated = 0;
    return a;
}

/* rows x cols, each element's unit the product of its row's and column's:
 * the angles' rows and columns in degrees. */
static json_t *matrix(doc *d, const double *m, size_t rows, size_t cols, size_t angle_from,
                      size_t angle_to)
{
    json_t *a = json_array();
    size_t i, j;
    for (i = 0; a != NULL && i < rows; i++) {
        json_t *row = json_array();
        for (j = 0; row != NULL && j < cols; j++) {
            double v = m[cols * i + j];
            if (i >= angle_from && i < angle_to)
                v = angle_deg(v);
            if (j >= angle_from && j < angle_to)
                v = angle_deg(v);
            append(d, row, real(d, v));
        }
        append(d, a, row);
    }
    if (a == NULL)
        d->allocated = 0;
    return a;
}

static void write_model(doc *d, const fluxcal_calibration *c)
{
    json_t *held;
    int i;
    if (c->held == 0)
        return;
    set(d, d->root, "model", text(d, fluxcal_model_name(c->model)));
    held = json_array();
    for (i = 0; held != NULL && i < 9; i++)
        if (c->held & FLUXCAL_PARAM_BIT(i))
            append(d, held, text(d, fluxcal_param_name(i)));
    set(d, d->root, "held", held);
}

static void write_field_model(doc *d, const fluxcal_field_model *f)
{
    json_t *m = json_object();
    if (m == NULL) {
        d->allocated = 0;
        return;
    }
    set(d, m, "model", text(d, FLUXCAL_IGRF_NAME));
    set(d, m, "latitude_deg", real(d, f->latitude_deg));
    set(d, m, "longitude_deg", real(d, f->longitude_deg));
    set(d, m, "altitude_km", real(d, f->altitude_km));
    set(d, m, "decimal_year", real(d, f->decimal_year));
    if (f->date[0] != '\0' && file_date_source_name(f->date_source) != NULL) {
        set(d, m, "date", text(d, f->date));
        set(d, m, "date_source", text(d, file_date_source_name(f->date_source)));
    }
    set(d, d->root, "field_model", m);
}

static void write_reference_log(doc *d, const char *key, const fluxcal_reference_log *log)
{
    json_t *o = json_object();
    if (o == NULL) {
        d->allocated = 0;
        return;
    }
    set(d, o, "file", text(d, log->file));
    set(d, o, "entries", json_integer((json_int_t)log->entries));
    set(d, o, "offset_s", real(d, log->offset_s));
    set(d, o, "max_gap_s", real(d, log->max_gap_s));
    set(d, o, "dropped", json_integer((json_int_t)log->dropped));
    set(d, d->root, key, o);
}

/* How |B| was known: the constant and where it came from, or the mean of
 * what stood in, with a vector calibration's rotation and a log's record. */
static void write_reference(doc *d, const fluxcal_calibration *c)
{
    json_t *rows;
    size_t i;
    set(d, d->root, "reference", text(d, fluxcal_reference_name(c->reference)));
    if (c->reference == FLUXCAL_REFERENCE_CONSTANT || c->reference == FLUXCAL_REFERENCE_ATTITUDE) {
        set(d, d->root, "field_nT", real(d, c->field_nT));
        if (c->field_sigma_nT > 0.0)
            set(d, d->root, "field_sigma_nT", real(d, c->field_sigma_nT));
        if (c->field_model.source == FLUXCAL_FIELD_IGRF)
            write_field_model(d, &c->field_model);
    } else {
        set(d, d->root, "mean_field_nT", real(d, c->field_nT));
    }
    if (c->kind == FLUXCAL_KIND_VECTOR) {
        rows = json_array();
        for (i = 0; rows != NULL && i < 3; i++)
            append(d, rows, reals(d, c->rotation + 3 * i, 3, 0));
        set(d, d->root, "rotation", rows);
        set(d, d->root, "rotation_deg", reals(d, c->rotation_rad, 3, 1));
        set(d, d->root, "rotation_stddev_deg", reals(d, c->rotation_stddev_rad, 3, 1));
        if (c->reference == FLUXCAL_REFERENCE_ATTITUDE) {
            double q[4];
            if (fluxcal_quaternion_from_rotation(c->rotation, q) == FLUXCAL_OK)
                set(d, d->root, "rotation_quaternion", reals(d, q, 4, 0));
        }
    }
    if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE && c->reference_log.used)
        write_reference_log(d, "reference_log", &c->reference_log);
    if (c->version >= 4 && c->attitude_log.used)
        write_reference_log(d, "attitude_log", &c->attitude_log);
    if (c->version >= 4 && c->against_log.used)
        write_reference_log(d, "against_log", &c->against_log);
}

static void write_parameters(doc *d, const fluxcal_calibration *c)
{
    json_t *sd = json_object(), *names = json_array(), *units = json_array();
    int i;
    set(d, d->root, "bias_nT", reals(d, c->params.bias_nT, 3, 0));
    set(d, d->root, "scale", reals(d, c->params.scale, 3, 0));
    set(d, d->root, "nonorthogonality_deg", reals(d, c->params.nonorth_rad, 3, 1));
    if (sd != NULL) {
        set(d, sd, "bias_nT", reals(d, c->stddev, 3, 0));
        set(d, sd, "scale", reals(d, c->stddev + 3, 3, 0));
        set(d, sd, "nonorthogonality_deg", reals(d, c->stddev + 6, 3, 1));
    }
    set(d, d->root, "stddev", sd);
    set(d, d->root, "covariance", matrix(d, c->covariance, 9, 9, 6, 9));
    for (i = 0; names != NULL && units != NULL && i < 9; i++) {
        append(d, names, text(d, fluxcal_param_name(i)));
        append(d, units, text(d, parameter_units[i]));
    }
    set(d, d->root, "covariance_parameters", names);
    set(d, d->root, "covariance_units", units);
}

static void write_temperature(doc *d, const fluxcal_calibration *c)
{
    json_t *t, *sd;
    if (c->kind != FLUXCAL_KIND_THERMAL) {
        if (c->has_temperature_range)
            set(d, d->root, "temperature_range_C", reals(d, c->temperature_range_C, 2, 0));
        if (c->warnings & FLUXCAL_WARN_TEMPERATURE_FAILED)
            set(d, d->root, "temperature_status",
                text(d, fluxcal_status_name(c->temperature_status) != NULL
                            ? fluxcal_status_name(c->temperature_status)
                            : "FLUXCAL_ERR_NUMERICAL"));
        return;
    }
    t = json_object();
    sd = json_object();
    if (t == NULL || sd == NULL) {
        d->allocated = 0;
        json_decref(t);
        json_decref(sd);
        return;
    }
    set(d, t, "t0_C", real(d, c->t0_C));
    if (c->has_temperature_range)
        set(d, t, "range_C", reals(d, c->temperature_range_C, 2, 0));
    set(d, t, "bias_tempco_nT_per_K", reals(d, c->bias_tempco_nT_per_K, 3, 0));
    set(d, t, "scale_tempco_per_K", reals(d, c->scale_tempco_per_K, 3, 0));
    set(d, sd, "bias_tempco_nT_per_K", reals(d, c->thermal_stddev, 3, 0));
    set(d, sd, "scale_tempco_per_K", reals(d, c->thermal_stddev + 3, 3, 0));
    set(d, t, "stddev", sd);
    set(d, t, "covariance", matrix(d, c->thermal_covariance, 15, 15, 6, 9));
    set(d, d->root, "temperature", t);
}

/* How well it describes its readings, and how it was found. */
static void write_figures(doc *d, const fluxcal_calibration *c)
{
    json_t *root = d->root;
    set(d, root, "samples", json_integer((json_int_t)c->samples));
    set(d, root, "raw_rms_nT", real(d, c->raw_rms_nT));
    set(d, root, "residual_rms_nT", real(d, c->residual_rms_nT));
    set(d, root, "coverage", real(d, c->coverage));
    set(d, root, "coverage_raw", real(d, c->coverage_raw));
    set(d, root, "raw_radius_nT", real(d, c->raw_radius_nT));
    if (c->sigma_nT > 0.0)
        set(d, root, "sigma_nT", real(d, c->sigma_nT));
    if (c->noise_nT > 0.0)
        set(d, root, "noise_nT", real(d, c->noise_nT));
    /* the batch fit's always, as since 1.0; any other's that has them */
    if (c->method == FLUXCAL_METHOD_BATCH || c->iterations != 0)
        set(d, root, "iterations", json_integer(c->iterations));
    if (c->method == FLUXCAL_METHOD_BATCH || c->stop != FLUXCAL_STOP_NONE)
        set(d, root, "stop",
            text(d, fluxcal_stop_name(c->stop) ? fluxcal_stop_name(c->stop) : "none"));
    if (c->condition > 0.0)
        set(d, root, "condition", real(d, c->condition));
    if (c->correlation_widening > 0.0)
        set(d, root, "correlation_widening", real(d, c->correlation_widening));
    if (c->method == FLUXCAL_METHOD_EKF) {
        set(d, root, "refused", json_integer((json_int_t)c->refused));
        set(d, root, "handover", json_integer((json_int_t)c->handover));
        set(d, root, "consistency", real(d, c->consistency));
    }
    if (c->repeated > 0)
        set(d, root, "repeated", json_integer((json_int_t)c->repeated));
}

static void write_outliers(doc *d, const fluxcal_calibration *c)
{
    json_t *list;
    size_t i;
    if (c->keep_outliers)
        set(d, d->root, "keep_outliers", json_true());
    if (!(c->outlier_limit_nT > 0.0))
        return;
    set(d, d->root, "outlier_limit_nT", real(d, c->outlier_limit_nT));
    if (c->outlier_run_limit_nT > 0.0)
        set(d, d->root, "outlier_run_limit_nT", real(d, c->outlier_run_limit_nT));
    set(d, d->root, "outliers_count", json_integer((json_int_t)c->outliers_count));
    if (c->outliers == NULL && c->outliers_count > 0)
        return; /* counted, not listed */
    list = json_array();
    for (i = 0; list != NULL && i < c->outliers_count; i++)
        append(d, list, json_integer((json_int_t)c->outliers[i]));
    set(d, d->root, "outliers", list);
}

/* The nine in the file's units: angles (the last three) in degrees. */
static json_t *nine(doc *d, const double v[9])
{
    double file_units[9];
    int i;
    for (i = 0; i < 9; i++)
        file_units[i] = i >= 6 ? angle_deg(v[i]) : v[i];
    return reals(d, file_units, 9, 0);
}

/* What record version 2 adds: the readings set aside before the fit, the
 * readings' size against the field, the models compared, the halves. */
static void write_screening(doc *d, const fluxcal_calibration *c)
{
    json_t *o;
    double per_axis[3];
    int a;
    if (c->saturated > 0 && (o = json_object()) != NULL) {
        for (a = 0; a < 3; a++)
            per_axis[a] = (double)c->saturated_axis[a];
        set(d, o, "count", json_integer((json_int_t)c->saturated));
        set(d, o, "per_axis", reals(d, per_axis, 3, 0));
        set(d, o, "low_nT", reals(d, c->saturation_low_nT, 3, 0));
        set(d, o, "high_nT", reals(d, c->saturation_high_nT, 3, 0));
        set(d, d->root, "saturated", o);
    }
    if (c->temperature_outliers > 0)
        set(d, d->root, "temperature_outliers", json_integer((json_int_t)c->temperature_outliers));
    if ((c->saturated > 0 || c->temperature_outliers > 0) && c->screened_kept)
        set(d, d->root, "screened_kept", json_true());
    if (c->radius_ratio > 0.0)
        set(d, d->root, "radius_ratio", real(d, c->radius_ratio));
    if (c->has_halves && (o = json_object()) != NULL) {
        set(d, o, "difference", nine(d, c->halves_difference));
        set(d, o, "sigmas", reals(d, c->halves_sigmas, 9, 0));
        set(d, d->root, "halves", o);
    }
}

/* Record version 3's accelerometer alignment. */
static void write_accelerometer(doc *d, const fluxcal_calibration *c)
{
    json_t *o = json_object(), *rows = json_array();
    size_t i;
    if (o == NULL || rows == NULL) {
        d->allocated = 0;
        json_decref(o);
        json_decref(rows);
        return;
    }
    for (i = 0; i < 3; i++)
        append(d, rows, reals(d, c->accel_rotation + 3 * i, 3, 0));
    set(d, o, "rotation", rows);
    set(d, o, "rotation_deg", reals(d, c->accel_rotation_rad, 3, 1));
    set(d, o, "rotation_stddev_deg", reals(d, c->accel_rotation_stddev_rad, 3, 1));
    set(d, o, "dip_deg", real(d, angle_deg(c->dip_rad)));
    set(d, o, "dip_stddev_deg", real(d, angle_deg(c->dip_stddev_rad)));
    set(d, o, "readings", json_integer((json_int_t)c->accel_readings));
    set(d, d->root, "accelerometer", o);
}

static json_t *model_score(doc *d, const fluxcal_model_score *m)
{
    json_t *o = json_object();
    const char *status = m->status == FLUXCAL_OK ? "accepted" : fluxcal_status_name(m->status);
    if (o == NULL) {
        d->allocated = 0;
        return NULL;
    }
    set(d, o, "model", text(d, fluxcal_model_name(m->model) ? fluxcal_model_name(m->model) : ""));
    set(d, o, "status", text(d, status != NULL ? status : "refused"));
    set(d, o, "free_parameters", json_integer(m->free_parameters));
    if (m->status == FLUXCAL_OK) {
        set(d, o, "residual_rms_nT", real(d, m->residual_rms_nT));
        set(d, o, "criterion", real(d, m->criterion));
    }
    if (m->held_parameter >= 0 && m->held_parameter < 9) {
        int angle = m->held_parameter >= 6;
        set(d, o, "held", text(d, fluxcal_param_name(m->held_parameter)));
        if (fluxcal_model_name(m->held_judged_by) != NULL)
            set(d, o, "held_judged_by", text(d, fluxcal_model_name(m->held_judged_by)));
        set(d, o, "held_estimate", real(d, angle ? angle_deg(m->held_estimate) : m->held_estimate));
        set(d, o, "held_stddev", real(d, angle ? angle_deg(m->held_stddev) : m->held_stddev));
    }
    return o;
}

static void write_model_selection(doc *d, const fluxcal_calibration *c)
{
    json_t *list;
    size_t i;
    if (c->model_candidates == 0 || (list = json_array()) == NULL)
        return;
    for (i = 0; i < c->model_candidates && i < FLUXCAL_MODEL_CANDIDATES; i++)
        append(d, list, model_score(d, &c->model_selection[i]));
    set(d, d->root, "model_selection", list);
}

/* The warnings in words, then their codes and the notes apart, so that a
 * reader gets the flags back and the words stay for people. */
static void write_warnings(doc *d, const fluxcal_calibration *c)
{
    json_t *words = json_array(), *codes = json_array(), *notes = json_array();
    size_t i, count = fluxcal_calibration_warning_count(c);
    if (words == NULL || codes == NULL || notes == NULL) {
        d->allocated = 0;
        json_decref(words);
        json_decref(codes);
        json_decref(notes);
        return;
    }
    for (i = 0; i < count; i++) {
        char sentence[FLUXCAL_NOTES_MAX];
        unsigned int flag;
        size_t needed;
        fluxcal_calibration_warning(c, i, &flag, sentence, sizeof sentence, &needed);
        append(d, words, text(d, sentence));
        append(d, flag != 0 ? codes : notes,
               text(d, flag != 0 ? fluxcal_warning_code(flag) : sentence));
    }
    set(d, d->root, "warnings", words);
    set(d, d->root, "warning_codes", codes);
    if (json_array_size(notes) > 0)
        set(d, d->root, "notes", notes);
    else
        json_decref(notes);
}

static void write_document(doc *d, const fluxcal_calibration *c)
{
    set(d, d->root, "format", text(d, FLUXCAL_FILE_FORMAT));
    set(d, d->root, "version", json_integer(FLUXCAL_FILE_FORMAT_VERSION));
    set(d, d->root, "fluxcal_version", text(d, c->fluxcal_version));
    set(d, d->root, "method", text(d, fluxcal_method_name(c->method)));
    write_model(d, c);
    write_reference(d, c);
    write_parameters(d, c);
    write_temperature(d, c);
    write_figures(d, c);
    write_outliers(d, c);
    if (c->input[0] != '\0')
        set(d, d->root, "input", text(d, c->input));
    if (c->unit_nT > 0.0 && c->unit_nT != 1.0) {
        set(d, d->root, "unit", text(d, c->unit));
        set(d, d->root, "unit_nT", real(d, c->unit_nT));
    }
    if (c->version >= 2) {
        write_screening(d, c);
        write_model_selection(d, c);
    }
    if (c->version >= 3 && c->accel_status == 1)
        write_accelerometer(d, c);
    if (c->version >= 3 && c->reference == FLUXCAL_REFERENCE_SENSOR) {
        json_t *o = json_object();
        if (o == NULL)
            d->allocated = 0;
        else {
            set(d, o, "angle_rms_deg", real(d, angle_deg(c->consistency_angle_rms_rad)));
            set(d, o, "angle_max_deg", real(d, angle_deg(c->consistency_angle_max_rad)));
            set(d, o, "xy_angle_max_deg", real(d, angle_deg(c->consistency_xy_angle_max_rad)));
            set(d, o, "xy_length_max_nT", real(d, c->consistency_xy_length_max_nT));
            set(d, d->root, "consistency", o);
        }
    }
    if (c->version >= 3 && c->reference == FLUXCAL_REFERENCE_ATTITUDE &&
        (c->has_lag || (c->warnings & FLUXCAL_WARN_LAG))) {
        json_t *lag = json_object();
        if (lag == NULL)
            d->allocated = 0;
        else {
            set(d, lag, "s", real(d, c->lag_s));
            if (c->lag_estimated || !c->has_lag)
                set(d, lag, "stddev_s", real(d, c->lag_stddev_s));
            if (c->lag_estimated)
                set(d, lag, "estimated", json_true());
            if (!c->has_lag) /* the lag the readings suggest, not taken */
                set(d, lag, "suspected", json_true());
            set(d, d->root, "lag", lag);
        }
    }
    write_warnings(d, c);
}

int fluxcal_calibration_write(const fluxcal_calibration *c, char *buffer, size_t size,
                              size_t *needed)
{
    doc d;
    char *dumped;
    text_out out;
    int rc = fluxcal_calibration_check(c);
    if (rc != FLUXCAL_OK)
        return rc;
    if (needed == NULL || fluxcal_method_name(c->method) == NULL ||
        fluxcal_reference_name(c->reference) == NULL || fluxcal_model_name(c->model) == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    d.root = json_object();
    d.finite = d.allocated = 1;
    if (d.root == NULL)
        return FLUXCAL_ERR_OUT_OF_MEMORY;
    write_document(&d, c);
    dumped = d.finite && d.allocated ? json_dumps(d.root, JSON_INDENT(2) | JSON_REAL_PRECISION(17))
                                     : NULL;
    json_decref(d.root);
    if (!d.finite)
        return FLUXCAL_ERR_NONFINITE;
    if (dumped == NULL)
        return FLUXCAL_ERR_OUT_OF_MEMORY;
    text_out_init(&out, buffer, size);
    text_out_str(&out, dumped);
    text_out_bytes(&out, "\n", 1);
    free(dumped);
    return file_finish(&out, needed);
}
