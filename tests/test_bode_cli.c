/* test_bode_cli.c: black-box tests of the frequency-response commands of flexid (bode, peaks,
 * simulate --sweep, and the --plot of bode, sweep, map and fit): they run the real binary
 * ($FLEXID, default build/flexid, from the repository root) against the interface (docs/cli.md), the help
 * texts, and closed forms of docs/model.md, "Frequency response" (the rigid double integrator at low frequency).
 *
 *  - bode_csv_grid: header, log grid (default: a tenth of the lowest to twice the highest flexible
 *    frequency, 1000 points; --from/--to/--points; --unit hz), finite numbers; at low frequency
 *    |th1/tau1| = 1/(J w^2) with J = j1 + m (l s2)^2 + (l s2 + s23)^2, |tip.at/tau1| = r_tip/J,
 *    a deflection flat.
 *  - bode_several_outputs: an output column, rows equal to single-output runs; decoupled outputs
 *    (another family) are refused with exit 2, not printed as -inf dB.
 *  - sweep_peaks_fit: simulate --sweep | peaks finds exactly the tangential natural frequencies of
 *    `freq` (1%, and within 4 of its sigmas), zeta near the true one, the columns of the
 *    interface (unit, empty test/input/output, quality), and its output feeds `fit -`, in the
 *    model's unit and in Hz.
 *  - peaks_quality: the shoulder between two antiresonances of a closed-form sweep is not
 *    printed (a note on stderr counts it), --min-quality 0 prints it, bad values refused.
 *  - plots: svg and png of every plot kind, non-trivial, complete, no temporary files left.
 *  - bad_input: exit 2 and a message naming the file (and line) or the option at fault, no data
 *    on stdout, no plot file left behind. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli_harness.h"

#define PI 3.14159265358979323846
#define REF_OMEGA 7.631 /* rad/s per normalized frequency unit of the reference arm */

/* ---------------------------------------------------------------- running the binary */

/* Runs flexid with the arguments (stdin /dev/null, or the file `file`); the command becomes the
 * context of the checks that follow. */
#define RUN(r, ...)                                    \
    do {                                               \
        const char *run_args_[] = {__VA_ARGS__, NULL}; \
        run_lists((r), run_args_, NULL);               \
        set_ctx("%.480s", (r)->cmd);                   \
    } while (0)
#define RUN_STDIN(r, file, ...)                        \
    do {                                               \
        const char *run_args_[] = {__VA_ARGS__, NULL}; \
        struct args stdin_args_ = {0};                 \
        args_list(&stdin_args_, run_args_);            \
        run_args_from((r), &stdin_args_, (file));      \
        set_ctx("%.480s", (r)->cmd);                   \
    } while (0)

/* Exit status as expected; otherwise print both streams (shortened). */
static int check_exit_at(const char *file, int line, const struct run *r, int expected)
{
    if (r->status == expected)
        return 1;
    report(file, line, "exit status %d, expected %d\n  stdout: %.600s\n  stderr: %.600s",
           r->status, expected, r->out, r->err);
    return 0;
}
#define CHECK_EXIT(r, expected) check_exit_at(__FILE__, __LINE__, (r), (expected))

/* ---------------------------------------------------------------- files and text */

static long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

/* Lines of a text, split in place: lines[i] NUL-terminated, '\r' dropped, '#' lines skipped. */
enum { MAX_LINES = 8192, MAX_FIELDS = 16 };
static int split_lines(char *text, char **lines, int max)
{
    int n = 0;
    char *p = text;
    while (*p && n < max) {
        char *end = strchr(p, '\n');
        if (end)
            *end = '\0';
        size_t len = strlen(p);
        if (len && p[len - 1] == '\r')
            p[len - 1] = '\0';
        if (p[0] != '#' && p[0] != '\0')
            lines[n++] = p;
        if (!end)
            break;
        p = end + 1;
    }
    return n;
}

/* Fields of a CSV line (no quotes in these outputs), split in place. */
static int split_fields(char *line, char **fields, int max)
{
    int n = 0;
    char *p = line;
    for (;;) {
        if (n < max)
            fields[n++] = p;
        char *comma = strchr(p, ',');
        if (!comma)
            break;
        *comma = '\0';
        p = comma + 1;
    }
    return n;
}

static int column_of(char **header, int nh, const char *name)
{
    for (int i = 0; i < nh; i++)
        if (strcmp(header[i], name) == 0)
            return i;
    return -1;
}

/* A finite number taking the whole field. */
static int parse_number(const char *s, double *x)
{
    char *end;
    errno = 0;
    *x = strtod(s, &end);
    return end != s && *end == '\0' && errno == 0 && isfinite(*x);
}

/* A CSV table from a command's stdout: header fields and the numeric columns wanted. */
struct table {
    char *text;                       /* owned copy, split in place */
    char *lines[MAX_LINES];
    int nlines;
    char *header[MAX_FIELDS];
    int nh;
    int nrows;
    char *cells[MAX_LINES][MAX_FIELDS];
    int ncells[MAX_LINES];
};

static void table_parse(struct table *t, const char *csv)
{
    t->text = strdup(csv);
    if (!t->text)
        fail_msg("out of memory");
    t->nlines = split_lines(t->text, t->lines, MAX_LINES);
    t->nh = t->nlines > 0 ? split_fields(t->lines[0], t->header, MAX_FIELDS) : 0;
    t->nrows = t->nlines > 0 ? t->nlines - 1 : 0;
    for (int i = 0; i < t->nrows; i++)
        t->ncells[i] = split_fields(t->lines[i + 1], t->cells[i], MAX_FIELDS);
}

