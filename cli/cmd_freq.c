/* cmd_freq.c: `flexid freq` (natural frequencies and families at configurations, docs/cli.md)
 * and `flexid sweep` (the same along an ordered path of configurations, with track ids that follow each mode's
 * shape across crossings, docs/model.md, "Frequencies and families"). */
#include "cli.h"
#include "commands.h"
#include "figures.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { OPT_FROM = 2000, OPT_TO, OPT_STEPS, OPT_PLOT };

static const char freq_usage[] =
    "usage: flexid freq [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                   (--at TH1,TH2,TH3 | --configs FILE) [--lock J[,J...]]\n"
    "                   [--unit norm|Hz|rad/s] [--format table|csv]\n"
    "\n"
    "Natural frequencies and mode families (t tangential, r radial) of the arm linearized at\n"
    "each configuration (under gravity at its static equilibrium: `flexid kin` prints the sag);\n"
    "rigid modes print 0, an unstable mode (gravity) prints minus its growth rate. A buckled\n"
    "arm (no stable equilibrium) fails with exit status 1. Angles in degrees, one per joint.\n"
    "\n"
    "  --arm FILE        arm description (docs/arm-format.md); default: the reference arm\n"
    "  --set NAME=VALUE  override a named parameter (repeatable)\n"
    "  --params-in FILE  set the parameters of a `fit --params-out` CSV (before --set)\n"
    "  --at A,B,C        one configuration\n"
    "  --configs FILE    CSV: config,theta1_deg,theta2_deg,theta3_deg[,lock] (- = stdin)\n"
    "  --lock J,...      lock joints (added to a row's lock column)\n"
    "  --unit U          norm (multiples of omega, default), Hz or rad/s\n"
    "  --format F        table (default) or csv: config,theta*_deg,mode,family,freq,\n"
    "                    mode_label,tshare (mode_label: T1, R1, flexible modes counted by\n"
    "                    family; tshare: the tangential share of the mode's kinetic energy,\n"
    "                    0..1, the family is t from 0.5 up)\n"
    "\n"
    "Locking a joint brakes its rotor: a rigid joint's angle is held (a joint without a gear,\n"
    "or with gear=inf); behind a compliant gear (finite gear=) the link side still moves on\n"
    "the gear spring.\n";

static const char sweep_usage[] =
    "usage: flexid sweep [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                    (--configs FILE | --from A,B,C --to A,B,C --steps N)\n"
    "                    [--lock J[,J...]] [--unit norm|Hz|rad/s] [--format table|csv]\n"
    "                    [--plot FILE.svg|FILE.png]\n"
    "\n"
    "Frequencies along an ordered sweep of configurations, with a track id per mode that\n"
    "follows its shape (mass-weighted MAC between neighbours, optimal assignment), so that\n"
    "crossing branches keep their ids. Output: the columns of `flexid freq` and `track`.\n"
    "`--steps N` gives N configurations from --from to --to inclusive (N >= 2).\n"
    "`--plot FILE.svg|FILE.png` draws the frequencies along the sweep, one line per track,\n"
    "coloured by family and labelled with its id (the paper's Table 2 as a picture, crossings\n"
    "visible), against the angle that moves most (or the row of --configs); rigid modes are\n"
    "not drawn.\n";

typedef struct {
    const cli_model_opts *o;
    flex_arm *arm;
    flex_ws *ws;
    flex_tracker *tracker;       /* `sweep` only */
    unsigned base_locks;
    double unit;
    int njoints, rows;
    int ids[FLEX_MAX_COORDS];
    double tshare[FLEX_MAX_COORDS];
    /* for --plot: one entry per printed mode */
    int keep, nkept, cap;
    double *kx, *kf;
    int *kid;
    char *kfam;
    double x;              /* abscissa of the current configuration */
} freq_run;

static int keep_mode(freq_run *r, double f, int id, char fam)
{
    if (r->nkept == r->cap) {
        int cap = r->cap ? 2 * r->cap : 1024;
        double *kx = realloc(r->kx, (size_t)cap * sizeof *kx);
        if (kx) r->kx = kx;
        double *kf = realloc(r->kf, (size_t)cap * sizeof *kf);
        if (kf) r->kf = kf;
        int *kid = realloc(r->kid, (size_t)cap * sizeof *kid);
        if (kid) r->kid = kid;
        char *kfam = realloc(r->kfam, (size_t)cap);
        if (kfam) r->kfam = kfam;
        if (!kx || !kf || !kid || !kfam) return -1;
        r->cap = cap;
    }
    r->kx[r->nkept] = r->x;
    r->kf[r->nkept] = f;
    r->kid[r->nkept] = id;
    r->kfam[r->nkept++] = fam;
    return 0;
}

