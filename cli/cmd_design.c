/* cmd_design.c: `flexid design` and `flexid sensitivity` (docs/cli.md): which configurations to
 * test so that the free parameters come out best determined (D-optimal from the model's
 * eigenvalue sensitivities), with the relative standard errors and correlations it predicts
 * beside those of an existing design; and the sensitivities d ln f / d ln p themselves. */
#include "cli.h"
#include "commands.h"
#include "output.h"
#include "report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char design_usage[] =
    "usage: flexid design --free NAME[,NAME...] --count K\n"
    "                     (--candidates CONFIGS.csv | --grid thJ=A:B:N[,thJ=A:B:N...])\n"
    "                     [--at TH1,TH2,TH3] [--lock J,...] [--family t|r] [--noise-rel R]\n"
    "                     [--against CONFIGS.csv] [--out CONFIGS.csv] [--arm FILE]\n"
    "                     [--set NAME=VALUE]... [--params-in FILE] [--format table|csv]\n"
    "                     [--report FILE.html] [--threads N]\n"
    "\n"
    "Chooses K configurations among candidates (a configurations CSV with an optional lock\n"
    "column, or a grid of joint angles in degrees, the other joints at --at, default 0) that\n"
    "maximize the determinant of the Fisher information of the free parameters: every flexible\n"
    "mode of --family (default both) of a configuration gives a row d ln f / d ln p, with a\n"
    "relative frequency noise R (default 0.01). The parameters' values are the arm's (--set).\n"
    "Prints the chosen configurations and the relative standard errors and correlations they\n"
    "predict, beside those of --against; --out writes them as a configurations CSV\n"
    "(config,theta1_deg,...,lock), which `flexid simulate --at-configs` and a test plan take.\n"
    "--format csv prints that CSV on stdout instead of the table. --report FILE.html writes a\n"
    "self-contained HTML report: the chosen configurations on the workspace map of `flexid map`\n"
    "(lowest flexible mode of --family, the design's locks, the other joints at --at) with\n"
    "those of --against, and what each design predicts. --threads N spreads the candidates\n"
    "over N threads (default: one per core; the choice does not depend on N).\n";

static const char sensitivity_usage[] =
    "usage: flexid sensitivity (--at TH1,TH2,TH3 | --configs FILE) --free NAME[,NAME...]\n"
    "                          [--lock J,...] [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                          [--unit U] [--format table|csv]\n"
    "\n"
    "The relative sensitivities d ln f / d ln p of every mode to the named parameters, from the\n"
    "eigenvalue sensitivities (0 for rigid modes and for a parameter at 0). CSV columns\n"
    "config,theta1_deg,...,mode,family,freq, then dlnf_dln_NAME per parameter.\n";

enum { OPT_FREE = 2900, OPT_COUNT, OPT_CANDIDATES, OPT_GRID, OPT_FAMILY, OPT_NOISE, OPT_AGAINST, OPT_OUT, OPT_REPORT };
enum { MAX_CANDIDATES = 1000000 };

typedef struct {
    const char *free_list, *candidates, *grid, *against, *out, *report;
    long count;
    char family;
    double noise;
} design_args;

static int design_option(void *ctx, int id, const char *arg)
{
    design_args *a = ctx;
    switch (id) {
    case OPT_FREE: a->free_list = arg; return 0;
    case OPT_COUNT: return cli_parse_long("--count", arg, 1, 1000, &a->count);
    case OPT_CANDIDATES: a->candidates = arg; return 0;
    case OPT_GRID: a->grid = arg; return 0;
    case OPT_FAMILY:
        if (strcmp(arg, "t") && strcmp(arg, "r")) return cli_error("--family %s: t or r", arg);
        a->family = arg[0];
        return 0;
    case OPT_NOISE:
        if (fio_parse_double(arg, &a->noise) || !(a->noise > 0) || a->noise >= 1)
            return cli_error("--noise-rel %s: a relative noise between 0 and 1", arg);
        return 0;
    case OPT_AGAINST: a->against = arg; return 0;
    case OPT_OUT: a->out = arg; return 0;
    case OPT_REPORT: return cli_parse_report(arg, &a->report);
    }
    return EXIT_USAGE;
}

