/* bench_fit.c: a single-start fit of k, kt, m, jtip to the 8-configuration synthetic set
 * (datasets/synthetic.csv): median time in the process (ident_fit_run) and of the whole
 * `flexid fit` process (spawned, start-up and reading included), and the evaluation count; the
 * default multi-start fit of fits/table3.fit as a whole process. Each against its goal. */
#include "fio.h"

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
    char err[FIO_ERRLEN];
    ident_data *d;
    if (fio_read_peaks(data, 3, IDENT_UNIT_NORM, &d, err)) { fprintf(stderr, "%s\n", err); return 1; }
    static const char *const names[4] = { "k", "kt", "m", "jtip" };
    double t[RUNS];
    ident_fit_summary s = { 0 };
    flex_arm *arm = flex_arm_new();
    if (!arm || flex_arm_read_reference(arm) != FLEX_OK) return 1;
    for (int run = 0; run < RUNS; run++) {
        ident_fit *f = ident_fit_new(arm, d);
        for (int j = 0; f && j < 4; j++) ident_fit_add_free(f, names[j]);
        ident_fit_set_bounds(f, "jtip", 0, 0.1);   /* --bound jtip=0:0.1, as the CLI run below */
        ident_fit_set_starts(f, 1);
        double t0 = now_ms();
        if (!f || ident_fit_run(f) != IDENT_OK) { fprintf(stderr, "%s\n", ident_fit_errmsg(f)); return 1; }
        t[run] = now_ms() - t0;
        ident_fit_get_summary(f, &s);
        ident_fit_free(f);
    }
    flex_arm_free(arm);
    qsort(t, RUNS, sizeof t[0], cmp_double);
    printf("fit, single start, k kt m jtip, 8 configurations (%d peaks): %d model evaluations in %d objective calls\n",
           ident_data_npeaks(d), s.evaluations, s.objective_calls);
    printf("  in the process (ident_fit_run): median %.2f ms (%.2f us per model evaluation)\n", t[RUNS / 2],
           t[RUNS / 2] * 1e3 / s.evaluations);
    char *single[] = { (char *)bin, "fit", (char *)data, "--bound", "jtip=0:0.1", "--starts", "1", "--quiet", NULL };
    char *multi[] = { (char *)bin, "fit", "fits/table3.fit", "--quiet", NULL };
    struct { char **args; const char *what, *goal; } cases[] = {
        { single, "  whole process (flexid fit datasets/synthetic.csv --bound jtip=0:0.1 --starts 1)", "goal <= 3 ms" },
        { multi, "default multi-start fit of fits/table3.fit, whole process", "goal <= 60 ms (issue 10), <= 150 ms (issue 8)" },
    };
    for (int k = 0; k < 2; k++) {
        for (int run = 0; run < RUNS; run++) {
            pid_t pid;
            int status;
            double t0 = now_ms();
            if (posix_spawn(&pid, bin, NULL, NULL, cases[k].args, environ) != 0 || waitpid(pid, &status, 0) < 0
                || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
                fprintf(stderr, "%s fit failed\n", bin);
                return 1;
            }
            t[run] = now_ms() - t0;
        }
        qsort(t, RUNS, sizeof t[0], cmp_double);
        printf("%s: median %.2f ms   %s\n", cases[k].what, t[RUNS / 2], cases[k].goal);
    }
    ident_data_free(d);
    return 0;
}
