#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Runs a libFuzzer target for a bounded time, from the checked-in corpus,
# writing what it finds into a scratch directory (the corpus stays as it
# is). A crash fails the test and leaves its input in the scratch directory.
#   run_fuzzer.sh FUZZER CORPUS_DIR SECONDS
set -eu
fuzzer=$1 corpus=$2 seconds=$3
scratch=$(mktemp -d)
cd "$scratch"
if "$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=1024 -print_final_stats=1 \
    "$scratch" "$corpus" 2>fuzz.log; then
  grep -E '^(stat::number_of_executed_units|stat::new_units_added|Done)' fuzz.log || true
  rm -rf "$scratch"
else
  tail -40 fuzz.log
  echo "run_fuzzer: $fuzzer failed; inputs and log in $scratch" >&2
  exit 1
fi
