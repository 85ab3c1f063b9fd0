/* peakfind.c: measured swept-sine responses in memory and their resonance peaks (docs/peaks.md).
 * Candidates: local maxima of topographic prominence in dB (robust to noise, unlike every local
 * maximum), found in linear time with a monotonic stack. Where the sweep has a phase each is
 * estimated by a local modal fit (peakfit.c); otherwise by a parabola in (ln f, dB) through the
 * top and half-power points for the damping. Each peak gets a sigma and a quality in [0, 1]. */
#include "peak_impl.h"
#include "rng.h"

#include <gsl/gsl_cdf.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

ident_sweep *ident_sweep_new(int n, int with_phase)
{
    if (n < 0) return NULL;
    ident_sweep *s = calloc(1, sizeof *s);
    size_t m = (size_t)(n > 0 ? n : 1);
    if (!s) return NULL;
    s->n = n;
    s->freq = calloc(m, sizeof *s->freq);
    s->mag = calloc(m, sizeof *s->mag);
    s->phase = with_phase ? calloc(m, sizeof *s->phase) : NULL;
    if (!s->freq || !s->mag || (with_phase && !s->phase)) { ident_sweep_free(s); return NULL; }
    return s;
}

void ident_sweep_free(ident_sweep *s)
{
    if (!s) return;
    free(s->freq);
    free(s->mag);
    free(s->phase);
    free(s);
}

ident_peak_opts ident_peak_opts_default(void)
{
    ident_peak_opts o;
    memset(&o, 0, sizeof o);
    o.min_prominence_db = 6;
    o.band_lo = 0;
    o.band_hi = INFINITY;
    o.min_quality = 0.5;
    o.use_phase = 1;
    o.two_mode = 1;
    return o;
}

/* ---------------------------------------------------------------- tunables (docs/peaks.md) */

enum {
    MIN_TOP_POINTS = 3,     /* points above the half-power level: fewer is an undersampled peak */
    MIN_FIT_POINTS = 20,    /* points of a one-mode fit (40 real residuals for 8 parameters) */
    MIN_FIT2_POINTS = 14,   /* of a two-mode fit (28 for 12) */
    MAX_FIT_POINTS = 400    /* a band of more points is thinned to this many */
};
static const double BAND_HALFWIDTHS = 3;    /* fit band f exp(+-3 zeta0): down to about -10 dB */
static const double NEIGHBOUR_HALFWIDTHS = 10;  /* a candidate this close is fitted jointly */
static const double WEIGHT_FLOOR = 0.01;    /* noise scale at least 1% of the band's largest |H| */
static const double NOISE_FLOOR = 0.005;    /* misfit below 0.5% (relative) is always a good fit */
static const double TWO_MODE_ALPHA = 1e-3;  /* F-test level for a second mode */
/* sigma is never below this (relative): on a noise-free sweep the residual-scaled covariance
 * sees only the local model's own misfit (the tails of the modes outside the band), and the
 * estimate's error, up to 1e-5 in the study, is then several of those sigmas */
static const double SIGMA_FLOOR = 1e-5;
static const double DB_PER_NEPER2 = 4.342944819032518;   /* 10 / ln 10 */
/* the two terms of the magnitude-only sigma, calibrated by tests/peak_study.c */
static const double VERTEX_COEF = 1.25, SELECT_COEF = 0.5;

static double db(double m) { return 20 * log10(m > 1e-300 ? m : 1e-300); }

/* Frequency where the dB curve crosses `level` between points i and j (linear in ln f). */
static double crossing(const ident_sweep *s, int i, int j, double level)
{
    double a = db(s->mag[i]), b = db(s->mag[j]);
    double t = a == b ? 0.5 : (level - a) / (b - a);
    return exp(log(s->freq[i]) + t * (log(s->freq[j]) - log(s->freq[i])));
}

/* The k-th smallest of v[n] (reordered), Hoare's selection with pseudo-random pivots: linear on
 * average whatever the order of the data (a fixed pivot position has inputs that make it
 * quadratic); the value found does not depend on the pivots. */
static double select_kth(double *v, int n, int k)
{
    int lo = 0, hi = n - 1;
    uint64_t state = 1;
    while (lo < hi) {
        double pivot = v[lo + (int)(ident_rng_next(&state) % (uint64_t)(hi - lo + 1))];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot) i++;
            while (v[j] > pivot) j--;
            if (i <= j) { double t = v[i]; v[i] = v[j]; v[j] = t; i++; j--; }
        }
        if (k <= j) hi = j;
        else if (k >= i) lo = i;
        else break;
    }
    return v[k];
}

/* ---------------------------------------------------------------- candidates */

typedef struct {
    int index;          /* grid point of the maximum */
    int left, right;    /* the saddles: lowest points on the way to higher ground or the edge */
    int seg_lo, seg_hi; /* the piece of the sweep it lies in, inclusive */
    double prominence;
} candidate;

/* A piece of the sweep between excluded ranges, inclusive; a candidate as stored (8 bytes a
 * maximum: a sweep of 10M points may have 5M of them). */
