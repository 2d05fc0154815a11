/* SPDX-License-Identifier: GPL-3.0-or-later */
/* usb:VVVV:PPPP[:SERIAL][,rate=HZ][,transfers=N]: an instrument speaking
 * docs/usb-protocol.md, read with libusb's asynchronous API and several
 * bulk transfers in flight. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <libusb.h>

#include "backend.h"
#include "numtext.h"
#include "usb_frame.h"

#define USB_SUBCLASS 0x46
#define USB_PROTOCOL 0x01
#define REQ_GET_INFO 0x01
#define REQ_START 0x02
#define REQ_STOP 0x03
#define REQ_SET_RATE 0x04
#define TRANSFER_FRAMES 400
#define TRANSFER_BYTES (TRANSFER_FRAMES * USB_FRAME_SIZE)
#define MAX_TRANSFERS 32
#define CONTROL_TIMEOUT_MS 1000
#define STALLS_IN_A_ROW 10

typedef struct usb_device {
    libusb_context *ctx;
    libusb_device_handle *handle;
    int interface, endpoint, claimed, streaming;
    struct libusb_transfer *transfer[MAX_TRANSFERS];
    unsigned char *buffer[MAX_TRANSFERS];
    int n_transfers, in_flight;
    /* Completed transfers, in completion order, waiting to be decoded. */
    int ready[MAX_TRANSFERS], ready_head, ready_count;
    size_t ready_offset; /* bytes of ready[ready_head] already decoded */
    int stalled[MAX_TRANSFERS], stalls_in_a_row;
    int gone, failed;
    usb_frame_decoder decoder;
    fluxcal_device *dev;
} usb_device;

/* The protocol's interface and its bulk IN endpoint, or -1. */
static int find_interface(libusb_device *device, int *interface, int *endpoint)
{
    struct libusb_config_descriptor *config;
    int i, j, k, found = -1;
    if (libusb_get_active_config_descriptor(device, &config) != 0 &&
        libusb_get_config_descriptor(device, 0, &config) != 0)
        return -1;
    for (i = 0; i < config->bNumInterfaces && found < 0; i++)
        for (j = 0; j < config->interface[i].num_altsetting && found < 0; j++) {
            const struct libusb_interface_descriptor *d = &config->interface[i].altsetting[j];
            if (d->bInterfaceClass != LIBUSB_CLASS_VENDOR_SPEC ||
                d->bInterfaceSubClass != USB_SUBCLASS || d->bInterfaceProtocol != USB_PROTOCOL)
                continue;
            for (k = 0; k < d->bNumEndpoints; k++) {
                const struct libusb_endpoint_descriptor *e = &d->endpoint[k];
                if ((e->bEndpointAddress & LIBUSB_ENDPOINT_IN) &&
                    (e->bmAttributes & 3) == LIBUSB_TRANSFER_TYPE_BULK) {
                    *interface = d->bInterfaceNumber;
                    *endpoint = e->bEndpointAddress;
                    found = 0;
                    break;
                }
            }
        }
    libusb_free_config_descriptor(config);
    return found;
}

static void string_of(libusb_device_handle *h, uint8_t index, char *out, size_t size)
{
    out[0] = '\0';
    if (index == 0 ||
        libusb_get_string_descriptor_ascii(h, index, (unsigned char *)out, (int)size) < 0)
        out[0] = '\0';
}

static void LIBUSB_CALL on_transfer(struct libusb_transfer *t)
{
    usb_device *u = t->user_data;
    int index = -1, i;
    for (i = 0; i < u->n_transfers; i++)
        if (u->transfer[i] == t)
            index = i;
    u->in_flight--;
    switch (t->status) {
    case LIBUSB_TRANSFER_COMPLETED:
        u->stalls_in_a_row = 0;
        u->ready[(u->ready_head + u->ready_count) % MAX_TRANSFERS] = index;
        u->ready_count++;
        break;
    case LIBUSB_TRANSFER_STALL:
        u->stalled[index] = 1;
        break;
    case LIBUSB_TRANSFER_NO_DEVICE:
        u->gone = 1;
        break;
    case LIBUSB_TRANSFER_CANCELLED:
        break;
    default:
        u->failed = 1;
        break;
    }
}

