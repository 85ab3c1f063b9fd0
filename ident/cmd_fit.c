/* cmd_fit.c: `flexid fit`: calibrate named arm parameters against measured peaks
 * (interface.md): options or a fit specification, the search, and the report: residuals before
 * and after per configuration, parameters with standard errors and correlations, singular
 * values of the sensitivity matrix, warnings, leave-one-configuration-out prediction. */
#include "cli.h"
#include "commands.h"
#include "fit.h"
#include "output.h"
#include "peaks.h"
#include "plot.h"
#include "spec.h"

#include <getopt.h>
#include <nlopt.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char fit_usage[] =
    "usage: flexid fit DATA.csv | SPEC.fit  [--arm FILE] [--set NAME=VALUE]...\n"
    "                  [--free NAME[,NAME...]] [--bound NAME=LOWER:UPPER]... [--starts N]\n"
    "                  [--seed S] [--algo NAME] [--threads N] [--maxeval N] [--unit U]\n"
    "                  [--cv] [--quiet] [--params-out FILE] [--residuals-out FILE]\n"
    "\n"
    "Fits the free parameters so that the model's frequencies match measured peaks (CSV\n"
    "config,theta1_deg,theta2_deg,theta3_deg,family,freq[,sigma][,lock][,mode]; `-` = stdin):\n"
    "weighted least squares on relative residuals (weights measured/sigma when given), each\n"
    "peak paired with a distinct model mode of its family; an unpaired peak costs as much as a\n"
    "100% residual. A SPEC.fit file (docs/fit-format.md) gives the same settings; options\n"
    "override it.\n"
    "\n"
    "  --free LIST        parameters to fit (default k,kt,m,jtip)\n"
    "  --bound N=LO:HI    bounds (default: [v/20, 20 v] on a log scale for a value v > 0,\n"
    "                     [0, 1] linear for v = 0)\n"
    "  --starts N         local searches: the initial point, then a seeded Halton sequence\n"
    "                     over the bounds, run in parallel (default 1)\n"
    "  --seed S           shift of the Halton sequence (default 1); same seed, same answer\n"
    "  --algo NAME        NLopt algorithm (default bobyqa); --algo help lists them\n"
    "  --threads N        worker threads (default: one per core; does not change the answer)\n"
    "  --maxeval N        objective evaluations per local search (default 2000)\n"
    "  --unit U           unit of the data's frequencies: norm (default), hz or rad/s\n"
    "  --cv               also refit leaving out each configuration and predict it\n"
    "  --quiet            no report on stdout (outputs only)\n"
    "  --params-out F     CSV name,value,stderr,initial,lower,upper\n"
    "  --residuals-out F  CSV config,theta*_deg,family,measured,predicted,model_mode,residual_rel\n"
    "  --plot F.svg|F.png predicted against measured, and the residuals per configuration,\n"
    "                     before and after the fit\n"
    "\n"
    "Exit status 0 fitted, 1 no finite point found, 2 bad input. Ctrl-C stops the search and\n"
    "reports the best point found so far.\n";

enum { OPT_FREE = 2300, OPT_BOUND, OPT_STARTS, OPT_SEED, OPT_ALGO, OPT_THREADS, OPT_MAXEVAL,
       OPT_CV, OPT_QUIET, OPT_PARAMS_OUT, OPT_RESID_OUT, OPT_PLOT };

typedef struct {
    cli_model_opts m;
    const char *input, *free_list, *algo, *params_out, *resid_out, *plot;
    const char *bounds[IDENT_MAX_FREE * 2];
    int nbounds, cv, quiet, threads;
    long starts, maxeval;
    long long seed;
    int unit_given;
} fit_args;

/* The progress line on a terminal: overwritten in place. */
static void show_progress(void *ctx, int done, int total, double best)
{
    (void)ctx;
    fprintf(stderr, "\rflexid fit: start %d of %d done, best cost %.6g   ", done, total, best);
}

static void on_sigint(int sig)
{
    (void)sig;
    ident_fit_interrupted = 1;
}

