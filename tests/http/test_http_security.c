/* test_http_security.c — bearer token (every route but /healthz, constant-time check
 * seen from outside as: right token 200, wrong/missing 401 with WWW-Authenticate), CORS
 * (preflight grants only allow-listed origins; Access-Control-Allow-Origin also on error
 * responses), and --static-dir confinement. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <curl/curl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "http_harness.h"
#include "http_requests.h"

static ht_daemon D;
#define TOKEN "correct-horse-battery-staple"
#define ORIGIN "http://dash.example"
#define AUTH "Authorization: Bearer " TOKEN

static int setup(void **state)
{
    (void)state;
    const char *args[] = {"--token",
                          TOKEN,
                          "--cors-origin",
                          ORIGIN ",http://other.example",
                          "--static-dir",
                          RI_TEST_DATA_DIR "/http/static",
                          NULL};
    return ht_start(&D, args);
}

static int teardown(void **state)
{
    (void)state;
    return ht_stop(&D, SIGTERM, 30) == 0 ? 0 : -1;
}

static long status_of(const char *method, const char *path, const char *const *h,
                      const char *body)
{
    ht_resp r;
    ht_request(&D, method, path, h, body, body ? strlen(body) : 0, 0, &r);
    long s = r.status;
    ht_resp_free(&r);
    return s;
}

static void t_token(void **state)
{
    (void)state;
    const char *none[] = {"Content-Type: application/json", NULL};
    const char *good[] = {AUTH, "Content-Type: application/json", NULL};
    const char *bad[] = {"Authorization: Bearer correct-horse-battery-stapl",
                         "Content-Type: application/json", NULL};
    const char *longer[] = {AUTH "e", "Content-Type: application/json", NULL};
    const char *basic[] = {"Authorization: Basic Zm9vOmJhcg==", NULL};
    const char *paths[] = {"/readyz", "/metrics", "/v1/presets", "/openapi.json"};
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
        assert_int_equal(status_of("GET", paths[i], none, NULL), 401);
        assert_int_equal(status_of("GET", paths[i], bad, NULL), 401);
        assert_int_equal(status_of("GET", paths[i], longer, NULL), 401);
        assert_int_equal(status_of("GET", paths[i], basic, NULL), 401);
        assert_int_equal(status_of("GET", paths[i], good, NULL), 200);
    }
    assert_int_equal(status_of("GET", "/healthz", none, NULL), 200);
    assert_int_equal(status_of("POST", "/v1/predict", none, HT_FIG7), 401);
    assert_int_equal(status_of("POST", "/v1/predictions", bad, HT_FIG7), 401);
    assert_int_equal(
        status_of("GET", "/v1/predictions/0123456789abcdef0123456789abcdef", none, NULL), 401);
    assert_int_equal(status_of("POST", "/v1/predict", good, HT_FIG7), 200);
    /* unknown paths do not reveal themselves without the token */
    assert_int_equal(status_of("GET", "/v1/nothing", none, NULL), 401);
    ht_resp r;
    char v[128];
    ht_request(&D, "GET", "/metrics", none, NULL, 0, 0, &r);
    assert_int_equal(ht_header(&r, "WWW-Authenticate", v, sizeof v), 0);
    assert_int_equal(strncmp(v, "Bearer", 6), 0);
    ht_resp_free(&r);
}

static void t_cors(void **state)
{
    (void)state;
    const char *pre[] = {"Origin: " ORIGIN, "Access-Control-Request-Method: POST",
                         "Access-Control-Request-Headers: authorization, content-type", NULL};
    ht_resp r;
    char v[256];
    assert_int_equal(ht_request(&D, "OPTIONS", "/v1/predictions", pre, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 204);
    assert_int_equal(ht_header(&r, "Access-Control-Allow-Origin", v, sizeof v), 0);
    assert_string_equal(v, ORIGIN);
    assert_int_equal(ht_header(&r, "Access-Control-Allow-Methods", v, sizeof v), 0);
    assert_non_null(strstr(v, "POST"));
    assert_int_equal(ht_header(&r, "Access-Control-Allow-Headers", v, sizeof v), 0);
    assert_non_null(strstr(v, "Authorization"));
    assert_non_null(strstr(v, "Content-Type"));
    assert_int_equal(ht_header(&r, "Vary", v, sizeof v), 0);
    assert_string_equal(v, "Origin");
    ht_resp_free(&r);

    const char *evil[] = {"Origin: http://evil.example", "Access-Control-Request-Method: POST",
                          NULL};
    assert_int_equal(ht_request(&D, "OPTIONS", "/v1/predictions", evil, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 403);
    assert_int_not_equal(ht_header(&r, "Access-Control-Allow-Origin", v, sizeof v), 0);
    ht_resp_free(&r);

    /* the grant is on error responses too (here a 401 and a 404) */
    const char *get401[] = {"Origin: " ORIGIN, NULL};
    assert_int_equal(ht_request(&D, "GET", "/metrics", get401, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 401);
    assert_int_equal(ht_header(&r, "Access-Control-Allow-Origin", v, sizeof v), 0);
    assert_string_equal(v, ORIGIN);
    ht_resp_free(&r);
    const char *get404[] = {"Origin: http://other.example", AUTH, NULL};
    assert_int_equal(ht_request(&D, "GET", "/v1/predictions/0123456789abcdef0123456789abcdef",
                                get404, NULL, 0, 0, &r),
                     0);
    assert_int_equal(r.status, 404);
    assert_int_equal(ht_header(&r, "Access-Control-Allow-Origin", v, sizeof v), 0);
    assert_string_equal(v, "http://other.example");
    ht_resp_free(&r);
    const char *get_evil[] = {"Origin: http://evil.example", AUTH, NULL};
    assert_int_equal(ht_request(&D, "GET", "/v1/presets", get_evil, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_int_not_equal(ht_header(&r, "Access-Control-Allow-Origin", v, sizeof v), 0);
    ht_resp_free(&r);
}

static void t_static(void **state)
{
    (void)state;
    ht_resp r;
    char v[128];
    assert_int_equal(ht_request(&D, "GET", "/", NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.body, "railimpactd test page"));
    assert_int_equal(ht_header(&r, "Content-Type", v, sizeof v), 0);
    assert_int_equal(strncmp(v, "text/html", 9), 0);
    ht_resp_free(&r);
    assert_int_equal(status_of("GET", "/app.css", NULL, NULL), 200);
    assert_int_equal(status_of("GET", "/missing.js", NULL, NULL), 404);
    assert_int_equal(status_of("GET", "/../test_http_security.c", NULL, NULL), 404);
    assert_int_equal(status_of("GET", "/%2e%2e/test_http_security.c", NULL, NULL), 404);
    assert_int_equal(status_of("GET", "/%2e%2e/%2e%2e/CMakeLists.txt", NULL, NULL), 404);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {cmocka_unit_test(t_token), cmocka_unit_test(t_cors),
                                       cmocka_unit_test(t_static)};
    int rc = cmocka_run_group_tests(tests, setup, teardown);
    curl_global_cleanup();
    return rc;
}
