/* test_http_callbacks.c — completion callbacks of prediction jobs, seen from outside: a
 * receiver on a loopback port (http_receiver.c) gets the job's status document once, with
 * a signature the test recomputes; a receiver refusing the first attempt (503) gets the
 * retry and the job's status shows both attempts; a redirect is not followed; destinations
 * outside the allow-list (or any, without one) are refused with 422 naming /callback/url
 * and nothing is queued; an unreachable receiver ends "failed" after --callback-max-s with
 * every attempt recorded; a cancelled job's callback carries its error; on SIGTERM a
 * delivery waiting for its retry gets its last chance at once. Inventory jobs (JSON
 * "callback" member, multipart part callback_url) are delivered the same way. Each test has
 * its own daemon and receiver. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../common/ri_inventory_smallest.h"
#include "http_harness.h"
#include "http_receiver.h"
#include "http_requests.h"

#define SECRET "s3cr3t-for-the-callback-tests"

static char secret_file[64];

static void nap(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

static int setup(void **state)
{
    (void)state;
    snprintf(secret_file, sizeof secret_file, "/tmp/ri-cb-secret-XXXXXX");
    int fd = mkstemp(secret_file);
    if (fd < 0) {
        return -1;
    }
    int ok = write(fd, SECRET "\n", sizeof SECRET) == (ssize_t)sizeof SECRET;
    close(fd);
    return ok ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    unlink(secret_file);
    return 0;
}

/* A daemon allowing http://127.0.0.1:PORT/hooks (PORT: the receiver's, or any), with fast
 * retries bounded by max_s; extra: more arguments (NULL-terminated, may be NULL). */
static void start_daemon(ht_daemon *d, unsigned port, const char *max_s, const char *backoff_s,
                         const char *const *extra)
{
    char allow[96];
    snprintf(allow, sizeof allow, "http://127.0.0.1:%u/hooks", port);
    const char *args[24] = {"--workers",
                            "1",
                            "--callback-allow",
                            allow,
                            "--callback-secret-file",
                            secret_file,
                            "--callback-max-s",
                            max_s,
                            "--callback-backoff-s",
                            backoff_s,
                            "--callback-timeout-s",
                            "2"};
    size_t n = 12;
    for (size_t i = 0; extra && extra[i] && n + 1 < 24; i++) {
        args[n++] = extra[i];
    }
    args[n] = NULL;
    assert_int_equal(ht_start(d, args), 0);
}

/* A receiver answering script (then 200), a daemon allowing it (retries every 0.2 s,
 * doubling, within max_s), and the URL of path on the receiver into url[128]. */
static ht_receiver *with_receiver(ht_daemon *d, const int *script, size_t n, const char *max_s,
                                  const char *path, char *url)
{
    ht_receiver *rx = ht_receiver_start(script, n);
    assert_non_null(rx);
    start_daemon(d, ht_receiver_port(rx), max_s, "0.2", NULL);
    snprintf(url, 128, "http://127.0.0.1:%u%s", ht_receiver_port(rx), path);
    return rx;
}

/* The daemon exits 0 on SIGTERM; the receiver stops. */
static void stop_both(ht_daemon *d, ht_receiver **rx)
{
    assert_int_equal(ht_stop(d, SIGTERM, 20), 0);
    ht_receiver_stop(rx);
}

/* HT_FIG7 (or req) with "callback": {"url": url}. */
static char *with_callback(const char *url, const char *req)
{
    char *b = malloc(4096);
    snprintf(b, 4096, "{\"callback\":{\"url\":\"%s\"},%s", url, (req ? req : HT_FIG7) + 1);
    return b;
}

static json_t *get_job(const ht_daemon *d, const char *id)
{
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    ht_resp r;
    json_t *j = NULL;
    if (ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 && r.status == 200) {
        j = ht_json(&r);
    }
    ht_resp_free(&r);
    return j;
}

