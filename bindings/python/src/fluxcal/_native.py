# SPDX-License-Identifier: GPL-3.0-or-later
"""The ctypes layer: finding libfluxcal, checking its version, the C structs
and a prototype for every exported function.

Array arguments are declared ``c_void_p`` rather than ``POINTER(c_double)``:
the callers pass a numpy array's address as an int, which ctypes takes
without building a pointer object, and that is most of a small call's cost.
The shapes behind those addresses are checked in ``_arrays`` before any call.
"""
from __future__ import annotations

import ctypes
import os
from ctypes import (
    POINTER,
    Structure,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_uint,
    c_ulong,
    c_void_p,
)
from pathlib import Path
from typing import List, Optional, Tuple

#: The soname this package was written against; a new major version may
#: change anything and is refused.
SONAME = "libfluxcal.so.1"
#: The oldest 1.x whose interface this package uses (FLUXCAL_VERSION_NUMBER form).
MIN_VERSION_NUMBER = 10400

FIT_OPTIONS_VERSION = 3
FIT_RESULT_VERSION = 2
EKF_OPTIONS_VERSION = 2
EKF_STATS_VERSION = 1
CALIBRATE_OPTIONS_VERSION = 3
CALIBRATE_RESULT_VERSION = 3
FIGURES_VERSION = 1
SIM_OPTIONS_VERSION = 1
AFFINE_VERSION = 1
PARAM_ALL = 0x1FF
THERMAL_OPTIONS_VERSION = 1
THERMAL_RESULT_VERSION = 1
VECTOR_OPTIONS_VERSION = 1
VECTOR_RESULT_VERSION = 1
IGRF_NAME = "IGRF-14"
IGRF_FIRST_YEAR = 1900.0
IGRF_LAST_YEAR = 2030.0
IGRF_MIN_ALTITUDE_KM = -1000.0
IGRF_TOTAL_SIGMA_NT = 150.0
FIT_MIN_SAMPLES = 10
COVERAGE_CELLS = 48
WORKSPACE_ALIGNMENT = 8

REFERENCE_CONSTANT = 0
REFERENCE_PER_SAMPLE = 1
REFERENCE_RELATIVE = 2

METHOD_BATCH = 0
METHOD_EKF = 1
EKF_START_GLOBAL = 0
EKF_START_INITIAL = 1
EKF_STAGE_QUADRIC = 0
EKF_STAGE_PAPER = 1

#: FLUXCAL_WARN_* (calibrate.h)
WARN_RELATIVE = 0x1
WARN_LOW_COVERAGE = 0x2
WARN_NOISE_ABOVE_SIGMA = 0x4
WARN_INCONSISTENT = 0x8
WARN_REFUSED = 0x10
WARN_NO_HANDOVER = 0x20
WARN_REPEATED = 0x40
WARN_OUTLIERS = 0x80
WARN_CORRELATED = 0x100
WARN_REDUCED = 0x200
#: fluxcal_model (calibrate.h), by the names the library gives them
MODEL_FULL, MODEL_DIAGONAL, MODEL_OFFSETS = 0, 1, 2
MODEL_PLANAR_X, MODEL_PLANAR_Y, MODEL_PLANAR_Z, MODEL_AUTO = 3, 4, 5, 6

#: fluxcal_stop values, as the calibration file spells them.
STOP_NAMES = ("none", "small step", "no improvement", "iteration limit")


class Params(Structure):
    _fields_ = [("bias_nT", c_double * 3), ("scale", c_double * 3),
                ("nonorth_rad", c_double * 3)]


class FitOptions(Structure):
    _fields_ = [("version", c_uint), ("field_nT", c_double), ("noise_nT", c_double),
                ("max_iterations", c_uint), ("tolerance", c_double),
                ("unobservable_limit", c_double), ("keep_outliers", c_int),
                ("outlier_sigmas", c_double), ("held", c_uint)]


