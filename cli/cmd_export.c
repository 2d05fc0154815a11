/* SPDX-License-Identifier: GPL-3.0-or-later */
/* export: a calibration in the parameters of the tool the sensor lives in
 * (docs/formats.md): ArduPilot and PX4 parameter files, MATLAB's magcal
 * form, a C header for firmware, or the affine map as JSON. The numbers come
 * from fluxcal_params_to_affine(); this file only words them in each
 * target's units, signs and syntax. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include <fluxcal/fluxcal.h>

#include "angles.h"
#include "calfile.h"
#include "cli.h"
#include "numtext.h"
#include "outfile.h"

#define NT_PER_MILLIGAUSS 100.0
#define NT_PER_GAUSS 1e5
#define NT_PER_MICROTESLA 1e3
/* ArduPilot's pre-arm check refuses offsets beyond COMPASS_OFFS_MAX, 1800 mG
 * by default. */
#define ARDUPILOT_OFFSETS_MAX_MG 1800.0
#define NAME_MAX_LENGTH 63

typedef struct export_job {
    const char *cal_path;
    const calibration *cal;
    fluxcal_affine affine;
    long instance;
    long system_id;
    const char *name;
} export_job;

static void put_number(FILE *out, double v)
{
    char text[NUM_TEXT_MAX];
    num_format(v, text);
    fputs(text, out);
}

/* The comment line saying where the numbers come from, after the format's
 * comment marker ("# ", "% "). */
static void provenance(FILE *out, const char *marker, const export_job *job)
{
    fputs(marker, out);
    fputs("from ", out);
    cli_write_comment_text(out, job->cal_path);
    fprintf(out, " (%s calibration, fluxcal %s); turned by %.3g deg from fluxcal's frame\n",
            job->cal->method, fluxcal_version_string(), angle_deg(job->affine.rotation_rad));
}

static void write_ardupilot(FILE *out, const export_job *job)
{
    static const char axis[3] = {'X', 'Y', 'Z'};
    const double *s = job->affine.symmetric;
    const double offdiagonal[3] = {s[1], s[2], s[5]};
    /* compass 1's names have no number; the instance is 1 to 3 */
    char suffix[2] = {0, 0};
    int i;
    if (job->instance > 1)
        suffix[0] = (char)('0' + job->instance);
    fprintf(out,
            "# ArduPilot compass %ld: corrected = COMPASS_SCALE%s * [DIA ODI] (raw + "
            "COMPASS_OFS%s), milligauss\n",
            job->instance, suffix, suffix);
    provenance(out, "# ", job);
    for (i = 0; i < 3; i++) {
        fprintf(out, "COMPASS_OFS%s_%c,", suffix, axis[i]);
        put_number(out, -job->affine.offset_nT[i] / NT_PER_MILLIGAUSS);
        fputc('\n', out);
    }
    for (i = 0; i < 3; i++) {
        fprintf(out, "COMPASS_DIA%s_%c,", suffix, axis[i]);
        put_number(out, s[4 * i]);
        fputc('\n', out);
    }
    for (i = 0; i < 3; i++) {
        fprintf(out, "COMPASS_ODI%s_%c,", suffix, axis[i]);
        put_number(out, offdiagonal[i]);
        fputc('\n', out);
    }
    fprintf(out, "COMPASS_SCALE%s,1\n", suffix);
}

static void write_px4(FILE *out, const export_job *job)
{
    static const char axis[3] = {'X', 'Y', 'Z'};
    const double *s = job->affine.symmetric;
    const double offdiagonal[3] = {s[1], s[2], s[5]};
    static const char *const kinds[3] = {"OFF", "SCALE", "ODIAG"};
    int kind, i;
    /* QGroundControl's parameter file: tab-separated vehicle id, component
     * id, name, value and MAVLink type (9: REAL32); '#' lines are skipped. */
    fprintf(out, "# Onboard parameters for Vehicle %ld\n", job->system_id);
    fprintf(out,
            "# PX4 magnetometer %ld: corrected = [SCALE ODIAG] (raw - CAL_MAG%ld_?OFF), gauss; "
            "CAL_MAG%ld_ID stays as it is on the vehicle\n",
            job->instance, job->instance, job->instance);
    provenance(out, "# ", job);
    fputs("# Vehicle-Id\tComponent-Id\tName\tValue\tType\n", out);
    for (kind = 0; kind < 3; kind++)
        for (i = 0; i < 3; i++) {
            double v = kind == 0   ? job->affine.offset_nT[i] / NT_PER_GAUSS
                       : kind == 1 ? s[4 * i]
                                   : offdiagonal[i];
            fprintf(out, "%ld\t1\tCAL_MAG%ld_%c%s\t", job->system_id, job->instance, axis[i],
                    kinds[kind]);
            put_number(out, v);
            fputs("\t9\n", out);
        }
}