static int submit(usb_device *u, int i)
{
    int rc = libusb_submit_transfer(u->transfer[i]);
    if (rc == 0)
        u->in_flight++;
    else if (rc == LIBUSB_ERROR_NO_DEVICE)
        u->gone = 1;
    return rc;
}

static void shut_down(usb_device *u)
{
    int i, tries;
    struct timeval tv = {0, 100000};
    for (i = 0; i < u->n_transfers; i++)
        if (u->transfer[i] != NULL)
            libusb_cancel_transfer(u->transfer[i]);
    /* Reap them all (a device that went away still completes them, with an
     * error), but give up after a second rather than hang in close. */
    for (tries = 0; u->in_flight > 0 && tries < 10; tries++)
        if (libusb_handle_events_timeout_completed(u->ctx, &tv, NULL) != 0)
            break;
    if (u->streaming && !u->gone)
        libusb_control_transfer(u->handle, 0x41, REQ_STOP, 0, (uint16_t)u->interface, NULL, 0,
                                CONTROL_TIMEOUT_MS);
    /* A transfer still in flight (the device went away) must not be freed. */
    for (i = 0; i < u->n_transfers; i++)
        if (u->transfer[i] != NULL && u->in_flight == 0) {
            libusb_free_transfer(u->transfer[i]);
            free(u->buffer[i]);
        }
    if (u->claimed)
        libusb_release_interface(u->handle, u->interface);
    if (u->handle != NULL)
        libusb_close(u->handle);
    if (u->ctx != NULL)
        libusb_exit(u->ctx);
}

