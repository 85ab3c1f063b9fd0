/* peakfit.c: local modal fits of a measured complex response around a resonance (docs/peaks.md):
 * one or two modes a_r / (s^2 + 2 zeta_r w_r s + w_r^2) plus residual terms c + e / s^2 for the
 * modes above and below the band. A rational-fraction start (Levy's linearization with
 * Sanathanan-Koerner reweighting) is polished by weighted nonlinear least squares, separated
 * (Golub-Pereyra variable projection): NLopt searches the poles, a Householder QR (LAPACK's
 * dgeqrf) solves the linear numerators and residual at each trial; the covariance comes from
 * the full Jacobian. Only LAPACK routines that need no Fortran runtime are called (the static
 * reference LAPACK is linked without one: dormqr, dgels, dtrtri and dhseqr would need it). */
#include "peak_impl.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* LAPACK's error handler, as model/reduce.c defines it (reference LAPACK's XERBLA prints and
 * stops the program, and needs the Fortran runtime). Weak here: a program that links the peak
 * estimator without the model's reduction still gets a quiet one, and one that links both gets
 * reduce.c's. LAPACKE checks arguments first; an illegal one is a programmer error. */
void xerbla_(const char *name, const int *info, size_t name_len);
__attribute__((weak)) void xerbla_(const char *name, const int *info, size_t name_len)
{
    (void)name;
    (void)info;
    (void)name_len;
}

struct pf_ws {
    int nmax;
    double *a;        /* 2 nmax x PF_MAX_PARAMS, column-major: design matrix, Jacobian */
    double *rhs;      /* 2 nmax */
    double *work;     /* LAPACK work */
    lapack_int lwork;
    double tau[PF_MAX_PARAMS];
    /* the problem the objective sees */
    const pf_band *band;
    int nmodes;
    double coef[2 * PF_MAX_PARAMS];
};

pf_ws *pf_ws_new(int nmax)
{
    if (nmax < 1) return NULL;
    pf_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    ws->nmax = nmax;
    size_t rows = 2 * (size_t)nmax;
    ws->a = malloc(rows * PF_MAX_PARAMS * sizeof *ws->a);
    ws->rhs = malloc(rows * sizeof *ws->rhs);
    /* what dgeqrf asks for on the largest problem */
    double q = 0;
    lapack_int m = (lapack_int)rows, n = PF_MAX_PARAMS;
    if (!ws->a || !ws->rhs || LAPACKE_dgeqrf_work(LAPACK_COL_MAJOR, m, n, ws->a, m, ws->tau, &q, -1)) {
        pf_ws_free(ws);
        return NULL;
    }
    ws->lwork = (lapack_int)fmax(q, 64);
    ws->work = malloc((size_t)ws->lwork * sizeof *ws->work);
    if (!ws->work) { pf_ws_free(ws); return NULL; }
    return ws;
}

void pf_ws_free(pf_ws *ws)
{
    if (!ws) return;
    free(ws->a);
    free(ws->rhs);
    free(ws->work);
    free(ws);
}

static double complex denom(double w, double z, double complex s) { return s * s + 2 * z * w * s + w * w; }

double complex pf_mode_term(const pf_fit *f, int r, double u)
{
    double complex s = I * u;
    return f->a[r] / denom(f->w[r], f->z[r], s);
}

double complex pf_model(const pf_fit *f, double u)
{
    double complex h = f->c - f->e / (u * u);
    for (int r = 0; r < f->nmodes; r++) h += pf_mode_term(f, r, u);
    return h;
}

/* Row pair (2k, 2k+1) of column `col`: the real and imaginary parts of g v. */
static void put(double *a, int ld, int k, int col, double g, double complex v)
{
    a[(size_t)col * (size_t)ld + 2 * (size_t)k] = g * creal(v);
    a[(size_t)col * (size_t)ld + 2 * (size_t)k + 1] = g * cimag(v);
}

/* Least squares min |A x - rhs| of the rows x cols matrix in ws->a: Householder QR, Q^T rhs
 * applied from the reflectors, then R x = (Q^T rhs)[0, cols). x into ws->rhs[0, cols); returns
 * the residual sum of squares, INFINITY when R is numerically singular. */
