/* callback.c — completion callbacks: when a job that named {"callback": {"url": ...}}
 * ends, railimpactd POSTs the job's status document to that URL, signed, and retries for a
 * bounded time; every attempt is visible in the job's status document.
 *
 * Design.
 *  - Who may be called: --callback-allow lists URL prefixes (none by default: a job naming
 *    a callback is refused with 422 /callback/url). A URL must be http or https (libcurl's
 *    parser), at most MAX_URL bytes, and start with a prefix that ends at a boundary: the
 *    prefix ends in '/', or the URL continues with '/', '?', '#' or ends there (so the
 *    prefix http://a.example does not allow http://a.example.evil.net/). Compared byte for
 *    byte. Redirects are never followed, environment proxies are ignored.
 *  - What is sent: the status document of the job as GET answers it, without "result" and
 *    without "callback" (the receiver GETs the job for the result), with Content-Type
 *    application/json, X-Railimpact-Job: <id>, X-Railimpact-Attempt: <n> and
 *    X-Railimpact-Signature: sha256=<hex HMAC-SHA256(secret, body)> (OpenSSL). The body
 *    is the same bytes at every attempt; the secret comes from --callback-secret-file or
 *    RAILIMPACTD_CALLBACK_SECRET (never argv), and an allow-list without one is refused.
 *  - Threads: rid_callbacks_deliver (any thread: a worker finishing a job, an HTTP thread
 *    cancelling one) only appends to an incoming list under the mutex and wakes the
 *    delivery thread (curl_multi_wakeup). The delivery thread alone owns everything else:
 *    the deliveries waiting for their next attempt and the attempts in flight, at most
 *    MAX_ACTIVE at once on one curl multi handle (a slow receiver does not hold up the
 *    others). Nothing is ever delivered on an HTTP or worker thread.
 *  - Bounds: at most QUEUE_CAP deliveries held (incoming + waiting + in flight; beyond,
 *    the delivery is refused and the job's callback shows "failed" with the reason); each
 *    attempt at most --callback-timeout-s; a 2xx answer is delivered, anything else
 *    (status or transport error) is retried after --callback-backoff-s, doubling up to
 *    MAX_BACKOFF_S, and no attempt starts later than --callback-max-s after the job ended:
 *    the state is then "failed".
 *  - Status: the callback member {"url","state":"pending|delivering|delivered|failed",
 *    "attempts":[{"attempt","at","duration_s","http_status"|"error"}][,"error"]} is handed
 *    to the owner's sink at every change (the engine stores it with the job: a field of
 *    the job's Redis hash, so every replica shows the same attempts).
 *  - Shutdown (SIGTERM): after the engine drained, rid_callbacks_stop gives every held
 *    delivery one last attempt at once (no more retries), bounded by its grace time; what
 *    is still in flight or not started then is abandoned and shown "failed" ("railimpactd
 *    stopped before the callback was delivered"). Lost: the retries those deliveries would
 *    still have had; nothing resumes them after a restart (the memory engine loses the jobs
 *    anyway; with Redis the job's hash keeps the failed state).
 *  - Taken over (Redis engine): a replica that dies (kill -9, OOM) while it holds a delivery
 *    cannot finish it; another replica takes it over (engine_redis.c's callback leases) and
 *    hands it to its own rid_callbacks_resume with the member as last stored: the attempts
 *    continue from those recorded (numbers, backoff), bounded by --callback-max-s from the
 *    job's end. Delivery is at least once: an attempt in flight when its replica died may
 *    have reached the receiver (X-Railimpact-Attempt tells them apart). */
#include "callback.h"

#include <curl/curl.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define QUEUE_CAP 4096
#define MAX_ACTIVE 16
#define MAX_URL 2048
#define MAX_BACKOFF_S 300.0
#define SIG_HEADER "X-Railimpact-Signature: sha256="

