#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""fluxcal.fit through the Python binding against a plain numpy
least-squares ellipsoid fit of the same readings, timed in this one
script, reported as ratios (the binding's overhead included: array checks,
the ctypes call, the figures and the Calibration object).

The reference is the textbook algebraic fit (compare_numpy.algebraic_fit):
the quadric y'Qy + g'y = 1 by np.linalg.lstsq on the centred, scaled
readings, then the centre and the Cholesky factor of Q turned into bias,
scale and the three angles. It has no iterations, no covariance and no observability
check, so it is a floor for what a numpy user would write.

usage: FLUXCAL_LIBRARY=build/lib/libfluxcal.so.1 \\
       PYTHONPATH=bindings/python/src python3 bench/python_fit.py
"""
import importlib.util
import os
import sys

import fluxcal
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare_numpy import FIELD, algebraic_fit, best_time, numpy_fit  # noqa: E402


def same_estimator():
    """compare_numpy.py's numpy/scipy maximum-likelihood fit (the estimator
    fluxcal_fit is), when scipy is there."""
    return numpy_fit if importlib.util.find_spec("scipy") is not None else None


def main():
    print(f"fluxcal {fluxcal.__version__} on libfluxcal {fluxcal.library_version} "
          f"({fluxcal.library_path}), numpy {np.__version__}")
    full = same_estimator()
    for n, reps, rounds in ((80, 2000, 7), (1000000, 1, 5)):
        run = fluxcal.simulate(seed=1, count=n)
        ours, cal = best_time(lambda run=run: fluxcal.fit(run.samples, field=FIELD), reps, rounds)
        theirs, x = best_time(lambda run=run: algebraic_fit(run.samples), reps, rounds)
        bias = x[:3]
        print(f"n = {n:>7}: fluxcal.fit {ours * 1e6:10.1f} us, numpy lstsq ellipsoid "
              f"{theirs * 1e6:10.1f} us, ratio {theirs / ours:5.2f}x  (bias error: fluxcal "
              f"{np.abs(cal.bias_nT - run.truth.bias_nT).max():.3f} nT, numpy "
              f"{np.abs(bias - run.truth.bias_nT).max():.3f} nT)")
        if full is not None:
            scipy_time, _ = best_time(lambda run=run: full(run.samples), max(1, reps // 10), rounds)
            print(f"           the same ML estimator in numpy + scipy.optimize.least_squares "
                  f"{scipy_time * 1e6:10.1f} us, ratio {scipy_time / ours:5.2f}x")
    overhead_at_80()


def overhead_at_80(rounds=40, calls=300):
    """fluxcal.fit against the bare ctypes call of the C function it makes
    (fluxcal_calibrate, with the same options and a workspace made once),
    in alternating rounds; the best of each, and their difference. Target:
    within 10 us (issue 14)."""
    native, byref = fluxcal._native, fluxcal._native.ctypes.byref
    run = fluxcal.simulate(seed=1, count=80)
    options = native.fresh(native.CALIBRATE_OPTIONS)
    options.field_nT = FIELD
    result = native.fresh(native.CALIBRATE_RESULT)
    ws = np.empty(-(-native.CALIBRATE_WORKSPACE_SIZE // 8))

    def bare():
        return native.lib.fluxcal_calibrate(byref(options), 80, run.samples.ctypes.data, None,
                                            ws.ctypes.data, native.CALIBRATE_WORKSPACE_SIZE,
                                            byref(result))

    def wrapped():
        return fluxcal.fit(run.samples, field=FIELD)

    best_bare = best_fit = float("inf")
    for _ in range(rounds):
        best_bare = min(best_bare, best_time(bare, calls, 1)[0])
        best_fit = min(best_fit, best_time(wrapped, calls, 1)[0])
    print(f"n =      80: fluxcal.fit {best_fit * 1e6:.1f} us, the bare ctypes call of "
          f"fluxcal_calibrate {best_bare * 1e6:.1f} us: the binding adds "
          f"{(best_fit - best_bare) * 1e6:.1f} us (target <= 10 us)")

if __name__ == "__main__":
    main()
