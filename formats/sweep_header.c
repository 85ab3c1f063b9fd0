/* sweep_header.c: what the header row of a swept-sine export means (docs/file-formats.md,
 * "Swept-sine responses"): each name is matched by meaning, case-insensitively, with its unit
 * in parentheses, brackets or after an underscore; a columns specification overrides the guess.
 * Whatever cannot be told for sure (two candidates, a unit that is not known, no frequency
 * unit) is refused with the list of the columns found, never guessed. */
#include "sweep_impl.h"

#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const struct {
    const char *name;
    int meaning;
} NAMES[] = {
    { "freq", SW_FREQ }, { "frequency", SW_FREQ }, { "f", SW_FREQ },
    { "magnitude", SW_MAG }, { "mag", SW_MAG }, { "amplitude", SW_MAG }, { "|h|", SW_MAG },
    { "phase", SW_PHASE },
    { "re", SW_RE }, { "real", SW_RE }, { "re(h)", SW_RE }, { "real(h)", SW_RE },
    { "im", SW_IM }, { "imag", SW_IM }, { "im(h)", SW_IM }, { "imag(h)", SW_IM },
};

/* Keys of a columns specification; "db" is the magnitude in dB. */
static const struct {
    const char *key;
    int meaning, db;
} KEYS[] = {
    { "freq", SW_FREQ, 0 }, { "mag", SW_MAG, 0 }, { "db", SW_MAG, 1 }, { "phase", SW_PHASE, 0 },
    { "re", SW_RE, 0 }, { "im", SW_IM, 0 },
};

static const char *const MEANING[SW_NMEANINGS] = { "frequency", "magnitude", "phase", "real part", "imaginary part" };
static const char *const KEY_OF[SW_NMEANINGS] = { "freq", "mag", "phase", "re", "im" };

enum { NAMECAP = 96 };

/* One header field: as written (trimmed) and lower-cased, split into a name and a unit. */
typedef struct {
    char raw[NAMECAP];       /* as written, for messages */
    char lower[NAMECAP];     /* the whole field, lower case */
    char name[NAMECAP];      /* before the unit, lower case */
    char unit[NAMECAP];      /* the unit, lower case, "" if none */
    char unit_raw[NAMECAP];  /* the unit as written */
    int meaning;             /* SW_*, -1 if the name is not known */
    int taken;               /* given a meaning by the columns specification */
} field;

static int meaning_of(const char *name)
{
    for (size_t i = 0; i < sizeof NAMES / sizeof NAMES[0]; i++)
        if (strcmp(name, NAMES[i].name) == 0) return NAMES[i].meaning;
    return -1;
}

/* s[0..n) without the blanks around it into out (lower case when lower). */
static void copy_trimmed(char *out, const char *s, size_t n, int lower)
{
    while (n && isspace((unsigned char)*s)) { s++; n--; }
    while (n && isspace((unsigned char)s[n - 1])) n--;
    if (n >= NAMECAP) n = NAMECAP - 1;
    for (size_t i = 0; i < n; i++) out[i] = lower ? (char)tolower((unsigned char)s[i]) : s[i];
    out[n] = '\0';
}

/* "Frequency (Hz)", "Magnitude [dB]", "freq_hz", "Re(H)": the whole field is tried as a name
 * first, so that the parentheses of Re(H) are not taken for a unit. */
static void split_field(const char *text, field *f)
{
    memset(f, 0, sizeof *f);
    copy_trimmed(f->raw, text, strlen(text), 0);
    for (char *c = f->raw; *c; c++)   /* a quoted field may span lines: one line in messages */
        if ((unsigned char)*c < ' ') *c = ' ';
    copy_trimmed(f->lower, text, strlen(text), 1);
    snprintf(f->name, sizeof f->name, "%s", f->lower);
    f->meaning = meaning_of(f->lower);
    if (f->meaning >= 0) return;
    const char *r = f->raw;
    size_t n = strlen(r), name_end = 0, unit_at = 0, unit_end = 0;
    char last = n ? r[n - 1] : 0;
    if (last == ')' || last == ']') {
        char open = last == ')' ? '(' : '[';
        for (size_t i = n - 1; i-- > 1;)
            if (r[i] == open) { name_end = i; unit_at = i + 1; unit_end = n - 1; break; }
    } else if (strchr(r, '_') && strchr(r, '_') > r) {
        name_end = (size_t)(strchr(r, '_') - r);
        unit_at = name_end + 1;
        unit_end = n;
    }
    if (!name_end) return;
    copy_trimmed(f->name, r, name_end, 1);
    copy_trimmed(f->unit_raw, r + unit_at, unit_end - unit_at, 0);
    if (r[name_end] == '_')
        for (char *c = f->unit_raw; *c; c++)
            if (*c == '_') *c = '/';   /* freq_rad_s */
    copy_trimmed(f->unit, f->unit_raw, strlen(f->unit_raw), 1);
    f->meaning = meaning_of(f->name);
}

