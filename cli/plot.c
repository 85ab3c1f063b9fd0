/* plot.c: pictures with PLplot (its svg and pngcairo devices render without a display),
 * loaded on the first picture (plplot_api.h). White page, a fixed palette so the families keep
 * their colours in every picture, titles, axis labels and legends on every panel. Each
 * picture is an output of the command's output set (output.h), drawn into its temporary. */
#include "plot.h"
#include "plplot_api.h"

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* palette entries 2.. (0 is the background, 1 the axes and text, GRID the grid lines) */
enum { GRID = 2 + PLOT_NCOLORS };
static const int palette[PLOT_NCOLORS][3] = {
    { 31, 119, 180 },   /* PLOT_T: blue */
    { 214, 39, 40 },    /* PLOT_R: red */
    { 44, 160, 44 }, { 255, 127, 14 }, { 148, 103, 189 }, { 140, 86, 75 }, { 23, 190, 207 }, { 127, 127, 127 },
};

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

/* Start PLplot on the output's file (a temporary of the output set: output.h). */
static int begin(const cli_out *out, char *err, size_t errlen)
{
    const char *path = cli_out_name(out);
    if (plot_check_path(path, err, errlen) || !plplot_load(err, errlen)) return -1;
    pl.plsdev(device_of(path));
    pl.plsfnam(cli_out_path(out));
    pl.plspage(0, 0, 1000, 750, 0, 0);
    pl.plscolbg(255, 255, 255);
    pl.plinit();
    pl.plscol0(1, 0, 0, 0);
    for (int i = 0; i < PLOT_NCOLORS; i++) pl.plscol0(2 + i, palette[i][0], palette[i][1], palette[i][2]);
    pl.plscol0(GRID, 215, 215, 215);
    pl.plfontld(1);
    return 0;
}

/* PLplot reports no write error: an empty file is the sign of one. */
static int finish(const cli_out *out, char *err, size_t errlen)
{
    pl.plend();
    struct stat st;
    if (stat(cli_out_path(out), &st) != 0 || st.st_size <= 0) {
        snprintf(err, errlen, "%s: the picture could not be written", cli_out_name(out));
        return -1;
    }
    return 0;
}

static void data_range(const plot_panel *p, int axis, double *lo, double *hi)
{
    *lo = INFINITY;
    *hi = -INFINITY;
    int logv = axis ? p->logy : p->logx;
    for (int s = 0; s < p->nseries; s++)
        for (int i = 0; i < p->series[s].n; i++) {
            double v = axis ? p->series[s].y[i] : p->series[s].x[i];
            if (!isfinite(v) || (logv && v <= 0)) continue;
            v = logv ? log10(v) : v;
            *lo = fmin(*lo, v);
            *hi = fmax(*hi, v);
        }
    if (!isfinite(*lo)) { *lo = 0; *hi = 1; }
    if (*hi - *lo < 1e-12 * fmax(1, fabs(*hi))) { *lo -= 0.5; *hi += 0.5; }
    if (!logv) {   /* a little air around the data */
        double pad = 0.04 * (*hi - *lo);
        *lo -= pad;
        *hi += pad;
    }
}