static const char *cb_state(const json_t *job)
{
    return json_string_value(json_object_get(json_object_get(job, "callback"), "state"));
}

static json_t *cb_attempts(const json_t *job)
{
    return json_object_get(json_object_get(job, "callback"), "attempts");
}

/* GET path until its callback state is final (bounded). */
static json_t *wait_callback_at(const ht_daemon *d, const char *path, double timeout_s)
{
    double end = ht_now() + timeout_s;
    json_t *j = NULL;
    do {
        json_decref(j);
        nap(0.05);
        ht_resp r;
        j = ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 ? ht_json(&r) : NULL;
        ht_resp_free(&r);
        const char *st = cb_state(j);
        if (st && (strcmp(st, "delivered") == 0 || strcmp(st, "failed") == 0)) {
            break;
        }
    } while (ht_now() < end);
    return j;
}

/* Polls prediction job id until its callback state is final, at most timeout_s; returns
 * the last status document. */
static json_t *wait_callback(const ht_daemon *d, const char *id, double timeout_s)
{
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    return wait_callback_at(d, path, timeout_s);
}

static long attempt_status(const json_t *job, size_t i)
{
    json_t *a = json_array_get(cb_attempts(job), i);
    return (long)json_integer_value(json_object_get(a, "http_status"));
}

/* The delivered request is the job's status document without result and callback, signed
 * with the secret. */
static void check_delivery(const ht_hook *h, const char *id, const char *path,
                           const char *status)
{
    char expect[80];
    assert_string_equal(h->method, "POST");
    assert_string_equal(h->path, path);
    assert_string_equal(h->ctype, "application/json");
    assert_string_equal(h->job, id);
    ht_hmac_sha256(SECRET, h->body, h->len, expect);
    assert_string_equal(h->signature, expect);
    json_t *doc = json_loads(h->body, 0, NULL);
    assert_non_null(doc);
    assert_string_equal(json_string_value(json_object_get(doc, "id")), id);
    assert_string_equal(json_string_value(json_object_get(doc, "status")), status);
    assert_null(json_object_get(doc, "result"));
    assert_null(json_object_get(doc, "callback"));
    json_decref(doc);
}

static void t_delivered_signed(void **state)
{
    (void)state;
    ht_daemon d;
    char url[128];
    ht_receiver *rx = with_receiver(&d, NULL, 0, "10", "/hooks/a?x=1", url);
    char *body = with_callback(url, NULL);
    ht_resp r;
    assert_int_equal(ht_post_json(&d, "/v1/predictions", body, &r), 0);
    assert_int_equal(r.status, 202);
    json_t *accepted = ht_json(&r);
    ht_resp_free(&r);
    char id[40];
    snprintf(id, sizeof id, "%s", json_string_value(json_object_get(accepted, "id")));
    assert_string_equal(
        json_string_value(json_object_get(json_object_get(accepted, "callback"), "url")), url);
    json_decref(accepted);

    json_t *job = wait_callback(&d, id, 30);
    assert_non_null(job);
    assert_string_equal(json_string_value(json_object_get(job, "status")), "done");
    assert_string_equal(cb_state(job), "delivered");
    assert_int_equal(json_array_size(cb_attempts(job)), 1);
    assert_int_equal(attempt_status(job, 0), 200);
    json_t *a0 = json_array_get(cb_attempts(job), 0);
    assert_non_null(json_object_get(a0, "at"));
    assert_true(json_is_number(json_object_get(a0, "duration_s")));
    assert_non_null(json_object_get(job, "result")); /* the GET still has the result */

    assert_int_equal(ht_receiver_wait(rx, 1, 5), 1);
    ht_hook h;
    assert_int_equal(ht_receiver_get(rx, 0, &h), 0);
    check_delivery(&h, id, "/hooks/a", "done");
    assert_string_equal(h.attempt, "1");
    /* the body's progress is the job's */
    json_t *doc = json_loads(h.body, 0, NULL);
    assert_true(json_equal(json_object_get(doc, "progress"), json_object_get(job, "progress")));
    json_decref(doc);
    ht_hook_free(&h);
    nap(0.3);
    assert_int_equal(ht_receiver_count(rx), 1); /* once */
    json_decref(job);
    free(body);
    stop_both(&d, &rx);
}