/* ---------------------------------------------------------------- units */

static void squeeze(char *out, size_t cap, const char *u)
{
    size_t k = 0;
    for (; *u && k + 1 < cap; u++)
        if (*u != ' ') out[k++] = *u;
    out[k] = '\0';
}

/* 1 known (unit and scale set), 0 no unit, -1 not a frequency unit. */
static int freq_unit(const char *u, ident_unit *unit, double *scale)
{
    char s[NAMECAP];
    squeeze(s, sizeof s, u);
    *scale = 1;
    if (!*s) return 0;
    if (strcmp(s, "hz") == 0) { *unit = IDENT_UNIT_HZ; return 1; }
    if (strcmp(s, "khz") == 0) { *unit = IDENT_UNIT_HZ; *scale = 1000; return 1; }
    if (strcmp(s, "rad/s") == 0 || strcmp(s, "rad/sec") == 0 || strcmp(s, "rads") == 0) { *unit = IDENT_UNIT_RADS; return 1; }
    if (strcmp(s, "norm") == 0) { *unit = IDENT_UNIT_NORM; return 1; }
    return -1;
}

/* Magnitude: 1 dB (dB, dBV, "dB re 1 m/N"), 0 linear (no unit, lin, linear, abs), -1 unknown. */
static int mag_unit(const char *u)
{
    char s[NAMECAP];
    squeeze(s, sizeof s, u);
    if (strstr(s, "db")) return 1;
    if (!*s || strcmp(s, "lin") == 0 || strcmp(s, "linear") == 0 || strcmp(s, "abs") == 0) return 0;
    return -1;
}

/* Phase: 1 degrees, 2 radians, 0 no unit, -1 unknown. */
static int phase_unit(const char *u)
{
    char s[NAMECAP];
    squeeze(s, sizeof s, u);
    if (!*s) return 0;
    if (!strcmp(s, "deg") || !strcmp(s, "degree") || !strcmp(s, "degrees") || !strcmp(s, "\xc2\xb0")) return 1;
    if (!strcmp(s, "rad") || !strcmp(s, "radian") || !strcmp(s, "radians")) return 2;
    return -1;
}

/* ---------------------------------------------------------------- the columns specification */

static fio_status bad_spec(char *msg, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static fio_status bad_spec(char *msg, const char *fmt, ...)
{
    if (msg) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, FIO_ERRLEN, fmt, ap);
        va_end(ap);
    }
    return FIO_ESYNTAX;
}

