# SPDX-License-Identifier: GPL-3.0-or-later
"""The ctypes layer: finding libfluxcal and libfluxcal-file, checking their
version, the C structs this package reads and a prototype for every
exported function.

Array arguments are declared ``c_void_p`` rather than ``POINTER(c_double)``:
the callers pass a numpy array's address as an int, which ctypes takes
without building a pointer object, and that is most of a small call's cost.
The shapes behind those addresses are checked in ``_arrays`` before any call.
Structs this package never looks inside are passed as ``c_void_p`` too.
"""
from __future__ import annotations

import ctypes
import os
import re
from ctypes import (
    POINTER,
    Structure,
    c_char,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_uint,
    c_ulong,
    c_void_p,
)
from pathlib import Path
from typing import Callable, List, Optional, Tuple

#: The sonames this package was written against; a new major version may
#: change anything and is refused.
SONAME = "libfluxcal.so.1"
FILE_SONAME = "libfluxcal-file.so.1"
#: The oldest 1.x whose interface this package uses (FLUXCAL_VERSION_NUMBER form).
MIN_VERSION_NUMBER = 10900

EKF_OPTIONS_VERSION = 2
EKF_STATS_VERSION = 1
CALIBRATE_OPTIONS_VERSION = 8
CALIBRATE_RESULT_VERSION = 7
CALIBRATION_VERSION = 4
EXPORT_OPTIONS_VERSION = 1
SIM_OPTIONS_VERSION = 4
SIM_COLUMNS_VERSION = 3
AFFINE_VERSION = 1
READINGS_CHECK_VERSION = 1
NAME_MAX = 512
IGRF_NAME = "IGRF-14"
IGRF_FIRST_YEAR = 1900.0
IGRF_LAST_YEAR = 2030.0
IGRF_MIN_ALTITUDE_KM = -1000.0
IGRF_TOTAL_SIGMA_NT = 150.0
FIT_MIN_SAMPLES = 10

METHOD_BATCH, METHOD_EKF, METHOD_VECTOR, METHOD_MANUAL, METHOD_GYRO = 0, 1, 2, 3, 4
KIND_SENSOR, KIND_THERMAL, KIND_VECTOR = 0, 1, 2
REFERENCE_CONSTANT, REFERENCE_PER_SAMPLE, REFERENCE_RELATIVE, REFERENCE_VECTOR = 0, 1, 2, 3
REFERENCE_ATTITUDE, REFERENCE_SENSOR = 4, 5
FIELD_GIVEN, FIELD_IGRF = 0, 1
DATE_NONE, DATE_GIVEN, DATE_ACQUIRED, DATE_TODAY = 0, 1, 2, 3
MODEL_FULL, MODEL_AUTO = 0, 6
EKF_START_GLOBAL, EKF_START_INITIAL = 0, 1
EKF_STAGE_QUADRIC, EKF_STAGE_PAPER = 0, 1


class Member(Structure):
    """fluxcal_member (layout.h): one member of a public struct, as the
    library was compiled."""
    _fields_ = [("name", c_char_p), ("type", c_char), ("count", c_size_t), ("offset", c_size_t),
                ("struct_name", c_char_p)]


# The library's structs this package uses, laid out from the library's own
# description once it is loaded (_lay_out): declared here, without members,
# so that the prototypes below can point to them.
(Params, EkfOptions, EkfStats, FieldModel, ReferenceLog, ModelScore, Calibration,
 CalibrateOptions, CalibrateResult, Affine, SimOptions, SimColumns, ReadingsCheck,
 ExportOptions) = (type(name, (Structure,), {}) for name in (
     "Params", "EkfOptions", "EkfStats", "FieldModel", "ReferenceLog", "ModelScore",
     "Calibration", "CalibrateOptions", "CalibrateResult", "Affine", "SimOptions",
     "SimColumns", "ReadingsCheck", "ExportOptions"))
_STRUCTS: dict = {}  # the mirrors laid out, by C name (a struct member's struct_name)
_ELEMENTS = {b"d": c_double, b"i": c_int, b"u": c_uint, b"z": c_size_t, b"l": c_ulong,
             b"c": c_char, b"p": c_void_p, b"s": c_char_p}


