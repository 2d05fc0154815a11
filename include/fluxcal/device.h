/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libfluxcal-device: readings from instruments, beside the core so that the
 * core stays free of libusb and hidapi.
 *
 * A device is named by a URI and opened into an opaque handle; readings are
 * read into the caller's buffer with a timeout; the handle is closed. URIs:
 *   hid:VVVV:PPPP[:SERIAL][,backend=hidraw|libusb]  HID Sensor magnetometer
 *   usb:VVVV:PPPP[:SERIAL][,rate=HZ,transfers=N]     docs/usb-protocol.md
 *   serial:/dev/ttyX[,baud=N,sep=C,columns=xyz|xyzr|...,scale=NT]  ASCII lines
 *   file:PATH[,realtime=1]                           replay a sample file
 *   sim[:seed=N,...]                                 the core's simulator
 * (VVVV and PPPP in hex). Unlike the core, this library allocates (libusb
 * and hidapi do) and may start no threads of its own; it never prints,
 * exits or aborts. One handle is used by one thread at a time. */
#ifndef FLUXCAL_DEVICE_H
#define FLUXCAL_DEVICE_H

#include <stddef.h>
#include "device_export.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fluxcal_device fluxcal_device;

/* One reading. ref_nT is NaN when the device has no scalar reference. */
typedef struct fluxcal_reading {
    double t_s;     /* device time, seconds from the start of the run */
    double b_nT[3]; /* the raw three-axis reading, nT */
    double ref_nT;  /* the scalar reference's magnitude, nT */
} fluxcal_reading;

/* The values are part of the ABI and never change. */
typedef enum fluxcal_device_status {
    FLUXCAL_DEVICE_OK = 0,
    FLUXCAL_DEVICE_END = 1,            /* the device has no more readings */
    FLUXCAL_DEVICE_TIMEOUT = 2,        /* nothing arrived in time; try again */
    FLUXCAL_DEVICE_ERR_USAGE = -1,     /* the URI or an option is wrong */
    FLUXCAL_DEVICE_ERR_NOT_FOUND = -2, /* no such device */
    FLUXCAL_DEVICE_ERR_IO = -3,        /* the device or the system failed */
    FLUXCAL_DEVICE_ERR_GONE = -4,      /* the device went away (unplugged) */
    FLUXCAL_DEVICE_ERR_MEMORY = -5,
    FLUXCAL_DEVICE_ERR_PROTOCOL = -6,   /* the device is not one we can read */
    FLUXCAL_DEVICE_ERR_UNSUPPORTED = -7 /* this build or system lacks the back-end */
} fluxcal_device_status;

/* Counters a device keeps over its run (fluxcal_device_counter). */
typedef enum fluxcal_device_counter_id {
    FLUXCAL_DEVICE_READINGS = 0, /* readings delivered */
    FLUXCAL_DEVICE_LOST = 1,     /* readings the device sent that never arrived (sequence gaps) */
    FLUXCAL_DEVICE_GAPS = 2,     /* how many gaps */
    FLUXCAL_DEVICE_CORRUPT = 3,  /* frames or reports dropped: bad CRC, bad length */
    FLUXCAL_DEVICE_STALLS = 4,   /* endpoint stalls cleared */
    FLUXCAL_DEVICE_SKIPPED = 5   /* lines or reports that were not readings (serial, hid) */
} fluxcal_device_counter_id;

#define FLUXCAL_DEVICE_OPTIONS_VERSION 1

typedef struct fluxcal_device_options {
    unsigned int version; /* FLUXCAL_DEVICE_OPTIONS_VERSION */
    size_t count_hint;    /* readings wanted (0: no limit); a device with no
                             length of its own (sim) sizes its run by it */
} fluxcal_device_options;

FLUXCAL_DEVICE_API int fluxcal_device_options_init(fluxcal_device_options *options,
                                                   unsigned int version);

/* Open a device. On failure *device is NULL and message (when not NULL)
 * says why, naming the URI. options may be NULL for the defaults. */
FLUXCAL_DEVICE_API int fluxcal_device_open(const char *uri, const fluxcal_device_options *options,
                                           fluxcal_device **device, char *message,
                                           size_t message_size);

/* Up to max readings. FLUXCAL_DEVICE_OK with *got > 0; FLUXCAL_DEVICE_TIMEOUT
 * with *got == 0 after timeout_ms; FLUXCAL_DEVICE_END; or an error with
 * message set (readings already in the buffer, *got of them, are valid). */
FLUXCAL_DEVICE_API int fluxcal_device_read(fluxcal_device *device, fluxcal_reading *readings,
                                           size_t max, int timeout_ms, size_t *got, char *message,
                                           size_t message_size);

/* 1 when readings carry ref_nT. */
FLUXCAL_DEVICE_API int fluxcal_device_has_reference(const fluxcal_device *device);

