/* test_format.c: the number formatter against snprintf, byte for byte (formats/numfmt.c): random
 * bit patterns (every kind of double), log-uniform magnitudes over the fast path's range and
 * beyond, short decimals as input files hold them, exact binary ties at every precision, powers
 * of ten and their neighbours; and the text buffer. The sample count is argv[1] (default 10^6;
 * `make check-format` runs 10^8). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "check_harness.h"
#include "fio.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static long g_samples = 1000000;

static uint64_t splitmix(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static double uniform(uint64_t *s) { return (double)(splitmix(s) >> 11) / 9007199254740992.0; }

/* One value in %.*g and %*.*f, ours against snprintf's, return values too; 0 if they agree. */
static int check_g(double v, int prec)
{
    char a[512], b[512];
    int na = fio_format_g(a, sizeof a, v, prec), nb = snprintf(b, sizeof b, "%.*g", prec, v);
    if (na == nb && strcmp(a, b) == 0) return 0;
    report(__FILE__, __LINE__, "%%.%dg of %a: \"%s\" (%d), snprintf \"%s\" (%d)", prec, v, a, na, b, nb);
    return 1;
}

static int check_f(double v, int width, int prec)
{
    char a[512], b[512];
    int na = fio_format_f(a, sizeof a, v, width, prec), nb = snprintf(b, sizeof b, "%*.*f", width, prec, v);
    if (na == nb && strcmp(a, b) == 0) return 0;
    report(__FILE__, __LINE__, "%%%d.%df of %a: \"%s\" (%d), snprintf \"%s\" (%d)", width, prec, v, a, na, b, nb);
    return 1;
}

/* Formats used by the program first, then every precision in turn. */
static int check_rotating(double v, long i)
{
    static const int gp[] = { 10, 8, 12, 6, 4, 17, 1, 15 }, fw[] = { 10, 14, 12, 9, 0 }, fp[] = { 4, 6, 6, 3, 2 };
    if (i % 3 == 2) return check_f(v, fw[i % 5], i % 7 == 0 ? (int)(i / 7 % 21) : fp[i % 5]);
    return check_g(v, i % 4 == 3 ? (int)(i / 4 % 18) : gp[i % 8]);
}

static void test_random_bits(void **state)
{
    (void)state;
    uint64_t s = 1;
    for (long i = 0, bad = 0; i < g_samples && bad < MAX_SHOWN; i++) {
        uint64_t bits = splitmix(&s);
        double v;
        memcpy(&v, &bits, sizeof v);
        bad += check_rotating(v, i);
    }
    end_test();
}

static void test_magnitudes(void **state)
{
    (void)state;
    uint64_t s = 2;
    for (long i = 0, bad = 0; i < g_samples && bad < MAX_SHOWN; i++) {
        double v = pow(10, 60 * uniform(&s) - 30) * (splitmix(&s) & 1 ? -1 : 1);
        bad += check_rotating(v, i);
    }
    end_test();
}

/* What files hold: a few decimals (angles, frequencies), and values a hair from a rounding
 * boundary of the printed precision. */
static void test_decimals(void **state)
{
    (void)state;
    uint64_t s = 3;
    for (long i = 0, bad = 0; i < g_samples && bad < MAX_SHOWN; i++) {
        int k = (int)(splitmix(&s) % 9);
        double v = (double)(int64_t)(splitmix(&s) % 4000000001ULL - 2000000000LL) / pow(10, k);
        if (i & 1) v = (floor(v * 1e4) + 0.5) / 1e4;   /* near a tie of %.4f, and of %g */
        bad += check_rotating(v, i);
    }
    end_test();
}

/* K / 2^k with K odd: an exact decimal ending in 5, a tie at one precision of each style. */
static void test_ties(void **state)
{
    (void)state;
    uint64_t s = 4;
    long n = g_samples / 40 > 1000 ? g_samples / 40 : 1000;
    for (long i = 0, bad = 0; i < n && bad < MAX_SHOWN; i++) {
        double v = ldexp((double)(2 * (splitmix(&s) % (1ULL << 30)) + 1), -(int)(splitmix(&s) % 45));
        if (i & 1) v = -v;
        for (int p = 0; p <= 17; p++) bad += check_g(v, p);
        for (int p = 0; p <= 22; p++) bad += check_f(v, 0, p);
    }
    static const double exact[] = { 0.5, 1.5, 2.5, 0.125, 0.375, 1e15 + 0.5, 9.5, 99.5, 0.0625, 2.675, 1.005 };
    for (size_t i = 0; i < sizeof exact / sizeof exact[0]; i++)
        for (int p = 0; p <= 17; p++) {
            check_g(exact[i], p);
            check_f(exact[i], 8, p);
        }
    end_test();
}

/* The decimal exponent is estimated from the binary one: powers of ten and their neighbours
 * decide between two; 9.99.. rounding up to the next power at the printed precision. */
