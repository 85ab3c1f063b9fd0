/* commands.h: the flexid subcommands; each takes its own argv (argv[0] = command name) and
 * returns the exit status of docs/cli.md. */
#ifndef COMMANDS_H
#define COMMANDS_H

int cmd_freq(int argc, char **argv);
int cmd_sweep(int argc, char **argv);
int cmd_kin(int argc, char **argv);
int cmd_fit(int argc, char **argv);
int cmd_simulate(int argc, char **argv);
int cmd_bode(int argc, char **argv);
int cmd_peaks(int argc, char **argv);
int cmd_map(int argc, char **argv);
int cmd_compare(int argc, char **argv);
int cmd_design(int argc, char **argv);
int cmd_sensitivity(int argc, char **argv);

#endif
