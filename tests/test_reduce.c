/* test_reduce.c: the reduction of one block (model/reduce.c) on plain matrices, against
 * independent routes: the generalized eigenproblem solved directly by LAPACK (dsygv) when M is
 * definite; when M is singular, the full pencil itself (a condensed mode satisfies
 * K phi = lambda M phi exactly, since its massless part is in static balance), mass
 * normalization, the reduced model against T^T M T and T^T K T; random and hand-made matrices,
 * rank-deficient and structurally massless ones; deterministic bits. */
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_definite_against_dsygv),
        cmocka_unit_test(test_rank_deficient),
        cmocka_unit_test(test_massless_node_closed_form),
        cmocka_unit_test(test_classes_and_determinism),
        cmocka_unit_test(test_all_massless),
    };
    return cmocka_run_group_tests_name("reduce", tests, NULL, NULL);
}
