/* SPDX-License-Identifier: GPL-3.0-or-later */
/* serial:/dev/ttyX[,baud=N][,sep=C][,columns=xyz][,scale=NT]: ASCII lines of
 * numbers as fluxgate front ends print them, e.g. "-12345.6 2345.1 40001.9".
 * columns names each field in order: x y z the three axes, r the scalar
 * reference, t a device time in seconds, _ a field to ignore (a tag, a
 * counter); default xyz. sep is one character, or space (any run of blanks,
 * the default, which also splits at commas and semicolons), comma, tab or
 * semicolon. scale multiplies x, y, z and r (e.g. 1000 for microtesla).
 * Lines that do not fit (a banner, a prompt) are skipped and counted. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "backend.h"
#include "lines.h"

/* A reading is a few numbers: a longer line is noise, skipped and counted. */
#define SERIAL_LINE_MAX 4096
#include "numtext.h"
#include "samples.h"

#define SERIAL_FIELDS 16

typedef struct serial_device {
    int fd;
    line_reader lines;
    char path[256];
    char columns[SERIAL_FIELDS + 1];
    char sep; /* 0: blanks, commas and semicolons */
    double scale;
    struct timespec start;
} serial_device;

static const struct {
    long baud;
    speed_t code;
} speeds[] = {{1200, B1200},     {2400, B2400},     {4800, B4800},    {9600, B9600},
              {19200, B19200},   {38400, B38400},   {57600, B57600},  {115200, B115200},
              {230400, B230400}, {460800, B460800}, {921600, B921600}};

static int serial_open(fluxcal_device *dev, void *priv, const char *options, size_t count_hint,
                       char *message, size_t size)
{
    serial_device *s = priv;
    const char *comma = strchr(options, ','), *cursor, *key, *value;
    size_t path_len = comma != NULL ? (size_t)(comma - options) : strlen(options);
    size_t key_len, value_len, i;
    speed_t speed = B115200;
    long baud = 115200;
    struct termios tio;
    int item, has_ref = 0;
    (void)count_hint;
    if (path_len == 0 || path_len >= sizeof s->path)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                           "serial: give the line's device: serial:/dev/ttyUSB0[,baud=N]");
    memcpy(s->path, options, path_len);
    s->path[path_len] = '\0';
    strcpy(s->columns, "xyz");
    s->scale = 1.0;
    cursor = comma != NULL ? comma + 1 : options + path_len;
    while ((item = device_next_option(&cursor, &key, &key_len, &value, &value_len)) != 0) {
        double v = 0.0;
        if (item < 0)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "serial: option '%.*s': expected key=value", (int)key_len, key);
        if (device_key_is(key, key_len, "baud")) {
            speed = 0;
            if (num_parse(value, value_len, &v) == NUM_OK)
                for (i = 0; i < sizeof speeds / sizeof speeds[0]; i++)
                    if (speeds[i].baud == v) {
                        speed = speeds[i].code;
                        baud = speeds[i].baud;
                    }
            if (speed == 0)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "serial: baud=%.*s is not a standard rate (1200 ... 921600)",
                                   (int)value_len, value);
        } else if (device_key_is(key, key_len, "sep")) {
            if (device_key_is(value, value_len, "space"))
                s->sep = 0;
            else if (device_key_is(value, value_len, "comma"))
                s->sep = ',';
            else if (device_key_is(value, value_len, "tab"))
                s->sep = '\t';
            else if (device_key_is(value, value_len, "semicolon"))
                s->sep = ';';
            else if (value_len == 1 && value[0] != '.' && value[0] != '-' && value[0] != '+' &&
                     !(value[0] >= '0' && value[0] <= '9'))
                s->sep = value[0];
            else
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "serial: sep=%.*s: one character, or space, comma, tab, "
                                   "semicolon",
                                   (int)value_len, value);
        } else if (device_key_is(key, key_len, "columns")) {
            const char *why = value_len > SERIAL_FIELDS ? "too many for a serial line"
                                                        : sample_columns_problem(value, value_len);
            if (why != NULL)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "serial: columns=%.*s: %s (up to %d of x y z r t _)",
                                   (int)value_len, value, why, SERIAL_FIELDS);
            memcpy(s->columns, value, value_len);
            s->columns[value_len] = '\0';
        } else if (device_key_is(key, key_len, "scale")) {
            if (num_parse(value, value_len, &v) != NUM_OK || !(v > 0.0))
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "serial: scale=%.*s: a positive factor to nT", (int)value_len,
                                   value);
            s->scale = v;
        } else {
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "serial: unknown option '%.*s' (options: baud, sep, columns, "
                               "scale)",
                               (int)key_len, key);
        }
    }
    has_ref = strchr(s->columns, 'r') != NULL;
    s->fd = open(s->path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (s->fd < 0)
        return device_fail(message, size,
                           errno == ENOENT ? FLUXCAL_DEVICE_ERR_NOT_FOUND : FLUXCAL_DEVICE_ERR_IO,
                           "serial:%s: %s", s->path, strerror(errno));
    if (tcgetattr(s->fd, &tio) != 0) {
        int e = errno;
        close(s->fd);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE, "serial:%s: %s", s->path,
                           e == ENOTTY ? "not a serial line (a terminal device)" : strerror(e));
    }
    /* Raw 8N1: no echo, no line editing, no translation of CR or flow control. */
    tio.c_iflag &=
        ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF);
    tio.c_oflag &= ~(tcflag_t)OPOST;
    tio.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    tio.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
    tio.c_cflag |= CS8 | CREAD | CLOCAL;
    tio.c_cc[VMIN] = 1;
    tio.c_cc[VTIME] = 0;
    cfsetispeed(&tio, speed);
    cfsetospeed(&tio, speed);
    if (tcsetattr(s->fd, TCSANOW, &tio) != 0) {
        int e = errno;
        close(s->fd);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "serial:%s: %s", s->path,
                           strerror(e));
    }
    if (line_reader_init(&s->lines, line_source_fd, &s->fd, SERIAL_LINE_MAX) < 0) {
        close(s->fd);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "serial:%s: out of memory",
                           s->path);
    }
    device_set_reference(dev, has_ref);
    {
        char text[64];
        snprintf(text, sizeof text, "%ld", baud);
        device_add_metadata(dev, "serial.baud", text);
        device_add_metadata(dev, "serial.columns", s->columns);
    }
    clock_gettime(CLOCK_MONOTONIC, &s->start);
    return FLUXCAL_DEVICE_OK;
}

