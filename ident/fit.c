/* fit.c: the identification (model-notes sections 6-7). The forward model inside an NLopt
 * least-squares objective: relative residuals of paired peaks, weighted by sigma, a penalty per
 * unpaired peak; analytic eigenvalue sensitivities for gradient algorithms and for the
 * statistics; seeded Halton multi-start spread over threads, deterministic whatever their count. */
#include "fit.h"
#include "rng.h"

#include <lapacke.h>
#include <math.h>
#include <nlopt.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

volatile int ident_fit_interrupted;

#define PI 3.14159265358979323846




/* ---------------------------------------------------------------- algorithms */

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

const char *ident_fit_algorithm(int i, const char **help)
{
    if (i < 0 || i >= NALGOS) return NULL;
    if (help) *help = algos[i].help;
    return algos[i].name;
}

static const algo_spec *find_algo(const char *name)
{
    for (int i = 0; i < NALGOS; i++)
        if (strcmp(algos[i].name, name) == 0) return &algos[i];
    return NULL;
}

int ident_fit_algorithm_known(const char *name) { return find_algo(name) != NULL; }

void ident_fit_defaults(ident_fit_options *o)
{
    memset(o, 0, sizeof *o);
    snprintf(o->algo, sizeof o->algo, "bobyqa");
    o->starts = 1;
    o->seed = 1;
    o->maxeval = 2000;
    o->xtol_rel = 1e-6;
    o->ftol_rel = 1e-10;
}

void ident_fit_default_bounds(ident_fit_options *o, int i, double value)
{
    if (value > 0) {
        o->lower[i] = value / 20;
        o->upper[i] = value * 20;
        o->log_scale[i] = 1;
    } else {
        o->lower[i] = 0;
        o->upper[i] = 1;
        o->log_scale[i] = 0;
    }
}

/* ---------------------------------------------------------------- the objective */

typedef struct {
    flex_arm *arm;
    flex_ws *ws;
    const ident_data *d;
    const ident_fit_options *o;
    const double *weight;          /* per peak */
    const double *theta;           /* per config, radians */
    nlopt_opt opt;                 /* the running search, for a forced stop */
    double best_f, best_x[IDENT_MAX_FREE];
    int evals, calls, failed;
    char err[256];
} evaluator;

static double to_param(const ident_fit_options *o, int j, double x) { return o->log_scale[j] ? exp(x) : x; }
static double to_search(const ident_fit_options *o, int j, double p) { return o->log_scale[j] ? log(p) : p; }

/* One configuration at the arm's current parameters: the model's modes, the pairing of the
 * peaks, and with sensitivities the eigenvalue derivatives of the free parameters. */
typedef struct {
    double cost;                                  /* of the pairing */
    int nmodes;
    double freq[FLEX_MAX_COORDS];
    char fam[FLEX_MAX_COORDS];
    int mode_of[IDENT_MAX_PEAKS_PER_CONFIG];      /* per peak of the config, -1 unpaired */
    double dl[IDENT_MAX_FREE][FLEX_MAX_COORDS];   /* d lambda_m / d p_j */
} config_eval;

static int eval_config(evaluator *ev, int c, int sensitivities, config_eval *ce)
{
    const ident_config *cf = &ev->d->configs[c];
    if (flex_ws_set_locks(ev->ws, cf->locks) != FLEX_OK
        || flex_eval(ev->ws, &ev->theta[FLEX_MAX_JOINTS * c], sensitivities ? FLEX_WANT_SHAPES : 0) != FLEX_OK) {
        snprintf(ev->err, sizeof ev->err, "config %s: %s", cf->id, flex_ws_errmsg(ev->ws));
        return -1;
    }
    ev->evals++;
    ce->nmodes = flex_nmodes(ev->ws);
    for (int m = 0; m < ce->nmodes; m++) {
        ce->freq[m] = flex_freq(ev->ws, m);
        ce->fam[m] = (char)flex_mode_family(ev->ws, m);
    }
    ce->cost = ident_pair_config(ev->d, cf, ev->weight, ce->nmodes, ce->freq, ce->fam, ce->mode_of);
    for (int j = 0; sensitivities && j < ev->o->nfree; j++)
        if (flex_eigen_sensitivity(ev->ws, ev->arm, ev->o->param[j], ce->dl[j]) != FLEX_OK) {
            snprintf(ev->err, sizeof ev->err, "config %s: %s", cf->id, flex_ws_errmsg(ev->ws));
            return -1;
        }
    return 0;
}

