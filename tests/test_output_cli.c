/* test_output_cli.c: outputs that never destroy anything (cli/output.c), through the binary: a
 * device is written into and stays a device (/dev/null, /dev/full), a symbolic link stays a
 * link and its target is updated, a FIFO is written into, `-` is standard output, an input
 * given as an output is refused before any work, a failed run replaces no output, and SIGTERM,
 * SIGINT, SIGHUP and SIGPIPE leave no temporary file. Run as root in CI, where a rename would
 * replace even /dev/full; every check also holds for another user. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "cli_harness.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define TABLE3 "datasets/table3.csv"
#define PARAMS_HEADER "name,value,stderr,initial,lower,upper"
#define RESID_HEADER "config,theta1_deg"
static const char OLD[] = "old content, kept\n";

/* A fresh directory under the test's temporary one; TMPDIR points into another, so that the
 * temporaries of device outputs can be counted too. */
static char g_tmpdir[PATH_CAP / 2];

static void pause_ms(long ms)
{
    struct timespec t = { ms / 1000, (ms % 1000) * 1000000L };
    while (nanosleep(&t, &t) != 0 && errno == EINTR) {}
}

static void fresh_dir(char *dir, size_t cap, const char *name)
{
    tmp_subdir(dir, cap, name);
}

/* Each case starts from empty directories, so that one failure does not hide in the next. */
static void clear_dirs(char *dir, size_t cap, const char *name)
{
    fresh_dir(dir, cap, name);
    tmp_subdir(g_tmpdir, sizeof g_tmpdir, "tmpdir");
}

static size_t entries(const char *dir, char **names)
{
    size_t n;
    char *list = dir_entries(dir, &n);
    if (names) *names = list;
    else free(list);
    return n;
}

/* Nothing but the expected entries in dir, and no temporary of a device output in TMPDIR. */
static void check_clean(struct run *r, const char *what, const char *dir, size_t want)
{
    char *names;
    size_t n = entries(dir, &names);
    CHECK(r, n == want, "%s: %s holds %zu entries (%s), want %zu: a temporary left behind?", what, dir, n, names, want);
    free(names);
    n = entries(g_tmpdir, &names);
    CHECK(r, n == 0, "%s: $TMPDIR %s holds %s", what, g_tmpdir, names);
    free(names);
}

static void check_text(struct run *r, const char *what, const char *path, const char *prefix)
{
    char *got = slurp(path, NULL);
    CHECK(r, got && strncmp(got, prefix, strlen(prefix)) == 0, "%s: %s holds \"%.80s\", want it to start with \"%.40s\"",
          what, path, got ? got : "(nothing)", prefix);
    free(got);
}

static int is_kind(const char *path, mode_t kind)
{
    struct stat st;
    return lstat(path, &st) == 0 && (st.st_mode & S_IFMT) == kind;
}

static int group_setup(void **state)
{
    if (harness_setup(state)) return -1;
    tmp_subdir(g_tmpdir, sizeof g_tmpdir, "tmpdir");
    setenv("TMPDIR", g_tmpdir, 1);   /* the children inherit it */
    return 0;
}

/* ---------------------------------------------------------------- devices */

