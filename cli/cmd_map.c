/* cmd_map.c: `flexid map`: a workspace map, one flexible frequency over a (th2, th3) grid:
 * the lowest, the K-th, or a mode tracked by shape across the grid (a raster: along th2 at the
 * first th3, then along th3 from each of those). */
#include "cli.h"
#include "commands.h"
#include "figures.h"
#include "map.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char map_usage[] =
    "usage: flexid map [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                  --th2 FROM:TO:N --th3 FROM:TO:N\n"
    "                  [--at TH1,TH2,TH3] [--mode lowest|K | --track ID] [--family t|r]\n"
    "                  [--lock J,...] [--unit norm|Hz|rad/s] [--format table|csv] [--plot FILE]\n"
    "\n"
    "One frequency per configuration of an N x N' grid of joints 2 and 3 (degrees; the other\n"
    "joints from --at, default 0): the lowest flexible mode (default), the K-th flexible mode\n"
    "(--mode K), counted within --family if given, or the mode with track ID (--track; ids as\n"
    "`flexid sweep` gives them at the grid's first point, followed by shape across the grid).\n"
    "FROM and TO are different angles of at most 1e9 degrees, N from 2 to 2000.\n"
    "CSV columns: theta2_deg,theta3_deg,freq (empty where the mode does not exist).\n";

enum { OPT_TH2 = 2600, OPT_TH3, OPT_MODE, OPT_TRACK, OPT_FAMILY, OPT_PLOT };

static int parse_range(const char *opt, const char *s, double *a, double *b, long *n)
{
    char buf[128], *c1, *c2, *end;
    snprintf(buf, sizeof buf, "%s", s);
    c1 = strchr(buf, ':');
    c2 = c1 ? strchr(c1 + 1, ':') : NULL;
    if (!c1 || !c2) return cli_error("%s %s: expected FROM:TO:N", opt, s);
    *c1 = *c2 = '\0';
    *n = strtol(c2 + 1, &end, 10);
    if (fio_parse_angle(buf, a) || fio_parse_angle(c1 + 1, b) || *end || c2[1] == '\0' || *n < 2 || *n > 2000)
        return cli_error("%s %s: FROM and TO in degrees (at most 1e9), N from 2 to 2000", opt, s);
    /* N points at one angle are no map (and no picture: its axis would have no extent) */
    if (*a == *b) return cli_error("%s %s: FROM and TO are the same angle; give a range", opt, s);
    return 0;
}

/* "th1 = 0 deg" (the joints other than 2 and 3 as --at gives them). */
static const char *other_joints(const double *deg, int nj, char *buf, size_t len)
{
    size_t at = 0;
    buf[0] = '\0';
    for (int j = 0; j < nj && at < len; j++)
        if (j != 1 && j != 2) at += (size_t)snprintf(buf + at, len - at, "%stheta%d = %g deg", at ? ", " : "", j + 1, deg[j]);
    return buf;
}

/* The frequency the map shows at the current evaluation (NAN if there is none). */
static double pick(const flex_ws *ws, long mode, long track, const int *ids, char family)
{
    const double *f = flex_freqs(ws);
    const flex_family *fam = flex_families(ws);
    int k = 0;
    for (int m = 0; m < flex_nmodes(ws); m++) {
        if (track > 0) {
            if (ids[m] == track) return f[m];
            continue;
        }
        if (f[m] == 0 || (family && (char)fam[m] != family)) continue;
        if (++k == mode) return f[m];
    }
    return NAN;
}

