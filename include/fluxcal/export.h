/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_EXPORT_H
#define FLUXCAL_EXPORT_H

/* The one macro that marks the public API. The library is compiled with
 * hidden visibility, so anything not marked here never reaches the dynamic
 * symbol table; the linker version script then decides the symbol version. */
#if defined(FLUXCAL_STATIC_DEFINE)
#define FLUXCAL_API
#elif defined(_WIN32)
#if defined(FLUXCAL_BUILDING_LIBRARY)
#define FLUXCAL_API __declspec(dllexport)
#else
#define FLUXCAL_API __declspec(dllimport)
#endif
#elif defined(__GNUC__) && __GNUC__ >= 4
#define FLUXCAL_API __attribute__((visibility("default")))
#else
#define FLUXCAL_API
#endif

#endif
