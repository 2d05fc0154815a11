# SPDX-License-Identifier: GPL-3.0-or-later
"""The ctypes mirrors match the C headers: every exported function has a
prototype, and every struct has the C compiler's size and offsets."""
from __future__ import annotations

import subprocess

from conftest import SOURCE_DIR, tool
from fluxcal import _native


def probe():
    lines = subprocess.run([tool("FLUXCAL_LAYOUT_PROBE")], capture_output=True, text=True,
                           check=True).stdout.splitlines()
    layout = {}
    constants = {}
    for line in lines:
        words = line.split()
        if words[0] == "constants":
            constants = dict(zip(words[1::2], map(float, words[2::2])))
        else:
            layout[" ".join(words[:-1])] = int(words[-1])
    return layout, constants


def test_structs_match_the_compiler():
    layout, _ = probe()
    checked = 0
    for name in ("Params", "FitOptions", "FitResult", "EkfOptions", "EkfStats", "SimOptions",
                 "CalibrateOptions", "CalibrateResult", "Figures", "Affine", "VectorOptions",
                 "VectorResult", "ThermalOptions", "ThermalResult", "ThermalParams"):
        struct = getattr(_native, name)
        assert _native.ctypes.sizeof(struct) == layout[f"{name} size"], name
        fields = [f[0] for f in struct._fields_]
        assert sorted(fields) == sorted(k.split(".", 1)[1] for k in layout
                                        if k.startswith(f"{name}.")), name
        for field in fields:
            assert getattr(struct, field).offset == layout[f"{name}.{field}"], f"{name}.{field}"
            checked += 1
    # 1.2: outliers, ...; 1.3: Affine; 1.4: field_sigma_nT, the models' fields, vector.h,
    # thermal.h
    assert checked == 41 + 4 + 12 + 10 + 23 + 6 + 11 + 6 + 1 + 5 + 6 + 15 + 7 + 15 + 4


def test_constants_match_the_headers():
    _, constants = probe()
    assert constants.pop("VERSION_NUMBER") >= _native.MIN_VERSION_NUMBER
    for name, value in constants.items():
        assert getattr(_native, name) == value, name


def test_every_exported_function_has_a_prototype():
    symbols = (SOURCE_DIR / "abi" / "libfluxcal.symbols").read_text().split()
    exported = {s.split("@")[0] for s in symbols}
    assert exported == set(_native.PROTOTYPES)
    for name in exported:
        function = getattr(_native.lib, name)
        assert function.argtypes is not None, name
        assert function.restype == _native.PROTOTYPES[name][0], name
