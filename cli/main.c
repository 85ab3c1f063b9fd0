/* main.c: the flexid command line: one table of subcommands, each with its own --help;
 * --version; a mistyped command gets the nearest name suggested. */
#include "cli.h"
#include "commands.h"

#include <string.h>

static const struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} commands[] = {
    { "freq", cmd_freq, "natural frequencies and mode families at configurations" },
    { "sweep", cmd_sweep, "frequencies along a path of configurations, modes tracked by shape" },
    { "kin", cmd_kin, "positions and orientations of the arm's bodies" },
    { "fit", cmd_fit, "fit arm parameters to measured resonance peaks (NLopt)" },
    { "simulate", cmd_simulate, "synthetic measured peaks (or a swept-sine response) with known truth" },
    { "bode", cmd_bode, "frequency response from a joint torque, table, CSV or plot" },
    { "peaks", cmd_peaks, "resonance peaks of a measured swept-sine response, as fit input" },
    { "map", cmd_map, "a flexible frequency over a (th2, th3) workspace grid" },
    { "compare", cmd_compare, "model structures side by side: RMS, cross-validation, AICc, BIC" },
    { "design", cmd_design, "the test configurations that determine the parameters best" },
    { "sensitivity", cmd_sensitivity, "d ln f / d ln p of every mode at configurations" },
};
enum { NCOMMANDS = sizeof commands / sizeof commands[0] };

static void usage(FILE *to)
{
    fputs("usage: flexid COMMAND [OPTIONS]   (flexid COMMAND --help for its options)\n"
          "       flexid --version\n\n"
          "Models a lumped flexible serial arm (default: the reference arm of the paper,\n"
          "normalized units), computes its modes and calibrates it against measured peaks.\n\ncommands:\n", to);
    for (int i = 0; i < NCOMMANDS; i++) fprintf(to, "  %-12s %s\n", commands[i].name, commands[i].summary);
}

/* Edit distance (insertions, deletions, substitutions, adjacent swaps) of two short words. */
static int distance(const char *a, const char *b)
{
    enum { MAXW = 32 };
    size_t n = strlen(a), m = strlen(b);
    if (n >= MAXW || m >= MAXW) return MAXW;
    int d[MAXW][MAXW];
    for (size_t i = 0; i <= n; i++) d[i][0] = (int)i;
    for (size_t j = 0; j <= m; j++) d[0][j] = (int)j;
    for (size_t i = 1; i <= n; i++)
        for (size_t j = 1; j <= m; j++) {
            int best = d[i - 1][j - 1] + (a[i - 1] != b[j - 1]);
            if (d[i - 1][j] + 1 < best) best = d[i - 1][j] + 1;
            if (d[i][j - 1] + 1 < best) best = d[i][j - 1] + 1;
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] && d[i - 2][j - 2] + 1 < best)
                best = d[i - 2][j - 2] + 1;
            d[i][j] = best;
        }
    return d[n][m];
}

int main(int argc, char **argv)
{
    if (argc < 2) { usage(stderr); return EXIT_USAGE; }
    cli_set_command_line(argc, argv);
    const char *w = argv[1];
    if (strcmp(w, "--help") == 0 || strcmp(w, "-h") == 0 || strcmp(w, "help") == 0) {
        usage(stdout);
        return fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the help failed");
    }
    if (strcmp(w, "--version") == 0 || strcmp(w, "version") == 0) {
        cli_print_version(stdout);
        return fflush(stdout) == 0 ? EXIT_OK : cli_error("writing the version failed");
    }
    for (int i = 0; i < NCOMMANDS; i++)
        if (strcmp(w, commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1);
    int best = -1, bestd = 3;   /* two edits away at most, or it is no suggestion */
    for (int i = 0; i < NCOMMANDS; i++) {
        int dd = distance(w, commands[i].name);
        if (dd < bestd) { bestd = dd; best = i; }
    }
    if (best >= 0) cli_error("unknown command \"%s\"; did you mean \"%s\"?", w, commands[best].name);
    else cli_error("unknown command \"%s\"", w);
    usage(stderr);
    return EXIT_USAGE;
}
