/* basins.c: the distinct minima that the starts of a run reached, best first, with how many
 * starts ended in each. The starts explore to a coarse tolerance; the best few minima are then
 * polished to the full one, and the best polished point is the optimum. With the statistics
 * known, each minimum gets its RMS and its likelihood against the best: the basin report of a
 * multi-start search. */
#include "ident_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Two ends are one minimum when every parameter agrees to 1e-3 of its search range and their
 * likelihoods to 1%: exploring searches stop about 1e-3 apart, short of the bottom by a cost
 * the data cannot tell from it, while the distinct minima of these problems lie much further
 * apart. The best POLISH minima are polished. */
#define SAME_X 1e-3
#define SAME_LR 0.99
enum { POLISH = 4 };

/* Whether every active peak has a sigma: costs are then chi-square values. */
static int chi_square_costs(const ident_data *d)
{
    for (int k = 0; k < d->npeaks; k++)
        if (d->peaks[k].p.family != 'x' && !(d->peaks[k].p.sigma > 0)) return 0;
    return d->npeaks > 0;
}

/* The likelihood ratio of two costs (the larger against the smaller), as the basin report
 * words it: exp(-dchi2 / 2) with sigma, (S_lo / S_hi)^(n/2) without. */
static double cost_ratio(const ident_fit *f, double a, double b)
{
    double lo = fmin(a, b), hi = fmax(a, b);
    if (!(hi > lo)) return 1;
    if (chi_square_costs(f->d)) return exp(-(hi - lo) / 2);
    return lo > 0 ? pow(lo / hi, ident_data_active_peaks(f->d) / 2.0) : 0;
}

static int same_minimum(const ident_fit *f, const double *x, double fx, const double *y, double fy)
{
    if (!(cost_ratio(f, fx, fy) >= SAME_LR)) return 0;
    for (int j = 0; j < f->o.nfree; j++) {
        double span = ident_to_search(&f->o, j, f->o.upper[j]) - ident_to_search(&f->o, j, f->o.lower[j]);
        if (fabs(x[j] - y[j]) > SAME_X * fmax(span, 1.0)) return 0;
    }
    return 1;
}

int ident_best_count(const ident_fit *f, int ns)
{
    int best = -1, n = 0;
    for (int s = 0; s < ns; s++)
        if (f->start_f[s] < 1e30 && ident_converged(f->start_status[s]) && (best < 0 || f->start_f[s] < f->start_f[best]))
            best = s;
    for (int s = 0; best >= 0 && s < ns; s++)
        n += f->start_f[s] < 1e30 && ident_converged(f->start_status[s])
             && same_minimum(f, &f->start_x[IDENT_MAX_FREE * best], f->start_f[best], &f->start_x[IDENT_MAX_FREE * s],
                             f->start_f[s]);
    return n;
}

/* Minimum b's point on the search scale. */
static void basin_x(const ident_fit *f, const ident_basin *b, double *x)
{
    for (int j = 0; j < f->o.nfree; j++) x[j] = ident_to_search(&f->o, j, b->value[j]);
}

