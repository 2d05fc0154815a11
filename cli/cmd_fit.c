/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fit: the nine parameters from a sample file, by the batch maximum-
 * likelihood fit or the paper's extended Kalman filter, with a summary for
 * people, JSON for programs, a calibration file and an SVG report. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#include "angles.h"
#include "calfile.h"
#include "cli.h"
#include "field.h"
#include "numtext.h"
#include "outfile.h"
#include "report.h"
#include "rows.h"
#include "samples.h"

#define MAX_WARNINGS 8

typedef struct fit_job {
    const char *input;
    sample_rows_options rows; /* how its rows are read */
    sample_set set;
    calibration cal;
    double *modulus_before, *modulus_after, *reference; /* per sample */
    /* fit --reference: the readings inside the log, their |B| from it, and
     * each one's index among the file's (outliers are listed by those) */
    size_t *kept_index;
    size_t total, dropped;
    size_t *outliers;          /* indices of the readings set aside */
    unsigned char *is_outlier; /* per sample, for the report */
    double outlier_run_limit_nT;
    size_t refused;
    int keep_outliers;
    const char *warnings[MAX_WARNINGS];
    char warning_text[MAX_WARNINGS][480];
    size_t n_warnings;
    int has_truth;
    int vector;         /* a vector calibration (ref_x, ref_y, ref_z columns) */
    double truth[9];    /* x order, angles in rad */
    size_t handover;    /* ekf */
    double consistency; /* ekf */
    int sigma_given;
} fit_job;

static void warn(fit_job *job, const char *format, double a, double b)
{
    if (job->n_warnings == MAX_WARNINGS)
        return;
    snprintf(job->warning_text[job->n_warnings], sizeof job->warning_text[0], format, a, b);
    job->warnings[job->n_warnings] = job->warning_text[job->n_warnings];
    job->n_warnings++;
}

/* A warning already worded (names of parameters, models). */
static void warn_text(fit_job *job, const char *text)
{
    if (job->n_warnings == MAX_WARNINGS)
        return;
    snprintf(job->warning_text[job->n_warnings], sizeof job->warning_text[0], "%s", text);
    job->warnings[job->n_warnings] = job->warning_text[job->n_warnings];
    job->n_warnings++;
}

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

/* The simulator writes its true parameters; show them beside the estimate. */
static void read_truth(fit_job *job)
{
    const char *b = sample_set_meta(&job->set, "sim.true_bias_nT");
    const char *s = sample_set_meta(&job->set, "sim.true_scale");
    const char *a = sample_set_meta(&job->set, "sim.true_nonorthogonality_deg");
    int k;
    /* A corrected file still carries the raw file's truth, which no longer
     * describes it. */
    if (sample_set_meta(&job->set, "fluxcal_applied") != NULL)
        return;
    if (b == NULL || s == NULL || a == NULL || parse_triple(b, job->truth) < 0 ||
        parse_triple(s, job->truth + 3) < 0 || parse_triple(a, job->truth + 6) < 0)
        return;
    for (k = 6; k < 9; k++)
        job->truth[k] = angle_rad(job->truth[k]);
    job->has_truth = 1;
}

static void mask_names(unsigned int mask, char *out, size_t size)
{
    int i;
    out[0] = '\0';
    for (i = 0; i < 9; i++)
        if (mask & FLUXCAL_PARAM_BIT(i)) {
            if (out[0] != '\0')
                strncat(out, ", ", size - strlen(out) - 1);
            strncat(out, calfile_parameter_names[i], size - strlen(out) - 1);
        }
}

/* The core's warnings, in the command line's words. */
static void word_warnings(fit_job *job, const fluxcal_calibrate_result *r, double sigma)
{
    if (r->warnings & FLUXCAL_WARN_REDUCED) {
        char names[96], text[400];
        mask_names(r->held, names, sizeof names);
        snprintf(text, sizeof text,
                 "the %s model was fitted: %s held at nominal values (bias 0, scale 1, angle 0), "
                 "not calibrated",
                 fluxcal_model_name(r->model), names);
        if (r->model >= FLUXCAL_MODEL_PLANAR_X && r->model <= FLUXCAL_MODEL_PLANAR_Z)
            snprintf(text + strlen(text), sizeof text - strlen(text),
                     "; the in-plane terms take up what the held ones do in this plane, so it "
                     "corrects readings of the sensor turned about its %c axis, not in other "
                     "attitudes",
                     "xyz"[r->model - FLUXCAL_MODEL_PLANAR_X]);
        warn_text(job, text);
    }
    if (r->warnings & FLUXCAL_WARN_RELATIVE)
        warn(job,
             "no --field and no ref column: relative calibration (|B| taken as the data's "
             "mean radius; the overall scale is not calibrated)",
             0, 0);
    if (r->warnings & FLUXCAL_WARN_LOW_COVERAGE)
        warn(job,
             "the readings cover only %.0f %% of the sphere; more attitudes would "
             "tighten the estimate",
             100.0 * r->coverage, 0);
    if (r->warnings & FLUXCAL_WARN_NOISE_ABOVE_SIGMA)
        warn(job,
             "the residual RMS (%.3g nT) is well above --sigma %.3g nT: the noise, the "
             "field or the model is not what was assumed",
             r->residual_rms_nT, sigma);
    if (r->warnings & FLUXCAL_WARN_REFUSED)
        warn(job,
             "the filter refused %.0f of %.0f samples (not finite, out of the model or "
             "beyond its innovation gate)",
             (double)r->refused, (double)r->samples);
    if (r->warnings & FLUXCAL_WARN_INCONSISTENT)
        warn(job,
             "the filter's innovations are %.3g times the variance its covariance "
             "predicts (1 is consistent): the noise is not white or not as assumed; the "
             "1-sigma values may not hold",
             r->consistency, 0);
    if (r->warnings & FLUXCAL_WARN_REPEATED)
        warn(job,
             "%.0f readings repeat the one before them exactly (a stale value logged "
             "again?); they are not counted as information",
             (double)r->repeated, 0);
    if (r->warnings & FLUXCAL_WARN_OUTLIERS)
        warn(job,
             r->method == FLUXCAL_METHOD_BATCH
                 ? "%.0f readings (%.2g %%) lie beyond the outlier level and were set aside: "
                   "spikes or disturbances? (listed in the calibration file; "
                   "--keep-outliers fits them too)"
                 : "%.0f readings (%.2g %%) lie beyond the filter's gate under its estimate "
                   "(listed in the calibration file)",
             (double)r->outliers, 100.0 * (double)r->outliers / (double)r->samples);
    if (r->warnings & FLUXCAL_WARN_CORRELATED)
        warn(job,
             "the estimate moves with the stretch of the recording it is fitted on more "
             "than white noise allows (residuals correlated in time, a drifting field or "
             "sensor, or attitudes the model fits unevenly): the 1-sigma values were "
             "widened up to %.3gx for it",
             r->correlation_widening, 0);
    if (r->warnings & FLUXCAL_WARN_NO_HANDOVER)
        warn(job,
             "the readings never surrounded a well-determined centre, so the paper's "
             "filter did not take over: the estimate is the quadric stage's",
             0, 0);
}

