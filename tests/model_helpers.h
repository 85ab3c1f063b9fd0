/* model_helpers.h: one-value views of the model's status-returning getters for the tests: a
 * failed getter gives a value no check accepts (NAN, '?', NULL), so the test fails there. */
#ifndef MODEL_HELPERS_H
#define MODEL_HELPERS_H

#include "flex.h"

#include <math.h>

static inline double mode_freq(const flex_ws *ws, int m)
{
    double f;
    return flex_mode_freq(ws, m, &f) == FLEX_OK ? f : NAN;
}

static inline int mode_family(const flex_ws *ws, int m)
{
    flex_family fam;
    return flex_mode_family(ws, m, &fam) == FLEX_OK ? (int)fam : '?';
}

static inline double mode_tshare(const flex_ws *ws, int m)
{
    double s;
    return flex_mode_tshare(ws, m, &s) == FLEX_OK ? s : NAN;
}

static inline const double *mode_shape(const flex_ws *ws, int m)
{
    const double *p;
    return flex_mode_shape(ws, m, &p) == FLEX_OK ? p : NULL;
}

static inline double param_value(const flex_arm *arm, int i)
{
    double v;
    return flex_arm_param_value(arm, i, &v) == FLEX_OK ? v : NAN;
}

#endif
