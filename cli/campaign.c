/* campaign.c: from a campaign manifest to measured peaks (campaign.h). */
#include "campaign.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_FOUND = 256 };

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

int campaign_load(campaign *c, const char *manifest, const flex_arm *arm, double prominence, cli_outs *outs)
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
        if (ident_find_peaks(s, prominence, found, MAX_FOUND, &n)) { rc = cli_fail(EXIT_COMPUTE, "peak finding failed"); goto done; }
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
            ident_peak p = { .freq = found[k].freq, .unit = s->unit, .family = t->family, .line = t->line };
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
            c->peaks[np] = (campaign_peak){ found[k].zeta, found[k].prominence, NAN };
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
