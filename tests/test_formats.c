/* test_formats.c: the readers of formats/ through fio.h, table-driven: every reader refuses a
 * header column given twice and names FILE:LINE; the fit specification refuses a NUL byte and
 * a statement given twice, and takes the fit's own starts limit; angles, frequencies and
 * sigmas beyond their limits are refused with the line; 100,000 distinct configuration ids
 * read in linear time (issue 12, rows 4, 6, 11 and 12). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "fio.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static char dir[64];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/flexid-formats-XXXXXX");
    return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    DIR *d = opendir(dir);
    if (!d) return -1;
    for (struct dirent *e; (e = readdir(d));)   /* the files are all at the top */
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
            char path[sizeof dir + 256];
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            unlink(path);
        }
    closedir(d);
    return rmdir(dir);
}

/* Writes len bytes of text to dir/name; its path into path. */
static void put(char *path, size_t cap, const char *name, const char *text, size_t len)
{
    snprintf(path, cap, "%s/%s", dir, name);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(text, 1, len, fp), len);
    assert_int_equal(fclose(fp), 0);
}

/* The readers, one call shape: 0 read, else the status with the message in msg. */
typedef enum { PEAKS, CONFIGS, SWEEP, PARAMS, SPEC, CAMPAIGN } reader;

static fio_status read_with(reader r, const char *path, char *msg)
{
    fio_status st = FIO_EINVAL;
    switch (r) {
    case PEAKS: {
        ident_data *d = NULL;
        st = fio_read_peaks(path, 3, IDENT_UNIT_NORM, &d, msg);
        ident_data_free(d);
        break;
    }
    case CONFIGS: {
        fio_configs *c = NULL;
        st = fio_configs_open(path, 3, &c, msg);
        if (!st) st = fio_configs_check(c, NULL, msg);
        fio_configs_close(c);
        break;
    }
    case SWEEP: {
        ident_sweep *s = NULL;
        st = fio_read_sweep(path, IDENT_UNIT_NORM, &s, msg);
        ident_sweep_free(s);
        break;
    }
    case PARAMS: {
        char names[8][FIO_NAMELEN];
        double values[8];
        int n;
        st = fio_read_params(path, 8, names, values, &n, msg);
        break;
    }
    case SPEC: {
        static fio_spec spec;
        st = fio_read_spec(path, &spec, msg);
        break;
    }
    case CAMPAIGN: {
        fio_test *t = NULL;
        int n;
        st = fio_read_campaign(path, 3, &t, &n, msg);
        free(t);
        break;
    }
    }
    return st;
}

static const char *const reader_name[] = {"peaks", "configs", "sweep", "params", "spec", "campaign"};

typedef struct {
    reader r;
    const char *what, *text;
    int line;              /* the line the message must name; 0: the file is good */
    const char *must;      /* and a word it must hold */
} read_case;

static void run_cases(const read_case *cases, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        char path[256], msg[FIO_ERRLEN] = "", want[300];
        char name[32];
        snprintf(name, sizeof name, "case-%zu.%s", i, cases[i].r == SPEC ? "fit" : "csv");
        put(path, sizeof path, name, cases[i].text, strlen(cases[i].text));
        fio_status st = read_with(cases[i].r, path, msg);
        if (cases[i].line == 0) {
            if (st != FIO_OK)
                fail_msg("%s reader, %s: refused a good file: %s", reader_name[cases[i].r], cases[i].what, msg);
            continue;
        }
        snprintf(want, sizeof want, "%s:%d: ", path, cases[i].line);
        if (st == FIO_OK || strncmp(msg, want, strlen(want)) != 0 || (cases[i].must && !strstr(msg, cases[i].must)))
            fail_msg("%s reader, %s: status %d, message \"%s\"; want \"%s... %s\"", reader_name[cases[i].r],
                     cases[i].what, st, msg, want, cases[i].must ? cases[i].must : "");
    }
}

/* Row 12: a column given twice is refused by every reader (never the first one taken), and
 * the spec's statements too. */
