/* formats_impl.h: what the readers of formats/ share privately. */
#ifndef FORMATS_IMPL_H
#define FORMATS_IMPL_H

#include "fio.h"

/* The one message formatter of the readers: "WHERE:LINE: what" into msg[FIO_ERRLEN] (no
 * ":LINE" when line is 0; msg may be NULL); the whole location is always kept. Returns st. */
fio_status fio_at(char *msg, fio_status st, const char *where, int line, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

#endif