def _lay_out(mirror, layout) -> None:
    """Give mirror (CalibrateOptions: fluxcal_calibrate_options) the members
    layout() describes, and refuse the library unless ctypes then puts
    each at the library's offset and the whole at its size."""
    c_name = "fluxcal" + re.sub(r"([A-Z])", r"_\1", mirror.__name__).lower()
    count, size = c_size_t(), c_size_t()
    members = layout(c_name.encode("ascii"), ctypes.byref(count), ctypes.byref(size))
    members = members[:count.value] if members else []
    fields = []
    for m in members:
        element = _STRUCTS[m.struct_name] if m.type == b"S" else _ELEMENTS[m.type]
        fields.append((m.name.decode("ascii"), element if m.count == 1 else element * m.count))
    mirror._fields_ = fields
    if not members or ctypes.sizeof(mirror) != size.value or any(
            getattr(mirror, name).offset != m.offset for (name, _), m in zip(fields, members)):
        raise ImportError(f"fluxcal: ctypes cannot lay out {c_name} as the library does")
    _STRUCTS[c_name.encode("ascii")] = mirror

_size_p = POINTER(c_size_t)
_double_p = POINTER(c_double)
_P, _C, _R = POINTER(Params), POINTER(Calibration), POINTER(CalibrateResult)
_V = c_void_p

#: name: (restype, argtypes) of every function of libfluxcal (FLUXCAL_1.0 ... 1.8) this
#: package calls; a library without one of them is not one it can use.
PROTOTYPES = {
    # the names of status codes and enums, and the workspaces' sizes
    **dict.fromkeys(("fluxcal_strerror", "fluxcal_status_name", "fluxcal_model_name",
                     "fluxcal_kind_name", "fluxcal_method_name", "fluxcal_reference_name",
                     "fluxcal_stop_name", "fluxcal_param_name"), (c_char_p, [c_int])),
    **dict.fromkeys(("fluxcal_fit_workspace_size", "fluxcal_ekf_workspace_size",
                     "fluxcal_calibrate_workspace_size", "fluxcal_sim_workspace_size"),
                    (c_size_t, [])),
    "fluxcal_version_number": (c_uint, []),
    "fluxcal_version_string": (c_char_p, []),
    "fluxcal_params_check": (c_int, [_P]),
    "fluxcal_params_paper_table1": (None, [_P]),
    "fluxcal_forward_n": (c_int, [_P, c_size_t, _V, _V]),
    "fluxcal_correct_n": (c_int, [_P, c_size_t, _V, _V]),
    "fluxcal_params_to_affine": (c_int, [_P, POINTER(Affine)]),
    "fluxcal_igrf": (c_int, [c_double, c_double, c_double, c_double, _double_p, _double_p]),
    "fluxcal_decimal_year": (c_int, [c_int, c_int, c_int, _double_p]),
    "fluxcal_ekf_options_init": (c_int, [POINTER(EkfOptions), c_uint]),
    "fluxcal_ekf_init": (c_int, [_V, c_size_t, POINTER(EkfOptions), POINTER(c_void_p)]),
    "fluxcal_ekf_update": (c_int, [_V, _V, _V]),
    "fluxcal_ekf_update_n": (c_int, [_V, c_size_t, _V, _V, _size_p]),
    "fluxcal_ekf_estimate": (c_int, [_V, _P]),
    "fluxcal_ekf_covariance": (c_int, [_V, _V]),
    "fluxcal_ekf_count": (c_size_t, [_V]),
    "fluxcal_ekf_stats_init": (c_int, [POINTER(EkfStats), c_uint]),
    "fluxcal_ekf_calibration": (c_int, [_V, _C]),
    "fluxcal_ekf_get_stats": (c_int, [_V, POINTER(EkfStats)]),
    "fluxcal_calibrate_options_init": (c_int, [POINTER(CalibrateOptions), c_uint]),
    "fluxcal_calibrate_result_init": (c_int, [_R, c_uint]),
    "fluxcal_calibrate_workspace_size_for": (c_size_t, [POINTER(CalibrateOptions), c_size_t]),
    "fluxcal_calibrate": (c_int, [POINTER(CalibrateOptions), c_size_t, _V, _V, _V, c_size_t,
                                  _R]),
    "fluxcal_sim_options_init": (c_int, [POINTER(SimOptions), c_uint]),
    "fluxcal_sim_init": (c_int, [_V, c_size_t, POINTER(SimOptions), POINTER(c_void_p)]),
    "fluxcal_sim_columns_init": (c_int, [POINTER(SimColumns), c_uint]),
    "fluxcal_sim_read_columns": (c_int, [_V, c_size_t, POINTER(SimColumns), _size_p]),
    "fluxcal_calibration_init": (c_int, [_C, c_uint]),
    "fluxcal_calibration_check": (c_int, [_C]),
    "fluxcal_calibration_needs_temperature": (c_int, [_C]),
    "fluxcal_calibration_correct_n": (c_int, [_C, c_size_t, _V, _V, _V]),
    "fluxcal_calibration_to_ned": (c_int, [_C, c_size_t, _V, _V, c_size_t, _V, _V, c_double,
                                           _V]),
    "fluxcal_calibration_evaluate": (c_int, [_C, c_size_t, _V, _V, c_double]),
    "fluxcal_readings_check_init": (c_int, [c_void_p, c_uint]),
    "fluxcal_calibration_check_readings": (c_int, [_C, c_size_t, _V, _V, _V]),
    "fluxcal_struct_layout": (POINTER(Member), [c_char_p, _size_p, _size_p]),
    "fluxcal_quaternions_from_euler_deg": (c_int, [c_size_t, _V, _V]),
}

