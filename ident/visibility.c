/* visibility.c: what a swept-sine test can show (docs/model.md, "Identification"). A mode's
 * peak in the response from a torque on joint j to an output c is, with equal modal damping,
 * proportional to |(c phi)(phi_j)| / lambda (times lambda for an acceleration): the mass-
 * normalized residue over the stiffness the mode stands on. Measured against the strongest
 * mode in the swept band, that level says which modes a test cannot show at all (a peak never
 * pairs with those), which it shows poorly (pairing with them costs more, continuously, as
 * does a mode outside the band) and which it should have shown clearly (listed when
 * unmatched). */
#include "ident_impl.h"

#include <math.h>
#include <stdio.h>

/* Below any level a double can express as a ratio of squared shapes: a mode the test cannot
 * reach at all (rigid, unstable or decoupled) */
#define LEVEL_FLOOR_DB (-400.0)
/* A mode this far down has no residue worth the name: its test cannot show it at all */
#define UNREACHED_DB (-200.0)

void ident_default_visibility(fit_opts *o)
{
    o->visible_db = 60;   /* a swept-sine analyser's usual dynamic range */
    o->clear_db = 20;
    o->missed_cost = 0;
}

/* Inside the swept band (band[1] = 0: unbounded above) and outside every excluded range. */
static int in_band(const ident_test *t, double f)
{
    if (f < t->band[0] || (t->band[1] > 0 && f > t->band[1])) return 0;
    for (int i = 0; i < t->nexclude; i++)
        if (f >= t->exclude[i][0] && f <= t->exclude[i][1]) return 0;
    return 1;
}

ident_status ident_test_levels(const flex_ws *ws, const ident_test *t, double factor, double *level_db,
                               unsigned char *band, char *msg)
{
    const flex_arm *arm = flex_ws_arm(ws);
    if (!arm || !t || !level_db || !band || !(factor > 0)) return IDENT_EINVAL;
    int n = flex_ws_ncoords(ws), nm = flex_nmodes(ws), accel, input = flex_arm_joint_input(arm, t->input);
    double row[FLEX_MAX_COORDS];
    if (input < 0) return ident_fail(msg, IDENT_EVALUE, "input tau%d: the arm has %d joints", t->input, flex_arm_njoints(arm));
    ident_status st = ident_output_row(ws, t->output, row, &accel, msg);
    if (st) return st;
    const double *lambda = flex_eigenvalues(ws), *freq = flex_freqs(ws);
    if (!lambda) return ident_fail(msg, IDENT_ESTATE, "no evaluation");
    double strongest = 0, strongest_any = 0;
    for (int m = 0; m < nm; m++) {
        const double *phi;
        if (flex_mode_shape(ws, m, &phi) != FLEX_OK) return ident_fail(msg, IDENT_ESTATE, "no mode shapes evaluated");
        band[m] = freq[m] > 0 && in_band(t, freq[m] * factor);
        level_db[m] = 0;   /* the linear level for now */
        if (!(freq[m] > 0)) continue;
        double cp = 0;
        for (int i = 0; i < n; i++) cp += row[i] * phi[i];
        double level = fabs(cp * phi[input]) * (accel ? 1 : 1 / lambda[m]);
        level_db[m] = level;
        strongest_any = fmax(strongest_any, level);
        if (band[m]) strongest = fmax(strongest, level);
    }
    /* no mode in the band: the levels say how far each is from the strongest anywhere */
    double ref = strongest > 0 ? strongest : strongest_any;
    for (int m = 0; m < nm; m++) {
        double l = level_db[m];
        level_db[m] = l > 0 && ref > 0 ? fmax(20 * log10(l / ref), LEVEL_FLOOR_DB) : LEVEL_FLOOR_DB;
    }
    return IDENT_OK;
}

/* How far f lies outside what the test shows, in ln f: below or above the band, or into an
 * excluded range (to its nearer edge); 0 inside. */
static double ln_outside(const ident_test *t, double f)
{
    double r = 0;
    if (f < t->band[0]) r = log(t->band[0] / f);
    else if (t->band[1] > 0 && f > t->band[1]) r = log(f / t->band[1]);
    for (int i = 0; i < t->nexclude; i++)
        if (f > t->exclude[i][0] && f < t->exclude[i][1]) r = fmax(r, fmin(log(f / t->exclude[i][0]), log(t->exclude[i][1] / f)));
    return r;
}

int ident_visible_modes(evaluator *ev, int c, config_eval *ce)
{
    const ident_test *t = ev->d->configs[c].test;
    const fit_opts *o = ev->o;
    if (!t || !(o->visible_db >= 0)) return 0;   /* no test, or pairing by family only */
    double factor = ident_unit_factor(t->unit, flex_arm_omega(ev->arm));
    unsigned char band[FLEX_MAX_COORDS];
    char msg[IDENT_ERRLEN];
    if (ident_test_levels(ev->ws, t, factor, ce->level, band, msg) != IDENT_OK) {
        snprintf(ev->err, sizeof ev->err, "config %s: %.*s", ev->d->configs[c].id, IDENT_ERRLEN - IDENT_IDLEN - 16, msg);
        return -1;
    }
    const double *f = flex_freqs(ev->ws);
    for (int m = 0; m < ce->nmodes; m++) {
        ce->clear[m] = band[m] && ce->level[m] >= -o->clear_db;
        if (!(f[m] > 0) || ce->level[m] <= UNREACHED_DB) { ce->extra[m] = INFINITY; continue; }
        double d = -o->visible_db - ce->level[m], r = ln_outside(t, f[m] * factor);
        ce->extra[m] = (d > 0 ? d * d / (20.0 * 20.0) : 0) + r * r / (0.05 * 0.05);
    }
    return 1;
}
