/* test_frf.c: tests of the frequency response of model/ (flex_output_coord, flex_output_body,
 * flex_body_directions, flex_frf) through flex.h only, written from the header and section 7 of
 * the model notes (now docs/model.md), not from the implementation.
 *
 * Each test reaches the answer by a route of its own:
 *  - modal_sum_equals_direct_solve: (Kc - w^2 Ma + i w C) x = T^T b solved with LAPACKE_zgesv,
 *    y = c T x, C = Ma Phi diag(2 zeta w_r) Phi^T Ma from this file's own dsygv on (Kc, Ma);
 *    reference arm, jtip, gravity, locks, and the four-joint arm (compliant gear) of arms/.
 *  - output_rows: a coordinate's row is its unit vector; a body's row is dir . d(pos)/dq by
 *    central differences of flex_body_pose (the exact product of transforms).
 *  - low_frequency_slopes: a joint angle falls by 100 per decade (the rigid double integrator,
 *    phase -180 deg), a deflection is flat (notes 7).
 *  - undamped_poles: with zeta = 0, H is real and has a simple pole at each flexible natural
 *    frequency of the tangential family, with the residue (c phi)(phi^T b) of the mode.
 *  - reciprocity: the receptance matrix is symmetric, H(c = e_i, b = e_j) = H(c = e_j, b = e_i).
 *  - body_directions: unit vectors, tangential = plane normal = Rz(th1) e_y, radial across the
 *    link that ends at the body (link directions of notes 1); a tangential row sees no radial
 *    mode and a radial row no tangential one.
 *  - bad_indices: out-of-range coordinate and body indices: FLEX_EINVAL.
 *  - bad_frequencies: w <= 0 or NaN, negative or NaN zeta, nw < 0, no shapes: not FLEX_OK.
 * A failed comparison prints file:line, the context and both values. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lapacke.h>

#include "check_harness.h"
#include "flex.h"
#include "model_helpers.h"

static const double PI = 3.14159265358979323846;

enum { NMAX = FLEX_MAX_COORDS };

/* ---------------------------------------------------------------- reporting */

/* Checks (check_harness.h) count failures and go on, so that one run shows every bad value;
 * end_test() fails the test at its end. g_ctx says what the test is looking at (configuration,
 * input, output...). */

/* |actual - expected| <= tol. */
static void check_abs_at(const char *file, int line, const char *what, double expected,
                         double actual, double tol)
{
    double err = fabs(actual - expected);
    if (!(err <= tol))
        report(file, line, "%s: expected %.15g, actual %.15g (abs err %.3g > %.3g)", what,
               expected, actual, err, tol);
}

static void check_true_at(const char *file, int line, const char *what, int cond)
{
    if (!cond)
        report(file, line, "not true: %s", what);
}

static void check_status_at(const char *file, int line, const char *what, flex_status expected,
                            flex_status actual, const char *msg)
{
    if (expected != actual)
        report(file, line, "%s: expected status %d (%s), actual %d (%s); message \"%s\"", what,
               (int)expected, flex_strerror(expected), (int)actual, flex_strerror(actual),
               msg ? msg : "(null)");
}

static void check_fails_at(const char *file, int line, const char *what, flex_status actual)
{
    if (actual == FLEX_OK)
        report(file, line, "%s: expected a failure status, actual FLEX_OK", what);
}

