/* bench_load.c — load generator for a running railimpactd (libcurl multi, keep-alive).
 *
 *   bench_load [--url http://127.0.0.1:8080] [--duration 10] [--concurrency 16]
 *              [--rate 0] [--scenario all|fig7|fig7-history|sweep19] [--token T] [--pid P]
 *
 * Scenarios: fig7 = POST /v1/predict, the Fig. 7 joint at 80 km/h without history;
 * fig7-history = the same with the 20 kHz history; sweep19 = POST /v1/predictions with 19
 * speeds (40-220 km/h), then GET ?wait_s=30 until done (latency = whole job);
 * mix = the soak's traffic, request by request in a fixed cycle of ten: six fig7, two
 * 4-speed jobs (polled until done), one malformed JSON body (must be 400) and one
 * invalid field (must be 422). An error is any other answer or a transport failure; a
 * lost job is one that was accepted (202) and did not end "done". Not part of "all".
 * --rate 0 is closed loop (as fast as `concurrency` clients go: throughput); --rate R
 * sends R requests/s on a fixed schedule (open loop; latency is measured from the
 * scheduled time, so a stalled server is not hidden). --pid P prints the daemon's VmRSS
 * every 10 s and at the end (memory should stay flat). Prints throughput and latency
 * percentiles per scenario. Not run by CI (the targets are for 2 cores; docs/server.md).
 *
 * --client raw (fig7, fig7-history; an http://IPv4:PORT url): instead of libcurl, one
 * epoll loop over `concurrency` keep-alive sockets that writes the request bytes and reads
 * the answer by its Content-Length, and sleeps exactly until the next scheduled send
 * (epoll_pwait2). On a 2-core machine where the client shares the cores with the daemon,
 * libcurl's ~0.1 ms of CPU per request (and its 1 ms poll granularity) is part of what an
 * open-loop run measures; this client costs a few microseconds per request. */
#define _GNU_SOURCE /* epoll_pwait2 */
#include <arpa/inet.h>
#include <curl/curl.h>
#include <errno.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "../common/ri_growbuf.h"

#define JOINT                                                                                  \
    "\"joint\":{\"type\":\"dipped\",\"gap_mm\":7,\"height_difference_mm\":1,"                  \
    "\"dip_depth_mm\":10,\"dip_length_m\":0.5}"

typedef struct scenario {
    const char *name, *path, *body;
    int job;     /* 1: asynchronous job, poll until done */
    long expect; /* the answer that counts as success (200 when 0; a job: 202 then done) */
} scenario;

static const scenario scenarios[] = {
    {"fig7", "/v1/predict",
     "{" JOINT ",\"vehicle\":{\"speed_kmh\":80},\"output\":{\"history\":false}}", 0, 0},
    {"fig7-history", "/v1/predict",
     "{" JOINT ",\"vehicle\":{\"speed_kmh\":80},\"output\":{\"history\":true}}", 0, 0},
    {"sweep19", "/v1/predictions",
     "{" JOINT ",\"vehicle\":{\"speeds_kmh\":[40,50,60,70,80,90,100,110,120,130,140,150,160,"
     "170,180,190,200,210,220]},\"output\":{\"history\":false}}",
     1, 0},
};

/* The cycle of the "mix" scenario. */
static const scenario mix_fig7 = {
    "fig7", "/v1/predict",
    "{" JOINT ",\"vehicle\":{\"speed_kmh\":80},\"output\":{\"history\":false}}", 0, 0};
static const scenario mix_job = {
    "job4", "/v1/predictions",
    "{" JOINT ",\"vehicle\":{\"speeds_kmh\":[60,90,120,150]},\"output\":{\"history\":false}}",
    1, 0};
static const scenario mix_bad_json = {"bad-json", "/v1/predict", "{\"joint\":", 0, 400};
static const scenario mix_bad_field = {
    "bad-field", "/v1/predict",
    "{\"joint\":{\"type\":\"dipped\",\"gap_mm\":-7,\"height_difference_mm\":1,"
    "\"dip_depth_mm\":10,\"dip_length_m\":0.5},\"vehicle\":{\"speed_kmh\":80}}",
    0, 422};
