/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "calfile.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include <jansson.h>

#include "angles.h"

const char *const calfile_parameter_names[9] = {"bx", "by",    "bz",   "kx",   "ky",
                                                "kz", "alpha", "beta", "gamma"};
static const char *const parameter_units[9] = {"nT", "nT",  "nT",  "1",  "1",
                                               "1",  "deg", "deg", "deg"};

/* Angles are radians in memory and degrees in the file; the other parameters
 * keep their units. */
static int is_angle(int i)
{
    return i >= FLUXCAL_P_ALPHA;
}

const char *calfile_reference_name(int reference)
{
    switch (reference) {
    case FLUXCAL_REFERENCE_CONSTANT:
        return "constant";
    case FLUXCAL_REFERENCE_PER_SAMPLE:
        return "column";
    case CALFILE_REFERENCE_VECTOR:
        return "vector";
    default:
        return "relative";
    }
}

static json_t *triple(const double *v, int angles)
{
    json_t *a = json_array();
    int i;
    for (i = 0; i < 3; i++)
        json_array_append_new(a, json_real(angles ? angle_deg(v[i]) : v[i]));
    return a;
}

/* A vector calibration's "rotation": 3 rows of 3 numbers, a rotation (its
 * rows orthonormal to 1e-9, determinant +1), which apply turns the
 * corrected field back through. */
static int read_rotation(json_t *root, calibration *c, const char *path, char *message, size_t size)
{
    json_t *rot = json_object_get(root, "rotation");
    double det;
    size_t i, j, k;
    for (i = 0; i < 3; i++) {
        json_t *row = json_array_get(rot, i);
        for (j = 0; j < 3; j++) {
            json_t *e = json_array_get(row, j);
            if (!json_is_array(rot) || json_array_size(rot) != 3 || !json_is_array(row) ||
                json_array_size(row) != 3 || !json_is_number(e)) {
                snprintf(message, size,
                         "%s: a vector calibration needs \"rotation\": 3 rows of 3 numbers", path);
                return -1;
            }
            c->rotation[3 * i + j] = json_number_value(e);
        }
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double dot = 0.0;
            for (k = 0; k < 3; k++)
                dot += c->rotation[3 * i + k] * c->rotation[3 * j + k];
            if (!(fabs(dot - (i == j ? 1.0 : 0.0)) <= 1e-9)) {
                snprintf(message, size,
                         "%s: \"rotation\" is not a rotation (its rows are not "
                         "orthonormal)",
                         path);
                return -1;
            }
        }
    det = c->rotation[0] * (c->rotation[4] * c->rotation[8] - c->rotation[5] * c->rotation[7]) -
          c->rotation[1] * (c->rotation[3] * c->rotation[8] - c->rotation[5] * c->rotation[6]) +
          c->rotation[2] * (c->rotation[3] * c->rotation[7] - c->rotation[4] * c->rotation[6]);
    if (!(det > 0.0)) {
        snprintf(message, size, "%s: \"rotation\" is a reflection, not a rotation", path);
        return -1;
    }
    return 0;
}

