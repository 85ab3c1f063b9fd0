/* html.c: the HTML writer of the reports (html.h): escaping, the page's frame and style sheet,
 * text caught from the text report's printers, and PLplot's SVG made fit to inline. */
#include "html.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void html_text(FILE *fp, const char *s)
{
    for (; s && *s; s++) {
        switch (*s) {
        case '&': fputs("&amp;", fp); break;
        case '<': fputs("&lt;", fp); break;
        case '>': fputs("&gt;", fp); break;
        case '"': fputs("&quot;", fp); break;
        case '\'': fputs("&#39;", fp); break;
        default:
            /* control characters other than tab and line breaks have no place in HTML text */
            if ((unsigned char)*s < 0x20 && *s != '\n' && *s != '\t' && *s != '\r') fputs("\xEF\xBF\xBD", fp);
            else fputc(*s, fp);
        }
    }
}

void html_textf(FILE *fp, const char *fmt, ...)
{
    char buf[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    html_text(fp, buf);
}

/* Print-friendly and plain: system fonts, tables that fit the page, pictures as wide as the
 * text, nothing that needs a network or a script. */
static const char style[] =
    "body{font-family:\"DejaVu Sans\",Helvetica,Arial,sans-serif;max-width:64em;margin:1.5em auto;padding:0 1em;"
    "color:#111;line-height:1.45;font-size:15px}\n"
    "h1{font-size:1.55em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #bbb;margin-top:1.8em}"
    "h3{font-size:1.05em}\n"
    ".sub{color:#444;margin-top:0}\n"
    ".verdict{padding:.7em 1em;border-left:.45em solid #888;background:#f4f4f4;font-weight:bold}\n"
    ".verdict.good{border-color:#2e8b2e;background:#edf7ed}.verdict.caution{border-color:#c98a00;background:#fff6df}"
    ".verdict.bad{border-color:#c62828;background:#fdecea}\n"
    "table{border-collapse:collapse;margin:.4em 0 1em;font-size:.86em}"
    "th,td{border:1px solid #c8c8c8;padding:.15em .5em;text-align:right;vertical-align:top}"
    "th{background:#f0f0f0}.l{text-align:left}table.wide{font-size:.78em}\n"
    "tr.outlier td{background:#fde0dc}tr.unpaired td{background:#fff2c6}tr.ignored td{color:#777}"
    "tr.standsout td{background:#fde0dc}tr.best td{font-weight:bold}\n"
    "ul.warnings li{margin:.2em 0}.none{color:#555}\n"
    "figure{margin:1em 0}figure svg{display:block;max-width:100%;height:auto}"
    "figcaption{font-size:.88em;color:#333;margin-top:.3em;max-width:60em}\n"
    "pre{white-space:pre-wrap;background:#f6f6f6;border:1px solid #e2e2e2;padding:.5em .7em;font-size:.85em}\n"
    "code{font-size:.92em}dl{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}dt{font-weight:bold}"
    "dd{margin:0}\n"
    "footer{border-top:1px solid #bbb;margin-top:2.5em;padding-top:.5em;font-size:.85em;color:#333}\n"
    "@media print{body{max-width:none;margin:0;font-size:11pt}h2{break-after:avoid}"
    "figure,table,.verdict{break-inside:avoid}}\n";

void html_begin(FILE *fp, const char *title)
{
    fputs("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
          "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>", fp);
    html_text(fp, title);
    fprintf(fp, "</title>\n<style>\n%s</style>\n</head>\n<body>\n", style);
}

void html_end(FILE *fp) { fputs("</body>\n</html>\n", fp); }

FILE *html_capture_open(html_capture *c)
{
    c->buf = NULL;
    c->len = 0;
    c->fp = open_memstream(&c->buf, &c->len);
    return c->fp;
}

static void put(html_capture *c, FILE *out, int breaks)
{
    if (c->fp) fclose(c->fp);   /* fixes buf and len */
    c->fp = NULL;
    if (c->buf && c->len && c->buf[c->len - 1] == '\n') c->buf[c->len - 1] = '\0';
    for (char *line = c->buf, *nl; line; line = nl ? nl + 1 : NULL) {
        nl = breaks ? strchr(line, '\n') : NULL;
        if (nl) *nl = '\0';
        html_text(out, line);
        if (nl) fputs("<br>\n", out);
    }
    free(c->buf);
    c->buf = NULL;
}

void html_capture_put(html_capture *c, FILE *out) { put(c, out, 0); }
void html_capture_put_lines(html_capture *c, FILE *out) { put(c, out, 1); }

/* ---------------------------------------------------------------- SVG */

/* Case-insensitive search within [s, end). */
static const char *find(const char *s, const char *end, const char *what)
{
    size_t n = strlen(what);
    for (; s + n <= end; s++)
        if (strncasecmp(s, what, n) == 0) return s;
    return NULL;
}

/* The value of attribute name="..." within the tag [tag, end), into buf. */
static int attribute(const char *tag, const char *end, const char *name, char *buf, size_t len)
{
    char key[64];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *p = find(tag, end, key);
    if (!p) {   /* PLplot writes one attribute per line */
        snprintf(key, sizeof key, "\n%s=\"", name);
        p = find(tag, end, key);
    }
    if (!p) {
        snprintf(key, sizeof key, "\t%s=\"", name);
        p = find(tag, end, key);
    }
    if (!p) return -1;
    p += strlen(key);
    const char *q = memchr(p, '"', (size_t)(end - p));
    if (!q || (size_t)(q - p) >= len) return -1;
    snprintf(buf, len, "%.*s", (int)(q - p), p);
    return 0;
}

/* Anything by which the picture would reach outside itself. */
static const char *external_reference(const char *s, const char *end)
{
    static const char *const never[] = { "<script", "<foreignobject", "<image", "<iframe", "<object", "<embed",
                                         "@import", "javascript:", "http:", "https:", "data:", "file:" };
    for (size_t i = 0; i < sizeof never / sizeof never[0]; i++)
        if (find(s, end, never[i])) return never[i];
    for (const char *p = s; (p = find(p, end, "url(")); p += 4)
        if (p[4] != '#') return "url() other than to #id";
    for (const char *p = s; (p = find(p, end, "href=\"")); p += 6)
        if (p[6] != '#') return "href other than to #id";
    return NULL;
}

/* n bytes of markup with the indentation after each line break left out: PLplot indents every
 * attribute of every element, a third of a picture's bytes. */
static void put_squeezed(FILE *fp, const char *p, size_t n)
{
    for (const char *end = p + n; p < end;) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        const char *stop = nl ? nl + 1 : end;
        fwrite(p, 1, (size_t)(stop - p), fp);
        p = stop;
        while (nl && p < end && (*p == ' ' || *p == '\t')) p++;
    }
}

