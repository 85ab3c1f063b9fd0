/* design.c: experiment design from the model's sensitivities. A configuration's flexible
 * modes give rows g_m = d ln f_m / d ln p of the Fisher information of the ln-scaled
 * parameters, F = sum g g^T / noise^2; its inverse predicts the relative standard errors a fit
 * of such data would have. A D-optimal design maximizes det F over a choice of configurations:
 * chosen greedily, then improved by exchanges (Fedorov) until no single swap helps. */
#include "ident_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

ident_status ident_log_sensitivities(flex_ws *ws, int nparam, const int *index, double *out, char *msg)
{
    const flex_arm *arm = flex_ws_arm(ws);
    if (!arm || nparam < 0 || (nparam > 0 && (!index || !out))) return IDENT_EINVAL;
    int nm = flex_nmodes(ws);
    const double *lambda = flex_eigenvalues(ws);
    double dl[FLEX_MAX_COORDS];
    for (int j = 0; j < nparam; j++) {
        double p;
        if (flex_arm_param_value(arm, index[j], &p) != FLEX_OK) return ident_fail(msg, IDENT_EINVAL, "no parameter %d", index[j]);
        if (flex_eigen_sensitivity(ws, index[j], dl) != FLEX_OK)
            return ident_fail(msg, IDENT_EMODEL, "%s", flex_ws_errmsg(ws));
        /* f = sqrt(lambda): d ln f / d ln p = p dlambda / (2 lambda) */
        for (int m = 0; m < nm; m++) out[m + nm * j] = lambda[m] > 0 ? p * dl[m] / (2 * lambda[m]) : 0;
    }
    return IDENT_OK;
}

/* The information matrices (nf x nf) of every candidate, spread over threads: each share has
 * its own workspace; the first failing candidate in order is reported. */
typedef struct {
    const flex_arm *arm;
    int nf, n, threads, nblocks;
    const int *index;
    const double *deg;
    const unsigned *locks;
    char family;
    double noise, *info;
    int fail[IDENT_MAX_THREADS];       /* per block: first failing candidate, -1 none */
    ident_status st[IDENT_MAX_THREADS];
    char msg[IDENT_MAX_THREADS][IDENT_ERRLEN];
    /* the log-determinant step: trial = base + sign_out info[out] + info[c] for each c */
    const double *base;
    int out;
    const char *used;
    double *ld;
} design_job;

static void information_block(void *ctx, int t, int worker)
{
    (void)worker;
    design_job *job = ctx;
    int lo, hi, nf = job->nf, nj = flex_arm_njoints(job->arm);
    ident_share(job->n, job->nblocks, t, &lo, &hi);
    job->fail[t] = -1;
    job->st[t] = IDENT_OK;
    if (lo >= hi) return;
    flex_ws *ws = flex_ws_new(job->arm);
    if (!ws) {
        job->fail[t] = lo;
        job->st[t] = ident_fail(job->msg[t], IDENT_ENOMEM, "out of memory");
        return;
    }
    double g[FLEX_MAX_COORDS * IDENT_MAX_FREE];
    for (int c = lo; c < hi; c++) {
        double th[FLEX_MAX_JOINTS];
        for (int j = 0; j < nj; j++) th[j] = job->deg[(size_t)c * (size_t)nj + (size_t)j] * FLEX_DEG;
        double *mc = &job->info[(size_t)c * (size_t)(nf * nf)];
        memset(mc, 0, (size_t)(nf * nf) * sizeof *mc);
        ident_status st = IDENT_OK;
        if (flex_ws_set_locks(ws, job->locks ? job->locks[c] : 0) != FLEX_OK || flex_eval(ws, th, FLEX_WANT_SHAPES) != FLEX_OK)
            st = ident_fail(job->msg[t], IDENT_EMODEL, "candidate %d: %s", c + 1, flex_ws_errmsg(ws));
        else st = ident_log_sensitivities(ws, nf, job->index, g, job->msg[t]);
        if (st) {
            job->fail[t] = c;
            job->st[t] = st;
            break;
        }
        int nm = flex_nmodes(ws);
        const double *f = flex_freqs(ws);
        const flex_family *fam = flex_families(ws);
        for (int m = 0; m < nm; m++) {
            if (!(f[m] > 0) || (job->family && (char)fam[m] != job->family)) continue;
            for (int a = 0; a < nf; a++)
                for (int b = 0; b < nf; b++)
                    mc[a + nf * b] += g[m + nm * a] * g[m + nm * b] / (job->noise * job->noise);
        }
    }
    flex_ws_free(ws);
}