static int usb_open(fluxcal_device *dev, void *priv, const char *options, size_t count_hint,
                    char *message, size_t size)
{
    usb_device *u = priv;
    device_ids m;
    const char *cursor, *key, *value;
    size_t key_len, value_len;
    libusb_device **list = NULL;
    ssize_t n, i;
    double rate = 0.0;
    int item, rc, transfers = 8;
    unsigned char info[8];
    char serial[128] = "", product[128] = "", text[160];
    (void)count_hint;
    if (device_parse_ids("usb", options, &m, &cursor, message, size) < 0)
        return FLUXCAL_DEVICE_ERR_USAGE;
    while ((item = device_next_option(&cursor, &key, &key_len, &value, &value_len)) != 0) {
        double v;
        if (item < 0 || num_parse(value, value_len, &v) != NUM_OK)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "usb: option '%.*s': expected key=number", (int)key_len, key);
        if (device_key_is(key, key_len, "rate") && v > 0.0 && v <= 4e6)
            rate = v;
        else if (device_key_is(key, key_len, "transfers") && v >= 1 && v <= MAX_TRANSFERS &&
                 v == floor(v))
            transfers = (int)v;
        else
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_USAGE,
                               "usb: option '%.*s' is not known or out of range (rate=HZ, "
                               "transfers=1..%d)",
                               (int)key_len, key, MAX_TRANSFERS);
    }
    u->dev = dev;
    if ((rc = libusb_init(&u->ctx)) != 0)
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_UNSUPPORTED, "usb: libusb: %s",
                           libusb_strerror(rc));
    n = libusb_get_device_list(u->ctx, &list);
    for (i = 0; i < n && u->handle == NULL; i++) {
        struct libusb_device_descriptor d;
        libusb_device_handle *h;
        int interface, endpoint;
        if (libusb_get_device_descriptor(list[i], &d) != 0 || d.idVendor != m.vid ||
            d.idProduct != m.pid || find_interface(list[i], &interface, &endpoint) != 0 ||
            libusb_open(list[i], &h) != 0)
            continue;
        string_of(h, d.iSerialNumber, serial, sizeof serial);
        if (m.serial[0] != '\0' && strcmp(serial, m.serial) != 0) {
            libusb_close(h);
            continue;
        }
        string_of(h, d.iProduct, product, sizeof product);
        u->handle = h;
        u->interface = interface;
        u->endpoint = endpoint;
    }
    if (n >= 0) /* even an empty list is allocated */
        libusb_free_device_list(list, 1);
    if (u->handle == NULL) {
        libusb_exit(u->ctx);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_NOT_FOUND,
                           "usb:%04x:%04x%s%s: no such device with the fluxcal streaming "
                           "interface (docs/usb-protocol.md)",
                           m.vid, m.pid, m.serial[0] ? ":" : "", m.serial);
    }
    libusb_set_auto_detach_kernel_driver(u->handle, 1);
    if ((rc = libusb_claim_interface(u->handle, u->interface)) != 0) {
        shut_down(u);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                           "usb:%04x:%04x: cannot claim interface %d: %s", m.vid, m.pid,
                           u->interface, libusb_strerror(rc));
    }
    u->claimed = 1;
    rc = libusb_control_transfer(u->handle, 0xC1, REQ_GET_INFO, 0, (uint16_t)u->interface, info,
                                 sizeof info, CONTROL_TIMEOUT_MS);
    if (rc != (int)sizeof info || info[0] != USB_FRAME_VERSION ||
        (info[2] | info[3] << 8) != USB_FRAME_SIZE) {
        shut_down(u);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_PROTOCOL,
                           "usb:%04x:%04x: GET_INFO %s (protocol version 1, 40-byte frames "
                           "expected)",
                           m.vid, m.pid, rc < 0 ? libusb_strerror(rc) : "answered something else");
    }
    if (rate > 0.0) {
        unsigned long mhz = (unsigned long)floor(rate * 1000.0 + 0.5);
        unsigned char data[4] = {(unsigned char)mhz, (unsigned char)(mhz >> 8),
                                 (unsigned char)(mhz >> 16), (unsigned char)(mhz >> 24)};
        rc = libusb_control_transfer(u->handle, 0x41, REQ_SET_RATE, 0, (uint16_t)u->interface, data,
                                     sizeof data, CONTROL_TIMEOUT_MS);
        if (rc != (int)sizeof data) {
            shut_down(u);
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                               "usb:%04x:%04x: the device refused rate %g Hz: %s", m.vid, m.pid,
                               rate, rc < 0 ? libusb_strerror(rc) : "short transfer");
        }
    }
    usb_frame_decoder_init(&u->decoder);
    u->n_transfers = transfers;
    for (i = 0; i < transfers; i++) {
        u->transfer[i] = libusb_alloc_transfer(0);
        u->buffer[i] = malloc(TRANSFER_BYTES);
        if (u->transfer[i] == NULL || u->buffer[i] == NULL) {
            shut_down(u);
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_MEMORY, "out of memory");
        }
        libusb_fill_bulk_transfer(u->transfer[i], u->handle, (unsigned char)u->endpoint,
                                  u->buffer[i], TRANSFER_BYTES, on_transfer, u, 0);
    }
    rc = libusb_control_transfer(u->handle, 0x41, REQ_START, 0, (uint16_t)u->interface, NULL, 0,
                                 CONTROL_TIMEOUT_MS);
    if (rc != 0) {
        shut_down(u);
        return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "usb:%04x:%04x: START failed: %s",
                           m.vid, m.pid, libusb_strerror(rc));
    }
    u->streaming = 1;
    for (i = 0; i < transfers; i++)
        if (submit(u, (int)i) != 0) {
            shut_down(u);
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                               "usb:%04x:%04x: cannot start the bulk transfers", m.vid, m.pid);
        }
    device_set_reference(dev, info[1] & 1);
    device_set_over_range(dev, 1); /* every frame has the flag (docs/usb-protocol.md) */
    device_add_identity(dev, "usb", m.vid, m.pid, serial, product);
    if (rate == 0.0)
        rate = (double)((unsigned long)info[4] | (unsigned long)info[5] << 8 |
                        (unsigned long)info[6] << 16 | (unsigned long)info[7] << 24) /
               1000.0;
    snprintf(text, sizeof text, "%.6g", rate);
    device_add_metadata(dev, "usb.rate_hz", text);
    return FLUXCAL_DEVICE_OK;
}

/* Decode what has completed into out; resubmit each transfer once read. */
static void drain(usb_device *u, fluxcal_reading *out, size_t max, size_t *got)
{
    while (u->ready_count > 0 && *got < max) {
        int i = u->ready[u->ready_head];
        struct libusb_transfer *t = u->transfer[i];
        size_t used;
        unsigned long long corrupt = u->decoder.corrupt, lost = u->decoder.lost,
                           gaps = u->decoder.gaps;
        unsigned char *flags = device_over_range(u->dev);
        u->decoder.over_range = flags != NULL ? flags + *got : NULL;
        *got += usb_frame_decode(&u->decoder, t->buffer + u->ready_offset,
                                 (size_t)t->actual_length - u->ready_offset, out + *got, max - *got,
                                 &used);
        device_count(u->dev, FLUXCAL_DEVICE_CORRUPT, u->decoder.corrupt - corrupt);
        device_count(u->dev, FLUXCAL_DEVICE_LOST, u->decoder.lost - lost);
        device_count(u->dev, FLUXCAL_DEVICE_GAPS, u->decoder.gaps - gaps);
        u->ready_offset += used;
        if (u->ready_offset < (size_t)t->actual_length)
            break; /* out is full; the rest next time */
        u->ready_offset = 0;
        u->ready_head = (u->ready_head + 1) % MAX_TRANSFERS;
        u->ready_count--;
        submit(u, i);
    }
}

