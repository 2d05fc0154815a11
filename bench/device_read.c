/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Readings per second through a device, and the CPU the reading process
 * spends per reading: bench_device_read URI COUNT. With --decode-only COUNT
 * it decodes the USB protocol's frames from memory instead, the reference
 * the transport's cost is measured against (bench/device_usb.py). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include <fluxcal/device.h>
#include <zlib.h>

#include "usb_frame.h"

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double cpu_s(void)
{
    struct rusage u;
    getrusage(RUSAGE_SELF, &u);
    return (double)u.ru_utime.tv_sec + 1e-6 * (double)u.ru_utime.tv_usec +
           (double)u.ru_stime.tv_sec + 1e-6 * (double)u.ru_stime.tv_usec;
}

static void report(const char *what, size_t n, double wall, double cpu)
{
    printf("%s: %zu readings in %.3f s: %.0f readings/s, %.3f us CPU per reading\n", what, n, wall,
           (double)n / wall, 1e6 * cpu / (double)n);
}

static int decode_only(size_t count)
{
    enum { CHUNK = 400 };
    unsigned char *stream = malloc(CHUNK * USB_FRAME_SIZE);
    fluxcal_reading out[CHUNK];
    usb_frame_decoder d;
    size_t k, n = 0;
    double wall, cpu;
    if (stream == NULL)
        return 1;
    usb_frame_decoder_init(&d);
    wall = now_s();
    cpu = cpu_s();
    for (k = 0; n < count; k++) {
        size_t i, used;
        /* Frames are built here as a device would, then decoded. */
        for (i = 0; i < CHUNK; i++) {
            unsigned char *f = stream + i * USB_FRAME_SIZE;
            uint32_t sequence = (uint32_t)(k * CHUNK + i), crc;
            float scale = 0.5f;
            memset(f, 0, USB_FRAME_SIZE);
            f[0] = 'F';
            f[1] = 'X';
            f[2] = 1;
            memcpy(f + 4, &sequence, 4);
            memcpy(f + 16, &sequence, 4);
            memcpy(f + 28, &scale, 4);
            crc = (uint32_t)crc32(0L, f, 36);
            memcpy(f + 36, &crc, 4);
        }
        n += usb_frame_decode(&d, stream, CHUNK * USB_FRAME_SIZE, out, CHUNK, &used);
    }
    report("decode only", n, now_s() - wall, cpu_s() - cpu);
    free(stream);
    return d.lost + d.corrupt == 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    static fluxcal_reading buffer[4096];
    fluxcal_device *dev;
    fluxcal_device_options o;
    char message[512];
    size_t count, n = 0;
    double wall, cpu;
    if (argc == 3 && strcmp(argv[1], "--decode-only") == 0)
        return decode_only((size_t)strtoull(argv[2], NULL, 10));
    if (argc != 3) {
        fprintf(stderr, "usage: bench_device_read URI COUNT | --decode-only COUNT\n");
        return 2;
    }
    count = (size_t)strtoull(argv[2], NULL, 10);
    fluxcal_device_options_init(&o, FLUXCAL_DEVICE_OPTIONS_VERSION);
    o.count_hint = count;
    if (fluxcal_device_open(argv[1], &o, &dev, message, sizeof message) != FLUXCAL_DEVICE_OK) {
        fprintf(stderr, "%s\n", message);
        return 1;
    }
    wall = now_s();
    cpu = cpu_s();
    while (n < count) {
        size_t got, want = count - n < 4096 ? count - n : 4096;
        int status = fluxcal_device_read(dev, buffer, want, 1000, &got, message, sizeof message);
        n += got;
        if (status < 0 || status == FLUXCAL_DEVICE_END) {
            fprintf(stderr, "after %zu: %s\n", n, message);
            break;
        }
    }
    report(argv[1], n, now_s() - wall, cpu_s() - cpu);
    printf("lost %llu, corrupt %llu\n", fluxcal_device_counter(dev, FLUXCAL_DEVICE_LOST),
           fluxcal_device_counter(dev, FLUXCAL_DEVICE_CORRUPT));
    fluxcal_device_close(dev);
    return n == count ? 0 : 1;
}
