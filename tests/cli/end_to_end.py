#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal-cli end to end, with the standard library only.

    end_to_end.py CLI paper|signals|progress|locale|export|threads
    end_to_end.py CLI realdata DIR     (exit 77, a skip, when DIR is absent)
"""
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

CLI = sys.argv[1]


def run(*args, stdin=None, env=None, cwd=None, check=True):
    p = subprocess.run([CLI, *args], input=stdin, capture_output=True, env=env, cwd=cwd)
    if check and p.returncode != 0:
        sys.exit(f"{' '.join(args)}: exit {p.returncode}\n{p.stderr.decode()}")
    return p


def read_samples(path):
    """Rows of a sample file as dicts of floats (known columns only)."""
    meta, rows, header = {}, [], None
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("#"):
                if ":" in line and header is None:
                    k, v = line[1:].split(":", 1)
                    meta[k.strip()] = v.strip()
                continue
            if header is None:
                header = line.split(",")
                continue
            fields = line.split(",")
            rows.append({k: float(fields[i]) for i, k in enumerate(header)
                         if k in ("t", "bx", "by", "bz", "ref")})
    return meta, rows


def correct(cal, b):
    """The model's inverse, u = K^-1 A^-1 b2 - b, written out independently."""
    a, be, g = (math.radians(x) for x in cal["nonorthogonality_deg"])
    k = cal["scale"]
    z = b[2]
    y = b[1] - g * z
    x = b[0] - a * y - be * z
    return [x / k[0] - cal["bias_nT"][0], y / k[1] - cal["bias_nT"][1],
            z / k[2] - cal["bias_nT"][2]]


def modulus_rms(rows, field):
    return math.sqrt(sum((math.sqrt(r["bx"] ** 2 + r["by"] ** 2 + r["bz"] ** 2) - field) ** 2
                         for r in rows) / len(rows))


def paper(tmp):
    """acquire -> fit -> apply beats Table 1: every bias error under 1 nT (5 sigma)."""
    worst = 0.0
    for seed in (1, 2, 3, 4, 5):
        for method in ("batch", "ekf"):
            s = os.path.join(tmp, f"s{seed}{method}.csv")
            cal_path = os.path.join(tmp, f"cal{seed}{method}.json")
            out = os.path.join(tmp, f"c{seed}{method}.csv")
            run("acquire", "--device", f"sim:seed={seed}", "--output", s, "--quiet")
            run("fit", s, "--field", "50000", "--method", method, "--output", cal_path,
                "--report", os.path.join(tmp, f"r{seed}{method}.svg"))
            run("apply", "--cal", cal_path, s, "--output", out)
            meta, raw = read_samples(s)
            cal = json.load(open(cal_path))
            truth = [float(x) for x in meta["sim.true_bias_nT"].split()]
            for axis in range(3):
                err = cal["bias_nT"][axis] - truth[axis]
                worst = max(worst, abs(err))
                assert abs(err) < 1.0, f"seed {seed} {method}: bias error {err} nT"
                assert cal["stddev"]["bias_nT"][axis] < 0.3, cal["stddev"]
            _, corrected = read_samples(out)
            assert len(corrected) == len(raw) == 80
            for r, c in zip(raw, corrected):
                u = correct(cal, [r["bx"], r["by"], r["bz"]])
                for axis, key in enumerate(("bx", "by", "bz")):
                    assert abs(c[key] - u[axis]) <= 1e-9 * 50000, (c, u)
                assert c["t"] == r["t"]
            rms = modulus_rms(corrected, 50000.0)
            assert abs(rms - cal["residual_rms_nT"]) < 1e-6, (rms, cal["residual_rms_nT"])
            assert rms < 1.5, rms  # noise 1 nT per axis
            assert modulus_rms(raw, 50000.0) > 50 * rms
    print(f"paper: 5 seeds x batch/ekf, worst bias error {worst:.3f} nT (paper 4.06 nT)")


