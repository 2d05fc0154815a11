/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The CLI's own files: the calibration file, and outputs that appear
 * together or not at all (numbers and sample files are common/'s,
 * tests/common/test_text.c). */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "support.h"

#include <sys/stat.h>

#include "calfile.h"
#include "cli.h"
#include "outfile.h"

static void test_calibration_round_trip(void **state)
{
    calibration c, back;
    char path[] = "/tmp/fluxcal-calfile-XXXXXX", message[800], *text;
    int fd, i;
    FILE *fp;
    (void)state;
    memset(&c, 0, sizeof c);
    fluxcal_params_paper_table1(&c.params);
    for (i = 0; i < 81; i++)
        c.covariance[i] = (i % 10 == 0 ? 1.0 : 0.01) * (1.0 + i) * 1e-3;
    for (i = 0; i < 9; i++)
        c.stddev[i] = sqrt(c.covariance[10 * i]);
    c.reference = FLUXCAL_REFERENCE_CONSTANT;
    c.field_nT = 50000.0;
    strcpy(c.method, "batch");
    strcpy(c.fluxcal_version, "1.0.0");
    c.samples = 80;
    c.raw_rms_nT = 92.5;
    c.residual_rms_nT = 0.82;
    c.coverage = 0.85;
    text = calfile_format(&c, "s.csv", NULL, 0);
    assert_non_null(text);
    fd = mkstemp(path);
    assert_true(fd >= 0);
    fp = fdopen(fd, "w");
    fputs(text, fp);
    fclose(fp);
    assert_int_equal(calfile_load(path, &back, message, sizeof message), 0);
    unlink(path);
    free(text);
    assert_memory_equal(back.params.bias_nT, c.params.bias_nT, sizeof c.params.bias_nT);
    assert_memory_equal(back.params.scale, c.params.scale, sizeof c.params.scale);
    for (i = 0; i < 3; i++)
        assert_near(back.params.nonorth_rad[i], c.params.nonorth_rad[i],
                    4e-16 * fabs(c.params.nonorth_rad[i]));
    for (i = 0; i < 81; i++)
        assert_near(back.covariance[i], c.covariance[i], 1e-15 * fabs(c.covariance[i]));
    assert_int_equal(back.reference, FLUXCAL_REFERENCE_CONSTANT);
    assert_true(back.field_nT == 50000.0 && back.samples == 80);
    assert_string_equal(back.method, "batch");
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
        assert_int_equal(outfile_commit_all(both, 2, message, sizeof message), -1);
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

/* Every command's options fit the parser's table (cli_args.value). */
static void test_option_tables_fit(void **state)
{
    const cli_command *const commands[] = {&cli_cmd_acquire, &cli_cmd_fit, &cli_cmd_apply,
                                           &cli_cmd_export, &cli_cmd_devices};
    size_t c;
    (void)state;
    for (c = 0; c < sizeof commands / sizeof commands[0]; c++) {
        int n = 0;
        while (commands[c]->options[n].name != NULL)
            n++;
        if (n > CLI_MAX_OPTIONS) {
            print_error("%s has %d options, CLI_MAX_OPTIONS is %d\n", commands[c]->name, n,
                        CLI_MAX_OPTIONS);
            fail();
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_calibration_round_trip),
        cmocka_unit_test(test_option_tables_fit),
        cmocka_unit_test(test_outputs_appear_together),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
