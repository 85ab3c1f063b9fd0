/* figures.c: the pictures of results (figures.h): layouts and words on top of plot.c, so that
 * `flexid fit --plot`, `bode`, `sweep`, `map` and the HTML reports say things the same way. */
#include "figures.h"
#include "fit_report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- words */

void fig_locks_words(unsigned locks, int njoints, char *buf, size_t len)
{
    int j[FLEX_MAX_JOINTS], n = 0;
    for (int k = 0; k < njoints && k < FLEX_MAX_JOINTS; k++)
        if (locks & (1u << k)) j[n++] = k + 1;
    if (n == 0) { snprintf(buf, len, "no joint locked"); return; }
    size_t at = (size_t)snprintf(buf, len, "joint%s", n > 1 ? "s" : "");
    for (int i = 0; i < n && at < len; i++)
        at += (size_t)snprintf(buf + at, len - at, "%s%d", i == 0 ? " " : i == n - 1 ? " and " : ", ", j[i]);
    if (at < len) snprintf(buf + at, len - at, " locked");
}

void fig_angles_words(const double *deg, int njoints, char *buf, size_t len)
{
    size_t at = (size_t)snprintf(buf, len, "(");
    for (int j = 0; j < njoints && at < len; j++) at += (size_t)snprintf(buf + at, len - at, "%s%g", j ? ", " : "", deg[j]);
    if (at < len) snprintf(buf + at, len - at, ") deg");
}

const char *fig_basename(const char *path)
{
    const char *slash = path ? strrchr(path, '/') : NULL;
    return slash ? slash + 1 : path ? path : "";
}

fig_kind fig_output_kind(const flex_arm *arm, const char *name, char *words, size_t len)
{
    const char *dot = strchr(name, '.');
    if (dot) {   /* BODY.t, BODY.x ... displacements; BODY.at, BODY.ax ... accelerations */
        int accel = dot[1] == 'a' && dot[2];
        const char *s = dot + 1 + accel;
        int body = (int)(dot - name);
        if (*s == 't' || *s == 'r')
            snprintf(words, len, "%s %s of the %.*s", *s == 't' ? "tangential" : "radial",
                     accel ? "acceleration" : "displacement", body, name);
        else snprintf(words, len, "%s of the %.*s along base %c", accel ? "acceleration" : "displacement", body, name, *s);
        return accel ? FIG_ACCELERATION : FIG_DISPLACEMENT;
    }
    int c = flex_arm_coord_index(arm, name), joint = 0;
    if (c >= 0 && flex_arm_coord_joint(arm, c, &joint) == FLEX_OK && joint > 0) {
        size_t n = strlen(name);
        int rotor = n > 6 && strcmp(name + n - 6, "_rotor") == 0;
        snprintf(words, len, "%s of joint %d", rotor ? "rotor angle" : "angle", joint);
        return FIG_JOINT_ANGLE;
    }
    /* the deflections of a link NAME: vyNAME vzNAME (along its axes) phxNAME ... (end rotations) */
    if (name[0] == 'p' && name[1] == 'h' && name[2]) {
        snprintf(words, len, "end rotation of link %s about its %c axis", name + 3, name[2]);
        return FIG_LINK_ROTATION;
    }
    if (name[0] == 'v' && name[1]) snprintf(words, len, "deflection of link %s along its %c axis", name + 2, name[1]);
    else snprintf(words, len, "coordinate %s", name);
    return FIG_LINK_DEFLECTION;
}

const char *fig_kind_words(fig_kind k)
{
    switch (k) {
    case FIG_JOINT_ANGLE: return "joint angles";
    case FIG_LINK_DEFLECTION: return "link deflections";
    case FIG_LINK_ROTATION: return "link end rotations";
    case FIG_DISPLACEMENT: return "body displacements";
    case FIG_ACCELERATION: break;
    }
    return "body accelerations";
}

const char *fig_kind_axis(fig_kind k)
{
    switch (k) {
    case FIG_JOINT_ANGLE:
    case FIG_LINK_ROTATION: return "dB re 1 rad per unit torque";
    case FIG_LINK_DEFLECTION:
    case FIG_DISPLACEMENT: return "dB re 1 length unit per unit torque";
    case FIG_ACCELERATION: break;
    }
    return "dB re 1 length unit x omega^2 per unit torque";
}