typedef struct {
    int lo, hi;
} piece;
typedef struct {
    int index, piece;
} candidate_ref;

/* For every point k of [lo, hi] the lowest point strictly between k and the nearest strictly
 * higher point on one side (or the piece's edge): one pass with a stack of points of
 * decreasing magnitude, each holding the lowest point between it and the next one up the
 * stack, so that every point is pushed and popped once (issue 12: the walk from each maximum
 * made a plateau of equal maxima quadratic). dir = +1 looks left, -1 right. saddle[k] = -1 when
 * there is no point on that side. */
static void saddles(const double *mag, int lo, int hi, int dir, int *saddle, int *stack, int *between)
{
    int top = -1, edge = -1;   /* edge: the lowest point before the stack's bottom */
    int start = dir > 0 ? lo : hi, end = dir > 0 ? hi + dir : lo + dir;
    for (int k = start; k != end; k += dir) {
        int run = -1;
        while (top >= 0 && mag[stack[top]] <= mag[k]) {
            int p = stack[top], b = between[top];
            if (run < 0 || mag[p] < mag[run]) run = p;
            if (b >= 0 && mag[b] < mag[run]) run = b;
            top--;
        }
        int *slot = top >= 0 ? &between[top] : &edge;
        if (run >= 0 && (*slot < 0 || mag[run] < mag[*slot])) *slot = run;
        saddle[k] = *slot;
        stack[++top] = k;
        between[top] = -1;
    }
}

/* ---------------------------------------------------------------- the magnitude-only method */

/* The parabola through the top in (ln f, dB), the half-power damping, and the local numbers the
 * magnitude-only sigma needs. */
static void parabola_peak(const ident_sweep *s, const candidate *c, ident_found_peak *p, double *h_step,
                          double *curvature)
{
    int i = c->index, n0 = c->seg_lo, n1 = c->seg_hi;
    double h = db(s->mag[i]);
    double x0 = log(s->freq[i - 1]), x1 = log(s->freq[i]), x2 = log(s->freq[i + 1]);
    double y0 = db(s->mag[i - 1]), y1 = h, y2 = db(s->mag[i + 1]);
    double d = (x0 - x1) * (x0 - x2) * (x1 - x2);
    double a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
    double b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
    double xf = x1, yf = y1;
    if (a < 0) {
        xf = fmin(fmax(-b / (2 * a), x0), x2);
        yf = y1 + a * (xf - x1) * (xf - x1) + (2 * a * x1 + b) * (xf - x1);
    }
    memset(p, 0, sizeof *p);
    p->freq = exp(xf);
    p->mag = pow(10, yf / 20);
    p->prominence = c->prominence;
    p->index = i;
    p->sigma = p->quality = p->zeta_fit = NAN;
    p->method = IDENT_PEAK_PARABOLA;
    *h_step = (x2 - x0) / 2;
    *curvature = a;
    /* half-power points: 3.01 dB below the top, on both sides, before any higher ground */
    double level = yf - 10 * log10(2.0);
    int lo = i, hi = i;
    while (lo > n0 && db(s->mag[lo]) > level && s->mag[lo - 1] <= s->mag[i]) lo--;
    while (hi < n1 && db(s->mag[hi]) > level && s->mag[hi + 1] <= s->mag[i]) hi++;
    if (db(s->mag[lo]) <= level && db(s->mag[hi]) <= level) {
        double f1 = crossing(s, lo, lo + 1, level), f2 = crossing(s, hi - 1, hi, level);
        p->zeta = (f2 - f1) / (2 * p->freq);
    } else {
        p->zeta = NAN;
    }
}

/* Points above the half-power level around the top (the top included). */
static int top_points(const ident_sweep *s, const candidate *c, double top_db)
{
    double level = top_db - 10 * log10(2.0);
    int i = c->index, lo = i, hi = i;
    while (lo > c->seg_lo && db(s->mag[lo - 1]) > level && s->mag[lo - 1] <= s->mag[i]) lo--;
    while (hi < c->seg_hi && db(s->mag[hi + 1]) > level && s->mag[hi + 1] <= s->mag[i]) hi++;
    return hi - lo + 1;
}

/* Standard uncertainty of the parabola's frequency (relative), from the peak's shape and the
 * sweep's noise (docs/peaks.md). A resonance has curvature a = 10/ln10 / zeta^2 dB per (ln f)^2
 * at its top. On a grid of step h with noise sd (dB) on each point, the vertex of the 3-point
 * parabola moves by v = sd / (sqrt 8 a h), at most h/2 (the vertex stays between the points);
 * and noise lets a neighbour of the true top be the highest point, with probability about
 * erfc((h/r)^2 / 2), r = sqrt(sd / a), which spreads the estimate over the points within sd of
 * the top: sigma^2 = (1.25 v)^2 + erfc((h/r)^2 / 2) (0.5 r)^2. The factors 1.25 and 0.5 are
 * calibrated on simulated sweeps (tests/peak_study.c). */
