# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.fit: a calibration from arrays, by libfluxcal's fluxcal_calibrate,
the pipeline ``fluxcal-cli fit`` runs too (same readings, same doubles)."""
from __future__ import annotations

import ctypes
import math
import threading
import warnings as _warnings
from typing import List, Optional, Tuple, Union

import numpy as np

from . import _arrays, _native, calfile
from .calibration import Calibration
from .errors import NoFieldError, OutliersError, UnobservableError, error
from .geomag import GeomagneticField
from .model import LIBRARY_BLOCK, ArrayLike

_BLOCK_OFFSET = _native.CalibrateResult.params.offset
_NO_OUTLIERS = np.empty(0, dtype=np.int64)
_NO_OUTLIERS.flags.writeable = False
# Each thread's workspace, kept between fits (the library zeroes what it uses).
_workspaces = threading.local()


def _workspace() -> int:
    address = getattr(_workspaces, "address", None)
    if address is None:
        buffer = np.empty(-(-_native.CALIBRATE_WORKSPACE_SIZE // 8), dtype=np.float64)
        _workspaces.buffer, _workspaces.address = buffer, buffer.ctypes.data
        address = _workspaces.address
    return address


class CalibrationWarning(UserWarning):
    """A calibration was found but something about it deserves a look (it
    is also in ``Calibration.warnings`` and in the file)."""


def fit(samples: ArrayLike, field: Union[None, float, GeomagneticField] = None,
        reference: Optional[ArrayLike] = None, method: str = "batch",
        sigma: Optional[float] = None, *, field_sigma: Optional[float] = None,
        times: Optional[ArrayLike] = None,
        reference_log: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        reference_offset: float = 0.0, reference_max_gap: float = 5.0, model: str = "full",
        reference_vectors: Optional[ArrayLike] = None, temperature: Optional[ArrayLike] = None,
        max_iterations: Optional[int] = None, tolerance: Optional[float] = None,
        keep_outliers: bool = False) -> Calibration:
    """Estimate the nine parameters from raw readings taken in many attitudes.

    samples:   (N, 3) raw readings in nT, N >= 10.
    field:     the constant |B| in nT, when there is no per-sample reference,
               or a model's: ``fluxcal.igrf(lat, lon, alt_km, date)`` (the
               calibration then records the model, place and date, and its
               ``sigma_nT`` goes into the scale factors' uncertainty).
    field_sigma: how far the constant field may lie from |B| at the site,
               1-sigma in nT (default 0 for a number, the model's sigma_nT
               for a model): a field off by e scales the three scale factors
               by 1 - e/|B| together, which the covariance then holds.
    reference: (N,) scalar magnitudes (e.g. an optical-pump magnetometer)
               in nT, one per sample.
    With neither, the fit is relative: |B| is taken as the data's mean
    radius, the overall scale is not calibrated, and the result says so.
    method:    "batch" (maximum likelihood: closed-form start, then
               Levenberg-Marquardt; reaches the Cramer-Rao bound) or "ekf"
               (the online filter, one pass in sample order: least squares
               on the quadric, then the paper's extended Kalman filter;
               needs field or reference; refuses non-finite or wild samples
               one by one and says how many).
    sigma:     the sensor's noise 1-sigma in nT, fixed (the covariance
               assumes it); default: estimated (batch: from the residuals,
               ekf: from the innovations).
    reference_log: a scalar magnetometer's log on its own clock and rate, a
               pair (log_times_s, log_nT) with the times strictly
               increasing: |B| at each sample is interpolated linearly from
               it at the samples' ``times`` (N,) in seconds, the log's clock
               plus ``reference_offset`` being theirs. Samples outside the
               log or between two entries more than ``reference_max_gap`` s
               apart are left out (``Calibration.reference_log["dropped"]``
               counts them; ``outliers`` still index the samples given).
    model:     what the batch fit determines: "full" (all nine), "diagonal"
               (the angles held at 0), "offsets" (the biases only),
               "planar-x", "planar-y", "planar-z" (the sensor turned about
               one axis: its bias, scale factor and the two angles tying it
               in held), or "auto" (the richest the attitudes determine;
               ``Calibration.model`` says which). What a reduced model holds
               is not calibrated (``Calibration.held``, and a warning).
               UnobservableError.determinable names the model the attitudes
               would determine when the one asked for is refused.
    reference_vectors: (N, 3) the field at each sample in a reference frame
               (a coil facility's applied field, or a known attitude times a
               known field): the vector calibration (vector.h), the nine
               parameters and the rotation from the reference frame to the
               sensor's (``Calibration.rotation``); ``apply`` then gives the
               field in the reference frame. Not with field, reference,
               reference_log, a model or method='ekf'.
    temperature: (N,) each sample's temperature in degC: the batch fit adds
               temperature terms (thermal.h: biases and scale factors linear
               in temperature about the mean, T0) when the spread determines
               them, else says why and keeps the nine (``Calibration.
               temperature`` holds them; ``apply`` then needs temperatures).
               Full model, batch method only.
    max_iterations, tolerance: the batch fit's stopping rule (defaults
               200 and 1e-9, fit.h).
    keep_outliers: the batch fit sets aside readings beyond a robust level
               (spikes, passing disturbances; fit.h) unless this is True;
               ``Calibration.outliers`` lists them (indices into samples).

    Raises TooFewSamplesError, UnobservableError (``parameters`` names the
    undetermined ones), OutliersError (more than a quarter of the readings
    are outliers), NonFiniteError, BadReferenceError (batch),
    NoConvergenceError, NoFieldError (ekf without a field) and
    ValueError/TypeError for arrays of the wrong shape or kind.
    """
    raw = _arrays.samples(samples)
    if reference_vectors is not None:
        if field is not None or reference is not None or reference_log is not None or \
                model != "full" or method != "batch":
            raise ValueError("reference_vectors make the vector calibration, which takes none "
                             "of field, reference, reference_log, model or method='ekf'")
        return _fit_vector(raw, _arrays.samples(reference_vectors, "reference_vectors"), sigma,
                           keep_outliers)
    ref = _arrays.reference(reference, raw.shape[0])
    temps = _arrays.reference(temperature, raw.shape[0], "temperature")
    if temps is not None and (method != "batch" or model != "full"):
        raise ValueError("temperature terms are fitted by the full batch model only")
    kept_index = log_record = None
    if reference_log is not None:
        if ref is not None or field is not None:
            raise ValueError("reference_log gives |B| at every sample: not with reference= or "
                             "field=")
        raw, ref, kept_index, log_record = _from_log(raw, times, reference_log,
                                                     reference_offset, reference_max_gap)
        if temps is not None:
            temps = np.ascontiguousarray(temps[kept_index])
    elif times is not None:
        raise ValueError("times are the samples' for reference_log: give it")
    if method not in ("batch", "ekf"):
        raise ValueError(f"method is 'batch' or 'ekf', not {method!r}")
    options = _native.calibrate_options()
    options.method = _native.METHOD_EKF if method == "ekf" else _native.METHOD_BATCH
    if model not in _native.MODEL_NAMES:
        raise ValueError(f"model is one of {', '.join(_native.MODEL_NAMES)}, not {model!r}")
    if method == "ekf" and model not in ("full", "auto"):
        raise ValueError(f"method='ekf' fits the full model only, not model={model!r}")
    options.model = _native.MODEL_NAMES.index(model)
    field_model = None
    if isinstance(field, GeomagneticField):
        field_model = field.record()
        if field_sigma is None:
            field_sigma = field.sigma_nT
        field = field.total_nT
    if field_sigma is not None:
        field_sigma = _arrays.number(field_sigma, "field_sigma")
        if not 0.0 <= field_sigma < 1e9:
            raise ValueError(f"field_sigma must be a field 1-sigma in nT (>= 0), not "
                             f"{field_sigma!r}")
        if field is None:
            raise ValueError("field_sigma is the uncertainty of a constant field: give field=")
        options.field_sigma_nT = field_sigma
    if field is not None:
        field = _arrays.number(field, "field")
        if not 0.0 < field <= 1e9:
            raise ValueError(f"field must be a field magnitude in nT (> 0), not {field!r}")
        if ref is not None:
            raise ValueError("give field or reference, not both: a per-sample reference "
                             "replaces the constant field")
        options.field_nT = field
    sigma = _noise(sigma)
    options.noise_nT = sigma or 0.0
    if max_iterations is not None:
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or \
                not 0 < max_iterations < 2**32:
            raise ValueError(f"max_iterations must be a positive whole number, not "
                             f"{max_iterations!r}")
        options.max_iterations = max_iterations
    if tolerance is not None:
        options.tolerance = _arrays.number(tolerance, "tolerance")
    options.keep_outliers = _flag(keep_outliers)
    result = _native.calibrate_result()
    raw_address, ref_address = _arrays.address(raw), _arrays.address(ref)
    status = _native.lib.fluxcal_calibrate(ctypes.byref(options), raw.shape[0], raw_address,
                                           ref_address, _workspace(),
                                           _native.CALIBRATE_WORKSPACE_SIZE,
                                           ctypes.byref(result))
    if status == NoFieldError.status:
        raise NoFieldError(f"{_native.message(status)}: method='ekf' needs field= or "
                           "reference=", status)
    if status == UnobservableError.status:
        raise _unobservable(result, method)
    if status == OutliersError.status:
        share = 100.0 * result.outliers / result.samples
        raise OutliersError(f"{_native.message(status)}: {result.outliers} of {result.samples} "
                            f"({share:.0f} %) lie beyond that of the best fit, so no "
                            "calibration describes the recording as a whole (a disturbed site, "
                            "a second sensor's readings, a field that changed?); look at the "
                            "recording, or fit them all with keep_outliers=True", status,
                            outliers=result.outliers,
                            samples=result.samples)
    if status != 0:
        raise error(status)
    outliers = _NO_OUTLIERS
    if result.outliers:
        outliers = _listed(_native.lib.fluxcal_calibrate_outliers, result, result.outliers,
                           raw.shape[0], raw, ref)
        if kept_index is not None:  # the samples' order as given
            outliers = kept_index[outliers].astype(np.int64)
        outliers.flags.writeable = False
    block = np.frombuffer(result, dtype=np.float64, count=LIBRARY_BLOCK,
                          offset=_BLOCK_OFFSET).copy()
    thermal = None
    thermal_notes: List[str] = []
    limit = result.outlier_limit_nT
    figures = {"residual_rms_nT": result.residual_rms_nT, "sigma_nT": result.sigma_nT,
               "condition": result.condition if method == "batch" else None,
               "correlation_widening": result.correlation_widening}
    if temps is not None:
        fitted = _fit_thermal(raw, ref, temps, result, sigma, keep_outliers, kept_index)
        if isinstance(fitted, str):
            thermal_notes.append(fitted)
        else:
            block, thermal, outliers = fitted["block"], fitted["record"], fitted["outliers"]
            thermal_notes.extend(fitted["notes"])
            limit = fitted["limit"]
            figures = {"residual_rms_nT": fitted["residual"], "sigma_nT": fitted["sigma"],
                       "condition": None, "correlation_widening": None}
            result.warnings &= (_native.WARN_RELATIVE | _native.WARN_LOW_COVERAGE |
                                _native.WARN_REPEATED | _native.WARN_NOISE_ABOVE_SIGMA)
    notes = thermal_notes + _words(result, sigma)
    if log_record is not None and log_record["dropped"] > 0:
        notes.insert(0, f"{log_record['dropped']} of the {log_record['dropped'] + result.samples} "
                        "samples lie outside the reference log or inside its gaps longer than "
                        "reference_max_gap; they were not fitted")
    for note in notes:
        _warnings.warn(note, CalibrationWarning, stacklevel=2)
    stop = result.stop if 0 <= result.stop < len(_native.STOP_NAMES) else 0
    batch = method == "batch"
    return Calibration._from_library(
        block, method=method, reference=_REFERENCE_KINDS[result.reference],
        field_nT=result.field_nT,
        field_model=field_model if result.reference == _native.REFERENCE_CONSTANT else None,
        model=_native.MODEL_NAMES[result.model] if result.held else None,
        held=_names(result.held),
        reference_log=log_record,
        samples=raw.shape[0], raw_rms_nT=result.raw_rms_nT, coverage=result.coverage,
        iterations=result.iterations if batch else None,
        stop=_native.STOP_NAMES[stop] if batch else None, warnings=tuple(notes),
        outliers=outliers, outlier_limit_nT=limit if limit > 0 else None, temperature=thermal,
        **figures)


def _fit_thermal(raw, ref, temps, r: _native.CalibrateResult, sigma, keep_outliers, kept_index):
    """fluxcal_thermal_fit from the nine-parameter result r, as fluxcal-cli fit
    does it for a temp column: what replaces the nine's (block, record,
    outliers, notes, limit, residual, sigma), or the note saying why the nine
    stand."""
    options = _native.ThermalOptions()
    _native.lib.fluxcal_thermal_options_init(ctypes.byref(options),
                                             _native.THERMAL_OPTIONS_VERSION)
    options.field_nT = 0.0 if ref is not None else r.field_nT
    options.noise_nT = sigma or 0.0
    options.keep_outliers = int(keep_outliers)
    t = _native.ThermalResult()
    _native.lib.fluxcal_thermal_result_init(ctypes.byref(t), _native.THERMAL_RESULT_VERSION)
    status = _native.lib.fluxcal_thermal_fit(
        ctypes.byref(options), ctypes.byref(r.params), raw.shape[0], _arrays.address(raw),
        _arrays.address(ref), _arrays.address(temps), ctypes.byref(t))
    if status == UnobservableError.status:
        return (f"the temp column spans {t.t_max_C - t.t_min_C:.3g} K, too little to determine "
                "the temperature terms (their 1-sigma over it exceeds 1 % of the field, or "
                "under 1 K): the nine-parameter model was fitted")
    if status != 0:
        return (f"the temperature terms could not be fitted ({_native.message(status)}): the "
                "nine-parameter model was fitted")
    cov = np.ctypeslib.as_array(t.covariance).reshape(15, 15)
    sd = np.ctypeslib.as_array(t.stddev)
    to_deg = np.ones(15)
    to_deg[6:9] = 180.0 / math.pi  # the file's units: the angles in degrees, as calfile.c
    cov_deg = cov * to_deg[:, None] * to_deg[None, :]
    x = np.empty(9)
    _native.lib.fluxcal_params_to_vector(ctypes.byref(t.params.at_t0), x.ctypes.data)
    block = np.concatenate([x, cov[:9, :9].ravel(), sd[:9]])
    record = {"t0_C": t.params.t0_C, "range_C": [t.t_min_C, t.t_max_C],
              "bias_tempco_nT_per_K": list(t.params.bias_tempco_nT_per_K),
              "scale_tempco_per_K": list(t.params.scale_tempco_per_K),
              "stddev": {"bias_tempco_nT_per_K": sd[9:12].tolist(),
                         "scale_tempco_per_K": sd[12:15].tolist()},
              "covariance": cov_deg.tolist()}
    notes = []
    outliers = _NO_OUTLIERS
    if t.outliers:
        outliers = _listed(_native.lib.fluxcal_thermal_outliers, t, t.outliers, raw.shape[0],
                           raw, ref, temps)
        if kept_index is not None:
            outliers = kept_index[outliers].astype(np.int64)
        outliers.flags.writeable = False
        notes.append(f"{t.outliers} readings lie beyond the residual level of the temperature "
                     "model and were set aside (listed in the calibration file); "
                     "keep_outliers=True fits them too")
    return {"block": block, "record": record, "outliers": outliers, "notes": notes,
            "limit": t.outlier_limit_nT, "residual": t.residual_rms_nT, "sigma": t.sigma_nT}


def _noise(sigma) -> Optional[float]:
    """fit's sigma=, checked: None, or a noise level in nT."""
    if sigma is None:
        return None
    sigma = _arrays.number(sigma, "sigma")
    if not 0.0 < sigma < 1e9:
        raise ValueError(f"sigma must be a noise level in nT (> 0), not {sigma!r}")
    return sigma


