/* Black-box tests of the flexid command line: they run the real binary ($FLEXID, default
 * build/flexid, from the repository root) against the interface (docs/cli.md), docs/arm-format.md and
 * the validated numbers of the model notes (sections 5, 6 and 8) and closed forms. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli_harness.h"

/* ------------------------------------------------------------------------------------------
 * Small math of the test's own for the expected values: Newton's square root, a sine series.
 * ---------------------------------------------------------------------------------------- */

#define PI 3.14159265358979323846
#define REF_OMEGA 7.631 /* rad/s per normalized frequency unit of the reference arm */

static double sqrtd(double x)
{
    if (x <= 0)
        return 0;
    /* Newton from above decreases monotonically; stop when it no longer does. */
    double r = x > 1 ? x : 1;
    for (int i = 0; i < 400; i++) {
        double next = 0.5 * (r + x / r);
        if (next >= r)
            break;
        r = next;
    }
    return r;
}

static double sin_deg(double deg)
{
    while (deg > 180)
        deg -= 360;
    while (deg <= -180)
        deg += 360;
    double x = deg * PI / 180, term = x, sum = x;
    for (int n = 1; n < 40; n++) {
        term *= -x * x / ((2.0 * n) * (2.0 * n + 1));
        sum += term;
    }
    return sum;
}

static double cos_deg(double deg) { return sin_deg(90 - deg); }

/* ------------------------------------------------------------------------------------------
 * What a good and a bad run look like here.
 * ---------------------------------------------------------------------------------------- */

/* A good run: exit 0, something on stdout, no NaN or inf in it (test 10 rides on this). */
static int expect_ok(struct run *r, const char *what)
{
    int ok = CHECK(r, r->status == 0, "%s: exit status %d, want 0", what, r->status);
    ok &= CHECK(r, r->out_len > 0, "%s: nothing on stdout", what);
    ok &= CHECK(r, !has_nonfinite_token(r->out), "%s: NaN or inf on stdout", what);
    return ok;
}

/* Stdout of a failed run: empty, or a lone CSV header line. */
static int no_data_rows(const char *out)
{
    size_t lines = 0;
    const char *first = NULL;
    for (const char *p = out; *p;) {
        const char *e = strchr(p, '\n');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        int blank = 1;
        for (size_t i = 0; i < len; i++)
            if (p[i] != ' ' && p[i] != '\t' && p[i] != '\r')
                blank = 0;
        if (!blank) {
            lines++;
            if (!first)
                first = p;
        }
        p += len + (e ? 1 : 0);
    }
    if (lines == 0)
        return 1;
    return lines == 1 && (!strncmp(first, "config,", 7) || !strncmp(first, "body,", 5));
}

/* Bad usage or input: exit 2, a message on stderr, no data on stdout; stderr contains
 * `must` when given (e.g. "FILE:LINE:"). */
static void expect_bad(struct run *r, const char *what, const char *must)
{
    CHECK(r, r->status == 2, "%s: exit status %d, want 2", what, r->status);
    CHECK(r, !only_blank(r->err), "%s: no message on stderr", what);
    CHECK(r, no_data_rows(r->out), "%s: data rows on stdout for bad input", what);
    if (must)
        CHECK(r, strstr(r->err, must) != NULL, "%s: stderr does not contain \"%s\"", what, must);
}

/* ------------------------------------------------------------------------------------------
 * CSV output and the mode rows of freq and sweep.
 * ---------------------------------------------------------------------------------------- */

/* The rows of stdout split at every comma, trailing blanks and CR dropped, blank lines skipped:
 * a plain CSV (no quotes, no comment lines) is what these commands must print. */
static void csv_parse_plain(struct csv *c, const char *text)
{
    c->n = 0;
    c->rows = NULL;
    size_t cap = 0;
    for (const char *p = text; *p;) {
        const char *e = strchr(p, '\n');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        const char *next = p + len + (e ? 1 : 0);
        while (len && (p[len - 1] == '\r' || p[len - 1] == ' '))
            len--;
        if (len) {
            if (c->n == cap) {
                cap = cap ? 2 * cap : 64;
                c->rows = realloc(c->rows, cap * sizeof *c->rows);
            }
            struct csv_row *row = &c->rows[c->n++];
            row->n = 1;
            for (size_t i = 0; i < len; i++)
                row->n += p[i] == ',';
            row->f = calloc(row->n, sizeof *row->f);
            size_t k = 0, start = 0;
            for (size_t i = 0; i <= len; i++) {
                if (i == len || p[i] == ',') {
                    row->f[k] = malloc(i - start + 1);
                    memcpy(row->f[k], p + start, i - start);
                    row->f[k][i - start] = '\0';
                    k++;
                    start = i + 1;
                }
            }
        }
        p = next;
    }
}

/* The header starts with these columns (more may follow, the interface allows columns at the end). */
static int header_starts(const struct csv *c, const char *const *cols)
{
    if (c->n == 0)
        return 0;
    size_t k = 0;
    for (; cols[k]; k++)
        if (k >= c->rows[0].n || strcmp(c->rows[0].f[k], cols[k]))
            return 0;
    return 1;
}

static const char *const FREQ_COLS[] = {"config", "theta1_deg", "theta2_deg", "theta3_deg",
                                        "mode",   "family",     "freq",       NULL};
static const char *const KIN_COLS[] = {"body", "x",  "y",  "z",  "xx", "xy", "xz",
                                       "yx",   "yy", "yz", "zx", "zy", "zz", NULL};

struct mode {
    char key[200];    /* config and angle fields as printed: the rows of one configuration */
    char config[64];
    double th[3];     /* theta1..3_deg, when has_th */
    int has_th;
    long mode;
    char family;
    double freq;
    long track;       /* sweep only */
};

struct modes {
    size_t n;
    struct mode *m;
};

enum { STD_HEADER = 1, WANT_TRACK = 2 };

/* Parses freq/sweep CSV from stdout into rows; every problem is a failed check. */
static int parse_modes(struct run *r, struct modes *ms, unsigned flags)
{
    struct csv c;
    csv_parse_plain(&c, r->out);
    ms->n = 0;
    ms->m = NULL;
    int ok = CHECK(r, c.n >= 2, "expected a CSV header and data rows on stdout");
    if (!ok)
        goto done;
    if (flags & STD_HEADER)
        ok &= CHECK(r, header_starts(&c, FREQ_COLS),
                    "header does not start with config,theta1_deg,theta2_deg,theta3_deg,"
                    "mode,family,freq");
    long cc = csv_col(&c, "config"), cm = csv_col(&c, "mode"), cf = csv_col(&c, "family");
    long cq = csv_col(&c, "freq"), ck = csv_col(&c, "track");
    long ct[3] = {csv_col(&c, "theta1_deg"), csv_col(&c, "theta2_deg"), csv_col(&c, "theta3_deg")};
    ok &= CHECK(r, cc >= 0 && cm >= 0 && cf >= 0 && cq >= 0,
                "header lacks one of config, mode, family, freq");
    if (flags & WANT_TRACK) {
        ok &= CHECK(r, ck >= 0 && (size_t)ck == c.rows[0].n - 1,
                    "sweep header: track must be the last column");
        struct run f;   /* the header of `flexid freq`, then track */
        char fh[512], sh[512];
        flexid(&f, "freq", "--at", "0,90,0", "--format", "csv", NULL);
        first_line(f.out ? f.out : "", fh, sizeof fh - 8);
        strcat(fh, ",track");
        first_line(r->out, sh, sizeof sh);
        ok &= CHECK(r, f.status == 0 && !strcmp(fh, sh),
                    "sweep header must be the freq header plus track: %s", fh);
        run_free(&f);
    }
    if (!ok)
        goto done;
    ms->m = calloc(c.n, sizeof *ms->m);
    for (size_t i = 1; i < c.n; i++) {
        const struct csv_row *row = &c.rows[i];
        if (!CHECK(r, row->n == c.rows[0].n, "data row %zu has %zu fields, the header %zu", i,
                   row->n, c.rows[0].n)) {
            ok = 0;
            continue;
        }
        struct mode *m = &ms->m[ms->n];
        snprintf(m->config, sizeof m->config, "%s", row->f[cc]);
        snprintf(m->key, sizeof m->key, "%s|%s|%s|%s", row->f[cc],
                 ct[0] >= 0 ? row->f[ct[0]] : "", ct[1] >= 0 ? row->f[ct[1]] : "",
                 ct[2] >= 0 ? row->f[ct[2]] : "");
        m->has_th = ct[0] >= 0 && ct[1] >= 0 && ct[2] >= 0;
        for (int j = 0; j < 3 && m->has_th; j++)
            m->has_th = parse_num(row->f[ct[j]], &m->th[j]);
        int row_ok = CHECK(r, parse_long(row->f[cm], &m->mode),
                           "data row %zu: mode \"%s\" is not an integer", i, row->f[cm]);
        row_ok &= CHECK(r, (!strcmp(row->f[cf], "t") || !strcmp(row->f[cf], "r")),
                        "data row %zu: family \"%s\" is neither t nor r", i, row->f[cf]);
        m->family = row->f[cf][0];
        row_ok &= CHECK(r, parse_num(row->f[cq], &m->freq),
                        "data row %zu: freq \"%s\" is not a finite number", i, row->f[cq]);
        if (flags & WANT_TRACK)
            row_ok &= CHECK(r, parse_long(row->f[ck], &m->track),
                            "data row %zu: track \"%s\" is not an integer", i, row->f[ck]);
        if (row_ok)
            ms->n++;
        else
            ok = 0;
    }
done:
    csv_free(&c);
    return ok;
}

static void modes_free(struct modes *ms)
{
    free(ms->m);
    ms->m = NULL;
    ms->n = 0;
}