static const scenario *const mix_cycle[10] = {&mix_fig7,      &mix_fig7, &mix_job, &mix_fig7,
                                              &mix_bad_json,  &mix_fig7, &mix_job, &mix_fig7,
                                              &mix_bad_field, &mix_fig7};
static const scenario mix = {"mix", NULL, NULL, 0, 0};

typedef struct opts {
    const char *url, *which, *token;
    double duration, rate;
    int concurrency;
    long pid;
    int raw; /* --client raw */
} opts;

typedef struct slot {
    CURL *e;
    struct curl_slist *hdr;
    char *buf;
    size_t len, cap;
    double t0;
    int busy, phase;    /* phase 1: polling a job */
    const scenario *sc; /* of the request in flight (mix: one of mix_cycle) */
    char url[256];
} slot;

typedef struct stats {
    double *lat;
    size_t n, cap;
    size_t errors;
    size_t jobs_accepted, jobs_done;
    size_t by_code[6]; /* errors: transport failure, 2xx, 3xx, 4xx, 5xx other than 503, 503 */
} stats;

static void error(stats *st, long code)
{
    st->errors++;
    st->by_code[code == 503 ? 5 : (code >= 200 && code < 600 ? code / 100 - 1 : 0)]++;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static size_t on_data(char *p, size_t sz, size_t nm, void *ud)
{
    slot *s = ud;
    return ri_growbuf_append(&s->buf, &s->len, &s->cap, p, sz * nm);
}

static void record(stats *st, double v)
{
    if (st->n == st->cap) {
        st->cap = st->cap ? 2 * st->cap : 4096;
        st->lat = realloc(st->lat, st->cap * sizeof *st->lat);
    }
    st->lat[st->n++] = v;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double pct(const stats *st, double p)
{
    if (st->n == 0) {
        return 0;
    }
    size_t k = (size_t)(p / 100.0 * (double)(st->n - 1) + 0.5);
    return st->lat[k];
}

static long rss_kb(long pid)
{
    char path[64], line[256];
    long kb = -1;
    snprintf(path, sizeof path, "/proc/%ld/status", pid);
    FILE *f = fopen(path, "r");
    while (f && fgets(line, sizeof line, f)) {
        if (strncmp(line, "VmRSS:", 6) == 0) {
            kb = strtol(line + 6, NULL, 10);
        }
    }
    if (f) {
        fclose(f);
    }
    return kb;
}

static void start(CURLM *m, slot *s, const opts *o, const scenario *sc, const char *path,
                  int post)
{
    s->len = 0;
    snprintf(s->url, sizeof s->url, "%s%s", o->url, path);
    curl_easy_setopt(s->e, CURLOPT_URL, s->url);
    curl_easy_setopt(s->e, CURLOPT_HTTPGET, 1L);
    if (post) {
        curl_easy_setopt(s->e, CURLOPT_POSTFIELDS, sc->body);
        curl_easy_setopt(s->e, CURLOPT_POSTFIELDSIZE, (long)strlen(sc->body));
    }
    curl_multi_add_handle(m, s->e);
    s->busy = 1;
}

/* A response arrived: returns 1 when the logical request is complete. */
static int finish(CURLM *m, slot *s, const opts *o, stats *st, long code)
{
    const scenario *sc = s->sc;
    curl_multi_remove_handle(m, s->e);
    if (!sc->job) {
        if (code == (sc->expect ? sc->expect : 200)) {
            record(st, now_s() - s->t0);
        } else {
            error(st, code);
        }
        return 1;
    }
    if (s->phase == 1 && code == 200 && strstr(s->buf, "\"status\":\"done\"")) {
        record(st, now_s() - s->t0);
        st->jobs_done++;
        return 1;
    }
    if (s->phase == 0 && code == 202) {
        const char *p = strstr(s->buf, "\"id\":\"");
        char path[128];
        if (!p) {
            error(st, code);
            return 1;
        }
        st->jobs_accepted++;
        snprintf(path, sizeof path, "/v1/predictions/%.32s?wait_s=30", p + 6);
        s->phase = 1;
        start(m, s, o, sc, path, 0);
        return 0;
    }
    if (s->phase == 1 && code == 200 && !strstr(s->buf, "\"status\":\"failed\"") &&
        !strstr(s->buf, "\"status\":\"cancelled\"")) {
        start(m, s, o, sc, strstr(s->url, "/v1/"), 0); /* still running: wait again */
        return 0;
    }
    error(st, code);
    return 1;
}

static void run_raw(const opts *o, const scenario *sc);

/* Prints a scenario's line: throughput, latency percentiles, errors, RSS (rss0 >= 0). */
static void report(const opts *o, const scenario *sc, stats *st, double wall, size_t late,
                   long rss0)
{
    if (st->n) {
        qsort(st->lat, st->n, sizeof *st->lat, cmp);
    }
    printf("%-13s %s conc=%d rate=%s%.0f%s: %zu ok, %zu errors in %.1f s = %.1f /s; latency "
           "ms p50 %.2f p90 %.2f p99 %.2f max %.2f",
           sc->name, sc->job ? "jobs" : "requests", o->concurrency, o->rate > 0 ? "" : "max ",
           o->rate, o->raw ? " raw" : "", st->n, st->errors, wall, (double)st->n / wall,
           1e3 * pct(st, 50), 1e3 * pct(st, 90), 1e3 * pct(st, 99), 1e3 * pct(st, 100));
    if (st->errors) {
        printf("; errors: %zu transport, %zu 2xx, %zu 3xx, %zu 4xx, %zu 5xx, %zu 503",
               st->by_code[0], st->by_code[1], st->by_code[2], st->by_code[3], st->by_code[4],
               st->by_code[5]);
    }
    if (st->jobs_accepted) {
        printf("; jobs accepted %zu, done %zu, lost %zu", st->jobs_accepted, st->jobs_done,
               st->jobs_accepted - st->jobs_done);
    }
    if (late) {
        printf(" (client fell behind the schedule)");
    }
    if (o->pid && rss0 >= 0) {
        printf("; rss %ld -> %ld kB", rss0, rss_kb(o->pid));
    }
    printf("\n");
    fflush(stdout);
}

static void run(const opts *o, const scenario *sc)
{
    if (o->raw && !sc->job) {
        run_raw(o, sc);
        return;
    }
    CURLM *m = curl_multi_init();
    slot *slots = calloc((size_t)o->concurrency, sizeof *slots);
    stats st = {0};
    char auth[300];
    snprintf(auth, sizeof auth, "Authorization: Bearer %s", o->token ? o->token : "");
    for (int i = 0; i < o->concurrency; i++) {
        slot *s = &slots[i];
        s->e = curl_easy_init();
        s->hdr = curl_slist_append(NULL, "Content-Type: application/json");
        s->hdr = curl_slist_append(s->hdr, "Expect:");
        if (o->token) {
            s->hdr = curl_slist_append(s->hdr, auth);
        }
        curl_easy_setopt(s->e, CURLOPT_HTTPHEADER, s->hdr);
        curl_easy_setopt(s->e, CURLOPT_WRITEFUNCTION, on_data);
        curl_easy_setopt(s->e, CURLOPT_WRITEDATA, s);
        curl_easy_setopt(s->e, CURLOPT_NOSIGNAL, 1L);
        curl_easy_setopt(s->e, CURLOPT_TIMEOUT, 120L);
        curl_easy_setopt(s->e, CURLOPT_NOPROXY, "*");
        curl_easy_setopt(s->e, CURLOPT_PRIVATE, s);
    }
    long rss0 = o->pid ? rss_kb(o->pid) : -1;
    double t_start = now_s(), t_end = t_start + o->duration, next = t_start,
           next_rss = t_start + 10;
    size_t in_flight = 0, late = 0, n_started = 0;
    for (;;) {
        double t = now_s();
        for (int i = 0; i < o->concurrency && t < t_end; i++) {
            slot *s = &slots[i];
            if (s->busy || (o->rate > 0 && next > t)) {
                continue;
            }
            s->t0 = o->rate > 0 ? next : t;
            if (o->rate > 0) {
                next += 1.0 / o->rate;
            }
            s->phase = 0;
            s->sc = sc == &mix ? mix_cycle[n_started % 10] : sc;
            n_started++;
            start(m, s, o, s->sc, s->sc->path, 1);
            in_flight++;
        }
        if (o->rate > 0 && next < t - 1.0) {
            late++; /* the client itself cannot keep up */
        }
        if (t >= t_end && in_flight == 0) {
            break;
        }
        int still;
        curl_multi_perform(m, &still);
        CURLMsg *msg;
        int left;
        while ((msg = curl_multi_info_read(m, &left))) {
            if (msg->msg != CURLMSG_DONE) {
                continue;
            }
            slot *s;
            long code = 0;
            curl_easy_getinfo(msg->easy_handle, CURLINFO_PRIVATE, (char **)&s);
            curl_easy_getinfo(msg->easy_handle, CURLINFO_RESPONSE_CODE, &code);
            if (msg->data.result != CURLE_OK) {
                code = 0;
            }
            if (finish(m, s, o, &st, code)) {
                s->busy = 0;
                in_flight--;
            }
        }
        curl_multi_poll(m, NULL, 0, 1, NULL);
        if (o->pid && now_s() > next_rss) {
            printf("  %-13s t=%4.0f s  rss=%ld kB\n", sc->name, now_s() - t_start,
                   rss_kb(o->pid));
            next_rss += 10;
        }
    }
    report(o, sc, &st, now_s() - t_start, late, rss0);
    for (int i = 0; i < o->concurrency; i++) {
        curl_easy_cleanup(slots[i].e);
        curl_slist_free_all(slots[i].hdr);
        free(slots[i].buf);
    }
    free(slots);
    free(st.lat);
    curl_multi_cleanup(m);
}

/* ---- --client raw --------------------------------------------------------------------- */

typedef struct rconn {
    int fd, busy;
    double t0;
    char head[4096]; /* the answer's header block, until its end is seen */
    size_t hlen, body_left;
    int have_head;
    long code;
} rconn;

/* The answer's status and Content-Length once its header block is complete: 1, 0 (more
 * bytes needed) or -1 (no Content-Length: not supported here). */
static int raw_head(rconn *c)
{
    char *end = memmem(c->head, c->hlen, "\r\n\r\n", 4);
    if (!end) {
        return c->hlen >= sizeof c->head - 1 ? -1 : 0;
    }
    *end = '\0';
    c->code = strtol(c->head + 9, NULL, 10); /* "HTTP/1.1 200" */
    const char *cl = strcasestr(c->head, "\r\nContent-Length:");
    if (!cl) {
        return -1;
    }
    size_t have = c->hlen - (size_t)(end + 4 - c->head);
    size_t total = strtoul(cl + 17, NULL, 10);
    c->body_left = total > have ? total - have : 0;
    c->have_head = 1;
    return 1;
}

static int raw_connect(const struct sockaddr_in *a, int ep, rconn *c)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0), one = 1;
    if (fd < 0 || connect(fd, (const struct sockaddr *)a, sizeof *a) != 0) {
        if (fd >= 0) {
            close(fd);
        }
        return -1;
    }
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    struct epoll_event ev = {.events = EPOLLIN, .data.ptr = c};
    epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev);
    c->fd = fd;
    return 0;
}

