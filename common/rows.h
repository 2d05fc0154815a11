/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The rows of a sample file after its header, on several threads in file
 * order: the calling thread reads the input in chunks of whole lines and
 * hands each back, in order, once a worker has read its lines. Each line
 * follows sample_parse_line's rules, and the first bad line in the file is
 * the one reported, with its line number, whatever the threads did. */
#ifndef FLUXCAL_COMMON_ROWS_H
#define FLUXCAL_COMMON_ROWS_H

#include <signal.h>
#include <stddef.h>

#include "samples.h"

/* More gain nothing on files of a few hundred bytes per row, and each one
 * holds a chunk in memory. */
#define SAMPLE_ROWS_MAX_THREADS 8

/* How the rows are read. */
typedef struct sample_rows_options {
    int threads;       /* workers; 1 or less: every line on the calling thread */
    size_t chunk_size; /* bytes of input per chunk; 0: the default */
    /* set (by a signal handler) to end the run at the next chunk; may be NULL */
    const volatile sig_atomic_t *stop;
} sample_rows_options;

typedef struct sample_rows_consumer {
    void *context;
    /* Each line after the header, on a worker, into the slot of its chunk
     * (a comment or blank line too: kind says which). 0, or -1 with why in
     * reason[SAMPLE_REASON_MAX]; the run's message puts "file:line: "
     * before it. */
    int (*line)(void *context, void *slot, const sample_item *item, char *reason);
    /* On the calling thread, each chunk's slot in the file's order once its
     * lines are done, also the lines before a bad one (write them out, take
     * them in, and leave the slot empty). first_line is the file's line
     * number of the chunk's first line. 0, or -1 with the whole message in
     * message[SAMPLE_ROWS_MESSAGE_MAX], which ends the run. */
    int (*chunk_done)(void *context, void *slot, unsigned long first_line, char *message);
    void *slots;      /* sample_rows_slots(options.threads) of them, empty, each */
    size_t slot_size; /* slot_size bytes long */
    sample_rows_options options;
} sample_rows_consumer;

/* A consumer with these callbacks, slots and options (NULL: one thread). */
void sample_rows_consumer_init(sample_rows_consumer *consumer, void *context,
                               int (*line)(void *, void *, const sample_item *, char *),
                               int (*chunk_done)(void *, void *, unsigned long, char *),
                               void *slots, size_t slot_size, const sample_rows_options *options);

#define SAMPLE_ROWS_MESSAGE_MAX 800

/* The slots a consumer gives for threads threads. */
size_t sample_rows_slots(int threads);

typedef enum sample_rows_status {
    SAMPLE_ROWS_DONE = 0,     /* every line read and handed back */
    SAMPLE_ROWS_FAILED = -1,  /* reader->message says where and why */
    SAMPLE_ROWS_STOPPED = -2, /* *stop was set */
} sample_rows_status;

/* Everything left in the reader's input once sample_reader_next has
 * returned the header (or, without one, the first row). reader->rows and
 * reader->line count what was read; at the end of the input, no row at all
 * is an error, as with sample_reader_next. */
sample_rows_status sample_rows_run(sample_reader *reader, const sample_rows_consumer *consumer);

/* The threads to use by default: the processors this process may run on
 * (its affinity, as taskset sets it; else those online), at most
 * SAMPLE_ROWS_MAX_THREADS. */
int sample_rows_default_threads(void);

#endif