/* The path of configurations as a picture: one line per track id, coloured by its family, its
 * id written at its end; rigid modes (exact zeros) are not drawn. */
static int plot_path(const freq_run *r, const cli_out *path, const char *title, const char *xlabel, char *err, size_t errlen)
{
    int maxid = 0, rc = -1;
    for (int i = 0; i < r->nkept; i++) maxid = r->kid[i] > maxid ? r->kid[i] : maxid;
    plot_series *series = calloc((size_t)maxid + 1, sizeof *series);
    plot_text *texts = calloc((size_t)maxid + 1, sizeof *texts);
    char (*ids)[16] = calloc((size_t)maxid + 1, sizeof *ids);
    double *xs = malloc((size_t)r->nkept * sizeof *xs), *fs = malloc((size_t)r->nkept * sizeof *fs);
    if (!series || !texts || !ids || !xs || !fs) { snprintf(err, errlen, "out of memory"); goto done; }
    double x0 = INFINITY, x1 = -INFINITY;
    for (int i = 0; i < r->nkept; i++) { x0 = fmin(x0, r->kx[i]); x1 = fmax(x1, r->kx[i]); }
    if (!(x1 > x0)) { x0 -= 0.5; x1 += 0.5; }
    int off = 0, ns = 0, labelled_t = 0, labelled_r = 0;
    for (int id = 1; id <= maxid; id++) {   /* points of one track, in path order */
        int n = 0, nt = 0, last = -1;
        for (int i = 0; i < r->nkept; i++)
            if (r->kid[i] == id) {
                xs[off + n] = r->kx[i];
                fs[off + n] = r->kf[i] != 0 ? r->kf[i] : NAN;   /* a rigid mode is no line at 0 */
                if (r->kf[i] != 0) { nt += r->kfam[i] == 't'; last = off + n; }
                n++;
            }
        if (last < 0) continue;
        int t = 2 * nt >= n;
        const char *label = NULL;
        if (t && !labelled_t++) label = "tangential";
        if (!t && !labelled_r++) label = "radial";
        series[ns] = (plot_series){ .label = label, .n = n, .x = xs + off, .y = fs + off, .color = t ? PLOT_T : PLOT_R,
                                    .width = 1.4 };
        snprintf(ids[ns], sizeof ids[ns], "%d", id);
        texts[ns] = (plot_text){ .x = xs[last] + 0.008 * (x1 - x0), .y = fs[last], .text = ids[ns], .color = t ? PLOT_T : PLOT_R };
        ns++;
        off += n;
    }
    if (ns == 0) { snprintf(err, errlen, "%s: no flexible mode to draw (every mode is rigid)", cli_out_name(path)); goto done; }
    char ylabel[64];
    snprintf(ylabel, sizeof ylabel, "frequency [%s]", cli_unit_label(r->o));
    plot_panel panel = { .title = title, .xlabel = xlabel, .ylabel = ylabel, .nseries = ns, .series = series,
                         .ntexts = ns, .texts = texts, .xmin = x0 - 0.02 * (x1 - x0), .xmax = x1 + 0.07 * (x1 - x0) };
    rc = plot_panels(path, 1, &panel, err, errlen);
done:
    free(series);
    free(texts);
    free(ids);
    free(xs);
    free(fs);
    return rc;
}

static void print_header(const freq_run *r)
{
    if (r->o->csv) {
        printf("config");
        fio_angle_header(stdout, r->njoints);
        printf(",mode,family,freq,mode_label,tshare%s\n", r->tracker ? ",track" : "");   /* track stays last */
    } else {
        printf("%-10s", "config");
        for (int j = 0; j < r->njoints; j++) printf(" %9s%d", "theta", j + 1);
        printf(" %5s %5s %6s %14s%s\n", "mode", "label", "family", ident_unit_name(r->o->unit), r->tracker ? "  track" : "");
    }
}

