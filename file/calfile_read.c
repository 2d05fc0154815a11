/* SPDX-License-Identifier: GPL-3.0-or-later */
/* A calibration file's text into a record: what correcting readings needs
 * is checked strictly, and a file lacking it is refused by name; what is
 * informative is taken when it has its type and passed over otherwise, as
 * every fluxcal reader since 1.0 has done, so that no file an older one
 * read is refused now. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <jansson.h>

#include "file_internal.h"

/* The problem with a file, said once. */
typedef struct reader {
    char *message;
    size_t size;
} reader;

#if defined(__GNUC__)
__attribute__((format(printf, 2, 3)))
#endif
static int
refuse(reader *r, const char *format, ...)
{
    text_out out;
    va_list args;
    text_out_init(&out, r->message, r->size);
    va_start(args, format);
    text_out_vformat(&out, format, args);
    va_end(args);
    text_out_finish(&out, NULL);
    return FLUXCAL_ERR_BAD_FILE;
}

/* ---- Required values ---- */

static int get_number(reader *r, json_t *object, const char *key, double *out)
{
    json_t *v = json_object_get(object, key);
    if (v == NULL)
        return refuse(r, "incomplete calibration: no \"%s\"", key);
    if (!json_is_number(v))
        return refuse(r, "\"%s\" must be a number", key);
    *out = json_number_value(v);
    return FLUXCAL_OK;
}

static int get_string(reader *r, json_t *object, const char *key, const char **out)
{
    json_t *v = json_object_get(object, key);
    if (v == NULL)
        return refuse(r, "incomplete calibration: no \"%s\"", key);
    if (!json_is_string(v))
        return refuse(r, "\"%s\" must be a string", key);
    *out = json_string_value(v);
    return FLUXCAL_OK;
}

/* The radians (an angle, or for twice the covariance of two, degrees
 * squared in the file) that the writer turns back into exactly the file's
 * degrees, when there are any: then reading a file and writing it again
 * gives it back byte for byte. The plain conversion nearly always is one;
 * otherwise a neighbour a few units in the last place away. */
static double radians_of(double degrees, int twice)
{
    double plain = twice ? angle_rad(angle_rad(degrees)) : angle_rad(degrees), up = plain,
           down = plain;
    int step;
#define BACK(r) (twice ? angle_deg(angle_deg(r)) : angle_deg(r))
    if (!isfinite(plain) || BACK(plain) == degrees)
        return plain;
    for (step = 0; step < 64; step++) {
        up = nextafter(up, HUGE_VAL);
        down = nextafter(down, -HUGE_VAL);
        if (BACK(up) == degrees)
            return up;
        if (BACK(down) == degrees)
            return down;
    }
#undef BACK
    return plain;
}

/* n numbers: into out, angles (degrees in the file) in radians. */
static int numbers_of(json_t *a, size_t n, double *out, int degrees)
{
    size_t i;
    if (!json_is_array(a) || json_array_size(a) != n)
        return -1;
    for (i = 0; i < n; i++) {
        json_t *v = json_array_get(a, i);
        if (!json_is_number(v))
            return -1;
        out[i] = degrees ? radians_of(json_number_value(v), 0) : json_number_value(v);
    }
    return 0;
}

/* Three numbers under key; where says in which object (" in \"stddev\""). */
static int get_triple(reader *r, json_t *object, const char *key, const char *where, double out[3],
                      int degrees)
{
    json_t *a = json_object_get(object, key);
    if (a == NULL)
        return refuse(r, "incomplete calibration: no \"%s\"%s", key, where);
    if (numbers_of(a, 3, out, degrees) < 0)
        return refuse(r, "\"%s\"%s must be an array of 3 numbers", key, where);
    return FLUXCAL_OK;
}

/* rows x cols numbers, the rows and columns angle_from to angle_to in
 * degrees in the file; -1 when it is not that. */
static int matrix_of(json_t *a, size_t rows, size_t cols, size_t angle_from, size_t angle_to,
                     double *out)
{
    size_t i, j;
    if (!json_is_array(a) || json_array_size(a) != rows)
        return -1;
    for (i = 0; i < rows; i++)
        if (numbers_of(json_array_get(a, i), cols, out + cols * i, 0) < 0)
            return -1;
    for (i = 0; i < rows; i++)
        for (j = 0; j < cols; j++) {
            int row = i >= angle_from && i < angle_to, col = j >= angle_from && j < angle_to;
            if (row || col)
                out[cols * i + j] = radians_of(out[cols * i + j], row && col);
        }
    return 0;
}

/* ---- Informative values: taken when they have their type ---- */

typedef enum { INFO_NUMBER, INFO_COUNT, INFO_UINT } info_kind;

typedef struct info_rule {
    const char *key;
    info_kind kind;
    size_t offset;
} info_rule;

#define INFO(key, kind)                                                                            \
    {                                                                                              \
#key, kind, offsetof(fluxcal_calibration, key)                                             \
    }

static const info_rule informative[] = {
    INFO(sigma_nT, INFO_NUMBER),
    INFO(noise_nT, INFO_NUMBER),
    INFO(condition, INFO_NUMBER),
    INFO(correlation_widening, INFO_NUMBER),
    INFO(coverage_raw, INFO_NUMBER),
    INFO(raw_radius_nT, INFO_NUMBER),
    INFO(consistency, INFO_NUMBER),
    INFO(outlier_limit_nT, INFO_NUMBER),
    INFO(outlier_run_limit_nT, INFO_NUMBER),
    INFO(iterations, INFO_UINT),
    INFO(refused, INFO_COUNT),
    INFO(handover, INFO_COUNT),
    INFO(repeated, INFO_COUNT),
    INFO(outliers_count, INFO_COUNT),
};

