/* report.c: the HTML reports of fit, compare and design (report.h). The numbers come from the
 * libraries' getters, the sentences from the text report's own printers (caught with
 * html_capture), the pictures from figures.c as SVG inlined into the page; the file is
 * written whole or not at all. */
#include "report.h"
#include "fit_report.h"
#include "html.h"
#include "map.h"
#include "output.h"

#include <math.h>
#include <nlopt.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- shared pieces */

typedef struct {
    FILE *fp;
    int figures;          /* pictures inlined so far (their ids' prefix) */
    char *err;
    size_t errlen;
} page;

static void num(FILE *fp, const char *fmt, double v)
{
    if (isfinite(v)) fprintf(fp, fmt, v);
    else fputs("-", fp);
}

static void pct(FILE *fp, double v) { num(fp, "%.2f%%", 100 * v); }

/* A cell with escaped text: <td class="l">text</td>. */
static void cell_text(FILE *fp, const char *s)
{
    fputs("<td class=\"l\">", fp);
    html_text(fp, s);
    fputs("</td>", fp);
}

static void head_cells(FILE *fp, const char *const *names, int n)
{
    fputs("<tr>", fp);
    for (int i = 0; i < n; i++) {
        fputs(names[i][0] == '<' ? "<th class=\"l\">" : "<th>", fp);
        html_text(fp, names[i] + (names[i][0] == '<'));
        fputs("</th>", fp);
    }
    fputs("</tr>\n", fp);
}

/* One header cell per fitted parameter, named. */
static void param_heads(FILE *fp, const ident_fit *f, int nf)
{
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        fputs("<th>", fp);
        html_text(fp, p.name);
        fputs("</th>", fp);
    }
}

/* A drawn picture (d->svg) as a figure with its caption; the picture is freed. */
static int put_figure(page *pg, plot_dest *d, const char *label, const char *caption)
{
    FILE *fp = pg->fp;
    fputs("<figure>\n", fp);
    int rc = html_svg(fp, d->svg, d->len, ++pg->figures, label, pg->err, pg->errlen);
    free(d->svg);
    d->svg = NULL;
    if (rc) return -1;
    fputs("\n<figcaption>", fp);
    html_text(fp, caption);
    fputs("</figcaption>\n</figure>\n", fp);
    return 0;
}

static void footer(FILE *fp, const char *seed_words)
{
    char cmd[8192];
    cli_command_line(cmd, sizeof cmd);
    fputs("<footer>\n<p>Made by <code>", fp);
    html_textf(fp, "flexid %s (model library %s)", FLEX_VERSION, flex_version());
    fputs("</code> with the command below, run from the directory the paths are relative to. ", fp);
    html_text(fp, seed_words);
    fputs(" The report carries no date, so the same run makes the same file.</p>\n<pre>", fp);
    html_text(fp, cmd);
    fputs("</pre>\n</footer>\n", fp);
}

/* Begin the page in the output's stream (an output of the command's set, output.h, which puts
 * it in place or removes it). */
static void open_page(const cli_out *out, page *pg, const char *title, char *err, size_t errlen)
{
    *pg = (page){ cli_out_fp(out), 0, err, errlen };
    html_begin(pg->fp, title);
}

static int close_page(const cli_out *out, int rc, char *err, size_t errlen)
{
    if (rc) {
        /* a picture's own message is about "picture": name the report */
        char why[1024];
        snprintf(why, sizeof why, "%s", err);
        snprintf(err, errlen, "%s: %s", cli_out_name(out), why);
        return -1;
    }
    html_end(cli_out_fp(out));
    return 0;
}

static void provenance(FILE *fp, const ident_data *d)
{
    const char *prov = d ? ident_data_provenance(d) : "";
    if (!*prov) return;
    fputs("<dt>Provenance</dt><dd><pre>", fp);
    /* the file's comment lines without their comment marks */
    for (const char *line = prov, *nl; *line; line = nl ? nl + 1 : line + strlen(line)) {
        nl = strchr(line, '\n');
        size_t n = nl ? (size_t)(nl - line) : strlen(line);
        if (n && line[0] == '#') { line++; n--; }
        if (n && line[0] == ' ') { line++; n--; }
        char buf[1024];
        snprintf(buf, sizeof buf, "%.*s", (int)(n < sizeof buf ? n : sizeof buf - 1), line);
        html_text(fp, buf);
        if (nl) fputc('\n', fp);
    }
    fputs("</pre></dd>\n", fp);
}

/* The verdict's class for the style sheet. */
static const char *verdict_class(ident_verdict v)
{
    return v == IDENT_VERDICT_GOOD ? "good" : v == IDENT_VERDICT_UNDETERMINED ? "bad" : "caution";
}

/* ---------------------------------------------------------------- fit: sections */

