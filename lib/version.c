/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

unsigned int fluxcal_version_number(void)
{
    return FLUXCAL_VERSION_NUMBER;
}

const char *fluxcal_version_string(void)
{
    return FLUXCAL_VERSION_STRING;
}
