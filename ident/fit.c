/* fit.c: the fit as a handle: its settings (setters with checks), the run (residuals at the
 * initial point, the multi-start search, the distinct minima, the optimum put into the fit's
 * arm, statistics, diagnosis) and the getters of its results. */
#include "ident_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define fail(f, ...) ident_fail((f)->errmsg, __VA_ARGS__)

static void free_results(ident_fit *f)
{
    free(f->start_f);
    free(f->start_x);
    free(f->start_status);
    free(f->cv_fold);
    free(f->cv_res);
    free(f->missed);
    f->missed = NULL;
    f->nmissed = 0;
    f->start_f = f->start_x = NULL;
    f->start_status = NULL;
    f->cv_fold = NULL;
    f->cv_res = NULL;
    f->nstarts = f->nbasins = f->ndiag = 0;
    f->have_result = f->have_cv = f->have_boot = f->profiled = 0;
}

ident_fit *ident_fit_new(const flex_arm *arm, const ident_data *d)
{
    if (!arm || !d || d->njoints != flex_arm_njoints(arm)) return NULL;
    ident_fit *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->arm = flex_arm_copy(arm);
    size_t np = (size_t)(d->npeaks > 0 ? d->npeaks : 1), nc = (size_t)(d->nconfigs > 0 ? d->nconfigs : 1);
    f->before = calloc(np, sizeof *f->before);
    f->after = calloc(np, sizeof *f->after);
    f->config_flag = calloc(nc, 1);
    if (!f->arm || !f->before || !f->after || !f->config_flag) { ident_fit_free(f); return NULL; }
    f->d = d;
    f->o.algo = 0;
    f->o.starts = IDENT_STARTS_AUTO;
    f->o.seed = 1;
    f->o.maxeval = 2000;
    f->o.xtol_rel = 1e-6;
    f->o.ftol_rel = 1e-10;
    f->o.loss = IDENT_LOSS_L2;
    f->o.loss_scale = 0.05;
    f->o.unpaired = NAN;
    ident_default_visibility(&f->o);
    return f;
}

void ident_fit_free(ident_fit *f)
{
    if (!f) return;
    free_results(f);
    flex_arm_free(f->arm);
    free(f->before);
    free(f->after);
    free(f->config_flag);
    free(f);
}

const char *ident_fit_errmsg(const ident_fit *f) { return f ? f->errmsg : ""; }

ident_fit *ident_fit_clone(const ident_fit *f, const ident_data *d)
{
    if (!f) return NULL;
    ident_fit *c = ident_fit_new(f->arm, d ? d : f->d);
    if (!c) return NULL;
    c->o = f->o;
    memcpy(c->initial, f->initial, sizeof c->initial);
    /* the clone starts where f started, not at f's optimum */
    if (flex_arm_set_values(c->arm, f->o.nfree, f->o.param, f->initial) != FLEX_OK) {
        ident_fit_free(c);
        return NULL;
    }
    return c;
}

/* ---------------------------------------------------------------- settings */

static int free_index(const ident_fit *f, const char *name)
{
    int p = flex_arm_param_index(f->arm, name);
    for (int j = 0; p >= 0 && j < f->o.nfree; j++)
        if (f->o.param[j] == p) return j;
    return -1;
}

ident_status ident_fit_add_free(ident_fit *f, const char *name)
{
    if (!f || !name) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    free_results(f);
    int p = flex_arm_param_index(f->arm, name);
    if (p < 0) {
        flex_arm *probe = flex_arm_copy(f->arm);   /* for the model's message listing the names */
        flex_arm_set(probe, name, 0);
        fail(f, IDENT_ENAME, "%s", probe ? flex_arm_errmsg(probe) : "out of memory");
        flex_arm_free(probe);
        return IDENT_ENAME;
    }
    if (free_index(f, name) >= 0) return fail(f, IDENT_EVALUE, "%s given twice", name);
    if (f->o.nfree == IDENT_MAX_FREE) return fail(f, IDENT_ELIMIT, "at most %d free parameters", IDENT_MAX_FREE);
    double v;
    flex_arm_param_value(f->arm, p, &v);
    if (!isfinite(v)) return fail(f, IDENT_EVALUE, "%s = %g: give it a finite initial value to fit it", name, v);
    int j = f->o.nfree++;
    f->o.param[j] = p;
    f->initial[j] = v;
    if (v > 0) {
        f->o.lower[j] = v / 20;
        f->o.upper[j] = v * 20;
        f->o.log_scale[j] = 1;
    } else {
        f->o.lower[j] = 0;
        f->o.upper[j] = 1;
        f->o.log_scale[j] = 0;
    }
    return IDENT_OK;
}

