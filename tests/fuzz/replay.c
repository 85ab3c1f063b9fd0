/* replay.c: runs a fuzz target on every file of its seed corpus and of its regressions (inputs
 * that once crashed), as an ordinary test in `make test`. FUZZ_NAME names the target. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "fuzz_util.h"

#include <dirent.h>
#include <string.h>

#define STR2(x) #x
#define STR(x) STR2(x)

static int replay_dir(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    if (!d) return 0;
    for (struct dirent *e; (e = readdir(d));) {
        if (e->d_name[0] == '.') continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        FILE *fp = fopen(path, "rb");
        if (!fp) continue;
        static uint8_t buf[1 << 22];
        size_t len = fread(buf, 1, sizeof buf, fp);
        fclose(fp);
        LLVMFuzzerTestOneInput(buf, len);   /* a crash or a sanitizer report fails the run */
        n++;
    }
    closedir(d);
    return n;
}

static void test_replay(void **state)
{
    (void)state;
    int n = replay_dir("tests/fuzz/corpus/" STR(FUZZ_NAME)) + replay_dir("tests/fuzz/regressions/" STR(FUZZ_NAME));
    assert_true(n > 0);   /* the corpus is there: the test ran something */
}

int main(void)
{
    const struct CMUnitTest tests[] = { cmocka_unit_test(test_replay) };
    return cmocka_run_group_tests_name("replay " STR(FUZZ_NAME), tests, NULL, NULL);
}
