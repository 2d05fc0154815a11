#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The core's objects reference no allocator, no stdio, no exit or abort, and
# hold no writable global data (no mutable state shared between callers).
set -eu
archive=$1
forbidden='^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|printf|fprintf|sprintf|snprintf|vfprintf|puts|fputs|putchar|fwrite|perror|exit|_exit|abort|__assert_fail|fopen|getenv|gsl_set_error_handler|gsl_set_error_handler_off|gsl_rng_alloc|gsl_matrix_alloc|gsl_vector_alloc|gsl_permutation_alloc|gsl_eigen_symmv_alloc)$'
bad=$(nm -u "$archive" | awk 'NF == 2 {print $2}' | sed 's/@.*//' | grep -E "$forbidden" | sort -u || true)
if [ -n "$bad" ]; then
  echo "check_core_objects: the core references forbidden symbols:" >&2
  printf '  %s\n' $bad >&2
  exit 1
fi
# objdump -t rows end in: section, size, name. .data.rel.ro (tables of
# pointers) is read-only once relocated; .data, .bss and common are not.
writable=$(objdump -t "$archive" | awk '
  NF < 4 { next }
  { section = $(NF - 2); name = $NF }
  name == section { next }
  (section ~ /^\.(data|bss)/ && section !~ /^\.data\.rel\.ro/) || section == "*COM*" { print name }
' | sort -u)
if [ -n "$writable" ]; then
  echo "check_core_objects: the core has writable global data:" >&2
  printf '  %s\n' $writable >&2
  exit 1
fi
echo "check_core_objects: no allocation, I/O, exit, abort or writable data in $archive"