fio_status sweep_overrides_parse(const char *spec, sweep_overrides *ov, char *msg)
{
    memset(ov, 0, sizeof *ov);
    if (!spec || !*spec) return FIO_OK;
    const char *p = spec;
    int given[SW_NMEANINGS] = { 0 }, polar = 0;
    while (*p) {
        const char *end = strchr(p, ','), *eq = strchr(p, '=');
        if (!end) end = p + strlen(p);
        if (!eq || eq > end || eq == p)
            return bad_spec(msg, "\"%.*s\": expected KEY=NAME (keys freq, mag, db, phase, re, im)",
                          (int)(end - p > 60 ? 60 : end - p), p);
        int k = -1;
        for (size_t i = 0; i < sizeof KEYS / sizeof KEYS[0]; i++)
            if (strlen(KEYS[i].key) == (size_t)(eq - p) && strncmp(p, KEYS[i].key, (size_t)(eq - p)) == 0) k = (int)i;
        if (k < 0)
            return bad_spec(msg, "unknown key \"%.*s\" (keys freq, mag, db, phase, re, im)",
                          (int)(eq - p > 40 ? 40 : eq - p), p);
        int m = KEYS[k].meaning;
        char name[NAMECAP];
        copy_trimmed(name, eq + 1, (size_t)(end - eq - 1), 0);
        if (!*name) return bad_spec(msg, "%s= names no column", KEYS[k].key);
        if (strlen(name) >= FIO_NAMELEN)
            return bad_spec(msg, "%s=%.40s...: a column name has at most %d characters",
                          KEYS[k].key, name, FIO_NAMELEN - 1);
        if (given[m]++)
            return bad_spec(msg, "the %s is given twice (%s=)", MEANING[m], KEYS[k].key);
        snprintf(ov->name[m], sizeof ov->name[m], "%s", name);
        if (m == SW_MAG) ov->mag_db = KEYS[k].db;
        polar |= m == SW_MAG || m == SW_PHASE;
        p = *end ? end + 1 : end;
    }
    if (given[SW_RE] != given[SW_IM])
        return bad_spec(msg, "re= and im= go together");
    if (given[SW_RE] && polar)
        return bad_spec(msg,
                      "either a magnitude (mag= or db=, and phase=) or re= and im=, not both");
    return FIO_OK;
}

fio_status fio_sweep_columns_check(const char *columns, char *msg)
{
    sweep_overrides ov;
    return sweep_overrides_parse(columns, &ov, msg);
}

/* ---------------------------------------------------------------- the header row */

/* What one field means (as chosen, or as its name says), as the message lists it. */
static void describe(const field *f, int role, const sweep_overrides *ov, char *out, size_t cap)
{
    ident_unit u;
    double sc;
    int m = role >= 0 ? role : f->meaning, pu = phase_unit(f->unit), mu = mag_unit(f->unit);
    switch (m) {
    case SW_FREQ:
        if (freq_unit(f->unit, &u, &sc) == 1) snprintf(out, cap, "frequency, %s%s", sc > 1 ? "k" : "", ident_unit_name(u));
        else snprintf(out, cap, "frequency, %s", *f->unit ? "unit not known" : "no unit");
        return;
    case SW_MAG:
        if (role == SW_MAG && ov->name[SW_MAG][0] && (mu < 0 || !*f->unit))   /* the header does not say: the override */
            snprintf(out, cap, "magnitude, %s", ov->mag_db ? "dB" : "linear");
        else snprintf(out, cap, "magnitude, %s", mu == 1 ? "dB" : mu == 0 ? "linear" : "unit not known");
        return;
    case SW_PHASE:
        snprintf(out, cap, "phase, %s", pu == 1 ? "deg" : pu == 2 ? "rad" : pu == 0 ? "no unit" : "unit not known");
        return;
    case SW_RE:
    case SW_IM: snprintf(out, cap, "%s", MEANING[m]); return;
    }
    snprintf(out, cap, "not recognized");
}

/* why += "; columns found: ..." */
static void list_columns(char *why, const field *fs, int n, const int *role, const sweep_overrides *ov)
{
    size_t k = strlen(why);
    k += (size_t)snprintf(why + k, k < FIO_ERRLEN ? FIO_ERRLEN - k : 0, "; columns found:");
    for (int i = 0; i < n && k < FIO_ERRLEN; i++) {
        char d[64];
        describe(&fs[i], role[i], ov, d, sizeof d);
        k += (size_t)snprintf(why + k, FIO_ERRLEN - k, "%s \"%.40s\" (%s)", i ? "," : "", fs[i].raw, d);
    }
}

