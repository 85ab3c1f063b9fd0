/* plplot_api.h: the part of PLplot's C API (libplplot.so.17, PLplot 5.15, double precision)
 * that the pictures use, as a table of function pointers filled by dlopen on the first picture:
 * a run that draws nothing never loads PLplot and its dozen libraries, and building needs no
 * PLplot headers (make check-plplot compares these declarations with plplot.h where it is
 * installed). Each entry: return type, name (the library's symbol is c_NAME), arguments. */
#ifndef CLI_PLPLOT_API_H
#define CLI_PLPLOT_API_H

#include <stdint.h>

typedef double PLFLT;
typedef int32_t PLINT;
typedef PLINT PLBOOL;

/* PLplot's constants of the same release (PL_... in plplot.h). */
enum {
    PA_POSITION_LEFT = 0x1, PA_POSITION_RIGHT = 0x2, PA_POSITION_TOP = 0x4, PA_POSITION_BOTTOM = 0x8,
    PA_POSITION_INSIDE = 0x10, PA_POSITION_OUTSIDE = 0x20, PA_POSITION_VIEWPORT = 0x40, PA_POSITION_SUBPAGE = 0x80,
    PA_COLORBAR_LABEL_RIGHT = 0x2, PA_COLORBAR_SHADE = 0x20, PA_COLORBAR_SHADE_LABEL = 0x400
};

#define PLPLOT_FUNCTIONS(X)                                                                        \
    X(void, plsdev, (const char *devname))                                                         \
    X(void, plsfnam, (const char *fnam))                                                           \
    X(void, plspage, (PLFLT xp, PLFLT yp, PLINT xleng, PLINT yleng, PLINT xoff, PLINT yoff))       \
    X(void, plscolbg, (PLINT r, PLINT g, PLINT b))                                                 \
    X(void, plinit, (void))                                                                        \
    X(void, plscol0, (PLINT icol0, PLINT r, PLINT g, PLINT b))                                     \
    X(void, plfontld, (PLINT fnt))                                                                 \
    X(void, plend, (void))                                                                         \
    X(void, plschr, (PLFLT def, PLFLT scale))                                                      \
    X(void, plwind, (PLFLT xmin, PLFLT xmax, PLFLT ymin, PLFLT ymax))                              \
    X(void, plcol0, (PLINT icol0))                                                                 \
    X(void, plbox, (const char *xopt, PLFLT xtick, PLINT nxsub, const char *yopt, PLFLT ytick,     \
                    PLINT nysub))                                                                  \
    X(void, pllsty, (PLINT lin))                                                                   \
    X(void, plwidth, (PLFLT width))                                                                \
    X(void, plline, (PLINT n, const PLFLT *x, const PLFLT *y))                                     \
    X(void, plmtex, (const char *side, PLFLT disp, PLFLT pos, PLFLT just, const char *text))        \
    X(void, plptex, (PLFLT x, PLFLT y, PLFLT dx, PLFLT dy, PLFLT just, const char *text))         \
    X(void, plgchr, (PLFLT *p_def, PLFLT *p_ht))                                                   \
    X(void, plgspa, (PLFLT *xmin, PLFLT *xmax, PLFLT *ymin, PLFLT *ymax))                          \
    X(void, plscmap0n, (PLINT ncol0))                                                              \
    X(void, plcol1, (PLFLT col1))                                                                  \
    X(void, pladv, (PLINT page))                                                                   \
    X(void, plvpor, (PLFLT xmin, PLFLT xmax, PLFLT ymin, PLFLT ymax))                              \
    X(void, plscmap1l, (PLBOOL itype, PLINT npts, const PLFLT *intensity, const PLFLT *coord1,     \
                        const PLFLT *coord2, const PLFLT *coord3, const PLBOOL *alt_hue_path))     \
    X(void, plshades, (const PLFLT *const *a, PLINT nx, PLINT ny, PLINT (*defined)(PLFLT, PLFLT),  \
                       PLFLT xmin, PLFLT xmax, PLFLT ymin, PLFLT ymax, const PLFLT *clevel,        \
                       PLINT nlevel, PLFLT fill_width, PLINT cont_color, PLFLT cont_width,         \
                       void (*fill)(PLINT, const PLFLT *, const PLFLT *), PLBOOL rectangular,      \
                       void (*pltr)(PLFLT, PLFLT, PLFLT *, PLFLT *, void *), void *pltr_data))     \
    X(void, plfill, (PLINT n, const PLFLT *x, const PLFLT *y))                                     \
    X(void, plcolorbar, (PLFLT *p_colorbar_width, PLFLT *p_colorbar_height, PLINT opt,             \
                         PLINT position, PLFLT x, PLFLT y, PLFLT x_length, PLFLT y_length,         \
                         PLINT bg_color, PLINT bb_color, PLINT bb_style, PLFLT low_cap_color,      \
                         PLFLT high_cap_color, PLINT cont_color, PLFLT cont_width,                 \
                         PLINT n_labels, const PLINT *label_opts, const char *const *labels,       \
                         PLINT n_axes, const char *const *axis_opts, const PLFLT *ticks,           \
                         const PLINT *sub_ticks, const PLINT *n_values,                            \
                         const PLFLT *const *values))

typedef struct {
#define PLPLOT_MEMBER(ret, name, args) ret(*name) args;
    PLPLOT_FUNCTIONS(PLPLOT_MEMBER)
#undef PLPLOT_MEMBER
} plplot_api;

/* The table, loaded on the first call; NULL with a message (PLplot missing) otherwise. */
const plplot_api *plplot_load(char *err, size_t errlen);

#endif
