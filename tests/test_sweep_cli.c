/* test_sweep_cli.c: `flexid peaks` on the sample exports of tests/data/sweeps (one response in
 * nine instrument styles, make_sweeps.py): every style gives the peaks of the plain reference
 * file, in the sweep's own unit; --unit and --columns; and every file whose meaning cannot be
 * told is refused with exit status 2, a message naming the file and line and listing the
 * columns found, and nothing on stdout. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "cli_harness.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DIR "tests/data/sweeps/"
#define PI 3.14159265358979323846

enum { MAX_PEAKS = 8 };

/* The freq column of a peaks output; their number. */
static int peak_freqs(struct run *r, double *f)
{
    struct csv c;
    csv_parse(&c, r->out);
    long col = csv_col(&c, "freq");
    int n = 0;
    for (size_t i = 1; i < c.n && n < MAX_PEAKS && col >= 0; i++)
        if (parse_num(csv_get(&c, i, col), &f[n])) n++;
    csv_free(&c);
    return n;
}

static void test_styles(void **state)
{
    (void)state;
    static const struct {
        const char *file;
        const char *extra[4];
        double to_hz;    /* the printed peaks are in the sweep's unit */
    } STYLES[] = {
        { "vna.csv", { NULL }, 1 },
        { "european.csv", { NULL }, 1 },
        { "complex.tsv", { NULL }, 1 },
        { "descending.csv", { NULL }, 1 / (2 * PI) },
        { "underscore.csv", { NULL }, 1 },
        { "bode.csv", { "--unit", "hz", NULL }, 1 },
        { "logger.txt", { NULL }, 1 },   /* kHz in the file: read as Hz */
        { "trailing.csv", { NULL }, 1 },
        { "vna.csv", { "--unit", "rad/s", NULL }, 1 },   /* the header's unit wins */
        { "descending.csv", { "--columns", "freq=freq,mag=mag,phase=phase", NULL }, 1 / (2 * PI) },
    };
    struct run r;
    double ref[MAX_PEAKS];
    flexid(&r, "peaks", DIR "reference.csv", "--unit", "hz", "--prominence", "3", "--at", "0,60,60", NULL);
    int nref = peak_freqs(&r, ref);
    /* the two modes of make_sweeps.py, 12 and 47 Hz: found near there (the peak finder's own
     * bias is not what this test is about) */
    CHECK(&r, r.status == 0 && nref == 2 && fabs(ref[0] - 12) < 0.1 && fabs(ref[1] - 47) < 0.3,
          "reference: exit %d, %d peaks (%g, %g), want 2 near 12 and 47 Hz", r.status, nref, ref[0], ref[1]);
    run_free(&r);
    for (size_t k = 0; k < sizeof STYLES / sizeof STYLES[0]; k++) {
        struct args a = { 0 };
        char path[128];
        snprintf(path, sizeof path, DIR "%s", STYLES[k].file);
        args_add(&a, "peaks", path, "--prominence", "3", "--at", "0,60,60", NULL);
        args_list(&a, STYLES[k].extra);
        run_args(&r, &a, NULL, 0);
        set_ctx("%s", r.cmd);
        double f[MAX_PEAKS];
        int n = peak_freqs(&r, f);
        CHECK(&r, r.status == 0 && n == nref, "exit %d, %d peaks, want %d", r.status, n, nref);
        for (int i = 0; i < n && i < nref; i++)
            CHECK(&r, fabs(f[i] * STYLES[k].to_hz - ref[i]) <= 1e-6 * ref[i], "peak %d at %.10g (%.10g Hz), reference %.10g",
                  i + 1, f[i], f[i] * STYLES[k].to_hz, ref[i]);
        run_free(&r);
    }
    /* standard input */
    struct args a = { 0 };
    args_add(&a, "peaks", "-", "--prominence", "3", "--at", "0,60,60", NULL);
    run_args_from(&r, &a, DIR "european.csv");
    set_ctx("%s", "european.csv on stdin");
    double f[MAX_PEAKS];
    int n = peak_freqs(&r, f);
    CHECK(&r, r.status == 0 && n == nref && fabs(f[0] - ref[0]) <= 1e-6 * ref[0], "exit %d, %d peaks", r.status, n);
    run_free(&r);
    set_ctx("%s", "");
    end_test();
}

