/* objective.c: the least-squares objective of the identification (docs/model.md,
 * "Identification"): at the arm's current parameters, every configuration is evaluated, its
 * peaks paired with model modes (pair.c), and the weighted relative residuals summed through
 * the loss, with a penalty per unpaired peak; the gradient at the current pairing comes from
 * the analytic eigenvalue sensitivities. Measured frequencies stay in their own unit: they are
 * converted at the arm's current omega, so omega can be a free parameter. */
#include "ident_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

ident_status ident_evaluator_init(evaluator *ev, const ident_data *d, const fit_opts *o, flex_arm *arm)
{
    memset(ev, 0, sizeof *ev);
    ev->d = d;
    ev->o = o;
    ev->arm = arm;
    ev->omega_free = -1;
    ev->unpaired = ident_unpaired_cost(o);
    int np = d->npeaks, nc = d->nconfigs;
    ev->ws = flex_ws_new(arm);
    double *weight = malloc((size_t)(np > 0 ? np : 1) * sizeof *weight);
    double *theta = calloc((size_t)(nc > 0 ? nc : 1) * FLEX_MAX_JOINTS, sizeof *theta);
    ev->meas = malloc((size_t)(np > 0 ? np : 1) * sizeof *ev->meas);
    ev->factor = malloc((size_t)(np > 0 ? np : 1) * sizeof *ev->factor);
    ev->weight = weight;
    ev->theta = theta;
    if (!ev->ws || !weight || !theta || !ev->meas || !ev->factor) {
        ident_evaluator_free(ev);
        return IDENT_ENOMEM;
    }
    for (int k = 0; k < np; k++) {   /* w (pred - f)/f = (pred - f)/sigma */
        const ident_peak *p = &d->peaks[k].p;
        weight[k] = p->sigma > 0 ? p->freq / p->sigma : 1;
    }
    for (int c = 0; c < nc; c++)
        for (int j = 0; j < d->njoints; j++) theta[FLEX_MAX_JOINTS * c + j] = d->configs[c].deg[j] * FLEX_DEG;
    int om = flex_arm_omega_param(arm);
    for (int j = 0; j < o->nfree; j++)
        if (o->param[j] == om) ev->omega_free = j;
    ident_evaluator_refresh(ev);
    return IDENT_OK;
}

int ident_evaluator_unit_weights(evaluator *ev)
{
    int changed = 0;
    double *w = (double *)ev->weight;   /* the evaluator's own table */
    for (int k = 0; k < ev->d->npeaks; k++) {
        changed |= w[k] != 1;
        w[k] = 1;
    }
    return changed;
}

void ident_evaluator_free(evaluator *ev)
{
    flex_ws_free(ev->ws);
    free((void *)ev->weight);
    free((void *)ev->theta);
    free(ev->meas);
    free(ev->factor);
    ev->ws = NULL;
    ev->weight = ev->theta = ev->meas = ev->factor = NULL;
}

void ident_evaluator_refresh(evaluator *ev)
{
    double omega = flex_arm_omega(ev->arm);
    for (int k = 0; k < ev->d->npeaks; k++) {
        const ident_peak *p = &ev->d->peaks[k].p;
        ev->factor[k] = ident_unit_factor(p->unit, omega);
        ev->meas[k] = p->freq / ev->factor[k];
    }
}

int ident_eval_config(evaluator *ev, int c, int sensitivities, config_eval *ce)
{
    const data_config *cf = &ev->d->configs[c];
    int shapes = sensitivities || (cf->test && ev->o->visible_db >= 0);   /* a test's levels need the shapes */
    if (flex_ws_set_locks(ev->ws, cf->locks) != FLEX_OK
        || flex_eval(ev->ws, &ev->theta[FLEX_MAX_JOINTS * c], shapes ? FLEX_WANT_SHAPES : 0) != FLEX_OK) {
        snprintf(ev->err, sizeof ev->err, "config %s: %s", cf->id, flex_ws_errmsg(ev->ws));
        return -1;
    }
    ev->evals++;
    ce->nmodes = flex_nmodes(ev->ws);
    memcpy(ce->freq, flex_freqs(ev->ws), (size_t)ce->nmodes * sizeof *ce->freq);
    memcpy(ce->fam, flex_families(ev->ws), (size_t)ce->nmodes * sizeof *ce->fam);
    const fit_opts *o = ev->o;
    int tested = ident_visible_modes(ev, c, ce);
    if (tested < 0) return -1;
    ce->cost = ident_pair_extra(ev->d, c, ev->meas, ev->weight, ce->nmodes, ce->freq, ce->fam, tested ? ce->extra : NULL,
                                o->loss, o->loss_scale, ev->unpaired, ce->mode_of);
    ce->nmissed = 0;
    if (tested) {   /* a mode the test shows clearly that no peak took: listed, and costed when asked */
        unsigned char taken[FLEX_MAX_COORDS] = { 0 };
        double w2 = 0;
        int n = 0;
        for (int i = 0; i < cf->npeaks; i++) {
            if (ce->mode_of[i] >= 0) taken[ce->mode_of[i]] = 1;
            if (ev->d->peaks[cf->peak[i]].p.family != 'x') { w2 += ev->weight[cf->peak[i]] * ev->weight[cf->peak[i]]; n++; }
        }
        w2 = n ? w2 / n : 1;   /* the cost of an unpaired peak of the test's mean weight */
        for (int m = 0; m < ce->nmodes; m++)
            if (ce->clear[m] && !taken[m]) {
                ce->missed[ce->nmissed++] = m;
                ce->cost += o->missed_cost * w2;
            }
    }
    for (int j = 0; sensitivities && j < o->nfree; j++)
        if (flex_eigen_sensitivity(ev->ws, o->param[j], ce->dl[j]) != FLEX_OK) {
            snprintf(ev->err, sizeof ev->err, "config %s: %s", cf->id, flex_ws_errmsg(ev->ws));
            return -1;
        }
    return 0;
}

