/* SPDX-License-Identifier: GPL-3.0-or-later */
/* acquire: readings from a device into a sample file. Rows are flushed as
 * they arrive into FILE.partial-XXXXXX, which becomes FILE when the run
 * ends, whether it ends by count, duration, the device, an error or a
 * signal: whatever was read is kept in a valid file. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <fluxcal/device.h>
#include <fluxcal/fluxcal.h>

#include "cli.h"
#include "numtext.h"
#include "outfile.h"
#include "samples.h"

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Sphere coverage for the progress line, from a bounded sample of the
 * readings (every stride-th; the stride doubles when the store fills) around
 * their running mean, which stands in for the unknown bias. */
#define PROGRESS_KEEP 4096
typedef struct progress {
    int enabled;
    double sum[3];
    size_t seen, kept, stride;
    double kept_raw[3 * PROGRESS_KEEP];
    double started, last_shown;
} progress;

static void progress_add(progress *p, const double b[3])
{
    int k;
    for (k = 0; k < 3; k++)
        p->sum[k] += b[k];
    if (p->seen++ % p->stride == 0) {
        if (p->kept == PROGRESS_KEEP) {
            size_t i;
            for (i = 0; i < PROGRESS_KEEP / 2; i++)
                memcpy(p->kept_raw + 3 * i, p->kept_raw + 6 * i, 3 * sizeof(double));
            p->kept = PROGRESS_KEEP / 2;
            p->stride *= 2;
        }
        memcpy(p->kept_raw + 3 * p->kept++, b, 3 * sizeof(double));
    }
}

static double progress_coverage(const progress *p)
{
    unsigned long long cells = 0;
    size_t i;
    int hit = 0, k;
    double mean[3];
    for (k = 0; k < 3; k++)
        mean[k] = p->seen ? p->sum[k] / (double)p->seen : 0.0;
    for (i = 0; i < p->kept; i++) {
        double d[3];
        int cell;
        for (k = 0; k < 3; k++)
            d[k] = p->kept_raw[3 * i + k] - mean[k];
        cell = fluxcal_coverage_cell(d);
        if (cell >= 0 && !(cells & (1ull << cell))) {
            cells |= 1ull << cell;
            hit++;
        }
    }
    return (double)hit / FLUXCAL_COVERAGE_CELLS;
}

static void progress_show(progress *p, int final)
{
    double t = now_s(), elapsed = t - p->started;
    if (!p->enabled || (!final && t - p->last_shown < 0.25))
        return;
    p->last_shown = t;
    fprintf(stderr, "\racquire: %zu samples, %.1f /s, coverage %.0f %%   ", p->seen,
            elapsed > 0 ? (double)p->seen / elapsed : 0.0, 100.0 * progress_coverage(p));
    if (final)
        fputc('\n', stderr);
    fflush(stderr);
}

/* A batch of readings as the device gives them, in columns. */
#define BATCH 256
typedef struct batch {
    double t_s[BATCH], b_nT[3 * BATCH], ref_nT[BATCH], temperature_C[BATCH];
    double attitude_q[4 * BATCH], accel[3 * BATCH], gyro[3 * BATCH], b2_nT[3 * BATCH];
    unsigned char over_range[BATCH];
} batch;

typedef struct row_columns {
    int ref, temperature, over_range, attitude, accel, gyro, second;
} row_columns;

/* 1 when a sample file can hold the i-th reading (the reader would refuse
 * it otherwise). */
static int row_fits(const batch *b, size_t i, row_columns with)
{
    const double *v = b->b_nT + 3 * i;
    return sample_value_ok(COL_T, b->t_s[i]) && sample_value_ok(COL_BX, v[0]) &&
           sample_value_ok(COL_BY, v[1]) && sample_value_ok(COL_BZ, v[2]) &&
           (!with.ref || sample_value_ok(COL_REF, b->ref_nT[i])) &&
           (!with.temperature || sample_value_ok(COL_TEMP, b->temperature_C[i])) &&
           (!with.attitude || (sample_value_ok(COL_QW, b->attitude_q[4 * i]) &&
                               sample_value_ok(COL_QX, b->attitude_q[4 * i + 1]) &&
                               sample_value_ok(COL_QY, b->attitude_q[4 * i + 2]) &&
                               sample_value_ok(COL_QZ, b->attitude_q[4 * i + 3]))) &&
           (!with.accel || (isfinite(b->accel[3 * i]) && isfinite(b->accel[3 * i + 1]) &&
                            isfinite(b->accel[3 * i + 2]))) &&
           (!with.second || (sample_value_ok(COL_BX2, b->b2_nT[3 * i]) &&
                             sample_value_ok(COL_BY2, b->b2_nT[3 * i + 1]) &&
                             sample_value_ok(COL_BZ2, b->b2_nT[3 * i + 2]))) &&
           (!with.gyro || (sample_value_ok(COL_GX, b->gyro[3 * i]) &&
                           sample_value_ok(COL_GY, b->gyro[3 * i + 1]) &&
                           sample_value_ok(COL_GZ, b->gyro[3 * i + 2])));
}

