/* http.c — libmicrohttpd daemon and the access handler's state machine.
 *
 * Threading: MHD runs an internal epoll thread pool (MHD_USE_AUTO_INTERNAL_THREAD with
 * MHD_OPTION_THREAD_POOL_SIZE); handlers never block, except for a bounded synchronous
 * single case (below). Bodies are parsed on the parse pool. Cases run on the job engine's
 * own workers, except that the embedded engine computes a synchronous single case where it
 * was parsed when a worker slot is idle: on the HTTP thread itself for a small body without
 * a sweep (routes.c predict_here: for at most --sync-inline-ms, then a worker computes it
 * again), else on its parse thread (the pool has --workers threads more for it). A request that
 * must wait for a job (POST /v1/predict, GET ...?wait_s=N) suspends its connection first and
 * then registers a waiter; the engine resumes it (MHD_resume_connection is callable from any
 * thread) when the job ends or the wait times out, and MHD calls the handler again to send the
 * answer. Suspending before registering means a resume can never precede its suspend.
 *
 * Per request (MHD calls the handler several times):
 *   1st call  classify the URL; for requests with a body, refuse early what can be
 *             refused from the headers (413 by Content-Length, 415, 401, 405, 503), so
 *             with Expect: 100-continue the body is never sent;
 *   body      append up to --max-body-bytes, then only count (413 at the end: chunked);
 *   final     dispatch (responses are queued here, keeping keep-alive connections open);
 *   resumed   answer a request whose wait ended. */
#include <arpa/inet.h>
#include <errno.h>
#include <limits.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "http_internal.h"

static unsigned method_of(const char *m)
{
    static const struct {
        const char *name;
        unsigned m;
    } t[] = {{"GET", RID_M_GET},
             {"HEAD", RID_M_HEAD},
             {"POST", RID_M_POST},
             {"DELETE", RID_M_DELETE},
             {"OPTIONS", RID_M_OPTIONS}};
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++) {
        if (strcmp(m, t[i].name) == 0) {
            return t[i].m;
        }
    }
    return RID_M_OTHER;
}

static int has_body(struct MHD_Connection *c)
{
    const char *cl =
        MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
    const char *te =
        MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_TRANSFER_ENCODING);
    return te != NULL || (cl != NULL && strtoull(cl, NULL, 10) > 0);
}

/* Fills the request on the first handler call; r may come from uri_logged() already. */
static rid_req *req_init(rid_req *r, rid_http *h, struct MHD_Connection *c, const char *url,
                         const char *method)
{
    if (!r && !(r = calloc(1, sizeof *r))) {
        return NULL;
    }
    r->h = h;
    r->c = c;
    r->url = url;
    r->method = method_of(method);
    r->phase = PH_BODY;
    const char *origin = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
    const char *grant = rid_origin_grant(h->cfg, origin);
    if (grant && strlen(grant) < sizeof r->origin) {
        snprintf(r->origin, sizeof r->origin, "%s", grant);
    }
    rid_route_classify(r);
    return r;
}

/* MHD_OPTION_URI_LOG_CALLBACK: the raw request target, before MHD decodes it in place
 * (a %00 would cut the decoded url short). The request starts here. */
static void *uri_logged(void *cls, const char *uri, struct MHD_Connection *c)
{
    rid_http *h = cls;
    rid_conns_mark(h->conns, c, RID_CONN_REQUEST_LINE);
    rid_req *r = calloc(1, sizeof *r);
    if (r) {
        r->nul_in_uri = uri && strstr(uri, "%00") != NULL;
    }
    return r;
}

typedef struct header_count {
    unsigned host, content_length;
    const char *first_length;
    int lengths_differ;
} header_count;

static enum MHD_Result count_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value)
{
    header_count *n = cls;
    (void)kind;
    if (strcasecmp(key, MHD_HTTP_HEADER_HOST) == 0) {
        n->host++;
    } else if (strcasecmp(key, MHD_HTTP_HEADER_CONTENT_LENGTH) == 0) {
        if (n->content_length++ == 0) {
            n->first_length = value;
        } else if (!value || !n->first_length || strcmp(value, n->first_length) != 0) {
            n->lengths_differ = 1;
        }
    }
    return MHD_YES;
}

