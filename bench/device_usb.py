#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Sustained readings per second through the usb: back-end under umockdev
emulation (tests/device/fakedev.py), and the CPU the reading process spends
per reading, against the frame decoder alone on frames in memory in the
same run (the reference: what the transport adds).

usage: /usr/bin/python3 bench/device_usb.py BUILD_DIR [FRAMES]
(needs umockdev and python3-gi; target: >= 100000 readings/s)"""
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def measure(command):
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    m = re.search(r"in ([\d.]+) s: (\d+) readings/s, ([\d.]+) us CPU", out)
    return float(m.group(2)), float(m.group(3)), out


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    binary = os.path.join(sys.argv[1], "bench", "bench_device_read")
    frames = sys.argv[2] if len(sys.argv) == 3 else "1000000"
    fakedev = [sys.executable, os.path.join(HERE, "..", "tests", "device", "fakedev.py"), "usb",
               "--frames", frames, "--"]
    for transfers in (4, 8, 16):
        rate, cpu, _ = measure(fakedev + [binary, f"usb:1209:0001,transfers={transfers}", frames])
        ref_rate, ref_cpu, _ = measure([binary, "--decode-only", frames])
        print(f"usb, {transfers:2d} transfers in flight: {rate:9.0f} readings/s "
              f"({rate / 1e5:.1f}x the 100000/s target), {cpu:.3f} us CPU per reading; "
              f"decoding alone {ref_rate:9.0f}/s, {ref_cpu:.3f} us: the transport costs "
              f"{cpu / ref_cpu:.1f}x the decoding")


if __name__ == "__main__":
    main()
