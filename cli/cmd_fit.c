/* cmd_fit.c: `flexid fit`: calibrate named arm parameters against measured peaks
 * (docs/cli.md): options or a fit specification, the fit (ident.h), and the report: residuals
 * before and after per configuration, parameters with standard errors and correlations,
 * singular values of the sensitivity matrix, the diagnosis in words, leave-one-configuration-out
 * prediction; outputs as CSV and a picture. */
#include "cli.h"
#include "commands.h"
#include "output.h"
#include "plot.h"

#include <math.h>
#include <nlopt.h>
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
    "config,theta1_deg,theta2_deg,theta3_deg,family,freq[,sigma][,lock][,mode][,unit]; `-` =\n"
    "stdin; family x ignores a row):\n"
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
    "  --unit U           unit of the data's frequencies (rows without a unit column) and of\n"
    "                     the report: norm (default), Hz or rad/s\n"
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
    const char *free_list, *algo, *params_out, *resid_out, *plot;
    const char *bounds[IDENT_MAX_FREE * 2];
    int nbounds, cv, quiet, threads;
    long starts, maxeval;
    long long seed;
    int algo_help;
} fit_args;

/* ---------------------------------------------------------------- search feedback */

static volatile sig_atomic_t interrupted;

static void on_sigint(int sig)
{
    (void)sig;
    interrupted = 1;
}

static int cancel_requested(void *ctx)
{
    (void)ctx;
    return interrupted != 0;
}

/* The progress line on a terminal: overwritten in place. */
static void show_progress(void *ctx, int done, int total, double best)
{
    (void)ctx;
    fprintf(stderr, "\rflexid fit: start %d of %d done, best cost %.6g   ", done, total, best);
}

/* ---------------------------------------------------------------- options */

static int fit_option(void *ctx, int id, const char *arg)
{
    fit_args *a = ctx;
    long v;
    char err[512];
    switch (id) {
    case OPT_FREE: a->free_list = arg; return 0;
    case OPT_BOUND:
        if (a->nbounds == (int)(sizeof a->bounds / sizeof a->bounds[0])) return cli_error("too many --bound");
        a->bounds[a->nbounds++] = arg;
        return 0;
    case OPT_STARTS: return cli_parse_long("--starts", arg, 1, 100000, &a->starts);
    case OPT_SEED:
        if (cli_parse_long("--seed", arg, 0, 2147483647L, &v)) return EXIT_USAGE;
        a->seed = v;
        return 0;
    case OPT_ALGO:
        if (strcmp(arg, "help") == 0) { a->algo_help = 1; return 0; }
        if (!ident_algorithm_known(arg)) return cli_error("--algo %s: unknown (--algo help lists them)", arg);
        a->algo = arg;
        return 0;
    case OPT_THREADS:
        if (cli_parse_long("--threads", arg, 1, 64, &v)) return EXIT_USAGE;
        a->threads = (int)v;
        return 0;
    case OPT_MAXEVAL: return cli_parse_long("--maxeval", arg, 1, 100000000, &a->maxeval);
    case OPT_CV: a->cv = 1; return 0;
    case OPT_QUIET: a->quiet = 1; return 0;
    case OPT_PARAMS_OUT: a->params_out = arg; return 0;
    case OPT_RESID_OUT: a->resid_out = arg; return 0;
    case OPT_PLOT:
        if (plot_check_path(arg, err, sizeof err)) return cli_error("--plot %s", err);
        a->plot = arg;
        return 0;
    }
    return EXIT_USAGE;
}

/* ---------------------------------------------------------------- report */

/* A frequency of a peak (in its own unit) in the report's unit. */
static double shown(double f, ident_unit from, const cli_model_opts *m, double omega)
{
    return from == m->unit ? f : f / ident_unit_factor(from, omega) * ident_unit_factor(m->unit, omega);
}

