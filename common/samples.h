/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Sample files (docs/formats.md): '#' comment lines, a header naming the
 * columns, then rows; bx, by, bz required, t and ref optional, any other
 * columns carried along. The reader streams one line at a time in a buffer
 * that grows only to the longest line, and checks every value it uses. */
#ifndef FLUXCAL_CLI_SAMPLES_H
#define FLUXCAL_CLI_SAMPLES_H

#include <stddef.h>
#include <stdio.h>

#include "lines.h"

/* The columns fluxcal knows, in this order in sample_item.value. */
enum sample_column {
    COL_BX,
    COL_BY,
    COL_BZ,
    COL_T,
    COL_REF,
    COL_REF_X, /* a vector reference (fit's vector calibration), nT */
    COL_REF_Y,
    COL_REF_Z,
    COL_TEMP, /* the sensor's temperature, degC (fit's temperature terms) */
    COL_OVER, /* 1 where the instrument flagged the reading over its range, else 0 */
    COL_QW,   /* the vehicle's attitude, body to NED: a unit quaternion, scalar first */
    COL_QX,
    COL_QY,
    COL_QZ,
    COL_ROLL, /* ... or aerospace Euler angles (Z-Y-X), degrees */
    COL_PITCH,
    COL_YAW,
    COL_FIELD_N, /* the field's vector in NED at the reading, nT */
    COL_FIELD_E,
    COL_FIELD_D,
    COL_BX2, /* a second magnetometer beside the first, in the file's unit */
    COL_BY2,
    COL_BZ2,
    COL_AX, /* an accelerometer beside the sensor, any unit (fit's alignment) */
    COL_AY,
    COL_AZ,
    COL_GX, /* a gyro beside the sensor, rad/s in its frame (fit --gyro) */
    COL_GY,
    COL_GZ,
    COL_BX3, /* a third magnetometer, in the file's unit */
    COL_BY3,
    COL_BZ3,
    COL_KNOWN
};

/* Readings beyond this are not magnetometer data (1 T). */
#define SAMPLE_LIMIT_NT 1e9

/* Whether a value may stand in a column of a sample file (docs/formats.md):
 * bx, by, bz within 1e9 nT, ref in (0, 1e9], t finite, temp in
 * (-273.15, 1000) degC. The reader refuses
 * the rest, so the writers never write it. */
int sample_value_ok(int column, double v);
#define SAMPLE_MAX_LINE (1u << 20)

/* How a sample file is written when it is not quite fluxcal's own form
 * (docs/formats.md, "Other layouts"). */
typedef struct sample_format {
    double unit_nT;      /* nT per unit of bx, by, bz and ref: 1 unless --unit/--unit-nT */
    const char *columns; /* by position, the serial back-end's letters x y z r t _; NULL: by
                            the header's names */
    int no_header;       /* the first line is data */
    int reference_log;   /* a scalar magnetometer's log (fit --reference): t and ref
                            required, bx, by, bz not; t strictly increasing */
    int attitude_log;    /* a vehicle's attitude log (fit --attitude): t and an attitude
                            (qw, qx, qy, qz or roll, pitch, yaw) required, bx, by, bz
                            not; t strictly increasing */
    int strict_end;      /* refuse a last line without a line end (--strict) instead of
                            setting it aside */
    int unit_given;      /* unit_nT is the user's (--unit): a unit in the header's names
                            that differs is refused, not taken */
} sample_format;
void sample_format_init(sample_format *format);
/* nT per unit for "nT", "uT" (or "µT"), "mG", "G" or "T"; 0 for another name. */
double sample_unit_nT(const char *name);
#define SAMPLE_UNIT_NAMES "nT, uT, mG, G, T" /* for messages */
/* NULL when letters (len of them) are a valid column list, else why not (a
 * static string): up to 64 of x y z r t _, each of x y z once, r and t at
 * most once. The serial back-end's columns= follows the same rule. */
const char *sample_columns_problem(const char *letters, size_t len);
#define SAMPLE_MAX_COLUMN_LETTERS 64

typedef enum sample_kind {
    SAMPLE_COMMENT, /* a '#' line; text without the line ending */
    SAMPLE_BLANK,
    SAMPLE_HEADER, /* once, before any row */
    SAMPLE_ROW,
    SAMPLE_END,
    SAMPLE_ERROR, /* reader.message says where and why */
    SAMPLE_CUT    /* the input's last line has no line end: a writer may have stopped in
                     the middle of it, so it is set aside, not read (reader.cut_line) */
} sample_kind;

