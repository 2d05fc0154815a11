/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "samples.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "numtext.h"
#include "rows.h"

/* Each known column's names, its own first (the one messages use), then the
 * others other tools and phones write (phyphox's "Magnetic Field x", iOS
 * SensorLog's "magnetometerX"). Names are compared as keys: lower case,
 * without blanks, '_', '-' or '.', and without a unit ("x (uT)", "Bx [nT]",
 * "mag_x_uT"), which is then the column's unit (header_key). */
static const char *const column_names[COL_KNOWN][9] = {
    {"bx", "x", "mx", "mag_x", "magx", "magneticfieldx", "magnetometerx", "magfieldx", NULL},
    {"by", "y", "my", "mag_y", "magy", "magneticfieldy", "magnetometery", "magfieldy", NULL},
    {"bz", "z", "mz", "mag_z", "magz", "magneticfieldz", "magnetometerz", "magfieldz", NULL},
    {"t", "time", "timestamp", NULL},
    {"ref", NULL},
    {"ref_x", NULL},
    {"ref_y", NULL},
    {"ref_z", NULL},
    {"temp", "temperature", "temp_c", NULL},
    {"over_range", "overrange", NULL},
    {"qw", NULL},
    {"qx", NULL},
    {"qy", NULL},
    {"qz", NULL},
    {"roll", NULL},
    {"pitch", NULL},
    {"yaw", "heading", NULL},
    {"field_n", NULL},
    {"field_e", NULL},
    {"field_d", NULL},
    {"bx2", NULL},
    {"by2", NULL},
    {"bz2", NULL},
    {"ax", "accel_x", NULL},
    {"ay", "accel_y", NULL},
    {"az", "accel_z", NULL},
    {"gx", "gyro_x", NULL},
    {"gy", "gyro_y", NULL},
    {"gz", "gyro_z", NULL},
    {"bx3", NULL},
    {"by3", NULL},
    {"bz3", NULL}};

#define known_name(k) (column_names[k][0])

/* How many of the count known columns from first the file has. */
static int columns_present(const sample_reader *r, int first, int count)
{
    int k, present = 0;
    for (k = first; k < first + count; k++)
        present += r->column[k] >= 0;
    return present;
}

/* The columns that hold a field, in the file's unit: bx by bz, ref, the
 * vector reference, the field in NED. */
static int field_column(int k)
{
    return k <= COL_BZ || k == COL_REF || (k >= COL_REF_X && k <= COL_REF_Z) ||
           (k >= COL_FIELD_N && k <= COL_FIELD_D) || (k >= COL_BX2 && k <= COL_BZ2) ||
           (k >= COL_BX3 && k <= COL_BZ3);
}

const char *sample_display_name(const char *path)
{
    return strcmp(path, "-") == 0 ? "<stdin>" : path;
}

static void fail(sample_reader *r, const char *format, ...)
{
    char reason[400];
    va_list ap;
    va_start(ap, format);
    vsnprintf(reason, sizeof reason, format, ap);
    va_end(ap);
    if (r->line > 0)
        snprintf(r->message, sizeof r->message, "%s:%lu: %s", r->name, r->line, reason);
    else
        snprintf(r->message, sizeof r->message, "%s: %s", r->name, reason);
}

void sample_format_init(sample_format *format)
{
    memset(format, 0, sizeof *format);
    format->unit_nT = 1.0;
}

double sample_unit_nT(const char *name)
{
    static const struct {
        const char *name;
        double nT;
    } units[] = {{"nT", 1.0}, {"uT", 1e3}, {"\xC2\xB5T", 1e3}, {"mG", 1e2}, {"G", 1e5}, {"T", 1e9}};
    size_t i;
    for (i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strcmp(name, units[i].name) == 0)
            return units[i].nT;
    return 0.0;
}

const char *sample_columns_problem(const char *letters, size_t len)
{
    size_t i, axes = 0;
    if (len == 0 || len > SAMPLE_MAX_COLUMN_LETTERS)
        return "give 1 to 64 of x y z r t _";
    for (i = 0; i < len; i++) {
        if (strchr("xyzrt_", letters[i]) == NULL || letters[i] == '\0')
            return "the letters are x y z r t and _ (a column to skip)";
        if (letters[i] != '_' && memchr(letters + i + 1, letters[i], len - i - 1) != NULL)
            return "a letter other than _ given twice";
        axes += letters[i] == 'x' || letters[i] == 'y' || letters[i] == 'z';
    }
    return axes == 3 ? NULL : "x, y and z must each be given";
}

int sample_reader_init(sample_reader *r, FILE *fp, const char *name)
{
    return sample_reader_init_format(r, fp, name, NULL);
}

int sample_reader_init_format(sample_reader *r, FILE *fp, const char *name,
                              const sample_format *format)
{
    memset(r, 0, sizeof *r);
    if (format != NULL)
        r->format = *format;
    else
        sample_format_init(&r->format);
    if (r->format.columns != NULL) {
        size_t n = strlen(r->format.columns);
        if (n > SAMPLE_MAX_COLUMN_LETTERS)
            n = SAMPLE_MAX_COLUMN_LETTERS;
        memcpy(r->columns_letters, r->format.columns, n);
        r->columns_letters[n] = '\0';
        r->format.columns = r->columns_letters;
    }
    r->name_unit = -1;
    r->t_scale = 1.0;
    r->iaga_time = -1;
    r->fp = fp;
    snprintf(r->name, sizeof r->name, "%s", sample_display_name(name));
    if (line_reader_init(&r->lines, line_source_stdio, fp, SAMPLE_MAX_LINE) < 0) {
        fail(r, "out of memory");
        return -1;
    }
    return 0;
}

void sample_reader_free(sample_reader *r)
{
    line_reader_free(&r->lines);
    free(r->fields);
    r->fields = NULL;
}

/* 1 with a line, 0 at the end, -1 on error. */
static int next_line(sample_reader *r, char **line, size_t *length)
{
    switch (line_reader_next(&r->lines, -1, line, length)) {
    case LINE_OK:
        r->line++;
        if (r->line == 1 && *length >= 3 && memcmp(*line, "\xEF\xBB\xBF", 3) == 0) {
            *line += 3;
            *length -= 3;
        }
        return 1;
    case LINE_EOF:
        return 0;
    case LINE_TOO_LONG: {
        char reason[SAMPLE_REASON_MAX];
        r->line++;
        sample_say_too_long(reason);
        fail(r, "%s", reason);
        return -1;
    }
    default:
        fail(r, errno == ENOMEM ? "out of memory" : "read error");
        return -1;
    }
}

/* A control character other than tab: no text file of ours holds one. */
static int bad_byte(unsigned char c)
{
    return (c < 0x20 && c != '\t') || c == 0x7f;
}

static int is_separator(const sample_reader *r, char c)
{
    return r->separator == ' ' ? c == ' ' || c == '\t' : c == r->separator;
}

/* What each byte is to split(), once the separator is known: a table, so
 * that an ordinary byte costs one load and one test. */
enum { BYTE_PLAIN = 0, BYTE_SEPARATOR = 1, BYTE_BAD = 2 };
static void set_separator(sample_reader *r, char separator)
{
    int c;
    r->separator = separator;
    for (c = 0; c < 256; c++)
        r->byte_class[c] = bad_byte((unsigned char)c) ? BYTE_BAD
                           : is_separator(r, (char)c) ? BYTE_SEPARATOR
                                                      : BYTE_PLAIN;
}

static void say(char *reason, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vsnprintf(reason, SAMPLE_REASON_MAX, format, ap);
    va_end(ap);
}

void sample_say_too_long(char *reason)
{
    say(reason, "line longer than %u bytes (binary data?)", SAMPLE_MAX_LINE);
}

/* Past the plain bytes from i, eight at a time while a whole word is plain:
 * no byte below 0x20 (control bytes; a tab is left to the table, which
 * knows whether it separates), none 0x7f, none the separator. The tests
 * are exact for "is there such a byte" (Bit Twiddling Hacks' haszero and
 * hasless). */
