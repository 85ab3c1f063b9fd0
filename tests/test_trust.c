/* Black-box tests of what makes a calibration trustworthy (docs/cli.md, "Trustworthy fits"):
 * the default command reaches the global optimum and recovers known truths, the report shows
 * the other minima, robust losses survive spurious peaks, cross-validation equals a reference
 * refitted fold by fold, the 95% intervals cover the truth, the experiment design keeps what
 * it predicts, compare and sensitivity give the numbers an independent route gives. Each
 * truth is simulated by `flexid simulate` and every reference is computed here from other
 * commands (fold files, --params-in --evaluate, finite differences of `flexid freq`). */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli_harness.h"

/* The four parameters of the default fit, in this order everywhere below. */
static const char *const NAMES[4] = {"k", "kt", "m", "jtip"};

/* The Table 3 optimum (fits/table3.params.csv), the truth of the 4-configuration sets. */
static const double TABLE3_OPT[4] = {0.8743093, 0.6017983, 0.4299309, 0.0475212};

/* Table 3's configurations: tangential peaks, joints 2 and 3 locked. */
static const char TABLE3_CONFIGS[] = "config,theta1_deg,theta2_deg,theta3_deg,lock\n"
                                     "c1,0,56.27,62.20,2 3\n"
                                     "c2,0,111.82,36.23,2 3\n"
                                     "c3,0,77.64,25.95,2 3\n"
                                     "c4,0,90,0,2 3\n";

/* ------------------------------------------------------------------------------------------
 * Runs and files.
 * ---------------------------------------------------------------------------------------- */

/* Runs flexid with the arguments; 1 when it exited 0 with nothing non-finite printed. */
static int run_ok(struct run *r, const struct args *a, const char *what)
{
    run_args(r, a, NULL, 0);
    int ok = CHECK(r, r->status == 0, "%s: exit status %d, want 0", what, r->status);
    ok &= CHECK(r, !has_nonfinite_token(r->out), "%s: NaN or inf on stdout", what);
    return ok;
}

/* `--set NAME=VALUE` for each of the four parameters, into a (strings kept in sets). */
static void add_sets(struct args *a, char sets[4][64], const double *v)
{
    for (int j = 0; j < 4; j++) {
        snprintf(sets[j], sizeof sets[j], "%s=%.10g", NAMES[j], v[j]);
        args_add(a, "--set", sets[j], NULL);
    }
}

/* A column of a CSV file by name, as numbers, row by row (NAN for an empty field). */
struct table {
    struct csv c;
    char *text;
};

static int table_read(struct table *t, const char *path)
{
    t->text = slurp(path, NULL);
    if (!t->text) {
        memset(&t->c, 0, sizeof t->c);
        return 0;
    }
    csv_parse(&t->c, t->text);
    return t->c.n > 1;
}

static void table_free(struct table *t)
{
    csv_free(&t->c);
    free(t->text);
}

static double table_num(const struct table *t, size_t row, const char *col)
{
    double v;
    const char *s = csv_get(&t->c, row, csv_col(&t->c, col));
    return parse_num(s, &v) ? v : NAN;
}

/* The row of a --params-out file whose name is `name`, 0 if none. */
static size_t param_row(const struct table *t, const char *name)
{
    long cn = csv_col(&t->c, "name");
    for (size_t i = 1; i < t->c.n; i++)
        if (!strcmp(csv_get(&t->c, i, cn), name))
            return i;
    return 0;
}

/* The four fitted values (and standard errors, intervals) of a --params-out file. */
struct fitted {
    double v[4], se[4], lo[4], hi[4];
};

static int read_fitted(struct run *r, const char *path, struct fitted *f)
{
    struct table t;
    int ok = CHECK(r, table_read(&t, path), "cannot read the parameters file %s", path);
    for (int j = 0; ok && j < 4; j++) {
        size_t i = param_row(&t, NAMES[j]);
        ok &= CHECK(r, i > 0, "%s: no row for %s", path, NAMES[j]);
        if (!i)
            break;
        f->v[j] = table_num(&t, i, "value");
        f->se[j] = table_num(&t, i, "stderr");
        f->lo[j] = table_num(&t, i, "ci_low");
        f->hi[j] = table_num(&t, i, "ci_high");
        ok &= CHECK(r, isfinite(f->v[j]), "%s: %s has no finite value", path, NAMES[j]);
    }
    table_free(&t);
    return ok;
}

