/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The parts of a HID report descriptor a HID Sensor magnetometer needs:
 * where Magnetic Flux X/Y/Z sit in which input report and how their counts
 * become nT, and the feature fields that switch reporting on. Pure
 * computation over bytes, bounds-checked, so that it can be fuzzed. */
#ifndef FLUXCAL_DEVICE_HID_DESCRIPTOR_H
#define FLUXCAL_DEVICE_HID_DESCRIPTOR_H

#include <stddef.h>
#include <stdint.h>

#define HID_PAGE_SENSOR 0x20
#define HID_USAGE_COMPASS_3D 0x83
#define HID_USAGE_FLUX_X 0x0485
#define HID_USAGE_FLUX_Y 0x0486
#define HID_USAGE_FLUX_Z 0x0487
#define HID_USAGE_REPORTING_STATE 0x0316
#define HID_USAGE_POWER_STATE 0x0319
#define HID_USAGE_REPORT_INTERVAL 0x030E
#define HID_SELECTOR_REPORT_ALL_EVENTS 0x0841
#define HID_SELECTOR_POWER_D0 0x0851
#define HID_REPORT_MAX 4096

typedef struct hid_field {
    int present;
    unsigned report_id;  /* 0 when the descriptor has no report IDs */
    unsigned bit_offset; /* from the start of the report's data (after the ID byte) */
    unsigned bit_size;   /* 1 to 32 */
    int is_signed;       /* the logical minimum is negative */
    /* nT = count * nT_per_count + nT_offset (HID 1.11 6.2.2.7: the logical
     * range mapped onto the physical one, in the unit times 10^exponent);
     * nT_per_count is 0 for a unit other than Gauss */
    double nT_per_count, nT_offset;
    int unit_assumed;   /* no Unit item: HUTRR39's default for Magnetic Flux, Gauss */
    int physical_given; /* Physical Minimum/Maximum declared (not both 0) */
    long logical_min, logical_max, physical_min, physical_max;
    long value; /* features: the index of the wanted selector, or the value */
} hid_field;

typedef struct hid_magnetometer {
    int uses_report_ids;
    hid_field axis[3];    /* input fields: Magnetic Flux X, Y, Z */
    unsigned input_bytes; /* of the magnetometer's input report, without the ID byte */
    hid_field reporting_state, power_state, report_interval; /* features, when present */
    unsigned feature_bytes[256]; /* feature report sizes by ID (without the ID byte) */
} hid_magnetometer;

/* 0, or -1 with why (a static string) when the descriptor is malformed or
 * has no usable Compass 3D magnetometer. */
int hid_parse_magnetometer(const unsigned char *descriptor, size_t length, hid_magnetometer *m,
                           const char **why);

/* A field's raw value from a report's data (after any ID byte); -1 when it
 * does not fit in len bytes. */
int hid_field_get(const hid_field *f, const unsigned char *data, size_t len, int64_t *value);
/* Store value (truncated to the field's size) into data; -1 when it does not fit. */
int hid_field_set(const hid_field *f, unsigned char *data, size_t len, int64_t value);

#endif
