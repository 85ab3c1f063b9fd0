/* ident.h: identification of a flexible arm's parameters from measured resonance frequencies
 * (docs/model.md, "Identification"): measured peaks held in memory (built by the caller, or by a
 * reader of the formats layer), their pairing with model modes, a weighted least-squares
 * objective, NLopt searches from many starts, statistics and a diagnosis returned as data; peak
 * finding in measured responses; named responses of the model.
 *
 * Conventions are those of flex.h: ident_status codes (0 success, negative failure, with
 * ident_strerror); messages live on the handle (ident_data_errmsg, ident_fit_errmsg), are
 * cleared on entry of every call on a non-const handle and set on failure; functions without a
 * handle write their message into a caller's buffer msg[IDENT_ERRLEN] (may be NULL). NULL
 * handles give IDENT_EINVAL (counts 0, pointers NULL, _free a no-op). Frequencies carry their
 * unit (ident_unit) from the data to the results; the library never prints, exits or reads
 * files. Threads: as in flex.h; ident_fit_run uses its own worker threads. */
#ifndef IDENT_H
#define IDENT_H

#include "flex.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    IDENT_OK = 0,          /* success */
    IDENT_EINVAL = -1,     /* bad argument: NULL, an index out of range */
    IDENT_ENOMEM = -2,     /* allocation failed */
    IDENT_EVALUE = -3,     /* a value out of its range (frequency <= 0, bounds, sigma...) */
    IDENT_ELIMIT = -4,     /* beyond a documented limit (peaks per configuration, free parameters) */
    IDENT_ENAME = -5,      /* unknown name: parameter, algorithm, output, configuration */
    IDENT_EMODEL = -6,     /* the forward model failed (the message says where) */
    IDENT_ENOPOINT = -7,   /* the search found no point where the model could be evaluated */
    IDENT_ENLOPT = -8,     /* NLopt refused the problem */
    IDENT_ESTATE = -9      /* no such result yet: run first */
} ident_status;

const char *ident_strerror(ident_status st);

enum {
    IDENT_ERRLEN = 4608,               /* message buffers: room for a whole path and a line */
    IDENT_MAX_FREE = 16,               /* free parameters of a fit */
    IDENT_MAX_PEAKS_PER_CONFIG = 64,   /* measured peaks of one configuration */
    IDENT_IDLEN = 64,                  /* configuration ids, including the NUL */
    IDENT_MAX_STARTS = 100000,         /* starts of a search (ident_fit_set_starts); the fit
                                          specification and the command line take the same */
    IDENT_MAX_MAXEVAL = 100000000      /* objective evaluations per local search */
};

/* ---------------------------------------------------------------- threads */

/* Worker threads as the library's threaded steps use them (and the flexid commands): work cut
 * into blocks, each block's results in slots of its own, the blocks taken in turn by whichever
 * thread is free; so nothing depends on the number of threads or on which ran what. */
enum { IDENT_MAX_THREADS = 64 };
/* The processors this process may run on (at least 1, at most IDENT_MAX_THREADS). */
int ident_default_threads(void);
/* Items [0, n) cut into `parts` contiguous blocks: block b is [*lo, *hi). */
void ident_share(int n, int parts, int b, int *lo, int *hi);
/* job(ctx, block, worker) for every block 0 .. nblocks-1, on this thread and up to threads-1
 * others (worker 0 .. threads-1: an index for the caller's per-thread resources), then wait.
 * A thread that cannot be started leaves its blocks to the others. */
void ident_run_blocks(int threads, int nblocks, void (*job)(void *ctx, int block, int worker), void *ctx);

/* Measured frequencies and sigmas beyond 1e50 are refused, as the model refuses parameter
 * values beyond it: nothing physical is that large, and a value within it stays finite
 * through every unit conversion and squared residual. */
#define IDENT_FREQ_MAX 1e50

/* ---------------------------------------------------------------- units */

/* Frequency units: the model's own (multiples of the arm's omega), Hz, rad/s. */
typedef enum { IDENT_UNIT_NORM, IDENT_UNIT_HZ, IDENT_UNIT_RADS } ident_unit;

/* "norm", "Hz", "rad/s" (static storage). */
const char *ident_unit_name(ident_unit u);
/* Case-insensitive: norm, hz, rad/s. IDENT_ENAME for anything else. */
ident_status ident_unit_parse(const char *s, ident_unit *u);
/* Multiplier from model frequency units to unit u for an arm with this omega (rad/s per model
 * unit): 1, omega / 2 pi, omega. */
double ident_unit_factor(ident_unit u, double omega);

/* ---------------------------------------------------------------- measured peaks */

/* One measured resonance peak. */
typedef struct {
    double freq;         /* > 0, in `unit` */
    ident_unit unit;
    double sigma;        /* standard uncertainty, same unit; 0 = not given (equal relative weights) */
    char family;         /* 't', 'r', 0 (pairs with either) or 'x' (ignored: kept, never paired) */
    int pin;             /* model mode number (1-based) it must pair with; 0 = free */
    int line;            /* where it came from (a file's line), for messages; 0 if none */
} ident_peak;

