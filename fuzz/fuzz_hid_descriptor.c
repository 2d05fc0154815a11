/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a HID report descriptor, then the fields
 * it finds read from and written to a report of any length. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "hid_descriptor.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    hid_magnetometer m;
    const char *why;
    unsigned char report[64];
    size_t report_len = size % (sizeof report + 1);
    int k;
    memset(report, 0x5A, sizeof report);
    if (hid_parse_magnetometer(data, size, &m, &why) != 0)
        return 0;
    for (k = 0; k < 3; k++) {
        int64_t v;
        if (hid_field_get(&m.axis[k], report, report_len, &v) == 0)
            hid_field_set(&m.axis[k], report, report_len, v);
    }
    hid_field_set(&m.reporting_state, report, report_len, m.reporting_state.value);
    hid_field_set(&m.report_interval, report, report_len, 100);
    return 0;
}
