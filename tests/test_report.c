/* test_report.c: the HTML reports and the pictures behind them, through the CLI layer's own
 * functions (html.h, figures.h, report.h), with PLplot loaded as the program loads it:
 *  - escaping: every character that matters in HTML, control characters, UTF-8 kept;
 *  - inlining SVG: prologue, doctype and namespaces dropped, size from the viewBox, ids and
 *    references prefixed (xid= untouched), anything that reaches outside refused, nothing
 *    written then; a real PLplot picture passes;
 *  - phase: unwrapping recovers a known continuous phase from its wrapped values, the start
 *    rule puts +-180 at -180, a measured curve meets its model by whole turns;
 *  - words of titles: locks, outputs of the reference arm;
 *  - the campaign panel from plain synthetic data: its labels, legend words and the excluded
 *    band, whose width on the page is the one a log axis gives it;
 *  - the report of a synthetic fit with two test panels through the hook: its sections, one
 *    picture per panel, hostile configuration ids and notes escaped, nothing external, the
 *    same bytes twice, and a report that cannot be written leaves nothing behind. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "figures.h"
#include "html.h"
#include "report.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---------------------------------------------------------------- helpers */

#define assert_int_equal_msg(a, b, msg)                                                                     \
    do {                                                                                                   \
        if ((a) != (b)) fail_msg("%s", msg);                                                               \
    } while (0)

/* What a writer printed, NUL-terminated (caller frees). */
typedef struct {
    FILE *fp;
    char *buf;
    size_t len;
} sink;

static FILE *sink_open(sink *s)
{
    s->buf = NULL;
    s->len = 0;
    s->fp = open_memstream(&s->buf, &s->len);
    assert_non_null(s->fp);
    return s->fp;
}

static char *sink_close(sink *s)
{
    fclose(s->fp);
    return s->buf;
}

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle)) n++;
    return n;
}

/* The text of an SVG's <text> elements, character references decoded (PLplot writes every
 * character as &#xNN;), joined by newlines (caller frees). */
static char *svg_texts(const char *svg)
{
    size_t cap = strlen(svg) + 1, n = 0;
    char *out = malloc(cap);
    assert_non_null(out);
    for (const char *p = svg; (p = strstr(p, "<text"));) {
        const char *end = strstr(p, "</text>");
        if (!end) break;
        const char *q = strchr(p, '>');
        int depth = 0;
        for (q = q ? q + 1 : end; q < end; q++) {
            if (*q == '<') { depth = 1; continue; }
            if (*q == '>') { depth = 0; continue; }
            if (depth) continue;
            unsigned cp;
            int used;
            if (sscanf(q, "&#x%x;%n", &cp, &used) == 1 && cp < 0x80) { out[n++] = (char)cp; q += used - 1; }
            else if (*q != '\n' && *q != ' ') out[n++] = *q;
        }
        out[n++] = '\n';
        p = end + 7;
    }
    out[n] = '\0';
    return out;
}

static flex_arm *reference(void)
{
    flex_arm *arm = flex_arm_new();
    assert_non_null(arm);
    assert_int_equal(flex_arm_read_reference(arm), FLEX_OK);
    return arm;
}

/* ---------------------------------------------------------------- escaping */

static void test_escape(void **state)
{
    (void)state;
    static const struct { const char *in, *out; } cases[] = {
        { "plain text", "plain text" },
        { "<script>alert(1)</script>", "&lt;script&gt;alert(1)&lt;/script&gt;" },
        { "a & b", "a &amp; b" },
        { "\"quoted\" and 'single'", "&quot;quoted&quot; and &#39;single&#39;" },
        { "already &amp; escaped", "already &amp;amp; escaped" },
        { "bell\a and nul-free \x01", "bell\xEF\xBF\xBD and nul-free \xEF\xBF\xBD" },
        { "tab\tline\nbreak", "tab\tline\nbreak" },
        { "\xCE\xB8 = 60\xC2\xB0", "\xCE\xB8 = 60\xC2\xB0" },   /* UTF-8 as it is */
        { "", "" },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sink s;
        html_text(sink_open(&s), cases[i].in);
        char *got = sink_close(&s);
        EXPECT(strcmp(got, cases[i].out) == 0, "html_text(\"%s\") = \"%s\", want \"%s\"", cases[i].in, got, cases[i].out);
        free(got);
    }
    sink s;
    html_textf(sink_open(&s), "%d < %s", 3, "x&y");
    char *got = sink_close(&s);
    EXPECT(strcmp(got, "3 &lt; x&amp;y") == 0, "html_textf gave \"%s\"", got);
    free(got);
    end_test();
}