static size_t skip_plain_words(const char *line, size_t i, size_t length, char separator)
{
    const uint64_t ones = UINT64_C(0x0101010101010101), highs = UINT64_C(0x8080808080808080);
    const uint64_t sep = ones * (unsigned char)separator, del = ones * 0x7f;
    while (i + 8 <= length) {
        uint64_t w, control, deletes, separators;
        memcpy(&w, line + i, 8);
        control = (w - ones * 0x20) & ~w & highs;
        deletes = ((w ^ del) - ones) & ~(w ^ del) & highs;
        separators = ((w ^ sep) - ones) & ~(w ^ sep) & highs;
        if ((control | deletes | separators) != 0)
            break;
        i += 8;
    }
    return i;
}

/* Split a line at the separator outside double quotes (runs of blanks, and
 * blanks around the line, for ' '). Returns the number of fields (at most
 * max; one more means "too many"), or 0 on a bad byte or quote, with
 * reason[SAMPLE_REASON_MAX] set. */
static size_t split(const sample_reader *r, const char *line, size_t length, sample_field *fields,
                    size_t max, char *reason)
{
    const unsigned char *byte_class = r->byte_class;
    size_t count = 0, i = 0;
    if (r->separator == ' ') {
        while (i < length && is_separator(r, line[i]))
            i++;
        while (length > i && is_separator(r, line[length - 1]))
            length--;
    }
    for (;;) {
        size_t start = i;
        if (i < length && line[i] == '"') {
            for (i++;; i++) {
                if (i >= length) {
                    say(reason, "unterminated quote in field %zu", count + 1);
                    return 0;
                }
                if (bad_byte((unsigned char)line[i])) { /* quotes hide no binary data */
                    say(reason, "binary data (byte 0x%02x at column %zu)", (unsigned char)line[i],
                        i + 1);
                    return 0;
                }
                if (line[i] == '"') {
                    if (i + 1 < length && line[i + 1] == '"') {
                        i++;
                        continue;
                    }
                    i++;
                    break;
                }
            }
            if (i < length && !is_separator(r, line[i])) {
                say(reason, "text after a closing quote in field %zu", count + 1);
                return 0;
            }
        } else {
            i = skip_plain_words(line, i, length, r->separator);
            while (i < length && byte_class[(unsigned char)line[i]] == BYTE_PLAIN)
                i++;
            if (i < length && byte_class[(unsigned char)line[i]] == BYTE_BAD) {
                say(reason, "binary data (byte 0x%02x at column %zu)", (unsigned char)line[i],
                    i + 1);
                return 0;
            }
        }
        if (count < max) {
            fields[count].start = start;
            fields[count].length = i - start;
        }
        count++;
        if (i >= length || count > max)
            return count;
        i++; /* the separator */
        if (r->separator == ' ')
            while (i < length && is_separator(r, line[i]))
                i++;
    }
}

/* The separator of a file from its first line that is not a comment: a
 * semicolon (its numbers may have decimal commas, which are then refused
 * by name), else a tab, else a comma, else runs of blanks. */
static char detect_separator(const char *line, size_t length)
{
    size_t i, semicolons = 0, tabs = 0, commas = 0;
    int quoted = 0;
    for (i = 0; i < length; i++) {
        if (line[i] == '"')
            quoted = !quoted;
        else if (!quoted) {
            semicolons += line[i] == ';';
            tabs += line[i] == '\t';
            commas += line[i] == ',';
        }
    }
    return semicolons ? ';' : tabs ? '\t' : commas ? ',' : ' ';
}

static void trim(const char **s, size_t *n)
{
    while (*n > 0 && (**s == ' ' || **s == '\t')) {
        (*s)++;
        (*n)--;
    }
    while (*n > 0 && ((*s)[*n - 1] == ' ' || (*s)[*n - 1] == '\t'))
        (*n)--;
    if (*n >= 2 && (*s)[0] == '"' && (*s)[*n - 1] == '"') {
        (*s)++;
        *n -= 2;
    }
}

static int check_bytes(const char *line, size_t length, char *reason)
{
    size_t i;
    for (i = 0; i < length; i++) {
        unsigned char c = (unsigned char)line[i];
        if (bad_byte(c)) {
            say(reason, "binary data (byte 0x%02x at column %zu)", c, i + 1);
            return -1;
        }
    }
    return 0;
}

static int all_numbers(const char *line, const sample_field *f, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        double v;
        const char *s = line + f[i].start;
        size_t len = f[i].length;
        trim(&s, &len);
        if (num_parse(s, len, &v) != NUM_OK)
            return 0;
    }
    return 1;
}

typedef struct column_name {
    const char *text;
    size_t length, index;
} column_name;

static int compare_names(const void *a, const void *b)
{
    const column_name *x = a, *y = b;
    size_t common = x->length < y->length ? x->length : y->length;
    int c = memcmp(x->text, y->text, common);
    if (c != 0)
        return c;
    if (x->length != y->length)
        return x->length < y->length ? -1 : 1;
    return x->index < y->index ? -1 : x->index > y->index;
}

/* A name given twice, found by sorting (a header of a hundred thousand
 * columns must not take minutes), reported as the earliest column that
 * repeats an earlier one, as a scan in order would. -1 with the message set,
 * or 0. */
static int find_duplicate(sample_reader *r, const char *line, const sample_field *fields, size_t n)
{
    column_name *names = malloc(n * sizeof *names), *best = NULL;
    size_t i, run, best_first = 0;
    int found;
    if (names == NULL) {
        fail(r, "out of memory");
        return -1;
    }
    for (i = 0; i < n; i++) {
        names[i].text = line + fields[i].start;
        names[i].length = fields[i].length;
        trim(&names[i].text, &names[i].length);
        names[i].index = i;
    }
    qsort(names, n, sizeof *names, compare_names);
    for (i = 1, run = 0; i < n; i++) {
        if (names[i].length != names[run].length ||
            memcmp(names[i].text, names[run].text, names[i].length) != 0) {
            run = i;
            continue;
        }
        /* the second of a run: the first column repeating an earlier one */
        if (i == run + 1 && (best == NULL || names[i].index < best->index)) {
            best = &names[i];
            best_first = names[run].index;
        }
    }
    if (best != NULL)
        fail(r, "duplicate column '%.*s' (columns %zu and %zu)", (int)best->length, best->text,
             best_first + 1, best->index + 1);
    found = best != NULL;
    free(names);
    return found ? -1 : 0;
}

/* A header name as a key: lower case, without blanks, '_', '-' or '.'. */
static size_t name_key(const char *name, size_t length, char *key, size_t size)
{
    size_t i, n = 0;
    for (i = 0; i < length; i++) {
        char c = name[i];
        if (c == ' ' || c == '\t' || c == '_' || c == '-' || c == '.')
            continue;
        if (n + 1 >= size)
            return 0;
        key[n++] = c >= 'A' && c <= 'Z' ? (char)(c - 'A' + 'a') : c;
    }
    key[n] = '\0';
    return n;
}

/* The units a column's name may carry, as keys, with nT per unit for the
 * field and seconds per unit for the time. */
static const struct {
    const char *key, *shown;
    double nT, s;
} name_units[] = {{"nt", "nT", 1.0, 0.0},
                  {"ut", "uT", 1e3, 0.0},
                  {"\xc2\xb5t", "uT", 1e3, 0.0},
                  {"\xce\xbct", "uT", 1e3, 0.0},
                  {"mg", "mG", 100.0, 0.0},
                  {"g", "G", 1e5, 0.0},
                  {"gauss", "G", 1e5, 0.0},
                  {"t", "T", 1e9, 0.0},
                  {"s", "s", 0.0, 1.0},
                  {"ms", "ms", 0.0, 1e-3},
                  {"us", "us", 0.0, 1e-6},
                  {"\xc2\xb5s", "us", 0.0, 1e-6},
                  {"\xce\xbcs", "us", 0.0, 1e-6},
                  {"ns", "ns", 0.0, 1e-9},
                  {"c", "degC", 0.0, 0.0},
                  {"\xc2\xb0"
                   "c",
                   "degC", 0.0, 0.0},
                  {"degc", "degC", 0.0, 0.0},
                  {"k", "K", 0.0, 0.0},
                  {"\xc2\xb0"
                   "f",
                   "degF", 0.0, 0.0},
                  {"deg", "deg", 0.0, 0.0},
                  {"\xc2\xb0", "deg", 0.0, 0.0},
                  {"rad", "rad", 0.0, 0.0}};

