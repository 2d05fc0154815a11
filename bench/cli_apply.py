#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal-cli apply and fit on big files, against numpy in the same run.

    python3 bench/cli_apply.py build/cli/fluxcal-cli [--rows N]

apply: fluxcal-cli against a numpy loadtxt -> correction -> savetxt pipeline
doing the same job (same columns, full precision), on the same file; the
ratio is what counts (target: >= 3x faster), and the peak RSS of apply on
files of N and 2N rows (target: <= 16 MB whatever the size). With polars
installed (pip install polars), also polars doing the same correction
(read_csv, three column expressions, write_csv) on the same file with one
thread and with as many as apply uses by default, against apply --threads 1
and apply (issue 13's target: apply at least as fast with the same cores).
fit: 10^6 rows end to end, time and peak RSS (target <= 0.4 s). Needs numpy
(pip install numpy) and GNU time (apt-get install time)."""
import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROUNDS = 5


def timed(cmd):
    """Wall time and peak RSS (MB) of a command. The RSS comes from GNU time
    (Debian package 'time'): a child forked from this process would count
    this process's pages (numpy, the loaded arrays) in its own peak."""
    start = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE)
    elapsed = time.perf_counter() - start
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed: {p.stderr.decode()}")
    return elapsed, int(p.stderr.decode().split()[-1]) / 1024.0


def numpy_apply(cal, src, dst):
    """The same correction with numpy: u = K^-1 A^-1 b2 - b, at full precision."""
    with open(src) as f:
        skip = 0
        comments = []
        for line in f:
            skip += 1
            if not line.startswith("#"):
                header = line.strip()
                break
            comments.append(line.rstrip("\n"))
    data = np.loadtxt(src, delimiter=",", skiprows=skip, comments="#")
    cols = header.split(",")
    ix, iy, iz = (cols.index(c) for c in ("bx", "by", "bz"))
    a, be, g = np.radians(cal["nonorthogonality_deg"])
    k, b = np.array(cal["scale"]), np.array(cal["bias_nT"])
    z = data[:, iz]
    y = data[:, iy] - g * z
    x = data[:, ix] - a * y - be * z
    data[:, ix], data[:, iy], data[:, iz] = x / k[0] - b[0], y / k[1] - b[1], z / k[2] - b[2]
    np.savetxt(dst, data, fmt="%.17g", delimiter=",", header="\n".join(comments + [header]),
               comments="")


POLARS_APPLY = """
import json, math, sys, time
import polars as pl
cal, src, dst = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
a, be, g = (math.radians(v) for v in cal["nonorthogonality_deg"])
k, b = cal["scale"], cal["bias_nT"]
start = time.perf_counter()
df = pl.read_csv(src, comment_prefix="#")
z = pl.col("bz")
y = pl.col("by") - g * z
x = pl.col("bx") - a * y - be * z
df = df.with_columns((x / k[0] - b[0]).alias("bx"), (y / k[1] - b[1]).alias("by"),
                     (z / k[2] - b[2]).alias("bz"))
df.write_csv(dst)
print(time.perf_counter() - start)
"""


def polars_apply(cal_path, src, dst, threads):
    """Seconds polars takes for the same correction (its import left out),
    with POLARS_MAX_THREADS threads."""
    env = dict(os.environ, POLARS_MAX_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", POLARS_APPLY, cal_path, src, dst], env=env,
                         capture_output=True, text=True, check=True).stdout
    return float(out.strip())


