/* test_cluster_inventory.c — network inventories (issue 8) on the Redis Streams engine
 * (issue 9): redis-server (AOF), three railimpactd replicas and HAProxy (scripts/cluster.sh),
 * against an embedded-engine daemon for the same inventories.
 *  - the example network through HAProxy: every result table in every format, one joint's
 *    detail and the status document (apart from what depends on the run: cache counts,
 *    threads, elapsed time) are the embedded engine's bytes, read on every replica;
 *  - kill -9 of a replica while it computes a chunk of a slow inventory (walking pace, a
 *    2 s analysis window: slow by its request): the inventory ends done, every case counted
 *    once (cases_done == cases_total == cache hits + cases computed), every joint exactly
 *    once in the ranked table, which is the embedded engine's, and the chunk was claimed;
 *  - submitted on replica 1, cancelled on replica 2, read on replica 3: cancelled with the
 *    embedded engine's problem; tables 409 while running and after; ids of the other kind
 *    are 404 on each route;
 *  - --inventory-tmp-dir: a replica that built a done inventory's result from Redis holds its
 *    record file there, unlinked, and nothing is left in the directory.
 * Skipped (exit 77) where redis-server or haproxy is not installed. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../common/ri_inventory_line.h"
#include "cluster_harness.h"

#define INV "/v1/inventories"
#define CLAIM_IDLE_S "2"

static cl_cluster C;
static ht_daemon MEM;
static char *SLOW;        /* the slow inventory */
static char SLOW_MEM[33]; /* its id on the embedded engine (submitted in setup) */
static char TMPD[] = "/tmp/ri-clinv-tmp-XXXXXX"; /* the replicas' --inventory-tmp-dir */

