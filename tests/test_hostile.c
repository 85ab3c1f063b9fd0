/* test_hostile.c: the model at and near singular postures, with zero and huge stiffness, tiny
 * and huge masses, everything locked, and gravity strong enough to make the arm unstable or
 * buckle it: a correct answer or a clear status, never a NaN, never a hang. Gravity cases run
 * with the static equilibrium (the default) and with the legacy undeflected linearization. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "flex.h"
#include "model_helpers.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180)

typedef struct {
    const char *what;
    const char *param[3];
    double value[3];
    unsigned locks;
    double th2, th3;         /* degrees */
    int nmodes;              /* expected number of modes, -1: don't check */
    int nzero;               /* expected exact zeros, -1: don't check */
    int nneg;                /* expected unstable modes, -1: don't check */
    int undeflected;         /* gravity linearized at the undeflected pose (legacy) */
    int buckled;             /* flex_eval must say FLEX_EBUCKLED */
} hostile_case;

static const hostile_case cases[] = {
    { "folded arm th3 = 180", { NULL }, { 0 }, 0, 60, 180, 7, 3, 0, 0, 0 },
    { "folded arm th3 = 180 - 1e-9", { NULL }, { 0 }, 0, 60, 180 - 1e-9, 7, 3, 0, 0, 0 },
    { "arm vertical th2 = 0", { NULL }, { 0 }, 0, 0, 0, 7, 3, 0, 0, 0 },
    { "arm vertical and folded", { NULL }, { 0 }, 0, 0, 180, 7, 3, 0, 0, 0 },
    { "link 2 without bending stiffness (mechanism: all 7 free)", { "k" }, { 0 }, 0, 60, 60, 7, 7, 0, 0, 0 },
    { "links without torsional stiffness", { "kt", "kt3" }, { 0, 0 }, 0, 60, 60, 7, -1, 0, 0, 0 },
    { "link 2 nearly rigid (k = 1e10)", { "k" }, { 1e10 }, 0, 60, 60, 7, 3, 0, 0, 0 },
    { "tiny elbow mass", { "m" }, { 1e-12 }, 0, 60, 60, -1, 3, 0, 0, 0 },
    /* against 1e12 every other inertia is below the massless threshold (1e-10 of the largest):
     * what is left is the elbow, moved rigidly by joints 1 and 2 (docs/arm-format.md) */
    { "huge elbow mass: the rest is negligible", { "m" }, { 1e12 }, 0, 60, 60, 2, 2, 0, 0, 0 },
    { "large elbow mass", { "m" }, { 1e6 }, 0, 60, 60, 7, 3, 0, 0, 0 },
    { "tiny rotor inertias", { "j1", "j2", "j3" }, { 1e-14, 1e-14, 1e-14 }, 0, 60, 60, -1, -1, 0, 0, 0 },
    { "huge rotor inertias (joints nearly locked)", { "j1", "j2", "j3" }, { 1e8, 1e8, 1e8 }, 0, 60, 60, 7, 3, 0, 0, 0 },
    { "negligible tip inertia is massless", { "jtip" }, { 1e-16 }, 0, 60, 60, 7, 3, 0, 0, 0 },
    { "large tip inertia", { "jtip" }, { 1e4 }, 0, 60, 60, 9, 3, 0, 0, 0 },
    { "all three joints locked", { NULL }, { 0 }, 0x7, 60, 60, 4, 0, 0, 0, 0 },
    { "all locked, tip inertia", { "jtip" }, { 0.02 }, 0x7, 60, 60, 6, 0, 0, 0, 0 },
    { "gravity, joints free: unstable", { "g" }, { 0.3 }, 0, 60, 60, 7, -1, -1, 1, 0 },
    { "strong gravity, joints 2 3 locked", { "g" }, { 100 }, 0x6, 60, 60, 5, -1, -1, 1, 0 },
    { "gravity, arm hanging straight down", { "g" }, { 0.3 }, 0, 180, 0, 7, -1, 0, 1, 0 },
    /* at the equilibrium the sag gives the tip's motion along link 3 inertia: one mode more */
    { "gravity at the equilibrium, joints free: unstable", { "g" }, { 0.3 }, 0, 60, 60, 8, -1, -1, 0, 0 },
    { "strong gravity at the equilibrium, joints 2 3 locked: links hang far over", { "g" }, { 100 }, 0x6, 60, 60,
      6, 1, 0, 0, 0 },
    { "gravity at the equilibrium, hanging straight down: no sag", { "g" }, { 0.3 }, 0, 180, 0, 7, -1, 0, 0, 0 },
    { "standing straight up past the critical load: buckled", { "g" }, { 0.8 }, 0x6, 0, 0, 0, 0, 0, 0, 1 },
    { "standing straight up, strong gravity: buckled", { "g" }, { 100 }, 0x6, 0, 0, 0, 0, 0, 0, 1 },
    { "compliant drives, strong gravity, free joints", { "kg1", "kg2", "g" }, { 5, 0.5, 2 }, 0, 30, 90, -1, -1, -1, 0,
      0 },
};