int html_svg(FILE *fp, const char *svg, size_t len, int figno, const char *label, char *err, size_t errlen)
{
    const char *end = svg + len, *root = find(svg, end, "<svg"), *close = NULL;
    for (const char *p = root; p && (p = find(p, end, "</svg>")); p += 6) close = p;
    const char *rootend = root ? memchr(root, '>', (size_t)(end - root)) : NULL;
    if (!root || !close || !rootend || rootend > close) { snprintf(err, errlen, "the picture is not an SVG document"); return -1; }
    const char *body = rootend + 1, *why = external_reference(body, close);
    if (why) { snprintf(err, errlen, "the picture refers outside itself (%s): refused", why); return -1; }
    char box[128], w[32], h[32];
    if (attribute(root, rootend, "viewBox", box, sizeof box)) { snprintf(err, errlen, "the picture has no viewBox"); return -1; }
    double bx, by, bw, bh;
    if (sscanf(box, "%lf %lf %lf %lf", &bx, &by, &bw, &bh) != 4 || !(bw > 0) || !(bh > 0)) {
        snprintf(err, errlen, "the picture's viewBox \"%s\" is empty", box);
        return -1;
    }
    /* PLplot's size is in points at 72 per inch, the viewBox its pixels: the pixels it was drawn at */
    snprintf(w, sizeof w, "%g", bw);
    snprintf(h, sizeof h, "%g", bh);
    fprintf(fp, "<svg viewBox=\"%g %g %g %g\" width=\"%s\" height=\"%s\" role=\"img\" aria-label=\"", bx, by, bw, bh, w, h);
    html_text(fp, label);
    fputs("\">", fp);
    /* ids and references to them, prefixed: PLplot numbers its clip paths from 0 in every file */
    char prefix[32];
    snprintf(prefix, sizeof prefix, "f%d-", figno);
    /* the next place of each kind, searched again only once passed: one pass over the picture */
    static const char *const kinds[3] = { "id=\"", "url(#", "href=\"#" };
    const char *at[3] = { NULL, NULL, NULL }, *p = body;
    while (p < close) {
        for (int k = 0; k < 3; k++)
            if (!at[k] || at[k] < p) {
                at[k] = find(p, close, kinds[k]);
                /* an attribute id, not the end of another name (xid=) */
                while (k == 0 && at[k] && strchr(" \n\t", at[k][-1]) == NULL) at[k] = find(at[k] + 4, close, kinds[k]);
                if (!at[k]) at[k] = close;
            }
        int next = 0;
        for (int k = 1; k < 3; k++)
            if (at[k] < at[next]) next = k;
        if (at[next] >= close) { put_squeezed(fp, p, (size_t)(close - p)); break; }
        const char *after = at[next] + strlen(kinds[next]);
        put_squeezed(fp, p, (size_t)(after - p));
        fputs(prefix, fp);
        p = after;
    }
    fputs("</svg>", fp);
    return 0;
}
