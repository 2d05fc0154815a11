/* SPDX-License-Identifier: GPL-3.0-or-later */
/* file:PATH[,realtime=1][,rate=HZ]: a sample file (docs/formats.md) played
 * back as a device, at full speed or, with realtime=1, at its timestamps
 * (its t column; without one, at rate HZ, default 10). */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "backend.h"
#include "lines.h"
#include "number.h"

#define FILE_COLUMNS 64
enum { COL_T, COL_BX, COL_BY, COL_BZ, COL_REF, COL_KINDS };

typedef struct file_device {
    int fd;
    line_reader lines;
    char path[256];
    size_t line_number, rows;
    int column[COL_KINDS]; /* field index of each, -1 when absent */
    size_t fields;
    int realtime;
    double rate_hz, first_t;
    struct timespec start;
    fluxcal_reading pending; /* read, not yet due (realtime) */
    int has_pending;
} file_device;

/* Split a line at commas into at most FILE_COLUMNS fields. */
static size_t split(char *line, char **field, size_t *length)
{
    size_t n = 0;
    char *p = line;
    for (;;) {
        char *comma = strchr(p, ',');
        if (n == FILE_COLUMNS)
            return n + 1;
        field[n] = p;
        length[n] = comma != NULL ? (size_t)(comma - p) : strlen(p);
        n++;
        if (comma == NULL)
            return n;
        p = comma + 1;
    }
}

static int trimmed_is(const char *text, size_t len, const char *name)
{
    while (len > 0 && (*text == ' ' || *text == '\t')) {
        text++;
        len--;
    }
    while (len > 0 && (text[len - 1] == ' ' || text[len - 1] == '\t'))
        len--;
    return strlen(name) == len && memcmp(text, name, len) == 0;
}

static int is_blank(const char *line)
{
    while (*line == ' ' || *line == '\t')
        line++;
    return *line == '\0';
}

static int read_header(file_device *f, char *message, size_t size)
{
    static const char *const names[COL_KINDS] = {"t", "bx", "by", "bz", "ref"};
    char *line, *field[FILE_COLUMNS + 1];
    size_t len, length[FILE_COLUMNS + 1], i;
    int k;
    for (;;) {
        int status = line_reader_next(&f->lines, -1, &line, &len);
        if (status == LINE_EOF)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                               "file:%s: no header line (not a sample file)", f->path);
        if (status == LINE_TOO_LONG)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                               "file:%s:%zu: line longer than %d bytes", f->path,
                               f->line_number + 1, LINE_MAX_BYTES);
        if (status != LINE_OK)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "file:%s: %s", f->path,
                               strerror(errno));
        f->line_number++;
        if (f->line_number == 1 && len >= 3 && memcmp(line, "\xEF\xBB\xBF", 3) == 0) {
            line += 3;
            len -= 3;
        }
        if (line[0] != '#' && !is_blank(line))
            break;
    }
    f->fields = split(line, field, length);
    if (f->fields > FILE_COLUMNS)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                           "file:%s:%zu: more than %d columns", f->path, f->line_number,
                           FILE_COLUMNS);
    for (k = 0; k < COL_KINDS; k++) {
        f->column[k] = -1;
        for (i = 0; i < f->fields; i++)
            if (trimmed_is(field[i], length[i], names[k])) {
                if (f->column[k] >= 0)
                    return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                                       "file:%s:%zu: column '%s' appears twice", f->path,
                                       f->line_number, names[k]);
                f->column[k] = (int)i;
            }
    }
    for (k = COL_BX; k <= COL_BZ; k++)
        if (f->column[k] < 0)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                               "file:%s:%zu: no '%s' column (the header needs bx, by, bz)", f->path,
                               f->line_number, names[k]);
    return FLUXCAL_DEVICE_OK;
}

static int file_open(fluxcal_device *dev, void *priv, const char *options, size_t count_hint,
                     char *message, size_t size)
{
    file_device *f = priv;
    const char *cursor, *key, *value;
    size_t key_len, value_len, path_len;
    int item, status;
    (void)count_hint;
    /* The path runs to the first ",key=" so that it may hold commas otherwise. */
    path_len = strlen(options);
    {
        const char *p = options;
        while ((p = strchr(p, ',')) != NULL) {
            if (strncmp(p, ",realtime=", 10) == 0 || strncmp(p, ",rate=", 6) == 0) {
                path_len = (size_t)(p - options);
                break;
            }
            p++;
        }
    }
    if (path_len == 0)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                           "file: give the sample file to play back: file:PATH");
    if (path_len >= sizeof f->path)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE, "file: path too long");
    memcpy(f->path, options, path_len);
    f->path[path_len] = '\0';
    f->rate_hz = 10.0;
    cursor = options[path_len] == ',' ? options + path_len + 1 : options + path_len;
    while ((item = device_next_option(&cursor, &key, &key_len, &value, &value_len)) != 0) {
        double v;
        if (item < 0 || number_parse(value, value_len, &v) != 0)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "file: option '%.*s': expected key=number", (int)key_len, key);
        if (device_key_is(key, key_len, "realtime"))
            f->realtime = v != 0.0;
        else if (device_key_is(key, key_len, "rate") && v > 0.0 && v <= 1e9)
            f->rate_hz = v;
        else
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "file: option '%.*s' is not known or out of range (options: "
                               "realtime, rate)",
                               (int)key_len, key);
    }
    f->fd = open(f->path, O_RDONLY);
    if (f->fd < 0)
        return device_fail(message, size,
                           errno == ENOENT ? FLUXCAL_DEVICE_ERR_NOT_FOUND : FLUXCAL_DEVICE_ERR_IO,
                           "file:%s: %s", f->path, strerror(errno));
    line_reader_init(&f->lines, f->fd);
    status = read_header(f, message, size);
    if (status != FLUXCAL_DEVICE_OK) {
        close(f->fd);
        return status;
    }
    device_set_reference(dev, f->column[COL_REF] >= 0);
    device_add_metadata(dev, "file.source", f->path);
    clock_gettime(CLOCK_MONOTONIC, &f->start);
    f->first_t = NAN;
    return FLUXCAL_DEVICE_OK;
}

