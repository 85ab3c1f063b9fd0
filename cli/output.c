/* output.c: the output set of output.h. Why each rule: renaming a temporary onto a path
 * replaces whatever the path is, so the kind of target decides how it is written (a device or
 * FIFO must be written into, a symbolic link followed to the file it names, standard output
 * not named at all); an output that is also an input would destroy the data the command reads;
 * and the temporaries of a command that dies of a signal are removed by the handler, which
 * knows them from a registry of fixed buffers (no allocation, async-signal-safe). */
#define _XOPEN_SOURCE 700   /* realpath */
#include "output.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

enum { PATHCAP = 4096, MAX_LINKS = 40 };

typedef enum {
    T_STDOUT,    /* "-", or the regular file standard output already writes */
    T_REPLACE,   /* a regular file, or none yet: a temporary renamed onto `final` */
    T_DIRECT     /* a device, FIFO...: a temporary elsewhere, copied into `final` */
} target;

struct cli_out_s {
    const char *option, *path;   /* as given */
    int kind;                    /* CLI_OUT_STREAM or CLI_OUT_NAMED */
    target to;
    char final[PATHCAP];         /* T_REPLACE: the file renamed onto; T_DIRECT: the one written */
    char real[PATHCAP];          /* final with its directory resolved, for comparisons */
    char tmp[PATHCAP];           /* the temporary, "" when none */
    int slot;                    /* in the signal registry, -1 when none */
    int exists;
    struct stat st;              /* of the existing target */
    FILE *fp;
};

typedef struct {
    char what[64], path[PATHCAP], real[PATHCAP];
    int exists;
    dev_t dev;
    ino_t ino;
} input;

struct cli_outs_s {
    int nout, nin, overflow, opened;
    const char *stdout_use;
    cli_out out[CLI_OUTS_MAX];
    input in[CLI_INS_MAX];
};

/* ---------------------------------------------------------------- the signal registry */

enum { REG_MAX = 2 * CLI_OUTS_MAX };
static char reg_path[REG_MAX][PATHCAP];
static volatile sig_atomic_t reg_live[REG_MAX];

static int reg_add(const char *path)
{
    for (int i = 0; i < REG_MAX; i++)
        if (!reg_live[i]) {
            memcpy(reg_path[i], path, strlen(path) + 1);
            atomic_signal_fence(memory_order_seq_cst);   /* the name is complete before it is live */
            reg_live[i] = 1;
            return i;
        }
    return -1;
}

static void reg_drop(int *slot)
{
    if (*slot >= 0) reg_live[*slot] = 0;
    *slot = -1;
}

void cli_out_fatal_signal(int sig)
{
    for (int i = 0; i < REG_MAX; i++)
        if (reg_live[i]) unlink(reg_path[i]);
    signal(sig, SIG_DFL);
    raise(sig);   /* delivered when the handler returns: the process dies of sig, as it would have */
}

static void on_fatal_signal(int sig) { cli_out_fatal_signal(sig); }

static const int FATAL[] = { SIGINT, SIGTERM, SIGHUP, SIGPIPE };
enum { NFATAL = sizeof FATAL / sizeof FATAL[0] };

static void fatal_signals(sigset_t *set)
{
    sigemptyset(set);
    for (int i = 0; i < NFATAL; i++) sigaddset(set, FATAL[i]);
}

static void install_handlers(void)
{
    static int installed;
    if (installed++) return;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_fatal_signal;
    fatal_signals(&sa.sa_mask);
    for (int i = 0; i < NFATAL; i++) {
        struct sigaction old;
        /* a signal the caller ignores (nohup, a harness that ignores SIGPIPE) stays ignored */
        if (sigaction(FATAL[i], NULL, &old) == 0 && old.sa_handler == SIG_IGN) continue;
        sigaction(FATAL[i], &sa, NULL);
    }
}

/* ---------------------------------------------------------------- the set */

cli_outs *cli_outs_new(void)
{
    cli_outs *s = calloc(1, sizeof *s);
    return s;
}

static void remove_temporary(cli_out *o)
{
    if (o->fp && o->fp != stdout) fclose(o->fp);
    o->fp = NULL;
    if (o->tmp[0]) unlink(o->tmp);
    o->tmp[0] = '\0';
    reg_drop(&o->slot);
}