class FitResult(Structure):
    _fields_ = [("version", c_uint), ("params", Params), ("covariance", c_double * 81),
                ("stddev", c_double * 9), ("raw_rms_nT", c_double),
                ("residual_rms_nT", c_double), ("sigma_nT", c_double), ("field_nT", c_double),
                ("condition", c_double), ("coverage", c_double), ("samples", c_size_t),
                ("iterations", c_uint), ("stop", c_int), ("reference", c_int),
                ("unobservable", c_uint), ("outliers", c_size_t), ("outlier_limit_nT", c_double),
                ("outlier_run_limit_nT", c_double)]


class EkfOptions(Structure):
    _fields_ = [("version", c_uint), ("initial", Params), ("initial_stddev", c_double * 9),
                ("initial_covariance", c_void_p), ("noise_nT", c_double * 3),
                ("field_nT", c_double), ("reference_noise_nT", c_double),
                ("forgetting", c_double), ("start", c_int), ("estimate_noise", c_int),
                ("skip_refused", c_int), ("gate", c_double)]


class EkfStats(Structure):
    _fields_ = [("version", c_uint), ("accepted", c_size_t), ("refused", c_size_t),
                ("gated", c_size_t), ("stage", c_int), ("handover", c_size_t),
                ("has_estimate", c_int), ("noise_factor", c_double), ("sigma_nT", c_double),
                ("dof", c_double), ("consistency", c_double),
                ("consistency_samples", c_size_t)]


class CalibrateOptions(Structure):
    _fields_ = [("version", c_uint), ("method", c_int), ("field_nT", c_double),
                ("noise_nT", c_double), ("reference_noise_nT", c_double),
                ("max_iterations", c_uint), ("tolerance", c_double),
                ("unobservable_limit", c_double), ("coverage_warning", c_double),
                ("consistency_limit", c_double), ("keep_outliers", c_int),
                ("outlier_sigmas", c_double), ("field_sigma_nT", c_double), ("model", c_int)]


class CalibrateResult(Structure):
    _fields_ = [("version", c_uint), ("method", c_int), ("reference", c_int),
                ("params", Params), ("covariance", c_double * 81), ("stddev", c_double * 9),
                ("raw_rms_nT", c_double), ("residual_rms_nT", c_double),
                ("sigma_nT", c_double), ("field_nT", c_double), ("coverage_raw", c_double),
                ("coverage", c_double), ("condition", c_double), ("iterations", c_uint),
                ("stop", c_int), ("unobservable", c_uint), ("warnings", c_uint),
                ("samples", c_size_t), ("refused", c_size_t), ("handover", c_size_t),
                ("consistency", c_double), ("repeated", c_size_t), ("noise_dof", c_double),
                ("outliers", c_size_t), ("outlier_limit_nT", c_double),
                ("outlier_run_limit_nT", c_double), ("correlation_widening", c_double),
                ("model", c_int), ("held", c_uint), ("determinable_model", c_int)]


class VectorOptions(Structure):
    _fields_ = [("version", c_uint), ("noise_nT", c_double), ("max_iterations", c_uint),
                ("unobservable_limit", c_double), ("keep_outliers", c_int),
                ("outlier_sigmas", c_double)]


class VectorResult(Structure):
    _fields_ = [("version", c_uint), ("params", Params), ("rotation", c_double * 9),
                ("rotation_rad", c_double * 3), ("covariance", c_double * 144),
                ("stddev", c_double * 12), ("raw_rms_nT", c_double),
                ("residual_rms_nT", c_double), ("sigma_nT", c_double), ("field_nT", c_double),
                ("samples", c_size_t), ("outliers", c_size_t), ("outlier_limit_nT", c_double),
                ("iterations", c_uint), ("unobservable", c_uint)]


class ThermalParams(Structure):
    _fields_ = [("at_t0", Params), ("t0_C", c_double), ("bias_tempco_nT_per_K", c_double * 3),
                ("scale_tempco_per_K", c_double * 3)]


