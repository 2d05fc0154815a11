/* SPDX-License-Identifier: GPL-3.0-or-later */
/* One loop serves one thread and many: the calling thread cuts the input
 * into chunks at line ends and hands them back in order; with workers it
 * queues them, without it reads each chunk's lines itself, so the two
 * cannot disagree on a line. */
#ifdef __linux__
#define _GNU_SOURCE /* sched_getaffinity: the processors this process may use */
#include <sched.h>
#endif
#include "rows.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { CHUNK_FREE, CHUNK_QUEUED, CHUNK_DONE };

typedef struct chunk {
    char *text; /* whole lines, the last without its end only at the input's end */
    size_t capacity, length;
    void *slot;
    /* the worker's account */
    unsigned long lines, rows; /* read without fault */
    int failed;                /* line lines + 1 is bad, for reason */
    int cut;                   /* its last line was set aside (SAMPLE_CUT), with cut_text */
    char cut_text[48];
    char reason[SAMPLE_REASON_MAX];
    int state;
} chunk;

typedef struct pipeline {
    sample_reader *reader;
    const sample_rows_consumer *consumer;
    chunk *chunks;
    size_t count, chunk_size;
    char *carry; /* a line begun at the end of the last chunk */
    size_t carry_length;
    int source_done; /* the input has given its last byte */
    int finished;    /* and the last chunk is cut */
    pthread_mutex_t lock;
    pthread_cond_t queued, done;
    size_t filled, taken; /* chunks queued and taken by workers, ever */
    int quit;
} pipeline;

void sample_rows_consumer_init(sample_rows_consumer *consumer, void *context,
                               int (*line)(void *, void *, const sample_item *, char *),
                               int (*chunk_done)(void *, void *, unsigned long, char *),
                               void *slots, size_t slot_size, const sample_rows_options *options)
{
    memset(consumer, 0, sizeof *consumer);
    consumer->context = context;
    consumer->line = line;
    consumer->chunk_done = chunk_done;
    consumer->slots = slots;
    consumer->slot_size = slot_size;
    if (options != NULL)
        consumer->options = *options;
}

size_t sample_rows_slots(int threads)
{
    return threads <= 1 ? 1
                        : 2 * (size_t)(threads > SAMPLE_ROWS_MAX_THREADS ? SAMPLE_ROWS_MAX_THREADS
                                                                         : threads);
}

int sample_rows_default_threads(void)
{
    long n;
#ifdef __linux__
    cpu_set_t allowed;
    if (sched_getaffinity(0, sizeof allowed, &allowed) == 0) {
        n = CPU_COUNT(&allowed);
        return n < 1 ? 1 : n > SAMPLE_ROWS_MAX_THREADS ? SAMPLE_ROWS_MAX_THREADS : (int)n;
    }
#endif
    n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1)
        return 1;
    return n > SAMPLE_ROWS_MAX_THREADS ? SAMPLE_ROWS_MAX_THREADS : (int)n;
}

static int reserve(char **text, size_t *capacity, size_t size)
{
    char *grown;
    if (size <= *capacity)
        return 0;
    grown = realloc(*text, size);
    if (grown == NULL)
        return -1;
    *text = grown;
    *capacity = size;
    return 0;
}

/* Bytes of input after what the line reader has already taken in: its
 * buffer's rest first, then the stream. -1 on a read error. */
static long read_input(sample_reader *r, char *to, size_t room)
{
    line_reader *lines = &r->lines;
    size_t n;
    if (lines->end > lines->start) {
        n = lines->end - lines->start;
        if (n > room)
            n = room;
        memcpy(to, lines->buffer + lines->start, n);
        lines->start += n;
        return (long)n;
    }
    if (lines->eof)
        return 0;
    n = fread(to, 1, room, r->fp);
    if (n == 0 && ferror(r->fp))
        return -1;
    if (n == 0)
        lines->eof = 1;
    return (long)n;
}

static const char *last_newline(const char *text, size_t length)
{
    while (length > 0)
        if (text[--length] == '\n')
            return text + length;
    return NULL;
}

static int stopped(const sample_rows_consumer *consumer)
{
    return consumer->options.stop != NULL && *consumer->options.stop;
}

/* The next chunk: 1 when one is ready (perhaps failed already: a line too
 * long), 0 at the end of the input, -1 on a read error or out of memory
 * (errno says which), -2 when stopped. */
