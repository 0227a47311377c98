/* test_http_dashboard.c — railimpactd without --static-dir serves the dashboard compiled
 * into it (server/embed.cmake): GET / is dashboard/index.html byte for byte, every page file
 * is served with its type, and the npm files the page loads are there when `npm ci` ran
 * (dashboard/node_modules present); without them / is the page naming what is missing.
 * GET / asked for as JSON gets the service index; no path escapes the embedded set. */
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
#include <unistd.h>

#include "http_harness.h"

#define DASHBOARD RI_TEST_DATA_DIR "/../dashboard"
#define UPLOT "/node_modules/uplot/dist/uPlot.esm.js"

static ht_daemon D;

static int setup(void **state)
{
    (void)state;
    const char *args[] = {"--workers", "1", NULL};
    return ht_start(&D, args);
}

static int teardown(void **state)
{
    (void)state;
    return ht_stop(&D, SIGTERM, 30) == 0 ? 0 : -1;
}

static void get(const char *path, const char *const *headers, long status, ht_resp *r)
{
    assert_int_equal(ht_request(&D, "GET", path, headers, NULL, 0, 0, r), 0);
    if (r->status != status) {
        fail_msg("GET %s: %ld, want %ld", path, r->status, status);
    }
}

/* GET path answers 200 with the bytes of dashboard/<path> and a Content-Type starting
 * with type. */
static void assert_serves_file(const char *path, const char *type)
{
    char file[512], ct[128];
    snprintf(file, sizeof file, "%s%s", DASHBOARD, path);
    size_t len = 0;
    char *want = ht_read_file(file, &len);
    assert_non_null(want);
    ht_resp r;
    get(path, NULL, 200, &r);
    assert_int_equal(r.len, len);
    assert_memory_equal(r.body, want, len);
    assert_int_equal(ht_header(&r, "Content-Type", ct, sizeof ct), 0);
    if (strncmp(ct, type, strlen(type)) != 0) {
        fail_msg("GET %s: Content-Type %s, want %s", path, ct, type);
    }
    ht_resp_free(&r);
    free(want);
}

static int npm_ran(void)
{
    return access(DASHBOARD UPLOT, R_OK) == 0;
}

static void t_page(void **state)
{
    (void)state;
    if (!npm_ran()) {
        ht_resp r;
        get("/", NULL, 200, &r);
        assert_non_null(strstr(r.body, "the dashboard is missing"));
        assert_non_null(strstr(r.body, "uPlot.esm.js"));
        ht_resp_free(&r);
        get(UPLOT, NULL, 404, &r);
        ht_resp_free(&r);
        return;
    }
    ht_resp r;
    get("/", NULL, 200, &r);
    size_t len = 0;
    char *want = ht_read_file(DASHBOARD "/index.html", &len);
    assert_non_null(want);
    assert_int_equal(r.len, len);
    assert_memory_equal(r.body, want, len);
    free(want);
    ht_resp_free(&r);
    assert_serves_file("/index.html", "text/html");
    assert_serves_file("/js/app.js", "text/javascript");
    assert_serves_file("/js/plots.js", "text/javascript");
    assert_serves_file("/inventory.html", "text/html");
    assert_serves_file("/js/inventory.js", "text/javascript");
    assert_serves_file("/css/dashboard.css", "text/css");
    assert_serves_file(UPLOT, "text/javascript");
    assert_serves_file("/node_modules/uplot/dist/uPlot.min.css", "text/css");
}

static void t_index_json_and_confinement(void **state)
{
    (void)state;
    const char *accept_json[] = {"Accept: application/json", NULL};
    ht_resp r;
    get("/", accept_json, 200, &r);
    json_t *j = ht_json(&r);
    assert_non_null(j);
    assert_string_equal(json_string_value(json_object_get(j, "service")), "railimpactd");
    json_decref(j);
    ht_resp_free(&r);
    const char *missing[] = {"/nope.js", "/package.json", "/deps.cmake", "/%2e%2e/README.md",
                             "/node_modules/uplot/package.json"};
    for (size_t i = 0; i < sizeof missing / sizeof missing[0]; i++) {
        get(missing[i], NULL, 404, &r);
        ht_resp_free(&r);
    }
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {cmocka_unit_test(t_page),
                                       cmocka_unit_test(t_index_json_and_confinement)};
    int rc = cmocka_run_group_tests(tests, setup, teardown);
    curl_global_cleanup();
    return rc;
}
