/* plot.c: pictures with PLplot (its svg and pngcairo devices render without a display),
 * loaded on the first picture (plplot_api.h). White page, a fixed palette so the families keep
 * their colours in every picture, titles and axis labels on every panel, the legend beside the
 * data (never over it), markers drawn as outlines (points under them stay visible; and as
 * polygons, not font glyphs, so they look alike on every device). */
#include "plot.h"
#include "plplot_api.h"

#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* cmap0 entries: 0 the background, 1 the axes and text, 2.. the series palette, then the grid
 * and the light band colours */
enum { FG = 1, SERIES0 = 2, GRID = SERIES0 + PLOT_NCOLORS, BAND0 = GRID + 1, NCMAP0 = BAND0 + PLOT_NBANDS };
static const int palette[PLOT_NCOLORS][3] = {
    { 31, 119, 180 },   /* PLOT_T: blue */
    { 214, 39, 40 },    /* PLOT_R: red */
    { 44, 160, 44 }, { 255, 127, 14 }, { 148, 103, 189 }, { 140, 86, 75 }, { 23, 190, 207 }, { 110, 110, 110 },
};
static const int bands[PLOT_NBANDS][3] = { { 232, 232, 232 }, { 250, 214, 214 }, { 214, 228, 248 }, { 252, 240, 200 } };

static plplot_api pl;   /* filled once by plplot_load; the CLI draws from one thread */
static int pl_loaded;