def signals(tmp):
    """An interrupted run keeps every sample read in a valid file and says so."""
    for sig, args, want_rc in ((signal.SIGINT, [], 0),
                               (signal.SIGTERM, ["--count", "1000000"], 1),
                               (signal.SIGHUP, [], 0), (signal.SIGQUIT, [], 0)):
        out = os.path.join(tmp, f"live{int(sig)}.csv")
        p = subprocess.Popen([CLI, "acquire", "--device", "sim:count=0,realtime=1,rate=400",
                              "--output", out, *args], stderr=subprocess.PIPE)
        time.sleep(0.8)
        p.send_signal(sig)
        _, err = p.communicate(timeout=10)
        err = err.decode()
        assert p.returncode == want_rc, (p.returncode, err)
        assert "interrupted" in err and out in err, err
        _, rows = read_samples(out)
        assert len(rows) >= 50, len(rows)
        stated = int(err.split(" after ")[1].split()[0])
        assert stated == len(rows), (stated, len(rows))
        assert not [f for f in os.listdir(tmp) if ".partial-" in f]
        fit = run("fit", out, "--field", "50000", "--json")
        assert json.loads(fit.stdout)["samples"] == len(rows)
    # apply and fit, stopped by any of them while they read a pipe that stays
    # open, leave no file behind
    cal = os.path.join(tmp, "cal.json")
    run("fit", out, "--field", "50000", "--output", cal)
    header = open(out, encoding="utf-8").read()

    def interrupted(args, sig, outputs):
        """Run args on a pipe that stays open, stop it by sig: it says so and
        writes none of outputs, and no partial file."""
        p = subprocess.Popen([CLI, *args], stdin=subprocess.PIPE, stderr=subprocess.PIPE,
                             stdout=subprocess.PIPE)
        p.stdin.write(header.encode())
        p.stdin.flush()
        time.sleep(0.5)
        p.send_signal(sig)
        _, err = p.communicate(timeout=10)
        err = err.decode()
        assert p.returncode == 1 and "interrupted" in err and "nothing written" in err, err
        assert not [path for path in outputs if os.path.exists(path)]
        assert not [f for f in os.listdir(tmp) if ".partial-" in f]

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
        target = os.path.join(tmp, f"applied{int(sig)}.csv")
        interrupted(["apply", "--cal", cal, "-", "--output", target], sig, [target])
        # fit writes neither the calibration nor the report
        cal_out = os.path.join(tmp, f"fit{int(sig)}.json")
        report = os.path.join(tmp, f"fit{int(sig)}.svg")
        interrupted(["fit", "-", "--field", "50000", "--output", cal_out, "--report", report],
                    sig, [cal_out, report])
        # and while it reads a reference log on a pipe: said as such, no internal words
        log_out = os.path.join(tmp, f"log{int(sig)}.json")
        p = subprocess.Popen([CLI, "fit", out, "--reference", "-", "--output", log_out],
                             stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        p.stdin.write(b"t,ref\n0,50000\n")
        p.stdin.flush()
        time.sleep(0.5)
        p.send_signal(sig)
        _, err = p.communicate(timeout=10)
        assert p.returncode == 1 and "while reading <stdin>; nothing written" in err.decode() \
            and "options->" not in err.decode(), err
        assert not os.path.exists(log_out)

    def at_once(sig):
        """The child starts with sig pending (blocked, raised, kept across
        exec): it arrives at the first moment the command can take it."""
        def pending():
            signal.pthread_sigmask(signal.SIG_BLOCK, {sig})
            os.kill(os.getpid(), sig)
        return pending

    # a signal at any moment, the first included, leaves no partial file
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
        target = os.path.join(tmp, f"early{int(sig)}.out")
        for args in (["apply", "--cal", cal, out, "--output", target],
                     ["acquire", "--device", "sim:count=100", "--output", target],
                     ["export", "--cal", cal, "--format", "px4", "--output", target],
                     ["fit", out, "--field", "50000", "--output", target]):
            p = subprocess.run([CLI, *args], capture_output=True, preexec_fn=at_once(sig),
                               timeout=20)
            err = p.stderr.decode()
            assert p.returncode == 1 and "interrupted" in err and "nothing written" in err, \
                (args[0], sig, p.returncode, err)
            assert not os.path.exists(target), args
            assert not [f for f in os.listdir(tmp) if ".partial-" in f], args
    # a signal its caller ignores (nohup's SIGHUP) ends nothing
    kept = os.path.join(tmp, "nohup.csv")
    p = subprocess.Popen([CLI, "acquire", "--device", "sim:count=0,realtime=1,rate=400",
                          "--output", kept], stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN))
    time.sleep(0.5)
    p.send_signal(signal.SIGHUP)
    time.sleep(0.3)
    assert p.poll() is None, "an ignored SIGHUP ended acquire"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=10)
    assert p.returncode == 0 and "interrupted (SIGINT)" in err.decode(), err
    print("signals: SIGINT, SIGTERM, SIGHUP and SIGQUIT leave complete files from acquire "
          "and none from apply, fit or export, from the first moment on; an ignored SIGHUP "
          "stays ignored")


