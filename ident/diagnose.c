/* diagnose.c: what a finished fit says about its own trustworthiness, as data (ident_diag):
 * a stopped or failed search, unpaired peaks, too few peaks, directions of the parameters the
 * data do not determine, strong correlations, parameters on a bound. The caller words them. */
#include "ident_impl.h"

#include <math.h>

static void add(ident_fit *f, ident_diag_kind kind, int p0, int p1, int count, double value)
{
    if (f->ndiag == IDENT_MAX_DIAG) return;
    f->diag[f->ndiag++] = (ident_diag){ .kind = kind, .param = { p0, p1 }, .count = count, .value = value };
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
    for (int i = 0; i < nf; i++) {
        double ratio = f->sv[0] > 0 ? f->sv[i] / f->sv[0] : 0;
        if (ratio < 1e-3 && f->ndiag < IDENT_MAX_DIAG) {
            add(f, IDENT_DIAG_COMBINATION, -1, -1, 0, ratio);
            for (int j = 0; j < nf; j++) f->diag[f->ndiag - 1].vec[j] = f->sv_vec[j + nf * i];
        }
    }
    for (int i = 0; i < nf; i++)
        for (int j = i + 1; j < nf; j++)
            if (fabs(f->corr[i + nf * j]) > 0.95) add(f, IDENT_DIAG_CORRELATED, i, j, 0, f->corr[i + nf * j]);
    for (int j = 0; j < nf; j++) {
        double span = o->upper[j] - o->lower[j];
        if (f->value[j] <= o->lower[j] + 1e-6 * span) add(f, IDENT_DIAG_AT_BOUND, j, -1, 0, o->lower[j]);
        else if (f->value[j] >= o->upper[j] - 1e-6 * span) add(f, IDENT_DIAG_AT_BOUND, j, -1, 1, o->upper[j]);
    }
}
