#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Check the style, then build and run the whole test suite four times: a
# gcc RelWithDebInfo build (with the ABI, symbol, header and install
# checks), an AddressSanitizer + UndefinedBehaviorSanitizer build, a gcc
# Release (-O3) build and a clang build, all with warnings as errors; then
# the Python package's suite once more, against the wheel pip builds.
set -eu
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)

# The Python binding's tests and the linter run in a venv of their own, from PyPI.
[ -x build/venv/bin/python ] || python3 -m venv build/venv
build/venv/bin/python -m pip install -q --disable-pip-version-check \
  -r bindings/python/requirements-test.txt -r scripts/requirements-lint.txt
python=$PWD/build/venv/bin/python

./scripts/check-format.sh build/venv/bin/ruff

# build DIR CMAKE-ARGS...: configure, build and run every test
build() {
  dir=$1
  shift
  cmake -S . -B "$dir" -G Ninja -DFLUXCAL_WERROR=ON -DFLUXCAL_PYTHON="$python" "$@" >/dev/null
  cmake --build "$dir" -j "$jobs"
  ctest --test-dir "$dir" --output-on-failure -j "$jobs"
}

build build -DCMAKE_BUILD_TYPE=RelWithDebInfo
(
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
  build build-asan -DCMAKE_BUILD_TYPE=Debug -DFLUXCAL_SANITIZE=address,undefined \
    -DFLUXCAL_BUILD_BENCH=OFF
)
# without the fit's AVX kernels: the golden outputs hold all the same
build build-release -DCMAKE_BUILD_TYPE=Release -DFLUXCAL_BUILD_BENCH=OFF -DFLUXCAL_PORTABLE=ON
(
  export CC=clang CXX=clang++
  build build-clang -DCMAKE_BUILD_TYPE=RelWithDebInfo
)

# The Python package as a user gets it: in a clean venv, pip builds the wheel
# (libfluxcal compiled by scikit-build-core with GSL linked in), auditwheel
# checks it and retags it manylinux, pip installs the repaired wheel, and the
# whole pytest suite runs against the installed package and its own library
# (the CLI and the test helpers come from the first build).
rm -rf build/wheel
python3 -m venv build/wheel/venv
wheel_python=$PWD/build/wheel/venv/bin/python
"$wheel_python" -m pip install -q --disable-pip-version-check \
  -r bindings/python/requirements-test.txt -r scripts/requirements-wheel.txt
"$wheel_python" -m pip wheel -q --no-deps -w build/wheel/dist ./bindings/python
build/wheel/venv/bin/auditwheel show build/wheel/dist/fluxcal-*.whl
PATH=$PWD/build/wheel/venv/bin:$PATH \
  auditwheel repair -w build/wheel/repaired build/wheel/dist/fluxcal-*.whl
"$wheel_python" -m pip install -q --no-deps build/wheel/repaired/fluxcal-*manylinux*.whl
(
  top=$PWD
  cd build/wheel
  unset FLUXCAL_LIBRARY PYTHONPATH
  FLUXCAL_EXPECT_BUNDLED=1 FLUXCAL_SOURCE_DIR=$top FLUXCAL_CLI=$top/build/cli/fluxcal-cli \
    FLUXCAL_LAYOUT_PROBE=$top/build/bindings/python/python_layout_probe \
    FLUXCAL_FAKE_V2=$top/build/bindings/python/libfluxcal_fake_v2.so \
    "$wheel_python" -m pytest -q -p no:cacheprovider "$top/bindings/python/tests"
)