/* The number after `key` in the first line of text that starts with `line_start`. */
static double number_after(const char *text, const char *line_start, const char *key)
{
    for (const char *p = text; p && *p; p = strchr(p, '\n'), p = p ? p + 1 : NULL) {
        if (strncmp(p, line_start, strlen(line_start)))
            continue;
        const char *end = strchr(p, '\n'), *k = strstr(p, key);
        if (k && (!end || k < end))
            return strtod(k + strlen(key), NULL);
    }
    return NAN;
}

/* Writes a simulated measured-peaks file. configs: a count ("8") or a configurations file. */
static int simulate(const char *out, const char *configs, int at_configs, const char *family, double noise, int seed,
                    const double *truth)
{
    struct run r;
    struct args a = {0};
    char sets[4][64], ns[32], ss[16];
    snprintf(ns, sizeof ns, "%g", noise);
    snprintf(ss, sizeof ss, "%d", seed);
    args_add(&a, "simulate", at_configs ? "--at-configs" : "--configs", configs, "--noise", ns, "--seed", ss,
             "--out", out, NULL);
    if (family)
        args_add(&a, "--family", family, NULL);
    add_sets(&a, sets, truth);
    int ok = run_ok(&r, &a, "simulate");
    run_free(&r);
    return ok;
}

/* Drops the sigma column of a simulated file (the paper's data have none: the noise is then
 * estimated from the residuals and the intervals take the t-quantile). */
static void strip_sigma(const char *path)
{
    struct table t;
    assert_true(table_read(&t, path));
    long cs = csv_col(&t.c, "sigma");
    struct buf b = {0};
    for (size_t i = 0; i < t.c.n; i++) {
        const char *sep = "";
        for (size_t k = 0; k < t.c.rows[i].n; k++)
            if ((long)k != cs) {
                buf_printf(&b, "%s%s", sep, t.c.rows[i].f[k]);
                sep = ",";
            }
        buf_str(&b, "\n");
    }
    write_text(path, b.p);
    free(b.p);
    table_free(&t);
}

/* A default fit (every option at its default but --free), its parameters into *f and the
 * report's cost after the fit into *cost. */
static int default_fit(struct run *r, const char *data, const char *params, struct fitted *f, double *cost,
                       const char *const *extra)
{
    struct args a = {0};
    args_add(&a, "fit", data, "--params-out", params, NULL);
    args_list(&a, extra);
    int ok = run_ok(r, &a, "default fit") && read_fitted(r, params, f);
    if (cost)
        *cost = number_after(r->out, "after:", "cost ");
    return ok;
}

/* ------------------------------------------------------------------------------------------
 * 1. The default command: the right answer without options.
 * ---------------------------------------------------------------------------------------- */

/* Truths spread over the parameters' ranges (the first is datasets/synthetic.csv's, the
 * last has kt > k); the default search starts at the reference arm's values, jtip = 0. */
static const double TRUTHS[6][4] = {
    {0.6, 0.4, 0.3, 0.015}, {1, 0.75, 0.3846, 0.02}, {0.3, 0.2, 0.5, 0.005},
    {2, 1.5, 0.2, 0.05},    {0.8743, 0.6018, 0.43, 0.0475}, {0.5, 1.2, 0.8, 0.03},
};

static void test_default_recovers_truth(void **state)
{
    (void)state;
    char data[PATH_CAP], params[PATH_CAP];
    tmp_path(data, sizeof data, "recover.csv");
    tmp_path(params, sizeof params, "recover.params.csv");
    for (int t = 0; t < 6; t++)
        for (int seed = 1; seed <= 2; seed++) {
            struct run r;
            struct fitted f;
            if (!simulate(data, "8", 0, NULL, 0.002, seed, TRUTHS[t]))
                continue;
            if (default_fit(&r, data, params, &f, NULL, NULL))
                for (int j = 0; j < 4; j++)
                    CHECK(&r, near(f.v[j], TRUTHS[t][j], 0.03, 0),
                          "truth %d seed %d (8 configurations, 0.2%% noise): %s = %.6g, truth %.6g (%.2f%% off, "
                          "allowed 3%%)", t + 1, seed, NAMES[j], f.v[j], TRUTHS[t][j],
                          100 * (f.v[j] / TRUTHS[t][j] - 1));
            run_free(&r);
        }
}

/* At the noise of datasets/synthetic.csv (0.5%) the estimate is a few SE from the truth, so
 * the check is the search itself: the default reaches a cost no higher than a local search
 * started at the truth, which lands in the truth's basin. */
