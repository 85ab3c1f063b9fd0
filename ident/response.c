/* response.c: named outputs and their receptance (modal superposition in the model library). */
#include "response.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int ident_output_row(const flex_ws *ws, const flex_arm *arm, const char *name, double *row,
                     int *accel, char *err, size_t errlen)
{
    *accel = 0;
    int c = flex_arm_coord_index(arm, name);
    if (c >= 0) return flex_output_coord(ws, c, row) == FLEX_OK ? 0 : -1;
    const char *dot = strrchr(name, '.');
    char body[64];
    if (dot && (size_t)(dot - name) < sizeof body) {
        snprintf(body, sizeof body, "%.*s", (int)(dot - name), name);
        int b = flex_arm_body_index(arm, body);
        const char *what = dot + 1;
        if (b >= 0 && what[0] == 'a' && what[1]) { *accel = 1; what++; }
        double t[3], r[3], dir[3] = { 0, 0, 0 };
        int ok = b >= 0 && strlen(what) == 1 && strchr("trxyz", what[0]);
        if (ok && (what[0] == 't' || what[0] == 'r')) {
            if (flex_body_directions(ws, b, t, r) != FLEX_OK) {
                snprintf(err, errlen, "output %s: the body's link lies along the plane's normal", name);
                return -1;
            }
            memcpy(dir, what[0] == 't' ? t : r, sizeof dir);
        } else if (ok) {
            dir[what[0] - 'x'] = 1;
        }
        if (ok) return flex_output_body(ws, b, dir, row) == FLEX_OK ? 0 : -1;
    }
    int k = snprintf(err, errlen, "unknown output \"%s\"; outputs are the coordinates", name);
    for (int i = 0; i < flex_arm_ncoords(arm) && k > 0 && (size_t)k < errlen; i++)
        k += snprintf(err + k, errlen - (size_t)k, " %s", flex_arm_coord_name(arm, i));
    if (k > 0 && (size_t)k < errlen && flex_arm_nbodies(arm) > 0)
        snprintf(err + k, errlen - (size_t)k, " and BODY.t|r|x|y|z, BODY.at|ar|ax|ay|az for the bodies %s%s",
                 flex_arm_body_name(arm, 0), flex_arm_nbodies(arm) > 1 ? ", ..." : "");
    return -1;
}

int ident_response(const flex_ws *ws, const flex_arm *arm, int joint, const char *name, double zeta,
                   int nw, const double *w, double *mag, double *phase_deg, char *err, size_t errlen)
{
    int n = flex_ws_ncoords(ws), accel, input = flex_arm_joint_input(arm, joint);
    double row[FLEX_MAX_COORDS], b[FLEX_MAX_COORDS] = { 0 };
    if (input < 0) { snprintf(err, errlen, "input tau%d: the arm has %d joints", joint, flex_arm_njoints(arm)); return -1; }
    if (ident_output_row(ws, arm, name, row, &accel, err, errlen)) return -1;
    b[input] = 1;
    /* an output the input does not reach (the other family) is refused, not printed as -inf dB */
    double couple = 0, scale = 0, rn = 0, bn = 1;
    for (int i = 0; i < n; i++) rn += row[i] * row[i];
    rn = sqrt(rn);
    for (int m = 0; m < flex_nmodes(ws); m++) {
        const double *phi = flex_mode_shape(ws, m);
        double cp = 0, pb = phi[input], pn = 0;
        for (int i = 0; i < n; i++) { cp += row[i] * phi[i]; pn += phi[i] * phi[i]; }
        couple += fabs(cp * pb);
        scale += rn * pn * bn;
    }
    if (!(couple > 1e-12 * scale)) {
        snprintf(err, errlen, "%s does not respond to tau%d here (decoupled: another family, or locked)", name, joint);
        return -1;
    }
    double *re = malloc(2 * (size_t)nw * sizeof *re);
    if (!re) { snprintf(err, errlen, "out of memory"); return -1; }
    double *im = re + nw;
    flex_status st = flex_frf(ws, row, b, zeta, nw, w, re, im);
    if (st != FLEX_OK) {
        if (st == FLEX_EVALUE) snprintf(err, errlen, "%s: a frequency of the grid is exactly an undamped natural frequency (use --zeta > 0)", name);
        else snprintf(err, errlen, "%s: frequencies must lie between 1e-100 and 1e100 model units", name);
        free(re);
        return -1;
    }
    for (int k = 0; k < nw; k++) {
        double s = accel ? -w[k] * w[k] : 1;   /* acceleration = -w^2 displacement */
        mag[k] = hypot(re[k], im[k]) * fabs(s);
        phase_deg[k] = atan2(s * im[k], s * re[k]) * (180 / 3.14159265358979323846);
        if (phase_deg[k] <= -180) phase_deg[k] += 360;
    }
    free(re);
    return 0;
}

void ident_log_grid(double w0, double w1, int n, double *w)
{
    for (int k = 0; k < n; k++) w[k] = exp(log(w0) + (log(w1) - log(w0)) * k / (n - 1));
    w[n - 1] = w1;
}

void ident_default_band(const flex_ws *ws, double *w0, double *w1)
{
    double lo = INFINITY, hi = 0;
    for (int m = 0; m < flex_nmodes(ws); m++) {
        double f = flex_freq(ws, m);
        if (f > 0) { lo = fmin(lo, f); hi = fmax(hi, f); }
    }
    *w0 = isfinite(lo) ? lo / 10 : 0.1;
    *w1 = hi > 0 ? 2 * hi : 10;
}
