/* SPDX-License-Identifier: GPL-3.0-or-later */
/* hid:VVVV:PPPP[:SERIAL][,backend=hidraw|libusb][,interval_ms=N][,unit_nT=F]:
 * a HID Sensor magnetometer (usage page 0x20, Compass 3D collection 0x83,
 * Magnetic Flux X/Y/Z 0x0485-0x0487), read through hidapi. Its report
 * descriptor decides everything: report ID, field order, size, sign, unit
 * and exponent (hid_descriptor.c). Both hidapi builds, hidraw and libusb,
 * export the same names, so the one asked for is loaded at run time. */
#include <dirent.h>
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <wchar.h>

#include <hidapi/hidapi.h>

#include "backend.h"
#include "hid_descriptor.h"
#include "numtext.h"

typedef struct hidapi {
    void *library;
    const char *name;
    int (*init)(void);
    struct hid_device_info *(*enumerate)(unsigned short, unsigned short);
    void (*free_enumeration)(struct hid_device_info *);
    hid_device *(*open_path)(const char *);
    int (*read_timeout)(hid_device *, unsigned char *, size_t, int);
    int (*get_feature_report)(hid_device *, unsigned char *, size_t);
    int (*send_feature_report)(hid_device *, const unsigned char *, size_t);
    void (*close)(hid_device *);
    const wchar_t *(*error)(hid_device *);
} hidapi;

typedef struct hid_sensor {
    hidapi api;
    hid_device *handle;
    hid_magnetometer m;
    double scale[3], offset[3]; /* nT = count * scale + offset */
    char path[256];
    struct timespec start;
} hid_sensor;

#define SYMBOL(api, field, name) (*(void **)(&(api)->field) = dlsym((api)->library, name)) == NULL

static int load_hidapi(hidapi *api, const char *which)
{
    memset(api, 0, sizeof *api);
    api->name = which;
    api->library =
        dlopen(strcmp(which, "libusb") == 0 ? "libhidapi-libusb.so.0" : "libhidapi-hidraw.so.0",
               RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (api->library == NULL)
        return -1;
    if (SYMBOL(api, init, "hid_init") || SYMBOL(api, enumerate, "hid_enumerate") ||
        SYMBOL(api, free_enumeration, "hid_free_enumeration") ||
        SYMBOL(api, open_path, "hid_open_path") || SYMBOL(api, read_timeout, "hid_read_timeout") ||
        SYMBOL(api, get_feature_report, "hid_get_feature_report") ||
        SYMBOL(api, send_feature_report, "hid_send_feature_report") ||
        SYMBOL(api, close, "hid_close") || SYMBOL(api, error, "hid_error") || api->init() != 0) {
        dlclose(api->library);
        api->library = NULL;
        return -1;
    }
    return 0;
}

/* hid_exit would pull hidapi's process-wide state from under any other
 * device still open, so the library stays loaded (RTLD_NODELETE) with its
 * state until the process ends. */
static void unload_hidapi(hidapi *api)
{
    if (api->library == NULL)
        return;
    dlclose(api->library);
    api->library = NULL;
}

static void narrow(const wchar_t *w, char *out, size_t size)
{
    size_t i = 0;
    if (w != NULL)
        for (; w[i] != 0 && i + 1 < size; i++)
            out[i] = w[i] > 0 && w[i] < 128 ? (char)w[i] : '?';
    out[i] = '\0';
}

/* The HID child ("BBBB:VVVV:PPPP.NNNN") of a USB interface directory. */
static int hid_child(const char *interface_dir, char *file, size_t size)
{
    DIR *dir = opendir(interface_dir);
    struct dirent *e;
    int found = 0;
    if (dir == NULL)
        return 0;
    while (!found && (e = readdir(dir)) != NULL)
        if (strlen(e->d_name) > 5 && e->d_name[4] == ':') {
            snprintf(file, size, "%s/%s/report_descriptor", interface_dir, e->d_name);
            found = 1;
        }
    closedir(dir);
    return found;
}

/* The report descriptor from sysfs (hidapi 0.13 has no
 * hid_get_report_descriptor). A hidraw path names the node; a libusb path
 * is the interface's sysfs name ("1-2:1.0") since hidapi 0.10. */
static long read_descriptor(const char *path, unsigned char *out, size_t size)
{
    char file[1024];
    FILE *f;
    size_t n;
    if (strncmp(path, "/dev/", 5) == 0) {
        snprintf(file, sizeof file, "/sys/class/hidraw/%s/device/report_descriptor",
                 strrchr(path, '/') + 1);
    } else {
        char interface_dir[512];
        if (strchr(path, '/') != NULL || strchr(path, ':') == NULL)
            return -1;
        snprintf(interface_dir, sizeof interface_dir, "/sys/bus/usb/devices/%s", path);
        if (!hid_child(interface_dir, file, sizeof file))
            return -1;
    }
    f = fopen(file, "rb");
    if (f == NULL)
        return -1;
    n = fread(out, 1, size, f);
    fclose(f);
    return (long)n;
}

/* Switch reporting on at full power, with the interval asked for. */
static int configure(hid_sensor *s, long interval_ms, char *message, size_t size)
{
    const hid_field *fields[3] = {&s->m.reporting_state, &s->m.power_state, &s->m.report_interval};
    unsigned done[3] = {0, 0, 0};
    int i, j;
    for (i = 0; i < 3; i++) {
        unsigned id = fields[i]->report_id, bytes = s->m.feature_bytes[id];
        unsigned char report[HID_REPORT_MAX + 1];
        int n, changed = 0, seen = 0;
        if (!fields[i]->present || bytes == 0)
            continue;
        for (j = 0; j < i; j++)
            seen |= fields[j]->present && done[j] && fields[j]->report_id == id;
        if (seen)
            continue;
        memset(report, 0, sizeof report);
        report[0] = (unsigned char)id;
        n = s->api.get_feature_report(s->handle, report, bytes + 1);
        if (n < 0)
            memset(report + 1, 0, bytes); /* write-only feature: start from zero */
        for (j = i; j < 3; j++) {
            long value = j == 2 ? interval_ms : fields[j]->value;
            if (!fields[j]->present || fields[j]->report_id != id || (j == 2 && interval_ms < 0))
                continue;
            if (hid_field_set(fields[j], report + 1, bytes, value) == 0)
                changed = 1;
            done[j] = 1;
        }
        if (changed && s->api.send_feature_report(s->handle, report, bytes + 1) < 0) {
            char why[200];
            narrow(s->api.error(s->handle), why, sizeof why);
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                               "hid:%s: the sensor refused its feature report %u: %s", s->path, id,
                               why);
        }
    }
    return FLUXCAL_DEVICE_OK;
}

