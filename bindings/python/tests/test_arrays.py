# SPDX-License-Identifier: GPL-3.0-or-later
"""Every array argument of every public function, against one table of bad
values: each goes through fluxcal._arrays (dtype, shape, contiguity,
writability) and the library's own checks (finiteness, ranges), and is
refused before anything is written. The second audit found a path (a
calibration with temperature terms writing into any out=) that skipped them."""
from __future__ import annotations

import warnings

import fluxcal
import numpy as np
import pytest

N = 200
RUN = fluxcal.simulate(seed=3, count=N, temperature=(10, 40), bias_tempco=(1, -0.5, 0.8))
with warnings.catch_warnings():
    warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
    THERMAL = fluxcal.fit(RUN.samples, field=50000, temperature=RUN.temperature_C)
    PLAIN = fluxcal.fit(RUN.samples, field=50000)
S, T = RUN.samples, RUN.temperature_C
TIMES = np.arange(N, dtype=np.float64)  # whole seconds: every integer type holds them

# (name, the call with the argument under test as v)
READINGS = [
    ("fit samples", lambda v: fluxcal.fit(v, field=50000)),
    ("fit reference", lambda v: fluxcal.fit(S, reference=v)),
    ("fit temperature", lambda v: fluxcal.fit(S, field=50000, temperature=v)),
    ("fit reference_vectors", lambda v: fluxcal.fit(S, reference_vectors=v)),
    ("fit times", lambda v: fluxcal.fit(S, times=v, reference_log=(TIMES, np.full(N, 5e4)))),
    ("fit log times", lambda v: fluxcal.fit(S, times=TIMES, reference_log=(v, np.full(N, 5e4)))),
    ("fit log values", lambda v: fluxcal.fit(S, times=TIMES, reference_log=(TIMES, v))),
    ("apply samples", lambda v: PLAIN.apply(v)),
    ("apply samples (thermal)", lambda v: THERMAL.apply(v, temperature=T)),
    ("apply temperature", lambda v: THERMAL.apply(S, temperature=v)),
    ("evaluate samples", lambda v: PLAIN.evaluate(v)),
    ("evaluate reference", lambda v: PLAIN.evaluate(S, reference=v)),
    ("correct", lambda v: PLAIN.parameters.correct(v)),
    ("forward", lambda v: PLAIN.parameters.forward(v)),
    ("Ekf.update", lambda v: fluxcal.Ekf(50000).update(v)),
    ("Ekf.update_many", lambda v: fluxcal.Ekf(50000).update_many(v)),
    ("Ekf.update_many reference", lambda v: fluxcal.Ekf().update_many(S, reference=v)),
]
PARAMETERS = [
    ("Parameters bias_nT", lambda v: fluxcal.Parameters(bias_nT=v)),
    ("Parameters scale", lambda v: fluxcal.Parameters(scale=v)),
    ("Parameters nonorthogonality_deg", lambda v: fluxcal.Parameters(nonorthogonality_deg=v)),
    ("Calibration covariance", lambda v: fluxcal.Calibration(covariance=v)),
    ("Calibration stddev", lambda v: fluxcal.Calibration(stddev={
        "bias_nT": v, "scale": (0, 0, 0), "nonorthogonality_deg": (0, 0, 0)})),
    ("Ekf noise", lambda v: fluxcal.Ekf(50000, noise=v)),
    ("Ekf initial_stddev", lambda v: fluxcal.Ekf(50000, initial_stddev=v)),
    ("Ekf initial_covariance", lambda v: fluxcal.Ekf(50000, initial_covariance=v)),
    ("simulate bias", lambda v: fluxcal.simulate(bias=v)),
    ("simulate scale", lambda v: fluxcal.simulate(scale=v)),
    ("simulate nonorth_deg", lambda v: fluxcal.simulate(nonorth_deg=v)),
    ("simulate temperature", lambda v: fluxcal.simulate(temperature=v)),
    ("simulate bias_tempco", lambda v: fluxcal.simulate(bias_tempco=v)),
    ("simulate scale_tempco", lambda v: fluxcal.simulate(scale_tempco=v)),
]
OUTPUTS = [
    ("apply out", lambda o: PLAIN.apply(S, out=o)),
    ("apply out (thermal)", lambda o: THERMAL.apply(S, out=o, temperature=T)),
    ("correct out", lambda o: PLAIN.parameters.correct(S, out=o)),
    ("forward out", lambda o: PLAIN.parameters.forward(S, out=o)),
]

# What no array argument takes, whatever the function.
NOT_NUMBERS = {
    "None": None, "text": "50000", "bools": np.ones((N, 3), dtype=bool), "True": True,
    "complex": np.ones((N, 3), dtype=complex), "objects": np.full((N, 3), "1", dtype=object),
    "dates": np.full((N, 3), np.datetime64("2026-01-01")),
}
WRONG_SHAPES = {"empty 2-d": np.empty((0, 0)), "3-d": np.ones((2, N, 3)),
                "ragged": [[1, 2, 3], [1, 2]]}