/* A configuration: where the arm stood, what was locked, its peaks. A view into the data. */
typedef struct {
    const char *id;
    const double *deg;   /* njoints angles, degrees */
    unsigned locks;      /* lock bit set (bit j-1: joint j) */
    int npeaks;
    const int *peak;     /* indices of its peaks, in the order they were added */
    int line;            /* where it came from, 0 if none */
} ident_config;

/* Measured peaks grouped by configuration. */
typedef struct ident_data_s ident_data;

ident_data *ident_data_new(int njoints);   /* NULL on allocation failure or njoints outside 1..16 */
void ident_data_free(ident_data *d);
const char *ident_data_errmsg(const ident_data *d);
/* Where the data came from: a name for messages ("datasets/x.csv") and free text (the file's
 * provenance comments). Both copied. */
ident_status ident_data_set_source(ident_data *d, const char *source, const char *provenance);
/* A new configuration; its index into *index (may be NULL). IDENT_EVALUE for an id used
 * before, an empty one, one longer than IDENT_IDLEN - 1 or non-finite angles. */
ident_status ident_data_add_config(ident_data *d, const char *id, const double *deg, unsigned locks,
                                   int line, int *index);
/* A peak of configuration `config`. Checked: 0 < freq <= IDENT_FREQ_MAX, sigma 0 or from
 * 1e-10 freq to IDENT_FREQ_MAX, family t, r, 0 or x, pin in 0..FLEX_MAX_COORDS, at most
 * IDENT_MAX_PEAKS_PER_CONFIG. */
ident_status ident_data_add_peak(ident_data *d, int config, const ident_peak *p);
/* A copy without configuration `config` (leave-one-out); NULL on allocation failure. */
ident_data *ident_data_without(const ident_data *d, int config);

int ident_data_njoints(const ident_data *d);
int ident_data_nconfigs(const ident_data *d);
int ident_data_npeaks(const ident_data *d);
const char *ident_data_source(const ident_data *d);       /* "" if not set */
const char *ident_data_provenance(const ident_data *d);   /* "" if not set */
/* Views (valid until the data changes or is freed). */
ident_status ident_data_config(const ident_data *d, int c, ident_config *out);
const ident_peak *ident_data_peak(const ident_data *d, int k);   /* NULL out of range */
/* Configuration of peak k, -1 out of range; index of a configuration id, -1 if none. */
int ident_data_peak_config(const ident_data *d, int k);
int ident_data_find_config(const ident_data *d, const char *id);

/* ---------------------------------------------------------------- what a test can show */

enum { IDENT_MAX_EXCLUDE = 16, IDENT_OUTPUT_LEN = 64 };

/* The swept-sine test behind a configuration's peaks: where the torque went in, where the
 * sensor sat, the band swept and the ranges to ignore. With it a peak pairs only with a mode
 * the test can show, and the modes it should have shown but no peak matched are listed
 * (ident_fit_set_visibility). */
typedef struct {
    int input;                              /* driven joint, 1-based */
    char output[IDENT_OUTPUT_LEN];          /* an output name of ident_output_row */
    ident_unit unit;                        /* of band and exclude */
    double band[2];                         /* lowest and highest swept frequency; band[1] = 0:
                                               unbounded */
    int nexclude;
    double exclude[IDENT_MAX_EXCLUDE][2];   /* ranges ignored (e.g. a test stand's resonance) */
} ident_test;

/* Attach (a copy of) test t to configuration `config`; IDENT_EVALUE for an input beyond the
 * joints, an empty output, a band or range that is not one. */
ident_status ident_data_set_test(ident_data *d, int config, const ident_test *t);
const ident_test *ident_data_test(const ident_data *d, int config);   /* NULL: none */

/* ---------------------------------------------------------------- pairing */

/* Pair the peaks of configuration c with distinct flexible, stable model modes of a compatible
 * family (freq[nmodes], model units, and family[nmodes] of one evaluation), minimizing the sum
 * of each pair's cost (weight^2 times the squared relative error, through the loss of
 * ident_loss_cost) by an exact assignment; a peak may stay unpaired at `unpaired` times its
 * weight^2. meas[k] is peak k's measured frequency in model units, weight[k] its weight (both
 * indexed by peak, over the whole data). mode_of[i] (i over the config's peaks): 0-based mode,
 * or -1. Returns the cost. */
typedef enum { IDENT_LOSS_L2, IDENT_LOSS_SOFT_L1, IDENT_LOSS_HUBER, IDENT_LOSS_CAUCHY } ident_loss;
/* The cost of a relative residual rel under a loss of scale s (in relative residual): rel^2
 * for l2; s^2 rho((rel/s)^2) for the robust losses (rho as in the usual robust least squares:
 * soft_l1 2(sqrt(1+z)-1), huber z or 2 sqrt(z)-1, cauchy ln(1+z)). */
double ident_loss_cost(ident_loss loss, double scale, double rel);
/* Name ("l2", "soft_l1", "huber", "cauchy") and lookup. */
const char *ident_loss_name(ident_loss loss);
ident_status ident_loss_parse(const char *s, ident_loss *loss);

