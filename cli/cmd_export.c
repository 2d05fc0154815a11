/* SPDX-License-Identifier: GPL-3.0-or-later */
/* export: a calibration in the parameters of the tool the sensor lives in
 * (docs/formats.md). libfluxcal-file writes every format and words what it
 * cannot carry; this file reads the options and publishes the text. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#include "cli.h"
#include "outfile.h"
#include "textout.h"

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

/* The options, in the command line's words when they are wrong. CLI_OK or
 * CLI_USAGE. */
static int read_options(const cli_command *self, const cli_args *args, fluxcal_export_options *o)
{
    const char *format = cli_get(self, args, "--format");
    long instance = 0, system_id = 0;
    int given, system_id_given, format_index, per_vehicle;
    fluxcal_export_options_init(o, FLUXCAL_EXPORT_OPTIONS_VERSION);
    if (format == NULL)
        return cli_usage_error(self, "--format is required (ardupilot, px4, matlab, c-header "
                                     "or json)");
    for (format_index = 0; fluxcal_export_format(format_index) != NULL; format_index++)
        if (strcmp(format, fluxcal_export_format(format_index)) == 0)
            break;
    if (fluxcal_export_format(format_index) == NULL)
        return cli_usage_error(
            self, "--format %s: not one of ardupilot, px4, matlab, c-header, json", format);
    o->format = format;
    per_vehicle = strcmp(format, "ardupilot") == 0 || strcmp(format, "px4") == 0;
    given =
        whole_option(self, args, "--instance", strcmp(format, "px4") == 0 ? 0 : 1, 3, &instance);
    system_id_given = given < 0 ? 0 : whole_option(self, args, "--system-id", 1, 255, &system_id);
    if (given < 0 || system_id_given < 0)
        return CLI_USAGE;
    if (given && !per_vehicle)
        return cli_usage_error(self, "--instance applies to ardupilot and px4 only");
    if (given)
        o->instance = (int)instance;
    if (system_id_given && strcmp(format, "px4") != 0)
        return cli_usage_error(self, "--system-id applies to px4 only");
    if (system_id_given)
        o->system_id = (int)system_id;
    o->name = cli_get(self, args, "--name");
    if (o->name != NULL && strcmp(format, "c-header") != 0)
        return cli_usage_error(self, "--name applies to c-header only");
    if (o->name != NULL && !text_is_identifier(o->name, FLUXCAL_EXPORT_NAME_MAX))
        return cli_usage_error(self,
                               "--name %s: not a C identifier of at most %d characters "
                               "(letters, digits, '_', not starting with a digit)",
                               o->name, FLUXCAL_EXPORT_NAME_MAX);
    return CLI_OK;
}

/* The export's text (malloc'd) and its warnings said; NULL after saying why. */
static char *export_text(const fluxcal_calibration *cal, const fluxcal_export_options *o)
{
    size_t needed = 0, i, count = fluxcal_export_warning_count(cal, o);
    char words[1024], *text;
    int rc = fluxcal_calibration_export(cal, o, NULL, 0, &needed);
    if (rc != FLUXCAL_ERR_BUFFER_TOO_SMALL) {
        cli_error("%s: %s", o->source, fluxcal_strerror(rc));
        return NULL;
    }
    text = malloc(needed);
    if (text == NULL || fluxcal_calibration_export(cal, o, text, needed, &needed) != FLUXCAL_OK) {
        cli_error("out of memory");
        free(text);
        return NULL;
    }
    for (i = 0; i < count; i++) {
        fluxcal_export_warning(cal, o, i, words, sizeof words, &needed);
        cli_warning("%s", words);
    }
    return text;
}

static int run_export(const cli_command *self, const cli_args *args)
{
    const char *cal_path = cli_get(self, args, "--cal");
    const char *output = cli_get(self, args, "--output");
    const char *inputs[2] = {cal_path, NULL};
    char message[768], *text;
    fluxcal_export_options options;
    fluxcal_calibration cal;
    outfile out;
    int rc;

    if (cal_path == NULL)
        return cli_usage_error(self, "--cal FILE is required");
    if (read_options(self, args, &options) != CLI_OK)
        return CLI_USAGE;
    options.source = cal_path;
    if (output == NULL)
        output = "-";
    if (cli_load_calibration(cal_path, &cal) != CLI_OK ||
        (text = export_text(&cal, &options)) == NULL)
        return CLI_FAILURE;
    if ((rc = outfile_open(&out, output, cli_get(self, args, "--force") != NULL, inputs, message,
                           sizeof message)) < 0) {
        free(text);
        return cli_outfile_error(rc, message);
    }
    rc = fputs(text, out.fp) == EOF || ferror(out.fp);
    free(text);
    if (rc) {
        cli_error("%s: write error", out.to_stdout ? "<stdout>" : output);
        outfile_abort(&out);
        return CLI_FAILURE;
    }
    if (cli_stop_signal) {
        cli_error("interrupted (%s); nothing written", cli_signal_name(cli_stop_signal));
        outfile_abort(&out);
        return CLI_FAILURE;
    }
    if ((rc = outfile_commit(&out, message, sizeof message)) < 0)
        return cli_outfile_error(rc, message);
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
