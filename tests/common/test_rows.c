/* SPDX-License-Identifier: GPL-3.0-or-later */
/* common/rows.c, the rows of a sample file read on several threads in
 * chunks: every line, value and message the same as the one-line-at-a-time
 * reader gives, whatever the threads and wherever the chunks are cut; the
 * first bad line in the file is the one named; a consumer's own refusals
 * and a stop end the run as documented. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../support.h"

#include "rows.h"
#include "samples.h"

/* One line as a reader gave it. */
typedef struct record {
    sample_kind kind;
    char *text;
    size_t length;
    double value[COL_KNOWN];
} record;

typedef struct record_list {
    record *items;
    size_t count, capacity;
} record_list;

static void add_record(record_list *list, const sample_item *item)
{
    record *r;
    if (list->count == list->capacity) {
        list->capacity = list->capacity ? 2 * list->capacity : 64;
        list->items = realloc(list->items, list->capacity * sizeof *list->items);
        assert_non_null(list->items);
    }
    r = &list->items[list->count++];
    r->kind = item->kind;
    r->length = item->length;
    r->text = malloc(item->length + 1);
    assert_non_null(r->text);
    memcpy(r->text, item->text, item->length);
    r->text[item->length] = '\0';
    if (item->kind == SAMPLE_ROW)
        memcpy(r->value, item->value, sizeof r->value);
    else
        memset(r->value, 0, sizeof r->value);
}

static void append_list(record_list *to, record_list *from)
{
    size_t i;
    for (i = 0; i < from->count; i++) {
        if (to->count == to->capacity) {
            to->capacity = to->capacity ? 2 * to->capacity : 64;
            to->items = realloc(to->items, to->capacity * sizeof *to->items);
            assert_non_null(to->items);
        }
        to->items[to->count++] = from->items[i];
    }
    from->count = 0;
}

static void free_list(record_list *list)
{
    size_t i;
    for (i = 0; i < list->count; i++)
        free(list->items[i].text);
    free(list->items);
    memset(list, 0, sizeof *list);
}

/* What a whole read gave: its lines, and the message it ended with ("" at
 * a clean end). */
typedef struct reading {
    record_list lines;
    char message[800];
    unsigned long line, rows, cut_line;
    char cut_text[48];
} reading;

static void free_reading(reading *r)
{
    free_list(&r->lines);
}

static void read_in_order(const char *text, size_t length, const sample_format *format,
                          reading *out)
{
    FILE *fp = fmemopen((void *)text, length, "rb");
    sample_reader r;
    sample_item item;
    memset(out, 0, sizeof *out);
    assert_non_null(fp);
    assert_int_equal(sample_reader_init_format(&r, fp, "mem.csv", format), 0);
    for (;;) {
        sample_kind kind = sample_reader_next(&r, &item);
        if (kind == SAMPLE_ERROR) {
            snprintf(out->message, sizeof out->message, "%s", r.message);
            break;
        }
        if (kind == SAMPLE_END)
            break;
        add_record(&out->lines, &item);
    }
    out->line = r.line;
    out->rows = r.rows;
    out->cut_line = r.cut_line;
    memcpy(out->cut_text, r.cut_text, sizeof out->cut_text);
    sample_reader_free(&r);
    fclose(fp);
}

/* The rows consumer of these tests: each slot a list, handed on in order. */
typedef struct collector {
    record_list *all;
    unsigned long refuse_row;   /* 1-based row to refuse in line(), 0: none */
    unsigned long refuse_chunk; /* 1-based chunk to refuse in chunk_done, 0: none */
    unsigned long rows_seen;    /* by line(): only meaningful with one thread */
    unsigned long chunks_done;
    unsigned long last_first_line;
} collector;

static int collect_line(void *context, void *slot, const sample_item *item, char *reason)
{
    collector *c = context;
    if (item->kind == SAMPLE_ROW && c->refuse_row != 0 && ++c->rows_seen == c->refuse_row) {
        snprintf(reason, SAMPLE_REASON_MAX, "refused by the consumer");
        return -1;
    }
    add_record(slot, item);
    return 0;
}