/* End (exclusive) of the block of rows of one configuration that starts at row start. */
static size_t block_end(const struct modes *ms, size_t start)
{
    size_t e = start;
    while (e < ms->n && !strcmp(ms->m[e].key, ms->m[start].key))
        e++;
    return e;
}

static size_t count_blocks(const struct modes *ms)
{
    size_t n = 0;
    for (size_t s = 0; s < ms->n; s = block_end(ms, s))
        n++;
    return n;
}

static int by_mode(const void *a, const void *b)
{
    const struct mode *x = a, *y = b;
    return (x->mode > y->mode) - (x->mode < y->mode);
}

static void describe(const struct mode *s, size_t n, char *out, size_t cap)
{
    size_t used = 0;
    out[0] = '\0';
    for (size_t i = 0; i < n && used + 1 < cap; i++) {
        int w = snprintf(out + used, cap - used, "%s%.6g %c", i ? ", " : "", s[i].freq, s[i].family);
        if (w < 0)
            break;
        used += (size_t)w;
    }
}

struct flexmode {
    double f;
    char fam;          /* 't', 'r', or 0 for either */
};

struct expect {
    double th[3];      /* printed angles, when check_th */
    int check_th;
    int nzero;         /* rows with freq exactly 0; -1: do not check */
    int nzero_t;       /* of those, tangential; -1: do not check */
    size_t nflex;      /* nonzero modes, in ascending order */
    struct flexmode flex[12];
    double rel, abs;   /* tolerance on the nonzero frequencies */
};

/* One configuration's rows against what they should be (rows in any order). */
static void check_block(struct run *r, const char *label, const struct mode *rows, size_t n,
                        const struct expect *e)
{
    if (!CHECK(r, n > 0, "%s: no rows", label))
        return;
    struct mode *s = malloc(n * sizeof *s);
    memcpy(s, rows, n * sizeof *s);
    qsort(s, n, sizeof *s, by_mode);
    char got[1024];
    describe(s, n, got, sizeof got);

    for (size_t i = 0; i < n; i++)
        if (!CHECK(r, s[i].mode == (long)i + 1, "%s: mode numbers are not 1..%zu (got %ld)", label,
                   n, s[i].mode))
            break;
    for (size_t i = 1; i < n; i++)
        if (!CHECK(r, s[i].freq >= s[i - 1].freq, "%s: mode %ld (%.8g) is below mode %ld (%.8g); "
                   "modes count in ascending frequency", label, s[i].mode, s[i].freq,
                   s[i - 1].mode, s[i - 1].freq))
            break;
    if (e->check_th) {
        for (size_t i = 0; i < n; i++) {
            int ok = s[i].has_th;
            for (int j = 0; j < 3 && ok; j++)
                ok = near(s[i].th[j], e->th[j], 1e-6, 1e-6);
            if (!CHECK(r, ok, "%s: printed angles of mode %ld are not %g,%g,%g", label, s[i].mode,
                       e->th[0], e->th[1], e->th[2]))
                break;
        }
    }
    int nzero = 0, nzero_t = 0;
    size_t nflex = 0;
    for (size_t i = 0; i < n; i++) {
        if (s[i].freq == 0) {
            nzero++;
            nzero_t += s[i].family == 't';
        }
    }
    if (e->nzero >= 0)
        CHECK(r, nzero == e->nzero, "%s: %d rigid (exactly zero) modes, want %d; got %s", label,
              nzero, e->nzero, got);
    if (e->nzero_t >= 0)
        CHECK(r, nzero_t == e->nzero_t, "%s: %d tangential rigid modes, want %d; got %s", label,
              nzero_t, e->nzero_t, got);
    for (size_t i = 0; i < n; i++) {
        if (s[i].freq == 0)
            continue;
        if (nflex < e->nflex) {
            const struct flexmode *w = &e->flex[nflex];
            CHECK(r, near(s[i].freq, w->f, e->rel, e->abs),
                  "%s: flexible mode %zu (mode %ld): freq %.8g, want %.8g (tolerance %g rel)",
                  label, nflex + 1, s[i].mode, s[i].freq, w->f, e->rel);
            if (w->fam)
                CHECK(r, s[i].family == w->fam, "%s: flexible mode %zu (%.6g): family %c, want %c",
                      label, nflex + 1, s[i].freq, s[i].family, w->fam);
        }
        nflex++;
    }
    CHECK(r, nflex == e->nflex, "%s: %zu nonzero modes, want %zu; got %s", label, nflex, e->nflex,
          got);
    free(s);
}

/* A freq run that prints one configuration, checked against an expectation. */
struct freq_case {
    const char *name;
    const char *args[16];  /* after the binary, NULL-terminated */
    const char *config;    /* expected config column, NULL: do not check */
    unsigned flags;        /* STD_HEADER ... */
    struct expect e;
    int undeflected;       /* run with --arm LEGACY_ARM (gravity linearize=undeflected) */
};

/* The reference arm with the legacy linearization of gravity at the undeflected pose. */
static const char LEGACY_ARM[] =
    "param j1 0.01342\nparam j2 0.03728\nparam j3 0.01342\nparam m 0.3846\nparam l 1.0\n"
    "param k 1.0\nparam kt 0.75\nparam jtip 0\nparam kt3 1\nparam g 0\nparam omega 7.631\n"
    "omega omega\ngravity g linearize=undeflected\n"
    "joint th1 axis=z inertia=j1\nrigid z=1\njoint th2 axis=y offset=-90 inertia=j2\n"
    "flex 2 length=l kb=k kt=kt\nbody elbow mass=m\njoint th3 axis=y inertia=j3\n"
    "flex 3 length=1 kb=1 kt=kt3\nbody tip mass=1 iyy=jtip izz=jtip\n";

/* Data runs ask for CSV explicitly; whether CSV is also the default is a test of its own. */
static const char *const AS_CSV[] = {"--format", "csv", NULL};

static void run_freq_case(const struct freq_case *fc)
{
    struct run r;
    struct modes ms;
    char legacy[4096];
    const char *args[24];
    size_t na = 0;
    if (fc->undeflected) {
        tmp_text(legacy, sizeof legacy, "legacy-gravity.arm", LEGACY_ARM);
        args[na++] = fc->args[0];
        args[na++] = "--arm";
        args[na++] = legacy;
    }
    for (size_t i = fc->undeflected ? 1 : 0; fc->args[i]; i++)
        args[na++] = fc->args[i];
    args[na] = NULL;
    run_lists(&r, args, AS_CSV);
    if (expect_ok(&r, fc->name) && parse_modes(&r, &ms, fc->flags)) {
        CHECK(&r, block_end(&ms, 0) == ms.n, "%s: rows of more than one configuration", fc->name);
        for (size_t i = 0; fc->config && i < ms.n; i++)
            if (!CHECK(&r, !strcmp(ms.m[i].config, fc->config), "%s: config \"%s\", want \"%s\"",
                       fc->name, ms.m[i].config, fc->config))
                break;
        check_block(&r, fc->name, ms.m, ms.n, &fc->e);
        modes_free(&ms);
    }
    run_free(&r);
}

#define T(f) {f, 't'}
#define R(f) {f, 'r'}

/* Model notes section 5: three rigid modes (one t, two r) and four flexible ones. */
#define NOTES_90_0 {T(3.9772), R(8.2485), R(13.7494), T(16.6444)}
#define NOTES_60_60 {T(2.7903), R(8.2526), R(12.7282), T(13.2890)}
#define NOTES_45_90 {T(2.3564), R(8.2651), T(11.7701), R(12.5723)}
#define NOTES_30_120 {T(2.1409), R(8.2972), T(10.0404), R(12.5194)}
#define NOTES_15_150 {T(2.0242), T(7.1420), R(8.3851), R(12.5271)}
#define NOTES_ROW(th2, th3, list)                                                                  \
    {.th = {0, th2, th3}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 4, .flex = list,       \
     .rel = 1e-4, .abs = 0}

static const struct freq_case notes_table[] = {
    {.name = "notes 5: th 0,90,0", .args = {"freq", "--at", "0,90,0", NULL}, .config = "at",
     .flags = STD_HEADER, .e = NOTES_ROW(90, 0, NOTES_90_0)},
    {.name = "notes 5: th 0,60,60", .args = {"freq", "--at", "0,60,60", NULL}, .config = "at",
     .flags = STD_HEADER, .e = NOTES_ROW(60, 60, NOTES_60_60)},
    {.name = "notes 5: th 0,45,90", .args = {"freq", "--at", "0,45,90", NULL}, .config = "at",
     .flags = STD_HEADER, .e = NOTES_ROW(45, 90, NOTES_45_90)},
    {.name = "notes 5: th 0,30,120", .args = {"freq", "--at", "0,30,120", NULL}, .config = "at",
     .flags = STD_HEADER, .e = NOTES_ROW(30, 120, NOTES_30_120)},
    {.name = "notes 5: th 0,15,150", .args = {"freq", "--at", "0,15,150", NULL}, .config = "at",
     .flags = STD_HEADER, .e = NOTES_ROW(15, 150, NOTES_15_150)},
    /* Without gravity th1 is a symmetry: the same numbers at any th1. */
    {.name = "notes 5 at th1=37.5: th 37.5,60,60", .args = {"freq", "--at", "37.5,60,60", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {37.5, 60, 60}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 4,
           .flex = NOTES_60_60, .rel = 1e-4}},
    {.name = "notes 5 at th1=-120: th -120,90,0", .args = {"freq", "--at", "-120,90,0", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {-120, 90, 0}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 4,
           .flex = NOTES_90_0, .rel = 1e-4}},
    /* Explicit defaults change nothing. */
    {.name = "notes 5 with explicit defaults (--unit norm --set k=1)",
     .args = {"freq", "--at", "0,45,90", "--unit", "norm", "--set", "k=1", NULL},
     .config = "at", .flags = STD_HEADER, .e = NOTES_ROW(45, 90, NOTES_45_90)},
};