static void table_free(struct table *t)
{
    free(t->text);
    t->text = NULL;
}

/* Column `name` of every row as numbers; reports a missing column or a non-finite cell. */
static int table_numbers(const struct table *t, const char *name, double *out)
{
    int c = column_of((char **)t->header, t->nh, name);
    if (c < 0) {
        report(__FILE__, __LINE__, "no column %s in the header", name);
        return 0;
    }
    for (int i = 0; i < t->nrows; i++) {
        if (c >= t->ncells[i] || !parse_number(t->cells[i][c], &out[i])) {
            report(__FILE__, __LINE__, "row %d: %s \"%s\" is not a finite number", i + 2, name,
                   c < t->ncells[i] ? t->cells[i][c] : "(missing)");
            out[i] = NAN;
        }
    }
    return 1;
}

/* Natural frequencies of one family from `flexid freq ... --format csv` (flexible only). */
static int model_freqs(const char *at, const char *lock, char family, double *f, int max)
{
    struct run r;
    if (lock)
        RUN(&r, "freq", "--at", at, "--lock", lock, "--format", "csv");
    else
        RUN(&r, "freq", "--at", at, "--format", "csv");
    int n = 0;
    if (CHECK_EXIT(&r, 0)) {
        static struct table t;
        table_parse(&t, r.out);
        int cf = column_of(t.header, t.nh, "family"), cq = column_of(t.header, t.nh, "freq");
        EXPECT(cf >= 0 && cq >= 0, "freq CSV without family/freq columns");
        for (int i = 0; cf >= 0 && cq >= 0 && i < t.nrows && n < max; i++) {
            double x;
            if (t.cells[i][cf][0] == family && parse_number(t.cells[i][cq], &x) && x > 0)
                f[n++] = x;
        }
        table_free(&t);
    }
    run_free(&r);
    return n;
}

/* ---------------------------------------------------------------- a: the csv and its grid */

/* Checks a single-output bode CSV: header, n rows, increasing log grid from f0 to f1, finite
 * numbers. Returns the number of rows (frequencies in f, magnitudes in db, phases in ph). */
static int check_bode_csv(const struct run *r, int n_expected, double f0, double f1, double *f,
                          double *db, double *ph)
{
    EXPECT(!find_ci(r->out, "nan") && !find_ci(r->out, "inf"),
           "nan or inf in the output:\n%.400s", r->out);
    static struct table t;
    table_parse(&t, r->out);
    EXPECT(t.nh == 3 && strcmp(t.header[0], "freq") == 0 && strcmp(t.header[1], "magnitude_db") == 0
               && strcmp(t.header[2], "phase_deg") == 0,
           "header \"%.60s\", expected freq,magnitude_db,phase_deg", r->out);
    int n = t.nrows;
    EXPECT(n == n_expected, "%d rows, expected %d", n, n_expected);
    if (n > MAX_LINES - 1)
        n = MAX_LINES - 1;
    t.nrows = n;
    table_numbers(&t, "freq", f);
    table_numbers(&t, "magnitude_db", db);
    table_numbers(&t, "phase_deg", ph);
    if (n >= 2) {
        EXPECT(near(f[0], f0, 1e-6, 0), "first frequency %.10g, expected %.10g", f[0], f0);
        EXPECT(near(f[n - 1], f1, 1e-6, 0), "last frequency %.10g, expected %.10g", f[n - 1], f1);
        double step = log(f1 / f0) / (n - 1);
        int bad = 0;
        for (int i = 1; i < n && bad < 3; i++) {
            if (!(f[i] > f[i - 1]) || !(fabs(log(f[i] / f[i - 1]) - step) <= 1e-6 * fabs(step) + 1e-9)) {
                report(__FILE__, __LINE__, "rows %d, %d: frequencies %.10g, %.10g not a log step "
                       "of %.6g", i + 1, i + 2, f[i - 1], f[i], step);
                bad++;
            }
        }
        for (int i = 0; i < n; i++)
            EXPECT(fabs(ph[i]) <= 180.0 + 1e-9, "row %d: phase %g outside [-180, 180]", i + 2,
                   ph[i]);
    }
    table_free(&t);
    return n;
}

