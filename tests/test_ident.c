/* test_ident.c: the identification library through ident.h, without files: the data builder
 * and its checks, pairing (exact assignment, families, pins, ignored rows, the unpaired cost),
 * the losses and their derivatives, the objective's analytic gradient against central finite
 * differences (stiffness, mass, inertia and omega with data in Hz), the unit conversions, a
 * noise-free recovery of known parameters from data the model made, determinism across
 * threads, a cancelled search, and the limits of values and settings. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "ident_impl.h"   /* ident.h, and the loss derivative */
#include "model_helpers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static flex_arm *reference(void)
{
    flex_arm *arm = flex_arm_new();
    assert_non_null(arm);
    assert_int_equal(flex_arm_read_reference(arm), FLEX_OK);
    return arm;
}

/* Peaks the arm predicts at a few configurations (flexible modes of one family, joints 2 and 3
 * locked or not), in `unit`, multiplied by (1 + bias). */
static ident_data *model_data(const flex_arm *arm, ident_unit unit, double bias, int with_sigma)
{
    static const double cfg[][3] = { { 0, 56.27, 62.2 }, { 0, 111.82, 36.23 }, { 0, 77.64, 25.95 }, { 0, 90, 0 },
                                     { 20, 40, 110 }, { -30, 130, -60 } };
    ident_data *d = ident_data_new(3);
    flex_ws *ws = flex_ws_new(arm);
    assert_non_null(d);
    assert_non_null(ws);
    double factor = ident_unit_factor(unit, flex_arm_omega(arm));
    for (int c = 0; c < 6; c++) {
        char id[16];
        int ci;
        unsigned locks = c < 4 ? 6u : 0u;
        snprintf(id, sizeof id, "c%d", c + 1);
        assert_int_equal(ident_data_add_config(d, id, cfg[c], locks, 0, &ci), IDENT_OK);
        double th[3] = { cfg[c][0] * FLEX_DEG, cfg[c][1] * FLEX_DEG, cfg[c][2] * FLEX_DEG };
        assert_int_equal(flex_ws_set_locks(ws, locks), FLEX_OK);
        assert_int_equal(flex_eval(ws, th, 0), FLEX_OK);
        for (int m = 0; m < flex_nmodes(ws); m++) {
            double f = mode_freq(ws, m);
            if (f <= 0 || (c < 4 && mode_family(ws, m) != 't')) continue;
            ident_peak p = { f * factor * (1 + bias), unit, with_sigma ? 0.01 * f * factor : 0, (char)mode_family(ws, m),
                             0, 0 };
            assert_int_equal(ident_data_add_peak(d, ci, &p), IDENT_OK);
        }
    }
    flex_ws_free(ws);
    return d;
}

static void test_builder(void **state)
{
    (void)state;
    ident_data *d = ident_data_new(3);
    double deg[3] = { 0, 45, 90 }, bad[3] = { 0, NAN, 0 };
    int c;
    set_ctx("builder");
    EXPECT(ident_data_add_config(d, "a", deg, 0, 3, &c) == IDENT_OK && c == 0, "first config");
    EXPECT(ident_data_add_config(d, "a", deg, 0, 4, NULL) == IDENT_EVALUE, "a repeated id is refused");
    EXPECT(strstr(ident_data_errmsg(d), "twice") != NULL, "message: %s", ident_data_errmsg(d));
    EXPECT(ident_data_add_config(d, "", deg, 0, 0, NULL) == IDENT_EVALUE, "an empty id is refused");
    EXPECT(ident_data_add_config(d, "b", bad, 0, 0, NULL) == IDENT_EVALUE, "a NaN angle is refused");
    EXPECT(ident_data_add_config(d, "c", deg, 8u, 0, NULL) == IDENT_EVALUE, "lock of joint 4 on a 3-joint arm");
    ident_peak p = { 2.5, IDENT_UNIT_NORM, 0, 't', 0, 7 };
    EXPECT(ident_data_add_peak(d, 0, &p) == IDENT_OK, "a peak");
    ident_peak q = p;
    q.freq = -1;
    EXPECT(ident_data_add_peak(d, 0, &q) == IDENT_EVALUE, "freq <= 0");
    q = p;
    q.sigma = 1e-12;
    EXPECT(ident_data_add_peak(d, 0, &q) == IDENT_EVALUE, "sigma below 1e-10 freq");
    q = p;
    q.family = 'q';
    EXPECT(ident_data_add_peak(d, 0, &q) == IDENT_EVALUE, "family q");
    q.family = 'x';
    EXPECT(ident_data_add_peak(d, 0, &q) == IDENT_OK, "family x (ignored) is data");
    EXPECT(ident_data_add_peak(d, 5, &p) == IDENT_EINVAL, "no config 5");
    for (int k = 2; k < IDENT_MAX_PEAKS_PER_CONFIG; k++) ident_data_add_peak(d, 0, &p);
    EXPECT(ident_data_add_peak(d, 0, &p) == IDENT_ELIMIT, "more than %d peaks", IDENT_MAX_PEAKS_PER_CONFIG);
    EXPECT(ident_data_npeaks(d) == IDENT_MAX_PEAKS_PER_CONFIG, "%d peaks", ident_data_npeaks(d));
    EXPECT(ident_data_peak(d, 0)->line == 7, "the peak's line");
    ident_data_free(d);

    /* 20,000 ids: found by hashing, in order */
    d = ident_data_new(3);
    char id[32];
    for (int i = 0; i < 20000; i++) {
        snprintf(id, sizeof id, "cfg-%d", i);
        if (ident_data_add_config(d, id, deg, 0, 0, NULL) != IDENT_OK) { EXPECT(0, "config %d", i); break; }
    }
    for (int i = 0; i < 20000; i += 997) {
        snprintf(id, sizeof id, "cfg-%d", i);
        EXPECT(ident_data_find_config(d, id) == i, "find %s", id);
    }
    EXPECT(ident_data_find_config(d, "cfg-20000") == -1, "an absent id");
    ident_data *w = ident_data_without(d, 5);
    EXPECT(ident_data_nconfigs(w) == 19999 && ident_data_find_config(w, "cfg-5") == -1
           && ident_data_find_config(w, "cfg-6") == 5, "without config 5");
    ident_data_free(w);
    ident_data_free(d);
    end_test();
}