_E = POINTER(ExportOptions)
#: The same for libfluxcal-file (FLUXCAL_FILE_1.0 ... 1.3).
FILE_PROTOTYPES = {
    "fluxcal_file_version_number": (c_uint, []),
    "fluxcal_calibration_read": (c_int, [_V, c_size_t, _C, _V, c_size_t]),
    "fluxcal_calibration_load": (c_int, [c_char_p, _C, _V, c_size_t]),
    "fluxcal_calibration_read_outliers": (c_int, [_V, c_size_t, _V, c_size_t, _size_p]),
    "fluxcal_calibration_write": (c_int, [_C, _V, c_size_t, _size_p]),
    "fluxcal_calibration_warning_count": (c_size_t, [_C]),
    "fluxcal_calibration_warning": (c_int, [_C, c_size_t, POINTER(c_uint), _V, c_size_t,
                                            _size_p]),
    "fluxcal_calibrate_refusal": (c_int, [_R, c_int, _V, c_size_t, _size_p]),
    "fluxcal_calibrate_options_words": (c_int, [POINTER(CalibrateOptions), c_int, _V, c_size_t,
                                                _size_p]),
    "fluxcal_readings_warning_count": (c_size_t, [_C, _V]),
    "fluxcal_readings_warning": (c_int, [_C, _V, c_size_t, _V, c_size_t, _size_p]),
    "fluxcal_export_options_init": (c_int, [_E, c_uint]),
    "fluxcal_export_options_problem": (c_int, [_E, _V, c_size_t, _size_p]),
    "fluxcal_export_format": (c_char_p, [c_int]),
    "fluxcal_calibration_export": (c_int, [_C, _E, _V, c_size_t, _size_p]),
    "fluxcal_export_warning_count": (c_size_t, [_C, _E]),
    "fluxcal_export_warning": (c_int, [_C, _E, c_size_t, _V, c_size_t, _size_p]),
    "fluxcal_file_publish": (c_int, [c_char_p, _V, c_size_t, c_int, POINTER(c_char_p), _V,
                                     c_size_t]),
    "fluxcal_file_struct_layout": (POINTER(Member), [c_char_p, _size_p, _size_p]),
}


class _DlInfo(Structure):
    _fields_ = [("dli_fname", c_char_p), ("dli_fbase", c_void_p), ("dli_sname", c_char_p),
                ("dli_saddr", c_void_p)]


