/* check_harness.h: checks that count a failure and go on, so that one run of a test shows every
 * problem (the first MAX_SHOWN of them), each with file:line and the context the test set;
 * end_test() then fails the test. Shared by the model tests and the command-line tests. */
#ifndef CHECK_HARNESS_H
#define CHECK_HARNESS_H

#include <stdarg.h>

enum { CTX_CAP = 512, MAX_SHOWN = 30 };

/* What the test is looking at (configuration, command...), printed with every failure. */
extern char g_ctx[CTX_CAP];

void set_ctx(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Counts a failed check and prints "file:line: [context] message" while fewer than MAX_SHOWN
 * have been printed in this test. Returns 1 when it printed, 0 when the message was dropped. */
int report(const char *file, int line, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
int vreport(const char *file, int line, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));

/* Fails the current test (cmocka fail_msg) if a check failed since the last end_test(). */
void end_test(void);

/* A condition, with a message when it does not hold. */
#define EXPECT(cond, ...)                            \
    do {                                             \
        if (!(cond))                                 \
            report(__FILE__, __LINE__, __VA_ARGS__); \
    } while (0)

#endif
