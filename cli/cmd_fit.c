/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fit: a sample file to a calibration. Read the readings (and a reference
 * log), make one fluxcal_calibrate() call, write what libfluxcal-file
 * makes of the record (the calibration file, the warnings, a refusal's
 * words), and print a summary for people or the file for programs, with an
 * SVG report when asked. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#include "angles.h"
#include "cli.h"
#include "field.h"
#include "numtext.h"
#include "outfile.h"
#include "report.h"
#include "rows.h"
#include "samples.h"

/* The command line, checked. */
typedef struct fit_args {
    const char *input, *output, *report, *reference_path, *attitude_path, *against_readings;
    int json, force, method, model, threads, keep_outliers;
    double sigma, field_sigma, reference_offset, reference_max_gap, field_ned[3], lag, max_lag;
    int have_sigma, have_field, have_field_sigma, have_offset, have_gap, have_field_ned;
    int estimate_lag, have_lag, have_max_lag, sensor, gyro;
    double attitude_offset, attitude_max_gap, against_offset, against_max_gap;
    int have_attitude_offset, have_attitude_gap, have_against_offset, have_against_gap;
    const char *against_path;
    field_choice field;
    sample_format format;
    const char *unit_name;
} fit_args;

/* What the fit reads and makes. */
typedef struct fit_job {
    fit_args a;
    sample_rows_options rows;
    sample_set set, log, attitude_log, other;
    fluxcal_calibrate_options options;
    fluxcal_calibrate_result result;
    size_t *outliers;            /* the record lists them here */
    fluxcal_calibration against; /* --against: the other sensor's */
    int has_truth, has_thermal_truth;
    double truth[9]; /* the simulator's, x order, angles in rad */
    double truth_t0_C, truth_bias_tempco[3], truth_scale_tempco[3]; /* its temperature terms */
} fit_job;

/* ---- The command line ---- */

static int parse_model(const cli_command *self, const char *name, int is_ekf, int *model)
{
    *model = FLUXCAL_MODEL_FULL;
    if (name == NULL)
        return CLI_OK;
    for (*model = 0; fluxcal_model_name(*model) != NULL; ++*model)
        if (strcmp(name, fluxcal_model_name(*model)) == 0)
            break;
    if (fluxcal_model_name(*model) == NULL)
        return cli_usage_error(self,
                               "--model is full, diagonal, offsets, planar-x, planar-y, planar-z "
                               "or auto, not '%s'",
                               name);
    if (is_ekf && *model != FLUXCAL_MODEL_FULL && *model != FLUXCAL_MODEL_AUTO)
        return cli_usage_error(self, "--method ekf fits the full model only, not --model %s", name);
    return CLI_OK;
}

/* The numbers and the choices that go together; CLI_OK or CLI_USAGE. */
static int check_choices(const cli_command *self, fit_args *a)
{
    if ((a->have_offset || a->have_gap) && a->reference_path == NULL)
        return cli_usage_error(self, "--reference-offset and --reference-max-gap apply to "
                                     "--reference FILE: give it");
    if (a->have_gap && !(a->reference_max_gap > 0.0))
        return cli_usage_error(self, "--reference-max-gap must be a time in seconds (> 0)");
    if ((a->have_attitude_offset || a->have_attitude_gap) && a->attitude_path == NULL)
        return cli_usage_error(self, "--attitude-offset and --attitude-max-gap apply to "
                                     "--attitude FILE: give it");
    if (a->have_attitude_gap && !(a->attitude_max_gap > 0.0))
        return cli_usage_error(self, "--attitude-max-gap must be a time in seconds (> 0)");
    if ((a->have_against_offset || a->have_against_gap) && a->against_readings == NULL)
        return cli_usage_error(self, "--against-offset and --against-max-gap apply to "
                                     "--against-readings FILE: give it");
    if (a->have_against_gap && !(a->against_max_gap > 0.0))
        return cli_usage_error(self, "--against-max-gap must be a time in seconds (> 0)");
    if (a->have_field_sigma && !a->have_field && !a->have_field_ned)
        return cli_usage_error(self, "--field-sigma is the uncertainty of --field: give --field");
    if (a->have_field_ned && a->have_field)
        return cli_usage_error(self, "--field and --field-ned each give the field: give one");
    if (a->have_field_sigma && !(a->field_sigma >= 0.0 && a->field_sigma < 1e9))
        return cli_usage_error(self, "--field-sigma must be a field 1-sigma in nT (>= 0)");
    if (a->have_sigma && !(a->sigma > 0.0 && a->sigma < 1e9))
        return cli_usage_error(self, "--sigma must be a noise level in nT (> 0)");
    if (a->output != NULL && a->report != NULL && outfile_same_target(a->output, a->report))
        return cli_usage_error(self, "--output and --report name the same file");
    if ((a->output != NULL && strcmp(a->output, "-") == 0) ||
        (a->report != NULL && strcmp(a->report, "-") == 0))
        return cli_usage_error(self, "--output and --report write files (use --json for "
                                     "standard output)");
    return CLI_OK;
}

static int parse_args(const cli_command *self, const cli_args *args, fit_args *a)
{
    const char *method = cli_get(self, args, "--method"), *field = cli_get(self, args, "--field");
    char message[768];
    memset(a, 0, sizeof *a);
    a->output = cli_get(self, args, "--output");
    a->report = cli_get(self, args, "--report");
    a->reference_path = cli_get(self, args, "--reference");
    a->attitude_path = cli_get(self, args, "--attitude");
    a->attitude_max_gap = 1.0;
    a->against_readings = cli_get(self, args, "--against-readings");
    a->against_max_gap = 1.0;
    a->json = cli_get(self, args, "--json") != NULL;
    a->force = cli_get(self, args, "--force") != NULL;
    a->keep_outliers = cli_get(self, args, "--keep-outliers") != NULL;
    a->input = args->n_positional > 0 ? args->positional[0] : "-";
    a->reference_max_gap = 5.0;
    if (cli_get(self, args, "--field-ned") != NULL) {
        const char *text = cli_get(self, args, "--field-ned");
        size_t i, at = 0;
        for (i = 0; i < 3; i++) {
            size_t len = strcspn(text + at, ",");
            if (num_parse(text + at, len, &a->field_ned[i]) != NUM_OK ||
                !(fabs(a->field_ned[i]) <= 1e9) || (i < 2 && text[at + len] != ',') ||
                (i == 2 && text[at + len] != '\0'))
                return cli_usage_error(self,
                                       "--field-ned is the field in NED, N,E,D in nT, not "
                                       "'%s'",
                                       text);
            at += len + 1;
        }
        a->have_field_ned = 1;
    }
    if ((a->have_sigma = cli_get_number(self, args, "--sigma", &a->sigma)) < 0 ||
        (a->have_field_sigma = cli_get_number(self, args, "--field-sigma", &a->field_sigma)) < 0 ||
        (a->have_offset = cli_get_number(self, args, "--reference-offset", &a->reference_offset)) <
            0 ||
        (a->have_gap = cli_get_number(self, args, "--reference-max-gap", &a->reference_max_gap)) <
            0 ||
        cli_sample_format(self, args, &a->format, &a->unit_name) < 0 ||
        (a->have_lag = cli_get_number(self, args, "--lag", &a->lag)) < 0 ||
        (a->have_attitude_offset =
             cli_get_number(self, args, "--attitude-offset", &a->attitude_offset)) < 0 ||
        (a->have_attitude_gap =
             cli_get_number(self, args, "--attitude-max-gap", &a->attitude_max_gap)) < 0 ||
        (a->have_against_offset =
             cli_get_number(self, args, "--against-offset", &a->against_offset)) < 0 ||
        (a->have_against_gap =
             cli_get_number(self, args, "--against-max-gap", &a->against_max_gap)) < 0 ||
        (a->have_max_lag = cli_get_number(self, args, "--max-lag", &a->max_lag)) < 0 ||
        (a->threads = cli_threads(self, args)) < 0)
        return CLI_USAGE;
    a->estimate_lag = cli_get(self, args, "--estimate-lag") != NULL;
    a->gyro = cli_get(self, args, "--gyro") != NULL;
    a->against_path = cli_get(self, args, "--against");
    a->sensor = 1;
    if (cli_get(self, args, "--sensor") != NULL) {
        const char *which = cli_get(self, args, "--sensor");
        if (strcmp(which, "1") != 0 && strcmp(which, "2") != 0 && strcmp(which, "3") != 0)
            return cli_usage_error(self,
                                   "--sensor is 1 (bx, by, bz), 2 (bx2, by2, bz2) or 3 (bx3, "
                                   "by3, bz3), not '%s'",
                                   which);
        a->sensor = which[0] - '0';
    }
    a->have_field = field != NULL;
    if (a->have_field && field_parse(field, &a->field, message, sizeof message) < 0)
        return cli_usage_error(self, "%s", message);
    if (method != NULL && strcmp(method, "batch") != 0 && strcmp(method, "ekf") != 0)
        return cli_usage_error(self, "--method is batch or ekf, not '%s'", method);
    a->method =
        method != NULL && strcmp(method, "ekf") == 0 ? FLUXCAL_METHOD_EKF : FLUXCAL_METHOD_BATCH;
    if (parse_model(self, cli_get(self, args, "--model"), a->method == FLUXCAL_METHOD_EKF,
                    &a->model) != CLI_OK)
        return CLI_USAGE;
    return check_choices(self, a);
}