static void test_devices(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], rout[PATH_CAP];
    fresh_dir(dir, sizeof dir, "devices");
    snprintf(rout, sizeof rout, "%s/r.csv", dir);
    struct run r;
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", "/dev/null", NULL);
    CHECK(&r, r.status == 0, "--params-out /dev/null: exit status %d, want 0", r.status);
    CHECK(&r, is_kind("/dev/null", S_IFCHR), "/dev/null is no longer a character device");
    run_free(&r);
    flexid(&r, "simulate", "--configs", "3", "--out", "/dev/null", NULL);
    CHECK(&r, r.status == 0 && r.out_len == 0, "simulate --out /dev/null: exit status %d, %zu bytes on stdout", r.status,
          r.out_len);
    CHECK(&r, is_kind("/dev/null", S_IFCHR), "/dev/null is no longer a character device");
    run_free(&r);
    if (access("/dev/full", W_OK) == 0) {
        /* a write error, exit 2 as for every failed write; the other output keeps its old content */
        write_text(rout, OLD);
        flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--residuals-out", rout, "--params-out", "/dev/full", NULL);
        CHECK(&r, r.status == 2, "--params-out /dev/full: exit status %d, want 2", r.status);
        CHECK(&r, strstr(r.err, "--params-out /dev/full: writing failed: No space left on device") != NULL,
              "--params-out /dev/full: stderr \"%s\"", r.err);
        CHECK(&r, is_kind("/dev/full", S_IFCHR), "/dev/full is no longer a character device");
        check_text(&r, "--params-out /dev/full beside --residuals-out", rout, OLD);
        check_clean(&r, "--params-out /dev/full", dir, 1);
        run_free(&r);
        flexid(&r, "simulate", "--configs", "3", "--out", "/dev/full", NULL);
        CHECK(&r, r.status == 2 && strstr(r.err, "writing failed"), "simulate --out /dev/full: exit status %d, stderr %s",
              r.status, r.err);
        CHECK(&r, is_kind("/dev/full", S_IFCHR), "/dev/full is no longer a character device");
        run_free(&r);
        /* a picture through a link to /dev/full: the same */
        char link[PATH_CAP];
        snprintf(link, sizeof link, "%s/full.svg", dir);
        if (symlink("/dev/full", link) == 0) {
            flexid(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--plot", link, NULL);
            CHECK(&r, r.status == 2 && strstr(r.err, "writing failed"), "--plot to /dev/full: exit status %d, stderr %s",
                  r.status, r.err);
            CHECK(&r, is_kind(link, S_IFLNK) && is_kind("/dev/full", S_IFCHR), "the link or /dev/full was replaced");
            check_clean(&r, "--plot to /dev/full", dir, 2);
            run_free(&r);
            unlink(link);
        }
    }
    end_test();
}

/* ---------------------------------------------------------------- symbolic links */

static void test_symlinks(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], other[PATH_CAP / 2], target[PATH_CAP], link[PATH_CAP], chain[PATH_CAP], dangling[PATH_CAP];
    char newfile[PATH_CAP];
    fresh_dir(dir, sizeof dir, "links");
    fresh_dir(other, sizeof other, "links-target");
    snprintf(target, sizeof target, "%s/target.csv", other);
    snprintf(link, sizeof link, "%s/link.csv", dir);
    snprintf(chain, sizeof chain, "%s/chain.csv", dir);
    snprintf(dangling, sizeof dangling, "%s/dangling.csv", dir);
    snprintf(newfile, sizeof newfile, "%s/new.csv", other);
    write_text(target, OLD);
    chmod(target, 0640);
    if (symlink(target, link) || symlink("link.csv", chain) || symlink("../links-target/new.csv", dangling))
        fail_msg("symlink: %s", strerror(errno));
    struct run r;
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", chain, NULL);
    CHECK(&r, r.status == 0, "--params-out through two links: exit status %d", r.status);
    CHECK(&r, is_kind(link, S_IFLNK) && is_kind(chain, S_IFLNK), "a link was replaced by a file");
    check_text(&r, "through two links", target, PARAMS_HEADER);
    struct stat st;
    CHECK(&r, stat(target, &st) == 0 && (st.st_mode & 07777) == 0640, "the target lost its mode 0640: %o",
          (unsigned)(st.st_mode & 07777));
    check_clean(&r, "through two links (the links' directory)", dir, 3);
    check_clean(&r, "through two links (the target's directory)", other, 1);
    run_free(&r);
    /* a link to a file not there yet: the file is made where the link points */
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--residuals-out", dangling, NULL);
    CHECK(&r, r.status == 0, "--residuals-out on a dangling link: exit status %d", r.status);
    CHECK(&r, is_kind(dangling, S_IFLNK), "the dangling link was replaced by a file");
    check_text(&r, "a dangling link", newfile, RESID_HEADER);
    check_clean(&r, "a dangling link", other, 2);
    run_free(&r);
    /* a picture through a link */
    char pic[PATH_CAP], piclink[PATH_CAP];
    snprintf(pic, sizeof pic, "%s/bode.svg", other);
    snprintf(piclink, sizeof piclink, "%s/bode.svg", dir);
    if (symlink(pic, piclink)) fail_msg("symlink: %s", strerror(errno));
    flexid(&r, "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--plot", piclink, NULL);
    CHECK(&r, r.status == 0, "--plot through a link: exit status %d", r.status);
    CHECK(&r, is_kind(piclink, S_IFLNK) && is_kind(pic, S_IFREG), "--plot replaced the link");
    check_text(&r, "--plot through a link", pic, "<?xml");
    check_clean(&r, "--plot through a link", other, 3);
    run_free(&r);
    end_test();
}

