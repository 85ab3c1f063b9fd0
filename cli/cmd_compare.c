/* cmd_compare.c: `flexid compare` (docs/cli.md): model structures side by side on one data set:
 * each fitted with the default multi-start and cross-validated honestly (every fold refitted
 * from fresh starts, held-out peaks that no mode takes counted), with AICc and BIC, and a line
 * that says which the data prefer and by how much. */
#include "campaign.h"
#include "cli.h"
#include "commands.h"
#include "fit_report.h"
#include "html.h"
#include "output.h"
#include "report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char compare_usage[] =
    "usage: flexid compare DATA.csv | --campaign MANIFEST.csv  --model NAME:FREE[:ARM] [--model ...]...\n"
    "                      [--arm FILE] [--prominence DB]\n"
    "                      [--set NAME=VALUE]... [--params-in FILE] [--bound NAME=LOWER:UPPER]...\n"
    "                      [--starts N] [--seed S]\n"
    "                      [--threads N] [--loss L] [--loss-scale S] [--unpaired-cost C]\n"
    "                      [--unit U] [--format table|csv] [--report FILE.html]\n"
    "\n"
    "Fits each model structure to the same measured peaks (or those of a campaign's sweeps, as\n"
    "`flexid fit --campaign` finds them) and compares them: NAME labels it,\n"
    "FREE lists its free parameters (comma-separated), ARM an arm file for a structure that\n"
    "needs other parameters (default --arm or the reference arm; --set applies to every arm that\n"
    "has the parameter). Each is fitted with the default multi-start and cross-validated leaving\n"
    "out each configuration, every fold refitted from fresh starts; a held-out peak that the\n"
    "fold's model cannot pair counts as a 100% residual. CSV columns:\n"
    "model,nparams,rms,cv_rms,cv_unpaired,aicc,bic,verdict (rms and cv_rms relative).\n"
    "AICc and BIC from the cost S of n peaks with p determined parameters: n ln(S/n) + 2p +\n"
    "2p(p+1)/(n-p-1) and n ln(S/n) + p ln n (chi-square for n ln(S/n) when sigma is given).\n"
    "--report FILE.html writes the comparison as a self-contained HTML report (the table, a\n"
    "picture of each model's RMS and cross-validated RMS, each fit's verdict and parameters).\n";

enum { OPT_MODEL = 2800, OPT_BOUND, OPT_STARTS, OPT_SEED, OPT_THREADS, OPT_LOSS, OPT_LOSS_SCALE, OPT_UNPAIRED, OPT_REPORT,
       OPT_CAMPAIGN, OPT_PROMINENCE };
enum { MAX_MODELS = 16 };

typedef struct {
    const char *model[MAX_MODELS];
    int nmodels;
    const char *bounds[2 * IDENT_MAX_FREE];
    int nbounds, threads;
    long starts, seed;
    ident_loss loss;
    double loss_scale, unpaired, prominence;
    const char *report, *campaign;
    cli_outs *outs;                /* a campaign's sweeps are inputs too */
} compare_args;

static int compare_option(void *ctx, int id, const char *arg)
{
    compare_args *a = ctx;
    long v;
    switch (id) {
    case OPT_MODEL:
        if (a->nmodels == MAX_MODELS) return cli_error("at most %d --model options", MAX_MODELS);
        a->model[a->nmodels++] = arg;
        return 0;
    case OPT_BOUND:
        if (a->nbounds == (int)(sizeof a->bounds / sizeof a->bounds[0])) return cli_error("too many --bound");
        a->bounds[a->nbounds++] = arg;
        return 0;
    case OPT_STARTS: return cli_parse_long("--starts", arg, 1, IDENT_MAX_STARTS, &a->starts);
    case OPT_SEED: return cli_parse_long("--seed", arg, 0, 2147483647L, &a->seed);
    case OPT_THREADS:
        if (cli_parse_long("--threads", arg, 1, 64, &v)) return EXIT_USAGE;
        a->threads = (int)v;
        return 0;
    case OPT_LOSS: return cli_parse_loss(arg, &a->loss);
    case OPT_LOSS_SCALE: return cli_parse_loss_scale(arg, &a->loss_scale);
    case OPT_UNPAIRED: return cli_parse_cost("--unpaired-cost", arg, &a->unpaired);
    case OPT_CAMPAIGN: a->campaign = arg; return 0;
    case OPT_PROMINENCE: return cli_parse_db("--prominence", arg, 1, &a->prominence);
    case OPT_REPORT: return cli_parse_report(arg, &a->report);
    }
    return EXIT_USAGE;
}