char *calfile_format(const calibration *c, const char *input, const char *const *warnings,
                     size_t n_warnings)
{
    json_t *root = json_object(), *sd = json_object(), *cov = json_array(), *names, *units;
    char *text = NULL, *with_newline;
    size_t i, j, length;
    if (root == NULL || sd == NULL || cov == NULL)
        goto done;
    json_object_set_new(root, "format", json_string(CALFILE_FORMAT));
    json_object_set_new(root, "version", json_integer(CALFILE_VERSION));
    json_object_set_new(root, "fluxcal_version", json_string(c->fluxcal_version));
    json_object_set_new(root, "method", json_string(c->method));
    if (c->model != NULL) {
        json_t *held = json_array();
        json_object_set_new(root, "model", json_string(c->model));
        for (i = 0; i < 9; i++)
            if (c->held & FLUXCAL_PARAM_BIT(i))
                json_array_append_new(held, json_string(calfile_parameter_names[i]));
        json_object_set_new(root, "held", held);
    }
    json_object_set_new(root, "reference", json_string(calfile_reference_name(c->reference)));
    if (c->reference == FLUXCAL_REFERENCE_CONSTANT) {
        json_object_set_new(root, "field_nT", json_real(c->field_nT));
        if (c->field_model.model != NULL) {
            json_t *m = json_object();
            json_object_set_new(m, "model", json_string(c->field_model.model));
            json_object_set_new(m, "latitude_deg", json_real(c->field_model.latitude_deg));
            json_object_set_new(m, "longitude_deg", json_real(c->field_model.longitude_deg));
            json_object_set_new(m, "altitude_km", json_real(c->field_model.altitude_km));
            json_object_set_new(m, "decimal_year", json_real(c->field_model.decimal_year));
            if (c->field_model.date[0] != '\0') {
                json_object_set_new(m, "date", json_string(c->field_model.date));
                json_object_set_new(m, "date_source", json_string(c->field_model.date_source));
            }
            json_object_set_new(root, "field_model", m);
        }
    } else {
        json_object_set_new(root, "mean_field_nT", json_real(c->field_nT));
        if (c->reference == CALFILE_REFERENCE_VECTOR) {
            json_t *rot = json_array();
            for (i = 0; i < 3; i++)
                json_array_append_new(rot, triple(c->rotation + 3 * i, 0));
            json_object_set_new(root, "rotation", rot);
            json_object_set_new(root, "rotation_deg", triple(c->rotation_rad, 1));
            json_object_set_new(root, "rotation_stddev_deg", triple(c->rotation_stddev_rad, 1));
        }
        if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE && c->reference_log.file != NULL) {
            json_t *log = json_object();
            json_object_set_new(log, "file", json_string(c->reference_log.file));
            json_object_set_new(log, "entries", json_integer((json_int_t)c->reference_log.entries));
            json_object_set_new(log, "offset_s", json_real(c->reference_log.offset_s));
            json_object_set_new(log, "max_gap_s", json_real(c->reference_log.max_gap_s));
            json_object_set_new(log, "dropped", json_integer((json_int_t)c->reference_log.dropped));
            json_object_set_new(root, "reference_log", log);
        }
    }
    json_object_set_new(root, "bias_nT", triple(c->params.bias_nT, 0));
    json_object_set_new(root, "scale", triple(c->params.scale, 0));
    json_object_set_new(root, "nonorthogonality_deg", triple(c->params.nonorth_rad, 1));
    json_object_set_new(sd, "bias_nT", triple(c->stddev, 0));
    json_object_set_new(sd, "scale", triple(c->stddev + 3, 0));
    json_object_set_new(sd, "nonorthogonality_deg", triple(c->stddev + 6, 1));
    json_object_set_new(root, "stddev", sd);
    sd = NULL;
    for (i = 0; i < 9; i++) {
        json_t *row = json_array();
        for (j = 0; j < 9; j++) {
            double v = c->covariance[9 * i + j];
            if (is_angle((int)i))
                v = angle_deg(v);
            if (is_angle((int)j))
                v = angle_deg(v);
            json_array_append_new(row, json_real(v));
        }
        json_array_append_new(cov, row);
    }
    json_object_set_new(root, "covariance", cov);
    cov = NULL;
    names = json_array();
    units = json_array();
    for (i = 0; i < 9; i++) {
        json_array_append_new(names, json_string(calfile_parameter_names[i]));
        json_array_append_new(units, json_string(parameter_units[i]));
    }
    json_object_set_new(root, "covariance_parameters", names);
    json_object_set_new(root, "covariance_units", units);
    if (c->has_thermal) {
        json_t *t = json_object(), *tsd = json_object(), *range = json_array();
        json_object_set_new(t, "t0_C", json_real(c->thermal.t0_C));
        json_array_append_new(range, json_real(c->thermal_range_C[0]));
        json_array_append_new(range, json_real(c->thermal_range_C[1]));
        json_object_set_new(t, "range_C", range);
        json_object_set_new(t, "bias_tempco_nT_per_K", triple(c->thermal.bias_tempco_nT_per_K, 0));
        json_object_set_new(t, "scale_tempco_per_K", triple(c->thermal.scale_tempco_per_K, 0));
        json_object_set_new(tsd, "bias_tempco_nT_per_K", triple(c->bias_tempco_stddev, 0));
        json_object_set_new(tsd, "scale_tempco_per_K", triple(c->scale_tempco_stddev, 0));
        json_object_set_new(t, "stddev", tsd);
        {
            json_t *tc = json_array();
            for (i = 0; i < 15; i++) {
                json_t *row = json_array();
                for (j = 0; j < 15; j++) {
                    double v = c->thermal_covariance[15 * i + j];
                    if (i >= 6 && i < 9)
                        v = angle_deg(v);
                    if (j >= 6 && j < 9)
                        v = angle_deg(v);
                    json_array_append_new(row, json_real(v));
                }
                json_array_append_new(tc, row);
            }
            json_object_set_new(t, "covariance", tc);
        }
        json_object_set_new(root, "temperature", t);
    }
    json_object_set_new(root, "samples", json_integer((json_int_t)c->samples));
    json_object_set_new(root, "raw_rms_nT", json_real(c->raw_rms_nT));
    json_object_set_new(root, "residual_rms_nT", json_real(c->residual_rms_nT));
    json_object_set_new(root, "coverage", json_real(c->coverage));
    if (c->sigma_nT > 0.0)
        json_object_set_new(root, "sigma_nT", json_real(c->sigma_nT));
    if (c->stop != NULL) {
        json_object_set_new(root, "iterations", json_integer(c->iterations));
        json_object_set_new(root, "stop", json_string(c->stop));
    }
    if (c->condition > 0.0)
        json_object_set_new(root, "condition", json_real(c->condition));
    if (c->correlation_widening > 0.0)
        json_object_set_new(root, "correlation_widening", json_real(c->correlation_widening));
    if (c->outlier_limit_nT > 0.0) {
        json_t *list = json_array();
        json_object_set_new(root, "outlier_limit_nT", json_real(c->outlier_limit_nT));
        json_object_set_new(root, "outliers_count", json_integer((json_int_t)c->outliers_count));
        for (i = 0; i < c->outliers_count; i++)
            json_array_append_new(list, json_integer((json_int_t)c->outliers[i]));
        json_object_set_new(root, "outliers", list);
    }
    if (input != NULL)
        json_object_set_new(root, "input", json_string(input));
    if (c->unit_nT > 0.0 && c->unit_nT != 1.0) {
        json_object_set_new(root, "unit", json_string(c->unit));
        json_object_set_new(root, "unit_nT", json_real(c->unit_nT));
    }
    {
        json_t *w = json_array();
        for (i = 0; i < n_warnings; i++)
            json_array_append_new(w, json_string(warnings[i]));
        json_object_set_new(root, "warnings", w);
    }
    text = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
