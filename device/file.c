/* SPDX-License-Identifier: GPL-3.0-or-later */
/* file:PATH[,realtime=1][,rate=HZ][,unit=U|unit_nT=F][,columns=L][,no_header=1]:
 * a sample file (docs/formats.md) played back as a device, at full speed or,
 * with realtime=1, at its timestamps (its t column; without one, at rate HZ,
 * default 10); in the layouts and units fit reads (fit's options, here). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <fluxcal/model.h>

#include "backend.h"
#include "numtext.h"
#include "samples.h"

typedef struct file_device {
    FILE *fp;
    sample_format format;
    char columns[SAMPLE_MAX_COLUMN_LETTERS + 1];
    sample_reader reader; /* common/'s: the same rules as fit's and apply's */
    char path[256];
    char acquired[64]; /* the replayed file's "# acquired:", "" without one */
    size_t rows;
    int realtime;
    double rate_hz, first_t;
    struct timespec start;
    fluxcal_reading pending; /* read, not yet due (realtime) */
    double pending_temperature_C, pending_attitude_q[4], pending_accel[3];
    double pending_gyro[3], pending_second[3];
    int pending_over_range, attitude; /* attitude: sample_reader_attitude()'s */
    int has_pending;
} file_device;

/* The reader's message ("PATH:LINE: why") as the device's. */
static int reader_fail(file_device *f, char *message, size_t size)
{
    return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL, "file:%s", f->reader.message);
}

/* A row as the device's reading, pending until it is due. */
static void hold_row(file_device *f, const sample_item *item)
{
    f->pending.t_s =
        f->reader.column[COL_T] >= 0 ? item->value[COL_T] : (double)f->rows / f->rate_hz;
    f->pending.b_nT[0] = item->value[COL_BX];
    f->pending.b_nT[1] = item->value[COL_BY];
    f->pending.b_nT[2] = item->value[COL_BZ];
    f->pending.ref_nT = item->value[COL_REF];
    f->pending_temperature_C = item->value[COL_TEMP];
    f->pending_over_range = item->value[COL_OVER] == 1.0;
    memcpy(f->pending_accel, item->value + COL_AX, sizeof f->pending_accel);
    memcpy(f->pending_gyro, item->value + COL_GX, sizeof f->pending_gyro);
    memcpy(f->pending_second, item->value + COL_BX2, sizeof f->pending_second);
    if (f->attitude == 4)
        memcpy(f->pending_attitude_q, item->value + COL_QW, sizeof f->pending_attitude_q);
    else if (f->attitude == 3) /* the reader has checked the angles' ranges */
        fluxcal_quaternions_from_euler_deg(1, item->value + COL_ROLL, f->pending_attitude_q);
    f->rows++;
    f->has_pending = 1;
}

/* "# acquired: VALUE" into f->acquired (the first such line). */
static void note_acquired(file_device *f, const sample_item *item)
{
    static const char key[] = "# acquired:";
    const char *value = item->text + sizeof key - 1;
    size_t length;
    if (f->acquired[0] != '\0' || item->length < sizeof key - 1 ||
        memcmp(item->text, key, sizeof key - 1) != 0)
        return;
    length = item->length - (sizeof key - 1);
    while (length > 0 && (*value == ' ' || *value == '\t')) {
        value++;
        length--;
    }
    while (length > 0 &&
           (value[length - 1] == ' ' || value[length - 1] == '\t' || value[length - 1] == '\r'))
        length--;
    if (length < sizeof f->acquired) {
        memcpy(f->acquired, value, length);
        f->acquired[length] = '\0';
    }
}

/* Up to and including the header line, or, in a file without one, the
 * first row (held). */
