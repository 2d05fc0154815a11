#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""The SVG report is well-formed and renders in headless Chromium with every
part visible: report_render.py CLI  (exit 77, a skip, without Chromium)."""
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

CLI = sys.argv[1]
BROWSER = next((b for b in ("chromium-headless-shell", "chromium", "chromium-browser")
                if shutil.which(b)), None)
# The report's colours (cli/report.c) and the least area each must cover.
COLOURS = {"before": (0x1f, 0x77, 0xb4), "after": (0x2c, 0xa0, 0x2c),
           "histogram": (0xff, 0x7f, 0x0e), "normal": (0xd6, 0x27, 0x28),
           "covered cell": (0xc7, 0xe9, 0xc0)}
TEXTS = ["Modulus before correction", "Modulus after correction", "Residuals after correction",
         "Attitudes", "sample index", "|B| (nT)", "residual (nT)", "azimuth (deg)",
         "reference |B|", "cell without samples"]


def png_pixels(path):
    """(width, height, rows of RGB tuples) of an 8-bit, non-interlaced PNG."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0 and colour in (2, 6)
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw, stride, rows, prev = zlib.decompress(idat), width * channels, [], None
    for y in range(height):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        prev = prev or bytearray(stride)
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b, c = prev[i], prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x * channels:x * channels + 3]) for x in range(width)])
        prev = line
    return width, height, rows


def browser(*args, tmp):
    return subprocess.run([BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-quic", "--no-first-run", "--disable-background-networking",
                           "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                           f"--user-data-dir={tmp}/profile", *args],
                          capture_output=True, timeout=120)


def check(tmp, samples, name):
    csv, svg, png = (os.path.join(tmp, f"{name}.{e}") for e in ("csv", "svg", "png"))
    subprocess.run([CLI, "acquire", "--device", f"sim:seed=3,count={samples}", "--output", csv,
                    "--quiet"], check=True)
    subprocess.run([CLI, "fit", csv, "--field", "50000", "--report", svg], check=True,
                   capture_output=True)
    size = os.path.getsize(svg)
    assert size < 1_500_000, f"{name}: report of {size} bytes"
    if shutil.which("xmllint"):
        subprocess.run(["xmllint", "--noout", svg], check=True)
    dom = browser("--dump-dom", "file://" + svg, tmp=tmp).stdout.decode()
    assert "parsererror" not in dom and "<svg" in dom, dom[:500]
    for text in TEXTS:
        assert text.replace("&", "&amp;") in dom, f"{name}: no '{text}'"
    browser("--window-size=1000,1440", f"--screenshot={png}", "file://" + svg, tmp=tmp)
    width, height, rows = png_pixels(png)
    counts = dict.fromkeys(COLOURS, 0)
    for row in rows:
        for px in row:
            for key, c in COLOURS.items():
                if abs(px[0] - c[0]) + abs(px[1] - c[1]) + abs(px[2] - c[2]) < 24:
                    counts[key] += 1
    print(f"{name}: {samples} samples, {size} bytes, {width}x{height} px, colour areas {counts}")
    for key, count in counts.items():
        assert count > 150, f"{name}: '{key}' hardly visible ({count} px)"


if __name__ == "__main__":
    if BROWSER is None:
        print("no Chromium found; skipped")
        sys.exit(77)
    with tempfile.TemporaryDirectory() as tmp:
        check(tmp, 80, "paper")
        check(tmp, 200000, "large")
