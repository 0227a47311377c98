/* http.c — libmicrohttpd daemon and the access handler's state machine.
 *
 * Threading: MHD runs an internal epoll thread pool (MHD_USE_AUTO_INTERNAL_THREAD with
 * MHD_OPTION_THREAD_POOL_SIZE); handlers never block. Cases run on the job engine's own
 * workers. A request that must wait for a job (POST /v1/predict, GET ...?wait_s=N)
 * suspends its connection first and then registers a waiter; the engine resumes it
 * (MHD_resume_connection is callable from any thread) when the job ends or the wait
 * times out, and MHD calls the handler again to send the answer. Suspending before
 * registering means a resume can never precede its suspend.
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
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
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

static rid_req *req_new(rid_http *h, struct MHD_Connection *c, const char *url,
                        const char *method)
{
    rid_req *r = calloc(1, sizeof *r);
    if (!r) {
        return NULL;
    }
    r->h = h;
    r->c = c;
    r->url = url;
    r->method = method_of(method);
    const char *origin = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
    if (rid_origin_allowed(h->cfg, origin) && strlen(origin) < sizeof r->origin) {
        snprintf(r->origin, sizeof r->origin, "%s", origin);
    }
    rid_route_classify(r);
    return r;
}

static void append_body(rid_req *r, const char *data, size_t n)
{
    size_t max = r->h->cfg->max_body_bytes;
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
    (void)version;
    rid_req *r = *con_cls;
    if (!r) {
        r = req_new(cls, c, url, method);
        if (!r) {
            return MHD_NO;
        }
        *con_cls = r;
        if (has_body(c)) {
            int refused = 0;
            enum MHD_Result ret = rid_route_precheck(r, &refused);
            if (refused) {
                return ret;
            }
        }
        r->phase = PH_BODY;
        return MHD_YES;
    }
    if (*upload_data_size != 0) {
        if (r->phase == PH_BODY) {
            append_body(r, upload_data, *upload_data_size);
        }
        *upload_data_size = 0;
        return MHD_YES;
    }
    switch (r->phase) {
    case PH_BODY:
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
    (void)c;
    (void)toe;
    rid_http *h = cls;
    rid_req *r = *con_cls;
    if (!r) {
        return;
    }
    rid_engine_unwait(h->engine, &r->waiter);
    rid_job_unref(&r->job);
    free(r->body);
    free(r);
    *con_cls = NULL;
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

rid_http *rid_http_start(const rid_config *cfg, rid_engine *engine, unsigned *bound_port)
{
    rid_http *h = calloc(1, sizeof *h);
    struct sockaddr_storage ss;
    if (!h || make_addr(cfg, cfg->port, &ss, &h->v6) != 0) {
        free(h);
        return NULL;
    }
    h->cfg = cfg;
    h->engine = engine;
    h->parser = rid_pool_new(cfg->parse_threads, cfg->conn_limit);
    if (!h->parser) {
        fprintf(stderr, "railimpactd: cannot start the parsing threads\n");
        free(h);
        return NULL;
    }
    if (cfg->static_dir[0] && !realpath(cfg->static_dir, h->static_root)) {
        int err = errno;
        char msg[128];
        if (strerror_r(err, msg, sizeof msg) != 0) { /* XSI strerror_r: thread-safe */
            snprintf(msg, sizeof msg, "error %d", err);
        }
        fprintf(stderr, "railimpactd: --static-dir %s: %s\n", cfg->static_dir, msg);
        rid_pool_free(&h->parser);
        free(h);
        return NULL;
    }
    unsigned flags = MHD_USE_AUTO_INTERNAL_THREAD | MHD_USE_ERROR_LOG | MHD_USE_ITC |
                     MHD_ALLOW_SUSPEND_RESUME | (h->v6 ? MHD_USE_IPv6 : 0);
    h->d = MHD_start_daemon(flags, (uint16_t)cfg->port, NULL, NULL, handler, h,
                            MHD_OPTION_SOCK_ADDR, (const struct sockaddr *)&ss,
                            MHD_OPTION_THREAD_POOL_SIZE, (unsigned int)cfg->http_threads,
                            MHD_OPTION_CONNECTION_TIMEOUT, (unsigned int)cfg->conn_timeout_s,
                            MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)cfg->conn_memory_limit,
                            MHD_OPTION_CONNECTION_LIMIT, (unsigned int)cfg->conn_limit,
                            MHD_OPTION_LISTENING_ADDRESS_REUSE, (unsigned int)1,
                            MHD_OPTION_NOTIFY_COMPLETED, completed, h, MHD_OPTION_END);
    if (!h->d) {
        fprintf(stderr, "railimpactd: cannot listen on %s:%u\n", cfg->listen, cfg->port);
        rid_pool_free(&h->parser);
        free(h);
        return NULL;
    }
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(h->d, MHD_DAEMON_INFO_BIND_PORT);
    *bound_port = info ? info->port : cfg->port;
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
    if (fd != MHD_INVALID_SOCKET) {
        close(fd);
    }
    rid_pool_free(&h->parser);
    free(h);
    *ph = NULL;
}
