/* test_peaks.c: the peak estimator through ident.h (docs/peaks.md), on closed-form responses
 * with known truth (peak_cases.h): a single mode recovered to the optimizer's precision without
 * noise, two modes 3% apart both found, the shoulder between two antiresonances rejected, a
 * weak mode 9% below a strong one kept, a mode next to an antiresonance within its stated bias, either sign convention of the phase and
 * a constant phase taken as none, sigma that covers the error on seeded noisy sweeps, the magnitude-only method identical to the straightforward walk it replaced,
 * a 1M-point plateau in well under a second (issue 12), the band and excluded ranges, the
 * checks of the settings and the sweep, and the local fit's covariance (its analytic Jacobian)
 * against one from finite differences of the model. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "peak_cases.h"
#include "peak_impl.h"   /* the local fit itself, for its covariance against finite differences */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { MAX_FOUND = 64 };

static const study_case *find_case(const char *name)
{
    for (int i = 0; i < NCASES; i++)
        if (strcmp(PEAK_CASES[i].name, name) == 0) return &PEAK_CASES[i];
    return NULL;
}

/* The peaks of a sweep with the defaults, with or without its phase. */
static int estimate(const ident_sweep *s, int use_phase, ident_found_peak *found)
{
    ident_peak_opts o = ident_peak_opts_default();
    o.use_phase = use_phase;
    int n = -1;
    ident_status st = ident_estimate_peaks(s, &o, found, MAX_FOUND, &n);
    EXPECT(st == IDENT_OK, "ident_estimate_peaks: status %d", (int)st);
    return st == IDENT_OK ? n : 0;
}

/* The found peak nearest f within rel (relative), or NULL. */
static const ident_found_peak *near_peak(const ident_found_peak *found, int n, double f, double rel)
{
    const ident_found_peak *best = NULL;
    for (int k = 0; k < n; k++)
        if (fabs(found[k].freq / f - 1) <= rel && (!best || fabs(found[k].freq - f) < fabs(best->freq - f)))
            best = &found[k];
    return best;
}

/* ---------------------------------------------------------------- exact recovery */

static void test_single_mode_exact(void **state)
{
    (void)state;
    /* one mode and a constant residual: exactly the local model, so the fit is exact to the
     * search's tolerance; with a mode outside the band its tail's curvature leaves a bias the
     * residual terms absorb to about 1e-5 (tests/peak_study.c measures it) */
    study_case pure = { "pure", 1, 1, { 10 }, { 1 }, 0.002, 0, 5, 20, { 0, 0 } };
    const study_case *far = find_case("single");
    static const double ZETAS[] = { 0.005, 0.01, 0.02, 0.05 };
    for (int c = 0; c < 2; c++)
        for (size_t zi = 0; zi < sizeof ZETAS / sizeof ZETAS[0]; zi++) {
            double zeta = ZETAS[zi], tol_f = c == 0 ? 1e-9 : 3e-5, tol_z = c == 0 ? 1e-7 : 1e-3;
            set_ctx("%s, zeta %g", c == 0 ? "pure mode" : "mode with a far one", zeta);
            ident_sweep *s = make_sweep(c == 0 ? &pure : far, zeta, 0, 1);
            assert_non_null(s);
            ident_found_peak found[MAX_FOUND];
            int n = estimate(s, 1, found);
            EXPECT(n == 1, "%d peaks, expected 1", n);
            if (n >= 1) {
                const ident_found_peak *p = &found[0];
                EXPECT(p->method == IDENT_PEAK_MODAL, "method %d, expected the modal fit", (int)p->method);
                EXPECT(fabs(p->freq / 10 - 1) < tol_f, "freq %.12g, true 10 (tolerance %g)", p->freq, tol_f);
                EXPECT(fabs(p->zeta_fit / zeta - 1) < tol_z, "zeta_fit %.10g, true %g", p->zeta_fit, zeta);
                /* the floor: the local model's own accuracy on clean sweeps (docs/peaks.md) */
                EXPECT(p->sigma >= 0.999999e-5 * p->freq && p->sigma < 1e-4 * p->freq, "sigma %g of a noise-free sweep",
                       p->sigma);
                EXPECT(p->quality > 0.99, "quality %g of an exact fit", p->quality);
                EXPECT(p->flags == 0, "flags %u", p->flags);
            }
            /* the other sign convention (exp(-i w t)): the conjugate, the same peak */
            for (int k = 0; k < s->n; k++) s->phase[k] = -s->phase[k];
            ident_found_peak conj[MAX_FOUND];
            int nc = estimate(s, 1, conj);
            EXPECT(nc == n && nc >= 1 && conj[0].method == IDENT_PEAK_MODAL && fabs(conj[0].freq / 10 - 1) < tol_f &&
                       fabs(conj[0].zeta_fit / zeta - 1) < tol_z,
                   "conjugate phase: %d peaks, freq %.12g, method %d", nc, nc ? conj[0].freq : NAN,
                   nc ? (int)conj[0].method : -1);
            /* a phase that never changes (a file that filled it with 0) is no phase */
            for (int k = 0; k < s->n; k++) s->phase[k] = 0;
            ident_found_peak flat[MAX_FOUND], mag[MAX_FOUND];
            int nf = estimate(s, 1, flat), nm = estimate(s, 0, mag);
            EXPECT(nf == nm && nf >= 1 && flat[0].method == IDENT_PEAK_PARABOLA && flat[0].freq == mag[0].freq,
                   "constant phase: %d peaks, method %d, freq %.12g; magnitude only: %d, %.12g", nf,
                   nf ? (int)flat[0].method : -1, nf ? flat[0].freq : NAN, nm, nm ? mag[0].freq : NAN);
            ident_sweep_free(s);
        }
    end_test();
}

