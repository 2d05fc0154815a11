# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.Ekf, the online filter."""
from __future__ import annotations

import json
import threading

import fluxcal
import numpy as np
import pytest
from conftest import dof_widening


def test_one_at_a_time_is_many_at_once():
    run = fluxcal.simulate(seed=41, count=200)
    one, many = fluxcal.Ekf(50000), fluxcal.Ekf(50000)
    for sample in run.samples:
        one.update(sample)
    many.update_many(run.samples)
    assert one.count == many.count == 200
    assert one.parameters == many.parameters
    assert np.array_equal(one.covariance, many.covariance)


def test_the_filter_is_fit_method_ekf():
    run = fluxcal.simulate(seed=42, count=300)
    ekf = fluxcal.Ekf(50000)
    ekf.update_many(run.samples)
    cal = fluxcal.fit(run.samples, field=50000, method="ekf")
    same_but_rounding(ekf.estimate.evaluate(run.samples), cal)


def same_but_rounding(evaluated, fitted, noise_given=False):
    """The same file, but for the residual: evaluate corrects with the angles
    as the file holds them (degrees, read back), the fit with its own; and
    for the uncertainty, which the calibration widens for its degrees of
    freedom and, where the estimate moves with the stretch of the readings
    it comes from, for that (calibrate.h), while the filter's estimate is the
    bare one."""
    a, b = json.loads(evaluated.to_json()), json.loads(fitted.to_json())
    assert a.pop("residual_rms_nT") == pytest.approx(b.pop("residual_rms_nT"), rel=1e-12)
    factor = 1.0 if noise_given else dof_widening(a["samples"] - 9)
    widening = b.pop("correlation_widening")
    for key in ("bias_nT", "scale", "nonorthogonality_deg"):
        ratio = np.array(b["stddev"][key]) / (factor * np.array(a["stddev"][key]))
        assert np.all(ratio > 1 - 1e-9) and np.all(ratio < widening * (1 + 1e-9))
    if widening == 1.0:
        assert np.allclose(np.array(b["covariance"]), factor ** 2 * np.array(a["covariance"]),
                           rtol=1e-9, atol=0)
    for doc in (a, b):
        doc.pop("stddev")
        doc.pop("covariance")
    # the fit says what it found beyond the filter's gate: nothing, here
    assert b.pop("outliers_count") == 0 and b.pop("outliers") == []
    assert b.pop("outlier_limit_nT") > 0 and b.pop("outlier_run_limit_nT") > 0
    # the halves in time are the fit's judgement of its readings, not a figure on them
    assert set(b.pop("halves")) == {"difference", "sigmas"}
    assert a == b


def test_converges_within_its_uncertainty():
    run = fluxcal.simulate(seed=43, count=500)
    ekf = fluxcal.Ekf(50000)
    start = np.sqrt(np.diagonal(ekf.covariance))
    ekf.update_many(run.samples)
    sd = np.sqrt(np.diagonal(ekf.covariance))
    assert np.all(sd < start)
    assert np.all(np.abs(ekf.parameters.vector - run.truth.vector) < 5 * sd)
    est = ekf.estimate
    assert est.method == "ekf" and est.reference == "constant" and est.samples == 500
    assert est.residual_rms_nT is None and est.coverage is None


def test_default_prior_in_degrees():
    sd = np.sqrt(np.diagonal(fluxcal.Ekf(50000).covariance))
    assert np.allclose(sd, [1000] * 3 + [0.05] * 3 + [np.degrees(0.05)] * 3, rtol=1e-12)


def test_per_sample_reference():
    run = fluxcal.simulate(seed=44, count=400, ref=0.1, drift=1000)
    ekf = fluxcal.Ekf(noise=1.0, estimate_noise=False)
    with pytest.raises(ValueError, match="reference"):
        ekf.update(run.samples[0])
    with pytest.raises(ValueError, match="reference"):
        ekf.update_many(run.samples)
    ekf.update_many(run.samples[:200], run.reference[:200])
    for sample, ref in zip(run.samples[200:], run.reference[200:]):
        ekf.update(sample, ref)
    est = ekf.estimate
    assert est.reference == "column"
    assert est.field_nT == pytest.approx(run.reference.mean(), rel=1e-12)
    cal = fluxcal.fit(run.samples, reference=run.reference, method="ekf", sigma=1.0)
    same_but_rounding(est.evaluate(run.samples, run.reference), cal, noise_given=True)


