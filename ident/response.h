/* response.h: frequency responses of the model by output name (interface.md, "flexid bode"):
 * coordinates (condensed ones included) and body motions BODY.t|r|x|y|z (displacement along the
 * tangential, radial or a base axis) and BODY.at|ar|ax|ay|az (the accelerations). */
#ifndef IDENT_RESPONSE_H
#define IDENT_RESPONSE_H

#include "flex.h"

#include <stddef.h>

/* Output row for `name` at the workspace's last evaluation; *accel = 1 for accelerations.
 * 0 ok, -1 with a message listing the valid names. */
int ident_output_row(const flex_ws *ws, const flex_arm *arm, const char *name, double *row,
                     int *accel, char *err, size_t errlen);

/* Response of output `name` to a torque on joint `joint` (1-based) at frequencies w[nw] (model
 * units) with modal damping zeta: linear magnitude and phase in degrees (wrapped to
 * (-180, 180]). The workspace must hold an evaluation with FLEX_WANT_SHAPES. 0 ok; -1 with a
 * message (unknown name, or an output the input does not excite: decoupled families). */
int ident_response(const flex_ws *ws, const flex_arm *arm, int joint, const char *name, double zeta,
                   int nw, const double *w, double *mag, double *phase_deg, char *err, size_t errlen);

/* Logarithmic grid of n >= 2 points from w0 to w1 (0 < w0 < w1). */
void ident_log_grid(double w0, double w1, int n, double *w);
/* Default band around the flexible modes of the last evaluation: a tenth of the lowest to twice
 * the highest (0.1 to 10 if there are none). */
void ident_default_band(const flex_ws *ws, double *w0, double *w1);

#endif
