/* units.c: frequency units. Data keep the unit they were measured in; the objective converts
 * model frequencies with the arm's current omega, so omega (the absolute scale) can be fitted. */
#include "ident_impl.h"

#include <strings.h>

const char *ident_unit_name(ident_unit u)
{
    switch (u) {
    case IDENT_UNIT_HZ: return "Hz";
    case IDENT_UNIT_RADS: return "rad/s";
    case IDENT_UNIT_NORM: break;
    }
    return "norm";
}

ident_status ident_unit_parse(const char *s, ident_unit *u)
{
    if (!s || !u) return IDENT_EINVAL;
    if (strcasecmp(s, "norm") == 0) *u = IDENT_UNIT_NORM;
    else if (strcasecmp(s, "hz") == 0) *u = IDENT_UNIT_HZ;
    else if (strcasecmp(s, "rad/s") == 0) *u = IDENT_UNIT_RADS;
    else return IDENT_ENAME;
    return IDENT_OK;
}

double ident_unit_factor(ident_unit u, double omega)
{
    switch (u) {
    case IDENT_UNIT_HZ: return omega / (2 * FLEX_PI);
    case IDENT_UNIT_RADS: return omega;
    case IDENT_UNIT_NORM: break;
    }
    return 1;
}
