/* profile.c: profile-likelihood intervals. Each free parameter is stepped away from the
 * optimum on its search scale; at every step the other parameters are refitted (warm-started
 * from the previous step, plus a few fresh starts, so a second basin is seen), until the cost
 * reaches the level of a 95% interval: S_min (1 + t^2 / dof) with an estimated noise,
 * S_min + t^2 with sigma (t the quantile of the symmetric intervals). The crossing is then
 * bisected. Unlike the symmetric intervals these follow a skewed or flat cost and show a
 * parameter that stays undetermined up to its bound (the end is marked open), and they span
 * every other minimum found whose cost is below the level. */
#include "ident_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { PROFILE_STARTS = 4, MAX_STEPS = 40, BISECTIONS = 8 };

ident_fit *ident_fit_fix(const ident_fit *f, int j, double value)
{
    ident_fit *g = ident_fit_new(f->arm, f->d);
    if (!g) return NULL;
    int index = f->o.param[j];
    if (flex_arm_set_values(g->arm, 1, &index, &value) != FLEX_OK) { ident_fit_free(g); return NULL; }
    g->o = f->o;
    g->o.nfree = 0;
    for (int i = 0; i < f->o.nfree; i++) {
        if (i == j) continue;
        int k = g->o.nfree++;
        g->o.param[k] = f->o.param[i];
        g->o.lower[k] = f->o.lower[i];
        g->o.upper[k] = f->o.upper[i];
        g->o.log_scale[k] = f->o.log_scale[i];
        flex_arm_param_value(g->arm, f->o.param[i], &g->initial[k]);
    }
    g->o.progress = NULL;
    return g;
}

/* The profile cost with parameter j at x (search scale); warm holds the other parameters'
 * values (all nfree slots; j's unused) and receives the new optimum. NAN on failure. */
static double profile_cost(const ident_fit *f, int j, double x, double *warm)
{
    int nf = f->o.nfree, idx[IDENT_MAX_FREE], k = 0;
    double val[IDENT_MAX_FREE], cost = NAN;
    ident_fit *g = ident_fit_fix(f, j, ident_to_param(&f->o, j, x));
    if (!g) return NAN;
    for (int i = 0; i < nf; i++)
        if (i != j) {
            idx[k] = f->o.param[i];
            val[k] = warm[i];
            g->initial[k++] = warm[i];
        }
    ident_summary sum;
    if (k > 0 && flex_arm_set_values(g->arm, k, idx, val) != FLEX_OK) {
        ident_fit_free(g);
        return NAN;
    }
    if (k == 0) {   /* nothing left to refit: the cost at the point */
        if (ident_fit_residuals_now(g, f->d, NULL, &sum) == IDENT_OK) cost = sum.cost;
    } else {
        g->o.starts = PROFILE_STARTS;
        if (ident_fit_run(g) == IDENT_OK) {
            cost = g->sum.after.cost;
            for (int i = 0, m = 0; i < nf; i++)
                if (i != j) warm[i] = g->value[m++];
        }
    }
    ident_fit_free(g);
    return cost;
}

/* Walks parameter j from x (search scale; warm: the other parameters there) towards one side
 * until the profile cost reaches target, then bisects the crossing. The end (search scale) into
 * *end; 1 when the walk reached the bound or gave up below the level (an open end), else 0. */
static int profile_walk(const ident_fit *f, int j, int side, double x, const double *warm_start, double h0,
                        double target, double *end)
{
    double lb = ident_to_search(&f->o, j, f->o.lower[j]), ub = ident_to_search(&f->o, j, f->o.upper[j]);
    double sign = side ? 1 : -1, edge = side ? ub : lb, xin = x, h = h0;
    double warm[IDENT_MAX_FREE];
    memcpy(warm, warm_start, (size_t)f->o.nfree * sizeof *warm);
    for (int step = 0; step < MAX_STEPS; step++) {
        double xs = xin + sign * h;
        int at_edge = side ? xs >= edge : xs <= edge;
        if (at_edge) xs = edge;
        double c = profile_cost(f, j, xs, warm);
        if (isfinite(c) && c >= target) {   /* crossed: bisect between xin and xs */
            double lo = xin, hi = xs;
            for (int b = 0; b < BISECTIONS; b++) {
                double mid = (lo + hi) / 2, cm = profile_cost(f, j, mid, warm);
                if (isfinite(cm) && cm >= target) hi = mid;
                else lo = mid;
            }
            *end = (lo + hi) / 2;
            return 0;
        }
        if (at_edge) { *end = edge; return 1; }
        xin = xs;
        h *= 1.6;
    }
    *end = xin;
    return 1;
}

ident_status ident_fit_profile(ident_fit *f)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if (!f->have_result) return ident_fail(f->errmsg, IDENT_ESTATE, "profiles need a finished fit");
    const ident_fit_summary *s = &f->sum;
    if (s->dof <= 0 || !isfinite(s->t_quantile))
        return ident_fail(f->errmsg, IDENT_EVALUE, "no degrees of freedom left: no profile intervals");
    int nf = f->o.nfree;
    double smin = s->after.cost, q = s->t_quantile;
    double target = s->has_sigma ? smin + q * q : smin * (1 + q * q / s->dof);
    for (int j = 0; j < nf; j++) {
        double lb = ident_to_search(&f->o, j, f->o.lower[j]), ub = ident_to_search(&f->o, j, f->o.upper[j]);
        double x0 = ident_to_search(&f->o, j, f->value[j]), span = ub - lb;
        /* first step about one standard error on the search scale */
        double se = f->o.log_scale[j] ? f->se[j] / f->value[j] : f->se[j];
        double h0 = isfinite(se) && se > 0 ? se : 0.05 * span;
        h0 = fmin(fmax(h0, 1e-4 * span), 0.25 * span);
        double end[2];
        f->ci_open[j] = 0;
        for (int side = 0; side < 2; side++)
            if (profile_walk(f, j, side, x0, f->value, h0, target, &end[side])) f->ci_open[j] |= side ? 2 : 1;
        /* Another minimum below the level belongs to the confidence set too (its own cost bounds
         * the profile there): the interval spans it, walked on from it, so that a likelihood
         * with two basins the data cannot tell apart is not reported as one narrow interval. */
        for (int b = 1; b < f->nbasins; b++) {
            const ident_basin *bs = &f->basin[b];
            if (!(bs->cost <= target)) continue;
            double xb = ident_to_search(&f->o, j, bs->value[j]);
            for (int side = 0; side < 2; side++) {
                if (side ? xb <= end[1] : xb >= end[0]) continue;
                double e;
                int open = profile_walk(f, j, side, xb, bs->value, h0, target, &e);
                if (side ? e > end[1] : e < end[0]) {
                    end[side] = e;
                    f->ci_open[j] = (f->ci_open[j] & ~(side ? 2 : 1)) | (open ? (side ? 2 : 1) : 0);
                }
            }
        }
        f->ci_low[j] = ident_to_param(&f->o, j, end[0]);
        f->ci_high[j] = ident_to_param(&f->o, j, end[1]);
    }
    f->profiled = 1;
    return IDENT_OK;
}
