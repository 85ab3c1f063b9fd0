/* campaign.c: from a campaign manifest to measured peaks (campaign.h). */
#include "campaign.h"
#include "fit_report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_FOUND = 256, MODEL_POINTS = 600 };

/* Inside one of the test's excluded ranges. */
static int excluded(const fio_test *t, double f)
{
    for (int i = 0; i < t->nexclude; i++)
        if (f >= t->exclude[i][0] && f <= t->exclude[i][1]) return 1;
    return 0;
}

/* The output name against the arm at the test's pose: a typo fails here, with the manifest's
 * line, rather than in the middle of a fit. */
static int check_output(const campaign *c, const fio_test *t, const flex_arm *arm, flex_ws *ws)
{
    double th[FLEX_MAX_JOINTS], row[FLEX_MAX_COORDS];
    char msg[IDENT_ERRLEN];
    int accel;
    for (int j = 0; j < flex_arm_njoints(arm); j++) th[j] = cli_rad(t->deg[j]);
    if (flex_ws_set_locks(ws, t->locks) != FLEX_OK || flex_eval(ws, th, FLEX_WANT_SHAPES) != FLEX_OK)
        return cli_fail(EXIT_COMPUTE, "%s:%d: test %s: %s", c->manifest, t->line, t->id, flex_ws_errmsg(ws));
    if (ident_output_row(ws, t->output, row, &accel, msg) != IDENT_OK)
        return cli_error("%s:%d: test %s: %s", c->manifest, t->line, t->id, msg);
    return EXIT_OK;
}

int campaign_load(campaign *c, const char *manifest, const flex_arm *arm, const ident_peak_opts *peak_opts,
                  cli_outs *outs)
{
    memset(c, 0, sizeof *c);
    snprintf(c->manifest, sizeof c->manifest, "%s", strcmp(manifest, "-") ? manifest : "<stdin>");
    char err[FIO_ERRLEN];
    int nj = flex_arm_njoints(arm), rc = EXIT_USAGE;
    flex_ws *ws = NULL;
    if (fio_read_campaign(manifest, nj, &c->tests, &c->ntests, err)) return cli_error("%s", err);
    c->sweeps = calloc((size_t)c->ntests, sizeof *c->sweeps);
    c->data = ident_data_new(nj);
    ws = flex_ws_new(arm);
    if (!c->sweeps || !c->data || !ws || ident_data_set_source(c->data, c->manifest, "")) { rc = cli_error("out of memory"); goto done; }
    static ident_found_peak found[MAX_FOUND];
    int cap = 0;
    for (int i = 0; i < c->ntests; i++) {
        const fio_test *t = &c->tests[i];
        if ((rc = check_output(c, t, arm, ws))) goto done;
        rc = EXIT_USAGE;
        char what[IDENT_IDLEN + 32];
        snprintf(what, sizeof what, "the sweep of test %s", t->id);
        if (outs && cli_outs_input(outs, what, t->sweep)) goto done;
        /* the header's unit, else the manifest's; neither is refused, never guessed */
        fio_sweep_opts so = fio_sweep_opts_default();
        so.has_unit = t->has_unit;
        so.unit = t->unit;
        if (fio_read_sweep_opts(t->sweep, &so, &c->sweeps[i], err)) {
            cli_error("%s:%d: test %s: %s", c->manifest, t->line, t->id, err);
            goto done;
        }
        const ident_sweep *s = c->sweeps[i];
        int n = 0, ci;
        /* the estimator leaves the excluded ranges out itself (no peak reaches across one) */
        ident_band ex[IDENT_MAX_EXCLUDE];
        for (int k = 0; k < t->nexclude; k++) ex[k] = (ident_band){ t->exclude[k][0], t->exclude[k][1] };
        ident_peak_opts po = *peak_opts;
        po.exclude = ex;
        po.nexclude = t->nexclude;
        if (ident_estimate_peaks(s, &po, found, MAX_FOUND, &n)) {
            rc = cli_fail(EXIT_COMPUTE, "%s:%d: test %s: peak finding failed", c->manifest, t->line, t->id);
            goto done;
        }
        ident_test it = { .input = t->input, .unit = s->unit, .band = { s->freq[0], s->freq[s->n - 1] },
                          .nexclude = t->nexclude };
        snprintf(it.output, sizeof it.output, "%s", t->output);
        memcpy(it.exclude, t->exclude, sizeof it.exclude);
        if (ident_data_add_config(c->data, t->id, t->deg, t->locks, t->line, &ci) || ident_data_set_test(c->data, ci, &it)) {
            cli_error("%s:%d: %s", c->manifest, t->line, ident_data_errmsg(c->data));
            goto done;
        }
        for (int k = 0; k < n; k++) {
            if (excluded(t, found[k].freq)) continue;   /* a test stand's resonance, a known artefact */
            /* sigma as the estimator gives it, at least 1e-10 of the frequency as the data require */
            double sigma = isfinite(found[k].sigma) ? fmax(found[k].sigma, 1e-10 * found[k].freq) : 0;
            ident_peak p = { .freq = found[k].freq, .unit = s->unit, .sigma = sigma, .family = t->family, .line = t->line };
            int np = ident_data_npeaks(c->data);
            if (np == cap) {
                int nc = cap ? 2 * cap : 64;
                campaign_peak *g = realloc(c->peaks, (size_t)nc * sizeof *g);
                if (!g) { rc = cli_error("out of memory"); goto done; }
                c->peaks = g;
                cap = nc;
            }
            if (ident_data_add_peak(c->data, ci, &p)) {
                cli_error("%s:%d: test %s: %s", c->manifest, t->line, t->id, ident_data_errmsg(c->data));
                goto done;
            }
            c->peaks[np] = (campaign_peak){ isfinite(found[k].zeta_fit) ? found[k].zeta_fit : found[k].zeta, found[k].prominence,
                                            found[k].quality };
        }
    }
    if (ident_data_npeaks(c->data) == 0) { cli_error("%s: no test shows a peak", c->manifest); goto done; }
    rc = EXIT_OK;
done:
    flex_ws_free(ws);
    return rc;
}