ident_status ident_fit_set_bounds(ident_fit *f, const char *name, double lower, double upper)
{
    if (!f || !name) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    free_results(f);
    int j = free_index(f, name);
    if (j < 0) return fail(f, IDENT_ENAME, "%s: not a free parameter", name);
    if (!isfinite(lower) || !isfinite(upper) || !(lower < upper))
        return fail(f, IDENT_EVALUE, "%s [%g, %g]: LOWER < UPPER, finite numbers", name, lower, upper);
    /* both ends must be physical: try them on a copy */
    flex_arm *probe = flex_arm_copy(f->arm);
    if (!probe) return fail(f, IDENT_ENOMEM, "out of memory");
    int p = f->o.param[j];
    flex_status st = flex_arm_set_index(probe, p, lower);
    if (!st) st = flex_arm_set_index(probe, p, upper);
    if (st) {
        fail(f, IDENT_EVALUE, "%s [%g, %g]: %s", name, lower, upper, flex_arm_errmsg(probe));
        flex_arm_free(probe);
        return IDENT_EVALUE;
    }
    flex_arm_free(probe);
    f->o.lower[j] = lower;
    f->o.upper[j] = upper;
    f->o.log_scale[j] = lower > 0;
    return IDENT_OK;
}

ident_status ident_fit_set_algorithm(ident_fit *f, const char *name)
{
    if (!f || !name) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    int a = ident_algorithm_index(name);
    if (a < 0) return fail(f, IDENT_ENAME, "unknown algorithm \"%s\"", name);
    f->o.algo = a;
    return IDENT_OK;
}

/* The integer settings: one checked setter each. */
static ident_status set_int(ident_fit *f, int *field, int value, int lo, int hi, const char *what)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if (value < lo || value > hi) return fail(f, IDENT_EVALUE, "%s %d: from %d to %d", what, value, lo, hi);
    *field = value;
    return IDENT_OK;
}

ident_status ident_fit_set_starts(ident_fit *f, int starts)
{
    return set_int(f, f ? &f->o.starts : NULL, starts, 0, IDENT_MAX_STARTS, "starts");
}
ident_status ident_fit_set_threads(ident_fit *f, int threads) { return set_int(f, f ? &f->o.threads : NULL, threads, 0, 64, "threads"); }
ident_status ident_fit_set_maxeval(ident_fit *f, int maxeval)
{
    return set_int(f, f ? &f->o.maxeval : NULL, maxeval, 1, IDENT_MAX_MAXEVAL, "maxeval");
}

ident_status ident_fit_set_seed(ident_fit *f, unsigned long seed)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    f->o.seed = seed;
    return IDENT_OK;
}

ident_status ident_fit_set_loss(ident_fit *f, ident_loss loss, double scale)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if ((unsigned)loss > IDENT_LOSS_CAUCHY) return fail(f, IDENT_ENAME, "unknown loss");
    if (!(scale > 0) || !isfinite(scale)) return fail(f, IDENT_EVALUE, "loss scale %g must be positive", scale);
    f->o.loss = loss;
    f->o.loss_scale = scale;
    return IDENT_OK;
}

ident_status ident_fit_set_unpaired_cost(ident_fit *f, double cost)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if (!isnan(cost) && !(cost >= 0 && isfinite(cost))) return fail(f, IDENT_EVALUE, "unpaired cost %g must be >= 0", cost);
    f->o.unpaired = cost;
    return IDENT_OK;
}