static void test_pairing(void **state)
{
    (void)state;
    ident_data *d = ident_data_new(3);
    double deg[3] = { 0, 0, 0 };
    ident_data_add_config(d, "c", deg, 0, 0, NULL);
    /* model: rigid, 2.0 t, 3.0 r, 3.1 t, 9.0 t */
    static const double freq[5] = { 0, 2.0, 3.0, 3.1, 9.0 };
    static const flex_family fam[5] = { 't', 't', 'r', 't', 't' };
    ident_peak pk[5] = {
        { 3.05, IDENT_UNIT_NORM, 0, 't', 0, 0 },   /* -> 3.1 t, not 3.0 r */
        { 2.1, IDENT_UNIT_NORM, 0, 0, 0, 0 },      /* either family: 2.0 */
        { 2.95, IDENT_UNIT_NORM, 0, 'r', 0, 0 },   /* -> 3.0 r */
        { 7.0, IDENT_UNIT_NORM, 0, 't', 2, 0 },    /* pinned to mode 2 (2.0 t), taken by 2.1: unpaired */
        { 5.0, IDENT_UNIT_NORM, 0, 'x', 0, 0 },    /* ignored */
    };
    for (int k = 0; k < 5; k++) ident_data_add_peak(d, 0, &pk[k]);
    double meas[5], w[5] = { 1, 1, 1, 1, 1 };
    for (int k = 0; k < 5; k++) meas[k] = pk[k].freq;
    int mode_of[5];
    set_ctx("pairing");
    double cost = ident_pair(d, 0, meas, w, 5, freq, fam, IDENT_LOSS_L2, 0.05, 1.0, mode_of);
    EXPECT(mode_of[0] == 3 && mode_of[2] == 2 && mode_of[4] == -1, "pairs %d %d %d %d %d", mode_of[0], mode_of[1],
           mode_of[2], mode_of[3], mode_of[4]);
    /* peak 1 (2.1) and peak 3 (7.0, pinned to mode 2): 2.1 -> mode 2 costs 0.0023, 7.0 -> mode 2
     * costs 0.51 and leaves 2.1 for mode 5 (9.0) at 8.5: the assignment keeps 2.1 on mode 2 and
     * leaves 7.0 unpaired at 1 */
    EXPECT(mode_of[1] == 1 && mode_of[3] == -1, "peak 1 on mode %d, peak 3 on mode %d", mode_of[1], mode_of[3]);
    double want = pow((3.1 - 3.05) / 3.05, 2) + pow((2.0 - 2.1) / 2.1, 2) + pow((3.0 - 2.95) / 2.95, 2) + 1.0;
    EXPECT(fabs(cost - want) <= 1e-14, "cost %.17g, want %.17g", cost, want);
    /* unpaired at 1e-4, cheaper than any pair here (the closest costs 2.7e-4): all unpaired */
    cost = ident_pair(d, 0, meas, w, 5, freq, fam, IDENT_LOSS_L2, 0.05, 1e-4, mode_of);
    for (int k = 0; k < 5; k++) EXPECT(mode_of[k] == -1, "with unpaired cost 1e-4: peak %d on mode %d", k, mode_of[k]);
    EXPECT(fabs(cost - 4e-4) <= 1e-18, "cost %.17g for four unpaired peaks", cost);
    /* at 3e-4 only the 3.05 -> 3.1 pair (2.69e-4) is worth making */
    ident_pair(d, 0, meas, w, 5, freq, fam, IDENT_LOSS_L2, 0.05, 3e-4, mode_of);
    EXPECT(mode_of[0] == 3 && mode_of[1] == -1 && mode_of[2] == 2, "with unpaired cost 3e-4: %d %d %d", mode_of[0],
           mode_of[1], mode_of[2]);
    ident_data_free(d);
    end_test();
}