/* ---------------------------------------------------------------- SVG */

static const char plplot_like[] =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<!DOCTYPE svg PUBLIC \"-//W3C//DTD SVG 1.1//EN\"\n        \"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd\">\n"
    "<svg\n  xmlns=\"http://www.w3.org/2000/svg\"\n  xmlns:xlink=\"http://www.w3.org/1999/xlink\"\n  version=\"1.1\"\n"
    "  width=\"1000pt\"\n  height=\"750pt\"\n  viewBox=\"0 0 1000 750\"\n  >\n"
    "  <clipPath\n    id=\"text-clipping0\"\n    >\n    <polygon points=\"0,0 1,1\"/>\n  </clipPath>\n"
    "  <g\n    clip-path=\"url(#text-clipping0)\" xid=\"q\"\n    >\n    <use href=\"#text-clipping0\"/>\n  </g>\n"
    "</svg>\n";

static void test_svg_inline(void **state)
{
    (void)state;
    char err[512];
    sink s;
    int rc = html_svg(sink_open(&s), plplot_like, strlen(plplot_like), 3, "a <b>", err, sizeof err);
    char *got = sink_close(&s);
    EXPECT(rc == 0, "a PLplot-like SVG was refused: %s", err);
    EXPECT(strncmp(got, "<svg viewBox=\"0 0 1000 750\" width=\"1000\" height=\"750\" role=\"img\" aria-label=\"a &lt;b&gt;\">",
                   strlen("<svg viewBox=\"0 0 1000 750\" width=\"1000\" height=\"750\" role=\"img\" aria-label=\"a &lt;b&gt;\">")) == 0,
           "root element: %.140s", got);
    EXPECT(!strstr(got, "http") && !strstr(got, "<?xml") && !strstr(got, "DOCTYPE") && !strstr(got, "xmlns"),
           "prologue, doctype or namespace left: %s", got);
    EXPECT(strstr(got, "id=\"f3-text-clipping0\"") && strstr(got, "url(#f3-text-clipping0)")
               && strstr(got, "href=\"#f3-text-clipping0\""),
           "ids or references not prefixed: %s", got);
    EXPECT(strstr(got, "xid=\"q\"") != NULL, "an attribute ending in id was rewritten: %s", got);
    EXPECT(count(got, "<svg") == 1 && count(got, "</svg>") == 1, "one svg element: %s", got);
    free(got);

    /* anything that reaches outside the picture: refused, nothing written */
    static const char *const bad[] = {
        "<svg viewBox=\"0 0 10 10\"><script>alert(1)</script></svg>",
        "<svg viewBox=\"0 0 10 10\"><image href=\"x.png\"/></svg>",
        "<svg viewBox=\"0 0 10 10\"><rect style=\"fill:url(http://x/y)\"/></svg>",
        "<svg viewBox=\"0 0 10 10\"><a href=\"https://example.org/\">x</a></svg>",
        "<svg viewBox=\"0 0 10 10\"><foreignObject>x</foreignObject></svg>",
        "<svg viewBox=\"0 0 10 10\"><style>@import 'x.css';</style></svg>",
        "<svg viewBox=\"0 0 10 10\"><rect fill=\"url(other.svg#a)\"/></svg>",
        "<svg width=\"10\" height=\"10\"><rect/></svg>",        /* no viewBox */
        "<svg viewBox=\"0 0 0 10\"><rect/></svg>",              /* empty */
        "<html><body>no picture</body></html>",
        "<svg viewBox=\"0 0 10 10\"><rect/>",                   /* unterminated */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        set_ctx("bad svg %zu", i);
        rc = html_svg(sink_open(&s), bad[i], strlen(bad[i]), 1, "x", err, sizeof err);
        got = sink_close(&s);
        EXPECT(rc == -1, "accepted: %s", bad[i]);
        EXPECT(got[0] == '\0', "wrote \"%s\" for a refused picture", got);
        EXPECT(rc == -1 && err[0], "no message");
        free(got);
    }
    set_ctx("%s", "");

    /* a real picture of PLplot's svg device */
    double x[3] = { 1, 2, 3 }, y[3] = { 1, 4, 9 };
    plot_series se = { .label = "squares", .n = 3, .x = x, .y = y, .style = PLOT_POINTS };
    plot_panel p = { .title = "a title", .xlabel = "x", .ylabel = "y", .nseries = 1, .series = &se };
    plot_dest d = { 0 };
    rc = plot_figure(&d, 1, &p, err, sizeof err);
    assert_int_equal_msg(rc, 0, err);
    assert_non_null(d.svg);
    rc = html_svg(sink_open(&s), d.svg, d.len, 7, "squares", err, sizeof err);
    got = sink_close(&s);
    EXPECT(rc == 0, "PLplot's own SVG was refused: %s", err);
    EXPECT(strstr(got, "id=\"f7-") && !strstr(got, "id=\"text-clipping"), "ids of PLplot's SVG not prefixed");
    EXPECT(strstr(got, "viewBox=\"0 0 1000 600\"") != NULL, "page size: %.120s", got);
    free(got);
    free(d.svg);
    end_test();
}

