/* fit_report.c: the text report of `flexid fit` (docs/cli.md): the verdict first, then the
 * residuals before and after with the engineers' mode labels, standardized residuals and
 * flags, per configuration, the goodness of fit, the parameters with standard errors, relative
 * errors and 95% intervals, correlations, singular values, the minima the starts found, the
 * search, the diagnosis in words, and when run the cross-validation and the bootstrap. */
#include "fit_report.h"

#include <math.h>
#include <nlopt.h>
#include <stdlib.h>
#include <string.h>

void fit_mode_label(const ident_residual *r, char buf[8])
{
    if (r->mode && r->label > 0 && r->label <= FLEX_MAX_COORDS)
        snprintf(buf, 8, "%c%d", r->family == FLEX_FAM_T ? 'T' : 'R', r->label % 1000);
    else snprintf(buf, 8, "-");
}

double fit_shown(double f, ident_unit from, const cli_model_opts *m, double omega)
{
    return from == m->unit ? f : f / ident_unit_factor(from, omega) * ident_unit_factor(m->unit, omega);
}

static const char *param_name(const ident_fit *f, int j)
{
    ident_param p;
    return ident_fit_param(f, j, &p) == IDENT_OK ? p.name : "?";
}

static void print_pct(FILE *fp, double v)
{
    if (isfinite(v)) fprintf(fp, " %8.2f%%", 100 * v);
    else fprintf(fp, " %9s", "n/a");
}

/* "+0.71 ln k -0.70 ln m": a direction in the scaled parameters */
static void print_combination(FILE *fp, const ident_fit *f, const double *v)
{
    for (int j = 0; j < ident_fit_nfree(f); j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        if (fabs(v[j]) > 0.1) fprintf(fp, " %+.2f %s%s", v[j], p.value > 0 ? "ln " : "", p.name);
    }
}

void fit_print_diag(FILE *fp, const ident_fit *f, const ident_diag *g)
{
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    switch (g->kind) {
    case IDENT_DIAG_STOPPED: fprintf(fp, "interrupted: these are the best parameters found before the stop"); break;
    case IDENT_DIAG_NLOPT:
        fprintf(fp, "the best search ended with NLopt's %s: the optimum may be imprecise",
                nlopt_result_to_string((nlopt_result)(int)g->value));
        break;
    case IDENT_DIAG_UNPAIRED:
        fprintf(fp, "%d peak%s could not be paired with a model mode (each costs its unpaired penalty)", g->count,
                g->count > 1 ? "s" : "");
        break;
    case IDENT_DIAG_NO_DOF:
        fprintf(fp, "no more paired peaks than determined parameters: the fit can match anything, no statistics");
        break;
    case IDENT_DIAG_NOT_ENTER:
        fprintf(fp, "%s does not enter the model's frequencies here (zero sensitivity): it is not determined at all",
                param_name(f, g->param[0]));
        break;
    case IDENT_DIAG_COMBINATION:
        fprintf(fp, "only a combination is determined: the data %s", g->value < 1e-6 ? "do not determine" : "hardly determine");
        print_combination(fp, f, g->vec);
        fprintf(fp, " (singular value ratio %.2g); frequencies fix ratios of stiffness to inertia, not both", g->value);
        break;
    case IDENT_DIAG_CORRELATED:
        fprintf(fp, "%s and %s are strongly correlated (%.3f): the data trade one against the other",
                param_name(f, g->param[0]), param_name(f, g->param[1]), g->value);
        break;
    case IDENT_DIAG_LARGE_SE:
        fprintf(fp, "%s has a relative standard error of %.0f%% (above 25%%): read its value as a rough one",
                param_name(f, g->param[0]), 100 * g->value);
        break;
    case IDENT_DIAG_AT_BOUND:
        fprintf(fp, "%s is at its %s bound %g: its value and error mean little", param_name(f, g->param[0]),
                g->count ? "upper" : "lower", g->value);
        break;
    case IDENT_DIAG_BASIN: {
        ident_basin b;
        ident_fit_basin(f, g->count - 1, &b);
        fprintf(fp, "minimum %d (RMS %.2f%%, reached by %d start%s) is not significantly worse: likelihood ratio %.2g "
                    "against the best (at least 0.05: the data cannot reject it)",
                g->count, 100 * b.rms, b.count, b.count > 1 ? "s" : "", g->value);
        break;
    }
    case IDENT_DIAG_FEW_STARTS:
        if (s.starts == 1) fprintf(fp, "a single local search: nothing checks that it found the global minimum");
        else
            fprintf(fp, "only %d of %d starts reached the best minimum: another one may hide in a smaller basin "
                        "(more --starts)", g->count, s.starts);
        break;
    case IDENT_DIAG_MISFIT:
        fprintf(fp, "misfit beyond the noise: chi-square %.4g at %d degrees of freedom, p = %.2g (below 0.01)", s.chi2,
                g->count, g->value);
        break;
    case IDENT_DIAG_OUTLIERS:
        fprintf(fp, "%d peak%s flagged as outlier%s (standardized residual beyond the test; see the flag column)",
                g->count, g->count > 1 ? "s" : "", g->count > 1 ? "s" : "");
        if (ident_fit_get_loss(f, NULL) == IDENT_LOSS_L2)   /* a few bad peaks drag an l2 fit, which flags good ones */
            fprintf(fp, "; the l2 loss lets outliers pull the fit: compare with --loss cauchy or --loss soft_l1");
        break;
    case IDENT_DIAG_CONFIG_OUTLIERS:
        fprintf(fp, "%d configuration%s whose residuals stand out together (see the per-configuration table)", g->count,
                g->count > 1 ? "s" : "");
        break;
    }
}

