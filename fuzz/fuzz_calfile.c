/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a calibration file, through the CLI's
 * reader. What it accepts has valid parameters, and the file written from
 * it reads back as the same calibration. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "calfile.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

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
        memcmp(&back.params, &c.params, sizeof c.params) != 0)
        abort();
    free(text);
    return 0;
}