static void test_bode_csv_grid(void **state)
{
    (void)state;
    static double f[MAX_LINES], db[MAX_LINES], ph[MAX_LINES];
    double ft[16], fr[16];
    int nt = model_freqs("0,60,60", NULL, 't', ft, 16), nr = model_freqs("0,60,60", NULL, 'r', fr, 16);
    EXPECT(nt == 2 && nr == 2, "freq at 0,60,60: %d t and %d r flexible modes, expected 2 and 2",
           nt, nr);
    double lo = 1e300, hi = 0;
    for (int i = 0; i < nt; i++) {
        lo = fmin(lo, ft[i]);
        hi = fmax(hi, ft[i]);
    }
    for (int i = 0; i < nr; i++) {
        lo = fmin(lo, fr[i]);
        hi = fmax(hi, fr[i]);
    }
    struct run r;
    /* default grid: a tenth of the lowest to twice the highest flexible frequency, 1000 points */
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--format", "csv");
    if (CHECK_EXIT(&r, 0) && nt > 0)
        check_bode_csv(&r, 1000, 0.1 * lo, 2.0 * hi, f, db, ph);
    run_free(&r);

    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--format", "csv",
        "--from", "0.5", "--to", "50", "--points", "7");
    if (CHECK_EXIT(&r, 0))
        check_bode_csv(&r, 7, 0.5, 50, f, db, ph);
    run_free(&r);

    /* low frequency, model notes 7: th1/tau1 = -1/(J w^2); tip.at/tau1 = r_tip / J; vy2 flat */
    const double s2 = sin(PI / 3), s23 = sin(2 * PI / 3);
    const double jz = 0.01342 + 0.3846 * s2 * s2 + (s2 + s23) * (s2 + s23), rtip = s2 + s23;
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--format", "csv",
        "--from", "0.001", "--to", "0.01", "--points", "2");
    if (CHECK_EXIT(&r, 0) && check_bode_csv(&r, 2, 0.001, 0.01, f, db, ph) == 2)
        for (int i = 0; i < 2; i++) {
            double want = 20 * log10(1 / (jz * f[i] * f[i]));
            EXPECT(fabs(db[i] - want) <= 0.01, "th1/tau1 at w %g: %.6f dB, 1/(J w^2) gives %.6f dB",
                   f[i], db[i], want);
            EXPECT(fabs(fabs(ph[i]) - 180) <= 1, "th1/tau1 at w %g: phase %g, expected -180", f[i],
                   ph[i]);
        }
    run_free(&r);
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "tip.at", "--format", "csv",
        "--from", "0.001", "--to", "0.01", "--points", "2");
    if (CHECK_EXIT(&r, 0) && check_bode_csv(&r, 2, 0.001, 0.01, f, db, ph) == 2)
        for (int i = 0; i < 2; i++) {
            double want = 20 * log10(rtip / jz);
            EXPECT(fabs(db[i] - want) <= 0.01,
                   "tip.at/tau1 at w %g: %.6f dB, r_tip/J gives %.6f dB", f[i], db[i], want);
        }
    run_free(&r);
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "vy2", "--format", "csv",
        "--from", "0.001", "--to", "0.01", "--points", "2");
    if (CHECK_EXIT(&r, 0) && check_bode_csv(&r, 2, 0.001, 0.01, f, db, ph) == 2)
        EXPECT(fabs(db[1] - db[0]) <= 0.01, "vy2/tau1: %.6f dB at 0.001, %.6f dB at 0.01 (flat)",
               db[0], db[1]);
    run_free(&r);

    /* --unit hz: the same response on a grid in Hz */
    static double fn[MAX_LINES], dbn[MAX_LINES], phn[MAX_LINES];
    const double hz = REF_OMEGA / (2 * PI);
    char from_n[32], to_n[32];
    snprintf(from_n, sizeof from_n, "%.12g", 0.2 / hz);
    snprintf(to_n, sizeof to_n, "%.12g", 3.0 / hz);
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "vy3", "--format", "csv",
        "--from", from_n, "--to", to_n, "--points", "9");
    int n1 = CHECK_EXIT(&r, 0) ? check_bode_csv(&r, 9, 0.2 / hz, 3.0 / hz, fn, dbn, phn) : 0;
    run_free(&r);
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "vy3", "--format", "csv",
        "--from", "0.2", "--to", "3", "--points", "9", "--unit", "hz");
    int n2 = CHECK_EXIT(&r, 0) ? check_bode_csv(&r, 9, 0.2, 3.0, f, db, ph) : 0;
    for (int i = 0; i < n1 && i < n2; i++)
        EXPECT(fabs(db[i] - dbn[i]) <= 1e-4 && fabs(ph[i] - phn[i]) <= 1e-2,
               "row %d: %g Hz gives %.6f dB %.4f deg, %g norm gives %.6f dB %.4f deg", i + 2, f[i],
               db[i], ph[i], fn[i], dbn[i], phn[i]);
    run_free(&r);

    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--points", "5");
    if (CHECK_EXIT(&r, 0))
        EXPECT(!find_ci(r.out, "nan") && !find_ci(r.out, "inf") && r.out_len > 50,
               "table format output:\n%.400s", r.out);
    run_free(&r);
    end_test();
}

/* ---------------------------------------------------------------- b: several outputs */