static int unit_of(const char *key, size_t length)
{
    size_t u;
    for (u = 0; u < sizeof name_units / sizeof name_units[0]; u++)
        if (strlen(name_units[u].key) == length && memcmp(name_units[u].key, key, length) == 0)
            return (int)u;
    return -1;
}

/* name as a key (header_key.key) and the unit it carries: in parentheses or
 * brackets at its end ("x (uT)", "Bx [nT]", "Time (s)") or after a last '_'
 * ("mag_x_uT"; field units only, so that "temp_c" stays a name). unit is
 * -1 for none; 0 when the name is too long to be one of ours. */
static size_t header_key(const char *name, size_t length, char *key, size_t size, int *unit)
{
    char tail[16];
    size_t n;
    *unit = -1;
    if (length > 2 && (name[length - 1] == ')' || name[length - 1] == ']')) {
        char open = name[length - 1] == ')' ? '(' : '[';
        size_t at = length - 1;
        while (at > 0 && name[at - 1] != open)
            at--;
        if (at > 0 && (n = name_key(name + at, length - 1 - at, tail, sizeof tail)) > 0 &&
            (*unit = unit_of(tail, n)) >= 0)
            length = at - 1;
    } else {
        size_t at = length;
        while (at > 0 && name[at - 1] != '_')
            at--;
        if (at > 1 && (n = name_key(name + at, length - at, tail, sizeof tail)) > 0 &&
            (*unit = unit_of(tail, n)) >= 0 && name_units[*unit].nT > 0.0)
            length = at - 1;
        else
            *unit = -1;
    }
    return name_key(name, length, key, size);
}

static int same_key(const char *key, size_t length, const char *name)
{
    char other[32];
    size_t n = name_key(name, strlen(name), other, sizeof other);
    return n == length && memcmp(key, other, n) == 0;
}

/* --columns against a header that names bx, by or bz in another column:
 * the letters are taken (they were asked for), and the difference is said. */
static void note_columns_conflict(sample_reader *r, const char *line, const sample_field *fields,
                                  size_t n, const char *given)
{
    static const char axis_letters[] = "xyz";
    size_t i, a;
    int k;
    for (k = COL_BX; k <= COL_BZ && r->columns_conflict[0] == '\0'; k++) {
        const char *at = strchr(given, axis_letters[k]);
        for (i = 0; i < n && r->columns_conflict[0] == '\0'; i++) {
            const char *name = line + fields[i].start;
            size_t len = fields[i].length, key_len;
            char key[64];
            int unit;
            trim(&name, &len);
            key_len = header_key(name, len, key, sizeof key, &unit);
            for (a = 0; key_len > 0 && column_names[k][a] != NULL; a++)
                if (same_key(key, key_len, column_names[k][a]) &&
                    (at == NULL || (size_t)(at - given) != i)) {
                    snprintf(r->columns_conflict, sizeof r->columns_conflict,
                             "--columns %s reads %s from column %d, though the header names "
                             "column %zu '%.*s'",
                             given, known_name(k), at == NULL ? 0 : (int)(at - given) + 1, i + 1,
                             (int)(len > 40 ? 40 : len), name);
                    break;
                }
        }
    }
}

/* A unit a name carried, for its column k: the field's (one for bx, by, bz
 * and ref), the time's, a temperature's (degC only). -1 with the message
 * set when they disagree or do not fit the column. */
static int take_name_unit(sample_reader *r, int k, int unit, const char *name, size_t len)
{
    if (unit < 0)
        return 0;
    if (k == COL_T && name_units[unit].s > 0.0) {
        r->t_scale = name_units[unit].s;
        return 0;
    }
    if (k == COL_TEMP && strcmp(name_units[unit].shown, "degC") == 0)
        return 0;
    if (k >= COL_ROLL && k <= COL_YAW && strcmp(name_units[unit].shown, "deg") == 0)
        return 0;
    if (field_column(k) && name_units[unit].nT > 0.0) {
        if (r->name_unit >= 0 && name_units[r->name_unit].nT != name_units[unit].nT) {
            fail(r,
                 "column '%.*s' is in another unit than the other field columns; give them "
                 "one unit",
                 (int)len, name);
            return -1;
        }
        r->name_unit = unit;
        return 0;
    }
    fail(r, "column '%.*s': that unit does not fit a %s column", (int)len, name,
         k == COL_T                      ? "time"
         : k == COL_TEMP                 ? "temperature (degC)"
         : k >= COL_ROLL && k <= COL_YAW ? "angle (degrees)"
         : k >= COL_QW && k <= COL_QZ    ? "quaternion (no unit)"
         : k == COL_OVER                 ? "flag (no unit)"
                                         : "field");
    return -1;
}

/* Layouts whose names do not say everything: Sensor Logger (Android, iOS)
 * writes seconds_elapsed beside an epoch "time" in ns, in uT; PX4's
 * ulog2csv writes sensor_mag with a timestamp in us and gauss. */
static void known_layout(sample_reader *r, const char *line, const sample_field *fields, size_t n)
{
    char key[32];
    size_t i, elapsed = n, device_id = n;
    int unit;
    for (i = 0; i < n; i++) {
        const char *name = line + fields[i].start;
        size_t len = fields[i].length;
        trim(&name, &len);
        header_key(name, len, key, sizeof key, &unit);
        if (strcmp(key, "secondselapsed") == 0)
            elapsed = i;
        if (strcmp(key, "deviceid") == 0)
            device_id = i;
    }
    if (elapsed < n && r->column[COL_BX] >= 0) {
        r->column[COL_T] = (int)elapsed;
        r->t_scale = 1.0;
        if (r->name_unit < 0) {
            r->name_unit = unit_of("ut", 2);
            r->unit_from_layout = 1;
        }
        r->layout_name = "Sensor Logger";
    } else if (device_id < n && r->column[COL_T] >= 0 && r->column[COL_BX] >= 0 &&
               r->t_scale == 1.0) {
        r->t_scale = 1e-6;
        if (r->name_unit < 0) {
            r->name_unit = unit_of("gauss", 5);
            r->unit_from_layout = 1;
        }
        r->layout_name = "PX4 sensor_mag";
    }
}

/* IAGA-2002 (the observatories' exchange format): twelve or more header
 * records, each ending in '|' in column 70, the first " Format  IAGA-2002",
 * then "DATE TIME DOY IAGX IAGY IAGZ IAGF |", then rows. 1 when line is
 * one of its header records (a comment to fluxcal). */
static int iaga_header_record(sample_reader *r, const char *line, size_t length)
{
    while (length > 0 && (line[length - 1] == ' ' || line[length - 1] == '\t'))
        length--;
    if (!r->iaga) {
        static const char format[] = " Format";
        size_t i;
        if (length < sizeof format || memcmp(line, format, sizeof format - 1) != 0)
            return 0;
        for (i = 0; i + 9 <= length; i++)
            if (memcmp(line + i, "IAGA-2002", 9) == 0)
                return r->iaga = 1;
        return 0;
    }
    return length > 0 && line[length - 1] == '|' && !(length >= 4 && memcmp(line, "DATE", 4) == 0);
}

/* The data header's DATE, TIME and the three components (the station's
 * code and X, Y, Z or H, D, Z); F is carried along, not read (it may be
 * computed from the others rather than measured). -1 with the message set. */
