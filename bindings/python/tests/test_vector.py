# SPDX-License-Identifier: GPL-3.0-or-later
"""fit(reference_vectors=...): the vector calibration against a coil
facility's applied fields, its rotation, apply in the reference frame, its
refusals, and the CLI's file for a file with ref_x, ref_y, ref_z columns."""
from __future__ import annotations

import math
import warnings

import fluxcal
import numpy as np
import pytest
from conftest import read_samples, run_cli

MOUNT_DEG = (2.0, -1.0, 30.0)


def rotation(roll, pitch, yaw):
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def coil(count=150, seed=1, noise=1.0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    applied = d * rng.uniform(20000, 80000, (count, 1))
    r = rotation(*np.radians(MOUNT_DEG))
    truth = fluxcal.Parameters((53, 26, 81), (1.002, 1.001, 0.998), (0.15, 0.08, -0.03))
    raw = truth.forward(applied @ r.T + rng.normal(0, noise, applied.shape))
    return raw, applied, truth


def test_recovers_the_sensor_and_its_mounting():
    raw, applied, truth = coil()
    cal = fluxcal.fit(raw, reference_vectors=applied)
    assert cal.reference == "vector" and cal.method == "vector"
    for got, want, sd in ((cal.bias_nT, truth.bias_nT, cal.stddev["bias_nT"]),
                          (cal.scale, truth.scale, cal.stddev["scale"]),
                          (cal.rotation_deg, MOUNT_DEG, cal.rotation_stddev_deg)):
        assert np.all(np.abs(np.asarray(got) - np.asarray(want)) < 5 * np.asarray(sd))
    corrected = cal.apply(raw)  # in the reference frame
    assert np.sqrt(np.mean(np.sum((corrected - applied) ** 2, axis=1))) < 2.5
    back = fluxcal.Calibration.from_json(cal.to_json())
    assert np.array_equal(back.rotation, cal.rotation)
    assert np.array_equal(back.apply(raw), corrected)


def test_refusals():
    raw, applied, _ = coil()
    flat = applied.copy()
    flat[:, 2] = 0.0
    with pytest.raises(fluxcal.UnobservableError, match="do not span space"):
        fluxcal.fit(raw, reference_vectors=flat)
    mirrored = raw.copy()
    mirrored[:, 1] *= -1
    with pytest.raises(fluxcal.BadParamsError):
        fluxcal.fit(mirrored, reference_vectors=applied)
    with pytest.raises(ValueError, match="vector calibration"):
        fluxcal.fit(raw, reference_vectors=applied, field=50000)
    with pytest.raises(ValueError):
        fluxcal.fit(raw, reference_vectors=applied[:10])


def test_a_spike_is_set_aside():
    raw, applied, _ = coil(seed=3)
    raw[40, 0] += 2000.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        cal = fluxcal.fit(raw, reference_vectors=applied)
    assert cal.outliers.tolist() == [40]


def test_the_cli_gives_the_same_file(cli, tmp_path):
    raw, applied, _ = coil(count=120, seed=5)
    path = tmp_path / "coil.csv"
    path.write_text("bx,by,bz,ref_x,ref_y,ref_z\n" + "".join(
        ",".join(repr(float(v)) for v in (*a, *b)) + "\n" for a, b in zip(raw, applied)))
    cli_text = run_cli(cli, "fit", str(path), "--json").stdout
    cal = fluxcal.fit(raw, reference_vectors=applied)
    cal.input = str(path)
    assert cal.to_json() == cli_text
    run_cli(cli, "fit", str(path), "--output", str(tmp_path / "c.json"))
    run_cli(cli, "apply", str(path), "--cal", str(tmp_path / "c.json"), "--output",
            str(tmp_path / "out.csv"))
    assert np.array_equal(read_samples(tmp_path / "out.csv")[0], cal.apply(raw))


def _attitude_run(seed, n=400):
    """Readings of Table 1's sensor mounted at roll 2, pitch -1.5, yaw 3 deg in
    an aircraft (roll +-30, pitch -5..10 deg, all headings), 1 nT noise."""
    rng = np.random.default_rng(seed)
    rpy = np.column_stack([rng.uniform(-30, 30, n), rng.uniform(-5, 10, n), rng.uniform(0, 360, n)])
    ned = np.array([17000.0, 1200.0, 46000.0])

    def rot(r, p, y):
        r, p, y = np.radians([r, p, y])
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                         [-sp, cp * sr, cp * cr]])
    mount = rot(2.0, -1.5, 3.0)
    body = np.array([rot(*a).T @ ned for a in rpy])
    truth = fluxcal.Parameters.paper_table1()
    raw = truth.forward(body @ mount.T + rng.normal(0, 1, (n, 3)))
    return raw, rpy, ned, truth


