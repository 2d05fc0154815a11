/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "backend.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const device_backend *const backends[] = {&device_backend_sim};
#define N_BACKENDS (sizeof backends / sizeof backends[0])

struct device {
    const device_backend *backend;
    void *priv;
    int has_reference;
    size_t meta_count;
    char meta_key[DEVICE_META_MAX][40];
    char meta_value[DEVICE_META_MAX][DEVICE_META_VALUE];
};

device_status device_open(const char *uri, size_t count_hint, device **out, char *message,
                          size_t size)
{
    const char *colon = strchr(uri, ':');
    size_t scheme_len = colon != NULL ? (size_t)(colon - uri) : strlen(uri);
    size_t i;
    *out = NULL;
    for (i = 0; i < N_BACKENDS; i++) {
        const device_backend *b = backends[i];
        device *dev;
        device_status status;
        if (strlen(b->scheme) != scheme_len || memcmp(b->scheme, uri, scheme_len) != 0)
            continue;
        dev = calloc(1, sizeof *dev);
        if (dev == NULL) {
            snprintf(message, size, "out of memory");
            return DEVICE_ERR_MEMORY;
        }
        dev->backend = b;
        if (b->priv_size > 0 && (dev->priv = calloc(1, b->priv_size)) == NULL) {
            free(dev);
            snprintf(message, size, "out of memory");
            return DEVICE_ERR_MEMORY;
        }
        device_add_metadata(dev, "device", uri);
        status = b->open(dev, dev->priv, colon != NULL ? colon + 1 : "", count_hint, message,
                         size);
        if (status != DEVICE_OK) {
            free(dev->priv);
            free(dev);
            return status;
        }
        *out = dev;
        return DEVICE_OK;
    }
    {
        char known[256] = "";
        for (i = 0; i < N_BACKENDS; i++) {
            strncat(known, i > 0 ? ", " : "", sizeof known - strlen(known) - 1);
            strncat(known, backends[i]->scheme, sizeof known - strlen(known) - 1);
        }
        snprintf(message, size, "%s: unknown device type '%.*s' (known: %s)", uri,
                 (int)scheme_len, uri, known);
    }
    return DEVICE_ERR_USAGE;
}

device_status device_read(device *dev, device_reading *out, size_t max, int timeout_ms,
                          size_t *got, char *message, size_t size)
{
    *got = 0;
    return dev->backend->read(dev->priv, out, max, timeout_ms, got, message, size);
}

int device_has_reference(const device *dev) { return dev->has_reference; }

int device_metadata(const device *dev, size_t index, const char **key, const char **value)
{
    if (index >= dev->meta_count)
        return 0;
    *key = dev->meta_key[index];
    *value = dev->meta_value[index];
    return 1;
}

void device_close(device *dev)
{
    if (dev == NULL)
        return;
    if (dev->backend->close != NULL)
        dev->backend->close(dev->priv);
    free(dev->priv);
    free(dev);
}

void device_set_reference(device *dev, int has_reference) { dev->has_reference = has_reference; }

void device_add_metadata(device *dev, const char *key, const char *value)
{
    if (dev->meta_count == DEVICE_META_MAX)
        return;
    snprintf(dev->meta_key[dev->meta_count], sizeof dev->meta_key[0], "%s", key);
    snprintf(dev->meta_value[dev->meta_count], sizeof dev->meta_value[0], "%s", value);
    dev->meta_count++;
}

void device_enumerate(void (*found)(void *context, const char *uri, const char *description),
                      void *context)
{
    size_t i;
    for (i = 0; i < N_BACKENDS; i++)
        if (backends[i]->enumerate != NULL)
            backends[i]->enumerate(found, context);
}
