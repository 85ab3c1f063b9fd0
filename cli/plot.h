/* plot.h: the pictures (PLplot, rendered headless to SVG or PNG by the file's extension, or to
 * SVG text in memory for the HTML reports): panels of line and marker series with titles, axis
 * labels and a legend outside the data, shaded bands, marked abscissae, named ticks; filled maps
 * with marked points; a matrix of values. A picture file is an output of the command's output
 * set (output.h, CLI_OUT_NAMED): drawn into its temporary, put in place with the other outputs.
 * Text given here is drawn as it is (PLplot's escape character included). */
#ifndef IDENT_PLOT_H
#define IDENT_PLOT_H

#include "output.h"

#include <stddef.h>

typedef enum { PLOT_LINE, PLOT_POINTS, PLOT_DASHED, PLOT_DOTTED } plot_style;
/* Markers of PLOT_POINTS, drawn as outlines so that what lies below stays visible. */
typedef enum { PLOT_MARK_CIRCLE, PLOT_MARK_SQUARE, PLOT_MARK_TRIANGLE, PLOT_MARK_DOWN, PLOT_MARK_DIAMOND,
               PLOT_MARK_CROSS } plot_mark;

/* A series is in the legend when it has a label and a finite point to show; a series of no
 * points (n = 0) is a legend entry only (it explains a mark drawn by others). */
typedef struct {
    const char *label;       /* legend text; NULL: no legend entry */
    int n;
    const double *x, *y;     /* a non-finite value leaves a gap */
    int color;               /* palette index 0.. (below) */
    plot_style style;
    plot_mark mark;          /* PLOT_POINTS: the marker (default a circle) */
    int filled;              /* PLOT_POINTS: a filled marker, to single points out */
    double width;            /* line width (0: 1.0, thin; markers 1.0) */
    int thin;                /* PLOT_POINTS: markers of a dense series (a measured sweep) every
                                k-th point, so that they do not overlap; the legend says so */
    int clamp;               /* the series does not set the y range; points beyond it are drawn
                                on the range's edge: 1 as triangles pointing out, 2 with the
                                series' own marker (a series of values "off the scale") */
} plot_series;

/* A shaded range of x (excluded bands, groups), drawn under the data across the whole height. */
typedef struct {
    double x0, x1;
    int color;               /* a PLOT_BAND_ colour */
    const char *legend;      /* legend entry (entries with the same text are shown once) */
} plot_band;

/* A marked abscissa (a paired peak, a missed mode): a vertical line with a label at its top. */
typedef struct {
    double x;
    const char *label;       /* drawn at the top of the line, upright; NULL: none */
    int color;
    plot_style style;        /* PLOT_DASHED or PLOT_DOTTED (another dash pattern; PLOT_LINE: solid) */
    const char *legend;      /* legend entry (once per text) */
} plot_vline;

/* A named tick of the x axis: row 0 just below the axis, row 1 below row 0 (group names). */
typedef struct {
    double x;
    const char *text;
    int row;
} plot_tick;

/* Free text at data coordinates, left-aligned at (x, y) (track ids at the end of a line). */
typedef struct {
    double x, y;
    const char *text;
    int color;
} plot_text;

typedef struct {
    const char *title, *xlabel, *ylabel;
    int logx, logy;          /* logarithmic axes (data must be > 0) */
    int nseries;
    const plot_series *series;
    int legend_bottom;       /* kept for old callers: the legend is outside the data either way */
    double xmin, xmax;       /* the x range when xmin < xmax; otherwise from the data */
    double ymin, ymax;       /* the y range when ymin < ymax; otherwise from the data */
    int nbands;
    const plot_band *bands;
    int nvlines;
    const plot_vline *vlines;
    int nticks;              /* named ticks replace the numbers of the x axis */
    const plot_tick *ticks;
    int ntexts;
    const plot_text *texts;
} plot_panel;

/* Palette: distinct colours for series; PLOT_T and PLOT_R are the families' colours, PLOT_GREY
 * is for measurements. Band colours are light, for areas under the data. */
enum { PLOT_T = 0, PLOT_R = 1, PLOT_GREY = 7, PLOT_NCOLORS = 8 };
enum { PLOT_BAND_GREY = 0, PLOT_BAND_RED, PLOT_BAND_BLUE, PLOT_BAND_YELLOW, PLOT_NBANDS };

/* Where a picture goes: an output of the set (.svg or .png by the name's extension) or, with
 * out NULL, SVG text in memory (svg, len: malloc'd, the caller frees; written through a
 * temporary file, which the svg device needs). width, height: the page in pixels (0: chosen
 * from the content). */
typedef struct {
    const cli_out *out;
    char *svg;
    size_t len;
    int width, height;
    const char *title;       /* plot_figure: a title over all the panels (NULL: none) */
} plot_dest;

/* 0 if PATH ends in .svg or .png; -1 with a message otherwise. */
int plot_check_path(const char *path, char *err, size_t errlen);

/* Stacked panels on one page; 0 ok, -1 with "PATH: why" in err (nothing written). */
int plot_figure(plot_dest *dest, int npanels, const plot_panel *panels, char *err, size_t errlen);
/* The same into a file. */
int plot_panels(const cli_out *out, int npanels, const plot_panel *panels, char *err, size_t errlen);

/* A filled contour map z(x_i, y_j), z[i + nx*j], with a colour bar; NAN cells are left blank.
 * marks: series drawn on top (markers), with their legend below the map; texts: names. */
typedef struct {
    const char *title, *xlabel, *ylabel, *zlabel;
    int nx, ny;
    const double *x, *y, *z;
    int nmarks;
    const plot_series *marks;
    int ntexts;              /* names beside marked points */
    const plot_text *texts;
} plot_map_spec;

int plot_map_figure(plot_dest *dest, const plot_map_spec *map, char *err, size_t errlen);
int plot_map(const cli_out *out, const char *title, const char *xlabel, const char *ylabel,
             const char *zlabel, int nx, int ny, const double *x, const double *y, const double *z,
             char *err, size_t errlen);

/* A square matrix of values in [lo, hi] (value[i + n*j], row i, column j; NAN: blank), each
 * cell coloured on a diverging scale and labelled with its value (format fmt, e.g. "%.2f"),
 * rows and columns named. */
int plot_matrix(plot_dest *dest, const char *title, int n, const char *const *names, const double *value,
                double lo, double hi, const char *fmt, char *err, size_t errlen);

#endif
