/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_COVERAGE_H
#define FLUXCAL_COVERAGE_H

#include <stddef.h>
#include "export.h"
#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* How much of the sphere of field directions (in the sensor frame) the
 * attitudes reached. The sphere is cut into FLUXCAL_COVERAGE_BANDS bands of
 * equal height in z (hence equal area, by Archimedes) and each band into
 * FLUXCAL_COVERAGE_SECTORS equal sectors of longitude, so every cell has the
 * same area, 4 pi / FLUXCAL_COVERAGE_CELLS. Cell index = band * SECTORS +
 * sector, band 0 at z = -1, sector 0 starting at +x and going towards +y. */
#define FLUXCAL_COVERAGE_BANDS 4
#define FLUXCAL_COVERAGE_SECTORS 12
#define FLUXCAL_COVERAGE_CELLS (FLUXCAL_COVERAGE_BANDS * FLUXCAL_COVERAGE_SECTORS)

/* The cell a direction falls in, or -1 for a zero or non-finite vector. */
FLUXCAL_API int fluxcal_coverage_cell(const double direction[3]);

/* Correct n readings with params and report the fraction of cells hit
 * (0..1). Non-finite samples are skipped. */
FLUXCAL_API int fluxcal_coverage(const fluxcal_params *params, size_t n, const double *raw_nT,
                                 double *fraction);

#ifdef __cplusplus
}
#endif

#endif
