/* check_harness.c: the failure counter and the reporting of check_harness.h. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>

#include "check_harness.h"

char g_ctx[CTX_CAP];
static int g_failed; /* failed checks in the current test */

void set_ctx(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g_ctx, sizeof g_ctx, fmt, ap);
    va_end(ap);
}

int vreport(const char *file, int line, const char *fmt, va_list ap)
{
    if (++g_failed > MAX_SHOWN)
        return 0;
    fprintf(stderr, "%s:%d: ", file, line);
    if (g_ctx[0])
        fprintf(stderr, "[%s] ", g_ctx);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    return 1;
}

int report(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int shown = vreport(file, line, fmt, ap);
    va_end(ap);
    return shown;
}

void end_test(void)
{
    int n = g_failed;
    g_failed = 0;
    if (n > 0)
        fail_msg("%d check(s) failed%s", n, n > MAX_SHOWN ? " (the first ones shown)" : "");
}
