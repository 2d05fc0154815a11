/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_GEOMAG_H
#define FLUXCAL_GEOMAG_H

#include "export.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The Earth's main field from IGRF-14, the 14th generation International
 * Geomagnetic Reference Field (IAGA Working Group V-MOD, 2024): spherical
 * harmonics to degree 13, coefficients every five years from 1900.0,
 * linear in time between them, and the predictive secular variation from
 * 2025.0 to 2030.0. The coefficients are IAGA's, built into the library
 * (lib/data/igrf14.shc). A calibration wants |B| at the place and time of
 * the acquisition when no scalar magnetometer measured it: the model is
 * the main field only, so a local anomaly (a building, a vehicle, the
 * crust) or a magnetic storm comes on top, typically tens to hundreds of nT. */
#define FLUXCAL_IGRF_NAME "IGRF-14"
#define FLUXCAL_IGRF_FIRST_YEAR 1900.0
#define FLUXCAL_IGRF_LAST_YEAR 2030.0
/* The lowest altitude taken, km below the WGS84 ellipsoid (boreholes, mines,
 * with margin); there is no upper limit but the model's own validity (it
 * describes internal sources, good to a few Earth radii). */
#define FLUXCAL_IGRF_MIN_ALTITUDE_KM (-1000.0)
/* How far |B| at a site may lie from the model's, 1-sigma, for
 * fluxcal_calibrate_options.field_sigma_nT when nothing better is known:
 * the crust's field, which a degree-13 model cannot hold, is of the order of
 * a hundred nT over most of the Earth (far more over iron ore or basalt),
 * and the World Magnetic Model's published global error for F is of this
 * size. A site survey or an observatory's value does better. */
#define FLUXCAL_IGRF_TOTAL_SIGMA_NT 150.0

/* The field at geodetic latitude and longitude (degrees; latitude in
 * [-90, 90], any finite longitude), altitude_km above the WGS84 ellipsoid
 * and decimal_year in [FLUXCAL_IGRF_FIRST_YEAR, FLUXCAL_IGRF_LAST_YEAR]:
 * field_nT = north, east, down (X, Y, Z, in the geodetic frame) and
 * total_nT = |B| (F). Either may be NULL, not both.
 * FLUXCAL_ERR_NONFINITE for a NaN or infinite input,
 * FLUXCAL_ERR_INVALID_ARGUMENT for one out of range. */
FLUXCAL_API int fluxcal_igrf(double latitude_deg, double longitude_deg, double altitude_km,
                             double decimal_year, double field_nT[3], double *total_nT);

/* The decimal year of 00:00 UTC on a Gregorian calendar date (year 1 to
 * 9999): year + (day of the year - 1) / (days in the year), IGRF's and
 * the World Magnetic Model's convention. FLUXCAL_ERR_INVALID_ARGUMENT for a
 * date that does not exist (2025-02-29). */
FLUXCAL_API int fluxcal_decimal_year(int year, int month, int day, double *decimal_year);

#ifdef __cplusplus
}
#endif

#endif
