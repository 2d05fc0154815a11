# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.igrf: IGRF-14 through the library, the dates it takes, and a fit
whose constant field it gives (the model's uncertainty in the scale factors,
the place and date in the calibration)."""
from __future__ import annotations

import csv
import datetime
import warnings

import fluxcal
import numpy as np
import pytest
from conftest import SOURCE_DIR


def reference_rows():
    with open(SOURCE_DIR / "tests" / "data" / "igrf14_reference.csv") as f:
        rows = [line for line in f if not line.startswith("#")]
    return list(csv.DictReader(rows))


def test_matches_the_independent_reference():
    rows = reference_rows()
    assert len(rows) >= 400
    worst = 0.0
    for row in rows[::7]:
        field = fluxcal.igrf(float(row["lat"]), float(row["lon"]), float(row["alt_km"]),
                             row["date"])
        got = np.array([field.north_nT, field.east_nT, field.down_nT, field.total_nT])
        want = np.array([float(row[k]) for k in ("x", "y", "z", "f")])
        worst = max(worst, float(np.abs(got - want).max()))
    assert worst < 0.5  # the target is 1 nT; the C test holds the epochs to 0.01


def test_dates_in_every_form_agree():
    by_text = fluxcal.igrf(45.0, 7.0, 0.2, "2024-02-29")
    by_date = fluxcal.igrf(45.0, 7.0, 0.2, datetime.date(2024, 2, 29))
    by_year = fluxcal.igrf(45.0, 7.0, 0.2, 2024 + 59 / 366)
    assert by_text.total_nT == by_date.total_nT
    assert by_year.total_nT == pytest.approx(by_text.total_nT, abs=1e-9)
    assert by_text.date == "2024-02-29" and by_year.date is None
    assert fluxcal.decimal_year(datetime.date(2025, 1, 1)) == 2025.0
    today = fluxcal.igrf(45.0, 7.0)
    assert today.date_source == "today"
    assert today.date == datetime.datetime.now(datetime.timezone.utc).date().isoformat()


@pytest.mark.parametrize("args,error", [
    ((91.0, 0.0), fluxcal.InvalidArgumentError),
    ((0.0, 0.0, -1001.0), fluxcal.InvalidArgumentError),
    ((0.0, 0.0, 0.0, 1899.5), fluxcal.InvalidArgumentError),
    ((0.0, 0.0, 0.0, "2031-01-01"), fluxcal.InvalidArgumentError),
    ((0.0, 0.0, 0.0, "2025-02-29"), ValueError),
    ((0.0, 0.0, 0.0, "1st May"), ValueError),
    ((float("nan"), 0.0), fluxcal.NonFiniteError),
    (("52", 0.0), TypeError),
    ((0.0, 0.0, 0.0, [2025]), TypeError),
])
def test_refuses_what_it_does_not_model(args, error):
    with pytest.raises(error):
        fluxcal.igrf(*args)


def fit(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        return fluxcal.fit(*args, **kwargs)


def test_the_model_uncertainty_reaches_the_scale_factors():
    run = fluxcal.simulate(seed=5, count=300)
    exact = fit(run.samples, field=50000)
    field = fluxcal.igrf(52.52, 13.405, 0.034, "2026-06-20")
    modelled = fit(run.samples, field=field)
    share = field.sigma_nT / field.total_nT
    scale = modelled.scale
    # sigma^2 = the fit's own + (share k)^2, for each of the three together
    expected = np.sqrt(exact.stddev["scale"] ** 2 + (share * scale) ** 2)
    assert np.allclose(modelled.stddev["scale"], expected, rtol=0.02)
    # the three scale factors move together: correlation near 1
    cov = modelled.covariance[3:6, 3:6]
    corr = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    assert corr.min() > 0.99
    assert modelled.field_model == {
        "model": "IGRF-14", "latitude_deg": field.latitude_deg,
        "longitude_deg": field.longitude_deg, "altitude_km": field.altitude_km,
        "decimal_year": field.decimal_year, "date": field.date, "date_source": "given"}
    assert modelled.field_model["model"] == "IGRF-14"
    back = fluxcal.Calibration.from_json(modelled.to_json())
    assert back.field_model == modelled.field_model


def test_field_sigma_holds_on_a_field_that_is_off():
    """Fitted to a field off by e ~ N(0, s), the scale errors divided by
    their stated sigma have unit RMS over many runs: the uncertainty holds."""
    rng = np.random.default_rng(1)
    ratios = []
    for seed in range(60):
        run = fluxcal.simulate(seed=100 + seed, count=200)
        given = 50000.0 + rng.normal(0.0, 150.0)
        cal = fit(run.samples, field=given, field_sigma=150.0)
        truth = np.array(run.truth.scale)
        ratios.extend((cal.scale - truth) / cal.stddev["scale"])
    rms = float(np.sqrt(np.mean(np.square(ratios))))
    assert 0.75 < rms < 1.3, rms
    without = fit(fluxcal.simulate(seed=100, count=200).samples, field=50150.0)
    assert without.field_model is None


def test_field_sigma_needs_a_field():
    run = fluxcal.simulate(seed=5)
    with pytest.raises(ValueError, match="field_sigma"):
        fluxcal.fit(run.samples, field_sigma=10)
    with pytest.raises(ValueError, match="field_sigma"):
        fluxcal.fit(run.samples, field=50000, field_sigma=-1)
