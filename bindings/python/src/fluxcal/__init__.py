# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal: calibration of three-axis fluxgate magnetometers.

Estimates and removes zero bias, scale-factor and non-orthogonality errors,
B2 = A K (B + b), from readings taken in many attitudes, through libfluxcal
(loaded with ctypes; see ``library_path``)::

    import fluxcal
    run = fluxcal.simulate(seed=7)
    cal = fluxcal.fit(run.samples, field=50000)
    corrected = cal.apply(run.samples)
    cal.save("sensor.json")   # the file fluxcal-cli apply reads

Angles are in degrees throughout this package, as in the calibration file.
"""
from . import _native, errors
from .calibration import Calibration
from .ekf import Ekf
from .errors import *  # noqa: F403 (errors.__all__: Error and a class per status)
from .fitting import fit
from .geomag import GeomagneticField, decimal_year, igrf
from .model import Affine, Parameters
from .simulation import Simulation, simulate

__version__ = "1.9.0"
#: The libfluxcal in use: its version and the file the loader mapped.
library_version: str = _native.library_version
library_path: str = _native.library_path
file_library_path: str = _native.file_library_path
#: The fewest samples fit accepts.
FIT_MIN_SAMPLES = _native.FIT_MIN_SAMPLES
#: How far |B| at a site may lie from IGRF-14's, 1-sigma, when nothing better is known (nT).
IGRF_TOTAL_SIGMA_NT = _native.IGRF_TOTAL_SIGMA_NT

__all__ = [
    "Affine", "Calibration", "Ekf", "FIT_MIN_SAMPLES", "GeomagneticField", "IGRF_TOTAL_SIGMA_NT",
    "Parameters", "Simulation", "decimal_year", "fit", "igrf", "library_path", "library_version",
    "simulate",
]
__all__ += errors.__all__