/* ---- Reading ---- */

static int parse_triple(const char *text, double out[3])
{
    const char *p = text;
    int k;
    for (k = 0; k < 3; k++) {
        const char *end;
        while (*p == ' ')
            p++;
        end = p;
        while (*end != ' ' && *end != '\0')
            end++;
        if (num_parse(p, (size_t)(end - p), &out[k]) != NUM_OK)
            return -1;
        p = end;
    }
    return 0;
}

/* A simulated chamber run's temperature terms (sim:temperature=...). */
static void read_thermal_truth(fit_job *job)
{
    const char *range = sample_set_meta(&job->set, "sim.temperature_low_high_t0_C");
    const char *b = sample_set_meta(&job->set, "sim.true_bias_tempco_nT_per_K");
    const char *s = sample_set_meta(&job->set, "sim.true_scale_tempco_per_K");
    double low_high_t0[3];
    if (range == NULL || b == NULL || s == NULL || parse_triple(range, low_high_t0) < 0 ||
        parse_triple(b, job->truth_bias_tempco) < 0 || parse_triple(s, job->truth_scale_tempco) < 0)
        return;
    job->truth_t0_C = low_high_t0[2];
    job->has_thermal_truth = 1;
}

/* The simulator's parameters at the fit's T0, where the estimate is: 0 when
 * they are not a sensor there. */
static int truth_at(const fit_job *job, double t0_C, double x[9])
{
    fluxcal_thermal_params t;
    fluxcal_params at;
    fluxcal_params_from_vector(&t.at_t0, job->truth);
    t.t0_C = job->truth_t0_C;
    memcpy(t.bias_tempco_nT_per_K, job->truth_bias_tempco, sizeof t.bias_tempco_nT_per_K);
    memcpy(t.scale_tempco_per_K, job->truth_scale_tempco, sizeof t.scale_tempco_per_K);
    if (fluxcal_thermal_at(&t, t0_C, &at) != FLUXCAL_OK)
        return 0;
    fluxcal_params_to_vector(&at, x);
    return 1;
}

/* The simulator writes its true parameters; the summary shows them beside
 * the estimate. A corrected file still carries the raw file's truth, which
 * no longer describes it. */
static void read_truth(fit_job *job)
{
    const char *b = sample_set_meta(&job->set, "sim.true_bias_nT");
    const char *s = sample_set_meta(&job->set, "sim.true_scale");
    const char *a = sample_set_meta(&job->set, "sim.true_nonorthogonality_deg");
    int k;
    /* (the simulator's truth is its one sensor's, not a second one's) */
    if (job->a.sensor == 2 || sample_set_meta(&job->set, "fluxcal_applied") != NULL || b == NULL ||
        s == NULL || a == NULL || parse_triple(b, job->truth) < 0 ||
        parse_triple(s, job->truth + 3) < 0 || parse_triple(a, job->truth + 6) < 0)
        return;
    for (k = 6; k < 9; k++)
        job->truth[k] = angle_rad(job->truth[k]);
    job->has_truth = 1;
    read_thermal_truth(job);
}

/* A sample file or a log into set; CLI_OK, or CLI_FAILURE after saying why. */
static int read_set(fit_job *job, const char *path, const sample_format *format, sample_set *set,
                    int say_layout)
{
    char message[768], layout[200];
    FILE *fp = cli_open_input(path);
    int rc;
    if (fp == NULL)
        return CLI_FAILURE;
    rc = sample_set_read(set, fp, path, format, &job->rows, layout, sizeof layout, message,
                         sizeof message);
    if (rc == 0)
        sample_describe_flags(set->iaga ? 0u : set->flags, layout, sizeof layout);
    cli_close_input(fp);
    if (rc < 0 && cli_stop_signal)
        cli_error("interrupted (%s) while reading %s; nothing written",
                  cli_signal_name(cli_stop_signal), sample_display_name(path));
    else if (rc < 0)
        cli_error("%s", message);
    else if (say_layout)
        cli_note_layout(sample_display_name(path), layout);
    if (rc == 0 && set->missing > 0) {
        sample_say_missing(sample_display_name(path), set->missing, message, sizeof message);
        cli_warning("%s", message);
    }
    if (rc == 0 && set->cut_line > 0) {
        sample_say_cut(sample_display_name(path), set->cut_line, set->cut_text, message,
                       sizeof message);
        cli_warning("%s", message);
    }
    return rc < 0 ? CLI_FAILURE : CLI_OK;
}

/* A set's roll, pitch, yaw (degrees) as quaternions, in place; what names
 * its rows ("sample", "entry") in the refusal. CLI_OK, or after saying why. */
static int quaternions_in_place(sample_set *set, const char *path, const char *what)
{
    size_t k;
    if (set->has_attitude != 3)
        return CLI_OK;
    for (k = 0; k < set->count; k++) {
        double q[4];
        if (fluxcal_quaternions_from_euler_deg(1, set->attitude + 4 * k, q) != FLUXCAL_OK) {
            cli_error("%s: %s %zu: roll, pitch, yaw are not an attitude", sample_display_name(path),
                      what, k + 1);
            return CLI_FAILURE;
        }
        memcpy(set->attitude + 4 * k, q, sizeof q);
    }
    return CLI_OK;
}

/* Whether more than one of the files read is standard input. */
static int stdin_twice(const fit_args *a)
{
    const char *paths[4] = {a->input, a->reference_path, a->attitude_path, a->against_readings};
    int i, taken = 0;
    for (i = 0; i < 4; i++)
        taken += paths[i] != NULL && strcmp(paths[i], "-") == 0;
    return taken > 1;
}

/* fit --reference: the log, which the core interpolates to every reading's
 * time. CLI_OK, or an exit status after saying why. */
static int read_log(const cli_command *self, fit_job *job)
{
    const fit_args *a = &job->a;
    sample_format format;
    if (!job->set.has_t)
        return cli_usage_error(self,
                               "%s has no t column: --reference interpolates the log to each "
                               "sample's time",
                               sample_display_name(a->input));
    if (job->set.has_ref)
        return cli_usage_error(self,
                               "%s has a ref column of its own; --reference would replace it: "
                               "give one of the two",
                               sample_display_name(a->input));
    if (strcmp(a->reference_path, "-") == 0 && strcmp(a->input, "-") == 0)
        return cli_usage_error(self, "the samples and --reference cannot both be standard input");
    sample_format_init(&format);
    format.reference_log = 1;
    if (read_set(job, a->reference_path, &format, &job->log, 0) != CLI_OK)
        return CLI_FAILURE;
    if (job->log.count < 2) {
        cli_error("%s: one entry: a reference log needs two at least to interpolate between",
                  sample_display_name(a->reference_path));
        return CLI_FAILURE;
    }
    return CLI_OK;
}

