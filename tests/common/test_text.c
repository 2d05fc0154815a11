/* SPDX-License-Identifier: GPL-3.0-or-later */
/* common/, the text layer the CLI, libfluxcal-file and the device
 * back-ends share: numbers (strict syntax, correctly rounded, shortest
 * round-trip output, the same in every locale), text built into a buffer,
 * outputs that appear whole, the line reader and the streaming sample-file
 * reader. */
#include <locale.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../support.h"

#include <sys/stat.h>
#include <unistd.h>

#include "lines.h"
#include "numtext.h"
#include "outfile.h"
#include "samples.h"
#include "textout.h"

static num_status parse(const char *s, double *v)
{
    return num_parse(s, strlen(s), v);
}

static void test_numbers_accepted(void **state)
{
    static const char *const good[] = {"0",
                                       "-0",
                                       "1.5",
                                       ".5",
                                       "5.",
                                       "+3",
                                       "1e3",
                                       "1E-3",
                                       " 2.5\t",
                                       "123456789012345678901234",
                                       "4.9e-324",
                                       "1.7976931348623157e308",
                                       "0.1",
                                       "-47055.9",
                                       "2.2250738585072014e-308",
                                       "9007199254740993",
                                       "0.000000000000000000000000000001234"};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof good / sizeof good[0]; i++) {
        double v = -1.0, expect = strtod(good[i], NULL);
        assert_int_equal(parse(good[i], &v), NUM_OK);
        assert_memory_equal(&v, &expect, sizeof v);
    }
}

static void test_numbers_rejected(void **state)
{
    static const struct {
        const char *text;
        num_status status;
    } bad[] = {{"", NUM_EMPTY},
               {"  ", NUM_EMPTY},
               {"abc", NUM_SYNTAX},
               {"1.2.3", NUM_SYNTAX},
               {"1e", NUM_SYNTAX},
               {"e5", NUM_SYNTAX},
               {"0x10", NUM_SYNTAX},
               {"nan", NUM_NONFINITE},
               {"-Inf", NUM_NONFINITE},
               {"INFINITY", NUM_NONFINITE},
               {"1,5", NUM_DECIMAL_COMMA},
               {"-12,25", NUM_DECIMAL_COMMA},
               {"1e400", NUM_RANGE},
               {"-1e999", NUM_RANGE},
               {"--1", NUM_SYNTAX},
               {"1 2", NUM_SYNTAX},
               {".", NUM_SYNTAX},
               {"+", NUM_SYNTAX},
               {"1,5,2", NUM_SYNTAX},
               {"1e+", NUM_SYNTAX}};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        double v;
        assert_int_equal(parse(bad[i].text, &v), bad[i].status);
    }
}

static uint64_t next_random(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

/* Every decimal form the fast path takes must round exactly as strtod. */
static void test_numbers_match_strtod(void **state)
{
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    int i;
    (void)state;
    for (i = 0; i < 200000; i++) {
        char text[64];
        double v, expect;
        uint64_t r = next_random(&seed);
        int digits = 1 + (int)(r % 19), point = (int)((r >> 8) % (unsigned)(digits + 1));
        int exponent = (int)((r >> 16) % 61) - 30, k, n = 0;
        if (r & (1ull << 40))
            text[n++] = '-';
        for (k = 0; k < digits; k++) {
            if (k == point)
                text[n++] = '.';
            text[n++] = (char)('0' + next_random(&seed) % 10);
        }
        if (r & (1ull << 41))
            n += snprintf(text + n, sizeof text - (size_t)n, "e%d", exponent);
        text[n] = '\0';
        expect = strtod(text, NULL);
        assert_int_equal(parse(text, &v), NUM_OK);
        if (memcmp(&v, &expect, sizeof v) != 0)
            fail_msg("%s: %.17g, strtod %.17g", text, v, expect);
    }
}

static void test_format_round_trips(void **state)
{
    uint64_t seed = 12345;
    char text[NUM_TEXT_MAX];
    int i;
    (void)state;
    num_format(0.1, text);
    assert_string_equal(text, "0.1");
    num_format(-0.0, text);
    assert_string_equal(text, "-0");
    num_format(50000.0, text);
    assert_string_equal(text, "50000");
    num_format(1.0 / 3.0, text);
    assert_string_equal(text, "0.3333333333333333");
    for (i = 0; i < 200000; i++) {
        uint64_t bits = next_random(&seed);
        double v, back;
        memcpy(&v, &bits, sizeof v);
        if (v != v || v - v != 0.0)
            continue; /* NaN or infinite: never formatted */
        assert_true(num_format(v, text) <= NUM_TEXT_LONGEST);
        assert_int_equal(parse(text, &back), NUM_OK);
        assert_memory_equal(&v, &back, sizeof v);
    }
}

/* Where plain notation ends and exponents begin, the longest texts, and
 * the shortest digits (the forms double-conversion wrote before Dragonbox,
 * so that no file written by an earlier fluxcal changes). */
static void test_format_forms(void **state)
{
    static const struct {
        double v;
        const char *text;
    } forms[] = {{358.57849499414345, "358.57849499414345"},
                 {-49817.063744415136, "-49817.063744415136"},
                 {1e21, "1e+21"},
                 {9.999999999999999e20, "999999999999999900000"},
                 {123456789012345680000.0, "123456789012345680000"},
                 {1e-6, "0.000001"},
                 {-1.2345678901234567e-6, "-0.0000012345678901234567"},
                 {1e-7, "1e-7"},
                 {-1.2345678901234566e-7, "-1.2345678901234566e-7"},
                 {5e-324, "5e-324"},
                 {-2.2250738585072014e-308, "-2.2250738585072014e-308"},
                 {1.7976931348623157e308, "1.7976931348623157e+308"},
                 {1e100, "1e+100"},
                 {12345.0, "12345"},
                 {0.5, "0.5"},
                 {100.25, "100.25"},
                 {1e20, "100000000000000000000"}};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof forms / sizeof forms[0]; i++) {
        struct {
            char text[NUM_TEXT_MAX];
            char guard[8];
        } out;
        memset(out.guard, 'G', sizeof out.guard);
        assert_int_equal(num_format(forms[i].v, out.text), strlen(forms[i].text));
        assert_string_equal(out.text, forms[i].text);
        assert_memory_equal(out.guard, "GGGGGGGG", sizeof out.guard);
    }
}