static int write_row(FILE *fp, const batch *b, size_t i, row_columns with)
{
    char line[19 * NUM_TEXT_MAX + 16], *p = line;
    int k;
    p += num_format(b->t_s[i], p);
    for (k = 0; k < 3; k++) {
        *p++ = ',';
        p += num_format(b->b_nT[3 * i + k], p);
    }
    if (with.ref) {
        *p++ = ',';
        p += num_format(b->ref_nT[i], p);
    }
    if (with.temperature) {
        *p++ = ',';
        p += num_format(b->temperature_C[i], p);
    }
    if (with.over_range) {
        *p++ = ',';
        *p++ = b->over_range[i] ? '1' : '0';
    }
    for (k = 0; with.attitude && k < 4; k++) {
        *p++ = ',';
        p += num_format(b->attitude_q[4 * i + k], p);
    }
    for (k = 0; with.accel && k < 3; k++) {
        *p++ = ',';
        p += num_format(b->accel[3 * i + k], p);
    }
    for (k = 0; with.gyro && k < 3; k++) {
        *p++ = ',';
        p += num_format(b->gyro[3 * i + k], p);
    }
    for (k = 0; with.second && k < 3; k++) {
        *p++ = ',';
        p += num_format(b->b2_nT[3 * i + k], p);
    }
    *p++ = '\n';
    return fwrite(line, 1, (size_t)(p - line), fp) == (size_t)(p - line) ? 0 : -1;
}

static void write_preamble(FILE *fp, const fluxcal_device *dev, row_columns with, time_t when)
{
    const char *key, *value, *taken = NULL;
    struct tm utc;
    char stamp[32];
    size_t i;
    gmtime_r(&when, &utc);
    strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", &utc);
    fprintf(fp, "# fluxcal sample file (docs/formats.md)\n# fluxcal_version: %s\n",
            fluxcal_version_string());
    /* A replay's readings were taken when its source says (or at an unknown
     * time), not now: the field model's date comes from this line. */
    for (i = 0; fluxcal_device_metadata(dev, i, &key, &value); i++)
        if (strcmp(key, "acquired") == 0)
            taken = value;
    if (taken == NULL) {
        fprintf(fp, "# acquired: %s\n", stamp);
    } else {
        if (taken[0] != '\0') {
            fputs("# acquired: ", fp);
            cli_write_comment_text(fp, taken);
            fputc('\n', fp);
        }
        fprintf(fp, "# replayed: %s\n", stamp);
    }
    for (i = 0; fluxcal_device_metadata(dev, i, &key, &value); i++) {
        if (strcmp(key, "acquired") == 0)
            continue;
        fputs("# ", fp);
        cli_write_comment_text(fp, key);
        fputs(": ", fp);
        cli_write_comment_text(fp, value);
        fputc('\n', fp);
    }
    fprintf(fp, "t,bx,by,bz%s%s%s%s%s%s%s\n", with.ref ? ",ref" : "",
            with.temperature ? ",temp" : "", with.over_range ? ",over_range" : "",
            with.attitude ? ",qw,qx,qy,qz" : "", with.accel ? ",ax,ay,az" : "",
            with.gyro ? ",gx,gy,gz" : "", with.second ? ",bx2,by2,bz2" : "");
}

/* What went missing on the way, as "lost 3 samples in 2 gaps, ...", or ""
 * when nothing did. */