static int collect_chunk(void *context, void *slot, unsigned long first_line, char *message)
{
    collector *c = context;
    record_list *list = slot;
    /* chunks come in order and each starts after the last */
    assert_true(first_line > c->last_first_line || c->chunks_done == 0);
    c->last_first_line = first_line;
    append_list(c->all, list);
    if (++c->chunks_done == c->refuse_chunk) {
        snprintf(message, SAMPLE_ROWS_MESSAGE_MAX, "chunk %lu refused", c->chunks_done);
        return -1;
    }
    return 0;
}

static sample_rows_status read_in_chunks(const char *text, size_t length,
                                         const sample_format *format, int threads,
                                         size_t chunk_size, collector *c, reading *out)
{
    FILE *fp = fmemopen((void *)text, length, "rb");
    sample_reader r;
    sample_item item;
    record_list slots[2 * SAMPLE_ROWS_MAX_THREADS];
    sample_rows_consumer consumer;
    sample_rows_options options;
    sample_rows_status status = SAMPLE_ROWS_DONE;
    size_t i;
    memset(out, 0, sizeof *out);
    memset(slots, 0, sizeof slots);
    c->all = &out->lines;
    assert_non_null(fp);
    assert_int_equal(sample_reader_init_format(&r, fp, "mem.csv", format), 0);
    while (!r.header_seen) {
        sample_kind kind = sample_reader_next(&r, &item);
        if (kind == SAMPLE_ERROR) {
            snprintf(out->message, sizeof out->message, "%s", r.message);
            status = SAMPLE_ROWS_FAILED;
            goto done;
        }
        add_record(&out->lines, &item);
    }
    options.threads = threads;
    options.chunk_size = chunk_size;
    options.stop = NULL;
    sample_rows_consumer_init(&consumer, c, collect_line, collect_chunk, slots, sizeof slots[0],
                              &options);
    status = sample_rows_run(&r, &consumer);
    if (status == SAMPLE_ROWS_FAILED)
        snprintf(out->message, sizeof out->message, "%s", r.message);
done:
    out->line = r.line;
    out->rows = r.rows;
    out->cut_line = r.cut_line;
    memcpy(out->cut_text, r.cut_text, sizeof out->cut_text);
    for (i = 0; i < sizeof slots / sizeof slots[0]; i++)
        free_list(&slots[i]);
    sample_reader_free(&r);
    fclose(fp);
    return status;
}

static void assert_same_reading(const reading *a, const reading *b)
{
    size_t i, shorter = a->lines.count < b->lines.count ? a->lines.count : b->lines.count;
    for (i = 0; i < shorter; i++) {
        const record *x = &a->lines.items[i], *y = &b->lines.items[i];
        if (x->kind != y->kind || x->length != y->length || strcmp(x->text, y->text) != 0 ||
            memcmp(x->value, y->value, sizeof x->value) != 0) {
            print_error("line record %zu differs: '%s' (%d) and '%s' (%d)\n", i, x->text,
                        (int)x->kind, y->text, (int)y->kind);
            fail();
        }
    }
    assert_int_equal(a->lines.count, b->lines.count);
    assert_string_equal(a->message, b->message);
    assert_int_equal(a->rows, b->rows);
    assert_int_equal(a->cut_line, b->cut_line);
    if (a->cut_line > 0)
        assert_string_equal(a->cut_text, b->cut_text);
    if (a->message[0] != '\0')
        assert_int_equal(a->line, b->line);
}

/* The rows in chunks read as the reader reads them in order, for one to
 * three threads and chunks from one byte to the default. */
static void assert_chunks_read_as_in_order(const char *text, size_t length,
                                           const sample_format *format)
{
    static const size_t chunk_sizes[] = {1, 7, 64, 1000, 0};
    reading expected, got;
    int threads;
    size_t k;
    read_in_order(text, length, format, &expected);
    for (threads = 1; threads <= 3; threads++)
        for (k = 0; k < sizeof chunk_sizes / sizeof chunk_sizes[0]; k++) {
            collector c;
            memset(&c, 0, sizeof c);
            read_in_chunks(text, length, format, threads, chunk_sizes[k], &c, &got);
            assert_same_reading(&expected, &got);
            free_reading(&got);
        }
    free_reading(&expected);
}

