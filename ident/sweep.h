/* sweep.h: measured swept-sine frequency responses (CSV freq,magnitude[,phase_deg]) and the
 * resonance peaks found in them (interface.md, "flexid peaks"). */
#ifndef IDENT_SWEEP_H
#define IDENT_SWEEP_H

#include <stddef.h>

enum { IDENT_SWEEP_MIN_POINTS = 8, IDENT_SWEEP_MAX_POINTS = 10000000 };

typedef struct {
    int n;
    double *freq;        /* strictly increasing, > 0 (model units after conversion) */
    double *mag;         /* linear magnitude >= 0 */
    double *phase;       /* degrees, or NULL when the file has none */
    char path[256];
} ident_sweep;

/* Read a sweep; frequencies divided by unit (as ident_data_read). NULL with "FILE:LINE: what". */
ident_sweep *ident_sweep_read(const char *path, double unit, char *err, size_t errlen);
void ident_sweep_free(ident_sweep *s);   /* NULL-safe */

typedef struct {
    double freq;         /* refined beyond the grid: a parabola in (ln f, dB) through the top */
    double mag;          /* linear magnitude at the refined top */
    double prominence;   /* dB above the higher of the two saddles to higher ground */
    double zeta;         /* half-power damping estimate (f2 - f1) / (2 f), NAN if not bracketed */
    int index;           /* grid point of the maximum */
} ident_found_peak;

/* Peaks with prominence >= min_prominence_db, ascending in frequency; returns their number
 * (at most max), -1 on allocation failure. Noise makes local maxima of small prominence, which
 * the threshold ignores. */
int ident_find_peaks(const ident_sweep *s, double min_prominence_db, ident_found_peak *out, int max);

#endif
