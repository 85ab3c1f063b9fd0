/* cli.c: what the commands share (docs/cli.md, "Parameters"): messages, the one option parser,
 * loading the arm with its --set overrides, angles, inputs and units. */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

static int vfail(int status, const char *fmt, va_list ap)
{
    fputs("flexid: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    return status;
}

int cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int st = vfail(EXIT_USAGE, fmt, ap);
    va_end(ap);
    return st;
}

int cli_fail(int status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(status, fmt, ap);
    va_end(ap);
    return status;
}

void cli_print_version(FILE *fp) { fprintf(fp, "flexid %s (model library %s)\n", FLEX_VERSION, flex_version()); }

/* quoted when it is recorded: getopt_long reorders argv afterwards */
static char command_line[8192];

void cli_set_command_line(int argc, char **argv)
{
    size_t at = 0, len = sizeof command_line;
    command_line[0] = '\0';
    for (int i = 0; i < argc && at + 4 < len; i++) {
        const char *a = argv[i];
        /* quoted only when the shell would otherwise split or expand it */
        int plain = *a != '\0' && strspn(a, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=.,/:@%") == strlen(a);
        if (i) command_line[at++] = ' ';
        if (plain) at += (size_t)snprintf(command_line + at, len - at, "%s", a);
        else {
            command_line[at++] = '\'';
            for (; *a && at + 6 < len; a++) {
                if (*a == '\'') { memcpy(command_line + at, "'\\''", 4); at += 4; }
                else command_line[at++] = *a;
            }
            command_line[at++] = '\'';
        }
        if (at >= len) at = len - 1;
        command_line[at] = '\0';
    }
}

void cli_command_line(char *buf, size_t len) { snprintf(buf, len, "%s", command_line); }

/* ---------------------------------------------------------------- options */

static const struct {
    unsigned bit;
    struct option opt;
} common_options[] = {
    { CO_ARM, { "arm", required_argument, NULL, OPT_ARM } },
    { CO_ARM, { "params-in", required_argument, NULL, OPT_PARAMS_IN } },
    { CO_SET, { "set", required_argument, NULL, OPT_SET } },
    { CO_AT, { "at", required_argument, NULL, OPT_AT } },
    { CO_CONFIGS, { "configs", required_argument, NULL, OPT_CONFIGS } },
    { CO_LOCK, { "lock", required_argument, NULL, OPT_LOCK } },
    { CO_UNIT, { "unit", required_argument, NULL, OPT_UNIT } },
    { CO_FORMAT, { "format", required_argument, NULL, OPT_FORMAT } },
    { CO_THREADS, { "threads", required_argument, NULL, OPT_COMMON_THREADS } },
};
enum { NCOMMON = sizeof common_options / sizeof common_options[0], MAX_OPTIONS = 64 };

static int common_option(cli_model_opts *o, int id, const char *arg)
{
    switch (id) {
    case OPT_ARM: o->arm_path = arg; return 0;
    case OPT_PARAMS_IN: o->params_in = arg; return 0;
    case OPT_SET:
        if (o->nsets == CLI_MAX_SETS) return cli_error("more than %d --set options", CLI_MAX_SETS);
        o->sets[o->nsets++] = arg;
        return 0;
    case OPT_AT: o->at = arg; return 0;
    case OPT_CONFIGS: o->configs = arg; return 0;
    case OPT_LOCK: o->lock = arg; return 0;
    case OPT_UNIT:
        if (ident_unit_parse(arg, &o->unit)) return cli_error("--unit %s: expected norm, Hz or rad/s", arg);
        o->unit_given = 1;
        return 0;
    case OPT_FORMAT:
        if (strcmp(arg, "table") && strcmp(arg, "csv")) return cli_error("--format %s: expected table or csv", arg);
        o->csv = strcmp(arg, "csv") == 0;
        return 0;
    case OPT_COMMON_THREADS: {
        long v;
        if (cli_parse_long("--threads", arg, 1, 64, &v)) return EXIT_USAGE;
        o->threads = (int)v;
        return 0;
    }
    }
    return EXIT_USAGE;
}

int cli_parse(int argc, char **argv, const cli_command *cmd, cli_model_opts *o, void *ctx, int *first)
{
    struct option table[MAX_OPTIONS + 1];
    int n = 0;
    memset(o, 0, sizeof *o);
    o->unit = IDENT_UNIT_NORM;
    for (int i = 0; i < NCOMMON; i++)
        if (cmd->common & common_options[i].bit) table[n++] = common_options[i].opt;
    table[n++] = (struct option){ "help", no_argument, NULL, OPT_HELP };
    for (const struct option *p = cmd->options; p && p->name && n < MAX_OPTIONS; p++) table[n++] = *p;
    table[n] = (struct option){ NULL, 0, NULL, 0 };
    opterr = 0;
    optind = 0;   /* 0, not 1: getopt forgets a half-scanned argument of an earlier parse (fuzzing, tests) */
    int c;
    while ((c = getopt_long(argc, argv, "", table, NULL)) != -1) {
        int st;
        if (c == OPT_HELP) {
            fputs(cmd->usage, stdout);
            return fflush(stdout) == 0 && !ferror(stdout) ? EXIT_OK : cli_error("writing the help failed");
        }
        if (c == '?' || c == ':') {
            cli_error("%s: unknown or incomplete option %s", cmd->name, argv[optind - 1]);
            fputs(cmd->usage, stderr);
            return EXIT_USAGE;
        }
        st = (c >= OPT_ARM && c < OPT_HELP) || c == OPT_COMMON_THREADS ? common_option(o, c, optarg)
                                                                      : cmd->handle(ctx, c, optarg);
        if (st) return st;
    }
    int nargs = argc - optind;
    if (nargs < cmd->min_args || nargs > cmd->max_args) {
        if (cmd->max_args == 0) return cli_error("%s: unexpected argument \"%s\"", cmd->name, argv[optind]);
        return cli_error("%s: expected %s (see flexid %s --help)", cmd->name,
                         cmd->min_args == cmd->max_args ? "one input file" : "an input file", cmd->name);
    }
    *first = optind;
    return -1;
}

/* ---------------------------------------------------------------- the arm */

static char *read_file(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    if (!fp) return NULL;
    size_t cap = 1 << 14, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n, fp);
        if (n < cap) break;
        if (cap >= (size_t)1 << 26) { free(buf); buf = NULL; errno = EFBIG; break; }
        char *nb = realloc(buf, cap *= 2);
        if (!nb) free(buf);
        buf = nb;
    }
    int bad = buf && ferror(fp);
    int saved = errno;
    fclose(fp);
    if (bad) { free(buf); errno = saved ? saved : EIO; return NULL; }
    if (buf) buf[n] = '\0';   /* n < cap: the loop ends on a short read */
    *len = n;
    return buf;
}

