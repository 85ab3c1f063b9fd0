/* test_model.c: tests of model/ through flex.h only, written from the header, the model notes
 * (the model notes, now docs/model.md), docs/arm-format.md and the paper, not from the implementation.
 *
 * Each test reaches the answer by a route of its own:
 *  - reference_structure: the coordinate and parameter names of notes 2 and arm-format.md.
 *  - notes_table, tip_inertia_and_locks: the validated numbers of notes 5, 6; gravity_examples
 *    the numbers of the legacy linearization at the undeflected pose (gravity linearize=
 *    undeflected; the static equilibrium, the default, is tested in test_gravity.c).
 *  - gravity_pendulum: a compound pendulum, w^2 = g m r sin(a) / (J + m r^2), signed.
 *  - paper_closed_forms: the paper's normalized 7x7 M-bar and K-bar (eqs 26-28 with the notes'
 *    corrections) built here, solved with LAPACKE_dsygv, against the library's eigenvalues.
 *  - paper_reduced_matrices: the same matrices mapped onto the library's reduced model through
 *    the paper's variables (vy3' = vy3 + s3 phx2 + c3 phz2, and vz2 -> -vz2, vz3' = phy2 - vz3:
 *    eq 26's radial deflections point along -z of the link frames), matrix by matrix.
 *  - cantilever_tip_mass: w = sqrt(3 kb / m) per bending plane; with a free joint the two-inertia
 *    w^2 = 3 kb (1/m + L^2/J).
 *  - rigid_limits: a stiff link converges to a rigid offset; an all-rigid arm has only zero modes
 *    and its mass matrix is the joint block of the paper's M-bar.
 *  - th1_invariance: rotating the whole arm about the vertical changes nothing.
 *  - stiffness_scaling: every stiffness (and g) times c gives every frequency times sqrt(c).
 *  - mk_symmetric_psd: M and K are symmetric, positive semi-definite (g = 0).
 *  - jacobians_fd: flex_body_jacobian against central differences of flex_body_pose, the angular
 *    part through dR/dq R^T = [w]x.
 *  - mass_from_jacobians: M = rotors + sum m Jv^T Jv + Jw^T (R I R^T) Jw.
 *  - mode_shapes: phi^T M phi = I and phi^T K phi = diag(lambda) in full coordinates (locked
 *    coordinates zero); each flexible mode wholly tangential or radial (tshare 0 or 1).
 *  - reduced_model: T^T M T = Ma, T^T K T = Kc, and dsygv on (Kc, Ma) gives the eigenvalues.
 *  - four_joint_arm: a null-space count (4 rotors + 2 per body = 10 modes, 4 rigid).
 *  - compliant_gear: two inertias on a spring, w^2 = KG (1/J + 1/(m r^2)).
 *  - static_compliance: tip compliance J_d K_dd^-1 J_d^T against beam theory (8/3 straight).
 *  - bad_params, bad_descriptions, bad_indices_and_locks: status codes and "source:LINE:".
 *  - set_values_whole: a parameter vector set and checked as a whole, a refused one ignored.
 * A failed comparison prints file:line, the context and both values. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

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

/* These checks stop the test at the first failure, with g_ctx (check_harness.h): what the test
 * is looking at (configuration, mode...). */

/* |actual - expected| <= tol * |expected| (an expected 0 must then be met exactly). */
static void check_rel_at(const char *file, int line, const char *what, double expected,
                         double actual, double tol)
{
    double err = fabs(actual - expected);
    if (!(err <= tol * fabs(expected)))
        fail_msg("%s:%d: [%s] %s: expected %.15g, actual %.15g (rel err %.3g > %.3g)", file,
                 line, g_ctx, what, expected, actual, expected != 0.0 ? err / fabs(expected) : err,
                 tol);
}

static void check_abs_at(const char *file, int line, const char *what, double expected,
                         double actual, double tol)
{
    double err = fabs(actual - expected);
    if (!(err <= tol))
        fail_msg("%s:%d: [%s] %s: expected %.15g, actual %.15g (abs err %.3g > %.3g)", file,
                 line, g_ctx, what, expected, actual, err, tol);
}

static void check_int_at(const char *file, int line, const char *what, long expected, long actual)
{
    if (expected != actual)
        fail_msg("%s:%d: [%s] %s: expected %ld, actual %ld", file, line, g_ctx, what, expected,
                 actual);
}

static void check_true_at(const char *file, int line, const char *what, int cond)
{
    if (!cond)
        fail_msg("%s:%d: [%s] not true: %s", file, line, g_ctx, what);
}

static void check_status_at(const char *file, int line, const char *what, flex_status expected,
                            flex_status actual, const char *msg)
{
    if (expected != actual)
        fail_msg("%s:%d: [%s] %s: expected status %d (%s), actual %d (%s); message \"%s\"", file,
                 line, g_ctx, what, (int)expected, flex_strerror(expected), (int)actual,
                 flex_strerror(actual), msg ? msg : "(null)");
}

