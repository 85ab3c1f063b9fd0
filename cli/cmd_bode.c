/* cmd_bode.c: `flexid bode`: the frequency response from a joint torque to coordinates or body
 * motions (docs/cli.md; docs/model.md, "Frequency response"; the paper's figures 5-8), as a table, CSV or a
 * Bode plot with several outputs overlaid and optionally a measured sweep on top. */
#include "cli.h"
#include "commands.h"
#include "figures.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char bode_usage[] =
    "usage: flexid bode [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                   --at TH1,TH2,TH3 [--lock J[,J...]]\n"
    "                   --input tau1|tau2|tau3 --output NAME[,NAME...] [--zeta Z]\n"
    "                   [--from W0] [--to W1] [--points N] [--unit norm|Hz|rad/s]\n"
    "                   [--format table|csv] [--plot FILE.svg|FILE.png] [--measured SWEEP.csv]\n"
    "\n"
    "Receptance from a joint torque to outputs, by modal superposition with modal damping Z\n"
    "(default 0.01) on a logarithmic grid (default: a tenth of the lowest to twice the highest\n"
    "flexible frequency, 1000 points; --from/--to in --unit, within 1e-100 to 1e100 model\n"
    "units). Outputs: coordinates (th1 th2 th3 vy2 vz2 phx2 phy2 phz2 vy3 vz3 phx3 phy3 phz3\n"
    "for the reference arm, condensed ones included) and body motions BODY.t BODY.r BODY.x\n"
    "BODY.y BODY.z (displacement: tangential, radial, base axes) and BODY.at BODY.ar ...\n"
    "(accelerations), e.g. elbow.at, tip.at.\n"
    "CSV columns: freq,magnitude_db,phase_deg (and output, when several are given).\n"
    "--measured overlays a measured sweep on the plot (any sweep file `flexid peaks` reads; in\n"
    "--unit unless its header gives the unit).\n";

enum { OPT_INPUT = 2400, OPT_OUTPUT, OPT_ZETA, OPT_FROM, OPT_TO, OPT_POINTS, OPT_PLOT, OPT_MEASURED };
enum { MAX_OUTPUTS = 8 };

/* dB of a magnitude; an exact zero (an antiresonance on a grid point) prints as -6000 dB,
 * the floor of doubles (1e-300), rather than -inf. */
static double to_db(double m) { return 20 * log10(fmax(m, 1e-300)); }

typedef struct {
    const char *input, *outputs, *plot, *measured;
    double zeta, w0, w1;
    long points;
} bode_args;

static int bode_option(void *ctx, int id, const char *arg)
{
    bode_args *a = ctx;
    char err[FIO_ERRLEN];
    switch (id) {
    case OPT_INPUT: a->input = arg; return 0;
    case OPT_OUTPUT: a->outputs = arg; return 0;
    case OPT_ZETA:
        if (fio_parse_double(arg, &a->zeta) || a->zeta < 0 || a->zeta >= 1) return cli_error("--zeta %s: a damping ratio from 0 to 1", arg);
        return 0;
    case OPT_FROM:
        if (fio_parse_double(arg, &a->w0) || !(a->w0 > 0)) return cli_error("--from %s: a positive frequency", arg);
        return 0;
    case OPT_TO:
        if (fio_parse_double(arg, &a->w1) || !(a->w1 > 0)) return cli_error("--to %s: a positive frequency", arg);
        return 0;
    case OPT_POINTS: return cli_parse_long("--points", arg, 2, 1000000, &a->points);
    case OPT_PLOT:
        if (plot_check_path(arg, err, sizeof err)) return cli_error("--plot %s", err);
        a->plot = arg;
        return 0;
    case OPT_MEASURED: a->measured = arg; return 0;
    }
    return EXIT_USAGE;
}

/* What the picture needs of a run. */
typedef struct {
    const flex_arm *arm;
    const double *deg;
    unsigned locks;
    int joint;
    double zeta;
    int nout;
    const char *const *names;
    int n;
    const double *w, unit, *mag, *phase;   /* model units; mag and phase per output, n each */
    const ident_sweep *meas;
    const char *meas_path;
    const cli_model_opts *o;
} bode_plot;

