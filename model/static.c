/* static.c: the static equilibrium under gravity (docs/model.md, "Gravity"): the potential
 * V = 1/2 q^T Kel q + g sum_b m_b z_b(q) with exact rotations of the link ends, its gradient and
 * Hessian in closed form, and Newton's method from the undeflected pose with the rotors held,
 * continued in g when a direct solve fails; a loss of stability on the way is a buckled arm. */
#include "model_impl.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

/* Newton stops when the step is below STEP_TOL of the deflection (plus 1): convergence is
 * quadratic, so the error left is of order STEP_TOL^2, far below roundoff. Steps below
 * SEARCH_FROM need no line search (V changes by far more than its roundoff there, but the
 * full step is right anyway). A continuation step below MIN_STEP of the load gives up. */
#define STEP_TOL 1e-10
#define SEARCH_FROM 1e-6
#define MIN_STEP (1.0 / 4096)
enum { MAX_NEWTON = 60, MAX_HALVINGS = 40 };

typedef enum { NEWTON_OK, NEWTON_NOT_PD, NEWTON_FAILED } newton_result;

static void cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* z of a x b: the vertical part of a rotation's effect */
static double cross_z(const double a[3], const double b[3]) { return a[0] * b[1] - a[1] * b[0]; }

/* The world vectors d(w_k)/dphi_l (9 of them, [3 (k + 3 l)]) of a link end turned by
 * expm([phi]x) in the frame whose y and z axes are uy and uz, w_k = rf J e_k its rotations'
 * world axes: the derivative of J = I + b [phi]x + c [phi]x^2 (chain.c), turned into the world.
 * With them, d^2 p / dphi_k dphi_l = dw_kl x r + w_k x (w_l x r) for a point at r from the end. */
static void end_rotation_axes_derivative(const double phi[3], const double uy[3], const double uz[3], double dw[27])
{
    double th = sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]), a, b, c, db, dc, ux[3];
    flex_rotvec_coefficients(th, &a, &b, &c, &db, &dc);
    cross(uy, uz, ux);     /* the frame: x = y x z */
    for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++) {
            double ek[3] = { 0, 0, 0 }, el[3] = { 0, 0, 0 }, pk[3], ppk[3], lk[3], lpk[3], plk[3], d[3];
            ek[k] = el[l] = 1;
            cross(phi, ek, pk);    /* phi x e_k */
            cross(phi, pk, ppk);   /* phi x (phi x e_k) */
            cross(el, ek, lk);     /* e_l x e_k */
            cross(el, pk, lpk);    /* e_l x (phi x e_k) */
            cross(phi, lk, plk);   /* phi x (e_l x e_k) */
            for (int i = 0; i < 3; i++)
                d[i] = db * phi[l] * pk[i] + b * lk[i] + dc * phi[l] * ppk[i] + c * (lpk[i] + plk[i]);
            for (int i = 0; i < 3; i++) dw[i + 3 * (k + 3 * l)] = ux[i] * d[0] + uy[i] * d[1] + uz[i] * d[2];
        }
}