def test_attitude_aided_fit_finds_the_mounting():
    """fit(attitude=, field_ned=): the library's attitude-aided vector
    calibration, the same from Euler angles as from their quaternions."""
    raw, rpy, ned, truth = _attitude_run(4)
    cal = fluxcal.fit(raw, attitude=rpy, field_ned=ned)
    assert cal.reference == "attitude" and cal.kind == "vector"
    assert np.all(np.abs(cal.rotation_deg - [2.0, -1.5, 3.0]) < 4 * cal.rotation_stddev_deg)
    assert np.all(np.abs(cal.bias_nT - truth.bias_nT) < 4 * cal.stddev["bias_nT"])
    q = np.empty((len(rpy), 4))
    assert fluxcal._native.lib.fluxcal_quaternions_from_euler_deg(
        len(rpy), fluxcal._arrays.address(np.ascontiguousarray(rpy)),
        fluxcal._arrays.address(q)) == 0
    again = fluxcal.fit(raw, attitude=q, field_ned=ned)
    assert np.array_equal(again.rotation, cal.rotation)
    # the file keeps it
    back = fluxcal.Calibration.from_json(cal.to_json())
    assert back.reference == "attitude" and np.array_equal(back.rotation, cal.rotation)


def test_attitude_refusals():
    raw, rpy, ned, _ = _attitude_run(5, 100)
    with pytest.raises(ValueError, match="field's vector in NED"):
        fluxcal.fit(raw, attitude=rpy)
    with pytest.raises(ValueError, match="give one"):
        fluxcal.fit(raw, attitude=rpy, field_ned=ned, field=50000)
    with pytest.raises(ValueError, match="shape"):
        fluxcal.fit(raw, attitude=rpy[:, :2], field_ned=ned)
    bad = rpy.copy()
    bad[3, 1] = 95.0
    with pytest.raises(ValueError, match="roll, pitch, yaw"):
        fluxcal.fit(raw, attitude=bad, field_ned=ned)
    with pytest.raises(ValueError, match="give the attitude too"):
        fluxcal.fit(raw, field=50000, field_ned=ned)


def test_a_simulated_aircraft_gives_its_mounting():
    run = fluxcal.simulate(vehicle="aircraft", mount_deg=(2.0, -1.5, 93.0), count=3000, seed=4)
    assert run.attitude.shape == (3000, 4) and run.gyro_rad_s.shape == (3000, 3)
    assert np.allclose(np.linalg.norm(run.accel_m_s2, axis=1), 9.80665, atol=0.1)
    cal = fluxcal.fit(run.samples, attitude=run.attitude, field_ned=run.field_ned_nT[0])
    assert cal.reference == "attitude"
    z = (cal.rotation_deg - (2.0, -1.5, 93.0)) / cal.rotation_stddev_deg
    assert np.all(np.abs(z) < 4), z
    # without a vehicle there is no attitude, and its options are refused
    assert fluxcal.simulate(count=5).attitude is None
    with pytest.raises(ValueError, match="vehicle="):
        fluxcal.simulate(mount_deg=(0, 0, 90))
    with pytest.raises(ValueError, match="aircraft"):
        fluxcal.simulate(vehicle="boat")


def test_a_lag_behind_the_attitude_is_found():
    run = fluxcal.simulate(vehicle="aircraft", mount_deg=(2.0, -1.5, 93.0), count=1500, seed=6,
                           lag=0.17)
    given = dict(attitude=run.attitude, field_ned=run.field_ned_nT[0], times=run.t_s)
    with pytest.warns(fluxcal.CalibrationWarning, match="lag the attitude by 0.17"):
        unfitted = fluxcal.fit(run.samples, **given)
    assert unfitted.lag["suspected"]
    cal = fluxcal.fit(run.samples, estimate_lag=True, **given)
    assert abs(cal.lag["s"] - 0.17) < 0.01 and cal.lag["estimated"]
    assert abs(cal.lag["s"] - 0.17) < 4 * cal.lag["stddev_s"]
    assert fluxcal.Calibration.from_json(cal.to_json()).lag == cal.lag
    with pytest.raises(ValueError, match="give the attitude"):
        fluxcal.fit(run.samples, field=50000, times=run.t_s, estimate_lag=True)
    with pytest.raises(TypeError, match="estimate_lag"):
        fluxcal.fit(run.samples, estimate_lag="yes", **given)


