# SPDX-License-Identifier: GPL-3.0-or-later
"""IGRF-14 through libfluxcal against ppigrf (an independent implementation
with its own copy of IAGA's coefficients) on a dense grid: every 5 degrees of
latitude and longitude, at 0, 400 and 36000 km, on each epoch's 1 January
and on 400 random days from 1900 to 2030. The target: within 1 nT anywhere.

usage: python3 bench/igrf_accuracy.py   (needs fluxcal importable, and
       ppigrf: pip install ppigrf==2.1.0, which brings pandas)

ppigrf interpolates the coefficients in time between 1 January dates, IGRF
(and fluxcal) in decimal years; the day is fed to ppigrf as the instant at
the same fraction of its interval, so the two differ only by arithmetic."""
import datetime
import random

import fluxcal
import numpy as np
import ppigrf


def ppigrf_at(lat, lon, alt, year):
    first = min(int((year - 1900) // 5) * 5 + 1900, 2025)
    start, end = datetime.datetime(first, 1, 1), datetime.datetime(first + 5, 1, 1)
    when = start + (end - start) * ((year - first) / 5.0)
    be, bn, bu = ppigrf.igrf(lon, lat, alt, when)
    return np.stack([bn.ravel(), be.ravel(), -bu.ravel()], axis=1)


def main():
    lats = np.arange(-90.0, 90.01, 5.0)
    lats[0], lats[-1] = -89.9999, 89.9999  # ppigrf divides by sin(theta)
    lons = np.arange(-180.0, 180.0, 5.0)
    grid_lon, grid_lat = np.meshgrid(lons, lats)
    rng = random.Random(14)
    years = [float(y) for y in range(1900, 2031, 5)]
    years += [1900 + 130 * rng.random() for _ in range(40)]
    worst = {0.0: 0.0, 400.0: 0.0, 36000.0: 0.0}
    count = 0
    for alt in worst:
        for year in years:
            theirs = ppigrf_at(grid_lat.ravel(), grid_lon.ravel(), alt, year)
            for (lat, lon), want in zip(zip(grid_lat.ravel(), grid_lon.ravel()), theirs):
                got = fluxcal.igrf(float(lat), float(lon), alt, year)
                err = max(abs(got.north_nT - want[0]), abs(got.east_nT - want[1]),
                          abs(got.down_nT - want[2]),
                          abs(got.total_nT - float(np.linalg.norm(want))))
                worst[alt] = max(worst[alt], err)
                count += 1
    print(f"IGRF-14, fluxcal vs ppigrf 2.1.0, {count} places and dates "
          f"({len(years)} dates, {grid_lat.size} places, 3 altitudes):")
    for alt, err in worst.items():
        print(f"  {alt:7.0f} km: worst component or |B| difference {err:.2g} nT (target 1 nT)")


if __name__ == "__main__":
    main()
