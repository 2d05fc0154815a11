# SPDX-License-Identifier: GPL-3.0-or-later
"""Everything is in pyproject.toml. This file exists only to tag the wheel
for the platform when a libfluxcal is bundled in src/fluxcal/_lib: a wheel
carrying a shared object must not claim to be pure Python."""
from pathlib import Path

from setuptools import setup
from setuptools.dist import Distribution

BUNDLED = any((Path(__file__).parent / "src" / "fluxcal" / "_lib").glob("libfluxcal.so*"))


class FluxcalDistribution(Distribution):
    def has_ext_modules(self):
        return BUNDLED


setup(distclass=FluxcalDistribution)
