#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes the fuzzers' seed corpus (checked in under fuzz/corpus/) from the
test fixtures' devices: the two HID descriptor layouts, frame streams with
gaps, corruption and splits, and a few hand-made edge cases; and for the
core's API, readings of a sensor on a sphere, hostile numbers and the
degenerate set that once hung the eigensolver.
    python3 fuzz/make_corpus.py"""
import math
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "device"))
import fixtures  # noqa: E402


def write(kind, name, data):
    folder = os.path.join(HERE, "corpus", kind)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


def core_input(mode, values):
    """fuzz_core.c's layout: a mode byte, then doubles (a field, readings
    x y z, then one reference per reading)."""
    return bytes([mode]) + struct.pack(f"<{len(values)}d", *values)


def sphere(n, offset=(300.0, -200.0, 4000.0), radius=50000.0):
    readings = []
    for i in range(n):
        z = 1 - (2 * i + 1) / n
        r = (1 - z * z) ** 0.5
        p = i * 2.399963229728653
        readings += [radius * r * math.cos(p) * 1.01 + offset[0],
                     radius * r * math.sin(p) + offset[1], radius * z + offset[2]]
    return readings


def core_corpus():
    n = 40
    write("core", "sphere_batch", core_input(1, [50000.0] + sphere(n) + [50000.0] * n))
    write("core", "sphere_ekf", core_input(3, [50000.0] + sphere(n) + [50000.0] * n))
    write("core", "sphere_reference", core_input(11, [50000.0] + sphere(n) + [50000.0] * n))
    write("core", "sphere_relative", core_input(5, [50000.0] + sphere(n) + [50000.0] * n))
    hostile = sphere(n)
    for k, v in enumerate([float("nan"), float("inf"), 1e300, -1.7e308, 5e-324, 1e9]):
        hostile[7 * k] = v
    write("core", "hostile_ekf", core_input(3, [50000.0] + hostile + [50000.0] * n))
    degenerate = [1e9, 1e-310, 1.0] + [0.0] * 150
    write("core", "degenerate", core_input(0, [50000.0] + degenerate + [50000.0] * 51))
    write("core", "degenerate_ekf", core_input(2, [50000.0] + degenerate + [50000.0] * 51))


def main():
    for layout in fixtures.LAYOUTS:
        d = fixtures.hid_descriptor(layout)
        write("hid_descriptor", f"layout_{layout}", d)
        write("hid_descriptor", f"layout_{layout}_truncated", d[: len(d) // 2])
    write("hid_descriptor", "push_pop", bytes([0xA4, 0x05, 0x20, 0xB4, 0xB4]))
    write("hid_descriptor", "long_item", bytes([0xFE, 0x02, 0x00, 0x01, 0x02, 0xC0]))
    write("hid_descriptor", "usage_range", bytes([0x05, 0x20, 0x09, 0x83, 0xA1, 0x00, 0x19,
                                                  0x85, 0x29, 0x87, 0x0A, 0x85, 0x04]))
    frames = b"".join(fixtures.usb_frame(k, k) for k in range(6))
    write("usb_frames", "six_frames", b"\x28" + frames)
    write("usb_frames", "split_7", b"\x07" + frames)
    gap = fixtures.usb_frame(0, 0) + fixtures.usb_frame(9, 1) + fixtures.usb_frame(10, 2)
    write("usb_frames", "gap", b"\x10" + gap)
    bad = fixtures.usb_frame(0, 0) + fixtures.usb_frame(1, 1, corrupt=True) + \
        fixtures.usb_frame(2, 2)
    write("usb_frames", "corrupt", b"\x03" + bad)
    write("usb_frames", "garbage", b"\x01FXFXFX\x01\x00" + frames[:57] + b"FX")
    core_corpus()
    wrap = fixtures.usb_frame(0xFFFFFFFF, 0) + fixtures.usb_frame(0, 1)
    write("usb_frames", "wrap", b"\x30" + wrap)
    nan_scale = bytearray(fixtures.usb_frame(0, 0))
    nan_scale[28:32] = struct.pack("<f", float("nan"))
    write("usb_frames", "nan_scale", b"\x02" + bytes(nan_scale))


if __name__ == "__main__":
    main()