done:
    json_decref(root);
    json_decref(sd);
    json_decref(cov);
    if (text == NULL)
        return NULL;
    length = strlen(text);
    with_newline = realloc(text, length + 2);
    if (with_newline == NULL) {
        free(text);
        return NULL;
    }
    with_newline[length] = '\n';
    with_newline[length + 1] = '\0';
    return with_newline;
}

static int get_triple(json_t *parent, const char *key, double out[3], const char *where,
                      const char *path, char *message, size_t size)
{
    json_t *a = json_object_get(parent, key);
    size_t i;
    if (a == NULL) {
        snprintf(message, size, "%s: incomplete calibration: no \"%s\"%s", path, key, where);
        return -1;
    }
    if (!json_is_array(a) || json_array_size(a) != 3) {
        snprintf(message, size, "%s: \"%s\"%s must be an array of 3 numbers", path, key, where);
        return -1;
    }
    for (i = 0; i < 3; i++) {
        json_t *v = json_array_get(a, i);
        if (!json_is_number(v)) {
            snprintf(message, size, "%s: \"%s\"%s must be an array of 3 numbers", path, key, where);
            return -1;
        }
        out[i] = json_number_value(v);
    }
    return 0;
}

static int get_number(json_t *root, const char *key, double *out, const char *path, char *message,
                      size_t size)
{
    json_t *v = json_object_get(root, key);
    if (v == NULL) {
        snprintf(message, size, "%s: incomplete calibration: no \"%s\"", path, key);
        return -1;
    }
    if (!json_is_number(v)) {
        snprintf(message, size, "%s: \"%s\" must be a number", path, key);
        return -1;
    }
    *out = json_number_value(v);
    return 0;
}