static int iaga_columns(sample_reader *r, const char *line, const sample_field *fields, size_t n)
{
    static const char xyz[] = "XYZ", hdz[] = "HDZ";
    size_t i;
    int k, hdz_seen = 0, xyz_seen = 0;
    for (i = 0; i < n; i++) {
        const char *name = line + fields[i].start;
        size_t len = fields[i].length;
        trim(&name, &len);
        if (len == 4 && memcmp(name, "DATE", 4) == 0)
            r->column[COL_T] = (int)i;
        else if (len == 4 && memcmp(name, "TIME", 4) == 0)
            r->iaga_time = (int)i;
        else if (len == 4 && i >= 3)
            for (k = 0; k < 3; k++) {
                if (name[3] == xyz[k]) {
                    r->column[COL_BX + k] = (int)i;
                    xyz_seen |= 1 << k;
                }
                if (name[3] == hdz[k] && k < 2) {
                    r->column[COL_BX + k] = (int)i;
                    hdz_seen |= 1 << k;
                }
            }
    }
    r->iaga_hdz = hdz_seen == 3;
    if (r->column[COL_T] < 0 || r->iaga_time < 0 || r->column[COL_BX] < 0 ||
        r->column[COL_BY] < 0 || r->column[COL_BZ] < 0 || (hdz_seen && xyz_seen & 3)) {
        fail(r, "an IAGA-2002 data header fluxcal cannot read: it needs DATE, TIME and the "
                "components X, Y, Z or H, D, Z");
        return -1;
    }
    r->aliased = 1;
    r->layout_name = r->iaga_hdz ? "IAGA-2002 (H, D, Z: bx = H cos D, by = H sin D, D in "
                                   "minutes of arc)"
                                 : "IAGA-2002 (X, Y, Z)";
    return 0;
}

void sample_hd_to_xy(double *first, double *second)
{
    double h = *first, d = *second * (3.14159265358979323846 / (180.0 * 60.0));
    *first = h * cos(d);
    *second = h * sin(d);
}

void sample_xy_to_hd(double *first, double *second)
{
    double x = *first, y = *second;
    *first = sqrt(x * x + y * y);
    *second = atan2(y, x) * (180.0 * 60.0 / 3.14159265358979323846);
}

/* The known columns by the header's names (their keys), with the units the
 * names carry. -1 with the message set. */
static int name_columns(sample_reader *r, const char *line, const sample_field *fields, size_t n)
{
    size_t i, a;
    int k;
    if (r->iaga)
        return iaga_columns(r, line, fields, n);
    for (i = 0; i < n; i++) {
        const char *name = line + fields[i].start;
        size_t len = fields[i].length, key_len;
        char key[64];
        int unit;
        trim(&name, &len);
        key_len = header_key(name, len, key, sizeof key, &unit);
        if (key_len == 0)
            continue;
        for (k = 0; k < COL_KNOWN; k++)
            for (a = 0; column_names[k][a] != NULL; a++)
                if (same_key(key, key_len, column_names[k][a])) {
                    if (r->column[k] >= 0 && r->column[k] != (int)i) {
                        fail(r, "columns %d and %zu both name %s (rename one, or give --columns)",
                             r->column[k] + 1, i + 1, known_name(k));
                        return -1;
                    }
                    r->column[k] = (int)i;
                    r->aliased |= a > 0 || unit >= 0 || len != strlen(known_name(k)) ||
                                  memcmp(name, known_name(k), len) != 0;
                    if (take_name_unit(r, k, unit, name, len) < 0)
                        return -1;
                    break;
                }
    }
    known_layout(r, line, fields, n);
    if (r->name_unit >= 0) {
        double per_unit = name_units[r->name_unit].nT;
        if (r->format.unit_given && r->format.unit_nT != per_unit) {
            fail(r,
                 "the header's names give the field in %s, but the unit given is %g nT per "
                 "unit: leave out --unit, or rename the columns",
                 name_units[r->name_unit].shown, r->format.unit_nT);
            return -1;
        }
        r->format.unit_nT = per_unit;
    }
    return 0;
}

/* The known columns' places: from the format's letters when given, else
 * from the header's names (fields, n of them; NULL for a file without a
 * header, whose first row has n fields). -1 with the message set. */
static int assign_columns(sample_reader *r, const char *line, const sample_field *fields, size_t n)
{
    static const char letters[COL_KNOWN] = {'x', 'y', 'z', 't', 'r'};
    const char *given = r->format.columns;
    size_t i, k;
    for (k = 0; k < COL_KNOWN; k++)
        r->column[k] = -1;
    if (given == NULL && fields == NULL) {
        if (n != 3) {
            fail(r,
                 "no header, and %zu fields: say which is which with --columns (letters x "
                 "y z r t _, as x,y,z,t,ref or skip)",
                 n);
            return -1;
        }
        given = "xyz";
    }
    if (given != NULL && fields != NULL)
        note_columns_conflict(r, line, fields, n, given);
    if (given != NULL) {
        for (i = 0; given[i] != '\0'; i++)
            for (k = 0; k < COL_KNOWN; k++)
                if (given[i] == letters[k])
                    r->column[k] = (int)i;
        if (strlen(given) > n) {
            fail(r, "%zu fields, but the columns given name %zu", n, strlen(given));
            return -1;
        }
        return 0;
    }
    if (name_columns(r, line, fields, n) < 0)
        return -1;
    if (r->format.attitude_log) {
        if (r->column[COL_T] < 0 || sample_reader_attitude(r) == 0) {
            fail(r,
                 "missing column '%s' (an attitude log needs t, in seconds, and qw, qx, qy, qz "
                 "or roll, pitch, yaw in degrees)",
                 r->column[COL_T] < 0 ? "t" : "qw");
            return -1;
        }
        return 0;
    }
    if (r->format.reference_log) {
        if (r->column[COL_T] < 0 || r->column[COL_REF] < 0) {
            fail(r, "missing column '%s' (a reference log needs t, in seconds, and ref, |B| in nT)",
                 r->column[COL_T] < 0 ? "t" : "ref");
            return -1;
        }
        return 0;
    }
    for (k = COL_BX; k <= COL_BZ; k++)
        if (r->column[k] < 0) {
            fail(r,
                 "missing column '%s' (a sample file needs bx, by and bz; %s, %s or %s is "
                 "read as %s, or say which column is which with --columns)",
                 known_name(k), column_names[k][1], column_names[k][2], column_names[k][3],
                 known_name(k));
            return -1;
        }
    return 0;
}

static int parse_header(sample_reader *r, const char *line, size_t length)
{
    sample_field probe[64];
    size_t n = 0, i, cap = 64;
    sample_field *fields = probe;
    char reason[SAMPLE_REASON_MAX];
    if (r->iaga) { /* the data header ends in its record's '|' */
        while (length > 0 && (line[length - 1] == ' ' || line[length - 1] == '|'))
            length--;
    }
    for (;;) {
        n = split(r, line, length, fields, cap, reason);
        if (n == 0) {
            fail(r, "%s", reason);
            goto fail; /* the grown array too, past 64 columns */
        }
        if (n <= cap)
            break;
        cap = n * 2;
        if (fields != probe)
            free(fields);
        fields = malloc(cap * sizeof *fields);
        if (fields == NULL) {
            fail(r, "out of memory");
            return -1;
        }
    }
    if (all_numbers(line, fields, n)) {
        if (r->format.attitude_log)
            fail(r, "no header: name the columns first (t,qw,qx,qy,qz or t,roll,pitch,yaw)");
        else if (r->format.reference_log)
            fail(r,
                 "no header, and %zu fields: a log without one has two, t and ref; name the "
                 "columns first (t,ref)",
                 n);
        else
            fail(r,
                 "no header, and %zu fields: say which is which with --columns (letters x y "
                 "z r t _), or name the columns first (bx,by,bz)",
                 n);
        goto fail;
    }
    r->fields = malloc((n + 1) * sizeof *r->fields);
    if (r->fields == NULL) {
        fail(r, "out of memory");
        goto fail;
    }
    for (i = 0; i < n; i++) {
        const char *name = line + fields[i].start;
        size_t len = fields[i].length;
        trim(&name, &len);
        if (len == 0) {
            fail(r, "column %zu of the header has no name", i + 1);
            goto fail;
        }
    }
    if (find_duplicate(r, line, fields, n) != 0)
        goto fail;
    if (assign_columns(r, line, fields, n) < 0)
        goto fail;
    r->columns = n;
    if (fields != probe)
        free(fields);
    return 0;
fail:
    if (fields != probe)
        free(fields);
    free(r->fields);
    r->fields = NULL;
    return -1;
}