void fit_print_verdict(FILE *fp, const ident_fit *f)
{
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    fprintf(fp, "Verdict: ");
    switch (ident_fit_verdict(f)) {
    case IDENT_VERDICT_UNDETERMINED: {
        fprintf(fp, "parameters not determined -");
        int any = 0;
        for (int j = 0; j < ident_fit_nfree(f); j++) {
            ident_param p;
            ident_fit_param(f, j, &p);
            if (!p.determined) fprintf(fp, "%s %s", any++ ? "," : "", p.name);
        }
        if (!any) fprintf(fp, " no degrees of freedom left");
        fprintf(fp, " (see the warnings)\n");
        return;
    }
    case IDENT_VERDICT_BASIN:
        for (int i = 0; i < ident_fit_ndiag(f); i++) {
            ident_diag g;
            ident_fit_diag(f, i, &g);
            if (g.kind != IDENT_DIAG_BASIN) continue;
            ident_basin b;
            ident_fit_basin(f, g.count - 1, &b);
            fprintf(fp, "another minimum as good - minimum %d (RMS %.2f%%) has a likelihood ratio of %.2g against the "
                        "best (RMS %.2f%%); the data cannot tell them apart\n",
                    g.count, 100 * b.rms, g.value, 100 * s.after.rms);
            return;
        }
        break;
    case IDENT_VERDICT_MISFIT:
        if (s.outliers && s.has_sigma && s.dof_inliers > 0) {   /* say whether the rest fit */
            fprintf(fp, "misfit beyond the noise - %d outlier peak%s (listed below); without %s chi-square %.4g at %d "
                        "degrees of freedom (p = %.2g)%s", s.outliers, s.outliers > 1 ? "s" : "", s.outliers > 1 ? "them" : "it",
                    s.chi2_inliers, s.dof_inliers, s.chi2_inliers_p,
                    s.chi2_inliers_p < 0.01 ? ", a misfit beyond them too" : ", the rest at the level of the given sigma");
        } else {
            if (s.has_sigma && s.chi2_p < 0.01)
                fprintf(fp, "misfit beyond the noise - chi-square %.4g at %d degrees of freedom (p = %.2g)", s.chi2, s.dof, s.chi2_p);
            else fprintf(fp, "misfit beyond the noise -");
            if (s.outliers) fprintf(fp, " %d outlier peak%s", s.outliers, s.outliers > 1 ? "s" : "");
        }
        if (s.config_outliers) fprintf(fp, "%s %d configuration%s standing out", s.outliers ? "," : "", s.config_outliers,
                                       s.config_outliers > 1 ? "s" : "");
        fputc('\n', fp);
        return;
    case IDENT_VERDICT_GOOD:
        if (s.has_sigma)
            fprintf(fp, "good fit - RMS %.2f%%, chi-square %.4g at %d degrees of freedom (p = %.2g): residuals at the "
                        "level of the given sigma\n", 100 * s.after.rms, s.chi2, s.dof, s.chi2_p);
        else
            fprintf(fp, "good fit - RMS %.2f%%, residual scale %.2f%%, no outliers; no sigma given, so whether this is "
                        "the noise or model error the data cannot say\n", 100 * s.after.rms, 100 * s.scale);
        return;
    }
    fputc('\n', fp);
}