static void abort_all(cli_outs *s)
{
    for (int i = 0; i < s->nout; i++) remove_temporary(&s->out[i]);
    s->opened = 0;
}

void cli_outs_free(cli_outs *s)
{
    if (!s) return;
    abort_all(s);
    free(s);
}

/* The directory part of path resolved (realpath), the last component kept; path itself when
 * its directory does not exist. */
static void resolve_dir(const char *path, char *out)
{
    const char *slash = strrchr(path, '/');
    char dir[PATHCAP];
    if (!slash) snprintf(dir, sizeof dir, ".");
    else if (slash == path) snprintf(dir, sizeof dir, "/");
    else snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    char *r = realpath(dir, NULL);
    if (r && strlen(r) + strlen(slash ? slash + 1 : path) + 2 < PATHCAP)
        snprintf(out, PATHCAP, "%s/%s", strcmp(r, "/") ? r : "", slash ? slash + 1 : path);
    else snprintf(out, PATHCAP, "%s", path);
    free(r);
}

static int same_file(const cli_out *o, int exists, dev_t dev, ino_t ino, const char *real);

static void describe_input(input *in, const char *what, const char *path)
{
    snprintf(in->what, sizeof in->what, "%s", what);
    snprintf(in->path, sizeof in->path, "%s", strcmp(path, "-") ? path : "<stdin>");
    struct stat st;
    int ok = strcmp(path, "-") == 0 ? fstat(STDIN_FILENO, &st) == 0 && S_ISREG(st.st_mode) : stat(path, &st) == 0;
    in->exists = ok;
    if (ok) { in->dev = st.st_dev; in->ino = st.st_ino; }
    in->real[0] = '\0';
    if (strcmp(path, "-")) resolve_dir(path, in->real);
}

/* EXIT_OK, or EXIT_USAGE after a message when an output of s is the input in. */
static int check_input(const cli_outs *s, const input *in)
{
    for (int i = 0; i < s->nout; i++) {
        const cli_out *o = &s->out[i];
        if (same_file(o, in->exists, in->dev, in->ino, in->real))
            return cli_error("%s %s is the same file as %s %s: an output never replaces an input", o->option, o->path,
                             in->what, in->path);
    }
    return EXIT_OK;
}

int cli_outs_input(cli_outs *s, const char *what, const char *path)
{
    if (!s || !path) return EXIT_OK;
    if (s->opened) {   /* checked now, not kept: a campaign may read hundreds */
        static input late;   /* 12 kB: off the stack; the CLI is single-threaded here */
        describe_input(&late, what, path);
        return check_input(s, &late);
    }
    if (s->nin == CLI_INS_MAX) { s->overflow = 1; return EXIT_OK; }
    describe_input(&s->in[s->nin++], what, path);
    return EXIT_OK;
}

void cli_outs_model_inputs(cli_outs *s, const cli_model_opts *o)
{
    cli_outs_input(s, "--arm", o->arm_path);
    cli_outs_input(s, "--params-in", o->params_in);
    cli_outs_input(s, "--configs", o->configs);
}

void cli_outs_stdout(cli_outs *s, const char *what)
{
    if (s) s->stdout_use = what;
}

cli_out *cli_outs_add(cli_outs *s, const char *option, const char *path, int kind)
{
    if (!s || !path) return NULL;
    if (s->nout == CLI_OUTS_MAX) { s->overflow = 1; return NULL; }
    cli_out *o = &s->out[s->nout++];
    memset(o, 0, sizeof *o);
    o->option = option;
    o->path = path;
    o->kind = kind;
    o->slot = -1;
    return o;
}

FILE *cli_out_fp(const cli_out *o) { return o ? o->fp : NULL; }
const char *cli_out_path(const cli_out *o) { return o ? (o->tmp[0] ? o->tmp : o->final) : NULL; }
const char *cli_out_name(const cli_out *o) { return o ? o->path : NULL; }

/* ---------------------------------------------------------------- checking the targets */