int map_grid(const flex_arm *arm, const map_what *w, double *deg, long n2, const double *x, long n3, const double *y,
             double unit, double *z)
{
    int rc = EXIT_USAGE, nj = flex_arm_njoints(arm), ids[FLEX_MAX_COORDS];
    double th[FLEX_MAX_JOINTS], d2 = deg[1], d3 = deg[2];
    flex_ws *ws = flex_ws_new(arm);
    flex_tracker *col = flex_tracker_new(flex_arm_ncoords(arm)), *row = flex_tracker_new(flex_arm_ncoords(arm));
    if (!ws || !col || !row) { cli_error("out of memory"); goto done; }
    if (flex_ws_set_locks(ws, w->locks) != FLEX_OK) { cli_error("%s", flex_ws_errmsg(ws)); goto done; }
    unsigned want = w->track ? FLEX_WANT_SHAPES : 0;
    for (long i = 0; i < n2; i++)
        for (long j = 0; j < n3; j++) {
            deg[1] = x[i];
            deg[2] = y[j];
            for (int k = 0; k < nj; k++) th[k] = cli_rad(deg[k]);
            if (flex_eval(ws, th, want) != FLEX_OK) {
                rc = cli_fail(EXIT_COMPUTE, "th2 = %g, th3 = %g: %s", x[i], y[j], flex_ws_errmsg(ws));
                goto done;
            }
            /* the column carries the ids down th2; each row branches from it */
            if (w->track && (j == 0 ? flex_tracker_step(col, ws, ids) || flex_tracker_copy(row, col)
                                    : flex_tracker_step(row, ws, ids))) {
                rc = cli_fail(EXIT_COMPUTE, "th2 = %g, th3 = %g: mode tracking failed", x[i], y[j]);
                goto done;
            }
            z[i + n2 * j] = pick(ws, w->mode, w->track, ids, w->family) * unit;
        }
    rc = EXIT_OK;
done:
    deg[1] = d2;
    deg[2] = d3;
    flex_tracker_free(col);
    flex_tracker_free(row);
    flex_ws_free(ws);
    return rc;
}

void map_title(const map_what *w, const double *deg, int njoints, char *buf, size_t len)
{
    char what[96], lk[96], at[160];
    if (w->track) snprintf(what, sizeof what, "Mode with track id %ld (followed by shape)", w->track);
    else if (w->mode == 1) snprintf(what, sizeof what, "Lowest flexible mode");
    else snprintf(what, sizeof what, "Flexible mode %ld", w->mode);
    fig_locks_words(w->locks, njoints, lk, sizeof lk);
    other_joints(deg, njoints, at, sizeof at);
    snprintf(buf, len, "%s (%s) over theta2, theta3; %s%s%s", what,
             w->track ? "either family" : w->family == 't' ? "tangential family" : w->family == 'r' ? "radial family"
                                                                                          : "both families",
             at, at[0] ? ", " : "", lk);
}

typedef struct {
    const char *plot, *r2, *r3;
    long mode, track;
    char family;
} map_args;

static int map_option(void *ctx, int id, const char *arg)
{
    map_args *a = ctx;
    char err[FIO_ERRLEN], *end = NULL;
    switch (id) {
    case OPT_TH2: a->r2 = arg; return 0;
    case OPT_TH3: a->r3 = arg; return 0;
    case OPT_MODE:
        a->mode = strcmp(arg, "lowest") == 0 ? 1 : strtol(arg, &end, 10);
        if ((end && *end) || a->mode < 1 || a->mode > FLEX_MAX_COORDS)
            return cli_error("--mode %s: lowest or a flexible mode number from 1", arg);
        return 0;
    case OPT_TRACK: return cli_parse_long("--track", arg, 1, 100000, &a->track);
    case OPT_FAMILY:
        if (strcmp(arg, "t") && strcmp(arg, "r")) return cli_error("--family %s: t or r", arg);
        a->family = arg[0];
        return 0;
    case OPT_PLOT:
        if (plot_check_path(arg, err, sizeof err)) return cli_error("--plot %s", err);
        a->plot = arg;
        return 0;
    }
    return EXIT_USAGE;
}