/* ---------------------------------------------------------------- phase */

static double wrap(double p)
{
    while (p > 180) p -= 360;
    while (p <= -180) p += 360;
    return p;
}

static void test_unwrap(void **state)
{
    (void)state;
    enum { N = 400 };
    double truth[N], p[N];
    /* a phase that falls through two turns and a half, steps well below 180 degrees */
    for (int i = 0; i < N; i++) {
        truth[i] = -175 - 900.0 * i / (N - 1) + 40 * sin(i * 0.05);
        p[i] = wrap(truth[i]);
    }
    fig_unwrap(N, p);
    double worst = 0;
    for (int i = 0; i < N; i++) worst = fmax(worst, fabs(p[i] - truth[i]));
    EXPECT(worst < 1e-9, "unwrapped phase off the truth by %g deg", worst);

    /* the start rule: (-270, 90] */
    static const struct { double start, want; } starts[] = {
        { 180, -180 }, { -180, -180 }, { 179.999999, -180.000001 }, { 0.5, 0.5 }, { 90, 90 }, { 90.5, -269.5 },
        { 100, -260 }, { -100, -100 }, { -269, -269 }, { 450, 90 },
    };
    for (size_t k = 0; k < sizeof starts / sizeof starts[0]; k++) {
        double q[2] = { starts[k].start, starts[k].start + 10 };
        fig_unwrap(2, q);
        EXPECT(fabs(q[0] - starts[k].want) < 1e-9 && fabs(q[1] - q[0] - 10) < 1e-9,
               "start %g: got %g, %g, want %g", starts[k].start, q[0], q[1], starts[k].want);
    }

    /* a measured curve 720 degrees away (and a little noise) meets its model */
    double f[50], ref[50], meas[50];
    for (int i = 0; i < 50; i++) {
        f[i] = 1 + i;
        ref[i] = -30 - 3.0 * i;
        meas[i] = ref[i] + 720 + (i % 2 ? 4 : -4);
    }
    fig_align_phase(50, f, meas, 50, f, ref);
    EXPECT(fabs(meas[0] - ref[0] + 4) < 1e-9 && fabs(meas[49] - ref[49] - 4) < 1e-9, "aligned to %g (model %g)", meas[0],
           ref[0]);
    end_test();
}

/* ---------------------------------------------------------------- words */