/* ---------------------------------------------------------------- a FIFO */

/* A reader of path (a FIFO) that copies what it gets into copy; its pid. */
static pid_t fifo_reader(const char *path, const char *copy)
{
    pid_t pid = fork();
    if (pid == 0) {
        int in = open(path, O_RDONLY), out = open(copy, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        char buf[4096];
        ssize_t n;
        while (in >= 0 && out >= 0 && (n = read(in, buf, sizeof buf)) > 0)
            if (write(out, buf, (size_t)n) != n) _exit(1);
        _exit(in >= 0 && out >= 0 ? 0 : 1);
    }
    return pid;
}

static void test_fifo(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], fifo[PATH_CAP], copy[PATH_CAP], plain[PATH_CAP];
    fresh_dir(dir, sizeof dir, "fifo");
    snprintf(fifo, sizeof fifo, "%s/fifo", dir);
    snprintf(copy, sizeof copy, "%s/copy.csv", dir);
    snprintf(plain, sizeof plain, "%s/plain.csv", dir);
    if (mkfifo(fifo, 0600)) fail_msg("mkfifo: %s", strerror(errno));
    struct run r;
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", plain, NULL);
    CHECK(&r, r.status == 0, "fit --params-out FILE: exit status %d", r.status);
    run_free(&r);
    pid_t reader = fifo_reader(fifo, copy);
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", fifo, NULL);
    int st = 0;
    waitpid(reader, &st, 0);
    CHECK(&r, r.status == 0, "--params-out FIFO: exit status %d", r.status);
    CHECK(&r, WIFEXITED(st) && WEXITSTATUS(st) == 0, "the FIFO's reader failed");
    CHECK(&r, is_kind(fifo, S_IFIFO), "the FIFO was replaced");
    char *a = slurp(plain, NULL), *b = slurp(copy, NULL);
    CHECK(&r, a && b && strcmp(a, b) == 0 && strncmp(a, PARAMS_HEADER, strlen(PARAMS_HEADER)) == 0,
          "through the FIFO:\n%s\nto a file:\n%s", b ? b : "(nothing)", a ? a : "(nothing)");
    free(a);
    free(b);
    check_clean(&r, "--params-out FIFO", dir, 3);
    run_free(&r);
    end_test();
}

/* ---------------------------------------------------------------- `-` */

static void test_dash(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], pout[PATH_CAP];
    fresh_dir(dir, sizeof dir, "dash");
    snprintf(pout, sizeof pout, "%s/p.csv", dir);
    int had_dash = access("-", F_OK) == 0;
    struct run r, f;
    flexid(&f, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", pout, NULL);
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", "-", NULL);
    char *p = slurp(pout, NULL);
    CHECK(&r, r.status == 0 && p && strcmp(r.out, p) == 0, "--params-out - (exit %d) is not the file's content:\n%s\nfile:\n%s",
          r.status, r.out, p ? p : "(none)");
    CHECK(&r, had_dash || access("-", F_OK) != 0, "a file named - was written");
    free(p);
    run_free(&r);
    run_free(&f);
    /* simulate --out - is its standard output */
    flexid(&f, "simulate", "--configs", "4", "--seed", "3", NULL);
    flexid(&r, "simulate", "--configs", "4", "--seed", "3", "--out", "-", NULL);
    CHECK(&r, r.status == 0 && f.status == 0 && strcmp(r.out, f.out) == 0, "simulate --out - differs from simulate");
    run_free(&r);
    run_free(&f);
    /* refused: beside the command's own output, or twice; a picture on stdout */
    static const struct {
        const char *args[14];
        const char *must;
    } refused[] = {
        { { "fit", TABLE3, "--starts", "2", "--params-out", "-" }, "--params-out -: standard output already carries the report" },
        { { "fit", TABLE3, "--quiet", "--params-out", "-", "--residuals-out", "-" },
          "--params-out - and --residuals-out -: both on standard output" },
        { { "fit", TABLE3, "--quiet", "--params-out", "/dev/stdout", "--residuals-out", "-" }, "both on standard output" },
        { { "design", "--free", "k,m", "--count", "3", "--grid", "th2=20:160:4,th3=-120:120:4", "--out", "-" },
          "--out -: standard output already carries the design" },
        { { "bode", "--at", "0,60,60", "--input", "tau1", "--output", "th1", "--plot", "-" }, "--plot -" },
    };
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        run_lists(&r, refused[i].args, NULL);
        CHECK(&r, r.status == 2, "exit status %d, want 2", r.status);
        CHECK(&r, strstr(r.err, refused[i].must) != NULL, "stderr does not say \"%s\": %s", refused[i].must, r.err);
        CHECK(&r, r.out_len == 0, "output on stdout despite the refusal: %.200s", r.out);
        run_free(&r);
    }
    CHECK(NULL, had_dash || access("-", F_OK) != 0, "a file named - was written");
    end_test();
}

