/* test_reduce.c: the reduction of one block (model/reduce.c) on plain matrices, against
 * independent routes: the generalized eigenproblem solved directly by LAPACK (dsygv) when M is
 * definite; when M is singular, the full pencil itself (a condensed mode satisfies
 * K phi = lambda M phi exactly, since its massless part is in static balance), mass
 * normalization, the reduced model against T^T M T and T^T K T; random and hand-made matrices,
 * rank-deficient and structurally massless ones; deterministic bits. The small-block kernels
 * (model/smallblas.c) against LAPACK's, kernel by kernel and through the whole reduction, on
 * random definite and rank-deficient matrices, to 1e-12 relative. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "model_impl.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { NMAX = 12 };

static uint64_t rng = 88172645463325252ULL;
static double uniform(void)   /* xorshift64: reproducible matrices */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

/* a = b c^T + shift I (n x n, b and c n x k), symmetric positive semi-definite when b = c. */
static void gram(int n, int k, const double *b, double shift, double *a)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = i == j ? shift : 0;
            for (int l = 0; l < k; l++) s += b[i + n * l] * b[j + n * l];
            a[i + n * j] = s;
        }
}

static void random_matrix(int n, int k, double *b)
{
    for (int i = 0; i < n * k; i++) b[i] = 2 * uniform() - 1;
}

typedef struct {
    int r, kept_class;
    double lambda[NMAX], vec[NMAX * NMAX], ma[NMAX * NMAX], kc[NMAX * NMAX], t[NMAX * NMAX];
} reduced;

static flex_status reduce(int n, const double *m, const double *k, const int *cls, int vectors, reduced *out)
{
    static double scratch[1 << 16];
    static int iscratch[1 << 10];
    char msg[FLEX_ERRLEN];
    assert_true(flex_reduce_doubles(n) <= sizeof scratch / sizeof scratch[0]);
    memset(out, 0, sizeof *out);
    double mmax = 0;
    for (int i = 0; i < n; i++) mmax = fmax(mmax, m[i + n * i]);
    return flex_reduce(n, m, k, cls, 1e-10 * mmax, vectors, vectors, &out->r, out->lambda, &out->kept_class, out->vec,
                       out->ma, out->kc, out->t, scratch, iscratch, msg);
}

/* |K phi - lambda M phi| relative to |K phi| + |lambda M phi|, and phi^T M phi - 1. */
static void check_pencil(int n, const double *m, const double *k, const reduced *red, double tol)
{
    for (int mode = 0; mode < red->r; mode++) {
        const double *phi = &red->vec[n * mode];
        double res = 0, scale = 0, norm = 0;
        for (int i = 0; i < n; i++) {
            double kp = 0, mp = 0;
            for (int j = 0; j < n; j++) {
                kp += k[i + n * j] * phi[j];
                mp += m[i + n * j] * phi[j];
            }
            res += (kp - red->lambda[mode] * mp) * (kp - red->lambda[mode] * mp);
            scale += kp * kp + red->lambda[mode] * red->lambda[mode] * mp * mp;
            norm += phi[i] * mp;
        }
        EXPECT(sqrt(res) <= tol * sqrt(scale) + 1e-300, "mode %d: |K phi - lambda M phi| = %.3g of %.3g", mode,
               sqrt(res), sqrt(scale));
        EXPECT(fabs(norm - 1) <= tol, "mode %d: phi^T M phi = %.15g", mode, norm);
    }
}

