/* Black-box tests of measurement campaigns and of reusing results (docs/cli.md, "Measurement
 * campaigns"): manifests and their refusals, `peaks --campaign` and `fit --campaign` on sweeps
 * made by `flexid simulate --sweep` from a known truth (omega included), pairing that knows what
 * each test can show, frequencies kept in their unit, --arm-out read back by --arm,
 * --configs-out, --params-in. */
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

/* The truth of the simulated campaign: stiffness and mass ratios, tip inertia and the
 * absolute scale (rad/s per normalized unit), and the tests it was measured with. */
static const char *const TRUTH_SETS[] = {"--set", "k=0.6", "--set", "kt=0.4", "--set", "m=0.3", "--set", "jtip=0.015",
                                         "--set", "omega=8.2", NULL};
static const double TRUTH[5] = {0.6, 0.4, 0.3, 0.015, 8.2};
static const char *const NAMES[5] = {"k", "kt", "m", "jtip", "omega"};

struct test_spec {
    const char *at, *lock, *input, *output;
};
static const struct test_spec TESTS[] = {
    {"0,60,60", "2 3", "tau1", "tip.at"},  {"0,90,0", "2 3", "tau1", "tip.at"},   {"0,60,60", "", "tau2", "tip.ar"},
    {"0,120,-60", "", "tau2", "elbow.ar"}, {"0,45,90", "1", "tau3", "tip.ar"},     {"0,100,30", "2 3", "tau1", "elbow.at"},
    {"0,75,-45", "", "tau1", "tip.at"},    {"0,30,120", "1 2", "tau3", "tip.ar"},
};
enum { NTESTS = sizeof TESTS / sizeof TESTS[0] };

static char g_manifest[PATH_CAP];

static int run_ok(struct run *r, const struct args *a, const char *what)
{
    run_args(r, a, NULL, 0);
    int ok = CHECK(r, r->status == 0, "%s: exit status %d, want 0", what, r->status);
    ok &= CHECK(r, !has_nonfinite_token(r->out), "%s: NaN or inf on stdout", what);
    return ok;
}

static void expect_bad(struct run *r, const char *what, const char *must)
{
    CHECK(r, r->status == 2, "%s: exit status %d, want 2", what, r->status);
    CHECK(r, only_blank(r->out), "%s: output on stdout for bad input", what);
    if (must)
        CHECK(r, strstr(r->err, must) != NULL, "%s: stderr does not contain \"%s\"", what, must);
}

/* The campaign: one simulated sweep per test (Hz, 1 to 25 Hz, 2% noise), and its manifest. */
/* The value of parameter `name` in a parsed --params-out file; NAN when it is not there. */
static double param_value(const struct csv *c, const char *name)
{
    double v = NAN;
    for (size_t i = 1; i < c->n; i++)
        if (!strcmp(csv_get(c, i, 0), name)) parse_num(csv_get(c, i, 1), &v);
    return v;
}

static int setup_campaign(void **state)
{
    int rc = harness_setup(state);
    if (rc)
        return rc;
    struct buf m = {0};
    buf_str(&m, "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,unit\n");
    for (int i = 0; i < NTESTS; i++) {
        const struct test_spec *t = &TESTS[i];
        char sweep[PATH_CAP], name[32], seed[16], lock[16] = "";
        snprintf(name, sizeof name, "s%d.csv", i + 1);
        tmp_path(sweep, sizeof sweep, name);
        snprintf(seed, sizeof seed, "%d", i + 1);
        for (size_t k = 0, n = 0; t->lock[k] && n + 1 < sizeof lock; k++)
            lock[n++] = t->lock[k] == ' ' ? ',' : t->lock[k];
        struct args a = {0};
        struct run r;
        args_add(&a, "simulate", "--sweep", "--at", t->at, "--input", t->input, "--output", t->output, "--zeta", "0.01",
                 "--from", "1", "--to", "25", "--points", "3000", "--noise", "0.02", "--seed", seed, "--unit", "hz", "--out",
                 sweep, NULL);
        if (*lock)
            args_add(&a, "--lock", lock, NULL);
        args_list(&a, TRUTH_SETS);
        run_args(&r, &a, NULL, 0);
        int ok = r.status == 0;
        if (!ok)
            show_run(&r);
        run_free(&r);
        if (!ok)
            return -1;
        buf_printf(&m, "t%d,%s,%s,%s,%s,%s,Hz\n", i + 1, name, t->at, t->lock, t->input, t->output);
    }
    tmp_text(g_manifest, sizeof g_manifest, "manifest.csv", m.p);
    free(m.p);
    return 0;
}