double ident_pair(const ident_data *d, int c, const double *meas, const double *weight, int nmodes,
                  const double *freq, const flex_family *family, ident_loss loss, double scale,
                  double unpaired, int *mode_of);
/* The same with extra[nmodes] (NULL: none): pairing with mode m costs weight^2 extra[m] more,
 * and not at all when extra[m] is infinite (a mode the peak's test cannot show). */
double ident_pair_extra(const ident_data *d, int c, const double *meas, const double *weight, int nmodes,
                        const double *freq, const flex_family *family, const double *extra,
                        ident_loss loss, double scale, double unpaired, int *mode_of);

/* ---------------------------------------------------------------- residuals */

/* Flags of a peak in a fit's result. */
enum {
    IDENT_PEAK_IGNORED = 1,    /* family x: kept in the data, never paired */
    IDENT_PEAK_UNPAIRED = 2,   /* no model mode took it */
    IDENT_PEAK_OUTLIER = 4     /* its standardized residual fails the outlier test */
};

/* The outcome of one peak at a parameter point. */
typedef struct {
    double predicted;    /* frequency of the paired model mode, in the peak's unit; 0 unpaired */
    int mode;            /* 1-based model mode, 0 if unpaired (or ignored) */
    flex_family family;  /* family of the paired mode */
    int label;           /* engineers' number of the mode within its family, rigid modes not
                            counted: T<label> or R<label>; 0 if unpaired */
    double rel;          /* (predicted - measured) / measured; 0 if unpaired */
    double z;            /* standardized residual (after a fit; NAN where none) */
    unsigned flags;      /* IDENT_PEAK_ bits (after a fit) */
} ident_residual;

typedef struct {
    double cost;         /* the objective: paired costs + unpaired penalties */
    double rms;          /* RMS relative residual over the paired peaks (NAN if none) */
    int paired, unpaired, ignored;
    int evaluations;     /* model evaluations (configurations x points) */
    int missed;          /* modes that a test shows clearly and no peak took */
} ident_summary;

/* Residuals of every peak (res[npeaks], may be NULL) with the arm's current parameters, default
 * loss and unpaired cost. IDENT_EMODEL with a message when the model fails somewhere;
 * IDENT_EVALUE ("SOURCE:LINE: ...") for a peak beyond IDENT_FREQ_MAX in model units at the
 * arm's omega. */
ident_status ident_residuals(const flex_arm *arm, const ident_data *d, ident_residual *res,
                             ident_summary *sum, char *msg);

/* The engineers' label of mode m among nmodes of one evaluation (freq and family as flex_freqs
 * and flex_families give them): its number within its family with the rigid modes left out,
 * 0 for a rigid mode. */
int ident_mode_label(int nmodes, const double *freq, const flex_family *family, int m);

/* ---------------------------------------------------------------- the fit */

/* A fit: the arm with its initial values, the data, which parameters are free and how to
 * search; after ident_fit_run the optimum, its statistics and a diagnosis. */
typedef struct ident_fit_s ident_fit;

/* Copies the arm (its current values are the initial point); the data must outlive the fit.
 * NULL on allocation failure or a data set whose joints differ from the arm's. */
ident_fit *ident_fit_new(const flex_arm *arm, const ident_data *d);
void ident_fit_free(ident_fit *f);
const char *ident_fit_errmsg(const ident_fit *f);
/* A new fit of other data (or d = NULL: the same) with this fit's arm at its initial values
 * and all of its settings: the start of a cross-validation fold or a bootstrap replicate. */
ident_fit *ident_fit_clone(const ident_fit *f, const ident_data *d);

/* Free a named parameter, with default bounds from its initial value v: [v/20, 20 v] on a log
 * scale for v > 0, [0, 1] linear for v = 0. IDENT_ENAME unknown, IDENT_EVALUE given twice or
 * not finite (a rigid drive, say: give it a value first), IDENT_ELIMIT beyond IDENT_MAX_FREE. */
ident_status ident_fit_add_free(ident_fit *f, const char *name);
/* Bounds of a free parameter; a positive lower bound means a log-scale search. Both ends must
 * make a physical arm (IDENT_EVALUE otherwise, with the model's reason). */
ident_status ident_fit_set_bounds(ident_fit *f, const char *name, double lower, double upper);

/* Search settings (defaults in brackets). The default number of starts is sized to find the
 * global optimum of problems like the committed fits: 8 per free parameter, at least 32, at
 * most 256 (IDENT_STARTS_AUTO), doubled while fewer than 3 of them reach the best minimum, up
 * to IDENT_STARTS_AUTO_MAX; 1 is a single local search from the initial values. No start lies
 * on a bound: an initial value there is moved 1% of the range inside. */