/* The Bode plot: one magnitude panel per kind of output (a joint angle and a deflection never
 * share a dB axis), one phase panel, the measured sweep as outlines over a thin model line. */
/* Offset of block k of n values. */
static size_t row(int n, int k) { return (size_t)n * (size_t)k; }

static int draw_bode(const cli_out *out, const bode_plot *b, char *err, size_t errlen)
{
    int n = b->n, nout = b->nout, nm = b->meas ? b->meas->n : 0, rc = -1, nkinds = 0;
    fig_kind kind[MAX_OUTPUTS], kinds[MAX_OUTPUTS];
    char words[MAX_OUTPUTS][128], labels[MAX_OUTPUTS][160], titles[MAX_OUTPUTS][512], title[512], xl[96], locks[96], at[160], mlabel[300];
    double *buf = malloc((row(n, 2 * nout + 1) + row(nm, 3)) * sizeof *buf);
    plot_series *ms = malloc(row(nout, nout + 1) * sizeof *ms), ps[MAX_OUTPUTS + 1];
    if (!buf || !ms) { snprintf(err, errlen, "out of memory"); goto done; }
    double *fx = buf, *mdb = buf + n, *pu = mdb + row(n, nout), *mx = pu + row(n, nout), *mm = mx + nm, *mp = mm + nm;
    for (int i = 0; i < n; i++) fx[i] = b->w[i] * b->unit;
    for (int k = 0; k < nout; k++) {
        kind[k] = fig_output_kind(b->arm, b->names[k], words[k], sizeof words[k]);
        snprintf(labels[k], sizeof labels[k], "%s: %s", b->names[k], words[k]);
        int seen = 0;
        for (int q = 0; q < nkinds; q++) seen |= kinds[q] == kind[k];
        if (!seen) kinds[nkinds++] = kind[k];
        for (int i = 0; i < n; i++) {
            mdb[row(n, k) + (size_t)i] = to_db(b->mag[row(n, k) + (size_t)i]);
            pu[row(n, k) + (size_t)i] = b->phase[row(n, k) + (size_t)i];
        }
        fig_unwrap(n, &pu[row(n, k)]);
    }
    for (int i = 0; i < nm; i++) {
        /* a sweep whose header gives its unit is drawn in --unit like the model */
        mx[i] = b->meas->freq[i] / ident_unit_factor(b->meas->unit, flex_arm_omega(b->arm)) * b->unit;
        mm[i] = to_db(b->meas->mag[i]);
        mp[i] = b->meas->phase ? b->meas->phase[i] : NAN;
    }
    if (b->meas && b->meas->phase) {   /* on the first output's curve, which it is drawn against */
        fig_unwrap(nm, mp);
        fig_align_phase(nm, mx, mp, n, fx, pu);
    }
    snprintf(mlabel, sizeof mlabel, "measured (%s)", fig_basename(b->meas_path));
    double width = b->meas ? 1.0 : 1.4;   /* under measured points, a thin line */
    plot_panel panels[MAX_OUTPUTS + 1];
    for (int q = 0; q < nkinds; q++) {
        plot_series *s = ms + row(q, nout + 1);
        int ns = 0;
        char *t = titles[q];
        snprintf(t, sizeof titles[q], "%c%s, %s", fig_kind_words(kinds[q])[0] - 32, fig_kind_words(kinds[q]) + 1,
                 fig_kind_axis(kinds[q]));
        for (int k = 0; k < nout; k++) {   /* each output named in words in the legend */
            if (kind[k] != kinds[q]) continue;
            s[ns++] = (plot_series){ .label = labels[k], .n = n, .x = fx, .y = &mdb[row(n, k)], .color = k + 2,
                                     .width = width };
        }
        if (b->meas && kinds[q] == kind[0])   /* over the model's line */
            s[ns++] = (plot_series){ .label = mlabel, .n = nm, .x = mx, .y = mm, .color = PLOT_GREY, .style = PLOT_POINTS,
                                     .width = 0.8, .thin = 1 };
        panels[q] = (plot_panel){ .title = t, .xlabel = NULL, .ylabel = "|H| [dB]", .logx = 1, .nseries = ns,
                                  .series = s };
    }
    int np = 0;
    for (int k = 0; k < nout; k++)
        ps[np++] = (plot_series){ .label = b->names[k], .n = n, .x = fx, .y = &pu[row(n, k)], .color = k + 2,
                                  .width = width };
    if (b->meas && b->meas->phase)
        ps[np++] = (plot_series){ .label = mlabel, .n = nm, .x = mx, .y = mp, .color = PLOT_GREY, .style = PLOT_POINTS,
                                  .width = 0.8, .thin = 1 };
    snprintf(xl, sizeof xl, "frequency [%s]", cli_unit_label(b->o));
    for (int q = 0; q < nkinds; q++) panels[q].xlabel = xl;
    panels[nkinds] = (plot_panel){ .title = b->meas && b->meas->phase
                                                ? "Phase, unwrapped: the model from (-270, 90] deg, the measured on it"
                                                : "Phase, unwrapped along frequency; each curve starts in (-270, 90] deg",
                                   .xlabel = xl, .ylabel = "phase [deg]", .logx = 1, .nseries = np, .series = ps };
    fig_locks_words(b->locks, flex_arm_njoints(b->arm), locks, sizeof locks);
    fig_angles_words(b->deg, flex_arm_njoints(b->arm), at, sizeof at);
    snprintf(title, sizeof title, "Response to a torque on joint %d at %s, %s, modal damping %g", b->joint, at, locks,
             b->zeta);
    plot_dest d = { .out = out, .title = title };
    rc = plot_figure(&d, nkinds + 1, panels, err, errlen);
done:
    free(buf);
    free(ms);
    return rc;
}

