/* plot.h: the pictures (PLplot, rendered headless to SVG or PNG by the file's extension):
 * panels of line or point series with titles, axis labels and legends, and filled maps.
 * Each picture is an output of the command's output set (output.h, CLI_OUT_NAMED): drawn into
 * its temporary, put in place with the other outputs. */
#ifndef IDENT_PLOT_H
#define IDENT_PLOT_H

#include "output.h"

#include <stddef.h>

typedef enum { PLOT_LINE, PLOT_POINTS, PLOT_DASHED } plot_style;

typedef struct {
    const char *label;       /* legend text; NULL: no legend entry */
    int n;
    const double *x, *y;
    int color;               /* palette index 0.. (see plot.c) */
    plot_style style;
} plot_series;

typedef struct {
    const char *title, *xlabel, *ylabel;
    int logx, logy;          /* logarithmic axes (data must be > 0) */
    int nseries;
    const plot_series *series;
    int legend_bottom;       /* legend in the lower right corner instead of the upper right */
} plot_panel;

/* Palette: distinct colours for series; PLOT_T and PLOT_R are the families' colours, PLOT_GREY
 * is for measurements. */
enum { PLOT_T = 0, PLOT_R = 1, PLOT_GREY = 7, PLOT_NCOLORS = 8 };

/* 0 if PATH ends in .svg or .png; -1 with a message otherwise. */
int plot_check_path(const char *path, char *err, size_t errlen);

/* Stacked panels on one page, into out; 0 ok, -1 with "PATH: why" in err. */
int plot_panels(const cli_out *out, int npanels, const plot_panel *panels, char *err, size_t errlen);

/* A filled contour map z(x_i, y_j), z[i + nx*j], with a colour bar; NAN cells are left blank. */
int plot_map(const cli_out *out, const char *title, const char *xlabel, const char *ylabel,
             const char *zlabel, int nx, int ny, const double *x, const double *y, const double *z,
             char *err, size_t errlen);

#endif