/* The free-parameter indices of a comma list; their count, or -1 after a message. */
static int free_indices(const flex_arm *arm, const char *list, int *index)
{
    char buf[512];
    int n = 0;
    snprintf(buf, sizeof buf, "%s", list);
    for (char *t = strtok(buf, ","); t; t = strtok(NULL, ",")) {
        if (n == IDENT_MAX_FREE) { cli_error("--free: at most %d parameters", IDENT_MAX_FREE); return -1; }
        int p = flex_arm_param_index(arm, t);
        if (p < 0) { cli_error("--free %s: the arm has no parameter %s", t, t); return -1; }
        for (int j = 0; j < n; j++)
            if (index[j] == p) { cli_error("--free: %s given twice", t); return -1; }
        index[n++] = p;
    }
    if (n == 0) cli_error("--free: no parameter given");
    return n ? n : -1;
}

/* A growing list of configurations. */
typedef struct {
    int n, cap, nj;
    double *deg;
    unsigned *locks;
    char (*id)[IDENT_IDLEN];
} config_list;

static int add_config(config_list *c, const char *id, const double *deg, unsigned locks)
{
    if (c->n == c->cap) {
        int cap = c->cap ? 2 * c->cap : 256;
        double *d = realloc(c->deg, (size_t)cap * (size_t)c->nj * sizeof *d);
        if (d) c->deg = d;
        unsigned *l = realloc(c->locks, (size_t)cap * sizeof *l);
        if (l) c->locks = l;
        char(*ids)[IDENT_IDLEN] = realloc(c->id, (size_t)cap * sizeof *ids);
        if (ids) c->id = ids;
        if (!d || !l || !ids) return cli_error("out of memory");
        c->cap = cap;
    }
    memcpy(&c->deg[(size_t)c->n * (size_t)c->nj], deg, (size_t)c->nj * sizeof *deg);
    c->locks[c->n] = locks;
    snprintf(c->id[c->n++], IDENT_IDLEN, "%.*s", IDENT_IDLEN - 1, id);
    return 0;
}

static void free_list(config_list *c)
{
    free(c->deg);
    free(c->locks);
    free(c->id);
}

static int read_configs(config_list *c, const char *path, unsigned locks)
{
    char err[FIO_ERRLEN];
    fio_configs *in;
    if (fio_configs_open_stream(path, c->nj, &in, err)) return cli_error("%s", err);
    const char *id;
    double deg[FLEX_MAX_JOINTS];
    unsigned l;
    int got, rc = 0;
    while (!rc && (got = fio_configs_next(in, &id, deg, &l, err)) == 1) {
        if (c->n == MAX_CANDIDATES) { rc = cli_error("%s: more than %d configurations", path, MAX_CANDIDATES); break; }
        rc = add_config(c, id, deg, l | locks);
    }
    if (!rc && got < 0) rc = cli_error("%s", err);
    if (!rc && c->n == 0) rc = cli_error("%s: no configurations", path);
    fio_configs_close(in);
    return rc;
}

