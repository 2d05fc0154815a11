#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Compare the built library with the ABI baseline in abi/. Added functions
# pass. Anything else abidiff reports fails: our public structs are frozen,
# so a changed member, size or signature is a break (abidiff itself marks
# only removals as incompatible, bit 8, and sub-type changes as bit 4).
# A deliberate addition that changes a reported type (a new options
# version appended, say) is recorded by re-baselining in the same commit,
# beside the new node in lib/libfluxcal.map. The layouts behind opaque
# handles are suppressed (abi/LIBNAME.suppr). Exit 77 (skipped) without
# libabigail.
#   check_abi.sh LIB BASELINE
# To record a new baseline after a deliberate, compatible addition:
#   abidw --headers-dir include/fluxcal --no-show-locs --out-file abi/LIBNAME.abi LIB
set -u
lib=$1 baseline=$2
if ! command -v abidiff >/dev/null 2>&1; then
  echo "check_abi: abidiff not installed (Debian: abigail-tools); skipped"
  exit 77
fi
suppressions=${baseline%.abi}.suppr
if [ -f "$suppressions" ]; then
  abidiff --no-added-syms --suppressions "$suppressions" "$baseline" "$lib"
else
  abidiff --no-added-syms "$baseline" "$lib"
fi
rc=$?
# abidiff's status bits: 1 error, 2 usage, 4 ABI change, 8 incompatible change
if [ $rc -ne 0 ]; then
  echo "check_abi: $lib differs from $baseline (abidiff status $rc); see above" >&2
  exit 1
fi
echo "check_abi: $lib matches $baseline (additions aside)"
exit 0