/* ---------------------------------------------------------------- inputs */

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void copy_file(const char *from, const char *to)
{
    size_t n;
    char *text = slurp(from, &n);
    if (!text || !write_file(to, text, n)) fail_msg("cannot copy %s to %s", from, to);
    free(text);
}

static void test_inputs(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], data[PATH_CAP], hard[PATH_CAP], alias[PATH_CAP], dotted[PATH_CAP], arm[PATH_CAP], spec[PATH_CAP];
    char configs[PATH_CAP], pout[PATH_CAP];
    fresh_dir(dir, sizeof dir, "inputs");
    snprintf(data, sizeof data, "%s/d.csv", dir);
    snprintf(hard, sizeof hard, "%s/hard.csv", dir);
    snprintf(alias, sizeof alias, "%s/alias.csv", dir);
    snprintf(dotted, sizeof dotted, "%s/../inputs/./d.csv", dir);
    snprintf(arm, sizeof arm, "%s/a.arm", dir);
    snprintf(spec, sizeof spec, "%s/s.fit", dir);
    snprintf(configs, sizeof configs, "%s/c.csv", dir);
    snprintf(pout, sizeof pout, "%s/p.csv", dir);
    copy_file(TABLE3, data);
    copy_file("arms/reference.arm", arm);
    write_text(spec, "data d.csv\nfree k,m\n");
    write_text(configs, "config,theta1_deg,theta2_deg,theta3_deg\nc1,0,40,50\nc2,0,80,20\n");
    if (link(data, hard) || symlink("d.csv", alias)) fail_msg("link: %s", strerror(errno));
    char *before = slurp(data, NULL), *arm_before = slurp(arm, NULL), *cfg_before = slurp(configs, NULL);
    static const char *const SLOW[] = { "--starts", "100000", NULL };   /* would run for minutes */
    struct {
        const char *what;
        const char *args[12];
        const char *must[3];
        int stdin_data;
    } cases[] = {
        { "the data file", { "fit", data, "--residuals-out", data }, { "--residuals-out", "is the same file as the data file" }, 0 },
        { "a hard link", { "fit", data, "--params-out", hard }, { hard, "the data file" }, 0 },
        { "a symbolic link", { "fit", data, "--params-out", alias }, { alias, "the data file" }, 0 },
        { "another spelling", { "fit", data, "--residuals-out", dotted }, { "the data file" }, 0 },
        { "standard input", { "fit", "-", "--quiet", "--residuals-out", data }, { "the data file <stdin>" }, 1 },
        { "the arm", { "fit", data, "--arm", arm, "--quiet", "--params-out", arm }, { "--params-out", "same file as --arm" }, 0 },
        { "a specification's data", { "fit", spec, "--quiet", "--params-out", data }, { "the data file" }, 0 },
        { "the specification", { "fit", spec, "--quiet", "--params-out", spec }, { "the fit specification" }, 0 },
        { "simulate --at-configs", { "simulate", "--at-configs", configs, "--out", configs }, { "--out", "--at-configs" }, 0 },
        { "design --candidates", { "design", "--free", "k,m", "--count", "1", "--candidates", configs, "--out", configs },
          { "--candidates" }, 0 },
        { "two outputs on one file", { "fit", data, "--quiet", "--params-out", pout, "--residuals-out", pout },
          { "--params-out", "--residuals-out", "are the same file" }, 0 },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct args a = { 0 };
        args_list(&a, cases[i].args);
        if (!strcmp(cases[i].args[0], "fit")) args_list(&a, SLOW);
        struct run r;
        double t0 = now();
        if (cases[i].stdin_data) run_args_from(&r, &a, data);
        else run_args(&r, &a, NULL, 0);
        double dt = now() - t0;
        set_ctx("%s", cases[i].what);
        CHECK(&r, r.status == 2, "exit status %d, want 2", r.status);
        for (int k = 0; k < 3 && cases[i].must[k]; k++)
            CHECK(&r, strstr(r.err, cases[i].must[k]) != NULL, "stderr does not name \"%s\": %s", cases[i].must[k], r.err);
        CHECK(&r, strstr(r.err, "an output never replaces an input") || strstr(r.err, "are the same file"),
              "no reason given: %s", r.err);
        CHECK(&r, dt < 5, "refused after %.1f s: not before the work", dt);
        char *d = slurp(data, NULL), *m = slurp(arm, NULL), *c = slurp(configs, NULL);
        CHECK(&r, d && !strcmp(d, before) && m && !strcmp(m, arm_before) && c && !strcmp(c, cfg_before),
              "an input was changed");
        CHECK(&r, is_kind(alias, S_IFLNK), "the symbolic link was replaced");
        free(d);
        free(m);
        free(c);
        check_clean(&r, cases[i].what, dir, 6);
        run_free(&r);
    }
    set_ctx("%s", "");
    free(before);
    free(arm_before);
    free(cfg_before);
    end_test();
}

