/* test_http_jobs.c — the job engine seen from outside: 32 concurrent clients get the same
 * bytes as sequential requests; a full queue answers 503 + Retry-After and recovers, and
 * every accepted job still ends done; DELETE cancels; SIGTERM drains (readyz 503, new
 * jobs 503, accepted jobs finish) and exits 0; past the drain timeout running jobs end
 * cancelled and their waiting clients are answered. Each test runs its own daemon. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <curl/curl.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "http_harness.h"
#include "http_requests.h"

#define N_CLIENTS 32

static char *body_for_speed(int i)
{
    char *b = malloc(512);
    snprintf(b, 512,
             "{" HT_JOINT ",\"vehicle\":{\"speed_kmh\":%d},\"output\":{\"history\":false}}",
             40 + 5 * i);
    return b;
}

typedef struct client {
    const ht_daemon *d;
    const char *body;
    const char *expect;
    int rounds, ok;
} client;

static void *client_main(void *p)
{
    client *c = p;
    for (int k = 0; k < c->rounds; k++) {
        ht_resp r;
        if (ht_post_json(c->d, "/v1/predict", c->body, &r) == 0 && r.status == 200 &&
            strcmp(r.body, c->expect) == 0) {
            c->ok++;
        }
        ht_resp_free(&r);
    }
    return NULL;
}

static void t_concurrent_clients(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", "--queue-capacity", "64", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *bodies[N_CLIENTS], *ref[N_CLIENTS];
    for (int i = 0; i < N_CLIENTS; i++) { /* sequential references */
        ht_resp r;
        bodies[i] = body_for_speed(i);
        assert_int_equal(ht_post_json(&d, "/v1/predict", bodies[i], &r), 0);
        assert_int_equal(r.status, 200);
        ref[i] = strdup(r.body);
        ht_resp_free(&r);
        if (i > 0) {
            assert_string_not_equal(ref[i], ref[i - 1]); /* the answers do differ */
        }
    }
    pthread_t t[N_CLIENTS];
    client c[N_CLIENTS];
    for (int i = 0; i < N_CLIENTS; i++) {
        c[i] = (client){&d, bodies[i], ref[i], 3, 0};
        assert_int_equal(pthread_create(&t[i], NULL, client_main, &c[i]), 0);
    }
    for (int i = 0; i < N_CLIENTS; i++) {
        pthread_join(t[i], NULL);
        assert_int_equal(c[i].ok, c[i].rounds);
        free(bodies[i]);
        free(ref[i]);
    }
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

static char *status_of(json_t *j)
{
    const char *s = json_string_value(json_object_get(j, "status"));
    return strdup(s ? s : "");
}

