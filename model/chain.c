/* chain.c: the one walk along the chain (docs/model.md, "The arm" and "Gravity"): products of
 * the rigid transforms of the joints, offsets and fixed rotations, and of each flexible link's
 * transform (translation (0, vy, vz) and the exact rotation expm([phi]x) at its end). The
 * evaluation takes from it the axes and pivots of the coordinates and the frames of the bodies;
 * kinematics the poses of the bodies at given deflections. Also the rotation-vector maps:
 * Rodrigues' formula and the left Jacobian of expm. */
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

/* Below 1 rad the closed forms of the coefficients lose digits to cancellation ((th - sin th) /
 * th^3 keeps only 7 at th = 1e-3); their Taylor series converge fast there: 12 terms leave under
 * 1e-18 at th = 1. */
enum { SERIES_TERMS = 12 };

/* sum_n x[n] t^n by Horner's rule */
static double series(const double *x, int n, double t)
{
    double s = 0;
    for (int i = n - 1; i >= 0; i--) s = s * t + x[i];
    return s;
}

void flex_rotvec_coefficients(double th, double *a, double *b, double *c, double *db, double *dc)
{
    double t = th * th;
    if (th < 1) {
        /* a = sum (-1)^n t^n / (2n+1)!, b: / (2n+2)!, c: / (2n+3)!; db, dc their derivatives
         * divided by th: sum_{n>=0} (-1)^(n+1) 2(n+1) t^n / (2n+4)! and / (2n+5)! */
        static const double ka[SERIES_TERMS] = { 1 / 1.0, -1 / 6.0, 1 / 120.0, -1 / 5040.0, 1 / 362880.0,
            -1 / 39916800.0, 1 / 6227020800.0, -1 / 1307674368000.0, 1 / 355687428096000.0,
            -1 / 1.21645100408832e+17, 1 / 5.109094217170944e+19, -1 / 2.585201673888498e+22 };
        static const double kb[SERIES_TERMS] = { 1 / 2.0, -1 / 24.0, 1 / 720.0, -1 / 40320.0, 1 / 3628800.0,
            -1 / 479001600.0, 1 / 87178291200.0, -1 / 20922789888000.0, 1 / 6402373705728000.0,
            -1 / 2.43290200817664e+18, 1 / 1.1240007277776077e+21, -1 / 6.204484017332394e+23 };
        static const double kc[SERIES_TERMS] = { 1 / 6.0, -1 / 120.0, 1 / 5040.0, -1 / 362880.0, 1 / 39916800.0,
            -1 / 6227020800.0, 1 / 1307674368000.0, -1 / 355687428096000.0, 1 / 1.21645100408832e+17,
            -1 / 5.109094217170944e+19, 1 / 2.585201673888498e+22, -1 / 1.5511210043330986e+25 };
        static const double kdb[SERIES_TERMS] = { -2 / 24.0, 4 / 720.0, -6 / 40320.0, 8 / 3628800.0,
            -10 / 479001600.0, 12 / 87178291200.0, -14 / 20922789888000.0, 16 / 6402373705728000.0,
            -18 / 2.43290200817664e+18, 20 / 1.1240007277776077e+21, -22 / 6.204484017332394e+23,
            24 / 4.0329146112660565e+26 };
        static const double kdc[SERIES_TERMS] = { -2 / 120.0, 4 / 5040.0, -6 / 362880.0, 8 / 39916800.0,
            -10 / 6227020800.0, 12 / 1307674368000.0, -14 / 355687428096000.0, 16 / 1.21645100408832e+17,
            -18 / 5.109094217170944e+19, 20 / 2.585201673888498e+22, -22 / 1.5511210043330986e+25,
            24 / 1.0888869450418352e+28 };
        *a = series(ka, SERIES_TERMS, t);
        if (b) *b = series(kb, SERIES_TERMS, t);
        if (c) *c = series(kc, SERIES_TERMS, t);
        if (db) *db = series(kdb, SERIES_TERMS, t);
        if (dc) *dc = series(kdc, SERIES_TERMS, t);
        return;
    }
    double s = sin(th), co = cos(th);
    *a = s / th;
    if (b) *b = (1 - co) / t;
    if (c) *c = (th - s) / (t * th);
    if (db) *db = s / (t * th) - 2 * (1 - co) / (t * t);
    if (dc) *dc = (1 - co) / (t * t) - 3 * (th - s) / (t * t * th);
}

