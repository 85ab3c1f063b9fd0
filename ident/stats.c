/* stats.c: what the data say about the optimum (docs/model.md, "Identification"): the
 * Jacobian of the weighted paired residuals with respect to the ln-scaled free parameters, from
 * the analytic eigenvalue sensitivities; its singular values and vectors (one-sided Jacobi:
 * accurate for small singular values, deterministic, a few columns wide); standard errors from
 * the covariance s^2 V S^-2 V^T over the determined directions, and correlations. */
#include "ident_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Singular values s[n] (descending) and right singular vectors v (n x n, columns) of the
 * m x n matrix a (overwritten), by one-sided Jacobi rotations (Hestenes). */
static void jacobi_svd(int m, int n, double *a, double *s, double *v)
{
    memset(v, 0, (size_t)n * (size_t)n * sizeof *v);
    for (int j = 0; j < n; j++) v[j + n * j] = 1;
    for (int sweep = 0; sweep < 60; sweep++) {
        int rotated = 0;
        for (int p = 0; p < n - 1; p++)
            for (int q = p + 1; q < n; q++) {
                double *ap = a + (size_t)m * (size_t)p, *aq = a + (size_t)m * (size_t)q;
                double alpha = 0, beta = 0, gamma = 0;
                for (int i = 0; i < m; i++) {
                    alpha += ap[i] * ap[i];
                    beta += aq[i] * aq[i];
                    gamma += ap[i] * aq[i];
                }
                /* columns orthogonal to working precision: nothing to rotate */
                if (gamma == 0 || fabs(gamma) <= 1e-15 * sqrt(alpha * beta)) continue;
                rotated = 1;
                double zeta = (beta - alpha) / (2 * gamma);
                double t = (zeta >= 0 ? 1 : -1) / (fabs(zeta) + sqrt(1 + zeta * zeta));
                double c = 1 / sqrt(1 + t * t), sn = c * t;
                for (int i = 0; i < m; i++) {
                    double x = ap[i], y = aq[i];
                    ap[i] = c * x - sn * y;
                    aq[i] = sn * x + c * y;
                }
                for (int i = 0; i < n; i++) {
                    double x = v[i + n * p], y = v[i + n * q];
                    v[i + n * p] = c * x - sn * y;
                    v[i + n * q] = sn * x + c * y;
                }
            }
        if (!rotated) break;
    }
    for (int j = 0; j < n; j++) {
        double ss = 0;
        const double *aj = a + (size_t)m * (size_t)j;
        for (int i = 0; i < m; i++) ss += aj[i] * aj[i];
        s[j] = sqrt(ss);
    }
    for (int j = 1; j < n; j++)   /* descending, vectors along (insertion sort: n is small) */
        for (int k = j; k > 0 && s[k] > s[k - 1]; k--) {
            double t = s[k]; s[k] = s[k - 1]; s[k - 1] = t;
            for (int i = 0; i < n; i++) {
                double x = v[i + n * k]; v[i + n * k] = v[i + n * (k - 1)]; v[i + n * (k - 1)] = x;
            }
        }
}

ident_status ident_statistics(ident_fit *f, char *msg)
{
    const ident_data *d = f->d;
    const fit_opts *o = &f->o;
    int nf = o->nfree, rows = 0;
    double scale[IDENT_MAX_FREE], rss = 0;
    for (int j = 0; j < nf; j++) {
        double p;
        flex_arm_param_value(f->arm, o->param[j], &p);
        scale[j] = p > 0 ? p : 1;
    }
    evaluator ev;
    flex_arm *arm = flex_arm_copy(f->arm);
    double *jac = malloc((size_t)(d->npeaks > 0 ? d->npeaks : 1) * (size_t)nf * sizeof *jac);
    ident_status st = arm && jac ? ident_evaluator_init(&ev, d, o, arm) : IDENT_ENOMEM;
    if (st) {
        free(jac);
        flex_arm_free(arm);
        return ident_fail(msg, st, "out of memory");
    }
    config_eval ce;
    for (int c = 0; c < d->nconfigs && !st; c++) {
        const data_config *cf = &d->configs[c];
        if (ident_eval_config(&ev, c, 1, &ce)) { st = ident_fail(msg, IDENT_EMODEL, "%s", ev.err); break; }
        for (int i = 0; i < cf->npeaks; i++) {
            int m = ce.mode_of[i], pk = cf->peak[i];
            if (m < 0) continue;
            double w = ev.weight[pk], rel = (ce.freq[m] - ev.meas[pk]) / ev.meas[pk];
            rss += w * w * rel * rel;
            for (int j = 0; j < nf; j++)
                jac[(size_t)rows + (size_t)d->npeaks * (size_t)j] = ident_residual_slope(&ev, &ce, c, i, j) * scale[j];
            rows++;
        }
    }
    ident_evaluator_free(&ev);
    flex_arm_free(arm);
    f->sum.dof = rows - nf;
    f->sum.rank = 0;
    for (int j = 0; j < nf; j++) {
        f->sv[j] = 0;
        f->se[j] = NAN;
        for (int k = 0; k < nf; k++) {
            f->corr[j + nf * k] = NAN;
            f->sv_vec[j + nf * k] = j == k;
        }
    }
    if (st || rows == 0) { free(jac); return st; }
    /* compact the rows into an rows x nf matrix for the decomposition */
    for (int j = 1; j < nf; j++)
        memmove(jac + (size_t)rows * (size_t)j, jac + (size_t)d->npeaks * (size_t)j, (size_t)rows * sizeof *jac);
    double s[IDENT_MAX_FREE];
    jacobi_svd(rows, nf, jac, s, f->sv_vec);
    free(jac);
    int k = rows < nf ? rows : nf;
    for (int i = 0; i < nf; i++) {
        f->sv[i] = i < k ? s[i] : 0;
        if (i < k && s[i] > 1e-6 * s[0]) f->sum.rank++;
    }
    /* covariance of the scaled parameters: s2 V S^-2 V^T over the determined directions */
    double s2 = f->sum.dof > 0 ? rss / f->sum.dof : NAN, cov[IDENT_MAX_FREE * IDENT_MAX_FREE];
    int rank = f->sum.rank;
    for (int a = 0; a < nf; a++)
        for (int b = 0; b < nf; b++) {
            double c = 0;
            for (int i = 0; i < rank; i++) c += f->sv_vec[a + nf * i] * f->sv_vec[b + nf * i] / (s[i] * s[i]);
            cov[a + nf * b] = s2 * c;
        }
    for (int j = 0; j < nf; j++) {
        /* a parameter with weight in an undetermined direction has no finite error */
        double lost = 0;
        for (int i = rank; i < nf; i++) lost += f->sv_vec[j + nf * i] * f->sv_vec[j + nf * i];
        f->se[j] = lost > 1e-6 || !(s2 >= 0) ? NAN : sqrt(cov[j + nf * j]) * scale[j];
    }
    for (int a = 0; a < nf; a++)
        for (int b = 0; b < nf; b++) {
            double den = sqrt(cov[a + nf * a] * cov[b + nf * b]);
            f->corr[a + nf * b] = den > 0 && isfinite(den) ? cov[a + nf * b] / den : NAN;
        }
    return IDENT_OK;
}
