#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Build, then run the paper's simulation end to end with fluxcal-cli on the
# built-in simulator: acquire -> fit (with the SVG report) -> apply, then the
# accuracy of both estimators over 500 seeds. Outputs go to demo/.
set -eu
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" >/dev/null
cli=./build/cli/fluxcal-cli
mkdir -p demo
$cli acquire --device sim --output demo/samples.csv --force
$cli fit demo/samples.csv --field 50000 --output demo/calibration.json \
  --report demo/report.svg --force
$cli apply --cal demo/calibration.json demo/samples.csv --output demo/corrected.csv --force
echo
echo "wrote demo/samples.csv, demo/calibration.json, demo/corrected.csv and"
echo "demo/report.svg (open it in a browser)"
echo
./build/bench/bench_accuracy 500
