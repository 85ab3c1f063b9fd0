/* common.c: what the readers and writers of every format share: status texts, numbers, lock
 * lists, quoted CSV fields, the angle columns of a header. */
#include "formats_impl.h"
#include "csvread.h"

#include <csv.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

const char *fio_strerror(fio_status st)
{
    switch (st) {
    case FIO_OK: return "success";
    case FIO_EINVAL: return "invalid argument";
    case FIO_ENOMEM: return "out of memory";
    case FIO_EIO: return "cannot read the file";
    case FIO_ESYNTAX: return "malformed file";
    case FIO_ELIMIT: return "beyond a limit of the format";
    }
    return "unknown status";
}

fio_status fio_at(char *msg, fio_status st, const char *where, int line, const char *fmt, ...)
{
    if (!msg) return st;
    int k = line > 0 ? snprintf(msg, FIO_ERRLEN, "%s:%d: ", where, line) : snprintf(msg, FIO_ERRLEN, "%s: ", where);
    va_list ap;
    va_start(ap, fmt);
    if (k >= 0 && k < FIO_ERRLEN) vsnprintf(msg + k, (size_t)(FIO_ERRLEN - k), fmt, ap);
    va_end(ap);
    return st;
}

fio_status fio_parse_double(const char *s, double *v)
{
    char *end;
    while (*s == ' ') s++;
    if (!*s) return FIO_ESYNTAX;
    errno = 0;
    *v = strtod(s, &end);
    while (*end == ' ' || *end == '\r') end++;
    return end != s && *end == '\0' && errno != ERANGE && isfinite(*v) ? FIO_OK : FIO_ESYNTAX;
}

fio_status fio_parse_angle(const char *s, double *deg)
{
    return fio_parse_double(s, deg) == FIO_OK && fabs(*deg) <= FIO_ANGLE_MAX ? FIO_OK : FIO_ESYNTAX;
}

fio_status fio_parse_locks(const char *s, int njoints, unsigned *mask, char *msg, size_t msglen)
{
    *mask = 0;
    const char *p = s;
    while (*p) {
        while (*p == ' ' || *p == ',' || *p == '\r') p++;
        if (!*p) break;
        char *end;
        errno = 0;
        long j = strtol(p, &end, 10);
        if (end == p || errno || (*end && *end != ' ' && *end != ',' && *end != '\r')) {
            if (msg) snprintf(msg, msglen, "\"%.60s\": expected joint numbers separated by commas or spaces", s);
            return FIO_ESYNTAX;
        }
        if (j < 1 || j > njoints) {
            if (msg) snprintf(msg, msglen, "\"%.60s\": joint %ld does not exist (the arm has joints 1-%d)", s, j, njoints);
            return FIO_ESYNTAX;
        }
        *mask |= 1u << (j - 1);
        p = end;
    }
    return FIO_OK;
}

void fio_format_locks(unsigned mask, int njoints, char *buf, size_t len)
{
    size_t k = 0;
    buf[0] = '\0';
    for (int j = 0; j < njoints && k < len; j++)
        if (mask >> j & 1u) {
            int w = snprintf(buf + k, len - k, "%s%d", k ? " " : "", j + 1);
            if (w < 0) break;
            k += (size_t)w;
        }
}

void fio_csv_field(FILE *fp, const char *s)
{
    if (strpbrk(s, ",\"\r\n")) csv_fwrite(fp, s, strlen(s));
    else fputs(s, fp);
}

void fio_angle_header(FILE *fp, int njoints)
{
    for (int j = 0; j < njoints; j++) fprintf(fp, ",theta%d_deg", j + 1);
}

int csvr_angle_columns(const csvr *in, int njoints, int *col)
{
    for (int j = 0; j < njoints; j++) {
        char name[32];
        snprintf(name, sizeof name, "theta%d_deg", j + 1);
        if ((col[j] = csvr_column(in, name)) < 0) return j + 1;
    }
    return 0;
}

void fio_resolve(const char *spec_path, const char *p, char *out, size_t len)
{
    const char *slash = strrchr(spec_path, '/');
    if (p[0] == '/' || !slash) { snprintf(out, len, "%s", p); return; }
    int dir = (int)(slash - spec_path);
    while (strncmp(p, "../", 3) == 0 && dir > 0) {   /* step the spec's directory up instead */
        int up = dir - 1;
        while (up >= 0 && spec_path[up] != '/') up--;
        const char *last = spec_path + up + 1;
        if ((int)(spec_path + dir - last) == 2 && strncmp(last, "..", 2) == 0) break;   /* ../.. stays */
        if ((int)(spec_path + dir - last) == 1 && *last == '.') break;
        dir = up;
        p += 3;
    }
    if (dir > 0) snprintf(out, len, "%.*s/%s", dir, spec_path, p);
    else if (dir == 0) snprintf(out, len, "/%s", p);   /* the spec sat in / */
    else snprintf(out, len, "%s", p);
}

const char *fio_trim(const char *s, char *buf, size_t len)
{
    while (*s == ' ' || *s == '\t') s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r')) n--;
    if (n >= len) n = len - 1;
    memcpy(buf, s, n);
    buf[n] = '\0';
    return buf;
}