static void print_residual_table(const ident_data *d, const ident_residual *res, const cli_model_opts *m, double omega)
{
    int nj = ident_data_njoints(d);
    printf("%-12s", "config");
    for (int j = 0; j < nj; j++) printf(" %7s%d", "theta", j + 1);
    printf("  fam  %10s %10s  mode  %9s\n", "measured", "predicted", "residual");
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_data_config(d, c, &cf);
        for (int k = 0; k < cf.npeaks; k++) {
            const ident_peak *p = ident_data_peak(d, cf.peak[k]);
            const ident_residual *r = &res[cf.peak[k]];
            printf("%-12s", cf.id);
            for (int j = 0; j < nj; j++) printf(" %8.2f", cf.deg[j]);
            printf("  %-3c  %10.4f ", p->family ? p->family : '-', shown(p->freq, p->unit, m, omega));
            if (p->family == 'x') printf("%10s  %4s  %9s\n", "-", "-", "ignored");
            else if (r->mode)
                printf("%10.4f  %3d%c  %+8.2f%%\n", shown(r->predicted, p->unit, m, omega), r->mode, (char)r->family,
                       100 * r->rel);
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

static void print_summary(const char *what, const ident_summary *s)
{
    printf("%s: RMS relative residual ", what);
    if (isfinite(s->rms)) printf("%.2f%%", 100 * s->rms);
    else printf("n/a");
    printf(" over %d paired peaks; %d unpaired", s->paired, s->unpaired);
    if (s->ignored) printf("; %d ignored", s->ignored);
    printf("; cost %.6g\n", s->cost);
}

/* "+0.71 ln k -0.70 ln m": a direction in the scaled parameters */
static void print_combination(const ident_fit *f, const double *v)
{
    for (int j = 0; j < ident_fit_nfree(f); j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        if (fabs(v[j]) > 0.1) printf(" %+.2f %s%s", v[j], p.value > 0 ? "ln " : "", p.name);
    }
}

static const char *param_name(const ident_fit *f, int j)
{
    ident_param p;
    return ident_fit_param(f, j, &p) == IDENT_OK ? p.name : "?";
}

static void print_diagnosis(const ident_fit *f)
{
    printf("\nWarnings\n");
    int nd = ident_fit_ndiag(f);
    for (int i = 0; i < nd; i++) {
        ident_diag g;
        ident_fit_diag(f, i, &g);
        switch (g.kind) {
        case IDENT_DIAG_STOPPED: printf("- interrupted: these are the best parameters found before the stop\n"); break;
        case IDENT_DIAG_NLOPT:
            printf("- the best search ended with NLopt's %s: the optimum may be imprecise\n",
                   nlopt_result_to_string((nlopt_result)(int)g.value));
            break;
        case IDENT_DIAG_UNPAIRED:
            printf("- %d peak%s could not be paired with a model mode\n", g.count, g.count > 1 ? "s" : "");
            break;
        case IDENT_DIAG_NO_DOF:
            printf("- no more paired peaks than free parameters: the fit can match anything, no statistics\n");
            break;
        case IDENT_DIAG_COMBINATION:
            printf("- the data %s the combination", g.value < 1e-6 ? "do not determine" : "hardly determine");
            print_combination(f, g.vec);
            printf(" (singular value ratio %.2g): frequencies alone fix only ratios of stiffness to inertia\n", g.value);
            break;
        case IDENT_DIAG_CORRELATED:
            printf("- %s and %s are strongly correlated (%.3f)\n", param_name(f, g.param[0]), param_name(f, g.param[1]),
                   g.value);
            break;
        case IDENT_DIAG_AT_BOUND:
            printf("- %s is at its %s bound %g\n", param_name(f, g.param[0]), g.count ? "upper" : "lower", g.value);
            break;
        }
    }
    if (!nd) printf("- none\n");
}

static void print_report(const ident_fit *f, const ident_data *d, const cli_model_opts *m)
{
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    int nf = ident_fit_nfree(f);
    double omega = flex_arm_omega(ident_fit_arm(f));
    const ident_residual *before = ident_fit_residuals(f, 0), *after = ident_fit_residuals(f, 1);
    printf("flexid fit: %s (%d configurations, %d peaks, frequencies in %s)\n", ident_data_source(d),
           ident_data_nconfigs(d), ident_data_npeaks(d), ident_unit_name(m->unit));
    printf("free:");
    for (int j = 0; j < nf; j++) printf(" %s", param_name(f, j));
    printf("; algorithm %s, %d start%s, seed %lu\n\n", ident_fit_get_algorithm(f), s.starts, s.starts > 1 ? "s" : "",
           ident_fit_get_seed(f));
    printf("Before (initial parameters)\n");
    print_residual_table(d, before, m, omega);
    print_summary("before", &s.before);
    printf("\nAfter (fitted parameters)\n");
    print_residual_table(d, after, m, omega);
    print_summary("after", &s.after);

    printf("\nPer configuration (RMS relative residual of the paired peaks)\n%-12s %5s %6s %9s %6s %9s\n",
           "config", "peaks", "paired", "before", "paired", "after");
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_data_config(d, c, &cf);
        int p0, p1;
        double b = config_rms(&cf, before, &p0), a = config_rms(&cf, after, &p1);
        printf("%-12s %5d %6d", cf.id, cf.npeaks, p0);
        print_pct(b);
        printf(" %6d", p1);
        print_pct(a);
        putchar('\n');
    }

    printf("\nParameters\n%-8s %14s %12s %12s %12s %12s\n", "name", "value", "stderr", "initial", "lower", "upper");
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        printf("%-8s %14.8g ", p.name, p.value);
        if (isfinite(p.se)) printf("%12.4g", p.se);
        else printf("%12s", "undetermined");
        printf(" %12.6g %12.6g %12.6g\n", p.initial, p.lower, p.upper);
    }
    const double *corr = ident_fit_correlations(f), *sv = ident_fit_singular_values(f);
    printf("\nCorrelations\n%-8s", "");
    for (int j = 0; j < nf; j++) printf(" %7s", param_name(f, j));
    putchar('\n');
    for (int i = 0; i < nf; i++) {
        printf("%-8s", param_name(f, i));
        for (int j = 0; j < nf; j++) {
            double c = corr[i + nf * j];
            if (isfinite(c)) printf(" %7.3f", c);
            else printf(" %7s", "-");
        }
        putchar('\n');
    }
    printf("\nSingular values of the weighted sensitivity matrix d(residual)/d(ln p):");
    for (int j = 0; j < nf; j++) printf(" %.4g", sv[j]);
    if (sv[nf - 1] > 0) printf("  (condition number %.3g)", sv[0] / sv[nf - 1]);
    printf("\n\nSearch: %d model evaluations in %d objective calls; best from start %d (%s), NLopt: %s\n",
           s.evaluations, s.objective_calls, s.best_start + 1, s.best_start ? "Halton point" : "initial point",
           nlopt_result_to_string((nlopt_result)s.nlopt_status));
    print_diagnosis(f);
}