static double qr_solve(pf_ws *ws, int rows, int cols)
{
    double *a = ws->a, *b = ws->rhs;
    if (rows <= cols || LAPACKE_dgeqrf_work(LAPACK_COL_MAJOR, rows, cols, a, rows, ws->tau, ws->work, ws->lwork))
        return INFINITY;
    double dmax = 0;
    for (int j = 0; j < cols; j++) dmax = fmax(dmax, fabs(a[(size_t)j * (size_t)rows + (size_t)j]));
    for (int j = 0; j < cols; j++) {
        const double *v = a + (size_t)j * (size_t)rows;
        if (!(fabs(v[j]) > 1e-13 * dmax)) return INFINITY;
        double dot = b[j];
        for (int i = j + 1; i < rows; i++) dot += v[i] * b[i];
        dot *= ws->tau[j];
        b[j] -= dot;
        for (int i = j + 1; i < rows; i++) b[i] -= dot * v[i];
    }
    double rss = 0;
    for (int i = cols; i < rows; i++) rss += b[i] * b[i];
    if (LAPACKE_dtrtrs_work(LAPACK_COL_MAJOR, 'U', 'N', 'N', cols, 1, a, rows, b, rows)) return INFINITY;
    return isfinite(rss) ? rss : INFINITY;
}

/* The linear columns of point k from column `col` on: 1/D_r, i/D_r per mode, then 1, i (the
 * residual c) and 1/s^2, i/s^2 (e). */
static void linear_columns(double *a, int ld, int k, int col, const pf_band *b, int m, const double *w, const double *z)
{
    double complex s = I * b->u[k];
    double g = b->g[k];
    for (int r = 0; r < m; r++) {
        double complex phi = 1 / denom(w[r], z[r], s);
        put(a, ld, k, col + 2 * r, g, phi);
        put(a, ld, k, col + 2 * r + 1, g, I * phi);
    }
    put(a, ld, k, col + 2 * m, g, 1);
    put(a, ld, k, col + 2 * m + 1, g, I);
    put(a, ld, k, col + 2 * m + 2, g, 1 / (s * s));
    put(a, ld, k, col + 2 * m + 3, g, I / (s * s));
}

/* The linear part for given poles, columns as linear_columns. The solution into ws->coef;
 * returns the weighted residual sum of squares (INFINITY when the columns are dependent). */
static double linear_solve(pf_ws *ws, const double *w, const double *z)
{
    const pf_band *b = ws->band;
    int m = ws->nmodes, q = 2 * m + 4, ld = 2 * b->n;
    for (int k = 0; k < b->n; k++) {
        double g = b->g[k];
        linear_columns(ws->a, ld, k, 0, b, m, w, z);
        ws->rhs[2 * k] = g * creal(b->y[k]);
        ws->rhs[2 * k + 1] = g * cimag(b->y[k]);
    }
    double rss = qr_solve(ws, ld, q);
    if (isfinite(rss)) memcpy(ws->coef, ws->rhs, (size_t)q * sizeof *ws->coef);
    return rss;
}

/* The poles x = (ln w_r, ln zeta_r) for NLopt: the residual sum of squares at the best linear
 * part. A failed solve is a large finite cost, which BOBYQA handles and infinity it does not. */
static double objective(unsigned n, const double *x, double *grad, void *ctx)
{
    (void)grad;
    pf_ws *ws = ctx;
    double w[PF_MAX_MODES], z[PF_MAX_MODES];
    for (unsigned r = 0; 2 * r < n; r++) { w[r] = exp(x[2 * r]); z[r] = exp(x[2 * r + 1]); }
    double rss = linear_solve(ws, w, z);
    return isfinite(rss) ? rss : 1e300;
}

/* The pole of s^2 + d[1] s + d[0] as (w, zeta): 1 when it is stable and underdamped. */
static int quadratic_pole(const double *d, double *w, double *z)
{
    if (!(d[0] > 0) || !(d[1] > 0) || !(d[1] * d[1] < 4 * d[0])) return 0;
    *w = sqrt(d[0]);
    *z = d[1] / (2 * *w);
    return 1;
}

/* A rational-fraction start for one mode: N(s) - y D(s) = 0 in least squares, D = s^2 + d1 s + d0
 * real, N of degree 2 complex, each point weighted by g / |D_prev(s)| where D_prev is the
 * previous iteration's denominator (Sanathanan-Koerner; the first from the prior pole), which
 * turns Levy's linearized error into the true one as the iterations settle. 1 when the last
 * iteration gave a stable underdamped pole. (Two modes start from their priors: the roots of a
 * quartic would need LAPACK's dhseqr.) */
