/* cmd_peaks.c: `flexid peaks`: resonance peaks of a measured sweep (docs/cli.md), printed as
 * measured-peaks rows, so that `flexid peaks sweep.csv ... | flexid fit -` calibrates the arm. */
#include "cli.h"
#include "commands.h"

#include <math.h>
#include <string.h>

static const char peaks_usage[] =
    "usage: flexid peaks SWEEP.csv [--arm FILE] [--config ID] [--at TH1,TH2,TH3] [--lock J,...]\n"
    "                   [--family t|r] [--unit norm|Hz|rad/s] [--prominence DB] [--min-quality Q]\n"
    "\n"
    "Finds the resonance peaks of a swept-sine response (CSV freq,magnitude[,phase_deg], linear\n"
    "magnitude, increasing frequency; `-` = stdin). Candidates are local maxima standing at\n"
    "least DB (default 6) above the higher of their two saddles (topographic prominence, so noise\n"
    "ripples do not count). With a phase, each is estimated by a local fit of one complex mode\n"
    "plus residual terms (two modes where two explain the band significantly better); without,\n"
    "by a parabola in (log f, dB) through the top and the half-power width. Each peak gets a\n"
    "standard uncertainty sigma and a quality in [0, 1]; candidates below Q (default 0.5:\n"
    "shoulders next to antiresonances, poor fits) are not printed (a note on stderr counts\n"
    "them). Prints them in the measured-peaks format of `flexid fit`:\n"
    "  config,theta1_deg..,family,freq,sigma,lock,unit,test,input,output,zeta,prominence_db,quality\n"
    "(freq and sigma in the sweep's unit, --unit, default norm; test, input, output empty; zeta\n"
    "from the modal fit, else half-power). Defaults: --config sweep, angles 0. The method, the\n"
    "quality and the measured bias: docs/peaks.md.\n";

enum { OPT_CONFIG = 2500, OPT_FAMILY, OPT_PROMINENCE, OPT_MIN_QUALITY };
enum { MAX_FOUND = 1000 };

typedef struct {
    const char *config, *family;
    double prominence, min_quality;
} peaks_args;

static int peaks_option(void *ctx, int id, const char *arg)
{
    peaks_args *a = ctx;
    switch (id) {
    case OPT_CONFIG:
        if (!*arg || strlen(arg) > 60 || strpbrk(arg, ",\"\n\r"))
            return cli_error("--config \"%s\": up to 60 characters, no comma, quote or newline", arg);
        a->config = arg;
        return 0;
    case OPT_FAMILY:
        if (strcmp(arg, "t") && strcmp(arg, "r")) return cli_error("--family %s: t or r", arg);
        a->family = arg;
        return 0;
    case OPT_PROMINENCE:
        if (fio_parse_double(arg, &a->prominence) || !(a->prominence > 0))
            return cli_error("--prominence %s: a positive number of dB", arg);
        return 0;
    case OPT_MIN_QUALITY:
        if (fio_parse_double(arg, &a->min_quality) || !(a->min_quality >= 0 && a->min_quality <= 1))
            return cli_error("--min-quality %s: a number from 0 to 1", arg);
        return 0;
    }
    return EXIT_USAGE;
}

int cmd_peaks(int argc, char **argv)
{
    static const struct option options[] = {
        { "config", required_argument, NULL, OPT_CONFIG }, { "family", required_argument, NULL, OPT_FAMILY },
        { "prominence", required_argument, NULL, OPT_PROMINENCE },
        { "min-quality", required_argument, NULL, OPT_MIN_QUALITY },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "peaks", peaks_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT, options,
                                     peaks_option, 1, 1 };
    cli_model_opts o;
    ident_peak_opts po = ident_peak_opts_default();
    peaks_args pa = { "sweep", "", po.min_prominence_db, po.min_quality };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &pa, &first);
    if (pr >= 0) return pr;
    const char *config = pa.config, *family = pa.family;
    double prominence = pa.prominence;
    char err[FIO_ERRLEN];
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_USAGE, nj = flex_arm_njoints(arm);
    double deg[FLEX_MAX_JOINTS] = { 0 };
    unsigned locks = 0;
    ident_sweep *s = NULL;
    static ident_found_peak found[MAX_FOUND];
    if (o.at && cli_parse_angles(o.at, nj, deg, err, sizeof err)) { cli_error("--at %s", err); goto done; }
    if (o.lock && fio_parse_locks(o.lock, nj, &locks, err, sizeof err)) { cli_error("--lock %s", err); goto done; }
    const char *path = argv[first];
    if (fio_read_sweep(path, o.unit, &s, err)) { cli_error("%s", err); goto done; }
    int n = 0, rejected = 0;
    po.min_prominence_db = prominence;
    po.min_quality = pa.min_quality;
    if (ident_estimate_peaks_counted(s, &po, found, MAX_FOUND, &n, &rejected)) {
        rc = cli_fail(EXIT_COMPUTE, "peak finding failed");
        goto done;
    }
    const char *shown = strcmp(path, "-") ? path : "<stdin>";
    if (n + rejected == 0)
        fprintf(stderr, "flexid: %s: no peak stands %g dB above its surroundings\n", shown, prominence);
    if (rejected)
        fprintf(stderr, "flexid: %s: %d candidate%s of quality below %g not printed (shoulders, poor fits)\n", shown,
                rejected, rejected > 1 ? "s" : "", pa.min_quality);
    printf("config");
    fio_angle_header(stdout, nj);
    printf(",family,freq,sigma,lock,unit,test,input,output,zeta,prominence_db,quality\n");
    char lockcol[3 * FLEX_MAX_JOINTS + 1];
    fio_format_locks(locks, nj, lockcol, sizeof lockcol);
    for (int i = 0; i < n; i++) {
        const ident_found_peak *p = &found[i];
        double zeta = isfinite(p->zeta_fit) ? p->zeta_fit : p->zeta;
        printf("%s", config);
        for (int j = 0; j < nj; j++) printf(",%.10g", deg[j]);
        printf(",%s,%.8g,", family, p->freq);
        if (isfinite(p->sigma)) printf("%.3g", p->sigma);
        printf(",%s,%s,,,,", lockcol, ident_unit_name(s->unit));
        if (isfinite(zeta)) printf("%.4g", zeta);
        printf(",%.3g,%.3f\n", p->prominence, p->quality);
    }
    rc = fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the output failed");
done:
    ident_sweep_free(s);
    flex_arm_free(arm);
    return rc;
}
