/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_DEVICE_EXPORT_H
#define FLUXCAL_DEVICE_EXPORT_H

/* libfluxcal-device's one export macro: the library is compiled with hidden
 * visibility and a linker version script (device/libfluxcal-device.map). */
#if defined(FLUXCAL_DEVICE_STATIC_DEFINE)
#define FLUXCAL_DEVICE_API
#elif defined(__GNUC__) && __GNUC__ >= 4
#define FLUXCAL_DEVICE_API __attribute__((visibility("default")))
#else
#define FLUXCAL_DEVICE_API
#endif

#endif
