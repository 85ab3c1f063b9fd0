/* diagnose.c: what a finished fit says about its own trustworthiness, as data (ident_diag):
 * a stopped or failed search, unpaired peaks, too few degrees of freedom, parameters that do
 * not enter or are determined only in combination, strong correlations, large relative
 * errors, parameters on a bound, another minimum as good, few starts reaching the best, a
 * misfit beyond the noise, outliers; and the verdict that sums them up. The caller words them. */
#include "ident_impl.h"

#include <math.h>

/* A minimum whose likelihood is within LR_SAME of the best is one the data cannot reject. */
#define LR_SAME 0.05

static ident_diag *add(ident_fit *f, ident_diag_kind kind, int p0, int p1, int count, double value)
{
    if (f->ndiag == IDENT_MAX_DIAG) return NULL;
    ident_diag *g = &f->diag[f->ndiag++];
    *g = (ident_diag){ .kind = kind, .param = { p0, p1 }, .count = count, .value = value };
    return g;
}

void ident_diagnose(ident_fit *f)
{
    const fit_opts *o = &f->o;
    const ident_fit_summary *s = &f->sum;
    int nf = o->nfree;
    f->ndiag = 0;
    if (s->stopped) add(f, IDENT_DIAG_STOPPED, -1, -1, 0, 0);
    else if (s->nlopt_status < 0)   /* e.g. roundoff-limited: the point is the best seen, maybe not a minimum */
        add(f, IDENT_DIAG_NLOPT, -1, -1, 0, s->nlopt_status);
    if (s->after.unpaired) add(f, IDENT_DIAG_UNPAIRED, -1, -1, s->after.unpaired, 0);
    if (s->dof <= 0) add(f, IDENT_DIAG_NO_DOF, -1, -1, s->dof, 0);
    for (int j = 0; j < nf; j++)
        if (!f->enters[j]) add(f, IDENT_DIAG_NOT_ENTER, j, -1, 0, 0);
    for (int i = 0; i < nf; i++) {
        double ratio = f->sv[0] > 0 ? f->sv[i] / f->sv[0] : 0;
        if (!(ratio < 1e-3)) continue;
        /* a direction that is one parameter that does not enter is said already */
        int single = -1;
        for (int j = 0; j < nf; j++)
            if (fabs(f->sv_vec[j + nf * i]) > 0.99) single = j;
        if (single >= 0 && !f->enters[single]) continue;
        ident_diag *g = add(f, IDENT_DIAG_COMBINATION, -1, -1, 0, ratio);
        for (int j = 0; g && j < nf; j++) g->vec[j] = f->sv_vec[j + nf * i];
    }
    for (int i = 0; i < nf; i++)
        for (int j = i + 1; j < nf; j++)
            if (fabs(f->corr[i + nf * j]) > 0.95) add(f, IDENT_DIAG_CORRELATED, i, j, 0, f->corr[i + nf * j]);
    for (int j = 0; j < nf; j++)
        if (f->determined[j] && f->value[j] != 0 && f->se[j] / fabs(f->value[j]) > 0.25)
            add(f, IDENT_DIAG_LARGE_SE, j, -1, 0, f->se[j] / fabs(f->value[j]));
    for (int j = 0; j < nf; j++) {
        double span = o->upper[j] - o->lower[j];
        if (f->value[j] <= o->lower[j] + 1e-6 * span) add(f, IDENT_DIAG_AT_BOUND, j, -1, 0, o->lower[j]);
        else if (f->value[j] >= o->upper[j] - 1e-6 * span) add(f, IDENT_DIAG_AT_BOUND, j, -1, 1, o->upper[j]);
    }
    for (int b = 1; b < f->nbasins; b++)
        if (f->basin[b].likelihood_ratio >= LR_SAME) add(f, IDENT_DIAG_BASIN, -1, -1, b + 1, f->basin[b].likelihood_ratio);
    /* the best minimum reached by few starts: a smaller basin may hide a better one */
    int best = f->nbasins > 0 && f->basin[0].cost <= s->after.cost * (1 + 1e-6) + 1e-12 ? f->basin[0].count : 1;
    if (s->starts > 0 && (s->starts == 1 || best < 3 || best < 0.1 * s->starts))
        add(f, IDENT_DIAG_FEW_STARTS, -1, -1, best, (double)best / s->starts);
    if (s->has_sigma && s->chi2_p < 0.01) add(f, IDENT_DIAG_MISFIT, -1, -1, s->dof, s->chi2_p);
    if (s->outliers) add(f, IDENT_DIAG_OUTLIERS, -1, -1, s->outliers, 0);
    if (s->config_outliers) add(f, IDENT_DIAG_CONFIG_OUTLIERS, -1, -1, s->config_outliers, 0);
}

ident_verdict ident_fit_verdict(const ident_fit *f)
{
    if (!f || !f->have_result) return IDENT_VERDICT_UNDETERMINED;
    int basin = 0, misfit = 0;
    for (int j = 0; j < f->o.nfree; j++)
        if (!f->determined[j]) return IDENT_VERDICT_UNDETERMINED;
    if (f->sum.dof <= 0) return IDENT_VERDICT_UNDETERMINED;
    for (int i = 0; i < f->ndiag; i++) {
        ident_diag_kind k = f->diag[i].kind;
        basin |= k == IDENT_DIAG_BASIN;
        misfit |= k == IDENT_DIAG_MISFIT || k == IDENT_DIAG_OUTLIERS || k == IDENT_DIAG_CONFIG_OUTLIERS;
    }
    return basin ? IDENT_VERDICT_BASIN : misfit ? IDENT_VERDICT_MISFIT : IDENT_VERDICT_GOOD;
}

const char *ident_verdict_name(ident_verdict v)
{
    switch (v) {
    case IDENT_VERDICT_GOOD: return "good";
    case IDENT_VERDICT_MISFIT: return "misfit";
    case IDENT_VERDICT_BASIN: return "another-minimum";
    case IDENT_VERDICT_UNDETERMINED: break;
    }
    return "not-determined";
}