static void take_informative(json_t *root, fluxcal_calibration *c)
{
    size_t i;
    for (i = 0; i < sizeof informative / sizeof informative[0]; i++) {
        json_t *v = json_object_get(root, informative[i].key);
        char *at = (char *)c + informative[i].offset;
        if (informative[i].kind == INFO_NUMBER && json_is_number(v) &&
            isfinite(json_number_value(v)))
            *(double *)(void *)at = json_number_value(v);
        else if (informative[i].kind == INFO_COUNT && json_is_integer(v) &&
                 json_integer_value(v) >= 0)
            *(size_t *)(void *)at = (size_t)json_integer_value(v);
        else if (informative[i].kind == INFO_UINT && json_is_integer(v) &&
                 json_integer_value(v) >= 0 && json_integer_value(v) <= 0xFFFFFFFFLL)
            *(unsigned int *)(void *)at = (unsigned int)json_integer_value(v);
    }
}

static void take_string(json_t *v, char *to, size_t size)
{
    if (json_is_string(v))
        file_copy(to, size, json_string_value(v));
}

/* ---- The parts ---- */

static int read_header(reader *r, json_t *root)
{
    const char *s = NULL;
    json_t *version = json_object_get(root, "version");
    int rc = get_string(r, root, "format", &s);
    if (rc != FLUXCAL_OK)
        return rc;
    if (strcmp(s, FLUXCAL_FILE_FORMAT) != 0)
        return refuse(r, "not a calibration file (\"format\" is \"%.40s\")", s);
    if (!json_is_integer(version))
        return refuse(r, "\"version\" must be an integer");
    if (json_integer_value(version) != FLUXCAL_FILE_FORMAT_VERSION)
        return refuse(r,
                      "calibration format version %lld is not supported (this fluxcal reads "
                      "version %d)",
                      (long long)json_integer_value(version), FLUXCAL_FILE_FORMAT_VERSION);
    return FLUXCAL_OK;
}

/* a method this reader does not know was named by hand: such a file has
 * always been read */
static int read_method(reader *r, json_t *root, fluxcal_calibration *c)
{
    const char *s = NULL;
    int rc = get_string(r, root, "method", &s);
    if (rc != FLUXCAL_OK)
        return rc;
    for (c->method = 0; fluxcal_method_name(c->method) != NULL; c->method++)
        if (strcmp(s, fluxcal_method_name(c->method)) == 0)
            break;
    if (fluxcal_method_name(c->method) == NULL)
        c->method = FLUXCAL_METHOD_MANUAL;
    return FLUXCAL_OK;
}

static int read_version_of_fluxcal(reader *r, json_t *root, fluxcal_calibration *c)
{
    const char *s = NULL;
    int rc = get_string(r, root, "fluxcal_version", &s);
    if (rc == FLUXCAL_OK)
        file_copy(c->fluxcal_version, sizeof c->fluxcal_version, s);
    return rc;
}

static int read_parameters(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *sd = json_object_get(root, "stddev"), *cov = json_object_get(root, "covariance");
    int k, rc;
    if ((rc = get_triple(r, root, "bias_nT", "", c->params.bias_nT, 0)) != FLUXCAL_OK ||
        (rc = get_triple(r, root, "scale", "", c->params.scale, 0)) != FLUXCAL_OK ||
        (rc = get_triple(r, root, "nonorthogonality_deg", "", c->params.nonorth_rad, 1)) !=
            FLUXCAL_OK)
        return rc;
    for (k = 0; k < 3; k++)
        if (!(c->params.scale[k] > 0.0))
            return refuse(r, "singular calibration: scale %c = %g cannot be inverted", "xyz"[k],
                          c -> params.scale[k]);
    if (fluxcal_params_check(&c->params) != FLUXCAL_OK)
        return refuse(r, "unusable calibration: non-orthogonality beyond %g deg",
                      angle_deg(FLUXCAL_MAX_ANGLE_RAD));
    if (sd == NULL)
        return refuse(r, "incomplete calibration: no \"stddev\"");
    if (!json_is_object(sd))
        return refuse(r, "\"stddev\" must be an object");
    if ((rc = get_triple(r, sd, "bias_nT", " in \"stddev\"", c->stddev, 0)) != FLUXCAL_OK ||
        (rc = get_triple(r, sd, "scale", " in \"stddev\"", c->stddev + 3, 0)) != FLUXCAL_OK ||
        (rc = get_triple(r, sd, "nonorthogonality_deg", " in \"stddev\"", c->stddev + 6, 1)) !=
            FLUXCAL_OK)
        return rc;
    if (cov == NULL)
        return refuse(r, "incomplete calibration: no \"covariance\"");
    if (matrix_of(cov, 9, 9, 6, 9, c->covariance) < 0)
        return refuse(r, "\"covariance\" must be 9 rows of 9 numbers");
    return FLUXCAL_OK;
}

static int read_rotation(reader *r, json_t *root, fluxcal_calibration *c)
{
    const double *m = c->rotation;
    double det;
    if (matrix_of(json_object_get(root, "rotation"), 3, 3, 0, 0, c->rotation) < 0)
        return refuse(r, "a vector calibration needs \"rotation\": 3 rows of 3 numbers");
    c->kind = FLUXCAL_KIND_VECTOR;
    if (fluxcal_calibration_check(c) == FLUXCAL_OK)
        return FLUXCAL_OK;
    det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
          m[2] * (m[3] * m[7] - m[4] * m[6]);
    return det < 0.0 ? refuse(r, "\"rotation\" is a reflection, not a rotation")
                     : refuse(r, "\"rotation\" is not a rotation (its rows are not orthonormal)");
}

