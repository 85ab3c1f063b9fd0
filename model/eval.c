/* eval.c: the model at one configuration (model-notes sections 2, 3, 5, 8): exact Jacobians,
 * M and K, the split into blocks that do not couple, static condensation of the directions
 * without inertia (found numerically by pivoted Cholesky of M) and the reduced eigenproblem.
 * Everything works in a workspace allocated once, so an evaluation does not allocate. */
#include "arm_impl.h"

#include <lapacke.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Directions with less inertia than MASSLESS_TOL of the largest diagonal of M are massless.
 * Eigenvalues below RIGID_TOL of the largest in magnitude are rigid modes, reported as exact
 * zeros (computed rigid eigenvalues sit near 1e-16 relative; this leaves a 1e4 margin and still
 * resolves stiffness ranges of 1e10). A coupling smaller than COUPLE_TOL of the geometric mean
 * of its two diagonal entries (and than 1e-16 of the largest) is roundoff and joins no blocks;
 * relative to the pair, so that very stiff and very soft parts of one arm stay coupled. */
#define MASSLESS_TOL 1e-10
#define RIGID_TOL 1e-12
#define COUPLE_TOL 1e-13
#define CLASS_TOL 1e-9

enum { CLASS_T = 1, CLASS_R = 2, CLASS_MIXED = 3 };

struct flex_ws_s {
    const flex_arm *arm;
    int n, nb;                 /* coordinates, bodies */
    unsigned locks;
    double theta[FLEX_MAX_JOINTS];   /* configuration of the last evaluation */
    char *locked;              /* per coordinate: removed by a lock */
    char errmsg[FLEX_ERRLEN];

    /* kinematics at the configuration */
    double *u, *o;             /* per coordinate: world axis or direction (3), pivot point (3) */
    double *bpos, *brot;       /* per body: position (3), orientation (9) */
    int *bcoords;              /* per body: coordinates upstream of it (those that move it) */
    double *jv, *jw;           /* per body: 3 x n Jacobians */
    double normal[3];          /* normal of the arm's plane (second joint's axis) */
    double *mass, *stiff;      /* n x n */

    /* blocks of active coordinates */
    int nactive, nblocks;
    int *block_of, *block_start, *block_coord;   /* block_coord: coordinates grouped by block */

    /* results, in computation order; order[] sorts them */
    int nmodes;
    double *lambda, *lambda_sorted, *tshare;
    char *family;
    int *order;
    double *shapes;            /* n x nmodes, full coordinates, computation order */
    double *red_mass, *red_stiff, *red_map;      /* R x R, R x R, n x R (block diagonal) */
    int have_shapes;

    /* scratch for one block (at most n) */
    double *mu, *q, *kl, *kt, *tmp, *y, *kc, *kcc, *tl, *ev, *evals, *work;
    int *ord, *piv;
    lapack_int lwork;
};

static flex_status ws_fail(flex_ws *ws, flex_status st, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(ws->errmsg, sizeof ws->errmsg, fmt, ap);
    va_end(ap);
    return st;
}

const char *flex_ws_errmsg(const flex_ws *ws) { return ws ? ws->errmsg : "no workspace"; }

/* ---------------------------------------------------------------- lifecycle */

flex_ws *flex_ws_new(const flex_arm *arm)
{
    if (!arm || arm->ncoords == 0) return NULL;
    flex_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    int n = arm->ncoords, nb = arm->nbodies;
    size_t nn = (size_t)n * (size_t)n;
    ws->arm = arm;
    ws->n = n;
    ws->nb = nb;
    ws->lwork = 64 * (lapack_int)n + 64;
    /* one arena for all doubles: the per-call code only indexes into it */
    size_t nd = 6 * (size_t)n + 12 * (size_t)nb + 6 * (size_t)nb * (size_t)n + 2 * nn
                + 3 * (size_t)n + nn + 3 * nn            /* results */
                + 12 * nn + (size_t)ws->lwork;           /* scratch */
    double *d = calloc(nd, sizeof *d);
    int *iv = calloc(7 * (size_t)n + (size_t)nb + 2, sizeof *iv);
    char *fam = calloc(2 * (size_t)n + 1, 1);
    if (!d || !iv || !fam) { free(d); free(iv); free(fam); free(ws); return NULL; }
#define TAKE(p, cnt) (p = d, d += (cnt))
    TAKE(ws->u, 3 * (size_t)n); TAKE(ws->o, 3 * (size_t)n);
    TAKE(ws->bpos, 3 * (size_t)nb); TAKE(ws->brot, 9 * (size_t)nb);
    TAKE(ws->jv, 3 * (size_t)nb * (size_t)n); TAKE(ws->jw, 3 * (size_t)nb * (size_t)n);
    TAKE(ws->mass, nn); TAKE(ws->stiff, nn);
    TAKE(ws->lambda, (size_t)n); TAKE(ws->lambda_sorted, (size_t)n); TAKE(ws->tshare, (size_t)n);
    TAKE(ws->shapes, nn);
    TAKE(ws->red_mass, nn); TAKE(ws->red_stiff, nn); TAKE(ws->red_map, nn);
    TAKE(ws->mu, nn); TAKE(ws->q, nn); TAKE(ws->kl, nn); TAKE(ws->kt, nn); TAKE(ws->tmp, nn);
    TAKE(ws->y, nn); TAKE(ws->kc, nn); TAKE(ws->kcc, nn); TAKE(ws->tl, nn); TAKE(ws->ev, nn);
    TAKE(ws->evals, nn); TAKE(ws->work, nn + (size_t)ws->lwork);
#undef TAKE
    ws->block_of = iv; ws->block_start = iv + n; ws->block_coord = iv + 2 * n + 1;
    ws->order = iv + 3 * n + 1; ws->ord = iv + 4 * n + 1; ws->piv = iv + 5 * n + 1;
    ws->bcoords = iv + 7 * n + 2;
    ws->family = fam;
    ws->locked = fam + n;
    return ws;
}