static void test_losses(void **state)
{
    (void)state;
    static const ident_loss losses[] = { IDENT_LOSS_L2, IDENT_LOSS_SOFT_L1, IDENT_LOSS_HUBER, IDENT_LOSS_CAUCHY };
    for (size_t l = 0; l < 4; l++)
        for (double rel = -0.4; rel <= 0.41; rel += 0.037) {
            double s = 0.05, h = 1e-6;
            set_ctx("loss %s at %.3f", ident_loss_name(losses[l]), rel);
            double c = ident_loss_cost(losses[l], s, rel);
            double fd = (ident_loss_cost(losses[l], s, rel + h) - ident_loss_cost(losses[l], s, rel - h)) / (2 * h);
            double an = 2 * rel * ident_loss_weight(losses[l], s, rel);
            EXPECT(fabs(fd - an) <= 1e-6 * fmax(1, fabs(an)), "d cost/d rel %.9g, finite difference %.9g", an, fd);
            EXPECT(c >= 0 && c <= rel * rel * (1 + 1e-12), "robust cost %.6g above least squares %.6g", c, rel * rel);
            if (fabs(rel) < 1e-3) EXPECT(fabs(c - rel * rel) <= 1e-3 * rel * rel + 1e-18, "small residuals: %.6g", c);
            ident_loss back;
            EXPECT(ident_loss_parse(ident_loss_name(losses[l]), &back) == IDENT_OK && back == losses[l], "name round trip");
        }
    end_test();
}

static void test_units(void **state)
{
    (void)state;
    ident_unit u;
    set_ctx("units");
    EXPECT(ident_unit_parse("Hz", &u) == IDENT_OK && u == IDENT_UNIT_HZ, "Hz");
    EXPECT(ident_unit_parse("hz", &u) == IDENT_OK && u == IDENT_UNIT_HZ, "hz");
    EXPECT(ident_unit_parse("RAD/S", &u) == IDENT_OK && u == IDENT_UNIT_RADS, "RAD/S");
    EXPECT(ident_unit_parse("kHz", &u) == IDENT_ENAME, "kHz is no unit of the tool");
    EXPECT(fabs(ident_unit_factor(IDENT_UNIT_HZ, 7.631) - 7.631 / (2 * FLEX_PI)) < 1e-15, "Hz factor");
    /* the same data in three units: the same residuals */
    flex_arm *arm = reference();
    flex_arm_set(arm, "k", 0.9);
    flex_arm *truth = reference();
    ident_data *dn = model_data(truth, IDENT_UNIT_NORM, 0.01, 0), *dh = model_data(truth, IDENT_UNIT_HZ, 0.01, 0);
    ident_summary sn, sh;
    ident_residual *rn = calloc((size_t)ident_data_npeaks(dn), sizeof *rn), *rh = calloc((size_t)ident_data_npeaks(dh), sizeof *rh);
    EXPECT(ident_residuals(arm, dn, rn, &sn, NULL) == IDENT_OK && ident_residuals(arm, dh, rh, &sh, NULL) == IDENT_OK,
           "residuals");
    for (int k = 0; k < ident_data_npeaks(dn); k++) {
        EXPECT(fabs(rn[k].rel - rh[k].rel) <= 1e-13, "peak %d: norm %.15g, Hz %.15g", k, rn[k].rel, rh[k].rel);
        EXPECT(fabs(rh[k].predicted / ident_data_peak(dh, k)->freq - 1 - rh[k].rel) <= 1e-13, "predicted in Hz");
    }
    free(rn);
    free(rh);
    ident_data_free(dn);
    ident_data_free(dh);
    flex_arm_free(arm);
    flex_arm_free(truth);
    end_test();
}

/* The analytic gradient (eigenvalue sensitivities, at the current pairing) against central
 * differences of the cost, for the reference parameters and omega with data in Hz. */
