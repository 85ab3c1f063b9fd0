/* search.c: the search for the optimum: NLopt local, gradient and global algorithms (one table),
 * positive parameters on a log scale, and a seeded multi-start (the initial point, then a
 * shifted Halton sequence over the bounds) spread over worker threads. Each worker owns an arm
 * and a workspace, each start is independent and the best is chosen by cost, then start
 * number, so the answer depends on the seed alone, not on the threads. */
#include "ident_impl.h"
#include "rng.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct {
    const char *name;
    nlopt_algorithm algo;
    int gradient, global;
    const char *help;
} algo_spec;

static const algo_spec algos[] = {
    { "bobyqa", NLOPT_LN_BOBYQA, 0, 0, "local, derivative-free quadratic models (default)" },
    { "neldermead", NLOPT_LN_NELDERMEAD, 0, 0, "local, derivative-free simplex" },
    { "sbplx", NLOPT_LN_SBPLX, 0, 0, "local, derivative-free subplex" },
    { "cobyla", NLOPT_LN_COBYLA, 0, 0, "local, derivative-free linear approximations" },
    { "lbfgs", NLOPT_LD_LBFGS, 1, 0, "local, gradient (analytic sensitivities), low-storage BFGS" },
    { "mma", NLOPT_LD_MMA, 1, 0, "local, gradient, method of moving asymptotes" },
    { "crs2", NLOPT_GN_CRS2_LM, 0, 1, "global controlled random search, then bobyqa" },
    { "direct", NLOPT_GN_DIRECT_L, 0, 1, "global DIRECT-L, then bobyqa" },
    { "isres", NLOPT_GN_ISRES, 0, 1, "global evolution strategy, then bobyqa" },
};
enum { NALGOS = sizeof algos / sizeof algos[0] };

const char *ident_algorithm(int i, const char **help)
{
    if (i < 0 || i >= NALGOS) return NULL;
    if (help) *help = algos[i].help;
    return algos[i].name;
}

int ident_algorithm_index(const char *name)
{
    for (int i = 0; name && i < NALGOS; i++)
        if (strcmp(algos[i].name, name) == 0) return i;
    return -1;
}

int ident_algorithm_known(const char *name) { return ident_algorithm_index(name) >= 0; }

double ident_to_param(const fit_opts *o, int j, double x) { return o->log_scale[j] ? exp(x) : x; }
double ident_to_search(const fit_opts *o, int j, double p) { return o->log_scale[j] ? log(p) : p; }

/* ---------------------------------------------------------------- one search */

static double objective(unsigned n, const double *x, double *grad, void *data)
{
    evaluator *ev = data;
    const fit_opts *o = ev->o;
    ev->calls++;
    if (o->cancel && o->cancel(o->cancel_ctx)) {
        ev->stop = 1;
        if (ev->opt) nlopt_force_stop(ev->opt);
    }
    double values[IDENT_MAX_FREE], gnat[IDENT_MAX_FREE];
    for (unsigned j = 0; j < n; j++) values[j] = ident_to_param(o, (int)j, x[j]);
    double f = ident_apply_values(ev, values) ? 1e30 : ident_evaluate(ev, grad ? gnat : NULL, NULL, NULL);
    if (f < 0) { ev->failed = 1; f = 1e30; }
    if (grad)
        for (unsigned j = 0; j < n; j++)
            grad[j] = f >= 1e30 ? 0 : gnat[j] * (o->log_scale[j] ? values[j] : 1);
    if (f < ev->best_f) {
        ev->best_f = f;
        memcpy(ev->best_x, x, n * sizeof *x);
    }
    return f;
}