typedef struct {
    char name[64], free_list[256], arm[FIO_PATHLEN];
    int nparams, failed;
    double rms, cv_rms, aicc, bic;
    int cv_unpaired;
    ident_verdict verdict;
    char verdict_line[1024];                 /* for --report: the fit's verdict and parameters */
    int nfree;
    char pname[IDENT_MAX_FREE][FIO_NAMELEN];
    double value[IDENT_MAX_FREE], rel_se[IDENT_MAX_FREE];
} model_row;

/* Fit and cross-validate one structure; 0, or an exit status after a message. *keep (when not
 * NULL and still empty) receives the data as read, for the report. */
static int run_model(model_row *row, const char *data_path, const cli_model_opts *m0, const compare_args *a,
                     ident_data **keep)
{
    cli_model_opts m = *m0;
    if (row->arm[0]) m.arm_path = row->arm;
    /* --set applies to the arms that have the parameter */
    m.nsets = 0;
    flex_arm *probe = cli_load_arm(&m);
    if (!probe) return EXIT_USAGE;
    for (int i = 0; i < m0->nsets; i++) {
        const char *eq = strchr(m0->sets[i], '=');
        char name[64];
        snprintf(name, sizeof name, "%.*s", eq ? (int)(eq - m0->sets[i]) : 0, m0->sets[i]);
        if (flex_arm_param_index(probe, name) >= 0) m.sets[m.nsets++] = m0->sets[i];
    }
    flex_arm_free(probe);
    flex_arm *arm = cli_load_arm(&m);
    if (!arm) return EXIT_USAGE;
    char err[FIO_ERRLEN];
    ident_data *d = NULL;
    ident_fit *f = NULL;
    campaign camp;
    memset(&camp, 0, sizeof camp);
    int rc = EXIT_USAGE;
    if (a->campaign) {   /* read again for every model: each arm checks the outputs */
        ident_peak_opts po = ident_peak_opts_default();
        po.min_prominence_db = a->prominence;
        if ((rc = campaign_load(&camp, a->campaign, arm, &po, a->outs))) goto done;
        rc = EXIT_USAGE;
        d = camp.data;
        camp.data = NULL;
    } else if (fio_read_peaks(data_path, flex_arm_njoints(arm), m.unit, &d, err)) {
        cli_error("%s", err);
        goto done;
    }
    if (!(f = ident_fit_new(arm, d))) { cli_error("out of memory"); goto done; }
    char list[256];
    snprintf(list, sizeof list, "%s", row->free_list);
    for (char *t = strtok(list, ","); t; t = strtok(NULL, ","))
        if (ident_fit_add_free(f, t)) { cli_error("--model %s: %s", row->name, ident_fit_errmsg(f)); goto done; }
    row->nparams = ident_fit_nfree(f);
    for (int i = 0; i < a->nbounds; i++) {   /* a bound applies to the models that free it */
        const char *b = a->bounds[i], *eq = strchr(b, '='), *colon = eq ? strchr(eq, ':') : NULL;
        char name[64], lo[64], hi[64];
        double l, h;
        if (!eq || !colon || eq == b || (size_t)(eq - b) >= sizeof name || (size_t)(colon - eq) >= sizeof lo)
            { cli_error("--bound %s: expected NAME=LOWER:UPPER", b); goto done; }
        snprintf(name, sizeof name, "%.*s", (int)(eq - b), b);
        snprintf(lo, sizeof lo, "%.*s", (int)(colon - eq - 1), eq + 1);
        snprintf(hi, sizeof hi, "%.60s", colon + 1);
        if (fio_parse_double(lo, &l) || fio_parse_double(hi, &h) || !(l < h)) { cli_error("--bound %s: LOWER < UPPER", b); goto done; }
        ident_status st = ident_fit_set_bounds(f, name, l, h);
        if (st && st != IDENT_ENAME) { cli_error("--bound %s", ident_fit_errmsg(f)); goto done; }
    }
    if (a->starts) ident_fit_set_starts(f, (int)a->starts);
    if (a->seed >= 0) ident_fit_set_seed(f, (unsigned long)a->seed);
    ident_fit_set_threads(f, a->threads);
    ident_fit_set_loss(f, a->loss, a->loss_scale);
    ident_fit_set_unpaired_cost(f, a->unpaired);
    ident_fit_summary s;
    ident_cv_summary cv;
    ident_status st = ident_fit_run(f);
    if (!st) st = ident_fit_cv(f);
    if (st) {
        cli_error("--model %s: %s", row->name, ident_fit_errmsg(f));
        /* bad input or settings end the command; a model whose fit fails is a row that says so */
        if (st != IDENT_EMODEL && st != IDENT_ENOPOINT && st != IDENT_ENLOPT) goto done;
        row->failed = 1;
        rc = EXIT_OK;
        goto done;
    }
    ident_fit_get_summary(f, &s);
    ident_fit_cv_summary(f, &cv);
    row->rms = s.after.rms;
    row->aicc = s.aicc;
    row->bic = s.bic;
    row->cv_rms = cv.rms;
    row->cv_unpaired = cv.unpaired;
    row->verdict = ident_fit_verdict(f);
    html_capture c;
    if (html_capture_open(&c)) {   /* the text report's own words */
        fit_print_verdict(c.fp, f);
        fclose(c.fp);
        snprintf(row->verdict_line, sizeof row->verdict_line, "%s", c.buf ? c.buf : "");
        row->verdict_line[strcspn(row->verdict_line, "\n")] = '\0';
        free(c.buf);
    }
    row->nfree = ident_fit_nfree(f);
    for (int j = 0; j < row->nfree; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        snprintf(row->pname[j], sizeof row->pname[j], "%s", p.name);
        row->value[j] = p.value;
        row->rel_se[j] = p.rel_se;
    }
    rc = EXIT_OK;
done:
    campaign_free(&camp);
    ident_fit_free(f);
    if (keep && !*keep && rc == EXIT_OK) *keep = d;
    else ident_data_free(d);
    flex_arm_free(arm);
    return rc;
}

