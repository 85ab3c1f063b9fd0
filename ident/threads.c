/* threads.c: worker threads shared by the library's threaded steps and the commands (ident.h,
 * "Threads"). POSIX threads taking blocks of work from a queue: each block's results go to
 * its own slots, so which thread ran it does not matter, and a thread that the machine's other
 * work slows down simply takes fewer blocks. */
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
    void (*job)(void *ctx, int block, int worker);
    void *ctx;
    int nblocks, next;
    pthread_mutex_t lock;
} block_queue;

typedef struct {
    block_queue *q;
    int worker;
} start_arg;

/* Take blocks until none is left: a worker slowed down by other work on the machine takes fewer. */
static void *work(void *p)
{
    start_arg *a = p;
    block_queue *q = a->q;
    for (;;) {
        pthread_mutex_lock(&q->lock);
        int b = q->next < q->nblocks ? q->next++ : -1;
        pthread_mutex_unlock(&q->lock);
        if (b < 0) break;
        q->job(q->ctx, b, a->worker);
    }
    return NULL;
}

void ident_run_blocks(int threads, int nblocks, void (*job)(void *ctx, int block, int worker), void *ctx)
{
    if (threads < 1) threads = 1;
    if (threads > IDENT_MAX_THREADS) threads = IDENT_MAX_THREADS;
    if (threads > nblocks) threads = nblocks > 0 ? nblocks : 1;
    block_queue q = { job, ctx, nblocks, 0, PTHREAD_MUTEX_INITIALIZER };
    pthread_t tid[IDENT_MAX_THREADS];
    start_arg arg[IDENT_MAX_THREADS];
    int started[IDENT_MAX_THREADS] = { 0 };
    for (int t = 0; t < threads; t++) arg[t] = (start_arg){ &q, t };
    for (int t = 1; t < threads; t++) started[t] = pthread_create(&tid[t], NULL, work, &arg[t]) == 0;
    work(&arg[0]);   /* a worker that could not start leaves its blocks to the others */
    for (int t = 1; t < threads; t++)
        if (started[t]) pthread_join(tid[t], NULL);
    pthread_mutex_destroy(&q.lock);
}
