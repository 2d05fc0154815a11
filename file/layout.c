/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <stddef.h>

#include "file_internal.h"

static const fluxcal_member export_options[] = {
    {"version", FLUXCAL_MEMBER_UINT, 1, offsetof(fluxcal_export_options, version), NULL},
    {"format", FLUXCAL_MEMBER_TEXT, 1, offsetof(fluxcal_export_options, format), NULL},
    {"instance", FLUXCAL_MEMBER_INT, 1, offsetof(fluxcal_export_options, instance), NULL},
    {"system_id", FLUXCAL_MEMBER_INT, 1, offsetof(fluxcal_export_options, system_id), NULL},
    {"name", FLUXCAL_MEMBER_TEXT, 1, offsetof(fluxcal_export_options, name), NULL},
    {"source", FLUXCAL_MEMBER_TEXT, 1, offsetof(fluxcal_export_options, source), NULL},
};

const fluxcal_member *fluxcal_file_struct_layout(const char *struct_name, size_t *members,
                                                 size_t *size)
{
    int known = struct_name != NULL && strcmp(struct_name, "fluxcal_export_options") == 0;
    if (members != NULL)
        *members = known ? sizeof export_options / sizeof export_options[0] : 0;
    if (size != NULL)
        *size = known ? sizeof(fluxcal_export_options) : 0;
    return known ? export_options : NULL;
}
