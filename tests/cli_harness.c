/* cli_harness.c: running the flexid binary for the command-line tests (cli_harness.h): fork and
 * execvp, stdin fed through a pipe by a poll loop that also drains stdout and stderr, a timeout
 * by SIGALRM; temporary files; a CSV reader for what flexid writes. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli_harness.h"

enum { CHILD_TIMEOUT_S = 120 };

static const char *g_bin = "build/flexid";
static char g_dir[64]; /* temporary directory for the files the tests write */

/* ------------------------------------------------------------------------------------------
 * Growing byte buffers.
 * ---------------------------------------------------------------------------------------- */

void buf_add(struct buf *b, const void *data, size_t len)
{
    if (b->n + len + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->n + len + 1)
            cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) {
            fprintf(stderr, "out of memory\n");
            exit(99);
        }
        b->p = p;
        b->cap = cap;
    }
    if (len)
        memcpy(b->p + b->n, data, len);
    b->n += len;
    b->p[b->n] = '\0';
}

void buf_str(struct buf *b, const char *s) { buf_add(b, s, strlen(s)); }

void buf_printf(struct buf *b, const char *fmt, ...)
{
    char tmp[1024];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n > 0)
        buf_add(b, tmp, (size_t)n < sizeof tmp ? (size_t)n : sizeof tmp - 1);
}

/* ------------------------------------------------------------------------------------------
 * Running the binary.
 * ---------------------------------------------------------------------------------------- */

/* s, quoted for a POSIX shell unless it needs no quotes. */
static void buf_quoted(struct buf *b, const char *s)
{
    int plain = s[0] != '\0';
    for (const char *c = s; *c; c++)
        if (!strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                    "_-+=.,/:@%", *c))
            plain = 0;
    if (plain) {
        buf_str(b, s);
        return;
    }
    buf_str(b, "'");
    for (const char *c = s; *c; c++)
        buf_str(b, *c == '\'' ? "'\\''" : (char[2]){*c, 0});
    buf_str(b, "'");
}

static char *join_command(char *const argv[], const char *in, size_t in_len, const char *in_path)
{
    struct buf b = {0};
    buf_add(&b, "", 0);
    for (size_t i = 0; argv[i]; i++) {
        if (i)
            buf_str(&b, " ");
        buf_quoted(&b, argv[i]);
    }
    if (in && in_len) {
        buf_printf(&b, " < (%zu bytes on a pipe)", in_len);
    } else if (!in && in_path) {
        buf_str(&b, " < ");
        buf_quoted(&b, in_path);
    }
    return b.p;
}

/* Runs argv (argv[0] the binary). stdin: in_len bytes of in on a pipe when in is given, else
 * the file in_path when given, else /dev/null. */
static void run_argv(struct run *r, char *const argv[], const char *in, size_t in_len,
                     const char *in_path)
{
    memset(r, 0, sizeof *r);
    r->status = -1;
    r->cmd = join_command(argv, in, in_len, in_path);
    struct buf out = {0}, err = {0};
    buf_add(&out, "", 0);
    buf_add(&err, "", 0);

    int po[2] = {-1, -1}, pe[2] = {-1, -1}, pi[2] = {-1, -1};
    if (pipe(po) != 0 || pipe(pe) != 0 || (in && pipe(pi) != 0)) {
        buf_str(&err, "pipe failed");
        for (int i = 0; i < 2; i++) {
            if (po[i] >= 0)
                close(po[i]);
            if (pe[i] >= 0)
                close(pe[i]);
            if (pi[i] >= 0)
                close(pi[i]);
        }
        goto done;
    }
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0) {
        buf_str(&err, "fork failed");
        close(po[0]);
        close(po[1]);
        close(pe[0]);
        close(pe[1]);
        if (in) {
            close(pi[0]);
            close(pi[1]);
        }
        goto done;
    }
    if (pid == 0) {
        if (in) {
            dup2(pi[0], 0);
            close(pi[0]);
            close(pi[1]);
        } else {
            int fd = open(in_path ? in_path : "/dev/null", O_RDONLY);
            if (fd >= 0) {
                dup2(fd, 0);
                close(fd);
            }
        }
        dup2(po[1], 1);
        dup2(pe[1], 2);
        close(po[0]);
        close(po[1]);
        close(pe[0]);
        close(pe[1]);
        signal(SIGPIPE, SIG_DFL);
        alarm(CHILD_TIMEOUT_S); /* survives exec: a hung binary is killed by SIGALRM */
        execvp(argv[0], argv);
        fprintf(stderr, "cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    close(po[1]);
    close(pe[1]);
    size_t written = 0;
    int in_fd = -1;
    if (in) {
        close(pi[0]);
        in_fd = pi[1];
        fcntl(in_fd, F_SETFL, fcntl(in_fd, F_GETFL) | O_NONBLOCK);
        if (in_len == 0) {
            close(in_fd);
            in_fd = -1;
        }
    }
    struct pollfd fds[3] = {{po[0], POLLIN, 0}, {pe[0], POLLIN, 0}, {in_fd, POLLOUT, 0}};
    while (fds[0].fd >= 0 || fds[1].fd >= 0) {
        if (poll(fds, 3, -1) < 0) {
            if (errno == EINTR)
                continue;
            break;
        }
        for (int i = 0; i < 2; i++) {
            if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR)))
                continue;
            char chunk[65536];
            ssize_t got = read(fds[i].fd, chunk, sizeof chunk);
            if (got > 0) {
                buf_add(i ? &err : &out, chunk, (size_t)got);
            } else if (got == 0 || errno != EINTR) {
                close(fds[i].fd);
                fds[i].fd = -1;
            }
        }
        if (fds[2].fd >= 0 && (fds[2].revents & (POLLOUT | POLLERR | POLLHUP))) {
            size_t want = in_len - written > 65536 ? 65536 : in_len - written;
            ssize_t put = write(fds[2].fd, in + written, want);
            if (put > 0)
                written += (size_t)put;
            if ((put < 0 && errno != EAGAIN && errno != EINTR) || written == in_len) {
                close(fds[2].fd); /* all fed, or the child closed its stdin */
                fds[2].fd = -1;
            }
        }
    }
    for (int i = 0; i < 3; i++)
        if (fds[i].fd >= 0)
            close(fds[i].fd);
    int ws;
    while (waitpid(pid, &ws, 0) < 0) {
        if (errno != EINTR) {
            ws = -1;
            break;
        }
    }
    if (ws != -1 && WIFEXITED(ws))
        r->status = WEXITSTATUS(ws);
    else if (ws != -1 && WIFSIGNALED(ws))
        r->status = 128 + WTERMSIG(ws);