void flex_ws_free(flex_ws *ws)
{
    if (!ws) return;
    free(ws->u);          /* start of the double arena */
    free(ws->block_of);   /* start of the int arena */
    free(ws->family);
    free(ws);
}

flex_status flex_ws_set_locks(flex_ws *ws, unsigned lock_mask)
{
    int nj = ws->arm->njoints;
    if (nj < (int)(8 * sizeof lock_mask) && (lock_mask >> nj) != 0)
        return ws_fail(ws, FLEX_ELOCK, "lock: the arm has %d joints", nj);
    ws->locks = lock_mask;
    memset(ws->locked, 0, (size_t)ws->n);
    for (int j = 0; j < nj; j++)
        if (lock_mask >> j & 1u) ws->locked[flex_arm_joint_input(ws->arm, j + 1)] = 1;
    return FLEX_OK;
}

/* ---------------------------------------------------------------- small dense helpers */

static void cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* c (m x n) = a^T (k x m, ld lda) b (k x n, ld ldb); the blocks here are at most a dozen wide,
 * where a loop beats a BLAS call. */
static void mul_tn(int m, int n, int k, const double *a, int lda, const double *b, int ldb,
                   double *c, int ldc)
{
    for (int j = 0; j < n; j++)
        for (int i = 0; i < m; i++) {
            double s = 0;
            for (int l = 0; l < k; l++) s += a[l + i * lda] * b[l + j * ldb];
            c[i + j * ldc] = s;
        }
}

/* c (m x n) = a (m x k) b (k x n). */
static void mul_nn(int m, int n, int k, const double *a, int lda, const double *b, int ldb,
                   double *c, int ldc)
{
    for (int j = 0; j < n; j++)
        for (int i = 0; i < m; i++) {
            double s = 0;
            for (int l = 0; l < k; l++) s += a[i + l * lda] * b[l + j * ldb];
            c[i + j * ldc] = s;
        }
}

static void rot_mul(const double a[9], const double b[9], double c[9])
{
    mul_nn(3, 3, 3, a, 3, b, 3, c, 3);
}

/* ---------------------------------------------------------------- kinematics and M, K */

/* Frames along the chain at zero deflection; per coordinate the axis (or direction) and pivot
 * in the base frame; per body position, orientation and the coordinates upstream of it. */
static void chain_frames(flex_ws *ws, const double *theta)
{
    const flex_arm *arm = ws->arm;
    double r[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 }, p[3] = { 0, 0, 0 }, rel[9], nr[9];
    for (int ei = 0; ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        switch (e->kind) {
        case EL_JOINT: {
            int c = e->coord;
            for (int k = 0; k < 3; k++) { ws->u[3 * c + k] = r[k + 3 * e->axis]; ws->o[3 * c + k] = p[k]; }
            if (e->geared) memcpy(&ws->u[3 * (c + 1)], &ws->u[3 * c], 3 * sizeof(double));
            double ang = theta[e->index] + flex_value_of(arm, e->field[JF_OFFSET]) * FLEX_DEG;
            flex_axis_rotation(e->axis, ang, rel);
            rot_mul(r, rel, nr);
            memcpy(r, nr, sizeof r);
            break;
        }
        case EL_ROTATE:
            flex_axis_rotation(e->axis, flex_value_of(arm, e->field[TF_ANGLE]) * FLEX_DEG, rel);
            rot_mul(r, rel, nr);
            memcpy(r, nr, sizeof r);
            break;
        case EL_RIGID:
            for (int k = 0; k < 3; k++)
                for (int f = 0; f < 3; f++) p[k] += r[k + 3 * f] * flex_value_of(arm, e->field[RF_X + f]);
            break;
        case EL_FLEX: {
            double len = flex_value_of(arm, e->field[FF_LENGTH]);
            for (int k = 0; k < 3; k++) p[k] += r[k] * len;
            for (int i = 0; i < 5; i++) {
                int c = e->coord + i;
                for (int k = 0; k < 3; k++) {
                    ws->u[3 * c + k] = r[k + 3 * arm->coord[c].axis];
                    ws->o[3 * c + k] = p[k];
                }
            }
            break;
        }
        case EL_BODY: {
            int b = e->index;
            memcpy(&ws->bpos[3 * b], p, sizeof p);
            memcpy(&ws->brot[9 * b], r, sizeof r);
            int nc = 0;
            while (nc < arm->ncoords && arm->coord[nc].elem < ei) nc++;
            ws->bcoords[b] = nc;
            break;
        }
        }
    }
    int j2 = arm->njoints > 1 ? 1 : 0;
    memcpy(ws->normal, &ws->u[3 * arm->elem[arm->joint_elem[j2]].coord], sizeof ws->normal);
}