/* ------------------------------------------------------------------------------------------ */

/* fit --campaign recovers every parameter, omega within 1%, in Hz; no peak pairs with a mode
 * its test cannot show (torque on joint 1 with 2 and 3 braked: tangential modes only). */
static void test_fit_campaign_recovers_truth(void **state)
{
    (void)state;
    char params[PATH_CAP], resid[PATH_CAP];
    tmp_path(params, sizeof params, "campaign.params.csv");
    tmp_path(resid, sizeof resid, "campaign.resid.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "fit", "--campaign", g_manifest, "--free", "k,kt,m,jtip,omega", "--params-out", params, "--residuals-out",
             resid, NULL);
    if (run_ok(&r, &a, "fit --campaign")) {
        CHECK(&r, strstr(r.out, "frequencies in Hz") != NULL, "the report is not in the data's unit (Hz)");
        CHECK(&r, strstr(r.out, "pairing: a peak pairs only with a mode its test shows") != NULL,
              "the report does not say how peaks pair");
        struct csv c;
        char *text = slurp(params, NULL);
        csv_parse(&c, text ? text : "");
        for (int j = 0; j < 5; j++) {
            double v = param_value(&c, NAMES[j]);
            CHECK(&r, near(v, TRUTH[j], j == 4 ? 0.01 : 0.03, 0), "%s = %.6g, truth %g", NAMES[j], v, TRUTH[j]);
        }
        csv_free(&c);
        free(text);
        /* residuals: every peak of t1 (tau1, joints 2 and 3 braked) paired with a T mode */
        text = slurp(resid, NULL);
        csv_parse(&c, text ? text : "");
        long cc = csv_col(&c, "config"), cl = csv_col(&c, "mode_label"), cm = csv_col(&c, "measured");
        int t1 = 0;
        for (size_t i = 1; i < c.n; i++)
            if (!strcmp(csv_get(&c, i, cc), "t1")) {
                t1++;
                CHECK(&r, csv_get(&c, i, cl)[0] == 'T', "t1 peak at %s Hz paired with \"%s\"", csv_get(&c, i, cm),
                      csv_get(&c, i, cl));
            }
        CHECK(&r, t1 >= 2, "t1 has %d peaks in the residuals", t1);
        csv_free(&c);
        free(text);
    }
    run_free(&r);
}