static double parabola_sigma_rel(double zeta, double h, double sd_db)
{
    if (!(zeta > 0) || !(h > 0) || !(sd_db >= 0)) return NAN;
    double a = DB_PER_NEPER2 / (zeta * zeta);
    double v = fmin(sd_db / (sqrt(8.0) * a * h), h / 2), r = sqrt(sd_db / a);
    double pick = r > 0 ? erfc((h / r) * (h / r) / 2) : 0;
    return sqrt(pow(VERTEX_COEF * v, 2) + pick * pow(SELECT_COEF * r, 2));
}

/* ---------------------------------------------------------------- the estimator's state */

typedef struct {
    const ident_sweep *s;
    const ident_peak_opts *o;
    double sd_db;        /* noise of the magnitude in dB, robust, over the usable points */
    double sd_rel;       /* relative noise of each part of the complex response */
    double zeta_median;  /* of the candidates' half-power dampings */
    pf_ws *ws;
    double *u, *g;
    double complex *y;
    ident_found_peak *out;
    int max, count;
    int rejected;        /* candidates below the minimum quality */
    int conj;            /* fit the conjugate response: the sweep's phase has the other sign */
} estimator;

static double complex response(const ident_sweep *s, int k)
{
    double ph = s->phase[k] * (FLEX_PI / 180);
    return s->mag[k] * (cos(ph) + I * sin(ph));
}

/* Whether the phase rises through the peak's half-power band. A pole lowers it by about 90
 * degrees there for a response exp(+i w t) (the model's convention, whatever the residue's
 * sign); instruments and files that use exp(-i w t) give the conjugate, which the fit then
 * takes. */
static int phase_rises(const ident_sweep *s, const candidate *c, double top_db)
{
    double level = top_db - 10 * log10(2.0), turn = 0;
    int i = c->index, lo = i, hi = i;
    while (lo > c->seg_lo && db(s->mag[lo - 1]) > level && s->mag[lo - 1] <= s->mag[i]) lo--;
    while (hi < c->seg_hi && db(s->mag[hi + 1]) > level && s->mag[hi + 1] <= s->mag[i]) hi++;
    if (lo > c->seg_lo) lo--;
    if (hi < c->seg_hi) hi++;
    for (int k = lo; k < hi; k++) turn += remainder(s->phase[k + 1] - s->phase[k], 360);
    return turn > 0;
}

/* Robust noise of the sweep from second differences, which a smooth response leaves near zero
 * wherever the grid resolves it: for independent noise of sd e on each point the second
 * difference has sd sqrt(6) e; the median of its absolute value is 0.6745 of that. */
static void noise_levels(estimator *e, const piece *segs, int nsegs, double *tmp)
{
    const ident_sweep *s = e->s;
    int m = 0;
    for (int q = 0; q < nsegs; q++)
        for (int k = segs[q].lo + 1; k < segs[q].hi; k++)
            tmp[m++] = fabs(db(s->mag[k - 1]) - 2 * db(s->mag[k]) + db(s->mag[k + 1]));
    e->sd_db = m > 0 ? select_kth(tmp, m, m / 2) / (0.6745 * sqrt(6.0)) : 0;
    e->sd_rel = NAN;
    if (!s->phase) return;
    m = 0;
    for (int q = 0; q < nsegs; q++)
        for (int k = segs[q].lo + 1; k < segs[q].hi; k++) {
            double scale = s->mag[k];
            if (!(scale > 0)) continue;
            double complex d2 = response(s, k - 1) - 2 * response(s, k) + response(s, k + 1);
            tmp[m++] = cabs(d2) / scale;
        }
    /* |d2| of a complex normal with sd sqrt(6) e per part is Rayleigh: median sqrt(2 ln 2) of
     * that */
    e->sd_rel = m > 0 ? select_kth(tmp, m, m / 2) / (sqrt(6.0) * sqrt(2 * log(2.0))) : 0;
}

/* Whether p is a better estimate of a mode than q: higher quality, then one of a two-mode fit
 * (which models the neighbour that a one-mode band was cut short by), then the smaller sigma. */
static int better(const ident_found_peak *p, const ident_found_peak *q)
{
    if (fabs(p->quality - q->quality) > 0.05) return p->quality > q->quality;
    if ((p->method == IDENT_PEAK_MODAL2) != (q->method == IDENT_PEAK_MODAL2)) return p->method == IDENT_PEAK_MODAL2;
    return p->sigma < q->sigma;
}

/* Adds a peak in ascending order. A peak within half its bandwidth of one from another
 * candidate is the same mode seen from two bands: the better estimate stays. Returns 0 when the
 * output is full. */
