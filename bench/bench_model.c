/* bench_model.c: the model in the process, against the goals of README "Performance": median time
 * of one full evaluation (kinematics, M and K, condensation, eigenproblem) of the reference arm
 * over 20,000 pseudo-random configurations, with and without shapes, with a tip inertia, and of
 * the sixteen-joint arm (arms/sixteen_joint.arm); the reduction of one block on the small-block
 * kernels and on LAPACK by block size (where FLEX_SMALL_BLOCK comes from); a 1000-point Bode
 * curve; a 100 x 100 workspace map. Medians of single calls timed one by one, so a busy
 * machine shows in the 90th percentile more than in the median. The process stays on the CPU
 * it starts on, so that a migration does not show in the figures; on the 2-core virtual machine
 * of the README whole runs still measure either about 2.0 or about 2.8 us, pinned or not (the
 * host's share, not the loop's): run it a few times. */
#define _GNU_SOURCE
#include "flex.h"
#include "model_helpers.h"
#include "model_impl.h"

#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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

static unsigned long long rng = 12345;
static double uniform(void)
{
    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng >> 11) / 9007199254740992.0;
}

/* Median and 90th percentile (ns) of evaluating n configurations th[n * nj] with `want`. */
static int time_evals(flex_ws *ws, int n, int nj, const double *th, unsigned want, double *med, double *p90)
{
    static double t[NCONF];
    for (int rep = 0; rep < 2; rep++)   /* first pass warms caches */
        for (int i = 0; i < n; i++) {
            double t0 = now_ns();
            if (flex_eval(ws, &th[(size_t)nj * (size_t)i], want) != FLEX_OK) return -1;
            t[i] = now_ns() - t0;
        }
    qsort(t, (size_t)n, sizeof t[0], cmp_double);
    *med = t[n / 2];
    *p90 = t[n * 9 / 10];
    return 0;
}

/* One block's reduction on both kernel tables, nb x nb random definite M and K: medians (ns). */
static void time_reduce(int nb, int vectors, double *small, double *lapack)
{
    size_t nn = (size_t)nb * (size_t)nb;
    double *b = malloc(nn * sizeof *b), *m = malloc(nn * sizeof *m), *k = malloc(nn * sizeof *k);
    double *scratch = malloc(flex_reduce_doubles(nb) * sizeof *scratch), *out = malloc(4 * nn * sizeof *out);
    double *lambda = malloc((size_t)nb * sizeof *lambda);
    int *iscratch = malloc(flex_reduce_ints(nb) * sizeof *iscratch), *cls = malloc((size_t)nb * sizeof *cls);
    char msg[FLEX_ERRLEN];
    for (int i = 0; i < nb; i++) cls[i] = CLASS_T;
    for (int pass = 0; pass < 2; pass++) {
        double *a = pass ? k : m;
        for (size_t i = 0; i < nn; i++) b[i] = 2 * uniform() - 1;
        for (int i = 0; i < nb; i++)
            for (int j = 0; j < nb; j++) {
                double s = i == j ? 0.1 : 0;
                for (int l = 0; l < nb; l++) s += b[i + nb * l] * b[j + nb * l];
                a[i + nb * j] = s;
            }
    }
    double t[2][201];
    for (int rep = 0; rep < 201; rep++)
        for (int which = 0; which < 2; which++) {
            const flex_linalg *la = which ? &flex_linalg_lapack : &flex_linalg_small;
            int r, kc;
            double t0 = now_ns();
            flex_reduce_with(la, nb, m, k, cls, 1e-10, vectors, vectors, &r, lambda, &kc, out, out + nn, out + 2 * nn,
                             out + 3 * nn, scratch, iscratch, msg);
            t[which][rep] = now_ns() - t0;
        }
    qsort(t[0], 201, sizeof t[0][0], cmp_double);
    qsort(t[1], 201, sizeof t[1][0], cmp_double);
    *small = t[0][100];
    *lapack = t[1][100];
    free(b); free(m); free(k); free(scratch); free(out); free(lambda); free(iscratch); free(cls);
}