static void test_powers_of_ten(void **state)
{
    (void)state;
    for (int x = -40; x <= 40; x++) {
        double t = pow(10, x), near[] = { t, nextafter(t, 0), nextafter(t, INFINITY), t * (1 - 1e-12), t * (1 - 4e-11) };
        for (size_t i = 0; i < sizeof near / sizeof near[0]; i++)
            for (int p = 0; p <= 17; p++) {
                check_g(near[i], p);
                check_g(-near[i], p);
                check_f(near[i], 12, p);
            }
    }
    static const double special[] = { 0.0, -0.0, INFINITY, -INFINITY, NAN, 5e-324, 2.2250738585072014e-308,
                                      1.7976931348623157e308, 1e-5, 1e-4, 9.99995e-5, 123456789012345678.0 };
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++)
        for (int p = 0; p <= 17; p++) {
            check_g(special[i], p);
            check_f(special[i], 10, p);
        }
    end_test();
}

/* Truncation as snprintf does it: the length it would have written, a NUL at the end (the
 * truncation is the point here, so the compiler's warning about it is off). */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-truncation"
static void test_short_buffers(void **state)
{
    (void)state;
    char a[8], b[8];
    for (size_t size = 0; size <= sizeof a; size++) {
        memset(a, 'x', sizeof a);
        memset(b, 'x', sizeof b);
        int na = fio_format_g(a, size, -123.456789, 8), nb = snprintf(b, size, "%.8g", -123.456789);
        EXPECT(na == nb && memcmp(a, b, sizeof a) == 0, "size %zu: %d / %d", size, na, nb);
        na = fio_format_f(a, size, 3.14159, 10, 3);
        nb = snprintf(b, size, "%10.3f", 3.14159);
        EXPECT(na == nb && memcmp(a, b, sizeof a) == 0, "size %zu (f): %d / %d", size, na, nb);
    }
    end_test();
}
#pragma GCC diagnostic pop

static void test_long(void **state)
{
    (void)state;
    uint64_t s = 5;
    static const long edge[] = { 0, 1, -1, 9, 10, 99, 100, -100, 12345, LONG_MAX, LONG_MIN, LONG_MIN + 1 };
    for (long i = 0; i < 100000 + 12; i++) {
        long v = i < 12 ? edge[i] : (long)(splitmix(&s) >> (splitmix(&s) % 64));
        if (i >= 12 && (i & 1)) v = -v;
        char a[32], b[32];
        int na = fio_format_long(a, sizeof a, v), nb = snprintf(b, sizeof b, "%ld", v);
        EXPECT(na == nb && strcmp(a, b) == 0, "%%ld of %ld: \"%s\", snprintf \"%s\"", v, a, b);
    }
    end_test();
}

static void test_text(void **state)
{
    (void)state;
    fio_text t = { 0 };
    fio_text_pad(&t, "ab", 5);
    fio_text_pad(&t, "cd", -4);
    fio_text_char(&t, '|');
    fio_text_long(&t, -42, 6);
    fio_text_long(&t, 7, 0);
    fio_text_char(&t, ',');
    fio_text_csv_field(&t, "plain");
    fio_text_char(&t, ',');
    fio_text_csv_field(&t, "a,\"b\"");
    fio_text_char(&t, ',');
    fio_text_g(&t, 1.0 / 3, 10);
    fio_text_f(&t, -2.5, 8, 2);
    fio_text_g(&t, 1e300, 17);
    fio_text_f(&t, 1e300, 0, 1);   /* the fallback: longer than the fast path's room */
    char want[1024];
    snprintf(want, sizeof want, "%5s%-4s|%6ld%ld,plain,\"a,\"\"b\"\"\",%.10g%8.2f%.17g%.1f", "ab", "cd", -42L, 7L, 1.0 / 3,
             -2.5, 1e300, 1e300);
    EXPECT(!t.failed && t.len == strlen(want) && strcmp(t.data, want) == 0, "text \"%s\", want \"%s\"", t.data, want);
    FILE *fp = tmpfile();
    EXPECT(fp && fio_text_write(&t, fp) == 0 && t.len == 0, "write");
    if (fp) {
        char back[1024] = "";
        rewind(fp);
        size_t n = fread(back, 1, sizeof back - 1, fp);
        back[n] = '\0';
        EXPECT(strcmp(back, want) == 0, "written \"%s\"", back);
        fclose(fp);
    }
    fio_text_free(&t);
    fio_text_free(NULL);
    end_test();
}

int main(int argc, char **argv)
{
    if (argc > 1) g_samples = atol(argv[1]);
    if (g_samples < 1) g_samples = 1;
    printf("number formatter against snprintf: %ld samples per kind\n", g_samples);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_bits), cmocka_unit_test(test_magnitudes), cmocka_unit_test(test_decimals),
        cmocka_unit_test(test_ties), cmocka_unit_test(test_powers_of_ten), cmocka_unit_test(test_short_buffers),
        cmocka_unit_test(test_long), cmocka_unit_test(test_text),
    };
    return cmocka_run_group_tests_name("format", tests, NULL, NULL);
}