static void fit_what(page *pg, const report_fit_input *in, const ident_fit_summary *s)
{
    FILE *fp = pg->fp;
    const ident_fit *f = in->fit;
    const ident_data *d = in->data;
    const flex_arm *arm = ident_fit_arm(f);
    int nj = ident_data_njoints(d), nf = ident_fit_nfree(f);
    double omega = flex_arm_omega(arm), scale;
    fputs("<section id=\"fitted\">\n<h2>What was fitted</h2>\n<dl>\n<dt>Data</dt><dd><code>", fp);
    html_text(fp, ident_data_source(d));
    fprintf(fp, "</code>: %d configurations, %d measured peaks</dd>\n", ident_data_nconfigs(d), ident_data_npeaks(d));
    provenance(fp, d);
    if (in->spec_path) {
        fputs("<dt>Specification</dt><dd><code>", fp);
        html_text(fp, in->spec_path);
        fputs("</code> (its settings, with the command line's options over them)</dd>\n", fp);
    }
    fputs("<dt>Units</dt><dd>", fp);
    html_textf(fp, "frequencies in %s", ident_unit_name(in->model->unit));
    if (in->model->unit == IDENT_UNIT_NORM) html_textf(fp, " (multiples of omega = %g rad/s)", omega);
    fputs("; angles in degrees; residuals relative, (predicted - measured) / measured</dd>\n<dt>Arm</dt><dd>", fp);
    if (in->model->arm_path) {
        fputs("<code>", fp);
        html_text(fp, in->model->arm_path);
        fputs("</code>", fp);
    } else fputs("the built-in reference arm (<code>arms/reference.arm</code>, the paper's Table 1 values)", fp);
    if (in->model->params_in) {
        fputs(", parameters from <code>", fp);
        html_text(fp, in->model->params_in);
        fputs("</code>", fp);
    }
    fputs("</dd>\n<dt>Free</dt><dd>", fp);
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        html_textf(fp, "%s%s", j ? ", " : "", p.name);
    }
    fputs("</dd>\n<dt>Search</dt><dd>", fp);
    ident_loss loss = ident_fit_get_loss(f, &scale);
    if (s->starts > 0)
        html_textf(fp, "NLopt %s from %d start%s (the initial point, then a Halton sequence shifted by seed %lu); loss %s",
                   ident_fit_get_algorithm(f), s->starts, s->starts > 1 ? "s" : "", ident_fit_get_seed(f),
                   ident_loss_name(loss));
    else html_textf(fp, "none: evaluated at the given values (--evaluate); loss %s", ident_loss_name(loss));
    if (loss != IDENT_LOSS_L2) html_textf(fp, " of scale %g", scale);
    fputs("</dd>\n</dl>\n", fp);

    fputs("<h3>Configurations (tests)</h3>\n<table>\n<tr><th class=\"l\">config</th>", fp);
    for (int j = 0; j < nj; j++) fprintf(fp, "<th>theta%d [deg]</th>", j + 1);
    fputs("<th class=\"l\">locked</th><th>peaks</th><th class=\"l\">families</th><th>line</th></tr>\n", fp);
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_data_config(d, c, &cf);
        char locks[3 * FLEX_MAX_JOINTS + 1], fams[8] = "";
        fio_format_locks(cf.locks, nj, locks, sizeof locks);
        int t = 0, r = 0, any = 0, x = 0;
        for (int k = 0; k < cf.npeaks; k++) {
            char fam = ident_data_peak(d, cf.peak[k])->family;
            t |= fam == 't';
            r |= fam == 'r';
            any |= fam == 0;
            x |= fam == 'x';
        }
        snprintf(fams, sizeof fams, "%s%s%s%s", t ? "t" : "", r ? "r" : "", any ? "*" : "", x ? "x" : "");
        fputs("<tr>", fp);
        cell_text(fp, cf.id);
        for (int j = 0; j < nj; j++) fprintf(fp, "<td>%.2f</td>", cf.deg[j]);
        cell_text(fp, locks[0] ? locks : "-");
        fprintf(fp, "<td>%d</td>", cf.npeaks);
        cell_text(fp, fams);
        fprintf(fp, "<td>%d</td></tr>\n", cf.line);
    }
    fputs("</table>\n<p class=\"sub\">families: t tangential, r radial, * either, x ignored; line: of the data "
          "file</p>\n", fp);

    fputs("<h3>The arm's parameters</h3>\n<table>\n<tr><th class=\"l\">name</th><th>value</th><th class=\"l\">"
          "role</th></tr>\n", fp);
    for (int i = 0; i < flex_arm_nparams(arm); i++) {
        double v = 0;
        flex_arm_param_value(arm, i, &v);
        const char *name = flex_arm_param_name(arm, i);
        int free_j = -1;
        for (int j = 0; j < nf; j++) {
            ident_param p;
            ident_fit_param(f, j, &p);
            if (p.index == i) free_j = j;
        }
        fputs("<tr>", fp);
        cell_text(fp, name);
        fprintf(fp, "<td>%.8g</td>", v);
        if (free_j >= 0) {
            ident_param p;
            ident_fit_param(f, free_j, &p);
            fputs("<td class=\"l\">", fp);
            html_textf(fp, "free: from %.6g, bounds [%.6g, %.6g]%s", p.initial, p.lower, p.upper,
                       p.log_scale ? ", log scale" : "");
            fputs("</td>", fp);
        } else fputs("<td class=\"l\">fixed</td>", fp);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n</section>\n", fp);
}

