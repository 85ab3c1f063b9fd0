/* family.c: mode families (docs/model.md, "Frequencies and families"): a coordinate's class
 * from its axis against the plane's normal, and a mode's tangential share of kinetic energy
 * (where its energy lives, not its rank), which names its family. The share splits the energy
 * exactly, so it moves continuously with the geometry: a body's translation into its part along
 * the normal n and in the plane; its rotation, with the full inertia tensor, as
 * w . L = (w . n)(L . n) + (rest), L = I w, the first term in-plane motion (turning about n);
 * a rotor's energy by (axis . n)^2. */
#include "model_impl.h"

#include <math.h>

/* An axis within CLASS_TOL of parallel or perpendicular to the normal counts as exactly so. */
#define CLASS_TOL 1e-9

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

int flex_coord_class(const flex_ws *ws, int c)
{
    double d = fabs(dot3(&ws->u[3 * c], ws->normal));
    int trans = ws->arm->coord[c].kind == CO_TRANS;
    if (d < CLASS_TOL) return trans ? CLASS_R : CLASS_T;
    if (d > 1 - CLASS_TOL) return trans ? CLASS_T : CLASS_R;
    return CLASS_MIXED;
}

double flex_tangential_share(const flex_ws *ws, const double *phi)
{
    const flex_arm *arm = ws->arm;
    const double *pv = ws->pv;
    int n = ws->n;
    double et = 0, er = 0;
    const double *nv = ws->normal;
    for (int j = 0; j < arm->njoints; j++) {   /* a rotor spins about its joint's axis */
        int c = flex_input_coord(arm, pv, j);
        double e = flex_value_of(pv, arm->elem[arm->joint_elem[j]].field[JF_INERTIA]) * phi[c] * phi[c];
        double an = dot3(&ws->u[3 * c], nv);
        er += e * an * an;
        et += e * (1 - an * an);
    }
    for (int b = 0; b < ws->nb; b++) {
        const flex_elem *e = &arm->elem[arm->body_elem[b]];
        double m = flex_value_of(pv, e->field[BF_MASS]), v[3] = { 0, 0, 0 }, w[3] = { 0, 0, 0 };
        for (int c = 0; c < arm->body_ncoords[b]; c++)
            for (int k = 0; k < 3; k++) {
                v[k] += ws->jv[3 * n * b + 3 * c + k] * phi[c];
                w[k] += ws->jw[3 * n * b + 3 * c + k] * phi[c];
            }
        double vn = dot3(v, nv), vv = dot3(v, v);
        et += m * vn * vn;
        er += m * (vv - vn * vn);
        /* L = R I R^T w: the body's tensor in its frame, turned into the base frame */
        double il[9], wb[3], lb[3], l[3];
        const double *r = &ws->brot[9 * b];
        flex_body_tensor(pv, e, il);
        for (int k = 0; k < 3; k++) wb[k] = dot3(&r[3 * k], w);   /* R^T w */
        for (int k = 0; k < 3; k++) lb[k] = il[k] * wb[0] + il[k + 3] * wb[1] + il[k + 6] * wb[2];
        for (int k = 0; k < 3; k++) l[k] = r[k] * lb[0] + r[k + 3] * lb[1] + r[k + 6] * lb[2];
        double wn = dot3(w, nv), ln = dot3(l, nv);
        er += wn * ln;
        et += dot3(w, l) - wn * ln;
    }
    /* the total is the mode's kinetic energy, > 0; with a tilted full tensor one part can dip
     * just below 0 (the cross term of the two rotations is shared), hence the clamp */
    if (!(et + er > 0)) return 0.5;
    return fmin(1, fmax(0, et / (et + er)));
}
