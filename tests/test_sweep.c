/* test_sweep.c: the sweep reader (formats/sweep_csv.c, sweep_header.c) on the sample exports of
 * tests/data/sweeps (one response written in nine styles by make_sweeps.py): each reads to the
 * closed-form response the files were made from, and to the plain reference file; then every
 * ambiguous or bad file is refused with the expected message (file, line, the columns found). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "fio.h"

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define DIR "tests/data/sweeps/"
#define PI 3.14159265358979323846

enum { NPOINTS = 150 };

/* The response of make_sweeps.py: two modes, f in Hz. */
static double complex response(double f)
{
    static const double mode[2][3] = { { 12.0, 1.0, 0.02 }, { 47.0, 0.6, 0.015 } };
    double w = 2 * PI * f;
    double complex h = 0;
    for (int k = 0; k < 2; k++) {
        double wk = 2 * PI * mode[k][0];
        h += mode[k][1] * wk * wk / (wk * wk - w * w + 2 * I * mode[k][2] * wk * w);
    }
    return h;
}

/* The difference of two angles in degrees, wrapped into [-180, 180). */
static double angle_diff(double a, double b)
{
    double d = fmod(a - b + 540.0, 360.0) - 180.0;
    return d;
}

typedef struct {
    const char *file;
    int has_unit;            /* fallback unit given */
    ident_unit fallback;
    const char *columns;
    ident_unit unit;         /* the unit the sweep must come out in */
    int from_complex;
    double mag_rel, phase_deg;   /* tolerances: what the file's printed digits allow */
} style;

static const style STYLES[] = {
    { "reference.csv", 1, IDENT_UNIT_HZ, NULL, IDENT_UNIT_HZ, 0, 1e-10, 1e-6 },
    { "vna.csv", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_HZ, 0, 1e-8, 1e-5 },
    { "european.csv", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_HZ, 0, 1e-8, 1e-5 },
    { "complex.tsv", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_HZ, 1, 1e-10, 1e-6 },
    { "descending.csv", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_RADS, 0, 1e-10, 1e-6 },
    { "underscore.csv", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_HZ, 0, 1e-8, 1e-5 },
    /* the header gives no unit: the caller's, whatever it is */
    { "bode.csv", 1, IDENT_UNIT_HZ, NULL, IDENT_UNIT_HZ, 0, 2e-7, 1e-3 },
    { "logger.txt", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_HZ, 0, 1e-10, 1e-6 },
    { "trailing.csv", 0, IDENT_UNIT_NORM, NULL, IDENT_UNIT_HZ, 1, 1e-10, 1e-6 },
    /* a unit in the header wins over the fallback */
    { "vna.csv", 1, IDENT_UNIT_RADS, NULL, IDENT_UNIT_HZ, 0, 1e-8, 1e-5 },
    /* an override that agrees with the guess changes nothing */
    { "vna.csv", 0, IDENT_UNIT_NORM, "freq=Frequency,db=magnitude (dB),phase=Phase", IDENT_UNIT_HZ, 0, 1e-8, 1e-5 },
    { "complex.tsv", 0, IDENT_UNIT_NORM, "re=Re(H),im=im(h),freq=F", IDENT_UNIT_HZ, 1, 1e-10, 1e-6 },
};

static ident_sweep *read_with(const char *path, int has_unit, ident_unit unit, const char *columns, char *msg)
{
    fio_sweep_opts o = fio_sweep_opts_default();
    o.has_unit = has_unit;
    o.unit = unit;
    o.columns = columns;
    ident_sweep *s = NULL;
    fio_status st = fio_read_sweep_opts(path, &o, &s, msg);
    if (st != FIO_OK) return NULL;
    return s;
}

