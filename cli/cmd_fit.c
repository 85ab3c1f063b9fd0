/* cmd_fit.c: `flexid fit`: calibrate named arm parameters against measured peaks
 * (docs/cli.md): options or a fit specification, the fit (ident.h), and the report: residuals
 * before and after per configuration, parameters with standard errors and correlations,
 * singular values of the sensitivity matrix, the diagnosis in words, leave-one-configuration-out
 * prediction; outputs as CSV and a picture. */
#include "campaign.h"
#include "cli.h"
#include "commands.h"
#include "figures.h"
#include "fit_report.h"
#include "output.h"
#include "plot.h"
#include "report.h"

#include <math.h>
#include <nlopt.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char fit_usage[] =
    "usage: flexid fit DATA.csv | SPEC.fit | --campaign MANIFEST.csv  [--arm FILE] [--set NAME=VALUE]...\n"
    "                  [--free NAME[,NAME...]] [--bound NAME=LOWER:UPPER]... [--starts N]\n"
    "                  [--seed S] [--algo NAME] [--threads N] [--maxeval N] [--unit U]\n"
    "                  [--loss l2|soft_l1|huber|cauchy] [--loss-scale S] [--unpaired-cost C]\n"
    "                  [--cv] [--profile] [--bootstrap N] [--evaluate] [--params-in FILE]\n"
    "                  [--visible-db DB] [--clear-db DB] [--missed-cost C] [--prominence DB]\n"
    "                  [--quiet] [--params-out FILE] [--residuals-out FILE] [--configs-out FILE]\n"
    "                  [--arm-out FILE] [--plot FILE] [--report FILE.html]\n"
    "\n"
    "Fits the free parameters so that the model's frequencies match measured peaks (CSV\n"
    "config,theta1_deg,theta2_deg,theta3_deg,family,freq[,sigma][,lock][,mode][,unit]; `-` =\n"
    "stdin; family x ignores a row): weighted least squares on relative residuals (weights\n"
    "measured/sigma when given), each peak paired with a distinct model mode of its family; an\n"
    "unpaired peak costs as much as a 100% residual. A SPEC.fit file (docs/fit-format.md) gives\n"
    "the same settings; options override it. The report starts with a verdict: good fit, misfit\n"
    "beyond the noise, another minimum as good, or parameters not determined.\n"
    "--campaign MANIFEST.csv finds the peaks of every test's sweep (as `flexid peaks --campaign`)\n"
    "and fits them in one step; frequencies stay in each sweep's unit, so omega can be freed.\n"
    "Where a test is known (a campaign, or input and output columns in DATA.csv) a peak pairs only\n"
    "with a mode that test shows: never with one its input and output do not reach (a zero modal\n"
    "residue), and at a growing cost with one outside the swept band, inside an excluded range or\n"
    "more than --visible-db below the test's strongest mode (a continuous cost, so that the search\n"
    "meets no jumps). The report lists the modes a test shows clearly (within --clear-db of its\n"
    "strongest, in the band) that no peak matched.\n"
    "\n"
    "  --free LIST        parameters to fit (default k,kt,m,jtip)\n"
    "  --bound N=LO:HI    bounds (default: [v/20, 20 v] on a log scale for a value v > 0,\n"
    "                     [0, 1] linear for v = 0)\n"
    "  --starts N         local searches: the initial point (moved 1% inside when it lies on a\n"
    "                     bound), then a seeded Halton sequence over the bounds, in parallel;\n"
    "                     default 8 per free parameter, at least 32; 1 is a single search\n"
    "  --seed S           shift of the Halton sequence (default 1); same seed, same answer\n"
    "  --algo NAME        NLopt algorithm (default bobyqa); --algo help lists them\n"
    "  --threads N        worker threads (default: one per core; does not change the answer)\n"
    "  --maxeval N        objective evaluations per local search (default 2000)\n"
    "  --unit U           unit of the data's frequencies (rows without a unit column) and of\n"
    "                     the report: norm (default), Hz or rad/s\n"
    "  --loss L           l2 (default) or a robust loss: soft_l1, huber, cauchy\n"
    "  --loss-scale S     where the robust loss turns, in relative residual (default 0.05)\n"
    "  --unpaired-cost C  cost of an unpaired peak (default: that of a 100% residual)\n"
    "  --cv               also refit leaving out each configuration (fresh starts) and predict it\n"
    "  --profile          profile-likelihood 95% intervals instead of the symmetric ones\n"
    "  --bootstrap N      N parametric bootstrap refits: the spread the noise alone gives\n"
    "  --evaluate         no search: the report and outputs at the initial values (with\n"
    "                     --params-in, a calibration made before judged on these data)\n"
    "  --params-in F      parameter values from a --params-out CSV (before --set)\n"
    "  --visible-db DB    how far below its test's strongest mode a mode pairs freely (default\n"
    "                     60); weaker modes cost more, unreached ones never pair\n"
    "  --clear-db DB      a mode within DB of the strongest is one its test shows clearly: listed\n"
    "                     when no peak matched it (default 20)\n"
    "  --missed-cost C    cost of each such missed mode, as of an unpaired peak (default 0)\n"
    "  --prominence DB    --campaign: peaks at least DB above their surroundings (default 6)\n"
    "  --quiet            no report on stdout (outputs only)\n"
    "  --params-out F     CSV name,value,stderr,initial,lower,upper,ci_low,ci_high (`-`:\n"
    "                     standard output, with --quiet)\n"
    "  --residuals-out F  CSV config,theta*_deg,family,measured,predicted,model_mode,residual_rel,\n"
    "                     mode_label,z,flag,test,sigma (flag: ignored, unpaired or outlier)\n"
    "  --configs-out F    CSV per configuration: config,theta*_deg,lock,peaks,paired_before,\n"
    "                     rms_before,paired,rms,unpaired,missed,flag,cv_rms\n"
    "  --arm-out F        the calibrated arm as a description file (--arm F gives it back)\n"
    "  --plot F.svg|F.png predicted against measured, and the residuals by configuration and\n"
    "                     mode label, before and after the fit (unpaired peaks on the edge)\n"
    "  --report F.html    the calibration report: one self-contained HTML file (inline\n"
    "                     pictures, no external resource) with everything the text report\n"
    "                     says, the pictures, and the command that made it\n"
    "\n"
    "Outputs are checked before the fit starts and written all or none; none may be an input\n"
    "(flexid(1), OUTPUT FILES). Exit status 0 fitted, 1 no finite point found, 2 bad input or\n"
    "a failed write. Ctrl-C stops the search and reports the best point found so far; a\n"
    "second Ctrl-C ends the process.\n";

