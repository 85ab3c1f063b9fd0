/* sweep_csv.c: swept-sine responses as instruments export them (docs/file-formats.md,
 * "Swept-sine responses"). The delimiter is the one under which the row just above the first
 * row of numbers is a header (sweep_header.c); everything above that row is preamble. Every
 * data field is checked; the sweep is stored ascending, with linear magnitude and the phase in
 * degrees. */
#include "sweep_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    MIN_POINTS = 8,
    MAX_POINTS = 10000000,
    MAX_PREAMBLE = 1000      /* rows before the header that are looked at */
};

static const char DELIMS[] = { ',', ';', '\t' };
enum { NDELIMS = sizeof DELIMS };

fio_sweep_opts fio_sweep_opts_default(void)
{
    return (fio_sweep_opts){ .has_unit = 0, .unit = IDENT_UNIT_NORM, .columns = NULL };
}

fio_status fio_read_sweep(const char *path, ident_unit unit, ident_sweep **out, char *msg)
{
    fio_sweep_opts o = fio_sweep_opts_default();
    o.has_unit = 1;
    o.unit = unit;
    return fio_read_sweep_opts(path, &o, out, msg);
}

static int blank_row(const csvr *in)
{
    for (int i = 0; i < csvr_nfields(in); i++)
        for (const char *c = csvr_field(in, i); *c; c++)
            if (*c != ' ' && *c != '\r' && *c != '\t') return 0;
    return 1;
}

/* A row of numbers: its first non-empty field and at least one more are numbers. A preamble
 * line such as "Points,401" or a lone count is not. */
static int data_row(const csvr *in, int decimal_comma)
{
    int numbers = 0, first = 1;
    for (int i = 0; i < csvr_nfields(in); i++) {
        const char *f = csvr_field(in, i);
        double v;
        if (!*f) continue;
        int num = sweep_number(f, decimal_comma, &v) == FIO_OK;
        if (first && !num) return 0;
        first = 0;
        numbers += num;
    }
    return numbers >= 2;
}

/* What one delimiter makes of the top of the file. */
typedef struct {
    sweep_verdict verdict;   /* of the row above the first data row */
    int header_line;         /* that row's line, 0 if none */
    int header_fields;
    int data_line;           /* the first data row's line, 0 if none */
    int csv_failed;          /* the rows could not be split with this delimiter */
    sweep_layout lay;
    char why[FIO_ERRLEN];    /* the header's verdict, or the reader's error */
} scan;

/* Read from the top to the first data row (left as the current row of in). */
static void scan_top(csvr *in, char delim, const sweep_overrides *ov, const fio_sweep_opts *opts, scan *sc)
{
    memset(sc, 0, sizeof *sc);
    sc->verdict = SW_NOT_HEADER;
    if (csvr_rewind(in) != 0) {
        sc->csv_failed = 1;
        snprintf(sc->why, sizeof sc->why, "%s: cannot read it twice", csvr_path(in));
        return;
    }
    csvr_set_delim(in, delim);
    csvr_set_strict(in, 0);   /* free text above the header may hold an inch mark */
    int got, rows = 0;
    while ((got = csvr_next(in)) == 1) {
        if (blank_row(in)) continue;
        if (data_row(in, delim != ',')) { sc->data_line = csvr_line(in); return; }
        if (++rows > MAX_PREAMBLE) return;
        sc->verdict = sweep_header(in, ov, opts, &sc->lay, sc->why);
        sc->header_line = csvr_line(in);
        sc->header_fields = csvr_nfields(in);
    }
    if (got < 0) {
        sc->csv_failed = 1;
        snprintf(sc->why, sizeof sc->why, "%s", csvr_error(in));
    }
}

/* The delimiter to read with: one under which a header stands above the data (the one with
 * the most columns, should two qualify); otherwise the most telling failure. */
static int choose_delim(const scan *sc)
{
    int best = -1;
    for (int d = 0; d < NDELIMS; d++)
        if (!sc[d].csv_failed && sc[d].verdict != SW_NOT_HEADER && (best < 0 || sc[d].header_fields > sc[best].header_fields))
            best = d;
    if (best >= 0) return best;
    for (int d = 0; d < NDELIMS; d++)   /* data found, but no header above it */
        if (!sc[d].csv_failed && sc[d].data_line && (best < 0 || sc[d].header_fields > sc[best].header_fields)) best = d;
    if (best >= 0) return best;
    for (int d = 0; d < NDELIMS; d++)
        if (!sc[d].csv_failed && sc[d].header_line && (best < 0 || sc[d].header_fields > sc[best].header_fields)) best = d;
    return best >= 0 ? best : 0;
}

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

static void reverse(double *x, int n)
{
    if (!x) return;
    for (int i = 0, j = n - 1; i < j; i++, j--) {
        double t = x[i];
        x[i] = x[j];
        x[j] = t;
    }
}