void flex_gravity_derivatives(const flex_ws *ws, const double *pv, double g, double *grad, double *hess)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n, nlinks = 0, link_of[FLEX_MAX_ELEMS];
    double dw[FLEX_MAX_COORDS / 5][27];   /* per link end, once for all bodies */
    for (int ei = 0; hess && ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        if (e->kind != EL_FLEX) continue;
        link_of[ei] = nlinks;
        end_rotation_axes_derivative(&ws->qwalk[e->coord + 2], &ws->u[3 * e->coord], &ws->u[3 * (e->coord + 1)],
                                     dw[nlinks++]);
    }
    for (int b = 0; b < ws->nb; b++) {
        double gm = g * flex_value_of(pv, arm->elem[arm->body_elem[b]].field[BF_MASS]);
        const double *jv = &ws->jv[3 * n * b], *p = &ws->bpos[3 * b];
        int nc = arm->body_ncoords[b];
        if (gm == 0) continue;
        for (int i = 0; grad && i < nc; i++) grad[i] += gm * jv[3 * i + 2];
        for (int i = 0; hess && i < nc; i++) {
            const flex_coord *ci = &arm->coord[i];
            if (ci->kind == CO_ROTOR || ci->kind == CO_TRANS) continue;   /* no second derivative */
            const double *ui = &ws->u[3 * i];
            for (int j = i; j < nc; j++) {
                const flex_coord *cj = &arm->coord[j];
                double h;
                if (cj->kind == CO_ROTOR) continue;
                if (cj->elem != ci->elem) {
                    /* i upstream of j turns everything j moves: d Jv_j / dq_i = u_i x Jv_j */
                    h = cross_z(ui, &jv[3 * j]);
                } else if (ci->kind == CO_JOINT) {   /* the same joint twice */
                    h = cross_z(ui, &jv[3 * i]);
                } else if (cj->kind == CO_ROT) {     /* two rotations of one link end */
                    double r[3], wlr[3];
                    for (int k = 0; k < 3; k++) r[k] = p[k] - ws->o[3 * i + k];
                    cross(&ws->u[3 * j], r, wlr);
                    h = cross_z(&dw[link_of[ci->elem]][3 * (ci->axis + 3 * cj->axis)], r) + cross_z(ui, wlr);
                } else {
                    continue;
                }
                hess[i + n * j] += gm * h;
                if (i != j) hess[j + n * i] += gm * h;
            }
        }
    }
}

void flex_static_coords(flex_ws *ws, const double *pv)
{
    const flex_arm *arm = ws->arm;
    ws->nsfree = 0;
    for (int c = 0; c < ws->n; c++) {
        const flex_coord *co = &arm->coord[c];
        int free_link = co->kind == CO_JOINT && arm->elem[co->elem].geared && !flex_gear_rigid(pv, &arm->elem[co->elem]);
        if (co->kind == CO_TRANS || co->kind == CO_ROT || free_link) ws->sfree[ws->nsfree++] = c;
    }
}

int flex_static_factor(flex_ws *ws, const double *a)
{
    int n = ws->n, ns = ws->nsfree;
    if (ns == 0) return 0;   /* nothing free: every coordinate held */
    for (int j = 0; j < ns; j++)
        for (int i = 0; i < ns; i++) ws->sfac[i + ns * j] = a[ws->sfree[i] + n * ws->sfree[j]];
    return LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', ns, ws->sfac, ns) != 0;
}

void flex_static_solve_factored(const flex_ws *ws, double *x)
{
    int ns = ws->nsfree;
    if (ns > 0) LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', ns, 1, ws->sfac, ns, x, ns);
}

/* V at q (free coordinates only nonzero): the elastic energy and gravity's, from the bodies'
 * heights alone (no axes needed). */
static double potential(flex_ws *ws, const double *pv, double g, const double *q)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n, ns = ws->nsfree;
    double e = 0;
    for (int j = 0; j < ns; j++) {
        int cj = ws->sfree[j];
        double s = 0;
        for (int i = 0; i < ns; i++) s += ws->kel[ws->sfree[i] + n * cj] * q[ws->sfree[i]];
        e += 0.5 * s * q[cj];
    }
    flex_chain_walk(arm, pv, ws->theta, q, NULL, NULL, ws->bpos, NULL);
    for (int b = 0; b < ws->nb; b++) e += g * flex_value_of(pv, arm->elem[arm->body_elem[b]].field[BF_MASS]) * ws->bpos[3 * b + 2];
    return e;
}

/* Newton's method for grad V = 0 over the free coordinates from q (in place) under gravity g,
 * with a backtracking line search on V while the steps are large. NEWTON_NOT_PD when the free
 * block of the Hessian is not positive definite at an iterate. */