/* --grid thJ=A:B:N,...: the product of the ranges, the other joints at base. */
static int grid_configs(config_list *c, const char *spec, const double *base, unsigned locks)
{
    int joint[FLEX_MAX_JOINTS], nr = 0;
    double lo[FLEX_MAX_JOINTS], hi[FLEX_MAX_JOINTS];
    long n[FLEX_MAX_JOINTS];
    char buf[512];
    snprintf(buf, sizeof buf, "%s", spec);
    for (char *t = strtok(buf, ","); t; t = strtok(NULL, ",")) {
        char *eq = strchr(t, '='), *c1 = eq ? strchr(eq, ':') : NULL, *c2 = c1 ? strchr(c1 + 1, ':') : NULL, *end;
        long j = strncmp(t, "th", 2) == 0 ? strtol(t + 2, &end, 10) : 0;
        if (!eq || !c1 || !c2 || j < 1 || j > c->nj || end != eq || nr == FLEX_MAX_JOINTS)
            return cli_error("--grid %s: expected thJ=FROM:TO:N for joints 1 to %d", spec, c->nj);
        *c1 = *c2 = '\0';
        char *ne;
        n[nr] = strtol(c2 + 1, &ne, 10);
        if (fio_parse_angle(eq + 1, &lo[nr]) || fio_parse_angle(c1 + 1, &hi[nr]) || *ne || n[nr] < 1 || n[nr] > 2000)
            return cli_error("--grid %s: FROM and TO in degrees (at most 1e9), N from 1 to 2000", spec);
        for (int r = 0; r < nr; r++)
            if (joint[r] == (int)j - 1) return cli_error("--grid %s: th%ld given twice", spec, j);
        joint[nr++] = (int)j - 1;
    }
    long total = 1;
    for (int r = 0; r < nr; r++)
        if ((total *= n[r]) > MAX_CANDIDATES) return cli_error("--grid %s: more than %d configurations", spec, MAX_CANDIDATES);
    for (long k = 0; k < total; k++) {
        double deg[FLEX_MAX_JOINTS];
        memcpy(deg, base, (size_t)c->nj * sizeof *deg);
        long rest = k;
        char id[32];
        for (int r = 0; r < nr; r++) {
            long i = rest % n[r];
            rest /= n[r];
            deg[joint[r]] = n[r] > 1 ? lo[r] + (hi[r] - lo[r]) * (double)i / (double)(n[r] - 1) : lo[r];
        }
        snprintf(id, sizeof id, "g%ld", k + 1);
        if (add_config(c, id, deg, locks)) return EXIT_USAGE;
    }
    return 0;
}

static void print_prediction(const flex_arm *arm, int nf, const int *index, const double *rel_se, const double *corr,
                             double ld)
{
    printf("  relative standard errors:");
    for (int j = 0; j < nf; j++) {
        printf(" %s ", flex_arm_param_name(arm, index[j]));
        if (isfinite(rel_se[j])) printf("%.2f%%", 100 * rel_se[j]);
        else printf("undetermined");
    }
    /* a singular information (a parameter no mode depends on) has no logarithm to print */
    if (isfinite(ld)) printf("\n  log10 det(information) %.4g; correlations:", ld);
    else printf("\n  log10 det(information) - (singular: not every parameter is determined); correlations:");
    for (int x = 0; x < nf; x++)
        for (int y = x + 1; y < nf; y++) {
            double c = corr[x + nf * y];
            printf(" %s-%s ", flex_arm_param_name(arm, index[x]), flex_arm_param_name(arm, index[y]));
            if (isfinite(c)) printf("%.3f", c);
            else printf("-");
        }
    putchar('\n');
}

static void print_configs_csv(FILE *fp, const config_list *c, const int *pick, int n)
{
    char lockcol[3 * FLEX_MAX_JOINTS + 1];
    fprintf(fp, "config");
    fio_angle_header(fp, c->nj);
    fprintf(fp, ",lock\n");
    for (int k = 0; k < n; k++) {
        int i = pick ? pick[k] : k;
        fprintf(fp, "d%d", k + 1);
        for (int j = 0; j < c->nj; j++) fprintf(fp, ",%.10g", c->deg[(size_t)i * (size_t)c->nj + (size_t)j]);
        fio_format_locks(c->locks[i], c->nj, lockcol, sizeof lockcol);
        fprintf(fp, ",%s\n", lockcol);
    }
}

