/* formats_impl.h: what the readers of formats/ share privately. */
#ifndef FORMATS_IMPL_H
#define FORMATS_IMPL_H

#include "fio.h"

/* The one message formatter of the readers: "WHERE:LINE: what" into msg[FIO_ERRLEN] (no
 * ":LINE" when line is 0; msg may be NULL); the whole location is always kept. Returns st. */
fio_status fio_at(char *msg, fio_status st, const char *where, int line, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

/* A path named in a file (a spec's dataset, a manifest's sweep): absolute, or relative to
 * that file's own directory; "dir/../" pairs are folded, so messages and reports name
 * datasets/x.csv rather than fits/../datasets/x.csv. */
void fio_resolve(const char *file, const char *p, char *out, size_t len);
/* s without surrounding blanks, copied into buf[len] (cut at len - 1). */
const char *fio_trim(const char *s, char *buf, size_t len);

#endif
