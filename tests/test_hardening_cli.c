/* test_hardening_cli.c: the defects of the second hardening pass (issue 12), one test per row
 * of its table, through the real binary: each reproduces the defect's input and checks the
 * expected behaviour, with a positive control where a refusal alone could pass by accident
 * (the limit's own value is accepted, the other order works, the computation is finite).
 * Rows 9 and 11's reader parts are in test_csvread.c and test_formats.c, row 1's model part
 * in test_model.c; row 10 belongs to the peak-estimation work. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli_harness.h"

/* ------------------------------------------------------------------------------------------
 * What a refusal and a good run look like.
 * ---------------------------------------------------------------------------------------- */

/* Lines of stdout that are not blank. */
static size_t out_lines(const char *out)
{
    size_t n = 0;
    for (const char *p = out; *p;) {
        const char *e = strchr(p, '\n');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        n += strspn(p, " \t\r") < len;
        p += len + (e != NULL);
    }
    return n;
}

/* Bad input: exit 2, a message containing `must` (when given), no data on stdout (a lone
 * header line at most), no NaN or inf anywhere. */
static void expect_refused(struct run *r, const char *what, const char *must)
{
    CHECK(r, r->status == 2, "%s: exit status %d, want 2", what, r->status);
    CHECK(r, !only_blank(r->err), "%s: no message on stderr", what);
    CHECK(r, out_lines(r->out) <= 1, "%s: %zu lines on stdout for bad input", what, out_lines(r->out));
    CHECK(r, !has_nonfinite_token(r->out) && !has_nonfinite_token(r->err), "%s: NaN or inf printed", what);
    if (must)
        CHECK(r, strstr(r->err, must) != NULL, "%s: stderr does not contain \"%s\"", what, must);
}

/* A good run: exit 0, data on stdout, nothing non-finite, no message. */
static void expect_good(struct run *r, const char *what)
{
    CHECK(r, r->status == 0, "%s: exit status %d, want 0", what, r->status);
    CHECK(r, r->out_len > 0, "%s: nothing on stdout", what);
    CHECK(r, !has_nonfinite_token(r->out), "%s: NaN or inf on stdout", what);
}

/* The binary as the harness runs it ($FLEXID or build/flexid). */
static const char *binary(void)
{
    const char *env = getenv("FLEXID");
    return env && *env ? env : "build/flexid";
}

/* Exit status of the binary run with args, its stdout on /dev/full (stderr discarded). */
static int status_to_full(const char *const *args)
{
    char *argv[MAX_ARGS + 2];
    size_t n = 0;
    argv[n++] = (char *)binary();
    for (; *args && n < MAX_ARGS; args++)
        argv[n++] = (char *)*args;
    argv[n] = NULL;
    pid_t pid = fork();
    if (pid == 0) {
        int full = open("/dev/full", O_WRONLY), null = open("/dev/null", O_RDWR);
        if (full < 0 || null < 0)
            _exit(97);
        dup2(null, STDIN_FILENO);
        dup2(full, STDOUT_FILENO);
        dup2(null, STDERR_FILENO);
        execvp(argv[0], argv);
        _exit(98);
    }
    int ws = -1;
    if (pid < 0 || waitpid(pid, &ws, 0) != pid)
        return -1;
    return WIFEXITED(ws) ? WEXITSTATUS(ws) : 128 + (WIFSIGNALED(ws) ? WTERMSIG(ws) : 0);
}

/* The reference arm with a full tip inertia tensor whose entries are parameters that constrain
 * each other (positive semi-definite: ja jb >= jc^2), the arm of rows 1 and 2. */
static const char INERTIA_ARM[] =
    "param k 1\nparam kt 0.75\nparam m 0.3846\nparam ja 0.02\nparam jb 0.04\nparam jc 0.01\n"
    "omega 7.631\n"
    "joint th1 axis=z inertia=0.01342\nrigid z=1\njoint th2 axis=y offset=-90 inertia=0.03728\n"
    "flex 2 length=1 kb=k kt=kt\nbody elbow mass=m\njoint th3 axis=y inertia=0.01342\n"
    "flex 3 length=1 kb=1 kt=1\nbody tip mass=1 ixx=ja iyy=jb izz=jb ixy=jc\n";
enum { INERTIA_TIP_LINE = 15 };   /* the body line of INERTIA_ARM */

