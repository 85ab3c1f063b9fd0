/* cli.h: what the flexid commands share: the arm and its --set overrides, angles and locks,
 * units, messages. Exit codes of the interface: 0 ok, 1 computation failed, 2 bad input. */
#ifndef CLI_H
#define CLI_H

#include "flex.h"

#include <stdio.h>

enum { EXIT_OK = 0, EXIT_COMPUTE = 1, EXIT_USAGE = 2 };

/* Print "flexid: ..." to stderr; returns EXIT_USAGE (so `return cli_usage_error(...)`). */
int cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Options common to the model commands. */
typedef struct {
    const char *arm_path;        /* --arm, NULL: built-in reference arm */
    const char *sets[64];        /* --set NAME=VALUE, in order */
    int nsets;
    const char *at;              /* --at */
    const char *configs;         /* --configs */
    const char *lock;            /* --lock */
    double unit;                 /* factor from model frequency units (--unit) */
    const char *unit_name;
    int csv;                     /* --format csv */
} cli_model_opts;

/* Long options of cli_model_opts, for getopt_long tables: ids 1000.. */
enum { OPT_ARM = 1000, OPT_SET, OPT_AT, OPT_CONFIGS, OPT_LOCK, OPT_UNIT, OPT_FORMAT, OPT_HELP };
#define CLI_MODEL_LONGOPTS                                                   \
    { "arm", required_argument, NULL, OPT_ARM },                             \
    { "set", required_argument, NULL, OPT_SET },                             \
    { "at", required_argument, NULL, OPT_AT },                               \
    { "lock", required_argument, NULL, OPT_LOCK },                           \
    { "unit", required_argument, NULL, OPT_UNIT },                           \
    { "format", required_argument, NULL, OPT_FORMAT },                       \
    { "help", no_argument, NULL, OPT_HELP }

void cli_model_opts_init(cli_model_opts *o);
/* Handle one option of the common set: 1 taken, 0 not ours, -1 bad (message printed). */
int cli_model_option(cli_model_opts *o, int id, const char *arg);

/* Load the arm (--arm or the reference) and apply --set; NULL after printing a message. */
flex_arm *cli_load_arm(const cli_model_opts *o);

/* Apply one "NAME=VALUE" to the arm; 0 ok, -1 with "NAME=VALUE: why" in err. */
int cli_apply_set(flex_arm *arm, const char *assignment, char *err, size_t errlen);
/* Parse "A,B,C" into njoints angles in degrees; 0 ok, -1 with a message in err. */
int cli_parse_angles(const char *s, int njoints, double *deg, char *err, size_t errlen);
/* Parse a lock list ("2,3" or "2 3"; empty = none) into a bit set; 0 ok, -1 with message. */
int cli_parse_locks(const char *s, int njoints, unsigned *mask, char *err, size_t errlen);
/* Multiplier from model frequency units to --unit (1, omega or omega / 2 pi), and the axis
 * label of that unit. */
double cli_unit_factor(const cli_model_opts *o, const flex_arm *arm);
const char *cli_unit_label(const cli_model_opts *o);
/* Joint lock set as the `lock` column writes it ("2 3"). */
void cli_format_locks(unsigned mask, int njoints, char *buf, size_t len);
/* "tauJ" into the joint number J (1..njoints); 0 ok, -1 with a message. */
int cli_parse_input(const char *s, int njoints, int *joint, char *err, size_t errlen);
/* Report an option the command does not take, with its usage; returns EXIT_USAGE. */
int cli_bad_option(const char *cmd, char **argv, const char *usage);
/* The angle columns of a header: theta1_deg ... thetaN_deg (the peaks, configurations and
 * residuals files share them); print them after a first column. */
void cli_print_angle_header(FILE *fp, int njoints);
/* Columns of theta1_deg ... thetaN_deg in the header row of `in` into col[]; 0 if all are
 * there, else the number of the first joint whose column is missing. */
struct csvr_s;
int cli_angle_columns(const struct csvr_s *in, int njoints, int *col);

/* A CSV field: as it is, or quoted (libcsv's csv_fwrite) when it holds a comma, quote or
 * line break, so that an id read from a quoted field is written back as one field. */
void cli_csv_field(FILE *fp, const char *s);
/* Degrees to radians. */
static inline double cli_rad(double deg) { return deg * (3.14159265358979323846 / 180); }

/* Parse a finite number (the whole string); 0 ok, -1 not one. */
int cli_parse_double(const char *s, double *v);

#endif