/* ---------------------------------------------------------------- close modes */

static void test_two_close_modes(void **state)
{
    (void)state;
    const study_case *c = find_case("close3%");
    static const double ZETAS[] = { 0.005, 0.01, 0.02 };
    for (size_t zi = 0; zi < sizeof ZETAS / sizeof ZETAS[0]; zi++)
        for (int noisy = 0; noisy < 2; noisy++)
            for (int seed = 1; seed <= (noisy ? 10 : 1); seed++) {
                double zeta = ZETAS[zi];
                set_ctx("modes 10 and 10.3, zeta %g, noise %s, seed %d", zeta, noisy ? "1%" : "0", seed);
                ident_sweep *s = make_sweep(c, zeta, noisy ? 0.01 : 0, (unsigned long long)seed);
                assert_non_null(s);
                ident_found_peak found[MAX_FOUND];
                int n = estimate(s, 1, found);
                EXPECT(n == 2, "%d peaks, expected 2", n);
                for (int m = 0; m < 2; m++) {
                    const ident_found_peak *p = near_peak(found, n, c->f[m], 0.01);
                    EXPECT(p != NULL, "no peak near %g", c->f[m]);
                    if (!p) continue;
                    /* noise-free: the far mode's tail leaves about 1e-5; noisy: within 4 sigma */
                    double err = fabs(p->freq - c->f[m]), tol = noisy ? 4 * p->sigma : 5e-5 * c->f[m];
                    EXPECT(err <= tol, "mode %g found at %.8g (sigma %.3g, tolerance %.3g)", c->f[m], p->freq, p->sigma,
                           tol);
                    EXPECT(fabs(p->zeta_fit / zeta - 1) < (noisy ? 0.2 : 0.01), "zeta_fit %g, true %g", p->zeta_fit, zeta);
                }
                /* 3 zeta apart the two make one peak of magnitude: only the two-mode fit sees both */
                if (zeta >= 0.01 && n == 2) EXPECT(found[0].flags & IDENT_PEAK_TWO_MODE, "not flagged two-mode");
                ident_sweep_free(s);
            }
    end_test();
}

/* ---------------------------------------------------------------- the shoulder */

static void test_shoulder_rejected(void **state)
{
    (void)state;
    /* modes at 10 and 30; between two antiresonances a hump near 22.4 of half-power damping
     * 0.13 against 0.015, prominent by 10 dB */
    const study_case *c = find_case("shoulder");
    for (int noisy = 0; noisy < 2; noisy++)
        for (int use_phase = 0; use_phase < 2; use_phase++) {
            set_ctx("shoulder, zeta 0.015, noise %s, %s", noisy ? "2%" : "0", use_phase ? "modal" : "magnitude only");
            ident_sweep *s = make_sweep(c, 0.015, noisy ? 0.02 : 0, 7);
            assert_non_null(s);
            ident_found_peak found[MAX_FOUND];
            int n = estimate(s, use_phase, found);
            EXPECT(n == 2, "%d peaks, expected the 2 modes", n);
            for (int k = 0; k < n; k++)
                EXPECT(found[k].freq < 15 || found[k].freq > 27, "peak at %g (quality %g): the shoulder", found[k].freq,
                       found[k].quality);
            EXPECT(near_peak(found, n, 10, 0.005) && near_peak(found, n, 30, 0.005), "the modes 10 and 30 not both found");
            /* kept, it is there and flagged */
            ident_peak_opts o = ident_peak_opts_default();
            o.use_phase = use_phase;
            o.keep_rejected = 1;
            int nk = 0;
            assert_int_equal(ident_estimate_peaks(s, &o, found, MAX_FOUND, &nk), IDENT_OK);
            int shoulder = 0;
            for (int k = 0; k < nk; k++)
                if (found[k].index > 0 && s->freq[found[k].index] > 20 && s->freq[found[k].index] < 25) {
                    shoulder++;
                    EXPECT(found[k].flags & IDENT_PEAK_REJECTED, "the shoulder candidate is not flagged rejected");
                    EXPECT(found[k].quality < 0.5, "the shoulder's quality %g", found[k].quality);
                    EXPECT(found[k].zeta > 0.1, "the shoulder's half-power damping %g, expected about 0.13", found[k].zeta);
                }
            EXPECT(shoulder == 1, "%d shoulder candidates kept, expected 1", shoulder);
            ident_sweep_free(s);
        }
    end_test();
}