enum { OPT_FREE = 2300, OPT_BOUND, OPT_STARTS, OPT_SEED, OPT_ALGO, OPT_THREADS, OPT_MAXEVAL,
       OPT_CV, OPT_QUIET, OPT_PARAMS_OUT, OPT_RESID_OUT, OPT_PLOT, OPT_LOSS, OPT_LOSS_SCALE, OPT_UNPAIRED,
       OPT_PROFILE, OPT_BOOTSTRAP, OPT_EVALUATE, OPT_CAMPAIGN, OPT_VISIBLE, OPT_CLEAR, OPT_MISSED, OPT_PROMINENCE,
       OPT_CONFIGS_OUT, OPT_ARM_OUT, OPT_REPORT };

typedef struct {
    const char *free_list, *algo, *params_out, *resid_out, *plot, *campaign, *configs_out, *arm_out, *report;
    double visible_db, clear_db, missed_cost, prominence;
    const char *bounds[IDENT_MAX_FREE * 2];
    int nbounds, cv, quiet, threads, profile, evaluate;
    long starts, maxeval, bootstrap;
    long long seed;
    int algo_help;
    ident_loss loss;
    double loss_scale, unpaired;
} fit_args;

/* ---------------------------------------------------------------- search feedback */

static volatile sig_atomic_t interrupted;

/* The first Ctrl-C stops the search (the best point is reported and written); a second one
 * ends the process, leaving no temporary output behind. */