static int add_peak(estimator *e, const ident_found_peak *p)
{
    int n = e->count, at = n;
    while (at > 0 && e->out[at - 1].freq > p->freq) at--;
    /* a modal fit can reach a neighbour's mode; two parabolas are two candidates' own tops */
    if (!(p->flags & IDENT_PEAK_REJECTED)) {
        for (int k = at - 1; k <= at; k++) {
            if (k < 0 || k >= n) continue;
            ident_found_peak *q = &e->out[k];
            if (q->index == p->index || (q->flags & IDENT_PEAK_REJECTED) ||
                (q->method == IDENT_PEAK_PARABOLA && p->method == IDENT_PEAK_PARABOLA))
                continue;
            double z = fmin(isfinite(p->zeta_fit) ? p->zeta_fit : p->zeta, isfinite(q->zeta_fit) ? q->zeta_fit : q->zeta);
            if (!isfinite(z)) z = 0;
            double tol = fmax(0.5 * z * p->freq, 3 * fmax(isfinite(p->sigma) ? p->sigma : 0, isfinite(q->sigma) ? q->sigma : 0));
            if (fabs(q->freq - p->freq) <= tol) {
                if (better(p, q)) {
                    /* replace, keeping the order */
                    ident_found_peak keep = *p;
                    memmove(&e->out[k], &e->out[k + 1], (size_t)(n - k - 1) * sizeof *e->out);
                    e->count = n - 1;
                    return add_peak(e, &keep);
                }
                return 1;
            }
        }
    }
    if (n >= e->max) return 0;
    memmove(&e->out[at + 1], &e->out[at], (size_t)(n - at) * sizeof *e->out);
    e->out[at] = *p;
    e->count = n + 1;
    return e->count < e->max;
}

/* A finished estimate: flagged when below the minimum quality, then dropped unless the caller
 * keeps rejected ones. Returns 0 when the output is full. */
static int finish(estimator *e, ident_found_peak *p)
{
    if (!(p->quality >= e->o->min_quality)) {
        p->flags |= IDENT_PEAK_REJECTED;
        e->rejected++;
        if (!e->o->keep_rejected) return 1;
    }
    return add_peak(e, p);
}

/* q in [0, 1] of a misfit s against the noise: 1 within twice the noise, falling as 1/s^2. */
static double fit_quality(double misfit, double noise)
{
    double ref = 2 * fmax(noise, NOISE_FLOOR);
    return misfit <= ref ? 1 : (ref / misfit) * (ref / misfit);
}

/* ---------------------------------------------------------------- the modal method */

/* Quality of mode r of a fit (docs/peaks.md): its misfit against the noise; how much of the
 * response at its own frequency the mode makes (at least half of |mode| + |rest|), without
 * being cancelled by the rest (|mode| at most twice the response: two large poles of opposite
 * residues standing in for a smooth curve); and 0 outside the band, on the search's bounds or
 * narrower than the band's sampling. */
static double modal_quality(const estimator *e, const pf_fit *f, int r, const pf_band *b, double misfit)
{
    if (f->at_bound || !(f->w[r] >= b->u[0] && f->w[r] <= b->u[b->n - 1])) return 0;
    /* a pole whose half-power width is below the spacing of the points about it rests on one
     * point: a noise spike that a free second pole of a wide band can always find */
    int k = 1;
    while (k < b->n - 1 && b->u[k] < f->w[r]) k++;
    if (2 * f->z[r] * f->w[r] < b->u[k] - b->u[k - 1]) return 0;
    double complex h = pf_model(f, f->w[r]), m = pf_mode_term(f, r, f->w[r]);
    if (!(cabs(m) > 0) || !isfinite(cabs(h))) return 0;
    double share = cabs(m) / (cabs(m) + cabs(h - m)), uncancelled = 2 * cabs(h) / cabs(m);
    return fit_quality(misfit, e->sd_rel) * fmin(1, 2 * share) * fmin(1, uncancelled);
}

/* A fit band about point `center`: the points of [flo, fhi] inside [lo_lim, hi_lim], widened to
 * `min` points where the limits allow. Returns the number of points, the first into *first. */
static int fit_band(const estimator *e, int center, double flo, double fhi, int lo_lim, int hi_lim, int min, int *first)
{
    const double *f = e->s->freq;
    int lo = center, hi = center;
    while (lo > lo_lim && f[lo - 1] >= flo) lo--;
    while (hi < hi_lim && f[hi + 1] <= fhi) hi++;
    while (hi - lo + 1 < min && (lo > lo_lim || hi < hi_lim)) {
        if (lo > lo_lim) lo--;
        if (hi < hi_lim && hi - lo + 1 < min) hi++;
    }
    *first = lo;
    return hi - lo + 1;
}

/* The band's points [first, first + n), normalized: u = f / fc, y = H / scale, weights
 * 1 / max(|y|, floor); every stride-th point of a band of more than MAX_FIT_POINTS (a peak that
 * wide is resolved by far fewer points, and the fit's cost stays bounded). */
static pf_band load_band(estimator *e, int first, int n, double fc, double scale)
{
    double ymax = 0;
    int stride = (n + MAX_FIT_POINTS - 1) / MAX_FIT_POINTS;
    n = (n + stride - 1) / stride;
    for (int k = 0; k < n; k++) {
        e->u[k] = e->s->freq[first + k * stride] / fc;
        e->y[k] = response(e->s, first + k * stride) / scale;
        if (e->conj) e->y[k] = conj(e->y[k]);
        ymax = fmax(ymax, cabs(e->y[k]));
    }
    for (int k = 0; k < n; k++) e->g[k] = 1 / fmax(cabs(e->y[k]), WEIGHT_FLOOR * ymax);
    return (pf_band){ n, e->u, e->y, e->g };
}