static void print_number(const char *fmt, double v, int csv)
{
    if (isfinite(v)) printf(fmt, v);
    else if (!csv) printf(" %9s", "-");
}

/* Which structure the data prefer, in one line (the table's last line and the report's). */
static void print_conclusion(FILE *fp, const model_row *rows, int n)
{
    int ba = -1, bb = -1, bc = -1;
    for (int i = 0; i < n; i++) {
        if (rows[i].failed) continue;
        if (isfinite(rows[i].aicc) && (ba < 0 || rows[i].aicc < rows[ba].aicc)) ba = i;
        if (isfinite(rows[i].bic) && (bb < 0 || rows[i].bic < rows[bb].bic)) bb = i;
        if (isfinite(rows[i].cv_rms) && (bc < 0 || rows[i].cv_rms < rows[bc].cv_rms)) bc = i;
    }
    if (ba >= 0) {
        double next = INFINITY;
        for (int i = 0; i < n; i++)
            if (i != ba && !rows[i].failed && isfinite(rows[i].aicc)) next = fmin(next, rows[i].aicc);
        fprintf(fp, "lowest AICc: %s", rows[ba].name);
        if (isfinite(next))
            fprintf(fp, " (%.2f below the next%s)", next - rows[ba].aicc,
                   next - rows[ba].aicc < 2 ? "; under 2, the data do not prefer it" : "");
    }
    if (bb >= 0) fprintf(fp, "; lowest BIC: %s", rows[bb].name);
    if (bc >= 0) fprintf(fp, "; best cross-validated prediction: %s (%.2f%%)", rows[bc].name, 100 * rows[bc].cv_rms);
    fputc('\n', fp);
}