int cmd_map(int argc, char **argv)
{
    static const struct option options[] = {
        { "th2", required_argument, NULL, OPT_TH2 }, { "th3", required_argument, NULL, OPT_TH3 },
        { "mode", required_argument, NULL, OPT_MODE }, { "track", required_argument, NULL, OPT_TRACK },
        { "family", required_argument, NULL, OPT_FAMILY }, { "plot", required_argument, NULL, OPT_PLOT },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "map", map_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT | CO_FORMAT,
                                     options, map_option, 0, 0 };
    cli_model_opts o;
    map_args ma = { .mode = 1 };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &ma, &first);
    if (pr >= 0) return pr;
    const char *plot = ma.plot, *r2 = ma.r2, *r3 = ma.r3;
    long mode = ma.mode, track = ma.track;
    char family = ma.family, err[FIO_ERRLEN];
    if (!r2 || !r3) return cli_error("map: --th2 FROM:TO:N and --th3 FROM:TO:N are required");
    double a2, b2, a3, b3;
    long n2, n3;
    if (parse_range("--th2", r2, &a2, &b2, &n2) || parse_range("--th3", r3, &a3, &b3, &n3)) return EXIT_USAGE;
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_USAGE, nj = flex_arm_njoints(arm);
    double deg[FLEX_MAX_JOINTS] = { 0 }, *x = NULL, *y = NULL, *z = NULL;
    map_what what = { .mode = mode, .track = track, .family = family };
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, &o);
    cli_out *picture = cli_outs_add(outs, "--plot", plot, CLI_OUT_NAMED);
    if (cli_outs_open(outs)) goto done;
    if (nj < 3) { cli_error("map: the arm has %d joints; the map varies joints 2 and 3", nj); goto done; }
    if (o.at && cli_parse_angles(o.at, nj, deg, err, sizeof err)) { cli_error("--at %s", err); goto done; }
    if (o.lock && fio_parse_locks(o.lock, nj, &what.locks, err, sizeof err)) { cli_error("--lock %s", err); goto done; }
    double unit = cli_unit_factor(&o, arm);
    x = malloc((size_t)n2 * sizeof *x);
    y = malloc((size_t)n3 * sizeof *y);
    z = malloc((size_t)n2 * (size_t)n3 * sizeof *z);
    if (!x || !y || !z) { cli_error("out of memory"); goto done; }
    for (long i = 0; i < n2; i++) x[i] = a2 + (b2 - a2) * (double)i / (double)(n2 - 1);
    for (long j = 0; j < n3; j++) y[j] = a3 + (b3 - a3) * (double)j / (double)(n3 - 1);
    if ((rc = map_grid(arm, &what, deg, n2, x, n3, y, unit, z)) != EXIT_OK) goto done;
    rc = EXIT_USAGE;
    if (plot) {
        char title[512], zl[96];
        map_title(&what, deg, nj, title, sizeof title);
        snprintf(zl, sizeof zl, "frequency [%s]", cli_unit_label(&o));
        if (plot_map(picture, title, "theta2 [deg]", "theta3 [deg]", zl, (int)n2, (int)n3, x, y, z, err, sizeof err)) {
            cli_error("--plot %s", err);
            goto done;
        }
    }
    if (o.csv) puts("theta2_deg,theta3_deg,freq");
    else printf("%10s %10s %14s\n", "theta2", "theta3", ident_unit_name(o.unit));
    for (long i = 0; i < n2; i++)
        for (long j = 0; j < n3; j++) {
            double v = z[i + n2 * j];
            if (o.csv) {
                printf("%.10g,%.10g,", x[i], y[j]);
                if (isfinite(v)) printf("%.10g", v);
                putchar('\n');
            } else if (isfinite(v)) printf("%10.4f %10.4f %14.6f\n", x[i], y[j], v);
            else printf("%10.4f %10.4f %14s\n", x[i], y[j], "-");
        }
    rc = cli_outs_commit(outs);
done:
    cli_outs_free(outs);
    free(x);
    free(y);
    free(z);
    flex_arm_free(arm);
    return rc;
}