static int hid_open_device(fluxcal_device *dev, void *priv, const char *options, size_t count_hint,
                           char *message, size_t size)
{
    hid_sensor *s = priv;
    device_ids ids;
    const char *cursor, *key, *value, *backend = "hidraw", *why;
    size_t key_len, value_len;
    struct hid_device_info *list, *d;
    unsigned char descriptor[HID_REPORT_MAX];
    long descriptor_len, interval_ms = -1;
    double unit_nT = 0.0;
    char serial[128] = "", product[128] = "", text[160];
    int item, k, status;
    (void)count_hint;
    if (device_parse_ids("hid", options, &ids, &cursor, message, size) < 0)
        return FLUXCAL_DEVICE_ERR_USAGE;
    while ((item = device_next_option(&cursor, &key, &key_len, &value, &value_len)) != 0) {
        double v;
        if (item > 0 && device_key_is(key, key_len, "backend") &&
            (device_key_is(value, value_len, "hidraw") ||
             device_key_is(value, value_len, "libusb")))
            backend = device_key_is(value, value_len, "libusb") ? "libusb" : "hidraw";
        else if (item > 0 && device_key_is(key, key_len, "interval_ms") &&
                 num_parse(value, value_len, &v) == NUM_OK && v >= 0 && v <= 1e9 && v == floor(v))
            interval_ms = (long)v;
        else if (item > 0 && device_key_is(key, key_len, "unit_nT") &&
                 num_parse(value, value_len, &v) == NUM_OK && v > 0)
            unit_nT = v;
        else
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "hid: option '%.*s' is not known or out of range (backend="
                               "hidraw|libusb, interval_ms=N, unit_nT=F)",
                               (int)key_len, key);
    }
    if (load_hidapi(&s->api, backend) < 0)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_UNSUPPORTED,
                           "hid: cannot load hidapi's %s back-end (Debian: libhidapi-%s0)", backend,
                           backend);
    list = s->api.enumerate((unsigned short)ids.vid, (unsigned short)ids.pid);
    for (d = list; d != NULL; d = d->next) {
        narrow(d->serial_number, serial, sizeof serial);
        if (ids.serial[0] == '\0' || strcmp(serial, ids.serial) == 0)
            break;
    }
    if (d != NULL) {
        snprintf(s->path, sizeof s->path, "%s", d->path);
        narrow(d->product_string, product, sizeof product);
    }
    s->api.free_enumeration(list);
    if (d == NULL) {
        unload_hidapi(&s->api);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_NOT_FOUND,
                           "hid:%04x:%04x%s%s: no such HID device (hidapi %s)", ids.vid, ids.pid,
                           ids.serial[0] ? ":" : "", ids.serial, backend);
    }
    descriptor_len = read_descriptor(s->path, descriptor, sizeof descriptor);
    if (descriptor_len <= 0) {
        unload_hidapi(&s->api);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                           "hid:%s: cannot read the report descriptor from sysfs", s->path);
    }
    if (hid_parse_magnetometer(descriptor, (size_t)descriptor_len, &s->m, &why) < 0) {
        unload_hidapi(&s->api);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL, "hid:%s: %s", s->path, why);
    }
    for (k = 0; k < 3; k++) {
        s->scale[k] = unit_nT > 0.0 ? unit_nT : s->m.axis[k].nT_per_count;
        s->offset[k] = unit_nT > 0.0 ? 0.0 : s->m.axis[k].nT_offset;
        if (s->scale[k] == 0.0) {
            unload_hidapi(&s->api);
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                               "hid:%s: the magnetic flux fields have a unit this reader does "
                               "not know (Gauss is 0x00F0E101); give unit_nT=F, the nT of one "
                               "count",
                               s->path);
        }
    }
    s->handle = s->api.open_path(s->path);
    if (s->handle == NULL) {
        unload_hidapi(&s->api);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "hid:%s: cannot open it", s->path);
    }
    status = configure(s, interval_ms, message, size);
    if (status != FLUXCAL_DEVICE_OK) {
        s->api.close(s->handle);
        unload_hidapi(&s->api);
        return status;
    }
    device_add_identity(dev, "hid", ids.vid, ids.pid, serial, product);
    device_add_metadata(dev, "hid.backend", backend);
    {
        const hid_field *x = &s->m.axis[0];
        int used = snprintf(
            text, sizeof text, "report %u, %u/%u/%u-bit %s fields, %.6g/%.6g/%.6g nT per count",
            x->report_id, x->bit_size, s->m.axis[1].bit_size, s->m.axis[2].bit_size,
            x->is_signed ? "signed" : "unsigned", s->scale[0], s->scale[1], s->scale[2]);
        if (s->offset[0] != 0.0 && used > 0 && (size_t)used < sizeof text)
            snprintf(text + used, sizeof text - (size_t)used, ", offset %.6g nT", s->offset[0]);
        device_add_metadata(dev, "hid.layout", text);
        if (unit_nT > 0.0)
            snprintf(text, sizeof text, "unit_nT=%.6g given: counts times that", unit_nT);
        else
            snprintf(text, sizeof text, "logical %ld..%ld onto physical %ld..%ld%s; %s",
                     x->logical_min, x->logical_max, x->physical_min, x->physical_max,
                     x->physical_given ? "" : " (the logical: none declared)",
                     x->unit_assumed ? "no unit declared: Gauss (HUTRR39)" : "unit Gauss");
        device_add_metadata(dev, "hid.units", text);
    }
    clock_gettime(CLOCK_MONOTONIC, &s->start);
    return FLUXCAL_DEVICE_OK;
}