static void test_repeated_columns_and_statements(void **state)
{
    (void)state;
    static const read_case cases[] = {
        {PEAKS, "freq twice", "config,theta1_deg,theta2_deg,theta3_deg,family,freq,freq\na,0,0,0,t,1,2\n", 1, "twice"},
        {PEAKS, "theta1_deg twice, spaces around",
         "config, theta1_deg ,theta1_deg,theta2_deg,theta3_deg,family,freq\na,0,0,0,0,t,1\n", 1, "twice"},
        {CONFIGS, "config twice", "config,theta1_deg,theta2_deg,theta3_deg,config\na,0,0,0,b\n", 1, "twice"},
        /* the sweep reader tells columns by meaning: two magnitudes are two candidates */
        {SWEEP, "magnitude twice", "freq,magnitude,magnitude\n1,1,1\n", 1, "candidate magnitude columns"},
        {SWEEP, "freq twice", "freq,freq,magnitude\n1,1,1\n", 1, "freq"},
        {PARAMS, "value twice", "name,value,value\nk,1,2\n", 1, "twice"},
        {PARAMS, "name twice, after a comment", "# made by hand\nname,name,value\nk,k,2\n", 2, "twice"},
        {CAMPAIGN, "input twice",
         "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,input\nt,s.csv,0,0,0,,tau1,th1,tau2\n", 1, "twice"},
        {SPEC, "starts twice", "data x.csv\nstarts 2\nstarts 3\n", 3, "twice"},
        {SPEC, "free twice", "free k\ndata x.csv\nfree m\n", 3, "twice"},
        {SPEC, "bound of one parameter twice", "data x.csv\nbound k 1 2\nbound m 1 2\nbound k 1 3\n", 4, "twice"},
        {SPEC, "set repeats (later wins, as --set)", "data x.csv\nset k 1\nset k 2\n", 0, NULL},
        {PARAMS, "a good parameters file", "name,value,stderr\nk,1,0.1\nm,2,\n", 0, NULL},
    };
    run_cases(cases, sizeof cases / sizeof cases[0]);
}

/* Rows 11 and 12: the spec's NUL byte named at its line, and the fit's own starts limit. */
static void test_spec_nul_and_starts_limit(void **state)
{
    (void)state;
    char path[256], msg[FIO_ERRLEN], text[128], want[300];
    static fio_spec spec;
    static const char nul[] = "data x.csv\nseed 1\nstarts\0 2\n";
    put(path, sizeof path, "nul.fit", nul, sizeof nul - 1);
    snprintf(want, sizeof want, "%s:3: NUL byte", path);
    assert_int_not_equal(fio_read_spec(path, &spec, msg), FIO_OK);
    if (!strstr(msg, want)) fail_msg("NUL: \"%s\", want \"%s\"", msg, want);
    /* a NUL is a NUL, not a long line, wherever it is */
    char longer[900];
    memset(longer, 'x', sizeof longer);
    memcpy(longer, "data x.csv\n#", 12);
    longer[600] = '\0';
    put(path, sizeof path, "nul-late.fit", longer, sizeof longer);
    assert_int_not_equal(fio_read_spec(path, &spec, msg), FIO_OK);
    if (!strstr(msg, ":2: NUL byte")) fail_msg("a late NUL: \"%s\"", msg);
    snprintf(text, sizeof text, "data x.csv\nstarts %d\n", IDENT_MAX_STARTS);
    put(path, sizeof path, "at-limit.fit", text, strlen(text));
    if (fio_read_spec(path, &spec, msg) != FIO_OK || spec.starts != IDENT_MAX_STARTS)
        fail_msg("starts %d (the limit) refused: %s", IDENT_MAX_STARTS, msg);
    snprintf(text, sizeof text, "data x.csv\nstarts %d\n", IDENT_MAX_STARTS + 1);
    put(path, sizeof path, "over-limit.fit", text, strlen(text));
    assert_int_not_equal(fio_read_spec(path, &spec, msg), FIO_OK);
    if (!strstr(msg, ":2: starts")) fail_msg("starts beyond the limit: \"%s\"", msg);
}

/* Rows 4 and 6: angles beyond 1e9 degrees, frequencies and sigmas beyond 1e50, with the line;
 * the limits themselves are read. */
