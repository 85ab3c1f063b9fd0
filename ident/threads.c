/* threads.c: worker threads shared by the library's threaded steps and the commands (ident.h,
 * "Threads"). POSIX threads; the work is split statically into contiguous shares, which keeps
 * results in their own slots and output order trivial, and suits items of similar cost (model
 * evaluations). */
#define _GNU_SOURCE   /* sched_getaffinity: the processors this process may use, not all online */
#include "ident_impl.h"

#include <pthread.h>
#include <sched.h>
#include <unistd.h>

int ident_default_threads(void)
{
    int n = 0;
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0) n = CPU_COUNT(&set);
    if (n < 1) {
        long c = sysconf(_SC_NPROCESSORS_ONLN);
        n = c > 0 ? (int)c : 1;
    }
    return n > IDENT_MAX_THREADS ? IDENT_MAX_THREADS : n;
}

void ident_share(int n, int threads, int t, int *lo, int *hi)
{
    *lo = (int)((long long)n * t / threads);
    *hi = (int)((long long)n * (t + 1) / threads);
}

typedef struct {
    void (*job)(void *ctx, int t);
    void *ctx;
    int t;
} start_arg;

static void *start(void *p)
{
    start_arg *a = p;
    a->job(a->ctx, a->t);
    return NULL;
}

void ident_run_parallel(int threads, void (*job)(void *ctx, int t), void *ctx)
{
    if (threads < 1) threads = 1;
    if (threads > IDENT_MAX_THREADS) threads = IDENT_MAX_THREADS;
    pthread_t tid[IDENT_MAX_THREADS];
    start_arg arg[IDENT_MAX_THREADS];
    int started[IDENT_MAX_THREADS] = { 0 };
    for (int t = 1; t < threads; t++) {
        arg[t] = (start_arg){ job, ctx, t };
        started[t] = pthread_create(&tid[t], NULL, start, &arg[t]) == 0;
    }
    job(ctx, 0);
    for (int t = 1; t < threads; t++) {
        if (started[t]) pthread_join(tid[t], NULL);
        else job(ctx, t);
    }
}
