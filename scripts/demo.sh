#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Build, then run the paper's simulation end to end on the built-in
# simulator: one run of Table 1, then the accuracy over 500 seeds.
set -eu
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" >/dev/null
./build/examples/paper_simulation
echo
./build/bench/bench_accuracy 500