/* How a row's values were written (sample_item.flags). */
#define SAMPLE_TIME_ISO 1u      /* t was an ISO 8601 date and time (seconds since 1970) */
#define SAMPLE_TIME_NO_ZONE 2u  /* ... without a zone, read as UTC */
#define SAMPLE_DECIMAL_COMMA 4u /* a field was read with a decimal comma (';' files) */
#define SAMPLE_MISSING                                                                             \
    8u /* SAMPLE_BLANK: an IAGA-2002 row with a missing value                                      \
          (99999 or 88888), carried as text, not a reading */

typedef struct sample_field {
    size_t start, length; /* in the line, quotes included */
} sample_field;

typedef struct sample_item {
    sample_kind kind;
    const char *text; /* the whole line (no BOM, no line ending), valid
                         until the next call */
    size_t length;
    double value[COL_KNOWN];    /* SAMPLE_ROW: known columns; NaN when absent */
    unsigned flags;             /* SAMPLE_ROW: SAMPLE_TIME_* and SAMPLE_DECIMAL_COMMA */
    const sample_field *fields; /* SAMPLE_ROW, SAMPLE_HEADER: where each field is in text */
} sample_item;

typedef struct sample_reader {
    FILE *fp;
    char name[256]; /* as messages show it */
    unsigned long line;
    line_reader lines;
    int header_seen;
    unsigned long rows;
    size_t columns;
    int column[COL_KNOWN]; /* index of each known column, or -1 */
    sample_format format;
    char separator;                /* ',', ';', '\t', or ' ' for runs of blanks */
    unsigned char byte_class[256]; /* what each byte is to the field splitter */
    char columns_letters[SAMPLE_MAX_COLUMN_LETTERS + 1];
    int aliased;                /* a known column was found under another name (x, mx, mag_x...) */
    int name_unit;              /* the field's unit as the header's names give it, -1 for none */
    double t_scale;             /* seconds per unit of t: 1, or as its name or layout says */
    const char *layout_name;    /* a tool's layout recognised by its names, or NULL */
    int unit_from_layout;       /* name_unit is the layout's, not written in the names */
    int iaga;                   /* an IAGA-2002 file: its header records are comments */
    int iaga_hdz;               /* ... reporting H, D (minutes of arc), Z: bx, by hold H, D */
    int iaga_time;              /* ... the TIME column, joined to DATE for t (-1: none) */
    int auto_header;            /* a first line of numbers was taken as data (no --no-header) */
    char columns_conflict[160]; /* --columns against the header's names, "" when they agree */
    sample_field *fields;       /* 'columns' + 1 of them */
    unsigned long cut_line;     /* the line set aside as SAMPLE_CUT, 0 for none */
    char cut_text[48];          /* its beginning, for the warning */
    char message[800];
} sample_reader;

/* name is what messages call the input ("-" shows as <stdin>). Returns 0, or
 * -1 when out of memory (message set). */
int sample_reader_init(sample_reader *reader, FILE *fp, const char *name);
/* The same for a file in another layout (format copied; NULL: fluxcal's). */
int sample_reader_init_format(sample_reader *reader, FILE *fp, const char *name,
                              const sample_format *format);
/* After the header (or the first row without one): what was read other than
 * fluxcal's own form, as a phrase ("semicolon-separated; columns mx, my, mz
 * as bx, by, bz; in uT"), or "" when nothing was. */
void sample_reader_describe(const sample_reader *reader, char *text, size_t size);
/* The attitude the file gives each reading: 4 (qw, qx, qy, qz), 3 (roll,
 * pitch, yaw) or 0 (none, or not all of either). */
int sample_reader_attitude(const sample_reader *reader);
/* The field's unit as the header's names gave it ("uT"), or NULL. */
const char *sample_reader_unit_name(const sample_reader *reader);
void sample_reader_free(sample_reader *reader);
sample_kind sample_reader_next(sample_reader *reader, sample_item *item);

/* Why a line is refused, without the "file:line: " messages put before it. */
#define SAMPLE_REASON_MAX 400
/* Why a line longer than SAMPLE_MAX_LINE is refused, into reason. */
void sample_say_too_long(char *reason);

/* One line after the header (a comment, a blank line or a row), by the
 * rules sample_reader_next follows: any thread may call it at once on its
 * own lines, with its own fields (reader->columns + 1 of them), since the
 * reader is only read. unterminated: the line is the input's last and has
 * no line end. SAMPLE_ERROR sets reason[SAMPLE_REASON_MAX]; a row is not
 * counted in reader->rows. */