/* d(weighted relative residual of the config's k-th peak)/d p_j: w dlambda / (2 f_m f_k) */
static double residual_slope(const evaluator *ev, const config_eval *ce, const ident_config *cf, int k, int j)
{
    int m = ce->mode_of[k];
    const ident_peak *p = &ev->d->peaks[cf->peak[k]];
    return ev->weight[cf->peak[k]] * ce->dl[j][m] / (2 * ce->freq[m] * p->freq);
}

/* Cost at the arm's current parameters. With grad (natural units, nfree), the gradient at the
 * current pairing; with res, every peak's outcome. Returns -1 if the model failed. */
static double evaluate(evaluator *ev, double *grad, ident_residual *res, ident_fit_result *sum)
{
    const ident_data *d = ev->d;
    int nfree = grad ? ev->o->nfree : 0;
    double cost = 0, sq = 0;
    int paired = 0, unpaired = 0;
    config_eval ce;
    if (grad) memset(grad, 0, (size_t)nfree * sizeof *grad);
    for (int c = 0; c < d->nconfigs; c++) {
        const ident_config *cf = &d->configs[c];
        if (eval_config(ev, c, grad != NULL, &ce)) return -1;
        cost += ce.cost;
        for (int k = 0; k < cf->npeaks; k++) {
            int pk = cf->peak[k], m = ce.mode_of[k];
            if (m < 0) {
                unpaired++;
                if (res) res[pk] = (ident_residual){ 0, 0, 0, 0 };
                continue;
            }
            double rel = (ce.freq[m] - d->peaks[pk].freq) / d->peaks[pk].freq, w = ev->weight[pk];
            paired++;
            sq += rel * rel;
            if (res) res[pk] = (ident_residual){ ce.freq[m], m + 1, ce.fam[m], rel };
            for (int j = 0; j < nfree; j++) grad[j] += 2 * w * rel * residual_slope(ev, &ce, cf, k, j);
        }
    }
    if (sum) {
        sum->cost = cost;
        sum->rms = paired ? sqrt(sq / paired) : NAN;
        sum->unpaired = unpaired;
    }
    return cost;
}

/* Put search point x into the arm; 0 ok, -1 non-physical. */
static int apply_point(evaluator *ev, const double *x)
{
    for (int j = 0; j < ev->o->nfree; j++)
        if (flex_arm_set_index(ev->arm, ev->o->param[j], to_param(ev->o, j, x[j])) != FLEX_OK) return -1;
    return 0;
}

static double objective(unsigned n, const double *x, double *grad, void *data)
{
    evaluator *ev = data;
    ev->calls++;
    if (ident_fit_interrupted && ev->opt) nlopt_force_stop(ev->opt);
    double gnat[IDENT_MAX_FREE];
    double f = apply_point(ev, x) ? 1e30 : evaluate(ev, grad ? gnat : NULL, NULL, NULL);
    if (f < 0) { ev->failed = 1; f = 1e30; }
    if (grad)
        for (unsigned j = 0; j < n; j++)
            grad[j] = f >= 1e30 ? 0 : gnat[j] * (ev->o->log_scale[j] ? to_param(ev->o, (int)j, x[j]) : 1);
    if (f < ev->best_f) {
        ev->best_f = f;
        memcpy(ev->best_x, x, n * sizeof *x);
    }
    return f;
}

/* One NLopt search from x (search scale) with algorithm a; the best point stays in ev. */
static int search(evaluator *ev, const algo_spec *a, const double *x0, const double *lb,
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
    for (int i = 0; i < 6 && set == NLOPT_SUCCESS; i++) if (r1[i] < 0) set = r1[i];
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
static void start_point(const ident_fit_options *o, const double *x0, const double *lb, const double *ub,
                        int s, double *x)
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
    const ident_fit_options *o;
    const flex_arm *arm0;
    const double *weight, *theta, *x0, *lb, *ub;
    const algo_spec *algo;
    pthread_mutex_t lock;
    int next, done;
    double *f, *x;                 /* per start */
    int *status, *evals, *calls, *failed;
    char err[256];
    double best_so_far;
} multistart;