static void describe_losses(const fluxcal_device *dev, char *text, size_t size)
{
    static const struct {
        int counter;
        const char *format;
    } items[] = {{FLUXCAL_DEVICE_LOST, "lost %llu samples"},
                 {FLUXCAL_DEVICE_GAPS, "in %llu gaps"},
                 {FLUXCAL_DEVICE_CORRUPT, "dropped %llu corrupt frames"},
                 {FLUXCAL_DEVICE_STALLS, "cleared %llu stalls"},
                 {FLUXCAL_DEVICE_SKIPPED, "skipped %llu lines or reports that were not readings"}};
    size_t i, used = 0;
    text[0] = '\0';
    for (i = 0; i < sizeof items / sizeof items[0]; i++) {
        unsigned long long n = fluxcal_device_counter(dev, items[i].counter);
        int written;
        if (n == 0)
            continue;
        written = snprintf(text + used, size - used, "%s",
                           used > 0 ? (items[i].counter == FLUXCAL_DEVICE_GAPS ? " " : ", ") : "");
        if (written > 0 && (size_t)written < size - used)
            used += (size_t)written;
        written = snprintf(text + used, size - used, items[i].format, n);
        if (written > 0 && (size_t)written < size - used)
            used += (size_t)written;
    }
}

static int run_acquire(const cli_command *self, const cli_args *args)
{
    int write_failed = 0;
    size_t out_of_range = 0, written = 0;
    time_t acquired;
    char replay_path[4096];
    const char *inputs[2] = {NULL, NULL};
    const char *uri = cli_get(self, args, "--device");
    const char *output = cli_get(self, args, "--output");
    int quiet = cli_get(self, args, "--quiet") != NULL;
    double count_value = 0.0, duration = 0.0, started, deadline = 0.0;
    size_t count = 0, total = 0;
    int have_count, have_duration, result = CLI_OK, status, rc;
    row_columns with;
    char message[512], device_message[512] = "", losses[256];
    fluxcal_device *dev = NULL;
    fluxcal_device_options device_options;
    fluxcal_device_columns columns;
    batch *readings;
    outfile out;
    progress *prog;

    int ds = FLUXCAL_DEVICE_OK;

    if (uri == NULL)
        return cli_usage_error(self, "--device is required (try --device sim)");
    if (output == NULL)
        output = "-";
    if ((have_count = cli_get_number(self, args, "--count", &count_value)) < 0 ||
        (have_duration = cli_get_number(self, args, "--duration", &duration)) < 0)
        return CLI_USAGE;
    if (have_count &&
        !(count_value >= 1 && count_value == floor(count_value) && count_value <= 1e15))
        return cli_usage_error(self, "--count must be a whole number of samples >= 1");
    if (have_duration && !(duration > 0.0 && duration < 1e9))
        return cli_usage_error(self, "--duration must be a positive number of seconds");
    count = have_count ? (size_t)count_value : 0;

    if (cli_now(&acquired) < 0)
        return cli_usage_error(self,
                               "SOURCE_DATE_EPOCH must be whole seconds from 1970 to "
                               "9999, not '%s'",
                               getenv("SOURCE_DATE_EPOCH"));
    fluxcal_device_options_init(&device_options, FLUXCAL_DEVICE_OPTIONS_VERSION);
    device_options.count_hint = count;
    status = fluxcal_device_open(uri, &device_options, &dev, message, sizeof message);
    if (status != FLUXCAL_DEVICE_OK) {
        if (status == FLUXCAL_DEVICE_ERR_USAGE)
            return cli_usage_error(self, "%s", message);
        cli_error("%s", message);
        return CLI_FAILURE;
    }
    with.ref = fluxcal_device_has_reference(dev);
    with.temperature = fluxcal_device_has_temperature(dev);
    with.over_range = fluxcal_device_has_over_range(dev);
    with.attitude = fluxcal_device_has_attitude(dev);
    with.accel = fluxcal_device_has_accel(dev);
    with.gyro = fluxcal_device_has_gyro(dev);
    with.second = fluxcal_device_has_second_sensor(dev);
    /* A file: device reads a file, which the output must not replace. */
    if (strncmp(uri, "file:", 5) == 0) {
        size_t len = strcspn(uri + 5, ",");
        if (len < sizeof replay_path) {
            memcpy(replay_path, uri + 5, len);
            replay_path[len] = '\0';
            inputs[0] = replay_path;
        }
    }
    if ((rc = outfile_open(&out, output, cli_get(self, args, "--force") != NULL, inputs, message,
                           sizeof message)) < 0) {
        cli_outfile_error(rc, message);
        fluxcal_device_close(dev);
        return CLI_FAILURE;
    }
    prog = calloc(1, sizeof *prog);
    readings = malloc(sizeof *readings);
    if (prog == NULL || readings == NULL) {
        cli_error("out of memory");
        free(prog);
        free(readings);
        outfile_abort(&out);
        fluxcal_device_close(dev);
        return CLI_FAILURE;
    }
    fluxcal_device_columns_init(&columns, FLUXCAL_DEVICE_COLUMNS_VERSION);
    columns.t_s = readings->t_s;
    columns.b_nT = readings->b_nT;
    columns.ref_nT = readings->ref_nT;
    columns.temperature_C = readings->temperature_C;
    columns.over_range = readings->over_range;
    columns.attitude_q = readings->attitude_q;
    columns.accel = readings->accel;
    columns.gyro_rad_s = readings->gyro;
    columns.b2_nT = readings->b2_nT;
    prog->stride = 1;
    prog->enabled = !quiet && isatty(STDERR_FILENO);

    write_preamble(out.fp, dev, with, acquired);
    fflush(out.fp);
    started = prog->started = now_s();
    if (have_duration)
        deadline = started + duration;
    /* --count counts readings taken from the device, left out or not */
    while (!cli_stop_signal && (count == 0 || total + out_of_range < count)) {
        size_t want = BATCH, got = 0, i;
        int timeout_ms = 200;
        if (count > 0 && count - total - out_of_range < want)
            want = count - total - out_of_range;
        if (have_duration) {
            double left = deadline - now_s();
            if (left <= 0.0)
                break;
            if (left * 1000.0 < timeout_ms)
                timeout_ms = (int)(left * 1000.0) + 1;
        }
        ds = fluxcal_device_read_columns(dev, &columns, want, timeout_ms, &got, device_message,
                                         sizeof device_message);
        for (i = 0; i < got; i++) {
            if (!row_fits(readings, i, with)) {
                /* left out, counted and said, like the device's own
                 * losses; the run goes on */
                out_of_range++;
                continue;
            }
            if (write_row(out.fp, readings, i, with) < 0)
                break;
            written++;
            progress_add(prog, readings->b_nT + 3 * i);
        }
        total = written;
        if (fflush(out.fp) != 0 || i < got) {
            snprintf(device_message, sizeof device_message, "%s: write error: %s",
                     out.to_stdout ? "<stdout>" : output, strerror(errno));
            ds = FLUXCAL_DEVICE_ERR_IO;
            write_failed = 1;
        }
        progress_show(prog, 0);
        if (ds == FLUXCAL_DEVICE_END || ds < 0)
            break;
    }
    progress_show(prog, 1);
    describe_losses(dev, losses, sizeof losses);
    if (out_of_range > 0) {
        size_t used = strlen(losses);
        snprintf(losses + used, sizeof losses - used,
                 "%sleft out %zu readings beyond what a sample file holds (|b| <= 1e9 nT, "
                 "0 < ref <= 1e9 nT, t finite)",
                 used > 0 ? ", " : "", out_of_range);
    }
    /* Comment lines may come anywhere: the file says what it is missing. */
    if (total > 0 && losses[0] != '\0') {
        fprintf(out.fp, "# device.losses: %s\n", losses);
        fflush(out.fp);
    }

    /* The disk may refuse only now (delayed allocation): find out before the
     * file is committed, so that a refusal keeps it rather than drops it. */
    if (!write_failed && total > 0 && !out.to_stdout &&
        (fflush(out.fp) != 0 || ferror(out.fp) || fsync(fileno(out.fp)) != 0)) {
        snprintf(device_message, sizeof device_message, "%s: write error: %s", output,
                 strerror(errno));
        write_failed = 1;
    }
    if (write_failed && total > 0) {
        /* What reached the disk stays: a full disk must not cost the run. */
        char where[4200];
        long rows = outfile_salvage(&out, where, sizeof where);
        if (rows > 0)
            cli_error("%s after %zu samples; the %ld complete rows that reached the disk are "
                      "in %s",
                      device_message, total, rows - 1, where);
        else
            cli_error("%s after %zu samples; none of them could be kept", device_message, total);
        result = CLI_FAILURE;
    } else if (total == 0) {
        outfile_abort(&out);
        if (ds < 0)
            cli_error("%s", device_message);
        else if (out_of_range > 0)
            cli_error("%s: all %zu readings were beyond what a sample file holds (|b| <= 1e9 "
                      "nT, 0 < ref <= 1e9 nT, t finite); nothing written",
                      uri, out_of_range);
        else if (cli_stop_signal)
            cli_error("interrupted (%s) before any sample arrived; nothing written",
                      cli_signal_name(cli_stop_signal));
        else
            cli_error("%s: no samples arrived; nothing written", uri);
        result = CLI_FAILURE;
    } else if ((rc = outfile_commit(&out, message, sizeof message)) < 0) {
        cli_outfile_error(rc, message);
        result = CLI_FAILURE;
    } else {
        const char *where = out.to_stdout ? "standard output" : output;
        if (ds < 0) {
            cli_error("%s; stopped after %zu samples, every one of them in %s", device_message,
                      total, where);
            result = CLI_FAILURE;
        } else if (cli_stop_signal) {
            cli_error("interrupted (%s) after %zu samples; %s holds every one of them",
                      cli_signal_name(cli_stop_signal), total, where);
            /* Without a limit, a signal is how a run is meant to end. */
            result = (have_count || have_duration) ? CLI_FAILURE : CLI_OK;
        } else {
            if (ds == FLUXCAL_DEVICE_END && count > 0 && total + out_of_range < count)
                cli_warning("%s ended after %zu of %zu samples", uri, total, count);
            if (losses[0] != '\0')
                cli_warning("%s: %s", uri, losses);
            if (!quiet)
                fprintf(stderr, "fluxcal-cli: acquired %zu samples from %s into %s\n", total, uri,
                        where);
        }
    }
    free(prog);
    free(readings);
    fluxcal_device_close(dev);
    return result;
}

