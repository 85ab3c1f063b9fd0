/* blocks.c: the active coordinates split into blocks that M and K do not couple (docs/model.md:
 * the tangential and radial families of the reference arm, locked or decoupled parts of any
 * arm), so that each block is reduced and solved on its own. */
#include "model_impl.h"

#include <math.h>

/* A coupling smaller than COUPLE_TOL of the geometric mean of its two diagonal entries (and than
 * 1e-16 of the largest) is roundoff and joins no blocks; relative to the pair, so that very
 * stiff and very soft parts of one arm stay coupled. */
#define COUPLE_TOL 1e-13

/* Whether active coordinates a and b (indices into active[]) are coupled: squared
 * comparisons, no square root per pair. */
static int coupled(const flex_ws *ws, const int *active, const double *mref, const double *kref, double mfloor,
                   double kfloor, int a, int b)
{
    int n = ws->n, i = active[a], j = active[b];
    double mij = fabs(ws->mass[i + n * j]), kij = fabs(ws->stiff[i + n * j]), tol2 = COUPLE_TOL * COUPLE_TOL;
    if (!(mij > mfloor) && !(kij > kfloor)) return 0;   /* most pairs: structurally uncoupled */
    return (mij * mij > tol2 * (mref[a] * mref[b]) && mij > mfloor) || (kij * kij > tol2 * (kref[a] * kref[b]) && kij > kfloor);
}

void flex_split_blocks(flex_ws *ws)
{
    int n = ws->n;
    int active[FLEX_MAX_COORDS], queue[FLEX_MAX_COORDS], block[FLEX_MAX_COORDS];
    double mref[FLEX_MAX_COORDS], kref[FLEX_MAX_COORDS];   /* per active coordinate: |diagonal| */
    double mmax = 0, kmax = 0;
    ws->nactive = 0;
    for (int c = 0; c < n; c++) {
        double mc = fabs(ws->mass[c + n * c]), kc = fabs(ws->stiff[c + n * c]);   /* finite (eval checks) */
        if (mc > mmax) mmax = mc;
        if (kc > kmax) kmax = kc;
        if (ws->locked[c]) continue;
        mref[ws->nactive] = mc;
        kref[ws->nactive] = kc;
        block[ws->nactive] = -1;
        active[ws->nactive++] = c;
    }
    double mfloor = 1e-16 * mmax, kfloor = 1e-16 * kmax;
    /* connected components of the coupling graph, each grown from its lowest coordinate (so
     * blocks are numbered by their first coordinate); a coordinate already in a block is never
     * compared again */
    ws->nblocks = 0;
    for (int a = 0; a < ws->nactive; a++) {
        if (block[a] >= 0) continue;
        int k = ws->nblocks++, head = 0, tail = 0;
        block[a] = k;
        queue[tail++] = a;
        while (head < tail) {
            int x = queue[head++];
            for (int b = a + 1; b < ws->nactive; b++)
                if (block[b] < 0 && coupled(ws, active, mref, kref, mfloor, kfloor, x, b)) {
                    block[b] = k;
                    queue[tail++] = b;
                }
        }
    }
    /* block_coord grouped by block, in coordinate order within each */
    int count[FLEX_MAX_COORDS + 1] = { 0 };
    for (int a = 0; a < ws->nactive; a++) {
        ws->block_of[active[a]] = block[a];
        count[block[a] + 1]++;
    }
    for (int k = 0; k < ws->nblocks; k++) count[k + 1] += count[k];
    for (int k = 0; k <= ws->nblocks; k++) ws->block_start[k] = count[k];
    for (int a = 0; a < ws->nactive; a++) ws->block_coord[count[block[a]]++] = active[a];
}