/* ---------------------------------------------------------------- outputs */

static void write_params(FILE *fp, const ident_fit *f)
{
    fprintf(fp, "name,value,stderr,initial,lower,upper\n");
    for (int j = 0; j < ident_fit_nfree(f); j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        fprintf(fp, "%s,%.12g,", p.name, p.value);
        if (isfinite(p.se)) fprintf(fp, "%.6g", p.se);
        fprintf(fp, ",%.12g,%.12g,%.12g\n", p.initial, p.lower, p.upper);
    }
}

static void write_residuals(FILE *fp, const ident_data *d, const ident_residual *res, const cli_model_opts *m, double omega)
{
    int nj = ident_data_njoints(d);
    fprintf(fp, "config");
    fio_angle_header(fp, nj);
    fprintf(fp, ",family,measured,predicted,model_mode,residual_rel\n");
    for (int k = 0; k < ident_data_npeaks(d); k++) {
        const ident_peak *p = ident_data_peak(d, k);
        ident_config cf;
        ident_data_config(d, ident_data_peak_config(d, k), &cf);
        fio_csv_field(fp, cf.id);
        for (int j = 0; j < nj; j++) fprintf(fp, ",%.10g", cf.deg[j]);
        fprintf(fp, ",%s,%.10g,", p->family ? (char[2]){ p->family, 0 } : "", shown(p->freq, p->unit, m, omega));
        if (res[k].mode) fprintf(fp, "%.10g,%d,%.8g\n", shown(res[k].predicted, p->unit, m, omega), res[k].mode, res[k].rel);
        else fprintf(fp, ",,\n");
    }
}

