/* peak_study.c: bias and spread of the peak estimator (ident_estimate_peaks) on simulated sweeps
 * with known truth (docs/peaks.md, "Measured bias and spread"): closed-form sums of modes on a
 * logarithmic grid, seeded noise as `flexid simulate --sweep` adds it (ident_sim_noise: the
 * magnitude times |1 + e z|, the phase plus e z radians), each sweep estimated with its phase
 * (the modal fits) and without (the magnitude-only method). `make peak-study` runs it; not part
 * of `make test` (a few minutes). Usage: peak_study [REPLICATES] [CASE], or
 * peak_study show CASE ZETA NOISE SEED: every candidate of one sweep, rejected ones too. */
#include "peak_cases.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_TRUE = 2, MAX_FOUND = 64 };

typedef struct {
    int reps, detected, extra;
    double sum, sum2, zsum, cover, nsig;
    double sig[4096];
} tally;

static void put(const char *fmt, int width, double v)
{
    if (isfinite(v)) printf(fmt, v);
    else printf("%*s", width, "-");
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int show(int argc, char **argv)
{
    if (argc != 6) { fprintf(stderr, "usage: peak_study show CASE ZETA NOISE SEED\n"); return 2; }
    for (size_t ci = 0; ci < NCASES; ci++) {
        if (strcmp(PEAK_CASES[ci].name, argv[2])) continue;
        ident_sweep *s = make_sweep(&PEAK_CASES[ci], atof(argv[3]), atof(argv[4]), strtoull(argv[5], NULL, 10));
        for (int method = 0; s && method < 2; method++) {
            ident_peak_opts o = ident_peak_opts_default();
            o.use_phase = method == 0;
            o.keep_rejected = 1;
            ident_found_peak f[MAX_FOUND];
            int nf = 0;
            ident_estimate_peaks(s, &o, f, MAX_FOUND, &nf);
            for (int k = 0; k < nf; k++)
                printf("%-9s freq %.8g sigma %.3g quality %.3f zeta_fit %.4g zeta_hp %.4g prom %.3g flags %u index %d\n",
                       method == 0 ? "modal" : "magnitude", f[k].freq, f[k].sigma, f[k].quality, f[k].zeta_fit, f[k].zeta,
                       f[k].prominence, f[k].flags, f[k].index);
        }
        ident_sweep_free(s);
        return 0;
    }
    fprintf(stderr, "peak_study: no case %s\n", argv[2]);
    return 2;
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "show") == 0) return show(argc, argv);
    int reps = argc > 1 ? atoi(argv[1]) : 200;
    const char *only = argc > 2 ? argv[2] : NULL;
    if (reps < 2 || reps > 4096) { fprintf(stderr, "usage: peak_study [REPLICATES 2..4096] [CASE]\n"); return 2; }
    static const double ZETAS[] = { 0.005, 0.01, 0.02, 0.05 };
    static const double NOISES[] = { 0, 0.01, 0.03, 0.05 };
    printf("# peak_study %d replicates per row; bias and sd relative to the true frequency; sigma the\n"
           "# median reported (relative); cover2 the share within 2 sigma; detect the share found;\n"
           "# extra the false peaks per sweep\n", reps);
    printf("%-9s %6s %5s %-9s %4s %7s %6s %10s %9s %9s %7s %9s\n", "case", "zeta", "noise", "method", "mode",
           "detect", "extra", "bias_f", "sd_f", "sigma", "cover2", "bias_zeta");
    for (size_t ci = 0; ci < NCASES; ci++) {
        const study_case *c = &PEAK_CASES[ci];
        if (only && strcmp(only, c->name)) continue;
        for (size_t zi = 0; zi < sizeof ZETAS / sizeof ZETAS[0]; zi++)
            for (size_t ni = 0; ni < sizeof NOISES / sizeof NOISES[0]; ni++)
                for (int method = 0; method < 2; method++) {
                    double zeta = ZETAS[zi], noise = NOISES[ni];
                    static tally t[MAX_TRUE];
                    memset(t, 0, sizeof t);
                    int nrep = noise > 0 ? reps : 1, extra = 0;
                    for (int r = 0; r < nrep; r++) {
                        ident_sweep *s = make_sweep(c, zeta, noise, 1000 + (unsigned long long)r);
                        if (!s) return 1;
                        ident_peak_opts o = ident_peak_opts_default();
                        o.use_phase = method == 0;
                        ident_found_peak found[MAX_FOUND];
                        int nf = 0;
                        if (ident_estimate_peaks(s, &o, found, MAX_FOUND, &nf)) return 1;
                        int used[MAX_FOUND] = { 0 };
                        for (int m = 0; m < c->ntrue; m++) {
                            /* the nearest unused peak within half the distance to the other mode
                             * and two bandwidths */
                            double ft = c->f[m], tol = 2 * zeta * ft;
                            for (int o2 = 0; o2 < c->ntrue; o2++)
                                if (o2 != m) tol = fmin(tol, 0.5 * fabs(c->f[o2] - ft));
                            int best = -1;
                            for (int k = 0; k < nf; k++)
                                if (!used[k] && fabs(found[k].freq - ft) <= tol &&
                                    (best < 0 || fabs(found[k].freq - ft) < fabs(found[best].freq - ft)))
                                    best = k;
                            tally *ta = &t[m];
                            ta->reps++;
                            if (best < 0) continue;
                            used[best] = 1;
                            double e = found[best].freq / ft - 1, sg = found[best].sigma / ft;
                            double z = isfinite(found[best].zeta_fit) ? found[best].zeta_fit : found[best].zeta;
                            ta->detected++;
                            ta->sum += e;
                            ta->sum2 += e * e;
                            ta->zsum += z / zeta - 1;
                            if (isfinite(sg)) {
                                ta->sig[(int)ta->nsig++] = sg;
                                if (fabs(e) <= 2 * sg) ta->cover++;
                            }
                        }
                        for (int k = 0; k < nf; k++)
                            if (!used[k] && found[k].freq >= c->lo && found[k].freq <= c->hi) extra++;
                        ident_sweep_free(s);
                    }
                    for (int m = 0; m < c->ntrue; m++) {
                        tally *ta = &t[m];
                        int d = ta->detected;
                        double mean = d ? ta->sum / d : NAN;
                        double sd = d > 1 ? sqrt(fmax(0, (ta->sum2 - d * mean * mean) / (d - 1))) : NAN;
                        double med = NAN;
                        if (ta->nsig > 0) {
                            qsort(ta->sig, (size_t)ta->nsig, sizeof *ta->sig, cmp);
                            med = ta->sig[(int)ta->nsig / 2];
                        }
                        printf("%-9s %6.3f %5.2f %-9s %4d %7.3f %6.2f", c->name, zeta, noise,
                               method == 0 ? "modal" : "magnitude", m + 1, (double)d / ta->reps,
                               m == 0 ? (double)extra / nrep : 0.0);
                        /* a figure with nothing to measure (no detection, one replicate) is "-" */
                        put(" %+10.2e", 11, mean);
                        put(" %9.2e", 10, sd);
                        put(" %9.2e", 10, med);
                        put(" %7.3f", 8, ta->nsig > 0 ? ta->cover / ta->nsig : NAN);
                        put(" %+9.3f", 10, d ? ta->zsum / d : NAN);
                        putchar('\n');
                    }
                    fflush(stdout);
                }
    }
    return 0;
}