/* The reduced model is the projection of the pencil: Ma = T^T M T, Kc = T^T K T. */
static void check_projection(int n, const double *m, const double *k, const reduced *red, double tol)
{
    int r = red->r;
    for (int a = 0; a < r; a++)
        for (int b = 0; b < r; b++) {
            double pm = 0, pk = 0, sm = 0, sk = 0;
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    double ti = red->t[i + n * a], tj = red->t[j + n * b];
                    pm += ti * m[i + n * j] * tj;
                    pk += ti * k[i + n * j] * tj;
                    sm += fabs(ti * m[i + n * j] * tj);
                    sk += fabs(ti * k[i + n * j] * tj);
                }
            EXPECT(fabs(pm - red->ma[a + r * b]) <= tol * sm + 1e-300, "Ma[%d,%d] %.15g, T^T M T %.15g", a, b,
                   red->ma[a + r * b], pm);
            EXPECT(fabs(pk - red->kc[a + r * b]) <= tol * sk + 1e-300, "Kc[%d,%d] %.15g, T^T K T %.15g", a, b,
                   red->kc[a + r * b], pk);
        }
}

static void test_definite_against_dsygv(void **state)
{
    (void)state;
    int cls[NMAX];
    for (int i = 0; i < NMAX; i++) cls[i] = CLASS_T;
    for (int trial = 0; trial < 40; trial++) {
        int n = 1 + trial % NMAX;
        double b[NMAX * NMAX], m[NMAX * NMAX], k[NMAX * NMAX], a[NMAX * NMAX], bm[NMAX * NMAX], w[NMAX];
        random_matrix(n, n, b);
        gram(n, n, b, 0.1, m);
        random_matrix(n, n, b);
        gram(n, n, b, 0.01, k);
        set_ctx("definite, n = %d, trial %d", n, trial);
        reduced red;
        EXPECT(reduce(n, m, k, cls, 1, &red) == FLEX_OK, "flex_reduce failed");
        EXPECT(red.r == n, "kept %d of %d", red.r, n);
        memcpy(a, k, sizeof a);
        memcpy(bm, m, sizeof bm);
        EXPECT(LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'N', 'L', n, a, n, bm, n, w) == 0, "dsygv failed");
        double lmax = fabs(w[n - 1]);
        for (int i = 0; i < n; i++)   /* both ascending */
            EXPECT(fabs(red.lambda[i] - w[i]) <= 1e-12 * lmax, "lambda[%d] %.17g, dsygv %.17g", i, red.lambda[i], w[i]);
        check_pencil(n, m, k, &red, 1e-10);
        check_projection(n, m, k, &red, 1e-12);
        end_test();
    }
}

static void test_rank_deficient(void **state)
{
    (void)state;
    int cls[NMAX];
    for (int i = 0; i < NMAX; i++) cls[i] = CLASS_R;
    for (int trial = 0; trial < 40; trial++) {
        int n = 2 + trial % (NMAX - 1), rank = 1 + trial % (n - 1);
        double b[NMAX * NMAX], m[NMAX * NMAX], k[NMAX * NMAX];
        random_matrix(n, rank, b);
        gram(n, rank, b, 0, m);          /* M = B B^T: n - rank directions without inertia */
        random_matrix(n, n, b);
        gram(n, n, b, 0.05, k);
        set_ctx("rank %d of %d, trial %d", rank, n, trial);
        reduced red;
        EXPECT(reduce(n, m, k, cls, 1, &red) == FLEX_OK, "flex_reduce failed");
        EXPECT(red.r == rank, "kept %d, the rank of M is %d", red.r, rank);
        EXPECT(red.kept_class == CLASS_R, "kept class %d", red.kept_class);
        for (int i = 1; i < red.r; i++) EXPECT(red.lambda[i - 1] <= red.lambda[i], "not ascending at %d", i);
        check_pencil(n, m, k, &red, 1e-8);
        check_projection(n, m, k, &red, 1e-10);
        end_test();
    }
}

/* A two-mass chain with a massless middle node: masses m1, m3 on springs k1 (ground-1), k2 (1-2),
 * k3 (2-3), node 2 massless. Condensing node 2 puts k2 and k3 in series: the closed form. */
