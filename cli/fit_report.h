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
/* Whether some configuration of the data has a test (a campaign, or input/output columns). */
int fit_has_tests(const ident_data *d);
/* The missed modes of the tests (campaigns), a heading and a table; nothing without tests. */
void fit_print_missed(FILE *fp, const ident_fit *f, const ident_data *d, const cli_model_opts *m, double omega);
/* The whole text report of a finished fit (and of its cross-validation, bootstrap, when run). */
void fit_print_report(FILE *fp, const ident_fit *f, const ident_data *d, const cli_model_opts *m);
/* One diagnosis in words (no leading "- ", no newline). */
void fit_print_diag(FILE *fp, const ident_fit *f, const ident_diag *g);

/* The pieces the text report and the HTML report share. */
/* RMS relative residual of the paired peaks of one configuration (NAN if none); *paired their number. */
double fit_config_rms(const ident_config *cf, const ident_residual *res, int *paired);
/* The flag of a peak in words: "ignored", "unpaired", "outlier" or "". */
const char *fit_peak_flag(const ident_residual *r);
/* How the 95% intervals were made ("profile likelihood", ...). */
const char *fit_interval_kind(const ident_fit *f);
/* A parameter's interval as the report writes it ("[0.6651, 1.149]", "(" or ")" at an end the
 * data do not close, "-" when not determined). */
void fit_format_interval(const ident_param *p, char *buf, size_t len);
/* The goodness-of-fit lines (chi-square or residual scale, the loss, the outlier test), each
 * ending in a newline. */
void fit_print_goodness(FILE *fp, const ident_fit *f);
/* "before: RMS relative residual 18.23% over 8 paired peaks; 3 unpaired; cost 3.2658", a line. */
void fit_print_summary(FILE *fp, const char *what, const ident_summary *s);
/* How the minima's likelihood ratio is defined, in words. */
const char *fit_likelihood_formula(const ident_fit *f);

#endif
