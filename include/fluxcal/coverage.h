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
 * attitudes reached, on an equal-area partition into FLUXCAL_COVERAGE_CELLS
 * cells of 4 pi / 48 sr each: a cap around each pole and five rings of 6,
 * 11, 12, 11 and 6 cells between them (Leopardi's zonal scheme: cells of
 * nearly equal width and height, no slivers at the poles). Ring boundaries
 * sit at z = 1 - 2 m / 48 for the cumulative cell counts m (Archimedes: area
 * is linear in z); each ring is cut into equal sectors of longitude.
 * Cells are numbered from the cap at z = -1 upwards, within a ring from +x
 * towards +y. The layout is fixed for ABI 1. */
#define FLUXCAL_COVERAGE_CELLS 48

/* The cell a direction falls in, or -1 for a zero or non-finite vector. */
FLUXCAL_API int fluxcal_coverage_cell(const double direction[3]);

/* The extent of a cell: z (the cosine of the angle from +z) from z_min to
 * z_max, longitude from phi_min to phi_max (rad, in [0, 2 pi]), so a tool can
 * draw the map. FLUXCAL_ERR_INVALID_ARGUMENT for a cell out of range. */
FLUXCAL_API int fluxcal_coverage_cell_bounds(int cell, double *z_min, double *z_max,
                                             double *phi_min, double *phi_max);

/* Correct n readings with params and report the fraction of cells hit
 * (0..1). Non-finite samples are skipped. */
FLUXCAL_API int fluxcal_coverage(const fluxcal_params *params, size_t n, const double *raw_nT,
                                 double *fraction);

#ifdef __cplusplus
}
#endif

#endif