/* Model notes sections 6 (tip inertia) and 8 (gravity). */
#define JTIP_FREE {T(2.6592), R(8.1664), R(10.7905), T(13.1488), T(13.4248), R(15.9536)}
#define JTIP_LOCKED {R(0.6704), T(2.6592), R(3.0909), T(13.1488), T(13.4248), R(13.5914)}

static const struct freq_case notes_extras[] = {
    {.name = "notes 6: --set jtip=0.02 at 0,60,60",
     .args = {"freq", "--at", "0,60,60", "--set", "jtip=0.02", NULL}, .config = "at",
     .flags = STD_HEADER,
     .e = {.th = {0, 60, 60}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 6,
           .flex = JTIP_FREE, .rel = 1e-4}},
    {.name = "notes 6: --set jtip=0.02 --lock 2,3 at 0,60,60",
     .args = {"freq", "--at", "0,60,60", "--set", "jtip=0.02", "--lock", "2,3", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 60, 60}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 6,
           .flex = JTIP_LOCKED, .rel = 1e-4}},
    /* the legacy linearization at the undeflected pose, with the numbers it always gave */
    {.name = "legacy gravity: --set g=0.3 --lock 2,3 at 0,56.27,62.20",
     .args = {"freq", "--at", "0,56.27,62.20", "--set", "g=0.3", "--lock", "2,3", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 56.27, 62.20}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 4,
           .flex = {R(0.6983), T(2.9799), R(3.0590), T(12.7666)}, .rel = 1e-4}, .undeflected = 1},
    {.name = "legacy gravity: --set g=0.3 --lock 2,3 at 0,90,0",
     .args = {"freq", "--at", "0,90,0", "--set", "g=0.3", "--lock", "2,3", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 90, 0}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 4,
           .flex = {R(0.6011), T(3.9387), R(6.0837), T(16.6106)}, .rel = 1e-4}, .undeflected = 1},
    {.name = "legacy gravity, lock given as 3,2 and --set twice",
     .args = {"freq", "--set", "g=0.1", "--at", "0,90,0", "--set", "g=0.3", "--lock", "3,2", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 90, 0}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 4,
           .flex = {R(0.6011), T(3.9387), R(6.0837), T(16.6106)}, .rel = 1e-4}, .undeflected = 1},
    /* notes 8: linearized at the static equilibrium (the default); the sag gives the tip's motion
     * along link 3 inertia, one very high mode more */
    {.name = "notes 8: --set g=0.3 --lock 2,3 at 0,56.27,62.20",
     .args = {"freq", "--at", "0,56.27,62.20", "--set", "g=0.3", "--lock", "2,3", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 56.27, 62.20}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 5,
           .flex = {R(0.8660), T(2.6009), R(2.6126), T(14.2217), R(71.7993)}, .rel = 1e-4}},
    {.name = "notes 8: --set g=0.3 --lock 2,3 at 0,90,0",
     .args = {"freq", "--at", "0,90,0", "--set", "g=0.3", "--lock", "2,3", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 90, 0}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 5,
           .flex = {R(0.6723), T(3.7542), R(4.9123), T(16.5301), R(35.1636)}, .rel = 1e-4}},
    {.name = "notes 8, lock given as 3,2 and --set twice",
     .args = {"freq", "--set", "g=0.1", "--at", "0,90,0", "--set", "g=0.3", "--lock", "3,2", NULL},
     .config = "at", .flags = STD_HEADER,
     .e = {.th = {0, 90, 0}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 5,
           .flex = {R(0.6723), T(3.7542), R(4.9123), T(16.5301), R(35.1636)}, .rel = 1e-4}},
};

/* ------------------------------------------------------------------------------------------
 * Tests.
 * ---------------------------------------------------------------------------------------- */

static void test_help(void **state)
{
    (void)state;
    struct run r;
    flexid(&r, "--help", NULL);
    CHECK(&r, r.status == 0, "flexid --help: exit status %d, want 0", r.status);
    CHECK(&r, !only_blank(r.out), "flexid --help: no usage on stdout");
    CHECK(&r, strstr(r.out, "freq") != NULL, "flexid --help: usage does not mention freq");
    run_free(&r);

    flexid(&r, "freq", "--help", NULL);
    CHECK(&r, r.status == 0, "flexid freq --help: exit status %d, want 0", r.status);
    CHECK(&r, strstr(r.out, "--at") != NULL, "flexid freq --help: usage on stdout lacks --at");
    run_free(&r);

    flexid(&r, NULL);
    expect_bad(&r, "flexid without a command (bad usage)", NULL);
    run_free(&r);
    end_test();
}

/* 1. freq --at for each row of the notes' section 5 table. */
static void test_freq_notes_table(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof notes_table / sizeof notes_table[0]; i++)
        run_freq_case(&notes_table[i]);
    end_test();
}

/* 2. Tip inertia (notes 6) and gravity (notes 8); gravity without locks gives a negative freq. */
static void test_freq_tip_inertia_gravity(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof notes_extras / sizeof notes_extras[0]; i++)
        run_freq_case(&notes_extras[i]);

    /* Free shoulder, arm held up: an inverted pendulum, so at least one unstable mode,
     * printed as minus its growth rate; joint 1 stays a rigid mode (gravity is along its axis).
     * Linearized at the undeflected pose (legacy) 7 modes, at the equilibrium 8. */
    struct run r;
    struct modes ms;
    char legacy[4096];
    tmp_text(legacy, sizeof legacy, "legacy-gravity.arm", LEGACY_ARM);
    for (int pose = 0; pose < 2; pose++) {
        const char *what = pose ? "g=0.3 unlocked at 0,60,60, equilibrium" : "g=0.3 unlocked at 0,60,60, legacy";
        size_t want = pose ? 8 : 7;
        if (pose)
            flexid(&r, "freq", "--at", "0,60,60", "--set", "g=0.3", "--format", "csv", NULL);
        else
            flexid(&r, "freq", "--arm", legacy, "--at", "0,60,60", "--set", "g=0.3", "--format", "csv", NULL);
        if (expect_ok(&r, what) && parse_modes(&r, &ms, STD_HEADER)) {
            size_t neg = 0, zero = 0, zero_t = 0;
            for (size_t i = 0; i < ms.n; i++) {
                neg += ms.m[i].freq < 0;
                zero += ms.m[i].freq == 0;
                zero_t += ms.m[i].freq == 0 && ms.m[i].family == 't';
            }
            CHECK(&r, ms.n == want, "%s: %zu modes, want %zu", what, ms.n, want);
            CHECK(&r, neg >= 1, "%s: no negative (unstable) frequency", what);
            CHECK(&r, zero == 1 && zero_t == 1, "%s: %zu zero modes (%zu t), want one t (joint 1)",
                  what, zero, zero_t);
            qsort(ms.m, ms.n, sizeof *ms.m, by_mode);
            for (size_t i = 0; i < ms.n; i++)
                if (!CHECK(&r, ms.m[i].mode == (long)i + 1 && (i == 0 || ms.m[i].freq >= ms.m[i - 1].freq),
                           "%s: modes not numbered 1..n in ascending frequency", what))
                    break;
            modes_free(&ms);
        }
        run_free(&r);
    }
    end_test();
}

/* Runs freq --at th with extra arguments and returns the parsed rows. */
static int freq_rows(struct run *r, struct modes *ms, const char *what, const char *const *args)
{
    run_lists(r, args, AS_CSV);
    if (!expect_ok(r, what))
        return 0;
    if (!parse_modes(r, ms, STD_HEADER)) {
        modes_free(ms);
        return 0;
    }
    qsort(ms->m, ms->n, sizeof *ms->m, by_mode);
    return 1;
}

/* 3b. The tangential share of each mode's energy is the CSV's last column: 0..1, the family t
 * from 0.5 up; 0 or 1 where the families split exactly (the reference arm), strictly between
 * for an arm whose elbow axis is tilted. */
static void test_freq_tshare(void **state)
{
    (void)state;
    static const char tilted[] =
        "joint th1 axis=z inertia=0.01342\nrigid z=1\njoint th2 axis=y offset=-90 inertia=0.03728\n"
        "flex 2 length=1 kb=1 kt=0.75\nbody elbow mass=0.3846\nrotate axis=x angle=20\n"
        "joint th3 axis=y inertia=0.01342\nflex 3 length=1 kb=1 kt=1\nbody tip mass=1\n";
    char path[4096];
    tmp_text(path, sizeof path, "tilted-elbow.arm", tilted);
    for (int arm = 0; arm < 2; arm++) {
        struct run r;
        const char *what = arm ? "freq on a tilted elbow" : "freq on the reference arm";
        if (arm)
            flexid(&r, "freq", "--arm", path, "--at", "0,60,60", "--format", "csv", NULL);
        else
            flexid(&r, "freq", "--at", "0,60,60", "--format", "csv", NULL);
        if (expect_ok(&r, what)) {
            struct csv c;
            csv_parse(&c, r.out);
            long cs = csv_col(&c, "tshare"), cf = csv_col(&c, "family"), cq = csv_col(&c, "freq");
            CHECK(&r, c.n > 1 && cs >= 0 && (size_t)cs == c.rows[0].n - 1, "%s: tshare is not the last column", what);
            size_t mixed = 0;
            for (size_t i = 1; cs >= 0 && i < c.n; i++) {
                double s, f;
                int ok = parse_num(csv_get(&c, i, cs), &s) && parse_num(csv_get(&c, i, cq), &f);
                CHECK(&r, ok && s >= 0 && s <= 1, "%s: row %zu tshare \"%s\"", what, i, csv_get(&c, i, cs));
                if (!ok) continue;
                CHECK(&r, csv_get(&c, i, cf)[0] == (s >= 0.5 ? 't' : 'r'), "%s: row %zu family against tshare %g", what, i, s);
                if (!arm) CHECK(&r, s == 0 || s == 1, "%s: row %zu tshare %g, want 0 or 1", what, i, s);
                mixed += f != 0 && s > 1e-3 && s < 1 - 1e-3;
            }
            if (arm) CHECK(&r, mixed > 0, "%s: no flexible mode shares its energy between the families", what);
            csv_free(&c);
        }
        run_free(&r);
    }
    end_test();
}

