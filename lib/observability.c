/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

double fluxcal_field_error(int i, double sd, const double x[9], double field)
{
    double offset = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    return i < 3 ? sd * field / fmax(field, offset) : sd * field;
}

unsigned int fluxcal_unobservable_mask(const double stddev[9], const double x[9], double field,
                                       double limit)
{
    unsigned int mask = 0;
    int i;
    for (i = 0; i < 9; i++)
        if (!(fluxcal_field_error(i, stddev[i], x, field) <= limit * field))
            mask |= FLUXCAL_PARAM_BIT(i);
    return mask;
}