sample_kind sample_parse_line(const sample_reader *reader, sample_field *fields, const char *line,
                              size_t length, int unterminated, sample_item *item, char *reason);
/* At the end of the input: SAMPLE_END, or SAMPLE_ERROR (message set) when
 * there was no header or no row. */
sample_kind sample_reader_end(sample_reader *reader);

/* The warning for a line set aside as SAMPLE_CUT (name, line and its
 * beginning), into text; "" when none was. */
void sample_say_cut(const char *name, unsigned long line, const char *beginning, char *text,
                    size_t size);
/* The warning for rows left out for a missing value, into text. */
void sample_say_missing(const char *name, size_t count, char *text, size_t size);
/* An IAGA-2002 file's H and D (minutes of arc) as x = H cos D, y = H sin D,
 * and back. */
void sample_hd_to_xy(double *first, double *second);
void sample_xy_to_hd(double *first, double *second);
/* Note line (text, length) as the one set aside. */
void sample_note_cut(unsigned long line, const char *text, size_t length, unsigned long *cut_line,
                     char cut_text[48]);

/* Field i of a row or header, as it was written. */
const char *sample_field_text(const sample_item *item, size_t i, size_t *length);

/* A sample file held in memory, for fit. */
typedef struct sample_set {
    size_t count, capacity;
    double *raw; /* 3 per sample */
    double *ref; /* per sample when has_ref */
    int has_ref;
    double *t; /* per sample when has_t */
    int has_t;
    double *ref_vector; /* 3 per sample when has_ref_vector (ref_x, ref_y, ref_z) */
    int has_ref_vector;
    double *temp; /* per sample when has_temp, degC */
    int has_temp;
    unsigned char *over; /* per sample: 1 where flagged over range (0 without the column) */
    int has_over;
    double *attitude;  /* per sample when has_attitude: qw qx qy qz (4), or roll pitch yaw
                          in degrees (3) */
    int has_attitude;  /* 0, 3 (Euler angles) or 4 (a quaternion) */
    double *field_ned; /* 3 per sample when has_field_ned (field_n, field_e, field_d) */
    int has_field_ned;
    double *accel; /* 3 per sample when has_accel (ax, ay, az) */
    int has_accel;
    double *raw2; /* 3 per sample when has_raw2 (bx2, by2, bz2): a second magnetometer */
    int has_raw2;
    double *gyro; /* 3 per sample when has_gyro (gx, gy, gz), rad/s */
    int has_gyro;
    double *raw3; /* 3 per sample when has_raw3 (bx3, by3, bz3): a third magnetometer */
    int has_raw3;
    const char *unit_name;  /* the field's unit as the names gave it, or NULL */
    double unit_nT;         /* nT per unit the values were read in */
    unsigned flags;         /* every row's sample_item.flags, together */
    size_t missing;         /* rows left out for a missing value (SAMPLE_MISSING) */
    int iaga;               /* read as IAGA-2002 (whose times the layout says) */
    unsigned long cut_line; /* the reader's, with the beginning of the line */
    char cut_text[48];
    /* "# key: value" comment lines, for the simulator's truth */
    char **meta_key, **meta_value;
    size_t meta_count;
} sample_set;

/* Read a whole file, its rows as options say (common/rows.h; NULL: on one
 * thread); 0 on success, else -1 with reader-style message in message[].
 * Too few rows for anything is the caller's judgement. */
struct sample_rows_options;
int sample_set_read(sample_set *set, FILE *fp, const char *name, const sample_format *format,
                    const struct sample_rows_options *options, char *layout, size_t layout_size,
                    char *message, size_t size);
void sample_set_free(sample_set *set);
const char *sample_set_meta(const sample_set *set, const char *key);
/* When the readings were taken: the file's "# acquired:" line, else the
 * first reading's time when the times are dates (ISO 8601), as
 * YYYY-MM-DDThh:mm:ssZ in text[size]; NULL when neither says. */
const char *sample_set_acquired(const sample_set *set, char *text, size_t size);
/* What flags (sample_item.flags of the rows) say of how the file was
 * written, as phrases appended to text ("" adds nothing). */
void sample_describe_flags(unsigned flags, char *text, size_t size);

/* The display name of an input path. */
const char *sample_display_name(const char *path);

#endif