/* ---------------------------------------------------------------- phase */

void fig_unwrap(int n, double *p)
{
    for (int i = 1; i < n; i++) p[i] -= 360 * round((p[i] - p[i - 1]) / 360);
    if (n < 1) return;
    /* the start in (-270, 90]: a phase near +-180 (a negative static gain, the rigid modes'
     * double integrator, whichever side of the cut rounding put it) reads -180, a lag */
    double turns = ceil((p[0] - 90) / 360);
    for (int i = 0; i < n; i++) p[i] -= 360 * turns;
}

/* Linear interpolation of y(x) at v (x ascending); NAN outside. */
static double interpolate(int n, const double *x, const double *y, double v)
{
    if (n < 1 || v < x[0] || v > x[n - 1]) return NAN;
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (x[mid] <= v) lo = mid;
        else hi = mid;
    }
    return x[hi] > x[lo] ? y[lo] + (y[hi] - y[lo]) * (v - x[lo]) / (x[hi] - x[lo]) : y[lo];
}

void fig_align_phase(int n, const double *f, double *p, int nref, const double *fref, const double *pref)
{
    /* the mean offset over the first few overlapping points, so that noise cannot flip a turn */
    double sum = 0;
    int used = 0;
    for (int i = 0; i < n && used < 10; i++) {
        double r = interpolate(nref, fref, pref, f[i]);
        if (isfinite(r) && isfinite(p[i])) { sum += r - p[i]; used++; }
    }
    if (!used) return;
    double turns = round(sum / used / 360);
    for (int i = 0; i < n; i++) p[i] += 360 * turns;
}

/* ---------------------------------------------------------------- a fit */

/* A point beyond any range: a clamped series draws it on the edge. */
static const double EDGE_HIGH = 1e300, EDGE_LOW = -1e300;

