/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Sample files (docs/formats.md): '#' comment lines, a header naming the
 * columns, then rows; bx, by, bz required, t and ref optional, any other
 * columns carried along. The reader streams one line at a time in a buffer
 * that grows only to the longest line, and checks every value it uses. */
#ifndef FLUXCAL_CLI_SAMPLES_H
#define FLUXCAL_CLI_SAMPLES_H

#include <stddef.h>
#include <stdio.h>

#include "lines.h"

/* The columns fluxcal knows, in this order in sample_item.value. */
enum sample_column { COL_BX, COL_BY, COL_BZ, COL_T, COL_REF, COL_KNOWN };

/* Readings beyond this are not magnetometer data (1 T). */
#define SAMPLE_LIMIT_NT 1e9

/* Whether a value may stand in a column of a sample file (docs/formats.md):
 * bx, by, bz within 1e9 nT, ref in (0, 1e9], t finite. The reader refuses
 * the rest, so the writers never write it. */
int sample_value_ok(int column, double v);
#define SAMPLE_MAX_LINE (1u << 20)

typedef enum sample_kind {
    SAMPLE_COMMENT, /* a '#' line; text without the line ending */
    SAMPLE_BLANK,
    SAMPLE_HEADER, /* once, before any row */
    SAMPLE_ROW,
    SAMPLE_END,
    SAMPLE_ERROR /* reader.message says where and why */
} sample_kind;

typedef struct sample_field {
    size_t start, length; /* in the line, quotes included */
} sample_field;

typedef struct sample_item {
    sample_kind kind;
    const char *text; /* the whole line (no BOM, no line ending), valid
                         until the next call */
    size_t length;
    double value[COL_KNOWN]; /* SAMPLE_ROW: known columns; NaN when absent */
} sample_item;

typedef struct sample_reader {
    FILE *fp;
    char name[256]; /* as messages show it */
    unsigned long line;
    line_reader lines;
    int header_seen;
    unsigned long rows;
    size_t columns;
    int column[COL_KNOWN]; /* index of each known column, or -1 */
    sample_field *fields;  /* 'columns' + 1 of them */
    char message[800];
} sample_reader;

/* name is what messages call the input ("-" shows as <stdin>). Returns 0, or
 * -1 when out of memory (message set). */
int sample_reader_init(sample_reader *reader, FILE *fp, const char *name);
void sample_reader_free(sample_reader *reader);
sample_kind sample_reader_next(sample_reader *reader, sample_item *item);

/* Field i of the current row or header, as it was written. */
const char *sample_field_text(const sample_reader *reader, const sample_item *item, size_t i,
                              size_t *length);

/* A sample file held in memory, for fit. */
typedef struct sample_set {
    size_t count, capacity;
    double *raw; /* 3 per sample */
    double *ref; /* per sample when has_ref */
    int has_ref;
    /* "# key: value" comment lines, for the simulator's truth */
    char **meta_key, **meta_value;
    size_t meta_count;
} sample_set;

/* Read a whole file; 0 on success, else -1 with reader-style message in
 * message[]. Too few rows for anything is the caller's judgement. */
int sample_set_read(sample_set *set, FILE *fp, const char *name, char *message, size_t size);
void sample_set_free(sample_set *set);
const char *sample_set_meta(const sample_set *set, const char *key);

/* The display name of an input path. */
const char *sample_display_name(const char *path);

#endif
