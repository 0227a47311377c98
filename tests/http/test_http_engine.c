/* test_http_engine.c — the job engine behind its interface (server/src/engine.h) and the
 * memory it costs: the engine is chosen at start by --queue / RAILIMPACTD_QUEUE (unknown
 * or unavailable engines refused with a message and a non-zero exit); GETs of a finished
 * job share its result (RSS stays bounded under many unread GETs); CSV is rendered off the
 * HTTP threads (/healthz answers meanwhile); the largest response is bounded before
 * computing (--max-response-bytes); a result larger than --retain-bytes is kept until it
 * has been fetched; a synchronous single case goes ahead of queued asynchronous cases but
 * waits for a busy worker slot. Each test runs its own daemon on a loopback port. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <arpa/inet.h>
#include <cmocka.h>
#include <curl/curl.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "http_harness.h"
#include "http_requests.h"

/* Runs the daemon with one --queue value (or the environment variable when env != 0) on
 * port 0; returns its exit status and its stderr in out. It must exit by itself within
 * 20 s (else it is killed and -1 returned). */
extern char **environ;

static int run_refused(const char *queue, int env, char *out, size_t n)
{
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        dup2(fds[1], STDERR_FILENO);
        close(fds[0]);
        close(fds[1]);
        const char *argv[] = {RID_DAEMON_PATH,        "--listen", "127.0.0.1", "--port", "0",
                              env ? NULL : "--queue", queue,      NULL};
        char var[300];
        snprintf(var, sizeof var, "RAILIMPACTD_QUEUE=%s", queue);
        char *const envp[] = {var, NULL};
        execve(argv[0], (char *const *)argv, env ? envp : environ);
        _exit(127);
    }
    close(fds[1]);
    size_t k = 0;
    for (int i = 0; i < 200 && k + 1 < n; i++) { /* 20 s at most */
        struct pollfd p = {fds[0], POLLIN, 0};
        if (poll(&p, 1, 100) > 0) {
            ssize_t got = read(fds[0], out + k, n - 1 - k);
            if (got <= 0) {
                break;
            }
            k += (size_t)got;
        }
    }
    out[k] = '\0';
    close(fds[0]);
    int st = 0;
    for (int i = 0; i < 200; i++) {
        if (waitpid(pid, &st, WNOHANG) == pid) {
            return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
        }
        const struct timespec ts = {0, 100L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    return -1;
}

static void t_queue_refused(void **state)
{
    (void)state;
    char err[1024];
    int rc = run_refused("bogus://x", 0, err, sizeof err);
    assert_true(rc > 0); /* refused: exited by itself, non-zero */
    assert_non_null(strstr(err, "--queue bogus://x: unknown engine"));
    rc = run_refused("nonsense", 1, err, sizeof err);
    assert_true(rc > 0);
    assert_non_null(strstr(err, "unknown engine"));
    /* A malformed redis:// is refused: by the Redis engine (port out of range), or, in a
     * build without hiredis, because the engine is not there; never silently ignored. */
    rc = run_refused("redis://127.0.0.1:99999/0", 0, err, sizeof err);
    assert_true(rc > 0);
    assert_true(
        strstr(err, "Redis engine is not part of this build") ||
        strstr(err, "--queue redis://127.0.0.1:99999/0: expected redis://HOST:PORT[/DB]"));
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

/* 37 speeds with the 20 kHz history: a ~9 MB result. */
#define BIG_HISTORY                                                                            \
    "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[40,45,50,55,60,65,70,75,80,85,90,95,100,105,"  \
    "110,115,120,125,130,135,140,145,150,155,160,165,170,175,180,185,190,195,200,205,210,"     \
    "215,220]},\"output\":{\"history\":true}}"

/* The daemon's resident set, bytes (VmRSS of /proc/<pid>/status). */
static double rss_bytes(const ht_daemon *d)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)d->pid);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    double kb = -1;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "VmRSS:", 6) == 0) {
            kb = strtod(line + 6, NULL);
        }
    }
    fclose(f);
    assert_true(kb > 0);
    return kb * 1024.0;
}

static char *submit(const ht_daemon *d, const char *body)
{
    char *id = ht_submit(d, body);
    assert_non_null(id);
    return id;
}