/* Follows symbolic links from path to the name they end at (which may not exist yet). */
static int follow_links(const cli_out *o, char *out)
{
    char cur[PATHCAP], link[PATHCAP];
    snprintf(cur, sizeof cur, "%s", o->path);
    for (int hops = 0;; hops++) {
        struct stat st;
        if (lstat(cur, &st) != 0 || !S_ISLNK(st.st_mode)) break;
        if (hops == MAX_LINKS) return cli_error("%s %s: more than %d symbolic links", o->option, o->path, MAX_LINKS);
        ssize_t n = readlink(cur, link, sizeof link - 1);
        if (n < 0) return cli_error("%s %s: %s", o->option, o->path, strerror(errno));
        link[n] = '\0';
        const char *slash = strrchr(cur, '/');
        size_t keep = link[0] == '/' || !slash ? 0 : (size_t)(slash - cur) + 1;   /* relative to the link's directory */
        if (keep + (size_t)n + 1 > sizeof cur) return cli_error("%s %s: path too long", o->option, o->path);
        memmove(cur + keep, link, (size_t)n + 1);
    }
    snprintf(out, PATHCAP, "%s", cur);
    return EXIT_OK;
}

/* What the target of o is, and whether it may be written; no file is touched. */
static int classify(cli_out *o, const struct stat *out_st)
{
    if (strcmp(o->path, "-") == 0) {
        o->to = T_STDOUT;
        return EXIT_OK;
    }
    /* no file has an empty name: refused here, not found only when it is put in place */
    if (!o->path[0]) return cli_error("%s: an empty file name", o->option);
    if (strlen(o->path) + 16 >= PATHCAP) return cli_error("%s %s: path too long", o->option, o->path);
    if (stat(o->path, &o->st) != 0) {
        if (errno != ENOENT) return cli_error("%s %s: %s", o->option, o->path, strerror(errno));
        o->to = T_REPLACE;   /* a new file, or the one a dangling link names */
        if (follow_links(o, o->final)) return EXIT_USAGE;
        resolve_dir(o->final, o->real);
        return EXIT_OK;
    }
    o->exists = 1;
    if (S_ISDIR(o->st.st_mode)) return cli_error("%s %s: is a directory", o->option, o->path);
    if (S_ISREG(o->st.st_mode)) {
        /* the file the shell already sends standard output to: written as standard output,
         * since renaming onto it would leave the open file (and the report in it) behind */
        if (S_ISREG(out_st->st_mode) && o->st.st_dev == out_st->st_dev && o->st.st_ino == out_st->st_ino) {
            o->to = T_STDOUT;
            return EXIT_OK;
        }
        o->to = T_REPLACE;
        if (follow_links(o, o->final)) return EXIT_USAGE;
        resolve_dir(o->final, o->real);
        if (access(o->final, W_OK) != 0) return cli_error("%s %s: not writable: %s", o->option, o->path, strerror(errno));
        return EXIT_OK;
    }
    if (S_ISSOCK(o->st.st_mode)) return cli_error("%s %s: is a socket", o->option, o->path);
    /* /dev/stdout on a pipe: the same pipe as standard output, with the same rules */
    if (S_ISFIFO(o->st.st_mode) && S_ISFIFO(out_st->st_mode) && o->st.st_dev == out_st->st_dev
        && o->st.st_ino == out_st->st_ino) {
        o->to = T_STDOUT;
        return EXIT_OK;
    }
    o->to = T_DIRECT;
    snprintf(o->final, sizeof o->final, "%s", o->path);
    if (access(o->path, W_OK) != 0) return cli_error("%s %s: not writable: %s", o->option, o->path, strerror(errno));
    return EXIT_OK;
}

static int same_file(const cli_out *o, int exists, dev_t dev, ino_t ino, const char *real)
{
    if (o->to == T_STDOUT || o->to == T_DIRECT) return 0;   /* nothing of theirs is replaced */
    if (o->exists && exists && o->st.st_dev == dev && o->st.st_ino == ino) return 1;
    return real[0] && strcmp(o->real, real) == 0;
}

