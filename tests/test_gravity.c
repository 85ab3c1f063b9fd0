/* test_gravity.c: gravity at the static equilibrium, drive compliance, tip inertia about the link
 * axis and mode families from the exact energy split (docs/model.md, "Gravity" and "Frequencies
 * and families"), through flex.h only. Each test reaches its answer by a route of its own:
 *  - notes_equilibrium: the validated numbers of docs/model.md ("Gravity"), static deflection
 *    and modes; g -> 0 gives back the table of "Frequencies and families".
 *  - critical_load: the reference arm standing straight up loses its lowest t and r modes at
 *    g_c = (-3 + sqrt(9 + 12 k l^2)) / 2, and is reported buckled past it.
 *  - gear_pendulum: a rigid pendulum on a gear spring with its rotor braked, hanging, standing
 *    and oblique: w^2 = (k_g + m g L sin(a + q*)) / (m L^2) with k_g q* = m g L cos(a + q*).
 *  - vertical_cantilever: a cantilever standing up, carrying its tip mass on a rigid extension
 *    a: w^2 = 12 kb (L^2 kb - m g a) / (m (4 L^2 kb - m g a + 12 a L kb + 12 a^2 kb)), zero at
 *    g_c = kb L^2 / (m a), buckled past it.
 *  - horizontal_cantilever: the tip sags by m g L^3 / (3 E I) (E I given physically, ei=), the
 *    end turns by m g L^2 / (2 E I), the frequencies stay those without gravity.
 *  - invariance: an independent linearization by finite differences of flex_body_pose and of
 *    the energy, in the library's rotation vectors and in Tait-Bryan angles of the link ends,
 *    against flex_eval: equal at the equilibrium (1e-8), not at the undeflected pose.
 *  - mass_pose: K(q*) with M(q*) is the library's pencil; with M at the undeflected pose it
 *    moves the frequencies by several percent (printed).
 *  - sensitivities_fd: flex_eigen_sensitivity under gravity (with dq* / dp) and for the drive
 *    compliance and the axial tip inertia, against differences of eigenvalues.
 *  - rigid_gear: kg = inf ties the rotor (same modes as an arm without a gear), a large finite
 *    kg converges to it, locks and inputs follow the value, sensitivities at inf are refused.
 *  - tip_axial_inertia: jtipx gives phx3 inertia: a mode more, and kt3 matters.
 *  - tshare_exact, family_continuity: the share against a split computed here from shapes,
 *    Jacobians and inertia tensors; labels and shares continuous under small tilts of every axis.
 *  - legacy_option: the undeflected linearization stays selectable, with its error stated.
 * A failed comparison prints file:line, the context and both values. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check_harness.h"
#include "flex.h"
#include "model_helpers.h"

enum { NMAX = FLEX_MAX_COORDS };

static double deg(double d) { return d * FLEX_DEG; }

/* |actual - expected| <= tol, else a report naming what (printf-style) and both values. */
static void near_at(const char *file, int line, double expected, double actual, double tol, const char *fmt, ...)
    __attribute__((format(printf, 6, 7)));