/* The fast path (fast_float) and the strict scan give the same answer on
 * what either could get wrong: signs, points, exponents, lengths. */
static void test_fast_path_agrees_with_the_scan(void **state)
{
    static const char *const texts[] = {
        "1",
        "-1",
        "+1",
        "++1",
        "+-1",
        "-",
        "+",
        ".",
        "-.",
        ".5",
        "-.5",
        "5.",
        "5.e3",
        ".e3",
        "1e",
        "1e+",
        "1e-5",
        "1E5",
        "1e5.5",
        "0x10",
        "1,5",
        "1;5",
        "inf",
        "-nan",
        "1 2",
        " 7 ",
        "1e400",
        "-1e400",
        "1e-400",
        "4.9e-324",
        "2.4703282292062327e-324",
        "2.4703282292062328e-324",
        "17976931348623158079372897140530341507993413271003782693617377898044496829276475094664901"
        "797758720709633028641669288791094655554785194040263065748867150582068190890200070838367"
        "627385484581771153176447573027006985557136695962284291481986083493647529271907416844436"
        "5510704342711559699508093042880177904174497791.9999",
        "00000000000000000000000000000000000001",
        "1.00000000000000011102230246251565404236316680908203125"};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof texts / sizeof texts[0]; i++) {
        double fast = -7.0, scanned = -7.0;
        num_status a = num_parse(texts[i], strlen(texts[i]), &fast);
        num_status b = num_parse_scan(texts[i], strlen(texts[i]), &scanned);
        if (a != b || (a == NUM_OK && memcmp(&fast, &scanned, sizeof fast) != 0)) {
            print_error("'%s': %d %.17g against %d %.17g\n", texts[i], (int)a, fast, (int)b,
                        scanned);
            fail();
        }
    }
}

/* Reads text through the streaming reader; returns rows, or -line on error. */
static long read_text(const char *text, size_t length, double first[COL_KNOWN], char *message)
{
    FILE *fp = fmemopen((void *)text, length, "rb");
    sample_reader r;
    sample_item item;
    long rows = 0;
    assert_non_null(fp);
    assert_int_equal(sample_reader_init(&r, fp, "mem.csv"), 0);
    for (;;) {
        sample_kind k = sample_reader_next(&r, &item);
        if (k == SAMPLE_ERROR) {
            strcpy(message, r.message);
            rows = -(long)r.line;
            break;
        }
        if (k == SAMPLE_END) {
            if (r.cut_line > 0)
                sample_say_cut(r.name, r.cut_line, r.cut_text, message, 800);
            break;
        }
        if (k == SAMPLE_ROW && rows++ == 0 && first != NULL)
            memcpy(first, item.value, sizeof item.value);
    }
    sample_reader_free(&r);
    fclose(fp);
    return rows;
}

/* A reader over text (NUL-terminated) with the format's unit_given and
 * strict_end; the stream to close after sample_reader_free. */
static FILE *open_reader(const char *text, int unit_given, int strict_end, sample_reader *r)
{
    FILE *fp = fmemopen((void *)text, strlen(text), "rb");
    sample_format format;
    assert_non_null(fp);
    sample_format_init(&format);
    format.unit_given = unit_given;
    if (unit_given)
        format.unit_nT = 1.0;
    format.strict_end = strict_end;
    assert_int_equal(sample_reader_init_format(r, fp, "mem.csv", &format), 0);
    return fp;
}