int fig_fit(plot_dest *dest, const ident_fit *f, const ident_data *d, const cli_model_opts *m, char *err, size_t errlen)
{
    int n = ident_data_npeaks(d), nc = ident_data_nconfigs(d), rc = -1;
    double omega = flex_arm_omega(ident_fit_arm(f));
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    int searched = s.starts > 0;   /* --evaluate: one set of values, no before */
    const ident_residual *before = ident_fit_residuals(f, 0), *after = ident_fit_residuals(f, 1);
    const ident_residual *held = ident_fit_cv_residuals(f);
    enum { NBUF = 16 };
    double *buf = malloc(NBUF * (size_t)(n > 0 ? n : 1) * sizeof *buf);
    plot_tick *ticks = malloc((size_t)(n + nc + 1) * sizeof *ticks);
    plot_band *bands = malloc((size_t)(2 * nc + 1) * sizeof *bands);
    char (*labels)[8] = malloc((size_t)(n > 0 ? n : 1) * sizeof *labels);
    if (!buf || !ticks || !bands || !labels) { snprintf(err, errlen, "out of memory"); goto done; }
    double *mx = buf, *pb = buf + n, *pa = buf + 2 * n, *ub = buf + 3 * n, *ua = buf + 4 * n, *po = buf + 5 * n;
    double *cx = buf + 6 * n, *rb = buf + 7 * n, *ra = buf + 8 * n, *rbu = buf + 9 * n, *rau = buf + 10 * n;
    double *ro = buf + 11 * n, *rh = buf + 12 * n, *rhu = buf + 13 * n;
    double lo = INFINITY, hi = -INFINITY, slot = 0;
    int nticks = 0, nbands = 0, label_modes = n <= 80, every = nc > 60 ? (nc + 59) / 60 : 1;
    for (int c = 0; c < nc; c++, slot += 0.8) {   /* configurations side by side, a gap between */
        ident_config cf;
        ident_data_config(d, c, &cf);
        double first = slot;
        for (int q = 0; q < cf.npeaks; q++, slot += 1) {
            int k = cf.peak[q];
            const ident_peak *p = ident_data_peak(d, k);
            int ignored = p->family == 'x';
            mx[k] = fit_shown(p->freq, p->unit, m, omega);
            pb[k] = !ignored && before[k].mode ? fit_shown(before[k].predicted, p->unit, m, omega) : NAN;
            pa[k] = !ignored && after[k].mode ? fit_shown(after[k].predicted, p->unit, m, omega) : NAN;
            ub[k] = !ignored && !before[k].mode ? EDGE_LOW : NAN;
            ua[k] = !ignored && !after[k].mode ? EDGE_LOW : NAN;
            po[k] = after[k].flags & IDENT_PEAK_OUTLIER ? pa[k] : NAN;
            cx[k] = slot;
            rb[k] = !ignored && before[k].mode ? 100 * before[k].rel : NAN;
            ra[k] = !ignored && after[k].mode ? 100 * after[k].rel : NAN;
            rbu[k] = !ignored && !before[k].mode ? EDGE_HIGH : NAN;
            rau[k] = !ignored && !after[k].mode ? EDGE_HIGH : NAN;
            ro[k] = after[k].flags & IDENT_PEAK_OUTLIER ? ra[k] : NAN;
            rh[k] = held && !ignored && held[k].mode ? 100 * held[k].rel : NAN;
            rhu[k] = held && !ignored && !held[k].mode ? EDGE_HIGH : NAN;
            lo = fmin(lo, mx[k]);
            hi = fmax(hi, mx[k]);
            if (ignored) snprintf(labels[k], sizeof labels[k], "x");
            else fit_mode_label(&after[k], labels[k]);
            if (label_modes) ticks[nticks++] = (plot_tick){ .x = slot, .text = labels[k], .row = 0 };
        }
        double last = slot - 1;
        if (cf.npeaks && c % every == 0) ticks[nticks++] = (plot_tick){ .x = 0.5 * (first + last), .text = cf.id, .row = 1 };
        if (ident_fit_config_flagged(f, c))
            bands[nbands++] = (plot_band){ .x0 = first - 0.5, .x1 = last + 0.5, .color = PLOT_BAND_RED,
                                           .legend = "configuration stands out" };
        else if (c % 2) bands[nbands++] = (plot_band){ .x0 = first - 0.5, .x1 = last + 0.5, .color = PLOT_BAND_GREY };
    }
    if (!(lo <= hi)) { lo = 0; hi = 1; }
    double dx[2] = { lo, hi }, zx[2] = { -0.6, slot - 0.2 }, zy[2] = { 0, 0 };
    char xl[96], yl[96], t1[512], t2[256], freelist[256] = "";
    const char *u = cli_unit_label(m);
    for (int j = 0, at = 0; j < ident_fit_nfree(f) && at < (int)sizeof freelist; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        at += snprintf(freelist + at, sizeof freelist - (size_t)at, "%s%s", j ? ", " : "", p.name);
    }
    snprintf(xl, sizeof xl, "measured frequency [%s]", u);
    snprintf(yl, sizeof yl, "predicted frequency [%s]", u);
    snprintf(t1, sizeof t1, "Predicted against measured: %s of %s to %s (%d configurations)",
             searched ? "fit" : "evaluation", freelist, fig_basename(ident_data_source(d)), nc);
    snprintf(t2, sizeof t2, "Relative residuals by configuration and mode (range: the %s residuals)",
             searched ? "fitted" : "evaluated");
    const char *la = searched ? "after the fit" : "at the given values";
    plot_series s1[6], s2[10];
    int n1 = 0, n2 = 0;
    /* unpaired peaks have no predicted value: on the edge, as crosses */
    s1[n1++] = (plot_series){ .label = "measured = predicted", .n = 2, .x = dx, .y = dx, .color = PLOT_GREY,
                              .style = PLOT_DASHED };
    if (searched) {
        s1[n1++] = (plot_series){ .label = "before the fit", .n = n, .x = mx, .y = pb, .color = PLOT_R,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_SQUARE };
        s1[n1++] = (plot_series){ .label = "before: unpaired (bottom edge)", .n = n, .x = mx, .y = ub, .color = PLOT_R,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_CROSS, .clamp = 2 };
    }
    s1[n1++] = (plot_series){ .label = la, .n = n, .x = mx, .y = pa, .color = PLOT_T, .style = PLOT_POINTS };
    s1[n1++] = (plot_series){ .label = searched ? "after: unpaired (bottom edge)" : "unpaired (bottom edge)", .n = n,
                              .x = mx, .y = ua, .color = PLOT_T, .style = PLOT_POINTS, .mark = PLOT_MARK_CROSS,
                              .width = 2, .clamp = 2 };
    s1[n1++] = (plot_series){ .label = "outlier (beyond the test)", .n = n, .x = mx, .y = po, .color = PLOT_T,
                              .style = PLOT_POINTS, .filled = 1 };
    s2[n2++] = (plot_series){ .n = 2, .x = zx, .y = zy, .color = PLOT_GREY, .style = PLOT_DASHED };
    if (searched) {
        s2[n2++] = (plot_series){ .label = "before the fit", .n = n, .x = cx, .y = rb, .color = PLOT_R,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_SQUARE, .clamp = 1 };
        s2[n2++] = (plot_series){ .label = "before: unpaired (top edge)", .n = n, .x = cx, .y = rbu, .color = PLOT_R,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_CROSS, .clamp = 2 };
    }
    if (held) {
        s2[n2++] = (plot_series){ .label = "left out (cross-validation)", .n = n, .x = cx, .y = rh, .color = 3,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_DIAMOND, .clamp = 1 };
        s2[n2++] = (plot_series){ .label = "left out: unpaired (top edge)", .n = n, .x = cx, .y = rhu, .color = 3,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_CROSS, .clamp = 2 };
    }
    s2[n2++] = (plot_series){ .label = la, .n = n, .x = cx, .y = ra, .color = PLOT_T, .style = PLOT_POINTS };
    s2[n2++] = (plot_series){ .label = searched ? "after: unpaired (top edge)" : "unpaired (top edge)", .n = n, .x = cx,
                              .y = rau, .color = PLOT_T, .style = PLOT_POINTS, .mark = PLOT_MARK_CROSS, .width = 2,
                              .clamp = 2 };
    s2[n2++] = (plot_series){ .label = "outlier (beyond the test)", .n = n, .x = cx, .y = ro, .color = PLOT_T,
                              .style = PLOT_POINTS, .filled = 1 };
    double amin = INFINITY, amax = -INFINITY;   /* points off the fitted range: say what the triangles mean */
    int off = 0;
    for (int k = 0; k < n; k++)
        if (isfinite(ra[k])) { amin = fmin(amin, ra[k]); amax = fmax(amax, ra[k]); }
    for (int k = 0; k < n; k++) off |= (searched && isfinite(rb[k]) && (rb[k] < amin || rb[k] > amax))
                                       || (held && isfinite(rh[k]) && (rh[k] < amin || rh[k] > amax));
    if (off)
        s2[n2++] = (plot_series){ .label = "beyond the range (on the edge)", .n = 0, .color = PLOT_GREY,
                                  .style = PLOT_POINTS, .mark = PLOT_MARK_TRIANGLE };
    plot_panel panels[2] = {
        { .title = t1, .xlabel = xl, .ylabel = yl, .nseries = n1, .series = s1 },
        { .title = t2, .xlabel = "peaks: the mode each was paired with, by configuration", .ylabel = "residual [%]",
          .nseries = n2, .series = s2, .nbands = nbands, .bands = bands, .nticks = nticks, .ticks = ticks,
          .xmin = -0.6, .xmax = slot - 0.2 },
    };
    if (dest->height <= 0) dest->height = 950;
    rc = plot_figure(dest, 2, panels, err, errlen);
done:
    free(buf);
    free(ticks);
    free(bands);
    free(labels);
    return rc;
}