static void fit_parameters(page *pg, const ident_fit *f)
{
    FILE *fp = pg->fp;
    int nf = ident_fit_nfree(f);
    ident_bootstrap_summary b;
    int boot = ident_fit_bootstrap_summary(f, &b) == IDENT_OK;
    fputs("<section id=\"parameters\">\n<h2>Parameters</h2>\n<p>95% intervals: ", fp);
    html_text(fp, fit_interval_kind(f));
    fputs(". Relative standard error: standard error over the value.</p>\n<table>\n", fp);
    static const char *const cols[] = { "<name", "value", "std. error", "rel. SE", "95% interval", "initial", "lower",
                                        "upper", "<note" };
    head_cells(fp, cols, 9);
    int open = 0;
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        char iv[64], note[160] = "";
        fit_format_interval(&p, iv, sizeof iv);
        open |= p.ci_open;
        if (!p.determined) snprintf(note, sizeof note, "not determined");
        for (int i = 0; i < ident_fit_ndiag(f); i++) {
            ident_diag g;
            ident_fit_diag(f, i, &g);
            if (g.kind == IDENT_DIAG_AT_BOUND && g.param[0] == j)
                snprintf(note, sizeof note, "at its %s bound", g.count ? "upper" : "lower");
            if (g.kind == IDENT_DIAG_LARGE_SE && g.param[0] == j && !note[0]) snprintf(note, sizeof note, "rough (rel. SE above 25%%)");
        }
        fputs("<tr>", fp);
        cell_text(fp, p.name);
        fprintf(fp, "<td>%.8g</td><td>", p.value);
        if (isfinite(p.se)) fprintf(fp, "%.4g</td><td>%.1f%%", p.se, 100 * p.rel_se);
        else fputs("undetermined</td><td>-", fp);
        fputs("</td>", fp);
        cell_text(fp, iv);
        fprintf(fp, "<td>%.6g</td><td>%.6g</td><td>%.6g</td>", p.initial, p.lower, p.upper);
        cell_text(fp, note);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);
    if (open) fputs("<p>An end written ( or ) reached the bound before the cost rose far enough: the data do not close it.</p>\n", fp);
    if (boot) {
        fprintf(fp, "<h3>Parametric bootstrap</h3>\n<p>%d data sets made from the fitted model with the estimated noise, "
                    "each refitted from the optimum; %d failed.</p>\n<table>\n", b.replicates, b.failed);
        static const char *const bc[] = { "<name", "mean", "sd", "2.5%", "97.5%" };
        head_cells(fp, bc, 5);
        for (int j = 0; j < nf; j++) {
            ident_param p;
            ident_fit_param(f, j, &p);
            fputs("<tr>", fp);
            cell_text(fp, p.name);
            fprintf(fp, "<td>%.6g</td><td>%.4g</td><td>%.4g</td><td>%.4g</td></tr>\n", b.mean[j], b.sd[j], b.q025[j], b.q975[j]);
        }
        fputs("</table>\n", fp);
    }
    fputs("<h3>Warnings</h3>\n<ul class=\"warnings\">\n", fp);
    for (int i = 0; i < ident_fit_ndiag(f); i++) {
        ident_diag g;
        html_capture c;
        ident_fit_diag(f, i, &g);
        fputs("<li>", fp);
        if (html_capture_open(&c)) {
            fit_print_diag(c.fp, f, &g);
            html_capture_put(&c, fp);
        }
        fputs("</li>\n", fp);
    }
    if (!ident_fit_ndiag(f)) fputs("<li class=\"none\">none</li>\n", fp);
    fputs("</ul>\n</section>\n", fp);
}

