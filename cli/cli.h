/* cli.h: what the flexid commands share (docs/cli.md): messages and exit statuses, the option
 * parser every command runs (common model options, its own options, --help), the arm with its
 * --set overrides, angles, inputs and units. Exit statuses of the interface: 0 ok, 1 a
 * computation that failed, 2 bad usage or input. */
#ifndef CLI_H
#define CLI_H

#include "fio.h"

#include <getopt.h>
#include <stdio.h>

enum { EXIT_OK = 0, EXIT_COMPUTE = 1, EXIT_USAGE = 2 };

/* "flexid: ..." on stderr; cli_error returns EXIT_USAGE, cli_fail the status it is given. */
int cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
int cli_fail(int status, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ---------------------------------------------------------------- options */

/* Options common to the model commands, and which of them a command takes. */
enum {
    CO_ARM = 1 << 0, CO_SET = 1 << 1, CO_AT = 1 << 2, CO_CONFIGS = 1 << 3, CO_LOCK = 1 << 4,
    CO_UNIT = 1 << 5, CO_FORMAT = 1 << 6, CO_THREADS = 1 << 7
};
enum { OPT_ARM = 1000, OPT_SET, OPT_AT, OPT_CONFIGS, OPT_LOCK, OPT_UNIT, OPT_FORMAT, OPT_PARAMS_IN, OPT_HELP };
/* --threads of the commands that take CO_THREADS (fit and compare parse their own) */
enum { OPT_COMMON_THREADS = 1100 };
enum { CLI_MAX_SETS = 64 };

typedef struct {
    const char *arm_path;              /* --arm, NULL: built-in reference arm */
    const char *params_in;             /* --params-in (every command with --arm takes it) */
    const char *sets[CLI_MAX_SETS];    /* --set NAME=VALUE, in order */
    int nsets;
    const char *at;                    /* --at */
    const char *configs;               /* --configs */
    const char *lock;                  /* --lock */
    ident_unit unit;                   /* --unit */
    int unit_given;
    int csv;                           /* --format csv */
    int threads;                       /* --threads, 0: not given (one per core) */
} cli_model_opts;

/* A command's options: the common ones it takes (CO_ bits), its own long options (ids from
 * 2000, NULL-terminated) and the handler for them, which returns 0, or an exit status after a
 * message; nargs positional arguments, between min_args and max_args. */
typedef struct {
    const char *name;
    const char *usage;
    unsigned common;
    const struct option *options;
    int (*handle)(void *ctx, int id, const char *arg);
    int min_args, max_args;
} cli_command;

/* Parse argv for cmd into o (and ctx through the handler). Returns -1 to go on, with the
 * positional arguments at argv[*first] .. argv[argc - 1]; otherwise the exit status to return
 * (0 after --help). */
int cli_parse(int argc, char **argv, const cli_command *cmd, cli_model_opts *o, void *ctx, int *first);

/* ---------------------------------------------------------------- the arm */

/* Load the arm (--arm or the reference) and apply --params-in, extra (a spec's set lines, named
 * by where[] in messages) and every --set at once, later ones winning, so their order does not
 * matter otherwise; NULL after a message. */
flex_arm *cli_load_arm(const cli_model_opts *o);
flex_arm *cli_load_arm_with(const cli_model_opts *o, int nextra, const char *const *extra, const char *const *where);
/* The description text of the arm o names (the --arm file, or the reference arm's), for
 * writing a calibrated copy; NULL after a message. The caller frees it. */
char *cli_arm_text(const cli_model_opts *o);

/* ---------------------------------------------------------------- values */

/* Parse "A,B,C" into njoints angles in degrees; 0 ok, -1 with a message in err. */
int cli_parse_angles(const char *s, int njoints, double *deg, char *err, size_t errlen);
/* "tauJ" into the joint number J (1..njoints); 0 ok, -1 with a message. */
int cli_parse_input(const char *s, int njoints, int *joint, char *err, size_t errlen);
/* An integer option from lo to hi; 0 ok, else EXIT_USAGE after a message naming opt. */
int cli_parse_long(const char *opt, const char *s, long lo, long hi, long *v);
/* Does s end in suffix? */
int cli_ends_with(const char *s, const char *suffix);
/* Options several commands take, one parser each so that each has one range and one message;
 * 0 ok, else EXIT_USAGE after a message naming the option. */
int cli_parse_report(const char *s, const char **path);   /* --report: a file name ending in .html */
int cli_parse_loss(const char *s, ident_loss *loss);      /* --loss: l2, soft_l1, huber, cauchy */
int cli_parse_loss_scale(const char *s, double *scale);   /* --loss-scale: above 0 */
int cli_parse_cost(const char *opt, const char *s, double *cost);   /* --unpaired-cost, --missed-cost: >= 0 */
/* --prominence (above 0), --visible-db, --clear-db (0 or more): dB, at most 400 */
int cli_parse_db(const char *opt, const char *s, int above_zero, double *db);
/* Multiplier from model frequency units to --unit, and the unit's label ("Hz"). */
double cli_unit_factor(const cli_model_opts *o, const flex_arm *arm);
const char *cli_unit_label(const cli_model_opts *o);
/* The band of a frequency response in model units: --from/--to (from, to in --unit; 0 = not
 * given) or the default band around the modes of ws's last evaluation, within the model's
 * 1e-100 to 1e100 (flex_frf; a value within 1e-5 of a limit is taken as the limit). 0 ok, else
 * EXIT_USAGE after a message naming cmd. */
int cli_response_band(const char *cmd, const cli_model_opts *o, const flex_ws *ws, double from, double to,
                      double *w0, double *w1);
/* Degrees to radians. */
static inline double cli_rad(double deg) { return deg * FLEX_DEG; }

/* The program's version line ("flexid 0.3.0"). */
void cli_print_version(FILE *fp);

/* The command line as it was typed (main records it), shell-quoted into buf, for the reports
 * that say how to make them again. */
void cli_set_command_line(int argc, char **argv);
void cli_command_line(char *buf, size_t len);

#endif