/* One NLopt search from x0 (search scale) with algorithm a; the best point stays in ev. */
static int run_search(evaluator *ev, const algo_spec *a, const double *x0, const double *lb,
                      const double *ub, int maxeval)
{
    unsigned n = (unsigned)ev->o->nfree;
    double x[IDENT_MAX_FREE], f;
    memcpy(x, x0, n * sizeof *x);
    nlopt_opt opt = nlopt_create(a->algo, n);
    if (!opt) return NLOPT_OUT_OF_MEMORY;
    ev->opt = opt;
    nlopt_result set = NLOPT_SUCCESS;   /* the first failing setter, if any */
    nlopt_result r1[6] = {
        nlopt_set_lower_bounds(opt, lb), nlopt_set_upper_bounds(opt, ub),
        nlopt_set_min_objective(opt, objective, ev), nlopt_set_xtol_rel(opt, ev->o->xtol_rel),
        nlopt_set_ftol_rel(opt, ev->o->ftol_rel), nlopt_set_maxeval(opt, maxeval),
    };
    for (int i = 0; i < 6 && set == NLOPT_SUCCESS; i++)
        if (r1[i] < 0) set = r1[i];
    if (set == NLOPT_SUCCESS && a->algo == NLOPT_LD_LBFGS) set = nlopt_set_vector_storage(opt, n);
    if (set < 0) {
        ev->opt = NULL;
        nlopt_destroy(opt);
        return set;
    }
    nlopt_result st = nlopt_optimize(opt, x, &f);
    ev->opt = NULL;
    nlopt_destroy(opt);
    return st;
}

/* ---------------------------------------------------------------- multi-start */

/* Start s: 0 is the initial point, then a Halton sequence over the box with a seeded
 * Cranley-Patterson shift (low discrepancy, reproducible). */
static void start_point(const fit_opts *o, const double *x0, const double *lb, const double *ub, int s, double *x)
{
    static const int primes[IDENT_MAX_FREE] = { 2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53 };
    uint64_t state = (uint64_t)o->seed;
    for (int j = 0; j < o->nfree; j++) {
        double shift = ident_rng_uniform(&state);
        if (s == 0) { x[j] = x0[j]; continue; }
        double h = 0, f = 1;
        for (int i = s; i > 0; i /= primes[j]) {
            f /= primes[j];
            h += f * (i % primes[j]);
        }
        h = fmod(h + shift, 1.0);
        x[j] = lb[j] + h * (ub[j] - lb[j]);
    }
}

typedef struct {
    const ident_data *d;
    const fit_opts *o;
    const flex_arm *arm0;
    const double *x0, *lb, *ub;
    const algo_spec *algo;
    pthread_mutex_t lock;
    int next, done, cancelled;
    double *f, *x;                 /* per start */
    int *status, *evals, *calls, *failed;
    char err[IDENT_ERRLEN];
    double best_so_far;
} multistart;

static void *worker(void *arg)
{
    multistart *ms = arg;
    const fit_opts *o = ms->o;
    evaluator ev;
    flex_arm *arm = flex_arm_copy(ms->arm0);
    int ok = arm && ident_evaluator_init(&ev, ms->d, o, arm) == IDENT_OK;
    for (;;) {
        int stop = o->cancel && o->cancel(o->cancel_ctx);
        pthread_mutex_lock(&ms->lock);
        if (stop) ms->cancelled = 1;
        int s = ms->next < o->starts && !ms->cancelled ? ms->next++ : -1;
        pthread_mutex_unlock(&ms->lock);
        if (s < 0) break;
        int nf = o->nfree, st;
        double x[IDENT_MAX_FREE];
        start_point(o, ms->x0, ms->lb, ms->ub, s, x);
        if (ok) {
            ev.best_f = INFINITY;
            ev.evals = ev.calls = ev.failed = ev.stop = 0;
            memcpy(ev.best_x, x, (size_t)nf * sizeof *x);
        }
        if (!ok) st = NLOPT_OUT_OF_MEMORY;
        else if (ms->algo->global) {
            nlopt_srand(o->seed * 1000003UL + (unsigned long)s);   /* NLopt's own random numbers */
            st = run_search(&ev, ms->algo, x, ms->lb, ms->ub, o->maxeval * 5);
            double xg[IDENT_MAX_FREE];
            memcpy(xg, ev.best_x, (size_t)nf * sizeof *xg);
            if (!ev.stop) st = run_search(&ev, &algos[0], xg, ms->lb, ms->ub, o->maxeval);
        } else {
            st = run_search(&ev, ms->algo, x, ms->lb, ms->ub, o->maxeval);
        }
        pthread_mutex_lock(&ms->lock);
        ms->f[s] = ok ? ev.best_f : INFINITY;
        if (ok) memcpy(&ms->x[IDENT_MAX_FREE * s], ev.best_x, (size_t)nf * sizeof *x);
        ms->status[s] = st;
        ms->evals[s] = ok ? ev.evals : 0;
        ms->calls[s] = ok ? ev.calls : 0;
        ms->failed[s] = ok ? ev.failed : 1;
        if (ok && ev.stop) ms->cancelled = 1;
        if (ok && ev.failed && !ms->err[0]) snprintf(ms->err, sizeof ms->err, "%s", ev.err);
        if (!ok && !ms->err[0]) snprintf(ms->err, sizeof ms->err, "out of memory");
        ms->done++;
        if (ms->f[s] < ms->best_so_far) ms->best_so_far = ms->f[s];
        if (o->progress) o->progress(o->progress_ctx, ms->done, o->starts, ms->best_so_far);
        pthread_mutex_unlock(&ms->lock);
    }
    if (ok) ident_evaluator_free(&ev);
    flex_arm_free(arm);
    return NULL;
}

