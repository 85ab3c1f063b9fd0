/* peaks_csv.c: the measured-peaks file (docs/file-formats.md): one row per peak, every field
 * checked, rows of one configuration consistent in angles and locks; the data are built
 * through ident.h, which checks the values once more. A repeated header row (concatenated
 * files) is skipped. */
#include "formats_impl.h"
#include "csvread.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

/* "FILE:LINE: what" for the current row. */
#define bad(in, msg, ...) fio_at(msg, FIO_ESYNTAX, csvr_path(in), csvr_line(in), __VA_ARGS__)

/* The header's fields, kept to recognize a repeated header. */
typedef struct {
    int n;
    char *f[CSVR_MAX_FIELDS];
} header_copy;

static int keep_header(header_copy *h, const csvr *in)
{
    h->n = csvr_nfields(in);
    for (int i = 0; i < h->n; i++) {
        size_t len = strlen(csvr_field(in, i)) + 1;
        if (!(h->f[i] = malloc(len))) return -1;
        memcpy(h->f[i], csvr_field(in, i), len);
    }
    return 0;
}

static void drop_header(header_copy *h)
{
    for (int i = 0; i < h->n; i++) free(h->f[i]);
    h->n = 0;
}

fio_status fio_read_peaks(const char *path, int njoints, ident_unit unit, ident_data **out, char *msg)
{
    char err[FIO_ERRLEN];
    *out = NULL;
    csvr *in = csvr_open(path, err, sizeof err);
    if (!in) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", err); return FIO_EIO; }
    ident_data *d = ident_data_new(njoints);
    header_copy hdr = { 0 };
    fio_status st = FIO_OK;
    int got;
    if (!d) { st = FIO_ENOMEM; if (msg) snprintf(msg, FIO_ERRLEN, "%s: out of memory", csvr_path(in)); goto done; }
    if ((got = csvr_next(in)) <= 0) {
        st = got < 0 ? FIO_ESYNTAX : FIO_ESYNTAX;
        if (msg && got < 0) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in));
        else if (msg) snprintf(msg, FIO_ERRLEN, "%s: empty file (expected the header config,theta1_deg,...,family,freq)", csvr_path(in));
        goto done;
    }
    if (ident_data_set_source(d, csvr_path(in), csvr_comments(in)) || keep_header(&hdr, in)) {
        st = FIO_ENOMEM;
        if (msg) snprintf(msg, FIO_ERRLEN, "%s: out of memory", csvr_path(in));
        goto done;
    }
    int ncols = csvr_nfields(in), col_theta[FLEX_MAX_JOINTS];
    int col_config = csvr_column(in, "config"), col_family = csvr_column(in, "family");
    int col_freq = csvr_column(in, "freq"), col_sigma = csvr_column(in, "sigma");
    int col_lock = csvr_column(in, "lock"), col_mode = csvr_column(in, "mode"), col_unit = csvr_column(in, "unit");
    int col_input = csvr_column(in, "input"), col_output = csvr_column(in, "output");   /* the test: what it can show */
    const char *missing = col_config < 0 ? "config" : col_family < 0 ? "family" : col_freq < 0 ? "freq" : NULL;
    if (csvr_duplicate(in)) { st = bad(in, msg, "column %.60s given twice", csvr_duplicate(in)); goto done; }
    if (missing) { st = bad(in, msg, "missing column %s", missing); goto done; }
    int missing_joint = csvr_angle_columns(in, njoints, col_theta);
    if (missing_joint) { st = bad(in, msg, "missing column theta%d_deg", missing_joint); goto done; }

    while ((got = csvr_next(in)) == 1) {
        char buf[IDENT_IDLEN], lerr[200];
        if (csvr_same_row(in, hdr.f, hdr.n)) continue;   /* a header again: files put together */
        if (csvr_nfields(in) != ncols) { st = bad(in, msg, "%d fields, the header has %d", csvr_nfields(in), ncols); goto done; }
        ident_peak pk = { .line = csvr_line(in), .unit = unit };
        double deg[FLEX_MAX_JOINTS];
        unsigned locks = 0;
        const char *id = csvr_field(in, col_config);
        if (strlen(id) >= IDENT_IDLEN) { st = bad(in, msg, "config id longer than %d characters", IDENT_IDLEN - 1); goto done; }
        id = fio_trim(id, buf, sizeof buf);
        if (!*id) { st = bad(in, msg, "empty config id"); goto done; }
        for (int j = 0; j < njoints; j++)
            if (fio_parse_angle(csvr_field(in, col_theta[j]), &deg[j])) {
                st = bad(in, msg, "theta%d_deg \"%.40s\" is not a finite number of degrees (at most 1e9)", j + 1,
                         csvr_field(in, col_theta[j]));
                goto done;
            }
        char fam[8];
        fio_trim(csvr_field(in, col_family), fam, sizeof fam);
        if (strcmp(fam, "t") && strcmp(fam, "r") && strcmp(fam, "x") && *fam) {
            st = bad(in, msg, "family \"%.40s\" must be t, r, x (ignore the row) or empty", csvr_field(in, col_family));
            goto done;
        }
        pk.family = fam[0];
        if (fio_parse_double(csvr_field(in, col_freq), &pk.freq) || !(pk.freq > 0 && pk.freq <= IDENT_FREQ_MAX)) {
            st = bad(in, msg, "freq \"%.40s\" is not a positive number of at most 1e50", csvr_field(in, col_freq));
            goto done;
        }
        if (col_unit >= 0) {
            char ub[16];
            if (*fio_trim(csvr_field(in, col_unit), ub, sizeof ub) && ident_unit_parse(ub, &pk.unit)) {
                st = bad(in, msg, "unit \"%.40s\" must be norm, Hz or rad/s", csvr_field(in, col_unit));
                goto done;
            }
        }
        if (col_sigma >= 0) {
            char sb[64];
            if (*fio_trim(csvr_field(in, col_sigma), sb, sizeof sb)
                && (fio_parse_double(sb, &pk.sigma) || !(pk.sigma > 0 && pk.sigma <= IDENT_FREQ_MAX))) {
                st = bad(in, msg, "sigma \"%.40s\" is not a positive number of at most 1e50", csvr_field(in, col_sigma));
                goto done;
            }
        }
        if (col_lock >= 0 && fio_parse_locks(csvr_field(in, col_lock), njoints, &locks, lerr, sizeof lerr)) {
            st = bad(in, msg, "lock %s", lerr);
            goto done;
        }
        if (col_mode >= 0) {
            char mb[32], *end;
            if (*fio_trim(csvr_field(in, col_mode), mb, sizeof mb)) {
                long m = strtol(mb, &end, 10);
                if (*end || m < 1 || m > FLEX_MAX_COORDS) {
                    st = bad(in, msg, "mode \"%.40s\" must be a model mode number from 1 to %d", mb, FLEX_MAX_COORDS);
                    goto done;
                }
                pk.pin = (int)m;
            }
        }
        ident_test test = { .unit = pk.unit };
        int tested = 0;
        if (col_input >= 0 && col_output >= 0) {
            char ib[32], *end;
            fio_trim(csvr_field(in, col_input), ib, sizeof ib);
            fio_trim(csvr_field(in, col_output), test.output, sizeof test.output);
            long j = strncmp(ib, "tau", 3) == 0 ? strtol(ib + 3, &end, 10) : 0;
            if (*ib || test.output[0]) {
                if (strncmp(ib, "tau", 3) || !ib[3] || *end || j < 1 || j > njoints) {
                    st = bad(in, msg, "input \"%.40s\": tau1 to tau%d", csvr_field(in, col_input), njoints);
                    goto done;
                }
                if (!test.output[0]) { st = bad(in, msg, "input %s without an output", ib); goto done; }
                test.input = (int)j;
                tested = 1;
            }
        }
        int c = ident_data_find_config(d, id);
        if (c < 0) {
            if (ident_data_add_config(d, id, deg, locks, pk.line, &c)
                || (tested && ident_data_set_test(d, c, &test))) { st = bad(in, msg, "%s", ident_data_errmsg(d)); goto done; }
        } else {
            const ident_test *ot = ident_data_test(d, c);
            if ((ot != NULL) != tested || (ot && (ot->input != test.input || strcmp(ot->output, test.output)))) {
                ident_config oc;
                ident_data_config(d, c, &oc);
                st = bad(in, msg, "config %s: input and output conflict with line %d (one test per configuration)", id, oc.line);
                goto done;
            }
            ident_config oc;
            ident_data_config(d, c, &oc);
            for (int j = 0; j < njoints; j++)
                if (fabs(oc.deg[j] - deg[j]) > 1e-9 * fmax(1, fabs(deg[j]))) {
                    st = bad(in, msg, "config %s: theta%d_deg %g conflicts with %g on line %d", id, j + 1, deg[j],
                             oc.deg[j], oc.line);
                    goto done;
                }
            if (oc.locks != locks) { st = bad(in, msg, "config %s: lock conflicts with line %d", id, oc.line); goto done; }
        }
        if (ident_data_add_peak(d, c, &pk)) { st = bad(in, msg, "%s", ident_data_errmsg(d)); goto done; }
    }
    if (got < 0) { st = FIO_ESYNTAX; if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); goto done; }
    if (ident_data_npeaks(d) == 0) { st = FIO_ESYNTAX; if (msg) snprintf(msg, FIO_ERRLEN, "%s: no peaks (header only)", csvr_path(in)); goto done; }
done:
    drop_header(&hdr);
    csvr_close(in);
    if (st) ident_data_free(d);
    else *out = d;
    return st;
}