static int parse_long(const char *opt, const char *s, long lo, long hi, long *v)
{
    char *end;
    long x = strtol(s, &end, 10);
    if (!*s || *end || x < lo || x > hi) return cli_error("%s %s: an integer from %ld to %ld", opt, s, lo, hi);
    *v = x;
    return 0;
}

static int parse_args(int argc, char **argv, fit_args *a)
{
    static const struct option longopts[] = {
        CLI_MODEL_LONGOPTS,
        { "free", required_argument, NULL, OPT_FREE }, { "bound", required_argument, NULL, OPT_BOUND },
        { "starts", required_argument, NULL, OPT_STARTS }, { "seed", required_argument, NULL, OPT_SEED },
        { "algo", required_argument, NULL, OPT_ALGO }, { "threads", required_argument, NULL, OPT_THREADS },
        { "maxeval", required_argument, NULL, OPT_MAXEVAL }, { "cv", no_argument, NULL, OPT_CV },
        { "quiet", no_argument, NULL, OPT_QUIET },
        { "params-out", required_argument, NULL, OPT_PARAMS_OUT },
        { "residuals-out", required_argument, NULL, OPT_RESID_OUT },
        { "plot", required_argument, NULL, OPT_PLOT },
        { NULL, 0, NULL, 0 }
    };
    int c;
    long v;
    opterr = 0;
    optind = 1;
    a->seed = -1;
    while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
        switch (c) {
        case OPT_HELP: fputs(fit_usage, stdout); return 1;
        case OPT_FREE: a->free_list = optarg; break;
        case OPT_BOUND:
            if (a->nbounds == (int)(sizeof a->bounds / sizeof a->bounds[0])) return cli_error("too many --bound");
            a->bounds[a->nbounds++] = optarg;
            break;
        case OPT_STARTS: if (parse_long("--starts", optarg, 1, 100000, &a->starts)) return -1; break;
        case OPT_SEED: if (parse_long("--seed", optarg, 0, 2147483647L, &v)) return -1; a->seed = v; break;
        case OPT_ALGO:
            if (strcmp(optarg, "help") == 0) {
                const char *help;
                for (int i = 0; ident_fit_algorithm(i, &help); i++) printf("%-12s %s\n", ident_fit_algorithm(i, NULL), help);
                return 1;
            }
            if (!ident_fit_algorithm_known(optarg)) return cli_error("--algo %s: unknown (--algo help lists them)", optarg);
            a->algo = optarg;
            break;
        case OPT_THREADS: if (parse_long("--threads", optarg, 1, 64, &v)) return -1; a->threads = (int)v; break;
        case OPT_MAXEVAL: if (parse_long("--maxeval", optarg, 1, 100000000, &a->maxeval)) return -1; break;
        case OPT_CV: a->cv = 1; break;
        case OPT_QUIET: a->quiet = 1; break;
        case OPT_PARAMS_OUT: a->params_out = optarg; break;
        case OPT_RESID_OUT: a->resid_out = optarg; break;
        case OPT_PLOT: {
            char err[512];
            if (plot_check_path(optarg, err, sizeof err)) return cli_error("--plot %s", err);
            a->plot = optarg;
            break;
        }
        default: {
            int took = cli_model_option(&a->m, c, optarg);
            if (took < 0) return -1;
            if (!took || c == OPT_AT || c == OPT_LOCK || c == OPT_FORMAT) {
                return cli_bad_option("fit", argv, fit_usage);
            }
            if (c == OPT_UNIT) a->unit_given = 1;
        }
        }
    }
    if (optind != argc - 1) return cli_error("fit: give one DATA.csv or SPEC.fit (see flexid fit --help)");
    a->input = argv[optind];
    return 0;
}

/* ---------------------------------------------------------------- report */

