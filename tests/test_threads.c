/* test_threads.c: the thread-safety that flex.h states: one arm shared by workspaces in four
 * threads, each evaluating (with shapes and sensitivities) configurations of its own, gives the
 * same bits as one thread doing all of them, and the arm is left exactly as it was; arms read
 * in several threads at once read the same. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "flex.h"

#include <math.h>
#include <pthread.h>
#include <string.h>

enum { NTHREADS = 4, NCONF = 400, NOUT = 2 * FLEX_MAX_COORDS };

typedef struct {
    const flex_arm *arm;
    int first, step;
    double out[NCONF][NOUT];   /* frequencies, then d lambda / d k */
    int failed;
} job;

static void *run(void *arg)
{
    job *j = arg;
    flex_ws *ws = flex_ws_new(j->arm);
    int k = flex_arm_param_index(j->arm, "k");
    if (!ws || k < 0) { j->failed = 1; flex_ws_free(ws); return NULL; }
    for (int c = j->first; c < NCONF; c += j->step) {
        double th[3] = { 0.01 * c, 0.3 + 0.007 * c, -1 + 0.013 * c };
        if (flex_ws_set_locks(ws, c % 3 == 0 ? 6u : 0u) || flex_eval(ws, th, FLEX_WANT_SHAPES)
            || flex_eigen_sensitivity(ws, k, &j->out[c][FLEX_MAX_COORDS])) {
            j->failed = 1;
            break;
        }
        memcpy(j->out[c], flex_freqs(ws), (size_t)flex_nmodes(ws) * sizeof(double));
    }
    flex_ws_free(ws);
    return NULL;
}

static void test_shared_arm(void **state)
{
    (void)state;
    flex_arm *arm = flex_arm_new();
    assert_int_equal(flex_arm_read_reference(arm), FLEX_OK);
    assert_int_equal(flex_arm_set(arm, "jtip", 0.02), FLEX_OK);
    flex_arm *before = flex_arm_copy(arm);
    static job serial, parallel[NTHREADS];
    memset(&serial, 0, sizeof serial);
    serial = (job){ .arm = arm, .first = 0, .step = 1 };
    run(&serial);
    pthread_t tid[NTHREADS];
    for (int t = 0; t < NTHREADS; t++) {
        memset(&parallel[t], 0, sizeof parallel[t]);
        parallel[t] = (job){ .arm = arm, .first = t, .step = NTHREADS };
        assert_int_equal(pthread_create(&tid[t], NULL, run, &parallel[t]), 0);
    }
    for (int t = 0; t < NTHREADS; t++) pthread_join(tid[t], NULL);
    set_ctx("four threads on one arm");
    EXPECT(!serial.failed, "serial evaluation failed");
    for (int c = 0; c < NCONF; c++) {
        const job *p = &parallel[c % NTHREADS];
        EXPECT(!p->failed, "thread %d failed", c % NTHREADS);
        EXPECT(memcmp(serial.out[c], p->out[c], sizeof serial.out[c]) == 0, "configuration %d differs from one thread", c);
    }
    for (int i = 0; i < flex_arm_nparams(arm); i++) {
        double a, b;
        flex_arm_param_value(arm, i, &a);
        flex_arm_param_value(before, i, &b);
        EXPECT(a == b, "parameter %s changed: %.17g, was %.17g", flex_arm_param_name(arm, i), a, b);
    }
    flex_arm_free(before);
    flex_arm_free(arm);
    end_test();
}

static void *read_arm(void *arg)
{
    double *f = arg;
    for (int rep = 0; rep < 50; rep++) {
        flex_arm *arm = flex_arm_new();
        flex_ws *ws = NULL;
        double th[3] = { 0, FLEX_PI / 3, FLEX_PI / 3 };
        if (!arm || flex_arm_read(arm, flex_reference_text(), strlen(flex_reference_text()), "reference.arm")
            || !(ws = flex_ws_new(arm)) || flex_eval(ws, th, 0) || flex_mode_freq(ws, 3, &f[rep])) f[rep] = NAN;
        flex_ws_free(ws);
        flex_arm_free(arm);
    }
    return NULL;
}

static void test_parallel_reading(void **state)
{
    (void)state;
    static double f[NTHREADS][50];
    pthread_t tid[NTHREADS];
    for (int t = 0; t < NTHREADS; t++) assert_int_equal(pthread_create(&tid[t], NULL, read_arm, f[t]), 0);
    for (int t = 0; t < NTHREADS; t++) pthread_join(tid[t], NULL);
    set_ctx("arms read in four threads");
    for (int t = 0; t < NTHREADS; t++)
        for (int r = 0; r < 50; r++)   /* model notes: 2.7903 at th2 = th3 = 60 deg */
            EXPECT(fabs(f[t][r] - 2.7903) < 5e-5, "thread %d read %d: %.6f", t, r, f[t][r]);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shared_arm),
        cmocka_unit_test(test_parallel_reading),
    };
    return cmocka_run_group_tests_name("threads", tests, NULL, NULL);
}