static void t_retried_after_503(void **state)
{
    (void)state;
    const int script[] = {503};
    ht_daemon d;
    char url[128];
    ht_receiver *rx = with_receiver(&d, script, 1, "10", "/hooks", url);
    char *body = with_callback(url, NULL);
    char *id = ht_submit(&d, body);
    assert_non_null(id);
    json_t *job = wait_callback(&d, id, 30);
    assert_string_equal(cb_state(job), "delivered");
    assert_int_equal(json_array_size(cb_attempts(job)), 2);
    assert_int_equal(attempt_status(job, 0), 503);
    assert_int_equal(attempt_status(job, 1), 200);
    assert_int_equal(ht_receiver_wait(rx, 2, 5), 2);
    ht_hook h0, h1;
    assert_int_equal(ht_receiver_get(rx, 0, &h0), 0);
    assert_int_equal(ht_receiver_get(rx, 1, &h1), 0);
    check_delivery(&h1, id, "/hooks", "done");
    assert_string_equal(h0.body, h1.body); /* the same bytes, the same signature */
    assert_string_equal(h0.signature, h1.signature);
    assert_string_equal(h0.attempt, "1");
    assert_string_equal(h1.attempt, "2");
    assert_true(h1.t - h0.t >= 0.15); /* after the backoff */
    ht_hook_free(&h0);
    ht_hook_free(&h1);
    json_decref(job);
    free(id);
    free(body);
    stop_both(&d, &rx);
}

/* A 302 is an answer like any other non-2xx: retried, never followed. */
static void t_redirect_not_followed(void **state)
{
    (void)state;
    const int script[] = {302, 302, 302, 302, 302, 302, 302, 302, 302, 302, 302, 302};
    ht_daemon d;
    char url[128];
    ht_receiver *rx = with_receiver(&d, script, 12, "0.5", "/hooks", url);
    char *body = with_callback(url, NULL);
    char *id = ht_submit(&d, body);
    assert_non_null(id);
    json_t *job = wait_callback(&d, id, 30);
    assert_string_equal(cb_state(job), "failed");
    size_t n = json_array_size(cb_attempts(job));
    assert_true(n >= 2);
    assert_int_equal(attempt_status(job, 0), 302);
    assert_int_equal(ht_receiver_count(rx), n);
    for (size_t i = 0; i < n; i++) {
        ht_hook h;
        assert_int_equal(ht_receiver_get(rx, i, &h), 0);
        assert_string_equal(h.path, "/hooks"); /* never /redirected */
        ht_hook_free(&h);
    }
    assert_non_null(
        strstr(json_string_value(json_object_get(json_object_get(job, "callback"), "error")),
               "--callback-max-s"));
    json_decref(job);
    free(id);
    free(body);
    stop_both(&d, &rx);
}

/* POST body to path: the answer's status and its problem's field. */
static long refused(const ht_daemon *d, const char *path, const char *body, char *field,
                    size_t n, char *detail, size_t dn)
{
    ht_resp r;
    assert_int_equal(ht_post_json(d, path, body, &r), 0);
    json_t *p = ht_json(&r);
    const char *f = json_string_value(json_object_get(p, "field"));
    const char *t = json_string_value(json_object_get(p, "detail"));
    snprintf(field, n, "%s", f ? f : "");
    if (detail) {
        snprintf(detail, dn, "%s", t ? t : "");
    }
    json_decref(p);
    long st = r.status;
    ht_resp_free(&r);
    return st;
}