int cmd_bode(int argc, char **argv)
{
    static const struct option options[] = {
        { "input", required_argument, NULL, OPT_INPUT }, { "output", required_argument, NULL, OPT_OUTPUT },
        { "zeta", required_argument, NULL, OPT_ZETA }, { "from", required_argument, NULL, OPT_FROM },
        { "to", required_argument, NULL, OPT_TO }, { "points", required_argument, NULL, OPT_POINTS },
        { "plot", required_argument, NULL, OPT_PLOT }, { "measured", required_argument, NULL, OPT_MEASURED },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "bode", bode_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT | CO_FORMAT,
                                     options, bode_option, 0, 0 };
    cli_model_opts o;
    bode_args ba = { .zeta = 0.01, .points = 1000 };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &ba, &first);
    if (pr >= 0) return pr;
    const char *input = ba.input, *outputs = ba.outputs, *plot = ba.plot, *measured = ba.measured;
    double zeta = ba.zeta, w0 = ba.w0, w1 = ba.w1;
    long points = ba.points;
    char err[FIO_ERRLEN];
    if (!o.at) return cli_error("bode: --at TH1,TH2,TH3 is required");
    if (!input || !outputs) return cli_error("bode: --input tauJ and --output NAME are required");
    if (w0 > 0 && w1 > 0 && !(w0 < w1)) return cli_error("bode: --from must be below --to");
    if (measured && !plot) return cli_error("bode: --measured draws a sweep on the plot: give --plot FILE too");

    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_USAGE, nj = flex_arm_njoints(arm), nout = 0;
    double deg[FLEX_MAX_JOINTS], th[FLEX_MAX_JOINTS], *w = NULL, *mag = NULL, *ph = NULL;
    const char *names[MAX_OUTPUTS];
    char outbuf[512];
    unsigned locks = 0;
    flex_ws *ws = flex_ws_new(arm);
    ident_sweep *meas = NULL;
    int jin = 0;
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, &o);
    cli_outs_input(outs, "--measured", measured);
    cli_out *picture = cli_outs_add(outs, "--plot", plot, CLI_OUT_NAMED);
    if (cli_outs_open(outs)) goto done;
    if (!ws) { cli_error("out of memory"); goto done; }
    if (cli_parse_angles(o.at, nj, deg, err, sizeof err)) { cli_error("--at %s", err); goto done; }
    if (o.lock && fio_parse_locks(o.lock, nj, &locks, err, sizeof err)) { cli_error("--lock %s", err); goto done; }
    if (cli_parse_input(input, nj, &jin, err, sizeof err)) { cli_error("--input %s", err); goto done; }
    snprintf(outbuf, sizeof outbuf, "%s", outputs);
    for (char *t = strtok(outbuf, ","); t; t = strtok(NULL, ",")) {
        if (nout == MAX_OUTPUTS) { cli_error("--output: at most %d outputs", MAX_OUTPUTS); goto done; }
        names[nout++] = t;
    }
    if (nout == 0) { cli_error("--output: no name given"); goto done; }
    double unit = cli_unit_factor(&o, arm);
    if (measured && fio_read_sweep(measured, o.unit, &meas, err)) { cli_error("--measured %s", err); goto done; }
    for (int j = 0; j < nj; j++) th[j] = cli_rad(deg[j]);
    if (flex_ws_set_locks(ws, locks) != FLEX_OK) { cli_error("%s", flex_ws_errmsg(ws)); goto done; }
    if (flex_eval(ws, th, FLEX_WANT_SHAPES) != FLEX_OK) { rc = cli_fail(EXIT_COMPUTE, "%s", flex_ws_errmsg(ws)); goto done; }
    if (cli_response_band("bode", &o, ws, w0, w1, &w0, &w1)) goto done;
    int n = (int)points;
    w = malloc((size_t)n * sizeof *w);
    mag = malloc((size_t)n * (size_t)nout * sizeof *mag);
    ph = malloc((size_t)n * (size_t)nout * sizeof *ph);
    if (!w || !mag || !ph) { cli_error("out of memory"); goto done; }
    ident_log_grid(w0, w1, n, w);
    for (int k = 0; k < nout; k++)
        if (ident_response(ws, jin, names[k], zeta, n, w, &mag[(size_t)n * (size_t)k], &ph[(size_t)n * (size_t)k], err)) {
            cli_error("--output %s", err);
            goto done;
        }
    if (plot) {
        bode_plot pb = { arm, deg, locks, jin, zeta, nout, names, n, w, unit, mag, ph, meas, measured, &o };
        if (draw_bode(picture, &pb, err, sizeof err)) { cli_error("--plot %s", err); goto done; }
    }
    if (o.csv) printf("freq,magnitude_db,phase_deg%s\n", nout > 1 ? ",output" : "");
    else printf("%14s %14s %12s%s\n", ident_unit_name(o.unit), "magnitude_db", "phase_deg", nout > 1 ? "  output" : "");
    fio_text t = { 0 };   /* the rows through the program's one number formatter */
    for (int k = 0; k < nout; k++)
        for (int i = 0; i < n; i++) {
            double m = to_db(mag[(size_t)n * (size_t)k + (size_t)i]), p = ph[(size_t)n * (size_t)k + (size_t)i];
            if (o.csv) {
                fio_text_g(&t, w[i] * unit, 10);
                fio_text_char(&t, ',');
                fio_text_g(&t, m, 8);
                fio_text_char(&t, ',');
                fio_text_g(&t, p, 6);
            } else {
                char g[64];
                fio_format_g(g, sizeof g, w[i] * unit, 6);
                fio_text_pad(&t, g, 14);
                fio_text_char(&t, ' ');
                fio_text_f(&t, m, 14, 4);
                fio_text_char(&t, ' ');
                fio_text_f(&t, p, 12, 3);
            }
            if (nout > 1) {
                fio_text_puts(&t, o.csv ? "," : "  ");
                fio_text_puts(&t, names[k]);
            }
            fio_text_char(&t, '\n');
        }
    int bad = fio_text_write(&t, stdout);
    fio_text_free(&t);
    rc = bad ? cli_error("writing the output failed") : cli_outs_commit(outs);
done:
    cli_outs_free(outs);
    free(w);
    free(mag);
    free(ph);
    ident_sweep_free(meas);
    flex_ws_free(ws);
    flex_arm_free(arm);
    return rc;
}
