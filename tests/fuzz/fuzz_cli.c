/* fuzz_cli.c: every flexid command on arguments from the input. The input's lines are the
 * command and its arguments, up to a line "%%"; what follows is the content of a file that
 * the arguments name as @file.EXT (the extension picks the reader: .csv, .fit, .arm). The
 * arguments @arm, @inertia, @peaks, @configs, @sweep, @spec, @params and @campaign name
 * small good files (files[] below, made once per process, several by the commands).
 *
 * Besides crashes and sanitizer reports, a finding is: an exit status other than 0, 1 or 2;
 * NaN or infinity on stdout or in a file it wrote (pictures, reports, arms, `#` comments and
 * NAME=inf aside: inf is a legal value, a rigid gear); data on stdout with exit status 2 (bad
 * input prints nothing). A finding's report goes to stderr, which libFuzzer's -close_fd_mask
 * hides: replay the input (build/replay_cli FILE) to read it.
 * The work per input is bounded: the slow commands get small defaults that come before the
 * input's own arguments (a later option wins), and an input whose size option (starts, steps,
 * grid points...) is beyond its cap is skipped. No argument may hold a '/', so whatever a
 * command writes lands in a scratch directory, emptied after every input.
 *
 * A new command is one line of commands[]; a new reader, a line of files[] (or @file.EXT).
 * FUZZ_CLI_VERBOSE=1 in the environment prints what each input ran and how it ended. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE   /* strcasestr */
#endif
#include "commands.h"
#include "flex.h"
#include "fuzz_util.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <string.h>
#include <sys/stat.h>

enum { MAX_ARGS = 32, MAX_TOKEN = 200, MAX_CAPS = 6, DIR_LEN = 1024 };

/* A size option and its cap: INT its value, GRID the N of every FROM:TO:N of a list. */
typedef enum { CAP_INT, CAP_GRID } cap_kind;
typedef struct {
    const char *option;   /* without the dashes; an abbreviation of it counts too */
    long cap;
    cap_kind kind;
} size_cap;

static const struct {
    const char *name;
    int (*run)(int, char **);
    const char *defaults;   /* space-separated, put before the input's arguments */
    size_cap caps[MAX_CAPS];
} commands[] = {
    { "freq", cmd_freq, "", { { 0 } } },
    { "sweep", cmd_sweep, "", { { "steps", 40, CAP_INT } } },
    { "kin", cmd_kin, "", { { 0 } } },
    { "fit", cmd_fit, "--starts 2 --maxeval 300 --threads 1",
      { { "starts", 4, CAP_INT }, { "maxeval", 600, CAP_INT }, { "bootstrap", 3, CAP_INT }, { "threads", 2, CAP_INT } } },
    { "simulate", cmd_simulate, "--points 64",
      { { "configs", 12, CAP_INT }, { "points", 256, CAP_INT } } },
    { "bode", cmd_bode, "--points 64", { { "points", 256, CAP_INT } } },
    { "peaks", cmd_peaks, "", { { 0 } } },
    { "map", cmd_map, "", { { "th2", 6, CAP_GRID }, { "th3", 6, CAP_GRID } } },
    { "compare", cmd_compare, "--starts 2 --threads 1", { { "starts", 3, CAP_INT }, { "threads", 2, CAP_INT } } },
    { "design", cmd_design, "", { { "count", 4, CAP_INT }, { "grid", 6, CAP_GRID } } },
    { "sensitivity", cmd_sensitivity, "", { { 0 } } },
};
enum { NCOMMANDS = sizeof commands / sizeof commands[0] };

/* The good files, in order (a file may be made by a command from the ones before it): text,
 * or the arguments of a command whose output is the file (@NAME as in the inputs). */