static long read_text_strict(const char *text, size_t length, char *message)
{
    sample_reader r;
    sample_item item;
    long rows = 0;
    sample_kind k;
    FILE *fp;
    (void)length; /* the text is NUL-terminated */
    fp = open_reader(text, 0, 1, &r);
    while ((k = sample_reader_next(&r, &item)) != SAMPLE_END && k != SAMPLE_ERROR)
        rows += k == SAMPLE_ROW;
    if (k == SAMPLE_ERROR) {
        strcpy(message, r.message);
        rows = -(long)r.line;
    }
    sample_reader_free(&r);
    fclose(fp);
    return rows;
}

/* The splitter's eight-bytes-at-a-time skip: a byte of every kind at every
 * place in a long field, against what a byte-by-byte look says. */
static void test_reader_bytes_in_long_fields(void **state)
{
    static const unsigned char bytes[] = {0x01, 0x1f, 0x7f, ',', '\t', ' ', 0xc3, 0x80, '"'};
    size_t b, at;
    (void)state;
    for (b = 0; b < sizeof bytes; b++)
        for (at = 0; at < 24; at++) {
            char text[128], message[800], expect[100];
            char field[25];
            long rows;
            memset(field, 'n', 24);
            field[24] = '\0';
            field[at] = (char)bytes[b];
            snprintf(text, sizeof text, "bx,by,bz,note\n1,2,3,%s\n", field);
            rows = read_text(text, strlen(text), NULL, message);
            if (bytes[b] < 0x20 && bytes[b] != '\t') {
                snprintf(expect, sizeof expect, "binary data (byte 0x%02x at column %zu)", bytes[b],
                         7 + at);
            } else if (bytes[b] == 0x7f) {
                snprintf(expect, sizeof expect, "binary data (byte 0x7f at column %zu)", 7 + at);
            } else if (bytes[b] == ',') {
                snprintf(expect, sizeof expect, "more fields than the header's 4");
            } else if (bytes[b] == '"' && at == 0) {
                snprintf(expect, sizeof expect, "unterminated quote in field 4");
            } else {
                assert_int_equal(rows, 1);
                continue;
            }
            if (rows != -2 || strstr(message, expect) == NULL) {
                print_error("byte 0x%02x at %zu: %ld rows, '%s'\n", bytes[b], at, rows, message);
                fail();
            }
        }
}

static void test_reader_forms(void **state)
{
    static const char dos[] = "\xEF\xBB\xBF# note\r\nref,\"bz\", by ,bx,t\r\n"
                              "50000,3.5,-2,1e3,0.25\r\n\r\n# later\r\n1,2,3,4,5\r\n";
    static const char cut[] = "bx,by,bz\n1,2,3\n4,5,6";
    double v[COL_KNOWN];
    char message[800];
    (void)state;
    assert_int_equal(read_text(dos, sizeof dos - 1, v, message), 2);
    assert_true(v[COL_BX] == 1000.0 && v[COL_BY] == -2.0 && v[COL_BZ] == 3.5);
    assert_true(v[COL_T] == 0.25 && v[COL_REF] == 50000.0);
    /* a last row without its line end is taken for a torn one: set aside, named */
    message[0] = '\0';
    assert_int_equal(read_text(cut, sizeof cut - 1, v, message), 1);
    assert_non_null(strstr(message, "mem.csv:3: the last line has no line end"));
    assert_non_null(strstr(message, "set aside, not read: '4,5,6'"));
    /* and refused under --strict; a file whose only row it is has no samples */
    assert_int_equal(read_text_strict(cut, sizeof cut - 1, message), -3);
    assert_non_null(strstr(message, "no line end") && strstr(message, "--strict"));
    assert_int_equal(read_text("bx,by,bz\n1,2,3", 14, v, message), -2);
    assert_non_null(strstr(message, "no samples: the only row, line 2, has no line end"));
}