static void test_gradient(void **state)
{
    (void)state;
    static const struct { const char *free[5]; int n; ident_unit unit; ident_loss loss; } cases[] = {
        { { "k", "kt", "m", "jtip" }, 4, IDENT_UNIT_NORM, IDENT_LOSS_L2 },
        { { "k", "m", "omega" }, 3, IDENT_UNIT_HZ, IDENT_LOSS_L2 },
        { { "kt", "jtip", "omega", "j1" }, 4, IDENT_UNIT_RADS, IDENT_LOSS_SOFT_L1 },
        { { "k", "kt3", "m" }, 3, IDENT_UNIT_NORM, IDENT_LOSS_CAUCHY },
    };
    flex_arm *truth = reference();
    flex_arm_set(truth, "jtip", 0.02);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        ident_data *d = model_data(truth, cases[c].unit, 0.03, 1);
        flex_arm *arm = reference();
        flex_arm_set(arm, "jtip", 0.015);
        flex_arm_set(arm, "k", 1.1);
        ident_fit *f = ident_fit_new(arm, d);
        assert_non_null(f);
        for (int j = 0; j < cases[c].n; j++) assert_int_equal(ident_fit_add_free(f, cases[c].free[j]), IDENT_OK);
        ident_fit_set_loss(f, cases[c].loss, 0.05);
        double x[IDENT_MAX_FREE], g[IDENT_MAX_FREE], cost;
        for (int j = 0; j < cases[c].n; j++) {
            ident_param p;
            ident_fit_param(f, j, &p);
            x[j] = p.initial;
        }
        assert_int_equal(ident_fit_cost(f, x, &cost, g), IDENT_OK);
        for (int j = 0; j < cases[c].n; j++) {
            double xp[IDENT_MAX_FREE], xm[IDENT_MAX_FREE], cp, cm, h = 1e-6 * x[j];
            memcpy(xp, x, sizeof xp);
            memcpy(xm, x, sizeof xm);
            xp[j] += h;
            xm[j] -= h;
            set_ctx("case %zu, d cost / d %s", c, cases[c].free[j]);
            EXPECT(ident_fit_cost(f, xp, &cp, NULL) == IDENT_OK && ident_fit_cost(f, xm, &cm, NULL) == IDENT_OK, "cost");
            double fd = (cp - cm) / (2 * h);
            EXPECT(fabs(fd - g[j]) <= 1e-5 * fabs(g[j]) + 1e-9 * cost / x[j], "analytic %.10g, finite difference %.10g",
                   g[j], fd);
        }
        ident_fit_free(f);
        flex_arm_free(arm);
        ident_data_free(d);
    }
    flex_arm_free(truth);
    end_test();
}

/* Noise-free data made by the model at known values: the fit finds them, in Hz with omega free. */
static void test_recovery(void **state)
{
    (void)state;
    flex_arm *truth = reference();
    const char *names[] = { "k", "kt", "m", "jtip", "omega" };
    double want[] = { 0.7, 0.5, 0.33, 0.012, 8.2 };
    for (int j = 0; j < 5; j++) assert_int_equal(flex_arm_set(truth, names[j], want[j]), FLEX_OK);
    ident_data *d = model_data(truth, IDENT_UNIT_HZ, 0, 0);
    flex_arm *arm = reference();
    assert_int_equal(flex_arm_set(arm, "jtip", 0.01), FLEX_OK);
    ident_fit *f = ident_fit_new(arm, d);
    for (int j = 0; j < 5; j++) assert_int_equal(ident_fit_add_free(f, names[j]), IDENT_OK);
    ident_fit_set_starts(f, 12);
    set_ctx("recovery in Hz, omega free");
    EXPECT(ident_fit_run(f) == IDENT_OK, "run: %s", ident_fit_errmsg(f));
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    EXPECT(s.after.rms < 1e-7 && s.after.unpaired == 0, "RMS %.3g, %d unpaired", s.after.rms, s.after.unpaired);
    for (int j = 0; j < 5; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        EXPECT(fabs(p.value / want[j] - 1) < 1e-5, "%s = %.10g, truth %.10g", names[j], p.value, want[j]);
    }
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    flex_arm_free(truth);
    end_test();
}

static int cancel_now(void *ctx)
{
    int *calls = ctx;
    return ++*calls > 50;
}

static void test_threads_and_cancel(void **state)
{
    (void)state;
    flex_arm *truth = reference();
    flex_arm_set(truth, "k", 0.8);
    ident_data *d = model_data(truth, IDENT_UNIT_NORM, 0.02, 0);
    flex_arm *arm = reference();
    double v[2][4];
    for (int t = 0; t < 2; t++) {
        ident_fit *f = ident_fit_new(arm, d);
        ident_fit_add_free(f, "k");
        ident_fit_add_free(f, "kt");
        ident_fit_add_free(f, "m");
        ident_fit_set_starts(f, 8);
        ident_fit_set_threads(f, t + 1);
        assert_int_equal(ident_fit_run(f), IDENT_OK);
        for (int j = 0; j < 3; j++) {
            ident_param p;
            ident_fit_param(f, j, &p);
            v[t][j] = p.value;
        }
        ident_fit_free(f);
    }
    set_ctx("threads");
    EXPECT(memcmp(v[0], v[1], 3 * sizeof v[0][0]) == 0, "1 and 2 threads differ: k %.17g / %.17g", v[0][0], v[1][0]);
    ident_fit *f = ident_fit_new(arm, d);
    ident_fit_add_free(f, "k");
    ident_fit_set_starts(f, 100000);
    int calls = 0;
    ident_fit_set_cancel(f, cancel_now, &calls);
    set_ctx("cancel");
    EXPECT(ident_fit_run(f) == IDENT_OK, "a cancelled run reports its best point: %s", ident_fit_errmsg(f));
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    EXPECT(s.stopped, "stopped");
    EXPECT(s.objective_calls < 2000, "%d objective calls after the cancel", s.objective_calls);
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    flex_arm_free(truth);
    end_test();
}