static int get_string(json_t *root, const char *key, const char **out, const char *path,
                      char *message, size_t size)
{
    json_t *v = json_object_get(root, key);
    if (v == NULL) {
        snprintf(message, size, "%s: incomplete calibration: no \"%s\"", path, key);
        return -1;
    }
    if (!json_is_string(v)) {
        snprintf(message, size, "%s: \"%s\" must be a string", path, key);
        return -1;
    }
    *out = json_string_value(v);
    return 0;
}

static int parse(json_t *root, const char *path, calibration *c, char *message, size_t size)
{
    const char *s;
    double v, scale_sd[3], angle_sd[3];
    json_t *version, *sd, *cov, *samples;
    size_t i, j;
    int k;
    if (!json_is_object(root)) {
        snprintf(message, size, "%s: not a calibration file (the JSON is not an object)", path);
        return -1;
    }
    if (get_string(root, "format", &s, path, message, size) < 0)
        return -1;
    if (strcmp(s, CALFILE_FORMAT) != 0) {
        snprintf(message, size, "%s: not a calibration file (\"format\" is \"%.40s\")", path, s);
        return -1;
    }
    version = json_object_get(root, "version");
    if (!json_is_integer(version)) {
        snprintf(message, size, "%s: \"version\" must be an integer", path);
        return -1;
    }
    if (json_integer_value(version) != CALFILE_VERSION) {
        snprintf(message, size,
                 "%s: calibration format version %lld is not supported (this "
                 "fluxcal reads version %d)",
                 path, (long long)json_integer_value(version), CALFILE_VERSION);
        return -1;
    }
    if (get_triple(root, "bias_nT", c->params.bias_nT, "", path, message, size) < 0 ||
        get_triple(root, "scale", c->params.scale, "", path, message, size) < 0 ||
        get_triple(root, "nonorthogonality_deg", c->params.nonorth_rad, "", path, message, size) <
            0)
        return -1;
    for (k = 0; k < 3; k++)
        c->params.nonorth_rad[k] = angle_rad(c->params.nonorth_rad[k]);
    for (k = 0; k < 3; k++)
        if (!(c->params.scale[k] > 0.0)) {
            snprintf(message, size, "%s: singular calibration: scale %c = %g cannot be inverted",
                     path, "xyz"[k], c -> params.scale[k]);
            return -1;
        }
    if (fluxcal_params_check(&c->params) != FLUXCAL_OK) {
        snprintf(message, size, "%s: unusable calibration: non-orthogonality beyond %g deg", path,
                 angle_deg(FLUXCAL_MAX_ANGLE_RAD));
        return -1;
    }
    sd = json_object_get(root, "stddev");
    if (!json_is_object(sd)) {
        snprintf(message, size,
                 sd == NULL ? "%s: incomplete calibration: no \"stddev\""
                            : "%s: \"stddev\" must be an object",
                 path);
        return -1;
    }
    if (get_triple(sd, "bias_nT", c->stddev, " in \"stddev\"", path, message, size) < 0 ||
        get_triple(sd, "scale", scale_sd, " in \"stddev\"", path, message, size) < 0 ||
        get_triple(sd, "nonorthogonality_deg", angle_sd, " in \"stddev\"", path, message, size) < 0)
        return -1;
    for (k = 0; k < 3; k++) {
        c->stddev[3 + k] = scale_sd[k];
        c->stddev[6 + k] = angle_rad(angle_sd[k]);
    }
    cov = json_object_get(root, "covariance");
    if (cov == NULL) {
        snprintf(message, size, "%s: incomplete calibration: no \"covariance\"", path);
        return -1;
    }
    if (!json_is_array(cov) || json_array_size(cov) != 9) {
        snprintf(message, size, "%s: \"covariance\" must be 9 rows of 9 numbers", path);
        return -1;
    }
    for (i = 0; i < 9; i++) {
        json_t *row = json_array_get(cov, i);
        if (!json_is_array(row) || json_array_size(row) != 9) {
            snprintf(message, size, "%s: \"covariance\" must be 9 rows of 9 numbers", path);
            return -1;
        }
        for (j = 0; j < 9; j++) {
            json_t *e = json_array_get(row, j);
            if (!json_is_number(e)) {
                snprintf(message, size, "%s: \"covariance\" must be 9 rows of 9 numbers", path);
                return -1;
            }
            v = json_number_value(e);
            if (is_angle((int)i))
                v = angle_rad(v);
            if (is_angle((int)j))
                v = angle_rad(v);
            c->covariance[9 * i + j] = v;
        }
    }
    if (get_string(root, "reference", &s, path, message, size) < 0)
        return -1;
    if (strcmp(s, "constant") == 0)
        c->reference = FLUXCAL_REFERENCE_CONSTANT;
    else if (strcmp(s, "column") == 0)
        c->reference = FLUXCAL_REFERENCE_PER_SAMPLE;
    else if (strcmp(s, "relative") == 0)
        c->reference = FLUXCAL_REFERENCE_RELATIVE;
    else if (strcmp(s, "vector") == 0)
        c->reference = CALFILE_REFERENCE_VECTOR;
    else {
        snprintf(message, size,
                 "%s: \"reference\" must be \"constant\", \"column\", \"relative\" or "
                 "\"vector\", not \"%.40s\"",
                 path, s);
        return -1;
    }
    if (c->reference == CALFILE_REFERENCE_VECTOR && read_rotation(root, c, path, message, size) < 0)
        return -1;
    c->field_nT = 0.0;
    if (c->reference == FLUXCAL_REFERENCE_CONSTANT) {
        if (get_number(root, "field_nT", &c->field_nT, path, message, size) < 0)
            return -1;
        if (!(c->field_nT > 0.0)) {
            snprintf(message, size, "%s: \"field_nT\" must be positive", path);
            return -1;
        }
        if (json_object_get(root, "field_model") != NULL &&
            !json_is_object(json_object_get(root, "field_model"))) {
            snprintf(message, size, "%s: \"field_model\" must be an object", path);
            return -1;
        }
    } else if (json_is_number(json_object_get(root, "mean_field_nT"))) {
        c->field_nT = json_number_value(json_object_get(root, "mean_field_nT"));
    }
    if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE && json_object_get(root, "reference_log") &&
        !json_is_object(json_object_get(root, "reference_log"))) {
        snprintf(message, size, "%s: \"reference_log\" must be an object", path);
        return -1;
    }
    if (json_object_get(root, "model") != NULL) {
        json_t *held = json_object_get(root, "held"), *name;
        size_t h;
        int ok = json_is_string(json_object_get(root, "model")) && json_is_array(held);
        json_array_foreach(held, h, name)
        {
            int known = 0, p;
            for (p = 0; p < 9 && json_is_string(name); p++)
                known |= strcmp(json_string_value(name), calfile_parameter_names[p]) == 0;
            ok = ok && known;
        }
        if (!ok) {
            snprintf(message, size,
                     "%s: \"model\" must name the model, with \"held\" the parameters it "
                     "held (bx ... gamma)",
                     path);
            return -1;
        }
    }
    if (get_string(root, "method", &s, path, message, size) < 0)
        return -1;
    snprintf(c->method, sizeof c->method, "%s", s);
    samples = json_object_get(root, "samples");
    if (samples == NULL) {
        snprintf(message, size, "%s: incomplete calibration: no \"samples\"", path);
        return -1;
    }
    if (!json_is_integer(samples) || json_integer_value(samples) < 0) {
        snprintf(message, size, "%s: \"samples\" must be a count", path);
        return -1;
    }
    c->samples = (size_t)json_integer_value(samples);
    c->has_thermal = 0;
    if (json_object_get(root, "temperature") != NULL) {
        json_t *t = json_object_get(root, "temperature");
        if (!json_is_object(t) ||
            get_number(t, "t0_C", &c->thermal.t0_C, path, message, size) < 0 ||
            get_triple(t, "bias_tempco_nT_per_K", c->thermal.bias_tempco_nT_per_K,
                       " in \"temperature\"", path, message, size) < 0 ||
            get_triple(t, "scale_tempco_per_K", c->thermal.scale_tempco_per_K,
                       " in \"temperature\"", path, message, size) < 0) {
            if (!json_is_object(t))
                snprintf(message, size, "%s: \"temperature\" must be an object", path);
            return -1;
        }
        c->thermal.at_t0 = c->params;
        c->has_thermal = 1;
    }
    if (get_number(root, "raw_rms_nT", &c->raw_rms_nT, path, message, size) < 0 ||
        get_number(root, "residual_rms_nT", &c->residual_rms_nT, path, message, size) < 0 ||
        get_number(root, "coverage", &c->coverage, path, message, size) < 0 ||
        get_string(root, "fluxcal_version", &s, path, message, size) < 0)
        return -1;
    snprintf(c->fluxcal_version, sizeof c->fluxcal_version, "%s", s);
    c->unit_nT = 1.0;
    snprintf(c->unit, sizeof c->unit, "nT");
    if (json_object_get(root, "unit_nT") != NULL) {
        json_t *unit = json_object_get(root, "unit");
        if (get_number(root, "unit_nT", &c->unit_nT, path, message, size) < 0)
            return -1;
        if (!(c->unit_nT > 0.0) || !(c->unit_nT <= 1e12)) {
            snprintf(message, size, "%s: \"unit_nT\" must be the nT in one unit of the samples",
                     path);
            return -1;
        }
        if (!json_is_string(unit) || strlen(json_string_value(unit)) >= sizeof c->unit) {
            snprintf(message, size, "%s: \"unit\" must name the samples' unit (with unit_nT)",
                     path);
            return -1;
        }
        snprintf(c->unit, sizeof c->unit, "%s", json_string_value(unit));
    }
    return 0;
}

