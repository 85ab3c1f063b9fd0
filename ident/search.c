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
int ident_algorithm_global(int i) { return i >= 0 && i < NALGOS && algos[i].global; }

int ident_starts_of(const fit_opts *o)
{
    if (o->starts != IDENT_STARTS_AUTO) return o->starts;
    /* measured on the committed fits and on synthetic sets like them: the global basin draws
     * 40-60% of the starts, a few draw under 10%; 8 per parameter leaves a miss at ~1e-6 */
    int n = 8 * o->nfree;
    return n < 32 ? 32 : n > 256 ? 256 : n;
}

int ident_converged(int nlopt_status)
{
    return (nlopt_status > 0 && nlopt_status != NLOPT_MAXEVAL_REACHED && nlopt_status != NLOPT_MAXTIME_REACHED)
           || nlopt_status == NLOPT_ROUNDOFF_LIMITED;
}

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

/* One NLopt search from x0 (search scale) with algorithm a to the relative tolerance xtol in
 * the parameters, first steps dx (NULL: NLopt's, from the bounds); the best point stays in ev. */
static int run_search(evaluator *ev, const algo_spec *a, const double *x0, const double *lb,
                      const double *ub, int maxeval, double xtol, const double *dx)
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
        nlopt_set_min_objective(opt, objective, ev), nlopt_set_xtol_rel(opt, xtol),
        nlopt_set_ftol_rel(opt, xtol < ev->o->xtol_rel ? 1e-15 : ev->o->ftol_rel), nlopt_set_maxeval(opt, maxeval),
    };
    for (int i = 0; i < 6 && set == NLOPT_SUCCESS; i++)
        if (r1[i] < 0) set = r1[i];
    if (set == NLOPT_SUCCESS && a->algo == NLOPT_LD_LBFGS) set = nlopt_set_vector_storage(opt, n);
    if (set == NLOPT_SUCCESS && dx) set = nlopt_set_initial_step(opt, dx);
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
    double xtol;
    pthread_mutex_t lock;
    int starts, next, done, cancelled;
    double *f, *x;                 /* per start */
    int *status, *evals, *calls, *failed;
    char err[IDENT_ERRLEN];
    double best_so_far;
} multistart;

static void *worker(void *arg)
{
    multistart *ms = arg;
    const fit_opts *o = ms->o;
    evaluator ev, eu;
    flex_arm *arm = flex_arm_copy(ms->arm0), *arm_u = flex_arm_copy(ms->arm0);
    int ok = arm && ident_evaluator_init(&ev, ms->d, o, arm) == IDENT_OK;
    /* with sigma, a start explores with equal weights, then refines with the data's own: the
     * weighted minima are needles that few starts would find, the unweighted ones as wide as
     * the data allow, and the two lie close together */
    int two = ok && ms->starts > 1 && arm_u && ident_evaluator_init(&eu, ms->d, o, arm_u) == IDENT_OK;
    if (two && !ident_evaluator_unit_weights(&eu)) {
        ident_evaluator_free(&eu);
        two = 0;
    }
    for (;;) {
        int stop = o->cancel && o->cancel(o->cancel_ctx);
        pthread_mutex_lock(&ms->lock);
        if (stop) ms->cancelled = 1;
        int s = ms->next < ms->starts && !ms->cancelled ? ms->next++ : -1;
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
            st = run_search(&ev, ms->algo, x, ms->lb, ms->ub, o->maxeval * 5, ms->xtol, NULL);
            double xg[IDENT_MAX_FREE];
            memcpy(xg, ev.best_x, (size_t)nf * sizeof *xg);
            if (!ev.stop) st = run_search(&ev, &algos[0], xg, ms->lb, ms->ub, o->maxeval, ms->xtol, NULL);
        } else if (two) {
            eu.best_f = INFINITY;
            eu.evals = eu.calls = eu.failed = eu.stop = 0;
            memcpy(eu.best_x, x, (size_t)nf * sizeof *x);
            st = run_search(&eu, ms->algo, x, ms->lb, ms->ub, o->maxeval, ms->xtol, NULL);
            double xu[IDENT_MAX_FREE];
            memcpy(xu, eu.best_x, (size_t)nf * sizeof *xu);
            if (!eu.stop && eu.best_f < 1e30) {
                ev.evals = eu.evals;
                ev.calls = eu.calls;
                /* to the fit's own tolerance: a needle's end is only known at its bottom */
                st = run_search(&ev, ms->algo, xu, ms->lb, ms->ub, o->maxeval, o->xtol_rel, NULL);
            } else {
                ev.stop = eu.stop;
                ev.failed = eu.failed;
                if (eu.failed) snprintf(ev.err, sizeof ev.err, "%s", eu.err);
            }
        } else {
            st = run_search(&ev, ms->algo, x, ms->lb, ms->ub, o->maxeval, ms->xtol, NULL);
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
        if (o->progress) o->progress(o->progress_ctx, ms->done, ms->starts, ms->best_so_far);
        pthread_mutex_unlock(&ms->lock);
    }
    if (ok) ident_evaluator_free(&ev);
    if (two) ident_evaluator_free(&eu);
    flex_arm_free(arm);
    flex_arm_free(arm_u);
    return NULL;
}