def test_bad_samples_are_refused_and_counted():
    run = fluxcal.simulate(seed=45, count=300, bias=(3000, -2000, 40000))
    samples = run.samples.copy()
    samples[30, 1] = np.nan
    samples[120] = [1e300, 0.0, 0.0]
    samples[200] = [2e6, -3e6, 1e5]
    ekf = fluxcal.Ekf(50000)
    ekf.update_many(samples)
    stats = ekf.stats
    # 1e300 overflows on the way (refused as numerical), 2e6 is beyond the gate
    assert ekf.count == 297 and stats["refused"] == 3 and stats["gated"] == 1
    assert stats["stage"] == "paper" and 0 < stats["handover"] < 100
    assert abs(stats["sigma_nT"] - 1.0) < 0.15
    est = ekf.estimate
    assert np.all(np.abs(est.bias_nT - (3000, -2000, 40000)) < 5 * est.stddev["bias_nT"])
    before = ekf.parameters
    with pytest.raises(fluxcal.NonFiniteError):
        ekf.update([np.inf, 0.0, 0.0])
    with pytest.raises(fluxcal.GatedError):
        ekf.update([1e6, 0.0, 0.0])
    assert ekf.parameters == before and ekf.stats["refused"] == 5


def test_the_paper_filter_from_a_given_start():
    run = fluxcal.simulate(seed=46, count=400)
    seeded = fluxcal.Ekf(50000, initial=fluxcal.fit(run.samples[:80], field=50000))
    seeded.update_many(run.samples[80:])
    assert seeded.stats["stage"] == "paper" and seeded.stats["handover"] == 0


def test_prior_options():
    start = fluxcal.Parameters(bias_nT=(100, 0, 0))
    ekf = fluxcal.Ekf(50000, initial=start, noise=(1, 2, 3),
                      initial_stddev=[10] * 3 + [0.01] * 3 + [0.5] * 3)
    assert ekf.parameters == start
    assert np.allclose(np.sqrt(np.diagonal(ekf.covariance)), [10] * 3 + [0.01] * 3 + [0.5] * 3)
    prior = np.diag([4.0] * 3 + [1e-4] * 3 + [0.25] * 3)
    assert np.allclose(fluxcal.Ekf(50000, initial_covariance=prior).covariance, prior,
                       rtol=1e-12)
    with pytest.raises(ValueError, match=r"shape \(9, 9\)"):
        fluxcal.Ekf(50000, initial_covariance=np.eye(3))
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        fluxcal.Ekf(50000, initial_stddev=[1, 2])
    with pytest.raises(TypeError, match="initial"):
        fluxcal.Ekf(50000, initial=(0, 0, 0))
    with pytest.raises(fluxcal.InvalidArgumentError):
        fluxcal.Ekf(50000, noise=-1)


def test_forgetting_tracks_a_change():
    before = fluxcal.simulate(seed=46, count=1500)
    after = fluxcal.simulate(seed=47, count=1500, bias=(80, 26, 81))
    plain, forgetful = fluxcal.Ekf(50000), fluxcal.Ekf(50000, forgetting=0.99)
    for ekf in (plain, forgetful):
        ekf.update_many(before.samples)
        ekf.update_many(after.samples)
    assert abs(forgetful.parameters.bias_nT[0] - 80) < abs(plain.parameters.bias_nT[0] - 80)


def test_one_filter_shared_by_threads():
    run = fluxcal.simulate(seed=48, count=4000)
    ekf = fluxcal.Ekf(50000)
    chunks = np.array_split(run.samples, 40)
    threads = [threading.Thread(target=lambda c=c: ekf.update_many(c)) for c in chunks]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert ekf.count == 4000
    assert np.all(np.isfinite(ekf.covariance))