static void test_reader_errors_name_the_line(void **state)
{
    static const struct {
        const char *text;
        long line;
        const char *words;
    } bad[] = {
        {"", 0, "empty file"},
        {"bx,by,bz\n", -1, "no samples"},
        {"1,2,3,4,5\n", -1, "no header, and 5 fields"},
        {"bx,by\n1,2\n", -1, "missing column 'bz'"},
        {"bx,by,bz,bx\n", -1, "duplicate column 'bx'"},
        {"bx,by,bz\n1,2,3\n4,5\n", -3, "2 fields"},
        {"bx,by,bz\n1,2,3\n4,5,6,7\n", -3, "more fields"},
        {"bx,by,bz\n1,2,3\n# c\n4,nan,6\n", -4, "not finite"},
        {"bx,by,bz\n1,2,3\n\"4,5\",5,6\n", -3, "decimal comma"},
        {"bx,by,bz\n1,2\0013\n", -2, "binary data"},
        {"bx,by,bz,n\n1,2,3,\"x\n", -2, "unterminated quote"},
        /* quotes hide no control characters (ESC, DEL) */
        {"bx,by,bz,n\n1,2,3,\"a\033[2Jb\"\n", -2, "binary data (byte 0x1b"},
        {"bx,by,bz,n\n1,2,3,\"a\177\"\n", -2, "binary data (byte 0x7f"},
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char message[800] = "";
        long got = read_text(bad[i].text, strlen(bad[i].text), NULL, message);
        if (bad[i].line != 0)
            assert_int_equal(got, bad[i].line);
        if (strstr(message, bad[i].words) == NULL || strncmp(message, "mem.csv", 7) != 0)
            fail_msg("case %zu: '%s' lacks '%s'", i, message, bad[i].words);
    }
}

static void test_reader_long_line(void **state)
{
    size_t n = SAMPLE_MAX_LINE + 100, i;
    char *text = malloc(n + 20), message[800];
    (void)state;
    memcpy(text, "bx,by,bz\n", 9);
    for (i = 9; i < n; i++)
        text[i] = '1';
    assert_true(read_text(text, n, NULL, message) < 0);
    assert_non_null(strstr(message, "longer than"));
    free(text);
}

/* Leading zeros and an exponent that cancel over any length: the order of
 * magnitude is decided before a converter's own limits can cut it short
 * (0. + 99996 zeros + 1e1000000 once read as 1000). */
static void test_long_zeros_and_exponents(void **state)
{
    char *text = malloc(200000);
    double v;
    size_t n;
    (void)state;
    assert_non_null(text);
    strcpy(text, "0.");
    n = 2;
    memset(text + n, '0', 99996);
    n += 99996;
    strcpy(text + n, "1e1000000");
    assert_int_equal(parse(text, &v), NUM_RANGE);
    strcpy(text + n, "1e99999");
    assert_int_equal(parse(text, &v), NUM_OK);
    assert_near(v, 100.0, 1e-12);
    strcpy(text + n, "1e-5");
    assert_int_equal(parse(text, &v), NUM_OK);
    assert_true(v == 0.0);
    assert_int_equal(parse("1e99999999999", &v), NUM_RANGE);
    assert_int_equal(parse("-1e-99999999999", &v), NUM_OK);
    assert_true(v == 0.0 && signbit(v));
    assert_int_equal(parse("123456789012345678901234567890e-29", &v), NUM_OK);
    assert_near(v, 1.2345678901234568, 1e-15);
    free(text);
}

/* The device back-ends read numbers with the same grammar (URI options,
 * serial lines): a locale with a decimal comma, when the machine has one,
 * must not matter, and a length shorter than the text is honoured. */
static void test_numbers_ignore_the_locale(void **state)
{
    static const char *const good[] = {"0",  "-47055.9", "+1.5e3", ".25",
                                       "7.", " 12 ",     "1E-300", "-0"};
    static const double value[] = {0, -47055.9, 1500, 0.25, 7, 12, 1e-300, -0.0};
    static const char *const bad[] = {"",    " ",   "1,5",   "0x10", "nan", "inf",   "1e",
                                      "1e+", "--1", "1.2.3", ".",    "e5",  "1e400", "12a"};
    double v;
    size_t i;
    (void)state;
    setlocale(LC_NUMERIC, "de_DE.UTF-8");
    for (i = 0; i < sizeof good / sizeof good[0]; i++) {
        assert_int_equal(num_parse(good[i], strlen(good[i]), &v), NUM_OK);
        assert_true(v == value[i]);
    }
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_int_not_equal(num_parse(bad[i], strlen(bad[i]), &v), NUM_OK);
    assert_int_equal(num_parse("12345", 3, &v), NUM_OK);
    assert_true(v == 123.0);
    setlocale(LC_NUMERIC, "C");
}

/* Text into a caller's buffer: the size it needs said, what fits written
 * and terminated, never half a UTF-8 character; numbers with a point
 * whatever the locale. */
