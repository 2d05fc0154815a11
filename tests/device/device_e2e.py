#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""End-to-end tests of the device back-ends: fluxcal-cli against emulated
instruments (fakedev.py, under umockdev) and a pseudo-terminal.

  device_e2e.py CLI_DIR MODE

MODE is one of the functions named test_* below, without the prefix. Exit 0
pass, 1 fail, 77 skipped (no umockdev or gi)."""
import json
import math
import os
import pty
import subprocess
import sys
import tempfile
import threading
import time
import tty

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

CLI = ""


def run(*args, wrap=None, timeout=120):
    command = list(wrap or []) + [CLI, *args]
    env = dict(os.environ, LC_ALL="C", ASAN_OPTIONS=os.environ.get("ASAN_OPTIONS", "") +
               ":verify_asan_link_order=0")
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)


def fakedev(mode, *options, log=None):
    wrap = [sys.executable, os.path.join(HERE, "fakedev.py"), mode, *options]
    if log is not None:
        wrap += ["--log", log]
    return wrap + ["--"]


def rows(path):
    header, out, comments = None, [], []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                comments.append(line.rstrip("\n"))
                continue
            fields = line.rstrip("\n").split(",")
            if header is None:
                header = fields
            else:
                out.append([float(v) for v in fields])
    return header, out, comments


def check(condition, what):
    if not condition:
        raise AssertionError(what)


def ok(result, what):
    check(result.returncode == 0, f"{what}: exit {result.returncode}\n{result.stderr}")


# --- USB streaming -------------------------------------------------------


def usb_rows_exact(table, first=0):
    import fixtures
    for i, row in enumerate(table):
        want = fixtures.usb_row(first + i)
        check(tuple(row) == want, f"row {i}: {row} != {want}")


def test_usb_stream(tmp):
    n = 100000
    log = os.path.join(tmp, "log.json")
    out = os.path.join(tmp, "s.csv")
    r = run("acquire", "--device", "usb:1209:0001:FAKE0001,transfers=4,rate=100000",
            "--count", str(n), "--output", out, wrap=fakedev("usb", "--frames", str(n), log=log))
    ok(r, "acquire")
    header, table, comments = rows(out)
    check(header == ["t", "bx", "by", "bz", "ref", "over_range"], header)
    check(len(table) == n, f"{len(table)} rows")
    usb_rows_exact(table)
    check(not any(c.startswith("# device.losses") for c in comments), comments)
    facts = json.load(open(log))
    check(facts["max_in_flight"] >= 4, f"in flight: {facts['max_in_flight']}")
    control = facts["control"]
    check([0x41, 4, 0, 0, (100000000).to_bytes(4, "little").hex()] in control,
          f"SET_RATE 100 kHz: {control}")
    check("# usb.rate_hz: 100000" in comments, comments)
    print(f"usb: {n} frames, {facts['max_in_flight']} transfers in flight, every value exact")


def test_usb_over_range(tmp):
    """The protocol's over-range flag reaches the sample file's over_range
    column, and fit sets those readings aside as saturated."""
    out = os.path.join(tmp, "s.csv")
    flagged = {5, 6, 7, 40}
    r = run("acquire", "--device", "usb:1209:0001", "--count", "100", "--output", out,
            wrap=fakedev("usb", "--frames", "100", "--over-range",
                         ",".join(map(str, sorted(flagged)))))
    ok(r, "acquire")
    header, table, _ = rows(out)
    check(header[-1] == "over_range", header)
    import fixtures
    for k, row in enumerate(table):
        check(tuple(row) == fixtures.usb_row(k, k in flagged), f"frame {k}: {row}")
    print(f"usb: frames {sorted(flagged)} flagged over range, the rest not, in the file")


def test_usb_faults(tmp):
    """Sequence gaps are counted as lost samples, bad CRCs are dropped."""
    out = os.path.join(tmp, "s.csv")
    r = run("acquire", "--device", "usb:1209:0001", "--count", "990", "--output", out,
            wrap=fakedev("usb", "--frames", "1000", "--gap", "300:7", "--corrupt",
                         "10,11,500,999"))
    # 1000 frames sent, 4 corrupt: 996 good readings; ask for 990.
    ok(r, "acquire")
    _, table, comments = rows(out)
    check(len(table) == 990, len(table))
    # Frame 999 is never read: the run stops at 990.
    check("# device.losses: lost 7 samples in 1 gaps, dropped 3 corrupt frames" in comments,
          comments)
    good = [k for k in range(1000) if k not in (10, 11, 500, 999)]
    for row, k in zip(table, good):
        import fixtures
        check(tuple(row) == fixtures.usb_row(k), f"frame {k}: {row}")
    check("lost 7 samples in 1 gaps" in r.stderr, r.stderr)
    print("usb faults:", r.stderr.strip().splitlines()[0])


def test_usb_resync(tmp):
    """One frame per transfer, as the protocol sends them: a damaged frame
    whose last byte reads as the first sync byte costs itself only (the
    search for the sync word goes on from the byte after it)."""
    out = os.path.join(tmp, "s.csv")
    r = run("acquire", "--device", "usb:1209:0001", "--count", "297", "--output", out,
            wrap=fakedev("usb", "--frames", "300", "--per-transfer", "1",
                         "--sync-tail", "10,11,200"))
    ok(r, "acquire")
    _, table, comments = rows(out)
    check(len(table) == 297, len(table))
    check("# device.losses: dropped 3 corrupt frames" in comments, comments)
    good = [k for k in range(300) if k not in (10, 11, 200)]
    import fixtures
    for row, k in zip(table, good):
        check(tuple(row) == fixtures.usb_row(k), f"frame {k}: {row}")
    print("usb resync:", r.stderr.strip().splitlines()[0])


def test_usb_stall(tmp):
    out = os.path.join(tmp, "s.csv")
    log = os.path.join(tmp, "log.json")
    r = run("acquire", "--device", "usb:1209:0001", "--count", "5000", "--output", out,
            wrap=fakedev("usb", "--frames", "5000", "--stall", "2000", log=log))
    ok(r, "acquire")
    _, table, comments = rows(out)
    check(len(table) == 5000, len(table))
    usb_rows_exact(table)
    check("# device.losses: cleared 1 stalls" in comments, comments)
    check(json.load(open(log)).get("clear_halt") == 1, "CLEAR_HALT sent once")
    print("usb stall: cleared and resumed, 5000 of 5000 frames")


def test_usb_unplug(tmp):
    out = os.path.join(tmp, "s.csv")
    r = run("acquire", "--device", "usb:1209:0001", "--count", "10000", "--output", out,
            wrap=fakedev("usb", "--frames", "10000", "--unplug", "4000"))
    check(r.returncode == 1, f"exit {r.returncode}: {r.stderr}")
    check("went away" in r.stderr and "stopped after 4000 samples" in r.stderr, r.stderr)
    _, table, _ = rows(out)
    check(len(table) == 4000, len(table))
    usb_rows_exact(table)
    check(not [f for f in os.listdir(tmp) if ".partial" in f], os.listdir(tmp))
    print("usb unplug:", r.stderr.strip())


def test_usb_timeout(tmp):
    """A device that never sends: --duration ends the run, not a hang."""
    out = os.path.join(tmp, "s.csv")
    started = time.monotonic()
    r = run("acquire", "--device", "usb:1209:0001", "--duration", "1", "--output", out,
            wrap=fakedev("usb", "--silent"), timeout=30)
    took = time.monotonic() - started
    check(r.returncode == 1 and "no samples arrived" in r.stderr, r.stderr)
    check(took < 15, f"took {took:.1f} s")
    check(not os.path.exists(out), "no file")
    print(f"usb timeout: {r.stderr.strip()} ({took:.1f} s)")


def test_usb_absent(tmp):
    r = run("acquire", "--device", "usb:1209:0001:NOPE", "--count", "5", "--output",
            os.path.join(tmp, "s.csv"), wrap=fakedev("usb"))
    check(r.returncode == 1 and "no such device" in r.stderr, r.stderr)
    r = run("acquire", "--device", "usb:12345:1", "--count", "5")
    check(r.returncode == 2 and "hex vendor and product ids" in r.stderr, r.stderr)
    print("usb absent:", r.stderr.strip())


# --- HID Sensor magnetometers ---------------------------------------------


def hid_case(tmp, mode, layout):
    import fixtures
    sign = 1 if layout == "C" else -1  # C's counts are unsigned
    counts = [(100 + k, sign * (200 + 3 * k), 300 + 7 * k) for k in range(40)]
    if layout == "C":  # the whole range: its ends and its middle
        counts += [(0, 65535, 32768), (65535, 0, 1)]
    else:
        counts += [(-32768, 32767, -1), (0, 0, 0)]
    if layout == "A":
        # 32 bits end to end; then the extremes, beyond what a sample file
        # holds (1e9 nT): acquire leaves that reading out and says so
        counts += [(-999_999_999, 999_999_999, 123456789), (-2**31, 2**31 - 1, 5)]
    path = os.path.join(tmp, "counts.json")
    json.dump(counts, open(path, "w"))
    log = os.path.join(tmp, "log.json")
    out = os.path.join(tmp, "s.csv")
    backend = "libusb" if mode == "hidusb" else "hidraw"
    r = run("acquire", "--device", f"hid:1209:0002:FAKE0002,backend={backend},interval_ms=25",
            "--count", str(len(counts)), "--output", out,
            wrap=fakedev(mode, "--layout", layout, "--counts", path, log=log))
    ok(r, "acquire")
    header, table, comments = rows(out)
    check(header == ["t", "bx", "by", "bz"], header)
    step, offset = fixtures.LAYOUTS[layout]["nT_per_count"], fixtures.LAYOUTS[layout]["offset_nT"]
    kept = counts[:-1] if layout == "A" else counts
    check(len(table) == len(kept), len(table))
    for row, c in zip(table, kept):
        check(row[1:] == [v * step + offset for v in c], f"{row} != {c} x {step} + {offset}")
    if layout == "C":
        check("# hid.layout: report 4, 16/16/16-bit unsigned fields, 2/2/2 nT per count, "
              "offset -65536 nT" in comments, comments)
        check("# hid.units: logical 0..65535 onto physical -65536..65534; no unit declared: "
              "Gauss (HUTRR39)" in comments, comments)
    if layout == "A":
        check("left out 1 readings beyond what a sample file holds" in r.stderr, r.stderr)
        check(any(c.startswith("# device.losses:") and "left out 1" in c for c in comments),
              comments)
    writes = json.load(open(log))["feature_writes"]
    feature_id = fixtures.LAYOUTS[layout]["feature_id"]
    # Reporting State "all events" (index 1), Power State D0 (index 1), 25 ms.
    check(writes == [bytes([feature_id, 1, 1, 25, 0, 0, 0]).hex()], writes)
    check(f"# hid.backend: {backend}" in comments, comments)
    print(f"hid {mode} layout {layout}: {len(table)} readings exact; {comments[-1]}")


def test_hid_hidraw_a(tmp):
    hid_case(tmp, "hidraw", "A")


def test_hid_hidraw_b(tmp):
    hid_case(tmp, "hidraw", "B")


def test_hid_hidraw_c(tmp):
    """Physical Minimum/Maximum other than the logical range (2 nT a count,
    an offset) and no Unit item: HID 1.11's resolution and HUTRR39's Gauss."""
    hid_case(tmp, "hidraw", "C")


def test_hid_libusb_a(tmp):
    hid_case(tmp, "hidusb", "A")


def test_hid_libusb_b(tmp):
    hid_case(tmp, "hidusb", "B")


def test_hid_bad_reports(tmp):
    """Reports of another ID are skipped, short ones dropped as corrupt; the
    readings around them arrive intact."""
    path = os.path.join(tmp, "counts.json")
    json.dump([(k, -k, 2 * k) for k in range(20)], open(path, "w"))
    junk = "5:0201020304,9:01010300,9:01,14:" + "01" * 4000
    out = os.path.join(tmp, "s.csv")
    r = run("acquire", "--device", "hid:1209:0002", "--count", "20", "--output", out,
            wrap=fakedev("hidraw", "--counts", path, "--junk", junk))
    ok(r, "acquire")
    _, table, comments = rows(out)
    check([row[1:] for row in table] == [[k, -k, 2 * k] for k in range(20)], "readings")
    check("# device.losses: dropped 3 corrupt frames, skipped 1 lines or reports that were "
          "not readings" in comments, comments)
    print("hid bad reports:", comments[-1])


def test_hid_unplug(tmp):
    path = os.path.join(tmp, "counts.json")
    json.dump([(k, k, k) for k in range(100)], open(path, "w"))
    for mode, backend in (("hidraw", "hidraw"), ("hidusb", "libusb")):
        out = os.path.join(tmp, f"{mode}.csv")
        r = run("acquire", "--device", f"hid:1209:0002,backend={backend}", "--count", "100",
                "--output", out, wrap=fakedev(mode, "--counts", path, "--unplug", "30"))
        check(r.returncode == 1 and "went away" in r.stderr and "stopped after 30 samples"
              in r.stderr, r.stderr)
        _, table, _ = rows(out)
        check([row[1:] for row in table] == [[k, k, k] for k in range(30)], "30 rows kept")
        print(f"hid unplug ({backend}):", r.stderr.strip())


def test_hid_fit_apply(tmp):
    """acquire from an emulated sensor with known errors, fit, apply: the
    parameters come back within their uncertainty."""
    import fixtures
    counts = fixtures.sensor_counts(600, "A")
    path = os.path.join(tmp, "counts.json")
    json.dump(counts, open(path, "w"))
    samples = os.path.join(tmp, "s.csv")
    ok(run("acquire", "--device", "hid:1209:0002", "--count", "600", "--output", samples,
           wrap=fakedev("hidraw", "--counts", path)), "acquire")
    cal = os.path.join(tmp, "cal.json")
    ok(run("fit", samples, "--field", str(fixtures.FIELD), "--output", cal), "fit")
    c = json.load(open(cal))
    truth = fixtures.TRUTH
    got = c["bias_nT"] + c["scale"] + c["nonorthogonality_deg"]
    want = list(truth["bias_nT"]) + list(truth["scale"]) + list(truth["nonorth_deg"])
    sd = (c["stddev"]["bias_nT"] + c["stddev"]["scale"] + c["stddev"]["nonorthogonality_deg"])
    z = [(g - w) / s for g, w, s in zip(got, want, sd)]
    check(max(abs(v) for v in z) < 5, f"errors in sigma: {z}")
    corrected = os.path.join(tmp, "corrected.csv")
    ok(run("apply", samples, "--cal", cal, "--output", corrected), "apply")
    _, table, _ = rows(corrected)
    rms = math.sqrt(sum((math.sqrt(r[1] ** 2 + r[2] ** 2 + r[3] ** 2) - fixtures.FIELD) ** 2
                        for r in table) / len(table))
    check(rms < 2.0, f"corrected modulus RMS {rms} nT")
    print(f"hid -> fit -> apply: worst error {max(abs(v) for v in z):.2f} sigma, "
          f"corrected modulus RMS {rms:.3f} nT (raw {c['raw_rms_nT']:.0f} nT)")


def test_enumerate(tmp):
    r = run("devices", wrap=fakedev("enumerate"))
    ok(r, "devices")
    lines = r.stdout.splitlines()
    check(any(line.startswith("hid:1209:0002:FAKE0002 ") for line in lines), r.stdout)
    check(any(line.startswith("usb:1209:0001") for line in lines), r.stdout)
    check(sum(line.startswith("hid:") for line in lines) == 1, r.stdout)
    check(lines[-1].startswith("sim "), r.stdout)
    print("devices:", "; ".join(line.split()[0] for line in lines))


# --- serial lines ----------------------------------------------------------


def serial_run(tmp, lines, device_options, count, hang_up=False, delay=0.0):
    master, slave = pty.openpty()
    tty.setraw(slave)
    name = os.ttyname(slave)
    out = os.path.join(tmp, "s.csv")

    def feed():
        time.sleep(0.3)
        for line in lines:
            os.write(master, line.encode())
            if delay:
                time.sleep(delay)
        if hang_up:
            time.sleep(0.3)
            os.close(master)

    writer = threading.Thread(target=feed)
    writer.start()
    r = run("acquire", "--device", f"serial:{name}{device_options}", "--count", str(count),
            "--output", out, timeout=60)
    writer.join()
    os.close(slave)
    if not hang_up:
        os.close(master)
    return r, out


def test_serial(tmp):
    lines = ["FXG magnetometer v2.1 ready\r\n", "  x        y        z\r\n"]
    want = []
    for k in range(200):
        x, y, z = -12345.6 + k, 2345.1 - 2 * k, 40001.9 + 0.5 * k
        lines.append(f"{x:.1f} {y:.1f}\t{z:.1f}\r\n")
        want.append((round(x, 1), round(y, 1), round(z, 1)))
        if k == 50:
            lines.append("ERR overrange\r\n")
    r, out = serial_run(tmp, lines, ",baud=115200", 200)
    ok(r, "acquire")
    header, table, comments = rows(out)
    check(header == ["t", "bx", "by", "bz"], header)
    check([tuple(row[1:]) for row in table] == want, "values")
    check("# device.losses: skipped 3 lines or reports that were not readings" in comments,
          comments)
    # Another layout: a tag, a counter, then y, x, z in microtesla, and a reference.
    lines = [f"MAG;{k};{20 + k / 1000};{-5.5};{43.25};{50.0}\n" for k in range(20)]
    os.unlink(out)
    r, out = serial_run(tmp, lines, ",sep=semicolon,columns=__yxzr,scale=1000", 20)
    ok(r, "acquire")
    header, table, _ = rows(out)
    check(header == ["t", "bx", "by", "bz", "ref"], header)
    check(table[3][1:] == [-5500.0, 20.003 * 1000, 43250.0, 50000.0], table[3])
    print(f"serial: {len(want)} lines exact over a pty, banner and errors skipped; "
          "semicolon layout with a reference")


def test_serial_hangup(tmp):
    lines = [f"{k} {k} {k}\n" for k in range(30)]
    r, out = serial_run(tmp, lines, "", 100, hang_up=True)
    check(r.returncode == 1 and "went away" in r.stderr and "stopped after 30 samples"
          in r.stderr, r.stderr)
    check(len(rows(out)[1]) == 30, "30 rows kept")
    print("serial hang-up:", r.stderr.strip())


def test_serial_bad_options(tmp):
    for options, expect in ((",baud=1234", "not a standard rate"),
                            (",columns=xy", "x, y and z must each be given"),
                            (",columns=xxyz", "a letter other than _ given twice"),
                            (",parity=odd", "unknown option"), (",sep=..", "one character")):
        r = run("acquire", "--device", f"serial:/dev/null{options}", "--count", "1")
        check(r.returncode == 2 and expect in r.stderr, (options, r.stderr))
    r = run("acquire", "--device", "serial:/dev/null", "--count", "1")
    check(r.returncode == 2 and "not a serial line" in r.stderr, r.stderr)
    r = run("acquire", "--device", "serial:/dev/ttyNOPE9", "--count", "1")
    check(r.returncode == 1 and "No such file" in r.stderr, r.stderr)
    print("serial: bad options refused")


# --- file replay -----------------------------------------------------------


def test_file(tmp):
    source = os.path.join(tmp, "source.csv")
    ok(run("acquire", "--device", "sim:seed=4,count=50,ref=0.5,rate=100", "--output", source),
       "acquire sim")
    copy = os.path.join(tmp, "copy.csv")
    ok(run("acquire", "--device", f"file:{source}", "--output", copy), "acquire file")
    check(rows(copy)[1] == rows(source)[1], "replayed rows")
    started = time.monotonic()
    ok(run("acquire", "--device", f"file:{source},realtime=1", "--output",
           os.path.join(tmp, "paced.csv")), "paced")
    took = time.monotonic() - started
    check(0.45 <= took < 5, f"50 samples at 100 Hz took {took:.2f} s")
    bad = os.path.join(tmp, "bad.csv")
    open(bad, "w").write("t,bx,by,bz\n0,1,2,3\n0.1,1,north,3\n")
    r = run("acquire", "--device", f"file:{bad}", "--output", os.path.join(tmp, "b.csv"))
    check(r.returncode == 1 and f"file:{bad}:3: column 'by': 'north'" in r.stderr and
          "stopped after 1 samples" in r.stderr, r.stderr)
    print(f"file: replay exact, realtime took {took:.2f} s for 0.49 s of data")
    file_and_fit_agree(tmp)


def file_and_fit_agree(tmp):
    """The file: back-end reads sample files with fit's reader (common/):
    what one takes the other takes, and what one refuses the other refuses
    with the same words. Each case once diverged."""
    spiral = [(50000 * math.cos(0.7 * k) * math.sin(0.3 * k + 0.2),
               50000 * math.sin(0.7 * k) * math.sin(0.3 * k + 0.2),
               50000 * math.cos(0.3 * k + 0.2)) for k in range(40)]
    body = "".join(f"{x:.3f},{y:.3f},{z:.3f}\n" for x, y, z in spiral)
    long_number = "0." + "0" * 66 + "5e67"  # 72 characters: 5 nT
    cases = {
        "quoted": "bx,by,bz\n" + "".join(f'"{x:.3f}","{y:.3f}",{z:.3f}\n'  # a spreadsheet's
                                          for x, y, z in spiral),
        "long-number": "bx,by,bz\n" + f"{long_number},1,2\n" + body,
        "long-comment": "# " + "x" * 5000 + "\nbx,by,bz\n" + body,
        "duplicate-note": "bx,by,bz,note,note\n" + body.replace("\n", ",a,b\n"),
    }
    for name, text in cases.items():
        path = os.path.join(tmp, f"{name}.csv")
        open(path, "w").write(text)
        acquired = run("acquire", "--device", f"file:{path}", "--output",
                       os.path.join(tmp, f"{name}.out.csv"), "--quiet")
        fitted = run("fit", path, "--field", "50000", "--json")
        if name == "duplicate-note":
            why = "duplicate column 'note' (columns 4 and 5)"
            check(acquired.returncode == 1 and f"file:{path}:1: {why}" in acquired.stderr,
                  acquired.stderr)
            check(fitted.returncode == 1 and f"{path}:1: {why}" in fitted.stderr, fitted.stderr)
            continue
        ok(acquired, f"acquire file:{name}")
        check(fitted.returncode == 0, f"fit {name}: {fitted.stderr}")
        _, table, _ = rows(os.path.join(tmp, f"{name}.out.csv"))
        check(len(table) == json.loads(fitted.stdout)["samples"], f"{name}: {len(table)} rows")
        if name == "long-number":
            check(table[0][1:4] == [5.0, 1.0, 2.0], table[0])
    print("file: and fit agree on quoted values, a 72-digit number, a 5000-byte comment and "
          "a duplicate column")


def main():
    global CLI
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    CLI = os.path.join(sys.argv[1], "fluxcal-cli")
    name = "test_" + sys.argv[2].replace("-", "_")
    test = globals().get(name)
    if test is None:
        sys.exit(f"no test {sys.argv[2]}")
    if "fakedev(" in test.__code__.co_names or name.startswith(("test_usb", "test_hid",
                                                                  "test_enumerate")):
        try:
            import gi
            gi.require_version("UMockdev", "1.0")
        except (ImportError, ValueError) as e:
            print(f"skipped: umockdev's GI bindings are missing ({e})")
            sys.exit(77)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            test(tmp)
        except AssertionError as e:
            print(f"FAIL {sys.argv[2]}: {e}")
            sys.exit(1)


if __name__ == "__main__":
    main()
