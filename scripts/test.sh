#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Build and run the whole test suite twice: a release build (with the ABI,
# symbol, header and install checks) and an AddressSanitizer +
# UndefinedBehaviorSanitizer build of the same tests.
set -eu
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)

# The Python binding's tests run in a venv of their own, from PyPI.
[ -x build/venv/bin/python ] || python3 -m venv build/venv
build/venv/bin/python -m pip install -q --disable-pip-version-check \
  -r bindings/python/requirements-test.txt
python=$PWD/build/venv/bin/python

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLUXCAL_PYTHON="$python" >/dev/null
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"

cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DFLUXCAL_PYTHON="$python" \
  -DFLUXCAL_SANITIZE=address,undefined -DFLUXCAL_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan -j "$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure -j "$jobs"
