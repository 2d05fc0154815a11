/* SPDX-License-Identifier: GPL-3.0-or-later */
/* apply: correct a sample file with a calibration, one line at a time in
 * constant memory. bx, by, bz are replaced by the corrected field at full
 * precision; every other column, comment and blank line passes through as
 * written. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#include "cli.h"
#include "numtext.h"
#include "outfile.h"
#include "rows.h"
#include "samples.h"

/* What every row's correction needs, read by all the threads. */
typedef struct apply_job {
    const fluxcal_calibration *cal;
    const char *cal_path;
    const sample_reader *reader;
    double out_unit_nT;
    double temperature;          /* --temperature, for a file without a temp column */
    const char *nothing_written; /* " Nothing written", or "" for standard output */
    FILE *out;
    const char *output_name;
    fluxcal_readings_check seen; /* the rows written so far, in order */
    int ned;                     /* --ned: bn, be, bd after the row, from its attitude */
    int first; /* the corrected magnetometer's bx column: COL_BX, COL_BX2, COL_BX3 */
    /* --ned with a lag: every row's time and attitude, read before; the
     * attitude at a row's time less the lag lies between rows. With
     * --attitude, the log's, on the rows' clock; a row whose attitude would
     * be bridged across a gap longer than track_gap gets none. */
    size_t track_n;
    double *track_t, *track_q;
    double track_gap;
    double track_offset; /* the log's clock plus this is the rows' */
} apply_job;

/* One chunk's corrected lines, until they are written in order. */
typedef struct apply_slot {
    char *text;
    size_t length, capacity;
    fluxcal_readings_check seen; /* its rows' */
} apply_slot;

static int reserve(apply_slot *slot, size_t more)
{
    if (slot->length + more > slot->capacity) {
        size_t capacity = 2 * (slot->length + more);
        char *bigger = realloc(slot->text, capacity);
        if (bigger == NULL)
            return -1;
        slot->text = bigger;
        slot->capacity = capacity;
    }
    return 0;
}

/* The corrected row, or the line as it was, into the slot. */
/* A row's attitude as a quaternion: its own, or its roll, pitch, yaw's
 * (the reader has checked their ranges). */
static void row_attitude(const sample_reader *reader, const sample_item *item, double q[4])
{
    if (sample_reader_attitude(reader) == 4)
        memcpy(q, item->value + COL_QW, 4 * sizeof *q);
    else
        fluxcal_quaternions_from_euler_deg(1, item->value + COL_ROLL, q);
}

