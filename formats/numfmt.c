/* numfmt.c: numbers as printf prints them, fast (docs/man/flexid.1, PERFORMANCE): %.Pg and
 * %W.Pf with glibc's digits (the exact binary value rounded to nearest, ties to even), from
 * integer arithmetic on the double's significand in 128 bits. A value whose scaled significand
 * does not fit (beyond about 1e-23 .. 1e19 for 10 digits) goes to snprintf itself, so every
 * value prints as printf prints it. And the text buffer output rows are built in. */
#include "formats_impl.h"

#include <csv.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

__extension__ typedef unsigned __int128 u128;

static const uint64_t pow10_64[20] = {
    1ULL, 10ULL, 100ULL, 1000ULL, 10000ULL, 100000ULL, 1000000ULL, 10000000ULL, 100000000ULL,
    1000000000ULL, 10000000000ULL, 100000000000ULL, 1000000000000ULL, 10000000000000ULL,
    100000000000000ULL, 1000000000000000ULL, 10000000000000000ULL, 100000000000000000ULL,
    1000000000000000000ULL, 10000000000000000000ULL
};

/* 5^k for k <= 27 (the largest below 2^63) */
static const uint64_t pow5_64[28] = {
    1ULL, 5ULL, 25ULL, 125ULL, 625ULL, 3125ULL, 15625ULL, 78125ULL, 390625ULL, 1953125ULL,
    9765625ULL, 48828125ULL, 244140625ULL, 1220703125ULL, 6103515625ULL, 30517578125ULL,
    152587890625ULL, 762939453125ULL, 3814697265625ULL, 19073486328125ULL, 95367431640625ULL,
    476837158203125ULL, 2384185791015625ULL, 11920928955078125ULL, 59604644775390625ULL,
    298023223876953125ULL, 1490116119384765625ULL, 7450580596923828125ULL
};

enum { MAX_SCALE = 32 };   /* 5^32 < 2^75, so a 53-bit significand times it fits 128 bits */

/* |v| = m 2^e exactly (m < 2^53). */
static void decompose(double v, uint64_t *m, int *e)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    int be = (int)(bits >> 52 & 0x7ff);
    uint64_t frac = bits & ((1ULL << 52) - 1);
    if (be == 0) { *m = frac; *e = -1074; }
    else { *m = frac | 1ULL << 52; *e = be - 1075; }
}

/* N = m 2^e 10^s rounded to the nearest integer, ties to even, exactly; 0 ok, -1 when it
 * cannot be done in 128 bits or N does not fit 64 bits. */
static int scaled(uint64_t m, int e, int s, uint64_t *n)
{
    u128 q, r;
    int cmp;   /* the remainder against half a unit: <0 below, 0 a tie, >0 above */
    if (s >= 0) {
        if (s > MAX_SCALE) return -1;
        u128 p5 = s <= 27 ? (u128)pow5_64[s] : (u128)pow5_64[27] * pow5_64[s - 27];
        u128 a = (u128)m * p5;
        int t = e + s;
        if (t >= 0) {
            if (t >= 64 || (a >> (64 - t)) != 0) return -1;
            *n = (uint64_t)(a << t);
            return 0;
        }
        int sh = -t;
        if (sh >= 128) {   /* a < 2^128: below one half unless sh = 128 and a > 2^127 */
            *n = sh == 128 && a > (u128)1 << 127;
            return 0;
        }
        q = a >> sh;
        r = a - (q << sh);
        u128 half = (u128)1 << (sh - 1);
        cmp = r > half ? 1 : r == half ? 0 : -1;
    } else {
        int j = -s, t = e - j;
        if (j > 27) return -1;
        u128 den = pow5_64[j];
        if (t >= 0) {
            if (t > 74) return -1;
            u128 a = (u128)m << t;
            q = a / den;
            r = a - q * den;
        } else {
            if (-t > 64) { *n = 0; return 0; }   /* m / (5^j 2^65) < 2^-12 */
            den <<= -t;
            q = m / den;
            r = m - q * den;
        }
        u128 r2 = r << 1;   /* r < den < 2^127 */
        cmp = r2 > den ? 1 : r2 == den ? 0 : -1;
    }
    if (cmp > 0 || (cmp == 0 && (q & 1))) q++;
    if (q >> 64) return -1;
    *n = (uint64_t)q;
    return 0;
}