static void near_at(const char *file, int line, double expected, double actual, double tol, const char *fmt, ...)
{
    if (fabs(actual - expected) <= tol) return;
    char what[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    report(file, line, "%s: expected %.12g, actual %.12g (tol %.3g)", what, expected, actual, tol);
}
#define NEAR(expected, actual, tol, ...) near_at(__FILE__, __LINE__, (expected), (actual), (tol), __VA_ARGS__)

static flex_arm *arm_text(const char *text)
{
    flex_arm *arm = flex_arm_new();
    flex_status st = flex_arm_read(arm, text, strlen(text), "test.arm");
    if (st) fail_msg("[%s] flex_arm_read: %s", g_ctx, flex_arm_errmsg(arm));
    return arm;
}

static flex_arm *reference(void)
{
    flex_arm *arm = flex_arm_new();
    if (flex_arm_read_reference(arm)) fail_msg("reference arm: %s", flex_arm_errmsg(arm));
    return arm;
}

static void set(flex_arm *arm, const char *name, double v)
{
    if (flex_arm_set(arm, name, v)) fail_msg("[%s] set %s=%g: %s", g_ctx, name, v, flex_arm_errmsg(arm));
}

static void eval_ok(flex_ws *ws, const double *th, unsigned want)
{
    flex_status st = flex_eval(ws, th, want);
    if (st) fail_msg("[%s] flex_eval: %s (%s)", g_ctx, flex_strerror(st), flex_ws_errmsg(ws));
}

/* The flexible modes of the last evaluation (above 1e-3 in magnitude: a free joint under a tiny
 * g is nearly rigid), ascending, and their families. */
static int flexible_modes(const flex_ws *ws, double *f, char *fam)
{
    int k = 0;
    for (int m = 0; m < flex_nmodes(ws); m++)
        if (fabs(mode_freq(ws, m)) > 1e-3) {
            f[k] = mode_freq(ws, m);
            fam[k++] = (char)mode_family(ws, m);
        }
    return k;
}

/* ---------------------------------------------------------------- the validated numbers */

static void test_notes_equilibrium(void **state)
{
    (void)state;
    static const struct {
        double th2, th3;
        int nflex;
        double f[5];
        const char *fam;
        int ndefl;
        const char *defl_name[4];
        double defl[4];
    } cases[] = {
        { 56.27, 62.20, 5, { 0.8660, 2.6009, 2.6126, 14.2217, 71.7993 }, "rtrtr", 4,
          { "vz2", "phy2", "vz3", "phy3" }, { -0.2065, 0.3554, -0.0658, 0.0987 } },
        { 90, 0, 5, { 0.6723, 3.7542, 4.9123, 16.5301, 35.1636 }, "rtrtr", 0, { NULL }, { 0 } },
    };
    flex_arm *arm = reference();
    set(arm, "g", 0.3);
    flex_ws *ws = flex_ws_new(arm);
    EXPECT(flex_ws_set_locks(ws, 0x6) == FLEX_OK, "locks");
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        set_ctx("g=0.3 th=0,%g,%g locked 2,3", cases[c].th2, cases[c].th3);
        double th[3] = { 0, deg(cases[c].th2), deg(cases[c].th3) }, f[NMAX];
        char fam[NMAX];
        eval_ok(ws, th, 0);
        EXPECT(flex_nmodes(ws) == 1 + cases[c].nflex, "%d modes, want %d", flex_nmodes(ws), 1 + cases[c].nflex);
        int nf = flexible_modes(ws, f, fam);
        EXPECT(nf == cases[c].nflex, "%d flexible modes", nf);
        for (int m = 0; m < nf && m < cases[c].nflex; m++) {
            NEAR(cases[c].f[m], f[m], 5e-5, "mode %d", m);
            EXPECT(fam[m] == cases[c].fam[m], "mode %d family %c, want %c", m, fam[m], cases[c].fam[m]);
        }
        const double *q;
        EXPECT(flex_static_deflection(ws, &q) == FLEX_OK, "static deflection");
        for (int d = 0; d < cases[c].ndefl; d++)
            NEAR(cases[c].defl[d], q[flex_arm_coord_index(arm, cases[c].defl_name[d])], 5e-5, "%s",
                 cases[c].defl_name[d]);
        /* the sag lies in the arm's plane: nothing out of it, the rotors stay where held */
        static const char *const still[] = { "vy2", "phx2", "phz2", "vy3", "phx3", "phz3", "th1", "th2", "th3" };
        for (size_t s = 0; s < sizeof still / sizeof still[0]; s++)
            NEAR(0, q[flex_arm_coord_index(arm, still[s])], 1e-12, "%s", still[s]);
    }
    /* g -> 0: the table without gravity, the sag's extra direction massless again */
    static const struct { double th2, th3, f[4]; } table[] = {
        { 90, 0, { 3.9772, 8.2485, 13.7494, 16.6444 } }, { 45, 90, { 2.3564, 8.2651, 11.7701, 12.5723 } } };
    EXPECT(flex_ws_set_locks(ws, 0) == FLEX_OK, "locks");
    set(arm, "g", 1e-9);
    for (size_t c = 0; c < 2; c++) {
        set_ctx("g=1e-9 th=0,%g,%g", table[c].th2, table[c].th3);
        double th[3] = { 0, deg(table[c].th2), deg(table[c].th3) }, f[NMAX];
        char fam[NMAX];
        eval_ok(ws, th, 0);
        int nf = flexible_modes(ws, f, fam);
        EXPECT(nf == 4, "%d flexible modes", nf);
        for (int m = 0; m < 4 && m < nf; m++) NEAR(table[c].f[m], f[m], 5e-5, "mode %d", m);
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

/* ---------------------------------------------------------------- closed forms */

static void test_critical_load(void **state)
{
    (void)state;
    static const double kl[][2] = { { 1, 1 }, { 2, 0.8 }, { 0.6, 1.3 } };
    for (size_t c = 0; c < sizeof kl / sizeof kl[0]; c++) {
        double k = kl[c][0], l = kl[c][1], gc = (-3 + sqrt(9 + 12 * k * l * l)) / 2;
        set_ctx("standing up, k=%g l=%g, g_c=%.6f", k, l, gc);
        flex_arm *arm = reference();
        set(arm, "k", k);
        set(arm, "l", l);
        flex_ws *ws = flex_ws_new(arm);
        EXPECT(flex_ws_set_locks(ws, 0x6) == FLEX_OK, "locks");
        double th[3] = { 0, 0, 0 };
        /* the lowest t and r eigenvalues fall linearly to zero: their zero, from two loads just
         * below, is the critical load */
        double lam[2][2];
        for (int s = 0; s < 2; s++) {
            set(arm, "g", gc * (s ? 0.9999 : 0.9998));
            eval_ok(ws, th, 0);
            int got_t = 0, got_r = 0;
            for (int m = 0; m < flex_nmodes(ws); m++) {
                double lm = flex_eigenvalues(ws)[m];
                if (lm == 0) continue;
                if (mode_family(ws, m) == 't' && !got_t++) lam[s][0] = lm;
                if (mode_family(ws, m) == 'r' && !got_r++) lam[s][1] = lm;
            }
            EXPECT(got_t && got_r, "no t or r flexible mode");
        }
        for (int f = 0; f < 2; f++) {
            double g1 = gc * 0.9998, g2 = gc * 0.9999;
            double zero = g2 - lam[1][f] * (g2 - g1) / (lam[1][f] - lam[0][f]);
            NEAR(gc, zero, 1e-6 * gc, "zero of the lowest %c eigenvalue", f ? 'r' : 't');
            EXPECT(lam[1][f] > 0 && lam[1][f] < 1e-3, "lowest %c eigenvalue %g just below g_c", f ? 'r' : 't', lam[1][f]);
        }
        set(arm, "g", gc * 1.001);
        flex_status st = flex_eval(ws, th, 0);
        EXPECT(st == FLEX_EBUCKLED, "past g_c: status %d (%s), want buckled", st, flex_ws_errmsg(ws));
        EXPECT(flex_nmodes(ws) == 0 && flex_freqs(ws) == NULL, "a buckled evaluation leaves results");
        EXPECT(strstr(flex_ws_errmsg(ws), "critical load") != NULL, "message: %s", flex_ws_errmsg(ws));
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    end_test();
}

/* A rigid pendulum: joint about y, arm L along x (z = -L sin a), mass m, gear k_g; rotor braked. */
static void test_gear_pendulum(void **state)
{
    (void)state;
    static const char text[] =
        "param J 0.3\nparam kg 20\nparam L 1.2\nparam m 0.8\nparam g 0.5\ngravity g\n"
        "joint th1 axis=y inertia=J gear=kg\nrigid x=L\nbody b mass=m\n";
    static const struct { double kg, L, m, g; } cases[] = { { 20, 1.2, 0.8, 0.5 }, { 3, 0.5, 2, 1.5 }, { 100, 2, 0.1, 9.81 } };
    static const double angles[] = { 90, -90, 30, -45, 150, 0 };
    flex_arm *arm = arm_text(text);
    flex_ws *ws = flex_ws_new(arm);
    EXPECT(flex_ws_set_locks(ws, 0x1) == FLEX_OK, "lock");
    int link = flex_arm_coord_index(arm, "th1");
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double kg = cases[c].kg, L = cases[c].L, m = cases[c].m, g = cases[c].g, mgl = m * g * L;
        set(arm, "kg", kg);
        set(arm, "L", L);
        set(arm, "m", m);
        set(arm, "g", g);
        for (size_t a = 0; a < sizeof angles / sizeof angles[0]; a++) {
            set_ctx("pendulum kg=%g L=%g m=%g g=%g at %g deg", kg, L, m, g, angles[a]);
            double th = deg(angles[a]), q = 0;
            for (int it = 0; it < 100; it++)   /* k_g q = m g L cos(a + q) */
                q -= (kg * q - mgl * cos(th + q)) / (kg + mgl * sin(th + q));
            double w2 = (kg + mgl * sin(th + q)) / (m * L * L);
            if (angles[a] == 90) NEAR((kg + mgl) / (m * L * L), w2, 1e-12 * w2, "hanging closed form");
            if (angles[a] == -90) NEAR((kg - mgl) / (m * L * L), w2, 1e-12 * w2, "standing closed form");
            eval_ok(ws, &th, 0);
            EXPECT(flex_nmodes(ws) == 1, "%d modes", flex_nmodes(ws));
            NEAR(w2, flex_eigenvalues(ws)[0], 1e-10 * w2, "omega^2");
            const double *qs;
            EXPECT(flex_static_deflection(ws, &qs) == FLEX_OK, "deflection");
            NEAR(q, qs[link], 1e-12, "link side's static angle");
        }
    }
    /* standing on a gear too soft to hold it: buckled */
    set_ctx("standing, k_g < m g L");
    set(arm, "kg", 0.5);
    set(arm, "L", 1);
    set(arm, "m", 1);
    set(arm, "g", 1);
    double th = deg(-90);
    EXPECT(flex_eval(ws, &th, 0) == FLEX_EBUCKLED, "status: %s", flex_ws_errmsg(ws));
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

static void test_vertical_cantilever(void **state)
{
    (void)state;
    static const char text[] =
        "param kb 2\nparam L 0.8\nparam a 0.5\nparam m 1.5\nparam g 0\ngravity g\n"
        "joint base axis=z inertia=1\nrotate axis=y angle=-90\n"
        "flex beam length=L kb=kb kt=3\nrigid x=a\nbody tip mass=m\n";
    flex_arm *arm = arm_text(text);
    flex_ws *ws = flex_ws_new(arm);
    EXPECT(flex_ws_set_locks(ws, 0x1) == FLEX_OK, "lock");
    double kb = 2, L = 0.8, a = 0.5, m = 1.5, gc = kb * L * L / (m * a), th = 0.3;
    static const double frac[] = { 0, 0.3, 0.9, 0.999, 0.999999 };
    for (size_t i = 0; i < sizeof frac / sizeof frac[0]; i++) {
        double g = frac[i] * gc, mga = m * g * a;
        set_ctx("vertical cantilever g = %g g_c", frac[i]);
        set(arm, "g", g);
        eval_ok(ws, &th, 0);
        double w2 = 12 * kb * (L * L * kb - mga) / (m * (4 * L * L * kb - mga + 12 * a * L * kb + 12 * a * a * kb));
        EXPECT(flex_nmodes(ws) == 2, "%d modes (one per bending plane)", flex_nmodes(ws));
        for (int md = 0; md < flex_nmodes(ws) && md < 2; md++)
            NEAR(w2, flex_eigenvalues(ws)[md], 1e-9 * 12 * kb / m, "omega^2 of mode %d", md);
    }
    set_ctx("vertical cantilever past g_c");
    set(arm, "g", 1.001 * gc);
    EXPECT(flex_eval(ws, &th, 0) == FLEX_EBUCKLED, "status: %s", flex_ws_errmsg(ws));
    /* the legacy linearization misses the loss of stability: a linear end rotation lowers nothing */
    set_ctx("vertical cantilever past g_c, legacy");
    EXPECT(flex_arm_set_gravity_pose(arm, FLEX_POSE_UNDEFLECTED) == FLEX_OK, "pose");
    eval_ok(ws, &th, 0);
    EXPECT(flex_eigenvalues(ws)[0] > 0, "legacy lowest eigenvalue %g", flex_eigenvalues(ws)[0]);
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

static void test_horizontal_cantilever(void **state)
{
    (void)state;
    static const char text[] =
        "param EI 1.7\nparam L 1.3\nparam m 0.6\nparam g 0\ngravity g\n"
        "joint base axis=z inertia=1\nflex beam length=L ei=EI gj=0.9\nbody tip mass=m\n";
    static const struct { double ei, L, m, g; } cases[] = { { 1.7, 1.3, 0.6, 0.4 }, { 10, 0.5, 2, 9.81 }, { 0.3, 2, 0.1, 0.05 } };
    flex_arm *arm = arm_text(text);
    flex_ws *ws = flex_ws_new(arm);
    EXPECT(flex_ws_set_locks(ws, 0x1) == FLEX_OK, "lock");
    int vz = flex_arm_coord_index(arm, "vzbeam"), phy = flex_arm_coord_index(arm, "phybeam");
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        set_ctx("horizontal cantilever EI=%g L=%g m=%g g=%g", cases[c].ei, cases[c].L, cases[c].m, cases[c].g);
        set(arm, "EI", cases[c].ei);
        set(arm, "L", cases[c].L);
        set(arm, "m", cases[c].m);
        set(arm, "g", 0);
        double th = 0.7, f0[2], L = cases[c].L, w = cases[c].m * cases[c].g;
        eval_ok(ws, &th, 0);
        f0[0] = mode_freq(ws, 0);
        f0[1] = mode_freq(ws, 1);
        /* kb = EI / L^3 per plane: w^2 = 3 EI / (m L^3) */
        NEAR(sqrt(3 * cases[c].ei / (cases[c].m * L * L * L)), f0[0], 1e-12 * f0[0], "frequency from ei=");
        set(arm, "g", cases[c].g);
        eval_ok(ws, &th, 0);
        const double *q;
        EXPECT(flex_static_deflection(ws, &q) == FLEX_OK, "deflection");
        double sag = w * L * L * L / (3 * cases[c].ei);
        NEAR(-sag, q[vz], 1e-12 * sag, "tip sag m g L^3 / 3EI");
        NEAR(w * L * L / (2 * cases[c].ei), q[phy], 1e-12 * sag / L, "end slope m g L^2 / 2EI");
        double pos[3];
        EXPECT(flex_body_frame(ws, 0, pos, NULL) == FLEX_OK, "frame");
        NEAR(-sag, pos[2], 1e-12 * sag, "tip height at the sagged pose");
        EXPECT(flex_nmodes(ws) == 2, "%d modes", flex_nmodes(ws));
        for (int md = 0; md < 2; md++) NEAR(f0[md], mode_freq(ws, md), 1e-12 * f0[md], "mode %d unchanged by gravity", md);
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

/* ---------------------------------------------------------------- invariance */

/* An independent linearization: V and the body poses from the public kinematics
 * (flex_body_pose), in a parametrization of the link-end rotations of our own choosing, by
 * finite differences of fourth order; equilibrium by Newton on them; condensation by an
 * eigen-decomposition of M; frequencies from LAPACK. */
typedef struct {
    const flex_arm *arm;
    const double *kel;     /* elastic stiffness in the library's coordinates (from g = 0) */
    double theta[FLEX_MAX_JOINTS];
    double g, rotor[FLEX_MAX_COORDS];   /* rotor inertia on each coordinate */
    int n, tait_bryan;     /* 0: rotation vectors (the library's), 1: R = Rx(a) Ry(b) Rz(c) */
    int nf, free_c[NMAX];  /* free in the static solve: the deflections */
    int na, active[NMAX];  /* in the eigenproblem: free joints and deflections */
} indep;

static void mat3(const double a[9], const double b[9], double c[9])
{
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) c[i + 3 * j] = a[i] * b[3 * j] + a[i + 3] * b[1 + 3 * j] + a[i + 6] * b[2 + 3 * j];
}

static void axis_rot(int axis, double t, double r[9])
{
    int b = (axis + 1) % 3, d = (axis + 2) % 3;
    for (int i = 0; i < 9; i++) r[i] = 0;
    r[axis + 3 * axis] = 1;
    r[b + 3 * b] = r[d + 3 * d] = cos(t);
    r[d + 3 * b] = sin(t);
    r[b + 3 * d] = -sin(t);
}

/* log of a rotation matrix: the rotation vector */
static void rot_log(const double r[9], double phi[3])
{
    double v[3] = { (r[5] - r[7]) / 2, (r[6] - r[2]) / 2, (r[1] - r[3]) / 2 };   /* sin(t) axis */
    double s = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), c = (r[0] + r[4] + r[8] - 1) / 2;
    double t = atan2(s, c), f = s < 1e-4 ? 1 + t * t / 6 + 7 * t * t * t * t / 360 : t / s;
    for (int k = 0; k < 3; k++) phi[k] = f * v[k];
}

/* Our coordinates x (n) to the library's q: end rotations through the chosen parametrization. */
static void to_library(const indep *p, const double *x, double *q, double *theta)
{
    memcpy(q, x, (size_t)p->n * sizeof *q);
    memcpy(theta, p->theta, sizeof p->theta);
    for (int c = 0; c < p->n; c++) {
        int j = 0;
        flex_arm_coord_joint(p->arm, c, &j);
        const char *name = flex_arm_coord_name(p->arm, c);
        if (j > 0 && !strstr(name, "_rotor")) theta[j - 1] += x[c];
        if (p->tait_bryan && strncmp(name, "phx", 3) == 0) {   /* phx, phy, phz follow each other */
            double rx[9], ry[9], rz[9], t[9], r[9];
            axis_rot(0, x[c], rx);
            axis_rot(1, x[c + 1], ry);
            axis_rot(2, x[c + 2], rz);
            mat3(rx, ry, t);
            mat3(t, rz, r);
            rot_log(r, &q[c]);
        }
    }
}

static double energy(const indep *p, const double *x)
{
    double q[NMAX], th[FLEX_MAX_JOINTS], e = 0;
    to_library(p, x, q, th);
    for (int i = 0; i < p->n; i++)
        for (int j = 0; j < p->n; j++) e += 0.5 * q[i] * p->kel[i + p->n * j] * q[j];
    for (int b = 0; b < flex_arm_nbodies(p->arm); b++) {
        double pos[3], m;
        char name[64];
        flex_body_pose(p->arm, th, q, b, pos, NULL);
        snprintf(name, sizeof name, "%s", flex_arm_body_name(p->arm, b));
        m = strcmp(name, "tip") == 0 ? 1 : param_value(p->arm, flex_arm_param_index(p->arm, "m"));
        e += p->g * m * pos[2];
    }
    return e;
}

static const double FD4[4] = { 1.0 / 12, -8.0 / 12, 8.0 / 12, -1.0 / 12 };   /* at -2h, -h, h, 2h */
static const double OFF4[4] = { -2, -1, 1, 2 };

/* dV/dx_i and d2V/dx_i dx_j by fourth-order central differences. */
static double d1(const indep *p, const double *x, int i, double h)
{
    double y[NMAX], s = 0;
    memcpy(y, x, (size_t)p->n * sizeof *y);
    for (int a = 0; a < 4; a++) {
        y[i] = x[i] + OFF4[a] * h;
        s += FD4[a] * energy(p, y);
    }
    return s / h;
}

static double d2(const indep *p, const double *x, int i, int j, double h)
{
    double y[NMAX], s = 0;
    memcpy(y, x, (size_t)p->n * sizeof *y);
    if (i == j) {   /* (-f(-2) + 16 f(-1) - 30 f(0) + 16 f(1) - f(2)) / 12 h^2 */
        static const double w[5] = { -1, 16, -30, 16, -1 };
        for (int a = 0; a < 5; a++) {
            y[i] = x[i] + (a - 2) * h;
            s += w[a] * energy(p, y);
        }
        return s / (12 * h * h);
    }
    for (int a = 0; a < 4; a++)
        for (int b = 0; b < 4; b++) {
            y[i] = x[i] + OFF4[a] * h;
            y[j] = x[j] + OFF4[b] * h;
            s += FD4[a] * FD4[b] * energy(p, y);
        }
    return s / (h * h);
}

/* Newton on the free coordinates from x = 0. */
static void indep_equilibrium(const indep *p, double *x)
{
    memset(x, 0, (size_t)p->n * sizeof *x);
    for (int it = 0; it < 30; it++) {
        double h[NMAX * NMAX], gvec[NMAX];
        int nf = p->nf;
        for (int a = 0; a < nf; a++) {
            gvec[a] = -d1(p, x, p->free_c[a], 1e-3);
            for (int b = 0; b <= a; b++) h[a + nf * b] = h[b + nf * a] = d2(p, x, p->free_c[a], p->free_c[b], 1e-3);
        }
        if (LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', nf, 1, h, nf, gvec, nf)) fail_msg("[%s] dposv", g_ctx);
        double smax = 0;
        for (int a = 0; a < nf; a++) {
            x[p->free_c[a]] += gvec[a];
            smax = fmax(smax, fabs(gvec[a]));
        }
        if (smax < 1e-12) return;
    }
    fail_msg("[%s] the independent Newton did not converge", g_ctx);
}

static int condensed_eigenvalues(int na, const double *k, const double *m, double *lam);

/* Flexible eigenvalues (ascending, the nonzero ones) of the linearization at x. */
static int indep_eigenvalues(const indep *p, const double *x, double *lam)
{
    int na = p->na, nb = flex_arm_nbodies(p->arm);
    double k[NMAX * NMAX], m[NMAX * NMAX] = { 0 };
    for (int a = 0; a < na; a++)
        for (int b = 0; b <= a; b++) k[a + na * b] = k[b + na * a] = d2(p, x, p->active[a], p->active[b], 1e-3);
    for (int a = 0; a < na; a++) m[a + na * a] = p->rotor[p->active[a]];
    /* M = sum m Jv^T Jv + Jw^T I Jw, the Jacobians from differences of the poses */
    for (int b = 0; b < nb; b++) {
        double jv[3 * NMAX], jw[3 * NMAX], q[NMAX], th[FLEX_MAX_JOINTS], p0[3], r0[9];
        to_library(p, x, q, th);
        flex_body_pose(p->arm, th, q, b, p0, r0);
        for (int a = 0; a < na; a++) {
            double dp[3] = { 0, 0, 0 }, dr[9] = { 0 }, y[NMAX], hh = 1e-3;
            memcpy(y, x, (size_t)p->n * sizeof *y);
            for (int s = 0; s < 4; s++) {
                double pos[3], rot[9];
                y[p->active[a]] = x[p->active[a]] + OFF4[s] * hh;
                to_library(p, y, q, th);
                flex_body_pose(p->arm, th, q, b, pos, rot);
                for (int i = 0; i < 3; i++) dp[i] += FD4[s] * pos[i] / hh;
                for (int i = 0; i < 9; i++) dr[i] += FD4[s] * rot[i] / hh;
            }
            double wx[9];   /* [w]x = dR R^T */
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) {
                    wx[i + 3 * j] = 0;
                    for (int l = 0; l < 3; l++) wx[i + 3 * j] += dr[i + 3 * l] * r0[j + 3 * l];
                }
            for (int i = 0; i < 3; i++) jv[3 * a + i] = dp[i];
            jw[3 * a] = wx[5];
            jw[3 * a + 1] = wx[6];
            jw[3 * a + 2] = wx[1];
        }
        const char *name = flex_arm_body_name(p->arm, b);
        double mass = strcmp(name, "tip") == 0 ? 1 : param_value(p->arm, flex_arm_param_index(p->arm, "m"));
        double jt = strcmp(name, "tip") == 0 ? param_value(p->arm, flex_arm_param_index(p->arm, "jtip")) : 0;
        double jx = strcmp(name, "tip") == 0 ? param_value(p->arm, flex_arm_param_index(p->arm, "jtipx")) : 0;
        double il[3] = { jx, jt, jt }, iw[9];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                iw[i + 3 * j] = 0;
                for (int l = 0; l < 3; l++) iw[i + 3 * j] += r0[i + 3 * l] * il[l] * r0[j + 3 * l];
            }
        for (int a = 0; a < na; a++)
            for (int c = 0; c < na; c++) {
                double s = 0;
                for (int i = 0; i < 3; i++) {
                    s += mass * jv[3 * a + i] * jv[3 * c + i];
                    for (int j = 0; j < 3; j++) s += jw[3 * a + i] * iw[i + 3 * j] * jw[3 * c + j];
                }
                m[a + na * c] += s;
            }
    }
    return condensed_eigenvalues(na, k, m, lam);
}

/* Nonzero eigenvalues (ascending) of K x = lambda M x (na x na) with M's null space condensed:
 * in M's eigenbasis, kept (range) and massless directions, a Schur complement of K. */
static int condensed_eigenvalues(int na, const double *k, const double *m, double *lam)
{
    double v[NMAX * NMAX], w[NMAX];
    memcpy(v, m, sizeof(double) * (size_t)(na * na));
    LAPACKE_dsyev(LAPACK_COL_MAJOR, 'V', 'L', na, v, na, w);
    int r = 0, z = 0, keep[NMAX], drop[NMAX];
    for (int i = 0; i < na; i++) {
        if (w[i] > 1e-8 * w[na - 1]) keep[r++] = i;
        else drop[z++] = i;
    }
    double kt[NMAX * NMAX], tmp[NMAX * NMAX];   /* V^T K V */
    for (int i = 0; i < na; i++)
        for (int j = 0; j < na; j++) {
            tmp[i + na * j] = 0;
            for (int l = 0; l < na; l++) tmp[i + na * j] += k[i + na * l] * v[l + na * j];
        }
    for (int i = 0; i < na; i++)
        for (int j = 0; j < na; j++) {
            kt[i + na * j] = 0;
            for (int l = 0; l < na; l++) kt[i + na * j] += v[l + na * i] * tmp[l + na * j];
        }
    double kaa[NMAX * NMAX], kab[NMAX * NMAX], kbb[NMAX * NMAX], maa[NMAX * NMAX] = { 0 };
    for (int i = 0; i < r; i++) {
        for (int j = 0; j < r; j++) kaa[i + r * j] = kt[keep[i] + na * keep[j]];
        for (int j = 0; j < z; j++) kab[j + z * i] = kt[drop[j] + na * keep[i]];
        maa[i + r * i] = w[keep[i]];
    }
    for (int i = 0; i < z; i++)
        for (int j = 0; j < z; j++) kbb[i + z * j] = kt[drop[i] + na * drop[j]];
    if (z > 0) {
        double y[NMAX * NMAX];
        memcpy(y, kab, sizeof(double) * (size_t)(z * r));
        if (LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', z, r, kbb, z, y, z)) fail_msg("[%s] condensation", g_ctx);
        for (int i = 0; i < r; i++)
            for (int j = 0; j < r; j++)
                for (int l = 0; l < z; l++) kaa[i + r * j] -= kab[l + z * i] * y[l + z * j];
    }
    double ev[NMAX];
    LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'N', 'L', r, kaa, r, maa, r, ev);
    int nf = 0;
    for (int i = 0; i < r; i++)
        if (fabs(ev[i]) > 1e-8) lam[nf++] = ev[i];
    return nf;
}

static void test_invariance(void **state)
{
    (void)state;
    static const struct { double th2, th3, jtip, jtipx; } cases[] = {
        { 56.27, 62.20, 0, 0 }, { 90, 0, 0, 0 }, { 40, 100, 0.02, 0.01 } };
    double worst = 0, worst_undeflected = 0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        flex_arm *arm = reference();
        set(arm, "jtip", cases[c].jtip);
        set(arm, "jtipx", cases[c].jtipx);
        flex_ws *ws = flex_ws_new(arm);
        EXPECT(flex_ws_set_locks(ws, 0x6) == FLEX_OK, "locks");
        double th[3] = { 0.4, deg(cases[c].th2), deg(cases[c].th3) }, kel[NMAX * NMAX];
        eval_ok(ws, th, 0);   /* g = 0: K is the elastic stiffness */
        int n = flex_arm_ncoords(arm);
        memcpy(kel, flex_stiffness_matrix(ws), sizeof(double) * (size_t)(n * n));
        set(arm, "g", 0.3);
        eval_ok(ws, th, 0);
        double lib[NMAX];
        int nl = 0;
        for (int m = 0; m < flex_nmodes(ws); m++)
            if (flex_eigenvalues(ws)[m] != 0) lib[nl++] = flex_eigenvalues(ws)[m];
        indep p = { .arm = arm, .kel = kel, .g = 0.3, .n = n };
        memcpy(p.theta, th, sizeof th);
        p.rotor[flex_arm_coord_index(arm, "th1")] = param_value(arm, flex_arm_param_index(arm, "j1"));
        for (int i = 0; i < n; i++) {
            int j = 0;
            flex_arm_coord_joint(arm, i, &j);
            if (j == 0) p.free_c[p.nf++] = i;
            if (j == 0 || i == flex_arm_coord_index(arm, "th1")) p.active[p.na++] = i;
        }
        for (int tb = 0; tb < 2; tb++) {
            set_ctx("th=0.4 rad,%g,%g jtip=%g jtipx=%g, %s", cases[c].th2, cases[c].th3, cases[c].jtip, cases[c].jtipx,
                    tb ? "Tait-Bryan angles" : "rotation vectors");
            p.tait_bryan = tb;
            double x[NMAX], lam[NMAX];
            indep_equilibrium(&p, x);
            int ni = indep_eigenvalues(&p, x, lam);
            EXPECT(ni == nl, "%d flexible modes, the library %d", ni, nl);
            for (int m = 0; m < ni && m < nl; m++) {
                double rel = fabs(sqrt(lam[m]) - sqrt(lib[m])) / sqrt(lib[m]);
                worst = fmax(worst, rel);
                EXPECT(rel < 1e-8, "mode %d: independent %.12g, library %.12g (rel %.2g)", m, sqrt(lam[m]), sqrt(lib[m]), rel);
            }
        }
        /* at the undeflected pose (no equilibrium) the two parametrizations disagree */
        double x0[NMAX] = { 0 }, la[NMAX], lb[NMAX];
        p.tait_bryan = 0;
        int na0 = indep_eigenvalues(&p, x0, la);
        if (c == 0) {   /* what the exact rotation does to the undeflected linearization */
            printf("undeflected pose, exact end rotations, th=0.4 rad,%g,%g:", cases[c].th2, cases[c].th3);
            for (int m = 0; m < na0; m++) printf(" %.4f", la[m] < 0 ? -sqrt(-la[m]) : sqrt(la[m]));
            printf("\n");
        }
        p.tait_bryan = 1;
        int nb0 = indep_eigenvalues(&p, x0, lb);
        double diff = 0;
        for (int m = 0; m < na0 && m < nb0; m++) diff = fmax(diff, fabs(sqrt(fabs(la[m])) - sqrt(fabs(lb[m]))) / sqrt(fabs(la[m])));
        worst_undeflected = fmax(worst_undeflected, diff);
        EXPECT(diff > 1e-3, "undeflected pose: the parametrizations agree to %.2g", diff);
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    printf("invariance: worst relative frequency difference at the equilibrium %.2g, at the undeflected pose %.2g\n",
           worst, worst_undeflected);
    end_test();
}

/* Where M is evaluated: with K at the equilibrium, M at the sagged pose (the library's choice)
 * against M at the undeflected pose, which mixes two points and is no linearization at all. */
static void test_mass_pose(void **state)
{
    (void)state;
    static const double configs[][2] = { { 56.27, 62.20 }, { 90, 0 }, { 111.82, 36.23 }, { 77.64, 25.95 } };
    double worst = 0;
    for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
        set_ctx("M at q* or at 0, th=0,%g,%g, g=0.3, joints 2,3 locked", configs[c][0], configs[c][1]);
        flex_arm *arm = reference();
        flex_ws *ws = flex_ws_new(arm);
        flex_ws_set_locks(ws, 0x6);
        int n = flex_arm_ncoords(arm), na = 0, act[NMAX];
        for (int i = 0; i < n; i++) {
            int j = 0;
            flex_arm_coord_joint(arm, i, &j);
            if (j == 0 || i == flex_arm_coord_index(arm, "th1")) act[na++] = i;
        }
        double th[3] = { 0, deg(configs[c][0]), deg(configs[c][1]) }, m0[NMAX * NMAX], ms[NMAX * NMAX], ks[NMAX * NMAX];
        eval_ok(ws, th, 0);
        for (int a = 0; a < na; a++)
            for (int b = 0; b < na; b++) m0[a + na * b] = flex_mass_matrix(ws)[act[a] + n * act[b]];
        set(arm, "g", 0.3);
        eval_ok(ws, th, 0);
        for (int a = 0; a < na; a++)
            for (int b = 0; b < na; b++) {
                ms[a + na * b] = flex_mass_matrix(ws)[act[a] + n * act[b]];
                ks[a + na * b] = flex_stiffness_matrix(ws)[act[a] + n * act[b]];
            }
        double lib[NMAX], ls[NMAX], l0[NMAX];
        int nl = 0;
        for (int m = 0; m < flex_nmodes(ws); m++)
            if (flex_eigenvalues(ws)[m] != 0) lib[nl++] = flex_eigenvalues(ws)[m];
        int ns = condensed_eigenvalues(na, ks, ms, ls), n0 = condensed_eigenvalues(na, ks, m0, l0);
        EXPECT(ns == nl, "%d modes, the library %d", ns, nl);
        for (int m = 0; m < ns && m < nl; m++) NEAR(lib[m], ls[m], 1e-9 * lib[m], "M(q*): mode %d", m);
        EXPECT(n0 == nl - 1, "M(0) keeps %d modes (the sag's extra direction is massless there)", n0);
        printf("M at the undeflected pose with K(q*), th=0,%g,%g:", configs[c][0], configs[c][1]);
        for (int m = 0; m < n0 && m < ns; m++) {
            double d = sqrt(l0[m] / ls[m]) - 1;
            worst = fmax(worst, fabs(d));
            printf(" %+.1f%%", 100 * d);
        }
        printf("\n");
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    EXPECT(worst > 0.05, "M's pose barely matters (%.3g)", worst);
    end_test();
}

/* ---------------------------------------------------------------- sensitivities */

static void check_sensitivities(flex_arm *arm, flex_ws *ws, const double *th, const char *const *names, size_t np)
{
    char base[CTX_CAP];
    snprintf(base, sizeof base, "%s", g_ctx);
    for (size_t k = 0; k < np; k++) {
        int pi = flex_arm_param_index(arm, names[k]);
        double p0 = param_value(arm, pi), h = 1e-5 * fmax(fabs(p0), 1e-2), dl[NMAX], lp[NMAX], lm[NMAX];
        set_ctx("%s, d lambda / d %s", base, names[k]);
        eval_ok(ws, th, FLEX_WANT_SHAPES);
        int nm = flex_nmodes(ws);
        flex_status st = flex_eigen_sensitivity(ws, pi, dl);
        EXPECT(st == FLEX_OK, "sensitivity: %s", flex_ws_errmsg(ws));
        EXPECT(param_value(arm, pi) == p0, "the arm was changed");
        set(arm, names[k], p0 + h);
        eval_ok(ws, th, 0);
        EXPECT(flex_nmodes(ws) == nm, "mode count changed");
        memcpy(lp, flex_eigenvalues(ws), (size_t)nm * sizeof *lp);
        set(arm, names[k], p0 - h);
        eval_ok(ws, th, 0);
        memcpy(lm, flex_eigenvalues(ws), (size_t)nm * sizeof *lm);
        set(arm, names[k], p0);
        double scale = 0;
        for (int m = 0; m < nm; m++) scale = fmax(scale, fabs(lp[m]));
        for (int m = 0; m < nm; m++)
            NEAR((lp[m] - lm[m]) / (2 * h), dl[m], 1e-5 * scale / fmax(fabs(p0), 1e-2), "mode %d", m);
    }
    set_ctx("%s", base);
}

static void test_sensitivities_fd(void **state)
{
    (void)state;
    static const char *const names[] = { "k", "kt", "m", "jtip", "l", "g", "kt3", "kg1", "kg2", "jtipx", "j1" };
    static const struct { double g, kg1, kg2, jtip, jtipx; unsigned locks; double th[3]; } cases[] = {
        { 0.3, 5, 40, 0.02, 0.01, 0x6, { 0, 56.27, 62.20 } },
        { 0.3, 5, 40, 0.02, 0.01, 0x0, { 0.5, 120, 30 } },
        { 0.15, 2, 8, 0.01, 0.005, 0x4, { 1, 75, -40 } },
        { 0, 5, 40, 0.02, 0.01, 0x0, { 0.3, 60, 60 } },
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        flex_arm *arm = reference();
        set(arm, "g", cases[c].g);
        set(arm, "kg1", cases[c].kg1);
        set(arm, "kg2", cases[c].kg2);
        set(arm, "jtip", cases[c].jtip);
        set(arm, "jtipx", cases[c].jtipx);
        flex_ws *ws = flex_ws_new(arm);
        EXPECT(flex_ws_set_locks(ws, cases[c].locks) == FLEX_OK, "locks");
        double th[3] = { cases[c].th[0], deg(cases[c].th[1]), deg(cases[c].th[2]) };
        set_ctx("g=%g kg1=%g kg2=%g locks 0x%x", cases[c].g, cases[c].kg1, cases[c].kg2, cases[c].locks);
        check_sensitivities(arm, ws, th, names, sizeof names / sizeof names[0]);
        /* a rigid drive (+inf) has no sensitivity: refused, with the reason */
        eval_ok(ws, th, FLEX_WANT_SHAPES);
        double dl[NMAX];
        flex_status st = flex_eigen_sensitivity(ws, flex_arm_param_index(arm, "kg3"), dl);
        EXPECT(st == FLEX_EVALUE && strstr(flex_ws_errmsg(ws), "not finite"), "kg3=inf: status %d (%s)", st,
               flex_ws_errmsg(ws));
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    end_test();
}

/* ---------------------------------------------------------------- drives and tip inertia */

static void test_rigid_gear(void **state)
{
    (void)state;
    /* the reference arm (gears at inf) against the same arm written without gears */
    static const char plain[] =
        "param j1 0.01342\nparam j2 0.03728\nparam j3 0.01342\nparam m 0.3846\nparam l 1.0\n"
        "param k 1.0\nparam kt 0.75\nparam jtip 0.02\nparam kt3 1\nparam g 0.2\n"
        "gravity g\n"
        "joint th1 axis=z inertia=j1\nrigid z=1\njoint th2 axis=y offset=-90 inertia=j2\n"
        "flex 2 length=l kb=k kt=kt\nbody elbow mass=m\njoint th3 axis=y inertia=j3\n"
        "flex 3 length=1 kb=1 kt=kt3\nbody tip mass=1 iyy=jtip izz=jtip\n";
    flex_arm *ref = reference(), *pl = arm_text(plain);
    set(ref, "jtip", 0.02);
    set(ref, "g", 0.2);
    flex_ws *wr = flex_ws_new(ref), *wp = flex_ws_new(pl);
    set_ctx("rigid gears");
    for (int j = 1; j <= 3; j++) {
        char name[16];
        snprintf(name, sizeof name, "th%d", j);
        EXPECT(flex_arm_joint_input(ref, j) == flex_arm_coord_index(ref, name), "input of joint %d", j);
    }
    EXPECT(flex_arm_coord_index(ref, "th1_rotor") == 13, "rotors numbered after the paper's 13 coordinates");
    static const unsigned locks[] = { 0, 0x6, 0x1, 0x7 };
    static const double configs[][3] = { { 0, 60, 60 }, { 0.3, 100, -30 }, { -1, 30, 120 } };
    for (size_t l = 0; l < 4; l++)
        for (size_t c = 0; c < 3; c++) {
            set_ctx("locks 0x%x at %g,%g,%g", locks[l], configs[c][0], configs[c][1], configs[c][2]);
            double th[3] = { configs[c][0], deg(configs[c][1]), deg(configs[c][2]) };
            flex_ws_set_locks(wr, locks[l]);
            flex_ws_set_locks(wp, locks[l]);
            eval_ok(wr, th, FLEX_WANT_SHAPES);
            eval_ok(wp, th, FLEX_WANT_SHAPES);
            EXPECT(flex_nmodes(wr) == flex_nmodes(wp), "%d modes, %d without gears", flex_nmodes(wr), flex_nmodes(wp));
            for (int m = 0; m < flex_nmodes(wr) && m < flex_nmodes(wp); m++) {
                EXPECT(mode_freq(wr, m) == mode_freq(wp, m), "mode %d: %.17g, without gears %.17g", m, mode_freq(wr, m),
                       mode_freq(wp, m));
                const double *a = mode_shape(wr, m);
                for (int j = 1; j <= 3; j++) {   /* a tied rotor turns with its link */
                    char r[16], s[16];
                    snprintf(r, sizeof r, "th%d_rotor", j);
                    snprintf(s, sizeof s, "th%d", j);
                    EXPECT(a[flex_arm_coord_index(ref, r)] == a[flex_arm_coord_index(ref, s)], "mode %d: %s", m, r);
                }
            }
        }
    /* a finite stiff drive converges to the rigid one; the input moves to the rotor */
    set_ctx("kg1 = 1e8 against inf");
    double th[3] = { 0, deg(60), deg(60) };
    flex_ws_set_locks(wr, 0);
    eval_ok(wr, th, 0);
    double rigid[NMAX];
    int nr = flex_nmodes(wr);
    memcpy(rigid, flex_freqs(wr), (size_t)nr * sizeof *rigid);
    set(ref, "kg1", 1e8);
    EXPECT(flex_arm_joint_input(ref, 1) == flex_arm_coord_index(ref, "th1_rotor"), "input of a compliant drive");
    eval_ok(wr, th, 0);
    /* the gear acts in series with the links: no new direction of inertia, no new mode */
    EXPECT(flex_nmodes(wr) == nr, "%d modes, want %d", flex_nmodes(wr), nr);
    for (int m = 0; m < nr && m < flex_nmodes(wr); m++) NEAR(rigid[m], mode_freq(wr, m), 1e-6 * (1 + fabs(rigid[m])), "mode %d", m);
    set(ref, "kg1", INFINITY);
    EXPECT(flex_arm_joint_input(ref, 1) == flex_arm_coord_index(ref, "th1"), "rigid again");
    /* values: +inf only where a gear takes it */
    set_ctx("values");
    EXPECT(flex_arm_set(ref, "kg1", -1) == FLEX_EVALUE, "negative gear");
    EXPECT(flex_arm_set(ref, "kg1", NAN) == FLEX_EVALUE, "NaN gear");
    EXPECT(flex_arm_set(ref, "kg1", -INFINITY) == FLEX_EVALUE, "-inf gear");
    EXPECT(flex_arm_set(ref, "k", INFINITY) == FLEX_EVALUE, "inf link stiffness");
    EXPECT(strstr(flex_arm_errmsg(ref), "=inf (parameter k)") != NULL, "message: %s", flex_arm_errmsg(ref));
    double v;
    EXPECT(flex_arm_get(ref, "kg2", &v) == FLEX_OK && v == INFINITY, "kg2 reads inf");
    flex_ws_free(wr);
    flex_ws_free(wp);
    flex_arm_free(ref);
    flex_arm_free(pl);
    end_test();
}

static void test_tip_axial_inertia(void **state)
{
    (void)state;
    flex_arm *arm = reference();
    flex_ws *ws = flex_ws_new(arm);
    flex_ws_set_locks(ws, 0x6);
    double th[3] = { 0, deg(56.27), deg(62.20) }, dl[NMAX];
    set_ctx("jtipx = 0");
    set(arm, "jtip", 0.02);
    eval_ok(ws, th, FLEX_WANT_SHAPES);
    int n0 = flex_nmodes(ws), kt3 = flex_arm_param_index(arm, "kt3");
    EXPECT(flex_eigen_sensitivity(ws, kt3, dl) == FLEX_OK, "sensitivity");
    for (int m = 0; m < n0; m++) EXPECT(dl[m] == 0, "kt3 moves mode %d by %g without axial tip inertia", m, dl[m]);
    set_ctx("jtipx = 0.01");
    set(arm, "jtipx", 0.01);
    eval_ok(ws, th, FLEX_WANT_SHAPES);
    EXPECT(flex_nmodes(ws) == n0 + 1, "%d modes, want %d (phx3 carries inertia)", flex_nmodes(ws), n0 + 1);
    EXPECT(flex_eigen_sensitivity(ws, kt3, dl) == FLEX_OK, "sensitivity");
    double most = 0;
    for (int m = 0; m < flex_nmodes(ws); m++) most = fmax(most, fabs(dl[m]));
    EXPECT(most > 1, "kt3 barely matters: largest d lambda / d kt3 %g", most);
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

/* ---------------------------------------------------------------- families */

/* The split computed here: rotors by (axis . n)^2, bodies through their Jacobians, frames and
 * tensors, rotation as (w . n)(L . n) in the plane and the rest out of it. */
static double share_here(const flex_arm *arm, const flex_ws *ws, const double *phi, const double *rotor_inertia,
                         const double (*tensor)[9])
{
    int n = flex_arm_ncoords(arm);
    double nrm[3], et = 0, er = 0;
    flex_plane_normal(ws, nrm);
    for (int j = 1; j <= flex_arm_njoints(arm); j++) {
        int c = flex_arm_joint_input(arm, j);
        double jw[3 * NMAX], an = 0;
        flex_body_jacobian(ws, flex_arm_nbodies(arm) - 1, NULL, jw);
        /* the joint's axis: the angular velocity column of its link side on the last body */
        char name[64];
        snprintf(name, sizeof name, "%s", flex_arm_coord_name(arm, c));
        char *r = strstr(name, "_rotor");
        if (r) *r = '\0';
        int l = flex_arm_coord_index(arm, name);
        for (int k = 0; k < 3; k++) an += jw[3 * l + k] * nrm[k];
        double e = rotor_inertia[j - 1] * phi[c] * phi[c];
        er += e * an * an;
        et += e * (1 - an * an);
    }
    for (int b = 0; b < flex_arm_nbodies(arm); b++) {
        double jv[3 * NMAX], jw[3 * NMAX], rot[9], v[3] = { 0 }, w[3] = { 0 }, mass = tensor[b][0];
        flex_body_jacobian(ws, b, jv, jw);
        flex_body_frame(ws, b, NULL, rot);
        for (int c = 0; c < n; c++)
            for (int k = 0; k < 3; k++) {
                v[k] += jv[3 * c + k] * phi[c];
                w[k] += jw[3 * c + k] * phi[c];
            }
        double vn = v[0] * nrm[0] + v[1] * nrm[1] + v[2] * nrm[2];
        et += mass * vn * vn;
        er += mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - vn * vn);
        const double *t = &tensor[b][1];   /* ixx iyy izz ixy ixz iyz */
        double il[9] = { t[0], t[3], t[4], t[3], t[1], t[5], t[4], t[5], t[2] }, L[3];
        for (int i = 0; i < 3; i++) {
            L[i] = 0;
            for (int a = 0; a < 3; a++)
                for (int bb = 0; bb < 3; bb++)
                    for (int k = 0; k < 3; k++) L[i] += rot[i + 3 * a] * il[a + 3 * bb] * rot[k + 3 * bb] * w[k];
        }
        double wn = w[0] * nrm[0] + w[1] * nrm[1] + w[2] * nrm[2], ln = L[0] * nrm[0] + L[1] * nrm[1] + L[2] * nrm[2];
        er += wn * ln;
        et += w[0] * L[0] + w[1] * L[1] + w[2] * L[2] - wn * ln;
    }
    return fmin(1, fmax(0, et / (et + er)));
}

/* An arm with every axis tilted: the reference layout, a full tip tensor, tilts as parameters. */
static const char tilted_text[] =
    "param t1 0\nparam t2 0\nparam t3 0\nparam t4 0\n"
    "joint th1 axis=z inertia=0.01342\nrigid z=1\nrotate axis=x angle=t1\n"
    "joint th2 axis=y offset=-90 inertia=0.03728\nflex 2 length=1 kb=1 kt=0.75\nbody elbow mass=0.3846\n"
    "rotate axis=x angle=t2\nrotate axis=z angle=t3\n"
    "joint th3 axis=y inertia=0.01342\nflex 3 length=1 kby=1 kbz=1.2 kt=1\nrotate axis=y angle=t4\n"
    "body tip mass=1 ixx=0.01 iyy=0.02 izz=0.03 ixy=0.004 ixz=-0.003 iyz=0.002\n";

static void test_tshare_exact(void **state)
{
    (void)state;
    static const double rotor[3] = { 0.01342, 0.03728, 0.01342 };
    static const double tensor[2][9] = { { 0.3846, 0, 0, 0, 0, 0, 0 }, { 1, 0.01, 0.02, 0.03, 0.004, -0.003, 0.002 } };
    static const double tilts[][4] = { { 0, 0, 0, 0 }, { 3, 0, 0, 0 }, { 0, 10, 5, 0 }, { 2, -4, 7, 20 } };
    flex_arm *arm = arm_text(tilted_text);
    flex_ws *ws = flex_ws_new(arm);
    for (size_t t = 0; t < sizeof tilts / sizeof tilts[0]; t++) {
        set(arm, "t1", tilts[t][0]);
        set(arm, "t2", tilts[t][1]);
        set(arm, "t3", tilts[t][2]);
        set(arm, "t4", tilts[t][3]);
        for (int r = 0; r < 3; r++) {
            double th[3] = { 0.3 * r, deg(40 + 30 * r), deg(70 - 50 * r) };
            set_ctx("tilts %g,%g,%g,%g configuration %d", tilts[t][0], tilts[t][1], tilts[t][2], tilts[t][3], r);
            eval_ok(ws, th, FLEX_WANT_SHAPES);
            for (int m = 0; m < flex_nmodes(ws); m++) {
                double s = mode_tshare(ws, m), here = share_here(arm, ws, mode_shape(ws, m), rotor, tensor);
                NEAR(here, s, 1e-10, "mode %d share", m);
                EXPECT(mode_family(ws, m) == (s >= 0.5 ? 't' : 'r'), "mode %d family against its share", m);
            }
        }
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

static void test_family_continuity(void **state)
{
    (void)state;
    static const char *const tilt[] = { "t1", "t2", "t3", "t4" };
    static const double small[] = { 1e-6, 1e-4, 0.01 };   /* degrees */
    flex_arm *arm = arm_text(tilted_text);
    flex_ws *ws = flex_ws_new(arm);
    int flips = 0, checked = 0;
    double worst = 0;
    for (int r = 0; r < 6; r++) {
        double th[3] = { 0.2 * r, deg(15 + 25 * r), deg(150 - 40 * r) };
        for (int k = 0; k < 4; k++) set(arm, tilt[k], 0);
        set_ctx("untilted, configuration %d", r);
        eval_ok(ws, th, FLEX_WANT_SHAPES);
        int n0 = flex_nmodes(ws);
        double s0[NMAX], f0[NMAX];
        char fam0[NMAX];
        for (int m = 0; m < n0; m++) {
            s0[m] = mode_tshare(ws, m);
            f0[m] = mode_freq(ws, m);
            fam0[m] = (char)mode_family(ws, m);
        }
        for (int k = 0; k < 4; k++)
            for (size_t a = 0; a < sizeof small / sizeof small[0]; a++) {
                for (int kk = 0; kk < 4; kk++) set(arm, tilt[kk], kk == k ? small[a] : 0);
                set_ctx("configuration %d, %s = %g deg", r, tilt[k], small[a]);
                eval_ok(ws, th, FLEX_WANT_SHAPES);
                EXPECT(flex_nmodes(ws) == n0, "mode count");
                for (int m = 0; m < n0 && m < flex_nmodes(ws); m++) {
                    if (f0[m] == 0) continue;
                    /* a share moves by the order of the tilt (in rad), squared for energies */
                    double d = fabs(mode_tshare(ws, m) - s0[m]);
                    worst = fmax(worst, d / deg(small[a]));
                    EXPECT(d <= 10 * deg(small[a]), "mode %d (%.4f): share %.9f -> %.9f", m, f0[m], s0[m], mode_tshare(ws, m));
                    checked++;
                    flips += mode_family(ws, m) != fam0[m];
                }
            }
    }
    EXPECT(flips == 0, "%d of %d labels flip under tilts up to 0.01 deg", flips, checked);
    printf("family continuity: %d labels under tilts of 1e-6..0.01 deg, %d flips; largest share change %.3g per rad\n",
           checked, flips, worst);
    /* the example: a two-joint arm, elbow axis tilted by 0.01 deg; a mode almost wholly
     * in the plane keeps its label */
    static const char two[] =
        "joint shoulder axis=y inertia=0.03728\nflex 2 length=1 kb=1 kt=0.75\nbody elbow mass=0.3846\n"
        "rotate axis=x angle=0.01\njoint elbow_joint axis=y inertia=0.01342\nflex 3 length=1 kb=1 kt=1\nbody tip mass=1\n";
    flex_arm *a2 = arm_text(two);
    flex_ws *w2 = flex_ws_new(a2);
    for (int c = 0; c < 6; c++) {   /* the radial mode near 8.25 was 68% "tangential" once */
        double th2[2] = { 0.3 * c, deg(20 + 25 * c) };
        set_ctx("two joints, elbow tilted 0.01 deg, configuration %d", c);
        eval_ok(w2, th2, 0);
        int in_plane = 0;
        for (int m = 0; m < flex_nmodes(w2); m++) {
            if (mode_freq(w2, m) == 0) continue;
            double sh = mode_tshare(w2, m);
            EXPECT(sh < 1e-4 || sh > 1 - 1e-4, "mode %d (%.4f): share %.6f, want about 0 or 1", m, mode_freq(w2, m), sh);
            if (sh < 0.01) in_plane++;
            EXPECT(mode_family(w2, m) == (sh < 0.5 ? 'r' : 't'), "mode %d (%.4f) labelled %c", m, mode_freq(w2, m),
                   mode_family(w2, m));
        }
        EXPECT(in_plane >= 2, "%d modes more than 99%% in the plane", in_plane);
    }
    flex_ws_free(w2);
    flex_arm_free(a2);
    flex_ws_free(ws);
    flex_arm_free(arm);
    end_test();
}

/* ---------------------------------------------------------------- the legacy option */

static void test_legacy_option(void **state)
{
    (void)state;
    static const char legacy[] =
        "param g 0.3\ngravity g linearize=undeflected\njoint th1 axis=z inertia=1\nrotate axis=y angle=-30\n"
        "flex beam length=1 kb=2 kt=1\nrigid x=0.5\nbody tip mass=1\n";
    flex_arm *arm = arm_text(legacy);
    set_ctx("legacy option");
    EXPECT(flex_arm_gravity_pose(arm) == FLEX_POSE_UNDEFLECTED, "read from the description");
    EXPECT(flex_arm_set_gravity_pose(arm, (flex_gravity_pose)7) == FLEX_EINVAL, "bad pose refused");
    flex_ws *ws = flex_ws_new(arm);
    double th = 0;
    eval_ok(ws, &th, 0);
    const double *q;
    EXPECT(flex_static_deflection(ws, &q) == FLEX_OK, "deflection");
    for (int i = 0; i < flex_arm_ncoords(arm); i++) EXPECT(q[i] == 0, "no static solve: q[%d] = %g", i, q[i]);
    flex_ws_free(ws);
    flex_arm_free(arm);
    /* its error at the notes' example, against the equilibrium */
    flex_arm *ref = reference();
    set(ref, "g", 0.3);
    flex_ws *we = flex_ws_new(ref);
    flex_ws_set_locks(we, 0x6);
    double th3[3] = { 0, deg(56.27), deg(62.20) }, fe[NMAX], fl[NMAX];
    char fam[NMAX];
    eval_ok(we, th3, 0);
    int ne = flexible_modes(we, fe, fam);
    EXPECT(flex_arm_set_gravity_pose(ref, FLEX_POSE_UNDEFLECTED) == FLEX_OK, "pose");
    eval_ok(we, th3, 0);
    int nl = flexible_modes(we, fl, fam);
    EXPECT(ne == 5 && nl == 4, "%d modes at the equilibrium, %d at the undeflected pose", ne, nl);
    printf("legacy linearization at 0,56.27,62.20, g = 0.3, joints 2,3 locked:");
    for (int m = 0; m < 4 && m < nl; m++) printf(" %.4f (%+.1f%%)", fl[m], 100 * (fl[m] / fe[m] - 1));
    printf("; the equilibrium's %.4f has no counterpart\n", fe[4]);
    flex_ws_free(we);
    flex_arm_free(ref);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_notes_equilibrium),
        cmocka_unit_test(test_critical_load),
        cmocka_unit_test(test_gear_pendulum),
        cmocka_unit_test(test_vertical_cantilever),
        cmocka_unit_test(test_horizontal_cantilever),
        cmocka_unit_test(test_invariance),
        cmocka_unit_test(test_mass_pose),
        cmocka_unit_test(test_sensitivities_fd),
        cmocka_unit_test(test_rigid_gear),
        cmocka_unit_test(test_tip_axial_inertia),
        cmocka_unit_test(test_tshare_exact),
        cmocka_unit_test(test_family_continuity),
        cmocka_unit_test(test_legacy_option),
    };
    return cmocka_run_group_tests_name("gravity", tests, NULL, NULL);
}
