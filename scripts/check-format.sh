#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The tree's style, as CI checks it: every tracked C and C++ file as
# .clang-format writes it (clang-format 14, Debian bookworm's), and every
# Python file clean under ruff.toml. Usage: check-format.sh RUFF
# (scripts/test.sh passes the venv's). To fix: clang-format -i FILE...,
# RUFF check --fix .
set -eu
cd "$(dirname "$0")/.."
ruff=${1:-ruff}
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  git ls-files -z '*.c' '*.h' '*.cc' '*.cpp' '*.hpp' | xargs -0 clang-format --dry-run --Werror
else
  find . -path './build*' -prune -o \( -name '*.c' -o -name '*.h' -o -name '*.cc' -o -name '*.cpp' -o -name '*.hpp' \) -print0 |
    xargs -0 clang-format --dry-run --Werror
fi
"$ruff" check --quiet .
