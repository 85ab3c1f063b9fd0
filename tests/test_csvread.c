/* test_csvread.c: the CSV row reader: line numbers, comments, BOM, CRLF, quoting, and the
 * refusals (unterminated quote, NUL bytes, oversized fields, an open field while it grows). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "csvread.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char path[64];

static csvr *open_text(const char *text, size_t len)
{
    snprintf(path, sizeof path, "/tmp/flexid-csvr-XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *fp = fdopen(fd, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(text, 1, len, fp), len);
    fclose(fp);
    char err[256];
    csvr *r = csvr_open(path, err, sizeof err);
    assert_non_null(r);
    return r;
}

static void close_text(csvr *r)
{
    csvr_close(r);
    remove(path);
}

static void test_rows_and_lines(void **state)
{
    (void)state;
    const char text[] = "\xEF\xBB\xBF" "a,b,c\r\n# a comment\r\n\r\n1,\"x,y\",3\r\n"
                        "2,\"two\nlines\",4\n  # indented comment\n5,6,7";
    csvr *r = open_text(text, sizeof text - 1);
    assert_int_equal(csvr_next(r), 1);
    assert_int_equal(csvr_line(r), 1);
    assert_int_equal(csvr_nfields(r), 3);
    assert_string_equal(csvr_field(r, 0), "a");     /* BOM removed */
    assert_int_equal(csvr_column(r, "c"), 2);
    assert_int_equal(csvr_column(r, "d"), -1);
    assert_int_equal(csvr_next(r), 1);
    assert_int_equal(csvr_line(r), 4);
    assert_string_equal(csvr_field(r, 1), "x,y");
    assert_int_equal(csvr_next(r), 1);
    assert_int_equal(csvr_line(r), 5);
    assert_string_equal(csvr_field(r, 1), "two\nlines");
    assert_int_equal(csvr_next(r), 1);
    assert_int_equal(csvr_line(r), 8);                /* no newline at the end */
    assert_string_equal(csvr_field(r, 2), "7");
    assert_int_equal(csvr_next(r), 0);
    assert_int_equal(csvr_rewind(r), 0);
    assert_int_equal(csvr_next(r), 1);
    assert_string_equal(csvr_field(r, 0), "a");
    close_text(r);
}

static void expect_error(const char *text, size_t len, const char *needle)
{
    csvr *r = open_text(text, len);
    int got;
    while ((got = csvr_next(r)) == 1) {}
    if (got != -1 || !strstr(csvr_error(r), needle))
        fail_msg("expected an error containing \"%s\", got %d \"%s\"", needle, got, csvr_error(r));
    close_text(r);
}

static void test_refusals(void **state)
{
    (void)state;
    const char unterminated[] = "a,b\n1,\"open\n";
    expect_error(unterminated, sizeof unterminated - 1, ":2: unterminated");
    const char nul[] = "a,b\n1,2\n3,\0\n";
    expect_error(nul, sizeof nul - 1, ":3: NUL");
    size_t big = 3 * CSVR_MAX_FIELD;
    char *huge = malloc(big + 16);
    assert_non_null(huge);
    memcpy(huge, "a,b\n1,", 6);
    memset(huge + 6, 'x', big);
    memcpy(huge + 6 + big, "\n", 2);
    expect_error(huge, 6 + big + 1, ":2: field longer");
    char *longline = malloc(8 * CSVR_MAX_FIELD + 16);
    assert_non_null(longline);
    memset(longline, ',', 8 * CSVR_MAX_FIELD);
    expect_error(longline, 8 * CSVR_MAX_FIELD, ":1: line longer");
    free(huge);
    free(longline);
}

/* Issue 12 row 9: a quoted field that spans many lines is measured while it grows, so it is
 * refused at the field limit however far away its closing quote is, or if it never comes. */
static void test_open_field_limited_while_reading(void **state)
{
    (void)state;
    enum { LINES = 600, WIDTH = 1000 };   /* 600 kB in one field: beyond the 64 KiB limit */
    size_t cap = 64 + (size_t)LINES * (WIDTH + 1);
    char *text = malloc(cap);
    assert_non_null(text);
    for (int closed = 0; closed < 2; closed++) {
        size_t n = (size_t)snprintf(text, cap, "a,b\n1,\"");
        for (int i = 0; i < LINES; i++) {
            memset(text + n, 'x', WIDTH);
            n += WIDTH;
            text[n++] = '\n';
        }
        if (closed) text[n++] = '"';
        /* never closed: read after it closes, this was "unterminated quoted field"; closed
         * after 600 lines: it was refused only once the whole field had been held */
        csvr *r = open_text(text, n);
        assert_int_equal(csvr_next(r), 1);
        assert_int_equal(csvr_next(r), -1);
        if (!strstr(csvr_error(r), ":2: field longer than"))
            fail_msg("closed %d: got \"%s\", want the field limit at line 2", closed, csvr_error(r));
        close_text(r);
    }
    /* a quoted field just under the limit across lines is a field like any other */
    size_t n = (size_t)snprintf(text, cap, "a,b\n1,\"");
    for (int i = 0; i < 60; i++) {
        memset(text + n, 'y', WIDTH);
        n += WIDTH;
        text[n++] = '\n';
    }
    n += (size_t)snprintf(text + n, cap - n, "\"\n2,3\n");
    csvr *r = open_text(text, n);
    assert_int_equal(csvr_next(r), 1);
    assert_int_equal(csvr_next(r), 1);
    assert_int_equal(strlen(csvr_field(r, 1)), 60 * (WIDTH + 1));
    assert_int_equal(csvr_next(r), 1);
    assert_string_equal(csvr_field(r, 0), "2");
    close_text(r);
    free(text);
}

static void test_missing_file(void **state)
{
    (void)state;
    char err[256];
    assert_null(csvr_open("/nonexistent/x.csv", err, sizeof err));
    assert_non_null(strstr(err, "/nonexistent/x.csv: "));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rows_and_lines),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_open_field_limited_while_reading),
        cmocka_unit_test(test_missing_file),
    };
    return cmocka_run_group_tests_name("csvread", tests, NULL, NULL);
}
