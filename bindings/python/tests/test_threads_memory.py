# SPDX-License-Identifier: GPL-3.0-or-later
"""Threads and long runs: the library is called without the GIL, fits in
threads give what they give serially, and 10^5 calls do not grow memory."""
from __future__ import annotations

import ctypes
import gc
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import fluxcal
import numpy as np
import pytest
from fluxcal import _native

RUNS = [fluxcal.simulate(seed=s, count=2000, ref=0.5 if s % 2 else None) for s in range(1, 17)]


def fit_run(run):
    if run.reference is not None:
        return fluxcal.fit(run.samples, reference=run.reference).to_json()
    return fluxcal.fit(run.samples, field=50000, method="ekf").to_json()


def test_concurrent_fits_equal_serial_fits():
    serial = [fit_run(run) for run in RUNS]
    with ThreadPoolExecutor(max_workers=4) as pool:
        for _ in range(3):
            assert list(pool.map(fit_run, RUNS)) == serial


def test_the_gil_is_released_during_a_long_call():
    big = fluxcal.simulate(seed=5, count=300000).samples
    options = _native.fresh(_native.CALIBRATE_OPTIONS)
    options.field_nT = 50000.0
    result = _native.fresh(_native.CALIBRATE_RESULT)
    workspace = np.empty(_native.CALIBRATE_WORKSPACE_SIZE // 8 + 1)
    ticks = [0]
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks[0] += 1

    counter = threading.Thread(target=count)
    counter.start()
    try:
        before = ticks[0]
        status = _native.lib.fluxcal_calibrate(ctypes.byref(options), big.shape[0],
                                               big.ctypes.data, None, workspace.ctypes.data,
                                               _native.CALIBRATE_WORKSPACE_SIZE,
                                               ctypes.byref(result))
        during = ticks[0] - before
    finally:
        done.set()
        counter.join()
    assert status == 0
    # With the GIL held for the whole call the counter could not move at all.
    assert during > 1000, during


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS")


def test_no_memory_growth_over_100000_calls():
    if "libasan" in os.environ.get("LD_PRELOAD", ""):
        pytest.skip("AddressSanitizer's quarantine keeps freed memory; the release run measures")
    run = fluxcal.simulate(seed=3)
    cal = fluxcal.fit(run.samples, field=50000)
    ekf = fluxcal.Ekf(50000)

    def calls(n):
        for i in range(n):
            kind = i % 4
            if kind == 0:
                fluxcal.fit(run.samples, field=50000)
            elif kind == 1:
                cal.apply(run.samples)
            elif kind == 2:
                ekf.update(run.samples[i % 80])
            else:
                fluxcal.Calibration.from_json(cal.to_json()) if i % 400 == 3 else ekf.estimate

    # The allocators settle in steps of up to about 1 MB over the first
    # few ten thousand calls; a leak keeps growing with the calls instead.
    calls(20000)
    gc.collect()
    objects, before = len(gc.get_objects()), rss_kib()
    calls(100000)
    gc.collect()
    growth = rss_kib() - before
    # The smallest thing a call could leak (a ctypes struct, an array
    # header) is ~100 bytes: 10 MB over 10^5 calls.
    assert growth < 4096, f"RSS grew by {growth} KiB over 10^5 calls"
    assert len(gc.get_objects()) - objects < 100