/* Reads what c's socket has; returns 1 when its answer is complete, -1 on a failure. */
static int raw_read(rconn *c)
{
    char buf[65536];
    for (;;) {
        ssize_t n = recv(c->fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            return 0;
        }
        if (n <= 0) {
            return -1;
        }
        size_t k = (size_t)n;
        if (!c->have_head) {
            size_t take = k < sizeof c->head - 1 - c->hlen ? k : sizeof c->head - 1 - c->hlen;
            memcpy(c->head + c->hlen, buf, take);
            c->hlen += take;
            int h = raw_head(c);
            if (h < 0) {
                return -1;
            }
            if (h == 0) {
                continue;
            }
            k -= take; /* the bytes of this read beyond the copied ones are body */
        }
        c->body_left -= k < c->body_left ? k : c->body_left;
        if (c->body_left == 0) {
            return 1;
        }
    }
}

static void run_raw(const opts *o, const scenario *sc)
{
    struct sockaddr_in a = {.sin_family = AF_INET};
    char host[64] = "";
    const char *colon = strncmp(o->url, "http://", 7) == 0 ? strchr(o->url + 7, ':') : NULL;
    size_t hl = colon ? (size_t)(colon - o->url - 7) : 0;
    char *end = NULL;
    unsigned long port = colon ? strtoul(colon + 1, &end, 10) : 0;
    if (hl >= sizeof host) {
        hl = 0;
    }
    if (colon) {
        memcpy(host, o->url + 7, hl);
    }
    host[hl] = '\0';
    if (!colon || !end || (*end && *end != '/') || port == 0 || port > 65535 ||
        inet_pton(AF_INET, host, &a.sin_addr) != 1) {
        printf("bench_load: --client raw needs an http://IPv4:PORT url\n");
        return;
    }
    a.sin_port = htons((uint16_t)port);
    char req[2048], auth[300] = "";
    if (o->token) {
        snprintf(auth, sizeof auth, "Authorization: Bearer %s\r\n", o->token);
    }
    int rl = snprintf(req, sizeof req,
                      "POST %s HTTP/1.1\r\nHost: %s\r\nContent-Type: application/json\r\n"
                      "%sContent-Length: %zu\r\n\r\n%s",
                      sc->path, host, auth, strlen(sc->body), sc->body);
    int ep = epoll_create1(0);
    rconn *cs = calloc((size_t)o->concurrency, sizeof *cs);
    stats st = {0};
    for (int i = 0; i < o->concurrency; i++) {
        cs[i].fd = -1;
    }
    double t_start = now_s(), t_end = t_start + o->duration, next = t_start;
    size_t in_flight = 0, late = 0;
    int next_conn = 0;
    for (;;) {
        double t = now_s();
        for (int k = 0; k < o->concurrency && t < t_end && (o->rate <= 0 || next <= t); k++) {
            rconn *c = &cs[next_conn];
            next_conn = (next_conn + 1) % o->concurrency;
            if (c->busy || (c->fd < 0 && raw_connect(&a, ep, c) != 0)) {
                continue;
            }
            c->t0 = o->rate > 0 ? next : t;
            next += o->rate > 0 ? 1.0 / o->rate : 0;
            c->busy = 1;
            c->hlen = 0;
            c->have_head = 0;
            if (send(c->fd, req, (size_t)rl, MSG_NOSIGNAL) != rl) {
                error(&st, 0);
                close(c->fd);
                c->fd = -1;
                c->busy = 0;
                continue;
            }
            in_flight++;
        }
        if (o->rate > 0 && next < t - 1.0) {
            late++;
        }
        if (t >= t_end && in_flight == 0) {
            break;
        }
        double wait = o->rate > 0 && t < t_end ? next - now_s() : 0.05;
        wait = wait < 0 ? 0 : (wait > 0.05 ? 0.05 : wait);
        struct timespec ts = {(time_t)wait, (long)((wait - (double)(time_t)wait) * 1e9)};
        struct epoll_event evs[64];
        int n = epoll_pwait2(ep, evs, 64, &ts, NULL);
        for (int i = 0; i < n; i++) {
            rconn *c = evs[i].data.ptr;
            int r = raw_read(c);
            if (r == 0) {
                continue;
            }
            if (r > 0 && c->code == (sc->expect ? sc->expect : 200)) {
                record(&st, now_s() - c->t0);
            } else {
                error(&st, r > 0 ? c->code : 0);
            }
            if (r < 0) {
                close(c->fd); /* the next request reconnects */
                c->fd = -1;
            }
            c->busy = 0;
            in_flight--;
        }
    }
    report(o, sc, &st, now_s() - t_start, late, -1);
    for (int i = 0; i < o->concurrency; i++) {
        if (cs[i].fd >= 0) {
            close(cs[i].fd);
        }
    }
    close(ep);
    free(cs);
    free(st.lat);
}