/* ---------------------------------------------------------------- a weak mode beside a strong one */

static void test_weak_neighbour(void **state)
{
    (void)state;
    /* a mode at 10 (residue 1) 9% below one at 10.9 (residue -3), as in the demo campaign's
     * tests t04 and t12. At 0.01 it stands 3 dB above its saddle, no candidate, and lies beyond
     * the strong one's two-mode band: it was missed; the flank search finds it. At zeta 0.005 it
     * is a candidate of its own 17 half-widths from the strong one, where the one-mode fit was
     * biased by 6e-5 (1.7 sigma) without noise; the strong candidate's search reaches it beyond its band.
     * Both modes must be kept, within their sigmas of the truth, with sigmas no wider than a few
     * times those of the study (tests/peak_study.c: 3e-5 to 4e-4 relative). */
    const study_case *c = find_case("weak9%");
    static const double ZETAS[] = { 0.005, 0.01, 0.02 }, NOISES[] = { 0, 0.01, 0.03 };
    for (size_t zi = 0; zi < sizeof ZETAS / sizeof ZETAS[0]; zi++)
        for (size_t ni = 0; ni < sizeof NOISES / sizeof NOISES[0]; ni++)
            for (int seed = 1; seed <= (NOISES[ni] > 0 ? 5 : 1); seed++) {
                double zeta = ZETAS[zi], noise = NOISES[ni];
                set_ctx("modes 10 and 10.9, zeta %g, noise %g, seed %d", zeta, noise, seed);
                ident_sweep *s = make_sweep(c, zeta, noise, (unsigned long long)seed);
                assert_non_null(s);
                ident_found_peak found[MAX_FOUND];
                int n = estimate(s, 1, found);
                EXPECT(n == 2, "%d peaks, expected 2", n);
                for (int m = 0; m < 2; m++) {
                    const ident_found_peak *p = near_peak(found, n, c->f[m], 0.02);
                    EXPECT(p != NULL, "no peak near %g", c->f[m]);
                    if (!p) continue;
                    double err = fabs(p->freq - c->f[m]), tol = noise > 0 ? 4 * p->sigma : 5e-5 * c->f[m];
                    EXPECT(p->quality >= 0.5, "mode %g: quality %g", c->f[m], p->quality);
                    EXPECT(err <= tol, "mode %g found at %.8g (sigma %.3g, tolerance %.3g)", c->f[m], p->freq, p->sigma,
                           tol);
                    EXPECT(p->sigma <= (noise > 0 ? 1e-3 : 2e-5) * c->f[m], "mode %g: sigma %.3g", c->f[m], p->sigma);
                    EXPECT(fabs(p->zeta_fit / zeta - 1) < (noise > 0 ? 0.2 : 0.01), "mode %g: zeta_fit %g, true %g",
                           c->f[m], p->zeta_fit, zeta);
                }
                ident_sweep_free(s);
            }
    end_test();
}

/* ---------------------------------------------------------------- near an antiresonance */