/* 3. --unit hz and rad/s scale the normalized frequencies by omega (and 1/2pi). */
static void test_freq_units(void **state)
{
    (void)state;
    static const struct {
        const char *name;
        const char *args[12];
        double scale;
    } units[] = {
        {"--unit hz", {"freq", "--at", "0,60,60", "--unit", "hz", NULL}, REF_OMEGA / (2 * PI)},
        {"--unit rad/s", {"freq", "--at", "0,60,60", "--unit", "rad/s", NULL}, REF_OMEGA},
        {"--unit norm", {"freq", "--at", "0,60,60", "--unit", "norm", NULL}, 1},
        {"--set omega=10 --unit rad/s",
         {"freq", "--at", "0,60,60", "--set", "omega=10", "--unit", "rad/s", NULL}, 10},
        {"--set omega=10 --unit hz",
         {"freq", "--set", "omega=10", "--at", "0,60,60", "--unit", "hz", NULL}, 10 / (2 * PI)},
        {"--set omega=10 (norm stays norm)", {"freq", "--set", "omega=10", "--at", "0,60,60", NULL}, 1},
        {"--unit hz --lock 2,3 --set jtip=0.02",
         {"freq", "--at", "0,60,60", "--unit", "hz", "--lock", "2,3", "--set", "jtip=0.02", NULL},
         -1 /* compared with its own norm run below */},
    };
    struct run base;
    struct modes bm;
    static const char *const base_args[] = {"freq", "--at", "0,60,60", NULL};
    if (!freq_rows(&base, &bm, "norm at 0,60,60", base_args)) {
        run_free(&base);
        end_test();
        return;
    }
    for (size_t u = 0; u < sizeof units / sizeof units[0]; u++) {
        struct run r, lb;
        struct modes ms, lm = {0, NULL};
        const struct modes *ref = &bm;
        double scale = units[u].scale;
        memset(&lb, 0, sizeof lb);
        if (scale < 0) {
            static const char *const locked[] = {"freq", "--at", "0,60,60", "--lock", "2,3", "--set",
                                                 "jtip=0.02", NULL};
            if (!freq_rows(&lb, &lm, "norm --lock 2,3 --set jtip=0.02", locked)) {
                run_free(&lb);
                continue;
            }
            ref = &lm;
            scale = REF_OMEGA / (2 * PI);
        }
        if (freq_rows(&r, &ms, units[u].name, units[u].args)) {
            CHECK(&r, ms.n == ref->n, "%s: %zu modes, the norm run %zu", units[u].name, ms.n,
                  ref->n);
            for (size_t i = 0; i < ms.n && i < ref->n; i++) {
                double want = ref->m[i].freq * scale;
                if (ref->m[i].freq == 0)
                    CHECK(&r, ms.m[i].freq == 0, "%s: rigid mode %ld prints %.8g, want 0",
                          units[u].name, ms.m[i].mode, ms.m[i].freq);
                else
                    CHECK(&r, near(ms.m[i].freq, want, 2e-5, 0),
                          "%s: mode %ld: %.8g, want %.8g (= %.8g norm x %.8g)", units[u].name,
                          ms.m[i].mode, ms.m[i].freq, want, ref->m[i].freq, scale);
                CHECK(&r, ms.m[i].family == ref->m[i].family, "%s: mode %ld family %c, norm %c",
                      units[u].name, ms.m[i].mode, ms.m[i].family, ref->m[i].family);
            }
            modes_free(&ms);
        }
        run_free(&r);
        modes_free(&lm);
        run_free(&lb);
    }
    modes_free(&bm);
    run_free(&base);
    end_test();
}

/* All numbers found in a text. */
static size_t numbers_in(const char *s, double *v, size_t cap)
{
    size_t n = 0;
    while (*s && n < cap) {
        if ((*s >= '0' && *s <= '9') || ((*s == '-' || *s == '.') && s[1] >= '0' && s[1] <= '9')) {
            char *end;
            double x = strtod(s, &end);
            if (end > s) {
                v[n++] = x;
                s = end;
                continue;
            }
        }
        s++;
    }
    return n;
}

/* 3. --format table: human-readable, not the CSV, and it shows the frequencies. */
static void test_freq_table_format(void **state)
{
    (void)state;
    static const double want[] = {2.7903, 8.2526, 12.7282, 13.2890};
    struct run r;
    flexid(&r, "freq", "--at", "0,60,60", "--format", "table", NULL);
    if (expect_ok(&r, "--format table")) {
        CHECK(&r, strstr(r.out, "config,theta1_deg") == NULL, "--format table prints the CSV header");
        size_t commas_max = 0;
        for (const char *p = r.out; *p;) {
            size_t commas = 0;
            while (*p && *p != '\n')
                commas += *p++ == ',';
            if (*p)
                p++;
            if (commas > commas_max)
                commas_max = commas;
        }
        CHECK(&r, commas_max < 6, "--format table: a line with %zu commas looks like CSV", commas_max);
        double v[512];
        size_t n = numbers_in(r.out, v, 512);
        for (size_t k = 0; k < sizeof want / sizeof want[0]; k++) {
            int found = 0;
            for (size_t i = 0; i < n && !found; i++)
                found = near(v[i], want[k], 0, 0.0051);
            CHECK(&r, found, "--format table: frequency %.4f not found in the table", want[k]);
        }
    }
    run_free(&r);
    end_test();
}

/* The issue asks for a readable default table: freq without --format prints what
 * --format table prints (the CSV is asked for by name). */
static void test_freq_default_format_is_table(void **state)
{
    (void)state;
    struct run a, b;
    flexid(&a, "freq", "--at", "0,60,60", NULL);
    flexid(&b, "freq", "--at", "0,60,60", "--format", "table", NULL);
    if (expect_ok(&a, "default format") && expect_ok(&b, "--format table"))
        CHECK(&a, a.out_len == b.out_len && !memcmp(a.out, b.out, a.out_len),
              "freq without --format does not print the table of --format table");
    run_free(&a);
    run_free(&b);
    end_test();
}

/* Checks that the blocks of a --configs run are the expected ones in order. */
struct block_expect {
    const char *config;
    struct expect e;
};

static void check_blocks(struct run *r, const char *what, const struct modes *ms,
                         const struct block_expect *be, size_t nb)
{
    size_t got = count_blocks(ms);
    CHECK(r, got == nb, "%s: %zu configuration blocks, want %zu", what, got, nb);
    size_t s = 0;
    for (size_t b = 0; b < nb && s < ms->n; b++) {
        size_t e = block_end(ms, s);
        char label[160];
        snprintf(label, sizeof label, "%s, block %zu (config %s)", what, b + 1, be[b].config);
        if (CHECK(r, !strcmp(ms->m[s].config, be[b].config),
                  "%s: block %zu has config \"%s\", want \"%s\" (file order)", what, b + 1,
                  ms->m[s].config, be[b].config))
            check_block(r, label, ms->m + s, e - s, &be[b].e);
        s = e;
    }
}

/* 4. --configs: comment lines, CRLF, a lock column, blocks in file order. */
static void test_configs_file(void **state)
{
    (void)state;
    static const char text[] =
        "config,theta1_deg,theta2_deg,theta3_deg\n"
        "# docs/model.md table rows, deliberately not in table order\n"
        "c45,0,45,90\n"
        "c90,0,90,0\n"
        "# a comment between rows\n"
        "c15,20,15,150\n"
        "c60,-30,60,60\n";
    static const struct block_expect blocks[] = {
        {"c45", NOTES_ROW(45, 90, NOTES_45_90)},
        {"c90", NOTES_ROW(90, 0, NOTES_90_0)},
        {"c15", {.th = {20, 15, 150}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 4,
                 .flex = NOTES_15_150, .rel = 1e-4}},
        {"c60", {.th = {-30, 60, 60}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 4,
                 .flex = NOTES_60_60, .rel = 1e-4}},
    };
    char lf[256], crlf[256];
    tmp_text(lf, sizeof lf, "configs-lf.csv", text);
    char *t2 = to_crlf(text);
    tmp_text(crlf, sizeof crlf, "configs-crlf.csv", t2);
    free(t2);

    struct run a, b;
    struct modes ms;
    flexid(&a, "freq", "--configs", lf, "--format", "csv", NULL);
    if (expect_ok(&a, "--configs (LF)") && parse_modes(&a, &ms, STD_HEADER)) {
        check_blocks(&a, "--configs (LF)", &ms, blocks, 4);
        modes_free(&ms);
    }
    flexid(&b, "freq", "--configs", crlf, "--format", "csv", NULL);
    if (expect_ok(&b, "--configs (CRLF)") && parse_modes(&b, &ms, STD_HEADER)) {
        check_blocks(&b, "--configs (CRLF)", &ms, blocks, 4);
        modes_free(&ms);
        CHECK(&b, a.status == 0 && a.out_len == b.out_len && !memcmp(a.out, b.out, a.out_len),
              "--configs: the CRLF file gives other output than the LF file");
    }
    run_free(&a);
    run_free(&b);

    /* A lock column (joint numbers separated by spaces; empty = none), with the tip inertia
     * of notes section 6 for every row. */
    static const char locks[] =
        "config,theta1_deg,theta2_deg,theta3_deg,lock\n"
        "# notes section 6: the same configuration free and with joints 2 and 3 locked\n"
        "free,0,60,60,\n"
        "locked,0,60,60,2 3\n"
        "free_again,10,60,60,\n";
    static const struct block_expect lock_blocks[] = {
        {"free", {.th = {0, 60, 60}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 6,
                  .flex = JTIP_FREE, .rel = 1e-4}},
        {"locked", {.th = {0, 60, 60}, .check_th = 1, .nzero = 1, .nzero_t = 1, .nflex = 6,
                    .flex = JTIP_LOCKED, .rel = 1e-4}},
        {"free_again", {.th = {10, 60, 60}, .check_th = 1, .nzero = 3, .nzero_t = 1, .nflex = 6,
                        .flex = JTIP_FREE, .rel = 1e-4}},
    };
    char lk[256];
    tmp_text(lk, sizeof lk, "configs-lock.csv", locks);
    flexid(&a, "freq", "--set", "jtip=0.02", "--configs", lk, "--format", "csv", NULL);
    if (expect_ok(&a, "--configs with a lock column") && parse_modes(&a, &ms, STD_HEADER)) {
        check_blocks(&a, "--configs with a lock column", &ms, lock_blocks, 3);
        modes_free(&ms);
    }
    run_free(&a);
    end_test();
}