static void take_result(fit_job *job, const fluxcal_calibrate_result *r)
{
    static const char *const stops[] = {"none", "small step", "no improvement", "iteration limit"};
    job->cal.params = r->params;
    memcpy(job->cal.covariance, r->covariance, sizeof r->covariance);
    memcpy(job->cal.stddev, r->stddev, sizeof r->stddev);
    job->cal.sigma_nT = r->sigma_nT;
    job->cal.field_nT = r->field_nT;
    job->cal.raw_rms_nT = r->raw_rms_nT;
    job->cal.residual_rms_nT = r->residual_rms_nT;
    job->cal.coverage = r->coverage;
    job->cal.samples = r->samples;
    job->handover = r->handover;
    job->consistency = r->consistency;
    job->refused = r->refused;
    job->cal.outlier_limit_nT = r->outlier_limit_nT;
    job->outlier_run_limit_nT = r->outlier_run_limit_nT;
    job->cal.correlation_widening = r->correlation_widening;
    if (r->method == FLUXCAL_METHOD_BATCH) {
        job->cal.iterations = r->iterations;
        job->cal.stop = stops[r->stop >= 0 && r->stop <= 3 ? r->stop : 0];
        job->cal.condition = r->condition;
    }
}

/* The modulus before and after, against the reference, for every sample:
 * what the report draws. */
static int moduli(fit_job *job)
{
    size_t n = job->set.count, i;
    job->modulus_before = malloc(n * sizeof(double));
    job->modulus_after = malloc(n * sizeof(double));
    job->reference = malloc(n * sizeof(double));
    if (job->modulus_before == NULL || job->modulus_after == NULL || job->reference == NULL)
        return -1;
    for (i = 0; i < n; i++) {
        const double *b = job->set.raw + 3 * i;
        double u[3];
        if (job->cal.has_thermal)
            fluxcal_thermal_correct_n(&job->cal.thermal, 1, b, job->set.temp + i, u);
        else
            fluxcal_correct(&job->cal.params, b, u);
        job->modulus_before[i] = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
        job->modulus_after[i] = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        job->reference[i] = job->set.has_ref ? job->set.ref[i] : job->cal.field_nT;
    }
    return 0;
}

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

