/* test_cases.c — data-driven contract tests: every directory tests/cases/<name>/ holds a
 * request.json and an expected.json, and is one cmocka test.
 *
 * expected.json:
 *   {"exit": 0, "checks": [ ... ]}             the request must succeed, then each check:
 *      {"pointer": P, "value": x, "tol": t}     |v(P) - x| <= t (number)
 *      {"pointer": P, "min": a, "max": b}       a <= v(P) <= b (either bound optional)
 *      {"pointer": P, "equals": J}              v(P) equals the JSON value J
 *      {"pointer": P, "length": n}              v(P) is an array (or object) of size n
 *      {"pointer": P, "absent": true}           nothing at P
 *      {"pointer": P, "greater_than": Q}        v(P) > v(Q) (numbers; for trends)
 *      {"pointer": P, "minus": Q, ...}          value/min/max apply to v(P) - v(Q)
 *   {"exit": 2, "status": 422, "error_pointer": P, "line": n}   the request must fail so
 *      (status, line optional); exit is ri_api_exit_code() — what the CLI would return.
 * The "why" member of a check is a comment that is printed when the check fails. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "railimpact_api/api.h"
#include "ri_test_util.h"

#define MAX_CASES 256

/* RFC 6901 evaluation (borrowed reference or NULL). */
static json_t *pointer_get(json_t *root, const char *ptr)
{
    json_t *cur = root;
    const char *p = ptr;
    while (cur && *p == '/') {
        char tok[256];
        size_t k = 0;
        for (p++; *p && *p != '/' && k + 1 < sizeof tok; p++) {
            if (*p == '~' && (p[1] == '0' || p[1] == '1')) {
                tok[k++] = p[1] == '0' ? '~' : '/';
                p++;
            } else {
                tok[k++] = *p;
            }
        }
        tok[k] = '\0';
        if (json_is_object(cur)) {
            cur = json_object_get(cur, tok);
        } else if (json_is_array(cur)) {
            char *end;
            const unsigned long i = strtoul(tok, &end, 10);
            cur = (*tok && !*end) ? json_array_get(cur, i) : NULL;
        } else {
            cur = NULL;
        }
    }
    return *p ? NULL : cur;
}

static void run_check(const char *name, json_t *resp, json_t *chk)
{
    const char *ptr = json_string_value(json_object_get(chk, "pointer"));
    const char *why = json_string_value(json_object_get(chk, "why"));
    assert_non_null(ptr);
    json_t *v = pointer_get(resp, ptr);
    json_t *e;
    print_message("  [%s] %s%s%s\n", name, ptr, why ? " — " : "", why ? why : "");
    if (json_is_true(json_object_get(chk, "absent"))) {
        assert_null(v);
        return;
    }
    if (!v) {
        fail_msg("%s: nothing at %s", name, ptr);
    }
    double x = json_number_value(v);
    if ((e = json_object_get(chk, "minus"))) {
        json_t *w = pointer_get(resp, json_string_value(e));
        if (!json_is_number(v) || !json_is_number(w)) {
            fail_msg("%s: %s or %s is not a number", name, ptr, json_string_value(e));
        }
        x -= json_number_value(w);
        print_message("      difference %s - %s\n", ptr, json_string_value(e));
    }
    if ((e = json_object_get(chk, "value"))) {
        const double want = json_number_value(e);
        const double tol = json_number_value(json_object_get(chk, "tol"));
        print_message("      got %.6g, want %.6g ± %.3g\n", x, want, tol);
        assert_true(json_is_number(v));
        assert_true(fabs(x - want) <= tol);
    }
    if ((e = json_object_get(chk, "min"))) {
        print_message("      got %.6g, want >= %.6g\n", x, json_number_value(e));
        assert_true(json_is_number(v) && x >= json_number_value(e));
    }
    if ((e = json_object_get(chk, "max"))) {
        print_message("      got %.6g, want <= %.6g\n", x, json_number_value(e));
        assert_true(json_is_number(v) && x <= json_number_value(e));
    }
    if ((e = json_object_get(chk, "equals"))) {
        assert_true(json_equal(v, e));
    }
    if ((e = json_object_get(chk, "length"))) {
        const size_t n = json_is_array(v) ? json_array_size(v) : json_object_size(v);
        print_message("      length %zu, want %lld\n", n, (long long)json_integer_value(e));
        assert_int_equal(n, json_integer_value(e));
    }
    if ((e = json_object_get(chk, "greater_than"))) {
        json_t *w = pointer_get(resp, json_string_value(e));
        assert_non_null(w);
        print_message("      %.6g > %.6g (%s)?\n", json_number_value(v), json_number_value(w),
                      json_string_value(e));
        assert_true(json_number_value(v) > json_number_value(w));
    }
}