static void test_bode_several_outputs(void **state)
{
    (void)state;
    const char *names[3] = {"th1", "vy2", "vy3"};
    const int npts = 50;
    struct run r;
    RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1,vy2,vy3", "--format",
        "csv", "--points", "50");
    static struct table t;
    if (CHECK_EXIT(&r, 0)) {
        EXPECT(!find_ci(r.out, "nan") && !find_ci(r.out, "inf"), "nan or inf in:\n%.400s",
               r.out);
        table_parse(&t, r.out);
        EXPECT(t.nh == 4 && strcmp(t.header[0], "freq") == 0 &&
                   strcmp(t.header[1], "magnitude_db") == 0 &&
                   strcmp(t.header[2], "phase_deg") == 0 && strcmp(t.header[3], "output") == 0,
               "header: expected freq,magnitude_db,phase_deg,output");
        EXPECT(t.nrows == 3 * npts, "%d rows, expected %d", t.nrows, 3 * npts);
        /* each output's rows equal a run with that output alone */
        for (int o = 0; o < 3 && t.nh == 4; o++) {
            struct run single;
            RUN(&single, "bode", "--at", "0,60,60", "--input", "tau1", "--output", names[o],
                "--format", "csv", "--points", "50");
            static struct table ts;
            if (CHECK_EXIT(&single, 0)) {
                table_parse(&ts, single.out);
                int k = 0;
                for (int i = 0; i < t.nrows; i++) {
                    if (t.ncells[i] < 4 || strcmp(t.cells[i][3], names[o]) != 0)
                        continue;
                    EXPECT(k < ts.nrows && strcmp(t.cells[i][0], ts.cells[k][0]) == 0 &&
                               strcmp(t.cells[i][1], ts.cells[k][1]) == 0 &&
                               strcmp(t.cells[i][2], ts.cells[k][2]) == 0,
                           "output %s, its row %d: %s,%s,%s; alone: %s", names[o], k + 1,
                           t.cells[i][0], t.cells[i][1], t.cells[i][2],
                           k < ts.nrows ? ts.lines[k + 1] : "(no such row)");
                    k++;
                }
                EXPECT(k == npts, "output %s: %d rows, expected %d", names[o], k, npts);
                table_free(&ts);
            }
            run_free(&single);
        }
        table_free(&t);
    }
    run_free(&r);

    /* decoupled outputs: another family (or a coordinate that never moves) from this input */
    static const char *const DECOUPLED[][4] = {
        {"0,60,60", "", "tau1", "th2"},
        {"0,60,60", "", "tau1", "th1,th2"},
        {"0,60,60", "", "tau1", "elbow.ar"},
        {"0,60,60", "", "tau2", "tip.at"},
        {"0,60,60", "2,3", "tau1", "th3"},
    };
    for (size_t i = 0; i < sizeof DECOUPLED / sizeof DECOUPLED[0]; i++) {
        if (DECOUPLED[i][1][0])
            RUN(&r, "bode", "--at", DECOUPLED[i][0], "--lock", DECOUPLED[i][1], "--input",
                DECOUPLED[i][2], "--output", DECOUPLED[i][3], "--format", "csv", "--points", "20");
        else
            RUN(&r, "bode", "--at", DECOUPLED[i][0], "--input", DECOUPLED[i][2], "--output",
                DECOUPLED[i][3], "--format", "csv", "--points", "20");
        CHECK_EXIT(&r, 2);
        EXPECT(!find_ci(r.out, "inf") && !find_ci(r.out, "nan"),
               "stdout has -inf/nan rows:\n%.300s", r.out);
        EXPECT(r.err[0] != '\0' && strstr(r.err, strrchr(DECOUPLED[i][3], ',') ?
                                                     strrchr(DECOUPLED[i][3], ',') + 1 :
                                                     DECOUPLED[i][3]),
               "stderr does not name the decoupled output: \"%s\"", r.err);
        run_free(&r);
    }
    end_test();
}

/* ---------------------------------------------------------------- c: sweep, peaks, fit */

