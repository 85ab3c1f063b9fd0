/* blocks.c: the active coordinates split into blocks that M and K do not couple (docs/model.md:
 * the tangential and radial families of the reference arm, locked or decoupled parts of any
 * arm), so that each block is reduced and solved on its own. */
#include "model_impl.h"

#include <math.h>

/* A coupling smaller than COUPLE_TOL of the geometric mean of its two diagonal entries (and than
 * 1e-16 of the largest) is roundoff and joins no blocks; relative to the pair, so that very
 * stiff and very soft parts of one arm stay coupled. */
#define COUPLE_TOL 1e-13

static int find_root(int *parent, int i)
{
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
}

void flex_split_blocks(flex_ws *ws)
{
    int n = ws->n;
    int parent[FLEX_MAX_COORDS], active[FLEX_MAX_COORDS];
    double mmax = 0, kmax = 0;
    ws->nactive = 0;
    for (int c = 0; c < n; c++) {
        if (!ws->locked[c]) active[ws->nactive++] = c;
        parent[c] = c;
        mmax = fmax(mmax, fabs(ws->mass[c + n * c]));
        kmax = fmax(kmax, fabs(ws->stiff[c + n * c]));
    }
    for (int a = 0; a < ws->nactive; a++)
        for (int b = 0; b < a; b++) {
            int i = active[a], j = active[b];
            double mij = fabs(ws->mass[i + n * j]), kij = fabs(ws->stiff[i + n * j]);
            if (mij == 0 && kij == 0) continue;   /* most pairs: structurally uncoupled */
            int ri = find_root(parent, i), rj = find_root(parent, j);
            if (ri == rj) continue;               /* joined already: no need to look closer */
            /* squared comparisons: no square root per pair */
            double mref2 = fabs(ws->mass[i + n * i] * ws->mass[j + n * j]);
            double kref2 = fabs(ws->stiff[i + n * i] * ws->stiff[j + n * j]);
            if ((mij * mij > COUPLE_TOL * COUPLE_TOL * mref2 && mij > 1e-16 * mmax)
                || (kij * kij > COUPLE_TOL * COUPLE_TOL * kref2 && kij > 1e-16 * kmax))
                parent[ri] = rj;
        }
    /* blocks numbered by their first coordinate; block_coord grouped, in coordinate order */
    ws->nblocks = 0;
    for (int a = 0; a < ws->nactive; a++) ws->block_of[active[a]] = -1;
    for (int a = 0; a < ws->nactive; a++) {
        int c = active[a], r = find_root(parent, c);
        if (ws->block_of[r] < 0) ws->block_of[r] = ws->nblocks++;
        ws->block_of[c] = ws->block_of[r];
    }
    int count[FLEX_MAX_COORDS + 1] = { 0 };
    for (int a = 0; a < ws->nactive; a++) count[ws->block_of[active[a]] + 1]++;
    for (int k = 0; k < ws->nblocks; k++) count[k + 1] += count[k];
    for (int k = 0; k <= ws->nblocks; k++) ws->block_start[k] = count[k];
    for (int a = 0; a < ws->nactive; a++) {
        int c = active[a];
        ws->block_coord[count[ws->block_of[c]]++] = c;
    }
}