def progress(tmp):
    """On a terminal a progress line shows samples, rate and coverage; --quiet
    silences it; off a terminal there is none."""
    import pty
    out = os.path.join(tmp, "p.csv")
    for quiet in (False, True):
        pid, fd = pty.fork()
        if pid == 0:
            os.execv(CLI, [CLI, "acquire", "--device", "sim:count=300,realtime=1,rate=500",
                           "--output", out, "--force"] + (["--quiet"] if quiet else []))
        seen = b""
        while True:
            try:
                chunk = os.read(fd, 4096)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0, seen
        text = seen.decode()
        if quiet:
            assert text == "", text
        else:
            lines = [line for line in text.replace("\r\n", "\n").split("\r") if "samples," in line]
            assert len(lines) >= 2, text
            last = lines[-1].split("\n")[0]
            assert last.startswith("acquire: 300 samples,") and "/s, coverage" in last, last
            assert int(last.split("coverage ")[1].split()[0]) > 50, last
    piped = run("acquire", "--device", "sim:count=300,realtime=1,rate=500", "--output",
                out, "--force")
    assert b"\r" not in piped.stderr and b"coverage" not in piped.stderr, piped.stderr
    print("progress: shown on a terminal, silenced by --quiet, absent in a pipe")


def locale(tmp):
    """Numbers are the same whatever the locale says."""
    s = os.path.join(tmp, "s.csv")
    run("acquire", "--device", "sim:seed=4,ref=0.1", "--output", s, "--quiet")
    outputs = []
    for lc in ("C", "de_DE.UTF-8"):
        env = dict(os.environ, LC_ALL=lc, LANG=lc, LC_NUMERIC=lc)
        where = os.path.join(tmp, lc)
        os.mkdir(where)
        fit = run("fit", s, "--output", "cal.json", "--json", env=env, cwd=where)
        applied = run("apply", "--cal", "cal.json", s, env=env, cwd=where)
        piped = run("apply", "--cal", "cal.json", "-", stdin=open(s, "rb").read(), env=env,
                    cwd=where)
        assert applied.stdout == piped.stdout
        outputs.append((fit.stdout, open(os.path.join(where, "cal.json"), "rb").read(),
                        applied.stdout))
    assert outputs[0] == outputs[1]
    print("locale: de_DE.UTF-8 output is byte-identical to C")


def realdata(tmp, folder):
    """Fit the even rows of a phone recording, check the odd rows; the
    online filter within 1.5x the batch fit there."""
    files = {"tyrex_calib_mag_Nexus5_d1.csv": 300, "tyrex_calib_mag_iPhone4S_d2.csv": 250}
    field = 47055.9  # WMM-2015 at the recording site (the files' comments)
    if not os.path.isdir(folder):
        print(f"realdata: {folder} absent, skipped")
        sys.exit(77)
    for name, factor in files.items():
        lines = open(os.path.join(folder, name), encoding="utf-8").read().splitlines()
        head = [line for line in lines if line.startswith("#")]
        header_at = next(i for i, line in enumerate(lines) if not line.startswith("#"))
        rows = lines[header_at + 1:]
        halves = []
        for part in (0, 1):
            path = os.path.join(tmp, f"{part}-{name}")
            with open(path, "w") as f:
                f.write("\n".join(head + [lines[header_at]] + rows[part::2]) + "\n")
            halves.append(path)
        before = modulus_rms(read_samples(halves[1])[1], field)
        after = {}
        for method in ("batch", "ekf"):
            cal = os.path.join(tmp, f"cal-{method}-{name}.json")
            run("fit", halves[0], "--field", str(field), "--method", method, "--output", cal)
            out = os.path.join(tmp, f"c-{method}-{name}")
            run("apply", "--cal", cal, halves[1], "--output", out)
            after[method] = modulus_rms(read_samples(out)[1], field)
            print(f"realdata {name} ({method}): held-out modulus RMS {before:.0f} -> "
                  f"{after[method]:.0f} nT ({before / after[method]:.0f}x)")
        assert before / after["batch"] > factor, (before, after)
        assert after["ekf"] <= 1.5 * after["batch"], after