static int rfp_start(pf_ws *ws, const double *w0, const double *z0, double *w, double *z)
{
    const pf_band *b = ws->band;
    int m = 1, deg = 2 * m, nd = deg, q = nd + 2 * (deg + 1), ld = 2 * b->n;
    if (ld <= q) return 0;
    double d[2] = { 0 };
    int have_d = 0, found = 0;
    for (int iter = 0; iter < 4; iter++) {
        for (int k = 0; k < b->n; k++) {
            double complex s = I * b->u[k], dprev = 1, p = 1, y = b->y[k];
            if (have_d) {
                dprev = 0;
                for (int j = deg; j >= 0; j--) dprev = dprev * s + (j == deg ? 1 : d[j]);
            } else {
                dprev = denom(w0[0], z0[0], s);
            }
            double g = b->g[k] / fmax(cabs(dprev), 1e-300);
            for (int j = 0; j <= deg; j++) {
                if (j < nd) put(ws->a, ld, k, j, g, -y * p);
                put(ws->a, ld, k, nd + 2 * j, g, p);
                put(ws->a, ld, k, nd + 2 * j + 1, g, I * p);
                if (j < deg) p *= s;
            }
            ws->rhs[2 * k] = g * creal(y * p);
            ws->rhs[2 * k + 1] = g * cimag(y * p);
        }
        if (!isfinite(qr_solve(ws, ld, q))) break;
        int finite = 1;
        for (int j = 0; j < nd; j++) finite &= isfinite(ws->rhs[j]);
        if (!finite) break;
        memcpy(d, ws->rhs, (size_t)nd * sizeof *d);
        have_d = 1;
        found = quadratic_pole(d, w, z);
    }
    return found;
}

/* Covariance of the poles from the Jacobian of all parameters (poles and linear part) at the
 * optimum, scaled by the residual variance: QR of the column-scaled Jacobian, R inverted. */
static void covariance(pf_ws *ws, pf_fit *f)
{
    const pf_band *b = ws->band;
    int m = f->nmodes, q = 2 * m + 4, p = 2 * m + q, ld = 2 * b->n;
    double scale[PF_MAX_PARAMS];
    for (int r = 0; r < m; r++) f->var_w[r] = f->var_z[r] = INFINITY;
    f->npar = p;
    f->nres = ld;
    if (ld <= p) return;
    for (int k = 0; k < b->n; k++) {
        double complex s = I * b->u[k];
        double g = b->g[k];
        for (int r = 0; r < m; r++) {
            double complex dd = denom(f->w[r], f->z[r], s);
            put(ws->a, ld, k, 2 * r, g, -f->a[r] * (2 * f->z[r] * s + 2 * f->w[r]) / (dd * dd));
            put(ws->a, ld, k, 2 * r + 1, g, -f->a[r] * (2 * f->w[r] * s) / (dd * dd));
        }
        linear_columns(ws->a, ld, k, 2 * m, b, m, f->w, f->z);
    }
    for (int j = 0; j < p; j++) {
        double nrm = 0;
        for (int i = 0; i < ld; i++) nrm += ws->a[(size_t)j * (size_t)ld + (size_t)i] * ws->a[(size_t)j * (size_t)ld + (size_t)i];
        nrm = sqrt(nrm);
        if (!(nrm > 0)) return;
        scale[j] = nrm;
        for (int i = 0; i < ld; i++) ws->a[(size_t)j * (size_t)ld + (size_t)i] /= nrm;
    }
    if (LAPACKE_dgeqrf_work(LAPACK_COL_MAJOR, ld, p, ws->a, ld, ws->tau, ws->work, ws->lwork)) return;
    /* (J^T J)^-1 = R^-1 R^-T: R^-1 column by column (dtrtrs against the identity) */
    double rinv[PF_MAX_PARAMS * PF_MAX_PARAMS] = { 0 };
    double dmax = 0;
    for (int j = 0; j < p; j++) dmax = fmax(dmax, fabs(ws->a[(size_t)j * (size_t)ld + (size_t)j]));
    /* columns of unit norm: a tiny diagonal of R means a direction the band does not determine */
    for (int j = 0; j < p; j++)
        if (!(fabs(ws->a[(size_t)j * (size_t)ld + (size_t)j]) > 1e-10 * dmax)) return;
    for (int j = 0; j < p; j++) rinv[j * p + j] = 1;
    if (LAPACKE_dtrtrs_work(LAPACK_COL_MAJOR, 'U', 'N', 'N', p, p, ws->a, ld, rinv, p)) return;
    double s2 = f->rss / (ld - p);
    for (int k = 0; k < 2 * m; k++) {
        double v = 0;
        for (int j = k; j < p; j++) v += rinv[j * p + k] * rinv[j * p + k];
        v *= s2 / (scale[k] * scale[k]);
        if (k % 2 == 0) f->var_w[k / 2] = v;
        else f->var_z[k / 2] = v;
    }
}