/* Evaluate one configuration and print its modes. */
static int run_config(freq_run *r, const char *id, const double *deg, unsigned locks)
{
    double th[FLEX_MAX_JOINTS];
    for (int j = 0; j < r->njoints; j++) th[j] = cli_rad(deg[j]);
    if (flex_ws_set_locks(r->ws, locks | r->base_locks) != FLEX_OK)
        return cli_error("%s", flex_ws_errmsg(r->ws));
    if (flex_eval(r->ws, th, r->tracker ? FLEX_WANT_SHAPES : 0) != FLEX_OK)
        return cli_fail(EXIT_COMPUTE, "config %s: %s", id, flex_ws_errmsg(r->ws));
    if (r->tracker && flex_tracker_step(r->tracker, r->ws, r->ids) != FLEX_OK)
        return cli_fail(EXIT_COMPUTE, "config %s: mode tracking failed", id);
    const double *freq = flex_freqs(r->ws);
    const flex_family *family = flex_families(r->ws);
    int nm = flex_nmodes(r->ws);
    for (int m = 0; m < nm; m++) flex_mode_tshare(r->ws, m, &r->tshare[m]);
    for (int m = 0; m < nm; m++) {
        double f = freq[m] * r->unit;
        char fam = (char)family[m], label[8] = "-";
        int l = ident_mode_label(nm, freq, family, m);   /* T1, R2: rigid modes not counted */
        if (l > 0 && l <= FLEX_MAX_COORDS) snprintf(label, sizeof label, "%c%d", fam == 't' ? 'T' : 'R', l);
        if (r->keep && keep_mode(r, f, r->ids[m], fam)) return cli_error("out of memory");
        if (r->o->csv) {
            fio_csv_field(stdout, id);
            for (int j = 0; j < r->njoints; j++) printf(",%.10g", deg[j]);
            printf(",%d,%c,%.10g,%s,%.6g", m + 1, fam, f, l > 0 ? label : "", r->tshare[m]);
            if (r->tracker) printf(",%d", r->ids[m]);
            putchar('\n');
        } else {
            printf("%-10s", id);
            for (int j = 0; j < r->njoints; j++) printf(" %10.4f", deg[j]);
            printf(" %5d %5s %6c %14.6f", m + 1, label, fam, f);
            if (r->tracker) printf("  %5d", r->ids[m]);
            if (f < 0) printf("  unstable: growth rate %.6f", -f);
            putchar('\n');
        }
    }
    r->rows++;
    return EXIT_OK;
}

/* --configs: validated completely first, so bad input prints no data at all; then streamed. */
static int run_configs_file(freq_run *r)
{
    char err[FIO_ERRLEN];
    fio_configs *in = NULL;
    long nrows = 0;
    if (fio_configs_open(r->o->configs, r->njoints, &in, err) || fio_configs_check(in, &nrows, err)) {
        if (in) fio_configs_close(in);
        return cli_error("%s", err);
    }
    int rc = EXIT_OK, got;
    if (nrows == 0)
        rc = cli_error("%s: no configurations (header only)", strcmp(r->o->configs, "-") ? r->o->configs : "<stdin>");
    else print_header(r);
    const char *id;
    double deg[FLEX_MAX_JOINTS];
    unsigned locks;
    for (int row = 1; rc == EXIT_OK && (got = fio_configs_next(in, &id, deg, &locks, err)) == 1; row++) {
        r->x = row;
        rc = run_config(r, id, deg, locks);
    }
    if (rc == EXIT_OK && got < 0) rc = cli_error("%s", err);   /* the file changed under us */
    fio_configs_close(in);
    return rc;
}

typedef struct {
    const char *from, *to, *steps, *plot;
} path_args;

static int path_option(void *ctx, int id, const char *arg)
{
    path_args *a = ctx;
    char err[FIO_ERRLEN];
    switch (id) {
    case OPT_FROM: a->from = arg; return 0;
    case OPT_TO: a->to = arg; return 0;
    case OPT_STEPS: a->steps = arg; return 0;
    case OPT_PLOT:
        if (plot_check_path(arg, err, sizeof err)) return cli_error("--plot %s", err);
        a->plot = arg;
        return 0;
    }
    return EXIT_USAGE;
}