/* Readings with everything the device measures, in columns: where
 * fluxcal_device_read_columns() puts each, NULL for one not wanted but
 * b_nT. Later versions add columns at the end. */
#define FLUXCAL_DEVICE_COLUMNS_VERSION 4

typedef struct fluxcal_device_columns {
    unsigned int version;  /* FLUXCAL_DEVICE_COLUMNS_VERSION */
    double *t_s;           /* max: device time, seconds from the start of the run */
    double *b_nT;          /* (max,3), required: the raw three-axis readings, nT */
    double *ref_nT;        /* max: the scalar reference's magnitude; NaN without one */
    double *temperature_C; /* max: the sensor's temperature, degC; NaN without one */
    /* version 2 (1.6) */
    unsigned char *over_range; /* max: 1 where the instrument flagged an axis beyond
                                  its range, else 0 (all 0 for a device that never
                                  flags: fluxcal_device_has_over_range) */
    /* version 3 (1.8) */
    double *attitude_q; /* (max,4): the vehicle's attitude, body to NED, qw qx qy qz;
                           NaN without one (fluxcal_device_has_attitude) */
    double *accel;      /* (max,3): an accelerometer beside the sensor, its own unit
                           and frame; NaN without one (fluxcal_device_has_accel) */
    /* version 4 (1.9) */
    double *gyro_rad_s; /* (max,3): a gyro beside the sensor, rad/s in its frame; NaN
                           without one (fluxcal_device_has_gyro) */
    double *b2_nT;      /* (max,3): a second magnetometer's raw readings, nT; NaN without
                           one (fluxcal_device_has_second_sensor) */
} fluxcal_device_columns;

/* Every column NULL. */
FLUXCAL_DEVICE_API int fluxcal_device_columns_init(fluxcal_device_columns *columns,
                                                   unsigned int version);

/* fluxcal_device_read() into columns, the temperature included; the same
 * statuses. */
FLUXCAL_DEVICE_API int fluxcal_device_read_columns(fluxcal_device *device,
                                                   const fluxcal_device_columns *columns,
                                                   size_t max, int timeout_ms, size_t *got,
                                                   char *message, size_t message_size);

/* 1 when the device flags readings over range (usb: the protocol's flag;
 * file: a sample file's over_range column). */
FLUXCAL_DEVICE_API int fluxcal_device_has_over_range(const fluxcal_device *device);

/* 1 when readings carry the vehicle's attitude (sim:vehicle=...). Since
 * libfluxcal-device 1.3. */
FLUXCAL_DEVICE_API int fluxcal_device_has_attitude(const fluxcal_device *device);
/* 1 when readings carry an accelerometer's (sim:vehicle=..., a sample
 * file's ax, ay, az). Since libfluxcal-device 1.3. */
FLUXCAL_DEVICE_API int fluxcal_device_has_accel(const fluxcal_device *device);
/* 1 when readings carry a gyro's rates (sim:vehicle=..., a sample file's
 * gx, gy, gz). Since libfluxcal-device 1.4. */
FLUXCAL_DEVICE_API int fluxcal_device_has_gyro(const fluxcal_device *device);
/* 1 when readings carry a second magnetometer's (sim:second=1, a sample
 * file's bx2, by2, bz2). Since libfluxcal-device 1.4. */
FLUXCAL_DEVICE_API int fluxcal_device_has_second_sensor(const fluxcal_device *device);

/* 1 when readings carry the sensor's temperature (sim:temperature=..., a
 * sample file's temperature column). */
FLUXCAL_DEVICE_API int fluxcal_device_has_temperature(const fluxcal_device *device);

/* "key: value" facts about the device and its run, index 0 up; 0 past the end.
 * A device that replays readings taken before (file:) gives "acquired":
 * when they were taken, as its source says (ISO 8601), or "" when it does
 * not say; the readings were not taken now. */
FLUXCAL_DEVICE_API int fluxcal_device_metadata(const fluxcal_device *device, size_t index,
                                               const char **key, const char **value);

/* A counter (fluxcal_device_counter_id); 0 for one the device does not keep. */
FLUXCAL_DEVICE_API unsigned long long fluxcal_device_counter(const fluxcal_device *device,
                                                             int counter);

FLUXCAL_DEVICE_API void fluxcal_device_close(fluxcal_device *device);

/* Calls found once per device the back-ends can see. */
FLUXCAL_DEVICE_API void fluxcal_device_enumerate(void (*found)(void *context, const char *uri,
                                                               const char *description),
                                                 void *context);

/* A sentence for a status; never NULL. */
FLUXCAL_DEVICE_API const char *fluxcal_device_strerror(int status);

/* The version of the library loaded (as FLUXCAL_VERSION_NUMBER). */
FLUXCAL_DEVICE_API unsigned int fluxcal_device_version_number(void);

#ifdef __cplusplus
}
#endif

#endif