/* Submits body and waits for the job to be done; returns its id (caller frees) and the
 * length of its status document in *len. */
static char *run_job(const ht_daemon *d, const char *body, size_t *len)
{
    char *id = submit(d, body);
    ht_resp r;
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=30", id);
    for (int k = 0; k < 20; k++) {
        assert_int_equal(ht_request(d, "GET", path, NULL, NULL, 0, 0, &r), 0);
        int done = r.status == 200 && strstr(r.body, "\"status\":\"done\"") != NULL;
        *len = r.len;
        ht_resp_free(&r);
        if (done) {
            return id;
        }
    }
    fail_msg("job %s did not finish", id);
    return NULL;
}

/* A raw request (method, path, JSON body or NULL) on a new loopback connection. */
static int raw_request(const ht_daemon *d, const char *method, const char *path,
                       const char *body)
{
    int fd = ht_connect(d, NULL, 30);
    assert_true(fd >= 0);
    char req[1024];
    size_t blen = body ? strlen(body) : 0;
    int n = snprintf(req, sizeof req,
                     "%s %s HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
                     "Content-Length: %zu\r\n\r\n%s",
                     method, path, blen, body ? body : "");
    assert_true(n > 0 && (size_t)n < sizeof req);
    assert_int_equal(send(fd, req, (size_t)n, 0), n);
    return fd;
}

/* A loopback connection that sends one request and never reads the answer. */
static int unread_get(const ht_daemon *d, const char *path)
{
    int fd = raw_request(d, "GET", path, NULL);
    int small = 4096;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    return fd;
}

#define N_UNREAD 30

/* 30 clients GET a ~9 MB result and do not read it: the daemon must not hold 30 copies
 * (before: each GET copied the whole result; 30 x 9 MB). */