class ThermalOptions(Structure):
    _fields_ = [("version", c_uint), ("field_nT", c_double), ("noise_nT", c_double),
                ("max_iterations", c_uint), ("unobservable_limit", c_double),
                ("keep_outliers", c_int), ("outlier_sigmas", c_double)]


class ThermalResult(Structure):
    _fields_ = [("version", c_uint), ("params", ThermalParams), ("covariance", c_double * 225),
                ("stddev", c_double * 15), ("raw_rms_nT", c_double),
                ("residual_rms_nT", c_double), ("sigma_nT", c_double), ("field_nT", c_double),
                ("t_min_C", c_double), ("t_max_C", c_double), ("samples", c_size_t),
                ("outliers", c_size_t), ("outlier_limit_nT", c_double), ("iterations", c_uint),
                ("unobservable", c_uint)]


class Figures(Structure):
    _fields_ = [("version", c_uint), ("raw_rms_nT", c_double), ("residual_rms_nT", c_double),
                ("field_nT", c_double), ("coverage_raw", c_double), ("coverage", c_double)]


class Affine(Structure):
    _fields_ = [("version", c_uint), ("offset_nT", c_double * 3), ("matrix", c_double * 9),
                ("symmetric", c_double * 9), ("rotation", c_double * 9),
                ("rotation_rad", c_double)]


class SimOptions(Structure):
    _fields_ = [("version", c_uint), ("seed", c_ulong), ("count", c_size_t),
                ("rate_hz", c_double), ("field_nT", c_double), ("drift_nT", c_double),
                ("noise_nT", c_double), ("truth", Params), ("reference_noise_nT", c_double)]


_size_p = POINTER(c_size_t)

