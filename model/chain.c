/* chain.c: the one walk along the chain (docs/model.md, "The arm"): products of the rigid
 * transforms of the joints, offsets and fixed rotations, and of each flexible link's transform
 * (translation (0, vy, vz) and rotation I + [phi]x at its end). The evaluation takes from it the
 * axes and pivots of the coordinates and the frames of the bodies; kinematics the poses of the
 * bodies at given deflections. */
#include "model_impl.h"

#include <math.h>
#include <string.h>

/* (r, p) <- (r, p) * (rel, t): the frame moves by a transform given in its own axes. */
static void compose(double r[9], double p[3], const double rel[9], const double t[3])
{
    double nr[9];
    for (int k = 0; k < 3; k++) p[k] += r[k] * t[0] + r[k + 3] * t[1] + r[k + 6] * t[2];
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++)
            nr[i + 3 * j] = r[i] * rel[3 * j] + r[i + 3] * rel[1 + 3 * j] + r[i + 6] * rel[2 + 3 * j];
    memcpy(r, nr, sizeof nr);
}

void flex_chain_walk(const flex_arm *arm, const double *pv, const double *theta, const double *q,
                     double *u, double *o, double *bpos, double *brot)
{
    static const double eye[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 }, zero[3] = { 0, 0, 0 };
    double r[9], p[3] = { 0, 0, 0 }, rel[9], t[3];
    memcpy(r, eye, sizeof r);
    for (int ei = 0; ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        switch (e->kind) {
        case EL_JOINT: {
            int c = e->coord;
            for (int k = 0; u && k < 3; k++) {
                u[3 * c + k] = r[k + 3 * e->axis];
                o[3 * c + k] = p[k];
            }
            if (u && e->geared) {   /* the rotor turns about the same axis */
                memcpy(&u[3 * e->rotor], &u[3 * c], 3 * sizeof *u);
                memcpy(&o[3 * e->rotor], &o[3 * c], 3 * sizeof *o);
            }
            flex_axis_rotation(e->axis, theta[e->index] + flex_value_of(pv, e->field[JF_OFFSET]) * FLEX_DEG, rel);
            compose(r, p, rel, zero);
            break;
        }
        case EL_ROTATE:
            flex_axis_rotation(e->axis, flex_value_of(pv, e->field[TF_ANGLE]) * FLEX_DEG, rel);
            compose(r, p, rel, zero);
            break;
        case EL_RIGID:
            for (int k = 0; k < 3; k++) t[k] = flex_value_of(pv, e->field[RF_X + k]);
            compose(r, p, eye, t);
            break;
        case EL_FLEX: {
            t[0] = flex_value_of(pv, e->field[FF_LENGTH]);
            t[1] = t[2] = 0;
            compose(r, p, eye, t);
            /* the end's coordinates act along and about the axes of the rigid end frame */
            for (int i = 0; u && i < 5; i++) {
                int c = e->coord + i;
                for (int k = 0; k < 3; k++) {
                    u[3 * c + k] = r[k + 3 * arm->coord[c].axis];
                    o[3 * c + k] = p[k];
                }
            }
            if (!q) break;
            const double *d = &q[e->coord];   /* vy vz phx phy phz */
            double f[9] = { 1, d[4], -d[3], -d[4], 1, d[2], d[3], -d[2], 1 };
            double v[3] = { 0, d[0], d[1] };
            compose(r, p, f, v);
            break;
        }
        case EL_BODY:
            if (bpos) memcpy(&bpos[3 * e->index], p, sizeof p);
            if (brot) memcpy(&brot[9 * e->index], r, sizeof r);
            break;
        }
    }
}

flex_status flex_body_pose(const flex_arm *arm, const double *theta, const double *q, int b,
                           double pos[3], double rot[9])
{
    if (!arm || !theta || !pos) return FLEX_EINVAL;
    if (b < 0 || b >= arm->nbodies) return FLEX_EINVAL;
    double bpos[3 * FLEX_MAX_BODIES], brot[9 * FLEX_MAX_BODIES];
    flex_chain_walk(arm, arm->param_value, theta, q, NULL, NULL, bpos, brot);
    memcpy(pos, &bpos[3 * b], 3 * sizeof *pos);
    if (rot) memcpy(rot, &brot[9 * b], 9 * sizeof *rot);
    return FLEX_OK;
}
