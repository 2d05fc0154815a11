# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.Ekf: the paper's extended Kalman filter, one sample at a time."""
from __future__ import annotations

import ctypes
import threading
from typing import Optional, Union

import numpy as np

from . import _arrays, _native
from .calibration import Calibration, _frozen_indices
from .errors import check, error
from .model import _TO_RAD, ArrayLike, Parameters, covariance_to_deg, covariance_to_rad


class Ekf:
    """The online filter on z = |B2|^2 - |B|^2 (libfluxcal's fluxcal_ekf).

    By default it starts from nothing: least squares on the quadric
    |B|^2 = B2^T Q B2 + g^T B2 + c, exact from any start and in any order
    of attitudes, then the paper's extended Kalman filter once the quadric
    is a well-determined ellipsoid (``stats`` says when). It estimates its
    noise from the innovations and refuses samples it cannot take
    (non-finite, out of the model, beyond its gate), counting them.

    field:      the constant |B| in nT; None when every update brings its
                own ``reference`` magnitude.
    noise:      sensor noise 1-sigma per axis in nT (one number or three);
                with estimate_noise only their ratios and the start matter.
    estimate_noise: estimate the noise from the innovations (default True).
    initial:    a starting estimate (Parameters or a Calibration): the
                paper's filter then starts there, with initial_stddev or
                initial_covariance as its prior (seed it from a batch fit).
    initial_stddev: prior 1-sigma per parameter, x order, (nT, 1, deg);
                default 1000 nT, 0.05, 0.05 rad (2.86 deg).
    initial_covariance: a 9x9 prior in (nT^2, 1, deg^2) instead; must be
                symmetric positive definite (NotPositiveDefiniteError).
    reference_noise: 1-sigma of a per-sample reference in nT.
    forgetting: in (0, 1]; below 1 the filter follows slowly drifting
                parameters.
    gate:       refuse a sample whose innovation exceeds this many of its
                standard deviations (default 8; 0: never).

    ``update`` raises for a refused sample (NonFiniteError, GatedError, ...);
    ``update_many`` passes over them and counts them in ``stats``.

    One filter may be shared between threads: its calls are serialised.
    """

    def __init__(self, field: Optional[float] = None, *, noise: Union[float, ArrayLike] = 1.0,
                 initial: Optional[Union[Parameters, Calibration]] = None,
                 initial_stddev: Optional[ArrayLike] = None,
                 initial_covariance: Optional[ArrayLike] = None, reference_noise: float = 0.0,
                 forgetting: float = 1.0, estimate_noise: bool = True, gate: float = 8.0):
        options = _native.fresh(_native.EKF_OPTIONS)
        options.estimate_noise = bool(estimate_noise)
        options.gate = _arrays.number(gate, "gate")
        if field is not None:
            field = _arrays.number(field, "field")
            if not field > 0.0:
                raise ValueError(f"field must be a positive magnitude in nT, not {field!r}")
            options.field_nT = field
        options.noise_nT[:] = [_arrays.number(noise, "noise")] * 3 if np.ndim(noise) == 0 \
            else _arrays.triple(noise, "noise").tolist()
        if initial is not None:
            if isinstance(initial, Calibration):
                initial = initial.parameters
            if not isinstance(initial, Parameters):
                raise TypeError("initial must be Parameters or a Calibration")
            ctypes.memmove(ctypes.byref(options.initial), ctypes.byref(initial._c()),
                           ctypes.sizeof(_native.Params))
        if initial is not None or initial_stddev is not None or initial_covariance is not None:
            options.start = _native.EKF_START_INITIAL
        if initial_stddev is not None:
            sd = _arrays.shaped(initial_stddev, (9,), "initial_stddev", finite=True)
            options.initial_stddev[:] = (sd * _TO_RAD).tolist()
        self._prior = None
        if initial_covariance is not None:
            cov = _arrays.shaped(initial_covariance, (9, 9), "initial_covariance", finite=True)
            self._prior = np.ascontiguousarray(covariance_to_rad(cov))
            options.initial_covariance = _arrays.address(self._prior)
        options.reference_noise_nT = _arrays.number(reference_noise, "reference_noise")
        options.forgetting = _arrays.number(forgetting, "forgetting")
        self._start(options)

    def _start(self, options: _native.EkfOptions) -> None:
        self._workspace = np.empty(-(-_native.EKF_WORKSPACE_SIZE // 8), dtype=np.float64)
        handle = ctypes.c_void_p()
        check(_native.lib.fluxcal_ekf_init(_arrays.address(self._workspace),
                                           _native.EKF_WORKSPACE_SIZE, ctypes.byref(options),
                                           ctypes.byref(handle)), "Ekf options")
        self._handle = handle
        self._options = options
        self._field = options.field_nT if options.field_nT > 0.0 else None
        self._lock = threading.Lock()

    def update(self, sample: ArrayLike, reference: Optional[float] = None) -> None:
        """Take in one (3,) raw reading, with its reference magnitude when
        the filter has no constant field. A reading the filter refuses
        raises and leaves the state as it was."""
        raw = _arrays.sample(sample)
        ref = None
        if reference is not None:
            ref = ctypes.c_double(_arrays.number(reference, "reference"))
        elif self._field is None:
            raise ValueError("this filter has no constant field: give each update its "
                             "reference magnitude")
        with self._lock:
            status = _native.lib.fluxcal_ekf_update(self._handle, _arrays.address(raw),
                                                    None if ref is None else ctypes.byref(ref))
        check(status, "Ekf.update")

    def update_many(self, samples: ArrayLike, reference: Optional[ArrayLike] = None) -> None:
        """Take in (N, 3) readings in order, with (N,) references when the
        filter has no constant field. Readings the filter refuses are passed
        over and counted (``stats``)."""
        raw = _arrays.samples(samples)
        ref = _arrays.reference(reference, raw.shape[0])
        if ref is None and self._field is None:
            raise ValueError("this filter has no constant field: give update_many a reference "
                             "array")
        processed = ctypes.c_size_t(0)
        with self._lock:
            status = _native.lib.fluxcal_ekf_update_n(self._handle, raw.shape[0],
                                                      _arrays.address(raw),
                                                      _arrays.address(ref),
                                                      ctypes.byref(processed))
        if status != 0:
            failure = error(status, f"Ekf.update_many: sample {processed.value} (0-based)")
            failure.processed = processed.value
            raise failure

    @property
    def count(self) -> int:
        """Samples taken in since the filter was made."""
        with self._lock:
            return _native.lib.fluxcal_ekf_count(self._handle)

    @property
    def stats(self) -> dict:
        """What the filter has done: samples accepted and refused (gated:
        refused by the gate), its stage ("quadric" or "paper") and the
        sample count at the handover (0: none yet), the noise estimate
        (sigma_nT, its degrees of freedom) and the consistency figure
        (mean normalised innovation squared; 1 is consistent)."""
        with self._lock:
            stats = self._stats()
        out = {name: getattr(stats, name) for name, _ in _native.EkfStats._fields_[1:]}
        out.update(stage="paper" if stats.stage == _native.EKF_STAGE_PAPER else "quadric",
                   has_estimate=bool(stats.has_estimate), noise_dof=out.pop("dof"))
        return out

    def _stats(self) -> _native.EkfStats:
        stats = _native.fresh(_native.EKF_STATS)
        check(_native.lib.fluxcal_ekf_get_stats(self._handle, ctypes.byref(stats)), "Ekf.stats")
        return stats

    @property
    def parameters(self) -> Parameters:
        """The current estimate's parameters."""
        with self._lock:
            return Parameters._from_struct(self._estimate())

    @property
    def covariance(self) -> np.ndarray:
        """The state covariance, 9x9 in the x order, (nT^2, 1, deg^2)."""
        with self._lock:
            return covariance_to_deg(self._covariance_rad())

    @property
    def estimate(self) -> Calibration:
        """The current estimate as a Calibration (method "ekf",
        fluxcal_ekf_calibration). Its modulus figures are None: the filter
        keeps no readings. ``evaluate`` it on readings to have them (and to
        save it)."""
        record = _native.fresh(_native.CALIBRATION)
        with self._lock:
            status = _native.lib.fluxcal_ekf_calibration(self._handle, ctypes.byref(record))
        check(status, "Ekf.estimate")
        return Calibration._from_record(record, _frozen_indices(()), evaluated=False)

    def _estimate(self) -> _native.Params:
        params = _native.Params()
        check(_native.lib.fluxcal_ekf_estimate(self._handle, ctypes.byref(params)), "Ekf.estimate")
        return params

    def _covariance_rad(self) -> np.ndarray:
        cov = np.empty((9, 9))
        check(_native.lib.fluxcal_ekf_covariance(self._handle, _arrays.address(cov)),
              "Ekf.covariance")
        return cov

    def __repr__(self) -> str:
        field = "per-sample reference" if self._field is None else f"field={self._field:g} nT"
        return f"Ekf({field}, {self.count} samples)"