/* The jobs the daemon holds (railimpactd_jobs_retained). */
static size_t jobs_held(const ht_daemon *d)
{
    static const char name[] = "\nrailimpactd_jobs_retained ";
    ht_resp r;
    size_t n = 999;
    if (ht_request(d, "GET", "/metrics", NULL, NULL, 0, 0, &r) == 0 && r.body) {
        const char *p = strstr(r.body, name);
        n = p ? strtoul(p + strlen(name), NULL, 10) : 999;
    }
    ht_resp_free(&r);
    return n;
}

static void t_outside_allow_list(void **state)
{
    (void)state;
    ht_daemon d;
    start_daemon(&d, 8999, "10", "0.2", NULL);
    char field[64], detail[600];
    const char *bad[] = {
        "http://127.0.0.1:8999/other",              /* another path */
        "http://127.0.0.1:8999/hooksevil",          /* the prefix does not end at a boundary */
        "http://127.0.0.1:89990/hooks",             /* another port */
        "http://127.0.0.1:8999@evil.example/hooks", /* user info */
        "https://127.0.0.1:8999/hooks",             /* another scheme */
        "ftp://127.0.0.1:8999/hooks",               /* not http(s) */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char *body = with_callback(bad[i], NULL);
        assert_int_equal(
            refused(&d, "/v1/predictions", body, field, sizeof field, detail, sizeof detail),
            422);
        assert_string_equal(field, "/callback/url");
        free(body);
    }
    /* the member's shape */
    assert_int_equal(refused(&d, "/v1/predictions", "{\"callback\":\"http://x\"," HT_JOINT "}",
                             field, sizeof field, NULL, 0),
                     422);
    assert_string_equal(field, "/callback");
    assert_int_equal(refused(&d, "/v1/predictions",
                             "{\"callback\":{\"url\":\"http://127.0.0.1:8999/hooks\",\"x\":1},"
                             "\"vehicle\":{\"speed_kmh\":80}," HT_JOINT "}",
                             field, sizeof field, NULL, 0),
                     422);
    assert_string_equal(field, "/callback/x");
    assert_int_equal(refused(&d, "/v1/predictions", "{\"callback\":{\"url\":7}," HT_JOINT "}",
                             field, sizeof field, NULL, 0),
                     422);
    assert_string_equal(field, "/callback/url");
    /* synchronous requests have no callback */
    char *ok = with_callback("http://127.0.0.1:8999/hooks", NULL);
    assert_int_equal(refused(&d, "/v1/predict", ok, field, sizeof field, NULL, 0), 422);
    assert_string_equal(field, "/callback");
    /* an allowed URL is accepted: the refusals above were about the URL */
    char *id = ht_submit(&d, ok);
    assert_non_null(id);
    json_t *fin = ht_wait_final(&d, id, 20);
    assert_string_equal(json_string_value(json_object_get(fin, "status")), "done");
    json_decref(fin);
    assert_int_equal(jobs_held(&d), 1); /* only that one: nothing refused was queued */
    free(id);
    free(ok);
    assert_int_equal(ht_stop(&d, SIGTERM, 20), 0);
}

static void t_no_allow_list(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char field[64], detail[600];
    char *body = with_callback("http://127.0.0.1:8999/hooks", NULL);
    assert_int_equal(
        refused(&d, "/v1/predictions", body, field, sizeof field, detail, sizeof detail), 422);
    assert_string_equal(field, "/callback/url");
    assert_non_null(strstr(detail, "--callback-allow"));
    /* without the member, the same request is a job */
    char *id = ht_submit(&d, HT_FIG7);
    assert_non_null(id);
    json_t *job = get_job(&d, id);
    assert_null(json_object_get(job, "callback"));
    json_decref(job);
    free(id);
    free(body);
    assert_int_equal(ht_stop(&d, SIGTERM, 20), 0);
}

