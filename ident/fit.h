/* fit.h: identification of named arm parameters from measured peaks (model-notes sections 6-7):
 * weighted least squares on relative frequency residuals, NLopt local or global search,
 * seeded multi-start over the cores, and the statistics of the optimum. */
#ifndef IDENT_FIT_H
#define IDENT_FIT_H

#include "flex.h"
#include "peaks.h"

enum { IDENT_MAX_FREE = 16 };

/* What to fit and how; ident_fit_defaults fills it, the caller edits it. */
typedef struct {
    int nfree;                          /* free parameters */
    int param[IDENT_MAX_FREE];          /* their indices in the arm */
    double lower[IDENT_MAX_FREE];       /* bounds, in the parameter's unit */
    double upper[IDENT_MAX_FREE];
    int log_scale[IDENT_MAX_FREE];      /* searched as ln(value): positive bounds */
    char algo[32];                      /* see ident_fit_algorithms */
    int starts;                         /* local searches: the initial point, then Halton points */
    unsigned long seed;                 /* shift of the Halton sequence */
    int threads;                        /* 0: one per online core */
    int maxeval;                        /* per local search */
    double xtol_rel;                    /* NLopt stopping tolerances */
    double ftol_rel;
    /* called after each finished start (under a lock, from any worker thread); NULL: none */
    void (*progress)(void *ctx, int done, int total, double best_cost);
    void *progress_ctx;
} ident_fit_options;

/* Default bounds of a parameter with value v > 0: [v/20, 20 v], log scale; with v = 0:
 * [0, 1], linear. */
void ident_fit_defaults(ident_fit_options *o);
/* Set param i's default bounds from the arm's current value. */
void ident_fit_default_bounds(ident_fit_options *o, int i, double value);

/* Name of algorithm i (NULL past the last) and, through help, a one-line description. */
const char *ident_fit_algorithm(int i, const char **help);
int ident_fit_algorithm_known(const char *name);

/* Per-peak outcome at a parameter point. */
typedef struct {
    double predicted;    /* model frequency of the paired mode (model units), 0 if unpaired */
    int mode;            /* 1-based model mode, 0 if unpaired */
    char family;         /* family of the paired mode */
    double rel;          /* (predicted - measured) / measured; 0 if unpaired */
} ident_residual;

typedef struct {
    double cost;                        /* sum of squared weighted residuals + penalties */
    double rms;                         /* RMS relative residual over paired peaks */
    int unpaired;
    int evaluations;                    /* model evaluations (configurations x points) */
    int objective_calls;
    int stopped;                        /* interrupted (Ctrl-C): best point so far */
    int nlopt_status;                   /* of the best start */
    int best_start;                     /* 0 = the initial point */
    double value[IDENT_MAX_FREE];       /* parameters at the optimum */
    double stderr_[IDENT_MAX_FREE];     /* standard errors (NAN when not determined) */
    double corr[IDENT_MAX_FREE * IDENT_MAX_FREE];
    double sv[IDENT_MAX_FREE];          /* singular values of d(weighted residual)/d ln p */
    double sv_vec[IDENT_MAX_FREE * IDENT_MAX_FREE];  /* right singular vectors (columns) */
    int rank;                           /* singular values above 1e-6 of the largest */
    int dof;                            /* paired peaks - free parameters */
} ident_fit_result;

/* Residuals of every peak at the arm's current parameters (arrays of d->npeaks). Returns the
 * cost; fills rms and unpaired of *summary if given. -1 if the model failed (message in err). */
double ident_residuals(flex_arm *arm, const ident_data *d, ident_residual *res,
                       ident_fit_result *summary, char *err, size_t errlen);

/* Cost at the arm's current parameters and, if grad is given, its gradient with respect to the
 * free parameters o->param (natural units) at the current pairing, from the analytic eigenvalue
 * sensitivities. -1 if the model failed (message in err). */
double ident_cost_gradient(flex_arm *arm, const ident_data *d, const ident_fit_options *o,
                           double *grad, char *err, size_t errlen);

/* Run the fit. The arm holds the initial values and receives the optimum. 0 ok, -1 failure
 * with a message in err. Same options and seed give the same answer whatever the threads. */
int ident_fit_run(flex_arm *arm, const ident_data *d, const ident_fit_options *o,
                  ident_fit_result *r, char *err, size_t errlen);

/* Set by a SIGINT handler: running searches stop and report their best point. */
extern volatile int ident_fit_interrupted;

#endif