def _flag(keep_outliers) -> int:
    if not isinstance(keep_outliers, bool):
        raise TypeError(f"keep_outliers must be True or False, not {keep_outliers!r}")
    return int(keep_outliers)


def _fit_vector(raw: np.ndarray, vectors: np.ndarray, sigma, keep_outliers) -> Calibration:
    """fluxcal_vector_fit, as fluxcal-cli fit does it for a file with ref_x,
    ref_y, ref_z columns."""
    if vectors.shape != raw.shape:
        raise ValueError(f"reference_vectors must have the samples' shape {raw.shape}; got "
                         f"{vectors.shape}")
    options = _native.vector_options()
    options.noise_nT = _noise(sigma) or 0.0
    options.keep_outliers = _flag(keep_outliers)
    result = _native.vector_result()
    status = _native.lib.fluxcal_vector_fit(ctypes.byref(options), raw.shape[0],
                                            _arrays.address(raw), _arrays.address(vectors),
                                            ctypes.byref(result))
    if status == UnobservableError.status and result.unobservable == _native.PARAM_ALL:
        raise UnobservableError("the reference vectors do not span space: they lie in a plane "
                                "or on a line, so the sensor's third direction is not seen",
                                status, parameters=calfile.PARAMETER_NAMES)
    if status == UnobservableError.status:
        names = _names(result.unobservable & _native.PARAM_ALL)
        raise UnobservableError(f"{_native.message(status)} ({', '.join(names)}"
                                f"{', the rotation' if result.unobservable >> 9 else ''}); "
                                "apply fields in more directions", status, parameters=names)
    if status != 0:
        raise error(status, "vector calibration")
    notes: List[str] = []
    outliers = _NO_OUTLIERS
    if result.outliers:
        outliers = _listed(_native.lib.fluxcal_vector_outliers, result, result.outliers,
                           raw.shape[0], raw, vectors)
        outliers.flags.writeable = False
        notes.append(f"{result.outliers} readings lie beyond the residual level and were set "
                     "aside (listed in the calibration file); keep_outliers=True fits them too")
    for note in notes:
        _warnings.warn(note, CalibrationWarning, stacklevel=3)
    cov = np.ctypeslib.as_array(result.covariance).reshape(12, 12)
    x = np.empty(9)
    _native.lib.fluxcal_params_to_vector(ctypes.byref(result.params), x.ctypes.data)
    block = np.concatenate([x, cov[:9, :9].ravel(), np.ctypeslib.as_array(result.stddev)[:9]])
    coverage = ctypes.c_double()
    _native.lib.fluxcal_coverage(ctypes.byref(result.params), raw.shape[0],
                                 _arrays.address(raw), ctypes.byref(coverage))
    rotation = np.ctypeslib.as_array(result.rotation).reshape(3, 3).copy()
    return Calibration._from_library(
        block, method="vector", reference="vector", field_nT=result.field_nT,
        samples=raw.shape[0], raw_rms_nT=result.raw_rms_nT,
        residual_rms_nT=result.residual_rms_nT, coverage=coverage.value,
        sigma_nT=result.sigma_nT, iterations=result.iterations, warnings=tuple(notes),
        outliers=outliers,
        outlier_limit_nT=result.outlier_limit_nT if result.outlier_limit_nT > 0 else None,
        correlation_widening=None, rotation=rotation,
        rotation_deg=np.degrees(np.ctypeslib.as_array(result.rotation_rad)),
        rotation_stddev_deg=np.degrees(np.ctypeslib.as_array(result.stddev)[9:]))