/* roll, pitch, yaw and their 1-sigma, informative beside the matrix */
static void read_rotation_angles(json_t *root, fluxcal_calibration *c)
{
    numbers_of(json_object_get(root, "rotation_deg"), 3, c->rotation_rad, 1);
    numbers_of(json_object_get(root, "rotation_stddev_deg"), 3, c->rotation_stddev_rad, 1);
}

static void read_field_model(json_t *m, fluxcal_field_model *f)
{
    json_t *date = json_object_get(m, "date"), *source = json_object_get(m, "date_source");
    int s;
    f->source = FLUXCAL_FIELD_IGRF;
    if (json_is_number(json_object_get(m, "latitude_deg")))
        f->latitude_deg = json_number_value(json_object_get(m, "latitude_deg"));
    if (json_is_number(json_object_get(m, "longitude_deg")))
        f->longitude_deg = json_number_value(json_object_get(m, "longitude_deg"));
    if (json_is_number(json_object_get(m, "altitude_km")))
        f->altitude_km = json_number_value(json_object_get(m, "altitude_km"));
    if (json_is_number(json_object_get(m, "decimal_year")))
        f->decimal_year = json_number_value(json_object_get(m, "decimal_year"));
    if (!json_is_string(date) || !json_is_string(source))
        return;
    for (s = FLUXCAL_DATE_GIVEN; file_date_source_name(s) != NULL; s++)
        if (strcmp(json_string_value(source), file_date_source_name(s)) == 0)
            break;
    if (file_date_source_name(s) == NULL || strlen(json_string_value(date)) >= sizeof f->date)
        return;
    f->date_source = s;
    file_copy(f->date, sizeof f->date, json_string_value(date));
}

static void read_reference_log(json_t *o, fluxcal_reference_log *log)
{
    json_t *v;
    log->used = 1;
    take_string(json_object_get(o, "file"), log->file, sizeof log->file);
    if (json_is_integer(v = json_object_get(o, "entries")) && json_integer_value(v) >= 0)
        log->entries = (size_t)json_integer_value(v);
    if (json_is_integer(v = json_object_get(o, "dropped")) && json_integer_value(v) >= 0)
        log->dropped = (size_t)json_integer_value(v);
    if (json_is_number(v = json_object_get(o, "offset_s")))
        log->offset_s = json_number_value(v);
    if (json_is_number(v = json_object_get(o, "max_gap_s")))
        log->max_gap_s = json_number_value(v);
}

static int read_reference(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *model = json_object_get(root, "field_model"), *log;
    const char *s = NULL;
    int rc = get_string(r, root, "reference", &s);
    if (rc != FLUXCAL_OK)
        return rc;
    for (c->reference = 0; fluxcal_reference_name(c->reference) != NULL; c->reference++)
        if (strcmp(s, fluxcal_reference_name(c->reference)) == 0)
            break;
    if (fluxcal_reference_name(c->reference) == NULL)
        return refuse(r,
                      "\"reference\" must be \"constant\", \"column\", \"relative\", "
                      "\"vector\", \"attitude\" or \"sensor\", not \"%.40s\"",
                      s);
    /* (a gyro-aided calibration's reference is its field's: its rotation
     * is the gyro's frame) */
    if ((c->reference >= FLUXCAL_REFERENCE_VECTOR || json_object_get(root, "rotation") != NULL) &&
        (rc = read_rotation(r, root, c)) != FLUXCAL_OK)
        return rc;
    if (c->reference >= FLUXCAL_REFERENCE_VECTOR || c->kind == FLUXCAL_KIND_VECTOR)
        read_rotation_angles(root, c);
    if (c->reference != FLUXCAL_REFERENCE_CONSTANT && c->reference != FLUXCAL_REFERENCE_ATTITUDE) {
        if (json_is_number(json_object_get(root, "mean_field_nT")))
            c->field_nT = json_number_value(json_object_get(root, "mean_field_nT"));
        log = json_object_get(root, "reference_log");
        if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE && log != NULL && !json_is_object(log))
            return refuse(r, "\"reference_log\" must be an object");
        if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE && log != NULL)
            read_reference_log(log, &c->reference_log);
        return FLUXCAL_OK;
    }
    if ((rc = get_number(r, root, "field_nT", &c->field_nT)) != FLUXCAL_OK)
        return rc;
    if (!(c->field_nT > 0.0))
        return refuse(r, "\"field_nT\" must be positive");
    if (model != NULL && !json_is_object(model))
        return refuse(r, "\"field_model\" must be an object");
    if (model != NULL)
        read_field_model(model, &c->field_model);
    if (json_is_number(json_object_get(root, "field_sigma_nT")))
        c->field_sigma_nT = json_number_value(json_object_get(root, "field_sigma_nT"));
    return FLUXCAL_OK;
}

static int read_model(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *model = json_object_get(root, "model"), *held = json_object_get(root, "held"), *name;
    size_t h;
    if (model == NULL)
        return FLUXCAL_OK;
    for (c->model = 0; json_is_string(model) && fluxcal_model_name(c->model) != NULL; c->model++)
        if (strcmp(json_string_value(model), fluxcal_model_name(c->model)) == 0)
            break;
    if (!json_is_string(model) || fluxcal_model_name(c->model) == NULL || !json_is_array(held))
        goto refused;
    json_array_foreach(held, h, name)
    {
        int p;
        for (p = 0; p < 9 && json_is_string(name); p++)
            if (strcmp(json_string_value(name), fluxcal_param_name(p)) == 0)
                break;
        if (p == 9 || !json_is_string(name))
            goto refused;
        c->held |= FLUXCAL_PARAM_BIT(p);
    }
    return FLUXCAL_OK;
refused:
    return refuse(r, "\"model\" must name the model, with \"held\" the parameters it held "
                     "(bx ... gamma)");
}

