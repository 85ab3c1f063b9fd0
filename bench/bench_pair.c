/* bench_pair.c: whole-process timing of two commands in alternation (A B A B ...), so that a
 * machine whose speed drifts (other work on it) slows both alike: the median wall and CPU times
 * of each, and the median of the pairwise ratios A/B. Output goes to /dev/null, input from
 * /dev/null. Used by bench/bench_cli.sh.
 *
 *     bench_pair RUNS -- COMMAND_A [ARGS] -- COMMAND_B [ARGS]
 *
 * prints one line: "a_wall a_cpu b_wall b_cpu ratio_wall ratio_cpu" (seconds, then ratios). */
#define _GNU_SOURCE   /* wait4: the child's own CPU time */
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

enum { MAX_RUNS = 101 };

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* One run of argv: wall and CPU seconds; -1 if it could not run or failed. */
static int run(char **argv, double *wall, double *cpu)
{
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    pid_t pid;
    double t0 = now();
    int rc = posix_spawnp(&pid, argv[0], &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) return -1;
    int status;
    struct rusage ru;
    if (wait4(pid, &status, 0, &ru) < 0) return -1;
    *wall = now() - t0;
    *cpu = (double)ru.ru_utime.tv_sec + (double)ru.ru_stime.tv_sec + 1e-6 * (double)(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : -1;
}

int main(int argc, char **argv)
{
    int runs = argc > 1 ? atoi(argv[1]) : 0, sep[2], ns = 0;
    for (int i = 2; i < argc && ns < 2; i++)
        if (strcmp(argv[i], "--") == 0) sep[ns++] = i;
    if (runs < 1 || runs > MAX_RUNS || ns < 2 || sep[0] != 2 || sep[1] == sep[0] + 1 || sep[1] == argc - 1) {
        fprintf(stderr, "usage: bench_pair RUNS -- COMMAND_A [ARGS] -- COMMAND_B [ARGS]  (RUNS 1..%d)\n", MAX_RUNS);
        return 2;
    }
    argv[sep[1]] = NULL;
    char **a = &argv[sep[0] + 1], **b = &argv[sep[1] + 1];
    static double aw[MAX_RUNS], ac[MAX_RUNS], bw[MAX_RUNS], bc[MAX_RUNS], rw[MAX_RUNS], rc[MAX_RUNS];
    double w, c;
    if (run(a, &w, &c) || run(b, &w, &c)) {   /* warm-up: caches, and a check that both run */
        fprintf(stderr, "bench_pair: %s or %s failed\n", a[0], b[0]);
        return 1;
    }
    for (int i = 0; i < runs; i++) {
        if (run(a, &aw[i], &ac[i]) || run(b, &bw[i], &bc[i])) {
            fprintf(stderr, "bench_pair: a run failed\n");
            return 1;
        }
        rw[i] = aw[i] / bw[i];
        rc[i] = bc[i] > 0 ? ac[i] / bc[i] : 0;
    }
    printf("%.6f %.6f %.6f %.6f %.4f %.4f\n", median(aw, runs), median(ac, runs), median(bw, runs), median(bc, runs),
           median(rw, runs), median(rc, runs));
    return 0;
}