/* --attitude: the vehicle's attitude log, its Euler angles as quaternions.
 * CLI_OK, or after saying why. */
static int read_attitude_log(const cli_command *self, fit_job *job)
{
    const fit_args *a = &job->a;
    sample_format format;
    if (!job->set.has_t)
        return cli_usage_error(self,
                               "%s has no t column: --attitude joins the log to each sample "
                               "by its time",
                               sample_display_name(a->input));
    if (job->set.has_attitude)
        return cli_usage_error(self,
                               "%s has an attitude of its own; --attitude would replace it: "
                               "give one of the two",
                               sample_display_name(a->input));
    if (stdin_twice(a))
        return cli_usage_error(self, "only one of the files can be standard input");
    sample_format_init(&format);
    format.attitude_log = 1;
    if (read_set(job, a->attitude_path, &format, &job->attitude_log, 0) != CLI_OK)
        return CLI_FAILURE;
    if (job->attitude_log.count < 2) {
        cli_error("%s: one entry: an attitude log needs two at least to interpolate between",
                  sample_display_name(a->attitude_path));
        return CLI_FAILURE;
    }
    return quaternions_in_place(&job->attitude_log, a->attitude_path, "entry");
}

/* --against-readings: the other magnetometer's recording, a sample file
 * with its times. CLI_OK, or after saying why. */
static int read_other(const cli_command *self, fit_job *job)
{
    const fit_args *a = &job->a;
    if (!job->set.has_t)
        return cli_usage_error(self,
                               "%s has no t column: --against-readings joins the other's "
                               "readings to each sample by its time",
                               sample_display_name(a->input));
    if (stdin_twice(a))
        return cli_usage_error(self, "only one of the files can be standard input");
    if (read_set(job, a->against_readings, &a->format, &job->other, 0) != CLI_OK)
        return CLI_FAILURE;
    if (!job->other.has_t) {
        cli_error("%s has no t column: the other's readings are joined by their times",
                  sample_display_name(a->against_readings));
        return CLI_FAILURE;
    }
    return CLI_OK;
}

/* A vector reference takes none of the scalar ones. */
static int check_vector_file(const cli_command *self, const fit_job *job)
{
    const fit_args *a = &job->a;
    if (job->set.has_ref_vector && job->set.has_attitude)
        return cli_usage_error(self,
                               "%s has both a vector reference (ref_x, ref_y, ref_z) and an "
                               "attitude: give one",
                               sample_display_name(a->input));
    if (job->set.has_attitude &&
        (a->method == FLUXCAL_METHOD_EKF || a->model != FLUXCAL_MODEL_FULL ||
         a->reference_path != NULL || job->set.has_ref))
        return cli_usage_error(self,
                               "%s has an attitude: the fit is the attitude-aided vector "
                               "calibration, which takes none of --method ekf, --model, "
                               "--reference or a ref column",
                               sample_display_name(a->input));
    if (!job->set.has_ref_vector)
        return CLI_OK;
    if (a->have_field || a->reference_path != NULL || a->method == FLUXCAL_METHOD_EKF ||
        a->model != FLUXCAL_MODEL_FULL)
        return cli_usage_error(self,
                               "%s has a vector reference (ref_x, ref_y, ref_z): the fit is the "
                               "vector calibration, which takes none of --field, --reference, "
                               "--method ekf, --model",
                               sample_display_name(a->input));
    return CLI_OK;
}

/* ---- The one call ---- */

/* With an attitude, the field's vector in NED: from the file, --field-ned
 * or the model. CLI_OK, or CLI_FAILURE after saying why. */
static int field_ned_options(fit_job *job)
{
    const fit_args *a = &job->a;
    if (!job->set.has_field_ned && !a->have_field_ned && !(a->have_field && a->field.from_model)) {
        cli_error("%s has an attitude: the fit needs the field's vector in NED, from "
                  "--field-ned N,E,D, --field igrf:LAT,LON,ALT_KM[,DATE] or the columns "
                  "field_n, field_e, field_d",
                  a->attitude_path != NULL ? sample_display_name(a->attitude_path)
                                           : sample_display_name(a->input));
        return CLI_FAILURE;
    }
    if (a->have_field && !a->field.from_model)
        job->options.field_nT = 0.0; /* the vector's length stands for it */
    return CLI_OK;
}

/* An attitude's options: the quaternions (Euler angles become them, in
 * place), and the field's vector in NED from the file, --field-ned, or the
 * model. CLI_OK, or CLI_FAILURE after saying why. */
static int attitude_options(fit_job *job)
{
    fluxcal_calibrate_options *o = &job->options;
    const fit_args *a = &job->a;
    if (quaternions_in_place(&job->set, a->input, "sample") != CLI_OK)
        return CLI_FAILURE;
    o->attitude_q = job->set.attitude;
    /* the readings' times, for a lag (asked for, or only looked for) */
    o->times_s = job->set.has_t ? job->set.t : NULL;
    return field_ned_options(job);
}

