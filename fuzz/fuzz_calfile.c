/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a calibration file, through
 * libfluxcal-file's reader. What it refuses it says why without a file's
 * name; what it accepts can correct readings, writes, and reads back as the
 * same record, to the rounding of the angles' trip through degrees (the
 * file's unit) and back. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int close_enough(double a, double b)
{
    return a == b || fabs(a - b) <= 8 * 2.2204460492503131e-16 * fmax(fabs(a), fabs(b));
}

/* Compare the angle-bearing values to rounding, then zero them in both, so
 * that what is left must match to the byte. */
static int angles_agree(double *a, double *b, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (!close_enough(a[i], b[i]))
            return 0;
        a[i] = b[i] = 0.0;
    }
    return 1;
}

static int matrix_angles_agree(double *a, double *b, size_t dim)
{
    size_t i, j;
    for (i = 0; i < dim; i++)
        for (j = 0; j < dim; j++)
            if (((i >= 6 && i < 9) || (j >= 6 && j < 9)) &&
                !angles_agree(a + dim * i + j, b + dim * i + j, 1))
                return 0;
    return 1;
}

static int same_record(fluxcal_calibration *a, fluxcal_calibration *b)
{
    return angles_agree(a->params.nonorth_rad, b->params.nonorth_rad, 3) &&
           angles_agree(a->stddev + 6, b->stddev + 6, 3) &&
           angles_agree(a->rotation_rad, b->rotation_rad, 3) &&
           angles_agree(a->rotation_stddev_rad, b->rotation_stddev_rad, 3) &&
           matrix_angles_agree(a->covariance, b->covariance, 9) &&
           matrix_angles_agree(a->thermal_covariance, b->thermal_covariance, 15) &&
           memcmp(a, b, sizeof *a) == 0;
}

static char *written(const fluxcal_calibration *c)
{
    size_t needed = 0;
    char *text;
    if (fluxcal_calibration_write(c, NULL, 0, &needed) != FLUXCAL_ERR_BUFFER_TOO_SMALL)
        abort(); /* what was read must be writable */
    text = malloc(needed);
    if (text == NULL)
        abort();
    if (fluxcal_calibration_write(c, text, needed, &needed) != FLUXCAL_OK)
        abort();
    return text;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fluxcal_calibration c, back;
    char message[800], *text;
    int rc = fluxcal_calibration_read((const char *)data, size, &c, message, sizeof message);
    if (rc != FLUXCAL_OK) {
        if (rc != FLUXCAL_ERR_BAD_FILE || message[0] == '\0')
            abort();
        return 0;
    }
    if (fluxcal_calibration_check(&c) != FLUXCAL_OK)
        abort();
    text = written(&c);
    if (fluxcal_calibration_read(text, strlen(text), &back, message, sizeof message) != FLUXCAL_OK)
        abort();
    free(text);
    if (!same_record(&c, &back))
        abort();
    return 0;
}
