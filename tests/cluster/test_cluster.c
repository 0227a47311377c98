/* test_cluster.c — the Redis Streams engine on a real cluster: redis-server (AOF), three
 * railimpactd replicas and HAProxy (scripts/cluster.sh), against an embedded-engine daemon
 * for the same requests.
 *  - the job API through HAProxy gives the embedded engine's bytes (every tests/cases
 *    request: final job documents, synchronous answers, CSV, problems, 404);
 *  - a job submitted on one replica is awaited on another (woken by pub/sub, not at the
 *    wait's deadline), cancelled on a second and read on a third; the engine's metrics;
 *  - kill -9 of a replica holding a case mid 200-case sweep: the job ends done, every
 *    case counted once (done == total, same bytes as embedded), its entry was claimed;
 *  - SIGTERM of a replica mid-sweep: it exits 0 within the drain timeout, the job ends
 *    done on the others;
 *  - redis-server stopped mid-run: submit 503 + Retry-After, /readyz 503, /healthz 200;
 *    restarted (AOF): the replicas reconnect and the accepted job ends done;
 *  - a poison case (the test build's hooks: it crashes, or hangs, its worker) is failed
 *    after the delivery limit;
 *  - a completion callback named on one replica is delivered (retried after a 503, signed)
 *    by the replica that ended the job, and every replica shows the same attempts; the job
 *    document apart from the callback is the embedded engine's;
 *  - kill -9 of the replica delivering a callback (its receiver refuses three attempts):
 * another replica takes the delivery over, the attempts go on numbered from the dead one's, the
 *    same signed body, and it ends delivered.
 * Skipped (exit 77) where redis-server or haproxy is not installed. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cluster_harness.h"
#include "http_receiver.h"

#define DRAIN_S 4
#define CLAIM_IDLE_S "2"
#define CRASH_MARK "33.3125"
#define HANG_MARK "34.4375"

static cl_cluster C;
static ht_daemon MEM;
static char *SWEEP;      /* the 200-case sweep request */
static char *SWEEP_DONE; /* its final document from the embedded engine (id as "ID") */
/* callback receivers of the cluster and of the embedded engine: each refuses its first
 * request (503) */
static ht_receiver *RX_C, *RX_M;
static ht_receiver *RX_T; /* refuses its first three requests: the takeover test's */
static char CB_ALLOW[300];
#define CB_SECRET "cluster-callback-secret"

static void nap(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* 200 cases of the spectrum analysis (a few ms each), history off. */
static char *sweep_body(void)
{
    size_t cap = 8192, n = 0;
    char *b = malloc(cap);
    n += (size_t)snprintf(
        b + n, cap - n,
        "{\"joint\":{\"type\":\"dipped\",\"gap_mm\":7,\"height_difference_mm\":"
        "1,\"dip_depth_mm\":10,\"dip_length_m\":0.5},\"vehicle\":{"
        "\"speeds_kmh\":[");
    for (int i = 0; i < 200; i++) {
        n += (size_t)snprintf(b + n, cap - n, "%s%g", i ? "," : "", 20.0 + 0.25 * i);
    }
    snprintf(b + n, cap - n,
             "]},\"analysis\":{\"bands_hz\":[100,5000]},\"output\":{\"history\":false}}");
    return b;
}

/* The id in a job document, into id[33]; 0 if found. */
static int id_of(const char *body, char id[33])
{
    const char *p = body ? strstr(body, "\"id\":\"") : NULL;
    if (!p || strlen(p + 6) < 32) {
        return -1;
    }
    memcpy(id, p + 6, 32);
    id[32] = '\0';
    return 0;
}

/* body with every occurrence of id replaced by "ID" (malloc'd). */
static char *without_id(const char *body, const char *id)
{
    char *out = malloc(strlen(body) + 1), *o = out;
    for (const char *p = body; *p;) {
        if (strncmp(p, id, 32) == 0) {
            memcpy(o, "ID", 2);
            o += 2;
            p += 32;
        } else {
            *o++ = *p++;
        }
    }
    *o = '\0';
    return out;
}

static int is_final(const char *body)
{
    return strstr(body, "\"status\":\"done\"") || strstr(body, "\"status\":\"failed\"") ||
           strstr(body, "\"status\":\"cancelled\"");
}

/* GET the job on d until it is final (bounded); its document, id replaced (malloc'd). */
static char *wait_final(const ht_daemon *d, const char *id, double timeout_s)
{
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=5", id);
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int k = 0; k < (int)(timeout_s / 0.2) + 1; k++) {
        ht_resp r;
        if (ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 && r.status == 200 &&
            is_final(r.body)) {
            char *s = without_id(r.body, id);
            ht_resp_free(&r);
            return s;
        }
        ht_resp_free(&r);
        struct timespec t;
        clock_gettime(CLOCK_MONOTONIC, &t);
        if ((double)(t.tv_sec - t0.tv_sec) > timeout_s) {
            break;
        }
        nap(0.2);
    }
    return NULL;
}