const plplot_api *plplot_load(char *err, size_t errlen)
{
    if (pl_loaded) return &pl;
    /* the soname of Debian's libplplot17; RTLD_LOCAL keeps its symbols out of ours */
    void *h = dlopen("libplplot.so.17", RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        snprintf(err, errlen, "pictures need PLplot (Debian: libplplot17 and plplot-driver-cairo): %s", dlerror());
        return NULL;
    }
#define PLPLOT_LOAD(ret, name, args)                                                                 \
    if (!(*(void **)&pl.name = dlsym(h, "c_" #name))) {                                            \
        snprintf(err, errlen, "PLplot lacks c_" #name ": not the expected release 5.15");         \
        dlclose(h);                                                                                \
        return NULL;                                                                               \
    }
    PLPLOT_FUNCTIONS(PLPLOT_LOAD)
#undef PLPLOT_LOAD
    pl_loaded = 1;
    return &pl;
}

static const char *device_of(const char *path)
{
    size_t n = strlen(path);
    if (n > 4 && strcmp(path + n - 4, ".svg") == 0) return "svg";
    if (n > 4 && strcmp(path + n - 4, ".png") == 0) return "pngcairo";
    return NULL;
}

int plot_check_path(const char *path, char *err, size_t errlen)
{
    if (device_of(path)) return 0;
    snprintf(err, errlen, "%s: a plot file must end in .svg or .png", path);
    return -1;
}

/* ---------------------------------------------------------------- page */

/* The page being drawn: its size and the text metrics the layout needs, in normalized page
 * coordinates (0..1 across and up). */
typedef struct {
    double w, h;          /* pixels */
    double ch;            /* height of a character at scale 1, as a fraction of the page height */
    double cw;            /* width of an average character at scale 1, fraction of the page width */
    double chx;           /* height of a character, fraction of the page width (rotated text) */
} page;

/* Start PLplot on the output's temporary (output.h), or on a temporary file in TMPDIR for
 * text in memory. */
static int begin(const plot_dest *d, int w, int h, char *tmp, size_t tmplen, page *pg, char *err, size_t errlen)
{
    const char *name = d->out ? cli_out_name(d->out) : NULL;
    if ((name && plot_check_path(name, err, errlen)) || !plplot_load(err, errlen)) return -1;
    if (d->out) {
        snprintf(tmp, tmplen, "%s", cli_out_path(d->out));
    } else {
        const char *dir = getenv("TMPDIR");
        snprintf(tmp, tmplen, "%s/flexid-picture-XXXXXX", dir && *dir ? dir : "/tmp");
        int fd = mkstemp(tmp);
        if (fd < 0) { snprintf(err, errlen, "picture: cannot write %s: %s", tmp, strerror(errno)); return -1; }
        close(fd);
    }
    pl.plsdev(name ? device_of(name) : "svg");
    pl.plsfnam(tmp);
    pl.plspage(0, 0, w, h, 0, 0);
    pl.plscolbg(255, 255, 255);
    pl.plinit();
    pl.plscmap0n(NCMAP0);
    pl.plscol0(0, 255, 255, 255);
    pl.plscol0(FG, 0, 0, 0);
    for (int i = 0; i < PLOT_NCOLORS; i++) pl.plscol0(SERIES0 + i, palette[i][0], palette[i][1], palette[i][2]);
    pl.plscol0(GRID, 215, 215, 215);
    for (int i = 0; i < PLOT_NBANDS; i++) pl.plscol0(BAND0 + i, bands[i][0], bands[i][1], bands[i][2]);
    pl.plfontld(1);
    pl.pladv(0);
    /* the svg device writes its fonts a quarter larger than pngcairo draws them (font-size 20
     * against about 16 pixels), so it gets smaller characters and both show text of one size */
    double gain = name && strcmp(device_of(name), "pngcairo") == 0 ? 1.0 : 1.25;
    PLFLT def, ht, x0, x1, y0, y1;
    /* one text size on every page, whatever its size (PLplot scales its default with the page):
     * 5.37 mm at 72 pixels per inch, about 16 pixels drawn */
    pl.plschr(5.37 / gain, 1);
    pl.plgchr(&def, &ht);
    pl.plgspa(&x0, &x1, &y0, &y1);
    pg->w = w;
    pg->h = h;
    pg->ch = gain * ht / (y1 - y0);
    pg->chx = gain * ht / (x1 - x0);
    pg->cw = 0.7 * pg->chx;   /* measured: an average glyph of these fonts is 0.7 of the text's height wide */
    return 0;
}

/* End the page: check the output's file (PLplot reports no write error: an empty file is the
 * sign of one), or read the text back into memory. */
static int finish(plot_dest *d, const char *tmp, char *err, size_t errlen)
{
    pl.plend();
    const char *what = d->out ? cli_out_name(d->out) : "picture";
    FILE *fp = fopen(tmp, "rb");
    long size = -1;
    if (fp && fseek(fp, 0, SEEK_END) == 0) size = ftell(fp);
    if (size > 0 && !d->out) {
        d->svg = malloc((size_t)size + 1);
        if (d->svg && (fseek(fp, 0, SEEK_SET) != 0 || fread(d->svg, 1, (size_t)size, fp) != (size_t)size)) {
            free(d->svg);
            d->svg = NULL;
        }
        if (d->svg) {
            d->svg[size] = '\0';
            d->len = (size_t)size;
        }
    }
    if (fp) fclose(fp);
    if (!d->out) unlink(tmp);
    if (size <= 0 || (!d->out && !d->svg)) {
        snprintf(err, errlen, "%s: the picture could not be written", what);
        return -1;
    }
    return 0;
}

/* ---------------------------------------------------------------- text */

/* Text drawn as given: PLplot's escape character '#' doubled. */
static const char *literal(const char *s, char *buf, size_t len)
{
    size_t k = 0;
    for (; s && *s && k + 2 < len; s++) {
        if (*s == '#') buf[k++] = '#';
        buf[k++] = *s;
    }
    buf[k] = '\0';
    return buf;
}

static void mtex(const char *side, double disp, double pos, double just, const char *text)
{
    char buf[1024];
    if (text && *text) pl.plmtex(side, disp, pos, just, literal(text, buf, sizeof buf));
}

static void ptex(double x, double y, double dx, double dy, double just, const char *text)
{
    char buf[1024];
    if (text && *text) pl.plptex(x, y, dx, dy, just, literal(text, buf, sizeof buf));
}

/* ---------------------------------------------------------------- drawing primitives */

/* The world box of the current viewport and its size on the page, for shapes that must keep
 * their proportions (markers) whatever the axes. */
typedef struct {
    double x0, x1, y0, y1;     /* world */
    double vx0, vx1, vy0, vy1; /* normalized page */
    const page *pg;
} frame;

static void set_frame(frame *f, const page *pg, double vx0, double vx1, double vy0, double vy1, double x0, double x1,
                      double y0, double y1)
{
    *f = (frame){ x0, x1, y0, y1, vx0, vx1, vy0, vy1, pg };
    pl.plvpor(vx0, vx1, vy0, vy1);
    pl.plwind(x0, x1, y0, y1);
}

static void set_color(int col) { pl.plcol0(col); }

static void line_style(plot_style s, double width)
{
    pl.pllsty(s == PLOT_DASHED ? 2 : s == PLOT_DOTTED ? 8 : 1);
    pl.plwidth(width > 0 ? width : 1.0);
}

static void reset_style(void)
{
    pl.pllsty(1);
    pl.plwidth(1.0);
}

/* A marker at world (x, y), r its radius as a fraction of the page width. */
static void marker(const frame *f, double x, double y, plot_mark m, int filled, double r)
{
    static const double circle[11][2] = { { 1, 0 }, { 0.809, 0.588 }, { 0.309, 0.951 }, { -0.309, 0.951 },
                                          { -0.809, 0.588 }, { -1, 0 }, { -0.809, -0.588 }, { -0.309, -0.951 },
                                          { 0.309, -0.951 }, { 0.809, -0.588 }, { 1, 0 } };
    static const double square[5][2] = { { -0.8, -0.8 }, { 0.8, -0.8 }, { 0.8, 0.8 }, { -0.8, 0.8 }, { -0.8, -0.8 } };
    static const double tri[4][2] = { { 0, 1.1 }, { 0.95, -0.55 }, { -0.95, -0.55 }, { 0, 1.1 } };
    static const double down[4][2] = { { 0, -1.1 }, { 0.95, 0.55 }, { -0.95, 0.55 }, { 0, -1.1 } };
    static const double diamond[5][2] = { { 0, 1.15 }, { 0.9, 0 }, { 0, -1.15 }, { -0.9, 0 }, { 0, 1.15 } };
    static const double cross[5][2] = { { -0.85, -0.85 }, { 0.85, 0.85 }, { 0, 0 }, { -0.85, 0.85 }, { 0.85, -0.85 } };
    const double(*shape)[2] = circle;
    int n = 11;
    switch (m) {
    case PLOT_MARK_CIRCLE: break;
    case PLOT_MARK_SQUARE: shape = square; n = 5; break;
    case PLOT_MARK_TRIANGLE: shape = tri; n = 4; break;
    case PLOT_MARK_DOWN: shape = down; n = 4; break;
    case PLOT_MARK_DIAMOND: shape = diamond; n = 5; break;
    case PLOT_MARK_CROSS: shape = cross; n = 5; filled = 0; break;
    }
    /* world units per page-width fraction, across and up (the page is w x h pixels) */
    double sx = (f->x1 - f->x0) / (f->vx1 - f->vx0), sy = (f->y1 - f->y0) / (f->vy1 - f->vy0) * f->pg->w / f->pg->h;
    PLFLT px[11], py[11];
    for (int i = 0; i < n; i++) {
        px[i] = x + r * shape[i][0] * sx;
        py[i] = y + r * shape[i][1] * sy;
    }
    if (filled) pl.plfill(n - 1, px, py);
    pl.plline(n, px, py);
}

static double range_pos(double v, double lo, double hi) { return (v - lo) / (hi - lo); }

/* ---------------------------------------------------------------- legends */

enum { LEGEND_MAX = 48, LEGEND_CHARS = 34 };
typedef enum { ENTRY_LINE, ENTRY_MARK, ENTRY_BOX } entry_kind;
typedef struct {
    entry_kind kind;
    char text[192];
    int color;
    plot_style style;
    plot_mark mark;
    int filled;
    double width;
} legend_entry;

static const double LEGEND_SCALE = 0.8;   /* legend text, relative to the axes' text */
static const double MARK_R = 0.0055;      /* marker radius: a little over half a percent of the page width */
static const double THIN_R = 0.0042;      /* the smaller markers of a thinned (dense) series */

/* Markers of a thinned series: every k-th point, so that neighbours do not overlap on a
 * frame vw wide (normalized page); 1 for a series drawn whole. */
static int thin_stride(const plot_series *se, double vw)
{
    if (!se->thin || se->style != PLOT_POINTS) return 1;
    int finite = 0;
    for (int i = 0; i < se->n; i++) finite += isfinite(se->x[i]) && isfinite(se->y[i]);
    int k = (int)ceil(finite * 2.0 * THIN_R / vw);
    return k > 1 ? k : 1;
}

static int add_entry(legend_entry *e, int n, entry_kind kind, const char *text, const char *note, int color,
                     plot_style style, plot_mark mark, int filled, double width)
{
    if (!text || !*text || n == LEGEND_MAX) return n;
    legend_entry add = { kind, "", color, style, mark, filled, width };
    snprintf(add.text, sizeof add.text, "%s%s", text, note ? note : "");
    for (int i = 0; i < n; i++)
        if (strcmp(e[i].text, add.text) == 0) return n;   /* one entry per text */
    e[n] = add;
    return n + 1;
}

static int panel_legend(const plot_panel *p, double vw, legend_entry *e)
{
    int n = 0;
    for (int s = 0; s < p->nseries; s++) {
        const plot_series *se = &p->series[s];
        int shown = se->n == 0, finite = 0;   /* no points: an entry only */
        for (int i = 0; i < se->n; i++) finite += isfinite(se->x[i]) && isfinite(se->y[i]);
        if (!shown && !finite) continue;
        char note[64] = "";
        int k = thin_stride(se, vw);
        if (k > 1) snprintf(note, sizeof note, ": 1 point in %d shown", k);
        n = add_entry(e, n, se->style == PLOT_POINTS ? ENTRY_MARK : ENTRY_LINE, se->label, note,
                      SERIES0 + se->color % PLOT_NCOLORS, se->style, se->mark, se->filled, se->width);
    }
    for (int b = 0; b < p->nbands; b++)
        n = add_entry(e, n, ENTRY_BOX, p->bands[b].legend, NULL, BAND0 + p->bands[b].color % PLOT_NBANDS, PLOT_LINE,
                      PLOT_MARK_CIRCLE, 0, 0);
    for (int v = 0; v < p->nvlines; v++)
        n = add_entry(e, n, ENTRY_LINE, p->vlines[v].legend, NULL, SERIES0 + p->vlines[v].color % PLOT_NCOLORS,
                      p->vlines[v].style, PLOT_MARK_CIRCLE, 0, 1.2);
    return n;
}

static int text_chars(const char *s)
{
    int n = 0;
    for (; s && *s; s++) n += ((unsigned char)*s & 0xC0) != 0x80;   /* UTF-8: count characters */
    return n;
}

/* Width of a legend (normalized page) for entries e[n]. */
static double legend_width(const page *pg, const legend_entry *e, int n)
{
    int chars = 0;
    for (int i = 0; i < n; i++) {
        int c = text_chars(e[i].text);
        chars = c > chars ? c : chars;
    }
    if (chars > LEGEND_CHARS) chars = LEGEND_CHARS;
    return n ? 0.055 + chars * pg->cw * LEGEND_SCALE : 0;
}

/* Entries from the top-left corner (x, y) of the area, one per row, down (or, across, side by
 * side); rows beyond the bottom limit are left out. */
/* Byte offset after the first `chars` characters of UTF-8 text s. */
static size_t char_offset(const char *s, int chars)
{
    size_t k = 0;
    for (int c = 0; s[k] && c <= chars; k++) c += ((unsigned char)s[k] & 0xC0) != 0x80;
    return s[k] || chars < text_chars(s) ? k - 1 : k;
}

/* The text of an entry in at most two lines of LEGEND_CHARS: broken at the last space that
 * fits, the rest cut with "...". */
static int legend_lines(const char *text, char lines[2][4 * LEGEND_CHARS + 8])
{
    snprintf(lines[0], sizeof lines[0], "%s", text);
    lines[1][0] = '\0';
    if (text_chars(text) <= LEGEND_CHARS) return 1;
    size_t k = char_offset(text, LEGEND_CHARS), brk = k;
    while (brk > k / 3 && !(text[brk] == ' ' && (text[brk - 1] == ':' || text[brk - 1] == ','))) brk--;
    if (brk <= k / 3)   /* no clause to break after: the last space */
        for (brk = k; brk > 0 && text[brk] != ' ';) brk--;
    if (brk == 0) brk = k;
    snprintf(lines[0], sizeof lines[0], "%.*s", (int)brk, text);
    const char *rest = text + brk + (text[brk] == ' ');
    if (text_chars(rest) > LEGEND_CHARS) snprintf(lines[1], sizeof lines[1], "%.*s...", (int)char_offset(rest, LEGEND_CHARS - 3), rest);
    else snprintf(lines[1], sizeof lines[1], "%s", rest);
    return 2;
}

/* Entries from the top-left corner (x, y) of the area, one per row, down (or, across, side by
 * side); rows beyond the bottom limit are left out. */
static void draw_legend(const page *pg, const legend_entry *e, int n, double x, double y, double ylimit, int across)
{
    double row = 1.9 * pg->ch * LEGEND_SCALE, sample = 0.035;
    frame f;
    set_frame(&f, pg, 0, 1, 0, 1, 0, 1, 0, 1);   /* world = normalized page */
    pl.plschr(0, LEGEND_SCALE);
    double yc = y + 0.5 * row;
    for (int i = 0; i < n; i++) {
        char lines[2][4 * LEGEND_CHARS + 8];
        int nl = across ? 1 : legend_lines(e[i].text, lines);
        if (across) snprintf(lines[0], sizeof lines[0], "%s", e[i].text);
        yc = across ? y - 0.5 * row : yc - row;
        if (!across && yc - (nl - 1) * 0.8 * row < ylimit) break;
        PLFLT lx[2] = { x, x + sample }, ly[2] = { yc, yc };
        set_color(e[i].color);
        switch (e[i].kind) {
        case ENTRY_LINE:
            line_style(e[i].style, e[i].width);
            pl.plline(2, lx, ly);
            reset_style();
            break;
        case ENTRY_MARK:
            pl.plwidth(e[i].width > 0 ? e[i].width : 1.0);
            marker(&f, x + sample / 2, yc, e[i].mark, e[i].filled, MARK_R);
            reset_style();
            break;
        case ENTRY_BOX: {
            PLFLT bx[4] = { x, x + sample, x + sample, x }, by[4] = { yc - 0.3 * row, yc - 0.3 * row, yc + 0.3 * row, yc + 0.3 * row };
            pl.plfill(4, bx, by);
            break;
        }
        }
        set_color(FG);
        for (int l = 0; l < nl; l++) ptex(x + sample + 0.008, yc - l * 0.8 * row, 1, 0, 0, lines[l]);   /* plptex centres text on y */
        if (!across) yc -= (nl - 1) * 0.8 * row;
        if (across) x += sample + 0.03 + text_chars(lines[0]) * pg->cw * LEGEND_SCALE;
    }
    pl.plschr(0, 1);
}

/* ---------------------------------------------------------------- panels */

static void series_range(const plot_panel *p, int axis, int all, double *lo, double *hi)
{
    int logv = axis ? p->logy : p->logx;
    for (int s = 0; s < p->nseries; s++) {
        if (axis && p->series[s].clamp && !all) continue;
        for (int i = 0; i < p->series[s].n; i++) {
            double v = axis ? p->series[s].y[i] : p->series[s].x[i];
            if (!isfinite(v) || (logv && v <= 0)) continue;
            v = logv ? log10(v) : v;
            *lo = fmin(*lo, v);
            *hi = fmax(*hi, v);
        }
    }
}

static void data_range(const plot_panel *p, int axis, double *lo, double *hi)
{
    int logv = axis ? p->logy : p->logx;
    double given0 = axis ? p->ymin : p->xmin, given1 = axis ? p->ymax : p->xmax;
    if (given0 < given1 && (!logv || given0 > 0)) {
        *lo = logv ? log10(given0) : given0;
        *hi = logv ? log10(given1) : given1;
        return;
    }
    *lo = INFINITY;
    *hi = -INFINITY;
    series_range(p, axis, 0, lo, hi);
    if (!isfinite(*lo)) series_range(p, axis, 1, lo, hi);   /* every series clamps: they all count */
    if (!axis) {   /* marked abscissae and bands are part of what the panel shows */
        for (int v = 0; v < p->nvlines; v++) {
            double x = p->vlines[v].x;
            if (isfinite(x) && (!logv || x > 0)) { *lo = fmin(*lo, logv ? log10(x) : x); *hi = fmax(*hi, logv ? log10(x) : x); }
        }
    }
    if (!isfinite(*lo)) { *lo = 0; *hi = 1; }
    if (*hi - *lo < 1e-12 * fmax(1, fabs(*hi))) { *lo -= 0.5; *hi += 0.5; }
    if (!logv) {   /* a little air around the data */
        double pad = 0.04 * (*hi - *lo);
        *lo -= pad;
        *hi += pad;
    }
    if (axis && p->nvlines) *hi += (logv ? 0.12 : 0.1) * (*hi - *lo);   /* room for the marks' labels at the top */
}

/* How the named ticks sit below the axis: each row side by side, or upright (perpendicular to
 * the axis) when its names would overlap; heights in character heights. */
enum { TICK_CHARS = 24 };
static const double TICK_SCALE[2] = { 0.75, 0.85 };   /* mode labels, group names */
typedef struct {
    int used[2], upright[2];
    double height[2];
} tick_layout;

static tick_layout ticks_layout(const plot_panel *p, const page *pg, double vw)
{
    tick_layout t = { { 0, 0 }, { 0, 0 }, { 0, 0 } };
    double x0, x1;
    data_range(p, 0, &x0, &x1);
    for (int row = 0; row < 2; row++) {
        int chars = 0;
        double last = NAN, gap = INFINITY;   /* the closest two names of the row, on the page */
        for (int k = 0; k < p->nticks; k++) {
            if (p->ticks[k].row != row) continue;
            double x = p->logx ? log10(p->ticks[k].x) : p->ticks[k].x;
            if (!isfinite(x) || x < x0 || x > x1) continue;
            int c = text_chars(p->ticks[k].text);
            chars = c > chars ? c : chars;
            if (isfinite(last)) gap = fmin(gap, fabs(x - last) / (x1 - x0) * vw);
            last = x;
            t.used[row] = 1;
        }
        if (chars > TICK_CHARS) chars = TICK_CHARS;
        t.upright[row] = (chars + 0.8) * pg->cw * TICK_SCALE[row] > gap;
        t.height[row] = t.upright[row] ? chars * TICK_SCALE[row] * pg->cw / pg->chx + 0.5 : 1.3 * TICK_SCALE[row];
    }
    return t;
}

/* Room below the axis for its numbers or named ticks and the label, in character heights. */
static double below_axis(const plot_panel *p, const page *pg, double vw)
{
    if (!p->nticks) return 3.9;
    tick_layout t = ticks_layout(p, pg, vw);
    return 0.6 + t.height[0] * t.used[0] + 0.4 + t.height[1] * t.used[1] + 2.2;
}

static void draw_ticks(const plot_panel *p, const frame *f, const page *pg)
{
    tick_layout t = ticks_layout(p, pg, f->vx1 - f->vx0);
    double disp[2] = { 0.6, 0.6 + t.height[0] * t.used[0] + 0.4 };   /* where each row starts, from the axis */
    for (int k = 0; k < p->nticks; k++) {
        double x = p->logx ? log10(p->ticks[k].x) : p->ticks[k].x;
        if (!isfinite(x) || x < f->x0 || x > f->x1) continue;
        int row = p->ticks[k].row ? 1 : 0;
        double pos = range_pos(x, f->x0, f->x1);
        char cut[4 * TICK_CHARS + 8];
        snprintf(cut, sizeof cut, "%.*s", (int)char_offset(p->ticks[k].text ? p->ticks[k].text : "", TICK_CHARS),
                 p->ticks[k].text ? p->ticks[k].text : "");
        pl.plschr(0, TICK_SCALE[row]);
        /* upright: the name hangs down from the row's top; side by side: its middle line there */
        if (t.upright[row]) mtex("bv", disp[row] / TICK_SCALE[row], pos, 1.0, cut);
        else mtex("b", (disp[row] + 0.8 * TICK_SCALE[row]) / TICK_SCALE[row], pos, 0.5, cut);
        if (row == 0) {   /* a tick mark up from the axis */
            PLFLT tx[2] = { x, x }, ty[2] = { f->y0, f->y0 + 0.015 * (f->y1 - f->y0) };
            pl.plline(2, tx, ty);
        }
    }
    pl.plschr(0, 1);
}

/* A panel's title, from the left end of its frame across the page (over the legend's column
 * too), smaller when it would not fit. */
static void draw_title(const page *pg, double vx0, const char *text, double scale)
{
    double room = 0.99 - vx0, need = text_chars(text) * pg->cw * scale;
    double k = need > room ? scale * fmax(room / need, 0.6) : scale;
    pl.plschr(0, k);
    mtex("t", 1.3 / k, 0, 0, text);
    pl.plschr(0, 1);
}

static void draw_series(const plot_panel *p, const plot_series *se, const frame *f)
{
    int col = SERIES0 + se->color % PLOT_NCOLORS;
    PLFLT *x = malloc((size_t)(se->n > 0 ? se->n : 1) * sizeof *x), *y = malloc((size_t)(se->n > 0 ? se->n : 1) * sizeof *y);
    if (!x || !y) { free(x); free(y); return; }
    set_color(col);
    double r = se->thin ? THIN_R : MARK_R;
    if (se->style == PLOT_POINTS) {
        pl.plwidth(se->width > 0 ? se->width : 1.0);
        int k = thin_stride(se, f->vx1 - f->vx0), seen = 0;
        for (int i = 0; i < se->n; i++) {
            if (k > 1 && isfinite(se->x[i]) && isfinite(se->y[i]) && seen++ % k) continue;
            if (!isfinite(se->x[i]) || !isfinite(se->y[i]) || (p->logx && se->x[i] <= 0) || (p->logy && se->y[i] <= 0))
                continue;
            double px = p->logx ? log10(se->x[i]) : se->x[i], py = p->logy ? log10(se->y[i]) : se->y[i];
            if (px < f->x0 || px > f->x1) continue;
            if (py > f->y1 || py < f->y0) {
                if (!se->clamp) continue;
                /* beyond the range: on its edge, pointing out */
                plot_mark out = se->clamp == 2 ? se->mark : py > f->y1 ? PLOT_MARK_TRIANGLE : PLOT_MARK_DOWN;
                marker(f, px, py > f->y1 ? f->y1 - 0.012 * (f->y1 - f->y0) : f->y0 + 0.012 * (f->y1 - f->y0), out,
                       se->filled, r);
                continue;
            }
            marker(f, px, py, se->mark, se->filled, r);
        }
        reset_style();
        free(x);
        free(y);
        return;
    }
    /* lines: runs of finite points (a gap where a value is missing) */
    line_style(se->style, se->width);
    int k = 0;
    for (int i = 0; i <= se->n; i++) {
        int ok = i < se->n && isfinite(se->x[i]) && isfinite(se->y[i]) && (!p->logx || se->x[i] > 0)
                 && (!p->logy || se->y[i] > 0);
        if (ok) {
            x[k] = p->logx ? log10(se->x[i]) : se->x[i];
            y[k] = p->logy ? log10(se->y[i]) : se->y[i];
            if (se->clamp) y[k] = fmin(fmax(y[k], f->y0), f->y1);
            k++;
        }
        if ((!ok || i == se->n) && k > 0) {
            pl.plline(k, x, y);
            k = 0;
        }
    }
    reset_style();
    free(x);
    free(y);
}

static void draw_panel(const plot_panel *p, const page *pg, double vx0, double vx1, double vy0, double vy1)
{
    double x0, x1, y0, y1;
    data_range(p, 0, &x0, &x1);
    data_range(p, 1, &y0, &y1);
    frame f;
    set_frame(&f, pg, vx0, vx1, vy0, vy1, x0, x1, y0, y1);
    for (int b = 0; b < p->nbands; b++) {   /* under everything */
        double a = p->bands[b].x0, c = p->bands[b].x1;
        if (p->logx) { a = a > 0 ? log10(a) : x0; c = c > 0 ? log10(c) : x0; }
        a = fmax(a, x0);
        c = fmin(c, x1);
        if (!(c > a)) continue;
        PLFLT bx[4] = { a, c, c, a }, by[4] = { y0, y0, y1, y1 };
        set_color(BAND0 + p->bands[b].color % PLOT_NBANDS);
        pl.plfill(4, bx, by);
    }
    set_color(GRID);
    pl.plbox(p->nticks ? "" : p->logx ? "gl" : "g", 0, 0, p->logy ? "gl" : "g", 0, 0);
    set_color(FG);
    pl.plbox(p->nticks ? "bc" : p->logx ? "bcnstl" : "bcnst", 0, 0, p->logy ? "bcnstvl" : "bcnstv", 0, 0);
    for (int v = 0; v < p->nvlines; v++) {
        const plot_vline *vl = &p->vlines[v];
        double x = p->logx ? (vl->x > 0 ? log10(vl->x) : NAN) : vl->x;
        if (!(x >= x0 && x <= x1)) continue;
        PLFLT lx[2] = { x, x }, ly[2] = { y0, y1 };
        set_color(SERIES0 + vl->color % PLOT_NCOLORS);
        line_style(vl->style, 1.2);
        pl.plline(2, lx, ly);
        reset_style();
        pl.plschr(0, 0.7);
        /* upright, ending just below the top; the text stands left of the line */
        ptex(x - 0.004 * (x1 - x0), y1 - 0.02 * (y1 - y0), 0, 1, 1.0, vl->label);
        pl.plschr(0, 1);
    }
    for (int s = 0; s < p->nseries; s++) draw_series(p, &p->series[s], &f);
    pl.plschr(0, 0.75);
    for (int t = 0; t < p->ntexts; t++) {
        const plot_text *tx = &p->texts[t];
        double x = p->logx ? log10(tx->x) : tx->x, y = p->logy ? log10(tx->y) : tx->y;
        if (!isfinite(x) || !isfinite(y)) continue;
        set_color(SERIES0 + tx->color % PLOT_NCOLORS);
        ptex(x, y, 1, 0, 0, tx->text);
    }
    pl.plschr(0, 1);
    set_color(FG);
    if (p->nticks) draw_ticks(p, &f, pg);
    draw_title(pg, vx0, p->title, 1);
    mtex("b", below_axis(p, pg, vx1 - vx0) - 1.1, 0.5, 0.5, p->xlabel);
    /* the y label along the frame's height, smaller when it is longer */
    double need = text_chars(p->ylabel) * pg->cw * pg->w / pg->h, k = need > vy1 - vy0 ? fmax((vy1 - vy0) / need, 0.6) : 1;
    pl.plschr(0, k);
    mtex("l", 4.6 / k, 0.5, 0.5, p->ylabel);
    pl.plschr(0, 1);
}

static void default_size(plot_dest *d, int w, int h)
{
    if (d->width <= 0) d->width = w;
    if (d->height <= 0) d->height = h;
}

int plot_figure(plot_dest *dest, int npanels, const plot_panel *panels, char *err, size_t errlen)
{
    char tmp[4096];
    if (npanels < 1) { snprintf(err, errlen, "%s: nothing to plot", dest->out ? cli_out_name(dest->out) : "picture"); return -1; }
    default_size(dest, 1000, npanels == 1 ? 600 : 150 + 300 * npanels);
    legend_entry *e = malloc(LEGEND_MAX * sizeof *e);
    if (!e) { snprintf(err, errlen, "out of memory"); return -1; }
    page pg;
    if (begin(dest, dest->width, dest->height, tmp, sizeof tmp, &pg, err, errlen)) { free(e); return -1; }
    /* one legend column for every panel, so that the panels line up */
    double lw = 0;
    double left = 0.095;
    for (int i = 0; i < npanels; i++) lw = fmax(lw, legend_width(&pg, e, panel_legend(&panels[i], 0.6, e)));
    double right = lw > 0 ? 1 - fmin(lw, 0.36) - 0.03 : 0.965, vw = right - left;
    /* heights: each panel's title above it, its axis labels below, the rest shared */
    double room = 1 - 0.02, need = 0;
    for (int i = 0; i < npanels; i++) need += (2.6 + below_axis(&panels[i], &pg, vw) + 0.4) * pg.ch;
    double top = 1 - 0.01;
    if (dest->title) {   /* the figure's own title, left-aligned like the panels' */
        need += 2.2 * pg.ch;
        top -= 2.2 * pg.ch;
        set_frame(&(frame){ 0 }, &pg, left, right, top - 0.01, top, 0, 1, 0, 1);
        set_color(FG);
        draw_title(&pg, left, dest->title, 1.1);
    }
    double h = (room - need) / npanels;
    for (int i = 0; i < npanels; i++) {
        const plot_panel *p = &panels[i];
        top -= 2.6 * pg.ch;
        draw_panel(p, &pg, left, right, top - h, top);
        int ne = panel_legend(p, vw, e);
        if (ne) draw_legend(&pg, e, ne, right + 0.02, top, top - h - 2 * pg.ch, 0);
        top -= h + (below_axis(p, &pg, vw) + 0.4) * pg.ch;
    }
    free(e);
    return finish(dest, tmp, err, errlen);
}

int plot_panels(const cli_out *out, int npanels, const plot_panel *panels, char *err, size_t errlen)
{
    plot_dest d = { .out = out };
    return plot_figure(&d, npanels, panels, err, errlen);
}

/* ---------------------------------------------------------------- maps */

int plot_map_figure(plot_dest *dest, const plot_map_spec *m, char *err, size_t errlen)
{
    enum { NLEVELS = 21 };
    char tmp[4096];
    int nx = m->nx, ny = m->ny;
    double zmin = INFINITY, zmax = -INFINITY;
    for (int i = 0; i < nx * ny; i++)
        if (isfinite(m->z[i])) { zmin = fmin(zmin, m->z[i]); zmax = fmax(zmax, m->z[i]); }
    const char *what = dest->out ? cli_out_name(dest->out) : "picture";
    /* an axis without extent would be PLplot's warning on stderr, not a picture */
    if (nx < 2 || ny < 2 || !isfinite(zmin) || !(m->x[0] != m->x[nx - 1]) || !(m->y[0] != m->y[ny - 1])) {
        snprintf(err, errlen, "%s: nothing to map", what);
        return -1;
    }
    if (zmax - zmin < 1e-12 * fmax(1, fabs(zmax))) { zmin -= 0.5; zmax += 0.5; }
    /* the grid as PLplot takes it: a row pointer per x */
    PLFLT *cells = malloc((size_t)nx * (size_t)ny * sizeof *cells), **grid = malloc((size_t)nx * sizeof *grid);
    legend_entry *e = malloc(LEGEND_MAX * sizeof *e);
    if (!cells || !grid || !e) { free(cells); free(grid); free(e); snprintf(err, errlen, "out of memory"); return -1; }
    for (int i = 0; i < nx; i++) grid[i] = cells + (size_t)ny * (size_t)i;
    for (int i = 0; i < nx; i++)
        for (int j = 0; j < ny; j++) grid[i][j] = isfinite(m->z[i + nx * j]) ? m->z[i + nx * j] : zmin - 1;
    int ne = 0;
    for (int s = 0; s < m->nmarks; s++)
        ne = add_entry(e, ne, ENTRY_MARK, m->marks[s].label, NULL, SERIES0 + m->marks[s].color % PLOT_NCOLORS, PLOT_POINTS,
                       m->marks[s].mark, m->marks[s].filled, m->marks[s].width);
    default_size(dest, 1000, 750);
    page pg;
    if (begin(dest, dest->width, dest->height, tmp, sizeof tmp, &pg, err, errlen)) { free(cells); free(grid); free(e); return -1; }
    PLFLT levels[NLEVELS];
    for (int k = 0; k < NLEVELS; k++) levels[k] = zmin + (zmax - zmin) * k / (NLEVELS - 1);
    double bottom = 0.12 + (ne ? 2.6 * pg.ch * LEGEND_SCALE : 0), topv = 1 - 3.2 * pg.ch;
    frame f;
    set_frame(&f, &pg, 0.1, 0.8, bottom, topv, m->x[0], m->x[nx - 1], m->y[0], m->y[ny - 1]);
    {   /* a perceptually even ramp (viridis-like): dark blue to yellow */
        PLFLT pos[5] = { 0, 0.25, 0.5, 0.75, 1 }, r[5] = { 0.27, 0.23, 0.13, 0.37, 0.99 };
        PLFLT g[5] = { 0.00, 0.32, 0.57, 0.79, 0.91 }, b[5] = { 0.33, 0.55, 0.55, 0.38, 0.14 };
        pl.plscmap1l(1, 5, pos, r, g, b, NULL);
    }
    pl.plshades((const PLFLT *const *)grid, nx, ny, NULL, m->x[0], m->x[nx - 1], m->y[0], m->y[ny - 1], levels, NLEVELS,
                1, 0, 0, pl.plfill, 1, NULL, NULL);
    set_color(FG);
    pl.plbox("bcnst", 0, 0, "bcnstv", 0, 0);
    /* marked points: white under-stroke first, so they stand out on dark and light cells */
    for (int s = 0; s < m->nmarks; s++) {
        const plot_series *se = &m->marks[s];
        for (int pass = 0; pass < 2; pass++) {
            set_color(pass ? SERIES0 + se->color % PLOT_NCOLORS : 0);
            pl.plwidth(pass ? 1.6 : 4.0);
            for (int i = 0; i < se->n; i++)
                if (isfinite(se->x[i]) && isfinite(se->y[i])) marker(&f, se->x[i], se->y[i], se->mark, se->filled && pass, 0.008);
        }
        reset_style();
    }
    pl.plschr(0, 0.8);
    for (int t = 0; t < m->ntexts; t++) {   /* on a white label, readable on any colour of the map */
        const plot_text *tx = &m->texts[t];
        if (!isfinite(tx->x) || !isfinite(tx->y)) continue;
        double wx = (f.x1 - f.x0) / (f.vx1 - f.vx0), wy = (f.y1 - f.y0) / (f.vy1 - f.vy0);
        double bw = (text_chars(tx->text) * 0.8 * pg.cw + 0.008) * wx, bh = 0.8 * pg.ch * wy;
        PLFLT bx[4] = { tx->x - 0.003 * wx, tx->x + bw, tx->x + bw, tx->x - 0.003 * wx };
        PLFLT by[4] = { tx->y - 0.65 * bh, tx->y - 0.65 * bh, tx->y + 0.65 * bh, tx->y + 0.65 * bh };
        set_color(0);
        pl.plfill(4, bx, by);
        set_color(FG);
        ptex(tx->x + 0.002 * wx, tx->y, 1, 0, 0, tx->text);
    }
    pl.plschr(0, 1);
    set_color(FG);
    draw_title(&pg, 0.1, m->title, 1);
    mtex("b", 3.2, 0.5, 0.5, m->xlabel);
    mtex("l", 4.6, 0.5, 0.5, m->ylabel);
    /* colour bar */
    PLFLT cw, ch;
    char zl[512];
    PLINT n_values[1] = { NLEVELS }, label_opts[1] = { PA_COLORBAR_LABEL_RIGHT };
    const char *labels[1] = { literal(m->zlabel, zl, sizeof zl) }, *axis_opts[1] = { "bcvtm" };
    PLFLT ticks[1] = { 0 };
    PLINT sub_ticks[1] = { 0 };
    PLFLT *values[1] = { levels };
    pl.plcolorbar(&cw, &ch, PA_COLORBAR_SHADE | PA_COLORBAR_SHADE_LABEL, PA_POSITION_RIGHT, 0.03, 0, 0.04, 0.78, 0, 1, 1,
                  0, 0, 0, 0, 1, label_opts, labels, 1, axis_opts, ticks, sub_ticks, n_values, (const PLFLT *const *)values);
    if (ne) draw_legend(&pg, e, ne, 0.1, 0.06 + 1.9 * pg.ch * LEGEND_SCALE, 0, 1);
    free(cells);
    free(grid);
    free(e);
    return finish(dest, tmp, err, errlen);
}

int plot_map(const cli_out *out, const char *title, const char *xlabel, const char *ylabel,
             const char *zlabel, int nx, int ny, const double *x, const double *y, const double *z,
             char *err, size_t errlen)
{
    plot_dest d = { .out = out };
    plot_map_spec m = { .title = title, .xlabel = xlabel, .ylabel = ylabel, .zlabel = zlabel, .nx = nx, .ny = ny, .x = x,
                        .y = y, .z = z };
    return plot_map_figure(&d, &m, err, errlen);
}

/* ---------------------------------------------------------------- matrices */

int plot_matrix(plot_dest *dest, const char *title, int n, const char *const *names, const double *value,
                double lo, double hi, const char *fmt, char *err, size_t errlen)
{
    char tmp[4096];
    if (n < 1 || !(lo < hi)) { snprintf(err, errlen, "%s: nothing to draw", dest->out ? cli_out_name(dest->out) : "picture"); return -1; }
    default_size(dest, 640, 580);
    page pg;
    if (begin(dest, dest->width, dest->height, tmp, sizeof tmp, &pg, err, errlen)) return -1;
    /* a square of cells: as wide as it is high on the page */
    double vh = 0.78, vw = vh * dest->height / dest->width, vx0 = 0.16;
    frame f;
    set_frame(&f, &pg, vx0, vx0 + vw, 0.04, 0.04 + vh, 0, n, 0, n);
    {   /* diverging: blue for lo, white at the middle, red for hi */
        PLFLT pos[3] = { 0, 0.5, 1 }, r[3] = { 0.23, 1, 0.84 }, g[3] = { 0.42, 1, 0.15 }, b[3] = { 0.76, 1, 0.16 };
        pl.plscmap1l(1, 3, pos, r, g, b, NULL);
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double v = value[i + n * j], y1 = n - i, y0 = y1 - 1;
            PLFLT cx[4] = { j, j + 1, j + 1, j }, cy[4] = { y0, y0, y1, y1 };
            if (isfinite(v)) {
                double t = fmin(fmax((v - lo) / (hi - lo), 0), 1);
                pl.plcol1(t);
                pl.plfill(4, cx, cy);
                char num[32];
                snprintf(num, sizeof num, fmt, v);
                set_color(fabs(t - 0.5) > 0.35 ? 0 : FG);   /* white on the dark ends */
                pl.plschr(0, n > 8 ? 0.8 : 1.0);
                ptex(j + 0.5, y0 + 0.5, 1, 0, 0.5, num);
                pl.plschr(0, 1);
            }
        }
    set_color(FG);
    for (int k = 0; k <= n; k++) {   /* cell borders */
        PLFLT hx[2] = { 0, n }, hy[2] = { k, k }, vx[2] = { k, k }, vy[2] = { 0, n };
        pl.plline(2, hx, hy);
        pl.plline(2, vx, vy);
    }
    for (int k = 0; k < n; k++) {
        mtex("lv", 0.8, (n - k - 0.5) / n, 1.0, names[k]);
        mtex("t", 0.8, (k + 0.5) / n, 0.5, names[k]);
    }
    pl.plvpor(vx0, 0.99, 0.04, 0.04 + vh + 1.6 * pg.ch);   /* the title over the column names */
    draw_title(&pg, vx0, title, 1);
    return finish(dest, tmp, err, errlen);
}