static void test_sweep_peaks_fit(void **state)
{
    (void)state;
    double ft[16];
    int nt = model_freqs("0,60,60", "2,3", 't', ft, 16);
    EXPECT(nt == 2, "freq --at 0,60,60 --lock 2,3: %d flexible t modes, expected 2 (notes 6)", nt);
    static const char *const SEEDS[] = {"1", "2"};
    static const char *const NOISE[] = {"0.01", "0.03"};
    for (int si = 0; si < 2; si++)
        for (int ni = 0; ni < 2; ni++) {
            char sweep[128], peaks[128];
            tmp_path(sweep, sizeof sweep, "sweep.csv");
            tmp_path(peaks, sizeof peaks, "peaks.csv");
            struct run r;
            RUN(&r, "simulate", "--sweep", "--at", "0,60,60", "--lock", "2,3", "--input", "tau1",
                "--output", "elbow.at", "--zeta", "0.02", "--noise", NOISE[ni], "--seed",
                SEEDS[si], "--out", sweep);
            int ok = CHECK_EXIT(&r, 0);
            run_free(&r);
            if (!ok)
                continue;
            RUN(&r, "peaks", sweep, "--config", "c1", "--at", "0,60,60", "--lock", "2,3",
                "--family", "t");
            if (!CHECK_EXIT(&r, 0)) {
                run_free(&r);
                continue;
            }
            write_text(peaks, r.out);
            static struct table t;
            table_parse(&t, r.out);
            /* the columns changed with the modal estimator (issue 9): sigma filled, unit, the
             * campaign's test/input/output (empty for one file), quality at the end */
            static const char *const COLS[] = {
                "config", "theta1_deg", "theta2_deg", "theta3_deg", "family", "freq", "sigma", "lock", "unit",
                "test", "input", "output", "zeta", "prominence_db", "quality"};
            enum { NCOLS = sizeof COLS / sizeof COLS[0] };
            EXPECT(t.nh == NCOLS, "%d columns, expected %d", t.nh, (int)NCOLS);
            for (int c = 0; c < NCOLS; c++)
                EXPECT(c < t.nh && strcmp(t.header[c], COLS[c]) == 0, "column %d: %s, expected %s",
                       c + 1, c < t.nh ? t.header[c] : "(none)", COLS[c]);
            EXPECT(t.nrows == nt, "%d peaks, expected the %d flexible t modes of freq:\n%s",
                   t.nrows, nt, r.out);
            double f[16], z[16], sg[16], q[16];
            if (t.nrows <= 16 && table_numbers(&t, "freq", f) && table_numbers(&t, "zeta", z) &&
                table_numbers(&t, "sigma", sg) && table_numbers(&t, "quality", q)) {
                /* each peak within 1% of a distinct model mode: both lists ascending */
                for (int i = 0; i < t.nrows && i < nt; i++) {
                    EXPECT(i == 0 || f[i] > f[i - 1], "peaks not in ascending frequency");
                    EXPECT(near(f[i], ft[i], 0.01, 0), "peak %d at %.6g, model mode %.6g (1%%)",
                           i + 1, f[i], ft[i]);
                    /* the modal fit estimates the natural frequency itself, without the
                     * magnitude top's bias: the model's, within the stated uncertainty */
                    EXPECT(sg[i] > 0 && fabs(f[i] - ft[i]) <= 4 * sg[i],
                           "peak %d at %.8g, model mode %.8g: %.2g sigma (sigma %.3g)", i + 1, f[i],
                           ft[i], sg[i] > 0 ? fabs(f[i] - ft[i]) / sg[i] : INFINITY, sg[i]);
                    EXPECT(near(z[i], 0.02, 0.3, 0),
                           "peak %d: zeta %.4g, true 0.02 (30%%)", i + 1, z[i]);
                    EXPECT(q[i] >= 0.5 && q[i] <= 1, "peak %d: quality %g", i + 1, q[i]);
                }
                for (int i = 0; i < t.nrows; i++) {
                    EXPECT(t.ncells[i] >= 8 && strcmp(t.cells[i][0], "c1") == 0 &&
                               strcmp(t.cells[i][4], "t") == 0,
                           "row %d: config/family: %s", i + 2, t.lines[i + 1]);
                    double a1, a2, a3;
                    EXPECT(t.ncells[i] >= 8 && parse_number(t.cells[i][1], &a1) && a1 == 0 &&
                               parse_number(t.cells[i][2], &a2) && a2 == 60 &&
                               parse_number(t.cells[i][3], &a3) && a3 == 60,
                           "row %d: angles, expected 0,60,60", i + 2);
                    EXPECT(t.ncells[i] >= 8 && strcmp(t.cells[i][7], "2 3") == 0,
                           "row %d: lock \"%s\", expected \"2 3\"", i + 2,
                           t.ncells[i] >= 8 ? t.cells[i][7] : "");
                    EXPECT(t.ncells[i] == NCOLS && strcmp(t.cells[i][8], "norm") == 0 &&
                               !t.cells[i][9][0] && !t.cells[i][10][0] && !t.cells[i][11][0],
                           "row %d: unit norm and empty test, input, output: %s", i + 2,
                           t.lines[i + 1]);
                }
            }
            table_free(&t);
            run_free(&r);
            /* the peaks feed the fit directly, through stdin (the extra columns ignored) */
            RUN_STDIN(&r, peaks, "fit", "-", "--free", "k,kt");
            CHECK_EXIT(&r, 0);
            run_free(&r);
            unlink(peaks);
            unlink(sweep);
        }
    /* a sweep in Hz: the unit column carries it to the fit, which then needs no --unit */
    char sweep[128], peaks[128];
    tmp_path(sweep, sizeof sweep, "sweep-hz.csv");
    tmp_path(peaks, sizeof peaks, "peaks-hz.csv");
    struct run r;
    RUN(&r, "simulate", "--sweep", "--at", "0,60,60", "--lock", "2,3", "--input", "tau1", "--output",
        "elbow.at", "--zeta", "0.02", "--noise", "0.01", "--seed", "3", "--unit", "Hz", "--out", sweep);
    CHECK_EXIT(&r, 0);
    run_free(&r);
    RUN(&r, "peaks", sweep, "--config", "c1", "--at", "0,60,60", "--lock", "2,3", "--family", "t",
        "--unit", "Hz");
    if (CHECK_EXIT(&r, 0)) {
        write_text(peaks, r.out);
        static struct table t;
        table_parse(&t, r.out);
        double f[16];
        EXPECT(t.nrows == nt && table_numbers(&t, "freq", f), "%d peaks in Hz:\n%s", t.nrows, r.out);
        for (int i = 0; i < t.nrows && i < nt && i < 16; i++) {
            EXPECT(t.ncells[i] > 8 && strcmp(t.cells[i][8], "Hz") == 0, "row %d: unit \"%s\"",
                   i + 2, t.ncells[i] > 8 ? t.cells[i][8] : "");
            EXPECT(near(f[i], ft[i] * REF_OMEGA / (2 * PI), 0.01, 0), "peak %d at %.6g Hz, model %.6g",
                   i + 1, f[i], ft[i] * REF_OMEGA / (2 * PI));
        }
        table_free(&t);
        run_free(&r);
        /* read as the model's unit, the Hz values would sit 21% off (omega / 2 pi) */
        RUN_STDIN(&r, peaks, "fit", "-", "--free", "k,kt");
        const char *before = strstr(r.out, "before: RMS relative residual ");
        double rms = NAN;
        if (CHECK_EXIT(&r, 0) && before)
            rms = atof(before + strlen("before: RMS relative residual "));
        EXPECT(rms < 1, "the fit does not take the peaks' Hz (before: RMS %g%%):\n%.600s", rms, r.out);
    }
    run_free(&r);
    unlink(peaks);
    unlink(sweep);
    end_test();
}

