/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "usb_frame.h"

#include <math.h>
#include <string.h>

#include <zlib.h>

void usb_frame_decoder_init(usb_frame_decoder *d)
{
    memset(d, 0, sizeof *d);
}

static uint32_t u32_at(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t u64_at(const unsigned char *p)
{
    return (uint64_t)u32_at(p) | (uint64_t)u32_at(p + 4) << 32;
}

static int32_t i32_at(const unsigned char *p)
{
    uint32_t u = u32_at(p);
    return u <= 0x7FFFFFFFu ? (int32_t)u : -(int32_t)(0xFFFFFFFFu - u) - 1;
}

static float f32_at(const unsigned char *p)
{
    uint32_t u = u32_at(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* 1 with *r set for a good frame, 0 for a corrupt one. */
static int decode_one(usb_frame_decoder *d, const unsigned char *f, fluxcal_reading *r)
{
    uint32_t sequence;
    uint64_t time_us;
    double scale;
    unsigned flags;
    if ((uint32_t)crc32(0L, f, 36) != u32_at(f + 36) || f[2] != USB_FRAME_VERSION)
        return 0;
    flags = f[3];
    scale = (double)f32_at(f + 28);
    if (!(scale > 0.0) || !isfinite(scale) || (flags & USB_FRAME_FLAG_FAULT))
        return 0;
    sequence = u32_at(f + 4);
    if (d->have_sequence && sequence != (uint32_t)(d->last_sequence + 1u)) {
        uint32_t missing = sequence - (uint32_t)(d->last_sequence + 1u);
        /* Frames dropped as corrupt since the last good one filled some of
         * the missing numbers: they arrived, damaged, and count as corrupt.
         * Far "behind" is a restart or a repeat, not 4 billion lost frames. */
        if (missing >= 0x80000000u)
            d->gaps++;
        else if (missing > d->corrupt_since_good) {
            d->gaps++;
            d->lost += missing - d->corrupt_since_good;
        }
    }
    d->corrupt_since_good = 0;
    d->have_sequence = 1;
    d->last_sequence = sequence;
    time_us = u64_at(f + 8);
    if (!d->have_time) {
        d->first_time_us = time_us;
        d->have_time = 1;
    }
    r->t_s = (double)(int64_t)(time_us - d->first_time_us) / 1e6;
    r->b_nT[0] = (double)i32_at(f + 16) * scale;
    r->b_nT[1] = (double)i32_at(f + 20) * scale;
    r->b_nT[2] = (double)i32_at(f + 24) * scale;
    r->ref_nT = (flags & USB_FRAME_FLAG_REFERENCE) ? (double)u32_at(f + 32) / 1e3 : NAN;
    d->last_over_range = (flags & USB_FRAME_FLAG_OVER_RANGE) != 0;
    return 1;
}

/* Whether a sync word may start at p[0] (of avail bytes): "FX", or an F
 * with nothing after it yet. */
static int sync_at(const unsigned char *p, size_t avail)
{
    return p[0] == 0x46 && (avail < 2 || p[1] == 0x58);
}

/* A candidate frame at stream offset `at` failed its checks: one corrupt
 * frame, unless it starts inside the last one counted. */
static void count_corrupt(usb_frame_decoder *d, unsigned long long at)
{
    if (at >= d->dead_until) {
        d->corrupt++;
        d->corrupt_since_good++;
        d->dead_until = at + USB_FRAME_SIZE;
    }
}

/* The frame begun in earlier transfers, completed from data: candidates at
 * each sync word within the carried bytes, in order. Returns the data bytes
 * consumed, with *decoded set when one decoded into r; when none does, the
 * carry is dropped and nothing of data is consumed, so that the search goes
 * on from data's first byte (a good frame may start there). */
static size_t finish_carry(usb_frame_decoder *d, const unsigned char *data, size_t len,
                           fluxcal_reading *r, int *decoded)
{
    unsigned char window[2 * USB_FRAME_SIZE];
    size_t carried = d->carry_len, extra = len < USB_FRAME_SIZE ? len : USB_FRAME_SIZE;
    size_t avail = carried + extra, p;
    unsigned long long base = d->position - carried; /* stream offset of window[0] */
    *decoded = 0;
    memcpy(window, d->carry, carried);
    memcpy(window + carried, data, extra);
    d->carry_len = 0;
    for (p = 0; p < carried; p++) {
        if (!sync_at(window + p, avail - p))
            continue;
        if (avail - p < USB_FRAME_SIZE) { /* still short: wait for more */
            memcpy(d->carry, window + p, avail - p);
            d->carry_len = avail - p;
            return len;
        }
        if (decode_one(d, window + p, r)) {
            *decoded = 1;
            d->dead_until = base + p + USB_FRAME_SIZE;
            return p + USB_FRAME_SIZE - carried;
        }
        count_corrupt(d, base + p);
    }
    return 0;
}

size_t usb_frame_decode(usb_frame_decoder *d, const unsigned char *data, size_t len,
                        fluxcal_reading *out, size_t max, size_t *used)
{
    size_t n = 0, i = 0;
    if (d->carry_len > 0 && len > 0 && max > 0) {
        int decoded;
        i = finish_carry(d, data, len, &out[n], &decoded);
        if (decoded && d->over_range != NULL)
            d->over_range[n] = (unsigned char)d->last_over_range;
        n += (size_t)decoded;
    }
    while (i < len && n < max && d->carry_len == 0) {
        if (!sync_at(data + i, len - i)) {
            i++;
            continue;
        }
        if (len - i < USB_FRAME_SIZE) {
            memcpy(d->carry, data + i, len - i);
            d->carry_len = len - i;
            i = len;
            break;
        }
        if (decode_one(d, data + i, &out[n])) {
            if (d->over_range != NULL)
                d->over_range[n] = (unsigned char)d->last_over_range;
            n++;
            i += USB_FRAME_SIZE;
            d->dead_until = d->position + i;
            continue;
        }
        count_corrupt(d, d->position + i);
        i++;
    }
    *used = i;
    d->position += i;
    return n;
}