static void write_matlab(FILE *out, const export_job *job)
{
    const double *s = job->affine.symmetric;
    int i, j;
    fputs("% MATLAB magcal form: C = (D - b) * A, one reading per row of D, microtesla\n", out);
    provenance(out, "% ", job);
    fputs("A = [", out);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            put_number(out, s[3 * i + j]);
            fputs(j < 2 ? " " : i < 2 ? "; " : "];\n", out);
        }
    fputs("b = [", out);
    for (i = 0; i < 3; i++) {
        put_number(out, job->affine.offset_nT[i] / NT_PER_MICROTESLA);
        fputs(i < 2 ? " " : "];\n", out);
    }
    fputs("expmfs = ", out);
    put_number(out, job->cal->field_nT / NT_PER_MICROTESLA);
    fputs(";\n", out);
}

/* Text for inside a C comment: control characters as \xHH and no "*" "/"
 * pair to end the comment early. */
static void c_comment_text(FILE *out, const char *text)
{
    const unsigned char *p;
    for (p = (const unsigned char *)text; *p; p++) {
        if (*p < 0x20 || *p == 0x7f)
            fprintf(out, "\\x%02X", *p);
        else if (*p == '*' && p[1] == '/')
            fputs("*\\", out);
        else
            fputc(*p, out);
    }
}

static void write_c_header(FILE *out, const export_job *job)
{
    const double *m = job->affine.matrix, *o = job->affine.offset_nT;
    char guard[NAME_MAX_LENGTH + 3];
    size_t i, j, length = strlen(job->name);
    for (i = 0; i < length; i++) {
        char c = job->name[i];
        guard[i] = c >= 'a' && c <= 'z' ? (char)(c - 'a' + 'A') : c;
    }
    memcpy(guard + length, "_H", 3);
    fputs("/* A fluxcal calibration for firmware: B = M (B2 - o), nT, from ", out);
    c_comment_text(out, job->cal_path);
    fprintf(out, "\n * (%s calibration, fluxcal %s). Generated by fluxcal-cli export. */\n",
            job->cal->method, fluxcal_version_string());
    fprintf(out, "#ifndef %s\n#define %s\n\n", guard, guard);
    fprintf(out,
            "/* o: the reading of a zero field (nT) */\nstatic const double %s_offset_nT[3] = {",
            job->name);
    for (i = 0; i < 3; i++) {
        put_number(out, o[i]);
        fputs(i < 2 ? ", " : "};\n", out);
    }
    fprintf(out, "/* M = (A K)^-1, row by row */\nstatic const double %s_matrix[3][3] = {\n",
            job->name);
    for (i = 0; i < 3; i++) {
        fputs("    {", out);
        for (j = 0; j < 3; j++) {
            put_number(out, m[3 * i + j]);
            fputs(j < 2 ? ", " : "}", out);
        }
        fputs(i < 2 ? ",\n" : "};\n\n", out);
    }
    fprintf(out,
            "static inline void %s_correct(const double raw_nT[3], double out_nT[3])\n"
            "{\n"
            "    double d[3];\n"
            "    int i;\n"
            "    for (i = 0; i < 3; i++)\n"
            "        d[i] = raw_nT[i] - %s_offset_nT[i];\n"
            "    for (i = 0; i < 3; i++)\n"
            "        out_nT[i] = %s_matrix[i][0] * d[0] + %s_matrix[i][1] * d[1] +\n"
            "                    %s_matrix[i][2] * d[2];\n"
            "}\n\n#endif\n",
            job->name, job->name, job->name, job->name, job->name);
}

static json_t *json_matrix(const double *v)
{
    json_t *rows = json_array();
    int i, j;
    for (i = 0; i < 3; i++) {
        json_t *row = json_array();
        for (j = 0; j < 3; j++)
            json_array_append_new(row, json_real(v[3 * i + j]));
        json_array_append_new(rows, row);
    }
    return rows;
}

