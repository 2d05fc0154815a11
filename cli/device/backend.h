/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What a device back-end provides. Adding one: write NAME.c with a const
 * device_backend, declare it here, list it in device.c's table. */
#ifndef FLUXCAL_CLI_DEVICE_BACKEND_H
#define FLUXCAL_CLI_DEVICE_BACKEND_H

#include "device.h"

#define DEVICE_META_MAX 24
#define DEVICE_META_VALUE 128

typedef struct device_backend {
    const char *scheme;
    size_t priv_size; /* device.c allocates this much, zeroed, for the back-end */
    device_status (*open)(device *dev, void *priv, const char *options, size_t count_hint,
                          char *message, size_t size);
    device_status (*read)(void *priv, device_reading *out, size_t max, int timeout_ms,
                          size_t *got, char *message, size_t size);
    void (*close)(void *priv);
    void (*enumerate)(void (*found)(void *context, const char *uri, const char *description),
                      void *context);
} device_backend;

/* For back-ends, while opening. */
void device_set_reference(device *dev, int has_reference);
void device_add_metadata(device *dev, const char *key, const char *value);

extern const device_backend device_backend_sim;

#endif