/* RFC 9112 framing that libmicrohttpd 0.9.75 lets through; answered on the first call,
 * before any body is read. 0 if the request is well framed. */
static enum MHD_Result framing_refused(rid_req *r, const char *version, int *refused)
{
    header_count n = {0};
    MHD_get_connection_values(r->c, MHD_HEADER_KIND, count_header, &n);
    const char *te =
        MHD_lookup_connection_value(r->c, MHD_HEADER_KIND, MHD_HTTP_HEADER_TRANSFER_ENCODING);
    *refused = 1;
    if (r->nul_in_uri) {
        return rid_problem(r, 400, "Bad Request", "", "the request target contains %%00");
    }
    if (n.host > 1 || (n.host == 0 && strcmp(version, MHD_HTTP_VERSION_1_1) == 0)) {
        return rid_problem(r, 400, "Bad Request", "",
                           "an HTTP/1.1 request has exactly one Host header");
    }
    if (n.lengths_differ) {
        return rid_problem(r, 400, "Bad Request", "", "conflicting Content-Length headers");
    }
    if (te && n.content_length) {
        return rid_problem(r, 400, "Bad Request", "",
                           "a request has Transfer-Encoding or Content-Length, not both");
    }
    if (te && strcasecmp(te, "chunked") != 0) {
        return rid_problem(r, 501, "Not Implemented", "",
                           "Transfer-Encoding %.100s is not supported (only chunked)", te);
    }
    *refused = 0;
    return MHD_YES;
}

/* First call: the headers are complete. Refuses what can be refused from them. */
static enum MHD_Result headers_done(rid_req *r, const char *version)
{
    int refused = 0;
    enum MHD_Result ret = framing_refused(r, version, &refused);
    int body = !refused && has_body(r->c);
    if (body) {
        ret = rid_route_precheck(r, &refused);
    }
    rid_conns_mark(r->h->conns, r->c, body && !refused ? RID_CONN_BODY_DUE : RID_CONN_RECEIVED);
    return ret;
}

static void append_body(rid_req *r, const char *data, size_t n)
{
    size_t max = rid_route_max_body(r);
    if (r->too_big || n > max - r->len) {
        r->too_big = 1;
        free(r->body);
        r->body = NULL;
        r->len = r->cap = 0;
        return;
    }
    if (r->len + n > r->cap) {
        size_t cap = r->cap ? r->cap : 4096;
        while (cap < r->len + n) {
            cap *= 2;
        }
        char *p = realloc(r->body, cap);
        if (!p) {
            r->too_big = 1; /* answered as 413: we cannot hold it */
            return;
        }
        r->body = p;
        r->cap = cap;
    }
    memcpy(r->body + r->len, data, n);
    r->len += n;
}

static enum MHD_Result handler(void *cls, struct MHD_Connection *c, const char *url,
                               const char *method, const char *version, const char *upload_data,
                               size_t *upload_data_size, void **con_cls)
{
    rid_req *r = *con_cls;
    if (!r || r->phase == PH_NEW) {
        r = req_init(r, cls, c, url, method);
        if (!r) {
            return MHD_NO;
        }
        *con_cls = r;
        return headers_done(r, version);
    }
    if (*upload_data_size != 0) {
        if (r->phase == PH_BODY && r->upload) {
            rid_inv_upload_feed(r->upload, upload_data, *upload_data_size);
        } else if (r->phase == PH_BODY) {
            append_body(r, upload_data, *upload_data_size);
        }
        *upload_data_size = 0;
        return MHD_YES;
    }
    switch (r->phase) {
    case PH_BODY:
        rid_conns_mark(r->h->conns, c, RID_CONN_RECEIVED);
        return rid_route_dispatch(r);
    case PH_WAITING:
        return rid_route_resumed(r);
    default:
        return MHD_YES; /* already answered */
    }
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    (void)toe;
    rid_http *h = cls;
    rid_req *r = *con_cls;
    rid_conns_mark(h->conns, c, RID_CONN_DONE);
    if (!r) {
        return;
    }
    rid_route_done(r);
    free(r->body);
    free(r);
    *con_cls = NULL;
}

