/* csvread.c: a row iterator over libcsv. Lines are fed to the parser one at a time so each row
 * knows the line it starts on, and comment lines can be skipped between rows. */
#include "csvread.h"
#include "formats_impl.h"

#include <csv.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_LINE = 4 * CSVR_MAX_FIELD };
/* strict: a stray quote inside a field, or an open quote at the end, is an error */
#define CSV_OPTIONS (CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL)

struct csvr_s {
    FILE *fp;
    int own_fp;
    char path[4096];
    struct csv_parser parser;
    char *line;                  /* MAX_LINE + 2 */
    int lineno;                  /* last line read */
    int row_start;               /* line the row being parsed started on (0: none yet) */
    int first;                   /* before the first line (BOM check) */
    unsigned char delim;         /* field delimiter (',' unless csvr_set_delim) */
    unsigned char options;       /* libcsv's (CSV_OPTIONS unless csvr_set_strict) */
    int eof;
    /* the completed row */
    int nfields, ready, row_line;
    char *field[CSVR_MAX_FIELDS];
    size_t cap[CSVR_MAX_FIELDS];
    int too_many, too_long;
    char comments[4096];         /* `#` lines before the first row, joined by newlines */
    size_t ncomments;
    int ncomment_lines;          /* leading comment lines seen */
    char err[FIO_ERRLEN];
};

/* "FILE:LINE: why" for the row being read (its first line), or the last line read. */
#define fail(r, ...) (fio_at((r)->err, FIO_ESYNTAX, (r)->path, (r)->row_start ? (r)->row_start : (r)->lineno, __VA_ARGS__), -1)

/* libcsv skips spaces and tabs around unquoted fields; with tab as the delimiter only spaces
 * may be skipped, or every tab would vanish as blank space. */
static int is_blank_not_tab(unsigned char c) { return c == ' '; }

static void parser_init(csvr *r)
{
    csv_init(&r->parser, r->options);
    csv_set_delim(&r->parser, r->delim);
    if (r->delim == '\t') csv_set_space_func(&r->parser, is_blank_not_tab);
}

static void on_field(void *data, size_t len, void *user)
{
    csvr *r = user;
    if (r->nfields >= CSVR_MAX_FIELDS) { r->too_many = 1; return; }
    if (len > CSVR_MAX_FIELD) { r->too_long = 1; len = 0; }
    int i = r->nfields++;
    if (r->cap[i] < len + 1) {
        char *p = realloc(r->field[i], len + 1);
        if (!p) { r->too_long = 1; len = 0; }
        else { r->field[i] = p; r->cap[i] = len + 1; }
    }
    if (r->field[i]) {
        if (len) memcpy(r->field[i], data, len);
        r->field[i][len] = '\0';
    }
}

static void on_row(int c, void *user)
{
    (void)c;
    csvr *r = user;
    r->ready = 1;
    r->row_line = r->row_start;
    r->row_start = 0;
}

csvr *csvr_open(const char *path, char *err, size_t errlen)
{
    return csvr_open_named(path, strcmp(path, "-") == 0 ? "<stdin>" : path, err, errlen);
}

/* A reader over fp (owned when own_fp), named name in messages. */
static csvr *open_stream(FILE *fp, int own_fp, const char *name, char *err, size_t errlen)
{
    csvr *r = calloc(1, sizeof *r);
    if (!r || !(r->line = malloc(MAX_LINE + 2))) {
        free(r);
        if (own_fp) fclose(fp);
        snprintf(err, errlen, "%s: out of memory", name);
        return NULL;
    }
    snprintf(r->path, sizeof r->path, "%s", name);
    r->fp = fp;
    r->own_fp = own_fp;
    r->delim = ',';
    r->options = CSV_OPTIONS;
    parser_init(r);
    r->first = 1;
    return r;
}

csvr *csvr_open_named(const char *path, const char *name, char *err, size_t errlen)
{
    if (strcmp(path, "-") == 0) return open_stream(stdin, 0, name, err, errlen);
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        snprintf(err, errlen, "%s: %s", name, strerror(errno));
        return NULL;
    }
    return open_stream(fp, 1, name, err, errlen);
}

csvr *csvr_open_kept(const char *path, char *err, size_t errlen)
{
    if (strcmp(path, "-") != 0) return csvr_open(path, err, errlen);
    /* an anonymous file (tmpfile: already unlinked), so nothing is left behind, even on a signal */
    FILE *fp = tmpfile();
    char buf[1 << 15];
    size_t n;
    int ok = fp != NULL;
    while (ok && (n = fread(buf, 1, sizeof buf, stdin)) > 0) ok = fwrite(buf, 1, n, fp) == n;
    ok = ok && !ferror(stdin) && fflush(fp) == 0 && fseek(fp, 0, SEEK_SET) == 0;
    if (!ok) {
        snprintf(err, errlen, "<stdin>: cannot keep a copy to read it twice: %s", strerror(errno));
        if (fp) fclose(fp);
        return NULL;
    }
    return open_stream(fp, 1, "<stdin>", err, errlen);
}

void csvr_set_strict(csvr *r, int strict)
{
    r->options = strict ? CSV_OPTIONS : CSV_OPTIONS & ~CSV_STRICT;
    csv_free(&r->parser);
    parser_init(r);
}

void csvr_set_delim(csvr *r, char delim)
{
    r->delim = (unsigned char)delim;
    csv_free(&r->parser);
    parser_init(r);
}

void csvr_close(csvr *r)
{
    if (!r) return;
    if (r->own_fp && r->fp) fclose(r->fp);
    csv_free(&r->parser);
    for (int i = 0; i < CSVR_MAX_FIELDS; i++) free(r->field[i]);
    free(r->line);
    free(r);
}

