# SPDX-License-Identifier: GPL-3.0-or-later
"""fit(temperature=...): temperature terms from a sweep, the nine kept
when the spread does not determine them, apply with temperatures, and the
CLI's file for a file with a temp column."""
from __future__ import annotations

import math
import warnings

import fluxcal
import numpy as np
import pytest
from conftest import read_samples, run_cli

B1 = (1.0, -0.6, 0.8)
K1 = (2e-5, -1e-5, 3e-5)


def sweep(count=600, lo=10.0, hi=40.0, seed=1):
    rng = np.random.default_rng(seed)
    phase = 2.0 * np.arange(count) / count
    temps = lo + (hi - lo) * np.where(phase < 1, phase, 2 - phase)
    d = rng.normal(size=(count, 3))
    field = 50000 * d / np.linalg.norm(d, axis=1, keepdims=True) + rng.normal(0, 1, (count, 3))
    raw = np.empty_like(field)
    for i, t in enumerate(temps):
        dt = t - 25.0
        p = fluxcal.Parameters(np.add((53, 26, 81), np.multiply(B1, dt)),
                               np.multiply((1.002, 1.001, 0.998), 1 + np.multiply(K1, dt)),
                               (0.15, 0.08, -0.03))
        raw[i] = p.forward(field[i])
    return raw, temps


def fit(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        return fluxcal.fit(*args, **kwargs)


def test_recovers_the_tempcos():
    raw, temps = sweep()
    cal = fit(raw, field=50000, temperature=temps)
    t = cal.temperature
    assert t["t0_C"] == pytest.approx(25.0, abs=0.1)
    for key, truth in (("bias_tempco_nT_per_K", B1), ("scale_tempco_per_K", K1)):
        error = np.abs(np.subtract(t[key], truth)) / np.asarray(t["stddev"][key])
        assert np.all(error < 5)
    # at 40 degC the nine-parameter fit is off by tens of nT, this one by well under one
    nine = fit(raw, field=50000)
    hot = temps > 38
    corrected = np.linalg.norm(cal.apply(raw[hot], temperature=temps[hot]), axis=1)
    plain = np.linalg.norm(nine.apply(raw[hot]), axis=1)
    assert np.sqrt(np.mean((corrected - 50000) ** 2)) < 2.0
    assert np.sqrt(np.mean((plain - 50000) ** 2)) > 5.0
    back = fluxcal.Calibration.from_json(cal.to_json())
    assert back.temperature == cal.temperature
    with pytest.raises(ValueError, match="temperature="):
        cal.apply(raw)


def test_too_little_spread_keeps_the_nine():
    raw, temps = sweep(lo=24.9, hi=25.2)
    with pytest.warns(fluxcal.CalibrationWarning, match="too little to determine"):
        cal = fluxcal.fit(raw, field=50000, temperature=temps)
    assert cal.temperature is None


def test_only_the_full_batch_model():
    """As fit does for a file with a temp column: the filter and a reduced
    model fit no temperature terms, and say so (the library's warning)."""
    raw, temps = sweep(count=100)
    for kwargs in ({"method": "ekf"}, {"model": "diagonal"}):
        with pytest.warns(fluxcal.CalibrationWarning, match="temperature"):
            cal = fluxcal.fit(raw, field=50000, temperature=temps, **kwargs)
        assert cal.kind == "sensor" and cal.temperature is None
    with pytest.raises(ValueError):
        fluxcal.fit(raw, field=50000, temperature=temps[:10])


def test_the_cli_gives_the_same_file(cli, tmp_path):
    raw, temps = sweep(count=400, seed=4)
    path = tmp_path / "t.csv"
    path.write_text("bx,by,bz,temp\n" + "".join(
        ",".join(repr(float(v)) for v in (*r, t)) + "\n" for r, t in zip(raw, temps)))
    cli_text = run_cli(cli, "fit", str(path), "--json", "--field", "50000").stdout
    cal = fit(raw, field=50000, temperature=temps)
    cal.input = str(path)
    assert cal.to_json() == cli_text
    run_cli(cli, "fit", str(path), "--field", "50000", "--output", str(tmp_path / "c.json"))
    run_cli(cli, "apply", str(path), "--cal", str(tmp_path / "c.json"), "--output",
            str(tmp_path / "o.csv"))
    assert np.array_equal(read_samples(tmp_path / "o.csv")[0], cal.apply(raw, temperature=temps))
    assert not math.isnan(cal.residual_rms_nT)


def test_export_says_what_it_cannot_hold():
    raw, temps = sweep(count=300)
    cal = fit(raw, field=50000, temperature=temps)
    with pytest.warns(fluxcal.CalibrationWarning, match="temperature terms"):
        cal.export("ardupilot")


def test_simulate_cycles_the_temperature_as_the_cli_does(cli, tmp_path):
    options = dict(seed=3, count=400, temperature=(10, 40), bias_tempco=B1, scale_tempco=K1)
    run = fluxcal.simulate(**options)
    assert run.temperature_C[0] == 10.0 and run.temperature_C.max() == pytest.approx(40.0)
    uri = ("sim:seed=3,count=400,temperature=10/40,bias_tempco=1/-0.6/0.8,"
           "scale_tempco=2e-5/-1e-5/3e-5")
    path = tmp_path / "chamber.csv"
    run_cli(cli, "acquire", "--device", uri, "--output", str(path), "--quiet")
    header, *rows = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    assert header == "t,bx,by,bz,temp"
    table = np.array([[float(x) for x in row.split(",")] for row in rows])
    assert np.array_equal(table[:, 1:4], run.samples)
    assert np.array_equal(table[:, 4], run.temperature_C)
    cal = fit(run.samples, field=50000, temperature=run.temperature_C)
    assert cal.kind == "thermal"
    t = cal.temperature
    for got, want, sigma in zip(t["bias_tempco_nT_per_K"], B1, t["stddev"]["bias_tempco_nT_per_K"]):
        assert abs(got - want) < 4 * sigma
    assert fluxcal.simulate(**{**options, "temperature": None}).temperature_C is None
    with pytest.raises(ValueError, match="temperature"):
        fluxcal.simulate(temperature=(1, 2, 3))
    with pytest.raises(fluxcal.InvalidArgumentError):
        fluxcal.simulate(temperature=(-300, 20))