/* MHD's own messages (one per refused or broken connection, so thousands in a flood) go to
 * stderr at most RID_LOG_PER_S per second; how many were dropped is said with the next. */
#define RID_LOG_PER_S 5

__attribute__((format(printf, 2, 0))) static void mhd_log(void *cls, const char *fmt,
                                                          va_list ap)
{
    rid_http *h = cls;
    time_t now = time(NULL);
    pthread_mutex_lock(&h->log_mu);
    if (now != h->log_second) {
        if (h->log_dropped) {
            fprintf(stderr, "railimpactd: (%lu more libmicrohttpd messages dropped)\n",
                    h->log_dropped);
        }
        h->log_second = now;
        h->log_count = 0;
        h->log_dropped = 0;
    }
    if (h->log_count++ < RID_LOG_PER_S) {
        fputs("railimpactd: libmicrohttpd: ", stderr);
        vfprintf(stderr, fmt, ap);
    } else {
        h->log_dropped++;
    }
    pthread_mutex_unlock(&h->log_mu);
}

static int make_addr(const rid_config *cfg, unsigned port, struct sockaddr_storage *ss, int *v6)
{
    memset(ss, 0, sizeof *ss);
    struct sockaddr_in *a4 = (struct sockaddr_in *)ss;
    struct sockaddr_in6 *a6 = (struct sockaddr_in6 *)ss;
    const char *host = cfg->listen;
    char buf[64];
    if (host[0] == '[') { /* [::1] */
        snprintf(buf, sizeof buf, "%s", host + 1);
        char *e = strchr(buf, ']');
        if (e) {
            *e = '\0';
        }
        host = buf;
    }
    if (inet_pton(AF_INET, host, &a4->sin_addr) == 1) {
        a4->sin_family = AF_INET;
        a4->sin_port = htons((uint16_t)port);
        *v6 = 0;
        return 0;
    }
    if (inet_pton(AF_INET6, host, &a6->sin6_addr) == 1) {
        a6->sin6_family = AF_INET6;
        a6->sin6_port = htons((uint16_t)port);
        *v6 = 1;
        return 0;
    }
    fprintf(stderr, "railimpactd: --listen '%s' is not an IPv4 or IPv6 address\n", cfg->listen);
    return -1;
}

static void errno_text(int err, char *msg, size_t n)
{
    if (strerror_r(err, msg, n) != 0) { /* XSI strerror_r: thread-safe */
        snprintf(msg, n, "error %d", err);
    }
}

/* The listening socket, bound here rather than by MHD so that a busy port is a clear
 * error: SO_REUSEADDR only (restart over TIME_WAIT), never SO_REUSEPORT, with which a
 * second daemon would silently share the port and half of the requests. */
static MHD_socket open_listener(const rid_config *cfg, const struct sockaddr_storage *ss,
                                int v6, unsigned *bound_port)
{
    int fd = socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    const int one = 1;
    socklen_t len = v6 ? sizeof(struct sockaddr_in6) : sizeof(struct sockaddr_in);
    struct sockaddr_storage got;
    socklen_t got_len = sizeof got;
    if (fd < 0 || setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        (v6 && setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &one, sizeof one) != 0) ||
        bind(fd, (const struct sockaddr *)ss, len) != 0 || listen(fd, SOMAXCONN) != 0 ||
        getsockname(fd, (struct sockaddr *)&got, &got_len) != 0) {
        int err = errno;
        char msg[128];
        errno_text(err, msg, sizeof msg);
        fprintf(stderr, "railimpactd: cannot listen on %s port %u: %s%s\n", cfg->listen,
                cfg->port, msg,
                err == EADDRINUSE ? " (another railimpactd or another program has it; "
                                    "stop it or choose another --port)"
                                  : "");
        if (fd >= 0) {
            close(fd);
        }
        return MHD_INVALID_SOCKET;
    }
    *bound_port = ntohs(v6 ? ((struct sockaddr_in6 *)&got)->sin6_port
                           : ((struct sockaddr_in *)&got)->sin_port);
    return fd;
}

static void http_free(rid_http *h, MHD_socket fd)
{
    if (fd != MHD_INVALID_SOCKET) {
        close(fd);
    }
    rid_conns_free(&h->conns);
    rid_pool_free(&h->parser);
    rid_watch_free(&h->watch);
    pthread_mutex_destroy(&h->log_mu);
    free(h);
}

