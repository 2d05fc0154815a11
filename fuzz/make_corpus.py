#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes the fuzzers' seed corpus (checked in under fuzz/corpus/) from the
test fixtures' devices: the two HID descriptor layouts, frame streams with
gaps, corruption and splits, and a few hand-made edge cases.
    python3 fuzz/make_corpus.py"""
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
    wrap = fixtures.usb_frame(0xFFFFFFFF, 0) + fixtures.usb_frame(0, 1)
    write("usb_frames", "wrap", b"\x30" + wrap)
    nan_scale = bytearray(fixtures.usb_frame(0, 0))
    nan_scale[28:32] = struct.pack("<f", float("nan"))
    write("usb_frames", "nan_scale", b"\x02" + bytes(nan_scale))


if __name__ == "__main__":
    main()
