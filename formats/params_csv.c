/* params_csv.c: parameter files, the `--params-out` CSV of a fit read back (`--params-in`), so a
 * calibration carries over to every other command. */
#include "formats_impl.h"
#include "csvread.h"

#include <stdio.h>
#include <string.h>

fio_status fio_read_params(const char *path, int max, char (*names)[FIO_NAMELEN], double *values, int *n, char *msg)
{
    char err[FIO_ERRLEN];
    *n = 0;
    csvr *in = csvr_open(path, err, sizeof err);
    if (!in) { if (msg) snprintf(msg, FIO_ERRLEN, "%s", err); return FIO_EIO; }
    fio_status st = FIO_OK;
    const char *p = csvr_path(in);
    int got = csvr_next(in);
    if (got <= 0) {
        st = got < 0 ? FIO_ESYNTAX : fio_at(msg, FIO_ESYNTAX, p, 0, "empty file (expected the header name,value,...)");
        if (got < 0 && msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in));
        goto done;
    }
    int cn = csvr_column(in, "name"), cv = csvr_column(in, "value"), ncols = csvr_nfields(in);
    if (csvr_duplicate(in)) { st = fio_at(msg, FIO_ESYNTAX, p, csvr_line(in), "column %.60s given twice", csvr_duplicate(in)); goto done; }
    if (cn < 0 || cv < 0) { st = fio_at(msg, FIO_ESYNTAX, p, csvr_line(in), "missing column %s", cn < 0 ? "name" : "value"); goto done; }
    while ((got = csvr_next(in)) == 1) {
        int line = csvr_line(in);
        const char *name = csvr_field(in, cn);
        if (csvr_nfields(in) != ncols) { st = fio_at(msg, FIO_ESYNTAX, p, line, "%d fields, the header has %d", csvr_nfields(in), ncols); goto done; }
        if (!*name || strlen(name) >= FIO_NAMELEN) { st = fio_at(msg, FIO_ESYNTAX, p, line, "bad parameter name \"%.40s\"", name); goto done; }
        for (int i = 0; i < *n; i++)
            if (!strcmp(names[i], name)) { st = fio_at(msg, FIO_ESYNTAX, p, line, "parameter %s given twice", name); goto done; }
        if (*n == max) { st = fio_at(msg, FIO_ELIMIT, p, line, "more than %d parameters", max); goto done; }
        if (fio_parse_double(csvr_field(in, cv), &values[*n])) {
            st = fio_at(msg, FIO_ESYNTAX, p, line, "value \"%.40s\" of %s is not a finite number", csvr_field(in, cv), name);
            goto done;
        }
        snprintf(names[*n], FIO_NAMELEN, "%s", name);
        (*n)++;
    }
    if (got < 0) { st = FIO_ESYNTAX; if (msg) snprintf(msg, FIO_ERRLEN, "%s", csvr_error(in)); }
done:
    csvr_close(in);
    return st;
}
