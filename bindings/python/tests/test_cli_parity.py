# SPDX-License-Identifier: GPL-3.0-or-later
"""The binding and fluxcal-cli give the same answers on the same file, and
read each other's calibration files."""
from __future__ import annotations

import json
import re
import warnings

import fluxcal
import numpy as np
import pytest
from conftest import SOURCE_DIR, acquire, dof_widening, read_samples, run_cli


def python_text(cal: fluxcal.Calibration, input_name: str) -> str:
    cal.input = input_name
    return cal.to_json()


def fit_quietly(*args, **kwargs) -> fluxcal.Calibration:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
        return fluxcal.fit(*args, **kwargs)


SIM_CASES = [
    # (device URI, CLI fit options, fit keyword arguments)
    ("sim:seed=3", ["--field", "50000"], {"field": 50000}),
    ("sim:seed=3", [], {}),
    ("sim:seed=3", ["--sigma", "1"], {"sigma": 1}),
    ("sim:seed=4,count=500,noise=3", ["--field", "50000", "--sigma", "1"],
     {"field": 50000, "sigma": 1}),
    ("sim:seed=5,count=300,ref=0.5,drift=200", [], "ref"),
    ("sim:seed=3", ["--method", "ekf", "--field", "50000"], {"method": "ekf", "field": 50000}),
    ("sim:seed=6,count=400,ref=0.2", ["--method", "ekf", "--sigma", "2"],
     {"method": "ekf", "sigma": 2, "use_ref": True}),
    ("sim:seed=8,count=200,bias=30000/-20000/45000,field=48000",
     ["--method", "ekf", "--field", "48000"], {"method": "ekf", "field": 48000}),
]


@pytest.mark.parametrize("uri,options,kwargs", SIM_CASES)
def test_fit_gives_the_cli_file(cli, tmp_path, uri, options, kwargs):
    samples = acquire(cli, tmp_path / "s.csv", uri)
    cli_text = run_cli(cli, "fit", str(samples), "--json", *options).stdout
    raw, ref, _, _ = read_samples(samples)
    if kwargs == "ref":
        kwargs = {"reference": ref}
    elif kwargs.pop("use_ref", False):
        kwargs["reference"] = ref
    cal = fit_quietly(raw, **kwargs)
    assert python_text(cal, str(samples)) == cli_text


@pytest.mark.parametrize("name", ["px4_replay.csv", "sunsided_set2_full_sphere.csv",
                                  "tyrex_calib_mag_Nexus5_d1.csv", "freeimucal_mag_data.csv"])
def test_fit_of_real_recordings_gives_the_cli_file(cli, realdata, name):
    path = realdata / name
    cli_text = run_cli(cli, "fit", str(path), "--json").stdout
    raw, _, _, _ = read_samples(path)
    assert python_text(fit_quietly(raw), str(path)) == cli_text


def test_apply_gives_the_cli_rows(cli, tmp_path):
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=11,count=500")
    run_cli(cli, "fit", str(samples), "--field", "50000", "--output", str(tmp_path / "c.json"))
    run_cli(cli, "apply", str(samples), "--cal", str(tmp_path / "c.json"), "--output",
            str(tmp_path / "out.csv"))
    cli_rows = read_samples(tmp_path / "out.csv")[0]
    raw = read_samples(samples)[0]
    from_fit = fluxcal.fit(raw, field=50000).apply(raw)
    from_file = fluxcal.Calibration.load(tmp_path / "c.json").apply(raw)
    # The CLI prints the shortest text that reads back as the same double;
    # the file's angles are degrees, a trip that may move their last bit.
    assert np.array_equal(from_file, cli_rows)
    assert np.allclose(from_fit, cli_rows, rtol=1e-12, atol=0)


def _kind_samples(cli, kind, path):
    """A sample file fit makes a calibration of that kind from."""
    if kind == "vector":
        from test_vector import coil
        raw, applied, _ = coil(count=120)
        rows = np.hstack([raw, applied])
        path.write_text("bx,by,bz,ref_x,ref_y,ref_z\n" + "".join(
            ",".join(repr(float(v)) for v in row) + "\n" for row in rows))
        return path
    uri = {"sensor": "sim:seed=11,count=300",
           "thermal": "sim:seed=2,count=600,temperature=10/40,bias_tempco=1/-0.6/0.8"}[kind]
    return acquire(cli, path, uri)