static void print_residual_table(const ident_data *d, const ident_residual *res, double unit)
{
    printf("%-12s", "config");
    for (int j = 0; j < d->njoints; j++) printf(" %7s%d", "theta", j + 1);
    printf("  fam  %10s %10s  mode  %9s\n", "measured", "predicted", "residual");
    for (int c = 0; c < d->nconfigs; c++) {
        const ident_config *cf = &d->configs[c];
        for (int k = 0; k < cf->npeaks; k++) {
            const ident_peak *p = &d->peaks[cf->peak[k]];
            const ident_residual *r = &res[cf->peak[k]];
            printf("%-12s", cf->id);
            for (int j = 0; j < d->njoints; j++) printf(" %8.2f", cf->deg[j]);
            printf("  %-3c  %10.4f ", p->family ? p->family : '-', p->freq * unit);
            if (r->mode) printf("%10.4f  %3d%c  %+8.2f%%\n", r->predicted * unit, r->mode, r->family, 100 * r->rel);
            else printf("%10s  %4s  %9s\n", "-", "-", "unpaired");
        }
    }
}

/* RMS relative residual of the paired peaks of one config; NAN if none. */
static double config_rms(const ident_config *cf, const ident_residual *res, int *paired)
{
    double s = 0;
    *paired = 0;
    for (int k = 0; k < cf->npeaks; k++)
        if (res[cf->peak[k]].mode) { s += res[cf->peak[k]].rel * res[cf->peak[k]].rel; (*paired)++; }
    return *paired ? sqrt(s / *paired) : NAN;
}

static void print_pct(double v)
{
    if (isfinite(v)) printf(" %8.2f%%", 100 * v);
    else printf(" %9s", "n/a");
}

static void print_summary(const char *what, const ident_fit_result *s, int npeaks)
{
    printf("%s: RMS relative residual ", what);
    if (isfinite(s->rms)) printf("%.2f%%", 100 * s->rms);
    else printf("n/a");
    printf(" over %d paired peaks; %d unpaired; cost %.6g\n", npeaks - s->unpaired, s->unpaired, s->cost);
}

/* "+0.71 ln k -0.70 ln m": a direction in the scaled parameters */
static void print_combination(const flex_arm *arm, const ident_fit_options *o, const double *v,
                              const double *value)
{
    for (int j = 0; j < o->nfree; j++)
        if (fabs(v[j]) > 0.1)
            printf(" %+.2f %s%s", v[j], value[j] > 0 ? "ln " : "", flex_arm_param_name(arm, o->param[j]));
}

