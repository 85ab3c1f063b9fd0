/* cmd_simulate.c: `flexid simulate`: synthetic measured peaks with known truth, for tests of
 * the identification and for demonstrations. The truth, the seed and the noise go into the
 * file's comments, so the data set carries its own provenance. */
#include "cli.h"
#include "commands.h"
#include "output.h"
#include "rng.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>

static const char simulate_usage[] =
    "usage: flexid simulate [--arm FILE] [--set NAME=VALUE]... [--configs N] [--seed S]\n"
    "                       [--noise REL] [--family t|r|tr] [--lock J[,J...]] [--out FILE]\n"
    "\n"
    "Writes measured-peaks CSV (the input of `flexid fit`) predicted by the model at N random\n"
    "configurations: every flexible mode of the chosen families, each frequency multiplied by\n"
    "(1 + REL * a standard normal number), with sigma = REL * freq. Angles: joint 1 uniform in\n"
    "[-180, 180] deg, the others in [-150, 150] deg, rounded to 1e-4 deg. Defaults: 8\n"
    "configurations, seed 1, noise 0, both families. --out writes the file atomically.\n";

enum { OPT_NCONF = 2200, OPT_SEED, OPT_NOISE, OPT_FAMILY, OPT_OUT };

int cmd_simulate(int argc, char **argv)
{
    static const struct option longopts[] = {
        CLI_MODEL_LONGOPTS,
        { "configs", required_argument, NULL, OPT_NCONF },
        { "seed", required_argument, NULL, OPT_SEED },
        { "noise", required_argument, NULL, OPT_NOISE },
        { "family", required_argument, NULL, OPT_FAMILY },
        { "out", required_argument, NULL, OPT_OUT },
        { NULL, 0, NULL, 0 }
    };
    cli_model_opts o;
    cli_model_opts_init(&o);
    long nconf = 8;
    unsigned long long seed = 1;
    double noise = 0;
    const char *families = "tr", *out_path = NULL;
    int c;
    char *end;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
        switch (c) {
        case OPT_HELP: fputs(simulate_usage, stdout); return EXIT_OK;
        case OPT_NCONF:
            nconf = strtol(optarg, &end, 10);
            if (*end || nconf < 1 || nconf > 1000000) return cli_error("--configs %s: an integer from 1 to 1000000", optarg);
            break;
        case OPT_SEED:
            seed = strtoull(optarg, &end, 10);
            if (*end || !*optarg || optarg[0] == '-') return cli_error("--seed %s: a non-negative integer", optarg);
            break;
        case OPT_NOISE:
            if (cli_parse_double(optarg, &noise) || noise < 0 || noise >= 0.5)
                return cli_error("--noise %s: a relative standard deviation from 0 to 0.5", optarg);
            break;
        case OPT_FAMILY:
            if (strcmp(optarg, "t") && strcmp(optarg, "r") && strcmp(optarg, "tr") && strcmp(optarg, "rt"))
                return cli_error("--family %s: t, r or tr", optarg);
            families = optarg;
            break;
        case OPT_OUT: out_path = optarg; break;
        default: {
            int took = cli_model_option(&o, c, optarg);
            if (took < 0) return EXIT_USAGE;
            if (!took || c == OPT_AT || c == OPT_UNIT || c == OPT_FORMAT) {
                cli_error("simulate: unknown or incomplete option %s", argv[optind - 1]);
                fputs(simulate_usage, stderr);
                return EXIT_USAGE;
            }
        }
        }
    }
    if (optind < argc) return cli_error("simulate: unexpected argument \"%s\"", argv[optind]);
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_OK, nj = flex_arm_njoints(arm);
    unsigned locks = 0;
    char err[512];
    flex_ws *ws = flex_ws_new(arm);
    ident_out out = { 0 };
    FILE *fp = stdout;
    if (!ws) { rc = cli_error("out of memory"); goto done; }
    if (o.lock && cli_parse_locks(o.lock, nj, &locks, err, sizeof err)) { rc = cli_error("--lock %s", err); goto done; }
    flex_ws_set_locks(ws, locks);
    if (out_path) {
        if (ident_out_open(&out, out_path, err, sizeof err)) { rc = cli_error("%s", err); goto done; }
        fp = out.fp;
    }
    fprintf(fp, "# synthetic measured peaks, written by flexid simulate\n# truth:");
    for (int i = 0; i < flex_arm_nparams(arm); i++)
        fprintf(fp, " %s=%.10g", flex_arm_param_name(arm, i), flex_arm_param_value(arm, i));
    fprintf(fp, "\n# arm: %s; configs=%ld seed=%llu noise=%g (relative, normal) families=%s lock=%s\n",
            o.arm_path ? o.arm_path : "built-in reference arm", nconf, seed, noise, families,
            o.lock ? o.lock : "none");
    fprintf(fp, "# frequencies in model units (multiples of omega = %.10g rad/s)\nconfig", flex_arm_omega(arm));
    for (int j = 0; j < nj; j++) fprintf(fp, ",theta%d_deg", j + 1);
    fprintf(fp, ",family,freq,sigma,lock\n");
    char lockcol[3 * FLEX_MAX_JOINTS + 1] = "";
    for (int j = 0, k = 0; j < nj; j++)
        if (locks >> j & 1u) k += snprintf(lockcol + k, sizeof lockcol - (size_t)k, "%s%d", k ? " " : "", j + 1);

    uint64_t state = seed;
    for (long i = 0; i < nconf && rc == EXIT_OK; i++) {
        double deg[FLEX_MAX_JOINTS], th[FLEX_MAX_JOINTS];
        for (int j = 0; j < nj; j++) {
            double span = j == 0 ? 180 : 150;
            deg[j] = (double)(long)((ident_rng_uniform(&state) * 2 - 1) * span * 1e4) / 1e4;
            th[j] = deg[j] * (3.14159265358979323846 / 180);
        }
        if (flex_eval(ws, th, 0) != FLEX_OK) {
            rc = EXIT_COMPUTE;
            cli_error("configuration %ld: %s", i + 1, flex_ws_errmsg(ws));
            break;
        }
        for (int m = 0; m < flex_nmodes(ws); m++) {
            double f = flex_freq(ws, m);
            char fam = (char)flex_mode_family(ws, m);
            if (f <= 0 || !strchr(families, fam)) continue;
            double meas = f * (1 + noise * ident_rng_normal(&state));
            fprintf(fp, "s%ld", i + 1);
            for (int j = 0; j < nj; j++) fprintf(fp, ",%.4f", deg[j]);
            fprintf(fp, ",%c,%.10g,", fam, meas);
            if (noise > 0) fprintf(fp, "%.6g", noise * meas);
            fprintf(fp, ",%s\n", lockcol);
        }
    }
    if (out_path) {
        if (rc == EXIT_OK && ident_out_commit(&out, err, sizeof err)) rc = cli_error("%s", err);
        else if (rc != EXIT_OK) ident_out_abort(&out);
    } else if (fflush(stdout) != 0 && rc == EXIT_OK) {
        rc = cli_error("writing the output failed");
    }
done:
    flex_ws_free(ws);
    flex_arm_free(arm);
    return rc;
}