@pytest.mark.parametrize("kind", ["sensor", "thermal", "vector"])
def test_every_kind_fit_writes_applies_as_the_cli_does(cli, tmp_path, kind):
    samples = _kind_samples(cli, kind, tmp_path / "s.csv")
    field = [] if kind == "vector" else ["--field", "50000"]
    run_cli(cli, "fit", str(samples), *field, "--output", str(tmp_path / "c.json"))
    run_cli(cli, "apply", str(samples), "--cal", str(tmp_path / "c.json"), "--output",
            str(tmp_path / "out.csv"))
    cal = fluxcal.Calibration.load(tmp_path / "c.json")
    assert cal.kind == kind
    raw = read_samples(samples)[0]
    temperature = None
    if kind == "thermal":
        columns = [line for line in samples.read_text().splitlines() if line[0] != "#"]
        temperature = np.array([float(row.split(",")[-1]) for row in columns[1:]])
    got = cal.apply(raw, temperature=temperature)
    want = read_samples(tmp_path / "out.csv")[0]
    scale = np.linalg.norm(want, axis=1, keepdims=True)
    assert np.max(np.abs(got - want) / scale) <= 1e-12


def test_cli_file_reads_and_writes_back_byte_for_byte(cli, tmp_path):
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=12,count=120,ref=1")
    for options in ([], ["--method", "ekf"]):
        cli_file = tmp_path / "cli.json"
        run_cli(cli, "fit", str(samples), "--output", str(cli_file), "--force", *options)
        cal = fluxcal.Calibration.load(cli_file)
        cal.save(tmp_path / "again.json", overwrite=True)
        assert (tmp_path / "again.json").read_bytes() == cli_file.read_bytes()


def test_python_file_is_read_by_the_cli(cli, tmp_path):
    run = fluxcal.simulate(seed=13, count=300)
    cal = fluxcal.fit(run.samples, field=50000)
    cal.save(tmp_path / "py.json")
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=13,count=300")
    out = tmp_path / "out.csv"
    run_cli(cli, "apply", str(samples), "--cal", str(tmp_path / "py.json"), "--output",
            str(out))
    assert np.allclose(read_samples(out)[0], cal.apply(run.samples), rtol=1e-12, atol=0)
    # ... and fitted by the CLI from the same readings, the same values.
    run_cli(cli, "fit", str(samples), "--field", "50000", "--output", str(tmp_path / "cli.json"))
    ours = json.loads((tmp_path / "py.json").read_text())
    theirs = json.loads((tmp_path / "cli.json").read_text())
    theirs.pop("input")
    assert ours == theirs


def test_ekf_estimate_saved_after_evaluation_is_read_by_the_cli(cli, tmp_path):
    run = fluxcal.simulate(seed=14, count=300)
    ekf = fluxcal.Ekf(50000)
    ekf.update_many(run.samples)
    with pytest.raises(ValueError, match="evaluate"):
        ekf.estimate.save(tmp_path / "bare.json")
    cal = ekf.estimate.evaluate(run.samples)
    cal.save(tmp_path / "ekf.json")
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=14,count=300")
    run_cli(cli, "apply", str(samples), "--cal", str(tmp_path / "ekf.json"), "--output",
            str(tmp_path / "out.csv"))
    # the file's angles are degrees: their last bit may move on the way
    assert np.allclose(read_samples(tmp_path / "out.csv")[0], cal.apply(run.samples), rtol=1e-12,
                       atol=0)
    # The filter through the CLI is the same filter.
    cli_cal = json.loads(run_cli(cli, "fit", str(samples), "--method", "ekf", "--field",
                                 "50000", "--json").stdout)
    ours = json.loads(cal.to_json())
    for key in ("bias_nT", "scale", "nonorthogonality_deg", "raw_rms_nT", "residual_rms_nT",
                "coverage", "samples", "sigma_nT"):
        assert ours[key] == cli_cal[key], key
    # The calibration widens the filter's own covariance for its 291 degrees
    # of freedom (calibrate.h); the filter's estimate is the bare one.
    factor = dof_widening(300 - 9) ** 2
    assert np.allclose(np.array(cli_cal["covariance"]), factor * np.array(ours["covariance"]),
                       rtol=1e-9, atol=0)


@pytest.mark.parametrize("uri,kwargs", [
    ("sim", {}),
    ("sim:seed=9,count=250,rate=50,field=48000,noise=2.5,bias=100/-50/20,scale=1.01/0.99/1,"
     "nonorth_deg=0.3/-0.2/0.1,ref=0.05,drift=30",
     dict(seed=9, count=250, rate=50, field=48000, noise=2.5, bias=(100, -50, 20),
          scale=(1.01, 0.99, 1), nonorth_deg=(0.3, -0.2, 0.1), ref=0.05, drift=30)),
])
def test_simulate_gives_the_cli_readings(cli, tmp_path, uri, kwargs):
    samples = acquire(cli, tmp_path / "s.csv", uri)
    _, _, columns, table = read_samples(samples)
    run = fluxcal.simulate(**kwargs)
    assert np.array_equal(table[:, columns.index("t")], run.t_s)
    assert np.array_equal(table[:, [columns.index(c) for c in ("bx", "by", "bz")]], run.samples)
    if "ref" in columns:
        assert np.array_equal(table[:, columns.index("ref")], run.reference)
    else:
        assert run.reference is None
    comments = samples.read_text()
    truth = re.search(r"# sim.true_bias_nT: (.*)", comments).group(1).split()
    assert np.allclose([float(v) for v in truth], run.truth.bias_nT, rtol=1e-11)


