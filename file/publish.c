/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Whole files for the front ends that write from memory (the Python
 * binding's save and export): common/outfile's rules, the CLI's own. */
#include <stdio.h>

#include "file_internal.h"
#include "outfile.h"

int fluxcal_file_publish(const char *path, const void *data, size_t length, int replace,
                         const char *const *inputs, char *message, size_t message_size)
{
    char why[8400];
    outfile out;
    int rc;
    if (path == NULL || (data == NULL && length > 0))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = outfile_open(&out, path, replace != 0, inputs, why, sizeof why);
    if (rc == 0 && length > 0 && fwrite(data, 1, length, out.fp) != length) {
        snprintf(why, sizeof why, "%s: write error", path);
        outfile_abort(&out);
        rc = -1;
    } else if (rc == 0) {
        rc = outfile_commit(&out, why, sizeof why);
    }
    if (rc == 0)
        return FLUXCAL_OK;
    if (message != NULL && message_size > 0)
        file_copy(message, message_size, why);
    return rc == OUTFILE_EXISTS ? FLUXCAL_ERR_EXISTS : FLUXCAL_ERR_IO;
}