def _loaded_path(function, fallback: str) -> str:
    """The file the dynamic loader actually mapped (a soname says only what
    was asked for)."""
    try:
        dladdr = ctypes.CDLL(None).dladdr
    except (OSError, AttributeError):
        return fallback
    dladdr.argtypes = [c_void_p, POINTER(_DlInfo)]
    dladdr.restype = c_int
    info = _DlInfo()
    if dladdr(ctypes.cast(function, c_void_p).value, ctypes.byref(info)) == 0 or \
            not info.dli_fname:
        return fallback
    return os.path.abspath(os.fsdecode(info.dli_fname))


def _version_problem(number: int, text: str, what: str) -> Optional[str]:
    if number // 10000 != MIN_VERSION_NUMBER // 10000 or number < MIN_VERSION_NUMBER:
        return (f"it is {what} {text}; this package needs 1.x, at least "
                f"{MIN_VERSION_NUMBER // 10000}.{MIN_VERSION_NUMBER // 100 % 100}")
    return None


def _try(path: str, prototypes: dict, check: Callable,
         what: str) -> Tuple[Optional[ctypes.CDLL], str]:
    try:
        found = ctypes.CDLL(path)
    except OSError as error:
        return None, str(error)
    missing = [name for name in prototypes if not hasattr(found, name)]
    if missing:
        return None, f"not {what} 1.x: no {', '.join(missing[:3])}"
    for name, (restype, argtypes) in prototypes.items():
        function = getattr(found, name)
        function.restype = restype
        function.argtypes = argtypes
    problem = check(found)
    return (None, problem) if problem else (found, "")


def _core_version(found) -> Optional[str]:
    return _version_problem(found.fluxcal_version_number(),
                            found.fluxcal_version_string().decode("ascii", "replace"),
                            "libfluxcal")


def _file_version(found) -> Optional[str]:
    number = found.fluxcal_file_version_number()
    return _version_problem(number, f"{number // 10000}.{number // 100 % 100}.{number % 100}",
                            "libfluxcal-file")


def bundled_library(soname: str = SONAME) -> Path:
    """Where a library shipped inside the package sits."""
    return Path(__file__).resolve().parent / "_lib" / soname


def _find(variable: str, soname: str, prototypes: dict, check: Callable,
          beside: Optional[str]) -> Tuple[ctypes.CDLL, str]:
    """$variable when set (and then only it: an explicit choice that fails
    must not quietly become another library), else the copy inside the
    package, else the one beside the library found before it (beside), else
    the soname through the dynamic loader's search (LD_LIBRARY_PATH, the
    ld.so cache, the system paths)."""
    what = soname.split(".so")[0]
    explicit = os.environ.get(variable)
    if explicit:
        found, why = _try(explicit, prototypes, check, what)
        if found is not None:
            return found, _loaded_path(getattr(found, next(iter(prototypes))), explicit)
        raise ImportError(f"fluxcal: cannot use {variable}={explicit}: {why} "
                          "(unset it to use the bundled or the system one)")
    tried: List[str] = [f"{variable}: not set"]
    candidates = []
    if bundled_library(soname).exists():
        candidates.append(str(bundled_library(soname)))
    else:
        tried.append(f"{bundled_library(soname)}: not bundled with this package")
    if beside is not None and (Path(beside).parent / soname).exists():
        candidates.append(str(Path(beside).parent / soname))
    candidates.append(soname)
    for candidate in candidates:
        found, why = _try(candidate, prototypes, check, what)
        if found is not None:
            return found, _loaded_path(getattr(found, next(iter(prototypes))), candidate)
        tried.append(f"{candidate}: {why}")
    raise ImportError(f"fluxcal: {what} not found; tried, in order:\n  " +
                      "\n  ".join(tried) +
                      "\nInstall the package with pip (which builds the libraries into it), "
                      f"install fluxcal (cmake --install), or set {variable} to the path of "
                      f"{soname}.")