static void print_summary(FILE *out, const fit_job *job, const char *reference_text)
{
    const calibration *c = &job->cal;
    double x[9];
    int cells = (int)floor(c->coverage * FLUXCAL_COVERAGE_CELLS + 0.5);
    size_t i;
    fprintf(out, "fluxcal fit: %s, %zu samples\n", sample_display_name(job->input), c->samples);
    if (job->vector)
        fprintf(out,
                "  method      vector maximum likelihood (linear least-squares start + %u "
                "alternating refinements)\n",
                c->iterations);
    else if (strcmp(c->method, "batch") == 0)
        fprintf(out,
                "  method      batch maximum likelihood (closed-form start + %u "
                "Levenberg-Marquardt step%s; stop: %s)\n",
                c->iterations, c->iterations == 1 ? "" : "s", c->stop);
    else if (job->handover > 0)
        fprintf(out,
                "  method      online filter, one pass: least squares on the quadric, then "
                "the paper's\n              extended Kalman filter from sample %zu\n",
                job->handover + 1);
    else
        fprintf(out, "  method      online filter, one pass: least squares on the quadric (the "
                     "paper's\n              extended Kalman filter did not take over)\n");
    if (c->model != NULL) {
        char names[96];
        mask_names(c->held, names, sizeof names);
        fprintf(out, "  model       %s: %s held, not calibrated\n", c->model, names);
    }
    fprintf(out, "  reference   %s\n", reference_text);
    if (job->vector)
        fprintf(out,
                "  rotation    roll %.5f +- %.5f, pitch %.5f +- %.5f, yaw %.5f +- %.5f deg "
                "(the sensor's frame from the reference's)\n",
                angle_deg(c->rotation_rad[0]), angle_deg(c->rotation_stddev_rad[0]),
                angle_deg(c->rotation_rad[1]), angle_deg(c->rotation_stddev_rad[1]),
                angle_deg(c->rotation_rad[2]), angle_deg(c->rotation_stddev_rad[2]));
    fputc('\n', out);
    fprintf(out, "  %-14s %-32s  %-32s  %s\n", "", "  non-orthogonality (deg)", "  scale factor",
            "  zero bias (nT)");
    fprintf(out, "  %-14s %10s %10s %10s   %10s %10s %10s   %10s %10s %10s\n", "", "alpha", "beta",
            "gamma", "x", "y", "z", "x", "y", "z");
    if (job->has_truth)
        row(out, "preset (sim)", job->truth);
    fluxcal_params_to_vector(&c->params, x);
    row(out, "estimate", x);
    row(out, "1 sigma", c->stddev);
    if (job->has_truth) {
        double e[9];
        int k;
        for (k = 0; k < 9; k++)
            e[k] = x[k] - job->truth[k];
        row(out, "error", e);
    }
    if (c->has_thermal) {
        const fluxcal_thermal_params *th = &c->thermal;
        fprintf(out,
                "\n  temperature   the parameters above at T0 = %.2f degC (readings from %.2f to "
                "%.2f degC)\n",
                th->t0_C, c->thermal_range_C[0], c->thermal_range_C[1]);
        fprintf(out,
                "  bias tempco   %9.4f %9.4f %9.4f nT/K   +- %.4f %.4f %.4f\n"
                "  scale tempco  %9.3f %9.3f %9.3f ppm/K  +- %.3f %.3f %.3f\n",
                th->bias_tempco_nT_per_K[0], th->bias_tempco_nT_per_K[1],
                th->bias_tempco_nT_per_K[2], c->bias_tempco_stddev[0], c->bias_tempco_stddev[1],
                c->bias_tempco_stddev[2], 1e6 * th->scale_tempco_per_K[0],
                1e6 * th->scale_tempco_per_K[1], 1e6 * th->scale_tempco_per_K[2],
                1e6 * c->scale_tempco_stddev[0], 1e6 * c->scale_tempco_stddev[1],
                1e6 * c->scale_tempco_stddev[2]);
    }
    if (job->vector)
        fprintf(out, "\n  vector error RMS   %.4g nT before, %.4g nT after correction\n",
                c->raw_rms_nT, c->residual_rms_nT);
    else
        fprintf(out, "\n  modulus error RMS  %.4g nT before, %.4g nT after correction\n",
                c->raw_rms_nT, c->residual_rms_nT);
    fprintf(out, "  noise sigma        %.4g nT (%s)\n", c->sigma_nT,
            job->sigma_given ? "--sigma; the covariance assumes it"
            : job->vector    ? "per axis, of the vector residual; the covariance assumes it"
            : strcmp(c->method, "batch") == 0
                ? "of the modulus residual; the covariance assumes it"
                : "per axis, from the innovations; the covariance assumes it");
    if (strcmp(c->method, "ekf") == 0 && job->consistency > 0.0)
        fprintf(out,
                "  consistency        %.3g (innovation variance over the predicted; 1 is "
                "consistent)\n",
                job->consistency);
    fprintf(out, "  coverage           %.0f %% of the sphere (%d of %d equal-area cells)\n",
            100.0 * c->coverage, cells, FLUXCAL_COVERAGE_CELLS);
    if (c->condition > 0.0)
        fprintf(out, "  condition          %.3g\n", c->condition);
    if (c->correlation_widening > 1.0)
        fprintf(out,
                "  1 sigma widened    up to %.3gx, to the jackknife over four stretches of the "
                "recording (docs/uncertainty.md)\n",
                c->correlation_widening);
    if (job->keep_outliers)
        fprintf(out, "  outliers           kept (--keep-outliers)\n");
    else if (!(c->outlier_limit_nT > 0.0))
        fprintf(out, "  outliers           none judged (too few readings to tell one from the "
                     "noise)\n");
    else if (job->vector)
        fprintf(out, "  outliers           %zu set aside (vector residual beyond %.4g nT)\n",
                c->outliers_count, c->outlier_limit_nT);
    else if (strcmp(c->method, "batch") == 0 && c->outliers_count == 0)
        fprintf(out, "  outliers           none (no residual beyond %.4g nT)\n",
                c->outlier_limit_nT);
    else if (strcmp(c->method, "batch") == 0)
        fprintf(out,
                "  outliers           %zu set aside: residuals beyond %.4g nT, with their "
                "neighbours beyond %.4g nT\n",
                c->outliers_count, c->outlier_limit_nT, job->outlier_run_limit_nT);
    else if (c->outliers_count == 0)
        fprintf(out,
                "  outliers           none beyond the filter's gate (%.4g nT); %zu readings "
                "refused\n",
                c->outlier_limit_nT, job->refused);
    else
        fprintf(out,
                "  outliers           %zu beyond the filter's gate (%.4g nT) under its "
                "estimate; %zu readings refused\n",
                c->outliers_count, c->outlier_limit_nT, job->refused);
    if (job->n_warnings == 0)
        fprintf(out, "  warnings           none\n");
    for (i = 0; i < job->n_warnings; i++)
        fprintf(out, "  %-18s %s\n", i == 0 ? "warnings" : "", job->warnings[i]);
}

/* fit --reference: the log read and interpolated to every reading's time
 * (fluxcal_reference_at), the set replaced by the readings it covers.
 * CLI_OK, or an exit status after saying why. */