static ident_status candidate_information(design_job *job, char *msg)
{
    ident_run_blocks(job->threads, job->nblocks, information_block, job);
    for (int t = 0; t < job->nblocks; t++)
        if (job->fail[t] >= 0) {
            if (msg) snprintf(msg, IDENT_ERRLEN, "%s", job->msg[t]);
            return job->st[t];
        }
    return IDENT_OK;
}

/* log10 det of a symmetric positive semi-definite nf x nf matrix (-inf when singular), and
 * optionally its pseudo-inverse (over eigenvalues above 1e-12 of the largest). */
static double log10_det(int nf, const double *a, double *inverse)
{
    double w[IDENT_MAX_FREE * IDENT_MAX_FREE], s[IDENT_MAX_FREE], v[IDENT_MAX_FREE * IDENT_MAX_FREE];
    memcpy(w, a, (size_t)(nf * nf) * sizeof *w);
    ident_jacobi_svd(nf, nf, w, s, v);
    double ld = 0;
    for (int i = 0; i < nf; i++) ld += s[i] > 1e-12 * s[0] && s[0] > 0 ? log10(s[i]) : -INFINITY;
    if (inverse)
        for (int x = 0; x < nf; x++)
            for (int y = 0; y < nf; y++) {
                double c = 0;
                for (int i = 0; i < nf; i++)
                    if (s[i] > 1e-12 * s[0] && s[0] > 0) c += v[x + nf * i] * v[y + nf * i] / s[i];
                inverse[x + nf * y] = c;
            }
    return ld;
}

/* log10 det(base - info[out] + info[c]) (out < 0: nothing taken out) of every unused c. */
static void logdet_block(void *ctx, int t, int worker)
{
    (void)worker;
    design_job *job = ctx;
    int lo, hi, nn = job->nf * job->nf;
    ident_share(job->n, job->nblocks, t, &lo, &hi);
    double trial[IDENT_MAX_FREE * IDENT_MAX_FREE];
    for (int c = lo; c < hi; c++) {
        if (job->used[c]) continue;
        const double *ic = &job->info[(size_t)c * (size_t)nn];
        const double *io = job->out >= 0 ? &job->info[(size_t)job->out * (size_t)nn] : NULL;
        for (int i = 0; i < nn; i++) trial[i] = io ? job->base[i] - io[i] + ic[i] : job->base[i] + ic[i];
        job->ld[c] = log10_det(job->nf, trial, NULL);
    }
}

ident_status ident_design_threads(const flex_arm *arm, int nfree, const int *index, int ncand, const double *deg,
                                  const unsigned *locks, char family, double noise_rel, int count, int threads,
                                  int *chosen, char *msg)
{
    if (!arm || !index || !deg || !chosen || nfree < 1 || nfree > IDENT_MAX_FREE || ncand < 1) return IDENT_EINVAL;
    if (count < 1 || count > ncand) return ident_fail(msg, IDENT_EVALUE, "choose from 1 to %d of the %d candidates", ncand, ncand);
    if (!(noise_rel > 0)) return ident_fail(msg, IDENT_EVALUE, "the relative noise must be positive");
    int nf = nfree, nn = nf * nf;
    double *info = malloc((size_t)ncand * (size_t)nn * sizeof *info), *ld = malloc((size_t)ncand * sizeof *ld);
    char *used = calloc((size_t)ncand, 1);
    design_job *job = calloc(1, sizeof *job);
    if (!info || !used || !ld || !job) {
        free(info); free(used); free(ld); free(job);
        return ident_fail(msg, IDENT_ENOMEM, "out of memory");
    }
    *job = (design_job){ .arm = arm, .nf = nf, .n = ncand, .index = index, .deg = deg, .locks = locks, .family = family,
                         .noise = noise_rel, .info = info, .used = used, .ld = ld,
                         .threads = threads > 0 ? threads : ident_default_threads() };
    if (job->threads > IDENT_MAX_THREADS) job->threads = IDENT_MAX_THREADS;
    job->nblocks = ncand < 4 * job->threads ? ncand : 4 * job->threads;   /* a few per thread: load balance */
    if (job->nblocks > IDENT_MAX_THREADS) job->nblocks = IDENT_MAX_THREADS;
    ident_status st = candidate_information(job, msg);
    /* a small ridge lets the first picks (fewer modes than parameters) be compared */
    double ridge = 0;
    for (int c = 0; c < ncand; c++)
        for (int j = 0; j < nf; j++) ridge += info[(size_t)c * (size_t)nn + (size_t)(j + nf * j)];
    ridge = 1e-9 * ridge / ((double)ncand * nf) + 1e-300;
    double total[IDENT_MAX_FREE * IDENT_MAX_FREE];
    for (int i = 0; i < nn; i++) total[i] = 0;
    for (int j = 0; j < nf; j++) total[j + nf * j] = ridge;
    job->base = total;
    /* the determinants of every candidate in parallel; the choice then scans them in candidate
     * order, as a single loop would */
    for (int k = 0; k < count && !st; k++) {   /* greedy */
        int best = -1;
        double bd = -INFINITY;
        job->out = -1;
        ident_run_blocks(job->threads, job->nblocks, logdet_block, job);
        for (int c = 0; c < ncand; c++)
            if (!used[c] && ld[c] > bd) { bd = ld[c]; best = c; }
        chosen[k] = best;
        used[best] = 1;
        for (int i = 0; i < nn; i++) total[i] += info[(size_t)best * (size_t)nn + (size_t)i];
    }
    /* exchanges: swap a chosen configuration for a candidate while the determinant grows */
    double cur = st ? 0 : log10_det(nf, total, NULL);
    for (int pass = 0; pass < 100 && !st; pass++) {
        int improved = 0;
        for (int k = 0; k < count; k++) {
            int out = chosen[k], best = -1;
            double bd = cur;
            job->out = out;
            ident_run_blocks(job->threads, job->nblocks, logdet_block, job);
            for (int c = 0; c < ncand; c++)
                if (!used[c] && ld[c] > bd + 1e-9) { bd = ld[c]; best = c; }
            if (best < 0) continue;
            for (int i = 0; i < nn; i++)
                total[i] += info[(size_t)best * (size_t)nn + (size_t)i] - info[(size_t)out * (size_t)nn + (size_t)i];
            used[out] = 0;
            used[best] = 1;
            chosen[k] = best;
            cur = bd;
            improved = 1;
        }
        if (!improved) break;
    }
    free(info);
    free(used);
    free(ld);
    free(job);
    return st;
}

