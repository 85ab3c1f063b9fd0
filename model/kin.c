/* kin.c: body poses by the exact product of the chain's transforms (paper eqs 5-8), with the
 * flexible transform of model-notes section 1 (translation (0, vy, vz), rotation I + [phi]x). */
#include "arm_impl.h"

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

flex_status flex_body_pose(const flex_arm *arm, const double *theta, const double *q, int b,
                           double pos[3], double rot[9])
{
    if (!arm || !theta || b < 0 || b >= arm->nbodies) return FLEX_EINVAL;
    static const double eye[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 }, zero[3] = { 0, 0, 0 };
    double r[9], p[3] = { 0, 0, 0 }, rel[9], t[3];
    memcpy(r, eye, sizeof r);
    for (int ei = 0; ei < arm->body_elem[b]; ei++) {
        const flex_elem *e = &arm->elem[ei];
        switch (e->kind) {
        case EL_JOINT:
            flex_axis_rotation(e->axis, theta[e->index] + flex_value_of(arm, e->field[JF_OFFSET]) * FLEX_DEG, rel);
            compose(r, p, rel, zero);
            break;
        case EL_ROTATE:
            flex_axis_rotation(e->axis, flex_value_of(arm, e->field[TF_ANGLE]) * FLEX_DEG, rel);
            compose(r, p, rel, zero);
            break;
        case EL_RIGID:
            for (int k = 0; k < 3; k++) t[k] = flex_value_of(arm, e->field[RF_X + k]);
            compose(r, p, eye, t);
            break;
        case EL_FLEX: {
            t[0] = flex_value_of(arm, e->field[FF_LENGTH]);
            t[1] = t[2] = 0;
            compose(r, p, eye, t);
            if (!q) break;
            const double *d = &q[e->coord];   /* vy vz phx phy phz */
            double f[9] = { 1, d[4], -d[3], -d[4], 1, d[2], d[3], -d[2], 1 };
            double v[3] = { 0, d[0], d[1] };
            compose(r, p, f, v);
            break;
        }
        case EL_BODY:
            break;
        }
    }
    memcpy(pos, p, sizeof p);
    if (rot) memcpy(rot, r, sizeof r);
    return FLEX_OK;
}