static int fill(pipeline *p, chunk *c)
{
    const size_t max_line = SAMPLE_MAX_LINE;
    c->length = 0;
    c->lines = c->rows = 0;
    c->failed = 0;
    c->cut = 0;
    if (reserve(&c->text, &c->capacity, p->carry_length + p->chunk_size + 1) < 0) {
        errno = ENOMEM;
        return -1;
    }
    memcpy(c->text, p->carry, p->carry_length);
    c->length = p->carry_length;
    p->carry_length = 0;
    for (;;) {
        const char *newline;
        /* full chunks: the line reader's rest may be short of one */
        while (!p->source_done && c->length + 1 < c->capacity) {
            long n = read_input(p->reader, c->text + c->length, c->capacity - c->length - 1);
            /* a signal cut the read short, or came while it waited on a
             * pipe: the next read could wait for ever */
            if (stopped(p->consumer))
                return -2;
            if (n < 0)
                return -1;
            if (n == 0)
                p->source_done = 1;
            c->length += (size_t)n;
        }
        newline = last_newline(c->text, c->length);
        if (newline != NULL) {
            size_t cut = (size_t)(newline - c->text) + 1;
            p->carry_length = c->length - cut;
            memcpy(p->carry, c->text + cut, p->carry_length);
            c->length = cut;
            return 1;
        }
        if (p->source_done) {
            p->finished = 1;
            return c->length > 0;
        }
        if (c->length > max_line + 1) {
            /* no line end where one must be: the line reader's rule */
            c->failed = 1;
            sample_say_too_long(c->reason);
            p->finished = 1;
            return 1;
        }
        if (c->length + 1 >= c->capacity) {
            size_t bigger = 2 * c->capacity < max_line + 3 ? 2 * c->capacity : max_line + 3;
            if (reserve(&c->text, &c->capacity, bigger) < 0) {
                errno = ENOMEM;
                return -1;
            }
        }
    }
}

/* A chunk's lines, by sample_parse_line and the consumer, on whichever
 * thread; stops at the first bad one. */
static void read_lines(const pipeline *p, chunk *c, sample_field *fields)
{
    size_t at = 0;
    if (c->failed)
        return;
    while (at < c->length) {
        char *start = c->text + at;
        char *newline = memchr(start, '\n', c->length - at);
        size_t raw = newline != NULL ? (size_t)(newline - start) : c->length - at, length = raw;
        int unterminated = newline == NULL;
        sample_item item;
        sample_kind kind;
        at += raw + (newline != NULL);
        if (line_too_long(start, raw, !unterminated, SAMPLE_MAX_LINE)) {
            sample_say_too_long(c->reason);
            c->failed = 1;
            return;
        }
        if (length > 0 && start[length - 1] == '\r')
            length--;
        start[length] = '\0';
        kind = sample_parse_line(p->reader, fields, start, length, unterminated, &item, c->reason);
        if (kind == SAMPLE_CUT) {
            unsigned long line;
            sample_note_cut(0, start, length, &line, c->cut_text);
            c->cut = 1;
        }
        if (kind == SAMPLE_ERROR ||
            p->consumer->line(p->consumer->context, c->slot, &item, c->reason) < 0) {
            c->failed = 1;
            return;
        }
        c->rows += kind == SAMPLE_ROW;
        c->lines++;
    }
}

static void *worker(void *arg)
{
    pipeline *p = arg;
    sample_field *fields = malloc((p->reader->columns + 1) * sizeof *fields);
    pthread_mutex_lock(&p->lock);
    for (;;) {
        chunk *c;
        while (!p->quit && p->taken == p->filled)
            pthread_cond_wait(&p->queued, &p->lock);
        if (p->quit)
            break;
        c = &p->chunks[p->taken++ % p->count];
        pthread_mutex_unlock(&p->lock);
        if (fields == NULL && !c->failed) {
            snprintf(c->reason, sizeof c->reason, "out of memory");
            c->failed = 1;
        }
        read_lines(p, c, fields);
        pthread_mutex_lock(&p->lock);
        c->state = CHUNK_DONE;
        pthread_cond_broadcast(&p->done);
    }
    pthread_mutex_unlock(&p->lock);
    free(fields);
    return NULL;
}

/* A done chunk back to the consumer, and the reader's count of lines and
 * rows on by it. */
static sample_rows_status deliver(pipeline *p, chunk *c)
{
    sample_reader *r = p->reader;
    char message[SAMPLE_ROWS_MESSAGE_MAX];
    int rc = p->consumer->chunk_done(p->consumer->context, c->slot, r->line + 1, message);
    r->line += c->lines;
    r->rows += c->rows;
    if (c->cut) {
        r->cut_line = r->line;
        memcpy(r->cut_text, c->cut_text, sizeof r->cut_text);
    }
    if (c->capacity > 2 * p->chunk_size + SAMPLE_MAX_LINE / 16) {
        /* a long line grew it: memory stays constant */
        char *smaller = realloc(c->text, p->chunk_size + 1);
        if (smaller != NULL) {
            c->text = smaller;
            c->capacity = p->chunk_size + 1;
        }
    }
    if (rc < 0) {
        snprintf(r->message, sizeof r->message, "%s", message);
        return SAMPLE_ROWS_FAILED;
    }
    if (c->failed) {
        r->line++;
        snprintf(r->message, sizeof r->message, "%s:%lu: %s", r->name, r->line, c->reason);
        return SAMPLE_ROWS_FAILED;
    }
    return SAMPLE_ROWS_DONE;
}

/* Half a MiB of input in flight in all: 128 KiB chunks on two threads,
 * 32 KiB on eight. A consumer's output may be ten times its input (apply
 * on rows like "1,2,3"), and memory stays constant whatever the file. */
