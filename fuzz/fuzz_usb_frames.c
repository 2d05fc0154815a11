/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as the USB protocol's frame stream, fed in
 * pieces whose sizes the input's first byte chooses, into output buffers of
 * varying room. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "usb_frame.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    usb_frame_decoder d;
    fluxcal_reading out[8];
    size_t piece, room, i = 1;
    if (size == 0)
        return 0;
    piece = 1 + data[0] % 97;
    room = 1 + data[0] % 8;
    usb_frame_decoder_init(&d);
    while (i < size) {
        size_t len = size - i < piece ? size - i : piece, used, n, k;
        n = usb_frame_decode(&d, data + i, len, out, room, &used);
        if (used > len || n > room)
            __builtin_trap();
        for (k = 0; k < n; k++)
            if (!isfinite(out[k].b_nT[0]) || !isfinite(out[k].t_s))
                __builtin_trap();
        i += used;
        if (used == 0 && n == 0)
            __builtin_trap(); /* no progress: the caller would spin */
    }
    return 0;
}
