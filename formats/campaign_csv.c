/* campaign_csv.c: campaign manifests (docs/file-formats.md): one row per swept-sine test, with
 * the pose, the brakes, the input and output, the sweep file relative to the manifest, and
 * optionally the sweep's unit, frequency ranges to ignore and a family. */
#include "formats_impl.h"
#include "csvread.h"

#include <stdlib.h>
#include <string.h>

enum { MAX_TESTS = 100000 };

#define bad(in, msg, ...) fio_at(msg, FIO_ESYNTAX, csvr_path(in), csvr_line(in), __VA_ARGS__)

/* "9.5-9.9 40-60": ranges separated by blanks, each LOW-HIGH with LOW < HIGH, both >= 0. */
static int parse_ranges(const char *s, fio_test *t, char *why, size_t len)
{
    t->nexclude = 0;
    while (*s) {
        while (*s == ' ' || *s == '\t') s++;
        if (!*s) break;
        size_t n = strcspn(s, " \t");
        char tok[96], *dash;
        if (n >= sizeof tok) { snprintf(why, len, "range \"%.40s...\" too long", s); return -1; }
        memcpy(tok, s, n);
        tok[n] = '\0';
        s += n;
        double lo, hi;
        /* the dash after the first character: a range of frequencies has no sign */
        if (!(dash = strchr(tok + 1, '-'))) { snprintf(why, len, "\"%s\" is not LOW-HIGH", tok); return -1; }
        *dash = '\0';
        if (fio_parse_double(tok, &lo) || fio_parse_double(dash + 1, &hi) || !(lo >= 0) || !(hi > lo)) {
            *dash = '-';
            snprintf(why, len, "\"%s\" is not LOW-HIGH with 0 <= LOW < HIGH", tok);
            return -1;
        }
        if (t->nexclude == IDENT_MAX_EXCLUDE) { snprintf(why, len, "more than %d ranges", IDENT_MAX_EXCLUDE); return -1; }
        t->exclude[t->nexclude][0] = lo;
        t->exclude[t->nexclude][1] = hi;
        t->nexclude++;
    }
    return 0;
}

