/* fio.h: flexid's file formats (docs/file-formats.md): measured peaks, swept-sine responses,
 * configuration lists, fit specifications. Readers check every field and build the
 * identification library's data (ident.h); every refusal names the file and the line.
 *
 * Conventions: fio_status codes (0 success, negative failure, with fio_strerror); a reader's
 * message goes to the caller's msg[FIO_ERRLEN] as "FILE:LINE: what", with the whole path (may
 * be NULL). "-" reads standard input, named "<stdin>" in messages. No global state. */
#ifndef FIO_H
#define FIO_H

#include "ident.h"

#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    FIO_OK = 0,          /* success */
    FIO_EINVAL = -1,     /* bad argument */
    FIO_ENOMEM = -2,     /* allocation failed */
    FIO_EIO = -3,        /* the file cannot be opened or read */
    FIO_ESYNTAX = -4,    /* malformed content (the message names the line) */
    FIO_ELIMIT = -5      /* beyond a documented limit (field or line length, points, rows) */
} fio_status;

const char *fio_strerror(fio_status st);

enum { FIO_ERRLEN = 8192 };

/* ---------------------------------------------------------------- fields */

/* A whole string that is a finite number (spaces around allowed). */
fio_status fio_parse_double(const char *s, double *v);
/* Angles beyond 1e9 degrees in magnitude are refused everywhere (files and options): there
 * an angle's sine has no digits left. */
#define FIO_ANGLE_MAX 1e9
/* A whole string that is an angle in degrees within FIO_ANGLE_MAX. */
fio_status fio_parse_angle(const char *s, double *deg);
/* A lock list ("2,3" or "2 3"; empty = none) into a bit set; the message says why not. */
fio_status fio_parse_locks(const char *s, int njoints, unsigned *mask, char *msg, size_t msglen);
/* A lock set as the `lock` column writes it ("2 3"). */
void fio_format_locks(unsigned mask, int njoints, char *buf, size_t len);
/* A CSV field: as it is, or quoted when it holds a comma, quote or line break. */
void fio_csv_field(FILE *fp, const char *s);
/* The angle columns of a header after its first column: ",theta1_deg,...,thetaN_deg". */
void fio_angle_header(FILE *fp, int njoints);

/* ---------------------------------------------------------------- numbers and text out */

/* A double as snprintf(buf, size, "%.*g", prec, v) and "%*.*f" (width, prec) print it, the same
 * bytes and return value, without printf's multi-precision path: exact integer arithmetic on
 * the significand where it fits 128 bits (every value an output of flexid holds), snprintf
 * itself elsewhere. Thread-safe, no allocation. */
int fio_format_g(char *buf, size_t size, double v, int prec);
int fio_format_f(char *buf, size_t size, double v, int width, int prec);
/* A long as "%ld" prints it. */
int fio_format_long(char *buf, size_t size, long v);

/* Text built in memory (rows, then written in one call). Ownership: data belongs to the
 * buffer and moves when it grows; zero-initialize ({ 0 }) to start, fio_text_free to end. A
 * failed allocation sets `failed`, later appends do nothing and fio_text_write reports it. */
typedef struct {
    char *data;          /* len bytes, NUL-terminated once anything was appended */
    size_t len, cap;
    int failed;
} fio_text;

void fio_text_free(fio_text *t);   /* NULL-safe; the buffer may be used again */
void fio_text_put(fio_text *t, const char *s, size_t n);
void fio_text_puts(fio_text *t, const char *s);
void fio_text_char(fio_text *t, char c);
/* s right-aligned in width columns (printf's %*s), left-aligned for a negative width (%-*s). */
void fio_text_pad(fio_text *t, const char *s, int width);
void fio_text_long(fio_text *t, long v, int width);   /* %*ld */
void fio_text_g(fio_text *t, double v, int prec);     /* %.*g, as fio_format_g */
void fio_text_f(fio_text *t, double v, int width, int prec);   /* %*.*f */
/* A CSV field as fio_csv_field writes it (quoted when it holds a comma, quote or line break). */
void fio_text_csv_field(fio_text *t, const char *s);
/* Write the whole text to fp and empty the buffer; 0 ok, -1 a write or an earlier allocation
 * failed. */
int fio_text_write(fio_text *t, FILE *fp);

/* ---------------------------------------------------------------- measured peaks */

/* A measured-peaks CSV (config,theta1_deg..thetaN_deg,family,freq[,sigma][,lock][,mode][,unit])
 * into new data (*out, the caller frees it). Frequencies are in `unit` unless a unit column
 * says otherwise row by row. */
fio_status fio_read_peaks(const char *path, int njoints, ident_unit unit, ident_data **out, char *msg);

/* ---------------------------------------------------------------- swept-sine responses */

/* A swept-sine response as instruments export it (docs/file-formats.md, "Swept-sine
 * responses"): preamble lines before the header row, delimiter `,`, `;` or tab (a decimal comma
 * with `;` or tab), frequency ascending or descending, columns recognized by their names and
 * units: frequency, magnitude (linear or dB) and phase (deg or rad), or real and imaginary
 * parts. Stored ascending, linear magnitude, phase in degrees; frequencies in the header's unit
 * (kHz as Hz), else in the fallback unit. Anything whose meaning cannot be told is refused
 * with a message that lists the columns found. */