/* One worker, room for 2 queued jobs: a burst of 190-case jobs must overflow. */
static void t_queue_full(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--queue-capacity", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *ids[40];
    size_t n_ids = 0;
    int rejected = 0;
    for (int k = 0; k < 40 && !rejected; k++) {
        ht_resp r;
        assert_int_equal(ht_post_json(&d, "/v1/predictions", HT_BIG, &r), 0);
        if (r.status == 503) {
            char ra[16];
            assert_int_equal(ht_header(&r, "Retry-After", ra, sizeof ra), 0);
            char *end = NULL;
            long retry_s = strtol(ra, &end, 10);
            assert_true(end != ra && *end == '\0');
            assert_true(retry_s >= 1);
            rejected = 1;
        } else {
            assert_int_equal(r.status, 202);
            json_t *j = ht_json(&r);
            ids[n_ids++] = strdup(json_string_value(json_object_get(j, "id")));
            json_decref(j);
        }
        ht_resp_free(&r);
    }
    assert_true(rejected);
    assert_true(n_ids >= 2);
    /* a synchronous request is not refused for the queue of jobs (it holds a waiter slot):
     * it is computed after the queued ones' cases */
    ht_resp s;
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &s), 0);
    assert_int_equal(s.status, 200);
    ht_resp_free(&s);
    /* the metrics count the rejection */
    ht_resp m;
    assert_int_equal(ht_request(&d, "GET", "/metrics", NULL, NULL, 0, 0, &m), 0);
    assert_null(strstr(m.body, "railimpactd_jobs_rejected_total{reason=\"queue_full\"} 0\n"));
    ht_resp_free(&m);
    /* cancel all but the first accepted job so the test stays short (one may have ended
     * while the synchronous request waited: 409); nothing is dropped */
    for (size_t i = 1; i < n_ids; i++) {
        char path[128];
        ht_resp r;
        snprintf(path, sizeof path, "/v1/predictions/%s", ids[i]);
        assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
        assert_true(r.status == 200 || r.status == 202 || r.status == 409);
        ht_resp_free(&r);
    }
    for (size_t i = 0; i < n_ids; i++) {
        json_t *j = ht_wait_final(&d, ids[i], 200);
        assert_non_null(j);
        char *st = status_of(j);
        if (i == 0 || strcmp(st, "done") != 0) {
            assert_string_equal(st, i == 0 ? "done" : "cancelled");
        }
        free(st);
        json_decref(j);
        free(ids[i]);
    }
    ht_resp r; /* recovered */
    assert_int_equal(ht_post_json(&d, "/v1/predictions", HT_FIG7, &r), 0);
    assert_int_equal(r.status, 202);
    ht_resp_free(&r);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

static void t_cancel(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    ht_resp r;
    char path[128];
    assert_int_equal(ht_post_json(&d, "/v1/predictions", HT_BIG, &r), 0);
    assert_int_equal(r.status, 202);
    json_t *j = ht_json(&r);
    char *id = strdup(json_string_value(json_object_get(j, "id")));
    json_decref(j);
    ht_resp_free(&r);
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_true(r.status == 200 || r.status == 202);
    ht_resp_free(&r);
    j = ht_wait_final(&d, id, 60);
    assert_non_null(j);
    char *st = status_of(j);
    assert_string_equal(st, "cancelled");
    json_t *pr = json_object_get(j, "progress");
    assert_true(json_integer_value(json_object_get(pr, "done")) <
                json_integer_value(json_object_get(pr, "total")));
    assert_int_equal(json_integer_value(json_object_get(json_object_get(j, "error"), "status")),
                     409);
    free(st);
    json_decref(j);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200); /* idempotent */
    ht_resp_free(&r);

    /* a finished job cannot be cancelled */
    assert_int_equal(ht_post_json(&d, "/v1/predictions", HT_FIG7, &r), 0);
    j = ht_json(&r);
    free(id);
    id = strdup(json_string_value(json_object_get(j, "id")));
    json_decref(j);
    ht_resp_free(&r);
    json_decref(ht_wait_final(&d, id, 60));
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 409);
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

typedef struct waiter {
    const ht_daemon *d;
    const char *id;
    char status[32];
} waiter;

static void *wait_main(void *p)
{
    waiter *w = p;
    char path[128];
    ht_resp r;
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=30", w->id);
    if (ht_request(w->d, "GET", path, NULL, NULL, 0, 0, &r) == 0 && r.status == 200) {
        json_t *j = ht_json(&r);
        snprintf(w->status, sizeof w->status, "%s",
                 json_string_value(json_object_get(j, "status")));
        json_decref(j);
    }
    ht_resp_free(&r);
    return NULL;
}