done:
    r->out = out.p;
    r->out_len = out.n;
    r->err = err.p;
    r->err_len = err.n;
}

void args_list(struct args *a, const char *const *list)
{
    for (; list && *list && a->n < MAX_ARGS; list++)
        a->v[a->n++] = *list;
    a->v[a->n] = NULL;
}

void args_add(struct args *a, ...)
{
    va_list ap;
    va_start(ap, a);
    for (const char *s = va_arg(ap, const char *); s && a->n < MAX_ARGS; s = va_arg(ap, const char *))
        a->v[a->n++] = s;
    va_end(ap);
    a->v[a->n] = NULL;
}

static void run_with(struct run *r, const struct args *a, const char *in, size_t in_len,
                     const char *in_path)
{
    char *argv[MAX_ARGS + 2];
    size_t n = 0;
    argv[n++] = (char *)g_bin;
    for (size_t i = 0; i < a->n; i++)
        argv[n++] = (char *)a->v[i];
    argv[n] = NULL;
    run_argv(r, argv, in, in_len, in_path);
}

void run_args(struct run *r, const struct args *a, const char *in, size_t in_len)
{
    run_with(r, a, in, in_len, NULL);
}

void run_args_from(struct run *r, const struct args *a, const char *in_path)
{
    run_with(r, a, NULL, 0, in_path);
}

void run_lists(struct run *r, const char *const *a, const char *const *b)
{
    struct args l = {0};
    args_list(&l, a);
    args_list(&l, b);
    run_with(r, &l, NULL, 0, NULL);
}

void flexid(struct run *r, ...)
{
    struct args a = {0};
    va_list ap;
    va_start(ap, r);
    for (const char *s = va_arg(ap, const char *); s && a.n < MAX_ARGS; s = va_arg(ap, const char *))
        a.v[a.n++] = s;
    va_end(ap);
    a.v[a.n] = NULL;
    run_with(r, &a, NULL, 0, NULL);
}

void run_free(struct run *r)
{
    free(r->cmd);
    free(r->out);
    free(r->err);
    memset(r, 0, sizeof *r);
}

/* ------------------------------------------------------------------------------------------
 * Checks.
 * ---------------------------------------------------------------------------------------- */

/* At most 3000 bytes of a stream, then a line end. */
static void show_stream(const char *s, size_t len)
{
    if (!len)
        return;
    fprintf(stderr, "%.*s%s", (int)(len > 3000 ? 3000 : len), s,
            len > 3000 ? "\n    [...]\n" : (s[len - 1] == '\n' ? "" : "\n"));
}

void show_run(struct run *r)
{
    if (!r || r->shown)
        return;
    r->shown = 1;
    fprintf(stderr, "    command:     %s\n    exit status: %d\n", r->cmd, r->status);
    fprintf(stderr, "    stderr%s\n", r->err_len ? ":" : ": (empty)");
    show_stream(r->err, r->err_len);
    fprintf(stderr, "    stdout (%zu bytes)%s\n", r->out_len, r->out_len ? ":" : "");
    show_stream(r->out, r->out_len);
}