/* The temporary of o, registered with the signal handler. */
static int create_temporary(cli_out *o)
{
    if (o->to == T_STDOUT) { o->fp = stdout; return EXIT_OK; }
    if (o->to == T_REPLACE) {
        snprintf(o->tmp, sizeof o->tmp, "%s.tmpXXXXXX", o->final);
    } else {   /* kept away from the device's directory (/dev) */
        const char *dir = getenv("TMPDIR");
        if (!dir || !*dir || strlen(dir) > PATHCAP - 32) dir = "/tmp";
        snprintf(o->tmp, sizeof o->tmp, "%s/flexid-out-XXXXXX", dir);
    }
    /* the fatal signals wait while the file is made and registered, so none can leave it behind */
    sigset_t fatal, was;
    fatal_signals(&fatal);
    sigprocmask(SIG_BLOCK, &fatal, &was);
    int fd = mkstemp(o->tmp), e = errno;
    if (fd >= 0 && (o->slot = reg_add(o->tmp)) < 0) {
        close(fd);
        unlink(o->tmp);
        fd = -1;
        e = EMFILE;
    }
    sigprocmask(SIG_SETMASK, &was, NULL);
    if (fd < 0) {
        o->tmp[0] = '\0';
        if (o->to == T_DIRECT) return cli_error("%s %s: no temporary file in $TMPDIR: %s", o->option, o->path, strerror(e));
        if (strcmp(o->final, o->path))
            return cli_error("%s %s: cannot create a file at %s, where the link points: %s", o->option, o->path, o->final,
                             strerror(e));
        return cli_error("%s %s: cannot create a file there: %s", o->option, o->path, strerror(e));
    }
    /* the mode (and owner) of the file it replaces, or that of a file the user writes */
    mode_t mask = umask(0);
    umask(mask);
    fchmod(fd, o->exists ? o->st.st_mode & 07777 : 0666 & ~mask);
    if (o->exists && geteuid() == 0 && fchown(fd, o->st.st_uid, o->st.st_gid) != 0) { /* keep root's */ }
    if (o->kind == CLI_OUT_NAMED) {
        close(fd);
        return EXIT_OK;
    }
    if (!(o->fp = fdopen(fd, "w"))) {
        close(fd);
        return cli_error("%s %s: %s", o->option, o->path, strerror(errno));
    }
    return EXIT_OK;
}

int cli_outs_open(cli_outs *s)
{
    if (!s) return cli_error("out of memory");
    if (s->overflow) return cli_error("more than %d outputs or %d inputs", CLI_OUTS_MAX, CLI_INS_MAX);
    struct stat out_st;
    if (fstat(STDOUT_FILENO, &out_st) != 0) memset(&out_st, 0, sizeof out_st);   /* closed: matches nothing */
    for (int i = 0; i < s->nout; i++) {
        cli_out *o = &s->out[i];
        if (classify(o, &out_st)) return EXIT_USAGE;
        if (o->to == T_STDOUT && o->kind == CLI_OUT_NAMED)
            return cli_error("%s %s: is standard output; a picture needs a file of its own", o->option, o->path);
    }
    const cli_out *on_stdout = NULL;
    for (int i = 0; i < s->nout; i++) {
        cli_out *o = &s->out[i];
        if (o->to == T_STDOUT) {
            if (s->stdout_use)
                return cli_error("%s %s: standard output already carries %s (write it to a file)", o->option, o->path,
                                 s->stdout_use);
            if (on_stdout)
                return cli_error("%s %s and %s %s: both on standard output", on_stdout->option, on_stdout->path, o->option,
                                 o->path);
            on_stdout = o;
        }
        for (int j = 0; j < i; j++) {
            const cli_out *p = &s->out[j];
            if (same_file(o, p->exists, p->st.st_dev, p->st.st_ino, p->to == T_REPLACE ? p->real : ""))
                return cli_error("%s %s and %s %s are the same file", p->option, p->path, o->option, o->path);
        }
    }
    for (int j = 0; j < s->nin; j++)
        if (check_input(s, &s->in[j])) return EXIT_USAGE;
    for (int i = 0; i < s->nout; i++)   /* only a command with temporaries needs the handler */
        if (s->out[i].to != T_STDOUT) install_handlers();
    for (int i = 0; i < s->nout; i++)
        if (create_temporary(&s->out[i])) {
            abort_all(s);
            return EXIT_USAGE;
        }
    s->opened = 1;
    return EXIT_OK;
}

/* ---------------------------------------------------------------- putting them in place */