/* A campaign's sweeps are inputs too (known only from its manifest); a sweep without a unit in
 * its header or the manifest is refused, not read as normalized. */
static void test_campaign_inputs(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], sweep[PATH_CAP], manifest[PATH_CAP], nounit[PATH_CAP], peaks[PATH_CAP];
    fresh_dir(dir, sizeof dir, "campaign");
    snprintf(sweep, sizeof sweep, "%s/s1.csv", dir);
    snprintf(manifest, sizeof manifest, "%s/m.csv", dir);
    snprintf(nounit, sizeof nounit, "%s/nounit.csv", dir);
    snprintf(peaks, sizeof peaks, "%s/peaks.csv", dir);
    struct run r;
    flexid(&r, "simulate", "--sweep", "--at", "0,60,60", "--input", "tau1", "--output", "tip.at", "--from", "1", "--to",
           "25", "--points", "400", "--unit", "hz", "--out", sweep, NULL);
    if (!CHECK(&r, r.status == 0, "simulate --sweep: exit status %d", r.status)) { run_free(&r); end_test(); return; }
    run_free(&r);
    write_text(manifest, "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,unit\nt1,s1.csv,0,60,60,,tau1,tip.at,Hz\n");
    write_text(nounit, "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt1,s1.csv,0,60,60,,tau1,tip.at\n");
    char *sweep_before = slurp(sweep, NULL), *manifest_before = slurp(manifest, NULL);
    /* M, S, N, P in args stand for the manifest, the sweep, the manifest without units, a new file */
    struct {
        const char *args[10];
        char must[3 * PATH_CAP];
    } refused[] = {
        { { "peaks", "--campaign", "M", "--out", "S" }, "" },
        { { "peaks", "--campaign", "M", "--out", "M" }, "" },
        { { "fit", "--campaign", "M", "--quiet", "--starts", "2", "--arm-out", "S" }, "" },
        { { "fit", "--campaign", "M", "--quiet", "--starts", "2", "--configs-out", "M" }, "" },
        { { "peaks", "--campaign", "N", "--out", "P" }, "" },
    };
    snprintf(refused[0].must, sizeof refused[0].must, "--out %s is the same file as the sweep of test t1 %s", sweep, sweep);
    snprintf(refused[1].must, sizeof refused[1].must, "--out %s is the same file as the campaign manifest %s", manifest,
             manifest);
    snprintf(refused[2].must, sizeof refused[2].must, "--arm-out %s is the same file as the sweep of test t1", sweep);
    snprintf(refused[3].must, sizeof refused[3].must, "--configs-out %s is the same file as the campaign manifest", manifest);
    snprintf(refused[4].must, sizeof refused[4].must, "%s:2: test t1: %s:", nounit, sweep);
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        struct args a = { 0 };
        const char *must = refused[i].must;
        for (size_t j = 0; refused[i].args[j]; j++) {
            const char *v = refused[i].args[j];
            args_add(&a, !strcmp(v, "M") ? manifest : !strcmp(v, "S") ? sweep : !strcmp(v, "N") ? nounit : !strcmp(v, "P") ? peaks : v,
                     NULL);
        }
        run_args(&r, &a, NULL, 0);
        set_ctx("%s", r.cmd);
        CHECK(&r, r.status == 2, "exit status %d, want 2", r.status);
        CHECK(&r, strstr(r.err, must) != NULL, "stderr does not hold \"%s\": %s", must, r.err);
        char *sw = slurp(sweep, NULL), *ma = slurp(manifest, NULL);
        CHECK(&r, sw && !strcmp(sw, sweep_before) && ma && !strcmp(ma, manifest_before), "an input was changed");
        free(sw);
        free(ma);
        check_clean(&r, "a campaign's inputs", dir, 3);
        run_free(&r);
    }
    set_ctx("%s", "");
    /* the sweep without a unit says so: no frequency unit, and none given */
    flexid(&r, "peaks", "--campaign", nounit, NULL);
    CHECK(&r, r.status == 2 && strstr(r.err, "gives no frequency unit and none was given"), "no unit anywhere: %s", r.err);
    run_free(&r);
    /* and a good one writes the merged peaks on --out, or on standard output with - */
    struct run f;
    flexid(&r, "peaks", "--campaign", manifest, "--out", peaks, NULL);
    flexid(&f, "peaks", "--campaign", manifest, "--out", "-", NULL);
    char *p = slurp(peaks, NULL);
    CHECK(&r, r.status == 0 && f.status == 0 && p && !strcmp(p, f.out) && strstr(p, ",Hz,t1,tau1,tip.at,"),
          "--out and --out - differ, or no Hz peaks of t1:\n%s\n%s", p ? p : "(none)", f.out);
    free(p);
    run_free(&r);
    run_free(&f);
    free(sweep_before);
    free(manifest_before);
    end_test();
}

