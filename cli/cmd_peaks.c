/* cmd_peaks.c: `flexid peaks`: resonance peaks of a measured sweep (docs/cli.md), printed as
 * measured-peaks rows, so that `flexid peaks sweep.csv ... | flexid fit -` calibrates the arm. */
#include "campaign.h"
#include "cli.h"
#include "commands.h"
#include "output.h"

#include <math.h>
#include <string.h>

static const char peaks_usage[] =
    "usage: flexid peaks SWEEP.csv --at TH1,TH2,TH3 [--config ID] [--lock J,...] [--family t|r]\n"
    "                   [--arm FILE] [--prominence DB] [--unit U] [--columns SPEC]\n"
    "       flexid peaks --campaign MANIFEST.csv [--out PEAKS.csv] [--arm FILE] [--prominence DB]\n"
    "\n"
    "Finds the resonance peaks of a swept-sine response (`-` = stdin) as instruments export it\n"
    "(docs/file-formats.md): preamble lines, then a header row naming the columns, delimiter `,`\n"
    "`;` or tab (decimal comma with `;` or tab), frequency ascending or descending; columns\n"
    "frequency, magnitude (linear, or dB) and phase (deg or rad), or Re and Im, recognized by name\n"
    "and unit (\"Frequency (Hz)\", \"mag_db\", \"Re(H)\"; freq,magnitude[,phase_deg] is linear). A\n"
    "file whose meaning cannot be told is refused with the list of the columns found.\n"
    "\n"
    "  --unit U         the frequency unit when the header gives none: norm (default), Hz, rad/s\n"
    "  --columns SPEC   which column is which, e.g. freq=Time,db=\"Level (dBV)\": keys freq, mag\n"
    "                   (linear), db, phase, re, im\n"
    "\n"
    "Peaks are local maxima standing at least DB (default 6) above the higher of their two saddles\n"
    "(topographic prominence, so noise ripples do not count), refined between grid points by a\n"
    "parabola in (log f, dB), with a half-power damping estimate. Prints them in the\n"
    "measured-peaks format of `flexid fit` (config, the angles of --at, family, freq in the\n"
    "sweep's own unit, empty sigma, lock) with the extra columns zeta and prominence_db. --at is\n"
    "required: where the arm stood (--config names it, default sweep).\n"
    "\n"
    "--campaign reads a manifest of tests (test,sweep,theta1_deg..,lock,input,output[,unit]\n"
    "[,exclude][,family]; docs/file-formats.md), finds the peaks of every test's sweep inside its\n"
    "band and outside its excluded ranges, and writes one merged peaks file (stdout, or --out\n"
    "written completely or not at all; flexid(1), OUTPUT FILES): config is the test id; columns\n"
    "config,theta*_deg,family,freq,sigma,lock,unit,test,input,output,zeta,prominence_db,quality.\n"
    "A sweep whose header gives no frequency unit takes the manifest's unit column; with neither\n"
    "it is refused. `flexid fit PEAKS.csv` then pairs each peak only with a mode its test can show.\n";

enum { OPT_CONFIG = 2500, OPT_FAMILY, OPT_PROMINENCE, OPT_CAMPAIGN, OPT_OUT, OPT_COLUMNS };
enum { MAX_FOUND = 1000 };

typedef struct {
    const char *config, *family, *campaign, *out;
    double prominence;
    const char *columns;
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
    case OPT_CAMPAIGN: a->campaign = arg; return 0;
    case OPT_OUT: a->out = arg; return 0;
    case OPT_PROMINENCE:
        if (fio_parse_double(arg, &a->prominence) || !(a->prominence > 0))
            return cli_error("--prominence %s: a positive number of dB", arg);
        return 0;
    case OPT_COLUMNS: {
        char err[FIO_ERRLEN];
        if (fio_sweep_columns_check(arg, err)) return cli_error("--columns %s: %s", arg, err);
        a->columns = arg;
        return 0;
    }
    }
    return EXIT_USAGE;
}