/* "00" .. "99": two digits per division */
static const char two_digits[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* The decimal digits of n, at least `min` of them (leading zeros), into d; their count. */
static int digits(uint64_t n, int min, char *d)
{
    char tmp[24];
    int k = 24;
    while (n >= 100) {
        uint64_t q = n / 100;
        unsigned r = (unsigned)(n - 100 * q);
        tmp[--k] = two_digits[2 * r + 1];
        tmp[--k] = two_digits[2 * r];
        n = q;
    }
    if (n >= 10) {
        tmp[--k] = two_digits[2 * n + 1];
        tmp[--k] = two_digits[2 * n];
    } else {
        tmp[--k] = (char)('0' + n);
    }
    while (24 - k < min) tmp[--k] = '0';
    memcpy(d, tmp + k, (size_t)(24 - k));
    return 24 - k;
}

/* floor(log10(2^x)) for |x| < 2^12 (78913 / 2^18 = log10 2 to 1e-7). */
static int floor_log10_pow2(int x)
{
    long p = (long)x * 78913;
    return (int)(p >= 0 ? p >> 18 : -((-p + (1L << 18) - 1) >> 18));
}

/* Copy tmp[len] into buf[size] as snprintf would (truncated, NUL-terminated); returns len. */
static int emit(char *buf, size_t size, const char *tmp, int len)
{
    if (size > 0) {
        size_t k = (size_t)len < size - 1 ? (size_t)len : size - 1;
        memcpy(buf, tmp, k);
        buf[k] = '\0';
    }
    return len;
}

int fio_format_g(char *buf, size_t size, double v, int prec)
{
    int p = prec == 0 ? 1 : prec;
    if (!isfinite(v) || prec < 0 || p > 17) return snprintf(buf, size, "%.*g", prec, v);
    char out[48], d[24];
    int k = 0;
    if (signbit(v)) out[k++] = '-';
    if (v == 0) { out[k++] = '0'; return emit(buf, size, out, k); }
    uint64_t m, n;
    int e;
    decompose(v, &m, &e);
    int bitlen = 64 - __builtin_clzll(m) + e;   /* 2^(bitlen-1) <= |v| < 2^bitlen */
    int x = floor_log10_pow2(bitlen - 1);        /* the decimal exponent, or one below it */
    /* where 10^(x+1) is a double exactly, one comparison settles it (the loop below still
     * catches a value that rounds up to the next power) */
    static const double exact_pow10[23] = { 1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
                                            1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22 };
    if (x + 1 >= 0 && x + 1 <= 22 && fabs(v) >= exact_pow10[x + 1]) x++;
    for (;;) {
        if (scaled(m, e, p - 1 - x, &n)) return snprintf(buf, size, "%.*g", prec, v);
        if (n < pow10_64[p]) break;
        x++;
    }
    int nd = digits(n, p, d);
    while (nd > 1 && d[nd - 1] == '0') nd--;   /* %g drops trailing zeros */
    if (x < -4 || x >= p) {
        out[k++] = d[0];
        if (nd > 1) {
            out[k++] = '.';
            memcpy(out + k, d + 1, (size_t)(nd - 1));
            k += nd - 1;
        }
        out[k++] = 'e';
        out[k++] = x < 0 ? '-' : '+';
        int ax = x < 0 ? -x : x;
        if (ax >= 100) out[k++] = (char)('0' + ax / 100);
        out[k++] = (char)('0' + ax / 10 % 10);
        out[k++] = (char)('0' + ax % 10);
    } else if (x >= 0) {
        int ni = x + 1;   /* integer digits (x < p <= 17, all among the p digits) */
        for (int i = 0; i < ni; i++) out[k++] = i < nd ? d[i] : '0';
        if (nd > ni) {
            out[k++] = '.';
            memcpy(out + k, d + ni, (size_t)(nd - ni));
            k += nd - ni;
        }
    } else {
        out[k++] = '0';
        out[k++] = '.';
        for (int i = 0; i < -x - 1; i++) out[k++] = '0';
        memcpy(out + k, d, (size_t)nd);
        k += nd;
    }
    return emit(buf, size, out, k);
}

int fio_format_f(char *buf, size_t size, double v, int width, int prec)
{
    if (!isfinite(v) || prec < 0 || prec > MAX_SCALE || width < 0 || width > 64)
        return snprintf(buf, size, "%*.*f", width, prec, v);
    uint64_t m, n;
    int e;
    decompose(v, &m, &e);
    if (scaled(m, e, prec, &n)) return snprintf(buf, size, "%*.*f", width, prec, v);
    char body[48], d[24], out[128];
    int k = 0;
    if (signbit(v)) body[k++] = '-';
    int nd = digits(n, prec + 1, d), ni = nd - prec;
    memcpy(body + k, d, (size_t)ni);
    k += ni;
    if (prec > 0) {
        body[k++] = '.';
        memcpy(body + k, d + ni, (size_t)prec);
        k += prec;
    }
    int pad = width > k ? width - k : 0;
    memset(out, ' ', (size_t)pad);
    memcpy(out + pad, body, (size_t)k);
    return emit(buf, size, out, pad + k);
}

/* ---------------------------------------------------------------- the text buffer */

void fio_text_free(fio_text *t)
{
    if (!t) return;
    free(t->data);
    t->data = NULL;
    t->len = t->cap = 0;
}

/* Room for `more` bytes and a NUL; 0 ok, -1 (and failed set) when it cannot grow. */
static int reserve(fio_text *t, size_t more)
{
    if (t->failed) return -1;
    if (t->len + more + 1 <= t->cap) return 0;
    size_t cap = t->cap ? t->cap : 4096;
    while (cap < t->len + more + 1) {
        if (cap > SIZE_MAX / 2) { t->failed = 1; return -1; }
        cap *= 2;
    }
    char *p = realloc(t->data, cap);
    if (!p) { t->failed = 1; return -1; }
    t->data = p;
    t->cap = cap;
    return 0;
}

void fio_text_put(fio_text *t, const char *s, size_t n)
{
    if (t->len + n + 1 > t->cap && reserve(t, n)) return;
    memcpy(t->data + t->len, s, n);
    t->len += n;
    t->data[t->len] = '\0';
}

void fio_text_puts(fio_text *t, const char *s) { fio_text_put(t, s, strlen(s)); }

void fio_text_char(fio_text *t, char c)
{
    if (t->len + 2 > t->cap && reserve(t, 1)) return;
    t->data[t->len++] = c;
    t->data[t->len] = '\0';
}

void fio_text_pad(fio_text *t, const char *s, int width)
{
    size_t n = strlen(s), w = (size_t)(width < 0 ? -width : width), pad = w > n ? w - n : 0;
    if (reserve(t, n + pad)) return;
    if (width > 0) { memset(t->data + t->len, ' ', pad); t->len += pad; }
    memcpy(t->data + t->len, s, n);
    t->len += n;
    if (width < 0) { memset(t->data + t->len, ' ', pad); t->len += pad; }
    t->data[t->len] = '\0';
}

int fio_format_long(char *buf, size_t size, long v)
{
    char d[24], s[26];
    unsigned long u = v < 0 ? 0UL - (unsigned long)v : (unsigned long)v;
    int k = 0;
    if (v < 0) s[k++] = '-';
    int nd = digits(u, 1, d);
    memcpy(s + k, d, (size_t)nd);
    return emit(buf, size, s, k + nd);
}

void fio_text_long(fio_text *t, long v, int width)
{
    char s[26];
    fio_format_long(s, sizeof s, v);
    fio_text_pad(t, s, width);
}

/* Formatted numbers go straight into the buffer; only a rare fallback needs more than 64. */
void fio_text_g(fio_text *t, double v, int prec)
{
    if (t->len + 65 > t->cap && reserve(t, 64)) return;
    int n = fio_format_g(t->data + t->len, t->cap - t->len, v, prec);
    if (n >= 0 && (size_t)n >= t->cap - t->len) {
        if (reserve(t, (size_t)n)) return;
        n = fio_format_g(t->data + t->len, t->cap - t->len, v, prec);
    }
    if (n > 0) t->len += (size_t)n;
}

void fio_text_f(fio_text *t, double v, int width, int prec)
{
    if (t->len + 97 > t->cap && reserve(t, 96)) return;
    int n = fio_format_f(t->data + t->len, t->cap - t->len, v, width, prec);
    if (n >= 0 && (size_t)n >= t->cap - t->len) {
        if (reserve(t, (size_t)n)) return;
        n = fio_format_f(t->data + t->len, t->cap - t->len, v, width, prec);
    }
    if (n > 0) t->len += (size_t)n;
}

void fio_text_csv_field(fio_text *t, const char *s)
{
    size_t n = strlen(s);
    if (!strpbrk(s, ",\"\r\n")) { fio_text_put(t, s, n); return; }
    if (reserve(t, 2 * n + 2)) return;   /* every quote doubled, and the two around */
    t->len += csv_write(t->data + t->len, t->cap - t->len, s, n);
    t->data[t->len] = '\0';
}

/* Large texts go to the file descriptor directly, after what stdio holds: no copy through the
 * stream's buffer. */
int fio_text_write(fio_text *t, FILE *fp)
{
    int bad = t->failed;
    if (!bad && t->len >= (1 << 16) && fflush(fp) == 0) {
        int fd = fileno(fp);
        for (size_t done = 0; !bad && done < t->len;) {
            ssize_t k = write(fd, t->data + done, t->len - done);
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) bad = 1;
            else done += (size_t)k;
        }
        t->len = 0;
    }
    bad = bad || (t->len && fwrite(t->data, 1, t->len, fp) != t->len);
    t->len = 0;
    if (t->data) t->data[0] = '\0';
    return bad ? -1 : 0;
}