/* The polish from one start: NLopt's BOBYQA over (ln w, ln zeta) of every mode, inside
 * frequencies a factor 2 around the band and zeta in [1e-5, 0.7]. */
static int polish(pf_ws *ws, int m, const double *w0, const double *z0, pf_fit *f)
{
    const pf_band *b = ws->band;
    double umin = b->u[0], umax = b->u[b->n - 1];
    double x[2 * PF_MAX_MODES], lo[2 * PF_MAX_MODES], hi[2 * PF_MAX_MODES], dx[2 * PF_MAX_MODES];
    double xtol[2 * PF_MAX_MODES];
    for (int r = 0; r < m; r++) {
        lo[2 * r] = log(umin / 2);
        hi[2 * r] = log(2 * umax);
        lo[2 * r + 1] = log(1e-5);
        hi[2 * r + 1] = log(0.7);
        x[2 * r] = fmin(fmax(log(w0[r]), lo[2 * r]), hi[2 * r]);
        x[2 * r + 1] = fmin(fmax(log(z0[r]), lo[2 * r + 1]), hi[2 * r + 1]);
        dx[2 * r] = fmin(0.3, 0.5 * z0[r]);
        dx[2 * r + 1] = 0.3;
        /* far below any sigma the data can support: the fit's optimum, not the search's */
        xtol[2 * r] = 1e-12;
        xtol[2 * r + 1] = 1e-10;
    }
    nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, (unsigned)(2 * m));
    if (!opt) return -1;
    double best = INFINITY;
    nlopt_set_min_objective(opt, objective, ws);
    nlopt_set_lower_bounds(opt, lo);
    nlopt_set_upper_bounds(opt, hi);
    nlopt_set_initial_step(opt, dx);
    nlopt_set_xtol_abs(opt, xtol);
    nlopt_set_ftol_rel(opt, 1e-15);
    nlopt_set_maxeval(opt, 600 * m);
    nlopt_result res = nlopt_optimize(opt, x, &best);
    nlopt_destroy(opt);
    if (res < 0 && res != NLOPT_ROUNDOFF_LIMITED) return -1;
    f->nmodes = m;
    f->at_bound = 0;
    for (int r = 0; r < m; r++) {
        f->w[r] = exp(x[2 * r]);
        f->z[r] = exp(x[2 * r + 1]);
        for (int j = 2 * r; j < 2 * r + 2; j++)
            if (x[j] - lo[j] < 1e-6 || hi[j] - x[j] < 1e-6) f->at_bound = 1;
    }
    f->rss = linear_solve(ws, f->w, f->z);
    if (!isfinite(f->rss)) return -1;
    for (int r = 0; r < m; r++) f->a[r] = ws->coef[2 * r] + I * ws->coef[2 * r + 1];
    f->c = ws->coef[2 * m] + I * ws->coef[2 * m + 1];
    f->e = ws->coef[2 * m + 2] + I * ws->coef[2 * m + 3];
    if (m == 2 && f->w[1] < f->w[0]) {
        /* ascending */
        double t = f->w[0]; f->w[0] = f->w[1]; f->w[1] = t;
        t = f->z[0]; f->z[0] = f->z[1]; f->z[1] = t;
        double complex c = f->a[0]; f->a[0] = f->a[1]; f->a[1] = c;
    }
    covariance(ws, f);
    return 0;
}

int pf_fit_modes(pf_ws *ws, const pf_band *b, int nmodes, const double *w0, const double *z0, pf_fit *out)
{
    if (!ws || !b || b->n > ws->nmax || nmodes < 1 || nmodes > PF_MAX_MODES) return -1;
    ws->band = b;
    ws->nmodes = nmodes;
    for (int r = 0; r < nmodes; r++)
        if (!(w0[r] > 0) || !(z0[r] > 0) || !isfinite(w0[r]) || !isfinite(z0[r])) return -1;
    double w_rfp[PF_MAX_MODES], z_rfp[PF_MAX_MODES];
    const double *starts_w[2] = { NULL, w0 }, *starts_z[2] = { NULL, z0 };
    if (nmodes == 1 && rfp_start(ws, w0, z0, w_rfp, z_rfp)) { starts_w[0] = w_rfp; starts_z[0] = z_rfp; }
    int ok = -1;
    for (int i = 0; i < 2; i++) {
        if (!starts_w[i]) continue;
        pf_fit f;
        memset(&f, 0, sizeof f);
        if (polish(ws, nmodes, starts_w[i], starts_z[i], &f)) continue;
        if (ok || f.rss < out->rss) { *out = f; ok = 0; }
    }
    return ok;
}
