/* response.c: the model's frequency responses by output name (docs/cli.md, "flexid bode"):
 * coordinates (condensed ones included) and body motions; the receptance itself is the model
 * library's modal superposition (flex_frf). */
#include "ident_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

ident_status ident_output_row(const flex_ws *ws, const char *name, double *row, int *accel, char *msg)
{
    const flex_arm *arm = flex_ws_arm(ws);
    if (!arm || !name || !row || !accel) return IDENT_EINVAL;
    *accel = 0;
    int c = flex_arm_coord_index(arm, name);
    if (c >= 0) return flex_output_coord(ws, c, row) == FLEX_OK ? IDENT_OK : IDENT_EINVAL;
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
            if (flex_body_directions(ws, b, t, r) != FLEX_OK)
                return ident_fail(msg, IDENT_EVALUE, "output %s: the body's link lies along the plane's normal", name);
            memcpy(dir, what[0] == 't' ? t : r, sizeof dir);
        } else if (ok) {
            dir[what[0] - 'x'] = 1;
        }
        if (ok) return flex_output_body(ws, b, dir, row) == FLEX_OK ? IDENT_OK : IDENT_EINVAL;
    }
    if (msg) {
        int k = snprintf(msg, IDENT_ERRLEN, "unknown output \"%s\"; outputs are the coordinates", name);
        for (int i = 0; i < flex_arm_ncoords(arm) && k > 0 && k < IDENT_ERRLEN; i++)
            k += snprintf(msg + k, (size_t)(IDENT_ERRLEN - k), " %s", flex_arm_coord_name(arm, i));
        if (k > 0 && k < IDENT_ERRLEN && flex_arm_nbodies(arm) > 0)
            k += snprintf(msg + k, (size_t)(IDENT_ERRLEN - k), " and BODY.t|r|x|y|z, BODY.at|ar|ax|ay|az for the bodies");
        for (int b = 0; b < flex_arm_nbodies(arm) && k > 0 && k < IDENT_ERRLEN; b++)
            k += snprintf(msg + k, (size_t)(IDENT_ERRLEN - k), "%s %s", b ? "," : "", flex_arm_body_name(arm, b));
    }
    return IDENT_ENAME;
}

ident_status ident_response(const flex_ws *ws, int joint, const char *name, double zeta, int nw,
                            const double *w, double *mag, double *phase_deg, char *msg)
{
    const flex_arm *arm = flex_ws_arm(ws);
    if (!arm || !w || !mag || !phase_deg || nw < 0) return IDENT_EINVAL;
    int n = flex_ws_ncoords(ws), accel, input = flex_arm_joint_input(arm, joint);
    double row[FLEX_MAX_COORDS], b[FLEX_MAX_COORDS] = { 0 };
    if (input < 0) return ident_fail(msg, IDENT_EVALUE, "input tau%d: the arm has %d joints", joint, flex_arm_njoints(arm));
    ident_status st = ident_output_row(ws, name, row, &accel, msg);
    if (st) return st;
    b[input] = 1;
    /* an output the input does not reach (the other family) is refused, not printed as -inf dB */
    double couple = 0, scale = 0, rn = 0, bn = 1;
    for (int i = 0; i < n; i++) rn += row[i] * row[i];
    rn = sqrt(rn);
    for (int m = 0; m < flex_nmodes(ws); m++) {
        const double *phi;
        if (flex_mode_shape(ws, m, &phi) != FLEX_OK) return ident_fail(msg, IDENT_EINVAL, "no mode shapes evaluated");
        double cp = 0, pb = phi[input], pn = 0;
        for (int i = 0; i < n; i++) { cp += row[i] * phi[i]; pn += phi[i] * phi[i]; }
        couple += fabs(cp * pb);
        scale += rn * pn * bn;
    }
    if (!(couple > 1e-12 * scale))
        return ident_fail(msg, IDENT_EVALUE, "%s does not respond to tau%d here (decoupled: another family, or locked)",
                          name, joint);
    double *re = malloc(2 * (size_t)(nw > 0 ? nw : 1) * sizeof *re);
    if (!re) return ident_fail(msg, IDENT_ENOMEM, "out of memory");
    double *im = re + nw;
    flex_status fs = flex_frf(ws, row, b, zeta, nw, w, re, im);
    if (fs != FLEX_OK) {
        if (fs == FLEX_EVALUE)
            ident_fail(msg, IDENT_EVALUE, "%s: a frequency of the grid is exactly an undamped natural frequency (use --zeta > 0)", name);
        else ident_fail(msg, IDENT_EVALUE, "%s: frequencies must lie between 1e-100 and 1e100 model units", name);
        free(re);
        return IDENT_EVALUE;
    }
    for (int k = 0; k < nw; k++) {
        double s = accel ? -w[k] * w[k] : 1;   /* acceleration = -w^2 displacement */
        mag[k] = hypot(re[k], im[k]) * fabs(s);
        phase_deg[k] = atan2(s * im[k], s * re[k]) * (180 / FLEX_PI);
        if (phase_deg[k] <= -180) phase_deg[k] += 360;
    }
    free(re);
    return IDENT_OK;
}

void ident_log_grid(double w0, double w1, int n, double *w)
{
    for (int k = 0; k < n; k++) w[k] = exp(log(w0) + (log(w1) - log(w0)) * k / (n - 1));
    w[0] = w0;   /* the ends exactly as given: exp(log(x)) may land beside x, outside a limit */
    w[n - 1] = w1;
}

void ident_default_band(const flex_ws *ws, double *w0, double *w1)
{
    double lo = INFINITY, hi = 0;
    const double *f = flex_freqs(ws);
    for (int m = 0; m < flex_nmodes(ws); m++)
        if (f[m] > 0) { lo = fmin(lo, f[m]); hi = fmax(hi, f[m]); }
    *w0 = isfinite(lo) ? lo / 10 : 0.1;
    *w1 = hi > 0 ? 2 * hi : 10;
}