def first_rows(name, n=1000):
    with open(name) as f:
        lines = [line for line in f if not line.startswith("#")][1:n + 1]
    return np.array([[float(x) for x in line.split(",")] for line in lines])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cli")
    ap.add_argument("--rows", type=int, default=2_000_000)
    args = ap.parse_args()
    cli = os.path.abspath(args.cli)
    with tempfile.TemporaryDirectory() as tmp:

        def path(name):
            return os.path.join(tmp, name)

        subprocess.run([cli, "acquire", "--quiet", "--device", "sim:seed=5",
                        "--output", path("cal.csv")], check=True)
        subprocess.run([cli, "fit", path("cal.csv"), "--field", "50000",
                        "--output", path("cal.json")], check=True, stdout=subprocess.DEVNULL)
        cal = json.load(open(path("cal.json")))
        rss = {}
        for rows in (args.rows, 2 * args.rows):
            src = path(f"in{rows}.csv")
            subprocess.run([cli, "acquire", "--quiet", "--device", f"sim:seed=9,count={rows}",
                            "--output", src], check=True)
            t_cli, rss[rows] = timed([cli, "apply", "--cal", path("cal.json"), src,
                                      "--output", path(f"out{rows}.csv")])
            if rows == args.rows:
                start = time.perf_counter()
                numpy_apply(cal, src, path("numpy.csv"))
                t_np = time.perf_counter() - start
                # The same job: the same numbers to rounding either way.
                a, b = (first_rows(path(n)) for n in (f"out{rows}.csv", "numpy.csv"))
                assert np.allclose(a, b, rtol=1e-12, atol=0), "fluxcal and numpy disagree"
                mb = os.path.getsize(src) / 1e6
                print(f"apply {rows} rows ({mb:.0f} MB): fluxcal-cli {t_cli:.2f} s, "
                      f"numpy loadtxt/savetxt {t_np:.2f} s: {t_np / t_cli:.1f}x faster "
                      f"(target >= 3x) [{'PASS' if t_np / t_cli >= 3 else 'FAIL'}]")
                if importlib.util.find_spec("polars") is not None:
                    # alternating, best of ROUNDS each: a shared machine's noise
                    # (2-3x between runs here) hits both sides alike
                    cores = len(os.sched_getaffinity(0))
                    for threads in sorted({1, min(cores, 8)}):
                        own, pl = [], []
                        for _ in range(ROUNDS):
                            own.append(timed([cli, "apply", "--threads", str(threads), "--cal",
                                              path("cal.json"), src, "--output",
                                              path("own.csv")])[0])
                            pl.append(polars_apply(path("cal.json"), src, path("polars.csv"),
                                                   threads))
                            a, b = (first_rows(path(n)) for n in ("own.csv", "polars.csv"))
                            assert np.allclose(a, b, rtol=1e-12, atol=0), \
                                "fluxcal and polars disagree"
                            os.remove(path("own.csv"))
                        t_own, t_pl = min(own), min(pl)
                        print(f"  {threads} thread(s), best of {ROUNDS}: fluxcal-cli apply "
                              f"{t_own:.2f} s (worst {max(own):.2f}), polars read_csv/"
                              f"with_columns/write_csv {t_pl:.2f} s (worst {max(pl):.2f}): "
                              f"fluxcal-cli takes {t_own / t_pl:.2f}x its time (target <= 1) "
                              f"[{'PASS' if t_own <= t_pl else 'FAIL'}]")
            os.remove(src)
            os.remove(path(f"out{rows}.csv"))
        worst = max(rss.values())
        print("apply peak RSS: " + ", ".join(f"{r} rows {m:.1f} MB" for r, m in rss.items()) +
              f" (target <= 16 MB) [{'PASS' if worst <= 16 else 'FAIL'}]")
        src = path("fit.csv")
        subprocess.run([cli, "acquire", "--quiet", "--device", "sim:seed=3,count=1000000",
                        "--output", src], check=True)
        t_fit, rss_fit = timed([cli, "fit", src, "--field", "50000", "--output",
                                path("fit.json")])
        print(f"fit 1000000 rows end to end (parse + fit + summary): {t_fit:.2f} s, "
              f"peak RSS {rss_fit:.1f} MB (target <= 0.4 s) "
              f"[{'PASS' if t_fit <= 0.4 else 'FAIL'}]")


if __name__ == "__main__":
    main()
