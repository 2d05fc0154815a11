# SPDX-License-Identifier: GPL-3.0-or-later
"""The calibration file (docs/formats.md), written byte for byte as
fluxcal-cli writes it (jansson, 17 significant digits, two-space indent)
and read with the same checks and the same messages as ``fluxcal-cli apply``."""
from __future__ import annotations

import json
import math
import re
from typing import Any, Dict, List, Optional, Tuple

FORMAT = "fluxcal-calibration"
VERSION = 1
PARAMETER_NAMES = ("bx", "by", "bz", "kx", "ky", "kz", "alpha", "beta", "gamma")
PARAMETER_UNITS = ("nT", "nT", "nT", "1", "1", "1", "deg", "deg", "deg")
#: FLUXCAL_MAX_ANGLE_RAD in degrees, as the CLI's message shows it.
MAX_ANGLE_DEG = math.degrees(0.5)

_EXPONENT = re.compile(r"e([+-])0*(\d+)$")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\f": "\\f", "\n": "\\n", "\r": "\\r",
            "\t": "\\t"}


def real(value: float) -> str:
    """jansson's JSON_REAL_PRECISION(17): "%.17g", a ".0" when that reads as
    an integer, and the exponent without "+" or leading zeros."""
    if not math.isfinite(value):
        raise ValueError(f"a calibration file cannot hold {value!r}")
    text = format(value, ".17g")
    if "." not in text and "e" not in text:
        return text + ".0"
    return _EXPONENT.sub(lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), text)


def string(value: str) -> str:
    out = []
    for ch in value:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ch < " ":
            out.append("\\u%04X" % ord(ch))
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _dump(value: Any, indent: int, out: List[str]) -> None:
    pad = "  " * (indent + 1)
    if isinstance(value, bool):
        out.append("true" if value else "false")
    elif isinstance(value, int):
        out.append(str(value))
    elif isinstance(value, float):
        out.append(real(value))
    elif isinstance(value, str):
        out.append(string(value))
    elif isinstance(value, (list, tuple)):
        if not value:
            out.append("[]")
            return
        out.append("[\n")
        for i, item in enumerate(value):
            out.append(pad)
            _dump(item, indent + 1, out)
            out.append(",\n" if i + 1 < len(value) else "\n")
        out.append("  " * indent + "]")
    elif isinstance(value, dict):
        if not value:
            out.append("{}")
            return
        out.append("{\n")
        for i, (key, item) in enumerate(value.items()):
            out.append(pad + string(key) + ": ")
            _dump(item, indent + 1, out)
            out.append(",\n" if i + 1 < len(value) else "\n")
        out.append("  " * indent + "}")
    else:
        raise TypeError(f"cannot write {type(value).__name__} to a calibration file")


def dumps(document: Dict[str, Any]) -> str:
    """The file's text for an ordered document of str, int, float, lists and dicts."""
    out: List[str] = []
    _dump(document, 0, out)
    out.append("\n")
    return "".join(out)


class FileProblem(Exception):
    """What is wrong with a file, in the CLI's words (without the path);
    ``position`` is "LINE:COLUMN" for a JSON syntax error."""

    def __init__(self, message: str, position: Optional[str] = None):
        super().__init__(message)
        self.position = position


def _reject_duplicates(pairs: List[Tuple[str, Any]]) -> Dict[str, Any]:
    document: Dict[str, Any] = {}
    for key, value in pairs:
        if key in document:
            raise FileProblem(f"not a calibration file (invalid JSON: duplicate object key "
                              f"\"{key}\")")
        document[key] = value
    return document


def _reject_constant(name: str) -> None:
    raise FileProblem(f"not a calibration file (invalid JSON: {name} is not a number)")


#: jansson's limits, which the CLI's reader has: nesting depth, 64-bit integers.
_MAX_DEPTH = 2048
_INT_RANGE = (-2**63, 2**63 - 1)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise FileProblem(f"not a calibration file (invalid JSON: real number overflow near "
                          f"'{text[:40]}')")
    return value


def _bounded_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:  # more digits than Python converts
        value = None
    if value is None or not _INT_RANGE[0] <= value <= _INT_RANGE[1]:
        raise FileProblem("not a calibration file (invalid JSON: too big integer)")
    return value


def _check_depth(text: str) -> None:
    """Refuse nesting deeper than jansson allows, before the parser recurses."""
    depth, in_string, escaped = 0, False, False
    for c in text:
        if in_string:
            if escaped:
                escaped = False
            elif c == "\\":
                escaped = True
            elif c == '"':
                in_string = False
        elif c == '"':
            in_string = True
        elif c in "[{":
            depth += 1
            if depth > _MAX_DEPTH:
                raise FileProblem("not a calibration file (invalid JSON: maximum parsing depth "
                                  "reached)")
        elif c in "]}":
            depth -= 1