enum { IDENT_STARTS_AUTO = 0, IDENT_STARTS_AUTO_MAX = 256 };
ident_status ident_fit_set_algorithm(ident_fit *f, const char *name);   /* [bobyqa] */
ident_status ident_fit_set_starts(ident_fit *f, int starts);            /* [IDENT_STARTS_AUTO] */
ident_status ident_fit_set_seed(ident_fit *f, unsigned long seed);      /* [1] */
ident_status ident_fit_set_threads(ident_fit *f, int threads);          /* [0: one per core] */
ident_status ident_fit_set_maxeval(ident_fit *f, int maxeval);          /* per search [2000] */
ident_status ident_fit_set_loss(ident_fit *f, ident_loss loss, double scale);   /* [l2, 0.05] */
/* Cost of an unpaired peak, in squared weighted relative residual [NAN: that of a 100%
 * residual under the loss]. */
ident_status ident_fit_set_unpaired_cost(ident_fit *f, double cost);
/* Pairing that knows each test (configurations with an ident_test): a peak never pairs with a
 * mode its test's input and output do not reach at all (a zero modal residue, level -400 dB
 * in ident_test_levels), and pairing with a mode the test shows poorly costs more, continuously,
 * so that the objective has no jumps where a mode crosses a threshold: (d / 20)^2 for a mode d
 * dB below -visible_db [60] dB, (r / 0.05)^2 for a mode r (in ln f) outside the swept band or
 * inside an excluded range, in squared relative residual (20 dB below, or 5% outside, cost as
 * much as leaving the peak unpaired). A flexible mode inside the band and outside the excluded
 * ranges at -clear_db dB [20] or above that no peak took is missed (ident_fit_missed) and costs
 * missed_cost [0] times the test's mean squared peak weight, as an unpaired peak of that
 * weight would. visible_db < 0 turns it off (pairing by family only). IDENT_EVALUE for clear_db
 * > visible_db or a negative cost. */
ident_status ident_fit_set_visibility(ident_fit *f, double visible_db, double clear_db, double missed_cost);
/* Called after each finished start (under a lock, from any worker thread). */
ident_status ident_fit_set_progress(ident_fit *f, void (*progress)(void *ctx, int done, int total, double best),
                                    void *ctx);
/* Polled by the workers; a nonzero return stops every search, which then reports its best
 * point (ident_fit_summary's stopped). */
ident_status ident_fit_set_cancel(ident_fit *f, int (*cancel)(void *ctx), void *ctx);

/* The settings as they stand: algorithm name, starts (the number a run makes), seed, loss. */
const char *ident_fit_get_algorithm(const ident_fit *f);
int ident_fit_get_starts(const ident_fit *f);
unsigned long ident_fit_get_seed(const ident_fit *f);
ident_loss ident_fit_get_loss(const ident_fit *f, double *scale);
double ident_fit_get_visible_db(const ident_fit *f);   /* < 0: visibility off */
double ident_fit_get_clear_db(const ident_fit *f);

/* Algorithm i's name and a line of help (NULL past the last); whether a name is known. */
const char *ident_algorithm(int i, const char **help);
int ident_algorithm_known(const char *name);

/* Cost at free-parameter values (natural units, nfree) and, if grad is given, its gradient at
 * the current pairing from the analytic eigenvalue sensitivities (for tests and gradient
 * methods). IDENT_EVALUE when the values make no physical arm. */
ident_status ident_fit_cost(ident_fit *f, const double *values, double *cost, double *grad);

/* Run: the same settings and seed give the same answer whatever the threads. Before any
 * search, IDENT_EVALUE ("SOURCE:LINE: ...") for a peak that would be beyond IDENT_FREQ_MAX in
 * model units at the smallest omega the fit may try (its lower bound when omega is free);
 * ident_fit_evaluate and ident_fit_cost check the same. */
ident_status ident_fit_run(ident_fit *f);
/* No search: the results (residuals, statistics, diagnosis) at the initial values, as a run
 * would give them there (0 starts): to judge or predict with a calibration made elsewhere. */
ident_status ident_fit_evaluate(ident_fit *f);

/* ---------------------------------------------------------------- results */

/* A free parameter. */
typedef struct {
    const char *name;
    int index;           /* in the arm */
    double initial, lower, upper;
    int log_scale;
    double value;        /* at the optimum (initial before a run) */
    double se;           /* standard error, NAN when not determined */
    double rel_se;       /* se / |value| (NAN when not determined or value 0) */
    double ci_low, ci_high;   /* 95% interval: t-quantile at the residual degrees of freedom, on
                                 the search scale (log-symmetric for log-scale parameters), or
                                 the profile-likelihood bounds after ident_fit_profile; NAN when
                                 not determined */
    int profiled;        /* the interval is a profile-likelihood one */
    int ci_open;         /* bit 0: the lower end reached the lower bound, bit 1: the upper */
    int determined;      /* 1; 0 when the parameter does not enter the residuals or only a
                            combination with others is determined */
} ident_param;

/* A distinct minimum reached by the starts, best first. */
typedef struct {
    double cost, rms;
    int count;                     /* starts that ended in it */
    int first_start;               /* the lowest-cost start in it */
    double value[IDENT_MAX_FREE];  /* its parameters (natural units) */
    double likelihood_ratio;       /* L(this) / L(best) = (S_best / S)^(n/2) without sigma,
                                      exp(-(chi2 - chi2_best) / 2) with sigma; 1 for the best */
} ident_basin;