/* A number written with a decimal comma ("1,5"), as a ';' file may hold. */
static num_status parse_decimal_comma(const char *s, size_t len, double *v)
{
    char copy[64];
    size_t i;
    if (len >= sizeof copy)
        return NUM_SYNTAX;
    for (i = 0; i < len; i++)
        copy[i] = s[i] == ',' ? '.' : s[i];
    return num_parse(copy, len, v);
}

static int parse_row(const sample_reader *r, sample_field *fields, const char *line, size_t length,
                     double value[COL_KNOWN], unsigned *flags, char *reason)
{
    size_t n = split(r, line, length, fields, r->columns, reason), k;
    if (n == 0)
        return -1;
    if (n != r->columns) {
        if (n > r->columns)
            say(reason, "more fields than the header's %zu (a decimal comma or a stray separator?)",
                r->columns);
        else
            say(reason, "%zu fields where the header has %zu", n, r->columns);
        return -1;
    }
    for (k = 0; k < COL_KNOWN; k++) {
        const char *s;
        size_t len;
        num_status st;
        double v;
        if (r->column[k] < 0) {
            value[k] = NAN;
            continue;
        }
        s = line + fields[r->column[k]].start;
        len = fields[r->column[k]].length;
        trim(&s, &len);
        st = num_parse(s, len, &v);
        if (st == NUM_DECIMAL_COMMA && r->separator == ';' &&
            (st = parse_decimal_comma(s, len, &v)) == NUM_OK)
            *flags |= SAMPLE_DECIMAL_COMMA;
        if (k == COL_T && st == NUM_OK)
            v *= r->t_scale;
        else if (k == COL_T && st == NUM_SYNTAX) {
            int zoned;
            char joined[64];
            if (r->iaga_time >= 0) { /* DATE and TIME, UT */
                const char *time_text = line + fields[r->iaga_time].start;
                size_t time_len = fields[r->iaga_time].length;
                trim(&time_text, &time_len);
                if (len + time_len + 2 <= sizeof joined) {
                    memcpy(joined, s, len);
                    joined[len] = 'T';
                    memcpy(joined + len + 1, time_text, time_len);
                    joined[len + 1 + time_len] = 'Z';
                    s = joined;
                    len += time_len + 2;
                }
            }
            if (num_parse_time(s, len, &v, &zoned) == 0) {
                st = NUM_OK;
                *flags |= SAMPLE_TIME_ISO | (zoned ? 0u : SAMPLE_TIME_NO_ZONE);
            }
        }
        if (st == NUM_EMPTY) {
            say(reason, "column '%s' is empty", known_name(k));
            return -1;
        }
        if (st != NUM_OK) {
            say(reason, "column '%s': '%.*s' is %s", known_name(k), (int)(len > 40 ? 40 : len), s,
                num_status_reason(st));
            return -1;
        }
        if (field_column(k))
            v *= r->format.unit_nT;
        if (!sample_value_ok(k, v)) {
            const char *unit = r->format.unit_nT == 1.0 ? " nT" : "";
            if (k == COL_REF)
                say(reason, "column 'ref': %.*s%s is not a field magnitude (0 < ref <= 1e9 nT)",
                    (int)len, s, unit);
            else if (k == COL_TEMP)
                say(reason,
                    "column 'temp': %.*s is not a temperature in degC (above -273.15, below "
                    "1000)",
                    (int)len, s);
            else if (k == COL_OVER)
                say(reason, "column 'over_range': %.*s is not 0 or 1", (int)len, s);
            else if (k >= COL_QW && k <= COL_QZ)
                say(reason, "column '%s': %.*s is not a unit quaternion's component (-1 to 1)",
                    known_name(k), (int)len, s);
            else if (k >= COL_ROLL && k <= COL_YAW)
                say(reason,
                    "column '%s': %.*s degrees is out of range (roll -180 to 180, pitch "
                    "-90 to 90, yaw -360 to 360)",
                    known_name(k), (int)len, s);
            else
                say(reason, "column '%s': %.*s%s is out of range (|value| > 1e9 nT)", known_name(k),
                    (int)len, s, unit);
            return -1;
        }
        value[k] = v;
        if (r->iaga && k <= COL_BZ && fabs(v) >= 88888.0) {
            *flags |= SAMPLE_MISSING; /* 99999: missing, 88888: not recorded */
            return 1;
        }
    }
    if (r->iaga_hdz)
        sample_hd_to_xy(&value[COL_BX], &value[COL_BY]);
    if (columns_present(r, COL_QW, 4) == 4) {
        double norm = sqrt(value[COL_QW] * value[COL_QW] + value[COL_QX] * value[COL_QX] +
                           value[COL_QY] * value[COL_QY] + value[COL_QZ] * value[COL_QZ]);
        if (!(fabs(norm - 1.0) <= 1e-6)) {
            say(reason, "the attitude quaternion qw, qx, qy, qz has the length %.9g, not 1", norm);
            return -1;
        }
    }
    return 0;
}

static int is_blank_line(const char *s, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (s[i] != ' ' && s[i] != '\t')
            return 0;
    return 1;
}

sample_kind sample_parse_line(const sample_reader *r, sample_field *fields, const char *line,
                              size_t length, int unterminated, sample_item *item, char *reason)
{
    item->text = line;
    item->length = length;
    item->fields = fields;
    if (length > 0 && line[0] == '#')
        return item->kind = check_bytes(line, length, reason) < 0 ? SAMPLE_ERROR : SAMPLE_COMMENT;
    if (is_blank_line(line, length))
        return item->kind = SAMPLE_BLANK;
    if (unterminated) {
        /* a writer stopped in the middle of it, as likely as not */
        if (!r->format.strict_end)
            return item->kind = SAMPLE_CUT;
        say(reason, "the last line has no line end (was the file cut off?); end it with a "
                    "newline to use it, or leave out --strict to read the file without it");
        return item->kind = SAMPLE_ERROR;
    }
    item->flags = 0;
    switch (parse_row(r, fields, line, length, item->value, &item->flags, reason)) {
    case -1:
        return item->kind = SAMPLE_ERROR;
    case 1:
        return item->kind = SAMPLE_BLANK;
    default:
        break;
    }
    return item->kind = SAMPLE_ROW;
}

/* A first line of numbers is data, as if --no-header had been given, when
 * its layout is plain: --columns says it, or a log's two fields are t,ref,
 * or a file's three are x,y,z and four are t,x,y,z (x,y,z,ref when the
 * fourth is the modulus of the three, within 5 %). 1 when taken so. */
static int take_headerless(sample_reader *r, const char *line, size_t length)
{
    sample_field f[5];
    char reason[SAMPLE_REASON_MAX];
    const char *letters = NULL;
    double v[4];
    size_t n = split(r, line, length, f, 4, reason), i;
    if (r->format.columns != NULL) {
        sample_field probe[SAMPLE_MAX_COLUMN_LETTERS];
        n = split(r, line, length, probe, SAMPLE_MAX_COLUMN_LETTERS, reason);
        if (n == 0 || n > SAMPLE_MAX_COLUMN_LETTERS || !all_numbers(line, probe, n))
            return 0;
        r->format.no_header = r->auto_header = 1;
        return 1;
    }
    if (n == 0 || n > 4 || !all_numbers(line, f, n))
        return 0;
    for (i = 0; i < n; i++) {
        const char *s = line + f[i].start;
        size_t len = f[i].length;
        trim(&s, &len);
        num_parse(s, len, &v[i]);
    }
    if (r->format.attitude_log)
        letters = NULL;
    else if (r->format.reference_log)
        letters = n == 2 ? "tr" : NULL;
    else if (n == 3)
        letters = "xyz";
    else if (n == 4)
        letters =
            v[3] > 0.0 && fabs(v[3] - sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])) <= 0.05 * v[3]
                ? "xyzr"
                : "txyz";
    if (letters == NULL)
        return 0;
    memcpy(r->columns_letters, letters, strlen(letters) + 1);
    r->format.columns = r->columns_letters;
    r->format.no_header = r->auto_header = 1;
    return 1;
}