/* Track bookkeeping of a sweep: every id keeps one family; every point has the same ids. */
static void check_tracks(struct run *r, const char *what, const struct modes *ms,
                         size_t points_want, size_t modes_per_point)
{
    long ids[64];
    char fams[64];
    int reported[64] = {0};
    size_t nid = 0, points = 0;
    long first_set[64];
    size_t first_n = 0;
    for (size_t s = 0; s < ms->n; s = block_end(ms, s), points++) {
        size_t e = block_end(ms, s);
        long set[64];
        size_t n = 0;
        CHECK(r, e - s == modes_per_point, "%s: point %zu has %zu modes, want %zu", what,
              points + 1, e - s, modes_per_point);
        for (size_t i = s; i < e && n < 64; i++) {
            long t = ms->m[i].track;
            for (size_t k = 0; k < n; k++)
                CHECK(r, set[k] != t, "%s: point %zu: track %ld used by two modes", what,
                      points + 1, t);
            set[n++] = t;
            size_t k = 0;
            while (k < nid && ids[k] != t)
                k++;
            if (k == nid && nid < 64) {
                ids[nid] = t;
                fams[nid] = ms->m[i].family;
                nid++;
            } else if (k < nid && fams[k] != ms->m[i].family && !reported[k]) {
                reported[k] = 1;
                CHECK(r, 0, "%s: track %ld changes family from %c to %c at point %zu (%s, mode "
                      "%ld, freq %.6g)", what, t, fams[k], ms->m[i].family, points + 1,
                      ms->m[i].key, ms->m[i].mode, ms->m[i].freq);
            }
        }
        /* the same set of ids at every point */
        for (size_t a = 1; a < n; a++)
            for (size_t b = a; b > 0 && set[b - 1] > set[b]; b--) {
                long x = set[b];
                set[b] = set[b - 1];
                set[b - 1] = x;
            }
        if (points == 0) {
            memcpy(first_set, set, n * sizeof *set);
            first_n = n;
        } else {
            int same = n == first_n;
            for (size_t k = 0; same && k < n; k++)
                same = set[k] == first_set[k];
            CHECK(r, same, "%s: point %zu has another set of track ids than point 1", what,
                  points + 1);
        }
    }
    CHECK(r, points == points_want, "%s: %zu points, want %zu", what, points, points_want);
}

static const struct mode *find_mode(const struct modes *ms, size_t start, size_t end, long mode)
{
    for (size_t i = start; i < end; i++)
        if (ms->m[i].mode == mode)
            return &ms->m[i];
    return NULL;
}

/* 5. sweep: tracking by shape keeps the families through the crossing of notes section 5. */
static void test_sweep_crossing(void **state)
{
    (void)state;
    const char *what = "sweep 0,60,60 -> 0,45,90, 31 steps";
    struct run r;
    struct modes ms;
    flexid(&r, "sweep", "--from", "0,60,60", "--to", "0,45,90", "--steps", "31", "--format", "csv",
           NULL);
    if (expect_ok(&r, what) && parse_modes(&r, &ms, STD_HEADER | WANT_TRACK)) {
        check_tracks(&r, what, &ms, 31, 7);
        /* the points: linear in each angle, ends included */
        size_t p = 0;
        size_t last = 0;
        for (size_t s = 0; s < ms.n; s = block_end(&ms, s), p++) {
            double want[3] = {0, 60 - 15.0 * (double)p / 30, 60 + 30.0 * (double)p / 30};
            int ok = ms.m[s].has_th;
            for (int j = 0; j < 3 && ok; j++)
                ok = near(ms.m[s].th[j], want[j], 1e-6, 1e-4);
            if (!CHECK(&r, ok, "%s: point %zu is not at 0,%g,%g", what, p + 1, want[1], want[2]))
                break;
            last = s;
        }
        size_t e0 = block_end(&ms, 0), el = block_end(&ms, last);
        struct expect start = NOTES_ROW(60, 60, NOTES_60_60), end = NOTES_ROW(45, 90, NOTES_45_90);
        check_block(&r, "sweep, first point", ms.m, e0, &start);
        if (p == 31)
            check_block(&r, "sweep, last point", ms.m + last, el - last, &end);
        /* the crossing: mode 6 (r) and mode 7 (t) at the start swap ranks at the end */
        const struct mode *s6 = find_mode(&ms, 0, e0, 6), *s7 = find_mode(&ms, 0, e0, 7);
        const struct mode *l6 = find_mode(&ms, last, el, 6), *l7 = find_mode(&ms, last, el, 7);
        if (CHECK(&r, s6 && s7 && l6 && l7 && p == 31, "%s: modes 6 and 7 missing at an end", what)) {
            CHECK(&r, s6->track == l7->track, "%s: the radial mode 6 at th3=60 (track %ld) should "
                  "be mode 7 at th3=90 (track %ld there)", what, s6->track, l7->track);
            CHECK(&r, s7->track == l6->track, "%s: the tangential mode 7 at th3=60 (track %ld) "
                  "should be mode 6 at th3=90 (track %ld there)", what, s7->track, l6->track);
        }
        modes_free(&ms);
    }
    run_free(&r);

    /* sweep over a --configs file */
    static const char text[] =
        "config,theta1_deg,theta2_deg,theta3_deg\n"
        "# three section 5 rows\n"
        "a,0,90,0\n"
        "b,0,60,60\n"
        "c,0,45,90\n";
    char path[256];
    tmp_text(path, sizeof path, "sweep-configs.csv", text);
    what = "sweep --configs";
    flexid(&r, "sweep", "--configs", path, "--format", "csv", NULL);
    if (expect_ok(&r, what) && parse_modes(&r, &ms, STD_HEADER | WANT_TRACK)) {
        check_tracks(&r, what, &ms, 3, 7);
        static const struct block_expect blocks[] = {
            {"a", NOTES_ROW(90, 0, NOTES_90_0)},
            {"b", NOTES_ROW(60, 60, NOTES_60_60)},
            {"c", NOTES_ROW(45, 90, NOTES_45_90)},
        };
        check_blocks(&r, what, &ms, blocks, 3);
        modes_free(&ms);
    }
    run_free(&r);
    end_test();
}

/* A kin run's rows: position and the three axes of each body. */
struct body_pose {
    char name[32];
    double v[12];  /* x y z, then xx xy xz, yx yy yz, zx zy zz */
};

static size_t parse_kin(struct run *r, const char *what, struct body_pose *b, size_t cap)
{
    struct csv c;
    csv_parse_plain(&c, r->out);
    size_t n = 0;
    if (CHECK(r, c.n >= 2 && header_starts(&c, KIN_COLS), "%s: header is not "
              "body,x,y,z,xx,xy,xz,yx,yy,yz,zx,zy,zz", what)) {
        for (size_t i = 1; i < c.n && n < cap; i++) {
            const struct csv_row *row = &c.rows[i];
            if (!CHECK(r, row->n == c.rows[0].n, "%s: data row %zu has %zu fields", what, i, row->n))
                continue;
            int ok = 1;
            for (size_t k = 0; k < 12 && ok; k++)
                ok = CHECK(r, parse_num(row->f[k + 1], &b[n].v[k]), "%s: row %zu column %s: \"%s\" "
                           "is not a finite number", what, i, KIN_COLS[k + 1], row->f[k + 1]);
            if (ok) {
                snprintf(b[n].name, sizeof b[n].name, "%s", row->f[0]);
                n++;
            }
        }
    }
    csv_free(&c);
    return n;
}

static const struct body_pose *find_body(const struct body_pose *b, size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++)
        if (!strcmp(b[i].name, name))
            return &b[i];
    return NULL;
}

static void check_vec(struct run *r, const char *what, const char *which, const double *got,
                      const double *want, double tol)
{
    CHECK(r, near(got[0], want[0], 0, tol) && near(got[1], want[1], 0, tol) &&
                 near(got[2], want[2], 0, tol),
          "%s: %s is (%.9g, %.9g, %.9g), want (%.9g, %.9g, %.9g)", what, which, got[0], got[1],
          got[2], want[0], want[1], want[2]);
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void check_frame(struct run *r, const char *what, const struct body_pose *b)
{
    const double *x = b->v + 3, *y = b->v + 6, *z = b->v + 9;
    double tol = 1e-5;
    CHECK(r, near(dot3(x, x), 1, 0, tol) && near(dot3(y, y), 1, 0, tol) && near(dot3(z, z), 1, 0, tol),
          "%s: %s axes are not unit vectors", what, b->name);
    CHECK(r, near(dot3(x, y), 0, 0, tol) && near(dot3(x, z), 0, 0, tol) && near(dot3(y, z), 0, 0, tol),
          "%s: %s axes are not orthogonal", what, b->name);
    double det = x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0]) +
                 x[2] * (y[0] * z[1] - y[1] * z[0]);
    CHECK(r, near(det, 1, 0, 1e-4), "%s: %s frame is not right-handed (det %.6g)", what, b->name, det);
}