void campaign_free(campaign *c)
{
    if (!c) return;
    for (int i = 0; c->sweeps && i < c->ntests; i++) ident_sweep_free(c->sweeps[i]);
    free(c->sweeps);
    free(c->tests);
    free(c->peaks);
    ident_data_free(c->data);
    memset(c, 0, sizeof *c);
}

/* ---------------------------------------------------------------- report panels */

/* Memory the panels point into: one list of blocks freed together. */
typedef struct block { struct block *next; double data[]; } block;

static void *take(campaign_panels *p, size_t bytes)
{
    block *b = malloc(sizeof *b + bytes);
    if (!b) return NULL;
    b->next = p->mem;
    p->mem = b;
    return b->data;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The panel of test i: its sweep, the model at the fitted values, the marks. 0 or -1. */
static int make_panel(campaign_panels *p, int i, const campaign *c, const ident_data *d, const ident_fit *f,
                      flex_ws *ws, const ident_missed *missed, int nmissed)
{
    const fio_test *t = &c->tests[i];
    const ident_sweep *s = c->sweeps[i];
    const flex_arm *arm = ident_fit_arm(f);
    const ident_residual *res = ident_fit_residuals(f, 1);
    fig_test *ft = &p->tests[i];
    ident_config cf;
    if (ident_data_config(d, i, &cf) != IDENT_OK) return -1;
    int n = s->n, nj = flex_arm_njoints(arm);
    double factor = ident_unit_factor(s->unit, flex_arm_omega(arm));
    double *w = take(p, 3 * (size_t)n * sizeof *w), *zs = take(p, (size_t)(cf.npeaks + 1) * sizeof *zs);
    double *pf = take(p, (size_t)(cf.npeaks + 1) * sizeof *pf), *mf = take(p, (size_t)(nmissed + 1) * sizeof *mf);
    char (*pl)[8] = take(p, (size_t)(cf.npeaks + 1) * sizeof *pl), (*ml)[8] = take(p, (size_t)(nmissed + 1) * sizeof *ml);
    const char **plp = take(p, (size_t)(cf.npeaks + 1) * sizeof *plp), **mlp = take(p, (size_t)(nmissed + 1) * sizeof *mlp);
    double *xlo = take(p, (size_t)(t->nexclude + 1) * sizeof *xlo), *xhi = take(p, (size_t)(t->nexclude + 1) * sizeof *xhi);
    char *title = take(p, 512), *note = take(p, 256);
    if (!w || !zs || !pf || !mf || !pl || !ml || !plp || !mlp || !xlo || !xhi || !title || !note) return -1;
    double *mag = w + n, *ph = mag + n;
    /* the model's damping: what the test's peaks say (their median), else 1% */
    int nz = 0, paired = 0;
    for (int k = 0; k < cf.npeaks; k++) {
        int pk = cf.peak[k];
        if (c->peaks && isfinite(c->peaks[pk].zeta) && c->peaks[pk].zeta > 0) zs[nz++] = c->peaks[pk].zeta;
        if (res[pk].mode) {
            pf[paired] = ident_data_peak(d, pk)->freq;
            fit_mode_label(&res[pk], pl[paired]);
            plp[paired] = pl[paired];
            paired++;
        }
    }
    qsort(zs, (size_t)nz, sizeof *zs, cmp_double);
    double zeta = nz ? (nz % 2 ? zs[nz / 2] : (zs[nz / 2 - 1] + zs[nz / 2]) / 2) : 0.01;
    double th[FLEX_MAX_JOINTS];
    for (int j = 0; j < nj; j++) th[j] = cli_rad(t->deg[j]);
    char msg[IDENT_ERRLEN];
    for (int k = 0; k < n; k++) w[k] = s->freq[k] / factor;
    if (flex_ws_set_locks(ws, t->locks) != FLEX_OK || flex_eval(ws, th, FLEX_WANT_SHAPES) != FLEX_OK
        || ident_response(ws, t->input, t->output, zeta, n, w, mag, ph, msg) != IDENT_OK) {
        fprintf(stderr, "flexid: test %s: the model's response: %s\n", t->id, flex_ws_errmsg(ws)[0] ? flex_ws_errmsg(ws) : msg);
        return -1;
    }
    /* the measuring chain's gain is unknown: the model's line is moved by the mean dB offset */
    double off = 0;
    int no = 0;
    for (int k = 0; k < n; k++)
        if (s->mag[k] > 0 && mag[k] > 0) { off += log(s->mag[k] / mag[k]); no++; }
    off = no ? exp(off / no) : 1;
    /* the line on at most MODEL_POINTS of the sweep's points (a page stays small; 0.5% steps
     * still resolve a 1% damped peak), back in the sweep's unit for the axis */
    int stride = (n + MODEL_POINTS - 1) / MODEL_POINTS, nl = 0;
    for (int k = 0; k < n; k += stride, nl++) {
        mag[nl] = mag[k] * off;
        ph[nl] = ph[k];
        w[nl] = s->freq[k];
    }
    int nm = 0;
    for (int k = 0; k < nmissed; k++)
        if (missed[k].config == i) {
            mf[nm] = missed[k].freq;
            snprintf(ml[nm], sizeof ml[nm], "%c%d", missed[k].family == FLEX_FAM_T ? 'T' : 'R', missed[k].label);
            mlp[nm] = ml[nm];
            nm++;
        }
    for (int k = 0; k < t->nexclude; k++) {
        xlo[k] = t->exclude[k][0];
        xhi[k] = t->exclude[k][1];
    }
    char words[128], at[160], locks[96];
    fig_output_kind(arm, t->output, words, sizeof words);
    fig_angles_words(t->deg, nj, at, sizeof at);
    fig_locks_words(t->locks, nj, locks, sizeof locks);
    snprintf(title, 512, "Test %s: torque on joint %d, %s, at %s, %s", t->id, t->input, words, at, locks);
    snprintf(note, 256, "%d peak%s found, %d paired, %d clearly visible mode%s missed; model damping %.3g (median of the "
             "peaks), its gain matched to the sweep", cf.npeaks, cf.npeaks == 1 ? "" : "s", paired, nm, nm == 1 ? "" : "s", zeta);
    *ft = (fig_test){ .title = title, .unit_label = ident_unit_name(s->unit), .n = n, .freq = s->freq, .mag = s->mag,
                      .phase = s->phase, .nmodel = nl, .model_freq = w, .model_mag = mag, .model_phase = s->phase ? ph : NULL,
                      .npaired = paired, .paired_freq = pf, .paired_label = plp, .nmissed = nm, .missed_freq = mf,
                      .missed_label = mlp, .nexcluded = t->nexclude, .excluded_lo = xlo, .excluded_hi = xhi,
                      .band_lo = s->freq[0], .band_hi = s->freq[n - 1] };
    p->notes[i] = note;
    return 0;
}

int campaign_make_panels(campaign_panels *p, const campaign *c, const ident_data *d, const ident_fit *f)
{
    memset(p, 0, sizeof *p);
    flex_ws *ws = flex_ws_new(ident_fit_arm(f));
    int nmissed = ident_fit_missed(f, NULL, 0);
    ident_missed *missed = take(p, (size_t)(nmissed + 1) * sizeof *missed);
    p->tests = take(p, (size_t)c->ntests * sizeof *p->tests);
    p->notes = take(p, (size_t)c->ntests * sizeof *p->notes);
    int rc = EXIT_OK;
    if (!ws || !missed || !p->tests || !p->notes) rc = cli_error("out of memory");
    else {
        ident_fit_missed(f, missed, nmissed);
        for (int i = 0; i < c->ntests && rc == EXIT_OK; i++)
            if (make_panel(p, i, c, d, f, ws, missed, nmissed)) rc = cli_fail(EXIT_COMPUTE, "test %s: no panel", c->tests[i].id);
        p->n = c->ntests;
    }
    flex_ws_free(ws);
    if (rc) campaign_panels_free(p);
    return rc;
}

void campaign_panels_free(campaign_panels *p)
{
    for (block *b = p->mem, *next; b; b = next) {
        next = b->next;
        free(b);
    }
    memset(p, 0, sizeof *p);
}