static void t_allow_needs_secret(void **state)
{
    (void)state;
    char out[2048];
    const char *args[] = {"--callback-allow", "http://127.0.0.1:1/hooks", NULL};
    assert_int_equal(ht_run_exit(args, 20, out, sizeof out), 2);
    assert_non_null(strstr(out, "--callback-secret-file"));
}

static void t_unreachable_fails_after_bound(void **state)
{
    (void)state;
    ht_receiver *gone = ht_receiver_start(NULL, 0); /* a port that then has no listener */
    unsigned port = ht_receiver_port(gone);
    ht_receiver_stop(&gone);
    ht_daemon d;
    start_daemon(&d, port, "2", "0.2", NULL);
    char url[128];
    snprintf(url, sizeof url, "http://127.0.0.1:%u/hooks", port);
    char *body = with_callback(url, NULL);
    char *id = ht_submit(&d, body);
    assert_non_null(id);
    double t0 = ht_now();
    json_t *job = wait_callback(&d, id, 30);
    double took = ht_now() - t0;
    assert_string_equal(cb_state(job), "failed");
    size_t n = json_array_size(cb_attempts(job));
    assert_true(n >= 3); /* at 0, 0.2, 0.6, 1.4 s (then 3.0 > 2: given up) */
    assert_true(n <= 4);
    for (size_t i = 0; i < n; i++) {
        json_t *a = json_array_get(cb_attempts(job), i);
        assert_true(json_is_string(json_object_get(a, "error")));
        assert_null(json_object_get(a, "http_status"));
        assert_int_equal(json_integer_value(json_object_get(a, "attempt")), (json_int_t)i + 1);
    }
    assert_true(took < 15);
    json_decref(job);
    free(id);
    free(body);
    assert_int_equal(ht_stop(&d, SIGTERM, 20), 0);
}

/* DELETE of a running job: the callback says cancelled, with the error. */
static void t_cancelled_job(void **state)
{
    (void)state;
    ht_daemon d;
    char url[128];
    ht_receiver *rx = with_receiver(&d, NULL, 0, "10", "/hooks", url);
    char *body = with_callback(url, HT_SLOW);
    char *id = ht_submit(&d, body);
    assert_non_null(id);
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    ht_resp r;
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    ht_resp_free(&r);
    json_t *job = wait_callback(&d, id, 30);
    assert_string_equal(json_string_value(json_object_get(job, "status")), "cancelled");
    assert_string_equal(cb_state(job), "delivered");
    ht_hook h;
    assert_int_equal(ht_receiver_get(rx, 0, &h), 0);
    check_delivery(&h, id, "/hooks", "cancelled");
    json_t *doc = json_loads(h.body, 0, NULL);
    assert_int_equal(
        json_integer_value(json_object_get(json_object_get(doc, "error"), "status")), 409);
    json_decref(doc);
    ht_hook_free(&h);
    json_decref(job);
    free(id);
    free(body);
    stop_both(&d, &rx);
}

/* SIGTERM while a delivery waits 30 s for its retry: the retry happens at once (the last
 * chance), the daemon exits 0 well before the backoff. The secret comes from the
 * environment here, and signs as well as the file's. */
