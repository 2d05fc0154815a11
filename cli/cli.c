/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "cli.h"
#include "outfile.h"
#include "rows.h"
#include "samples.h"
#include "textout.h"

#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#include "numtext.h"

static void vmessage(const char *prefix, const char *format, va_list ap)
{
    fputs("fluxcal-cli: ", stderr);
    fputs(prefix, stderr);
    vfprintf(stderr, format, ap);
    fputc('\n', stderr);
}

void cli_error(const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vmessage("", format, ap);
    va_end(ap);
}

void cli_note(const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vmessage("", format, ap);
    va_end(ap);
}

void cli_note_layout(const char *name, const char *layout)
{
    if (layout[0] != '\0')
        cli_note("%s: read as %s", name, layout);
}

void cli_warning(const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vmessage("warning: ", format, ap);
    va_end(ap);
}

int cli_usage_error(const cli_command *cmd, const char *format, ...)
{
    va_list ap;
    fprintf(stderr, "fluxcal-cli: %s: ", cmd->name);
    va_start(ap, format);
    vfprintf(stderr, format, ap);
    va_end(ap);
    fprintf(stderr, " (see 'fluxcal-cli %s --help')\n", cmd->name);
    return CLI_USAGE;
}

static int find_option(const cli_command *cmd, const char *name, size_t len)
{
    int i;
    for (i = 0; cmd->options[i].name != NULL; i++)
        if (strlen(cmd->options[i].name) == len && memcmp(cmd->options[i].name, name, len) == 0)
            return i;
    return -1;
}

int cli_parse(const cli_command *cmd, int argc, char **argv, cli_args *args)
{
    int i, only_positional = 0;
    memset(args, 0, sizeof *args);
    for (i = 0; cmd->options[i].name != NULL; i++)
        if (i == CLI_MAX_OPTIONS) {
            cli_error("%s: more options than CLI_MAX_OPTIONS (a build error)", cmd->name);
            return CLI_FAILURE;
        }
    for (i = 0; i < argc; i++) {
        const char *arg = argv[i];
        if (!only_positional && strcmp(arg, "--") == 0) {
            only_positional = 1;
        } else if (!only_positional && (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0)) {
            cli_command_help(cmd, stdout);
            return CLI_OK;
        } else if (!only_positional && arg[0] == '-' && arg[1] != '\0') {
            const char *eq = strchr(arg, '=');
            size_t len = eq != NULL ? (size_t)(eq - arg) : strlen(arg);
            int k = find_option(cmd, arg, len);
            if (k < 0)
                return cli_usage_error(cmd, "unknown option '%.*s'", (int)len, arg);
            if (args->value[k] != NULL)
                return cli_usage_error(cmd, "%s given twice", cmd->options[k].name);
            if (cmd->options[k].metavar == NULL) {
                if (eq != NULL)
                    return cli_usage_error(cmd, "%s takes no value", cmd->options[k].name);
                args->value[k] = "";
            } else if (eq != NULL) {
                args->value[k] = eq + 1;
            } else if (i + 1 < argc) {
                args->value[k] = argv[++i];
            } else {
                return cli_usage_error(cmd, "%s needs a value (%s)", cmd->options[k].name,
                                       cmd->options[k].metavar);
            }
        } else {
            if (args->n_positional >= cmd->max_positional)
                return cli_usage_error(cmd, "unexpected argument '%s'", arg);
            args->positional[args->n_positional++] = arg;
        }
    }
    return -1;
}

void cli_command_help(const cli_command *cmd, FILE *out)
{
    int i;
    size_t width = 0;
    fprintf(out, "usage: fluxcal-cli %s %s\n\n%s\n", cmd->name, cmd->usage, cmd->description);
    for (i = 0; cmd->options[i].name != NULL; i++) {
        size_t w = strlen(cmd->options[i].name) +
                   (cmd->options[i].metavar ? strlen(cmd->options[i].metavar) + 1 : 0);
        if (w > width)
            width = w;
    }
    fprintf(out, "\noptions:\n");
    for (i = 0; cmd->options[i].name != NULL; i++) {
        char left[64];
        snprintf(left, sizeof left, "%s%s%s", cmd->options[i].name,
                 cmd->options[i].metavar ? " " : "",
                 cmd->options[i].metavar ? cmd->options[i].metavar : "");
        fprintf(out, "  %-*s  %s\n", (int)width, left, cmd->options[i].help);
    }
    fprintf(out, "  %-*s  %s\n", (int)width, "--help", "show this help");
}

const char *cli_get(const cli_command *cmd, const cli_args *args, const char *name)
{
    int k = find_option(cmd, name, strlen(name));
    return k < 0 ? NULL : args->value[k];
}

int cli_get_number(const cli_command *cmd, const cli_args *args, const char *name, double *value)
{
    const char *text = cli_get(cmd, args, name);
    num_status st;
    if (text == NULL)
        return 0;
    st = num_parse(text, strlen(text), value);
    if (st != NUM_OK) {
        cli_usage_error(cmd, "%s: '%s' is %s", name, text, num_status_reason(st));
        return -1;
    }
    return 1;
}