#: name: (restype, argtypes) for every symbol of libfluxcal.map's FLUXCAL_1.0,
#: FLUXCAL_1.1, FLUXCAL_1.2, FLUXCAL_1.3 and FLUXCAL_1.4.
PROTOTYPES = {
    "fluxcal_version_number": (c_uint, []),
    "fluxcal_version_string": (c_char_p, []),
    "fluxcal_strerror": (c_char_p, [c_int]),
    "fluxcal_status_name": (c_char_p, [c_int]),
    "fluxcal_params_identity": (None, [POINTER(Params)]),
    "fluxcal_params_check": (c_int, [POINTER(Params)]),
    "fluxcal_params_to_vector": (None, [POINTER(Params), c_void_p]),
    "fluxcal_params_from_vector": (None, [POINTER(Params), c_void_p]),
    "fluxcal_params_paper_table1": (None, [POINTER(Params)]),
    "fluxcal_forward": (c_int, [POINTER(Params), c_void_p, c_void_p]),
    "fluxcal_correct": (c_int, [POINTER(Params), c_void_p, c_void_p]),
    "fluxcal_forward_n": (c_int, [POINTER(Params), c_size_t, c_void_p, c_void_p]),
    "fluxcal_correct_n": (c_int, [POINTER(Params), c_size_t, c_void_p, c_void_p]),
    "fluxcal_params_to_affine": (c_int, [POINTER(Params), POINTER(Affine)]),
    "fluxcal_igrf": (c_int, [c_double, c_double, c_double, c_double, POINTER(c_double),
                             POINTER(c_double)]),
    "fluxcal_decimal_year": (c_int, [c_int, c_int, c_int, POINTER(c_double)]),
    "fluxcal_vector_options_init": (c_int, [POINTER(VectorOptions), c_uint]),
    "fluxcal_vector_result_init": (c_int, [POINTER(VectorResult), c_uint]),
    "fluxcal_vector_fit": (c_int, [POINTER(VectorOptions), c_size_t, c_void_p, c_void_p,
                                   POINTER(VectorResult)]),
    "fluxcal_vector_correct_n": (c_int, [POINTER(Params), c_void_p, c_size_t, c_void_p,
                                         c_void_p]),
    "fluxcal_vector_outliers": (c_int, [POINTER(VectorResult), c_size_t, c_void_p, c_void_p,
                                        c_void_p, c_size_t, _size_p]),
    "fluxcal_thermal_at": (c_int, [POINTER(ThermalParams), c_double, POINTER(Params)]),
    "fluxcal_thermal_correct_n": (c_int, [POINTER(ThermalParams), c_size_t, c_void_p, c_void_p,
                                          c_void_p]),
    "fluxcal_thermal_options_init": (c_int, [POINTER(ThermalOptions), c_uint]),
    "fluxcal_thermal_result_init": (c_int, [POINTER(ThermalResult), c_uint]),
    "fluxcal_thermal_fit": (c_int, [POINTER(ThermalOptions), POINTER(Params), c_size_t, c_void_p,
                                    c_void_p, c_void_p, POINTER(ThermalResult)]),
    "fluxcal_thermal_outliers": (c_int, [POINTER(ThermalResult), c_size_t, c_void_p, c_void_p,
                                         c_void_p, c_void_p, c_size_t, _size_p]),
    "fluxcal_model_held": (c_uint, [c_int]),
    "fluxcal_model_name": (c_char_p, [c_int]),
    "fluxcal_reference_at": (c_int, [c_size_t, c_void_p, c_void_p, c_double, c_double, c_size_t,
                                     c_void_p, c_void_p, c_void_p, c_void_p, c_void_p,
                                     _size_p]),
    "fluxcal_coverage_cell": (c_int, [c_void_p]),
    "fluxcal_coverage_cell_bounds": (c_int, [c_int, POINTER(c_double), POINTER(c_double),
                                             POINTER(c_double), POINTER(c_double)]),
    "fluxcal_coverage": (c_int, [POINTER(Params), c_size_t, c_void_p, POINTER(c_double)]),
    "fluxcal_fit_options_init": (c_int, [POINTER(FitOptions), c_uint]),
    "fluxcal_fit_result_init": (c_int, [POINTER(FitResult), c_uint]),
    "fluxcal_fit_workspace_size": (c_size_t, []),
    "fluxcal_fit": (c_int, [POINTER(FitOptions), c_size_t, c_void_p, c_void_p, c_void_p,
                            c_size_t, POINTER(FitResult)]),
    "fluxcal_ekf_options_init": (c_int, [POINTER(EkfOptions), c_uint]),
    "fluxcal_ekf_workspace_size": (c_size_t, []),
    "fluxcal_ekf_init": (c_int, [c_void_p, c_size_t, POINTER(EkfOptions), POINTER(c_void_p)]),
    "fluxcal_ekf_update": (c_int, [c_void_p, c_void_p, c_void_p]),
    "fluxcal_ekf_update_n": (c_int, [c_void_p, c_size_t, c_void_p, c_void_p, _size_p]),
    "fluxcal_ekf_estimate": (c_int, [c_void_p, POINTER(Params)]),
    "fluxcal_ekf_covariance": (c_int, [c_void_p, c_void_p]),
    "fluxcal_ekf_count": (c_size_t, [c_void_p]),
    "fluxcal_ekf_stats_init": (c_int, [POINTER(EkfStats), c_uint]),
    "fluxcal_ekf_get_stats": (c_int, [c_void_p, POINTER(EkfStats)]),
    "fluxcal_calibrate_options_init": (c_int, [POINTER(CalibrateOptions), c_uint]),
    "fluxcal_calibrate_result_init": (c_int, [POINTER(CalibrateResult), c_uint]),
    "fluxcal_calibrate_workspace_size": (c_size_t, []),
    "fluxcal_calibrate": (c_int, [POINTER(CalibrateOptions), c_size_t, c_void_p, c_void_p,
                                  c_void_p, c_size_t, POINTER(CalibrateResult)]),
    "fluxcal_calibrate_outliers": (c_int, [POINTER(CalibrateResult), c_size_t, c_void_p,
                                           c_void_p, c_void_p, c_size_t, _size_p]),
    "fluxcal_figures_init": (c_int, [POINTER(Figures), c_uint]),
    "fluxcal_evaluate": (c_int, [POINTER(Params), c_size_t, c_void_p, c_void_p, c_double,
                                 POINTER(Figures)]),
    "fluxcal_sim_options_init": (c_int, [POINTER(SimOptions), c_uint]),
    "fluxcal_sim_workspace_size": (c_size_t, []),
    "fluxcal_sim_init": (c_int, [c_void_p, c_size_t, POINTER(SimOptions), POINTER(c_void_p)]),
    "fluxcal_sim_read": (c_int, [c_void_p, c_size_t, c_void_p, c_void_p, c_void_p, c_void_p,
                                 _size_p]),
}