#define CHECK_REL(expected, actual, tol) \
    check_rel_at(__FILE__, __LINE__, #actual, (expected), (actual), (tol))
#define CHECK_ABS(expected, actual, tol) \
    check_abs_at(__FILE__, __LINE__, #actual, (expected), (actual), (tol))
#define CHECK_INT(expected, actual) \
    check_int_at(__FILE__, __LINE__, #actual, (long)(expected), (long)(actual))
#define CHECK_TRUE(cond) check_true_at(__FILE__, __LINE__, #cond, (cond) ? 1 : 0)
#define CHECK_STATUS(expected, st, msg) \
    check_status_at(__FILE__, __LINE__, #st, (expected), (st), (msg))

/* ---------------------------------------------------------------- small helpers */

static double deg(double d) { return d * (PI / 180.0); }

static double max_abs(int n, const double *a)
{
    double m = 0.0;
    for (int i = 0; i < n; i++)
        if (fabs(a[i]) > m)
            m = fabs(a[i]);
    return m;
}

/* Deterministic uniform numbers (xorshift64*), so a failure can be reproduced. */
static uint64_t g_rng = 0x9e3779b97f4a7c15u;

static double rng_uniform(double lo, double hi)
{
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    uint64_t x = g_rng * 2685821657736338717u;
    double u = (double)(x >> 11) * (1.0 / 9007199254740992.0);
    return lo + (hi - lo) * u;
}

static flex_arm *arm_from_text_at(const char *file, int line, const char *text)
{
    flex_arm *arm = flex_arm_new();
    if (!arm)
        fail_msg("%s:%d: flex_arm_new returned NULL", file, line);
    flex_status st = flex_arm_read(arm, text, strlen(text), "test.arm");
    check_status_at(file, line, "flex_arm_read", FLEX_OK, st, flex_arm_errmsg(arm));
    return arm;
}
#define ARM_FROM_TEXT(text) arm_from_text_at(__FILE__, __LINE__, (text))

static flex_arm *reference_arm_at(const char *file, int line)
{
    flex_arm *arm = flex_arm_new();
    if (!arm)
        fail_msg("%s:%d: flex_arm_new returned NULL", file, line);
    flex_status st = flex_arm_read_reference(arm);
    check_status_at(file, line, "flex_arm_read_reference", FLEX_OK, st, flex_arm_errmsg(arm));
    return arm;
}
#define REFERENCE_ARM() reference_arm_at(__FILE__, __LINE__)

static flex_ws *ws_new_at(const char *file, int line, const flex_arm *arm)
{
    flex_ws *ws = flex_ws_new(arm);
    if (!ws)
        fail_msg("%s:%d: flex_ws_new returned NULL", file, line);
    return ws;
}
#define WS_NEW(arm) ws_new_at(__FILE__, __LINE__, (arm))

static void set_param_at(const char *file, int line, flex_arm *arm, const char *name, double v)
{
    flex_status st = flex_arm_set(arm, name, v);
    check_status_at(file, line, name, FLEX_OK, st, flex_arm_errmsg(arm));
}
#define SET_PARAM(arm, name, v) set_param_at(__FILE__, __LINE__, (arm), (name), (v))

static void set_locks_at(const char *file, int line, flex_ws *ws, unsigned mask)
{
    flex_status st = flex_ws_set_locks(ws, mask);
    check_status_at(file, line, "flex_ws_set_locks", FLEX_OK, st, flex_ws_errmsg(ws));
}
#define SET_LOCKS(ws, mask) set_locks_at(__FILE__, __LINE__, (ws), (mask))

static void eval_at(const char *file, int line, flex_ws *ws, const double *theta, unsigned want)
{
    flex_status st = flex_eval(ws, theta, want);
    check_status_at(file, line, "flex_eval", FLEX_OK, st, flex_ws_errmsg(ws));
}
#define EVAL(ws, theta, want) eval_at(__FILE__, __LINE__, (ws), (theta), (want))

static int coord_at(const char *file, int line, const flex_arm *arm, const char *name)
{
    int i = flex_arm_coord_index(arm, name);
    if (i < 0)
        fail_msg("%s:%d: [%s] no coordinate named \"%s\"", file, line, g_ctx, name);
    return i;
}
#define COORD(arm, name) coord_at(__FILE__, __LINE__, (arm), (name))

static double get_param_at(const char *file, int line, const flex_arm *arm, const char *name)
{
    double v = NAN;
    flex_status st = flex_arm_get(arm, name, &v);
    check_status_at(file, line, name, FLEX_OK, st, flex_arm_errmsg(arm));
    return v;
}
#define GET_PARAM(arm, name) get_param_at(__FILE__, __LINE__, (arm), (name))

/* Kind of each coordinate: j > 0 the link side of joint j, -j its geared rotor, 0 a deflection.
 * The rotor of a gear is NAME_rotor; the torque acts on it while the gear is compliant
 * (flex_arm_joint_input), on the link side while it is rigid (gear = inf). */
static void classify_coords(const flex_arm *arm, int kind[NMAX])
{
    int n = flex_arm_ncoords(arm);
    for (int i = 0; i < n; i++) {
        int j = 0;
        CHECK_TRUE(flex_arm_coord_joint(arm, i, &j) == FLEX_OK);
        const char *name = flex_arm_coord_name(arm, i);
        size_t len = strlen(name);
        kind[i] = len > 6 && strcmp(name + len - 6, "_rotor") == 0 ? -j : j;
    }
    for (int j = 1; j <= flex_arm_njoints(arm); j++) {
        int c = flex_arm_joint_input(arm, j);
        CHECK_TRUE(c >= 0 && c < n && (kind[c] == j || kind[c] == -j));
    }
}

static int count_exact_zeros(const flex_ws *ws)
{
    const double *lam = flex_eigenvalues(ws);
    int z = 0;
    for (int i = 0; i < flex_nmodes(ws); i++)
        if (lam[i] == 0.0)
            z++;
    return z;
}

/* ---------------------------------------------------------------- dense linear algebra */

/* c (k x k) = g^T a g with a (n x n), g (n x k), column-major. */
static void congruence(int n, int k, const double *a, const double *g, double *c)
{
    for (int r = 0; r < k; r++)
        for (int s = 0; s < k; s++) {
            double sum = 0.0;
            for (int i = 0; i < n; i++) {
                double ag = 0.0;
                for (int j = 0; j < n; j++)
                    ag += a[i + j * n] * g[j + s * n];
                sum += g[i + r * n] * ag;
            }
            c[r + s * k] = sum;
        }
}

/* Eigenvalues (ascending) of the symmetric a (n x n). */
static void sym_eigenvalues(int n, const double *a, double *w)
{
    double work[NMAX * NMAX];
    memcpy(work, a, sizeof(double) * (size_t)(n * n));
    lapack_int info = LAPACKE_dsyev(LAPACK_COL_MAJOR, 'N', 'U', n, work, n, w);
    if (info != 0)
        fail_msg("[%s] LAPACKE_dsyev info %d", g_ctx, (int)info);
}

/* Eigenvalues (ascending) of k x = lambda m x, m positive definite. */
static void gen_eigenvalues(int n, const double *k, const double *m, double *w)
{
    double a[NMAX * NMAX], b[NMAX * NMAX];
    memcpy(a, k, sizeof(double) * (size_t)(n * n));
    memcpy(b, m, sizeof(double) * (size_t)(n * n));
    lapack_int info = LAPACKE_dsygv(LAPACK_COL_MAJOR, 1, 'N', 'U', n, a, n, b, n, w);
    if (info != 0)
        fail_msg("[%s] LAPACKE_dsygv info %d", g_ctx, (int)info);
}

/* Every entry of a (n x n) within tol * scale of b. */
static void check_matrix_at(const char *file, int line, const char *what, int n, const double *b,
                            const double *a, double tol)
{
    double scale = max_abs(n * n, b);
    if (scale < 1.0)
        scale = 1.0;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++)
            if (!(fabs(a[i + j * n] - b[i + j * n]) <= tol * scale))
                fail_msg("%s:%d: [%s] %s(%d,%d): expected %.15g, actual %.15g (tol %.3g)", file,
                         line, g_ctx, what, i, j, b[i + j * n], a[i + j * n], tol * scale);
}
#define CHECK_MATRIX(what, n, expected, actual, tol) \
    check_matrix_at(__FILE__, __LINE__, (what), (n), (expected), (actual), (tol))

/* ---------------------------------------------------------------- mode checks */

/* nrigid exact zeros (nrigid_t of them tangential) then nflex flexible modes with the given
 * frequencies and families; eigenvalues ascending. */
static void check_modes_at(const char *file, int line, const flex_ws *ws, int nrigid, int nrigid_t,
                           int nflex, const double *freq, const char *family, double tol)
{
    int n = flex_nmodes(ws);
    check_int_at(file, line, "flex_nmodes", nrigid + nflex, n);
    const double *lam = flex_eigenvalues(ws);
    for (int i = 0; i + 1 < n; i++)
        if (!(lam[i] <= lam[i + 1]))
            fail_msg("%s:%d: [%s] eigenvalues not ascending: lambda[%d] = %.15g > lambda[%d] = "
                     "%.15g", file, line, g_ctx, i, lam[i], i + 1, lam[i + 1]);
    int nt = 0;
    for (int i = 0; i < nrigid; i++) {
        if (lam[i] != 0.0 || mode_freq(ws, i) != 0.0)
            fail_msg("%s:%d: [%s] rigid mode %d: expected exactly 0, lambda %.17g freq %.17g",
                     file, line, g_ctx, i, lam[i], mode_freq(ws, i));
        if (mode_family(ws, i) == FLEX_FAM_T)
            nt++;
    }
    check_int_at(file, line, "tangential rigid modes", nrigid_t, nt);
    for (int i = 0; i < nflex; i++) {
        int mode = nrigid + i;
        char what[64];
        snprintf(what, sizeof what, "mode_freq(mode %d)", mode);
        check_rel_at(file, line, what, freq[i], mode_freq(ws, mode), tol);
        if (family && (int)mode_family(ws, mode) != (int)family[i])
            fail_msg("%s:%d: [%s] family of mode %d (%.6g): expected %c, actual %c", file, line,
                     g_ctx, mode, freq[i], family[i], (char)mode_family(ws, mode));
    }
}
#define CHECK_MODES(ws, nrigid, nrigid_t, nflex, freq, family, tol) \
    check_modes_at(__FILE__, __LINE__, (ws), (nrigid), (nrigid_t), (nflex), (freq), (family), (tol))

/* ---------------------------------------------------------------- arm descriptions */

/* The reference layout with every stiffness, a compliant gear on joint 1, a full tip inertia
 * and gravity as parameters. */
static const char stiff_param_text[] =
    "# reference layout, every stiffness a parameter\n"
    "param k2y 1.0\n"
    "param k2z 1.3\n"
    "param kt2 0.75\n"
    "param kb3 1.0\n"
    "param kt3 0.9\n"
    "param kg 40\n"
    "param g 0.2\n"
    "gravity g\n"
    "joint th1 axis=z inertia=0.01342 gear=kg\n"
    "rigid z=1\n"
    "joint th2 axis=y offset=-90 inertia=0.03728\n"
    "flex 2 length=1 kby=k2y kbz=k2z kt=kt2\n"
    "body elbow mass=0.3846\n"
    "joint th3 axis=y inertia=0.01342\n"
    "flex 3 length=0.8 kb=kb3 kt=kt3\n"
    "body tip mass=1 ixx=0.01 iyy=0.02 izz=0.03\n";

static const char *const stiff_param_names[] = {"k2y", "k2z", "kt2", "kb3", "kt3", "kg", "g"};

/* Base yaw, shoulder, elbow, wrist pitch; three flexible links, three point masses. */
static const char four_joint_text[] =
    "# four joints: base yaw, shoulder, elbow, wrist pitch\n"
    "joint th1 axis=z inertia=0.01342\n"
    "rigid z=1\n"
    "joint th2 axis=y offset=-90 inertia=0.03728\n"
    "flex 2 length=1 kb=1 kt=0.75\n"
    "body elbow mass=0.3846\n"
    "joint th3 axis=y inertia=0.01342\n"
    "flex 3 length=0.8 kby=1.2 kbz=0.9 kt=1\n"
    "body wrist mass=0.5\n"
    "joint th4 axis=y inertia=0.004\n"
    "flex 4 length=0.4 kb=2 kt=0.5\n"
    "body tip mass=0.3\n";

/* ---------------------------------------------------------------- reference structure */

static void test_reference_structure(void **state)
{
    (void)state;
    set_ctx("reference arm");
    flex_arm *arm = REFERENCE_ARM();
    /* the 13 of notes 2, and a rotor per joint (drive compliance kg1..kg3, rigid by default:
     * tied to the link side) */
    static const char *const coords[] = {"th1", "th2", "vy2", "vz2", "phx2", "phy2", "phz2",
                                         "th3", "vy3", "vz3", "phx3", "phy3", "phz3",
                                         "th1_rotor", "th2_rotor", "th3_rotor"};
    CHECK_INT(3, flex_arm_njoints(arm));
    CHECK_INT(2, flex_arm_nbodies(arm));
    CHECK_INT(16, flex_arm_ncoords(arm));
    for (size_t i = 0; i < sizeof coords / sizeof coords[0]; i++) {
        set_ctx("coordinate %s", coords[i]);
        int c = COORD(arm, coords[i]);
        CHECK_TRUE(strcmp(flex_arm_coord_name(arm, c), coords[i]) == 0);
    }
    set_ctx("joints");
    CHECK_INT(COORD(arm, "th1"), flex_arm_joint_input(arm, 1));
    CHECK_INT(COORD(arm, "th2"), flex_arm_joint_input(arm, 2));
    CHECK_INT(COORD(arm, "th3"), flex_arm_joint_input(arm, 3));
    CHECK_TRUE(flex_arm_body_index(arm, "elbow") >= 0);
    CHECK_TRUE(flex_arm_body_index(arm, "tip") >= 0);
    CHECK_TRUE(flex_arm_body_index(arm, "elbow") != flex_arm_body_index(arm, "tip"));

    static const struct { const char *name; double value; } params[] = {
        {"j1", 0.01342}, {"j2", 0.03728}, {"j3", 0.01342}, {"m", 0.3846}, {"l", 1.0},
        {"k", 1.0},      {"kt", 0.75},    {"jtip", 0.0},   {"kt3", 1.0},  {"g", 0.0},
        {"omega", 7.631}, {"kg1", INFINITY}, {"kg2", INFINITY}, {"kg3", INFINITY}, {"jtipx", 0.0}};
    CHECK_INT(15, flex_arm_nparams(arm));
    for (size_t i = 0; i < sizeof params / sizeof params[0]; i++) {
        set_ctx("parameter %s", params[i].name);
        int idx = flex_arm_param_index(arm, params[i].name);
        CHECK_INT((int)i, idx);   /* the parameters of the paper first, in their old places */
        CHECK_TRUE(strcmp(flex_arm_param_name(arm, idx), params[i].name) == 0);
        if (isinf(params[i].value)) {   /* a rigid drive */
            CHECK_TRUE(param_value(arm, idx) == INFINITY);
            CHECK_TRUE(GET_PARAM(arm, params[i].name) == INFINITY);
            continue;
        }
        CHECK_REL(params[i].value, param_value(arm, idx), 1e-15);
        CHECK_REL(params[i].value, GET_PARAM(arm, params[i].name), 1e-15);
    }
    set_ctx("omega");
    CHECK_REL(7.631, flex_arm_omega(arm), 1e-15);

    /* The text of the reference arm reads into the same model. */
    set_ctx("flex_reference_text");
    flex_arm *copy = ARM_FROM_TEXT(flex_reference_text());
    flex_ws *wa = WS_NEW(arm), *wb = WS_NEW(copy);
    double th[3] = {0.3, deg(60), deg(60)};
    EVAL(wa, th, 0);
    EVAL(wb, th, 0);
    CHECK_INT(flex_nmodes(wa), flex_nmodes(wb));
    for (int i = 0; i < flex_nmodes(wa); i++)
        CHECK_REL(mode_freq(wa, i), mode_freq(wb, i), 1e-14);
    flex_ws_free(wa);
    flex_ws_free(wb);
    flex_arm_free(copy);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- notes sections 5, 6, 8 */

typedef struct {
    double th2, th3;     /* deg; th1 = 0 */
    double jtip, g;      /* reference-arm parameters */
    unsigned lock;       /* flex_ws_set_locks mask */
    int nrigid, nrigid_t, nflex;
    double freq[6];      /* flexible modes, ascending, normalized */
    const char *family;  /* one letter per flexible mode */
} notes_example;

static const notes_example notes_table[] = {
    {90, 0, 0, 0, 0, 3, 1, 4, {3.9772, 8.2485, 13.7494, 16.6444}, "trrt"},
    {60, 60, 0, 0, 0, 3, 1, 4, {2.7903, 8.2526, 12.7282, 13.2890}, "trrt"},
    {45, 90, 0, 0, 0, 3, 1, 4, {2.3564, 8.2651, 11.7701, 12.5723}, "trtr"},
    {30, 120, 0, 0, 0, 3, 1, 4, {2.1409, 8.2972, 10.0404, 12.5194}, "trtr"},
    {15, 150, 0, 0, 0, 3, 1, 4, {2.0242, 7.1420, 8.3851, 12.5271}, "ttrr"},
};

static const notes_example notes_tip[] = {
    {60, 60, 0.02, 0, 0, 3, 1, 6, {2.6592, 8.1664, 10.7905, 13.1488, 13.4248, 15.9536}, "trrttr"},
    {60, 60, 0.02, 0, 0x6, 1, 1, 6, {0.6704, 2.6592, 3.0909, 13.1488, 13.4248, 13.5914},
     "rtrttr"},
};

static const notes_example notes_gravity[] = {
    {56.27, 62.20, 0, 0.3, 0x6, 1, 1, 4, {0.6983, 2.9799, 3.0590, 12.7666}, "rtrt"},
    {90, 0, 0, 0.3, 0x6, 1, 1, 4, {0.6011, 3.9387, 6.0837, 16.6106}, "rtrt"},
};

static void run_notes_examples(const notes_example *ex, size_t n, flex_gravity_pose pose)
{
    for (size_t i = 0; i < n; i++) {
        set_ctx("th2=%g th3=%g jtip=%g g=%g lock=0x%x pose %d", ex[i].th2, ex[i].th3, ex[i].jtip,
                ex[i].g, ex[i].lock, (int)pose);
        flex_arm *arm = REFERENCE_ARM();
        CHECK_STATUS(FLEX_OK, flex_arm_set_gravity_pose(arm, pose), flex_arm_errmsg(arm));
        SET_PARAM(arm, "jtip", ex[i].jtip);
        SET_PARAM(arm, "g", ex[i].g);
        flex_ws *ws = WS_NEW(arm);
        SET_LOCKS(ws, ex[i].lock);
        double th[3] = {0.0, deg(ex[i].th2), deg(ex[i].th3)};
        EVAL(ws, th, 0);
        CHECK_MODES(ws, ex[i].nrigid, ex[i].nrigid_t, ex[i].nflex, ex[i].freq, ex[i].family, 1e-4);
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

static void test_notes_table(void **state)
{
    (void)state;
    run_notes_examples(notes_table, sizeof notes_table / sizeof notes_table[0], FLEX_POSE_EQUILIBRIUM);
}

static void test_tip_inertia_and_locks(void **state)
{
    (void)state;
    run_notes_examples(notes_tip, sizeof notes_tip / sizeof notes_tip[0], FLEX_POSE_EQUILIBRIUM);
}

/* The legacy linearization (the gravity Hessian of the undeflected pose, which is no equilibrium):
 * kept as a named option, with the numbers it always gave. */
static void test_gravity_examples(void **state)
{
    (void)state;
    run_notes_examples(notes_gravity, sizeof notes_gravity / sizeof notes_gravity[0], FLEX_POSE_UNDEFLECTED);

    /* Held up near the vertical with th2 and th3 free, the arm is an inverted pendulum: an
     * eigenvalue below zero is reported as a negative frequency, -sqrt(-lambda). */
    set_ctx("reference, g=0.3, th2=20 th3=10, free");
    flex_arm *arm = REFERENCE_ARM();
    CHECK_STATUS(FLEX_OK, flex_arm_set_gravity_pose(arm, FLEX_POSE_UNDEFLECTED), flex_arm_errmsg(arm));
    SET_PARAM(arm, "g", 0.3);
    flex_ws *ws = WS_NEW(arm);
    double th[3] = {0.0, deg(20), deg(10)};
    EVAL(ws, th, 0);
    const double *lam = flex_eigenvalues(ws);
    CHECK_TRUE(lam[0] < 0.0);
    for (int i = 0; i < flex_nmodes(ws); i++) {
        double expect = lam[i] > 0 ? sqrt(lam[i]) : lam[i] < 0 ? -sqrt(-lam[i]) : 0.0;
        CHECK_REL(expect, mode_freq(ws, i), 1e-14);
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* A compound pendulum: joint about y, rigid arm r, point mass m; z = -r sin(a), so
 * K = g m r sin(a) and lambda = g m r sin(a) / (J + m r^2), negative when held up. */
static void test_gravity_pendulum(void **state)
{
    (void)state;
    static const char text[] =
        "param J 0.2\n"
        "param mb 0.7\n"
        "param r 1.5\n"
        "param g 0.4\n"
        "gravity g\n"
        "joint th1 axis=y inertia=J\n"
        "rigid x=r\n"
        "body b mass=mb\n";
    static const struct { double J, mb, r, g; } cases[] = {
        {0.2, 0.7, 1.5, 0.4}, {0.01, 2.0, 0.3, 9.81}, {1.0, 0.1, 2.0, 0.05}};
    static const double angles[] = {30, 90, 135, -60, -120, 10};
    flex_arm *arm = ARM_FROM_TEXT(text);
    flex_ws *ws = WS_NEW(arm);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        SET_PARAM(arm, "J", cases[c].J);
        SET_PARAM(arm, "mb", cases[c].mb);
        SET_PARAM(arm, "r", cases[c].r);
        SET_PARAM(arm, "g", cases[c].g);
        for (size_t a = 0; a < sizeof angles / sizeof angles[0]; a++) {
            set_ctx("pendulum case %zu, a=%g", c, angles[a]);
            double th = deg(angles[a]);
            EVAL(ws, &th, 0);
            CHECK_INT(1, flex_nmodes(ws));
            double lam = cases[c].g * cases[c].mb * cases[c].r * sin(th) /
                         (cases[c].J + cases[c].mb * cases[c].r * cases[c].r);
            CHECK_REL(lam, flex_eigenvalues(ws)[0], 1e-12);
            CHECK_REL(lam > 0 ? sqrt(lam) : -sqrt(-lam), mode_freq(ws, 0), 1e-12);
            CHECK_INT('r', mode_family(ws, 0));
        }
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- paper closed forms */

typedef struct {
    double j1, j2, j3, m, l, k, kt;
} paper_params;

/* a(i,j) = a(j,i) = v, 7x7 column-major. */
static void sym7(double *a, int i, int j, double v)
{
    a[i + 7 * j] = v;
    a[j + 7 * i] = v;
}

/* The paper's M-bar (eq 26) and K-bar (eqs 27-28), 7x7 column-major, in the reduced variables
 * (th1 th2 vy2 vz2 th3 vy3' vz3'), with the notes' corrections: M-bar symmetric with
 * (1,3) = (3,1) = m l s2 + lx, (5,5) = 1 + j3, lx = l s2 + sin(th2 + th3);
 * K36 = -3 c3 / (2 l D1), K44 = 12 k (k l^2 + 3) / D2. */
static void paper_matrices(const paper_params *p, double th2, double th3, double mbar[49],
                           double kbar[49])
{
    double s2 = sin(th2), c3 = cos(th3), s3 = sin(th3);
    double l = p->l, m = p->m, k = p->k, kt = p->kt;
    double lx = l * s2 + sin(th2 + th3);
    for (int i = 0; i < 49; i++)
        mbar[i] = kbar[i] = 0.0;
    /* rows and columns 0..6 = paper's 1..7 */
    sym7(mbar, 0, 0, p->j1 + m * l * l * s2 * s2 + lx * lx);
    sym7(mbar, 0, 2, m * l * s2 + lx);
    sym7(mbar, 0, 5, lx);
    sym7(mbar, 1, 1, p->j2 + m * l * l + l * l + 1.0 + 2.0 * l * c3);
    sym7(mbar, 1, 3, m * l + l + c3);
    sym7(mbar, 1, 4, 1.0 + l * c3);
    sym7(mbar, 1, 6, 1.0 + l * c3);
    sym7(mbar, 2, 2, m + 1.0);
    sym7(mbar, 2, 5, 1.0);
    sym7(mbar, 3, 3, m + 1.0);
    sym7(mbar, 3, 4, c3);
    sym7(mbar, 3, 6, c3);
    sym7(mbar, 4, 4, 1.0 + p->j3);
    sym7(mbar, 4, 6, 1.0);
    sym7(mbar, 5, 5, 1.0);
    sym7(mbar, 6, 6, 1.0);
    double d1 = c3 * c3 / (4.0 * k * l * l) + s3 * s3 / kt + 1.0 / 3.0;
    double d2 = 4.0 * k * l * l + 3.0;
    sym7(kbar, 2, 2, 3.0 * k * (c3 * c3 / (k * l * l) + s3 * s3 / kt + 1.0 / 3.0) / d1);
    sym7(kbar, 2, 5, -3.0 * c3 / (2.0 * l * d1));
    sym7(kbar, 5, 5, 1.0 / d1);
    sym7(kbar, 3, 3, 12.0 * k * (k * l * l + 3.0) / d2);
    sym7(kbar, 3, 6, -18.0 * k * l / d2);
    sym7(kbar, 6, 6, 12.0 * k * l * l / d2);
}

/* The paper's variables as a linear map of the full coordinates (7 x ncoords, column-major).
 * The kinetic energy depends on q only through them; the radial deflections vz2 and vz3' of
 * eq 26 point along -z of the link frames (that is what makes M24 = +(m l + l + c3)). */
static void paper_variables(const flex_arm *arm, double th3, double *p)
{
    int n = flex_arm_ncoords(arm);
    for (int i = 0; i < 7 * n; i++)
        p[i] = 0.0;
    p[0 + 7 * COORD(arm, "th1")] = 1.0;
    p[1 + 7 * COORD(arm, "th2")] = 1.0;
    p[2 + 7 * COORD(arm, "vy2")] = 1.0;
    p[3 + 7 * COORD(arm, "vz2")] = -1.0;
    p[4 + 7 * COORD(arm, "th3")] = 1.0;
    p[5 + 7 * COORD(arm, "vy3")] = 1.0;
    p[5 + 7 * COORD(arm, "phx2")] = sin(th3);
    p[5 + 7 * COORD(arm, "phz2")] = cos(th3);
    p[6 + 7 * COORD(arm, "vz3")] = -1.0;
    p[6 + 7 * COORD(arm, "phy2")] = 1.0;
}

/* The two checks against the paper: its eigenvalues, and (separately, since it also relies on
 * the reduced-model getters) its matrices seen through the library's reduction map. */
enum { PAPER_EIGENVALUES, PAPER_MATRICES };

static void run_paper_closed_forms(int what)
{
    static const paper_params sets[] = {
        {0.01342, 0.03728, 0.01342, 0.3846, 1.0, 1.0, 0.75}, /* Table 1 */
        {0.02, 0.05, 0.01, 0.6, 0.8, 1.7, 0.4},
        {0.01, 0.02, 0.03, 0.2, 1.3, 0.6, 1.5},
    };
    static const double configs[][2] = {{90, 0},   {40, 30},   {75, 60},  {20, 90},
                                        {120, 135}, {60, -45}, {150, 170}, {5, 15}};
    flex_arm *arm = REFERENCE_ARM();
    flex_ws *ws = WS_NEW(arm);
    int n = flex_arm_ncoords(arm);
    for (size_t s = 0; s < sizeof sets / sizeof sets[0]; s++) {
        const paper_params *p = &sets[s];
        SET_PARAM(arm, "j1", p->j1);
        SET_PARAM(arm, "j2", p->j2);
        SET_PARAM(arm, "j3", p->j3);
        SET_PARAM(arm, "m", p->m);
        SET_PARAM(arm, "l", p->l);
        SET_PARAM(arm, "k", p->k);
        SET_PARAM(arm, "kt", p->kt);
        for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
            double th2 = deg(configs[c][0]), th3 = deg(configs[c][1]);
            set_ctx("paper set %zu, th2=%g th3=%g", s, configs[c][0], configs[c][1]);
            double mbar[49], kbar[49];
            paper_matrices(p, th2, th3, mbar, kbar);
            double th[3] = {0.0, th2, th3};
            EVAL(ws, th, what == PAPER_MATRICES ? FLEX_WANT_SHAPES : 0);
            CHECK_INT(7, flex_nmodes(ws));

            if (what == PAPER_EIGENVALUES) {
                double w[7];
                gen_eigenvalues(7, kbar, mbar, w);
                CHECK_INT(3, count_exact_zeros(ws));
                const double *lam = flex_eigenvalues(ws);
                double wmax = max_abs(7, w);
                for (int i = 0; i < 7; i++) {
                    if (lam[i] == 0.0)
                        CHECK_ABS(0.0, w[i], 1e-10 * wmax);
                    else
                        CHECK_REL(w[i], lam[i], 1e-9);
                }
                continue;
            }
            /* Matrix by matrix: with G = P T (paper variables of the reduced coordinates),
             * Ma = G^T M-bar G and Kc = G^T K-bar G. */
            double pmap[7 * NMAX], g[49], ma[49], kc[49];
            const double *t = flex_reduction_map(ws);
            CHECK_TRUE(t != NULL);
            paper_variables(arm, th3, pmap);
            for (int i = 0; i < 7; i++)
                for (int j = 0; j < 7; j++) {
                    double sum = 0.0;
                    for (int q = 0; q < n; q++)
                        sum += pmap[i + 7 * q] * t[q + n * j];
                    g[i + 7 * j] = sum;
                }
            congruence(7, 7, mbar, g, ma);
            congruence(7, 7, kbar, g, kc);
            CHECK_MATRIX("Ma", 7, ma, flex_reduced_mass(ws), 1e-10);
            CHECK_MATRIX("Kc", 7, kc, flex_reduced_stiffness(ws), 1e-10);
        }
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

static void test_paper_closed_forms(void **state)
{
    (void)state;
    run_paper_closed_forms(PAPER_EIGENVALUES);
}

static void test_paper_reduced_matrices(void **state)
{
    (void)state;
    run_paper_closed_forms(PAPER_MATRICES);
}

/* ---------------------------------------------------------------- cantilever, gear */

static void sort_pairs(int n, double *f, char *fam)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && f[j - 1] > f[j]; j--) {
            double tf = f[j];
            f[j] = f[j - 1];
            f[j - 1] = tf;
            char tc = fam[j];
            fam[j] = fam[j - 1];
            fam[j - 1] = tc;
        }
}

/* One joint about z, one flexible link along x, a point mass at its end. Bending along y is in
 * the plane normal to the joint axis (radial), along z out of it (tangential). */
static void test_cantilever_tip_mass(void **state)
{
    (void)state;
    static const char text[] =
        "# cantilever with a tip mass\n"
        "param L 1\n"
        "param kby 1\n"
        "param kbz 1\n"
        "param mt 1\n"
        "param J 1\n"
        "joint th1 axis=z inertia=J\n"
        "flex a length=L kby=kby kbz=kbz kt=1\n"
        "body tip mass=mt\n";
    static const struct { double L, kby, kbz, mt, J; } cases[] = {
        {1.0, 1.0, 1.0, 1.0, 0.5},
        {2.5, 0.3, 1.7, 0.4, 2.0},
        {0.6, 5.0, 0.8, 2.0, 0.05},
        {1.2, 2.0, 2.5, 0.7, 30.0},
    };
    flex_arm *arm = ARM_FROM_TEXT(text);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        SET_PARAM(arm, "L", cases[c].L);
        SET_PARAM(arm, "kby", cases[c].kby);
        SET_PARAM(arm, "kbz", cases[c].kbz);
        SET_PARAM(arm, "mt", cases[c].mt);
        SET_PARAM(arm, "J", cases[c].J);
        int distinct = cases[c].kby != cases[c].kbz;
        double th = 0.4;

        /* Joint locked: two cantilevers, w^2 = 3 kb / m. */
        set_ctx("cantilever case %zu, locked", c);
        flex_ws *ws = WS_NEW(arm);
        SET_LOCKS(ws, 0x1);
        EVAL(ws, &th, 0);
        double f[2] = {sqrt(3.0 * cases[c].kby / cases[c].mt),
                       sqrt(3.0 * cases[c].kbz / cases[c].mt)};
        char fam[3] = {'r', 't', '\0'};
        sort_pairs(2, f, fam);
        CHECK_MODES(ws, 0, 0, 2, f, distinct ? fam : NULL, 1e-12);

        /* Joint free with rotor inertia J: the y bending becomes a two-inertia system (J / L^2
         * at the tip against m), w^2 = 3 kby (1/m + L^2/J); z bending is unchanged. */
        set_ctx("cantilever case %zu, free joint", c);
        SET_LOCKS(ws, 0x0);
        EVAL(ws, &th, 0);
        double g[2] = {sqrt(3.0 * cases[c].kby *
                            (1.0 / cases[c].mt + cases[c].L * cases[c].L / cases[c].J)),
                       sqrt(3.0 * cases[c].kbz / cases[c].mt)};
        char gfam[3] = {'r', 't', '\0'};
        sort_pairs(2, g, gfam);
        int fy_equals_fz = fabs(g[0] - g[1]) < 1e-9 * g[1];
        CHECK_MODES(ws, 1, 0, 2, g, fy_equals_fz ? NULL : gfam, 1e-12);
        flex_ws_free(ws);
    }
    flex_arm_free(arm);
}

/* A compliant gear: rotor J on NAME_rotor, spring KG to the link side, link inertia m r^2. */
static void test_compliant_gear(void **state)
{
    (void)state;
    static const char text[] =
        "param J 0.1\n"
        "param KG 20\n"
        "param m 0.5\n"
        "param r 0.7\n"
        "joint th1 axis=z inertia=J gear=KG\n"
        "rigid x=r\n"
        "body b mass=m\n";
    static const struct { double J, KG, m, r; } cases[] = {
        {0.1, 20.0, 0.5, 0.7}, {0.02, 300.0, 1.0, 1.2}, {1.0, 1.0, 2.0, 0.3}};
    flex_arm *arm = ARM_FROM_TEXT(text);
    set_ctx("gear structure");
    CHECK_INT(2, flex_arm_ncoords(arm));
    CHECK_INT(COORD(arm, "th1_rotor"), flex_arm_joint_input(arm, 1));
    CHECK_TRUE(COORD(arm, "th1") != COORD(arm, "th1_rotor"));
    flex_ws *ws = WS_NEW(arm);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        SET_PARAM(arm, "J", cases[c].J);
        SET_PARAM(arm, "KG", cases[c].KG);
        SET_PARAM(arm, "m", cases[c].m);
        SET_PARAM(arm, "r", cases[c].r);
        double th = -0.8, mr2 = cases[c].m * cases[c].r * cases[c].r;

        set_ctx("gear case %zu, free", c);
        SET_LOCKS(ws, 0x0);
        EVAL(ws, &th, 0);
        double f = sqrt(cases[c].KG * (1.0 / cases[c].J + 1.0 / mr2));
        CHECK_MODES(ws, 1, 0, 1, &f, "r", 1e-12);

        /* Locking the joint removes its rotor coordinate: the link swings on the gear spring. */
        set_ctx("gear case %zu, locked (rotor held)", c);
        SET_LOCKS(ws, 0x1);
        EVAL(ws, &th, 0);
        double fl = sqrt(cases[c].KG / mr2);
        CHECK_MODES(ws, 0, 0, 1, &fl, "r", 1e-12);
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- rigid limits */

static void test_rigid_limits(void **state)
{
    (void)state;
    static const char stiff_link2_text[] =
        "param k 1\n"
        "param kt 0.75\n"
        "param kb3 1\n"
        "param kt3 1\n"
        "joint th1 axis=z inertia=0.01342\n"
        "rigid z=1\n"
        "joint th2 axis=y offset=-90 inertia=0.03728\n"
        "flex 2 length=1 kb=k kt=kt\n"
        "body elbow mass=0.3846\n"
        "joint th3 axis=y inertia=0.01342\n"
        "flex 3 length=1 kb=kb3 kt=kt3\n"
        "body tip mass=1\n";
    static const char rigid_link2_text[] =
        "joint th1 axis=z inertia=0.01342\n"
        "rigid z=1\n"
        "joint th2 axis=y offset=-90 inertia=0.03728\n"
        "rigid x=1\n"
        "body elbow mass=0.3846\n"
        "joint th3 axis=y inertia=0.01342\n"
        "flex 3 length=1 kb=1 kt=1\n"
        "body tip mass=1\n";
    static const char rigid_arm_text[] =
        "joint th1 axis=z inertia=0.01342\n"
        "rigid z=1\n"
        "joint th2 axis=y offset=-90 inertia=0.03728\n"
        "rigid x=1\n"
        "body elbow mass=0.3846\n"
        "joint th3 axis=y inertia=0.01342\n"
        "rigid x=1\n"
        "body tip mass=1\n";
    static const double configs[][3] = {{0, 90, 0}, {0.5, 60, 60}, {-1.0, 30, 120}, {2.0, 110, -40}};

    flex_arm *stiff = ARM_FROM_TEXT(stiff_link2_text);
    flex_arm *rigid2 = ARM_FROM_TEXT(rigid_link2_text);
    flex_arm *rigid = ARM_FROM_TEXT(rigid_arm_text);
    flex_ws *ws_s = WS_NEW(stiff), *ws_r2 = WS_NEW(rigid2), *ws_r = WS_NEW(rigid);
    for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
        double th[3] = {configs[c][0], deg(configs[c][1]), deg(configs[c][2])};

        /* Link 2 stiffened by F: the two modes that live in it rise as sqrt(F), the other two
         * converge to those of the arm whose link 2 is a rigid offset. */
        set_ctx("rigid link-2 arm at th=%g,%g,%g", configs[c][0], configs[c][1], configs[c][2]);
        EVAL(ws_r2, th, 0);
        CHECK_INT(5, flex_nmodes(ws_r2));
        CHECK_INT(3, count_exact_zeros(ws_r2));
        double hi[2][2];
        static const double factors[2] = {1e6, 1e8};
        for (int fi = 0; fi < 2; fi++) {
            set_ctx("link 2 stiffened by %g at th=%g,%g,%g", factors[fi], configs[c][0],
                    configs[c][1], configs[c][2]);
            SET_PARAM(stiff, "k", factors[fi]);
            SET_PARAM(stiff, "kt", 0.75 * factors[fi]);
            EVAL(ws_s, th, 0);
            CHECK_INT(7, flex_nmodes(ws_s));
            CHECK_INT(3, count_exact_zeros(ws_s));
            for (int i = 3; i < 5; i++) {
                CHECK_REL(mode_freq(ws_r2, i), mode_freq(ws_s, i), 1e-4);
                CHECK_INT(mode_family(ws_r2, i), mode_family(ws_s, i));
            }
            hi[fi][0] = mode_freq(ws_s, 5);
            hi[fi][1] = mode_freq(ws_s, 6);
        }
        CHECK_REL(10.0, hi[1][0] / hi[0][0], 1e-4);
        CHECK_REL(10.0, hi[1][1] / hi[0][1], 1e-4);

        /* No flexible link at all: only rigid modes, and M is the joint block of M-bar. */
        set_ctx("all-rigid arm at th=%g,%g,%g", configs[c][0], configs[c][1], configs[c][2]);
        EVAL(ws_r, th, 0);
        CHECK_MODES(ws_r, 3, 1, 0, NULL, NULL, 0.0);
        static const paper_params p = {0.01342, 0.03728, 0.01342, 0.3846, 1.0, 1.0, 0.75};
        double mbar[49], kbar[49];
        paper_matrices(&p, th[1], th[2], mbar, kbar);
        const double *mr = flex_mass_matrix(ws_r);
        static const int paper_row[3] = {0, 1, 4};
        static const char *const names[3] = {"th1", "th2", "th3"};
        CHECK_INT(3, flex_arm_ncoords(rigid));
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                int a = COORD(rigid, names[i]), b = COORD(rigid, names[j]);
                CHECK_ABS(mbar[paper_row[i] + 7 * paper_row[j]], mr[a + 3 * b], 1e-12);
            }
    }
    flex_ws_free(ws_s);
    flex_ws_free(ws_r2);
    flex_ws_free(ws_r);
    flex_arm_free(stiff);
    flex_arm_free(rigid2);
    flex_arm_free(rigid);
}

/* ---------------------------------------------------------------- invariance and scaling */

typedef struct {
    int n;
    double freq[NMAX];
    int family[NMAX];
} mode_list;

static void take_modes(const flex_ws *ws, mode_list *ml)
{
    ml->n = flex_nmodes(ws);
    for (int i = 0; i < ml->n; i++) {
        ml->freq[i] = mode_freq(ws, i);
        ml->family[i] = (int)mode_family(ws, i);
    }
}

/* Same modes as ref, frequencies within tol relative (exact zeros stay exact), same families
 * for the flexible modes. */
static void check_same_modes_at(const char *file, int line, const flex_ws *ws,
                                const mode_list *ref, double tol)
{
    check_int_at(file, line, "flex_nmodes", ref->n, flex_nmodes(ws));
    for (int i = 0; i < ref->n; i++) {
        char what[64];
        snprintf(what, sizeof what, "mode_freq(mode %d)", i);
        check_rel_at(file, line, what, ref->freq[i], mode_freq(ws, i), tol);
        if (ref->freq[i] != 0.0 && ref->family[i] != (int)mode_family(ws, i))
            fail_msg("%s:%d: [%s] family of mode %d: expected %c, actual %c", file, line, g_ctx,
                     i, (char)ref->family[i], (char)mode_family(ws, i));
    }
}
#define CHECK_SAME_MODES(ws, ref, tol) check_same_modes_at(__FILE__, __LINE__, (ws), (ref), (tol))

static void test_th1_invariance(void **state)
{
    (void)state;
    static const double configs[][2] = {{90, 0}, {60, 60}, {45, 90}, {15, 150}, {120, -30}};
    static const double th1s[] = {0.7, -2.1, 3.0, 10.0};
    static const struct { double jtip, g; unsigned lock; } variants[] = {
        {0, 0, 0}, {0.02, 0, 0}, {0, 0.3, 0x6}, {0.02, 0.3, 0}, {0.05, 0, 0x4}};
    flex_arm *arm = REFERENCE_ARM();
    flex_ws *ws = WS_NEW(arm);
    for (size_t v = 0; v < sizeof variants / sizeof variants[0]; v++) {
        SET_PARAM(arm, "jtip", variants[v].jtip);
        SET_PARAM(arm, "g", variants[v].g);
        SET_LOCKS(ws, variants[v].lock);
        for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
            set_ctx("jtip=%g g=%g lock=0x%x th2=%g th3=%g th1=0", variants[v].jtip,
                    variants[v].g, variants[v].lock, configs[c][0], configs[c][1]);
            double th[3] = {0.0, deg(configs[c][0]), deg(configs[c][1])};
            EVAL(ws, th, 0);
            mode_list ref;
            take_modes(ws, &ref);
            for (size_t k = 0; k < sizeof th1s / sizeof th1s[0]; k++) {
                set_ctx("jtip=%g g=%g lock=0x%x th2=%g th3=%g th1=%g rad", variants[v].jtip,
                        variants[v].g, variants[v].lock, configs[c][0], configs[c][1], th1s[k]);
                th[0] = th1s[k];
                EVAL(ws, th, 0);
                CHECK_SAME_MODES(ws, &ref, 1e-10);
            }
        }
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* Every stiffness (the gear and the gravity term included) times c: lambda times c. */
static void test_stiffness_scaling(void **state)
{
    (void)state;
    static const double configs[][3] = {{0, 90, 0}, {0.3, 60, 60}, {-1, 30, 120}, {2, 100, -40}};
    static const double scales[] = {4.0, 0.01, 37.5};
    static const unsigned locks[] = {0x0, 0x6};
    enum { NP = sizeof stiff_param_names / sizeof stiff_param_names[0] };
    flex_arm *arm = ARM_FROM_TEXT(stiff_param_text);
    flex_ws *ws = WS_NEW(arm);
    double base[NP];
    for (int i = 0; i < NP; i++)
        base[i] = GET_PARAM(arm, stiff_param_names[i]);
    for (size_t l = 0; l < sizeof locks / sizeof locks[0]; l++)
        for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
            double th[3] = {configs[c][0], deg(configs[c][1]), deg(configs[c][2])};
            for (int i = 0; i < NP; i++)
                SET_PARAM(arm, stiff_param_names[i], base[i]);
            SET_LOCKS(ws, locks[l]);
            EVAL(ws, th, 0);
            mode_list ref;
            take_modes(ws, &ref);
            double fmax = max_abs(ref.n, ref.freq);
            int zeros = count_exact_zeros(ws);
            for (size_t s = 0; s < sizeof scales / sizeof scales[0]; s++) {
                set_ctx("lock=0x%x th=%g,%g,%g stiffness x %g", locks[l], configs[c][0],
                        configs[c][1], configs[c][2], scales[s]);
                for (int i = 0; i < NP; i++)
                    SET_PARAM(arm, stiff_param_names[i], base[i] * scales[s]);
                EVAL(ws, th, 0);
                CHECK_INT(ref.n, flex_nmodes(ws));
                CHECK_INT(zeros, count_exact_zeros(ws));
                double r = sqrt(scales[s]);
                for (int i = 0; i < ref.n; i++) {
                    set_ctx("lock=0x%x th=%g,%g,%g stiffness x %g, mode %d", locks[l],
                            configs[c][0], configs[c][1], configs[c][2], scales[s], i);
                    if (ref.freq[i] == 0.0)
                        CHECK_TRUE(mode_freq(ws, i) == 0.0);
                    else {
                        CHECK_ABS(r * ref.freq[i], mode_freq(ws, i), 1e-9 * r * fmax);
                        CHECK_REL(r * ref.freq[i], mode_freq(ws, i), 1e-7);
                    }
                }
            }
        }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- M and K */

/* The arms of the matrix tests, each with the parameter changes it is used with. */
typedef struct {
    const char *what;
    const char *text;     /* NULL = the reference arm */
    double jtip, g;       /* applied where the arm has the parameter (NAN = leave) */
} arm_case;

static const arm_case matrix_arms[] = {
    {"reference", NULL, 0.0, 0.0},
    {"reference jtip=0.05", NULL, 0.05, 0.0},
    {"four joints", four_joint_text, NAN, NAN},
    {"stiffness parameters, g=0", stiff_param_text, NAN, 0.0},
};

static flex_arm *arm_for_case(const arm_case *ac)
{
    flex_arm *arm = ac->text ? ARM_FROM_TEXT(ac->text) : REFERENCE_ARM();
    if (!isnan(ac->jtip))
        SET_PARAM(arm, "jtip", ac->jtip);
    if (!isnan(ac->g))
        SET_PARAM(arm, "g", ac->g);
    return arm;
}

static void random_theta(int nj, double *th)
{
    for (int j = 0; j < nj; j++)
        th[j] = rng_uniform(-PI, PI);
}

static void check_symmetric_psd_at(const char *file, int line, const char *what, int n,
                                   const double *a)
{
    double scale = max_abs(n * n, a);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < j; i++)
            if (!(fabs(a[i + j * n] - a[j + i * n]) <= 1e-13 * scale))
                fail_msg("%s:%d: [%s] %s not symmetric: (%d,%d) = %.17g, (%d,%d) = %.17g", file,
                         line, g_ctx, what, i, j, a[i + j * n], j, i, a[j + i * n]);
    double w[NMAX];
    sym_eigenvalues(n, a, w);
    double wmax = max_abs(n, w);
    if (!(w[0] >= -1e-12 * wmax))
        fail_msg("%s:%d: [%s] %s not positive semi-definite: eigenvalue %.17g, largest %.17g",
                 file, line, g_ctx, what, w[0], wmax);
}

static void test_mk_symmetric_psd(void **state)
{
    (void)state;
    for (size_t a = 0; a < sizeof matrix_arms / sizeof matrix_arms[0]; a++) {
        flex_arm *arm = arm_for_case(&matrix_arms[a]);
        flex_ws *ws = WS_NEW(arm);
        int n = flex_arm_ncoords(arm), nj = flex_arm_njoints(arm);
        for (int r = 0; r < 8; r++) {
            double th[FLEX_MAX_JOINTS];
            random_theta(nj, th);
            set_ctx("%s, random configuration %d (th1=%.4f th2=%.4f)", matrix_arms[a].what, r,
                    th[0], th[1]);
            EVAL(ws, th, 0);
            check_symmetric_psd_at(__FILE__, __LINE__, "M", n, flex_mass_matrix(ws));
            check_symmetric_psd_at(__FILE__, __LINE__, "K", n, flex_stiffness_matrix(ws));
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

/* ---------------------------------------------------------------- Jacobians */

static void pose_at(const char *file, int line, const flex_arm *arm, const double *theta,
                    const double *q, int b, double pos[3], double rot[9])
{
    flex_status st = flex_body_pose(arm, theta, q, b, pos, rot);
    check_status_at(file, line, "flex_body_pose", FLEX_OK, st, flex_arm_errmsg(arm));
}
#define POSE(arm, theta, q, b, pos, rot) \
    pose_at(__FILE__, __LINE__, (arm), (theta), (q), (b), (pos), (rot))

/* The pose the last evaluation linearized at: the link angles theta + q* (a compliant gear's
 * link side sags under gravity) and the deflections q* (zero without gravity). */
static void linearization_pose(const flex_arm *arm, const flex_ws *ws, const int *kind,
                               const double *theta, double *th_eff, double *q)
{
    const double *qs = NULL;
    CHECK_TRUE(flex_static_deflection(ws, &qs) == FLEX_OK);
    memcpy(th_eff, theta, sizeof(double) * (size_t)flex_arm_njoints(arm));
    for (int i = 0; i < flex_arm_ncoords(arm); i++) {
        q[i] = qs[i];
        if (kind[i] > 0)
            th_eff[kind[i] - 1] += qs[i];
    }
}

/* Central differences of the pose along coordinate i (a joint angle or a deflection) about the
 * pose (theta, q0). */
static void pose_difference(const flex_arm *arm, const int *kind, const double *theta,
                            const double *q0, int i, int b, double dpos[3], double drot[9])
{
    int nj = flex_arm_njoints(arm), n = flex_arm_ncoords(arm);
    double pp[3], rp[9], pm[3], rm[9], h;
    if (kind[i] > 0) {
        double tp[FLEX_MAX_JOINTS], tm[FLEX_MAX_JOINTS];
        h = 1e-5;
        memcpy(tp, theta, sizeof(double) * (size_t)nj);
        memcpy(tm, theta, sizeof(double) * (size_t)nj);
        tp[kind[i] - 1] += h;
        tm[kind[i] - 1] -= h;
        POSE(arm, tp, q0, b, pp, rp);
        POSE(arm, tm, q0, b, pm, rm);
    } else {
        double q[NMAX];
        memcpy(q, q0, sizeof(double) * (size_t)n);
        h = 1e-6;
        q[i] = q0[i] + h;
        POSE(arm, theta, q, b, pp, rp);
        q[i] = q0[i] - h;
        POSE(arm, theta, q, b, pm, rm);
    }
    for (int a = 0; a < 3; a++)
        dpos[a] = (pp[a] - pm[a]) / (2.0 * h);
    for (int a = 0; a < 9; a++)
        drot[a] = (rp[a] - rm[a]) / (2.0 * h);
}

static void check_jacobians(const flex_arm *arm, flex_ws *ws, const double *theta)
{
    int n = flex_arm_ncoords(arm), kind[NMAX];
    classify_coords(arm, kind);
    EVAL(ws, theta, 0);
    /* under gravity the Jacobians are those of the sagged pose */
    double th_eff[FLEX_MAX_JOINTS], q0[NMAX];
    linearization_pose(arm, ws, kind, theta, th_eff, q0);
    char base_ctx[sizeof g_ctx];
    memcpy(base_ctx, g_ctx, sizeof g_ctx);
    for (int b = 0; b < flex_arm_nbodies(arm); b++) {
        double jv[3 * NMAX], jw[3 * NMAX], p0[3], r0[9];
        flex_status st = flex_body_jacobian(ws, b, jv, jw);
        CHECK_STATUS(FLEX_OK, st, flex_ws_errmsg(ws));
        POSE(arm, th_eff, q0, b, p0, r0);
        for (int i = 0; i < n; i++) {
            set_ctx("%s, body %s, coordinate %s", base_ctx, flex_arm_body_name(arm, b),
                    flex_arm_coord_name(arm, i));
            if (kind[i] < 0) { /* a geared rotor moves no body */
                for (int a = 0; a < 3; a++) {
                    CHECK_ABS(0.0, jv[a + 3 * i], 0.0);
                    CHECK_ABS(0.0, jw[a + 3 * i], 0.0);
                }
                continue;
            }
            double dp[3], dr[9], s[9];
            pose_difference(arm, kind, th_eff, q0, i, b, dp, dr);
            for (int a = 0; a < 3; a++)
                CHECK_ABS(dp[a], jv[a + 3 * i], 1e-7 * (1.0 + fabs(dp[a])));
            /* [w]x = dR/dq R^T */
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) {
                    double sum = 0.0;
                    for (int k = 0; k < 3; k++)
                        sum += dr[r + 3 * k] * r0[c + 3 * k];
                    s[r + 3 * c] = sum;
                }
            for (int r = 0; r < 3; r++)
                for (int c = 0; c <= r; c++)
                    CHECK_ABS(0.0, s[r + 3 * c] + s[c + 3 * r], 1e-7);
            double w[3] = {s[2 + 3 * 1], s[0 + 3 * 2], s[1 + 3 * 0]};
            for (int a = 0; a < 3; a++)
                CHECK_ABS(w[a], jw[a + 3 * i], 1e-7 * (1.0 + fabs(w[a])));
        }
    }
}

static void test_jacobians_fd(void **state)
{
    (void)state;
    static const arm_case arms[] = {
        {"reference jtip=0.02", NULL, 0.02, 0.0},
        {"four joints", four_joint_text, NAN, NAN},
        {"stiffness parameters", stiff_param_text, NAN, NAN},
    };
    for (size_t a = 0; a < sizeof arms / sizeof arms[0]; a++) {
        flex_arm *arm = arm_for_case(&arms[a]);
        flex_ws *ws = WS_NEW(arm);
        for (int r = 0; r < 5; r++) {
            double th[FLEX_MAX_JOINTS];
            random_theta(flex_arm_njoints(arm), th);
            set_ctx("%s, random configuration %d", arms[a].what, r);
            check_jacobians(arm, ws, th);
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

/* ---------------------------------------------------------------- M from Jacobians */

typedef struct {
    const char *name;
    double mass, ixx, iyy, izz; /* rotary inertia, principal in the body's own frame */
} body_inertia;

/* M = sum_j J_j e_in(j) e_in(j)^T + sum_b m Jv^T Jv + Jw^T (R I R^T) Jw. */
static void check_mass_from_jacobians(const flex_arm *arm, flex_ws *ws, const double *rotor,
                                      const body_inertia *bodies, int nb, const double *theta)
{
    int n = flex_arm_ncoords(arm), kind[NMAX];
    double m[NMAX * NMAX] = {0};
    EVAL(ws, theta, 0);
    CHECK_INT(nb, flex_arm_nbodies(arm));
    /* under gravity M is that of the sagged pose */
    double th_eff[FLEX_MAX_JOINTS], q0[NMAX];
    classify_coords(arm, kind);
    linearization_pose(arm, ws, kind, theta, th_eff, q0);
    for (int j = 1; j <= flex_arm_njoints(arm); j++) {
        int c = flex_arm_joint_input(arm, j);
        m[c + n * c] += rotor[j - 1];
    }
    for (int k = 0; k < nb; k++) {
        int b = flex_arm_body_index(arm, bodies[k].name);
        CHECK_TRUE(b >= 0);
        double jv[3 * NMAX], jw[3 * NMAX], pos[3], rot[9], ib[9];
        flex_status st = flex_body_jacobian(ws, b, jv, jw);
        CHECK_STATUS(FLEX_OK, st, flex_ws_errmsg(ws));
        POSE(arm, th_eff, q0, b, pos, rot);
        double d[3] = {bodies[k].ixx, bodies[k].iyy, bodies[k].izz};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                double sum = 0.0;
                for (int a = 0; a < 3; a++)
                    sum += rot[r + 3 * a] * d[a] * rot[c + 3 * a];
                ib[r + 3 * c] = sum;
            }
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double sum = 0.0;
                for (int a = 0; a < 3; a++) {
                    sum += bodies[k].mass * jv[a + 3 * i] * jv[a + 3 * j];
                    for (int c = 0; c < 3; c++)
                        sum += jw[a + 3 * i] * ib[a + 3 * c] * jw[c + 3 * j];
                }
                m[i + n * j] += sum;
            }
    }
    CHECK_MATRIX("M", n, m, flex_mass_matrix(ws), 1e-12);
}

static void test_mass_from_jacobians(void **state)
{
    (void)state;
    static const double jtips[] = {0.0, 0.02, 0.1};
    for (size_t t = 0; t < sizeof jtips / sizeof jtips[0]; t++) {
        flex_arm *arm = REFERENCE_ARM();
        SET_PARAM(arm, "jtip", jtips[t]);
        SET_PARAM(arm, "m", 0.45);
        SET_PARAM(arm, "l", 0.9);
        flex_ws *ws = WS_NEW(arm);
        double rotor[3] = {GET_PARAM(arm, "j1"), GET_PARAM(arm, "j2"), GET_PARAM(arm, "j3")};
        body_inertia bodies[2] = {{"elbow", 0.45, 0, 0, 0}, {"tip", 1.0, 0, jtips[t], jtips[t]}};
        for (int r = 0; r < 5; r++) {
            double th[3];
            random_theta(3, th);
            set_ctx("reference jtip=%g, random configuration %d", jtips[t], r);
            check_mass_from_jacobians(arm, ws, rotor, bodies, 2, th);
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    {
        flex_arm *arm = ARM_FROM_TEXT(four_joint_text);
        flex_ws *ws = WS_NEW(arm);
        static const double rotor[4] = {0.01342, 0.03728, 0.01342, 0.004};
        static const body_inertia bodies[3] = {
            {"elbow", 0.3846, 0, 0, 0}, {"wrist", 0.5, 0, 0, 0}, {"tip", 0.3, 0, 0, 0}};
        for (int r = 0; r < 5; r++) {
            double th[4];
            random_theta(4, th);
            set_ctx("four joints, random configuration %d", r);
            check_mass_from_jacobians(arm, ws, rotor, bodies, 3, th);
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    {
        /* Geared joint 1: its rotor inertia sits on th1_rotor, the joint input. */
        flex_arm *arm = ARM_FROM_TEXT(stiff_param_text);
        flex_ws *ws = WS_NEW(arm);
        static const double rotor[3] = {0.01342, 0.03728, 0.01342};
        static const body_inertia bodies[2] = {{"elbow", 0.3846, 0, 0, 0},
                                               {"tip", 1.0, 0.01, 0.02, 0.03}};
        for (int r = 0; r < 5; r++) {
            double th[3];
            random_theta(3, th);
            set_ctx("stiffness parameters, random configuration %d", r);
            check_mass_from_jacobians(arm, ws, rotor, bodies, 2, th);
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

/* ---------------------------------------------------------------- mode shapes */

typedef struct {
    const char *what;
    const char *text;    /* NULL = the reference arm */
    double jtip, g;      /* NAN = leave */
    unsigned lock;
} shape_case;

static void check_shapes(const flex_arm *arm, flex_ws *ws, unsigned lock, const double *theta)
{
    int n = flex_arm_ncoords(arm);
    char base_ctx[sizeof g_ctx];
    memcpy(base_ctx, g_ctx, sizeof g_ctx);

    EVAL(ws, theta, 0);
    CHECK_TRUE(mode_shape(ws, 0) == NULL);

    EVAL(ws, theta, FLEX_WANT_SHAPES);
    int r = flex_nmodes(ws);
    const double *lam = flex_eigenvalues(ws);
    const double *m = flex_mass_matrix(ws), *k = flex_stiffness_matrix(ws);
    double lmax = max_abs(r, lam);
    double phi[NMAX * NMAX];
    for (int s = 0; s < r; s++) {
        const double *p = mode_shape(ws, s);
        CHECK_TRUE(p != NULL);
        memcpy(phi + s * n, p, sizeof(double) * (size_t)n);
    }
    /* Locked joints: their coordinate is zero in every shape. */
    for (int j = 1; j <= flex_arm_njoints(arm); j++)
        if (lock & (1u << (j - 1))) {
            int c = flex_arm_joint_input(arm, j);
            for (int s = 0; s < r; s++) {
                set_ctx("%s, locked joint %d, mode %d", base_ctx, j, s);
                CHECK_ABS(0.0, phi[c + n * s], 0.0);
            }
        }
    /* phi^T M phi = I, phi^T K phi = diag(lambda). */
    double g[NMAX * NMAX], h[NMAX * NMAX];
    congruence(n, r, m, phi, g);
    congruence(n, r, k, phi, h);
    for (int a = 0; a < r; a++)
        for (int b = 0; b < r; b++) {
            set_ctx("%s, modes %d,%d (lambda %.6g, %.6g)", base_ctx, a, b, lam[a], lam[b]);
            CHECK_ABS(a == b ? 1.0 : 0.0, g[a + r * b], 1e-9);
            CHECK_ABS(a == b ? lam[a] : 0.0, h[a + r * b], 1e-9 * (lmax > 1.0 ? lmax : 1.0));
        }
    /* Every arm here has the reference layout (joint 1 vertical, the others parallel and
     * horizontal, inertias symmetric about the arm's plane), so the motion splits exactly into
     * the two families: each flexible mode is all tangential or all radial, its family says
     * which. */
    for (int s = 0; s < r; s++) {
        set_ctx("%s, mode %d (lambda %.6g)", base_ctx, s, lam[s]);
        double ts = mode_tshare(ws, s);
        CHECK_TRUE(ts >= 0.0 && ts <= 1.0);
        if (lam[s] != 0.0) {
            CHECK_TRUE(ts < 1e-8 || ts > 1.0 - 1e-8);
            CHECK_INT(ts > 0.5 ? 't' : 'r', mode_family(ws, s));
        }
    }
    memcpy(g_ctx, base_ctx, sizeof g_ctx);
}

/* The reduced pair: T^T M T = Ma, T^T K T = Kc (nmodes x nmodes), locked rows of T zero, and
 * dsygv on (Kc, Ma) gives the library's eigenvalues. */
static void check_reduced(const flex_arm *arm, flex_ws *ws, unsigned lock, const double *theta)
{
    int n = flex_arm_ncoords(arm);
    char base_ctx[sizeof g_ctx];
    memcpy(base_ctx, g_ctx, sizeof g_ctx);
    EVAL(ws, theta, FLEX_WANT_SHAPES);
    int r = flex_nmodes(ws);
    const double *lam = flex_eigenvalues(ws);
    const double *m = flex_mass_matrix(ws), *k = flex_stiffness_matrix(ws);
    const double *t = flex_reduction_map(ws);
    CHECK_TRUE(t != NULL && flex_reduced_mass(ws) != NULL && flex_reduced_stiffness(ws) != NULL);
    for (int j = 1; j <= flex_arm_njoints(arm); j++)
        if (lock & (1u << (j - 1))) {
            int c = flex_arm_joint_input(arm, j);
            for (int s = 0; s < r; s++) {
                set_ctx("%s, locked joint %d, column %d of T", base_ctx, j, s);
                CHECK_ABS(0.0, t[c + n * s], 0.0);
            }
        }
    set_ctx("%s, reduced model", base_ctx);
    double ma[NMAX * NMAX], kc[NMAX * NMAX], w[NMAX];
    congruence(n, r, m, t, ma);
    congruence(n, r, k, t, kc);
    CHECK_MATRIX("Ma", r, ma, flex_reduced_mass(ws), 1e-10);
    CHECK_MATRIX("Kc", r, kc, flex_reduced_stiffness(ws), 1e-10);
    gen_eigenvalues(r, flex_reduced_stiffness(ws), flex_reduced_mass(ws), w);
    double wmax = max_abs(r, w);
    for (int s = 0; s < r; s++) {
        set_ctx("%s, eigenvalue %d", base_ctx, s);
        CHECK_ABS(w[s], lam[s], 1e-9 * wmax);
    }
    memcpy(g_ctx, base_ctx, sizeof g_ctx);
}

static void run_shape_cases(int reduced)
{
    static const shape_case cases[] = {
        {"reference", NULL, 0.0, 0.0, 0x0},
        {"reference jtip=0.02 locked 2,3", NULL, 0.02, 0.0, 0x6},
        {"reference jtip=0.02 g=0.3", NULL, 0.02, 0.3, 0x0},
        {"reference g=0.3 locked 1", NULL, 0.0, 0.3, 0x1},
        {"four joints", four_joint_text, NAN, NAN, 0x0},
        {"four joints locked 3", four_joint_text, NAN, NAN, 0x4},
        {"stiffness parameters locked 2", stiff_param_text, NAN, NAN, 0x2},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        arm_case ac = {cases[c].what, cases[c].text, cases[c].jtip, cases[c].g};
        flex_arm *arm = arm_for_case(&ac);
        flex_ws *ws = WS_NEW(arm);
        SET_LOCKS(ws, cases[c].lock);
        for (int r = 0; r < 4; r++) {
            double th[FLEX_MAX_JOINTS];
            random_theta(flex_arm_njoints(arm), th);
            set_ctx("%s, random configuration %d", cases[c].what, r);
            if (reduced)
                check_reduced(arm, ws, cases[c].lock, th);
            else
                check_shapes(arm, ws, cases[c].lock, th);
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

static void test_mode_shapes(void **state)
{
    (void)state;
    run_shape_cases(0);
}

static void test_reduced_model(void **state)
{
    (void)state;
    run_shape_cases(1);
}

/* ---------------------------------------------------------------- four joints */

/* Mass lives in 4 rotors and in each body's motion across its link (axial stiffness is
 * infinite): 2 directions per body, so 4 + 3 * 2 = 10 modes; rigid modes are the 4 joint
 * rotations. Tangential: th1, vy2, vy3', vy4' (1 rigid + 3); radial: th2..th4, vz2, vz3', vz4'
 * (3 rigid + 3). */
static void test_four_joint_arm(void **state)
{
    (void)state;
    static const double configs[][4] = {
        {0, 90, 0, 0}, {0, 60, 60, -30}, {0, 30, 100, 45}, {0, 120, -40, 80}, {0, 15, 150, 10}};
    static const double th1s[] = {0.9, -2.5, 6.0};
    flex_arm *arm = ARM_FROM_TEXT(four_joint_text);
    set_ctx("four joints, structure");
    CHECK_INT(4, flex_arm_njoints(arm));
    CHECK_INT(3, flex_arm_nbodies(arm));
    CHECK_INT(4 + 3 * 5, flex_arm_ncoords(arm));
    flex_ws *ws = WS_NEW(arm);
    for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
        set_ctx("four joints at %g,%g,%g,%g", configs[c][0], configs[c][1], configs[c][2],
                configs[c][3]);
        double th[4] = {0.0, deg(configs[c][1]), deg(configs[c][2]), deg(configs[c][3])};
        EVAL(ws, th, 0);
        CHECK_INT(10, flex_nmodes(ws));
        CHECK_INT(4, count_exact_zeros(ws));
        int nt = 0;
        for (int i = 0; i < 10; i++) {
            CHECK_TRUE(isfinite(mode_freq(ws, i)));
            CHECK_TRUE(mode_freq(ws, i) >= 0.0);
            if (i >= 4 && mode_family(ws, i) == FLEX_FAM_T)
                nt++;
        }
        CHECK_INT(3, nt);
        mode_list ref;
        take_modes(ws, &ref);
        for (size_t k = 0; k < sizeof th1s / sizeof th1s[0]; k++) {
            set_ctx("four joints at %g,%g,%g,%g, th1=%g rad", configs[c][0], configs[c][1],
                    configs[c][2], configs[c][3], th1s[k]);
            th[0] = th1s[k];
            EVAL(ws, th, 0);
            CHECK_SAME_MODES(ws, &ref, 1e-10);
        }
        /* Locking joints 2..4 leaves th1 the only rigid mode, and 1 + 6 modes. */
        set_ctx("four joints at %g,%g,%g,%g, joints 2-4 locked", configs[c][0], configs[c][1],
                configs[c][2], configs[c][3]);
        SET_LOCKS(ws, 0xe);
        EVAL(ws, th, 0);
        CHECK_INT(7, flex_nmodes(ws));
        CHECK_INT(1, count_exact_zeros(ws));
        SET_LOCKS(ws, 0x0);
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- static compliance */

/* Tip compliance C = Jd Kdd^-1 Jd^T over the deflection coordinates, against beam theory for
 * link 2 (k = EI/l^3, kt = GIp/l, length l) carrying link 3 (Kb3 = 1, length 1). In the basis
 * d (along link 3), y (plane normal), n (in plane, across link 3), with c = cos th3, s = sin th3:
 *   C_yy = 1/3 + 1/(3k) + c/(k l) + c^2/(k l^2) + s^2/kt
 *   C_nn = 1/3 + c^2/(3k) + c/(k l) + 1/(k l^2)
 *   C_dd = s^2/(3k),  C_dn = -s c/(3k) - s/(2 k l),  C_dy = C_ny = 0.
 * Straight (th3 = 0, k = l = 1) C_yy = C_nn = 8/3, the uniform cantilever of notes 2. */
static void test_static_compliance(void **state)
{
    (void)state;
    static const struct { double k, kt, l; } sets[] = {
        {1.0, 0.75, 1.0}, {1.7, 0.4, 0.8}, {0.6, 1.5, 1.3}};
    static const double configs[][3] = {{0, 90, 0}, {0.4, 60, 60}, {-1.0, 30, 120},
                                        {2.0, 100, -45}, {0, 90, 90}};
    flex_arm *arm = REFERENCE_ARM();
    flex_ws *ws = WS_NEW(arm);
    int n = flex_arm_ncoords(arm), kind[NMAX], dof[NMAX], nd = 0;
    classify_coords(arm, kind);
    for (int i = 0; i < n; i++)
        if (kind[i] == 0)
            dof[nd++] = i;
    CHECK_INT(10, nd);
    int tip = flex_arm_body_index(arm, "tip"), elbow = flex_arm_body_index(arm, "elbow");
    for (size_t s = 0; s < sizeof sets / sizeof sets[0]; s++) {
        SET_PARAM(arm, "k", sets[s].k);
        SET_PARAM(arm, "kt", sets[s].kt);
        SET_PARAM(arm, "l", sets[s].l);
        double k = sets[s].k, kt = sets[s].kt, l = sets[s].l;
        for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++) {
            set_ctx("k=%g kt=%g l=%g at th=%g,%g,%g", k, kt, l, configs[c][0], configs[c][1],
                    configs[c][2]);
            double th[3] = {configs[c][0], deg(configs[c][1]), deg(configs[c][2])};
            EVAL(ws, th, 0);
            const double *kf = flex_stiffness_matrix(ws);
            double kdd[NMAX * NMAX];
            for (int i = 0; i < nd; i++)
                for (int j = 0; j < nd; j++)
                    kdd[i + nd * j] = kf[dof[i] + n * dof[j]];
            for (int body = 0; body < 2; body++) {
                int b = body == 0 ? tip : elbow;
                double jv[3 * NMAX], jw[3 * NMAX], x[NMAX * 3], kcopy[NMAX * NMAX];
                flex_status st = flex_body_jacobian(ws, b, jv, jw);
                CHECK_STATUS(FLEX_OK, st, flex_ws_errmsg(ws));
                for (int i = 0; i < nd; i++)
                    for (int a = 0; a < 3; a++)
                        x[i + nd * a] = jv[a + 3 * dof[i]];
                memcpy(kcopy, kdd, sizeof(double) * (size_t)(nd * nd));
                lapack_int info = LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', nd, 3, kcopy, nd, x, nd);
                CHECK_INT(0, info);
                double cb[9];
                for (int a = 0; a < 3; a++)
                    for (int e = 0; e < 3; e++) {
                        double sum = 0.0;
                        for (int i = 0; i < nd; i++)
                            sum += jv[a + 3 * dof[i]] * x[i + nd * e];
                        cb[a + 3 * e] = sum;
                    }
                /* The local basis in the base frame. */
                double c1 = cos(th[0]), s1 = sin(th[0]), s2 = sin(th[1]), c2 = cos(th[1]);
                double s23 = sin(th[1] + th[2]), c23 = cos(th[1] + th[2]);
                double c3 = cos(th[2]), s3 = sin(th[2]);
                double basis[3][3], expect[3][3];
                if (body == 0) {
                    double d[3] = {c1 * s23, s1 * s23, c23}, nn[3] = {-c1 * c23, -s1 * c23, s23};
                    memcpy(basis[0], d, sizeof d);
                    memcpy(basis[2], nn, sizeof nn);
                    double cdn = -s3 * c3 / (3 * k) - s3 / (2 * k * l);
                    double e[3][3] = {
                        {s3 * s3 / (3 * k), 0, cdn},
                        {0, 1.0 / 3 + 1 / (3 * k) + c3 / (k * l) + c3 * c3 / (k * l * l) +
                                s3 * s3 / kt, 0},
                        {cdn, 0, 1.0 / 3 + c3 * c3 / (3 * k) + c3 / (k * l) + 1 / (k * l * l)}};
                    memcpy(expect, e, sizeof e);
                } else {
                    double x2[3] = {c1 * s2, s1 * s2, c2}, z2[3] = {-c1 * c2, -s1 * c2, s2};
                    memcpy(basis[0], x2, sizeof x2);
                    memcpy(basis[2], z2, sizeof z2);
                    double e[3][3] = {{0, 0, 0}, {0, 1 / (3 * k), 0}, {0, 0, 1 / (3 * k)}};
                    memcpy(expect, e, sizeof e);
                }
                double y[3] = {-s1, c1, 0};
                memcpy(basis[1], y, sizeof y);
                for (int a = 0; a < 3; a++)
                    for (int e = 0; e < 3; e++) {
                        double sum = 0.0;
                        for (int i = 0; i < 3; i++)
                            for (int j = 0; j < 3; j++)
                                sum += basis[a][i] * cb[i + 3 * j] * basis[e][j];
                        set_ctx("k=%g kt=%g l=%g at th=%g,%g,%g, %s compliance (%d,%d)", k, kt,
                                l, configs[c][0], configs[c][1], configs[c][2],
                                body == 0 ? "tip" : "elbow", a, e);
                        CHECK_ABS(expect[a][e], sum, 1e-10);
                    }
            }
        }
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- bad input */

/* Issue 12 rows 1 and 2: values that only together make a physical arm. A tip inertia
 * (ixx ja, iyy izz jb, ixy jc) is positive semi-definite when ja jb >= jc^2: from ja = 0.02,
 * jb = 0.04, jc = 0.01, the vector (jc 0.03, ja 0.05) is physical, its first entry alone is
 * not. flex_arm_set_values takes it whole, and a refused vector leaves every value as it was,
 * so what an evaluation sees never depends on the point refused before it. */
static void test_set_values_whole(void **state)
{
    (void)state;
    flex_arm *arm = ARM_FROM_TEXT("param ja 0.02\nparam jb 0.04\nparam jc 0.01\n"
                                  "joint t axis=z inertia=1\nbody b mass=1 ixx=ja iyy=jb izz=jb ixy=jc\n");
    int idx[2] = {flex_arm_param_index(arm, "jc"), flex_arm_param_index(arm, "ja")};
    double both[2] = {0.03, 0.05}, bad[2] = {0.03, 0.001};
    set_ctx("jc alone");
    CHECK_STATUS(FLEX_EVALUE, flex_arm_set_values(arm, 1, idx, both), flex_arm_errmsg(arm));
    CHECK_ABS(0.01, GET_PARAM(arm, "jc"), 0);
    set_ctx("jc and ja together, in the order that passes through a non-physical arm");
    CHECK_STATUS(FLEX_OK, flex_arm_set_values(arm, 2, idx, both), flex_arm_errmsg(arm));
    CHECK_ABS(0.03, GET_PARAM(arm, "jc"), 0);
    CHECK_ABS(0.05, GET_PARAM(arm, "ja"), 0);
    set_ctx("a refused vector changes nothing");
    CHECK_STATUS(FLEX_EVALUE, flex_arm_set_values(arm, 2, idx, bad), flex_arm_errmsg(arm));
    CHECK_ABS(0.03, GET_PARAM(arm, "jc"), 0);
    CHECK_ABS(0.05, GET_PARAM(arm, "ja"), 0);
    set_ctx("the same name twice: the later value");
    int twice[2] = {idx[1], idx[1]};
    double values[2] = {0.9, 0.06};
    CHECK_STATUS(FLEX_OK, flex_arm_set_values(arm, 2, twice, values), flex_arm_errmsg(arm));
    CHECK_ABS(0.06, GET_PARAM(arm, "ja"), 0);
    flex_arm_free(arm);
}

static void test_bad_params(void **state)
{
    (void)state;
    flex_arm *arm = REFERENCE_ARM();
    static const struct { const char *name; double value; flex_status st; } cases[] = {
        {"nope", 1.0, FLEX_EPARAM},   {"K", 1.0, FLEX_EPARAM},     {"", 1.0, FLEX_EPARAM},
        {"k", -1.0, FLEX_EVALUE},     {"kt", -0.5, FLEX_EVALUE},   {"kt3", -1.0, FLEX_EVALUE},
        {"m", -0.5, FLEX_EVALUE},     {"j1", -0.01, FLEX_EVALUE},  {"jtip", -0.1, FLEX_EVALUE},
        {"l", 0.0, FLEX_EVALUE},      {"l", -1.0, FLEX_EVALUE},    {"k", NAN, FLEX_EVALUE},
        {"m", INFINITY, FLEX_EVALUE}, {"kt", -INFINITY, FLEX_EVALUE},
        {"k", 2.0, FLEX_OK},          {"jtip", 0.0, FLEX_OK},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        set_ctx("flex_arm_set(\"%s\", %g)", cases[i].name, cases[i].value);
        flex_status st = flex_arm_set(arm, cases[i].name, cases[i].value);
        CHECK_STATUS(cases[i].st, st, flex_arm_errmsg(arm));
        if (cases[i].st != FLEX_OK)
            CHECK_TRUE(flex_arm_errmsg(arm)[0] != '\0');
    }
    set_ctx("flex_arm_get unknown");
    double v = 0.0;
    flex_status st = flex_arm_get(arm, "nope", &v);
    CHECK_STATUS(FLEX_EPARAM, st, flex_arm_errmsg(arm));
    CHECK_INT(-1, flex_arm_param_index(arm, "nope"));
    set_ctx("flex_arm_set_index out of range");
    st = flex_arm_set_index(arm, flex_arm_nparams(arm), 1.0);
    CHECK_STATUS(FLEX_EINVAL, st, flex_arm_errmsg(arm));
    st = flex_arm_set_index(arm, -1, 1.0);
    CHECK_STATUS(FLEX_EINVAL, st, flex_arm_errmsg(arm));
    set_ctx("flex_arm_set_index negative value");
    st = flex_arm_set_index(arm, flex_arm_param_index(arm, "m"), -2.0);
    CHECK_STATUS(FLEX_EVALUE, st, flex_arm_errmsg(arm));
    set_ctx("strerror");
    static const flex_status codes[] = {FLEX_OK,     FLEX_EINVAL,  FLEX_ENOMEM,
                                        FLEX_EPARAM, FLEX_EVALUE,  FLEX_ESYNTAX,
                                        FLEX_ELAPACK, FLEX_ELOCK,  FLEX_ELIMIT};
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        CHECK_TRUE(flex_strerror(codes[i]) != NULL && flex_strerror(codes[i])[0] != '\0');
    flex_arm_free(arm);
}

/* Lines 1-3 are a comment, a blank line and a good parameter, so line numbers are counted. */
#define HEAD "# a comment line\n\nparam a 1\n"
#define TAIL_OK "joint t axis=z inertia=1\nbody b mass=1\n"

typedef struct {
    const char *text;
    int line;                 /* line the message must name; 0 = any */
    flex_status st1, st2;     /* accepted statuses */
} bad_text;

static const bad_text bad_texts[] = {
    {HEAD "frobnicate 3\n" TAIL_OK, 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1 colour=red\nbody b mass=1\n", 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nflex f kb=1 kt=1\nbody b mass=1\n", 5, FLEX_ESYNTAX,
     FLEX_ESYNTAX},
    {HEAD "joint t axis=z axis=y inertia=1\nbody b mass=1\n", 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=nope\nbody b mass=1\n", 4, FLEX_ESYNTAX, FLEX_EPARAM},
    {HEAD "joint t axis=z inertia=1\nbody b mass=-1\n", 5, FLEX_EVALUE, FLEX_EVALUE},
    {HEAD "joint t axis=z inertia=1\nflex f length=1 kb=-2 kt=1\nbody b mass=1\n", 5,
     FLEX_EVALUE, FLEX_EVALUE},
    {HEAD "joint t axis=z inertia=1\nflex f length=0 kb=1 kt=1\nbody b mass=1\n", 5, FLEX_EVALUE,
     FLEX_EVALUE},
    {HEAD "param neg -1\njoint t axis=z inertia=neg\nbody b mass=1\n", 0, FLEX_EVALUE,
     FLEX_EVALUE},
    {HEAD "joint t axis=z inertia=1\nbody b mass=1\nbody b mass=2\n", 6, FLEX_ESYNTAX,
     FLEX_EVALUE},
    {HEAD "joint t axis=z inertia=1\nrigid x=1\n", 0, FLEX_ESYNTAX, FLEX_EVALUE},
    {HEAD "rigid x=1\nbody b mass=1\n", 0, FLEX_ESYNTAX, FLEX_EVALUE},
    {HEAD "joint t axis=w inertia=1\nbody b mass=1\n", 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis = z inertia=1\nbody b mass=1\n", 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nflex f length=1.0x kb=1 kt=1\nbody b mass=1\n", 5,
     FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nbody b mass=1 ixx=1 iyy=1 izz=1 ixy=5\n", 5, FLEX_EVALUE,
     FLEX_EVALUE},
    {HEAD "param 1a 3\n" TAIL_OK, 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1 gear=0\nbody b mass=1\n", 4, FLEX_EVALUE, FLEX_EVALUE},
    {HEAD "joint t axis=z inertia=-0.1\nbody b mass=1\n", 4, FLEX_EVALUE, FLEX_EVALUE},
    {HEAD "param b\n" TAIL_OK, 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "param a 2\n" TAIL_OK, 4, FLEX_ESYNTAX, FLEX_EVALUE},
    {HEAD "joint t axis=z\nrotate axis=y\nbody b mass=1\n", 5, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nbody b mass=1 iyy=-0.5\n", 5, FLEX_EVALUE, FLEX_EVALUE},
    /* a link's stiffness in neither or in both forms; the traps of an omitted stiffness, an
     * unused parameter and a rotor name that is taken */
    {HEAD "joint t axis=z inertia=1\nflex f length=1 kb=1\nbody b mass=1\n", 5, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nflex f length=1 kby=1 kt=1\nbody b mass=1\n", 5, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nflex f length=1 kb=1 eiy=2 kt=1\nbody b mass=1\n", 5, FLEX_ESYNTAX,
     FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nflex f length=1 ei=1 gj=1 kt=1\nbody b mass=1\n", 5, FLEX_ESYNTAX,
     FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=1\nflex f length=1e-30 ei=1 gj=1\nbody b mass=1\n", 5, FLEX_EVALUE,
     FLEX_EVALUE},
    {HEAD TAIL_OK, 3, FLEX_ESYNTAX, FLEX_ESYNTAX},
    {HEAD "joint j_rotor axis=z inertia=a\njoint j axis=y gear=5\nbody b mass=1\n", 5, FLEX_ESYNTAX,
     FLEX_ESYNTAX},
    {HEAD "joint t axis=z inertia=a\nbody b mass=inf\n", 5, FLEX_EVALUE, FLEX_EVALUE},
    {HEAD "joint t axis=z inertia=a gear=-inf\nbody b mass=1\n", 4, FLEX_ESYNTAX, FLEX_ESYNTAX},
};

static void check_bad_text(const char *text, int line, flex_status st1, flex_status st2)
{
    flex_arm *arm = flex_arm_new();
    CHECK_TRUE(arm != NULL);
    flex_status st = flex_arm_read(arm, text, strlen(text), "bad.arm");
    const char *msg = flex_arm_errmsg(arm);
    if (st != st1 && st != st2)
        fail_msg("[%s] flex_arm_read: expected status %s or %s, actual %d (%s); message \"%s\"",
                 g_ctx, flex_strerror(st1), flex_strerror(st2), (int)st, flex_strerror(st), msg);
    char where[32];
    if (line > 0)
        snprintf(where, sizeof where, "bad.arm:%d:", line);
    else
        snprintf(where, sizeof where, "bad.arm:");
    if (!strstr(msg, where))
        fail_msg("[%s] message \"%s\" does not contain \"%s\"", g_ctx, msg, where);
    /* The arm stays empty, and can take a good description afterwards. */
    CHECK_INT(0, flex_arm_ncoords(arm));
    CHECK_INT(0, flex_arm_njoints(arm));
    CHECK_INT(0, flex_arm_nbodies(arm));
    CHECK_INT(0, flex_arm_nparams(arm));
    st = flex_arm_read(arm, TAIL_OK, strlen(TAIL_OK), "good.arm");
    CHECK_STATUS(FLEX_OK, st, flex_arm_errmsg(arm));
    CHECK_INT(1, flex_arm_ncoords(arm));
    flex_arm_free(arm);
}

static void test_bad_descriptions(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof bad_texts / sizeof bad_texts[0]; i++) {
        set_ctx("bad text %zu: \"%.60s...\"", i, bad_texts[i].text + strlen(HEAD));
        check_bad_text(bad_texts[i].text, bad_texts[i].line, bad_texts[i].st1, bad_texts[i].st2);
    }

    /* Limits: 65 coordinates, 17 bodies, 17 joints. */
    static char buf[4096];
    size_t len = 0;
    len += (size_t)snprintf(buf + len, sizeof buf - len, "joint t axis=z inertia=1\n");
    for (int i = 0; i < 13; i++)
        len += (size_t)snprintf(buf + len, sizeof buf - len, "flex f%d length=1 kb=1 kt=1\n", i);
    snprintf(buf + len, sizeof buf - len, "body b mass=1\n");
    set_ctx("66 coordinates");
    check_bad_text(buf, 0, FLEX_ELIMIT, FLEX_ELIMIT);

    len = (size_t)snprintf(buf, sizeof buf, "joint t axis=z inertia=1\n");
    for (int i = 0; i < 17; i++)
        len += (size_t)snprintf(buf + len, sizeof buf - len, "rigid x=1\nbody b%d mass=1\n", i);
    set_ctx("17 bodies");
    check_bad_text(buf, 0, FLEX_ELIMIT, FLEX_ELIMIT);

    len = 0;
    for (int i = 0; i < 17; i++)
        len += (size_t)snprintf(buf + len, sizeof buf - len, "joint t%d axis=z inertia=1\n", i);
    snprintf(buf + len, sizeof buf - len, "rigid x=1\nbody b mass=1\n");
    set_ctx("17 joints");
    check_bad_text(buf, 0, FLEX_ELIMIT, FLEX_ELIMIT);

    /* The length is respected: what follows it is not read. */
    set_ctx("text with len shorter than the buffer");
    static const char longer[] = TAIL_OK "frobnicate\n";
    flex_arm *arm = flex_arm_new();
    flex_status st = flex_arm_read(arm, longer, strlen(TAIL_OK), "cut.arm");
    CHECK_STATUS(FLEX_OK, st, flex_arm_errmsg(arm));
    flex_arm_free(arm);
}

/* A link's stiffness as a tip stiffness (kb = E I / L^3, kt = G J / L) or physically (ei, gj,
 * rescaled by the length): the same arm at every length. */
static void test_link_stiffness_forms(void **state)
{
    (void)state;
    static const char physical[] =
        "param L 1\nparam EI 1\nparam GJ 1\n"
        "joint th1 axis=z inertia=0.2\nflex a length=L ei=EI gj=GJ\nbody tip mass=0.7 ixx=0.01 iyy=0.02 izz=0.03\n";
    static const char tip_form[] =
        "param L 1\nparam kb 1\nparam kt 1\n"
        "joint th1 axis=z inertia=0.2\nflex a length=L kb=kb kt=kt\nbody tip mass=0.7 ixx=0.01 iyy=0.02 izz=0.03\n";
    static const struct { double L, ei, gj; } cases[] = {{1, 1, 1}, {2.5, 3, 0.4}, {0.3, 0.02, 0.7}};
    flex_arm *a = ARM_FROM_TEXT(physical), *b = ARM_FROM_TEXT(tip_form);
    flex_ws *wa = WS_NEW(a), *wb = WS_NEW(b);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double L = cases[c].L, th = 0.3;
        set_ctx("L=%g ei=%g gj=%g", L, cases[c].ei, cases[c].gj);
        SET_PARAM(a, "L", L);
        SET_PARAM(a, "EI", cases[c].ei);
        SET_PARAM(a, "GJ", cases[c].gj);
        SET_PARAM(b, "L", L);
        SET_PARAM(b, "kb", cases[c].ei / (L * L * L));
        SET_PARAM(b, "kt", cases[c].gj / L);
        EVAL(wa, &th, 0);
        EVAL(wb, &th, 0);
        mode_list ref;
        take_modes(wb, &ref);
        CHECK_SAME_MODES(wa, &ref, 1e-13);
    }
    flex_ws_free(wa);
    flex_ws_free(wb);
    flex_arm_free(a);
    flex_arm_free(b);
}

static void test_bad_indices_and_locks(void **state)
{
    (void)state;
    flex_arm *arm = REFERENCE_ARM();
    flex_ws *ws = WS_NEW(arm);
    set_ctx("locks");
    static const struct { unsigned mask; flex_status st; } locks[] = {
        {0x8, FLEX_ELOCK}, {0x9, FLEX_ELOCK}, {1u << 15, FLEX_ELOCK}, {1u << 31, FLEX_ELOCK},
        {0x7, FLEX_OK},    {0x6, FLEX_OK},    {0x0, FLEX_OK}};
    for (size_t i = 0; i < sizeof locks / sizeof locks[0]; i++) {
        set_ctx("flex_ws_set_locks(0x%x)", locks[i].mask);
        flex_status st = flex_ws_set_locks(ws, locks[i].mask);
        CHECK_STATUS(locks[i].st, st, flex_ws_errmsg(ws));
    }
    /* All joints locked: no rigid mode left, 4 flexible ones. */
    set_ctx("all joints locked");
    SET_LOCKS(ws, 0x7);
    double th[3] = {0.0, deg(60), deg(60)};
    EVAL(ws, th, 0);
    CHECK_INT(4, flex_nmodes(ws));
    CHECK_INT(0, count_exact_zeros(ws));
    SET_LOCKS(ws, 0x0);
    EVAL(ws, th, 0);

    set_ctx("indices");
    double pos[3], rot[9], jv[3 * NMAX], jw[3 * NMAX];
    flex_status st = flex_body_pose(arm, th, NULL, flex_arm_nbodies(arm), pos, rot);
    CHECK_STATUS(FLEX_EINVAL, st, flex_arm_errmsg(arm));
    st = flex_body_pose(arm, th, NULL, -1, pos, rot);
    CHECK_STATUS(FLEX_EINVAL, st, flex_arm_errmsg(arm));
    st = flex_body_jacobian(ws, flex_arm_nbodies(arm), jv, jw);
    CHECK_STATUS(FLEX_EINVAL, st, flex_ws_errmsg(ws));
    st = flex_body_jacobian(ws, -1, jv, jw);
    CHECK_STATUS(FLEX_EINVAL, st, flex_ws_errmsg(ws));
    CHECK_TRUE(flex_arm_param_name(arm, flex_arm_nparams(arm)) == NULL);
    CHECK_TRUE(flex_arm_param_name(arm, -1) == NULL);
    CHECK_INT(-1, flex_arm_coord_index(arm, "vy9"));
    CHECK_INT(-1, flex_arm_body_index(arm, "wrist"));
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* ---------------------------------------------------------------- main */

/* flex_eigen_sensitivity against central differences of the eigenvalues themselves (two full
 * evaluations per parameter), for parameters entering linearly (k, kt, m, jtip, j1) and one that
 * does not (the length l), with and without a tip inertia and locks. */
static void test_eigen_sensitivity_fd(void **state)
{
    (void)state;
    static const char *const names[] = { "k", "kt", "m", "jtip", "j1", "l", "kt3" };
    static const struct { double jtip; unsigned locks; } cases[] = { { 0, 0 }, { 0.02, 0 }, { 0.015, 0x6 } };
    flex_arm *arm = REFERENCE_ARM();
    flex_ws *ws = WS_NEW(arm);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        set_param_at(__FILE__, __LINE__, arm, "jtip", cases[c].jtip);
        CHECK_STATUS(FLEX_OK, flex_ws_set_locks(ws, cases[c].locks), flex_ws_errmsg(ws));
        for (int trial = 0; trial < 4; trial++) {
            double th[3] = { rng_uniform(-3, 3), rng_uniform(0.2, 2.9), rng_uniform(-2.5, 2.5) };
            for (size_t p = 0; p < sizeof names / sizeof names[0]; p++) {
                int pi = flex_arm_param_index(arm, names[p]);
                double p0 = param_value(arm, pi), h = 1e-5 * fmax(p0, 1e-2);
                double dl[FLEX_MAX_COORDS], lp[FLEX_MAX_COORDS], lm[FLEX_MAX_COORDS];
                CHECK_STATUS(FLEX_OK, flex_eval(ws, th, FLEX_WANT_SHAPES), flex_ws_errmsg(ws));
                int nm = flex_nmodes(ws);
                CHECK_STATUS(FLEX_OK, flex_eigen_sensitivity(ws, pi, dl), flex_ws_errmsg(ws));
                CHECK_REL(p0, param_value(arm, pi), 0);   /* left as it was */
                if (p0 - h < 0) { h = p0 > 0 ? p0 / 2 : 0; }
                if (h == 0) continue;   /* jtip = 0: a one-sided limit, not a derivative */
                CHECK_STATUS(FLEX_OK, flex_arm_set_index(arm, pi, p0 + h), flex_arm_errmsg(arm));
                CHECK_STATUS(FLEX_OK, flex_eval(ws, th, 0), flex_ws_errmsg(ws));
                CHECK_INT(nm, flex_nmodes(ws));
                memcpy(lp, flex_eigenvalues(ws), (size_t)nm * sizeof *lp);
                CHECK_STATUS(FLEX_OK, flex_arm_set_index(arm, pi, p0 - h), flex_arm_errmsg(arm));
                CHECK_STATUS(FLEX_OK, flex_eval(ws, th, 0), flex_ws_errmsg(ws));
                memcpy(lm, flex_eigenvalues(ws), (size_t)nm * sizeof *lm);
                CHECK_STATUS(FLEX_OK, flex_arm_set_index(arm, pi, p0), flex_arm_errmsg(arm));
                double scale = max_abs(nm, lp);
                for (int m = 0; m < nm; m++) {
                    snprintf(g_ctx, sizeof g_ctx, "case %zu trial %d d lambda_%d / d %s", c, trial, m + 1, names[p]);
                    CHECK_ABS((lp[m] - lm[m]) / (2 * h), dl[m], 1e-5 * scale / fmax(p0, 1e-2));
                }
            }
        }
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
}

/* flex_assign against every permutation of a small problem, and a rectangular one. */
static void test_assignment(void **state)
{
    (void)state;
    enum { N = 6 };
    for (int trial = 0; trial < 20; trial++) {
        double cost[N * N];
        for (int i = 0; i < N * N; i++) cost[i] = rng_uniform(0, 10);
        int col_of[N], perm[N] = { 0, 1, 2, 3, 4, 5 }, used[N] = { 0 };
        CHECK_STATUS(FLEX_OK, flex_assign(N, N, cost, col_of), "");
        double got = 0, best = INFINITY;
        for (int i = 0; i < N; i++) { got += cost[i * N + col_of[i]]; CHECK_TRUE(!used[col_of[i]]); used[col_of[i]] = 1; }
        /* Heap's algorithm over all 720 permutations */
        int cnt[N] = { 0 }, k = 0;
        for (;;) {
            double s = 0;
            for (int i = 0; i < N; i++) s += cost[i * N + perm[i]];
            if (s < best) best = s;
            while (k < N && cnt[k] >= k) cnt[k++] = 0;
            if (k == N) break;
            int a = k % 2 ? cnt[k] : 0, t = perm[a];
            perm[a] = perm[k];
            perm[k] = t;
            cnt[k]++;
            k = 0;
        }
        snprintf(g_ctx, sizeof g_ctx, "trial %d", trial);
        CHECK_REL(best, got, 1e-12);
    }
    /* 2 rows, 4 columns: row 0 prefers column 3, row 1 columns 3 then 0 */
    const double rect[8] = { 5, 4, 3, 1, 2, 9, 9, 1 };
    int col[2];
    CHECK_STATUS(FLEX_OK, flex_assign(2, 4, rect, col), "");
    CHECK_INT(3, col[0]);
    CHECK_INT(0, col[1]);
    CHECK_STATUS(FLEX_EINVAL, flex_assign(3, 2, rect, col), "");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reference_structure),
        cmocka_unit_test(test_notes_table),
        cmocka_unit_test(test_tip_inertia_and_locks),
        cmocka_unit_test(test_gravity_examples),
        cmocka_unit_test(test_gravity_pendulum),
        cmocka_unit_test(test_paper_closed_forms),
        cmocka_unit_test(test_paper_reduced_matrices),
        cmocka_unit_test(test_cantilever_tip_mass),
        cmocka_unit_test(test_rigid_limits),
        cmocka_unit_test(test_th1_invariance),
        cmocka_unit_test(test_stiffness_scaling),
        cmocka_unit_test(test_mk_symmetric_psd),
        cmocka_unit_test(test_jacobians_fd),
        cmocka_unit_test(test_mass_from_jacobians),
        cmocka_unit_test(test_mode_shapes),
        cmocka_unit_test(test_reduced_model),
        cmocka_unit_test(test_four_joint_arm),
        cmocka_unit_test(test_compliant_gear),
        cmocka_unit_test(test_static_compliance),
        cmocka_unit_test(test_bad_params),
        cmocka_unit_test(test_set_values_whole),
        cmocka_unit_test(test_bad_descriptions),
        cmocka_unit_test(test_link_stiffness_forms),
        cmocka_unit_test(test_bad_indices_and_locks),
        cmocka_unit_test(test_eigen_sensitivity_fd),
        cmocka_unit_test(test_assignment),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
