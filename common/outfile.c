/* SPDX-License-Identifier: GPL-3.0-or-later */
/* realpath() is XSI */
#define _XOPEN_SOURCE 700
#include "outfile.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The process's umask. Linux says it in /proc (since 4.7) without it being
 * set: umask() itself must set it to read it, which for a moment changes it
 * for every thread of the process (a library's caller may have others). */
static mode_t process_umask(void)
{
    char line[128];
    FILE *status = fopen("/proc/self/status", "r");
    mode_t mask;
    while (status != NULL && fgets(line, sizeof line, status) != NULL) {
        unsigned int value;
        if (sscanf(line, "Umask: %o", &value) == 1) {
            fclose(status);
            return (mode_t)value;
        }
    }
    if (status != NULL)
        fclose(status);
    mask = umask(0);
    umask(mask);
    return mask;
}

/* The file a name leads to, as device and inode; "-" is standard input. */
static int identity(const char *name, struct stat *st)
{
    return strcmp(name, "-") == 0 ? fstat(STDIN_FILENO, st) : stat(name, st);
}

static int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    if (identity(a, &sa) != 0 || identity(b, &sb) != 0)
        return 0;
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

/* Where a name would be created: its folder's real path and its last part. */
static int resolved(const char *name, char *out, size_t size)
{
    char folder[4096], real[4096];
    const char *slash = strrchr(name, '/');
    size_t len = slash ? (size_t)(slash - name) : 0;
    if (len >= sizeof folder)
        return -1;
    if (slash == NULL)
        strcpy(folder, ".");
    else if (len == 0)
        strcpy(folder, "/");
    else {
        memcpy(folder, name, len);
        folder[len] = '\0';
    }
    if (realpath(folder, real) == NULL)
        return -1;
    return snprintf(out, size, "%s/%s", real, slash ? slash + 1 : name) < (int)size ? 0 : -1;
}

int outfile_same_target(const char *a, const char *b)
{
    char ra[8300], rb[8300];
    if (same_file(a, b))
        return 1;
    if (resolved(a, ra, sizeof ra) != 0 || resolved(b, rb, sizeof rb) != 0)
        return strcmp(a, b) == 0;
    return strcmp(ra, rb) == 0;
}

int outfile_open(outfile *out, const char *path, int replace, const char *const *inputs,
                 char *message, size_t size)
{
    struct stat st;
    mode_t mask;
    int fd;
    memset(out, 0, sizeof *out);
    out->replace = replace;
    if (strcmp(path, "-") == 0) {
        out->fp = stdout;
        out->to_stdout = 1;
        return 0;
    }
    for (; inputs != NULL && *inputs != NULL; inputs++)
        if (same_file(path, *inputs)) {
            snprintf(message, size, "%s: refusing to write over an input file", path);
            return -1;
        }
    if (stat(path, &st) == 0) {
        if (!replace) {
            snprintf(message, size, "%s: file exists", path);
            return OUTFILE_EXISTS;
        }
        if (!S_ISREG(st.st_mode)) {
            snprintf(message, size, "%s: not a regular file", path);
            return -1;
        }
    }
    if (strlen(path) + 16 > sizeof out->temp) {
        snprintf(message, size, "%.200s...: path too long", path);
        return -1;
    }
    snprintf(out->path, sizeof out->path, "%s", path);
    snprintf(out->temp, sizeof out->temp, "%s.partial-XXXXXX", path);
    fd = mkstemp(out->temp);
    if (fd < 0) {
        snprintf(message, size, "%s: cannot create: %s", path, strerror(errno));
        return -1;
    }
    /* mkstemp makes the file private; a finished output gets the usual mode. */
    mask = process_umask();
    if (fchmod(fd, 0666 & ~mask) != 0 || (out->fp = fdopen(fd, "w")) == NULL) {
        snprintf(message, size, "%s: %s", out->temp, strerror(errno));
        close(fd);
        unlink(out->temp);
        return -1;
    }
    return 0;
}

const char *outfile_partial_path(const outfile *out)
{
    return out->to_stdout ? "" : out->temp;
}

/* Flush, sync and close; on failure the temporary file is removed. */
static int finish(outfile *out, char *message, size_t size)
{
    if (out->to_stdout) {
        if (fflush(stdout) != 0 || ferror(stdout)) {
            snprintf(message, size, "<stdout>: write error: %s", strerror(errno));
            return -1;
        }
        return 0;
    }
    if (fflush(out->fp) != 0 || ferror(out->fp) || fsync(fileno(out->fp)) != 0) {
        snprintf(message, size, "%s: write error: %s", out->path, strerror(errno));
        outfile_abort(out);
        return -1;
    }
    if (fclose(out->fp) != 0) {
        out->fp = NULL;
        snprintf(message, size, "%s: write error: %s", out->path, strerror(errno));
        outfile_abort(out);
        return -1;
    }
    out->fp = NULL;
    return 0;
}

/* Move a finished file into place; on failure the temporary file is
 * removed. */
static int install(outfile *out, char *message, size_t size)
{
    if (out->to_stdout)
        return 0;
    if (!out->replace) {
        /* link() fails rather than replace a file that appeared meanwhile. */
        if (link(out->temp, out->path) == 0) {
            unlink(out->temp);
            out->temp[0] = '\0';
            return 0;
        }
        if (errno == EEXIST) {
            snprintf(message, size, "%s: file exists", out->path);
            outfile_abort(out);
            return OUTFILE_EXISTS;
        }
    }
    if (rename(out->temp, out->path) != 0) {
        snprintf(message, size, "%s: cannot rename into place: %s", out->path, strerror(errno));
        outfile_abort(out);
        return -1;
    }
    out->temp[0] = '\0';
    return 0;
}

int outfile_commit(outfile *out, char *message, size_t size)
{
    return finish(out, message, size) < 0 ? -1 : install(out, message, size);
}

int outfile_commit_all(outfile *const *outs, size_t count, char *message, size_t size)
{
    char backup[OUTFILE_MAX_TOGETHER][4096 + 16];
    int existed[OUTFILE_MAX_TOGETHER];
    size_t i, j, installed = 0;
    struct stat st;
    int rc = 0;
    if (count > OUTFILE_MAX_TOGETHER) {
        snprintf(message, size, "too many outputs at once");
        for (i = 0; i < count; i++)
            outfile_abort(outs[i]);
        return -1;
    }
    for (i = 0; i < count; i++)
        if (finish(outs[i], message, size) < 0) {
            for (j = 0; j < count; j++)
                outfile_abort(outs[j]);
            return -1;
        }
    /* What each replaces is kept under a second name until all are in
     * place, so that a later one failing can put it back. */
    for (i = 0; i < count; i++) {
        backup[i][0] = '\0';
        existed[i] = !outs[i]->to_stdout && lstat(outs[i]->path, &st) == 0;
        if (existed[i] && outs[i]->replace) {
            snprintf(backup[i], sizeof backup[i], "%s.previous", outs[i]->temp);
            if (link(outs[i]->path, backup[i]) != 0)
                backup[i][0] = '\0';
        }
    }
    for (; installed < count; installed++)
        if ((rc = install(outs[installed], message, size)) < 0)
            break;
    if (installed < count) {
        for (j = 0; j < installed; j++) {
            if (backup[j][0] != '\0')
                rename(backup[j], outs[j]->path);
            else if (!existed[j] && !outs[j]->to_stdout)
                unlink(outs[j]->path);
            backup[j][0] = '\0';
        }
        for (j = installed + 1; j < count; j++)
            outfile_abort(outs[j]);
    }
    for (i = 0; i < count; i++)
        if (backup[i][0] != '\0')
            unlink(backup[i]);
    return installed < count ? rc : 0;
}

void outfile_abort(outfile *out)
{
    if (out->to_stdout)
        return;
    if (out->fp != NULL)
        fclose(out->fp);
    out->fp = NULL;
    if (out->temp[0] != '\0')
        unlink(out->temp);
    out->temp[0] = '\0';
}

/* Cut the file after its last newline; the number of lines that hold
 * neither a comment nor nothing. */
static long trim_and_count(int fd)
{
    char buffer[65536];
    off_t size = lseek(fd, 0, SEEK_END), pos = 0, last_newline = -1;
    long lines = 0;
    int at_line_start = 1, comment = 0, blank = 1;
    if (size < 0 || lseek(fd, 0, SEEK_SET) != 0)
        return -1;
    while (pos < size) {
        ssize_t got = read(fd, buffer, sizeof buffer), i;
        if (got <= 0)
            return -1;
        for (i = 0; i < got; i++) {
            char c = buffer[i];
            if (at_line_start) {
                comment = c == '#';
                blank = 1;
                at_line_start = 0;
            }
            if (c == '\n') {
                last_newline = pos + i;
                if (!comment && !blank)
                    lines++;
                at_line_start = 1;
            } else if (c != '\r') {
                blank = 0;
            }
        }
        pos += got;
    }
    if (ftruncate(fd, last_newline + 1) != 0)
        return -1;
    return lines;
}

long outfile_salvage(outfile *out, char *where, size_t where_size)
{
    long lines;
    int fd;
    if (out->to_stdout) {
        snprintf(where, where_size, "standard output");
        return 0;
    }
    if (out->fp != NULL) {
        fflush(out->fp); /* what fits still goes; errors are expected here */
        fclose(out->fp);
        out->fp = NULL;
    }
    fd = open(out->temp, O_RDWR);
    if (fd < 0) {
        outfile_abort(out);
        return -1;
    }
    lines = trim_and_count(fd);
    fsync(fd);
    close(fd);
    if (lines < 0) {
        outfile_abort(out);
        return -1;
    }
    if (out->replace ? rename(out->temp, out->path) == 0
                     : link(out->temp, out->path) == 0 && unlink(out->temp) == 0) {
        snprintf(where, where_size, "%s", out->path);
    } else {
        snprintf(where, where_size, "%s", out->temp);
    }
    out->temp[0] = '\0';
    return lines;
}
