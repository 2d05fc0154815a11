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
    for name in ("Params", "EkfOptions", "EkfStats", "SimOptions", "SimColumns", "CalibrateOptions",
                 "CalibrateResult", "Affine", "FieldModel", "ReferenceLog",
                 "Calibration", "ExportOptions", "ModelScore", "ReadingsCheck"):
        struct = getattr(_native, name)
        assert _native.ctypes.sizeof(struct) == layout[f"{name} size"], name
        fields = [f[0] for f in struct._fields_]
        assert sorted(fields) == sorted(k.split(".", 1)[1] for k in layout
                                        if k.startswith(f"{name}.")), name
        for field in fields:
            assert getattr(struct, field).offset == layout[f"{name}.{field}"], f"{name}.{field}"
            checked += 1
    # the structs this package reads; 1.5: the record, calibrate's version 4, the exports,
    # the simulator's temperature; 1.6: the record's version 2, calibrate's version 5;
    # 1.7: calibrate's version 6 (the attitude); 1.8: the simulator's vehicle (8 + 4), the
    # lag (7), the accelerometer (9), a second magnetometer (6); 1.9: the gyro (3), the
    # attitude log (6 + 1), the simulator's second magnetometer (4 + 1), the other
    # sensor's recording (6 + 1)
    assert checked == (3 + 12 + 12 + 14 + 6 + 34 + 31 + 6 + 7 + 10 + 63 + 6 + 9 + 7 +
                       8 + 4 + 7 + 9 + 6 + 3 + 7 + 5 + 7)


def test_constants_match_the_headers():
    _, constants = probe()
    assert constants.pop("VERSION_NUMBER") >= _native.MIN_VERSION_NUMBER
    for name, value in constants.items():
        assert getattr(_native, name) == value, name


def test_every_function_called_has_its_prototype():
    for symbols, prototypes, lib in (("libfluxcal.symbols", _native.PROTOTYPES, _native.lib),
                                     ("libfluxcal-file.symbols", _native.FILE_PROTOTYPES,
                                      _native.file_lib)):
        exported = {s.split("@")[0] for s in (SOURCE_DIR / "abi" / symbols).read_text().split()}
        assert set(prototypes) <= exported
        for name in prototypes:
            function = getattr(lib, name)
            assert function.argtypes is not None, name
            assert function.restype == prototypes[name][0], name


def test_a_layout_ctypes_cannot_follow_is_refused():
    """The mirrors come from the library's own description (layout.h): one
    that puts a member where ctypes would not (or gives another size) is
    refused at import, never read at the wrong offset."""
    import ctypes

    import pytest

    members = (_native.Member * 2)((b"version", b"u", 1, 0, None), (b"value", b"d", 1, 4, None))

    def describe(size):
        def layout(name, count, total):  # fluxcal_struct_layout's way, by reference
            count._obj.value, total._obj.value = 2, size
            return members
        return layout

    with pytest.raises(ImportError, match="cannot lay out fluxcal_odd_options"):
        _native._lay_out(type("OddOptions", (ctypes.Structure,), {}), describe(12))
    members[1].offset = 8
    good = type("OddOptions", (ctypes.Structure,), {})
    _native._lay_out(good, describe(16))
    assert good.value.offset == 8 and ctypes.sizeof(good) == 16