rid_http *rid_http_start(const rid_config *cfg, rid_engine *engine,
                         rid_inventories *inventories, rid_callbacks *callbacks,
                         unsigned *bound_port)
{
    rid_http *h = calloc(1, sizeof *h);
    struct sockaddr_storage ss;
    if (!h || make_addr(cfg, cfg->port, &ss, &h->v6) != 0) {
        free(h);
        return NULL;
    }
    h->cfg = cfg;
    h->engine = engine;
    h->inventories = inventories;
    h->callbacks = callbacks;
    pthread_mutex_init(&h->log_mu, NULL);
    if (cfg->static_dir[0] && !realpath(cfg->static_dir, h->static_root)) {
        char msg[128];
        errno_text(errno, msg, sizeof msg);
        fprintf(stderr, "railimpactd: --static-dir %s: %s\n", cfg->static_dir, msg);
        http_free(h, MHD_INVALID_SOCKET);
        return NULL;
    }
    /* An engine that runs a synchronous single case on the request's own pool thread
     * (engine.h, start_held) uses at most --workers of them at once: as many more threads
     * keep --parse-threads free for parsing. */
    unsigned extra = engine->type->start_held ? cfg->workers : 0;
    h->parser = rid_pool_new(cfg->parse_threads + extra, cfg->conn_limit);
    h->conns = rid_conns_new(cfg->header_timeout_s, cfg->body_timeout_s, cfg->conn_timeout_s);
    h->watch = rid_watch_new();
    if (!h->parser || !h->conns || !h->watch) {
        fprintf(stderr, "railimpactd: cannot start the parsing or deadline threads\n");
        http_free(h, MHD_INVALID_SOCKET);
        return NULL;
    }
    MHD_socket fd = open_listener(cfg, &ss, h->v6, bound_port);
    if (fd == MHD_INVALID_SOCKET) {
        http_free(h, fd);
        return NULL;
    }
    unsigned flags = MHD_USE_AUTO_INTERNAL_THREAD | MHD_USE_ERROR_LOG | MHD_USE_ITC |
                     MHD_ALLOW_SUSPEND_RESUME | (h->v6 ? MHD_USE_IPv6 : 0);
    h->d = MHD_start_daemon(
        flags, (uint16_t)*bound_port, NULL, NULL, handler, h, MHD_OPTION_EXTERNAL_LOGGER,
        mhd_log, h, MHD_OPTION_LISTEN_SOCKET, fd, MHD_OPTION_THREAD_POOL_SIZE,
        (unsigned int)cfg->http_threads, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned int)cfg->conn_timeout_s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)cfg->conn_memory_limit, MHD_OPTION_CONNECTION_LIMIT,
        (unsigned int)cfg->conn_limit, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
        (unsigned int)cfg->conn_limit_per_ip, MHD_OPTION_URI_LOG_CALLBACK, uri_logged, h,
        MHD_OPTION_NOTIFY_CONNECTION, rid_conns_notify, h->conns, MHD_OPTION_NOTIFY_COMPLETED,
        completed, h, MHD_OPTION_END);
    if (!h->d) {
        fprintf(stderr, "railimpactd: cannot start the HTTP daemon on %s:%u\n", cfg->listen,
                *bound_port);
        http_free(h, fd);
        return NULL;
    }
    return h;
}

void rid_http_stop(rid_http **ph, double grace_s)
{
    rid_http *h = *ph;
    if (!h) {
        return;
    }
    rid_pool_close(h->parser); /* pending parses answer (their jobs are refused: draining) */
    MHD_socket fd = MHD_quiesce_daemon(h->d);
    double end = rid_now() + grace_s;
    while (rid_now() < end) {
        const union MHD_DaemonInfo *info =
            MHD_get_daemon_info(h->d, MHD_DAEMON_INFO_CURRENT_CONNECTIONS);
        if (!info || info->num_connections == 0) {
            break;
        }
        const struct timespec ts = {0, 20L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    MHD_stop_daemon(h->d);
    http_free(h, fd);
    *ph = NULL;
}