/* POST /v1/predictions; the id into id. The HTTP status, or 0. */
static long submit(const ht_daemon *d, const char *body, char id[33])
{
    ht_resp r;
    long st = ht_post_json(d, "/v1/predictions", body, &r) == 0 ? r.status : 0;
    if (st != 202 || id_of(r.body, id) != 0) {
        id[0] = '\0';
    }
    ht_resp_free(&r);
    return st;
}

/* Waits until job id on d has at least n cases done (bounded); 0 when it has. */
static int wait_progress(const ht_daemon *d, const char *id, size_t n)
{
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    for (int k = 0; k < 3000; k++) {
        ht_resp r;
        size_t done = 0;
        if (ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 && r.status == 200) {
            const char *p = strstr(r.body, "\"done\":");
            done = p ? strtoul(p + 7, NULL, 10) : 0;
        }
        ht_resp_free(&r);
        if (done >= n) {
            return 0;
        }
        nap(0.01);
    }
    return -1;
}

/* The final document of body on both engines must be the same bytes. */
static void same_final(const char *name, const char *body)
{
    char id_c[33], id_m[33];
    long sc = submit(&C.proxy, body, id_c), sm = submit(&MEM, body, id_m);
    assert_int_equal(sc, sm);
    if (sc != 202) {
        return;
    }
    char *fc = wait_final(&C.proxy, id_c, 60), *fm = wait_final(&MEM, id_m, 60);
    assert_non_null(fc);
    assert_non_null(fm);
    if (strcmp(fc, fm) != 0) {
        fail_msg("%s: the cluster's job document differs from the embedded engine's", name);
    }
    free(fc);
    free(fm);
}

/* One request on both; status and body bytes must match. */
static void same_answer(const char *method, const char *path, const char *const *hdr,
                        const char *body)
{
    ht_resp a, b;
    size_t len = body ? strlen(body) : 0;
    assert_int_equal(ht_request(&C.proxy, method, path, hdr, body, len, 0, &a), 0);
    assert_int_equal(ht_request(&MEM, method, path, hdr, body, len, 0, &b), 0);
    assert_int_equal(a.status, b.status);
    assert_int_equal(a.len, b.len);
    assert_memory_equal(a.body, b.body, a.len);
    ht_resp_free(&a);
    ht_resp_free(&b);
}

/* Before it listens, a replica computes the Fig. 7 example once in each of its workers'
 * workspaces (engine.h, rid_engine_warm), as the embedded engine does: that joint's
 * trajectory is in every replica's cache before any request has reached it (run first). */
static void t_warm_before_listening(void **state)
{
    (void)state;
    for (unsigned k = 1; k <= C.n; k++) {
        assert_int_equal(
            cl_metric(&C, k, "railimpactd_cache_misses_total{cache=\"trajectory\"}"), 1);
        assert_int_equal(cl_metric(&C, k, "railimpactd_cache_entries{cache=\"trajectory\"}"),
                         1);
    }
}