/* Predicted against measured, and relative residuals by configuration, before and after. */
static int plot_fit(const char *path, const ident_fit *f, const ident_data *d, const cli_model_opts *m, char *err, size_t errlen)
{
    int n = ident_data_npeaks(d);
    double omega = flex_arm_omega(ident_fit_arm(f));
    const ident_residual *before = ident_fit_residuals(f, 0), *after = ident_fit_residuals(f, 1);
    double *buf = malloc(7 * (size_t)(n > 0 ? n : 1) * sizeof *buf);
    if (!buf) { snprintf(err, errlen, "out of memory"); return -1; }
    double *mx = buf, *pb = buf + n, *pa = buf + 2 * n, *cx = buf + 3 * n, *rb = buf + 4 * n, *ra = buf + 5 * n;
    double diag[2] = { INFINITY, 0 };
    for (int k = 0; k < n; k++) {
        const ident_peak *p = ident_data_peak(d, k);
        int c = ident_data_peak_config(d, k), pos = 0;
        ident_config cf;
        ident_data_config(d, c, &cf);
        while (cf.peak[pos] != k) pos++;
        mx[k] = shown(p->freq, p->unit, m, omega);
        pb[k] = before[k].mode ? shown(before[k].predicted, p->unit, m, omega) : NAN;   /* unpaired: not drawn */
        pa[k] = after[k].mode ? shown(after[k].predicted, p->unit, m, omega) : NAN;
        /* residuals at x = configuration number, peaks of one config side by side */
        cx[k] = c + 1 + 0.5 * ((pos + 0.5) / cf.npeaks - 0.5);
        rb[k] = before[k].mode ? 100 * before[k].rel : NAN;
        ra[k] = after[k].mode ? 100 * after[k].rel : NAN;
        diag[0] = fmin(diag[0], mx[k]);
        diag[1] = fmax(diag[1], mx[k]);
    }
    double dx[2] = { diag[0], diag[1] }, zx[2] = { 0.5, ident_data_nconfigs(d) + 0.5 }, zy[2] = { 0, 0 };
    char xl[96], yl[96], t1[300];
    const char *u = cli_unit_label(m);
    snprintf(xl, sizeof xl, "measured frequency [%s]", u);
    snprintf(yl, sizeof yl, "predicted [%s]", u);
    snprintf(t1, sizeof t1, "Fit to %s: predicted against measured", ident_data_source(d));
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
    int rc = plot_panels(path, 2, panels, err, errlen);
    free(buf);
    return rc;
}

/* Leave each configuration out, refit from the optimum, predict it. */
static void cross_validate(const ident_fit *fitted, const ident_data *d, const fit_args *a)
{
    printf("\nLeave-one-configuration-out (refit without it from the optimum, then predict it)\n"
           "%-12s %5s %12s %12s\n", "config", "peaks", "in fit", "left out");
    const ident_residual *in_fit = ident_fit_residuals(fitted, 1);
    double sq = 0;
    int np = 0, nf = ident_fit_nfree(fitted);
    for (int c = 0; c < ident_data_nconfigs(d) && !interrupted; c++) {
        ident_config cf;
        ident_data_config(d, c, &cf);
        ident_data *sub = ident_data_without(d, c);
        ident_fit *f = sub ? ident_fit_new(ident_fit_arm(fitted), sub) : NULL;
        ident_residual *res = calloc((size_t)ident_data_npeaks(d), sizeof *res);
        int ok = f && res && ident_data_npeaks(sub) > 0;
        for (int j = 0; ok && j < nf; j++) {
            ident_param p;
            ident_fit_param(fitted, j, &p);
            ok = ident_fit_add_free(f, p.name) == IDENT_OK && ident_fit_set_bounds(f, p.name, p.lower, p.upper) == IDENT_OK;
        }
        ok = ok && (!a->algo || ident_fit_set_algorithm(f, a->algo) == IDENT_OK) && ident_fit_set_maxeval(f, a->maxeval ? (int)a->maxeval : 2000) == IDENT_OK;
        ident_fit_set_threads(f, a->threads);
        ident_fit_set_cancel(f, cancel_requested, NULL);
        ok = ok && ident_fit_run(f) == IDENT_OK && ident_residuals(ident_fit_arm(f), d, res, NULL, NULL) == IDENT_OK;
        int p0, p1;
        double in = config_rms(&cf, in_fit, &p0), out = ok ? config_rms(&cf, res, &p1) : NAN;
        printf("%-12s %5d", cf.id, cf.npeaks);
        print_pct(in);
        print_pct(out);
        if (ok && p1 < cf.npeaks) printf("  (%d unpaired)", cf.npeaks - p1);
        if (!ok) printf("  (refit failed)");
        putchar('\n');
        if (ok)
            for (int k = 0; k < cf.npeaks; k++)
                if (res[cf.peak[k]].mode) { sq += res[cf.peak[k]].rel * res[cf.peak[k]].rel; np++; }
        free(res);
        ident_fit_free(f);
        ident_data_free(sub);
    }
    printf("prediction RMS over left-out peaks:");
    print_pct(np ? sqrt(sq / np) : NAN);
    putchar('\n');
}

