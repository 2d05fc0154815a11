/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "backend.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/version.h>

static const device_backend *const backends[] = {&device_backend_hid, &device_backend_usb,
                                                 &device_backend_serial, &device_backend_file,
                                                 &device_backend_sim};
#define N_BACKENDS (sizeof backends / sizeof backends[0])

struct fluxcal_device {
    const device_backend *backend;
    void *priv;
    int has_reference, has_temperature, has_over_range, has_attitude, has_accel, has_gyro;
    int has_second;
    unsigned char *over_range_now; /* the read in progress's flags, or NULL */
    double *attitude_now;          /* the read in progress's attitudes, or NULL */
    double *accel_now;             /* and accelerations */
    double *gyro_now;              /* and rates */
    double *second_now;            /* and a second magnetometer's readings */
    /* fluxcal_device_read_columns() reads through this, grown as asked */
    fluxcal_reading *scratch;
    size_t scratch_size;
    unsigned long long counters[DEVICE_COUNTERS];
    size_t meta_count;
    char meta_key[DEVICE_META_MAX][DEVICE_META_KEY];
    char meta_value[DEVICE_META_MAX][DEVICE_META_VALUE];
};

static void say(char *message, size_t size, const char *format, ...)
{
    va_list ap;
    if (message == NULL || size == 0)
        return;
    va_start(ap, format);
    vsnprintf(message, size, format, ap);
    va_end(ap);
}

int device_fail(char *message, size_t size, int status, const char *format, ...)
{
    va_list ap;
    if (message != NULL && size > 0) {
        va_start(ap, format);
        vsnprintf(message, size, format, ap);
        va_end(ap);
    }
    return status;
}

int fluxcal_device_options_init(fluxcal_device_options *options, unsigned int version)
{
    if (options == NULL || version != FLUXCAL_DEVICE_OPTIONS_VERSION)
        return FLUXCAL_DEVICE_ERR_USAGE;
    memset(options, 0, sizeof *options);
    options->version = version;
    return FLUXCAL_DEVICE_OK;
}

int fluxcal_device_open(const char *uri, const fluxcal_device_options *options,
                        fluxcal_device **out, char *message, size_t size)
{
    const char *colon;
    size_t scheme_len, i, count_hint = 0;
    char scratch[2];
    if (message == NULL || size == 0) {
        message = scratch;
        size = sizeof scratch;
    }
    if (out == NULL || uri == NULL) {
        say(message, size, "no device URI");
        return FLUXCAL_DEVICE_ERR_USAGE;
    }
    *out = NULL;
    if (options != NULL) {
        if (options->version != FLUXCAL_DEVICE_OPTIONS_VERSION) {
            say(message, size, "%s: device options version %u is not known", uri, options->version);
            return FLUXCAL_DEVICE_ERR_USAGE;
        }
        count_hint = options->count_hint;
    }
    colon = strchr(uri, ':');
    scheme_len = colon != NULL ? (size_t)(colon - uri) : strlen(uri);
    for (i = 0; i < N_BACKENDS; i++) {
        const device_backend *b = backends[i];
        fluxcal_device *dev;
        int status;
        if (strlen(b->scheme) != scheme_len || memcmp(b->scheme, uri, scheme_len) != 0)
            continue;
        dev = calloc(1, sizeof *dev);
        if (dev == NULL || (b->priv_size > 0 && (dev->priv = calloc(1, b->priv_size)) == NULL)) {
            free(dev);
            say(message, size, "out of memory");
            return FLUXCAL_DEVICE_ERR_MEMORY;
        }
        dev->backend = b;
        device_add_metadata(dev, "device", uri);
        status = b->open(dev, dev->priv, colon != NULL ? colon + 1 : "", count_hint, message, size);
        if (status != FLUXCAL_DEVICE_OK) {
            free(dev->priv);
            free(dev);
            return status;
        }
        *out = dev;
        return FLUXCAL_DEVICE_OK;
    }
    {
        char known[128] = "";
        for (i = 0; i < N_BACKENDS; i++) {
            strncat(known, i > 0 ? ", " : "", sizeof known - strlen(known) - 1);
            strncat(known, backends[i]->scheme, sizeof known - strlen(known) - 1);
        }
        say(message, size, "%s: unknown device type '%.*s' (known: %s)", uri, (int)scheme_len, uri,
            known);
    }
    return FLUXCAL_DEVICE_ERR_USAGE;
}

static void fill_nan(double *column, size_t count)
{
    size_t k;
    for (k = 0; column != NULL && k < count; k++)
        column[k] = NAN;
}