static int free_names(const ident_fit *f, const char **names)
{
    int nf = ident_fit_nfree(f);
    for (int j = 0; j < nf; j++) {
        ident_param p;
        names[j] = ident_fit_param(f, j, &p) == IDENT_OK ? p.name : "?";
    }
    return nf;
}

int fig_correlations(plot_dest *dest, const ident_fit *f, char *err, size_t errlen)
{
    const char *names[IDENT_MAX_FREE];
    int nf = free_names(f, names);
    const double *corr = ident_fit_correlations(f);
    if (!corr || nf < 1) { snprintf(err, errlen, "no correlations: the fit has not run"); return -1; }
    return plot_matrix(dest, "Correlations of the fitted parameters (blank: not determined)", nf, names, corr, -1, 1,
                       "%.2f", err, errlen);
}

int fig_singular_values(plot_dest *dest, const ident_fit *f, char *err, size_t errlen)
{
    const char *names[IDENT_MAX_FREE];
    int nf = free_names(f, names);
    const double *sv = ident_fit_singular_values(f);
    if (!sv || nf < 1) { snprintf(err, errlen, "no singular values: the fit has not run"); return -1; }
    double x[IDENT_MAX_FREE], y[IDENT_MAX_FREE], yz[IDENT_MAX_FREE], tx[2] = { 0.4, nf + 0.6 }, ty[2];
    char num[IDENT_MAX_FREE][24], tick[IDENT_MAX_FREE][8], title[160];
    plot_tick ticks[IDENT_MAX_FREE];
    plot_text texts[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        x[j] = j + 1;
        y[j] = sv[j] > 0 ? sv[j] : NAN;
        yz[j] = sv[j] > 0 ? NAN : 1e-300;   /* exactly zero: on the bottom edge */
        snprintf(num[j], sizeof num[j], "%.3g", sv[j]);
        snprintf(tick[j], sizeof tick[j], "s%d", j + 1);
        ticks[j] = (plot_tick){ .x = j + 1, .text = tick[j] };
        texts[j] = (plot_text){ .x = j + 1.12, .y = sv[j] > 0 ? sv[j] : NAN, .text = num[j], .color = PLOT_T };
    }
    ty[0] = ty[1] = sv[0] > 0 ? 1e-6 * sv[0] : 1e-6;
    if (sv[nf - 1] > 0) snprintf(title, sizeof title, "Singular values of d(residual)/d(ln p): condition number %.3g",
                                 sv[0] / sv[nf - 1]);
    else snprintf(title, sizeof title, "Singular values of d(residual)/d(ln p): some are zero (not determined)");
    /* the range of the values; the threshold in it only when a value comes near it */
    double lo = INFINITY, hi = 0;
    for (int j = 0; j < nf; j++)
        if (sv[j] > 0) { lo = fmin(lo, sv[j]); hi = fmax(hi, sv[j]); }
    if (!(hi > 0)) { lo = 1e-7; hi = 1; }
    double ymin = fmin(lo / 4, ty[0] < lo / 4 && ty[0] > lo / 100 ? ty[0] / 2 : lo / 4), ymax = hi * 2.5;
    int shown = ty[0] >= ymin;
    plot_series s[3] = {
        { .label = shown ? "1e-6 of the largest: below it, not determined"
                         : "threshold 1e-6 of the largest: far below",
          .n = shown ? 2 : 0, .x = tx, .y = ty, .color = PLOT_GREY, .style = PLOT_DASHED },
        { .label = "singular value", .n = nf, .x = x, .y = y, .color = PLOT_T, .style = PLOT_POINTS, .filled = 1 },
        { .label = "zero (bottom edge)", .n = nf, .x = x, .y = yz, .color = PLOT_R, .style = PLOT_POINTS,
          .mark = PLOT_MARK_CROSS, .clamp = 2 },
    };
    plot_panel p = { .title = title, .xlabel = "direction (largest first)", .ylabel = "singular value", .logy = 1,
                     .nseries = 3, .series = s, .nticks = nf, .ticks = ticks, .ntexts = nf, .texts = texts,
                     .xmin = 0.4, .xmax = nf + 0.6, .ymin = ymin, .ymax = ymax };
    if (dest->width <= 0) dest->width = 900;
    if (dest->height <= 0) dest->height = 440;
    return plot_figure(dest, 1, &p, err, errlen);
}