static int fit_residuals(page *pg, const report_fit_input *in, const ident_fit_summary *s)
{
    FILE *fp = pg->fp;
    const ident_fit *f = in->fit;
    const ident_data *d = in->data;
    const cli_model_opts *m = in->model;
    int searched = s->starts > 0, nj = ident_data_njoints(d);
    double omega = flex_arm_omega(ident_fit_arm(f));
    const ident_residual *before = ident_fit_residuals(f, 0), *after = ident_fit_residuals(f, 1);
    const ident_residual *held = ident_fit_cv_residuals(f);
    fputs("<section id=\"residuals\">\n<h2>Residuals</h2>\n<p>", fp);
    html_capture c;
    if (html_capture_open(&c)) {   /* the text report's summary lines and goodness of fit */
        if (searched) fit_print_summary(c.fp, "before", &s->before);
        fit_print_summary(c.fp, searched ? "after" : "at the given values", &s->after);
        fit_print_goodness(c.fp, f);
        html_capture_put_lines(&c, fp);
    }
    fputs("</p>\n", fp);
    plot_dest pd = { 0 };
    if (fig_fit(&pd, f, d, m, pg->err, pg->errlen)
        || put_figure(pg, &pd, "predicted against measured frequencies, and the residuals by configuration and mode",
                      "Above: each peak's predicted frequency against its measured one. Below: the relative residuals, "
                      "peaks grouped by configuration and named by the mode they paired with; the range is that of the "
                      "fitted residuals, and points beyond it sit on its edge. Unpaired peaks are crosses on the edge."))
        return -1;

    fputs("<h3>Per configuration</h3>\n<table>\n<tr><th class=\"l\">config</th><th>peaks</th>", fp);
    if (searched) fputs("<th>paired before</th><th>RMS before</th>", fp);
    fputs("<th>paired</th><th>RMS</th>", fp);
    if (held) fputs("<th>RMS left out</th>", fp);
    fputs("<th class=\"l\">flag</th></tr>\n", fp);
    for (int k = 0; k < ident_data_nconfigs(d); k++) {
        ident_config cf;
        ident_data_config(d, k, &cf);
        int p0, p1, ph;
        double rb = fit_config_rms(&cf, before, &p0), ra = fit_config_rms(&cf, after, &p1);
        int flagged = ident_fit_config_flagged(f, k);
        fprintf(fp, "<tr%s>", flagged ? " class=\"standsout\"" : "");
        cell_text(fp, cf.id);
        fprintf(fp, "<td>%d</td>", cf.npeaks);
        if (searched) {
            fprintf(fp, "<td>%d</td><td>", p0);
            pct(fp, rb);
            fputs("</td>", fp);
        }
        fprintf(fp, "<td>%d</td><td>", p1);
        pct(fp, ra);
        fputs("</td>", fp);
        if (held) {
            fputs("<td>", fp);
            pct(fp, fit_config_rms(&cf, held, &ph));
            fputs("</td>", fp);
        }
        cell_text(fp, flagged ? "stands out" : "");
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);

    fputs("<h3>Per peak</h3>\n<table class=\"wide\">\n<tr><th class=\"l\">config</th>", fp);
    for (int j = 0; j < nj; j++) fprintf(fp, "<th>theta%d</th>", j + 1);
    fprintf(fp, "<th class=\"l\">family</th><th>measured [%s]</th>", ident_unit_name(m->unit));
    if (searched) fprintf(fp, "<th>before: predicted [%s]</th><th>before: mode</th><th>before: residual</th>", ident_unit_name(m->unit));
    fprintf(fp, "<th>predicted [%s]</th><th>mode</th><th>residual</th><th>z</th>", ident_unit_name(m->unit));
    if (held) fputs("<th>left out: residual</th>", fp);
    fputs("<th class=\"l\">flag</th></tr>\n", fp);
    for (int k = 0; k < ident_data_npeaks(d); k++) {
        const ident_peak *p = ident_data_peak(d, k);
        const ident_residual *r = &after[k];
        ident_config cf;
        ident_data_config(d, ident_data_peak_config(d, k), &cf);
        const char *flag = fit_peak_flag(r);
        char label[8], lb[8];
        fit_mode_label(r, label);
        fit_mode_label(&before[k], lb);
        fprintf(fp, "<tr%s%s%s>", *flag ? " class=\"" : "", flag, *flag ? "\"" : "");
        cell_text(fp, cf.id);
        for (int j = 0; j < nj; j++) fprintf(fp, "<td>%.2f</td>", cf.deg[j]);
        fprintf(fp, "<td class=\"l\">%c</td><td>%.4f</td>", p->family ? p->family : '*', fit_shown(p->freq, p->unit, m, omega));
        if (searched) {
            if (before[k].mode) fprintf(fp, "<td>%.4f</td>", fit_shown(before[k].predicted, p->unit, m, omega));
            else fputs("<td>-</td>", fp);
            fprintf(fp, "<td>%s</td><td>", lb);
            if (before[k].mode) fprintf(fp, "%+.2f%%", 100 * before[k].rel);
            else fputs(p->family == 'x' ? "ignored" : "unpaired", fp);
            fputs("</td>", fp);
        }
        if (r->mode) fprintf(fp, "<td>%.4f</td><td>%s</td><td>%+.2f%%</td>", fit_shown(r->predicted, p->unit, m, omega),
                             label, 100 * r->rel);
        else fputs("<td>-</td><td>-</td><td>-</td>", fp);
        fputs("<td>", fp);
        num(fp, "%.2f", r->z);
        fputs("</td>", fp);
        if (held) {
            fputs("<td>", fp);
            if (held[k].mode) fprintf(fp, "%+.2f%%", 100 * held[k].rel);
            else fputs(p->family == 'x' ? "-" : "unpaired", fp);
            fputs("</td>", fp);
        }
        cell_text(fp, flag);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n</section>\n", fp);
    return 0;
}

/* The campaign hook: one panel per test, as the campaign code filled them. */
static int fit_tests(page *pg, const report_fit_input *in)
{
    FILE *fp = pg->fp;
    if (in->ntests <= 0) return 0;
    fputs("<section id=\"tests\">\n<h2>Tests</h2>\n<p>Each swept-sine test: the measured response (outlines) over the "
          "calibrated model's (line), the peaks paired with a mode (dashed, labelled with the mode), the modes the "
          "model predicts clearly visible that no peak matched (dotted), the bands left out (shaded).</p>\n", fp);
    for (int i = 0; i < in->ntests; i++) {
        plot_dest pd = { 0 };
        const fig_test *t = &in->tests[i];
        if (fig_test_panel(&pd, t, pg->err, pg->errlen)) return -1;
        const char *note = in->test_notes ? in->test_notes[i] : NULL;
        if (put_figure(pg, &pd, t->title ? t->title : "test", note ? note : (t->title ? t->title : ""))) return -1;
    }
    fputs("</section>\n", fp);
    return 0;
}

static void fit_minima(page *pg, const ident_fit *f, const ident_fit_summary *s)
{
    FILE *fp = pg->fp;
    int nb = ident_fit_nbasins(f), nf = ident_fit_nfree(f);
    if (s->starts <= 0) return;
    fprintf(fp, "<section id=\"minima\">\n<h2>Minima found</h2>\n<p>The distinct minima the %d starts ended in (one "
                "minimum: parameters within 0.1%% of their range, likelihoods within 1%%), best first; likelihood ratio = "
                "L(minimum) / L(best) = ", s->starts);
    html_text(fp, fit_likelihood_formula(f));
    fputs(". A ratio of at least 0.05 means the data cannot reject that minimum.</p>\n<table>\n<tr><th>minimum</th>"
          "<th>starts</th><th>cost</th><th>RMS</th><th>likelihood ratio</th>", fp);
    param_heads(fp, f, nf);
    fputs("</tr>\n", fp);
    for (int b = 0; b < nb; b++) {
        ident_basin bs;
        ident_fit_basin(f, b, &bs);
        fprintf(fp, "<tr%s><td>%d</td><td>%d</td><td>%.6g</td><td>", b == 0 ? " class=\"best\"" : "", b + 1, bs.count, bs.cost);
        pct(fp, bs.rms);
        fprintf(fp, "</td><td>%.3g</td>", bs.likelihood_ratio);
        for (int j = 0; j < nf; j++) fprintf(fp, "<td>%.6g</td>", bs.value[j]);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);
    if (s->unconverged)
        fprintf(fp, "<p>%d start%s ended without converging (maxeval reached or the model failed): not counted.</p>\n",
                s->unconverged, s->unconverged > 1 ? "s" : "");
    fputs("</section>\n", fp);
}

static void fit_cv(page *pg, const ident_fit *f, const ident_data *d)
{
    FILE *fp = pg->fp;
    ident_cv_summary cv;
    if (ident_fit_cv_summary(f, &cv) != IDENT_OK) return;
    const ident_residual *in_fit = ident_fit_residuals(f, 1);
    fputs("<section id=\"cv\">\n<h2>Cross-validation</h2>\n<p>Leave one configuration out: each fold refitted from the "
          "initial values with fresh starts, without it; then it is predicted. A held-out peak that the fold's model "
          "cannot pair counts as a 100% residual.</p>\n<table>\n<tr><th class=\"l\">config</th><th>peaks</th>"
          "<th>RMS in the fit</th><th>RMS left out</th><th>unpaired</th>", fp);
    int nf = ident_fit_nfree(f);
    param_heads(fp, f, nf);
    fputs("</tr>\n", fp);
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_cv_fold fold;
        int p0;
        ident_data_config(d, c, &cf);
        ident_fit_cv_fold(f, c, &fold);
        fputs("<tr>", fp);
        cell_text(fp, cf.id);
        fprintf(fp, "<td>%d</td><td>", fold.peaks);
        pct(fp, fit_config_rms(&cf, in_fit, &p0));
        fputs("</td><td>", fp);
        pct(fp, fold.rms);
        if (fold.failed) fputs("</td><td>failed</td>", fp);
        else fprintf(fp, "</td><td>%d</td>", fold.unpaired);
        for (int j = 0; j < nf; j++) {
            fputs("<td>", fp);
            num(fp, "%.4g", fold.failed ? NAN : fold.value[j]);
            fputs("</td>", fp);
        }
        fputs("</tr>\n", fp);
    }
    fprintf(fp, "</table>\n<p>Prediction RMS over all %d left-out peaks, an unpaired one counting as a 100%% residual: "
                "<b>", cv.peaks);
    pct(fp, cv.rms);
    fprintf(fp, "</b> (over the %d that paired: ", cv.peaks - cv.unpaired);
    pct(fp, cv.rms_paired);
    fputs("). Parameters across the folds:", fp);
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        html_textf(fp, "%s %s %.4g to %.4g (sd %.3g)", j ? ";" : "", p.name, cv.spread_min[j], cv.spread_max[j],
                   cv.spread_sd[j]);
    }
    fputs(".</p>\n</section>\n", fp);
}