#define CHECK_ABS(expected, actual, tol) \
    check_abs_at(__FILE__, __LINE__, #actual, (expected), (actual), (tol))
#define CHECK_TRUE(cond) check_true_at(__FILE__, __LINE__, #cond, (cond) ? 1 : 0)
#define CHECK_STATUS(expected, st, msg) \
    check_status_at(__FILE__, __LINE__, #st, (expected), (st), (msg))
#define CHECK_FAILS(st) check_fails_at(__FILE__, __LINE__, #st, (st))
/* A setup step that must work for the rest of the test to make sense. */
#define REQUIRE_OK(st, msg)                                                                \
    do {                                                                                   \
        flex_status req_st_ = (st);                                                        \
        if (req_st_ != FLEX_OK)                                                            \
            fail_msg("%s:%d: [%s] %s: status %d (%s); message \"%s\"", __FILE__, __LINE__, \
                     g_ctx, #st, (int)req_st_, flex_strerror(req_st_), (msg));             \
    } while (0)

/* ---------------------------------------------------------------- configurations */

/* One configuration: an arm (the reference arm, or a file of arms/), an optional parameter
 * override (as --set), angles in degrees (one per joint) and a lock mask (bit j-1 = joint j). */
struct config {
    const char *label;
    const char *arm_file;   /* NULL: flex_arm_read_reference */
    const char *set_name;   /* NULL: no override */
    double set_value;
    double deg[4];
    unsigned locks;
};

enum { LOCK_2 = 2u, LOCK_3 = 4u, LOCK_23 = 6u }; /* bit j-1 locks joint j */

static const struct config CONFIGS[] = {
    {"reference 0,60,60", NULL, NULL, 0, {0, 60, 60, 0}, 0},
    {"reference 0,90,0", NULL, NULL, 0, {0, 90, 0, 0}, 0},
    {"reference -20,15,150", NULL, NULL, 0, {-20, 15, 150, 0}, 0},
    {"reference 30,45,90 lock 2,3", NULL, NULL, 0, {30, 45, 90, 0}, LOCK_23},
    {"jtip=0.02 0,60,60", NULL, "jtip", 0.02, {0, 60, 60, 0}, 0},
    {"jtip=0.02 0,60,60 lock 2,3", NULL, "jtip", 0.02, {0, 60, 60, 0}, LOCK_23},
    {"jtip=0.02 40,30,120 lock 3", NULL, "jtip", 0.02, {40, 30, 120, 0}, LOCK_3},
    {"g=0.3 0,56.27,62.20 lock 2,3", NULL, "g", 0.3, {0, 56.27, 62.20, 0}, LOCK_23},
    {"four_joint 10,70,-40,30", "arms/four_joint.arm", NULL, 0, {10, 70, -40, 30}, 0},
    {"four_joint 10,70,-40,30 lock 2", "arms/four_joint.arm", NULL, 0, {10, 70, -40, 30},
     LOCK_2},
};
enum { NCONFIGS = (int)(sizeof CONFIGS / sizeof CONFIGS[0]) };

/* An arm, its workspace and the last evaluation. */
struct setup {
    flex_arm *arm;
    flex_ws *ws;
    int nj, nc, nm;
    double theta[FLEX_MAX_JOINTS];
    unsigned locks;
};

static flex_arm *read_arm_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        fail_msg("[%s] cannot open %s (run from the repository root)", g_ctx, path);
    static char text[1 << 16];
    size_t len = fread(text, 1, sizeof text, f);
    fclose(f);
    flex_arm *arm = flex_arm_new();
    if (!arm)
        fail_msg("flex_arm_new failed");
    REQUIRE_OK(flex_arm_read(arm, text, len, path), flex_arm_errmsg(arm));
    return arm;
}

static void setup_open(struct setup *s, const struct config *c)
{
    memset(s, 0, sizeof *s);
    set_ctx("%s", c->label);
    if (c->arm_file) {
        s->arm = read_arm_file(c->arm_file);
    } else {
        s->arm = flex_arm_new();
        if (!s->arm)
            fail_msg("flex_arm_new failed");
        REQUIRE_OK(flex_arm_read_reference(s->arm), flex_arm_errmsg(s->arm));
    }
    if (c->set_name)
        REQUIRE_OK(flex_arm_set(s->arm, c->set_name, c->set_value), flex_arm_errmsg(s->arm));
    s->ws = flex_ws_new(s->arm);
    if (!s->ws)
        fail_msg("[%s] flex_ws_new failed", g_ctx);
    s->nj = flex_arm_njoints(s->arm);
    s->nc = flex_arm_ncoords(s->arm);
    assert_true(s->nj >= 1 && s->nj <= 4 && s->nc >= 1 && s->nc <= NMAX);
    for (int j = 0; j < s->nj; j++)
        s->theta[j] = c->deg[j] * (PI / 180.0);
    s->locks = c->locks;
    REQUIRE_OK(flex_ws_set_locks(s->ws, c->locks), flex_ws_errmsg(s->ws));
    REQUIRE_OK(flex_eval(s->ws, s->theta, FLEX_WANT_SHAPES), flex_ws_errmsg(s->ws));
    s->nm = flex_nmodes(s->ws);
    assert_true(s->nm >= 1 && s->nm <= s->nc);
}

static void setup_close(struct setup *s)
{
    flex_ws_free(s->ws);
    flex_arm_free(s->arm);
    memset(s, 0, sizeof *s);
}

static int joint_locked(const struct setup *s, int joint) { return (s->locks >> (joint - 1)) & 1u; }

static void unit_vector(int n, int i, double *e)
{
    for (int k = 0; k < n; k++)
        e[k] = k == i ? 1.0 : 0.0;
}

static double dot(int n, const double *a, const double *b)
{
    double sum = 0.0;
    for (int k = 0; k < n; k++)
        sum += a[k] * b[k];
    return sum;
}

/* H at one frequency by the library. */
static double complex frf_at(const struct setup *s, const double *c, const double *b, double zeta,
                             double w)
{
    double re = NAN, im = NAN;
    REQUIRE_OK(flex_frf(s->ws, c, b, zeta, 1, &w, &re, &im), flex_ws_errmsg(s->ws));
    return re + I * im;
}

/* ---------------------------------------------------------------- the independent route */

/* The reduced model's own modes: dsygv on (Kc, Ma), phi^T Ma phi = I, in ascending order. */
struct reduced {
    int n, nc;
    const double *ma, *kc, *t;
    double phi[NMAX * NMAX];   /* n x n, column r = mode r */
    double lam[NMAX];
    double wr[NMAX];           /* sqrt(lambda) for flexible modes, 0 for rigid ones */
    double c_modal[NMAX * NMAX]; /* Ma Phi diag(2 w_r) Phi^T Ma: C per unit zeta */
};

static void reduced_modes(const struct setup *s, struct reduced *rd)
{
    rd->n = s->nm;
    rd->nc = s->nc;
    rd->ma = flex_reduced_mass(s->ws);
    rd->kc = flex_reduced_stiffness(s->ws);
    rd->t = flex_reduction_map(s->ws);
    if (!rd->ma || !rd->kc || !rd->t)
        fail_msg("[%s] reduced matrices NULL after FLEX_WANT_SHAPES", g_ctx);
    int n = rd->n;
    static double bm[NMAX * NMAX];
    memcpy(rd->phi, rd->kc, sizeof(double) * (size_t)(n * n));
    memcpy(bm, rd->ma, sizeof(double) * (size_t)(n * n));
    lapack_int info = LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'V', 'U', n, rd->phi, n, bm, n, rd->lam);
    if (info != 0)
        fail_msg("[%s] LAPACKE_dsygv info %d", g_ctx, (int)info);
    double lmax = fabs(rd->lam[n - 1]) > 1.0 ? fabs(rd->lam[n - 1]) : 1.0;
    for (int r = 0; r < n; r++)
        rd->wr[r] = fabs(rd->lam[r]) <= 1e-9 * lmax ? 0.0 : sqrt(fabs(rd->lam[r]));
    /* Ma Phi, then (Ma Phi) diag(2 w_r) (Ma Phi)^T. */
    static double maphi[NMAX * NMAX];
    for (int i = 0; i < n; i++)
        for (int r = 0; r < n; r++) {
            double sum = 0.0;
            for (int k = 0; k < n; k++)
                sum += rd->ma[i + k * n] * rd->phi[k + r * n];
            maphi[i + r * n] = sum;
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double sum = 0.0;
            for (int r = 0; r < n; r++)
                sum += maphi[i + r * n] * 2.0 * rd->wr[r] * maphi[j + r * n];
            rd->c_modal[i + j * n] = sum;
        }
}

/* x = (Kc - w^2 Ma + i w zeta C1)^-1 T^T b, reduced coordinates. */
static void direct_solve(const struct reduced *rd, const double *b, double zeta, double w,
                         double complex *x)
{
    int n = rd->n, nc = rd->nc;
    static double complex a[NMAX * NMAX];
    lapack_int ipiv[NMAX];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            a[i + j * n] = rd->kc[i + j * n] - w * w * rd->ma[i + j * n] +
                           I * (w * zeta * rd->c_modal[i + j * n]);
    for (int i = 0; i < n; i++) {
        double sum = 0.0;
        for (int k = 0; k < nc; k++)
            sum += rd->t[k + i * nc] * b[k];
        x[i] = sum;
    }
    lapack_int info = LAPACKE_zgesv(LAPACK_COL_MAJOR, n, 1, a, n, ipiv, x, n);
    if (info != 0)
        fail_msg("[%s] LAPACKE_zgesv info %d at w = %g", g_ctx, (int)info, w);
}

/* y = c T x. */
static double complex output_of(const struct reduced *rd, const double *c, const double complex *x)
{
    double complex y = 0.0;
    for (int i = 0; i < rd->n; i++) {
        double ct = 0.0;
        for (int k = 0; k < rd->nc; k++)
            ct += c[k] * rd->t[k + i * rd->nc];
        y += ct * x[i];
    }
    return y;
}

/* The size of the terms the modal sum adds up: sum_r |c T phi_r| |phi_r^T T^T b| / |den_r|.
 * Roundoff in any route is relative to this, not to |H| (which cancels at antiresonances). */
static double modal_scale(const struct reduced *rd, const double *c, const double *b, double zeta,
                          double w)
{
    int n = rd->n, nc = rd->nc;
    double scale = 0.0;
    for (int r = 0; r < n; r++) {
        double cphi = 0.0, bphi = 0.0;
        for (int k = 0; k < nc; k++) {
            double tphi = 0.0;
            for (int i = 0; i < n; i++)
                tphi += rd->t[k + i * nc] * rd->phi[i + r * n];
            cphi += c[k] * tphi;
            bphi += b[k] * tphi;
        }
        double complex den = rd->lam[r] - w * w + 2.0 * I * zeta * rd->wr[r] * w;
        scale += fabs(cphi) * fabs(bphi) / cabs(den);
    }
    return scale;
}

/* Off-resonance frequencies: below the lowest flexible mode, between each pair of distinct
 * natural frequencies (geometric mean), above the highest. */
static int off_resonance_grid(const struct reduced *rd, double *w, int max)
{
    double f[NMAX];
    int nf = 0;
    for (int r = 0; r < rd->n; r++)
        if (rd->wr[r] > 0.0 && (nf == 0 || rd->wr[r] > f[nf - 1] * 1.001))
            f[nf++] = rd->wr[r];
    int nw = 0;
    if (nf == 0) {
        w[nw++] = 0.5;
        w[nw++] = 2.0;
        return nw;
    }
    w[nw++] = 0.03 * f[0];
    w[nw++] = 0.37 * f[0];
    for (int k = 0; k + 1 < nf && nw < max - 1; k++)
        w[nw++] = sqrt(f[k] * f[k + 1]);
    w[nw++] = 1.9 * f[nf - 1];
    return nw;
}

/* ---------------------------------------------------------------- outputs */

/* The outputs every test may use: every coordinate (condensed and locked ones included), and
 * each body along its tangential and radial directions, the base axes and an oblique one. */
enum { MAX_OUTPUTS = NMAX + 6 * FLEX_MAX_BODIES };
struct outputs {
    int n;
    char name[MAX_OUTPUTS][40];
    double row[MAX_OUTPUTS][NMAX];
};

static void make_outputs(const struct setup *s, struct outputs *out)
{
    out->n = 0;
    for (int i = 0; i < s->nc; i++) {
        snprintf(out->name[out->n], sizeof out->name[0], "coord %s", flex_arm_coord_name(s->arm, i));
        REQUIRE_OK(flex_output_coord(s->ws, i, out->row[out->n]), flex_ws_errmsg(s->ws));
        out->n++;
    }
    for (int b = 0; b < flex_arm_nbodies(s->arm); b++) {
        double dirs[6][3] = {{0}};
        REQUIRE_OK(flex_body_directions(s->ws, b, dirs[0], dirs[1]), flex_ws_errmsg(s->ws));
        const char *dname[6] = {"t", "r", "x", "y", "z", "oblique"};
        dirs[2][0] = 1;
        dirs[3][1] = 1;
        dirs[4][2] = 1;
        dirs[5][0] = 1.0 / 3;
        dirs[5][1] = 2.0 / 3;
        dirs[5][2] = -2.0 / 3;
        for (int d = 0; d < 6; d++) {
            snprintf(out->name[out->n], sizeof out->name[0], "body %s.%s",
                     flex_arm_body_name(s->arm, b), dname[d]);
            REQUIRE_OK(flex_output_body(s->ws, b, dirs[d], out->row[out->n]),
                       flex_ws_errmsg(s->ws));
            out->n++;
        }
    }
}

/* ---------------------------------------------------------------- tests */

static void test_modal_sum_equals_direct_solve(void **state)
{
    (void)state;
    static const double ZETAS[] = {0.01, 0.05, 0.0};
    static struct reduced rd;
    static struct outputs out;
    int compared = 0;
    for (int ci = 0; ci < NCONFIGS; ci++) {
        struct setup s;
        setup_open(&s, &CONFIGS[ci]);
        reduced_modes(&s, &rd);
        /* This file's eigenvalues against the library's (a sanity check of the route). */
        const double *lam = flex_eigenvalues(s.ws);
        for (int r = 0; r < s.nm; r++)
            CHECK_ABS(rd.lam[r], lam[r], 1e-9 * (fabs(rd.lam[s.nm - 1]) + 1.0));
        make_outputs(&s, &out);
        double w[NMAX + 3];
        int nw = off_resonance_grid(&rd, w, NMAX + 3);
        for (int j = 1; j <= s.nj; j++) {
            if (joint_locked(&s, j))
                continue;
            double b[NMAX];
            unit_vector(s.nc, flex_arm_joint_input(s.arm, j), b);
            for (size_t zi = 0; zi < sizeof ZETAS / sizeof ZETAS[0]; zi++) {
                double zeta = ZETAS[zi];
                for (int k = 0; k < nw; k++) {
                    double complex x[NMAX];
                    direct_solve(&rd, b, zeta, w[k], x);
                    double scale_max = 0.0;
                    for (int o = 0; o < out.n; o++) {
                        double sc = modal_scale(&rd, out.row[o], b, zeta, w[k]);
                        if (sc > scale_max)
                            scale_max = sc;
                    }
                    for (int o = 0; o < out.n; o++) {
                        double complex want = output_of(&rd, out.row[o], x);
                        double complex got = frf_at(&s, out.row[o], b, zeta, w[k]);
                        double tol = 1e-8 * modal_scale(&rd, out.row[o], b, zeta, w[k]) +
                                     1e-12 * scale_max;
                        double err = cabs(got - want);
                        compared++;
                        if (!(err <= tol))
                            report(__FILE__, __LINE__,
                                   "%s / tau%d, zeta %g, w %.9g: flex_frf %.15g%+.15gi, direct "
                                   "solve %.15g%+.15gi (|diff| %.3g, rel %.3g, tol %.3g)",
                                   out.name[o], j, zeta, w[k], creal(got), cimag(got),
                                   creal(want), cimag(want), err,
                                   cabs(want) > 0 ? err / cabs(want) : err, tol);
                    }
                }
            }
        }
        /* Several frequencies in one call give what one call per frequency gives. */
        double b1[NMAX], re[NMAX + 3], im[NMAX + 3];
        unit_vector(s.nc, flex_arm_joint_input(s.arm, 1), b1);
        REQUIRE_OK(flex_frf(s.ws, out.row[0], b1, 0.02, nw, w, re, im), flex_ws_errmsg(s.ws));
        for (int k = 0; k < nw; k++) {
            double complex one = frf_at(&s, out.row[0], b1, 0.02, w[k]);
            CHECK_ABS(creal(one), re[k], 1e-14 * cabs(one));
            CHECK_ABS(cimag(one), im[k], 1e-14 * cabs(one));
        }
        setup_close(&s);
    }
    set_ctx("all configurations");
    CHECK_TRUE(compared > 1000);
    end_test();
}

static void test_output_rows(void **state)
{
    (void)state;
    const double h = 1e-6;
    for (int ci = 0; ci < NCONFIGS; ci++) {
        struct setup s;
        setup_open(&s, &CONFIGS[ci]);
        double row[NMAX], e[NMAX];
        for (int i = 0; i < s.nc; i++) {
            REQUIRE_OK(flex_output_coord(s.ws, i, row), flex_ws_errmsg(s.ws));
            unit_vector(s.nc, i, e);
            for (int k = 0; k < s.nc; k++)
                if (row[k] != e[k])
                    report(__FILE__, __LINE__, "flex_output_coord(%s) entry %s: expected %g, "
                           "actual %.15g", flex_arm_coord_name(s.arm, i),
                           flex_arm_coord_name(s.arm, k), e[k], row[k]);
        }
        for (int b = 0; b < flex_arm_nbodies(s.arm); b++) {
            double t[3], r[3];
            REQUIRE_OK(flex_body_directions(s.ws, b, t, r), flex_ws_errmsg(s.ws));
            double dirs[4][3] = {{t[0], t[1], t[2]}, {r[0], r[1], r[2]}, {0, 0, 1},
                                 {0.48, -0.6, 0.64}};
            /* d(pos)/dq_k: joint coordinates through theta, the others through q. */
            double dpos[NMAX][3];
            for (int k = 0; k < s.nc; k++) {
                const char *name = flex_arm_coord_name(s.arm, k);
                int joint = 0;
                if (name[0] == 't' && name[1] == 'h' && name[2] >= '1' && name[2] <= '9' &&
                    name[3] == '\0')
                    joint = name[2] - '0';
                /* about the pose of the linearization: under gravity the static deflection */
                double pp[3], pm[3], rot[9];
                double th[FLEX_MAX_JOINTS], q[NMAX];
                const double *qs;
                REQUIRE_OK(flex_static_deflection(s.ws, &qs), flex_ws_errmsg(s.ws));
                memcpy(th, s.theta, sizeof th);
                memcpy(q, qs, (size_t)s.nc * sizeof *q);
                if (joint)
                    th[joint - 1] += h;
                else
                    q[k] = qs[k] + h;
                REQUIRE_OK(flex_body_pose(s.arm, th, q, b, pp, rot), flex_arm_errmsg(s.arm));
                if (joint)
                    th[joint - 1] -= 2 * h;
                else
                    q[k] = qs[k] - h;
                REQUIRE_OK(flex_body_pose(s.arm, th, q, b, pm, rot), flex_arm_errmsg(s.arm));
                for (int a = 0; a < 3; a++)
                    dpos[k][a] = (pp[a] - pm[a]) / (2 * h);
            }
            for (int d = 0; d < 4; d++) {
                REQUIRE_OK(flex_output_body(s.ws, b, dirs[d], row), flex_ws_errmsg(s.ws));
                for (int k = 0; k < s.nc; k++) {
                    double want = dot(3, dirs[d], dpos[k]);
                    if (!(fabs(row[k] - want) <= 1e-7))
                        report(__FILE__, __LINE__, "flex_output_body(%s, dir %d = %.3g,%.3g,%.3g)"
                               " entry %s: central difference %.12g, actual %.12g",
                               flex_arm_body_name(s.arm, b), d, dirs[d][0], dirs[d][1],
                               dirs[d][2], flex_arm_coord_name(s.arm, k), want, row[k]);
                }
            }
        }
        setup_close(&s);
    }
    end_test();
}

/* |H(w)| / |H(10 w)| for a coordinate output and a joint input. */
static double decade_ratio(const struct setup *s, const char *output, int joint, double w,
                           double complex *h_low)
{
    double c[NMAX], b[NMAX];
    int oc = flex_arm_coord_index(s->arm, output);
    if (oc < 0)
        fail_msg("[%s] no coordinate %s", g_ctx, output);
    REQUIRE_OK(flex_output_coord(s->ws, oc, c), flex_ws_errmsg(s->ws));
    unit_vector(s->nc, flex_arm_joint_input(s->arm, joint), b);
    double complex lo = frf_at(s, c, b, 0.01, w), hi = frf_at(s, c, b, 0.01, 10 * w);
    *h_low = lo;
    return cabs(lo) / cabs(hi);
}

static double lowest_flexible(const struct setup *s)
{
    for (int r = 0; r < s->nm; r++)
        if (mode_freq(s->ws, r) > 0)
            return mode_freq(s->ws, r);
    fail_msg("[%s] no flexible mode", g_ctx);
    return 0.0;
}

static void test_low_frequency_slopes(void **state)
{
    (void)state;
    /* config index, joint angle output, deflection output, input joint */
    static const struct {
        int config;
        const char *angle, *deflection;
        int joint;
    } CASES[] = {
        {0, "th1", "vy2", 1},  /* reference 0,60,60 */
        {1, "th1", "vy3", 1},  /* reference 0,90,0 */
        {5, "th1", "vy2", 1},  /* jtip 0,60,60 lock 2,3 */
        {0, "th2", "vz2", 2},  /* radial family */
        {0, "th3", "vz3", 3},  /* a condensed deflection */
    };
    for (size_t i = 0; i < sizeof CASES / sizeof CASES[0]; i++) {
        struct setup s;
        setup_open(&s, &CONFIGS[CASES[i].config]);
        double w = 1e-3 * lowest_flexible(&s);
        double complex h;
        set_ctx("%s, %s/tau%d, w %g and %g", CONFIGS[CASES[i].config].label, CASES[i].angle,
                CASES[i].joint, w, 10 * w);
        double ratio = decade_ratio(&s, CASES[i].angle, CASES[i].joint, w, &h);
        CHECK_ABS(100.0, ratio, 3.0);
        /* the double integrator: H = -1/(J w^2), phase -180 deg */
        CHECK_TRUE(creal(h) < 0 && fabs(cimag(h)) < 0.01 * fabs(creal(h)));
        if (CASES[i].joint == 1 && !CONFIGS[CASES[i].config].set_name) {
            /* reference arm: H -> -1/(J w^2), J = j1 + m (l s2)^2 + (l s2 + s23)^2 about z */
            double s2 = sin(s.theta[1]), s23 = sin(s.theta[1] + s.theta[2]);
            double jz = 0.01342 + 0.3846 * s2 * s2 + (s2 + s23) * (s2 + s23);
            CHECK_ABS(1.0, -creal(h) * jz * w * w, 1e-4);
        }
        set_ctx("%s, %s/tau%d, w %g and %g", CONFIGS[CASES[i].config].label, CASES[i].deflection,
                CASES[i].joint, w, 10 * w);
        ratio = decade_ratio(&s, CASES[i].deflection, CASES[i].joint, w, &h);
        CHECK_ABS(1.0, ratio, 0.03);
        CHECK_TRUE(cabs(h) > 1e-6);
        setup_close(&s);
    }
    end_test();
}

static void test_undamped_poles(void **state)
{
    (void)state;
    static const int CONFIG_IDX[] = {0, 1, 3, 4, 5};
    for (size_t ci = 0; ci < sizeof CONFIG_IDX / sizeof CONFIG_IDX[0]; ci++) {
        struct setup s;
        setup_open(&s, &CONFIGS[CONFIG_IDX[ci]]);
        int th1 = flex_arm_coord_index(s.arm, "th1"), in1 = flex_arm_joint_input(s.arm, 1);
        double c[NMAX], b[NMAX];
        REQUIRE_OK(flex_output_coord(s.ws, th1, c), flex_ws_errmsg(s.ws));
        unit_vector(s.nc, in1, b);
        int tested = 0, nt = 0;
        for (int r = 0; r < s.nm; r++) {
            double wr = mode_freq(s.ws, r);
            if (mode_family(s.ws, r) != FLEX_FAM_T || wr <= 0)
                continue;
            nt++;
            const double *phi = mode_shape(s.ws, r);
            if (!phi)
                fail_msg("[%s] flex_mode_shape NULL after FLEX_WANT_SHAPES", g_ctx);
            double residue = dot(s.nc, c, phi) * dot(s.nc, b, phi);
            set_ctx("%s, th1/tau1, mode %d (t, w_r %.10g, residue %.6g)",
                    CONFIGS[CONFIG_IDX[ci]].label, r + 1, wr, residue);
            CHECK_TRUE(fabs(residue) > 1e-6);
            if (!(fabs(residue) > 1e-6))
                continue;
            tested++;
            static const double D[] = {1e-2, 1e-6, 1e-8};
            double mag[3][2], re[3][2];
            for (int k = 0; k < 3; k++)
                for (int side = 0; side < 2; side++) {
                    double w = wr * (1 + (side ? D[k] : -D[k]));
                    double complex h = frf_at(&s, c, b, 0.0, w);
                    mag[k][side] = cabs(h);
                    re[k][side] = creal(h);
                    if (!(fabs(cimag(h)) <= 1e-12 * fabs(creal(h))))
                        report(__FILE__, __LINE__, "zeta 0, w %.12g: imaginary part %.6g, real "
                               "part %.6g (expected real)", w, cimag(h), creal(h));
                    /* next to the pole the mode's own term dominates: residue / (lambda - w^2) */
                    if (k > 0) {
                        double want = residue / (wr * wr - w * w);
                        if (!(fabs(creal(h) - want) <= 1e-3 * fabs(want)))
                            report(__FILE__, __LINE__, "w = w_r(1%+.0e): H %.10g, pole term "
                                   "residue/(w_r^2 - w^2) %.10g", side ? D[k] : -D[k],
                                   creal(h), want);
                    }
                }
            for (int side = 0; side < 2; side++) {
                if (!(mag[1][side] > 100 * mag[0][side]))
                    report(__FILE__, __LINE__, "side %c: |H(w_r(1%c1e-6))| %.6g not >> "
                           "|H(w_r(1%c1e-2))| %.6g", side ? '+' : '-', side ? '+' : '-',
                           mag[1][side], side ? '+' : '-', mag[0][side]);
                if (!(mag[2][side] > 30 * mag[1][side]))
                    report(__FILE__, __LINE__, "side %c: |H(w_r(1%c1e-8))| %.6g not >> "
                           "|H(w_r(1%c1e-6))| %.6g", side ? '+' : '-', side ? '+' : '-',
                           mag[2][side], side ? '+' : '-', mag[1][side]);
            }
            /* a pole, not a bump: the sign changes across w_r */
            CHECK_TRUE(re[1][0] * re[1][1] < 0);
            CHECK_TRUE(re[2][0] * re[2][1] < 0);
        }
        set_ctx("%s, th1/tau1", CONFIGS[CONFIG_IDX[ci]].label);
        CHECK_TRUE(nt >= 1);
        CHECK_TRUE(tested == nt);
        setup_close(&s);
    }
    end_test();
}

static void test_reciprocity(void **state)
{
    (void)state;
    /* config index and two coordinate names (joint inputs given as "tauJ") */
    static const struct {
        int config;
        const char *a, *b;
    } PAIRS[] = {
        {0, "tau2", "tau3"}, {0, "tau1", "tau2"}, {0, "tau1", "vy3"},  {0, "vy2", "phz3"},
        {0, "phy3", "tau3"}, {2, "tau2", "tau3"}, {2, "th1", "phx2"},  {4, "tau2", "tau3"},
        {4, "phy3", "vz2"},  {6, "tau1", "phz3"}, {8, "tau2", "tau4"}, {8, "th2", "tau3"},
        {9, "th2", "tau3"},
    };
    static const double ZETAS[] = {0.0, 0.01, 0.2};
    for (size_t p = 0; p < sizeof PAIRS / sizeof PAIRS[0]; p++) {
        struct setup s;
        setup_open(&s, &CONFIGS[PAIRS[p].config]);
        const char *names[2] = {PAIRS[p].a, PAIRS[p].b};
        double e[2][NMAX];
        for (int k = 0; k < 2; k++) {
            int idx = strncmp(names[k], "tau", 3) == 0
                          ? flex_arm_joint_input(s.arm, atoi(names[k] + 3))
                          : flex_arm_coord_index(s.arm, names[k]);
            if (idx < 0)
                fail_msg("[%s] no coordinate for %s", g_ctx, names[k]);
            unit_vector(s.nc, idx, e[k]);
        }
        double f1 = lowest_flexible(&s);
        const double ws[] = {0.2 * f1, 0.77 * f1, 1.3 * f1, 3.1 * f1, 7.7 * f1};
        for (size_t zi = 0; zi < sizeof ZETAS / sizeof ZETAS[0]; zi++)
            for (size_t k = 0; k < sizeof ws / sizeof ws[0]; k++) {
                set_ctx("%s, %s <-> %s, zeta %g, w %.6g", CONFIGS[PAIRS[p].config].label,
                        names[0], names[1], ZETAS[zi], ws[k]);
                double complex hab = frf_at(&s, e[0], e[1], ZETAS[zi], ws[k]);
                double complex hba = frf_at(&s, e[1], e[0], ZETAS[zi], ws[k]);
                double tol = 1e-10 * fmax(cabs(hab), cabs(hba)) + 1e-13;
                if (!(cabs(hab - hba) <= tol))
                    report(__FILE__, __LINE__, "H(c=%s, b=%s) %.15g%+.15gi, H(c=%s, b=%s) "
                           "%.15g%+.15gi", names[0], names[1], creal(hab), cimag(hab),
                           names[1], names[0], creal(hba), cimag(hba));
            }
        setup_close(&s);
    }
    end_test();
}

static void test_body_directions(void **state)
{
    (void)state;
    static const double ANGLES[][3] = {
        {0, 60, 60}, {0, 90, 0}, {37, 45, 90}, {-120, 30, 120}, {170, 15, 150}, {-45, -30, -80},
    };
    static const char *const SETS[] = {NULL, "jtip"};
    for (size_t si = 0; si < 2; si++)
        for (size_t a = 0; a < sizeof ANGLES / sizeof ANGLES[0]; a++) {
            struct config cfg = {"", NULL, SETS[si], 0.02,
                                 {ANGLES[a][0], ANGLES[a][1], ANGLES[a][2], 0}, 0};
            struct setup s;
            setup_open(&s, &cfg);
            double c1 = cos(s.theta[0]), s1 = sin(s.theta[0]);
            double th2 = s.theta[1], th23 = s.theta[1] + s.theta[2];
            /* notes 1: link directions, rotated about z by th1; the plane's normal Rz e_y */
            double link[2][3] = {{c1 * sin(th2), s1 * sin(th2), cos(th2)},
                                 {c1 * sin(th23), s1 * sin(th23), cos(th23)}};
            double ey[3] = {-s1, c1, 0};
            double normal[3];
            flex_plane_normal(s.ws, normal);
            for (int b = 0; b < 2; b++) {
                const char *bname = b == 0 ? "elbow" : "tip";
                int bi = flex_arm_body_index(s.arm, bname);
                set_ctx("%s at %g,%g,%g, body %s", SETS[si] ? "jtip=0.02" : "reference",
                        ANGLES[a][0], ANGLES[a][1], ANGLES[a][2], bname);
                if (bi < 0)
                    fail_msg("[%s] no body %s", g_ctx, bname);
                double t[3] = {NAN, NAN, NAN}, r[3] = {NAN, NAN, NAN};
                CHECK_STATUS(FLEX_OK, flex_body_directions(s.ws, bi, t, r), flex_ws_errmsg(s.ws));
                CHECK_ABS(1.0, dot(3, t, t), 1e-12);
                CHECK_ABS(1.0, dot(3, r, r), 1e-12);
                CHECK_ABS(0.0, dot(3, t, r), 1e-12);
                for (int k = 0; k < 3; k++)
                    CHECK_ABS(normal[k], t[k], 1e-12);
                CHECK_ABS(1.0, fabs(dot(3, t, ey)), 1e-12);
                CHECK_ABS(0.0, dot(3, r, link[b]), 1e-12);
                CHECK_ABS(0.0, dot(3, t, link[b]), 1e-12);
                /* a tangential row sees no radial mode, a radial row no tangential mode */
                double rowt[NMAX], rowr[NMAX];
                REQUIRE_OK(flex_output_body(s.ws, bi, t, rowt), flex_ws_errmsg(s.ws));
                REQUIRE_OK(flex_output_body(s.ws, bi, r, rowr), flex_ws_errmsg(s.ws));
                for (int m = 0; m < s.nm; m++) {
                    const double *phi = mode_shape(s.ws, m);
                    if (!phi)
                        fail_msg("[%s] flex_mode_shape NULL", g_ctx);
                    double seen = dot(s.nc, mode_family(s.ws, m) == FLEX_FAM_T ? rowr : rowt,
                                      phi);
                    if (!(fabs(seen) <= 1e-9))
                        report(__FILE__, __LINE__, "mode %d (%c, %.6g): the %s row sees it: %.6g",
                               m + 1, (char)mode_family(s.ws, m), mode_freq(s.ws, m),
                               mode_family(s.ws, m) == FLEX_FAM_T ? "radial" : "tangential",
                               seen);
                }
            }
            setup_close(&s);
        }
    end_test();
}

static void test_bad_indices(void **state)
{
    (void)state;
    struct setup s;
    setup_open(&s, &CONFIGS[0]);
    double row[NMAX], t[3], r[3];
    const double dir[3] = {0, 1, 0};
    CHECK_STATUS(FLEX_EINVAL, flex_output_coord(s.ws, -1, row), flex_ws_errmsg(s.ws));
    CHECK_STATUS(FLEX_EINVAL, flex_output_coord(s.ws, s.nc, row), flex_ws_errmsg(s.ws));
    CHECK_STATUS(FLEX_EINVAL, flex_output_body(s.ws, -1, dir, row), flex_ws_errmsg(s.ws));
    CHECK_STATUS(FLEX_EINVAL, flex_output_body(s.ws, flex_arm_nbodies(s.arm), dir, row),
                 flex_ws_errmsg(s.ws));
    CHECK_STATUS(FLEX_EINVAL, flex_body_directions(s.ws, -1, t, r), flex_ws_errmsg(s.ws));
    CHECK_STATUS(FLEX_EINVAL, flex_body_directions(s.ws, flex_arm_nbodies(s.arm), t, r),
                 flex_ws_errmsg(s.ws));
    setup_close(&s);
    end_test();
}

/* The header asks for w > 0; at w = 0 a joint angle's receptance is infinite (rigid mode), so a
 * finite answer with FLEX_OK would be wrong. */
static void test_bad_frequencies(void **state)
{
    (void)state;
    struct setup s;
    setup_open(&s, &CONFIGS[0]);
    double c[NMAX], b[NMAX];
    REQUIRE_OK(flex_output_coord(s.ws, 0, c), flex_ws_errmsg(s.ws));
    unit_vector(s.nc, flex_arm_joint_input(s.arm, 1), b);
    double re[2], im[2];
    const double w_zero[2] = {1.0, 0.0}, w_neg[2] = {-1.0, 1.0}, w_nan[2] = {1.0, NAN},
                 w_ok[2] = {1.0, 2.0};
    CHECK_FAILS(flex_frf(s.ws, c, b, 0.01, 2, w_zero, re, im));
    CHECK_FAILS(flex_frf(s.ws, c, b, 0.01, 2, w_neg, re, im));
    CHECK_FAILS(flex_frf(s.ws, c, b, 0.01, 2, w_nan, re, im));
    CHECK_FAILS(flex_frf(s.ws, c, b, -0.5, 2, w_ok, re, im));
    CHECK_FAILS(flex_frf(s.ws, c, b, NAN, 2, w_ok, re, im));
    CHECK_FAILS(flex_frf(s.ws, c, b, 0.01, -1, w_ok, re, im));
    CHECK_STATUS(FLEX_OK, flex_frf(s.ws, c, b, 0.01, 2, w_ok, re, im), flex_ws_errmsg(s.ws));
    /* an evaluation without shapes has no modes to superpose */
    REQUIRE_OK(flex_eval(s.ws, s.theta, 0), flex_ws_errmsg(s.ws));
    CHECK_FAILS(flex_frf(s.ws, c, b, 0.01, 2, w_ok, re, im));
    setup_close(&s);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_modal_sum_equals_direct_solve),
        cmocka_unit_test(test_output_rows),
        cmocka_unit_test(test_low_frequency_slopes),
        cmocka_unit_test(test_undamped_poles),
        cmocka_unit_test(test_reciprocity),
        cmocka_unit_test(test_body_directions),
        cmocka_unit_test(test_bad_indices),
        cmocka_unit_test(test_bad_frequencies),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
