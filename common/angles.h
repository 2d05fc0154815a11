/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Degrees in files and on screen, radians in the library. The conversions
 * are the ones CPython's math.degrees/radians perform, with the same pi, so
 * the Python bindings get the same doubles. */
#ifndef FLUXCAL_COMMON_ANGLES_H
#define FLUXCAL_COMMON_ANGLES_H

#define ANGLE_PI 3.14159265358979323846

static inline double angle_deg(double rad)
{
    return rad * (180.0 / ANGLE_PI);
}
static inline double angle_rad(double deg)
{
    return deg * (ANGLE_PI / 180.0);
}

#endif
