/* peak_cases.h: simulated swept-sine responses with known truth for the peak estimator's tests
 * (test_peaks.c) and its study (peak_study.c): closed-form sums of modes on a logarithmic grid
 * (800 points per decade), noise as `flexid simulate --sweep` adds it (ident_sim_noise). */
#ifndef PEAK_CASES_H
#define PEAK_CASES_H

#include "ident.h"

#include <complex.h>
#include <math.h>

enum { POINTS_PER_DECADE = 800 };

/* A case: modes (frequency, residue), a constant residual and a mass line -mass / f^2, on
 * [lo, hi]; the modes whose estimates count are the first ntrue. With zeros given, residual and
 * mass are chosen so that the undamped response vanishes there. */
typedef struct {
    const char *name;
    int nmodes, ntrue;
    double f[3], a[3];
    double residual, mass;
    double lo, hi;
    double zero[2];
} study_case;

static const study_case PEAK_CASES[] = {
    /* one mode at 10, a far one at 40 outside the band (its tail is the residual) */
    { "single", 2, 1, { 10, 40 }, { 1, 4 }, 0, 0, 5, 20, { 0, 0 } },
    /* two modes 3% apart, equal residues */
    { "close3%", 3, 2, { 10, 10.3, 40 }, { 1, 1, 4 }, 0, 0, 5, 20, { 0, 0 } },
    /* a mode between antiresonances 3% above it and 15% below (a mass line and a residual) */
    { "zero+3%", 1, 1, { 10 }, { 1 }, 0, 0, 7, 14, { 8.5, 10.3 } },
    /* modes at 10 and 30 with a residual making a hump between two antiresonances near 22
     * (half-power width about 0.13 at zeta 0.015): the hump must not be a peak */
    { "shoulder", 2, 2, { 10, 30 }, { 1, -1 }, 0.007, 0, 5, 40, { 0, 0 } },
    /* a weak mode 9% below a strong one of the opposite residue (its own peak 8 dB higher),
     * an antiresonance 5% below the weak mode: the strong mode stands 27-39 dB above its
     * saddles, the weak one 8 dB at zeta 0.005, 3 dB at 0.01 and makes no maximum at all at
     * 0.02 (the demo campaign's tests t04 and t12) */
    { "weak9%", 2, 2, { 10, 10.9 }, { 1, -3 }, 0, 0, 7, 14, { 0, 0 } },
};

static inline double complex case_response(const study_case *c, double zeta, double f)
{
    double complex h = c->residual - c->mass / (f * f);
    for (int m = 0; m < c->nmodes; m++) {
        double fr = c->f[m];
        h += c->a[m] / (fr * fr - f * f + 2 * I * zeta * fr * f);
    }
    return h;
}

/* residual - mass / z^2 = -(undamped modes at z), at both zeros */
static inline study_case with_zeros(const study_case *c)
{
    study_case d = *c;
    if (!(c->zero[0] > 0)) return d;
    double rhs[2];
    for (int i = 0; i < 2; i++) {
        rhs[i] = 0;
        for (int m = 0; m < c->nmodes; m++) rhs[i] -= c->a[m] / (c->f[m] * c->f[m] - c->zero[i] * c->zero[i]);
    }
    double u0 = 1 / (c->zero[0] * c->zero[0]), u1 = 1 / (c->zero[1] * c->zero[1]);
    d.mass = (rhs[0] - rhs[1]) / (u1 - u0);
    d.residual = rhs[0] + d.mass * u0;
    return d;
}

static inline ident_sweep *make_sweep(const study_case *c0, double zeta, double noise, unsigned long long seed)
{
    study_case zc = with_zeros(c0);
    const study_case *c = &zc;
    int n = (int)ceil(log10(c->hi / c->lo) * POINTS_PER_DECADE) + 1;
    ident_sweep *s = ident_sweep_new(n, 1);
    if (!s) return NULL;
    s->unit = IDENT_UNIT_HZ;
    for (int k = 0; k < n; k++) {
        double f = c->lo * pow(c->hi / c->lo, (double)k / (n - 1));
        double complex h = case_response(c, zeta, f);
        s->freq[k] = f;
        s->mag[k] = cabs(h);
        s->phase[k] = carg(h) * (180 / FLEX_PI);
    }
    ident_sim_noise(n, s->mag, s->phase, noise, seed);
    return s;
}

enum { NCASES = sizeof PEAK_CASES / sizeof PEAK_CASES[0] };

#endif
