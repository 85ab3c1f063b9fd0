/* peak_impl.h: the peak estimator's private pieces, shared by peakfind.c (candidates, the
 * magnitude-only method, the driver) and peakfit.c (local modal fits of the complex response).
 * Frequencies inside a fit are normalized by the candidate's frequency and the response by its
 * magnitude there, so every number the solvers see is of order one. */
#ifndef IDENT_PEAK_IMPL_H
#define IDENT_PEAK_IMPL_H

#include "ident_impl.h"

#include <complex.h>

enum {
    PF_MAX_MODES = 2,
    PF_MAX_PARAMS = 4 * PF_MAX_MODES + 4   /* per mode w, zeta, a (complex); residuals c and e */
};

/* The points of one local fit: s = i u, u = f / fc; y the response / |H(fc)|; g the weight of
 * each point (the inverse of its noise scale). */
typedef struct {
    int n;
    const double *u;
    const double complex *y;
    const double *g;
} pf_band;

/* A local modal model H(s) = sum_r a_r / (s^2 + 2 zeta_r w_r s + w_r^2) + c + e / s^2 (the
 * modes above the band look like a stiffness, those below like a mass) and its weighted
 * least-squares statistics. */
typedef struct {
    int nmodes;
    double w[PF_MAX_MODES], z[PF_MAX_MODES];
    double complex a[PF_MAX_MODES], c, e;
    double rss;                    /* weighted residual sum of squares over the 2n real residuals */
    int nres, npar;                /* 2n and the number of real parameters */
    double var_w[PF_MAX_MODES];    /* covariance of w scaled by rss / (nres - npar); INFINITY if
                                    * the fit does not determine it */
    double var_z[PF_MAX_MODES];
    int at_bound;                  /* a pole ended on the search's bounds */
} pf_fit;

typedef struct pf_ws pf_ws;

/* A workspace for bands of up to nmax points; NULL on allocation failure. */
pf_ws *pf_ws_new(int nmax);
void pf_ws_free(pf_ws *ws);

/* A weighted least-squares fit of nmodes (1 or 2) modes to the band from the guesses w0, z0
 * (a rational-fraction start from them, then a nonlinear polish); 0 when a fit with every pole
 * underdamped and stable was found, -1 otherwise. */
int pf_fit_modes(pf_ws *ws, const pf_band *b, int nmodes, const double *w0, const double *z0, pf_fit *out);

/* The fitted model at u, and the contribution of mode r alone. */
double complex pf_model(const pf_fit *f, double u);
double complex pf_mode_term(const pf_fit *f, int r, double u);

#endif