static int read_temperature(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *t = json_object_get(root, "temperature"), *sd;
    const char *where = " in \"temperature\"";
    int rc;
    if (numbers_of(json_object_get(root, "temperature_range_C"), 2, c->temperature_range_C, 0) == 0)
        c->has_temperature_range = 1;
    if (t == NULL)
        return FLUXCAL_OK;
    if (!json_is_object(t))
        return refuse(r, "\"temperature\" must be an object");
    if (c->kind == FLUXCAL_KIND_VECTOR)
        return refuse(r, "a calibration has temperature terms or a rotation, not both");
    if ((rc = get_number(r, t, "t0_C", &c->t0_C)) != FLUXCAL_OK ||
        (rc = get_triple(r, t, "bias_tempco_nT_per_K", where, c->bias_tempco_nT_per_K, 0)) !=
            FLUXCAL_OK ||
        (rc = get_triple(r, t, "scale_tempco_per_K", where, c->scale_tempco_per_K, 0)) !=
            FLUXCAL_OK)
        return rc;
    c->kind = FLUXCAL_KIND_THERMAL;
    c->has_temperature_range =
        numbers_of(json_object_get(t, "range_C"), 2, c->temperature_range_C, 0) == 0;
    sd = json_object_get(t, "stddev");
    numbers_of(json_object_get(sd, "bias_tempco_nT_per_K"), 3, c->thermal_stddev, 0);
    numbers_of(json_object_get(sd, "scale_tempco_per_K"), 3, c->thermal_stddev + 3, 0);
    matrix_of(json_object_get(t, "covariance"), 15, 15, 6, 9, c->thermal_covariance);
    return FLUXCAL_OK;
}

static int read_samples(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *samples = json_object_get(root, "samples");
    if (samples == NULL)
        return refuse(r, "incomplete calibration: no \"samples\"");
    if (!json_is_integer(samples) || json_integer_value(samples) < 0)
        return refuse(r, "\"samples\" must be a count");
    c->samples = (size_t)json_integer_value(samples);
    return FLUXCAL_OK;
}

static int read_figures(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *stop = json_object_get(root, "stop");
    int rc;
    if ((rc = get_number(r, root, "raw_rms_nT", &c->raw_rms_nT)) != FLUXCAL_OK ||
        (rc = get_number(r, root, "residual_rms_nT", &c->residual_rms_nT)) != FLUXCAL_OK ||
        (rc = get_number(r, root, "coverage", &c->coverage)) != FLUXCAL_OK)
        return rc;
    take_informative(root, c);
    for (c->stop = 0; json_is_string(stop) && fluxcal_stop_name(c->stop) != NULL; c->stop++)
        if (strcmp(json_string_value(stop), fluxcal_stop_name(c->stop)) == 0)
            break;
    if (!json_is_string(stop) || fluxcal_stop_name(c->stop) == NULL)
        c->stop = FLUXCAL_STOP_NONE;
    c->keep_outliers = json_is_true(json_object_get(root, "keep_outliers"));
    if (json_object_get(root, "outliers_count") == NULL &&
        json_is_array(json_object_get(root, "outliers")))
        c->outliers_count = json_array_size(json_object_get(root, "outliers"));
    take_string(json_object_get(root, "input"), c->input, sizeof c->input);
    return FLUXCAL_OK;
}

static int read_unit(reader *r, json_t *root, fluxcal_calibration *c)
{
    json_t *unit = json_object_get(root, "unit");
    int rc;
    if (json_object_get(root, "unit_nT") == NULL)
        return FLUXCAL_OK;
    if ((rc = get_number(r, root, "unit_nT", &c->unit_nT)) != FLUXCAL_OK)
        return rc;
    if (!(c->unit_nT > 0.0) || !(c->unit_nT <= 1e12))
        return refuse(r, "\"unit_nT\" must be the nT in one unit of the samples");
    if (!json_is_string(unit) || strlen(json_string_value(unit)) >= sizeof c->unit)
        return refuse(r, "\"unit\" must name the samples' unit (with unit_nT)");
    file_copy(c->unit, sizeof c->unit, json_string_value(unit));
    return FLUXCAL_OK;
}

/* A line of notes: the sentence, with any line break in it a space. */
static void add_note(fluxcal_calibration *c, const char *sentence)
{
    size_t used = strlen(c->notes), i;
    char line[FLUXCAL_NOTES_MAX];
    file_copy(line, sizeof line, sentence);
    for (i = 0; line[i] != '\0'; i++)
        if (line[i] == '\n' || line[i] == '\r')
            line[i] = ' ';
    if (line[0] == '\0' || used + (used > 0) + strlen(line) >= sizeof c->notes)
        return; /* what does not fit is left out whole */
    if (used > 0)
        c->notes[used++] = '\n';
    memcpy(c->notes + used, line, strlen(line) + 1);
}

/* Since 1.5 the flags come back from their codes and the notes stand
 * apart; an older file's warnings are its notes. */
static void read_warnings(json_t *root, fluxcal_calibration *c)
{
    json_t *codes = json_object_get(root, "warning_codes"), *item;
    json_t *notes =
        json_is_array(codes) ? json_object_get(root, "notes") : json_object_get(root, "warnings");
    size_t i;
    json_array_foreach(codes, i, item)
    {
        if (json_is_string(item))
            c->warnings |= file_warning_flag(json_string_value(item));
    }
    json_array_foreach(notes, i, item)
    {
        if (json_is_string(item))
            add_note(c, json_string_value(item));
    }
}