static void print_report(const flex_arm *arm, const ident_data *d, const ident_fit_options *o,
                         const double *initial, const ident_residual *before, const ident_residual *after,
                         const ident_fit_result *s0, const ident_fit_result *r, double unit, const char *unit_name)
{
    printf("flexid fit: %s (%d configurations, %d peaks, frequencies in %s)\n", d->path, d->nconfigs,
           d->npeaks, unit_name);
    printf("free:");
    for (int j = 0; j < o->nfree; j++) printf(" %s", flex_arm_param_name(arm, o->param[j]));
    printf("; algorithm %s, %d start%s, seed %lu\n\n", o->algo, o->starts, o->starts > 1 ? "s" : "", o->seed);
    printf("Before (initial parameters)\n");
    print_residual_table(d, before, unit);
    print_summary("before", s0, d->npeaks);
    printf("\nAfter (fitted parameters)\n");
    print_residual_table(d, after, unit);
    print_summary("after", r, d->npeaks);

    printf("\nPer configuration (RMS relative residual of the paired peaks)\n%-12s %5s %6s %9s %6s %9s\n",
           "config", "peaks", "paired", "before", "paired", "after");
    for (int c = 0; c < d->nconfigs; c++) {
        int p0, p1;
        double b = config_rms(&d->configs[c], before, &p0), a = config_rms(&d->configs[c], after, &p1);
        printf("%-12s %5d %6d", d->configs[c].id, d->configs[c].npeaks, p0);
        print_pct(b);
        printf(" %6d", p1);
        print_pct(a);
        putchar('\n');
    }

    printf("\nParameters\n%-8s %14s %12s %12s %12s %12s\n", "name", "value", "stderr", "initial", "lower", "upper");
    for (int j = 0; j < o->nfree; j++) {
        printf("%-8s %14.8g ", flex_arm_param_name(arm, o->param[j]), r->value[j]);
        if (isfinite(r->stderr_[j])) printf("%12.4g", r->stderr_[j]);
        else printf("%12s", "undetermined");
        printf(" %12.6g %12.6g %12.6g\n", initial[j], o->lower[j], o->upper[j]);
    }
    printf("\nCorrelations\n%-8s", "");
    for (int j = 0; j < o->nfree; j++) printf(" %7s", flex_arm_param_name(arm, o->param[j]));
    putchar('\n');
    for (int i = 0; i < o->nfree; i++) {
        printf("%-8s", flex_arm_param_name(arm, o->param[i]));
        for (int j = 0; j < o->nfree; j++) {
            double c = r->corr[i + o->nfree * j];
            if (isfinite(c)) printf(" %7.3f", c);
            else printf(" %7s", "-");
        }
        putchar('\n');
    }
    printf("\nSingular values of the weighted sensitivity matrix d(residual)/d(ln p):");
    for (int j = 0; j < o->nfree; j++) printf(" %.4g", r->sv[j]);
    if (r->sv[o->nfree - 1] > 0) printf("  (condition number %.3g)", r->sv[0] / r->sv[o->nfree - 1]);
    printf("\n\nSearch: %d model evaluations in %d objective calls; best from start %d (%s), NLopt: %s\n",
           r->evaluations, r->objective_calls, r->best_start + 1, r->best_start ? "Halton point" : "initial point",
           nlopt_result_to_string((nlopt_result)r->nlopt_status));

    /* warnings, in plain words */
    int nw = 0;
    printf("\nWarnings\n");
    if (r->stopped) { printf("- interrupted: these are the best parameters found before the stop\n"); nw++; }
    else if (r->nlopt_status < 0)   /* e.g. roundoff-limited: the point is the best seen, maybe not a minimum */
        printf("- the best search ended with NLopt's %s: the optimum may be imprecise\n",
               nlopt_result_to_string((nlopt_result)r->nlopt_status)), nw++;
    if (r->unpaired) { printf("- %d peak%s could not be paired with a model mode\n", r->unpaired, r->unpaired > 1 ? "s" : ""); nw++; }
    if (r->dof <= 0) { printf("- no more paired peaks than free parameters: the fit can match anything, no statistics\n"); nw++; }
    for (int i = 0; i < o->nfree; i++) {
        double ratio = r->sv[0] > 0 ? r->sv[i] / r->sv[0] : 0;
        if (ratio < 1e-3) {
            printf("- the data %s the combination", ratio < 1e-6 ? "do not determine" : "hardly determine");
            print_combination(arm, o, &r->sv_vec[o->nfree * i], r->value);
            printf(" (singular value ratio %.2g): frequencies alone fix only ratios of stiffness to inertia\n", ratio);
            nw++;
        }
    }
    for (int i = 0; i < o->nfree; i++)
        for (int j = i + 1; j < o->nfree; j++)
            if (fabs(r->corr[i + o->nfree * j]) > 0.95) {
                printf("- %s and %s are strongly correlated (%.3f)\n", flex_arm_param_name(arm, o->param[i]),
                       flex_arm_param_name(arm, o->param[j]), r->corr[i + o->nfree * j]);
                nw++;
            }
    for (int j = 0; j < o->nfree; j++) {
        double span = o->upper[j] - o->lower[j];
        if (r->value[j] <= o->lower[j] + 1e-6 * span || r->value[j] >= o->upper[j] - 1e-6 * span) {
            printf("- %s is at its %s bound %g\n", flex_arm_param_name(arm, o->param[j]),
                   r->value[j] <= o->lower[j] + 1e-6 * span ? "lower" : "upper",
                   r->value[j] <= o->lower[j] + 1e-6 * span ? o->lower[j] : o->upper[j]);
            nw++;
        }
    }
    if (!nw) printf("- none\n");
}

/* ---------------------------------------------------------------- outputs */