static const struct {
    const char *name;   /* @name in the inputs; the file is in/name.EXT */
    const char *file;
    const char *text;   /* NULL: the reference arm */
    const char *made_by;
} files[] = {
    { "arm", "arm.arm", NULL, NULL },
    { "inertia", "inertia.arm",
      "param k 1\nparam kt 0.75\nparam m 0.3846\nparam ja 0.02\nparam jb 0.04\nparam jc 0.01\n"
      "joint th1 axis=z inertia=0.01342\nrigid z=1\njoint th2 axis=y offset=-90 inertia=0.03728\n"
      "flex 2 length=1 kb=k kt=kt\nbody elbow mass=m\njoint th3 axis=y inertia=0.01342\n"
      "flex 3 length=1 kb=1 kt=1\nbody tip mass=1 ixx=ja iyy=jb izz=jb ixy=jc\n", NULL },
    { "configs", "configs.csv", "config,theta1_deg,theta2_deg,theta3_deg,lock\na,0,60,60,\nb,10,90,0,3\nc,0,45,90,\n", NULL },
    { "peaks", "peaks.csv", NULL, "simulate --configs 3 --seed 2 --noise 0.01 --out peaks.csv" },
    { "sweep", "sweep.csv", NULL, "simulate --sweep --at 0,60,60 --input tau1 --output tip.at --points 80 --noise 0.01 --out sweep.csv" },
    { "spec", "spec.fit", "data peaks.csv\nfree k,m\nstarts 2\nseed 3\n", NULL },
    { "params", "params.csv", NULL, "fit @peaks --free k,m --starts 1 --quiet --params-out params.csv" },
    { "campaign", "campaign.csv",
      "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,unit,exclude\n"
      "t1,sweep.csv,0,60,60,,tau1,tip.at,norm,\nt2,sweep.csv,0,60,60,2,tau1,tip.at,norm,5-6\n", NULL },
};
enum { NFILES = sizeof files / sizeof files[0] };

/* the scratch directory's paths (DIR_LEN: room for TMPDIR and what follows) */
static char in_dir[DIR_LEN + 16], work_dir[DIR_LEN + 16], out_path[DIR_LEN + 16], err_path[DIR_LEN + 16];
static char file_path[NFILES][DIR_LEN + 64];

static void die(const char *what)
{
    fprintf(stderr, "fuzz_cli: %s\n", what);
    abort();
}

static void write_text(const char *path, const char *text, size_t len)
{
    FILE *fp = fopen(path, "wb");
    if (!fp || (len && fwrite(text, 1, len, fp) != len) || fclose(fp) != 0) die("cannot write a scratch file");
}

static int nonfinite_token(const char *s);

/* A written arm description (--arm-out) may say inf: a rigid gear. It is one if it reads back. */
static int is_arm(const char *text, size_t len)
{
    flex_arm *arm = flex_arm_new();
    int ok = arm && flex_arm_read(arm, text, len, "written.arm") == FLEX_OK;
    flex_arm_free(arm);
    return ok;
}

/* Empty the working directory, so that what a command wrote cannot reach the next input; the
 * name of a written file (not a picture) with NaN or infinity in it into bad (or ""). */
static void clean_work_dir(char *bad, size_t badlen)
{
    DIR *d = opendir(work_dir);
    if (!d) die("cannot read the scratch directory");
    char path[DIR_LEN + 256 + 16];
    bad[0] = '\0';
    for (struct dirent *e; (e = readdir(d));) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        snprintf(path, sizeof path, "%s/%s", work_dir, e->d_name);
        /* pictures, and reports (HTML: their tables list every parameter, inf for a rigid gear) */
        const char *dot = strrchr(e->d_name, '.');
        int skip = dot && (!strcmp(dot, ".png") || !strcmp(dot, ".svg") || !strcmp(dot, ".html"));
        FILE *fp = skip || bad[0] ? NULL : fopen(path, "rb");
        if (fp) {
            static char text[1 << 20];
            size_t got = fread(text, 1, sizeof text - 1, fp);
            text[got] = '\0';
            fclose(fp);
            if (memchr(text, '\0', got) == NULL && nonfinite_token(text) && !is_arm(text, got))
                snprintf(bad, badlen, "%s", e->d_name);
        }
        unlink(path);
    }
    closedir(d);
}

/* NaN or infinity as a token (a word of letters, any case, any sign) on a line that is not a
 * `#` comment, other than NAME=inf: provenance echoes the inputs, and inf is a parameter's
 * legal value (a rigid gear, kg1=inf), which reports and arm files repeat. */
static int nonfinite_token(const char *s)
{
    int comment = s[0] == '#';
    for (const char *p = s; *p;) {
        if (*p == '\n') { comment = p[1] == '#'; p++; continue; }
        if (!isalpha((unsigned char)*p)) { p++; continue; }
        const char *q = p;
        while (isalpha((unsigned char)*q)) q++;
        size_t n = (size_t)(q - p);
        int inf = n == 3 && !strncasecmp(p, "inf", 3), assigned = inf && p > s && p[-1] == '=';
        if (!comment && !assigned && (inf || (n == 3 && !strncasecmp(p, "nan", 3)) || (n == 8 && !strncasecmp(p, "infinity", 8))))
            return 1;
        p = q;
    }
    return 0;
}

