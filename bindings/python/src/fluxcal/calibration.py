# SPDX-License-Identifier: GPL-3.0-or-later
"""A calibration: libfluxcal's record (calibration.h) with Python's names
and units. Everything it says or writes comes from C: the correction of
every kind, the file and the exports (libfluxcal-file), the warnings' words."""
from __future__ import annotations

import ctypes
import json
import os
import warnings as _warnings
from typing import Dict, Optional, Tuple, Union

import numpy as np

from . import _arrays, _native
from .errors import CalibrationFileError, CalibrationWarning, check, error
from .model import (
    _TO_DEG,
    _TO_RAD,
    Affine,
    ArrayLike,
    Parameters,
    covariance_to_deg,
    covariance_to_rad,
    map_rows,
)

PathLike = Union[str, "os.PathLike[str]"]
REFERENCE_KINDS = _native.REFERENCE_NAMES


def _index(names: Tuple[str, ...], value: str, what: str) -> int:
    if value not in names:
        raise ValueError(f"{what} must be one of {', '.join(names)}, not {value!r}")
    return names.index(value)


def _text(raw: bytes) -> str:
    return raw.decode("utf-8", "replace")


def _out(values, shape=None, scale=None) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    if shape is not None:
        array = array.reshape(shape)
    if scale is not None:
        array = array * scale
    array.flags.writeable = False
    return array


def _quaternions(n: int, attitude) -> np.ndarray:
    q = _arrays._real(attitude, "attitude")
    if q.shape == (n, 3):
        rpy, q = q, np.empty((n, 4))
        check(_native.lib.fluxcal_quaternions_from_euler_deg(n, _arrays.address(rpy),
                                                             _arrays.address(q)),
              "attitude (roll, pitch, yaw in degrees: -180 to 180, -90 to 90, -360 to 360)")
    elif q.shape != (n, 4):
        raise ValueError(f"attitude must have shape ({n}, 4), qw qx qy qz, or ({n}, 3), roll "
                         f"pitch yaw in degrees; got shape {q.shape}")
    return q


