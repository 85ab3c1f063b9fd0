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
    "                  [--threads N]\n"
    "\n"
    "One frequency per configuration of an N x N' grid of joints 2 and 3 (degrees; the other\n"
    "joints from --at, default 0): the lowest flexible mode (default), the K-th flexible mode\n"
    "(--mode K), counted within --family if given, or the mode with track ID (--track; ids as\n"
    "`flexid sweep` gives them at the grid's first point, followed by shape across the grid).\n"
    "FROM and TO are different angles of at most 1e9 degrees, N from 2 to 2000.\n"
    "CSV columns: theta2_deg,theta3_deg,freq (empty where the mode does not exist).\n"
    "--threads N spreads the grid over N threads (default: one per core); the output is the\n"
    "same whatever N.\n";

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

/* The grid in blocks of contiguous th2 rows, taken by the workers in turn (--threads). With
 * --track the column along th2 (at the first th3) is followed once by this thread, which keeps
 * the tracker's state where each block begins; the worker that takes a block replays the
 * column from there and branches its rows from it, exactly as one thread would. */
enum { MAP_BLOCKS_PER_THREAD = 4, MAP_MAX_BLOCKS = IDENT_MAX_THREADS };
typedef struct {
    const double *x, *y;
    long n2, n3, mode, track;
    char family;
    double unit;
    const double *deg0;          /* the other joints' angles */
    int nj;
    unsigned want;
    double *z;
    int threads, nblocks, col_limit;   /* col_limit: rows whose column point was tracked */
    flex_ws *ws[IDENT_MAX_THREADS];    /* per thread */
    flex_tracker *col[IDENT_MAX_THREADS], *row[IDENT_MAX_THREADS];
    flex_tracker *start[MAP_MAX_BLOCKS];   /* per block: the column's state at its first row */
    long fail_i[MAP_MAX_BLOCKS], fail_j[MAP_MAX_BLOCKS];
    int fail_track[MAP_MAX_BLOCKS];
    char err[MAP_MAX_BLOCKS][FLEX_ERRLEN];
    int csv;
    fio_text text[MAP_MAX_BLOCKS];
} map_job;

static int eval_cell(flex_ws *ws, const map_job *job, long i, long j)
{
    double deg[FLEX_MAX_JOINTS], th[FLEX_MAX_JOINTS];
    memcpy(deg, job->deg0, (size_t)job->nj * sizeof *deg);
    deg[1] = job->x[i];
    deg[2] = job->y[j];
    for (int k = 0; k < job->nj; k++) th[k] = cli_rad(deg[k]);
    return flex_eval(ws, th, job->want) != FLEX_OK;
}

static void map_block(void *ctx, int b, int t)
{
    map_job *job = ctx;
    int lo, hi, ids[FLEX_MAX_COORDS];
    ident_share((int)job->n2, job->nblocks, b, &lo, &hi);
    if (hi > job->col_limit) hi = job->col_limit;
    flex_ws *ws = job->ws[t];
    job->fail_i[b] = -1;
    if (job->track && lo < hi) flex_tracker_copy(job->col[t], job->start[b]);
    for (long i = lo; i < hi; i++)
        for (long j = 0; j < job->n3; j++) {
            int bad = eval_cell(ws, job, i, j), tbad = 0;
            /* the column carries the ids down th2; each row branches from it */
            if (!bad && job->track)
                tbad = j == 0 ? flex_tracker_step(job->col[t], ws, ids) || flex_tracker_copy(job->row[t], job->col[t])
                              : flex_tracker_step(job->row[t], ws, ids);
            if (bad || tbad) {
                job->fail_i[b] = i;
                job->fail_j[b] = j;
                job->fail_track[b] = !bad;
                snprintf(job->err[b], sizeof job->err[b], "%s", flex_ws_errmsg(ws));
                return;
            }
            job->z[i + job->n2 * j] = pick(ws, job->mode, job->track, ids, job->family) * job->unit;
        }
}

/* Evaluate the grid into job->z; EXIT_OK, or the failure of the first failing cell in row order
 * after a message. */
static int map_run(map_job *job, const flex_arm *arm, unsigned locks)
{
    int ids[FLEX_MAX_COORDS], rc = EXIT_OK;
    long col_fail = -1;
    for (int t = 0; t < job->threads; t++) {
        if (!(job->ws[t] = flex_ws_new(arm))) return cli_error("out of memory");
        if (flex_ws_set_locks(job->ws[t], locks) != FLEX_OK) return cli_error("%s", flex_ws_errmsg(job->ws[t]));
        if (job->track && (!(job->col[t] = flex_tracker_new(flex_arm_ncoords(arm)))
                           || !(job->row[t] = flex_tracker_new(flex_arm_ncoords(arm)))))
            return cli_error("out of memory");
    }
    for (int b = 0; job->track && b < job->nblocks; b++)
        if (!(job->start[b] = flex_tracker_new(flex_arm_ncoords(arm)))) return cli_error("out of memory");
    job->col_limit = (int)job->n2;
    if (job->track) {   /* the column once, keeping the state where each block begins */
        flex_tracker *col = job->col[0];
        int b = 0, lo, hi;
        ident_share((int)job->n2, job->nblocks, 0, &lo, &hi);
        for (long i = 0; i < job->n2; i++) {
            while (b < job->nblocks && i == lo) {
                flex_tracker_copy(job->start[b], col);
                if (++b < job->nblocks) ident_share((int)job->n2, job->nblocks, b, &lo, &hi);
            }
            if (eval_cell(job->ws[0], job, i, 0) || flex_tracker_step(col, job->ws[0], ids)) {
                col_fail = i;   /* reported below unless a cell before it fails first */
                job->col_limit = (int)i;
                snprintf(job->err[0], sizeof job->err[0], "%s", flex_ws_errmsg(job->ws[0]));
                break;
            }
        }
    }
    char col_err[FLEX_ERRLEN];
    snprintf(col_err, sizeof col_err, "%s", job->err[0]);
    ident_run_blocks(job->threads, job->nblocks, map_block, job);
    for (int t = 0; t < job->nblocks; t++)
        if (job->fail_i[t] >= 0) {
            long i = job->fail_i[t], j = job->fail_j[t];
            if (job->fail_track[t]) return cli_fail(EXIT_COMPUTE, "th2 = %g, th3 = %g: mode tracking failed", job->x[i], job->y[j]);
            return cli_fail(EXIT_COMPUTE, "th2 = %g, th3 = %g: %s", job->x[i], job->y[j], job->err[t]);
        }
    if (col_fail >= 0) {
        if (!col_err[0]) return cli_fail(EXIT_COMPUTE, "th2 = %g, th3 = %g: mode tracking failed", job->x[col_fail], job->y[0]);
        return cli_fail(EXIT_COMPUTE, "th2 = %g, th3 = %g: %s", job->x[col_fail], job->y[0], col_err);
    }
    return rc;
}