static void *worker(void *arg)
{
    multistart *ms = arg;
    evaluator ev = { .d = ms->d, .o = ms->o, .weight = ms->weight, .theta = ms->theta };
    ev.arm = flex_arm_copy(ms->arm0);
    ev.ws = ev.arm ? flex_ws_new(ev.arm) : NULL;
    for (;;) {
        pthread_mutex_lock(&ms->lock);
        int s = ms->next < ms->o->starts && !ident_fit_interrupted ? ms->next++ : -1;
        pthread_mutex_unlock(&ms->lock);
        if (s < 0) break;
        int nf = ms->o->nfree;
        double x[IDENT_MAX_FREE];
        start_point(ms->o, ms->x0, ms->lb, ms->ub, s, x);
        ev.best_f = INFINITY;
        ev.evals = ev.calls = ev.failed = 0;
        int st;
        if (!ev.ws) st = NLOPT_OUT_OF_MEMORY;
        else if (ms->algo->global) {
            nlopt_srand(ms->o->seed * 1000003UL + (unsigned long)s);   /* NLopt's own random numbers */
            st = search(&ev, ms->algo, x, ms->lb, ms->ub, ms->o->maxeval * 5);
            double xg[IDENT_MAX_FREE];
            memcpy(xg, ev.best_x, (size_t)nf * sizeof *xg);
            if (!ident_fit_interrupted) st = search(&ev, find_algo("bobyqa"), xg, ms->lb, ms->ub, ms->o->maxeval);
        } else {
            st = search(&ev, ms->algo, x, ms->lb, ms->ub, ms->o->maxeval);
        }
        pthread_mutex_lock(&ms->lock);
        ms->f[s] = ev.best_f;
        memcpy(&ms->x[IDENT_MAX_FREE * s], ev.best_x, (size_t)nf * sizeof *x);
        ms->status[s] = st;
        ms->evals[s] = ev.evals;
        ms->calls[s] = ev.calls;
        ms->failed[s] = ev.failed;
        if (ev.failed && !ms->err[0]) snprintf(ms->err, sizeof ms->err, "%s", ev.err);
        ms->done++;
        if (ev.best_f < ms->best_so_far) ms->best_so_far = ev.best_f;
        if (ms->o->progress) ms->o->progress(ms->o->progress_ctx, ms->done, ms->o->starts, ms->best_so_far);
        pthread_mutex_unlock(&ms->lock);
    }
    flex_ws_free(ev.ws);
    flex_arm_free(ev.arm);
    return NULL;
}

/* ---------------------------------------------------------------- statistics */

/* Jacobian of the weighted paired residuals w.r.t. s_j ln-scaled parameters (s_j = p_j, or 1
 * when p_j = 0) by the analytic sensitivities; SVD, covariance, standard errors. */