/* A closed-form sweep: modes at 10 and 30 (zeta 0.015) and a residual that make a hump between
 * two antiresonances near 22.4, of half-power damping 0.13 and 10 dB of prominence; with its
 * phase or without. */
static void write_shoulder(const char *path, int with_phase)
{
    static char text[160000];
    size_t n = (size_t)snprintf(text, sizeof text, "freq,magnitude%s\n", with_phase ? ",phase_deg" : "");
    for (int k = 0; k <= 1500 && n < sizeof text; k++) {
        double f = 5 * pow(8, k / 1500.0), z = 0.015;
        double d1r = 100 - f * f, d1i = 2 * z * 10 * f, d2r = 900 - f * f, d2i = 2 * z * 30 * f;
        double re = d1r / (d1r * d1r + d1i * d1i) - d2r / (d2r * d2r + d2i * d2i) + 0.007;
        double im = -d1i / (d1r * d1r + d1i * d1i) + d2i / (d2r * d2r + d2i * d2i);
        if (with_phase)
            n += (size_t)snprintf(text + n, sizeof text - n, "%.10g,%.10g,%.8g\n", f, hypot(re, im),
                                  atan2(im, re) * 180 / PI);
        else
            n += (size_t)snprintf(text + n, sizeof text - n, "%.10g,%.10g\n", f, hypot(re, im));
    }
    write_text(path, text);
}

static void test_peaks_quality(void **state)
{
    (void)state;
    /* with the phase the modal fit rejects the shoulder; magnitude only, its width against the
     * sweep's other peaks does; --min-quality 0 shows the magnitude-only candidate (the modal
     * one's fit only finds the mode at 30 again, which it merges with) */
    char path[160], mag[160];
    tmp_path(path, sizeof path, "shoulder.csv");
    tmp_path(mag, sizeof mag, "shoulder-magnitude.csv");
    write_shoulder(path, 1);
    write_shoulder(mag, 0);
    struct run r;
    static const char *const MINQ[] = {NULL, NULL, "0"};
    for (int i = 0; i < 3; i++) {
        if (MINQ[i])
            RUN(&r, "peaks", mag, "--at", "0,60,60", "--min-quality", MINQ[i]);
        else
            RUN(&r, "peaks", i == 0 ? path : mag, "--at", "0,60,60");
        if (CHECK_EXIT(&r, 0)) {
            static struct table t;
            table_parse(&t, r.out);
            double f[8], q[8];
            int want = MINQ[i] ? 3 : 2;
            double tol = i == 0 ? 1e-6 : 0.01;   /* the parabola is a grid point's neighbourhood */
            EXPECT(t.nrows == want && table_numbers(&t, "freq", f) && table_numbers(&t, "quality", q),
                   "%d rows, expected %d:\n%s", t.nrows, want, r.out);
            if (t.nrows == want) {
                EXPECT(near(f[0], 10, tol, 0) && near(f[want - 1], 30, 10 * tol, 0),
                       "modes at %.8g and %.8g, true 10 and 30", f[0], f[want - 1]);
                if (MINQ[i])
                    EXPECT(q[1] < 0.5, "the shoulder at %g has quality %g", f[1], q[1]);
            }
            if (MINQ[i])
                EXPECT(!strstr(r.err, "not printed"), "a note despite --min-quality 0: %s", r.err);
            else
                EXPECT(strstr(r.err, "1 candidate of quality below 0.5 not printed") != NULL,
                       "stderr does not count the shoulder: \"%s\"", r.err);
            table_free(&t);
        }
        run_free(&r);
    }
    static const char *const BAD[] = {"-0.1", "1.5", "x", "nan"};
    for (int i = 0; i < 4; i++) {
        RUN(&r, "peaks", path, "--min-quality", BAD[i]);
        CHECK_EXIT(&r, 2);
        EXPECT(strstr(r.err, "--min-quality") != NULL, "stderr does not name the option: %s", r.err);
        EXPECT(r.out_len == 0, "output despite the error");
        run_free(&r);
    }
    unlink(path);
    unlink(mag);
    end_test();
}

/* ---------------------------------------------------------------- d: pictures */

static void check_picture(const char *path, const char *ext)
{
    long size = file_size(path);
    EXPECT(size > 10240, "%s: size %ld, expected > 10 kB", path, size);
    size_t len = 0;
    char *data = slurp(path, &len);
    if (!data) {
        report(__FILE__, __LINE__, "%s: cannot read (%s)", path, strerror(errno));
        return;
    }
    if (strcmp(ext, "png") == 0) {
        EXPECT(len >= 8 && memcmp(data, "\x89PNG\r\n\x1a\n", 8) == 0, "%s: no PNG signature", path);
        EXPECT(len >= 12 && memcmp(data + len - 8, "IEND", 4) == 0, "%s: no IEND chunk at the end",
               path);
    } else {
        EXPECT(strstr(data, "<svg") != NULL, "%s: no <svg", path);
        EXPECT(strstr(data, "</svg>") != NULL, "%s: no </svg> (incomplete)", path);
    }
    free(data);
}