/* A file of n rows with comments and blank lines among them, CRLF line
 * ends, quoted and extra columns; bad (if not NULL) replaces row bad_row. */
static char *make_file(size_t n, size_t bad_row, const char *bad, size_t *length)
{
    size_t capacity = 200 + 80 * n + (bad != NULL ? strlen(bad) : 0), used = 0, i;
    char *text = malloc(capacity);
    assert_non_null(text);
    used += (size_t)snprintf(text + used, capacity - used,
                             "# made by test_rows\r\nt,bx,by,\"bz\",note\r\n");
    for (i = 1; i <= n; i++) {
        if (bad != NULL && i == bad_row)
            used += (size_t)snprintf(text + used, capacity - used, "%s\r\n", bad);
        else
            used += (size_t)snprintf(
                text + used, capacity - used, "%zu.5,%.17g,-%zu.25,%ge3,\"a, b\"\r\n", i,
                12345.678901234567 * (double)i, i % 977, (double)(i % 50) - 25.0);
        if (i % 97 == 0)
            used += (size_t)snprintf(text + used, capacity - used, "# note %zu\r\n", i);
        if (i % 131 == 0)
            used += (size_t)snprintf(text + used, capacity - used, "\r\n  \r\n");
    }
    *length = used;
    return text;
}

static void test_rows_as_in_order(void **state)
{
    size_t length;
    char *text = make_file(3000, 0, NULL, &length);
    (void)state;
    assert_chunks_read_as_in_order(text, length, NULL);
    free(text);
}

/* Every kind of bad line, early, at a chunk's edge and deep in the file:
 * the same message, naming the same line, as in order. */
static void test_first_bad_line_named(void **state)
{
    static const char *const bad[] = {"1,2,3",          "1,2,x,4,5",    "1,2,3e400,4,\"n\"",
                                      "1,2,3,4,\"open", "1,2,\x01,4,5", "1,2,3,4,5,6",
                                      "1,2,2e9,4,5",    "1,2,,4,5"};
    static const size_t rows[] = {1, 2, 40, 1999};
    size_t i, j, length;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++)
        for (j = 0; j < sizeof rows / sizeof rows[0]; j++) {
            char *text = make_file(2000, rows[j], bad[i], &length);
            assert_chunks_read_as_in_order(text, length, NULL);
            free(text);
        }
}

static void test_edges_of_the_input(void **state)
{
    static const char *const files[] = {
        "bx,by,bz\n1,2,3\n4,5,6",              /* a torn last row */
        "bx,by,bz\n1,2,3\n# the end",          /* a last comment without line end: fine */
        "bx,by,bz\n1,2,3\n\n   ",              /* blanks at the end */
        "bx,by,bz\n",                          /* no rows */
        "bx,by,bz\n# only\n\n",                /* no rows, other lines */
        "bx,by,bz\n1,2,3\r\n4,5,6\r",          /* a last '\r' without '\n' */
        "bx;by;bz\n1;2;3\n4;5,5;6\n",          /* a decimal comma */
        "bx by bz\n  1  2\t3 \n4 5 6\n",       /* blank-separated */
        "bx,by,bz\n1,2,3\n# \x1b[31m\n",       /* an escape in a comment */
        "bx,by,bz\n1,2,3\n\"1\",\"2\",\"3\"\n" /* quoted numbers */
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof files / sizeof files[0]; i++)
        assert_chunks_read_as_in_order(files[i], strlen(files[i]), NULL);
    /* a NUL byte in a row */
    assert_chunks_read_as_in_order("bx,by,bz\n1,2,3\n4,\0,6\n", 21, NULL);
}

static void test_headerless_and_columns(void **state)
{
    static const char text[] = "# counts\n1,2,3,4\n5,6,7,8\n9,10,11\n";
    sample_format format;
    (void)state;
    sample_format_init(&format);
    format.no_header = 1;
    format.columns = "txyz";
    format.unit_nT = 1000.0;
    assert_chunks_read_as_in_order(text, sizeof text - 1, &format);
}

/* Lines at the length limit: the longest allowed (also with "\r\n" and as
 * the last line, unterminated), and one byte more, refused by name. */