/* The back-end's read, for both front doors. */
static int read_backend(fluxcal_device *dev, fluxcal_reading *out, double *temperature_C,
                        unsigned char *over_range, double *attitude_q, double *accel, double *gyro,
                        double *second, size_t max, int timeout_ms, size_t *got, char *message,
                        size_t size)
{
    int status;
    if (timeout_ms < 0)
        timeout_ms = 0;
    if (over_range != NULL)
        memset(over_range, 0, max);
    dev->over_range_now = over_range;
    dev->attitude_now = dev->has_attitude ? attitude_q : NULL;
    dev->accel_now = dev->has_accel ? accel : NULL;
    dev->gyro_now = dev->has_gyro ? gyro : NULL;
    dev->second_now = dev->has_second ? second : NULL;
    status = dev->backend->read(dev, dev->priv, out, dev->has_temperature ? temperature_C : NULL,
                                max, timeout_ms, got, message, size);
    /* the columns a device does not measure: NaN */
    fill_nan(dev->has_attitude ? NULL : attitude_q, 4 * *got);
    fill_nan(dev->has_accel ? NULL : accel, 3 * *got);
    fill_nan(dev->has_gyro ? NULL : gyro, 3 * *got);
    fill_nan(dev->has_second ? NULL : second, 3 * *got);
    dev->attitude_now = NULL;
    dev->accel_now = NULL;
    dev->gyro_now = NULL;
    dev->second_now = NULL;
    fill_nan(dev->has_temperature ? NULL : temperature_C, *got);
    dev->over_range_now = NULL;
    dev->counters[FLUXCAL_DEVICE_READINGS] += *got;
    return status;
}

int fluxcal_device_read(fluxcal_device *dev, fluxcal_reading *out, size_t max, int timeout_ms,
                        size_t *got, char *message, size_t size)
{
    char scratch[2];
    size_t dummy;
    if (got == NULL)
        got = &dummy;
    *got = 0;
    if (message == NULL || size == 0) {
        message = scratch;
        size = sizeof scratch;
    }
    if (dev == NULL || (out == NULL && max > 0)) {
        say(message, size, "no device or no buffer");
        return FLUXCAL_DEVICE_ERR_USAGE;
    }
    if (max == 0)
        return FLUXCAL_DEVICE_OK;
    return read_backend(dev, out, NULL, NULL, NULL, NULL, NULL, NULL, max, timeout_ms, got, message,
                        size);
}

/* The part of the columns an older caller's struct holds. */
#define COLUMNS_V1_SIZE offsetof(fluxcal_device_columns, over_range)
#define COLUMNS_V2_SIZE offsetof(fluxcal_device_columns, attitude_q)
#define COLUMNS_V3_SIZE offsetof(fluxcal_device_columns, gyro_rad_s)

int fluxcal_device_columns_init(fluxcal_device_columns *columns, unsigned int version)
{
    if (columns == NULL || version < 1 || version > FLUXCAL_DEVICE_COLUMNS_VERSION)
        return FLUXCAL_DEVICE_ERR_USAGE;
    memset(columns, 0,
           version == 1   ? COLUMNS_V1_SIZE
           : version == 2 ? COLUMNS_V2_SIZE
           : version == 3 ? COLUMNS_V3_SIZE
                          : sizeof *columns);
    columns->version = version;
    return FLUXCAL_DEVICE_OK;
}

int fluxcal_device_read_columns(fluxcal_device *dev, const fluxcal_device_columns *columns,
                                size_t max, int timeout_ms, size_t *got, char *message, size_t size)
{
    char scratch[2];
    size_t dummy, k;
    int status;
    if (got == NULL)
        got = &dummy;
    *got = 0;
    if (message == NULL || size == 0) {
        message = scratch;
        size = sizeof scratch;
    }
    if (columns == NULL || columns->version < 1 ||
        columns->version > FLUXCAL_DEVICE_COLUMNS_VERSION) {
        say(message, size, "device columns: no columns, or a version this library does not know");
        return FLUXCAL_DEVICE_ERR_USAGE;
    }
    if (dev == NULL || (columns->b_nT == NULL && max > 0)) {
        say(message, size, "no device or no buffer");
        return FLUXCAL_DEVICE_ERR_USAGE;
    }
    if (max == 0)
        return FLUXCAL_DEVICE_OK;
    if (max > dev->scratch_size) {
        fluxcal_reading *grown =
            max <= SIZE_MAX / sizeof *grown ? realloc(dev->scratch, max * sizeof *grown) : NULL;
        if (grown == NULL) {
            say(message, size, "out of memory");
            return FLUXCAL_DEVICE_ERR_MEMORY;
        }
        dev->scratch = grown;
        dev->scratch_size = max;
    }
    status = read_backend(dev, dev->scratch, columns->temperature_C,
                          columns->version >= 2 ? columns->over_range : NULL,
                          columns->version >= 3 ? columns->attitude_q : NULL,
                          columns->version >= 3 ? columns->accel : NULL,
                          columns->version >= 4 ? columns->gyro_rad_s : NULL,
                          columns->version >= 4 ? columns->b2_nT : NULL, max, timeout_ms, got,
                          message, size);
    for (k = 0; k < *got; k++) {
        const fluxcal_reading *r = &dev->scratch[k];
        if (columns->t_s != NULL)
            columns->t_s[k] = r->t_s;
        memcpy(columns->b_nT + 3 * k, r->b_nT, sizeof r->b_nT);
        if (columns->ref_nT != NULL)
            columns->ref_nT[k] = r->ref_nT;
    }
    return status;
}