static int fit_identifiability(page *pg, const ident_fit *f, const ident_fit_summary *s)
{
    FILE *fp = pg->fp;
    int nf = ident_fit_nfree(f);
    const double *corr = ident_fit_correlations(f), *sv = ident_fit_singular_values(f), *vec = ident_fit_singular_vectors(f);
    fprintf(fp, "<section id=\"identifiability\">\n<h2>Identifiability</h2>\n<p>%d of %d directions determined "
                "(singular values above 1e-6 of the largest); %d degrees of freedom left.",
            s->rank, nf, s->dof);
    if (sv[nf - 1] > 0) fprintf(fp, " Condition number of the weighted sensitivity matrix: %.3g.", sv[0] / sv[nf - 1]);
    fputs("</p>\n", fp);
    plot_dest pd = { 0 };
    if (fig_correlations(&pd, f, pg->err, pg->errlen)
        || put_figure(pg, &pd, "correlations of the fitted parameters",
                      "Correlations of the fitted parameters, from the Jacobian at the optimum: red positive, blue "
                      "negative; beyond 0.95 the data trade one parameter against the other."))
        return -1;
    fputs("<table>\n<tr><th></th>", fp);
    param_heads(fp, f, nf);
    fputs("</tr>\n", fp);
    for (int i = 0; i < nf; i++) {
        ident_param p;
        ident_fit_param(f, i, &p);
        fputs("<tr><th class=\"l\">", fp);
        html_text(fp, p.name);
        fputs("</th>", fp);
        for (int j = 0; j < nf; j++) {
            fputs("<td>", fp);
            num(fp, "%.3f", corr[i + nf * j]);
            fputs("</td>", fp);
        }
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);
    pd = (plot_dest){ 0 };
    if (fig_singular_values(&pd, f, pg->err, pg->errlen)
        || put_figure(pg, &pd, "singular values of the weighted sensitivity matrix",
                      "Singular values of d(residual)/d(ln p), largest first: a small one is a direction of the "
                      "parameters (below) that the data hardly see."))
        return -1;
    fputs("<table>\n<tr><th class=\"l\">direction</th><th>singular value</th>", fp);
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        fputs("<th>", fp);
        html_textf(fp, "%s%s", p.value > 0 ? "ln " : "", p.name);
        fputs("</th>", fp);
    }
    fputs("</tr>\n", fp);
    for (int k = 0; k < nf; k++) {
        fprintf(fp, "<tr><td class=\"l\">s%d</td><td>%.4g</td>", k + 1, sv[k]);
        for (int j = 0; j < nf; j++) fprintf(fp, "<td>%+.3f</td>", vec[j + nf * k]);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n</section>\n", fp);
    return 0;
}

/* ---------------------------------------------------------------- fit */