ident_status ident_fit_set_visibility(ident_fit *f, double visible_db, double clear_db, double missed_cost)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if (isnan(visible_db) || isnan(clear_db) || (visible_db >= 0 && !(clear_db >= 0 && clear_db <= visible_db)))
        return fail(f, IDENT_EVALUE, "visibility %g dB and clear level %g dB: want 0 <= clear <= visible", visible_db, clear_db);
    if (!(missed_cost >= 0 && isfinite(missed_cost)))
        return fail(f, IDENT_EVALUE, "missed-mode cost %g must be >= 0", missed_cost);
    f->o.visible_db = visible_db;
    f->o.clear_db = clear_db;
    f->o.missed_cost = missed_cost;
    return IDENT_OK;
}

ident_status ident_fit_set_progress(ident_fit *f, void (*progress)(void *, int, int, double), void *ctx)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    f->o.progress = progress;
    f->o.progress_ctx = ctx;
    return IDENT_OK;
}

ident_status ident_fit_set_cancel(ident_fit *f, int (*cancel)(void *), void *ctx)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    f->o.cancel = cancel;
    f->o.cancel_ctx = ctx;
    return IDENT_OK;
}

const char *ident_fit_get_algorithm(const ident_fit *f) { return f ? ident_algorithm(f->o.algo, NULL) : NULL; }
int ident_fit_get_starts(const ident_fit *f) { return f ? ident_starts_of(&f->o) : 0; }
unsigned long ident_fit_get_seed(const ident_fit *f) { return f ? f->o.seed : 0; }

double ident_fit_get_visible_db(const ident_fit *f) { return f ? f->o.visible_db : -1; }
double ident_fit_get_clear_db(const ident_fit *f) { return f ? f->o.clear_db : -1; }

ident_loss ident_fit_get_loss(const ident_fit *f, double *scale)
{
    if (scale) *scale = f ? f->o.loss_scale : 0;
    return f ? f->o.loss : IDENT_LOSS_L2;
}

/* ---------------------------------------------------------------- evaluation and run */

/* The data in model units at the smallest omega the fit may try (its lower bound when omega
 * is free): a peak that would not stay finite there is refused before any search. */
static ident_status check_scale(ident_fit *f)
{
    double lo = flex_arm_omega(f->arm);
    int om = flex_arm_omega_param(f->arm);
    for (int j = 0; j < f->o.nfree; j++)
        if (om >= 0 && f->o.param[j] == om) lo = fmin(lo, f->o.lower[j]);
    return ident_data_check_omega(f->d, lo, f->errmsg);
}

ident_status ident_fit_residuals_now(ident_fit *f, const ident_data *d, ident_residual *res, ident_summary *sum)
{
    evaluator ev;
    flex_arm *arm = flex_arm_copy(f->arm);
    ident_status st = arm ? ident_evaluator_init(&ev, d, &f->o, arm) : IDENT_ENOMEM;
    if (st) { flex_arm_free(arm); return fail(f, st, "out of memory"); }
    if (ident_evaluate(&ev, NULL, res, sum) < 0) st = fail(f, IDENT_EMODEL, "%s", ev.err);
    ident_evaluator_free(&ev);
    flex_arm_free(arm);
    return st;
}

/* The missed modes at the fit arm's values (their count is in f->sum.after). */
static ident_status collect_missed(ident_fit *f)
{
    int n = f->sum.after.missed;
    if (n == 0) return IDENT_OK;
    evaluator ev;
    flex_arm *arm = flex_arm_copy(f->arm);
    ident_missed *list = malloc((size_t)n * sizeof *list);
    ident_status st = arm && list ? ident_evaluator_init(&ev, f->d, &f->o, arm) : IDENT_ENOMEM;
    if (st) { flex_arm_free(arm); free(list); return fail(f, st, "out of memory"); }
    ev.missed = list;
    ev.missed_cap = n;
    if (ident_evaluate(&ev, NULL, NULL, NULL) < 0) {
        st = fail(f, IDENT_EMODEL, "%s", ev.err);
        free(list);
    } else {
        f->missed = list;
        f->nmissed = ev.nmissed;
    }
    ident_evaluator_free(&ev);
    flex_arm_free(arm);
    return st;
}

int ident_fit_missed(const ident_fit *f, ident_missed *out, int max)
{
    if (!f || !f->have_result) return 0;
    for (int i = 0; out && i < f->nmissed && i < max; i++) out[i] = f->missed[i];
    return f->nmissed;
}