/* n counts (whole numbers >= 0) into out; -1 when it is not that. */
static int counts_of(json_t *a, size_t n, size_t *out)
{
    size_t i;
    if (!json_is_array(a) || json_array_size(a) != n)
        return -1;
    for (i = 0; i < n; i++) {
        json_t *v = json_array_get(a, i);
        if (!json_is_number(v) || !(json_number_value(v) >= 0.0) || json_number_value(v) > 1e18)
            return -1;
        out[i] = (size_t)json_number_value(v);
    }
    return 0;
}

/* The nine in the file's units (angles in degrees) back into the record's. */
static int nine_of(json_t *a, double out[9])
{
    int i;
    if (numbers_of(a, 9, out, 0) < 0)
        return -1;
    for (i = 6; i < 9; i++)
        out[i] = radians_of(out[i], 0);
    return 0;
}

static int parameter_named(const char *name)
{
    int i;
    for (i = 0; i < 9; i++)
        if (strcmp(fluxcal_param_name(i), name) == 0)
            return i;
    return -1;
}

static int status_named(const char *name)
{
    int code;
    if (strcmp(name, "accepted") == 0)
        return FLUXCAL_OK;
    for (code = -1; fluxcal_status_name(code) != NULL; code--)
        if (strcmp(fluxcal_status_name(code), name) == 0)
            return code;
    return FLUXCAL_ERR_UNOBSERVABLE;
}

static int model_named(const char *name)
{
    int m;
    for (m = 0; fluxcal_model_name(m) != NULL; m++)
        if (strcmp(fluxcal_model_name(m), name) == 0)
            return m;
    return -1;
}

/* One entry of "model_selection"; 0 when it is not one. */
static int read_model_score(json_t *o, fluxcal_model_score *m)
{
    json_t *model = json_object_get(o, "model"), *status = json_object_get(o, "status");
    json_t *held = json_object_get(o, "held"), *free = json_object_get(o, "free_parameters");
    if (!json_is_string(model) || model_named(json_string_value(model)) < 0 ||
        !json_is_string(status) || !json_is_integer(free) || json_integer_value(free) < 0 ||
        json_integer_value(free) > 9)
        return 0;
    memset(m, 0, sizeof *m);
    m->model = model_named(json_string_value(model));
    m->status = status_named(json_string_value(status));
    m->free_parameters = (unsigned int)json_integer_value(free);
    m->criterion = m->status == FLUXCAL_OK ? 0.0 : HUGE_VAL;
    m->held_parameter = m->held_judged_by = -1;
    if (m->status == FLUXCAL_OK) {
        json_t *rms = json_object_get(o, "residual_rms_nT"),
               *crit = json_object_get(o, "criterion");
        if (json_is_number(rms) && isfinite(json_number_value(rms)))
            m->residual_rms_nT = json_number_value(rms);
        if (json_is_number(crit) && isfinite(json_number_value(crit)))
            m->criterion = json_number_value(crit);
    }
    if (json_is_string(held) && parameter_named(json_string_value(held)) >= 0) {
        json_t *at = json_object_get(o, "held_estimate"), *sd = json_object_get(o, "held_stddev");
        int angle;
        json_t *by = json_object_get(o, "held_judged_by");
        m->held_parameter = parameter_named(json_string_value(held));
        if (json_is_string(by))
            m->held_judged_by = model_named(json_string_value(by));
        angle = m->held_parameter >= 6;
        if (json_is_number(at))
            m->held_estimate = angle ? radians_of(json_number_value(at), 0) : json_number_value(at);
        if (json_is_number(sd))
            m->held_stddev = angle ? radians_of(json_number_value(sd), 0) : json_number_value(sd);
    }
    return 1;
}

/* What record version 2 holds, each part taken when it has its form (a
 * file from before 1.6 has none of them). */
static void read_screening(json_t *root, fluxcal_calibration *c)
{
    json_t *sat = json_object_get(root, "saturated"), *halves = json_object_get(root, "halves");
    json_t *count = json_object_get(sat, "count"), *list = json_object_get(root, "model_selection");
    json_t *temps = json_object_get(root, "temperature_outliers");
    json_t *ratio = json_object_get(root, "radius_ratio"), *item;
    size_t i;
    if (json_is_integer(count) && json_integer_value(count) > 0 &&
        counts_of(json_object_get(sat, "per_axis"), 3, c->saturated_axis) == 0 &&
        numbers_of(json_object_get(sat, "low_nT"), 3, c->saturation_low_nT, 0) == 0 &&
        numbers_of(json_object_get(sat, "high_nT"), 3, c->saturation_high_nT, 0) == 0) {
        c->saturated = (size_t)json_integer_value(count);
    } else {
        memset(c->saturated_axis, 0, sizeof c->saturated_axis);
        memset(c->saturation_low_nT, 0, sizeof c->saturation_low_nT);
        memset(c->saturation_high_nT, 0, sizeof c->saturation_high_nT);
    }
    if (json_is_integer(temps) && json_integer_value(temps) > 0)
        c->temperature_outliers = (size_t)json_integer_value(temps);
    c->screened_kept = (c->saturated > 0 || c->temperature_outliers > 0) &&
                       json_is_true(json_object_get(root, "screened_kept"));
    if (json_is_number(ratio) && json_number_value(ratio) > 0.0 &&
        isfinite(json_number_value(ratio)))
        c->radius_ratio = json_number_value(ratio);
    c->has_halves = nine_of(json_object_get(halves, "difference"), c->halves_difference) == 0 &&
                    numbers_of(json_object_get(halves, "sigmas"), 9, c->halves_sigmas, 0) == 0;
    if (!c->has_halves) {
        memset(c->halves_difference, 0, sizeof c->halves_difference);
        memset(c->halves_sigmas, 0, sizeof c->halves_sigmas);
    }
    json_array_foreach(list, i, item)
    {
        if (c->model_candidates < FLUXCAL_MODEL_CANDIDATES &&
            read_model_score(item, &c->model_selection[c->model_candidates]))
            c->model_candidates++;
    }
}