static void test_default_reaches_global_optimum(void **state)
{
    (void)state;
    char data[PATH_CAP], params[PATH_CAP];
    tmp_path(data, sizeof data, "optimum.csv");
    tmp_path(params, sizeof params, "optimum.params.csv");
    for (int t = 0; t < 6; t++) {
        struct run r, r1;
        struct fitted f, f1;
        double cost, cost1;
        char sets[4][64];
        if (!simulate(data, "8", 0, NULL, 0.005, 1, TRUTHS[t]))
            continue;
        int ok = default_fit(&r, data, params, &f, &cost, NULL);
        struct args a = {0};
        args_add(&a, "fit", data, "--starts", "1", "--params-out", params, NULL);
        add_sets(&a, sets, TRUTHS[t]);
        ok &= run_ok(&r1, &a, "fit started at the truth") && read_fitted(&r1, params, &f1);
        cost1 = number_after(r1.out, "after:", "cost ");
        if (ok)
            CHECK(&r, isfinite(cost) && isfinite(cost1) && cost <= cost1 * (1 + 1e-6),
                  "truth %d (0.5%% noise): the default fit ends at cost %.9g, a local search from the truth at "
                  "%.9g", t + 1, cost, cost1);
        run_free(&r);
        run_free(&r1);
    }
}

/* Table 3 from its committed spec: the 7.76% optimum, the 8.97% runner-up the data cannot
 * reject, said in the verdict; intervals from the t-quantile at 7 degrees of freedom. */
static void test_table3_defaults(void **state)
{
    (void)state;
    char params[PATH_CAP];
    tmp_path(params, sizeof params, "table3.params.csv");
    struct run r;
    struct fitted f;
    struct args a = {0};
    args_add(&a, "fit", "fits/table3.fit", "--params-out", params, NULL);
    if (run_ok(&r, &a, "fit fits/table3.fit") && read_fitted(&r, params, &f)) {
        double rms = number_after(r.out, "after:", "residual ");
        CHECK(&r, fabs(rms - 7.76) < 0.005, "after-fit RMS %.4g%%, want 7.76%%", rms);
        for (int j = 0; j < 4; j++)
            CHECK(&r, near(f.v[j], TABLE3_OPT[j], 1e-5, 0), "%s = %.8g, the optimum has %.8g", NAMES[j], f.v[j],
                  TABLE3_OPT[j]);
        CHECK(&r, strstr(r.out, "Verdict: another minimum as good") != NULL,
              "the verdict does not say another minimum is as good");
        const char *mins = strstr(r.out, "Minima found");
        int second = 0;
        if (mins) {   /* the second row of the minima table: 2, its starts, cost, 8.97%, LR 0.2 */
            const char *row = strstr(mins, "\n  2 ");
            int n, starts;
            double cost, rms2, lr;
            second = row && sscanf(row, " %d %d %lf %lf%% %lf", &n, &starts, &cost, &rms2, &lr) == 5 &&
                     fabs(rms2 - 8.97) < 0.005 && fabs(lr - 0.20) < 0.01 && starts >= 2;
        }
        CHECK(&r, second, "the report does not list the second minimum (RMS 8.97%%, likelihood ratio 0.2)");
        /* t(0.975, 7) = 2.364624: 11 peaks, 4 parameters. Intervals symmetric in ln p, but in p
         * for jtip, whose range starts at 0 and so is searched on a linear scale */
        for (int j = 0; j < 4; j++) {
            int lin = j == 3;
            double up = lin ? f.hi[j] - f.v[j] : log(f.hi[j] / f.v[j]), down = lin ? f.v[j] - f.lo[j] : log(f.v[j] / f.lo[j]);
            double q = up / (lin ? f.se[j] : f.se[j] / f.v[j]);
            CHECK(&r, fabs(q - 2.364624) < 2e-3, "%s: interval half-width %.5g standard errors, want the t-quantile "
                  "2.3646 at 7 degrees of freedom", NAMES[j], q);
            CHECK(&r, near(down, up, 1e-3, 1e-9), "%s: interval [%g, %g] not symmetric about %g", NAMES[j], f.lo[j],
                  f.hi[j], f.v[j]);
        }
    }
    run_free(&r);
}

/* ------------------------------------------------------------------------------------------
 * 2. Two spurious peaks: a robust loss keeps the truth and flags exactly them.
 * ---------------------------------------------------------------------------------------- */

