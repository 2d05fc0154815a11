/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Instrument software in a page: correct every reading of a device with the
 * calibration `fluxcal-cli fit` wrote (or Python's Calibration.save). One
 * call corrects with a calibration of any kind; one with temperature terms
 * takes each reading's temperature from the device.
 *
 *   instrument URI CALIBRATION.json [COUNT]
 *   fluxcal-cli acquire --device sim:count=600,temperature=10/40,bias_tempco=1/-0.6/0.8 \
 *       --output chamber.csv
 *   fluxcal-cli fit chamber.csv --field 50000 --output calibration.json
 *   instrument sim:count=600,temperature=10/40,bias_tempco=1/-0.6/0.8 calibration.json
 *
 * Prints t,bx,by,bz of the corrected field (nT, 17 significant digits: the
 * doubles fluxcal-cli apply writes) and the reading's temperature when the
 * device gives one; the calibration's warnings go to standard error. Links
 * libfluxcal, libfluxcal-file and libfluxcal-device. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <fluxcal/device.h>
#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#define BLOCK 256

static void print_warnings(const fluxcal_calibration *cal)
{
    size_t i, count = fluxcal_calibration_warning_count(cal);
    for (i = 0; i < count; i++) {
        char text[1024];
        size_t needed;
        fluxcal_calibration_warning(cal, i, NULL, text, sizeof text, &needed);
        fprintf(stderr, "instrument: warning: %s\n", text);
    }
}

static void print_block(size_t n, const double *t_s, const double *corrected,
                        const double *temperature_C, int with_temperature)
{
    size_t k;
    for (k = 0; k < n; k++) {
        const double *b = corrected + 3 * k;
        printf("%.17g,%.17g,%.17g,%.17g", t_s[k], b[0], b[1], b[2]);
        if (with_temperature)
            printf(",%.17g", temperature_C[k]);
        putchar('\n');
    }
}

int main(int argc, char **argv)
{
    static fluxcal_calibration cal;
    static double t_s[BLOCK], raw[3 * BLOCK], corrected[3 * BLOCK], temperature_C[BLOCK];
    fluxcal_device_options device_options;
    fluxcal_device_columns columns;
    fluxcal_device *device;
    char message[1024];
    size_t wanted = 0, seen = 0;
    int status, with_temperature, needs_temperature, failed = 0;
    if (argc < 3) {
        fprintf(stderr, "usage: %s URI CALIBRATION.json [COUNT]\n", argv[0]);
        return 2;
    }
    if (argc > 3)
        wanted = (size_t)strtoul(argv[3], NULL, 10);

    if (fluxcal_calibration_load(argv[2], &cal, message, sizeof message) != FLUXCAL_OK) {
        fprintf(stderr, "instrument: %s\n", message);
        return 1;
    }
    print_warnings(&cal);

    fluxcal_device_options_init(&device_options, FLUXCAL_DEVICE_OPTIONS_VERSION);
    device_options.count_hint = wanted;
    if (fluxcal_device_open(argv[1], &device_options, &device, message, sizeof message) !=
        FLUXCAL_DEVICE_OK) {
        fprintf(stderr, "instrument: %s\n", message);
        return 1;
    }
    with_temperature = fluxcal_device_has_temperature(device);
    needs_temperature = fluxcal_calibration_needs_temperature(&cal);
    if (needs_temperature && !with_temperature) {
        fprintf(stderr,
                "instrument: %s has temperature terms (around %g degC); %s reports no "
                "temperature\n",
                argv[2], cal.t0_C, argv[1]);
        fluxcal_device_close(device);
        return 1;
    }

    fluxcal_device_columns_init(&columns, FLUXCAL_DEVICE_COLUMNS_VERSION);
    columns.t_s = t_s;
    columns.b_nT = raw;
    columns.temperature_C = temperature_C;
    printf("t,bx,by,bz%s\n", with_temperature ? ",temp" : "");
    for (;;) {
        size_t want = BLOCK, got = 0;
        if (wanted > 0 && wanted - seen < want)
            want = wanted - seen;
        if (want == 0)
            break;
        status = fluxcal_device_read_columns(device, &columns, want, 1000, &got, message,
                                             sizeof message);
        if (got > 0) {
            int rc = fluxcal_calibration_correct_n(
                &cal, got, raw, needs_temperature ? temperature_C : NULL, corrected);
            if (rc != FLUXCAL_OK) {
                fprintf(stderr, "instrument: reading %zu: %s\n", seen + 1, fluxcal_strerror(rc));
                failed = 1;
                break;
            }
            print_block(got, t_s, corrected, temperature_C, with_temperature);
            seen += got;
        }
        if (status == FLUXCAL_DEVICE_END)
            break;
        if (status < 0) {
            fprintf(stderr, "instrument: %s\n", message);
            failed = 1;
            break;
        }
    }
    fluxcal_device_close(device);
    if (fflush(stdout) != 0) {
        perror("instrument: standard output");
        failed = 1;
    }
    return failed;
}
