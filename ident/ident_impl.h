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
    ident_test *test;           /* the test behind its peaks, or NULL */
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
    double visible_db, clear_db;        /* levels of a test's modes (visibility.c); visible_db
                                           < 0: pairing by family only */
    double missed_cost;                 /* per clearly visible mode no peak took */
    void (*progress)(void *ctx, int done, int total, double best);
    void *progress_ctx;
    int (*cancel)(void *ctx);
    void *cancel_ctx;
} fit_opts;

/* The default levels of a test's modes: 60 dB visible, 20 dB clear, no cost (visibility.c). */
void ident_default_visibility(fit_opts *o);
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
    ident_missed *missed;               /* when set, ident_evaluate lists the missed modes */
    int missed_cap, nmissed;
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
    /* with a test: each mode's level in its response (dB), the extra cost of pairing with it
     * (INFINITY: never) and whether the test shows it clearly; the clear modes no peak took */
    double level[FLEX_MAX_COORDS], extra[FLEX_MAX_COORDS];
    unsigned char clear[FLEX_MAX_COORDS];
    int nmissed, missed[FLEX_MAX_COORDS];
    double dl[IDENT_MAX_FREE][FLEX_MAX_COORDS];  /* d lambda_m / d p_j */
} config_eval;

/* Every peak's weight 1 (equal relative weights, sigma ignored): the objective a multi-start
 * explores with, whose basins are as wide as the data allow (weights of 1e4 make them needles);
 * 1 if some weight changed. */
int ident_evaluator_unit_weights(evaluator *ev);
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
/* The levels, the extra pairing costs and the clear modes of configuration c's test at the workspace's
 * evaluation into ce: 1 done, 0 no test (or visibility off), -1 with ev->err. */
int ident_visible_modes(evaluator *ev, int c, config_eval *ce);
/* Put free-parameter values (natural units) into the arm as one vector; 0 ok, -1 non-physical. */
int ident_apply_values(evaluator *ev, const double *values);

/* ---------------------------------------------------------------- search (search.c) */

int ident_algorithm_index(const char *name);
/* Whether algorithm i is a global one (NLopt's shared random state: one thread at a time). */
int ident_algorithm_global(int i);

/* The multi-start search over the evaluators' objective: every start's end point (search
 * scale) and cost, the best of them, the counts. IDENT_ENOPOINT with a message when no finite
 * point was found. The start arrays (o->starts entries; x with stride IDENT_MAX_FREE) are the
 * caller's. */
typedef struct {
    double *start_f, *start_x;
    int *start_status;
    int first;                          /* starts before it are done already (a continued
                                           search: their ends stay, the counts add up) */
    double best_x[IDENT_MAX_FREE];
    double best_f;
    int best_start, nlopt_status, stopped;
    int evaluations, objective_calls;
} search_result;

/* The number of starts a run makes (IDENT_STARTS_AUTO resolved for nfree parameters). */
int ident_starts_of(const fit_opts *o);
double ident_to_param(const fit_opts *o, int j, double x);
double ident_to_search(const fit_opts *o, int j, double p);
/* Whether a start's NLopt status is a converged end (a minimum), not a cut-off one. */
int ident_converged(int nlopt_status);
ident_status ident_search(const flex_arm *arm, const ident_data *d, const fit_opts *o, search_result *r, char *msg);
/* The relative parameter tolerance of the exploring starts of a multi-start search (their ends
 * are told apart at 1e-3 of a range, basins.c). */
#define IDENT_EXPLORE_XTOL 1e-3
/* One local search from x0 (search scale) to the full tolerance: the end x, its cost fx and
 * NLopt status; evaluations and calls are added to. */
ident_status ident_polish(const flex_arm *arm, const ident_data *d, const fit_opts *o, const double *x0, double *x,
                          double *fx, int *status, int *evaluations, int *calls, char *msg);

/* ---------------------------------------------------------------- the fit (fit.c) and what follows */

enum { IDENT_MAX_DIAG = 64, IDENT_MAX_BASINS = 16 };