int fluxcal_device_has_reference(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_reference;
}

int fluxcal_device_has_attitude(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_attitude;
}

int fluxcal_device_has_accel(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_accel;
}

void device_set_accel(fluxcal_device *dev, int has_accel)
{
    dev->has_accel = has_accel;
}

double *device_accel(fluxcal_device *dev)
{
    return dev->accel_now;
}

int fluxcal_device_has_gyro(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_gyro;
}

void device_set_gyro(fluxcal_device *dev, int has_gyro)
{
    dev->has_gyro = has_gyro;
}

double *device_gyro(fluxcal_device *dev)
{
    return dev->gyro_now;
}

int fluxcal_device_has_second_sensor(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_second;
}

void device_set_second(fluxcal_device *dev, int has_second)
{
    dev->has_second = has_second;
}

double *device_second(fluxcal_device *dev)
{
    return dev->second_now;
}

void device_set_attitude(fluxcal_device *dev, int has_attitude)
{
    dev->has_attitude = has_attitude;
}

double *device_attitude(fluxcal_device *dev)
{
    return dev->attitude_now;
}

int fluxcal_device_has_temperature(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_temperature;
}

int fluxcal_device_metadata(const fluxcal_device *dev, size_t index, const char **key,
                            const char **value)
{
    if (dev == NULL || index >= dev->meta_count || key == NULL || value == NULL)
        return 0;
    *key = dev->meta_key[index];
    *value = dev->meta_value[index];
    return 1;
}

unsigned long long fluxcal_device_counter(const fluxcal_device *dev, int counter)
{
    if (dev == NULL || counter < 0 || counter >= DEVICE_COUNTERS)
        return 0;
    return dev->counters[counter];
}

void fluxcal_device_close(fluxcal_device *dev)
{
    if (dev == NULL)
        return;
    if (dev->backend->close != NULL)
        dev->backend->close(dev->priv);
    free(dev->priv);
    free(dev->scratch);
    free(dev);
}

void fluxcal_device_enumerate(void (*found)(void *context, const char *uri,
                                            const char *description),
                              void *context)
{
    size_t i;
    if (found == NULL)
        return;
    for (i = 0; i < N_BACKENDS; i++)
        if (backends[i]->enumerate != NULL)
            backends[i]->enumerate(found, context);
}

const char *fluxcal_device_strerror(int status)
{
    switch (status) {
    case FLUXCAL_DEVICE_OK:
        return "success";
    case FLUXCAL_DEVICE_END:
        return "the device has no more readings";
    case FLUXCAL_DEVICE_TIMEOUT:
        return "no reading arrived in time";
    case FLUXCAL_DEVICE_ERR_USAGE:
        return "the device URI or an option is wrong";
    case FLUXCAL_DEVICE_ERR_NOT_FOUND:
        return "no such device";
    case FLUXCAL_DEVICE_ERR_IO:
        return "the device failed";
    case FLUXCAL_DEVICE_ERR_GONE:
        return "the device went away";
    case FLUXCAL_DEVICE_ERR_MEMORY:
        return "out of memory";
    case FLUXCAL_DEVICE_ERR_PROTOCOL:
        return "the device is not one fluxcal can read";
    case FLUXCAL_DEVICE_ERR_UNSUPPORTED:
        return "this build or system lacks the back-end";
    default:
        return "unknown device status";
    }
}

unsigned int fluxcal_device_version_number(void)
{
    return FLUXCAL_VERSION_NUMBER;
}