static void test_plots(void **state)
{
    (void)state;
    char pdir[128], sweep[192];
    tmp_path(pdir, sizeof pdir, "plots");
    if (mkdir(pdir, 0700) != 0)
        fail_msg("mkdir %s: %s", pdir, strerror(errno));
    snprintf(sweep, sizeof sweep, "%s/measured.csv", pdir);
    struct run r;
    RUN(&r, "simulate", "--sweep", "--at", "0,60,60", "--lock", "2,3", "--input", "tau1",
        "--output", "elbow.at", "--zeta", "0.02", "--noise", "0.02", "--seed", "5", "--out", sweep);
    CHECK_EXIT(&r, 0);
    run_free(&r);
    static const char *const EXTS[] = {"svg", "png"};
    static const char *const KINDS[] = {"bode", "bode_measured", "sweep", "map", "fit"};
    enum { NKINDS = 5 };
    for (int e = 0; e < 2; e++)
        for (int k = 0; k < NKINDS; k++) {
            char plot[256];
            snprintf(plot, sizeof plot, "%s/%s.%s", pdir, KINDS[k], EXTS[e]);
            switch (k) {
            case 0:
                RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1,vy3",
                    "--plot", plot);
                break;
            case 1:
                RUN(&r, "bode", "--at", "0,60,60", "--lock", "2,3", "--input", "tau1", "--output",
                    "elbow.at", "--zeta", "0.02", "--measured", sweep, "--plot", plot);
                break;
            case 2:
                RUN(&r, "sweep", "--from", "0,60,60", "--to", "0,45,90", "--steps", "31", "--plot",
                    plot);
                break;
            case 3:
                RUN(&r, "map", "--th2", "10:170:20", "--th3", "-150:150:20", "--plot", plot);
                break;
            default:
                RUN(&r, "fit", "datasets/table3.csv", "--bound", "jtip=0:0.1", "--starts", "4",
                    "--plot", plot);
                break;
            }
            if (CHECK_EXIT(&r, 0))
                check_picture(plot, EXTS[e]);
            run_free(&r);
        }
    /* nothing but the pictures and the sweep: no temporary files left behind */
    set_ctx("listing %s", pdir);
    DIR *d = opendir(pdir);
    if (!d)
        fail_msg("opendir %s: %s", pdir, strerror(errno));
    struct dirent *ent;
    int count = 0;
    while ((ent = readdir(d)) != NULL) {
        const char *n = ent->d_name;
        if (strcmp(n, ".") == 0 || strcmp(n, "..") == 0)
            continue;
        count++;
        int known = strcmp(n, "measured.csv") == 0;
        for (int e = 0; e < 2 && !known; e++)
            for (int k = 0; k < NKINDS && !known; k++) {
                char want[64];
                snprintf(want, sizeof want, "%s.%s", KINDS[k], EXTS[e]);
                known = strcmp(n, want) == 0;
            }
        EXPECT(known, "unexpected file %s/%s (a temporary file left behind?)", pdir, n);
    }
    closedir(d);
    EXPECT(count == 2 * NKINDS + 1, "%d files, expected %d", count, 2 * NKINDS + 1);
    end_test();
}

/* ---------------------------------------------------------------- e: bad input */

/* A valid sweep of 40 points (freq increasing, one resonance), with row `bad_line` (the file's
 * line number, header = 1) replaced by `bad_row` when given. */
static void write_sweep(const char *path, const char *header, int bad_line, const char *bad_row,
                        int npoints)
{
    char text[8192];
    size_t n = (size_t)snprintf(text, sizeof text, "%s\n", header);
    for (int i = 0; i < npoints && n < sizeof text; i++) {
        double f = 0.5 * pow(1.08, i), d = f - 2.0;
        double mag = 1.0 + 1.0 / (0.01 + d * d);
        if (bad_row && i + 2 == bad_line)
            n += (size_t)snprintf(text + n, sizeof text - n, "%s\n", bad_row);
        else if (strchr(header, ',') && strstr(header, "magnitude"))
            n += (size_t)snprintf(text + n, sizeof text - n, "%.6f,%.6f,0\n", f, mag);
        else
            n += (size_t)snprintf(text + n, sizeof text - n, "%.6f,0\n", f);
    }
    write_text(path, text);
}

struct bad_sweep {
    const char *name;     /* file name in the temporary directory */
    const char *header;
    int bad_line;         /* 0: no bad row; the line FILE:LINE must name, -1: none required */
    const char *bad_row;
    int npoints;
};