static void body_jacobians(flex_ws *ws)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    for (int b = 0; b < ws->nb; b++) {
        double *jv = &ws->jv[3 * n * b], *jw = &ws->jw[3 * n * b];
        memset(jv, 0, 3 * (size_t)n * sizeof *jv);
        memset(jw, 0, 3 * (size_t)n * sizeof *jw);
        for (int c = 0; c < ws->bcoords[b]; c++) {
            const double *u = &ws->u[3 * c];
            switch (arm->coord[c].kind) {
            case CO_JOINT:
            case CO_ROT: {
                double lever[3];
                for (int k = 0; k < 3; k++) lever[k] = ws->bpos[3 * b + k] - ws->o[3 * c + k];
                cross(u, lever, &jv[3 * c]);
                memcpy(&jw[3 * c], u, 3 * sizeof *u);
                break;
            }
            case CO_TRANS:
                memcpy(&jv[3 * c], u, 3 * sizeof *u);
                break;
            case CO_ROTOR:
                break;
            }
        }
    }
}

/* M = sum rotor J e e^T + sum_b m Jv^T Jv + Jw^T (R I R^T) Jw (notes section 2). */
static void mass_matrix(const flex_ws *ws, double *mm)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    memset(mm, 0, (size_t)n * (size_t)n * sizeof *mm);
    for (int j = 0; j < arm->njoints; j++) {
        int c = flex_arm_joint_input(arm, j + 1);
        mm[c + n * c] += flex_value_of(arm, arm->elem[arm->joint_elem[j]].field[JF_INERTIA]);
    }
    for (int b = 0; b < ws->nb; b++) {
        const flex_elem *e = &arm->elem[arm->body_elem[b]];
        const double *jv = &ws->jv[3 * n * b], *jw = &ws->jw[3 * n * b];
        int nc = ws->bcoords[b];
        double m = flex_value_of(arm, e->field[BF_MASS]);
        double il[9], tmp[9], iw[9], lw[9];
        il[0] = flex_value_of(arm, e->field[BF_IXX]);
        il[4] = flex_value_of(arm, e->field[BF_IYY]);
        il[8] = flex_value_of(arm, e->field[BF_IZZ]);
        il[1] = il[3] = flex_value_of(arm, e->field[BF_IXY]);
        il[2] = il[6] = flex_value_of(arm, e->field[BF_IXZ]);
        il[5] = il[7] = flex_value_of(arm, e->field[BF_IYZ]);
        int rotary = 0;
        for (int k = 0; k < 9; k++) rotary |= il[k] != 0;
        if (rotary) {   /* inertia in the base frame: R I R^T */
            const double *r = &ws->brot[9 * b];
            mul_nn(3, 3, 3, r, 3, il, 3, tmp, 3);
            for (int i = 0; i < 3; i++)
                for (int k = 0; k < 3; k++)
                    iw[i + 3 * k] = tmp[i] * r[k] + tmp[i + 3] * r[k + 3] + tmp[i + 6] * r[k + 6];
        }
        for (int j = 0; j < nc; j++) {
            if (rotary) mul_nn(3, 1, 3, iw, 3, &jw[3 * j], 3, lw, 3);
            for (int i = 0; i <= j; i++) {
                double s = m * dot3(&jv[3 * i], &jv[3 * j]);
                if (rotary) s += dot3(&jw[3 * i], lw);
                mm[i + n * j] += s;
                if (i != j) mm[j + n * i] += s;
            }
        }
    }
}

/* K: cantilever blocks of each link with the notes' signs, gear springs, and the gravity
 * Hessian g d2(sum m z)/dq dq (notes section 8; transforms linear in each coordinate). */
