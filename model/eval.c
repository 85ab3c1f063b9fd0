/* eval.c: the model at one configuration (docs/model.md, sections on energies, condensation,
 * frequencies and gravity): the held and tied coordinates, the static equilibrium under gravity
 * (static.c), frames and Jacobians (chain.c, assemble.c), M and K, the split into uncoupled
 * blocks (blocks.c), each block reduced and solved (reduce.c), modes sorted with their families
 * (family.c); and the getters of the results. Everything works in the workspace (ws.c). */
#include "model_impl.h"

#include <math.h>
#include <string.h>

/* Directions with less inertia than MASSLESS_TOL of the largest diagonal of M are massless.
 * Eigenvalues below RIGID_TOL of the largest in magnitude are rigid modes, reported as exact
 * zeros (computed rigid eigenvalues sit near 1e-16 relative; this leaves a 1e4 margin and still
 * resolves stiffness ranges of 1e10). */
#define MASSLESS_TOL 1e-10
#define RIGID_TOL 1e-12

void flex_walk(flex_ws *ws, const double *pv)
{
    flex_chain_walk(ws->arm, pv, ws->theta, ws->equilibrium ? ws->qwalk : NULL, ws->u, ws->o, ws->bpos, ws->brot);
    flex_body_jacobians(ws);
}

/* Which coordinates leave the eigenproblem: the braked rotor of each locked joint (the link side
 * of a rigid joint), and the rotor a rigid gear ties to its link side. */
static void held_coordinates(flex_ws *ws)
{
    const flex_arm *arm = ws->arm;
    memset(ws->locked, 0, (size_t)ws->n);
    for (int j = 0; j < arm->njoints; j++) {
        const flex_elem *e = &arm->elem[arm->joint_elem[j]];
        if (flex_gear_rigid(ws->pv, e)) ws->locked[e->rotor] = LOCK_TIED;
        if (ws->locks >> j & 1u) ws->locked[flex_input_coord(arm, ws->pv, j)] = LOCK_HELD;
    }
}

/* A tied rotor turns with its link side: in every shape and row of the map it copies it. */
static void fill_tied(flex_ws *ws, int nred)
{
    const flex_arm *arm = ws->arm;
    int n = ws->n;
    for (int j = 0; j < arm->njoints; j++) {
        const flex_elem *e = &arm->elem[arm->joint_elem[j]];
        if (!e->geared || ws->locked[e->rotor] != LOCK_TIED) continue;
        int r = e->rotor, l = e->coord;
        for (int m = 0; m < ws->nmodes; m++) {
            double *phi = &ws->shapes[(size_t)n * (size_t)m];
            phi[r] = phi[l];
        }
        for (int k = 0; k < nred; k++) ws->red_map[r + n * k] = ws->red_map[l + n * k];
    }
}

/* Reduce block k and solve its eigenproblem; appends its modes to the results. */
static flex_status solve_block(flex_ws *ws, int k, double mtol, int shapes, int *red_off)
{
    int n = ws->n;
    const int *cs = &ws->block_coord[ws->block_start[k]];
    int nb = ws->block_start[k + 1] - ws->block_start[k];
    for (int j = 0; j < nb; j++) {
        ws->bcls[j] = flex_coord_class(ws, cs[j]);
        for (int i = 0; i < nb; i++) {
            ws->bm[i + nb * j] = ws->mass[cs[i] + n * cs[j]];
            ws->bk[i + nb * j] = ws->stiff[cs[i] + n * cs[j]];
        }
    }
    int r, kcls;
    flex_status st = flex_reduce(nb, ws->bm, ws->bk, ws->bcls, mtol, shapes, shapes, &r, ws->blam, &kcls,
                                 ws->bvec, ws->bma, ws->bkc, ws->bmap, ws->scratch, ws->iscratch, ws->errmsg);
    if (st) return st;
    int vectors = shapes || kcls == CLASS_MIXED;
    if (shapes) {   /* reduced model, block diagonal */
        int off = *red_off;
        for (int j = 0; j < r; j++) {
            for (int i = 0; i < r; i++) {
                ws->red_stiff[(off + i) + n * (off + j)] = ws->bkc[i + r * j];
                ws->red_mass[(off + i) + n * (off + j)] = ws->bma[i + r * j];
            }
            for (int i = 0; i < nb; i++) ws->red_map[cs[i] + n * (off + j)] = ws->bmap[i + nb * j];
        }
        *red_off = off + r;
    }
    for (int m = 0; m < r; m++) {
        int idx = ws->nmodes++;
        ws->lambda[idx] = ws->blam[m];
        double *phi = &ws->shapes[(size_t)n * (size_t)idx];
        if (vectors) {
            memset(phi, 0, (size_t)n * sizeof *phi);
            for (int i = 0; i < nb; i++) phi[cs[i]] = ws->bvec[i + nb * m];
        }
        ws->tshare[idx] = kcls == CLASS_MIXED ? flex_tangential_share(ws, phi) : kcls == CLASS_T ? 1.0 : 0.0;
        ws->family[idx] = ws->tshare[idx] >= 0.5 ? FLEX_FAM_T : FLEX_FAM_R;
    }
    return FLEX_OK;
}