/* Polls /metrics until n requests wait for a job (a waiter is registered). */
static void wait_waiters(const ht_daemon *d, int n)
{
    char want[64];
    snprintf(want, sizeof want, "\nrailimpactd_waiting_requests %d\n", n);
    for (int k = 0; k < 500; k++) {
        ht_resp r;
        assert_int_equal(ht_request(d, "GET", "/metrics", NULL, NULL, 0, 0, &r), 0);
        int registered = strstr(r.body, want) != NULL;
        ht_resp_free(&r);
        if (registered) {
            return;
        }
        const struct timespec ts = {0, 10L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    fail_msg("%d waiters never registered", n);
}

/* The HTTP status of GET /v1/predictions/{id}. */
static long get_status(const ht_daemon *d, const char *id)
{
    char path[128];
    ht_resp r;
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_int_equal(ht_request(d, "GET", path, NULL, NULL, 0, 0, &r), 0);
    long st = r.status;
    ht_resp_free(&r);
    return st;
}

typedef struct sync_client {
    const ht_daemon *d;
    const char *body;
    long status;
} sync_client;

static void *sync_main(void *p)
{
    sync_client *c = p;
    ht_resp r;
    c->status = ht_post_json(c->d, "/v1/predict", c->body, &r) == 0 ? r.status : -1;
    ht_resp_free(&r);
    return NULL;
}

static char *submit_id(const ht_daemon *d, const char *body)
{
    char *id = ht_submit(d, body);
    assert_non_null(id);
    return id;
}

/* SIGTERM with a generous drain timeout: the accepted job finishes, a client waiting on
 * it gets "done", readiness and admission say 503 meanwhile, the exit status is 0. */
static void t_drain(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--drain-timeout-s", "120", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = submit_id(&d, HT_SWEEP3);
    char *big = submit_id(&d, HT_SLOW); /* keeps the drain busy while we probe */
    waiter w = {&d, id, ""};
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, wait_main, &w), 0);
    kill(d.pid, SIGTERM);
    int saw_503 = 0;
    for (int k = 0; k < 200 && !saw_503; k++) {
        ht_resp r;
        if (ht_request(&d, "GET", "/readyz", NULL, NULL, 0, 0, &r) == 0 && r.status == 503) {
            char ra[16];
            saw_503 = ht_header(&r, "Retry-After", ra, sizeof ra) == 0;
        }
        ht_resp_free(&r);
    }
    assert_true(saw_503);
    ht_resp r;
    assert_int_equal(ht_post_json(&d, "/v1/predictions", HT_FIG7, &r), 0);
    assert_int_equal(r.status, 503);
    ht_resp_free(&r);
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", big);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    ht_resp_free(&r);
    pthread_join(t, NULL);
    assert_string_equal(w.status, "done");
    assert_int_equal(ht_stop(&d, SIGTERM, 120), 0);
    free(id);
    free(big);
}

/* SIGTERM with a short drain timeout: the running job is cancelled and the client that
 * waits on it is answered "cancelled" before the daemon exits 0. */
static void t_drain_timeout(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--drain-timeout-s", "0.2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = submit_id(&d, HT_SLOW);
    json_t *j = NULL;
    for (int k = 0; k < 500; k++) { /* until it runs */
        char path[128];
        ht_resp r;
        snprintf(path, sizeof path, "/v1/predictions/%s", id);
        assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
        j = ht_json(&r);
        ht_resp_free(&r);
        char *st = status_of(j);
        int running = strcmp(st, "running") == 0;
        free(st);
        json_decref(j);
        if (running) {
            break;
        }
    }
    waiter w = {&d, id, ""};
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, wait_main, &w), 0);
    wait_waiters(&d, 1);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
    pthread_join(t, NULL);
    assert_string_equal(w.status, "cancelled");
    free(id);
}

/* SIGTERM with a short drain timeout while jobs wait in the queue behind running ones: the
 * drain cancels the queued asynchronous job (its waiter gets "cancelled") and the queued
 * synchronous request (503), taking over the queue's reference of each; exit 0. Synchronous
 * requests go ahead of asynchronous ones, so the one that waits is queued behind a slow
 * synchronous request (HT_SLOW through POST /v1/predict, itself stopped by the drain: 503). */