/* The options for the core from the command line and the file. */
static int set_options(fit_job *job)
{
    fluxcal_calibrate_options *o = &job->options;
    const fit_args *a = &job->a;
    char message[768], taken[32];
    time_t now;
    fluxcal_calibrate_options_init(o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o->method = a->method;
    o->model = a->model;
    o->noise_nT = a->have_sigma ? a->sigma : 0.0;
    o->keep_outliers = a->keep_outliers;
    if (a->have_field_sigma)
        o->field_sigma_nT = a->field_sigma;
    if (a->have_field && !a->field.from_model)
        o->field_nT = a->field.nT;
    if (a->have_field && a->field.from_model) {
        job->a.field.model.source = FLUXCAL_FIELD_IGRF;
        if (cli_now(&now) < 0) {
            cli_error("SOURCE_DATE_EPOCH must be whole seconds from 1970 to 9999, not '%.40s'",
                      getenv("SOURCE_DATE_EPOCH"));
            return CLI_FAILURE;
        }
        if (field_resolve(&job->a.field, sample_set_acquired(&job->set, taken, sizeof taken), now,
                          message, sizeof message) < 0) {
            cli_error("%s: %s", sample_display_name(a->input), message);
            return CLI_FAILURE;
        }
        o->field_model = job->a.field.model;
    }
    /* (without an attitude the library refuses these, in words) */
    o->estimate_lag = a->estimate_lag;
    if (a->have_lag)
        o->lag_s = a->lag;
    if (a->have_max_lag)
        o->max_lag_s = a->max_lag;
    if (job->set.has_field_ned)
        o->field_ned_per_reading_nT = job->set.field_ned;
    else if (a->have_field_ned)
        memcpy(o->field_ned_nT, a->field_ned, sizeof o->field_ned_nT);
    /* --gyro and --against are the reference chosen: an attitude beside them is not one */
    if (job->set.has_attitude && !a->gyro && a->against_path == NULL &&
        attitude_options(job) != CLI_OK)
        return CLI_FAILURE;
    o->temperature_C = job->set.has_temp ? job->set.temp : NULL;
    o->accel = job->set.has_accel ? job->set.accel : NULL;
    if (a->gyro) {
        if (!job->set.has_gyro) {
            cli_error("%s: --gyro needs the gyro's rates in columns gx, gy, gz (rad/s)",
                      sample_display_name(a->input));
            return CLI_FAILURE;
        }
        /* (without times the library refuses, in words) */
        o->gyro_rad_s = job->set.gyro;
        o->times_s = job->set.has_t ? job->set.t : NULL;
    }
    if (a->attitude_path != NULL) {
        o->attitude_log_count = job->attitude_log.count;
        o->attitude_log_t_s = job->attitude_log.t;
        o->attitude_log_q = job->attitude_log.attitude;
        o->attitude_log_offset_s = a->attitude_offset;
        o->attitude_log_max_gap_s = a->attitude_max_gap;
        o->attitude_log_name = sample_display_name(a->attitude_path);
        o->times_s = job->set.t;
        if (field_ned_options(job) != CLI_OK)
            return CLI_FAILURE;
    }
    if (a->against_path != NULL) {
        o->against = &job->against;
        o->against_raw_nT = a->against_readings == NULL ? job->set.raw2 : NULL;
    }
    if (a->against_readings != NULL) {
        o->times_s = job->set.t;
        o->against_log_count = job->other.count;
        o->against_log_t_s = job->other.t;
        o->against_log_raw_nT = job->other.raw;
        o->against_log_offset_s = a->against_offset;
        o->against_log_max_gap_s = a->against_max_gap;
        o->against_log_name = sample_display_name(a->against_readings);
    }
    o->over_range = job->set.has_over ? job->set.over : NULL;
    o->reference_vectors_nT = job->set.has_ref_vector ? job->set.ref_vector : NULL;
    if (a->reference_path != NULL) {
        o->times_s = job->set.t;
        o->log_count = job->log.count;
        o->log_t_s = job->log.t;
        o->log_nT = job->log.ref;
        o->log_offset_s = a->reference_offset;
        o->log_max_gap_s = a->reference_max_gap;
        o->reference_log_name = sample_display_name(a->reference_path);
    }
    o->input_name = sample_display_name(a->input);
    /* a unit the header's names gave is the file's own word for it */
    o->unit_name = a->unit_name != NULL ? a->unit_name : job->set.unit_name;
    o->unit_nT = job->set.unit_name != NULL ? job->set.unit_nT : a->format.unit_nT;
    job->outliers = malloc((job->set.count > 0 ? job->set.count : 1) * sizeof *job->outliers);
    if (job->outliers == NULL) {
        cli_error("out of memory");
        return CLI_FAILURE;
    }
    o->outlier_indices = job->outliers;
    o->outlier_capacity = job->set.count;
    return CLI_OK;
}

static void print_models(FILE *out, const fluxcal_calibration *c);

/* fluxcal_calibrate(), and on a refusal the library's words for it.
 * CLI_OK, or an exit status after saying why. */
static int calibrate(const cli_command *self, fit_job *job)
{
    size_t size = fluxcal_calibrate_workspace_size_for(&job->options, job->set.count), needed;
    void *workspace = size < SIZE_MAX ? malloc(size) : NULL;
    char words[4096];
    int rc;
    if (workspace == NULL) {
        cli_error("out of memory");
        return CLI_FAILURE;
    }
    fluxcal_calibrate_result_init(&job->result, FLUXCAL_CALIBRATE_RESULT_VERSION);
    rc = fluxcal_calibrate(&job->options, job->set.count, job->set.raw,
                           job->set.has_ref ? job->set.ref : NULL, workspace, size, &job->result);
    free(workspace);
    if (job->a.field.from_model && job->result.calibration.field_nT > 0.0 && !job->set.has_ref) {
        char described[200];
        field_describe(&job->options.field_model, described, sizeof described);
        cli_note("%s: |B| = %.1f nT from %s", sample_display_name(job->a.input),
                 job->result.calibration.field_nT, described);
    }
    if (rc == FLUXCAL_OK)
        return CLI_OK;
    if (rc == FLUXCAL_ERR_NO_FIELD)
        return cli_usage_error(self, "--method ekf needs the field: give --field NT or a file "
                                     "with a ref column");
    /* options the CLI's own checks let through are the library's to word */
    fluxcal_calibrate_options_words(&job->options, job->set.has_ref, words, sizeof words, &needed);
    if (words[0] == '\0')
        fluxcal_calibrate_refusal(&job->result, rc, words, sizeof words, &needed);
    cli_error("%s: %s; no calibration written", sample_display_name(job->a.input), words);
    print_models(stderr, &job->result.calibration);
    return CLI_FAILURE;
}

/* ---- What it made ---- */

/* The calibration file's text (malloc'd), NULL after saying why. */
static char *calibration_text(const fluxcal_calibration *c)
{
    size_t needed = 0;
    char *text;
    int rc = fluxcal_calibration_write(c, NULL, 0, &needed);
    if (rc != FLUXCAL_ERR_BUFFER_TOO_SMALL || (text = malloc(needed)) == NULL ||
        fluxcal_calibration_write(c, text, needed, &needed) != FLUXCAL_OK) {
        cli_error("the calibration cannot be written: %s", fluxcal_strerror(rc));
        return NULL;
    }
    return text;
}

/* How |B| was known, for the summary and the report. */
static void describe_reference(const fit_job *job, char *text, size_t size)
{
    const fluxcal_calibration *c = &job->result.calibration;
    const fluxcal_reference_log *log = &c->reference_log;
    char described[200];
    if (c->reference == FLUXCAL_REFERENCE_CONSTANT && c->field_model.source == FLUXCAL_FIELD_IGRF) {
        field_describe(&c->field_model, described, sizeof described);
        snprintf(text, size, "constant |B| = %.1f nT +- %g (%s)", c->field_nT, c->field_sigma_nT,
                 described);
    } else if (c->reference == FLUXCAL_REFERENCE_CONSTANT && c->field_sigma_nT > 0.0)
        snprintf(text, size, "constant |B| = %g nT +- %g (--field)", c->field_nT,
                 c->field_sigma_nT);
    else if (c->reference == FLUXCAL_REFERENCE_CONSTANT)
        snprintf(text, size, "constant |B| = %g nT (--field)", c->field_nT);
    else if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE && log->used)
        snprintf(text, size,
                 "the reference log %s, interpolated (%zu entries, %+g s offset, gaps above %g s "
                 "left out), mean %.6g nT",
                 log->file, log->entries, log->offset_s, log->max_gap_s, c->field_nT);
    else if (c->reference == FLUXCAL_REFERENCE_PER_SAMPLE)
        snprintf(text, size, "the file's ref column (mean %.6g nT)", c->field_nT);
    else if (c->reference == FLUXCAL_REFERENCE_ATTITUDE &&
             c->field_model.source == FLUXCAL_FIELD_IGRF) {
        field_describe(&c->field_model, described, sizeof described);
        snprintf(text, size,
                 "the attitude and the field's vector in NED, |B| = %.1f nT +- %g per component "
                 "(%s); the corrected field is given in the body frame",
                 c->field_nT, c->field_sigma_nT, described);
    } else if (c->reference == FLUXCAL_REFERENCE_ATTITUDE && c->field_sigma_nT > 0.0)
        snprintf(text, size,
                 "the attitude and the field's vector in NED, |B| = %.6g nT +- %g per component; "
                 "the corrected field is given in the body frame",
                 c->field_nT, c->field_sigma_nT);
    else if (c->reference == FLUXCAL_REFERENCE_ATTITUDE)
        snprintf(text, size,
                 "the attitude and the field's vector in NED (taken as exact), |B| = %.6g nT; the "
                 "corrected field is given in the body frame",
                 c->field_nT);
    else if (c->reference == FLUXCAL_REFERENCE_VECTOR)
        snprintf(text, size,
                 "the vector reference ref_x, ref_y, ref_z (mean |B| %.6g nT); the corrected "
                 "field is given in its frame",
                 c->field_nT);
    else if (c->reference == FLUXCAL_REFERENCE_SENSOR)
        snprintf(text, size,
                 "the other magnetometer's corrected field (%s, mean |B| %.6g nT); the "
                 "corrected field is given in its frame",
                 job->a.against_path, c->field_nT);
    else
        snprintf(text, size, "relative: the mean radius, %.6g nT", c->field_nT);
}

/* The readings the report draws (those fitted) with |B| and the flags of
 * those set aside, and their moduli before and after correction. */
typedef struct drawn {
    size_t n;
    double *raw, *corrected, *temperature, *before, *after, *reference;
    unsigned char *outlier;
} drawn;

static void drawn_free(drawn *d)
{
    free(d->raw);
    free(d->corrected);
    free(d->temperature);
    free(d->before);
    free(d->after);
    free(d->reference);
    free(d->outlier);
}

