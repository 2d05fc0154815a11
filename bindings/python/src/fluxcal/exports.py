# SPDX-License-Identifier: GPL-3.0-or-later
"""A calibration in another tool's parameters (docs/formats.md): the text
``fluxcal-cli export`` writes, byte for byte, from the same affine form
(fluxcal_params_to_affine). Used through ``Calibration.export``."""
from __future__ import annotations

import math
import re
import warnings
from typing import TYPE_CHECKING, List, Optional

from . import _native, calfile
from .model import Affine

if TYPE_CHECKING:
    from .calibration import Calibration

FORMATS = ("ardupilot", "px4", "matlab", "c-header", "json")
NT_PER_MILLIGAUSS = 100.0
NT_PER_GAUSS = 1e5
NT_PER_MICROTESLA = 1e3
ARDUPILOT_OFFSETS_MAX_MG = 1800.0
NAME_MAX_LENGTH = 63
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def number(value: float) -> str:
    """fluxcal-cli's numbers (the shortest form, as common/decimal.cc writes it): the
    shortest digits that read back as the same double (repr's), plain from
    1e-6 up to 1e21, else d.ddde+X."""
    text = repr(float(value))
    sign = "-" if text.startswith("-") else ""
    mantissa, _, exponent = text.lstrip("-").partition("e")
    whole, _, fraction = mantissa.partition(".")
    digits = whole + fraction
    point = len(whole) + int(exponent or 0)  # the value is 0.DIGITS times 10^point
    significant = digits.lstrip("0")
    point -= len(digits) - len(significant)
    digits = significant.rstrip("0")
    if not digits:
        return sign + "0"
    if -6 <= point - 1 < 21:
        if point <= 0:
            plain = "0." + "0" * -point + digits
        elif point >= len(digits):
            plain = digits + "0" * (point - len(digits))
        else:
            plain = digits[:point] + "." + digits[point:]
        return sign + plain
    scientific = digits[0] + ("." + digits[1:] if len(digits) > 1 else "")
    return sign + scientific + ("e+" if point - 1 >= 0 else "e-") + str(abs(point - 1))