/* One NAME=VALUE into (index, value); 0 ok, -1 with "NAME=VALUE: why" in err. */
static int parse_set(const flex_arm *arm, const char *assignment, int *index, double *value, char *err, size_t errlen)
{
    const char *eq = strchr(assignment, '=');
    char name[64];
    if (!eq || eq == assignment || (size_t)(eq - assignment) >= sizeof name) {
        snprintf(err, errlen, "%s: expected NAME=VALUE", assignment);
        return -1;
    }
    memcpy(name, assignment, (size_t)(eq - assignment));
    name[eq - assignment] = '\0';
    if (fio_parse_double(eq + 1, value)) {
        snprintf(err, errlen, "%s: \"%s\" is not a finite number", assignment, eq + 1);
        return -1;
    }
    if ((*index = flex_arm_param_index(arm, name)) < 0) {
        flex_arm *probe = flex_arm_copy(arm);   /* for the model's message listing the names */
        flex_arm_set(probe, name, *value);
        snprintf(err, errlen, "%s: %s", assignment, probe ? flex_arm_errmsg(probe) : "out of memory");
        flex_arm_free(probe);
        return -1;
    }
    return 0;
}

flex_arm *cli_load_arm_with(const cli_model_opts *o, int nextra, const char *const *extra, const char *const *where)
{
    flex_arm *arm = flex_arm_new();
    if (!arm) { cli_error("out of memory"); return NULL; }
    flex_status st;
    if (o->arm_path) {
        size_t len = 0;
        char *text = read_file(o->arm_path, &len);
        if (!text) {
            cli_error("%s: %s", o->arm_path, strerror(errno));
            flex_arm_free(arm);
            return NULL;
        }
        st = flex_arm_read(arm, text, len, o->arm_path);
        free(text);
    } else {
        st = flex_arm_read_reference(arm);
    }
    if (st) {
        cli_error("%s", flex_arm_errmsg(arm));
        flex_arm_free(arm);
        return NULL;
    }
    /* every assignment first, then one check: values that only together make a physical arm
     * are accepted whatever their order; a parameters file first, then a spec's sets, --set last */
    enum { MAXN = FLEX_MAX_PARAMS + FIO_SPEC_MAX_SETS + CLI_MAX_SETS };
    static char pname[FLEX_MAX_PARAMS][FIO_NAMELEN];
    double pval[FLEX_MAX_PARAMS];
    int np = 0, n = 0, index[MAXN];
    double value[MAXN];
    char err[FIO_ERRLEN + FLEX_ERRLEN];
    if (o->params_in && fio_read_params(o->params_in, FLEX_MAX_PARAMS, pname, pval, &np, err)) {
        cli_error("--params-in %s", err);
        flex_arm_free(arm);
        return NULL;
    }
    for (int i = 0; i < np; i++) {
        if ((index[n] = flex_arm_param_index(arm, pname[i])) < 0) {
            cli_error("--params-in %s: the arm has no parameter %s", o->params_in, pname[i]);
            flex_arm_free(arm);
            return NULL;
        }
        value[n++] = pval[i];
    }
    int first_set = n;
    for (int i = 0; i < nextra + o->nsets; i++, n++) {
        const char *a = i < nextra ? extra[i] : o->sets[i - nextra];
        if (parse_set(arm, a, &index[n], &value[n], err, sizeof err)) {
            if (i < nextra) cli_error("%s: set %s", where[i], err);
            else cli_error("--set %s", err);
            flex_arm_free(arm);
            return NULL;
        }
    }
    if (n > 0 && flex_arm_set_values(arm, n, index, value) != FLEX_OK) {
        /* name the assignment after which the arm is no longer physical */
        int k = 1;
        while (k < n && flex_arm_set_values(arm, k, index, value) == FLEX_OK) k++;
        flex_arm_set_values(arm, k, index, value);   /* for its message */
        int i = k - 1 - first_set;
        if (i < 0) cli_error("--params-in %s: %s", o->params_in, flex_arm_errmsg(arm));
        else if (i < nextra) cli_error("%s: set %s: %s", where[i], extra[i], flex_arm_errmsg(arm));
        else cli_error("--set %s: %s", o->sets[i - nextra], flex_arm_errmsg(arm));
        flex_arm_free(arm);
        return NULL;
    }
    return arm;
}

