/* peakfind.c: measured swept-sine responses in memory and their resonance peaks: topographic
 * prominence in dB (robust to noise, unlike every local maximum), a local parabola through the
 * top for the frequency between grid points, half-power points for the damping. */
#include "ident_impl.h"

#include <math.h>
#include <stdlib.h>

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

static double db(double m) { return 20 * log10(m > 1e-300 ? m : 1e-300); }

/* Frequency where the dB curve crosses `level` between points i and j (linear in ln f). */
static double crossing(const ident_sweep *s, int i, int j, double level)
{
    double a = db(s->mag[i]), b = db(s->mag[j]);
    double t = a == b ? 0.5 : (level - a) / (b - a);
    return exp(log(s->freq[i]) + t * (log(s->freq[j]) - log(s->freq[i])));
}

ident_status ident_find_peaks(const ident_sweep *s, double min_prominence_db, ident_found_peak *out,
                              int max, int *found)
{
    if (!s || !found || (max > 0 && !out) || max < 0) return IDENT_EINVAL;
    if (!(min_prominence_db > 0)) return IDENT_EVALUE;
    int n = s->n, count = 0;
    for (int i = 1; i < n - 1 && count < max; i++) {
        double h = db(s->mag[i]);
        /* a maximum: higher than the left neighbour, not lower than the right (plateaus once) */
        if (!(s->mag[i] > s->mag[i - 1] && s->mag[i] >= s->mag[i + 1])) continue;
        /* prominence: walk each way to higher ground, keeping the lowest point passed; a walk
         * that reaches the edge ends there (as scipy's). First a cheap test that stops as soon
         * as a side has dropped by the threshold: a side that meets higher ground or the edge
         * before dropping that far makes the prominence too small, so ripples cost little */
        double floor_db = h - min_prominence_db;
        int l = i - 1, r = i + 1;
        while (l >= 0 && s->mag[l] <= s->mag[i] && db(s->mag[l]) > floor_db) l--;
        if (l < 0 || s->mag[l] > s->mag[i]) continue;
        while (r < n && s->mag[r] <= s->mag[i] && db(s->mag[r]) > floor_db) r++;
        if (r >= n || s->mag[r] > s->mag[i]) continue;
        double left_min = h, right_min = h;
        for (l = i - 1; l >= 0 && s->mag[l] <= s->mag[i]; l--) left_min = fmin(left_min, db(s->mag[l]));
        for (r = i + 1; r < n && s->mag[r] <= s->mag[i]; r++) right_min = fmin(right_min, db(s->mag[r]));
        double prom = h - fmax(left_min, right_min);
        if (prom < min_prominence_db) continue;
        /* parabola through the three points in (ln f, dB) */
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
        ident_found_peak *p = &out[count++];
        p->freq = exp(xf);
        p->mag = pow(10, yf / 20);
        p->prominence = prom;
        p->index = i;
        /* half-power points: 3.01 dB below the top, on both sides, before any higher ground */
        double level = yf - 10 * log10(2.0);
        int lo = i, hi = i;
        while (lo > 0 && db(s->mag[lo]) > level && s->mag[lo - 1] <= s->mag[i]) lo--;
        while (hi < n - 1 && db(s->mag[hi]) > level && s->mag[hi + 1] <= s->mag[i]) hi++;
        if (db(s->mag[lo]) <= level && db(s->mag[hi]) <= level) {
            double f1 = crossing(s, lo, lo + 1, level), f2 = crossing(s, hi - 1, hi, level);
            p->zeta = (f2 - f1) / (2 * p->freq);
        } else {
            p->zeta = NAN;
        }
    }
    *found = count;
    return IDENT_OK;
}