static int use_reference_log(const cli_command *self, fit_job *job, const char *path,
                             double offset_s, double max_gap_s, char *description, size_t size)
{
    sample_set log;
    sample_format format;
    char message[768];
    double *raw, *ref;
    size_t *index, kept, i;
    FILE *fp;
    int rc;
    if (!job->set.has_t)
        return cli_usage_error(self,
                               "%s has no t column: --reference interpolates the log to each "
                               "sample's time",
                               sample_display_name(job->input));
    if (job->set.has_ref)
        return cli_usage_error(self,
                               "%s has a ref column of its own; --reference would replace it: "
                               "give one of the two",
                               sample_display_name(job->input));
    if (strcmp(path, "-") == 0 && strcmp(job->input, "-") == 0)
        return cli_usage_error(self, "the samples and --reference cannot both be standard input");
    fp = cli_open_input(path);
    if (fp == NULL)
        return CLI_FAILURE;
    sample_format_init(&format);
    format.reference_log = 1;
    rc = sample_set_read(&log, fp, path, &format, &job->rows, NULL, 0, message, sizeof message);
    cli_close_input(fp);
    if (rc < 0) {
        cli_error("%s", message);
        return CLI_FAILURE;
    }
    if (log.count < 2) {
        cli_error("%s: one entry: a reference log needs two at least to interpolate between",
                  sample_display_name(path));
        sample_set_free(&log);
        return CLI_FAILURE;
    }
    raw = malloc(3 * job->set.count * sizeof *raw);
    ref = malloc(job->set.count * sizeof *ref);
    index = malloc(job->set.count * sizeof *index);
    if (raw == NULL || ref == NULL || index == NULL) {
        cli_error("out of memory");
        free(raw);
        free(ref);
        free(index);
        sample_set_free(&log);
        return CLI_FAILURE;
    }
    rc = fluxcal_reference_at(log.count, log.t, log.ref, offset_s, max_gap_s, job->set.count,
                              job->set.t, job->set.raw, raw, ref, index, &kept);
    if (rc != FLUXCAL_OK) {
        cli_error("%s with %s: %s", sample_display_name(path), sample_display_name(job->input),
                  fluxcal_strerror(rc));
    } else if (kept < FLUXCAL_FIT_MIN_SAMPLES) {
        double first = job->set.t[0], last = job->set.t[0];
        size_t k;
        for (k = 1; k < job->set.count; k++) {
            first = fmin(first, job->set.t[k]);
            last = fmax(last, job->set.t[k]);
        }
        cli_error("%s: %zu of %zu samples lie within the reference log %s (samples from t = %g "
                  "to %g s; the log from %g to %g s, %+g s --reference-offset, gaps above %g s "
                  "left out): too few to fit; no calibration written",
                  sample_display_name(job->input), kept, job->set.count, sample_display_name(path),
                  first, last, log.t[0] + offset_s, log.t[log.count - 1] + offset_s, offset_s,
                  max_gap_s);
        rc = FLUXCAL_ERR_TOO_FEW_SAMPLES;
    }
    if (rc != FLUXCAL_OK) {
        free(raw);
        free(ref);
        free(index);
        sample_set_free(&log);
        return CLI_FAILURE;
    }
    snprintf(description, size,
             "the reference log %s, interpolated (%zu entries, %+g s offset, gaps above %g s "
             "left out)",
             sample_display_name(path), log.count, offset_s, max_gap_s);
    job->cal.reference_log.file = sample_display_name(path);
    job->cal.reference_log.entries = log.count;
    job->cal.reference_log.offset_s = offset_s;
    job->cal.reference_log.max_gap_s = max_gap_s;
    job->total = job->set.count;
    job->dropped = job->set.count - kept;
    job->cal.reference_log.dropped = job->dropped;
    if (job->dropped > 0)
        warn(job,
             "%.0f of the %.0f samples lie outside the reference log or inside its gaps longer "
             "than --reference-max-gap; they were not fitted",
             (double)job->dropped, (double)job->total);
    if (job->set.has_temp) /* the kept readings' temperatures, in their new places */
        for (i = 0; i < kept; i++)
            job->set.temp[i] = job->set.temp[index[i]];
    free(job->set.raw);
    free(job->set.ref);
    job->set.raw = raw;
    job->set.ref = ref;
    job->set.count = kept;
    job->set.has_ref = 1;
    job->kept_index = index;
    sample_set_free(&log);
    return CLI_OK;
}

/* Room for the count readings a fit set aside (job->outliers, which its
 * lister fills) and for the report's per-sample flags, replacing any
 * earlier fit's. -1 out of memory. */
static int outliers_room(fit_job *job, size_t count)
{
    free(job->outliers);
    free(job->is_outlier);
    job->outliers = malloc((count > 0 ? count : 1) * sizeof *job->outliers);
    job->is_outlier = calloc(job->set.count > 0 ? job->set.count : 1, 1);
    job->cal.outliers = NULL;
    job->cal.outliers_count = 0;
    return job->outliers != NULL && job->is_outlier != NULL ? 0 : -1;
}

/* The count readings the lister put in job->outliers (indices among the
 * fitted readings): the report's flags, and the calibration's list in the
 * sample file's order (a reference log may have dropped some). */
static void outliers_taken(fit_job *job, size_t count)
{
    size_t i;
    for (i = 0; i < count; i++) {
        job->is_outlier[job->outliers[i]] = 1;
        if (job->kept_index != NULL)
            job->outliers[i] = job->kept_index[job->outliers[i]];
    }
    job->cal.outliers = job->outliers;
    job->cal.outliers_count = count;
}

/* The vector calibration of a file with ref_x, ref_y, ref_z columns
 * (fluxcal_vector_fit), into job->cal. CLI_OK, or an exit status after
 * saying why. */
