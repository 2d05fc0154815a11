/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What libfluxcal-file's parts share. */
#ifndef FLUXCAL_FILE_INTERNAL_H
#define FLUXCAL_FILE_INTERNAL_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#include "angles.h"
#include "textout.h"

/* The warnings a record of version 1 can hold (FLUXCAL_WARN_* to 0x8000). */
#define FLUXCAL_WARN_V1_FLAGS 0xFFFFu

/* The status for text that fitted or did not. */
static inline int file_finish(text_out *out, size_t *needed)
{
    return text_out_finish(out, needed) == 0 ? FLUXCAL_OK : FLUXCAL_ERR_BUFFER_TOO_SMALL;
}

/* A mask's parameters, named and separated by commas. */
void file_say_parameters(text_out *out, unsigned int mask);
/* The flag of a "warning_codes" entry, 0 for none known. */
unsigned int file_warning_flag(const char *code);

/* text into a record's fixed buffer, cut at a character when it is longer */
static inline void file_copy(char *to, size_t size, const char *text)
{
    text_out out;
    text_out_init(&out, to, size);
    text_out_str(&out, text);
    text_out_finish(&out, NULL);
}

/* The date's source as the file says it ("given", ...), NULL for none. */
const char *file_date_source_name(int source);

#endif
