/* family.c: mode families (docs/model.md, "Frequencies and families"): a coordinate's class
 * from its axis against the plane's normal, and a mode's tangential share of kinetic energy
 * (where its energy lives, not its rank), which names its family. */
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
    for (int j = 0; j < arm->njoints; j++) {
        int c = flex_arm_joint_input(arm, j + 1);
        double e = flex_value_of(pv, arm->elem[arm->joint_elem[j]].field[JF_INERTIA]) * phi[c] * phi[c];
        if (flex_coord_class(ws, c) == CLASS_R) er += e; else et += e;
    }
    for (int b = 0; b < ws->nb; b++) {
        const flex_elem *e = &arm->elem[arm->body_elem[b]];
        double m = flex_value_of(pv, e->field[BF_MASS]), v[3] = { 0, 0, 0 }, w[3] = { 0, 0, 0 };
        for (int c = 0; c < arm->body_ncoords[b]; c++)
            for (int k = 0; k < 3; k++) {
                v[k] += ws->jv[3 * n * b + 3 * c + k] * phi[c];
                w[k] += ws->jw[3 * n * b + 3 * c + k] * phi[c];
            }
        double vn = dot3(v, nv), wn = dot3(w, nv), vv = dot3(v, v), ww = dot3(w, w);
        double ibar = flex_value_of(pv, e->field[BF_IXX]) + flex_value_of(pv, e->field[BF_IYY])
                      + flex_value_of(pv, e->field[BF_IZZ]);   /* scale for rotations */
        et += m * vn * vn + ibar / 3 * (ww - wn * wn);
        er += m * (vv - vn * vn) + ibar / 3 * wn * wn;
    }
    return et + er > 0 ? et / (et + er) : 0.5;
}
