/* bench_model.c: median time of one full model evaluation (kinematics, M and K, condensation,
 * eigenproblem) of the reference arm over 20,000 pseudo-random configurations. */
#include "flex.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

enum { NCONF = 20000 };

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median and 90th percentile (ns) of evaluating every configuration with `want`. */
static int time_evals(flex_ws *ws, const double *th, unsigned want, double *med, double *p90)
{
    static double t[NCONF];
    for (int rep = 0; rep < 2; rep++)   /* first pass warms caches */
        for (int i = 0; i < NCONF; i++) {
            double t0 = now_ns();
            if (flex_eval(ws, &th[3 * i], want) != FLEX_OK) return -1;
            t[i] = now_ns() - t0;
        }
    qsort(t, NCONF, sizeof t[0], cmp_double);
    *med = t[NCONF / 2];
    *p90 = t[NCONF * 9 / 10];
    return 0;
}

int main(void)
{
    flex_arm *arm = flex_arm_new();
    if (!arm || flex_arm_read_reference(arm) != FLEX_OK) return 1;
    flex_ws *ws = flex_ws_new(arm);
    static double th[3 * NCONF];
    unsigned long long s = 12345;
    for (int i = 0; i < 3 * NCONF; i++) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        th[i] = ((double)(s >> 11) / 9007199254740992.0) * 6.283185307179586 - 3.141592653589793;
    }
    double med, p90;
    struct { const char *what; unsigned want; double jtip; } cases[] = {
        { "frequencies and families, jtip = 0   ", 0, 0 },
        { "with mode shapes and reduced model   ", FLEX_WANT_SHAPES, 0 },
        { "frequencies, jtip = 0.02 (9 modes)   ", 0, 0.02 },
    };
    printf("model evaluation, reference arm, %d random configurations:\n", NCONF);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        flex_arm_set(arm, "jtip", cases[c].jtip);
        if (time_evals(ws, th, cases[c].want, &med, &p90)) { fprintf(stderr, "eval failed: %s\n", flex_ws_errmsg(ws)); return 1; }
        printf("  %s median %6.2f us   p90 %6.2f us\n", cases[c].what, med / 1e3, p90 / 1e3);
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
    return 0;
}
