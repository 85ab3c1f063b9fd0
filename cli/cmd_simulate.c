/* cmd_simulate.c: `flexid simulate`: synthetic measured peaks with known truth, for tests of
 * the identification and for demonstrations. The truth, the seed and the noise go into the
 * file's comments, so the data set carries its own provenance. */
#include "cli.h"
#include "commands.h"
#include "output.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char simulate_usage[] =
    "usage: flexid simulate [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                       [--configs N | --at-configs FILE]\n"
    "                       [--seed S] [--noise REL] [--family t|r|tr] [--lock J[,J...]]\n"
    "                       [--out FILE]\n"
    "\n"
    "Writes measured-peaks CSV (the input of `flexid fit`) predicted by the model at N random\n"
    "configurations, or at those of a configurations CSV (config,theta1_deg,...[,lock]; its lock\n"
    "column adds to --lock): every flexible mode of the chosen families, each frequency\n"
    "multiplied by (1 + REL * a standard normal number), with sigma = REL * freq (REL at most\n"
    "0.1, so that no frequency turns negative). Random angles: joint 1 uniform in [-180, 180]\n"
    "deg, the others in [-150, 150] deg, rounded to 1e-4 deg. Defaults: 8 configurations, seed\n"
    "1, noise 0, both families. --out writes the file completely or not at all (`-`: standard\n"
    "output; see flexid(1), OUTPUT FILES).\n"
    "\n"
    "       flexid simulate --sweep --at TH1,TH2,TH3 --input tauJ --output NAME [--zeta Z]\n"
    "                       [--from W0] [--to W1] [--points N] [--noise REL] [--seed S]\n"
    "                       [--lock J,...] [--unit norm|Hz|rad/s] [--out FILE]\n"
    "\n"
    "Writes a synthetic swept-sine response (CSV freq,magnitude,phase_deg, the input of `flexid\n"
    "peaks`): the model's response as in `flexid bode` (zeta default 0.01, 2000 points), the\n"
    "magnitude multiplied by (1 + REL * a standard normal number) and REL radians of normal\n"
    "noise added to the phase.\n";

enum { OPT_NCONF = 2200, OPT_SEED, OPT_NOISE, OPT_FAMILY, OPT_OUT, OPT_SWEEP, OPT_INPUT, OPT_OUTPUT,
       OPT_ZETA, OPT_FROM, OPT_TO, OPT_POINTS, OPT_AT_CONFIGS };

typedef struct {
    int sweep;
    const char *input, *output;
    double zeta, from, to;
    long points;
    int argc;
    char **argv;
} sweep_args;

/* "# command: flexid simulate ..." so the file says how to make it again; without --out, so
 * that the same seed gives the same bytes wherever the file goes. */
static void print_command(FILE *fp, int argc, char **argv)
{
    fputs("# command: flexid", fp);
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--out") == 0) { i++; continue; }
        if (strncmp(argv[i], "--out=", 6) == 0) continue;
        fprintf(fp, " %s", argv[i]);
    }
    fputc('\n', fp);
}

/* The provenance every synthetic file starts with: what wrote it, how, and the true values. */
static void print_provenance(FILE *fp, const char *what, int argc, char **argv, const flex_arm *arm)
{
    fprintf(fp, "# synthetic %s, written by flexid simulate\n", what);
    print_command(fp, argc, argv);
    fprintf(fp, "# truth:");
    for (int i = 0; i < flex_arm_nparams(arm); i++) {
        double v;
        flex_arm_param_value(arm, i, &v);
        fprintf(fp, " %s=%.10g", flex_arm_param_name(arm, i), v);
    }
    fputc('\n', fp);
}

