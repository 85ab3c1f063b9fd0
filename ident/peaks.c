/* peaks.c: reading measured peaks (every field checked, configurations consistent) and pairing
 * them with model modes by an exact minimum-cost assignment (model-notes section 6). */
#include "peaks.h"
#include "cli.h"
#include "csvread.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void ident_data_free(ident_data *d)
{
    if (!d) return;
    free(d->peaks);
    free(d->configs);
    free(d->peak_index);
    free(d);
}

ident_data *ident_data_without(const ident_data *d, int config)
{
    ident_data *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    *s = *d;
    s->peaks = malloc((size_t)d->npeaks * sizeof *s->peaks);
    s->configs = malloc((size_t)d->nconfigs * sizeof *s->configs);
    s->peak_index = malloc((size_t)d->npeaks * sizeof *s->peak_index);
    if (!s->peaks || !s->configs || !s->peak_index) { ident_data_free(s); return NULL; }
    s->npeaks = s->nconfigs = 0;
    for (int c = 0; c < d->nconfigs; c++) {
        if (c == config) continue;
        ident_config *nc = &s->configs[s->nconfigs];
        *nc = d->configs[c];
        nc->peak = s->peak_index + s->npeaks;
        for (int k = 0; k < d->configs[c].npeaks; k++) {
            s->peaks[s->npeaks] = d->peaks[d->configs[c].peak[k]];
            s->peaks[s->npeaks].config = s->nconfigs;
            nc->peak[k] = s->npeaks++;
        }
        s->nconfigs++;
    }
    return s;
}

static int grow(void **p, int *cap, int need, size_t size)
{
    if (need <= *cap) return 0;
    int nc = *cap ? 2 * *cap : 64;
    while (nc < need) nc *= 2;
    void *q = realloc(*p, (size_t)nc * size);
    if (!q) return -1;
    *p = q;
    *cap = nc;
    return 0;
}

static const char *trim(const char *s, char *buf, size_t len)
{
    while (*s == ' ' || *s == '\t') s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r')) n--;
    if (n >= len) n = len - 1;
    memcpy(buf, s, n);
    buf[n] = '\0';
    return buf;
}

typedef struct {
    csvr *in;
    char *err;
    size_t errlen;
} reader;