typedef struct {
    int has_unit;           /* 1: `unit` is the frequency unit of a header that gives none;
                               0: such a file is refused */
    ident_unit unit;        /* the fallback unit (when has_unit) */
    const char *columns;    /* which column means what, overriding the guess:
                               "freq=NAME,mag=NAME" with keys freq, mag (linear), db, phase, re,
                               im; NAME is a header name (case-insensitive, with or without its
                               unit); NULL or "": all guessed. Not copied: valid during the call */
} fio_sweep_opts;

/* No fallback unit, columns guessed. */
fio_sweep_opts fio_sweep_opts_default(void);
/* Read path into a new sweep (*out, the caller frees it with ident_sweep_free). */
fio_status fio_read_sweep_opts(const char *path, const fio_sweep_opts *opts, ident_sweep **out, char *msg);
/* The same with `unit` as the fallback unit and columns guessed; a file in the original format
 * (freq,magnitude[,phase_deg], linear magnitude) reads as it always did. */
fio_status fio_read_sweep(const char *path, ident_unit unit, ident_sweep **out, char *msg);
/* Whether a columns specification is well formed (before any file is read); FIO_ESYNTAX with
 * the reason in msg otherwise. */
fio_status fio_sweep_columns_check(const char *columns, char *msg);

/* ---------------------------------------------------------------- configuration lists */

/* A stream over a configurations CSV (config,theta1_deg..thetaN_deg[,lock]). */
typedef struct fio_configs_s fio_configs;

fio_status fio_configs_open(const char *path, int njoints, fio_configs **out, char *msg);
/* The same for one pass: standard input is not copied, so fio_configs_rewind fails on it. */
fio_status fio_configs_open_stream(const char *path, int njoints, fio_configs **out, char *msg);
void fio_configs_close(fio_configs *c);
/* The next row: 1 a row (id, deg[njoints], locks), 0 the end, a negative status on a bad row
 * (message). id points into the stream until the next call. */
int fio_configs_next(fio_configs *c, const char **id, double *deg, unsigned *locks, char *msg);
/* Back to the first row (standard input too: it is kept). */
fio_status fio_configs_rewind(fio_configs *c, char *msg);
/* Every row read once (a bad one refused with its line), then back to the first: a list
 * checked completely before anything is written. Its number of rows into *nrows (may be
 * NULL). */
fio_status fio_configs_check(fio_configs *c, long *nrows, char *msg);

/* ---------------------------------------------------------------- parameter files */

/* A parameters CSV as `flexid fit --params-out` writes it (columns name and value; others are
 * ignored): up to max names (copied into names[i], FIO_NAMELEN each) and values; their number
 * into *n. A repeated name or a value that is not a finite number is refused with its line. */
enum { FIO_NAMELEN = 64 };
fio_status fio_read_params(const char *path, int max, char (*names)[FIO_NAMELEN], double *values, int *n, char *msg);

/* ---------------------------------------------------------------- fit specifications */

enum { FIO_SPEC_MAX_BOUNDS = 16, FIO_SPEC_MAX_SETS = 64, FIO_PATHLEN = 4096 };

typedef struct {
    char data[FIO_PATHLEN];      /* resolved against the spec's directory */
    char arm[FIO_PATHLEN];       /* "" = reference arm */
    char free_list[512];         /* "" = not given */
    int free_line;
    int nbounds;
    struct { char name[32]; double lower, upper; int line; } bound[FIO_SPEC_MAX_BOUNDS];
    int nsets;
    char set[FIO_SPEC_MAX_SETS][96]; /* NAME=VALUE */
    int set_line[FIO_SPEC_MAX_SETS];
    char algo[32];               /* "" = not given */
    char unit[16];               /* "" = not given */
    long starts, maxeval;        /* 0 = not given */
    long long seed;              /* -1 = not given */
} fio_spec;

/* A fit specification (docs/fit-format.md). */
fio_status fio_read_spec(const char *path, fio_spec *s, char *msg);

/* ---------------------------------------------------------------- arm files */

/* An arm description (text, as docs/arm-format.md gives it) written with every `param` line
 * set to the arm's current value, comments and layout kept, after the comment (lines, each
 * written behind "# "; may be NULL). FIO_EIO on a write error. */
fio_status fio_write_arm(FILE *fp, const char *text, const flex_arm *arm, const char *comment);

/* ---------------------------------------------------------------- campaign manifests */

/* One swept-sine test of a campaign manifest (docs/file-formats.md): where the arm stood, what
 * was braked, where the torque went in and the sensor sat, and its sweep file. */
typedef struct {
    char id[IDENT_IDLEN];           /* the test column: unique, the configuration id of its peaks */
    char sweep[FIO_PATHLEN];        /* resolved against the manifest's directory */
    double deg[FLEX_MAX_JOINTS];
    unsigned locks;
    int input;                      /* joint of the torque (tauN), 1-based */
    char output[IDENT_OUTPUT_LEN];  /* an output name (checked against the arm by the caller) */
    int has_unit;                   /* the unit column gave one: the sweep's unit when its header
                                       does not say */
    ident_unit unit;
    int nexclude;
    double exclude[IDENT_MAX_EXCLUDE][2];   /* in the sweep's unit */
    char family;                    /* 't', 'r' or 0 */
    int line;
} fio_test;

/* A campaign manifest (test,sweep,theta1_deg..thetaN_deg,lock,input,output[,unit][,exclude]
 * [,family]) into a new array (*tests, *n entries; the caller frees it with free()). Every field
 * checked; a test id given twice is refused. */
fio_status fio_read_campaign(const char *path, int njoints, fio_test **tests, int *n, char *msg);

#ifdef __cplusplus
}
#endif

#endif