typedef struct {
    ident_summary before, after;   /* at the initial values and at the optimum */
    int evaluations;                /* model evaluations of the search (configurations x points) */
    int objective_calls;
    int starts;
    int unconverged;                /* starts that hit maxeval or failed */
    int stopped;                    /* cancelled: the best point found before */
    int nlopt_status;               /* of the best search (NLopt's nlopt_result) */
    int best_start;                 /* 0 = the initial point */
    int rank;                       /* determined directions (singular values above 1e-6 of the
                                       largest) */
    int dof;                        /* paired peaks - determined directions */
    int has_sigma;                  /* every paired peak has a sigma: chi-square statistics */
    double chi2, chi2_p;            /* with sigma: sum of squared weighted residuals and its
                                       p-value at dof (NAN without) */
    double scale;                   /* residual scale: RMS relative residual per degree of
                                       freedom without sigma (robust: from the MAD), the
                                       square root of chi2/dof with sigma */
    double t_quantile;              /* the t-quantile of the 95% intervals */
    int outliers, config_outliers;  /* peaks and configurations flagged */
    double aicc, bic;               /* information criteria of the fit (docs/cli.md, compare) */
    double chi2_inliers, chi2_inliers_p;   /* with sigma: chi2 over the peaks not flagged as
                                              outliers and its p-value at dof_inliers (NAN without) */
    int dof_inliers;                /* dof - outliers */
} ident_fit_summary;

int ident_fit_nfree(const ident_fit *f);
ident_status ident_fit_param(const ident_fit *f, int j, ident_param *out);
ident_status ident_fit_get_summary(const ident_fit *f, ident_fit_summary *out);
/* The arm at the optimum (at the initial values before a run); owned by the fit. */
const flex_arm *ident_fit_arm(const ident_fit *f);
/* Residuals per peak (ident_data_npeaks entries) before and after the fit; NULL before a run.
 * After the fit they carry standardized residuals and flags. */
const ident_residual *ident_fit_residuals(const ident_fit *f, int after);
/* Whether configuration c's residuals stand out together (a chi-square test of its
 * standardized residuals, Bonferroni over the configurations); 0 before a run. */
int ident_fit_config_flagged(const ident_fit *f, int c);
/* Correlations (nfree x nfree; NAN where not determined), singular values (nfree) of the
 * weighted sensitivity matrix d(residual)/d(ln p) and its right singular vectors (columns,
 * nfree x nfree). NULL before a run. */
const double *ident_fit_correlations(const ident_fit *f);
const double *ident_fit_singular_values(const ident_fit *f);
const double *ident_fit_singular_vectors(const ident_fit *f);
/* The distinct minima of the run. */
int ident_fit_nbasins(const ident_fit *f);
ident_status ident_fit_basin(const ident_fit *f, int i, ident_basin *out);

/* ---------------------------------------------------------------- diagnosis */

/* What the fit's result says about itself, as data; the caller words it. */
typedef enum {
    IDENT_DIAG_STOPPED,        /* cancelled: best point found before the stop */
    IDENT_DIAG_NLOPT,          /* the best search ended in an NLopt failure (value: status) */
    IDENT_DIAG_UNPAIRED,       /* count peaks could not be paired */
    IDENT_DIAG_NO_DOF,         /* no more paired peaks than determined directions */
    IDENT_DIAG_NOT_ENTER,      /* param[0] does not enter the residuals (zero sensitivity) */
    IDENT_DIAG_COMBINATION,    /* only a combination is determined: the data (hardly, value >
                                  1e-6) determine the direction vec (singular value ratio) */
    IDENT_DIAG_CORRELATED,     /* param[0] and param[1] correlate (value) beyond 0.95 */
    IDENT_DIAG_LARGE_SE,       /* param[0]'s relative standard error (value) is above 25% */
    IDENT_DIAG_AT_BOUND,       /* param[0] at its lower (count 0) or upper (count 1) bound */
    IDENT_DIAG_BASIN,          /* basin count (1-based) is not significantly worse: its
                                  likelihood ratio (value) is at least 0.05 */
    IDENT_DIAG_FEW_STARTS,     /* only count starts (fraction value) reached the best minimum */
    IDENT_DIAG_MISFIT,         /* with sigma: chi-square p-value (value) below 0.01 */
    IDENT_DIAG_OUTLIERS,       /* count peaks flagged as outliers */
    IDENT_DIAG_CONFIG_OUTLIERS /* count configurations whose residuals stand out */
} ident_diag_kind;

typedef struct {
    ident_diag_kind kind;
    int param[2];                  /* free-parameter numbers (0..nfree-1), -1 if none */
    int count;
    double value;
    double vec[IDENT_MAX_FREE];    /* a direction in ln-scaled parameters (COMBINATION) */
} ident_diag;

int ident_fit_ndiag(const ident_fit *f);
ident_status ident_fit_diag(const ident_fit *f, int i, ident_diag *out);

