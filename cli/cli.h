/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The command table and what every command shares: option parsing from a
 * per-command option table (which also writes the help), messages, exit
 * codes. Adding a command: write cmd_NAME.c defining a cli_command, declare
 * it below, add it to the table in main.c, describe it in the README and give
 * it golden cases in tests/cli/golden/. */
#ifndef FLUXCAL_CLI_CLI_H
#define FLUXCAL_CLI_CLI_H

#include <stddef.h>
#include <signal.h>
#include <stdio.h>
#include <time.h>

enum cli_exit { CLI_OK = 0, CLI_FAILURE = 1, CLI_USAGE = 2 };

#define CLI_MAX_OPTIONS 32 /* per command; tests/test_cli_io.c checks every table */
#define CLI_MAX_POSITIONAL 4

typedef struct cli_option {
    const char *name;    /* "--field" */
    const char *metavar; /* "NT"; NULL for a flag */
    const char *help;
} cli_option;

typedef struct cli_args {
    const char *value[CLI_MAX_OPTIONS]; /* by option index; flags get "" */
    const char *positional[CLI_MAX_POSITIONAL];
    int n_positional;
} cli_args;

typedef struct cli_command {
    const char *name;
    const char *summary;       /* one line, for the command list */
    const char *usage;         /* after "fluxcal-cli NAME " */
    const char *description;   /* paragraphs for NAME --help */
    const cli_option *options; /* ends with {NULL} */
    int max_positional;
    int (*run)(const struct cli_command *self, const cli_args *args);
} cli_command;

extern const cli_command cli_cmd_acquire;
extern const cli_command cli_cmd_fit;
extern const cli_command cli_cmd_apply;
extern const cli_command cli_cmd_export;
extern const cli_command cli_cmd_devices;

/* Parse argv (after the command name). Returns -1 to go on, else the exit
 * code (0 after --help, 2 after a usage error, which it reports). */
int cli_parse(const cli_command *cmd, int argc, char **argv, cli_args *args);
void cli_command_help(const cli_command *cmd, FILE *out);

/* The option's value, or NULL when not given; flags give "". */
const char *cli_get(const cli_command *cmd, const cli_args *args, const char *name);
/* A number option; 1 when given (in *value), 0 when absent, -1 after
 * reporting a bad value as a usage error. */
int cli_get_number(const cli_command *cmd, const cli_args *args, const char *name, double *value);

/* Now, for what a command stamps or dates by the clock (acquire's
 * "acquired", the field model's "today"): SOURCE_DATE_EPOCH when set, for
 * reproducible output, which must be whole seconds from 1970 to the end of
 * 9999. -1 when it is not. */
int cli_now(time_t *when);

/* "fluxcal-cli: ..." on stderr; warnings add "warning: ". */
void cli_error(const char *format, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 1, 2)))
#endif
    ;
/* "fluxcal-cli: ..." on stderr, for what a command read differently than
 * fluxcal's own form (not a warning: nothing is wrong). */
void cli_note(const char *format, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 1, 2)))
#endif
    ;
/* The note saying how a sample file was read, when that was not fluxcal's
 * own form (layout from sample_reader_describe; nothing when it is ""). */
void cli_note_layout(const char *name, const char *layout);
void cli_warning(const char *format, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 1, 2)))
#endif
    ;
int cli_usage_error(const cli_command *cmd, const char *format, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* --unit U, --unit-nT F, --columns LETTERS and --no-header, for a command
 * that reads sample files (the rules are common/samples.h's): 1 when any was
 * given, 0 when none, -1 after a usage error. *unit_name (may be NULL) gets
 * the unit's name ("uT", "counts" for --unit-nT). */
struct sample_format;
int cli_sample_format(const cli_command *cmd, const cli_args *args, struct sample_format *format,
                      const char **unit_name);

/* --threads N for a command that reads big sample files: the threads that
 * read rows (common/rows.h), by default as many as there are processors. N,
 * or -1 after a usage error. */
#define CLI_THREADS_OPTION                                                                         \
    {                                                                                              \
        "--threads", "N", "threads reading the rows (default: one per processor, at most 8)"       \
    }
int cli_threads(const cli_command *cmd, const cli_args *args);
#define CLI_SAMPLE_FORMAT_OPTIONS                                                                  \
    {"--unit", "U", "the unit of bx, by, bz and ref in the file: nT (default), uT, mG, G or T"},   \
        {"--unit-nT", "F", "raw counts: the nT in one count (instead of --unit)"},                 \
        {"--columns", "LETTERS",                                                                   \
         "the columns by position, x y z r(ef) t or _ (skip), e.g. t_xyz: instead of the "         \
         "header's names"},                                                                        \
    {                                                                                              \
        "--no-header", NULL, "the first line is data (three fields x,y,z, or say --columns)"       \
    }

/* Open an input ("-" is stdin); NULL after reporting the error. */
FILE *cli_open_input(const char *path);
void cli_close_input(FILE *fp);
/* Text inside a comment line, kept on that line: control characters are
 * written as \n, \t, \r or \xHH and a backslash as two. */
void cli_write_comment_text(FILE *fp, const char *text);
/* An output that could not be opened or committed (common/outfile.h's
 * rc and message): said, with how to replace a file that exists; returns
 * CLI_FAILURE. */
int cli_outfile_error(int rc, const char *message);
/* Throw away outputs that will not appear. */
struct outfile;
void cli_cancel_outputs(struct outfile *const *outputs, size_t count);
/* A calibration file into the record (libfluxcal-file); CLI_OK, or
 * CLI_FAILURE after saying what is wrong with it. */
struct fluxcal_calibration;
int cli_load_calibration(const char *path, struct fluxcal_calibration *calibration);

/* Whether an open stream is a directory (fopen opens those for reading). */
int cli_is_directory(FILE *fp);

/* The signals that end a command the way Ctrl-C does: SIGINT, SIGTERM,
 * SIGHUP and SIGQUIT, caught by main before any command runs and for the
 * whole run, so that no moment of a command is left to the default action
 * (which would leave a partial file). cli_stop_signal holds the last one
 * (0 for none) and blocking reads return early. A signal the caller
 * ignores stays ignored. A file size limit (SIGXFSZ) is ignored, so that
 * it is a write error the command reports. */
extern volatile sig_atomic_t cli_stop_signal;
void cli_catch_signals(void);
const char *cli_signal_name(int signo);

#endif
