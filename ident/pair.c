/* pair.c: pairing measured peaks with model modes (docs/model.md, "Identification"): per
 * configuration an exact minimum-cost assignment (flex_assign) of the peaks to distinct
 * flexible, stable modes of a compatible family, each pair costing its weighted residual under
 * the fit's loss; a peak may stay unpaired at a fixed cost. And the losses themselves. */
#include "ident_impl.h"

#include <math.h>
#include <string.h>

double ident_loss_cost(ident_loss loss, double scale, double rel)
{
    double z = rel * rel;
    if (loss == IDENT_LOSS_L2) return z;
    double s2 = scale * scale, u = z / s2;
    switch (loss) {
    case IDENT_LOSS_SOFT_L1: return s2 * 2 * (sqrt(1 + u) - 1);
    case IDENT_LOSS_HUBER: return s2 * (u <= 1 ? u : 2 * sqrt(u) - 1);
    case IDENT_LOSS_CAUCHY: return s2 * log1p(u);
    case IDENT_LOSS_L2: break;
    }
    return z;
}

static const char *const loss_names[] = { "l2", "soft_l1", "huber", "cauchy" };

const char *ident_loss_name(ident_loss loss)
{
    return (unsigned)loss < sizeof loss_names / sizeof loss_names[0] ? loss_names[loss] : "l2";
}

ident_status ident_loss_parse(const char *s, ident_loss *loss)
{
    if (!s || !loss) return IDENT_EINVAL;
    for (unsigned i = 0; i < sizeof loss_names / sizeof loss_names[0]; i++)
        if (strcmp(s, loss_names[i]) == 0) {
            *loss = (ident_loss)i;
            return IDENT_OK;
        }
    return IDENT_ENAME;
}

/* A peak may pair with a flexible, stable mode of its family (or its pinned mode) that its
 * test can show at all (a finite extra cost). */
static int pair_usable(const ident_peak *pk, int m, const double *freq, const flex_family *family,
                       const double *extra)
{
    return freq[m] > 0 && (!pk->family || pk->family == (char)family[m]) && (!pk->pin || pk->pin == m + 1)
           && (!extra || isfinite(extra[m]));
}

double ident_pair(const ident_data *d, int c, const double *meas, const double *weight, int nmodes,
                  const double *freq, const flex_family *family, ident_loss loss, double scale,
                  double unpaired, int *mode_of)
{
    return ident_pair_extra(d, c, meas, weight, nmodes, freq, family, NULL, loss, scale, unpaired, mode_of);
}

double ident_pair_extra(const ident_data *d, int c, const double *meas, const double *weight, int nmodes,
                        const double *freq, const flex_family *family, const double *extra,
                        ident_loss loss, double scale, double unpaired, int *mode_of)
{
    /* columns: the model modes, then one "unpaired" column per peak; a forbidden pair costs
     * more than leaving the peak unpaired, so the assignment never picks it */
    enum { FORBIDDEN = 1000 };
    const data_config *cf = &d->configs[c];
    int np = cf->npeaks;
    if (nmodes > FLEX_MAX_COORDS) nmodes = FLEX_MAX_COORDS;
    int ncol = nmodes + np;
    double cost[IDENT_MAX_PEAKS_PER_CONFIG * (FLEX_MAX_COORDS + IDENT_MAX_PEAKS_PER_CONFIG)];
    int col_of[IDENT_MAX_PEAKS_PER_CONFIG], row[IDENT_MAX_PEAKS_PER_CONFIG], nr = 0;
    /* ignored peaks (family x) take no part */
    for (int k = 0; k < np; k++) {
        mode_of[k] = -1;
        if (d->peaks[cf->peak[k]].p.family != 'x') row[nr++] = k;
    }
    if (nr == 0) return 0;
    for (int i = 0; i < nr * ncol; i++) {   /* one pass, row-major */
        int k = row[i / ncol], m = i % ncol, pk = cf->peak[k];
        const ident_peak *p = &d->peaks[pk].p;
        double w2 = weight[pk] * weight[pk];
        if (m >= nmodes) { cost[i] = w2 * unpaired; continue; }
        double rel = (freq[m] - meas[pk]) / meas[pk], w = weight[pk];
        /* least squares as (w w rel) rel, the order of its first release, so results keep their bits */
        cost[i] = !pair_usable(p, m, freq, family, extra) ? FORBIDDEN * (1 + w2) * fmax(1, unpaired)
                  : loss == IDENT_LOSS_L2 ? w * w * rel * rel : w2 * ident_loss_cost(loss, scale, rel);
        if (extra && isfinite(extra[m]) && extra[m] > 0) cost[i] += w2 * extra[m];
    }
    if (flex_assign(nr, ncol, cost, col_of) != FLEX_OK)   /* a cost not finite: pair nothing */
        for (int i = 0; i < nr; i++) col_of[i] = nmodes;
    double total = 0;
    for (int i = 0; i < nr; i++) {
        int k = row[i], m = col_of[i], pk = cf->peak[k];
        if (m >= nmodes || !pair_usable(&d->peaks[pk].p, m, freq, family, extra)) {
            total += weight[pk] * weight[pk] * unpaired;
        } else {
            mode_of[k] = m;
            total += cost[i * ncol + m];
        }
    }
    return total;
}

double ident_loss_weight(ident_loss loss, double scale, double rel)
{
    if (loss == IDENT_LOSS_L2) return 1;
    double u = rel * rel / (scale * scale);
    switch (loss) {
    case IDENT_LOSS_SOFT_L1: return 1 / sqrt(1 + u);
    case IDENT_LOSS_HUBER: return u <= 1 ? 1 : 1 / sqrt(u);
    case IDENT_LOSS_CAUCHY: return 1 / (1 + u);
    case IDENT_LOSS_L2: break;
    }
    return 1;
}

double ident_unpaired_cost(const fit_opts *o)
{
    return isnan(o->unpaired) ? ident_loss_cost(o->loss, o->loss_scale, 1.0) : o->unpaired;
}
