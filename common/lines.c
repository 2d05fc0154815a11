/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "lines.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define FIRST_CAPACITY 65536

long line_source_fd(void *context, char *buffer, size_t room, int timeout_ms)
{
    int fd = *(const int *)context;
    struct pollfd p;
    ssize_t n;
    int ready;
    p.fd = fd;
    p.events = POLLIN;
    p.revents = 0;
    do
        ready = poll(&p, 1, timeout_ms);
    while (ready < 0 && errno == EINTR);
    if (ready < 0)
        return LINE_SOURCE_ERROR;
    if (ready == 0)
        return LINE_SOURCE_TIMEOUT;
    do
        n = read(fd, buffer, room);
    while (n < 0 && errno == EINTR);
    if (n < 0)
        return errno == EAGAIN || errno == EWOULDBLOCK ? LINE_SOURCE_TIMEOUT : LINE_SOURCE_ERROR;
    return (long)n;
}

long line_source_stdio(void *context, char *buffer, size_t room, int timeout_ms)
{
    FILE *fp = context;
    size_t n = fread(buffer, 1, room, fp);
    (void)timeout_ms;
    if (n == 0 && ferror(fp))
        return LINE_SOURCE_ERROR;
    return (long)n;
}

int line_too_long(const char *line, size_t length, int terminated, size_t max_line)
{
    if (!terminated)
        return length > max_line;
    return length > max_line + 1 || (length == max_line + 1 && line[length - 1] != '\r');
}

int line_reader_init(line_reader *r, line_source read, void *context, size_t max_line)
{
    memset(r, 0, sizeof *r);
    r->read = read;
    r->context = context;
    r->max_line = max_line;
    r->capacity = max_line + 3 < FIRST_CAPACITY ? max_line + 3 : FIRST_CAPACITY;
    r->buffer = malloc(r->capacity);
    return r->buffer != NULL ? 0 : -1;
}

void line_reader_free(line_reader *r)
{
    free(r->buffer);
    r->buffer = NULL;
}

static int fill(line_reader *r, int timeout_ms)
{
    long n;
    if (r->start > 0) {
        memmove(r->buffer, r->buffer + r->start, r->end - r->start);
        r->end -= r->start;
        r->start = 0;
    }
    if (r->end + 1 >= r->capacity) { /* a line this long may still end: room for it */
        size_t bigger = r->capacity * 2 < r->max_line + 3 ? r->capacity * 2 : r->max_line + 3;
        char *grown = realloc(r->buffer, bigger);
        if (grown == NULL) {
            errno = ENOMEM;
            return LINE_ERROR;
        }
        r->buffer = grown;
        r->capacity = bigger;
    }
    n = r->read(r->context, r->buffer + r->end, r->capacity - r->end - 1, timeout_ms);
    if (n == LINE_SOURCE_TIMEOUT)
        return LINE_TIMEOUT;
    if (n < 0)
        return LINE_ERROR;
    if (n == 0)
        r->eof = 1;
    r->end += (size_t)n;
    return LINE_OK;
}

int line_reader_next(line_reader *r, int timeout_ms, char **line, size_t *length)
{
    for (;;) {
        char *start = r->buffer + r->start;
        char *newline = memchr(start, '\n', r->end - r->start);
        int status;
        if (newline != NULL) {
            size_t len = (size_t)(newline - start);
            r->start += len + 1;
            if (r->overlong) {
                r->overlong = 0;
                continue;
            }
            if (line_too_long(start, len, 1, r->max_line))
                return LINE_TOO_LONG;
            if (len > 0 && start[len - 1] == '\r')
                len--;
            start[len] = '\0';
            r->unterminated = 0;
            *line = start;
            *length = len;
            return LINE_OK;
        }
        if (r->end - r->start > r->max_line + 1) {
            int first = !r->overlong;
            r->start = r->end = 0;
            r->overlong = 1;
            if (first)
                return LINE_TOO_LONG;
            continue;
        }
        if (r->eof) {
            size_t len = r->end - r->start;
            if (len == 0 || r->overlong)
                return LINE_EOF;
            if (line_too_long(start, len, 0, r->max_line)) {
                r->start = r->end;
                return LINE_TOO_LONG;
            }
            start[len] = '\0';
            r->start = r->end;
            r->unterminated = 1;
            if (start[len - 1] == '\r')
                start[--len] = '\0';
            *line = start;
            *length = len;
            return LINE_OK;
        }
        status = fill(r, timeout_ms);
        if (status != LINE_OK)
            return status;
    }
}