flex_status flex_eval(flex_ws *ws, const double *theta, unsigned want)
{
    if (!ws) return FLEX_EINVAL;
    ws->errmsg[0] = '\0';
    ws->have_result = ws->have_shapes = 0;
    ws->nmodes = 0;
    if (!theta) return flex_fail(ws->errmsg, FLEX_EINVAL, "no joint angles given");
    const flex_arm *arm = ws->arm;
    for (int j = 0; j < arm->njoints; j++)
        if (!isfinite(theta[j])) return flex_fail(ws->errmsg, FLEX_EVALUE, "joint %d angle is not finite", j + 1);
    memcpy(ws->theta, theta, (size_t)arm->njoints * sizeof *theta);
    memcpy(ws->pv, arm->param_value, (size_t)arm->nparams * sizeof *ws->pv);
    int n = ws->n;
    held_coordinates(ws);
    /* under gravity the linearization point is the static equilibrium (only then is anything
     * solved: without gravity the evaluation is what it always was) */
    int was = ws->equilibrium;
    ws->equilibrium = flex_value_of(ws->pv, arm->gravity) != 0 && arm->gravity_pose == FLEX_POSE_EQUILIBRIUM;
    if (ws->equilibrium) {
        flex_status st = flex_static_solve(ws, ws->pv);
        if (st) return st;
    } else {
        if (was) memset(ws->qstat, 0, (size_t)n * sizeof *ws->qstat);
        flex_walk(ws, ws->pv);
    }
    int j2 = arm->njoints > 1 ? 1 : 0;   /* the plane's normal: the second joint's axis */
    memcpy(ws->normal, &ws->u[3 * arm->elem[arm->joint_elem[j2]].coord], sizeof ws->normal);
    flex_assemble_mass(ws, ws->pv, ws->mass);
    flex_assemble_stiffness(ws, ws->pv, ws->stiff);
    /* values are bounded at 1e50, so M and K are finite; a second line of defence on the
     * diagonals, which an infinite Jacobian or stiffness would reach first (kept cheap) */
    for (int i = 0; i < n; i++)
        if (!isfinite(ws->mass[i + n * i]) || !isfinite(ws->stiff[i + n * i]))
            return flex_fail(ws->errmsg, FLEX_EVALUE, "M or K is not finite: parameter values too large together");
    flex_split_blocks(ws);

    double mmax = 0;
    for (int a = 0; a < ws->nactive; a++) {
        int c = ws->block_coord[a];
        mmax = fmax(mmax, ws->mass[c + n * c]);
    }
    int shapes = (want & FLEX_WANT_SHAPES) != 0, red_off = 0;
    if (shapes) {
        size_t nn = (size_t)n * (size_t)n;
        memset(ws->red_mass, 0, nn * sizeof(double));
        memset(ws->red_stiff, 0, nn * sizeof(double));
        memset(ws->red_map, 0, nn * sizeof(double));
    }
    for (int k = 0; k < ws->nblocks; k++) {
        flex_status st = solve_block(ws, k, MASSLESS_TOL * mmax, shapes, &red_off);
        if (st) { ws->nmodes = 0; return st; }
    }
    /* rigid modes exactly zero; the scale for "rigid": the largest eigenvalue, or the matrices'
     * own stiffness-to-inertia scale when every eigenvalue is tiny (a mechanism, where roundoff
     * is all that is left) */
    double lmax = 0, kmax = 0;
    for (int m = 0; m < ws->nmodes; m++) lmax = fmax(lmax, fabs(ws->lambda[m]));
    for (int a = 0; a < ws->nactive; a++) {
        int c = ws->block_coord[a];
        kmax = fmax(kmax, fabs(ws->stiff[c + n * c]));
    }
    if (mmax > 0) lmax = fmax(lmax, kmax / mmax);
    for (int m = 0; m < ws->nmodes; m++) {
        if (!isfinite(ws->lambda[m])) {
            ws->nmodes = 0;
            return flex_fail(ws->errmsg, FLEX_ELAPACK, "eigenvalue not finite");
        }
        if (fabs(ws->lambda[m]) <= RIGID_TOL * lmax) ws->lambda[m] = 0;
    }
    /* ascending order (insertion sort: a few dozen at most) */
    for (int m = 0; m < ws->nmodes; m++) {
        int i = m;
        while (i > 0 && ws->lambda[ws->order[i - 1]] > ws->lambda[m]) { ws->order[i] = ws->order[i - 1]; i--; }
        ws->order[i] = m;
    }
    for (int m = 0; m < ws->nmodes; m++) {
        int o = ws->order[m];
        double l = ws->lambda[o];
        ws->lambda_sorted[m] = l;
        ws->freq_sorted[m] = l >= 0 ? sqrt(l) : -sqrt(-l);
        ws->family_sorted[m] = ws->family[o];
        ws->tshare_sorted[m] = ws->tshare[o];
    }
    if (shapes) fill_tied(ws, red_off);
    if (shapes)   /* blocks were stored with stride n: compact to nmodes (in place) */
        for (int j = 0; j < red_off; j++)
            for (int i = 0; i < red_off; i++) {
                ws->red_mass[i + red_off * j] = ws->red_mass[i + n * j];
                ws->red_stiff[i + red_off * j] = ws->red_stiff[i + n * j];
            }
    ws->have_shapes = shapes;
    ws->have_result = 1;
    return FLEX_OK;
}