static void test_near_zero(void **state)
{
    (void)state;
    /* zeros 3% above and 15% below the mode: the magnitude's top leans away from the zero (the
     * magnitude-only bias, docs/peaks.md: -0.08% at zeta 0.005, -0.3% at 0.01, -0.8% at 0.02),
     * the modal fit's residual terms place the zero and leave none */
    const study_case *c = find_case("zero+3%");
    static const double ZETAS[] = { 0.005, 0.01, 0.02 };
    static const double MAG_BIAS[] = { -7.9e-4, -2.73e-3, -7.81e-3 };
    for (size_t zi = 0; zi < 3; zi++) {
        double zeta = ZETAS[zi];
        set_ctx("zero 3%% above, zeta %g", zeta);
        ident_sweep *s = make_sweep(c, zeta, 0, 1);
        assert_non_null(s);
        ident_found_peak found[MAX_FOUND];
        int n = estimate(s, 1, found);
        EXPECT(n == 1 && fabs(found[0].freq / 10 - 1) < 1e-8, "modal: %d peaks, the first at %.10g, true 10", n,
               n > 0 ? found[0].freq : NAN);
        n = estimate(s, 0, found);
        double bias = n == 1 ? found[0].freq / 10 - 1 : NAN;
        EXPECT(fabs(bias - MAG_BIAS[zi]) < 0.1 * fabs(MAG_BIAS[zi]), "magnitude only: bias %.3g, documented %.3g", bias,
               MAG_BIAS[zi]);
        ident_sweep_free(s);
        /* with noise the modal estimate stays within its sigma */
        int inside = 0;
        for (int seed = 1; seed <= 20; seed++) {
            s = make_sweep(c, zeta, 0.02, (unsigned long long)seed);
            n = estimate(s, 1, found);
            inside += n == 1 && fabs(found[0].freq - 10) <= 3 * found[0].sigma;
            ident_sweep_free(s);
        }
        EXPECT(inside >= 19, "noise 2%%: %d of 20 within 3 sigma", inside);
    }
    end_test();
}

/* ---------------------------------------------------------------- sigma */

static void test_sigma_coverage(void **state)
{
    (void)state;
    /* 200 seeded sweeps: the share of estimates within 2 sigma of the truth (0.954 for a
     * correct normal sigma) */
    const study_case *c = find_case("single");
    for (int use_phase = 1; use_phase >= 0; use_phase--) {
        set_ctx("single mode, zeta 0.02, noise 3%%, %s", use_phase ? "modal" : "magnitude only");
        int inside = 0, total = 0;
        for (int r = 0; r < 200; r++) {
            ident_sweep *s = make_sweep(c, 0.02, 0.03, 5000 + (unsigned long long)r);
            assert_non_null(s);
            ident_found_peak found[MAX_FOUND];
            int n = estimate(s, use_phase, found);
            const ident_found_peak *p = near_peak(found, n, 10, 0.02);
            if (p && p->sigma > 0) {
                total++;
                inside += fabs(p->freq - 10) <= 2 * p->sigma;
            }
            ident_sweep_free(s);
        }
        double share = total ? (double)inside / total : 0;
        EXPECT(total == 200, "%d of 200 sweeps gave the peak with a sigma", total);
        EXPECT(share >= 0.85 && share <= 0.99, "%.3f within 2 sigma, expected 0.85 to 0.99", share);
    }
    end_test();
}

/* ---------------------------------------------------------------- the magnitude-only method */

/* The method before the modal estimator, as it was written: a walk from each maximum to higher
 * ground for the prominence (quadratic on plateaus), the parabola and the half-power points. The
 * magnitude-only method must give the same numbers. */
static double oracle_db(double m) { return 20 * log10(m > 1e-300 ? m : 1e-300); }

static int oracle_peaks(const ident_sweep *s, double min_prom, ident_found_peak *out, int max)
{
    int n = s->n, count = 0;
    for (int i = 1; i < n - 1 && count < max; i++) {
        if (!(s->mag[i] > s->mag[i - 1] && s->mag[i] >= s->mag[i + 1])) continue;
        double h = oracle_db(s->mag[i]), left = h, right = h;
        for (int l = i - 1; l >= 0 && s->mag[l] <= s->mag[i]; l--) left = fmin(left, oracle_db(s->mag[l]));
        for (int r = i + 1; r < n && s->mag[r] <= s->mag[i]; r++) right = fmin(right, oracle_db(s->mag[r]));
        double prom = h - fmax(left, right);
        if (prom < min_prom) continue;
        double x0 = log(s->freq[i - 1]), x1 = log(s->freq[i]), x2 = log(s->freq[i + 1]);
        double y0 = oracle_db(s->mag[i - 1]), y1 = h, y2 = oracle_db(s->mag[i + 1]);
        double d = (x0 - x1) * (x0 - x2) * (x1 - x2);
        double a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
        double b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
        double xf = x1, yf = y1;
        if (a < 0) {
            xf = fmin(fmax(-b / (2 * a), x0), x2);
            yf = y1 + a * (xf - x1) * (xf - x1) + (2 * a * x1 + b) * (xf - x1);
        }
        ident_found_peak *p = &out[count++];
        p->freq = exp(xf);
        p->mag = pow(10, yf / 20);
        p->prominence = prom;
        p->index = i;
        double level = yf - 10 * log10(2.0);
        int lo = i, hi = i;
        while (lo > 0 && oracle_db(s->mag[lo]) > level && s->mag[lo - 1] <= s->mag[i]) lo--;
        while (hi < n - 1 && oracle_db(s->mag[hi]) > level && s->mag[hi + 1] <= s->mag[i]) hi++;
        p->zeta = NAN;
        if (oracle_db(s->mag[lo]) <= level && oracle_db(s->mag[hi]) <= level) {
            double t1 = (level - oracle_db(s->mag[lo])) / (oracle_db(s->mag[lo + 1]) - oracle_db(s->mag[lo]));
            double t2 = (level - oracle_db(s->mag[hi - 1])) / (oracle_db(s->mag[hi]) - oracle_db(s->mag[hi - 1]));
            double f1 = exp(log(s->freq[lo]) + t1 * (log(s->freq[lo + 1]) - log(s->freq[lo])));
            double f2 = exp(log(s->freq[hi - 1]) + t2 * (log(s->freq[hi]) - log(s->freq[hi - 1])));
            p->zeta = (f2 - f1) / (2 * p->freq);
        }
    }
    return count;
}