/* The end of the field starting at p. */
static const char *field_end(const serial_device *s, const char *p)
{
    const char *end;
    if (s->sep == 0)
        return p + strcspn(p, " \t,;");
    end = strchr(p, s->sep);
    return end != NULL ? end : p + strlen(p);
}

/* 1 with r set when the line is a reading in the configured layout: exactly
 * as many fields as columns names. */
static int parse_line(const serial_device *s, const char *line, fluxcal_reading *r, double t)
{
    size_t n = strlen(s->columns), k;
    const char *p = line;
    r->t_s = t;
    r->ref_nT = NAN;
    for (k = 0; k < n; k++) {
        const char *end;
        double v;
        if (s->sep == 0)
            p += strspn(p, " \t,;");
        else if (k > 0) {
            if (*p != s->sep)
                return 0;
            p++;
        }
        end = field_end(s, p);
        if (end == p && s->sep == 0)
            return 0;
        if (s->columns[k] != '_') {
            if (num_parse(p, (size_t)(end - p), &v) != NUM_OK)
                return 0;
            switch (s->columns[k]) {
            case 'x':
                r->b_nT[0] = v * s->scale;
                break;
            case 'y':
                r->b_nT[1] = v * s->scale;
                break;
            case 'z':
                r->b_nT[2] = v * s->scale;
                break;
            case 'r':
                r->ref_nT = v * s->scale;
                break;
            default:
                r->t_s = v;
                break;
            }
        }
        p = end;
    }
    if (s->sep == 0)
        p += strspn(p, " \t,;");
    if (*p != '\0')
        return 0;
    if (fabs(r->b_nT[0]) > 1e9 || fabs(r->b_nT[1]) > 1e9 || fabs(r->b_nT[2]) > 1e9)
        return 0;
    if (strchr(s->columns, 'r') != NULL && !(r->ref_nT > 0.0 && r->ref_nT <= 1e9))
        return 0;
    return 1;
}

static int serial_read(fluxcal_device *dev, void *priv, fluxcal_reading *out, double *temperature_C,
                       size_t max, int timeout_ms, size_t *got, char *message, size_t size)
{
    serial_device *s = priv;
    (void)temperature_C; /* measures none */
    while (*got < max) {
        char *line;
        size_t len;
        int status = line_reader_next(&s->lines, *got > 0 ? 0 : timeout_ms, &line, &len);
        if (status == LINE_TIMEOUT)
            return *got > 0 ? FLUXCAL_DEVICE_OK : FLUXCAL_DEVICE_TIMEOUT;
        if (status == LINE_TOO_LONG) {
            device_count(dev, FLUXCAL_DEVICE_SKIPPED, 1);
            continue;
        }
        if (status == LINE_EOF ||
            (status == LINE_ERROR && (errno == EIO || errno == ENXIO || errno == ENODEV)))
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_GONE,
                               "serial:%s: the line went away (hung up or unplugged)", s->path);
        if (status != LINE_OK)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "serial:%s: %s", s->path,
                               strerror(errno));
        if (parse_line(s, line, &out[*got], device_elapsed_s(&s->start)))
            (*got)++;
        else if (len > 0)
            device_count(dev, FLUXCAL_DEVICE_SKIPPED, 1);
    }
    return FLUXCAL_DEVICE_OK;
}

static void serial_close(void *priv)
{
    serial_device *s = priv;
    line_reader_free(&s->lines);
    close(s->fd);
}

const device_backend device_backend_serial = {"serial",    sizeof(serial_device), serial_open,
                                              serial_read, serial_close,          NULL};
