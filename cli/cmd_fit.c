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
#include "numtext.h"
#include "outfile.h"
#include "report.h"
#include "samples.h"

#define MAX_WARNINGS 8


typedef struct fit_job {
    const char *input;
    sample_set set;
    calibration cal;
    double *modulus_before, *modulus_after, *reference; /* per sample */
    const char *warnings[MAX_WARNINGS];
    char warning_text[MAX_WARNINGS][256];
    size_t n_warnings;
    int has_truth;
    double truth[9]; /* x order, angles in rad */
} fit_job;

static void warn(fit_job *job, const char *format, double a, double b)
{
    if (job->n_warnings == MAX_WARNINGS)
        return;
    snprintf(job->warning_text[job->n_warnings], sizeof job->warning_text[0], format, a, b);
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

/* The filter does not refuse data; hold its posterior to the rule the batch
 * fit applies (fit.h: a 1-sigma above 1 % of the field). */
static unsigned int ekf_unobservable(const double stddev[9], const fluxcal_params *p,
                                     double field)
{
    double offset = sqrt(p->bias_nT[0] * p->bias_nT[0] + p->bias_nT[1] * p->bias_nT[1] +
                         p->bias_nT[2] * p->bias_nT[2]);
    double bias_scale = offset > field ? offset : field;
    unsigned int mask = 0;
    int i;
    for (i = 0; i < 9; i++) {
        double limit = i < 3 ? 0.01 * bias_scale : 0.01;
        if (!(stddev[i] <= limit))
            mask |= FLUXCAL_PARAM_BIT(i);
    }
    return mask;
}

static int run_ekf(fit_job *job, double field, double sigma, char *message, size_t size)
{
    fluxcal_ekf_options o;
    fluxcal_ekf *ekf;
    void *ws = malloc(fluxcal_ekf_workspace_size());
    double mean[3] = {0, 0, 0}, magnitude = 0.0, offset;
    size_t i, processed = 0;
    int k, status;
    if (ws == NULL) {
        snprintf(message, size, "out of memory");
        return -1;
    }
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    for (i = 0; i < job->set.count; i++) {
        for (k = 0; k < 3; k++)
            mean[k] += job->set.raw[3 * i + k] / (double)job->set.count;
        if (job->set.has_ref)
            magnitude += job->set.ref[i] / (double)job->set.count;
    }
    if (!job->set.has_ref)
        magnitude = field;
    /* The paper's filter starts at no error. A centroid far from zero is a
     * hard-iron offset that start cannot reach by linearised steps; begin
     * there instead, with a prior a tenth of the field wide. */
    offset = sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]);
    if (offset > magnitude)
        for (k = 0; k < 3; k++) {
            o.initial.bias_nT[k] = mean[k];
            o.initial_stddev[k] = 0.3 * magnitude > o.initial_stddev[k] ? 0.3 * magnitude
                                                                        : o.initial_stddev[k];
        }
    if (sigma > 0.0)
        for (k = 0; k < 3; k++)
            o.noise_nT[k] = sigma;
    o.field_nT = job->set.has_ref ? 0.0 : field;
    status = fluxcal_ekf_init(ws, fluxcal_ekf_workspace_size(), &o, &ekf);
    if (status == FLUXCAL_OK)
        status = fluxcal_ekf_update_n(ekf, job->set.count, job->set.raw,
                                      job->set.has_ref ? job->set.ref : NULL, &processed);
    if (status == FLUXCAL_OK)
        status = fluxcal_ekf_estimate(ekf, &job->cal.params);
    if (status == FLUXCAL_OK)
        status = fluxcal_ekf_covariance(ekf, job->cal.covariance);
    free(ws);
    if (status != FLUXCAL_OK) {
        snprintf(message, size, "%s: the Kalman filter failed at sample %zu: %s (is --sigma the "
                 "sensor's real noise? --method batch does not need it)",
                 sample_display_name(job->input), processed + 1, fluxcal_strerror(status));
        return -1;
    }
    for (k = 0; k < 9; k++)
        job->cal.stddev[k] = sqrt(job->cal.covariance[10 * k]);
    job->cal.sigma_nT = o.noise_nT[0];
    return 0;
}