static int same(double a, double b) { return a == b || (isnan(a) && isnan(b)) || fabs(a - b) <= 1e-12 * fabs(b); }

static void test_magnitude_unchanged(void **state)
{
    (void)state;
    for (int ci = 0; ci < NCASES; ci++)
        for (int noisy = 0; noisy < 3; noisy++)
            for (int z = 0; z < 2; z++) {
                const study_case *c = &PEAK_CASES[ci];
                double zeta = z ? 0.02 : 0.005, noise = noisy * 0.2;   /* 20% and 40% noise: many ripples */
                set_ctx("%s, zeta %g, noise %g", c->name, zeta, noise);
                ident_sweep *s = make_sweep(c, zeta, noise, 11);
                assert_non_null(s);
                for (int t = 0; t < 2; t++) {
                    double prom = t ? 1 : 6;
                    ident_found_peak got[MAX_FOUND], want[MAX_FOUND];
                    int n = -1, m = oracle_peaks(s, prom, want, MAX_FOUND);
                    assert_int_equal(ident_find_peaks(s, prom, got, MAX_FOUND, &n), IDENT_OK);
                    EXPECT(n == m, "prominence %g: %d peaks, the walk finds %d", prom, n, m);
                    for (int k = 0; k < n && k < m; k++)
                        EXPECT(got[k].index == want[k].index && same(got[k].freq, want[k].freq) &&
                                   same(got[k].mag, want[k].mag) && same(got[k].zeta, want[k].zeta) &&
                                   same(got[k].prominence, want[k].prominence),
                               "peak %d: index %d freq %.15g zeta %.15g prom %.15g; the walk: %d %.15g %.15g %.15g", k,
                               got[k].index, got[k].freq, got[k].zeta, got[k].prominence, want[k].index, want[k].freq,
                               want[k].zeta, want[k].prominence);
                }
                ident_sweep_free(s);
            }
    end_test();
}

/* ---------------------------------------------------------------- linear time (issue 12) */

static double cpu_seconds(void) { return (double)clock() / CLOCKS_PER_SEC; }

static void test_plateau_linear(void **state)
{
    (void)state;
    /* 1M points alternating 1e-6 / 2e-6: 500,000 maxima of prominence 6.02 dB, each of which the
     * walk crossed the whole plateau for (7-11 s for 1000 of them). The bound is generous (about
     * 0.3 s here; a sanitizer build is slower); the quadratic walk takes minutes for all. */
    enum { N = 1000000 };
    static ident_found_peak found[N / 2 + 1];
    for (int with_phase = 0; with_phase < 2; with_phase++) {
        ident_sweep *s = ident_sweep_new(N, with_phase);
        assert_non_null(s);
        for (int k = 0; k < N; k++) {
            s->freq[k] = 1 + k;
            s->mag[k] = k % 2 ? 2e-6 : 1e-6;
            if (with_phase) s->phase[k] = -1e-4 * k;   /* a phase that varies: the modal path */
        }
        static const int MAXES[] = { 1000, N / 2 + 1 };
        for (int mi = 0; mi < 2; mi++) {
            set_ctx("plateau of %d points, %s, room for %d", N, with_phase ? "with a phase" : "magnitude only", MAXES[mi]);
            ident_peak_opts o = ident_peak_opts_default();
            o.min_quality = 0;
            int n = 0;
            double t0 = cpu_seconds();
            ident_status st = ident_estimate_peaks(s, &o, found, MAXES[mi], &n);
            double t = cpu_seconds() - t0;
            EXPECT(st == IDENT_OK, "status %d", (int)st);
            EXPECT(t < 4, "%.2f s of CPU, expected well under a second", t);
            /* every odd point but the last, which has no right neighbour */
            EXPECT(n == (mi == 0 ? 1000 : N / 2 - 1), "%d peaks", n);
            for (int k = 0; k < n; k++)
                if (!(found[k].index % 2 == 1 && fabs(found[k].prominence - 20 * log10(2.0)) < 1e-9)) {
                    EXPECT(0, "peak %d at index %d, prominence %g", k, found[k].index, found[k].prominence);
                    break;
                }
            /* a point above half power is a peak no fit can resolve */
            if (with_phase && n > 0) EXPECT(found[0].flags & IDENT_PEAK_UNDERSAMPLED, "flags %u", found[0].flags);
        }
        ident_sweep_free(s);
    }
    end_test();
}

