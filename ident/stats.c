/* stats.c: what the data say about the optimum (docs/model.md, "Identification"): the
 * Jacobian of the weighted paired residuals with respect to the ln-scaled free parameters, from
 * the analytic eigenvalue sensitivities (rows weighted by the loss's weight at the optimum,
 * iteratively reweighted least squares); its singular values and vectors (one-sided Jacobi:
 * accurate for small singular values, deterministic, a few columns wide); which parameters
 * enter and which directions are determined; standard errors from the covariance over the
 * determined directions only, t-quantile intervals at the degrees of freedom that are left,
 * correlations; leverages and standardized residuals, the outlier flags, and the goodness of
 * fit (chi-square with sigma, the residual scale without). */
#include "ident_impl.h"

#include <gsl/gsl_cdf.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Singular values below SV_TOL of the largest are undetermined directions (roundoff in the
 * sensitivities sits near 1e-10 relative); a column below ENTER_TOL of the largest is a
 * parameter that does not enter at all. */
#define SV_TOL 1e-6
#define ENTER_TOL 1e-10

double ident_t_quantile(double p, double dof)
{
    return p > 0 && p < 1 && dof >= 1 && isfinite(dof) ? gsl_cdf_tdist_Pinv(p, dof) : NAN;
}

double ident_normal_quantile(double p) { return p > 0 && p < 1 ? gsl_cdf_ugaussian_Pinv(p) : NAN; }

double ident_chisq_upper(double x, double dof)
{
    return x >= 0 && isfinite(x) && dof > 0 && isfinite(dof) ? gsl_cdf_chisq_Q(x, dof) : NAN;
}

double ident_chisq_quantile(double p, double dof)
{
    return p > 0 && p < 1 && dof > 0 && isfinite(dof) ? gsl_cdf_chisq_Pinv(p, dof) : NAN;
}

void ident_information_criteria(int n, int p, double cost, int has_sigma, double *aicc, double *bic)
{
    double m2ll = has_sigma ? cost : n * log(cost / n);
    *aicc = n - p - 1 > 0 && cost > 0 ? m2ll + 2.0 * p + 2.0 * p * (p + 1) / (n - p - 1) : NAN;
    *bic = n > 0 && cost > 0 ? m2ll + p * log((double)n) : NAN;
}

/* Singular values s[n] (descending) and right singular vectors v (n x n, columns) of the
 * m x n matrix a (overwritten), by one-sided Jacobi rotations (Hestenes). */
void ident_jacobi_svd(int m, int n, double *a, double *s, double *v)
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

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

