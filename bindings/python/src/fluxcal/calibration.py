# SPDX-License-Identifier: GPL-3.0-or-later
"""A calibration: the parameters with their uncertainty and how they were
found, applied to readings, saved and loaded in fluxcal-cli's file format."""
from __future__ import annotations

import ctypes
import errno
import math
import os
import tempfile
from pathlib import Path
from typing import Dict, Optional, Tuple, Union

import numpy as np

from . import _arrays, _native, calfile, exports
from .errors import CalibrationFileError, check, error
from .model import Affine, ArrayLike, Parameters, _frozen, block_to_deg

PathLike = Union[str, "os.PathLike[str]"]
REFERENCE_KINDS = ("constant", "column", "relative", "vector")


class Calibration:
    """Calibration parameters as fluxcal finds them, with what a
    calibration file records about them.

    Angles are in degrees and ``covariance`` is 9x9 in the x order
    (bx by bz kx ky kz alpha beta gamma) in (nT^2, 1, deg^2), as in the
    file. ``reference`` says where |B| came from: "constant" (``field_nT``
    given), "column" (a per-sample scalar reference; ``field_nT`` is its
    mean) or "relative" (the data's mean radius: the overall scale is not
    calibrated). ``raw_rms_nT``, ``residual_rms_nT`` and ``coverage`` are
    None for an estimate that has not been evaluated on readings
    (``Ekf.estimate``; see ``evaluate``).
    """

    def __init__(self, bias_nT: ArrayLike = (0.0, 0.0, 0.0), scale: ArrayLike = (1.0, 1.0, 1.0),
                 nonorthogonality_deg: ArrayLike = (0.0, 0.0, 0.0), *,
                 stddev: Optional[Dict[str, ArrayLike]] = None,
                 covariance: Optional[ArrayLike] = None, method: str = "manual",
                 reference: str = "relative", field_nT: Optional[float] = None,
                 field_model: Optional[Dict[str, object]] = None,
                 reference_log: Optional[Dict[str, object]] = None, samples: int = 0,
                 model: Optional[str] = None, held: Tuple[str, ...] = (),
                 rotation: Optional[ArrayLike] = None, rotation_deg: Optional[ArrayLike] = None,
                 rotation_stddev_deg: Optional[ArrayLike] = None,
                 temperature: Optional[Dict[str, object]] = None,
                 raw_rms_nT: Optional[float] = None,
                 residual_rms_nT: Optional[float] = None, coverage: Optional[float] = None,
                 sigma_nT: Optional[float] = None, iterations: Optional[int] = None,
                 stop: Optional[str] = None, condition: Optional[float] = None,
                 input: Optional[str] = None, warnings: Tuple[str, ...] = (),
                 fluxcal_version: Optional[str] = None, outliers: ArrayLike = (),
                 outlier_limit_nT: Optional[float] = None,
                 correlation_widening: Optional[float] = None, unit: str = "nT",
                 unit_nT: float = 1.0):
        self._parameters = Parameters(bias_nT, scale, nonorthogonality_deg)
        if reference not in REFERENCE_KINDS:
            raise ValueError(f"reference must be one of {', '.join(REFERENCE_KINDS)}, not "
                             f"{reference!r}")
        if reference == "constant" and not (field_nT is not None and field_nT > 0.0):
            raise ValueError("a constant reference needs field_nT > 0")
        self._stddev = None if stddev is None else {
            key: _frozen(_arrays.triple(stddev[key], f"stddev[{key!r}]"))
            for key in ("bias_nT", "scale", "nonorthogonality_deg")}
        if covariance is None:
            self._covariance = None
        else:
            cov = _arrays._real(covariance, "covariance")
            if cov.shape != (9, 9):
                raise ValueError(f"covariance must be 9x9; got shape {cov.shape}")
            self._covariance = _frozen(cov)
        if field_model is not None and (reference != "constant" or not isinstance(field_model,
                                                                                   dict)):
            raise ValueError("field_model (where a model put the constant field) is a dict, "
                             "with a constant reference")
        if (rotation is None) != (reference != "vector"):
            raise ValueError("a vector reference comes with its rotation, and only it")
        if reference_log is not None and (reference != "column" or not isinstance(reference_log,
                                                                                  dict)):
            raise ValueError("reference_log (the log the per-sample reference came from) is a "
                             "dict, with a column reference")
        self._set_fields(method=method, reference=reference, field_nT=field_nT,
                         field_model=field_model, reference_log=reference_log, samples=samples,
                         model=model, held=held, rotation=rotation, rotation_deg=rotation_deg,
                         rotation_stddev_deg=rotation_stddev_deg, temperature=temperature,
                         raw_rms_nT=raw_rms_nT, residual_rms_nT=residual_rms_nT,
                         coverage=coverage, sigma_nT=sigma_nT, iterations=iterations, stop=stop,
                         condition=condition, input=input, warnings=warnings,
                         fluxcal_version=fluxcal_version, outliers=outliers,
                         outlier_limit_nT=outlier_limit_nT,
                         correlation_widening=correlation_widening, unit=unit, unit_nT=unit_nT)

    def _set_fields(self, method: str, reference: str, field_nT: Optional[float] = None,
                    field_model: Optional[Dict[str, object]] = None,
                    reference_log: Optional[Dict[str, object]] = None, samples: int = 0,
                    model: Optional[str] = None, held: Tuple[str, ...] = (),
                    rotation: Optional[ArrayLike] = None,
                    rotation_deg: Optional[ArrayLike] = None,
                    rotation_stddev_deg: Optional[ArrayLike] = None,
                    temperature: Optional[Dict[str, object]] = None,
                    raw_rms_nT: Optional[float] = None,
                    residual_rms_nT: Optional[float] = None, coverage: Optional[float] = None,
                    sigma_nT: Optional[float] = None, iterations: Optional[int] = None,
                    stop: Optional[str] = None, condition: Optional[float] = None,
                    input: Optional[str] = None, warnings: Tuple[str, ...] = (),
                    fluxcal_version: Optional[str] = None, outliers: ArrayLike = (),
                    outlier_limit_nT: Optional[float] = None,
                    correlation_widening: Optional[float] = None, unit: str = "nT",
                    unit_nT: float = 1.0) -> None:
        self.method = method
        self.reference = reference
        self.field_nT = None if field_nT is None else float(field_nT)
        #: where a model put the constant field (fit(field=fluxcal.igrf(...))):
        #: the calibration file's "field_model" object; None when no model did
        self.field_model = None if field_model is None else dict(field_model)
        #: the separate log the per-sample reference came from (fit(reference_log=...),
        #: fluxcal-cli fit --reference): the file's "reference_log" object; None otherwise
        self.reference_log = None if reference_log is None else dict(reference_log)
        #: a reduced model's name (fit(model=...)) and the parameters it held at
        #: their nominal values, not calibrated; None and () for the full model
        self.model = model
        self.held = tuple(held)
        #: a vector calibration's rotation R (3 x 3: the sensor's frame from the
        #: reference's, u = R B_ref), its roll, pitch, yaw and their 1-sigma in
        #: degrees; apply then gives the field in the reference frame. None otherwise
        self.rotation = None if rotation is None else _frozen(np.array(rotation, dtype=float))
        self.rotation_deg = None if rotation_deg is None else _frozen(
            np.array(rotation_deg, dtype=float))
        self.rotation_stddev_deg = None if rotation_stddev_deg is None else _frozen(
            np.array(rotation_stddev_deg, dtype=float))
        #: temperature terms (fit(temperature=...)): the file's "temperature"
        #: object (t0_C, range_C, bias_tempco_nT_per_K, scale_tempco_per_K and
        #: their stddev); the parameters are then those at t0_C. None otherwise
        self.temperature = None if temperature is None else dict(temperature)
        self.samples = int(samples)
        self.raw_rms_nT = raw_rms_nT
        self.residual_rms_nT = residual_rms_nT
        self.coverage = coverage
        self.sigma_nT = sigma_nT
        self.iterations = iterations
        self.stop = stop
        self.condition = condition
        self.input = input
        self.warnings = tuple(warnings)
        self.fluxcal_version = fluxcal_version or _native.library_version
        #: the indices (into the fitted samples, in order) of the readings
        #: the fit set aside, with the level they lay beyond (None: no
        #: reading was judged); see fluxcal.fit
        if not (isinstance(outliers, np.ndarray) and outliers.dtype == np.int64 and
                outliers.ndim == 1 and not outliers.flags.writeable):
            outliers = np.array(outliers, dtype=np.int64).reshape(-1)
            outliers.flags.writeable = False
        self.outliers = outliers
        self.outlier_limit_nT = None if outlier_limit_nT is None else float(outlier_limit_nT)
        #: how much the 1-sigma values were widened for the residuals'
        #: correlation in time (1: none); None when not known
        self.correlation_widening = None if correlation_widening is None \
            else float(correlation_widening)
        #: the unit of the sample files the calibration was fitted on and
        #: fluxcal-cli apply reads and writes (fit --unit): its name and nT
        #: per unit; the parameters are in nT whatever it is
        self.unit = str(unit)
        self.unit_nT = float(unit_nT)

    @classmethod
    def _from_library(cls, block: np.ndarray, **fields) -> "Calibration":
        """From a library block (model.LIBRARY_BLOCK: x, covariance, 1-sigma,
        in rad; taken over and converted in place) to the file's units, as
        the CLI converts. The values are the library's and the fields its
        front end's (Python floats and ints, a tuple of warnings, read-only
        int64 outliers), so neither is checked or converted again."""
        block = block_to_deg(block)
        self = cls.__new__(cls)
        self._parameters = Parameters._from_degrees(block[0:9])
        self._covariance = block[9:90].reshape(9, 9)
        self._stddev = {"bias_nT": block[90:93], "scale": block[93:96],
                        "nonorthogonality_deg": block[96:99]}
        self.__dict__.update(_LIBRARY_DEFAULTS)
        self.__dict__.update(fields)
        return self

    # The model -------------------------------------------------------------

    @property
    def parameters(self) -> Parameters:
        return self._parameters

    @property
    def bias_nT(self) -> np.ndarray:
        """bx, by, bz in nT."""
        return self._parameters.bias_nT

    @property
    def scale(self) -> np.ndarray:
        """kx, ky, kz."""
        return self._parameters.scale

    @property
    def nonorthogonality_deg(self) -> np.ndarray:
        """alpha, beta, gamma in degrees."""
        return self._parameters.nonorthogonality_deg

    @property
    def stddev(self) -> Optional[Dict[str, np.ndarray]]:
        """1-sigma of each parameter, keyed like the parameters: bias_nT,
        scale, nonorthogonality_deg (deg)."""
        return None if self._stddev is None else dict(self._stddev)

    @property
    def covariance(self) -> Optional[np.ndarray]:
        """9x9, x order, (nT^2, 1, deg^2)."""
        return self._covariance

    def apply(self, samples: ArrayLike, out: Optional[np.ndarray] = None,
              temperature: Optional[ArrayLike] = None) -> np.ndarray:
        """The corrected field for raw readings: an (N, 3) array, or one (3,)
        reading. Gives the same doubles as ``fluxcal-cli apply`` with this
        calibration's file. A calibration with temperature terms needs the
        readings' temperature in degC: one per reading, or one for all."""
        if self.temperature is not None:
            return self._apply_thermal(samples, out, temperature)
        if temperature is not None:
            raise ValueError("this calibration has no temperature terms: give no temperature")
        if self.rotation is None:
            return self._parameters.correct(samples, out)
        return self._parameters._map(
            lambda params, n, raw, dst: _native.lib.fluxcal_vector_correct_n(
                params, self.rotation.ctypes.data, n, raw, dst), samples, out, "samples")

    def _apply_thermal(self, samples, out, temperature) -> np.ndarray:
        if temperature is None:
            raise ValueError(f"this calibration has temperature terms (around "
                             f"{self.temperature['t0_C']:g} degC): give temperature=")
        array = _arrays._real(samples, "samples")
        rows = array.reshape(-1, 3) if array.shape == (3,) else _arrays.samples(array)
        temps = np.broadcast_to(np.asarray(temperature, dtype=np.float64),
                                (rows.shape[0],)).copy()
        params = _native.ThermalParams()
        params.at_t0 = self._parameters._c()
        params.t0_C = float(self.temperature["t0_C"])
        params.bias_tempco_nT_per_K[:] = [float(v) for v in
                                          self.temperature["bias_tempco_nT_per_K"]]
        params.scale_tempco_per_K[:] = [float(v) for v in self.temperature["scale_tempco_per_K"]]
        result = np.empty_like(rows) if out is None else out.reshape(rows.shape)
        status = _native.lib.fluxcal_thermal_correct_n(ctypes.byref(params), rows.shape[0],
                                                       rows.ctypes.data, temps.ctypes.data,
                                                       result.ctypes.data)
        if status != 0:
            raise error(status, "temperature terms")
        return result.reshape(array.shape) if out is None else out

    def affine(self) -> Affine:
        """The correction as B = matrix @ (B2 - offset_nT), with the matrix's
        rotation and symmetric factors (docs/formats.md)."""
        return self._parameters.affine()

    def export(self, format: str, path: Optional[PathLike] = None, *,
               instance: Optional[int] = None, system_id: Optional[int] = None,
               name: Optional[str] = None, source: str = "a fluxcal calibration",
               overwrite: bool = False) -> str:
        """This calibration in another tool's parameters: ``format`` is
        "ardupilot", "px4", "matlab", "c-header" or "json", with the options
        and text of ``fluxcal-cli export`` (``source`` names the calibration
        in the file's comment, as the CLI names its --cal file). Returns the
        text, and writes it to ``path`` too when given (as ``save`` does:
        complete or not at all, an existing file kept unless ``overwrite``).
        The symmetric forms drop a rotation of ``affine().rotation_deg``."""
        text = exports.export_text(self, format, source=source, instance=instance,
                                   system_id=system_id, name=name)
        if path is not None:
            _write_whole(Path(path), text.encode("utf-8"), overwrite)
        return text

    def evaluate(self, samples: ArrayLike, reference: Optional[ArrayLike] = None,
                 field: Optional[float] = None) -> "Calibration":
        """This calibration with its figures (modulus error RMS before and
        after, coverage, sample count; the reference mean when a reference is
        given) computed on these readings, e.g. held-out data or what an
        Ekf took in. The field defaults to this calibration's."""
        raw = _arrays.samples(samples)
        ref = _arrays.reference(reference, raw.shape[0])
        if raw.shape[0] == 0:
            raise ValueError("samples is empty: nothing to evaluate on")
        if ref is None:
            field = self.field_nT if field is None else _arrays.number(field, "field")
            if field is None or not field > 0.0:
                raise ValueError("give the field (nT) or a reference array to evaluate on")
        figures = _native.figures()
        check(_native.lib.fluxcal_evaluate(ctypes.byref(self._parameters._c()), raw.shape[0],
                                           _arrays.address(raw), _arrays.address(ref),
                                           field or 0.0, ctypes.byref(figures)), "samples")
        fields = self._fields()
        fields.update(samples=raw.shape[0], raw_rms_nT=figures.raw_rms_nT,
                      residual_rms_nT=figures.residual_rms_nT, coverage=figures.coverage)
        if ref is not None:
            fields.update(reference="column", field_nT=figures.field_nT)
        elif self.reference != "constant" or field != self.field_nT:
            fields.update(reference="constant", field_nT=field)
        return Calibration(**fields)

    def _fields(self) -> dict:
        return dict(bias_nT=self.bias_nT, scale=self.scale,
                    nonorthogonality_deg=self.nonorthogonality_deg, stddev=self._stddev,
                    covariance=self._covariance, method=self.method, reference=self.reference,
                    field_nT=self.field_nT, field_model=self.field_model,
                    reference_log=self.reference_log, samples=self.samples, model=self.model,
                    held=self.held, rotation=self.rotation, rotation_deg=self.rotation_deg,
                    rotation_stddev_deg=self.rotation_stddev_deg, temperature=self.temperature,
                    raw_rms_nT=self.raw_rms_nT,
                    residual_rms_nT=self.residual_rms_nT, coverage=self.coverage,
                    sigma_nT=self.sigma_nT, iterations=self.iterations, stop=self.stop,
                    condition=self.condition, input=self.input, warnings=self.warnings,
                    fluxcal_version=self.fluxcal_version, outliers=self.outliers,
                    outlier_limit_nT=self.outlier_limit_nT,
                    correlation_widening=self.correlation_widening, unit=self.unit,
                    unit_nT=self.unit_nT)

    # The file ----------------------------------------------------------------

    def to_json(self) -> str:
        """The calibration file's text, as fluxcal-cli writes it."""
        missing = [name for name, value in (("stddev", self._stddev),
                                            ("covariance", self._covariance),
                                            ("raw_rms_nT", self.raw_rms_nT),
                                            ("residual_rms_nT", self.residual_rms_nT),
                                            ("coverage", self.coverage)) if value is None]
        if missing:
            raise ValueError(f"a calibration file needs {', '.join(missing)}; this calibration "
                             "has none (evaluate it on readings first: cal.evaluate(samples))")
        doc: dict = {"format": calfile.FORMAT, "version": calfile.VERSION,
                     "fluxcal_version": self.fluxcal_version, "method": self.method}
        if self.model is not None:
            doc["model"] = self.model
            doc["held"] = list(self.held)
        doc["reference"] = self.reference
        doc["field_nT" if self.reference == "constant" else "mean_field_nT"] = \
            float(self.field_nT or 0.0)
        if self.field_model is not None and self.reference == "constant":
            doc["field_model"] = self.field_model
        if self.reference_log is not None and self.reference == "column":
            doc["reference_log"] = self.reference_log
        if self.rotation is not None:
            doc["rotation"] = self.rotation.tolist()
            doc["rotation_deg"] = self.rotation_deg.tolist()
            doc["rotation_stddev_deg"] = self.rotation_stddev_deg.tolist()
        doc["bias_nT"] = self.bias_nT.tolist()
        doc["scale"] = self.scale.tolist()
        doc["nonorthogonality_deg"] = self.nonorthogonality_deg.tolist()
        doc["stddev"] = {key: self._stddev[key].tolist()
                         for key in ("bias_nT", "scale", "nonorthogonality_deg")}
        doc["covariance"] = self._covariance.tolist()
        doc["covariance_parameters"] = list(calfile.PARAMETER_NAMES)
        doc["covariance_units"] = list(calfile.PARAMETER_UNITS)
        if self.temperature is not None:
            doc["temperature"] = self.temperature
        doc["samples"] = self.samples
        doc["raw_rms_nT"] = float(self.raw_rms_nT)
        doc["residual_rms_nT"] = float(self.residual_rms_nT)
        doc["coverage"] = float(self.coverage)
        if self.sigma_nT is not None and self.sigma_nT > 0.0:
            doc["sigma_nT"] = float(self.sigma_nT)
        if self.stop is not None:
            doc["iterations"] = int(self.iterations or 0)
            doc["stop"] = self.stop
        if self.condition is not None and self.condition > 0.0:
            doc["condition"] = float(self.condition)
        if self.correlation_widening is not None and self.correlation_widening > 0.0:
            doc["correlation_widening"] = float(self.correlation_widening)
        if self.outlier_limit_nT is not None and self.outlier_limit_nT > 0.0:
            doc["outlier_limit_nT"] = float(self.outlier_limit_nT)
            doc["outliers_count"] = int(self.outliers.size)
            doc["outliers"] = [int(k) for k in self.outliers]
        if self.input is not None:
            doc["input"] = self.input
        if self.unit_nT != 1.0:
            doc["unit"] = self.unit
            doc["unit_nT"] = float(self.unit_nT)
        doc["warnings"] = list(self.warnings)
        return calfile.dumps(doc)

    def save(self, path: PathLike, *, overwrite: bool = False) -> None:
        """Write the calibration file. An existing file is kept unless
        ``overwrite``; the file appears complete or not at all (written
        beside the target, flushed to disk, then renamed over it)."""
        _write_whole(Path(path), self.to_json().encode("utf-8"), overwrite)

    @classmethod
    def from_json(cls, data: Union[str, bytes], path: str = "<string>") -> "Calibration":
        """Read a calibration file's text; CalibrationFileError (a
        ValueError) says what is wrong, in fluxcal-cli's words."""
        if isinstance(data, str):
            data = data.encode("utf-8")
        try:
            fields = calfile.parse(data, _params_ok)
        except calfile.FileProblem as problem:
            where = path if problem.position is None else f"{path}:{problem.position}"
            raise CalibrationFileError(f"{where}: {problem}", path) from None
        return cls(**fields)

    @classmethod
    def load(cls, path: PathLike) -> "Calibration":
        """Read a calibration file written by fluxcal-cli or by ``save``."""
        name = os.fspath(path)
        try:
            with open(name, "rb") as f:
                data = f.read()
        except OSError as e:
            raise CalibrationFileError(f"{name}: {e.strerror}", name) from e
        return cls.from_json(data, name)

    def __repr__(self) -> str:
        p = self._parameters
        def show(v, digits):
            return "(" + ", ".join(f"{x:.{digits}g}" for x in v) + ")"
        rms = ("" if self.residual_rms_nT is None
               else f", residual_rms_nT={self.residual_rms_nT:.4g}")
        return (f"Calibration(method={self.method!r}, reference={self.reference!r}, "
                f"bias_nT={show(p.bias_nT, 6)}, scale={show(p.scale, 7)}, "
                f"nonorthogonality_deg={show(p.nonorthogonality_deg, 5)}{rms})")


