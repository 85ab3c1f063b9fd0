/* output.h: output files written completely or not at all: a temporary file in the target's
 * directory, renamed over the target only when everything was written (interface.md). */
#ifndef IDENT_OUTPUT_H
#define IDENT_OUTPUT_H

#include <stdio.h>

typedef struct {
    FILE *fp;            /* write here */
    char tmp[4096];
    char path[4096];
} ident_out;

/* 0 ok; -1 with "PATH: why" in err (directory missing or not writable). */
int ident_out_open(ident_out *o, const char *path, char *err, size_t errlen);
/* Flush, close and rename into place; 0 ok, -1 with a message (the target is untouched). */
int ident_out_commit(ident_out *o, char *err, size_t errlen);
/* Close and remove the temporary file; the target keeps its old content. NULL-safe fp. */
void ident_out_abort(ident_out *o);

#endif