static void draw_panel(const plot_panel *p)
{
    double x0, x1, y0, y1;
    data_range(p, 0, &x0, &x1);
    data_range(p, 1, &y0, &y1);
    pl.plcol0(1);
    pl.plschr(0, 0.9);
    pl.plwind(x0, x1, y0, y1);
    pl.plcol0(GRID);
    pl.plbox(p->logx ? "gl" : "g", 0, 0, p->logy ? "gl" : "g", 0, 0);
    pl.plcol0(1);
    pl.plbox(p->logx ? "bcnstl" : "bcnst", 0, 0, p->logy ? "bcnstvl" : "bcnstv", 0, 0);
    pl.pllab(p->xlabel, p->ylabel, p->title);
    PLINT opt[PLOT_NCOLORS * 4], tcol[PLOT_NCOLORS * 4], lcol[PLOT_NCOLORS * 4], lsty[PLOT_NCOLORS * 4];
    PLINT scol[PLOT_NCOLORS * 4], snum[PLOT_NCOLORS * 4];
    PLFLT lwid[PLOT_NCOLORS * 4], sscale[PLOT_NCOLORS * 4];
    const char *text[PLOT_NCOLORS * 4], *sym[PLOT_NCOLORS * 4];
    int nleg = 0;
    for (int s = 0; s < p->nseries; s++) {
        const plot_series *se = &p->series[s];
        int col = 2 + se->color % PLOT_NCOLORS;
        PLFLT *x = malloc((size_t)(se->n > 0 ? se->n : 1) * sizeof *x), *y = malloc((size_t)(se->n > 0 ? se->n : 1) * sizeof *y);
        if (!x || !y) { free(x); free(y); continue; }
        /* draw runs of finite points (a gap where a value is missing) */
        int k = 0;
        for (int i = 0; i <= se->n; i++) {
            int ok = i < se->n && isfinite(se->x[i]) && isfinite(se->y[i]) && (!p->logx || se->x[i] > 0)
                     && (!p->logy || se->y[i] > 0);
            if (ok) {
                x[k] = p->logx ? log10(se->x[i]) : se->x[i];
                y[k] = p->logy ? log10(se->y[i]) : se->y[i];
                k++;
            }
            if ((!ok || i == se->n) && k > 0) {
                pl.plcol0(col);
                if (se->style == PLOT_POINTS && se->n > 200) pl.plpoin(k, x, y, 1);   /* dense: dots */
                else if (se->style == PLOT_POINTS) pl.plstring(k, x, y, "#(727)");
                else {
                    pl.pllsty(se->style == PLOT_DASHED ? 2 : 1);
                    pl.plwidth(1.6);
                    pl.plline(k, x, y);
                    pl.pllsty(1);
                    pl.plwidth(1);
                }
                k = 0;
            }
        }
        free(x);
        free(y);
        if (se->label && nleg < PLOT_NCOLORS * 4) {
            opt[nleg] = se->style == PLOT_POINTS ? PA_LEGEND_SYMBOL : PA_LEGEND_LINE;
            sscale[nleg] = se->style == PLOT_POINTS && se->n > 200 ? 1.5 : 1;
            tcol[nleg] = 1;
            lcol[nleg] = scol[nleg] = col;
            lsty[nleg] = se->style == PLOT_DASHED ? 2 : 1;
            lwid[nleg] = 1.6;
            snum[nleg] = 1;
            sym[nleg] = se->style == PLOT_POINTS && se->n > 200 ? "#(229)" : "#(727)";
            text[nleg++] = se->label;
        }
    }
    if (nleg) {
        PLFLT w, h;
        pl.plcol0(1);
        pl.pllegend(&w, &h, PA_LEGEND_BACKGROUND | PA_LEGEND_BOUNDING_BOX,
                 PA_POSITION_RIGHT | (p->legend_bottom ? PA_POSITION_BOTTOM : PA_POSITION_TOP),
                 0.01, 0.01, 0.06, 0, 1, 1, 0, 0, nleg, opt, 0.8, 0.7, 1.6, 0, tcol, text, NULL, NULL, NULL,
                 NULL, lcol, lsty, lwid, scol, sscale, snum, sym);
    }
}

int plot_panels(const cli_out *out, int npanels, const plot_panel *panels, char *err, size_t errlen)
{
    if (npanels < 1) { snprintf(err, errlen, "%s: nothing to plot", cli_out_name(out)); return -1; }
    if (begin(out, err, errlen)) return -1;
    pl.pladv(0);
    double gap = 0.16, h = (0.84 - (npanels - 1) * gap) / npanels;   /* room for labels and titles */
    for (int i = 0; i < npanels; i++) {
        double top = 0.93 - i * (h + gap);
        pl.plvpor(0.1, 0.95, top - h, top);
        draw_panel(&panels[i]);
    }
    return finish(out, err, errlen);
}