int report_fit(const cli_out *out, const report_fit_input *in, char *err, size_t errlen)
{
    const ident_fit *f = in->fit;
    ident_fit_summary s;
    if (ident_fit_get_summary(f, &s) != IDENT_OK || !ident_fit_residuals(f, 1)) {
        snprintf(err, errlen, "%s: no result to report", cli_out_name(out));
        return -1;
    }
    char title[512], freelist[256] = "";
    for (int j = 0, at = 0; j < ident_fit_nfree(f) && at < (int)sizeof freelist; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        at += snprintf(freelist + at, sizeof freelist - (size_t)at, "%s%s", j ? ", " : "", p.name);
    }
    snprintf(title, sizeof title, "Calibration report: %s", fig_basename(ident_data_source(in->data)));
    page pg;
    open_page(out, &pg, title, err, errlen);
    FILE *fp = pg.fp;
    fputs("<header>\n<h1>", fp);
    html_text(fp, title);
    fputs("</h1>\n<p class=\"sub\">", fp);
    html_textf(fp, "flexid fit of %s to %d peaks at %d configurations", freelist, ident_data_npeaks(in->data),
               ident_data_nconfigs(in->data));
    fprintf(fp, "</p>\n</header>\n<p class=\"verdict %s\">", verdict_class(ident_fit_verdict(f)));
    html_capture c;
    if (html_capture_open(&c)) {
        fit_print_verdict(c.fp, f);
        html_capture_put(&c, fp);
    }
    fputs("</p>\n<nav><p>Contents: <a href=\"#fitted\">what was fitted</a> &middot; <a href=\"#parameters\">"
          "parameters</a> &middot; <a href=\"#residuals\">residuals</a>", fp);
    if (in->ntests > 0) fputs(" &middot; <a href=\"#tests\">tests</a>", fp);
    if (s.starts > 0) fputs(" &middot; <a href=\"#minima\">minima</a>", fp);
    ident_cv_summary cv;
    if (ident_fit_cv_summary(f, &cv) == IDENT_OK) fputs(" &middot; <a href=\"#cv\">cross-validation</a>", fp);
    fputs(" &middot; <a href=\"#identifiability\">identifiability</a></p></nav>\n", fp);
    fit_what(&pg, in, &s);
    fit_parameters(&pg, f);
    int rc = fit_residuals(&pg, in, &s) || fit_tests(&pg, in);
    if (!rc) {
        fit_minima(&pg, f, &s);
        fit_cv(&pg, f, in->data);
        rc = fit_identifiability(&pg, f, &s);
    }
    if (!rc) {
        fputs("<section id=\"search\">\n<h2>Search</h2>\n<p>", fp);
        if (s.starts > 0)
            html_textf(fp, "%d model evaluations in %d objective calls; the best from start %d (%s); NLopt: %s.",
                       s.evaluations, s.objective_calls, s.best_start + 1, s.best_start ? "a Halton point" : "the initial point",
                       nlopt_result_to_string((nlopt_result)s.nlopt_status));
        else html_text(fp, "No search (--evaluate): everything above is at the given parameter values.");
        fputs("</p>\n</section>\n", fp);
        char seed[160];
        if (s.starts > 0)
            snprintf(seed, sizeof seed, "Seed %lu: the same data, settings and seed give the same numbers, whatever the "
                                        "threads.", ident_fit_get_seed(f));
        else snprintf(seed, sizeof seed, "No random numbers were drawn.");
        footer(fp, seed);
    }
    return close_page(out, rc, err, errlen);
}

/* ---------------------------------------------------------------- compare */

int report_compare(const cli_out *out, const report_compare_input *in, char *err, size_t errlen)
{
    char title[512];
    snprintf(title, sizeof title, "Model comparison: %s", fig_basename(in->data_path));
    page pg;
    open_page(out, &pg, title, err, errlen);
    FILE *fp = pg.fp;
    fputs("<header>\n<h1>", fp);
    html_text(fp, title);
    fprintf(fp, "</h1>\n<p class=\"sub\">flexid compare: %d model structure%s fitted to the same peaks</p>\n</header>\n",
            in->nmodels, in->nmodels > 1 ? "s" : "");
    fputs("<p class=\"verdict\">", fp);
    html_text(fp, in->conclusion && *in->conclusion ? in->conclusion : "no model could be compared");
    fputs("</p>\n<section id=\"data\">\n<h2>Data</h2>\n<dl>\n<dt>Data</dt><dd><code>", fp);
    html_text(fp, in->data_path);
    fputs("</code>", fp);
    if (in->data) fprintf(fp, ": %d configurations, %d measured peaks", ident_data_nconfigs(in->data), ident_data_npeaks(in->data));
    fputs("</dd>\n", fp);
    provenance(fp, in->data);
    fputs("<dt>Method</dt><dd>Each structure fitted with the default multi-start and cross-validated leaving out each "
          "configuration, every fold refitted from fresh starts; a held-out peak that the fold's model cannot pair "
          "counts as a 100% residual. AICc and BIC from the cost S of n peaks with p determined parameters.</dd>\n"
          "</dl>\n</section>\n", fp);
    fputs("<section id=\"models\">\n<h2>Models</h2>\n<table>\n", fp);
    static const char *const cols[] = { "<model", "<free", "<arm", "params", "RMS", "CV RMS", "CV unpaired", "AICc", "BIC",
                                        "<verdict" };
    head_cells(fp, cols, 10);
    for (int i = 0; i < in->nmodels; i++) {
        const report_model *r = &in->models[i];
        fputs("<tr>", fp);
        cell_text(fp, r->name);
        cell_text(fp, r->free_list);
        cell_text(fp, r->arm && *r->arm ? r->arm : "(default)");
        fprintf(fp, "<td>%d</td>", r->nparams);
        if (r->failed) { fputs("<td colspan=\"6\" class=\"l\">the fit failed</td></tr>\n", fp); continue; }
        fputs("<td>", fp);
        pct(fp, r->rms);
        fputs("</td><td>", fp);
        pct(fp, r->cv_rms);
        fprintf(fp, "</td><td>%d</td><td>", r->cv_unpaired);
        num(fp, "%.3f", r->aicc);
        fputs("</td><td>", fp);
        num(fp, "%.3f", r->bic);
        fputs("</td>", fp);
        cell_text(fp, r->verdict);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);
    /* the models side by side as a picture: fit and prediction */
    double x[64], rms[64], cv[64];
    plot_tick ticks[64];
    int n = in->nmodels < 64 ? in->nmodels : 64;
    for (int i = 0; i < n; i++) {
        x[i] = i + 1;
        rms[i] = in->models[i].failed ? NAN : 100 * in->models[i].rms;
        cv[i] = in->models[i].failed ? NAN : 100 * in->models[i].cv_rms;
        ticks[i] = (plot_tick){ .x = i + 1, .text = in->models[i].name, .row = 1 };
    }
    plot_series se[2] = {
        { .label = "RMS of the fit", .n = n, .x = x, .y = rms, .color = PLOT_T, .style = PLOT_POINTS, .mark = PLOT_MARK_SQUARE,
          .width = 1.6 },
        { .label = "cross-validated RMS (prediction)", .n = n, .x = x, .y = cv, .color = 3, .style = PLOT_POINTS,
          .mark = PLOT_MARK_DIAMOND, .filled = 1 },
    };
    plot_panel panel = { .title = "Fit and prediction of each model structure", .xlabel = "model",
                         .ylabel = "relative residual, RMS [%]", .nseries = 2, .series = se, .nticks = n, .ticks = ticks,
                         .xmin = 0.5, .xmax = n + 0.5, .ymin = 0 };
    for (int i = 0; i < n; i++) panel.ymax = fmax(panel.ymax, 1.1 * fmax(isfinite(rms[i]) ? rms[i] : 0, isfinite(cv[i]) ? cv[i] : 0));
    plot_dest pd = { .width = 900, .height = 460 };
    int rc = plot_figure(&pd, 1, &panel, err, errlen)
             || put_figure(&pg, &pd, "RMS and cross-validated RMS of each model",
                           "A model that fits better but predicts worse (CV RMS above its RMS by much) fits the noise.");
    if (!rc) {
        fputs("<h3>Each model's fit</h3>\n", fp);
        for (int i = 0; i < in->nmodels; i++) {
            const report_model *r = &in->models[i];
            if (r->failed) continue;
            fputs("<p><b>", fp);
            html_text(fp, r->name);
            fputs("</b>: ", fp);
            html_text(fp, r->verdict_line);
            fputs("</p>\n<table>\n<tr><th class=\"l\">parameter</th><th>value</th><th>rel. SE</th></tr>\n", fp);
            for (int j = 0; j < r->nfree; j++) {
                fputs("<tr>", fp);
                cell_text(fp, r->param_name[j]);
                fprintf(fp, "<td>%.6g</td><td>", r->value[j]);
                if (isfinite(r->rel_se[j])) fprintf(fp, "%.1f%%", 100 * r->rel_se[j]);
                else fputs("undetermined", fp);
                fputs("</td></tr>\n", fp);
            }
            fputs("</table>\n", fp);
        }
        fputs("</section>\n", fp);
        char seed[160];
        snprintf(seed, sizeof seed, "Seed %ld.", in->seed >= 0 ? in->seed : 1);
        footer(fp, seed);
    }
    return close_page(out, rc, err, errlen);
}

