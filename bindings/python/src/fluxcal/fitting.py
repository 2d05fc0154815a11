# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.fit: a calibration from arrays, by one call of libfluxcal's
fluxcal_calibrate, the pipeline ``fluxcal-cli fit`` runs too (same readings,
same doubles, same warnings and refusals in the same words)."""
from __future__ import annotations

import ctypes
import threading
import warnings as _warnings
from typing import Optional, Tuple, Union

import numpy as np

from . import _arrays, _native
from .calibration import Calibration, _frozen_indices, _index, _quaternions
from .errors import CalibrationWarning, OutliersError, UnobservableError, error
from .geomag import GeomagneticField
from .model import ArrayLike

_NO_OUTLIERS = _frozen_indices(())
# Each thread's workspace and outlier list, kept between fits and grown
# when a call needs more (the library zeroes what it uses).
_kept = threading.local()


def _buffer(name: str, size: int, dtype) -> Tuple[np.ndarray, int]:
    """The buffer and its address (which costs a microsecond to ask numpy for)."""
    kept = getattr(_kept, name, None)
    if kept is None or kept[0].size < size:
        buffer = np.empty(max(size, 1), dtype=dtype)
        kept = buffer, buffer.ctypes.data
        setattr(_kept, name, kept)
    return kept


def fit(samples: ArrayLike, field: Union[None, float, GeomagneticField] = None,
        reference: Optional[ArrayLike] = None, method: str = "batch",
        sigma: Optional[float] = None, *, field_sigma: Optional[float] = None,
        times: Optional[ArrayLike] = None,
        reference_log: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        reference_offset: float = 0.0, reference_max_gap: float = 5.0, model: str = "full",
        reference_vectors: Optional[ArrayLike] = None, temperature: Optional[ArrayLike] = None,
        max_iterations: Optional[int] = None, tolerance: Optional[float] = None,
        keep_outliers: bool = False, input: Optional[str] = None,
        reference_log_name: Optional[str] = None, unit: Optional[str] = None,
        attitude: Optional[ArrayLike] = None, field_ned: Optional[ArrayLike] = None,
        lag: Optional[float] = None, estimate_lag: bool = False,
        max_lag: Optional[float] = None, accel: Optional[ArrayLike] = None,
        against: Optional[Tuple[Calibration, ArrayLike]] = None,
        gyro: Optional[ArrayLike] = None,
        attitude_log: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        attitude_offset: float = 0.0, attitude_max_gap: float = 1.0,
        attitude_log_name: Optional[str] = None, against_times: Optional[ArrayLike] = None,
        against_offset: float = 0.0, against_max_gap: float = 1.0,
        against_name: Optional[str] = None) -> Calibration:
    """Estimate the nine parameters from raw readings taken in many attitudes.

    samples:   (N, 3) raw readings in nT, N >= 10.
    field:     the constant |B| in nT, or a model's: ``fluxcal.igrf(lat, lon,
               alt_km, date)`` (the calibration records the model, place and
               date, and its ``sigma_nT`` goes into the scale factors'
               uncertainty).
    field_sigma: how far the constant field may lie from |B| at the site,
               1-sigma in nT (default 0 for a number, the model's for a model).
    reference: (N,) scalar magnitudes (e.g. an optical-pump magnetometer).
    With neither, the fit is relative: |B| is taken as the data's mean
    radius, the overall scale is not calibrated, and the result says so.
    method:    "batch" (maximum likelihood; the Cramer-Rao bound) or "ekf"
               (the online filter, one pass in sample order; needs a field).
    sigma:     the sensor's noise 1-sigma in nT, fixed; default estimated.
    reference_log: a scalar magnetometer's log on its own clock, a pair
               (log_times_s, log_nT): |B| at each sample's ``times`` (N,)
               interpolated from it, the log's clock plus ``reference_offset``
               being theirs; samples outside it or between entries more than
               ``reference_max_gap`` s apart are left out (counted in
               ``Calibration.reference_log["dropped"]``).
    model:     "full", "diagonal", "offsets", "planar-x", "planar-y",
               "planar-z" or "auto" (the richest the attitudes determine).
    reference_vectors: (N, 3) the field in a reference frame: the vector
               calibration, with the rotation to the sensor's frame.
    temperature: (N,) each sample's temperature in degC: temperature terms
               when the spread determines them (the full batch model fits
               them; the others warn that it did not).
    max_iterations, tolerance: the batch fit's stopping rule.
    keep_outliers: set no reading aside (by default spikes and passing
               disturbances are, and ``Calibration.outliers`` lists them).
    input, reference_log_name: the names of the readings and of the log,
               which the calibration (and its file) records.
    attitude:  the vehicle's attitude per reading, body to NED: (N, 4) unit
               quaternions qw qx qy qz, or (N, 3) roll, pitch, yaw in degrees
               (aerospace Z-Y-X). With the field's vector in NED, ``field_ned``
               ((3,) or (N, 3), nT) or ``field=fluxcal.igrf(...)``'s, it makes the
               attitude-aided vector calibration: ``rotation`` is then the
               sensor's mounting in the body frame, ``apply`` gives the field in
               the body frame, and ``field_sigma`` is each NED component's
               1-sigma (the field's direction is estimated with the fit).
    lag, estimate_lag, max_lag: the readings' lag behind the attitude, s
               (the reading at t saw the attitude at t - lag, interpolated
               from the attitudes at ``times``): one known, or with
               ``estimate_lag`` estimated within ``max_lag`` of it (default
               2 s), its 1-sigma in the covariance; ``Calibration.lag``.
    accel:     (N, 3) an accelerometer beside the sensor (any unit): its
               rotation to the sensor and the field's dip from the readings
               at rest (``Calibration.accelerometer``); UnobservableError
               when gravity was seen in too few directions.
    against:   (calibration, raw) of another magnetometer beside this one, its
               raw (N, 3) readings taken with these: its corrected field is the
               reference, so this sensor is calibrated into its frame, and
               ``Calibration.consistency`` says how well the two agree. With
               ``against_times`` (M,) its raw readings (M, 3) are a recording
               of their own on its clock: joined to the samples' ``times``
               (cubic between them), its clock plus ``against_offset`` being
               theirs; samples outside it or between readings more than
               ``against_max_gap`` s apart are left out
               (``Calibration.against_log``).
    attitude_log: the vehicle's attitude from a log of its own, a pair
               (log_times_s, attitudes (M, 4) or (M, 3) as ``attitude``'s): the
               attitude at each sample's ``times`` interpolated from it, the log's
               clock plus ``attitude_offset`` being theirs; samples outside it or
               between entries more than ``attitude_max_gap`` s apart are left out
               (``Calibration.attitude_log["dropped"]``).
    gyro:      (N, 3) a gyro's rates beside the readings (rad/s, its frame), with
               ``times``: gyro-aided calibration, no field model or attitude
               needed (the field's size, when given, sets the scale); the
               calibration is into the gyro's frame, and ``gyro_bias`` holds
               the gyro's bias and its 1-sigma (rad/s).
    unit:      the unit the readings were read in, for the record (the arrays
               are nT whatever it is). Readings more than 3 times larger or
               smaller than the field are refused (UnitMismatchError names
               the unit that would explain it) unless it is given.

    Saturated readings (an axis stuck at its extreme) and readings whose
    temperature lies far from their neighbours' are set aside before the
    fit, counted in the calibration and warned about.

    Warnings come as CalibrationWarning (and in ``Calibration.warnings``).
    Raises TooFewSamplesError, UnobservableError (``parameters`` names the
    undetermined ones, ``determinable`` the model that would be), OutliersError,
    NonFiniteError, BadReferenceError, NoConvergenceError, NoFieldError, and
    ValueError or TypeError for arguments of the wrong shape or kind; a
    refusal's message is libfluxcal-file's.
    """
    raw = _arrays.samples(samples)
    n = raw.shape[0]
    o = _native.fresh(_native.CALIBRATE_OPTIONS)
    o.method = _index(("batch", "ekf"), method, "method")
    o.model = _index(_native.MODEL_NAMES, model, "model")
    arrays = [raw, _arrays.reference(reference, n)]
    vectors = None if reference_vectors is None else \
        _arrays.samples(reference_vectors, "reference_vectors")
    if vectors is not None and vectors.shape != raw.shape:
        raise ValueError(f"reference_vectors must have the samples' shape {raw.shape}; got "
                         f"{vectors.shape}")
    temps = _arrays.reference(temperature, n, "temperature")
    acc = None if accel is None else _arrays.samples(accel, "accel")
    if acc is not None and acc.shape != raw.shape:
        raise ValueError(f"accel must have the samples' shape {raw.shape}; got {acc.shape}")
    o.accel = _arrays.address(acc)
    arrays.append(acc)
    rates = None if gyro is None else _arrays.samples(gyro, "gyro")
    if rates is not None and rates.shape != raw.shape:
        raise ValueError(f"gyro must have the samples' shape {raw.shape}; got {rates.shape}")
    o.gyro_rad_s = _arrays.address(rates)
    arrays.append(rates)
    if against is not None:
        try:
            other, other_raw = against
        except (TypeError, ValueError):
            raise TypeError("against must be a pair (calibration, raw)") from None
        if not isinstance(other, Calibration):
            raise TypeError("against's first is the other sensor's Calibration")
        other_raw = _arrays.samples(other_raw, "against raw")
        o.against = ctypes.cast(ctypes.byref(other._record), ctypes.c_void_p)
        if against_times is None:
            if other_raw.shape != raw.shape:
                raise ValueError(f"against's raw must have the samples' shape {raw.shape}; "
                                 f"got {other_raw.shape}")
            o.against_raw_nT = _arrays.address(other_raw)
        else:
            other_t = _arrays.reference(against_times, other_raw.shape[0], "against_times")
            o.against_log_count = other_raw.shape[0]
            o.against_log_t_s, o.against_log_raw_nT = other_t.ctypes.data, other_raw.ctypes.data
            o.against_log_offset_s = _arrays.number(against_offset, "against_offset")
            o.against_log_max_gap_s = _arrays.number(against_max_gap, "against_max_gap")
            arrays.append(other_t)
        arrays.append(other_raw)
    arrays += [vectors, temps] + _set_attitude(o, n, attitude, field_ned)
    o.reference_vectors_nT, o.temperature_C = _arrays.address(vectors), _arrays.address(temps)
    _set_field(o, field, field_sigma)
    arrays += _set_log(o, n, times, reference_log, reference_offset, reference_max_gap)
    arrays += _set_attitude_log(o, attitude_log, attitude_offset, attitude_max_gap)
    _set_stopping(o, sigma, max_iterations, tolerance, keep_outliers)
    if not isinstance(estimate_lag, bool):
        raise TypeError(f"estimate_lag must be True or False, not {estimate_lag!r}")
    o.estimate_lag = int(estimate_lag)
    if lag is not None:
        o.lag_s = _arrays.number(lag, "lag")
    if max_lag is not None:
        o.max_lag_s = _arrays.number(max_lag, "max_lag")
    names = [None if v is None else str(v).encode("utf-8")
             for v in (input, reference_log_name, unit, attitude_log_name, against_name)]
    (o.input_name, o.reference_log_name, o.unit_name, o.attitude_log_name,
     o.against_log_name) = names
    outliers, o.outlier_indices = _buffer("outliers", n, np.uintp)
    o.outlier_capacity = n
    # (with room to set readings aside before the fit: calibrate.h)
    size = _native.lib.fluxcal_calibrate_workspace_size_for(ctypes.byref(o), n)
    workspace_address = _buffer("workspace", -(-size // 8), np.float64)[1]
    result = _native.fresh(_native.CALIBRATE_RESULT)
    status = _native.lib.fluxcal_calibrate(ctypes.byref(o), n, arrays[0].ctypes.data,
                                           _arrays.address(arrays[1]), workspace_address,
                                           size, ctypes.byref(result))
    if status != 0:
        raise _refusal(o, arrays[1] is not None, result, status)
    record = result.calibration
    record.outliers = None  # the list is this thread's buffer: the Calibration keeps a copy
    listed = _NO_OUTLIERS if record.outliers_count == 0 else \
        _frozen_indices(outliers[:record.outliers_count])
    cal = Calibration._from_record(record, listed)
    if gyro is not None:
        cal.gyro_bias = {"rad_s": tuple(result.gyro_bias_rad_s),
                         "stddev_rad_s": tuple(result.gyro_bias_stddev_rad_s)}
    if record.warnings or record.notes:
        for note in cal.warnings:
            _warnings.warn(note, CalibrationWarning, stacklevel=2)
    return cal


def _set_attitude(o, n: int, attitude, field_ned) -> list:
    """The attitude's arrays into the options (kept alive by the caller)."""
    kept = []
    if attitude is not None:
        kept.append(_quaternions(n, attitude))
        o.attitude_q = _arrays.address(kept[0])
    if field_ned is not None:
        ned = _arrays._real(field_ned, "field_ned")
        if ned.shape == (3,):
            o.field_ned_nT[:] = ned.tolist()
        elif ned.shape == (n, 3):
            o.field_ned_per_reading_nT = _arrays.address(ned)
            kept.append(ned)
        else:
            raise ValueError(f"field_ned must have shape (3,) or ({n}, 3); got {ned.shape}")
    return kept


def _set_field(o, field, field_sigma) -> None:
    if isinstance(field, GeomagneticField):
        o.field_model = field._model()
        if field_sigma is None:
            field_sigma = field.sigma_nT
    elif field is not None:
        o.field_nT = _arrays.number(field, "field")
        if not 0.0 < o.field_nT <= 1e9:
            raise ValueError(f"field must be a field magnitude in nT (> 0), not {field!r}")
    if field_sigma is not None:
        o.field_sigma_nT = _arrays.number(field_sigma, "field_sigma")
        if not 0.0 <= o.field_sigma_nT < 1e9:
            raise ValueError(f"field_sigma must be a field 1-sigma in nT (>= 0), not "
                             f"{field_sigma!r}")


def _set_log(o, n: int, times, log, offset, max_gap) -> list:
    """The log's arrays into the options (kept alive by the caller)."""
    t = None if times is None else _arrays.reference(times, n, "times")
    o.times_s = _arrays.address(t)
    if log is None:
        return [t]
    try:
        log_t, log_nT = log
    except (TypeError, ValueError):
        raise TypeError("reference_log must be a pair (log_times_s, log_nT)") from None
    log_t = _arrays._real(log_t, "reference_log times")
    log_nT = _arrays._real(log_nT, "reference_log values")
    if log_t.ndim != 1 or log_t.shape != log_nT.shape:
        raise ValueError(f"reference_log must be two arrays of one shape (M,); got "
                         f"{log_t.shape} and {log_nT.shape}")
    o.log_count = log_t.shape[0]
    o.log_t_s, o.log_nT = log_t.ctypes.data, log_nT.ctypes.data
    o.log_offset_s = _arrays.number(offset, "reference_offset")
    o.log_max_gap_s = _arrays.number(max_gap, "reference_max_gap")
    return [t, log_t, log_nT]


def _set_attitude_log(o, log, offset, max_gap) -> list:
    """An attitude log's arrays into the options (kept alive by the caller)."""
    if log is None:
        return []
    try:
        log_t, log_q = log
    except (TypeError, ValueError):
        raise TypeError("attitude_log must be a pair (log_times_s, attitudes)") from None
    log_t = _arrays._real(log_t, "attitude_log times")
    if log_t.ndim != 1:
        raise ValueError(f"attitude_log's times must be one array (M,); got {log_t.shape}")
    log_q = _quaternions(log_t.shape[0], log_q)
    o.attitude_log_count = log_t.shape[0]
    o.attitude_log_t_s, o.attitude_log_q = log_t.ctypes.data, log_q.ctypes.data
    o.attitude_log_offset_s = _arrays.number(offset, "attitude_offset")
    o.attitude_log_max_gap_s = _arrays.number(max_gap, "attitude_max_gap")
    return [log_t, log_q]


def _set_stopping(o, sigma, max_iterations, tolerance, keep_outliers) -> None:
    if sigma is not None:
        o.noise_nT = _arrays.number(sigma, "sigma")
        if not 0.0 < o.noise_nT < 1e9:
            raise ValueError(f"sigma must be a noise level in nT (> 0), not {sigma!r}")
    if max_iterations is not None:
        o.max_iterations = _arrays.whole(max_iterations, "max_iterations", 1, 2**32 - 1)
    if tolerance is not None:
        o.tolerance = _arrays.number(tolerance, "tolerance")
    if not isinstance(keep_outliers, bool):
        raise TypeError(f"keep_outliers must be True or False, not {keep_outliers!r}")
    o.keep_outliers = int(keep_outliers)


def _refusal(o, with_reference: bool, r: _native.CalibrateResult, status: int) -> Exception:
    """The exception for a refusal, in libfluxcal-file's words (the options'
    problem, else what the result says of it)."""
    lib = _native.file_lib
    words = _native.text(lib.fluxcal_calibrate_options_words, ctypes.byref(o), with_reference)[1] \
        or _native.text(lib.fluxcal_calibrate_refusal, ctypes.byref(r), status)[1]
    if status == UnobservableError.status:
        names = tuple(p for i, p in enumerate(_native.PARAMETER_NAMES) if r.unobservable >> i & 1)
        determinable = _native.MODEL_NAMES[r.determinable_model] \
            if r.method == _native.METHOD_BATCH and r.determinable_model >= 0 else None
        return UnobservableError(words, status, parameters=names, coverage=r.coverage,
                                 determinable=determinable)
    if status == OutliersError.status:
        return OutliersError(words, status, outliers=r.outliers, samples=r.samples)
    return error(status, message=words)