static void write_params(FILE *fp, const flex_arm *arm, const ident_fit_options *o,
                         const double *initial, const ident_fit_result *r)
{
    fprintf(fp, "name,value,stderr,initial,lower,upper\n");
    for (int j = 0; j < o->nfree; j++) {
        fprintf(fp, "%s,%.12g,", flex_arm_param_name(arm, o->param[j]), r->value[j]);
        if (isfinite(r->stderr_[j])) fprintf(fp, "%.6g", r->stderr_[j]);
        fprintf(fp, ",%.12g,%.12g,%.12g\n", initial[j], o->lower[j], o->upper[j]);
    }
}

static void write_residuals(FILE *fp, const ident_data *d, const ident_residual *res, double unit)
{
    fprintf(fp, "config");
    cli_print_angle_header(fp, d->njoints);
    fprintf(fp, ",family,measured,predicted,model_mode,residual_rel\n");
    for (int k = 0; k < d->npeaks; k++) {
        const ident_peak *p = &d->peaks[k];
        const ident_config *cf = &d->configs[p->config];
        cli_csv_field(fp, cf->id);
        for (int j = 0; j < d->njoints; j++) fprintf(fp, ",%.10g", cf->deg[j]);
        fprintf(fp, ",%s,%.10g,", p->family ? (char[2]){ p->family, 0 } : "", p->freq * unit);
        if (res[k].mode) fprintf(fp, "%.10g,%d,%.8g\n", res[k].predicted * unit, res[k].mode, res[k].rel);
        else fprintf(fp, ",,\n");
    }
}

/* Predicted against measured, and relative residuals by configuration, before and after. */
static int plot_fit(const char *path, const ident_data *d, const ident_residual *before, const ident_residual *after,
                    double unit, const cli_model_opts *m, char *err, size_t errlen)
{
    int n = d->npeaks, rc = -1;
    double *buf = malloc(8 * (size_t)n * sizeof *buf);
    if (!buf) { snprintf(err, errlen, "out of memory"); return -1; }
    double *mx = buf, *pb = buf + n, *pa = buf + 2 * n, *cx = buf + 3 * n, *rb = buf + 4 * n, *ra = buf + 5 * n;
    double diag[2] = { INFINITY, 0 }, *ex = buf + 6 * n;
    for (int k = 0; k < n; k++) {
        const ident_peak *p = &d->peaks[k];
        const ident_config *cf = &d->configs[p->config];
        int pos = 0;
        while (cf->peak[pos] != k) pos++;
        mx[k] = p->freq * unit;
        pb[k] = before[k].mode ? before[k].predicted * unit : NAN;   /* unpaired: not drawn */
        pa[k] = after[k].mode ? after[k].predicted * unit : NAN;
        /* residuals at x = configuration number, peaks of one config side by side */
        cx[k] = p->config + 1 + 0.5 * ((pos + 0.5) / cf->npeaks - 0.5);
        rb[k] = before[k].mode ? 100 * before[k].rel : NAN;
        ra[k] = after[k].mode ? 100 * after[k].rel : NAN;
        diag[0] = fmin(diag[0], mx[k]);
        diag[1] = fmax(diag[1], mx[k]);
        ex[k] = 0;
    }
    double dx[2] = { diag[0], diag[1] }, zx[2] = { 0.5, d->nconfigs + 0.5 }, zy[2] = { 0, 0 };
    char xl[96], yl[96], t1[300];
    const char *u = cli_unit_label(m);
    snprintf(xl, sizeof xl, "measured frequency [%s]", u);
    snprintf(yl, sizeof yl, "predicted [%s]", strcmp(m->unit_name, "norm") == 0 ? "normalized" : m->unit_name);
    snprintf(t1, sizeof t1, "Fit to %s: predicted against measured", d->path);
    plot_series s1[3] = {
        { "measured = predicted", 2, dx, dx, PLOT_GREY, PLOT_DASHED },
        { "before", n, mx, pb, PLOT_R, PLOT_POINTS },
        { "after", n, mx, pa, PLOT_T, PLOT_POINTS },
    };
    plot_series s2[3] = {
        { NULL, 2, zx, zy, PLOT_GREY, PLOT_DASHED },
        { "before", n, cx, rb, PLOT_R, PLOT_POINTS },
        { "after", n, cx, ra, PLOT_T, PLOT_POINTS },
    };
    plot_panel panels[2] = {
        { t1, xl, yl, 0, 0, 3, s1, 1 },
        { "Relative residuals per configuration (unpaired peaks not shown)",
          "configuration (in the order of the data file)", "residual [%]", 0, 0, 3, s2, 0 },
    };
    rc = plot_panels(path, 2, panels, err, errlen);
    free(buf);
    return rc;
}

