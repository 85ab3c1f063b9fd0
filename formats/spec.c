/* spec.c: fit specifications (docs/fit-format.md): the dataset, free parameters, bounds,
 * algorithm, starts and seed of a fit, so that `flexid fit SPEC.fit` reproduces a result;
 * every line checked against the limits the fit itself has. */
#include "formats_impl.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_LINE = 1024 };

#define bad(msg, path, line, ...) fio_at(msg, FIO_ESYNTAX, path, line, __VA_ARGS__)

/* The statements that hold one value: a second one is refused rather than silently winning. */
static const char *const single[] = { "data", "arm", "free", "algo", "unit", "starts", "seed", "maxeval" };
enum { NSINGLE = sizeof single / sizeof single[0] };

/* One statement (words w[nw]) into s; seen[i]: the line of single[i] so far, 0 if none. */
static fio_status statement(fio_spec *s, const char *path, int lineno, char **w, int nw, int *seen, char *msg)
{
    char *end;
    int want = strcmp(w[0], "bound") == 0 ? 4 : strcmp(w[0], "set") == 0 ? 3 : 2;
    if (nw != want) return bad(msg, path, lineno, "%s takes %d value%s", w[0], want - 1, want > 2 ? "s" : "");
    for (int i = 0; i < NSINGLE; i++)
        if (strcmp(w[0], single[i]) == 0) {
            if (seen[i]) return bad(msg, path, lineno, "%s given twice (first on line %d)", w[0], seen[i]);
            seen[i] = lineno;
        }
    if (strlen(w[1]) >= sizeof s->free_list) return bad(msg, path, lineno, "%s: value too long", w[0]);
    if (strcmp(w[0], "data") == 0) fio_resolve(path, w[1], s->data, sizeof s->data);
    else if (strcmp(w[0], "arm") == 0) fio_resolve(path, w[1], s->arm, sizeof s->arm);
    else if (strcmp(w[0], "free") == 0) {
        snprintf(s->free_list, sizeof s->free_list, "%s", w[1]);
        s->free_line = lineno;
    } else if (strcmp(w[0], "algo") == 0) {
        if (!ident_algorithm_known(w[1]))
            return bad(msg, path, lineno, "algo %.40s is unknown (flexid fit --algo help lists them)", w[1]);
        snprintf(s->algo, sizeof s->algo, "%s", w[1]);
    } else if (strcmp(w[0], "unit") == 0) {
        ident_unit u;
        if (ident_unit_parse(w[1], &u)) return bad(msg, path, lineno, "unit %.40s: norm, Hz or rad/s", w[1]);
        snprintf(s->unit, sizeof s->unit, "%.15s", w[1]);
    } else if (strcmp(w[0], "starts") == 0 || strcmp(w[0], "maxeval") == 0) {
        long hi = w[0][0] == 's' ? IDENT_MAX_STARTS : IDENT_MAX_MAXEVAL;   /* the fit's own limits */
        errno = 0;
        long v = strtol(w[1], &end, 10);
        if (*end || errno || v < 1 || v > hi)
            return bad(msg, path, lineno, "%s \"%.40s\" must be an integer from 1 to %ld", w[0], w[1], hi);
        if (w[0][0] == 's') s->starts = v;
        else s->maxeval = v;
    } else if (strcmp(w[0], "seed") == 0) {
        errno = 0;
        long long v = strtoll(w[1], &end, 10);
        if (*end || errno || v < 0 || v > 2147483647LL)
            return bad(msg, path, lineno, "seed \"%.40s\" must be an integer from 0 to 2147483647", w[1]);
        s->seed = v;
    } else if (strcmp(w[0], "bound") == 0) {
        double lo, hi;
        if (fio_parse_double(w[2], &lo) || fio_parse_double(w[3], &hi) || !(lo < hi))
            return bad(msg, path, lineno, "bound %.40s: LOWER < UPPER, finite numbers", w[1]);
        if (s->nbounds == FIO_SPEC_MAX_BOUNDS || strlen(w[1]) >= sizeof s->bound[0].name)
            return bad(msg, path, lineno, "too many bounds");
        for (int i = 0; i < s->nbounds; i++)
            if (strcmp(s->bound[i].name, w[1]) == 0)
                return bad(msg, path, lineno, "bound %s given twice (first on line %d)", w[1], s->bound[i].line);
        snprintf(s->bound[s->nbounds].name, sizeof s->bound[0].name, "%s", w[1]);
        s->bound[s->nbounds].lower = lo;
        s->bound[s->nbounds].upper = hi;
        s->bound[s->nbounds++].line = lineno;
    } else if (strcmp(w[0], "set") == 0) {
        if (s->nsets == FIO_SPEC_MAX_SETS) return bad(msg, path, lineno, "too many set lines");
        size_t a = strlen(w[1]), b = strlen(w[2]);
        if (a + b + 2 > sizeof s->set[0]) return bad(msg, path, lineno, "set %.40s: name and value too long", w[1]);
        char *dst = s->set[s->nsets];
        memcpy(dst, w[1], a);
        dst[a] = '=';
        memcpy(dst + a + 1, w[2], b + 1);
        s->set_line[s->nsets++] = lineno;
    } else {
        return bad(msg, path, lineno,
                   "unknown statement \"%.40s\" (data, arm, free, bound, set, algo, starts, seed, maxeval, unit)", w[0]);
    }
    return FIO_OK;
}

fio_status fio_read_spec(const char *path, fio_spec *s, char *msg)
{
    memset(s, 0, sizeof *s);
    s->seed = -1;
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        return fio_at(msg, FIO_EIO, path, 0, "%s", strerror(errno));
    }
    char line[MAX_LINE + 1];
    int lineno = 0, c, seen[NSINGLE] = { 0 };
    fio_status st = FIO_OK;
    while (!st) {
        size_t n = 0;
        int nul = 0;
        while ((c = getc(fp)) != EOF && c != '\n') {
            if (c == '\0') nul = 1;
            if (n < MAX_LINE) line[n] = (char)c;
            n++;
        }
        if (c == EOF && n == 0) break;
        lineno++;
        if (nul) { st = bad(msg, path, lineno, "NUL byte (not a text file?)"); break; }
        if (n >= MAX_LINE) { st = bad(msg, path, lineno, "line longer than %d bytes", MAX_LINE - 1); break; }
        line[n] = '\0';
        char *hash = strchr(line, '#');
        if (hash) *hash = '\0';
        char *w[6];
        int nw = 0;
        for (char *p = line; *p;) {   /* words in place */
            while (*p && strchr(" \t\r", *p)) *p++ = '\0';
            if (!*p) break;
            if (nw < 6) w[nw] = p;
            nw++;
            while (*p && !strchr(" \t\r", *p)) p++;
        }
        if (nw > 5) nw = 6;
        if (nw) st = statement(s, path, lineno, w, nw, seen, msg);
        if (c == EOF) break;
    }
    if (!st && ferror(fp)) st = fio_at(msg, FIO_EIO, path, 0, "read error: %s", strerror(errno));
    fclose(fp);
    if (!st && !s->data[0]) st = fio_at(msg, FIO_ESYNTAX, path, 0, "no `data` line");
    return st;
}