int cmd_design(int argc, char **argv)
{
    static const struct option options[] = {
        { "free", required_argument, NULL, OPT_FREE }, { "count", required_argument, NULL, OPT_COUNT },
        { "candidates", required_argument, NULL, OPT_CANDIDATES }, { "grid", required_argument, NULL, OPT_GRID },
        { "family", required_argument, NULL, OPT_FAMILY }, { "noise-rel", required_argument, NULL, OPT_NOISE },
        { "against", required_argument, NULL, OPT_AGAINST }, { "out", required_argument, NULL, OPT_OUT },
        { "report", required_argument, NULL, OPT_REPORT }, { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "design", design_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_FORMAT | CO_THREADS, options,
                                     design_option, 0, 0 };
    cli_model_opts o;
    design_args a = { .noise = 0.01 };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &a, &first);
    if (pr >= 0) return pr;
    if (!a.free_list || !a.count) return cli_error("design: --free and --count are required");
    if (!!a.candidates == !!a.grid) return cli_error("design: give --candidates FILE or --grid");
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int nj = flex_arm_njoints(arm), index[IDENT_MAX_FREE], rc = EXIT_USAGE, nf;
    config_list cand = { .nj = nj }, against = { .nj = nj };
    unsigned locks = 0;
    double base[FLEX_MAX_JOINTS] = { 0 };
    char err[FIO_ERRLEN];
    int *chosen = NULL;
    double *pdeg = NULL;
    unsigned *plock = NULL;
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, &o);
    cli_outs_input(outs, "--candidates", a.candidates);
    cli_outs_input(outs, "--against", a.against);
    cli_outs_stdout(outs, "the design");
    cli_out *out = cli_outs_add(outs, "--out", a.out, CLI_OUT_STREAM);
    cli_out *report = cli_outs_add(outs, "--report", a.report, CLI_OUT_STREAM);
    if (cli_outs_open(outs)) goto done;
    if ((nf = free_indices(arm, a.free_list, index)) < 0) goto done;
    if (o.lock && fio_parse_locks(o.lock, nj, &locks, err, sizeof err)) { cli_error("--lock %s", err); goto done; }
    if (o.at && cli_parse_angles(o.at, nj, base, err, sizeof err)) { cli_error("--at %s", err); goto done; }
    if (a.candidates ? read_configs(&cand, a.candidates, locks) : grid_configs(&cand, a.grid, base, locks)) goto done;
    if (a.against && read_configs(&against, a.against, locks)) goto done;
    if (a.count > cand.n) { cli_error("design: --count %ld of %d candidates", a.count, cand.n); goto done; }
    chosen = malloc((size_t)a.count * sizeof *chosen);
    if (!chosen) { cli_error("out of memory"); goto done; }
    rc = EXIT_COMPUTE;
    if (ident_design_threads(arm, nf, index, cand.n, cand.deg, cand.locks, a.family, a.noise, (int)a.count, o.threads,
                             chosen, err)) {
        cli_fail(EXIT_COMPUTE, "design: %s", err);
        goto done;
    }
    double rel[IDENT_MAX_FREE], corr[IDENT_MAX_FREE * IDENT_MAX_FREE], ld;
    double ar[IDENT_MAX_FREE], ac[IDENT_MAX_FREE * IDENT_MAX_FREE], ald = NAN;
    pdeg = malloc((size_t)a.count * (size_t)nj * sizeof *pdeg);
    plock = malloc((size_t)a.count * sizeof *plock);
    if (!pdeg || !plock) { cli_error("out of memory"); goto done; }
    for (int k = 0; k < a.count; k++) {
        memcpy(&pdeg[(size_t)k * (size_t)nj], &cand.deg[(size_t)chosen[k] * (size_t)nj], (size_t)nj * sizeof *pdeg);
        plock[k] = cand.locks[chosen[k]];
    }
    ident_status st = ident_design_predict(arm, nf, index, (int)a.count, pdeg, plock, a.family, a.noise, rel, corr, &ld, err);
    if (st) { cli_fail(EXIT_COMPUTE, "design: %s", err); goto done; }
    if (against.n && ident_design_predict(arm, nf, index, against.n, against.deg, against.locks, a.family, a.noise, ar,
                                          ac, &ald, err)) {
        cli_fail(EXIT_COMPUTE, "--against: %s", err);
        goto done;
    }
    if (o.csv) {
        print_configs_csv(stdout, &cand, chosen, (int)a.count);
    } else {
        printf("D-optimal design: %ld of %d candidates, free", a.count, cand.n);
        for (int j = 0; j < nf; j++) printf(" %s", flex_arm_param_name(arm, index[j]));
        printf(", family %s, relative noise %g\n", a.family == 't' ? "t" : a.family == 'r' ? "r" : "t and r", a.noise);
        printf("%-8s", "config");
        for (int j = 0; j < nj; j++) printf(" %9s%d", "theta", j + 1);
        printf("  lock  (candidate)\n");
        for (int k = 0; k < a.count; k++) {
            char lockcol[3 * FLEX_MAX_JOINTS + 1];
            fio_format_locks(cand.locks[chosen[k]], nj, lockcol, sizeof lockcol);
            printf("d%-7d", k + 1);
            for (int j = 0; j < nj; j++) printf(" %10.4f", cand.deg[(size_t)chosen[k] * (size_t)nj + (size_t)j]);
            printf("  %-5s %s\n", lockcol[0] ? lockcol : "-", cand.id[chosen[k]]);
        }
        printf("predicted for this design:\n");
        print_prediction(arm, nf, index, rel, corr, ld);
        if (against.n) {
            printf("predicted for %s (%d configurations):\n", a.against, against.n);
            print_prediction(arm, nf, index, ar, ac, ald);
        }
    }
    if (a.report) {
        const char **ids = malloc((size_t)a.count * sizeof *ids);
        char words[600];
        if (!ids) { rc = cli_error("out of memory"); goto done; }
        for (int k = 0; k < a.count; k++) ids[k] = cand.id[chosen[k]];
        if (a.grid) snprintf(words, sizeof words, "the grid %s", a.grid);
        else snprintf(words, sizeof words, "the configurations of %s", a.candidates);
        report_design_input ri = { .arm = arm, .nfree = nf, .index = index, .family = a.family, .noise = a.noise,
                                   .locks = locks, .base_deg = base, .candidates = words, .ncand = cand.n,
                                   .count = (int)a.count, .deg = pdeg, .config_locks = plock, .cand_id = ids,
                                   .rel_se = rel, .corr = corr, .log10_det = ld, .against_path = a.against,
                                   .nagainst = against.n, .against_deg = against.deg, .against_rel_se = ar,
                                   .against_corr = ac, .against_log10_det = ald };
        int bad = report_design(report, &ri, err, sizeof err);
        free(ids);
        if (bad) { rc = cli_error("--report %s", err); goto done; }
    }
    if (out) print_configs_csv(cli_out_fp(out), &cand, chosen, (int)a.count);
    rc = cli_outs_commit(outs);   /* the table on stdout, then the files */