static int run_batch(fit_job *job, double field, double sigma, unsigned int *unobservable,
                     char *message, size_t size)
{
    fluxcal_fit_options o;
    fluxcal_fit_result r;
    void *ws = malloc(fluxcal_fit_workspace_size());
    int status;
    static const char *const stops[] = {"none", "small step", "no improvement",
                                        "iteration limit"};
    if (ws == NULL) {
        snprintf(message, size, "out of memory");
        return -1;
    }
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    o.field_nT = job->set.has_ref ? 0.0 : field;
    if (sigma > 0.0)
        o.noise_nT = sigma;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    status = fluxcal_fit(&o, job->set.count, job->set.raw, job->set.has_ref ? job->set.ref : NULL,
                         ws, fluxcal_fit_workspace_size(), &r);
    free(ws);
    if (status != FLUXCAL_OK) {
        *unobservable = r.unobservable;
        snprintf(message, size, "%s: %s", sample_display_name(job->input),
                 fluxcal_strerror(status));
        return -1;
    }
    job->cal.params = r.params;
    memcpy(job->cal.covariance, r.covariance, sizeof r.covariance);
    memcpy(job->cal.stddev, r.stddev, sizeof r.stddev);
    job->cal.sigma_nT = r.sigma_nT;
    job->cal.iterations = r.iterations;
    job->cal.stop = stops[r.stop >= 0 && r.stop <= 3 ? r.stop : 0];
    job->cal.condition = r.condition;
    job->cal.field_nT = r.field_nT;
    return 0;
}

/* The modulus before and after, against the reference, for every sample. */
static int moduli(fit_job *job, double field)
{
    size_t n = job->set.count, i;
    double before = 0.0, after = 0.0, mean_ref = 0.0;
    job->modulus_before = malloc(n * sizeof(double));
    job->modulus_after = malloc(n * sizeof(double));
    job->reference = malloc(n * sizeof(double));
    if (job->modulus_before == NULL || job->modulus_after == NULL || job->reference == NULL)
        return -1;
    for (i = 0; i < n; i++) {
        const double *b = job->set.raw + 3 * i;
        double u[3], ref = job->set.has_ref ? job->set.ref[i] : field;
        fluxcal_correct(&job->cal.params, b, u);
        job->modulus_before[i] = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
        job->modulus_after[i] = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        job->reference[i] = ref;
        before += (job->modulus_before[i] - ref) * (job->modulus_before[i] - ref);
        after += (job->modulus_after[i] - ref) * (job->modulus_after[i] - ref);
        mean_ref += ref / (double)n;
    }
    job->cal.raw_rms_nT = sqrt(before / (double)n);
    job->cal.residual_rms_nT = sqrt(after / (double)n);
    if (job->set.has_ref)
        job->cal.field_nT = mean_ref;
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
    if (strcmp(c->method, "batch") == 0)
        fprintf(out, "  method      batch maximum likelihood (closed-form start + %u "
                     "Levenberg-Marquardt step%s; stop: %s)\n",
                c->iterations, c->iterations == 1 ? "" : "s", c->stop);
    else
        fprintf(out, "  method      extended Kalman filter, one pass (noise %g nT per axis)\n",
                c->sigma_nT);
    fprintf(out, "  reference   %s\n\n", reference_text);
    fprintf(out, "  %-14s %-32s  %-32s  %s\n", "", "  non-orthogonality (deg)",
            "  scale factor", "  zero bias (nT)");
    fprintf(out, "  %-14s %10s %10s %10s   %10s %10s %10s   %10s %10s %10s\n", "", "alpha",
            "beta", "gamma", "x", "y", "z", "x", "y", "z");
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
    fprintf(out, "\n  modulus error RMS  %.4g nT before, %.4g nT after correction\n",
            c->raw_rms_nT, c->residual_rms_nT);
    if (strcmp(c->method, "batch") == 0)
        fprintf(out, "  noise sigma        %.4g nT (%s)\n", c->sigma_nT,
                "of the modulus residual; the covariance assumes it");
    fprintf(out, "  coverage           %.0f %% of the sphere (%d of %d equal-area cells)\n",
            100.0 * c->coverage, cells, FLUXCAL_COVERAGE_CELLS);
    if (c->condition > 0.0)
        fprintf(out, "  condition          %.3g\n", c->condition);
    if (job->n_warnings == 0)
        fprintf(out, "  warnings           none\n");
    for (i = 0; i < job->n_warnings; i++)
        fprintf(out, "  %-18s %s\n", i == 0 ? "warnings" : "", job->warnings[i]);
}

static void free_job(fit_job *job)
{
    sample_set_free(&job->set);
    free(job->modulus_before);
    free(job->modulus_after);
    free(job->reference);
}

