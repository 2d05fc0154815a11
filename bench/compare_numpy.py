#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""The same batch fit in numpy/scipy, timed on the same data in the same
run as libfluxcal's (through bench_speed --fit-file), reported as ratios.

The reference does what fluxcal_fit does: the algebraic ellipsoid
y'Qy + g'y = 1 by least squares, Cholesky to the model's parameters, then
scipy.optimize.least_squares (Levenberg-Marquardt, analytic Jacobian) on the
modulus residual.

usage: compare_numpy.py BENCH_SPEED_BINARY
"""
import subprocess
import sys
import tempfile
import time

import numpy as np

FIELD = 50000.0
DEG = np.pi / 180.0
TRUTH = np.array([53.0, 26.0, 81.0, 1.002, 1.001, 0.998, 0.15 * DEG, 0.08 * DEG, -0.03 * DEG])


def simulate(n, rng):
    d = rng.normal(size=(n, 3))
    b = FIELD * d / np.linalg.norm(d, axis=1, keepdims=True) + rng.normal(size=(n, 3))
    bx, by, bz, kx, ky, kz, a, be, g = TRUTH
    ak = np.array([[kx, a * ky, be * kz], [0.0, ky, g * kz], [0.0, 0.0, kz]])
    return np.ascontiguousarray((b + TRUTH[:3]) @ ak.T)


def correct(x, raw):
    bx, by, bz, kx, ky, kz, a, be, g = x
    w0 = raw[:, 0] - a * raw[:, 1] + (a * g - be) * raw[:, 2]
    w1 = raw[:, 1] - g * raw[:, 2]
    w2 = raw[:, 2]
    return np.stack([w0 / kx - bx, w1 / ky - by, w2 / kz - bz], axis=1), (w0, w1, w2)


def residual(x, raw):
    u, _ = correct(x, raw)
    return np.linalg.norm(u, axis=1) - FIELD


def jacobian(x, raw):
    bx, by, bz, kx, ky, kz, a, be, g = x
    u, (w0, w1, w2) = correct(x, raw)
    e = u / np.linalg.norm(u, axis=1, keepdims=True)
    ex, ey = e[:, 0] / kx, e[:, 1] / ky
    r1, r2 = raw[:, 1], raw[:, 2]
    return np.stack([-e[:, 0], -e[:, 1], -e[:, 2],
                     -ex * w0 / kx, -ey * w1 / ky, -e[:, 2] * w2 / kz ** 2,
                     ex * (g * r2 - r1), -ex * r2, ex * a * r2 - ey * r2], axis=1)


def algebraic_fit(raw):
    """The closed-form ellipsoid: x = [b, k, alpha beta gamma (rad)]."""
    mean = raw.mean(axis=0)
    y = raw - mean
    spread = np.sqrt((y ** 2).sum(axis=1).mean())
    y = y / spread
    design = np.column_stack([y[:, 0] ** 2, y[:, 1] ** 2, y[:, 2] ** 2, 2 * y[:, 0] * y[:, 1],
                              2 * y[:, 0] * y[:, 2], 2 * y[:, 1] * y[:, 2], y])
    theta = np.linalg.lstsq(design, np.ones(len(y)), rcond=None)[0]
    q = np.array([[theta[0], theta[3], theta[4]], [theta[3], theta[1], theta[5]],
                  [theta[4], theta[5], theta[2]]])
    centre = -0.5 * np.linalg.solve(q, theta[6:])
    q *= (FIELD / spread) ** 2 / (centre @ q @ centre + 1.0)
    m = np.linalg.cholesky(q).T
    ak = np.linalg.inv(m)
    k = np.diag(ak)
    c_raw = mean + spread * centre
    return np.concatenate([m @ c_raw, k, [ak[0, 1] / k[1], ak[0, 2] / k[2], ak[1, 2] / k[2]]])


def numpy_fit(raw):
    """The algebraic start refined by Levenberg-Marquardt: the estimator fluxcal_fit is."""
    from scipy.optimize import least_squares
    return least_squares(residual, algebraic_fit(raw), jac=jacobian, method="lm",
                         args=(raw,)).x


def best_time(fn, reps, rounds=5):
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(reps):
            result = fn()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best, result


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    binary = sys.argv[1]
    rng = np.random.default_rng(1)
    print(f"numpy {np.__version__}, scipy {__import__('scipy').__version__}")
    for n, reps in ((80, 200), (1000000, 1)):
        raw = simulate(n, rng)
        with tempfile.NamedTemporaryFile(suffix=".f64") as f:
            raw.tofile(f.name)
            c_time = float(subprocess.check_output([binary, "--fit-file", f.name, str(n)]))
        py_time, x = best_time(lambda raw=raw: numpy_fit(raw), reps, 5 if n <= 1000 else 2)
        bias_err = np.abs(x[:3] - TRUTH[:3]).max()
        print(f"n = {n:>7}: libfluxcal {c_time * 1e6:12.1f} us, "
              f"numpy/scipy {py_time * 1e6:12.1f} us, ratio {py_time / c_time:7.1f}x  "
              f"(reference bias error {bias_err:.3f} nT)")


if __name__ == "__main__":
    main()
