/* test_http_engine.c — the job engine behind its interface (server/src/engine.h): the
 * engine is chosen at start by --queue / RAILIMPACTD_QUEUE, an unknown or unavailable
 * engine is refused with a message naming the flag and a non-zero exit, and the default
 * ("memory") serves the job API. Each test runs its own daemon on a loopback port. */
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
#include <sys/wait.h>

#include "http_harness.h"
#include "http_requests.h"

/* Runs the daemon with one --queue value (or the environment variable when env != 0) on
 * port 0; returns its exit status and its stderr in out. It must exit by itself. */
static int run_refused(const char *queue, int env, char *out, size_t n)
{
    char cmd[512];
    if (env) {
        snprintf(cmd, sizeof cmd,
                 "RAILIMPACTD_QUEUE='%s' timeout 20 %s --listen 127.0.0.1 --port 0 2>&1 "
                 ">/dev/null",
                 queue, RID_DAEMON_PATH);
    } else {
        snprintf(cmd, sizeof cmd,
                 "timeout 20 %s --listen 127.0.0.1 --port 0 --queue '%s' 2>&1 >/dev/null",
                 RID_DAEMON_PATH, queue);
    }
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t k = fread(out, 1, n - 1, p);
    out[k] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void t_queue_refused(void **state)
{
    (void)state;
    char err[1024];
    int rc = run_refused("bogus://x", 0, err, sizeof err);
    assert_true(rc != 0 && rc != 124); /* refused, not timed out */
    assert_non_null(strstr(err, "--queue bogus://x: unknown engine"));
    rc = run_refused("nonsense", 1, err, sizeof err);
    assert_true(rc != 0 && rc != 124);
    assert_non_null(strstr(err, "unknown engine"));
    /* Until the Redis engine is built in, redis:// is refused, not silently ignored. */
    rc = run_refused("redis://127.0.0.1:1/0", 0, err, sizeof err);
    assert_true(rc != 0 && rc != 124);
    assert_non_null(strstr(err, "Redis engine is not part of this build"));
}

/* "memory", spelled out, is the default engine: a job runs to the same bytes. */
static void t_queue_memory(void **state)
{
    (void)state;
    ht_daemon d, e;
    const char *a_def[] = {"--workers", "1", NULL};
    const char *a_mem[] = {"--workers", "1", "--queue", "memory", NULL};
    assert_int_equal(ht_start(&d, a_def), 0);
    assert_int_equal(ht_start(&e, a_mem), 0);
    ht_resp r1, r2;
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &r1), 0);
    assert_int_equal(ht_post_json(&e, "/v1/predict", HT_FIG7, &r2), 0);
    assert_int_equal(r1.status, 200);
    assert_int_equal(r2.status, 200);
    assert_string_equal(r1.body, r2.body);
    ht_resp_free(&r1);
    ht_resp_free(&r2);
    assert_int_equal(ht_request(&e, "GET", "/readyz", NULL, NULL, 0, 0, &r1), 0);
    assert_int_equal(r1.status, 200);
    ht_resp_free(&r1);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
    assert_int_equal(ht_stop(&e, SIGTERM, 60), 0);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_queue_refused),
        cmocka_unit_test(t_queue_memory),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    curl_global_cleanup();
    return rc;
}