/* 6. kin: body positions and frames of the reference arm (notes section 1, arm-format.md). */
static void test_kin(void **state)
{
    (void)state;
    static const double configs[][3] = {{0, 90, 0}, {0, 60, 60}, {90, 90, 0}, {30, 45, 90}, {-60, 15, 150}};
    for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
        const double *th = configs[c];
        char at[64], what[96];
        snprintf(at, sizeof at, "%g,%g,%g", th[0], th[1], th[2]);
        snprintf(what, sizeof what, "kin --at %s", at);
        double c1 = cos_deg(th[0]), s1 = sin_deg(th[0]), s2 = sin_deg(th[1]), c2 = cos_deg(th[1]);
        double s23 = sin_deg(th[1] + th[2]), c23 = cos_deg(th[1] + th[2]);
        double elbow[3] = {s2 * c1, s2 * s1, 1 + c2};
        double tip[3] = {elbow[0] + s23 * c1, elbow[1] + s23 * s1, elbow[2] + c23};
        double ex[3] = {s2 * c1, s2 * s1, c2}, tx[3] = {s23 * c1, s23 * s1, c23};
        double yaxis[3] = {-s1, c1, 0};
        struct run r;
        flexid(&r, "kin", "--at", at, "--format", "csv", NULL);
        if (expect_ok(&r, what)) {
            struct body_pose b[16];
            size_t n = parse_kin(&r, what, b, 16);
            CHECK(&r, n == 2, "%s: %zu body rows, want 2 (elbow, tip)", what, n);
            const struct body_pose *e = find_body(b, n, "elbow"), *t = find_body(b, n, "tip");
            if (CHECK(&r, e && t, "%s: no elbow or no tip row", what)) {
                check_vec(&r, what, "elbow position", e->v, elbow, 1e-5);
                check_vec(&r, what, "tip position", t->v, tip, 1e-5);
                check_vec(&r, what, "elbow x axis (link 2 direction)", e->v + 3, ex, 1e-5);
                check_vec(&r, what, "tip x axis (link 3 direction)", t->v + 3, tx, 1e-5);
                check_vec(&r, what, "elbow y axis (joint 2/3 axis)", e->v + 6, yaxis, 1e-5);
                check_vec(&r, what, "tip y axis (joint 2/3 axis)", t->v + 6, yaxis, 1e-5);
                check_frame(&r, what, e);
                check_frame(&r, what, t);
            }
        }
        run_free(&r);
    }

    /* Translational deflections (notes section 1: F translates by (0, vy, vz) in the link frame;
     * at 0,90,0 every link frame is the base frame). */
    static const struct {
        const char *args[8];
        double elbow[3], tip[3];
    } deflect[] = {
        {{"--deflect", "vy2=0.1", NULL}, {1, 0.1, 1}, {2, 0.1, 1}},
        {{"--deflect", "vz2=-0.05", NULL}, {1, 0, 0.95}, {2, 0, 0.95}},
        {{"--deflect", "vz3=0.1", NULL}, {1, 0, 1}, {2, 0, 1.1}},
        {{"--deflect", "vy2=0.1", "--deflect", "vz3=0.2", NULL}, {1, 0.1, 1}, {2, 0.1, 1.2}},
    };
    for (size_t d = 0; d < sizeof deflect / sizeof deflect[0]; d++) {
        static const char *const head[] = {"kin", "--at", "0,90,0", "--format", "csv", NULL};
        struct run r;
        char what[96];
        snprintf(what, sizeof what, "kin --at 0,90,0 %s %s", deflect[d].args[0], deflect[d].args[1]);
        run_lists(&r, head, deflect[d].args);
        if (expect_ok(&r, what)) {
            struct body_pose b[16];
            size_t n = parse_kin(&r, what, b, 16);
            const struct body_pose *e = find_body(b, n, "elbow"), *t = find_body(b, n, "tip");
            if (CHECK(&r, e && t, "%s: no elbow or no tip row", what)) {
                check_vec(&r, what, "elbow position", e->v, deflect[d].elbow, 1e-5);
                check_vec(&r, what, "tip position", t->v, deflect[d].tip, 1e-5);
                check_frame(&r, what, e);
                check_frame(&r, what, t);
            }
        }
        run_free(&r);
    }

    struct run r;
    flexid(&r, "kin", "--at", "0,60,60", "--format", "table", NULL);
    if (expect_ok(&r, "kin --format table")) {
        CHECK(&r, strstr(r.out, "body,x,y,z") == NULL, "kin --format table prints the CSV header");
        CHECK(&r, strstr(r.out, "elbow") && strstr(r.out, "tip"), "kin --format table does not "
              "name the bodies");
    }
    run_free(&r);
    end_test();
}

/* 6b. kin under gravity: the static deflection of the notes' example, and the sagged poses it
 * gives (the elbow moves by vz2 along link 2's end frame z, which gravity's sag does not turn);
 * standing straight up past the critical load it fails with exit status 1. */
static void test_kin_gravity(void **state)
{
    (void)state;
    struct run r;
    const char *what = "kin --at 0,56.27,62.20 --set g=0.3";
    static const struct { const char *name; double v; } defl[] = {
        {"vz2", -0.2065}, {"phy2", 0.3554}, {"vz3", -0.0658}, {"phy3", 0.0987}};
    double vz2 = NAN;
    flexid(&r, "kin", "--at", "0,56.27,62.20", "--set", "g=0.3", NULL);
    if (expect_ok(&r, what)) {
        CHECK(&r, strstr(r.out, "static deflection") != NULL, "%s: no static deflection printed", what);
        for (size_t d = 0; d < sizeof defl / sizeof defl[0]; d++) {
            char key[16];
            snprintf(key, sizeof key, "\n  %s ", defl[d].name);
            const char *p = strstr(r.out, key);
            double v = NAN;
            if (p) v = strtod(p + strlen(key), NULL);
            CHECK(&r, fabs(v - defl[d].v) <= 5e-5, "%s: %s = %g, want %g", what, defl[d].name, v, defl[d].v);
            if (d == 0) vz2 = v;
        }
    }
    run_free(&r);
    struct body_pose b0[16], bg[16];
    size_t n0 = 0, ng = 0;
    flexid(&r, "kin", "--at", "0,56.27,62.20", "--format", "csv", NULL);
    if (expect_ok(&r, "kin without gravity")) n0 = parse_kin(&r, "kin without gravity", b0, 16);
    run_free(&r);
    flexid(&r, "kin", "--at", "0,56.27,62.20", "--set", "g=0.3", "--format", "csv", NULL);
    if (expect_ok(&r, what)) ng = parse_kin(&r, what, bg, 16);
    const struct body_pose *e0 = find_body(b0, n0, "elbow"), *eg = find_body(bg, ng, "elbow");
    if (CHECK(&r, e0 && eg, "%s: no elbow row", what)) {
        /* the elbow frame's z axis (columns 9..11) carries the translation vz2 */
        double want[3] = {e0->v[0] + vz2 * e0->v[9], e0->v[1] + vz2 * e0->v[10], e0->v[2] + vz2 * e0->v[11]};
        check_vec(&r, what, "sagged elbow position", eg->v, want, 2e-6);
        check_frame(&r, what, eg);
    }
    run_free(&r);
    flexid(&r, "kin", "--at", "0,0,0", "--set", "g=1", NULL);
    CHECK(&r, r.status == 1 && strstr(r.err, "buckled"), "kin standing up under g=1: exit %d, stderr \"%s\"", r.status,
          r.err);
    run_free(&r);
    end_test();
}


/* One-link cantilever: joint 1 about z, a flex link along x, a point mass at its end. The tip
 * stiffness of a cantilever with its end rotation free is 3 kb (notes section 2 block,
 * condensed), so a locked joint gives sqrt(3 kby/m) (along y) and sqrt(3 kbz/m) (along z);
 * with joint 1 free (inertia J, lever L) the y branch becomes sqrt(3 kby (J + m L^2) / (m J)). */
static const char *const CANTILEVER[] = {
    "# one-link cantilever for the CLI tests",
    "",
    "param kk 3   # bending stiffness for deflection along y",
    "omega 2",
    "joint th1 axis=z inertia=1",
    "\t# a tab-indented comment",
    "flex a length=2 kby=kk kbz=5 kt=1",
    "body tip mass=0.5",
    NULL,
};

/* Writes CANTILEVER with line `replace` (1-based, 0 none) replaced by `with` and `append`
 * (may be NULL) added at the end. */
static void write_cantilever(char *path, size_t cap, const char *name, size_t replace,
                             const char *with, const char *append)
{
    struct buf b = {0};
    buf_add(&b, "", 0);
    for (size_t i = 0; CANTILEVER[i]; i++) {
        const char *line = (i + 1 == replace) ? with : CANTILEVER[i];
        buf_add(&b, line, strlen(line));
        buf_add(&b, "\n", 1);
    }
    if (append) {
        buf_add(&b, append, strlen(append));
        buf_add(&b, "\n", 1);
    }
    tmp_file(path, cap, name, b.p, b.n);
    free(b.p);
}