static int statistics(evaluator *ev, ident_fit_result *r, char *err, size_t errlen)
{
    const ident_data *d = ev->d;
    const ident_fit_options *o = ev->o;
    int nf = o->nfree, rows = 0, rc = -1;
    double *jac = calloc((size_t)d->npeaks * (size_t)nf, sizeof *jac), rss = 0;
    double scale[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        double p = flex_arm_param_value(ev->arm, o->param[j]);
        scale[j] = p > 0 ? p : 1;
    }
    if (!jac) { snprintf(err, errlen, "out of memory"); return -1; }
    config_eval ce;
    for (int c = 0; c < d->nconfigs; c++) {
        const ident_config *cf = &d->configs[c];
        if (eval_config(ev, c, 1, &ce)) { snprintf(err, errlen, "%s", ev->err); goto done; }
        for (int k = 0; k < cf->npeaks; k++) {
            int m = ce.mode_of[k];
            if (m < 0) continue;
            const ident_peak *p = &d->peaks[cf->peak[k]];
            double w = ev->weight[cf->peak[k]], rel = (ce.freq[m] - p->freq) / p->freq;
            rss += w * w * rel * rel;
            for (int j = 0; j < nf; j++)
                jac[(size_t)rows + (size_t)d->npeaks * (size_t)j] = residual_slope(ev, &ce, cf, k, j) * scale[j];
            rows++;
        }
    }
    r->dof = rows - nf;
    for (int j = 0; j < nf; j++) { r->sv[j] = 0; r->stderr_[j] = NAN; }
    if (rows == 0) { rc = 0; goto done; }
    {
        int k = rows < nf ? rows : nf;
        double s[IDENT_MAX_FREE], vt[IDENT_MAX_FREE * IDENT_MAX_FREE], superb[IDENT_MAX_FREE];
        double *a = malloc((size_t)rows * (size_t)nf * sizeof *a);
        if (!a) { snprintf(err, errlen, "out of memory"); goto done; }
        for (int j = 0; j < nf; j++)
            for (int i = 0; i < rows; i++) a[(size_t)i + (size_t)rows * (size_t)j] = jac[(size_t)i + (size_t)d->npeaks * (size_t)j];
        lapack_int info = LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'N', 'A', rows, nf, a, rows, s, NULL, 1, vt, nf, superb);
        free(a);
        if (info != 0) { snprintf(err, errlen, "dgesvd failed (info %d)", (int)info); goto done; }
        r->rank = 0;
        for (int i = 0; i < nf; i++) {
            r->sv[i] = i < k ? s[i] : 0;
            if (i < k && s[i] > 1e-6 * s[0]) r->rank++;
            for (int j = 0; j < nf; j++) r->sv_vec[j + nf * i] = vt[i + nf * j];   /* V column i */
        }
        /* covariance of the scaled parameters: s2 V S^-2 V^T over the determined directions */
        double s2 = r->dof > 0 ? rss / r->dof : NAN, cov[IDENT_MAX_FREE * IDENT_MAX_FREE];
        for (int a1 = 0; a1 < nf; a1++)
            for (int b1 = 0; b1 < nf; b1++) {
                double c = 0;
                for (int i = 0; i < r->rank; i++) c += r->sv_vec[a1 + nf * i] * r->sv_vec[b1 + nf * i] / (s[i] * s[i]);
                cov[a1 + nf * b1] = s2 * c;
            }
        for (int j = 0; j < nf; j++) {
            /* a parameter with weight in an undetermined direction has no finite error */
            double lost = 0;
            for (int i = r->rank; i < nf; i++) lost += r->sv_vec[j + nf * i] * r->sv_vec[j + nf * i];
            r->stderr_[j] = lost > 1e-6 || !(s2 >= 0) ? NAN : sqrt(cov[j + nf * j]) * scale[j];
        }
        for (int a1 = 0; a1 < nf; a1++)
            for (int b1 = 0; b1 < nf; b1++) {
                double den = sqrt(cov[a1 + nf * a1] * cov[b1 + nf * b1]);
                r->corr[a1 + nf * b1] = den > 0 && isfinite(den) ? cov[a1 + nf * b1] / den : NAN;
            }
    }
    rc = 0;
done:
    free(jac);
    return rc;
}

/* ---------------------------------------------------------------- public */

static int setup(const ident_data *d, double **weight, double **theta)
{
    *weight = malloc((size_t)d->npeaks * sizeof **weight);
    *theta = calloc((size_t)d->nconfigs * FLEX_MAX_JOINTS, sizeof **theta);
    if (!*weight || !*theta) return -1;
    for (int k = 0; k < d->npeaks; k++)   /* w (pred - f)/f = (pred - f)/sigma */
        (*weight)[k] = d->peaks[k].sigma > 0 ? d->peaks[k].freq / d->peaks[k].sigma : 1;
    for (int c = 0; c < d->nconfigs; c++)
        for (int j = 0; j < d->njoints; j++) (*theta)[FLEX_MAX_JOINTS * c + j] = d->configs[c].deg[j] * (PI / 180);
    return 0;
}

/* One evaluation outside a search: residuals and summary, or cost and gradient. */
static double evaluate_once(flex_arm *arm, const ident_data *d, const ident_fit_options *o, double *grad,
                            ident_residual *res, ident_fit_result *summary, char *err, size_t errlen)
{
    evaluator ev = { .arm = arm, .d = d, .o = o };
    double *weight = NULL, *theta = NULL, cost = -1;
    ident_fit_result tmp;
    ev.ws = flex_ws_new(arm);
    if (!ev.ws || setup(d, &weight, &theta)) snprintf(err, errlen, "out of memory");
    else {
        ev.weight = weight;
        ev.theta = theta;
        cost = evaluate(&ev, grad, res, summary ? summary : &tmp);
        if (cost < 0) snprintf(err, errlen, "%s", ev.err);
        if (summary) summary->evaluations = ev.evals;
    }
    free(weight);
    free(theta);
    flex_ws_free(ev.ws);
    return cost;
}

