/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Where readings come from: a device named by a URI ("sim:seed=7", later
 * "hid:...", "usb:...", "serial:...", "file:..."), opened, read into the
 * caller's buffer with a timeout, and closed. Each scheme is one back-end
 * behind the table in device.c. */
#ifndef FLUXCAL_CLI_DEVICE_H
#define FLUXCAL_CLI_DEVICE_H

#include <stddef.h>

typedef struct device device;

typedef struct device_reading {
    double t_s;      /* device time, seconds from the start of the run */
    double b_nT[3];  /* the raw three-axis reading */
    double ref_nT;   /* scalar reference magnitude, when the device has one */
} device_reading;

typedef enum device_status {
    DEVICE_OK = 0,
    DEVICE_END = 1,             /* the device has no more readings */
    DEVICE_TIMEOUT = 2,         /* nothing arrived in time; try again */
    DEVICE_ERR_USAGE = -1,      /* the URI or its options are wrong */
    DEVICE_ERR_NOT_FOUND = -2,
    DEVICE_ERR_IO = -3,
    DEVICE_ERR_GONE = -4,       /* unplugged mid-run */
    DEVICE_ERR_MEMORY = -5
} device_status;

/* count_hint: how many readings the caller wants (0: no limit); a device
 * with no natural length of its own (the simulator) may size its run by it. */
device_status device_open(const char *uri, size_t count_hint, device **dev, char *message,
                          size_t size);
/* Up to max readings into out; *got says how many. DEVICE_OK with *got > 0,
 * DEVICE_TIMEOUT with *got == 0 after timeout_ms, DEVICE_END, or an error
 * with message set. */
device_status device_read(device *dev, device_reading *out, size_t max, int timeout_ms,
                          size_t *got, char *message, size_t size);
int device_has_reference(const device *dev);
/* "key: value" facts about the device and its run, for the sample file's
 * comment lines; index from 0 until it returns 0. */
int device_metadata(const device *dev, size_t index, const char **key, const char **value);
void device_close(device *dev);

/* Every device the back-ends can see: one call per device. */
void device_enumerate(void (*found)(void *context, const char *uri, const char *description),
                      void *context);

#endif
