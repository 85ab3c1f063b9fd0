/* assign.c: minimum-cost assignment (the Hungarian method with potentials, O(r^2 c)), used to
 * track modes by shape and to pair measured peaks with model modes. The problems are a few
 * dozen wide, so it works on the stack. */
#include "flex.h"

#include <math.h>

flex_status flex_assign(int nr, int nc, const double *cost, int *col_of)
{
    if (nr < 0 || nc < nr || nc > FLEX_ASSIGN_MAX || !cost || !col_of) return FLEX_EINVAL;
    for (int i = 0; i < nr * nc; i++)
        if (!isfinite(cost[i])) return FLEX_EVALUE;
    /* 1-based potentials u (rows), v (columns); row_of[j] = row assigned to column j */
    double u[FLEX_ASSIGN_MAX + 1] = { 0 }, v[FLEX_ASSIGN_MAX + 1] = { 0 }, minv[FLEX_ASSIGN_MAX + 1];
    int row_of[FLEX_ASSIGN_MAX + 1] = { 0 }, way[FLEX_ASSIGN_MAX + 1] = { 0 };
    char used[FLEX_ASSIGN_MAX + 1];
    for (int i = 1; i <= nr; i++) {
        row_of[0] = i;
        int j0 = 0;
        for (int j = 0; j <= nc; j++) { minv[j] = INFINITY; used[j] = 0; }
        do {
            used[j0] = 1;
            int i0 = row_of[j0], j1 = 0;
            double delta = INFINITY;
            for (int j = 1; j <= nc; j++) {
                if (used[j]) continue;
                double cur = cost[(i0 - 1) * nc + (j - 1)] - u[i0] - v[j];
                if (cur < minv[j]) { minv[j] = cur; way[j] = j0; }
                if (minv[j] < delta) { delta = minv[j]; j1 = j; }
            }
            for (int j = 0; j <= nc; j++) {
                if (used[j]) { u[row_of[j]] += delta; v[j] -= delta; }
                else minv[j] -= delta;
            }
            j0 = j1;
        } while (row_of[j0] != 0);
        do { int j1 = way[j0]; row_of[j0] = row_of[j1]; j0 = j1; } while (j0);
    }
    for (int j = 1; j <= nc; j++)
        if (row_of[j]) col_of[row_of[j] - 1] = j - 1;
    return FLEX_OK;
}
