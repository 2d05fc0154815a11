/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

/* Eighth octaves from 2^-20 to 2^44 (nT): within 5 % of the median. */
enum { BINS_PER_OCTAVE = 8, LOWEST_OCTAVE = -20 };

void fluxcal_median_reset(fluxcal_median *m)
{
    memset(m, 0, sizeof *m);
}

void fluxcal_median_add(fluxcal_median *m, double v)
{
    /* the bin as a double first: an infinite or NaN value has none */
    double at = v > 0.0 ? floor(BINS_PER_OCTAVE * (log2(v) - LOWEST_OCTAVE)) : 0.0;
    m->bins[at >= 0.0 ? (at < FLUXCAL_MEDIAN_BINS ? (int)at : FLUXCAL_MEDIAN_BINS - 1) : 0]++;
    m->count++;
}

double fluxcal_median_value(const fluxcal_median *m)
{
    size_t below = 0;
    int b;
    for (b = 0; b < FLUXCAL_MEDIAN_BINS; b++) {
        below += m->bins[b];
        if (2 * below >= m->count)
            break;
    }
    return exp2((b + 0.5) / BINS_PER_OCTAVE + LOWEST_OCTAVE);
}