ident_status ident_fit_cost(ident_fit *f, const double *values, double *cost, double *grad)
{
    if (!f || !values || !cost) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    evaluator ev;
    flex_arm *arm = flex_arm_copy(f->arm);
    ident_status st = arm ? ident_evaluator_init(&ev, f->d, &f->o, arm) : IDENT_ENOMEM;
    if (st) { flex_arm_free(arm); return fail(f, st, "out of memory"); }
    if (ident_apply_values(&ev, values)) st = fail(f, IDENT_EVALUE, "%s", flex_arm_errmsg(arm));
    else if ((st = ident_data_check_omega(f->d, flex_arm_omega(arm), f->errmsg))) {}
    else if ((*cost = ident_evaluate(&ev, grad, NULL, NULL)) < 0) st = fail(f, IDENT_EMODEL, "%s", ev.err);
    ident_evaluator_free(&ev);
    flex_arm_free(arm);
    return st;
}

/* What a fit and an evaluation start with: the results cleared, the settings checked, the arm
 * at the initial point (its values as the fit was made). */
static ident_status begin(ident_fit *f, const char *what)
{
    f->errmsg[0] = '\0';
    free_results(f);
    const fit_opts *o = &f->o;
    int nf = o->nfree;
    if (nf < 1) return fail(f, IDENT_EINVAL, "no free parameter");
    if (ident_data_active_peaks(f->d) == 0) return fail(f, IDENT_EVALUE, "no peaks to %s", what);
    for (int j = 0; j < nf; j++)
        if (o->log_scale[j] && !(o->lower[j] > 0)) return fail(f, IDENT_EVALUE, "log scale needs a positive lower bound");
    if (flex_arm_set_values(f->arm, nf, o->param, f->initial) != FLEX_OK)
        return fail(f, IDENT_EVALUE, "%s", flex_arm_errmsg(f->arm));
    ident_status st = check_scale(f);
    if (st) return st;
    memset(&f->sum, 0, sizeof f->sum);
    return IDENT_OK;
}

ident_status ident_fit_run(ident_fit *f)
{
    if (!f) return IDENT_EINVAL;
    ident_status st = begin(f, "fit");
    if (st) return st;
    fit_opts *o = &f->o;
    int nf = o->nfree;
    st = ident_fit_residuals_now(f, f->d, f->before, &f->sum.before);
    if (st) return st;
    /* the default number of starts grows while few of them agree on the best minimum: doubled
     * until AGREE starts reach it, up to IDENT_STARTS_AUTO_MAX (the same seed, the same points) */
    enum { AGREE = 3 };
    int ns = ident_starts_of(o), cap = o->starts == IDENT_STARTS_AUTO ? IDENT_STARTS_AUTO_MAX : ns;
    if (cap < ns) cap = ns;
    f->start_f = malloc((size_t)cap * sizeof *f->start_f);
    f->start_x = malloc((size_t)cap * IDENT_MAX_FREE * sizeof *f->start_x);
    f->start_status = malloc((size_t)cap * sizeof *f->start_status);
    if (!f->start_f || !f->start_x || !f->start_status) return fail(f, IDENT_ENOMEM, "out of memory");
    fit_opts run = *o;
    run.starts = ns;
    search_result sr = { .start_f = f->start_f, .start_x = f->start_x, .start_status = f->start_status };
    st = ident_search(f->arm, f->d, &run, &sr, f->errmsg);
    f->nstarts = ns;
    while (!st && !sr.stopped && ns < cap && ident_best_count(f, ns) < AGREE) {
        sr.first = ns;
        ns = run.starts = 2 * ns < cap ? 2 * ns : cap;
        st = ident_search(f->arm, f->d, &run, &sr, f->errmsg);
        f->nstarts = ns;
    }
    if (st) return st;
    for (int j = 0; j < nf; j++) f->value[j] = ident_to_param(o, j, sr.best_x[j]);
    f->search_best = sr.best_f;
    f->sum.evaluations = sr.evaluations;
    f->sum.objective_calls = sr.objective_calls;
    f->sum.starts = ns;
    f->sum.stopped = sr.stopped;
    f->sum.nlopt_status = sr.nlopt_status;
    f->sum.best_start = sr.best_start;
    for (int s = 0; s < ns; s++) f->sum.unconverged += !ident_converged(f->start_status[s]) || !(f->start_f[s] < 1e30);
    if (!sr.stopped && (st = ident_find_basins(f))) return st;
    if (flex_arm_set_values(f->arm, nf, o->param, f->value) != FLEX_OK)
        return fail(f, IDENT_EMODEL, "%s", flex_arm_errmsg(f->arm));
    st = ident_fit_residuals_now(f, f->d, f->after, &f->sum.after);
    if (!st) st = collect_missed(f);
    if (!st) st = ident_statistics(f, f->errmsg);
    if (st) return st;
    ident_basin_statistics(f);
    ident_diagnose(f);
    f->have_result = 1;
    return IDENT_OK;
}