typedef struct delivery delivery;
struct delivery {
    delivery *next;
    char *url;
    char *body; /* owned */
    size_t len;
    char id[72];
    char sig[sizeof SIG_HEADER + 2 * (size_t)EVP_MAX_MD_SIZE];
    rid_callback_sink sink;
    void *ctx;
    void (*release)(void *ctx);
    json_t *attempts; /* array of attempt objects */
    double t_end;     /* monotonic: when it was queued (the job's end) */
    double next_at;   /* monotonic: the next attempt's start */
    double backoff;   /* the delay after the next failure */
    double t_start;   /* the attempt in flight: monotonic start */
    struct timespec wall_start;
    int last; /* shutdown: no retry after this attempt */
    CURL *easy;
    struct curl_slist *headers;
    char err[CURL_ERROR_SIZE];
};

struct rid_callbacks {
    char **allow;
    size_t n_allow;
    unsigned char *key;
    size_t key_len;
    double timeout_s, max_s, backoff_s;
    pthread_mutex_t mu;
    delivery *incoming; /* mu */
    size_t held;        /* mu: deliveries not yet finished */
    int stopping;       /* mu */
    double grace_end;   /* mu, once stopping */
    CURLM *multi;
    pthread_t thread;
    int started, joined;
    /* the delivery thread's own */
    delivery *waiting; /* for their next attempt */
    delivery *active;  /* attempts in flight */
    size_t n_active;
};

/* ---- the callback member ------------------------------------------------------------- */

static void problem(ri_api_problem *pb, const char *pointer, const char *fmt, const char *arg)
{
    memset(pb, 0, sizeof *pb);
    pb->status = 422;
    snprintf(pb->title, sizeof pb->title, "Invalid request");
    snprintf(pb->detail, sizeof pb->detail, fmt, arg);
    snprintf(pb->pointer, sizeof pb->pointer, "%s", pointer);
}

/* http or https with a host, per libcurl's own parser. */
static int http_url(const char *url)
{
    CURLU *u = curl_url();
    char *scheme = NULL, *host = NULL;
    int ok = u && curl_url_set(u, CURLUPART_URL, url, 0) == CURLUE_OK &&
             curl_url_get(u, CURLUPART_SCHEME, &scheme, 0) == CURLUE_OK &&
             curl_url_get(u, CURLUPART_HOST, &host, 0) == CURLUE_OK && host[0] &&
             (strcmp(scheme, "http") == 0 || strcmp(scheme, "https") == 0);
    curl_free(scheme);
    curl_free(host);
    curl_url_cleanup(u);
    return ok;
}

static int under_prefix(const char *url, const char *p)
{
    size_t n = strlen(p);
    if (n == 0 || strncmp(url, p, n) != 0) {
        return 0;
    }
    char nx = url[n];
    return p[n - 1] == '/' || nx == '\0' || nx == '/' || nx == '?' || nx == '#';
}

static char *state_json(const char *url, const char *state, json_t *attempts, const char *error,
                        size_t *len)
{
    json_t *o = json_pack("{s:s, s:s, s:O}", "url", url, "state", state, "attempts", attempts);
    if (o && error) {
        json_object_set_new(o, "error", json_string(error));
    }
    char *s =
        o ? json_dumps(o, JSON_COMPACT | JSON_ENSURE_ASCII | JSON_REAL_PRECISION(6)) : NULL;
    json_decref(o);
    *len = s ? strlen(s) : 0;
    return s;
}