static void test_line_length_limit(void **state)
{
    const size_t max = SAMPLE_MAX_LINE;
    size_t cases, length;
    (void)state;
    for (cases = 0; cases < 4; cases++) {
        char *text = malloc(2 * max + 100);
        size_t used = 0, field;
        assert_non_null(text);
        used += (size_t)sprintf(text, "bx,by,note\n1,2,3\n");
        /* a row whose note column makes the line max (+1) bytes long */
        field = max - 4 + (cases == 2 || cases == 3);
        memcpy(text + used, "1,2,", 4);
        memset(text + used + 4, 'n', field);
        used += 4 + field;
        if (cases == 1)
            text[used++] = '\r';
        if (cases != 3)
            text[used++] = '\n';
        used += (size_t)sprintf(text + used, "4,5,6\n");
        length = used;
        {
            static const char header_bz[] = "bx,by,bz";
            memcpy(text, header_bz, sizeof header_bz - 1);
        }
        assert_chunks_read_as_in_order(text, length, NULL);
        free(text);
    }
}

/* Chunks bigger than the longest line: what follows a chunk's last line
 * end may then be longer than a line may be (and is refused as one). */
static void test_chunks_bigger_than_a_line(void **state)
{
    const size_t long_line = 2 * SAMPLE_MAX_LINE;
    size_t length, with_end;
    char *rows = make_file(1000, 0, NULL, &length), *text = malloc(length + long_line + 2);
    reading expected, got;
    collector c;
    (void)state;
    assert_non_null(text);
    memcpy(text, rows, length);
    memset(text + length, '7', long_line);
    for (with_end = 0; with_end < 2; with_end++) {
        size_t total = length + long_line;
        if (with_end)
            text[total++] = '\n';
        read_in_order(text, total, NULL, &expected);
        memset(&c, 0, sizeof c);
        read_in_chunks(text, total, NULL, 2, 3 * SAMPLE_MAX_LINE, &c, &got);
        assert_same_reading(&expected, &got);
        assert_non_null(strstr(got.message, "line longer than"));
        free_reading(&expected);
        free_reading(&got);
    }
    free(text);
    free(rows);
}

static void test_consumer_refusals(void **state)
{
    size_t length;
    char *text = make_file(500, 0, NULL, &length);
    collector c;
    reading got;
    (void)state;
    /* a refused row: named with its line, the rows before it handed on */
    memset(&c, 0, sizeof c);
    c.refuse_row = 300;
    assert_int_equal(read_in_chunks(text, length, NULL, 1, 1000, &c, &got), SAMPLE_ROWS_FAILED);
    /* row 300 is line 309: after two lines of header, three "# note"
     * lines and twice two blank ones */
    assert_string_equal(got.message, "mem.csv:309: refused by the consumer");
    assert_int_equal(got.rows, 299);
    free_reading(&got);
    /* a refused chunk: its message as it is, nothing after it */
    memset(&c, 0, sizeof c);
    c.refuse_chunk = 2;
    assert_int_equal(read_in_chunks(text, length, NULL, 2, 1000, &c, &got), SAMPLE_ROWS_FAILED);
    assert_string_equal(got.message, "chunk 2 refused");
    assert_int_equal(c.chunks_done, 2);
    free_reading(&got);
    free(text);
}

static void test_default_threads(void **state)
{
    int n = sample_rows_default_threads();
    (void)state;
    assert_true(n >= 1 && n <= SAMPLE_ROWS_MAX_THREADS);
    assert_int_equal(sample_rows_slots(1), 1);
    assert_int_equal(sample_rows_slots(n), n == 1 ? 1 : 2 * (size_t)n);
    assert_int_equal(sample_rows_slots(100), 2 * SAMPLE_ROWS_MAX_THREADS);
}