class _DlInfo(Structure):
    _fields_ = [("dli_fname", c_char_p), ("dli_fbase", c_void_p), ("dli_sname", c_char_p),
                ("dli_saddr", c_void_p)]


def _loaded_path(lib: ctypes.CDLL, fallback: str) -> str:
    """The file the dynamic loader actually mapped (a soname says only what
    was asked for)."""
    try:
        libc = ctypes.CDLL(None)
        dladdr = libc.dladdr
    except (OSError, AttributeError):
        return fallback
    dladdr.argtypes = [c_void_p, POINTER(_DlInfo)]
    dladdr.restype = c_int
    info = _DlInfo()
    address = ctypes.cast(lib.fluxcal_version_number, c_void_p).value
    if dladdr(address, ctypes.byref(info)) == 0 or not info.dli_fname:
        return fallback
    return os.path.abspath(os.fsdecode(info.dli_fname))


def _bind(lib: ctypes.CDLL) -> None:
    for name, (restype, argtypes) in PROTOTYPES.items():
        function = getattr(lib, name)
        function.restype = restype
        function.argtypes = argtypes


def _version_problem(lib: ctypes.CDLL) -> Optional[str]:
    number = lib.fluxcal_version_number()
    text = lib.fluxcal_version_string().decode("ascii", "replace")
    if number // 10000 != MIN_VERSION_NUMBER // 10000 or number < MIN_VERSION_NUMBER:
        return (f"it is libfluxcal {text}; this package needs 1.x, at least "
                f"{MIN_VERSION_NUMBER // 10000}.{MIN_VERSION_NUMBER // 100 % 100}")
    return None


def _try(path: str) -> Tuple[Optional[ctypes.CDLL], str]:
    try:
        lib = ctypes.CDLL(path)
    except OSError as error:
        return None, str(error)
    missing = [name for name in PROTOTYPES if not hasattr(lib, name)]
    if missing:
        return None, f"not libfluxcal 1.x: no {', '.join(missing[:3])}"
    _bind(lib)
    problem = _version_problem(lib)
    if problem is not None:
        return None, problem
    return lib, ""


def bundled_library() -> Path:
    """Where a library shipped inside the package sits."""
    return Path(__file__).resolve().parent / "_lib" / SONAME


def load() -> Tuple[ctypes.CDLL, str]:
    """Find libfluxcal: $FLUXCAL_LIBRARY when set (and then only it: an
    explicit choice that fails must not quietly become another library),
    else the copy inside the package, else the soname through the dynamic
    loader's search (LD_LIBRARY_PATH, the ld.so cache, the system paths)."""
    tried: List[str] = []
    explicit = os.environ.get("FLUXCAL_LIBRARY")
    if explicit:
        lib, why = _try(explicit)
        if lib is not None:
            return lib, _loaded_path(lib, explicit)
        raise ImportError(f"fluxcal: cannot use FLUXCAL_LIBRARY={explicit}: {why} "
                          "(unset it to use the bundled or the system libfluxcal)")
    candidates = []
    if bundled_library().exists():
        candidates.append(str(bundled_library()))
    else:
        tried.append(f"{bundled_library()}: not bundled with this package")
    candidates.append(SONAME)
    for candidate in candidates:
        lib, why = _try(candidate)
        if lib is not None:
            return lib, _loaded_path(lib, candidate)
        tried.append(f"{candidate}: {why}")
    raise ImportError("fluxcal: libfluxcal not found; tried, in order:\n  " +
                      "\n  ".join(["FLUXCAL_LIBRARY: not set"] + tried) +
                      "\nInstall the package with pip (which builds libfluxcal into it), "
                      "install libfluxcal (cmake --install), or set FLUXCAL_LIBRARY to the "
                      "path of libfluxcal.so.1.")