def _check_no_nul(root: Any) -> None:
    """jansson refuses \\u0000 in strings (and keys); so does this reader."""
    stack = [root]
    while stack:
        value = stack.pop()
        if isinstance(value, str):
            if "\x00" in value:
                raise FileProblem("not a calibration file (invalid JSON: \\u0000 is not "
                                  "allowed)")
        elif isinstance(value, dict):
            stack.extend(value.keys())
            stack.extend(value.values())
        elif isinstance(value, list):
            stack.extend(value)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _triple(parent: Dict[str, Any], key: str, where: str = "") -> List[float]:
    if key not in parent:
        raise FileProblem(f"incomplete calibration: no \"{key}\"{where}")
    value = parent[key]
    if not isinstance(value, list) or len(value) != 3 or not all(map(_is_number, value)):
        raise FileProblem(f"\"{key}\"{where} must be an array of 3 numbers")
    return [float(v) for v in value]


def _number(root: Dict[str, Any], key: str) -> float:
    if key not in root:
        raise FileProblem(f"incomplete calibration: no \"{key}\"")
    if not _is_number(root[key]):
        raise FileProblem(f"\"{key}\" must be a number")
    return float(root[key])


def _string(root: Dict[str, Any], key: str) -> str:
    if key not in root:
        raise FileProblem(f"incomplete calibration: no \"{key}\"")
    if not isinstance(root[key], str):
        raise FileProblem(f"\"{key}\" must be a string")
    return root[key]


def _rotation(root: Dict[str, Any], fields: Dict[str, Any]) -> None:
    """A vector calibration's rotation, checked as fluxcal-cli apply checks it."""
    rot = root.get("rotation")
    if not isinstance(rot, list) or len(rot) != 3 or not all(
            isinstance(row, list) and len(row) == 3 and all(map(_is_number, row)) for row in rot):
        raise FileProblem("a vector calibration needs \"rotation\": 3 rows of 3 numbers")
    r = [[float(v) for v in row] for row in rot]
    for i in range(3):
        for j in range(3):
            dot = sum(r[i][k] * r[j][k] for k in range(3))
            if not abs(dot - (1.0 if i == j else 0.0)) <= 1e-9:
                raise FileProblem("\"rotation\" is not a rotation (its rows are not "
                                  "orthonormal)")
    det = (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
           r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
           r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))
    if not det > 0.0:
        raise FileProblem("\"rotation\" is a reflection, not a rotation")
    fields["rotation"] = r
    for key in ("rotation_deg", "rotation_stddev_deg"):
        value = root.get(key)
        fields[key] = [float(v) for v in value] if isinstance(value, list) and len(value) == 3 \
            and all(map(_is_number, value)) else [0.0, 0.0, 0.0]


