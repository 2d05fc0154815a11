# SPDX-License-Identifier: GPL-3.0-or-later
"""The Earth's main field from IGRF-14, through libfluxcal (geomag.h), for
a fit's constant field where no scalar magnetometer measured it::

    field = fluxcal.igrf(52.52, 13.405, altitude_km=0.034, date="2026-12-16")
    cal = fluxcal.fit(samples, field=field)   # the calibration records where and when
"""
from __future__ import annotations

import ctypes
import datetime as _datetime
import re
from typing import Optional, Union

from . import _arrays, _native
from .errors import check, error

DateLike = Union[None, str, float, int, _datetime.date]

_ISO_DATE = re.compile(r"^(\d{4})-(\d{2})-(\d{2})$")


class GeomagneticField:
    """IGRF-14 at a place and date: ``north_nT``, ``east_nT``, ``down_nT``
    (the geodetic frame) and ``total_nT``, with where and when it was
    computed, and ``sigma_nT``, how far |B| at the site may lie from it
    (1-sigma), which ``fluxcal.fit`` carries into the scale factors'
    uncertainty. Made by :func:`igrf`."""

    __slots__ = ("model", "latitude_deg", "longitude_deg", "altitude_km", "decimal_year", "date",
                 "date_source", "north_nT", "east_nT", "down_nT", "total_nT", "sigma_nT")

    def _model(self) -> _native.FieldModel:
        """What fluxcal_calibrate takes (and the calibration records) of it."""
        model = _native.FieldModel(source=_native.FIELD_IGRF, latitude_deg=self.latitude_deg,
                                   longitude_deg=self.longitude_deg,
                                   altitude_km=self.altitude_km, decimal_year=self.decimal_year)
        if self.date is not None:
            model.date = self.date.encode("ascii")
            model.date_source = _native.DATE_TODAY if self.date_source == "today" \
                else _native.DATE_GIVEN
        return model

    def __repr__(self) -> str:
        when = self.date if self.date is not None else f"{self.decimal_year:.4f}"
        return (f"GeomagneticField({self.model} at {self.latitude_deg:g}, "
                f"{self.longitude_deg:g}, {self.altitude_km:g} km, {when}: "
                f"|B| = {self.total_nT:.1f} nT)")


def decimal_year(date: _datetime.date) -> float:
    """The decimal year of 00:00 UTC on a calendar date (IGRF's convention)."""
    out = ctypes.c_double()
    check(_native.lib.fluxcal_decimal_year(date.year, date.month, date.day, ctypes.byref(out)),
          f"{date!r} is not a date")
    return out.value


def _when(date: DateLike):
    """(decimal year, YYYY-MM-DD or None, where the date came from)."""
    if date is None:
        day = _datetime.datetime.now(_datetime.timezone.utc).date()
        return decimal_year(day), day.isoformat(), "today"
    if isinstance(date, _datetime.datetime):
        date = date.date()
    if isinstance(date, _datetime.date):
        return decimal_year(date), date.isoformat(), "given"
    if isinstance(date, str):
        match = _ISO_DATE.match(date)
        year = ctypes.c_double()
        if match is None or _native.lib.fluxcal_decimal_year(
                int(match.group(1)), int(match.group(2)), int(match.group(3)),
                ctypes.byref(year)) != 0:
            raise ValueError(f"date must be YYYY-MM-DD (a real day), a decimal year or a "
                             f"datetime.date, not {date!r}")
        return year.value, date, "given"
    if isinstance(date, bool) or not isinstance(date, (int, float)):
        raise TypeError(f"date must be YYYY-MM-DD, a decimal year or a datetime.date, not "
                        f"{type(date).__name__}")
    return float(date), None, "given"


def igrf(latitude_deg: float, longitude_deg: float, altitude_km: float = 0.0,
         date: DateLike = None, *, sigma_nT: Optional[float] = None) -> GeomagneticField:
    """IGRF-14 at geodetic latitude and longitude (degrees, north and east
    positive), altitude_km above the WGS84 ellipsoid, on ``date``
    ("YYYY-MM-DD", a ``datetime.date``, or a decimal year; default today,
    UTC), between 1900.0 and 2030.0.

    ``sigma_nT`` is how far |B| at the site may lie from the model, 1-sigma
    (default ``IGRF_TOTAL_SIGMA_NT``, 150 nT: the crust's field, which the
    model cannot hold; a site survey or an observatory's value does better).

    Raises InvalidArgumentError for a place or date out of range and
    NonFiniteError for NaN or infinite input."""
    year, day, source = _when(date)
    values = [_arrays.number(value, name) for name, value in (
        ("latitude_deg", latitude_deg), ("longitude_deg", longitude_deg),
        ("altitude_km", altitude_km))]
    sigma_nT = _native.IGRF_TOTAL_SIGMA_NT if sigma_nT is None else \
        _arrays.number(sigma_nT, "sigma_nT")
    if not 0.0 <= sigma_nT < 1e9:
        raise ValueError(f"sigma_nT must be a field 1-sigma in nT (>= 0), not {sigma_nT!r}")
    field = (ctypes.c_double * 3)()
    total = ctypes.c_double()
    status = _native.lib.fluxcal_igrf(values[0], values[1], values[2], year, field,
                                      ctypes.byref(total))
    if status != 0:
        raise error(status, f"{_native.IGRF_NAME} at latitude {values[0]!r}, longitude "
                            f"{values[1]!r}, {values[2]!r} km, {year!r}: latitude is -90 to 90, "
                            f"altitude from {_native.IGRF_MIN_ALTITUDE_KM:g} km, the date "
                            f"{_native.IGRF_FIRST_YEAR:.1f} to {_native.IGRF_LAST_YEAR:.1f}")
    out = GeomagneticField.__new__(GeomagneticField)
    out.model = _native.IGRF_NAME
    out.latitude_deg, out.longitude_deg, out.altitude_km = values
    out.decimal_year, out.date, out.date_source = year, day, source
    out.north_nT, out.east_nT, out.down_nT = field[0], field[1], field[2]
    out.total_nT = total.value
    out.sigma_nT = float(sigma_nT)
    return out