static void test_text_out(void **state)
{
    char small[8], big[128];
    text_out out;
    size_t needed;
    (void)state;
    text_out_init(&out, big, sizeof big);
    setlocale(LC_NUMERIC, "de_DE.UTF-8");
    text_out_format(&out, "%.3g nT, %zu of %d, %5.1f%% %s, %e; ", 1.5, (size_t)7, -3, 12.25,
                    "bx, by", 1e-9);
    text_out_number(&out, 0.1);
    setlocale(LC_NUMERIC, "C");
    assert_int_equal(text_out_finish(&out, &needed), 0);
    assert_string_equal(big, "1.5 nT, 7 of -3,  12.2% bx, by, 1.000000e-09; 0.1");
    assert_int_equal(needed, strlen(big) + 1);
    /* too small: counted, cut, terminated */
    text_out_init(&out, small, sizeof small);
    text_out_str(&out, "0123456789");
    assert_int_equal(text_out_finish(&out, &needed), -1);
    assert_int_equal(needed, 11);
    assert_string_equal(small, "0123456");
    /* a cut through a character drops it whole: "ab" then two of e-acute's bytes */
    text_out_init(&out, small, 5);
    text_out_str(&out, "ab\xc3\xa9\xc3\xa9");
    assert_int_equal(text_out_finish(&out, &needed), -1);
    assert_string_equal(small, "ab\xc3\xa9");
    text_out_init(&out, small, 4);
    text_out_str(&out, "ab\xc3\xa9");
    assert_int_equal(text_out_finish(&out, &needed), -1);
    assert_string_equal(small, "ab");
    /* no buffer at all: only the count */
    text_out_init(&out, NULL, 0);
    text_out_comment(&out, "a\tb\\c\x01");
    assert_int_equal(text_out_finish(&out, &needed), -1);
    assert_int_equal(needed, strlen("a\\tb\\\\c\\x01") + 1);
    text_out_init(&out, big, sizeof big);
    text_out_c_comment(&out, "x*/y\x7f");
    text_out_finish(&out, NULL);
    assert_string_equal(big, "x*\\/y\\x7F");
    assert_true(text_is_identifier("fluxcal_cal2", 63));
    assert_false(text_is_identifier("2cal", 63));
    assert_false(text_is_identifier("a-b", 63));
    assert_false(text_is_identifier("", 63));
    assert_false(text_is_identifier("abcd", 3));
}

/* The names in dir, sorted, one a line. */
static const char *listing(const char *dir)
{
    static char text[512];
    char command[256];
    FILE *ls;
    size_t got;
    snprintf(command, sizeof command, "LC_ALL=C ls -A %s", dir);
    ls = popen(command, "r");
    assert_non_null(ls);
    got = fread(text, 1, sizeof text - 1, ls);
    text[got] = '\0';
    pclose(ls);
    return text;
}

static char *slurp(const char *path)
{
    static char text[256];
    FILE *fp = fopen(path, "r");
    size_t got;
    if (fp == NULL)
        return NULL;
    got = fread(text, 1, sizeof text - 1, fp);
    fclose(fp);
    text[got] = '\0';
    return text;
}

/* The second of two outputs cannot go into place (a directory took its
 * name after it was opened): the first, already in place, is taken back,
 * and what it replaced is there again, byte for byte; no temporary file is
 * left. Then both succeed. */
static void test_outputs_appear_together(void **state)
{
    char dir[] = "/tmp/fluxcal-outfile-XXXXXX", a[128], b[128], inner[160], message[512];
    outfile first, second, *both[2] = {&first, &second};
    int replace;
    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(a, sizeof a, "%s/cal.json", dir);
    snprintf(b, sizeof b, "%s/report.svg", dir);
    snprintf(inner, sizeof inner, "%s/report.svg/x", dir);
    for (replace = 0; replace < 2; replace++) {
        FILE *old;
        if (replace) {
            old = fopen(a, "w");
            assert_non_null(old);
            fputs("the old calibration\n", old);
            fclose(old);
        }
        assert_int_equal(outfile_open(&first, a, replace, NULL, message, sizeof message), 0);
        assert_int_equal(outfile_open(&second, b, replace, NULL, message, sizeof message), 0);
        fputs("new calibration\n", first.fp);
        fputs("new report\n", second.fp);
        assert_int_equal(mkdir(b, 0700), 0);
        old = fopen(inner, "w");
        assert_non_null(old);
        fclose(old);
        assert_true(outfile_commit_all(both, 2, message, sizeof message) < 0);
        assert_non_null(strstr(message, b));
        if (replace)
            assert_string_equal(slurp(a), "the old calibration\n");
        else
            assert_null(slurp(a));
        assert_int_equal(unlink(inner), 0);
        assert_int_equal(rmdir(b), 0);
        assert_string_equal(listing(dir), replace ? "cal.json\n" : "");
    }
    assert_int_equal(outfile_open(&first, a, 1, NULL, message, sizeof message), 0);
    assert_int_equal(outfile_open(&second, b, 1, NULL, message, sizeof message), 0);
    fputs("new calibration\n", first.fp);
    fputs("new report\n", second.fp);
    assert_int_equal(outfile_commit_all(both, 2, message, sizeof message), 0);
    assert_string_equal(slurp(a), "new calibration\n");
    assert_string_equal(slurp(b), "new report\n");
    assert_string_equal(listing(dir), "cal.json\nreport.svg\n");
    unlink(a);
    unlink(b);
    rmdir(dir);
}

/* An output is never a file that exists unless asked, and never an input,
 * whatever its name for it; it says which with its own status. */