/* The verdict, one word for the whole result, the first that applies in this order. */
typedef enum {
    IDENT_VERDICT_UNDETERMINED,    /* parameters not determined (does not enter, combination) */
    IDENT_VERDICT_BASIN,           /* another minimum is as good */
    IDENT_VERDICT_MISFIT,          /* misfit beyond the noise (chi-square), or outliers */
    IDENT_VERDICT_GOOD             /* a good fit */
} ident_verdict;

ident_verdict ident_fit_verdict(const ident_fit *f);
/* One word per verdict: "good", "misfit", "another-minimum", "not-determined". */
const char *ident_verdict_name(ident_verdict v);

/* ---------------------------------------------------------------- what to trust */

/* Leave-one-configuration-out cross-validation: every fold refitted from the fit's initial
 * values with all its settings (fresh starts, never the full-data optimum), without its
 * configuration, which it then predicts. Needs a finished run. */
ident_status ident_fit_cv(ident_fit *f);

typedef struct {
    double rms;          /* RMS relative residual of the held-out peaks that paired (NAN if none) */
    int peaks, unpaired; /* held-out peaks, and how many of them no mode of the fold's model took */
    int failed;          /* the fold's fit failed */
    double value[IDENT_MAX_FREE];   /* the fold's parameters */
} ident_cv_fold;

typedef struct {
    int folds;
    double rms;                  /* over all held-out peaks, an unpaired one counting as a 100%
                                    residual (the honest figure) */
    double rms_paired;           /* over the held-out peaks that paired */
    int peaks, unpaired;
    double spread_min[IDENT_MAX_FREE], spread_max[IDENT_MAX_FREE], spread_sd[IDENT_MAX_FREE];
} ident_cv_summary;

ident_status ident_fit_cv_summary(const ident_fit *f, ident_cv_summary *out);
ident_status ident_fit_cv_fold(const ident_fit *f, int c, ident_cv_fold *out);
/* Held-out residuals (npeaks entries: each peak predicted by the fold that left its
 * configuration out); NULL before ident_fit_cv. */
const ident_residual *ident_fit_cv_residuals(const ident_fit *f);

/* Profile-likelihood 95% intervals: each parameter stepped away from the optimum, the others
 * refitted, to where the cost reaches S_min (1 + t^2 / dof) (S_min + t^2 with sigma); ends at
 * a bound are marked open. Replaces the intervals of ident_fit_param. */
ident_status ident_fit_profile(ident_fit *f);

/* Parametric bootstrap: n data sets made from the fitted model at the same configurations
 * with the estimated noise (sigma, or the residual scale), each refitted from the optimum;
 * replicates spread over the threads, seeded. */
ident_status ident_fit_bootstrap(ident_fit *f, int n);

typedef struct {
    int replicates, failed;
    double mean[IDENT_MAX_FREE], sd[IDENT_MAX_FREE];
    double q025[IDENT_MAX_FREE], q975[IDENT_MAX_FREE];
} ident_bootstrap_summary;

ident_status ident_fit_bootstrap_summary(const ident_fit *f, ident_bootstrap_summary *out);

/* Information criteria of a least-squares fit with n residuals (peaks not ignored, unpaired
 * ones at their penalty), cost S and p determined parameters: -2 ln L = n ln(S/n) without
 * sigma, S with it; AICc = -2 ln L + 2p + 2p(p+1)/(n-p-1), BIC = -2 ln L + p ln n (NAN when
 * n - p - 1 <= 0). */
void ident_information_criteria(int n, int p, double cost, int has_sigma, double *aicc, double *bic);

/* ---------------------------------------------------------------- sensitivities and design */

/* d ln f_m / d ln p_j of every mode m of the workspace's last evaluation (made with
 * FLEX_WANT_SHAPES) for the parameters index[nparam] of its arm: out[m + nmodes * j]; 0 for
 * rigid modes and for a parameter at 0. From the eigenvalue sensitivities. */
ident_status ident_log_sensitivities(flex_ws *ws, int nparam, const int *index, double *out, char *msg);

/* A D-optimal test design: from ncand candidate configurations (deg[ncand * njoints], locks
 * per candidate), choose count of them (distinct) that maximize the determinant of the
 * Fisher information of the free parameters, each candidate contributing every flexible mode
 * of `family` ('t', 'r' or 0 for both) with a relative frequency noise of noise_rel, at the
 * arm's current values. Greedy choice, then exchanges until none improves. chosen[count]
 * receives candidate indices. */
ident_status ident_design(const flex_arm *arm, int nfree, const int *index, int ncand, const double *deg,
                          const unsigned *locks, char family, double noise_rel, int count, int *chosen,
                          char *msg);
/* The same on `threads` worker threads (0: one per core; ident_design uses one); the choice
 * does not depend on them. */
ident_status ident_design_threads(const flex_arm *arm, int nfree, const int *index, int ncand, const double *deg,
                                  const unsigned *locks, char family, double noise_rel, int count, int threads,
                                  int *chosen, char *msg);
/* The predicted relative standard errors (rel_se[nfree], NAN where not determined),
 * correlations (corr[nfree * nfree]) and log10 of the information's determinant of a design
 * of n configurations. */
