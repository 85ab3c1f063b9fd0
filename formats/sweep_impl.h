/* sweep_impl.h (private to formats/): the two halves of the sweep reader (docs/file-formats.md,
 * "Swept-sine responses"): what a header row means (sweep_header.c) and the rows around it
 * (sweep_csv.c). */
#ifndef SWEEP_IMPL_H
#define SWEEP_IMPL_H

#include "csvread.h"
#include "formats_impl.h"

/* What a column can mean. */
enum { SW_FREQ, SW_MAG, SW_PHASE, SW_RE, SW_IM, SW_NMEANINGS };

/* A columns specification ("freq=NAME,db=NAME"): the header name given for each meaning. */
typedef struct {
    char name[SW_NMEANINGS][FIO_NAMELEN];   /* "" = guessed */
    int mag_db;                             /* the magnitude was given as db= (else mag=: linear) */
} sweep_overrides;

/* 0 ok; FIO_ESYNTAX with the reason in msg[FIO_ERRLEN]. NULL or "" gives no override. */
fio_status sweep_overrides_parse(const char *spec, sweep_overrides *ov, char *msg);

/* How to read the data rows below a header. */
typedef struct {
    int col[SW_NMEANINGS];   /* column of each meaning, -1 if absent */
    ident_unit unit;         /* of the frequencies as stored */
    double fscale;           /* multiplier from the column's unit into `unit` (kHz: 1000) */
    int mag_db;              /* magnitude column in dB (else linear) */
    int phase_rad;           /* phase column in radians (else degrees) */
    int ncols;               /* header fields up to its last non-empty one */
} sweep_layout;

typedef enum {
    SW_NOT_HEADER,           /* no complete set of columns (a preamble line, or names missing) */
    SW_HEADER,               /* a header whose meaning is clear: the layout is filled */
    SW_REFUSED               /* a header whose meaning cannot be told */
} sweep_verdict;

/* The current row of in as a header row. Unless SW_HEADER, why[FIO_ERRLEN] says what is missing
 * or ambiguous, followed by the list of the columns found. */
sweep_verdict sweep_header(const csvr *in, const sweep_overrides *ov, const fio_sweep_opts *opts, sweep_layout *lay,
                           char *why);

/* A whole field that is a finite number; with decimal_comma "1,5" reads as 1.5 too. */
fio_status sweep_number(const char *s, int decimal_comma, double *v);

#endif
