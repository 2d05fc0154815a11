/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What a device back-end provides. Adding one: write NAME.c with a const
 * device_backend, declare it here and list it in device.c's table. */
#ifndef FLUXCAL_DEVICE_BACKEND_H
#define FLUXCAL_DEVICE_BACKEND_H

#include <stddef.h>
#include <time.h>

#include <fluxcal/device.h>

#define DEVICE_META_MAX 24
#define DEVICE_META_KEY 40
#define DEVICE_META_VALUE 128
#define DEVICE_COUNTERS 6

typedef struct device_backend {
    const char *scheme;
    size_t priv_size; /* device.c allocates this much, zeroed, for the back-end */
    int (*open)(fluxcal_device *dev, void *priv, const char *options, size_t count_hint,
                char *message, size_t size);
    /* temperature_C: NULL, or max of them for the back-ends that measure
     * it (device_set_temperature) */
    int (*read)(fluxcal_device *dev, void *priv, fluxcal_reading *out, double *temperature_C,
                size_t max, int timeout_ms, size_t *got, char *message, size_t size);
    void (*close)(void *priv);
    void (*enumerate)(void (*found)(void *context, const char *uri, const char *description),
                      void *context);
} device_backend;

/* For back-ends. */
void device_set_reference(fluxcal_device *dev, int has_reference);
void device_set_temperature(fluxcal_device *dev, int has_temperature);
/* A back-end whose instrument flags readings over range says so once
 * (device_set_over_range), and in each read sets the flag of reading k of
 * out, when device_over_range() gives room for them (else NULL). */
void device_set_over_range(fluxcal_device *dev, int has_over_range);
/* A back-end that reports the vehicle's attitude says so
 * (device_set_attitude), and in each read writes reading k's quaternion at
 * device_attitude() + 4 k when that is not NULL. */
void device_set_attitude(fluxcal_device *dev, int has_attitude);
double *device_attitude(fluxcal_device *dev);
/* The same for an accelerometer, 3 a reading. */
void device_set_accel(fluxcal_device *dev, int has_accel);
double *device_accel(fluxcal_device *dev);
/* And a gyro, 3 rates a reading (rad/s). */
void device_set_gyro(fluxcal_device *dev, int has_gyro);
double *device_gyro(fluxcal_device *dev);
/* And a second magnetometer, 3 readings (nT) a reading. */
void device_set_second(fluxcal_device *dev, int has_second);
double *device_second(fluxcal_device *dev);
unsigned char *device_over_range(fluxcal_device *dev);
void device_add_metadata(fluxcal_device *dev, const char *key, const char *value);
void device_count(fluxcal_device *dev, int counter, unsigned long long n);
/* Seconds of CLOCK_MONOTONIC since start. */
double device_elapsed_s(const struct timespec *start);
/* Sleep until due_s after start, or for timeout_ms if that comes first:
 * 1 when the time is due, 0 when it is not yet (a timeout, or a signal). */
int device_wait_until(const struct timespec *start, double due_s, int timeout_ms);
/* The "SCHEME.id" (VVVV:PPPP), "SCHEME.serial" and "SCHEME.product"
 * metadata of a USB device; empty strings are left out. */
void device_add_identity(fluxcal_device *dev, const char *scheme, unsigned vid, unsigned pid,
                         const char *serial, const char *product);
/* message = "SCHEME: ..." with printf formatting; returns status. */
int device_fail(char *message, size_t size, int status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* One "key=value" option at a time from "a=1,b=2": 1 with key/value set,
 * 0 at the end, -1 for an item without '='. *cursor advances. */
int device_next_option(const char **cursor, const char **key, size_t *key_len, const char **value,
                       size_t *value_len);
int device_key_is(const char *key, size_t key_len, const char *name);

/* "VVVV:PPPP[:SERIAL]" (hex ids) up to the first comma; *rest is after it. */
typedef struct device_ids {
    unsigned vid, pid;
    char serial[128];
} device_ids;
int device_parse_ids(const char *scheme, const char *text, device_ids *ids, const char **rest,
                     char *message, size_t size);

extern const device_backend device_backend_sim;
extern const device_backend device_backend_file;
extern const device_backend device_backend_serial;
extern const device_backend device_backend_usb;
extern const device_backend device_backend_hid;

#endif