double ident_residuals(flex_arm *arm, const ident_data *d, ident_residual *res,
                       ident_fit_result *summary, char *err, size_t errlen)
{
    ident_fit_options o;
    ident_fit_defaults(&o);
    return evaluate_once(arm, d, &o, NULL, res, summary, err, errlen);
}

double ident_cost_gradient(flex_arm *arm, const ident_data *d, const ident_fit_options *o,
                           double *grad, char *err, size_t errlen)
{
    return evaluate_once(arm, d, o, grad, NULL, NULL, err, errlen);
}

int ident_fit_run(flex_arm *arm, const ident_data *d, const ident_fit_options *o,
                  ident_fit_result *r, char *err, size_t errlen)
{
    const algo_spec *a = find_algo(o->algo);
    memset(r, 0, sizeof *r);
    if (!a) { snprintf(err, errlen, "unknown algorithm \"%s\"", o->algo); return -1; }
    if (o->nfree < 1 || o->nfree > IDENT_MAX_FREE || o->starts < 1) { snprintf(err, errlen, "nothing to fit"); return -1; }
    int nf = o->nfree, ns = o->starts, rc = -1;
    double x0[IDENT_MAX_FREE], lb[IDENT_MAX_FREE], ub[IDENT_MAX_FREE];
    for (int j = 0; j < nf; j++) {
        double p = flex_arm_param_value(arm, o->param[j]);
        if (o->log_scale[j] && !(o->lower[j] > 0)) { snprintf(err, errlen, "log scale needs a positive lower bound"); return -1; }
        p = fmin(fmax(p, o->lower[j]), o->upper[j]);
        x0[j] = to_search(o, j, p);
        lb[j] = to_search(o, j, o->lower[j]);
        ub[j] = to_search(o, j, o->upper[j]);
    }
    multistart ms = { .d = d, .o = o, .arm0 = arm, .x0 = x0, .lb = lb, .ub = ub, .algo = a, .best_so_far = INFINITY };
    double *weight = NULL, *theta = NULL;
    ms.f = malloc((size_t)ns * sizeof *ms.f);
    ms.x = malloc((size_t)ns * IDENT_MAX_FREE * sizeof *ms.x);
    int *ints = calloc(4 * (size_t)ns, sizeof *ints);
    evaluator ev = { .d = d, .o = o };
    if (!ms.f || !ms.x || !ints || setup(d, &weight, &theta)) { snprintf(err, errlen, "out of memory"); goto done; }
    ms.status = ints; ms.evals = ints + ns; ms.calls = ints + 2 * ns; ms.failed = ints + 3 * ns;
    ms.weight = weight;
    ms.theta = theta;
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
    r->stopped = ident_fit_interrupted != 0;
    if (best < 0) {   /* say why: the model failed everywhere, or NLopt itself did */
        if (ms.err[0]) snprintf(err, errlen, "no finite point found: %s", ms.err);
        else snprintf(err, errlen, "no finite point found (NLopt: %s)",
                      nlopt_result_to_string((nlopt_result)ms.status[0]));
        goto done;
    }
    r->nlopt_status = ms.status[best];
    r->best_start = best;
    for (int j = 0; j < nf; j++) {
        r->value[j] = to_param(o, j, ms.x[IDENT_MAX_FREE * best + j]);
        if (flex_arm_set_index(arm, o->param[j], r->value[j]) != FLEX_OK) {
            snprintf(err, errlen, "%s", flex_arm_errmsg(arm));
            goto done;
        }
    }
    ev.arm = arm;
    ev.weight = weight;
    ev.theta = theta;
    if (!(ev.ws = flex_ws_new(arm))) { snprintf(err, errlen, "out of memory"); goto done; }
    ident_fit_result sum;
    if (evaluate(&ev, NULL, NULL, &sum) < 0) { snprintf(err, errlen, "%s", ev.err); goto done; }
    r->cost = sum.cost;
    r->rms = sum.rms;
    r->unpaired = sum.unpaired;
    rc = statistics(&ev, r, err, errlen);
done:
    flex_ws_free(ev.ws);
    free(weight);
    free(theta);
    free(ms.f);
    free(ms.x);
    free(ints);
    return rc;
}
