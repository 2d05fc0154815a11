# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.simulate: the library's simulator, with the options of
``fluxcal-cli acquire --device sim:...``."""
from __future__ import annotations

import ctypes
import math
from typing import NamedTuple, Optional

import numpy as np

from . import _arrays, _native
from .errors import check
from .model import ArrayLike, Parameters


class Simulation(NamedTuple):
    """One simulated run. ``samples`` is what the sensor read (N, 3),
    ``reference`` the scalar reference channel (N,) or None, ``t_s`` the
    sample times, ``true_nT`` the field it was exposed to (N, 3),
    ``truth`` the sensor errors it was given (at ``t0`` with temperature
    terms) and ``temperature_C`` the sensor's temperature (N,), or None
    when no temperature was asked for."""
    samples: np.ndarray
    reference: Optional[np.ndarray]
    t_s: np.ndarray
    true_nT: np.ndarray
    truth: Parameters
    temperature_C: Optional[np.ndarray] = None


def simulate(*, seed: Optional[int] = None, count: Optional[int] = None,
             rate: Optional[float] = None, field: Optional[float] = None,
             noise: Optional[float] = None, bias: Optional[ArrayLike] = None,
             scale: Optional[ArrayLike] = None, nonorth_deg: Optional[ArrayLike] = None,
             ref: Optional[float] = None, drift: Optional[float] = None,
             temperature: Optional[ArrayLike] = None, t0: Optional[float] = None,
             bias_tempco: Optional[ArrayLike] = None,
             scale_tempco: Optional[ArrayLike] = None) -> Simulation:
    """The paper's simulation: random attitudes of a sensor with known
    errors in a field of known magnitude. Every option left out takes the
    library's default, which is also the CLI's: seed 1, count 80 samples,
    rate 10 Hz, field 50000 nT, noise 1 nT per axis, Table 1's bias,
    scale and nonorth_deg (deg), drift 0 nT over the run, and no reference
    channel. ``ref`` adds one with that noise 1-sigma (nT). ``temperature``
    (low, high) cycles the sensor from low to high degC and back over the
    run (one number: constant) and returns it; ``bias_tempco`` (nT/K) and
    ``scale_tempco`` (1/K) make its errors follow it about ``t0`` (degC,
    default 25). The same options give the same readings as
    ``fluxcal-cli acquire --device sim:seed=...,count=...``."""
    options = _native.fresh(_native.SIM_OPTIONS)
    if seed is not None:
        options.seed = _arrays.whole(seed, "seed", 0, 0xFFFFFFFF)
    if count is not None:  # (not the CLI's endless count=0: there is no array to return)
        options.count = _arrays.whole(count, "count", 1, 2**40)
    for name, value, attribute in (("rate", rate, "rate_hz"), ("field", field, "field_nT"),
                                   ("noise", noise, "noise_nT"), ("drift", drift, "drift_nT"),
                                   ("t0", t0, "t0_C")):
        if value is not None:
            setattr(options, attribute, _arrays.number(value, name))
    for name, value, target in (("bias", bias, options.truth.bias_nT),
                                ("scale", scale, options.truth.scale),
                                ("bias_tempco", bias_tempco, options.bias_tempco_nT_per_K),
                                ("scale_tempco", scale_tempco, options.scale_tempco_per_K)):
        if value is not None:
            target[:] = _arrays.triple(value, name).tolist()
    if nonorth_deg is not None:
        options.truth.nonorth_rad[:] = [math.radians(a) for a in
                                        _arrays.triple(nonorth_deg, "nonorth_deg").tolist()]
    if ref is not None:
        ref = _arrays.number(ref, "ref")
        if not ref >= 0.0:
            raise ValueError(f"ref is the reference channel's noise in nT (>= 0), not {ref!r}")
        options.reference_noise_nT = ref
    if temperature is not None:
        low_high = np.atleast_1d(_arrays._real(temperature, "temperature"))
        if low_high.shape not in ((1,), (2,)):
            raise ValueError("temperature is a range (low, high) or one temperature, degC")
        options.temperature_low_C, options.temperature_high_C = float(low_high[0]), \
            float(low_high[-1])
    workspace = np.empty(-(-_native.SIM_WORKSPACE_SIZE // 8), dtype=np.float64)
    handle = ctypes.c_void_p()
    check(_native.lib.fluxcal_sim_init(_arrays.address(workspace), _native.SIM_WORKSPACE_SIZE,
                                       ctypes.byref(options), ctypes.byref(handle)),
          "simulate options")
    n = options.count
    samples = np.empty((n, 3))
    reference = np.empty(n)
    t_s = np.empty(n)
    true_nT = np.empty((n, 3))
    temperature_C = np.empty(n)
    columns = _native.fresh(_native.SIM_COLUMNS)
    columns.raw_nT, columns.reference_nT, columns.t_s, columns.true_nT, columns.temperature_C = \
        (_arrays.address(a) for a in (samples, reference, t_s, true_nT, temperature_C))
    produced = ctypes.c_size_t(0)
    check(_native.lib.fluxcal_sim_read_columns(handle, n, ctypes.byref(columns),
                                               ctypes.byref(produced)), "simulate")
    return Simulation(samples, reference if ref is not None else None, t_s, true_nT,
                      Parameters._from_struct(options.truth),
                      temperature_C if temperature is not None else None)