def matrix_vector(m, v):
    return [sum(m[i][j] * v[j] for j in range(3)) for i in range(3)]


def transpose(m):
    return [[m[j][i] for j in range(3)] for i in range(3)]


def symmetric_from(diagonal, off):
    """The symmetric matrix ArduPilot and PX4 both build from a diagonal and
    the (xy, xz, yz) off-diagonal entries."""
    return [[diagonal[0], off[0], off[1]], [off[0], diagonal[1], off[2]],
            [off[1], off[2], diagonal[2]]]


def parameter_lines(path, split):
    values = {}
    for line in open(path, encoding="utf-8"):
        if line.strip() and not line.startswith("#"):
            fields = split(line.rstrip("\n"))
            values[fields[0]] = float(fields[1])
    return values


def export(tmp):
    """Each export, re-applied with its target's own published equation,
    gives apply's corrected field (turned by the rotation the symmetric forms
    drop) to 1e-6 relative:
      ArduPilot AP_Compass_Backend::correct_field: m = DIA/ODI * (SCALE * (raw + OFS)), mG
      PX4 sensor_calibration::Magnetometer::Correct: m = [SCALE ODIAG] (raw - OFF), gauss
      MATLAB magcal: C = (D - b) * A, rows, and here microtesla
      the C header: compiled, and its correct() called."""
    s = os.path.join(tmp, "s.csv")
    cal_path = os.path.join(tmp, "cal.json")
    corrected_path = os.path.join(tmp, "c.csv")
    run("acquire", "--quiet", "--device",
        "sim:seed=3,count=300,bias=400/-250/900,scale=1.05/0.96/1.01,nonorth_deg=2/-1.5/3",
        "--output", s)
    run("fit", s, "--field", "50000", "--output", cal_path)
    run("apply", "--cal", cal_path, s, "--output", corrected_path)
    _, raw = read_samples(s)
    _, applied = read_samples(corrected_path)
    raw = [[r["bx"], r["by"], r["bz"]] for r in raw]
    applied = [[r["bx"], r["by"], r["bz"]] for r in applied]

    def exported(fmt, *extra):
        path = os.path.join(tmp, f"export.{fmt}")
        run("export", "--cal", cal_path, "--format", fmt, "--output", path, *extra)
        return path

    affine = json.load(open(exported("json")))
    rotation = affine["rotation"]
    assert 1.0 < affine["rotation_deg"] < 5.0, affine["rotation_deg"]
    unturned = [matrix_vector(transpose(rotation), b) for b in applied]

    ardupilot = parameter_lines(exported("ardupilot", "--instance", "2"),
                                lambda line: line.split(","))
    assert len(ardupilot) == 10 and all("COMPASS_" in k and "2" in k for k in ardupilot)
    ofs = [ardupilot[f"COMPASS_OFS2_{a}"] for a in "XYZ"]
    mat = symmetric_from([ardupilot[f"COMPASS_DIA2_{a}"] for a in "XYZ"],
                         [ardupilot[f"COMPASS_ODI2_{a}"] for a in "XYZ"])
    scale = ardupilot["COMPASS_SCALE2"]
    ardupilot_field = [[100.0 * x for x in matrix_vector(mat, [scale * (b / 100.0 + o)
                                                            for b, o in zip(r, ofs)])]
                       for r in raw]

    px4 = {}
    for line in open(exported("px4", "--instance", "1", "--system-id", "7"), encoding="utf-8"):
        if line.startswith("#"):
            continue
        vehicle, component, name, value, kind = line.rstrip("\n").split("\t")
        assert (vehicle, component, kind) == ("7", "1", "9"), line
        px4[name] = float(value)
    assert len(px4) == 9 and all(k.startswith("CAL_MAG1_") for k in px4)
    off = [px4[f"CAL_MAG1_{a}OFF"] for a in "XYZ"]
    scale_matrix = symmetric_from([px4[f"CAL_MAG1_{a}SCALE"] for a in "XYZ"],
                                  [px4[f"CAL_MAG1_{a}ODIAG"] for a in "XYZ"])
    px4_field = [[1e5 * x for x in matrix_vector(scale_matrix, [b / 1e5 - o
                                                               for b, o in zip(r, off)])]
                 for r in raw]

    matlab = {}
    for line in open(exported("matlab"), encoding="utf-8"):
        if line.startswith("%") or not line.strip():
            continue
        name, value = line.split("=")
        rows = value.strip().rstrip(";").strip("[]").split(";")
        matlab[name.strip()] = [[float(x) for x in row.split()] for row in rows]
    a_matrix, b_row = matlab["A"], matlab["b"][0]
    assert matlab["expmfs"] == [[50.0]]
    matlab_field = []
    for r in raw:
        d = [x / 1000.0 - b for x, b in zip(r, b_row)]
        matlab_field.append([1000.0 * sum(d[i] * a_matrix[i][j] for i in range(3))
                             for j in range(3)])

    header = exported("c-header", "--name", "sensor_a")
    program = os.path.join(tmp, "correct.c")
    with open(program, "w", encoding="utf-8") as f:
        f.write(f'#include <stdio.h>\n#include "{header}"\nint main(void)\n{{\n'
                "    double raw[3], out[3];\n"
                '    while (scanf("%lf %lf %lf", &raw[0], &raw[1], &raw[2]) == 3) {\n'
                "        sensor_a_correct(raw, out);\n"
                '        printf("%.17g %.17g %.17g\\n", out[0], out[1], out[2]);\n'
                "    }\n    return 0;\n}\n")
    binary = os.path.join(tmp, "correct")
    subprocess.run([os.environ.get("CC", "cc"), "-std=c99", "-Wall", "-Wextra", "-pedantic",
                    "-Werror", "-o", binary, program], check=True)
    text = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in raw)
    lines = subprocess.run([binary], input=text, capture_output=True, text=True,
                           check=True).stdout.split("\n")
    header_field = [[float(x) for x in line.split()] for line in lines if line]

    worst = {}
    for name, field, want in (("ardupilot", ardupilot_field, unturned),
                              ("px4", px4_field, unturned), ("matlab", matlab_field, unturned),
                              ("c-header", header_field, applied)):
        assert len(field) == len(want) == 300, (name, len(field))
        worst[name] = max(max(abs(g - w) for g, w in zip(got, ref)) / math.sqrt(
            sum(w * w for w in ref)) for got, ref in zip(field, want))
        assert worst[name] <= 1e-6, (name, worst[name])
    print("export: worst relative difference from apply: " +
          ", ".join(f"{k} {v:.1e}" for k, v in worst.items()) +
          f"; rotation dropped {affine['rotation_deg']:.3f} deg")


