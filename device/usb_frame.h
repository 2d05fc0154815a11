/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Decoding the USB protocol's frame stream (docs/usb-protocol.md). Pure
 * computation over bytes, separate from libusb so that it can be fuzzed. */
#ifndef FLUXCAL_DEVICE_USB_FRAME_H
#define FLUXCAL_DEVICE_USB_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include <fluxcal/device.h>

#define USB_FRAME_SIZE 40
#define USB_FRAME_VERSION 1
#define USB_FRAME_FLAG_REFERENCE 0x01u
#define USB_FRAME_FLAG_OVER_RANGE 0x02u
#define USB_FRAME_FLAG_FAULT 0x04u

typedef struct usb_frame_decoder {
    unsigned char carry[USB_FRAME_SIZE]; /* the start of a frame split across transfers */
    size_t carry_len;
    int have_sequence;
    uint32_t last_sequence;
    int have_time;
    uint64_t first_time_us;
    unsigned long long lost, gaps, corrupt;
    unsigned long long corrupt_since_good; /* dropped since the last good frame */
    /* Offsets in the whole stream: of the next transfer's first byte, and
     * the end of the last frame counted corrupt (a false sync word inside
     * it, in this transfer or the next, is not another corrupt frame). */
    unsigned long long position, dead_until;
    /* When not NULL, each call's readings' over-range flags (1 where the
     * instrument flagged an axis beyond its range), in the order of out;
     * the caller points it at the room for them before each call. */
    unsigned char *over_range;
    int last_over_range; /* the last frame decoded's flag */
} usb_frame_decoder;

void usb_frame_decoder_init(usb_frame_decoder *d);

/* Decode the bytes of one transfer, appending readings to out (room for
 * max). Returns how many were written; *used says how many input bytes
 * were consumed (less than len only when out filled up: feed the rest
 * again). */
size_t usb_frame_decode(usb_frame_decoder *d, const unsigned char *data, size_t len,
                        fluxcal_reading *out, size_t max, size_t *used);

#endif