class Calibration:
    """Calibration parameters as fluxcal finds them, with what a
    calibration file records about them.

    Angles are in degrees and ``covariance`` is 9x9 in the x order
    (bx by bz kx ky kz alpha beta gamma) in (nT^2, 1, deg^2), as in the
    file. ``kind`` is "sensor", "thermal" (temperature terms: ``apply``
    needs temperatures) or "vector" (a rotation to a reference frame).
    ``reference`` says where |B| came from: "constant" (``field_nT``),
    "column" (a per-sample reference; ``field_nT`` is its mean), "relative"
    (the data's mean radius: the overall scale is not calibrated) or
    "vector", or "attitude" (the attitude and the field's vector in NED: a
    vector calibration whose ``rotation`` is the sensor's mounting in the
    body frame). ``raw_rms_nT``, ``residual_rms_nT`` and ``coverage`` are None
    for an estimate not evaluated on readings (``Ekf.estimate``; see
    ``evaluate``). Made by ``fluxcal.fit``, ``load``, ``from_json`` or by
    hand with the keywords below (the file's names).
    """

    #: a gyro-aided fit's estimate of the gyro's bias ("rad_s", "stddev_rad_s"); the file
    #: does not keep it (a gyro's bias changes at each power-up)
    gyro_bias: Optional[dict] = None

    def __init__(self, bias_nT: ArrayLike = (0.0, 0.0, 0.0), scale: ArrayLike = (1.0, 1.0, 1.0),
                 nonorthogonality_deg: ArrayLike = (0.0, 0.0, 0.0), *,
                 stddev: Optional[Dict[str, ArrayLike]] = None,
                 covariance: Optional[ArrayLike] = None, method: str = "manual",
                 reference: str = "relative", field_nT: Optional[float] = None,
                 samples: int = 0, raw_rms_nT: Optional[float] = None,
                 residual_rms_nT: Optional[float] = None, coverage: Optional[float] = None,
                 sigma_nT: Optional[float] = None, input: Optional[str] = None,
                 warnings: Tuple[str, ...] = (), unit: str = "nT", unit_nT: float = 1.0):
        """A calibration of the nine parameters given by hand (for the other
        kinds, fit or load one); ``warnings`` become its notes."""
        r = _native.fresh(_native.CALIBRATION)
        r.params = Parameters(bias_nT, scale, nonorthogonality_deg)._c()
        r.method = _index(_native.METHOD_NAMES, method, "method")
        r.reference = _index(REFERENCE_KINDS[:3], reference, "reference")
        if reference == "constant" and not (field_nT is not None and field_nT > 0.0):
            raise ValueError("a constant reference needs field_nT > 0")
        if stddev is not None:
            for key, at in (("bias_nT", 0), ("scale", 3), ("nonorthogonality_deg", 6)):
                values = _arrays.triple(stddev[key], f"stddev[{key!r}]", finite=True)
                r.stddev[at:at + 3] = (values * _TO_RAD[at:at + 3]).tolist()
        if covariance is not None:
            cov = _arrays.shaped(covariance, (9, 9), "covariance", finite=True)
            r.covariance[:] = covariance_to_rad(cov).ravel().tolist()
        r.field_nT, r.samples = float(field_nT or 0.0), int(samples)
        r.sigma_nT = float(sigma_nT or 0.0)
        r.raw_rms_nT, r.residual_rms_nT = float(raw_rms_nT or 0.0), float(residual_rms_nT or 0.0)
        r.coverage = float(coverage or 0.0)
        r.notes = "\n".join(w.replace("\n", " ") for w in warnings).encode("utf-8")
        r.unit, r.unit_nT = str(unit).encode("utf-8"), float(unit_nT)
        check(_native.lib.fluxcal_calibration_check(ctypes.byref(r)), "calibration")
        self._record, self._outliers, self._parsed = r, _frozen_indices(()), None
        self._evaluated = None not in (raw_rms_nT, residual_rms_nT, coverage)
        self._stddev_known, self._covariance_known = stddev is not None, covariance is not None
        self.input = input

    @classmethod
    def _from_record(cls, record: _native.Calibration, outliers: np.ndarray,
                     evaluated: bool = True) -> "Calibration":
        """Over a record the library filled (taken as it is)."""
        self = cls.__new__(cls)
        self._record, self._outliers, self._evaluated = record, outliers, evaluated
        self._parsed = None
        self._stddev_known = self._covariance_known = True
        return self

    # The model -------------------------------------------------------------

    @property
    def kind(self) -> str:
        return _native.lib.fluxcal_kind_name(self._record.kind).decode("ascii")

    @property
    def parameters(self) -> Parameters:
        return Parameters._from_struct(self._record.params)

    bias_nT = property(lambda self: _out(self._record.params.bias_nT), doc="bx, by, bz (nT)")
    scale = property(lambda self: _out(self._record.params.scale), doc="kx, ky, kz")
    nonorthogonality_deg = property(
        lambda self: _out(self._record.params.nonorth_rad, scale=_TO_DEG[6:]),
        doc="alpha, beta, gamma (deg)")

    @property
    def stddev(self) -> Optional[Dict[str, np.ndarray]]:
        """1-sigma of each parameter, keyed like the parameters: bias_nT,
        scale, nonorthogonality_deg (deg)."""
        if not self._stddev_known:
            return None
        sd = _out(self._record.stddev, scale=_TO_DEG)
        return {"bias_nT": sd[0:3], "scale": sd[3:6], "nonorthogonality_deg": sd[6:9]}

    @property
    def covariance(self) -> Optional[np.ndarray]:
        """9x9, x order, (nT^2, 1, deg^2)."""
        if not self._covariance_known:
            return None
        return _out(covariance_to_deg(np.ctypeslib.as_array(self._record.covariance).reshape(9, 9)))

    def _vector(self, values, **how) -> Optional[np.ndarray]:
        return _out(values, **how) if self._record.kind == _native.KIND_VECTOR else None

    rotation = property(lambda self: self._vector(self._record.rotation, shape=(3, 3)),
                        doc="a vector calibration's R (3 x 3: the sensor's frame from the "
                            "reference's, u = R B_ref); apply then gives the field in the "
                            "reference frame. None for another kind")
    rotation_deg = property(lambda self: self._vector(self._record.rotation_rad,
                                                      scale=_TO_DEG[6:]), doc="roll, pitch, yaw")
    rotation_stddev_deg = property(lambda self: self._vector(self._record.rotation_stddev_rad,
                                                             scale=_TO_DEG[6:]))

    # The file's objects, as libfluxcal-file writes them --------------------

    def _document(self) -> Dict[str, object]:
        """The calibration file's text, parsed (the record does not change)."""
        if self._parsed is None:
            status, text = _native.text(_native.file_lib.fluxcal_calibration_write,
                                        ctypes.byref(self._record))
            check(status, "calibration")
            self._parsed = json.loads(text)
        return self._parsed

    temperature = property(lambda self: self._document().get("temperature"), doc="""Temperature
        terms as the file's "temperature" object (t0_C, range_C, bias_tempco_nT_per_K,
        scale_tempco_per_K, their stddev and the fifteen's covariance in degrees); the
        parameters are then those at t0_C. None for another kind.""")
    field_model = property(lambda self: self._document().get("field_model"),
                           doc="Where a model put the constant field: the file's \"field_model\"")
    reference_log = property(lambda self: self._document().get("reference_log"), doc="""The
        separate log the per-sample reference came from: the file's "reference_log" object
        (file, entries, offset_s, max_gap_s, dropped).""")
    attitude_log = property(lambda self: self._document().get("attitude_log"), doc="""The
        log the attitude came from: the file's "attitude_log" object (file, entries,
        offset_s, max_gap_s, dropped); None otherwise.""")
    against_log = property(lambda self: self._document().get("against_log"), doc="""The
        other sensor's recording its field came from (fit's against_times): the file's
        "against_log" object; None otherwise.""")
    consistency = property(lambda self: self._document().get("consistency"), doc="""Two
        magnetometers calibrated together (fit's against): the file's "consistency" object
        (angle_rms_deg, angle_max_deg, xy_angle_max_deg, xy_length_max_nT); None otherwise.""")
    accelerometer = property(lambda self: self._document().get("accelerometer"), doc="""The
        accelerometer's alignment: the file's "accelerometer" object (rotation, the sensor's
        frame from the accelerometer's, rotation_deg and its stddev, dip_deg and its stddev,
        readings); None without.""")
    lag = property(lambda self: self._document().get("lag"), doc="""An attitude-aided
        calibration's lag behind the attitude: the file's "lag" object (s, and for one
        estimated stddev_s and estimated); None without.""")
    model_selection = property(lambda self: tuple(self._document().get("model_selection", ())),
                               doc="""The models compared, the fitted first: the file's
        "model_selection", each one's ``model``, ``status`` ("accepted" or the refusal's status
        name), ``free_parameters``, ``residual_rms_nT`` and ``criterion`` (over the fitted
        one's), and for a refused one the ``held`` parameter the readings reject, the model
        that says so and what it puts it at.""")

    @property
    def halves(self) -> Optional[Dict[str, np.ndarray]]:
        """The second half of the recording's estimate less the first's
        (``difference``, x order, angles in degrees) and that over its
        1-sigma (``sigmas``); None when not judged."""
        found = self._document().get("halves")
        return None if found is None else {key: _out(found[key]) for key in ("difference",
                                                                              "sigmas")}

    # What it was fitted against and how well --------------------------------

    method = property(lambda self: _native.METHOD_NAMES[self._record.method])
    reference = property(lambda self: REFERENCE_KINDS[self._record.reference])
    samples = property(lambda self: self._record.samples)
    unit = property(lambda self: _text(self._record.unit))
    unit_nT = property(lambda self: self._record.unit_nT)
    fluxcal_version = property(lambda self: _text(self._record.fluxcal_version))
    @property
    def input(self) -> Optional[str]:
        """The name of the readings it came from (settable: the file records it)."""
        return _text(self._record.input) or None

    @input.setter
    def input(self, name: Optional[str]) -> None:
        self._record.input = (name or "").encode("utf-8")[:_native.NAME_MAX - 1]
        self._parsed = None
    outliers = property(lambda self: self._outliers,
                        doc="indices of the readings the fit set aside (read-only int64)")
    warning_flags = property(lambda self: self._record.warnings,
                             doc="the FLUXCAL_WARN_* flags (calibrate.h) behind warnings")

    @property
    def field_nT(self) -> Optional[float]:
        return self._record.field_nT or None

    def _figure(self, name: str) -> Optional[float]:
        return getattr(self._record, name) if self._evaluated else None

    raw_rms_nT = property(lambda self: self._figure("raw_rms_nT"))
    residual_rms_nT = property(lambda self: self._figure("residual_rms_nT"))
    coverage = property(lambda self: self._figure("coverage"))
    sigma_nT = property(lambda self: self._record.sigma_nT or None)
    condition = property(lambda self: self._record.condition or None)
    correlation_widening = property(lambda self: self._record.correlation_widening or None)
    outlier_limit_nT = property(lambda self: self._record.outlier_limit_nT or None)

    @property
    def iterations(self) -> Optional[int]:
        return self._record.iterations if self.method == "batch" else None

    @property
    def stop(self) -> Optional[str]:
        return _native.STOP_NAMES[self._record.stop] if self.method == "batch" else None

    @property
    def model(self) -> Optional[str]:
        """A reduced model's name, with ``held`` the parameters it held at
        their nominal values (not calibrated); None and () for the full one."""
        return _native.MODEL_NAMES[self._record.model] if self._record.held else None

    @property
    def held(self) -> Tuple[str, ...]:
        return tuple(n for i, n in enumerate(_native.PARAMETER_NAMES) if self._record.held >> i & 1)

    @property
    def screened(self) -> Dict[str, object]:
        """What was found before the fit: ``saturated`` readings (with the
        count per axis and the low and high values they stuck at, nT),
        ``temperature_outliers``, whether they were ``kept``, and the
        readings' ``radius_ratio`` to the field (0 when not judged)."""
        r = self._record
        return {"saturated": r.saturated, "saturated_axis": list(r.saturated_axis),
                "saturation_low_nT": list(r.saturation_low_nT),
                "saturation_high_nT": list(r.saturation_high_nT),
                "temperature_outliers": r.temperature_outliers, "kept": bool(r.screened_kept),
                "radius_ratio": r.radius_ratio}

    @property
    def warnings(self) -> Tuple[str, ...]:
        """Each warning in libfluxcal-file's words, as every front end shows it."""
        lib, r = _native.file_lib, ctypes.byref(self._record)
        return tuple(_native.text(lib.fluxcal_calibration_warning, r, i, None)[1]
                     for i in range(lib.fluxcal_calibration_warning_count(r)))

    # Using it ----------------------------------------------------------------

    def apply(self, samples: ArrayLike, out: Optional[np.ndarray] = None,
              temperature: Optional[ArrayLike] = None, *, strict: bool = False) -> np.ndarray:
        """The corrected field for raw readings (nT): an (N, 3) array, or one
        (3,) reading, by fluxcal_calibration_correct_n, the same doubles as
        ``fluxcal-cli apply``. A calibration with temperature terms needs the
        readings' temperatures in degC: one per reading, or one for all
        (MissingColumnError without); the others take none. A vector
        calibration gives the field in its reference frame. Readings outside
        the temperatures it was fitted over, or not of the size of those it
        was fitted on (another unit?), are a CalibrationWarning, or with
        ``strict`` a ValueError before anything is written."""
        array = _arrays._real(samples, "samples")
        rows = 1 if array.shape == (3,) else _arrays.samples(array).shape[0]
        temps = None if temperature is None else _arrays.temperatures(temperature, rows)
        if strict:  # before anything is written
            self._check_readings(array, rows, temps, strict)
        what = "samples" if temps is None else "samples and temperatures"
        needs = _native.lib.fluxcal_calibration_needs_temperature(ctypes.byref(self._record))
        if temps is None and needs:
            what = f"temperature terms (around {self._record.t0_C:g} degC): give temperature="
        elif temps is not None and not needs:
            what = "this calibration has no temperature terms: give no temperature"
        corrected = map_rows(lambda n, raw, dst: _native.lib.fluxcal_calibration_correct_n(
            ctypes.byref(self._record), n, raw, _arrays.address(temps), dst), array, out, what)
        if not strict:  # after the library refused what no sensor reads (-300 degC)
            self._check_readings(array, rows, temps, strict)
        return corrected

    def to_ned(self, corrected: ArrayLike, attitude: Optional[ArrayLike] = None, *,
               times: Optional[ArrayLike] = None,
               attitude_log: Optional[Tuple[ArrayLike, ArrayLike]] = None,
               attitude_offset: Optional[float] = None) -> np.ndarray:
        """An attitude-aided calibration's corrected field (``apply``'s, in the
        body frame, (N, 3)) in NED, turned by each reading's attitude as the
        fit took it (fluxcal_calibration_to_ned; ``fluxcal-cli apply --ned``):
        ``attitude`` per reading ((N, 4) quaternions or (N, 3) roll, pitch,
        yaw in degrees), with ``times`` (N,) at the readings' times less the
        calibration's lag; or from ``attitude_log`` (log_times_s, attitudes)
        with ``times``, its clock plus ``attitude_offset`` (default the
        calibration's) being theirs. Readings the attitude does not cover get
        NaN."""
        body = _arrays.samples(corrected, "corrected")
        n = body.shape[0]
        t = None if times is None else _arrays.reference(times, n, "times")
        if (attitude is None) == (attitude_log is None):
            raise ValueError("to_ned takes the attitude per reading or from a log: give one")
        if attitude is not None:
            track_t, track_q = t, _quaternions(n, attitude)
        else:
            try:
                log_t, log_q = attitude_log
            except (TypeError, ValueError):
                raise TypeError("attitude_log must be a pair (log_times_s, attitudes)") from None
            if t is None:
                raise ValueError("an attitude log is joined to the readings by their times: "
                                 "give times")
            log_t = _arrays._real(log_t, "attitude_log times")
            offset = attitude_offset if attitude_offset is not None else \
                (self.attitude_log or {}).get("offset_s", 0.0)
            # (the readings' times on the log's clock, as the fit took them)
            t = t - _arrays.number(offset, "attitude_offset")
            track_t, track_q = log_t, _quaternions(log_t.shape[0], log_q)
        out = np.empty_like(body)
        gap = (self.attitude_log or {}).get("max_gap_s", 1.0) if attitude_log is not None \
            else float("inf")
        check(_native.lib.fluxcal_calibration_to_ned(
            ctypes.byref(self._record), n, _arrays.address(body), _arrays.address(t),
            track_q.shape[0], _arrays.address(track_t), _arrays.address(track_q), gap,
            _arrays.address(out)), "to_ned (an attitude-aided calibration, unit attitudes)")
        return out

    def _check_readings(self, array: np.ndarray, rows: int, temps, strict: bool) -> None:
        seen, r = _native.fresh(_native.READINGS_CHECK), ctypes.byref(self._record)
        _native.lib.fluxcal_calibration_check_readings(r, rows, _arrays.address(array),
                                                       _arrays.address(temps), ctypes.byref(seen))
        lib = _native.file_lib
        words = [_native.text(lib.fluxcal_readings_warning, r, ctypes.byref(seen), i)[1]
                 for i in range(lib.fluxcal_readings_warning_count(r, ctypes.byref(seen)))]
        if strict and words:
            raise ValueError("; ".join(words) + " (strict)")
        for sentence in words:
            _warnings.warn(sentence, CalibrationWarning, stacklevel=3)

    def affine(self) -> Affine:
        """The correction as B = matrix @ (B2 - offset_nT), with the matrix's
        rotation and symmetric factors (docs/formats.md)."""
        return self.parameters.affine()

    def export(self, format: str, path: Optional[PathLike] = None, *,
               instance: Optional[int] = None, system_id: Optional[int] = None,
               name: Optional[str] = None, source: str = "a fluxcal calibration",
               overwrite: bool = False) -> str:
        """This calibration in another tool's parameters: ``format`` is
        "ardupilot", "px4", "matlab", "c-header" or "json", with the options
        and text of ``fluxcal-cli export`` (libfluxcal-file writes both;
        ``source`` names the calibration in the file's comment). What the
        export cannot carry is issued as CalibrationWarning. Returns the
        text, and writes it to ``path`` too when given (as ``save`` does)."""
        o = _native.fresh(_native.EXPORT_OPTIONS)
        _index(_native.EXPORT_FORMATS, format, "format")
        o.format = format.encode("ascii")
        o.instance = -1 if instance is None else _arrays.whole(instance, "instance")
        o.system_id = -1 if system_id is None else _arrays.whole(system_id, "system_id")
        o.name = None if name is None else str(name).encode("utf-8")
        o.source = str(source).encode("utf-8")
        lib, r = _native.file_lib, ctypes.byref(self._record)
        status, text = _native.text(lib.fluxcal_calibration_export, r, ctypes.byref(o))
        if status != 0:
            problem = _native.text(lib.fluxcal_export_options_problem, ctypes.byref(o))[1]
            raise error(status, f"export {format}", problem or None)
        for i in range(lib.fluxcal_export_warning_count(r, ctypes.byref(o))):
            _warnings.warn(_native.text(lib.fluxcal_export_warning, r, ctypes.byref(o), i)[1],
                           CalibrationWarning, stacklevel=2)
        if path is not None:
            _publish(path, text, overwrite)
        return text

    def evaluate(self, samples: ArrayLike, reference: Optional[ArrayLike] = None,
                 field: Optional[float] = None) -> "Calibration":
        """This calibration with its figures (modulus error RMS before and
        after, coverage, sample count; the reference mean when a reference is
        given) computed on these readings by fluxcal_calibration_evaluate,
        e.g. held-out data or what an Ekf took in. The field defaults to this
        calibration's."""
        raw = _arrays.samples(samples)
        ref = _arrays.reference(reference, raw.shape[0])
        if raw.shape[0] == 0:
            raise ValueError("samples is empty: nothing to evaluate on")
        if ref is None:
            field = self.field_nT if field is None else _arrays.number(field, "field")
            if field is None or not field > 0.0:
                raise ValueError("give the field (nT) or a reference array to evaluate on")
        record = _native.Calibration.from_buffer_copy(self._record)
        check(_native.lib.fluxcal_calibration_evaluate(ctypes.byref(record), raw.shape[0],
                                                       _arrays.address(raw),
                                                       _arrays.address(ref), field or 0.0),
              "samples")
        out = Calibration._from_record(record, self._outliers)
        out._stddev_known, out._covariance_known = self._stddev_known, self._covariance_known
        return out

    # The file ----------------------------------------------------------------

    def to_json(self) -> str:
        """The calibration file's text, written by libfluxcal-file."""
        missing = [name for name, known in (("stddev", self._stddev_known),
                                            ("covariance", self._covariance_known),
                                            ("the figures", self._evaluated)) if not known]
        if missing:
            raise ValueError(f"a calibration file needs {', '.join(missing)}; this calibration "
                             "has none (evaluate it on readings first: cal.evaluate(samples))")
        record = _native.Calibration.from_buffer_copy(self._record)
        listed = np.ascontiguousarray(self._outliers, dtype=np.uintp)
        record.outliers, record.outliers_count = listed.ctypes.data, listed.size
        status, text = _native.text(_native.file_lib.fluxcal_calibration_write,
                                    ctypes.byref(record))
        check(status, "calibration file")
        return text

    def save(self, path: PathLike, *, overwrite: bool = False) -> None:
        """Write the calibration file. An existing file is kept unless
        ``overwrite``; the file appears complete or not at all
        (fluxcal_file_publish: written beside the target, flushed, renamed)."""
        _publish(path, self.to_json(), overwrite)

    @classmethod
    def from_json(cls, data: Union[str, bytes], path: str = "<string>") -> "Calibration":
        """Read a calibration file's text; CalibrationFileError (a
        ValueError) says what is wrong, in libfluxcal-file's words."""
        if isinstance(data, str):
            data = data.encode("utf-8")
        record, buffer = _native.fresh(_native.CALIBRATION), ctypes.create_string_buffer(1024)
        status = _native.file_lib.fluxcal_calibration_read(data, len(data), ctypes.byref(record),
                                                           buffer, len(buffer))
        if status != 0:
            raise CalibrationFileError(f"{path}: {_text(buffer.value)}", status, path=path)
        return cls._from_record(record, _read_outliers(data, record.outliers_count))

    @classmethod
    def load(cls, path: PathLike) -> "Calibration":
        """Read a calibration file written by fluxcal-cli or by ``save``
        (fluxcal_calibration_load); CalibrationFileError names the file."""
        name = os.fspath(path)
        record, buffer = _native.fresh(_native.CALIBRATION), ctypes.create_string_buffer(1024)
        status = _native.file_lib.fluxcal_calibration_load(os.fsencode(name), ctypes.byref(record),
                                                           buffer, len(buffer))
        if status != 0:
            raise CalibrationFileError(_text(buffer.value), status, path=name)
        outliers = np.empty(0, dtype=np.int64)
        if record.outliers_count:
            with open(name, "rb") as f:
                outliers = _read_outliers(f.read(), record.outliers_count)
        return cls._from_record(record, outliers)

    def __repr__(self) -> str:
        def show(v, digits):
            return "(" + ", ".join(f"{x:.{digits}g}" for x in v) + ")"
        rms = ("" if self.residual_rms_nT is None
               else f", residual_rms_nT={self.residual_rms_nT:.4g}")
        return (f"Calibration(method={self.method!r}, reference={self.reference!r}, "
                f"bias_nT={show(self.bias_nT, 6)}, scale={show(self.scale, 7)}, "
                f"nonorthogonality_deg={show(self.nonorthogonality_deg, 5)}{rms})")


def _frozen_indices(values) -> np.ndarray:
    array = np.array(values, dtype=np.int64).reshape(-1)
    array.flags.writeable = False
    return array


def _read_outliers(data: bytes, count: int) -> np.ndarray:
    listed, found = np.empty(count, dtype=np.uintp), ctypes.c_size_t()
    check(_native.file_lib.fluxcal_calibration_read_outliers(data, len(data), listed.ctypes.data,
                                                             count, ctypes.byref(found)))
    return _frozen_indices(listed[:min(count, found.value)])


def _publish(path: PathLike, text: str, overwrite: bool) -> None:
    data, buffer = text.encode("utf-8"), ctypes.create_string_buffer(1024)
    status = _native.file_lib.fluxcal_file_publish(os.fsencode(os.fspath(path)), data, len(data),
                                                   int(bool(overwrite)), None, buffer,
                                                   len(buffer))
    if status != 0:
        hint = " (pass overwrite=True to replace it)" if status == -20 else ""
        raise error(status, message=_text(buffer.value) + hint)