/* F-test: do the extra parameters of the larger model explain significantly more? The error
 * variance is at least NOISE_FLOOR^2 (relative), so that on clean data a second pole does not
 * win by fitting the last digits of the out-of-band modes' tails. */
static int significant(double rss1, int p1, double rss2, int p2, int n)
{
    if (!(rss2 < rss1) || n - p2 < 1) return 0;
    double var = fmax(rss2 / (n - p2), NOISE_FLOOR * NOISE_FLOOR);
    double f = ((rss1 - rss2) / (p2 - p1)) / var;
    return f > gsl_cdf_fdist_Qinv(TWO_MODE_ALPHA, p2 - p1, n - p2);
}

static double misfit_of(const pf_fit *f) { return sqrt(f->rss / (f->nres - f->npar)); }

/* The one- and two-mode fits of a loaded band: one mode from the candidate's own fit; two modes
 * from the neighbour's top (when there is one), the one mode split in two about its bandwidth,
 * a second mode where the one-mode fit misses most, and a previous two-mode fit. 1 when both
 * were found. */
static int fit_pair(estimator *e, const pf_band *band, const pf_fit *f1, double neighbour, double zeta0,
                    const pf_fit *prior, pf_fit *one, pf_fit *two)
{
    pf_fit t;
    memset(one, 0, sizeof *one);
    memset(two, 0, sizeof *two);
    if (pf_fit_modes(e->ws, band, 1, f1->w, f1->z, one)) return 0;
    double zs = fmax(one->z[0], 1e-3);
    double ws2[4][2] = { { one->w[0], neighbour }, { one->w[0] * (1 - zs), one->w[0] * (1 + zs) }, { one->w[0], 1 },
                         { 1, 1 } };
    double zs2[4][2] = { { one->z[0], zeta0 }, { zs / 2, zs / 2 }, { one->z[0], one->z[0] }, { 1, 1 } };
    double worst = -1;
    for (int k = 0; k < band->n; k++) {
        double r = cabs(band->y[k] - pf_model(one, band->u[k])) * band->g[k];
        if (r > worst) { worst = r; ws2[2][1] = band->u[k]; }
    }
    int nst = 3;
    if (prior) {
        for (int r = 0; r < 2; r++) { ws2[3][r] = prior->w[r]; zs2[3][r] = prior->z[r]; }
        nst = 4;
    }
    int have = 0;
    for (int st = isfinite(neighbour) ? 0 : 1; st < nst; st++) {
        memset(&t, 0, sizeof t);
        if (pf_fit_modes(e->ws, band, 2, ws2[st], zs2[st], &t)) continue;
        if (!have || t.rss < two->rss) { *two = t; have = 1; }
    }
    return have;
}

/* The two-mode fit of a candidate: a band twice as wide as the one-mode band, or reaching across
 * a neighbouring candidate within NEIGHBOUR_HALFWIDTHS (to that one's far saddle), so that two
 * modes in two peaks are fitted together as well as two modes in one. Adds both peaks and returns 1 when
 * two modes explain the band significantly better than one and both are resonances of it;
 * 0 when not; -1 when the output is full. When two modes fit significantly better but lie
 * closer than their sigmas can tell apart, *merged is their distance (else 0). */