/* The document jansson read (NULL: its error), checked as a calibration. */
static int from_json(json_t *root, const json_error_t *error, const char *path, calibration *c,
                     char *message, size_t size)
{
    if (root == NULL) {
        if (error->line <= 0)
            snprintf(message, size, "%s: %s", path, error->text);
        else
            snprintf(message, size, "%s:%d:%d: not a calibration file (invalid JSON: %s)", path,
                     error->line, error->column, error->text);
        return -1;
    }
    return parse(root, path, c, message, size);
}

int calfile_load(const char *path, calibration *c, char *message, size_t size)
{
    json_error_t error;
    json_t *root;
    int status;
    FILE *fp;
    memset(c, 0, sizeof *c);
    fp = fopen(path, "rb");
    if (fp == NULL) {
        snprintf(message, size, "%s: %s", path, strerror(errno));
        return -1;
    }
    {
        struct stat st;
        int first;
        if (fstat(fileno(fp), &st) == 0 && S_ISDIR(st.st_mode)) {
            snprintf(message, size, "%s: is a directory, not a calibration file", path);
            fclose(fp);
            return -1;
        }
        /* ungetc, not rewind: a pipe or a FIFO cannot go back */
        first = fgetc(fp);
        if (first == EOF) {
            snprintf(message, size, "%s: empty file (not a calibration)", path);
            fclose(fp);
            return -1;
        }
        ungetc(first, fp);
    }
    root = json_loadf(fp, JSON_REJECT_DUPLICATES, &error);
    fclose(fp);
    status = from_json(root, &error, path, c, message, size);
    json_decref(root);
    return status;
}

int calfile_parse_text(const char *text, size_t length, const char *name, calibration *c,
                       char *message, size_t size)
{
    json_error_t error;
    json_t *root;
    int status;
    memset(c, 0, sizeof *c);
    if (length == 0) {
        snprintf(message, size, "%s: empty file (not a calibration)", name);
        return -1;
    }
    root = json_loadb(text, length, JSON_REJECT_DUPLICATES, &error);
    status = from_json(root, &error, name, c, message, size);
    json_decref(root);
    return status;
}