static void test_massless_node_closed_form(void **state)
{
    (void)state;
    double m1 = 2, m3 = 0.5, k1 = 3, k2 = 5, k3 = 7;
    double m[9] = { m1, 0, 0, 0, 0, 0, 0, 0, m3 };
    double k[9] = { k1 + k2, -k2, 0, -k2, k2 + k3, -k3, 0, -k3, k3 };
    int cls[3] = { CLASS_T, CLASS_T, CLASS_T };
    reduced red;
    set_ctx("massless middle node");
    assert_int_equal(reduce(3, m, k, cls, 1, &red), FLEX_OK);
    assert_int_equal(red.r, 2);
    double ks = k2 * k3 / (k2 + k3);   /* series spring */
    /* det([k1 + ks - l m1, -ks; -ks, ks - l m3]) = 0 */
    double a = m1 * m3, bq = -((k1 + ks) * m3 + ks * m1), c = (k1 + ks) * ks - ks * ks;
    double disc = sqrt(bq * bq - 4 * a * c), l0 = (-bq - disc) / (2 * a), l1 = (-bq + disc) / (2 * a);
    EXPECT(fabs(red.lambda[0] - l0) <= 1e-14 * l1, "lambda0 %.17g, closed form %.17g", red.lambda[0], l0);
    EXPECT(fabs(red.lambda[1] - l1) <= 1e-14 * l1, "lambda1 %.17g, closed form %.17g", red.lambda[1], l1);
    check_pencil(3, m, k, &red, 1e-12);
    end_test();
}

/* Mixed classes force vectors (the family needs the energy split) even when none are wanted;
 * pure ones do not. Two calls give the same bits. */
static void test_classes_and_determinism(void **state)
{
    (void)state;
    int n = 6;
    double b[NMAX * NMAX], m[NMAX * NMAX], k[NMAX * NMAX];
    random_matrix(n, n, b);
    gram(n, n, b, 0.1, m);
    random_matrix(n, n, b);
    gram(n, n, b, 0.1, k);
    int pure[6] = { CLASS_T, CLASS_T, CLASS_T, CLASS_T, CLASS_T, CLASS_T };
    int mixed[6] = { CLASS_T, CLASS_R, CLASS_T, CLASS_T, CLASS_T, CLASS_T };
    reduced a, c;
    set_ctx("classes");
    assert_int_equal(reduce(n, m, k, mixed, 0, &a), FLEX_OK);
    EXPECT(a.kept_class == CLASS_MIXED, "kept class %d", a.kept_class);
    check_pencil(n, m, k, &a, 1e-10);   /* vectors were computed */
    assert_int_equal(reduce(n, m, k, pure, 0, &c), FLEX_OK);
    EXPECT(c.kept_class == CLASS_T, "kept class %d", c.kept_class);
    double zero = 0;
    for (int i = 0; i < n * n; i++) zero += fabs(c.vec[i]);
    EXPECT(zero == 0, "vectors computed for a pure block without being asked");
    /* with and without vectors LAPACK takes different paths: the same eigenvalues to roundoff */
    for (int i = 0; i < n; i++)
        EXPECT(fabs(a.lambda[i] - c.lambda[i]) <= 1e-13 * fabs(c.lambda[n - 1]), "lambda[%d] %.17g / %.17g", i, a.lambda[i],
               c.lambda[i]);
    reduced again;
    assert_int_equal(reduce(n, m, k, mixed, 0, &again), FLEX_OK);
    EXPECT(memcmp(a.lambda, again.lambda, sizeof a.lambda) == 0, "eigenvalues differ between two calls");
    EXPECT(memcmp(a.vec, again.vec, sizeof a.vec) == 0, "vectors differ between two calls");
    end_test();
}

static void test_all_massless(void **state)
{
    (void)state;
    double m[4] = { 0, 0, 0, 0 }, k[4] = { 1, 0, 0, 1 };
    int cls[2] = { CLASS_T, CLASS_T };
    reduced red;
    assert_int_equal(reduce(2, m, k, cls, 1, &red), FLEX_OK);
    assert_int_equal(red.r, 0);
}

/* ---------------------------------------------------------------- small-block kernels */

static double max_abs(int n, const double *a)
{
    double m = 0;
    for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i]));
    return m;
}