def _id(x):
    return x if isinstance(x, str) else ""


def _optional_none(name):
    """The arguments that may be None (they default to it)."""
    return name in {"fit reference", "fit temperature", "fit reference_vectors", "fit times",
                    "evaluate reference", "Ekf initial_stddev", "Ekf initial_covariance",
                    "simulate bias", "simulate scale", "simulate nonorth_deg",
                    "simulate temperature", "simulate bias_tempco", "simulate scale_tempco",
                    "Calibration covariance"}


@pytest.mark.parametrize("name,call", READINGS + PARAMETERS, ids=_id)
@pytest.mark.parametrize("kind", sorted(NOT_NUMBERS) + sorted(WRONG_SHAPES))
def test_every_array_argument_refuses_what_is_not_numbers_of_its_shape(name, call, kind):
    value = {**NOT_NUMBERS, **WRONG_SHAPES}[kind]
    if value is None and _optional_none(name):
        return  # None is its default
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        with pytest.raises((TypeError, ValueError)):
            call(value)


@pytest.mark.parametrize("name,call", READINGS, ids=_id)
def test_reading_arrays_take_any_real_layout_alike(name, call):
    """float32, integers, Fortran order and a strided view are converted once
    and give the doubles a float64 C-contiguous array gives."""
    base = {"fit samples": S, "fit reference": np.full(N, 5e4), "fit temperature": T,
            "fit reference_vectors": RUN.true_nT, "fit times": TIMES,
            "fit log times": TIMES, "fit log values": np.full(N, 5e4), "apply samples": S,
            "apply samples (thermal)": S, "apply temperature": T, "evaluate samples": S,
            "evaluate reference": np.full(N, 5e4), "correct": S, "forward": S,
            "Ekf.update": S[0], "Ekf.update_many": S,
            "Ekf.update_many reference": np.full(N, 5e4)}[name]
    rounded = np.round(base, 0)
    variants = [rounded.astype(np.float32), rounded.astype(np.int64),
                np.asfortranarray(rounded), np.repeat(rounded, 2, axis=0)[::2]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        expected = call(rounded)
        for variant in variants:
            got = call(variant)
            if isinstance(expected, np.ndarray):
                assert np.array_equal(got, expected), name
            elif isinstance(expected, fluxcal.Calibration):
                assert np.array_equal(got.parameters.vector, expected.parameters.vector), name


@pytest.mark.parametrize("name,call", PARAMETERS, ids=_id)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_parameters_are_finite(name, call, bad):
    shape = {"Calibration covariance": (9, 9), "Ekf initial_stddev": (9,),
             "Ekf initial_covariance": (9, 9), "simulate temperature": (2,)}.get(name, (3,))
    value = np.ones(shape)
    value.flat[0] = bad
    with pytest.raises(ValueError):
        call(value)


@pytest.mark.parametrize("name,call", OUTPUTS, ids=_id)
@pytest.mark.parametrize("kind", ["float32", "int64", "strided", "read-only", "short", "long",
                                  "list", "one reading"])
def test_out_must_be_a_writeable_float64_array_of_the_shape(name, call, kind):
    """...and is left untouched when it is not: the library writes nothing."""
    wide = np.full((N, 6), 7.0)
    out = {"float32": np.full((N, 3), 7.0, dtype=np.float32),
           "int64": np.full((N, 3), 7, dtype=np.int64), "strided": wide[:, ::2],
           "read-only": np.full((N, 3), 7.0), "short": np.full((N - 1, 3), 7.0),
           "long": np.full((N + 1, 3), 7.0), "list": [[7.0] * 3] * N,
           "one reading": np.full(3, 7.0)}[kind]
    if kind == "read-only":
        out.flags.writeable = False
    with pytest.raises(ValueError, match="out must be"):
        call(out)
    assert np.all(np.asarray(out) == 7) and np.all(wide == 7.0)


@pytest.mark.parametrize("temperature", [-300.0, -273.15, 1000.0, 5000.0, np.nan])
def test_temperatures_out_of_the_sample_file_range_are_refused_as_the_cli_does(temperature):
    """...with no warning that it was extrapolated to them first."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", fluxcal.CalibrationWarning)
        with pytest.raises(ValueError):
            THERMAL.apply(S, temperature=temperature)
    temps = T.copy()
    temps[17] = temperature
    out = np.full((N, 3), 7.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fluxcal.CalibrationWarning)
        with pytest.raises(ValueError):
            THERMAL.apply(S, temperature=temps, out=out)
    assert np.all(out == 7.0)
    with pytest.raises(ValueError):
        fluxcal.fit(S, field=50000, temperature=temps)
