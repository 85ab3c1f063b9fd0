/* replay.c: runs a fuzz target on every file of its seed corpus and of its regressions (inputs
 * that once crashed or misbehaved), as an ordinary test in `make test`; with file arguments,
 * on those files only (to look at one finding). FUZZ_NAME names the target. An input that
 * runs longer than REPLAY_SECONDS is a failure that names it, as libFuzzer's -timeout is. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "fuzz_util.h"

#include <dirent.h>
#include <signal.h>
#include <string.h>

#define STR2(x) #x
#define STR(x) STR2(x)

enum { REPLAY_SECONDS = 60 };

static char current[1024];

static void on_alarm(int sig)
{
    (void)sig;
    static const char msg[] = "replay: this input ran longer than the time bound: ";
    if (write(STDERR_FILENO, msg, sizeof msg - 1) < 0 || write(STDERR_FILENO, current, strlen(current)) < 0) _exit(3);
    _exit(3);
}

static int replay_file(const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (!fp) return 0;
    static uint8_t buf[1 << 22];
    size_t len = fread(buf, 1, sizeof buf, fp);
    fclose(fp);
    snprintf(current, sizeof current, "%s\n", path);
    signal(SIGALRM, on_alarm);
    alarm(REPLAY_SECONDS);
    LLVMFuzzerTestOneInput(buf, len);   /* a crash or a sanitizer report fails the run */
    alarm(0);
    return 1;
}

static int replay_dir(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    if (!d) return 0;
    for (struct dirent *e; (e = readdir(d));) {
        if (e->d_name[0] == '.') continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        n += replay_file(path);
    }
    closedir(d);
    return n;
}

static int nfiles;
static char **files;

static void test_replay(void **state)
{
    (void)state;
    int n = 0;
    for (int i = 0; i < nfiles; i++) n += replay_file(files[i]);
    if (nfiles == 0)
        n = replay_dir("tests/fuzz/corpus/" STR(FUZZ_NAME)) + replay_dir("tests/fuzz/regressions/" STR(FUZZ_NAME));
    assert_true(n > 0);   /* the corpus is there: the test ran something */
}

int main(int argc, char **argv)
{
    nfiles = argc - 1;
    files = argv + 1;
    const struct CMUnitTest tests[] = { cmocka_unit_test(test_replay) };
    return cmocka_run_group_tests_name("replay " STR(FUZZ_NAME), tests, NULL, NULL);
}
