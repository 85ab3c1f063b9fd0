/* fit_report.h: the words and tables of a fit's result, as `flexid fit` prints them and
 * `compare` and the HTML report reuse them: the verdict, residual tables with the engineers'
 * mode labels, the parameters with their intervals, the minima found, the diagnosis. */
#ifndef CLI_FIT_REPORT_H
#define CLI_FIT_REPORT_H

#include "cli.h"

#include <stdio.h>

/* "T1", "R2" (the family's letter and the label), "-" for none. */
void fit_mode_label(const ident_residual *r, char buf[8]);
/* A frequency of a peak (in its own unit) in the report's unit. */
double fit_shown(double f, ident_unit from, const cli_model_opts *m, double omega);
/* The verdict line ("Verdict: ..."), one line ending in a newline. */
void fit_print_verdict(FILE *fp, const ident_fit *f);
/* RMS relative residual of configuration cf's paired peaks (NAN if none), their number into
 * *paired. */
double fit_config_rms(const ident_config *cf, const ident_residual *res, int *paired);
/* Whether some configuration of the data has a test (a campaign, or input/output columns). */
int fit_has_tests(const ident_data *d);
/* The whole text report of a finished fit (and of its cross-validation, bootstrap, when run). */
void fit_print_report(FILE *fp, const ident_fit *f, const ident_data *d, const cli_model_opts *m);
/* One diagnosis in words (no leading "- ", no newline). */
void fit_print_diag(FILE *fp, const ident_fit *f, const ident_diag *g);

#endif