static int fit_vector(fit_job *job, double sigma, int keep_outliers, char *reference_text,
                      size_t size)
{
    fluxcal_vector_options o;
    fluxcal_vector_result r;
    size_t n = job->set.count, i, j, count;
    int rc;
    fluxcal_vector_options_init(&o, FLUXCAL_VECTOR_OPTIONS_VERSION);
    o.noise_nT = sigma;
    o.keep_outliers = keep_outliers;
    fluxcal_vector_result_init(&r, FLUXCAL_VECTOR_RESULT_VERSION);
    rc = fluxcal_vector_fit(&o, n, job->set.raw, job->set.ref_vector, &r);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE && r.unobservable == FLUXCAL_PARAM_ALL) {
        cli_error("%s: the reference vectors (ref_x, ref_y, ref_z) do not span space: they lie "
                  "in a plane or on a line, so the sensor's third direction is not seen; no "
                  "calibration written",
                  sample_display_name(job->input));
        return CLI_FAILURE;
    }
    if (rc == FLUXCAL_ERR_BAD_PARAMS) {
        cli_error("%s: the readings are not a sensor of this model against the reference: a "
                  "mirror image of it (an axis wired reversed?) or angles beyond 28.6 degrees; "
                  "no calibration written",
                  sample_display_name(job->input));
        return CLI_FAILURE;
    }
    if (rc == FLUXCAL_ERR_OUTLIERS) {
        cli_error("%s: %s: %zu of %zu lie beyond the residual level; no calibration written",
                  sample_display_name(job->input), fluxcal_strerror(rc), r.outliers, n);
        return CLI_FAILURE;
    }
    if (rc == FLUXCAL_ERR_UNOBSERVABLE) {
        char names[128];
        mask_names(r.unobservable & FLUXCAL_PARAM_ALL, names, sizeof names);
        cli_error("%s: %s (%s%s%s); apply fields in more directions; no calibration written",
                  sample_display_name(job->input), fluxcal_strerror(rc), names,
                  names[0] != '\0' && (r.unobservable >> 9) != 0 ? ", " : "",
                  (r.unobservable >> 9) != 0 ? "the rotation" : "");
        return CLI_FAILURE;
    }
    if (rc != FLUXCAL_OK) {
        cli_error("%s: %s; no calibration written", sample_display_name(job->input),
                  fluxcal_strerror(rc));
        return CLI_FAILURE;
    }
    job->vector = 1;
    job->cal.reference = CALFILE_REFERENCE_VECTOR;
    job->cal.params = r.params;
    for (i = 0; i < 9; i++) {
        job->cal.stddev[i] = r.stddev[i];
        for (j = 0; j < 9; j++)
            job->cal.covariance[9 * i + j] = r.covariance[12 * i + j];
    }
    memcpy(job->cal.rotation, r.rotation, sizeof r.rotation);
    for (i = 0; i < 3; i++) {
        job->cal.rotation_rad[i] = r.rotation_rad[i];
        job->cal.rotation_stddev_rad[i] = r.stddev[9 + i];
    }
    job->cal.field_nT = r.field_nT;
    job->cal.samples = n;
    job->cal.raw_rms_nT = r.raw_rms_nT;
    job->cal.residual_rms_nT = r.residual_rms_nT;
    job->cal.sigma_nT = r.sigma_nT;
    job->cal.iterations = r.iterations;
    job->cal.outlier_limit_nT = r.outlier_limit_nT;
    fluxcal_coverage(&r.params, n, job->set.raw, &job->cal.coverage);
    snprintf(job->cal.method, sizeof job->cal.method, "vector");
    if (r.outliers > 0) {
        if (outliers_room(job, r.outliers) < 0 ||
            fluxcal_vector_outliers(&r, n, job->set.raw, job->set.ref_vector, job->outliers,
                                    r.outliers, &count) != FLUXCAL_OK ||
            count != r.outliers) {
            cli_error("out of memory");
            return CLI_FAILURE;
        }
        outliers_taken(job, count);
        warn(job,
             "%.0f readings lie beyond the residual level and were set aside (listed in the "
             "calibration file); --keep-outliers fits them too",
             (double)count, 0);
    }
    /* the modulus of the reference vectors is each reading's |B| for the report */
    job->set.has_ref = 1;
    for (i = 0; i < n; i++) {
        const double *v = job->set.ref_vector + 3 * i;
        job->set.ref[i] = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
    snprintf(reference_text, size,
             "the vector reference ref_x, ref_y, ref_z (mean |B| %.6g nT); the corrected field "
             "is given in its frame",
             r.field_nT);
    return CLI_OK;
}

/* The temperature terms (thermal.h) from the nine-parameter result r, into
 * job->cal when the temp column determines them: 1; 0 when it does not
 * (said in a warning: the nine stand); -1 out of memory. */
static int fit_thermal(fit_job *job, const fluxcal_calibrate_result *r, double sigma)
{
    fluxcal_thermal_options o;
    fluxcal_thermal_result t;
    size_t n = job->set.count, i, j, count;
    int rc;
    fluxcal_thermal_options_init(&o, FLUXCAL_THERMAL_OPTIONS_VERSION);
    o.field_nT = job->set.has_ref ? 0.0 : r->field_nT;
    o.noise_nT = sigma;
    o.keep_outliers = job->keep_outliers;
    fluxcal_thermal_result_init(&t, FLUXCAL_THERMAL_RESULT_VERSION);
    rc = fluxcal_thermal_fit(&o, &r->params, n, job->set.raw,
                             job->set.has_ref ? job->set.ref : NULL, job->set.temp, &t);
    if (rc == FLUXCAL_ERR_UNOBSERVABLE) {
        warn(job,
             "the temp column spans %.3g K, too little to determine the temperature terms (their "
             "1-sigma over it exceeds 1 %% of the field, or under 1 K): the nine-parameter model "
             "was fitted",
             t.t_max_C - t.t_min_C, 0);
        return 0;
    }
    if (rc != FLUXCAL_OK) {
        char text[200];
        snprintf(text, sizeof text,
                 "the temperature terms could not be fitted (%s): the nine-parameter model was "
                 "fitted",
                 fluxcal_strerror(rc));
        warn_text(job, text);
        return 0;
    }
    job->cal.params = t.params.at_t0;
    for (i = 0; i < 9; i++) {
        job->cal.stddev[i] = t.stddev[i];
        for (j = 0; j < 9; j++)
            job->cal.covariance[9 * i + j] = t.covariance[15 * i + j];
    }
    job->cal.has_thermal = 1;
    job->cal.thermal = t.params;
    memcpy(job->cal.thermal_covariance, t.covariance, sizeof t.covariance);
    job->cal.thermal_range_C[0] = t.t_min_C;
    job->cal.thermal_range_C[1] = t.t_max_C;
    for (i = 0; i < 3; i++) {
        job->cal.bias_tempco_stddev[i] = t.stddev[9 + i];
        job->cal.scale_tempco_stddev[i] = t.stddev[12 + i];
    }
    job->cal.residual_rms_nT = t.residual_rms_nT;
    job->cal.sigma_nT = t.sigma_nT;
    job->cal.correlation_widening = 0.0;
    job->cal.condition = 0.0;
    job->cal.outlier_limit_nT = t.outlier_limit_nT;
    job->outlier_run_limit_nT = 0.0;
    if (outliers_room(job, t.outliers) < 0)
        return -1;
    if (t.outliers > 0) {
        if (fluxcal_thermal_outliers(&t, n, job->set.raw, job->set.has_ref ? job->set.ref : NULL,
                                     job->set.temp, job->outliers, t.outliers,
                                     &count) != FLUXCAL_OK ||
            count != t.outliers)
            return -1;
        outliers_taken(job, count);
        warn(job,
             "%.0f readings lie beyond the residual level of the temperature model and were set "
             "aside (listed in the calibration file); --keep-outliers fits them too",
             (double)count, 0);
    }
    return 1;
}

