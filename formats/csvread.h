/* csvread.h (private to formats/): streaming CSV rows through libcsv, with the line each row starts on, `#` comment
 * lines, a UTF-8 BOM, CRLF and quoted fields; bounded memory per row. */
#ifndef CSVREAD_H
#define CSVREAD_H

#include <stddef.h>

typedef struct csvr_s csvr;

enum {
    CSVR_MAX_FIELD = 1 << 16,   /* bytes per field; longer is refused */
    CSVR_MAX_FIELDS = 64        /* fields per row */
};

/* Open a file ("-" is standard input, "<stdin>" in messages). NULL on failure, with the
 * message ("FILE: why") in err. */
csvr *csvr_open(const char *path, char *err, size_t errlen);
/* The same, naming the file `name` in messages (a copy of standard input kept elsewhere). */
csvr *csvr_open_named(const char *path, const char *name, char *err, size_t errlen);
/* The same as csvr_open, except that standard input is first copied to an anonymous temporary
 * file, so that csvr_rewind works on it too. */
csvr *csvr_open_kept(const char *path, char *err, size_t errlen);
void csvr_close(csvr *r);                 /* NULL-safe */
/* The field delimiter (',' by default; ';' and '\t' for other exports); before the first
 * csvr_next, or after csvr_rewind. Kept across rewinds. */
void csvr_set_delim(csvr *r, char delim);
/* Strict quoting (the default): a quote inside an unquoted field is an error. Not strict: it is
 * a character like any other (an inch mark in an instrument's preamble: 1/4" sensor). A quoted
 * field left open at the end of the file is an error either way. Same timing as csvr_set_delim. */
void csvr_set_strict(csvr *r, int strict);
/* Start again from the beginning (not for standard input unless opened with csvr_open_kept).
 * 0 ok, -1 failure. */
int csvr_rewind(csvr *r);

/* Next row: 1 a row, 0 end of file, -1 malformed (message in csvr_error, "FILE:LINE: why"). */
int csvr_next(csvr *r);
int csvr_nfields(const csvr *r);
/* Field i of the current row, NUL-terminated, owned by the reader until the next csvr_next. */
const char *csvr_field(const csvr *r, int i);
/* Line the current row starts on (1-based). */
int csvr_line(const csvr *r);
const char *csvr_path(const csvr *r);
const char *csvr_error(const csvr *r);
/* The `#` comment lines at the top of the file (provenance), newline-joined; "" if none. */
const char *csvr_comments(const csvr *r);

/* Column of a header name in the current row, -1 if absent. */
int csvr_column(const csvr *r, const char *name);
/* The first header name given twice in the current row, NULL if none. */
const char *csvr_duplicate(const csvr *r);
/* Whether the current row repeats the given header (saved field by field), as concatenated
 * files do. */
int csvr_same_row(const csvr *r, char *const *fields, int n);

/* Columns of theta1_deg ... thetaN_deg of the header row into col[]; 0 if all are there, else
 * the number of the first joint whose column is missing (common.c). */
int csvr_angle_columns(const csvr *r, int njoints, int *col);

#endif