def _hash_comment_text(text: str) -> str:
    """cli_write_comment_text: control characters escaped, on one line."""
    out = []
    for ch in text:
        if ch == "\\":
            out.append("\\\\")
        elif ch in "\n\t\r":
            out.append({"\n": "\\n", "\t": "\\t", "\r": "\\r"}[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append("\\x%02X" % ord(ch))
        else:
            out.append(ch)
    return "".join(out)


def _c_comment_text(text: str) -> str:
    """Inside a C comment: control characters as \\xHH, no comment end."""
    out = []
    for i, ch in enumerate(text):
        if ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append("\\x%02X" % ord(ch))
        elif ch == "*" and text[i + 1:i + 2] == "/":
            out.append("*\\")
        else:
            out.append(ch)
    return "".join(out)


def _provenance(cal: "Calibration", source: str, affine: Affine) -> str:
    return (f"from {_hash_comment_text(source)} ({cal.method} calibration, fluxcal "
            f"{_native.library_version}); turned by {format(affine.rotation_deg, '.3g')} deg "
            "from fluxcal's frame\n")


def _ardupilot(cal: "Calibration", a: Affine, source: str, instance: int) -> str:
    s = a.symmetric
    suffix = str(instance) if instance > 1 else ""
    lines = [f"# ArduPilot compass {instance}: corrected = COMPASS_SCALE{suffix} * [DIA ODI] "
             f"(raw + COMPASS_OFS{suffix}), milligauss\n", "# " + _provenance(cal, source, a)]
    for axis, o in zip("XYZ", a.offset_nT):
        lines.append(f"COMPASS_OFS{suffix}_{axis},{number(-o / NT_PER_MILLIGAUSS)}\n")
    for axis, i in zip("XYZ", range(3)):
        lines.append(f"COMPASS_DIA{suffix}_{axis},{number(s[i][i])}\n")
    for axis, v in zip("XYZ", (s[0][1], s[0][2], s[1][2])):
        lines.append(f"COMPASS_ODI{suffix}_{axis},{number(v)}\n")
    lines.append(f"COMPASS_SCALE{suffix},1\n")
    return "".join(lines)


def _px4(cal: "Calibration", a: Affine, source: str, instance: int, system_id: int) -> str:
    s = a.symmetric
    lines = [f"# Onboard parameters for Vehicle {system_id}\n",
             f"# PX4 magnetometer {instance}: corrected = [SCALE ODIAG] (raw - "
             f"CAL_MAG{instance}_?OFF), gauss; CAL_MAG{instance}_ID stays as it is on the "
             "vehicle\n", "# " + _provenance(cal, source, a),
             "# Vehicle-Id\tComponent-Id\tName\tValue\tType\n"]
    values = {"OFF": [o / NT_PER_GAUSS for o in a.offset_nT],
              "SCALE": [s[i][i] for i in range(3)],
              "ODIAG": [s[0][1], s[0][2], s[1][2]]}
    for kind, triple in values.items():
        for axis, v in zip("XYZ", triple):
            lines.append(f"{system_id}\t1\tCAL_MAG{instance}_{axis}{kind}\t{number(v)}\t9\n")
    return "".join(lines)


def _matlab(cal: "Calibration", a: Affine, source: str) -> str:
    rows = "; ".join(" ".join(number(v) for v in row) for row in a.symmetric)
    offset = " ".join(number(o / NT_PER_MICROTESLA) for o in a.offset_nT)
    return ("% MATLAB magcal form: C = (D - b) * A, one reading per row of D, microtesla\n"
            "% " + _provenance(cal, source, a) + f"A = [{rows}];\nb = [{offset}];\n"
            f"expmfs = {number((cal.field_nT or 0.0) / NT_PER_MICROTESLA)};\n")


def _c_header(cal: "Calibration", a: Affine, source: str, name: str) -> str:
    guard = name.upper() + "_H"
    offset = ", ".join(number(o) for o in a.offset_nT)
    rows = ",\n".join("    {" + ", ".join(number(v) for v in row) + "}" for row in a.matrix)
    return (f"/* A fluxcal calibration for firmware: B = M (B2 - o), nT, from "
            f"{_c_comment_text(source)}\n * ({cal.method} calibration, fluxcal "
            f"{_native.library_version}). Generated by fluxcal-cli export. */\n"
            f"#ifndef {guard}\n#define {guard}\n\n"
            f"/* o: the reading of a zero field (nT) */\n"
            f"static const double {name}_offset_nT[3] = {{{offset}}};\n"
            f"/* M = (A K)^-1, row by row */\n"
            f"static const double {name}_matrix[3][3] = {{\n{rows}}};\n\n"
            f"static inline void {name}_correct(const double raw_nT[3], double out_nT[3])\n"
            "{\n    double d[3];\n    int i;\n    for (i = 0; i < 3; i++)\n"
            f"        d[i] = raw_nT[i] - {name}_offset_nT[i];\n"
            "    for (i = 0; i < 3; i++)\n"
            f"        out_nT[i] = {name}_matrix[i][0] * d[0] + {name}_matrix[i][1] * d[1] +\n"
            f"                    {name}_matrix[i][2] * d[2];\n}}\n\n#endif\n")


def _json(cal: "Calibration", a: Affine, source: str) -> str:
    def rows(m) -> List[List[float]]:
        return [[float(v) for v in row] for row in m]
    return calfile.dumps({
        "format": "fluxcal-affine", "version": 1,
        "equation": "B = matrix (B2 - offset_nT) = rotation symmetric (B2 - offset_nT)",
        "offset_nT": [float(v) for v in a.offset_nT], "matrix": rows(a.matrix),
        "symmetric": rows(a.symmetric), "rotation": rows(a.rotation),
        "rotation_deg": float(a.rotation_deg), "reference": cal.reference,
        "field_nT": float(cal.field_nT or 0.0), "calibration": source,
        "fluxcal_version": _native.library_version})


def _whole(value, option: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not (low <= value <= high) or value != int(value):
        raise ValueError(f"{option} must be a whole number from {low} to {high}")
    return int(value)


def export_text(cal: "Calibration", fmt: str, *, source: str, instance: Optional[int] = None,
                system_id: Optional[int] = None, name: Optional[str] = None) -> str:
    """The export of ``cal`` in format ``fmt``, with the same checks,
    warnings and text as fluxcal-cli export."""
    from .fitting import CalibrationWarning

    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: not one of {', '.join(FORMATS)}")
    if instance is not None and fmt not in ("ardupilot", "px4"):
        raise ValueError("instance applies to ardupilot and px4 only")
    if system_id is not None and fmt != "px4":
        raise ValueError("system_id applies to px4 only")
    if name is not None and fmt != "c-header":
        raise ValueError("name applies to c-header only")
    low = 0 if fmt == "px4" else 1
    instance = low if instance is None else _whole(instance, "instance", low, 3)
    system_id = 1 if system_id is None else _whole(system_id, "system_id", 1, 255)
    name = "fluxcal_cal" if name is None else name
    if not isinstance(name, str) or len(name) > NAME_MAX_LENGTH or \
            not _IDENTIFIER.match(name) or not name.isascii():
        raise ValueError(f"name {name!r}: not a C identifier of at most {NAME_MAX_LENGTH} "
                         "characters (letters, digits, '_', not starting with a digit)")
    affine = cal.parameters.affine()
    if cal.reference == "relative":
        warnings.warn(f"{source} is a relative calibration: the overall scale is not "
                      "calibrated (the corrected field's mean modulus is the data's, "
                      f"{format(cal.field_nT or 0.0, '.6g')} nT)", CalibrationWarning,
                      stacklevel=3)
    if cal.temperature is not None:
        warnings.warn(f"{source} has temperature terms, which the export cannot hold: it "
                      f"corrects as at {format(cal.temperature['t0_C'], 'g')} degC only",
                      CalibrationWarning, stacklevel=3)
    if cal.rotation is not None:
        warnings.warn(f"{source} is a vector calibration: the export is the sensor-frame "
                      "correction, without the rotation to the reference frame (the target's "
                      "own mounting setting holds that)", CalibrationWarning, stacklevel=3)
    if fmt == "ardupilot" and not all(abs(o) / NT_PER_MILLIGAUSS <= ARDUPILOT_OFFSETS_MAX_MG
                                      for o in affine.offset_nT):
        warnings.warn(f"offsets beyond {ARDUPILOT_OFFSETS_MAX_MG:.0f} mG: ArduPilot's pre-arm "
                      "check refuses them unless COMPASS_OFFS_MAX is raised", CalibrationWarning,
                      stacklevel=3)
    if not all(math.isfinite(v) for v in affine.offset_nT):
        raise ValueError("the calibration's offset is not finite")
    if fmt == "ardupilot":
        return _ardupilot(cal, affine, source, instance)
    if fmt == "px4":
        return _px4(cal, affine, source, instance, system_id)
    if fmt == "matlab":
        return _matlab(cal, affine, source)
    if fmt == "c-header":
        return _c_header(cal, affine, source, name)
    return _json(cal, affine, source)