static void print_residual_table(FILE *fp, const ident_data *d, const ident_residual *res, const cli_model_opts *m,
                                 double omega, int after)
{
    int nj = ident_data_njoints(d);
    fprintf(fp, "%-12s", "config");
    for (int j = 0; j < nj; j++) fprintf(fp, " %7s%d", "theta", j + 1);
    fprintf(fp, "  fam  %10s %10s  mode  %9s%s\n", "measured", "predicted", "residual", after ? "       z  flag" : "");
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_data_config(d, c, &cf);
        for (int k = 0; k < cf.npeaks; k++) {
            const ident_peak *p = ident_data_peak(d, cf.peak[k]);
            const ident_residual *r = &res[cf.peak[k]];
            char label[8];
            fit_mode_label(r, label);
            fprintf(fp, "%-12s", cf.id);
            for (int j = 0; j < nj; j++) fprintf(fp, " %8.2f", cf.deg[j]);
            fprintf(fp, "  %-3c  %10.4f ", p->family ? p->family : '-', fit_shown(p->freq, p->unit, m, omega));
            if (p->family == 'x') fprintf(fp, "%10s  %4s  %9s", "-", "-", "ignored");
            else if (r->mode) fprintf(fp, "%10.4f  %4s  %+8.2f%%", fit_shown(r->predicted, p->unit, m, omega), label, 100 * r->rel);
            else fprintf(fp, "%10s  %4s  %9s", "-", "-", "unpaired");
            if (after) {
                if (isfinite(r->z)) fprintf(fp, "  %6.2f", r->z);
                else fprintf(fp, "  %6s", "");
                if (r->flags & IDENT_PEAK_OUTLIER) fprintf(fp, "  outlier");
            }
            fputc('\n', fp);
        }
    }
}

int fit_has_tests(const ident_data *d)
{
    for (int c = 0; c < ident_data_nconfigs(d); c++)
        if (ident_data_test(d, c)) return 1;
    return 0;
}

/* The modes each test should have shown clearly that no peak matched. */
void fit_print_missed(FILE *fp, const ident_fit *f, const ident_data *d, const cli_model_opts *m, double omega)
{
    if (!fit_has_tests(d)) return;
    int n = ident_fit_missed(f, NULL, 0);
    ident_missed *list = n ? malloc((size_t)n * sizeof *list) : NULL;
    if (n && !list) return;
    ident_fit_missed(f, list, n);
    fprintf(fp, "\nModes the tests show clearly (inside the band, at most %g dB below the test's strongest mode) that "
                "no peak matched: %d\n", ident_fit_get_clear_db(f), n);
    if (n) fprintf(fp, "%-12s %5s %5s %14s %9s\n", "test", "mode", "label", cli_unit_label(m), "level");
    for (int i = 0; i < n; i++) {
        ident_config cf;
        ident_data_config(d, list[i].config, &cf);
        const ident_test *t = ident_data_test(d, list[i].config);
        fprintf(fp, "%-12s %5d %4c%d %14.4f %6.1f dB\n", cf.id, list[i].mode, list[i].family == FLEX_FAM_T ? 'T' : 'R',
                list[i].label, fit_shown(list[i].freq, t ? t->unit : IDENT_UNIT_NORM, m, omega), list[i].level_db);
    }
    free(list);
}

double fit_config_rms(const ident_config *cf, const ident_residual *res, int *paired)
{
    double s = 0;
    *paired = 0;
    for (int k = 0; k < cf->npeaks; k++)
        if (res[cf->peak[k]].mode) { s += res[cf->peak[k]].rel * res[cf->peak[k]].rel; (*paired)++; }
    return *paired ? sqrt(s / *paired) : NAN;
}

void fit_print_summary(FILE *fp, const char *what, const ident_summary *s)
{
    fprintf(fp, "%s: RMS relative residual ", what);
    if (isfinite(s->rms)) fprintf(fp, "%.2f%%", 100 * s->rms);
    else fprintf(fp, "n/a");
    fprintf(fp, " over %d paired peaks; %d unpaired", s->paired, s->unpaired);
    if (s->ignored) fprintf(fp, "; %d ignored", s->ignored);
    fprintf(fp, "; cost %.6g\n", s->cost);
}