static int usb_read(fluxcal_device *dev, void *priv, fluxcal_reading *out, double *temperature_C,
                    size_t max, int timeout_ms, size_t *got, char *message, size_t size)
{
    usb_device *u = priv;
    struct timespec start;
    (void)temperature_C; /* measures none */
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        long waited_ms, left_ms;
        struct timeval tv;
        int i, rc;
        drain(u, out, max, got);
        if (*got > 0)
            return FLUXCAL_DEVICE_OK;
        if (u->gone)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_GONE,
                               "usb: the device went away (unplugged?)");
        if (u->failed)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "usb: a bulk transfer failed");
        for (i = 0; i < u->n_transfers; i++)
            if (u->stalled[i]) {
                u->stalled[i] = 0;
                device_count(dev, FLUXCAL_DEVICE_STALLS, 1);
                if (++u->stalls_in_a_row > STALLS_IN_A_ROW)
                    return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO,
                                       "usb: the endpoint keeps stalling (%d times in a row)",
                                       STALLS_IN_A_ROW);
                rc = libusb_clear_halt(u->handle, (unsigned char)u->endpoint);
                if (rc == LIBUSB_ERROR_NO_DEVICE)
                    u->gone = 1;
                else
                    submit(u, i);
            }
        waited_ms = (long)(device_elapsed_s(&start) * 1000.0);
        left_ms = timeout_ms - waited_ms;
        if (left_ms <= 0 && waited_ms > 0)
            return FLUXCAL_DEVICE_TIMEOUT;
        if (left_ms < 1)
            left_ms = 1;
        tv.tv_sec = left_ms / 1000;
        tv.tv_usec = (left_ms % 1000) * 1000;
        rc = libusb_handle_events_timeout_completed(u->ctx, &tv, NULL);
        if (rc != 0 && rc != LIBUSB_ERROR_INTERRUPTED && rc != LIBUSB_ERROR_TIMEOUT)
            return device_fail(message, size, FLUXCAL_DEVICE_ERR_IO, "usb: %s",
                               libusb_strerror(rc));
    }
}

static void usb_close(void *priv)
{
    shut_down(priv);
}

static void usb_enumerate(void (*found)(void *context, const char *uri, const char *description),
                          void *context)
{
    libusb_context *ctx;
    libusb_device **list;
    ssize_t n, i;
    if (libusb_init(&ctx) != 0)
        return;
    n = libusb_get_device_list(ctx, &list);
    for (i = 0; i < n; i++) {
        struct libusb_device_descriptor d;
        libusb_device_handle *h;
        int interface, endpoint;
        char serial[128] = "", product[128] = "", uri[160], description[200];
        if (libusb_get_device_descriptor(list[i], &d) != 0 ||
            find_interface(list[i], &interface, &endpoint) != 0)
            continue;
        if (libusb_open(list[i], &h) == 0) {
            string_of(h, d.iSerialNumber, serial, sizeof serial);
            string_of(h, d.iProduct, product, sizeof product);
            libusb_close(h);
        }
        snprintf(uri, sizeof uri, "usb:%04x:%04x%s%s", d.idVendor, d.idProduct,
                 serial[0] ? ":" : "", serial);
        snprintf(description, sizeof description, "%s (fluxcal USB streaming protocol)",
                 product[0] ? product : "USB instrument");
        found(context, uri, description);
    }
    if (n >= 0) /* even an empty list is allocated */
        libusb_free_device_list(list, 1);
    libusb_exit(ctx);
}

const device_backend device_backend_usb = {"usb",    sizeof(usb_device), usb_open,
                                           usb_read, usb_close,          usb_enumerate};