static void on_sigint(int sig)
{
    if (interrupted) cli_out_fatal_signal(sig);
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
    char err[FIO_ERRLEN];
    switch (id) {
    case OPT_FREE: a->free_list = arg; return 0;
    case OPT_BOUND:
        if (a->nbounds == (int)(sizeof a->bounds / sizeof a->bounds[0])) return cli_error("too many --bound");
        a->bounds[a->nbounds++] = arg;
        return 0;
    case OPT_STARTS: return cli_parse_long("--starts", arg, 1, IDENT_MAX_STARTS, &a->starts);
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
    case OPT_MAXEVAL: return cli_parse_long("--maxeval", arg, 1, IDENT_MAX_MAXEVAL, &a->maxeval);
    case OPT_CV: a->cv = 1; return 0;
    case OPT_QUIET: a->quiet = 1; return 0;
    case OPT_PARAMS_OUT: a->params_out = arg; return 0;
    case OPT_RESID_OUT: a->resid_out = arg; return 0;
    case OPT_PLOT:
        if (plot_check_path(arg, err, sizeof err)) return cli_error("--plot %s", err);
        a->plot = arg;
        return 0;
    case OPT_LOSS: return cli_parse_loss(arg, &a->loss);
    case OPT_LOSS_SCALE: return cli_parse_loss_scale(arg, &a->loss_scale);
    case OPT_UNPAIRED: return cli_parse_cost("--unpaired-cost", arg, &a->unpaired);
    case OPT_REPORT: return cli_parse_report(arg, &a->report);
    case OPT_PROFILE: a->profile = 1; return 0;
    case OPT_EVALUATE: a->evaluate = 1; return 0;
    case OPT_BOOTSTRAP: return cli_parse_long("--bootstrap", arg, 2, 100000, &a->bootstrap);
    case OPT_CAMPAIGN: a->campaign = arg; return 0;
    case OPT_CONFIGS_OUT: a->configs_out = arg; return 0;
    case OPT_ARM_OUT: a->arm_out = arg; return 0;
    case OPT_VISIBLE: return cli_parse_db("--visible-db", arg, 0, &a->visible_db);
    case OPT_CLEAR: return cli_parse_db("--clear-db", arg, 0, &a->clear_db);
    case OPT_PROMINENCE: return cli_parse_db("--prominence", arg, 1, &a->prominence);
    case OPT_MISSED: return cli_parse_cost("--missed-cost", arg, &a->missed_cost);
    }
    return EXIT_USAGE;
}

/* ---------------------------------------------------------------- outputs */

static void write_params(FILE *fp, const ident_fit *f)
{
    ident_bootstrap_summary b;
    int boot = ident_fit_bootstrap_summary(f, &b) == IDENT_OK;
    fprintf(fp, "name,value,stderr,initial,lower,upper,ci_low,ci_high%s\n", boot ? ",boot_sd,boot_low,boot_high" : "");
    for (int j = 0; j < ident_fit_nfree(f); j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        fprintf(fp, "%s,%.12g,", p.name, p.value);
        if (isfinite(p.se)) fprintf(fp, "%.6g", p.se);
        fprintf(fp, ",%.12g,%.12g,%.12g,", p.initial, p.lower, p.upper);
        if (isfinite(p.ci_low)) fprintf(fp, "%.8g", p.ci_low);
        fputc(',', fp);
        if (isfinite(p.ci_high)) fprintf(fp, "%.8g", p.ci_high);
        if (boot) fprintf(fp, ",%.6g,%.8g,%.8g", b.sd[j], b.q025[j], b.q975[j]);
        fputc('\n', fp);
    }
}

static void write_residuals(FILE *fp, const ident_data *d, const ident_residual *res, const cli_model_opts *m, double omega)
{
    int nj = ident_data_njoints(d);
    fprintf(fp, "config");
    fio_angle_header(fp, nj);
    fprintf(fp, ",family,measured,predicted,model_mode,residual_rel,mode_label,z,flag,test,sigma\n");
    for (int k = 0; k < ident_data_npeaks(d); k++) {
        const ident_peak *p = ident_data_peak(d, k);
        const ident_residual *r = &res[k];
        ident_config cf;
        ident_data_config(d, ident_data_peak_config(d, k), &cf);
        fio_csv_field(fp, cf.id);
        for (int j = 0; j < nj; j++) fprintf(fp, ",%.10g", cf.deg[j]);
        fprintf(fp, ",%s,%.10g,", p->family ? (char[2]){ p->family, 0 } : "", fit_shown(p->freq, p->unit, m, omega));
        if (r->mode) {
            char label[8];
            fit_mode_label(r, label);
            fprintf(fp, "%.10g,%d,%.8g,%s,", fit_shown(r->predicted, p->unit, m, omega), r->mode, r->rel, label);
        } else {
            fprintf(fp, ",,,,");
        }
        if (isfinite(r->z)) fprintf(fp, "%.4g", r->z);
        fprintf(fp, ",%s,", fit_peak_flag(r));
        fio_csv_field(fp, cf.id);
        fputc(',', fp);
        if (p->sigma > 0) fprintf(fp, "%.6g", fit_shown(p->sigma, p->unit, m, omega));
        fputc('\n', fp);
    }
}