const char *fit_peak_flag(const ident_residual *r)
{
    return r->flags & IDENT_PEAK_IGNORED ? "ignored" : r->flags & IDENT_PEAK_UNPAIRED ? "unpaired"
           : r->flags & IDENT_PEAK_OUTLIER ? "outlier" : "";
}

const char *fit_interval_kind(const ident_fit *f)
{
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    int profiled = 0;
    for (int j = 0; j < ident_fit_nfree(f); j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        profiled |= p.profiled;
    }
    return profiled ? "profile likelihood"
           : s.has_sigma ? "normal quantile, sigma taken as known" : "t-quantile at the residual degrees of freedom";
}

void fit_format_interval(const ident_param *p, char *buf, size_t len)
{
    if (isfinite(p->ci_low) && isfinite(p->ci_high))
        snprintf(buf, len, "%s%.4g, %.4g%s", p->ci_open & 1 ? "(" : "[", p->ci_low, p->ci_high, p->ci_open & 2 ? ")" : "]");
    else snprintf(buf, len, "-");
}

const char *fit_likelihood_formula(const ident_fit *f)
{
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    return s.has_sigma ? "exp(-(chi2 - chi2_best) / 2)" : "(S_best / S)^(n/2), n the peaks taking part";
}

void fit_print_goodness(FILE *fp, const ident_fit *f)
{
    ident_fit_summary sum, *s = &sum;
    ident_fit_get_summary(f, s);
    double scale;
    ident_loss loss = ident_fit_get_loss(f, &scale);
    if (s->has_sigma && s->dof > 0)
        fprintf(fp, "chi-square %.4g at %d degrees of freedom: chi2/dof %.3g, p = %.3g (the chance of a worse fit from "
                    "noise of the given sigma alone)\n", s->chi2, s->dof, s->chi2 / s->dof, s->chi2_p);
    else if (s->dof > 0)
        fprintf(fp, "residual scale %.3g%% (relative, per degree of freedom, %d of them%s); no sigma given: the "
                    "standardized residuals z are in units of this scale\n",
                100 * s->scale, s->dof, loss == IDENT_LOSS_L2 ? "" : "; robust, from the median absolute residual");
    else fprintf(fp, "no degrees of freedom left\n");
    if (loss != IDENT_LOSS_L2) fprintf(fp, "loss %s, scale %g (relative residual)\n", ident_loss_name(loss), scale);
    fprintf(fp, "outlier test: |z| beyond the two-sided %s quantile at 5%% over all %d paired peaks (Bonferroni): %d "
                "flagged\n", s->has_sigma ? "normal" : "t", s->after.paired, s->outliers);
}

static void print_parameters(FILE *fp, const ident_fit *f, const ident_fit_summary *s)
{
    int nf = ident_fit_nfree(f), open = 0;
    (void)s;
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        open |= p.ci_open;
    }
    fprintf(fp, "\nParameters (95%% intervals: %s)\n", fit_interval_kind(f));
    fprintf(fp, "%-8s %14s %12s %8s %27s %12s %12s %12s\n", "name", "value", "stderr", "rel_se", "95% interval", "initial",
            "lower", "upper");
    for (int j = 0; j < nf; j++) {
        ident_param p;
        ident_fit_param(f, j, &p);
        fprintf(fp, "%-8s %14.8g ", p.name, p.value);
        if (isfinite(p.se) && isfinite(p.rel_se)) fprintf(fp, "%12.4g %7.1f%% ", p.se, 100 * p.rel_se);
        else if (isfinite(p.se)) fprintf(fp, "%12.4g %8s ", p.se, "-");   /* at value 0: no relative error */
        else fprintf(fp, "%12s %8s ", "undetermined", "-");
        char iv[64];
        fit_format_interval(&p, iv, sizeof iv);
        fprintf(fp, "%27s", iv);
        fprintf(fp, " %12.6g %12.6g %12.6g\n", p.initial, p.lower, p.upper);
    }
    if (open) fprintf(fp, "an end written ( or ) reached the bound before the cost rose far enough: the data do not close it\n");
}