static int freq_main(int argc, char **argv, int path)
{
    static const struct option path_options[] = {
        { "from", required_argument, NULL, OPT_FROM },
        { "to", required_argument, NULL, OPT_TO },
        { "steps", required_argument, NULL, OPT_STEPS },
        { "plot", required_argument, NULL, OPT_PLOT },
        { NULL, 0, NULL, 0 }
    };
    const cli_command cmd = {
        path ? "sweep" : "freq", path ? sweep_usage : freq_usage,
        CO_ARM | CO_SET | CO_CONFIGS | CO_LOCK | CO_UNIT | CO_FORMAT | (path ? 0 : CO_AT),
        path ? path_options : NULL, path_option, 0, 0
    };
    cli_model_opts o;
    path_args sa = { 0 };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &sa, &first);
    if (pr >= 0) return pr;
    const char *from = sa.from, *to = sa.to, *steps = sa.steps, *plot = sa.plot;
    char err[FIO_ERRLEN];
    if (path) {
        int ranged = from || to || steps;
        if (ranged && (!from || !to || !steps)) return cli_error("sweep: --from, --to and --steps go together");
        if (ranged == !!o.configs) return cli_error("sweep: give --configs FILE or --from/--to/--steps");
    } else if (!!o.at == !!o.configs) {
        return cli_error("freq: give exactly one of --at or --configs (see flexid freq --help)");
    }

    freq_run r = { .o = &o, .keep = plot != NULL };
    int rc = EXIT_OK;
    char xlabel[256] = "configuration (row of the --configs file)", title[512], locks[96];
    if (!(r.arm = cli_load_arm(&o))) return EXIT_USAGE;
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, &o);
    cli_out *picture = cli_outs_add(outs, "--plot", plot, CLI_OUT_NAMED);
    if ((rc = cli_outs_open(outs))) goto done;
    r.njoints = flex_arm_njoints(r.arm);
    r.unit = cli_unit_factor(&o, r.arm);
    if (o.lock && fio_parse_locks(o.lock, r.njoints, &r.base_locks, err, sizeof err)) {
        rc = cli_error("--lock %s", err);
        goto done;
    }
    fig_locks_words(r.base_locks, r.njoints, locks, sizeof locks);
    snprintf(title, sizeof title, "Natural frequencies along the rows of %s, %s (rows may lock more); labels: track ids",
             o.configs ? fig_basename(o.configs) : "", locks);
    r.ws = flex_ws_new(r.arm);
    if (path) r.tracker = flex_tracker_new(flex_arm_ncoords(r.arm));
    if (!r.ws || (path && !r.tracker)) { rc = cli_error("out of memory"); goto done; }

    double a[FLEX_MAX_JOINTS], b[FLEX_MAX_JOINTS];
    long n = 0;
    if (o.at) {
        if (cli_parse_angles(o.at, r.njoints, a, err, sizeof err)) { rc = cli_error("--at %s", err); goto done; }
        print_header(&r);
        rc = run_config(&r, "at", a, 0);
    } else if (o.configs) {
        rc = run_configs_file(&r);
    } else {
        if ((rc = cli_parse_long("--steps", steps, 2, 1000000, &n))) goto done;
        if (cli_parse_angles(from, r.njoints, a, err, sizeof err)) { rc = cli_error("--from %s", err); goto done; }
        if (cli_parse_angles(to, r.njoints, b, err, sizeof err)) { rc = cli_error("--to %s", err); goto done; }
        print_header(&r);
        /* against the angle that moves most (the others move with it, in proportion) */
        int moving = 0, nmoving = 0;
        for (int j = 0; j < r.njoints; j++) {
            nmoving += a[j] != b[j];
            if (fabs(b[j] - a[j]) > fabs(b[moving] - a[moving])) moving = j;
        }
        int len = snprintf(xlabel, sizeof xlabel, "theta%d [deg]", moving + 1);
        for (int j = 0, k = 0; j < r.njoints && nmoving > 1 && len < (int)sizeof xlabel; j++)
            if (j != moving && a[j] != b[j])
                len += snprintf(xlabel + len, sizeof xlabel - (size_t)len, "%s theta%d from %g to %g", k++ ? "," : "; with it",
                                j + 1, a[j], b[j]);
        char wa[160], wb[160];
        fig_angles_words(a, r.njoints, wa, sizeof wa);
        fig_angles_words(b, r.njoints, wb, sizeof wb);
        snprintf(title, sizeof title, "Natural frequencies from %s to %s, %s; modes tracked by shape, labels: track ids", wa,
                 wb, locks);
        for (long i = 0; i < n && rc == EXIT_OK; i++) {
            double deg[FLEX_MAX_JOINTS], s = (double)i / (double)(n - 1);
            char id[24];
            for (int j = 0; j < r.njoints; j++) deg[j] = a[j] + s * (b[j] - a[j]);
            r.x = nmoving ? deg[moving] : (double)(i + 1);
            snprintf(id, sizeof id, "%ld", i + 1);
            rc = run_config(&r, id, deg, 0);
        }
    }
    if (rc == EXIT_OK && picture && plot_path(&r, picture, title, xlabel, err, sizeof err)) rc = cli_error("--plot %s", err);
    if (rc == EXIT_OK) rc = cli_outs_commit(outs);
done:
    cli_outs_free(outs);
    free(r.kx);
    free(r.kf);
    free(r.kid);
    free(r.kfam);
    flex_tracker_free(r.tracker);
    flex_ws_free(r.ws);
    flex_arm_free(r.arm);
    return rc;
}

int cmd_freq(int argc, char **argv) { return freq_main(argc, argv, 0); }
int cmd_sweep(int argc, char **argv) { return freq_main(argc, argv, 1); }
