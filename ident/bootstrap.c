/* bootstrap.c: the parametric bootstrap of a fit: data sets made from the fitted model at the
 * same configurations (each paired peak at its predicted frequency, times 1 + s z with s its
 * relative uncertainty sigma/freq, or the fit's residual scale without sigma, z normal and
 * seeded per replicate), each refitted from the optimum. The spread of the refitted values is
 * what the noise alone does to the parameters, nonlinearity and bounds included. Replicates
 * run in worker threads, one replicate per worker at a time, so the result does not depend on
 * their number. */
#include "ident_impl.h"
#include "rng.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { BOOT_STARTS = 4 };

typedef struct {
    const ident_fit *f;
    int n, next;
    pthread_mutex_t lock;
    double *value;                 /* n x IDENT_MAX_FREE */
    char *failed;
} boot_job;

/* Replicate b's data: the fitted predictions with noise. NULL on allocation failure. */
static ident_data *replicate_data(const ident_fit *f, int b)
{
    const ident_data *d = f->d;
    ident_data *r = ident_data_new(d->njoints);
    uint64_t state = (uint64_t)f->o.seed * 0x9E3779B97F4A7C15ULL + (uint64_t)(unsigned)b;
    for (int c = 0; r && c < d->nconfigs; c++) {
        const data_config *dc = &d->configs[c];
        int ci;
        if (ident_data_copy_config(r, d, c, &ci)) goto fail;
        for (int k = 0; k < dc->npeaks; k++) {
            int pk = dc->peak[k];
            const ident_residual *res = &f->after[pk];
            ident_peak p = d->peaks[pk].p;
            if (p.family == 'x' || !res->mode) continue;   /* only what the model explains */
            double s = f->sum.has_sigma ? p.sigma / p.freq : f->sum.scale;
            p.freq = res->predicted * (1 + s * ident_rng_normal(&state));
            if (!(p.freq > 0)) p.freq = res->predicted;   /* a 100% draw: keep the value positive */
            if (p.sigma > 0 && p.sigma < 1e-10 * p.freq) p.sigma = 1e-10 * p.freq;
            if (ident_data_add_peak(r, ci, &p)) goto fail;
        }
    }
    return r;
fail:
    ident_data_free(r);
    return NULL;
}

static void *boot_worker(void *arg)
{
    boot_job *job = arg;
    const ident_fit *f = job->f;
    for (;;) {
        pthread_mutex_lock(&job->lock);
        int b = job->next < job->n ? job->next++ : -1;
        pthread_mutex_unlock(&job->lock);
        if (b < 0) break;
        if (f->o.cancel && f->o.cancel(f->o.cancel_ctx)) { job->failed[b] = 1; continue; }
        ident_data *d = replicate_data(f, b);
        ident_fit *g = d ? ident_fit_new(f->arm, d) : NULL;   /* from the optimum */
        int ok = g != NULL;
        if (ok) {
            g->o = f->o;
            memcpy(g->initial, f->value, sizeof g->initial);
            g->o.starts = BOOT_STARTS;
            g->o.threads = 1;
            g->o.seed = f->o.seed + (unsigned long)b;
            g->o.progress = NULL;
            ok = ident_fit_run(g) == IDENT_OK;
        }
        if (ok) memcpy(&job->value[IDENT_MAX_FREE * b], g->value, sizeof g->value);
        job->failed[b] = !ok;
        ident_fit_free(g);
        ident_data_free(d);
    }
    return NULL;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The p-quantile of sorted v[n] (linear between order statistics). */
static double quantile(const double *v, int n, double p)
{
    double h = (n - 1) * p;
    int i = (int)floor(h);
    return i + 1 < n ? v[i] + (h - i) * (v[i + 1] - v[i]) : v[n - 1];
}

ident_status ident_fit_bootstrap(ident_fit *f, int n)
{
    if (!f) return IDENT_EINVAL;
    f->errmsg[0] = '\0';
    if (!f->have_result) return ident_fail(f->errmsg, IDENT_ESTATE, "the bootstrap needs a finished fit");
    if (n < 2 || n > 100000) return ident_fail(f->errmsg, IDENT_EVALUE, "bootstrap replicates %d: from 2 to 100000", n);
    if (!f->sum.has_sigma && !(f->sum.scale > 0))
        return ident_fail(f->errmsg, IDENT_EVALUE, "no residual scale to simulate the noise with (no degrees of freedom)");
    boot_job job = { .f = f, .n = n };
    job.value = malloc((size_t)n * IDENT_MAX_FREE * sizeof *job.value);
    job.failed = calloc((size_t)n, 1);
    double *col = malloc((size_t)n * sizeof *col);
    if (!job.value || !job.failed || !col) {
        free(job.value); free(job.failed); free(col);
        return ident_fail(f->errmsg, IDENT_ENOMEM, "out of memory");
    }
    pthread_mutex_init(&job.lock, NULL);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int nt = f->o.threads > 0 ? f->o.threads : (int)(cores > 0 ? cores : 1);
    if (nt > n) nt = n;
    if (nt > 64) nt = 64;
    if (ident_algorithm_global(f->o.algo)) nt = 1;   /* NLopt's random state is shared: one thread */
    pthread_t tid[64];
    int started = 0;
    for (int t = 1; t < nt; t++)
        if (pthread_create(&tid[t], NULL, boot_worker, &job) == 0) started = t;
        else break;
    boot_worker(&job);
    for (int t = 1; t <= started; t++) pthread_join(tid[t], NULL);
    pthread_mutex_destroy(&job.lock);
    ident_bootstrap_summary *bs = &f->boot;
    memset(bs, 0, sizeof *bs);
    bs->replicates = n;
    for (int b = 0; b < n; b++) bs->failed += job.failed[b];
    for (int j = 0; j < f->o.nfree; j++) {
        int m = 0;
        double s1 = 0, s2 = 0;
        for (int b = 0; b < n; b++)
            if (!job.failed[b]) {
                double v = job.value[IDENT_MAX_FREE * b + j];
                col[m++] = v;
                s1 += v;
                s2 += v * v;
            }
        qsort(col, (size_t)m, sizeof *col, cmp_double);
        bs->mean[j] = m ? s1 / m : NAN;
        bs->sd[j] = m > 1 ? sqrt(fmax(0, (s2 - s1 * s1 / m) / (m - 1))) : NAN;
        bs->q025[j] = m ? quantile(col, m, 0.025) : NAN;
        bs->q975[j] = m ? quantile(col, m, 0.975) : NAN;
    }
    free(job.value);
    free(job.failed);
    free(col);
    f->have_boot = 1;
    return IDENT_OK;
}

ident_status ident_fit_bootstrap_summary(const ident_fit *f, ident_bootstrap_summary *out)
{
    if (!f || !out) return IDENT_EINVAL;
    if (!f->have_boot) return IDENT_ESTATE;
    *out = f->boot;
    return IDENT_OK;
}
