/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "file_internal.h"

unsigned int fluxcal_file_version_number(void)
{
    return FLUXCAL_VERSION_NUMBER;
}
