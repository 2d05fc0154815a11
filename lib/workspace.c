/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

int fluxcal_workspace_claim(void *workspace, size_t have, size_t need)
{
    if (workspace == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if ((uintptr_t)workspace % FLUXCAL_WORKSPACE_ALIGNMENT != 0)
        return FLUXCAL_ERR_WORKSPACE_MISALIGNED;
    if (have < need)
        return FLUXCAL_ERR_WORKSPACE_TOO_SMALL;
    memset(workspace, 0, need);
    return FLUXCAL_OK;
}

int fluxcal_all_finite(const double *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}