static int two_mode(estimator *e, const candidate *c, const candidate *prev, const candidate *next, double fc,
                    double zeta0, const pf_fit *f1, const ident_found_peak *base, double *merged)
{
    *merged = 0;
    const ident_sweep *s = e->s;
    double scale = s->mag[c->index], k2 = 2 * BAND_HALFWIDTHS;
    double flo = fc * exp(-k2 * zeta0), fhi = fc * exp(k2 * zeta0), neighbour = NAN;
    double nlo = fc * exp(-NEIGHBOUR_HALFWIDTHS * zeta0), nhi = fc * exp(NEIGHBOUR_HALFWIDTHS * zeta0);
    int lo_lim = c->left >= 0 ? c->left : c->seg_lo, hi_lim = c->right >= 0 ? c->right : c->seg_hi;
    int dn = next ? next->index - c->index : -1, dp = prev ? c->index - prev->index : -1;
    int near_next = next && s->freq[next->index] <= nhi, near_prev = prev && s->freq[prev->index] >= nlo;
    int use_next = near_next && (!near_prev || dn <= dp), use_prev = !use_next && near_prev;
    if (use_next) {
        neighbour = s->freq[next->index] / fc;
        hi_lim = next->right >= 0 ? next->right : next->seg_hi;
        fhi = s->freq[next->index] * exp(BAND_HALFWIDTHS * zeta0);
    } else if (use_prev) {
        neighbour = s->freq[prev->index] / fc;
        lo_lim = prev->left >= 0 ? prev->left : prev->seg_lo;
        flo = s->freq[prev->index] * exp(-BAND_HALFWIDTHS * zeta0);
    }
    pf_fit one, two, prior;
    int first, n, have_prior = 0;
    pf_band band;
    if (!isfinite(neighbour)) {
        /* a mode on the candidate's flank that makes no peak of its own (a weak mode beside a
         * strong one): searched with two modes in a band NEIGHBOUR_HALFWIDTHS wide; when the
         * search finds a resonance beyond the two-mode band (or a pole beyond its own band),
         * the two-mode band is extended over that mode's own */
        double reach = NEIGHBOUR_HALFWIDTHS * zeta0;
        n = fit_band(e, c->index, fc * exp(-reach), fc * exp(reach), lo_lim, hi_lim, MIN_FIT2_POINTS, &first);
        if (n >= MIN_FIT2_POINTS) {
            band = load_band(e, first, n, fc, scale);
            if (fit_pair(e, &band, f1, neighbour, zeta0, NULL, &one, &two) &&
                significant(one.rss, one.npar, two.rss, two.npar, 2 * band.n)) {
                double mis = misfit_of(&two);
                for (int r = 0; r < 2; r++) {
                    double fr = two.w[r] * fc, rlo = fr * exp(-BAND_HALFWIDTHS * zeta0), rhi = fr * exp(BAND_HALFWIDTHS * zeta0);
                    /* a pole beyond the search band (a mode further out than its reach) has no
                     * quality there: the fit over its own band below judges it */
                    int beyond = !(two.w[r] >= band.u[0] && two.w[r] <= band.u[band.n - 1]) && !two.at_bound &&
                                 fr >= s->freq[lo_lim] && fr <= s->freq[hi_lim];
                    if ((rlo < flo || rhi > fhi) && (beyond || modal_quality(e, &two, r, &band, mis) >= e->o->min_quality)) {
                        flo = fmin(flo, rlo);
                        fhi = fmax(fhi, rhi);
                        prior = two;
                        have_prior = 1;
                    }
                }
            }
        }
    }
    n = fit_band(e, c->index, flo, fhi, lo_lim, hi_lim, MIN_FIT2_POINTS, &first);
    if (n < MIN_FIT2_POINTS) return 0;
    band = load_band(e, first, n, fc, scale);
    if (!fit_pair(e, &band, f1, neighbour, zeta0, have_prior ? &prior : NULL, &one, &two)) return 0;
    n = band.n;
    if (!significant(one.rss, one.npar, two.rss, two.npar, 2 * n)) return 0;
    double q[2], mis = misfit_of(&two);
    for (int r = 0; r < 2; r++) q[r] = modal_quality(e, &two, r, &band, mis);
    /* both poles must be resonances of the band (not a second pole standing in for a residual),
     * told apart by the data: further apart than the sum of their sigmas */
    if (!(q[0] >= e->o->min_quality && q[1] >= e->o->min_quality && isfinite(two.var_w[0]) && isfinite(two.var_w[1])))
        return 0;
    if (!(two.w[1] - two.w[0] > sqrt(two.var_w[0]) + sqrt(two.var_w[1]))) {
        *merged = (two.w[1] - two.w[0]) * fc;
        return 0;
    }
    for (int r = 0; r < 2; r++) {
        ident_found_peak p = *base;
        p.method = IDENT_PEAK_MODAL2;
        p.flags |= IDENT_PEAK_TWO_MODE;
        p.freq = two.w[r] * fc;
        p.sigma = fmax(sqrt(two.var_w[r]) * fc, SIGMA_FLOOR * p.freq);
        p.zeta_fit = two.z[r];
        p.mag = cabs(pf_model(&two, two.w[r])) * scale;
        p.quality = q[r];
        if (!add_peak(e, &p)) return -1;
    }
    return 1;
}

/* Estimates one candidate by local modal fits; 0 when the output is full, -1 when its basin
 * holds too few points for a fit (the caller falls back on the magnitude-only method). */