lib, library_path = _find("FLUXCAL_LIBRARY", SONAME, PROTOTYPES, _core_version, None)
library_version: str = lib.fluxcal_version_string().decode("ascii")
file_lib, file_library_path = _find("FLUXCAL_FILE_LIBRARY", FILE_SONAME, FILE_PROTOTYPES,
                                    _file_version,
                                    library_path if os.environ.get("FLUXCAL_LIBRARY") else None)
for _mirror in (Params, EkfOptions, EkfStats, FieldModel, ReferenceLog, ModelScore, Calibration,
                CalibrateOptions, CalibrateResult, Affine, SimOptions, SimColumns, ReadingsCheck):
    _lay_out(_mirror, lib.fluxcal_struct_layout)
_lay_out(ExportOptions, file_lib.fluxcal_file_struct_layout)


def _names(function, count: int) -> Tuple[str, ...]:
    return tuple(function(i).decode("ascii") for i in range(count))


#: The library's names for its enums, in enum order.
MODEL_NAMES = _names(lib.fluxcal_model_name, MODEL_AUTO + 1)
METHOD_NAMES = _names(lib.fluxcal_method_name, METHOD_GYRO + 1)
REFERENCE_NAMES = _names(lib.fluxcal_reference_name, REFERENCE_SENSOR + 1)
STOP_NAMES = _names(lib.fluxcal_stop_name, 4)
PARAMETER_NAMES = _names(lib.fluxcal_param_name, 9)
EXPORT_FORMATS = _names(file_lib.fluxcal_export_format, 5)


def message(status: int) -> str:
    return lib.fluxcal_strerror(status).decode("utf-8", "replace")


def status_name(status: int) -> Optional[str]:
    name = lib.fluxcal_status_name(status)
    return None if name is None else name.decode("ascii")


def text(call: Callable[..., int], *args) -> Tuple[int, str]:
    """A libfluxcal-file text, its two-call way: (status, the text)."""
    needed = c_size_t(0)
    status = call(*args, None, 0, ctypes.byref(needed))
    if status != -17:  # FLUXCAL_ERR_BUFFER_TOO_SMALL: the size it needs
        return status, ""
    buffer = ctypes.create_string_buffer(needed.value)
    status = call(*args, buffer, needed.value, ctypes.byref(needed))
    return status, buffer.value.decode("utf-8", "replace")


def _defaults(struct, init, version):
    template = struct()
    init(ctypes.byref(template), version)
    return template


# The library's defaults, filled once; each call gets a copy (fresh).
EKF_OPTIONS = _defaults(EkfOptions, lib.fluxcal_ekf_options_init, EKF_OPTIONS_VERSION)
SIM_OPTIONS = _defaults(SimOptions, lib.fluxcal_sim_options_init, SIM_OPTIONS_VERSION)
SIM_COLUMNS = _defaults(SimColumns, lib.fluxcal_sim_columns_init, SIM_COLUMNS_VERSION)
EKF_STATS = _defaults(EkfStats, lib.fluxcal_ekf_stats_init, EKF_STATS_VERSION)
CALIBRATE_OPTIONS = _defaults(CalibrateOptions, lib.fluxcal_calibrate_options_init,
                               CALIBRATE_OPTIONS_VERSION)
CALIBRATE_RESULT = _defaults(CalibrateResult, lib.fluxcal_calibrate_result_init,
                              CALIBRATE_RESULT_VERSION)
CALIBRATION = _defaults(Calibration, lib.fluxcal_calibration_init, CALIBRATION_VERSION)
EXPORT_OPTIONS = _defaults(ExportOptions, file_lib.fluxcal_export_options_init,
                            EXPORT_OPTIONS_VERSION)
READINGS_CHECK = _defaults(ReadingsCheck, lib.fluxcal_readings_check_init, READINGS_CHECK_VERSION)


def fresh(template: Structure) -> Structure:
    """A copy of one of the templates above, for a call to fill."""
    return type(template).from_buffer_copy(template)


EKF_WORKSPACE_SIZE: int = lib.fluxcal_ekf_workspace_size()
SIM_WORKSPACE_SIZE: int = lib.fluxcal_sim_workspace_size()
CALIBRATE_WORKSPACE_SIZE: int = lib.fluxcal_calibrate_workspace_size()
