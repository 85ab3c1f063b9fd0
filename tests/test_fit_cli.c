/* Black-box tests of `flexid fit` and `flexid simulate`: they run the real binary ($FLEXID,
 * default build/flexid, from the repository root) against the interface (docs/cli.md),
 * docs/fit-format.md, datasets/README.md and the model notes (section 6: Table 3 fit). */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli_harness.h"

#define PI 3.14159265358979323846
#define REF_OMEGA 7.631 /* rad/s per normalized frequency unit of the reference arm */

/* ------------------------------------------------------------------------------------------
 * What a good and a bad run look like here.
 * ---------------------------------------------------------------------------------------- */

/* A good run: exit 0 and no NaN or inf on stdout or stderr. */
static int expect_ok(struct run *r, const char *what)
{
    int ok = CHECK(r, r->status == 0, "%s: exit status %d, want 0", what, r->status);
    ok &= CHECK(r, !has_nonfinite_token(r->out), "%s: NaN or inf on stdout", what);
    ok &= CHECK(r, !has_nonfinite_token(r->err), "%s: NaN or inf on stderr", what);
    return ok;
}

/* Bad usage or input: exit 2, a message on stderr, nothing but blanks on stdout; stderr contains
 * `must` and `must2` when given (e.g. "FILE:LINE:" and a column name). */
static void expect_bad(struct run *r, const char *what, const char *must, const char *must2)
{
    CHECK(r, r->status == 2, "%s: exit status %d, want 2", what, r->status);
    CHECK(r, !only_blank(r->err), "%s: no message on stderr", what);
    CHECK(r, only_blank(r->out), "%s: output on stdout for bad input (%zu bytes)", what, r->out_len);
    if (must)
        CHECK(r, strstr(r->err, must) != NULL, "%s: stderr does not contain \"%s\"", what, must);
    if (must2)
        CHECK(r, strstr(r->err, must2) != NULL, "%s: stderr does not contain \"%s\"", what, must2);
}

/* ------------------------------------------------------------------------------------------
 * --params-out and --residuals-out.
 * ---------------------------------------------------------------------------------------- */

static const char PARAMS_HEADER[] = "name,value,stderr,initial,lower,upper";
static const char RESID_HEADER[] =
    "config,theta1_deg,theta2_deg,theta3_deg,family,measured,predicted,model_mode,residual_rel";

enum { MAX_PARAMS = 16 };

struct params {
    size_t n;
    char name[MAX_PARAMS][32];
    double value[MAX_PARAMS], se[MAX_PARAMS], initial[MAX_PARAMS], lower[MAX_PARAMS],
        upper[MAX_PARAMS];
    int has_se[MAX_PARAMS]; /* stderr is a finite number (not empty or "undetermined") */
};

/* The interface's columns first; columns added at the end (the interface allows them, e.g.
 * ci_low,ci_high) are fine. */
static int header_starts(const char *head, const char *want)
{
    size_t n = strlen(want);
    return !strncmp(head, want, n) && (head[n] == '\0' || head[n] == ',');
}

static size_t header_fields(const char *head)
{
    size_t n = 1;
    for (; *head; head++) n += *head == ',';
    return n;
}

/* Reads a --params-out file; checks its header and that every field but stderr is a number. */
static int read_params(struct run *r, const char *what, const char *path, struct params *p)
{
    memset(p, 0, sizeof *p);
    size_t len;
    char *text = slurp(path, &len);
    if (!CHECK(r, text != NULL, "%s: cannot read --params-out %s", what, path))
        return 0;
    char head[256];
    first_line(text, head, sizeof head);
    int ok = CHECK(r, header_starts(head, PARAMS_HEADER), "%s: %s header \"%s\", want \"%s\" first", what,
                   path, head, PARAMS_HEADER);
    size_t nfields = header_fields(head);
    ok &= CHECK(r, !has_nonfinite_token(text), "%s: NaN or inf in %s:\n%s", what, path, text);
    struct csv c;
    csv_parse(&c, text);
    for (size_t i = 1; i < c.n && p->n < MAX_PARAMS; i++) {
        size_t k = p->n;
        snprintf(p->name[k], sizeof p->name[k], "%s", csv_get(&c, i, 0));
        int row_ok = c.rows[i].n == nfields;
        row_ok &= parse_num(csv_get(&c, i, 1), &p->value[k]);
        row_ok &= parse_num(csv_get(&c, i, 3), &p->initial[k]);
        row_ok &= parse_num(csv_get(&c, i, 4), &p->lower[k]);
        row_ok &= parse_num(csv_get(&c, i, 5), &p->upper[k]);
        p->has_se[k] = parse_num(csv_get(&c, i, 2), &p->se[k]);
        ok &= CHECK(r, row_ok, "%s: %s row %zu is not name,number,stderr,number,number,number",
                    what, path, i + 1);
        p->n++;
    }
    ok &= CHECK(r, p->n > 0, "%s: no parameter rows in %s", what, path);
    csv_free(&c);
    free(text);
    return ok;
}

static long param_index(const struct params *p, const char *name)
{
    for (size_t i = 0; i < p->n; i++)
        if (!strcmp(p->name[i], name))
            return (long)i;
    return -1;
}

/* Both parameter sets name the same parameters, with values equal to rel. */
static void check_same_params(struct run *r, const char *what, const struct params *got,
                              const struct params *want, double rel)
{
    CHECK(r, got->n == want->n, "%s: %zu parameters, want %zu", what, got->n, want->n);
    for (size_t i = 0; i < want->n; i++) {
        long k = param_index(got, want->name[i]);
        if (!CHECK(r, k >= 0, "%s: parameter %s missing", what, want->name[i]))
            continue;
        CHECK(r, near(got->value[k], want->value[i], rel, 1e-12),
              "%s: %s = %.12g, want %.12g (relative tolerance %g)", what, want->name[i],
              got->value[k], want->value[i], rel);
    }
}

enum { MAX_PEAKS = 512 };

struct resid {
    char config[64];
    double th[3];
    char family[8];
    double measured, predicted, rel;
    long mode;
    int paired; /* predicted and model_mode non-empty */
};

/* Reads a --residuals-out file (exact header, numeric fields); returns the row count. */
static size_t read_resid(struct run *r, const char *what, const char *path, struct resid *rows,
                         size_t cap)
{
    size_t len;
    char *text = slurp(path, &len);
    if (!CHECK(r, text != NULL, "%s: cannot read --residuals-out %s", what, path))
        return 0;
    char head[256];
    first_line(text, head, sizeof head);
    CHECK(r, header_starts(head, RESID_HEADER), "%s: %s header \"%s\", want \"%s\" first", what, path, head,
          RESID_HEADER);
    size_t nfields = header_fields(head);
    CHECK(r, !has_nonfinite_token(text), "%s: NaN or inf in %s", what, path);
    struct csv c;
    csv_parse(&c, text);
    size_t n = 0;
    for (size_t i = 1; i < c.n && n < cap; i++, n++) {
        struct resid *x = &rows[n];
        memset(x, 0, sizeof *x);
        snprintf(x->config, sizeof x->config, "%s", csv_get(&c, i, 0));
        snprintf(x->family, sizeof x->family, "%s", csv_get(&c, i, 4));
        int ok = c.rows[i].n == nfields;
        for (long j = 0; j < 3; j++)
            ok &= parse_num(csv_get(&c, i, 1 + j), &x->th[j]);
        ok &= parse_num(csv_get(&c, i, 5), &x->measured);
        const char *pred = csv_get(&c, i, 6), *mode = csv_get(&c, i, 7);
        x->paired = *pred && *mode;
        if (*pred)
            ok &= parse_num(pred, &x->predicted);
        if (*mode)
            ok &= parse_long(mode, &x->mode);
        if (x->paired)
            ok &= parse_num(csv_get(&c, i, 8), &x->rel);
        CHECK(r, ok, "%s: %s row %zu malformed (%zu fields)", what, path, i + 1, c.rows[i].n);
        if (x->paired)
            CHECK(r, near(x->rel, (x->predicted - x->measured) / x->measured, 1e-4, 1e-7),
                  "%s: %s row %zu: residual_rel %.10g, (predicted - measured)/measured = %.10g",
                  what, path, i + 1, x->rel, (x->predicted - x->measured) / x->measured);
        if (*mode)
            CHECK(r, x->mode >= 1, "%s: %s row %zu: model_mode %ld < 1", what, path, i + 1, x->mode);
    }
    csv_free(&c);
    free(text);
    return n;
}

/* The measured peaks of a data file as flexid should read them. */
struct peak {
    char config[64];
    double th[3];
    char family[8];
    double freq;
};

static size_t read_peaks(const char *text, struct peak *peaks, size_t cap)
{
    struct csv c;
    csv_parse(&c, text);
    long col[6] = {csv_col(&c, "config"),     csv_col(&c, "theta1_deg"), csv_col(&c, "theta2_deg"),
                   csv_col(&c, "theta3_deg"), csv_col(&c, "family"),     csv_col(&c, "freq")};
    size_t n = 0;
    for (size_t i = 1; i < c.n && n < cap; i++, n++) {
        snprintf(peaks[n].config, sizeof peaks[n].config, "%s", csv_get(&c, i, col[0]));
        for (int j = 0; j < 3; j++)
            if (!parse_num(csv_get(&c, i, col[1 + j]), &peaks[n].th[j]))
                peaks[n].th[j] = NAN;
        snprintf(peaks[n].family, sizeof peaks[n].family, "%s", csv_get(&c, i, col[4]));
        if (!parse_num(csv_get(&c, i, col[5]), &peaks[n].freq))
            peaks[n].freq = NAN;
    }
    csv_free(&c);
    return n;
}

/* The residual rows are the data file's peaks, in input order, each paired (when all_paired),
 * each config's model modes distinct; returns the RMS of residual_rel over paired rows. */