fio_status fio_read_campaign(const char *path, int njoints, fio_test **tests, int *n, char *msg)
{
    char err[FIO_ERRLEN];
    *tests = NULL;
    *n = 0;
    csvr *in = csvr_open(path, err, sizeof err);
    if (!in) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", err); return FIO_EIO; }
    fio_status st = FIO_OK;
    fio_test *t = NULL;
    int cap = 0, got, col_theta[FLEX_MAX_JOINTS];
    if ((got = csvr_next(in)) <= 0) {
        st = FIO_ESYNTAX;
        if (msg && got < 0) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in));
        else fio_at(msg, st, csvr_path(in), 0, "empty file (expected the header test,sweep,theta1_deg,...,lock,input,output)");
        goto done;
    }
    int ncols = csvr_nfields(in);
    int c_test = csvr_column(in, "test"), c_sweep = csvr_column(in, "sweep"), c_lock = csvr_column(in, "lock");
    int c_in = csvr_column(in, "input"), c_out = csvr_column(in, "output"), c_unit = csvr_column(in, "unit");
    int c_excl = csvr_column(in, "exclude"), c_fam = csvr_column(in, "family");
    const char *missing = c_test < 0 ? "test" : c_sweep < 0 ? "sweep" : c_lock < 0 ? "lock" : c_in < 0 ? "input"
                        : c_out < 0 ? "output" : NULL;
    if (csvr_duplicate(in)) { st = bad(in, msg, "column %.60s given twice", csvr_duplicate(in)); goto done; }
    if (missing) { st = bad(in, msg, "missing column %s (a manifest has test,sweep,theta1_deg..theta%d_deg,lock,input,output)",
                            missing, njoints); goto done; }
    int missing_joint = csvr_angle_columns(in, njoints, col_theta);
    if (missing_joint) { st = bad(in, msg, "missing column theta%d_deg", missing_joint); goto done; }
    while ((got = csvr_next(in)) == 1) {
        if (csvr_nfields(in) != ncols) { st = bad(in, msg, "%d fields, the header has %d", csvr_nfields(in), ncols); goto done; }
        if (*n == cap) {
            if (cap >= MAX_TESTS) { st = FIO_ELIMIT; bad(in, msg, "more than %d tests", MAX_TESTS); goto done; }
            int nc = cap ? 2 * cap : 16;
            fio_test *g = realloc(t, (size_t)nc * sizeof *g);
            if (!g) { st = FIO_ENOMEM; fio_at(msg, st, csvr_path(in), 0, "out of memory"); goto done; }
            t = g;
            cap = nc;
        }
        fio_test *x = &t[*n];
        memset(x, 0, sizeof *x);
        x->line = csvr_line(in);
        char buf[FIO_PATHLEN], why[200];
        const char *id = csvr_field(in, c_test);
        if (strlen(id) >= IDENT_IDLEN) { st = bad(in, msg, "test id longer than %d characters", IDENT_IDLEN - 1); goto done; }
        fio_trim(id, x->id, sizeof x->id);
        if (!x->id[0]) { st = bad(in, msg, "empty test id"); goto done; }
        for (int i = 0; i < *n; i++)
            if (strcmp(t[i].id, x->id) == 0) { st = bad(in, msg, "test %s given twice (first on line %d)", x->id, t[i].line); goto done; }
        if (strlen(csvr_field(in, c_sweep)) >= sizeof buf) { st = bad(in, msg, "sweep path too long"); goto done; }
        if (!*fio_trim(csvr_field(in, c_sweep), buf, sizeof buf)) { st = bad(in, msg, "test %s: empty sweep file name", x->id); goto done; }
        /* a manifest on standard input names sweeps relative to the working directory */
        fio_resolve(strcmp(path, "-") ? path : "./-", buf, x->sweep, sizeof x->sweep);
        for (int j = 0; j < njoints; j++)
            if (fio_parse_angle(csvr_field(in, col_theta[j]), &x->deg[j])) {
                st = bad(in, msg, "theta%d_deg \"%.40s\" is not a finite number of degrees (at most 1e9)", j + 1,
                         csvr_field(in, col_theta[j]));
                goto done;
            }
        if (fio_parse_locks(csvr_field(in, c_lock), njoints, &x->locks, why, sizeof why)) { st = bad(in, msg, "lock %s", why); goto done; }
        char word[IDENT_OUTPUT_LEN + 8], *end;
        fio_trim(csvr_field(in, c_in), word, sizeof word);
        long j = strncmp(word, "tau", 3) == 0 ? strtol(word + 3, &end, 10) : 0;
        if (strncmp(word, "tau", 3) || !word[3] || *end || j < 1 || j > njoints) {
            st = bad(in, msg, "input \"%.40s\": tau1 to tau%d (the joint the torque drives)", csvr_field(in, c_in), njoints);
            goto done;
        }
        x->input = (int)j;
        if (strlen(csvr_field(in, c_out)) >= IDENT_OUTPUT_LEN || !*fio_trim(csvr_field(in, c_out), x->output, sizeof x->output)) {
            st = bad(in, msg, "output \"%.40s\": a name of flexid bode --output, up to %d characters", csvr_field(in, c_out),
                     IDENT_OUTPUT_LEN - 1);
            goto done;
        }
        if (c_unit >= 0 && *fio_trim(csvr_field(in, c_unit), word, sizeof word)) {
            if (ident_unit_parse(word, &x->unit)) { st = bad(in, msg, "unit \"%.40s\" must be norm, Hz or rad/s", word); goto done; }
            x->has_unit = 1;
        }
        if (c_excl >= 0 && parse_ranges(csvr_field(in, c_excl), x, why, sizeof why)) { st = bad(in, msg, "exclude %s", why); goto done; }
        if (c_fam >= 0) {
            fio_trim(csvr_field(in, c_fam), word, sizeof word);
            if (*word && strcmp(word, "t") && strcmp(word, "r")) { st = bad(in, msg, "family \"%.40s\" must be t, r or empty", word); goto done; }
            x->family = word[0];
        }
        (*n)++;
    }
    if (got < 0) { st = FIO_ESYNTAX; if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); goto done; }
    if (*n == 0) { st = fio_at(msg, FIO_ESYNTAX, csvr_path(in), 0, "no tests (header only)"); goto done; }
done:
    csvr_close(in);
    if (st) { free(t); *n = 0; }
    else *tests = t;
    return st;
}