# What _set_fields makes of the fields a library result leaves out.
_LIBRARY_DEFAULTS = dict(field_nT=None, field_model=None, reference_log=None, model=None,
                         held=(), rotation=None, rotation_deg=None, rotation_stddev_deg=None,
                         temperature=None,
                         samples=0,
                         raw_rms_nT=None,
                         residual_rms_nT=None,
                         coverage=None, sigma_nT=None, iterations=None, stop=None,
                         condition=None, input=None, warnings=(),
                         fluxcal_version=_native.library_version,
                         outliers=np.empty(0, dtype=np.int64), outlier_limit_nT=None,
                         correlation_widening=None, unit="nT", unit_nT=1.0)
_LIBRARY_DEFAULTS["outliers"].flags.writeable = False


def _params_ok(bias, scale, angles_deg) -> bool:
    struct = _native.Params()
    struct.bias_nT[:] = bias
    struct.scale[:] = scale
    struct.nonorth_rad[:] = [math.radians(a) for a in angles_deg]
    return _native.lib.fluxcal_params_check(ctypes.byref(struct)) == 0


def _write_whole(target: Path, text: bytes, overwrite: bool) -> None:
    """Write a file that appears complete or not at all: beside the target,
    flushed to disk, then renamed over it (never over an existing file
    unless ``overwrite``)."""
    if not overwrite and os.path.lexists(target):
        raise FileExistsError(f"{target}: exists (pass overwrite=True to replace it)")
    fd, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial",
                                     dir=target.parent if str(target.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(temporary, 0o666 & ~_umask())
        if overwrite:
            os.replace(temporary, target)
        else:
            _publish_new(temporary, target)
    except BaseException:
        if os.path.lexists(temporary):
            os.unlink(temporary)
        raise


def _publish_new(temporary: str, target: Path) -> None:
    """Rename into place unless the target exists: link() refuses an
    existing name, so a file that appeared since the check is not lost."""
    try:
        os.link(temporary, target)
    except FileExistsError:
        raise FileExistsError(f"{target}: exists (pass overwrite=True to replace it)") from None
    except OSError as e:
        if e.errno not in (errno.EPERM, errno.EXDEV, errno.ENOTSUP, errno.EOPNOTSUPP):
            raise
        # A file system without hard links: the check above is all there is.
        os.replace(temporary, target)
        return
    os.unlink(temporary)


def _umask() -> int:
    """The process's umask, read without setting it (os.umask would change
    it for every thread for a moment)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022