static int hid_read_device(fluxcal_device *dev, void *priv, fluxcal_reading *out,
                           double *temperature_C, size_t max, int timeout_ms, size_t *got,
                           char *message, size_t size)
{
    hid_sensor *s = priv;
    unsigned char report[HID_REPORT_MAX + 1];
    (void)temperature_C; /* measures none */
    while (*got < max) {
        const unsigned char *data = report;
        int n = s->api.read_timeout(s->handle, report, sizeof report, *got > 0 ? 0 : timeout_ms);
        size_t len, longest;
        int64_t v[3];
        int k, ok;
        if (n == 0)
            return *got > 0 ? FLUXCAL_DEVICE_OK : FLUXCAL_DEVICE_TIMEOUT;
        if (n < 0) {
            char why[200];
            struct hid_device_info *list, *d;
            int present = 0, error = errno;
            /* hidapi-libusb fails a read only once its reader thread has
             * stopped, which it does when the device is gone; hidraw says
             * so in errno. */
            if (error == ENODEV || error == ENXIO || strcmp(s->api.name, "libusb") == 0)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_GONE,
                                   "hid:%s: the device went away (unplugged?)", s->path);
            narrow(s->api.error(s->handle), why, sizeof why);
            list = s->api.enumerate(0, 0);
            for (d = list; d != NULL; d = d->next)
                present |= strcmp(d->path, s->path) == 0;
            s->api.free_enumeration(list);
            if (!present)
                return device_fail(message, size, FLUXCAL_DEVICE_ERR_GONE,
                                   "hid:%s: the device went away (unplugged?)", s->path);
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                               "hid:%s: reading failed (hidapi %s: %s)", s->path, s->api.name, why);
        }
        len = (size_t)n;
        if (s->m.uses_report_ids) {
            if (report[0] != s->m.axis[0].report_id) {
                device_count(dev, FLUXCAL_DEVICE_SKIPPED, 1);
                continue;
            }
            data = report + 1;
            len--;
        }
        /* Padding up to a full-speed packet is common; more is not this report. */
        longest = s->m.input_bytes > 64 ? s->m.input_bytes : 64;
        ok = len >= s->m.input_bytes && len <= longest;
        for (k = 0; ok && k < 3; k++)
            ok &= hid_field_get(&s->m.axis[k], data, len, &v[k]) == 0;
        if (!ok) {
            device_count(dev, FLUXCAL_DEVICE_CORRUPT, 1);
            continue;
        }
        out[*got].t_s = device_elapsed_s(&s->start);
        for (k = 0; k < 3; k++)
            out[*got].b_nT[k] = (double)v[k] * s->scale[k] + s->offset[k];
        out[*got].ref_nT = NAN;
        (*got)++;
    }
    return FLUXCAL_DEVICE_OK;
}