def test_an_accelerometer_is_aligned():
    run = fluxcal.simulate(vehicle="tumble", mount_deg=(2.0, -1.5, 93.0), count=1500, seed=8,
                           accel_mount_deg=(0.0, 0.0, 0.0))
    cal = fluxcal.fit(run.samples, field=50000, accel=run.accel_m_s2)
    a = cal.accelerometer
    # the accelerometer sits in the body frame: the rotation is the mounting
    z = (np.array(a["rotation_deg"]) - (2.0, -1.5, 93.0)) / np.array(a["rotation_stddev_deg"])
    assert np.all(np.abs(z) < 4), z
    assert abs(a["dip_deg"] - 60.0) < 4 * a["dip_stddev_deg"]
    assert fluxcal.Calibration.from_json(cal.to_json()).accelerometer == a
    level = np.tile([0.0, 0.0, 9.8], (1500, 1))
    with pytest.raises(fluxcal.UnobservableError, match="too few directions"):
        fluxcal.fit(run.samples, field=50000, accel=level)
    with pytest.raises(ValueError, match="accel must have"):
        fluxcal.fit(run.samples, field=50000, accel=level[:10])


def _two_sensors(seed):
    """A second magnetometer beside the first: turned by 90 deg about z, its
    own bias and scale factors, its own noise."""
    run = fluxcal.simulate(seed=seed, count=600)
    truth2 = fluxcal.Parameters((10.0, -40.0, 25.0), (0.999, 1.003, 1.001), (0.05, -0.02, 0.1))
    turned = run.true_nT @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).T
    rng = np.random.default_rng(seed)
    return run, truth2.forward(turned + rng.normal(0.0, 1.0, turned.shape))


def test_two_magnetometers_into_one_frame():
    run, raw2 = _two_sensors(11)
    first = fluxcal.fit(run.samples, field=50000)
    second = fluxcal.fit(raw2, against=(first, run.samples))
    assert second.reference == "sensor" and second.kind == "vector"
    assert abs(second.rotation_deg[2] - 90.0) < 0.05
    both = second.apply(raw2) - first.apply(run.samples)
    assert np.sqrt(np.mean(np.sum(both ** 2, axis=1))) < 5.0
    c = second.consistency
    assert c["angle_max_deg"] < 0.05 and not any("disagree" in w for w in second.warnings)
    # a motor's field beside the second for a few readings: set aside by the fit, but the
    # two disagree there beyond what the autopilots arm with, and it says so
    disturbed = raw2.copy()
    disturbed[100:106] = -raw2[100:106]
    with pytest.warns(fluxcal.CalibrationWarning, match="disagree after the alignment"):
        fluxcal.fit(disturbed, against=(first, run.samples))
    with pytest.raises(ValueError, match="another sensor's field is the reference"):
        fluxcal.fit(raw2, field=50000, against=(first, run.samples))


def test_a_gyro_calibrates_without_a_field_model():
    run = fluxcal.simulate(vehicle="tumble", mount_deg=(1.7, -1.1, 2.9), count=1200, seed=4)
    bias = np.array([0.01, -0.005, 0.002])
    rates = run.gyro_rad_s + bias
    cal = fluxcal.fit(run.samples, field=50000, times=run.t_s, gyro=rates)
    assert cal.method == "gyro" and cal.kind == "vector"
    z = (np.array(cal.rotation_deg) - (1.7, -1.1, 2.9)) / np.array(cal.rotation_stddev_deg)
    assert np.all(np.abs(z) < 4), z
    zb = (np.array(cal.gyro_bias["rad_s"]) - bias) / np.array(cal.gyro_bias["stddev_rad_s"])
    assert np.all(np.abs(zb) < 4), zb
    assert fluxcal.Calibration.from_json(cal.to_json()).method == "gyro"
    with pytest.raises(ValueError, match="give them"):
        fluxcal.fit(run.samples, field=50000, gyro=rates)
    with pytest.raises(ValueError, match="gyro must have"):
        fluxcal.fit(run.samples, field=50000, times=run.t_s, gyro=rates[:10])