static void test_bad_input(void **state)
{
    (void)state;
    static const struct bad_sweep SWEEPS[] = {
        {"decreasing.csv", "freq,magnitude,phase_deg", 20, "1.0,1.0,0", 40},
        {"repeated.csv", "freq,magnitude,phase_deg", 15, "1.58632,1.0,0", 40},
        {"negative.csv", "freq,magnitude,phase_deg", 21, "2.2,-1,0", 40},
        {"nan.csv", "freq,magnitude,phase_deg", 22, "2.4,nan,0", 40},
        {"few.csv", "freq,magnitude,phase_deg", -1, NULL, 3},
        {"nomagnitude.csv", "freq,phase_deg", -1, NULL, 40},
        {"empty.csv", NULL, -1, NULL, 0},
    };
    char good[160];
    tmp_path(good, sizeof good, "good.csv");
    write_sweep(good, "freq,magnitude,phase_deg", 0, NULL, 40);
    struct run r;
    RUN(&r, "peaks", good, "--at", "0,60,60");
    CHECK_EXIT(&r, 0); /* the base of the bad files is fine */
    run_free(&r);
    /* repeated.csv repeats the frequency of its previous row (line 14, i = 12) */
    for (size_t i = 0; i < sizeof SWEEPS / sizeof SWEEPS[0]; i++) {
        const struct bad_sweep *s = &SWEEPS[i];
        char path[160], plot[200], row[64];
        tmp_path(path, sizeof path, s->name);
        const char *bad_row = s->bad_row;
        if (strcmp(s->name, "repeated.csv") == 0) {
            snprintf(row, sizeof row, "%.6f,1.0,0", 0.5 * pow(1.08, s->bad_line - 3));
            bad_row = row;
        }
        if (s->header)
            write_sweep(path, s->header, s->bad_line, bad_row, s->npoints);
        else
            write_text(path, "");
        snprintf(plot, sizeof plot, "%s/bad-%s.svg", tmp_dir(), s->name);
        for (int cmd = 0; cmd < 2; cmd++) {
            if (cmd == 0)
                RUN(&r, "peaks", path, "--at", "0,60,60");
            else
                RUN(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1",
                    "--measured", path, "--plot", plot);
            CHECK_EXIT(&r, 2);
            char where[200];
            if (s->bad_line > 0)
                snprintf(where, sizeof where, "%s:%d:", path, s->bad_line);
            else
                snprintf(where, sizeof where, "%s", path);
            EXPECT(strstr(r.err, where) != NULL, "stderr does not name %s: \"%s\"", where, r.err);
            EXPECT(r.out_len == 0, "data on stdout despite the error:\n%.300s", r.out);
            EXPECT(file_size(plot) < 0, "a plot %s was written despite the error", plot);
            run_free(&r);
        }
    }

    /* options; `must` is a text the message must contain */
    char noplace[] = "/nonexistent-flexid-dir/x.svg", pdf[160], noext[160];
    tmp_path(pdf, sizeof pdf, "x.pdf");
    tmp_path(noext, sizeof noext, "x");
    static const char *const B[] = {"bode", "--at", "0,60,60", "--input", "tau1", "--format", "csv"};
#define BODE B[0], B[1], B[2], B[3], B[4], B[5], B[6]
    struct {
        const char *args[16];
        const char *must;
    } CASES[] = {
        {{BODE, "--output", "nosuch"}, "nosuch"},
        {{BODE, "--output", "th1,elbow.q"}, "elbow.q"},
        {{BODE, "--output", "nobody.at"}, "nobody.at"},
        {{"bode", "--at", "0,60,60", "--input", "tau4", "--output", "th1"}, "tau4"},
        {{"bode", "--at", "0,60,60", "--input", "tau0", "--output", "th1"}, "tau0"},
        {{"bode", "--at", "0,60,60", "--input", "x", "--output", "th1"}, "--input"},
        {{BODE, "--output", "th1", "--plot", noplace}, noplace},
        {{BODE, "--output", "th1", "--plot", pdf}, pdf},
        {{BODE, "--output", "th1", "--plot", noext}, noext},
        {{BODE, "--output", "th1", "--zeta", "-1"}, "--zeta"},
        {{BODE, "--output", "th1", "--points", "1"}, "--points"},
        {{BODE, "--output", "th1", "--from", "5", "--to", "1"}, "--from"},
        {{"bode", "--input", "tau1", "--output", "th1"}, "--at"},
        {{"simulate", "--sweep", "--at", "0,60,60", "--input", "tau4", "--output", "th1"}, "tau4"},
        {{"simulate", "--sweep", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--zeta",
          "-1"},
         "--zeta"},
        {{"map", "--th2", "10:170", "--th3", "-150:150:20"}, "--th2"},
        {{"map", "--th2", "a:b:c", "--th3", "-150:150:20"}, "--th2"},
        {{"map", "--th2", "10:170:0", "--th3", "-150:150:20"}, "--th2"},
        {{"map", "--th2", "10:170:20:4", "--th3", "-150:150:20"}, "--th2"},
        {{"map", "--th2", "10:170:20", "--th3", "-150:150:x"}, "--th3"},
        {{"sweep", "--from", "0,60,60", "--to", "0,45,90", "--steps", "1"}, "--steps"},
    };
#undef BODE
    for (size_t i = 0; i < sizeof CASES / sizeof CASES[0]; i++) {
        run_lists(&r, CASES[i].args, NULL);
        set_ctx("%.480s", r.cmd);
        CHECK_EXIT(&r, 2);
        EXPECT(strstr(r.err, CASES[i].must) != NULL, "stderr does not mention %s: \"%s\"",
               CASES[i].must, r.err);
        EXPECT(r.out_len == 0, "data on stdout despite the error:\n%.300s", r.out);
        run_free(&r);
    }
    EXPECT(file_size(pdf) < 0 && file_size(noext) < 0, "a refused plot file was written");
    end_test();
}

/* ---------------------------------------------------------------- main */

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bode_csv_grid),
        cmocka_unit_test(test_bode_several_outputs),
        cmocka_unit_test(test_sweep_peaks_fit),
        cmocka_unit_test(test_peaks_quality),
        cmocka_unit_test(test_plots),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, harness_setup, harness_teardown);
}
