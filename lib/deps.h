/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LIB_DEPS_H
#define FLUXCAL_LIB_DEPS_H

/* Every piece of the C library the core uses comes in through this file:
 * math and memory copies only. The core must not reach malloc, stdio, exit or
 * abort; tests/check_core_objects.sh holds the objects to that. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#endif
