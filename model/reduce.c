/* reduce.c: one block's reduction on plain matrices (docs/model.md, "Removing the coordinates
 * that carry no inertia"): a pivoted Cholesky factorization of M gives its rank and a basis of
 * its null space; those directions are condensed by a Schur complement of K (static
 * condensation; the paper's substitutions are the special case), and the reduced
 * symmetric-definite eigenproblem reuses the Cholesky factor. The dense kernels come from a
 * table: LAPACK's (here, the reference) or the small-block loops of smallblas.c, which blocks up
 * to FLEX_SMALL_BLOCK coordinates take. */
#include "model_impl.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

/* LAPACK's error handler. Reference LAPACK's XERBLA prints a message and stops the program,
 * which a library must never do; defining it here (beside the calls, so that every link that
 * needs LAPACK takes it) also keeps the Fortran runtime out of the link: it is the only piece of
 * LAPACK used here that needs Fortran I/O. An illegal argument is a programmer error that
 * LAPACKE checks first; the routine then returns INFO < 0, reported as FLEX_ELAPACK. */
void xerbla_(const char *name, const int *info, size_t name_len);
void xerbla_(const char *name, const int *info, size_t name_len)
{
    (void)name;
    (void)info;
    (void)name_len;
}

/* pivots share the int scratch */
_Static_assert(sizeof(lapack_int) == sizeof(int), "LAPACK with 32-bit integers");

static lapack_int lwork_of(int nb) { return 64 * (lapack_int)nb + 64; }

/* the scratch layout: 12 nb x nb matrices, two vectors, the kernels' work; ord, piv, perm */
size_t flex_reduce_doubles(int nb) { return 12 * (size_t)nb * (size_t)nb + 2 * (size_t)nb + (size_t)lwork_of(nb); }
size_t flex_reduce_ints(int nb) { return 3 * (size_t)nb; }

/* ---------------------------------------------------------------- the LAPACK table */

static int lapack_pstrf(int n, double *a, int lda, int *piv, int *rank, double tol, double *work)
{
    return LAPACKE_dpstrf_work(LAPACK_COL_MAJOR, 'L', n, a, lda, piv, rank, tol, work);
}

static int lapack_trsm_lt(int n, int nrhs, const double *l, int ldl, double *b, int ldb)
{
    return LAPACKE_dtrtrs_work(LAPACK_COL_MAJOR, 'L', 'T', 'N', n, nrhs, l, ldl, b, ldb);
}

