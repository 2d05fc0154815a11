/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_LAYOUT_H
#define FLUXCAL_LAYOUT_H

#include <stddef.h>

#include "export.h"

/* The public structs as this build of the library laid them out, for
 * bindings that cannot read C headers (ctypes, an FFI): they build their
 * mirrors from it, so that a layout is written once, here, and an offset
 * can never disagree with the compiler's. */

/* One member: its name, its element type (a FLUXCAL_MEMBER_* letter),
 * how many elements (1 for a scalar, N for an array), its offset in bytes
 * and, for FLUXCAL_MEMBER_STRUCT, the member's struct by its typedef name.
 * An enum-typed member is FLUXCAL_MEMBER_INT. Fixed forever. */
typedef struct fluxcal_member {
    const char *name;
    char type;
    size_t count;
    size_t offset;
    const char *struct_name;
} fluxcal_member;

#define FLUXCAL_MEMBER_DOUBLE 'd'
#define FLUXCAL_MEMBER_INT 'i'
#define FLUXCAL_MEMBER_UINT 'u'    /* unsigned int */
#define FLUXCAL_MEMBER_SIZE 'z'    /* size_t */
#define FLUXCAL_MEMBER_ULONG 'l'   /* unsigned long */
#define FLUXCAL_MEMBER_CHAR 'c'    /* char arrays: NUL-terminated text */
#define FLUXCAL_MEMBER_POINTER 'p' /* a pointer to data */
#define FLUXCAL_MEMBER_TEXT 's'    /* const char *: NUL-terminated text */
#define FLUXCAL_MEMBER_STRUCT 'S'  /* a struct by value (struct_name) */

#ifdef __cplusplus
extern "C" {
#endif

/* The members of the public struct of this typedef name (for example
 * "fluxcal_calibration"), in declaration order, with the struct's size in
 * *size and the count in *members; NULL (and 0 in both) for a name that
 * is not one of libfluxcal's structs. Any of the outputs may be NULL. */
FLUXCAL_API const fluxcal_member *fluxcal_struct_layout(const char *struct_name, size_t *members,
                                                        size_t *size);

#ifdef __cplusplus
}
#endif

#endif