static void t_api_identical(void **state)
{
    (void)state;
    DIR *dir = opendir(RI_TEST_DATA_DIR "/cases");
    assert_non_null(dir);
    static const char *const json_hdr[] = {"Content-Type: application/json", NULL};
    int n = 0;
    /* readdir is safe on a stream no other thread uses (POSIX; readdir_r is deprecated) */
    struct dirent *de;
    while ((de = readdir(dir)) != NULL) { /* NOLINT(concurrency-mt-unsafe) */
        char path[600];
        size_t len = 0;
        if (de->d_name[0] == '.') {
            continue;
        }
        snprintf(path, sizeof path, "%s/cases/%s/request.json", RI_TEST_DATA_DIR, de->d_name);
        char *body = ht_read_file(path, &len);
        if (!body) {
            continue;
        }
        same_final(de->d_name, body);                       /* async: GET ?wait_s */
        same_answer("POST", "/v1/predict", json_hdr, body); /* sync: result or problem */
        free(body);
        n++;
    }
    closedir(dir);
    assert_true(n >= 20);
    /* CSV of a done job, on any replica */
    char id_c[33], id_m[33];
    const char *req = "{\"joint\":{\"type\":\"flat\",\"gap_mm\":7,\"height_difference_mm\":2},"
                      "\"vehicle\":{\"speeds_kmh\":[50,100]},\"output\":{\"history\":false}}";
    assert_int_equal(submit(&C.proxy, req, id_c), 202);
    assert_int_equal(submit(&MEM, req, id_m), 202);
    free(wait_final(&C.proxy, id_c, 30));
    free(wait_final(&MEM, id_m, 30));
    static const char *const csv_hdr[] = {"Accept: text/csv", NULL};
    for (unsigned k = 0; k < C.n; k++) {
        char p1[128], p2[128];
        snprintf(p1, sizeof p1, "/v1/predictions/%s", id_c);
        snprintf(p2, sizeof p2, "/v1/predictions/%s", id_m);
        ht_resp a, b;
        assert_int_equal(ht_request(&C.replica[k], "GET", p1, csv_hdr, NULL, 0, 0, &a), 0);
        assert_int_equal(ht_request(&MEM, "GET", p2, csv_hdr, NULL, 0, 0, &b), 0);
        assert_int_equal(a.status, 200);
        assert_string_equal(a.body, b.body);
        ht_resp_free(&a);
        ht_resp_free(&b);
    }
    same_answer("GET", "/v1/predictions/0123456789abcdef0123456789abcdef", NULL, NULL);
    same_answer("DELETE", "/v1/predictions/0123456789abcdef0123456789abcdef", NULL, NULL);
}

/* A job submitted on replica 1 and awaited on replica 2 (?wait_s=20): the wait ends when
 * the job does (woken through Redis pub/sub), not at its deadline. The metrics of the
 * engine are there. */
static void t_wait_any_replica(void **state)
{
    (void)state;
    char id[33], path[128];
    const char *req = "{\"joint\":{\"type\":\"flat\",\"gap_mm\":7,\"height_difference_mm\":2},"
                      "\"vehicle\":{\"speeds_kmh\":[41,42,43]},\"output\":{\"history\":false}}";
    assert_int_equal(submit(&C.replica[0], req, id), 202);
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=20", id);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    ht_resp r;
    assert_int_equal(ht_request(&C.replica[1], "GET", path, NULL, NULL, 0, 0, &r), 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.body, "\"status\":\"done\""));
    ht_resp_free(&r);
    assert_true((double)(t1.tv_sec - t0.tv_sec) < 10.0);
    assert_int_equal(ht_request(&C.replica[2], "GET", "/metrics", NULL, NULL, 0, 0, &r), 0);
    static const char *const names[] = {"\nrailimpactd_redis_up 1\n",
                                        "\nrailimpactd_redis_rtt_seconds ",
                                        "\nrailimpactd_redis_stream_length ",
                                        "\nrailimpactd_redis_pending_entries ",
                                        "\nrailimpactd_redis_claims_total ",
                                        "\nrailimpactd_redis_redeliveries_total ",
                                        "\nrailimpactd_redis_poison_cases_total "};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        if (!strstr(r.body, names[k])) {
            fail_msg("/metrics lacks %s", names[k] + 1);
        }
    }
    ht_resp_free(&r);
}