/* The original format behaves as before: no unit means normalized, or --unit. */
static void test_original_format(void **state)
{
    (void)state;
    char path[PATH_CAP];
    struct buf b = { 0 };
    buf_str(&b, "freq,magnitude,phase_deg\n");
    for (int i = 0; i < 60; i++) {
        double w = 0.5 + 0.05 * i, d = w - 2;
        buf_printf(&b, "%.6f,%.8f,0\n", w, 1 + 1 / (0.001 + d * d));
    }
    tmp_text(path, sizeof path, "old.csv", b.p);
    free(b.p);
    struct run r, h;
    flexid(&r, "peaks", path, "--at", "0,60,60", NULL);
    flexid(&h, "peaks", path, "--at", "0,60,60", "--unit", "Hz", NULL);
    /* the same numbers; only the unit column says which unit they are in */
    char *norm = r.out ? strstr(r.out, ",norm,") : NULL, *hz = h.out ? strstr(h.out, ",Hz,") : NULL;
    int same = norm && hz && (size_t)(norm - r.out) == (size_t)(hz - h.out) && !strncmp(r.out, h.out, (size_t)(norm - r.out))
               && !strcmp(norm + 6, hz + 4);
    CHECK(&r, r.status == 0 && h.status == 0 && same,
          "--unit changes more than the unit column of the printed peaks (they stay in the sweep's unit):\n%s\n%s",
          r.out, h.out);
    double f[MAX_PEAKS];
    CHECK(&r, peak_freqs(&r, f) == 1 && fabs(f[0] - 2) < 0.01, "one peak at 2 expected:\n%s", r.out);
    run_free(&r);
    run_free(&h);
    end_test();
}

static void test_refusals(void **state)
{
    (void)state;
    static const struct {
        const char *name, *header, *row;
        const char *extra[3];
        const char *must[3];   /* "@" is the file's path */
    } BAD[] = {
        { "nocols.csv", "Time (s),Voltage (V)", "%d,1", { NULL },
          { "@:2: no column with a known name", "\"Time (s)\" (not recognized), \"Voltage (V)\" (not recognized)" } },
        { "twofreq.csv", "Freq (Hz),Freq (rad/s),Mag", "%d,%d,1", { NULL },
          { "@:2: 2 candidate frequency columns", "\"Freq (rad/s)\" (frequency, rad/s)" } },
        { "maybedb.csv", "Frequency (Hz),Magnitude (V)", "%d,1", { NULL }, { "@:2: column \"Magnitude (V)\"", "dB or linear" } },
        { "nophaseunit.csv", "freq,magnitude,phase", "%d,1,0", { NULL }, { "@:2: column \"phase\" gives no unit" } },
        { "both.csv", "f_hz,mag_db,re,im", "%d,1,1,1", { NULL }, { "@:2: both a magnitude or phase and Re/Im" } },
        { "reonly.csv", "f (Hz);Re(H)", "%d;1", { NULL }, { "@:2: a real part without an imaginary part" } },
        { "furlong.csv", "Frequency (furlong),mag", "%d,1", { NULL }, { "is not a frequency unit" } },
        { "negative.csv", "freq,magnitude", "%d,-2", { NULL }, { "@:3: magnitude -2 is negative", "dB" } },
        { "missing.csv", "f (Hz),mag", "%d,1", { "--columns", "db=Level", NULL },
          { "@:2: no column \"Level\"", "columns found: \"f (Hz)\" (frequency, Hz), \"mag\" (magnitude, linear)" } },
    };
    for (size_t k = 0; k < sizeof BAD / sizeof BAD[0]; k++) {
        struct buf b = { 0 };
        buf_str(&b, "# a preamble line\n");
        buf_printf(&b, "%s\n", BAD[k].header);
        for (int i = 1; i <= 10; i++) {
            buf_printf(&b, BAD[k].row, i, 6 * i);
            buf_str(&b, "\n");
        }
        char path[PATH_CAP];
        tmp_text(path, sizeof path, BAD[k].name, b.p);
        free(b.p);
        struct args a = { 0 };
        args_add(&a, "peaks", path, "--at", "0,60,60", NULL);
        args_list(&a, BAD[k].extra);
        struct run r;
        run_args(&r, &a, NULL, 0);
        set_ctx("%s", BAD[k].name);
        CHECK(&r, r.status == 2, "exit status %d, want 2", r.status);
        CHECK(&r, r.out_len == 0, "output on stdout despite the refusal");
        for (int i = 0; i < 3 && BAD[k].must[i]; i++) {
            char want[PATH_CAP + 200];
            const char *at = strchr(BAD[k].must[i], '@');
            if (at) snprintf(want, sizeof want, "%.*s%s%s", (int)(at - BAD[k].must[i]), BAD[k].must[i], path, at + 1);
            else snprintf(want, sizeof want, "%s", BAD[k].must[i]);
            CHECK(&r, strstr(r.err, want) != NULL, "stderr does not hold \"%s\": %s", want, r.err);
        }
        run_free(&r);
    }
    /* a bad --columns is refused before any file is read */
    static const char *const SPECS[] = { "fre=x", "freq", "re=a", "mag=a,db=b", "mag=a,re=b,im=c" };
    for (size_t k = 0; k < sizeof SPECS / sizeof SPECS[0]; k++) {
        struct run r;
        flexid(&r, "peaks", "/nonexistent/sweep.csv", "--at", "0,60,60", "--columns", SPECS[k], NULL);
        set_ctx("--columns %s", SPECS[k]);
        CHECK(&r, r.status == 2 && strstr(r.err, "--columns") && !strstr(r.err, "/nonexistent"),
              "exit status %d, stderr %s", r.status, r.err);
        run_free(&r);
    }
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_styles),
        cmocka_unit_test(test_original_format),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, harness_setup, harness_teardown);
}