def _from_log(raw: np.ndarray, times, log, offset, max_gap):
    """The samples inside the log, |B| from it (fluxcal_reference_at), their
    indices among those given, and the calibration's record of the log."""
    n = raw.shape[0]
    t = _arrays.reference(times, n, "times") if times is not None else None
    if t is None:
        raise ValueError("reference_log interpolates to each sample's time: give times= "
                         "(seconds, one per sample)")
    try:
        log_t, log_nT = log
    except (TypeError, ValueError):
        raise TypeError("reference_log must be a pair (log_times_s, log_nT)") from None
    log_t = _arrays._real(log_t, "reference_log times")
    log_nT = _arrays._real(log_nT, "reference_log values")
    if log_t.ndim != 1 or log_t.shape != log_nT.shape:
        raise ValueError(f"reference_log must be two arrays of one shape (M,); got "
                         f"{log_t.shape} and {log_nT.shape}")
    offset = _arrays.number(offset, "reference_offset")
    max_gap = _arrays.number(max_gap, "reference_max_gap")
    kept_raw = np.empty_like(raw)
    kept_ref = np.empty(n)
    index = np.empty(n, dtype=np.uintp)
    kept = ctypes.c_size_t()
    status = _native.lib.fluxcal_reference_at(
        log_t.shape[0], log_t.ctypes.data, log_nT.ctypes.data, offset, max_gap, n, t.ctypes.data,
        raw.ctypes.data, kept_raw.ctypes.data, kept_ref.ctypes.data, index.ctypes.data,
        ctypes.byref(kept))
    if status != 0:
        raise error(status, "reference_log: M >= 2 entries, times strictly increasing, values > 0, "
                            "reference_max_gap > 0")
    k = kept.value
    record = {"entries": int(log_t.shape[0]), "offset_s": offset, "max_gap_s": max_gap,
              "dropped": n - k}
    return kept_raw[:k], kept_ref[:k], index[:k].astype(np.int64), record