/* ---------------------------------------------------------------- band, exclusions, checks */

static void test_band_and_exclusions(void **state)
{
    (void)state;
    /* modes at 10 and 15 */
    study_case two = { "two", 2, 2, { 10, 15 }, { 1, 2.25 }, 0, 0, 5, 20, { 0, 0 } };
    ident_sweep *s = make_sweep(&two, 0.01, 0, 1);
    assert_non_null(s);
    struct {
        const char *name;
        double lo, hi;
        ident_band ex[2];
        int nex;
        int expect10, expect15;
    } CASES[] = {
        { "everything", 0, INFINITY, { { 0, 0 } }, 0, 1, 1 },
        { "band to 12", 0, 12, { { 0, 0 } }, 0, 1, 0 },
        { "band from 12", 12, 30, { { 0, 0 } }, 0, 0, 1 },
        { "15 excluded", 0, INFINITY, { { 14, 16 } }, 1, 1, 0 },
        { "both excluded", 0, INFINITY, { { 9, 11 }, { 14.9, 15.1 } }, 2, 0, 0 },
        /* the upper flank of 10 cut away: the peak stands at a piece's edge, still found */
        { "10's flank excluded", 0, INFINITY, { { 10.3, 13 } }, 1, 1, 1 },
    };
    for (size_t i = 0; i < sizeof CASES / sizeof CASES[0]; i++)
        for (int use_phase = 0; use_phase < 2; use_phase++) {
            set_ctx("%s, %s", CASES[i].name, use_phase ? "modal" : "magnitude only");
            ident_peak_opts o = ident_peak_opts_default();
            o.use_phase = use_phase;
            o.band_lo = CASES[i].lo;
            o.band_hi = CASES[i].hi;
            o.exclude = CASES[i].ex;
            o.nexclude = CASES[i].nex;
            ident_found_peak found[MAX_FOUND];
            int n = 0;
            assert_int_equal(ident_estimate_peaks(s, &o, found, MAX_FOUND, &n), IDENT_OK);
            int has10 = near_peak(found, n, 10, 0.005) != NULL, has15 = near_peak(found, n, 15, 0.005) != NULL;
            EXPECT(has10 == CASES[i].expect10 && has15 == CASES[i].expect15 && n == has10 + has15,
                   "%d peaks; 10 found %d (expected %d), 15 found %d (expected %d)", n, has10, CASES[i].expect10, has15,
                   CASES[i].expect15);
            for (int k = 0; k < n; k++) {
                EXPECT(found[k].freq >= o.band_lo && found[k].freq <= o.band_hi, "peak %g outside the band", found[k].freq);
                for (int x = 0; x < o.nexclude; x++)
                    EXPECT(!(s->freq[found[k].index] >= o.exclude[x].lo && s->freq[found[k].index] <= o.exclude[x].hi),
                           "peak %g in an excluded range", found[k].freq);
            }
        }
    /* room for one: the first */
    set_ctx("room for one peak");
    ident_found_peak one;
    int n = 0;
    ident_peak_opts o = ident_peak_opts_default();
    assert_int_equal(ident_estimate_peaks(s, &o, &one, 1, &n), IDENT_OK);
    EXPECT(n == 1 && fabs(one.freq / 10 - 1) < 1e-4, "%d peaks, %.8g", n, one.freq);
    ident_sweep_free(s);
    end_test();
}

static void test_undersampled(void **state)
{
    (void)state;
    /* 40 points per decade: the peak of zeta 0.005 has one point above half power; the modal fit
     * needs more, so the magnitude-only method answers, flagged */
    int n = 61;
    ident_sweep *s = ident_sweep_new(n, 1);
    assert_non_null(s);
    for (int k = 0; k < n; k++) {
        double f = 5 * pow(10, k / 40.0);
        double complex h = 1 / (100 - f * f + 2 * I * 0.005 * 10 * f);
        s->freq[k] = f;
        s->mag[k] = cabs(h);
        s->phase[k] = carg(h) * 180 / FLEX_PI;
    }
    ident_found_peak found[MAX_FOUND];
    int np = estimate(s, 1, found);
    EXPECT(np == 1 && found[0].method == IDENT_PEAK_PARABOLA && (found[0].flags & IDENT_PEAK_UNDERSAMPLED) &&
               fabs(found[0].freq / 10 - 1) < 0.03 && found[0].sigma > 0,
           "%d peaks; method %d, flags %u, freq %g, sigma %g", np, np ? (int)found[0].method : -1, np ? found[0].flags : 0,
           np ? found[0].freq : NAN, np ? found[0].sigma : NAN);
    ident_sweep_free(s);
    end_test();
}