ident_status ident_fit_evaluate(ident_fit *f)
{
    if (!f) return IDENT_EINVAL;
    ident_status st = begin(f, "evaluate");
    if (st) return st;
    memcpy(f->value, f->initial, sizeof f->value);
    f->sum.best_start = -1;
    st = ident_fit_residuals_now(f, f->d, f->before, &f->sum.before);
    if (!st) st = ident_fit_residuals_now(f, f->d, f->after, &f->sum.after);
    if (!st) st = collect_missed(f);
    if (!st) st = ident_statistics(f, f->errmsg);
    if (st) return st;
    ident_diagnose(f);
    f->have_result = 1;
    return IDENT_OK;
}

/* ---------------------------------------------------------------- results */

int ident_fit_nfree(const ident_fit *f) { return f ? f->o.nfree : 0; }

ident_status ident_fit_param(const ident_fit *f, int j, ident_param *out)
{
    if (!f || !out || j < 0 || j >= f->o.nfree) return IDENT_EINVAL;
    const fit_opts *o = &f->o;
    int r = f->have_result;
    double v = r ? f->value[j] : f->initial[j], se = r ? f->se[j] : NAN;
    *out = (ident_param){ flex_arm_param_name(f->arm, o->param[j]), o->param[j], f->initial[j], o->lower[j], o->upper[j],
                          o->log_scale[j], v, se, v != 0 ? se / fabs(v) : NAN, r ? f->ci_low[j] : NAN,
                          r ? f->ci_high[j] : NAN, r && f->profiled, r ? f->ci_open[j] : 0, r ? f->determined[j] : 1 };
    return IDENT_OK;
}

ident_status ident_fit_get_summary(const ident_fit *f, ident_fit_summary *out)
{
    if (!f || !out) return IDENT_EINVAL;
    if (!f->have_result) return IDENT_ESTATE;
    *out = f->sum;
    return IDENT_OK;
}

const flex_arm *ident_fit_arm(const ident_fit *f) { return f ? f->arm : NULL; }
const ident_residual *ident_fit_residuals(const ident_fit *f, int after)
{
    return f && f->have_result ? (after ? f->after : f->before) : NULL;
}
int ident_fit_config_flagged(const ident_fit *f, int c)
{
    return f && f->have_result && c >= 0 && c < f->d->nconfigs ? f->config_flag[c] : 0;
}
const double *ident_fit_correlations(const ident_fit *f) { return f && f->have_result ? f->corr : NULL; }
const double *ident_fit_singular_values(const ident_fit *f) { return f && f->have_result ? f->sv : NULL; }
const double *ident_fit_singular_vectors(const ident_fit *f) { return f && f->have_result ? f->sv_vec : NULL; }
int ident_fit_ndiag(const ident_fit *f) { return f && f->have_result ? f->ndiag : 0; }
int ident_fit_nbasins(const ident_fit *f) { return f && f->have_result ? f->nbasins : 0; }

ident_status ident_fit_diag(const ident_fit *f, int i, ident_diag *out)
{
    if (!f || !out || !f->have_result || i < 0 || i >= f->ndiag) return IDENT_EINVAL;
    *out = f->diag[i];
    return IDENT_OK;
}

ident_status ident_fit_basin(const ident_fit *f, int i, ident_basin *out)
{
    if (!f || !out || !f->have_result || i < 0 || i >= f->nbasins) return IDENT_EINVAL;
    *out = f->basin[i];
    return IDENT_OK;
}
