# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes igrf14_reference.csv: IGRF-14 at 400 places and dates computed by
ppigrf 2.1.0 (an independent implementation with its own copy of IAGA's
coefficients), for tests/test_geomag.c. Not run by the build; rerun by hand:

    python3 -m venv /tmp/v && /tmp/v/bin/pip install ppigrf==2.1.0
    /tmp/v/bin/python tests/data/make_igrf_reference.py > tests/data/igrf14_reference.csv

ppigrf interpolates the coefficients linearly in time between the epochs'
1 January dates, IGRF's own program in decimal years; the two differ by up
to a fraction of a nanotesla between epochs and not at all on them."""
import datetime
import random

import numpy as np
import ppigrf

rng = random.Random(14)
first, last = datetime.date(1900, 1, 1), datetime.date(2030, 1, 1)
places = [(89.99999, 0.0, 0.0), (-89.99999, 0.0, 0.0), (0.0, 180.0, 0.0), (0.0, -180.0, 0.0),
          (89.9999, 45.0, 0.0), (-26.0, -50.0, 0.0), (52.52, 13.405, 0.034),
          (78.2, 15.6, 0.0), (-77.85, 166.67, 0.0), (0.0, 0.0, 35786.0), (45.0, 10.0, -1.0),
          (30.0, 100.0, 400.0)]
dates = [first, last, datetime.date(2025, 1, 1), datetime.date(2024, 2, 29),
         datetime.date(2026, 12, 16), datetime.date(1999, 12, 31)]
rows = []
for i, (lat, lon, alt) in enumerate(places):
    rows.append((lat, lon, alt, dates[i % len(dates)]))
while len(rows) < 400:
    lat = rng.uniform(-90.0, 90.0)
    lon = rng.uniform(-180.0, 360.0)
    alt = rng.choice([0.0, rng.uniform(-2.0, 9.0), rng.uniform(0.0, 1000.0),
                      rng.uniform(1000.0, 40000.0)])
    if rng.random() < 0.25:  # on an epoch: the two implementations agree exactly there
        day = datetime.date(rng.randrange(1900, 2031, 5), 1, 1)
    else:
        day = first + datetime.timedelta(days=rng.randrange((last - first).days + 1))
    rows.append((lat, lon, alt, day))

print("# IGRF-14 by ppigrf 2.1.0 (tests/data/make_igrf_reference.py): geodetic latitude and")
print("# longitude (deg), altitude above WGS84 (km), the date (00:00 UTC), then north, east,")
print("# down and total intensity (nT)")
print("lat,lon,alt_km,date,x,y,z,f")
for lat, lon, alt, day in rows:
    be, bn, bu = ppigrf.igrf(lon, lat, alt, datetime.datetime(day.year, day.month, day.day))
    x, y, z = bn.item(), be.item(), -bu.item()
    f = float(np.sqrt(x * x + y * y + z * z))
    print(f"{lat!r},{lon!r},{alt!r},{day.isoformat()},{x!r},{y!r},{z!r},{f!r}")