static void map_free(map_job *job)
{
    for (int t = 0; t < IDENT_MAX_THREADS; t++) {
        flex_ws_free(job->ws[t]);
        flex_tracker_free(job->col[t]);
        flex_tracker_free(job->row[t]);
    }
    for (int b = 0; b < MAP_MAX_BLOCKS; b++) {
        flex_tracker_free(job->start[b]);
        fio_text_free(&job->text[b]);
    }
}

int map_grid(const flex_arm *arm, const map_what *w, double *deg, long n2, const double *x, long n3, const double *y,
             double unit, double *z)
{
    map_job *job = calloc(1, sizeof *job);   /* large: per-block messages */
    if (!job) return cli_error("out of memory");
    *job = (map_job){ .x = x, .y = y, .n2 = n2, .n3 = n3, .mode = w->mode, .track = w->track, .family = w->family,
                      .unit = unit, .deg0 = deg, .nj = flex_arm_njoints(arm), .want = w->track ? FLEX_WANT_SHAPES : 0,
                      .z = z, .threads = w->threads > 0 ? w->threads : ident_default_threads() };
    if (job->threads > n2) job->threads = (int)n2;
    job->nblocks = MAP_BLOCKS_PER_THREAD * job->threads;
    if (job->nblocks > MAP_MAX_BLOCKS) job->nblocks = MAP_MAX_BLOCKS;
    if (job->nblocks > n2) job->nblocks = (int)n2;
    int rc = map_run(job, arm, w->locks);
    map_free(job);
    free(job);
    return rc;
}

/* The rows of the map, formatted in blocks of th2 rows over the threads, written in order. */
typedef struct {
    const double *x, *y, *z;
    long n2, n3;
    int csv, nblocks;
    fio_text text[MAP_MAX_BLOCKS];
} map_print;

static void map_format(void *ctx, int b, int t)
{
    (void)t;
    map_print *job = ctx;
    int lo, hi;
    ident_share((int)job->n2, job->nblocks, b, &lo, &hi);
    fio_text *out = &job->text[b];
    for (long i = lo; i < hi; i++)
        for (long j = 0; j < job->n3; j++) {
            double v = job->z[i + job->n2 * j];
            if (job->csv) {
                fio_text_g(out, job->x[i], 10);
                fio_text_char(out, ',');
                fio_text_g(out, job->y[j], 10);
                fio_text_char(out, ',');
                if (isfinite(v)) fio_text_g(out, v, 10);
            } else {
                fio_text_f(out, job->x[i], 10, 4);
                fio_text_char(out, ' ');
                fio_text_f(out, job->y[j], 10, 4);
                fio_text_char(out, ' ');
                if (isfinite(v)) fio_text_f(out, v, 14, 6);
                else fio_text_pad(out, "-", 14);
            }
            fio_text_char(out, '\n');
        }
}

static int map_write(const double *x, long n2, const double *y, long n3, const double *z, int csv, int threads)
{
    map_print *job = calloc(1, sizeof *job);
    if (!job) return cli_error("out of memory");
    *job = (map_print){ .x = x, .y = y, .z = z, .n2 = n2, .n3 = n3, .csv = csv };
    if (threads < 1) threads = ident_default_threads();
    job->nblocks = MAP_BLOCKS_PER_THREAD * threads;
    if (job->nblocks > MAP_MAX_BLOCKS) job->nblocks = MAP_MAX_BLOCKS;
    if (job->nblocks > n2) job->nblocks = (int)n2;
    ident_run_blocks(threads, job->nblocks, map_format, job);
    int bad = 0;
    for (int b = 0; b < job->nblocks; b++) {
        bad = bad || fio_text_write(&job->text[b], stdout);
        fio_text_free(&job->text[b]);
    }
    free(job);
    return bad ? cli_error("writing the output failed") : EXIT_OK;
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
    static const cli_command cmd = { "map", map_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT | CO_FORMAT | CO_THREADS,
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
    map_what what = { .mode = mode, .track = track, .family = family, .threads = o.threads };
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
    if ((rc = map_write(x, n2, y, n3, z, o.csv, o.threads)) != EXIT_OK) goto done;
    rc = cli_outs_commit(outs);
done:
    cli_outs_free(outs);
    free(x);
    free(y);
    free(z);
    flex_arm_free(arm);
    return rc;
}