sweep_verdict sweep_header(const csvr *in, const sweep_overrides *ov, const fio_sweep_opts *opts, sweep_layout *lay,
                           char *why)
{
    int n = csvr_nfields(in);
    field *fs = calloc((size_t)(n > 0 ? n : 1), sizeof *fs);
    int role[CSVR_MAX_FIELDS];
    sweep_verdict v = SW_NOT_HEADER;
    memset(lay, 0, sizeof *lay);
    for (int m = 0; m < SW_NMEANINGS; m++) lay->col[m] = -1;
    why[0] = '\0';
    if (!fs) { snprintf(why, FIO_ERRLEN, "out of memory"); return SW_REFUSED; }
    for (int i = 0; i < n; i++) {
        split_field(csvr_field(in, i), &fs[i]);
        role[i] = -1;
        if (fs[i].raw[0]) lay->ncols = i + 1;
    }
    /* the columns named by the specification */
    int any_override = 0, polar_given = 0, complex_given = 0;
    for (int m = 0; m < SW_NMEANINGS; m++) {
        if (!ov->name[m][0]) continue;
        any_override = 1;
        polar_given |= m == SW_MAG || m == SW_PHASE;
        complex_given |= m == SW_RE || m == SW_IM;
        char want[NAMECAP];
        copy_trimmed(want, ov->name[m], strlen(ov->name[m]), 1);
        int hit = -1, hits = 0;
        for (int pass = 0; pass < 2 && hits == 0; pass++)   /* the whole name, then without its unit */
            for (int i = 0; i < n; i++)
                if (!fs[i].taken && strcmp(pass ? fs[i].name : fs[i].lower, want) == 0) { hit = i; hits++; }
        if (hits == 0) {
            snprintf(why, FIO_ERRLEN, "no column \"%s\" (columns %s=%s)", ov->name[m], m == SW_MAG && ov->mag_db ? "db" : KEY_OF[m],
                     ov->name[m]);
            goto listed;
        }
        if (hits > 1) {
            snprintf(why, FIO_ERRLEN, "columns %s=%s matches %d columns: give the whole name, unit included",
                     m == SW_MAG && ov->mag_db ? "db" : KEY_OF[m], ov->name[m], hits);
            v = SW_REFUSED;
            goto listed;
        }
        fs[hit].taken = 1;
        role[hit] = m;
        lay->col[m] = hit;
    }
    /* the rest by meaning; a response given one way in the specification is not guessed the other */
    int cand[SW_NMEANINGS][2], ncand[SW_NMEANINGS] = { 0 };
    for (int i = 0; i < n; i++) {
        int m = fs[i].meaning;
        if (m < 0 || fs[i].taken || lay->col[m] >= 0) continue;
        if ((m == SW_RE || m == SW_IM) && polar_given) continue;
        if ((m == SW_MAG || m == SW_PHASE) && complex_given) continue;
        if (ncand[m] < 2) cand[m][ncand[m]] = i;
        ncand[m]++;
    }
    for (int m = 0; m < SW_NMEANINGS; m++)
        if (ncand[m] == 1) { lay->col[m] = cand[m][0]; role[cand[m][0]] = m; }
    int has_f = lay->col[SW_FREQ] >= 0 || ncand[SW_FREQ] > 1;
    int has_polar = lay->col[SW_MAG] >= 0 || ncand[SW_MAG] > 1 || lay->col[SW_PHASE] >= 0 || ncand[SW_PHASE] > 1;
    int has_mag = lay->col[SW_MAG] >= 0 || ncand[SW_MAG] > 1;
    int has_re = lay->col[SW_RE] >= 0 || ncand[SW_RE] > 1, has_im = lay->col[SW_IM] >= 0 || ncand[SW_IM] > 1;
    /* a complete header has a frequency and a response; anything less is a preamble line */
    if (!has_f && !has_mag && !has_re && !has_im) {
        snprintf(why, FIO_ERRLEN, "no column with a known name (a frequency and a magnitude, or Re and Im)%s",
                 any_override ? "" : ": name them, e.g. \"freq (Hz)\" and \"magnitude (dB)\", or say which is which with --columns");
        goto listed;
    }
    if (!has_f) { snprintf(why, FIO_ERRLEN, "no frequency column (freq, frequency or f; or --columns freq=NAME)"); goto listed; }
    if (!has_mag && !(has_re && has_im)) {
        snprintf(why, FIO_ERRLEN, has_re || has_im ? "%s without %s (or a magnitude column)"
                                                   : "no magnitude column (magnitude, mag, amplitude or |H|; or Re and Im)",
                 has_re ? "a real part" : "an imaginary part", has_re ? "an imaginary part" : "a real part");
        goto listed;
    }
    /* a complete header: from here on, what cannot be told is refused */
    v = SW_REFUSED;
    for (int m = 0; m < SW_NMEANINGS; m++)
        if (ncand[m] > 1) {
            snprintf(why, FIO_ERRLEN, "%d candidate %s columns, \"%s\" and \"%s\": say which with --columns %s%s",
                     ncand[m], MEANING[m], fs[cand[m][0]].raw, fs[cand[m][1]].raw, m == SW_MAG ? "mag=NAME (or db" : KEY_OF[m],
                     m == SW_MAG ? "=NAME)" : "=NAME");
            goto listed;
        }
    if (has_polar && (has_re || has_im)) {
        snprintf(why, FIO_ERRLEN, "both a magnitude or phase and Re/Im columns: say which to read with --columns "
                                  "(mag= or db=, or re= and im=)");
        goto listed;
    }
    int fc = lay->col[SW_FREQ];
    int fu = freq_unit(fs[fc].unit, &lay->unit, &lay->fscale);
    if (fu < 0) {
        snprintf(why, FIO_ERRLEN, "column \"%s\": \"%s\" is not a frequency unit (Hz, kHz or rad/s)", fs[fc].raw, fs[fc].unit_raw);
        goto listed;
    }
    if (fu == 0) {
        if (!opts->has_unit) {
            snprintf(why, FIO_ERRLEN, "column \"%s\" gives no frequency unit and none was given for this file: "
                                      "write it as \"freq (Hz)\", \"freq_hz\" or \"freq (rad/s)\", or give the unit",
                     fs[fc].raw);
            goto listed;
        }
        lay->unit = opts->unit;
    }
    int mc = lay->col[SW_MAG];
    if (mc >= 0) {
        int mu = mag_unit(fs[mc].unit);
        if (ov->name[SW_MAG][0]) {
            if (mu >= 0 && *fs[mc].unit && mu != ov->mag_db) {
                snprintf(why, FIO_ERRLEN, "columns %s=%s names \"%s\", whose header says %s: use %s=", ov->mag_db ? "db" : "mag",
                         ov->name[SW_MAG], fs[mc].raw, mu ? "dB" : "linear", mu ? "db" : "mag");
                goto listed;
            }
            lay->mag_db = ov->mag_db;
        } else if (mu < 0) {
            snprintf(why, FIO_ERRLEN, "column \"%s\": unit \"%s\" could be dB or linear: say which with --columns db=NAME "
                                      "or mag=NAME (linear)", fs[mc].raw, fs[mc].unit_raw);
            goto listed;
        } else {
            lay->mag_db = mu;
        }
    }
    int pc = lay->col[SW_PHASE];
    if (pc >= 0) {
        int pu = phase_unit(fs[pc].unit);
        if (pu < 0) {
            snprintf(why, FIO_ERRLEN, "column \"%s\": \"%s\" is not a phase unit (deg or rad)", fs[pc].raw, fs[pc].unit_raw);
            goto listed;
        }
        if (pu == 0 && !ov->name[SW_PHASE][0]) {
            snprintf(why, FIO_ERRLEN, "column \"%s\" gives no unit, degrees or radians: write \"phase (deg)\" or "
                                      "\"phase_rad\", or --columns phase=NAME for degrees", fs[pc].raw);
            goto listed;
        }
        lay->phase_rad = pu == 2;
    }
    for (int m = SW_RE; m <= SW_IM; m++) {
        int c = lay->col[m];
        if (c >= 0 && mag_unit(fs[c].unit) == 1) {
            snprintf(why, FIO_ERRLEN, "column \"%s\": a %s is not in dB", fs[c].raw, MEANING[m]);
            goto listed;
        }
    }
    free(fs);
    return SW_HEADER;
listed:
    list_columns(why, fs, n, role, ov);
    free(fs);
    return v;
}

fio_status sweep_number(const char *s, int decimal_comma, double *v)
{
    const char *comma = decimal_comma ? strchr(s, ',') : NULL;
    if (!comma) return fio_parse_double(s, v);
    char buf[80];
    size_t n = strlen(s);
    /* one decimal comma and no point: "1,5"; "1.000,5" (a thousands separator) is not taken */
    if (n >= sizeof buf || strchr(comma + 1, ',') || strchr(s, '.')) return FIO_ESYNTAX;
    memcpy(buf, s, n + 1);
    buf[comma - s] = '.';
    return fio_parse_double(buf, v);
}