static void nap(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* n joints of distinct dip depths in one 10 km section run at walking pace with a 2 s
 * analysis window: each case is long whatever the machine (no cache hits either). */
static char *slow_inventory(int n)
{
    return ri_inventory_line(n, 0, 5,
                             "\"analysis\": {\"window_s\": 2, \"sample_rate_hz\": 200000},");
}

/* POST /v1/inventories (JSON); the id into id. The HTTP status, or 0. */
static long submit(const ht_daemon *d, const char *body, char id[33])
{
    ht_resp r;
    long st = ht_post_json(d, INV, body, &r) == 0 ? r.status : 0;
    json_t *j = st == 202 ? ht_json(&r) : NULL;
    const char *s = json_string_value(json_object_get(j, "id"));
    snprintf(id, 33, "%s", s && strlen(s) == 32 ? s : "");
    json_decref(j);
    ht_resp_free(&r);
    return st;
}

/* GET path on d: its JSON document when the status is want (new reference), else NULL. */
static json_t *get_json(const ht_daemon *d, const char *path, long want)
{
    ht_resp r;
    json_t *j = ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 && r.status == want
                    ? ht_json(&r)
                    : NULL;
    ht_resp_free(&r);
    return j;
}

static json_int_t num(const json_t *j, const char *key)
{
    return json_integer_value(json_object_get(j, key));
}

static const char *status_of(const json_t *j)
{
    const char *s = json_string_value(json_object_get(j, "status"));
    return s ? s : "";
}

/* Waits (bounded) until inventory id on d is final; its document (new reference). */
static json_t *wait_final(const ht_daemon *d, const char *id, double timeout_s)
{
    char path[128];
    snprintf(path, sizeof path, INV "/%s?wait_s=5", id);
    double t0 = ht_now();
    while (ht_now() - t0 < timeout_s) {
        json_t *j = get_json(d, path, 200);
        const char *st = status_of(j);
        if (strcmp(st, "done") == 0 || strcmp(st, "failed") == 0 ||
            strcmp(st, "cancelled") == 0) {
            return j;
        }
        json_decref(j);
        nap(0.1);
    }
    return NULL;
}

/* Waits (bounded) until inventory id on d has at least n cases done; 0 when it has. */
static int wait_cases(const ht_daemon *d, const char *id, json_int_t n)
{
    char path[128];
    snprintf(path, sizeof path, INV "/%s", id);
    for (int k = 0; k < 3000; k++) {
        json_t *j = get_json(d, path, 200);
        json_int_t done = num(j, "cases_done");
        json_decref(j);
        if (done >= n) {
            return 0;
        }
        nap(0.02);
    }
    return -1;
}

/* The status document without what depends on the run (which replica's cache answered,
 * how many threads, how long) and with the id replaced. */
static char *comparable(json_t *doc)
{
    static const char *const top[] = {"id", "cache_hits", "cases_computed", "links"};
    static const char *const sum[] = {"cache_hits", "cases_computed", "cache_hit_rate",
                                      "threads", "elapsed_s"};
    for (size_t i = 0; i < sizeof top / sizeof top[0]; i++) {
        json_object_del(doc, top[i]);
    }
    json_t *s = json_object_get(doc, "summary");
    for (size_t i = 0; i < sizeof sum / sizeof sum[0]; i++) {
        json_object_del(s, sum[i]);
    }
    return json_dumps(doc, JSON_COMPACT | JSON_SORT_KEYS);
}

/* GET path_c on every replica and path_m on the embedded daemon: the same status and
 * bytes. */
static void same_everywhere(const char *path_c, const char *path_m)
{
    ht_resp m;
    assert_int_equal(ht_request(&MEM, "GET", path_m, NULL, NULL, 0, 0, &m), 0);
    for (unsigned k = 0; k < C.n; k++) {
        ht_resp a;
        assert_int_equal(ht_request(&C.replica[k], "GET", path_c, NULL, NULL, 0, 0, &a), 0);
        assert_int_equal(a.status, m.status);
        assert_int_equal(a.len, m.len);
        assert_memory_equal(a.body, m.body, a.len);
        ht_resp_free(&a);
    }
    ht_resp_free(&m);
}

/* Every table of inventory id_c (cluster) in every format, and joint joint's detail, are
 * the embedded engine's (id_m) on every replica. */
static void same_results(const char *id_c, const char *id_m, const char *joint)
{
    static const char *const tables[] = {"joints", "sections", "lw_railway"};
    static const char *const formats[] = {"csv", "json", "geojson"};
    char pc[200], pm[200];
    for (size_t t = 0; t < 3; t++) {
        for (size_t f = 0; f < 3; f++) {
            snprintf(pc, sizeof pc, INV "/%s/%s?format=%s", id_c, tables[t], formats[f]);
            snprintf(pm, sizeof pm, INV "/%s/%s?format=%s", id_m, tables[t], formats[f]);
            same_everywhere(pc, pm);
        }
    }
    snprintf(pc, sizeof pc, INV "/%s/joints/%s", id_c, joint);
    snprintf(pm, sizeof pm, INV "/%s/joints/%s", id_m, joint);
    same_everywhere(pc, pm);
    snprintf(pc, sizeof pc, INV "/%s/joints/no-such-joint", id_c);
    snprintf(pm, sizeof pm, INV "/%s/joints/no-such-joint", id_m);
    same_everywhere(pc, pm);
}

static void t_inventory_identical(void **state)
{
    (void)state;
    size_t len = 0;
    char *body = ht_read_file(RI_EXAMPLES_DIR "/inventory/inventory.json", &len);
    assert_non_null(body);
    char id_c[33], id_m[33];
    assert_int_equal(submit(&C.proxy, body, id_c), 202);
    assert_int_equal(submit(&MEM, body, id_m), 202);
    free(body);
    json_t *fm = wait_final(&MEM, id_m, 120);
    assert_non_null(fm);
    assert_string_equal(status_of(fm), "done");
    char *want = comparable(fm);
    for (unsigned k = 0; k < C.n; k++) {
        json_t *fc = wait_final(&C.replica[k], id_c, 120);
        assert_non_null(fc);
        assert_int_equal(num(fc, "cases_done"), num(fc, "cases_total"));
        assert_int_equal(num(fc, "cache_hits") + num(fc, "cases_computed"),
                         num(fc, "cases_total"));
        char *got = comparable(fc);
        assert_string_equal(got, want);
        free(got);
        json_decref(fc);
    }
    free(want);
    json_decref(fm);
    same_results(id_c, id_m, "J4");
    for (unsigned k = 0; k < C.n; k++) { /* each built the result: its records in TMPD */
        char first[600] = "";
        int held = 0;
        for (int i = 0; i < 200 && held < 1; i++, nap(0.1)) {
            held = ht_open_under(&C.replica[k], TMPD, first, sizeof first);
        }
        assert_true(held >= 1);
        assert_non_null(strstr(first, "/railimpact-inventory-"));
        assert_non_null(strstr(first, "(deleted)"));
    }
    char left[256];
    assert_int_equal(ht_dir_entries(TMPD, left, sizeof left), 0); /* each unlinked at once */
    /* an inventory id is no prediction job, a prediction job no inventory */
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id_c);
    ht_resp r;
    assert_int_equal(ht_request(&C.proxy, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 404);
    ht_resp_free(&r);
    char pid[33];
    const char *req = "{\"joint\":{\"type\":\"flat\",\"gap_mm\":7,\"height_difference_mm\":2},"
                      "\"vehicle\":{\"speeds_kmh\":[50]},\"output\":{\"history\":false}}";
    assert_int_equal(ht_post_json(&C.proxy, "/v1/predictions", req, &r), 0);
    assert_int_equal(r.status, 202);
    json_t *pj = ht_json(&r);
    snprintf(pid, sizeof pid, "%s", json_string_value(json_object_get(pj, "id")));
    json_decref(pj);
    ht_resp_free(&r);
    snprintf(path, sizeof path, INV "/%s", pid);
    assert_int_equal(ht_request(&C.proxy, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 404);
    ht_resp_free(&r);
}

/* The ranked joints CSV of inventory id on d (malloc'd), or NULL. */
static char *joints_csv(const ht_daemon *d, const char *id)
{
    char path[160];
    snprintf(path, sizeof path, INV "/%s/joints?format=csv", id);
    ht_resp r;
    char *csv = NULL;
    if (ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 && r.status == 200) {
        csv = r.body;
        r.body = NULL;
    }
    ht_resp_free(&r);
    return csv;
}

/* Every joint J0..J(n-1) is in the CSV exactly once (one train type: one row each). */
static void each_joint_once(const char *csv, int n)
{
    int *seen = calloc((size_t)n, sizeof *seen);
    int rows = 0;
    for (const char *line = strchr(csv, '\n'); line && line[1]; line = strchr(line + 1, '\n')) {
        const char *id = strchr(line + 1, ','); /* rank,joint_id,... */
        assert_non_null(id);
        assert_true(strncmp(id, ",J", 2) == 0);
        char *end = NULL;
        long k = strtol(id + 2, &end, 10);
        assert_true(end && *end == ',' && k >= 0 && k < n);
        seen[k]++;
        rows++;
    }
    assert_int_equal(rows, n);
    for (int k = 0; k < n; k++) {
        assert_int_equal(seen[k], 1);
    }
    free(seen);
}

#define SLOW_JOINTS 30

static void t_kill9_mid_inventory(void **state)
{
    (void)state;
    char id[33];
    double claims0 = cl_claims_before_kill(&C, 1);
    assert_true(claims0 >= 0);
    assert_int_equal(submit(&C.proxy, SLOW, id), 202);
    assert_int_equal(wait_cases(&C.proxy, id, 1), 0);
    /* replica 1 is killed while it computes a chunk: that chunk must be claimed and done
     * by another replica, and counted once */
    assert_int_equal(cl_kill9_holding(&C, 1), 0);
    json_t *fin = wait_final(&C.proxy, id, 300);
    assert_non_null(fin);
    assert_string_equal(status_of(fin), "done");
    assert_int_equal(num(fin, "cases_total"), SLOW_JOINTS);
    assert_int_equal(num(fin, "cases_done"), SLOW_JOINTS);
    assert_int_equal(num(fin, "cache_hits") + num(fin, "cases_computed"), SLOW_JOINTS);
    json_decref(fin);
    assert_true(cl_metric_sum_except(&C, 1, "railimpactd_redis_claims_total") > claims0);
    assert_int_equal(cl_redis_int(&C, "XLEN ri:cases"), 0);
    char *csv = joints_csv(&C.proxy, id);
    assert_non_null(csv);
    each_joint_once(csv, SLOW_JOINTS);
    json_t *fm = wait_final(&MEM, SLOW_MEM, 300);
    assert_non_null(fm);
    assert_string_equal(status_of(fm), "done");
    json_decref(fm);
    char *csv_m = joints_csv(&MEM, SLOW_MEM);
    assert_non_null(csv_m);
    assert_string_equal(csv, csv_m);
    free(csv);
    free(csv_m);
    assert_int_equal(cl_run(&C, "replica-start", 1), 0);
    assert_int_equal(cl_wait_ready(&C, 20), 0);
}

static void t_cancel_inventory_any_replica(void **state)
{
    (void)state;
    char id[33], path[128], tpath[160];
    assert_int_equal(submit(&C.replica[0], SLOW, id), 202);
    assert_int_equal(wait_cases(&C.replica[1], id, 1), 0);
    snprintf(path, sizeof path, INV "/%s", id);
    snprintf(tpath, sizeof tpath, INV "/%s/joints", id);
    json_t *j = get_json(&C.replica[2], tpath, 409); /* not done yet */
    assert_non_null(j);
    assert_non_null(strstr(json_string_value(json_object_get(j, "detail")), "running"));
    json_decref(j);
    ht_resp r;
    assert_int_equal(ht_request(&C.replica[1], "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_true(r.status == 202 || r.status == 200);
    ht_resp_free(&r);
    json_t *fin = wait_final(&C.replica[2], id, 60);
    assert_non_null(fin);
    assert_string_equal(status_of(fin), "cancelled");
    json_t *err = json_object_get(fin, "error");
    assert_int_equal(num(err, "status"), 409);
    assert_string_equal(json_string_value(json_object_get(err, "detail")),
                        "the inventory was cancelled by DELETE");
    assert_true(num(fin, "cases_done") < SLOW_JOINTS);
    json_decref(fin);
    j = get_json(&C.replica[0], tpath, 409);
    assert_non_null(j);
    json_decref(j);
}

static int setup(void **state)
{
    (void)state;
    static const char *args[] = {
        "--workers", "1", "--claim-idle-s", CLAIM_IDLE_S, "--inventory-tmp-dir", TMPD, NULL};
    static const char *const mem_args[] = {"--workers", "2", NULL};
    if (!mkdtemp(TMPD)) {
        return -1;
    }
    SLOW = slow_inventory(SLOW_JOINTS);
    if (cl_start(&C, 3, args, NULL) != 0 || ht_start(&MEM, mem_args) != 0) {
        fprintf(stderr, "cluster: cannot start (RI_KEEP_CLUSTER=1 keeps %s)\n", C.dir);
        return -1;
    }
    /* the embedded engine computes the slow inventory meanwhile, for t_kill9_mid_inventory */
    return submit(&MEM, SLOW, SLOW_MEM) == 202 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    cl_stop(&C);
    ht_stop(&MEM, SIGTERM, 10);
    free(SLOW);
    rmdir(TMPD);
    return 0;
}

int main(int argc, char **argv)
{
    if (!cl_available()) {
        return 77;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_inventory_identical),
        cmocka_unit_test(t_kill9_mid_inventory),
        cmocka_unit_test(t_cancel_inventory_any_replica),
    };
    if (argc > 1) {
        cmocka_set_test_filter(argv[1]);
    }
    return cmocka_run_group_tests(tests, setup, teardown);
}