double ident_residual_slope(const evaluator *ev, const config_eval *ce, int c, int i, int j)
{
    int m = ce->mode_of[i], pk = ev->d->configs[c].peak[i];
    double meas = ev->meas[pk], s = ce->dl[j][m] / (2 * ce->freq[m] * meas);
    /* omega scales the measured side: meas ~ 1/omega unless the data are normalized */
    if (j == ev->omega_free && ev->d->peaks[pk].p.unit != IDENT_UNIT_NORM)
        s += ce->freq[m] / (meas * flex_arm_omega(ev->arm));
    return ev->weight[pk] * s;
}

double ident_evaluate(evaluator *ev, double *grad, ident_residual *res, ident_summary *sum)
{
    const ident_data *d = ev->d;
    const fit_opts *o = ev->o;
    int nfree = grad ? o->nfree : 0, paired = 0, unpaired = 0, ignored = 0, missed = 0;
    double cost = 0, sq = 0;
    config_eval ce;
    ident_evaluator_refresh(ev);
    if (grad) memset(grad, 0, (size_t)nfree * sizeof *grad);
    for (int c = 0; c < d->nconfigs; c++) {
        const data_config *cf = &d->configs[c];
        if (ident_eval_config(ev, c, grad != NULL, &ce)) return -1;
        cost += ce.cost;
        missed += ce.nmissed;
        for (int i = 0; ev->missed && i < ce.nmissed && ev->nmissed < ev->missed_cap; i++) {
            int m = ce.missed[i];
            ev->missed[ev->nmissed++] = (ident_missed){ c, m + 1, ident_mode_label(ce.nmodes, ce.freq, ce.fam, m), ce.fam[m],
                                                        ce.freq[m] * ident_unit_factor(cf->test->unit, flex_arm_omega(ev->arm)),
                                                        ce.level[m] };
        }
        for (int i = 0; i < cf->npeaks; i++) {
            int pk = cf->peak[i], m = ce.mode_of[i];
            if (res) res[pk] = (ident_residual){ 0, 0, FLEX_FAM_T, 0, 0, NAN, 0 };
            if (d->peaks[pk].p.family == 'x') { ignored++; continue; }
            if (m < 0) { unpaired++; continue; }
            double rel = (ce.freq[m] - ev->meas[pk]) / ev->meas[pk], w = ev->weight[pk];
            paired++;
            sq += rel * rel;
            if (res)
                res[pk] = (ident_residual){ ce.freq[m] * ev->factor[pk], m + 1, ce.fam[m],
                                            ident_mode_label(ce.nmodes, ce.freq, ce.fam, m), rel, NAN, 0 };
            double dl = 2 * w * rel * ident_loss_weight(o->loss, o->loss_scale, rel);
            for (int j = 0; j < nfree; j++) grad[j] += dl * ident_residual_slope(ev, &ce, c, i, j);
        }
    }
    if (sum) {
        sum->cost = cost;
        sum->rms = paired ? sqrt(sq / paired) : NAN;
        sum->paired = paired;
        sum->unpaired = unpaired;
        sum->ignored = ignored;
        sum->missed = missed;
        sum->evaluations = ev->evals;
    }
    return cost;
}

int ident_mode_label(int nmodes, const double *freq, const flex_family *family, int m)
{
    if (m < 0 || m >= nmodes || freq[m] == 0) return 0;
    int label = 0;
    for (int i = 0; i <= m; i++) label += family[i] == family[m] && freq[i] != 0;
    return label;
}

int ident_apply_values(evaluator *ev, const double *values)
{
    return flex_arm_set_values(ev->arm, ev->o->nfree, ev->o->param, values) == FLEX_OK ? 0 : -1;
}

ident_status ident_residuals(const flex_arm *arm, const ident_data *d, ident_residual *res,
                             ident_summary *sum, char *msg)
{
    if (!arm || !d) return IDENT_EINVAL;
    if (d->njoints != flex_arm_njoints(arm))
        return ident_fail(msg, IDENT_EINVAL, "the data have %d joint angles, the arm %d joints", d->njoints,
                          flex_arm_njoints(arm));
    fit_opts o;
    memset(&o, 0, sizeof o);
    o.loss = IDENT_LOSS_L2;
    o.loss_scale = 0.05;
    o.unpaired = NAN;
    ident_default_visibility(&o);
    ident_status st = ident_data_check_omega(d, flex_arm_omega(arm), msg);
    if (st) return st;
    flex_arm *copy = flex_arm_copy(arm);
    evaluator ev;
    st = copy ? ident_evaluator_init(&ev, d, &o, copy) : IDENT_ENOMEM;
    if (st) { flex_arm_free(copy); return ident_fail(msg, st, "out of memory"); }
    if (ident_evaluate(&ev, NULL, res, sum) < 0) st = ident_fail(msg, IDENT_EMODEL, "%s", ev.err);
    ident_evaluator_free(&ev);
    flex_arm_free(copy);
    return st;
}