static void test_case(void **state)
{
    const char *name = *state;
    char path[1024];
    size_t len = 0, elen = 0;
    snprintf(path, sizeof path, "%s/cases/%s/request.json", RI_TEST_DATA_DIR, name);
    char *body = ri_test_read_file(path, &len);
    assert_non_null(body);
    snprintf(path, sizeof path, "%s/cases/%s/expected.json", RI_TEST_DATA_DIR, name);
    char *etext = ri_test_read_file(path, &elen);
    assert_non_null(etext);
    json_error_t je;
    json_t *exp = json_loadb(etext, elen, JSON_REJECT_DUPLICATES, &je);
    if (!exp) {
        fail_msg("%s/expected.json: %s (line %d)", name, je.text, je.line);
    }

    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    json_t *resp = ri_api_predict(body, len, &pb);
    const int exit_code = resp ? 0 : ri_api_exit_code(&pb);
    const int want_exit = (int)json_integer_value(json_object_get(exp, "exit"));
    if (exit_code != want_exit) {
        fail_msg("%s: exit %d, want %d (%d %s: %s at \"%s\")", name, exit_code, want_exit,
                 pb.status, pb.title, pb.detail, pb.pointer);
    }
    if (!resp) {
        print_message("  [%s] %d at \"%s\": %s\n", name, pb.status, pb.pointer, pb.detail);
        json_t *e;
        if ((e = json_object_get(exp, "status"))) {
            assert_int_equal(pb.status, json_integer_value(e));
        }
        if ((e = json_object_get(exp, "error_pointer"))) {
            assert_string_equal(pb.pointer, json_string_value(e));
        }
        if ((e = json_object_get(exp, "line"))) {
            assert_int_equal(pb.line, json_integer_value(e));
        }
    } else {
        size_t i;
        json_t *chk;
        json_array_foreach(json_object_get(exp, "checks"), i, chk)
        {
            run_check(name, resp, chk);
        }
    }
    json_decref(resp);
    json_decref(exp);
    free(body);
    free(etext);
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

int main(void)
{
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/cases", RI_TEST_DATA_DIR);
    DIR *d = opendir(dir);
    if (!d) {
        fprintf(stderr, "test_cases: cannot open %s\n", dir);
        return 1;
    }
    char *names[MAX_CASES];
    size_t n = 0;
    struct dirent *de;
    /* readdir is safe on a stream no other thread uses (POSIX; readdir_r is deprecated) */
    while ((de = readdir(d)) && n < MAX_CASES) { /* NOLINT(concurrency-mt-unsafe) */
        char p[2048];
        snprintf(p, sizeof p, "%s/%s/request.json", dir, de->d_name);
        FILE *f = de->d_name[0] != '.' ? fopen(p, "rb") : NULL;
        if (f) {
            fclose(f);
            names[n++] = strdup(de->d_name);
        }
    }
    closedir(d);
    qsort(names, n, sizeof *names, cmp_str);
    struct CMUnitTest *tests = calloc(n ? n : 1, sizeof *tests);
    for (size_t i = 0; i < n; i++) {
        tests[i] = (struct CMUnitTest){names[i], test_case, NULL, NULL, names[i]};
    }
    const int rc = n ? _cmocka_run_group_tests("cases", tests, n, NULL, NULL) : 1;
    for (size_t i = 0; i < n; i++) {
        free(names[i]);
    }
    free(tests);
    return rc;
}
