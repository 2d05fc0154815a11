/* SPDX-License-Identifier: GPL-3.0-or-later */
/* apply: correct a sample file with a calibration, one line at a time in
 * constant memory. bx, by, bz are replaced by the corrected field at full
 * precision; every other column, comment and blank line passes through as
 * written. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#include "calfile.h"
#include "cli.h"
#include "numtext.h"
#include "outfile.h"
#include "samples.h"

typedef struct line_buffer {
    char *data;
    size_t capacity;
} line_buffer;

static char *reserve(line_buffer *b, size_t size)
{
    if (size > b->capacity) {
        char *bigger = realloc(b->data, size);
        if (bigger == NULL)
            return NULL;
        b->data = bigger;
        b->capacity = size;
    }
    return b->data;
}

static int write_line(FILE *out, const char *text, size_t length)
{
    if (fwrite(text, 1, length, out) != length || putc('\n', out) == EOF)
        return -1;
    return 0;
}

/* The comment line naming the calibration, before the header (or the first
 * row of a file without one), with the unit when it is not nT. */
static void write_applied(FILE *out, const char *cal_path, const calibration *cal, double unit_nT,
                          const char *unit)
{
    fputs("# fluxcal_applied: ", out);
    cli_write_comment_text(out, cal_path);
    fprintf(out, " (%s calibration, fluxcal %s", cal->method, fluxcal_version_string());
    if (unit_nT != 1.0) {
        fputs("; bx, by, bz in ", out);
        cli_write_comment_text(out, unit);
    }
    fputs(")\n", out);
}

/* Say how the input was read when it was not fluxcal's own form. */
static void note_layout(const sample_reader *reader, char *layout, size_t size)
{
    sample_reader_describe(reader, layout, size);
    cli_note_layout(reader->name, layout);
}

/* A calibration with temperature terms needs each reading's temperature:
 * the file's temp column, or --temperature. 0 after saying so. */
static int temperature_known(const calibration *cal, const char *cal_path,
                             const sample_reader *reader, int have_temperature)
{
    if (!cal->has_thermal || reader->column[COL_TEMP] >= 0 || have_temperature)
        return 1;
    cli_error("%s has temperature terms (around %g degC); %s has no temp column: give "
              "--temperature C for all its readings",
              cal_path, cal->thermal.t0_C, reader->name);
    return 0;
}

