/* assemble.c: the linearized matrices at a configuration (docs/model.md, "Energies"): exact
 * body Jacobians in closed form (axis x lever arm for a rotation, the frame axis for a
 * translation), M from rotor inertias and bodies, K from the cantilever blocks of each link with
 * the documented signs, gear springs, and the gravity Hessian (exact at the static equilibrium,
 * static.c; or the legacy one of the undeflected pose, here). */
#include "model_impl.h"

#include <math.h>
#include <string.h>

static void cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

void flex_body_jacobians(flex_ws *ws)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    for (int b = 0; b < ws->nb; b++) {
        double *jv = &ws->jv[3 * n * b], *jw = &ws->jw[3 * n * b];
        memset(jv, 0, 3 * (size_t)n * sizeof *jv);
        memset(jw, 0, 3 * (size_t)n * sizeof *jw);
        for (int c = 0; c < arm->body_ncoords[b]; c++) {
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

void flex_assemble_mass(const flex_ws *ws, const double *pv, double *mm)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    memset(mm, 0, (size_t)n * (size_t)n * sizeof *mm);
    for (int j = 0; j < arm->njoints; j++) {   /* on the link side when a rigid gear ties the rotor */
        int c = flex_input_coord(arm, pv, j);
        mm[c + n * c] += flex_value_of(pv, arm->elem[arm->joint_elem[j]].field[JF_INERTIA]);
    }
    for (int b = 0; b < ws->nb; b++) {
        const flex_elem *e = &arm->elem[arm->body_elem[b]];
        const double *jv = &ws->jv[3 * n * b], *jw = &ws->jw[3 * n * b];
        int nc = arm->body_ncoords[b];
        double m = flex_value_of(pv, e->field[BF_MASS]);
        double il[9], iw[9], lw[3];
        flex_body_tensor(pv, e, il);
        int rotary = 0;
        for (int k = 0; k < 9; k++) rotary |= il[k] != 0;
        if (rotary) {   /* inertia in the base frame: R I R^T */
            const double *r = &ws->brot[9 * b];
            double tmp[9];
            for (int j = 0; j < 3; j++)
                for (int i = 0; i < 3; i++)
                    tmp[i + 3 * j] = r[i] * il[3 * j] + r[i + 3] * il[1 + 3 * j] + r[i + 6] * il[2 + 3 * j];
            for (int i = 0; i < 3; i++)
                for (int k = 0; k < 3; k++)
                    iw[i + 3 * k] = tmp[i] * r[k] + tmp[i + 3] * r[k + 3] + tmp[i + 6] * r[k + 6];
        }
        for (int j = 0; j < nc; j++) {
            if (rotary)
                for (int i = 0; i < 3; i++)
                    lw[i] = iw[i] * jw[3 * j] + iw[i + 3] * jw[3 * j + 1] + iw[i + 6] * jw[3 * j + 2];
            for (int i = 0; i <= j; i++) {
                double s = m * dot3(&jv[3 * i], &jv[3 * j]);
                if (rotary) s += dot3(&jw[3 * i], lw);
                mm[i + n * j] += s;
                if (i != j) mm[j + n * i] += s;
            }
        }
    }
}

void flex_assemble_elastic(const flex_ws *ws, const double *pv, double *kk)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    memset(kk, 0, (size_t)n * (size_t)n * sizeof *kk);
    for (int ei = 0; ei < arm->nelems; ei++) {
        const flex_elem *e = &arm->elem[ei];
        if (e->kind == EL_FLEX) {
            double ks[3], len = flex_link_stiffness(pv, e, ks), kby = ks[0], kbz = ks[1];
            int vy = e->coord, vz = vy + 1, px = vy + 2, py = vy + 3, pz = vy + 4;
            kk[vy + n * vy] += 12 * kby;
            kk[pz + n * pz] += 4 * len * len * kby;
            kk[vy + n * pz] += -6 * len * kby;      /* phz = +dvy/dx */
            kk[pz + n * vy] += -6 * len * kby;
            kk[vz + n * vz] += 12 * kbz;
            kk[py + n * py] += 4 * len * len * kbz;
            kk[vz + n * py] += 6 * len * kbz;       /* phy = -dvz/dx */
            kk[py + n * vz] += 6 * len * kbz;
            kk[px + n * px] += ks[2];
        } else if (e->kind == EL_JOINT && e->geared && !flex_gear_rigid(pv, e)) {
            double kg = flex_value_of(pv, e->field[JF_GEAR]);
            int l = e->coord, r = e->rotor;
            kk[l + n * l] += kg;
            kk[r + n * r] += kg;
            kk[l + n * r] -= kg;
            kk[r + n * l] -= kg;
        }
    }
}

void flex_assemble_stiffness(const flex_ws *ws, const double *pv, double *kk)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    flex_assemble_elastic(ws, pv, kk);
    double g = flex_value_of(pv, arm->gravity);
    if (g == 0) return;
    if (ws->equilibrium) {
        flex_gravity_derivatives(ws, pv, g, NULL, kk);
        return;
    }
    /* the gravity Hessian g d2(sum m z)/dq dq (transforms linear in each coordinate) */
    for (int b = 0; b < ws->nb; b++) {
        double m = flex_value_of(pv, arm->elem[arm->body_elem[b]].field[BF_MASS]);
        const double *jv = &ws->jv[3 * n * b];
        if (m == 0) continue;
        for (int i = 0; i < arm->body_ncoords[b]; i++) {
            flex_coord_kind ki = arm->coord[i].kind;
            if (ki != CO_JOINT && ki != CO_ROT) continue;   /* a translation has no 2nd derivative */
            const double *a = &ws->u[3 * i];
            for (int j = i; j < arm->body_ncoords[b]; j++) {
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
