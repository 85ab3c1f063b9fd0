/* campaign.h: a measurement campaign (a manifest of swept-sine tests, docs/file-formats.md)
 * turned into measured peaks: each sweep read, its peaks found inside its band and outside its
 * excluded ranges, one configuration per test with the test attached (ident_test), so that the
 * fit pairs each peak only with a mode its test can show. */
#ifndef CLI_CAMPAIGN_H
#define CLI_CAMPAIGN_H

#include "cli.h"
#include "figures.h"
#include "output.h"

/* What the peak finder said of each peak beyond its frequency (indexed by data peak). */
typedef struct {
    double zeta;         /* damping estimate, NAN if none */
    double prominence;   /* dB */
    double quality;      /* in [0, 1], NAN if the estimator gives none */
} campaign_peak;

typedef struct {
    char manifest[FIO_PATHLEN];
    int ntests;
    fio_test *tests;          /* as the manifest gives them; test i is configuration i */
    ident_sweep **sweeps;     /* ntests, each in its own unit */
    campaign_peak *peaks;     /* per data peak */
    ident_data *data;
} campaign;

/* Reads the manifest and every sweep, finds the peaks (the estimator's settings peak_opts; the
 * test's excluded ranges are added) with their sigma and quality, and builds the data;
 * checks each test's output name against the arm. A sweep whose header gives no frequency unit
 * is in the manifest's unit column; with neither it is refused. outs (may be NULL): the
 * command's opened output set, which each sweep is checked against before it is read (no
 * output may be a sweep). EXIT_OK, or EXIT_USAGE after a message naming the file and line. */
int campaign_load(campaign *c, const char *manifest, const flex_arm *arm, const ident_peak_opts *peak_opts,
                  cli_outs *outs);
void campaign_free(campaign *c);   /* NULL-safe, also after a failed load */

/* The report's panel of every test (figures.h) after a fit of the campaign's data d: the
 * measured sweep, the calibrated model's response at the test (its gain matched to the sweep's:
 * the absolute gain of a measurement chain is not the model's; its damping the median of the
 * test's peaks), the paired peaks with their modes, the missed modes, the excluded ranges,
 * and a line of words per test. Owned by the panels; EXIT_OK or EXIT_COMPUTE after a message. */
typedef struct {
    int n;
    fig_test *tests;
    char **notes;
    void *mem;                /* everything the panels point to */
} campaign_panels;

int campaign_make_panels(campaign_panels *p, const campaign *c, const ident_data *d, const ident_fit *f);
void campaign_panels_free(campaign_panels *p);

#endif
