/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

#define FLUXCAL_PI 3.14159265358979323846

int fluxcal_coverage_cell(const double direction[3])
{
    double norm, z, phi;
    int band, sector;
    if (direction == NULL || !fluxcal_all_finite(direction, 3))
        return -1;
    norm = sqrt(direction[0] * direction[0] + direction[1] * direction[1] +
                direction[2] * direction[2]);
    if (!(norm > 0.0) || !isfinite(norm))
        return -1;
    z = direction[2] / norm;
    band = (int)floor((z + 1.0) * 0.5 * FLUXCAL_COVERAGE_BANDS);
    if (band < 0)
        band = 0;
    if (band >= FLUXCAL_COVERAGE_BANDS)
        band = FLUXCAL_COVERAGE_BANDS - 1;
    phi = atan2(direction[1], direction[0]);
    if (phi < 0.0)
        phi += 2.0 * FLUXCAL_PI;
    sector = (int)floor(phi / (2.0 * FLUXCAL_PI) * FLUXCAL_COVERAGE_SECTORS);
    if (sector < 0)
        sector = 0;
    if (sector >= FLUXCAL_COVERAGE_SECTORS)
        sector = FLUXCAL_COVERAGE_SECTORS - 1;
    return band * FLUXCAL_COVERAGE_SECTORS + sector;
}

int fluxcal_coverage(const fluxcal_params *params, size_t n, const double *raw_nT,
                     double *fraction)
{
    unsigned char hit[FLUXCAL_COVERAGE_CELLS];
    sensor_map m;
    size_t k;
    int cells = 0;
    int rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (fraction == NULL || (n > 0 && raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    memset(hit, 0, sizeof hit);
    sensor_map_from_params(&m, params);
    for (k = 0; k < n; k++) {
        double w[3], u[3];
        int cell;
        sensor_map_correct(&m, raw_nT + 3 * k, w, u);
        cell = fluxcal_coverage_cell(u);
        if (cell >= 0 && !hit[cell]) {
            hit[cell] = 1;
            cells++;
        }
    }
    *fraction = (double)cells / FLUXCAL_COVERAGE_CELLS;
    return FLUXCAL_OK;
}