ident_status ident_design_predict(const flex_arm *arm, int nfree, const int *index, int n, const double *deg,
                                  const unsigned *locks, char family, double noise_rel, double *rel_se,
                                  double *corr, double *log10_det, char *msg);

/* ---------------------------------------------------------------- what a test shows */

/* The level of every mode of the workspace's last evaluation (made with FLEX_WANT_SHAPES) in
 * test t's response: |(c phi)(phi_in)| / lambda for a displacement output (without the 1 /
 * lambda for an acceleration), c the output row, phi the mass-normalized shape, in dB
 * relative to the strongest flexible mode inside the band (the strongest anywhere if none is);
 * -400 dB for rigid, unstable and unreachable modes. band[m]: 1 for a flexible mode inside
 * the band and outside the excluded ranges. factor converts model frequencies into t->unit
 * (ident_unit_factor). level_db and band have flex_nmodes entries. */
ident_status ident_test_levels(const flex_ws *ws, const ident_test *t, double factor, double *level_db,
                               unsigned char *band, char *msg);

/* A mode a test should have shown (level at least -clear_db) that no peak matched. */
typedef struct {
    int config;          /* configuration (the test) */
    int mode;            /* 1-based model mode */
    int label;           /* engineers' number within its family (T<label>, R<label>) */
    flex_family family;
    double freq;         /* in the test's unit */
    double level_db;     /* relative to the test's strongest mode */
} ident_missed;

/* The missed modes at the optimum (after a run or ident_fit_evaluate), by configuration then
 * frequency: their number, and the first max into out (may be NULL). */
int ident_fit_missed(const ident_fit *f, ident_missed *out, int max);

/* ---------------------------------------------------------------- measured sweeps and peaks */

/* A measured swept-sine response. */
typedef struct {
    int n;
    double *freq;        /* strictly increasing, > 0, in `unit` */
    double *mag;         /* linear magnitude >= 0 */
    double *phase;       /* degrees, or NULL */
    ident_unit unit;
    int from_complex;    /* 1: mag and phase were computed from measured Re and Im parts */
} ident_sweep;

/* n points (freq, mag, and phase when with_phase), zeroed; NULL on allocation failure. */
ident_sweep *ident_sweep_new(int n, int with_phase);
void ident_sweep_free(ident_sweep *s);

/* How a peak's frequency was estimated. */
typedef enum {
    IDENT_PEAK_PARABOLA = 0,   /* magnitude only: parabola in (ln f, dB), half-power damping */
    IDENT_PEAK_MODAL = 1,      /* local fit of one complex mode plus a residual */
    IDENT_PEAK_MODAL2 = 2      /* one of two close modes resolved by a two-mode local fit */
} ident_peak_method;

/* Flags of a found peak (ident_found_peak.flags, or-ed). */
enum {
    IDENT_PEAK_TWO_MODE = 1u,      /* resolved by a two-mode fit with a neighbour */
    IDENT_PEAK_REJECTED = 2u,      /* quality below the minimum (only with keep_rejected) */
    IDENT_PEAK_UNDERSAMPLED = 4u,  /* too few points across the peak for a modal fit: parabola */
    IDENT_PEAK_NO_FIT = 8u,        /* a modal fit was tried and found no resonance there */
    IDENT_PEAK_MERGED = 16u        /* two modes fit better but lie too close to resolve: sigma
                                    * spans both */
};

typedef struct {
    double freq;         /* the estimate: the modal fit's natural frequency where the sweep has a
                          * phase, else the top of a parabola in (ln f, dB); in the sweep's unit */
    double mag;          /* linear magnitude at the refined top */
    double prominence;   /* dB above the higher of the two saddles to higher ground */
    double zeta;         /* half-power damping estimate (f2 - f1) / (2 f), NAN if not bracketed */
    int index;           /* grid point of the maximum */
    /* since the modal estimator (ident_find_peaks: the magnitude-only method's sigma and quality,
     * zeta_fit NAN, method PARABOLA, flags 0) */
    double sigma;        /* standard uncertainty of freq, in the sweep's unit; NAN if unknown */
    double quality;      /* in [0, 1]: how much this looks like a resonance (docs/peaks.md) */
    double zeta_fit;     /* damping ratio of the modal fit; NAN for the magnitude-only method */
    ident_peak_method method;
    unsigned flags;      /* IDENT_PEAK_* */
} ident_found_peak;

/* Peaks with prominence >= min_prominence_db, ascending in frequency, into out[max]; their
 * number into *count. Noise makes local maxima of small prominence, which the threshold ignores.
 * The magnitude-only method of ident_estimate_peaks without sigma and quality, for any sweep. */
ident_status ident_find_peaks(const ident_sweep *s, double min_prominence_db, ident_found_peak *out,
                              int max, int *count);

/* A frequency range [lo, hi], in the sweep's unit. */
typedef struct {
    double lo, hi;
} ident_band;