static int write_json(FILE *out, const export_job *job)
{
    json_t *root = json_object(), *offset = json_array();
    char *text;
    int i, rc;
    json_object_set_new(root, "format", json_string("fluxcal-affine"));
    json_object_set_new(root, "version", json_integer(1));
    json_object_set_new(root, "equation",
                        json_string("B = matrix (B2 - offset_nT) = rotation symmetric (B2 - "
                                    "offset_nT)"));
    for (i = 0; i < 3; i++)
        json_array_append_new(offset, json_real(job->affine.offset_nT[i]));
    json_object_set_new(root, "offset_nT", offset);
    json_object_set_new(root, "matrix", json_matrix(job->affine.matrix));
    json_object_set_new(root, "symmetric", json_matrix(job->affine.symmetric));
    json_object_set_new(root, "rotation", json_matrix(job->affine.rotation));
    json_object_set_new(root, "rotation_deg", json_real(angle_deg(job->affine.rotation_rad)));
    json_object_set_new(root, "reference",
                        json_string(calfile_reference_name(job->cal->reference)));
    json_object_set_new(root, "field_nT", json_real(job->cal->field_nT));
    json_object_set_new(root, "calibration", json_string(job->cal_path));
    json_object_set_new(root, "fluxcal_version", json_string(fluxcal_version_string()));
    text = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(root);
    if (text == NULL)
        return -1;
    rc = fputs(text, out) == EOF || fputc('\n', out) == EOF ? -1 : 0;
    free(text);
    return rc;
}