flex_arm *cli_load_arm(const cli_model_opts *o) { return cli_load_arm_with(o, 0, NULL, NULL); }

char *cli_arm_text(const cli_model_opts *o)
{
    size_t len;
    if (!o->arm_path) {
        const char *ref = flex_reference_text();
        char *t = malloc(strlen(ref) + 1);
        if (t) memcpy(t, ref, strlen(ref) + 1);
        else cli_error("out of memory");
        return t;
    }
    char *t = read_file(o->arm_path, &len);
    if (!t) cli_error("%s: %s", o->arm_path, strerror(errno));
    return t;
}

/* ---------------------------------------------------------------- values */

int cli_parse_angles(const char *s, int njoints, double *deg, char *err, size_t errlen)
{
    int k = 0;
    const char *p = s;
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t n = comma ? (size_t)(comma - p) : strlen(p);
        char tok[64];
        if (k == njoints) {
            snprintf(err, errlen, "\"%s\": expected %d angles (degrees, comma-separated) for a %d-joint arm",
                     s, njoints, njoints);
            return -1;
        }
        if (n >= sizeof tok) {
            snprintf(err, errlen, "\"%.40s...\": angle %d is longer than %d characters", s, k + 1, (int)sizeof tok - 1);
            return -1;
        }
        memcpy(tok, p, n);
        tok[n] = '\0';
        if (fio_parse_angle(tok, &deg[k])) {
            snprintf(err, errlen, "\"%s\": angle %d \"%s\" is not a finite number of degrees (at most 1e9)", s, k + 1, tok);
            return -1;
        }
        k++;
        if (!comma) break;
        p = comma + 1;
    }
    if (k != njoints) {
        snprintf(err, errlen, "\"%s\": expected %d angles (degrees, comma-separated) for a %d-joint arm",
                 s, njoints, njoints);
        return -1;
    }
    return 0;
}

