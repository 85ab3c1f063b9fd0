/* configs_csv.c: configuration lists (docs/file-formats.md): config,theta1_deg..thetaN_deg and
 * an optional lock column, streamed row by row. fio_configs_open keeps standard input in a
 * temporary file so that a list can be read again (rewind); messages still name it <stdin>.
 * fio_configs_open_stream reads once and keeps nothing. */
#include "formats_impl.h"
#include "csvread.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct fio_configs_s {
    csvr *in;
    int njoints, ncols, cid, clock;
    int col[FLEX_MAX_JOINTS];
};

/* The header: which column is which. */
static fio_status read_header(fio_configs *c, char *msg)
{
    int got = csvr_next(c->in);
    const char *p = csvr_path(c->in);
    if (got < 0) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(c->in)); return FIO_ESYNTAX; }
    if (got == 0) return fio_at(msg, FIO_ESYNTAX, p, 0, "empty file (expected a header line)");
    c->ncols = csvr_nfields(c->in);
    c->cid = csvr_column(c->in, "config");
    c->clock = csvr_column(c->in, "lock");
    int missing = csvr_angle_columns(c->in, c->njoints, c->col), line = csvr_line(c->in);
    if (csvr_duplicate(c->in)) return fio_at(msg, FIO_ESYNTAX, p, line, "column %.60s given twice", csvr_duplicate(c->in));
    if (missing) return fio_at(msg, FIO_ESYNTAX, p, line, "missing column theta%d_deg", missing);
    if (c->cid < 0) return fio_at(msg, FIO_ESYNTAX, p, line, "missing column config");
    return FIO_OK;
}

static fio_status open_configs(const char *path, int njoints, int keep_stdin, fio_configs **out, char *msg)
{
    char err[FIO_ERRLEN];
    *out = NULL;
    fio_configs *c = calloc(1, sizeof *c);
    if (!c) { if (msg) snprintf(msg, FIO_ERRLEN, "%s: out of memory", path); return FIO_ENOMEM; }
    c->njoints = njoints;
    /* standard input cannot be read twice: for a rewind the reader keeps a copy */
    c->in = keep_stdin ? csvr_open_kept(path, err, sizeof err) : csvr_open(path, err, sizeof err);
    if (!c->in) {
        free(c);
        if (msg) snprintf(msg, FIO_ERRLEN, "%s", err);
        return FIO_EIO;
    }
    fio_status st = read_header(c, msg);
    if (st) { fio_configs_close(c); return st; }
    *out = c;
    return FIO_OK;
}

fio_status fio_configs_open(const char *path, int njoints, fio_configs **out, char *msg)
{
    return open_configs(path, njoints, 1, out, msg);
}

fio_status fio_configs_open_stream(const char *path, int njoints, fio_configs **out, char *msg)
{
    return open_configs(path, njoints, 0, out, msg);
}

void fio_configs_close(fio_configs *c)
{
    if (!c) return;
    csvr_close(c->in);
    free(c);
}

fio_status fio_configs_rewind(fio_configs *c, char *msg)
{
    if (csvr_rewind(c->in) != 0) {
        if (msg) snprintf(msg, FIO_ERRLEN, "%s: cannot read it twice", csvr_path(c->in));
        return FIO_EIO;
    }
    return read_header(c, msg);
}

int fio_configs_next(fio_configs *c, const char **id, double *deg, unsigned *locks, char *msg)
{
    csvr *in = c->in;
    int got = csvr_next(in);
    const char *p = csvr_path(in);
    char err[256];
    if (got < 0) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); return FIO_ESYNTAX; }
    if (got == 0) return 0;
    int line = csvr_line(in);
    if (csvr_nfields(in) != c->ncols)
        return fio_at(msg, FIO_ESYNTAX, p, line, "%d fields, the header has %d", csvr_nfields(in), c->ncols);
    *id = csvr_field(in, c->cid);
    if (!**id) { return fio_at(msg, FIO_ESYNTAX, p, line, "empty config id"); }
    for (int j = 0; j < c->njoints; j++)
        if (fio_parse_angle(csvr_field(in, c->col[j]), &deg[j]))
            return fio_at(msg, FIO_ESYNTAX, p, line, "theta%d_deg \"%.40s\" is not a finite number of degrees (at most 1e9)",
                          j + 1, csvr_field(in, c->col[j]));
    *locks = 0;
    if (c->clock >= 0 && fio_parse_locks(csvr_field(in, c->clock), c->njoints, locks, err, sizeof err))
        return fio_at(msg, FIO_ESYNTAX, p, line, "lock %s", err);
    return 1;
}

fio_status fio_configs_check(fio_configs *c, long *nrows, char *msg)
{
    const char *id;
    double deg[FLEX_MAX_JOINTS];
    unsigned locks;
    long n = 0;
    int got;
    while ((got = fio_configs_next(c, &id, deg, &locks, msg)) == 1) n++;
    if (got < 0) return (fio_status)got;
    if (nrows) *nrows = n;
    return fio_configs_rewind(c, msg);
}
