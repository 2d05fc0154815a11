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
    when no temperature was asked for. A vehicle's run adds what it
    reports: ``attitude`` (N, 4) qw qx qy qz body to NED, ``accel_m_s2``
    (N, 3) in the accelerometer's frame, ``gyro_rad_s`` (N, 3) in the body
    frame and ``field_ned_nT`` (N, 3) the field's vector (None without);
    with ``second``, ``samples2`` (N, 3) the second magnetometer's readings
    and ``truth2`` its errors."""
    samples: np.ndarray
    reference: Optional[np.ndarray]
    t_s: np.ndarray
    true_nT: np.ndarray
    truth: Parameters
    temperature_C: Optional[np.ndarray] = None
    attitude: Optional[np.ndarray] = None
    accel_m_s2: Optional[np.ndarray] = None
    gyro_rad_s: Optional[np.ndarray] = None
    field_ned_nT: Optional[np.ndarray] = None
    samples2: Optional[np.ndarray] = None
    truth2: Optional[Parameters] = None


def simulate(*, seed: Optional[int] = None, count: Optional[int] = None,
             rate: Optional[float] = None, field: Optional[float] = None,
             noise: Optional[float] = None, bias: Optional[ArrayLike] = None,
             scale: Optional[ArrayLike] = None, nonorth_deg: Optional[ArrayLike] = None,
             ref: Optional[float] = None, drift: Optional[float] = None,
             temperature: Optional[ArrayLike] = None, t0: Optional[float] = None,
             bias_tempco: Optional[ArrayLike] = None,
             scale_tempco: Optional[ArrayLike] = None, vehicle: Optional[str] = None,
             field_ned: Optional[ArrayLike] = None, mount_deg: Optional[ArrayLike] = None,
             lag: Optional[float] = None, attitude_noise_deg: Optional[float] = None,
             accel_mount_deg: Optional[ArrayLike] = None, accel_noise: Optional[float] = None,
             gyro_noise: Optional[float] = None, second: bool = False,
             second_mount_deg: Optional[ArrayLike] = None,
             second_noise: Optional[float] = None) -> Simulation:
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
    ``fluxcal-cli acquire --device sim:seed=...,count=...``.

    ``vehicle`` "aircraft" (roll +-30, pitch -5 to 10 deg, all headings) or
    "tumble" (all attitudes) carries the sensor, mounted at ``mount_deg``
    (roll, pitch, yaw: u = R b), through a smooth attitude history in the
    field ``field_ned`` (nT; default ``field`` at 60 deg inclination), its
    readings lagging the attitude by ``lag`` s; the vehicle reports its
    attitude (``attitude_noise_deg`` per angle), an accelerometer at
    ``accel_mount_deg`` reads gravity (``accel_noise`` m/s^2, default 0.01)
    and a gyro its rate (``gyro_noise`` rad/s, default 0.001). ``second``
    adds a second magnetometer on the vehicle with errors of its own,
    mounted at ``second_mount_deg``, with ``second_noise`` nT (default 1):
    sim.h."""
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
    if vehicle is not None:
        options.vehicle = {"tumble": 1, "aircraft": 2}.get(vehicle, -1)
        if options.vehicle < 0:
            raise ValueError(f"vehicle is 'aircraft' or 'tumble', not {vehicle!r}")
    for name, value, target, to in (("field_ned", field_ned, options.field_ned_nT, 1.0),
                                    ("mount_deg", mount_deg, options.mount_rad, math.pi / 180),
                                    ("accel_mount_deg", accel_mount_deg, options.accel_mount_rad,
                                     math.pi / 180)):
        if value is not None:
            target[:] = (_arrays.triple(value, name) * to).tolist()
    for name, value, attribute, to in (("lag", lag, "lag_s", 1.0),
                                       ("attitude_noise_deg", attitude_noise_deg,
                                        "attitude_noise_rad", math.pi / 180),
                                       ("accel_noise", accel_noise, "accel_noise_m_s2", 1.0),
                                       ("gyro_noise", gyro_noise, "gyro_noise_rad_s", 1.0)):
        if value is not None:
            setattr(options, attribute, _arrays.number(value, name) * to)
    if not isinstance(second, bool):
        raise TypeError(f"second must be True or False, not {second!r}")
    options.second = int(second)
    if second_mount_deg is not None:
        options.second_mount_rad[:] = (_arrays.triple(second_mount_deg, "second_mount_deg") *
                                       (math.pi / 180)).tolist()
    if second_noise is not None:
        options.second_noise_nT = _arrays.number(second_noise, "second_noise")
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
          "simulate options (a vehicle's need vehicle=)")
    n = options.count
    samples = np.empty((n, 3))
    reference = np.empty(n)
    t_s = np.empty(n)
    true_nT = np.empty((n, 3))
    temperature_C = np.empty(n)
    carried = [np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))]
    columns = _native.fresh(_native.SIM_COLUMNS)
    columns.raw_nT, columns.reference_nT, columns.t_s, columns.true_nT, columns.temperature_C = \
        (_arrays.address(a) for a in (samples, reference, t_s, true_nT, temperature_C))
    columns.attitude_q, columns.accel_m_s2, columns.gyro_rad_s, columns.field_ned_nT = \
        (_arrays.address(a) for a in carried)
    samples2 = np.empty((n, 3))
    columns.raw2_nT = _arrays.address(samples2)
    produced = ctypes.c_size_t(0)
    check(_native.lib.fluxcal_sim_read_columns(handle, n, ctypes.byref(columns),
                                               ctypes.byref(produced)), "simulate")
    return Simulation(samples, reference if ref is not None else None, t_s, true_nT,
                      Parameters._from_struct(options.truth),
                      temperature_C if temperature is not None else None,
                      *(carried if vehicle is not None else [None] * 4),
                      samples2 if second else None,
                      Parameters._from_struct(options.second_truth) if second else None)