static size_t data_lines(const char *s)
{
    size_t n = 0;
    for (const char *p = s; *p;) {
        const char *e = strchr(p, '\n');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        size_t k = strspn(p, " \t\r");
        n += k < len;
        p += len + (e != NULL);
    }
    return n;
}

static char *slurp_fd(int fd)
{
    off_t len = lseek(fd, 0, SEEK_END);
    char *s = malloc((size_t)(len > 0 ? len : 0) + 1);
    if (!s) die("out of memory");
    ssize_t got = len > 0 ? pread(fd, s, (size_t)len, 0) : 0;
    s[got > 0 ? got : 0] = '\0';
    return s;
}

/* Run one command with stdout and stderr captured; returns its exit status. */
static int run_captured(int c, int argc, char **argv, char **out, char **err)
{
    static int out_fd = -1, err_fd = -1, here = -1;
    if (out_fd < 0) {
        out_fd = open(out_path, O_RDWR | O_CREAT | O_TRUNC, 0600);
        err_fd = open(err_path, O_RDWR | O_CREAT | O_TRUNC, 0600);
        here = open(".", O_RDONLY | O_DIRECTORY);
        if (out_fd < 0 || err_fd < 0 || here < 0) die("cannot open the capture files");
    }
    /* emptied and rewound: the descriptors that stdout and stderr get share this offset */
    if (ftruncate(out_fd, 0) || ftruncate(err_fd, 0) || lseek(out_fd, 0, SEEK_SET) || lseek(err_fd, 0, SEEK_SET))
        die("cannot empty the capture files");
    fflush(stdout);
    fflush(stderr);
    int saved_out = dup(STDOUT_FILENO), saved_err = dup(STDERR_FILENO);
    dup2(out_fd, STDOUT_FILENO);
    dup2(err_fd, STDERR_FILENO);
    if (chdir(work_dir) != 0) die("cannot enter the scratch directory");
    /* a command that writes files installs its own handlers (they remove its temporaries):
     * the fuzzer's own come back after it */
    static const int sigs[] = { SIGINT, SIGTERM, SIGHUP, SIGPIPE };
    struct sigaction saved_sa[4];
    for (int i = 0; i < 4; i++) sigaction(sigs[i], NULL, &saved_sa[i]);
    int rc = commands[c].run(argc, argv);
    for (int i = 0; i < 4; i++) sigaction(sigs[i], &saved_sa[i], NULL);
    fflush(stdout);
    fflush(stderr);
    if (fchdir(here) != 0) die("cannot leave the scratch directory");
    /* libFuzzer may have closed them (-close_fd_mask): then they stay closed */
    if (saved_out >= 0) { dup2(saved_out, STDOUT_FILENO); close(saved_out); } else close(STDOUT_FILENO);
    if (saved_err >= 0) { dup2(saved_err, STDERR_FILENO); close(saved_err); } else close(STDERR_FILENO);
    *out = slurp_fd(out_fd);
    *err = slurp_fd(err_fd);
    return rc;
}

static char base_dir[DIR_LEN];

static void remove_entries(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return;
    char path[DIR_LEN + 256 + 16];
    for (struct dirent *e; (e = readdir(d));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            unlink(path);
        }
    closedir(d);
}

/* At exit, the scratch directory goes (after a finding it stays, beside the input). */
static void remove_scratch(void)
{
    remove_entries(in_dir);
    remove_entries(work_dir);
    rmdir(in_dir);
    rmdir(work_dir);
    unlink(out_path);
    unlink(err_path);
    rmdir(base_dir);
}