/* What record version 3 holds: an attitude-aided calibration's lag, as
 * "lag": {"s": ..., "stddev_s": ..., "estimated": true}. */
static void read_lag(json_t *root, fluxcal_calibration *c)
{
    json_t *lag = json_object_get(root, "lag"), *s = json_object_get(lag, "s");
    json_t *sd = json_object_get(lag, "stddev_s");
    int suspected = json_is_true(json_object_get(lag, "suspected"));
    if (c->reference != FLUXCAL_REFERENCE_ATTITUDE || !json_is_number(s) ||
        !isfinite(json_number_value(s)) || (suspected && !(c->warnings & FLUXCAL_WARN_LAG)))
        return;
    c->has_lag = !suspected;
    c->lag_s = json_number_value(s);
    c->lag_estimated = !suspected && json_is_true(json_object_get(lag, "estimated"));
    if ((c->lag_estimated || suspected) && json_is_number(sd) && json_number_value(sd) >= 0.0 &&
        isfinite(json_number_value(sd)))
        c->lag_stddev_s = json_number_value(sd);
}

/* Record version 3's accelerometer alignment, when it has its form and a
 * rotation (rows orthonormal to 1e-9). */
static void read_accelerometer(json_t *root, fluxcal_calibration *c)
{
    json_t *o = json_object_get(root, "accelerometer"), *n = json_object_get(o, "readings");
    json_t *dip = json_object_get(o, "dip_deg"), *sd = json_object_get(o, "dip_stddev_deg");
    double *m = c->accel_rotation;
    int i, j;
    if (!json_is_object(o) || matrix_of(json_object_get(o, "rotation"), 3, 3, 0, 0, m) < 0 ||
        numbers_of(json_object_get(o, "rotation_deg"), 3, c->accel_rotation_rad, 1) < 0 ||
        numbers_of(json_object_get(o, "rotation_stddev_deg"), 3, c->accel_rotation_stddev_rad, 1) <
            0 ||
        !json_is_number(dip) || !json_is_number(sd) || !json_is_integer(n) ||
        json_integer_value(n) < 0)
        goto none;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            if (!(fabs(m[3 * i] * m[3 * j] + m[3 * i + 1] * m[3 * j + 1] +
                       m[3 * i + 2] * m[3 * j + 2] - (i == j)) <= 1e-9))
                goto none;
    c->dip_rad = radians_of(json_number_value(dip), 0);
    c->dip_stddev_rad = radians_of(json_number_value(sd), 0);
    c->accel_readings = (size_t)json_integer_value(n);
    c->accel_status = 1;
    return;
none:
    memset(c->accel_rotation, 0, sizeof c->accel_rotation);
    memset(c->accel_rotation_rad, 0, sizeof c->accel_rotation_rad);
    memset(c->accel_rotation_stddev_rad, 0, sizeof c->accel_rotation_stddev_rad);
}

/* Only what the writer writes back is kept of what was read (an informative
 * value out of its range, a key of a kind that has none), so that a file
 * read and written again reads as the same record. */
static void keep_what_is_written(fluxcal_calibration *c)
{
    if (!(c->sigma_nT > 0.0))
        c->sigma_nT = 0.0;
    if (!(c->noise_nT > 0.0))
        c->noise_nT = 0.0;
    if (!(c->condition > 0.0))
        c->condition = 0.0;
    if (!(c->correlation_widening > 0.0))
        c->correlation_widening = 0.0;
    if (c->method != FLUXCAL_METHOD_EKF) {
        c->refused = c->handover = 0;
        c->consistency = 0.0;
    }
    if (!(c->outlier_limit_nT > 0.0)) {
        c->outlier_limit_nT = c->outlier_run_limit_nT = 0.0;
        c->outliers_count = 0;
    }
    if (!(c->outlier_run_limit_nT > 0.0))
        c->outlier_run_limit_nT = 0.0;
    if ((c->reference != FLUXCAL_REFERENCE_CONSTANT &&
         c->reference != FLUXCAL_REFERENCE_ATTITUDE) ||
        !(c->field_sigma_nT > 0.0))
        c->field_sigma_nT = 0.0;
    if (!(c->warnings & FLUXCAL_WARN_TEMPERATURE_FAILED))
        c->temperature_status = 0;
    if (c->held == 0)
        c->model = FLUXCAL_MODEL_FULL;
    if (c->unit_nT == 1.0)
        file_copy(c->unit, sizeof c->unit, "nT");
}

