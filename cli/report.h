/* report.h: the calibration reports (`--report FILE.html` of fit, compare and design): one
 * self-contained HTML file each (html.h), with the same words as the text report
 * (fit_report.h) and the same pictures as --plot (figures.h), read from the results through the
 * libraries' getters. Written to a temporary name and renamed, like every output. */
#ifndef CLI_REPORT_H
#define CLI_REPORT_H

#include "cli.h"
#include "figures.h"

/* ---------------------------------------------------------------- fit */

typedef struct {
    const ident_fit *fit;            /* a finished run (or evaluation), with its CV, profile and
                                        bootstrap when they ran */
    const ident_data *data;
    const cli_model_opts *model;     /* the report's unit, the arm given */
    const char *data_path;           /* the measured-peaks file as given */
    const char *spec_path;           /* the SPEC.fit, NULL when the data were given directly */
    /* Campaigns (the hook for `fit --campaign`): one panel per test, in the manifest's order,
     * drawn in a section of their own after the residuals; test_notes[i] (NULL, or the array
     * NULL) is a line of words under panel i (peaks found, paired, missed). 0 tests: no section. */
    int ntests;
    const fig_test *tests;
    const char *const *test_notes;
} report_fit_input;

/* Into out (a stream of the command's output set: output.h); 0, or -1 with "PATH: why" in err
 * (the set then replaces nothing). */
int report_fit(const cli_out *out, const report_fit_input *in, char *err, size_t errlen);

/* ---------------------------------------------------------------- compare */

/* One model structure of `flexid compare`, as its run left it. */
typedef struct {
    const char *name, *free_list, *arm;   /* arm: "" = the one --arm gives (or the reference) */
    int failed;
    int nparams;
    double rms, cv_rms, aicc, bic;
    int cv_unpaired;
    const char *verdict;                  /* the verdict word of the table */
    const char *verdict_line;             /* the fit's verdict sentence (fit_print_verdict) */
    int nfree;
    const char *param_name[IDENT_MAX_FREE];
    double value[IDENT_MAX_FREE], rel_se[IDENT_MAX_FREE];
} report_model;

typedef struct {
    const char *data_path;
    const ident_data *data;               /* for the provenance (may be NULL) */
    int nmodels;
    const report_model *models;
    const char *conclusion;               /* the text's last line: which the data prefer */
    long starts, seed;                    /* as given (0 / -1: the defaults) */
} report_compare_input;

int report_compare(const cli_out *out, const report_compare_input *in, char *err, size_t errlen);

/* ---------------------------------------------------------------- design */

typedef struct {
    const flex_arm *arm;
    int nfree;
    const int *index;                     /* the free parameters' indices in the arm */
    char family;                          /* 't', 'r' or 0 */
    double noise;
    unsigned locks;                       /* --lock */
    const double *base_deg;               /* --at (joints the map does not vary) */
    const char *candidates;               /* where the candidates came from, in words */
    int ncand;
    int count;                            /* the chosen configurations: deg[count * njoints] */
    const double *deg;
    const unsigned *config_locks;
    const char *const *cand_id;           /* their candidate ids */
    const double *rel_se, *corr;          /* predicted for them (nfree, nfree^2) */
    double log10_det;
    const char *against_path;             /* NULL: no --against */
    int nagainst;
    const double *against_deg;
    const double *against_rel_se, *against_corr;
    double against_log10_det;
} report_design_input;

int report_design(const cli_out *out, const report_design_input *in, char *err, size_t errlen);

#endif
