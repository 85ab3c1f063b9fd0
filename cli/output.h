/* output.h: output files written completely or not at all: a temporary file in the target's
 * directory, renamed over the target only when everything was written (docs/cli.md). */
#ifndef CLI_OUTPUT_H
#define CLI_OUTPUT_H

#include <stdio.h>

typedef struct {
    FILE *fp;            /* write here */
    char tmp[4096];
    char path[4096];
} cli_out;

/* 0 ok; -1 with "PATH: why" in err (directory missing or not writable). */
int cli_out_open(cli_out *o, const char *path, char *err, size_t errlen);
/* Flush, close and rename into place; 0 ok, -1 with a message (the target is untouched). */
int cli_out_commit(cli_out *o, char *err, size_t errlen);
/* Close and remove the temporary file; the target keeps its old content. NULL-safe fp. */
void cli_out_abort(cli_out *o);

#endif