static void test_spurious_peaks(void **state)
{
    (void)state;
    static const double truth[4] = {0.6, 0.4, 0.3, 0.015};
    char data[PATH_CAP], params[PATH_CAP], resid[PATH_CAP];
    tmp_path(data, sizeof data, "spurious.csv");
    tmp_path(params, sizeof params, "spurious.params.csv");
    tmp_path(resid, sizeof resid, "spurious.resid.csv");
    if (!simulate(data, "8", 0, NULL, 0.005, 3, truth))
        return;
    /* the highest peak of configurations s1 and s2 replaced by one 16% below it (a test-stand
     * resonance where the real mode was not seen): each pairs with that mode unless refused */
    struct table t;
    assert_true(table_read(&t, data));
    long cc = csv_col(&t.c, "config"), cf = csv_col(&t.c, "freq"), cs = csv_col(&t.c, "sigma");
    size_t top[2] = {0, 0};
    double topf[2] = {0, 0};
    for (size_t i = 1; i < t.c.n; i++)
        for (int k = 0; k < 2; k++) {
            double f = table_num(&t, i, "freq");
            if (!strcmp(csv_get(&t.c, i, cc), k ? "s2" : "s1") && f > topf[k]) {
                topf[k] = f;
                top[k] = i;
            }
        }
    assert_true(top[0] > 0 && top[1] > 0);
    struct buf b = {0};
    for (size_t i = 0; i < t.c.n; i++) {
        for (size_t k = 0; k < t.c.rows[i].n; k++) {
            const char *field = t.c.rows[i].f[k];
            char num[64];
            int which = i == top[0] ? 0 : i == top[1] ? 1 : -1;
            if (which >= 0 && (long)k == cf) {
                snprintf(num, sizeof num, "%.6g", 0.84 * topf[which]);
                field = num;
            } else if (which >= 0 && (long)k == cs) {
                snprintf(num, sizeof num, "%.6g", 0.005 * 0.84 * topf[which]);
                field = num;
            }
            buf_printf(&b, "%s%s", k ? "," : "", field);
        }
        buf_str(&b, "\n");
    }
    write_text(data, b.p);
    free(b.p);
    table_free(&t);

    static const char *const losses[] = {"cauchy", "soft_l1"};
    for (int l = 0; l < 2; l++) {
        struct run r;
        struct fitted f;
        const char *extra[] = {"--loss", losses[l], "--residuals-out", resid, NULL};
        if (default_fit(&r, data, params, &f, NULL, extra)) {
            for (int j = 0; j < 4; j++)
                CHECK(&r, near(f.v[j], truth[j], 0.03, 0), "--loss %s: %s = %.6g, truth %.6g (%.2f%% off, allowed 3%%)",
                      losses[l], NAMES[j], f.v[j], truth[j], 100 * (f.v[j] / truth[j] - 1));
            struct table rt;
            if (CHECK(&r, table_read(&rt, resid), "--loss %s: no residuals file", losses[l])) {
                long fl = csv_col(&rt.c, "flag");
                int flagged = 0, right = 0;
                for (size_t i = 1; i < rt.c.n; i++) {
                    if (!*csv_get(&rt.c, i, fl))
                        continue;
                    flagged++;
                    right += i == top[0] || i == top[1];   /* residual rows are in input order */
                }
                CHECK(&r, flagged == 2 && right == 2, "--loss %s: %d peaks flagged, %d of them the spurious ones; want "
                      "exactly the 2", losses[l], flagged, right);
                table_free(&rt);
            }
            CHECK(&r, strstr(r.out, "2 outlier peaks") != NULL, "--loss %s: the verdict does not name 2 outliers",
                  losses[l]);
        }
        run_free(&r);
    }
    /* the same data with the l2 loss: pulled beyond 3%, and the report says so */
    struct run r;
    struct fitted f;
    if (default_fit(&r, data, params, &f, NULL, NULL)) {
        double worst = 0;
        for (int j = 0; j < 4; j++)
            worst = fmax(worst, fabs(f.v[j] / truth[j] - 1));
        CHECK(&r, worst > 0.03, "l2 loss: every parameter within 3%% (%.2f%%): the spurious peaks do not test the loss",
              100 * worst);
        CHECK(&r, strstr(r.out, "Warnings: none") == NULL && strstr(r.out, "--loss cauchy") != NULL,
              "l2 loss: the report does not point at a robust loss");
    }
    run_free(&r);
}

/* ------------------------------------------------------------------------------------------
 * 3. Cross-validation against folds refitted one by one.
 * ---------------------------------------------------------------------------------------- */

/* The held-out residuals of configuration `config` predicted by the parameters in params:
 * `fit HELD.csv --params-in P --evaluate --residuals-out R`; sum of squares and count. */
