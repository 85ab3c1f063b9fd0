/* spec.h: fit specifications (`fits/NAME.fit`): the dataset, the free parameters, bounds,
 * algorithm, starts and seed of a fit, so that `flexid fit SPEC.fit` reproduces a result.
 * Format: docs/fit-format.md. */
#ifndef IDENT_SPEC_H
#define IDENT_SPEC_H

#include <stddef.h>

enum { SPEC_MAX_BOUNDS = 16, SPEC_MAX_SETS = 64, SPEC_PATHLEN = 4096 };

typedef struct {
    char data[SPEC_PATHLEN];     /* resolved against the spec's directory */
    char arm[SPEC_PATHLEN];      /* "" = reference arm */
    char free_list[512];         /* "" = not given */
    int free_line;
    int nbounds;
    struct { char name[32]; double lower, upper; int line; } bound[SPEC_MAX_BOUNDS];
    int nsets;
    char set[SPEC_MAX_SETS][96]; /* NAME=VALUE */
    int set_line[SPEC_MAX_SETS];
    char algo[32];               /* "" = not given */
    char unit[16];
    long starts, maxeval;        /* 0 = not given */
    long long seed;              /* -1 = not given */
} ident_spec;

/* Read a spec; 0 ok, -1 with "FILE:LINE: what" in err. */
int ident_spec_read(const char *path, ident_spec *s, char *err, size_t errlen);

#endif
