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

static int run_apply(const cli_command *self, const cli_args *args)
{
    const char *cal_path = cli_get(self, args, "--cal");
    const char *output = cli_get(self, args, "--output");
    const char *input = args->n_positional > 0 ? args->positional[0] : "-";
    const char *inputs[3];
    char message[768];
    calibration cal;
    sample_reader reader;
    sample_item item;
    line_buffer line = {NULL, 0};
    outfile out;
    FILE *fp;
    int status = CLI_FAILURE, done = 0;

    if (cal_path == NULL)
        return cli_usage_error(self, "--cal FILE is required");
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
    fp = cli_open_input(input);
    if (fp == NULL)
        return CLI_FAILURE;
    inputs[0] = input;
    inputs[1] = cal_path;
    inputs[2] = NULL;
    if (sample_reader_init(&reader, fp, input) < 0) {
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
            fputs("# fluxcal_applied: ", out.fp);
            cli_write_comment_text(out.fp, cal_path);
            fprintf(out.fp, " (%s calibration, fluxcal %s)\n", cal.method,
                    fluxcal_version_string());
            if (write_line(out.fp, item.text, item.length) < 0)
                goto write_error;
            break;
        case SAMPLE_ROW: {
            double u[3];
            size_t i, n, length = 0;
            char *p = reserve(&line, item.length + 3 * NUM_TEXT_MAX + 3);
            if (p == NULL) {
                cli_error("out of memory");
                goto fail;
            }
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
                    p[length++] = ',';
                for (k = COL_BX; k <= COL_BZ; k++)
                    if (reader.column[k] == (int)i)
                        break;
                if (k <= COL_BZ) {
                    length += num_format(u[k], p + length);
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
    {NULL, NULL, NULL}};

const cli_command cli_cmd_apply = {
    "apply",
    "correct a sample file with a calibration",
    "--cal FILE [INPUT|-] [--output FILE|-]",
    "Replaces bx, by, bz in every row with the corrected field, written at full\n"
    "precision (the shortest text that reads back as the same double). Other\n"
    "columns, comment lines and blank lines pass through unchanged; one comment\n"
    "line naming the calibration is added before the header. Streams in constant\n"
    "memory. A bad row stops the run with exit status 1; a FILE output is then\n"
    "not created (standard output has what came before the bad row).",
    apply_options,
    1,
    run_apply};