static newton_result newton(flex_ws *ws, const double *pv, double g, double *q)
{
    int n = ws->n, ns = ws->nsfree;
    double *grad = ws->sgrad, *step = ws->sstep, *hess = ws->stiff;
    for (int it = 0; it < MAX_NEWTON; it++) {
        memcpy(ws->qwalk, q, (size_t)n * sizeof *q);
        flex_walk(ws, pv);
        memcpy(hess, ws->kel, (size_t)n * (size_t)n * sizeof *hess);
        for (int i = 0; i < n; i++) {
            double s = 0;
            for (int k = 0; k < ns; k++) s += ws->kel[i + n * ws->sfree[k]] * q[ws->sfree[k]];
            grad[i] = s;
        }
        flex_gravity_derivatives(ws, pv, g, grad, hess);
        if (flex_static_factor(ws, hess)) return NEWTON_NOT_PD;
        double slope = 0, smax = 0, qmax = 0;
        for (int k = 0; k < ns; k++) step[k] = -grad[ws->sfree[k]];
        flex_static_solve_factored(ws, step);
        for (int k = 0; k < ns; k++) {
            slope += grad[ws->sfree[k]] * step[k];
            smax = fmax(smax, fabs(step[k]));
            qmax = fmax(qmax, fabs(q[ws->sfree[k]]));
        }
        if (!isfinite(smax)) return NEWTON_FAILED;
        double alpha = 1;
        if (smax > SEARCH_FROM * (1 + qmax)) {   /* far from the solution: V must go down */
            double v0 = potential(ws, pv, g, q);
            int h = 0;
            for (;; h++) {
                memcpy(ws->qtrial, q, (size_t)n * sizeof *q);
                for (int k = 0; k < ns; k++) ws->qtrial[ws->sfree[k]] += alpha * step[k];
                if (potential(ws, pv, g, ws->qtrial) <= v0 + 1e-4 * alpha * slope) break;
                if (h == MAX_HALVINGS) return NEWTON_FAILED;
                alpha /= 2;
            }
        }
        for (int k = 0; k < ns; k++) q[ws->sfree[k]] += alpha * step[k];
        if (alpha == 1 && smax <= STEP_TOL * (1 + qmax)) return NEWTON_OK;
    }
    return NEWTON_FAILED;
}

flex_status flex_static_solve(flex_ws *ws, const double *pv)
{
    int n = ws->n;
    size_t bytes = (size_t)n * sizeof(double);
    double g = flex_value_of(pv, ws->arm->gravity), *q = ws->qstat, *next = ws->qnext;
    flex_static_coords(ws, pv);
    flex_assemble_elastic(ws, pv, ws->kel);
    memset(q, 0, bytes);
    newton_result res = newton(ws, pv, g, q);
    if (res != NEWTON_OK) {
        /* follow the load up from 0: each step starts at the previous equilibrium; a step that
         * fails is halved, and when even a tiny one does, the equilibrium ends there */
        double s = 0, ds = 1.0 / 8;
        memset(q, 0, bytes);
        while (s < 1) {
            double t = fmin(1, s + ds);
            memcpy(next, q, bytes);
            res = newton(ws, pv, t * g, next);
            if (res == NEWTON_OK) {
                memcpy(q, next, bytes);
                s = t;
                continue;
            }
            ds /= 2;
            if (ds >= MIN_STEP) continue;
            ws->nmodes = 0;
            if (res == NEWTON_NOT_PD)
                return flex_fail(ws->errmsg, FLEX_EBUCKLED,
                                 "buckled under gravity g=%g: the static equilibrium followed up from g = 0 stops "
                                 "being stable between g = %.6g and %.6g (the critical load)", g, s * g, t * g);
            return flex_fail(ws->errmsg, FLEX_EBUCKLED,
                             "no static equilibrium under gravity g=%g: it cannot be followed beyond g = %.6g", g,
                             s * g);
        }
    }
    memcpy(ws->qwalk, q, bytes);
    flex_walk(ws, pv);
    return FLEX_OK;
}
