/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_FILE_EXPORT_H
#define FLUXCAL_FILE_EXPORT_H

/* libfluxcal-file's one export macro: the library is compiled with hidden
 * visibility and a linker version script (file/libfluxcal-file.map). */
#if defined(FLUXCAL_FILE_STATIC_DEFINE)
#define FLUXCAL_FILE_API
#elif defined(__GNUC__) && __GNUC__ >= 4
#define FLUXCAL_FILE_API __attribute__((visibility("default")))
#else
#define FLUXCAL_FILE_API
#endif

#endif
