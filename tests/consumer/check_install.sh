#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Install the build into a scratch prefix, then build and run a consumer
# against it four ways: CMake package and pkg-config, shared and static; and
# instrument software (examples/instrument.c and .cpp) by the CMake package
# and by pkg-config, which must read what the installed fluxcal-cli fit
# writes as its apply does (check_consumers.sh).
#   check_install.sh BUILD_DIR SOURCE_DIR WORK_DIR
set -eu
build=$1 src=$2 work=$3
rm -rf "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >/dev/null
libdir=$(ls -d "$prefix"/lib*/ | head -n 1)
test -f "$prefix/include/fluxcal/fluxcal.h"
test -f "$prefix/include/fluxcal/fluxcal.hpp"
test -f "$prefix/include/fluxcal/file.h"
test -f "$libdir/libfluxcal.a"
test -L "$libdir/libfluxcal.so.1"
test -f "$libdir/pkgconfig/fluxcal.pc"
test -f "$libdir/cmake/fluxcal/fluxcalConfigVersion.cmake"
soname=$(readelf -d "$libdir/libfluxcal.so" | sed -n 's/.*SONAME.*\[\(.*\)\].*/\1/p')
[ "$soname" = libfluxcal.so.1 ] || { echo "check_install: SONAME is '$soname'" >&2; exit 1; }

for kind in shared static; do
  flag=OFF; [ $kind = static ] && flag=ON
  cmake -S "$src/tests/consumer" -B "$work/cmake-$kind" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCONSUMER_STATIC=$flag -DFLUXCAL_EXAMPLES="$src/examples" >/dev/null
  cmake --build "$work/cmake-$kind" >/dev/null
  LD_LIBRARY_PATH=$libdir "$work/cmake-$kind/consumer"
done
if [ "$(readelf -d "$work/cmake-static/consumer" | grep -c 'libfluxcal')" -ne 0 ]; then
  echo "check_install: the static consumer still needs libfluxcal.so" >&2; exit 1
fi

export PKG_CONFIG_PATH=$libdir/pkgconfig
cc=${CC:-cc}
$cc -std=c99 -Wall -Wextra -pedantic -Werror $(pkg-config --cflags fluxcal) \
  "$src/tests/consumer/consumer.c" -o "$work/pc-shared" $(pkg-config --libs fluxcal)
LD_LIBRARY_PATH=$libdir "$work/pc-shared"
$cc -std=c99 -Wall -Wextra -pedantic -Werror -DFLUXCAL_STATIC_DEFINE $(pkg-config --cflags fluxcal) \
  "$src/tests/consumer/consumer.c" -o "$work/pc-static" \
  "$libdir/libfluxcal.a" $(pkg-config --libs-only-other --static fluxcal) \
  $(pkg-config --libs --static gsl) -lm
"$work/pc-static"

$cc -std=c99 -Wall -Wextra -pedantic -Werror \
  $(pkg-config --cflags fluxcal fluxcal-file fluxcal-device) "$src/examples/instrument.c" \
  -o "$work/pc-instrument" $(pkg-config --libs fluxcal fluxcal-file fluxcal-device)
cxx=${CXX:-c++}
$cxx -std=c++17 -Wall -Wextra -pedantic -Werror \
  $(pkg-config --cflags fluxcal fluxcal-file fluxcal-device) "$src/examples/instrument.cpp" \
  -o "$work/pc-instrument-cpp" $(pkg-config --libs fluxcal fluxcal-file fluxcal-device)
for build in cmake pc; do
  if [ $build = cmake ]; then c="$work/cmake-shared/instrument" cpp="$work/cmake-shared/instrument_cpp"
  else c="$work/pc-instrument" cpp="$work/pc-instrument-cpp"; fi
  LD_LIBRARY_PATH=$libdir "$src/tests/consumer/check_consumers.sh" "$prefix/bin/fluxcal-cli" \
    "$c" "$cpp" "$work/consumers-$build"
done
echo "check_install: installed tree, four consumer builds and instrument software OK"
