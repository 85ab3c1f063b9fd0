/* sens.c: eigenvalue sensitivities to the arm's parameters (docs/model.md, "Identification"
 * and "Gravity"): first-order perturbation of a simple eigenvalue, dlambda = phi^T (dK -
 * lambda dM) phi, with dM and dK from a central difference of the assembly on the workspace's
 * own copy of the parameter values (the arm is never written, so workspaces of one arm may run
 * in threads). At a static equilibrium the difference runs along the equilibrium's own motion,
 * dq* / dp from the implicit function theorem: K dq* / dp = -d(grad V)/dp. */
#include "model_impl.h"

#include <math.h>
#include <string.h>

/* Does parameter p move a frame (a length, offset or angle)? Then the kinematics change too. */
static int is_geometric(const flex_arm *arm, int p)
{
    for (int ei = 0; ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        int lo = -1, hi = -1;   /* the geometric field slots of this element */
        if (e->kind == EL_JOINT) lo = hi = JF_OFFSET;
        else if (e->kind == EL_RIGID) lo = RF_X, hi = RF_Z;
        else if (e->kind == EL_ROTATE) lo = hi = TF_ANGLE;
        else if (e->kind == EL_FLEX) lo = hi = FF_LENGTH;
        for (int f = lo; f >= 0 && f <= hi; f++)
            if (e->field[f].param == p) return 1;
    }
    return 0;
}

/* d(grad V)/dp at q* on the free coordinates into ws->sstep, by a central difference (the
 * frames at q* for each value of p); then dq* / dp = -K_ff^-1 that, in place. Nonzero when
 * K_ff is not positive definite. */
static int equilibrium_motion(flex_ws *ws, int param, double p0, double h)
{
    int n = ws->n, ns = ws->nsfree;
    double *grad = ws->sgrad, *dg = ws->sstep;
    for (int side = 0; side < 2; side++) {
        ws->pv[param] = side ? p0 - h : p0 + h;
        double g = flex_value_of(ws->pv, ws->arm->gravity);
        flex_walk(ws, ws->pv);
        flex_assemble_elastic(ws, ws->pv, ws->kel);
        for (int i = 0; i < n; i++) {
            double s = 0;
            for (int k = 0; k < ns; k++) s += ws->kel[i + n * ws->sfree[k]] * ws->qstat[ws->sfree[k]];
            grad[i] = s;
        }
        flex_gravity_derivatives(ws, ws->pv, g, grad, NULL);
        for (int k = 0; k < ns; k++) dg[k] = side ? (dg[k] - grad[ws->sfree[k]]) / (2 * h) : grad[ws->sfree[k]];
    }
    ws->pv[param] = p0;
    /* K at q*: positive definite at an equilibrium (else it would have buckled); without gravity
     * the elastic stiffness, singular for a link that is free in some direction */
    if (flex_static_factor(ws, ws->stiff)) return 1;
    flex_static_solve_factored(ws, dg);
    for (int k = 0; k < ns; k++) dg[k] = -dg[k];
    return 0;
}

flex_status flex_eigen_sensitivity(flex_ws *ws, int param, double *dlambda)
{
    if (!ws || !dlambda) return FLEX_EINVAL;
    ws->errmsg[0] = '\0';
    const flex_arm *arm = ws->arm;
    if (param < 0 || param >= arm->nparams)
        return flex_fail(ws->errmsg, FLEX_EINVAL, "parameter index %d out of range", param);
    if (!ws->have_shapes)
        return flex_fail(ws->errmsg, FLEX_ESTATE, "sensitivities need an evaluation with shapes");
    int n = ws->n;
    size_t nn = (size_t)n * (size_t)n;
    double *dm = ws->dm, *dk = ws->dk, *mp = ws->bm, *kp = ws->bk;   /* block scratch is free now */
    double p0 = ws->pv[param], h = 1e-6 * fmax(fabs(p0), 1e-3);
    if (!isfinite(p0))
        return flex_fail(ws->errmsg, FLEX_EVALUE, "parameter %s=%g is not finite (a rigid gear): its sensitivity is "
                         "not defined; give it a finite value first", arm->param_name[param], p0);
    /* a parameter that moves no frame (stiffness, mass, inertia, gravity) leaves the Jacobians
     * as they are: only M and K are assembled again; no eigensolves. At an equilibrium every
     * parameter moves the frames, through q*. Without gravity, g itself starts the sag: its
     * sensitivity is that of the equilibrium at g = 0 (q* = 0, K elastic) */
    int was = ws->equilibrium;
    if (!was && arm->gravity.param == param && arm->gravity_pose == FLEX_POSE_EQUILIBRIUM) {
        ws->equilibrium = 1;
        memset(ws->qstat, 0, (size_t)n * sizeof *ws->qstat);
        memset(ws->qwalk, 0, (size_t)n * sizeof *ws->qwalk);
        flex_static_coords(ws, ws->pv);
    }
    int moves = ws->equilibrium || is_geometric(arm, param);
    if (ws->equilibrium && equilibrium_motion(ws, param, p0, h)) {
        ws->equilibrium = was;
        if (!was) flex_walk(ws, ws->pv);
        return flex_fail(ws->errmsg, FLEX_EVALUE, "parameter %s: the static stiffness is singular (a link free in some "
                         "direction): the equilibrium's motion is not defined", arm->param_name[param]);
    }
    for (int side = 0; side < 2; side++) {
        ws->pv[param] = side ? p0 - h : p0 + h;
        if (ws->equilibrium)
            for (int k = 0; k < ws->nsfree; k++)
                ws->qwalk[ws->sfree[k]] = ws->qstat[ws->sfree[k]] + (side ? -h : h) * ws->sstep[k];
        if (moves) flex_walk(ws, ws->pv);
        flex_assemble_mass(ws, ws->pv, side ? dm : mp);
        flex_assemble_stiffness(ws, ws->pv, side ? dk : kp);
    }
    ws->pv[param] = p0;
    for (size_t i = 0; i < nn; i++) {
        dm[i] = (mp[i] - dm[i]) / (2 * h);
        dk[i] = (kp[i] - dk[i]) / (2 * h);
    }
    if (moves) {   /* the workspace describes the evaluation again */
        if (ws->equilibrium) memcpy(ws->qwalk, ws->qstat, (size_t)n * sizeof *ws->qwalk);
        ws->equilibrium = was;
        flex_walk(ws, ws->pv);
    }
    for (int m = 0; m < ws->nmodes; m++) {
        double lam = ws->lambda_sorted[m];
        const double *phi = &ws->shapes[(size_t)n * (size_t)ws->order[m]];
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