static double check_resid_rows(struct run *r, const char *what, const char *data_text,
                               const struct resid *rows, size_t n, int all_paired)
{
    static struct peak peaks[MAX_PEAKS];
    size_t np = read_peaks(data_text, peaks, MAX_PEAKS);
    CHECK(r, n == np, "%s: %zu residual rows, want one per measured peak (%zu)", what, n, np);
    double sum = 0;
    size_t paired = 0;
    for (size_t i = 0; i < n && i < np; i++) {
        const struct resid *x = &rows[i];
        const struct peak *p = &peaks[i];
        int same = !strcmp(x->config, p->config) && near(x->measured, p->freq, 1e-8, 1e-12);
        for (int j = 0; j < 3; j++)
            same &= near(x->th[j], p->th[j], 1e-9, 1e-9);
        CHECK(r, same,
              "%s: residual row %zu is %s (%g,%g,%g) %g, want input peak %zu: %s (%g,%g,%g) %g", what,
              i + 1, x->config, x->th[0], x->th[1], x->th[2], x->measured, i + 1, p->config,
              p->th[0], p->th[1], p->th[2], p->freq);
        if (all_paired)
            CHECK(r, x->paired, "%s: residual row %zu (%s, measured %g) is not paired", what, i + 1,
                  x->config, x->measured);
        if (!x->paired)
            continue;
        paired++;
        sum += x->rel * x->rel;
        for (size_t k = 0; k < i; k++)
            if (rows[k].paired && !strcmp(rows[k].config, x->config))
                CHECK(r, rows[k].mode != x->mode,
                      "%s: rows %zu and %zu of config %s both paired with model mode %ld", what,
                      k + 1, i + 1, x->config, x->mode);
    }
    return paired ? sqrt(sum / (double)paired) : 0;
}

/* ------------------------------------------------------------------------------------------
 * Data sets.
 * ---------------------------------------------------------------------------------------- */

static const char TABLE3[] = "datasets/table3.csv";
static const char TABLE3_FIT[] = "fits/table3.fit";
static const char TABLE3_PARAMS[] = "fits/table3.params.csv";
static const char TABLE3_RESID[] = "fits/table3.residuals.csv";

static const struct {
    const char *name;
    double value;
} TRUTH[] = {{"k", 0.6}, {"kt", 0.4}, {"m", 0.3}, {"jtip", 0.015}};

#define SIM_TRUTH_ARGS "--set", "k=0.6", "--set", "kt=0.4", "--set", "m=0.3", "--set", "jtip=0.015"

static char *read_text_or_fail(const char *path)
{
    char *t = slurp(path, NULL);
    if (!t)
        fail_msg("cannot read %s (cwd must be the repository root): %s", path, strerror(errno));
    return t;
}

/* flexid simulate --configs 8 --seed SEED --noise NOISE (truth k,kt,m,jtip) --out g_dir/NAME. */
static int simulate(const char *name, const char *seed, const char *noise, char *path, size_t cap)
{
    tmp_path(path, cap, name);
    unlink(path);
    struct run r;
    flexid(&r, "simulate", "--configs", "8", "--seed", seed, "--noise", noise, SIM_TRUTH_ARGS,
           "--out", path, NULL);
    int ok = CHECK(&r, r.status == 0, "simulate: exit status %d, want 0", r.status);
    ok &= CHECK(&r, access(path, R_OK) == 0, "simulate --out: %s not written", path);
    run_free(&r);
    return ok;
}