static void t_sigterm_last_chance(void **state)
{
    (void)state;
    const int script[] = {503};
    ht_receiver *rx = ht_receiver_start(script, 1);
    ht_daemon d;
    /* the receiver's threads read no environment */
    /* NOLINTNEXTLINE(concurrency-mt-unsafe) */
    setenv("RAILIMPACTD_CALLBACK_SECRET", "from-the-environment", 1);
    char allow[96];
    snprintf(allow, sizeof allow, "http://127.0.0.1:%u/hooks", ht_receiver_port(rx));
    const char *args[] = {"--workers",
                          "1",
                          "--callback-allow",
                          allow,
                          "--callback-backoff-s",
                          "30",
                          "--callback-drain-s",
                          "5",
                          NULL};
    int started = ht_start(&d, args);
    unsetenv("RAILIMPACTD_CALLBACK_SECRET"); /* NOLINT(concurrency-mt-unsafe) */
    assert_int_equal(started, 0);
    char url[128];
    snprintf(url, sizeof url, "http://127.0.0.1:%u/hooks", ht_receiver_port(rx));
    char *body = with_callback(url, NULL);
    char *id = ht_submit(&d, body);
    assert_non_null(id);
    assert_int_equal(ht_receiver_wait(rx, 1, 30), 1);
    nap(0.2);
    double t0 = ht_now();
    assert_int_equal(ht_stop(&d, SIGTERM, 20), 0);
    assert_true(ht_now() - t0 < 10);
    assert_int_equal(ht_receiver_count(rx), 2);
    ht_hook h;
    assert_int_equal(ht_receiver_get(rx, 1, &h), 0);
    char expect[80];
    ht_hmac_sha256("from-the-environment", h.body, h.len, expect);
    assert_string_equal(h.signature, expect);
    assert_string_equal(h.attempt, "2");
    ht_hook_free(&h);
    free(id);
    free(body);
    ht_receiver_stop(&rx);
}

static char *example(const char *name)
{
    char path[512];
    snprintf(path, sizeof path, RI_EXAMPLES_DIR "/inventory/%s", name);
    char *s = ht_read_file(path, NULL);
    assert_non_null(s);
    return s;
}

/* The example network as a multipart upload with a callback_url part. */
static long post_example_multipart(const ht_daemon *d, const char *url, char *field, size_t n,
                                   char id[40])
{
    static const char *const names[] = {"joints", "sections", "traffic", "callback_url"};
    static const char *const files[] = {"joints.csv", "sections.csv", "traffic.csv", NULL};
    char *data[4] = {example("joints.csv"), example("sections.csv"), example("traffic.csv"),
                     (char *)url};
    char *body = malloc(65536);
    size_t at = 0;
    for (size_t k = 0; k < 4; k++) {
        at +=
            (size_t)snprintf(body + at, 65536 - at,
                             "--RIBOUNDARYcb\r\nContent-Disposition: form-data; name=\"%s\"%s%s"
                             "%s\r\n\r\n%s\r\n",
                             names[k], files[k] ? "; filename=\"" : "",
                             files[k] ? files[k] : "", files[k] ? "\"" : "", data[k]);
    }
    at += (size_t)snprintf(body + at, 65536 - at, "--RIBOUNDARYcb--\r\n");
    const char *h[] = {"Content-Type: multipart/form-data; boundary=RIBOUNDARYcb", NULL};
    ht_resp r;
    assert_int_equal(ht_request(d, "POST", "/v1/inventories", h, body, at, 0, &r), 0);
    json_t *doc = ht_json(&r);
    const char *f = json_string_value(json_object_get(doc, "field"));
    const char *i = json_string_value(json_object_get(doc, "id"));
    snprintf(field, n, "%s", f ? f : "");
    snprintf(id, 40, "%s", i ? i : "");
    json_decref(doc);
    long st = r.status;
    ht_resp_free(&r);
    for (size_t k = 0; k < 3; k++) {
        free(data[k]);
    }
    free(body);
    return st;
}

/* Inventory jobs: the JSON member (its shape checked as a job's: an unknown member, a
 * string, a URL that is not a string are 422 naming the member; refused first with 503,
 * then delivered: 2 attempts) and
 * the multipart part callback_url (refused outside the allow-list, naming the part;
 * delivered inside it). The delivered document is the inventory's status without the
 * callback member, with its summary. */