/* The header, or in a file without one the layout its first row gives. 0,
 * or -1 with the message set. */
static int read_layout(sample_reader *r, const char *line, size_t length, sample_kind *kind)
{
    set_separator(r, detect_separator(line, length));
    if (r->format.no_header || take_headerless(r, line, length)) {
        /* the first row says how many fields a row has */
        sample_field probe[SAMPLE_MAX_COLUMN_LETTERS];
        char reason[SAMPLE_REASON_MAX];
        size_t n = split(r, line, length, probe, SAMPLE_MAX_COLUMN_LETTERS, reason);
        if (n == 0) {
            fail(r, "%s", reason);
            return -1;
        }
        if (n > SAMPLE_MAX_COLUMN_LETTERS) {
            fail(r, "more than %d fields in a file without a header", SAMPLE_MAX_COLUMN_LETTERS);
            return -1;
        }
        r->fields = malloc((n + 1) * sizeof *r->fields);
        if (r->fields == NULL) {
            fail(r, "out of memory");
            return -1;
        }
        if (assign_columns(r, line, NULL, n) < 0)
            return -1;
        r->columns = n;
        *kind = SAMPLE_ROW;
    } else {
        if (parse_header(r, line, length) < 0)
            return -1;
        *kind = SAMPLE_HEADER;
    }
    r->header_seen = 1;
    return 0;
}

sample_kind sample_reader_end(sample_reader *r)
{
    if (!r->header_seen) {
        if (r->line == 0)
            fail(r, "empty file");
        else
            fail(r, "no header line (a sample file names its columns: bx,by,bz)");
        return SAMPLE_ERROR;
    }
    if (r->rows == 0) {
        if (r->cut_line > 0)
            fail(r,
                 "no samples: the only row, line %lu, has no line end (was the file cut "
                 "off?); end it with a newline to use it",
                 r->cut_line);
        else
            fail(r, "no samples (only a header)");
        return SAMPLE_ERROR;
    }
    return SAMPLE_END;
}

sample_kind sample_reader_next(sample_reader *r, sample_item *item)
{
    char *line = NULL, reason[SAMPLE_REASON_MAX];
    size_t length = 0;
    int got = next_line(r, &line, &length);
    sample_kind kind;
    item->text = line;
    item->length = length;
    item->fields = r->fields;
    if (got < 0)
        return item->kind = SAMPLE_ERROR;
    if (got == 0)
        return item->kind = sample_reader_end(r);
    if (!r->header_seen && iaga_header_record(r, line, length)) {
        item->flags = 0;
        if (check_bytes(line, length, reason) < 0) {
            fail(r, "%s", reason);
            return item->kind = SAMPLE_ERROR;
        }
        return item->kind = SAMPLE_COMMENT;
    }
    if (!r->header_seen && !(length > 0 && line[0] == '#') && !is_blank_line(line, length)) {
        if (read_layout(r, line, length, &kind) < 0)
            return item->kind = SAMPLE_ERROR;
        if (kind == SAMPLE_HEADER) {
            item->fields = r->fields;
            return item->kind = SAMPLE_HEADER;
        }
    }
    kind = sample_parse_line(r, r->fields, line, length, r->lines.unterminated, item, reason);
    if (kind == SAMPLE_ERROR)
        fail(r, "%s", reason);
    else if (kind == SAMPLE_CUT)
        sample_note_cut(r->line, line, length, &r->cut_line, r->cut_text);
    else if (kind == SAMPLE_ROW)
        r->rows++;
    return kind;
}

void sample_note_cut(unsigned long line, const char *text, size_t length, unsigned long *cut_line,
                     char cut_text[48])
{
    size_t n = length < 40 ? length : 40, i;
    *cut_line = line;
    for (i = 0; i < n; i++) /* checked for binary data only if it had been read */
        cut_text[i] = (unsigned char)text[i] < 0x20 || text[i] == 0x7f ? '?' : text[i];
    memcpy(cut_text + n, length > n ? "..." : "", length > n ? 4 : 1);
}

void sample_say_missing(const char *name, size_t count, char *text, size_t size)
{
    if (size == 0)
        return;
    text[0] = '\0';
    if (count > 0)
        snprintf(text, size, "%s: %zu %s with a missing value (99999 or 88888) %s left out", name,
                 count, count == 1 ? "row" : "rows", count == 1 ? "was" : "were");
}

void sample_say_cut(const char *name, unsigned long line, const char *beginning, char *text,
                    size_t size)
{
    if (size == 0)
        return;
    text[0] = '\0';
    if (line > 0)
        snprintf(text, size,
                 "%s:%lu: the last line has no line end (was the file cut off?); set aside, "
                 "not read: '%s' (--strict refuses such a file)",
                 name, line, beginning);
}

/* text += piece, as far as size allows (always NUL-terminated). */
static void append(char *text, size_t size, const char *piece)
{
    size_t used = strlen(text), n = strlen(piece);
    if (used + 1 >= size)
        return;
    if (n > size - used - 1)
        n = size - used - 1;
    memcpy(text + used, piece, n);
    text[used + n] = '\0';
}

/* A group of three columns the file has one or two of: 1 after saying so. */
static int partial_triple(const sample_reader *r, int first, const char *what, char *message,
                          size_t size)
{
    int present = columns_present(r, first, 3);
    if (present == 0 || present == 3)
        return 0;
    snprintf(message, size, "%s:%lu: %s needs all three of %s, %s and %s", r->name, r->line, what,
             known_name(first), known_name(first + 1), known_name(first + 2));
    return 1;
}

int sample_reader_attitude(const sample_reader *r)
{
    return columns_present(r, COL_QW, 4) == 4 ? 4 : columns_present(r, COL_ROLL, 3) == 3 ? 3 : 0;
}

const char *sample_reader_unit_name(const sample_reader *r)
{
    return r->name_unit >= 0 ? name_units[r->name_unit].shown : NULL;
}

void sample_reader_describe(const sample_reader *r, char *text, size_t size)
{
    char piece[64];
    int k, first = 1;
    if (size == 0)
        return;
    text[0] = '\0';
    if (r->iaga) {
        append(text, size, r->layout_name);
        append(text, size, "; t from DATE and TIME (UT); F carried along, not read");
        return;
    }
    if (r->separator == ';')
        append(text, size, "semicolon-separated; ");
    else if (r->separator == '\t')
        append(text, size, "tab-separated; ");
    else if (r->separator == ' ')
        append(text, size, "separated by blanks; ");
    if (r->layout_name != NULL) {
        append(text, size, r->layout_name);
        append(text, size, "'s layout; ");
    }
    if (r->auto_header)
        append(text, size, "no header (the first line is data); ");
    else if (r->format.no_header)
        append(text, size, "no header; ");
    if (r->format.columns != NULL) {
        append(text, size, "columns ");
        append(text, size, r->format.columns);
        append(text, size, "; ");
    } else if (r->aliased) {
        append(text, size, "columns");
        for (k = 0; k < COL_KNOWN; k++)
            if (r->column[k] >= 0) {
                snprintf(piece, sizeof piece, "%s %d as %s", first ? "" : ",", r->column[k] + 1,
                         known_name(k));
                append(text, size, piece);
                first = 0;
            }
        append(text, size, "; ");
    }
    if (r->name_unit >= 0) {
        snprintf(piece, sizeof piece, "the field in %s, as the %s says; ",
                 name_units[r->name_unit].shown, r->unit_from_layout ? "layout" : "header");
        append(text, size, piece);
    } else if (r->format.unit_nT != 1.0) {
        snprintf(piece, sizeof piece, "%g nT per unit; ", r->format.unit_nT);
        append(text, size, piece);
    }
    if (r->t_scale != 1.0) {
        snprintf(piece, sizeof piece, "t in units of %g s; ", r->t_scale);
        append(text, size, piece);
    }
    if (r->separator == ';')
        append(text, size, "a decimal comma is read as a point; ");
    if (r->columns_conflict[0] != '\0') {
        append(text, size, r->columns_conflict);
        append(text, size, "; ");
    }
    if (strlen(text) >= 2) /* the last "; " */
        text[strlen(text) - 2] = '\0';
}