static int reachable(const char *url)
{
    char u[300];
    long code = 0;
    snprintf(u, sizeof u, "%s/healthz", url);
    CURL *e = curl_easy_init();
    curl_easy_setopt(e, CURLOPT_URL, u);
    curl_easy_setopt(e, CURLOPT_NOBODY, 1L);
    curl_easy_setopt(e, CURLOPT_TIMEOUT, 2L);
    curl_easy_setopt(e, CURLOPT_NOPROXY, "*");
    if (curl_easy_perform(e) == CURLE_OK) {
        curl_easy_getinfo(e, CURLINFO_RESPONSE_CODE, &code);
    }
    curl_easy_cleanup(e);
    return code == 200;
}

static int parse(opts *o, int argc, char **argv)
{
    *o = (opts){"http://127.0.0.1:8080", "all", NULL, 10, 0, 16, 0, 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !v) {
            printf(
                "usage: bench_load [--url U] [--duration S] [--concurrency N] [--rate R]\n"
                "                  [--scenario all|fig7|fig7-history|sweep19|mix] [--token T]"
                " [--pid P]\n                  [--client curl|raw]\n");
            return strcmp(a, "--help") ? -1 : 1;
        }
        i++;
        if (!strcmp(a, "--url")) {
            o->url = v;
        } else if (!strcmp(a, "--duration")) {
            o->duration = strtod(v, NULL);
        } else if (!strcmp(a, "--concurrency")) {
            o->concurrency = (int)strtol(v, NULL, 10);
        } else if (!strcmp(a, "--rate")) {
            o->rate = strtod(v, NULL);
        } else if (!strcmp(a, "--scenario")) {
            o->which = v;
        } else if (!strcmp(a, "--token")) {
            o->token = v;
        } else if (!strcmp(a, "--pid")) {
            o->pid = strtol(v, NULL, 10);
        } else if (!strcmp(a, "--client")) {
            o->raw = !strcmp(v, "raw");
        } else {
            return -1;
        }
    }
    return o->concurrency > 0 && o->duration > 0 ? 0 : -1;
}

int main(int argc, char **argv)
{
    opts o;
    int rc = parse(&o, argc, argv);
    if (rc != 0) {
        return rc > 0 ? 0 : 2;
    }
    curl_global_init(CURL_GLOBAL_DEFAULT);
    if (!reachable(o.url)) {
        printf("bench_load: no railimpactd answers at %s/healthz; start one (make run) and "
               "rerun, e.g. bench_load --duration 60 --pid $(pidof railimpactd)\n",
               o.url);
        curl_global_cleanup();
        return 0;
    }
    printf("bench_load against %s, %.0f s per scenario\n", o.url, o.duration);
    for (size_t i = 0; i < sizeof scenarios / sizeof scenarios[0]; i++) {
        if (!strcmp(o.which, "all") || !strcmp(o.which, scenarios[i].name)) {
            run(&o, &scenarios[i]);
        }
    }
    if (!strcmp(o.which, mix.name)) {
        run(&o, &mix);
    }
    curl_global_cleanup();
    return 0;
}