static int modal_candidate(estimator *e, const candidate *c, const candidate *prev, const candidate *next,
                           const ident_found_peak *mag_peak)
{
    const ident_sweep *s = e->s;
    double fc = mag_peak->freq, zeta0 = mag_peak->zeta;
    int lo_lim = c->left >= 0 ? c->left : c->seg_lo, hi_lim = c->right >= 0 ? c->right : c->seg_hi;
    if (!(zeta0 > 0)) {
        /* not bracketed at half power: the distance to the nearer saddle as a width */
        zeta0 = fmin(fabs(log(s->freq[hi_lim] / fc)), fabs(log(fc / s->freq[lo_lim]))) / BAND_HALFWIDTHS;
        if (!(zeta0 > 1e-4)) zeta0 = 1e-4;
    }
    int first, n = fit_band(e, c->index, fc * exp(-BAND_HALFWIDTHS * zeta0), fc * exp(BAND_HALFWIDTHS * zeta0), lo_lim,
                            hi_lim, MIN_FIT_POINTS, &first);
    if (n < MIN_FIT_POINTS) return -1;
    double scale = s->mag[c->index];
    e->conj = phase_rises(s, c, db(mag_peak->mag));
    pf_band band = load_band(e, first, n, fc, scale);
    n = band.n;
    ident_found_peak p = *mag_peak;
    p.method = IDENT_PEAK_MODAL;
    p.sigma = NAN;
    p.quality = 0;
    double w1 = 1, z1 = zeta0;
    pf_fit f1;
    memset(&f1, 0, sizeof f1);
    if (pf_fit_modes(e->ws, &band, 1, &w1, &z1, &f1)) {
        /* no stable underdamped pole explains the band: not a resonance */
        p.flags |= IDENT_PEAK_NO_FIT;
        return finish(e, &p);
    }
    p.freq = f1.w[0] * fc;
    p.sigma = isfinite(f1.var_w[0]) ? fmax(sqrt(f1.var_w[0]) * fc, SIGMA_FLOOR * p.freq) : NAN;
    p.zeta_fit = f1.z[0];
    p.mag = cabs(pf_model(&f1, f1.w[0])) * scale;
    p.quality = isfinite(p.sigma) ? modal_quality(e, &f1, 0, &band, misfit_of(&f1)) : 0;
    /* a pole outside the candidate's own basin belongs to another peak */
    if (!(p.freq >= s->freq[lo_lim] && p.freq <= s->freq[hi_lim])) p.quality = 0;
    if (e->o->two_mode) {
        double merged;
        int two = two_mode(e, c, prev, next, fc, zeta0, &f1, &p, &merged);
        if (two) return two > 0;
        if (merged > 0) {
            /* two modes too close to resolve: the one peak's sigma spans both */
            p.flags |= IDENT_PEAK_MERGED;
            p.sigma = hypot(p.sigma, merged / 2);
        }
    }
    return finish(e, &p);
}

/* ---------------------------------------------------------------- the driver */

static candidate candidate_of(const ident_sweep *s, const candidate_ref *r, const piece *segs, const int *saddle_l,
                              const int *saddle_r)
{
    int i = r->index;
    double prom = db(s->mag[i]) - fmax(db(s->mag[saddle_l[i]]), db(s->mag[saddle_r[i]]));
    return (candidate){ i, saddle_l[i], saddle_r[i], segs[r->piece].lo, segs[r->piece].hi, prom };
}

static int excluded(const ident_peak_opts *o, double f)
{
    if (!(f >= o->band_lo && f <= o->band_hi)) return 1;
    for (int i = 0; i < o->nexclude; i++)
        if (f >= o->exclude[i].lo && f <= o->exclude[i].hi) return 1;
    return 0;
}