static void print_basins(FILE *fp, const ident_fit *f, const ident_fit_summary *s)
{
    int nb = ident_fit_nbasins(f), nf = ident_fit_nfree(f);
    fprintf(fp, "\nMinima found by the %d starts (one minimum: parameters within 0.1%% of their range, likelihoods within 1%%)\n",
            s->starts);
    fprintf(fp, "%3s %6s %12s %9s %11s", "min", "starts", "cost", "RMS", "likelihood");
    for (int j = 0; j < nf; j++) fprintf(fp, " %12s", param_name(f, j));
    fputc('\n', fp);
    for (int b = 0; b < nb && b < 8; b++) {
        ident_basin bs;
        ident_fit_basin(f, b, &bs);
        fprintf(fp, "%3d %6d %12.6g", b + 1, bs.count, bs.cost);
        print_pct(fp, bs.rms);
        fprintf(fp, " %11.3g", bs.likelihood_ratio);
        for (int j = 0; j < nf; j++) fprintf(fp, " %12.6g", bs.value[j]);
        fputc('\n', fp);
    }
    if (nb > 8) fprintf(fp, "(and %d more, each worse)\n", nb - 8);
    fprintf(fp, "likelihood ratio = L(minimum) / L(best) = %s\n", fit_likelihood_formula(f));
    if (s->unconverged) fprintf(fp, "%d start%s ended without converging (maxeval reached or the model failed): not counted\n",
                                s->unconverged, s->unconverged > 1 ? "s" : "");
}

static void print_cv(FILE *fp, const ident_fit *f, const ident_data *d)
{
    ident_cv_summary cv;
    if (ident_fit_cv_summary(f, &cv) != IDENT_OK) return;
    const ident_residual *in_fit = ident_fit_residuals(f, 1);
    fprintf(fp, "\nLeave-one-configuration-out (each fold refitted from the initial values, fresh starts, without it; "
                "then it is predicted)\n%-12s %5s %12s %12s %9s\n", "config", "peaks", "in fit", "left out", "unpaired");
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_cv_fold fold;
        ident_data_config(d, c, &cf);
        ident_fit_cv_fold(f, c, &fold);
        int p0;
        fprintf(fp, "%-12s %5d", cf.id, fold.peaks);
        print_pct(fp, fit_config_rms(&cf, in_fit, &p0));
        print_pct(fp, fold.rms);
        if (fold.failed) fprintf(fp, " %9s\n", "failed");
        else fprintf(fp, " %9d\n", fold.unpaired);
    }
    fprintf(fp, "prediction RMS over all %d left-out peaks, an unpaired one counting as a 100%% residual:", cv.peaks);
    print_pct(fp, cv.rms);
    fprintf(fp, "\n(over the %d that paired:", cv.peaks - cv.unpaired);
    print_pct(fp, cv.rms_paired);
    fprintf(fp, ")\nparameters across the folds:");
    for (int j = 0; j < ident_fit_nfree(f); j++)
        fprintf(fp, "%s %s %.4g to %.4g (sd %.3g)", j ? ";" : "", param_name(f, j), cv.spread_min[j], cv.spread_max[j],
                cv.spread_sd[j]);
    fputc('\n', fp);
}

static void print_bootstrap(FILE *fp, const ident_fit *f)
{
    ident_bootstrap_summary b;
    if (ident_fit_bootstrap_summary(f, &b) != IDENT_OK) return;
    fprintf(fp, "\nParametric bootstrap (%d data sets from the fitted model with the estimated noise, each refitted; "
                "%d failed)\n%-8s %14s %12s %27s\n", b.replicates, b.failed, "name", "mean", "sd", "2.5% to 97.5%");
    for (int j = 0; j < ident_fit_nfree(f); j++) {
        char iv[64];
        snprintf(iv, sizeof iv, "%.4g to %.4g", b.q025[j], b.q975[j]);
        fprintf(fp, "%-8s %14.6g %12.4g %27s\n", param_name(f, j), b.mean[j], b.sd[j], iv);
    }
}