struct ident_fit_s {
    flex_arm *arm;                      /* initial values, then the optimum */
    double initial[IDENT_MAX_FREE];
    const ident_data *d;
    fit_opts o;
    int have_result;
    ident_fit_summary sum;
    double value[IDENT_MAX_FREE], se[IDENT_MAX_FREE];
    double ci_low[IDENT_MAX_FREE], ci_high[IDENT_MAX_FREE];
    int determined[IDENT_MAX_FREE], enters[IDENT_MAX_FREE], profiled, ci_open[IDENT_MAX_FREE];
    double corr[IDENT_MAX_FREE * IDENT_MAX_FREE];
    double sv[IDENT_MAX_FREE], sv_vec[IDENT_MAX_FREE * IDENT_MAX_FREE];
    ident_residual *before, *after;     /* npeaks each */
    ident_missed *missed;               /* the missed modes at the optimum */
    int nmissed;
    char *config_flag;                  /* nconfigs */
    /* every start of the last run, and the distinct minima among them */
    int nstarts;
    double *start_f, *start_x;          /* start_x: stride IDENT_MAX_FREE, search scale */
    int *start_status;
    double search_best;                 /* the lowest cost of any start's end */
    int nbasins;
    ident_basin basin[IDENT_MAX_BASINS];
    int ndiag;
    ident_diag diag[IDENT_MAX_DIAG];
    /* cross-validation, bootstrap */
    int have_cv;
    ident_cv_summary cv;
    ident_cv_fold *cv_fold;             /* nconfigs */
    ident_residual *cv_res;             /* npeaks */
    int have_boot;
    ident_bootstrap_summary boot;
    char errmsg[IDENT_ERRLEN];
};

/* Residuals and summary at the fit arm's current values with the fit's settings. */
ident_status ident_fit_residuals_now(ident_fit *f, const ident_data *d, ident_residual *res, ident_summary *sum);
/* The distinct minima among the starts of the last run, the best of them polished to the full
 * tolerance, and the optimum (f->value) the best polished one (basins.c). */
ident_status ident_find_basins(ident_fit *f);
/* How many of the first ns starts ended in the best one's minimum. */
int ident_best_count(const ident_fit *f, int ns);
/* Each minimum's RMS and likelihood ratio against the optimum, once the statistics are known. */
void ident_basin_statistics(ident_fit *f);
/* Standard errors, intervals, correlations, singular values, standardized residuals, flags
 * and goodness of fit at the arm's current values (stats.c). */
ident_status ident_statistics(ident_fit *f, char *msg);
/* The diagnosis of a finished fit into f->diag (diagnose.c). */
void ident_diagnose(ident_fit *f);
/* Quantiles and tail probabilities of the distributions the statistics use (GSL's, with the
 * arguments checked first so its error handler is never reached); NAN for arguments outside
 * their range. */
double ident_t_quantile(double p, double dof);
double ident_normal_quantile(double p);
double ident_chisq_upper(double x, double dof);      /* P(X > x) */
double ident_chisq_quantile(double p, double dof);   /* x with P(X <= x) = p */
/* Singular values s[n] (descending) and right singular vectors v (n x n, columns) of the m x n
 * matrix a (overwritten), by one-sided Jacobi rotations (stats.c); for a symmetric positive
 * semi-definite a these are its eigenvalues and eigenvectors. */
void ident_jacobi_svd(int m, int n, double *a, double *s, double *v);
/* The number of peaks of d that take part (not ignored). */
int ident_data_active_peaks(const ident_data *d);
/* Whether every peak's frequency and sigma, in model units at any omega from omega_lo up, stay
 * within IDENT_FREQ_MAX (the objective pairs in model units, reports convert through them):
 * IDENT_OK, or IDENT_EVALUE with "SOURCE:LINE: why" in msg. */
ident_status ident_data_check_omega(const ident_data *d, double omega_lo, char *msg);
/* A copy of configuration c of src (angles, locks, test; no peaks) added to dst; its index into
 * *ci. */
ident_status ident_data_copy_config(ident_data *dst, const ident_data *src, int c, int *ci);
/* A copy of configuration c alone. */
ident_data *ident_data_only(const ident_data *d, int c);
/* A fit with parameter j of f fixed at value (natural units) and the others free with f's
 * settings, its arm at f's current values (profile.c uses it). */
ident_fit *ident_fit_fix(const ident_fit *f, int j, double value);
#endif