static void stiffness_matrix(const flex_ws *ws, double *kk)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    memset(kk, 0, (size_t)n * (size_t)n * sizeof *kk);
    for (int ei = 0; ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        if (e->kind == EL_FLEX) {
            double len = flex_value_of(arm, e->field[FF_LENGTH]);
            double kby = flex_value_of(arm, e->field[FF_KBY]), kbz = flex_value_of(arm, e->field[FF_KBZ]);
            int vy = e->coord, vz = vy + 1, px = vy + 2, py = vy + 3, pz = vy + 4;
            kk[vy + n * vy] += 12 * kby;
            kk[pz + n * pz] += 4 * len * len * kby;
            kk[vy + n * pz] += -6 * len * kby;      /* phz = +dvy/dx */
            kk[pz + n * vy] += -6 * len * kby;
            kk[vz + n * vz] += 12 * kbz;
            kk[py + n * py] += 4 * len * len * kbz;
            kk[vz + n * py] += 6 * len * kbz;       /* phy = -dvz/dx */
            kk[py + n * vz] += 6 * len * kbz;
            kk[px + n * px] += flex_value_of(arm, e->field[FF_KT]);
        } else if (e->kind == EL_JOINT && e->geared) {
            double kg = flex_value_of(arm, e->field[JF_GEAR]);
            int l = e->coord, r = l + 1;
            kk[l + n * l] += kg;
            kk[r + n * r] += kg;
            kk[l + n * r] -= kg;
            kk[r + n * l] -= kg;
        }
    }
    double g = flex_value_of(arm, arm->gravity);
    if (g == 0) return;
    for (int b = 0; b < ws->nb; b++) {
        double m = flex_value_of(arm, arm->elem[arm->body_elem[b]].field[BF_MASS]);
        const double *jv = &ws->jv[3 * n * b];
        if (m == 0) continue;
        for (int i = 0; i < ws->bcoords[b]; i++) {
            flex_coord_kind ki = arm->coord[i].kind;
            if (ki != CO_JOINT && ki != CO_ROT) continue;   /* a translation has no 2nd derivative */
            const double *a = &ws->u[3 * i];
            for (int j = i; j < ws->bcoords[b]; j++) {
                /* d/dq_i of column j: a_i x Jv_j when i acts on j (upstream element, or the
                 * same joint twice); coordinates of one flexible transform do not act on each
                 * other (it is linear in them) */
                int same = arm->coord[j].elem == arm->coord[i].elem;
                if (same && (ki != CO_JOINT || j != i)) continue;
                double h = a[0] * jv[3 * j + 1] - a[1] * jv[3 * j];   /* z of a x Jv_j */
                kk[i + n * j] += g * m * h;
                if (i != j) kk[j + n * i] += g * m * h;
            }
        }
    }
}

/* ---------------------------------------------------------------- blocks */

static int find_root(int *parent, int i)
{
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
}

/* Group the active coordinates into blocks that M and K do not couple (the tangential and
 * radial families of the reference arm, locked or decoupled parts of any arm). */
static void split_blocks(flex_ws *ws)
{
    int n = ws->n;
    int *parent = ws->ord, *active = ws->piv;   /* scratch until reduction */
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

/* Family class of a coordinate: a rotation about an in-plane axis or a translation along the
 * normal moves the arm out of its plane (tangential). */
static int coord_class(const flex_ws *ws, int c)
{
    double d = fabs(dot3(&ws->u[3 * c], ws->normal));
    int trans = ws->arm->coord[c].kind == CO_TRANS;
    if (d < CLASS_TOL) return trans ? CLASS_R : CLASS_T;
    if (d > 1 - CLASS_TOL) return trans ? CLASS_T : CLASS_R;
    return CLASS_MIXED;
}

/* Tangential share of the kinetic energy of a full-coordinate shape. */
static double tangential_share(const flex_ws *ws, const double *phi)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    double et = 0, er = 0;
    const double *nv = ws->normal;
    for (int j = 0; j < arm->njoints; j++) {
        int c = flex_arm_joint_input(arm, j + 1);
        double e = flex_value_of(arm, arm->elem[arm->joint_elem[j]].field[JF_INERTIA]) * phi[c] * phi[c];
        if (coord_class(ws, c) == CLASS_R) er += e; else et += e;
    }
    for (int b = 0; b < ws->nb; b++) {
        const flex_elem *e = &arm->elem[arm->body_elem[b]];
        double m = flex_value_of(arm, e->field[BF_MASS]), v[3] = { 0, 0, 0 }, w[3] = { 0, 0, 0 };
        for (int c = 0; c < ws->bcoords[b]; c++)
            for (int k = 0; k < 3; k++) {
                v[k] += ws->jv[3 * n * b + 3 * c + k] * phi[c];
                w[k] += ws->jw[3 * n * b + 3 * c + k] * phi[c];
            }
        double vn = dot3(v, nv), wn = dot3(w, nv), vv = dot3(v, v), ww = dot3(w, w);
        double ibar = flex_value_of(arm, e->field[BF_IXX]) + flex_value_of(arm, e->field[BF_IYY])
                      + flex_value_of(arm, e->field[BF_IZZ]);   /* scale for rotations */
        et += m * vn * vn + ibar / 3 * (ww - wn * wn);
        er += m * (vv - vn * vn) + ibar / 3 * wn * wn;
    }
    return et + er > 0 ? et / (et + er) : 0.5;
}

