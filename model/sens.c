/* sens.c: eigenvalue sensitivities to the arm's parameters (docs/model.md, "Identification"):
 * first-order perturbation of a simple eigenvalue, dlambda = phi^T (dK - lambda dM) phi, with
 * dM and dK from a central difference of the assembly on the workspace's own copy of the
 * parameter values (the arm is never written, so workspaces of one arm may run in threads). */
#include "model_impl.h"

#include <math.h>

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

static void refresh_kinematics(flex_ws *ws)
{
    flex_chain_walk(ws->arm, ws->pv, ws->theta, NULL, ws->u, ws->o, ws->bpos, ws->brot);
    flex_body_jacobians(ws);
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
    int geometric = is_geometric(arm, param);
    /* a parameter that moves no frame (stiffness, mass, inertia, gravity) leaves the Jacobians
     * as they are: only M and K are assembled again; no eigensolves */
    for (int side = 0; side < 2; side++) {
        ws->pv[param] = side ? p0 - h : p0 + h;
        if (geometric) refresh_kinematics(ws);
        flex_assemble_mass(ws, ws->pv, side ? dm : mp);
        flex_assemble_stiffness(ws, ws->pv, side ? dk : kp);
    }
    ws->pv[param] = p0;
    for (size_t i = 0; i < nn; i++) {
        dm[i] = (mp[i] - dm[i]) / (2 * h);
        dk[i] = (kp[i] - dk[i]) / (2 * h);
    }
    if (geometric) refresh_kinematics(ws);   /* the workspace describes the evaluation again */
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