static int held_out(const char *held, const char *params, const char *resid, double *ss, int *n)
{
    struct run r;
    struct args a = {0};
    args_add(&a, "fit", held, "--params-in", params, "--evaluate", "--residuals-out", resid, NULL);
    int ok = run_ok(&r, &a, "evaluate a held-out configuration");
    struct table t;
    if (ok && CHECK(&r, table_read(&t, resid), "no residuals in %s", resid)) {
        for (size_t i = 1; i < t.c.n; i++) {
            double rel = table_num(&t, i, "residual_rel");
            *ss += isfinite(rel) ? rel * rel : 1;   /* unpaired: a 100% residual */
            (*n)++;
        }
        table_free(&t);
    }
    run_free(&r);
    return ok;
}

static void test_cv_equals_fold_reference(void **state)
{
    (void)state;
    static const char *const configs[4] = {"c1", "c2", "c3", "c4"};
    char *text = slurp("datasets/table3.csv", NULL);
    assert_non_null(text);
    char fold[PATH_CAP], held[PATH_CAP], params[PATH_CAP], resid[PATH_CAP], full[PATH_CAP];
    tmp_path(fold, sizeof fold, "fold.csv");
    tmp_path(held, sizeof held, "held.csv");
    tmp_path(params, sizeof params, "fold.params.csv");
    tmp_path(resid, sizeof resid, "held.resid.csv");
    tmp_path(full, sizeof full, "full.params.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "fit", "fits/table3.fit", "--cv", "--params-out", full, NULL);
    if (!run_ok(&r, &a, "fit fits/table3.fit --cv")) {
        run_free(&r);
        free(text);
        return;
    }
    double cv = number_after(r.out, "prediction RMS over all", ":");
    double honest_ss = 0, leaky_ss = 0;
    int honest_n = 0, leaky_n = 0;
    for (int c = 0; c < 4; c++) {
        /* the fold without configuration c, and c alone (header and comment lines in both) */
        struct buf fb = {0}, hb = {0};
        for (const char *p = text; *p;) {
            const char *e = strchr(p, '\n');
            size_t len = e ? (size_t)(e - p + 1) : strlen(p);
            int is_c = !strncmp(p, configs[c], 2) && p[2] == ',';
            int other = !is_c && p[0] == 'c' && p[1] >= '1' && p[1] <= '4' && p[2] == ',';
            if (!other)
                buf_add(&hb, p, len);
            if (!is_c)
                buf_add(&fb, p, len);
            p += len;
        }
        write_text(fold, fb.p);
        write_text(held, hb.p);
        free(fb.p);
        free(hb.p);
        /* honest: the fold fitted as the spec fits the whole set, from its initial values */
        struct run f;
        struct args fa = {0};
        args_add(&fa, "fit", fold, "--free", "k,kt,m,jtip", "--bound", "jtip=0:0.1", "--algo", "bobyqa", "--seed",
                 "1", "--params-out", params, NULL);
        double ss = 0;
        int n = 0;
        if (run_ok(&f, &fa, "fold fit") && held_out(held, params, resid, &ss, &n)) {
            char label[16];
            snprintf(label, sizeof label, "%s ", configs[c]);
            /* the per-configuration row of the report: config, peaks, in fit, left out, unpaired */
            const char *row = strstr(r.out, "Leave-one-configuration-out");
            row = row ? strstr(row, label) : NULL;
            double in_fit, left;
            int peaks;
            int got = row && sscanf(row + strlen(label), " %d %lf%% %lf%%", &peaks, &in_fit, &left) == 3;
            CHECK(&r, got && fabs(left - 100 * sqrt(ss / n)) < 0.006,
                  "fold %s: --cv says %.4g%% for the left-out peaks, the fold refitted alone %.4f%%", configs[c],
                  got ? left : NAN, 100 * sqrt(ss / n));
            honest_ss += ss;
            honest_n += n;
        }
        run_free(&f);
        /* leaky: the fold refitted from the full-data optimum with one start */
        struct args la = {0};
        args_add(&la, "fit", fold, "--params-in", full, "--starts", "1", "--free", "k,kt,m,jtip", "--bound",
                 "jtip=0:0.1", "--algo", "bobyqa", "--params-out", params, NULL);
        ss = 0;
        n = 0;
        if (run_ok(&f, &la, "leaky fold fit") && held_out(held, params, resid, &ss, &n)) {
            leaky_ss += ss;
            leaky_n += n;
        }
        run_free(&f);
    }
    double honest = 100 * sqrt(honest_ss / honest_n), leaky = 100 * sqrt(leaky_ss / leaky_n);
    CHECK(&r, honest_n == 11 && fabs(cv - honest) < 0.006, "--cv %.4g%%, the folds refitted one by one %.4f%% (%d peaks)",
          cv, honest, honest_n);
    CHECK(&r, leaky_n == 11 && leaky < honest - 1, "the leaky reference (folds from the full optimum, one start) "
          "%.2f%% is not clearly below the honest %.2f%%: this set does not show the leak", leaky, honest);
    run_free(&r);
    free(text);
}

/* ------------------------------------------------------------------------------------------
 * 4. The 95% intervals cover the truth.
 * ---------------------------------------------------------------------------------------- */

/* 30 simulated sets on Table 3's design (4 configurations, 12 tangential peaks, joints 2 and 3
 * locked) around its optimum, 2% noise, no sigma: 120 intervals. */
static void test_interval_coverage(void **state)
{
    (void)state;
    char configs[PATH_CAP], data[PATH_CAP], params[PATH_CAP];
    tmp_text(configs, sizeof configs, "t3configs.csv", TABLE3_CONFIGS);
    tmp_path(data, sizeof data, "coverage.csv");
    tmp_path(params, sizeof params, "coverage.params.csv");
    int hit = 0, total = 0;
    for (int seed = 1; seed <= 30; seed++) {
        struct run r;
        struct fitted f;
        if (!simulate(data, configs, 1, "t", 0.02, seed, TABLE3_OPT))
            continue;
        strip_sigma(data);
        if (default_fit(&r, data, params, &f, NULL, NULL))
            for (int j = 0; j < 4; j++) {
                total++;
                hit += f.lo[j] <= TABLE3_OPT[j] && TABLE3_OPT[j] <= f.hi[j];
            }
        run_free(&r);
    }
    double cover = total ? (double)hit / total : 0;
    CHECK(NULL, total == 120 && cover >= 0.90 && cover <= 1.0,
          "95%% intervals hold the truth in %d of %d cases (%.1f%%), want 90-100%% of 120", hit, total, 100 * cover);
}

/* ------------------------------------------------------------------------------------------
 * 5. Experiment design, confirmed by simulated fits.
 * ---------------------------------------------------------------------------------------- */

/* The spread of ln kt over `n` simulated fits of a design (1% noise). */
static double kt_spread(const char *configs, const char *data, const char *params, int n)
{
    double s = 0, s2 = 0;
    int got = 0;
    for (int seed = 1; seed <= n; seed++) {
        struct run r;
        struct fitted f;
        if (!simulate(data, configs, 1, "t", 0.01, seed, TABLE3_OPT))
            continue;
        if (default_fit(&r, data, params, &f, NULL, NULL)) {
            double x = log(f.v[1]);
            s += x;
            s2 += x * x;
            got++;
        }
        run_free(&r);
    }
    return got == n ? sqrt((s2 - s * s / n) / (n - 1)) : NAN;
}

static void test_design_halves_kt_error(void **state)
{
    (void)state;
    char t3[PATH_CAP], design[PATH_CAP], data[PATH_CAP], params[PATH_CAP];
    tmp_text(t3, sizeof t3, "t3design.csv", TABLE3_CONFIGS);
    tmp_path(design, sizeof design, "design.csv");
    tmp_path(data, sizeof data, "design-sim.csv");
    tmp_path(params, sizeof params, "design.params.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "design", "--free", "k,kt,m,jtip", "--count", "4", "--grid", "th2=-180:180:50,th3=-180:180:50",
             "--lock", "2,3", "--family", "t", "--params-in", "fits/table3.params.csv", "--against", t3, "--out",
             design, NULL);
    if (!run_ok(&r, &a, "design")) {
        run_free(&r);
        return;
    }
    /* "relative standard errors: k 1.32% kt 1.67% ...": the design's, then --against's */
    const char *first = strstr(r.out, "relative standard errors:");
    const char *second = first ? strstr(first + 1, "relative standard errors:") : NULL;
    const char *k1 = first ? strstr(first, " kt ") : NULL, *k2 = second ? strstr(second, " kt ") : NULL;
    double kt_design = k1 ? strtod(k1 + 4, NULL) : NAN, kt_t3 = k2 ? strtod(k2 + 4, NULL) : NAN;
    int ok = CHECK(&r, kt_design > 0 && kt_t3 > 0 && kt_design <= 0.5 * kt_t3,
                   "predicted kt relative SE %.3g%% for the design, %.3g%% for Table 3's four: want at most half",
                   kt_design, kt_t3);
    struct table t;
    ok &= CHECK(&r, table_read(&t, design) && t.c.n == 5, "--out %s: want 4 configurations", design);
    table_free(&t);
    if (ok) {
        /* 16 fits each: the spread of ln kt estimates the relative SE within about 20% */
        double sd_design = kt_spread(design, data, params, 16), sd_t3 = kt_spread(t3, data, params, 16);
        CHECK(&r, sd_design <= 0.6 * sd_t3, "simulated fits: kt spreads %.3g%% on the design, %.3g%% on Table 3's: "
              "want the design well below (prediction %.3g%% vs %.3g%%)", 100 * sd_design, 100 * sd_t3, kt_design,
              kt_t3);
        CHECK(&r, sd_design > 0.6e-2 * kt_design && sd_design < 1.6e-2 * kt_design,
              "simulated kt spread %.3g%% on the design, predicted %.3g%%", 100 * sd_design, kt_design);
        CHECK(&r, sd_t3 > 0.6e-2 * kt_t3 && sd_t3 < 1.6e-2 * kt_t3, "simulated kt spread %.3g%% on Table 3's, "
              "predicted %.3g%%", 100 * sd_t3, kt_t3);
    }
    run_free(&r);
}

/* ------------------------------------------------------------------------------------------
 * 6. compare, sensitivity, profile and bootstrap.
 * ---------------------------------------------------------------------------------------- */

static void test_compare_table3(void **state)
{
    (void)state;
    char out[PATH_CAP];
    tmp_path(out, sizeof out, "compare.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "compare", "datasets/table3.csv", "--model", "base:k,kt,m,jtip", "--model", "km:k,m", "--model",
             "kmj:k,m,jtip", "--bound", "jtip=0:0.1", "--format", "csv", NULL);
    if (run_ok(&r, &a, "compare") && CHECK(&r, write_file(out, r.out, r.out_len), "cannot write %s", out)) {
        struct table t;
        char head[128];
        first_line(r.out, head, sizeof head);
        CHECK(&r, !strncmp(head, "model,nparams,rms,cv_rms,cv_unpaired,aicc,bic", 45),
              "header \"%s\" does not start with the interface's columns", head);
        if (CHECK(&r, table_read(&t, out) && t.c.n == 4, "want 3 model rows")) {
            /* base: the fit of fits/table3.fit and its honest CV; km cannot predict 3 peaks */
            CHECK(&r, fabs(table_num(&t, 1, "rms") - 0.077563) < 5e-6 && fabs(table_num(&t, 1, "cv_rms") - 0.128967) < 5e-5,
                  "base: rms %g cv %g, want 0.077563 and 0.128967 (fit fits/table3.fit --cv)", table_num(&t, 1, "rms"),
                  table_num(&t, 1, "cv_rms"));
            CHECK(&r, table_num(&t, 2, "cv_unpaired") == 3 && table_num(&t, 2, "cv_rms") > 0.5,
                  "km: %g held-out peaks unpaired, cv %g: want 3 and the honest figure above 50%%",
                  table_num(&t, 2, "cv_unpaired"), table_num(&t, 2, "cv_rms"));
            CHECK(&r, table_num(&t, 1, "nparams") == 4 && table_num(&t, 2, "nparams") == 2 &&
                      table_num(&t, 3, "nparams") == 3, "nparams column wrong");
            /* AICc from the fit's own cost: n ln(S/n) + 2p + 2p(p+1)/(n-p-1), n = 11 */
            double rms = table_num(&t, 3, "rms"), aicc = table_num(&t, 3, "aicc");
            double s = rms * rms * 11, want = 11 * log(s / 11) + 6 + 24.0 / 7;
            CHECK(&r, fabs(aicc - want) < 2e-3, "kmj: AICc %g, from its RMS %g: %g", aicc, rms, want);
        }
        table_free(&t);
    }
    run_free(&r);
}

/* d ln f / d ln p against central differences of `flexid freq` at p (1 +- h). */
static void test_sensitivity_finite_differences(void **state)
{
    (void)state;
    static const char at[] = "0,56.27,62.20";
    struct run r;
    struct args a = {0};
    args_add(&a, "sensitivity", "--at", at, "--lock", "2,3", "--free", "k,kt,m,jtip", "--params-in",
             "fits/table3.params.csv", "--format", "csv", NULL);
    if (!run_ok(&r, &a, "sensitivity")) {
        run_free(&r);
        return;
    }
    char path[PATH_CAP];
    tmp_path(path, sizeof path, "sens.csv");
    write_text(path, r.out);
    struct table s;
    assert_true(table_read(&s, path));
    const double h = 1e-4;
    int checked = 0;
    for (int j = 0; j < 4; j++) {
        double f[2][16];
        int nm = 0;
        for (int side = 0; side < 2; side++) {
            struct run q;
            struct args fa = {0};
            char set[64];
            snprintf(set, sizeof set, "%s=%.15g", NAMES[j], TABLE3_OPT[j] * (side ? 1 + h : 1 - h));
            /* the other parameters from the file, then this one moved */
            args_add(&fa, "freq", "--at", at, "--lock", "2,3", "--params-in", "fits/table3.params.csv", "--set", set,
                     "--format", "csv", NULL);
            char fp[PATH_CAP];
            tmp_path(fp, sizeof fp, "fd.csv");
            if (run_ok(&q, &fa, "freq") && write_file(fp, q.out, q.out_len)) {
                struct table t;
                if (table_read(&t, fp))
                    for (size_t i = 1; i < t.c.n && i <= 16; i++)
                        f[side][i - 1] = table_num(&t, i, "freq");
                nm = (int)t.c.n - 1;
                table_free(&t);
            }
            run_free(&q);
        }
        char col[32];
        snprintf(col, sizeof col, "dlnf_dln_%s", NAMES[j]);
        for (int m = 0; m < nm && m + 1 < (int)s.c.n; m++) {
            if (!(f[0][m] > 0))
                continue;   /* rigid modes */
            /* p moved by exactly the factor: the file's value differs from TABLE3_OPT beyond 7 digits */
            double fd = (log(f[1][m]) - log(f[0][m])) / (log1p(h) - log1p(-h));
            double an = table_num(&s, (size_t)m + 1, col);
            CHECK(&r, fabs(an - fd) < 2e-4 * fmax(1, fabs(fd)), "mode %d: %s %.8g, finite differences %.8g", m + 1, col,
                  an, fd);
            checked++;
        }
    }
    CHECK(&r, checked >= 12, "only %d sensitivities compared", checked);
    table_free(&s);
    run_free(&r);
}

static void test_profile_and_bootstrap(void **state)
{
    (void)state;
    char params[PATH_CAP];
    tmp_path(params, sizeof params, "profile.params.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "fit", "fits/table3.fit", "--profile", "--bootstrap", "40", "--params-out", params, NULL);
    if (run_ok(&r, &a, "fit --profile --bootstrap 40")) {
        struct table t;
        if (CHECK(&r, table_read(&t, params), "no parameters file")) {
            for (int j = 0; j < 4; j++) {
                size_t i = param_row(&t, NAMES[j]);
                double v = table_num(&t, i, "value"), lo = table_num(&t, i, "ci_low"), hi = table_num(&t, i, "ci_high");
                double sd = table_num(&t, i, "boot_sd"), bl = table_num(&t, i, "boot_low"), bh = table_num(&t, i, "boot_high");
                CHECK(&r, i > 0 && lo < v && v < hi, "%s: profile interval [%g, %g] does not hold the value %g", NAMES[j],
                      lo, hi, v);
                CHECK(&r, sd > 0 && bl < bh && isfinite(sd), "%s: bootstrap sd %g, range [%g, %g]", NAMES[j], sd, bl, bh);
            }
            /* the 8.97% minimum has a cost below the interval level: k's interval spans it */
            size_t ik = param_row(&t, "k");
            CHECK(&r, table_num(&t, ik, "ci_low") <= 0.3616, "k: profile interval from %g does not reach the second "
                  "minimum's 0.3615", table_num(&t, ik, "ci_low"));
            table_free(&t);
        }
    }
    run_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_recovers_truth),
        cmocka_unit_test(test_default_reaches_global_optimum),
        cmocka_unit_test(test_table3_defaults),
        cmocka_unit_test(test_spurious_peaks),
        cmocka_unit_test(test_cv_equals_fold_reference),
        cmocka_unit_test(test_interval_coverage),
        cmocka_unit_test(test_design_halves_kt_error),
        cmocka_unit_test(test_compare_table3),
        cmocka_unit_test(test_sensitivity_finite_differences),
        cmocka_unit_test(test_profile_and_bootstrap),
    };
    return cmocka_run_group_tests(tests, harness_setup, harness_teardown);
}