static void test_words(void **state)
{
    (void)state;
    static const struct { unsigned locks; const char *want; } locks[] = {
        { 0, "no joint locked" }, { 2, "joint 2 locked" }, { 6, "joints 2 and 3 locked" }, { 7, "joints 1, 2 and 3 locked" },
    };
    char buf[128];
    for (size_t i = 0; i < sizeof locks / sizeof locks[0]; i++) {
        fig_locks_words(locks[i].locks, 3, buf, sizeof buf);
        EXPECT(strcmp(buf, locks[i].want) == 0, "locks %u: \"%s\", want \"%s\"", locks[i].locks, buf, locks[i].want);
    }
    double deg[3] = { 0, 56.27, -62.2 };
    fig_angles_words(deg, 3, buf, sizeof buf);
    EXPECT(strcmp(buf, "(0, 56.27, -62.2) deg") == 0, "angles: \"%s\"", buf);
    EXPECT(strcmp(fig_basename("fits/../datasets/table3.csv"), "table3.csv") == 0, "basename");
    flex_arm *arm = reference();
    static const struct { const char *name; fig_kind kind; const char *words; } outs[] = {
        { "th1", FIG_JOINT_ANGLE, "angle of joint 1" },
        { "th3", FIG_JOINT_ANGLE, "angle of joint 3" },
        { "vy3", FIG_LINK_DEFLECTION, "deflection of link 3 along its y axis" },
        { "phx2", FIG_LINK_ROTATION, "end rotation of link 2 about its x axis" },
        { "elbow.at", FIG_ACCELERATION, "tangential acceleration of the elbow" },
        { "tip.r", FIG_DISPLACEMENT, "radial displacement of the tip" },
        { "tip.az", FIG_ACCELERATION, "acceleration of the tip along base z" },
    };
    for (size_t i = 0; i < sizeof outs / sizeof outs[0]; i++) {
        fig_kind k = fig_output_kind(arm, outs[i].name, buf, sizeof buf);
        EXPECT(k == outs[i].kind && strcmp(buf, outs[i].words) == 0, "%s: kind %d \"%s\", want %d \"%s\"", outs[i].name,
               (int)k, buf, (int)outs[i].kind, outs[i].words);
    }
    /* the kinds that never share a dB axis have different references */
    EXPECT(strcmp(fig_kind_axis(FIG_JOINT_ANGLE), fig_kind_axis(FIG_LINK_DEFLECTION)) != 0, "same dB reference");
    flex_arm_free(arm);
    end_test();
}

/* ---------------------------------------------------------------- a test panel */

/* A synthetic swept-sine test: two modes (2 and 7 Hz), the model a little off. */
typedef struct {
    double f[300], mag[300], ph[300], mf[200], mmag[200], mph[200];
} synthetic_sweep;

static void response(double f, double f1, double f2, double *mag, double *ph)
{
    /* two modes of receptance, zeta 0.03: sum of 1/(wr^2 - w^2 + 2 i zeta wr w) */
    double re = 0, im = 0;
    for (int k = 0; k < 2; k++) {
        double wr = k ? f2 : f1, a = wr * wr - f * f, b = 2 * 0.03 * wr * f, d = a * a + b * b;
        re += a / d;
        im -= b / d;
    }
    *mag = hypot(re, im);
    *ph = atan2(im, re) * 180 / 3.14159265358979323846;
}

static void make_sweep(synthetic_sweep *s)
{
    for (int i = 0; i < 300; i++) {
        s->f[i] = pow(10, log10(0.5) + (log10(15) - log10(0.5)) * i / 299);
        response(s->f[i], 2, 7, &s->mag[i], &s->ph[i]);
        s->mag[i] *= 1 + 0.02 * sin(13.0 * i);   /* a little measurement ripple */
    }
    for (int i = 0; i < 200; i++) {
        s->mf[i] = pow(10, log10(0.5) + (log10(15) - log10(0.5)) * i / 199);
        response(s->mf[i], 2.05, 6.9, &s->mmag[i], &s->mph[i]);
    }
}

static fig_test test_of(const synthetic_sweep *s, const char *title)
{
    static const double paired[2] = { 2, 7 }, missed[1] = { 4.5 }, lo[1] = { 9 }, hi[1] = { 10 };
    static const char *const plabels[2] = { "T1", "T2" }, *const mlabels[1] = { "R1" };
    return (fig_test){ .title = title, .unit_label = "Hz", .mag_axis = "|H| [dB re 1 rad per N m]", .n = 300, .freq = s->f,
                       .mag = s->mag, .phase = s->ph, .nmodel = 200, .model_freq = s->mf, .model_mag = s->mmag,
                       .model_phase = s->mph, .npaired = 2, .paired_freq = paired, .paired_label = plabels, .nmissed = 1,
                       .missed_freq = missed, .missed_label = mlabels, .nexcluded = 1, .excluded_lo = lo,
                       .excluded_hi = hi, .band_lo = 1, .band_hi = 12 };
}