/* ---------------------------------------------------------------- reduction and modes */

static flex_status lapack_check(flex_ws *ws, lapack_int info, const char *routine)
{
    if (info == 0) return FLEX_OK;
    return ws_fail(ws, FLEX_ELAPACK, "%s failed (info %d)", routine, (int)info);
}

/* Y = Kcc^+ Kca (nc x r): Cholesky when Kcc is positive definite (the usual case), otherwise
 * a pseudo-inverse from its eigen-decomposition (a massless mechanism, or gravity). */
static flex_status solve_condensed(flex_ws *ws, double *kcc, int nc, double *y, int r)
{
    double *f = ws->tmp;
    memcpy(f, kcc, (size_t)nc * (size_t)nc * sizeof *f);
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', nc, f, nc) == 0)
        return lapack_check(ws, LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', nc, r, f, nc, y, nc), "dpotrs");
    memcpy(f, kcc, (size_t)nc * (size_t)nc * sizeof *f);
    double *d = ws->evals;
    flex_status st = lapack_check(ws, LAPACKE_dsyev_work(LAPACK_COL_MAJOR, 'V', 'L', nc, f, nc, d,
                                                         ws->work, ws->lwork), "dsyev (condensation)");
    if (st) return st;
    double dmax = 0;
    for (int i = 0; i < nc; i++) dmax = fmax(dmax, fabs(d[i]));
    double *vy = ws->ev;   /* V^T y, scaled by D^+ */
    mul_tn(nc, r, nc, f, nc, y, nc, vy, nc);
    for (int j = 0; j < r; j++)
        for (int i = 0; i < nc; i++)
            vy[i + nc * j] = fabs(d[i]) > 1e-12 * dmax ? vy[i + nc * j] / d[i] : 0;
    mul_nn(nc, r, nc, f, nc, vy, nc, y, nc);
    return FLEX_OK;
}

/* Reduce block k and solve its eigenproblem; appends its modes to the results. */
static flex_status reduce_block(flex_ws *ws, int k, double mtol, unsigned want, int *red_off)
{
    int n = ws->n;
    const int *cs = &ws->block_coord[ws->block_start[k]];
    int nbk = ws->block_start[k + 1] - ws->block_start[k];
    int *ord = ws->ord, nu = 0, nz = 0;
    /* massive coordinates first (U), structurally massless (Z) at the end */
    for (int i = 0; i < nbk; i++)
        if (ws->mass[cs[i] + n * cs[i]] > mtol) ord[nu++] = cs[i];
    for (int i = 0; i < nbk; i++)
        if (!(ws->mass[cs[i] + n * cs[i]] > mtol)) ord[nu + nz++] = cs[i];
    if (nu == 0) return FLEX_OK;

    /* pivoted Cholesky of M_UU: rank r, pivots reorder U into kept (A) and dependent (B) */
    double *mu = ws->mu;
    for (int j = 0; j < nu; j++)
        for (int i = 0; i < nu; i++) mu[i + nu * j] = ws->mass[ord[i] + n * ord[j]];
    lapack_int rank = 0, *piv = (lapack_int *)ws->piv;
    lapack_int info = LAPACKE_dpstrf_work(LAPACK_COL_MAJOR, 'L', nu, mu, nu, piv, &rank, mtol, ws->work);
    if (info < 0) return lapack_check(ws, info, "dpstrf");
    int r = (int)rank, nbb = nu - r, nc = nu - r + nz;
    int perm[FLEX_MAX_COORDS];
    for (int i = 0; i < nu; i++) perm[i] = ord[piv[i] - 1];
    memcpy(ord, perm, (size_t)nu * sizeof *ord);
    /* from here ord = [A (r) | B | Z], and mu holds L11 (r x r) and L21 below it */

    /* the class of the kept coordinates decides the family unless they mix */
    int cls = 0;
    for (int i = 0; i < r; i++) cls |= coord_class(ws, ord[i]);
    int need_vectors = (want & FLEX_WANT_SHAPES) || cls == CLASS_MIXED;

    /* Q = [I -X 0; 0 I 0; 0 0 I] with X = L11^-T L21^T: q = Q [a; c] makes M block-diagonal
     * with c carrying no inertia (the paper's substitutions, eqs 20 and 23, in general). Q itself
     * is needed only for the map to full coordinates, i.e. when shapes are */
    double *q = ws->q;
    if (need_vectors) {
        memset(q, 0, (size_t)nbk * (size_t)nbk * sizeof *q);
        for (int i = 0; i < nbk; i++) q[i + nbk * i] = 1;
    }
    double *x = ws->tmp;   /* X stays here until Kt is formed */
    if (nbb > 0) {
        for (int j = 0; j < nbb; j++)
            for (int i = 0; i < r; i++) x[i + r * j] = mu[(r + j) + nu * i];
        flex_status st = lapack_check(ws, LAPACKE_dtrtrs_work(LAPACK_COL_MAJOR, 'L', 'T', 'N', r, nbb,
                                                              mu, nu, x, r), "dtrtrs");
        if (st) return st;
        for (int j = 0; need_vectors && j < nbb; j++)
            for (int i = 0; i < r; i++) q[i + nbk * (r + j)] = -x[i + r * j];
    }
    /* Kt = Q^T K_loc Q, using Q's shape: only the B columns and rows change */
    double *kt = ws->kt;
    for (int j = 0; j < nbk; j++)
        for (int i = 0; i < nbk; i++) kt[i + nbk * j] = ws->stiff[ord[i] + n * ord[j]];
    for (int b = 0; b < nbb; b++)          /* columns: K[:,B] - K[:,A] X */
        for (int i = 0; i < nbk; i++) {
            double s = 0;
            for (int l = 0; l < r; l++) s += kt[i + nbk * l] * x[l + r * b];
            kt[i + nbk * (r + b)] -= s;
        }
    for (int j = 0; j < nbk; j++)          /* rows: (KQ)[B,:] - X^T (KQ)[A,:] */
        for (int b = 0; b < nbb; b++) {
            double s = 0;
            for (int l = 0; l < r; l++) s += x[l + r * b] * kt[l + nbk * j];
            kt[(r + b) + nbk * j] -= s;
        }

    /* condense c: Kc = Kaa - Kac Kcc^+ Kca, map T = Q [I; -Kcc^+ Kca] */
    double *kc = ws->kc, *y = ws->y, *tl = ws->tl;
    for (int j = 0; j < r; j++)
        for (int i = 0; i < r; i++) kc[i + r * j] = kt[i + nbk * j];
    for (int j = 0; j < r; j++)
        for (int i = 0; i < nc; i++) y[i + nc * j] = kt[(r + i) + nbk * j];
    if (nc > 0) {
        double *kcc = ws->kcc;
        for (int j = 0; j < nc; j++)
            for (int i = 0; i < nc; i++) kcc[i + nc * j] = kt[(r + i) + nbk * (r + j)];
        flex_status st = solve_condensed(ws, kcc, nc, y, r);
        if (st) return st;
        for (int j = 0; j < r; j++)
            for (int i = 0; i < r; i++) {
                double s = 0;
                for (int l = 0; l < nc; l++) s += kt[i + nbk * (r + l)] * y[l + nc * j];
                kc[i + r * j] -= s;
            }
    }
    if (need_vectors)
        for (int j = 0; j < r; j++)
            for (int i = 0; i < nbk; i++) {
                double s = q[i + nbk * j];
                for (int l = 0; l < nc; l++) s -= q[i + nbk * (r + l)] * y[l + nc * j];
                tl[i + nbk * j] = s;
            }

    if (want & FLEX_WANT_SHAPES) {   /* reduced model, block diagonal */
        int off = *red_off;
        for (int j = 0; j < r; j++) {
            for (int i = 0; i < r; i++) {
                ws->red_stiff[(off + i) + n * (off + j)] = kc[i + r * j];
                ws->red_mass[(off + i) + n * (off + j)] = ws->mass[ord[i] + n * ord[j]];
            }
            for (int i = 0; i < nbk; i++) ws->red_map[ord[i] + n * (off + j)] = tl[i + nbk * j];
        }
        *red_off = off + r;
    }

    /* Kc a = lambda L11 L11^T a  ->  standard form with L11 from the pivoted Cholesky */
    double *ev = ws->ev, *w = ws->evals;
    memcpy(ev, kc, (size_t)r * (size_t)r * sizeof *ev);
    flex_status st = lapack_check(ws, LAPACKE_dsygst_work(LAPACK_COL_MAJOR, 1, 'L', r, ev, r, mu, nu), "dsygst");
    if (st) return st;
    st = lapack_check(ws, LAPACKE_dsyev_work(LAPACK_COL_MAJOR, need_vectors ? 'V' : 'N', 'L', r, ev, r,
                                             w, ws->work, ws->lwork), "dsyev");
    if (st) return st;
    if (need_vectors) {   /* a = L11^-T y: mass-normalized */
        st = lapack_check(ws, LAPACKE_dtrtrs_work(LAPACK_COL_MAJOR, 'L', 'T', 'N', r, r, mu, nu, ev, r), "dtrtrs");
        if (st) return st;
    }
    for (int m = 0; m < r; m++) {
        int idx = ws->nmodes++;
        ws->lambda[idx] = w[m];
        if (need_vectors) {
            double *phi = &ws->shapes[(size_t)n * (size_t)idx];
            memset(phi, 0, (size_t)n * sizeof *phi);
            for (int i = 0; i < nbk; i++) {
                double s = 0;
                for (int l = 0; l < r; l++) s += tl[i + nbk * l] * ev[l + r * m];
                phi[ord[i]] = s;
            }
        }
        if (cls == CLASS_MIXED)
            ws->tshare[idx] = tangential_share(ws, &ws->shapes[(size_t)n * (size_t)idx]);
        else
            ws->tshare[idx] = cls == CLASS_T ? 1.0 : 0.0;
        ws->family[idx] = ws->tshare[idx] >= 0.5 ? FLEX_FAM_T : FLEX_FAM_R;
    }
    return FLEX_OK;
}

flex_status flex_eval(flex_ws *ws, const double *theta, unsigned want)
{
    if (!ws || !theta) return FLEX_EINVAL;
    const flex_arm *arm = ws->arm;
    for (int j = 0; j < arm->njoints; j++)
        if (!isfinite(theta[j])) return ws_fail(ws, FLEX_EVALUE, "joint %d angle is not finite", j + 1);
    memcpy(ws->theta, theta, (size_t)arm->njoints * sizeof *theta);
    chain_frames(ws, theta);
    body_jacobians(ws);
    mass_matrix(ws, ws->mass);
    stiffness_matrix(ws, ws->stiff);
    /* values are bounded at 1e50, so M and K are finite; a second line of defence on the
     * diagonals, which an infinite Jacobian or stiffness would reach first (kept cheap) */
    for (int i = 0; i < ws->n; i++)
        if (!isfinite(ws->mass[i + ws->n * i]) || !isfinite(ws->stiff[i + ws->n * i]))
            return ws_fail(ws, FLEX_EVALUE, "M or K is not finite: parameter values too large together");
    split_blocks(ws);

    int n = ws->n;
    double mmax = 0;
    for (int a = 0; a < ws->nactive; a++) {
        int c = ws->block_coord[a];
        mmax = fmax(mmax, ws->mass[c + n * c]);
    }
    ws->nmodes = 0;
    ws->have_shapes = 0;
    int red_off = 0;
    if (want & FLEX_WANT_SHAPES) {
        size_t nn = (size_t)n * (size_t)n;
        memset(ws->red_mass, 0, nn * sizeof(double));
        memset(ws->red_stiff, 0, nn * sizeof(double));
        memset(ws->red_map, 0, nn * sizeof(double));
    }
    for (int k = 0; k < ws->nblocks; k++) {
        flex_status st = reduce_block(ws, k, MASSLESS_TOL * mmax, want, &red_off);
        if (st) { ws->nmodes = 0; return st; }
    }
    /* rigid modes exactly zero; ascending order (insertion sort: a few dozen at most) */
    /* the scale for "rigid": the largest eigenvalue, or the matrices' own stiffness-to-inertia
     * scale when every eigenvalue is tiny (a mechanism, where roundoff is all that is left) */
    double lmax = 0, kmax = 0;
    for (int m = 0; m < ws->nmodes; m++) lmax = fmax(lmax, fabs(ws->lambda[m]));
    for (int a = 0; a < ws->nactive; a++) {
        int c = ws->block_coord[a];
        kmax = fmax(kmax, fabs(ws->stiff[c + n * c]));
    }
    if (mmax > 0) lmax = fmax(lmax, kmax / mmax);
    for (int m = 0; m < ws->nmodes; m++) {
        if (!isfinite(ws->lambda[m])) { ws->nmodes = 0; return ws_fail(ws, FLEX_ELAPACK, "eigenvalue not finite"); }
        if (fabs(ws->lambda[m]) <= RIGID_TOL * lmax) ws->lambda[m] = 0;
    }
    for (int m = 0; m < ws->nmodes; m++) {
        int i = m;
        while (i > 0 && ws->lambda[ws->order[i - 1]] > ws->lambda[m]) { ws->order[i] = ws->order[i - 1]; i--; }
        ws->order[i] = m;
    }
    for (int m = 0; m < ws->nmodes; m++) ws->lambda_sorted[m] = ws->lambda[ws->order[m]];
    ws->have_shapes = (want & FLEX_WANT_SHAPES) != 0;
    if (ws->have_shapes)   /* blocks were stored with stride n: compact to nmodes (in place) */
        for (int j = 0; j < red_off; j++)
            for (int i = 0; i < red_off; i++) {
                ws->red_mass[i + red_off * j] = ws->red_mass[i + n * j];
                ws->red_stiff[i + red_off * j] = ws->red_stiff[i + n * j];
            }
    return FLEX_OK;
}

/* ---------------------------------------------------------------- sensitivities */

flex_status flex_eigen_sensitivity(flex_ws *ws, flex_arm *arm, int param, double *dlambda)
{
    if (!ws || arm != ws->arm || param < 0 || param >= arm->nparams || !dlambda)
        return FLEX_EINVAL;
    if (!ws->have_shapes) return ws_fail(ws, FLEX_EINVAL, "sensitivities need an evaluation with shapes");
    int n = ws->n;
    size_t nn = (size_t)n * (size_t)n;
    double *dm = ws->q, *dk = ws->kt, *mp = ws->kl, *kp = ws->tmp;   /* free after the eval */
    double p0 = arm->param_value[param], h = 1e-6 * fmax(fabs(p0), 1e-3);
    /* a parameter that moves no frame (stiffness, mass, inertia, gravity) leaves the
     * Jacobians as they are: only M and K are assembled again */
    int geometric = 0;
    for (int ei = 0; ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        int lo = -1, hi = -1;   /* the geometric field slots of this element */
        if (e->kind == EL_JOINT) lo = hi = JF_OFFSET;
        else if (e->kind == EL_RIGID) lo = RF_X, hi = RF_Z;
        else if (e->kind == EL_ROTATE) lo = hi = TF_ANGLE;
        else if (e->kind == EL_FLEX) lo = hi = FF_LENGTH;
        for (int f = lo; f >= 0 && f <= hi; f++) geometric |= e->field[f].param == param;
    }
    /* central difference of the assembly (no eigensolves): exact for linear parameters */
    for (int side = 0; side < 2; side++) {
        arm->param_value[param] = side ? p0 - h : p0 + h;
        if (geometric) {
            chain_frames(ws, ws->theta);
            body_jacobians(ws);
        }
        mass_matrix(ws, side ? dm : mp);
        stiffness_matrix(ws, side ? dk : kp);
    }
    arm->param_value[param] = p0;
    for (size_t i = 0; i < nn; i++) {
        dm[i] = (mp[i] - dm[i]) / (2 * h);
        dk[i] = (kp[i] - dk[i]) / (2 * h);
    }
    if (geometric) {   /* the workspace describes the evaluation again */
        chain_frames(ws, ws->theta);
        body_jacobians(ws);
    }
    for (int m = 0; m < ws->nmodes; m++) {
        double lam = ws->lambda_sorted[m];
        const double *phi = flex_mode_shape(ws, m);
        double s = 0;
        if (lam != 0)
            for (int j = 0; j < n; j++) {
                if (phi[j] == 0) continue;
                double col = 0;
                for (int i = 0; i < n; i++) col += (dk[i + n * j] - lam * dm[i + n * j]) * phi[i];
                s += col * phi[j];
            }
        dlambda[m] = s;
    }
    return FLEX_OK;
}

/* ---------------------------------------------------------------- results */

int flex_nmodes(const flex_ws *ws) { return ws->nmodes; }
const double *flex_eigenvalues(const flex_ws *ws) { return ws->lambda_sorted; }

double flex_freq(const flex_ws *ws, int mode)
{
    if (mode < 0 || mode >= ws->nmodes) return 0;
    double l = ws->lambda_sorted[mode];
    return l >= 0 ? sqrt(l) : -sqrt(-l);
}

flex_family flex_mode_family(const flex_ws *ws, int mode)
{
    return mode >= 0 && mode < ws->nmodes ? (flex_family)ws->family[ws->order[mode]] : FLEX_FAM_T;
}

double flex_mode_tshare(const flex_ws *ws, int mode)
{
    return mode >= 0 && mode < ws->nmodes ? ws->tshare[ws->order[mode]] : 0;
}

const double *flex_mode_shape(const flex_ws *ws, int mode)
{
    if (!ws->have_shapes || mode < 0 || mode >= ws->nmodes) return NULL;
    return &ws->shapes[(size_t)ws->n * (size_t)ws->order[mode]];
}

const double *flex_mass_matrix(const flex_ws *ws) { return ws->mass; }
const double *flex_stiffness_matrix(const flex_ws *ws) { return ws->stiff; }
const double *flex_reduced_mass(const flex_ws *ws) { return ws->have_shapes ? ws->red_mass : NULL; }
const double *flex_reduced_stiffness(const flex_ws *ws) { return ws->have_shapes ? ws->red_stiff : NULL; }
const double *flex_reduction_map(const flex_ws *ws) { return ws->have_shapes ? ws->red_map : NULL; }

int flex_ws_ncoords(const flex_ws *ws) { return ws->n; }

void flex_plane_normal(const flex_ws *ws, double normal[3]) { memcpy(normal, ws->normal, sizeof ws->normal); }

flex_status flex_body_frame(const flex_ws *ws, int b, double pos[3], double rot[9])
{
    if (b < 0 || b >= ws->nb) return FLEX_EINVAL;
    if (pos) memcpy(pos, &ws->bpos[3 * b], 3 * sizeof *pos);
    if (rot) memcpy(rot, &ws->brot[9 * b], 9 * sizeof *rot);
    return FLEX_OK;
}

flex_status flex_body_jacobian(const flex_ws *ws, int b, double *jv, double *jw)
{
    if (b < 0 || b >= ws->nb) return FLEX_EINVAL;
    size_t cnt = 3 * (size_t)ws->n;
    if (jv) memcpy(jv, &ws->jv[cnt * (size_t)b], cnt * sizeof *jv);
    if (jw) memcpy(jw, &ws->jw[cnt * (size_t)b], cnt * sizeof *jw);
    return FLEX_OK;
}
