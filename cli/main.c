/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fluxcal-cli: acquire readings, fit a calibration, apply it.
 *
 * The program never calls setlocale(), so every number it reads or writes
 * is in the C locale whatever LC_ALL or LC_NUMERIC say. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#include "cli.h"

static const cli_command *const commands[] = {&cli_cmd_acquire, &cli_cmd_fit, &cli_cmd_apply,
                                              &cli_cmd_export, &cli_cmd_devices};
#define N_COMMANDS (sizeof commands / sizeof commands[0])

static void help(FILE *out)
{
    size_t i;
    fprintf(out, "usage: fluxcal-cli COMMAND [ARGUMENTS]\n"
                 "       fluxcal-cli COMMAND --help\n"
                 "       fluxcal-cli --version\n\n"
                 "Calibrate three-axis fluxgate magnetometers: scale factors, non-orthogonality\n"
                 "and zero bias, from readings taken in many attitudes.\n\ncommands:\n");
    for (i = 0; i < N_COMMANDS; i++)
        fprintf(out, "  %-8s  %s\n", commands[i]->name, commands[i]->summary);
    fprintf(out, "  %-8s  %s\n", "help", "show this help, or a command's (help COMMAND)");
    fprintf(out, "\nA typical run:\n"
                 "  fluxcal-cli acquire --device sim --output samples.csv\n"
                 "  fluxcal-cli fit samples.csv --field 50000 --output cal.json --report "
                 "report.svg\n"
                 "  fluxcal-cli apply --cal cal.json samples.csv --output corrected.csv\n"
                 "\nexit status: 0 success, 1 failure in the data or the device, 2 usage "
                 "error.\nFile formats: docs/formats.md. fluxcal is GPL-3.0-or-later.\n");
}

static const cli_command *find(const char *name)
{
    size_t i;
    for (i = 0; i < N_COMMANDS; i++)
        if (strcmp(commands[i]->name, name) == 0)
            return commands[i];
    return NULL;
}

/* What a command wrote to standard output reached it, or the run failed
 * and says so: a full disk or a closed pipe is not a success. */
static int finish(int status)
{
    if (fflush(stdout) != 0 || ferror(stdout)) {
        cli_error("<stdout>: write error: %s", strerror(errno));
        return CLI_FAILURE;
    }
    return status;
}

static int dispatch(int argc, char **argv)
{
    const cli_command *cmd;
    cli_args args;
    int status;
    if (argc < 2) {
        help(stderr);
        return CLI_USAGE;
    }
    if (strcmp(argv[1], "--version") == 0 || strcmp(argv[1], "version") == 0) {
        printf("fluxcal-cli %s (libfluxcal %s)\n", FLUXCAL_VERSION_STRING,
               fluxcal_version_string());
        return CLI_OK;
    }
    if (strcmp(argv[1], "help") == 0 || strcmp(argv[1], "--help") == 0 ||
        strcmp(argv[1], "-h") == 0) {
        if (argc > 2 && strcmp(argv[1], "help") == 0) {
            cmd = find(argv[2]);
            if (cmd == NULL) {
                cli_error("no command '%s' (see 'fluxcal-cli help')", argv[2]);
                return CLI_USAGE;
            }
            cli_command_help(cmd, stdout);
            return CLI_OK;
        }
        help(stdout);
        return CLI_OK;
    }
    cmd = find(argv[1]);
    if (cmd == NULL) {
        cli_error("no command '%s' (see 'fluxcal-cli help')", argv[1]);
        return CLI_USAGE;
    }
    status = cli_parse(cmd, argc - 2, argv + 2, &args);
    if (status >= 0)
        return status;
    return cmd->run(cmd, &args);
}

int main(int argc, char **argv)
{
    int status;
    cli_catch_signals();
    status = dispatch(argc, argv);
    /* a failure has said why already; a success must have been written */
    return status == CLI_OK ? finish(status) : (fflush(stdout), status);
}