static int correct_line(void *context, void *slot_memory, const sample_item *item, char *reason)
{
    const apply_job *job = context;
    const sample_reader *reader = job->reader;
    const fluxcal_calibration *cal = job->cal;
    apply_slot *slot = slot_memory;
    double u[3], body[3];
    size_t i, n;
    char *p;
    if (reserve(slot, item->length + 6 * NUM_TEXT_MAX + 6) < 0) {
        snprintf(reason, SAMPLE_REASON_MAX, "out of memory");
        return -1;
    }
    p = slot->text + slot->length;
    if (item->kind == SAMPLE_CUT) /* not a reading: not corrected, not written */
        return 0;
    if (item->kind != SAMPLE_ROW) {
        memcpy(p, item->text, item->length);
        p[item->length] = '\n';
        slot->length += item->length + 1;
        return 0;
    }
    {
        double t = reader->column[COL_TEMP] >= 0 ? item->value[COL_TEMP] : job->temperature;
        fluxcal_calibration_check_readings(cal, 1, item->value + job->first,
                                           fluxcal_calibration_needs_temperature(cal) ? &t : NULL,
                                           &slot->seen);
        if (fluxcal_calibration_correct_n(cal, 1, item->value + job->first,
                                          fluxcal_calibration_needs_temperature(cal) ? &t : NULL,
                                          u) != FLUXCAL_OK) {
            snprintf(reason, SAMPLE_REASON_MAX,
                     "at %g degC the calibration's temperature terms are no model (a scale "
                     "factor not positive): is %s for this range?%s",
                     t, job->cal_path, job->nothing_written);
            return -1;
        }
    }
    for (i = 0; i < 3; i++)
        if (!sample_value_ok(COL_BX + (int)i, u[i])) {
            snprintf(reason, SAMPLE_REASON_MAX,
                     "the corrected field (%g, %g, %g nT) is beyond what a sample file holds "
                     "(|b| <= 1e9 nT): is %s this sensor's calibration?%s",
                     u[0], u[1], u[2], job->cal_path, job->nothing_written);
            return -1;
        }
    memcpy(body, u, sizeof body);
    if (reader->iaga_hdz) /* H and D again, as the header names them */
        sample_xy_to_hd(&u[0], &u[1]);
    for (i = 0; i < reader->columns; i++) {
        int k;
        if (i > 0)
            *p++ = reader->separator;
        for (k = 0; k < 3; k++)
            if (reader->column[job->first + k] == (int)i)
                break;
        if (k < 3) {
            size_t written =
                num_format(job->out_unit_nT == 1.0 ? u[k] : u[k] / job->out_unit_nT, p);
            char *point = item->flags & SAMPLE_DECIMAL_COMMA ? memchr(p, '.', written) : NULL;
            if (point != NULL) /* the row's own way of writing numbers */
                *point = ',';
            p += written;
        } else {
            const char *field = sample_field_text(item, i, &n);
            memcpy(p, field, n);
            p += n;
        }
    }
    if (job->ned) {
        double t = item->value[COL_T] - job->track_offset, q[4], n_e_d[3];
        int rc;
        if (job->track_n > 0)
            rc = fluxcal_calibration_to_ned(cal, 1, body, &t, job->track_n, job->track_t,
                                            job->track_q, job->track_gap, n_e_d);
        else {
            row_attitude(reader, item, q);
            rc = fluxcal_calibration_to_ned(cal, 1, body, NULL, 1, NULL, q, HUGE_VAL, n_e_d);
        }
        if (rc != FLUXCAL_OK) {
            snprintf(reason, SAMPLE_REASON_MAX, "the attitude is not a rotation");
            return -1;
        }
        /* a row whose attitude the track does not hold gets none */
        for (i = 0; i < 3; i++) {
            *p++ = reader->separator;
            if (!isnan(n_e_d[i]))
                p +=
                    num_format(job->out_unit_nT == 1.0 ? n_e_d[i] : n_e_d[i] / job->out_unit_nT, p);
        }
    }
    *p++ = '\n';
    slot->length = (size_t)(p - slot->text);
    return 0;
}

static int write_chunk(void *context, void *slot_memory, unsigned long first_line, char *message)
{
    apply_job *job = context;
    apply_slot *slot = slot_memory;
    size_t length = slot->length;
    (void)first_line;
    slot->length = 0;
    fluxcal_readings_check_add(&job->seen, &slot->seen);
    fluxcal_readings_check_init(&slot->seen, FLUXCAL_READINGS_CHECK_VERSION);
    if (length > 0 && fwrite(slot->text, 1, length, job->out) != length) {
        snprintf(message, SAMPLE_ROWS_MESSAGE_MAX, "%s: write error", job->output_name);
        return -1;
    }
    return 0;
}

static int write_line(FILE *out, const char *text, size_t length)
{
    if (fwrite(text, 1, length, out) != length || putc('\n', out) == EOF)
        return -1;
    return 0;
}

/* The comment line naming the calibration, before the header (or the first
 * row of a file without one), with the unit when it is not nT. */
static void write_applied(FILE *out, const char *cal_path, const fluxcal_calibration *cal,
                          double unit_nT, const char *unit)
{
    fputs("# fluxcal_applied: ", out);
    cli_write_comment_text(out, cal_path);
    fprintf(out, " (%s calibration, fluxcal %s", fluxcal_method_name(cal->method),
            fluxcal_version_string());
    if (cal->kind == FLUXCAL_KIND_VECTOR)
        fputs(cal->reference == FLUXCAL_REFERENCE_ATTITUDE ? "; bx, by, bz in the body frame"
                                                           : "; bx, by, bz in the reference frame",
              out);
    if (unit_nT != 1.0) {
        fputs("; bx, by, bz in ", out);
        cli_write_comment_text(out, unit);
    }
    fputs(")\n", out);
}

