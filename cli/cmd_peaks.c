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
    "                   [--arm FILE] [--prominence DB] [--min-quality Q] [--unit U] [--columns SPEC]\n"
    "       flexid peaks --campaign MANIFEST.csv [--out PEAKS.csv] [--arm FILE] [--prominence DB]\n"
    "                   [--min-quality Q]\n"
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
    "Candidates are local maxima standing at least DB (default 6) above the higher of their two\n"
    "saddles (topographic prominence, so noise ripples do not count). With a phase, each is\n"
    "estimated by a local fit of one complex mode plus residual terms (two modes where two explain\n"
    "the band significantly better); without, by a parabola in (log f, dB) through the top and the\n"
    "half-power width. Each peak gets a standard uncertainty sigma and a quality in [0, 1];\n"
    "candidates below Q (default 0.5: shoulders next to antiresonances, poor fits) are not printed\n"
    "(a note on stderr counts them). The method, the quality and the measured bias: docs/peaks.md.\n"
    "Prints the peaks in the measured-peaks format of `flexid fit`:\n"
    "  config,theta1_deg..,family,freq,sigma,lock,unit,test,input,output,zeta,prominence_db,quality\n"
    "(freq and sigma in the sweep's unit; zeta from the modal fit, else half-power). --at is\n"
    "required: where the arm stood (--config names it, default sweep; test, input, output empty).\n"
    "\n"
    "--campaign reads a manifest of tests (test,sweep,theta1_deg..,lock,input,output[,unit]\n"
    "[,exclude][,family]; docs/file-formats.md), finds the peaks of every test's sweep inside its\n"
    "band and outside its excluded ranges, and writes one merged peaks file with the same columns\n"
    "(stdout, or --out written completely or not at all; flexid(1), OUTPUT FILES): config is the\n"
    "test id. A sweep whose header gives no frequency unit takes the manifest's unit column; with\n"
    "neither it is refused. `flexid fit PEAKS.csv` then pairs each peak only with a mode its test\n"
    "can show.\n";

enum { OPT_CONFIG = 2500, OPT_FAMILY, OPT_PROMINENCE, OPT_CAMPAIGN, OPT_OUT, OPT_COLUMNS, OPT_MIN_QUALITY };
enum { MAX_FOUND = 1000 };

typedef struct {
    const char *config, *family, *campaign, *out;
    double prominence, min_quality;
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
    case OPT_PROMINENCE: return cli_parse_db("--prominence", arg, 1, &a->prominence);
    case OPT_MIN_QUALITY:
        if (fio_parse_double(arg, &a->min_quality) || !(a->min_quality >= 0 && a->min_quality <= 1))
            return cli_error("--min-quality %s: a number from 0 to 1", arg);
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

/* One row of the peaks format: the measured-peaks columns, then what the estimator says. */
static void print_peak(FILE *fp, const char *id, const double *deg, int nj, char family, double freq, double sigma,
                       const char *lockcol, ident_unit unit, const fio_test *t, double zeta, double prominence,
                       double quality)
{
    fio_csv_field(fp, id);
    for (int j = 0; j < nj; j++) fprintf(fp, ",%.10g", deg[j]);
    fprintf(fp, ",%s,%.8g,", family ? (char[2]){ family, 0 } : "", freq);
    if (isfinite(sigma) && sigma > 0) fprintf(fp, "%.3g", sigma);
    fprintf(fp, ",%s,%s,", lockcol, ident_unit_name(unit));
    if (t) {
        fio_csv_field(fp, t->id);
        fprintf(fp, ",tau%d,", t->input);
        fio_csv_field(fp, t->output);
    } else fputs(",,", fp);   /* no test: empty test, input and output */
    fputc(',', fp);
    if (isfinite(zeta)) fprintf(fp, "%.4g", zeta);
    fprintf(fp, ",%.3g,", prominence);
    if (isfinite(quality)) fprintf(fp, "%.3f", quality);
    fputc('\n', fp);
}

static void print_header(FILE *fp, int nj)
{
    fprintf(fp, "config");
    fio_angle_header(fp, nj);
    fprintf(fp, ",family,freq,sigma,lock,unit,test,input,output,zeta,prominence_db,quality\n");
}

/* One merged peaks file of a campaign: every test's peaks, the test's pose, lock and unit. */
static void write_campaign_peaks(FILE *fp, const campaign *c)
{
    const ident_data *d = c->data;
    int nj = ident_data_njoints(d);
    fprintf(fp, "# peaks of the campaign %s (flexid peaks --campaign)\n", c->manifest);
    print_header(fp, nj);
    for (int k = 0; k < ident_data_npeaks(d); k++) {
        const ident_peak *p = ident_data_peak(d, k);
        const fio_test *t = &c->tests[ident_data_peak_config(d, k)];
        const campaign_peak *e = &c->peaks[k];
        char lockcol[3 * FLEX_MAX_JOINTS + 1];
        fio_format_locks(t->locks, nj, lockcol, sizeof lockcol);
        print_peak(fp, t->id, t->deg, nj, p->family, p->freq, p->sigma, lockcol, p->unit, t, e->zeta, e->prominence,
                   e->quality);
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
    ident_peak_opts po = ident_peak_opts_default();
    po.min_prominence_db = pa->prominence;
    po.min_quality = pa->min_quality;
    if ((rc = campaign_load(&c, pa->campaign, arm, &po, outs))) goto done;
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
        { "min-quality", required_argument, NULL, OPT_MIN_QUALITY },
        { NULL, 0, NULL, 0 }
    };
    static const cli_command cmd = { "peaks", peaks_usage, CO_ARM | CO_SET | CO_AT | CO_LOCK | CO_UNIT, options, peaks_option,
                                     0, 1 };
    cli_model_opts o;
    ident_peak_opts po = ident_peak_opts_default();
    peaks_args pa = { "sweep", "", NULL, NULL, po.min_prominence_db, po.min_quality, NULL };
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
    print_header(stdout, nj);
    char lockcol[3 * FLEX_MAX_JOINTS + 1];
    fio_format_locks(locks, nj, lockcol, sizeof lockcol);
    for (int i = 0; i < n; i++) {
        const ident_found_peak *p = &found[i];
        print_peak(stdout, config, deg, nj, family[0], p->freq, p->sigma, lockcol, s->unit, NULL,
                   isfinite(p->zeta_fit) ? p->zeta_fit : p->zeta, p->prominence, p->quality);
    }
    rc = fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the output failed");
done:
    ident_sweep_free(s);
    flex_arm_free(arm);
    return rc;
}