static void test_hostile_cases(void **state)
{
    (void)state;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const hostile_case *hc = &cases[c];
        flex_arm *arm = flex_arm_new();
        assert_int_equal(flex_arm_read_reference(arm), FLEX_OK);
        for (int p = 0; p < 3 && hc->param[p]; p++)
            if (flex_arm_set(arm, hc->param[p], hc->value[p]) != FLEX_OK)
                fail_msg("%s: set %s: %s", hc->what, hc->param[p], flex_arm_errmsg(arm));
        if (hc->undeflected) assert_int_equal(flex_arm_set_gravity_pose(arm, FLEX_POSE_UNDEFLECTED), FLEX_OK);
        flex_ws *ws = flex_ws_new(arm);
        assert_non_null(ws);
        assert_int_equal(flex_ws_set_locks(ws, hc->locks), FLEX_OK);
        for (int th1 = 0; th1 < 2; th1++) {
            double th[3] = { th1 * 0.7, hc->th2 * DEG, hc->th3 * DEG };
            flex_status st = flex_eval(ws, th, FLEX_WANT_SHAPES);
            if (hc->buckled) {
                if (st != FLEX_EBUCKLED || !strstr(flex_ws_errmsg(ws), "g=") || flex_nmodes(ws) != 0)
                    fail_msg("%s: status %d (%s), want FLEX_EBUCKLED with the load and no result", hc->what, st,
                             flex_ws_errmsg(ws));
                continue;
            }
            if (st != FLEX_OK) fail_msg("%s: status %d (%s)", hc->what, st, flex_ws_errmsg(ws));
            const double *qs;
            assert_int_equal(flex_static_deflection(ws, &qs), FLEX_OK);
            for (int i = 0; i < flex_arm_ncoords(arm); i++)
                if (!isfinite(qs[i])) fail_msg("%s: static deflection %d not finite", hc->what, i);
            int n = flex_nmodes(ws), zeros = 0, neg = 0;
            for (int m = 0; m < n; m++) {
                double f = mode_freq(ws, m);
                if (!isfinite(f) || !isfinite(flex_eigenvalues(ws)[m]))
                    fail_msg("%s: mode %d frequency %g is not finite", hc->what, m + 1, f);
                if (m > 0 && flex_eigenvalues(ws)[m] < flex_eigenvalues(ws)[m - 1])
                    fail_msg("%s: eigenvalues not ascending at mode %d", hc->what, m + 1);
                zeros += f == 0;
                neg += f < 0;
                const double *phi = mode_shape(ws, m);
                for (int i = 0; i < flex_arm_ncoords(arm); i++)
                    if (!isfinite(phi[i])) fail_msg("%s: mode %d shape entry %d not finite", hc->what, m + 1, i);
            }
            if (hc->nmodes >= 0 && n != hc->nmodes) fail_msg("%s: %d modes, expected %d", hc->what, n, hc->nmodes);
            if (hc->nzero >= 0 && zeros != hc->nzero) fail_msg("%s: %d zero modes, expected %d", hc->what, zeros, hc->nzero);
            if (hc->nneg >= 0 && neg != hc->nneg) fail_msg("%s: %d unstable modes, expected %d", hc->what, neg, hc->nneg);
            if (hc->nneg < 0 && neg == 0 && strstr(hc->what, "unstable"))
                fail_msg("%s: expected an unstable mode", hc->what);
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

/* Near-rigid link 2: the low modes converge as k grows (no roundoff collapse to zero). */
static void test_stiff_limit_converges(void **state)
{
    (void)state;
    double prev[7] = { 0 };
    for (int e = 6; e <= 10; e += 2) {
        flex_arm *arm = flex_arm_new();
        flex_arm_read_reference(arm);
        flex_arm_set(arm, "k", pow(10, e));
        flex_ws *ws = flex_ws_new(arm);
        double th[3] = { 0, 60 * DEG, 60 * DEG };
        assert_int_equal(flex_eval(ws, th, 0), FLEX_OK);
        assert_int_equal(flex_nmodes(ws), 7);
        for (int m = 3; m < 5; m++) {   /* the two lowest flexible modes stay finite and settle */
            double f = mode_freq(ws, m);
            if (!(f > 0.5)) fail_msg("k = 1e%d: mode %d frequency %g", e, m + 1, f);
            if (e > 6 && fabs(f - prev[m]) > 1e-3 * f)
                fail_msg("k = 1e%d: mode %d moved from %.9g to %.9g", e, m + 1, prev[m], f);
            prev[m] = f;
        }
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
}

/* Non-finite angles are refused with a status, not evaluated. */
static void test_nonfinite_angles(void **state)
{
    (void)state;
    flex_arm *arm = flex_arm_new();
    flex_arm_read_reference(arm);
    flex_ws *ws = flex_ws_new(arm);
    double th[3] = { 0, NAN, 0 };
    assert_int_equal(flex_eval(ws, th, 0), FLEX_EVALUE);
    th[1] = INFINITY;
    assert_int_equal(flex_eval(ws, th, 0), FLEX_EVALUE);
    assert_true(strlen(flex_ws_errmsg(ws)) > 0);
    flex_ws_free(ws);
    flex_arm_free(arm);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hostile_cases),
        cmocka_unit_test(test_stiff_limit_converges),
        cmocka_unit_test(test_nonfinite_angles),
    };
    return cmocka_run_group_tests_name("hostile", tests, NULL, NULL);
}