int plot_map(const cli_out *out, const char *title, const char *xlabel, const char *ylabel,
             const char *zlabel, int nx, int ny, const double *x, const double *y, const double *z,
             char *err, size_t errlen)
{
    enum { NLEVELS = 21 };
    double zmin = INFINITY, zmax = -INFINITY;
    for (int i = 0; i < nx * ny; i++)
        if (isfinite(z[i])) { zmin = fmin(zmin, z[i]); zmax = fmax(zmax, z[i]); }
    /* an axis without extent would be PLplot's warning on stderr, not a picture */
    if (nx < 2 || ny < 2 || !isfinite(zmin) || !(x[0] != x[nx - 1]) || !(y[0] != y[ny - 1])) {
        snprintf(err, errlen, "%s: nothing to map", cli_out_name(out));
        return -1;
    }
    if (zmax - zmin < 1e-12 * fmax(1, fabs(zmax))) { zmin -= 0.5; zmax += 0.5; }
    /* the grid as PLplot takes it: a row pointer per x */
    PLFLT *cells = malloc((size_t)nx * (size_t)ny * sizeof *cells), **grid = malloc((size_t)nx * sizeof *grid);
    if (!cells || !grid) { free(cells); free(grid); snprintf(err, errlen, "out of memory"); return -1; }
    for (int i = 0; i < nx; i++) grid[i] = cells + (size_t)ny * (size_t)i;
    for (int i = 0; i < nx; i++)
        for (int j = 0; j < ny; j++) grid[i][j] = isfinite(z[i + nx * j]) ? z[i + nx * j] : zmin - 1;
    if (begin(out, err, errlen)) { free(cells); free(grid); return -1; }
    PLFLT levels[NLEVELS];
    for (int k = 0; k < NLEVELS; k++) levels[k] = zmin + (zmax - zmin) * k / (NLEVELS - 1);
    pl.pladv(0);
    pl.plvpor(0.1, 0.8, 0.12, 0.9);
    pl.plwind(x[0], x[nx - 1], y[0], y[ny - 1]);
    {   /* a perceptually even ramp (viridis-like): dark blue to yellow */
        PLFLT pos[5] = { 0, 0.25, 0.5, 0.75, 1 }, r[5] = { 0.27, 0.23, 0.13, 0.37, 0.99 };
        PLFLT g[5] = { 0.00, 0.32, 0.57, 0.79, 0.91 }, b[5] = { 0.33, 0.55, 0.55, 0.38, 0.14 };
        pl.plscmap1l(1, 5, pos, r, g, b, NULL);
    }
    pl.plshades((const PLFLT *const *)grid, nx, ny, NULL, x[0], x[nx - 1], y[0], y[ny - 1], levels, NLEVELS, 1, 0, 0,
             pl.plfill, 1, NULL, NULL);
    pl.plcol0(1);
    pl.plbox("bcnst", 0, 0, "bcnstv", 0, 0);
    pl.pllab(xlabel, ylabel, title);
    /* colour bar */
    PLFLT cw, ch;
    PLINT n_values[1] = { NLEVELS }, label_opts[1] = { PA_COLORBAR_LABEL_RIGHT };
    const char *labels[1] = { zlabel }, *axis_opts[1] = { "bcvtm" };
    PLFLT ticks[1] = { 0 };
    PLINT sub_ticks[1] = { 0 };
    PLFLT *values[1] = { levels };
    pl.plcolorbar(&cw, &ch, PA_COLORBAR_SHADE | PA_COLORBAR_SHADE_LABEL, PA_POSITION_RIGHT, 0.03, 0, 0.04, 0.78, 0, 1, 1,
               0, 0, 0, 0, 1, label_opts, labels, 1, axis_opts, ticks, sub_ticks, n_values, (const PLFLT *const *)values);
    free(cells);
    free(grid);
    return finish(out, err, errlen);
}