static const cli_option acquire_options[] = {
    {"--device", "URI", "where to read: hid:, usb:, serial:, file: or sim (see below)"},
    {"--count", "N", "stop after N samples"},
    {"--duration", "SEC", "stop after SEC seconds"},
    {"--output", "FILE", "the sample file to write, or - for standard output (default -)"},
    {"--force", NULL, "replace FILE if it exists"},
    {"--quiet", NULL, "no progress line and no summary"},
    {NULL, NULL, NULL}};

const cli_command cli_cmd_acquire = {
    "acquire",
    "read samples from a device into a sample file",
    "--device URI [--count N] [--duration SEC] [--output FILE|-]",
    "Reads three-axis readings from a device and writes them as a sample file\n"
    "(columns t,bx,by,bz and ref when the device has a scalar reference; the\n"
    "device's facts go into '#' comment lines). On a terminal a progress line\n"
    "shows the samples, their rate and how much of the sphere they cover.\n"
    "\n"
    "Rows are written as they arrive. If the run is interrupted (Ctrl-C,\n"
    "SIGTERM) or the device fails, the file still holds every sample read so far.\n"
    "A run with no --count or --duration ends at Ctrl-C with exit status 0.\n"
    "\n"
    "Devices ('fluxcal-cli devices' lists the ones present):\n"
    "  hid:VVVV:PPPP[:SERIAL]  a HID Sensor magnetometer (usage page 0x20, Compass\n"
    "        3D), ids in hex. Options: backend=hidraw|libusb (hidapi's two builds),\n"
    "        interval_ms=N (Report Interval), unit_nT=F (nT per count, when the\n"
    "        descriptor's unit is not Gauss)\n"
    "  usb:VVVV:PPPP[:SERIAL]  an instrument speaking docs/usb-protocol.md.\n"
    "        Options: rate=HZ, transfers=N (bulk transfers in flight, default 8)\n"
    "  serial:/dev/ttyX  ASCII lines of numbers. Options: baud=N (default 115200),\n"
    "        sep=C|space|comma|tab|semicolon, columns=xyz (x y z, r reference,\n"
    "        t time, _ ignored), scale=F (to nT, e.g. 1000 for microtesla)\n"
    "  file:PATH  replays a sample file; realtime=1 at its timestamps\n"
    "  sim   the paper's simulation: 80 random attitudes, |B| = 50000 nT, noise\n"
    "        1 nT, Table 1's errors. Options after a colon, comma-separated:\n"
    "        seed=N count=N (0: endless) rate=HZ field=NT noise=NT\n"
    "        bias=X/Y/Z (nT) scale=X/Y/Z nonorth_deg=ALPHA/BETA/GAMMA\n"
    "        ref=NT (add a scalar-reference column with this noise)\n"
    "        drift=NT (|B| drifts by this much over the run) realtime=1 (pace at rate)\n"
    "        e.g. sim:seed=7,count=500,field=48000,noise=2,ref=0.05\n"
    "\n"
    "Samples a device reports lost (sequence gaps), corrupt frames, cleared\n"
    "stalls and skipped lines are counted; a run with any ends with a warning\n"
    "and a '# device.losses:' comment line in the file.",
    acquire_options,
    0,
    run_acquire};
