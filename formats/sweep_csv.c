/* sweep_csv.c: swept-sine response files (docs/file-formats.md): frequency, linear magnitude
 * and optionally phase in degrees, frequency strictly increasing; every field checked. */
#include "formats_impl.h"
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
#define BAD(line, ...) do { fio_at(msg, st, p, line, __VA_ARGS__); goto done; } while (0)
    if (!s) { st = FIO_ENOMEM; BAD(0, "out of memory"); }
    s->unit = unit;
    free(s->freq); free(s->mag);
    s->freq = s->mag = NULL;
    if ((got = csvr_next(in)) <= 0) {
        if (got < 0) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); goto done; }
        BAD(0, "empty file (expected the header freq,magnitude[,phase_deg])");
    }
    int ncols = csvr_nfields(in), cf = csvr_column(in, "freq"), cm = csvr_column(in, "magnitude");
    int cp = csvr_column(in, "phase_deg"), line = csvr_line(in);
    if (csvr_duplicate(in)) BAD(line, "column %.60s given twice", csvr_duplicate(in));
    if (cf < 0 || cm < 0) BAD(line, "missing column %s", cf < 0 ? "freq" : "magnitude");
    while ((got = csvr_next(in)) == 1) {
        line = csvr_line(in);
        if (csvr_nfields(in) != ncols) BAD(line, "%d fields, the header has %d", csvr_nfields(in), ncols);
        if (s->n == cap) {
            if (cap >= MAX_POINTS) { st = FIO_ELIMIT; BAD(line, "more than %d points", MAX_POINTS); }
            if (grow(s, &cap, cp >= 0)) { st = FIO_ENOMEM; BAD(0, "out of memory"); }
        }
        double f, m, ph = 0;
        if (fio_parse_double(csvr_field(in, cf), &f) || !(f > 0))
            BAD(line, "freq \"%.40s\" is not a positive finite number", csvr_field(in, cf));
        if (s->n > 0 && !(f > s->freq[s->n - 1]))
            BAD(line, "freq %g does not increase (the previous row has %g)", f, s->freq[s->n - 1]);
        if (fio_parse_double(csvr_field(in, cm), &m) || m < 0)
            BAD(line, "magnitude \"%.40s\" is not a finite number >= 0 (linear magnitude)", csvr_field(in, cm));
        if (cp >= 0 && fio_parse_double(csvr_field(in, cp), &ph))
            BAD(line, "phase_deg \"%.40s\" is not a finite number", csvr_field(in, cp));
        s->freq[s->n] = f;
        s->mag[s->n] = m;
        if (cp >= 0) s->phase[s->n] = ph;
        s->n++;
    }
    if (got < 0) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); goto done; }
    if (s->n < MIN_POINTS) BAD(0, "%d points; a sweep needs at least %d", s->n, MIN_POINTS);
#undef BAD
    st = FIO_OK;
done:
    csvr_close(in);
    if (st) ident_sweep_free(s);
    else *out = s;
    return st;
}