static int bad(reader *rd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int bad(reader *rd, const char *fmt, ...)
{
    int k = snprintf(rd->err, rd->errlen, "%s:%d: ", csvr_path(rd->in), csvr_line(rd->in));
    va_list ap;
    va_start(ap, fmt);
    if (k >= 0 && (size_t)k < rd->errlen) vsnprintf(rd->err + k, rd->errlen - (size_t)k, fmt, ap);
    va_end(ap);
    return -1;
}

ident_data *ident_data_read(const char *path, int njoints, double unit, char *err, size_t errlen)
{
    reader rd = { csvr_open(path, err, errlen), err, errlen };
    if (!rd.in) return NULL;
    ident_data *d = calloc(1, sizeof *d);
    int cap_peaks = 0, cap_configs = 0, ok = 0, got;
    if (!d) { snprintf(err, errlen, "%s: out of memory", path); csvr_close(rd.in); return NULL; }
    snprintf(d->path, sizeof d->path, "%s", csvr_path(rd.in));
    d->njoints = njoints;

    if ((got = csvr_next(rd.in)) <= 0) {
        if (got < 0) snprintf(err, errlen, "%s", csvr_error(rd.in));
        else snprintf(err, errlen, "%s: empty file (expected the header config,theta1_deg,...,family,freq)", d->path);
        goto done;
    }
    snprintf(d->comments, sizeof d->comments, "%s", csvr_comments(rd.in));
    int ncols = csvr_nfields(rd.in), col_theta[FLEX_MAX_JOINTS];
    int col_config = csvr_column(rd.in, "config"), col_family = csvr_column(rd.in, "family");
    int col_freq = csvr_column(rd.in, "freq"), col_sigma = csvr_column(rd.in, "sigma");
    int col_lock = csvr_column(rd.in, "lock"), col_mode = csvr_column(rd.in, "mode");
    const char *missing = col_config < 0 ? "config" : col_family < 0 ? "family" : col_freq < 0 ? "freq" : NULL;
    if (missing) { bad(&rd, "missing column %s", missing); goto done; }
    int missing_joint = cli_angle_columns(rd.in, njoints, col_theta);
    if (missing_joint) { bad(&rd, "missing column theta%d_deg", missing_joint); goto done; }
    d->has_sigma = col_sigma >= 0;

    while ((got = csvr_next(rd.in)) == 1) {
        char buf[IDENT_IDLEN], lerr[200];
        if (csvr_nfields(rd.in) != ncols) {
            bad(&rd, "%d fields, the header has %d", csvr_nfields(rd.in), ncols);
            goto done;
        }
        ident_peak pk = { .line = csvr_line(rd.in) };
        double deg[FLEX_MAX_JOINTS];
        unsigned locks = 0;
        const char *id = csvr_field(rd.in, col_config);
        if (strlen(id) >= IDENT_IDLEN) { bad(&rd, "config id longer than %d characters", IDENT_IDLEN - 1); goto done; }
        id = trim(id, buf, sizeof buf);
        if (!*id) { bad(&rd, "empty config id"); goto done; }
        for (int j = 0; j < njoints; j++)
            if (cli_parse_double(csvr_field(rd.in, col_theta[j]), &deg[j])) {
                bad(&rd, "theta%d_deg \"%.40s\" is not a finite number", j + 1, csvr_field(rd.in, col_theta[j]));
                goto done;
            }
        char fam[8];
        trim(csvr_field(rd.in, col_family), fam, sizeof fam);
        if (strcmp(fam, "t") && strcmp(fam, "r") && *fam) {
            bad(&rd, "family \"%.40s\" must be t, r or empty", csvr_field(rd.in, col_family));
            goto done;
        }
        pk.family = fam[0];
        if (cli_parse_double(csvr_field(rd.in, col_freq), &pk.freq) || !(pk.freq > 0)) {
            bad(&rd, "freq \"%.40s\" is not a positive finite number", csvr_field(rd.in, col_freq));
            goto done;
        }
        pk.freq /= unit;
        if (col_sigma >= 0) {
            char sb[64];
            if (*trim(csvr_field(rd.in, col_sigma), sb, sizeof sb)
                && (cli_parse_double(sb, &pk.sigma) || !(pk.sigma > 0))) {
                bad(&rd, "sigma \"%.40s\" is not a positive finite number", csvr_field(rd.in, col_sigma));
                goto done;
            }
            /* a weight freq/sigma beyond 1e10 would overflow when squared and summed */
            if (pk.sigma > 0 && pk.sigma < 1e-10 * pk.freq * unit) {
                bad(&rd, "sigma %g is below 1e-10 of freq %g", pk.sigma, pk.freq * unit);
                goto done;
            }
            pk.sigma /= unit;
        }
        if (col_lock >= 0 && cli_parse_locks(csvr_field(rd.in, col_lock), njoints, &locks, lerr, sizeof lerr)) {
            bad(&rd, "lock %s", lerr);
            goto done;
        }
        if (col_mode >= 0) {
            char mb[32], *end;
            if (*trim(csvr_field(rd.in, col_mode), mb, sizeof mb)) {
                long m = strtol(mb, &end, 10);
                if (*end || m < 1 || m > FLEX_MAX_COORDS) {
                    bad(&rd, "mode \"%.40s\" must be a model mode number from 1 to %d", mb, FLEX_MAX_COORDS);
                    goto done;
                }
                pk.pin = (int)m;
            }
        }
        /* find the config: usually the last one, rows of a config being together */
        int c = d->nconfigs - 1;
        if (c < 0 || strcmp(d->configs[c].id, id) != 0)
            for (c = 0; c < d->nconfigs && strcmp(d->configs[c].id, id) != 0; c++) {}
        if (c == d->nconfigs) {
            if (grow((void **)&d->configs, &cap_configs, c + 1, sizeof *d->configs)) { bad(&rd, "out of memory"); goto done; }
            ident_config *nc = &d->configs[d->nconfigs++];
            memset(nc, 0, sizeof *nc);
            snprintf(nc->id, sizeof nc->id, "%s", id);
            memcpy(nc->deg, deg, sizeof deg);
            nc->locks = locks;
            nc->line = pk.line;
        } else {
            ident_config *oc = &d->configs[c];
            for (int j = 0; j < njoints; j++)
                if (fabs(oc->deg[j] - deg[j]) > 1e-9 * fmax(1, fabs(deg[j]))) {
                    bad(&rd, "config %s: theta%d_deg %g conflicts with %g on line %d", id, j + 1, deg[j],
                        oc->deg[j], oc->line);
                    goto done;
                }
            if (oc->locks != locks) { bad(&rd, "config %s: lock conflicts with line %d", id, oc->line); goto done; }
        }
        if (d->configs[c].npeaks == IDENT_MAX_PEAKS_PER_CONFIG) {
            bad(&rd, "config %s has more than %d peaks", id, IDENT_MAX_PEAKS_PER_CONFIG);
            goto done;
        }
        d->configs[c].npeaks++;
        pk.config = c;
        if (grow((void **)&d->peaks, &cap_peaks, d->npeaks + 1, sizeof *d->peaks)) { bad(&rd, "out of memory"); goto done; }
        d->peaks[d->npeaks++] = pk;
    }
    if (got < 0) { snprintf(err, errlen, "%s", csvr_error(rd.in)); goto done; }
    if (d->npeaks == 0) { snprintf(err, errlen, "%s: no peaks (header only)", d->path); goto done; }
    /* peak lists per config, in input order */
    d->peak_index = malloc((size_t)d->npeaks * sizeof *d->peak_index);
    if (!d->peak_index) { snprintf(err, errlen, "%s: out of memory", d->path); goto done; }
    int off = 0;
    for (int c = 0; c < d->nconfigs; c++) {
        d->configs[c].peak = d->peak_index + off;
        off += d->configs[c].npeaks;
        d->configs[c].npeaks = 0;
    }
    for (int k = 0; k < d->npeaks; k++) {
        ident_config *c = &d->configs[d->peaks[k].config];
        c->peak[c->npeaks++] = k;
    }
    ok = 1;
done:
    csvr_close(rd.in);
    if (!ok) { ident_data_free(d); return NULL; }
    return d;
}

/* A peak may pair with a flexible, stable mode of its family (or its pinned mode). */
static int pair_usable(const ident_peak *pk, int m, const double *freq, const char *family)
{
    return freq[m] > 0 && (!pk->family || pk->family == family[m]) && (!pk->pin || pk->pin == m + 1);
}

double ident_pair_config(const ident_data *d, const ident_config *c, const double *weight,
                         int nmodes, const double *freq, const char *family, int *mode_of)
{
    /* columns: the model modes, then one "unpaired" column per peak; a forbidden pair costs
     * more than leaving the peak unpaired, so the assignment never picks it */
    enum { FORBIDDEN = 1000 };
    int np = c->npeaks, ncol = nmodes + np;
    double cost[IDENT_MAX_PEAKS_PER_CONFIG * (FLEX_MAX_COORDS + IDENT_MAX_PEAKS_PER_CONFIG)];
    int col_of[IDENT_MAX_PEAKS_PER_CONFIG];
    if (nmodes > FLEX_MAX_COORDS) nmodes = FLEX_MAX_COORDS, ncol = nmodes + np;
    for (int i = 0; i < np * ncol; i++) {   /* one pass, row-major */
        int k = i / ncol, m = i % ncol;
        const ident_peak *pk = &d->peaks[c->peak[k]];
        double w = weight[c->peak[k]];
        if (m >= nmodes) { cost[i] = w * w * IDENT_UNPAIRED_COST; continue; }
        double rel = (freq[m] - pk->freq) / pk->freq;
        cost[i] = pair_usable(pk, m, freq, family) ? w * w * rel * rel : FORBIDDEN * (1 + w * w);
    }
    if (flex_assign(np, ncol, cost, col_of) != FLEX_OK)   /* a cost not finite: pair nothing */
        for (int k = 0; k < np; k++) col_of[k] = nmodes;
    double total = 0;
    for (int k = 0; k < np; k++) {
        int m = col_of[k];
        if (m >= nmodes || !pair_usable(&d->peaks[c->peak[k]], m, freq, family)) {
            mode_of[k] = -1;
            double w = weight[c->peak[k]];
            total += w * w * IDENT_UNPAIRED_COST;
        } else {
            mode_of[k] = m;
            total += cost[k * ncol + m];
        }
    }
    return total;
}