/* Per configuration: where it stood, how its peaks paired and fitted, before and after, the
 * modes its test missed, whether it stands out, its held-out residual under --cv. */
static void write_configs(FILE *fp, const ident_fit *f, const ident_data *d)
{
    int nj = ident_data_njoints(d), nm = ident_fit_missed(f, NULL, 0);
    const ident_residual *before = ident_fit_residuals(f, 0), *after = ident_fit_residuals(f, 1);
    ident_missed *missed = nm ? malloc((size_t)nm * sizeof *missed) : NULL;
    if (missed) ident_fit_missed(f, missed, nm);
    fprintf(fp, "config");
    fio_angle_header(fp, nj);
    fprintf(fp, ",lock,peaks,paired_before,rms_before,paired,rms,unpaired,missed,flag,cv_rms\n");
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_cv_fold fold;
        ident_data_config(d, c, &cf);
        int p0, p1, unpaired = 0, nmiss = 0;
        double rb = fit_config_rms(&cf, before, &p0), ra = fit_config_rms(&cf, after, &p1);
        for (int k = 0; k < cf.npeaks; k++) unpaired += (after[cf.peak[k]].flags & IDENT_PEAK_UNPAIRED) != 0;
        for (int i = 0; missed && i < nm; i++) nmiss += missed[i].config == c;
        char lock[3 * FLEX_MAX_JOINTS + 1];
        fio_format_locks(cf.locks, nj, lock, sizeof lock);
        fio_csv_field(fp, cf.id);
        for (int j = 0; j < nj; j++) fprintf(fp, ",%.10g", cf.deg[j]);
        fprintf(fp, ",%s,%d,%d,", lock, cf.npeaks, p0);
        if (isfinite(rb)) fprintf(fp, "%.6g", rb);
        fprintf(fp, ",%d,", p1);
        if (isfinite(ra)) fprintf(fp, "%.6g", ra);
        fprintf(fp, ",%d,%d,%s,", unpaired, nmiss, ident_fit_config_flagged(f, c) ? "stands-out" : "");
        if (ident_fit_cv_fold(f, c, &fold) == IDENT_OK && isfinite(fold.rms)) fprintf(fp, "%.6g", fold.rms);
        fputc('\n', fp);
    }
    free(missed);
}

/* The calibrated arm: the description it came from with the fitted values, and a comment
 * block that says from what and how well. */
static int write_arm(FILE *fp, const ident_fit *f, const ident_data *d, const cli_model_opts *m)
{
    char *text = cli_arm_text(m);
    if (!text) return -1;
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    char comment[4096];
    int k = snprintf(comment, sizeof comment, "calibrated by flexid %s fit: %s (%d configurations, %d peaks)\n"
                     "RMS relative residual %.2f%% over %d paired peaks, %d unpaired; verdict: %s\n",
                     flex_version(), ident_data_source(d), ident_data_nconfigs(d), ident_data_npeaks(d),
                     100 * s.after.rms, s.after.paired, s.after.unpaired,
                     ident_verdict_name(ident_fit_verdict(f)));
    for (int j = 0; j < ident_fit_nfree(f) && k > 0 && k < (int)sizeof comment; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        k += snprintf(comment + k, sizeof comment - (size_t)k, "%s = %.8g", p.name, p.value);
        if (isfinite(p.se) && k < (int)sizeof comment)
            k += snprintf(comment + k, sizeof comment - (size_t)k, " +- %.3g (SE, %.1f%%)", p.se, 100 * p.rel_se);
        if (k < (int)sizeof comment) k += snprintf(comment + k, sizeof comment - (size_t)k, "\n");
    }
    if (k > 0 && k < (int)sizeof comment) snprintf(comment + k, sizeof comment - (size_t)k, "the description below%s\n",
                                                   m->arm_path ? ", from that arm file" : ", from the reference arm");
    int rc = fio_write_arm(fp, text, ident_fit_arm(f), comment) == FIO_OK ? 0 : -1;
    free(text);
    return rc;
}