static void t_unread_gets_share_result(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    size_t len = 0;
    char *id = run_job(&d, BIG_HISTORY, &len);
    assert_true(len > 5000000);
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    double before = rss_bytes(&d);
    int fds[N_UNREAD];
    for (int i = 0; i < N_UNREAD; i++) {
        fds[i] = unread_get(&d, path);
    }
    const struct timespec settle = {2, 0};
    nanosleep(&settle, NULL); /* every request is answered (and stuck in its socket) */
    double after = rss_bytes(&d);
    print_message("  result %zu bytes; RSS %.1f MB -> %.1f MB with %d unread GETs\n", len,
                  before / 1e6, after / 1e6, N_UNREAD);
    assert_true(after - before < 2.0 * (double)len);
    for (int i = 0; i < N_UNREAD; i++) {
        close(fds[i]);
    }
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* A request made on a thread of its own: a CSV GET (body NULL) or a JSON POST. */
typedef struct bg_client {
    const ht_daemon *d;
    const char *path, *body;
    long status;
    size_t len;
    int has_cases; /* the answer holds a computed case */
    char *bytes;   /* keep = 1: the answer's body (owned) */
    int keep;
} bg_client;

static void *bg_main(void *p)
{
    bg_client *c = p;
    const char *csv[] = {"Accept: text/csv", NULL};
    ht_resp r;
    if ((c->body ? ht_post_json(c->d, c->path, c->body, &r)
                 : ht_request(c->d, "GET", c->path, csv, NULL, 0, 0, &r)) == 0) {
        c->status = r.status;
        c->len = r.len;
        c->has_cases = r.body && strstr(r.body, "\"cases\":[{") != NULL;
        if (c->keep) {
            c->bytes = r.body;
            r.body = NULL;
        }
    }
    ht_resp_free(&r);
    return NULL;
}

/* Two CSV requests for a ~9 MB result (seconds of parsing and rendering) with a single
 * HTTP thread: /healthz still answers within a second each time. */
static void t_csv_off_http_threads(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", "--http-threads", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    size_t len = 0;
    char *id = run_job(&d, BIG_HISTORY, &len);
    char path[160];
    snprintf(path, sizeof path, "/v1/predictions/%s?table=history", id);
    bg_client c[2] = {{&d, path, NULL, 0, 0, 0, NULL, 0}, {&d, path, NULL, 0, 0, 0, NULL, 0}};
    pthread_t t[2];
    for (int i = 0; i < 2; i++) {
        assert_int_equal(pthread_create(&t[i], NULL, bg_main, &c[i]), 0);
    }
    const struct timespec gap = {0, 200L * 1000 * 1000};
    double worst = 0;
    for (int k = 0; k < 5; k++) {
        nanosleep(&gap, NULL);
        double t0 = ht_now();
        ht_resp r;
        assert_int_equal(ht_request(&d, "GET", "/healthz", NULL, NULL, 0, 0, &r), 0);
        assert_int_equal(r.status, 200);
        ht_resp_free(&r);
        double dt = ht_now() - t0;
        worst = dt > worst ? dt : worst;
    }
    for (int i = 0; i < 2; i++) {
        pthread_join(t[i], NULL);
        assert_int_equal(c[i].status, 200);
        assert_true(c[i].len > 1000000);
    }
    print_message("  /healthz during two CSV renders: worst %.3f s\n", worst);
    assert_true(worst < 1.0);
    ht_resp r; /* an unknown table is still a 404 naming the tables */
    snprintf(path, sizeof path, "/v1/predictions/%s?table=nope", id);
    const char *h[] = {"Accept: text/csv", NULL};
    assert_int_equal(ht_request(&d, "GET", path, h, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 404);
    assert_non_null(strstr(r.body, "history"));
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* --max-response-bytes: a request whose history could exceed it is refused before any
 * case is computed, with a 422 naming /output; asynchronous and synchronous alike. */
static void t_response_limit(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--max-response-bytes", "200000", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    const char *paths[] = {"/v1/predict", "/v1/predictions"};
    for (int i = 0; i < 2; i++) {
        ht_resp r;
        assert_int_equal(ht_post_json(&d, paths[i], HT_SWEEP3, &r), 0);
        assert_int_equal(r.status, 422);
        json_t *p = ht_json(&r);
        assert_string_equal(json_string_value(json_object_get(p, "field")), "/output");
        assert_non_null(strstr(json_string_value(json_object_get(p, "detail")),
                               "--max-response-bytes = 200000"));
        json_decref(p);
        ht_resp_free(&r);
    }
    ht_resp r; /* without the history it fits */
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &r), 0);
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    assert_int_equal(ht_request(&d, "GET", "/metrics", NULL, NULL, 0, 0, &r), 0);
    assert_non_null(strstr(r.body, "\nrailimpactd_cases_computed_total 1\n"));
    ht_resp_free(&r);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* A result larger than --retain-bytes: a client polling without wait_s sees it done with
 * its result (before: "running" then 404); once fetched it may go (404 soon after). */
static void t_large_result_kept_until_fetched(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", "--retain-bytes", "1000", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = submit(&d, HT_SWEEP3);
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    free(id);
    ht_resp r;
    long last = 0;
    int done = 0;
    for (int k = 0; k < 600 && !done; k++) { /* 60 s at most */
        assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
        last = r.status;
        done = r.status != 200 || strstr(r.body, "\"status\":\"done\"") != NULL;
        if (done && r.status == 200) {
            assert_true(r.len > 1000);
            assert_non_null(strstr(r.body, "\"result\":{\"model\""));
        }
        ht_resp_free(&r);
        const struct timespec tick = {0, 100L * 1000 * 1000};
        nanosleep(&tick, NULL);
    }
    assert_int_equal(last, 200);
    long after = 200;
    for (int k = 0; k < 50 && after == 200; k++) { /* fetched: evicted within 5 s */
        assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
        after = r.status;
        ht_resp_free(&r);
        const struct timespec tick = {0, 100L * 1000 * 1000};
        nanosleep(&tick, NULL);
    }
    assert_int_equal(after, 404);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* The value of one metric line ("name{labels}"), or -1. */
static double metric(const ht_daemon *d, const char *name)
{
    ht_resp r;
    assert_int_equal(ht_request(d, "GET", "/metrics", NULL, NULL, 0, 0, &r), 0);
    char key[160];
    snprintf(key, sizeof key, "\n%s ", name);
    const char *p = strstr(r.body, key);
    double v = p ? strtod(p + strlen(key), NULL) : -1;
    ht_resp_free(&r);
    return v;
}

/* Polls metric name until it reaches want (at most timeout_s); returns the last value. */
static double metric_reaches(const ht_daemon *d, const char *name, double want,
                             double timeout_s)
{
    double v = -1, end = ht_now() + timeout_s;
    while (ht_now() < end && (v = metric(d, name)) != want) {
        const struct timespec tick = {0, 50L * 1000 * 1000};
        nanosleep(&tick, NULL);
    }
    return v;
}

/* POST /v1/predict whose client leaves after 0.3 s: the job is cancelled, its remaining
 * cases are not computed (before: all 8 cases and the answer were produced for nobody). */
static void t_sync_cancelled_when_client_leaves(void **state)
{
    (void)state;
    ht_daemon d;
    /* HT_SLOW's 1000 slow cases (loss of contact at rtol 1e-10): the job cannot end within
     * the client's 0.3 s however fast the machine (8 walking-pace cases at rtol 1e-10 ended
     * first in a Release build; 40-180 km/h at the default rtol on an idle machine) */
    const char *args[] = {"--workers", "1", "--sync-max-cases", "1000", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    int fd = raw_request(&d, "POST", "/v1/predict", HT_SLOW);
    const struct timespec t = {0, 300L * 1000 * 1000};
    nanosleep(&t, NULL);
    close(fd);
    assert_true(
        metric_reaches(&d, "railimpactd_clients_gone_total{while=\"predict\"}", 1, 10) == 1);
    assert_true(metric_reaches(&d, "railimpactd_jobs_total{status=\"cancelled\"}", 1, 20) == 1);
    double cases = metric(&d, "railimpactd_cases_computed_total");
    print_message("  cases computed for the departed client: %.0f of 1000\n", cases);
    assert_true(cases < 1000);
    assert_int_equal(metric(&d, "railimpactd_waiting_requests"), 0);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* 20 cases slow by their request: a 5 m, 30 mm dip at walking pace and rtol 1e-10, each
 * ~74 000 steps (~0.4 s in a Release build, seconds under ASan). */
#define SLOW_CASES                                                                             \
    "{\"joint\":{\"type\":\"dipped\",\"gap_mm\":7,\"height_difference_mm\":1,"                 \
    "\"dip_depth_mm\":30,\"dip_length_m\":5},\"vehicle\":{\"speeds_kmh\":[0.70,0.71,0.72,0."   \
    "73,"                                                                                      \
    "0.74,0.75,0.76,0.77,0.78,0.79,0.80,0.81,0.82,0.83,0.84,0.85,0.86,0.87,0.88,0.89]},"       \
    "\"solver\":{\"rtol\":1e-10},\"output\":{\"history\":false}}"

/* "progress":{"done":N of a job's status document at path, and its status in st. */
static long job_done(const ht_daemon *d, const char *path, char *st, size_t n)
{
    ht_resp r;
    assert_int_equal(ht_request(d, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    json_t *j = ht_json(&r);
    snprintf(st, n, "%s", json_string_value(json_object_get(j, "status")));
    const long done =
        (long)json_integer_value(json_object_get(json_object_get(j, "progress"), "done"));
    json_decref(j);
    ht_resp_free(&r);
    return done;
}

/* A synchronous request goes ahead of the queued cases of asynchronous jobs (engine_memory.c,
 * enqueue), but only into a free worker slot (start_held), so at most --workers cases
 * compute at once: with the one worker on a case of a 20-case asynchronous job, a
 * synchronous single case is answered while that job still runs (before: only after its
 * last case, or its DELETE), and only after the case in progress when it came has ended. */
static void t_sync_ahead_of_queued_async_cases(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = ht_submit(&d, SLOW_CASES);
    assert_non_null(id);
    char path[96], st[32];
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_true(metric_reaches(&d, "railimpactd_workers_busy", 1, 30) == 1);
    const long d0 = job_done(&d, path, st, sizeof st); /* case d0 is computing */
    bg_client c = {&d, "/v1/predict", HT_FIG7, 0, 0, 0, NULL, 0};
    bg_main(&c);
    assert_int_equal(c.status, 200);
    assert_true(c.has_cases);
    const long d1 = job_done(&d, path, st, sizeof st);
    print_message("  sync answered with the async job at %ld (then %ld) of 20 cases, %s\n", d1,
                  d0, st);
    assert_string_equal(st, "running");   /* not behind its 19 queued cases */
    assert_true(d1 >= d0 + 1 && d1 < 20); /* after the case in progress, not beside it */
    assert_int_equal(metric(&d, "railimpactd_waiting_requests"), 0);
    ht_resp r;
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* One case of SLOW_CASES (~0.4 s in a Release build). */
#define SLOW_CASE                                                                              \
    "{\"joint\":{\"type\":\"dipped\",\"gap_mm\":7,\"height_difference_mm\":1,"                 \
    "\"dip_depth_mm\":30,\"dip_length_m\":5},\"vehicle\":{\"speed_kmh\":0.7},"                 \
    "\"solver\":{\"rtol\":1e-10},\"output\":{\"history\":false}}"

#define HELD "railimpactd_sync_single_cases_total{where=\""

/* A synchronous single case is parsed and computed on the HTTP thread that received it,
 * for at most --sync-inline-ms (here 5 ms; off by default): a case slow by its request is then
 * stopped and computed again by a worker, so with a single HTTP thread /metrics and /healthz
 * answer while it runs there; its answer is still the asynchronous job's result, byte for
 * byte. With --sync-inline-ms 0 it is computed whole where it was parsed (the parse pool). */
static void t_sync_slow_case_leaves_http_thread(void **state)
{
    (void)state;
    for (int inline_off = 0; inline_off < 2; inline_off++) {
        ht_daemon d;
        const char *args[] = {
            "--workers", "2", "--http-threads", "1", "--sync-inline-ms", inline_off ? "0" : "5",
            NULL};
        assert_int_equal(ht_start(&d, args), 0);
        bg_client c = {&d, "/v1/predict", SLOW_CASE, 0, 0, 0, NULL, 1};
        pthread_t t;
        assert_int_equal(pthread_create(&t, NULL, bg_main, &c), 0);
        if (!inline_off) {
            /* never, if the case kept the HTTP thread to its end */
            assert_true(metric_reaches(&d, HELD "moved\"}", 1, 60) == 1);
            assert_int_equal(metric(&d, "railimpactd_workers_busy"), 1); /* it runs there */
            ht_resp h;
            assert_int_equal(ht_request(&d, "GET", "/healthz", NULL, NULL, 0, 0, &h), 0);
            assert_int_equal(h.status, 200);
            ht_resp_free(&h);
        }
        pthread_join(t, NULL);
        assert_int_equal(c.status, 200);
        assert_true(c.has_cases);
        assert_int_equal(metric(&d, HELD "moved\"}"), inline_off ? 0 : 1);
        assert_int_equal(metric(&d, HELD "request_thread\"}"), inline_off ? 1 : 0);
        assert_int_equal(metric(&d, HELD "queued\"}"), 0);
        size_t len = 0;
        char *id = run_job(&d, SLOW_CASE, &len);
        char path[96];
        snprintf(path, sizeof path, "/v1/predictions/%s", id);
        ht_resp r;
        assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
        assert_non_null(strstr(r.body, c.bytes)); /* "result": the same bytes */
        ht_resp_free(&r);
        free(id);
        free(c.bytes);
        assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
    }
}

#define TRAJ_MISSES "railimpactd_cache_misses_total{cache=\"trajectory\"}"

/* Before it listens, the daemon computes the Fig. 7 example once in each workspace: its
 * joint's trajectory is in the cache before any request (one miss, one entry), so the
 * first Fig. 7 request finds it (a hit), and no case is counted for the warm-up. */
static void t_warm_before_listening(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    assert_int_equal(metric(&d, TRAJ_MISSES), 1);
    assert_int_equal(metric(&d, "railimpactd_cache_entries{cache=\"trajectory\"}"), 1);
    assert_int_equal(metric(&d, "railimpactd_cases_computed_total"), 0);
    const double h0 = metric(&d, "railimpactd_cache_hits_total{cache=\"trajectory\"}");
    ht_resp r;
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &r), 0);
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    assert_int_equal(metric(&d, TRAJ_MISSES), 1);
    assert_true(metric(&d, "railimpactd_cache_hits_total{cache=\"trajectory\"}") >= h0 + 1);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

/* --max-waiters 2: two long-polls wait; a third is answered at once with the status and
 * Retry-After, a synchronous request gets 503; waiters whose clients leave free their
 * slots. */
static void t_waiters_bounded(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--max-waiters", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    /* SLOW_CASES: ~8 s on the one worker in Release (HT_SLOW's 1000 cases have ended before
     * the third GET in a Release build since the time domain got faster) */
    char *id = submit(&d, SLOW_CASES);
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=20", id);
    int fds[2];
    for (int i = 0; i < 2; i++) {
        fds[i] = raw_request(&d, "GET", path, NULL);
    }
    assert_true(metric_reaches(&d, "railimpactd_waiting_requests", 2, 10) == 2);
    double t0 = ht_now();
    ht_resp r;
    assert_int_equal(ht_request(&d, "GET", path, NULL, NULL, 0, 0, &r), 0);
    assert_true(ht_now() - t0 < 5.0); /* not the 20 s of its wait */
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.body, "\"status\":\"running\""));
    char retry[16];
    assert_int_equal(ht_header(&r, "Retry-After", retry, sizeof retry), 0);
    ht_resp_free(&r);
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &r), 0);
    assert_int_equal(r.status, 503);
    assert_int_equal(ht_header(&r, "Retry-After", retry, sizeof retry), 0);
    assert_non_null(strstr(r.body, "--max-waiters"));
    ht_resp_free(&r);
    for (int i = 0; i < 2; i++) {
        close(fds[i]);
    }
    assert_true(metric_reaches(&d, "railimpactd_clients_gone_total{while=\"wait\"}", 2, 10) ==
                2);
    assert_true(metric_reaches(&d, "railimpactd_waiting_requests", 0, 10) == 0);
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &r), 0); /* slots are free */
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

typedef struct poller {
    const ht_daemon *d;
    const char *path;
    long status;
} poller;

static void *poll_main(void *p)
{
    poller *w = p;
    ht_resp r;
    w->status = ht_request(w->d, "GET", w->path, NULL, NULL, 0, 0, &r) == 0 ? r.status : 0;
    ht_resp_free(&r);
    return NULL;
}

#define N_POLLERS 60

/* Long-polls longer than the idle timeout (--connection-timeout-s 2, wait_s=3), 60 at a
 * time, three rounds: every one is answered when its wait ends (before: a few of them
 * were dropped without an answer, ~2 % here). */
static void t_wait_longer_than_idle_timeout(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--connection-timeout-s", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = submit(&d, HT_SLOW);
    char path[128];
    snprintf(path, sizeof path, "/v1/predictions/%s?wait_s=3", id);
    int answered = 0;
    for (int round = 0; round < 3; round++) {
        poller w[N_POLLERS];
        pthread_t t[N_POLLERS];
        for (int i = 0; i < N_POLLERS; i++) {
            w[i] = (poller){&d, path, 0};
            assert_int_equal(pthread_create(&t[i], NULL, poll_main, &w[i]), 0);
        }
        for (int i = 0; i < N_POLLERS; i++) {
            pthread_join(t[i], NULL);
            answered += w[i].status == 200;
        }
    }
    print_message("  wait_s=3 with a 2 s idle timeout: %d of %d answered\n", answered,
                  3 * N_POLLERS);
    assert_int_equal(answered, 3 * N_POLLERS);
    ht_resp r;
    snprintf(path, sizeof path, "/v1/predictions/%s", id);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_true(r.status == 202 || r.status == 409); /* running (or, on a fast machine, done) */
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_queue_refused),
        cmocka_unit_test(t_queue_memory),
        cmocka_unit_test(t_unread_gets_share_result),
        cmocka_unit_test(t_csv_off_http_threads),
        cmocka_unit_test(t_response_limit),
        cmocka_unit_test(t_large_result_kept_until_fetched),
        cmocka_unit_test(t_sync_cancelled_when_client_leaves),
        cmocka_unit_test(t_sync_ahead_of_queued_async_cases),
        cmocka_unit_test(t_sync_slow_case_leaves_http_thread),
        cmocka_unit_test(t_warm_before_listening),
        cmocka_unit_test(t_waiters_bounded),
        cmocka_unit_test(t_wait_longer_than_idle_timeout),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    curl_global_cleanup();
    return rc;
}