static void test_panel(void **state)
{
    (void)state;
    synthetic_sweep *s = malloc(sizeof *s);
    assert_non_null(s);
    make_sweep(s);
    fig_test t = test_of(s, "test t3: torque on joint 1 to the tip <at> & more");
    char err[512];
    plot_dest d = { 0 };
    int rc = fig_test_panel(&d, &t, err, sizeof err);
    if (rc) fail_msg("fig_test_panel: %s", err);
    char *text = svg_texts(d.svg);
    static const char *const want[] = { "test t3: torque on joint 1 to the tip <at> & more", "T1", "T2", "R1",
                                        "frequency [Hz]", "|H| [dB re 1 rad per N m]", "phase [deg]",
                                        "calibrated model", "excluded from the fit", "peak paired with a mode",
                                        "mode predicted visible, no peak" };
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        EXPECT(strstr(text, want[i]) != NULL, "the panel does not say \"%s\"; it says:\n%s", want[i], text);
    EXPECT(count(text, "T1") == 2, "T1 should mark both panels (magnitude and phase), found %d", count(text, "T1"));
    /* the excluded band, shaded in both panels, as wide as a log axis from 1 to 12 Hz makes 9 to 10 */
    int bands = 0;
    double width = 0, frame = 0;
    /* filled areas are polylines with a fill; the band spans the frame's height, the legend's
     * sample box of the same colour is a few pixels high */
    for (const char *p = d.svg; (p = strstr(p, "fill=\"#E8E8E8\"")); p++) {
        const char *pts = strstr(p, "points=\"");
        double x[4], yy[4];
        if (pts && sscanf(pts, "points=\"%lf,%lf %lf,%lf %lf,%lf %lf,%lf", &x[0], &yy[0], &x[1], &yy[1], &x[2], &yy[2],
                          &x[3], &yy[3]) == 8) {
            double lo = fmin(fmin(x[0], x[1]), fmin(x[2], x[3])), hi = fmax(fmax(x[0], x[1]), fmax(x[2], x[3]));
            double ylo = fmin(fmin(yy[0], yy[1]), fmin(yy[2], yy[3])), yhi = fmax(fmax(yy[0], yy[1]), fmax(yy[2], yy[3]));
            if (yhi - ylo < 100) continue;
            width = hi - lo;
            bands++;
        }
    }
    /* the frame: the widest horizontal extent of the page's polylines at the grid colour */
    for (const char *p = d.svg; (p = strstr(p, "stroke=\"#D7D7D7\"")); p++) {
        const char *pts = strstr(p, "points=\"");
        double x0, y0, x1, y1;
        if (pts && sscanf(pts, "points=\"%lf,%lf %lf,%lf", &x0, &y0, &x1, &y1) == 4 && y0 == y1) frame = fmax(frame, fabs(x1 - x0));
    }
    double want_ratio = (log10(10) - log10(9)) / (log10(12) - log10(1));
    EXPECT(bands == 2, "excluded band drawn %d times, want 2 (magnitude and phase)", bands);
    EXPECT(frame > 0 && fabs(width / frame - want_ratio) < 0.1 * want_ratio, "band width %g of a frame %g: ratio %g, want %g",
           width, frame, frame > 0 ? width / frame : NAN, want_ratio);
    free(text);
    free(d.svg);

    /* magnitude only: one panel, no phase axis */
    t.phase = NULL;
    d = (plot_dest){ 0 };
    rc = fig_test_panel(&d, &t, err, sizeof err);
    if (rc) fail_msg("fig_test_panel without phase: %s", err);
    text = svg_texts(d.svg);
    EXPECT(!strstr(text, "phase [deg]"), "a phase panel without a phase");
    free(text);
    free(d.svg);

    /* nothing to draw: refused with a message */
    fig_test empty = { .title = "empty" };
    d = (plot_dest){ 0 };
    EXPECT(fig_test_panel(&d, &empty, err, sizeof err) == -1 && d.svg == NULL && err[0], "an empty test was drawn");
    free(s);
    end_test();
}

/* ---------------------------------------------------------------- the report through the hook */

