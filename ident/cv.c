/* cv.c: honest leave-one-configuration-out cross-validation: each fold is a new fit of the
 * data without one configuration, from the fit's initial values with all its settings (fresh
 * starts, not the full-data optimum, so nothing of the held-out data leaks in), which then
 * predicts the held-out peaks; a held-out peak that no mode of the fold's model takes counts as
 * a 100% residual, so a model that cannot explain a peak does not score well by ignoring it. */
#include "ident_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

ident_status ident_fit_cv(ident_fit *f)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if (!f->have_result) return ident_fail(f->errmsg, IDENT_ESTATE, "cross-validation needs a finished fit");
    const ident_data *d = f->d;
    int nc = d->nconfigs, np = d->npeaks, nf = f->o.nfree;
    free(f->cv_fold);
    free(f->cv_res);
    f->have_cv = 0;
    f->cv_fold = calloc((size_t)(nc > 0 ? nc : 1), sizeof *f->cv_fold);
    f->cv_res = calloc((size_t)(np > 0 ? np : 1), sizeof *f->cv_res);
    if (!f->cv_fold || !f->cv_res) return ident_fail(f->errmsg, IDENT_ENOMEM, "out of memory");
    ident_cv_summary *cv = &f->cv;
    memset(cv, 0, sizeof *cv);
    cv->folds = nc;
    double sq = 0, sqp = 0;
    int paired = 0;
    for (int c = 0; c < nc; c++) {
        ident_cv_fold *fold = &f->cv_fold[c];
        const data_config *dc = &d->configs[c];
        fold->rms = NAN;
        for (int k = 0; k < dc->npeaks; k++) fold->peaks += d->peaks[dc->peak[k]].p.family != 'x';
        for (int k = 0; k < dc->npeaks; k++) f->cv_res[dc->peak[k]] = (ident_residual){ 0, 0, FLEX_FAM_T, 0, 0, NAN, 0 };
        if (f->o.cancel && f->o.cancel(f->o.cancel_ctx)) { fold->failed = 1; continue; }
        ident_data *without = ident_data_without(d, c), *only = ident_data_only(d, c);
        ident_fit *ff = without && only && ident_data_active_peaks(without) > 0 ? ident_fit_clone(f, without) : NULL;
        ident_residual res[IDENT_MAX_PEAKS_PER_CONFIG];
        ident_summary sum;
        if (ff) ident_fit_set_progress(ff, NULL, NULL);
        /* fresh starts, as many as the full fit settled on (its default grows while few agree) */
        if (ff && f->o.starts == IDENT_STARTS_AUTO && f->nstarts > 0) ident_fit_set_starts(ff, f->nstarts);
        fold->failed = !ff || ident_fit_run(ff) != IDENT_OK || ident_fit_residuals_now(ff, only, res, &sum) != IDENT_OK;
        if (!fold->failed) {
            memcpy(fold->value, ff->value, (size_t)nf * sizeof *fold->value);
            double s = 0;
            int n = 0;
            for (int k = 0; k < dc->npeaks; k++) {
                ident_residual *r = &f->cv_res[dc->peak[k]];
                *r = res[k];
                if (d->peaks[dc->peak[k]].p.family == 'x') { r->flags = IDENT_PEAK_IGNORED; continue; }
                if (!r->mode) { r->flags = IDENT_PEAK_UNPAIRED; fold->unpaired++; continue; }
                s += r->rel * r->rel;
                n++;
            }
            fold->rms = n ? sqrt(s / n) : NAN;
            sqp += s;
            paired += n;
            sq += s + fold->unpaired;   /* an unpaired held-out peak: a 100% residual */
            cv->peaks += fold->peaks;
            cv->unpaired += fold->unpaired;
        }
        ident_fit_free(ff);
        ident_data_free(without);
        ident_data_free(only);
    }
    cv->rms = cv->peaks ? sqrt(sq / cv->peaks) : NAN;
    cv->rms_paired = paired ? sqrt(sqp / paired) : NAN;
    for (int j = 0; j < nf; j++) {
        double lo = INFINITY, hi = -INFINITY, s1 = 0, s2 = 0;
        int n = 0;
        for (int c = 0; c < nc; c++) {
            if (f->cv_fold[c].failed) continue;
            double v = f->cv_fold[c].value[j];
            lo = fmin(lo, v);
            hi = fmax(hi, v);
            s1 += v;
            s2 += v * v;
            n++;
        }
        cv->spread_min[j] = n ? lo : NAN;
        cv->spread_max[j] = n ? hi : NAN;
        cv->spread_sd[j] = n > 1 ? sqrt(fmax(0, (s2 - s1 * s1 / n) / (n - 1))) : NAN;
    }
    f->have_cv = 1;
    return IDENT_OK;
}

ident_status ident_fit_cv_summary(const ident_fit *f, ident_cv_summary *out)
{
    if (!f || !out) return IDENT_EINVAL;
    if (!f->have_cv) return IDENT_ESTATE;
    *out = f->cv;
    return IDENT_OK;
}

ident_status ident_fit_cv_fold(const ident_fit *f, int c, ident_cv_fold *out)
{
    if (!f || !out || c < 0 || c >= f->d->nconfigs) return IDENT_EINVAL;
    if (!f->have_cv) return IDENT_ESTATE;
    *out = f->cv_fold[c];
    return IDENT_OK;
}

const ident_residual *ident_fit_cv_residuals(const ident_fit *f) { return f && f->have_cv ? f->cv_res : NULL; }
