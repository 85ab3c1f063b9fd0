/* arm_out.c: a calibrated arm as a description file (docs/arm-format.md): the arm's own
 * description with every `param` line carrying the arm's current value, behind a comment
 * block, so that `--arm FILE` gives back the calibrated model with its comments and layout. */
#include "formats_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

fio_status fio_write_arm(FILE *fp, const char *text, const flex_arm *arm, const char *comment)
{
    if (!fp || !text || !arm) return FIO_EINVAL;
    for (const char *c = comment; c && *c;) {   /* each line of the comment behind "# " */
        size_t n = strcspn(c, "\n");
        fprintf(fp, "# %.*s\n", (int)n, c);
        c += n + (c[n] == '\n');
    }
    for (const char *p = text; *p;) {
        size_t n = strcspn(p, "\n");
        const char *s = p;
        while (s < p + n && (*s == ' ' || *s == '\t')) s++;
        char name[64];
        double v;
        /* param NAME VALUE [# comment]: the value replaced, the comment kept */
        if (strncmp(s, "param", 5) == 0 && (s[5] == ' ' || s[5] == '\t') && sscanf(s + 5, " %63s", name) == 1) {
            const char *val = s + 5;
            while (*val == ' ' || *val == '\t') val++;
            val += strlen(name);
            while (*val == ' ' || *val == '\t') val++;
            size_t vlen = strcspn(val, " \t#\r\n");
            int i = flex_arm_param_index(arm, name);
            if (i >= 0 && flex_arm_param_value(arm, i, &v) == FLEX_OK) {
                const char *rest = val + vlen;
                char num[40];
                if (isinf(v)) snprintf(num, sizeof num, "%s", v > 0 ? "inf" : "-inf");
                else   /* the shortest digits that read back as the same double */
                    for (int prec = 12; prec <= 17; prec++) {
                        snprintf(num, sizeof num, "%.*g", prec, v);
                        if (strtod(num, NULL) == v) break;
                    }
                /* the comment stays in its column when the new value fits before it */
                size_t sp = 0;
                while (rest + sp < p + n && (rest[sp] == ' ' || rest[sp] == '\t')) sp++;
                const char *note = rest + sp;
                int field = (int)(vlen + sp), need = (int)strlen(num) + 1;
                fprintf(fp, "%.*s", (int)(val - p), p);
                if (note < p + n) fprintf(fp, "%-*s%.*s\n", field > need ? field : need, num, (int)(p + n - note), note);
                else fprintf(fp, "%s\n", num);
                p += n + (p[n] == '\n');
                continue;
            }
        }
        fprintf(fp, "%.*s\n", (int)n, p);
        p += n + (p[n] == '\n');
    }
    return ferror(fp) ? FIO_EIO : FIO_OK;
}