static int read_header(file_device *f, char *message, size_t size)
{
    for (;;) {
        sample_item item;
        sample_kind kind = sample_reader_next(&f->reader, &item);
        if (kind == SAMPLE_ERROR)
            return reader_fail(f, message, size);
        if (kind == SAMPLE_HEADER)
            return FLUXCAL_DEVICE_OK;
        if (kind == SAMPLE_COMMENT)
            note_acquired(f, &item);
        if (kind == SAMPLE_ROW) {
            hold_row(f, &item);
            return FLUXCAL_DEVICE_OK;
        }
    }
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
            if (strncmp(p, ",realtime=", 10) == 0 || strncmp(p, ",rate=", 6) == 0 ||
                strncmp(p, ",unit=", 6) == 0 || strncmp(p, ",unit_nT=", 9) == 0 ||
                strncmp(p, ",columns=", 9) == 0 || strncmp(p, ",no_header=", 11) == 0) {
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
    sample_format_init(&f->format);
    cursor = options[path_len] == ',' ? options + path_len + 1 : options + path_len;
    while ((item = device_next_option(&cursor, &key, &key_len, &value, &value_len)) != 0) {
        double v;
        if (item > 0 && device_key_is(key, key_len, "unit")) {
            char name[8] = "";
            if (value_len < sizeof name) {
                memcpy(name, value, value_len);
                name[value_len] = '\0';
            }
            f->format.unit_nT = sample_unit_nT(name);
            if (f->format.unit_nT == 0.0)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "file: unit=%.*s: not one of " SAMPLE_UNIT_NAMES, (int)value_len,
                                   value);
            continue;
        }
        if (item > 0 && device_key_is(key, key_len, "columns")) {
            const char *why = sample_columns_problem(value, value_len);
            if (why != NULL)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                                   "file: columns=%.*s: %s", (int)value_len, value, why);
            memcpy(f->columns, value, value_len);
            f->columns[value_len] = '\0';
            f->format.columns = f->columns;
            continue;
        }
        if (item < 0 || num_parse(value, value_len, &v) != NUM_OK)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "file: option '%.*s': expected key=number", (int)key_len, key);
        if (device_key_is(key, key_len, "realtime"))
            f->realtime = v != 0.0;
        else if (device_key_is(key, key_len, "rate") && v > 0.0 && v <= 1e9)
            f->rate_hz = v;
        else if (device_key_is(key, key_len, "unit_nT") && v > 0.0 && v <= 1e12)
            f->format.unit_nT = v;
        else if (device_key_is(key, key_len, "no_header"))
            f->format.no_header = v != 0.0;
        else
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "file: option '%.*s' is not known or out of range (options: "
                               "realtime, rate, unit, unit_nT, columns, no_header)",
                               (int)key_len, key);
    }
    f->fp = fopen(f->path, "rb");
    if (f->fp == NULL)
        return device_fail(message, size,
                           errno == ENOENT ? FLUXCAL_DEVICE_ERR_NOT_FOUND : FLUXCAL_DEVICE_ERR_IO,
                           "file:%s: %s", f->path, strerror(errno));
    if (sample_reader_init_format(&f->reader, f->fp, f->path, &f->format) < 0) {
        status = reader_fail(f, message, size);
        fclose(f->fp);
        return status;
    }
    status = read_header(f, message, size);
    if (status != FLUXCAL_DEVICE_OK) {
        sample_reader_free(&f->reader);
        fclose(f->fp);
        return status;
    }
    device_set_reference(dev, f->reader.column[COL_REF] >= 0);
    device_set_temperature(dev, f->reader.column[COL_TEMP] >= 0);
    device_set_over_range(dev, f->reader.column[COL_OVER] >= 0);
    f->attitude = sample_reader_attitude(&f->reader);
    device_set_attitude(dev, f->attitude != 0);
    device_set_accel(dev, f->reader.column[COL_AX] >= 0 && f->reader.column[COL_AY] >= 0 &&
                              f->reader.column[COL_AZ] >= 0);
    device_set_gyro(dev, f->reader.column[COL_GX] >= 0 && f->reader.column[COL_GY] >= 0 &&
                             f->reader.column[COL_GZ] >= 0);
    device_set_second(dev, f->reader.column[COL_BX2] >= 0 && f->reader.column[COL_BY2] >= 0 &&
                               f->reader.column[COL_BZ2] >= 0);
    device_add_metadata(dev, "acquired", f->acquired);
    device_add_metadata(dev, "file.source", f->path);
    clock_gettime(CLOCK_MONOTONIC, &f->start);
    f->first_t = NAN;
    return FLUXCAL_DEVICE_OK;
}

/* Sleep until the reading's time is due, or for timeout_ms: 1 when due. */
static int wait_until_due(file_device *f, double t, int timeout_ms)
{
    if (isnan(f->first_t))
        f->first_t = t;
    return device_wait_until(&f->start, t - f->first_t, timeout_ms);
}

static int file_read(fluxcal_device *dev, void *priv, fluxcal_reading *out, double *temperature_C,
                     size_t max, int timeout_ms, size_t *got, char *message, size_t size)
{
    file_device *f = priv;
    while (*got < max) {
        if (!f->has_pending) {
            sample_item item;
            sample_kind kind = sample_reader_next(&f->reader, &item);
            if (kind == SAMPLE_END)
                return *got > 0 ? FLUXCAL_DEVICE_OK : FLUXCAL_DEVICE_END;
            if (kind == SAMPLE_ERROR)
                return reader_fail(f, message, size);
            if (kind == SAMPLE_CUT) /* said among the losses */
                device_count(dev, FLUXCAL_DEVICE_SKIPPED, 1);
            if (kind != SAMPLE_ROW)
                continue;
            hold_row(f, &item);
        }
        if (f->realtime && !wait_until_due(f, f->pending.t_s, *got > 0 ? 0 : timeout_ms))
            return *got > 0 ? FLUXCAL_DEVICE_OK : FLUXCAL_DEVICE_TIMEOUT;
        if (temperature_C != NULL)
            temperature_C[*got] = f->pending_temperature_C;
        if (device_over_range(dev) != NULL)
            device_over_range(dev)[*got] = (unsigned char)f->pending_over_range;
        if (device_accel(dev) != NULL)
            memcpy(device_accel(dev) + 3 * *got, f->pending_accel, sizeof f->pending_accel);
        if (device_gyro(dev) != NULL)
            memcpy(device_gyro(dev) + 3 * *got, f->pending_gyro, sizeof f->pending_gyro);
        if (device_second(dev) != NULL)
            memcpy(device_second(dev) + 3 * *got, f->pending_second, sizeof f->pending_second);
        if (device_attitude(dev) != NULL)
            memcpy(device_attitude(dev) + 4 * *got, f->pending_attitude_q,
                   sizeof f->pending_attitude_q);
        out[(*got)++] = f->pending;
        f->has_pending = 0;
    }
    return FLUXCAL_DEVICE_OK;
}

static void file_close(void *priv)
{
    file_device *f = priv;
    sample_reader_free(&f->reader);
    fclose(f->fp);
}

const device_backend device_backend_file = {"file",    sizeof(file_device), file_open,
                                            file_read, file_close,          NULL};
