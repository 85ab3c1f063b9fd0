/* cmd_peaks.c: `flexid peaks`: resonance peaks of a measured sweep (interface.md), printed as
 * measured-peaks rows, so that `flexid peaks sweep.csv ... | flexid fit -` calibrates the arm. */
#include "cli.h"
#include "commands.h"
#include "sweep.h"

#include <getopt.h>
#include <math.h>
#include <string.h>

static const char peaks_usage[] =
    "usage: flexid peaks SWEEP.csv [--arm FILE] [--config ID] [--at TH1,TH2,TH3] [--lock J,...]\n"
    "                   [--family t|r] [--prominence DB]\n"
    "\n"
    "Finds the resonance peaks of a swept-sine response (CSV freq,magnitude[,phase_deg], linear\n"
    "magnitude, increasing frequency; `-` = stdin): local maxima standing at least DB (default\n"
    "6) above the higher of their two saddles (topographic prominence, so noise ripples do not\n"
    "count), refined between grid points by a parabola in (log f, dB), with a half-power damping\n"
    "estimate. Prints them in the measured-peaks format of `flexid fit` (config, the angles of\n"
    "--at, family, freq in the sweep's own unit, empty sigma, lock) with the extra columns zeta and\n"
    "prominence_db. Defaults: --config sweep, angles 0.\n";

enum { OPT_CONFIG = 2500, OPT_FAMILY, OPT_PROMINENCE };
enum { MAX_FOUND = 1000 };

int cmd_peaks(int argc, char **argv)
{
    static const struct option longopts[] = {
        CLI_MODEL_LONGOPTS,
        { "config", required_argument, NULL, OPT_CONFIG }, { "family", required_argument, NULL, OPT_FAMILY },
        { "prominence", required_argument, NULL, OPT_PROMINENCE },
        { NULL, 0, NULL, 0 }
    };
    cli_model_opts o;
    cli_model_opts_init(&o);
    const char *config = "sweep", *family = "";
    double prominence = 6;
    int c;
    char err[1024];
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
        switch (c) {
        case OPT_HELP: fputs(peaks_usage, stdout); return EXIT_OK;
        case OPT_CONFIG:
            if (!*optarg || strlen(optarg) > 60 || strpbrk(optarg, ",\"\n\r"))
                return cli_error("--config \"%s\": up to 60 characters, no comma, quote or newline", optarg);
            config = optarg;
            break;
        case OPT_FAMILY:
            if (strcmp(optarg, "t") && strcmp(optarg, "r")) return cli_error("--family %s: t or r", optarg);
            family = optarg;
            break;
        case OPT_PROMINENCE:
            if (cli_parse_double(optarg, &prominence) || !(prominence > 0)) return cli_error("--prominence %s: a positive number of dB", optarg);
            break;
        default: {
            int took = cli_model_option(&o, c, optarg);
            if (took < 0) return EXIT_USAGE;
            if (!took || c == OPT_CONFIGS || c == OPT_FORMAT || c == OPT_UNIT) {
                return cli_bad_option("peaks", argv, peaks_usage);
            }
        }
        }
    }
    if (optind != argc - 1) return cli_error("peaks: give one SWEEP.csv (see flexid peaks --help)");
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_USAGE, nj = flex_arm_njoints(arm);
    double deg[FLEX_MAX_JOINTS] = { 0 };
    unsigned locks = 0;
    ident_sweep *s = NULL;
    static ident_found_peak found[MAX_FOUND];
    if (o.at && cli_parse_angles(o.at, nj, deg, err, sizeof err)) { cli_error("--at %s", err); goto done; }
    if (o.lock && cli_parse_locks(o.lock, nj, &locks, err, sizeof err)) { cli_error("--lock %s", err); goto done; }
    if (!(s = ident_sweep_read(argv[optind], 1, err, sizeof err))) { cli_error("%s", err); goto done; }
    int n = ident_find_peaks(s, prominence, found, MAX_FOUND);
    if (n < 0) { rc = EXIT_COMPUTE; cli_error("out of memory"); goto done; }
    if (n == 0) fprintf(stderr, "flexid: %s: no peak stands %g dB above its surroundings\n", s->path, prominence);
    printf("config");
    cli_print_angle_header(stdout, nj);
    printf(",family,freq,sigma,lock,zeta,prominence_db\n");
    char lockcol[3 * FLEX_MAX_JOINTS + 1];
    cli_format_locks(locks, nj, lockcol, sizeof lockcol);
    for (int i = 0; i < n; i++) {
        printf("%s", config);
        for (int j = 0; j < nj; j++) printf(",%.10g", deg[j]);
        printf(",%s,%.8g,,%s,", family, found[i].freq, lockcol);
        if (isfinite(found[i].zeta)) printf("%.4g", found[i].zeta);
        printf(",%.3g\n", found[i].prominence);
    }
    rc = fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the output failed");
done:
    ident_sweep_free(s);
    flex_arm_free(arm);
    return rc;
}