/* A random symmetric positive semi-definite n x n of the given rank, scaled by 10^(+-3). */
static void random_psd(int n, int rank, double *a)
{
    double b[NMAX * NMAX];
    random_matrix(n, rank, b);
    gram(n, rank, b, rank == n ? 0.05 : 0, a);
    double scale = pow(10, 6 * uniform() - 3);
    for (int i = 0; i < n * n; i++) a[i] *= scale;
}

static void test_kernel_pstrf(void **state)
{
    (void)state;
    for (int trial = 0; trial < 200; trial++) {
        int n = 1 + trial % NMAX, rank = trial % 3 == 0 || n == 1 ? n : 1 + trial % (n - 1);
        double a[NMAX * NMAX], x[NMAX * NMAX], y[NMAX * NMAX], work[2 * NMAX];
        int px[NMAX], py[NMAX], rx, ry;
        random_psd(n, rank, a);
        double tol = 1e-10 * max_abs(n * n, a);
        memcpy(x, a, sizeof x);
        memcpy(y, a, sizeof y);
        set_ctx("pstrf n = %d, rank %d, trial %d", n, rank, trial);
        int ix = flex_linalg_small.pstrf(n, x, n, px, &rx, tol, work);
        int iy = flex_linalg_lapack.pstrf(n, y, n, py, &ry, tol, work);
        EXPECT(ix == iy && rx == ry, "info %d rank %d, LAPACK info %d rank %d", ix, rx, iy, ry);
        EXPECT(rx == rank, "rank %d of %d", rx, rank);
        for (int i = 0; i < n; i++) EXPECT(px[i] == py[i], "pivot %d: %d, LAPACK %d", i, px[i], py[i]);
        double lmax = 0;   /* the computed columns of L */
        for (int j = 0; j < rx; j++)
            for (int i = j; i < n; i++) lmax = fmax(lmax, fabs(y[i + n * j]));
        for (int j = 0; j < rx; j++)
            for (int i = j; i < n; i++)
                EXPECT(fabs(x[i + n * j] - y[i + n * j]) <= 1e-12 * lmax, "L[%d,%d] %.17g, LAPACK %.17g", i, j,
                       x[i + n * j], y[i + n * j]);
        end_test();
    }
}