/* ---------------------------------------------------------------- a failed run */

static void test_failed_run(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], pout[PATH_CAP], sub[PATH_CAP], rout[PATH_CAP];
    fresh_dir(dir, sizeof dir, "failed");
    snprintf(pout, sizeof pout, "%s/p.csv", dir);
    snprintf(rout, sizeof rout, "%s/r.csv", dir);
    snprintf(sub, sizeof sub, "%s/sub", dir);
    if (mkdir(sub, 0700)) fail_msg("mkdir: %s", strerror(errno));
    struct run r;
    /* a directory as the second output: refused before the work, the first output untouched */
    write_text(pout, OLD);
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", pout, "--residuals-out", sub, NULL);
    CHECK(&r, r.status == 2 && strstr(r.err, "--residuals-out") && strstr(r.err, "is a directory"),
          "a directory as the second output: exit status %d, stderr %s", r.status, r.err);
    check_text(&r, "a directory as the second output", pout, OLD);
    check_clean(&r, "a directory as the second output", dir, 2);
    run_free(&r);
    /* the same as the first output */
    flexid(&r, "simulate", "--configs", "2", "--out", sub, NULL);
    CHECK(&r, r.status == 2 && strstr(r.err, "is a directory"), "simulate --out DIR: exit status %d, stderr %s", r.status,
          r.err);
    run_free(&r);
    /* a write that fails when the outputs are put in place: none is replaced */
    if (access("/dev/full", W_OK) == 0) {
        write_text(rout, OLD);
        char pic[PATH_CAP];
        snprintf(pic, sizeof pic, "%s/full.png", dir);
        if (symlink("/dev/full", pic)) fail_msg("symlink: %s", strerror(errno));
        flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", pout, "--residuals-out", rout, "--plot", pic,
               NULL);
        CHECK(&r, r.status == 2 && strstr(r.err, "writing failed"), "a picture on /dev/full: exit status %d, stderr %s",
              r.status, r.err);
        check_text(&r, "a picture on /dev/full", pout, OLD);
        check_text(&r, "a picture on /dev/full", rout, OLD);
        check_clean(&r, "a picture on /dev/full", dir, 4);
        run_free(&r);
        unlink(pic);
    }
    /* the report cannot be written: no output is replaced either */
    if (access("/dev/full", W_OK) == 0) {
        struct args a = { 0 };
        args_add(&a, "sh", "-c", "\"$0\" fit " TABLE3 " --starts 2 --params-out \"$1\" > /dev/full", NULL);
        const char *bin = getenv("FLEXID") && *getenv("FLEXID") ? getenv("FLEXID") : "build/flexid";
        args_add(&a, bin, pout, NULL);
        pid_t pid = fork();
        if (pid == 0) {
            int null = open("/dev/null", O_WRONLY);
            dup2(null, 2);
            execvp("sh", (char *const *)a.v);
            _exit(127);
        }
        int st = 0;
        waitpid(pid, &st, 0);
        CHECK(NULL, WIFEXITED(st) && WEXITSTATUS(st) == 2, "the report on /dev/full: exit status %d, want 2",
              WIFEXITED(st) ? WEXITSTATUS(st) : -1);
        check_text(NULL, "the report on /dev/full", pout, OLD);
    }
    /* a replaced file keeps its mode */
    chmod(pout, 0604);
    flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", pout, NULL);
    struct stat st;
    CHECK(&r, r.status == 0 && stat(pout, &st) == 0 && (st.st_mode & 07777) == 0604, "exit %d, mode %o after a replace",
          r.status, (unsigned)(st.st_mode & 07777));
    check_text(&r, "a good run", pout, PARAMS_HEADER);
    run_free(&r);
    if (geteuid() != 0) {   /* root may write anything: this check is for other users */
        chmod(pout, 0444);
        flexid(&r, "fit", TABLE3, "--quiet", "--starts", "2", "--params-out", pout, NULL);
        CHECK(&r, r.status == 2 && strstr(r.err, "not writable"), "a read-only output: exit %d, stderr %s", r.status, r.err);
        run_free(&r);
    }
    end_test();
}

