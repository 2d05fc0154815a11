/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a calibration file, through the CLI's
 * reader. What it accepts has valid parameters, and the file written from
 * it reads back as the same calibration, to the rounding of the angles'
 * trip through degrees (the file's unit) and back. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "calfile.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int same_to_rounding(const fluxcal_params *a, const fluxcal_params *b)
{
    double x[9], y[9];
    int i;
    fluxcal_params_to_vector(a, x);
    fluxcal_params_to_vector(b, y);
    for (i = 0; i < 9; i++)
        if (!(fabs(x[i] - y[i]) <= 4 * 2.2204460492503131e-16 * fabs(x[i])))
            return 0;
    return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    calibration c, back;
    char message[800];
    char *text;
    if (calfile_parse_text((const char *)data, size, "fuzz.json", &c, message, sizeof message) <
        0) {
        if (strncmp(message, "fuzz.json", 9) != 0)
            abort();
        return 0;
    }
    if (fluxcal_params_check(&c.params) != FLUXCAL_OK)
        abort();
    text = calfile_format(&c, NULL, NULL, 0);
    if (text == NULL)
        return 0; /* out of memory */
    if (calfile_parse_text(text, strlen(text), "again.json", &back, message, sizeof message) < 0 ||
        !same_to_rounding(&back.params, &c.params))
        abort();
    free(text);
    return 0;
}
