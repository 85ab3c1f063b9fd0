/* data.c: measured peaks in memory, grouped by configuration, built one call at a time and
 * checked as they come (so a reader of any file format only translates fields); configuration
 * ids are found through a hash table, so large campaigns read in linear time. */
#include "ident_impl.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

ident_status ident_fail(char *buf, ident_status st, const char *fmt, ...)
{
    if (!buf) return st;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, IDENT_ERRLEN, fmt, ap);
    va_end(ap);
    return st;
}

const char *ident_strerror(ident_status st)
{
    switch (st) {
    case IDENT_OK: return "success";
    case IDENT_EINVAL: return "invalid argument";
    case IDENT_ENOMEM: return "out of memory";
    case IDENT_EVALUE: return "value out of range";
    case IDENT_ELIMIT: return "limit exceeded";
    case IDENT_ENAME: return "unknown name";
    case IDENT_EMODEL: return "the model could not be evaluated";
    case IDENT_ENOPOINT: return "no finite point found";
    case IDENT_ENLOPT: return "NLopt failure";
    case IDENT_ESTATE: return "no result: run first";
    }
    return "unknown status";
}

#define fail(d, ...) ident_fail((d)->errmsg, __VA_ARGS__)

ident_data *ident_data_new(int njoints)
{
    if (njoints < 1 || njoints > FLEX_MAX_JOINTS) return NULL;
    ident_data *d = calloc(1, sizeof *d);
    if (d) d->njoints = njoints;
    return d;
}

void ident_data_free(ident_data *d)
{
    if (!d) return;
    for (int c = 0; c < d->nconfigs; c++) {
        free(d->configs[c].peak);
        free(d->configs[c].test);
    }
    free(d->configs);
    free(d->peaks);
    free(d->hash);
    free(d->source);
    free(d->provenance);
    free(d);
}

const char *ident_data_errmsg(const ident_data *d) { return d ? d->errmsg : ""; }
int ident_data_njoints(const ident_data *d) { return d ? d->njoints : 0; }
int ident_data_nconfigs(const ident_data *d) { return d ? d->nconfigs : 0; }
int ident_data_npeaks(const ident_data *d) { return d ? d->npeaks : 0; }
const char *ident_data_source(const ident_data *d) { return d && d->source ? d->source : ""; }
const char *ident_data_provenance(const ident_data *d) { return d && d->provenance ? d->provenance : ""; }

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *p = malloc(n);
    if (p) memcpy(p, s, n);
    return p;
}

ident_status ident_data_set_source(ident_data *d, const char *source, const char *provenance)
{
    if (!d) return IDENT_EINVAL;
    d->errmsg[0] = '\0';
    char *s = dup_string(source ? source : ""), *p = dup_string(provenance ? provenance : "");
    if (!s || !p) { free(s); free(p); return fail(d, IDENT_ENOMEM, "out of memory"); }
    free(d->source);
    free(d->provenance);
    d->source = s;
    d->provenance = p;
    return IDENT_OK;
}

/* ---------------------------------------------------------------- ids */