static flex_arm *load_arm(const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (!fp) return NULL;
    static char text[1 << 16];
    size_t n = fread(text, 1, sizeof text, fp);
    fclose(fp);
    flex_arm *arm = flex_arm_new();
    if (arm && flex_arm_read(arm, text, n, path) != FLEX_OK) {
        fprintf(stderr, "%s\n", flex_arm_errmsg(arm));
        flex_arm_free(arm);
        return NULL;
    }
    return arm;
}

int main(void)
{
    int cpu = sched_getcpu();
    if (cpu >= 0) {
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET((size_t)cpu, &one);
        if (sched_setaffinity(0, sizeof one, &one) != 0) fprintf(stderr, "bench_model: not pinned to CPU %d\n", cpu);
    }
    flex_arm *arm = flex_arm_new();
    if (!arm || flex_arm_read_reference(arm) != FLEX_OK) return 1;
    flex_ws *ws = flex_ws_new(arm);
    static double th[16 * NCONF];
    for (int i = 0; i < 16 * NCONF; i++) th[i] = uniform() * 6.283185307179586 - 3.141592653589793;
    double med, p90;
    struct { const char *what; unsigned want; double jtip; const char *goal; } cases[] = {
        { "frequencies and families        ", 0, 0, "goal <= 1.5 us" },
        { "with mode shapes, reduced model ", FLEX_WANT_SHAPES, 0, "goal <= 2 us" },
        { "frequencies, jtip 0.02 (9 modes)", 0, 0.02, "" },
    };
    printf("model evaluation, reference arm, %d random configurations:\n", NCONF);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        flex_arm_set(arm, "jtip", cases[c].jtip);
        if (time_evals(ws, NCONF, 3, th, cases[c].want, &med, &p90)) { fprintf(stderr, "eval failed: %s\n", flex_ws_errmsg(ws)); return 1; }
        printf("  %s median %6.2f us   p90 %6.2f us   %s\n", cases[c].what, med / 1e3, p90 / 1e3, cases[c].goal);
    }
    flex_arm_set(arm, "jtip", 0);

    flex_arm *big = load_arm("arms/sixteen_joint.arm");
    flex_ws *bws = big ? flex_ws_new(big) : NULL;
    if (!bws) { fprintf(stderr, "arms/sixteen_joint.arm: cannot load\n"); return 1; }
    if (time_evals(bws, NCONF / 10, 16, th, 0, &med, &p90)) { fprintf(stderr, "eval failed: %s\n", flex_ws_errmsg(bws)); return 1; }
    printf("model evaluation, sixteen-joint arm (%d coordinates, %d modes), frequencies: median %.1f us   p90 %.1f us   goal <= 30 us\n",
           flex_arm_ncoords(big), flex_nmodes(bws), med / 1e3, p90 / 1e3);
    flex_ws_free(bws);
    flex_arm_free(big);

    printf("one block's reduction, small-block kernels / LAPACK, median ns (definite M; with vectors):\n ");
    for (int nb = 2; nb <= 32; nb += nb < 8 ? 1 : nb < 16 ? 2 : 4) {
        double s0, l0, s1, l1;
        time_reduce(nb, 0, &s0, &l0);
        time_reduce(nb, 1, &s1, &l1);
        printf(" %d: %.0f/%.0f; %.0f/%.0f%s", nb, s0, l0, s1, l1, nb % 5 == 0 ? "\n " : "");
    }
    printf("\n  (FLEX_SMALL_BLOCK = %d: blocks up to that size take the kernels)\n", FLEX_SMALL_BLOCK);

    /* a 1000-point receptance th1/tau1 (evaluation with shapes, then the modal sum) */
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
    /* a 100 x 100 workspace map of the lowest flexible frequency, one thread */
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
    printf("100 x 100 workspace map in the library, one thread: median %.2f ms\n", t[2] / 1e6);
    flex_ws_free(ws);
    flex_arm_free(arm);
    return 0;
}
