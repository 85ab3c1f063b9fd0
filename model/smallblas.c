/* smallblas.c: the reduction's dense kernels for small blocks (docs/model.md, "Removing the
 * coordinates that carry no inertia"), as straight loops: on blocks of 3 to 10 coordinates
 * LAPACK spends more time in its per-call machinery (argument checks, lsame_, ilaenv_, dlamch_,
 * blocking decisions) than in arithmetic. The same operations as the LAPACK table of reduce.c,
 * which stays the reference and the path for larger blocks: pivoted Cholesky with dpstf2's
 * pivot rule and stopping test, Cholesky, triangular solves, the reduction to standard form,
 * and symmetric eigenvalues by cyclic Jacobi rotations up to JACOBI_MAX coordinates (accurate to
 * roundoff in the matrix norm; a block that does not converge is handed to LAPACK), LAPACK's
 * dsyev above. Column-major, lower triangles. */
#include "model_impl.h"

#include <float.h>
#include <math.h>
#include <string.h>

#define A(i, j) a[(i) + (j) * lda]
#define L(i, j) l[(i) + (j) * ldl]
#define B(i, j) b[(i) + (j) * ldb]

static void swap(double *x, double *y)
{
    double t = *x;
    *x = *y;
    *y = t;
}

/* dpstf2: P^T A P = L L^T, the pivot the largest remaining diagonal (the first of equal ones),
 * stopping where it falls to tol or below; the updates in dpstf2's order, so the pivots are
 * LAPACK's whenever they are not decided by the last bit. */
static int small_pstrf(int n, double *a, int lda, int *piv, int *rank, double tol, double *work)
{
    for (int i = 0; i < n; i++) piv[i] = i + 1;
    int pvt = 0;
    double ajj = A(0, 0);
    for (int i = 1; i < n; i++)
        if (A(i, i) > ajj) { pvt = i; ajj = A(i, i); }
    if (!(ajj > 0)) { *rank = 0; return 1; }
    double dstop = tol >= 0 ? tol : n * DBL_EPSILON * 0.5 * ajj;   /* dlamch('Epsilon') = eps/2 */
    double *dot = work, *left = work + n;
    for (int i = 0; i < n; i++) dot[i] = 0;
    for (int j = 0; j < n; j++) {
        for (int i = j; i < n; i++) {
            if (j > 0) dot[i] += A(i, j - 1) * A(i, j - 1);
            left[i] = A(i, i) - dot[i];
        }
        if (j > 0) {
            pvt = j;
            for (int i = j + 1; i < n; i++)
                if (left[i] > left[pvt]) pvt = i;
            ajj = left[pvt];
            if (ajj <= dstop || isnan(ajj)) {
                A(j, j) = ajj;
                *rank = j;
                return 1;
            }
        }
        if (j != pvt) {
            A(pvt, pvt) = A(j, j);
            for (int k = 0; k < j; k++) swap(&A(j, k), &A(pvt, k));
            for (int i = pvt + 1; i < n; i++) swap(&A(i, j), &A(i, pvt));
            for (int i = j + 1; i < pvt; i++) swap(&A(i, j), &A(pvt, i));
            swap(&dot[j], &dot[pvt]);
            int t = piv[pvt];
            piv[pvt] = piv[j];
            piv[j] = t;
        }
        ajj = sqrt(ajj);
        A(j, j) = ajj;
        for (int k = 0; k < j; k++) {   /* column j below the diagonal: dgemv, then dscal */
            double s = -A(j, k);
            for (int i = j + 1; i < n; i++) A(i, j) += s * A(i, k);
        }
        double inv = 1 / ajj;
        for (int i = j + 1; i < n; i++) A(i, j) *= inv;
    }
    *rank = n;
    return 0;
}

/* L^T X = B (L lower, n x n), nrhs columns in place; > 0 for a zero diagonal. */
static int small_trsm_lt(int n, int nrhs, const double *l, int ldl, double *b, int ldb)
{
    for (int i = 0; i < n; i++)
        if (L(i, i) == 0) return i + 1;
    for (int c = 0; c < nrhs; c++)
        for (int i = n - 1; i >= 0; i--) {
            double s = B(i, c);
            for (int k = i + 1; k < n; k++) s -= L(k, i) * B(k, c);
            B(i, c) = s / L(i, i);
        }
    return 0;
}

/* L X = B, forward. */
static void trsm_ln(int n, int nrhs, const double *l, int ldl, double *b, int ldb)
{
    for (int c = 0; c < nrhs; c++)
        for (int i = 0; i < n; i++) {
            double s = B(i, c);
            for (int k = 0; k < i; k++) s -= L(i, k) * B(k, c);
            B(i, c) = s / L(i, i);
        }
}

/* A = L L^T (lower, in place); > 0 when A is not positive definite (column that failed). */
static int small_potrf(int n, double *a, int lda)
{
    for (int j = 0; j < n; j++) {
        double d = A(j, j);
        for (int k = 0; k < j; k++) d -= A(j, k) * A(j, k);
        if (!(d > 0)) return j + 1;
        d = sqrt(d);
        A(j, j) = d;
        for (int i = j + 1; i < n; i++) {
            double s = A(i, j);
            for (int k = 0; k < j; k++) s -= A(i, k) * A(j, k);
            A(i, j) = s / d;
        }
    }
    return 0;
}

/* A X = B with the factor of small_potrf. */
static int small_potrs(int n, int nrhs, const double *l, int ldl, double *b, int ldb)
{
    trsm_ln(n, nrhs, l, ldl, b, ldb);
    return small_trsm_lt(n, nrhs, l, ldl, b, ldb);
}