int cli_parse_input(const char *s, int njoints, int *joint, char *err, size_t errlen)
{
    char *end = NULL;
    long j = strncmp(s, "tau", 3) == 0 && s[3] ? strtol(s + 3, &end, 10) : 0;
    if (j < 1 || j > njoints || !end || *end) {
        snprintf(err, errlen, "%.40s: expected tau1 ... tau%d", s, njoints);
        return -1;
    }
    *joint = (int)j;
    return 0;
}

int cli_parse_long(const char *opt, const char *s, long lo, long hi, long *v)
{
    char *end;
    errno = 0;
    long x = strtol(s, &end, 10);
    if (!*s || *end || errno || x < lo || x > hi) return cli_error("%s %s: an integer from %ld to %ld", opt, s, lo, hi);
    *v = x;
    return 0;
}

int cli_ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && strcmp(s + n - k, suffix) == 0;
}

int cli_parse_report(const char *s, const char **path)
{
    if (!cli_ends_with(s, ".html")) return cli_error("--report %s: a report file must end in .html", s);
    *path = s;
    return 0;
}

int cli_parse_loss(const char *s, ident_loss *loss)
{
    if (ident_loss_parse(s, loss)) return cli_error("--loss %s: l2, soft_l1, huber or cauchy", s);
    return 0;
}

int cli_parse_loss_scale(const char *s, double *scale)
{
    if (fio_parse_double(s, scale) || !(*scale > 0)) return cli_error("--loss-scale %s: a positive relative residual", s);
    return 0;
}

int cli_parse_cost(const char *opt, const char *s, double *cost)
{
    if (fio_parse_double(s, cost) || !(*cost >= 0)) return cli_error("%s %s: a number >= 0", opt, s);
    return 0;
}

int cli_parse_db(const char *opt, const char *s, int above_zero, double *db)
{
    if (fio_parse_double(s, db) || !(*db >= 0) || *db > 400 || (above_zero && !(*db > 0)))
        return cli_error("%s %s: a number of dB, %s400", opt, s, above_zero ? "above 0, at most " : "0 to ");
    return 0;
}

double cli_unit_factor(const cli_model_opts *o, const flex_arm *arm)
{
    return ident_unit_factor(o->unit, flex_arm_omega(arm));
}

const char *cli_unit_label(const cli_model_opts *o)
{
    return o->unit == IDENT_UNIT_NORM ? "normalized, x omega" : ident_unit_name(o->unit);
}

int cli_response_band(const char *cmd, const cli_model_opts *o, const flex_ws *ws, double from, double to,
                      double *w0, double *w1)
{
    /* the limits of flex_frf; slack above the rounding of a %g-printed limit (5e-6) */
    static const double lo = 1e-100, hi = 1e100, slack = 1e-5;
    double unit = cli_unit_factor(o, flex_ws_arm(ws)), d0, d1;
    ident_default_band(ws, &d0, &d1);
    *w0 = from > 0 ? from / unit : d0;
    *w1 = to > 0 ? to / unit : d1;
    /* a limit given in another unit comes back a rounding away from itself */
    if (*w0 < lo && *w0 >= lo * (1 - slack)) *w0 = lo;
    if (*w1 > hi && *w1 <= hi * (1 + slack)) *w1 = hi;
    if (!(*w0 < *w1)) return cli_error("%s: --from must be below --to (default band %g to %g %s)", cmd, d0 * unit, d1 * unit,
                                       ident_unit_name(o->unit));
    if (!(*w0 >= lo && *w1 <= hi))
        return cli_error("%s: --from and --to must lie from %g to %g %s (1e-100 to 1e100 model units)", cmd, lo * unit,
                         hi * unit, ident_unit_name(o->unit));
    return 0;
}