/* Submitted on replica 1, cancelled on replica 2, read on replica 3. */
static void t_cancel_any_replica(void **state)
{
    (void)state;
    char id[33], path[128];
    assert_int_equal(submit(&C.replica[0], SWEEP, id), 202);
    assert_int_equal(wait_progress(&C.replica[1], id, 3), 0);
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    ht_resp r;
    assert_int_equal(ht_request(&C.replica[1], "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_true(r.status == 200 || r.status == 202);
    ht_resp_free(&r);
    char *fin = wait_final(&C.replica[2], id, 30);
    assert_non_null(fin);
    assert_non_null(strstr(fin, "\"status\":\"cancelled\""));
    assert_non_null(strstr(fin, "\"detail\":\"the job was cancelled by DELETE\""));
    assert_null(strstr(fin, "\"done\":200"));
    free(fin);
}

/* The job's "callback" member on d, once its state is final (bounded); new reference. */
static json_t *final_callback(const ht_daemon *d, const char *id, double timeout_s)
{
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    for (int k = 0; k < (int)(timeout_s / 0.1); k++) {
        ht_resp r;
        json_t *doc =
            ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 ? ht_json(&r) : NULL;
        ht_resp_free(&r);
        json_t *cb = json_incref(json_object_get(doc, "callback"));
        json_decref(doc);
        const char *st = json_string_value(json_object_get(cb, "state"));
        if (st && (strcmp(st, "delivered") == 0 || strcmp(st, "failed") == 0)) {
            return cb;
        }
        json_decref(cb);
        nap(0.1);
    }
    return NULL;
}

/* Attempt i's HTTP status. */
static json_int_t attempt_status(const json_t *cb, size_t i)
{
    json_t *a = json_array_get(json_object_get(cb, "attempts"), i);
    return json_integer_value(json_object_get(a, "http_status"));
}

/* Submits HT-like body with a callback to rx on d; the job id into id. */
static void submit_with_callback(const ht_daemon *d, ht_receiver *rx, char id[33])
{
    char body[1024];
    snprintf(body, sizeof body,
             "{\"callback\":{\"url\":\"http://127.0.0.1:%u/hooks/x\"},\"joint\":{\"type\":"
             "\"flat\",\"gap_mm\":7,\"height_difference_mm\":2},\"vehicle\":{\"speeds_kmh\":"
             "[51,52]},\"output\":{\"history\":false}}",
             ht_receiver_port(rx));
    assert_int_equal(submit(d, body, id), 202);
}

/* The receiver's two requests: the same signed status document of job id, done. */
static void check_received(ht_receiver *rx, const char *id)
{
    assert_int_equal(ht_receiver_wait(rx, 2, 10), 2);
    ht_hook h[2];
    for (int i = 0; i < 2; i++) {
        char expect[80];
        assert_int_equal(ht_receiver_get(rx, (size_t)i, &h[i]), 0);
        assert_string_equal(h[i].job, id);
        ht_hmac_sha256(CB_SECRET, h[i].body, h[i].len, expect);
        assert_string_equal(h[i].signature, expect);
        assert_non_null(strstr(h[i].body, "\"status\":\"done\""));
    }
    assert_string_equal(h[0].body, h[1].body);
    ht_hook_free(&h[0]);
    ht_hook_free(&h[1]);
}

static void t_callback_any_replica(void **state)
{
    (void)state;
    char id[33], id_m[33];
    submit_with_callback(&C.replica[0], RX_C, id);
    submit_with_callback(&MEM, RX_M, id_m);
    json_t *cb = final_callback(&C.replica[2], id, 60);
    assert_non_null(cb);
    assert_string_equal(json_string_value(json_object_get(cb, "state")), "delivered");
    assert_int_equal(json_array_size(json_object_get(cb, "attempts")), 2);
    assert_int_equal(attempt_status(cb, 0), 503);
    assert_int_equal(attempt_status(cb, 1), 200);
    check_received(RX_C, id);
    /* every replica reads the same attempts from the job's hash */
    char *mine = json_dumps(cb, JSON_COMPACT);
    for (unsigned k = 0; k < C.n; k++) {
        json_t *other = final_callback(&C.replica[k], id, 5);
        char *theirs = json_dumps(other, JSON_COMPACT);
        assert_string_equal(theirs, mine);
        free(theirs);
        json_decref(other);
    }
    free(mine);
    /* the embedded engine: the same story, and the same document apart from the callback */
    json_t *cb_m = final_callback(&MEM, id_m, 60);
    assert_non_null(cb_m);
    assert_string_equal(json_string_value(json_object_get(cb_m, "state")), "delivered");
    assert_int_equal(attempt_status(cb_m, 0), 503);
    check_received(RX_M, id_m);
    char *fc = wait_final(&C.proxy, id, 10), *fm = wait_final(&MEM, id_m, 10);
    assert_non_null(fc);
    assert_non_null(fm);
    json_t *dc = json_loads(fc, 0, NULL), *dm = json_loads(fm, 0, NULL);
    json_object_del(dc, "callback");
    json_object_del(dm, "callback");
    assert_true(json_equal(dc, dm));
    json_decref(dc);
    json_decref(dm);
    free(fc);
    free(fm);
    json_decref(cb);
    json_decref(cb_m);
}

/* The replica holding the delivery of job id's callback (ri:cbowner: HOST-PID), 0 if none. */
static unsigned callback_holder(const char *id)
{
    char cmd[96], owner[160];
    snprintf(cmd, sizeof cmd, "HGET ri:cbowner %s", id);
    if (cl_redis_str(&C, cmd, owner, sizeof owner) != 0 || !strrchr(owner, '-')) {
        return 0;
    }
    return cl_replica_of(&C, (pid_t)strtol(strrchr(owner, '-') + 1, NULL, 10));
}

static void restart_replica(unsigned k);

static void t_callback_taken_over(void **state)
{
    (void)state;
    char id[33];
    submit_with_callback(&C.proxy, RX_T, id);
    assert_true(ht_receiver_wait(RX_T, 1, 60) >= 1); /* the first attempt was refused */
    unsigned k = callback_holder(id);
    assert_true(k >= 1);
    double taken0 = cl_metric_sum_except(&C, k, "railimpactd_redis_callbacks_taken_over_total");
    kill(C.replica[k - 1].pid, SIGKILL);
    assert_int_equal(cl_exit_status(&C, k, 5), 128 + SIGKILL);
    json_t *cb = final_callback(&C.replica[k % C.n], id, 60);
    assert_non_null(cb);
    assert_string_equal(json_string_value(json_object_get(cb, "state")), "delivered");
    /* the attempts recorded: numbered 1..n across both replicas, refused until the last */
    size_t n = json_array_size(json_object_get(cb, "attempts"));
    assert_true(n >= 3);
    for (size_t i = 0; i < n; i++) {
        json_t *a = json_array_get(json_object_get(cb, "attempts"), i);
        assert_int_equal(json_integer_value(json_object_get(a, "attempt")), (json_int_t)i + 1);
        assert_int_equal(attempt_status(cb, i), i + 1 < n ? 503 : 200);
    }
    json_decref(cb);
    /* the receiver got them (and at most one more: an attempt in flight when the replica
     * died is sent again), all the same signed document of the done job */
    size_t got = ht_receiver_count(RX_T);
    assert_true(got >= n && got <= n + 1);
    ht_hook first, h;
    assert_int_equal(ht_receiver_get(RX_T, 0, &first), 0);
    for (size_t i = 0; i < got; i++) {
        char expect[80];
        assert_int_equal(ht_receiver_get(RX_T, i, &h), 0);
        assert_string_equal(h.job, id);
        ht_hmac_sha256(CB_SECRET, h.body, h.len, expect);
        assert_string_equal(h.signature, expect);
        assert_string_equal(h.body, first.body);
        ht_hook_free(&h);
    }
    assert_non_null(strstr(first.body, "\"status\":\"done\""));
    ht_hook_free(&first);
    assert_true(cl_metric_sum_except(&C, k, "railimpactd_redis_callbacks_taken_over_total") >
                taken0);
    char cmd[96];
    snprintf(cmd, sizeof cmd, "ZSCORE ri:cbq %s", id);
    char score[64];
    assert_int_equal(cl_redis_str(&C, cmd, score, sizeof score), -1); /* lease gone */
    restart_replica(k);
}

static void restart_replica(unsigned k)
{
    assert_int_equal(cl_run(&C, "replica-start", k), 0);
    assert_int_equal(cl_wait_ready(&C, 20), 0);
}

/* The job of the sweep ends done on the cluster with the embedded engine's bytes. */
static void sweep_ends_done(const char *id)
{
    char *fin = wait_final(&C.proxy, id, 120);
    assert_non_null(fin);
    assert_non_null(strstr(fin, "\"progress\":{\"done\":200,\"total\":200}"));
    assert_string_equal(fin, SWEEP_DONE);
    free(fin);
    assert_int_equal(cl_redis_int(&C, "XLEN ri:cases"), 0);
}

static void t_kill9_mid_sweep(void **state)
{
    (void)state;
    char id[33];
    double claims0 = cl_claims_before_kill(&C, 1);
    assert_true(claims0 >= 0);
    assert_int_equal(submit(&C.proxy, SWEEP, id), 202);
    assert_int_equal(wait_progress(&C.proxy, id, 10), 0);
    /* freeze replica 1 while it holds an entry, then kill it: that entry must be claimed */
    assert_int_equal(cl_kill9_holding(&C, 1), 0);
    sweep_ends_done(id);
    assert_true(cl_metric_sum_except(&C, 1, "railimpactd_redis_claims_total") > claims0);
    restart_replica(1);
}

static void t_sigterm_mid_sweep(void **state)
{
    (void)state;
    char id[33];
    assert_int_equal(submit(&C.proxy, SWEEP, id), 202);
    assert_int_equal(wait_progress(&C.proxy, id, 10), 0);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    kill(C.replica[1].pid, SIGTERM);
    assert_int_equal(cl_exit_status(&C, 2, DRAIN_S + 4), 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    assert_true((double)(t1.tv_sec - t0.tv_sec) <= DRAIN_S + 3);
    sweep_ends_done(id);
    restart_replica(2);
}

static void t_redis_restart(void **state)
{
    (void)state;
    char id[33], id2[33];
    assert_int_equal(submit(&C.proxy, SWEEP, id), 202);
    assert_int_equal(wait_progress(&C.proxy, id, 10), 0);
    assert_int_equal(cl_run(&C, "redis-stop", 0), 0);
    /* unreachable: submit 503 problem+json with Retry-After, readyz 503, healthz 200 */
    const ht_daemon *r1 = &C.replica[2];
    ht_resp r;
    assert_int_equal(ht_post_json(r1, "/v1/predictions", SWEEP, &r), 0);
    assert_int_equal(r.status, 503);
    char v[64];
    assert_int_equal(ht_header(&r, "Retry-After", v, sizeof v), 0);
    assert_int_equal(ht_header(&r, "Content-Type", v, sizeof v), 0);
    assert_string_equal(v, "application/problem+json");
    ht_resp_free(&r);
    nap(1.5); /* the replicas' health probes (once a second) notice it */
    assert_int_equal(ht_request(r1, "GET", "/readyz", NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 503);
    ht_resp_free(&r);
    assert_int_equal(ht_request(r1, "GET", "/healthz", NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    /* back (same port, same AOF): nothing accepted is lost, the replicas resume */
    assert_int_equal(cl_run(&C, "redis-start", 0), 0);
    assert_int_equal(cl_wait_ready(&C, 20), 0);
    sweep_ends_done(id);
    assert_int_equal(submit(&C.proxy, SWEEP, id2), 202);
    sweep_ends_done(id2);
}

/* A job whose case 0 (speed mark) crashes or hangs every worker that runs it
 * (RID_TEST_HOOKS) fails with a poison-case problem after the delivery limit (2). */
static void poison(const char *mark, int hang)
{
#ifndef RID_TEST_HOOKS
    (void)mark;
    (void)hang;
    printf("SKIP: the daemon has no fault hooks (configure with -DRI_TEST_HOOKS=ON)\n");
    skip();
#else
    char id[33], body[256];
    snprintf(body, sizeof body,
             "{\"joint\":{\"type\":\"flat\",\"gap_mm\":7,\"height_difference_mm\":2},"
             "\"vehicle\":{\"speeds_kmh\":[%s,60]},\"output\":{\"history\":false}}",
             mark);
    /* straight to the replicas: HAProxy may count them all down while two are dying. The
     * replica's own worker may take case 0 and die before the 202 is out: the job is
     * stored all the same (that is the point), so its id is then read from Redis. */
    long sub = submit(&C.replica[2], body, id);
    if (sub == 0) {
        assert_int_equal(cl_job_with(&C, mark, id), 0);
    } else {
        assert_int_equal(sub, 202);
    }
    char *fin = NULL;
    for (int t = 0; t < 12 && !fin; t++) {
        for (unsigned k = 1; k <= C.n && !fin; k++) {
            if (cl_exit_status(&C, k, 0) < 0) {
                fin = wait_final(&C.replica[k - 1], id, 1);
            }
        }
    }
    if (!fin) {
        char path[128];
        ht_resp r;
        snprintf(path, sizeof path, "/v1/predictions/%s", id);
        ht_request(&C.replica[2], "GET", path, NULL, NULL, 0, 0, &r);
        fail_msg("the poison job did not end: %.300s; %lld entries in ri:cases", r.body,
                 cl_redis_int(&C, "XLEN ri:cases"));
        return; /* not reached (fail_msg jumps out) */
    }
    if (!strstr(fin, "\"status\":\"failed\"")) {
        fail_msg("the poison job is not failed: %.300s", fin);
    }
    assert_non_null(strstr(fin, "\"title\":\"Poison case\""));
    assert_non_null(strstr(fin, "case 0 was delivered 2 times"));
    free(fin);
    /* two replicas died (crash) or have a hung worker (hang: killed here), then restarted */
    unsigned hit = 0;
    for (unsigned k = 1; k <= C.n; k++) {
        int st = cl_exit_status(&C, k, 0);
        /* a hung worker stays busy (a live one is busy for a case's milliseconds) */
        int busy = hang && st < 0 && cl_metric(&C, k, "railimpactd_workers_busy") > 0;
        if (busy) {
            nap(0.5);
            busy = cl_metric(&C, k, "railimpactd_workers_busy") > 0;
        }
        if (busy) {
            kill(C.replica[k - 1].pid, SIGKILL);
            st = cl_exit_status(&C, k, 5);
        }
        if (st == 128 + SIGKILL) {
            hit++;
            assert_int_equal(cl_run(&C, "replica-start", k), 0);
        }
    }
    assert_int_equal(hit, 2); /* the delivery limit is 2: the third delivery fails it */
    assert_int_equal(cl_wait_ready(&C, 20), 0);
#endif
}

static void t_poison_crash(void **state)
{
    (void)state;
    poison(CRASH_MARK, 0);
}

static void t_poison_hang(void **state)
{
    (void)state;
    poison(HANG_MARK, 1);
}

/* The consumer of a replica killed with SIGKILL after a sweep (nothing pending) is removed
 * from the group after 5 visibility timeouts, and the cluster goes on computing (removing
 * a live consumer with nothing pending loses nothing: its next read recreates it). */
static void t_dead_consumers_removed(void **state)
{
    (void)state;
    char id[33];
    pid_t victim = 0;
    /* a replica becomes a consumer when it is delivered an entry */
    for (int round = 0; round < 5 && !victim; round++) {
        assert_int_equal(submit(&C.proxy, SWEEP, id), 202);
        sweep_ends_done(id);
        for (unsigned k = 1; k <= C.n && !victim; k++) {
            victim = cl_consumers(&C, C.replica[k - 1].pid) == 1 ? C.replica[k - 1].pid : 0;
            if (victim) {
                /* the others' count (the victim's goes with it) */
                double removed0 =
                    cl_metric_sum(&C, "railimpactd_redis_consumers_removed_total") -
                    cl_metric(&C, k, "railimpactd_redis_consumers_removed_total");
                kill(victim, SIGKILL);
                assert_int_equal(cl_exit_status(&C, k, 5), 128 + SIGKILL);
                restart_replica(k);
                /* silent for 5 x 2 s, checked every 2 s: bounded at 40 s */
                for (int t = 0; t < 400 && cl_consumers(&C, victim) != 0; t++) {
                    nap(0.1);
                }
                assert_int_equal(cl_consumers(&C, victim), 0);
                assert_true(cl_metric_sum(&C, "railimpactd_redis_consumers_removed_total") >
                            removed0);
            }
        }
    }
    assert_true(victim > 0);
    assert_int_equal(submit(&C.proxy, SWEEP, id), 202);
    sweep_ends_done(id);
}

static int setup(void **state)
{
    (void)state;
    static const char *const args[] = {"--workers",
                                       "1",
                                       "--claim-idle-s",
                                       CLAIM_IDLE_S,
                                       "--max-deliveries",
                                       "2",
                                       "--drain-timeout-s",
                                       "4",
                                       NULL};
    static const char *const env[] = {"RAILIMPACTD_TEST_CRASH_MARK=" CRASH_MARK,
                                      "RAILIMPACTD_TEST_HANG_MARK=" HANG_MARK,
                                      CB_ALLOW,
                                      "RAILIMPACTD_CALLBACK_SECRET=" CB_SECRET,
                                      "RAILIMPACTD_CALLBACK_BACKOFF_S=0.2",
                                      NULL};
    static const char *const mem_args[] = {"--workers", "2", NULL};
    static const int refuse_first[] = {503}, refuse_three[] = {503, 503, 503};
    SWEEP = sweep_body();
    RX_C = ht_receiver_start(refuse_first, 1);
    RX_M = ht_receiver_start(refuse_first, 1);
    RX_T = ht_receiver_start(refuse_three, 3);
    if (!RX_C || !RX_M || !RX_T) {
        return -1;
    }
    snprintf(CB_ALLOW, sizeof CB_ALLOW,
             "RAILIMPACTD_CALLBACK_ALLOW=http://127.0.0.1:%u/hooks http://127.0.0.1:%u/hooks "
             "http://127.0.0.1:%u/hooks",
             ht_receiver_port(RX_C), ht_receiver_port(RX_M), ht_receiver_port(RX_T));
    /* the embedded engine's daemon gets them too */
    /* (the receivers' threads read no environment) */
    /* NOLINTNEXTLINE(concurrency-mt-unsafe) */
    setenv("RAILIMPACTD_CALLBACK_ALLOW", strchr(CB_ALLOW, '=') + 1, 1);
    setenv("RAILIMPACTD_CALLBACK_SECRET", CB_SECRET, 1); /* NOLINT(concurrency-mt-unsafe) */
    setenv("RAILIMPACTD_CALLBACK_BACKOFF_S", "0.2", 1);  /* NOLINT(concurrency-mt-unsafe) */
    if (cl_start(&C, 3, args, env) != 0 || ht_start(&MEM, mem_args) != 0) {
        fprintf(stderr, "cluster: cannot start (RI_KEEP_CLUSTER=1 keeps %s)\n", C.dir);
        return -1;
    }
    char id[33];
    if (submit(&MEM, SWEEP, id) != 202 || !(SWEEP_DONE = wait_final(&MEM, id, 120))) {
        return -1;
    }
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    cl_stop(&C);
    ht_stop(&MEM, SIGTERM, 10);
    ht_receiver_stop(&RX_C);
    ht_receiver_stop(&RX_M);
    ht_receiver_stop(&RX_T);
    free(SWEEP);
    free(SWEEP_DONE);
    return 0;
}

int main(int argc, char **argv)
{
    if (!cl_available()) {
        return 77;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_warm_before_listening), cmocka_unit_test(t_api_identical),
        cmocka_unit_test(t_callback_any_replica),  cmocka_unit_test(t_callback_taken_over),
        cmocka_unit_test(t_wait_any_replica),      cmocka_unit_test(t_cancel_any_replica),
        cmocka_unit_test(t_kill9_mid_sweep),       cmocka_unit_test(t_sigterm_mid_sweep),
        cmocka_unit_test(t_redis_restart),         cmocka_unit_test(t_poison_crash),
        cmocka_unit_test(t_poison_hang),           cmocka_unit_test(t_dead_consumers_removed),
    };
    if (argc > 1) {
        cmocka_set_test_filter(argv[1]); /* e.g. test_cluster 't_poison*' */
    }
    return cmocka_run_group_tests(tests, setup, teardown);
}
