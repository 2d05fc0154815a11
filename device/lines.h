/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Text lines from a descriptor, for the back-ends that read text (serial,
 * file): buffered, with a poll() timeout, bounded length. */
#ifndef FLUXCAL_DEVICE_LINES_H
#define FLUXCAL_DEVICE_LINES_H

#include <stddef.h>

#define LINE_MAX_BYTES 4096

typedef struct line_reader {
    int fd;
    char buffer[2 * LINE_MAX_BYTES];
    size_t start, end;
    int eof;
    int overlong; /* discarding the rest of a line longer than LINE_MAX_BYTES */
} line_reader;

enum { LINE_OK = 0, LINE_TIMEOUT = 1, LINE_EOF = 2, LINE_ERROR = -1, LINE_TOO_LONG = -2 };

void line_reader_init(line_reader *r, int fd);
/* The next line without its end ("\n" or "\r\n"), NUL-terminated in the
 * reader's buffer, valid until the next call. timeout_ms < 0: wait forever.
 * LINE_TOO_LONG reports (once) a line that was cut and skipped. A last
 * line without "\n" is a line. LINE_ERROR leaves errno set. */
int line_reader_next(line_reader *r, int timeout_ms, char **line, size_t *length);

#endif