static int read_document(reader *r, json_t *root, fluxcal_calibration *c)
{
    int rc;
    if (!json_is_object(root))
        return refuse(r, "not a calibration file (the JSON is not an object)");
    /* in the order the readers before have named what is missing */
    if ((rc = read_header(r, root)) != FLUXCAL_OK ||
        (rc = read_parameters(r, root, c)) != FLUXCAL_OK ||
        (rc = read_reference(r, root, c)) != FLUXCAL_OK ||
        (rc = read_model(r, root, c)) != FLUXCAL_OK ||
        (rc = read_method(r, root, c)) != FLUXCAL_OK ||
        (rc = read_samples(r, root, c)) != FLUXCAL_OK ||
        (rc = read_temperature(r, root, c)) != FLUXCAL_OK ||
        (rc = read_figures(r, root, c)) != FLUXCAL_OK ||
        (rc = read_version_of_fluxcal(r, root, c)) != FLUXCAL_OK ||
        (rc = read_unit(r, root, c)) != FLUXCAL_OK)
        return rc;
    read_warnings(root, c);
    /* a record without the logs cannot say what they left out */
    if (c->version < 4)
        c->warnings &= ~(FLUXCAL_WARN_ATTITUDE_GAPS | FLUXCAL_WARN_SENSOR_GAPS);
    if (c->version >= 2)
        read_screening(root, c);
    else
        c->warnings &= FLUXCAL_WARN_V1_FLAGS;
    if (c->version >= 3) {
        json_t *o = json_object_get(root, "consistency");
        struct {
            const char *key;
            double *into;
            int degrees;
        } figures[] = {{"angle_rms_deg", &c->consistency_angle_rms_rad, 1},
                       {"angle_max_deg", &c->consistency_angle_max_rad, 1},
                       {"xy_angle_max_deg", &c->consistency_xy_angle_max_rad, 1},
                       {"xy_length_max_nT", &c->consistency_xy_length_max_nT, 0}};
        size_t i;
        read_lag(root, c);
        read_accelerometer(root, c);
        if (c->version >= 4 && json_is_object(json_object_get(root, "attitude_log")))
            read_reference_log(json_object_get(root, "attitude_log"), &c->attitude_log);
        if (c->version >= 4 && json_is_object(json_object_get(root, "against_log")))
            read_reference_log(json_object_get(root, "against_log"), &c->against_log);
        for (i = 0; c->reference == FLUXCAL_REFERENCE_SENSOR && i < 4; i++) {
            json_t *v = json_object_get(o, figures[i].key);
            if (json_is_number(v) && json_number_value(v) >= 0.0 && isfinite(json_number_value(v)))
                *figures[i].into =
                    figures[i].degrees ? radians_of(json_number_value(v), 0) : json_number_value(v);
        }
    } else
        c->warnings &= ~FLUXCAL_WARN_LAG; /* (its numbers are version 3's) */
    keep_what_is_written(c);
    if (fluxcal_calibration_check(c) != FLUXCAL_OK)
        return refuse(r, "unusable calibration: its temperature terms are not numbers");
    return FLUXCAL_OK;
}

/* The text as JSON, or the refusal saying where it breaks. */
static json_t *parse_json(reader *r, const char *text, size_t length)
{
    json_error_t error;
    json_t *root;
    if (length == 0) {
        refuse(r, "empty file (not a calibration)");
        return NULL;
    }
    root = json_loadb(text, length, JSON_REJECT_DUPLICATES, &error);
    if (root != NULL)
        return root;
    if (error.line <= 0)
        refuse(r, "not a calibration file (invalid JSON: %s)", error.text);
    else
        refuse(r, "not a calibration file (invalid JSON at line %d, column %d: %s)", error.line,
               error.column, error.text);
    return NULL;
}

/* The text read into c, its JSON kept in *root for the caller to release
 * (NULL on a refusal, c then initialised). */
