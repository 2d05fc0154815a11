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
    return 1;
}

size_t usb_frame_decode(usb_frame_decoder *d, const unsigned char *data, size_t len,
                        fluxcal_reading *out, size_t max, size_t *used)
{
    size_t n = 0, i = 0;
    d->dead_until = 0;
    /* A frame begun in the last transfer. */
    while (d->carry_len > 0 && i < len && n < max) {
        size_t take = USB_FRAME_SIZE - d->carry_len;
        if (take > len - i)
            take = len - i;
        memcpy(d->carry + d->carry_len, data + i, take);
        d->carry_len += take;
        i += take;
        if (d->carry_len < USB_FRAME_SIZE)
            break;
        if (decode_one(d, d->carry, &out[n]))
            n++;
        else {
            d->corrupt++;
            d->corrupt_since_good++;
        }
        d->carry_len = 0;
    }
    while (i < len && n < max && d->carry_len == 0) {
        if (data[i] != 0x46 || (i + 1 < len && data[i + 1] != 0x58)) {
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
            n++;
            i += USB_FRAME_SIZE;
            d->dead_until = i;
            continue;
        }
        /* Count a bad frame once, not again for each false sync inside it. */
        if (i >= d->dead_until) {
            d->corrupt++;
            d->corrupt_since_good++;
            d->dead_until = i + USB_FRAME_SIZE;
        }
        i++;
    }
    *used = i;
    return n;
}
