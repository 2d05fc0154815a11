# SPDX-License-Identifier: GPL-3.0-or-later
"""Gyro-aided calibration (fit --gyro, fluxcal.fit(gyro=)) against magyc's
MAGYC-LS and MAGYC-NLS (the magyc package, S. Rodriguez-Martinez and
G. Troni), on the same simulated readings in the same run: Table 1's sensor
mounted at (1.5, -1, 2.5) deg from the gyro's frame, 1 nT noise, a gyro of
0.001 rad/s noise with a bias or none, 10 Hz (and 100 Hz: magyc differences
the readings, which a coarse rate penalises), a tumble or an aircraft's flight.

magyc fits m = S b + h with S symmetric of determinant 1: no scale and no
rotation into the gyro's frame. So the figures are the ones both methods
determine: the calibration's shape error (for 500 true field directions,
the corrected field's modulus over its mean, its RMS departure from 1, times
|B| = 50000 nT: what a hard- and soft-iron error leaves; scale and rotation
do not count), and the hard-iron offset's error (nT). The ratio is fluxcal's
over each magyc method's (below 1: fluxcal nearer the truth), median over
seeds. Each with a gyro bias of 0 and of (0.01, -0.005, 0.002) rad/s:
MAGYC-LS and -NLS take none, MAGYC-BFG estimates one, as fluxcal does.

usage: python3 bench/gyro_magyc.py [SEEDS] [COUNT]
(needs fluxcal importable, numpy, and magyc with gtsam and jax: pip install magyc)"""
import sys
import warnings

import fluxcal
import numpy as np

try:
    from magyc import magyc_bfg, magyc_ls, magyc_nls
except ImportError as error:
    sys.exit(f"bench/gyro_magyc.py needs magyc (pip install magyc): {error}")

TRUTH_BIAS, TRUTH_SCALE, TRUTH_ANGLES = (53.0, 26.0, 81.0), (1.002, 1.001, 0.998), (0.15, 0.08,
                                                                                    -0.03)
GYRO_BIAS = np.array([0.01, -0.005, 0.002])
FIELD = 50000.0


def truth_matrix():
    """A K and the offset A K b of the model B2 = A K (B + b)."""
    a, b, g = np.radians(TRUTH_ANGLES)
    ak = np.array([[1, a, b], [0, 1, g], [0, 0, 1]]) @ np.diag(TRUTH_SCALE)
    return ak, ak @ np.array(TRUTH_BIAS)


def directions(count=500, seed=0):
    d = np.random.default_rng(seed).normal(size=(count, 3))
    return FIELD * d / np.linalg.norm(d, axis=1, keepdims=True)


def shape_error(correct):
    """The corrected field's modulus spread over the test directions, nT."""
    ak, offset = truth_matrix()
    raw = directions() @ ak.T + offset
    size = np.linalg.norm(correct(raw), axis=1)
    return FIELD * np.sqrt(np.mean((size / size.mean() - 1.0) ** 2))


METHODS = (("magyc-ls", magyc_ls), ("magyc-nls", magyc_nls), ("magyc-bfg", magyc_bfg))


def run(seed, count, vehicle, gyro_bias, rate):
    sim = fluxcal.simulate(vehicle=vehicle, mount_deg=(1.5, -1.0, 2.5), count=count, seed=seed,
                           rate=rate)
    rates = sim.gyro_rad_s + gyro_bias
    _, offset = truth_matrix()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cal = fluxcal.fit(sim.samples, field=FIELD, times=sim.t_s, gyro=rates)
    ours = cal.affine()
    rows = {"fluxcal": (shape_error(lambda raw: (raw - ours.offset_nT) @ ours.matrix.T),
                        np.linalg.norm(ours.offset_nT - offset))}
    for name, method in METHODS:
        out = method(sim.samples, rates, sim.t_s)
        hard, soft = np.asarray(out[0]).ravel(), np.asarray(out[1])
        inverse = np.linalg.inv(soft)
        rows[name] = (shape_error(lambda raw, h=hard, m=inverse: (raw - h) @ m.T),
                      np.linalg.norm(hard - offset))
    return rows


def main():
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 1500
    names = ["fluxcal"] + [name for name, _ in METHODS]
    for vehicle, rate, gyro_bias in (("tumble", 10, np.zeros(3)), ("tumble", 10, GYRO_BIAS),
                                     ("tumble", 100, np.zeros(3)),
                                     ("aircraft", 10, np.zeros(3)),
                                     ("aircraft", 10, GYRO_BIAS)):
        n = count * rate // 10  # the same span of time
        runs = [run(seed, n, vehicle, gyro_bias, rate) for seed in range(1, seeds + 1)]
        print(f"{vehicle}, gyro bias {tuple(gyro_bias)} rad/s: {seeds} seeds of {n} "
              f"readings at {rate} Hz (medians, nT)")
        for name in names:
            shape = np.median([r[name][0] for r in runs])
            hard = np.median([r[name][1] for r in runs])
            ratio = np.median([r["fluxcal"][0] / r[name][0] for r in runs])
            ratio_h = np.median([r["fluxcal"][1] / r[name][1] for r in runs])
            print(f"  {name:10s} shape error {shape:9.3f}  hard-iron error {hard:9.2f}" +
                  ("" if name == "fluxcal" else f"   fluxcal / it: {ratio:.3f}, {ratio_h:.3f}"))


if __name__ == "__main__":
    main()
