/* cli.c: option handling shared by the flexid commands (interface.md, "Parameters"). */
#include "cli.h"
#include "csvread.h"

#include <csv.h>
#include <getopt.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

int cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("flexid: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return EXIT_USAGE;
}

int cli_parse_double(const char *s, double *v)
{
    char *end;
    while (*s == ' ') s++;
    if (!*s) return -1;
    errno = 0;
    *v = strtod(s, &end);
    while (*end == ' ' || *end == '\r') end++;
    return end != s && *end == '\0' && errno != ERANGE && isfinite(*v) ? 0 : -1;
}

void cli_model_opts_init(cli_model_opts *o)
{
    memset(o, 0, sizeof *o);
    o->unit = 1;
    o->unit_name = "norm";
}

int cli_model_option(cli_model_opts *o, int id, const char *arg)
{
    switch (id) {
    case OPT_ARM: o->arm_path = arg; return 1;
    case OPT_SET:
        if (o->nsets == (int)(sizeof o->sets / sizeof o->sets[0])) {
            cli_error("too many --set options");
            return -1;
        }
        o->sets[o->nsets++] = arg;
        return 1;
    case OPT_AT: o->at = arg; return 1;
    case OPT_CONFIGS: o->configs = arg; return 1;
    case OPT_LOCK: o->lock = arg; return 1;
    case OPT_UNIT:
        if (strcmp(arg, "norm") && strcmp(arg, "hz") && strcmp(arg, "rad/s")) {
            cli_error("--unit %s: expected norm, hz or rad/s", arg);
            return -1;
        }
        o->unit_name = arg;
        return 1;
    case OPT_FORMAT:
        if (strcmp(arg, "table") && strcmp(arg, "csv")) {
            cli_error("--format %s: expected table or csv", arg);
            return -1;
        }
        o->csv = strcmp(arg, "csv") == 0;
        return 1;
    default: return 0;
    }
}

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
        if (!nb) { free(buf); buf = NULL; }
        buf = nb;
    }
    int bad = buf && ferror(fp);
    fclose(fp);
    if (bad) { free(buf); return NULL; }
    *len = n;
    return buf;
}

flex_arm *cli_load_arm(const cli_model_opts *o)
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
    for (int i = 0; i < o->nsets; i++) {
        char err[FLEX_ERRLEN + 64];
        if (cli_apply_set(arm, o->sets[i], err, sizeof err)) {
            cli_error("--set %s", err);
            flex_arm_free(arm);
            return NULL;
        }
    }
    return arm;
}

int cli_apply_set(flex_arm *arm, const char *assignment, char *err, size_t errlen)
{
    const char *eq = strchr(assignment, '=');
    char name[64];
    double v;
    if (!eq || eq == assignment || (size_t)(eq - assignment) >= sizeof name) {
        snprintf(err, errlen, "%s: expected NAME=VALUE", assignment);
        return -1;
    }
    memcpy(name, assignment, (size_t)(eq - assignment));
    name[eq - assignment] = '\0';
    if (cli_parse_double(eq + 1, &v)) {
        snprintf(err, errlen, "%s: \"%s\" is not a finite number", assignment, eq + 1);
        return -1;
    }
    if (flex_arm_set(arm, name, v) != FLEX_OK) {
        snprintf(err, errlen, "%s: %s", assignment, flex_arm_errmsg(arm));
        return -1;
    }
    return 0;
}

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
        if (cli_parse_double(tok, &deg[k])) {
            snprintf(err, errlen, "\"%s\": angle %d \"%s\" is not a finite number", s, k + 1, tok);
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

int cli_parse_locks(const char *s, int njoints, unsigned *mask, char *err, size_t errlen)
{
    *mask = 0;
    const char *p = s;
    while (*p) {
        while (*p == ' ' || *p == ',' || *p == '\r') p++;
        if (!*p) break;
        char *end;
        errno = 0;
        long j = strtol(p, &end, 10);
        if (end == p || errno || (*end && *end != ' ' && *end != ',' && *end != '\r')) {
            snprintf(err, errlen, "\"%s\": expected joint numbers separated by commas or spaces", s);
            return -1;
        }
        if (j < 1 || j > njoints) {
            snprintf(err, errlen, "\"%s\": joint %ld does not exist (the arm has joints 1-%d)", s, j, njoints);
            return -1;
        }
        *mask |= 1u << (j - 1);
        p = end;
    }
    return 0;
}

double cli_unit_factor(const cli_model_opts *o, const flex_arm *arm)
{
    double omega = flex_arm_omega(arm);
    if (strcmp(o->unit_name, "hz") == 0) return omega / (2 * 3.14159265358979323846);
    return strcmp(o->unit_name, "rad/s") == 0 ? omega : 1;
}

const char *cli_unit_label(const cli_model_opts *o)
{
    return strcmp(o->unit_name, "norm") == 0 ? "normalized, x omega" : o->unit_name;
}

void cli_format_locks(unsigned mask, int njoints, char *buf, size_t len)
{
    size_t k = 0;
    buf[0] = '\0';
    for (int j = 0; j < njoints && k < len; j++)
        if (mask >> j & 1u) {
            int w = snprintf(buf + k, len - k, "%s%d", k ? " " : "", j + 1);
            if (w < 0) break;
            k += (size_t)w;
        }
}

int cli_parse_input(const char *s, int njoints, int *joint, char *err, size_t errlen)
{
    char *end;
    long j = strncmp(s, "tau", 3) == 0 && s[3] ? strtol(s + 3, &end, 10) : 0;
    if (j < 1 || j > njoints || *end) {
        snprintf(err, errlen, "%s: expected tau1 ... tau%d", s, njoints);
        return -1;
    }
    *joint = (int)j;
    return 0;
}

void cli_csv_field(FILE *fp, const char *s)
{
    if (strpbrk(s, ",\"\r\n")) csv_fwrite(fp, s, strlen(s));
    else fputs(s, fp);
}

int cli_bad_option(const char *cmd, char **argv, const char *usage)
{
    cli_error("%s: unknown or incomplete option %s", cmd, argv[optind - 1]);
    fputs(usage, stderr);
    return EXIT_USAGE;
}

void cli_print_angle_header(FILE *fp, int njoints)
{
    for (int j = 0; j < njoints; j++) fprintf(fp, ",theta%d_deg", j + 1);
}

int cli_angle_columns(const csvr *in, int njoints, int *col)
{
    for (int j = 0; j < njoints; j++) {
        char name[32];
        snprintf(name, sizeof name, "theta%d_deg", j + 1);
        if ((col[j] = csvr_column(in, name)) < 0) return j + 1;
    }
    return 0;
}