const char *sample_field_text(const sample_item *item, size_t i, size_t *length)
{
    *length = item->fields[i].length;
    return item->text + item->fields[i].start;
}

static int add_meta(sample_set *set, const char *text, size_t length)
{
    const char *colon, *key = text + 1, *value;
    size_t key_len, value_len;
    char **keys, **values;
    colon = memchr(text, ':', length);
    if (colon == NULL)
        return 0;
    while (*key == ' ')
        key++;
    key_len = (size_t)(colon - key);
    value = colon + 1;
    value_len = length - (size_t)(value - text);
    while (value_len > 0 && *value == ' ') {
        value++;
        value_len--;
    }
    if (key_len == 0 || memchr(key, ' ', key_len) != NULL)
        return 0;
    keys = realloc(set->meta_key, (set->meta_count + 1) * sizeof *keys);
    if (keys == NULL)
        return -1;
    set->meta_key = keys;
    values = realloc(set->meta_value, (set->meta_count + 1) * sizeof *values);
    if (values == NULL)
        return -1;
    set->meta_value = values;
    keys[set->meta_count] = malloc(key_len + 1);
    values[set->meta_count] = malloc(value_len + 1);
    if (keys[set->meta_count] == NULL || values[set->meta_count] == NULL) {
        free(keys[set->meta_count]);
        free(values[set->meta_count]);
        return -1;
    }
    memcpy(keys[set->meta_count], key, key_len);
    keys[set->meta_count][key_len] = '\0';
    memcpy(values[set->meta_count], value, value_len);
    values[set->meta_count][value_len] = '\0';
    set->meta_count++;
    return 0;
}

/* One of the set's arrays to count doubles; it stays as it was on failure. */
static int grow_array(double **array, size_t count)
{
    double *grown = realloc(*array, count * sizeof(double));
    if (grown == NULL)
        return -1;
    *array = grown;
    return 0;
}

static int grow(sample_set *set)
{
    size_t capacity = set->capacity ? set->capacity * 2 : 4096;
    unsigned char *over;
    if (grow_array(&set->raw, 3 * capacity) < 0 || grow_array(&set->ref, capacity) < 0 ||
        grow_array(&set->t, capacity) < 0 || grow_array(&set->ref_vector, 3 * capacity) < 0 ||
        grow_array(&set->temp, capacity) < 0 || grow_array(&set->attitude, 4 * capacity) < 0 ||
        grow_array(&set->field_ned, 3 * capacity) < 0 ||
        grow_array(&set->accel, 3 * capacity) < 0 || grow_array(&set->raw2, 3 * capacity) < 0 ||
        grow_array(&set->gyro, 3 * capacity) < 0 || grow_array(&set->raw3, 3 * capacity) < 0)
        return -1;
    if ((over = realloc(set->over, capacity)) == NULL)
        return -1;
    set->over = over;
    set->capacity = capacity;
    return 0;
}

/* The rows of one chunk, as read (COL_KNOWN values each), until the set
 * takes them in file order. */
typedef struct set_slot {
    double *values;
    size_t count, capacity;
    unsigned long lines;          /* seen in this chunk */
    unsigned long first_row_line; /* of the chunk's first row, counted from 0 */
    unsigned flags;               /* its rows' sample_item.flags, together */
    size_t missing;               /* rows with a missing value (SAMPLE_MISSING) */
} set_slot;

typedef struct set_reading {
    sample_set *set;
    const sample_reader *reader;
    int time_ordered; /* a reference log: t strictly increasing */
} set_reading;

static void say_not_after(char *text, size_t size, double t, double before)
{
    snprintf(text, size,
             "t = %.15g is not after the row before's %.15g (a reference log is in time "
             "order, each time once)",
             t, before);
}

static int take_row(void *context, void *slot_memory, const sample_item *item, char *reason)
{
    const set_reading *reading = context;
    set_slot *slot = slot_memory;
    if (item->kind == SAMPLE_ROW) {
        if (slot->count == slot->capacity) {
            size_t capacity = slot->capacity ? 2 * slot->capacity : 1024;
            double *grown = realloc(slot->values, capacity * COL_KNOWN * sizeof(double));
            if (grown == NULL) {
                say(reason, "out of memory");
                return -1;
            }
            slot->values = grown;
            slot->capacity = capacity;
        }
        if (reading->time_ordered && slot->count > 0 &&
            !(item->value[COL_T] > slot->values[(slot->count - 1) * COL_KNOWN + COL_T])) {
            say_not_after(reason, SAMPLE_REASON_MAX, item->value[COL_T],
                          slot->values[(slot->count - 1) * COL_KNOWN + COL_T]);
            return -1;
        }
        if (slot->count == 0)
            slot->first_row_line = slot->lines;
        memcpy(slot->values + slot->count * COL_KNOWN, item->value, sizeof item->value);
        slot->count++;
        slot->flags |= item->flags;
    }
    slot->missing += (item->flags & SAMPLE_MISSING) != 0 && item->kind == SAMPLE_BLANK;
    slot->lines++;
    return 0;
}

static int add_row(sample_set *set, const double value[COL_KNOWN])
{
    if (set->count == set->capacity && grow(set) < 0)
        return -1;
    memcpy(set->raw + 3 * set->count, value, 3 * sizeof(double));
    set->ref[set->count] = value[COL_REF];
    set->t[set->count] = value[COL_T];
    memcpy(set->ref_vector + 3 * set->count, value + COL_REF_X, 3 * sizeof(double));
    set->temp[set->count] = value[COL_TEMP];
    set->over[set->count] = value[COL_OVER] == 1.0;
    if (set->has_attitude == 4)
        memcpy(set->attitude + 4 * set->count, value + COL_QW, 4 * sizeof(double));
    else
        memcpy(set->attitude + 4 * set->count, value + COL_ROLL, 3 * sizeof(double));
    memcpy(set->field_ned + 3 * set->count, value + COL_FIELD_N, 3 * sizeof(double));
    memcpy(set->accel + 3 * set->count, value + COL_AX, 3 * sizeof(double));
    memcpy(set->raw2 + 3 * set->count, value + COL_BX2, 3 * sizeof(double));
    memcpy(set->gyro + 3 * set->count, value + COL_GX, 3 * sizeof(double));
    memcpy(set->raw3 + 3 * set->count, value + COL_BX3, 3 * sizeof(double));
    set->count++;
    return 0;
}

static int take_chunk(void *context, void *slot_memory, unsigned long first_line, char *message)
{
    const set_reading *reading = context;
    set_slot *slot = slot_memory;
    sample_set *set = reading->set;
    size_t i;
    int status = 0;
    if (reading->time_ordered && slot->count > 0 && set->count > 0 &&
        !(slot->values[COL_T] > set->t[set->count - 1])) {
        int n = snprintf(message, SAMPLE_ROWS_MESSAGE_MAX, "%s:%lu: ", reading->reader->name,
                         first_line + slot->first_row_line);
        say_not_after(message + n, SAMPLE_ROWS_MESSAGE_MAX - (size_t)n, slot->values[COL_T],
                      set->t[set->count - 1]);
        status = -1;
    }
    for (i = 0; status == 0 && i < slot->count; i++)
        if (add_row(set, slot->values + i * COL_KNOWN) < 0) {
            snprintf(message, SAMPLE_ROWS_MESSAGE_MAX, "%s:%lu: out of memory",
                     reading->reader->name, first_line);
            status = -1;
        }
    set->flags |= slot->flags;
    set->missing += slot->missing;
    slot->flags = 0;
    slot->missing = 0;
    slot->count = 0;
    slot->lines = 0;
    return status;
}