flex_status flex_eval_many(flex_ws *ws, int n, const double *theta, int ld, double *freq, flex_family *family,
                           int *nmodes, int *failed)
{
    if (failed) *failed = -1;
    if (!ws || n < 0 || (n > 0 && (!theta || !freq)) || ld < 0) return FLEX_EINVAL;
    int nj = ws->arm->njoints;
    for (int i = 0; i < n; i++) {
        flex_status st = flex_eval(ws, &theta[(size_t)i * (size_t)nj], 0);
        if (!st && ws->nmodes > ld) st = flex_fail(ws->errmsg, FLEX_EINVAL, "%d modes do not fit ld = %d", ws->nmodes, ld);
        if (st) {
            if (failed) *failed = i;
            return st;
        }
        memcpy(&freq[(size_t)i * (size_t)ld], ws->freq_sorted, (size_t)ws->nmodes * sizeof *freq);
        if (family) memcpy(&family[(size_t)i * (size_t)ld], ws->family_sorted, (size_t)ws->nmodes * sizeof *family);
        if (nmodes) nmodes[i] = ws->nmodes;
    }
    return FLEX_OK;
}

/* ---------------------------------------------------------------- results */

static int has(const flex_ws *ws) { return ws && ws->have_result; }

int flex_nmodes(const flex_ws *ws) { return has(ws) ? ws->nmodes : 0; }
const double *flex_eigenvalues(const flex_ws *ws) { return has(ws) ? ws->lambda_sorted : NULL; }
const double *flex_freqs(const flex_ws *ws) { return has(ws) ? ws->freq_sorted : NULL; }
const flex_family *flex_families(const flex_ws *ws) { return has(ws) ? ws->family_sorted : NULL; }