ident_status ident_search(const flex_arm *arm, const ident_data *d, const fit_opts *o, search_result *r, char *msg)
{
    const algo_spec *a = &algos[o->algo];
    int nf = o->nfree, ns = o->starts;
    memset(r, 0, sizeof *r);
    double x0[IDENT_MAX_FREE], lb[IDENT_MAX_FREE], ub[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        double p;
        flex_arm_param_value(arm, o->param[j], &p);
        p = fmin(fmax(p, o->lower[j]), o->upper[j]);
        x0[j] = ident_to_search(o, j, p);
        lb[j] = ident_to_search(o, j, o->lower[j]);
        ub[j] = ident_to_search(o, j, o->upper[j]);
    }
    multistart ms = { .d = d, .o = o, .arm0 = arm, .x0 = x0, .lb = lb, .ub = ub, .algo = a, .best_so_far = INFINITY };
    ms.f = malloc((size_t)ns * sizeof *ms.f);
    ms.x = malloc((size_t)ns * IDENT_MAX_FREE * sizeof *ms.x);
    int *ints = calloc(4 * (size_t)ns, sizeof *ints);
    ident_status st = IDENT_OK;
    if (!ms.f || !ms.x || !ints) { st = ident_fail(msg, IDENT_ENOMEM, "out of memory"); goto done; }
    ms.status = ints; ms.evals = ints + ns; ms.calls = ints + 2 * ns; ms.failed = ints + 3 * ns;
    for (int s = 0; s < ns; s++) ms.f[s] = INFINITY;
    pthread_mutex_init(&ms.lock, NULL);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int nt = o->threads > 0 ? o->threads : (int)(cores > 0 ? cores : 1);
    if (nt > ns) nt = ns;
    if (a->global) nt = 1;   /* NLopt's random state may be shared between threads: keep it ours */
    if (nt > 64) nt = 64;
    pthread_t tid[64];
    int started = 0;
    for (int t = 1; t < nt; t++)
        if (pthread_create(&tid[t], NULL, worker, &ms) == 0) started = t;
        else break;
    worker(&ms);   /* this thread works too */
    for (int t = 1; t <= started; t++) pthread_join(tid[t], NULL);
    pthread_mutex_destroy(&ms.lock);

    int best = -1;
    for (int s = 0; s < ns; s++) {
        r->evaluations += ms.evals[s];
        r->objective_calls += ms.calls[s];
        if (ms.f[s] < 1e30 && (best < 0 || ms.f[s] < ms.f[best])) best = s;
    }
    r->stopped = ms.cancelled;
    if (best < 0) {   /* say why: the model failed everywhere, or NLopt itself did */
        if (ms.err[0]) st = ident_fail(msg, IDENT_ENOPOINT, "no finite point found: %s", ms.err);
        else st = ident_fail(msg, IDENT_ENOPOINT, "no finite point found (NLopt: %s)",
                             nlopt_result_to_string((nlopt_result)ms.status[0]));
        goto done;
    }
    r->nlopt_status = ms.status[best];
    r->best_start = best;
    r->best_f = ms.f[best];
    memcpy(r->best_x, &ms.x[IDENT_MAX_FREE * best], (size_t)nf * sizeof *r->best_x);
done:
    free(ms.f);
    free(ms.x);
    free(ints);
    return st;
}