int csvr_rewind(csvr *r)
{
    if (!r->own_fp || fseek(r->fp, 0, SEEK_SET) != 0) return -1;
    csv_free(&r->parser);
    parser_init(r);
    r->lineno = r->row_start = r->nfields = r->ready = r->eof = r->ncomment_lines = 0;
    r->ncomments = 0;
    r->comments[0] = '\0';
    r->first = 1;
    clearerr(r->fp);
    return 0;
}

/* One physical line into buf (with its newline); 0 at end of file, -1 too long, -2 a read
 * error (a directory, an I/O failure: not the end of the data). */
static int read_line(csvr *r, size_t *len)
{
    size_t n = 0;
    int c;
    while ((c = getc_unlocked(r->fp)) != EOF) {   /* one reader per stream: no lock per byte */
        if (n == MAX_LINE) return -1;
        r->line[n++] = (char)c;
        if (c == '\n') break;
    }
    *len = n;
    if (c == EOF && ferror(r->fp)) return -2;
    return n > 0 ? 1 : 0;
}

int csvr_next(csvr *r)
{
    r->ready = 0;
    r->nfields = 0;
    r->too_many = r->too_long = 0;
    while (!r->ready) {
        if (r->eof) return 0;
        size_t len;
        int got = read_line(r, &len);
        if (got == -2) { r->row_start = r->lineno + 1; return fail(r, "read error: %s", strerror(errno)); }
        if (got < 0) { r->lineno++; r->row_start = r->lineno; return fail(r, "line longer than %d bytes", MAX_LINE); }
        if (got == 0) {
            r->eof = 1;
            if (csv_fini(&r->parser, on_field, on_row, r) != 0 || (r->row_start && !r->ready))
                return fail(r, "unterminated quoted field");
            break;
        }
        r->lineno++;
        char *s = r->line;
        if (r->first) {
            r->first = 0;
            if (len >= 3 && memcmp(s, "\xEF\xBB\xBF", 3) == 0) { s += 3; len -= 3; }
        }
        if (memchr(s, '\0', len)) { r->row_start = r->lineno; return fail(r, "NUL byte (not a text file?)"); }
        if (!r->row_start) {   /* between rows: skip comments and blank lines */
            size_t k = 0;
            while (k < len && (s[k] == ' ' || s[k] == '\t')) k++;
            if (k < len && s[k] == '#' && r->lineno == r->ncomment_lines + 1) {
                r->ncomment_lines++;
                size_t n = len - k;
                while (n && (s[k + n - 1] == '\n' || s[k + n - 1] == '\r')) n--;
                if (r->ncomments + n + 2 < sizeof r->comments) {
                    memcpy(r->comments + r->ncomments, s + k, n);
                    r->ncomments += n;
                    r->comments[r->ncomments++] = '\n';
                    r->comments[r->ncomments] = '\0';
                }
            }
            if (k == len || s[k] == '#' || s[k] == '\n' || s[k] == '\r') continue;
            r->row_start = r->lineno;
        }
        if (csv_parse(&r->parser, s, len, on_field, on_row, r) != len)
            return fail(r, "malformed quoting (%s)", csv_strerror(csv_error(&r->parser)));
        if (r->too_many) return fail(r, "more than %d fields", CSVR_MAX_FIELDS);
        /* a field still open (a quoted one across lines) is measured while it grows, so that
         * memory and time stay within the field limit: entry_pos is its length so far (a
         * member csv.h documents) */
        if (r->too_long || r->parser.entry_pos > CSVR_MAX_FIELD) return fail(r, "field longer than %d bytes", CSVR_MAX_FIELD);
        if (!r->ready && r->row_start && r->lineno - r->row_start > 1000)
            return fail(r, "quoted field spans more than 1000 lines (unterminated quote?)");
    }
    if (!r->ready) return 0;
    if (r->too_many) return fail(r, "more than %d fields", CSVR_MAX_FIELDS);
    if (r->too_long) return fail(r, "field longer than %d bytes", CSVR_MAX_FIELD);
    return 1;
}

int csvr_nfields(const csvr *r) { return r->nfields; }
const char *csvr_field(const csvr *r, int i) { return i >= 0 && i < r->nfields ? r->field[i] : ""; }
int csvr_line(const csvr *r) { return r->row_line; }
const char *csvr_path(const csvr *r) { return r->path; }
const char *csvr_error(const csvr *r) { return r->err; }
const char *csvr_comments(const csvr *r) { return r->comments; }

static void trimmed(const char *f, const char **start, size_t *len);

int csvr_column(const csvr *r, const char *name)
{
    for (int i = 0; i < r->nfields; i++) {
        const char *f;
        size_t n;
        trimmed(r->field[i], &f, &n);
        if (n == strlen(name) && strncmp(f, name, n) == 0) return i;
    }
    return -1;
}

/* A header name without the spaces and carriage return around it. */
static void trimmed(const char *f, const char **start, size_t *len)
{
    while (*f == ' ') f++;
    size_t n = strlen(f);
    while (n && (f[n - 1] == ' ' || f[n - 1] == '\r')) n--;
    *start = f;
    *len = n;
}

const char *csvr_duplicate(const csvr *r)
{
    for (int i = 0; i < r->nfields; i++)
        for (int j = 0; j < i; j++) {
            const char *a, *b;
            size_t na, nb;
            trimmed(r->field[i], &a, &na);
            trimmed(r->field[j], &b, &nb);
            if (na && na == nb && strncmp(a, b, na) == 0) return r->field[i];
        }
    return NULL;
}

int csvr_same_row(const csvr *r, char *const *fields, int n)
{
    if (r->nfields != n) return 0;
    for (int i = 0; i < n; i++)
        if (strcmp(r->field[i], fields[i]) != 0) return 0;
    return 1;
}