static void free_job(fit_job *job)
{
    free(job->kept_index);
    sample_set_free(&job->set);
    free(job->modulus_before);
    free(job->modulus_after);
    free(job->reference);
    free(job->outliers);
    free(job->is_outlier);
}

static int run_fit(const cli_command *self, const cli_args *args)
{
    const char *method = cli_get(self, args, "--method");
    const char *output = cli_get(self, args, "--output");
    const char *report = cli_get(self, args, "--report");
    int json = cli_get(self, args, "--json") != NULL;
    int force = cli_get(self, args, "--force") != NULL;
    int keep_outliers = cli_get(self, args, "--keep-outliers") != NULL;
    const char *field_text = cli_get(self, args, "--field");
    const char *reference_path = cli_get(self, args, "--reference");
    const char *model_name = cli_get(self, args, "--model");
    int model = FLUXCAL_MODEL_FULL;
    double reference_offset = 0.0, reference_max_gap = 5.0;
    int have_offset, have_gap;
    char log_text[256];
    field_choice field;
    double sigma = 0.0, field_sigma = 0.0;
    int have_field = field_text != NULL, have_sigma, have_field_sigma, is_ekf, calibrated,
        status = CLI_FAILURE;
    char message[768], reference_text[320], layout[200], field_source[160];
    sample_format format;
    const char *unit_name;
    fluxcal_calibrate_options options;
    fluxcal_calibrate_result result;
    void *workspace;
    const char *inputs[2];
    fit_job *job;
    FILE *fp;
    outfile cal_out, report_out;
    char *text = NULL;
    int threads;

    memset(&field, 0, sizeof field);
    if ((have_sigma = cli_get_number(self, args, "--sigma", &sigma)) < 0 ||
        (have_field_sigma = cli_get_number(self, args, "--field-sigma", &field_sigma)) < 0 ||
        (have_offset = cli_get_number(self, args, "--reference-offset", &reference_offset)) < 0 ||
        (have_gap = cli_get_number(self, args, "--reference-max-gap", &reference_max_gap)) < 0 ||
        cli_sample_format(self, args, &format, &unit_name) < 0 ||
        (threads = cli_threads(self, args)) < 0)
        return CLI_USAGE;
    if (have_field && field_parse(field_text, &field, message, sizeof message) < 0)
        return cli_usage_error(self, "%s", message);
    if ((have_offset || have_gap) && reference_path == NULL)
        return cli_usage_error(self, "--reference-offset and --reference-max-gap apply to "
                                     "--reference FILE: give it");
    if (have_gap && !(reference_max_gap > 0.0))
        return cli_usage_error(self, "--reference-max-gap must be a time in seconds (> 0)");
    if (have_field_sigma && !have_field)
        return cli_usage_error(self, "--field-sigma is the uncertainty of --field: give --field");
    if (have_field_sigma && !(field_sigma >= 0.0 && field_sigma < 1e9))
        return cli_usage_error(self, "--field-sigma must be a field 1-sigma in nT (>= 0)");
    if (!have_field_sigma && have_field && field.from_model)
        field_sigma = FLUXCAL_IGRF_TOTAL_SIGMA_NT;
    if (have_sigma && !(sigma > 0.0 && sigma < 1e9))
        return cli_usage_error(self, "--sigma must be a noise level in nT (> 0)");
    if (method == NULL)
        method = "batch";
    if (strcmp(method, "batch") != 0 && strcmp(method, "ekf") != 0)
        return cli_usage_error(self, "--method is batch or ekf, not '%s'", method);
    is_ekf = strcmp(method, "ekf") == 0;
    if (model_name != NULL) {
        for (model = 0; fluxcal_model_name(model) != NULL; model++)
            if (strcmp(model_name, fluxcal_model_name(model)) == 0)
                break;
        if (fluxcal_model_name(model) == NULL)
            return cli_usage_error(self,
                                   "--model is full, diagonal, offsets, planar-x, planar-y, "
                                   "planar-z or auto, not '%s'",
                                   model_name);
        if (is_ekf && model != FLUXCAL_MODEL_FULL && model != FLUXCAL_MODEL_AUTO)
            return cli_usage_error(self, "--method ekf fits the full model only, not --model %s",
                                   model_name);
    }
    if (output != NULL && report != NULL && outfile_same_target(output, report))
        return cli_usage_error(self, "--output and --report name the same file");
    if ((output != NULL && strcmp(output, "-") == 0) ||
        (report != NULL && strcmp(report, "-") == 0))
        return cli_usage_error(self, "--output and --report write files (use --json for "
                                     "standard output)");

    job = calloc(1, sizeof *job);
    if (job == NULL) {
        cli_error("out of memory");
        return CLI_FAILURE;
    }
    job->input = args->n_positional > 0 ? args->positional[0] : "-";
    inputs[0] = job->input;
    inputs[1] = NULL;
    fp = cli_open_input(job->input);
    if (fp == NULL) {
        free(job);
        return CLI_FAILURE;
    }
    /* Every signal that ends a command ends this one as Ctrl-C does: no
     * calibration, no report, no partial file. */
    cli_catch_signals();
    job->rows.threads = threads;
    job->rows.stop = &cli_stop_signal;
    if (sample_set_read(&job->set, fp, job->input, &format, &job->rows, layout, sizeof layout,
                        message, sizeof message) < 0) {
        cli_close_input(fp);
        if (cli_stop_signal)
            cli_error("interrupted (%s) while reading %s; nothing written",
                      cli_signal_name(cli_stop_signal), sample_display_name(job->input));
        else
            cli_error("%s", message);
        cli_release_signals();
        free(job);
        return CLI_FAILURE;
    }
    cli_close_input(fp);
    cli_note_layout(sample_display_name(job->input), layout);
    job->cal.unit_nT = format.unit_nT;
    snprintf(job->cal.unit, sizeof job->cal.unit, "%s", unit_name);
    read_truth(job);

    if (reference_path != NULL) {
        status = use_reference_log(self, job, reference_path, reference_offset, reference_max_gap,
                                   log_text, sizeof log_text);
        if (status != CLI_OK)
            goto done;
        status = CLI_FAILURE;
    }
    if (job->set.has_ref && have_field) {
        if (field.from_model)
            warn(job, "the file has a ref column; --field igrf:... is not used", 0, 0);
        else
            warn(job, "the file has a ref column; --field %g nT is not used", field.nT, 0);
    } else if (have_field && field.from_model) {
        time_t now;
        if (cli_now(&now) < 0) {
            cli_error("SOURCE_DATE_EPOCH must be whole seconds from 1970 to 9999, not '%.40s'",
                      getenv("SOURCE_DATE_EPOCH"));
            goto done;
        }
        if (field_resolve(&field, sample_set_meta(&job->set, "acquired"), now, message,
                          sizeof message) < 0) {
            cli_error("%s: %s", sample_display_name(job->input), message);
            goto done;
        }
        field_describe(&field, field_source, sizeof field_source);
        cli_note("%s: |B| = %.1f nT from %s", sample_display_name(job->input), field.nT,
                 field_source);
    }
    if (job->set.has_ref_vector) {
        if (have_field || reference_path != NULL || is_ekf || model != FLUXCAL_MODEL_FULL) {
            status = cli_usage_error(self,
                                     "%s has a vector reference (ref_x, ref_y, ref_z): the "
                                     "fit is the vector calibration, which takes none of "
                                     "--field, --reference, --method ekf, --model",
                                     sample_display_name(job->input));
            goto done;
        }
        if (job->set.has_ref)
            warn(job, "the file has both a ref column and a vector reference; ref is not used", 0,
                 0);
        status = fit_vector(job, have_sigma ? sigma : 0.0, keep_outliers, reference_text,
                            sizeof reference_text);
        if (status != CLI_OK)
            goto done;
        status = CLI_FAILURE;
        snprintf(job->cal.fluxcal_version, sizeof job->cal.fluxcal_version, "%s",
                 fluxcal_version_string());
        if (report != NULL && moduli(job) < 0) {
            cli_error("out of memory");
            goto done;
        }
        goto publish;
    }
    fluxcal_calibrate_options_init(&options, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    options.method = is_ekf ? FLUXCAL_METHOD_EKF : FLUXCAL_METHOD_BATCH;
    options.field_nT = job->set.has_ref || !have_field ? 0.0 : field.nT;
    options.field_sigma_nT = job->set.has_ref ? 0.0 : field_sigma;
    options.noise_nT = have_sigma ? sigma : 0.0;
    options.keep_outliers = keep_outliers;
    options.model = model;
    job->keep_outliers = keep_outliers;
    fluxcal_calibrate_result_init(&result, FLUXCAL_CALIBRATE_RESULT_VERSION);
    workspace = malloc(fluxcal_calibrate_workspace_size());
    if (workspace == NULL) {
        cli_error("out of memory");
        goto done;
    }
    calibrated = fluxcal_calibrate(&options, job->set.count, job->set.raw,
                                   job->set.has_ref ? job->set.ref : NULL, workspace,
                                   fluxcal_calibrate_workspace_size(), &result);
    free(workspace);
    if (calibrated == FLUXCAL_ERR_NO_FIELD) {
        status = cli_usage_error(self, "--method ekf needs the field: give --field NT or a "
                                       "file with a ref column");
        goto done;
    }
    if (calibrated == FLUXCAL_ERR_TOO_FEW_SAMPLES) {
        cli_error("%s: too few samples to fit: %zu (at least %d, from many attitudes)",
                  sample_display_name(job->input), job->set.count, FLUXCAL_FIT_MIN_SAMPLES);
        goto done;
    }
    if (calibrated == FLUXCAL_ERR_UNOBSERVABLE) {
        char names[96];
        char reduced[160] = "";
        mask_names(result.unobservable, names, sizeof names);
        if (!is_ekf && result.determinable_model >= 0)
            snprintf(reduced, sizeof reduced, ", or fit what they determine: --model %s",
                     fluxcal_model_name(result.determinable_model));
        cli_error("%s: %s (%s%s); the readings cover %.0f %% of the sphere: turn the sensor "
                  "through more attitudes%s; no calibration written",
                  sample_display_name(job->input), fluxcal_strerror(calibrated), names,
                  is_ekf ? ": the filter's uncertainty stays above 1 % of the field" : "",
                  100.0 * result.coverage, reduced);
        goto done;
    }
    if (calibrated == FLUXCAL_ERR_OUTLIERS) {
        cli_error("%s: %s: %zu of %zu (%.0f %%) lie beyond that of the best fit, so no "
                  "calibration describes the recording as a whole (a disturbed site, a second "
                  "sensor's readings, a field that changed?); look at the recording, or fit "
                  "them all with --keep-outliers; no calibration written",
                  sample_display_name(job->input), fluxcal_strerror(calibrated), result.outliers,
                  result.samples, 100.0 * (double)result.outliers / (double)result.samples);
        goto done;
    }
    if (calibrated != FLUXCAL_OK) {
        cli_error("%s: %s; no calibration written", sample_display_name(job->input),
                  fluxcal_strerror(calibrated));
        goto done;
    }
    if (result.outliers > 0) {
        size_t count;
        if (outliers_room(job, result.outliers) < 0 ||
            fluxcal_calibrate_outliers(&result, job->set.count, job->set.raw,
                                       job->set.has_ref ? job->set.ref : NULL, job->outliers,
                                       result.outliers, &count) != FLUXCAL_OK ||
            count != result.outliers) {
            cli_error("out of memory");
            goto done;
        }
        outliers_taken(job, count);
    }
    job->cal.reference = result.reference;
    job->cal.model = result.held != 0 ? fluxcal_model_name(result.model) : NULL;
    job->cal.held = result.held;
    snprintf(job->cal.method, sizeof job->cal.method, "%s", method);
    snprintf(job->cal.fluxcal_version, sizeof job->cal.fluxcal_version, "%s",
             fluxcal_version_string());
    take_result(job, &result);
    job->sigma_given = have_sigma;
    if (job->set.has_temp && (is_ekf || result.held != 0)) {
        warn(job,
             "the file has a temp column, but only the full batch model fits temperature "
             "terms; temp is not used",
             0, 0);
    } else if (job->set.has_temp) {
        int fitted = fit_thermal(job, &result, have_sigma ? sigma : 0.0);
        if (fitted < 0) {
            cli_error("out of memory");
            goto done;
        }
        if (fitted)
            /* the nine-parameter fit's findings on the residuals no longer stand */
            result.warnings &= FLUXCAL_WARN_RELATIVE | FLUXCAL_WARN_LOW_COVERAGE |
                               FLUXCAL_WARN_REPEATED | FLUXCAL_WARN_NOISE_ABOVE_SIGMA;
    }
    word_warnings(job, &result, sigma);
    if (report != NULL && moduli(job) < 0) {
        cli_error("out of memory");
        goto done;
    }

    if (job->cal.reference == FLUXCAL_REFERENCE_CONSTANT && field.from_model) {
        snprintf(reference_text, sizeof reference_text, "constant |B| = %.1f nT +- %g (%s)",
                 job->cal.field_nT, field_sigma, field_source);
        job->cal.field_model.model = FLUXCAL_IGRF_NAME;
        job->cal.field_model.latitude_deg = field.latitude_deg;
        job->cal.field_model.longitude_deg = field.longitude_deg;
        job->cal.field_model.altitude_km = field.altitude_km;
        job->cal.field_model.decimal_year = field.decimal_year;
        job->cal.field_model.date = field.date;
        job->cal.field_model.date_source = field.date_source;
    } else if (job->cal.reference == FLUXCAL_REFERENCE_CONSTANT && field_sigma > 0.0)
        snprintf(reference_text, sizeof reference_text, "constant |B| = %g nT +- %g (--field)",
                 job->cal.field_nT, field_sigma);
    else if (job->cal.reference == FLUXCAL_REFERENCE_CONSTANT)
        snprintf(reference_text, sizeof reference_text, "constant |B| = %g nT (--field)",
                 job->cal.field_nT);
    else if (job->cal.reference == FLUXCAL_REFERENCE_PER_SAMPLE && reference_path != NULL)
        snprintf(reference_text, sizeof reference_text, "%s, mean %.6g nT", log_text,
                 job->cal.field_nT);
    else if (job->cal.reference == FLUXCAL_REFERENCE_PER_SAMPLE)
        snprintf(reference_text, sizeof reference_text, "the file's ref column (mean %.6g nT)",
                 job->cal.field_nT);
    else
        snprintf(reference_text, sizeof reference_text, "relative: the mean radius, %.6g nT",
                 job->cal.field_nT);

publish:
    if (cli_stop_signal) {
        cli_error("interrupted (%s); nothing written", cli_signal_name(cli_stop_signal));
        goto done;
    }
    text =
        calfile_format(&job->cal, sample_display_name(job->input), job->warnings, job->n_warnings);
    if (text == NULL) {
        cli_error("out of memory");
        goto done;
    }
    /* Both files are written before either appears. */
    cal_out.fp = report_out.fp = NULL;
    if (output != NULL &&
        outfile_open(&cal_out, output, force, inputs, message, sizeof message) < 0) {
        cli_error("%s", message);
        goto done;
    }
    if (report != NULL &&
        outfile_open(&report_out, report, force, inputs, message, sizeof message) < 0) {
        cli_error("%s", message);
        if (output != NULL)
            outfile_abort(&cal_out);
        goto done;
    }
    if (output != NULL)
        fputs(text, cal_out.fp);
    if (report != NULL) {
        report_input in;
        memset(&in, 0, sizeof in);
        in.input = sample_display_name(job->input);
        in.method = job->vector ? "vector maximum likelihood"
                    : is_ekf    ? "extended Kalman filter"
                                : "batch maximum likelihood";
        in.reference = reference_text;
        in.n = job->set.count;
        in.raw = job->set.raw;
        in.modulus_before = job->modulus_before;
        in.modulus_after = job->modulus_after;
        in.reference_nT = job->reference;
        in.params = &job->cal.params;
        in.raw_rms_nT = job->cal.raw_rms_nT;
        in.residual_rms_nT = job->cal.residual_rms_nT;
        in.coverage = job->cal.coverage;
        in.outlier = job->is_outlier;
        in.n_outliers = job->cal.outliers_count;
        if (report_write(report_out.fp, &in) < 0) {
            cli_error("%s: out of memory writing the report", report);
            outfile_abort(&report_out);
            if (output != NULL)
                outfile_abort(&cal_out);
            goto done;
        }
    }
    if (cli_stop_signal) {
        cli_error("interrupted (%s); nothing written", cli_signal_name(cli_stop_signal));
        if (report != NULL)
            outfile_abort(&report_out);
        if (output != NULL)
            outfile_abort(&cal_out);
        goto done;
    }
    {
        /* the calibration and its report appear together or not at all */
        outfile *outputs[2];
        size_t count = 0;
        if (output != NULL)
            outputs[count++] = &cal_out;
        if (report != NULL)
            outputs[count++] = &report_out;
        if (outfile_commit_all(outputs, count, message, sizeof message) < 0) {
            cli_error("%s; nothing written", message);
            goto done;
        }
    }
    if (json) {
        size_t i;
        /* The summary lists them; JSON readers may not look. */
        for (i = 0; i < job->n_warnings; i++)
            cli_warning("%s", job->warnings[i]);
        fputs(text, stdout);
    } else
        print_summary(stdout, job, reference_text);
    status = CLI_OK; /* main checks that standard output took it */
done:
    cli_release_signals();
    free(text);
    free_job(job);
    free(job);
    return status;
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
     "hold)"},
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
    CLI_THREADS_OPTION,
    {NULL, NULL, NULL}};

const cli_command cli_cmd_fit = {
    "fit",
    "estimate the nine calibration parameters from a sample file",
    "[INPUT|-] [--field NT|igrf:LAT,LON[,ALT_KM[,DATE]]] [--field-sigma NT]\n"
    "                   [--reference FILE [--reference-offset SEC] [--reference-max-gap SEC]]\n"
    "                   [--model full|diagonal|offsets|planar-x|planar-y|planar-z|auto]\n"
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