/* A value recorded in the '#' comment lines as NAME=V, --NAME V or NAME V. */
static int comment_has_value(const char *text, const char *name, double want)
{
    char dashed[64];
    snprintf(dashed, sizeof dashed, "--%s", name);
    size_t nlen = strlen(name);
    for (const char *line = text; *line;) {
        const char *end = strchr(line, '\n');
        size_t len = end ? (size_t)(end - line) : strlen(line);
        if (line[0] == '#') {
            char copy[4096];
            snprintf(copy, sizeof copy, "%.*s", (int)(len < sizeof copy ? len : sizeof copy - 1), line);
            char *save = NULL, *prev = NULL;
            for (char *tok = strtok_r(copy, " \t\r;", &save); tok; tok = strtok_r(NULL, " \t\r;", &save)) {
                double v;
                size_t tl = strlen(tok);
                while (tl && (tok[tl - 1] == ',' || tok[tl - 1] == ')'))
                    tok[--tl] = '\0';
                if (!strncmp(tok, name, nlen) && tok[nlen] == '=' && parse_num(tok + nlen + 1, &v) &&
                    near(v, want, 1e-9, 0))
                    return 1;
                if (prev && (!strcmp(prev, dashed) || !strcmp(prev, name)) && parse_num(tok, &v) &&
                    near(v, want, 1e-9, 0))
                    return 1;
                prev = tok;
            }
        }
        line += len + (end ? 1 : 0);
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * 1. flexid simulate writes what it says, and a fit recovers the truth.
 * ---------------------------------------------------------------------------------------- */

static void test_simulate_file(void **state)
{
    (void)state;
    static const char *const seeds[] = {"11", "12"};
    for (size_t s = 0; s < 2; s++) {
        char path[PATH_CAP], name[64];
        snprintf(name, sizeof name, "sim-header-%s.csv", seeds[s]);
        if (!simulate(name, seeds[s], "0.005", path, sizeof path))
            continue;
        char *text = read_text_or_fail(path);
        struct run r;
        flexid(&r, "simulate", "--configs", "8", "--seed", seeds[s], "--noise", "0.005",
               SIM_TRUTH_ARGS, NULL);
        CHECK(&r, r.status == 0, "simulate to stdout: exit status %d", r.status);
        for (size_t i = 0; i < sizeof TRUTH / sizeof TRUTH[0]; i++)
            CHECK(&r, comment_has_value(text, TRUTH[i].name, TRUTH[i].value),
                  "seed %s: header comments of %s do not record the truth %s=%g:\n%.600s", seeds[s],
                  path, TRUTH[i].name, TRUTH[i].value, text);
        CHECK(&r, comment_has_value(text, "seed", atof(seeds[s])),
              "seed %s: header comments do not record the seed:\n%.600s", seeds[s], text);
        CHECK(&r, comment_has_value(text, "noise", 0.005),
              "seed %s: header comments do not record the noise 0.005:\n%.600s", seeds[s], text);

        /* Stdout carries the same rows as --out (comments may differ, e.g. a recorded command). */
        struct csv a, b;
        csv_parse(&a, text);
        csv_parse(&b, r.out);
        int same = a.n == b.n;
        for (size_t i = 0; same && i < a.n; i++) {
            same = a.rows[i].n == b.rows[i].n;
            for (size_t k = 0; same && k < a.rows[i].n; k++)
                same = !strcmp(a.rows[i].f[k], b.rows[i].f[k]);
        }
        CHECK(&r, same, "seed %s: --out %s and stdout hold different rows (%zu vs %zu)", seeds[s],
              path, a.n, b.n);

        long cc = csv_col(&a, "config"), cf = csv_col(&a, "family"), cq = csv_col(&a, "freq"),
             cs = csv_col(&a, "sigma");
        CHECK(&r, cc >= 0 && cf >= 0 && cq >= 0 && cs >= 0 && csv_col(&a, "theta1_deg") == 1,
              "seed %s: header of %s lacks the measured-peaks columns", seeds[s], path);
        char configs[16][64];
        size_t nconf = 0, nt = 0, nr = 0;
        for (size_t i = 1; i < a.n; i++) {
            const char *id = csv_get(&a, i, cc);
            size_t k = 0;
            while (k < nconf && strcmp(configs[k], id))
                k++;
            if (k == nconf && nconf < 16)
                snprintf(configs[nconf++], sizeof configs[0], "%s", id);
            nt += !strcmp(csv_get(&a, i, cf), "t");
            nr += !strcmp(csv_get(&a, i, cf), "r");
            double f = 0, sg = 0;
            int ok = parse_num(csv_get(&a, i, cq), &f) && f > 0;
            ok &= parse_num(csv_get(&a, i, cs), &sg) && near(sg, 0.005 * f, 0.05, 0);
            CHECK(&r, ok, "seed %s: %s row %zu: freq \"%s\" sigma \"%s\", want freq > 0 and "
                          "sigma = 0.005 freq", seeds[s], path, i + 1, csv_get(&a, i, cq),
                  csv_get(&a, i, cs));
        }
        CHECK(&r, nconf == 8, "seed %s: %zu configurations in %s, want 8", seeds[s], nconf, path);
        CHECK(&r, nt > 0 && nr > 0 && nt + nr == a.n - 1,
              "seed %s: families: %zu t, %zu r of %zu rows, want both families only", seeds[s], nt,
              nr, a.n - 1);
        csv_free(&a);
        csv_free(&b);
        free(text);
        run_free(&r);
    }
    end_test();
}

struct recovery_case {
    const char *seed;
    const char *algo;   /* NULL: the default */
    const char *starts;
};

static const struct recovery_case RECOVERY[] = {
    {"11", NULL, "4"},
    {"12", NULL, "4"},
    {"11", "lbfgs", "8"},
};

static void test_synthetic_recovery(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    for (size_t c = 0; c < sizeof RECOVERY / sizeof RECOVERY[0]; c++) {
        const struct recovery_case *rc = &RECOVERY[c];
        char data[PATH_CAP], pout[PATH_CAP], rout[PATH_CAP], name[64], what[128];
        snprintf(what, sizeof what, "seed %s, %s, %s starts", rc->seed, rc->algo ? rc->algo : "default algo",
                 rc->starts);
        snprintf(name, sizeof name, "sim-%s.csv", rc->seed);
        if (!simulate(name, rc->seed, "0.005", data, sizeof data))
            continue;
        tmp_path(pout, sizeof pout, "rec.params.csv");
        tmp_path(rout, sizeof rout, "rec.residuals.csv");
        unlink(pout);
        unlink(rout);
        struct args a = {0};
        args_add(&a, "fit", data, "--bound", "jtip=0:0.1", "--starts", rc->starts, NULL);
        if (rc->algo)
            args_add(&a, "--algo", rc->algo, NULL);
        args_add(&a, "--params-out", pout, "--residuals-out", rout, NULL);
        struct run r;
        run_args(&r, &a, NULL, 0);
        if (!expect_ok(&r, what)) {
            run_free(&r);
            continue;
        }
        struct params p;
        if (read_params(&r, what, pout, &p)) {
            for (size_t i = 0; i < sizeof TRUTH / sizeof TRUTH[0]; i++) {
                long k = param_index(&p, TRUTH[i].name);
                if (!CHECK(&r, k >= 0, "%s: %s missing from %s", what, TRUTH[i].name, pout))
                    continue;
                double v = p.value[k], t = TRUTH[i].value;
                CHECK(&r, near(v, t, 0.03, 0), "%s: %s = %.6g, truth %g (3%%)", what, TRUTH[i].name,
                      v, t);
                CHECK(&r, p.has_se[k] && p.se[k] > 0,
                      "%s: stderr of %s is not a positive number", what, TRUTH[i].name);
                if (p.has_se[k])
                    CHECK(&r, fabs(v - t) <= 5 * p.se[k],
                          "%s: %s = %.6g is %.1f standard errors (%.3g) from the truth %g", what,
                          TRUTH[i].name, v, fabs(v - t) / p.se[k], p.se[k], t);
                CHECK(&r, p.lower[k] <= v && v <= p.upper[k],
                      "%s: %s = %g outside its bounds [%g, %g]", what, TRUTH[i].name, v,
                      p.lower[k], p.upper[k]);
            }
            long j = param_index(&p, "jtip");
            if (j >= 0)
                CHECK(&r, p.lower[j] == 0 && near(p.upper[j], 0.1, 1e-9, 0),
                      "%s: jtip bounds [%g, %g], want --bound jtip=0:0.1", what, p.lower[j], p.upper[j]);
            CHECK(&r, p.n == 4, "%s: %zu parameters in %s, want the 4 default free ones", what, p.n,
                  pout);
        }
        char *text = read_text_or_fail(data);
        size_t n = read_resid(&r, what, rout, rows, MAX_PEAKS);
        double rms = check_resid_rows(&r, what, text, rows, n, 1);
        CHECK(&r, rms >= 0.0025 && rms <= 0.008,
              "%s: RMS of residual_rel %.5f, want about the noise 0.005 (0.0025..0.008)", what, rms);
        free(text);
        run_free(&r);
    }
    end_test();
}

/* --noise 0: the fit recovers the truth almost exactly. */
static void test_noiseless_recovery(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    char data[PATH_CAP], pout[PATH_CAP], rout[PATH_CAP];
    if (!simulate("sim-exact.csv", "21", "0", data, sizeof data)) {
        end_test();
        return;
    }
    tmp_path(pout, sizeof pout, "exact.params.csv");
    tmp_path(rout, sizeof rout, "exact.residuals.csv");
    struct run r;
    flexid(&r, "fit", data, "--bound", "jtip=0:0.1", "--starts", "4", "--params-out", pout,
           "--residuals-out", rout, NULL);
    if (expect_ok(&r, "noiseless fit")) {
        struct params p;
        if (read_params(&r, "noiseless fit", pout, &p))
            for (size_t i = 0; i < sizeof TRUTH / sizeof TRUTH[0]; i++) {
                long k = param_index(&p, TRUTH[i].name);
                if (CHECK(&r, k >= 0, "noiseless fit: %s missing", TRUTH[i].name))
                    CHECK(&r, near(p.value[k], TRUTH[i].value, 1e-3, 0),
                          "noiseless fit: %s = %.8g, truth %g (0.1%%)", TRUTH[i].name, p.value[k],
                          TRUTH[i].value);
            }
        char *text = read_text_or_fail(data);
        size_t n = read_resid(&r, "noiseless fit", rout, rows, MAX_PEAKS);
        double rms = check_resid_rows(&r, "noiseless fit", text, rows, n, 1);
        CHECK(&r, rms < 1e-4, "noiseless fit: RMS of residual_rel %.3g, want < 1e-4", rms);
        free(text);
    }
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 2. The paper's Table 3 and the committed fit.
 * ---------------------------------------------------------------------------------------- */

static void check_committed_params(struct run *r, const char *what, const char *pout)
{
    struct params got, want;
    if (!read_params(r, what, pout, &got) ||
        !read_params(r, "committed fits/table3.params.csv", TABLE3_PARAMS, &want))
        return;
    check_same_params(r, what, &got, &want, 1e-6);
    for (size_t i = 0; i < want.n; i++) {
        long k = param_index(&got, want.name[i]);
        if (k < 0)
            continue;
        CHECK(r, got.has_se[k] == want.has_se[i] && (!want.has_se[i] || near(got.se[k], want.se[i], 1e-3, 0)),
              "%s: stderr of %s %g, committed %g", what, want.name[i], got.se[k], want.se[i]);
        CHECK(r, near(got.initial[k], want.initial[i], 1e-6, 0) &&
                     near(got.lower[k], want.lower[i], 1e-6, 0) &&
                     near(got.upper[k], want.upper[i], 1e-6, 0),
              "%s: %s initial/lower/upper %g %g %g, committed %g %g %g", what, want.name[i],
              got.initial[k], got.lower[k], got.upper[k], want.initial[i], want.lower[i],
              want.upper[i]);
    }
}

static void test_table3(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    char rout[PATH_CAP], pout[PATH_CAP];
    tmp_path(rout, sizeof rout, "t3.residuals.csv");
    tmp_path(pout, sizeof pout, "t3.params.csv");
    struct run r;
    flexid(&r, "fit", TABLE3, "--bound", "jtip=0:0.1", "--starts", "20", "--residuals-out", rout, NULL);
    if (expect_ok(&r, "table3 fit")) {
        char *text = read_text_or_fail(TABLE3);
        size_t n = read_resid(&r, "table3 fit", rout, rows, MAX_PEAKS);
        double rms = check_resid_rows(&r, "table3 fit", text, rows, n, 1);
        CHECK(&r, rms <= 0.08, "table3 fit: RMS of residual_rel %.4f, want <= 0.08 (model notes 6)", rms);
        CHECK(&r, rms > 0.01, "table3 fit: RMS of residual_rel %.4f: the paper's data cannot be "
                              "matched that well (model notes 6: about 8%%)", rms);
        for (size_t i = 0; i < n; i++)
            CHECK(&r, !strcmp(rows[i].family, "t"), "table3 fit: row %zu family \"%s\", want t", i + 1,
                  rows[i].family);
        free(text);
    }
    run_free(&r);

    /* The committed specification reproduces the committed result. */
    flexid(&r, "fit", TABLE3_FIT, "--params-out", pout, "--residuals-out", rout, NULL);
    if (expect_ok(&r, "fits/table3.fit")) {
        check_committed_params(&r, "fits/table3.fit", pout);
        char *got = slurp(rout, NULL), *want = read_text_or_fail(TABLE3_RESID);
        CHECK(&r, got && !strcmp(got, want), "fits/table3.fit: residuals differ from the committed "
                                             "%s:\n--- got\n%s--- committed\n%s", TABLE3_RESID,
              got ? got : "(none)", want);
        free(got);
        free(want);
    }
    run_free(&r);
    end_test();
}

/* A specification elsewhere: paths relative to its own directory; command line overrides it. */
static void test_spec_paths_and_overrides(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], data[PATH_CAP], spec[PATH_CAP], pout[PATH_CAP];
    tmp_subdir(dir, sizeof dir, "specdir");
    char *t3 = read_text_or_fail(TABLE3);
    snprintf(data, sizeof data, "%s/peaks.csv", dir);
    write_file(data, t3, strlen(t3));
    free(t3);
    tmp_path(pout, sizeof pout, "spec.params.csv");
    static const struct {
        const char *what, *text;
        const char *extra[8];
    } cases[] = {
        {"spec with a relative data path", "# copy of fits/table3.fit\ndata peaks.csv\n"
                                           "free k,kt,m,jtip\nbound jtip 0 0.1\nalgo bobyqa\n"
                                           "starts 20\nseed 1\n", {NULL}},
        {"spec defaults (free, algo) left out", "data peaks.csv\nbound jtip 0 0.1\nstarts 20\n",
         {NULL}},
        {"command line overrides starts and seed", "data peaks.csv\nbound jtip 0 0.1\nstarts 1\n"
                                                   "seed 5\n", {"--starts", "20", "--seed", "1", NULL}},
        {"command line overrides a bound", "data peaks.csv\nbound jtip 0 0.5\nstarts 20\n",
         {"--bound", "jtip=0:0.1", NULL}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(spec, sizeof spec, "%s/case%zu.fit", dir, i);
        write_file(spec, cases[i].text, strlen(cases[i].text));
        unlink(pout);
        struct args a = {0};
        args_add(&a, "fit", spec, NULL);
        args_list(&a, cases[i].extra);
        args_add(&a, "--params-out", pout, NULL);
        struct run r;
        run_args(&r, &a, NULL, 0);
        if (expect_ok(&r, cases[i].what))
            check_committed_params(&r, cases[i].what, pout);
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 3. Determinism.
 * ---------------------------------------------------------------------------------------- */

static void test_determinism(void **state)
{
    (void)state;
    char data[PATH_CAP], pout[PATH_CAP], rout[PATH_CAP];
    if (!simulate("sim-det.csv", "11", "0.005", data, sizeof data)) {
        end_test();
        return;
    }
    tmp_path(pout, sizeof pout, "det.params.csv");
    tmp_path(rout, sizeof rout, "det.residuals.csv");
    static const char *const threads[] = {"1", "2", "2", "1"};
    char *first_out = NULL, *first_p = NULL, *first_r = NULL;
    for (size_t i = 0; i < 4; i++) {
        unlink(pout);
        unlink(rout);
        struct run r;
        flexid(&r, "fit", data, "--bound", "jtip=0:0.1", "--starts", "6", "--seed", "3", "--cv",
               "--threads", threads[i], "--params-out", pout, "--residuals-out", rout, NULL);
        if (!expect_ok(&r, "determinism run")) {
            run_free(&r);
            continue;
        }
        char *p = slurp(pout, NULL), *res = slurp(rout, NULL);
        CHECK(&r, p && res, "determinism run: outputs not written");
        if (!first_out) {
            first_out = strdup(r.out);
            first_p = p;
            first_r = res;
            run_free(&r);
            continue;
        }
        CHECK(&r, !strcmp(r.out, first_out),
              "--threads %s: stdout differs from the first run (--threads 1):\n--- first\n%s",
              threads[i], first_out);
        CHECK(&r, p && !strcmp(p, first_p), "--threads %s: params-out differs:\n%s--- first\n%s",
              threads[i], p ? p : "(none)", first_p);
        CHECK(&r, res && !strcmp(res, first_r), "--threads %s: residuals-out differs", threads[i]);
        free(p);
        free(res);
        run_free(&r);
    }
    free(first_out);
    free(first_p);
    free(first_r);

    /* The same simulate seed writes the same file. */
    char a[PATH_CAP], b[PATH_CAP];
    if (simulate("sim-det-a.csv", "7", "0.005", a, sizeof a) &&
        simulate("sim-det-b.csv", "7", "0.005", b, sizeof b)) {
        char *ta = slurp(a, NULL), *tb = slurp(b, NULL);
        CHECK(NULL, ta && tb && !strcmp(ta, tb), "simulate --seed 7 twice: %s and %s differ", a, b);
        free(ta);
        free(tb);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 4-5. The report, warnings and cross-validation.
 * ---------------------------------------------------------------------------------------- */

/* Some number on a line mentioning RMS equals rms (as a fraction or in percent, 2 decimals). */
static int report_has_rms(const char *out, double rms)
{
    for (const char *line = out; *line;) {
        const char *end = strchr(line, '\n');
        size_t len = end ? (size_t)(end - line) : strlen(line);
        char copy[1024];
        snprintf(copy, sizeof copy, "%.*s", (int)(len < sizeof copy ? len : sizeof copy - 1), line);
        if (find_ci(copy, "rms")) {
            for (char *p = copy; *p; p++) {
                if (!((*p >= '0' && *p <= '9') || *p == '.'))
                    continue;
                char *e;
                double v = strtod(p, &e);
                if (e == p)
                    continue;
                if (fabs(v - 100 * rms) <= 0.006 || fabs(v - rms) <= 6e-5)
                    return 1;
                p = e - 1;
            }
        }
        line += len + (end ? 1 : 0);
    }
    return 0;
}

static void test_report(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    char rout[PATH_CAP];
    tmp_path(rout, sizeof rout, "report.residuals.csv");
    struct run r;
    flexid(&r, "fit", TABLE3, "--bound", "jtip=0:0.1", "--starts", "20", "--residuals-out", rout, NULL);
    if (expect_ok(&r, "table3 report")) {
        static const struct {
            const char *what;
            const char *words[4];
        } parts[] = {
            {"a before table", {"before", NULL}},
            {"an after table", {"after", NULL}},
            {"an RMS line", {"rms", NULL}},
            {"standard errors", {"stderr", "standard error", "std. err", "std err"}},
            {"correlations", {"correlation", NULL}},
            {"singular values", {"singular", NULL}},
        };
        for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++) {
            int found = 0;
            for (size_t k = 0; k < 4 && parts[i].words[k]; k++)
                found |= find_ci(r.out, parts[i].words[k]) != NULL;
            CHECK(&r, found, "table3 report: no %s (looked for \"%s\")", parts[i].what,
                  parts[i].words[0]);
        }
        const char *before = find_ci(r.out, "before"), *after = find_ci(r.out, "after");
        CHECK(&r, before && after && before < after, "table3 report: the before part does not "
                                                     "precede the after part");
        char *text = read_text_or_fail(TABLE3);
        size_t n = read_resid(&r, "table3 report", rout, rows, MAX_PEAKS);
        double rms = check_resid_rows(&r, "table3 report", text, rows, n, 1);
        CHECK(&r, report_has_rms(r.out, rms),
              "table3 report: no RMS line shows the residuals' RMS %.4f (%.2f%%)", rms, 100 * rms);
        for (size_t i = 0; i < n; i++) {
            char mv[32];
            snprintf(mv, sizeof mv, "%.4f", rows[i].measured);
            CHECK(&r, strstr(r.out, mv) != NULL, "table3 report: measured %s of row %zu not shown",
                  mv, i + 1);
        }
        CHECK(&r, !find_ci(r.out, "leave-one"), "table3 report without --cv has a cross-validation");
        free(text);
    }
    run_free(&r);

    /* A well-determined fit does not claim that something is undetermined. */
    char data[PATH_CAP];
    if (simulate("sim-report.csv", "12", "0.005", data, sizeof data)) {
        flexid(&r, "fit", data, "--bound", "jtip=0:0.1", "--starts", "4", NULL);
        if (expect_ok(&r, "synthetic report")) {
            CHECK(&r, !find_ci(r.out, "undetermined") && !find_ci(r.out, "not determine"),
                  "synthetic report: claims an undetermined parameter where the data fix all four");
        }
        run_free(&r);
    }
    end_test();
}

static void test_undetermined_warning(void **state)
{
    (void)state;
    char one[PATH_CAP], two[PATH_CAP], pout[PATH_CAP];
    tmp_text(one, sizeof one, "one-peak.csv",
             "config,theta1_deg,theta2_deg,theta3_deg,family,freq\nc1,0,56.27,62.20,t,2.22\n");
    tmp_text(two, sizeof two, "two-peaks-locked.csv",
             "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma,lock\n"
             "c1,0,56.27,62.20,t,2.22,,2 3\nc1,0,56.27,62.20,t,10.3,,2 3\n");
    tmp_path(pout, sizeof pout, "undet.params.csv");
    static const struct {
        const char *what;
        const char *data; /* NULL: one, "2": two, else a path */
        const char *extra[8];
    } cases[] = {
        {"table3 with inertias free", TABLE3,
         {"--free", "k,kt,m,jtip,j1,j2,j3", "--bound", "jtip=0:0.1", "--starts", "2", NULL}},
        {"a single peak", NULL, {NULL}},
        {"two peaks, four free", "2", {"--starts", "2", NULL}},
        {"stiffness and all inertias", TABLE3, {"--free", "k,kt,kt3,m,j1,j2,j3", NULL}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const char *data = !cases[i].data ? one : !strcmp(cases[i].data, "2") ? two : cases[i].data;
        unlink(pout);
        struct args a = {0};
        args_add(&a, "fit", data, NULL);
        args_list(&a, cases[i].extra);
        args_add(&a, "--params-out", pout, NULL);
        struct run r;
        run_args(&r, &a, NULL, 0);
        if (expect_ok(&r, cases[i].what)) {
            struct buf all = {0};
            buf_add(&all, r.out, r.out_len);
            buf_add(&all, r.err, r.err_len);
            int warns = find_ci(all.p, "warn") != NULL;
            int about = find_ci(all.p, "not determine") || find_ci(all.p, "undetermined") ||
                        find_ci(all.p, "unidentif") || find_ci(all.p, "not identif") ||
                        find_ci(all.p, "cannot separate");
            CHECK(&r, warns && about, "%s: no warning about undetermined parameters", cases[i].what);
            free(all.p);
            struct params p;
            read_params(&r, cases[i].what, pout, &p); /* checks for NaN there too */
        }
        run_free(&r);
    }
    end_test();
}

/* Lines after the cross-validation heading whose first token is the config id. */
static size_t cv_lines(const char *section, const char *id)
{
    size_t n = 0, idlen = strlen(id);
    const char *line = strchr(section, '\n');
    while (line && *++line) {
        while (*line == ' ')
            line++;
        if (!strncmp(line, id, idlen) && (line[idlen] == ' ' || line[idlen] == '\t' ||
                                          line[idlen] == ',' || line[idlen] == ':'))
            n++;
        line = strchr(line, '\n');
    }
    return n;
}

static void test_cv(void **state)
{
    (void)state;
    char data[PATH_CAP];
    if (!simulate("sim-cv.csv", "12", "0.005", data, sizeof data)) {
        end_test();
        return;
    }
    static const char *const t3_ids[] = {"c1", "c2", "c3", "c4", NULL};
    static const char *const sim_ids[] = {"s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", NULL};
    const struct {
        const char *what, *data;
        const char *const *ids;
    } cases[] = {{"table3 --cv", TABLE3, t3_ids}, {"synthetic --cv", data, sim_ids}};
    for (size_t i = 0; i < 2; i++) {
        struct run r;
        flexid(&r, "fit", cases[i].data, "--bound", "jtip=0:0.1", "--starts", "4", "--cv", NULL);
        if (expect_ok(&r, cases[i].what)) {
            const char *sec = find_ci(r.out, "leave-one");
            if (!sec)
                sec = find_ci(r.out, "leave one");
            if (CHECK(&r, sec != NULL, "%s: no leave-one-configuration-out section", cases[i].what))
                for (const char *const *id = cases[i].ids; *id; id++) {
                    size_t n = cv_lines(sec, *id);
                    CHECK(&r, n == 1, "%s: %zu lines for config %s in the cross-validation "
                                      "section, want 1", cases[i].what, n, *id);
                }
        }
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 6. Output files.
 * ---------------------------------------------------------------------------------------- */

/* Table 3 with its peaks in another order (configs interleaved). */
static char *table3_shuffled(void)
{
    static const size_t order[] = {7, 0, 9, 5, 2, 6, 3, 10, 1, 4, 8};
    char *t3 = read_text_or_fail(TABLE3);
    const char *lines[64];
    size_t n = 0, header = SIZE_MAX;
    struct buf b = {0};
    buf_add(&b, "", 0);
    for (char *p = t3; *p && n < 64;) {
        char *e = strchr(p, '\n');
        if (*p == '#') {
            /* comments kept in place */
        } else if (header == SIZE_MAX) {
            header = n;
        }
        lines[n++] = p;
        if (!e)
            break;
        *e = '\0';
        p = e + 1;
    }
    for (size_t i = 0; i <= header && i < n; i++) {
        buf_str(&b, lines[i]);
        buf_str(&b, "\n");
    }
    for (size_t i = 0; i < sizeof order / sizeof order[0]; i++)
        if (header + 1 + order[i] < n) {
            buf_str(&b, lines[header + 1 + order[i]]);
            buf_str(&b, "\n");
        }
    free(t3);
    return b.p;
}

static void test_output_files(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    char data[PATH_CAP], pout[PATH_CAP], rout[PATH_CAP], pref[PATH_CAP], pq[PATH_CAP], rq[PATH_CAP];
    char *shuffled = table3_shuffled();
    tmp_text(data, sizeof data, "shuffled.csv", shuffled);
    tmp_path(pout, sizeof pout, "out.params.csv");
    tmp_path(rout, sizeof rout, "out.residuals.csv");
    tmp_path(pref, sizeof pref, "out-ref.params.csv");
    tmp_path(pq, sizeof pq, "quiet.params.csv");
    tmp_path(rq, sizeof rq, "quiet.residuals.csv");

    struct run r;
    flexid(&r, "fit", data, "--free", "m,k,jtip", "--bound", "jtip=0:0.1", "--starts", "4",
           "--params-out", pout, "--residuals-out", rout, NULL);
    if (expect_ok(&r, "shuffled table3")) {
        size_t n = read_resid(&r, "shuffled table3", rout, rows, MAX_PEAKS);
        check_resid_rows(&r, "shuffled table3", shuffled, rows, n, 1);
        struct params p;
        if (read_params(&r, "shuffled table3", pout, &p)) {
            CHECK(&r, p.n == 3 && param_index(&p, "m") >= 0 && param_index(&p, "k") >= 0 &&
                          param_index(&p, "jtip") >= 0,
                  "shuffled table3: params-out does not hold exactly m, k, jtip (%zu rows)", p.n);
            long kt = param_index(&p, "kt");
            CHECK(&r, kt < 0, "shuffled table3: kt is not free but is in params-out");
            for (size_t i = 0; i < p.n; i++)
                CHECK(&r, p.lower[i] <= p.value[i] && p.value[i] <= p.upper[i] &&
                              p.lower[i] <= p.initial[i] && p.initial[i] <= p.upper[i],
                      "shuffled table3: %s value %g initial %g outside [%g, %g]", p.name[i],
                      p.value[i], p.initial[i], p.lower[i], p.upper[i]);
            long k = param_index(&p, "k"), m = param_index(&p, "m");
            /* Default bounds [v/20, 20 v] around the initial value (fit-format.md). */
            if (k >= 0)
                CHECK(&r, near(p.lower[k], p.initial[k] / 20, 2e-3, 0) &&
                              near(p.upper[k], p.initial[k] * 20, 2e-3, 0),
                      "k bounds [%g, %g] for initial %g, want [v/20, 20 v]", p.lower[k], p.upper[k],
                      p.initial[k]);
            if (m >= 0)
                CHECK(&r, near(p.lower[m], p.initial[m] / 20, 2e-3, 0) &&
                              near(p.upper[m], p.initial[m] * 20, 2e-3, 0),
                      "m bounds [%g, %g] for initial %g, want [v/20, 20 v]", p.lower[m], p.upper[m],
                      p.initial[m]);
        }
    }
    run_free(&r);

    /* The order of the rows does not change the answer. */
    flexid(&r, "fit", TABLE3, "--free", "m,k,jtip", "--bound", "jtip=0:0.1", "--starts", "4",
           "--params-out", pref, NULL);
    if (expect_ok(&r, "table3 in file order")) {
        struct params a, b;
        if (read_params(&r, "table3 in file order", pref, &a) &&
            read_params(&r, "shuffled table3", pout, &b))
            check_same_params(&r, "shuffled vs file order", &b, &a, 1e-5);
    }
    run_free(&r);

    /* --quiet: nothing on stdout, the same files. */
    flexid(&r, "fit", data, "--free", "m,k,jtip", "--bound", "jtip=0:0.1", "--starts", "4",
           "--quiet", "--params-out", pq, "--residuals-out", rq, NULL);
    CHECK(&r, r.status == 0, "--quiet: exit status %d, want 0", r.status);
    CHECK(&r, r.out_len == 0, "--quiet: %zu bytes on stdout, want none", r.out_len);
    char *a1 = slurp(pout, NULL), *a2 = slurp(pq, NULL), *b1 = slurp(rout, NULL), *b2 = slurp(rq, NULL);
    CHECK(&r, a1 && a2 && !strcmp(a1, a2), "--quiet: params-out differs from the run without it");
    CHECK(&r, b1 && b2 && !strcmp(b1, b2), "--quiet: residuals-out differs from the run without it");
    free(a1);
    free(a2);
    free(b1);
    free(b2);
    run_free(&r);
    free(shuffled);
    end_test();
}

/* More peaks than the model has modes of the family: the extra ones stay unpaired, with empty
 * predicted and model_mode, and still get their row in input order. */
static void test_unpaired_peaks(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    static const char text[] =
        "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma,lock\n"
        "c1,0,56.27,62.20,t,2.22,,2 3\nc1,0,56.27,62.20,t,10.3,,2 3\nc1,0,56.27,62.20,t,13.6,,2 3\n"
        "c4,0,90.0,0.00,t,3.29,,2 3\nc4,0,90.0,0.00,t,14.4,,2 3\nc4,0,90.0,0.00,t,20,,2 3\n"
        "c4,0,90.0,0.00,t,25,,2 3\nc4,0,90.0,0.00,t,30,,2 3\nc4,0,90.0,0.00,t,35,,2 3\n"
        "c4,0,90.0,0.00,t,40,,2 3\nc4,0,90.0,0.00,t,45,,2 3\nc4,0,90.0,0.00,t,50,,2 3\n";
    char data[PATH_CAP], rout[PATH_CAP];
    tmp_text(data, sizeof data, "unpaired.csv", text);
    tmp_path(rout, sizeof rout, "unpaired.residuals.csv");
    struct run r;
    flexid(&r, "fit", data, "--bound", "jtip=0:0.1", "--starts", "2", "--residuals-out", rout, NULL);
    if (expect_ok(&r, "more peaks than modes")) {
        size_t n = read_resid(&r, "more peaks than modes", rout, rows, MAX_PEAKS);
        check_resid_rows(&r, "more peaks than modes", text, rows, n, 0);
        size_t unpaired = 0;
        for (size_t i = 0; i < n; i++)
            unpaired += !rows[i].paired;
        CHECK(&r, unpaired >= 4, "more peaks than modes: %zu unpaired rows, want at least 4 of the "
                                 "9 peaks of c4 (a locked arm has a few tangential modes)", unpaired);
        CHECK(&r, unpaired < n, "more peaks than modes: no peak paired at all");
        char *csv = slurp(rout, NULL);
        struct csv c;
        csv_parse(&c, csv ? csv : "");
        for (size_t i = 1; i < c.n; i++) {
            int pe = !*csv_get(&c, i, 6), me = !*csv_get(&c, i, 7);
            CHECK(&r, pe == me, "more peaks than modes: row %zu has predicted \"%s\" but model_mode "
                                "\"%s\" (both or neither empty)", i + 1, csv_get(&c, i, 6),
                  csv_get(&c, i, 7));
        }
        csv_free(&c);
        free(csv);
    }
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 7. Atomic outputs.
 * ---------------------------------------------------------------------------------------- */

static const char OLD_PARAMS[] = "old params, keep me\n";
static const char OLD_RESID[] = "old residuals, keep me\n";

static void check_kept(struct run *r, const char *what, const char *path, const char *old)
{
    char *now = slurp(path, NULL);
    CHECK(r, now && !strcmp(now, old), "%s: %s was changed: now \"%.200s\", was \"%s\"", what, path,
          now ? now : "(removed)", old);
    free(now);
}

static void check_only_entries(struct run *r, const char *what, const char *dir, size_t want)
{
    size_t n;
    char *names = dir_entries(dir, &n);
    CHECK(r, n == want, "%s: %s holds %zu entries (%s), want %zu: temporary files left behind?",
          what, dir, n, names, want);
    free(names);
}

static void test_atomic_outputs(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], pout[PATH_CAP], rout[PATH_CAP], bad[PATH_CAP], missing[PATH_CAP];
    tmp_subdir(dir, sizeof dir, "atomic");
    snprintf(pout, sizeof pout, "%s/p.csv", dir);
    snprintf(rout, sizeof rout, "%s/r.csv", dir);
    tmp_text(bad, sizeof bad, "atomic-bad.csv",
             "config,theta1_deg,theta2_deg,theta3_deg,family,freq\nc1,0,56.27,62.20,t,2.22\n"
             "c1,0,56.27,62.20,t,abc\n");
    static const struct {
        const char *what;
        const char *args[8]; /* "BAD" stands for the bad data file */
    } failing[] = {
        {"bad data file", {"BAD", NULL}},
        {"--starts 0", {TABLE3, "--starts", "0", NULL}},
        {"unknown --free name", {TABLE3, "--free", "k,nosuch", NULL}},
        {"missing data file", {"/nonexistent/peaks.csv", NULL}},
    };
    for (size_t i = 0; i < sizeof failing / sizeof failing[0]; i++) {
        write_file(pout, OLD_PARAMS, strlen(OLD_PARAMS));
        write_file(rout, OLD_RESID, strlen(OLD_RESID));
        struct args a = {0};
        args_add(&a, "fit", NULL);
        for (size_t k = 0; failing[i].args[k]; k++)
            args_add(&a, strcmp(failing[i].args[k], "BAD") ? failing[i].args[k] : bad, NULL);
        args_add(&a, "--params-out", pout, "--residuals-out", rout, NULL);
        struct run r;
        run_args(&r, &a, NULL, 0);
        expect_bad(&r, failing[i].what, NULL, NULL);
        check_kept(&r, failing[i].what, pout, OLD_PARAMS);
        check_kept(&r, failing[i].what, rout, OLD_RESID);
        check_only_entries(&r, failing[i].what, dir, 2);
        run_free(&r);
    }

    /* An output in a directory that does not exist: exit 2 naming it, the other output kept. */
    snprintf(missing, sizeof missing, "%s/no-such-dir/out.csv", dir);
    for (int which = 0; which < 2; which++) {
        write_file(pout, OLD_PARAMS, strlen(OLD_PARAMS));
        write_file(rout, OLD_RESID, strlen(OLD_RESID));
        struct run r;
        const char *what = which ? "--residuals-out in a missing directory"
                                 : "--params-out in a missing directory";
        flexid(&r, "fit", TABLE3, "--bound", "jtip=0:0.1", "--params-out", which ? pout : missing,
               "--residuals-out", which ? missing : rout, NULL);
        CHECK(&r, r.status == 2, "%s: exit status %d, want 2", what, r.status);
        CHECK(&r, strstr(r.err, missing) != NULL, "%s: stderr does not name %s", what, missing);
        check_kept(&r, what, which ? pout : rout, which ? OLD_PARAMS : OLD_RESID);
        check_only_entries(&r, what, dir, 2);
        run_free(&r);
    }

    /* A good run replaces both files and leaves nothing else behind. */
    write_file(pout, OLD_PARAMS, strlen(OLD_PARAMS));
    write_file(rout, OLD_RESID, strlen(OLD_RESID));
    struct run r;
    flexid(&r, "fit", TABLE3, "--bound", "jtip=0:0.1", "--params-out", pout, "--residuals-out", rout,
           NULL);
    if (expect_ok(&r, "good run over old outputs")) {
        char *p = slurp(pout, NULL), *res = slurp(rout, NULL);
        CHECK(&r, p && !strncmp(p, PARAMS_HEADER, strlen(PARAMS_HEADER)),
              "good run: %s not replaced: \"%.100s\"", pout, p ? p : "(none)");
        CHECK(&r, res && !strncmp(res, RESID_HEADER, strlen(RESID_HEADER)),
              "good run: %s not replaced: \"%.100s\"", rout, res ? res : "(none)");
        free(p);
        free(res);
        check_only_entries(&r, "good run", dir, 2);
    }
    run_free(&r);

    /* simulate --out is atomic too. */
    char sim[PATH_CAP];
    snprintf(sim, sizeof sim, "%s/sim.csv", dir);
    write_file(sim, OLD_RESID, strlen(OLD_RESID));
    flexid(&r, "simulate", "--configs", "0", "--out", sim, NULL);
    expect_bad(&r, "simulate --configs 0 --out over an old file", NULL, NULL);
    check_kept(&r, "simulate --configs 0", sim, OLD_RESID);
    check_only_entries(&r, "simulate --configs 0", dir, 3);
    run_free(&r);
    flexid(&r, "simulate", "--out", missing, NULL);
    CHECK(&r, r.status == 2, "simulate --out in a missing directory: exit status %d, want 2", r.status);
    CHECK(&r, strstr(r.err, missing) != NULL, "simulate --out: stderr does not name %s", missing);
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 8. Bad input.
 * ---------------------------------------------------------------------------------------- */

#define HDR "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma,lock\n"
/* Lines 1-5; the row under test is line 6, then one more good row. */
#define PRE "# peaks for a bad-input test\n" HDR "c1,0,56.27,62.20,t,2.22,,2 3\n" \
            "c1,0,56.27,62.20,t,10.3,,2 3\nc2,0,111.82,36.23,t,1.98,,2 3\n"
#define POST "c2,0,111.82,36.23,t,9.06,,2 3\n"
#define ROW6(row) PRE row "\n" POST
#define MHDR "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma,lock,mode\n"
#define MPRE "# peaks with a mode column\n" MHDR "c1,0,56.27,62.20,t,2.22,,2 3,\n" \
             "c1,0,56.27,62.20,t,10.3,,2 3,\nc2,0,111.82,36.23,t,1.98,,2 3,\n"
#define MROW6(row) MPRE row "\n" "c2,0,111.82,36.23,t,9.06,,2 3,\n"

struct bad_data {
    const char *what;
    const char *text;
    int line;          /* the line at fault, 0: the file as a whole */
    const char *must2; /* also in the message (e.g. the missing column), or NULL */
};

static const struct bad_data BAD_DATA[] = {
    {"empty file", "", 0, NULL},
    {"header only", HDR, 0, NULL},
    {"comments only", "# nothing\n# here\n", 0, NULL},
    {"missing column freq", "config,theta1_deg,theta2_deg,theta3_deg,family\nc1,0,56.27,62.20,t\n",
     0, "freq"},
    {"missing column family", "config,theta1_deg,theta2_deg,theta3_deg,freq\nc1,0,56.27,62.20,2.22\n",
     0, "family"},
    {"missing column config", "theta1_deg,theta2_deg,theta3_deg,family,freq\n0,56.27,62.20,t,2.22\n",
     0, "config"},
    {"missing column theta2_deg", "config,theta1_deg,theta3_deg,family,freq\nc1,0,62.20,t,2.22\n", 0,
     "theta2_deg"},
    {"text in freq", ROW6("c3,0,77.64,25.95,t,abc,,2 3"), 6, NULL},
    {"freq with trailing text", ROW6("c3,0,77.64,25.95,t,2.96x,,2 3"), 6, NULL},
    {"freq nan", ROW6("c3,0,77.64,25.95,t,nan,,2 3"), 6, NULL},
    {"freq NaN", ROW6("c3,0,77.64,25.95,t,NaN,,2 3"), 6, NULL},
    {"freq inf", ROW6("c3,0,77.64,25.95,t,inf,,2 3"), 6, NULL},
    {"freq -inf", ROW6("c3,0,77.64,25.95,t,-inf,,2 3"), 6, NULL},
    {"freq overflowing 1e999", ROW6("c3,0,77.64,25.95,t,1e999,,2 3"), 6, NULL},
    {"freq 0", ROW6("c3,0,77.64,25.95,t,0,,2 3"), 6, NULL},
    {"freq negative", ROW6("c3,0,77.64,25.95,t,-2.96,,2 3"), 6, NULL},
    {"freq empty", ROW6("c3,0,77.64,25.95,t,,,2 3"), 6, NULL},
    {"freq \"0,5\" quoted", ROW6("c3,0,77.64,25.95,t,\"0,5\",,2 3"), 6, NULL},
    {"theta1 text", ROW6("c3,abc,77.64,25.95,t,2.96,,2 3"), 6, NULL},
    {"theta3 nan", ROW6("c3,0,77.64,nan,t,2.96,,2 3"), 6, NULL},
    {"sigma negative", ROW6("c3,0,77.64,25.95,t,2.96,-0.01,2 3"), 6, NULL},
    {"sigma zero", ROW6("c3,0,77.64,25.95,t,2.96,0,2 3"), 6, NULL},
    {"sigma text", ROW6("c3,0,77.64,25.95,t,2.96,abc,2 3"), 6, NULL},
    {"sigma inf", ROW6("c3,0,77.64,25.95,t,2.96,inf,2 3"), 6, NULL},
    {"short row", ROW6("c3,0,77.64,25.95,t"), 6, NULL},
    {"row one field short", ROW6("c3,0,77.64,25.95,t,2.96,"), 6, NULL},
    {"long row (extra field)", ROW6("c3,0,77.64,25.95,t,2.96,,2 3,9"), 6, NULL},
    {"conflicting angles in a config", ROW6("c1,0,56.27,62.30,t,13.6,,2 3"), 6, NULL},
    {"conflicting theta1 in a config", ROW6("c1,5,56.27,62.20,t,13.6,,2 3"), 6, NULL},
    {"conflicting lock in a config", ROW6("c1,0,56.27,62.20,t,13.6,,2"), 6, NULL},
    /* x is the ignore marker of the interface ("Trustworthy fits"): another letter is refused */
    {"unknown family q", ROW6("c3,0,77.64,25.95,q,2.96,,2 3"), 6, NULL},
    {"unterminated quote", PRE "c3,\"0,77.64,25.95,t,2.96,,2 3\n", 6, NULL},
    {"lock naming joint 4", ROW6("c3,0,77.64,25.95,t,2.96,,2 4"), 6, NULL},
    {"lock joint 0", ROW6("c3,0,77.64,25.95,t,2.96,,0"), 6, NULL},
    {"lock text", ROW6("c3,0,77.64,25.95,t,2.96,,two"), 6, NULL},
    {"mode pin 0", MROW6("c3,0,77.64,25.95,t,2.96,,2 3,0"), 6, NULL},
    {"mode pin abc", MROW6("c3,0,77.64,25.95,t,2.96,,2 3,abc"), 6, NULL},
    {"mode pin -1", MROW6("c3,0,77.64,25.95,t,2.96,,2 3,-1"), 6, NULL},
    {"mode pin 1.5", MROW6("c3,0,77.64,25.95,t,2.96,,2 3,1.5"), 6, NULL},
};

/* Runs `flexid fit PATH` on bad content and checks exit 2 and the PATH[:LINE] message. */
static void check_bad_data(const char *what, const char *name, const void *data, size_t len, int line,
                           const char *must2)
{
    char path[PATH_CAP], where[PATH_CAP + 16];
    tmp_file(path, sizeof path, name, data, len);
    if (line)
        snprintf(where, sizeof where, "%s:%d:", path, line);
    else
        snprintf(where, sizeof where, "%s", path);
    struct run r;
    flexid(&r, "fit", path, NULL);
    expect_bad(&r, what, where, must2);
    run_free(&r);
}

static uint32_t g_rng = 12345u;

static uint32_t rng_next(void)
{
    g_rng = g_rng * 1664525u + 1013904223u;
    return g_rng >> 8;
}

static void test_bad_data(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof BAD_DATA / sizeof BAD_DATA[0]; i++) {
        char name[64];
        snprintf(name, sizeof name, "bad-%02zu.csv", i);
        check_bad_data(BAD_DATA[i].what, name, BAD_DATA[i].text, strlen(BAD_DATA[i].text),
                       BAD_DATA[i].line, BAD_DATA[i].must2);
    }

    /* Binary garbage: a whole file of random bytes, NULs included. */
    unsigned char junk[4096];
    for (size_t i = 0; i < sizeof junk; i++)
        junk[i] = (unsigned char)(rng_next() & 0xff);
    junk[0] = 0x8f;
    junk[10] = 0;
    check_bad_data("binary garbage file", "garbage.csv", junk, sizeof junk, 0, NULL);

    /* A row of random bytes (NUL included, no line end or quote) at line 6. */
    struct buf b = {0};
    buf_str(&b, PRE);
    buf_str(&b, "c3,");
    for (int i = 0; i < 300; i++) {
        unsigned char ch = (unsigned char)(rng_next() & 0xff);
        if (ch == '\n' || ch == '\r' || ch == '"')
            ch = 0x01;
        if (i == 7)
            ch = 0;
        buf_add(&b, &ch, 1);
    }
    buf_str(&b, "\n" POST);
    check_bad_data("row of binary garbage", "garbage-row.csv", b.p, b.n, 6, NULL);
    free(b.p);

    /* A multi-megabyte field: 3 MB of digits in freq. */
    struct buf big = {0};
    buf_str(&big, PRE "c3,0,77.64,25.95,t,");
    static char digits[65536];
    memset(digits, '7', sizeof digits);
    for (size_t n = 0; n < 3u * 1024 * 1024; n += sizeof digits)
        buf_add(&big, digits, sizeof digits);
    buf_str(&big, ",,2 3\n" POST);
    check_bad_data("3 MB of digits in freq", "bigfield.csv", big.p, big.n, 6, NULL);
    free(big.p);
    end_test();
}

struct bad_option {
    const char *what;
    const char *args[10]; /* after "fit" */
    const char *must;     /* in the message, or NULL */
};

static const struct bad_option BAD_OPTIONS[] = {
    {"unknown --free name", {TABLE3, "--free", "k,nosuch", NULL}, "nosuch"},
    {"only an unknown --free name", {TABLE3, "--free", "frobs", NULL}, "frobs"},
    {"--free naming a parameter twice", {TABLE3, "--free", "k,kt,k", NULL}, NULL},
    {"--free empty", {TABLE3, "--free", "", NULL}, NULL},
    {"--bound lower > upper", {TABLE3, "--bound", "k=2:1", NULL}, NULL},
    {"--bound lower = upper", {TABLE3, "--bound", "k=1:1", NULL}, NULL},
    {"--bound without a range", {TABLE3, "--bound", "k=1", NULL}, NULL},
    {"--bound without a name", {TABLE3, "--bound", "0:1", NULL}, NULL},
    {"--bound text", {TABLE3, "--bound", "k=a:b", NULL}, NULL},
    {"--bound nan", {TABLE3, "--bound", "k=nan:2", NULL}, NULL},
    {"--bound for a parameter not free", {TABLE3, "--bound", "j1=0.001:1", NULL}, "j1"},
    {"--bound for an unknown parameter", {TABLE3, "--bound", "nosuch=0:1", NULL}, "nosuch"},
    {"--bound negative stiffness", {TABLE3, "--bound", "k=-1:2", NULL}, NULL},
    {"unknown --algo", {TABLE3, "--algo", "nosuchalgo", NULL}, "nosuchalgo"},
    {"--starts 0", {TABLE3, "--starts", "0", NULL}, NULL},
    {"--starts -1", {TABLE3, "--starts", "-1", NULL}, NULL},
    {"--starts abc", {TABLE3, "--starts", "abc", NULL}, NULL},
    {"--starts 2x", {TABLE3, "--starts", "2x", NULL}, NULL},
    {"--seed -1", {TABLE3, "--seed", "-1", NULL}, NULL},
    {"--seed abc", {TABLE3, "--seed", "abc", NULL}, NULL},
    {"--maxeval 0", {TABLE3, "--maxeval", "0", NULL}, NULL},
    {"--unit furlongs", {TABLE3, "--unit", "furlongs", NULL}, NULL},
    {"--set unknown parameter", {TABLE3, "--set", "nosuch=1", NULL}, "nosuch"},
    {"--set not a number", {TABLE3, "--set", "k=abc", NULL}, NULL},
    {"--starts without a value", {TABLE3, "--starts", NULL}, NULL},
    {"unknown option", {TABLE3, "--frobnicate", NULL}, "--frobnicate"},
    {"missing data file", {"/nonexistent/dir/peaks.csv", NULL}, "/nonexistent/dir/peaks.csv"},
    {"no data file", {NULL}, NULL},
    {"two data files", {TABLE3, TABLE3, NULL}, NULL},
};

static void test_bad_options(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof BAD_OPTIONS / sizeof BAD_OPTIONS[0]; i++) {
        struct args a = {0};
        args_add(&a, "fit", NULL);
        args_list(&a, BAD_OPTIONS[i].args);
        struct run r;
        run_args(&r, &a, NULL, 0);
        expect_bad(&r, BAD_OPTIONS[i].what, BAD_OPTIONS[i].must, NULL);
        run_free(&r);
    }
    end_test();
}

struct bad_spec {
    const char *what;
    const char *text;
    int line;          /* 0: the message names the spec file only */
    const char *must;  /* instead of SPEC[:LINE], when set: this name in the message */
};

static const struct bad_spec BAD_SPECS[] = {
    {"unknown statement", "# a spec\ndata peaks.csv\nfrobnicate 1\n", 3, NULL},
    {"no data line", "# a spec\nfree k,kt\nstarts 2\n", 0, NULL},
    {"starts abc", "data peaks.csv\nstarts abc\n", 2, NULL},
    {"starts 0", "data peaks.csv\n\nstarts 0\n", 3, NULL},
    {"starts without a value", "data peaks.csv\nstarts\n", 2, NULL},
    {"seed with an extra value", "data peaks.csv\nseed 1 2\n", 2, NULL},
    {"bound lower >= upper", "data peaks.csv\n# comment\n\nbound k 2 1\n", 4, NULL},
    {"bound lower = upper", "data peaks.csv\nbound k 1 1\n", 2, NULL},
    {"bound not numeric", "data peaks.csv\nbound k x 1\n", 2, NULL},
    {"bound missing a value", "data peaks.csv\nbound k 1\n", 2, NULL},
    {"free unknown name", "data peaks.csv\nfree k,nosuch\n", 2, NULL},
    {"algo unknown", "data peaks.csv\nalgo nosuchalgo\n", 2, NULL},
    {"unit unknown", "data peaks.csv\nunit furlongs\n", 2, NULL},
    {"set unknown parameter", "data peaks.csv\nset nosuch 1\n", 2, NULL},
    {"maxeval abc", "data peaks.csv\nmaxeval abc\n", 2, NULL},
    {"data file missing", "data nothere.csv\n", 0, "nothere.csv"},
    {"data file with a bad row", "data bad.csv\n", 0, "bad.csv:6:"},
};

static void test_bad_specs(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], path[PATH_CAP], where[PATH_CAP + 16];
    tmp_subdir(dir, sizeof dir, "badspecs");
    char *t3 = read_text_or_fail(TABLE3);
    snprintf(path, sizeof path, "%s/peaks.csv", dir);
    write_file(path, t3, strlen(t3));
    free(t3);
    static const char bad_rows[] = ROW6("c3,0,77.64,25.95,t,abc,,2 3");
    snprintf(path, sizeof path, "%s/bad.csv", dir);
    write_file(path, bad_rows, strlen(bad_rows));
    for (size_t i = 0; i < sizeof BAD_SPECS / sizeof BAD_SPECS[0]; i++) {
        snprintf(path, sizeof path, "%s/spec%02zu.fit", dir, i);
        write_file(path, BAD_SPECS[i].text, strlen(BAD_SPECS[i].text));
        if (BAD_SPECS[i].line)
            snprintf(where, sizeof where, "%s:%d:", path, BAD_SPECS[i].line);
        else
            snprintf(where, sizeof where, "%s", BAD_SPECS[i].must ? BAD_SPECS[i].must : path);
        struct run r;
        flexid(&r, "fit", path, NULL);
        expect_bad(&r, BAD_SPECS[i].what, where, NULL);
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 9. Accepted input variants of Table 3 give the plain file's parameters.
 * ---------------------------------------------------------------------------------------- */

/* Calls row(out, fields, n, is_header, index, ctx) for every non-comment line of plain (split on
 * commas: the plain file has no quotes); comment lines are copied unless drop_comments. */
typedef void row_fn(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx);

static char *rewrite(const char *plain, row_fn *row, void *ctx)
{
    struct buf out = {0};
    buf_add(&out, "", 0);
    int header_seen = 0;
    size_t index = 0;
    for (const char *p = plain; *p;) {
        const char *e = strchr(p, '\n');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        if (*p == '#') {
            buf_add(&out, p, len);
            buf_str(&out, "\n");
        } else if (len) {
            char *line = strndup(p, len);
            char *f[32];
            size_t n = 0;
            for (char *s = line;;) {
                f[n++] = s;
                char *c = strchr(s, ',');
                if (!c || n == 32)
                    break;
                *c = '\0';
                s = c + 1;
            }
            row(&out, f, n, !header_seen, header_seen ? index++ : 0, ctx);
            header_seen = 1;
            free(line);
        }
        p += len + (e ? 1 : 0);
    }
    return out.p;
}

static void put_fields(struct buf *out, char **f, size_t n, const char *quote)
{
    for (size_t i = 0; i < n; i++) {
        if (i)
            buf_str(out, ",");
        buf_str(out, quote);
        buf_str(out, f[i]);
        buf_str(out, quote);
    }
    buf_str(out, "\n");
}

static void row_quoted(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    (void)is_header, (void)index, (void)ctx;
    put_fields(out, f, n, "\"");
}

static void row_comments(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    (void)is_header, (void)ctx;
    if (index % 2 == 0)
        buf_str(out, "# a comment, with commas, a \"quote and 1,2,3\n");
    put_fields(out, f, n, "");
    buf_str(out, "#\n");
}

static void row_comma_id(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    (void)index, (void)ctx;
    if (!is_header && n > 0) {
        buf_printf(out, "\"cfg, %s\"", f[0]);
        f[0] = "";
        for (size_t i = 1; i < n; i++) {
            buf_str(out, ",");
            buf_str(out, f[i]);
        }
        buf_str(out, "\n");
        return;
    }
    put_fields(out, f, n, "");
}

static void row_no_sigma(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    (void)is_header, (void)index, (void)ctx;
    char *g[32];
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        if (i != 6)
            g[m++] = f[i];
    put_fields(out, g, m, "");
}

/* Frequencies (column 5) times ctx's factor; sigma (column 6) = 1% of freq when factor is 0. */
static void row_scaled(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    (void)index;
    double factor = *(const double *)ctx;
    char freq[64], sigma[64];
    if (!is_header && n > 6) {
        double v = atof(f[5]);
        if (factor > 0) {
            snprintf(freq, sizeof freq, "%.17g", v * factor);
            f[5] = freq;
        } else {
            snprintf(sigma, sizeof sigma, "%.17g", v * 0.01);
            f[6] = sigma;
        }
    }
    put_fields(out, f, n, "");
}

/* Appends a mode column with the pins of ctx (a long array, one per data row). */
static void row_modes(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    const long *modes = ctx;
    char pin[32];
    char *g[33];
    for (size_t i = 0; i < n; i++)
        g[i] = f[i];
    snprintf(pin, sizeof pin, "%ld", modes[index]);
    g[n] = is_header ? "mode" : pin;
    put_fields(out, g, n + 1, "");
}

enum variant_kind {
    V_CRLF, V_BOM, V_COMMENTS, V_QUOTED, V_COMMA_ID, V_NO_SIGMA, V_SIGMA, V_RADS, V_HZ, V_MODES,
    V_STDIN, V_ALL
};

struct variant {
    const char *what;
    enum variant_kind kind;
    const char *extra[4];
    double rel; /* parameter tolerance against the plain file */
};

static const struct variant VARIANTS[] = {
    {"CRLF line ends", V_CRLF, {NULL}, 1e-9},
    {"UTF-8 BOM", V_BOM, {NULL}, 1e-9},
    {"comment lines between rows", V_COMMENTS, {NULL}, 1e-9},
    {"every field quoted", V_QUOTED, {NULL}, 1e-9},
    {"quoted config ids with a comma", V_COMMA_ID, {NULL}, 1e-9},
    {"no sigma column", V_NO_SIGMA, {NULL}, 1e-9},
    {"sigma column filled, equal relative", V_SIGMA, {NULL}, 1e-4},
    {"frequencies in rad/s", V_RADS, {"--unit", "rad/s", NULL}, 1e-5},
    {"frequencies in Hz", V_HZ, {"--unit", "hz", NULL}, 1e-5},
    {"mode pins of the committed fit", V_MODES, {NULL}, 1e-4},
    {"stdin via -", V_STDIN, {NULL}, 1e-9},
    {"BOM, CRLF, comments and quotes together", V_ALL, {NULL}, 1e-9},
};

static char *with_bom(const char *text)
{
    struct buf b = {0};
    buf_str(&b, "\xEF\xBB\xBF");
    buf_str(&b, text);
    return b.p;
}

/* The committed fit's model modes, one per Table 3 row. */
static void committed_modes(long *modes, size_t cap)
{
    static struct resid rows[MAX_PEAKS];
    struct run none = {0};
    none.cmd = "(reading fits/table3.residuals.csv)";
    size_t n = read_resid(&none, "committed residuals", TABLE3_RESID, rows, MAX_PEAKS);
    for (size_t i = 0; i < cap; i++)
        modes[i] = i < n ? rows[i].mode : 1;
}

static char *make_variant(enum variant_kind kind, const char *plain)
{
    static long modes[MAX_PEAKS];
    double factor;
    switch (kind) {
    case V_CRLF:
        return to_crlf(plain);
    case V_BOM:
        return with_bom(plain);
    case V_COMMENTS:
        return rewrite(plain, row_comments, NULL);
    case V_QUOTED:
        return rewrite(plain, row_quoted, NULL);
    case V_COMMA_ID:
        return rewrite(plain, row_comma_id, NULL);
    case V_NO_SIGMA:
        return rewrite(plain, row_no_sigma, NULL);
    case V_SIGMA:
        factor = 0;
        return rewrite(plain, row_scaled, &factor);
    case V_RADS:
        factor = REF_OMEGA;
        return rewrite(plain, row_scaled, &factor);
    case V_HZ:
        factor = REF_OMEGA / (2 * PI);
        return rewrite(plain, row_scaled, &factor);
    case V_MODES:
        committed_modes(modes, MAX_PEAKS);
        return rewrite(plain, row_modes, modes);
    case V_STDIN:
        return strdup(plain);
    case V_ALL: {
        char *a = rewrite(plain, row_comments, NULL);
        char *b = rewrite(a, row_quoted, NULL);
        char *c = to_crlf(b);
        char *d = with_bom(c);
        free(a);
        free(b);
        free(c);
        return d;
    }
    }
    return strdup(plain);
}

/* the default multi-start: a pinned variant's global basin draws ~1 start in 5, too few for 4 starts */
#define REF_FIT_ARGS "--bound", "jtip=0:0.1", "--seed", "1"

static void test_accepted_inputs(void **state)
{
    (void)state;
    char pref[PATH_CAP], pout[PATH_CAP], data[PATH_CAP];
    tmp_path(pref, sizeof pref, "plain.params.csv");
    tmp_path(pout, sizeof pout, "variant.params.csv");
    struct run r;
    flexid(&r, "fit", TABLE3, REF_FIT_ARGS, "--params-out", pref, NULL);
    struct params ref;
    int have_ref = expect_ok(&r, "plain table3") && read_params(&r, "plain table3", pref, &ref);
    run_free(&r);
    if (!have_ref) {
        end_test();
        return;
    }
    char *plain = read_text_or_fail(TABLE3);
    for (size_t i = 0; i < sizeof VARIANTS / sizeof VARIANTS[0]; i++) {
        const struct variant *v = &VARIANTS[i];
        char *text = make_variant(v->kind, plain);
        char name[64];
        snprintf(name, sizeof name, "variant-%02zu.csv", i);
        tmp_text(data, sizeof data, name, text);
        unlink(pout);
        struct args a = {0};
        args_add(&a, "fit", v->kind == V_STDIN ? "-" : data, REF_FIT_ARGS, NULL);
        args_list(&a, v->extra);
        args_add(&a, "--params-out", pout, NULL);
        run_args(&r, &a, v->kind == V_STDIN ? text : NULL, strlen(text));
        if (expect_ok(&r, v->what)) {
            struct params p;
            if (read_params(&r, v->what, pout, &p))
                check_same_params(&r, v->what, &p, &ref, v->rel);
        }
        run_free(&r);
        free(text);
    }
    free(plain);
    end_test();
}

/* Empty family: those peaks pair with either family, and the fit still recovers the truth. */
static void row_blank_family(struct buf *out, char **f, size_t n, int is_header, size_t index, void *ctx)
{
    (void)index, (void)ctx;
    if (!is_header && n > 4 && (!strcmp(f[0], "s1") || !strcmp(f[0], "s2") || !strcmp(f[0], "s5")))
        f[4] = "";
    put_fields(out, f, n, "");
}

static void test_empty_family(void **state)
{
    (void)state;
    static struct resid rows[MAX_PEAKS];
    char sim[PATH_CAP], data[PATH_CAP], pout[PATH_CAP], rout[PATH_CAP];
    if (!simulate("sim-family.csv", "11", "0.005", sim, sizeof sim)) {
        end_test();
        return;
    }
    char *plain = read_text_or_fail(sim);
    char *text = rewrite(plain, row_blank_family, NULL);
    tmp_text(data, sizeof data, "blank-family.csv", text);
    tmp_path(pout, sizeof pout, "blank.params.csv");
    tmp_path(rout, sizeof rout, "blank.residuals.csv");
    struct run r;
    flexid(&r, "fit", data, "--bound", "jtip=0:0.1", "--starts", "4", "--params-out", pout,
           "--residuals-out", rout, NULL);
    if (expect_ok(&r, "empty family")) {
        struct params p;
        if (read_params(&r, "empty family", pout, &p))
            for (size_t i = 0; i < sizeof TRUTH / sizeof TRUTH[0]; i++) {
                long k = param_index(&p, TRUTH[i].name);
                if (CHECK(&r, k >= 0, "empty family: %s missing", TRUTH[i].name))
                    CHECK(&r, near(p.value[k], TRUTH[i].value, 0.03, 0),
                          "empty family: %s = %.6g, truth %g (3%%)", TRUTH[i].name, p.value[k],
                          TRUTH[i].value);
            }
        size_t n = read_resid(&r, "empty family", rout, rows, MAX_PEAKS);
        double rms = check_resid_rows(&r, "empty family", text, rows, n, 1);
        CHECK(&r, rms <= 0.008, "empty family: RMS of residual_rel %.5f, want <= 0.008", rms);
    }
    run_free(&r);
    free(plain);
    free(text);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * 10. flexid simulate options.
 * ---------------------------------------------------------------------------------------- */

static void test_simulate_bad(void **state)
{
    (void)state;
    static const struct bad_option cases[] = {
        {"--configs 0", {"--configs", "0", NULL}, NULL},
        {"--configs -3", {"--configs", "-3", NULL}, NULL},
        {"--configs abc", {"--configs", "abc", NULL}, NULL},
        {"--noise -1", {"--noise", "-1", NULL}, NULL},
        {"--noise abc", {"--noise", "abc", NULL}, NULL},
        {"--noise nan", {"--noise", "nan", NULL}, NULL},
        {"--family x", {"--family", "x", NULL}, NULL},
        {"--seed -1", {"--seed", "-1", NULL}, NULL},
        {"--lock 4", {"--lock", "4", NULL}, NULL},
        {"--set unknown parameter", {"--set", "nosuch=1", NULL}, "nosuch"},
        {"unknown option", {"--frobnicate", NULL}, "--frobnicate"},
        {"--configs without a value", {"--configs", NULL}, NULL},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct args a = {0};
        args_add(&a, "simulate", NULL);
        args_list(&a, cases[i].args);
        struct run r;
        run_args(&r, &a, NULL, 0);
        char what[96];
        snprintf(what, sizeof what, "simulate %s", cases[i].what);
        expect_bad(&r, what, cases[i].must, NULL);
        run_free(&r);
    }
    end_test();
}

static void test_simulate_family_and_lock(void **state)
{
    (void)state;
    struct run r;
    flexid(&r, "simulate", "--configs", "3", "--seed", "4", "--family", "t", "--lock", "2,3", NULL);
    if (CHECK(&r, r.status == 0, "simulate --family t --lock 2,3: exit status %d", r.status)) {
        struct csv c;
        csv_parse(&c, r.out);
        long cf = csv_col(&c, "family"), cl = csv_col(&c, "lock");
        CHECK(&r, c.n > 3 && cf >= 0 && cl >= 0, "simulate: no rows or no family/lock columns");
        for (size_t i = 1; i < c.n; i++) {
            CHECK(&r, !strcmp(csv_get(&c, i, cf), "t"), "--family t: row %zu family \"%s\"", i + 1,
                  csv_get(&c, i, cf));
            CHECK(&r, !strcmp(csv_get(&c, i, cl), "2 3"), "--lock 2,3: row %zu lock \"%s\", want \"2 3\"",
                  i + 1, csv_get(&c, i, cl));
        }
        csv_free(&c);
        /* The file is fit input as is. */
        char data[PATH_CAP];
        tmp_text(data, sizeof data, "sim-locked.csv", r.out);
        struct run f;
        flexid(&f, "fit", data, "--free", "k,m", NULL);
        expect_ok(&f, "fit of a locked, tangential simulate file");
        run_free(&f);
    }
    run_free(&r);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_simulate_file),
        cmocka_unit_test(test_synthetic_recovery),
        cmocka_unit_test(test_noiseless_recovery),
        cmocka_unit_test(test_table3),
        cmocka_unit_test(test_spec_paths_and_overrides),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_report),
        cmocka_unit_test(test_undetermined_warning),
        cmocka_unit_test(test_cv),
        cmocka_unit_test(test_output_files),
        cmocka_unit_test(test_unpaired_peaks),
        cmocka_unit_test(test_atomic_outputs),
        cmocka_unit_test(test_bad_data),
        cmocka_unit_test(test_bad_options),
        cmocka_unit_test(test_bad_specs),
        cmocka_unit_test(test_accepted_inputs),
        cmocka_unit_test(test_empty_family),
        cmocka_unit_test(test_simulate_bad),
        cmocka_unit_test(test_simulate_family_and_lock),
    };
    return cmocka_run_group_tests(tests, harness_setup, harness_teardown);
}