ident_status ident_estimate_peaks_counted(const ident_sweep *s, const ident_peak_opts *o, ident_found_peak *out,
                                          int max, int *count, int *rejected)
{
    if (!s || !o || !count || (max > 0 && !out) || max < 0 || s->n < 0 || (s->n > 0 && (!s->freq || !s->mag)))
        return IDENT_EINVAL;
    *count = 0;
    if (rejected) *rejected = 0;
    if (!(o->min_prominence_db > 0) || !isfinite(o->min_prominence_db) || !(o->band_lo <= o->band_hi) ||
        !(o->min_quality >= 0 && o->min_quality <= 1) || o->nexclude < 0 || (o->nexclude > 0 && !o->exclude))
        return IDENT_EVALUE;
    for (int i = 0; i < o->nexclude; i++)
        if (!(o->exclude[i].lo <= o->exclude[i].hi)) return IDENT_EVALUE;
    int n = s->n;
    for (int k = 0; k < n; k++)
        if (!(s->freq[k] > 0) || !isfinite(s->freq[k]) || (k > 0 && !(s->freq[k] > s->freq[k - 1])) ||
            !(s->mag[k] >= 0) || !isfinite(s->mag[k]) || (s->phase && !isfinite(s->phase[k])))
            return IDENT_EVALUE;
    if (n < 3 || max == 0) return IDENT_OK;
    /* the pieces of usable points */
    int nsegs = 0;
    for (int k = 0, lo; k < n;) {
        while (k < n && excluded(o, s->freq[k])) k++;
        for (lo = k; k < n && !excluded(o, s->freq[k]);) k++;
        nsegs += k - 1 - lo >= 2;
    }
    /* work arrays: the saddles of every point; the stack of saddles() and later the numbers
     * whose medians are taken share one block */
    int *saddle_l = malloc(2 * (size_t)n * sizeof *saddle_l);
    size_t shared = (size_t)n * (sizeof(double) > 2 * sizeof(int) ? sizeof(double) : 2 * sizeof(int));
    void *work = malloc(shared);
    double *tmp = work;
    candidate_ref *cand = malloc(((size_t)n / 2 + 1) * sizeof *cand);
    piece *segs = malloc(((size_t)nsegs + 1) * sizeof *segs);
    estimator e = { .s = s, .o = o, .out = out, .max = max };
    ident_status st = IDENT_ENOMEM;
    /* a phase that never changes carries nothing (a file or a reader that filled it with 0) */
    int with_phase = s->phase && o->use_phase;
    if (with_phase) {
        double lo = INFINITY, hi = -INFINITY;
        for (int k = 0; k < n; k++) { lo = fmin(lo, s->phase[k]); hi = fmax(hi, s->phase[k]); }
        with_phase = hi > lo;
    }
    if (with_phase) {
        e.ws = pf_ws_new(MAX_FIT_POINTS);
        e.u = malloc(2 * MAX_FIT_POINTS * sizeof *e.u);
        e.y = malloc(MAX_FIT_POINTS * sizeof *e.y);
        if (!e.ws || !e.u || !e.y) goto done;
        e.g = e.u + MAX_FIT_POINTS;
    }
    if (!saddle_l || !work || !cand || !segs) goto done;
    int *saddle_r = saddle_l + n, *stack = work, *between = stack + n;
    /* in each piece the candidates */
    int ncand = 0;
    nsegs = 0;
    for (int k = 0; k < n;) {
        while (k < n && excluded(o, s->freq[k])) k++;
        int lo = k;
        while (k < n && !excluded(o, s->freq[k])) k++;
        int hi = k - 1;
        if (hi - lo < 2) continue;
        segs[nsegs] = (piece){ lo, hi };
        saddles(s->mag, lo, hi, 1, saddle_l, stack, between);
        saddles(s->mag, lo, hi, -1, saddle_r, stack, between);
        for (int i = lo + 1; i < hi; i++) {
            /* a maximum: higher than the left neighbour, not lower than the right (plateaus once) */
            if (!(s->mag[i] > s->mag[i - 1] && s->mag[i] >= s->mag[i + 1])) continue;
            double prom = db(s->mag[i]) - fmax(db(s->mag[saddle_l[i]]), db(s->mag[saddle_r[i]]));
            if (prom >= o->min_prominence_db) cand[ncand++] = (candidate_ref){ i, nsegs };
        }
        nsegs++;
    }
    noise_levels(&e, segs, nsegs, tmp);
    /* the median half-power damping, against which the magnitude-only method judges a peak */
    int nz = 0;
    for (int q = 0; q < ncand; q++) {
        ident_found_peak p;
        double h, a;
        candidate c = candidate_of(s, &cand[q], segs, saddle_l, saddle_r);
        parabola_peak(s, &c, &p, &h, &a);
        if (p.zeta > 0) tmp[nz++] = p.zeta;
    }
    e.zeta_median = nz > 0 ? select_kth(tmp, nz, nz / 2) : NAN;
    for (int q = 0; q < ncand; q++) {
        candidate cq = candidate_of(s, &cand[q], segs, saddle_l, saddle_r), *c = &cq;
        ident_found_peak p;
        double h, a;
        parabola_peak(s, c, &p, &h, &a);
        int more = -1;
        if (with_phase && top_points(s, c, db(p.mag)) >= MIN_TOP_POINTS) {
            /* the neighbouring candidates of the same piece */
            candidate cp, cn;
            const candidate *prev = NULL, *next = NULL;
            if (q > 0 && cand[q - 1].piece == cand[q].piece) {
                cp = candidate_of(s, &cand[q - 1], segs, saddle_l, saddle_r);
                prev = &cp;
            }
            if (q + 1 < ncand && cand[q + 1].piece == cand[q].piece) {
                cn = candidate_of(s, &cand[q + 1], segs, saddle_l, saddle_r);
                next = &cn;
            }
            more = modal_candidate(&e, c, prev, next, &p);
        }
        if (more < 0) {
            if (with_phase) p.flags |= IDENT_PEAK_UNDERSAMPLED;
            /* the shape from the half-power width, else from the parabola's own curvature */
            double zshape = p.zeta > 0 ? p.zeta : a < 0 ? sqrt(DB_PER_NEPER2 / -a) : NAN;
            double rel = parabola_sigma_rel(zshape, h, e.sd_db);
            p.sigma = isfinite(rel) ? fmax(rel * p.freq, SIGMA_FLOOR * p.freq) : NAN;
            /* a peak far wider than the sweep's typical one is more likely a shoulder between
             * antiresonances than a mode; an undersampled one is as good as its sigma */
            double qd = p.zeta > 0 && e.zeta_median > 0 ? fmin(1, pow(3 * e.zeta_median / p.zeta, 2)) : 0.5;
            p.quality = qd;
            more = finish(&e, &p);
        }
        if (!more) break;
    }
    *count = e.count;
    if (rejected) *rejected = e.rejected;
    st = IDENT_OK;
done:
    free(saddle_l);
    free(work);
    free(cand);
    free(segs);
    pf_ws_free(e.ws);
    free(e.u);
    free(e.y);
    return st;
}

ident_status ident_estimate_peaks(const ident_sweep *s, const ident_peak_opts *o, ident_found_peak *out, int max,
                                  int *count)
{
    return ident_estimate_peaks_counted(s, o, out, max, count, NULL);
}

ident_status ident_find_peaks(const ident_sweep *s, double min_prominence_db, ident_found_peak *out, int max,
                              int *found)
{
    if (!s || !found || (max > 0 && !out) || max < 0) return IDENT_EINVAL;
    if (!(min_prominence_db > 0)) return IDENT_EVALUE;
    ident_peak_opts o = ident_peak_opts_default();
    o.min_prominence_db = min_prominence_db;
    o.use_phase = 0;
    o.min_quality = 0;
    return ident_estimate_peaks(s, &o, out, max, found);
}
