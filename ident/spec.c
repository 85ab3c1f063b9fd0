/* spec.c: reading fit specifications (docs/fit-format.md); every line checked. */
#include "spec.h"
#include "cli.h"
#include "fit.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A path from the spec: absolute, or relative to the spec's own directory. */
static void resolve(const char *spec_path, const char *p, char *out, size_t len)
{
    const char *slash = strrchr(spec_path, '/');
    if (p[0] == '/' || !slash) snprintf(out, len, "%s", p);
    else snprintf(out, len, "%.*s/%s", (int)(slash - spec_path), spec_path, p);
}

int ident_spec_read(const char *path, ident_spec *s, char *err, size_t errlen)
{
    memset(s, 0, sizeof *s);
    s->seed = -1;
    FILE *fp = fopen(path, "r");
    if (!fp) { snprintf(err, errlen, "%s: %s", path, strerror(errno)); return -1; }
    char line[1024];
    int lineno = 0, rc = 0;
    while (rc == 0 && fgets(line, sizeof line, fp)) {
        lineno++;
        if (!strchr(line, '\n') && !feof(fp)) { snprintf(err, errlen, "%s:%d: line too long", path, lineno); rc = -1; break; }
        char *hash = strchr(line, '#');
        if (hash) *hash = '\0';
        char *w[6];
        int nw = 0;
        for (char *t = strtok(line, " \t\r\n"); t; t = strtok(NULL, " \t\r\n")) {
            if (nw == 5) { nw = 6; break; }
            w[nw++] = t;
        }
        if (nw == 0) continue;
        char *end;
#define BAD(...) do { int k_ = snprintf(err, errlen, "%s:%d: ", path, lineno); \
                      if (k_ >= 0 && (size_t)k_ < errlen) snprintf(err + k_, errlen - (size_t)k_, __VA_ARGS__); \
                      rc = -1; } while (0)
        int want = strcmp(w[0], "bound") == 0 ? 4 : strcmp(w[0], "set") == 0 ? 3 : 2;
        if (nw != want) {
            BAD("%s takes %d value%s", w[0], want - 1, want > 2 ? "s" : "");
            break;
        }
        if (strlen(w[1]) >= sizeof s->free_list) { BAD("%s: value too long", w[0]); break; }
        if (strcmp(w[0], "data") == 0) resolve(path, w[1], s->data, sizeof s->data);
        else if (strcmp(w[0], "arm") == 0) resolve(path, w[1], s->arm, sizeof s->arm);
        else if (strcmp(w[0], "free") == 0) {
            snprintf(s->free_list, sizeof s->free_list, "%s", w[1]);
            s->free_line = lineno;
        } else if (strcmp(w[0], "algo") == 0) {
            if (!ident_fit_algorithm_known(w[1])) { BAD("algo %s is unknown (flexid fit --algo help lists them)", w[1]); break; }
            snprintf(s->algo, sizeof s->algo, "%s", w[1]);
        } else if (strcmp(w[0], "unit") == 0) {
            if (strcmp(w[1], "norm") && strcmp(w[1], "hz") && strcmp(w[1], "rad/s")) { BAD("unit %s: norm, hz or rad/s", w[1]); break; }
            snprintf(s->unit, sizeof s->unit, "%.15s", w[1]);
        }
        else if (strcmp(w[0], "starts") == 0 || strcmp(w[0], "maxeval") == 0) {
            errno = 0;
            long v = strtol(w[1], &end, 10);
            if (*end || errno || v < 1 || v > 100000000) { BAD("%s \"%s\" must be a positive integer", w[0], w[1]); break; }
            if (w[0][0] == 's') s->starts = v; else s->maxeval = v;
        } else if (strcmp(w[0], "seed") == 0) {
            errno = 0;
            long long v = strtoll(w[1], &end, 10);
            if (*end || errno || v < 0) { BAD("seed \"%s\" must be a non-negative integer", w[1]); break; }
            s->seed = v;
        } else if (strcmp(w[0], "bound") == 0) {
            double lo, hi;
            if (cli_parse_double(w[2], &lo) || cli_parse_double(w[3], &hi) || !(lo < hi)) {
                BAD("bound %s: LOWER < UPPER, finite numbers", w[1]);
                break;
            }
            if (s->nbounds == SPEC_MAX_BOUNDS || strlen(w[1]) >= sizeof s->bound[0].name) { BAD("too many bounds"); break; }
            snprintf(s->bound[s->nbounds].name, sizeof s->bound[0].name, "%s", w[1]);
            s->bound[s->nbounds].lower = lo;
            s->bound[s->nbounds].upper = hi;
            s->bound[s->nbounds++].line = lineno;
        } else if (strcmp(w[0], "set") == 0) {
            if (s->nsets == SPEC_MAX_SETS) { BAD("too many set lines"); break; }
            if (strlen(w[1]) + strlen(w[2]) + 2 > sizeof s->set[0]) { BAD("set %.40s: name and value too long", w[1]); break; }
            s->set_line[s->nsets] = lineno;
            snprintf(s->set[s->nsets++], sizeof s->set[0], "%s=%s", w[1], w[2]);
        } else {
            BAD("unknown statement \"%.40s\" (data, arm, free, bound, set, algo, starts, seed, maxeval, unit)", w[0]);
        }
#undef BAD
    }
    if (rc == 0 && ferror(fp)) { snprintf(err, errlen, "%s: read error: %s", path, strerror(errno)); rc = -1; }
    fclose(fp);
    if (rc == 0 && !s->data[0]) { snprintf(err, errlen, "%s: no `data` line", path); rc = -1; }
    return rc;
}
