/* html.h: the HTML of flexid's reports: one self-contained file (inline CSS, pictures as
 * inline SVG, no script, nothing fetched from elsewhere), readable offline and printable.
 * Every text that comes from users (file names, configuration ids, provenance) goes through
 * the escaping writers. */
#ifndef CLI_HTML_H
#define CLI_HTML_H

#include <stdio.h>

/* Text escaped for an element's content or a quoted attribute (& < > " '). */
void html_text(FILE *fp, const char *s);
/* printf, then escaped. */
void html_textf(FILE *fp, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* The document's start (doctype, head with the title and the style sheet, body) and end. */
void html_begin(FILE *fp, const char *title);
void html_end(FILE *fp);

/* Text that a printer of the text report writes to a FILE, caught in memory (open_memstream)
 * so that the HTML says it in the same words: open, print into c->fp, then html_capture_put
 * writes it escaped (one trailing newline dropped) and frees it. */
typedef struct {
    FILE *fp;
    char *buf;
    size_t len;
} html_capture;

FILE *html_capture_open(html_capture *c);   /* NULL when memory runs out */
void html_capture_put(html_capture *c, FILE *out);
/* The same, each line break kept as <br>. */
void html_capture_put_lines(html_capture *c, FILE *out);

/* A PLplot SVG (svg[len]) inlined as an <svg> element: the XML prologue and doctype dropped,
 * the root given its viewBox and size in pixels, a role and a label (escaped), its ids prefixed
 * with "fN-" (N = figno) so that several pictures in one page keep their own clip paths.
 * Refused (-1 with a message, nothing written) when the picture refers to anything outside
 * itself: a script, an image, a foreign object, a link or url() not to "#", any http(s) URL. */
int html_svg(FILE *fp, const char *svg, size_t len, int figno, const char *label, char *err, size_t errlen);

#endif