done:
    cli_outs_free(outs);
    free(pdeg);
    free(plock);
    free(chosen);
    free_list(&cand);
    free_list(&against);
    flex_arm_free(arm);
    return rc;
}

/* ---------------------------------------------------------------- sensitivity */

typedef struct {
    const char *free_list;
} sens_args;

static int sens_option(void *ctx, int id, const char *arg)
{
    sens_args *a = ctx;
    if (id != OPT_FREE) return EXIT_USAGE;
    a->free_list = arg;
    return 0;
}

/* One configuration's modes and sensitivities. */
static int sens_config(flex_ws *ws, const flex_arm *arm, const cli_model_opts *o, const char *id, const double *deg,
                       unsigned locks, int nf, const int *index, double unit)
{
    int nj = flex_arm_njoints(arm);
    double th[FLEX_MAX_JOINTS], g[FLEX_MAX_COORDS * IDENT_MAX_FREE];
    char err[IDENT_ERRLEN];
    for (int j = 0; j < nj; j++) th[j] = cli_rad(deg[j]);
    if (flex_ws_set_locks(ws, locks) != FLEX_OK) return cli_error("%s", flex_ws_errmsg(ws));
    if (flex_eval(ws, th, FLEX_WANT_SHAPES) != FLEX_OK) return cli_fail(EXIT_COMPUTE, "config %s: %s", id, flex_ws_errmsg(ws));
    if (ident_log_sensitivities(ws, nf, index, g, err)) return cli_fail(EXIT_COMPUTE, "config %s: %s", id, err);
    int nm = flex_nmodes(ws);
    const double *f = flex_freqs(ws);
    const flex_family *fam = flex_families(ws);
    fio_text t = { 0 };   /* the rows through the program's one number formatter */
    for (int m = 0; m < nm; m++) {
        char famtext[2] = { (char)fam[m], '\0' };
        if (o->csv) {
            fio_text_csv_field(&t, id);
            for (int j = 0; j < nj; j++) {
                fio_text_char(&t, ',');
                fio_text_g(&t, deg[j], 10);
            }
            fio_text_char(&t, ',');
            fio_text_long(&t, m + 1, 0);
            fio_text_char(&t, ',');
            fio_text_puts(&t, famtext);
            fio_text_char(&t, ',');
            fio_text_g(&t, f[m] * unit, 10);
            for (int j = 0; j < nf; j++) {
                fio_text_char(&t, ',');
                fio_text_g(&t, g[m + nm * j], 8);
            }
        } else {
            fio_text_pad(&t, id, -10);
            for (int j = 0; j < nj; j++) {
                fio_text_char(&t, ' ');
                fio_text_f(&t, deg[j], 9, 3);
            }
            fio_text_char(&t, ' ');
            fio_text_long(&t, m + 1, 5);
            fio_text_char(&t, ' ');
            fio_text_pad(&t, famtext, 3);
            fio_text_char(&t, ' ');
            fio_text_f(&t, f[m] * unit, 12, 6);
            for (int j = 0; j < nf; j++) {
                fio_text_char(&t, ' ');
                fio_text_f(&t, g[m + nm * j], 11, 5);
            }
        }
        fio_text_char(&t, '\n');
    }
    int bad = fio_text_write(&t, stdout);
    fio_text_free(&t);
    return bad ? cli_error("writing the output failed") : 0;
}