static void test_outputs_refuse(void **state)
{
    char dir[] = "/tmp/fluxcal-outfile-XXXXXX", a[128], link_name[128], message[512];
    const char *inputs[2];
    outfile out;
    FILE *fp;
    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(a, sizeof a, "%s/in.csv", dir);
    snprintf(link_name, sizeof link_name, "%s/link.csv", dir);
    fp = fopen(a, "w");
    assert_non_null(fp);
    fputs("t,bx,by,bz\n", fp);
    fclose(fp);
    assert_int_equal(symlink(a, link_name), 0);
    inputs[0] = a;
    inputs[1] = NULL;
    assert_int_equal(outfile_open(&out, a, 0, NULL, message, sizeof message), OUTFILE_EXISTS);
    assert_non_null(strstr(message, "file exists"));
    assert_int_equal(outfile_open(&out, link_name, 1, inputs, message, sizeof message), -1);
    assert_non_null(strstr(message, "input"));
    assert_string_equal(slurp(a), "t,bx,by,bz\n");
    unlink(link_name);
    unlink(a);
    assert_string_equal(listing(dir), "");
    rmdir(dir);
}

/* Lines from a descriptor (a serial line): ends with and without "\r", a
 * line too long reported once and skipped, a last line without an end, and
 * a timeout rather than a hang when nothing comes. */
static void test_lines_from_a_descriptor(void **state)
{
    enum { MAX = 4096 };
    int fds[2];
    line_reader r;
    char *line, big[MAX + 10];
    size_t len;
    (void)state;
    assert_int_equal(pipe(fds), 0);
    memset(big, 'x', sizeof big);
    assert_true(write(fds[1], "one\r\ntwo\n", 9) == 9);
    assert_true(write(fds[1], big, sizeof big) == (ssize_t)sizeof big);
    assert_true(write(fds[1], "\nlast", 5) == 5);
    close(fds[1]);
    assert_int_equal(line_reader_init(&r, line_source_fd, &fds[0], MAX), 0);
    assert_int_equal(line_reader_next(&r, 1000, &line, &len), LINE_OK);
    assert_string_equal(line, "one");
    assert_int_equal(line_reader_next(&r, 1000, &line, &len), LINE_OK);
    assert_string_equal(line, "two");
    assert_false(r.unterminated);
    assert_int_equal(line_reader_next(&r, 1000, &line, &len), LINE_TOO_LONG);
    assert_int_equal(line_reader_next(&r, 1000, &line, &len), LINE_OK);
    assert_string_equal(line, "last");
    assert_true(r.unterminated);
    assert_int_equal(line_reader_next(&r, 1000, &line, &len), LINE_EOF);
    line_reader_free(&r);
    close(fds[0]);
    assert_int_equal(pipe(fds), 0);
    assert_int_equal(line_reader_init(&r, line_source_fd, &fds[0], MAX), 0);
    assert_int_equal(line_reader_next(&r, 50, &line, &len), LINE_TIMEOUT);
    line_reader_free(&r);
    close(fds[0]);
    close(fds[1]);
}

/* Lines from a stream (a sample file): exactly the longest line allowed,
 * with and without "\r", then one byte more; the buffer grows to them. */
static void test_lines_at_the_length_limit(void **state)
{
    enum { MAX = 100000 };
    size_t sizes[3] = {MAX, MAX, MAX + 1}, total = 0, i;
    char *text = malloc(3 * (MAX + 3)), *line;
    size_t len;
    FILE *fp;
    line_reader r;
    (void)state;
    for (i = 0; i < 3; i++) {
        memset(text + total, 'a' + (int)i, sizes[i]);
        total += sizes[i];
        if (i == 1)
            text[total++] = '\r';
        text[total++] = '\n';
    }
    fp = fmemopen(text, total, "rb");
    assert_non_null(fp);
    assert_int_equal(line_reader_init(&r, line_source_stdio, fp, MAX), 0);
    for (i = 0; i < 2; i++) {
        assert_int_equal(line_reader_next(&r, -1, &line, &len), LINE_OK);
        assert_int_equal(len, MAX);
        assert_true(line[0] == 'a' + (int)i && line[MAX - 1] == 'a' + (int)i && line[MAX] == 0);
    }
    assert_int_equal(line_reader_next(&r, -1, &line, &len), LINE_TOO_LONG);
    assert_int_equal(line_reader_next(&r, -1, &line, &len), LINE_EOF);
    line_reader_free(&r);
    fclose(fp);
    free(text);
}

/* ISO 8601 / RFC 3339 times: seconds since 1970 UTC, zones applied, UTC
 * assumed (and said) without one; dates and times that are not real are
 * refused, not wrapped. */