_REFERENCE_KINDS = {_native.REFERENCE_CONSTANT: "constant",
                    _native.REFERENCE_PER_SAMPLE: "column",
                    _native.REFERENCE_RELATIVE: "relative"}


def _words(r: _native.CalibrateResult, sigma: Optional[float]) -> List[str]:
    """The library's warnings in this package's words (its arguments' names)."""
    notes: List[str] = []
    if not r.warnings:
        return notes
    if r.warnings & _native.WARN_REDUCED:
        text = (f"the {_native.MODEL_NAMES[r.model]} model was fitted: "
                f"{', '.join(_names(r.held))} held at nominal values (bias 0, scale 1, "
                "angle 0), not calibrated")
        if _native.MODEL_PLANAR_X <= r.model <= _native.MODEL_PLANAR_Z:
            text += ("; the in-plane terms take up what the held ones do in this plane, so it "
                     "corrects readings of the sensor turned about its "
                     f"{'xyz'[r.model - _native.MODEL_PLANAR_X]} axis, not in other attitudes")
        notes.append(text)
    if r.warnings & _native.WARN_RELATIVE:
        notes.append("no field and no reference: relative calibration (|B| taken as the "
                     "data's mean radius; the overall scale is not calibrated)")
    if r.warnings & _native.WARN_LOW_COVERAGE:
        notes.append(f"the readings cover only {100.0 * r.coverage:.0f} % of the sphere; "
                     "more attitudes would tighten the estimate")
    if r.warnings & _native.WARN_NOISE_ABOVE_SIGMA:
        notes.append(f"the residual RMS ({r.residual_rms_nT:.3g} nT) is well above sigma "
                     f"{sigma:.3g} nT: the noise, the field or the model is not what was "
                     "assumed")
    if r.warnings & _native.WARN_REFUSED:
        notes.append(f"the filter refused {r.refused} of {r.samples} samples (not finite, "
                     "out of the model or beyond its innovation gate)")
    if r.warnings & _native.WARN_INCONSISTENT:
        notes.append(f"the filter's innovations are {r.consistency:.3g} times the variance "
                     "its covariance predicts (1 is consistent): the noise is not white or "
                     "not as assumed; the 1-sigma values may not hold")
    if r.warnings & _native.WARN_REPEATED:
        notes.append(f"{r.repeated} readings repeat the one before them exactly (a stale "
                     "value logged again?); they are not counted as information")
    if r.warnings & _native.WARN_OUTLIERS:
        share = 100.0 * r.outliers / r.samples
        if r.method == _native.METHOD_BATCH:
            notes.append(f"{r.outliers} readings ({share:.2g} %) lie beyond the outlier level "
                         "and were set aside: spikes or disturbances? (listed in the "
                         "calibration file; keep_outliers=True fits them too)")
        else:
            notes.append(f"{r.outliers} readings ({share:.2g} %) lie beyond the filter's gate "
                         "under its estimate (listed in the calibration file)")
    if r.warnings & _native.WARN_CORRELATED:
        notes.append("the estimate moves with the stretch of the recording it is fitted on more "
                     "than white noise allows (residuals correlated in time, a drifting field "
                     "or sensor, or attitudes the model fits unevenly): the 1-sigma values "
                     f"were widened up to {r.correlation_widening:.3g}x for it")
    if r.warnings & _native.WARN_NO_HANDOVER:
        notes.append("the readings never surrounded a well-determined centre, so the paper's "
                     "filter did not take over: the estimate is the quadric stage's")
    return notes