static const char PEAKS_HEAD[] = "config,theta1_deg,theta2_deg,theta3_deg,family,freq\n";

/* ------------------------------------------------------------------------------------------
 * Row 1: a fit over parameters that constrain each other is the same bytes whatever the
 * threads and from run to run (a vector is set whole, then checked).
 * ---------------------------------------------------------------------------------------- */

static void test_row01_fit_deterministic_coupled_inertia(void **state)
{
    (void)state;
    char arm[PATH_CAP], data[PATH_CAP], pout[PATH_CAP];
    tmp_text(arm, sizeof arm, "inertia.arm", INERTIA_ARM);
    tmp_path(data, sizeof data, "inertia-peaks.csv");
    tmp_path(pout, sizeof pout, "inertia-params.csv");
    struct run r;
    /* truth ja = 0.05: the search starts at 0.02 and crosses ja jb = jc^2 on its way */
    flexid(&r, "simulate", "--arm", arm, "--set", "ja=0.05", "--configs", "6", "--seed", "3", "--noise", "0.01",
           "--out", data, NULL);
    CHECK(&r, r.status == 0, "simulate for row 1: exit status %d", r.status);
    run_free(&r);
    static const char *const threads[] = {"1", "2", "3", "4", "4", "1"};   /* and two repeats */
    char *first_out = NULL, *first_p = NULL;
    for (size_t i = 0; i < sizeof threads / sizeof threads[0]; i++) {
        remove(pout);
        flexid(&r, "fit", data, "--arm", arm, "--free", "ja,jc", "--starts", "24", "--threads", threads[i],
               "--params-out", pout, NULL);
        expect_good(&r, "row 1 fit");
        char *p = slurp(pout, NULL);
        CHECK(&r, p != NULL, "row 1: --params-out not written");
        if (i == 0) {
            first_out = strdup(r.out);
            first_p = p ? strdup(p) : NULL;
        } else {
            CHECK(&r, first_out && !strcmp(r.out, first_out), "--threads %s (run %zu): the report differs from --threads 1",
                  threads[i], i + 1);
            CHECK(&r, p && first_p && !strcmp(p, first_p), "--threads %s (run %zu): --params-out differs:\n%s--- first\n%s",
                  threads[i], i + 1, p ? p : "(none)", first_p ? first_p : "(none)");
        }
        free(p);
        run_free(&r);
    }
    free(first_out);
    free(first_p);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 2: --set is applied all together, then checked: the order does not matter.
 * ---------------------------------------------------------------------------------------- */

static void test_row02_set_order(void **state)
{
    (void)state;
    char arm[PATH_CAP], must[PATH_CAP + 32];
    tmp_text(arm, sizeof arm, "inertia.arm", INERTIA_ARM);
    struct run a, b, alone;
    /* jc = 0.03 alone is not physical with ja = 0.02 (0.02 x 0.04 < 0.03^2): the first --set
     * of the first order would be refused if each were checked on its own */
    flexid(&alone, "freq", "--arm", arm, "--at", "0,60,60", "--set", "jc=0.03", NULL);
    snprintf(must, sizeof must, "%s:%d:", arm, INERTIA_TIP_LINE);
    expect_refused(&alone, "--set jc=0.03 alone", must);
    flexid(&a, "freq", "--arm", arm, "--at", "0,60,60", "--set", "jc=0.03", "--set", "ja=0.05", "--format", "csv", NULL);
    flexid(&b, "freq", "--arm", arm, "--at", "0,60,60", "--set", "ja=0.05", "--set", "jc=0.03", "--format", "csv", NULL);
    expect_good(&a, "--set jc=0.03 --set ja=0.05");
    expect_good(&b, "--set ja=0.05 --set jc=0.03");
    CHECK(&a, !strcmp(a.out, b.out), "the two orders of --set give different arms:\n%s--- other order\n%s", a.out, b.out);
    /* and a later --set of the same name still wins */
    struct run c;
    flexid(&c, "freq", "--arm", arm, "--at", "0,60,60", "--set", "ja=0.9", "--set", "jc=0.03", "--set", "ja=0.05",
           "--format", "csv", NULL);
    CHECK(&c, c.status == 0 && !strcmp(c.out, a.out), "--set ja=0.9 ... --set ja=0.05: the later one does not win");
    run_free(&alone);
    run_free(&a);
    run_free(&b);
    run_free(&c);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 3: simulate writes only data its own fit takes: noise is limited to 0.1.
 * ---------------------------------------------------------------------------------------- */

static void test_row03_simulate_noise_limit(void **state)
{
    (void)state;
    struct run r;
    flexid(&r, "simulate", "--noise", "0.49", "--seed", "1", "--configs", "20", NULL);
    expect_refused(&r, "simulate --noise 0.49", "0.1");
    run_free(&r);
    flexid(&r, "simulate", "--noise", "0.1000001", "--configs", "2", NULL);
    expect_refused(&r, "simulate --noise just above 0.1", NULL);
    run_free(&r);
    /* at the limit, over many peaks: every freq and sigma positive, and fit takes the file */
    for (int seed = 1; seed <= 3; seed++) {
        char s[16], path[PATH_CAP], name[32];
        snprintf(s, sizeof s, "%d", seed);
        snprintf(name, sizeof name, "noisy-%d.csv", seed);
        tmp_path(path, sizeof path, name);
        flexid(&r, "simulate", "--noise", "0.1", "--seed", s, "--configs", "200", "--out", path, NULL);
        CHECK(&r, r.status == 0, "simulate --noise 0.1 --seed %d: exit status %d", seed, r.status);
        run_free(&r);
        char *text = slurp(path, NULL);
        struct csv c;
        csv_parse(&c, text ? text : "");
        long cf = csv_col(&c, "freq"), cs = csv_col(&c, "sigma");
        size_t bad = 0;
        for (size_t i = 1; i < c.n; i++) {
            double f, sg;
            bad += !parse_num(csv_get(&c, i, cf), &f) || !(f > 0) || !parse_num(csv_get(&c, i, cs), &sg) || !(sg > 0);
        }
        EXPECT(c.n > 500 && bad == 0, "seed %d: %zu rows, %zu with freq or sigma not positive", seed, c.n - 1, bad);
        csv_free(&c);
        free(text);
        flexid(&r, "fit", path, "--evaluate", "--quiet", NULL);
        CHECK(&r, r.status == 0, "fit --evaluate on simulate --noise 0.1 --seed %d: exit status %d", seed, r.status);
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 4: a peak the model's units cannot hold is refused with FILE:LINE, never printed as inf.
 * ---------------------------------------------------------------------------------------- */

static void test_row04_huge_peak_refused(void **state)
{
    (void)state;
    char path[PATH_CAP], must[PATH_CAP + 32];
    struct run r;
    /* the issue's reproduction: 1e308 rad/s at omega 0.5 is 2e308 model units */
    char text[512];
    snprintf(text, sizeof text, "%sa,0,60,60,t,2.7\na,0,60,60,t,1e308\nb,0,90,0,t,3\n", PEAKS_HEAD);
    tmp_text(path, sizeof path, "huge.csv", text);
    snprintf(must, sizeof must, "%s:3:", path);
    flexid(&r, "fit", path, "--unit", "rad/s", "--set", "omega=0.5", "--starts", "1", NULL);
    expect_refused(&r, "a peak at 1e308 rad/s, omega 0.5", must);
    run_free(&r);
    flexid(&r, "compare", path, "--unit", "rad/s", "--model", "a:k", "--starts", "1", NULL);
    expect_refused(&r, "compare, a peak at 1e308", must);
    run_free(&r);

    /* within 1e50 in its own unit, beyond it in model units at the given or smallest omega */
    snprintf(text, sizeof text, "%s,unit\na,0,60,60,t,2.7,norm\na,0,60,60,t,1e40,rad/s\nb,0,90,0,t,3,norm\n",
             "config,theta1_deg,theta2_deg,theta3_deg,family,freq");
    tmp_text(path, sizeof path, "scale.csv", text);
    snprintf(must, sizeof must, "%s:3:", path);
    flexid(&r, "fit", path, "--set", "omega=1e-20", "--starts", "1", NULL);
    expect_refused(&r, "1e40 rad/s at omega 1e-20", must);
    run_free(&r);
    flexid(&r, "fit", path, "--free", "k,omega", "--bound", "omega=1e-20:10", "--starts", "1", NULL);
    expect_refused(&r, "1e40 rad/s with omega free down to 1e-20", must);
    run_free(&r);
    flexid(&r, "fit", path, "--set", "omega=1e-20", "--evaluate", NULL);
    expect_refused(&r, "fit --evaluate, 1e40 rad/s at omega 1e-20", must);
    run_free(&r);
    /* the same file at the reference omega is fine, and so is a peak at the limit itself */
    flexid(&r, "fit", path, "--starts", "1", "--unit", "Hz", NULL);
    expect_good(&r, "1e40 rad/s at omega 7.631");
    run_free(&r);
    snprintf(text, sizeof text, "%sa,0,60,60,t,2.7\na,0,60,60,t,1e50\nb,0,90,0,t,3\n", PEAKS_HEAD);
    tmp_text(path, sizeof path, "limit.csv", text);
    flexid(&r, "fit", path, "--evaluate", "--unit", "rad/s", NULL);
    expect_good(&r, "a peak at 1e50, the limit");
    run_free(&r);
    /* sigma has the same limit */
    tmp_text(path, sizeof path, "sigma.csv",
             "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma\na,0,60,60,t,2.7,1e300\n");
    snprintf(must, sizeof must, "%s:2:", path);
    flexid(&r, "fit", path, "--starts", "1", NULL);
    expect_refused(&r, "sigma 1e300", must);
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 5: kin bounds its deflections and, like every command, fails on a failed write.
 * ---------------------------------------------------------------------------------------- */

static void test_row05_kin_bounds_and_write_errors(void **state)
{
    (void)state;
    struct run r;
    flexid(&r, "kin", "--at", "0,0,0", "--deflect", "phz2=1e155", NULL);
    expect_refused(&r, "kin --deflect phz2=1e155", "phz2=1e155");
    run_free(&r);
    flexid(&r, "kin", "--at", "0,0,0", "--deflect", "phz2=1e6", "--deflect", "vy3=-1e6", "--format", "csv", NULL);
    expect_good(&r, "kin --deflect at the 1e6 limit");
    run_free(&r);

    static const char *const full[][16] = {
        {"kin", "--at", "0,0,0", NULL},
        {"freq", "--at", "0,60,60", NULL},
        {"sweep", "--from", "0,0,0", "--to", "0,90,0", "--steps", "3", NULL},
        {"map", "--th2", "0:10:2", "--th3", "0:10:2", NULL},
        {"bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--points", "10", NULL},
        {"simulate", "--configs", "2", NULL},
        {"sensitivity", "--at", "0,60,60", "--free", "k", NULL},
        {"design", "--free", "k", "--count", "1", "--grid", "th2=0:90:3", NULL},
        {"fit", "--algo", "help", NULL},
        {"--help", NULL},
        {"--version", NULL},
    };
    for (size_t i = 0; i < sizeof full / sizeof full[0]; i++) {
        int st = status_to_full(full[i]);
        EXPECT(st == 2, "flexid %s ... > /dev/full: exit status %d, want 2", full[i][0], st);
    }
    static const char *const commands[] = {"freq", "sweep", "kin", "fit", "simulate", "bode",
                                           "peaks", "map", "compare", "design", "sensitivity"};
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++) {
        const char *args[] = {commands[i], "--help", NULL};
        int st = status_to_full(args);
        EXPECT(st != 0 && st < 128, "flexid %s --help > /dev/full: exit status %d, want a failure", commands[i], st);
        flexid(&r, commands[i], "--help", NULL);
        CHECK(&r, r.status == 0 && r.out_len > 0, "flexid %s --help: exit status %d", commands[i], r.status);
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 6: angles beyond 1e9 degrees are refused before any output, in options and in files.
 * ---------------------------------------------------------------------------------------- */

static void test_row06_overflowing_angles(void **state)
{
    (void)state;
    struct run r;
    static const char *const cases[][12] = {
        {"sweep", "--from", "1e308,0,0", "--to", "-1e308,0,0", "--steps", "3", NULL},
        {"sweep", "--from", "0,0,0", "--to", "0,1.1e9,0", "--steps", "3", NULL},
        {"map", "--th2", "-1e308:1e308:2", "--th3", "0:10:2", NULL},
        {"map", "--th2", "0:10:2", "--th3", "0:2e9:2", NULL},
        {"design", "--free", "k", "--count", "1", "--grid", "th2=-1e308:1e308:3", NULL},
        {"freq", "--at", "0,1e308,0", NULL},
        {"bode", "--at", "0,1e308,0", "--input", "tau1", "--output", "th1", NULL},
        {"kin", "--at", "1e10,0,0", NULL},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        run_lists(&r, cases[i], NULL);
        expect_refused(&r, r.cmd, "1e9");
        run_free(&r);
    }
    /* files: a configurations list and a peaks file, FILE:LINE */
    char path[PATH_CAP], must[PATH_CAP + 32];
    tmp_text(path, sizeof path, "angles.csv", "config,theta1_deg,theta2_deg,theta3_deg\na,0,60,60\nb,0,1e308,0\n");
    snprintf(must, sizeof must, "%s:3:", path);
    static const char *const with_configs[][8] = {
        {"freq", "--configs", NULL}, {"sweep", "--configs", NULL}, {"sensitivity", "--free", "k", "--configs", NULL},
        {"simulate", "--at-configs", NULL}, {"design", "--free", "k", "--count", "1", "--candidates", NULL},
    };
    for (size_t i = 0; i < sizeof with_configs / sizeof with_configs[0]; i++) {
        const char *tail[] = {path, NULL};
        run_lists(&r, with_configs[i], tail);
        expect_refused(&r, r.cmd, must);
        run_free(&r);
    }
    char text[256];
    snprintf(text, sizeof text, "%sa,0,60,60,t,2.7\nb,0,-2e9,0,t,3\n", PEAKS_HEAD);
    tmp_text(path, sizeof path, "angles-peaks.csv", text);
    snprintf(must, sizeof must, "%s:3:", path);
    flexid(&r, "fit", path, "--starts", "1", NULL);
    expect_refused(&r, "a peaks file with theta2 -2e9", must);
    run_free(&r);
    /* the limit itself works, with finite numbers */
    flexid(&r, "sweep", "--from", "1e9,0,0", "--to", "-1e9,0,0", "--steps", "3", "--format", "csv", NULL);
    expect_good(&r, "sweep at +-1e9 degrees");
    run_free(&r);
    flexid(&r, "map", "--th2", "-1e9:1e9:2", "--th3", "0:10:2", "--format", "csv", NULL);
    expect_good(&r, "map at +-1e9 degrees");
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 7: standard input is <stdin> in messages, not the name of a temporary copy.
 * ---------------------------------------------------------------------------------------- */

static void test_row07_stdin_named(void **state)
{
    (void)state;
    static const char bad[] = "config,theta1_deg,theta2_deg,theta3_deg\na,0,abc,0\n";
    static const char *const cmds[][6] = {
        {"freq", "--configs", "-", NULL},
        {"sweep", "--configs", "-", NULL},
        {"sensitivity", "--free", "k", "--configs", "-", NULL},
    };
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        struct args a = {0};
        args_list(&a, cmds[i]);
        struct run r;
        run_args(&r, &a, bad, sizeof bad - 1);
        expect_refused(&r, r.cmd, "<stdin>:2:");
        CHECK(&r, !strstr(r.err, "flexid-configs-") && !strstr(r.err, "/tmp"), "%s: the message names a temporary file",
              r.cmd);
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 8: a long path keeps FILE:LINE in the message, whole.
 * ---------------------------------------------------------------------------------------- */

/* A directory below the temporary one whose path is about len characters; path of a file
 * `name` in it into out. */
static void long_dir(size_t len, const char *name, char *out, size_t cap)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", tmp_dir());
    while (strlen(dir) + 1 + strlen(name) < len) {   /* components of at most 200 characters */
        size_t k = len - strlen(dir) - 1 - strlen(name);
        if (k > 200)
            k = 200;
        size_t n = strlen(dir);
        dir[n++] = '/';
        memset(dir + n, 'd', k);
        dir[n + k] = '\0';
        mkdir(dir, 0700);
    }
    if (snprintf(out, cap, "%s/%s", dir, name) >= (int)cap)
        fail_msg("path of %zu characters does not fit", len);
}

static void test_row08_long_paths_keep_location(void **state)
{
    (void)state;
    static const size_t lengths[] = {130, 1000, 3500};
    for (size_t i = 0; i < sizeof lengths / sizeof lengths[0]; i++) {
        char arm[4096], peaks[4096], configs[4096], spec[4096], must[4200];
        struct run r;
        long_dir(lengths[i], "bad.arm", arm, sizeof arm);
        write_text(arm, "joint a axis=z inertia=1\nbody b mass=-1\n");
        snprintf(must, sizeof must, "%s:2:", arm);
        flexid(&r, "freq", "--arm", arm, "--at", "0", NULL);
        expect_refused(&r, "a bad arm at a long path", must);
        run_free(&r);

        long_dir(lengths[i], "bad-peaks.csv", peaks, sizeof peaks);
        write_text(peaks, "config,theta1_deg,theta2_deg,theta3_deg,family,freq\na,0,60,60,t,-1\n");
        snprintf(must, sizeof must, "%s:2:", peaks);
        flexid(&r, "fit", peaks, "--starts", "1", NULL);
        expect_refused(&r, "a bad peaks file at a long path", must);
        run_free(&r);

        long_dir(lengths[i], "bad-configs.csv", configs, sizeof configs);
        write_text(configs, "config,theta1_deg,theta2_deg,theta3_deg\na,0,x,0\n");
        snprintf(must, sizeof must, "%s:2:", configs);
        flexid(&r, "freq", "--configs", configs, NULL);
        expect_refused(&r, "a bad configurations file at a long path", must);
        run_free(&r);

        long_dir(lengths[i], "bad.fit", spec, sizeof spec);
        write_text(spec, "data x.csv\nstarts many\n");
        snprintf(must, sizeof must, "%s:2:", spec);
        flexid(&r, "fit", spec, NULL);
        expect_refused(&r, "a bad fit specification at a long path", must);
        run_free(&r);
    }
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 11: one limit of starts for the specification, the options and the library.
 * ---------------------------------------------------------------------------------------- */

static void test_row11_one_starts_limit(void **state)
{
    (void)state;
    char data[PATH_CAP], spec[PATH_CAP], must[PATH_CAP + 32];
    struct run r;
    tmp_path(data, sizeof data, "limit-peaks.csv");
    flexid(&r, "simulate", "--configs", "3", "--out", data, NULL);
    CHECK(&r, r.status == 0, "simulate for row 11: exit status %d", r.status);
    run_free(&r);
    tmp_text(spec, sizeof spec, "big-starts.fit", "data limit-peaks.csv\nstarts 100000000\n");
    snprintf(must, sizeof must, "%s:2:", spec);
    flexid(&r, "fit", spec, NULL);
    expect_refused(&r, "starts 1e8 in a spec", must);
    CHECK(&r, strstr(r.err, "100000") != NULL, "the spec's message does not name the limit 100000");
    run_free(&r);
    tmp_text(spec, sizeof spec, "over-starts.fit", "data limit-peaks.csv\nstarts 100001\n");
    snprintf(must, sizeof must, "%s:2:", spec);
    flexid(&r, "fit", spec, NULL);
    expect_refused(&r, "starts 100001 in a spec", must);
    run_free(&r);
    flexid(&r, "fit", data, "--starts", "100001", NULL);
    expect_refused(&r, "--starts 100001", "100000");
    run_free(&r);
    flexid(&r, "compare", data, "--model", "a:k", "--starts", "100001", NULL);
    expect_refused(&r, "compare --starts 100001", "100000");
    run_free(&r);
    /* the limit itself is accepted by both (no search: --evaluate) */
    tmp_text(spec, sizeof spec, "at-limit.fit", "data limit-peaks.csv\nstarts 100000\n");
    flexid(&r, "fit", spec, "--evaluate", NULL);
    expect_good(&r, "starts 100000 in a spec");
    run_free(&r);
    flexid(&r, "fit", data, "--starts", "100000", "--evaluate", NULL);
    expect_good(&r, "--starts 100000");
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Row 12: silent oddities: repeated columns, the right messages, no library noise.
 * ---------------------------------------------------------------------------------------- */

static void test_row12_silent_oddities(void **state)
{
    (void)state;
    char path[PATH_CAP], must[PATH_CAP + 64];
    struct run r;
    /* a repeated column, in every reader the commands use */
    static const struct {
        const char *file, *text, *args[8], *must;   /* must: what the message says, "twice" if NULL */
    } dup[] = {
        {"dup-peaks.csv", "config,theta1_deg,theta2_deg,theta3_deg,family,freq,freq\na,0,60,60,t,2.7,3\n",
         {"fit", "@", "--starts", "1", NULL}, NULL},
        {"dup-configs.csv", "config,theta1_deg,theta2_deg,theta2_deg,theta3_deg\na,0,60,61,60\n",
         {"freq", "--configs", "@", NULL}, NULL},
        {"dup-sweep.csv", "freq,magnitude,magnitude\n1,1,2\n2,1,2\n3,5,2\n4,1,2\n5,1,2\n6,1,2\n7,1,2\n8,1,2\n9,1,2\n",
         {"peaks", "@", "--at", "0,60,60", NULL}, "candidate magnitude columns"},
        {"dup-manifest.csv", "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,output\nt,s.csv,0,0,0,,tau1,th1,th1\n",
         {"peaks", "--campaign", "@", NULL}, NULL},
        {"dup-params.csv", "name,value,value\nk,1,2\n", {"freq", "--at", "0,60,60", "--params-in", "@", NULL}, NULL},
    };
    for (size_t i = 0; i < sizeof dup / sizeof dup[0]; i++) {
        tmp_text(path, sizeof path, dup[i].file, dup[i].text);
        const char *args[8];
        for (size_t k = 0; k < 8; k++)
            args[k] = dup[i].args[k] && !strcmp(dup[i].args[k], "@") ? path : dup[i].args[k];
        run_lists(&r, args, NULL);
        snprintf(must, sizeof must, "%s:1:", path);
        expect_refused(&r, dup[i].file, must);
        const char *word = dup[i].must ? dup[i].must : "twice";
        CHECK(&r, strstr(r.err, word) != NULL, "%s: the message does not say \"%s\"", dup[i].file, word);
        run_free(&r);
    }
    /* a fit specification: NUL byte, repeated statements */
    static const char nul[] = "data x.csv\nstarts 2\x00\nseed 1\n";
    tmp_file(path, sizeof path, "nul.fit", nul, sizeof nul - 1);
    snprintf(must, sizeof must, "%s:2: NUL byte", path);
    flexid(&r, "fit", path, NULL);
    expect_refused(&r, "a NUL in a fit specification", must);
    run_free(&r);
    static const struct {
        const char *text;
        int line;
    } twice[] = {
        {"data x.csv\nstarts 2\nstarts 3\n", 3},
        {"data x.csv\ndata y.csv\n", 2},
        {"data x.csv\nfree k\nbound k 1 2\nbound k 0.5 3\n", 4},
    };
    for (size_t i = 0; i < sizeof twice / sizeof twice[0]; i++) {
        tmp_text(path, sizeof path, "twice.fit", twice[i].text);
        snprintf(must, sizeof must, "%s:%d:", path, twice[i].line);
        flexid(&r, "fit", path, NULL);
        expect_refused(&r, "a statement given twice in a fit specification", must);
        CHECK(&r, strstr(r.err, "twice") != NULL, "spec case %zu: the message does not say twice", i);
        run_free(&r);
    }
    /* bode: the bounds its message names work, in every unit */
    flexid(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--from", "1e-100", "--to", "1e100",
           "--points", "5", "--format", "csv", NULL);
    expect_good(&r, "bode --from 1e-100 --to 1e100");
    CHECK(&r, out_lines(r.out) == 6, "bode --from 1e-100 --to 1e100: %zu lines, want a header and 5", out_lines(r.out));
    run_free(&r);
    /* below the limit: refused, the message states the limits in the unit given ... */
    char from[64] = "", to[64] = "";
    flexid(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--from", "1e-101", "--unit", "Hz", NULL);
    expect_refused(&r, "bode --from 1e-101 Hz", "Hz");
    const char *lo = strstr(r.err, "lie from ");
    if (lo)
        sscanf(lo, "lie from %63s to %63s", from, to);
    CHECK(&r, from[0] && to[0], "bode: no bounds in the message \"%s\"", r.err);
    run_free(&r);
    /* ... and those limits, as printed, work */
    if (from[0] && to[0]) {
        flexid(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "tip.at", "--from", from, "--to", to,
               "--unit", "Hz", "--points", "5", NULL);
        expect_good(&r, "bode at the bounds its message states");
        run_free(&r);
    }
    /* map: a range of one angle is refused, no PLplot message and no picture */
    char png[PATH_CAP];
    tmp_path(png, sizeof png, "degenerate.png");
    flexid(&r, "map", "--th2", "30:30:5", "--th3", "0:10:3", "--plot", png, NULL);
    expect_refused(&r, "map --th2 30:30:5 --plot", "--th2");
    CHECK(&r, !find_ci(r.err, "plplot") && !find_ci(r.err, "warning"), "map: library noise on stderr: %s", r.err);
    CHECK(&r, access(png, F_OK) != 0, "map: a picture was written for a refused range");
    run_free(&r);
    /* a narrow but real range plots without a word on stderr */
    tmp_path(png, sizeof png, "narrow.png");
    flexid(&r, "map", "--th2", "30:30.001:3", "--th3", "0:10:3", "--plot", png, NULL);
    expect_good(&r, "map over a narrow range");
    /* (a sanitizer build adds its own report of suppressions to stderr: not PLplot's) */
    CHECK(&r, !find_ci(r.err, "plplot") && !find_ci(r.err, "warning") && !find_ci(r.err, "flexid:"),
          "map over a narrow range: stderr \"%s\"", r.err);
    run_free(&r);
    end_test();
}

/* ------------------------------------------------------------------------------------------
 * Found by the CLI fuzz target: what it found, reproduced.
 * ---------------------------------------------------------------------------------------- */

static void test_fuzz_findings(void **state)
{
    (void)state;
    char data[PATH_CAP], configs[PATH_CAP];
    struct run r;
    tmp_path(data, sizeof data, "finding-peaks.csv");
    flexid(&r, "simulate", "--configs", "3", "--seed", "2", "--noise", "0.01", "--out", data, NULL);
    CHECK(&r, r.status == 0, "simulate: exit status %d", r.status);
    run_free(&r);
    /* the report's relative error of a parameter at 0 (jtip's default) was "nan%" */
    flexid(&r, "fit", data, "--evaluate", NULL);
    expect_good(&r, "fit --evaluate with jtip at 0");
    run_free(&r);
    /* simulate --at-configs wrote the rows before a bad one, then exited 2 */
    tmp_text(configs, sizeof configs, "half-bad.csv", "config,theta1_deg,theta2_deg,theta3_deg\na,0,60,60\nb,0,x,0\n");
    flexid(&r, "simulate", "--at-configs", configs, NULL);
    expect_refused(&r, "simulate --at-configs with a bad second row", ":3:");
    CHECK(&r, r.out_len == 0, "simulate --at-configs with a bad row: %zu bytes on stdout", r.out_len);
    run_free(&r);
    /* an empty output name was found only when the file was put in place, after the table */
    flexid(&r, "design", "--free", "k", "--count", "1", "--grid", "th2=0:90:3", "--out", "", NULL);
    expect_refused(&r, "design --out \"\"", "--out");
    CHECK(&r, r.out_len == 0, "design --out \"\": %zu bytes on stdout", r.out_len);
    run_free(&r);
    /* design printed log10 det(information) -inf when a free parameter enters no mode (g at
     * 0), and took a grid joint twice (the later range silently overwrote the earlier) */
    flexid(&r, "design", "--free", "g,m", "--count", "2", "--grid", "th3=0:90:3", NULL);
    expect_good(&r, "design with a parameter no mode depends on");
    run_free(&r);
    flexid(&r, "design", "--free", "k", "--count", "2", "--grid", "th3=0:90:3,th3=0:900:3", NULL);
    expect_refused(&r, "design --grid with th3 twice", "twice");
    run_free(&r);
    flexid(&r, "fit", data, "--starts", "1", "--params-out", "", NULL);
    expect_refused(&r, "fit --params-out \"\"", "--params-out");
    run_free(&r);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_row01_fit_deterministic_coupled_inertia),
        cmocka_unit_test(test_row02_set_order),
        cmocka_unit_test(test_row03_simulate_noise_limit),
        cmocka_unit_test(test_row04_huge_peak_refused),
        cmocka_unit_test(test_row05_kin_bounds_and_write_errors),
        cmocka_unit_test(test_row06_overflowing_angles),
        cmocka_unit_test(test_row07_stdin_named),
        cmocka_unit_test(test_row08_long_paths_keep_location),
        cmocka_unit_test(test_row11_one_starts_limit),
        cmocka_unit_test(test_row12_silent_oddities),
        cmocka_unit_test(test_fuzz_findings),
    };
    return cmocka_run_group_tests(tests, harness_setup, harness_teardown);
}