fio_status fio_read_sweep_opts(const char *path, const fio_sweep_opts *opts, ident_sweep **out, char *msg)
{
    char err[FIO_ERRLEN];
    sweep_overrides ov;
    *out = NULL;
    const char *shown = strcmp(path, "-") == 0 ? "<stdin>" : path;
    if (!opts) return fio_at(msg, FIO_EINVAL, shown, 0, "no options given");
    if (sweep_overrides_parse(opts->columns, &ov, err)) return fio_at(msg, FIO_ESYNTAX, shown, 0, "columns %s", err);
    /* standard input is kept: each delimiter is tried from the top */
    csvr *in = csvr_open_kept(path, err, sizeof err);
    if (!in) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", err); return FIO_EIO; }
    scan *sc = malloc(NDELIMS * sizeof *sc);   /* 8 kB of message each: off the stack */
    ident_sweep *s = ident_sweep_new(0, 0);
    int cap = 0, prev_line = 0, dir = 0;
    fio_status st = FIO_ESYNTAX;
    const char *p = csvr_path(in);
#define BAD(line, ...) do { fio_at(msg, st, p, line, __VA_ARGS__); goto done; } while (0)
    if (!s || !sc) { st = FIO_ENOMEM; BAD(0, "out of memory"); }
    free(s->freq);
    free(s->mag);
    s->freq = s->mag = NULL;

    for (int d = 0; d < NDELIMS; d++) scan_top(in, DELIMS[d], &ov, opts, &sc[d]);
    int d = choose_delim(sc);
    const scan *top = &sc[d];
    if (top->csv_failed) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", top->why); goto done; }
    if (top->verdict == SW_REFUSED) BAD(top->header_line, "%s", top->why);
    if (top->verdict == SW_NOT_HEADER) {
        if (!top->header_line && !top->data_line) BAD(0, "empty file (expected a header row naming the columns, then rows of numbers)");
        if (!top->header_line) BAD(top->data_line, "rows of numbers without a header row above them naming the columns "
                                                   "(e.g. \"freq (Hz),magnitude (dB),phase (deg)\")");
        BAD(top->header_line, "%s", top->why);
    }
    const sweep_layout lay = top->lay, *L = &lay;
    int header_line = top->header_line, dc = DELIMS[d] != ',', with_phase = L->col[SW_PHASE] >= 0 || L->col[SW_RE] >= 0;
    s->unit = L->unit;
    s->from_complex = L->col[SW_RE] >= 0;
    /* back to the first data row, with the delimiter found */
    scan_top(in, DELIMS[d], &ov, opts, &sc[d]);
    int got = sc[d].data_line ? 1 : 0;
    for (; got == 1; got = csvr_next(in)) {
        int line = csvr_line(in), nf = csvr_nfields(in);
        if (blank_row(in)) continue;
        for (int i = L->ncols; i < nf; i++)   /* a trailing delimiter is fine, more data is not */
            if (*csvr_field(in, i)) BAD(line, "%d fields, the header (line %d) has %d", nf, header_line, L->ncols);
        if (nf < L->ncols) BAD(line, "%d fields, the header (line %d) has %d", nf, header_line, L->ncols);
        if (s->n == cap) {
            if (cap >= MAX_POINTS) { st = FIO_ELIMIT; BAD(line, "more than %d points", MAX_POINTS); }
            if (grow(s, &cap, with_phase)) { st = FIO_ENOMEM; BAD(0, "out of memory"); }
        }
        const char *ff = csvr_field(in, L->col[SW_FREQ]);
        double f, m = 0, ph = 0;
        if (sweep_number(ff, dc, &f) || !(f > 0) || !isfinite(f *= L->fscale))
            BAD(line, "frequency \"%.40s\" is not a positive finite number", ff);
        if (s->n > 0) {
            double last = s->freq[s->n - 1];
            if (f == last) BAD(line, "frequency %.10g repeats the previous row (line %d)", f / L->fscale, prev_line);
            if (s->n == 1) dir = f > last ? 1 : -1;
            else if ((f > last ? 1 : -1) != dir)
                BAD(line, "frequency %.10g does not %s (the previous row, line %d, has %.10g): a sweep runs one way",
                    f / L->fscale, dir > 0 ? "increase" : "decrease", prev_line, last / L->fscale);
        }
        if (L->col[SW_MAG] >= 0) {
            const char *mf = csvr_field(in, L->col[SW_MAG]);
            if (sweep_number(mf, dc, &m)) BAD(line, "magnitude \"%.40s\" is not a finite number", mf);
            if (L->mag_db) m = pow(10, m / 20);
            else if (m < 0)
                BAD(line, "magnitude %.10g is negative, and a linear magnitude cannot be; if the column is in dB, say so in "
                          "its name (\"magnitude (dB)\", \"mag_db\") or with --columns db=NAME", m);
            if (!isfinite(m)) BAD(line, "magnitude \"%.40s\" dB is beyond the range of numbers", mf);
            if (L->col[SW_PHASE] >= 0) {
                const char *pf = csvr_field(in, L->col[SW_PHASE]);
                if (sweep_number(pf, dc, &ph)) BAD(line, "phase \"%.40s\" is not a finite number", pf);
                if (L->phase_rad) ph /= FLEX_DEG;
            }
        } else {
            const char *rf = csvr_field(in, L->col[SW_RE]), *imf = csvr_field(in, L->col[SW_IM]);
            double re, im;
            if (sweep_number(rf, dc, &re)) BAD(line, "real part \"%.40s\" is not a finite number", rf);
            if (sweep_number(imf, dc, &im)) BAD(line, "imaginary part \"%.40s\" is not a finite number", imf);
            m = hypot(re, im);
            ph = atan2(im, re) / FLEX_DEG;
            if (!isfinite(m)) BAD(line, "magnitude of %g%+gi is beyond the range of numbers", re, im);
        }
        s->freq[s->n] = f;
        s->mag[s->n] = m;
        if (with_phase) s->phase[s->n] = ph;
        s->n++;
        prev_line = line;
    }
    if (got < 0) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); goto done; }
    if (s->n < MIN_POINTS) BAD(0, "%d points; a sweep needs at least %d", s->n, MIN_POINTS);
#undef BAD
    if (dir < 0) {   /* stored ascending */
        reverse(s->freq, s->n);
        reverse(s->mag, s->n);
        reverse(s->phase, s->n);
    }
    st = FIO_OK;
done:
    free(sc);
    csvr_close(in);
    if (st) ident_sweep_free(s);
    else *out = s;
    return st;
}
