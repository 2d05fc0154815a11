/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Output files that appear whole or not at all: written to a temporary
 * file beside the target, flushed to disk, then renamed into place. An
 * existing file is replaced only when the caller allows it, and never when
 * it is one of the command's inputs. "-" is standard output. */
#ifndef FLUXCAL_COMMON_OUTFILE_H
#define FLUXCAL_COMMON_OUTFILE_H

#include <stdio.h>

typedef struct outfile {
    FILE *fp;
    char path[4096];
    char temp[4096];
    int to_stdout;
    int replace;
} outfile;

/* What the calls below return besides 0: -1 with message set, or, for a
 * file that exists when replacing it was not asked for, OUTFILE_EXISTS
 * with message "PATH: file exists" (the front end says how to ask). */
#define OUTFILE_EXISTS (-2)

/* 0 on success, or as above. 'inputs' (may be NULL) lists paths the
 * output must not be, ending with NULL. */
int outfile_open(outfile *out, const char *path, int replace, const char *const *inputs,
                 char *message, size_t size);
/* Whether two names are one output: the same file, or, for files yet to be
 * made, the same place ("r.json" and "./r.json"). */
int outfile_same_target(const char *a, const char *b);
/* The temporary file's path while writing ("" for stdout). */
const char *outfile_partial_path(const outfile *out);
/* Flush, sync and move into place. 0 on success, or as above (the
 * temporary file is removed). */
int outfile_commit(outfile *out, char *message, size_t size);
/* Commit several outputs that must appear together or not at all: each is
 * finished, then each moved into place; when one fails, those already in
 * place are taken back (a file they replaced restored) and the rest thrown
 * away. 0 on success, or as above. At most OUTFILE_MAX_TOGETHER. */
#define OUTFILE_MAX_TOGETHER 4
int outfile_commit_all(outfile *const *outs, size_t count, char *message, size_t size);
/* Throw the output away. */
void outfile_abort(outfile *out);
/* After a write error: keep what reached the disk. A last line cut off by
 * the error is removed, the file is moved into place when that needs no
 * space and replaces nothing it may not (else it stays at its partial
 * path), and *where (size where_size) names where it is. Returns the number
 * of complete lines in it that are not comments, or -1 when nothing could
 * be kept (the file is then removed). */
long outfile_salvage(outfile *out, char *where, size_t where_size);

#endif
