/* track.c: mode tracking along a sweep (docs/model.md, "Frequencies and families"): modes are matched to those of
 * the previous configuration by shape (mass-weighted MAC) with an optimal assignment
 * (flex_assign), not by their rank in frequency. */
#include "flex.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct flex_tracker_s {
    int n;                   /* coordinates */
    int nprev, next_id;
    int *prev_id;            /* FLEX_MAX_COORDS */
    double *prev_shape;      /* n x FLEX_MAX_COORDS */
    double *cost;            /* FLEX_MAX_COORDS^2 */
};

flex_tracker *flex_tracker_new(int ncoords)
{
    if (ncoords <= 0 || ncoords > FLEX_MAX_COORDS) return NULL;
    flex_tracker *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->n = ncoords;
    t->prev_id = calloc(FLEX_MAX_COORDS, sizeof *t->prev_id);
    t->prev_shape = calloc((size_t)ncoords * FLEX_MAX_COORDS, sizeof *t->prev_shape);
    t->cost = calloc(FLEX_MAX_COORDS * FLEX_MAX_COORDS, sizeof *t->cost);
    if (!t->prev_id || !t->prev_shape || !t->cost) { flex_tracker_free(t); return NULL; }
    return t;
}

void flex_tracker_free(flex_tracker *t)
{
    if (!t) return;
    free(t->prev_id);
    free(t->prev_shape);
    free(t->cost);
    free(t);
}

flex_status flex_tracker_reset(flex_tracker *t)
{
    if (!t) return FLEX_EINVAL;
    t->nprev = 0;
    t->next_id = 0;
    return FLEX_OK;
}

flex_status flex_tracker_copy(flex_tracker *dst, const flex_tracker *src)
{
    if (!dst || !src || dst->n != src->n) return FLEX_EINVAL;
    dst->nprev = src->nprev;
    dst->next_id = src->next_id;
    memcpy(dst->prev_id, src->prev_id, FLEX_MAX_COORDS * sizeof *dst->prev_id);
    memcpy(dst->prev_shape, src->prev_shape, (size_t)src->n * (size_t)src->nprev * sizeof *dst->prev_shape);
    return FLEX_OK;
}

double flex_mac(int n, const double *mass, const double *a, const double *b)
{
    double ab = 0, aa = 0, bb = 0;
    if (!mass || !a || !b) return 0;
    for (int j = 0; j < n; j++) {
        double ma = 0, mb = 0;   /* (M a)_j and (M b)_j, M symmetric */
        for (int i = 0; i < n; i++) { ma += mass[i + n * j] * a[i]; mb += mass[i + n * j] * b[i]; }
        ab += ma * b[j];
        aa += ma * a[j];
        bb += mb * b[j];
    }
    return aa > 0 && bb > 0 ? ab * ab / (aa * bb) : 0;
}

flex_status flex_tracker_step(flex_tracker *t, const flex_ws *ws, int *ids)
{
    if (!t || !ws || !ids) return FLEX_EINVAL;
    int nm = flex_nmodes(ws), n = t->n;
    if (flex_ws_ncoords(ws) != n) return FLEX_EINVAL;
    const double *mass = flex_mass_matrix(ws), *shape[FLEX_MAX_COORDS];
    if (!mass) return FLEX_ESTATE;
    for (int k = 0; k < nm; k++) {
        flex_status st = flex_mode_shape(ws, k, &shape[k]);   /* needs FLEX_WANT_SHAPES */
        if (st) return st;
    }
    if (t->nprev == 0) {
        for (int k = 0; k < nm; k++) ids[k] = ++t->next_id;
    } else {
        /* rows: current modes, columns: previous modes; padding costs 1 (no resemblance) */
        int m = nm > t->nprev ? nm : t->nprev, col_of[FLEX_MAX_COORDS];
        for (int i = 0; i < m; i++)
            for (int j = 0; j < m; j++)
                t->cost[i * m + j] = i < nm && j < t->nprev
                    ? 1 - flex_mac(n, mass, shape[i], &t->prev_shape[(size_t)n * (size_t)j])
                    : 1;
        flex_status st = flex_assign(m, m, t->cost, col_of);
        if (st) return st;
        for (int i = 0; i < nm; i++)
            ids[i] = col_of[i] < t->nprev ? t->prev_id[col_of[i]] : ++t->next_id;
    }
    for (int k = 0; k < nm; k++) {
        t->prev_id[k] = ids[k];
        memcpy(&t->prev_shape[(size_t)n * (size_t)k], shape[k], (size_t)n * sizeof(double));
    }
    t->nprev = nm;
    return FLEX_OK;
}