static int write_sweep(FILE *fp, const flex_arm *arm, flex_ws *ws, const cli_model_opts *o, const sweep_args *sa,
                       unsigned locks, double noise, unsigned long long seed)
{
    char err[FIO_ERRLEN];
    int nj = flex_arm_njoints(arm);
    double deg[FLEX_MAX_JOINTS], th[FLEX_MAX_JOINTS];
    int jin;
    if (!o->at || !sa->input || !sa->output) return cli_error("simulate --sweep: --at, --input and --output are required");
    if (cli_parse_angles(o->at, nj, deg, err, sizeof err)) return cli_error("--at %s", err);
    if (cli_parse_input(sa->input, nj, &jin, err, sizeof err)) return cli_error("--input %s", err);
    for (int j = 0; j < nj; j++) th[j] = cli_rad(deg[j]);
    if (flex_ws_set_locks(ws, locks) != FLEX_OK) return cli_error("%s", flex_ws_errmsg(ws));
    if (flex_eval(ws, th, FLEX_WANT_SHAPES) != FLEX_OK) return cli_fail(EXIT_COMPUTE, "%s", flex_ws_errmsg(ws));
    double w0, w1, unit = cli_unit_factor(o, arm);
    if (cli_response_band("simulate --sweep", o, ws, sa->from, sa->to, &w0, &w1)) return EXIT_USAGE;
    int n = (int)sa->points;
    double *w = malloc(3 * (size_t)n * sizeof *w);
    if (!w) return cli_error("out of memory");
    double *mag = w + n, *ph = w + 2 * n;
    ident_log_grid(w0, w1, n, w);
    if (ident_response(ws, jin, sa->output, sa->zeta, n, w, mag, ph, err)) {
        free(w);
        return cli_error("--output %s", err);
    }
    ident_sim_noise(n, mag, ph, noise, seed);
    print_provenance(fp, "swept-sine response", sa->argc, sa->argv, arm);
    fprintf(fp, "# at=%s lock=%s input=%s output=%s zeta=%g noise=%g seed=%llu unit=%s\n# natural frequencies:",
            o->at, o->lock ? o->lock : "none", sa->input, sa->output, sa->zeta, noise, seed, ident_unit_name(o->unit));
    const double *freq = flex_freqs(ws);
    const flex_family *family = flex_families(ws);
    for (int m = 0; m < flex_nmodes(ws); m++)
        if (freq[m] > 0) fprintf(fp, " %.8g%c", freq[m] * unit, (char)family[m]);
    fprintf(fp, "\nfreq,magnitude,phase_deg\n");
    for (int k = 0; k < n; k++) fprintf(fp, "%.10g,%.10g,%.6g\n", w[k] * unit, mag[k], ph[k]);
    free(w);
    return EXIT_OK;
}

typedef struct {
    long nconf;
    unsigned long long seed;
    double noise;
    const char *families, *out_path, *at_configs;
    sweep_args sa;
} simulate_args;

static int simulate_option(void *ctx, int id, const char *arg)
{
    simulate_args *a = ctx;
    char *end;
    switch (id) {
    case OPT_NCONF: return cli_parse_long("--configs", arg, 1, 1000000, &a->nconf);
    case OPT_SEED:
        a->seed = strtoull(arg, &end, 10);
        if (*end || !*arg || arg[0] == '-') return cli_error("--seed %s: a non-negative integer", arg);
        return 0;
    case OPT_NOISE:
        /* beyond 0.1 a peak could come out at a negative frequency */
        if (fio_parse_double(arg, &a->noise) || a->noise < 0 || a->noise > 0.1)
            return cli_error("--noise %s: a relative standard deviation from 0 to 0.1", arg);
        return 0;
    case OPT_FAMILY:
        if (strcmp(arg, "t") && strcmp(arg, "r") && strcmp(arg, "tr") && strcmp(arg, "rt"))
            return cli_error("--family %s: t, r or tr", arg);
        a->families = arg;
        return 0;
    case OPT_OUT: a->out_path = arg; return 0;
    case OPT_AT_CONFIGS: a->at_configs = arg; return 0;
    case OPT_SWEEP: a->sa.sweep = 1; return 0;
    case OPT_INPUT: a->sa.input = arg; return 0;
    case OPT_OUTPUT: a->sa.output = arg; return 0;
    case OPT_ZETA:
        if (fio_parse_double(arg, &a->sa.zeta) || a->sa.zeta < 0 || a->sa.zeta >= 1)
            return cli_error("--zeta %s: a damping ratio from 0 to 1", arg);
        return 0;
    case OPT_FROM:
    case OPT_TO: {
        double *v = id == OPT_FROM ? &a->sa.from : &a->sa.to;
        if (fio_parse_double(arg, v) || !(*v > 0))
            return cli_error("--%s %s: a positive frequency", id == OPT_FROM ? "from" : "to", arg);
        return 0;
    }
    case OPT_POINTS: return cli_parse_long("--points", arg, 8, 1000000, &a->sa.points);
    }
    return EXIT_USAGE;
}

