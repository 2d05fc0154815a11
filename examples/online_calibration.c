/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Instrument software in a page: read a device through libfluxcal-device,
 * feed every reading to the extended Kalman filter, and print the running
 * estimate. Nothing here allocates per reading.
 *
 *   online_calibration URI FIELD_NT [COUNT]
 *   online_calibration "sim:count=2000" 50000 */
#include <stdio.h>
#include <stdlib.h>

#include <fluxcal/device.h>
#include <fluxcal/fluxcal.h>

int main(int argc, char **argv)
{
    static double workspace[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];
    fluxcal_reading batch[128];
    fluxcal_device_options device_options;
    fluxcal_ekf_options ekf_options;
    fluxcal_device *device;
    fluxcal_ekf *ekf;
    fluxcal_params p;
    char message[512];
    size_t wanted, seen = 0;
    int status = FLUXCAL_DEVICE_OK;
    if (argc < 3) {
        fprintf(stderr, "usage: %s URI FIELD_NT [COUNT]\n", argv[0]);
        return 2;
    }
    wanted = argc > 3 ? (size_t)strtoul(argv[3], NULL, 10) : 2000;
    fluxcal_device_options_init(&device_options, FLUXCAL_DEVICE_OPTIONS_VERSION);
    device_options.count_hint = wanted;
    if (fluxcal_device_open(argv[1], &device_options, &device, message, sizeof message) !=
        FLUXCAL_DEVICE_OK) {
        fprintf(stderr, "%s\n", message);
        return 1;
    }
    fluxcal_ekf_options_init(&ekf_options, FLUXCAL_EKF_OPTIONS_VERSION);
    ekf_options.field_nT = atof(argv[2]);
    if (fluxcal_ekf_init(workspace, sizeof workspace, &ekf_options, &ekf) != FLUXCAL_OK) {
        fprintf(stderr, "bad filter options\n");
        fluxcal_device_close(device);
        return 1;
    }
    while (seen < wanted) {
        size_t got = 0, i;
        status = fluxcal_device_read(device, batch, sizeof batch / sizeof batch[0], 1000, &got,
                                     message, sizeof message);
        for (i = 0; i < got; i++) {
            /* A refused reading leaves the filter as it was: skip it. */
            if (fluxcal_ekf_update(ekf, batch[i].b_nT, NULL) != FLUXCAL_OK)
                continue;
            if (++seen % 500 == 0) {
                fluxcal_ekf_estimate(ekf, &p);
                printf("%6zu readings: bias %8.2f %8.2f %8.2f nT, scale %.5f %.5f %.5f\n", seen,
                       p.bias_nT[0], p.bias_nT[1], p.bias_nT[2], p.scale[0], p.scale[1],
                       p.scale[2]);
            }
        }
        if (status == FLUXCAL_DEVICE_END || status < 0)
            break;
    }
    if (status < 0)
        fprintf(stderr, "%s\n", message);
    fluxcal_device_close(device);
    return status < 0 ? 1 : 0;
}