/* Every point of s against the closed form and against the reference ref (both in Hz). */
static void check_values(const ident_sweep *s, const ident_sweep *ref, const style *st)
{
    double to_hz = s->unit == IDENT_UNIT_RADS ? 1 / (2 * PI) : 1;
    EXPECT(s->n == NPOINTS, "%d points, want %d", s->n, NPOINTS);
    EXPECT(s->unit == st->unit, "unit %s, want %s", ident_unit_name(s->unit), ident_unit_name(st->unit));
    EXPECT(s->from_complex == st->from_complex, "from_complex %d, want %d", s->from_complex, st->from_complex);
    EXPECT(s->phase != NULL, "no phase");
    if (s->n != NPOINTS || !s->phase) return;
    int shown = 0;
    for (int i = 0; i < s->n && shown < 5; i++) {
        double f = s->freq[i] * to_hz, want_f = 2 * pow(1.025, i);
        double complex h = response(want_f);
        double dphase = angle_diff(s->phase[i], carg(h) * 180 / PI);
        int ok = fabs(f - want_f) <= 1e-9 * want_f && fabs(s->mag[i] - cabs(h)) <= st->mag_rel * cabs(h)
                 && fabs(dphase) <= st->phase_deg && fabs(s->freq[i] - ref->freq[i] / to_hz) <= 1e-9 * s->freq[i]
                 && fabs(s->mag[i] - ref->mag[i]) <= st->mag_rel * ref->mag[i]
                 && fabs(angle_diff(s->phase[i], ref->phase[i])) <= st->phase_deg;
        if (i > 0) ok &= s->freq[i] > s->freq[i - 1];
        EXPECT(ok, "point %d: freq %.12g (Hz %.12g, want %.12g), mag %.12g (want %.12g, reference %.12g), phase %.10g "
                   "(want %.10g, reference %.10g)",
               i, s->freq[i], f, want_f, s->mag[i], cabs(h), ref->mag[i], s->phase[i], carg(h) * 180 / PI, ref->phase[i]);
        shown += !ok;
    }
}

static void test_styles(void **state)
{
    (void)state;
    char msg[FIO_ERRLEN];
    ident_sweep *ref = read_with(DIR "reference.csv", 1, IDENT_UNIT_HZ, NULL, msg);
    if (!ref) fail_msg("reference: %s", msg);
    for (size_t k = 0; k < sizeof STYLES / sizeof STYLES[0]; k++) {
        const style *st = &STYLES[k];
        char path[256];
        snprintf(path, sizeof path, DIR "%s", st->file);
        set_ctx("%s%s%s", st->file, st->columns ? " --columns " : "", st->columns ? st->columns : "");
        ident_sweep *s = read_with(path, st->has_unit, st->fallback, st->columns, msg);
        EXPECT(s != NULL, "refused: %s", msg);
        if (s) check_values(s, ref, st);
        ident_sweep_free(s);
    }
    ident_sweep_free(ref);
    end_test();
}

/* Standard input is read twice (once per delimiter tried): it is kept, and named <stdin>. */
static void test_stdin(void **state)
{
    (void)state;
    char msg[FIO_ERRLEN];
    ident_sweep *ref = read_with(DIR "reference.csv", 1, IDENT_UNIT_HZ, NULL, msg);
    if (!ref) fail_msg("reference: %s", msg);
    int saved = dup(0);
    if (!freopen(DIR "european.csv", "r", stdin)) fail_msg("cannot open european.csv as stdin");
    set_ctx("european.csv on stdin");
    ident_sweep *s = read_with("-", 0, IDENT_UNIT_NORM, NULL, msg);
    EXPECT(s != NULL, "refused: %s", msg);
    if (s) check_values(s, ref, &STYLES[2]);
    ident_sweep_free(s);
    if (!freopen("tests/data/sweeps/make_sweeps.py", "r", stdin)) fail_msg("cannot open a stdin");
    s = read_with("-", 1, IDENT_UNIT_HZ, NULL, msg);
    EXPECT(s == NULL && strncmp(msg, "<stdin>", 7) == 0, "a script on stdin: not refused naming <stdin>: %s", msg);
    ident_sweep_free(s);
    dup2(saved, 0);
    close(saved);
    clearerr(stdin);
    ident_sweep_free(ref);
    end_test();
}

