/* parallel.h: the commands' worker threads (--threads): one call runs a job on N threads and
 * waits, each thread taking its own contiguous share of the items, so every item's result lands
 * in its own slot and the output, assembled in item order afterwards, does not depend on N. */
#ifndef CLI_PARALLEL_H
#define CLI_PARALLEL_H

enum { CLI_MAX_THREADS = 64 };

/* The default thread count: the processors this process may run on (at least 1, at most
 * CLI_MAX_THREADS). */
int cli_default_threads(void);

/* Items [0, n) shared by `threads` workers: worker t of them gets [*lo, *hi). */
void cli_share(int n, int threads, int t, int *lo, int *hi);

/* job(ctx, t) for t = 0 .. threads-1, on this thread and threads-1 others, and wait for all.
 * A thread that cannot be started leaves its share to this thread (same result, later). */
void cli_run_parallel(int threads, void (*job)(void *ctx, int t), void *ctx);

#endif