def test_an_attitude_log_is_joined_by_time():
    run = fluxcal.simulate(vehicle="aircraft", mount_deg=(2.0, -1.5, 3.0), count=1500, seed=6)
    ned = run.field_ned_nT[0]
    inside = slice(100, 1400)
    log = (run.t_s[inside] + 250.0, run.attitude[inside])
    cal = fluxcal.fit(run.samples, times=run.t_s, field_ned=ned, attitude_log=log,
                      attitude_offset=-250.0, attitude_log_name="ins.csv")
    z = (np.array(cal.rotation_deg) - (2.0, -1.5, 3.0)) / np.array(cal.rotation_stddev_deg)
    assert np.all(np.abs(z) < 4), z
    assert cal.attitude_log["file"] == "ins.csv" and cal.attitude_log["dropped"] == 200
    with pytest.raises(fluxcal.TooFewSamplesError, match="lie within the attitude log"):
        fluxcal.fit(run.samples, times=run.t_s, field_ned=ned, attitude_log=log)
    with pytest.raises(ValueError, match="not both"):
        fluxcal.fit(run.samples, times=run.t_s, field_ned=ned, attitude_log=log,
                    attitude=run.attitude, attitude_offset=-250.0)


def test_the_simulator_carries_a_second_magnetometer():
    run = fluxcal.simulate(vehicle="aircraft", mount_deg=(2.0, -1.5, 3.0), count=1500, seed=3,
                           second=True, second_mount_deg=(180.0, 0.0, -90.0))
    alone = fluxcal.simulate(vehicle="aircraft", mount_deg=(2.0, -1.5, 3.0), count=1500, seed=3)
    assert np.array_equal(run.samples, alone.samples) and alone.samples2 is None
    first = fluxcal.fit(run.samples, attitude=run.attitude, field_ned=run.field_ned_nT[0])
    second = fluxcal.fit(run.samples2, against=(first, run.samples))
    z = (np.array(second.rotation_deg) - (180.0, 0.0, -90.0)) / np.array(
        second.rotation_stddev_deg)
    z[0] = (second.rotation_deg[0] % 360 - 180.0) / second.rotation_stddev_deg[0]
    assert np.all(np.abs(z) < 4), z
    truth = np.array(run.truth2.bias_nT)
    assert np.all(np.abs(second.bias_nT - truth) < 4 * second.stddev["bias_nT"])
    with pytest.raises(TypeError, match="second"):
        fluxcal.simulate(vehicle="tumble", second="yes")


def test_a_second_magnetometer_from_its_own_recording():
    both = fluxcal.simulate(vehicle="tumble", count=2000, seed=21, second=True,
                            second_mount_deg=(0.0, 0.0, 90.0))
    fast = fluxcal.simulate(vehicle="tumble", count=4000, seed=21, rate=25)
    first = fluxcal.fit(fast.samples, field=50000)
    cal = fluxcal.fit(both.samples2, times=both.t_s, against=(first, fast.samples),
                      against_times=fast.t_s + 50.0, against_offset=-50.0,
                      against_name="first.csv")
    z = (np.array(cal.rotation_deg) - (0.0, 0.0, 90.0)) / np.array(cal.rotation_stddev_deg)
    assert np.all(np.abs(z) < 5), z
    assert cal.against_log["file"] == "first.csv" and 400 <= cal.against_log["dropped"] <= 401
    with pytest.raises(ValueError, match="times"):
        fluxcal.fit(both.samples2, against=(first, fast.samples), against_times=fast.t_s)


def test_the_field_in_ned_as_the_cli_gives_it(tmp_path):
    run = fluxcal.simulate(vehicle="aircraft", mount_deg=(2.0, -1.5, 3.0), count=1500, seed=9)
    ned = run.field_ned_nT[0]
    cal = fluxcal.fit(run.samples, attitude=run.attitude, field_ned=ned)
    out = cal.to_ned(cal.apply(run.samples), run.attitude)
    assert np.sqrt(np.mean((out - ned) ** 2)) < 3.0
    inside = slice(100, 1400)
    log = (run.t_s[inside] + 250.0, run.attitude[inside])
    joined = fluxcal.fit(run.samples, times=run.t_s, field_ned=ned, attitude_log=log,
                         attitude_offset=-250.0)
    out = joined.to_ned(joined.apply(run.samples), times=run.t_s, attitude_log=log)
    covered = ~np.isnan(out[:, 0])
    assert covered.sum() == 1300 - 1 or covered.sum() == 1300
    assert np.sqrt(np.mean((out[covered] - ned) ** 2)) < 3.0
    with pytest.raises(ValueError, match="give one"):
        cal.to_ned(cal.apply(run.samples))
    plain = fluxcal.fit(run.samples, field=50000)
    with pytest.raises(ValueError, match="to_ned"):
        plain.to_ned(plain.apply(run.samples), run.attitude)