static void test_kernel_cholesky_and_solves(void **state)
{
    (void)state;
    for (int trial = 0; trial < 200; trial++) {
        int n = 1 + trial % NMAX, nrhs = 1 + trial % 4;
        double a[NMAX * NMAX], x[NMAX * NMAX], y[NMAX * NMAX], bx[NMAX * 4], by[NMAX * 4], c[NMAX * NMAX],
            d[NMAX * NMAX], work[NMAX * NMAX];
        random_psd(n, n, a);
        random_matrix(n, nrhs, bx);
        memcpy(by, bx, sizeof by);
        memcpy(x, a, sizeof x);
        memcpy(y, a, sizeof y);
        set_ctx("potrf/potrs/trsm/sygst n = %d, trial %d", n, trial);
        EXPECT(flex_linalg_small.potrf(n, x, n) == 0 && flex_linalg_lapack.potrf(n, y, n) == 0, "potrf failed");
        double lmax = 0;
        for (int j = 0; j < n; j++)
            for (int i = j; i < n; i++) lmax = fmax(lmax, fabs(y[i + n * j]));
        for (int j = 0; j < n; j++)
            for (int i = j; i < n; i++)
                EXPECT(fabs(x[i + n * j] - y[i + n * j]) <= 1e-12 * lmax, "L[%d,%d] %.17g / %.17g", i, j, x[i + n * j],
                       y[i + n * j]);
        EXPECT(flex_linalg_small.potrs(n, nrhs, y, n, bx, n) == 0 && flex_linalg_lapack.potrs(n, nrhs, y, n, by, n) == 0,
               "potrs failed");
        /* both solve A x = b: compare the residuals' scale, then the solutions to the
         * condition number's allowance of a random definite matrix (tens to thousands) */
        double smax = max_abs(n * nrhs, by);
        for (int i = 0; i < n * nrhs; i++)
            EXPECT(fabs(bx[i] - by[i]) <= 1e-12 * smax, "potrs x[%d] %.17g / %.17g", i, bx[i], by[i]);
        random_matrix(n, nrhs, bx);
        memcpy(by, bx, sizeof by);
        EXPECT(flex_linalg_small.trsm_lt(n, nrhs, y, n, bx, n) == 0 && flex_linalg_lapack.trsm_lt(n, nrhs, y, n, by, n) == 0,
               "trsm failed");
        smax = max_abs(n * nrhs, by);
        for (int i = 0; i < n * nrhs; i++)
            EXPECT(fabs(bx[i] - by[i]) <= 1e-12 * smax, "trsm x[%d] %.17g / %.17g", i, bx[i], by[i]);
        /* L^-1 S L^-T of a random symmetric S: LAPACK fills the lower triangle */
        random_matrix(n, n, c);
        for (int j = 0; j < n; j++)
            for (int i = 0; i < j; i++) c[i + n * j] = c[j + n * i];
        memcpy(d, c, sizeof d);
        EXPECT(flex_linalg_small.sygst(n, c, n, y, n, work) == 0 && flex_linalg_lapack.sygst(n, d, n, y, n, work) == 0,
               "sygst failed");
        double cmax = 0;
        for (int j = 0; j < n; j++)
            for (int i = j; i < n; i++) cmax = fmax(cmax, fabs(d[i + n * j]));
        for (int j = 0; j < n; j++)
            for (int i = j; i < n; i++)
                EXPECT(fabs(c[i + n * j] - d[i + n * j]) <= 1e-12 * cmax, "sygst [%d,%d] %.17g / %.17g", i, j,
                       c[i + n * j], d[i + n * j]);
        end_test();
    }
}

static void test_kernel_syev(void **state)
{
    (void)state;
    for (int trial = 0; trial < 300; trial++) {
        int n = 1 + trial % NMAX, kind = trial % 3;
        double a[NMAX * NMAX], x[NMAX * NMAX], y[NMAX * NMAX], wx[NMAX], wy[NMAX], work[64 * NMAX + 64];
        if (kind == 0) random_psd(n, n, a);                          /* definite */
        else if (kind == 1) random_psd(n, 1 + trial % n, a);         /* semi-definite: zero eigenvalues */
        else {                                                       /* indefinite */
            random_matrix(n, n, a);
            for (int j = 0; j < n; j++)
                for (int i = 0; i < j; i++) a[i + n * j] = a[j + n * i];
        }
        memcpy(x, a, sizeof x);
        memcpy(y, a, sizeof y);
        set_ctx("syev n = %d, kind %d, trial %d", n, kind, trial);
        EXPECT(flex_small_eigen(1, n, x, n, wx, work) == 0, "the QR steps did not converge");
        EXPECT(flex_linalg_lapack.syev(1, n, y, n, wy, work) == 0, "dsyev failed");
        double wmax = max_abs(n, wy), amax = max_abs(n * n, a);
        for (int i = 0; i < n; i++) EXPECT(fabs(wx[i] - wy[i]) <= 1e-12 * wmax, "w[%d] %.17g, LAPACK %.17g", i, wx[i], wy[i]);
        for (int m = 0; m < n; m++) {   /* A v = w v, V^T V = I */
            double res = 0;
            for (int i = 0; i < n; i++) {
                double s = -wx[m] * x[i + n * m];
                for (int j = 0; j < n; j++) s += (i >= j ? a[i + n * j] : a[j + n * i]) * x[j + n * m];
                res = fmax(res, fabs(s));
            }
            EXPECT(res <= 1e-12 * n * amax, "mode %d: |A v - w v| = %.3g of %.3g", m, res, amax);
            for (int l = 0; l <= m; l++) {
                double dot = 0;
                for (int i = 0; i < n; i++) dot += x[i + n * m] * x[i + n * l];
                EXPECT(fabs(dot - (l == m)) <= 1e-12 * n, "v%d . v%d = %.17g", m, l, dot);
            }
        }
        double w2[NMAX];   /* eigenvalues only: the same values, and the same bits twice */
        memcpy(x, a, sizeof x);
        EXPECT(flex_small_eigen(0, n, x, n, w2, work) == 0, "the QR steps (values only) did not converge");
        EXPECT(memcmp(w2, wx, (size_t)n * sizeof *wx) == 0, "values with and without vectors differ");
        end_test();
    }
}

