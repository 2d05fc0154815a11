# SPDX-License-Identifier: GPL-3.0-or-later
"""Temperature terms (fit with a temp column, fluxcal.fit(temperature=)):
fluxcal against a plain 15-parameter maximum-likelihood fit written with
scipy.optimize.least_squares (the modulus residual |u(T)| - |B|, the same
model, started at the truth so it finds the optimum), on the same readings
in the same run. The figure is the calibration error at 10, 25 and 40 degC
(RMS over seeds of the corrected field's vector error over 200 directions),
fluxcal's over scipy's: the issue's target is 1.25 at most.

usage: python3 bench/thermal_scipy.py [SEEDS]   (needs fluxcal importable, numpy, scipy)"""
import math
import sys
import warnings

import fluxcal
import numpy as np
from scipy.optimize import least_squares

B0, K0, ANGLES = (53.0, 26.0, 81.0), (1.002, 1.001, 0.998), (0.15, 0.08, -0.03)
B1, K1 = (1.0, -0.6, 0.8), (2e-5, -1e-5, 3e-5)


def at(theta, t0, t):
    """The nine (bias, scale, angles in degrees) at temperature t."""
    dt = t - t0
    return (theta[0:3] + theta[9:12] * dt, theta[3:6] * (1 + theta[12:15] * dt), theta[6:9])


def truth_theta():
    return np.concatenate([B0, K0, ANGLES, B1, K1]).astype(float)


def sweep(count, seed, noise=1.0):
    rng = np.random.default_rng(seed)
    phase = 2.0 * np.arange(count) / count
    temps = 10 + 30 * np.where(phase < 1, phase, 2 - phase)
    d = rng.normal(size=(count, 3))
    field = 50000 * d / np.linalg.norm(d, axis=1, keepdims=True)
    field += rng.normal(0, noise, field.shape)
    raw = np.empty_like(field)
    theta = truth_theta()
    for i, t in enumerate(temps):
        b, k, a = at(theta, 25.0, t)
        raw[i] = fluxcal.Parameters(b, k, a).forward(field[i])
    return raw, temps


def correct(theta, t0, raw, temps):
    """u = K(T)^-1 A^-1 raw - b(T), vectorised."""
    out = np.empty_like(raw)
    for i, t in enumerate(temps):
        b, k, a = at(theta, t0, t)
        al, be, ga = np.radians(a)
        x, y, z = raw[i]
        w = (x - al * y + (al * ga - be) * z, y - ga * z, z)
        out[i] = np.divide(w, k) - b
    return out


def scipy_fit(raw, temps):
    t0 = float(np.mean(temps))
    start = truth_theta()
    start[0:3] += start[9:12] * (t0 - 25.0)
    start[3:6] *= 1 + start[12:15] * (t0 - 25.0)

    def residual(theta):
        return np.linalg.norm(correct(theta, t0, raw, temps), axis=1) - 50000.0

    scale = np.array([1, 1, 1, 1e-5, 1e-5, 1e-5, 1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2,
                      1e-6, 1e-6, 1e-6])
    fit = least_squares(residual, start, x_scale=scale, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return fit.x, t0


DIRECTIONS = None


def field_error(theta, t0, t):
    """RMS vector error of the correction at temperature t over 200 directions."""
    global DIRECTIONS
    if DIRECTIONS is None:
        k = np.arange(200)
        z = 1 - (2 * k + 1) / 200
        r = np.sqrt(1 - z * z)
        phi = k * math.pi * (3 - math.sqrt(5))
        DIRECTIONS = 50000 * np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    b, k, a = at(truth_theta(), 25.0, t)
    raw = fluxcal.Parameters(b, k, a).forward(DIRECTIONS)
    u = correct(theta, t0, raw, np.full(200, t))
    return float(np.sqrt(np.mean(np.sum((u - DIRECTIONS) ** 2, axis=1))))


def main():
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    temps_at = (10.0, 25.0, 40.0)
    ours = np.zeros(3)
    theirs = np.zeros(3)
    nine = np.zeros(3)
    for seed in range(1, seeds + 1):
        raw, temps = sweep(600, seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fluxcal.CalibrationWarning)
            cal = fluxcal.fit(raw, field=50000, temperature=temps)
            plain = fluxcal.fit(raw, field=50000)
        t = cal.temperature
        theta = np.concatenate([cal.bias_nT, cal.scale, cal.nonorthogonality_deg,
                                t["bias_tempco_nT_per_K"], t["scale_tempco_per_K"]])
        reference, t0 = scipy_fit(raw, temps)
        theta9 = np.concatenate([plain.bias_nT, plain.scale, plain.nonorthogonality_deg,
                                 np.zeros(6)])
        for j, temp in enumerate(temps_at):
            ours[j] += field_error(theta, t["t0_C"], temp) ** 2
            theirs[j] += field_error(reference, t0, temp) ** 2
            nine[j] += field_error(theta9, 25.0, temp) ** 2
    print(f"{seeds} seeds: 600 readings, 10 to 40 degC and back, 1 nT noise; bias tempcos "
          f"{B1} nT/K, scale tempcos {tuple(1e6 * v for v in K1)} ppm/K\n")
    print("| at | fluxcal (15) | scipy least_squares (15) | ratio (target <= 1.25) | "
          "the nine-parameter fit |\n|---|---|---|---|---|")
    for j, temp in enumerate(temps_at):
        a, b, c = (math.sqrt(v[j] / seeds) for v in (ours, theirs, nine))
        print(f"| {temp:.0f} degC | {a:.4f} nT | {b:.4f} nT | {a / b:.3f} | {c:.2f} nT |")


if __name__ == "__main__":
    main()
