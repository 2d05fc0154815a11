/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "lines.h"

#include <errno.h>
#include <poll.h>
#include <string.h>
#include <unistd.h>

void line_reader_init(line_reader *r, int fd)
{
    memset(r, 0, sizeof *r);
    r->fd = fd;
}

static int fill(line_reader *r, int timeout_ms)
{
    struct pollfd p;
    ssize_t n;
    int ready;
    if (r->start > 0) {
        memmove(r->buffer, r->buffer + r->start, r->end - r->start);
        r->end -= r->start;
        r->start = 0;
    }
    p.fd = r->fd;
    p.events = POLLIN;
    p.revents = 0;
    do
        ready = poll(&p, 1, timeout_ms);
    while (ready < 0 && errno == EINTR);
    if (ready < 0)
        return LINE_ERROR;
    if (ready == 0)
        return LINE_TIMEOUT;
    do
        n = read(r->fd, r->buffer + r->end, sizeof r->buffer - r->end - 1);
    while (n < 0 && errno == EINTR);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK)
            return LINE_TIMEOUT;
        return LINE_ERROR;
    }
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
            if (len > LINE_MAX_BYTES)
                return LINE_TOO_LONG;
            if (len > 0 && start[len - 1] == '\r')
                len--;
            start[len] = '\0';
            *line = start;
            *length = len;
            return LINE_OK;
        }
        if (r->end - r->start >= LINE_MAX_BYTES) {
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
            start[len] = '\0';
            r->start = r->end;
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