int cmd_simulate(int argc, char **argv)
{
    static const struct option options[] = {
        { "configs", required_argument, NULL, OPT_NCONF },
        { "seed", required_argument, NULL, OPT_SEED },
        { "noise", required_argument, NULL, OPT_NOISE },
        { "family", required_argument, NULL, OPT_FAMILY },
        { "out", required_argument, NULL, OPT_OUT },
        { "sweep", no_argument, NULL, OPT_SWEEP }, { "input", required_argument, NULL, OPT_INPUT },
        { "output", required_argument, NULL, OPT_OUTPUT }, { "zeta", required_argument, NULL, OPT_ZETA },
        { "from", required_argument, NULL, OPT_FROM }, { "to", required_argument, NULL, OPT_TO },
        { "points", required_argument, NULL, OPT_POINTS }, { "at-configs", required_argument, NULL, OPT_AT_CONFIGS },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "simulate", simulate_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT,
                                     options, simulate_option, 0, 0 };
    cli_model_opts o;
    simulate_args a = { 8, 1, 0, "tr", NULL, NULL, { 0, NULL, NULL, 0.01, 0, 0, 2000, argc, argv } };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &a, &first);
    if (pr >= 0) return pr;
    long nconf = a.nconf;
    unsigned long long seed = a.seed;
    double noise = a.noise;
    const char *families = a.families, *out_path = a.out_path;
    sweep_args sa = a.sa;
    if (!sa.sweep && (o.at || sa.input || sa.output || o.unit_given))
        return cli_error("simulate: --at, --input, --output and --unit go with --sweep");
    if (sa.sweep && a.at_configs) return cli_error("simulate: --at-configs makes peaks, not a sweep");
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_OK, nj = flex_arm_njoints(arm);
    unsigned locks = 0;
    char err[FIO_ERRLEN];
    flex_ws *ws = flex_ws_new(arm);
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, &o);
    cli_outs_input(outs, "--at-configs", a.at_configs);
    cli_out *out = cli_outs_add(outs, "--out", out_path, CLI_OUT_STREAM);   /* "-" or none: stdout */
    FILE *fp = stdout;
    if (cli_outs_open(outs)) { rc = EXIT_USAGE; goto done; }
    if (out) fp = cli_out_fp(out);
    if (!ws) { rc = cli_error("out of memory"); goto done; }
    if (o.lock && fio_parse_locks(o.lock, nj, &locks, err, sizeof err)) { rc = cli_error("--lock %s", err); goto done; }
    if (flex_ws_set_locks(ws, locks) != FLEX_OK) { rc = cli_error("%s", flex_ws_errmsg(ws)); goto done; }
    if (sa.sweep) {
        rc = write_sweep(fp, arm, ws, &o, &sa, locks, noise, seed);
        goto finish;
    }
    fio_configs *at = NULL;
    if (a.at_configs && (fio_configs_open(a.at_configs, nj, &at, err) || fio_configs_check(at, NULL, err))) {
        rc = cli_error("%s", err);   /* checked completely first: bad input writes nothing */
        fio_configs_close(at);
        goto finish;
    }
    print_provenance(fp, "measured peaks", argc, argv, arm);
    if (a.at_configs)
        fprintf(fp, "# arm: %s; configurations of %s seed=%llu noise=%g (relative, normal) families=%s lock=%s\n",
                o.arm_path ? o.arm_path : "built-in reference arm", a.at_configs, seed, noise, families,
                o.lock ? o.lock : "none");
    else
        fprintf(fp, "# arm: %s; configs=%ld seed=%llu noise=%g (relative, normal) families=%s lock=%s\n",
                o.arm_path ? o.arm_path : "built-in reference arm", nconf, seed, noise, families,
                o.lock ? o.lock : "none");
    fprintf(fp, "# frequencies in model units (multiples of omega = %.10g rad/s)\nconfig", flex_arm_omega(arm));
    fio_angle_header(fp, nj);
    fprintf(fp, ",family,freq,sigma,lock\n");
    char lockcol[3 * FLEX_MAX_JOINTS + 1];
    fio_format_locks(locks, nj, lockcol, sizeof lockcol);

    ident_sim *sim = ident_sim_new(arm, seed, noise, families, locks);
    if (!sim) { rc = cli_error("out of memory"); fio_configs_close(at); goto finish; }
    for (long i = 0; (at || i < nconf) && rc == EXIT_OK; i++) {
        double deg[FLEX_MAX_JOINTS];
        ident_peak pk[FLEX_MAX_COORDS];
        int np;
        char id[IDENT_IDLEN + 8];
        ident_status st;
        if (at) {   /* the given configurations, each with its locks */
            const char *cid;
            unsigned rl;
            int got = fio_configs_next(at, &cid, deg, &rl, err);
            if (got == 0) break;
            if (got < 0) { rc = cli_error("%s", err); break; }
            snprintf(id, sizeof id, "%.*s", IDENT_IDLEN - 1, cid);
            st = ident_sim_at(sim, deg, rl | locks, pk, &np);
            fio_format_locks(rl | locks, nj, lockcol, sizeof lockcol);
        } else {
            snprintf(id, sizeof id, "s%ld", i + 1);
            st = ident_sim_next(sim, deg, pk, &np);
        }
        if (st != IDENT_OK) {
            rc = cli_fail(EXIT_COMPUTE, "configuration %s: %s", id, ident_sim_errmsg(sim));
            break;
        }
        for (int k = 0; k < np; k++) {
            fio_csv_field(fp, id);
            for (int j = 0; j < nj; j++) fprintf(fp, ",%.4f", deg[j]);
            fprintf(fp, ",%c,%.10g,", pk[k].family, pk[k].freq);
            if (noise > 0) fprintf(fp, "%.6g", pk[k].sigma);
            fprintf(fp, ",%s\n", lockcol);
        }
    }
    fio_configs_close(at);
    ident_sim_free(sim);
finish:
    if (rc == EXIT_OK) rc = cli_outs_commit(outs);   /* flushes stdout too */
done:
    cli_outs_free(outs);
    flex_ws_free(ws);
    flex_arm_free(arm);
    return rc;
}