static void test_bad_input(void **state)
{
    (void)state;
    ident_sweep *s = make_sweep(find_case("single"), 0.02, 0, 1);
    assert_non_null(s);
    ident_found_peak found[4];
    int n;
    ident_peak_opts o = ident_peak_opts_default();
    EXPECT(ident_estimate_peaks(NULL, &o, found, 4, &n) == IDENT_EINVAL, "NULL sweep");
    EXPECT(ident_estimate_peaks(s, NULL, found, 4, &n) == IDENT_EINVAL, "NULL settings");
    EXPECT(ident_estimate_peaks(s, &o, NULL, 4, &n) == IDENT_EINVAL, "NULL output");
    EXPECT(ident_estimate_peaks(s, &o, found, -1, &n) == IDENT_EINVAL, "max -1");
    EXPECT(ident_estimate_peaks(s, &o, found, 4, NULL) == IDENT_EINVAL, "NULL count");
    ident_band bad_range = { 3, 2 };
    struct {
        const char *name;
        double prom, lo, hi, q;
        const ident_band *ex;
        int nex;
    } BAD[] = {
        { "prominence 0", 0, 0, INFINITY, 0.5, NULL, 0 },  { "prominence nan", NAN, 0, INFINITY, 0.5, NULL, 0 },
        { "band lo > hi", 6, 10, 5, 0.5, NULL, 0 },        { "band nan", 6, NAN, INFINITY, 0.5, NULL, 0 },
        { "min quality 1.5", 6, 0, INFINITY, 1.5, NULL, 0 }, { "min quality -0.1", 6, 0, INFINITY, -0.1, NULL, 0 },
        { "exclude lo > hi", 6, 0, INFINITY, 0.5, &bad_range, 1 }, { "exclude NULL", 6, 0, INFINITY, 0.5, NULL, 2 },
    };
    for (size_t i = 0; i < sizeof BAD / sizeof BAD[0]; i++) {
        ident_peak_opts b = ident_peak_opts_default();
        b.min_prominence_db = BAD[i].prom;
        b.band_lo = BAD[i].lo;
        b.band_hi = BAD[i].hi;
        b.min_quality = BAD[i].q;
        b.exclude = BAD[i].ex;
        b.nexclude = BAD[i].nex;
        n = 7;
        EXPECT(ident_estimate_peaks(s, &b, found, 4, &n) == IDENT_EVALUE && n == 0, "%s: not refused", BAD[i].name);
    }
    /* a sweep that breaks its rules */
    double keep = s->freq[100];
    s->freq[100] = s->freq[99];
    EXPECT(ident_estimate_peaks(s, &o, found, 4, &n) == IDENT_EVALUE, "repeated frequency accepted");
    s->freq[100] = keep;
    s->mag[50] = NAN;
    EXPECT(ident_estimate_peaks(s, &o, found, 4, &n) == IDENT_EVALUE, "NaN magnitude accepted");
    s->mag[50] = 1;
    s->phase[60] = INFINITY;
    EXPECT(ident_estimate_peaks(s, &o, found, 4, &n) == IDENT_EVALUE, "infinite phase accepted");
    ident_sweep_free(s);
    end_test();
}

/* ---------------------------------------------------------------- the local fit's covariance */

/* The fit's parameters as 8 reals (w, zeta, a, c, e) and back. */
static void fit_get(const pf_fit *f, double *x)
{
    double v[8] = { f->w[0], f->z[0], creal(f->a[0]), cimag(f->a[0]), creal(f->c), cimag(f->c), creal(f->e), cimag(f->e) };
    memcpy(x, v, sizeof v);
}

static void fit_set(pf_fit *f, const double *x)
{
    f->w[0] = x[0];
    f->z[0] = x[1];
    f->a[0] = x[2] + I * x[3];
    f->c = x[4] + I * x[5];
    f->e = x[6] + I * x[7];
}