static void hid_close_device(void *priv)
{
    hid_sensor *s = priv;
    if (s->handle != NULL)
        s->api.close(s->handle);
    unload_hidapi(&s->api);
}

static void hid_enumerate_devices(void (*found)(void *context, const char *uri,
                                                const char *description),
                                  void *context)
{
    hidapi api;
    struct hid_device_info *list, *d;
    if (load_hidapi(&api, "hidraw") < 0)
        return;
    list = api.enumerate(0, 0);
    for (d = list; d != NULL; d = d->next) {
        unsigned char descriptor[HID_REPORT_MAX];
        struct hid_device_info *earlier;
        int repeated = 0;
        hid_magnetometer m;
        const char *why;
        char serial[128], product[128], uri[200], description[300];
        long n;
        /* hidapi lists a device once per top-level collection. */
        for (earlier = list; earlier != d; earlier = earlier->next)
            repeated |= strcmp(earlier->path, d->path) == 0;
        if (repeated)
            continue;
        n = read_descriptor(d->path, descriptor, sizeof descriptor);
        if (n <= 0 || hid_parse_magnetometer(descriptor, (size_t)n, &m, &why) < 0)
            continue;
        narrow(d->serial_number, serial, sizeof serial);
        narrow(d->product_string, product, sizeof product);
        snprintf(uri, sizeof uri, "hid:%04x:%04x%s%s", d->vendor_id, d->product_id,
                 serial[0] ? ":" : "", serial);
        snprintf(description, sizeof description, "%s (HID Sensor magnetometer, %s)",
                 product[0] ? product : "HID device", d->path);
        found(context, uri, description);
    }
    api.free_enumeration(list);
    unload_hidapi(&api);
}

const device_backend device_backend_hid = {
    "hid",           sizeof(hid_sensor), hid_open_device,
    hid_read_device, hid_close_device,   hid_enumerate_devices};