static void test_iso_times(void **state)
{
    static const struct {
        const char *text;
        double seconds;
        int zoned;
    } good[] = {{"1970-01-01", 0.0, 0},
                {"1970-01-01T00:00:00Z", 0.0, 1},
                {"2019-05-03T12:00:01.25", 1556884801.25, 0},
                {"2019-05-03 12:00:01.25Z", 1556884801.25, 1},
                {"2019-05-03T14:00:01+02:00", 1556884801.0, 1},
                {"2019-05-03T10:30:01-0130", 1556884801.0, 1},
                {"2019-05-03T07:00:01-05", 1556884801.0, 1},
                {" 2000-02-29T23:59 ", 951868740.0, 0},
                {"1969-12-31T23:59:59Z", -1.0, 1},
                {"2016-12-31T23:59:60Z", 1483228800.0, 1}};
    static const char *const bad[] = {
        "2026-02-30",       "2023-02-29",           "2019-13-01",
        "2019-05-03T25:00", "2019-05-03T12:60",     "2019-05-03T12:00:00+2",
        "2019-05-03T",      "2019-05-03T12:00:00.", "2019-5-3",
        "12:00:00",         "2019-05-03T12:00:00Q", "1.5e3"};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof good / sizeof good[0]; i++) {
        double s = NAN;
        int zoned = -1;
        assert_int_equal(num_parse_time(good[i].text, strlen(good[i].text), &s, &zoned), 0);
        assert_near(s, good[i].seconds, 1e-6);
        assert_int_equal(zoned, good[i].zoned);
    }
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        double s;
        int zoned;
        if (num_parse_time(bad[i], strlen(bad[i]), &s, &zoned) != -1)
            fail_msg("'%s' was read as a time", bad[i]);
    }
}

/* The layouts other tools write: units in the names (and their conflicts
 * with --unit), a spreadsheet's decimal commas, ISO times flagged per row,
 * a header-less first line taken as data only when its layout is plain. */
static void test_reader_layouts(void **state)
{
    static const struct {
        const char *text;
        int unit_given;
        double unit_nT, bx, t;
        unsigned flags;
        const char *described;
    } cases[] = {
        {"x (\xc2\xb5T),y (\xc2\xb5T),z (\xc2\xb5T)\n1.5,2,3\n", 0, 1e3, 1500.0, NAN, 0, "in uT"},
        {"Bx [nT];By [nT];Bz [nT];t\n1,5;2;3;0,25\n", 0, 1.0, 1.5, 0.25, SAMPLE_DECIMAL_COMMA,
         "decimal comma"},
        {"mag_x_uT,mag_y_uT,mag_z_uT\n1,2,3\n", 0, 1e3, 1000.0, NAN, 0, "in uT"},
        {"Time (ms),magnetometerX(G),magnetometerY(G),magnetometerZ(G)\n1500,1,0,0\n", 0, 1e5, 1e5,
         1.5, 0, "in G"},
        {"time,bx,by,bz\n1970-01-01T00:00:10+00:00,1,2,3\n", 0, 1.0, 1.0, 10.0, SAMPLE_TIME_ISO,
         ""},
        {"time,bx,by,bz\n1970-01-01T00:00:10,1,2,3\n", 0, 1.0, 1.0, 10.0,
         SAMPLE_TIME_ISO | SAMPLE_TIME_NO_ZONE, ""},
        {"7,1,2,3\n", 0, 1.0, 1.0, 7.0, 0, "no header (the first line is data); columns txyz"},
        {"3,4,12,13\n", 0, 1.0, 3.0, NAN, 0, "columns xyzr"},
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sample_reader r;
        sample_item item;
        char described[400];
        sample_kind k;
        FILE *fp = open_reader(cases[i].text, cases[i].unit_given, 0, &r);
        while ((k = sample_reader_next(&r, &item)) != SAMPLE_ROW)
            if (k == SAMPLE_ERROR || k == SAMPLE_END)
                fail_msg("case %zu: %s", i, r.message);
        assert_near(r.format.unit_nT, cases[i].unit_nT, 0.0);
        assert_near(item.value[COL_BX], cases[i].bx, 1e-9);
        if (isnan(cases[i].t))
            assert_true(isnan(item.value[COL_T]));
        else
            assert_near(item.value[COL_T], cases[i].t, 1e-9);
        assert_int_equal(item.flags, cases[i].flags);
        sample_reader_describe(&r, described, sizeof described);
        if (strstr(described, cases[i].described) == NULL)
            fail_msg("case %zu described as '%s'", i, described);
        sample_reader_free(&r);
        fclose(fp);
    }
}