/* A <- L^-1 A L^-T (dsygst, itype 1, lower; A symmetric, its lower triangle is used and the
 * whole of it returned). W = L^-1 A by forward substitution, then C = L^-1 W^T column by
 * column, where the rows above the diagonal are already known by symmetry. work: n x n. */
static int small_sygst(int n, double *a, int lda, const double *l, int ldl, double *work)
{
    double inv[FLEX_MAX_COORDS];
    for (int i = 0; i < n; i++) inv[i] = 1 / L(i, i);
    for (int j = 0; j < n; j++)   /* W = L^-1 A, A in full from its lower triangle */
        for (int i = 0; i < n; i++) {
            double s = i >= j ? A(i, j) : A(j, i);
            for (int k = 0; k < i; k++) s -= L(i, k) * work[k + n * j];
            work[i + n * j] = s * inv[i];
        }
    for (int j = 0; j < n; j++)   /* column j of C = L^-1 (row j of W) */
        for (int i = 0; i < n; i++) {
            if (i < j) { A(i, j) = A(j, i); continue; }
            double s = work[j + n * i];
            for (int k = 0; k < i; k++) s -= L(i, k) * A(k, j);
            A(i, j) = s * inv[i];
        }
    for (int j = 0; j < n; j++)   /* the upper triangle from the lower one: exactly symmetric */
        for (int i = j + 1; i < n; i++) A(j, i) = A(i, j);
    return 0;
}

/* Eigenvalues w (ascending) of the symmetric A (lower triangle used) and, with vectors, the
 * orthonormal eigenvectors into A's columns, by cyclic Jacobi rotations: each zeroes one
 * off-diagonal pair exactly; sweeps until the off-diagonal part is below roundoff of the
 * matrix. work: n x n + n. > 0 when 50 sweeps did not converge (the caller takes LAPACK). */
int flex_small_jacobi(int vectors, int n, double *a, int lda, double *w, double *work)
{
    double *d = work;   /* the rotated matrix, full */
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) d[i + n * j] = i >= j ? A(i, j) : A(j, i);
    if (vectors)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) A(i, j) = i == j;
    double norm2 = 0;
    for (int i = 0; i < n * n; i++) norm2 += d[i] * d[i];
    int converged = n < 2;
    for (int sweep = 0; sweep < 50 && !converged; sweep++) {
        double off = 0;
        for (int q = 1; q < n; q++)
            for (int p = 0; p < q; p++) off += d[p + n * q] * d[p + n * q];
        /* 2 off is the off-diagonal part's squared norm; below eps^2/100 of the whole it moves
         * no eigenvalue by more than roundoff */
        if (!(2 * off > 1e-2 * DBL_EPSILON * DBL_EPSILON * norm2)) { converged = 1; break; }
        for (int p = 0; p < n - 1; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = d[p + n * q];
                if (apq == 0) continue;
                double app = d[p + n * p], aqq = d[q + n * q];
                /* after a few sweeps, a pair below the last bit of both diagonals is zero */
                if (sweep > 2 && fabs(app) + 100 * fabs(apq) == fabs(app) && fabs(aqq) + 100 * fabs(apq) == fabs(aqq)) {
                    d[p + n * q] = d[q + n * p] = 0;
                    continue;
                }
                double theta = (aqq - app) / (2 * apq);
                /* t = tan of the rotation angle, the smaller root of t^2 + 2 theta t - 1 = 0 */
                double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
                if (!isfinite(theta * theta)) t = 1 / (2 * theta);   /* theta^2 overflows: t ~ 1/(2 theta) */
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int r = 0; r < n; r++) {   /* rows and columns p and q, kept symmetric */
                    if (r == p || r == q) continue;
                    double drp = d[r + n * p], drq = d[r + n * q];
                    d[r + n * p] = d[p + n * r] = c * drp - s * drq;
                    d[r + n * q] = d[q + n * r] = s * drp + c * drq;
                }
                d[p + n * p] = app - t * apq;   /* exact forms: the pair is zeroed */
                d[q + n * q] = aqq + t * apq;
                d[p + n * q] = d[q + n * p] = 0;
                if (vectors)
                    for (int r = 0; r < n; r++) {
                        double vrp = A(r, p), vrq = A(r, q);
                        A(r, p) = c * vrp - s * vrq;
                        A(r, q) = s * vrp + c * vrq;
                    }
            }
    }
    if (!converged) return 1;
    double *col = work + n * n;
    for (int i = 0; i < n; i++) w[i] = d[i + n * i];
    for (int i = 1; i < n; i++) {   /* ascending, vectors along (insertion: n is small) */
        double wi = w[i];
        int k = i;
        if (vectors)
            for (int r = 0; r < n; r++) col[r] = A(r, i);
        while (k > 0 && w[k - 1] > wi) {
            w[k] = w[k - 1];
            if (vectors)
                for (int r = 0; r < n; r++) A(r, k) = A(r, k - 1);
            k--;
        }
        w[k] = wi;
        if (vectors)
            for (int r = 0; r < n; r++) A(r, k) = col[r];
    }
    return 0;
}

/* Jacobi's sweeps cost n^3 each: beyond a few coordinates LAPACK's tridiagonal QR is faster
 * (bench/bench_model.c prints both); the pencil's other kernels stay loops up to FLEX_SMALL_BLOCK. */
enum { JACOBI_MAX = 5 };

static int small_syev(int vectors, int n, double *a, int lda, double *w, double *work)
{
    if (n > JACOBI_MAX) return flex_linalg_lapack.syev(vectors, n, a, lda, w, work);
    return flex_small_jacobi(vectors, n, a, lda, w, work);
}

const flex_linalg flex_linalg_small = {
    "small", small_pstrf, small_trsm_lt, small_potrf, small_potrs, small_sygst, small_syev
};
