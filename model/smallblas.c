/* smallblas.c: the reduction's dense kernels for small blocks (docs/model.md, "Removing the
 * coordinates that carry no inertia"), as straight loops: on blocks of 3 to 10 coordinates
 * LAPACK spends more time in its per-call machinery (argument checks, lsame_, ilaenv_, dlamch_,
 * blocking decisions) than in arithmetic. The same operations as the LAPACK table of reduce.c,
 * which stays the reference and the path for larger blocks: pivoted Cholesky with dpstf2's
 * pivot rule and stopping test, Cholesky, triangular solves, the reduction to standard form,
 * and symmetric eigenvalues by tridiagonal reduction and implicit QR steps (accurate to roundoff
 * in the matrix norm; a block that does not converge is handed to LAPACK). Column-major, lower
 * triangles. */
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
 * orthonormal eigenvectors into A's columns: Householder reflections to tridiagonal form, then
 * implicit QR steps with Wilkinson's shift, each a chase of Givens rotations down the unreduced
 * part (Golub and Van Loan, "Matrix Computations", sections 8.3.1 and 8.3.2); backward stable,
 * so the eigenvalues are exact to roundoff in the matrix norm, as LAPACK's dsyev. work:
 * n x n + 2 n. > 0 when the steps do not converge (the caller then takes LAPACK). */
/* sqrt(x^2 + y^2) without libm's hypot (which guards against overflow at a cost per call) for
 * the magnitudes that cannot overflow when squared */
static double norm2(double x, double y)
{
    double ax = fabs(x), ay = fabs(y);
    return ax < 1e150 && ay < 1e150 ? sqrt(x * x + y * y) : hypot(x, y);
}

int flex_small_eigen(int vectors, int n, double *a, int lda, double *w, double *work)
{
    double *t = work, *e = work + n * n, *col = e + n;   /* t: the matrix in full, then Q */
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) t[i + n * j] = i >= j ? A(i, j) : A(j, i);
    if (vectors)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) A(i, j) = i == j;
    /* T = H_{n-3} .. H_0 A H_0 .. H_{n-3}; each H = I - beta v v^T zeroes a column below the
     * subdiagonal; Q = H_0 .. H_{n-3} accumulates in A's columns */
    for (int k = 0; k + 2 < n; k++) {
        double *x = &t[(k + 1) + n * k], sigma = 0;
        int m = n - k - 1;
        for (int i = 1; i < m; i++) sigma += x[i] * x[i];
        if (sigma == 0) continue;   /* already tridiagonal in this column */
        double alpha = -copysign(sqrt(x[0] * x[0] + sigma), x[0]);
        double v[FLEX_MAX_COORDS], p[FLEX_MAX_COORDS];
        v[0] = x[0] - alpha;
        for (int i = 1; i < m; i++) v[i] = x[i];
        double beta = 2 / (v[0] * v[0] + sigma), vp = 0;
        double *b = &t[(k + 1) + n * (k + 1)];   /* the trailing m x m block */
        for (int i = 0; i < m; i++) {
            double s = 0;
            for (int l = 0; l < m; l++) s += b[i + n * l] * v[l];
            p[i] = beta * s;
            vp += v[i] * p[i];
        }
        double half = 0.5 * beta * vp;
        for (int i = 0; i < m; i++) p[i] -= half * v[i];   /* w = p - (beta/2)(v.p) v */
        for (int j = 0; j < m; j++)
            for (int i = 0; i < m; i++) b[i + n * j] -= v[i] * p[j] + p[i] * v[j];
        x[0] = alpha;
        for (int i = 1; i < m; i++) x[i] = 0;
        if (vectors)
            for (int r = 0; r < n; r++) {   /* Q[:, k+1..] -= beta (Q[:, k+1..] v) v^T */
                double s = 0;
                for (int l = 0; l < m; l++) s += A(r, k + 1 + l) * v[l];
                s *= beta;
                for (int l = 0; l < m; l++) A(r, k + 1 + l) -= s * v[l];
            }
    }
    for (int i = 0; i < n; i++) w[i] = t[i + n * i];
    for (int i = 0; i + 1 < n; i++) e[i] = t[(i + 1) + n * i];
    /* QR steps on the unreduced block [p, q] at the bottom, until every off-diagonal is below
     * roundoff of its two diagonals */
    int q = n - 1, steps = 0;
    while (q > 0) {
        if (fabs(e[q - 1]) <= DBL_EPSILON * (fabs(w[q - 1]) + fabs(w[q])) || fabs(e[q - 1]) < DBL_MIN) {
            e[q - 1] = 0;
            q--;
            continue;
        }
        if (++steps > 30 * n) return 1;
        int p = q - 1;
        while (p > 0 && !(fabs(e[p - 1]) <= DBL_EPSILON * (fabs(w[p - 1]) + fabs(w[p])) || fabs(e[p - 1]) < DBL_MIN)) p--;
        /* Wilkinson's shift: the eigenvalue of the trailing 2 x 2 nearer its last diagonal */
        double delta = 0.5 * (w[q - 1] - w[q]), bq = e[q - 1];
        double mu = w[q] - bq * bq / (delta + copysign(norm2(delta, bq), delta == 0 ? 1 : delta));
        double x = w[p] - mu, z = e[p];
        for (int k = p; k < q; k++) {
            /* G = [c s; -s c] in the plane (k, k+1): its first column along (x, z), then it
             * zeroes the bulge z at (k-1, k+1) */
            double r = norm2(x, z), c = r > 0 ? x / r : 1, s = r > 0 ? -z / r : 0;
            if (k > p) e[k - 1] = r;
            double ak = w[k], bk = e[k], ck = w[k + 1];
            w[k] = c * c * ak - 2 * c * s * bk + s * s * ck;
            w[k + 1] = s * s * ak + 2 * c * s * bk + c * c * ck;
            e[k] = c * s * (ak - ck) + (c * c - s * s) * bk;
            if (k + 1 < q) {
                z = -s * e[k + 1];
                e[k + 1] *= c;
                x = e[k];
            }
            if (vectors)
                for (int r2 = 0; r2 < n; r2++) {
                    double vk = A(r2, k), vk1 = A(r2, k + 1);
                    A(r2, k) = c * vk - s * vk1;
                    A(r2, k + 1) = s * vk + c * vk1;
                }
        }
    }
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

const flex_linalg flex_linalg_small = {
    "small", small_pstrf, small_trsm_lt, small_potrf, small_potrs, small_sygst, flex_small_eigen
};