/* One merged peaks file of a campaign: every test's peaks, the test's pose, lock and unit. */
static void write_campaign_peaks(FILE *fp, const campaign *c)
{
    const ident_data *d = c->data;
    int nj = ident_data_njoints(d);
    fprintf(fp, "# peaks of the campaign %s (flexid peaks --campaign)\n", c->manifest);
    fprintf(fp, "config");
    fio_angle_header(fp, nj);
    fprintf(fp, ",family,freq,sigma,lock,unit,test,input,output,zeta,prominence_db,quality\n");
    for (int k = 0; k < ident_data_npeaks(d); k++) {
        const ident_peak *p = ident_data_peak(d, k);
        int ci = ident_data_peak_config(d, k);
        const fio_test *t = &c->tests[ci];
        const campaign_peak *e = &c->peaks[k];
        char lockcol[3 * FLEX_MAX_JOINTS + 1];
        fio_format_locks(t->locks, nj, lockcol, sizeof lockcol);
        fio_csv_field(fp, t->id);
        for (int j = 0; j < nj; j++) fprintf(fp, ",%.10g", t->deg[j]);
        fprintf(fp, ",%s,%.8g,", p->family ? (char[2]){ p->family, 0 } : "", p->freq);
        if (p->sigma > 0) fprintf(fp, "%.4g", p->sigma);
        fprintf(fp, ",%s,%s,", lockcol, ident_unit_name(p->unit));
        fio_csv_field(fp, t->id);
        fprintf(fp, ",tau%d,", t->input);
        fio_csv_field(fp, t->output);
        fputc(',', fp);
        if (isfinite(e->zeta)) fprintf(fp, "%.4g", e->zeta);
        fprintf(fp, ",%.3g,", e->prominence);
        if (isfinite(e->quality)) fprintf(fp, "%.3g", e->quality);
        fputc('\n', fp);
    }
}

static int run_campaign(const cli_model_opts *o, const peaks_args *pa)
{
    campaign c;
    memset(&c, 0, sizeof c);
    flex_arm *arm = cli_load_arm(o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_USAGE;
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, o);
    cli_outs_input(outs, "the campaign manifest", pa->campaign);
    cli_out *out = cli_outs_add(outs, "--out", pa->out, CLI_OUT_STREAM);   /* none or "-": stdout */
    if (cli_outs_open(outs)) goto done;
    if ((rc = campaign_load(&c, pa->campaign, arm, pa->prominence, outs))) goto done;
    write_campaign_peaks(out ? cli_out_fp(out) : stdout, &c);
    rc = cli_outs_commit(outs);
done:
    cli_outs_free(outs);
    campaign_free(&c);
    flex_arm_free(arm);
    return rc;
}

int cmd_peaks(int argc, char **argv)
{
    static const struct option options[] = {
        { "config", required_argument, NULL, OPT_CONFIG }, { "family", required_argument, NULL, OPT_FAMILY },
        { "prominence", required_argument, NULL, OPT_PROMINENCE }, { "campaign", required_argument, NULL, OPT_CAMPAIGN },
        { "out", required_argument, NULL, OPT_OUT }, { "columns", required_argument, NULL, OPT_COLUMNS },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "peaks", peaks_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT, options, peaks_option,
                                     0, 1 };
    cli_model_opts o;
    peaks_args pa = { "sweep", "", NULL, NULL, 6, NULL };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &pa, &first);
    if (pr >= 0) return pr;
    if (pa.campaign) {
        if (first < argc) return cli_error("peaks: --campaign reads the sweeps its manifest names; no SWEEP.csv as well");
        if (o.at || o.lock) return cli_error("peaks: with --campaign the manifest gives each test's angles and lock");
        if (o.unit_given || pa.columns)
            return cli_error("peaks: --unit and --columns go with one SWEEP.csv (a campaign's units are in its manifest)");
        return run_campaign(&o, &pa);
    }
    if (first == argc) return cli_error("peaks: give a SWEEP.csv with --at, or --campaign MANIFEST.csv (see flexid peaks --help)");
    if (pa.out) return cli_error("peaks: --out goes with --campaign (one sweep prints to stdout)");
    if (!o.at)
        return cli_error("peaks: --at TH1,TH2,TH3 is required: where the arm stood during the sweep (angles in degrees)");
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
    /* without a unit in its header the sweep is in --unit, or normalized as it always was */
    fio_sweep_opts so = fio_sweep_opts_default();
    so.has_unit = 1;
    so.unit = o.unit;
    so.columns = pa.columns;
    if (fio_read_sweep_opts(path, &so, &s, err)) { cli_error("%s", err); goto done; }
    int n = 0;
    if (ident_find_peaks(s, prominence, found, MAX_FOUND, &n)) { rc = cli_fail(EXIT_COMPUTE, "peak finding failed"); goto done; }
    if (n == 0)
        fprintf(stderr, "flexid: %s: no peak stands %g dB above its surroundings\n", strcmp(path, "-") ? path : "<stdin>",
                prominence);
    printf("config");
    fio_angle_header(stdout, nj);
    printf(",family,freq,sigma,lock,zeta,prominence_db\n");
    char lockcol[3 * FLEX_MAX_JOINTS + 1];
    fio_format_locks(locks, nj, lockcol, sizeof lockcol);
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
