/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "igrf_table.h"
#include "internal.h"

#define PI 3.14159265358979323846
#define DEGREE (PI / 180.0)
#define WGS84_A_KM 6378.137
#define WGS84_F (1.0 / 298.257223563)
#define IGRF_RADIUS_KM 6371.2 /* the model's reference radius */

/* Closer to a pole than this (rad) the synthesis steps off it: the east
 * component's 1 / sin(theta) would divide by zero, and |B| moves by far
 * less than a nanotesla over that distance (a millimetre). */
#define POLE_MARGIN 1e-10

/* The Gauss coefficients at year, g[n][m] and h[n][m]. */
static void coefficients_at(double year, double g[IGRF_DEGREE + 1][IGRF_DEGREE + 1],
                            double h[IGRF_DEGREE + 1][IGRF_DEGREE + 1])
{
    size_t i = 0, k;
    double w;
    while (i + 2 < IGRF_EPOCHS && year >= igrf_epochs[i + 1])
        i++;
    w = (year - igrf_epochs[i]) / (igrf_epochs[i + 1] - igrf_epochs[i]);
    memset(g, 0, sizeof(double) * (IGRF_DEGREE + 1) * (IGRF_DEGREE + 1));
    memset(h, 0, sizeof(double) * (IGRF_DEGREE + 1) * (IGRF_DEGREE + 1));
    for (k = 0; k < IGRF_ROWS; k++) {
        const igrf_row *row = &igrf_rows[k];
        double v = row->value[i] + w * (row->value[i + 1] - row->value[i]);
        if (row->m >= 0)
            g[row->n][row->m] = v;
        else
            h[row->n][-row->m] = v;
    }
}

/* Schmidt semi-normalised associated Legendre functions P[n][m] of
 * cos(theta) and their derivatives dP[n][m] by theta, by the recursions in
 * degree (Langel 1987, Geomagnetism vol. 1, ch. 4). */
static void legendre(double ct, double st, double p[IGRF_DEGREE + 1][IGRF_DEGREE + 1],
                     double dp[IGRF_DEGREE + 1][IGRF_DEGREE + 1])
{
    int n, m;
    memset(p, 0, sizeof(double) * (IGRF_DEGREE + 1) * (IGRF_DEGREE + 1));
    memset(dp, 0, sizeof(double) * (IGRF_DEGREE + 1) * (IGRF_DEGREE + 1));
    p[0][0] = 1.0;
    for (n = 1; n <= IGRF_DEGREE; n++) {
        for (m = 0; m < n; m++) {
            double norm = sqrt((double)(n * n - m * m));
            double a = (2.0 * n - 1.0) / norm;
            double b = n >= 2 ? sqrt((double)((n - 1) * (n - 1) - m * m)) / norm : 0.0;
            double p2 = n >= 2 ? p[n - 2][m] : 0.0, dp2 = n >= 2 ? dp[n - 2][m] : 0.0;
            p[n][m] = a * ct * p[n - 1][m] - b * p2;
            dp[n][m] = a * (ct * dp[n - 1][m] - st * p[n - 1][m]) - b * dp2;
        }
        if (n == 1) {
            p[1][1] = st;
            dp[1][1] = ct;
        } else {
            double k = sqrt((2.0 * n - 1.0) / (2.0 * n));
            p[n][n] = k * st * p[n - 1][n - 1];
            dp[n][n] = k * (ct * p[n - 1][n - 1] + st * dp[n - 1][n - 1]);
        }
    }
}

int fluxcal_igrf(double latitude_deg, double longitude_deg, double altitude_km, double decimal_year,
                 double field_nT[3], double *total_nT)
{
    double g[IGRF_DEGREE + 1][IGRF_DEGREE + 1], h[IGRF_DEGREE + 1][IGRF_DEGREE + 1];
    double p[IGRF_DEGREE + 1][IGRF_DEGREE + 1], dp[IGRF_DEGREE + 1][IGRF_DEGREE + 1];
    double e2 = WGS84_F * (2.0 - WGS84_F), sp, cp, prime, rho, z, r, ct, st, ratio, power;
    double b_r = 0.0, b_theta = 0.0, b_phi = 0.0, north_c, down_c, cos_d, sin_d, x, y, zd;
    int n, m;
    if (field_nT == NULL && total_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!isfinite(latitude_deg) || !isfinite(longitude_deg) || !isfinite(altitude_km) ||
        !isfinite(decimal_year))
        return FLUXCAL_ERR_NONFINITE;
    if (!(fabs(latitude_deg) <= 90.0) || !(altitude_km >= FLUXCAL_IGRF_MIN_ALTITUDE_KM) ||
        !(decimal_year >= FLUXCAL_IGRF_FIRST_YEAR && decimal_year <= FLUXCAL_IGRF_LAST_YEAR))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    coefficients_at(decimal_year, g, h);

    /* geodetic to geocentric: the point's distance from the axis and from
     * the equatorial plane on the WGS84 ellipsoid, raised by the altitude
     * along its normal */
    sp = sin(latitude_deg * DEGREE);
    cp = cos(latitude_deg * DEGREE);
    prime = WGS84_A_KM / sqrt(1.0 - e2 * sp * sp);
    rho = (prime + altitude_km) * cp;
    z = (prime * (1.0 - e2) + altitude_km) * sp;
    r = sqrt(rho * rho + z * z);
    ct = z / r; /* cos and sin of the geocentric colatitude */
    st = rho / r;
    if (st < POLE_MARGIN) {
        st = POLE_MARGIN;
        ct = ct < 0.0 ? -sqrt(1.0 - st * st) : sqrt(1.0 - st * st);
    }
    legendre(ct, st, p, dp);

    /* B = -grad V, V = a sum (a/r)^(n+1) (g cos m phi + h sin m phi) P */
    ratio = IGRF_RADIUS_KM / r;
    power = ratio * ratio;
    for (n = 1; n <= IGRF_DEGREE; n++) {
        power *= ratio; /* (a/r)^(n+2) */
        for (m = 0; m <= n; m++) {
            double c = cos(m * longitude_deg * DEGREE), s = sin(m * longitude_deg * DEGREE);
            double along = g[n][m] * c + h[n][m] * s, across = g[n][m] * s - h[n][m] * c;
            b_r += (n + 1) * power * along * p[n][m];
            b_theta -= power * along * dp[n][m];
            b_phi += power * m * across * p[n][m] / st;
        }
    }

    /* geocentric north and down, turned by the angle between the two
     * verticals (geodetic minus geocentric latitude) into the geodetic frame */
    north_c = -b_theta;
    down_c = -b_r;
    cos_d = cp * st + sp * ct;
    sin_d = sp * st - cp * ct;
    x = north_c * cos_d + down_c * sin_d;
    y = b_phi;
    zd = down_c * cos_d - north_c * sin_d;
    if (field_nT != NULL) {
        field_nT[0] = x;
        field_nT[1] = y;
        field_nT[2] = zd;
    }
    if (total_nT != NULL)
        *total_nT = sqrt(x * x + y * y + zd * zd);
    return FLUXCAL_OK;
}

int fluxcal_decimal_year(int year, int month, int day, double *decimal_year)
{
    static const int days_before[12] = {0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334};
    static const int days_in[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    int leap, last;
    if (decimal_year == NULL || year < 1 || year > 9999 || month < 1 || month > 12 || day < 1)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    last = days_in[month - 1] + (month == 2 && leap);
    if (day > last)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *decimal_year =
        year + (double)(days_before[month - 1] + (month > 2 && leap) + day - 1) / (365.0 + leap);
    return FLUXCAL_OK;
}