def threads(tmp):
    """apply and fit read big files in chunks on several threads: the same
    bytes out whatever the number, comments and blank lines in place."""
    src = os.path.join(tmp, "big.csv")
    run("acquire", "--quiet", "--device", "sim:seed=4,count=60000", "--output", src)
    with open(src, "a", encoding="utf-8") as f:
        f.write("# a note at the end\n\n")
    with open(src, encoding="utf-8") as f:
        lines = f.read().split("\n")
    # a comment and a blank line in the middle of the rows, and CRLF in part
    lines[30000:30000] = ["# halfway", ""]
    for i in range(40000, 40100):
        lines[i] += "\r"
    with open(src, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    cal = os.path.join(tmp, "cal.json")
    fits = [run("fit", src, "--field", "50000", "--json", "--threads", str(n)).stdout
            for n in (1, 2, 8)]
    assert fits[0] == fits[1] == fits[2], "fit differs between thread counts"
    run("fit", src, "--field", "50000", "--output", cal)
    outputs = {}
    for n in (1, 2, 3, 8):
        out = os.path.join(tmp, f"applied{n}.csv")
        run("apply", "--cal", cal, src, "--output", out, "--threads", str(n))
        with open(out, "rb") as f:
            outputs[n] = f.read()
    assert len(set(outputs.values())) == 1, "apply differs between thread counts"
    text = outputs[1].decode()
    assert "\n# halfway\n\n" in text and text.endswith("# a note at the end\n\n"), text[-80:]
    # and from a pipe
    with open(src, "rb") as f:
        piped = run("apply", "--cal", cal, "-", "--threads", "2", stdin=f.read()).stdout
    assert piped == outputs[1], "apply from a pipe differs"
    print(f"threads: fit and apply give the same bytes on 1, 2, 3 and 8 threads "
          f"({len(outputs[1]) // 1000} kB)")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        mode = sys.argv[2]
        if mode == "realdata":
            realdata(tmp, sys.argv[3])
        else:
            {"paper": paper, "signals": signals, "progress": progress, "locale": locale,
             "export": export, "threads": threads}[mode](tmp)