int check_at(const char *file, int line, struct run *r, int ok, const char *fmt, ...)
{
    if (ok)
        return 1;
    va_list ap;
    va_start(ap, fmt);
    int shown = vreport(file, line, fmt, ap);
    va_end(ap);
    if (shown)
        show_run(r);
    return 0;
}

int near(double got, double want, double rel, double abs_tol)
{
    return fabs(got - want) <= rel * fabs(want) + abs_tol;
}

static int lower_char(int c) { return (c >= 'A' && c <= 'Z') ? c - 'A' + 'a' : c; }

const char *find_ci(const char *hay, const char *needle)
{
    size_t n = strlen(needle);
    for (; *hay; hay++) {
        size_t i = 0;
        while (i < n && hay[i] && lower_char((unsigned char)hay[i]) == lower_char((unsigned char)needle[i]))
            i++;
        if (i == n)
            return hay;
    }
    return NULL;
}

int has_nonfinite_token(const char *s)
{
    while (*s) {
        const char *t = s;
        while (*s && (strchr("+-._", *s) || (*s >= '0' && *s <= '9') || (*s >= 'a' && *s <= 'z') ||
                      (*s >= 'A' && *s <= 'Z')))
            s++;
        if (s == t) {
            s++;
            continue;
        }
        while (t < s && (*t == '+' || *t == '-'))
            t++;
        size_t len = (size_t)(s - t);
        char word[16];
        if (len == 0 || len >= sizeof word)
            continue;
        for (size_t i = 0; i < len; i++)
            word[i] = (char)lower_char((unsigned char)t[i]);
        word[len] = '\0';
        if (!strcmp(word, "nan") || !strcmp(word, "inf") || !strcmp(word, "infinity"))
            return 1;
    }
    return 0;
}

int only_blank(const char *s)
{
    for (; *s; s++)
        if (*s != ' ' && *s != '\t' && *s != '\n' && *s != '\r')
            return 0;
    return 1;
}

/* ------------------------------------------------------------------------------------------
 * Files.
 * ---------------------------------------------------------------------------------------- */

int harness_setup(void **state)
{
    (void)state;
    const char *env = getenv("FLEXID");
    if (env && *env)
        g_bin = env;
    signal(SIGPIPE, SIG_IGN); /* a child that stops reading its stdin must not kill the test */
    strcpy(g_dir, "/tmp/flexid-cli-XXXXXX");
    if (!mkdtemp(g_dir)) {
        fprintf(stderr, "mkdtemp: %s\n", strerror(errno));
        return -1;
    }
    if (strchr(g_bin, '/') && access(g_bin, X_OK) != 0)
        fprintf(stderr, "warning: %s is not an executable (cwd must be the repository root; "
                        "set FLEXID to override)\n", g_bin);
    return 0;
}

int harness_teardown(void **state)
{
    (void)state;
    remove_dir(g_dir);
    return 0;
}

const char *tmp_dir(void) { return g_dir; }

void tmp_path(char *path, size_t cap, const char *name)
{
    snprintf(path, cap, "%s/%s", g_dir, name);
}

int write_file(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return 0;
    int ok = fwrite(data, 1, len, f) == len;
    ok &= fclose(f) == 0;
    return ok;
}

void write_text(const char *path, const char *text)
{
    if (!write_file(path, text, strlen(text)))
        fail_msg("cannot write %s: %s", path, strerror(errno));
}

void tmp_file(char *path, size_t cap, const char *name, const void *data, size_t len)
{
    tmp_path(path, cap, name);
    if (!write_file(path, data, len))
        fail_msg("cannot write %s: %s", path, strerror(errno));
}

void tmp_text(char *path, size_t cap, const char *name, const char *text)
{
    tmp_file(path, cap, name, text, strlen(text));
}

void tmp_subdir(char *path, size_t cap, const char *name)
{
    tmp_path(path, cap, name);
    remove_dir(path);
    if (mkdir(path, 0700) != 0)
        fail_msg("mkdir %s: %s", path, strerror(errno));
}

char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    struct buf b = {0};
    buf_add(&b, "", 0);
    char chunk[65536];
    size_t got;
    while ((got = fread(chunk, 1, sizeof chunk, f)) > 0)
        buf_add(&b, chunk, got);
    fclose(f);
    if (len)
        *len = b.n;
    return b.p;
}

void remove_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (d) {
        struct dirent *e;
        char path[PATH_CAP];
        while ((e = readdir(d)) != NULL) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                continue;
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            struct stat st;
            if (lstat(path, &st) == 0 && S_ISDIR(st.st_mode))
                remove_dir(path);
            else
                unlink(path);
        }
        closedir(d);
    }
    rmdir(dir);
}