static int run_fit(const cli_command *self, const cli_args *args)
{
    const char *method = cli_get(self, args, "--method");
    const char *output = cli_get(self, args, "--output");
    const char *report = cli_get(self, args, "--report");
    int json = cli_get(self, args, "--json") != NULL;
    int force = cli_get(self, args, "--force") != NULL;
    double field = 0.0, sigma = 0.0;
    int have_field, have_sigma, is_ekf, status = CLI_FAILURE;
    char message[768], reference_text[160];
    unsigned int unobservable = 0;
    const char *inputs[2];
    fit_job *job;
    FILE *fp;
    outfile cal_out, report_out;
    char *text = NULL;

    if ((have_field = cli_get_number(self, args, "--field", &field)) < 0 ||
        (have_sigma = cli_get_number(self, args, "--sigma", &sigma)) < 0)
        return CLI_USAGE;
    if (have_field && !(field > 0.0 && field <= SAMPLE_LIMIT_NT))
        return cli_usage_error(self, "--field must be a field magnitude in nT (> 0)");
    if (have_sigma && !(sigma > 0.0 && sigma < 1e9))
        return cli_usage_error(self, "--sigma must be a noise level in nT (> 0)");
    if (method == NULL)
        method = "batch";
    if (strcmp(method, "batch") != 0 && strcmp(method, "ekf") != 0)
        return cli_usage_error(self, "--method is batch or ekf, not '%s'", method);
    is_ekf = strcmp(method, "ekf") == 0;
    if (output != NULL && report != NULL && strcmp(output, report) == 0)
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
    if (sample_set_read(&job->set, fp, job->input, message, sizeof message) < 0) {
        cli_close_input(fp);
        cli_error("%s", message);
        free(job);
        return CLI_FAILURE;
    }
    cli_close_input(fp);
    if (job->set.count < FLUXCAL_FIT_MIN_SAMPLES) {
        cli_error("%s: too few samples to fit: %zu (at least %d, from many attitudes)",
                  sample_display_name(job->input), job->set.count, FLUXCAL_FIT_MIN_SAMPLES);
        goto done;
    }
    read_truth(job);

    job->cal.reference = job->set.has_ref ? FLUXCAL_REFERENCE_PER_SAMPLE
                         : have_field     ? FLUXCAL_REFERENCE_CONSTANT
                                          : FLUXCAL_REFERENCE_RELATIVE;
    if (job->set.has_ref && have_field)
        warn(job, "the file has a ref column; --field %g nT is not used", field, 0);
    if (job->cal.reference == FLUXCAL_REFERENCE_RELATIVE) {
        if (is_ekf) {
            status = cli_usage_error(self, "--method ekf needs the field: give --field NT or a "
                                           "file with a ref column");
            goto done;
        }
        warn(job, "no --field and no ref column: relative calibration (|B| taken as the data's "
                  "mean radius; the overall scale is not calibrated)", 0, 0);
    }

    snprintf(job->cal.method, sizeof job->cal.method, "%s", method);
    snprintf(job->cal.fluxcal_version, sizeof job->cal.fluxcal_version, "%s",
             fluxcal_version_string());
    job->cal.samples = job->set.count;
    job->cal.field_nT = field;
    if ((is_ekf ? run_ekf(job, field, sigma, message, sizeof message)
                : run_batch(job, field, sigma, &unobservable, message, sizeof message)) < 0) {
        if (unobservable != 0) {
            char names[96];
            double coverage = 0.0;
            fluxcal_params identity;
            fluxcal_params_identity(&identity);
            fluxcal_coverage(&identity, job->set.count, job->set.raw, &coverage);
            mask_names(unobservable, names, sizeof names);
            cli_error("%s (%s); the readings cover %.0f %% of the sphere: turn the sensor "
                      "through more attitudes; no calibration written",
                      message, names, 100.0 * coverage);
        } else {
            cli_error("%s; no calibration written", message);
        }
        goto done;
    }
    if (job->cal.reference == FLUXCAL_REFERENCE_RELATIVE)
        field = job->cal.field_nT;
    if (moduli(job, field) < 0) {
        cli_error("out of memory");
        goto done;
    }
    fluxcal_coverage(&job->cal.params, job->set.count, job->set.raw, &job->cal.coverage);
    if (is_ekf) {
        unsigned int mask = ekf_unobservable(job->cal.stddev, &job->cal.params,
                                             job->cal.field_nT);
        if (mask != 0) {
            char names[96];
            mask_names(mask, names, sizeof names);
            cli_error("%s: %s (%s: the filter's uncertainty stays above 1 %% of the field); the "
                      "readings cover %.0f %% of the sphere; no calibration written",
                      sample_display_name(job->input),
                      fluxcal_strerror(FLUXCAL_ERR_UNOBSERVABLE), names,
                      100.0 * job->cal.coverage);
            goto done;
        }
    }
    if (job->cal.coverage < 0.5)
        warn(job, "the readings cover only %.0f %% of the sphere; more attitudes would "
                  "tighten the estimate", 100.0 * job->cal.coverage, 0);
    if (have_sigma && job->cal.residual_rms_nT > 2.0 * sigma)
        warn(job, "the residual RMS (%.3g nT) is well above --sigma %.3g nT: the noise, the "
                  "field or the model is not what was assumed", job->cal.residual_rms_nT, sigma);

    if (job->cal.reference == FLUXCAL_REFERENCE_CONSTANT)
        snprintf(reference_text, sizeof reference_text, "constant |B| = %g nT (--field)",
                 job->cal.field_nT);
    else if (job->cal.reference == FLUXCAL_REFERENCE_PER_SAMPLE)
        snprintf(reference_text, sizeof reference_text,
                 "the file's ref column (mean %.6g nT)", job->cal.field_nT);
    else
        snprintf(reference_text, sizeof reference_text,
                 "relative: the mean radius, %.6g nT", job->cal.field_nT);

    text = calfile_format(&job->cal, sample_display_name(job->input), job->warnings,
                          job->n_warnings);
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
        in.method = is_ekf ? "extended Kalman filter" : "batch maximum likelihood";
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
        if (report_write(report_out.fp, &in) < 0) {
            cli_error("%s: out of memory writing the report", report);
            outfile_abort(&report_out);
            if (output != NULL)
                outfile_abort(&cal_out);
            goto done;
        }
    }
    if ((output != NULL && outfile_commit(&cal_out, message, sizeof message) < 0) ||
        (report != NULL && outfile_commit(&report_out, message, sizeof message) < 0)) {
        cli_error("%s", message);
        if (report != NULL)
            outfile_abort(&report_out);
        goto done;
    }
    if (json) {
        size_t i;
        /* The summary lists them; JSON readers may not look. */
        for (i = 0; i < job->n_warnings; i++)
            cli_warning("%s", job->warnings[i]);
        fputs(text, stdout);
    } else
        print_summary(stdout, job, reference_text);
    status = fflush(stdout) == 0 ? CLI_OK : CLI_FAILURE;