ident_status ident_statistics(ident_fit *f, char *msg)
{
    const ident_data *d = f->d;
    const fit_opts *o = &f->o;
    int nf = o->nfree, rows = 0, np = d->npeaks;
    double scale[IDENT_MAX_FREE], wss = 0, chi2 = 0;
    for (int j = 0; j < nf; j++) {
        double p;
        flex_arm_param_value(f->arm, o->param[j], &p);
        scale[j] = p != 0 ? fabs(p) : 1;
    }
    evaluator ev;
    flex_arm *arm = flex_arm_copy(f->arm);
    size_t m = (size_t)(np > 0 ? np : 1);
    double *jac = malloc(m * (size_t)nf * sizeof *jac), *r = malloc(m * sizeof *r), *a = malloc(m * (size_t)nf * sizeof *a);
    int *row_peak = malloc(m * sizeof *row_peak);
    ident_status st = arm && jac && r && a && row_peak ? ident_evaluator_init(&ev, d, o, arm) : IDENT_ENOMEM;
    if (st) {
        free(jac); free(r); free(a); free(row_peak);
        flex_arm_free(arm);
        return ident_fail(msg, st, "out of memory");
    }
    int all_sigma = 1;
    config_eval ce;
    for (int c = 0; c < d->nconfigs && !st; c++) {
        const data_config *cf = &d->configs[c];
        if (ident_eval_config(&ev, c, 1, &ce)) { st = ident_fail(msg, IDENT_EMODEL, "%s", ev.err); break; }
        for (int i = 0; i < cf->npeaks; i++) {
            int mo = ce.mode_of[i], pk = cf->peak[i];
            if (mo < 0) continue;
            double w = ev.weight[pk], rel = (ce.freq[mo] - ev.meas[pk]) / ev.meas[pk];
            double lw = sqrt(ident_loss_weight(o->loss, o->loss_scale, rel));   /* IRLS row weight */
            all_sigma &= d->peaks[pk].p.sigma > 0;
            r[rows] = w * rel;
            wss += lw * lw * w * rel * w * rel;
            chi2 += w * rel * w * rel;
            for (int j = 0; j < nf; j++)
                jac[(size_t)rows + m * (size_t)j] = lw * ident_residual_slope(&ev, &ce, c, i, j) * scale[j];
            row_peak[rows++] = pk;
        }
    }
    ident_evaluator_free(&ev);
    flex_arm_free(arm);
    ident_fit_summary *s = &f->sum;
    s->has_sigma = all_sigma && rows > 0;
    s->rank = 0;
    s->dof = 0;
    s->chi2 = s->chi2_p = s->scale = s->t_quantile = s->chi2_inliers = s->chi2_inliers_p = NAN;
    s->dof_inliers = 0;
    s->outliers = s->config_outliers = 0;
    for (int j = 0; j < nf; j++) {
        f->sv[j] = 0;
        f->se[j] = f->ci_low[j] = f->ci_high[j] = NAN;
        f->determined[j] = f->enters[j] = 0;
        f->ci_open[j] = 0;
        for (int k = 0; k < nf; k++) {
            f->corr[j + nf * k] = NAN;
            f->sv_vec[j + nf * k] = j == k;
        }
    }
    for (int k = 0; k < np; k++) {
        ident_residual *res = &f->after[k];
        res->z = NAN;
        res->flags = d->peaks[k].p.family == 'x' ? IDENT_PEAK_IGNORED : !res->mode ? IDENT_PEAK_UNPAIRED : 0;
    }
    memset(f->config_flag, 0, (size_t)(d->nconfigs > 0 ? d->nconfigs : 1));
    if (st || rows == 0) goto done;

    /* which parameters enter at all: a zero column */
    double cmax = 0, cnorm[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        double ss = 0;
        for (int i = 0; i < rows; i++) ss += jac[(size_t)i + m * (size_t)j] * jac[(size_t)i + m * (size_t)j];
        cmax = fmax(cmax, cnorm[j] = sqrt(ss));
    }
    for (int j = 0; j < nf; j++) f->enters[j] = cnorm[j] > ENTER_TOL * cmax;
    for (int j = 0; j < nf; j++)
        for (int i = 0; i < rows; i++) a[(size_t)i + (size_t)rows * (size_t)j] = jac[(size_t)i + m * (size_t)j];
    double sv[IDENT_MAX_FREE];
    ident_jacobi_svd(rows, nf, a, sv, f->sv_vec);
    int kmax = rows < nf ? rows : nf, rank = 0;
    for (int i = 0; i < nf; i++) {
        f->sv[i] = i < kmax ? sv[i] : 0;
        if (i < kmax && sv[i] > SV_TOL * sv[0]) rank++;
    }
    s->rank = rank;
    s->dof = rows - rank;   /* undetermined directions spend no degree of freedom */
    /* a parameter with weight in an undetermined direction has no finite error */
    for (int j = 0; j < nf; j++) {
        double lost = 0;
        for (int i = rank; i < nf; i++) lost += f->sv_vec[j + nf * i] * f->sv_vec[j + nf * i];
        f->determined[j] = f->enters[j] && lost <= 1e-6;
    }
    /* the noise: known (sigma: the covariance is absolute, the quantile normal) or estimated
     * from the residuals (scaled covariance, the t-quantile at the degrees of freedom left) */
    double s2, q;
    if (s->has_sigma) {
        s2 = 1;
        q = ident_normal_quantile(0.975);
        if (s->dof > 0) {
            s->chi2 = chi2;
            s->chi2_p = ident_chisq_upper(chi2, s->dof);
            s->scale = sqrt(chi2 / s->dof);
        }
    } else {
        s2 = s->dof > 0 ? wss / s->dof : NAN;
        q = ident_t_quantile(0.975, s->dof);
        s->scale = sqrt(s2);
    }
    s->t_quantile = q;
    double cov[IDENT_MAX_FREE * IDENT_MAX_FREE];
    for (int x = 0; x < nf; x++)
        for (int y = 0; y < nf; y++) {
            double c = 0;
            for (int i = 0; i < rank; i++) c += f->sv_vec[x + nf * i] * f->sv_vec[y + nf * i] / (sv[i] * sv[i]);
            cov[x + nf * y] = s2 * c;
        }
    for (int j = 0; j < nf; j++) {
        if (!f->determined[j] || !(cov[j + nf * j] >= 0)) continue;
        double se_ln = sqrt(cov[j + nf * j]);   /* in ln p (or p / scale for a linear one) */
        f->se[j] = se_ln * scale[j];
        double p = f->value[j];
        if (o->log_scale[j] && p > 0) {
            f->ci_low[j] = p * exp(-q * se_ln);
            f->ci_high[j] = p * exp(q * se_ln);
        } else {
            f->ci_low[j] = p - q * f->se[j];
            f->ci_high[j] = p + q * f->se[j];
        }
    }
    for (int x = 0; x < nf; x++)
        for (int y = 0; y < nf; y++) {
            double den = sqrt(cov[x + nf * x] * cov[y + nf * y]);
            f->corr[x + nf * y] = f->determined[x] && f->determined[y] && den > 0 && isfinite(den) ? cov[x + nf * y] / den : NAN;
        }

    /* standardized residuals: r / (s sqrt(1 - h)), leverage h from the determined directions;
     * a robust loss takes its scale from the median absolute residual, which outliers do not
     * inflate */
    double zs = s->has_sigma ? 1 : sqrt(s2);
    if (!s->has_sigma && o->loss != IDENT_LOSS_L2) {
        double *absr = malloc((size_t)rows * sizeof *absr);
        if (absr) {
            for (int i = 0; i < rows; i++) absr[i] = fabs(r[i]);
            qsort(absr, (size_t)rows, sizeof *absr, cmp_double);
            double med = rows % 2 ? absr[rows / 2] : (absr[rows / 2 - 1] + absr[rows / 2]) / 2;
            zs = 1.4826 * med;
            free(absr);
        }
    }
    /* outlier test: Bonferroni over the paired peaks, two-sided 5% family-wise */
    double qz = s->has_sigma ? ident_normal_quantile(1 - 0.025 / rows) : ident_t_quantile(1 - 0.025 / rows, s->dof);
    double chi2_in = 0;
    double *zc = calloc((size_t)(d->nconfigs > 0 ? d->nconfigs : 1), sizeof *zc);
    int *nc = calloc((size_t)(d->nconfigs > 0 ? d->nconfigs : 1), sizeof *nc);
    for (int i = 0; i < rows; i++) {
        double h = 0;
        for (int k = 0; k < rank; k++) {
            double u = 0;
            for (int j = 0; j < nf; j++) u += jac[(size_t)i + m * (size_t)j] * f->sv_vec[j + nf * k];
            u /= sv[k];
            h += u * u;
        }
        int pk = row_peak[i];
        double z = zs > 0 && isfinite(zs) ? r[i] / (zs * sqrt(fmax(1 - h, 1e-12))) : NAN;
        f->after[pk].z = z;
        if (isfinite(qz) && fabs(z) > qz) {
            f->after[pk].flags |= IDENT_PEAK_OUTLIER;
            s->outliers++;
        }
        else if (zc && nc && isfinite(z)) {   /* a single outlier is said already */
            zc[d->peaks[pk].config] += z * z;
            nc[d->peaks[pk].config]++;
        }
        if (s->has_sigma && !(f->after[pk].flags & IDENT_PEAK_OUTLIER)) chi2_in += r[i] * r[i];
    }
    s->dof_inliers = s->dof - s->outliers;
    if (s->has_sigma && s->dof_inliers > 0) {
        s->chi2_inliers = chi2_in;
        s->chi2_inliers_p = ident_chisq_upper(chi2_in, s->dof_inliers);
    }
    /* a configuration whose residuals stand out together: chi-square of its z, Bonferroni
     * over the configurations */
    for (int c = 0; zc && nc && d->nconfigs > 1 && c < d->nconfigs; c++) {
        double qc = nc[c] ? ident_chisq_quantile(1 - 0.05 / d->nconfigs, nc[c]) : NAN;
        if (isfinite(qc) && zc[c] > qc) {
            f->config_flag[c] = 1;
            s->config_outliers++;
        }
    }
    free(zc);
    free(nc);
done:
    ident_information_criteria(ident_data_active_peaks(d), s->rank, f->sum.after.cost, s->has_sigma, &s->aicc, &s->bic);
    free(jac);
    free(r);
    free(a);
    free(row_peak);
    return st;
}
