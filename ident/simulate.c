/* simulate.c: synthetic data with known truth, for tests of the identification and for
 * demonstrations: peaks the model predicts at random configurations with normal relative
 * noise, and noise on a computed response. Seeded (splitmix64, rng.h), so a seed names a data
 * set on every platform. */
#include "ident_impl.h"
#include "rng.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ident_sim_s {
    const flex_arm *arm;
    flex_ws *ws;
    unsigned locks;
    uint64_t state;
    double noise;
    char families[3];
    char errmsg[IDENT_ERRLEN];
};

ident_sim *ident_sim_new(const flex_arm *arm, unsigned long long seed, double noise, const char *families,
                         unsigned locks)
{
    /* beyond 0.1 a normal number of this generator (|z| < 8.6) could make 1 + noise z negative */
    if (!arm || !families || !(noise >= 0 && noise <= 0.1) || !*families || strlen(families) > 2
        || strspn(families, "tr") != strlen(families))
        return NULL;
    ident_sim *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->arm = arm;
    s->ws = flex_ws_new(arm);
    s->state = (uint64_t)seed;
    s->noise = noise;
    memcpy(s->families, families, strlen(families) + 1);
    s->locks = locks;
    if (!s->ws || flex_ws_set_locks(s->ws, locks) != FLEX_OK) {
        ident_sim_free(s);
        return NULL;
    }
    return s;
}

void ident_sim_free(ident_sim *s)
{
    if (!s) return;
    flex_ws_free(s->ws);
    free(s);
}

const char *ident_sim_errmsg(const ident_sim *s) { return s ? s->errmsg : ""; }

/* The peaks at deg with the workspace's locks. */
static ident_status peaks_at(ident_sim *s, const double *deg, ident_peak *peaks, int *npeaks)
{
    int nj = flex_arm_njoints(s->arm);
    double th[FLEX_MAX_JOINTS];
    for (int j = 0; j < nj; j++) th[j] = deg[j] * FLEX_DEG;
    *npeaks = 0;
    if (flex_eval(s->ws, th, 0) != FLEX_OK) return ident_fail(s->errmsg, IDENT_EMODEL, "%s", flex_ws_errmsg(s->ws));
    const double *freq = flex_freqs(s->ws);
    const flex_family *family = flex_families(s->ws);
    for (int m = 0; m < flex_nmodes(s->ws); m++) {
        if (freq[m] <= 0 || !strchr(s->families, (char)family[m])) continue;
        double meas = freq[m] * (1 + s->noise * ident_rng_normal(&s->state));
        peaks[(*npeaks)++] = (ident_peak){ meas, IDENT_UNIT_NORM, s->noise * meas, (char)family[m], 0, 0 };
    }
    return IDENT_OK;
}

ident_status ident_sim_next(ident_sim *s, double *deg, ident_peak *peaks, int *npeaks)
{
    if (!s || !deg || !peaks || !npeaks) return IDENT_EINVAL;
    s->errmsg[0] = '\0';
    int nj = flex_arm_njoints(s->arm);
    for (int j = 0; j < nj; j++) {
        double span = j == 0 ? 180 : 150;
        deg[j] = (double)(long)((ident_rng_uniform(&s->state) * 2 - 1) * span * 1e4) / 1e4;
    }
    return peaks_at(s, deg, peaks, npeaks);
}

ident_status ident_sim_at(ident_sim *s, const double *deg, unsigned locks, ident_peak *peaks, int *npeaks)
{
    if (!s || !deg || !peaks || !npeaks) return IDENT_EINVAL;
    s->errmsg[0] = '\0';
    if (flex_ws_set_locks(s->ws, locks) != FLEX_OK) return ident_fail(s->errmsg, IDENT_EVALUE, "%s", flex_ws_errmsg(s->ws));
    ident_status st = peaks_at(s, deg, peaks, npeaks);
    flex_ws_set_locks(s->ws, s->locks);
    return st;
}

void ident_sim_noise(int n, double *mag, double *phase_deg, double noise, unsigned long long seed)
{
    uint64_t state = (uint64_t)seed;
    for (int k = 0; k < n; k++) {
        mag[k] *= fabs(1 + noise * ident_rng_normal(&state));
        phase_deg[k] += noise * ident_rng_normal(&state) * (180 / FLEX_PI);
    }
}
