/* test_http_api.c — black-box tests of every railimpactd endpoint and error status, run
 * against the real daemon (child process, port 0, loopback). Includes the OpenAPI contract
 * test (every request example of /openapi.json is sent and must get a documented status)
 * and the CLI/server equivalence (same request → same bytes). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <curl/curl.h>
#include <errno.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "http_harness.h"
#include "http_requests.h"

extern char **environ; /* POSIX: not declared by unistd.h without _GNU_SOURCE */

static ht_daemon D;

static int setup(void **state)
{
    (void)state;
    const char *args[] = {"--workers", "2", NULL};
    return ht_start(&D, args);
}

static int teardown(void **state)
{
    (void)state;
    return ht_stop(&D, SIGTERM, 30) == 0 ? 0 : -1;
}

static json_t *get_json(const char *path, long want_status)
{
    ht_resp r;
    assert_int_equal(ht_request(&D, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, want_status);
    json_t *j = ht_json(&r);
    ht_resp_free(&r);
    assert_non_null(j);
    return j;
}

/* A problem document with the given status, content type and (optional) field. */
static void assert_problem(const ht_resp *r, long status, const char *field)
{
    char ct[128];
    assert_int_equal(r->status, status);
    assert_int_equal(ht_header(r, "Content-Type", ct, sizeof ct), 0);
    assert_string_equal(ct, "application/problem+json");
    json_t *j = ht_json(r);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "status")), status);
    assert_non_null(json_string_value(json_object_get(j, "title")));
    if (field) {
        assert_string_equal(json_string_value(json_object_get(j, "field")), field);
    }
    json_decref(j);
}

static char *submit(const char *body)
{
    ht_resp r;
    char loc[128], want[128];
    assert_int_equal(ht_post_json(&D, "/v1/predictions", body, &r), 0);
    assert_int_equal(r.status, 202);
    json_t *j = ht_json(&r);
    const char *id = json_string_value(json_object_get(j, "id"));
    assert_non_null(id);
    assert_int_equal(strlen(id), 32);
    const char *st = json_string_value(json_object_get(j, "status"));
    assert_true(!strcmp(st, "queued") || !strcmp(st, "running") || !strcmp(st, "done"));
    assert_int_equal(ht_header(&r, "Location", loc, sizeof loc), 0);
    snprintf(want, sizeof want, "/v1/predictions/%s", id);
    assert_string_equal(loc, want);
    char *out = strdup(id);
    json_decref(j);
    ht_resp_free(&r);
    return out;
}