/* ---------------------------------------------------------------- design */

static void design_prediction(FILE *fp, const report_design_input *in, const char *what, const double *rel,
                              const double *corr, double ld)
{
    int nf = in->nfree;
    fputs("<tr>", fp);
    cell_text(fp, what);
    for (int j = 0; j < nf; j++) {
        fputs("<td>", fp);
        if (isfinite(rel[j])) fprintf(fp, "%.2f%%", 100 * rel[j]);
        else fputs("undetermined", fp);
        fputs("</td>", fp);
    }
    fputs("<td>", fp);
    num(fp, "%.4g", ld);
    fputs("</td><td class=\"l\">", fp);
    for (int x = 0; x < nf; x++)
        for (int y = x + 1; y < nf; y++) {
            html_textf(fp, "%s-%s ", flex_arm_param_name(in->arm, in->index[x]), flex_arm_param_name(in->arm, in->index[y]));
            num(fp, "%.3f", corr[x + nf * y]);
            fputs(" ", fp);
        }
    fputs("</td></tr>\n", fp);
}

/* The map's range: the grid the candidates span in theta2 and theta3, the default workspace when
 * they do not vary; the --against configurations inside it. */
static void design_range(const report_design_input *in, int nj, double r[4])
{
    r[0] = r[2] = INFINITY;
    r[1] = r[3] = -INFINITY;
    for (int pass = 0; pass < 2; pass++) {
        int n = pass ? in->nagainst : in->count;
        const double *deg = pass ? in->against_deg : in->deg;
        for (int k = 0; k < n; k++) {
            r[0] = fmin(r[0], deg[(size_t)k * (size_t)nj + 1]);
            r[1] = fmax(r[1], deg[(size_t)k * (size_t)nj + 1]);
            r[2] = fmin(r[2], deg[(size_t)k * (size_t)nj + 2]);
            r[3] = fmax(r[3], deg[(size_t)k * (size_t)nj + 2]);
        }
    }
    /* the whole workspace of joints 2 and 3 unless the configurations lie beyond it */
    r[0] = fmin(r[0], 0);
    r[1] = fmax(r[1], 180);
    r[2] = fmin(r[2], -180);
    r[3] = fmax(r[3], 180);
}

