/* figures.h: flexid's pictures built from results (plot.h draws them): the fit's predicted
 * against measured and its residuals by configuration and mode, the correlations and singular
 * values of a fit, the panel of one campaign test, and the words their titles share (locks,
 * angles, outputs). `flexid fit --plot` and the HTML reports draw the same figures. */
#ifndef CLI_FIGURES_H
#define CLI_FIGURES_H

#include "cli.h"
#include "plot.h"

/* ---------------------------------------------------------------- words */

/* "no joint locked", "joint 2 locked", "joints 2 and 3 locked", "joints 1, 2 and 3 locked". */
void fig_locks_words(unsigned locks, int njoints, char *buf, size_t len);
/* "(0, 60, 60) deg". */
void fig_angles_words(const double *deg, int njoints, char *buf, size_t len);
/* The last part of a path ("table3.csv" of "fits/../datasets/table3.csv"). */
const char *fig_basename(const char *path);

/* What an output of `bode` is, for axis labels and titles. */
typedef enum { FIG_JOINT_ANGLE, FIG_LINK_DEFLECTION, FIG_LINK_ROTATION, FIG_DISPLACEMENT, FIG_ACCELERATION } fig_kind;
/* The kind of output `name` of the arm (a name ident_output_row takes) and its words ("angle
 * of joint 1", "tangential acceleration of the elbow") into words. */
fig_kind fig_output_kind(const flex_arm *arm, const char *name, char *words, size_t len);
/* "joint angles", "link deflections"... and the dB reference of their magnitude in the model's
 * units ("dB re 1 rad per unit torque"). */
const char *fig_kind_words(fig_kind k);
const char *fig_kind_axis(fig_kind k);

/* ---------------------------------------------------------------- phase */

/* Unwrap phase[n] (degrees) along the frequency: no step beyond 180 degrees between
 * neighbours, then whole turns so that it starts in (-270, 90] (near +-180 it reads -180, a
 * lag). Every curve the same way. */
void fig_unwrap(int n, double *phase);
/* Whole turns added to a measured phase (unwrapped) so that it meets a reference curve
 * (fref ascending, pref unwrapped) where they first overlap. */
void fig_align_phase(int n, const double *f, double *phase, int nref, const double *fref, const double *pref);

/* ---------------------------------------------------------------- a fit */

/* Predicted against measured (unpaired peaks on the bottom edge), and the relative residuals
 * by configuration and mode label: before and after the fit, held-out predictions when
 * cross-validated, outliers filled, configurations that stand out shaded; the y range is the
 * fitted residuals' (points beyond it on its edge). */
int fig_fit(plot_dest *dest, const ident_fit *f, const ident_data *d, const cli_model_opts *m, char *err, size_t errlen);
/* The correlations of the fitted parameters as a coloured matrix. */
int fig_correlations(plot_dest *dest, const ident_fit *f, char *err, size_t errlen);
/* The singular values of the weighted sensitivity matrix on a log scale, with the 1e-6
 * threshold below which a direction counts as undetermined. */
int fig_singular_values(plot_dest *dest, const ident_fit *f, char *err, size_t errlen);

/* ---------------------------------------------------------------- one test of a campaign */

/* The panel of one swept-sine test: plain data, so that the campaign code (or anything else)
 * fills it without knowing the pictures. Frequencies of every member in one unit; magnitudes
 * linear (drawn in dB); phases in degrees or NULL. */
typedef struct {
    const char *title;                 /* words: the test, its input and output, where, locks */
    const char *unit_label;            /* frequency unit for the axis ("Hz") */
    const char *mag_axis;              /* magnitude axis with its dB reference; NULL: "|H| [dB re 1]" */
    int n;                             /* the measured sweep */
    const double *freq, *mag, *phase;
    int nmodel;                        /* the calibrated model's response on its own grid */
    const double *model_freq, *model_mag, *model_phase;
    int npaired;                       /* measured peaks paired with a model mode, and the mode's */
    const double *paired_freq;         /* label ("T1") */
    const char *const *paired_label;
    int nmissed;                       /* modes the model predicts clearly visible that no peak */
    const double *missed_freq;         /* matched, and their labels */
    const char *const *missed_label;
    int nexcluded;                     /* frequency ranges left out of the fit */
    const double *excluded_lo, *excluded_hi;
    double band_lo, band_hi;           /* the swept band (band_lo >= band_hi: the sweep's range) */
} fig_test;

/* Magnitude (and phase when the sweep has it): the measured points (hollow, on top) over the
 * model's line, paired peaks and missed modes marked, excluded bands shaded, x over the band. */
int fig_test_panel(plot_dest *dest, const fig_test *t, char *err, size_t errlen);

#endif
