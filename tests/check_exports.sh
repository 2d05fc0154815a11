#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The shared library exports exactly the symbols listed in abi/, each with
# its version node. A new function means a new line there, in a new node.
set -eu
lib=$1 expected=$2
actual=$(nm -D --defined-only "$lib" | awk '$2 == "T" || $2 == "D" || $2 == "R" || $2 == "B" {print $3}' |
  grep -v '^FLUXCAL_' | LC_ALL=C sort)
if ! printf '%s\n' "$actual" | diff -u "$expected" -; then
  echo "check_exports: exported symbols of $lib differ from $expected" >&2
  exit 1
fi
echo "check_exports: $(printf '%s\n' "$actual" | wc -l) symbols as listed"