int sample_set_read(sample_set *set, FILE *fp, const char *name, const sample_format *format,
                    const sample_rows_options *options, char *layout, size_t layout_size,
                    char *message, size_t size)
{
    sample_reader r;
    sample_item item;
    set_slot slots[2 * SAMPLE_ROWS_MAX_THREADS];
    set_reading reading;
    sample_rows_consumer consumer;
    size_t i, n_slots = sample_rows_slots(options != NULL ? options->threads : 1);
    int status = -1;
    memset(set, 0, sizeof *set);
    memset(slots, 0, sizeof slots);
    if (layout_size > 0)
        layout[0] = '\0';
    if (sample_reader_init_format(&r, fp, name, format) < 0) {
        snprintf(message, size, "%s", r.message);
        return -1;
    }
    /* up to the header (or a header-less file's first row), in order */
    while (!r.header_seen) {
        sample_kind kind = sample_reader_next(&r, &item);
        if (kind == SAMPLE_ERROR) {
            snprintf(message, size, "%s", r.message);
            goto done;
        }
        if (kind == SAMPLE_COMMENT && add_meta(set, item.text, item.length) < 0) {
            snprintf(message, size, "%s: out of memory", r.name);
            goto done;
        }
    }
    set->has_ref = r.column[COL_REF] >= 0;
    set->has_t = r.column[COL_T] >= 0;
    set->has_temp = r.column[COL_TEMP] >= 0;
    set->has_over = r.column[COL_OVER] >= 0;
    set->has_ref_vector = columns_present(&r, COL_REF_X, 3) == 3;
    set->has_attitude = sample_reader_attitude(&r);
    set->has_field_ned = columns_present(&r, COL_FIELD_N, 3) == 3;
    set->has_accel = columns_present(&r, COL_AX, 3) == 3;
    set->has_raw2 = columns_present(&r, COL_BX2, 3) == 3;
    set->has_gyro = columns_present(&r, COL_GX, 3) == 3;
    set->has_raw3 = columns_present(&r, COL_BX3, 3) == 3;
    if (partial_triple(&r, COL_BX2, "a second magnetometer", message, size) ||
        partial_triple(&r, COL_AX, "an accelerometer", message, size) ||
        partial_triple(&r, COL_GX, "a gyro", message, size) ||
        partial_triple(&r, COL_BX3, "a third magnetometer", message, size))
        goto done;
    if ((set->has_attitude != 4 && columns_present(&r, COL_QW, 4) > 0) ||
        (set->has_attitude != 3 && columns_present(&r, COL_ROLL, 3) > 0)) {
        snprintf(message, size,
                 "%s:%lu: an attitude needs all of qw, qx, qy, qz, or all of roll, pitch, yaw "
                 "(one of the two)",
                 r.name, r.line);
        goto done;
    }
    if (partial_triple(&r, COL_FIELD_N, "the field in NED", message, size) ||
        partial_triple(&r, COL_REF_X, "a vector reference", message, size))
        goto done;
    if (item.kind == SAMPLE_ROW)
        set->flags |= item.flags;
    if (item.kind == SAMPLE_ROW && add_row(set, item.value) < 0) {
        snprintf(message, size, "%s:%lu: out of memory", r.name, r.line);
        goto done;
    }
    reading.set = set;
    reading.reader = &r;
    reading.time_ordered = format != NULL && (format->reference_log || format->attitude_log);
    sample_rows_consumer_init(&consumer, &reading, take_row, take_chunk, slots, sizeof slots[0],
                              options);
    switch (sample_rows_run(&r, &consumer)) {
    case SAMPLE_ROWS_DONE:
        break;
    case SAMPLE_ROWS_STOPPED:
        snprintf(message, size, "%s: reading stopped: interrupted", r.name);
        goto done;
    case SAMPLE_ROWS_FAILED:
        snprintf(message, size, "%s", r.message);
        goto done;
    }
    if (layout_size > 0)
        sample_reader_describe(&r, layout, layout_size);
    set->unit_name = sample_reader_unit_name(&r);
    set->iaga = r.iaga;
    set->unit_nT = r.format.unit_nT;
    set->cut_line = r.cut_line;
    memcpy(set->cut_text, r.cut_text, sizeof set->cut_text);
    status = 0;
done:
    for (i = 0; i < n_slots; i++)
        free(slots[i].values);
    sample_reader_free(&r);
    if (status < 0)
        sample_set_free(set);
    return status;
}

void sample_set_free(sample_set *set)
{
    size_t i;
    for (i = 0; i < set->meta_count; i++) {
        free(set->meta_key[i]);
        free(set->meta_value[i]);
    }
    free(set->meta_key);
    free(set->meta_value);
    free(set->raw);
    free(set->ref);
    free(set->t);
    free(set->ref_vector);
    free(set->temp);
    free(set->over);
    free(set->attitude);
    free(set->field_ned);
    free(set->accel);
    free(set->raw2);
    free(set->gyro);
    free(set->raw3);
    memset(set, 0, sizeof *set);
}

const char *sample_set_acquired(const sample_set *set, char *text, size_t size)
{
    const char *acquired = sample_set_meta(set, "acquired");
    time_t first;
    struct tm utc;
    if (acquired != NULL || !(set->flags & SAMPLE_TIME_ISO) || !set->has_t || set->count == 0 ||
        !(set->t[0] > -6e10 && set->t[0] < 2.5e11))
        return acquired;
    first = (time_t)floor(set->t[0]);
    if (gmtime_r(&first, &utc) == NULL || strftime(text, size, "%Y-%m-%dT%H:%M:%SZ", &utc) == 0)
        return NULL;
    return text;
}

void sample_describe_flags(unsigned flags, char *text, size_t size)
{
    if (!(flags & SAMPLE_TIME_ISO) || size == 0)
        return;
    if (text[0] != '\0')
        append(text, size, "; ");
    append(text, size,
           flags & SAMPLE_TIME_NO_ZONE
               ? "t from ISO 8601 dates and times, without a zone: read as UTC"
               : "t from ISO 8601 dates and times");
}

const char *sample_set_meta(const sample_set *set, const char *key)
{
    size_t i;
    for (i = 0; i < set->meta_count; i++)
        if (strcmp(set->meta_key[i], key) == 0)
            return set->meta_value[i];
    return NULL;
}

int sample_value_ok(int column, double v)
{
    if ((column >= COL_BX && column <= COL_BZ) || (column >= COL_REF_X && column <= COL_REF_Z) ||
        (column >= COL_BX2 && column <= COL_BZ2) || (column >= COL_BX3 && column <= COL_BZ3) ||
        (column >= COL_FIELD_N && column <= COL_FIELD_D))
        return fabs(v) <= SAMPLE_LIMIT_NT;
    if (column >= COL_QW && column <= COL_QZ)
        return fabs(v) <= 1.0 + 1e-6;
    if (column == COL_ROLL)
        return fabs(v) <= 180.0;
    if (column == COL_PITCH)
        return fabs(v) <= 90.0;
    if (column == COL_YAW)
        return fabs(v) <= 360.0;
    if (column == COL_REF)
        return v > 0.0 && v <= SAMPLE_LIMIT_NT;
    if (column == COL_TEMP)
        return v > -273.15 && v < 1000.0;
    if (column == COL_OVER)
        return v == 0.0 || v == 1.0;
    /* beyond 100 rad/s (16 turns a second) a rate is in another unit */
    if (column >= COL_GX && column <= COL_GZ)
        return fabs(v) <= 100.0;
    return isfinite(v);
}