static void test_stop(void **state)
{
    static volatile sig_atomic_t stop = 1;
    size_t length;
    char *text = make_file(500, 0, NULL, &length);
    FILE *fp = fmemopen(text, length, "rb");
    sample_reader r;
    sample_item item;
    record_list slots[4];
    sample_rows_options options = {2, 0, &stop};
    sample_rows_consumer consumer;
    collector c;
    record_list all;
    (void)state;
    memset(slots, 0, sizeof slots);
    memset(&all, 0, sizeof all);
    memset(&c, 0, sizeof c);
    c.all = &all;
    assert_int_equal(sample_reader_init(&r, fp, "mem.csv"), 0);
    while (!r.header_seen)
        assert_int_not_equal(sample_reader_next(&r, &item), SAMPLE_ERROR);
    sample_rows_consumer_init(&consumer, &c, collect_line, collect_chunk, slots, sizeof slots[0],
                              &options);
    assert_int_equal(sample_rows_run(&r, &consumer), SAMPLE_ROWS_STOPPED);
    assert_int_equal(all.count, 0);
    free_list(&all);
    sample_reader_free(&r);
    fclose(fp);
    free(text);
}

/* A reference log of n rows, t = 0, 1, 2, ... except that row index bad
 * (0-based; n or more: none) repeats the time before it. */
static char *make_log(size_t n, size_t bad, size_t *length)
{
    char *text = malloc(40 * n + 100);
    size_t used, i;
    assert_non_null(text);
    used = (size_t)sprintf(text, "# log\nt,ref\n");
    for (i = 0; i < n; i++)
        used += (size_t)sprintf(text + used, "%zu.25,%.12g\n", i == bad ? i - 1 : i,
                                50000.0 + 1e-3 * (double)i);
    *length = used;
    return text;
}

/* The whole-file reader: the same set on any threads, and a reference log
 * out of time order named at its line wherever the chunks were cut. */
static void test_set_read(void **state)
{
    enum { ROWS = 20000 };
    size_t length, bad;
    char *text = make_log(ROWS, ROWS, &length), message[800];
    sample_rows_options two_threads = {2, 0, NULL};
    sample_set one, two;
    sample_format format;
    FILE *fp;
    (void)state;
    fp = fmemopen(text, length, "rb");
    assert_int_equal(sample_set_read(&one, fp, "log.csv", NULL, NULL, NULL, 0, message, 800), -1);
    assert_non_null(strstr(message, "missing column 'bx'"));
    fclose(fp);
    sample_format_init(&format);
    format.reference_log = 1;
    fp = fmemopen(text, length, "rb");
    assert_int_equal(sample_set_read(&one, fp, "log.csv", &format, NULL, NULL, 0, message, 800), 0);
    fclose(fp);
    fp = fmemopen(text, length, "rb");
    assert_int_equal(
        sample_set_read(&two, fp, "log.csv", &format, &two_threads, NULL, 0, message, 800), 0);
    fclose(fp);
    assert_int_equal(one.count, ROWS);
    assert_int_equal(two.count, ROWS);
    assert_memory_equal(one.t, two.t, ROWS * sizeof(double));
    assert_memory_equal(one.ref, two.ref, ROWS * sizeof(double));
    sample_set_free(&one);
    sample_set_free(&two);
    free(text);
    /* chunks of 100 bytes, six rows or so each: every row of the first
     * few chunks is once the first of one, once inside */
    for (bad = 1; bad < 40; bad++) {
        sample_rows_options small = {2, 100, NULL};
        char expect[200];
        text = make_log(200, bad, &length);
        snprintf(expect, sizeof expect,
                 "log.csv:%zu: t = %zu.25 is not after the row before's %zu.25 (a reference "
                 "log is in time order, each time once)",
                 bad + 3, bad - 1, bad - 1);
        fp = fmemopen(text, length, "rb");
        assert_int_equal(
            sample_set_read(&two, fp, "log.csv", &format, &small, NULL, 0, message, 800), -1);
        fclose(fp);
        assert_string_equal(message, expect);
        free(text);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rows_as_in_order),
        cmocka_unit_test(test_first_bad_line_named),
        cmocka_unit_test(test_edges_of_the_input),
        cmocka_unit_test(test_headerless_and_columns),
        cmocka_unit_test(test_line_length_limit),
        cmocka_unit_test(test_chunks_bigger_than_a_line),
        cmocka_unit_test(test_consumer_refusals),
        cmocka_unit_test(test_default_threads),
        cmocka_unit_test(test_stop),
        cmocka_unit_test(test_set_read),
        /* one per line */
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