/* The whole reduction on both tables: the same kept rank and eigenvalues to 1e-12 of the
 * largest, definite and rank-deficient M; deterministic. */
static void test_reduce_small_against_lapack(void **state)
{
    (void)state;
    static double scratch[1 << 16];
    static int iscratch[1 << 10];
    int cls[NMAX];
    for (int i = 0; i < NMAX; i++) cls[i] = i % 2 ? CLASS_T : CLASS_R;   /* mixed: vectors too */
    for (int trial = 0; trial < 200; trial++) {
        int n = 1 + trial % NMAX, rank = trial % 2 || n == 1 ? n : 1 + trial % (n - 1);
        double m[NMAX * NMAX], k[NMAX * NMAX];
        random_psd(n, rank, m);
        random_psd(n, n, k);
        double mmax = max_abs(n * n, m);
        reduced x, y, z;
        memset(&x, 0, sizeof x);
        memset(&z, 0, sizeof z);
        char msg[FLEX_ERRLEN];
        set_ctx("reduce n = %d, rank of M %d, trial %d", n, rank, trial);
        int vectors = trial % 3 == 0;
        flex_status sx = flex_reduce_with(&flex_linalg_small, n, m, k, cls, 1e-10 * mmax, vectors, vectors, &x.r, x.lambda,
                                          &x.kept_class, x.vec, x.ma, x.kc, x.t, scratch, iscratch, msg);
        flex_status sy = flex_reduce_with(&flex_linalg_lapack, n, m, k, cls, 1e-10 * mmax, vectors, vectors, &y.r,
                                          y.lambda, &y.kept_class, y.vec, y.ma, y.kc, y.t, scratch, iscratch, msg);
        flex_status sz = flex_reduce_with(&flex_linalg_small, n, m, k, cls, 1e-10 * mmax, vectors, vectors, &z.r, z.lambda,
                                          &z.kept_class, z.vec, z.ma, z.kc, z.t, scratch, iscratch, msg);
        EXPECT(sx == FLEX_OK && sy == FLEX_OK && sz == FLEX_OK, "status %d / %d", sx, sy);
        EXPECT(x.r == y.r && x.r == rank, "kept %d, LAPACK %d, rank %d", x.r, y.r, rank);
        double lmax = max_abs(y.r, y.lambda);
        for (int i = 0; i < x.r && i < y.r; i++)
            EXPECT(fabs(x.lambda[i] - y.lambda[i]) <= 1e-12 * lmax, "lambda[%d] %.17g, LAPACK %.17g", i, x.lambda[i],
                   y.lambda[i]);
        EXPECT(memcmp(x.lambda, z.lambda, sizeof x.lambda) == 0, "two runs differ");
        end_test();
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_definite_against_dsygv),
        cmocka_unit_test(test_rank_deficient),
        cmocka_unit_test(test_massless_node_closed_form),
        cmocka_unit_test(test_classes_and_determinism),
        cmocka_unit_test(test_all_massless),
        cmocka_unit_test(test_kernel_pstrf),
        cmocka_unit_test(test_kernel_cholesky_and_solves),
        cmocka_unit_test(test_kernel_syev),
        cmocka_unit_test(test_reduce_small_against_lapack),
    };
    return cmocka_run_group_tests_name("reduce", tests, NULL, NULL);
}
