/* sweep_csv.c: swept-sine response files (docs/file-formats.md): frequency, linear magnitude
 * and optionally phase in degrees, frequency strictly increasing; every field checked. */
#include "fio.h"
#include "csvread.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MIN_POINTS = 8, MAX_POINTS = 10000000 };

static int grow(ident_sweep *s, int *cap, int with_phase)
{
    int nc = *cap ? 2 * *cap : 1024;
    double *f = realloc(s->freq, (size_t)nc * sizeof *f);
    if (f) s->freq = f;
    double *m = realloc(s->mag, (size_t)nc * sizeof *m);
    if (m) s->mag = m;
    double *p = with_phase ? realloc(s->phase, (size_t)nc * sizeof *p) : NULL;
    if (p) s->phase = p;
    if (!f || !m || (with_phase && !p)) return -1;
    *cap = nc;
    return 0;
}

fio_status fio_read_sweep(const char *path, ident_unit unit, ident_sweep **out, char *msg)
{
    char err[FIO_ERRLEN];
    *out = NULL;
    csvr *in = csvr_open(path, err, sizeof err);
    if (!in) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", err); return FIO_EIO; }
    ident_sweep *s = ident_sweep_new(0, 0);
    int got, cap = 0;
    fio_status st = FIO_ESYNTAX;
    const char *p = csvr_path(in);
#define BAD(...) do { if (msg) snprintf(msg, FIO_ERRLEN, __VA_ARGS__); goto done; } while (0)
    if (!s) { st = FIO_ENOMEM; BAD("%s: out of memory", p); }
    s->unit = unit;
    free(s->freq); free(s->mag);
    s->freq = s->mag = NULL;
    if ((got = csvr_next(in)) <= 0) {
        if (got < 0) BAD("%s", csvr_error(in));
        BAD("%s: empty file (expected the header freq,magnitude[,phase_deg])", p);
    }
    int ncols = csvr_nfields(in), cf = csvr_column(in, "freq"), cm = csvr_column(in, "magnitude");
    int cp = csvr_column(in, "phase_deg"), line = csvr_line(in);
    if (csvr_duplicate(in)) BAD("%s:%d: column %.60s given twice", p, line, csvr_duplicate(in));
    if (cf < 0 || cm < 0) BAD("%s:%d: missing column %s", p, line, cf < 0 ? "freq" : "magnitude");
    while ((got = csvr_next(in)) == 1) {
        line = csvr_line(in);
        if (csvr_nfields(in) != ncols) BAD("%s:%d: %d fields, the header has %d", p, line, csvr_nfields(in), ncols);
        if (s->n == cap) {
            if (cap >= MAX_POINTS) { st = FIO_ELIMIT; BAD("%s:%d: more than %d points", p, line, MAX_POINTS); }
            if (grow(s, &cap, cp >= 0)) { st = FIO_ENOMEM; BAD("%s: out of memory", p); }
        }
        double f, m, ph = 0;
        if (fio_parse_double(csvr_field(in, cf), &f) || !(f > 0))
            BAD("%s:%d: freq \"%.40s\" is not a positive finite number", p, line, csvr_field(in, cf));
        if (s->n > 0 && !(f > s->freq[s->n - 1]))
            BAD("%s:%d: freq %g does not increase (the previous row has %g)", p, line, f, s->freq[s->n - 1]);
        if (fio_parse_double(csvr_field(in, cm), &m) || m < 0)
            BAD("%s:%d: magnitude \"%.40s\" is not a finite number >= 0 (linear magnitude)", p, line, csvr_field(in, cm));
        if (cp >= 0 && fio_parse_double(csvr_field(in, cp), &ph))
            BAD("%s:%d: phase_deg \"%.40s\" is not a finite number", p, line, csvr_field(in, cp));
        s->freq[s->n] = f;
        s->mag[s->n] = m;
        if (cp >= 0) s->phase[s->n] = ph;
        s->n++;
    }
    if (got < 0) BAD("%s", csvr_error(in));
    if (s->n < MIN_POINTS) BAD("%s: %d points; a sweep needs at least %d", p, s->n, MIN_POINTS);
#undef BAD
    st = FIO_OK;
done:
    csvr_close(in);
    if (st) ident_sweep_free(s);
    else *out = s;
    return st;
}
