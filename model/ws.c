/* ws.c: the evaluation workspace: one table of the arrays an evaluation uses and their sizes
 * (in coordinates n and bodies nb), carved out of one allocation per element type, so that an
 * evaluation (the static solve under gravity included) never allocates; locks. */
#include "model_impl.h"

#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* Size of an array: nn n^2 + n1 n + b nb + bn nb n + c, plus the reduction's own scratch. */
typedef struct {
    size_t offset;       /* of the pointer member in flex_ws */
    int nn, n1, b, bn, c;
} ws_array;

#define ARR(member, nn, n1, b, bn, c) { offsetof(flex_ws, member), nn, n1, b, bn, c }
static const ws_array doubles[] = {
    ARR(u, 0, 3, 0, 0, 0), ARR(o, 0, 3, 0, 0, 0),
    ARR(bpos, 0, 0, 3, 0, 0), ARR(brot, 0, 0, 9, 0, 0),
    ARR(jv, 0, 0, 0, 3, 0), ARR(jw, 0, 0, 0, 3, 0),
    ARR(mass, 1, 0, 0, 0, 0), ARR(stiff, 1, 0, 0, 0, 0),
    ARR(lambda, 0, 1, 0, 0, 0), ARR(tshare, 0, 1, 0, 0, 0),
    ARR(lambda_sorted, 0, 1, 0, 0, 0), ARR(freq_sorted, 0, 1, 0, 0, 0), ARR(tshare_sorted, 0, 1, 0, 0, 0),
    ARR(shapes, 1, 0, 0, 0, 0),
    ARR(red_mass, 1, 0, 0, 0, 0), ARR(red_stiff, 1, 0, 0, 0, 0), ARR(red_map, 1, 0, 0, 0, 0),
    ARR(bm, 1, 0, 0, 0, 0), ARR(bk, 1, 0, 0, 0, 0), ARR(bvec, 1, 0, 0, 0, 0), ARR(bmap, 1, 0, 0, 0, 0),
    ARR(bma, 1, 0, 0, 0, 0), ARR(bkc, 1, 0, 0, 0, 0), ARR(blam, 0, 1, 0, 0, 0),
    ARR(dm, 1, 0, 0, 0, 0), ARR(dk, 1, 0, 0, 0, 0),
    ARR(qstat, 0, 1, 0, 0, 0), ARR(qwalk, 0, 1, 0, 0, 0), ARR(qnext, 0, 1, 0, 0, 0), ARR(qtrial, 0, 1, 0, 0, 0),
    ARR(sgrad, 0, 1, 0, 0, 0), ARR(sstep, 0, 1, 0, 0, 0), ARR(kel, 1, 0, 0, 0, 0), ARR(sfac, 1, 0, 0, 0, 0),
};
static const ws_array ints[] = {
    ARR(block_of, 0, 1, 0, 0, 0), ARR(block_start, 0, 1, 0, 0, 1), ARR(block_coord, 0, 1, 0, 0, 0),
    ARR(order, 0, 1, 0, 0, 0), ARR(bcls, 0, 1, 0, 0, 0), ARR(sfree, 0, 1, 0, 0, 0),
};
#undef ARR

static size_t array_size(const ws_array *a, size_t n, size_t nb)
{
    return (size_t)a->nn * n * n + (size_t)a->n1 * n + (size_t)a->b * nb + (size_t)a->bn * nb * n + (size_t)a->c;
}

flex_ws *flex_ws_new(const flex_arm *arm)
{
    if (!arm || arm->ncoords == 0) return NULL;
    flex_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    size_t n = (size_t)arm->ncoords, nb = (size_t)arm->nbodies, nd = 0, ni = 0;
    for (size_t i = 0; i < sizeof doubles / sizeof doubles[0]; i++) nd += array_size(&doubles[i], n, nb);
    for (size_t i = 0; i < sizeof ints / sizeof ints[0]; i++) ni += array_size(&ints[i], n, nb);
    size_t nsd = flex_reduce_doubles(arm->ncoords), nsi = flex_reduce_ints(arm->ncoords);
    double *d = calloc(nd + nsd, sizeof *d);
    int *iv = calloc(ni + nsi, sizeof *iv);
    char *locked = calloc(n, 1);
    flex_family *fam = calloc(2 * n, sizeof *fam);
    if (!d || !iv || !locked || !fam) {
        free(d); free(iv); free(locked); free(fam); free(ws);
        return NULL;
    }
    ws->arm = arm;
    ws->n = arm->ncoords;
    ws->nb = arm->nbodies;
    for (size_t i = 0; i < sizeof doubles / sizeof doubles[0]; i++) {
        *(double **)((char *)ws + doubles[i].offset) = d;
        d += array_size(&doubles[i], n, nb);
    }
    ws->scratch = d;
    for (size_t i = 0; i < sizeof ints / sizeof ints[0]; i++) {
        *(int **)((char *)ws + ints[i].offset) = iv;
        iv += array_size(&ints[i], n, nb);
    }
    ws->iscratch = iv;
    ws->locked = locked;
    ws->family = fam;
    ws->family_sorted = fam + n;
    return ws;
}

void flex_ws_free(flex_ws *ws)
{
    if (!ws) return;
    free(ws->u);          /* the first double array: the start of the allocation */
    free(ws->block_of);   /* the first int array */
    free(ws->locked);
    free(ws->family);
    free(ws);
}

const char *flex_ws_errmsg(const flex_ws *ws) { return ws ? ws->errmsg : ""; }
const flex_arm *flex_ws_arm(const flex_ws *ws) { return ws ? ws->arm : NULL; }
int flex_ws_ncoords(const flex_ws *ws) { return ws ? ws->n : 0; }

flex_status flex_ws_set_locks(flex_ws *ws, unsigned lock_mask)
{
    if (!ws) return FLEX_EINVAL;
    ws->errmsg[0] = '\0';
    int nj = ws->arm->njoints;
    if (nj < (int)(8 * sizeof lock_mask) && (lock_mask >> nj) != 0)
        return flex_fail(ws->errmsg, FLEX_ELOCK, "lock: the arm has %d joints", nj);
    ws->locks = lock_mask;   /* which coordinate that holds follows the gears' values: flex_eval */
    return FLEX_OK;
}
