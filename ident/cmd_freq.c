/* cmd_freq.c: `flexid freq` (natural frequencies and families at configurations, interface.md)
 * and `flexid sweep` (the same along an ordered sweep, with track ids that follow each mode's
 * shape across crossings, model-notes section 5). */
#include "cli.h"
#include "commands.h"
#include "csvread.h"
#include "plot.h"

#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { OPT_FROM = 2000, OPT_TO, OPT_STEPS, OPT_PLOT };

static const char freq_usage[] =
    "usage: flexid freq [--arm FILE] [--set NAME=VALUE]... (--at TH1,TH2,TH3 | --configs FILE)\n"
    "                   [--lock J[,J...]] [--unit norm|hz|rad/s] [--format table|csv]\n"
    "\n"
    "Natural frequencies and mode families (t tangential, r radial) of the arm linearized at\n"
    "each configuration; rigid modes print 0, an unstable mode (gravity) prints minus its\n"
    "growth rate. Angles in degrees, one per joint.\n"
    "\n"
    "  --arm FILE        arm description (docs/arm-format.md); default: the reference arm\n"
    "  --set NAME=VALUE  override a named parameter (repeatable)\n"
    "  --at A,B,C        one configuration\n"
    "  --configs FILE    CSV: config,theta1_deg,theta2_deg,theta3_deg[,lock] (- = stdin)\n"
    "  --lock J,...      lock joints (added to a row's lock column)\n"
    "  --unit U          norm (multiples of omega, default), hz or rad/s\n"
    "  --format F        table (default) or csv: config,theta*_deg,mode,family,freq\n";

static const char sweep_usage[] =
    "usage: flexid sweep [--arm FILE] [--set NAME=VALUE]...\n"
    "                    (--configs FILE | --from A,B,C --to A,B,C --steps N)\n"
    "                    [--lock J[,J...]] [--unit norm|hz|rad/s] [--format table|csv]\n"
    "\n"
    "Frequencies along an ordered sweep of configurations, with a track id per mode that\n"
    "follows its shape (mass-weighted MAC between neighbours, optimal assignment), so that\n"
    "crossing branches keep their ids. Output: the columns of `flexid freq` and `track`.\n"
    "`--steps N` gives N configurations from --from to --to inclusive (N >= 2).\n"
    "`--plot FILE.svg|FILE.png` draws the frequencies along the sweep, one line per track,\n"
    "coloured by family (the paper's Table 2 as a picture, crossings visible).\n";

