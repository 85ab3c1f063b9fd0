/* cli_harness.h: what the black-box tests of the flexid command line share: running the binary
 * ($FLEXID, default build/flexid, from the repository root) with stdin fed and stdout, stderr and
 * exit status captured; checks that show the run they fail on; a temporary directory; CSV. */
#ifndef CLI_HARNESS_H
#define CLI_HARNESS_H

#include <stddef.h>

#include "check_harness.h"

enum { MAX_ARGS = 64, PATH_CAP = 512 };

/* ------------------------------------------------------------------------------------------
 * Growing byte buffers: p is NUL-terminated after the first add, owned by the caller (free).
 * ---------------------------------------------------------------------------------------- */

struct buf {
    char *p;
    size_t n, cap;
};

void buf_add(struct buf *b, const void *data, size_t len);
void buf_str(struct buf *b, const char *s);
void buf_printf(struct buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ------------------------------------------------------------------------------------------
 * Running the binary: fork/execvp; stdin from memory (a pipe), a file, or /dev/null.
 * ---------------------------------------------------------------------------------------- */

struct run {
    char *cmd;      /* the command line, shell-quoted, for messages */
    char *out;      /* stdout, NUL-terminated */
    size_t out_len;
    char *err;      /* stderr, NUL-terminated */
    size_t err_len;
    int status;     /* exit status; 128 + signal when killed; -1 when it could not run */
    int shown;      /* details already printed after a failed check */
};

/* An argument list under construction (without the binary); NULL-terminated. */
struct args {
    const char *v[MAX_ARGS + 1];
    size_t n;
};

/* Appends a NULL-terminated list (list may be NULL). */
void args_list(struct args *a, const char *const *list);
/* Appends the arguments that follow, up to a NULL. */
void args_add(struct args *a, ...);

/* Runs the binary with a; stdin gets in_len bytes of in on a pipe, or /dev/null when in is NULL.
 * Every run is released with run_free. */
void run_args(struct run *r, const struct args *a, const char *in, size_t in_len);
/* The same with stdin opened from the file in_path. */
void run_args_from(struct run *r, const struct args *a, const char *in_path);
/* Runs the binary with the NULL-terminated lists a and then b (b may be NULL). */
void run_lists(struct run *r, const char *const *a, const char *const *b);
/* Runs the binary with the arguments that follow, up to a NULL. */
void flexid(struct run *r, ...);
void run_free(struct run *r);

/* ------------------------------------------------------------------------------------------
 * Checks on a run: a failed one is reported (check_harness.h) and shows the run's command,
 * exit status, stderr and stdout once. r may be NULL.
 * ---------------------------------------------------------------------------------------- */

void show_run(struct run *r);
int check_at(const char *file, int line, struct run *r, int ok, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

/* The value of cond (0 or 1); a failure is reported. */
#define CHECK(r, cond, ...) check_at(__FILE__, __LINE__, (r), (cond) ? 1 : 0, __VA_ARGS__)

/* |got - want| <= rel |want| + abs_tol. */
int near(double got, double want, double rel, double abs_tol);
/* Case-insensitive substring search. */
const char *find_ci(const char *hay, const char *needle);
/* A token nan, inf or infinity (any case, any sign) anywhere in the text. */
int has_nonfinite_token(const char *s);
/* Nothing but spaces, tabs and line ends. */
int only_blank(const char *s);

/* ------------------------------------------------------------------------------------------
 * Files: a temporary directory made by the group setup and removed, with all in it, by the
 * group teardown. Helpers that fail the test (fail_msg) say so.
 * ---------------------------------------------------------------------------------------- */

/* cmocka group setup and teardown: $FLEXID, the temporary directory, SIGPIPE ignored. */
int harness_setup(void **state);
int harness_teardown(void **state);

/* The temporary directory. */
const char *tmp_dir(void);
/* path = tmp_dir()/name. */
void tmp_path(char *path, size_t cap, const char *name);
/* Writes len bytes to path; 0 on failure. */
int write_file(const char *path, const void *data, size_t len);
/* Writes text to path; fails the test on failure. */
void write_text(const char *path, const char *text);
/* Writes len bytes to tmp_dir()/name and stores the path; fails the test on failure. */
void tmp_file(char *path, size_t cap, const char *name, const void *data, size_t len);
void tmp_text(char *path, size_t cap, const char *name, const char *text);
/* Makes tmp_dir()/name as an empty directory and stores its path; fails the test on failure. */
void tmp_subdir(char *path, size_t cap, const char *name);
/* The whole file, NUL-terminated (caller frees), or NULL; *len its length when len is given. */
char *slurp(const char *path, size_t *len);
/* Removes dir with everything below it. */
void remove_dir(const char *dir);
/* Entries of dir other than . and .., names separated by spaces (caller frees); *n the count. */
char *dir_entries(const char *dir, size_t *n);
/* The same text with every "\n" turned into "\r\n" (caller frees). */
char *to_crlf(const char *text);

/* ------------------------------------------------------------------------------------------
 * CSV (RFC 4180 quoting, a UTF-8 BOM and CRLF allowed; '#' lines and empty lines skipped).
 * ---------------------------------------------------------------------------------------- */

struct csv_row {
    size_t n;
    char **f;
};

struct csv {
    size_t n;              /* rows; row 0 is the header */
    struct csv_row *rows;
};

void csv_parse(struct csv *c, const char *text);
void csv_free(struct csv *c);
/* Index of a header column, or -1. */
long csv_col(const struct csv *c, const char *name);
/* The field, or "" when row or column is out of range. */
const char *csv_get(const struct csv *c, size_t row, long col);
/* A whole field that is a finite number (spaces around allowed). */
int parse_num(const char *s, double *v);
/* A whole field that is a decimal integer (spaces around allowed). */
int parse_long(const char *s, long *v);
/* The first line of a text without its line end, in out. */
void first_line(const char *text, char *out, size_t cap);

#endif