def parse(data: bytes, check_params) -> Dict[str, Any]:
    """The file's fields (angles still in degrees), checked in the order the
    CLI checks them. ``check_params(bias, scale, nonorth_deg)`` is the
    library's model check. Raises FileProblem."""
    if not data:
        raise FileProblem("empty file (not a calibration)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise FileProblem(f"not a calibration file (invalid JSON: not UTF-8 at byte "
                          f"{e.start})") from None
    _check_depth(text)
    try:
        root = json.loads(text, object_pairs_hook=_reject_duplicates,
                          parse_constant=_reject_constant, parse_float=_finite_float,
                          parse_int=_bounded_int)
    except json.JSONDecodeError as e:
        raise FileProblem(f"not a calibration file (invalid JSON: {e.msg})",
                          f"{e.lineno}:{e.colno}") from None
    except RecursionError:
        raise FileProblem("not a calibration file (invalid JSON: maximum parsing depth "
                          "reached)") from None
    _check_no_nul(root)
    if not isinstance(root, dict):
        raise FileProblem("not a calibration file (the JSON is not an object)")
    if _string(root, "format") != FORMAT:
        raise FileProblem(f"not a calibration file (\"format\" is \"{root['format'][:40]}\")")
    version = root.get("version")
    if not _is_integer(version):
        raise FileProblem("\"version\" must be an integer")
    if version != VERSION:
        raise FileProblem(f"calibration format version {version} is not supported (this "
                          f"fluxcal reads version {VERSION})")
    fields: Dict[str, Any] = {
        "bias_nT": _triple(root, "bias_nT"),
        "scale": _triple(root, "scale"),
        "nonorthogonality_deg": _triple(root, "nonorthogonality_deg"),
    }
    for axis, k in zip("xyz", fields["scale"]):
        if not k > 0.0:
            raise FileProblem(f"singular calibration: scale {axis} = {k:g} cannot be inverted")
    if not check_params(fields["bias_nT"], fields["scale"], fields["nonorthogonality_deg"]):
        raise FileProblem(f"unusable calibration: non-orthogonality beyond {MAX_ANGLE_DEG:g} deg")
    sd = root.get("stddev")
    if not isinstance(sd, dict):
        raise FileProblem("incomplete calibration: no \"stddev\"" if sd is None else
                          "\"stddev\" must be an object")
    fields["stddev"] = {key: _triple(sd, key, " in \"stddev\"")
                        for key in ("bias_nT", "scale", "nonorthogonality_deg")}
    if "covariance" not in root:
        raise FileProblem("incomplete calibration: no \"covariance\"")
    cov = root["covariance"]
    if not isinstance(cov, list) or len(cov) != 9 or not all(
            isinstance(row, list) and len(row) == 9 and all(map(_is_number, row))
            for row in cov):
        raise FileProblem("\"covariance\" must be 9 rows of 9 numbers")
    fields["covariance"] = [[float(v) for v in row] for row in cov]
    reference = _string(root, "reference")
    if reference not in ("constant", "column", "relative", "vector"):
        raise FileProblem(f"\"reference\" must be \"constant\", \"column\", \"relative\" or "
                          f"\"vector\", not \"{reference[:40]}\"")
    if reference == "vector":
        _rotation(root, fields)
    fields["reference"] = reference
    fields["field_nT"] = None
    if reference == "constant":
        fields["field_nT"] = _number(root, "field_nT")
        if not fields["field_nT"] > 0.0:
            raise FileProblem("\"field_nT\" must be positive")
        if "field_model" in root and not isinstance(root["field_model"], dict):
            raise FileProblem("\"field_model\" must be an object")
        fields["field_model"] = root.get("field_model")
    elif _is_number(root.get("mean_field_nT")):
        fields["field_nT"] = float(root["mean_field_nT"])
    if reference == "column":
        if "reference_log" in root and not isinstance(root["reference_log"], dict):
            raise FileProblem("\"reference_log\" must be an object")
        fields["reference_log"] = root.get("reference_log")
    fields["method"] = _string(root, "method")
    if "model" in root:  # a reduced model: written for people, kept for a file written back
        held = root.get("held")
        if not isinstance(root["model"], str) or not isinstance(held, list) or \
                not all(name in PARAMETER_NAMES for name in held):
            raise FileProblem("\"model\" must name the model, with \"held\" the parameters it "
                              "held (bx ... gamma)")
        fields["model"], fields["held"] = root["model"], tuple(held)
    if "samples" not in root:
        raise FileProblem("incomplete calibration: no \"samples\"")
    if not _is_integer(root["samples"]) or root["samples"] < 0:
        raise FileProblem("\"samples\" must be a count")
    fields["samples"] = root["samples"]
    if "temperature" in root:  # temperature terms: apply needs them
        t = root["temperature"]
        ok = isinstance(t, dict) and _is_number(t.get("t0_C")) and all(
            isinstance(t.get(key), list) and len(t[key]) == 3 and all(map(_is_number, t[key]))
            for key in ("bias_tempco_nT_per_K", "scale_tempco_per_K"))
        if not ok:
            raise FileProblem("\"temperature\" must be an object with t0_C and the tempcos "
                              "(3 numbers each)")
        fields["temperature"] = t
    for key in ("raw_rms_nT", "residual_rms_nT", "coverage"):
        fields[key] = _number(root, key)
    fields["fluxcal_version"] = _string(root, "fluxcal_version")
    # Written for people; kept so that a file read and written again is the same file.
    fields["sigma_nT"] = float(root["sigma_nT"]) if _is_number(root.get("sigma_nT")) else None
    fields["iterations"] = root["iterations"] if _is_integer(root.get("iterations")) else None
    fields["stop"] = root["stop"] if isinstance(root.get("stop"), str) else None
    fields["condition"] = float(root["condition"]) if _is_number(root.get("condition")) \
        else None
    fields["correlation_widening"] = float(root["correlation_widening"]) \
        if _is_number(root.get("correlation_widening")) else None
    fields["outlier_limit_nT"] = float(root["outlier_limit_nT"]) \
        if _is_number(root.get("outlier_limit_nT")) else None
    outliers = root.get("outliers")
    fields["outliers"] = tuple(k for k in outliers if _is_integer(k) and k >= 0) \
        if isinstance(outliers, list) else ()
    fields["input"] = root["input"] if isinstance(root.get("input"), str) else None
    # The unit of the sample files (fit --unit): apply reads and writes in it.
    if "unit_nT" in root:
        unit_nT = _number(root, "unit_nT")
        if not 0.0 < unit_nT <= 1e12:
            raise FileProblem("\"unit_nT\" must be the nT in one unit of the samples")
        unit = root.get("unit")
        if not isinstance(unit, str) or len(unit.encode("utf-8")) >= 16:
            raise FileProblem("\"unit\" must name the samples' unit (with unit_nT)")
        fields["unit"], fields["unit_nT"] = unit, unit_nT
    warnings = root.get("warnings")
    fields["warnings"] = tuple(w for w in warnings if isinstance(w, str)) \
        if isinstance(warnings, list) else ()
    return fields