/* Make the scratch directories and the good files, once per process. */
static void setup(void)
{
    const char *tmp = getenv("TMPDIR") && *getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp";
    char *base = base_dir;
    if (snprintf(base_dir, sizeof base_dir, "%s/flexid-fuzz-cli-%ld", tmp, (long)getpid()) >= (int)sizeof base_dir)
        die("TMPDIR too long");
    snprintf(in_dir, sizeof in_dir, "%s/in", base);
    snprintf(work_dir, sizeof work_dir, "%s/work", base);
    snprintf(out_path, sizeof out_path, "%s/stdout", base);
    snprintf(err_path, sizeof err_path, "%s/stderr", base);
    if ((mkdir(base, 0700) && errno != EEXIST) || (mkdir(in_dir, 0700) && errno != EEXIST)
        || (mkdir(work_dir, 0700) && errno != EEXIST))
        die("cannot make the scratch directories");
    atexit(remove_scratch);
    /* a command that reads standard input reads nothing */
    int devnull = open("/dev/null", O_RDONLY);
    if (devnull < 0 || dup2(devnull, STDIN_FILENO) < 0) die("cannot open /dev/null");
    close(devnull);
    for (int i = 0; i < NFILES; i++) {
        snprintf(file_path[i], sizeof file_path[i], "%s/%s", in_dir, files[i].file);
        if (!files[i].made_by) {
            const char *t = files[i].text ? files[i].text : flex_reference_text();
            write_text(file_path[i], t, strlen(t));
            continue;
        }
        /* made by a command in the working directory, then moved beside the others */
        char line[512], *argv[MAX_ARGS + 1], *out, *err;
        int argc = 0, c;
        snprintf(line, sizeof line, "%s", files[i].made_by);
        for (char *t = strtok(line, " "); t && argc < MAX_ARGS; t = strtok(NULL, " ")) {
            for (int k = 0; k < i; k++)
                if (t[0] == '@' && !strcmp(t + 1, files[k].name)) t = file_path[k];
            argv[argc++] = t;
        }
        argv[argc] = NULL;
        for (c = 0; c < NCOMMANDS && strcmp(commands[c].name, argv[0]); c++) {}
        if (c == NCOMMANDS || run_captured(c, argc, argv, &out, &err) != 0) {
            fprintf(stderr, "fuzz_cli: making %s failed: %s\n", files[i].file, c < NCOMMANDS ? err : "no such command");
            abort();
        }
        free(out);
        free(err);
        char made[DIR_LEN + 64];
        snprintf(made, sizeof made, "%s/%s", work_dir, files[i].file);
        if (rename(made, file_path[i]) != 0) die("a good file was not made");
    }
}

/* A size option's value beyond its cap (the input is skipped). */
static int over_cap(const size_cap *cap, const char *value)
{
    char buf[MAX_TOKEN + 1];
    snprintf(buf, sizeof buf, "%s", value);
    for (char *item = strtok(buf, ","); item; item = strtok(NULL, ",")) {
        const char *num = item;
        if (cap->kind == CAP_GRID) {
            const char *colon = strrchr(item, ':');
            if (!colon) continue;
            num = colon + 1;
        }
        char *end;
        errno = 0;
        long v = strtol(num, &end, 10);
        /* what the command would not take as a number, it refuses: no work either way */
        if (end != num && *end == '\0' && (errno || v > cap->cap)) return 1;
        if (cap->kind == CAP_INT) break;
    }
    return 0;
}

/* Whether argument i (and its value) asks for more work than the command's caps allow. */
static int too_big(int c, int argc, char **argv, int i)
{
    const char *a = argv[i];
    if (strncmp(a, "--", 2) != 0 || !a[2]) return 0;
    const char *name = a + 2, *eq = strchr(name, '=');
    size_t n = eq ? (size_t)(eq - name) : strlen(name);
    for (int k = 0; k < MAX_CAPS && commands[c].caps[k].option; k++) {
        const size_cap *cap = &commands[c].caps[k];
        if (n > strlen(cap->option) || strncmp(cap->option, name, n) != 0) continue;   /* getopt takes abbreviations */
        const char *value = eq ? eq + 1 : i + 1 < argc ? argv[i + 1] : "";
        if (over_cap(cap, value)) return 1;
    }
    return 0;
}

/* Where a token names a file: "@NAME" of a good file, "@file.EXT" of the input's file
 * (anywhere in the token: --model m:k:@inertia); NULL-free copy in buf. */