/* Leave each configuration out, refit from the optimum, predict it. */
static int cross_validate(const flex_arm *fitted, const ident_data *d, const ident_fit_options *o,
                          const ident_residual *in_fit, double unit)
{
    (void)unit;
    ident_fit_options lo = *o;
    lo.starts = 1;
    lo.progress = NULL;
    printf("\nLeave-one-configuration-out (refit without it from the optimum, then predict it)\n"
           "%-12s %5s %12s %12s\n", "config", "peaks", "in fit", "left out");
    double sq = 0;
    int np = 0;
    for (int c = 0; c < d->nconfigs && !ident_fit_interrupted; c++) {
        char err[512];
        ident_data *sub = ident_data_without(d, c);
        flex_arm *arm = flex_arm_copy(fitted);
        ident_residual *res = calloc((size_t)d->npeaks, sizeof *res);
        ident_fit_result r;
        int ok = sub && arm && res && sub->npeaks > 0 && ident_fit_run(arm, sub, &lo, &r, err, sizeof err) == 0
                 && ident_residuals(arm, d, res, NULL, err, sizeof err) >= 0;
        int p0, p1;
        double a = config_rms(&d->configs[c], in_fit, &p0), b = ok ? config_rms(&d->configs[c], res, &p1) : NAN;
        printf("%-12s %5d", d->configs[c].id, d->configs[c].npeaks);
        print_pct(a);
        print_pct(b);
        if (ok && p1 < d->configs[c].npeaks) printf("  (%d unpaired)", d->configs[c].npeaks - p1);
        if (!ok) printf("  (refit failed)");
        putchar('\n');
        if (ok)
            for (int k = 0; k < d->configs[c].npeaks; k++)
                if (res[d->configs[c].peak[k]].mode) { sq += res[d->configs[c].peak[k]].rel * res[d->configs[c].peak[k]].rel; np++; }
        free(res);
        flex_arm_free(arm);
        ident_data_free(sub);
    }
    printf("prediction RMS over left-out peaks:");
    print_pct(np ? sqrt(sq / np) : NAN);
    putchar('\n');
    return 0;
}

/* ---------------------------------------------------------------- the command */

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && strcmp(s + n - k, suffix) == 0;
}