/* ---------------------------------------------------------------- signals */

/* flexid with args, stdout to out_fd (or /dev/null), stderr to /dev/null, SIGPIPE default or
 * ignored. */
static pid_t spawn(const char *const *args, int out_fd, int ignore_pipe)
{
    const char *bin = getenv("FLEXID") && *getenv("FLEXID") ? getenv("FLEXID") : "build/flexid";
    const char *argv[32] = { bin };
    for (int i = 0; args[i] && i < 30; i++) argv[i + 1] = args[i];
    pid_t pid = fork();
    if (pid == 0) {
        int null = open("/dev/null", O_RDWR);
        dup2(out_fd >= 0 ? out_fd : null, 1);
        dup2(null, 2);
        dup2(null, 0);
        signal(SIGPIPE, ignore_pipe ? SIG_IGN : SIG_DFL);
        alarm(60);
        execv(bin, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

/* Waits (up to 20 s) until dir holds a temporary file; 1 when it does. */
static int wait_for_temporary(const char *dir)
{
    for (int i = 0; i < 2000; i++) {
        char *names;
        entries(dir, &names);
        int found = strstr(names, ".tmp") != NULL;
        free(names);
        if (found) return 1;
        pause_ms(10);
    }
    return 0;
}

static void test_signals(void **state)
{
    (void)state;
    char dir[PATH_CAP / 2], pout[PATH_CAP], rout[PATH_CAP], pic[PATH_CAP], big[PATH_CAP], fifo[PATH_CAP];
    fresh_dir(dir, sizeof dir, "signals");
    snprintf(pout, sizeof pout, "%s/p.csv", dir);
    snprintf(rout, sizeof rout, "%s/r.csv", dir);
    snprintf(pic, sizeof pic, "%s/s.svg", dir);
    tmp_path(big, sizeof big, "big-configs.csv");
    /* a long search, killed while its temporaries exist */
    static const int SIGS[] = { SIGTERM, SIGINT, SIGHUP };
    for (size_t k = 0; k < sizeof SIGS / sizeof SIGS[0]; k++) {
        clear_dirs(dir, sizeof dir, "signals");
        const char *args[] = { "fit", TABLE3, "--quiet", "--starts", "100000", "--params-out", pout, "--residuals-out", rout, NULL };
        pid_t pid = spawn(args, -1, 0);
        int seen = wait_for_temporary(dir);
        kill(pid, SIGS[k]);
        if (SIGS[k] == SIGINT) {   /* fit's first Ctrl-C stops the search; the second ends it */
            pause_ms(1);
            kill(pid, SIGINT);
        }
        int st = 0;
        waitpid(pid, &st, 0);
        set_ctx("fit --starts 100000, signal %d", SIGS[k]);
        CHECK(NULL, seen, "no temporary file seen while the fit ran");
        if (SIGS[k] == SIGINT && WIFEXITED(st)) {
            /* the first Ctrl-C ended the search before the second came: the best point found is
             * written (exit 0), or, stopped before any start finished, nothing (exit 1) */
            CHECK(NULL, WEXITSTATUS(st) <= 1, "stopped by Ctrl-C: exit status %d", WEXITSTATUS(st));
            check_clean(NULL, "fit stopped by Ctrl-C", dir, WEXITSTATUS(st) == 0 ? 2 : 0);
            unlink(pout);
            unlink(rout);
        } else {
            CHECK(NULL, WIFSIGNALED(st) && WTERMSIG(st) == SIGS[k], "did not die of signal %d (status %#x)", SIGS[k], st);
            check_clean(NULL, "fit killed", dir, 0);
        }
    }
    set_ctx("%s", "");
    /* SIGPIPE: a long output into a pipe whose reader leaves, a picture still to come */
    FILE *fp = fopen(big, "w");
    fputs("config,theta1_deg,theta2_deg,theta3_deg\n", fp);
    for (int i = 0; i < 600; i++) fprintf(fp, "c%d,0,%d,%d\n", i, 10 + i % 150, 20 + i % 130);   /* 130 kB of rows: more than a pipe holds */
    fclose(fp);
    const char *sweep[] = { "sweep", "--configs", big, "--format", "csv", "--plot", pic, NULL };
    for (int ignore = 0; ignore < 2; ignore++) {
        clear_dirs(dir, sizeof dir, "signals");
        int p[2];
        /* close-on-exec: the child must not hold the read end, or no write would ever fail */
        if (pipe(p) || fcntl(p[0], F_SETFD, FD_CLOEXEC) || fcntl(p[1], F_SETFD, FD_CLOEXEC)) fail_msg("pipe");
        pid_t pid = spawn(sweep, p[1], ignore);
        close(p[1]);
        char c;
        ssize_t got = read(p[0], &c, 1);
        close(p[0]);
        int st = 0;
        waitpid(pid, &st, 0);
        CHECK(NULL, got == 1, "no output from sweep");
        if (ignore)   /* SIGPIPE ignored: the write error, exit 2 */
            CHECK(NULL, WIFEXITED(st) && WEXITSTATUS(st) == 2, "SIGPIPE ignored: status %#x, want exit 2", st);
        else
            CHECK(NULL, WIFSIGNALED(st) && WTERMSIG(st) == SIGPIPE, "reader gone: status %#x, want SIGPIPE", st);
        check_clean(NULL, ignore ? "EPIPE" : "SIGPIPE", dir, 0);
    }
    /* a FIFO nobody reads: the command waits to write it, a temporary in $TMPDIR meanwhile */
    clear_dirs(dir, sizeof dir, "signals");
    snprintf(fifo, sizeof fifo, "%s/fifo", dir);
    if (mkfifo(fifo, 0600)) fail_msg("mkfifo: %s", strerror(errno));
    const char *sim[] = { "simulate", "--configs", "5", "--out", fifo, NULL };
    pid_t pid = spawn(sim, -1, 0);
    int seen = 0;
    for (int i = 0; i < 2000 && !seen; i++) {
        seen = entries(g_tmpdir, NULL) > 0;
        if (!seen) pause_ms(10);
    }
    pause_ms(100);
    kill(pid, SIGTERM);
    int st = 0;
    waitpid(pid, &st, 0);
    CHECK(NULL, seen, "no temporary in $TMPDIR while the FIFO waited");
    CHECK(NULL, WIFSIGNALED(st) && WTERMSIG(st) == SIGTERM, "status %#x, want SIGTERM", st);
    CHECK(NULL, is_kind(fifo, S_IFIFO), "the FIFO was replaced");
    check_clean(NULL, "SIGTERM while a FIFO waits", dir, 1);
    end_test();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_devices),
        cmocka_unit_test(test_symlinks),
        cmocka_unit_test(test_fifo),
        cmocka_unit_test(test_dash),
        cmocka_unit_test(test_inputs),
        cmocka_unit_test(test_campaign_inputs),
        cmocka_unit_test(test_failed_run),
        cmocka_unit_test(test_signals),
    };
    return cmocka_run_group_tests(tests, group_setup, harness_teardown);
}