static void test_bad_settings(void **state)
{
    (void)state;
    flex_arm *arm = reference();
    ident_data *d = model_data(arm, IDENT_UNIT_NORM, 0, 0);
    ident_fit *f = ident_fit_new(arm, d);
    set_ctx("settings");
    EXPECT(ident_fit_run(f) == IDENT_EINVAL, "no free parameter");
    EXPECT(ident_fit_add_free(f, "nope") == IDENT_ENAME, "unknown parameter");
    EXPECT(strstr(ident_fit_errmsg(f), "kt") != NULL, "the message lists the names: %s", ident_fit_errmsg(f));
    EXPECT(ident_fit_add_free(f, "k") == IDENT_OK, "k");
    EXPECT(ident_fit_errmsg(f)[0] == '\0', "the message is cleared by a call that succeeds");
    EXPECT(ident_fit_add_free(f, "k") == IDENT_EVALUE, "k twice");
    EXPECT(ident_fit_set_bounds(f, "k", -1, 2) == IDENT_EVALUE, "a negative stiffness bound");
    EXPECT(ident_fit_set_bounds(f, "m", 0.1, 2) == IDENT_ENAME, "bounds of a parameter that is not free");
    EXPECT(ident_fit_set_algorithm(f, "simplex2") == IDENT_ENAME, "unknown algorithm");
    EXPECT(ident_fit_set_starts(f, -1) == IDENT_EVALUE, "-1 starts");
    EXPECT(ident_fit_set_starts(f, IDENT_STARTS_AUTO) == IDENT_OK && ident_fit_get_starts(f) == 32,
           "the automatic number of starts for one parameter: %d", ident_fit_get_starts(f));
    EXPECT(ident_fit_get_summary(f, &(ident_fit_summary){ 0 }) == IDENT_ESTATE, "no summary before a run");
    EXPECT(ident_fit_residuals(f, 1) == NULL, "no residuals before a run");
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    end_test();
}

/* Issue 12 rows 4 and 11: measured values within 1e50 in their unit and in model units at the
 * smallest omega a fit may try (refused before any search, naming the source and line), and
 * the one starts limit of the library. */