/* Settings of the peak estimator; start from ident_peak_opts_default() and edit. */
typedef struct {
    double min_prominence_db;  /* candidates stand this far above their saddles [6 dB] */
    double band_lo, band_hi;   /* only points with band_lo <= f <= band_hi [0, INFINITY] */
    const ident_band *exclude; /* nexclude ranges whose points are ignored (not owned) [NULL] */
    int nexclude;
    double min_quality;        /* candidates of lower quality are dropped [0.5] */
    int keep_rejected;         /* 1: return them too, flagged IDENT_PEAK_REJECTED (they take room
                                * in the output) [0] */
    int use_phase;             /* 1: modal fits where the sweep has a phase that varies (either
                                * sign convention) [1]; 0: magnitude only */
    int two_mode;              /* 1: try a two-mode fit on every candidate [1] */
} ident_peak_opts;

ident_peak_opts ident_peak_opts_default(void);

/* The resonance peaks of a sweep, ascending in frequency, with sigma and quality, into out[max]
 * (at most max; *count says how many). Excluded ranges and the band cut the sweep into pieces
 * that are searched separately (a peak never reaches across an excluded range). Candidates are
 * the local maxima of prominence >= min_prominence_db; where the sweep has a phase each is
 * estimated by a local modal fit (one mode, and two modes where two explain the band
 * significantly better), else by the magnitude-only method. Never prints; no allocation that
 * grows with the number of candidates beyond O(n) work arrays. IDENT_EVALUE for bad settings or a
 * sweep that breaks its rules (frequencies positive and increasing, finite values). */
ident_status ident_estimate_peaks(const ident_sweep *s, const ident_peak_opts *o, ident_found_peak *out, int max,
                                  int *count);
/* The same, and the number of candidates of quality below min_quality into *rejected (may be
 * NULL), whether kept or dropped. */
ident_status ident_estimate_peaks_counted(const ident_sweep *s, const ident_peak_opts *o, ident_found_peak *out,
                                          int max, int *count, int *rejected);

/* ---------------------------------------------------------------- synthetic data */

/* Synthetic measured peaks with known truth, one configuration at a time: random angles (joint
 * 1 uniform in [-180, 180] deg, the others in [-150, 150] deg, truncated to 1e-4 deg), every
 * flexible mode of the families in `families` ("t", "r", "tr"), each frequency (model units)
 * times (1 + noise z), z a standard normal number (seeded, the same on every platform), sigma
 * noise times the value (0 without noise). noise from 0 to 0.1: a normal number's magnitude
 * stays below 8.6 here, so every frequency stays positive. */
typedef struct ident_sim_s ident_sim;

ident_sim *ident_sim_new(const flex_arm *arm, unsigned long long seed, double noise, const char *families,
                         unsigned locks);   /* NULL on a bad setting or allocation failure */
void ident_sim_free(ident_sim *s);
const char *ident_sim_errmsg(const ident_sim *s);
/* The next configuration: its angles (deg[njoints]) and its peaks (peaks[FLEX_MAX_COORDS],
 * *npeaks of them, in ascending frequency). IDENT_EMODEL with a message when the model fails. */
ident_status ident_sim_next(ident_sim *s, double *deg, ident_peak *peaks, int *npeaks);

/* The same at a given configuration (deg[njoints], lock bit set replacing the generator's). */
ident_status ident_sim_at(ident_sim *s, const double *deg, unsigned locks, ident_peak *peaks, int *npeaks);

/* Noise on a computed response, as a measurement adds it: magnitude times |1 + noise z|,
 * phase plus noise z radians (two normal numbers per point, seeded). */
void ident_sim_noise(int n, double *mag, double *phase_deg, double noise, unsigned long long seed);

/* ---------------------------------------------------------------- responses of the model */

/* Output row for `name` at the workspace's last evaluation: a coordinate (condensed ones
 * included) or a body motion BODY.t|r|x|y|z (displacement along the tangential, radial or a
 * base axis) or BODY.at|ar|ax|ay|az (accelerations, *accel = 1). IDENT_ENAME with a message
 * listing the valid names. */
ident_status ident_output_row(const flex_ws *ws, const char *name, double *row, int *accel, char *msg);

/* Response of output `name` to a torque on joint `joint` (1-based) at frequencies w[nw] (model
 * units) with modal damping zeta: linear magnitude and phase in degrees (wrapped to
 * (-180, 180]). The workspace must hold an evaluation with FLEX_WANT_SHAPES. IDENT_EVALUE with
 * a message for an output the input does not excite (decoupled families) or a frequency the
 * model refuses. */
ident_status ident_response(const flex_ws *ws, int joint, const char *name, double zeta, int nw,
                            const double *w, double *mag, double *phase_deg, char *msg);

/* Logarithmic grid of n >= 2 points from w0 to w1 (0 < w0 < w1). */
void ident_log_grid(double w0, double w1, int n, double *w);
/* Default band around the flexible modes of the last evaluation: a tenth of the lowest to twice
 * the highest (0.1 to 10 if there are none). */
void ident_default_band(const flex_ws *ws, double *w0, double *w1);

#ifdef __cplusplus
}
#endif

#endif