/* Data the reference arm makes (1% noise) at five configurations, one with a hostile id. */
static ident_data *synthetic_data(const flex_arm *arm)
{
    static const double cfg[][3] = { { 0, 56.27, 62.2 }, { 0, 111.82, 36.23 }, { 0, 77.64, 25.95 }, { 0, 90, 0 },
                                     { 0, 40, 110 } };
    static const char *const ids[] = { "c1", "c2", "c<3>&\"x\"", "c4", "http://c5" };
    ident_data *d = ident_data_new(3);
    ident_sim *sim = ident_sim_new(arm, 7, 0.01, "t", 6);
    assert_non_null(d);
    assert_non_null(sim);
    assert_int_equal(ident_data_set_source(d, "synthetic/<data>.csv", "# made by test_report.c\n# truth: the reference arm"),
                     IDENT_OK);
    for (int c = 0; c < 5; c++) {
        ident_peak peaks[FLEX_MAX_COORDS];
        int np = 0, index;
        assert_int_equal(ident_sim_at(sim, cfg[c], 6, peaks, &np), IDENT_OK);
        assert_int_equal(ident_data_add_config(d, ids[c], cfg[c], 6, c + 2, &index), IDENT_OK);
        for (int k = 0; k < np; k++) assert_int_equal(ident_data_add_peak(d, index, &peaks[k]), IDENT_OK);
    }
    ident_sim_free(sim);
    return d;
}

static char *slurp_file(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    if (!fp) return NULL;
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, fp) != (size_t)n) { free(buf); buf = NULL; }
    if (buf) buf[n] = '\0';
    fclose(fp);
    if (len) *len = (size_t)n;
    return buf;
}

/* A report through an output set, as the commands write it: checked, written, put in place, or
 * nothing replaced. 0, or -1 with a message in err (the set's own goes to stderr). */
static int write_report(const char *path, const report_fit_input *in, char *err, size_t errlen)
{
    cli_outs *outs = cli_outs_new();
    cli_out *out = outs ? cli_outs_add(outs, "--report", path, CLI_OUT_STREAM) : NULL;
    int rc = -1;
    if (!out || cli_outs_open(outs)) snprintf(err, errlen, "%s: cannot be written", path);
    else if (!report_fit(out, in, err, errlen)) rc = cli_outs_commit(outs) ? -1 : 0;
    cli_outs_free(outs);
    return rc;
}