static void test_value_limits(void **state)
{
    (void)state;
    flex_arm *arm = reference();
    ident_data *d = ident_data_new(3);
    assert_non_null(d);
    static const double deg[3] = { 0, 60, 60 };
    int ci;
    set_ctx("limits of a peak");
    EXPECT(ident_data_set_source(d, "lab.csv", "") == IDENT_OK, "source");
    EXPECT(ident_data_add_config(d, "a", deg, 0, 2, &ci) == IDENT_OK, "config");
    ident_peak p = { 1e50, IDENT_UNIT_NORM, 0, 't', 0, 2 };
    EXPECT(ident_data_add_peak(d, ci, &p) == IDENT_OK, "a peak at 1e50, the limit");
    p.freq = 1.0000001e50;
    EXPECT(ident_data_add_peak(d, ci, &p) == IDENT_EVALUE, "a peak beyond 1e50");
    p = (ident_peak){ 3, IDENT_UNIT_NORM, 1e51, 't', 0, 3 };
    EXPECT(ident_data_add_peak(d, ci, &p) == IDENT_EVALUE, "a sigma beyond 1e50");
    /* 1e45 Hz: 8.2e44 model units at omega 7.631, 6.3e55 at omega 1e-10 */
    p = (ident_peak){ 1e45, IDENT_UNIT_HZ, 0, 't', 0, 7 };
    EXPECT(ident_data_add_peak(d, ci, &p) == IDENT_OK, "1e45 Hz");
    ident_fit *f = ident_fit_new(arm, d);
    EXPECT(f && ident_fit_add_free(f, "k") == IDENT_OK && ident_fit_add_free(f, "omega") == IDENT_OK, "free k, omega");
    ident_fit_set_starts(f, 1);
    ident_fit_set_maxeval(f, 20);
    EXPECT(ident_fit_evaluate(f) == IDENT_OK, "evaluated at omega 7.631: %s", ident_fit_errmsg(f));
    EXPECT(ident_fit_set_bounds(f, "omega", 1e-10, 10) == IDENT_OK, "omega down to 1e-10");
    EXPECT(ident_fit_run(f) == IDENT_EVALUE, "a fit that may take omega to 1e-10");
    EXPECT(strstr(ident_fit_errmsg(f), "lab.csv:7: ") == ident_fit_errmsg(f), "the message: %s", ident_fit_errmsg(f));
    EXPECT(ident_fit_set_bounds(f, "omega", 1, 10) == IDENT_OK && ident_fit_run(f) == IDENT_OK,
           "omega from 1: %s", ident_fit_errmsg(f));
    ident_fit_free(f);
    char msg[IDENT_ERRLEN] = "";
    EXPECT(flex_arm_set(arm, "omega", 1e-10) == FLEX_OK, "omega 1e-10");
    EXPECT(ident_residuals(arm, d, NULL, NULL, msg) == IDENT_EVALUE && strstr(msg, "lab.csv:7: "),
           "residuals at omega 1e-10: %s", msg);
    /* one starts limit */
    f = ident_fit_new(arm, d);
    set_ctx("limits of the settings");
    EXPECT(ident_fit_set_starts(f, IDENT_MAX_STARTS) == IDENT_OK, "IDENT_MAX_STARTS starts");
    EXPECT(ident_fit_set_starts(f, IDENT_MAX_STARTS + 1) == IDENT_EVALUE, "one start more");
    EXPECT(ident_fit_set_maxeval(f, IDENT_MAX_MAXEVAL) == IDENT_OK, "IDENT_MAX_MAXEVAL evaluations");
    EXPECT(ident_fit_set_maxeval(f, IDENT_MAX_MAXEVAL + 1) == IDENT_EVALUE, "one evaluation more");
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    end_test();
}


/* ---------------------------------------------------------------- what a test can show */

/* The level of a mode in a test's response against an independent route: the response itself
 * (flex_frf through ident_response) at each natural frequency with a light damping, where the
 * mode's own term dominates; and the decoupled family at the floor. */