ident_status ident_find_basins(ident_fit *f)
{
    int ns = f->nstarts, nf = f->o.nfree, *order = malloc((size_t)(ns > 0 ? ns : 1) * sizeof *order), n = 0;
    if (!order) return ident_fail(f->errmsg, IDENT_ENOMEM, "out of memory");
    for (int s = 0; s < ns; s++)
        if (f->start_f[s] < 1e30 && ident_converged(f->start_status[s])) order[n++] = s;
    for (int i = 1; i < n; i++)   /* by cost, then start number: deterministic */
        for (int k = i; k > 0 && (f->start_f[order[k]] < f->start_f[order[k - 1]]
                                  || (f->start_f[order[k]] == f->start_f[order[k - 1]] && order[k] < order[k - 1])); k--) {
            int t = order[k]; order[k] = order[k - 1]; order[k - 1] = t;
        }
    f->nbasins = 0;
    for (int i = 0; i < n; i++) {
        int s = order[i], b = 0;
        double xb[IDENT_MAX_FREE];
        for (; b < f->nbasins; b++) {
            basin_x(f, &f->basin[b], xb);
            if (same_minimum(f, xb, f->basin[b].cost, &f->start_x[IDENT_MAX_FREE * s], f->start_f[s])) break;
        }
        if (b < f->nbasins) { f->basin[b].count++; continue; }
        if (f->nbasins == IDENT_MAX_BASINS) continue;   /* the worst ones beyond the table */
        ident_basin *bs = &f->basin[f->nbasins++];
        memset(bs, 0, sizeof *bs);
        bs->cost = f->start_f[s];
        bs->count = 1;
        bs->first_start = s;
        for (int j = 0; j < nf; j++) bs->value[j] = ident_to_param(&f->o, j, f->start_x[IDENT_MAX_FREE * s + j]);
    }
    free(order);
    /* polish the best minima (a single start already ran to the full tolerance) */
    ident_status st = IDENT_OK;
    for (int b = 0; ns > 1 && b < f->nbasins && b < POLISH && !st; b++) {
        double x0[IDENT_MAX_FREE], x[IDENT_MAX_FREE], fx;
        int status;
        basin_x(f, &f->basin[b], x0);
        st = ident_polish(f->arm, f->d, &f->o, x0, x, &fx, &status, &f->sum.evaluations, &f->sum.objective_calls,
                          f->errmsg);
        if (st || !(fx <= f->basin[b].cost)) { st = IDENT_OK; continue; }   /* keep the explored end */
        f->basin[b].cost = fx;
        for (int j = 0; j < nf; j++) f->basin[b].value[j] = ident_to_param(&f->o, j, x[j]);
        if (b == 0 || fx < f->basin[0].cost) f->sum.nlopt_status = status;
    }
    /* polished minima that met are one; then best first again */
    for (int b = 1; b < f->nbasins && b < POLISH; b++)
        for (int a = 0; a < b; a++) {
            double xa[IDENT_MAX_FREE], xb[IDENT_MAX_FREE];
            basin_x(f, &f->basin[a], xa);
            basin_x(f, &f->basin[b], xb);
            if (!same_minimum(f, xa, f->basin[a].cost, xb, f->basin[b].cost)) continue;
            if (f->basin[b].cost < f->basin[a].cost) {
                f->basin[a].cost = f->basin[b].cost;
                memcpy(f->basin[a].value, f->basin[b].value, sizeof f->basin[a].value);
            }
            f->basin[a].count += f->basin[b].count;
            memmove(&f->basin[b], &f->basin[b + 1], (size_t)(f->nbasins - b - 1) * sizeof f->basin[0]);
            f->nbasins--;
            b--;
            break;
        }
    for (int i = 1; i < f->nbasins; i++)
        for (int k = i; k > 0 && f->basin[k].cost < f->basin[k - 1].cost; k--) {
            ident_basin t = f->basin[k]; f->basin[k] = f->basin[k - 1]; f->basin[k - 1] = t;
        }
    /* the optimum: the best polished minimum, unless a cut-off end was lower still */
    if (f->nbasins > 0 && f->basin[0].cost <= f->search_best) {
        memcpy(f->value, f->basin[0].value, (size_t)nf * sizeof *f->value);
        f->sum.best_start = f->basin[0].first_start;
    }
    return st;
}

void ident_basin_statistics(ident_fit *f)
{
    int nres = ident_data_active_peaks(f->d), has_sigma = f->sum.has_sigma, nf = f->o.nfree;
    double best = f->sum.after.cost;   /* the optimum (also when it is a cut-off end) */
    flex_arm *keep = flex_arm_copy(f->arm);
    for (int b = 0; keep && b < f->nbasins; b++) {
        ident_basin *bs = &f->basin[b];
        ident_summary sum;
        bs->rms = NAN;
        if (flex_arm_set_values(f->arm, nf, f->o.param, bs->value) == FLEX_OK
            && ident_fit_residuals_now(f, f->d, NULL, &sum) == IDENT_OK)
            bs->rms = sum.rms;
        bs->likelihood_ratio = has_sigma ? exp(-(bs->cost - best) / 2) : bs->cost > 0 ? pow(best / bs->cost, nres / 2.0) : 1;
        if (bs->likelihood_ratio > 1) bs->likelihood_ratio = 1;   /* the optimum itself, to roundoff */
    }
    if (keep) {   /* the fit's arm is the optimum again */
        flex_arm_free(f->arm);
        f->arm = keep;
    }
    f->errmsg[0] = '\0';
}