/* The common checks of a per-mode getter. */
static flex_status mode_ok(const flex_ws *ws, int mode, const void *out)
{
    if (!ws || !out) return FLEX_EINVAL;
    if (!ws->have_result) return FLEX_ESTATE;
    return mode >= 0 && mode < ws->nmodes ? FLEX_OK : FLEX_EINVAL;
}

flex_status flex_mode_freq(const flex_ws *ws, int mode, double *freq)
{
    flex_status st = mode_ok(ws, mode, freq);
    if (!st) *freq = ws->freq_sorted[mode];
    return st;
}

flex_status flex_mode_family(const flex_ws *ws, int mode, flex_family *family)
{
    flex_status st = mode_ok(ws, mode, family);
    if (!st) *family = ws->family_sorted[mode];
    return st;
}

flex_status flex_mode_tshare(const flex_ws *ws, int mode, double *share)
{
    flex_status st = mode_ok(ws, mode, share);
    if (!st) *share = ws->tshare_sorted[mode];
    return st;
}

flex_status flex_mode_shape(const flex_ws *ws, int mode, const double **shape)
{
    flex_status st = mode_ok(ws, mode, shape);
    if (!st && !ws->have_shapes) st = FLEX_ESTATE;
    if (!st) *shape = &ws->shapes[(size_t)ws->n * (size_t)ws->order[mode]];
    return st;
}

flex_status flex_static_deflection(const flex_ws *ws, const double **q)
{
    if (!ws || !q) return FLEX_EINVAL;
    if (!ws->have_result) return FLEX_ESTATE;
    *q = ws->qstat;
    return FLEX_OK;
}

const double *flex_mass_matrix(const flex_ws *ws) { return has(ws) ? ws->mass : NULL; }
const double *flex_stiffness_matrix(const flex_ws *ws) { return has(ws) ? ws->stiff : NULL; }
const double *flex_reduced_mass(const flex_ws *ws) { return has(ws) && ws->have_shapes ? ws->red_mass : NULL; }
const double *flex_reduced_stiffness(const flex_ws *ws) { return has(ws) && ws->have_shapes ? ws->red_stiff : NULL; }
const double *flex_reduction_map(const flex_ws *ws) { return has(ws) && ws->have_shapes ? ws->red_map : NULL; }

flex_status flex_plane_normal(const flex_ws *ws, double normal[3])
{
    if (!ws || !normal) return FLEX_EINVAL;
    if (!ws->have_result) return FLEX_ESTATE;
    memcpy(normal, ws->normal, sizeof ws->normal);
    return FLEX_OK;
}

flex_status flex_body_frame(const flex_ws *ws, int b, double pos[3], double rot[9])
{
    if (!ws) return FLEX_EINVAL;
    if (!ws->have_result) return FLEX_ESTATE;
    if (b < 0 || b >= ws->nb) return FLEX_EINVAL;
    if (pos) memcpy(pos, &ws->bpos[3 * b], 3 * sizeof *pos);
    if (rot) memcpy(rot, &ws->brot[9 * b], 9 * sizeof *rot);
    return FLEX_OK;
}

flex_status flex_body_jacobian(const flex_ws *ws, int b, double *jv, double *jw)
{
    if (!ws) return FLEX_EINVAL;
    if (!ws->have_result) return FLEX_ESTATE;
    if (b < 0 || b >= ws->nb) return FLEX_EINVAL;
    size_t cnt = 3 * (size_t)ws->n;
    if (jv) memcpy(jv, &ws->jv[cnt * (size_t)b], cnt * sizeof *jv);
    if (jw) memcpy(jw, &ws->jw[cnt * (size_t)b], cnt * sizeof *jw);
    return FLEX_OK;
}