/* ---------------------------------------------------------------- the command */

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
        { "loss", required_argument, NULL, OPT_LOSS }, { "loss-scale", required_argument, NULL, OPT_LOSS_SCALE },
        { "unpaired-cost", required_argument, NULL, OPT_UNPAIRED }, { "profile", no_argument, NULL, OPT_PROFILE },
        { "bootstrap", required_argument, NULL, OPT_BOOTSTRAP }, { "evaluate", no_argument, NULL, OPT_EVALUATE },
        { "campaign", required_argument, NULL, OPT_CAMPAIGN }, { "visible-db", required_argument, NULL, OPT_VISIBLE },
        { "clear-db", required_argument, NULL, OPT_CLEAR }, { "missed-cost", required_argument, NULL, OPT_MISSED },
        { "prominence", required_argument, NULL, OPT_PROMINENCE },
        { "configs-out", required_argument, NULL, OPT_CONFIGS_OUT }, { "arm-out", required_argument, NULL, OPT_ARM_OUT },
        { "report", required_argument, NULL, OPT_REPORT },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "fit", fit_usage, CO_ARM | CO_SET | CO_UNIT, options, fit_option, 0, 1 };
    cli_model_opts m;
    fit_args a = { .seed = -1, .loss = IDENT_LOSS_L2, .loss_scale = 0.05, .unpaired = NAN, .visible_db = 60, .clear_db = 20,
                   .prominence = 6 };
    int first, pr = cli_parse(argc, argv, &cmd, &m, &a, &first);
    if (pr >= 0) return pr;
    if (a.algo_help) {
        const char *help;
        for (int i = 0; ident_algorithm(i, &help); i++) printf("%-12s %s\n", ident_algorithm(i, NULL), help);
        return fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the output failed");
    }
    if (a.campaign && first < argc) return cli_error("fit: --campaign reads its sweeps; no DATA.csv or SPEC.fit as well");
    if (first == argc && !a.campaign) return cli_error("fit: give one DATA.csv or SPEC.fit, or --campaign MANIFEST.csv (see flexid fit --help)");
    if (a.clear_db > a.visible_db) return cli_error("--clear-db %g above --visible-db %g", a.clear_db, a.visible_db);
    const char *input = a.campaign ? a.campaign : argv[first];

    static fio_spec spec;
    char err[FIO_ERRLEN + 512];
    const char *data_path = input;
    int spec_given = !a.campaign && cli_ends_with(input, ".fit");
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
    campaign camp;
    memset(&camp, 0, sizeof camp);
    /* every output checked, and none on an input, before any work */
    cli_outs *outs = cli_outs_new();
    if (a.campaign) cli_outs_input(outs, "the campaign manifest", a.campaign);
    else cli_outs_input(outs, spec_given ? "the fit specification" : "the data file", input);
    if (spec_given) cli_outs_input(outs, "the data file", data_path);
    cli_outs_model_inputs(outs, &m);
    cli_outs_stdout(outs, a.quiet ? NULL : "the report");
    cli_out *pout = cli_outs_add(outs, "--params-out", a.params_out, CLI_OUT_STREAM);
    cli_out *rout = cli_outs_add(outs, "--residuals-out", a.resid_out, CLI_OUT_STREAM);
    cli_out *cout = cli_outs_add(outs, "--configs-out", a.configs_out, CLI_OUT_STREAM);
    cli_out *aout = cli_outs_add(outs, "--arm-out", a.arm_out, CLI_OUT_STREAM);
    cli_out *plot = cli_outs_add(outs, "--plot", a.plot, CLI_OUT_NAMED);
    cli_out *report = cli_outs_add(outs, "--report", a.report, CLI_OUT_STREAM);
    if (cli_outs_open(outs)) goto done;

    if (a.campaign) {
        ident_peak_opts po = ident_peak_opts_default();
        po.min_prominence_db = a.prominence;
        if ((rc = campaign_load(&camp, a.campaign, arm, &po, outs))) goto done;
        rc = EXIT_USAGE;
        d = camp.data;
        camp.data = NULL;   /* d is freed below */
    } else if (fio_read_peaks(data_path, flex_arm_njoints(arm), m.unit, &d, err)) {
        cli_error("%s", err);
        goto done;
    }
    /* the report in the data's own unit, when every peak has the same one and --unit is not given */
    if (!m.unit_given && ident_data_npeaks(d) > 0) {
        ident_unit u = ident_data_peak(d, 0)->unit;
        int same = 1;
        for (int k = 1; k < ident_data_npeaks(d) && same; k++) same = ident_data_peak(d, k)->unit == u;
        if (same) m.unit = u;
    }
    if (!(f = ident_fit_new(arm, d))) { cli_error("out of memory"); goto done; }
    if (ident_fit_set_visibility(f, a.visible_db, a.clear_db, a.missed_cost)) { cli_error("%s", ident_fit_errmsg(f)); goto done; }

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
    ident_fit_set_loss(f, a.loss, a.loss_scale);
    ident_fit_set_unpaired_cost(f, a.unpaired);
    int progress = ident_fit_get_starts(f) > 1 && isatty(STDERR_FILENO);
    if (progress) ident_fit_set_progress(f, show_progress, NULL);
    ident_fit_set_cancel(f, cancel_requested, NULL);

    struct sigaction sa = { 0 };
    sa.sa_handler = on_sigint;   /* a second Ctrl-C ends the process (on_sigint) */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    ident_status st = a.evaluate ? ident_fit_evaluate(f) : ident_fit_run(f);
    if (progress) fputc('\n', stderr);   /* end the progress line */
    if (st) {
        /* bad settings are usage errors; a model or search that fails is a computation */
        rc = st == IDENT_EMODEL || st == IDENT_ENOPOINT || st == IDENT_ENLOPT ? EXIT_COMPUTE : EXIT_USAGE;
        if (rc == EXIT_USAGE) cli_error("%s", ident_fit_errmsg(f));   /* names the file and line where it can */
        else cli_fail(rc, "fit failed: %s", ident_fit_errmsg(f));
        goto done;
    }
    double omega = flex_arm_omega(ident_fit_arm(f));
    /* what to trust: each of these refits many times, after the report's own fit */
    if (a.profile && ident_fit_profile(f)) cli_error("--profile: %s (symmetric intervals kept)", ident_fit_errmsg(f));
    if (a.bootstrap && ident_fit_bootstrap(f, (int)a.bootstrap)) cli_error("--bootstrap: %s", ident_fit_errmsg(f));
    if (a.cv && ident_fit_cv(f)) cli_error("--cv: %s", ident_fit_errmsg(f));
    if (!a.quiet) fit_print_report(stdout, f, d, &m);
    rc = EXIT_OK;
    if (plot) {
        plot_dest pd = { .out = plot };
        if (fig_fit(&pd, f, d, &m, err, sizeof err)) rc = cli_error("--plot %s", err);
    }
    if (rc == EXIT_OK && report) {
        report_fit_input ri = { .fit = f, .data = d, .model = &m, .data_path = data_path,
                                .spec_path = spec_given ? input : NULL };
        campaign_panels panels = { 0 };
        if (a.campaign && (rc = campaign_make_panels(&panels, &camp, d, f)) == EXIT_OK) {
            ri.ntests = panels.n;
            ri.tests = panels.tests;
            ri.test_notes = (const char *const *)panels.notes;
        }
        if (rc == EXIT_OK && report_fit(report, &ri, err, sizeof err)) rc = cli_error("--report %s", err);
        campaign_panels_free(&panels);
    }
    if (pout) write_params(cli_out_fp(pout), f);
    if (rout) write_residuals(cli_out_fp(rout), d, ident_fit_residuals(f, 1), &m, omega);
    if (cout) write_configs(cli_out_fp(cout), f, d);
    if (aout && write_arm(cli_out_fp(aout), f, d, &m)) rc = cli_error("--arm-out %s: the description could not be written", a.arm_out);
    /* all or nothing: the report flushed, then every output in place */
    if (rc == EXIT_OK) rc = cli_outs_commit(outs);
done:
    cli_outs_free(outs);   /* removes what was not committed */
    campaign_free(&camp);
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    return rc;
}
