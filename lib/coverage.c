/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

#define FLUXCAL_PI 3.14159265358979323846

/* Cells per ring, from the cap at z = -1 to the cap at z = +1. */
static const int ring_cells[] = {1, 6, 11, 12, 11, 6, 1};
#define RINGS ((int)(sizeof ring_cells / sizeof ring_cells[0]))

/* atan2(y, x) in [0, 2 pi) to within 2e-5 rad: a minimax polynomial for
 * atan on [0, 1] (Abramowitz & Stegun 4.4.49's form), folded by octant. */
static double approx_angle(double y, double x)
{
    double ax = fabs(x), ay = fabs(y), a, s, r;
    if (ax == 0.0 && ay == 0.0)
        return 0.0;
    a = ax < ay ? ax / ay : ay / ax;
    s = a * a;
    r = a * (0.99997726 +
             s * (-0.33262347 +
                  s * (0.19354346 + s * (-0.11643287 + s * (0.05265332 + s * -0.01172120)))));
    if (ay > ax)
        r = 0.5 * FLUXCAL_PI - r;
    if (x < 0.0)
        r = FLUXCAL_PI - r;
    if (y < 0.0)
        r = -r;
    return r < 0.0 ? r + 2.0 * FLUXCAL_PI : r;
}

int fluxcal_coverage_cell(const double direction[3])
{
    double norm, height, phi, position, fraction;
    int ring, first = 0, sector;
    if (direction == NULL || !fluxcal_all_finite(direction, 3))
        return -1;
    norm = sqrt(direction[0] * direction[0] + direction[1] * direction[1] +
                direction[2] * direction[2]);
    if (!(norm > 0.0) || !isfinite(norm))
        return -1;
    /* cells lying below this direction, counted by area from z = -1 */
    height = (direction[2] / norm + 1.0) * 0.5 * FLUXCAL_COVERAGE_CELLS;
    for (ring = 0; ring < RINGS - 1; ring++) {
        if (height < first + ring_cells[ring])
            break;
        first += ring_cells[ring];
    }
    /* The polynomial decides the sector unless the angle lies within 1e-4
     * of a sector's edge (its error is under 2e-5 rad, an edge is 0.5 rad or
     * more wide); there atan2 decides, so the cells are atan2's exactly. */
    position = approx_angle(direction[1], direction[0]) / (2.0 * FLUXCAL_PI) * ring_cells[ring];
    fraction = position - floor(position);
    if (fraction < 1e-4 || fraction > 1.0 - 1e-4) {
        phi = atan2(direction[1], direction[0]);
        if (phi < 0.0)
            phi += 2.0 * FLUXCAL_PI;
        position = phi / (2.0 * FLUXCAL_PI) * ring_cells[ring];
    }
    sector = (int)floor(position);
    if (sector < 0)
        sector = 0;
    if (sector >= ring_cells[ring])
        sector = ring_cells[ring] - 1;
    return first + sector;
}

int fluxcal_coverage_cell_bounds(int cell, double *z_min, double *z_max, double *phi_min,
                                 double *phi_max)
{
    int ring, first = 0;
    if (cell < 0 || cell >= FLUXCAL_COVERAGE_CELLS || !z_min || !z_max || !phi_min || !phi_max)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (ring = 0; cell >= first + ring_cells[ring]; ring++)
        first += ring_cells[ring];
    *z_min = 2.0 * first / FLUXCAL_COVERAGE_CELLS - 1.0;
    *z_max = 2.0 * (first + ring_cells[ring]) / FLUXCAL_COVERAGE_CELLS - 1.0;
    *phi_min = 2.0 * FLUXCAL_PI * (cell - first) / ring_cells[ring];
    *phi_max = 2.0 * FLUXCAL_PI * (cell - first + 1) / ring_cells[ring];
    return FLUXCAL_OK;
}

int fluxcal_coverage(const fluxcal_params *params, size_t n, const double *raw_nT, double *fraction)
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
    for (k = 0; k < n && cells < FLUXCAL_COVERAGE_CELLS; k++) {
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