done:
    free(text);
    free_job(job);
    free(job);
    return status;
}

static const cli_option fit_options[] = {
    {"--field", "NT", "the constant |B| (used when the file has no ref column)"},
    {"--method", "M", "batch (maximum likelihood, default) or ekf (the paper's filter)"},
    {"--sigma", "NT", "sensor noise 1-sigma; batch: the covariance assumes it (default: "
                      "estimated), ekf: per axis (default 1)"},
    {"--output", "FILE", "write the calibration file (JSON, docs/formats.md)"},
    {"--report", "FILE", "write an SVG report: modulus before and after, residuals, attitudes"},
    {"--json", NULL, "print the calibration as JSON instead of the summary"},
    {"--force", NULL, "replace output files that exist"},
    {NULL, NULL, NULL}};

const cli_command cli_cmd_fit = {
    "fit",
    "estimate the nine calibration parameters from a sample file",
    "[INPUT|-] [--field NT] [--method batch|ekf] [--sigma NT] [--output FILE]\n"
    "                   [--report FILE.svg] [--json]",
    "Fits bias, scale factors and non-orthogonality to a sample file (standard\n"
    "input when INPUT is - or absent). The field's magnitude comes from the\n"
    "file's ref column when it has one, else from --field, else the fit is\n"
    "relative (the data's mean radius stands in for |B|) and says so.\n"
    "\n"
    "Prints the parameters with their 1-sigma in the layout of the paper's\n"
    "Table 1 (with the simulator's presets and the errors when the file comes\n"
    "from 'acquire --device sim'), the modulus error before and after, the\n"
    "sphere coverage and any warnings. Attitudes that cannot determine the\n"
    "parameters fail with exit status 1, naming them, and write nothing.",
    fit_options,
    1,
    run_fit};
