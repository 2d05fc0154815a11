#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Golden test of one fluxcal-cli case: golden.sh BIN_DIR CASE.sh
#
# A case is a shell script: every line but the last prepares files (using
# the helpers in lib.sh), the last line is the command under test. The
# command's exit status, stdout, stderr and the files left behind (with a
# digest, "changed" when a file that existed before it ran was modified)
# must match CASE.expected. FLUXCAL_GOLDEN_UPDATE=1 rewrites the expectation.
set -eu
bin_dir=$1
case_file=$2
here=$(cd "$(dirname "$0")" && pwd)
case_file=$(cd "$(dirname "$case_file")" && pwd)/$(basename "$case_file")
expected=${case_file%.sh}.expected
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
PATH=$bin_dir:$PATH
SOURCE_DATE_EPOCH=1700000000
LC_ALL=C
export PATH SOURCE_DATE_EPOCH LC_ALL
unset LANG LC_NUMERIC 2>/dev/null || true

digests() {
  (cd "$work/files" && find . -type f | LC_ALL=C sort | while read -r f; do
    printf '%s %s\n' "$(sha256sum "$f" | cut -c1-16)" "${f#./}"
  done)
}

mkdir "$work/files"
lines=$(wc -l < "$case_file")
head -n $((lines - 1)) "$case_file" > "$work/setup.sh"
tail -n 1 "$case_file" > "$work/command.sh"
(cd "$work/files" && . "$here/lib.sh" && . "$work/setup.sh") >"$work/setup.log" 2>&1 || {
  echo "setup of $(basename "$case_file") failed:"; cat "$work/setup.log"; exit 1; }
digests > "$work/before"
set +e
(cd "$work/files" && . "$here/lib.sh" && . "$work/command.sh") >"$work/stdout" 2>"$work/stderr"
rc=$?
set -e
digests > "$work/after"
{
  echo "\$ $(cat "$work/command.sh")"
  echo "--- exit status"
  echo "$rc"
  echo "--- stdout"
  cat "$work/stdout"
  echo "--- stderr"
  cat "$work/stderr"
  echo "--- files"
  while read -r digest name; do
    old=$(grep " $name\$" "$work/before" | cut -d' ' -f1 || true)
    if [ -z "$old" ]; then echo "new $digest $name"
    elif [ "$old" = "$digest" ]; then echo "kept $name"
    else echo "changed $digest $name"; fi
  done < "$work/after"
} > "$work/actual"

if [ "${FLUXCAL_GOLDEN_UPDATE:-0}" = 1 ]; then
  cp "$work/actual" "$expected"
  exit 0
fi
if ! diff -u "$expected" "$work/actual"; then
  echo "golden mismatch: $(basename "$case_file") (FLUXCAL_GOLDEN_UPDATE=1 to accept)"
  exit 1
fi