/* The temporary of a device or FIFO output copied into it; 0, or -1 with errno. */
static int copy_into(const cli_out *o)
{
    int in = open(o->tmp, O_RDONLY), out = in >= 0 ? open(o->final, O_WRONLY | O_NOCTTY) : -1, rc = 0;
    char buf[1 << 15];
    ssize_t n = 0;
    while (out >= 0 && (n = read(in, buf, sizeof buf)) != 0) {
        if (n < 0) {
            if (errno == EINTR) continue;
            break;
        }
        for (ssize_t done = 0; done < n;) {
            ssize_t w = write(out, buf + done, (size_t)(n - done));
            if (w < 0 && errno == EINTR) continue;
            if (w <= 0) { n = -1; break; }
            done += w;
        }
        if (n < 0) break;
    }
    int saved = errno;
    if (in < 0 || out < 0 || n < 0) rc = -1;
    if (out >= 0 && close(out) != 0 && rc == 0) { rc = -1; saved = errno; }
    if (in >= 0) close(in);
    errno = saved;
    return rc;
}

/* A temporary on disk before it is renamed, so that a crash leaves the old file or the new. */
static int flush_temporary(cli_out *o)
{
    if (o->kind == CLI_OUT_NAMED) {
        int fd = open(o->tmp, O_RDONLY);
        int bad = fd < 0 || (o->to == T_REPLACE && fsync(fd) != 0);
        int saved = errno;
        if (fd >= 0) close(fd);
        errno = saved;
        return bad ? -1 : 0;
    }
    errno = 0;
    int bad = ferror(o->fp) || fflush(o->fp) != 0 || (o->to == T_REPLACE && fsync(fileno(o->fp)) != 0);
    int saved = errno ? errno : EIO;
    if (fclose(o->fp) != 0 && !bad) { bad = 1; saved = errno; }
    o->fp = NULL;
    errno = saved;
    return bad ? -1 : 0;
}

int cli_outs_commit(cli_outs *s)
{
    if (!s || !s->opened) return cli_error("outputs committed before they were opened");
    int rc = EXIT_OK;
    /* standard output first: when the report (or an output on it) cannot be written, no
     * file is replaced either */
    errno = 0;
    if (fflush(stdout) != 0 || ferror(stdout)) {
        const cli_out *o = NULL;
        for (int i = 0; i < s->nout && !o; i++)
            if (s->out[i].to == T_STDOUT) o = &s->out[i];
        rc = cli_error("%s%s%s: writing failed: %s", o ? o->option : "standard output", o ? " " : "", o ? o->path : "",
                       strerror(errno ? errno : EIO));
    }
    for (int i = 0; i < s->nout && rc == EXIT_OK; i++) {
        cli_out *o = &s->out[i];
        if (o->to != T_STDOUT && flush_temporary(o))
            rc = cli_error("%s %s: writing failed: %s", o->option, o->path, strerror(errno ? errno : EIO));
    }
    for (int i = 0; i < s->nout && rc == EXIT_OK; i++) {   /* devices and FIFOs, before any rename */
        cli_out *o = &s->out[i];
        if (o->to != T_DIRECT) continue;
        if (copy_into(o)) rc = cli_error("%s %s: writing failed: %s", o->option, o->path, strerror(errno ? errno : EIO));
        remove_temporary(o);
    }
    for (int i = 0; i < s->nout && rc == EXIT_OK; i++) {
        cli_out *o = &s->out[i];
        if (o->to != T_REPLACE) continue;
        if (rename(o->tmp, o->final) != 0) {
            rc = cli_error("%s %s: writing failed: %s", o->option, o->path, strerror(errno));
            break;
        }
        o->tmp[0] = '\0';
        reg_drop(&o->slot);
        /* the new name on disk too */
        char dir[PATHCAP];
        const char *slash = strrchr(o->final, '/');
        if (!slash) snprintf(dir, sizeof dir, ".");
        else snprintf(dir, sizeof dir, "%.*s", slash == o->final ? 1 : (int)(slash - o->final), o->final);
        int fd = open(dir, O_RDONLY | O_DIRECTORY);
        if (fd >= 0) {
            fsync(fd);
            close(fd);
        }
    }
    for (int i = 0; i < s->nout; i++)
        if (s->out[i].to == T_STDOUT) s->out[i].fp = NULL;
    abort_all(s);   /* whatever is left after a failure */
    return rc;
}