static int read_text(const char *text, size_t length, fluxcal_calibration *c, unsigned int version,
                     char *message, size_t message_size, json_t **root)
{
    reader r;
    int rc;
    r.message = message;
    r.size = message != NULL ? message_size : 0;
    if (r.size > 0)
        message[0] = '\0';
    *root = NULL;
    if (c == NULL || (text == NULL && length > 0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    fluxcal_calibration_init(c, version);
    c->fluxcal_version[0] = '\0';
    *root = parse_json(&r, text, length);
    if (*root == NULL)
        return FLUXCAL_ERR_BAD_FILE;
    rc = read_document(&r, *root, c);
    if (rc != FLUXCAL_OK) {
        json_decref(*root);
        *root = NULL;
        fluxcal_calibration_init(c, version);
    }
    return rc;
}

/* Read into a record of the given version: 1 for the programs built
 * against libfluxcal-file 1.0 (FLUXCAL_FILE_1.0), whose records end before
 * version 2's fields, 2 for those built against 1.1 and 1.2, 3 for 1.3,
 * the current one for the rest (FLUXCAL_FILE_1.4). */
static int read_as(unsigned int version, const char *text, size_t length, fluxcal_calibration *c,
                   char *message, size_t message_size)
{
    json_t *root;
    int rc = read_text(text, length, c, version, message, message_size, &root);
    json_decref(root);
    return rc;
}

int fluxcal_calibration_read_outliers(const char *text, size_t length, size_t *indices,
                                      size_t capacity, size_t *count)
{
    fluxcal_calibration c;
    json_t *root, *item;
    size_t i;
    int rc;
    if (count == NULL || (capacity > 0 && indices == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *count = 0;
    rc = read_text(text, length, &c, FLUXCAL_CALIBRATION_VERSION, NULL, 0, &root);
    if (rc != FLUXCAL_OK)
        return rc;
    json_array_foreach(json_object_get(root, "outliers"), i, item)
    {
        if (!json_is_integer(item) || json_integer_value(item) < 0)
            continue;
        if (*count < capacity)
            indices[*count] = (size_t)json_integer_value(item);
        ++*count;
    }
    json_decref(root);
    return FLUXCAL_OK;
}

/* The whole file into memory: a pipe or a FIFO too, which cannot be sized. */
static char *slurp(const char *path, size_t *length, char *why, size_t why_size)
{
    FILE *fp = fopen(path, "rb");
    struct stat st;
    char *data = NULL;
    size_t capacity = 0;
    *length = 0;
    if (fp == NULL) {
        snprintf(why, why_size, "%s", strerror(errno));
        return NULL;
    }
    if (fstat(fileno(fp), &st) == 0 && S_ISDIR(st.st_mode)) {
        snprintf(why, why_size, "is a directory, not a calibration file");
        fclose(fp);
        return NULL;
    }
    for (;;) {
        size_t got;
        if (*length + 65536 > capacity) {
            char *bigger = realloc(data, capacity = 2 * capacity + 65536);
            if (bigger == NULL) {
                snprintf(why, why_size, "out of memory");
                break;
            }
            data = bigger;
        }
        got = fread(data + *length, 1, capacity - *length, fp);
        *length += got;
        if (got == 0) {
            if (ferror(fp))
                snprintf(why, why_size, "%s", strerror(errno));
            else {
                fclose(fp);
                return data;
            }
            break;
        }
    }
    fclose(fp);
    free(data);
    return NULL;
}

static int load_as(unsigned int version, const char *path, fluxcal_calibration *c, char *message,
                   size_t message_size)
{
    char why[FLUXCAL_NOTES_MAX];
    size_t length;
    char *data;
    text_out out;
    int rc;
    if (path == NULL || c == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    data = slurp(path, &length, why, sizeof why);
    rc = data != NULL ? read_as(version, data, length, c, why, sizeof why) : FLUXCAL_ERR_IO;
    free(data);
    if (rc != FLUXCAL_OK && message != NULL && message_size > 0) {
        text_out_init(&out, message, message_size);
        text_out_format(&out, "%s: %s", path, why);
        text_out_finish(&out, NULL);
    }
    if (data == NULL)
        fluxcal_calibration_init(c, version);
    return rc;
}

/* Each under the version node of its record (libfluxcal-file.map). */
FLUXCAL_FILE_API int fluxcal_calibration_read_1_0(const char *text, size_t length,
                                                  fluxcal_calibration *c, char *message,
                                                  size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_load_1_0(const char *path, fluxcal_calibration *c,
                                                  char *message, size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_read_1_1(const char *text, size_t length,
                                                  fluxcal_calibration *c, char *message,
                                                  size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_load_1_1(const char *path, fluxcal_calibration *c,
                                                  char *message, size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_read_1_3(const char *text, size_t length,
                                                  fluxcal_calibration *c, char *message,
                                                  size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_load_1_3(const char *path, fluxcal_calibration *c,
                                                  char *message, size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_read_1_4(const char *text, size_t length,
                                                  fluxcal_calibration *c, char *message,
                                                  size_t message_size);
FLUXCAL_FILE_API int fluxcal_calibration_load_1_4(const char *path, fluxcal_calibration *c,
                                                  char *message, size_t message_size);
__asm__(".symver fluxcal_calibration_read_1_0,fluxcal_calibration_read@FLUXCAL_FILE_1.0");
__asm__(".symver fluxcal_calibration_load_1_0,fluxcal_calibration_load@FLUXCAL_FILE_1.0");
__asm__(".symver fluxcal_calibration_read_1_1,fluxcal_calibration_read@FLUXCAL_FILE_1.1");
__asm__(".symver fluxcal_calibration_load_1_1,fluxcal_calibration_load@FLUXCAL_FILE_1.1");
__asm__(".symver fluxcal_calibration_read_1_3,fluxcal_calibration_read@FLUXCAL_FILE_1.3");
__asm__(".symver fluxcal_calibration_load_1_3,fluxcal_calibration_load@FLUXCAL_FILE_1.3");
__asm__(".symver fluxcal_calibration_read_1_4,fluxcal_calibration_read@@FLUXCAL_FILE_1.4");
__asm__(".symver fluxcal_calibration_load_1_4,fluxcal_calibration_load@@FLUXCAL_FILE_1.4");

int fluxcal_calibration_read_1_0(const char *text, size_t length, fluxcal_calibration *c,
                                 char *message, size_t message_size)
{
    return read_as(1, text, length, c, message, message_size);
}

int fluxcal_calibration_load_1_0(const char *path, fluxcal_calibration *c, char *message,
                                 size_t message_size)
{
    return load_as(1, path, c, message, message_size);
}

int fluxcal_calibration_read_1_1(const char *text, size_t length, fluxcal_calibration *c,
                                 char *message, size_t message_size)
{
    return read_as(2, text, length, c, message, message_size);
}

int fluxcal_calibration_load_1_1(const char *path, fluxcal_calibration *c, char *message,
                                 size_t message_size)
{
    return load_as(2, path, c, message, message_size);
}

int fluxcal_calibration_read_1_3(const char *text, size_t length, fluxcal_calibration *c,
                                 char *message, size_t message_size)
{
    return read_as(3, text, length, c, message, message_size);
}

int fluxcal_calibration_load_1_3(const char *path, fluxcal_calibration *c, char *message,
                                 size_t message_size)
{
    return load_as(3, path, c, message, message_size);
}

int fluxcal_calibration_read_1_4(const char *text, size_t length, fluxcal_calibration *c,
                                 char *message, size_t message_size)
{
    return read_as(FLUXCAL_CALIBRATION_VERSION, text, length, c, message, message_size);
}

int fluxcal_calibration_load_1_4(const char *path, fluxcal_calibration *c, char *message,
                                 size_t message_size)
{
    return load_as(FLUXCAL_CALIBRATION_VERSION, path, c, message, message_size);
}