void device_set_reference(fluxcal_device *dev, int has_reference)
{
    dev->has_reference = has_reference;
}

void device_set_temperature(fluxcal_device *dev, int has_temperature)
{
    dev->has_temperature = has_temperature;
}

void device_set_over_range(fluxcal_device *dev, int has_over_range)
{
    dev->has_over_range = has_over_range;
}

unsigned char *device_over_range(fluxcal_device *dev)
{
    return dev->over_range_now;
}

int fluxcal_device_has_over_range(const fluxcal_device *dev)
{
    return dev != NULL && dev->has_over_range;
}

void device_add_metadata(fluxcal_device *dev, const char *key, const char *value)
{
    if (dev->meta_count == DEVICE_META_MAX)
        return;
    snprintf(dev->meta_key[dev->meta_count], sizeof dev->meta_key[0], "%s", key);
    snprintf(dev->meta_value[dev->meta_count], sizeof dev->meta_value[0], "%s", value);
    dev->meta_count++;
}

double device_elapsed_s(const struct timespec *start)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - start->tv_sec) + 1e-9 * (double)(now.tv_nsec - start->tv_nsec);
}

int device_wait_until(const struct timespec *start, double due_s, int timeout_ms)
{
    double wait = due_s - device_elapsed_s(start);
    struct timespec pause;
    if (wait <= 0.0)
        return 1;
    if (wait * 1000.0 > timeout_ms)
        wait = timeout_ms / 1000.0;
    pause.tv_sec = (time_t)wait;
    pause.tv_nsec = (long)((wait - (double)pause.tv_sec) * 1e9);
    nanosleep(&pause, NULL);
    return device_elapsed_s(start) >= due_s;
}

void device_add_identity(fluxcal_device *dev, const char *scheme, unsigned vid, unsigned pid,
                         const char *serial, const char *product)
{
    char key[DEVICE_META_KEY], text[16];
    snprintf(text, sizeof text, "%04x:%04x", vid, pid);
    snprintf(key, sizeof key, "%s.id", scheme);
    device_add_metadata(dev, key, text);
    if (serial[0] != '\0') {
        snprintf(key, sizeof key, "%s.serial", scheme);
        device_add_metadata(dev, key, serial);
    }
    if (product[0] != '\0') {
        snprintf(key, sizeof key, "%s.product", scheme);
        device_add_metadata(dev, key, product);
    }
}

void device_count(fluxcal_device *dev, int counter, unsigned long long n)
{
    if (counter >= 0 && counter < DEVICE_COUNTERS)
        dev->counters[counter] += n;
}

int device_next_option(const char **cursor, const char **key, size_t *key_len, const char **value,
                       size_t *value_len)
{
    const char *p = *cursor, *comma, *eq;
    size_t len;
    if (*p == '\0')
        return 0;
    comma = strchr(p, ',');
    len = comma != NULL ? (size_t)(comma - p) : strlen(p);
    *cursor = comma != NULL ? comma + 1 : p + len;
    eq = memchr(p, '=', len);
    *key = p;
    if (eq == NULL) {
        *key_len = len;
        *value = p + len;
        *value_len = 0;
        return -1;
    }
    *key_len = (size_t)(eq - p);
    *value = eq + 1;
    *value_len = len - *key_len - 1;
    return 1;
}

int device_key_is(const char *key, size_t key_len, const char *name)
{
    return strlen(name) == key_len && memcmp(key, name, key_len) == 0;
}

int device_parse_ids(const char *scheme, const char *text, device_ids *m, const char **rest,
                     char *message, size_t size)
{
    char *end;
    const char *comma = strchr(text, ','), *stop = comma != NULL ? comma : text + strlen(text);
    unsigned long vid, pid;
    memset(m, 0, sizeof *m);
    vid = strtoul(text, &end, 16);
    if (end == text || end - text > 4 || *end != ':')
        goto bad;
    text = end + 1;
    pid = strtoul(text, &end, 16);
    if (end == text || end - text > 4 || (end != stop && *end != ':'))
        goto bad;
    if (*end == ':') {
        size_t len = (size_t)(stop - end - 1);
        if (len == 0 || len >= sizeof m->serial)
            goto bad;
        memcpy(m->serial, end + 1, len);
        m->serial[len] = '\0';
    }
    m->vid = (unsigned)vid;
    m->pid = (unsigned)pid;
    *rest = comma != NULL ? comma + 1 : stop;
    return 0;
bad:
    device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                "%s: expected %s:VVVV:PPPP[:SERIAL] with hex vendor and product ids", scheme,
                scheme);
    return -1;
}