/* The original format reads exactly as before: the caller's unit, linear magnitude, no phase. */
static void test_original_format(void **state)
{
    (void)state;
    char dir[] = "/tmp/flexid-sweep-XXXXXX", path[64], msg[FIO_ERRLEN];
    if (!mkdtemp(dir)) fail_msg("mkdtemp");
    snprintf(path, sizeof path, "%s/old.csv", dir);
    FILE *fp = fopen(path, "w");
    fprintf(fp, "# a comment\nfreq,magnitude\n");
    for (int i = 0; i < 10; i++) fprintf(fp, "%d.5,%d\n", i + 1, 3 * i);
    fclose(fp);
    ident_sweep *s = NULL;
    fio_status st = fio_read_sweep(path, IDENT_UNIT_NORM, &s, msg);
    EXPECT(st == FIO_OK, "refused: %s", msg);
    if (s) {
        EXPECT(s->n == 10 && s->unit == IDENT_UNIT_NORM && s->phase == NULL && !s->from_complex,
               "n %d unit %s phase %p", s->n, ident_unit_name(s->unit), (void *)s->phase);
        for (int i = 0; i < s->n; i++)
            EXPECT(s->freq[i] == i + 1.5 && s->mag[i] == 3 * i, "point %d: %g %g", i, s->freq[i], s->mag[i]);
    }
    ident_sweep_free(s);
    /* the defaults have no fallback unit: the same file is refused, saying so */
    fio_sweep_opts o = fio_sweep_opts_default();
    s = NULL;
    st = fio_read_sweep_opts(path, &o, &s, msg);
    EXPECT(st == FIO_ESYNTAX && s == NULL && strstr(msg, ":2: column \"freq\" gives no frequency unit")
               && strstr(msg, "columns found: \"freq\" (frequency, no unit), \"magnitude\" (magnitude, linear)"),
           "no fallback: %d %s", st, msg);
    remove(path);
    rmdir(dir);
    end_test();
}

/* ---------------------------------------------------------------- overrides */

typedef struct {
    const char *header;      /* then 10 rows from row(i) */
    const char *row;         /* printf format of one row, with %d the point number 1..10 */
    const char *columns;
    ident_unit unit;
    double f1, m1, p1;       /* the first point as it must be read (NAN: no phase) */
} override_case;

static const override_case OVERRIDES[] = {
    /* two frequency columns: one chosen, with its unit */
    { "Freq (Hz),Freq (rad/s),Mag", "%d,%d0,2", "freq=Freq (rad/s)", IDENT_UNIT_RADS, 10, 2, NAN },
    /* an unknown magnitude unit, said to be dB, or linear */
    { "Frequency (Hz),Level (U)", "%d,20", "db=Level", IDENT_UNIT_HZ, 1, 10, NAN },
    { "Frequency (Hz),Level (U)", "%d,20", "mag=Level (U)", IDENT_UNIT_HZ, 1, 20, NAN },
    /* a phase without a unit, said to be a phase: degrees */
    { "f_hz,mag,phase", "%d,1,45", "phase=phase", IDENT_UNIT_HZ, 1, 1, 45 },
    /* a phase with its unit in the header keeps it */
    { "f_hz,mag,p (rad)", "%d,1,1", "phase=p", IDENT_UNIT_HZ, 1, 1, 180 / PI },
    /* both a magnitude and Re/Im: the choice is made, the other columns ignored */
    { "f_hz,mag_db,re,im", "%d,0,3,4", "re=re,im=im", IDENT_UNIT_HZ, 1, 5, 53.13010235415598 },
    { "f_hz,mag_db,re,im", "%d,0,3,4", "db=mag", IDENT_UNIT_HZ, 1, 1, NAN },
    /* names no guess would find */
    { "Time,Level,Angle", "%d,2,-90", "freq=time,mag=level,phase=angle", IDENT_UNIT_NORM, 1, 2, -90 },
};

static const char *write_case(const char *dir, const char *name, const char *header, const char *row, int n)
{
    static char path[128];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *fp = fopen(path, "w");
    if (!fp) fail_msg("cannot write %s", path);
    fprintf(fp, "%s\n", header);
    for (int i = 1; i <= n; i++) {
        fprintf(fp, row, i, i, i);
        fputc('\n', fp);
    }
    fclose(fp);
    return path;
}