int cmd_sensitivity(int argc, char **argv)
{
    static const struct option options[] = { { "free", required_argument, NULL, OPT_FREE }, { NULL, 0, NULL, 0 } };
    static const cli_command cmd = { "sensitivity", sensitivity_usage,
                                     CO_ARM | CO_SET | CO_AT | CO_CONFIGS | CO_LOCK | CO_UNIT | CO_FORMAT, options,
                                     sens_option, 0, 0 };
    cli_model_opts o;
    sens_args a = { NULL };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &a, &first);
    if (pr >= 0) return pr;
    if (!a.free_list) return cli_error("sensitivity: --free NAME[,NAME...] is required");
    if (!!o.at == !!o.configs) return cli_error("sensitivity: give exactly one of --at or --configs");
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int nj = flex_arm_njoints(arm), index[IDENT_MAX_FREE], nf, rc = EXIT_USAGE;
    unsigned locks = 0;
    char err[FIO_ERRLEN];
    flex_ws *ws = flex_ws_new(arm);
    config_list c = { .nj = nj };
    if (!ws) { cli_error("out of memory"); goto done; }
    if ((nf = free_indices(arm, a.free_list, index)) < 0) goto done;
    if (o.lock && fio_parse_locks(o.lock, nj, &locks, err, sizeof err)) { cli_error("--lock %s", err); goto done; }
    if (o.at) {
        double deg[FLEX_MAX_JOINTS];
        if (cli_parse_angles(o.at, nj, deg, err, sizeof err)) { cli_error("--at %s", err); goto done; }
        if (add_config(&c, "at", deg, locks)) goto done;
    } else if (read_configs(&c, o.configs, locks)) goto done;
    double unit = cli_unit_factor(&o, arm);
    if (o.csv) {
        printf("config");
        fio_angle_header(stdout, nj);
        printf(",mode,family,freq");
        for (int j = 0; j < nf; j++) printf(",dlnf_dln_%s", flex_arm_param_name(arm, index[j]));
        putchar('\n');
    } else {
        printf("%-10s", "config");
        for (int j = 0; j < nj; j++) printf(" %8s%d", "theta", j + 1);
        printf(" %5s %3s %12s", "mode", "fam", ident_unit_name(o.unit));
        for (int j = 0; j < nf; j++) printf(" %11s", flex_arm_param_name(arm, index[j]));
        printf("   (d ln f / d ln p)\n");
    }
    rc = EXIT_OK;
    for (int i = 0; i < c.n && rc == EXIT_OK; i++)
        rc = sens_config(ws, arm, &o, c.id[i], &c.deg[(size_t)i * (size_t)nj], c.locks[i], nf, index, unit);
    if (rc == EXIT_OK && fflush(stdout) != 0) rc = cli_error("writing the output failed");
done:
    free_list(&c);
    flex_ws_free(ws);
    flex_arm_free(arm);
    return rc;
}
