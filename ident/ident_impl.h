/* ident_impl.h: the identification library's private layout, shared by its sources: the data
 * (data.c), the fit's settings and results (fit.c), the objective (objective.c) that the search
 * (search.c), the statistics (stats.c) and the diagnosis (diagnose.c) evaluate. */
#ifndef IDENT_IMPL_H
#define IDENT_IMPL_H

#include "ident.h"

#include <nlopt.h>

/* The library's one message formatter: printf into buf[IDENT_ERRLEN] (buf may be NULL);
 * returns st. */
ident_status ident_fail(char *buf, ident_status st, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* ---------------------------------------------------------------- data (data.c) */

typedef struct {
    char id[IDENT_IDLEN];
    double deg[FLEX_MAX_JOINTS];
    unsigned locks;
    int line;
    int npeaks, cap;
    int *peak;                  /* indices into peaks, in the order added */
} data_config;

typedef struct {
    ident_peak p;
    int config;
} data_peak;

struct ident_data_s {
    int njoints;
    int nconfigs, cap_configs, npeaks, cap_peaks;
    data_config *configs;
    data_peak *peaks;
    int *hash;                  /* open addressing over config ids: config index + 1, 0 empty */
    int hash_size;              /* a power of two, at least twice nconfigs */
    char *source, *provenance;
    char errmsg[IDENT_ERRLEN];
};

/* ---------------------------------------------------------------- settings (fit.c) */

typedef struct {
    int nfree;
    int param[IDENT_MAX_FREE];          /* indices in the arm */
    double lower[IDENT_MAX_FREE], upper[IDENT_MAX_FREE];
    int log_scale[IDENT_MAX_FREE];      /* searched as ln(value) */
    int algo;                           /* index into the algorithm table */
    int starts, threads, maxeval;
    unsigned long seed;
    double xtol_rel, ftol_rel;
    ident_loss loss;
    double loss_scale;
    double unpaired;                    /* NAN: that of a 100% residual */
    void (*progress)(void *ctx, int done, int total, double best);
    void *progress_ctx;
    int (*cancel)(void *ctx);
    void *cancel_ctx;
} fit_opts;

/* The cost of leaving a peak of weight 1 unpaired under these settings. */
double ident_unpaired_cost(const fit_opts *o);
/* The loss's derivative as a weight: d cost / d rel = 2 rel ident_loss_weight (1 for l2). */
double ident_loss_weight(ident_loss loss, double scale, double rel);

/* ---------------------------------------------------------------- the objective (objective.c) */

/* Everything one thread needs to evaluate the objective: its own arm (parameter values) and
 * workspace, and the data's constant per-peak and per-configuration tables. */
typedef struct {
    flex_arm *arm;
    flex_ws *ws;
    const ident_data *d;
    const fit_opts *o;
    const double *weight;               /* per peak: freq / sigma, or 1 */
    const double *theta;                /* per configuration, FLEX_MAX_JOINTS radians */
    double *meas;                       /* per peak: measured, model units, at the arm's omega */
    double *factor;                     /* per peak: model units -> the peak's unit */
    int omega_free;                     /* free-parameter number of omega, -1 if not free */
    double unpaired;                    /* cost of an unpaired peak of weight 1 */
    nlopt_opt opt;                      /* the running search, for a forced stop */
    double best_f, best_x[IDENT_MAX_FREE];
    int evals, calls, failed, stop;
    char err[IDENT_ERRLEN];
} evaluator;

/* One configuration at the arm's current parameters: the model's modes, the pairing of the
 * peaks, and with sensitivities the eigenvalue derivatives of the free parameters. */
typedef struct {
    double cost;
    int nmodes;
    double freq[FLEX_MAX_COORDS];
    flex_family fam[FLEX_MAX_COORDS];
    int mode_of[IDENT_MAX_PEAKS_PER_CONFIG];     /* per peak of the config, -1 unpaired */
    double dl[IDENT_MAX_FREE][FLEX_MAX_COORDS];  /* d lambda_m / d p_j */
} config_eval;

/* Tables of an evaluator over data d and settings o (arm and ws are the caller's). */
ident_status ident_evaluator_init(evaluator *ev, const ident_data *d, const fit_opts *o, flex_arm *arm);
void ident_evaluator_free(evaluator *ev);
/* The per-peak measured frequencies in model units at the arm's current omega. */
void ident_evaluator_refresh(evaluator *ev);
/* Evaluate configuration c (with the eigenvalue sensitivities of the free parameters); -1 with
 * ev->err when the model failed. */
int ident_eval_config(evaluator *ev, int c, int sensitivities, config_eval *ce);
/* d(weighted relative residual of config c's i-th peak) / d p_j at a paired mode. */
double ident_residual_slope(const evaluator *ev, const config_eval *ce, int c, int i, int j);
/* The objective at the arm's current parameters; with grad (nfree, natural units) its gradient
 * at the current pairing; with res every peak's outcome; with sum the summary. -1 on failure. */
double ident_evaluate(evaluator *ev, double *grad, ident_residual *res, ident_summary *sum);
/* Put free-parameter values (natural units) into the arm as one vector; 0 ok, -1 non-physical. */
int ident_apply_values(evaluator *ev, const double *values);

/* ---------------------------------------------------------------- search (search.c) */

int ident_algorithm_index(const char *name);

/* The multi-start search over the evaluators' objective: best point into best_x (search
 * scale), with the counts; 0 ok, -1 with a message when no finite point was found. */
typedef struct {
    double best_x[IDENT_MAX_FREE];
    double best_f;
    int best_start, nlopt_status, stopped;
    int evaluations, objective_calls;
} search_result;

double ident_to_param(const fit_opts *o, int j, double x);
double ident_to_search(const fit_opts *o, int j, double p);
ident_status ident_search(const flex_arm *arm, const ident_data *d, const fit_opts *o, search_result *r, char *msg);

/* ---------------------------------------------------------------- the fit (fit.c) and what follows */

enum { IDENT_MAX_DIAG = 64 };

struct ident_fit_s {
    flex_arm *arm;                      /* initial values, then the optimum */
    double initial[IDENT_MAX_FREE];
    const ident_data *d;
    fit_opts o;
    int have_result;
    ident_fit_summary sum;
    double value[IDENT_MAX_FREE], se[IDENT_MAX_FREE];
    double corr[IDENT_MAX_FREE * IDENT_MAX_FREE];
    double sv[IDENT_MAX_FREE], sv_vec[IDENT_MAX_FREE * IDENT_MAX_FREE];
    ident_residual *before, *after;     /* npeaks each */
    int ndiag;
    ident_diag diag[IDENT_MAX_DIAG];
    char errmsg[IDENT_ERRLEN];
};

/* Standard errors, correlations and the singular values at the arm's current values. */
ident_status ident_statistics(ident_fit *f, char *msg);
/* The diagnosis of a finished fit into f->diag. */
void ident_diagnose(ident_fit *f);

#endif