static void test_overrides(void **state)
{
    (void)state;
    char dir[] = "/tmp/flexid-sweep-XXXXXX", msg[FIO_ERRLEN];
    if (!mkdtemp(dir)) fail_msg("mkdtemp");
    for (size_t k = 0; k < sizeof OVERRIDES / sizeof OVERRIDES[0]; k++) {
        const override_case *c = &OVERRIDES[k];
        set_ctx("%s --columns %s", c->header, c->columns);
        const char *path = write_case(dir, "o.csv", c->header, c->row, 10);
        ident_sweep *s = read_with(path, 1, IDENT_UNIT_NORM, c->columns, msg);
        EXPECT(s != NULL, "refused: %s", msg);
        if (!s) continue;
        EXPECT(s->n == 10 && s->unit == c->unit, "n %d unit %s, want %s", s->n, ident_unit_name(s->unit), ident_unit_name(c->unit));
        EXPECT(fabs(s->freq[0] - c->f1) < 1e-12 && fabs(s->mag[0] - c->m1) < 1e-12 * c->m1,
               "first point %.15g %.15g, want %.15g %.15g", s->freq[0], s->mag[0], c->f1, c->m1);
        if (isnan(c->p1)) EXPECT(s->phase == NULL, "a phase where none was asked for");
        else EXPECT(s->phase && fabs(s->phase[0] - c->p1) < 1e-9, "phase %.15g, want %.15g", s->phase ? s->phase[0] : NAN, c->p1);
        ident_sweep_free(s);
        remove(path);
    }
    rmdir(dir);
    end_test();
}

/* ---------------------------------------------------------------- refusals */

typedef struct {
    const char *what;
    const char *text;        /* the whole file */
    const char *columns;
    int has_unit;
    const char *must[4];     /* texts the message must hold; "@" stands for the file's path */
} refusal;

#define ROWS8(fmt) fmt "1" fmt "2" fmt "3" fmt "4" fmt "5" fmt "6" fmt "7" fmt "8"
#define GOOD8 "1,1\n2,1\n3,1\n4,1\n5,1\n6,1\n7,1\n8,1\n"