static void test_reader_layout_refusals(void **state)
{
    static const struct {
        const char *text;
        int unit_given;
        const char *why;
    } cases[] = {{"x (uT),y (nT),z (uT)\n1,2,3\n", 0, "another unit"},
                 {"x (uT),y (uT),z (uT)\n1,2,3\n", 1, "the header's names give the field in uT"},
                 {"bx,by,bz,temperature (K)\n1,2,3,4\n", 0, "does not fit a temperature"},
                 {"time (G),bx,by,bz\n1,2,3,4\n", 0, "does not fit a time"},
                 {"bx,by,bz,t\n1,2,3,2019-02-30T00:00\n", 0, "column 't'"},
                 {"1,2\n", 0, "no header, and 2 fields"},
                 {"bx,by,bz\n1,2,3\n1,5,2,3\n", 0, "more fields"}};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sample_reader r;
        sample_item item;
        sample_kind k;
        FILE *fp = open_reader(cases[i].text, cases[i].unit_given, 0, &r);
        while ((k = sample_reader_next(&r, &item)) != SAMPLE_ERROR)
            if (k == SAMPLE_END)
                fail_msg("case %zu was read", i);
        if (strstr(r.message, cases[i].why) == NULL)
            fail_msg("case %zu: '%s'", i, r.message);
        sample_reader_free(&r);
        fclose(fp);
    }
}

/* IAGA-2002: its header records are comments, t comes from DATE and TIME,
 * H and D (minutes of arc) become x and y, and a row with a missing value
 * is carried as text, not read. */
static void test_reader_iaga_2002(void **state)
{
    static const char text[] =
        " Format                 IAGA-2002                                    |\n"
        " IAGA CODE              TST                                          |\n"
        " Reported               HDZF                                         |\n"
        "DATE       TIME         DOY     TSTH      TSTD      TSTZ      TSTF   |\n"
        "2021-03-04 00:00:01.500 063   20000.000    600.000  40000.000  99999.00\n"
        "2021-03-04 00:00:02.500 063   99999.000    600.000  40000.000  99999.00\n";
    FILE *fp = fmemopen((void *)text, sizeof text - 1, "rb");
    sample_reader r;
    sample_item item;
    sample_kind kinds[8];
    size_t n = 0;
    double row[COL_KNOWN];
    unsigned missing_flags = 0;
    (void)state;
    assert_int_equal(sample_reader_init(&r, fp, "obs.min"), 0);
    for (;;) {
        sample_kind k = sample_reader_next(&r, &item);
        if (k == SAMPLE_END || k == SAMPLE_ERROR)
            break;
        kinds[n++] = k;
        if (k == SAMPLE_ROW)
            memcpy(row, item.value, sizeof row);
        if (k == SAMPLE_BLANK)
            missing_flags = item.flags;
    }
    assert_string_equal(r.message, "");
    assert_int_equal(n, 6);
    assert_true(kinds[0] == SAMPLE_COMMENT && kinds[2] == SAMPLE_COMMENT);
    assert_int_equal(kinds[3], SAMPLE_HEADER);
    assert_int_equal(kinds[4], SAMPLE_ROW);
    assert_int_equal(kinds[5], SAMPLE_BLANK);
    assert_true(missing_flags & SAMPLE_MISSING);
    assert_true(r.iaga_hdz);
    /* D = 600 minutes = 10 degrees */
    assert_near(row[COL_BX], 20000.0 * cos(10.0 * 3.14159265358979323846 / 180.0), 1e-9);
    assert_near(row[COL_BY], 20000.0 * sin(10.0 * 3.14159265358979323846 / 180.0), 1e-9);
    assert_near(row[COL_BZ], 40000.0, 0.0);
    assert_near(row[COL_T], 1614816001.5, 1e-6);
    sample_xy_to_hd(&row[COL_BX], &row[COL_BY]);
    assert_near(row[COL_BX], 20000.0, 1e-9);
    assert_near(row[COL_BY], 600.0, 1e-9);
    sample_reader_free(&r);
    fclose(fp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_numbers_accepted),
        cmocka_unit_test(test_numbers_rejected),
        cmocka_unit_test(test_numbers_match_strtod),
        cmocka_unit_test(test_long_zeros_and_exponents),
        cmocka_unit_test(test_format_round_trips),
        cmocka_unit_test(test_format_forms),
        cmocka_unit_test(test_fast_path_agrees_with_the_scan),
        cmocka_unit_test(test_numbers_ignore_the_locale),
        cmocka_unit_test(test_text_out),
        cmocka_unit_test(test_outputs_appear_together),
        cmocka_unit_test(test_outputs_refuse),
        cmocka_unit_test(test_lines_from_a_descriptor),
        cmocka_unit_test(test_lines_at_the_length_limit),
        cmocka_unit_test(test_reader_forms),
        cmocka_unit_test(test_iso_times),
        cmocka_unit_test(test_reader_layouts),
        cmocka_unit_test(test_reader_layout_refusals),
        cmocka_unit_test(test_reader_iaga_2002),
        cmocka_unit_test(test_reader_bytes_in_long_fields),
        cmocka_unit_test(test_reader_errors_name_the_line),
        cmocka_unit_test(test_reader_long_line),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
