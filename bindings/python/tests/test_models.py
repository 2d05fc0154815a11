# SPDX-License-Identifier: GPL-3.0-or-later
"""fit(model=...): the reduced models, auto's choice, the name of the model
a refused fit's attitudes would determine, and the CLI's file for each."""
from __future__ import annotations

import math
import warnings

import fluxcal
import numpy as np
import pytest
from conftest import run_cli


def planar(axis=2, count=300, seed=1):
    """The paper's sensor turned about its own axis only, the field 60
    degrees out of the plane, 1 nT of noise."""
    rng = np.random.default_rng(seed)
    truth = fluxcal.Parameters((53, 26, 81), (1.002, 1.001, 0.998), (0.15, 0.08, -0.03))
    psi = np.linspace(0, 2 * math.pi, count, endpoint=False)
    field = np.zeros((count, 3))
    field[:, (axis + 1) % 3] = 25000 * np.cos(psi)
    field[:, (axis + 2) % 3] = 25000 * np.sin(psi)
    field[:, axis] = 50000 * math.sin(math.radians(60))
    field += rng.normal(0, 1, field.shape)
    return truth.forward(field)


def fit(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        return fluxcal.fit(*args, **kwargs)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_planar_readings(axis):
    raw = planar(axis)
    name = f"planar-{'xyz'[axis]}"
    with pytest.raises(fluxcal.UnobservableError) as refused:
        fluxcal.fit(raw, field=50000)
    assert refused.value.determinable == name
    assert f"the {name} model" in str(refused.value)
    with pytest.warns(fluxcal.CalibrationWarning, match=f"the {name} model was fitted"):
        cal = fluxcal.fit(raw, field=50000, model="auto")
    assert cal.model == name
    own = {0: ("bx", "kx", "alpha", "beta"), 1: ("by", "ky", "alpha", "gamma"),
           2: ("bz", "kz", "beta", "gamma")}[axis]
    assert cal.held == own
    assert cal.residual_rms_nT < 1.5
    back = fluxcal.Calibration.from_json(cal.to_json())
    assert (back.model, back.held) == (cal.model, cal.held)


def test_full_readings_stay_full_under_auto():
    run = fluxcal.simulate(seed=4, count=300)
    cal = fit(run.samples, field=50000, model="auto")
    assert cal.model is None and cal.held == ()
    diagonal = fit(run.samples, field=50000, model="diagonal")
    assert diagonal.model == "diagonal"
    assert np.all(diagonal.nonorthogonality_deg == 0)
    assert np.all(diagonal.stddev["nonorthogonality_deg"] == 0)


@pytest.mark.parametrize("kwargs,error", [
    ({"model": "ellipsoid"}, ValueError),
    ({"model": "diagonal", "method": "ekf", "field": 50000}, ValueError),
])
def test_bad_models(kwargs, error):
    run = fluxcal.simulate(seed=4)
    with pytest.raises(error):
        fluxcal.fit(run.samples, **kwargs)


@pytest.mark.parametrize("model", ["diagonal", "offsets", "auto"])
def test_the_cli_gives_the_same_file(cli, tmp_path, model):
    raw = planar(2) if model == "auto" else fluxcal.simulate(seed=6, count=200).samples
    path = tmp_path / "s.csv"
    path.write_text("bx,by,bz\n" + "".join(",".join(repr(float(v)) for v in row) + "\n"
                                          for row in raw))
    cli_text = run_cli(cli, "fit", str(path), "--json", "--field", "50000", "--model",
                       model).stdout
    cal = fit(raw, field=50000, model=model)
    cal.input = str(path)
    assert cal.to_json() == cli_text
    assert fluxcal.Calibration.from_json(cli_text).to_json() == cli_text


def test_the_comparison_and_the_screening_reach_python():
    run = fluxcal.simulate(seed=5, count=600)
    clipped = run.samples.copy()
    clipped[:, 2] = np.clip(clipped[:, 2], -35000, 35000)
    with pytest.warns(fluxcal.CalibrationWarning, match="saturated"):
        cal = fluxcal.fit(clipped, field=50000, model="auto")
    screened = cal.screened
    assert screened["saturated"] == screened["saturated_axis"][2] > 100
    assert screened["saturation_high_nT"][2] == 35000.0 and not screened["kept"]
    assert cal.model_selection[0]["model"] == cal.model or cal.model is None
    assert cal.model_selection[0]["criterion"] == 0.0
    assert len(cal.model_selection) == 6
    assert set(cal.halves) == {"difference", "sigmas"}
    again = fluxcal.Calibration.from_json(cal.to_json())
    assert again.model_selection == cal.model_selection and again.screened == screened