int rid_callback_url(const rid_callbacks *cbs, const char *url, const char *pointer,
                     char **state, ri_api_problem *pb)
{
    *state = NULL;
    if (!cbs || cbs->n_allow == 0) {
        problem(pb, pointer, "%s",
                "this server sends no callbacks: it allows no destination (--callback-allow)");
        return -1;
    }
    if (strlen(url) > MAX_URL || !http_url(url)) {
        problem(pb, pointer, "'%.200s' is not an http or https URL of at most 2048 bytes", url);
        return -1;
    }
    int ok = 0;
    for (size_t i = 0; i < cbs->n_allow && !ok; i++) {
        ok = under_prefix(url, cbs->allow[i]);
    }
    if (!ok) {
        problem(pb, pointer,
                "'%.200s' is not under a destination this server allows (--callback-allow)",
                url);
        return -1;
    }
    json_t *none = json_array();
    size_t len;
    *state = none ? state_json(url, "pending", none, NULL, &len) : NULL;
    json_decref(none);
    if (!*state) {
        problem(pb, pointer, "%s", "out of memory");
        pb->status = 500;
        return -1;
    }
    return 0;
}

int rid_callback_member_url(const json_t *member, const char **url, ri_api_problem *pb)
{
    *url = NULL;
    if (!json_is_object(member)) {
        problem(pb, "/callback", "%s", "callback must be an object {\"url\": \"https://...\"}");
        return -1;
    }
    const char *k;
    json_t *v;
    json_object_foreach((json_t *)member, k, v)
    {
        if (strcmp(k, "url") != 0) {
            char ptr[160];
            snprintf(ptr, sizeof ptr, "/callback/%.100s", k);
            problem(pb, ptr, "unknown member '%.100s' (callback takes only url)", k);
            return -1;
        }
    }
    const json_t *u = json_object_get(member, "url");
    if (!json_is_string(u)) {
        problem(pb, "/callback/url", "%s", "callback.url must be a string: an http(s) URL");
        return -1;
    }
    *url = json_string_value(u);
    return 0;
}

int rid_callback_member(const rid_callbacks *cbs, const json_t *member, char **state,
                        ri_api_problem *pb)
{
    const char *url;
    *state = NULL;
    return rid_callback_member_url(member, &url, pb) != 0
               ? -1
               : rid_callback_url(cbs, url, "/callback/url", state, pb);
}

void rid_callback_store(pthread_mutex_t *mu, char **slot, const char *state, size_t len)
{
    char *copy = malloc(len + 1);
    if (!copy) {
        return;
    }
    memcpy(copy, state, len);
    copy[len] = '\0';
    pthread_mutex_lock(mu);
    char *old = *slot;
    *slot = copy;
    pthread_mutex_unlock(mu);
    free(old);
}

/* ---- deliveries ------------------------------------------------------------------------ */

static void notify(delivery *d, const char *state, const char *error)
{
    size_t len;
    char *s = state_json(d->url, state, d->attempts, error, &len);
    if (s && d->sink) {
        d->sink(d->ctx, s, len);
    }
    free(s);
}

static void delivery_free(delivery *d)
{
    if (d->release) {
        d->release(d->ctx);
    }
    curl_slist_free_all(d->headers);
    json_decref(d->attempts);
    free(d->url);
    free(d->body);
    free(d);
}

/* The delivery is over (delivered or given up): tells the sink, frees it. */
static void finish(rid_callbacks *c, delivery *d, const char *state, const char *error)
{
    notify(d, state, error);
    delivery_free(d);
    pthread_mutex_lock(&c->mu);
    c->held--;
    pthread_mutex_unlock(&c->mu);
}

static void sign(const rid_callbacks *c, delivery *d)
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    HMAC(EVP_sha256(), c->key, (int)c->key_len, (const unsigned char *)d->body, d->len, md, &n);
    size_t k = (size_t)snprintf(d->sig, sizeof d->sig, "%s", SIG_HEADER);
    for (unsigned i = 0; i < n; i++) {
        k += (size_t)snprintf(d->sig + k, sizeof d->sig - k, "%02x", md[i]);
    }
}

/* The URL of a callback member, and its attempts so far (a new array: empty for a new
 * delivery, those of the replica that died for one taken over). */