static void t_health(void **state)
{
    (void)state;
    json_t *j = get_json("/healthz", 200);
    assert_string_equal(json_string_value(json_object_get(j, "status")), "ok");
    json_decref(j);
    j = get_json("/readyz", 200);
    assert_string_equal(json_string_value(json_object_get(j, "status")), "ready");
    json_decref(j);
    ht_resp r;
    assert_int_equal(ht_request(&D, "HEAD", "/healthz", NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_int_equal(r.len, 0);
    ht_resp_free(&r);
}

static void t_presets(void **state)
{
    (void)state;
    json_t *j = get_json("/v1/presets", 200);
    json_t *tracks = json_object_get(j, "tracks");
    assert_true(json_array_size(tracks) >= 1);
    int found = 0;
    for (size_t i = 0; i < json_array_size(tracks); i++) {
        found |= !strcmp(json_string_value(json_object_get(json_array_get(tracks, i), "id")),
                         "wu-thompson-2003");
    }
    assert_true(found);
    assert_true(json_array_size(json_object_get(j, "wheels")) >= 1);
    assert_true(
        json_array_size(json_object_get(json_object_get(j, "radiation"), "track_types")) >= 1);
    json_decref(j);
}

/* A track preset listed by /v1/presets is accepted by /v1/predict. */
static void t_presets_usable(void **state)
{
    (void)state;
    json_t *j = get_json("/v1/presets", 200);
    json_t *tracks = json_object_get(j, "tracks");
    for (size_t i = 0; i < json_array_size(tracks); i++) {
        char body[1024];
        const char *id = json_string_value(json_object_get(json_array_get(tracks, i), "id"));
        snprintf(body, sizeof body,
                 "{" HT_JOINT ",\"vehicle\":{\"speed_kmh\":80},\"track\":{\"preset\":\"%s\"},"
                 "\"output\":{\"history\":false}}",
                 id);
        ht_resp r;
        assert_int_equal(ht_post_json(&D, "/v1/predict", body, &r), 0);
        assert_int_equal(r.status, 200);
        ht_resp_free(&r);
    }
    json_decref(j);
}

/* Sends every requestBody example of the OpenAPI document to its path; the status must
 * be one of the operation's documented responses, and the first one listed for examples
 * whose name does not start with "invalid". */
static void t_openapi_contract(void **state)
{
    (void)state;
    json_t *doc = get_json("/openapi.json", 200);
    assert_string_equal(json_string_value(json_object_get(doc, "openapi")), "3.0.3");
    const char *path, *method, *name;
    json_t *item, *op, *ex;
    size_t sent = 0;
    json_object_foreach(json_object_get(doc, "paths"), path, item)
    {
        if (!strchr(path, '{') && json_object_get(item, "get")) {
            ht_resp r; /* every documented GET path without parameters exists */
            assert_int_equal(ht_request(&D, "GET", path, NULL, NULL, 0, 0, &r), 0);
            assert_true(
                json_object_get(json_object_get(json_object_get(item, "get"), "responses"),
                                "200") != NULL);
            assert_int_not_equal(r.status, 404);
            ht_resp_free(&r);
        }
        json_object_foreach(item, method, op)
        {
            json_t *exs = json_object_get(
                json_object_get(json_object_get(json_object_get(op, "requestBody"), "content"),
                                "application/json"),
                "examples");
            json_t *responses = json_object_get(op, "responses");
            json_object_foreach(exs, name, ex)
            {
                char *body = json_dumps(json_object_get(ex, "value"), JSON_COMPACT);
                ht_resp r;
                char code[8];
                assert_non_null(body);
                assert_int_equal(ht_post_json(&D, path, body, &r), 0);
                snprintf(code, sizeof code, "%ld", r.status);
                if (!json_object_get(responses, code)) {
                    fail_msg("%s %s example %s: status %ld is not documented", method, path,
                             name, r.status);
                }
                if (strncmp(name, "invalid", 7) != 0) {
                    assert_true(r.status == 200 || r.status == 202);
                } else {
                    assert_true(r.status >= 400);
                }
                ht_resp_free(&r);
                free(body);
                sent++;
            }
        }
    }
    assert_true(sent >= 3);
    json_decref(doc);
}

static void t_async_flow(void **state)
{
    (void)state;
    char *id = submit(HT_SWEEP3);
    json_t *st = ht_wait_final(&D, id, 40);
    assert_non_null(st);
    assert_string_equal(json_string_value(json_object_get(st, "status")), "done");
    json_t *pr = json_object_get(st, "progress");
    assert_int_equal(json_integer_value(json_object_get(pr, "done")), 3);
    assert_int_equal(json_integer_value(json_object_get(pr, "total")), 3);
    json_t *cases = json_object_get(json_object_get(st, "result"), "cases");
    assert_int_equal(json_array_size(cases), 3);
    const double speeds[] = {60, 120, 160};
    for (size_t i = 0; i < 3; i++) {
        assert_true(json_number_value(json_object_get(json_array_get(cases, i), "speed_kmh")) ==
                    speeds[i]);
    }
    json_decref(st);

    /* CSV: scalars (one row per case) and the history in long format */
    char path[160], ct[64], tables[256];
    const char *acc[] = {"Accept: text/csv", NULL};
    ht_resp r;
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_int_equal(ht_request(&D, "GET", path, acc, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_int_equal(ht_header(&r, "Content-Type", ct, sizeof ct), 0);
    assert_int_equal(strncmp(ct, "text/csv", 8), 0);
    assert_int_equal(strncmp(r.body, "case,", 5), 0);
    size_t lines = 0;
    for (const char *p = r.body; *p; p++) {
        lines += *p == '\n';
    }
    assert_int_equal(lines, 4); /* header + 3 cases */
    assert_int_equal(ht_header(&r, "X-Tables", tables, sizeof tables), 0);
    assert_non_null(strstr(tables, "history"));
    ht_resp_free(&r);
    /* HEAD of the CSV renders nothing: its type, no X-Tables (known only from the
     * rendering), no Content-Length, no body; HEAD of the JSON document has its length */
    char cl[32];
    assert_int_equal(ht_request(&D, "HEAD", path, acc, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_int_equal(ht_header(&r, "Content-Type", ct, sizeof ct), 0);
    assert_int_equal(strncmp(ct, "text/csv", 8), 0);
    assert_int_equal(ht_header(&r, "X-Tables", tables, sizeof tables), -1);
    assert_int_equal(ht_header(&r, "Content-Length", cl, sizeof cl), -1);
    assert_int_equal(r.len, 0);
    ht_resp_free(&r);
    assert_int_equal(ht_request(&D, "GET", path, NULL, NULL, 0, 0, &r), 0);
    const size_t json_len = r.len;
    ht_resp_free(&r);
    assert_int_equal(ht_request(&D, "HEAD", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_int_equal(ht_header(&r, "Content-Length", cl, sizeof cl), 0);
    assert_int_equal(strtoul(cl, NULL, 10), json_len);
    assert_int_equal(r.len, 0);
    ht_resp_free(&r);
    snprintf(path, sizeof path, "/v1/predictions/%s?table=history", id);
    assert_int_equal(ht_request(&D, "GET", path, acc, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.body, "time_s"));
    lines = 0;
    for (const char *p = r.body; *p; p++) {
        lines += *p == '\n';
    }
    assert_true(lines > 100);
    ht_resp_free(&r);
    snprintf(path, sizeof path, "/v1/predictions/%s?table=nope", id);
    assert_int_equal(ht_request(&D, "GET", path, acc, NULL, 0, 0, &r), 0);
    assert_problem(&r, 404, NULL);
    ht_resp_free(&r);
    free(id);
}

/* Runs `railimpact predict <file>` (no shell: posix_spawn with stdout on a pipe) on body;
 * returns its stdout without trailing newlines (caller frees) or NULL. */
static char *run_cli(const char *body, size_t *len)
{
    *len = 0;
#ifdef RI_CLI_PATH
    char tmpl[] = "/tmp/ri_http_cli_XXXXXX";
    int fd = mkstemp(tmpl);
    if (fd < 0) {
        return NULL;
    }
    FILE *f = fdopen(fd, "w");
    if (!f) {
        close(fd);
        remove(tmpl);
        return NULL;
    }
    fputs(body, f);
    fclose(f);
    int pfd[2];
    if (pipe(pfd) != 0) {
        remove(tmpl);
        return NULL;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, pfd[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&fa, pfd[0]);
    posix_spawn_file_actions_addclose(&fa, pfd[1]);
    char *argv[] = {(char *)RI_CLI_PATH, (char *)"predict", tmpl, NULL};
    pid_t pid = 0;
    int spawned = posix_spawn(&pid, RI_CLI_PATH, &fa, NULL, argv, environ) == 0;
    posix_spawn_file_actions_destroy(&fa);
    close(pfd[1]);
    char *out = NULL;
    size_t n = 0, cap = 0;
    char tmp[65536];
    ssize_t k;
    while (spawned && (k = read(pfd[0], tmp, sizeof tmp)) != 0) {
        if (k < 0) {
            if (errno == EINTR) {
                continue;
            }
            break;
        }
        if (n + (size_t)k + 1 > cap) {
            cap = 2 * (n + (size_t)k + 1);
            char *grown = realloc(out, cap);
            if (!grown) {
                break;
            }
            out = grown;
        }
        memcpy(out + n, tmp, (size_t)k);
        n += (size_t)k;
    }
    close(pfd[0]);
    int status = 0;
    if (spawned) {
        waitpid(pid, &status, 0);
    }
    remove(tmpl);
    if (out) {
        out[n] = '\0';
        while (n > 0 && out[n - 1] == '\n') {
            out[--n] = '\0';
        }
    }
    *len = n;
    return out;
#else
    (void)body;
    return NULL;
#endif
}

/* The bytes of the "cases" of a response document (from "cases": to the end). */
static const char *cases_bytes(const char *doc)
{
    const char *p = strstr(doc, "\"cases\":");
    assert_non_null(p);
    return p;
}

static void t_sync_and_cli(void **state)
{
    (void)state;
    ht_resp r;
    assert_int_equal(ht_post_json(&D, "/v1/predict", HT_SWEEP3, &r), 0);
    assert_int_equal(r.status, 200);
    json_t *j = ht_json(&r);
    assert_int_equal(json_array_size(json_object_get(j, "cases")), 3);
    json_decref(j);

    /* the asynchronous result of the same request has the same bytes */
    char *id = submit(HT_SWEEP3);
    json_t *st = ht_wait_final(&D, id, 40);
    assert_non_null(st);
    char *async_doc = json_dumps(json_object_get(st, "result"), JSON_COMPACT);
    json_decref(st);
    json_t *a = json_loads(async_doc, 0, NULL), *b = json_loads(r.body, 0, NULL);
    assert_true(json_equal(a, b));
    json_decref(a);
    json_decref(b);
    free(async_doc);
    free(id);

#ifdef RI_CLI_PATH
    size_t n = 0;
    char *cli = run_cli(HT_SWEEP3, &n);
    assert_non_null(cli);
    assert_string_equal(cases_bytes(cli), cases_bytes(r.body));
    assert_string_equal(cli, r.body); /* the whole document, in fact */
    free(cli);
#else
    (void)cases_bytes;
    (void)run_cli;
#endif
    ht_resp_free(&r);
}

static void t_sync_limit(void **state)
{
    (void)state;
    ht_resp r;
    const char *nine = "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[40,50,60,70,80,90,100,110,"
                       "120]},\"output\":{\"history\":false}}";
    assert_int_equal(ht_post_json(&D, "/v1/predict", nine, &r), 0);
    assert_problem(&r, 422, NULL);
    assert_non_null(strstr(r.body, "/v1/predictions"));
    ht_resp_free(&r);
}

static void t_errors(void **state)
{
    (void)state;
    ht_resp r;
    char allow[64];
    assert_int_equal(ht_post_json(&D, "/v1/predictions", "{\n \"joint\": {,}\n}", &r), 0);
    assert_problem(&r, 400, NULL);
    json_t *j = ht_json(&r);
    assert_int_equal(json_integer_value(json_object_get(j, "line")), 2);
    assert_true(json_integer_value(json_object_get(j, "column")) > 0);
    json_decref(j);
    ht_resp_free(&r);

    assert_int_equal(ht_post_json(&D, "/v1/predictions",
                                  "{\"joint\":{\"type\":\"dipped\",\"gap_mm\":-7,"
                                  "\"height_difference_mm\":1,\"dip_depth_mm\":10,"
                                  "\"dip_length_m\":0.5},\"vehicle\":{\"speed_kmh\":80}}",
                                  &r),
                     0);
    assert_problem(&r, 422, "/joint/gap_mm");
    ht_resp_free(&r);

    const char *text[] = {"Content-Type: text/plain", NULL};
    assert_int_equal(
        ht_request(&D, "POST", "/v1/predictions", text, HT_FIG7, strlen(HT_FIG7), 0, &r), 0);
    assert_problem(&r, 415, NULL);
    ht_resp_free(&r);
    assert_int_equal(
        ht_request(&D, "POST", "/v1/predictions", NULL, HT_FIG7, strlen(HT_FIG7), 0, &r),
        0); /* curl's default form type */
    assert_problem(&r, 415, NULL);
    ht_resp_free(&r);

    assert_int_equal(ht_request(&D, "GET", "/nothing/here", NULL, NULL, 0, 0, &r), 0);
    assert_problem(&r, 404, NULL);
    ht_resp_free(&r);
    assert_int_equal(ht_request(&D, "GET", "/v1/predictions/0123456789abcdef0123456789abcdef",
                                NULL, NULL, 0, 0, &r),
                     0);
    assert_problem(&r, 404, NULL);
    ht_resp_free(&r);

    assert_int_equal(ht_request(&D, "GET", "/v1/predictions", NULL, NULL, 0, 0, &r), 0);
    assert_problem(&r, 405, NULL);
    assert_int_equal(ht_header(&r, "Allow", allow, sizeof allow), 0);
    assert_non_null(strstr(allow, "POST"));
    ht_resp_free(&r);
    assert_int_equal(ht_request(&D, "DELETE", "/healthz", NULL, NULL, 0, 0, &r), 0);
    assert_problem(&r, 405, NULL);
    assert_int_equal(ht_header(&r, "Allow", allow, sizeof allow), 0);
    assert_non_null(strstr(allow, "GET"));
    ht_resp_free(&r);

    char *id = submit(HT_FIG7);
    char path[160];
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=31", id);
    assert_int_equal(ht_request(&D, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_problem(&r, 422, NULL);
    ht_resp_free(&r);
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=abc", id);
    assert_int_equal(ht_request(&D, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_problem(&r, 422, NULL);
    ht_resp_free(&r);
    json_decref(ht_wait_final(&D, id, 40));
    free(id);
}

/* A body over --max-body-bytes (1 MiB) gets 413 however it is sent; the daemon stays up. */
static void t_too_large(void **state)
{
    (void)state;
    size_t n = (1u << 20) + 4096;
    char *big = malloc(n + 1);
    assert_non_null(big);
    memset(big, ' ', n);
    big[0] = '{';
    big[n - 1] = '}';
    big[n] = '\0';
    const char *h[] = {"Content-Type: application/json", NULL};
    const unsigned modes[] = {HT_NO_EXPECT, HT_EXPECT, HT_CHUNKED, HT_CHUNKED | HT_EXPECT};
    for (size_t m = 0; m < sizeof modes / sizeof modes[0]; m++) {
        ht_resp r;
        assert_int_equal(ht_request(&D, "POST", "/v1/predictions", h, big, n, modes[m], &r), 0);
        assert_problem(&r, 413, NULL);
        ht_resp_free(&r);
    }
    free(big);
    json_decref(get_json("/healthz", 200));
}

static void t_metrics(void **state)
{
    (void)state;
    json_decref(get_json("/healthz", 200));
    char *id = submit(HT_FIG7);
    json_decref(ht_wait_final(&D, id, 40));
    free(id);
    ht_resp r;
    char ct[128];
    assert_int_equal(ht_request(&D, "GET", "/metrics", NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    assert_int_equal(ht_header(&r, "Content-Type", ct, sizeof ct), 0);
    assert_int_equal(strncmp(ct, "text/plain; version=0.0.4", 25), 0);
    const char *want[] = {
        "railimpactd_http_requests_total{route=\"/healthz\",code=\"200\"} ",
        "railimpactd_http_requests_total{route=\"/v1/predictions\",code=\"202\"} ",
        "railimpactd_job_duration_seconds_bucket{le=\"+Inf\"} ",
        "railimpactd_job_duration_seconds_count ",
        "railimpactd_queue_depth ",
        "railimpactd_workers_busy ",
        "railimpactd_cases_computed_total ",
        "# TYPE railimpactd_job_duration_seconds histogram\n"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        if (!strstr(r.body, want[i])) {
            fail_msg("metrics lack %s", want[i]);
        }
    }
    const char *cases = strstr(r.body, "\nrailimpactd_cases_computed_total ");
    assert_non_null(cases);
    assert_true(strtol(cases + strlen("\nrailimpactd_cases_computed_total "), NULL, 10) >= 1);
    assert_int_equal(r.body[r.len - 1], '\n');
    ht_resp_free(&r);
}

/* The value of the /metrics sample that starts with name (labels included); -1 if absent. */
static long metric(const char *name)
{
    ht_resp r;
    long v = -1;
    assert_int_equal(ht_request(&D, "GET", "/metrics", NULL, NULL, 0, 0, &r), 0);
    char line[200];
    snprintf(line, sizeof line, "\n%s ", name);
    const char *p = r.body ? strstr(r.body, line) : NULL;
    if (p) {
        v = strtol(p + strlen(line), NULL, 10);
    }
    ht_resp_free(&r);
    return v;
}

/* A request bringing its own track parameters, repeated: fitted once (issue 10), as the
 * track_fit cache's counters in /metrics show: one miss for the first, a hit for the
 * second, and the same answer. */
static void t_custom_track_fitted_once(void **state)
{
    (void)state;
    static const char body[] =
        "{" HT_JOINT ",\"vehicle\":{\"speed_kmh\":80},\"track\":{\"pad\":"
        "{\"stiffness_n_per_m2\":4.321e8}},\"output\":{\"history\":false}}";
    static const char miss[] = "railimpactd_cache_misses_total{cache=\"track_fit\"}";
    static const char hit[] = "railimpactd_cache_hits_total{cache=\"track_fit\"}";
    const long m0 = metric(miss), h0 = metric(hit);
    assert_true(m0 >= 0 && h0 >= 0);
    ht_resp a, b;
    assert_int_equal(ht_post_json(&D, "/v1/predict", body, &a), 0);
    assert_int_equal(a.status, 200);
    assert_int_equal(metric(miss), m0 + 1);
    assert_int_equal(ht_post_json(&D, "/v1/predict", body, &b), 0);
    assert_int_equal(b.status, 200);
    assert_int_equal(metric(miss), m0 + 1); /* no refit */
    assert_int_equal(metric(hit), h0 + 1);
    assert_string_equal(a.body, b.body);
    ht_resp_free(&a);
    ht_resp_free(&b);
}

static void t_index_and_options(void **state)
{
    (void)state;
    ht_resp r; /* GET / (the dashboard, or the JSON index): test_http_dashboard.c */
    char allow[64];
    assert_int_equal(ht_request(&D, "OPTIONS", "/v1/predictions", NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 204);
    assert_int_equal(ht_header(&r, "Allow", allow, sizeof allow), 0);
    assert_non_null(strstr(allow, "POST"));
    ht_resp_free(&r);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_health),
        cmocka_unit_test(t_presets),
        cmocka_unit_test(t_presets_usable),
        cmocka_unit_test(t_openapi_contract),
        cmocka_unit_test(t_async_flow),
        cmocka_unit_test(t_sync_and_cli),
        cmocka_unit_test(t_sync_limit),
        cmocka_unit_test(t_errors),
        cmocka_unit_test(t_too_large),
        cmocka_unit_test(t_metrics),
        cmocka_unit_test(t_custom_track_fitted_once),
        cmocka_unit_test(t_index_and_options),
    };
    int rc = cmocka_run_group_tests(tests, setup, teardown);
    curl_global_cleanup();
    return rc;
}