static int run_apply(const cli_command *self, const cli_args *args)
{
    const char *cal_path = cli_get(self, args, "--cal");
    const char *output = cli_get(self, args, "--output");
    const char *input = args->n_positional > 0 ? args->positional[0] : "-";
    const char *inputs[3], *unit_name, *output_unit = cli_get(self, args, "--output-unit");
    char message[768], layout[200];
    sample_format format;
    double out_unit_nT;
    const char *out_unit_name;
    int applied_noted = 0;
    calibration cal;
    sample_reader reader;
    sample_item item;
    line_buffer line = {NULL, 0};
    outfile out;
    FILE *fp;
    int status = CLI_FAILURE, done = 0, have_temperature;
    double temperature = 0.0;

    if (cal_path == NULL)
        return cli_usage_error(self, "--cal FILE is required");
    if ((have_temperature = cli_get_number(self, args, "--temperature", &temperature)) < 0)
        return CLI_USAGE;
    if (have_temperature && !sample_value_ok(COL_TEMP, temperature))
        return cli_usage_error(self, "--temperature must be in degC (above -273.15, below 1000)");
    if (cli_sample_format(self, args, &format, &unit_name) < 0)
        return CLI_USAGE;
    if (output_unit != NULL && !(sample_unit_nT(output_unit) > 0.0))
        return cli_usage_error(self, "--output-unit %s: not one of " SAMPLE_UNIT_NAMES,
                               output_unit);
    if (output == NULL)
        output = "-";
    if (strcmp(output, "-") != 0 && strcmp(input, "-") != 0 && strcmp(output, input) == 0) {
        cli_error("%s: refusing to write over an input file", output);
        return CLI_FAILURE;
    }
    if (calfile_load(cal_path, &cal, message, sizeof message) < 0) {
        cli_error("%s", message);
        return CLI_FAILURE;
    }
    /* The samples are in the calibration's unit unless --unit says otherwise;
     * the output in the input's unless --output-unit does. */
    if (cli_get(self, args, "--unit") == NULL && cli_get(self, args, "--unit-nT") == NULL) {
        format.unit_nT = cal.unit_nT > 0.0 ? cal.unit_nT : 1.0;
        unit_name = cal.unit;
    }
    out_unit_nT = output_unit != NULL ? sample_unit_nT(output_unit) : format.unit_nT;
    out_unit_name = output_unit != NULL ? output_unit : unit_name;
    fp = cli_open_input(input);
    if (fp == NULL)
        return CLI_FAILURE;
    inputs[0] = input;
    inputs[1] = cal_path;
    inputs[2] = NULL;
    if (sample_reader_init_format(&reader, fp, input, &format) < 0) {
        cli_error("%s", reader.message);
        cli_close_input(fp);
        return CLI_FAILURE;
    }
    if (outfile_open(&out, output, cli_get(self, args, "--force") != NULL, inputs, message,
                     sizeof message) < 0) {
        cli_error("%s", message);
        sample_reader_free(&reader);
        cli_close_input(fp);
        return CLI_FAILURE;
    }
    setvbuf(out.fp, NULL, _IOFBF, 1u << 16);
    cli_catch_signals();
    while (!done) {
        if (cli_stop_signal) {
            /* as Ctrl-C ends every command: the output does not appear */
            cli_error("interrupted (%s); %s", cli_signal_name(cli_stop_signal),
                      out.to_stdout ? "standard output has the rows before it" : "nothing written");
            goto fail;
        }
        sample_kind kind = sample_reader_next(&reader, &item);
        switch (kind) {
        case SAMPLE_COMMENT:
        case SAMPLE_BLANK:
            if (write_line(out.fp, item.text, item.length) < 0)
                goto write_error;
            break;
        case SAMPLE_HEADER:
            if (!temperature_known(&cal, cal_path, &reader, have_temperature))
                goto fail;
            note_layout(&reader, layout, sizeof layout);
            write_applied(out.fp, cal_path, &cal, out_unit_nT, out_unit_name);
            applied_noted = 1;
            if (write_line(out.fp, item.text, item.length) < 0)
                goto write_error;
            break;
        case SAMPLE_ROW: {
            double u[3];
            size_t i, n, length = 0;
            char *p = reserve(&line, item.length + 3 * NUM_TEXT_MAX + 3);
            if (!applied_noted && !temperature_known(&cal, cal_path, &reader, have_temperature))
                goto fail;
            if (!applied_noted) { /* no header: before the first row */
                note_layout(&reader, layout, sizeof layout);
                write_applied(out.fp, cal_path, &cal, out_unit_nT, out_unit_name);
                applied_noted = 1;
            }
            if (p == NULL) {
                cli_error("out of memory");
                goto fail;
            }
            if (cal.has_thermal) {
                double t = reader.column[COL_TEMP] >= 0 ? item.value[COL_TEMP] : temperature;
                if (fluxcal_thermal_correct_n(&cal.thermal, 1, item.value, &t, u) != FLUXCAL_OK) {
                    cli_error("%s:%lu: at %g degC the calibration's temperature terms are no "
                              "model (a scale factor not positive): is %s for this range?%s",
                              reader.name, reader.line, t, cal_path,
                              out.to_stdout ? "" : " Nothing written");
                    goto fail;
                }
            } else if (cal.reference == CALFILE_REFERENCE_VECTOR)
                fluxcal_vector_correct_n(&cal.params, cal.rotation, 1, item.value, u);
            else
                fluxcal_correct(&cal.params, item.value, u);
            for (i = 0; i < 3; i++)
                if (!sample_value_ok(COL_BX + (int)i, u[i])) {
                    cli_error("%s:%lu: the corrected field (%g, %g, %g nT) is beyond what a "
                              "sample file holds (|b| <= 1e9 nT): is %s this sensor's "
                              "calibration?%s",
                              reader.name, reader.line, u[0], u[1], u[2], cal_path,
                              out.to_stdout ? "" : " Nothing written");
                    goto fail;
                }
            for (i = 0; i < reader.columns; i++) {
                int k;
                if (i > 0)
                    p[length++] = reader.separator;
                for (k = COL_BX; k <= COL_BZ; k++)
                    if (reader.column[k] == (int)i)
                        break;
                if (k <= COL_BZ) {
                    length +=
                        num_format(out_unit_nT == 1.0 ? u[k] : u[k] / out_unit_nT, p + length);
                } else {
                    const char *field = sample_field_text(&reader, &item, i, &n);
                    memcpy(p + length, field, n);
                    length += n;
                }
            }
            p[length++] = '\n';
            if (fwrite(p, 1, length, out.fp) != length)
                goto write_error;
            break;
        }
        case SAMPLE_END:
            done = 1;
            break;
        case SAMPLE_ERROR:
            if (cli_stop_signal)
                continue; /* the read was cut short by it: said above */
            cli_error("%s", reader.message);
            goto fail;
        }
    }
    if (outfile_commit(&out, message, sizeof message) < 0) {
        cli_error("%s", message);
        out.fp = NULL;
        goto fail;
    }
    status = CLI_OK;
    goto cleanup;
write_error:
    cli_error("%s: write error", out.to_stdout ? "<stdout>" : output);
fail:
    outfile_abort(&out);
cleanup:
    cli_release_signals();
    free(line.data);
    sample_reader_free(&reader);
    cli_close_input(fp);
    return status;
}

static const cli_option apply_options[] = {
    {"--cal", "FILE", "the calibration file (from 'fluxcal-cli fit --output')"},
    {"--output", "FILE",
     "where to write the corrected samples, - for standard output "
     "(default -)"},
    {"--force", NULL, "replace FILE if it exists (never the input)"},
    CLI_SAMPLE_FORMAT_OPTIONS,
    {"--output-unit", "U", "the unit of the corrected bx, by, bz (default: the input's)"},
    {"--temperature", "C",
     "for a calibration with temperature terms: the readings' temperature, degC, when the "
     "file has no temp column"},
    {NULL, NULL, NULL}};

const cli_command cli_cmd_apply = {
    "apply",
    "correct a sample file with a calibration",
    "--cal FILE [INPUT|-] [--output FILE|-] [--unit U] [--output-unit U]",
    "Replaces bx, by, bz in every row with the corrected field, written at full\n"
    "precision (the shortest text that reads back as the same double). Other\n"
    "columns, comment lines and blank lines pass through unchanged; one comment\n"
    "line naming the calibration is added before the header. Streams in constant\n"
    "memory. A bad row stops the run with exit status 1; a FILE output is then\n"
    "not created (standard output has what came before the bad row). The input\n"
    "is read in the calibration's unit (fit --unit) unless --unit says otherwise,\n"
    "in the layouts fit reads, and written in its own separator and unit.",
    apply_options,
    1,
    run_apply};