/* ---------------------------------------------------------------- the command */

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && strcmp(s + n - k, suffix) == 0;
}

/* "--bound NAME=LOWER:UPPER" into its parts; 0 ok, EXIT_USAGE after a message. */
static int parse_bound(const char *b, char *name, size_t namelen, double *lo, double *hi)
{
    const char *eq = strchr(b, '='), *colon = eq ? strchr(eq, ':') : NULL;
    char lob[64], hib[64];
    if (!eq || !colon || eq == b || (size_t)(eq - b) >= namelen || (size_t)(colon - eq) >= sizeof lob)
        return cli_error("--bound %s: expected NAME=LOWER:UPPER", b);
    snprintf(name, namelen, "%.*s", (int)(eq - b), b);
    snprintf(lob, sizeof lob, "%.*s", (int)(colon - eq - 1), eq + 1);
    snprintf(hib, sizeof hib, "%.60s", colon + 1);
    if (fio_parse_double(lob, lo) || fio_parse_double(hib, hi) || !(*lo < *hi))
        return cli_error("--bound %s: LOWER < UPPER, finite numbers", b);
    return 0;
}

int cmd_fit(int argc, char **argv)
{
    static const struct option options[] = {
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
    static const cli_command cmd = { "fit", fit_usage, CO_ARM | CO_SET | CO_UNIT, options, fit_option, 0, 1 };
    cli_model_opts m;
    fit_args a = { .seed = -1 };
    int first, pr = cli_parse(argc, argv, &cmd, &m, &a, &first);
    if (pr >= 0) return pr;
    if (a.algo_help) {
        const char *help;
        for (int i = 0; ident_algorithm(i, &help); i++) printf("%-12s %s\n", ident_algorithm(i, NULL), help);
        return fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the output failed");
    }
    if (first == argc) return cli_error("fit: give one DATA.csv or SPEC.fit (see flexid fit --help)");
    const char *input = argv[first];

    static fio_spec spec;
    char err[FIO_ERRLEN + 512];
    const char *data_path = input;
    int spec_given = ends_with(input, ".fit");
    if (spec_given) {
        if (fio_read_spec(input, &spec, err)) return cli_error("%s", err);
        data_path = spec.data;
        if (!m.arm_path && spec.arm[0]) m.arm_path = spec.arm;
        if (!a.free_list && spec.free_list[0]) a.free_list = spec.free_list;
        if (!a.algo && spec.algo[0]) a.algo = spec.algo;
        if (!a.starts) a.starts = spec.starts;
        if (!a.maxeval) a.maxeval = spec.maxeval;
        if (a.seed < 0) a.seed = spec.seed;
        if (!m.unit_given && spec.unit[0]) ident_unit_parse(spec.unit, &m.unit);   /* checked by the reader */
    } else {
        memset(&spec, 0, sizeof spec);
    }

    /* the spec's sets come first, so --set on the command line wins */
    static char where[FIO_SPEC_MAX_SETS][FIO_PATHLEN + 16];
    const char *extra[FIO_SPEC_MAX_SETS], *wh[FIO_SPEC_MAX_SETS];
    for (int i = 0; i < spec.nsets; i++) {
        snprintf(where[i], sizeof where[i], "%s:%d", input, spec.set_line[i]);
        extra[i] = spec.set[i];
        wh[i] = where[i];
    }
    flex_arm *arm = cli_load_arm_with(&m, spec.nsets, extra, wh);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_USAGE;
    ident_data *d = NULL;
    ident_fit *f = NULL;
    cli_out pout = { 0 }, rout = { 0 };

    if (fio_read_peaks(data_path, flex_arm_njoints(arm), m.unit, &d, err)) { cli_error("%s", err); goto done; }
    if (!(f = ident_fit_new(arm, d))) { cli_error("out of memory"); goto done; }

    /* free parameters and their bounds */
    char list[512];
    int from_spec = spec_given && a.free_list == spec.free_list;
    snprintf(list, sizeof list, "%s", a.free_list ? a.free_list : "k,kt,m,jtip");
    for (char *t = strtok(list, ","); t; t = strtok(NULL, ","))
        if (ident_fit_add_free(f, t)) {
            const char *why = ident_fit_errmsg(f);
            if (from_spec) cli_error("%s:%d: free %s: %s", input, spec.free_line, t, why);
            else cli_error("--free %s: %s", t, why);
            goto done;
        }
    if (ident_fit_nfree(f) == 0) { cli_error("--free: no parameter given"); goto done; }
    for (int i = 0; i < spec.nbounds + a.nbounds; i++) {
        char name[64], wherebuf[FIO_PATHLEN + 32];
        double lo, hi;
        if (i < spec.nbounds) {
            snprintf(wherebuf, sizeof wherebuf, "%s:%d: bound", input, spec.bound[i].line);
            snprintf(name, sizeof name, "%s", spec.bound[i].name);
            lo = spec.bound[i].lower;
            hi = spec.bound[i].upper;
        } else {
            snprintf(wherebuf, sizeof wherebuf, "--bound");
            if (parse_bound(a.bounds[i - spec.nbounds], name, sizeof name, &lo, &hi)) goto done;
        }
        ident_status st = ident_fit_set_bounds(f, name, lo, hi);
        if (st == IDENT_ENAME) { cli_error("%s %s: not a free parameter", wherebuf, name); goto done; }
        if (st) { cli_error("%s %s", wherebuf, ident_fit_errmsg(f)); goto done; }
    }
    if (a.algo) ident_fit_set_algorithm(f, a.algo);
    if (a.starts) ident_fit_set_starts(f, (int)a.starts);
    if (a.seed >= 0) ident_fit_set_seed(f, (unsigned long)a.seed);
    if (a.maxeval) ident_fit_set_maxeval(f, (int)a.maxeval);
    ident_fit_set_threads(f, a.threads);
    int progress = a.starts > 1 && isatty(STDERR_FILENO);
    if (progress) ident_fit_set_progress(f, show_progress, NULL);
    ident_fit_set_cancel(f, cancel_requested, NULL);

    /* outputs opened before the work: an unwritable path fails early */
    if (a.params_out && cli_out_open(&pout, a.params_out, err, sizeof err)) { cli_error("%s", err); goto done; }
    if (a.resid_out && cli_out_open(&rout, a.resid_out, err, sizeof err)) { cli_error("%s", err); goto done; }

    struct sigaction sa = { 0 };
    sa.sa_handler = on_sigint;
    sa.sa_flags = (int)SA_RESETHAND;   /* a second Ctrl-C ends the process */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    ident_status st = ident_fit_run(f);
    if (progress) fputc('\n', stderr);   /* end the progress line */
    if (st) {
        /* bad settings are usage errors; a model or search that fails is a computation */
        rc = st == IDENT_EMODEL || st == IDENT_ENOPOINT || st == IDENT_ENLOPT ? EXIT_COMPUTE : EXIT_USAGE;
        cli_fail(rc, "fit failed: %s", ident_fit_errmsg(f));
        goto done;
    }
    double omega = flex_arm_omega(ident_fit_arm(f));
    if (!a.quiet) print_report(f, d, &m);
    if (a.cv && !a.quiet) cross_validate(f, d, &a);
    rc = EXIT_OK;
    /* the picture first: if it cannot be written, no output file is replaced either */
    if (a.plot && plot_fit(a.plot, f, d, &m, err, sizeof err)) rc = cli_error("--plot %s", err);
    if (rc == EXIT_OK && pout.fp) write_params(pout.fp, f);
    if (rc == EXIT_OK && rout.fp) write_residuals(rout.fp, d, ident_fit_residuals(f, 1), &m, omega);
    if (rc == EXIT_OK && pout.fp && cli_out_commit(&pout, err, sizeof err)) rc = cli_error("%s", err);
    if (rc == EXIT_OK && rout.fp && cli_out_commit(&rout, err, sizeof err)) rc = cli_error("%s", err);
    if (fflush(stdout) != 0 && rc == EXIT_OK) rc = cli_error("writing the report failed");
done:
    cli_out_abort(&pout);   /* no-ops after a commit */
    cli_out_abort(&rout);
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    return rc;
}
