# SPDX-License-Identifier: GPL-3.0-or-later
"""fit recovers known parameters from simulated readings, within bounds
set by the noise: the errors, in units of the 1-sigma fit reports, must
look like draws of a unit normal."""
from __future__ import annotations

import warnings

import fluxcal
import numpy as np
import pytest

SEEDS = range(1, 41)


def truth_vector(run: fluxcal.Simulation) -> np.ndarray:
    return run.truth.vector


def estimate_vector(cal: fluxcal.Calibration) -> np.ndarray:
    return cal.parameters.vector


def sigmas(cal: fluxcal.Calibration) -> np.ndarray:
    sd = cal.stddev
    return np.concatenate([sd["bias_nT"], sd["scale"], sd["nonorthogonality_deg"]])


@pytest.mark.parametrize("method", ["batch", "ekf"])
def test_errors_are_as_large_as_the_reported_uncertainty(method):
    z = []
    for seed in SEEDS:
        run = fluxcal.simulate(seed=seed)
        cal = fluxcal.fit(run.samples, field=50000, method=method)
        z.append((estimate_vector(cal) - truth_vector(run)) / sigmas(cal))
    z = np.array(z)
    assert np.abs(z).max() < 5.0
    # 40 draws of z^2 per parameter: mean 1, standard error 0.22.
    mean_square = (z ** 2).mean(axis=0)
    assert mean_square.min() > 0.35 and mean_square.max() < 2.2, mean_square


def test_paper_figures():
    run = fluxcal.simulate(seed=1)
    cal = fluxcal.fit(run.samples, field=50000)
    assert cal.method == "batch" and cal.reference == "constant" and cal.field_nT == 50000
    assert cal.samples == 80
    assert np.abs(cal.bias_nT - run.truth.bias_nT).max() < 2.0  # paper: 4.06 nT
    assert cal.raw_rms_nT > 50 and cal.residual_rms_nT < 2.0
    assert cal.stop in ("small step", "no improvement") and cal.condition > 1
    assert 0.5 < cal.coverage <= 1.0 and cal.warnings == ()


def test_covariance_and_stddev_agree_in_file_units():
    cal = fluxcal.fit(fluxcal.simulate(seed=2, count=300).samples, field=50000)
    cov = cal.covariance
    assert cov.shape == (9, 9) and np.array_equal(cov, cov.T)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    assert np.allclose(np.sqrt(np.diagonal(cov)), sigmas(cal), rtol=1e-12)
    # Angles in degrees: the 1-sigma of alpha at 1 nT in 50000 nT is ~1e-3 deg, not ~2e-5 rad.
    assert 1e-4 < cal.stddev["nonorthogonality_deg"][0] < 1e-2


def test_per_sample_reference_follows_a_drifting_field():
    run = fluxcal.simulate(seed=3, count=400, ref=0.1, drift=2000)
    cal = fluxcal.fit(run.samples, reference=run.reference)
    assert cal.reference == "column"
    assert cal.field_nT == pytest.approx(run.reference.mean(), rel=1e-12)
    assert np.all(np.abs(estimate_vector(cal) - truth_vector(run)) < 5 * sigmas(cal))
    # A constant field cannot absorb a 2000 nT drift.
    constant = fluxcal.fit(run.samples, field=50000)
    assert constant.residual_rms_nT > 10 * cal.residual_rms_nT


def test_relative_calibration_says_so():
    run = fluxcal.simulate(seed=4, count=200)
    with pytest.warns(fluxcal.CalibrationWarning, match="relative calibration"):
        cal = fluxcal.fit(run.samples)
    assert cal.reference == "relative" and "relative" in cal.warnings[0]
    ratio = cal.scale / cal.scale[0]
    assert np.allclose(ratio, run.truth.scale / run.truth.scale[0], atol=1e-4)


def test_partial_coverage_is_warned():
    run = fluxcal.simulate(seed=5, count=2000)
    cap = run.samples[run.true_nT[:, 2] > 15000]
    with pytest.warns(fluxcal.CalibrationWarning, match="cover only"):
        cal = fluxcal.fit(cap, field=50000)
    assert cal.coverage < 0.5


def test_sigma_far_below_the_residual_is_warned():
    run = fluxcal.simulate(seed=6, count=200, noise=5)
    with pytest.warns(fluxcal.CalibrationWarning, match="well above the noise given"):
        fluxcal.fit(run.samples, field=50000, sigma=1)


def test_apply_removes_the_errors():
    run = fluxcal.simulate(seed=7, count=500)
    cal = fluxcal.fit(run.samples, field=50000)
    corrected = cal.apply(run.samples)
    assert np.sqrt(((corrected - run.true_nT) ** 2).mean()) < 3.0
    modulus = np.linalg.norm(corrected, axis=1)
    assert np.sqrt(((modulus - 50000) ** 2).mean()) == pytest.approx(cal.residual_rms_nT,
                                                                      rel=1e-9)
    one = cal.apply(run.samples[0])
    assert one.shape == (3,) and np.array_equal(one, corrected[0])


def test_forward_and_correct_are_inverse():
    p = fluxcal.Parameters.paper_table1()
    field = fluxcal.simulate(seed=8, count=50).true_nT
    assert np.allclose(p.correct(p.forward(field)), field, rtol=0, atol=1e-9)
    in_place = p.forward(field)
    assert p.correct(in_place, out=in_place) is in_place
    assert np.allclose(in_place, field, rtol=0, atol=1e-9)


def test_evaluate_on_held_out_readings():
    run = fluxcal.simulate(seed=9, count=400)
    cal = fluxcal.fit(run.samples[::2], field=50000)
    held_out = cal.evaluate(run.samples[1::2])
    assert held_out.samples == 200 and held_out.residual_rms_nT < 2.0
    assert held_out.bias_nT is cal.bias_nT or np.array_equal(held_out.bias_nT, cal.bias_nT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert fluxcal.fit(run.samples, field=50000).warnings == ()
