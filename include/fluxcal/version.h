/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_VERSION_H
#define FLUXCAL_VERSION_H

#include "export.h"

/* The project version. CMake reads these three lines, so keep their form.
 * The ABI has its own number (the SONAME, libfluxcal.so.1), which changes only
 * on an incompatible change; releases of 1.x only ever add. */
#define FLUXCAL_VERSION_MAJOR 1
#define FLUXCAL_VERSION_MINOR 9
#define FLUXCAL_VERSION_PATCH 0

#define FLUXCAL_VERSION_NUMBER                                                                     \
    (FLUXCAL_VERSION_MAJOR * 10000 + FLUXCAL_VERSION_MINOR * 100 + FLUXCAL_VERSION_PATCH)

#define FLUXCAL_STRINGIFY_(x) #x
#define FLUXCAL_STRINGIFY(x) FLUXCAL_STRINGIFY_(x)
#define FLUXCAL_VERSION_STRING                                                                     \
    FLUXCAL_STRINGIFY(FLUXCAL_VERSION_MAJOR)                                                       \
    "." FLUXCAL_STRINGIFY(FLUXCAL_VERSION_MINOR) "." FLUXCAL_STRINGIFY(FLUXCAL_VERSION_PATCH)

#ifdef __cplusplus
extern "C" {
#endif

/* The version of the library actually loaded, as FLUXCAL_VERSION_NUMBER
 * encodes it; compare with the macro to detect a header/library mismatch. */
FLUXCAL_API unsigned int fluxcal_version_number(void);
FLUXCAL_API const char *fluxcal_version_string(void);

#ifdef __cplusplus
}
#endif

#endif