static const char *resolve(const char *t, const char *input_file, char *buf, size_t cap)
{
    if (!strchr(t, '@')) return t;
    size_t n = 0;
    for (const char *p = t; *p && n + 1 < cap;) {
        const char *with = NULL;
        size_t skip = 0;
        for (int i = 0; *p == '@' && i < NFILES; i++) {
            size_t k = strlen(files[i].name);
            if (!strncmp(p + 1, files[i].name, k) && !isalnum((unsigned char)p[1 + k])) { with = file_path[i]; skip = 1 + k; }
        }
        if (*p == '@' && !with && input_file && !strncmp(p + 1, "file.", 5)) {
            with = input_file;
            for (skip = 6; isalnum((unsigned char)p[skip]); skip++) {}
        }
        if (with) {
            n += (size_t)snprintf(buf + n, cap - n, "%s", with);
            if (n >= cap) n = cap - 1;
            p += skip;
        } else {
            buf[n++] = *p++;
        }
    }
    buf[n] = '\0';
    return buf;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static int ready;
    if (!ready) { setup(); ready = 1; }
    if (size == 0 || size > 8192) return 0;
    char *buf = malloc(size + 1);
    if (!buf) return 0;
    memcpy(buf, data, size);
    buf[size] = '\0';
    /* the arguments, up to a line "%%"; the rest is the input's file */
    const char *content = NULL;
    size_t content_len = 0, args_len = strlen(buf);
    char *sep = strstr(buf, "\n%%\n");
    if (sep) {
        *sep = '\0';
        content = sep + 4;
        content_len = size - (size_t)(content - buf);
        args_len = strlen(buf);
    }
    if (args_len > 0 && buf[args_len - 1] == '\n') buf[--args_len] = '\0';   /* a file's last line end */
    char *tok[MAX_ARGS];
    int ntok = 0;
    for (char *p = buf, *nl; ntok < MAX_ARGS && p && p < buf + args_len + 1; p = nl ? nl + 1 : NULL) {
        nl = strchr(p, '\n');
        if (nl) *nl = '\0';
        tok[ntok++] = p;
    }
    int c = 0;
    while (ntok > 0 && c < NCOMMANDS && strcmp(tok[0], commands[c].name)) c++;
    char input_file[DIR_LEN + 64] = "", defaults[256], *argv[2 * MAX_ARGS + 2];
    int argc = 0;
    if (ntok == 0 || c == NCOMMANDS) goto out;
    for (int i = 1; i < ntok; i++) {
        char clean[MAX_TOKEN + 1];
        if (strlen(tok[i]) > MAX_TOKEN) goto out;
        snprintf(clean, sizeof clean, "%s", tok[i]);
        for (char *u; (u = strcasestr(clean, "rad/s"));) u[3] = '_';   /* the one '/' an argument may hold */
        if (strchr(clean, '/')) goto out;
        const char *at = strstr(tok[i], "@file.");
        if (at && !input_file[0]) {   /* the input's file, named by the extension that follows */
            char ext[8];
            size_t k = 0;
            while (k < 4 && isalnum((unsigned char)at[6 + k])) { ext[k] = at[6 + k]; k++; }
            ext[k] = '\0';
            snprintf(input_file, sizeof input_file, "%s/file.%s", in_dir, ext);
            write_text(input_file, content ? content : "", content_len);
        }
    }
    /* the command, its small defaults, then the input's arguments */
    argv[argc++] = tok[0];
    snprintf(defaults, sizeof defaults, "%s", commands[c].defaults);
    for (char *t = strtok(defaults, " "); t; t = strtok(NULL, " ")) argv[argc++] = t;
    static char paths[MAX_ARGS][2 * DIR_LEN];
    for (int i = 1; i < ntok; i++)
        argv[argc++] = (char *)resolve(tok[i], input_file[0] ? input_file : NULL, paths[i], sizeof paths[i]);
    argv[argc] = NULL;
    for (int i = 1; i < argc; i++)
        if (too_big(c, argc, argv, i)) goto out;

    char *out_text, *err_text, bad_file[256];
    int rc = run_captured(c, argc, argv, &out_text, &err_text);
    clean_work_dir(bad_file, sizeof bad_file);
    int help = !strncmp(out_text, "usage: ", 7);
    const char *finding = rc < 0 || rc > 2                   ? "an exit status other than 0, 1, 2"
                          : help                               ? NULL   /* a usage text may say gear=inf */
                          : nonfinite_token(out_text)          ? "NaN or infinity on stdout"
                          : bad_file[0]                        ? "NaN or infinity in a file it wrote"
                          : rc == 2 && data_lines(out_text) > 1 ? "data on stdout with exit status 2"
                                                                : NULL;
    if (getenv("FUZZ_CLI_VERBOSE")) {   /* what each input did, to write seeds */
        fprintf(stderr, "exit %d:", rc);
        for (int i = 0; i < argc; i++) fprintf(stderr, " %s", argv[i]);
        fprintf(stderr, "\n  %zu stdout lines; stderr: %.300s\n", data_lines(out_text), err_text);
    }
    if (finding) {
        fprintf(stderr, "fuzz_cli: %s%s%s (exit status %d)\n--- arguments:", finding, bad_file[0] ? ": " : "", bad_file, rc);
        for (int i = 0; i < argc; i++) fprintf(stderr, " %s", argv[i]);
        fprintf(stderr, "\n--- stderr:\n%s\n--- stdout:\n%.4000s\n", err_text, out_text);
        abort();
    }
    free(out_text);
    free(err_text);
out:
    if (input_file[0]) unlink(input_file);   /* no input sees another's file */
    free(buf);
    return 0;
}