/* peaks --campaign writes one merged file that fit reads back to the same answer. */
static void test_peaks_campaign_merged(void **state)
{
    (void)state;
    char peaks[PATH_CAP], p1[PATH_CAP], p2[PATH_CAP];
    tmp_path(peaks, sizeof peaks, "merged.csv");
    tmp_path(p1, sizeof p1, "direct.params.csv");
    tmp_path(p2, sizeof p2, "merged.params.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "peaks", "--campaign", g_manifest, "--out", peaks, NULL);
    if (run_ok(&r, &a, "peaks --campaign --out")) {
        CHECK(&r, only_blank(r.out), "--out given, yet data on stdout");
        char *text = slurp(peaks, NULL);
        struct csv c;
        csv_parse(&c, text ? text : "");
        char head[256];
        first_line(text && text[0] == '#' ? strchr(text, '\n') + 1 : text ? text : "", head, sizeof head);
        CHECK(&r, !strcmp(head, "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma,lock,unit,test,input,output,"
                                "zeta,prominence_db,quality"), "merged header \"%s\"", head);
        long ct = csv_col(&c, "test"), cu = csv_col(&c, "unit"), cc = csv_col(&c, "config"), ci = csv_col(&c, "input");
        int rows = 0;
        for (size_t i = 1; i < c.n; i++, rows++) {
            CHECK(&r, !strcmp(csv_get(&c, i, cu), "Hz"), "row %zu: unit \"%s\"", i, csv_get(&c, i, cu));
            CHECK(&r, !strcmp(csv_get(&c, i, ct), csv_get(&c, i, cc)), "row %zu: config is not the test id", i);
            CHECK(&r, !strncmp(csv_get(&c, i, ci), "tau", 3), "row %zu: input \"%s\"", i, csv_get(&c, i, ci));
        }
        CHECK(&r, rows >= 2 * NTESTS, "%d peaks from %d tests", rows, NTESTS);
        csv_free(&c);
        free(text);
        struct run f1, f2;
        struct args b1 = {0}, b2 = {0};
        args_add(&b1, "fit", "--campaign", g_manifest, "--free", "k,kt,m,jtip,omega", "--params-out", p1, "--quiet", NULL);
        args_add(&b2, "fit", peaks, "--free", "k,kt,m,jtip,omega", "--params-out", p2, "--quiet", NULL);
        if (run_ok(&f1, &b1, "fit --campaign") && run_ok(&f2, &b2, "fit merged.csv")) {
            char *x = slurp(p1, NULL), *y = slurp(p2, NULL);
            /* the file carries 8 digits of each frequency, the campaign fit the full ones */
            struct csv cx, cy;
            csv_parse(&cx, x ? x : "");
            csv_parse(&cy, y ? y : "");
            for (size_t i = 1; i < cx.n && i < cy.n; i++) {
                double vx, vy;
                int ok = parse_num(csv_get(&cx, i, 1), &vx) && parse_num(csv_get(&cy, i, 1), &vy);
                CHECK(&f2, ok && near(vy, vx, 1e-5, 0), "%s: %s from the merged file, %s in one step", csv_get(&cx, i, 0),
                      csv_get(&cy, i, 1), csv_get(&cx, i, 1));
            }
            csv_free(&cx);
            csv_free(&cy);
            free(x);
            free(y);
        }
        run_free(&f1);
        run_free(&f2);
    }
    run_free(&r);
}

/* A manifest is checked row by row, with the file and line in every message. */
static void test_manifest_refusals(void **state)
{
    (void)state;
    static const struct {
        const char *name, *text, *must;
    } cases[] = {
        {"nocol.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input\nt1,s1.csv,0,60,60,,tau1\n", "missing column output"},
        {"twice.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt1,s1.csv,0,60,60,,tau1,tip.at\n"
                      "t1,s2.csv,0,90,0,,tau1,tip.at\n", ":3: test t1 given twice"},
        {"input.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt1,s1.csv,0,60,60,,tau4,tip.at\n",
         ":2: input \"tau4\""},
        {"exclude.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,exclude\n"
                        "t1,s1.csv,0,60,60,,tau1,tip.at,9.9-9.5\n", ":2: exclude"},
        {"unit.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,unit\nt1,s1.csv,0,60,60,,tau1,tip.at,kHz\n",
         ":2: unit \"kHz\""},
        {"output.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt1,s1.csv,0,60,60,,tau1,wrist.at\n",
         ":2: test t1: unknown output \"wrist.at\""},
        {"nosweep.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt1,missing.csv,0,60,60,,tau1,tip.at\n",
         ":2: test t1:"},
        {"lock.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt1,s1.csv,0,60,60,5,tau1,tip.at\n", ":2: lock"},
        {"header.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\n", "no tests"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char path[PATH_CAP], where[PATH_CAP + 8];
        tmp_text(path, sizeof path, cases[i].name, cases[i].text);
        for (int cmd = 0; cmd < 2; cmd++) {
            struct run r;
            if (cmd == 0)
                flexid(&r, "peaks", "--campaign", path, NULL);
            else
                flexid(&r, "fit", "--campaign", path, NULL);
            expect_bad(&r, cases[i].name, cases[i].must);
            snprintf(where, sizeof where, "%s", path);
            CHECK(&r, strstr(r.err, where) != NULL, "%s: the message does not name %s", cases[i].name, path);
            run_free(&r);
        }
    }
    /* peaks of one sweep needs the pose; --campaign takes no sweep, no angles */
    struct run r;
    char s1[PATH_CAP];
    tmp_path(s1, sizeof s1, "s1.csv");
    flexid(&r, "peaks", s1, NULL);
    expect_bad(&r, "peaks without --at", "--at");
    run_free(&r);
    flexid(&r, "peaks", "--campaign", g_manifest, "--at", "0,1,2", NULL);
    expect_bad(&r, "peaks --campaign --at", "manifest gives");
    run_free(&r);
    flexid(&r, "fit", "--campaign", g_manifest, s1, NULL);
    expect_bad(&r, "fit --campaign with a data file", "--campaign");
    run_free(&r);
}

/* --arm-out: the calibrated arm, read back by --arm, predicts what the fit predicted; its
 * comment says from what. --params-in gives the same values. --configs-out: one row per
 * configuration. */
static void test_reuse(void **state)
{
    (void)state;
    char arm[PATH_CAP], cfg[PATH_CAP], params[PATH_CAP], resid[PATH_CAP];
    tmp_path(arm, sizeof arm, "table3.arm");
    tmp_path(cfg, sizeof cfg, "table3.configs.csv");
    tmp_path(params, sizeof params, "table3.params.csv");
    tmp_path(resid, sizeof resid, "table3.resid.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "fit", "fits/table3.fit", "--arm-out", arm, "--configs-out", cfg, "--params-out", params, "--residuals-out",
             resid, "--cv", "--quiet", NULL);
    if (!run_ok(&r, &a, "fit --arm-out --configs-out")) {
        run_free(&r);
        return;
    }
    char *text = slurp(arm, NULL);
    CHECK(&r, text && strstr(text, "# calibrated by flexid") && strstr(text, "datasets/table3.csv") &&
                  strstr(text, "# k = 0.8743093"), "the arm file's comment block:\n%.400s", text ? text : "(none)");
    free(text);
    /* the residuals' predictions again, from the arm file and from the parameters file */
    for (int way = 0; way < 2; way++) {
        struct run e;
        struct args b = {0};
        char out[PATH_CAP];
        tmp_path(out, sizeof out, "again.resid.csv");
        args_add(&b, "fit", "datasets/table3.csv", "--evaluate", "--residuals-out", out, "--quiet", NULL);
        if (way == 0)
            args_add(&b, "--arm", arm, NULL);
        else
            args_add(&b, "--params-in", params, NULL);
        if (run_ok(&e, &b, way ? "--params-in" : "--arm arm-out")) {
            char *x = slurp(resid, NULL), *y = slurp(out, NULL);
            struct csv cx, cy;
            csv_parse(&cx, x ? x : "");
            csv_parse(&cy, y ? y : "");
            long px = csv_col(&cx, "predicted"), py = csv_col(&cy, "predicted");
            CHECK(&e, cx.n == 12 && cy.n == 12, "residual rows %zu and %zu", cx.n, cy.n);
            for (size_t i = 1; i < cx.n && i < cy.n; i++) {
                double u, v;
                int ok = parse_num(csv_get(&cx, i, px), &u) && parse_num(csv_get(&cy, i, py), &v);
                CHECK(&e, ok && near(v, u, way ? 1e-9 : 1e-12, 0), "peak %zu: predicted %s, again %s", i,
                      csv_get(&cx, i, px), csv_get(&cy, i, py));
            }
            csv_free(&cx);
            csv_free(&cy);
            free(x);
            free(y);
        }
        run_free(&e);
    }
    text = slurp(cfg, NULL);
    struct csv c;
    csv_parse(&c, text ? text : "");
    char head[256];
    first_line(text ? text : "", head, sizeof head);
    CHECK(&r, !strcmp(head, "config,theta1_deg,theta2_deg,theta3_deg,lock,peaks,paired_before,rms_before,paired,rms,"
                            "unpaired,missed,flag,cv_rms"), "configs header \"%s\"", head);
    CHECK(&r, c.n == 5, "%zu configuration rows, want 4", c.n - 1);
    /* c1: 3 peaks, RMS 9.91% after, held out 18.87% (the report's figures) */
    double rms, cv;
    CHECK(&r, c.n > 1 && !strcmp(csv_get(&c, 1, 0), "c1") && parse_num(csv_get(&c, 1, csv_col(&c, "rms")), &rms) &&
                  fabs(rms - 0.0991) < 1e-4 && parse_num(csv_get(&c, 1, csv_col(&c, "cv_rms")), &cv) &&
                  fabs(cv - 0.1887) < 1e-4, "c1 row: %s", text ? text : "");
    csv_free(&c);
    free(text);
    run_free(&r);
}


/* The committed demo campaign (datasets/campaign-demo/README.md): sixteen tests in three
 * instrument styles, a stand resonance excluded, a cut band; the default fit recovers the
 * truth, omega included, from the sweeps alone. */
static void test_demo_campaign(void **state)
{
    (void)state;
    static const double truth[5] = {0.82, 0.55, 0.41, 0.038, 7.9};
    static const char manifest[] = "datasets/campaign-demo/manifest.csv";
    char params[PATH_CAP], peaks[PATH_CAP];
    tmp_path(params, sizeof params, "demo.params.csv");
    tmp_path(peaks, sizeof peaks, "demo.peaks.csv");
    struct run r;
    struct args a = {0};
    args_add(&a, "fit", "--campaign", manifest, "--free", "k,kt,m,jtip,omega", "--params-out", params, NULL);
    if (run_ok(&r, &a, "fit --campaign datasets/campaign-demo/manifest.csv")) {
        char *text = slurp(params, NULL);
        struct csv c;
        csv_parse(&c, text ? text : "");
        for (int j = 0; j < 5; j++) {
            double v = param_value(&c, NAMES[j]);
            CHECK(&r, near(v, truth[j], j == 4 ? 0.02 : 0.03, 0), "demo campaign: %s = %.6g, truth %g (%.2f%% off)", NAMES[j],
                  v, truth[j], 100 * (v / truth[j] - 1));
        }
        csv_free(&c);
        free(text);
        CHECK(&r, strstr(r.out, "frequencies in Hz") && strstr(r.out, "16 configurations"), "the report's first line");
        /* every mode the tests show clearly was found (the weak T2 beside a strong T3 in t03,
         * t04 and t12 included), and the peaks' sigmas are honest: chi-square at the noise */
        CHECK(&r, strstr(r.out, "that no peak matched: 0\n") != NULL, "demo campaign: a mode the tests show was missed");
        CHECK(&r, strstr(r.out, "Verdict: good fit") != NULL, "demo campaign: the verdict is not \"good fit\"");
    }
    run_free(&r);
    /* the peaks: every style read; none in the excluded 9.5-9.9 Hz of t02 and t09; none of t15
     * beyond its band */
    struct args b = {0};
    args_add(&b, "peaks", "--campaign", manifest, "--out", peaks, NULL);
    if (run_ok(&r, &b, "peaks --campaign (demo)")) {
        char *text = slurp(peaks, NULL);
        struct csv c;
        csv_parse(&c, text ? text : "");
        long cc = csv_col(&c, "config"), cf = csv_col(&c, "freq");
        int per[17] = {0};
        for (size_t i = 1; i < c.n; i++) {
            const char *id = csv_get(&c, i, cc);
            double f = NAN;
            parse_num(csv_get(&c, i, cf), &f);
            int t = id[0] == 't' ? atoi(id + 1) : 0;
            if (t >= 1 && t <= 16) per[t]++;
            if (t == 2 || t == 9) CHECK(&r, !(f >= 9.5 && f <= 9.9), "%s: a peak at %g Hz inside its excluded 9.5-9.9", id, f);
            if (t == 15) CHECK(&r, f <= 11, "t15: a peak at %g Hz beyond its band (0.5-11 Hz)", f);
        }
        for (int t = 1; t <= 16; t++) CHECK(&r, per[t] >= 1, "test t%02d: no peak read from its sweep", t);
        static const int weak[] = { 3, 4, 12 };   /* T1, the weak T2 and T3 */
        for (int k = 0; k < 3; k++) CHECK(&r, per[weak[k]] == 3, "test t%02d: %d peaks, want 3", weak[k], per[weak[k]]);
        csv_free(&c);
        free(text);
    }
    run_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fit_campaign_recovers_truth),
        cmocka_unit_test(test_peaks_campaign_merged),
        cmocka_unit_test(test_manifest_refusals),
        cmocka_unit_test(test_reuse),
        cmocka_unit_test(test_demo_campaign),
    };
    return cmocka_run_group_tests(tests, setup_campaign, harness_teardown);
}
