/* output.h: every file a command writes, as one set (flexid(1), "OUTPUT FILES"). The command
 * names its inputs and outputs before it starts working; cli_outs_open checks them all (no
 * output on an input, no two outputs on one file or on standard output, every target writable)
 * and opens a temporary file for each; cli_outs_commit puts them all in place, or none:
 *
 *   - a regular file (or a new one) is replaced by renaming the temporary onto it, in the
 *     directory of the file a symbolic link ends at (the link stays a link);
 *   - a device, FIFO or other file that is not a regular file is written into, never
 *     replaced, after every temporary was written completely;
 *   - "-" is standard output (written directly; for outputs that are streams).
 *
 * Until then the temporaries are registered with a handler of SIGINT, SIGTERM, SIGHUP and
 * SIGPIPE that removes them before the process dies of the signal, so none is left behind.
 * One set per process (the handler's registry is the process's). */
#ifndef CLI_OUTPUT_H
#define CLI_OUTPUT_H

#include "cli.h"

#include <stdio.h>

typedef struct cli_outs_s cli_outs;
typedef struct cli_out_s cli_out;

/* How an output is written. */
enum {
    CLI_OUT_STREAM = 0,   /* through cli_out_fp; "-" is standard output */
    CLI_OUT_NAMED = 1     /* by a library that opens a file by its name (PLplot), at cli_out_path */
};

enum { CLI_OUTS_MAX = 16, CLI_INS_MAX = 32 };

/* NULL when out of memory. */
cli_outs *cli_outs_new(void);
/* Removes every temporary not committed; NULL-safe. */
void cli_outs_free(cli_outs *s);

/* ---------------------------------------------------------------- before cli_outs_open */

/* A file the command reads, named `what` in messages ("the data file", "--arm"); an output on
 * it is refused. NULL is ignored; "-" is standard input (when that is a regular file). Before
 * cli_outs_open the input is kept and checked there (EXIT_OK); after it (inputs known only then,
 * such as a campaign's sweeps) it is checked at once, before the command reads it: EXIT_OK, or
 * EXIT_USAGE after the message. */
int cli_outs_input(cli_outs *s, const char *what, const char *path);
/* The inputs of the common options: --arm, --params-in, --configs. */
void cli_outs_model_inputs(cli_outs *s, const cli_model_opts *o);
/* What the command itself prints on standard output ("the report"), so that no output "-"
 * can mix with it; NULL (the default): nothing. */
void cli_outs_stdout(cli_outs *s, const char *what);
/* An output: `option` names it in messages ("--params-out"), path as given (kept, not
 * copied), kind CLI_OUT_STREAM or CLI_OUT_NAMED. NULL when path is NULL (no such output);
 * a set that is full fails in cli_outs_open. */
cli_out *cli_outs_add(cli_outs *s, const char *option, const char *path, int kind);

/* ---------------------------------------------------------------- writing */

/* Checks every output and opens its temporary. EXIT_OK, or EXIT_USAGE after a message naming
 * the output (and the input it would overwrite). Nothing is created when a check fails. */
int cli_outs_open(cli_outs *s);
/* Where to write (after cli_outs_open): a stream, or the name of the file to write. */
FILE *cli_out_fp(const cli_out *o);
const char *cli_out_path(const cli_out *o);
/* The output as the user named it, for messages. */
const char *cli_out_name(const cli_out *o);

/* Flushes standard output and every temporary, writes the devices and FIFOs, then renames
 * every temporary into place; when any of that fails before the renames, no file is
 * replaced. EXIT_OK, or EXIT_USAGE after "OPTION PATH: writing failed: why". */
int cli_outs_commit(cli_outs *s);

/* The signal handler's work, for a command with its own handler of one of these signals (fit's
 * first Ctrl-C stops the search; the second ends the process through this): removes the
 * registered temporaries and dies of sig. Async-signal-safe. */
void cli_out_fatal_signal(int sig);

#endif
