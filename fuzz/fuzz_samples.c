/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as a sample file, through common/'s streaming
 * reader (the one fit, apply and the file: back-end read with). It ends in
 * an end or an error with a message naming the file; every row it hands out
 * has its bx, by, bz, and every value within what a sample file holds. Then
 * the same bytes through the rows reader (common/rows.h, what fit and apply
 * read big files with), on one or two threads in chunks of 1 to 61 bytes
 * (chosen by the input's size): the same lines, values and message. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rows.h"
#include "samples.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A digest of every line read, in order: its kind, text and values. */
typedef struct digest {
    unsigned char *bytes;
    size_t length, capacity;
} digest;

static void add_bytes(digest *d, const void *bytes, size_t n)
{
    if (n == 0)
        return;
    if (d->length + n > d->capacity) {
        size_t capacity = 2 * (d->length + n) + 64;
        unsigned char *grown = realloc(d->bytes, capacity);
        if (grown == NULL)
            abort();
        d->bytes = grown;
        d->capacity = capacity;
    }
    memcpy(d->bytes + d->length, bytes, n);
    d->length += n;
}

static void add_item(digest *d, const sample_item *item)
{
    unsigned char kind = (unsigned char)item->kind;
    add_bytes(d, &kind, 1);
    add_bytes(d, &item->length, sizeof item->length);
    add_bytes(d, item->text, item->length);
    if (item->kind == SAMPLE_ROW) {
        add_bytes(d, item->value, sizeof item->value);
        add_bytes(d, &item->flags, sizeof item->flags);
    }
}

static int digest_line(void *context, void *slot, const sample_item *item, char *reason)
{
    (void)context;
    (void)reason;
    add_item(slot, item);
    return 0;
}

static int digest_chunk(void *context, void *slot, unsigned long first_line, char *message)
{
    digest *whole = context, *part = slot;
    (void)first_line;
    (void)message;
    add_bytes(whole, part->bytes, part->length);
    part->length = 0;
    return 0;
}

/* In order, with the checks on each row; the message ("" at the end). */
static void read_in_order(const uint8_t *data, size_t size, digest *d, char *message)
{
    FILE *fp = fmemopen((void *)data, size, "rb");
    sample_reader r;
    sample_item item;
    unsigned long rows = 0;
    if (fp == NULL)
        abort();
    if (sample_reader_init(&r, fp, "fuzz.csv") < 0)
        abort();
    message[0] = '\0';
    for (;;) {
        sample_kind kind = sample_reader_next(&r, &item);
        int k;
        if (kind == SAMPLE_ERROR) {
            if (strncmp(r.message, "fuzz.csv", 8) != 0)
                abort();
            strcpy(message, r.message);
            break;
        }
        if (kind == SAMPLE_END)
            break;
        add_item(d, &item);
        if (kind != SAMPLE_ROW)
            continue;
        rows++;
        for (k = 0; k < COL_KNOWN; k++) {
            int present = r.column[k] >= 0;
            if (present ? !sample_value_ok(k, item.value[k]) : !isnan(item.value[k]))
                abort();
        }
        if (r.column[COL_BX] < 0 || r.column[COL_BY] < 0 || r.column[COL_BZ] < 0)
            abort();
    }
    if (rows != r.rows)
        abort();
    sprintf(message + strlen(message), "|cut %lu %s", r.cut_line, r.cut_text);
    sample_reader_free(&r);
    fclose(fp);
}

static void read_in_chunks(const uint8_t *data, size_t size, digest *d, char *message)
{
    FILE *fp = fmemopen((void *)data, size, "rb");
    sample_reader r;
    sample_item item;
    digest slots[4];
    sample_rows_options options;
    sample_rows_consumer consumer;
    size_t i;
    if (fp == NULL)
        abort();
    if (sample_reader_init(&r, fp, "fuzz.csv") < 0)
        abort();
    memset(slots, 0, sizeof slots);
    message[0] = '\0';
    while (!r.header_seen) {
        if (sample_reader_next(&r, &item) == SAMPLE_ERROR) {
            strcpy(message, r.message);
            goto done;
        }
        add_item(d, &item);
    }
    options.threads = 1 + (int)(size / 61 % 2);
    options.chunk_size = 1 + size % 61;
    options.stop = NULL;
    sample_rows_consumer_init(&consumer, d, digest_line, digest_chunk, slots, sizeof slots[0],
                              &options);
    if (sample_rows_run(&r, &consumer) != SAMPLE_ROWS_DONE)
        strcpy(message, r.message);
done:
    sprintf(message + strlen(message), "|cut %lu %s", r.cut_line, r.cut_text);
    for (i = 0; i < 4; i++)
        free(slots[i].bytes);
    sample_reader_free(&r);
    fclose(fp);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    digest in_order = {NULL, 0, 0}, in_chunks = {NULL, 0, 0};
    char message_in_order[900], message_in_chunks[900];
    if (size == 0)
        return 0;
    read_in_order(data, size, &in_order, message_in_order);
    read_in_chunks(data, size, &in_chunks, message_in_chunks);
    if (strcmp(message_in_order, message_in_chunks) != 0 || in_order.length != in_chunks.length ||
        (in_order.length > 0 && memcmp(in_order.bytes, in_chunks.bytes, in_order.length) != 0))
        abort();
    free(in_order.bytes);
    free(in_chunks.bytes);
    return 0;
}