int cmd_compare(int argc, char **argv)
{
    static const struct option options[] = {
        { "model", required_argument, NULL, OPT_MODEL }, { "bound", required_argument, NULL, OPT_BOUND },
        { "starts", required_argument, NULL, OPT_STARTS }, { "seed", required_argument, NULL, OPT_SEED },
        { "threads", required_argument, NULL, OPT_THREADS }, { "loss", required_argument, NULL, OPT_LOSS },
        { "loss-scale", required_argument, NULL, OPT_LOSS_SCALE }, { "unpaired-cost", required_argument, NULL, OPT_UNPAIRED },
        { "report", required_argument, NULL, OPT_REPORT }, { "campaign", required_argument, NULL, OPT_CAMPAIGN },
        { "prominence", required_argument, NULL, OPT_PROMINENCE },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "compare", compare_usage, CO_ARM | CO_SET | CO_UNIT | CO_FORMAT, options,
                                     compare_option, 0, 1 };
    cli_model_opts m;
    compare_args a = { .seed = -1, .loss = IDENT_LOSS_L2, .loss_scale = 0.05, .unpaired = NAN, .prominence = 6 };
    int first, pr = cli_parse(argc, argv, &cmd, &m, &a, &first);
    if (pr >= 0) return pr;
    if (a.campaign && first < argc) return cli_error("compare: --campaign reads its sweeps; no DATA.csv as well");
    if (!a.campaign && first == argc) return cli_error("compare: give DATA.csv or --campaign MANIFEST.csv (see flexid compare --help)");
    const char *data_path = a.campaign ? a.campaign : argv[first];
    if (a.nmodels == 0) return cli_error("compare: give at least one --model NAME:FREE[:ARM]");
    model_row rows[MAX_MODELS];
    memset(rows, 0, sizeof rows);
    for (int i = 0; i < a.nmodels; i++) {
        const char *spec = a.model[i], *c1 = strchr(spec, ':'), *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
        if (!c1 || c1 == spec || c1[1] == '\0' || c1[1] == ':' || (size_t)(c1 - spec) >= sizeof rows[i].name)
            return cli_error("--model %s: expected NAME:FREE[:ARM]", spec);
        snprintf(rows[i].name, sizeof rows[i].name, "%.*s", (int)(c1 - spec), spec);
        size_t fl = c2 ? (size_t)(c2 - c1 - 1) : strlen(c1 + 1);
        if (fl >= sizeof rows[i].free_list) return cli_error("--model %s: free list too long", spec);
        snprintf(rows[i].free_list, sizeof rows[i].free_list, "%.*s", (int)fl, c1 + 1);
        if (c2) snprintf(rows[i].arm, sizeof rows[i].arm, "%s", c2 + 1);
        for (int k = 0; k < i; k++)
            if (!strcmp(rows[k].name, rows[i].name)) return cli_error("--model %s: the name %s is used twice", spec, rows[i].name);
    }
    ident_data *data = NULL;   /* kept for the report's provenance */
    cli_outs *outs = cli_outs_new();   /* the report, checked before the work and written at the end */
    if (!outs) return cli_error("out of memory");
    cli_outs_model_inputs(outs, &m);
    cli_outs_input(outs, a.campaign ? "the campaign manifest" : "the data file", data_path);
    a.outs = outs;
    for (int i = 0; i < a.nmodels; i++) cli_outs_input(outs, "--model's arm", rows[i].arm[0] ? rows[i].arm : NULL);
    cli_outs_stdout(outs, "the table");
    cli_out *report = cli_outs_add(outs, "--report", a.report, CLI_OUT_STREAM);
    if (cli_outs_open(outs)) { cli_outs_free(outs); return EXIT_USAGE; }
    for (int i = 0; i < a.nmodels; i++) {
        int rc = run_model(&rows[i], data_path, &m, &a, a.report ? &data : NULL);
        if (rc) { ident_data_free(data); cli_outs_free(outs); return rc; }
    }
    if (m.csv) puts("model,nparams,rms,cv_rms,cv_unpaired,aicc,bic,verdict");
    else printf("%-16s %7s %9s %9s %11s %9s %9s  %s\n", "model", "nparams", "rms", "cv_rms", "cv_unpaired", "aicc", "bic",
                "verdict");
    for (int i = 0; i < a.nmodels; i++) {
        model_row *r = &rows[i];
        if (m.csv) {
            fio_csv_field(stdout, r->name);
            printf(",%d,", r->nparams);
            if (!r->failed) {
                print_number("%.6g", r->rms, 1);
                putchar(',');
                print_number("%.6g", r->cv_rms, 1);
                printf(",%d,", r->cv_unpaired);
                print_number("%.6g", r->aicc, 1);
                putchar(',');
                print_number("%.6g", r->bic, 1);
                printf(",%s\n", ident_verdict_name(r->verdict));
            } else printf(",,,,,failed\n");
            continue;
        }
        printf("%-16s %7d", r->name, r->nparams);
        if (r->failed) { printf("  the fit failed\n"); continue; }
        print_number(" %8.2f%%", 100 * r->rms, 0);
        print_number(" %8.2f%%", 100 * r->cv_rms, 0);
        printf(" %11d", r->cv_unpaired);
        print_number(" %9.3f", r->aicc, 0);
        print_number(" %9.3f", r->bic, 0);
        printf("  %s\n", ident_verdict_name(r->verdict));
    }
    if (!m.csv) {   /* what the table says */
        putchar('\n');
        print_conclusion(stdout, rows, a.nmodels);
    }
    int rc = EXIT_OK;
    if (a.report) {
        report_model rm[MAX_MODELS];
        char conclusion[2048] = "";
        html_capture c;
        if (html_capture_open(&c)) {
            print_conclusion(c.fp, rows, a.nmodels);
            fclose(c.fp);
            snprintf(conclusion, sizeof conclusion, "%s", c.buf ? c.buf : "");
            conclusion[strcspn(conclusion, "\n")] = '\0';
            free(c.buf);
        }
        for (int i = 0; i < a.nmodels; i++) {
            model_row *r = &rows[i];
            rm[i] = (report_model){ .name = r->name, .free_list = r->free_list, .arm = r->arm, .failed = r->failed,
                                    .nparams = r->nparams, .rms = r->rms, .cv_rms = r->cv_rms, .aicc = r->aicc,
                                    .bic = r->bic, .cv_unpaired = r->cv_unpaired, .verdict = ident_verdict_name(r->verdict),
                                    .verdict_line = r->verdict_line, .nfree = r->nfree };
            for (int j = 0; j < r->nfree; j++) {
                rm[i].param_name[j] = r->pname[j];
                rm[i].value[j] = r->value[j];
                rm[i].rel_se[j] = r->rel_se[j];
            }
        }
        report_compare_input ri = { .data_path = data_path, .data = data, .nmodels = a.nmodels, .models = rm,
                                    .conclusion = conclusion, .starts = a.starts, .seed = a.seed };
        char err[FIO_ERRLEN];
        if (report_compare(report, &ri, err, sizeof err)) rc = cli_error("--report %s", err);
    }
    ident_data_free(data);
    if (rc == EXIT_OK) rc = cli_outs_commit(outs);   /* standard output flushed first */
    cli_outs_free(outs);
    return rc;
}