/* ---------------------------------------------------------------- one test of a campaign */

static double to_db(double m) { return 20 * log10(fmax(m, 1e-300)); }

int fig_test_panel(plot_dest *dest, const fig_test *t, char *err, size_t errlen)
{
    int n = t->n, nm = t->nmodel, rc = -1;
    if (n < 1 && nm < 1) { snprintf(err, errlen, "test panel: no sweep and no model response"); return -1; }
    int phase = t->phase != NULL;
    size_t cells = (size_t)(n + nm + 1) * 2;
    double *buf = malloc(cells * sizeof *buf);
    plot_vline *vl = malloc((size_t)(t->npaired + t->nmissed + 1) * sizeof *vl);
    plot_band *bands = malloc((size_t)(t->nexcluded + 1) * sizeof *bands);
    if (!buf || !vl || !bands) { snprintf(err, errlen, "out of memory"); goto done; }
    double *mdb = buf, *mp = buf + n, *modb = buf + 2 * n, *mop = buf + 2 * n + nm;
    for (int i = 0; i < n; i++) {
        mdb[i] = to_db(t->mag[i]);
        if (phase) mp[i] = t->phase[i];
    }
    for (int i = 0; i < nm; i++) {
        modb[i] = to_db(t->model_mag[i]);
        if (t->model_phase) mop[i] = t->model_phase[i];
    }
    if (t->model_phase) fig_unwrap(nm, mop);
    if (phase) {
        fig_unwrap(n, mp);
        if (t->model_phase) fig_align_phase(n, t->freq, mp, nm, t->model_freq, mop);
    }
    int nv = 0;
    for (int k = 0; k < t->npaired; k++)
        vl[nv++] = (plot_vline){ .x = t->paired_freq[k], .label = t->paired_label ? t->paired_label[k] : NULL, .color = 2,
                                 .style = PLOT_DASHED, .legend = "peak paired with a mode" };
    for (int k = 0; k < t->nmissed; k++)
        vl[nv++] = (plot_vline){ .x = t->missed_freq[k], .label = t->missed_label ? t->missed_label[k] : NULL,
                                 .color = PLOT_R, .style = PLOT_DOTTED, .legend = "mode predicted visible, no peak" };
    for (int k = 0; k < t->nexcluded; k++)
        bands[k] = (plot_band){ .x0 = t->excluded_lo[k], .x1 = t->excluded_hi[k], .color = PLOT_BAND_GREY,
                                .legend = "excluded from the fit" };
    double x0 = t->band_lo, x1 = t->band_hi;
    if (!(x0 < x1) && n > 1) { x0 = t->freq[0]; x1 = t->freq[n - 1]; }
    char xl[96];
    snprintf(xl, sizeof xl, "frequency [%s]", t->unit_label ? t->unit_label : "?");
    /* the model's thin line first, the measured points over it as outlines: both stay visible */
    plot_series ms[2] = {
        { .label = "calibrated model", .n = nm, .x = t->model_freq, .y = modb, .color = PLOT_T, .style = PLOT_LINE },
        { .label = "measured", .n = n, .x = t->freq, .y = mdb, .color = PLOT_GREY, .style = PLOT_POINTS, .width = 0.8,
          .thin = 1 },
    };
    plot_series ps[2] = {
        { .label = "calibrated model", .n = t->model_phase ? nm : 0, .x = t->model_freq, .y = mop, .color = PLOT_T,
          .style = PLOT_LINE },
        { .label = "measured", .n = n, .x = t->freq, .y = mp, .color = PLOT_GREY, .style = PLOT_POINTS, .width = 0.8,
          .thin = 1 },
    };
    plot_panel panels[2] = {
        { .title = t->title, .xlabel = xl, .ylabel = t->mag_axis ? t->mag_axis : "|H| [dB re 1]", .logx = 1,
          .nseries = 2, .series = ms, .xmin = x0, .xmax = x1, .nbands = t->nexcluded, .bands = bands, .nvlines = nv,
          .vlines = vl },
        { .title = "Phase (unwrapped along frequency)", .xlabel = xl, .ylabel = "phase [deg]", .logx = 1, .nseries = 2,
          .series = ps, .xmin = x0, .xmax = x1, .nbands = t->nexcluded, .bands = bands, .nvlines = nv, .vlines = vl },
    };
    rc = plot_figure(dest, phase ? 2 : 1, panels, err, errlen);
done:
    free(buf);
    free(vl);
    free(bands);
    return rc;
}