static void t_inventory_callbacks(void **state)
{
    (void)state;
    const int script[] = {503};
    ht_daemon d;
    char url[128], body[4096], path[128], field[64], id[40];
    ht_receiver *rx = with_receiver(&d, script, 1, "10", "/hooks/inv", url);
    /* the member's shape, checked as a prediction job's: 422 naming the member, nothing
     * queued (the receiver's first answer, 503, is still for the job below) */
    static const struct {
        const char *member, *field;
    } shapes[] = {{"{\"url\":\"http://x/\",\"secret\":\"x\"}", "/callback/secret"},
                  {"\"http://x/\"", "/callback"},
                  {"{\"url\":7}", "/callback/url"}};
    for (size_t k = 0; k < sizeof shapes / sizeof shapes[0]; k++) {
        snprintf(body, sizeof body, "{\"callback\":%s,%s", shapes[k].member,
                 RI_INVENTORY_SMALLEST + 1);
        assert_int_equal(refused(&d, "/v1/inventories", body, field, sizeof field, NULL, 0),
                         422);
        assert_string_equal(field, shapes[k].field);
    }
    snprintf(body, sizeof body, "{\"callback\":{\"url\":\"%s\"},%s", url,
             RI_INVENTORY_SMALLEST + 1);
    ht_resp r;
    assert_int_equal(ht_post_json(&d, "/v1/inventories", body, &r), 0);
    assert_int_equal(r.status, 202);
    json_t *acc = ht_json(&r);
    ht_resp_free(&r);
    snprintf(id, sizeof id, "%s", json_string_value(json_object_get(acc, "id")));
    assert_string_equal(cb_state(acc), "pending");
    json_decref(acc);
    snprintf(path, sizeof path, "/v1/inventories/%s", id);
    json_t *job = wait_callback_at(&d, path, 60);
    assert_string_equal(json_string_value(json_object_get(job, "status")), "done");
    assert_string_equal(cb_state(job), "delivered");
    assert_int_equal(json_array_size(cb_attempts(job)), 2);
    assert_int_equal(attempt_status(job, 0), 503);
    assert_int_equal(attempt_status(job, 1), 200);
    json_decref(job);
    assert_int_equal(ht_receiver_wait(rx, 2, 5), 2);
    ht_hook h;
    assert_int_equal(ht_receiver_get(rx, 1, &h), 0);
    check_delivery(&h, id, "/hooks/inv", "done");
    json_t *doc = json_loads(h.body, 0, NULL);
    assert_true(json_is_object(json_object_get(doc, "summary")));
    assert_int_equal(json_integer_value(json_object_get(doc, "joints")), 1);
    json_decref(doc);
    ht_hook_free(&h);

    /* multipart: outside the allow-list, then inside */
    char bad[128];
    snprintf(bad, sizeof bad, "http://127.0.0.1:%u/elsewhere", ht_receiver_port(rx));
    assert_int_equal(post_example_multipart(&d, bad, field, sizeof field, id), 422);
    assert_string_equal(field, "callback_url");
    assert_int_equal(post_example_multipart(&d, url, field, sizeof field, id), 202);
    snprintf(path, sizeof path, "/v1/inventories/%s", id);
    job = wait_callback_at(&d, path, 60);
    assert_string_equal(cb_state(job), "delivered");
    json_decref(job);
    assert_int_equal(ht_receiver_wait(rx, 3, 5), 3);
    assert_int_equal(ht_receiver_get(rx, 2, &h), 0);
    check_delivery(&h, id, "/hooks/inv", "done");
    ht_hook_free(&h);
    stop_both(&d, &rx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_delivered_signed),
        cmocka_unit_test(t_retried_after_503),
        cmocka_unit_test(t_redirect_not_followed),
        cmocka_unit_test(t_outside_allow_list),
        cmocka_unit_test(t_no_allow_list),
        cmocka_unit_test(t_allow_needs_secret),
        cmocka_unit_test(t_unreachable_fails_after_bound),
        cmocka_unit_test(t_cancelled_job),
        cmocka_unit_test(t_sigterm_last_chance),
        cmocka_unit_test(t_inventory_callbacks),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