static void test_value_limits(void **state)
{
    (void)state;
    static const read_case cases[] = {
        {PEAKS, "freq 1e308", "config,theta1_deg,theta2_deg,theta3_deg,family,freq\na,0,0,0,t,1\na,0,0,0,t,1e308\n", 3, "1e50"},
        {PEAKS, "freq 1.1e50", "config,theta1_deg,theta2_deg,theta3_deg,family,freq\na,0,0,0,t,1.1e50\n", 2, "1e50"},
        {PEAKS, "sigma 1e51", "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma\na,0,0,0,t,1,1e51\n", 2, "1e50"},
        {PEAKS, "freq and sigma at 1e50", "config,theta1_deg,theta2_deg,theta3_deg,family,freq,sigma\na,0,0,0,t,1e50,1e50\n", 0,
         NULL},
        {PEAKS, "theta2 1e308", "config,theta1_deg,theta2_deg,theta3_deg,family,freq\na,0,1e308,0,t,1\n", 2, "1e9"},
        {PEAKS, "theta3 -1.5e9", "config,theta1_deg,theta2_deg,theta3_deg,family,freq\na,0,0,-1.5e9,t,1\n", 2, "1e9"},
        {PEAKS, "angles at 1e9", "config,theta1_deg,theta2_deg,theta3_deg,family,freq\na,1e9,-1e9,0,t,1\n", 0, NULL},
        {CONFIGS, "theta1 1e308", "config,theta1_deg,theta2_deg,theta3_deg\na,0,0,0\nb,1e308,0,0\n", 3, "1e9"},
        {CONFIGS, "angles at 1e9", "config,theta1_deg,theta2_deg,theta3_deg\na,1e9,-1e9,0\n", 0, NULL},
        {CAMPAIGN, "theta2 -1e300",
         "test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output\nt,s.csv,0,-1e300,0,,tau1,th1\n", 2, "1e9"},
    };
    run_cases(cases, sizeof cases / sizeof cases[0]);
}

static double seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Row 11: 100,000 distinct configuration ids. A linear lookup per row took about 20 s (5e9
 * comparisons); the hash table, about 0.2 s. The bound is generous (sanitizers, a busy machine)
 * and still a quarter of the quadratic time. */
static void test_many_config_ids(void **state)
{
    (void)state;
    enum { N = 100000 };
    size_t cap = 64 + (size_t)N * 48;
    char *text = malloc(cap);
    assert_non_null(text);
    size_t n = (size_t)snprintf(text, cap, "config,theta1_deg,theta2_deg,theta3_deg,family,freq\n");
    for (int i = 0; i < N; i++)   /* ids that share long prefixes, so comparisons are not cheap */
        n += (size_t)snprintf(text + n, cap - n, "configuration-%07d,0,%d,0,t,%d.5\n", i, i % 180, 1 + i % 17);
    char path[256], msg[FIO_ERRLEN];
    put(path, sizeof path, "many.csv", text, n);
    free(text);
    ident_data *d = NULL;
    double t0 = seconds();
    fio_status st = fio_read_peaks(path, 3, IDENT_UNIT_NORM, &d, msg);
    double dt = seconds() - t0;
    if (st) fail_msg("100,000 configurations: %s", msg);
    assert_int_equal(ident_data_nconfigs(d), N);
    assert_int_equal(ident_data_find_config(d, "configuration-0099999"), N - 1);
    assert_int_equal(ident_data_find_config(d, "configuration-0050000"), 50000);
    assert_int_equal(ident_data_find_config(d, "configuration-01"), -1);
    ident_data_free(d);
    if (dt > 5.0) fail_msg("100,000 configurations read in %.2f s (want well under the 20 s of a linear lookup)", dt);
    printf("100,000 configuration ids read in %.3f s\n", dt);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_repeated_columns_and_statements),
        cmocka_unit_test(test_spec_nul_and_starts_limit),
        cmocka_unit_test(test_value_limits),
        cmocka_unit_test(test_many_config_ids),
    };
    return cmocka_run_group_tests_name("formats", tests, setup, teardown);
}