static size_t default_chunk_size(size_t count)
{
    size_t size = ((size_t)512 << 10) / count;
    if (size < ((size_t)32 << 10))
        size = (size_t)32 << 10;
    if (size > ((size_t)128 << 10))
        size = (size_t)128 << 10;
    return size;
}

sample_rows_status sample_rows_run(sample_reader *r, const sample_rows_consumer *consumer)
{
    pipeline p;
    pthread_t threads[SAMPLE_ROWS_MAX_THREADS];
    int started = 0, wanted = consumer->options.threads > SAMPLE_ROWS_MAX_THREADS
                                  ? SAMPLE_ROWS_MAX_THREADS
                                  : consumer->options.threads;
    sample_field *own_fields = NULL;
    size_t delivered = 0, i;
    sample_rows_status status = SAMPLE_ROWS_DONE;
    int read_failed = 0, read_errno = 0;

    memset(&p, 0, sizeof p);
    p.reader = r;
    p.consumer = consumer;
    p.count = sample_rows_slots(wanted);
    p.chunk_size = consumer->options.chunk_size > 0 ? consumer->options.chunk_size
                                                    : default_chunk_size(p.count);
    p.chunks = calloc(p.count, sizeof *p.chunks);
    /* what follows a chunk's last line end: at most a chunk's new bytes, or
     * a line that grew the chunk to the longest allowed */
    p.carry = malloc((p.chunk_size > SAMPLE_MAX_LINE ? p.chunk_size : SAMPLE_MAX_LINE) + 3);
    own_fields = malloc((r->columns + 1) * sizeof *own_fields);
    if (p.chunks == NULL || p.carry == NULL || own_fields == NULL) {
        snprintf(r->message, sizeof r->message, "%s: out of memory", r->name);
        free(p.chunks);
        free(p.carry);
        free(own_fields);
        return SAMPLE_ROWS_FAILED;
    }
    for (i = 0; i < p.count; i++)
        p.chunks[i].slot = (char *)consumer->slots + i * consumer->slot_size;
    pthread_mutex_init(&p.lock, NULL);
    pthread_cond_init(&p.queued, NULL);
    pthread_cond_init(&p.done, NULL);
    if (wanted > 1) {
        /* signals are the calling thread's to take (it checks stop) */
        sigset_t all, old;
        sigfillset(&all);
        pthread_sigmask(SIG_BLOCK, &all, &old);
        while (started < wanted && pthread_create(&threads[started], NULL, worker, &p) == 0)
            started++;
        pthread_sigmask(SIG_SETMASK, &old, NULL);
    }

    for (;;) {
        chunk *c;
        while (!p.finished && !read_failed && p.filled - delivered < p.count) {
            int got;
            if (stopped(consumer))
                break;
            c = &p.chunks[p.filled % p.count];
            got = fill(&p, c);
            if (got == -2)
                break;
            if (got < 0) {
                read_failed = 1;
                read_errno = errno;
                break;
            }
            if (got == 0)
                break;
            if (started == 0) {
                read_lines(&p, c, own_fields);
                c->state = CHUNK_DONE;
                p.filled++;
                break; /* deliver it before reading on */
            }
            pthread_mutex_lock(&p.lock);
            c->state = CHUNK_QUEUED;
            p.filled++;
            pthread_cond_signal(&p.queued);
            pthread_mutex_unlock(&p.lock);
        }
        if (delivered == p.filled) {
            if (stopped(consumer))
                status = SAMPLE_ROWS_STOPPED;
            break;
        }
        c = &p.chunks[delivered % p.count];
        pthread_mutex_lock(&p.lock);
        while (c->state != CHUNK_DONE)
            pthread_cond_wait(&p.done, &p.lock);
        pthread_mutex_unlock(&p.lock);
        status = deliver(&p, c);
        c->state = CHUNK_FREE;
        delivered++;
        if (status != SAMPLE_ROWS_DONE)
            break;
        if (stopped(consumer)) {
            status = SAMPLE_ROWS_STOPPED;
            break;
        }
    }

    pthread_mutex_lock(&p.lock);
    p.quit = 1;
    pthread_cond_broadcast(&p.queued);
    pthread_mutex_unlock(&p.lock);
    for (i = 0; i < (size_t)started; i++)
        pthread_join(threads[i], NULL);
    pthread_mutex_destroy(&p.lock);
    pthread_cond_destroy(&p.queued);
    pthread_cond_destroy(&p.done);
    for (i = 0; i < p.count; i++)
        free(p.chunks[i].text);
    free(p.chunks);
    free(p.carry);
    free(own_fields);

    if (status == SAMPLE_ROWS_DONE && read_failed) {
        if (stopped(consumer))
            return SAMPLE_ROWS_STOPPED;
        snprintf(r->message, sizeof r->message, "%s:%lu: %s", r->name, r->line,
                 read_errno == ENOMEM ? "out of memory" : "read error");
        return SAMPLE_ROWS_FAILED;
    }
    if (status == SAMPLE_ROWS_DONE && sample_reader_end(r) == SAMPLE_ERROR)
        return SAMPLE_ROWS_FAILED;
    return status;
}