static void test_test_levels(void **state)
{
    (void)state;
    flex_arm *arm = reference();
    flex_ws *ws = flex_ws_new(arm);
    assert_non_null(ws);
    static const struct { double th[3]; unsigned locks; int input; const char *output; } cases[] = {
        { { 0, 60, 60 }, 6u, 1, "tip.at" }, { { 0, 60, 60 }, 0u, 2, "tip.ar" }, { { 10, 100, 30 }, 1u, 3, "elbow.r" },
        { { 0, 120, -60 }, 0u, 2, "elbow.ar" },
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        double th[3];
        for (int j = 0; j < 3; j++) th[j] = cases[k].th[j] * FLEX_DEG;
        assert_int_equal(flex_ws_set_locks(ws, cases[k].locks), FLEX_OK);
        assert_int_equal(flex_eval(ws, th, FLEX_WANT_SHAPES), FLEX_OK);
        ident_test t = { .input = cases[k].input, .unit = IDENT_UNIT_NORM };
        snprintf(t.output, sizeof t.output, "%s", cases[k].output);
        int nm = flex_nmodes(ws);
        double level[FLEX_MAX_COORDS], mag[FLEX_MAX_COORDS], ph[FLEX_MAX_COORDS], w[FLEX_MAX_COORDS];
        unsigned char band[FLEX_MAX_COORDS];
        char msg[IDENT_ERRLEN];
        assert_int_equal(ident_test_levels(ws, &t, 1, level, band, msg), IDENT_OK);
        const double *f = flex_freqs(ws);
        int nw = 0;
        for (int m = 0; m < nm; m++)
            if (f[m] > 0 && level[m] > -200) w[nw++] = f[m];
        assert_true(nw >= 2);
        /* zeta 1e-5: at its own frequency a mode's term is 1/(2 zeta) times its residue over
         * lambda, the others a few units of theirs: the dB of |H| there is the level + const */
        assert_int_equal(ident_response(ws, t.input, t.output, 1e-5, nw, w, mag, ph, msg), IDENT_OK);
        for (int m = 0; m < nm; m++)
            if (!(f[m] > 0)) EXPECT(level[m] == -400 && !band[m], "rigid mode %d: level %g, band %d", m + 1, level[m], band[m]);
        /* pairwise: the difference of two modes' levels equals that of the response's peaks */
        double top = -1e9;
        for (int m = 0; m < nm; m++) top = fmax(top, level[m]);
        EXPECT(fabs(top) < 1e-9, "case %zu: the strongest mode is at %g dB, not 0", k, top);
        for (int m = 0, i = 0; m < nm; m++) {
            if (!(f[m] > 0) || level[m] <= -200) continue;
            for (int n = m + 1, j = i + 1; n < nm; n++) {
                if (!(f[n] > 0) || level[n] <= -200) continue;
                double dl = level[m] - level[n], dh = 20 * log10(mag[i] / mag[j]);
                /* two modes closer than 1e-3 share a peak: the response cannot tell them apart */
                if (fabs(f[m] - f[n]) > 1e-3 * f[n])
                    EXPECT(fabs(dl - dh) < 0.05, "case %zu: modes %d and %d differ by %.3f dB in level, %.3f dB in the "
                          "response", k, m + 1, n + 1, dl, dh);
                j++;
            }
            i++;
        }
    }
    /* torque on joint 1 with joints 2 and 3 braked reaches no radial mode */
    double th[3] = { 0, 60 * FLEX_DEG, 60 * FLEX_DEG };
    assert_int_equal(flex_ws_set_locks(ws, 6u), FLEX_OK);
    assert_int_equal(flex_eval(ws, th, FLEX_WANT_SHAPES), FLEX_OK);
    ident_test t = { .input = 1, .output = "tip.at", .unit = IDENT_UNIT_NORM };
    double level[FLEX_MAX_COORDS];
    unsigned char band[FLEX_MAX_COORDS];
    char msg[IDENT_ERRLEN];
    assert_int_equal(ident_test_levels(ws, &t, 1, level, band, msg), IDENT_OK);
    for (int m = 0; m < flex_nmodes(ws); m++)
        if (mode_family(ws, m) == 'r') EXPECT(level[m] == -400, "radial mode %d at %g dB for tau1 -> tip.at", m + 1, level[m]);
    /* the band and the excluded ranges */
    t.band[0] = 3;
    t.band[1] = 12;
    t.nexclude = 1;
    t.exclude[0][0] = 8.9;
    t.exclude[0][1] = 9.1;
    assert_int_equal(ident_test_levels(ws, &t, 1, level, band, msg), IDENT_OK);
    const double *f = flex_freqs(ws);
    for (int m = 0; m < flex_nmodes(ws); m++)
        EXPECT(band[m] == (f[m] >= 3 && f[m] <= 12 && !(f[m] >= 8.9 && f[m] <= 9.1)), "mode %d at %g: band %d", m + 1, f[m], band[m]);
    /* an unknown output is refused with the list of names */
    snprintf(t.output, sizeof t.output, "wrist.at");
    EXPECT(ident_test_levels(ws, &t, 1, level, band, msg) == IDENT_ENAME && strstr(msg, "tip"), "unknown output: %s", msg);
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

/* A peak at a radial mode's frequency, from a test that cannot show radial modes, is not paired
 * with it; a clearly visible mode no peak took is listed as missed, and costs when asked. */
static void test_visibility_pairing(void **state)
{
    (void)state;
    flex_arm *arm = reference();
    flex_ws *ws = flex_ws_new(arm);
    double deg[3] = { 0, 60, 60 }, th[3] = { 0, 60 * FLEX_DEG, 60 * FLEX_DEG };
    assert_int_equal(flex_eval(ws, th, 0), FLEX_OK);   /* nothing locked: both families */
    double ft[8], fr[8];
    int nt = 0, nr = 0;
    for (int m = 0; m < flex_nmodes(ws); m++) {
        double f = mode_freq(ws, m);
        if (f <= 0) continue;
        if (mode_family(ws, m) == 't' && nt < 8) ft[nt++] = f;
        if (mode_family(ws, m) == 'r' && nr < 8) fr[nr++] = f;
    }
    assert_true(nt >= 2 && nr >= 2);
    ident_data *d = ident_data_new(3);
    int c;
    assert_int_equal(ident_data_add_config(d, "a", deg, 6u, 0, &c), IDENT_OK);   /* joints 2 and 3 braked */
    ident_peak p1 = { ft[0], IDENT_UNIT_NORM, 0, 0, 0, 0 }, p2 = { fr[0] * 1.001, IDENT_UNIT_NORM, 0, 0, 0, 0 };
    /* with 2 and 3 braked the radial modes of the free arm are not the braked arm's; so: a peak
     * near the braked arm's radial mode */
    assert_int_equal(flex_ws_set_locks(ws, 6u), FLEX_OK);
    assert_int_equal(flex_eval(ws, th, 0), FLEX_OK);
    int mr = -1, mt[4], nmt = 0;
    for (int m = 0; m < flex_nmodes(ws); m++) {
        if (mode_freq(ws, m) <= 0) continue;
        if (mode_family(ws, m) == 'r' && mr < 0) mr = m;
        if (mode_family(ws, m) == 't' && nmt < 4) mt[nmt++] = m;
    }
    assert_true(mr >= 0 && nmt >= 2);
    p1.freq = mode_freq(ws, mt[0]);
    p2.freq = mode_freq(ws, mr) * 1.001;
    assert_int_equal(ident_data_add_peak(d, c, &p1), IDENT_OK);
    assert_int_equal(ident_data_add_peak(d, c, &p2), IDENT_OK);
    ident_residual res[2];
    ident_summary sum;
    char msg[IDENT_ERRLEN];
    /* without a test: the radial peak pairs with the radial mode it sits on */
    assert_int_equal(ident_residuals(arm, d, res, &sum, msg), IDENT_OK);
    EXPECT(res[1].mode == mr + 1, "no test: the peak at %g paired with mode %d, want %d", p2.freq, res[1].mode, mr + 1);
    /* torque on joint 1, tip tangential acceleration: that mode cannot show */
    ident_test t = { .input = 1, .output = "tip.at", .unit = IDENT_UNIT_NORM };
    assert_int_equal(ident_data_set_test(d, c, &t), IDENT_OK);
    assert_int_equal(ident_residuals(arm, d, res, &sum, msg), IDENT_OK);
    EXPECT(res[1].mode != mr + 1 && res[0].mode == mt[0] + 1, "with the test: peaks paired with modes %d, %d (radial %d)",
          res[0].mode, res[1].mode, mr + 1);
    /* T2 stands 20.7 dB below T1 in this response: not clear at the default 20 dB, clear at 30 */
    EXPECT(sum.missed == 0, "T2 at -20.7 dB counted as missed at the default level: %d missed", sum.missed);
    /* the fit lists the missed modes; with a cost they raise the objective */
    ident_fit *f = ident_fit_new(arm, d);
    assert_non_null(f);
    assert_int_equal(ident_fit_add_free(f, "k"), IDENT_OK);
    assert_int_equal(ident_fit_set_visibility(f, 40, 30, 0), IDENT_OK);
    assert_int_equal(ident_fit_evaluate(f), IDENT_OK);
    ident_missed miss[8];
    int n = ident_fit_missed(f, miss, 8);
    int found = 0;
    for (int i = 0; i < n && i < 8; i++) found |= miss[i].mode == mt[1] + 1 && miss[i].family == FLEX_FAM_T && miss[i].label == 2;
    EXPECT(n >= 1 && found, "missed modes: %d listed, T2 (mode %d) %s", n, mt[1] + 1, found ? "among them" : "not among them");
    double k = 1, c0, c1;
    assert_int_equal(ident_fit_cost(f, &k, &c0, NULL), IDENT_OK);
    assert_int_equal(ident_fit_set_visibility(f, 40, 30, 0.5), IDENT_OK);
    assert_int_equal(ident_fit_cost(f, &k, &c1, NULL), IDENT_OK);
    EXPECT(fabs(c1 - c0 - 0.5 * n) < 1e-9 * fmax(1, c1), "missed cost: %g -> %g with %d missed at 0.5 each", c0, c1, n);
    EXPECT(ident_fit_set_visibility(f, 10, 20, 0) == IDENT_EVALUE, "clear above visible accepted");
    EXPECT(ident_fit_set_visibility(f, 40, 20, -1) == IDENT_EVALUE, "negative missed cost accepted");
    /* tests travel with the data: leave-one-out copies keep them */
    ident_data *copy = ident_data_without(d, -1);
    EXPECT(copy && ident_data_test(copy, 0) && ident_data_test(copy, 0)->input == 1, "ident_data_without lost the test");
    ident_data_free(copy);
    /* the checks of a test */
    ident_test bad = t;
    bad.input = 4;
    EXPECT(ident_data_set_test(d, c, &bad) == IDENT_EVALUE, "input tau4 of a 3-joint arm accepted");
    bad = t;
    bad.band[0] = 5;
    bad.band[1] = 4;
    EXPECT(ident_data_set_test(d, c, &bad) == IDENT_EVALUE, "band 5 to 4 accepted");
    bad = t;
    bad.nexclude = 1;
    bad.exclude[0][0] = 3;
    bad.exclude[0][1] = 3;
    EXPECT(ident_data_set_test(d, c, &bad) == IDENT_EVALUE, "empty excluded range accepted");
    ident_fit_free(f);
    ident_data_free(d);
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_builder),
        cmocka_unit_test(test_pairing),
        cmocka_unit_test(test_losses),
        cmocka_unit_test(test_units),
        cmocka_unit_test(test_gradient),
        cmocka_unit_test(test_recovery),
        cmocka_unit_test(test_threads_and_cancel),
        cmocka_unit_test(test_bad_settings),
        cmocka_unit_test(test_value_limits),
        cmocka_unit_test(test_test_levels),
        cmocka_unit_test(test_visibility_pairing),
    };
    return cmocka_run_group_tests_name("ident", tests, NULL, NULL);
}