static int valid_name(const char *name)
{
    size_t i, length = strlen(name);
    if (length == 0 || length > NAME_MAX_LENGTH || (name[0] >= '0' && name[0] <= '9'))
        return 0;
    for (i = 0; i < length; i++) {
        char c = name[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_'))
            return 0;
    }
    return 1;
}

/* A whole-number option in [low, high]; 1 given, 0 absent, -1 after the
 * usage error. */
static int whole_option(const cli_command *self, const cli_args *args, const char *name, long low,
                        long high, long *value)
{
    double v;
    int given = cli_get_number(self, args, name, &v);
    if (given <= 0)
        return given;
    if (!(v >= (double)low && v <= (double)high) || v != (double)(long)v) {
        cli_usage_error(self, "%s must be a whole number from %ld to %ld", name, low, high);
        return -1;
    }
    *value = (long)v;
    return 1;
}

enum export_format { FORMAT_ARDUPILOT, FORMAT_PX4, FORMAT_MATLAB, FORMAT_C_HEADER, FORMAT_JSON };
static const char *const format_names[] = {"ardupilot", "px4", "matlab", "c-header", "json"};
#define N_FORMATS (sizeof format_names / sizeof format_names[0])

static int run_export(const cli_command *self, const cli_args *args)
{
    const char *cal_path = cli_get(self, args, "--cal");
    const char *format_name = cli_get(self, args, "--format");
    const char *output = cli_get(self, args, "--output");
    const char *inputs[2];
    char message[768];
    calibration cal;
    export_job job;
    outfile out;
    size_t format;
    int rc, instance_given;

    if (cal_path == NULL)
        return cli_usage_error(self, "--cal FILE is required");
    if (format_name == NULL)
        return cli_usage_error(self, "--format is required (ardupilot, px4, matlab, c-header "
                                     "or json)");
    for (format = 0; format < N_FORMATS; format++)
        if (strcmp(format_name, format_names[format]) == 0)
            break;
    if (format == N_FORMATS)
        return cli_usage_error(
            self, "--format %s: not one of ardupilot, px4, matlab, c-header, json", format_name);
    memset(&job, 0, sizeof job);
    job.cal_path = cal_path;
    job.cal = &cal;
    job.instance = format == FORMAT_PX4 ? 0 : 1;
    job.system_id = 1;
    job.name = cli_get(self, args, "--name");
    instance_given =
        whole_option(self, args, "--instance", format == FORMAT_PX4 ? 0 : 1, 3, &job.instance);
    if (instance_given < 0 || whole_option(self, args, "--system-id", 1, 255, &job.system_id) < 0)
        return CLI_USAGE;
    if (instance_given && format != FORMAT_ARDUPILOT && format != FORMAT_PX4)
        return cli_usage_error(self, "--instance applies to ardupilot and px4 only");
    if (cli_get(self, args, "--system-id") != NULL && format != FORMAT_PX4)
        return cli_usage_error(self, "--system-id applies to px4 only");
    if (job.name != NULL && format != FORMAT_C_HEADER)
        return cli_usage_error(self, "--name applies to c-header only");
    if (job.name == NULL)
        job.name = "fluxcal_cal";
    if (!valid_name(job.name))
        return cli_usage_error(self,
                               "--name %s: not a C identifier of at most %d characters "
                               "(letters, digits, '_', not starting with a digit)",
                               job.name, NAME_MAX_LENGTH);
    if (output == NULL)
        output = "-";

    if (calfile_load(cal_path, &cal, message, sizeof message) < 0) {
        cli_error("%s", message);
        return CLI_FAILURE;
    }
    job.affine.version = FLUXCAL_AFFINE_VERSION;
    rc = fluxcal_params_to_affine(&cal.params, &job.affine);
    if (rc != FLUXCAL_OK) {
        cli_error("%s: %s", cal_path, fluxcal_strerror(rc));
        return CLI_FAILURE;
    }
    if (cal.reference == FLUXCAL_REFERENCE_RELATIVE)
        cli_warning("%s is a relative calibration: the overall scale is not calibrated (the "
                    "corrected field's mean modulus is the data's, %.6g nT)",
                    cal_path, cal.field_nT);
    if (cal.has_thermal)
        cli_warning("%s has temperature terms, which the export cannot hold: it corrects as at "
                    "%g degC only",
                    cal_path, cal.thermal.t0_C);
    if (cal.reference == CALFILE_REFERENCE_VECTOR)
        cli_warning("%s is a vector calibration: the export is the sensor-frame correction, "
                    "without the rotation to the reference frame (the target's own mounting "
                    "setting holds that)",
                    cal_path);
    if (format == FORMAT_ARDUPILOT) {
        int i;
        for (i = 0; i < 3; i++)
            if (!(fabs(job.affine.offset_nT[i]) / NT_PER_MILLIGAUSS <= ARDUPILOT_OFFSETS_MAX_MG)) {
                cli_warning("offsets beyond %.0f mG: ArduPilot's pre-arm check refuses them "
                            "unless COMPASS_OFFS_MAX is raised",
                            ARDUPILOT_OFFSETS_MAX_MG);
                break;
            }
    }

    inputs[0] = cal_path;
    inputs[1] = NULL;
    if (outfile_open(&out, output, cli_get(self, args, "--force") != NULL, inputs, message,
                     sizeof message) < 0) {
        cli_error("%s", message);
        return CLI_FAILURE;
    }
    rc = 0;
    switch ((enum export_format)format) {
    case FORMAT_ARDUPILOT:
        write_ardupilot(out.fp, &job);
        break;
    case FORMAT_PX4:
        write_px4(out.fp, &job);
        break;
    case FORMAT_MATLAB:
        write_matlab(out.fp, &job);
        break;
    case FORMAT_C_HEADER:
        write_c_header(out.fp, &job);
        break;
    case FORMAT_JSON:
        rc = write_json(out.fp, &job);
        break;
    }
    if (rc < 0 || ferror(out.fp)) {
        cli_error("%s: write error", out.to_stdout ? "<stdout>" : output);
        outfile_abort(&out);
        return CLI_FAILURE;
    }
    if (outfile_commit(&out, message, sizeof message) < 0) {
        cli_error("%s", message);
        return CLI_FAILURE;
    }
    return CLI_OK;
}

static const cli_option export_options[] = {
    {"--cal", "FILE", "the calibration file (from 'fluxcal-cli fit --output')"},
    {"--format", "NAME", "ardupilot, px4, matlab, c-header or json"},
    {"--output", "FILE", "where to write it, - for standard output (default -)"},
    {"--force", NULL, "replace FILE if it exists (never the calibration)"},
    {"--instance", "N", "ardupilot: compass 1-3 (default 1); px4: CAL_MAG0-3 (default 0)"},
    {"--system-id", "N", "px4: the vehicle id in the parameter file (default 1)"},
    {"--name", "IDENT", "c-header: the prefix of its names (default fluxcal_cal)"},
    {NULL, NULL, NULL}};

const cli_command cli_cmd_export = {
    "export",
    "write a calibration in another tool's parameters",
    "--cal FILE --format NAME [--output FILE|-]",
    "Writes the calibration in the parameters, units and sign conventions of the\n"
    "tool the sensor lives in (docs/formats.md has the equations):\n"
    "  ardupilot  a Mission Planner parameter file: COMPASS_OFS_* (milligauss),\n"
    "             COMPASS_DIA_*, COMPASS_ODI_*, COMPASS_SCALE\n"
    "  px4        a QGroundControl parameter file: CAL_MAGn_?OFF (gauss),\n"
    "             CAL_MAGn_?SCALE, CAL_MAGn_?ODIAG\n"
    "  matlab     A, b and expmfs as magcal returns them (microtesla)\n"
    "  c-header   the offset, the matrix and a correct() function, in nT\n"
    "  json       the affine map, its symmetric factor and the rotation between\n"
    "ArduPilot, PX4 and magcal take a symmetric matrix: the correction is split\n"
    "into a rotation and a symmetric part, and the rotation (a fraction of a\n"
    "degree for a real sensor, given in the file's comment) is dropped. Moduli\n"
    "and the angles between fields are unchanged; the frame turns by it.",
    export_options,
    0,
    run_export};
