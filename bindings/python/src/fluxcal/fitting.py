# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.fit: what ``fluxcal-cli fit`` does, from arrays.

The steps around the library calls (the filter's start, its observability
rule, the figures, the warnings) follow cli/cmd_fit.c operation for
operation, so that the same readings give the same doubles through either
front end; tests/test_cli_parity.py holds the two to that.
"""
from __future__ import annotations

import ctypes
import math
import warnings as _warnings
from typing import List, Optional

import numpy as np

from . import _arrays, _native, calfile
from .calibration import Calibration, Figures
from .ekf import Ekf
from .errors import Error, UnobservableError, error
from .model import ArrayLike

#: The ekf rule's limit, the batch fit's default unobservable_limit (fit.h).
_UNOBSERVABLE_FRACTION = 0.01
_COVERAGE_WARNING = 0.5


class CalibrationWarning(UserWarning):
    """A calibration was found but something about it deserves a look (it
    is also in ``Calibration.warnings`` and in the file)."""


def fit(samples: ArrayLike, field: Optional[float] = None, reference: Optional[ArrayLike] = None,
        method: str = "batch", sigma: Optional[float] = None, *,
        max_iterations: Optional[int] = None, tolerance: Optional[float] = None) -> Calibration:
    """Estimate the nine parameters from raw readings taken in many attitudes.

    samples:   (N, 3) raw readings in nT, N >= 10.
    field:     the constant |B| in nT, when there is no per-sample reference.
    reference: (N,) scalar magnitudes (e.g. an optical-pump magnetometer)
               in nT, one per sample.
    With neither, the fit is relative: |B| is taken as the data's mean
    radius, the overall scale is not calibrated, and the result says so.
    method:    "batch" (maximum likelihood: closed-form start, then
               Levenberg-Marquardt; reaches the Cramer-Rao bound) or "ekf"
               (the paper's extended Kalman filter, one pass; needs field
               or reference).
    sigma:     sensor noise 1-sigma in nT. batch: the covariance assumes it
               (default: estimated from the residuals); ekf: per axis
               (default 1).
    max_iterations, tolerance: the batch fit's stopping rule (defaults
               200 and 1e-9, fit.h).

    Raises TooFewSamplesError, UnobservableError (``parameters`` names the
    undetermined ones), NonFiniteError, BadReferenceError,
    NoConvergenceError, NumericalError (ekf) and ValueError/TypeError for
    arrays of the wrong shape or kind.
    """
    raw = _arrays.samples(samples)
    ref = _arrays.reference(reference, raw.shape[0])
    if method not in ("batch", "ekf"):
        raise ValueError(f"method is 'batch' or 'ekf', not {method!r}")
    if field is not None:
        field = _arrays.number(field, "field")
        if not 0.0 < field <= 1e9:
            raise ValueError(f"field must be a field magnitude in nT (> 0), not {field!r}")
        if ref is not None:
            raise ValueError("give field or reference, not both: a per-sample reference "
                             "replaces the constant field")
    if sigma is not None:
        sigma = _arrays.number(sigma, "sigma")
        if not 0.0 < sigma < 1e9:
            raise ValueError(f"sigma must be a noise level in nT (> 0), not {sigma!r}")
    kind = "column" if ref is not None else "constant" if field is not None else "relative"
    notes: List[str] = []
    if kind == "relative":
        if method == "ekf":
            raise ValueError("method='ekf' needs the field: give field= or reference=")
        notes.append("no field and no reference: relative calibration (|B| taken as the "
                     "data's mean radius; the overall scale is not calibrated)")
    # The batch fit reports the field it used: the constant, or the relative radius.
    if method == "batch":
        params, cal_fields, used_field = _batch(raw, ref, field or 0.0, sigma, max_iterations,
                                                tolerance)
    else:
        params, cal_fields = _ekf(raw, ref, field or 0.0, sigma)
        used_field = field or 0.0
    figures = Figures(params, raw, ref, used_field)
    if method == "ekf":
        _ekf_observability(cal_fields["stddev_rad"], params, figures)
    if figures.coverage < _COVERAGE_WARNING:
        notes.append(f"the readings cover only {100.0 * figures.coverage:.0f} % of the sphere; "
                     "more attitudes would tighten the estimate")
    if sigma is not None and figures.residual_rms_nT > 2.0 * sigma:
        notes.append(f"the residual RMS ({figures.residual_rms_nT:.3g} nT) is well above sigma "
                     f"{sigma:.3g} nT: the noise, the field or the model is not what was "
                     "assumed")
    for note in notes:
        _warnings.warn(note, CalibrationWarning, stacklevel=2)
    return Calibration._from_library(
        params, cal_fields.pop("covariance_rad"), cal_fields.pop("stddev_rad"),
        method=method, reference=kind, field_nT=figures.field_nT, samples=raw.shape[0],
        raw_rms_nT=figures.raw_rms_nT, residual_rms_nT=figures.residual_rms_nT,
        coverage=figures.coverage, warnings=tuple(notes), **cal_fields)


def _batch(raw, ref, field, sigma, max_iterations, tolerance):
    options = _native.fit_options()
    options.field_nT = 0.0 if ref is not None else field
    if sigma is not None:
        options.noise_nT = sigma
    if max_iterations is not None:
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or \
                not 0 < max_iterations < 2**32:
            raise ValueError(f"max_iterations must be a positive whole number, not "
                             f"{max_iterations!r}")
        options.max_iterations = max_iterations
    if tolerance is not None:
        options.tolerance = _arrays.number(tolerance, "tolerance")
    result = _native.fit_result()
    workspace = np.empty(-(-_native.FIT_WORKSPACE_SIZE // 8), dtype=np.float64)
    status = _native.lib.fluxcal_fit(ctypes.byref(options), raw.shape[0], _arrays.address(raw),
                                     _arrays.address(ref), _arrays.address(workspace),
                                     _native.FIT_WORKSPACE_SIZE, ctypes.byref(result))
    if status == -8:  # FLUXCAL_ERR_UNOBSERVABLE: name the parameters, as the CLI does
        identity = _native.Params()
        _native.lib.fluxcal_params_identity(ctypes.byref(identity))
        coverage = ctypes.c_double()
        _native.lib.fluxcal_coverage(ctypes.byref(identity), raw.shape[0],
                                     _arrays.address(raw), ctypes.byref(coverage))
        raise _unobservable(result.unobservable, coverage.value,
                            "turn the sensor through more attitudes")
    if status != 0:
        raise error(status)
    stop = result.stop if 0 <= result.stop < len(_native.STOP_NAMES) else 0
    return result.params, dict(covariance_rad=np.frombuffer(result.covariance),
                               stddev_rad=np.frombuffer(result.stddev), sigma_nT=result.sigma_nT,
                               iterations=result.iterations, stop=_native.STOP_NAMES[stop],
                               condition=result.condition), result.field_nT


def _ekf(raw, ref, field, sigma):
    n = raw.shape[0]
    options = _native.ekf_options()
    mean = np.add.accumulate(raw / float(n), axis=0)[-1].tolist()
    magnitude = float(np.add.accumulate(ref / float(n))[-1]) if ref is not None else field
    # The paper's filter starts at no error. A centroid far from zero is a
    # hard-iron offset that start cannot reach by linearised steps; begin
    # there instead, with a prior a tenth of the field wide (cmd_fit.c).
    offset = math.sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2])
    if offset > magnitude:
        for k in range(3):
            options.initial.bias_nT[k] = mean[k]
            options.initial_stddev[k] = max(0.3 * magnitude, options.initial_stddev[k])
    if sigma is not None:
        options.noise_nT[:] = [sigma] * 3
    options.field_nT = 0.0 if ref is not None else field
    try:
        ekf = Ekf._from_options(options)
        ekf.update_many(raw, ref)
    except Error as failure:
        raise error(failure.status, f"the Kalman filter failed at sample "
                    f"{getattr(failure, 'processed', 0)} (0-based) (is sigma the sensor's real "
                    "noise? method='batch' does not need it)") from None
    covariance = ekf._covariance_rad()
    return ekf._estimate(), dict(covariance_rad=covariance,
                                 stddev_rad=np.sqrt(np.diagonal(covariance)),
                                 sigma_nT=options.noise_nT[0])


def _ekf_observability(stddev, params, figures) -> None:
    """The filter never refuses data; hold its posterior to the batch fit's
    rule (fit.h: a 1-sigma above 1 % of the field, the bias against
    max(|B|, |b|))."""
    b = params.bias_nT
    offset = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    bias_scale = max(offset, figures.field_nT)
    mask = 0
    for i in range(9):
        limit = _UNOBSERVABLE_FRACTION * bias_scale if i < 3 else _UNOBSERVABLE_FRACTION
        if not stddev[i] <= limit:
            mask |= 1 << i
    if mask:
        raise _unobservable(mask, figures.coverage,
                            "the filter's uncertainty stays above 1 % of the field")


def _unobservable(mask: int, coverage: float, advice: str) -> UnobservableError:
    names = tuple(name for i, name in enumerate(calfile.PARAMETER_NAMES) if mask & (1 << i))
    return UnobservableError(f"{_native.message(-8)} ({', '.join(names)}); the readings cover "
                             f"{100.0 * coverage:.0f} % of the sphere: {advice}", -8,
                             parameters=names, coverage=coverage)