def _listed(function, result, count: int, n: int, *arrays) -> np.ndarray:
    """The indices a library outlier lister gives (count of them, for n
    readings and the arrays it takes), read-only int64."""
    listed = np.empty(count, dtype=np.uintp)
    found = ctypes.c_size_t()
    status = function(ctypes.byref(result), n, *(_arrays.address(a) for a in arrays),
                      listed.ctypes.data, listed.size, ctypes.byref(found))
    if status != 0 or found.value != listed.size:
        raise error(status)
    return listed.astype(np.int64)


def _names(mask: int) -> Tuple[str, ...]:
    return tuple(name for i, name in enumerate(calfile.PARAMETER_NAMES) if mask & (1 << i))


def _unobservable(r: _native.CalibrateResult, method: str) -> UnobservableError:
    names = _names(r.unobservable)
    why = ": the filter's uncertainty stays above 1 % of the field" if method == "ekf" else ""
    determinable = _native.MODEL_NAMES[r.determinable_model] \
        if method == "batch" and r.determinable_model >= 0 else None
    reduced = f", or fit what they determine: model={determinable!r}" if determinable else ""
    return UnobservableError(f"{_native.message(UnobservableError.status)} ({', '.join(names)}"
                             f"{why}); the readings cover {100.0 * r.coverage:.0f} % of the "
                             f"sphere: turn the sensor through more attitudes{reduced}",
                             UnobservableError.status, parameters=names, coverage=r.coverage,
                             determinable=determinable)
