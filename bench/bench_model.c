/* bench_model.c: median time of one full model evaluation (kinematics, M and K, condensation,
 * eigenproblem) of the reference arm over 20,000 pseudo-random configurations; a 1000-point
 * Bode curve; a 100 x 100 workspace map. */
#include "flex.h"
#include "model_helpers.h"

#include <math.h>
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
    /* a 1000-point receptance th1/tau1 (evaluation with shapes, then the modal sum) */
    flex_arm_set(arm, "jtip", 0);
    static double w[1000], re[1000], im[1000], t[NCONF];
    double c[FLEX_MAX_COORDS] = { 0 }, b[FLEX_MAX_COORDS] = { 0 }, th0[3] = { 0, 1.0471975511965976, 1.0471975511965976 };
    c[flex_arm_coord_index(arm, "th1")] = 1;
    b[flex_arm_joint_input(arm, 1)] = 1;
    for (int k = 0; k < 1000; k++) w[k] = 0.1 * pow(1000, k / 999.0);
    for (int rep = 0; rep < 201; rep++) {
        double t0 = now_ns();
        if (flex_eval(ws, th0, FLEX_WANT_SHAPES) || flex_frf(ws, c, b, 0.01, 1000, w, re, im)) return 1;
        t[rep] = now_ns() - t0;
    }
    qsort(t, 201, sizeof t[0], cmp_double);
    printf("1000-point Bode curve (evaluation + modal sum): median %.1f us\n", t[100] / 1e3);
    /* a 100 x 100 workspace map of the lowest flexible frequency */
    for (int rep = 0; rep < 5; rep++) {
        double t0 = now_ns(), sink = 0;
        for (int i = 0; i < 100; i++)
            for (int j = 0; j < 100; j++) {
                double cell[3] = { 0, 3.141592653589793 * i / 99, -3.141592653589793 + 6.283185307179586 * j / 99 };
                if (flex_eval(ws, cell, 0)) return 1;
                for (int m = 0; m < flex_nmodes(ws); m++)
                    if (mode_freq(ws, m) > 0) { sink += mode_freq(ws, m); break; }
            }
        t[rep] = now_ns() - t0 + 0 * sink;
    }
    qsort(t, 5, sizeof t[0], cmp_double);
    printf("100 x 100 workspace map (lowest flexible frequency): median %.2f ms\n", t[2] / 1e6);
    flex_ws_free(ws);
    flex_arm_free(arm);
    return 0;
}