char *dir_entries(const char *dir, size_t *n)
{
    struct buf b = {0};
    buf_add(&b, "", 0);
    *n = 0;
    DIR *d = opendir(dir);
    if (!d)
        return b.p;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
            continue;
        if (*n)
            buf_str(&b, " ");
        buf_str(&b, e->d_name);
        ++*n;
    }
    closedir(d);
    return b.p;
}

char *to_crlf(const char *text)
{
    struct buf b = {0};
    buf_add(&b, "", 0);
    for (const char *c = text; *c; c++)
        buf_add(&b, *c == '\n' ? "\r\n" : c, *c == '\n' ? 2u : 1u);
    return b.p;
}

/* ------------------------------------------------------------------------------------------
 * CSV.
 * ---------------------------------------------------------------------------------------- */

static void csv_push_field(struct csv_row *row, struct buf *field)
{
    row->f = realloc(row->f, (row->n + 1) * sizeof *row->f);
    row->f[row->n++] = strdup(field->p ? field->p : "");
    field->n = 0;
    if (field->p)
        field->p[0] = '\0';
}

void csv_parse(struct csv *c, const char *text)
{
    c->n = 0;
    c->rows = NULL;
    size_t cap = 0;
    struct buf field = {0};
    buf_add(&field, "", 0);
    const char *p = text;
    if (!strncmp(p, "\xEF\xBB\xBF", 3))
        p += 3;
    while (*p) {
        if (*p == '#' || *p == '\n' || (*p == '\r' && p[1] == '\n')) { /* comment or blank */
            while (*p && *p != '\n')
                p++;
            if (*p)
                p++;
            continue;
        }
        struct csv_row row = {0, NULL};
        int quoted = 0;
        for (;;) {
            char ch = *p;
            if (quoted) {
                if (!ch) {
                    break;
                } else if (ch == '"' && p[1] == '"') {
                    buf_add(&field, "\"", 1);
                    p += 2;
                } else if (ch == '"') {
                    quoted = 0;
                    p++;
                } else {
                    buf_add(&field, p, 1);
                    p++;
                }
                continue;
            }
            if (!ch || ch == '\n' || (ch == '\r' && (p[1] == '\n' || !p[1]))) {
                csv_push_field(&row, &field);
                while (*p && *p != '\n')
                    p++;
                if (*p)
                    p++;
                break;
            }
            if (ch == ',') {
                csv_push_field(&row, &field);
            } else if (ch == '"') {
                quoted = 1;
            } else {
                buf_add(&field, p, 1);
            }
            p++;
        }
        if (quoted)
            csv_push_field(&row, &field);
        if (c->n == cap) {
            cap = cap ? 2 * cap : 64;
            c->rows = realloc(c->rows, cap * sizeof *c->rows);
        }
        c->rows[c->n++] = row;
    }
    free(field.p);
}

void csv_free(struct csv *c)
{
    for (size_t i = 0; i < c->n; i++) {
        for (size_t k = 0; k < c->rows[i].n; k++)
            free(c->rows[i].f[k]);
        free(c->rows[i].f);
    }
    free(c->rows);
    c->rows = NULL;
    c->n = 0;
}

long csv_col(const struct csv *c, const char *name)
{
    if (c->n == 0)
        return -1;
    for (size_t k = 0; k < c->rows[0].n; k++)
        if (!strcmp(c->rows[0].f[k], name))
            return (long)k;
    return -1;
}

const char *csv_get(const struct csv *c, size_t row, long col)
{
    if (col < 0 || row >= c->n || (size_t)col >= c->rows[row].n)
        return "";
    return c->rows[row].f[col];
}

/* Where a field's text starts after its leading spaces; NULL when there is none. */
static const char *field_start(const char *s)
{
    while (*s == ' ')
        s++;
    return *s ? s : NULL;
}

/* Nothing but spaces from end on. */
static int field_rest_blank(const char *end)
{
    while (*end == ' ')
        end++;
    return *end == '\0';
}

int parse_num(const char *s, double *v)
{
    char *end;
    if (!(s = field_start(s)))
        return 0;
    errno = 0;
    double x = strtod(s, &end);
    if (!field_rest_blank(end) || errno == ERANGE || !isfinite(x))
        return 0;
    *v = x;
    return 1;
}

int parse_long(const char *s, long *v)
{
    char *end;
    if (!(s = field_start(s)))
        return 0;
    errno = 0;
    long x = strtol(s, &end, 10);
    if (!field_rest_blank(end) || errno)
        return 0;
    *v = x;
    return 1;
}

void first_line(const char *text, char *out, size_t cap)
{
    size_t n = strcspn(text, "\r\n");
    if (n >= cap)
        n = cap - 1;
    memcpy(out, text, n);
    out[n] = '\0';
}
