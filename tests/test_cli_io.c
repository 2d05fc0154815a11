/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The CLI's own tables (numbers, sample files and outputs are common/'s,
 * tests/common/; the calibration file is libfluxcal-file's,
 * tests/test_file.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "support.h"

#include "cli.h"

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
        cmocka_unit_test(test_option_tables_fit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