def good_file(cli, tmp_path) -> dict:
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=15")
    run_cli(cli, "fit", str(samples), "--field", "50000", "--output", str(tmp_path / "c.json"))
    return json.loads((tmp_path / "c.json").read_text())


def mutate(document: dict, change) -> str:
    document = json.loads(json.dumps(document))
    change(document)
    return json.dumps(document, indent=2)


BAD_FILES = {
    "empty": lambda cli_doc: "",
    "array": lambda d: "[1, 2]",
    "wrong format": lambda d: mutate(d, lambda x: x.update(format="something-else")),
    "format not a string": lambda d: mutate(d, lambda x: x.update(format=3)),
    "newer version": lambda d: mutate(d, lambda x: x.update(version=2)),
    "version not an integer": lambda d: mutate(d, lambda x: x.update(version=1.5)),
    "no bias": lambda d: mutate(d, lambda x: x.pop("bias_nT")),
    "short scale": lambda d: mutate(d, lambda x: x.update(scale=[1, 1])),
    "text in bias": lambda d: mutate(d, lambda x: x.update(bias_nT=[1, "2", 3])),
    "zero scale": lambda d: mutate(d, lambda x: x.update(scale=[1, 0, 1])),
    "angle too large": lambda d: mutate(d, lambda x: x.update(nonorthogonality_deg=[40, 0, 0])),
    "no stddev": lambda d: mutate(d, lambda x: x.pop("stddev")),
    "stddev not an object": lambda d: mutate(d, lambda x: x.update(stddev=[1])),
    "stddev incomplete": lambda d: mutate(d, lambda x: x["stddev"].pop("scale")),
    "covariance 8 rows": lambda d: mutate(d, lambda x: x["covariance"].pop()),
    "unknown reference": lambda d: mutate(d, lambda x: x.update(reference="gps")),
    "negative field": lambda d: mutate(d, lambda x: x.update(field_nT=-1)),
    "no method": lambda d: mutate(d, lambda x: x.pop("method")),
    "negative samples": lambda d: mutate(d, lambda x: x.update(samples=-3)),
    "no coverage": lambda d: mutate(d, lambda x: x.pop("coverage")),
    "rms not a number": lambda d: mutate(d, lambda x: x.update(raw_rms_nT="big")),
    "no fluxcal_version": lambda d: mutate(d, lambda x: x.pop("fluxcal_version")),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_are_refused_in_the_cli_words(cli, tmp_path, case):
    path = tmp_path / "bad.json"
    path.write_text(BAD_FILES[case](good_file(cli, tmp_path)))
    result = run_cli(cli, "apply", str(tmp_path / "s.csv"), "--cal", str(path),
                     "--output", str(tmp_path / "out.csv"), check=False)
    assert result.returncode == 1
    with pytest.raises(fluxcal.CalibrationFileError) as caught:
        fluxcal.Calibration.load(path)
    assert f"fluxcal-cli: {caught.value}\n" == result.stderr
    assert caught.value.path == str(path)
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("text,where", [
    # libfluxcal-file (jansson) says where the JSON breaks
    ('{"format": "fluxcal-calibration",\n  "version": 1,,}', "line 2, column 16"),
    ('{"a": 1, "a": 2}', None),
    ('{"a": NaN}', None),
    (b'{"a": "\xff"}', None),
])
def test_files_that_are_not_json(tmp_path, text, where):
    path = tmp_path / "bad.json"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(fluxcal.CalibrationFileError, match="not a calibration file") as caught:
        fluxcal.Calibration.load(path)
    if where is not None:
        assert str(caught.value).startswith(f"{path}: not a calibration file (invalid JSON at "
                                            f"{where}: ")


def test_missing_file(tmp_path):
    with pytest.raises(fluxcal.CalibrationFileError, match="No such file"):
        fluxcal.Calibration.load(tmp_path / "absent.json")


HOSTILE_JSON = {
    # what jansson refuses in the CLI, each with the reason it gives
    "too deep": (lambda d: "[" * 3000 + "]" * 3000, "maximum parsing depth reached"),
    "real overflow": (lambda d: json.dumps(d).replace("{", '{"extra": 1e309,', 1),
                      "real number overflow"),
    "too big integer": (lambda d: mutate(d, lambda x: x.update(samples=10 ** 400)),
                        "too big integer"),
    "nul in a string": (lambda d: mutate(d, lambda x: x.update(method="ba\u0000tch")),
                        "is not allowed"),
    "huge samples": (lambda d: mutate(d, lambda x: x.update(samples=1e30)),
                     '"samples" must be a count'),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_JSON))