lib, library_path = load()
library_version: str = lib.fluxcal_version_string().decode("ascii")


#: fluxcal_model_name() of each fluxcal_model, in enum order
MODEL_NAMES = tuple(lib.fluxcal_model_name(i).decode("ascii") for i in range(MODEL_AUTO + 1))


def message(status: int) -> str:
    return lib.fluxcal_strerror(status).decode("utf-8", "replace")


def status_name(status: int) -> Optional[str]:
    name = lib.fluxcal_status_name(status)
    return None if name is None else name.decode("ascii")


def _defaults(struct, init, version):
    template = struct()
    init(ctypes.byref(template), version)
    return template


# The library's defaults, filled once; each call gets a copy.
_FIT_OPTIONS = _defaults(FitOptions, lib.fluxcal_fit_options_init, FIT_OPTIONS_VERSION)
_FIT_RESULT = _defaults(FitResult, lib.fluxcal_fit_result_init, FIT_RESULT_VERSION)
_EKF_OPTIONS = _defaults(EkfOptions, lib.fluxcal_ekf_options_init, EKF_OPTIONS_VERSION)
_SIM_OPTIONS = _defaults(SimOptions, lib.fluxcal_sim_options_init, SIM_OPTIONS_VERSION)
_EKF_STATS = _defaults(EkfStats, lib.fluxcal_ekf_stats_init, EKF_STATS_VERSION)
_CALIBRATE_OPTIONS = _defaults(CalibrateOptions, lib.fluxcal_calibrate_options_init,
                               CALIBRATE_OPTIONS_VERSION)
_CALIBRATE_RESULT = _defaults(CalibrateResult, lib.fluxcal_calibrate_result_init,
                              CALIBRATE_RESULT_VERSION)
_FIGURES = _defaults(Figures, lib.fluxcal_figures_init, FIGURES_VERSION)


def fit_options() -> FitOptions:
    return FitOptions.from_buffer_copy(_FIT_OPTIONS)


def fit_result() -> FitResult:
    return FitResult.from_buffer_copy(_FIT_RESULT)


def ekf_options() -> EkfOptions:
    return EkfOptions.from_buffer_copy(_EKF_OPTIONS)


def sim_options() -> SimOptions:
    return SimOptions.from_buffer_copy(_SIM_OPTIONS)


def ekf_stats() -> EkfStats:
    return EkfStats.from_buffer_copy(_EKF_STATS)


def calibrate_options() -> CalibrateOptions:
    return CalibrateOptions.from_buffer_copy(_CALIBRATE_OPTIONS)


def calibrate_result() -> CalibrateResult:
    return CalibrateResult.from_buffer_copy(_CALIBRATE_RESULT)


def vector_options() -> VectorOptions:
    options = VectorOptions()
    lib.fluxcal_vector_options_init(ctypes.byref(options), VECTOR_OPTIONS_VERSION)
    return options


def vector_result() -> VectorResult:
    result = VectorResult()
    lib.fluxcal_vector_result_init(ctypes.byref(result), VECTOR_RESULT_VERSION)
    return result


def figures() -> Figures:
    return Figures.from_buffer_copy(_FIGURES)


FIT_WORKSPACE_SIZE: int = lib.fluxcal_fit_workspace_size()
EKF_WORKSPACE_SIZE: int = lib.fluxcal_ekf_workspace_size()
SIM_WORKSPACE_SIZE: int = lib.fluxcal_sim_workspace_size()
CALIBRATE_WORKSPACE_SIZE: int = lib.fluxcal_calibrate_workspace_size()