ident_status ident_design(const flex_arm *arm, int nfree, const int *index, int ncand, const double *deg,
                          const unsigned *locks, char family, double noise_rel, int count, int *chosen, char *msg)
{
    return ident_design_threads(arm, nfree, index, ncand, deg, locks, family, noise_rel, count, 1, chosen, msg);
}

ident_status ident_design_predict(const flex_arm *arm, int nfree, const int *index, int n, const double *deg,
                                  const unsigned *locks, char family, double noise_rel, double *rel_se,
                                  double *corr, double *log10_det_out, char *msg)
{
    if (!arm || !index || !deg || nfree < 1 || nfree > IDENT_MAX_FREE || n < 1) return IDENT_EINVAL;
    if (!(noise_rel > 0)) return ident_fail(msg, IDENT_EVALUE, "the relative noise must be positive");
    int nf = nfree, nn = nf * nf;
    double *info = malloc((size_t)n * (size_t)nn * sizeof *info);
    if (!info) return ident_fail(msg, IDENT_ENOMEM, "out of memory");
    design_job *job = calloc(1, sizeof *job);
    if (!job) { free(info); return ident_fail(msg, IDENT_ENOMEM, "out of memory"); }
    *job = (design_job){ .arm = arm, .nf = nf, .n = n, .index = index, .deg = deg, .locks = locks, .family = family,
                         .noise = noise_rel, .info = info, .threads = 1, .nblocks = 1 };
    ident_status st = candidate_information(job, msg);
    free(job);
    double total[IDENT_MAX_FREE * IDENT_MAX_FREE] = { 0 }, cov[IDENT_MAX_FREE * IDENT_MAX_FREE];
    for (int c = 0; !st && c < n; c++)
        for (int i = 0; i < nn; i++) total[i] += info[(size_t)c * (size_t)nn + (size_t)i];
    free(info);
    if (st) return st;
    double ld = log10_det(nf, total, cov);
    if (log10_det_out) *log10_det_out = ld;
    /* a parameter in a direction without information has no predicted error */
    double w[IDENT_MAX_FREE * IDENT_MAX_FREE], s[IDENT_MAX_FREE], v[IDENT_MAX_FREE * IDENT_MAX_FREE];
    memcpy(w, total, sizeof w);
    ident_jacobi_svd(nf, nf, w, s, v);
    for (int j = 0; j < nf; j++) {
        double lost = 0;
        for (int i = 0; i < nf; i++)
            if (!(s[i] > 1e-12 * s[0]) || !(s[0] > 0)) lost += v[j + nf * i] * v[j + nf * i];
        if (rel_se) rel_se[j] = lost > 1e-6 ? NAN : sqrt(cov[j + nf * j]);
    }
    for (int x = 0; corr && x < nf; x++)
        for (int y = 0; y < nf; y++) {
            double den = sqrt(cov[x + nf * x] * cov[y + nf * y]);
            corr[x + nf * y] = rel_se && isfinite(rel_se[x]) && isfinite(rel_se[y]) && den > 0 ? cov[x + nf * y] / den : NAN;
        }
    return IDENT_OK;
}