def test_hostile_json_is_refused_by_both(cli, tmp_path, case):
    make, reason = HOSTILE_JSON[case]
    path = tmp_path / "bad.json"
    path.write_text(make(good_file(cli, tmp_path)))
    result = run_cli(cli, "apply", str(tmp_path / "s.csv"), "--cal", str(path),
                     "--output", str(tmp_path / "out.csv"), check=False)
    assert result.returncode == 1 and reason in result.stderr, result.stderr
    with pytest.raises(fluxcal.CalibrationFileError, match=re.escape(reason)):
        fluxcal.Calibration.load(path)


def test_the_unit_of_the_samples_is_kept(cli, tmp_path):
    """fit --unit records the samples' unit; the binding reads it and writes
    the same file again, so that apply still reads and writes in it."""
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=3")
    raw, _, _, _ = read_samples(samples)
    in_uT = tmp_path / "uT.csv"
    in_uT.write_text("bx,by,bz\n" + "".join(f"{float(x) / 1000!r},{float(y) / 1000!r},"
                                            f"{float(z) / 1000!r}\n"
                                            for x, y, z in raw))
    path = tmp_path / "cal.json"
    run_cli(cli, "fit", str(in_uT), "--unit", "uT", "--field", "50000", "--output", str(path))
    cal = fluxcal.Calibration.load(path)
    assert (cal.unit, cal.unit_nT) == ("uT", 1000.0)
    assert cal.to_json() == path.read_text()
    again = tmp_path / "again.json"
    cal.save(again)
    out = run_cli(cli, "apply", "--cal", str(again), str(in_uT)).stdout
    corrected = np.array([[float(v) for v in line.split(",")] for line in out.splitlines()
                          if line and line[0] not in "#b"])
    assert np.allclose(corrected * 1000.0, cal.apply(np.array(raw)), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("spec,place,extra,kwargs", [
    ("igrf:52.52,13.405,0.034,2026-06-20", (52.52, 13.405, 0.034, "2026-06-20"), [], {}),
    ("igrf:-33.9,18.4,0,1987.25", (-33.9, 18.4, 0.0, 1987.25), ["--field-sigma", "30"],
     {"field_sigma": 30}),
    ("igrf:78.2,15.6", (78.2, 15.6, 0.0, None), ["--method", "ekf"], {"method": "ekf"}),
])
def test_field_from_igrf_gives_the_cli_file(cli, tmp_path, spec, place, extra, kwargs):
    samples = acquire(cli, tmp_path / "s.csv", "sim:seed=21,count=200")
    cli_text = run_cli(cli, "fit", str(samples), "--json", "--field", spec, *extra).stdout
    cli_doc = json.loads(cli_text)
    raw = read_samples(samples)[0]
    if place[3] is None:  # the CLI dates it by the file: give Python the same date
        acquired = re.search(r"^# acquired: (\d{4}-\d{2}-\d{2})", samples.read_text(), re.M)
        place = place[:3] + (acquired.group(1),)
    cal = fit_quietly(raw, field=fluxcal.igrf(*place), **kwargs)
    text = python_text(cal, str(samples))
    if cli_doc["field_model"].get("date_source") == "the file's acquisition date":
        text = text.replace('"date_source": "given"', '"date_source": "the file\'s acquisition '
                            'date"')
    assert text == cli_text
    again = fluxcal.Calibration.from_json(cli_text)
    assert again.field_model == cli_doc["field_model"]
    assert again.to_json() == cli_text


HOSTILE = SOURCE_DIR / "tests" / "data" / "calfiles" / "hostile"


def hostile_cases():
    if not (HOSTILE / "messages.tsv").exists():
        return []
    lines = (HOSTILE / "messages.tsv").read_text(encoding="utf-8").splitlines()
    return [tuple(line.split("\t", 1)) for line in lines if line and not line.startswith("#")]


@pytest.mark.parametrize("name,message", hostile_cases())
def test_the_shared_hostile_files(cli, tmp_path, name, message):
    """The files every front end refuses with the same words
    (tests/data/calfiles/hostile): from_json, load and the CLI's apply."""
    path = HOSTILE / name
    with pytest.raises(fluxcal.CalibrationFileError) as caught:
        fluxcal.Calibration.from_json(path.read_bytes(), name)
    assert str(caught.value) == f"{name}: {message}"
    with pytest.raises(fluxcal.CalibrationFileError) as caught:
        fluxcal.Calibration.load(path)
    assert str(caught.value) == f"{path}: {message}"
    result = run_cli(cli, "apply", "--cal", str(path), str(HOSTILE.parent / "readings.csv"),
                     check=False)
    assert result.returncode == 1 and result.stderr == f"fluxcal-cli: {path}: {message}\n"
