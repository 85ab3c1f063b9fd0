/* bench_fit.c: a single-start fit of k, kt, m, jtip to the 8-configuration synthetic set
 * (datasets/synthetic.csv): median time in the process (ident_fit_run) and of the whole
 * `flexid fit` process (spawned, start-up and reading included), and the evaluation count. */
#include "fit.h"

#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <time.h>

extern char **environ;

enum { RUNS = 31 };

static double now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e3 + (double)t.tv_nsec / 1e6;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const char *bin = argc > 1 ? argv[1] : "build/flexid", *data = "datasets/synthetic.csv";
    char err[512];
    ident_data *d = ident_data_read(data, 3, 1, err, sizeof err);
    if (!d) { fprintf(stderr, "%s\n", err); return 1; }
    static const char *const names[4] = { "k", "kt", "m", "jtip" };
    double t[RUNS];
    ident_fit_result r = { 0 };
    for (int run = 0; run < RUNS; run++) {
        flex_arm *arm = flex_arm_new();
        if (!arm || flex_arm_read_reference(arm) != FLEX_OK) return 1;
        ident_fit_options o;
        ident_fit_defaults(&o);
        o.nfree = 4;
        for (int j = 0; j < 4; j++) {
            o.param[j] = flex_arm_param_index(arm, names[j]);
            ident_fit_default_bounds(&o, j, flex_arm_param_value(arm, o.param[j]));
        }
        o.upper[3] = 0.1;   /* --bound jtip=0:0.1, as the CLI run below */
        double t0 = now_ms();
        if (ident_fit_run(arm, d, &o, &r, err, sizeof err) != 0) { fprintf(stderr, "%s\n", err); return 1; }
        t[run] = now_ms() - t0;
        flex_arm_free(arm);
    }
    qsort(t, RUNS, sizeof t[0], cmp_double);
    printf("fit, single start, k kt m jtip, 8 configurations (%d peaks): %d model evaluations in %d objective calls\n",
           d->npeaks, r.evaluations, r.objective_calls);
    printf("  in the process (ident_fit_run): median %.2f ms (%.2f us per model evaluation)\n", t[RUNS / 2],
           t[RUNS / 2] * 1e3 / r.evaluations);
    char *args[] = { (char *)bin, "fit", (char *)data, "--bound", "jtip=0:0.1", "--quiet", NULL };
    for (int run = 0; run < RUNS; run++) {
        pid_t pid;
        int status;
        double t0 = now_ms();
        if (posix_spawn(&pid, bin, NULL, NULL, args, environ) != 0 || waitpid(pid, &status, 0) < 0
            || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
            fprintf(stderr, "%s fit failed\n", bin);
            return 1;
        }
        t[run] = now_ms() - t0;
    }
    qsort(t, RUNS, sizeof t[0], cmp_double);
    printf("  whole process (%s fit %s --bound jtip=0:0.1 --quiet): median %.2f ms\n", bin, data, t[RUNS / 2]);
    ident_data_free(d);
    return 0;
}
