/* fuzz_cli.c: the command-line option parsing of the model commands (freq, kin, bode, peaks):
 * the input is split at newlines into a command and its arguments. Commands whose work grows
 * with their arguments (sweep, map, fit, simulate) are left out: their parsing is the same
 * shared code (cli.c), and a long run would read as a hang. */
#include "commands.h"
#include "fuzz_util.h"

#include <fcntl.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    enum { MAX_ARGS = 24 };
    static const struct { const char *name; int (*run)(int, char **); } cmds[] = {
        { "freq", cmd_freq }, { "kin", cmd_kin }, { "bode", cmd_bode }, { "peaks", cmd_peaks },
    };
    static int devnull = -1;
    if (devnull < 0 && (devnull = open("/dev/null", O_WRONLY)) < 0) abort();
    if (size == 0 || size > 4096) return 0;
    char *buf = malloc(size + 1);
    if (!buf) return 0;
    memcpy(buf, data, size);
    buf[size] = '\0';
    char *argv[MAX_ARGS + 1];
    int argc = 0;
    for (char *p = buf, *nl; argc < MAX_ARGS && p; p = nl ? nl + 1 : NULL) {
        nl = strchr(p, '\n');
        if (nl) *nl = '\0';
        argv[argc++] = p;
    }
    argv[argc] = NULL;
    /* bound the work: no grids or sweeps longer than a few thousand points */
    for (int i = 0; i < argc; i++)
        if (strlen(argv[i]) > 200 || (strstr(argv[i], "000") && strspn(argv[i], "0123456789e+.") == strlen(argv[i])))
            goto out;
    for (size_t c = 0; c < sizeof cmds / sizeof cmds[0]; c++)
        if (strcmp(argv[0], cmds[c].name) == 0) {
            /* the commands' data output goes nowhere, for this call only */
            fflush(stdout);
            int saved = dup(STDOUT_FILENO);
            dup2(devnull, STDOUT_FILENO);
            cmds[c].run(argc, argv);
            fflush(stdout);
            dup2(saved, STDOUT_FILENO);
            close(saved);
            break;
        }
out:
    free(buf);
    return 0;
}