/* 7. --arm with a one-link cantilever: closed forms. */
static void test_arm_cantilever(void **state)
{
    (void)state;
    char arm[256];
    write_cantilever(arm, sizeof arm, "cantilever.arm", 0, NULL, NULL);
    const double f18 = sqrtd(3 * 3 / 0.5), f30 = sqrtd(3 * 5 / 0.5);
    const double f54 = sqrtd(3 * 3 * (1 + 0.5 * 4) / (0.5 * 1)), f36 = sqrtd(3 * 6 / 0.5);
    /* With a single joint the plane's normal is its axis (z): motion along z is tangential. */
    const struct freq_case cases[] = {
        {.name = "cantilever --lock 1 at 0", .args = {"freq", "--arm", arm, "--at", "0", "--lock", "1", NULL},
         .config = "at", .e = {.nzero = 0, .nzero_t = 0, .nflex = 2, .flex = {R(f18), T(f30)}, .rel = 2e-5}},
        {.name = "cantilever --lock 1 at 37", .args = {"freq", "--arm", arm, "--at", "37", "--lock", "1", NULL},
         .config = "at", .e = {.nzero = 0, .nzero_t = 0, .nflex = 2, .flex = {R(f18), T(f30)}, .rel = 2e-5}},
        {.name = "cantilever, joint free", .args = {"freq", "--arm", arm, "--at", "0", NULL},
         .config = "at", .e = {.nzero = 1, .nzero_t = 0, .nflex = 2, .flex = {T(f30), R(f54)}, .rel = 2e-5}},
        {.name = "cantilever --set kk=6 --lock 1",
         .args = {"freq", "--arm", arm, "--at", "0", "--lock", "1", "--set", "kk=6", NULL},
         .config = "at", .e = {.nzero = 0, .nzero_t = 0, .nflex = 2, .flex = {T(f30), R(f36)}, .rel = 2e-5}},
        {.name = "cantilever --lock 1 --unit rad/s (omega 2)",
         .args = {"freq", "--arm", arm, "--at", "0", "--lock", "1", "--unit", "rad/s", NULL},
         .config = "at", .e = {.nzero = 0, .nzero_t = 0, .nflex = 2, .flex = {R(2 * f18), T(2 * f30)}, .rel = 2e-5}},
        {.name = "cantilever --lock 1 --unit hz (omega 2)",
         .args = {"freq", "--arm", arm, "--at", "0", "--lock", "1", "--unit", "hz", NULL},
         .config = "at", .e = {.nzero = 0, .nzero_t = 0, .nflex = 2,
                               .flex = {R(2 * f18 / (2 * PI)), T(2 * f30 / (2 * PI))}, .rel = 2e-5}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        run_freq_case(&cases[i]);

    /* kin on the cantilever: the tip at (2 cos th1, 2 sin th1, 0). */
    struct run r;
    flexid(&r, "kin", "--arm", arm, "--at", "30", "--format", "csv", NULL);
    if (expect_ok(&r, "kin on the cantilever at 30")) {
        struct body_pose b[16];
        size_t n = parse_kin(&r, "kin on the cantilever", b, 16);
        const struct body_pose *t = find_body(b, n, "tip");
        double want[3] = {2 * cos_deg(30), 2 * sin_deg(30), 0};
        if (CHECK(&r, t && n == 1, "kin on the cantilever: want exactly one row, tip"))
            check_vec(&r, "kin on the cantilever at 30", "tip position", t->v, want, 1e-5);
    }
    run_free(&r);
    end_test();
}

/* 8. Four-joint arms: --at takes one angle per joint. */
static void test_arm_four_joints(void **state)
{
    (void)state;
    /* The reference arm plus a rotor-only joint after the tip: it adds one rigid mode and
     * leaves the flexible modes of the reference arm unchanged. */
    static const char rotor[] =
        "param j1 0.01342\nparam j2 0.03728\nparam j3 0.01342\nparam m 0.3846\nparam l 1.0\n"
        "param k 1.0\nparam kt 0.75\nparam jtip 0\nparam kt3 1\nparam g 0\nparam omega 7.631\n"
        "omega omega\ngravity g\n"
        "joint th1 axis=z inertia=j1\nrigid z=1\njoint th2 axis=y offset=-90 inertia=j2\n"
        "flex 2 length=l kb=k kt=kt\nbody elbow mass=m\njoint th3 axis=y inertia=j3\n"
        "flex 3 length=1 kb=1 kt=kt3\nbody tip mass=1 iyy=jtip izz=jtip\n"
        "joint th4 axis=x inertia=0.01   # a rotor after the last body\n";
    /* A wrist: joint 4 and a third flexible link with a body at its end. */
    static const char wrist[] =
        "# four joints, three flexible links\n"
        "param k 1\n"
        "joint th1 axis=z inertia=0.01342\n"
        "rigid z=1\n"
        "joint th2 axis=y offset=-90 inertia=0.03728\n"
        "flex 2 length=1 kb=k kt=0.75\n"
        "body elbow mass=0.3846\n"
        "joint th3 axis=y inertia=0.01342\n"
        "flex 3 length=0.6 kb=2 kt=1\n"
        "body wrist mass=0.5\n"
        "joint th4 axis=y inertia=0.005\n"
        "flex 4 length=0.4 kb=4 kt=1\n"
        "body tip mass=0.5\n";
    char rp[256], wp[256];
    tmp_text(rp, sizeof rp, "rotor4.arm", rotor);
    tmp_text(wp, sizeof wp, "wrist4.arm", wrist);
    const struct freq_case cases[] = {
        {.name = "reference + rotor joint at 0,60,60,33", .args = {"freq", "--arm", rp, "--at", "0,60,60,33", NULL},
         .config = "at", .e = {.nzero = 4, .nzero_t = -1, .nflex = 4, .flex = NOTES_60_60, .rel = 1e-4}},
        {.name = "reference + rotor joint at 0,45,90,0", .args = {"freq", "--arm", rp, "--at", "0,45,90,0", NULL},
         .config = "at", .e = {.nzero = 4, .nzero_t = -1, .nflex = 4, .flex = NOTES_45_90, .rel = 1e-4}},
        {.name = "reference + rotor joint, --lock 4", .args = {"freq", "--arm", rp, "--at", "0,90,0,0", "--lock", "4", NULL},
         .config = "at", .e = {.nzero = 3, .nzero_t = 1, .nflex = 4, .flex = NOTES_90_0, .rel = 1e-4}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        run_freq_case(&cases[i]);

    /* The wrist arm: the t family holds th1 and the out-of-plane motion of the three bodies,
     * the r family th2, th3, th4 and the in-plane motion across the links, so 4 rigid modes
     * (1 t) and 6 flexible ones (3 t, 3 r). */
    static const struct {
        const char *what;
        const char *at;
        const char *extra[6];
        size_t nmodes;
        size_t nzero;
    } wcases[] = {
        {"wrist arm at 0,60,60,30", "0,60,60,30", {NULL}, 10, 4},
        {"wrist arm at 20,80,-30,45 --lock 4", "20,80,-30,45", {"--lock", "4", NULL}, 9, 3},
        {"wrist arm at 0,60,60,30 --lock 2,3,4", "0,60,60,30", {"--lock", "2,3,4", NULL}, 7, 1},
    };
    for (size_t w = 0; w < sizeof wcases / sizeof wcases[0]; w++) {
        const char *head[] = {"freq", "--arm", wp, "--format", "csv", "--at", wcases[w].at, NULL};
        struct run r;
        struct modes ms;
        run_lists(&r, head, wcases[w].extra);
        if (expect_ok(&r, wcases[w].what) && parse_modes(&r, &ms, 0)) {
            size_t zero = 0, zero_t = 0, flex_t = 0, flex_r = 0;
            for (size_t i = 0; i < ms.n; i++) {
                if (ms.m[i].freq == 0) {
                    zero++;
                    zero_t += ms.m[i].family == 't';
                } else {
                    CHECK(&r, ms.m[i].freq > 0, "%s: mode %ld has freq %.6g", wcases[w].what,
                          ms.m[i].mode, ms.m[i].freq);
                    flex_t += ms.m[i].family == 't';
                    flex_r += ms.m[i].family == 'r';
                }
            }
            CHECK(&r, ms.n == wcases[w].nmodes, "%s: %zu modes, want %zu", wcases[w].what, ms.n,
                  wcases[w].nmodes);
            CHECK(&r, zero == wcases[w].nzero && zero_t == 1, "%s: %zu rigid modes (%zu t), want "
                  "%zu (1 t)", wcases[w].what, zero, zero_t, wcases[w].nzero);
            CHECK(&r, flex_t == 3 && flex_r == 3, "%s: flexible modes %zu t and %zu r, want 3 and 3",
                  wcases[w].what, flex_t, flex_r);
            qsort(ms.m, ms.n, sizeof *ms.m, by_mode);
            for (size_t i = 0; i < ms.n; i++)
                if (!CHECK(&r, ms.m[i].mode == (long)i + 1 && (i == 0 || ms.m[i].freq >= ms.m[i - 1].freq),
                           "%s: modes not numbered 1..n in ascending frequency", wcases[w].what))
                    break;
            modes_free(&ms);
        }
        run_free(&r);
    }

    /* one angle per joint */
    static const char *const bad_at[] = {"0,60,60", "0,60,60,30,0", "0,60,60,x"};
    for (size_t i = 0; i < sizeof bad_at / sizeof bad_at[0]; i++) {
        struct run r;
        char what[96];
        snprintf(what, sizeof what, "4-joint arm with --at %s", bad_at[i]);
        flexid(&r, "freq", "--arm", wp, "--at", bad_at[i], NULL);
        expect_bad(&r, what, NULL);
        run_free(&r);
    }
    struct run r;
    flexid(&r, "freq", "--arm", wp, "--at", "0,60,60,30", "--lock", "5", NULL);
    expect_bad(&r, "4-joint arm with --lock 5", NULL);
    run_free(&r);
    end_test();
}

/* 9. Bad usage on the command line: exit 2, a message, no data. */
static void test_bad_usage(void **state)
{
    (void)state;
    static const char *const cases[][12] = {
        {"freq", "--at", "0,90,0", "--set", "nosuch=1", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=-1", NULL},
        {"freq", "--at", "0,90,0", "--set", "m=-0.1", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=abc", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=nan", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=inf", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=1e999", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=1x", NULL},
        {"freq", "--at", "0,90,0", "--set", "k=", NULL},
        {"freq", "--at", "0,90,0", "--set", "k", NULL},
        {"freq", "--at", "0,90,0", "--set", "=1", NULL},
        {"freq", "--at", "0,90,0", "--set", NULL},
        {"freq", "--at", "1,2", NULL},
        {"freq", "--at", "a,b,c", NULL},
        {"freq", "--at", "1,2,3,4", NULL},
        {"freq", "--at", "", NULL},
        {"freq", "--at", "1,,3", NULL},
        {"freq", "--at", "nan,0,0", NULL},
        {"freq", "--at", "0,inf,0", NULL},
        {"freq", "--at", "0,90,0x", NULL},
        {"freq", "--at", "0,90,0,", NULL},
        {"freq", "--at", NULL},
        {"freq", "--at", "0,90,0", "--lock", "4", NULL},
        {"freq", "--at", "0,90,0", "--lock", "0", NULL},
        {"freq", "--at", "0,90,0", "--lock", "x", NULL},
        {"freq", "--at", "0,90,0", "--lock", "-1", NULL},
        {"freq", "--at", "0,90,0", "--lock", "2,x", NULL},
        {"freq", "--at", "0,90,0", "--lock", "1,4", NULL},
        {"freq", "--at", "0,90,0", "--bogus", NULL},
        {"frobnicate", "--at", "0,90,0", NULL},
        {"freq", "--at", "0,90,0", "--unit", "furlongs", NULL},
        {"freq", "--at", "0,90,0", "--format", "xml", NULL},
        {"freq", NULL},
        {"freq", "--set", "k=2", NULL},
        {"sweep", "--from", "0,60,60", "--to", "0,45,90", "--steps", "1", NULL},
        {"sweep", "--from", "0,60,60", "--to", "0,45,90", "--steps", "0", NULL},
        {"sweep", "--from", "0,60,60", "--to", "0,45,90", "--steps", "abc", NULL},
        {"sweep", "--from", "0,60,60", "--steps", "5", NULL},
        {"sweep", "--from", "0,60", "--to", "0,45,90", "--steps", "5", NULL},
        {"kin", "--at", "0,90,0", "--deflect", "nosuch=1", NULL},
        {"kin", "--at", "0,90,0", "--deflect", "vy2=abc", NULL},
        {"kin", "--at", "0,90,0", "--deflect", "vy2", NULL},
        {"kin", "--at", "0,90,0", "--format", "xml", NULL},
        {"kin", "--at", "1,2", NULL},
        {"kin", NULL},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct run r;
        run_lists(&r, cases[i], NULL);
        expect_bad(&r, r.cmd, NULL);
        run_free(&r);
    }
    end_test();
}

/* 9. Bad --configs files: the message names the file, and the line when a line is at fault. */
static void test_bad_configs(void **state)
{
    (void)state;
    char path[256], must[300];
    struct run r;
    tmp_path(path, sizeof path, "no-such-file.csv");
    flexid(&r, "freq", "--configs", path, NULL);
    expect_bad(&r, "--configs with a missing file", path);
    run_free(&r);

    static const struct {
        const char *what;
        const char *text;
        int line;
        int crlf;
    } cases[] = {
        {"angle abc",
         "config,theta1_deg,theta2_deg,theta3_deg\n# comment\na,0,90,0\nb,0,abc,60\n", 4, 0},
        {"angle abc, CRLF",
         "config,theta1_deg,theta2_deg,theta3_deg\n# comment\na,0,90,0\nb,0,abc,60\n", 4, 1},
        {"too few fields",
         "config,theta1_deg,theta2_deg,theta3_deg\na,0,90,0\n# comment\n\nb,0,60\nc,0,45,90\n", 5, 0},
        {"angle nan", "config,theta1_deg,theta2_deg,theta3_deg\na,0,nan,0\n", 2, 0},
        {"lock 4 on a 3-joint arm",
         "config,theta1_deg,theta2_deg,theta3_deg,lock\na,0,90,0,\n# c\nb,0,60,60,2 4\n", 4, 0},
        {"lock x", "config,theta1_deg,theta2_deg,theta3_deg,lock\na,0,90,0,x\n", 2, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char name[64], what[128];
        snprintf(name, sizeof name, "bad-configs-%zu.csv", i);
        if (cases[i].crlf) {
            char *t = to_crlf(cases[i].text);
            tmp_text(path, sizeof path, name, t);
            free(t);
        } else {
            tmp_text(path, sizeof path, name, cases[i].text);
        }
        snprintf(must, sizeof must, "%s:%d:", path, cases[i].line);
        snprintf(what, sizeof what, "--configs, %s", cases[i].what);
        flexid(&r, "freq", "--configs", path, NULL);
        expect_bad(&r, what, must);
        run_free(&r);
    }
    end_test();
}

/* 9. Malformed arm files: FILE:LINE with the right line. */
static void test_bad_arm_files(void **state)
{
    (void)state;
    static const struct {
        const char *what;
        size_t replace;     /* line of CANTILEVER replaced (1-based) */
        const char *with;
        const char *append; /* added as the last line (9) */
        int line;           /* line to report; 0: the file name only */
    } cases[] = {
        {"unknown statement", 7, "link a length=2 kb=3", NULL, 7},
        {"unknown key", 5, "joint th1 axis=z inertia=1 colour=red", NULL, 5},
        {"flex without length", 7, "flex a kby=kk kbz=5 kt=1", NULL, 7},
        {"negative mass", 8, "body tip mass=-0.5", NULL, 8},
        {"undeclared parameter", 7, "flex a length=2 kby=kq kbz=5 kt=1", NULL, 7},
        {"joint axis=w", 5, "joint th1 axis=w inertia=1", NULL, 5},
        {"joint without axis", 5, "joint th1 inertia=1", NULL, 5},
        {"negative stiffness", 7, "flex a length=2 kby=kk kbz=-5 kt=1", NULL, 7},
        {"zero length", 7, "flex a length=0 kby=kk kbz=5 kt=1", NULL, 7},
        {"negative inertia", 5, "joint th1 axis=z inertia=-1", NULL, 5},
        {"value neither number nor parameter", 8, "body tip mass=0.5x", NULL, 8},
        {"repeated key", 8, "body tip mass=0.5 mass=1", NULL, 8},
        {"repeated name", 0, NULL, "body tip mass=1", 9},
        {"bad parameter name", 3, "param 9k 3", NULL, 3},
        {"parameter without value", 3, "param kk", NULL, 3},
        {"no joint", 5, "# no joint here", NULL, 0},
        {"no body", 8, "# no body here", NULL, 0},
    };
    char path[256], must[300];
    struct run r;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char name[64], what[128];
        snprintf(name, sizeof name, "bad-%zu.arm", i);
        write_cantilever(path, sizeof path, name, cases[i].replace, cases[i].with, cases[i].append);
        if (cases[i].line)
            snprintf(must, sizeof must, "%s:%d:", path, cases[i].line);
        else
            snprintf(must, sizeof must, "%s", path);
        snprintf(what, sizeof what, "arm file, %s", cases[i].what);
        flexid(&r, "freq", "--arm", path, "--at", "0", NULL);
        expect_bad(&r, what, must);
        run_free(&r);
    }

    /* A binary file: the first line is already not a statement. */
    static const unsigned char garbage[] = {
        0x7f, 'E', 'L', 'F', 0x02, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x03, 0x00, 0x3e, 0x00, 0x01, 0x00, 0x00, 0x00, 0xff, 0xfe, 0x80, 0x81, 0xc3, 0x28, '\n',
        0x00, 0x01, 0x02, 0xe2, 0x82, '\n', 0xf0, 0x9f, 0x92, 0x00, 'j', 'o', 'i', 'n', 't', '\n'};
    tmp_file(path, sizeof path, "garbage.arm", garbage, sizeof garbage);
    snprintf(must, sizeof must, "%s:1:", path);
    flexid(&r, "freq", "--arm", path, "--at", "0", NULL);
    expect_bad(&r, "arm file, binary garbage", must);
    run_free(&r);

    tmp_path(path, sizeof path, "no-such.arm");
    flexid(&r, "freq", "--arm", path, "--at", "0", NULL);
    expect_bad(&r, "--arm with a missing file", path);
    run_free(&r);

    /* --set of a name the arm file does not declare */
    write_cantilever(path, sizeof path, "good.arm", 0, NULL, NULL);
    flexid(&r, "freq", "--arm", path, "--at", "0", "--set", "jtip=0.1", NULL);
    expect_bad(&r, "--set of a parameter the arm file does not declare", NULL);
    run_free(&r);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_help),
        cmocka_unit_test(test_freq_notes_table),
        cmocka_unit_test(test_freq_tip_inertia_gravity),
        cmocka_unit_test(test_freq_tshare),
        cmocka_unit_test(test_freq_units),
        cmocka_unit_test(test_freq_table_format),
        cmocka_unit_test(test_freq_default_format_is_table),
        cmocka_unit_test(test_configs_file),
        cmocka_unit_test(test_sweep_crossing),
        cmocka_unit_test(test_kin),
        cmocka_unit_test(test_kin_gravity),
        cmocka_unit_test(test_arm_cantilever),
        cmocka_unit_test(test_arm_four_joints),
        cmocka_unit_test(test_bad_usage),
        cmocka_unit_test(test_bad_configs),
        cmocka_unit_test(test_bad_arm_files),
    };
    return cmocka_run_group_tests(tests, harness_setup, harness_teardown);
}
