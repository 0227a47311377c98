/* test_encode.c — the response serialiser (api/src/encode.c, issue 10) writes exactly what
 * json_dumps(v, JSON_COMPACT | JSON_REAL_PRECISION(10)) wrote before: the number formatter
 * against jansson on random doubles (every exponent, and the ranges histories hold) and on
 * edge values (ties, powers of ten and their neighbours, zero, subnormals, extremes); the
 * whole serialiser against json_dumps on every reference response of tests/cases and on
 * strings that need escaping; invalid UTF-8 is refused by both. */
#include <dirent.h>
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "../../api/src/encode.h"
#include "railimpact_api/api.h"
#include "ri_test_util.h"

#define JANSSON_FLAGS (JSON_COMPACT | JSON_REAL_PRECISION(10))

/* jansson's text of the real x. */
static void reference(double x, char out[64])
{
    json_t *a = json_array();
    json_array_append_new(a, json_real(x));
    char *s = json_dumps(a, JANSSON_FLAGS);
    json_decref(a);
    assert_non_null(s);
    snprintf(out, 64, "%.*s", (int)strlen(s) - 2, s + 1); /* without the brackets */
    free(s);
}

static int check_real(double x)
{
    char want[64], got[32];
    if (!isfinite(x)) {
        return 0; /* json_real refuses non-finite numbers: nothing to compare */
    }
    reference(x, want);
    const size_t n = ri_api_format_real(x, got);
    if (n != strlen(got) || strcmp(got, want) != 0) {
        print_error("%.17g: got \"%s\", jansson \"%s\"\n", x, got, want);
        return 1;
    }
    return 0;
}

static uint64_t rng = 0x9E3779B97F4A7C15ULL;
static uint64_t next_u64(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
}

static void random_doubles(void **state)
{
    (void)state;
    int bad = 0;
    for (int i = 0; i < 200000 && bad < 10; i++) {
        uint64_t u = next_u64();
        double x;
        memcpy(&x, &u, sizeof x);
        if (isfinite(x)) {
            bad += check_real(x);
        }
        /* the ranges of histories: kN, mm, s (1e-6 ... 1e3), both signs */
        const double y = ((double)(next_u64() >> 11) / 9007199254740992.0 - 0.5) *
                         pow(10.0, (double)(int)(next_u64() % 10) - 6.0);
        bad += check_real(y);
    }
    assert_int_equal(bad, 0);
}

static void edge_values(void **state)
{
    (void)state;
    const double v[] = {0.0,
                        -0.0,
                        DBL_MIN,
                        DBL_MIN / 4.0,
                        DBL_TRUE_MIN,
                        DBL_MAX,
                        -DBL_MAX,
                        1.0,
                        -1.0,
                        0.1,
                        0.5,
                        1e-5,
                        1e-4,
                        9.9999999995e-5,
                        0.00012345678905,
                        1e9,
                        1e10,
                        9999999999.5,
                        9999999999.0,
                        99999999995.0,
                        12345678905.0,
                        12345678915.0,
                        123456789012.0,
                        1e22,
                        1e23,
                        1e27,
                        1e28,
                        1e-18,
                        1e-19,
                        1e-300,
                        100.0,
                        4.0842882,
                        5.9179234,
                        1234567890.5,
                        2.5e-7};
    int bad = 0;
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        bad += check_real(v[i]);
        bad += check_real(nextafter(v[i], INFINITY));
        bad += check_real(nextafter(v[i], -INFINITY));
    }
    for (int e = -30; e <= 40; e++) { /* powers of ten and their neighbours */
        const double p = pow(10.0, e);
        bad += check_real(p) + check_real(nextafter(p, 0.0)) + check_real(nextafter(p, 1e300));
    }
    assert_int_equal(bad, 0);
}

static void same_as_jansson(const json_t *v, const char *what)
{
    char *a = ri_api_dumps(v), *b = json_dumps(v, JANSSON_FLAGS);
    if (!a || !b || strcmp(a, b) != 0) {
        print_error("%s: the serialisers differ (%zu vs %zu bytes)\n", what, a ? strlen(a) : 0,
                    b ? strlen(b) : 0);
    }
    assert_non_null(a);
    assert_non_null(b);
    assert_string_equal(a, b);
    free(a);
    free(b);
}

static void strings_and_structure(void **state)
{
    (void)state;
    json_t *o = json_pack("{s:s, s:[i, I, b, b, n, f, {}, []], s:{s:s}}", "quote\"back\\slash",
                          "tab\t nl\n cr\r bs\b ff\f ctl\x01\x1f / é € 𝄞", "list", 42,
                          (json_int_t)-9007199254740993LL, 1, 0, 1e-5, "nested", "x", "");
    assert_non_null(o);
    same_as_jansson(o, "strings");
    json_decref(o);
    /* invalid UTF-8 (a string made without jansson's check): both refuse */
    json_t *bad = json_array();
    json_array_append_new(bad, json_string_nocheck("\xC3\x28"));
    assert_null(ri_api_dumps(bad));
    char *s = json_dumps(bad, JANSSON_FLAGS);
    assert_null(s);
    json_decref(bad);
    assert_null(ri_api_dumps(NULL));
}

/* Every reference case's response (histories included) serialises byte for byte as
 * jansson did. */
static void reference_responses(void **state)
{
    (void)state;
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/cases", RI_TEST_DATA_DIR);
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *de;
    int n = 0;
    /* readdir is safe on a stream no other thread uses */
    while ((de = readdir(d))) { /* NOLINT(concurrency-mt-unsafe) */
        char p[2048];
        size_t len = 0;
        snprintf(p, sizeof p, "%s/%s/request.json", dir, de->d_name);
        char *body = de->d_name[0] != '.' ? ri_test_read_file(p, &len) : NULL;
        if (!body) {
            continue;
        }
        ri_api_problem pb;
        json_t *resp = ri_api_predict(body, len, &pb);
        json_t *out = resp ? resp : ri_api_problem_json(&pb);
        same_as_jansson(out, de->d_name);
        json_decref(out);
        free(body);
        n++;
    }
    closedir(d);
    print_message("%d responses identical\n", n);
    assert_true(n > 10);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_doubles),
        cmocka_unit_test(edge_values),
        cmocka_unit_test(strings_and_structure),
        cmocka_unit_test(reference_responses),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