static void t_drain_queued(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--drain-timeout-s", "0.2", "--sync-max-cases",
                          "1000",      NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *big = submit_id(&d, HT_SLOW);
    sync_client slow = {&d, HT_SLOW, 0}, c = {&d, HT_FIG7, 0};
    pthread_t tslow, ts;
    assert_int_equal(pthread_create(&tslow, NULL, sync_main, &slow), 0);
    wait_waiters(&d, 1); /* the slow synchronous job is queued ahead of big's cases */
    char *queued = submit_id(&d, HT_FIG7);
    assert_int_equal(pthread_create(&ts, NULL, sync_main, &c), 0);
    wait_waiters(&d, 2); /* the second synchronous request's job is queued */
    waiter w = {&d, queued, ""};
    pthread_t tw;
    assert_int_equal(pthread_create(&tw, NULL, wait_main, &w), 0);
    wait_waiters(&d, 3);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
    pthread_join(tslow, NULL);
    pthread_join(ts, NULL);
    pthread_join(tw, NULL);
    assert_int_equal(slow.status, 503);
    assert_int_equal(c.status, 503);
    assert_string_equal(w.status, "cancelled");
    free(big);
    free(queued);
}

/* --retain-count 0: a job is evicted the moment it ends (its table reference and the
 * finishing thread's are dropped together); a client waiting on it still gets its final
 * state, afterwards it is 404. */
static void t_retain_zero(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--retain-count", "0", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *big = submit_id(&d, HT_SLOW);
    char *id = submit_id(&d, HT_FIG7); /* queued behind big */
    waiter w = {&d, id, ""};
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, wait_main, &w), 0);
    wait_waiters(&d, 1);
    char path[128];
    ht_resp r;
    snprintf(path, sizeof path, "/v1/predictions/%s", big);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_true(r.status == 200 || r.status == 202);
    ht_resp_free(&r);
    pthread_join(t, NULL);
    assert_string_equal(w.status, "done");
    assert_int_equal(get_status(&d, id), 404);
    assert_int_equal(get_status(&d, big), 404);
    free(big);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* --retain-count 1: finishing a second job evicts the first (404), the second stays. */
static void t_retention(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--retain-count", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *a = submit_id(&d, HT_FIG7);
    json_decref(ht_wait_final(&d, a, 60));
    char *b = submit_id(&d, HT_FIG7);
    json_t *j = ht_wait_final(&d, b, 60);
    assert_non_null(j);
    json_decref(j);
    char path[128];
    ht_resp r;
    snprintf(path, sizeof path, "/v1/predictions/%s", a);
    assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 404);
    ht_resp_free(&r);
    snprintf(path, sizeof path, "/v1/predictions/%s", b);
    assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    free(a);
    free(b);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* A job that exceeds --job-deadline-s fails with a 422 problem naming the budget; the
 * synchronous endpoint answers that problem directly. */
static void t_deadline(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--job-deadline-s", "0.001", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = submit_id(&d, HT_BIG);
    json_t *j = ht_wait_final(&d, id, 60);
    assert_non_null(j);
    char *st = status_of(j);
    assert_string_equal(st, "failed");
    json_t *err = json_object_get(j, "error");
    assert_int_equal(json_integer_value(json_object_get(err, "status")), 422);
    assert_non_null(
        strstr(json_string_value(json_object_get(err, "detail")), "--job-deadline-s"));
    free(st);
    json_decref(j);
    free(id);
    ht_resp r;
    const char *eight = "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[40,60,80,100,120,140,160,"
                        "180]},\"output\":{\"history\":true}}";
    assert_int_equal(ht_post_json(&d, "/v1/predict", eight, &r), 0);
    assert_int_equal(r.status, 422);
    assert_non_null(strstr(r.body, "Deadline exceeded"));
    ht_resp_free(&r);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_concurrent_clients),
        cmocka_unit_test(t_queue_full),
        cmocka_unit_test(t_cancel),
        cmocka_unit_test(t_drain),
        cmocka_unit_test(t_drain_timeout),
        cmocka_unit_test(t_drain_queued),
        cmocka_unit_test(t_retention),
        cmocka_unit_test(t_retain_zero),
        cmocka_unit_test(t_deadline),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    curl_global_cleanup();
    return rc;
}