typedef struct {
    const cli_model_opts *o;
    flex_arm *arm;
    flex_ws *ws;
    flex_tracker *tracker;       /* sweep only */
    unsigned base_locks;
    double unit;
    int njoints, rows;
    int ids[FLEX_MAX_COORDS];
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

/* The sweep as a picture: one line per track id, coloured by its family. */
static int plot_sweep(const freq_run *r, const char *path, const char *xlabel, char *err, size_t errlen)
{
    int maxid = 0, rc = -1;
    for (int i = 0; i < r->nkept; i++) maxid = r->kid[i] > maxid ? r->kid[i] : maxid;
    plot_series *series = calloc((size_t)maxid + 1, sizeof *series);
    double *xs = malloc((size_t)r->nkept * sizeof *xs), *fs = malloc((size_t)r->nkept * sizeof *fs);
    if (!series || !xs || !fs) { snprintf(err, errlen, "out of memory"); goto done; }
    int off = 0, ns = 0, labelled_t = 0, labelled_r = 0;
    for (int id = 1; id <= maxid; id++) {   /* points of one track, in sweep order */
        int n = 0, nt = 0;
        for (int i = 0; i < r->nkept; i++)
            if (r->kid[i] == id) {
                xs[off + n] = r->kx[i];
                fs[off + n++] = r->kf[i];
                nt += r->kfam[i] == 't';
            }
        if (n == 0) continue;
        int t = 2 * nt >= n;
        const char *label = NULL;
        if (t && !labelled_t++) label = "tangential";
        if (!t && !labelled_r++) label = "radial";
        series[ns++] = (plot_series){ label, n, xs + off, fs + off, t ? PLOT_T : PLOT_R, PLOT_LINE };
        off += n;
    }
    char ylabel[64];
    snprintf(ylabel, sizeof ylabel, "frequency [%s]", cli_unit_label(r->o));
    plot_panel panel = { "Natural frequencies along the sweep (modes tracked by shape)", xlabel, ylabel, 0, 0, ns, series, 0 };
    rc = plot_panels(path, 1, &panel, err, errlen);
done:
    free(series);
    free(xs);
    free(fs);
    return rc;
}

static void print_header(const freq_run *r)
{
    if (r->o->csv) {
        printf("config");
        cli_print_angle_header(stdout, r->njoints);
        printf(",mode,family,freq%s\n", r->tracker ? ",track" : "");
    } else {
        printf("%-10s", "config");
        for (int j = 0; j < r->njoints; j++) printf(" %9s%d", "theta", j + 1);
        printf(" %5s %6s %14s%s\n", "mode", "family", r->o->unit_name, r->tracker ? "  track" : "");
    }
}

/* Evaluate one configuration and print its modes. */
static int run_config(freq_run *r, const char *id, const double *deg, unsigned locks)
{
    double th[FLEX_MAX_JOINTS];
    for (int j = 0; j < r->njoints; j++) th[j] = cli_rad(deg[j]);
    if (flex_ws_set_locks(r->ws, locks | r->base_locks) != FLEX_OK)
        return cli_error("%s", flex_ws_errmsg(r->ws));
    if (flex_eval(r->ws, th, r->tracker ? FLEX_WANT_SHAPES : 0) != FLEX_OK) {
        cli_error("config %s: %s", id, flex_ws_errmsg(r->ws));
        return EXIT_COMPUTE;
    }
    if (r->tracker && flex_tracker_step(r->tracker, r->ws, r->ids) != FLEX_OK) {
        cli_error("config %s: mode tracking failed", id);
        return EXIT_COMPUTE;
    }
    for (int m = 0; m < flex_nmodes(r->ws); m++) {
        double f = flex_freq(r->ws, m) * r->unit;
        char fam = (char)flex_mode_family(r->ws, m);
        if (r->keep && keep_mode(r, f, r->ids[m], fam)) return cli_error("out of memory");
        if (r->o->csv) {
            cli_csv_field(stdout, id);
            for (int j = 0; j < r->njoints; j++) printf(",%.10g", deg[j]);
            printf(",%d,%c,%.10g", m + 1, fam, f);
            if (r->tracker) printf(",%d", r->ids[m]);
            putchar('\n');
        } else {
            printf("%-10s", id);
            for (int j = 0; j < r->njoints; j++) printf(" %10.4f", deg[j]);
            printf(" %5d %6c %14.6f", m + 1, fam, f);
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
    char err[512], tmp[64] = "";
    const char *path = r->o->configs;
    if (strcmp(path, "-") == 0) {   /* standard input cannot be read twice: keep a copy */
        const char *dir = getenv("TMPDIR");
        if (!dir || !*dir || strlen(dir) > 40) dir = "/tmp";
        snprintf(tmp, sizeof tmp, "%s/flexid-configs-XXXXXX", dir);
        int fd = mkstemp(tmp);
        FILE *fp = fd >= 0 ? fdopen(fd, "wb") : NULL;
        char buf[1 << 15];
        size_t n;
        int ok = fp != NULL;
        while (ok && (n = fread(buf, 1, sizeof buf, stdin)) > 0) ok = fwrite(buf, 1, n, fp) == n;
        ok = ok && !ferror(stdin);
        if (fp && fclose(fp) != 0) ok = 0;
        if (!ok) {
            if (fd >= 0) unlink(tmp);
            return cli_error("<stdin>: cannot keep a copy of the configurations in %s", tmp);
        }
        path = tmp;
    }
    csvr *in = csvr_open(path, err, sizeof err);
    if (tmp[0]) unlink(tmp);   /* the open file stays readable */
    if (!in) return cli_error("%s", err);
    int rc = EXIT_OK, col[FLEX_MAX_JOINTS], cid, clock, ncols = 0;
    for (int pass = 0; pass < 2 && rc == EXIT_OK; pass++) {
        if (pass == 1 && csvr_rewind(in) != 0) { rc = cli_error("%s: cannot read it twice", csvr_path(in)); break; }
        int got = csvr_next(in);
        if (got < 0) { rc = cli_error("%s", csvr_error(in)); break; }
        if (got == 0) { rc = cli_error("%s: empty file (expected a header line)", csvr_path(in)); break; }
        ncols = csvr_nfields(in);
        cid = csvr_column(in, "config");
        clock = csvr_column(in, "lock");
        int missing = cli_angle_columns(in, r->njoints, col);
        if (missing) { rc = cli_error("%s:%d: missing column theta%d_deg", csvr_path(in), csvr_line(in), missing); break; }
        if (cid < 0) { rc = cli_error("%s:%d: missing column config", csvr_path(in), csvr_line(in)); break; }
        if (pass == 1) print_header(r);
        int nrows = 0;
        while (rc == EXIT_OK && (got = csvr_next(in)) == 1) {
            double deg[FLEX_MAX_JOINTS];
            unsigned locks = 0;
            if (csvr_nfields(in) != ncols) {
                rc = cli_error("%s:%d: %d fields, the header has %d", csvr_path(in), csvr_line(in),
                               csvr_nfields(in), ncols);
                break;
            }
            const char *id = csvr_field(in, cid);
            if (!*id) { rc = cli_error("%s:%d: empty config id", csvr_path(in), csvr_line(in)); break; }
            for (int j = 0; j < r->njoints && rc == EXIT_OK; j++)
                if (cli_parse_double(csvr_field(in, col[j]), &deg[j]))
                    rc = cli_error("%s:%d: theta%d_deg \"%.40s\" is not a finite number", csvr_path(in),
                                   csvr_line(in), j + 1, csvr_field(in, col[j]));
            if (rc == EXIT_OK && clock >= 0
                && cli_parse_locks(csvr_field(in, clock), r->njoints, &locks, err, sizeof err))
                rc = cli_error("%s:%d: lock %s", csvr_path(in), csvr_line(in), err);
            nrows++;
            r->x = nrows;
            if (rc == EXIT_OK && pass == 1) rc = run_config(r, id, deg, locks);
        }
        if (got < 0) rc = cli_error("%s", csvr_error(in));
        if (rc == EXIT_OK && nrows == 0) rc = cli_error("%s: no configurations (header only)", csvr_path(in));
    }
    csvr_close(in);
    return rc;
}

static int freq_main(int argc, char **argv, int sweep)
{
    static const struct option longopts[] = {
        CLI_MODEL_LONGOPTS,
        { "configs", required_argument, NULL, OPT_CONFIGS },
        { "from", required_argument, NULL, OPT_FROM },
        { "to", required_argument, NULL, OPT_TO },
        { "steps", required_argument, NULL, OPT_STEPS },
        { "plot", required_argument, NULL, OPT_PLOT },
        { NULL, 0, NULL, 0 }
    };
    const char *usage = sweep ? sweep_usage : freq_usage;
    cli_model_opts o;
    cli_model_opts_init(&o);
    const char *from = NULL, *to = NULL, *steps = NULL, *plot = NULL;
    char err[256];
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
        if (c == OPT_HELP) { fputs(usage, stdout); return EXIT_OK; }
        int took = cli_model_option(&o, c, optarg);
        if (took < 0) return EXIT_USAGE;
        if (took) continue;
        if (sweep && c == OPT_FROM) from = optarg;
        else if (sweep && c == OPT_TO) to = optarg;
        else if (sweep && c == OPT_STEPS) steps = optarg;
        else if (sweep && c == OPT_PLOT) {
            if (plot_check_path(optarg, err, sizeof err)) return cli_error("--plot %s", err);
            plot = optarg;
        }
        else {
            return cli_bad_option(argv[0], argv, usage);
        }
    }
    if (optind < argc) return cli_error("%s: unexpected argument \"%s\"", argv[0], argv[optind]);
    if (sweep) {
        int ranged = from || to || steps;
        if (ranged && (!from || !to || !steps)) return cli_error("sweep: --from, --to and --steps go together");
        if (ranged == !!o.configs) return cli_error("sweep: give --configs FILE or --from/--to/--steps");
        if (o.at) return cli_error("sweep: --at is for `flexid freq`");
    } else if (!!o.at == !!o.configs) {
        return cli_error("freq: give exactly one of --at or --configs (see flexid freq --help)");
    }

    freq_run r = { .o = &o, .keep = plot != NULL };
    int rc = EXIT_OK;
    char xlabel[96] = "configuration (row of the --configs file)";
    if (!(r.arm = cli_load_arm(&o))) return EXIT_USAGE;
    r.njoints = flex_arm_njoints(r.arm);
    r.unit = cli_unit_factor(&o, r.arm);
    if (o.lock && cli_parse_locks(o.lock, r.njoints, &r.base_locks, err, sizeof err)) {
        rc = cli_error("--lock %s", err);
        goto done;
    }
    r.ws = flex_ws_new(r.arm);
    if (sweep) r.tracker = flex_tracker_new(flex_arm_ncoords(r.arm));
    if (!r.ws || (sweep && !r.tracker)) { rc = cli_error("out of memory"); goto done; }

    double a[FLEX_MAX_JOINTS], b[FLEX_MAX_JOINTS];
    if (o.at) {
        if (cli_parse_angles(o.at, r.njoints, a, err, sizeof err)) { rc = cli_error("--at %s", err); goto done; }
        print_header(&r);
        rc = run_config(&r, "at", a, 0);
    } else if (o.configs) {
        rc = run_configs_file(&r);
    } else {
        char *end;
        long n = strtol(steps, &end, 10);
        if (*end || n < 2 || n > 1000000) { rc = cli_error("--steps %s: an integer from 2 to 1000000", steps); goto done; }
        if (cli_parse_angles(from, r.njoints, a, err, sizeof err)) { rc = cli_error("--from %s", err); goto done; }
        if (cli_parse_angles(to, r.njoints, b, err, sizeof err)) { rc = cli_error("--to %s", err); goto done; }
        print_header(&r);
        int moving = -1, nmoving = 0;   /* one joint moving: plot against its angle */
        for (int j = 0; j < r.njoints; j++)
            if (a[j] != b[j]) { moving = j; nmoving++; }
        if (nmoving == 1) snprintf(xlabel, sizeof xlabel, "theta%d [deg]", moving + 1);
        else snprintf(xlabel, sizeof xlabel, "configuration, from (%s) to (%s) deg", from, to);
        for (long i = 0; i < n && rc == EXIT_OK; i++) {
            double deg[FLEX_MAX_JOINTS], s = (double)i / (double)(n - 1);
            char id[24];
            for (int j = 0; j < r.njoints; j++) deg[j] = a[j] + s * (b[j] - a[j]);
            r.x = nmoving == 1 ? deg[moving] : (double)(i + 1);
            snprintf(id, sizeof id, "%ld", i + 1);
            rc = run_config(&r, id, deg, 0);
        }
    }
    if (rc == EXIT_OK && plot && plot_sweep(&r, plot, xlabel, err, sizeof err)) rc = cli_error("--plot %s", err);
    if (fflush(stdout) != 0 && rc == EXIT_OK) rc = cli_error("writing the output failed");
done:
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