static void test_report_hook(void **state)
{
    (void)state;
    flex_arm *arm = reference();
    ident_data *d = synthetic_data(arm);
    assert_int_equal(flex_arm_set(arm, "k", 0.8), FLEX_OK);   /* start away from the truth */
    ident_fit *f = ident_fit_new(arm, d);
    assert_non_null(f);
    assert_int_equal(ident_fit_add_free(f, "k"), IDENT_OK);
    assert_int_equal(ident_fit_add_free(f, "kt"), IDENT_OK);
    ident_fit_set_starts(f, 4);
    ident_fit_set_threads(f, 1);
    assert_int_equal(ident_fit_run(f), IDENT_OK);
    assert_int_equal(ident_fit_cv(f), IDENT_OK);

    synthetic_sweep *s = malloc(sizeof *s);
    assert_non_null(s);
    make_sweep(s);
    fig_test tests[2] = { test_of(s, "test A: torque on joint 1"), test_of(s, "test B: the same, again") };
    static const char *const notes[2] = { "2 peaks found, <both> paired & 1 mode missed", NULL };
    cli_model_opts m = { .unit = IDENT_UNIT_NORM };
    report_fit_input in = { .fit = f, .data = d, .model = &m, .data_path = "synthetic/<data>.csv", .ntests = 2,
                            .tests = tests, .test_notes = notes };
    char dir[] = "/tmp/flexid-test-report-XXXXXX", path[256], path2[256], err[1024];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/r.html", dir);
    snprintf(path2, sizeof path2, "%s/again.html", dir);
    int rc = write_report(path, &in, err, sizeof err);
    if (rc) fail_msg("report_fit: %s", err);
    size_t len = 0, len2 = 0;
    char *html = slurp_file(path, &len);
    assert_non_null(html);
    static const char *const sections[] = { "<!DOCTYPE html>", "<p class=\"verdict", "id=\"fitted\"", "id=\"parameters\"",
                                            "id=\"residuals\"", "id=\"tests\"", "id=\"minima\"", "id=\"cv\"",
                                            "id=\"identifiability\"", "<footer>", "</html>" };
    const char *at = html;
    for (size_t i = 0; i < sizeof sections / sizeof sections[0]; i++) {
        const char *p = strstr(at, sections[i]);
        EXPECT(p != NULL, "the report lacks %s (in this order)", sections[i]);
        if (p) at = p;
    }
    /* the fit's picture, the correlations, the singular values, and one per test */
    EXPECT(count(html, "<svg ") == 5, "%d pictures, want 5", count(html, "<svg "));
    EXPECT(count(html, "<figure>") == 5 && count(html, "</figure>") == 5, "figures not 5");
    EXPECT(strstr(html, "c&lt;3&gt;&amp;&quot;x&quot;") && !strstr(html, "c<3>"), "a hostile id not escaped");
    EXPECT(strstr(html, "2 peaks found, &lt;both&gt; paired &amp; 1 mode missed") != NULL, "a note not escaped");
    EXPECT(strstr(html, "synthetic/&lt;data&gt;.csv") && !strstr(html, "<data>"), "the source not escaped");
    EXPECT(strstr(html, "made by test_report.c") != NULL, "no provenance");
    /* the only http in the page is the configuration id, as escaped text; no attribute links out */
    EXPECT(count(html, "http") == count(html, "http://c5"), "an external reference: %d http", count(html, "http"));
    EXPECT(!strstr(html, "src=") && !strstr(html, "<script") && !strstr(html, "<link"), "a fetched resource");
    /* the ids of the five pictures do not collide */
    for (int k = 1; k <= 5; k++) {
        char id[32];
        snprintf(id, sizeof id, "id=\"f%d-", k);
        EXPECT(strstr(html, id) != NULL, "no ids prefixed f%d-", k);
    }
    /* the same bytes again: no date, no address */
    rc = write_report(path2, &in, err, sizeof err);
    char *html2 = rc ? NULL : slurp_file(path2, &len2);
    EXPECT(html2 && len2 == len && memcmp(html, html2, len) == 0, "two reports of one fit differ");
    free(html2);
    free(html);

    /* a report that cannot be written: a message naming it, nothing left, the old file kept */
    char nowhere[300];
    snprintf(nowhere, sizeof nowhere, "%s/missing/r.html", dir);
    EXPECT(write_report(nowhere, &in, err, sizeof err) == -1 && strstr(err, nowhere), "writing into a missing folder: %s", err);
    in.ntests = 1;
    tests[0].n = tests[0].nmodel = 0;   /* a panel that cannot be drawn */
    EXPECT(write_report(path, &in, err, sizeof err) == -1, "a report with a bad panel was written");
    html = slurp_file(path, &len2);
    EXPECT(html && len2 == len, "the earlier report was touched by a failed one");
    free(html);
    unlink(path);
    unlink(path2);
    EXPECT(rmdir(dir) == 0, "temporary files left in %s", dir);

    /* an evaluation (no search): no before, no minima; still a whole report */
    ident_fit *e = ident_fit_new(arm, d);
    assert_non_null(e);
    assert_int_equal(ident_fit_add_free(e, "k"), IDENT_OK);
    assert_int_equal(ident_fit_evaluate(e), IDENT_OK);
    report_fit_input ie = { .fit = e, .data = d, .model = &m, .data_path = "x.csv" };
    char dir2[] = "/tmp/flexid-test-report-XXXXXX";
    assert_non_null(mkdtemp(dir2));
    snprintf(path, sizeof path, "%s/e.html", dir2);
    rc = write_report(path, &ie, err, sizeof err);
    if (rc) fail_msg("report_fit of an evaluation: %s", err);
    html = slurp_file(path, NULL);
    EXPECT(html && !strstr(html, "id=\"minima\"") && !strstr(html, "id=\"tests\"") && strstr(html, "No search"),
           "the evaluation's report");
    free(html);
    unlink(path);
    rmdir(dir2);
    ident_fit_free(e);

    free(s);
    ident_fit_free(f);
    ident_data_free(d);
    flex_arm_free(arm);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_escape),  cmocka_unit_test(test_svg_inline), cmocka_unit_test(test_unwrap),
        cmocka_unit_test(test_words),   cmocka_unit_test(test_panel),      cmocka_unit_test(test_report_hook),
    };
    return cmocka_run_group_tests_name("report", tests, NULL, NULL);
}