static void test_covariance_fd(void **state)
{
    (void)state;
    /* a noisy band about a mode at 10, fitted; then J by central differences of the weighted
     * residuals g (y - model) over the 8 parameters, (J^T J)^-1 by Gauss-Jordan, scaled by
     * rss / (2n - 8): the variance of w must be the fit's */
    enum { NB = 41, P = 8 };
    ident_sweep *s = make_sweep(find_case("single"), 0.02, 0.02, 3);
    assert_non_null(s);
    int first = 0;
    while (s->freq[first] < 10 * exp(-0.06)) first++;
    double u[NB], g[NB];
    double complex y[NB];
    for (int k = 0; k < NB; k++) {
        double ph = s->phase[first + k] * FLEX_PI / 180;
        u[k] = s->freq[first + k] / 10;
        y[k] = s->mag[first + k] * (cos(ph) + I * sin(ph)) / 25;
        g[k] = 1 / cabs(y[k]);
    }
    pf_band band = { NB, u, y, g };
    pf_ws *ws = pf_ws_new(NB);
    assert_non_null(ws);
    pf_fit f;
    memset(&f, 0, sizeof f);
    double w0 = 1, z0 = 0.02;
    assert_int_equal(pf_fit_modes(ws, &band, 1, &w0, &z0, &f), 0);
    double x[P], jac[2 * NB][P], a[P][2 * P];
    fit_get(&f, x);
    for (int j = 0; j < P; j++) {
        double h = 1e-6 * fmax(fabs(x[j]), 1e-3), xp[P], xm[P];
        memcpy(xp, x, sizeof x);
        memcpy(xm, x, sizeof x);
        xp[j] += h;
        xm[j] -= h;
        pf_fit fp = f, fm = f;
        fit_set(&fp, xp);
        fit_set(&fm, xm);
        for (int k = 0; k < NB; k++) {
            double complex d = (pf_model(&fp, u[k]) - pf_model(&fm, u[k])) / (2 * h) * g[k];
            jac[2 * k][j] = creal(d);
            jac[2 * k + 1][j] = cimag(d);
        }
    }
    for (int i = 0; i < P; i++)
        for (int j = 0; j < 2 * P; j++) {
            a[i][j] = j == P + i;
            if (j < P)
                for (int k = 0; k < 2 * NB; k++) a[i][j] += jac[k][i] * jac[k][j];
        }
    for (int c = 0; c < P; c++) {
        int piv = c;
        for (int r = c + 1; r < P; r++)
            if (fabs(a[r][c]) > fabs(a[piv][c])) piv = r;
        for (int j = 0; j < 2 * P; j++) { double t = a[c][j]; a[c][j] = a[piv][j]; a[piv][j] = t; }
        double d = a[c][c];
        for (int j = 0; j < 2 * P; j++) a[c][j] /= d;
        for (int r = 0; r < P; r++)
            if (r != c) {
                double m = a[r][c];
                for (int j = 0; j < 2 * P; j++) a[r][j] -= m * a[c][j];
            }
    }
    double rss = 0;
    for (int k = 0; k < NB; k++) rss += pow(cabs(y[k] - pf_model(&f, u[k])) * g[k], 2);
    double s2 = rss / (2 * NB - P), var_w = s2 * a[0][P], var_z = s2 * a[1][P + 1];
    set_ctx("one mode, 41 points, noise 2%%");
    EXPECT(fabs(rss / f.rss - 1) < 1e-9, "rss %.12g, the fit's %.12g", rss, f.rss);
    EXPECT(fabs(sqrt(f.var_w[0] / var_w) - 1) < 1e-4, "sd of w %.8g, from finite differences %.8g", sqrt(f.var_w[0]),
           sqrt(var_w));
    EXPECT(fabs(sqrt(f.var_z[0] / var_z) - 1) < 1e-4, "sd of zeta %.8g, from finite differences %.8g", sqrt(f.var_z[0]),
           sqrt(var_z));
    /* and the fit is a minimum: the gradient J^T r vanishes */
    for (int j = 0; j < P; j++) {
        double grad = 0, norm = 0;
        for (int k = 0; k < NB; k++) {
            double complex r = (y[k] - pf_model(&f, u[k])) * g[k];
            grad += jac[2 * k][j] * creal(r) + jac[2 * k + 1][j] * cimag(r);
            norm += jac[2 * k][j] * jac[2 * k][j] + jac[2 * k + 1][j] * jac[2 * k + 1][j];
        }
        EXPECT(fabs(grad) < 1e-6 * sqrt(norm * rss), "gradient %g along parameter %d", grad, j);
    }
    pf_ws_free(ws);
    ident_sweep_free(s);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_mode_exact),   cmocka_unit_test(test_two_close_modes),
        cmocka_unit_test(test_shoulder_rejected),   cmocka_unit_test(test_weak_neighbour),
        cmocka_unit_test(test_near_zero),
        cmocka_unit_test(test_sigma_coverage),      cmocka_unit_test(test_magnitude_unchanged),
        cmocka_unit_test(test_plateau_linear),      cmocka_unit_test(test_band_and_exclusions),
        cmocka_unit_test(test_undersampled),        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_covariance_fd),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