int cmd_fit(int argc, char **argv)
{
    fit_args a = { 0 };
    cli_model_opts_init(&a.m);
    int pr = parse_args(argc, argv, &a);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;   /* 1: --help or --algo help printed */

    ident_spec spec;
    char err[1024];
    const char *data_path = a.input;
    int rc = EXIT_USAGE;
    int spec_given = ends_with(a.input, ".fit");
    if (spec_given) {
        if (ident_spec_read(a.input, &spec, err, sizeof err)) return cli_error("%s", err);
        data_path = spec.data;
        if (!a.m.arm_path && spec.arm[0]) a.m.arm_path = spec.arm;
        if (!a.free_list && spec.free_list[0]) a.free_list = spec.free_list;
        if (!a.algo && spec.algo[0]) a.algo = spec.algo;
        if (!a.starts) a.starts = spec.starts;
        if (!a.maxeval) a.maxeval = spec.maxeval;
        if (a.seed < 0) a.seed = spec.seed;
        if (!a.unit_given && spec.unit[0]) cli_model_option(&a.m, OPT_UNIT, spec.unit);   /* checked by the reader */
    } else {
        spec.nbounds = 0;
    }

    /* the spec's sets come first, so --set on the command line wins */
    cli_model_opts bare = a.m;
    bare.nsets = 0;
    flex_arm *arm = cli_load_arm(&bare);
    if (!arm) return EXIT_USAGE;
    for (int i = 0; i < (spec_given ? spec.nsets : 0); i++)
        if (cli_apply_set(arm, spec.set[i], err, sizeof err)) {
            flex_arm_free(arm);
            return cli_error("%s:%d: set %s", a.input, spec.set_line[i], err);
        }
    for (int i = 0; i < a.m.nsets; i++)
        if (cli_apply_set(arm, a.m.sets[i], err, sizeof err)) {
            flex_arm_free(arm);
            return cli_error("--set %s", err);
        }
    ident_data *d = NULL;
    ident_residual *before = NULL, *after = NULL;
    ident_out pout = { 0 }, rout = { 0 };   /* opened first: an unwritable path fails early */
    ident_fit_options o;
    ident_fit_defaults(&o);
    double initial[IDENT_MAX_FREE], unit = cli_unit_factor(&a.m, arm);

    /* free parameters and their bounds */
    char list[512];
    snprintf(list, sizeof list, "%s", a.free_list ? a.free_list : "k,kt,m,jtip");
    for (char *t = strtok(list, ","); t; t = strtok(NULL, ",")) {
        int p = flex_arm_param_index(arm, t);
        if (p < 0) {
            flex_status st = flex_arm_set(arm, t, 0);   /* for its message listing the names */
            (void)st;
            if (a.free_list == spec.free_list && spec_given) cli_error("%s:%d: free %s: %s", a.input, spec.free_line, t, flex_arm_errmsg(arm));
            else cli_error("--free %s: %s", t, flex_arm_errmsg(arm));
            goto done;
        }
        for (int j = 0; j < o.nfree; j++)
            if (o.param[j] == p) {
                if (a.free_list == spec.free_list && spec_given) cli_error("%s:%d: free: %s given twice", a.input, spec.free_line, t);
                else cli_error("--free: %s given twice", t);
                goto done;
            }
        if (o.nfree == IDENT_MAX_FREE) { cli_error("--free: at most %d parameters", IDENT_MAX_FREE); goto done; }
        o.param[o.nfree] = p;
        initial[o.nfree] = flex_arm_param_value(arm, p);
        ident_fit_default_bounds(&o, o.nfree, initial[o.nfree]);
        o.nfree++;
    }
    if (o.nfree == 0) { cli_error("--free: no parameter given"); goto done; }
    for (int i = 0; i < spec.nbounds + a.nbounds; i++) {
        char name[64], where[SPEC_PATHLEN + 32];
        double lo, hi;
        if (i < spec.nbounds) snprintf(where, sizeof where, "%s:%d: bound", a.input, spec.bound[i].line);
        else snprintf(where, sizeof where, "--bound");
        if (i < spec.nbounds) {
            snprintf(name, sizeof name, "%s", spec.bound[i].name);
            lo = spec.bound[i].lower;
            hi = spec.bound[i].upper;
        } else {
            const char *b = a.bounds[i - spec.nbounds], *eq = strchr(b, '='), *colon = eq ? strchr(eq, ':') : NULL;
            char lob[64], hib[64];
            if (!eq || !colon || eq == b || (size_t)(eq - b) >= sizeof name || (size_t)(colon - eq) >= sizeof lob) {
                cli_error("--bound %s: expected NAME=LOWER:UPPER", b);
                goto done;
            }
            snprintf(name, sizeof name, "%.*s", (int)(eq - b), b);
            snprintf(lob, sizeof lob, "%.*s", (int)(colon - eq - 1), eq + 1);
            snprintf(hib, sizeof hib, "%.60s", colon + 1);
            if (cli_parse_double(lob, &lo) || cli_parse_double(hib, &hi) || !(lo < hi)) {
                cli_error("--bound %s: LOWER < UPPER, finite numbers", b);
                goto done;
            }
        }
        int j = 0, p = flex_arm_param_index(arm, name);
        while (j < o.nfree && o.param[j] != p) j++;
        if (p < 0 || j == o.nfree) { cli_error("%s %s: not a free parameter", where, name); goto done; }
        /* both ends must be physical: try them on a copy */
        flex_arm *probe = flex_arm_copy(arm);
        int okb = probe && flex_arm_set_index(probe, p, lo) == FLEX_OK && flex_arm_set_index(probe, p, hi) == FLEX_OK;
        if (!okb) {
            cli_error("%s %s [%g, %g]: %s", where, name, lo, hi, probe ? flex_arm_errmsg(probe) : "out of memory");
            flex_arm_free(probe);
            goto done;
        }
        flex_arm_free(probe);
        o.lower[j] = lo;
        o.upper[j] = hi;
        o.log_scale[j] = lo > 0;
    }
    if (a.algo) snprintf(o.algo, sizeof o.algo, "%s", a.algo);
    if (a.starts) o.starts = (int)a.starts;
    if (a.seed >= 0) o.seed = (unsigned long)a.seed;
    if (a.maxeval) o.maxeval = (int)a.maxeval;
    o.threads = a.threads;
    if (o.starts > 1 && isatty(STDERR_FILENO)) o.progress = show_progress;

    if (a.params_out && ident_out_open(&pout, a.params_out, err, sizeof err)) { cli_error("%s", err); goto done; }
    if (a.resid_out && ident_out_open(&rout, a.resid_out, err, sizeof err)) { cli_error("%s", err); goto done; }

    /* data */
    if (!(d = ident_data_read(data_path, flex_arm_njoints(arm), unit, err, sizeof err))) { cli_error("%s", err); goto done; }
    before = calloc((size_t)d->npeaks, sizeof *before);
    after = calloc((size_t)d->npeaks, sizeof *after);
    if (!before || !after) { cli_error("out of memory"); goto done; }
    ident_fit_result s0, r;
    if (ident_residuals(arm, d, before, &s0, err, sizeof err) < 0) { rc = EXIT_COMPUTE; cli_error("%s", err); goto done; }

    struct sigaction sa = { 0 };
    sa.sa_handler = on_sigint;
    sa.sa_flags = (int)SA_RESETHAND;   /* a second Ctrl-C ends the process */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    int fit_rc = ident_fit_run(arm, d, &o, &r, err, sizeof err);
    if (o.progress) fputc('\n', stderr);   /* end the progress line */
    if (fit_rc != 0) {
        rc = EXIT_COMPUTE;
        cli_error("fit failed: %s", err);
        goto done;
    }
    if (ident_residuals(arm, d, after, NULL, err, sizeof err) < 0) { rc = EXIT_COMPUTE; cli_error("%s", err); goto done; }
    if (!a.quiet) print_report(arm, d, &o, initial, before, after, &s0, &r, unit, a.m.unit_name);
    if (a.cv && !a.quiet) cross_validate(arm, d, &o, after, unit);
    rc = EXIT_OK;
    /* the picture first: if it cannot be written, no output file is replaced either */
    if (a.plot && plot_fit(a.plot, d, before, after, unit, &a.m, err, sizeof err)) rc = cli_error("--plot %s", err);
    if (rc == EXIT_OK && pout.fp) write_params(pout.fp, arm, &o, initial, &r);
    if (rc == EXIT_OK && rout.fp) write_residuals(rout.fp, d, after, unit);
    if (rc == EXIT_OK && pout.fp && ident_out_commit(&pout, err, sizeof err)) rc = cli_error("%s", err);
    if (rc == EXIT_OK && rout.fp && ident_out_commit(&rout, err, sizeof err)) rc = cli_error("%s", err);
    if (fflush(stdout) != 0 && rc == EXIT_OK) rc = cli_error("writing the report failed");
done:
    ident_out_abort(&pout);   /* no-ops after a commit */
    ident_out_abort(&rout);
    free(before);
    free(after);
    ident_data_free(d);
    flex_arm_free(arm);
    return rc;
}