static int lapack_potrf(int n, double *a, int lda) { return LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', n, a, lda); }

static int lapack_potrs(int n, int nrhs, const double *l, int ldl, double *b, int ldb)
{
    return LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', n, nrhs, l, ldl, b, ldb);
}

static int lapack_sygst(int n, double *a, int lda, const double *l, int ldl, double *work)
{
    (void)work;
    return LAPACKE_dsygst_work(LAPACK_COL_MAJOR, 1, 'L', n, a, lda, l, ldl);
}

static int lapack_syev(int vectors, int n, double *a, int lda, double *w, double *work)
{
    return LAPACKE_dsyev_work(LAPACK_COL_MAJOR, vectors ? 'V' : 'N', 'L', n, a, lda, w, work, lwork_of(n));
}

const flex_linalg flex_linalg_lapack = {
    "LAPACK", lapack_pstrf, lapack_trsm_lt, lapack_potrf, lapack_potrs, lapack_sygst, lapack_syev
};

/* ---------------------------------------------------------------- the reduction */

static flex_status kernel_check(const flex_linalg *la, int info, const char *routine, char *msg)
{
    if (info == 0) return FLEX_OK;
    return flex_fail(msg, FLEX_ELAPACK, "%s %s failed (info %d)", la->name, routine, info);
}

/* Y = Kcc^+ Kca (nc x r) in place: Cholesky when Kcc is positive definite (the usual case),
 * otherwise a pseudo-inverse from its eigen-decomposition (a massless mechanism, or gravity).
 * f, vy: nc x nc and nc x r scratch; d: nc. */
static flex_status solve_condensed(const flex_linalg *la, const double *kcc, int nc, double *y, int r, double *f,
                                   double *vy, double *d, double *work, char *msg)
{
    memcpy(f, kcc, (size_t)nc * (size_t)nc * sizeof *f);
    if (la->potrf(nc, f, nc) == 0) return kernel_check(la, la->potrs(nc, r, f, nc, y, nc), "dpotrs", msg);
    memcpy(f, kcc, (size_t)nc * (size_t)nc * sizeof *f);
    flex_status st = kernel_check(la, la->syev(1, nc, f, nc, d, work), "dsyev (condensation)", msg);
    if (st) return st;
    double dmax = 0;
    for (int i = 0; i < nc; i++) dmax = fmax(dmax, fabs(d[i]));
    for (int j = 0; j < r; j++)   /* V^T y, scaled by D^+ */
        for (int i = 0; i < nc; i++) {
            double s = 0;
            for (int l = 0; l < nc; l++) s += f[l + i * nc] * y[l + j * nc];
            vy[i + nc * j] = fabs(d[i]) > 1e-12 * dmax ? s / d[i] : 0;
        }
    for (int j = 0; j < r; j++)
        for (int i = 0; i < nc; i++) {
            double s = 0;
            for (int l = 0; l < nc; l++) s += f[i + l * nc] * vy[l + j * nc];
            y[i + nc * j] = s;
        }
    return FLEX_OK;
}

flex_status flex_reduce(int nb, const double *m, const double *k, const int *cls, double mtol,
                        int want_vectors, int want_model, int *r_out, double *lambda, int *kept_class,
                        double *vec, double *ma, double *kc, double *t, double *scratch,
                        int *iscratch, char *msg)
{
    /* the loops where they are faster; LAPACK above, and wherever the loops give up (QR steps
     * that do not converge), so the result never depends on them failing */
    if (nb <= FLEX_SMALL_BLOCK) {
        flex_status st = flex_reduce_with(&flex_linalg_small, nb, m, k, cls, mtol, want_vectors, want_model, r_out,
                                          lambda, kept_class, vec, ma, kc, t, scratch, iscratch, msg);
        if (st != FLEX_ELAPACK) return st;
        msg[0] = '\0';
    }
    return flex_reduce_with(&flex_linalg_lapack, nb, m, k, cls, mtol, want_vectors, want_model, r_out, lambda,
                            kept_class, vec, ma, kc, t, scratch, iscratch, msg);
}

flex_status flex_reduce_with(const flex_linalg *la, int nb, const double *m, const double *k, const int *cls,
                             double mtol, int want_vectors, int want_model, int *r_out, double *lambda,
                             int *kept_class, double *vec, double *ma, double *kc, double *t, double *scratch,
                             int *iscratch, char *msg)
{
    size_t nn = (size_t)nb * (size_t)nb;
    double *mu = scratch, *q = mu + nn, *x = q + nn, *kt = x + nn, *y = kt + nn, *kcc = y + nn;
    double *tl = kcc + nn, *ev = tl + nn, *f = ev + nn, *vy = f + nn, *kcl = vy + nn;
    double *w = kcl + 2 * nn, *d = w + nb, *work = d + nb;
    int *ord = iscratch, *perm = ord + nb, *piv = perm + nb;
    int nu = 0, nz = 0;
    *r_out = 0;
    *kept_class = 0;
    /* massive coordinates first (U), structurally massless (Z) at the end */
    for (int i = 0; i < nb; i++)
        if (m[i + nb * i] > mtol) ord[nu++] = i;
    for (int i = 0; i < nb; i++)
        if (!(m[i + nb * i] > mtol)) ord[nu + nz++] = i;
    if (nu == 0) return FLEX_OK;

    /* pivoted Cholesky of M_UU: rank r, pivots reorder U into kept (A) and dependent (B) */
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < nu; i++) mu[i + nu * j] = m[ord[i] + nb * ord[j]];
    int rank = 0, info = la->pstrf(nu, mu, nu, piv, &rank, mtol, work);
    if (info < 0) return kernel_check(la, info, "dpstrf", msg);
    int r = rank, nbb = nu - r, nc = nu - r + nz;
    for (int i = 0; i < nu; i++) perm[i] = ord[piv[i] - 1];
    memcpy(ord, perm, (size_t)nu * sizeof *ord);
    /* from here ord = [A (r) | B | Z], and mu holds L11 (r x r) and L21 below it */

    int kcls = 0;
    for (int i = 0; i < r; i++) kcls |= cls[ord[i]];
    *kept_class = kcls;
    int need_vectors = want_vectors || want_model || kcls == CLASS_MIXED;

    /* Q = [I -X 0; 0 I 0; 0 0 I] with X = L11^-T L21^T: q = Q [a; c] makes M block-diagonal
     * with c carrying no inertia (the paper's substitutions, eqs 20 and 23, in general). Q itself
     * is needed only for the map back to block coordinates, i.e. when vectors are */
    if (need_vectors) {
        memset(q, 0, nn * sizeof *q);
        for (int i = 0; i < nb; i++) q[i + nb * i] = 1;
    }
    if (nbb > 0) {
        for (int j = 0; j < nbb; j++)
            for (int i = 0; i < r; i++) x[i + r * j] = mu[(r + j) + nu * i];
        flex_status st = kernel_check(la, la->trsm_lt(r, nbb, mu, nu, x, r), "dtrtrs", msg);
        if (st) return st;
        for (int j = 0; need_vectors && j < nbb; j++)
            for (int i = 0; i < r; i++) q[i + nb * (r + j)] = -x[i + r * j];
    }
    /* Kt = Q^T K Q, using Q's shape: only the B columns and rows change */
    for (int j = 0; j < nb; j++)
        for (int i = 0; i < nb; i++) kt[i + nb * j] = k[ord[i] + nb * ord[j]];
    for (int b = 0; b < nbb; b++)          /* columns: K[:,B] - K[:,A] X */
        for (int i = 0; i < nb; i++) {
            double s = 0;
            for (int l = 0; l < r; l++) s += kt[i + nb * l] * x[l + r * b];
            kt[i + nb * (r + b)] -= s;
        }
    for (int j = 0; j < nb; j++)           /* rows: (KQ)[B,:] - X^T (KQ)[A,:] */
        for (int b = 0; b < nbb; b++) {
            double s = 0;
            for (int l = 0; l < r; l++) s += x[l + r * b] * kt[l + nb * j];
            kt[(r + b) + nb * j] -= s;
        }

    /* condense c: Kc = Kaa - Kac Kcc^+ Kca, map T = Q [I; -Kcc^+ Kca] */
    for (int j = 0; j < r; j++)
        for (int i = 0; i < r; i++) kcl[i + r * j] = kt[i + nb * j];
    for (int j = 0; j < r; j++)
        for (int i = 0; i < nc; i++) y[i + nc * j] = kt[(r + i) + nb * j];
    if (nc > 0) {
        for (int j = 0; j < nc; j++)
            for (int i = 0; i < nc; i++) kcc[i + nc * j] = kt[(r + i) + nb * (r + j)];
        flex_status st = solve_condensed(la, kcc, nc, y, r, f, vy, d, work, msg);
        if (st) return st;
        for (int j = 0; j < r; j++)
            for (int i = 0; i < r; i++) {
                double s = 0;
                for (int l = 0; l < nc; l++) s += kt[i + nb * (r + l)] * y[l + nc * j];
                kcl[i + r * j] -= s;
            }
    }
    if (need_vectors)
        for (int j = 0; j < r; j++)
            for (int i = 0; i < nb; i++) {
                double s = q[i + nb * j];
                for (int l = 0; l < nc; l++) s -= q[i + nb * (r + l)] * y[l + nc * j];
                tl[i + nb * j] = s;
            }

    if (want_model)
        for (int j = 0; j < r; j++) {
            for (int i = 0; i < r; i++) {
                kc[i + r * j] = kcl[i + r * j];
                ma[i + r * j] = m[ord[i] + nb * ord[j]];
            }
            for (int i = 0; i < nb; i++) t[ord[i] + nb * j] = tl[i + nb * j];
        }

    /* Kc a = lambda L11 L11^T a  ->  standard form with L11 from the pivoted Cholesky */
    memcpy(ev, kcl, (size_t)r * (size_t)r * sizeof *ev);
    flex_status st = kernel_check(la, la->sygst(r, ev, r, mu, nu, work), "dsygst", msg);
    if (st) return st;
    st = kernel_check(la, la->syev(need_vectors, r, ev, r, w, work), "dsyev", msg);
    if (st) return st;
    if (need_vectors) {   /* a = L11^-T y: mass-normalized */
        st = kernel_check(la, la->trsm_lt(r, r, mu, nu, ev, r), "dtrtrs", msg);
        if (st) return st;
    }
    for (int mode = 0; mode < r; mode++) {
        lambda[mode] = w[mode];
        if (!need_vectors) continue;
        for (int i = 0; i < nb; i++) {
            double s = 0;
            for (int l = 0; l < r; l++) s += tl[i + nb * l] * ev[l + r * mode];
            vec[ord[i] + nb * mode] = s;
        }
    }
    *r_out = r;
    return FLEX_OK;
}