static char *url_of_state(const char *state, json_t **attempts)
{
    json_t *o = state ? json_loads(state, 0, NULL) : NULL;
    const char *u = json_string_value(json_object_get(o, "url"));
    char *url = u ? strdup(u) : NULL;
    json_t *a = json_object_get(o, "attempts");
    *attempts = json_is_array(a) ? json_deep_copy(a) : json_array();
    json_decref(o);
    return url;
}

/* Appends d to the incoming list, its job ended ended_ago_s ago; NULL, or why it is
 * refused. A delivery that has attempts already (taken over) starts at once, and its next
 * retry waits as long as it would have after them. */
static const char *enqueue(rid_callbacks *c, delivery *d, double ended_ago_s)
{
    const char *why = NULL;
    sign(c, d);
    pthread_mutex_lock(&c->mu);
    if (c->stopping) {
        why = "railimpactd is stopping";
    } else if (c->held >= QUEUE_CAP) {
        why = "the callback delivery queue is full (4096 held)";
    } else {
        d->next_at = rid_now();
        d->t_end = d->next_at - (ended_ago_s > 0 ? ended_ago_s : 0);
        d->backoff = c->backoff_s;
        for (size_t k = json_array_size(d->attempts); k > 0 && d->backoff < MAX_BACKOFF_S;
             k--) {
            d->backoff = d->backoff * 2 > MAX_BACKOFF_S ? MAX_BACKOFF_S : d->backoff * 2;
        }
        d->next = c->incoming;
        c->incoming = d;
        c->held++;
    }
    pthread_mutex_unlock(&c->mu);
    return why;
}

int rid_callbacks_deliver(rid_callbacks *cbs, const char *state, const char *id, char *body,
                          size_t len, rid_callback_sink sink, void *ctx,
                          void (*release)(void *ctx))
{
    return rid_callbacks_resume(cbs, state, id, body, len, 0, sink, ctx, release);
}

int rid_callbacks_resume(rid_callbacks *cbs, const char *state, const char *id, char *body,
                         size_t len, double ended_ago_s, rid_callback_sink sink, void *ctx,
                         void (*release)(void *ctx))
{
    delivery *d = calloc(1, sizeof *d);
    if (!d) {
        free(body);
        if (release) {
            release(ctx);
        }
        return -1;
    }
    d->body = body;
    d->len = len;
    d->sink = sink;
    d->ctx = ctx;
    d->release = release;
    d->url = url_of_state(state, &d->attempts);
    snprintf(d->id, sizeof d->id, "%s", id);
    const char *why = NULL;
    if (!d->url || !d->attempts || !body) {
        why = "out of memory";
    } else if (!cbs || !cbs->started) {
        why = "this server sends no callbacks";
    } else {
        why = enqueue(cbs, d, ended_ago_s);
    }
    if (why) {
        notify(d, "failed", why);
        delivery_free(d);
        return -1;
    }
    curl_multi_wakeup(cbs->multi);
    return 0;
}

/* ---- the delivery thread ------------------------------------------------------------- */

/* libcurl's write callback type: the answer's body is not kept */
/* NOLINTNEXTLINE(readability-non-const-parameter) */
static size_t discard(char *p, size_t size, size_t n, void *ctx)
{
    (void)p;
    (void)ctx;
    return size * n;
}

