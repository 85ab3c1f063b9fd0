/* main.c: the flexid command line: one table of subcommands, each with its own --help. */
#include "cli.h"
#include "commands.h"

#include <string.h>

static const struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} commands[] = {
    { "freq", cmd_freq, "natural frequencies and mode families at configurations" },
    { "sweep", cmd_sweep, "frequencies along a sweep, modes tracked by shape" },
    { "kin", cmd_kin, "positions and orientations of the arm's bodies" },
    { "fit", cmd_fit, "fit arm parameters to measured resonance peaks (NLopt)" },
    { "simulate", cmd_simulate, "synthetic measured peaks (or a sweep) with known truth" },
    { "bode", cmd_bode, "frequency response from a joint torque, table, CSV or plot" },
    { "peaks", cmd_peaks, "resonance peaks of a measured sweep, as fit input" },
    { "map", cmd_map, "a flexible frequency over a (th2, th3) workspace grid" },
};

static void usage(FILE *to)
{
    fputs("usage: flexid COMMAND [OPTIONS]   (flexid COMMAND --help for its options)\n\n"
          "Models a lumped flexible serial arm (default: the reference arm of the paper,\n"
          "normalized units) and computes its modes.\n\ncommands:\n", to);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(to, "  %-8s %s\n", commands[i].name, commands[i].summary);
}

int main(int argc, char **argv)
{
    if (argc < 2) { usage(stderr); return EXIT_USAGE; }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "help") == 0) {
        usage(stdout);
        return EXIT_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1);
    cli_error("unknown command \"%s\"", argv[1]);
    usage(stderr);
    return EXIT_USAGE;
}