static double modulus(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* With a log, the readings within it and |B| there: the same public rule
 * the core applied (reference.h), for the drawing. */
static int drawn_readings(const fit_job *job, drawn *d, size_t *index)
{
    const fluxcal_calibrate_options *o = &job->options;
    size_t n = job->set.count, k;
    d->n = n;
    if (o->log_count > 0)
        return fluxcal_reference_at(o->log_count, o->log_t_s, o->log_nT, o->log_offset_s,
                                    o->log_max_gap_s, n, o->times_s, job->set.raw, d->raw,
                                    d->reference, index, &d->n) == FLUXCAL_OK
                   ? 0
                   : -1;
    memcpy(d->raw, job->set.raw, 3 * n * sizeof *d->raw);
    for (k = 0; k < n; k++) {
        index[k] = k;
        d->reference[k] = job->set.has_ref_vector ? modulus(job->set.ref_vector + 3 * k)
                          : job->set.has_ref      ? job->set.ref[k]
                                                  : job->result.calibration.field_nT;
    }
    return 0;
}

static int draw_readings(const fit_job *job, drawn *d)
{
    const fluxcal_calibration *c = &job->result.calibration;
    size_t n = job->set.count ? job->set.count : 1, k, i, *index = malloc(n * sizeof *index);
    unsigned char *set_aside = calloc(n, 1);
    int rc = -1;
    memset(d, 0, sizeof *d);
    d->raw = malloc(3 * n * sizeof *d->raw);
    d->corrected = malloc(3 * n * sizeof *d->corrected);
    d->temperature = malloc(n * sizeof *d->temperature);
    d->before = malloc(n * sizeof *d->before);
    d->after = malloc(n * sizeof *d->after);
    d->reference = malloc(n * sizeof *d->reference);
    d->outlier = calloc(n, 1);
    if (index != NULL && set_aside != NULL && d->raw && d->corrected && d->temperature &&
        d->before && d->after && d->reference && d->outlier && drawn_readings(job, d, index) == 0) {
        for (i = 0; c->outliers != NULL && i < c->outliers_count; i++)
            set_aside[c->outliers[i]] = 1;
        for (k = 0; k < d->n; k++) {
            d->outlier[k] = set_aside[index[k]];
            d->temperature[k] = job->set.has_temp ? job->set.temp[index[k]] : 0.0;
        }
        rc = fluxcal_calibration_correct_n(
                 c, d->n, d->raw, fluxcal_calibration_needs_temperature(c) ? d->temperature : NULL,
                 d->corrected) == FLUXCAL_OK
                 ? 0
                 : -1;
        for (k = 0; rc == 0 && k < d->n; k++) {
            d->before[k] = modulus(d->raw + 3 * k);
            d->after[k] = modulus(d->corrected + 3 * k);
        }
    }
    free(index);
    free(set_aside);
    return rc;
}

static int write_report(FILE *out, const fit_job *job, const char *reference_text)
{
    const fluxcal_calibration *c = &job->result.calibration;
    report_input in;
    drawn d;
    int rc;
    if (draw_readings(job, &d) < 0) {
        drawn_free(&d);
        return -1;
    }
    memset(&in, 0, sizeof in);
    in.input = c->input;
    in.method = c->kind == FLUXCAL_KIND_VECTOR    ? "vector maximum likelihood"
                : c->method == FLUXCAL_METHOD_EKF ? "extended Kalman filter"
                                                  : "batch maximum likelihood";
    in.reference = reference_text;
    in.n = d.n;
    in.raw = d.raw;
    in.modulus_before = d.before;
    in.modulus_after = d.after;
    in.reference_nT = d.reference;
    in.params = &c->params;
    in.raw_rms_nT = c->raw_rms_nT;
    in.residual_rms_nT = c->residual_rms_nT;
    in.coverage = c->coverage;
    in.outlier = d.outlier;
    in.n_outliers = c->outliers_count;
    rc = report_write(out, &in);
    drawn_free(&d);
    return rc;
}

/* The calibration and its report appear together or not at all. CLI_OK,
 * or CLI_FAILURE after saying why. */
static int publish(const fit_job *job, const char *text, const char *reference_text)
{
    const fit_args *a = &job->a;
    const char *inputs[5] = {NULL, NULL, NULL, NULL, NULL};
    outfile cal_out, report_out, *outputs[2];
    char message[768];
    size_t count = 0, read = 0;
    int rc;
    /* the files read, which no output may replace */
    inputs[read++] = a->input;
    if (a->reference_path != NULL)
        inputs[read++] = a->reference_path;
    if (a->attitude_path != NULL)
        inputs[read++] = a->attitude_path;
    if (a->against_readings != NULL)
        inputs[read++] = a->against_readings;
    if (cli_stop_signal) {
        cli_error("interrupted (%s); nothing written", cli_signal_name(cli_stop_signal));
        return CLI_FAILURE;
    }
    if (a->output != NULL &&
        (rc = outfile_open(&cal_out, a->output, a->force, inputs, message, sizeof message)) < 0)
        return cli_outfile_error(rc, message);
    if (a->output != NULL)
        outputs[count++] = &cal_out;
    if (a->report != NULL && (rc = outfile_open(&report_out, a->report, a->force, inputs, message,
                                                sizeof message)) < 0) {
        if (a->output != NULL)
            outfile_abort(&cal_out);
        return cli_outfile_error(rc, message);
    }
    if (a->report != NULL)
        outputs[count++] = &report_out;
    if (a->output != NULL)
        fputs(text, cal_out.fp);
    if (a->report != NULL && write_report(report_out.fp, job, reference_text) < 0) {
        cli_error("%s: out of memory writing the report", a->report);
        cli_cancel_outputs(outputs, count);
        return CLI_FAILURE;
    }
    if (cli_stop_signal) {
        cli_error("interrupted (%s); nothing written", cli_signal_name(cli_stop_signal));
        cli_cancel_outputs(outputs, count);
        return CLI_FAILURE;
    }
    if ((rc = outfile_commit_all(outputs, count, message, sizeof message)) < 0) {
        cli_outfile_error(rc, message);
        cli_error("nothing written");
        return CLI_FAILURE;
    }
    return CLI_OK;
}

/* ---- The summary ---- */

/* A value rounded to 'decimals', without the "-0.000" of a tiny negative. */
static void cell(FILE *out, double v, int decimals)
{
    if (fabs(v) < 0.5 * pow(10.0, -decimals))
        v = 0.0;
    fprintf(out, " %10.*f", decimals, v);
}

static void row(FILE *out, const char *label, const double x[9])
{
    int k;
    fprintf(out, "  %-14s", label);
    for (k = 6; k < 9; k++)
        cell(out, angle_deg(x[k]), 5);
    fprintf(out, "  ");
    for (k = 3; k < 6; k++)
        cell(out, x[k], 6);
    fprintf(out, "  ");
    for (k = 0; k < 3; k++)
        cell(out, x[k], 3);
    fputc('\n', out);
}

static void print_method(FILE *out, const fit_job *job)
{
    const fluxcal_calibration *c = &job->result.calibration;
    static const char *const stops[] = {"none", "small step", "no improvement", "iteration limit"};
    if (c->method == FLUXCAL_METHOD_GYRO)
        fprintf(out,
                "  method      gyro-aided: the field's turn against the rates (total "
                "least-squares start + %u Levenberg-Marquardt steps)\n",
                c->iterations);
    else if (c->kind == FLUXCAL_KIND_VECTOR)
        fprintf(out,
                "  method      vector maximum likelihood (linear least-squares start + %u "
                "alternating refinements)\n",
                c->iterations);
    else if (c->method == FLUXCAL_METHOD_BATCH)
        fprintf(out,
                "  method      batch maximum likelihood (closed-form start + %u "
                "Levenberg-Marquardt step%s; stop: %s)\n",
                c->iterations, c->iterations == 1 ? "" : "s",
                stops[c->stop >= 0 && c->stop <= 3 ? c->stop : 0]);
    else if (c->handover > 0)
        fprintf(out,
                "  method      online filter, one pass: least squares on the quadric, then "
                "the paper's\n              extended Kalman filter from sample %zu\n",
                c->handover + 1);
    else
        fprintf(out, "  method      online filter, one pass: least squares on the quadric (the "
                     "paper's\n              extended Kalman filter did not take over)\n");
}

static void print_names(FILE *out, unsigned int mask)
{
    int i, first = 1;
    for (i = 0; i < 9; i++)
        if (mask & FLUXCAL_PARAM_BIT(i)) {
            fprintf(out, "%s%s", first ? "" : ", ", fluxcal_param_name(i));
            first = 0;
        }
}

static void print_table(FILE *out, const fit_job *job)
{
    const fluxcal_calibration *c = &job->result.calibration;
    double x[9], e[9], truth[9];
    int k, thermal_truth = c->kind == FLUXCAL_KIND_THERMAL && job->has_thermal_truth,
           has_truth = job->has_truth;
    memcpy(truth, job->truth, sizeof truth);
    if (thermal_truth)
        has_truth = truth_at(job, c->t0_C, truth);
    fputc('\n', out);
    fprintf(out, "  %-14s %-32s  %-32s  %s\n", "", "  non-orthogonality (deg)", "  scale factor",
            "  zero bias (nT)");
    fprintf(out, "  %-14s %10s %10s %10s   %10s %10s %10s   %10s %10s %10s\n", "", "alpha", "beta",
            "gamma", "x", "y", "z", "x", "y", "z");
    if (has_truth)
        row(out, thermal_truth ? "preset at T0" : "preset (sim)", truth);
    fluxcal_params_to_vector(&c->params, x);
    row(out, "estimate", x);
    row(out, "1 sigma", c->stddev);
    for (k = 0; has_truth && k < 9; k++)
        e[k] = x[k] - truth[k];
    if (has_truth)
        row(out, "error", e);
    if (c->kind != FLUXCAL_KIND_THERMAL)
        return;
    fprintf(out,
            "\n  temperature   the parameters above at T0 = %.2f degC (readings from %.2f to "
            "%.2f degC)\n",
            c->t0_C, c->temperature_range_C[0], c->temperature_range_C[1]);
    fprintf(out,
            "  bias tempco   %9.4f %9.4f %9.4f nT/K   +- %.4f %.4f %.4f\n"
            "  scale tempco  %9.3f %9.3f %9.3f ppm/K  +- %.3f %.3f %.3f\n",
            c->bias_tempco_nT_per_K[0], c->bias_tempco_nT_per_K[1], c->bias_tempco_nT_per_K[2],
            c->thermal_stddev[0], c->thermal_stddev[1], c->thermal_stddev[2],
            1e6 * c->scale_tempco_per_K[0], 1e6 * c->scale_tempco_per_K[1],
            1e6 * c->scale_tempco_per_K[2], 1e6 * c->thermal_stddev[3], 1e6 * c->thermal_stddev[4],
            1e6 * c->thermal_stddev[5]);
    if (thermal_truth)
        fprintf(out,
                "  preset (sim)  %9.4f %9.4f %9.4f nT/K, %.3f %.3f %.3f ppm/K (about %.2f "
                "degC)\n",
                job->truth_bias_tempco[0], job->truth_bias_tempco[1], job->truth_bias_tempco[2],
                1e6 * job->truth_scale_tempco[0], 1e6 * job->truth_scale_tempco[1],
                1e6 * job->truth_scale_tempco[2], job->truth_t0_C);
}

static void print_outliers(FILE *out, const fluxcal_calibration *c)
{
    if (c->keep_outliers)
        fprintf(out, "  outliers           kept (--keep-outliers)\n");
    else if (!(c->outlier_limit_nT > 0.0))
        fprintf(out, "  outliers           none judged (too few readings to tell one from the "
                     "noise)\n");
    else if (c->kind == FLUXCAL_KIND_VECTOR)
        fprintf(out, "  outliers           %zu set aside (%s residual beyond %.4g nT)\n",
                c->outliers_count, c->method == FLUXCAL_METHOD_GYRO ? "turn" : "vector",
                c->outlier_limit_nT);
    else if (c->method == FLUXCAL_METHOD_BATCH && c->outliers_count == 0)
        fprintf(out, "  outliers           none (no residual beyond %.4g nT)\n",
                c->outlier_limit_nT);
    else if (c->method == FLUXCAL_METHOD_BATCH)
        fprintf(out,
                "  outliers           %zu set aside: residuals beyond %.4g nT, with their "
                "neighbours beyond %.4g nT\n",
                c->outliers_count, c->outlier_limit_nT, c->outlier_run_limit_nT);
    else if (c->outliers_count == 0)
        fprintf(out,
                "  outliers           none beyond the filter's gate (%.4g nT); %zu readings "
                "refused\n",
                c->outlier_limit_nT, c->refused);
    else
        fprintf(out,
                "  outliers           %zu beyond the filter's gate (%.4g nT) under its "
                "estimate; %zu readings refused\n",
                c->outliers_count, c->outlier_limit_nT, c->refused);
}

static void print_figures(FILE *out, const fluxcal_calibration *c)
{
    int cells = (int)floor(c->coverage * FLUXCAL_COVERAGE_CELLS + 0.5);
    fprintf(out,
            c->method == FLUXCAL_METHOD_GYRO
                ? "\n  turn error RMS     %.4g nT before, %.4g nT after correction (the field "
                  "from one reading to the next against the rates)\n"
            : c->kind == FLUXCAL_KIND_VECTOR
                ? "\n  vector error RMS   %.4g nT before, %.4g nT after correction\n"
                : "\n  modulus error RMS  %.4g nT before, %.4g nT after correction\n",
            c->raw_rms_nT, c->residual_rms_nT);
    fprintf(out, "  noise sigma        %.4g nT (%s)\n", c->sigma_nT,
            c->noise_nT > 0.0                  ? "--sigma; the covariance assumes it"
            : c->method == FLUXCAL_METHOD_GYRO ? "per axis, from the residuals along the field; "
                                                 "the covariance holds it and the rates' noise"
            : c->kind == FLUXCAL_KIND_VECTOR   ? "per axis, of the vector residual; the covariance "
                                                 "assumes it"
            : c->method == FLUXCAL_METHOD_BATCH
                ? "of the modulus residual; the covariance assumes it"
                : "per axis, from the innovations; the covariance assumes it");
    if (c->method == FLUXCAL_METHOD_EKF && c->consistency > 0.0)
        fprintf(out,
                "  consistency        %.3g (innovation variance over the predicted; 1 is "
                "consistent)\n",
                c->consistency);
    fprintf(out, "  coverage           %.0f %% of the sphere (%d of %d equal-area cells)\n",
            100.0 * c->coverage, cells, FLUXCAL_COVERAGE_CELLS);
    if (c->condition > 0.0)
        fprintf(out, "  condition          %.3g\n", c->condition);
    if (c->correlation_widening > 1.0)
        fprintf(out,
                "  1 sigma widened    up to %.3gx, to the jackknife over four stretches of the "
                "recording (docs/uncertainty.md)\n",
                c->correlation_widening);
}

static void print_models(FILE *out, const fluxcal_calibration *c)
{
    size_t i, needed;
    char words[FLUXCAL_NOTES_MAX];
    for (i = 0; i < c->model_candidates; i++) {
        fluxcal_model_selection_line(c, i, words, sizeof words, &needed);
        fprintf(out, "  %-18s %s\n", i == 0 ? "models compared" : "", words);
    }
}

static void print_warnings(FILE *out, const fluxcal_calibration *c)
{
    size_t i, count = fluxcal_calibration_warning_count(c), needed;
    char words[FLUXCAL_NOTES_MAX];
    if (count == 0)
        fprintf(out, "  warnings           none\n");
    for (i = 0; i < count; i++) {
        fluxcal_calibration_warning(c, i, NULL, words, sizeof words, &needed);
        fprintf(out, "  %-18s %s\n", i == 0 ? "warnings" : "", words);
    }
}

static void print_summary(FILE *out, const fit_job *job, const char *reference_text)
{
    const fluxcal_calibration *c = &job->result.calibration;
    fprintf(out, "fluxcal fit: %s, %zu samples\n", c->input, c->samples);
    print_method(out, job);
    if (c->held != 0) {
        fprintf(out, "  model       %s: ", fluxcal_model_name(c->model));
        print_names(out, c->held);
        fprintf(out, " held, not calibrated\n");
    }
    fprintf(out, "  reference   %s\n", reference_text);
    if (c->kind == FLUXCAL_KIND_VECTOR)
        fprintf(out,
                "  rotation    roll %.5f +- %.5f, pitch %.5f +- %.5f, yaw %.5f +- %.5f deg "
                "(the sensor's frame from the %s)\n",
                angle_deg(c->rotation_rad[0]), angle_deg(c->rotation_stddev_rad[0]),
                angle_deg(c->rotation_rad[1]), angle_deg(c->rotation_stddev_rad[1]),
                angle_deg(c->rotation_rad[2]), angle_deg(c->rotation_stddev_rad[2]),
                c->reference == FLUXCAL_REFERENCE_ATTITUDE ? "body's: the mounting"
                : c->reference == FLUXCAL_REFERENCE_SENSOR ? "other magnetometer's"
                : c->method == FLUXCAL_METHOD_GYRO         ? "gyro's"
                                                           : "reference's");
    if (c->method == FLUXCAL_METHOD_GYRO) {
        const double *g = job->result.gyro_bias_rad_s, *s = job->result.gyro_bias_stddev_rad_s;
        fprintf(out,
                "  gyro bias   %.6f +- %.6f, %.6f +- %.6f, %.6f +- %.6f rad/s (the rates read "
                "at rest; not kept in the file)\n",
                g[0], s[0], g[1], s[1], g[2], s[2]);
    }
    if (c->reference == FLUXCAL_REFERENCE_SENSOR)
        fprintf(out,
                "  consistency the two apart by %.3f deg RMS, %.3f at most (%.3f in x-y, %.1f nT): "
                "ArduPilot arms up to 90 (60 in x-y, 200 mG), PX4 up to 60\n",
                angle_deg(c->consistency_angle_rms_rad), angle_deg(c->consistency_angle_max_rad),
                angle_deg(c->consistency_xy_angle_max_rad), c->consistency_xy_length_max_nT);
    if (c->against_log.used)
        fprintf(out,
                "  other       the readings %s, interpolated to the samples' times (%zu "
                "entries, %+g s offset, gaps above %g s left out)\n",
                c->against_log.file, c->against_log.entries, c->against_log.offset_s,
                c->against_log.max_gap_s);
    if (c->attitude_log.used)
        fprintf(out,
                "  attitude    the log %s, interpolated to the samples' times (%zu entries, "
                "%+g s offset, gaps above %g s left out)\n",
                c->attitude_log.file, c->attitude_log.entries, c->attitude_log.offset_s,
                c->attitude_log.max_gap_s);
    if (c->reference == FLUXCAL_REFERENCE_ATTITUDE) {
        double q[4];
        if (fluxcal_quaternion_from_rotation(c->rotation, q) == FLUXCAL_OK)
            fprintf(out, "              quaternion qw %.9f, qx %.9f, qy %.9f, qz %.9f\n", q[0],
                    q[1], q[2], q[3]);
        if (c->has_lag && c->lag_estimated)
            fprintf(out,
                    "  lag         %.6f +- %.6f s (estimated: the readings lag the attitude; "
                    "%zu of %zu readings within reach of it)\n",
                    c->lag_s, c->lag_stddev_s, c->samples, job->set.count);
        else if (c->has_lag)
            fprintf(out, "  lag         %g s (given)\n", c->lag_s);
    }
    if (c->accel_status == 1)
        fprintf(out,
                "  accelerometer  roll %.4f +- %.4f, pitch %.4f +- %.4f, yaw %.4f +- %.4f deg "
                "(the sensor's frame from the accelerometer's); dip %.4f +- %.4f deg (%zu "
                "readings at rest)\n",
                angle_deg(c->accel_rotation_rad[0]), angle_deg(c->accel_rotation_stddev_rad[0]),
                angle_deg(c->accel_rotation_rad[1]), angle_deg(c->accel_rotation_stddev_rad[1]),
                angle_deg(c->accel_rotation_rad[2]), angle_deg(c->accel_rotation_stddev_rad[2]),
                angle_deg(c->dip_rad), angle_deg(c->dip_stddev_rad), c->accel_readings);
    print_table(out, job);
    print_figures(out, c);
    print_outliers(out, c);
    print_models(out, c);
    print_warnings(out, c);
}

/* The warnings on standard error, for --json (its readers may not look). */
static void warn_all(const fluxcal_calibration *c)
{
    size_t i, count = fluxcal_calibration_warning_count(c), needed;
    char words[FLUXCAL_NOTES_MAX];
    for (i = 0; i < count; i++) {
        fluxcal_calibration_warning(c, i, NULL, words, sizeof words, &needed);
        cli_warning("%s", words);
    }
}

static void free_job(fit_job *job)
{
    sample_set_free(&job->set);
    sample_set_free(&job->log);
    sample_set_free(&job->attitude_log);
    sample_set_free(&job->other);
    free(job->outliers);
    free(job);
}

/* Read, one call, write. */
/* --sensor 2: the second magnetometer's readings are the ones fitted (and
 * the first's the other's, for --against). CLI_OK, or after saying why. */
static int choose_sensor(fit_job *job)
{
    const fit_args *a = &job->a;
    if (a->sensor == 3 && !job->set.has_raw3) {
        cli_error("%s has no third magnetometer (bx3, by3, bz3) for --sensor 3",
                  sample_display_name(a->input));
        return CLI_FAILURE;
    }
    if (a->against_readings != NULL && a->against_path == NULL) {
        cli_error("--against-readings are the other magnetometer's: give its calibration, "
                  "--against CAL");
        return CLI_FAILURE;
    }
    if ((a->sensor == 2 ||
         (a->sensor == 1 && a->against_path != NULL && a->against_readings == NULL)) &&
        !job->set.has_raw2) {
        cli_error("%s has no second magnetometer (bx2, by2, bz2) for %s",
                  sample_display_name(a->input), a->sensor == 2 ? "--sensor 2" : "--against");
        return CLI_FAILURE;
    }
    /* the sensor fitted becomes the first; the first is the other's (--against) */
    if (a->sensor == 2) {
        double *first = job->set.raw;
        job->set.raw = job->set.raw2;
        job->set.raw2 = first;
    } else if (a->sensor == 3) { /* (each array still held once, for sample_set_free) */
        double *first = job->set.raw, *second = job->set.raw2;
        job->set.raw = job->set.raw3;
        job->set.raw2 = first;
        job->set.raw3 = second;
    }
    if (a->against_path != NULL && cli_load_calibration(a->against_path, &job->against) != CLI_OK)
        return CLI_FAILURE;
    return CLI_OK;
}

static int run_fit(const cli_command *self, const cli_args *args)
{
    char reference_text[1024], *text = NULL;
    int status;
    fit_job *job = calloc(1, sizeof *job);
    if (job == NULL) {
        cli_error("out of memory");
        return CLI_FAILURE;
    }
    status = parse_args(self, args, &job->a);
    if (status != CLI_OK) {
        free(job);
        return status;
    }
    /* Every signal that ends a command ends this one as Ctrl-C does: no
     * calibration, no report, no partial file. */
    job->rows.threads = job->a.threads;
    job->rows.stop = &cli_stop_signal;
    status = read_set(job, job->a.input, &job->a.format, &job->set, 1);
    if (status == CLI_OK)
        status = choose_sensor(job);
    if (status == CLI_OK)
        read_truth(job);
    if (status == CLI_OK && job->a.reference_path != NULL)
        status = read_log(self, job);
    if (status == CLI_OK && job->a.attitude_path != NULL)
        status = read_attitude_log(self, job);
    if (status == CLI_OK && job->a.against_readings != NULL)
        status = read_other(self, job);
    if (status == CLI_OK)
        status = check_vector_file(self, job);
    if (status == CLI_OK)
        status = set_options(job);
    if (status == CLI_OK)
        status = calibrate(self, job);
    if (status == CLI_OK && (text = calibration_text(&job->result.calibration)) == NULL)
        status = CLI_FAILURE;
    if (status == CLI_OK) {
        describe_reference(job, reference_text, sizeof reference_text);
        status = publish(job, text, reference_text);
    }
    if (status == CLI_OK && job->a.json) {
        warn_all(&job->result.calibration);
        fputs(text, stdout);
    } else if (status == CLI_OK) {
        print_summary(stdout, job, reference_text);
    }
    free(text);
    free_job(job);
    return status; /* main checks that standard output took it */
}

static const cli_option fit_options[] = {
    {"--field", "NT|IGRF",
     "the constant |B| (used when the file has no ref column): in nT, or "
     "igrf:LAT,LON[,ALT_KM[,DATE]], IGRF-14's at a geodetic latitude and longitude (degrees, "
     "north and east positive), altitude above WGS84 (km, default 0) and date (YYYY-MM-DD or "
     "a decimal year; default the file's acquisition date, else today)"},
    {"--field-sigma", "NT",
     "how far --field may lie from |B| at the site, 1-sigma: it goes into the scale factors' "
     "uncertainty (default 0 for a number, 150 nT for igrf:, the crust's field it cannot "
     "hold); with an attitude, each NED component's"},
    {"--field-ned", "N,E,D",
     "the field's vector in NED (nT), for readings with an attitude (qw,qx,qy,qz or "
     "roll,pitch,yaw in degrees, body to NED): the attitude-aided vector calibration, which "
     "finds the sensor's mounting in the body frame (--field igrf: gives IGRF-14's vector)"},
    {"--estimate-lag", NULL,
     "with an attitude: estimate the readings' lag behind it (the reading at t saw the "
     "attitude at t - lag, interpolated between rows), within --max-lag of --lag, with its "
     "1-sigma; without it a lag the readings show is warned about"},
    {"--lag", "SEC", "with an attitude: the readings' lag behind it, known (default 0)"},
    {"--attitude", "FILE",
     "the vehicle's attitude from a log of its own (t and qw,qx,qy,qz or roll,pitch,yaw in "
     "degrees, on its own clock and rate), interpolated to the samples' t: the "
     "attitude-aided fit; samples outside it or in its gaps are left out and counted"},
    {"--attitude-offset", "SEC", "the attitude log's clock plus SEC is the samples' (default 0)"},
    {"--attitude-max-gap", "SEC",
     "samples between two attitude entries further apart than this are left out (default 1)"},
    {"--gyro", NULL,
     "gyro-aided calibration from the rates in columns gx, gy, gz (rad/s) and the times t: "
     "the field turns against the body, which fixes the nine (the scale from --field, else "
     "relative), the rotation into the gyro's frame and the gyro's bias; no field model or "
     "attitude needed"},
    {"--sensor", "N",
     "the magnetometer fitted: 1 (bx, by, bz; default), 2 (bx2, by2, bz2, a second one "
     "beside the first) or 3 (bx3, by3, bz3)"},
    {"--against", "CAL",
     "the other magnetometer's calibration: its corrected field is the reference, so the fit "
     "turns this one into its frame and says how consistent the two are (the other is the "
     "first, bx, by, bz; with --sensor 1, the second)"},
    {"--against-readings", "FILE",
     "with --against: the other magnetometer's readings in a file of their own (t, bx, by, "
     "bz, on its own clock and rate), joined to the samples by t (cubic between its rows); "
     "samples outside it or in its gaps are left out and counted"},
    {"--against-offset", "SEC", "the other's clock plus SEC is the samples' (default 0)"},
    {"--against-max-gap", "SEC",
     "samples between two of the other's readings further apart than this are left out "
     "(default 1)"},
    {"--max-lag", "SEC", "--estimate-lag looks this far either side of --lag (default 2)"},
    {"--reference", "FILE",
     "|B| at each sample from a scalar magnetometer's log (a t,ref file on its own clock and "
     "rate), interpolated linearly to the samples' t; samples outside it or in its gaps are "
     "left out and counted"},
    {"--reference-offset", "SEC", "the log's clock plus SEC is the samples' (default 0)"},
    {"--reference-max-gap", "SEC",
     "samples between two log entries further apart than this are left out (default 5)"},
    {"--model", "M",
     "batch: what to fit: full (all nine, default), diagonal (angles held at 0), offsets "
     "(biases only), planar-x|y|z (the sensor turned about one axis only), or auto (the "
     "richest the attitudes determine, and it says which)"},
    {"--method", "M",
     "batch (maximum likelihood, default) or ekf (the online filter, one "
     "pass)"},
    {"--sigma", "NT",
     "the sensor's noise 1-sigma, which the covariance then assumes "
     "(default: estimated)"},
    {"--output", "FILE", "write the calibration file (JSON, docs/formats.md)"},
    {"--report", "FILE", "write an SVG report: modulus before and after, residuals, attitudes"},
    {"--keep-outliers", NULL,
     "set no reading aside (by default the batch fit sets aside readings "
     "beyond a robust level, and says which)"},
    {"--json", NULL, "print the calibration as JSON instead of the summary"},
    {"--force", NULL, "replace output files that exist"},
    CLI_SAMPLE_FORMAT_OPTIONS,
    {"--strict", NULL,
     "refuse a file whose last line has no line end (it may be cut off) instead of setting "
     "that line aside"},
    CLI_THREADS_OPTION,
    {NULL, NULL, NULL}};

const cli_command cli_cmd_fit = {
    "fit",
    "estimate the nine calibration parameters from a sample file",
    "[INPUT|-] [--field NT|igrf:LAT,LON[,ALT_KM[,DATE]]] [--field-sigma NT]\n"
    "                   [--reference FILE [--reference-offset SEC] [--reference-max-gap SEC]]\n"
    "                   [--model full|diagonal|offsets|planar-x|planar-y|planar-z|auto]\n"
    "                   [--field-ned N,E,D [--estimate-lag] [--lag SEC] [--max-lag SEC]]\n"
    "                   [--attitude FILE [--attitude-offset SEC] [--attitude-max-gap SEC]]\n"
    "                   [--gyro] [--sensor 1|2|3] [--against CAL [--against-readings FILE\n"
    "                   [--against-offset SEC] [--against-max-gap SEC]]]\n"
    "                   [--method batch|ekf] [--sigma NT] [--output FILE]\n"
    "                   [--report FILE.svg] [--keep-outliers] [--json] [--unit U]\n"
    "                   [--columns LETTERS] [--no-header]",
    "Fits bias, scale factors and non-orthogonality to a sample file (standard\n"
    "input when INPUT is - or absent). The field's magnitude comes from the\n"
    "file's ref column when it has one, else from --field, else the fit is\n"
    "relative (the data's mean radius stands in for |B|) and says so.\n"
    "\n"
    "Prints the parameters with their 1-sigma in the layout of the paper's\n"
    "Table 1 (with the simulator's presets and the errors when the file comes\n"
    "from 'acquire --device sim'), the modulus error before and after, the\n"
    "sphere coverage, the outliers set aside and any warnings. Spikes and\n"
    "passing disturbances are set aside by default (their indices go into the\n"
    "calibration file; more than a quarter of them is a refusal). Attitudes\n"
    "that cannot determine the parameters fail with exit status 1, naming\n"
    "them, and write nothing.\n"
    "\n"
    "Other layouts are read too: comma, semicolon, tab or blank separators (found\n"
    "from the first line, and said), x, mx, mag_x and the like for bx (any case),\n"
    "--columns by position, --no-header, and --unit or --unit-nT for readings not\n"
    "in nT (the calibration records the unit, and apply honours it).",
    fit_options,
    1,
    run_fit};