static const refusal REFUSALS[] = {
    { "no known column", "Time (s),Voltage (V)\n" GOOD8, NULL, 1,
      { "@:1: no column with a known name", "columns found: \"Time (s)\" (not recognized), \"Voltage (V)\" (not recognized)" } },
    { "two frequency columns", "# x\nFreq (Hz),Freq (rad/s),Mag\n1,6,1\n2,12,1\n3,18,1\n4,24,1\n5,30,1\n6,36,1\n7,42,1\n8,48,1\n",
      NULL, 1,
      { "@:2: 2 candidate frequency columns, \"Freq (Hz)\" and \"Freq (rad/s)\"", "--columns freq=NAME",
        "\"Freq (Hz)\" (frequency, Hz), \"Freq (rad/s)\" (frequency, rad/s), \"Mag\" (magnitude, linear)" } },
    { "two magnitude columns", "f (Hz),Mag (dB),Magnitude\n" ROWS8(",0,1\n"), NULL, 1,
      { "@:1: 2 candidate magnitude columns", "\"Mag (dB)\" (magnitude, dB), \"Magnitude\" (magnitude, linear)" } },
    { "a magnitude that could be dB or linear", "Frequency (Hz),Magnitude (U)\n" GOOD8, NULL, 1,
      { "@:1: column \"Magnitude (U)\": unit \"U\" could be dB or linear", "db=NAME", "(magnitude, unit not known)" } },
    { "a phase without a unit", "freq,magnitude,phase\n" ROWS8(",1,0\n"), NULL, 1,
      { "@:1: column \"phase\" gives no unit, degrees or radians", "\"phase\" (phase, no unit)" } },
    { "no frequency unit and no fallback", "freq,magnitude\n" GOOD8, NULL, 0,
      { "@:1: column \"freq\" gives no frequency unit and none was given", "\"freq\" (frequency, no unit)" } },
    { "an unknown frequency unit", "Frequency (furlong),mag\n" GOOD8, NULL, 1,
      { "@:1: column \"Frequency (furlong)\": \"furlong\" is not a frequency unit" } },
    { "an unknown phase unit", "f_hz,mag,phase (grad)\n" ROWS8(",1,0\n"), NULL, 1, { "\"grad\" is not a phase unit" } },
    { "magnitude and Re/Im", "f_hz,mag_db,re,im\n" ROWS8(",1,1,1\n"), NULL, 1,
      { "@:1: both a magnitude or phase and Re/Im columns", "\"re\" (real part), \"im\" (imaginary part)" } },
    { "Re without Im", "f_hz,Re\n" GOOD8, NULL, 1, { "@:1: a real part without an imaginary part" } },
    { "phase but no magnitude", "f_hz,phase_deg\n" GOOD8, NULL, 1, { "@:1: no magnitude column" } },
    { "no frequency column", "Time,Magnitude\n" GOOD8, NULL, 1, { "@:1: no frequency column", "\"Time\" (not recognized)" } },
    { "Re in dB", "f_hz,re (dB),im\n" ROWS8(",1,1\n"), NULL, 1, { "a real part is not in dB" } },
    { "numbers without a header", "Sweep 3\n" GOOD8, NULL, 1, { "@:1: no column with a known name", "\"Sweep 3\"" } },
    { "no header at all", GOOD8, NULL, 1, { "@:1: rows of numbers without a header row" } },
    { "empty file", "", NULL, 1, { "@: empty file" } },
    { "header only", "freq,magnitude\n", NULL, 1, { "@: 0 points; a sweep needs at least 8" } },
    { "too few points", "freq,magnitude\n1,1\n2,1\n3,1\n", NULL, 1, { "@: 3 points; a sweep needs at least 8" } },
    { "negative linear magnitude", "freq,magnitude\n1,1\n2,1\n3,-0.5\n" GOOD8, NULL, 1,
      { "@:4: magnitude -0.5 is negative", "dB" } },
    { "a bad magnitude", "freq,magnitude\n1,1\n2,abc\n" GOOD8, NULL, 1, { "@:3: magnitude \"abc\" is not a finite number" } },
    { "a bad frequency", "freq,magnitude\n1,1\n2,1\nx,1\n" GOOD8, NULL, 1, { "@:4: frequency \"x\" is not a positive" } },
    { "a zero frequency", "freq,magnitude\n0,1\n" GOOD8, NULL, 1, { "@:2: frequency \"0\" is not a positive" } },
    { "a nan", "freq,magnitude\n1,1\n2,nan\n" GOOD8, NULL, 1, { "@:3: magnitude \"nan\"" } },
    { "a bad phase", "f_hz,mag,phase_deg\n1,1,0\n2,1,?\n" ROWS8("0,1,0\n"), NULL, 1, { "@:3: phase \"?\"" } },
    { "a bad real part", "f_hz,re,im\n1,1,1\n2,-,1\n" ROWS8("0,1,1\n"), NULL, 1, { "@:3: real part \"-\"" } },
    { "not monotonic", "freq,magnitude\n1,1\n2,1\n3,1\n2.5,1\n4,1\n5,1\n6,1\n7,1\n8,1\n", NULL, 1,
      { "@:5: frequency 2.5 does not increase (the previous row, line 4, has 3)" } },
    { "not monotonic, descending", "freq,magnitude\n9,1\n8,1\n7,1\n7.5,1\n6,1\n5,1\n4,1\n3,1\n2,1\n", NULL, 1,
      { "@:5: frequency 7.5 does not decrease (the previous row, line 4, has 7)" } },
    { "a repeated frequency", "freq,magnitude\n1,1\n2,1\n2,1\n3,1\n4,1\n5,1\n6,1\n7,1\n8,1\n", NULL, 1,
      { "@:4: frequency 2 repeats the previous row (line 3)" } },
    { "a repeated frequency in kHz", "f (kHz),magnitude\n1,1\n2,1\n2,1\n3,1\n4,1\n5,1\n6,1\n7,1\n8,1\n", NULL, 1,
      { "@:4: frequency 2 repeats the previous row (line 3)" } },
    { "a field too many", "freq,magnitude\n1,1\n2,1,3\n" GOOD8, NULL, 1, { "@:3: 3 fields, the header (line 1) has 2" } },
    { "a field too few", "freq,magnitude,phase_deg\n1,1,0\n2,1\n" GOOD8, NULL, 1, { "@:3: 2 fields, the header (line 1) has 3" } },
    { "a decimal comma after a comma delimiter", "freq,magnitude\n1,1\n2,1\n3,0,5\n" GOOD8, NULL, 1,
      { "@:4: 3 fields, the header (line 1) has 2" } },
    { "a thousands separator", "freq;magnitude\n1;1\n2;1\n1.000,5;1\n" GOOD8, NULL, 1, { "@:4: frequency \"1.000,5\"" } },
    { "a dB value beyond the numbers", "f_hz,mag_db\n1,1\n2,1e308\n" GOOD8, NULL, 1, { "@:3: magnitude \"1e308\" dB is beyond" } },
    { "a column override not in the header", "f (Hz),mag\n" GOOD8, "db=Level", 1,
      { "@:1: no column \"Level\" (columns db=Level)", "columns found: \"f (Hz)\" (frequency, Hz)" } },
    { "an override that matches two columns", "f (Hz),f (rad/s),mag\n" ROWS8(",1,1\n"), "freq=f", 1,
      { "@:1: columns freq=f matches 2 columns" } },
    { "an override against its header", "f (Hz),mag (dB)\n" GOOD8, "mag=mag", 1,
      { "@:1: columns mag=mag names \"mag (dB)\", whose header says dB: use db=" } },
    { "an override making dB values linear", "f (Hz),Level (U)\n1,1\n2,-3\n" GOOD8, "mag=Level", 1,
      { "@:3: magnitude -3 is negative" } },
    { "a bad columns key", "freq,magnitude\n" GOOD8, "frequency=freq", 1, { "@: columns unknown key \"frequency\"" } },
    { "re without im", "freq,magnitude\n" GOOD8, "re=a", 1, { "@: columns re= and im= go together" } },
    { "polar and complex overrides", "freq,magnitude\n" GOOD8, "mag=a,re=b,im=c", 1, { "@: columns either a magnitude" } },
    { "a meaning given twice", "freq,magnitude\n" GOOD8, "mag=a,db=b", 1, { "@: columns the magnitude is given twice (db=)" } },
    { "an empty name", "freq,magnitude\n" GOOD8, "freq=", 1, { "@: columns freq= names no column" } },
    { "an unterminated quote", "\"freq,magnitude\n" GOOD8, NULL, 1, { "@:" } },
};