ident_status ident_search(const flex_arm *arm, const ident_data *d, const fit_opts *o, search_result *r, char *msg)
{
    const algo_spec *a = &algos[o->algo];
    int nf = o->nfree, ns = ident_starts_of(o), s0 = r->first;
    r->best_f = INFINITY;
    r->best_start = -1;
    r->nlopt_status = 0;
    r->stopped = 0;
    if (s0 == 0) r->evaluations = r->objective_calls = 0;
    double x0[IDENT_MAX_FREE], lb[IDENT_MAX_FREE], ub[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        double p;
        flex_arm_param_value(arm, o->param[j], &p);
        lb[j] = ident_to_search(o, j, o->lower[j]);
        ub[j] = ident_to_search(o, j, o->upper[j]);
        /* never on a bound: a local search started there can stay there (jtip = 0, say) */
        double x = ident_to_search(o, j, fmin(fmax(p, o->lower[j]), o->upper[j])), edge = 0.01 * (ub[j] - lb[j]);
        x0[j] = fmin(fmax(x, lb[j] + edge), ub[j] - edge);
    }
    /* many starts explore to a coarse tolerance (most of a search's calls are spent on the way,
     * not on the last digits); the best minima are then polished (ident_polish) */
    multistart ms = { .d = d, .o = o, .arm0 = arm, .x0 = x0, .lb = lb, .ub = ub, .algo = a, .starts = ns, .next = s0,
                      .done = s0, .xtol = ns > 1 ? IDENT_EXPLORE_XTOL : o->xtol_rel, .best_so_far = INFINITY };
    ms.f = r->start_f;
    ms.x = r->start_x;
    ms.status = r->start_status;
    int *ints = calloc(3 * (size_t)ns, sizeof *ints);
    if (!ints) return ident_fail(msg, IDENT_ENOMEM, "out of memory");
    ms.evals = ints; ms.calls = ints + ns; ms.failed = ints + 2 * ns;
    for (int s = s0; s < ns; s++) {
        ms.f[s] = INFINITY;
        ms.status[s] = NLOPT_FAILURE;
    }
    for (int s = 0; s < s0; s++)
        if (ms.f[s] < ms.best_so_far) ms.best_so_far = ms.f[s];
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
    for (int s = s0; s < ns; s++) {
        r->evaluations += ms.evals[s];
        r->objective_calls += ms.calls[s];
    }
    for (int s = 0; s < ns; s++)   /* the earlier starts of a continued search too */
        if (ms.f[s] < 1e30 && (best < 0 || ms.f[s] < ms.f[best])) best = s;
    r->stopped = ms.cancelled;
    ident_status st = IDENT_OK;
    if (best < 0) {   /* say why: the model failed everywhere, or NLopt itself did */
        if (ms.err[0]) st = ident_fail(msg, IDENT_ENOPOINT, "no finite point found: %s", ms.err);
        else st = ident_fail(msg, IDENT_ENOPOINT, "no finite point found (NLopt: %s)",
                             nlopt_result_to_string((nlopt_result)ms.status[0]));
    } else {
        r->nlopt_status = ms.status[best];
        r->best_start = best;
        r->best_f = ms.f[best];
        memcpy(r->best_x, &ms.x[IDENT_MAX_FREE * best], (size_t)nf * sizeof *r->best_x);
    }
    free(ints);
    return st;
}

ident_status ident_polish(const flex_arm *arm, const ident_data *d, const fit_opts *o, const double *x0, double *x,
                          double *fx, int *status, int *evaluations, int *calls, char *msg)
{
    int nf = o->nfree;
    double lb[IDENT_MAX_FREE], ub[IDENT_MAX_FREE], dx[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        lb[j] = ident_to_search(o, j, o->lower[j]);
        ub[j] = ident_to_search(o, j, o->upper[j]);
        /* from an end that is 1e-3 from its minimum, steps of 1% of the range find it again */
        double room = fmin(x0[j] - lb[j], ub[j] - x0[j]);
        dx[j] = fmax(fmin(0.01 * (ub[j] - lb[j]), room > 0 ? room : 0.01 * (ub[j] - lb[j])), 1e-9 * (ub[j] - lb[j]));
    }
    evaluator ev;
    flex_arm *copy = flex_arm_copy(arm);
    if (!copy || ident_evaluator_init(&ev, d, o, copy)) {
        flex_arm_free(copy);
        return ident_fail(msg, IDENT_ENOMEM, "out of memory");
    }
    ev.best_f = INFINITY;
    memcpy(ev.best_x, x0, (size_t)nf * sizeof *x0);
    /* the minimum's own algorithm, locally: a global one polishes with bobyqa */
    const algo_spec *a = algos[o->algo].global ? &algos[0] : &algos[o->algo];
    *status = run_search(&ev, a, x0, lb, ub, o->maxeval, o->xtol_rel * 1e-2, dx);
    memcpy(x, ev.best_x, (size_t)nf * sizeof *x);
    *fx = ev.best_f;
    *evaluations += ev.evals;
    *calls += ev.calls;
    ident_status st = ev.best_f < 1e30 ? IDENT_OK : ident_fail(msg, IDENT_ENOPOINT, "%s", ev.failed ? ev.err : "no finite point");
    ident_evaluator_free(&ev);
    flex_arm_free(copy);
    return st;
}