/* Say how the input was read when it was not fluxcal's own form. */
/* The comment write_applied() puts in what apply writes. */
static int applied_before(const sample_item *item)
{
    static const char mark[] = "# fluxcal_applied:";
    return item->length >= sizeof mark - 1 && memcmp(item->text, mark, sizeof mark - 1) == 0;
}

/* --ned needs a calibration against the attitude and readings that carry
 * theirs (or a log of it); 1, or 0 after saying why. */
static int ned_possible(const fluxcal_calibration *cal, const char *cal_path,
                        const sample_reader *reader, int log)
{
    if (cal->reference != FLUXCAL_REFERENCE_ATTITUDE) {
        cli_error("--ned: %s is not an attitude-aided calibration (its corrected field is not in "
                  "a body frame to turn into NED)",
                  cal_path);
        return 0;
    }
    if (log && reader->column[COL_T] < 0) {
        cli_error("--attitude: %s has no t column to join the attitude log by", reader->name);
        return 0;
    }
    if (!log && sample_reader_attitude(reader) == 0) {
        cli_error("--ned: %s has no attitude (qw, qx, qy, qz or roll, pitch, yaw) to turn the "
                  "field into NED with",
                  reader->name);
        return 0;
    }
    return 1;
}

/* --ned on a calibration whose readings lag the attitude: the file's times
 * and attitudes, read once before (input is a file: standard input is
 * refused before). 0, or -1 after saying why. */
static int read_track(apply_job *job, const char *input, const sample_format *format)
{
    sample_reader r;
    sample_item item;
    sample_kind kind;
    size_t capacity = 0;
    FILE *fp;
    int ok = 1;
    if ((fp = cli_open_input(input)) == NULL)
        return -1;
    if (sample_reader_init_format(&r, fp, input, format) < 0) {
        cli_error("%s", r.message);
        cli_close_input(fp);
        return -1;
    }
    while (ok && (kind = sample_reader_next(&r, &item)) != SAMPLE_END && kind != SAMPLE_ERROR) {
        double *t, *q;
        if (kind != SAMPLE_ROW)
            continue;
        if (r.column[COL_T] < 0) {
            cli_error("--ned: %s has no t column: its readings lag the attitude by %g s, taken "
                      "over the rows' times",
                      r.name, job->cal->lag_s);
            ok = 0;
            break;
        }
        if (job->track_n > 0 && !(item.value[COL_T] > job->track_t[job->track_n - 1])) {
            cli_error("%s:%lu: t does not rise: the attitude at t less the lag is taken "
                      "between rows",
                      r.name, r.line);
            ok = 0;
            break;
        }
        if (job->track_n == capacity) {
            capacity = 2 * capacity + 1024;
            t = realloc(job->track_t, capacity * sizeof *t);
            if (t != NULL)
                job->track_t = t;
            q = realloc(job->track_q, 4 * capacity * sizeof *q);
            if (q != NULL)
                job->track_q = q;
            if (t == NULL || q == NULL) {
                cli_error("out of memory");
                ok = 0;
                break;
            }
        }
        job->track_t[job->track_n] = item.value[COL_T];
        row_attitude(&r, &item, job->track_q + 4 * job->track_n);
        job->track_n++;
    }
    if (ok && kind == SAMPLE_ERROR) {
        cli_error("%s", r.message);
        ok = 0;
    }
    sample_reader_free(&r);
    cli_close_input(fp);
    if (ok && job->track_n < 2) {
        cli_error("--ned: %s has fewer than two rows to take the lagged attitude between", input);
        ok = 0;
    }
    return ok ? 0 : -1;
}

/* The library's words on the readings just corrected; 0 when --strict
 * makes them a refusal. */
static int readings_fit(const fluxcal_calibration *cal, const fluxcal_readings_check *seen,
                        int strict, const char *nothing_written)
{
    size_t i, count = fluxcal_readings_warning_count(cal, seen), needed;
    char words[1024];
    for (i = 0; i < count; i++) {
        fluxcal_readings_warning(cal, seen, i, words, sizeof words, &needed);
        if (strict)
            cli_error("%s (--strict).%s", words, i + 1 == count ? nothing_written : "");
        else
            cli_warning("%s", words);
    }
    return !(strict && count > 0);
}

static void note_layout(const sample_reader *reader, char *layout, size_t size)
{
    sample_reader_describe(reader, layout, size);
    cli_note_layout(reader->name, layout);
}