/* m = I + x [phi]x + y [phi]x^2, column-major. */
static void rotvec_series(const double phi[3], double x, double y, double m[9])
{
    double pp = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++)   /* [phi]x^2 = phi phi^T - |phi|^2 I */
            m[i + 3 * j] = (i == j ? 1 - y * pp : 0) + y * phi[i] * phi[j];
    m[1] += x * phi[2];   /* [phi]x: (1,0) = phz, (2,0) = -phy, (2,1) = phx */
    m[3] -= x * phi[2];
    m[2] -= x * phi[1];
    m[6] += x * phi[1];
    m[5] += x * phi[0];
    m[7] -= x * phi[0];
}

void flex_rotvec_exp(const double phi[3], double r[9])
{
    double a, b;
    flex_rotvec_coefficients(sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]), &a, &b, NULL, NULL, NULL);
    rotvec_series(phi, a, b, r);
}

void flex_rotvec_jacobian(const double phi[3], double jl[9])
{
    double a, b, c;
    flex_rotvec_coefficients(sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]), &a, &b, &c, NULL, NULL);
    rotvec_series(phi, b, c, jl);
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
            double turn = q ? q[c] : 0;   /* a compliant gear's link side beyond theta */
            for (int k = 0; u && k < 3; k++) {
                u[3 * c + k] = r[k + 3 * e->axis];
                o[3 * c + k] = p[k];
            }
            if (u && e->geared) {   /* the rotor turns about the same axis */
                memcpy(&u[3 * e->rotor], &u[3 * c], 3 * sizeof *u);
                memcpy(&o[3 * e->rotor], &o[3 * c], 3 * sizeof *o);
            }
            flex_axis_rotation(e->axis, theta[e->index] + flex_value_of(pv, e->field[JF_OFFSET]) * FLEX_DEG + turn, rel);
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
            double f[9], v[3] = { 0, d[0], d[1] };
            if (u) {   /* deflected: rotations turn about the shifted end, through the Jacobian */
                double jl[9], end[3];
                flex_rotvec_jacobian(&d[2], jl);
                for (int k = 0; k < 3; k++) end[k] = p[k] + r[k + 3] * d[0] + r[k + 6] * d[1];
                for (int i = 2; i < 5; i++) {
                    int c = e->coord + i, a = arm->coord[c].axis;
                    for (int k = 0; k < 3; k++) {
                        u[3 * c + k] = r[k] * jl[3 * a] + r[k + 3] * jl[1 + 3 * a] + r[k + 6] * jl[2 + 3 * a];
                        o[3 * c + k] = end[k];
                    }
                }
            }
            flex_rotvec_exp(&d[2], f);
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
    double bpos[3 * FLEX_MAX_BODIES], brot[9 * FLEX_MAX_BODIES], d[FLEX_MAX_COORDS];
    if (q) {   /* deflections only: the joints stand at theta */
        for (int c = 0; c < arm->ncoords; c++)
            d[c] = arm->coord[c].kind == CO_JOINT || arm->coord[c].kind == CO_ROTOR ? 0 : q[c];
    }
    flex_chain_walk(arm, arm->param_value, theta, q ? d : NULL, NULL, NULL, bpos, brot);
    memcpy(pos, &bpos[3 * b], 3 * sizeof *pos);
    if (rot) memcpy(rot, &brot[9 * b], 9 * sizeof *rot);
    return FLEX_OK;
}
