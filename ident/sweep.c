/* sweep.c: reading swept-sine responses and finding their resonance peaks: topographic
 * prominence in dB (robust to noise, unlike every local maximum), a local parabola through
 * the top for the frequency between grid points, half-power points for the damping. */
#include "sweep.h"
#include "cli.h"
#include "csvread.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void ident_sweep_free(ident_sweep *s)
{
    if (!s) return;
    free(s->freq);
    free(s->mag);
    free(s->phase);
    free(s);
}

ident_sweep *ident_sweep_read(const char *path, double unit, char *err, size_t errlen)
{
    csvr *in = csvr_open(path, err, errlen);
    if (!in) return NULL;
    ident_sweep *s = calloc(1, sizeof *s);
    int ok = 0, got, cap = 0;
    if (!s) { snprintf(err, errlen, "%s: out of memory", path); goto done; }
    snprintf(s->path, sizeof s->path, "%s", csvr_path(in));
    if ((got = csvr_next(in)) <= 0) {
        if (got < 0) snprintf(err, errlen, "%s", csvr_error(in));
        else snprintf(err, errlen, "%s: empty file (expected the header freq,magnitude[,phase_deg])", s->path);
        goto done;
    }
    int ncols = csvr_nfields(in), cf = csvr_column(in, "freq"), cm = csvr_column(in, "magnitude");
    int cp = csvr_column(in, "phase_deg"), line = csvr_line(in);
    if (cf < 0 || cm < 0) {
        snprintf(err, errlen, "%s:%d: missing column %s", s->path, line, cf < 0 ? "freq" : "magnitude");
        goto done;
    }
    while ((got = csvr_next(in)) == 1) {
        line = csvr_line(in);
        if (csvr_nfields(in) != ncols) {
            snprintf(err, errlen, "%s:%d: %d fields, the header has %d", s->path, line, csvr_nfields(in), ncols);
            goto done;
        }
        if (s->n == cap) {
            if (cap >= IDENT_SWEEP_MAX_POINTS) { snprintf(err, errlen, "%s:%d: more than %d points", s->path, line, IDENT_SWEEP_MAX_POINTS); goto done; }
            cap = cap ? 2 * cap : 1024;
            double *f = realloc(s->freq, (size_t)cap * sizeof *f);
            if (f) s->freq = f;
            double *m = realloc(s->mag, (size_t)cap * sizeof *m);
            if (m) s->mag = m;
            double *p = cp >= 0 ? realloc(s->phase, (size_t)cap * sizeof *p) : NULL;
            if (p) s->phase = p;
            if (!f || !m || (cp >= 0 && !p)) { snprintf(err, errlen, "%s: out of memory", s->path); goto done; }
        }
        double f, m, p = 0;
        if (cli_parse_double(csvr_field(in, cf), &f) || !(f > 0)) {
            snprintf(err, errlen, "%s:%d: freq \"%.40s\" is not a positive finite number", s->path, line, csvr_field(in, cf));
            goto done;
        }
        f /= unit;
        if (s->n > 0 && !(f > s->freq[s->n - 1])) {
            snprintf(err, errlen, "%s:%d: freq %g does not increase (the previous row has %g)", s->path, line,
                     f * unit, s->freq[s->n - 1] * unit);
            goto done;
        }
        if (cli_parse_double(csvr_field(in, cm), &m) || m < 0) {
            snprintf(err, errlen, "%s:%d: magnitude \"%.40s\" is not a finite number >= 0 (linear magnitude)",
                     s->path, line, csvr_field(in, cm));
            goto done;
        }
        if (cp >= 0 && cli_parse_double(csvr_field(in, cp), &p)) {
            snprintf(err, errlen, "%s:%d: phase_deg \"%.40s\" is not a finite number", s->path, line, csvr_field(in, cp));
            goto done;
        }
        s->freq[s->n] = f;
        s->mag[s->n] = m;
        if (cp >= 0) s->phase[s->n] = p;
        s->n++;
    }
    if (got < 0) { snprintf(err, errlen, "%s", csvr_error(in)); goto done; }
    if (s->n < IDENT_SWEEP_MIN_POINTS) {
        snprintf(err, errlen, "%s: %d points; a sweep needs at least %d", s->path, s->n, IDENT_SWEEP_MIN_POINTS);
        goto done;
    }
    ok = 1;
done:
    csvr_close(in);
    if (!ok) { ident_sweep_free(s); return NULL; }
    return s;
}

static double db(double m) { return 20 * log10(m > 1e-300 ? m : 1e-300); }

/* Frequency where the dB curve crosses `level` between points i and j (linear in ln f). */
static double crossing(const ident_sweep *s, int i, int j, double level)
{
    double a = db(s->mag[i]), b = db(s->mag[j]);
    double t = a == b ? 0.5 : (level - a) / (b - a);
    return exp(log(s->freq[i]) + t * (log(s->freq[j]) - log(s->freq[i])));
}

int ident_find_peaks(const ident_sweep *s, double min_prominence_db, ident_found_peak *out, int max)
{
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
    return count;
}
