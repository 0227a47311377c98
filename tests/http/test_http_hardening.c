/* test_http_hardening.c — what an attacker or a careless operator tries first:
 * - a second daemon on a busy port exits non-zero with a message (no SO_REUSEPORT sharing);
 * - the token: --token-file / RAILIMPACTD_TOKEN_FILE, an empty --token= refused;
 * - HTTP framing (raw sockets): conflicting Content-Length, HTTP/1.1 without Host,
 *   Transfer-Encoding other than chunked, %00 in the path — refused at once as
 *   application/problem+json;
 * - headers: nosniff everywhere, CSP and framing refused on the dashboard, --cors-origin '*'
 *   answers '*' (never an echo of "Origin: null"), a Keep-Alive hint under the idle timeout;
 * - --static-dir: a FIFO (would block an HTTP thread in open()) and dotfiles are 404. */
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
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "http_harness.h"
#include "http_requests.h"

static char tmpdir[64];
/* The daemon of the running test, stopped by teardown() whatever happened (one left
 * running would hold ctest's output pipe open). */
static ht_daemon D;

static int teardown(void **state)
{
    (void)state;
    return D.pid > 0 && ht_stop(&D, SIGTERM, 30) != 0 ? -1 : 0;
}
static const char *const static_dir = RI_TEST_DATA_DIR "/http/static";

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void write_file(const char *name, const char *text, mode_t mode, char *path, size_t n)
{
    snprintf(path, n, "%s/%s", tmpdir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    chmod(path, mode);
}

static long status_with(const ht_daemon *d, const char *path, const char *header)
{
    const char *h[] = {header, NULL};
    ht_resp r;
    ht_request(d, "GET", path, header ? h : NULL, NULL, 0, 0, &r);
    long s = r.status;
    ht_resp_free(&r);
    return s;
}

static void t_busy_port(void **state)
{
    (void)state;
    assert_int_equal(ht_start(&D, NULL), 0);
    char port[16], out[2048];
    snprintf(port, sizeof port, "%u", D.port);
    const char *args[] = {"--port", port, NULL};
    int rc = ht_run_exit(args, 10, out, sizeof out);
    print_message("  second daemon on port %s: exit %d: %s", port, rc, out);
    assert_true(rc > 0); /* exited by itself, with an error */
    assert_non_null(strstr(out, "Address already in use"));
    assert_int_equal(status_with(&D, "/healthz", NULL), 200); /* the first one is intact */
    assert_int_equal(ht_stop(&D, SIGTERM, 30), 0);
}

static void expect_refused(const char *const *args, const char *why)
{
    char out[2048];
    int rc = ht_run_exit(args, 10, out, sizeof out);
    print_message("  %s: exit %d: %s", why, rc, out);
    assert_int_equal(rc, 2);
    assert_null(strstr(out, "listening on"));
}

static void check_token(const char *const *args, const char *token)
{
    char auth[128];
    snprintf(auth, sizeof auth, "Authorization: Bearer %s", token);
    assert_int_equal(ht_start(&D, args), 0);
    assert_int_equal(status_with(&D, "/v1/presets", NULL), 401);
    assert_int_equal(status_with(&D, "/v1/presets", "Authorization: Bearer wrong"), 401);
    assert_int_equal(status_with(&D, "/v1/presets", auth), 200);
    assert_int_equal(ht_stop(&D, SIGTERM, 30), 0);
}

static void t_token(void **state)
{
    (void)state;
    char file[128], empty[128], fifo[128];
    write_file("token", "s3cret-from-file\n", 0600, file, sizeof file);
    write_file("empty", "\n", 0600, empty, sizeof empty);
    snprintf(fifo, sizeof fifo, "%s/token.fifo", tmpdir);
    assert_int_equal(mkfifo(fifo, 0600), 0);

    const char *flag[] = {"--token-file", file, NULL};
    check_token(flag, "s3cret-from-file");
    /* inherited by the daemon; the test is single-threaded */
    setenv("RAILIMPACTD_TOKEN_FILE", file, 1); /* NOLINT(concurrency-mt-unsafe) */
    check_token(NULL, "s3cret-from-file");
    unsetenv("RAILIMPACTD_TOKEN_FILE"); /* NOLINT(concurrency-mt-unsafe) */

    const char *blank[] = {"--token=", NULL};
    expect_refused(blank, "--token=");
    const char *blank2[] = {"--token", "", NULL};
    expect_refused(blank2, "--token ''");
    const char *no_token[] = {"--token-file", empty, NULL};
    expect_refused(no_token, "empty token file");
    const char *missing[] = {"--token-file", "/nonexistent/token", NULL};
    expect_refused(missing, "missing token file");
    const char *pipe[] = {"--token-file", fifo, NULL};
    expect_refused(pipe, "FIFO as token file"); /* and it does not hang */
    const char *both[] = {"--token", "a", "--token-file", file, NULL};
    expect_refused(both, "--token and --token-file");
    unlink(fifo);
    unlink(empty);
    unlink(file);
}

/* One raw request; the answer must be status, as application/problem+json, within 3 s. */
static void expect_raw(const ht_daemon *d, const char *req, long status)
{
    ht_resp r;
    double t0 = now_s();
    int rc = ht_raw(d, req, strlen(req), 5, &r);
    double dt = now_s() - t0;
    char v[128] = "";
    ht_header(&r, "Content-Type", v, sizeof v);
    print_message("  %.40s... -> %ld %s in %.2f s: %.120s\n", req, r.status, v, dt, r.body);
    assert_int_equal(rc, 0);
    assert_int_equal(r.status, status);
    assert_string_equal(v, "application/problem+json");
    assert_true(dt < 3);
    ht_resp_free(&r);
}

static void t_framing(void **state)
{
    (void)state;
    const char *args[] = {"--static-dir", static_dir, NULL};
    assert_int_equal(ht_start(&D, args), 0);
    expect_raw(&D,
               "POST /v1/predict HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
               "Content-Length: 2\r\nContent-Length: 40\r\n\r\n{}",
               400);
    expect_raw(&D, "GET /healthz HTTP/1.1\r\nConnection: close\r\n\r\n", 400);
    expect_raw(&D, "GET /healthz HTTP/1.1\r\nHost: a\r\nHost: b\r\nConnection: close\r\n\r\n",
               400);
    expect_raw(&D,
               "POST /v1/predictions HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
               "Transfer-Encoding: gzip\r\n\r\n",
               501);
    expect_raw(&D,
               "POST /v1/predictions HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
               "Transfer-Encoding: chunked\r\nContent-Length: 5\r\n\r\n0\r\n\r\n",
               400);
    /* %00 would cut the decoded path: the job itself (200) or index.html would answer */
    char *id = ht_submit(&D, HT_FIG7);
    assert_non_null(id);
    char req[256];
    snprintf(req, sizeof req,
             "GET /v1/predictions/%s HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n", id);
    ht_resp ok;
    assert_int_equal(ht_raw(&D, req, strlen(req), 5, &ok), 0);
    assert_int_equal(ok.status, 200);
    ht_resp_free(&ok);
    snprintf(req, sizeof req,
             "GET /v1/predictions/%s%%00 HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n", id);
    expect_raw(&D, req, 400);
    free(id);
    expect_raw(&D, "GET /index.html%00.txt HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n",
               400);
    assert_int_equal(ht_stop(&D, SIGTERM, 30), 0);
}

static void header_is(const ht_resp *r, const char *name, const char *want)
{
    char v[512];
    assert_int_equal(ht_header(r, name, v, sizeof v), 0);
    assert_string_equal(v, want);
}

static void t_headers(void **state)
{
    (void)state;
    const char *args[] = {
        "--cors-origin", "*", "--static-dir", static_dir, "--connection-timeout-s", "20", NULL};
    assert_int_equal(ht_start(&D, args), 0);
    const char *paths[] = {"/healthz", "/v1/presets", "/v1/nothing", "/index.html"};
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
        const char *h[] = {"Origin: null", NULL};
        ht_resp r;
        assert_int_equal(ht_request(&D, "GET", paths[i], h, NULL, 0, 0, &r), 0);
        header_is(&r, "X-Content-Type-Options", "nosniff");
        header_is(&r, "Access-Control-Allow-Origin", "*"); /* not "null" */
        header_is(&r, "X-Frame-Options", "DENY");
        char v[512];
        assert_int_equal(ht_header(&r, "Content-Security-Policy", v, sizeof v), 0);
        assert_non_null(strstr(v, "frame-ancestors 'none'"));
        assert_int_equal(ht_header(&r, "Keep-Alive", v, sizeof v), 0);
        long n = strncmp(v, "timeout=", 8) == 0 ? strtol(v + 8, NULL, 10) : 0;
        assert_true(n >= 1 && n < 20); /* under --connection-timeout-s */
        ht_resp_free(&r);
    }
    ht_resp r;
    assert_int_equal(ht_request(&D, "GET", "/", NULL, NULL, 0, 0, &r), 0);
    char v[512];
    assert_int_equal(ht_header(&r, "Content-Security-Policy", v, sizeof v), 0);
    assert_non_null(strstr(v, "default-src 'self'"));
    assert_non_null(strstr(v, "object-src 'none'"));
    ht_resp_free(&r);
    const char *pre[] = {"Origin: null", "Access-Control-Request-Method: POST", NULL};
    assert_int_equal(ht_request(&D, "OPTIONS", "/v1/predictions", pre, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 204);
    header_is(&r, "Access-Control-Allow-Origin", "*");
    ht_resp_free(&r);
    assert_int_equal(ht_stop(&D, SIGTERM, 30), 0);

    const char *null_origin[] = {"--cors-origin", "http://a.example,null", NULL};
    expect_refused(null_origin, "--cors-origin null");
}

static void t_static_fifo(void **state)
{
    (void)state;
    char path[128], fifo[128];
    write_file("index.html", "<!doctype html><title>t</title>\n", 0644, path, sizeof path);
    write_file(".env", "SECRET=1\n", 0644, path, sizeof path);
    snprintf(fifo, sizeof fifo, "%s/pipe.js", tmpdir);
    assert_int_equal(mkfifo(fifo, 0644), 0);
    const char *args[] = {"--static-dir", tmpdir, "--http-threads", "1", NULL};
    assert_int_equal(ht_start(&D, args), 0);
    for (int i = 0; i < 3; i++) { /* each would have blocked the only HTTP thread */
        expect_raw(&D, "GET /pipe.js HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n", 404);
    }
    expect_raw(&D, "GET /.env HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n", 404);
    assert_int_equal(status_with(&D, "/index.html", NULL), 200);
    assert_int_equal(status_with(&D, "/healthz", NULL), 200);
    double t0 = now_s();
    assert_int_equal(ht_stop(&D, SIGTERM, 15), 0);
    assert_true(now_s() - t0 < 10);
    unlink(fifo);
    snprintf(path, sizeof path, "%s/.env", tmpdir);
    unlink(path);
    snprintf(path, sizeof path, "%s/index.html", tmpdir);
    unlink(path);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/ri_harden_XXXXXX");
    if (!mkdtemp(tmpdir)) {
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(t_busy_port, teardown),
        cmocka_unit_test_teardown(t_token, teardown),
        cmocka_unit_test_teardown(t_framing, teardown),
        cmocka_unit_test_teardown(t_headers, teardown),
        cmocka_unit_test_teardown(t_static_fifo, teardown),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    rmdir(tmpdir);
    curl_global_cleanup();
    return rc;
}
