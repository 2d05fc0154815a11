/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Text lines from a source: a descriptor polled with a timeout (a serial
 * line) or a stdio stream (a sample file). One reader for both: the line
 * ends ("\n", or "\r\n"), a last line without one, and a bounded length. */
#ifndef FLUXCAL_COMMON_LINES_H
#define FLUXCAL_COMMON_LINES_H

#include <stddef.h>

/* Bytes read into buffer (at most room), 0 at the end, LINE_SOURCE_ERROR
 * (errno set) or LINE_SOURCE_TIMEOUT. timeout_ms < 0: wait for data. */
typedef long (*line_source)(void *context, char *buffer, size_t room, int timeout_ms);
#define LINE_SOURCE_ERROR (-1L)
#define LINE_SOURCE_TIMEOUT (-2L)
/* context: a pointer to the descriptor (poll, then read). */
long line_source_fd(void *context, char *buffer, size_t room, int timeout_ms);
/* context: a FILE * (fread; there is no timeout). */
long line_source_stdio(void *context, char *buffer, size_t room, int timeout_ms);

typedef struct line_reader {
    line_source read;
    void *context;
    char *buffer; /* grows to max_line + 3: a line, "\r\n", a NUL */
    size_t capacity, max_line, start, end;
    int eof;
    int overlong;     /* discarding the rest of a line longer than max_line */
    int unterminated; /* the line just returned had no line end (the last one) */
} line_reader;

enum { LINE_OK = 0, LINE_TIMEOUT = 1, LINE_EOF = 2, LINE_ERROR = -1, LINE_TOO_LONG = -2 };

/* Whether a line of length bytes, without its "\n", is longer than
 * max_line: a '\r' before the "\n" is the line end's, not the line's; a
 * last line without a line end (terminated 0) counts every byte. */
int line_too_long(const char *line, size_t length, int terminated, size_t max_line);

/* 0, or -1 when out of memory. */
int line_reader_init(line_reader *r, line_source read, void *context, size_t max_line);
void line_reader_free(line_reader *r);
/* The next line without its end, NUL-terminated in the reader's buffer,
 * valid until the next call. LINE_TOO_LONG reports (once) a line longer
 * than max_line, whose rest is skipped. A last line without "\n" is a line
 * (unterminated set). LINE_ERROR leaves errno set. */
int line_reader_next(line_reader *r, int timeout_ms, char **line, size_t *length);

#endif
