/* frf.c: frequency responses by modal superposition (docs/model.md, "Frequency response"): output rows for
 * coordinates (condensed ones included: the full-coordinate shapes carry the condensation map)
 * and body motions, and the receptance with modal damping. Uses only the public interface. */
#include "flex.h"

#include <math.h>
#include <string.h>

flex_status flex_output_coord(const flex_ws *ws, int coord, double *row)
{
    int n = flex_ws_ncoords(ws);
    if (!ws || !row) return FLEX_EINVAL;
    if (coord < 0 || coord >= n) return FLEX_EINVAL;
    memset(row, 0, (size_t)n * sizeof *row);
    row[coord] = 1;
    return FLEX_OK;
}

flex_status flex_output_body(const flex_ws *ws, int b, const double dir[3], double *row)
{
    int n = flex_ws_ncoords(ws);
    double jv[3 * FLEX_MAX_COORDS];
    if (!row || !dir) return FLEX_EINVAL;
    flex_status st = flex_body_jacobian(ws, b, jv, NULL);
    if (st) return st;
    for (int c = 0; c < n; c++) row[c] = dir[0] * jv[3 * c] + dir[1] * jv[3 * c + 1] + dir[2] * jv[3 * c + 2];
    return FLEX_OK;
}

flex_status flex_body_directions(const flex_ws *ws, int b, double tangential[3], double radial[3])
{
    double rot[9], nrm[3];
    flex_status st = flex_body_frame(ws, b, NULL, rot);
    if (!st) st = flex_plane_normal(ws, nrm);
    if (st) return st;
    /* radial: in the plane, across the link (normal x link axis); the link axis is the body
     * frame's x */
    double r[3] = { nrm[1] * rot[2] - nrm[2] * rot[1], nrm[2] * rot[0] - nrm[0] * rot[2],
                    nrm[0] * rot[1] - nrm[1] * rot[0] };
    double len = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    if (len < 1e-12) return FLEX_EVALUE;   /* link along the normal: no in-plane direction */
    for (int k = 0; k < 3; k++) {
        if (tangential) tangential[k] = nrm[k];
        if (radial) radial[k] = r[k] / len;
    }
    return FLEX_OK;
}

flex_status flex_frf(const flex_ws *ws, const double *c, const double *b, double zeta, int nw,
                     const double *w, double *re, double *im)
{
    int n = flex_ws_ncoords(ws), nm = flex_nmodes(ws);
    if (!ws || !c || !b || !w || !re || !im || nw < 0 || !(zeta >= 0)) return FLEX_EINVAL;
    double gain[FLEX_MAX_COORDS];   /* (c phi_r)(phi_r^T b) per mode */
    const double *lambda = flex_eigenvalues(ws);
    for (int r = 0; r < nm; r++) {
        const double *phi;
        flex_status st = flex_mode_shape(ws, r, &phi);
        if (st) return st;
        double cp = 0, pb = 0;
        for (int i = 0; i < n; i++) { cp += c[i] * phi[i]; pb += phi[i] * b[i]; }
        gain[r] = cp * pb;
    }
    for (int k = 0; k < nw; k++)   /* within 1e-100..1e100, w^2 neither under- nor overflows */
        if (!(w[k] >= 1e-100 && w[k] <= 1e100)) return FLEX_EINVAL;
    for (int k = 0; k < nw; k++) {
        double hr = 0, hi = 0, w2 = w[k] * w[k];
        for (int r = 0; r < nm; r++) {
            double wr = lambda[r] > 0 ? sqrt(lambda[r]) : 0;
            double a = lambda[r] - w2, d = 2 * zeta * wr * w[k];
            /* gain / (a + i d), scaled so that neither a^2 nor d^2 under- or overflows (a rigid
             * mode at a tiny w is -gain / w^2, not lost) */
            double s = fmax(fabs(a), fabs(d));
            if (s == 0) return FLEX_EVALUE;   /* undamped, exactly at a natural frequency */
            double as = a / s, ds = d / s, den = as * as + ds * ds;
            hr += gain[r] / s * as / den;
            hi -= gain[r] / s * ds / den;
        }
        re[k] = hr;
        im[k] = hi;
    }
    return FLEX_OK;
}