int cli_sample_format(const cli_command *cmd, const cli_args *args, sample_format *format,
                      const char **unit_name)
{
    const char *unit = cli_get(cmd, args, "--unit"), *columns = cli_get(cmd, args, "--columns");
    double per_count;
    int counts = cli_get_number(cmd, args, "--unit-nT", &per_count);
    sample_format_init(format);
    if (unit_name != NULL)
        *unit_name = NULL; /* not said: nT, and the fit may doubt it */
    if (counts < 0)
        return -1;
    if (unit != NULL && counts > 0) {
        cli_usage_error(cmd, "--unit and --unit-nT: give one");
        return -1;
    }
    if (unit != NULL) {
        format->unit_nT = sample_unit_nT(unit);
        if (format->unit_nT == 0.0) {
            cli_usage_error(cmd, "--unit %s: not one of " SAMPLE_UNIT_NAMES, unit);
            return -1;
        }
        if (unit_name != NULL)
            *unit_name = unit;
    }
    if (counts > 0) {
        if (!(per_count > 0.0) || !(per_count <= 1e12)) {
            cli_usage_error(cmd, "--unit-nT must be the nT in one count (> 0)");
            return -1;
        }
        format->unit_nT = per_count;
        if (unit_name != NULL)
            *unit_name = "counts";
    }
    if (columns != NULL) {
        const char *why = sample_columns_problem(columns, strlen(columns));
        if (why != NULL) {
            cli_usage_error(cmd, "--columns %s: %s", columns, why);
            return -1;
        }
        format->columns = columns;
    }
    format->no_header = cli_get(cmd, args, "--no-header") != NULL;
    format->unit_given = unit != NULL || counts > 0;
    format->strict_end = cli_get(cmd, args, "--strict") != NULL;
    return unit != NULL || counts > 0 || columns != NULL || format->no_header;
}

int cli_threads(const cli_command *cmd, const cli_args *args)
{
    double n;
    int given = cli_get_number(cmd, args, "--threads", &n);
    if (given < 0)
        return -1;
    if (given == 0)
        return sample_rows_default_threads();
    if (!(n >= 1 && n <= SAMPLE_ROWS_MAX_THREADS) || n != (double)(int)n) {
        cli_usage_error(cmd, "--threads must be a whole number from 1 to %d",
                        SAMPLE_ROWS_MAX_THREADS);
        return -1;
    }
    return (int)n;
}

FILE *cli_open_input(const char *path)
{
    FILE *fp;
    if (strcmp(path, "-") == 0)
        return stdin;
    fp = fopen(path, "rb");
    if (fp == NULL) {
        cli_error("%s: %s", path, strerror(errno));
        return NULL;
    }
    if (cli_is_directory(fp)) {
        cli_error("%s: is a directory, not a sample file", path);
        fclose(fp);
        return NULL;
    }
    return fp;
}

int cli_is_directory(FILE *fp)
{
    struct stat st;
    return fstat(fileno(fp), &st) == 0 && S_ISDIR(st.st_mode);
}

void cli_close_input(FILE *fp)
{
    if (fp != NULL && fp != stdin)
        fclose(fp);
}

/* The one piece of mutable state a signal handler may touch. */
volatile sig_atomic_t cli_stop_signal;

static void on_stop_signal(int signo)
{
    cli_stop_signal = signo;
}

void cli_catch_signals(void)
{
    static const int caught[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT};
    struct sigaction action, inherited;
    sigset_t unblock;
    size_t i;
    memset(&action, 0, sizeof action);
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    sigemptyset(&unblock);
    for (i = 0; i < sizeof caught / sizeof caught[0]; i++) {
        /* an ignored signal stays ignored: nohup's SIGHUP ends nothing */
        if (sigaction(caught[i], NULL, &inherited) == 0 && inherited.sa_handler == SIG_IGN)
            continue;
        sigaction(caught[i], &action, NULL);
        sigaddset(&unblock, caught[i]);
    }
    /* one that arrived before this, held blocked, is taken now */
    sigprocmask(SIG_UNBLOCK, &unblock, NULL);
    signal(SIGXFSZ, SIG_IGN);
}

const char *cli_signal_name(int signo)
{
    switch (signo) {
    case SIGINT:
        return "SIGINT";
    case SIGTERM:
        return "SIGTERM";
    case SIGHUP:
        return "SIGHUP";
    case SIGQUIT:
        return "SIGQUIT";
    default:
        return "a signal";
    }
}

void cli_write_comment_text(FILE *fp, const char *text)
{
    char buffer[4096], *big;
    text_out out;
    size_t needed;
    text_out_init(&out, buffer, sizeof buffer);
    text_out_comment(&out, text);
    if (text_out_finish(&out, &needed) == 0) {
        fputs(buffer, fp);
        return;
    }
    big = malloc(needed);
    if (big == NULL)
        return;
    text_out_init(&out, big, needed);
    text_out_comment(&out, text);
    text_out_finish(&out, NULL);
    fputs(big, fp);
    free(big);
}

int cli_outfile_error(int rc, const char *message)
{
    cli_error("%s%s", message, rc == OUTFILE_EXISTS ? " (use --force to replace it)" : "");
    return CLI_FAILURE;
}

void cli_cancel_outputs(outfile *const *outputs, size_t count)
{
    size_t i;
    for (i = 0; i < count; i++)
        outfile_abort(outputs[i]);
}

int cli_load_calibration(const char *path, fluxcal_calibration *calibration)
{
    char message[1024];
    if (fluxcal_calibration_load(path, calibration, message, sizeof message) == FLUXCAL_OK)
        return CLI_OK;
    cli_error("%s", message);
    return CLI_FAILURE;
}

int cli_now(time_t *when)
{
    const char *epoch = getenv("SOURCE_DATE_EPOCH"), *p;
    long long seconds = 0;
    if (epoch == NULL) {
        *when = time(NULL);
        return 0;
    }
    for (p = epoch; *p != '\0'; p++) {
        if (*p < '0' || *p > '9' || seconds > 253402300799LL / 10)
            return -1;
        seconds = seconds * 10 + (*p - '0');
    }
    if (p == epoch || seconds > 253402300799LL)
        return -1;
    *when = (time_t)seconds;
    return 0;
}