static void test_refusals(void **state)
{
    (void)state;
    char dir[] = "/tmp/flexid-sweep-XXXXXX", path[64], msg[FIO_ERRLEN];
    if (!mkdtemp(dir)) fail_msg("mkdtemp");
    snprintf(path, sizeof path, "%s/bad.csv", dir);
    for (size_t k = 0; k < sizeof REFUSALS / sizeof REFUSALS[0]; k++) {
        const refusal *c = &REFUSALS[k];
        set_ctx("%s", c->what);
        FILE *fp = fopen(path, "w");
        fputs(c->text, fp);
        fclose(fp);
        msg[0] = '\0';
        ident_sweep *s = read_with(path, c->has_unit, IDENT_UNIT_HZ, c->columns, msg);
        EXPECT(s == NULL, "accepted");
        ident_sweep_free(s);
        for (int i = 0; i < 4 && c->must[i]; i++) {
            char want[512];
            const char *at = strchr(c->must[i], '@');
            if (at) snprintf(want, sizeof want, "%.*s%s%s", (int)(at - c->must[i]), c->must[i], path, at + 1);
            else snprintf(want, sizeof want, "%s", c->must[i]);
            EXPECT(strstr(msg, want) != NULL, "message does not hold \"%s\":\n  %s", want, msg);
        }
    }
    remove(path);
    rmdir(dir);
    /* the specification alone, as the command line checks it before reading */
    EXPECT(fio_sweep_columns_check("freq=a,db=b,phase=c", msg) == FIO_OK, "a good specification refused: %s", msg);
    EXPECT(fio_sweep_columns_check(NULL, msg) == FIO_OK && fio_sweep_columns_check("", msg) == FIO_OK, "no specification refused");
    EXPECT(fio_sweep_columns_check("freq", msg) == FIO_ESYNTAX && strstr(msg, "expected KEY=NAME"), "\"freq\": %s", msg);
    EXPECT(fio_sweep_columns_check("im=x", msg) == FIO_ESYNTAX, "im= alone accepted");
    EXPECT(fio_read_sweep_opts("/nonexistent/s.csv", NULL, &(ident_sweep *){ NULL }, msg) == FIO_EINVAL, "NULL options");
    ident_sweep *none = NULL;
    fio_sweep_opts o = fio_sweep_opts_default();
    EXPECT(fio_read_sweep_opts("/nonexistent/s.csv", &o, &none, msg) == FIO_EIO && strstr(msg, "/nonexistent/s.csv: "),
           "a missing file: %s", msg);
    EXPECT(fio_read_sweep_opts("tests", &o, &none, msg) != FIO_OK && strstr(msg, "tests"), "a directory: %s", msg);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_styles),
        cmocka_unit_test(test_stdin),
        cmocka_unit_test(test_original_format),
        cmocka_unit_test(test_overrides),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests_name("sweep reader", tests, NULL, NULL);
}
