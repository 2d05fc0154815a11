# SPDX-License-Identifier: GPL-3.0-or-later
"""fit(method="ekf") where the paper's filter alone was confidently wrong:
MEMS-class offsets and scales, a hand-turned walk of attitudes, a noisy
stream; the online filter must land with the batch fit, with honest
1-sigma values, and say what it refused."""
from __future__ import annotations

import re
import warnings

import fluxcal
import numpy as np
import pytest


def sigmas(cal):
    sd = cal.stddev
    return np.concatenate([sd["bias_nT"], sd["scale"], sd["nonorthogonality_deg"]])


def mems(seed, count=400):
    rng = np.random.default_rng(seed)
    return fluxcal.simulate(seed=seed, count=count, noise=5.0,
                            bias=rng.uniform(-2000, 2000, 3), scale=1 + rng.uniform(-0.05, 0.05, 3),
                            nonorth_deg=rng.uniform(-1, 1, 3))


def hand_turned(seed, count=800):
    """A smooth walk of the field direction, as a sensor turned by hand."""
    rng = np.random.default_rng(seed)
    direction, velocity, field = rng.normal(size=3), np.zeros(3), []
    direction /= np.linalg.norm(direction)
    for _ in range(count):
        velocity = 0.9 * velocity + 0.3 * (6 / np.sqrt(count)) * rng.normal(size=3)
        velocity -= velocity.dot(direction) * direction
        direction = direction + velocity
        direction /= np.linalg.norm(direction)
        field.append(50000 * direction)
    truth = fluxcal.Parameters(bias_nT=rng.uniform(-1500, 1500, 3),
                               scale=1 + rng.uniform(-0.03, 0.03, 3),
                               nonorthogonality_deg=rng.uniform(-1, 1, 3))
    noisy = np.array(field) + 20.0 * rng.normal(size=(count, 3))
    return truth, truth.forward(noisy)


def test_mems_class_sensor_lands_with_the_batch_fit():
    z = []
    for seed in range(1, 21):
        run = mems(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # clean data: no warning at all
            ekf = fluxcal.fit(run.samples, field=50000, method="ekf")
            batch = fluxcal.fit(run.samples, field=50000)
        assert ekf.residual_rms_nT <= 1.05 * batch.residual_rms_nT
        assert abs(ekf.sigma_nT - 5.0) < 0.6
        z.append((ekf.parameters.vector - run.truth.vector) / sigmas(ekf))
    z = np.array(z)
    assert np.abs(z).max() < 5.0
    assert 0.75 < np.sqrt((z ** 2).mean()) < 1.3


def test_hand_turned_walk():
    z = []
    for seed in range(1, 11):
        truth, samples = hand_turned(seed)
        ekf = fluxcal.fit(samples, field=50000, method="ekf")
        batch = fluxcal.fit(samples, field=50000)
        assert ekf.residual_rms_nT <= 1.1 * batch.residual_rms_nT
        z.append((ekf.parameters.vector - truth.vector) / sigmas(ekf))
    assert 0.7 < np.sqrt((np.array(z) ** 2).mean()) < 1.4


def test_a_hostile_stream_is_refused_sample_by_sample():
    run = mems(3, count=600)
    samples = run.samples.copy()
    samples[::50, 0] = np.nan
    # (each its own value: twelve equal ones at the x extreme would be a saturated axis)
    samples[25::50] = np.outer(3e7 + np.arange(12.0), [1.0, 0.0, 0.0])
    # 24 refused, and perhaps a neighbour of a wild reading whose residual
    # is beyond 2 sigma: the pipeline's re-run leaves out what the batch fit
    # would set aside (calibrate.h)
    with pytest.warns(fluxcal.CalibrationWarning, match="refused 2[4-6] of 600"):
        ekf = fluxcal.fit(samples, field=50000, method="ekf")
    assert re.search("refused 2[4-6] of 600", ekf.warnings[0])
    assert ekf.outliers.tolist() == list(range(25, 600, 50))
    clean = fluxcal.fit(np.delete(run.samples, np.r_[0:600:50, 25:600:50], axis=0),
                        field=50000, method="ekf")
    assert np.all(np.abs(ekf.parameters.vector - clean.parameters.vector) < 3 * sigmas(clean))
    with pytest.raises(fluxcal.NonFiniteError):
        fluxcal.fit(samples, field=50000)  # the batch fit takes all or nothing


def test_the_filter_refuses_what_the_attitudes_do_not_determine():
    angle = np.linspace(0, 6 * np.pi, 600)
    planar = np.stack([50000 * np.cos(angle), 50000 * np.sin(angle), np.zeros_like(angle)], 1)
    samples = fluxcal.Parameters(bias_nT=(300, -200, 100)).forward(planar)
    with pytest.raises(fluxcal.UnobservableError) as caught:
        fluxcal.fit(samples, field=50000, method="ekf")
    assert "bz" in caught.value.parameters or "kz" in caught.value.parameters


def test_a_wrong_sigma_is_said():
    run = mems(5)
    with pytest.warns(fluxcal.CalibrationWarning) as caught:
        fluxcal.fit(run.samples, field=50000, method="ekf", sigma=1.0)
    text = " ".join(str(w.message) for w in caught)
    assert "times the variance its covariance predicts" in text and "above the noise given" in text