static int design_map(page *pg, const report_design_input *in)
{
    enum { N = 90 };
    const flex_arm *arm = in->arm;
    int nj = flex_arm_njoints(arm);
    if (nj < 3) {
        fputs("<p>(No workspace map: the arm has fewer than three joints.)</p>\n", pg->fp);
        return 0;
    }
    double r[4], x[N], y[N], deg[FLEX_MAX_JOINTS], *z = malloc((size_t)N * N * sizeof *z);
    double *cx = malloc((size_t)(in->count + in->nagainst + 1) * 4 * sizeof *cx);
    plot_text *texts = malloc((size_t)(in->count + 1) * sizeof *texts);
    char (*names)[16] = malloc((size_t)(in->count + 1) * sizeof *names);
    if (!z || !cx || !texts || !names) {
        free(z); free(cx); free(texts); free(names);
        snprintf(pg->err, pg->errlen, "out of memory");
        return -1;
    }
    design_range(in, nj, r);
    for (int i = 0; i < N; i++) {
        x[i] = r[0] + (r[1] - r[0]) * i / (N - 1);
        y[i] = r[2] + (r[3] - r[2]) * i / (N - 1);
    }
    memcpy(deg, in->base_deg, (size_t)nj * sizeof *deg);
    map_what w = { .mode = 1, .family = in->family, .locks = in->locks };
    int rc = -1;
    if (map_grid(arm, &w, deg, N, x, N, y, 1, z) != EXIT_OK) {
        snprintf(pg->err, pg->errlen, "the workspace map could not be computed (see the message above)");
        goto done;
    }
    double *c2 = cx, *c3 = cx + in->count, *a2 = cx + 2 * in->count, *a3 = a2 + in->nagainst;
    for (int k = 0; k < in->count; k++) {
        c2[k] = in->deg[(size_t)k * (size_t)nj + 1];
        c3[k] = in->deg[(size_t)k * (size_t)nj + 2];
        snprintf(names[k], sizeof names[k], "d%d", k + 1);
        texts[k] = (plot_text){ .x = c2[k] + 0.018 * (r[1] - r[0]), .y = c3[k], .text = names[k], .color = PLOT_R };
    }
    for (int k = 0; k < in->nagainst; k++) {
        a2[k] = in->against_deg[(size_t)k * (size_t)nj + 1];
        a3[k] = in->against_deg[(size_t)k * (size_t)nj + 2];
    }
    char title[512], against[300];
    map_title(&w, deg, nj, title, sizeof title);
    snprintf(against, sizeof against, "--against %s", in->against_path ? fig_basename(in->against_path) : "");
    plot_series marks[2] = {
        { .label = "chosen (d1, d2, ...)", .n = in->count, .x = c2, .y = c3, .color = PLOT_R, .style = PLOT_POINTS,
          .filled = 1 },
        { .label = against, .n = in->nagainst, .x = a2, .y = a3, .color = PLOT_GREY, .style = PLOT_POINTS,
          .mark = PLOT_MARK_SQUARE },
    };
    plot_map_spec m = { .title = title, .xlabel = "theta2 [deg]", .ylabel = "theta3 [deg]",
                        .zlabel = "frequency [normalized, x omega]", .nx = N, .ny = N, .x = x, .y = y, .z = z,
                        .nmarks = in->nagainst ? 2 : 1, .marks = marks, .ntexts = in->count, .texts = texts };
    plot_dest pd = { 0 };
    rc = plot_map_figure(&pd, &m, pg->err, pg->errlen)
         || put_figure(pg, &pd, "the chosen configurations on the workspace map",
                       "The chosen configurations (filled, named as in the table) and those of --against (squares) on "
                       "the map of `flexid map`: the lowest flexible frequency over theta2 and theta3, the other joints "
                       "at --at, the design's locks. Where a configuration varies other joints or has its own locks, "
                       "the map shows theta2 and theta3 only.");
done:
    free(z);
    free(cx);
    free(texts);
    free(names);
    return rc;
}

int report_design(const cli_out *out, const report_design_input *in, char *err, size_t errlen)
{
    const flex_arm *arm = in->arm;
    int nj = flex_arm_njoints(arm), nf = in->nfree;
    char title[256], fam[32];
    snprintf(title, sizeof title, "Test design: %d configuration%s", in->count, in->count > 1 ? "s" : "");
    snprintf(fam, sizeof fam, "%s", in->family == 't' ? "tangential" : in->family == 'r' ? "radial" : "both families");
    page pg;
    open_page(out, &pg, title, err, errlen);
    FILE *fp = pg.fp;
    fputs("<header>\n<h1>", fp);
    html_text(fp, title);
    fputs("</h1>\n<p class=\"sub\">flexid design: D-optimal choice among ", fp);
    html_textf(fp, "%d candidates (%s)", in->ncand, in->candidates);
    fputs("</p>\n</header>\n<section id=\"setting\">\n<h2>Setting</h2>\n<dl>\n<dt>Free</dt><dd>", fp);
    for (int j = 0; j < nf; j++) {
        double v = 0;
        flex_arm_param_value(arm, in->index[j], &v);
        html_textf(fp, "%s%s = %g", j ? ", " : "", flex_arm_param_name(arm, in->index[j]), v);
    }
    fputs(" (the values the information is computed at)</dd>\n<dt>Modes</dt><dd>", fp);
    char lk[96];
    fig_locks_words(in->locks, nj, lk, sizeof lk);
    html_textf(fp, "every flexible mode of %s, relative frequency noise %g; %s", fam, in->noise, lk);
    fputs("</dd>\n<dt>Criterion</dt><dd>the determinant of the Fisher information of the free parameters, from the "
          "sensitivities d ln f / d ln p: greedy choice, then exchanges until none improves</dd>\n</dl>\n</section>\n", fp);
    fputs("<section id=\"chosen\">\n<h2>Chosen configurations</h2>\n<table>\n<tr><th class=\"l\">config</th>", fp);
    for (int j = 0; j < nj; j++) fprintf(fp, "<th>theta%d [deg]</th>", j + 1);
    fputs("<th class=\"l\">locked</th><th class=\"l\">candidate</th></tr>\n", fp);
    for (int k = 0; k < in->count; k++) {
        char locks[3 * FLEX_MAX_JOINTS + 1];
        fio_format_locks(in->config_locks[k], nj, locks, sizeof locks);
        fprintf(fp, "<tr><td class=\"l\">d%d</td>", k + 1);
        for (int j = 0; j < nj; j++) fprintf(fp, "<td>%.4f</td>", in->deg[(size_t)k * (size_t)nj + (size_t)j]);
        cell_text(fp, locks[0] ? locks : "-");
        cell_text(fp, in->cand_id[k]);
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);
    int rc = design_map(&pg, in);
    if (!rc) {
        fputs("<h3>What they predict</h3>\n<table>\n<tr><th class=\"l\">design</th>", fp);
        for (int j = 0; j < nf; j++) {
            fputs("<th>rel. SE ", fp);
            html_text(fp, flex_arm_param_name(arm, in->index[j]));
            fputs("</th>", fp);
        }
        fputs("<th>log10 det(information)</th><th class=\"l\">correlations</th></tr>\n", fp);
        design_prediction(fp, in, "this design", in->rel_se, in->corr, in->log10_det);
        if (in->against_path) {
            char what[600];
            snprintf(what, sizeof what, "%s (%d configurations)", in->against_path, in->nagainst);
            design_prediction(fp, in, what, in->against_rel_se, in->against_corr, in->against_log10_det);
        }
        fputs("</table>\n</section>\n", fp);
        footer(fp, "No random numbers were drawn.");
    }
    return close_page(out, rc, err, errlen);
}