static uint32_t hash_of(const char *s)
{
    uint32_t h = 2166136261u;   /* FNV-1a */
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

/* The slot of id: where it is, or the empty slot where it would go. */
static int slot_of(const ident_data *d, const char *id)
{
    uint32_t mask = (uint32_t)d->hash_size - 1;
    for (uint32_t i = hash_of(id) & mask;; i = (i + 1) & mask) {
        int c = d->hash[i] - 1;
        if (c < 0 || strcmp(d->configs[c].id, id) == 0) return (int)i;
    }
}

static int rehash(ident_data *d, int size)
{
    int *h = calloc((size_t)size, sizeof *h);
    if (!h) return -1;
    free(d->hash);
    d->hash = h;
    d->hash_size = size;
    for (int c = 0; c < d->nconfigs; c++) d->hash[slot_of(d, d->configs[c].id)] = c + 1;
    return 0;
}

int ident_data_find_config(const ident_data *d, const char *id)
{
    if (!d || !id || d->hash_size == 0) return -1;
    return d->hash[slot_of(d, id)] - 1;
}

/* ---------------------------------------------------------------- building */

static int grow(void **p, int *cap, int need, size_t size)
{
    if (need <= *cap) return 0;
    int nc = *cap ? 2 * *cap : 16;
    while (nc < need) nc *= 2;
    void *q = realloc(*p, (size_t)nc * size);
    if (!q) return -1;
    *p = q;
    *cap = nc;
    return 0;
}

ident_status ident_data_add_config(ident_data *d, const char *id, const double *deg, unsigned locks,
                                   int line, int *index)
{
    if (!d || !id || !deg) return IDENT_EINVAL;
    d->errmsg[0] = '\0';
    if (!*id) return fail(d, IDENT_EVALUE, "empty config id");
    if (strlen(id) >= IDENT_IDLEN) return fail(d, IDENT_EVALUE, "config id longer than %d characters", IDENT_IDLEN - 1);
    for (int j = 0; j < d->njoints; j++)
        if (!isfinite(deg[j])) return fail(d, IDENT_EVALUE, "config %s: theta%d_deg is not finite", id, j + 1);
    if (d->njoints < (int)(8 * sizeof locks) && locks >> d->njoints)
        return fail(d, IDENT_EVALUE, "config %s: lock names a joint beyond %d", id, d->njoints);
    if (ident_data_find_config(d, id) >= 0) return fail(d, IDENT_EVALUE, "config %s given twice", id);
    if (grow((void **)&d->configs, &d->cap_configs, d->nconfigs + 1, sizeof *d->configs)
        || (2 * (d->nconfigs + 1) > d->hash_size && rehash(d, d->hash_size ? 2 * d->hash_size : 64)))
        return fail(d, IDENT_ENOMEM, "out of memory");
    data_config *c = &d->configs[d->nconfigs];
    memset(c, 0, sizeof *c);
    snprintf(c->id, sizeof c->id, "%s", id);
    memcpy(c->deg, deg, (size_t)d->njoints * sizeof *deg);
    c->locks = locks;
    c->line = line;
    d->hash[slot_of(d, id)] = ++d->nconfigs;
    if (index) *index = d->nconfigs - 1;
    return IDENT_OK;
}

ident_status ident_data_add_peak(ident_data *d, int config, const ident_peak *p)
{
    if (!d || !p || config < 0 || config >= d->nconfigs) return IDENT_EINVAL;
    d->errmsg[0] = '\0';
    data_config *c = &d->configs[config];
    if (!(p->freq > 0 && p->freq <= IDENT_FREQ_MAX))
        return fail(d, IDENT_EVALUE, "freq %g is not a positive number of at most 1e50", p->freq);
    if (p->unit != IDENT_UNIT_NORM && p->unit != IDENT_UNIT_HZ && p->unit != IDENT_UNIT_RADS)
        return fail(d, IDENT_EVALUE, "unknown frequency unit");
    if (!(p->sigma >= 0 && p->sigma <= IDENT_FREQ_MAX))
        return fail(d, IDENT_EVALUE, "sigma %g is not a number from 0 to 1e50", p->sigma);
    /* a weight freq/sigma beyond 1e10 would overflow when squared and summed */
    if (p->sigma > 0 && p->sigma < 1e-10 * p->freq)
        return fail(d, IDENT_EVALUE, "sigma %g is below 1e-10 of freq %g", p->sigma, p->freq);
    if (p->family && p->family != 't' && p->family != 'r' && p->family != 'x')
        return fail(d, IDENT_EVALUE, "family must be t, r, x or empty");
    if (p->pin < 0 || p->pin > FLEX_MAX_COORDS)
        return fail(d, IDENT_EVALUE, "mode %d must be a model mode number from 1 to %d", p->pin, FLEX_MAX_COORDS);
    if (c->npeaks == IDENT_MAX_PEAKS_PER_CONFIG)
        return fail(d, IDENT_ELIMIT, "config %s has more than %d peaks", c->id, IDENT_MAX_PEAKS_PER_CONFIG);
    if (grow((void **)&d->peaks, &d->cap_peaks, d->npeaks + 1, sizeof *d->peaks)
        || grow((void **)&c->peak, &c->cap, c->npeaks + 1, sizeof *c->peak))
        return fail(d, IDENT_ENOMEM, "out of memory");
    d->peaks[d->npeaks] = (data_peak){ *p, config };
    c->peak[c->npeaks++] = d->npeaks++;
    return IDENT_OK;
}

ident_status ident_data_set_test(ident_data *d, int config, const ident_test *t)
{
    if (!d || !t || config < 0 || config >= d->nconfigs) return IDENT_EINVAL;
    d->errmsg[0] = '\0';
    data_config *c = &d->configs[config];
    if (t->input < 1 || t->input > d->njoints)
        return fail(d, IDENT_EVALUE, "config %s: input tau%d, the arm has %d joints", c->id, t->input, d->njoints);
    if (!t->output[0] || !memchr(t->output, '\0', sizeof t->output))
        return fail(d, IDENT_EVALUE, "config %s: output name empty or longer than %d characters", c->id, IDENT_OUTPUT_LEN - 1);
    if (t->unit != IDENT_UNIT_NORM && t->unit != IDENT_UNIT_HZ && t->unit != IDENT_UNIT_RADS)
        return fail(d, IDENT_EVALUE, "config %s: unknown frequency unit", c->id);
    if (!(t->band[0] >= 0) || !isfinite(t->band[1]) || !(t->band[1] == 0 || t->band[1] > t->band[0]))
        return fail(d, IDENT_EVALUE, "config %s: band %g to %g is not a range of frequencies", c->id, t->band[0], t->band[1]);
    if (t->nexclude < 0 || t->nexclude > IDENT_MAX_EXCLUDE)
        return fail(d, IDENT_ELIMIT, "config %s: more than %d excluded ranges", c->id, IDENT_MAX_EXCLUDE);
    for (int i = 0; i < t->nexclude; i++)
        if (!(t->exclude[i][0] >= 0) || !isfinite(t->exclude[i][1]) || !(t->exclude[i][1] > t->exclude[i][0]))
            return fail(d, IDENT_EVALUE, "config %s: excluded range %g-%g is not a range of frequencies", c->id,
                        t->exclude[i][0], t->exclude[i][1]);
    if (!c->test && !(c->test = malloc(sizeof *c->test))) return fail(d, IDENT_ENOMEM, "out of memory");
    *c->test = *t;
    return IDENT_OK;
}

const ident_test *ident_data_test(const ident_data *d, int config)
{
    return d && config >= 0 && config < d->nconfigs ? d->configs[config].test : NULL;
}

ident_status ident_data_copy_config(ident_data *dst, const ident_data *src, int c, int *ci)
{
    const data_config *dc = &src->configs[c];
    ident_status st = ident_data_add_config(dst, dc->id, dc->deg, dc->locks, dc->line, ci);
    if (!st && dc->test) st = ident_data_set_test(dst, *ci, dc->test);
    return st;
}

/* Configuration c of src with its peaks, added to dst. */
static ident_status copy_with_peaks(ident_data *dst, const ident_data *src, int c)
{
    const data_config *dc = &src->configs[c];
    int ci;
    ident_status st = ident_data_copy_config(dst, src, c, &ci);
    for (int k = 0; !st && k < dc->npeaks; k++) st = ident_data_add_peak(dst, ci, &src->peaks[dc->peak[k]].p);
    return st;
}

ident_data *ident_data_without(const ident_data *d, int config)
{
    if (!d) return NULL;
    ident_data *s = ident_data_new(d->njoints);
    if (!s || ident_data_set_source(s, ident_data_source(d), ident_data_provenance(d))) goto fail;
    for (int c = 0; c < d->nconfigs; c++) {
        if (c != config && copy_with_peaks(s, d, c)) goto fail;
    }
    return s;
fail:
    ident_data_free(s);
    return NULL;
}

/* ---------------------------------------------------------------- views */

ident_status ident_data_config(const ident_data *d, int c, ident_config *out)
{
    if (!d || !out || c < 0 || c >= d->nconfigs) return IDENT_EINVAL;
    const data_config *dc = &d->configs[c];
    *out = (ident_config){ dc->id, dc->deg, dc->locks, dc->npeaks, dc->peak, dc->line };
    return IDENT_OK;
}

const ident_peak *ident_data_peak(const ident_data *d, int k)
{
    return d && k >= 0 && k < d->npeaks ? &d->peaks[k].p : NULL;
}

int ident_data_peak_config(const ident_data *d, int k)
{
    return d && k >= 0 && k < d->npeaks ? d->peaks[k].config : -1;
}

int ident_data_active_peaks(const ident_data *d)
{
    int n = 0;
    for (int k = 0; d && k < d->npeaks; k++) n += d->peaks[k].p.family != 'x';
    return n;
}

ident_status ident_data_check_omega(const ident_data *d, double omega_lo, char *msg)
{
    for (int k = 0; k < d->npeaks; k++) {
        const ident_peak *p = &d->peaks[k].p;
        /* f / factor(omega) is largest at the smallest omega; normalized data do not move */
        double v = fmax(p->freq, p->sigma) / ident_unit_factor(p->unit, omega_lo);
        if (v <= IDENT_FREQ_MAX) continue;
        const char *what = p->sigma > p->freq ? "sigma" : "freq";
        double given = fmax(p->freq, p->sigma);
        if (d->source && *d->source && p->line > 0)
            return ident_fail(msg, IDENT_EVALUE, "%s:%d: %s %g %s is %g model units at omega = %g, beyond 1e50",
                              d->source, p->line, what, given, ident_unit_name(p->unit), v, omega_lo);
        return ident_fail(msg, IDENT_EVALUE, "peak %d: %s %g %s is %g model units at omega = %g, beyond 1e50", k + 1,
                          what, given, ident_unit_name(p->unit), v, omega_lo);
    }
    return IDENT_OK;
}

ident_data *ident_data_only(const ident_data *d, int c)
{
    if (!d || c < 0 || c >= d->nconfigs) return NULL;
    ident_data *s = ident_data_new(d->njoints);
    if (!s || copy_with_peaks(s, d, c)) goto fail;
    return s;
fail:
    ident_data_free(s);
    return NULL;
}