void fit_print_report(FILE *fp, const ident_fit *f, const ident_data *d, const cli_model_opts *m)
{
    ident_fit_summary s;
    ident_fit_get_summary(f, &s);
    int nf = ident_fit_nfree(f);
    double omega = flex_arm_omega(ident_fit_arm(f)), scale;
    ident_loss loss = ident_fit_get_loss(f, &scale);
    const ident_residual *before = ident_fit_residuals(f, 0), *after = ident_fit_residuals(f, 1);
    fprintf(fp, "flexid fit: %s (%d configurations, %d peaks, frequencies in %s)\n", ident_data_source(d),
            ident_data_nconfigs(d), ident_data_npeaks(d), ident_unit_name(m->unit));
    fit_print_verdict(fp, f);
    fprintf(fp, "free:");
    for (int j = 0; j < nf; j++) fprintf(fp, " %s", param_name(f, j));
    if (s.starts > 0)
        fprintf(fp, "; algorithm %s, %d start%s, seed %lu; loss %s\n\n", ident_fit_get_algorithm(f), s.starts,
                s.starts > 1 ? "s" : "", ident_fit_get_seed(f), ident_loss_name(loss));
    else fprintf(fp, "; evaluated at the given values, no search; loss %s\n\n", ident_loss_name(loss));
    if (fit_has_tests(d))
        fprintf(fp, "pairing: a peak pairs only with a mode its test shows (inside the swept band, outside the excluded "
                    "ranges, at most %g dB below the test's strongest mode)\n\n", ident_fit_get_visible_db(f));
    if (s.starts > 0) {   /* --evaluate has one set of values: no before/after */
        fprintf(fp, "Before (initial parameters)\n");
        print_residual_table(fp, d, before, m, omega, 0);
        fit_print_summary(fp, "before", &s.before);
        fprintf(fp, "\nAfter (fitted parameters)\n");
    } else fprintf(fp, "At the given parameters\n");
    print_residual_table(fp, d, after, m, omega, 1);
    fit_print_summary(fp, s.starts > 0 ? "after" : "at the given values", &s.after);

    fprintf(fp, "\nPer configuration (RMS relative residual of the paired peaks)\n%-12s %5s %6s %9s %6s %9s\n",
            "config", "peaks", "paired", "before", "paired", "after");
    for (int c = 0; c < ident_data_nconfigs(d); c++) {
        ident_config cf;
        ident_data_config(d, c, &cf);
        int p0, p1;
        double b = fit_config_rms(&cf, before, &p0), a = fit_config_rms(&cf, after, &p1);
        fprintf(fp, "%-12s %5d %6d", cf.id, cf.npeaks, p0);
        print_pct(fp, b);
        fprintf(fp, " %6d", p1);
        print_pct(fp, a);
        fprintf(fp, "%s\n", ident_fit_config_flagged(f, c) ? "  stands out" : "");
    }
    fit_print_missed(fp, f, d, m, omega);
    fprintf(fp, "\nGoodness of fit\n");
    fit_print_goodness(fp, f);
    print_parameters(fp, f, &s);
    const double *corr = ident_fit_correlations(f), *sv = ident_fit_singular_values(f);
    fprintf(fp, "\nCorrelations (of the determined parameters)\n%-8s", "");
    for (int j = 0; j < nf; j++) fprintf(fp, " %7s", param_name(f, j));
    fputc('\n', fp);
    for (int i = 0; i < nf; i++) {
        fprintf(fp, "%-8s", param_name(f, i));
        for (int j = 0; j < nf; j++) {
            double c = corr[i + nf * j];
            if (isfinite(c)) fprintf(fp, " %7.3f", c);
            else fprintf(fp, " %7s", "-");
        }
        fputc('\n', fp);
    }
    fprintf(fp, "\nSingular values of the weighted sensitivity matrix d(residual)/d(ln p):");
    for (int j = 0; j < nf; j++) fprintf(fp, " %.4g", sv[j]);
    if (sv[nf - 1] > 0) fprintf(fp, "  (condition number %.3g)", sv[0] / sv[nf - 1]);
    fprintf(fp, "\n");
    if (s.starts > 0) {
        print_basins(fp, f, &s);
        fprintf(fp, "\nSearch: %d model evaluations in %d objective calls; best from start %d (%s), NLopt: %s\n",
                s.evaluations, s.objective_calls, s.best_start + 1, s.best_start ? "Halton point" : "initial point",
                nlopt_result_to_string((nlopt_result)s.nlopt_status));
    } else {
        fprintf(fp, "\nNo search (--evaluate): everything above is at the given parameter values\n");
    }
    fprintf(fp, "\nWarnings\n");
    int nd = ident_fit_ndiag(f);
    for (int i = 0; i < nd; i++) {
        ident_diag g;
        ident_fit_diag(f, i, &g);
        fprintf(fp, "- ");
        fit_print_diag(fp, f, &g);
        fputc('\n', fp);
    }
    if (!nd) fprintf(fp, "- none\n");
    print_bootstrap(fp, f);
    print_cv(fp, f, d);
}