static int start_attempt(rid_callbacks *c, delivery *d)
{
    char h[128];
    CURL *e = curl_easy_init();
    curl_slist_free_all(d->headers);
    d->headers = NULL;
    struct curl_slist *l = curl_slist_append(NULL, "Content-Type: application/json");
    l = l ? curl_slist_append(l, "Expect:") : NULL;
    snprintf(h, sizeof h, "X-Railimpact-Job: %s", d->id);
    l = l ? curl_slist_append(l, h) : NULL;
    snprintf(h, sizeof h, "X-Railimpact-Attempt: %zu", json_array_size(d->attempts) + 1);
    l = l ? curl_slist_append(l, h) : NULL;
    l = l ? curl_slist_append(l, d->sig) : NULL;
    if (!e || !l) {
        curl_easy_cleanup(e);
        curl_slist_free_all(l);
        return -1;
    }
    d->headers = l;
    d->err[0] = '\0';
    curl_easy_setopt(e, CURLOPT_URL, d->url);
    curl_easy_setopt(e, CURLOPT_POSTFIELDS, d->body);
    curl_easy_setopt(e, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)d->len);
    curl_easy_setopt(e, CURLOPT_HTTPHEADER, d->headers);
    curl_easy_setopt(e, CURLOPT_TIMEOUT_MS, (long)(c->timeout_s * 1000.0));
    curl_easy_setopt(e, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(e, CURLOPT_FOLLOWLOCATION, 0L);
    curl_easy_setopt(e, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(e, CURLOPT_PROXY, "");
    curl_easy_setopt(e, CURLOPT_USERAGENT, "railimpactd/" RI_VERSION);
    curl_easy_setopt(e, CURLOPT_ERRORBUFFER, d->err);
    curl_easy_setopt(e, CURLOPT_WRITEFUNCTION, discard);
    curl_easy_setopt(e, CURLOPT_PRIVATE, d);
    d->t_start = rid_now();
    clock_gettime(CLOCK_REALTIME, &d->wall_start);
    if (curl_multi_add_handle(c->multi, e) != CURLM_OK) {
        curl_easy_cleanup(e);
        return -1;
    }
    d->easy = e;
    d->next = c->active;
    c->active = d;
    c->n_active++;
    return 0;
}

/* {"attempt","at","duration_s","http_status"|"error"} of the attempt that just ended. */
static void record(delivery *d, long status, const char *error)
{
    char at[40];
    struct tm tm;
    gmtime_r(&d->wall_start.tv_sec, &tm);
    size_t k = strftime(at, sizeof at, "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(at + k, sizeof at - k, ".%03ldZ", d->wall_start.tv_nsec / 1000000);
    json_t *a = json_pack("{s:I, s:s, s:f}", "attempt",
                          (json_int_t)json_array_size(d->attempts) + 1, "at", at, "duration_s",
                          (double)(long)((rid_now() - d->t_start) * 1e3) * 1e-3);
    if (a && error) {
        json_object_set_new(a, "error", json_string(error));
    } else if (a) {
        json_object_set_new(a, "http_status", json_integer(status));
    }
    json_array_append_new(d->attempts, a);
}

/* After an attempt that was not a 2xx: another one later, or the end. */
static void retry_or_fail(rid_callbacks *c, delivery *d)
{
    double now = rid_now();
    if (d->last) {
        finish(c, d, "failed", "railimpactd stopped before the callback was delivered");
        return;
    }
    if (now + d->backoff > d->t_end + c->max_s) {
        char why[120];
        snprintf(why, sizeof why, "not delivered within --callback-max-s = %g s", c->max_s);
        finish(c, d, "failed", why);
        return;
    }
    d->next_at = now + d->backoff;
    d->backoff = d->backoff * 2 > MAX_BACKOFF_S ? MAX_BACKOFF_S : d->backoff * 2;
    notify(d, "delivering", NULL);
    d->next = c->waiting;
    c->waiting = d;
}

/* Takes d's attempt off the multi handle and the active list. */
static void detach(rid_callbacks *c, delivery *d)
{
    delivery **pp = &c->active;
    while (*pp && *pp != d) {
        pp = &(*pp)->next;
    }
    if (*pp) {
        *pp = d->next;
    }
    d->next = NULL;
    curl_multi_remove_handle(c->multi, d->easy);
    curl_easy_cleanup(d->easy);
    d->easy = NULL;
    c->n_active--;
}

static void end_attempt(rid_callbacks *c, delivery *d, CURLcode rc)
{
    long status = 0;
    curl_easy_getinfo(d->easy, CURLINFO_RESPONSE_CODE, &status);
    detach(c, d);
    if (rc != CURLE_OK) {
        record(d, 0, d->err[0] ? d->err : curl_easy_strerror(rc));
    } else {
        record(d, status, NULL);
    }
    if (rc == CURLE_OK && status >= 200 && status < 300) {
        finish(c, d, "delivered", NULL);
    } else {
        retry_or_fail(c, d);
    }
}

static void collect(rid_callbacks *c)
{
    CURLMsg *m;
    int left;
    while ((m = curl_multi_info_read(c->multi, &left)) != NULL) {
        if (m->msg == CURLMSG_DONE) {
            delivery *d = NULL;
            curl_easy_getinfo(m->easy_handle, CURLINFO_PRIVATE, (char **)&d);
            end_attempt(c, d, m->data.result);
        }
    }
}

/* Starts the attempts that are due (while fewer than MAX_ACTIVE are in flight). */
static void start_due(rid_callbacks *c, double now)
{
    delivery **pp = &c->waiting;
    while (*pp) {
        delivery *d = *pp;
        if (d->next_at <= now && c->n_active < MAX_ACTIVE) {
            *pp = d->next;
            d->next = NULL;
            if (d->attempts && json_array_size(d->attempts) == 0) {
                notify(d, "delivering", NULL);
            }
            if (start_attempt(c, d) != 0) {
                finish(c, d, "failed", "out of memory");
            }
            continue;
        }
        pp = &d->next;
    }
}

/* When the next waiting attempt is due (at most a second from now). */
static double next_due(const rid_callbacks *c)
{
    double next = rid_now() + 1.0;
    for (const delivery *d = c->waiting; d; d = d->next) {
        next = d->next_at < next ? d->next_at : next;
    }
    return next;
}

/* Takes the incoming deliveries; once stopping, every held one is due now, for the last
 * time. Returns whether the thread is stopping (and *grace_end). */
static int take_incoming(rid_callbacks *c, double *grace_end)
{
    pthread_mutex_lock(&c->mu);
    delivery *in = c->incoming;
    c->incoming = NULL;
    int stopping = c->stopping;
    *grace_end = c->grace_end;
    pthread_mutex_unlock(&c->mu);
    while (in) {
        delivery *nx = in->next;
        in->next = c->waiting;
        c->waiting = in;
        in = nx;
    }
    if (stopping) {
        for (delivery *d = c->waiting; d; d = d->next) {
            d->last = 1;
            d->next_at = 0;
        }
        for (delivery *d = c->active; d; d = d->next) {
            d->last = 1;
        }
    }
    return stopping;
}

/* The grace time is over: what is in flight or still waiting is given up. */
static void abandon_all(rid_callbacks *c)
{
    static const char why[] = "railimpactd stopped before the callback was delivered";
    while (c->active) {
        delivery *d = c->active;
        detach(c, d);
        record(d, 0, "abandoned at shutdown");
        finish(c, d, "failed", why);
    }
    while (c->waiting) {
        delivery *d = c->waiting;
        c->waiting = d->next;
        finish(c, d, "failed", why);
    }
}

static void *delivery_main(void *arg)
{
    rid_callbacks *c = arg;
    for (;;) {
        double grace_end = 0;
        int stopping = take_incoming(c, &grace_end);
        double now = rid_now();
        if (stopping && ((!c->waiting && c->n_active == 0) || now >= grace_end)) {
            abandon_all(c);
            break;
        }
        start_due(c, now);
        int running = 0;
        curl_multi_perform(c->multi, &running);
        collect(c);
        double next = next_due(c);
        if (stopping && next > grace_end) {
            next = grace_end;
        }
        double wait_ms = (next - rid_now()) * 1e3;
        int ms = wait_ms < 1 ? 1 : (wait_ms > 1000 ? 1000 : (int)wait_ms);
        if (c->n_active > 0 || ms > 1) {
            curl_multi_poll(c->multi, NULL, 0, ms, NULL);
        }
    }
    return NULL;
}

/* ---- lifetime ------------------------------------------------------------------------- */

rid_callbacks *rid_callbacks_new(const rid_callbacks_config *cfg, char *err, size_t err_cap)
{
    if (cfg->n_allow > 0 && (!cfg->secret || !cfg->secret[0])) {
        snprintf(err, err_cap,
                 "--callback-allow needs a signing secret: --callback-secret-file FILE or "
                 "RAILIMPACTD_CALLBACK_SECRET");
        return NULL;
    }
    rid_callbacks *c = calloc(1, sizeof *c);
    if (!c || curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) {
        free(c);
        snprintf(err, err_cap, "cannot initialise libcurl");
        return NULL;
    }
    pthread_mutex_init(&c->mu, NULL);
    c->timeout_s = cfg->timeout_s;
    c->max_s = cfg->max_s;
    c->backoff_s = cfg->backoff_s;
    c->allow = calloc(cfg->n_allow ? cfg->n_allow : 1, sizeof *c->allow);
    int ok = c->allow != NULL;
    for (size_t i = 0; ok && i < cfg->n_allow; i++) {
        ok = (c->allow[i] = strdup(cfg->allow[i])) != NULL;
        c->n_allow += ok ? 1 : 0;
    }
    if (ok && cfg->n_allow > 0) {
        c->key_len = strlen(cfg->secret);
        c->key = (unsigned char *)strdup(cfg->secret);
        c->multi = c->key ? curl_multi_init() : NULL;
        ok = c->multi && pthread_create(&c->thread, NULL, delivery_main, c) == 0;
        c->started = ok;
    }
    if (!ok) {
        snprintf(err, err_cap, "cannot start the callback delivery thread");
        rid_callbacks_free(&c);
    }
    return c;
}

void rid_callbacks_stop(rid_callbacks *cbs, double grace_s)
{
    rid_callbacks *c = cbs;
    if (!c || !c->started || c->joined) {
        return;
    }
    pthread_mutex_lock(&c->mu);
    c->stopping = 1;
    c->grace_end = rid_now() + grace_s;
    pthread_mutex_unlock(&c->mu);
    curl_multi_wakeup(c->multi);
    pthread_join(c->thread, NULL);
    c->joined = 1;
}

void rid_callbacks_free(rid_callbacks **cbs)
{
    rid_callbacks *c = *cbs;
    if (!c) {
        return;
    }
    rid_callbacks_stop(c, 0);
    if (c->multi) {
        curl_multi_cleanup(c->multi);
    }
    for (size_t i = 0; c->allow && i < c->n_allow; i++) {
        free(c->allow[i]);
    }
    free(c->allow);
    if (c->key) {
        memset(c->key, 0, c->key_len);
        free(c->key);
    }
    pthread_mutex_destroy(&c->mu);
    curl_global_cleanup();
    free(c);
    *cbs = NULL;
}

/* ---- jobs of the engine ----------------------------------------------------------------- */

static void job_sink(void *ctx, const char *state, size_t len)
{
    rid_job *j = ctx;
    rid_engine_set_callback(j->engine, j, state, len);
}

static void job_release(void *ctx)
{
    rid_job *j = ctx;
    rid_job_unref(&j);
}

void rid_callbacks_job_final(void *cbs, rid_job *j, const rid_job_view *v)
{
    size_t len = 0;
    int open = 0;
    char *body = v->doc ? strdup(v->doc) : rid_job_status_doc(j, v, RID_DOC_ERROR, &len, &open);
    len = v->doc && body ? strlen(body) : len;
    rid_callbacks_resume(cbs, v->callback, rid_job_id(j), body, len, v->ended_ago_s, job_sink,
                         rid_job_ref(j), job_release);
}