/* A calibration with temperature terms needs each reading's temperature:
 * the file's temp column, or --temperature. 0 after saying so. */
static int temperature_known(const fluxcal_calibration *cal, const char *cal_path,
                             const sample_reader *reader, int have_temperature)
{
    if (!fluxcal_calibration_needs_temperature(cal) || reader->column[COL_TEMP] >= 0 ||
        have_temperature)
        return 1;
    cli_error("%s has temperature terms (around %g degC); %s has no temp column: give "
              "--temperature C for all its readings",
              cal_path, cal->t0_C, reader->name);
    return 0;
}

static int run_apply(const cli_command *self, const cli_args *args)
{
    const char *cal_path = cli_get(self, args, "--cal");
    const char *output = cli_get(self, args, "--output");
    const char *input = args->n_positional > 0 ? args->positional[0] : "-";
    const char *inputs[4], *unit_name, *output_unit = cli_get(self, args, "--output-unit");
    const char *attitude_path = cli_get(self, args, "--attitude");
    double attitude_offset = 0.0;
    int have_attitude_offset;
    char message[768], layout[200];
    sample_format format;
    const char *out_unit_name;
    fluxcal_calibration cal;
    sample_reader reader;
    sample_item item;
    apply_job job;
    apply_slot slots[2 * SAMPLE_ROWS_MAX_THREADS];
    sample_rows_consumer rows;
    sample_rows_options options;
    outfile out;
    FILE *fp;
    int status = CLI_FAILURE, have_temperature, threads, rc;
    size_t i;

    memset(slots, 0, sizeof slots);
    memset(&job, 0, sizeof job);
    fluxcal_readings_check_init(&job.seen, FLUXCAL_READINGS_CHECK_VERSION);
    for (i = 0; i < sizeof slots / sizeof slots[0]; i++)
        fluxcal_readings_check_init(&slots[i].seen, FLUXCAL_READINGS_CHECK_VERSION);
    if (cal_path == NULL)
        return cli_usage_error(self, "--cal FILE is required");
    if ((have_temperature = cli_get_number(self, args, "--temperature", &job.temperature)) < 0 ||
        (have_attitude_offset = cli_get_number(self, args, "--attitude-offset", &attitude_offset)) <
            0 ||
        (threads = cli_threads(self, args)) < 0)
        return CLI_USAGE;
    if (have_attitude_offset && attitude_path == NULL)
        return cli_usage_error(self, "--attitude-offset applies to --attitude FILE: give it");
    if (have_temperature && !sample_value_ok(COL_TEMP, job.temperature))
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
    if (cli_load_calibration(cal_path, &cal) != CLI_OK)
        return CLI_FAILURE;
    /* the log's clock offset the fit took, unless given */
    if (attitude_path != NULL && !have_attitude_offset && cal.attitude_log.used)
        attitude_offset = cal.attitude_log.offset_s;
    job.cal = &cal;
    job.cal_path = cal_path;
    /* (before a byte is written) */
    if (cli_get(self, args, "--ned") != NULL && cal.has_lag && cal.lag_s != 0.0 &&
        strcmp(input, "-") == 0) {
        cli_error("--ned: %s's readings lag the attitude by %g s, which needs the attitude "
                  "between rows: give a file, not standard input, to read it twice",
                  cal_path, cal.lag_s);
        return CLI_FAILURE;
    }
    /* The samples are in the calibration's unit unless --unit says otherwise;
     * the output in the input's unless --output-unit does. */
    if (cli_get(self, args, "--unit") == NULL && cli_get(self, args, "--unit-nT") == NULL) {
        format.unit_nT = cal.unit_nT > 0.0 ? cal.unit_nT : 1.0;
        unit_name = cal.unit;
    }
    job.out_unit_nT = output_unit != NULL ? sample_unit_nT(output_unit) : format.unit_nT;
    out_unit_name = output_unit != NULL ? output_unit : unit_name;
    fp = cli_open_input(input);
    if (fp == NULL)
        return CLI_FAILURE;
    inputs[0] = input;
    inputs[1] = cal_path;
    inputs[2] = attitude_path;
    inputs[3] = NULL;
    if (sample_reader_init_format(&reader, fp, input, &format) < 0) {
        cli_error("%s", reader.message);
        cli_close_input(fp);
        return CLI_FAILURE;
    }
    if ((rc = outfile_open(&out, output, cli_get(self, args, "--force") != NULL, inputs, message,
                           sizeof message)) < 0) {
        cli_outfile_error(rc, message);
        sample_reader_free(&reader);
        cli_close_input(fp);
        return CLI_FAILURE;
    }
    job.ned = cli_get(self, args, "--ned") != NULL;
    job.track_gap = HUGE_VAL;
    if (attitude_path != NULL && !job.ned) {
        cli_usage_error(self, "--attitude gives --ned its attitude: give --ned");
        status = CLI_USAGE;
        goto fail;
    }
    job.first = COL_BX;
    if (cli_get(self, args, "--sensor") != NULL) {
        const char *which = cli_get(self, args, "--sensor");
        if (strcmp(which, "1") != 0 && strcmp(which, "2") != 0 && strcmp(which, "3") != 0) {
            cli_usage_error(self,
                            "--sensor is 1 (bx, by, bz), 2 (bx2, by2, bz2) or 3 (bx3, by3, bz3), "
                            "not '%s'",
                            which);
            status = CLI_USAGE;
            goto fail;
        }
        job.first = which[0] == '2' ? COL_BX2 : which[0] == '3' ? COL_BX3 : COL_BX;
    }
    job.cal = &cal;
    job.cal_path = cal_path;
    job.reader = &reader;
    job.nothing_written = out.to_stdout ? "" : " Nothing written";
    job.out = out.fp;
    job.output_name = out.to_stdout ? "<stdout>" : output;
    setvbuf(out.fp, NULL, _IOFBF, 1u << 16);
    /* Up to the header, or a header-less file's first row, in order: the
     * comment naming the calibration goes before either. */
    while (!reader.header_seen) {
        sample_kind kind = sample_reader_next(&reader, &item);
        if (cli_stop_signal)
            goto interrupted;
        if (kind == SAMPLE_CUT) /* a header-less file's only row: no samples */
            kind = sample_reader_end(&reader);
        if (kind == SAMPLE_ERROR) {
            cli_error("%s", reader.message);
            goto fail;
        }
        if (kind == SAMPLE_COMMENT && applied_before(&item) &&
            cli_get(self, args, "--reapply") == NULL) {
            cli_error("%s:%lu: these readings were corrected already (%.*s); correcting them "
                      "again corrupts them. Give the raw readings, or --reapply if this is "
                      "meant.%s",
                      reader.name, reader.line, (int)item.length, item.text, job.nothing_written);
            goto fail;
        }
        if (kind == SAMPLE_COMMENT || kind == SAMPLE_BLANK) {
            if (write_line(out.fp, item.text, item.length) < 0)
                goto write_error;
            continue;
        }
        if (!temperature_known(&cal, cal_path, &reader, have_temperature))
            goto fail;
        note_layout(&reader, layout, sizeof layout);
        if (output_unit == NULL && sample_reader_unit_name(&reader) != NULL) {
            /* written back in the unit the names say, as they still say it */
            job.out_unit_nT = reader.format.unit_nT;
            out_unit_name = sample_reader_unit_name(&reader);
        }
        if (job.ned && !ned_possible(&cal, cal_path, &reader, attitude_path != NULL))
            goto fail;
        if (job.first != COL_BX &&
            (reader.column[job.first] < 0 || reader.column[job.first + 1] < 0 ||
             reader.column[job.first + 2] < 0)) {
            cli_error("--sensor %s: %s has no %s magnetometer (%s)",
                      job.first == COL_BX2 ? "2" : "3", reader.name,
                      job.first == COL_BX2 ? "second" : "third",
                      job.first == COL_BX2 ? "bx2, by2, bz2" : "bx3, by3, bz3");
            goto fail;
        }
        if (attitude_path != NULL) {
            sample_format log_format;
            sample_format_init(&log_format);
            log_format.attitude_log = 1;
            if (read_track(&job, attitude_path, &log_format) < 0)
                goto fail;
            job.track_offset = attitude_offset;
            job.track_gap = cal.attitude_log.used && cal.attitude_log.max_gap_s > 0.0
                                ? cal.attitude_log.max_gap_s
                                : 1.0;
        } else if (job.ned && cal.has_lag && cal.lag_s != 0.0 &&
                   read_track(&job, input, &format) < 0)
            goto fail;
        write_applied(out.fp, cal_path, &cal, job.out_unit_nT, out_unit_name);
        if (kind == SAMPLE_HEADER) {
            const char names[] = {reader.separator, 'b', 'n', reader.separator, 'b', 'e',
                                  reader.separator, 'b', 'd'};
            if (fwrite(item.text, 1, item.length, out.fp) != item.length ||
                (job.ned && fwrite(names, 1, sizeof names, out.fp) != sizeof names) ||
                putc('\n', out.fp) == EOF)
                goto write_error;
        } else {
            char reason[SAMPLE_REASON_MAX];
            if (correct_line(&job, &slots[0], &item, reason) < 0) {
                cli_error("%s:%lu: %s", reader.name, reader.line, reason);
                goto fail;
            }
            if (write_chunk(&job, &slots[0], reader.line, message) < 0) {
                cli_error("%s", message);
                goto fail;
            }
        }
    }
    options.threads = threads;
    options.chunk_size = 0;
    options.stop = &cli_stop_signal;
    sample_rows_consumer_init(&rows, &job, correct_line, write_chunk, slots, sizeof slots[0],
                              &options);
    switch (sample_rows_run(&reader, &rows)) {
    case SAMPLE_ROWS_DONE:
        break;
    case SAMPLE_ROWS_STOPPED:
        goto interrupted;
    case SAMPLE_ROWS_FAILED:
        cli_error("%s", reader.message);
        goto fail;
    }
    if (!readings_fit(&cal, &job.seen, cli_get(self, args, "--strict") != NULL,
                      job.nothing_written))
        goto fail;
    if (reader.cut_line > 0) {
        sample_say_cut(reader.name, reader.cut_line, reader.cut_text, message, sizeof message);
        cli_warning("%s", message);
    }
    if ((rc = outfile_commit(&out, message, sizeof message)) < 0) {
        cli_outfile_error(rc, message);
        out.fp = NULL;
        goto fail;
    }
    status = CLI_OK;
    goto cleanup;
interrupted:
    /* as Ctrl-C ends every command: the output does not appear */
    cli_error("interrupted (%s); %s", cli_signal_name(cli_stop_signal),
              out.to_stdout ? "standard output has the rows before it" : "nothing written");
    goto fail;
write_error:
    cli_error("%s: write error", job.output_name);
fail:
    outfile_abort(&out);
cleanup:
    for (i = 0; i < sizeof slots / sizeof slots[0]; i++)
        free(slots[i].text);
    free(job.track_t);
    free(job.track_q);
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
    {"--strict", NULL,
     "refuse (exit 1, FILE not written) where apply would warn: readings outside the "
     "temperatures the calibration was fitted over, or not of the size it was fitted on, "
     "a last line without a line end"},
    {"--sensor", "N",
     "the magnetometer corrected: 1 (bx, by, bz; default), 2 (bx2, by2, bz2) or 3 (bx3, by3, "
     "bz3); the others' columns are copied as they are"},
    {"--attitude", "FILE",
     "with --ned: the attitude from a log of its own (t and qw,qx,qy,qz or roll,pitch,yaw), "
     "as fit --attitude takes it; rows it does not cover get empty bn, be, bd"},
    {"--attitude-offset", "SEC",
     "the attitude log's clock plus SEC is the rows' (default: the calibration's)"},
    {"--ned", NULL,
     "for an attitude-aided calibration: also write the field in NED (columns bn, be, bd "
     "after the row's), turned by each row's attitude"},
    {"--reapply", NULL,
     "correct readings that apply wrote already (they carry # fluxcal_applied:)"},
    {"--temperature", "C",
     "for a calibration with temperature terms: the readings' temperature, degC, when the "
     "file has no temp column"},
    CLI_THREADS_OPTION,
    {NULL, NULL, NULL}};

const cli_command cli_cmd_apply = {
    "apply",
    "correct a sample file with a calibration",
    "--cal FILE [INPUT|-] [--output FILE|-] [--unit U] [--output-unit U]\n"
    "                   [--sensor 1|2|3] [--ned [--attitude FILE [--attitude-offset SEC]]]",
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