static int parse_row(file_device *f, char *line, fluxcal_reading *r, char *message, size_t size)
{
    static const char *const names[COL_KINDS] = {"t", "bx", "by", "bz", "ref"};
    char *field[FILE_COLUMNS + 1];
    size_t length[FILE_COLUMNS + 1], n = split(line, field, length);
    double v[COL_KINDS];
    int k;
    if (n != f->fields)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                           "file:%s:%zu: %zu fields where the header has %zu", f->path,
                           f->line_number, n > FILE_COLUMNS ? (size_t)FILE_COLUMNS + 1 : n,
                           f->fields);
    for (k = 0; k < COL_KINDS; k++) {
        if (f->column[k] < 0) {
            v[k] = NAN;
            continue;
        }
        if (number_parse(field[f->column[k]], length[f->column[k]], &v[k]) != 0 ||
            (k >= COL_BX && k <= COL_BZ && fabs(v[k]) > 1e9) ||
            (k == COL_REF && !(v[k] > 0.0 && v[k] <= 1e9)))
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                               "file:%s:%zu: column '%s': '%.*s' is not a %s", f->path,
                               f->line_number, names[k],
                               (int)length[f->column[k]] > 40 ? 40 : (int)length[f->column[k]],
                               field[f->column[k]],
                               k == COL_REF ? "magnitude in (0, 1e9] nT"
                               : k == COL_T ? "number"
                                            : "reading within 1e9 nT");
    }
    r->t_s = f->column[COL_T] >= 0 ? v[COL_T] : (double)f->rows / f->rate_hz;
    r->b_nT[0] = v[COL_BX];
    r->b_nT[1] = v[COL_BY];
    r->b_nT[2] = v[COL_BZ];
    r->ref_nT = v[COL_REF];
    return FLUXCAL_DEVICE_OK;
}

/* Sleep until the reading's time is due, or for timeout_ms: 1 when due. */
static int wait_until_due(file_device *f, double t, int timeout_ms)
{
    if (isnan(f->first_t))
        f->first_t = t;
    return device_wait_until(&f->start, t - f->first_t, timeout_ms);
}

static int file_read(fluxcal_device *dev, void *priv, fluxcal_reading *out, size_t max,
                     int timeout_ms, size_t *got, char *message, size_t size)
{
    file_device *f = priv;
    (void)dev;
    while (*got < max) {
        char *line;
        size_t len;
        int status;
        if (!f->has_pending) {
            status = line_reader_next(&f->lines, -1, &line, &len);
            if (status == LINE_EOF)
                return *got > 0 ? FLUXCAL_DEVICE_OK : FLUXCAL_DEVICE_END;
            if (status == LINE_TOO_LONG)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                                   "file:%s:%zu: line longer than %d bytes", f->path,
                                   f->line_number + 1, LINE_MAX_BYTES);
            if (status != LINE_OK)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "file:%s: %s", f->path,
                                   strerror(errno));
            f->line_number++;
            if (line[0] == '#' || is_blank(line))
                continue;
            status = parse_row(f, line, &f->pending, message, size);
            if (status != FLUXCAL_DEVICE_OK)
                return status;
            f->rows++;
            f->has_pending = 1;
        }
        if (f->realtime && !wait_until_due(f, f->pending.t_s, *got > 0 ? 0 : timeout_ms))
            return *got > 0 ? FLUXCAL_DEVICE_OK : FLUXCAL_DEVICE_TIMEOUT;
        out[(*got)++] = f->pending;
        f->has_pending = 0;
    }
    return FLUXCAL_DEVICE_OK;
}

static void file_close(void *priv)
{
    file_device *f = priv;
    close(f->fd);
}

const device_backend device_backend_file = {"file",    sizeof(file_device), file_open,
                                            file_read, file_close,          NULL};
