# SPDX-License-Identifier: GPL-3.0-or-later
"""Calibration.export and affine(): the affine form is the correction, and
every export is fluxcal-cli export's text, byte for byte."""
from __future__ import annotations

import warnings

import fluxcal
import numpy as np
import pytest
from conftest import acquire, read_samples, run_cli

SENSOR = "sim:seed=3,count=300,bias=400/-250/900,scale=1.05/0.96/1.01,nonorth_deg=2/-1.5/3"


@pytest.fixture(scope="module")
def fitted(cli, tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    samples = acquire(cli, folder / "s.csv", SENSOR)
    run_cli(cli, "fit", str(samples), "--field", "50000", "--output", str(folder / "cal.json"))
    return folder, fluxcal.Calibration.load(folder / "cal.json"), read_samples(samples)[0]


def test_affine_form_is_the_correction():
    run = fluxcal.simulate(seed=2, count=50)
    cal = fluxcal.fit(run.samples, field=50000)
    affine = cal.affine()
    by_matrix = (run.samples - affine.offset_nT) @ affine.matrix.T
    assert np.allclose(by_matrix, cal.apply(run.samples), rtol=0, atol=1e-9)
    assert np.allclose(affine.rotation @ affine.symmetric, affine.matrix, rtol=0, atol=1e-15)
    assert np.allclose(affine.rotation.T @ affine.rotation, np.eye(3), rtol=0, atol=1e-15)
    assert np.array_equal(affine.symmetric, affine.symmetric.T)
    assert np.all(np.linalg.eigvalsh(affine.symmetric) > 0)
    assert 0 < affine.rotation_deg < 1  # the simulator's sensor is nearly orthogonal
    with pytest.raises(ValueError):
        affine.matrix[0, 0] = 2.0


CASES = [("ardupilot", [], {}), ("ardupilot", ["--instance", "3"], {"instance": 3}),
         ("px4", [], {}), ("px4", ["--instance", "2", "--system-id", "4"],
                          {"instance": 2, "system_id": 4}),
         ("matlab", [], {}), ("c-header", [], {}), ("c-header", ["--name", "imu_mag"],
                                                    {"name": "imu_mag"}),
         ("json", [], {})]


@pytest.mark.parametrize("fmt,options,kwargs", CASES)
def test_export_is_the_cli_text(cli, fitted, fmt, options, kwargs):
    folder, cal, _ = fitted
    cli_text = run_cli(cli, "export", "--cal", str(folder / "cal.json"), "--format", fmt,
                       *options).stdout
    assert cal.export(fmt, source=str(folder / "cal.json"), **kwargs) == cli_text


def test_export_writes_a_file_whole_and_keeps_an_existing_one(fitted, tmp_path):
    _, cal, _ = fitted
    target = tmp_path / "compass.param"
    text = cal.export("ardupilot", target)
    assert target.read_text(encoding="utf-8") == text
    with pytest.raises(FileExistsError):
        cal.export("px4", target)
    assert target.read_text(encoding="utf-8") == text
    cal.export("px4", target, overwrite=True)
    assert "CAL_MAG0_XOFF" in target.read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compass.param"]


def test_export_refuses_what_the_cli_refuses(fitted):
    _, cal, _ = fitted
    for fmt, kwargs, words in (("mavlink", {}, "must be one of"),
                               ("ardupilot", {"instance": 0}, "from 1 to 3"),
                               ("ardupilot", {"instance": 1.5}, "whole number"),
                               ("px4", {"instance": 4}, "from 0 to 3"),
                               ("px4", {"system_id": 0}, "from 1 to 255"),
                               ("json", {"instance": 1}, "ardupilot and px4 only"),
                               ("matlab", {"system_id": 1}, "px4 only"),
                               ("px4", {"name": "x"}, "c-header only"),
                               ("c-header", {"name": "2nd"}, "not a C identifier"),
                               ("c-header", {"name": "a-b"}, "not a C identifier"),
                               ("c-header", {"name": "n" * 64}, "not a C identifier")):
        with pytest.raises(ValueError, match=words):
            cal.export(fmt, **kwargs)


def test_a_relative_calibration_exports_with_a_warning():
    run = fluxcal.simulate(seed=4, count=200)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        cal = fluxcal.fit(run.samples)
    assert cal.reference == "relative"
    with pytest.warns(fluxcal.CalibrationWarning, match="relative calibration"):
        text = cal.export("matlab")
    assert "expmfs = " in text


