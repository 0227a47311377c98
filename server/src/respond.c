/* respond.c — every response goes through rid_respond(): it adds Content-Type, the CORS
 * headers (on errors too, or browsers hide the body), records the request in the metrics
 * and marks the request answered. Problems are RFC 9457 application/problem+json built by
 * the API layer's ri_api_problem_json so the CLI and the server speak one error format. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "http_internal.h"

/* The page may load its own scripts, styles and images (and the data: favicon) and talk
 * to this origin; nothing may frame it. API documents are data: no content, no framing. */
static const char csp_page[] = "default-src 'self'; img-src 'self' data:; object-src 'none'; "
                               "base-uri 'none'; form-action 'self'; frame-ancestors 'none'";
static const char csp_api[] = "default-src 'none'; frame-ancestors 'none'";

void rid_common_headers(struct MHD_Response *resp, const rid_req *r, int page)
{
    if (r->origin[0]) {
        MHD_add_response_header(resp, MHD_HTTP_HEADER_ACCESS_CONTROL_ALLOW_ORIGIN, r->origin);
        MHD_add_response_header(resp, MHD_HTTP_HEADER_VARY, "Origin");
        MHD_add_response_header(
            resp, "Access-Control-Expose-Headers",
            "Location, Retry-After, X-Tables, WWW-Authenticate, X-Total-Count, Link");
    }
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(resp, "Content-Security-Policy", page ? csp_page : csp_api);
    MHD_add_response_header(resp, "X-Frame-Options", "DENY");
    /* A client that honours the hint closes an idle connection before the server does
     * (--connection-timeout-s), instead of sending a request into a closing socket. */
    char keep[32];
    unsigned idle = r->h->cfg->conn_timeout_s;
    snprintf(keep, sizeof keep, "timeout=%u", idle > 2 ? idle - 2 : 1);
    MHD_add_response_header(resp, "Keep-Alive", keep);
}

enum MHD_Result rid_queue(rid_req *r, unsigned status, struct MHD_Response *resp)
{
    enum MHD_Result ret = MHD_queue_response(r->c, status, resp);
    MHD_destroy_response(resp);
    if (ret == MHD_YES) {
        r->phase = PH_RESPONDED;
        rid_metrics_request(r->route, status);
    }
    return ret;
}

static enum MHD_Result queue_v(rid_req *r, unsigned status, const char *ctype,
                               struct MHD_Response *resp, va_list ap)
{
    if (ctype) {
        MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, ctype);
    }
    for (;;) {
        const char *name = va_arg(ap, const char *);
        if (!name) {
            break;
        }
        const char *value = va_arg(ap, const char *);
        if (value) {
            MHD_add_response_header(resp, name, value);
        }
    }
    rid_common_headers(resp, r, 0);
    MHD_add_response_header(resp, "Cache-Control", "no-store");
    return rid_queue(r, status, resp);
}

static enum MHD_Result respond_v(rid_req *r, unsigned status, const char *ctype, char *body,
                                 size_t len, enum MHD_ResponseMemoryMode mode, va_list ap)
{
    struct MHD_Response *resp = MHD_create_response_from_buffer(len, body, mode);
    if (!resp) {
        if (mode == MHD_RESPMEM_MUST_FREE) {
            free(body);
        }
        return MHD_NO;
    }
    return queue_v(r, status, ctype, resp, ap);
}

/* A body made of head (owned), the parts of a shared blob and tail (static), pulled by
 * MHD block by block: the blob's bytes are never copied whole, so a response in flight
 * costs one block however large the result. A body of at most one block is copied into
 * one buffer instead: MHD then sends it with the header in one system call, and no block
 * is allocated (a single case's result is ~2 kB). */
typedef struct spliced {
    char *head;
    size_t head_len;
    rid_blob *blob;
    const char *tail;
    size_t tail_len;
} spliced;

#define SPLICE_BLOCK ((size_t)32 * 1024)

static size_t copy_from(const char *src, size_t len, size_t pos, char *out, size_t n)
{
    if (pos >= len) {
        return 0;
    }
    size_t k = len - pos < n ? len - pos : n;
    memcpy(out, src + pos, k);
    return k;
}

static ssize_t spliced_read(void *cls, uint64_t pos64, char *buf, size_t max)
{
    const spliced *s = cls;
    size_t pos = (size_t)pos64;
    size_t got = copy_from(s->head, s->head_len, pos, buf, max);
    if (got < max) { /* from here on pos + got >= head_len */
        got += rid_blob_read(s->blob, pos + got - s->head_len, buf + got, max - got);
    }
    if (got < max) {
        got += copy_from(s->tail, s->tail_len, pos + got - s->head_len - s->blob->len,
                         buf + got, max - got);
    }
    return got ? (ssize_t)got : MHD_CONTENT_READER_END_OF_STREAM;
}

static void spliced_free(void *cls)
{
    spliced *s = cls;
    free(s->head);
    rid_blob_unref(&s->blob);
    free(s);
}

enum MHD_Result rid_respond_spliced(rid_req *r, unsigned status, const char *ctype, char *head,
                                    size_t head_len, rid_blob *b, const char *tail, ...)
{
    spliced *s = malloc(sizeof *s);
    if (!s) {
        free(head);
        rid_blob_unref(&b);
        return MHD_NO;
    }
    *s = (spliced){head, head ? head_len : 0, b, tail ? tail : "", tail ? strlen(tail) : 0};
    const size_t total = s->head_len + b->len + s->tail_len;
    va_list ap;
    if (total <= SPLICE_BLOCK) { /* small: one buffer, sent with the header in one call */
        char *body = malloc(total ? total : 1);
        size_t got = body && total ? (size_t)spliced_read(s, 0, body, total) : 0;
        spliced_free(s);
        if (!body || got != total) {
            free(body);
            return MHD_NO;
        }
        va_start(ap, tail);
        enum MHD_Result ret =
            respond_v(r, status, ctype, body, total, MHD_RESPMEM_MUST_FREE, ap);
        va_end(ap);
        return ret;
    }
    struct MHD_Response *resp =
        MHD_create_response_from_callback(total, SPLICE_BLOCK, spliced_read, s, spliced_free);
    if (!resp) {
        spliced_free(s);
        return MHD_NO;
    }
    va_start(ap, tail);
    enum MHD_Result ret = queue_v(r, status, ctype, resp, ap);
    va_end(ap);
    return ret;
}

enum MHD_Result rid_respond_fd(rid_req *r, unsigned status, const char *ctype, int fd,
                               size_t size, ...)
{
    struct MHD_Response *resp = MHD_create_response_from_fd(size, fd);
    if (!resp) {
        close(fd);
        return rid_problem(r, 500, "Internal error", "", "cannot send the file");
    }
    va_list ap;
    va_start(ap, size);
    enum MHD_Result ret = queue_v(r, status, ctype, resp, ap);
    va_end(ap);
    return ret;
}

/* Never called: MHD reads no body for HEAD. (MHD's reader type: buf is not const.) */
static ssize_t no_body(void *cls, uint64_t pos,
                       char *buf, /* NOLINT(readability-non-const-parameter) */
                       size_t max)
{
    (void)cls;
    (void)pos;
    (void)buf;
    (void)max;
    return MHD_CONTENT_READER_END_OF_STREAM;
}

enum MHD_Result rid_respond_head(rid_req *r, unsigned status, const char *ctype, ...)
{
    struct MHD_Response *resp =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 1024, no_body, NULL, NULL);
    if (!resp) {
        return MHD_NO;
    }
    va_list ap;
    va_start(ap, ctype);
    enum MHD_Result ret = queue_v(r, status, ctype, resp, ap);
    va_end(ap);
    return ret;
}

enum MHD_Result rid_respond_blob(rid_req *r, unsigned status, const char *ctype, rid_blob *b)
{
    return rid_respond_spliced(r, status, ctype, NULL, 0, b, NULL, NULL);
}

enum MHD_Result rid_respond(rid_req *r, unsigned status, const char *ctype, char *body,
                            size_t len, enum MHD_ResponseMemoryMode mode, ...)
{
    va_list ap;
    va_start(ap, mode);
    enum MHD_Result ret = respond_v(r, status, ctype, body, len, mode, ap);
    va_end(ap);
    return ret;
}

static char *dump(json_t *v, size_t *len)
{
    char *s = v ? ri_api_dumps(v) : NULL;
    json_decref(v);
    *len = s ? strlen(s) : 0;
    return s;
}

enum MHD_Result rid_respond_json(rid_req *r, unsigned status, json_t *v, ...)
{
    size_t len;
    char *s = dump(v, &len);
    if (!s) {
        return rid_problem(r, 500, "Internal error", "", "out of memory");
    }
    va_list ap;
    va_start(ap, v);
    enum MHD_Result ret =
        respond_v(r, status, "application/json", s, len, MHD_RESPMEM_MUST_FREE, ap);
    va_end(ap);
    return ret;
}

static const char *const plain_500 =
    "{\"type\":\"about:blank\",\"title\":\"Internal error\",\"status\":500}";

static enum MHD_Result problem_send(rid_req *r, const ri_api_problem *pb, const char *h1,
                                    const char *v1, const char *h2, const char *v2)
{
    size_t len;
    char *s = dump(ri_api_problem_json(pb), &len);
    if (!s) {
        return rid_respond(r, 500, "application/problem+json", (char *)plain_500,
                           strlen(plain_500), MHD_RESPMEM_PERSISTENT, NULL);
    }
    unsigned status = pb->status >= 400 && pb->status <= 599 ? (unsigned)pb->status : 500;
    return rid_respond(r, status, "application/problem+json", s, len, MHD_RESPMEM_MUST_FREE, h1,
                       v1, h2, v2, NULL);
}

static void fill_problem(ri_api_problem *pb, unsigned status, const char *title,
                         const char *pointer, const char *fmt, va_list ap)
{
    memset(pb, 0, sizeof *pb);
    pb->status = (int)status;
    snprintf(pb->title, sizeof pb->title, "%s", title);
    snprintf(pb->pointer, sizeof pb->pointer, "%s", pointer ? pointer : "");
    vsnprintf(pb->detail, sizeof pb->detail, fmt, ap);
}

enum MHD_Result rid_problem(rid_req *r, unsigned status, const char *title, const char *pointer,
                            const char *fmt, ...)
{
    ri_api_problem pb;
    va_list ap;
    va_start(ap, fmt);
    fill_problem(&pb, status, title, pointer, fmt, ap);
    va_end(ap);
    const char *h = NULL, *v = NULL;
    char allow[64];
    if (status == 405) {
        rid_allow_string(r->allowed, allow, sizeof allow);
        h = MHD_HTTP_HEADER_ALLOW;
        v = allow;
    } else if (status == 401) {
        h = MHD_HTTP_HEADER_WWW_AUTHENTICATE;
        v = "Bearer realm=\"railimpactd\"";
    }
    return problem_send(r, &pb, h, v, NULL, NULL);
}

void rid_problem_fill(ri_api_problem *pb, unsigned status, const char *title, const char *fmt,
                      ...)
{
    va_list ap;
    va_start(ap, fmt);
    fill_problem(pb, status, title, "", fmt, ap);
    va_end(ap);
}

enum MHD_Result rid_problem_pb(rid_req *r, const ri_api_problem *pb)
{
    return problem_send(r, pb, NULL, NULL, NULL, NULL);
}

enum MHD_Result rid_problem_retry(rid_req *r, const ri_api_problem *pb, const char *retry_after)
{
    return problem_send(r, pb, MHD_HTTP_HEADER_RETRY_AFTER, retry_after, NULL, NULL);
}

enum MHD_Result rid_respond_503(rid_req *r, int draining)
{
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.status = 503;
    snprintf(pb.title, sizeof pb.title, "Service Unavailable");
    snprintf(pb.detail, sizeof pb.detail, "%s",
             draining ? "the server is shutting down; retry on another instance"
                      : "the job queue is full; retry later");
    return problem_send(r, &pb, MHD_HTTP_HEADER_RETRY_AFTER, draining ? "5" : "1", NULL, NULL);
}

const char *rid_origin_grant(const rid_config *cfg, const char *origin)
{
    if (!origin || !*origin) {
        return NULL;
    }
    for (size_t i = 0; i < cfg->n_origins; i++) {
        if (strcmp(cfg->origins[i], "*") == 0) {
            return "*"; /* never an echo: "null" (sandboxed, file:) gets "*" too */
        }
        if (strcasecmp(cfg->origins[i], origin) == 0) {
            return origin;
        }
    }
    return NULL;
}

/* Constant time in the content of the token: every byte of the expected token is
 * compared whatever the first mismatch; only its length can leak. */
int rid_token_ok(const rid_config *cfg, const char *authorization)
{
    if (!cfg->token[0]) {
        return 1;
    }
    if (!authorization || strncasecmp(authorization, "Bearer ", 7) != 0) {
        return 0;
    }
    const char *got = authorization + 7;
    while (*got == ' ') {
        got++;
    }
    size_t n_want = strlen(cfg->token), n_got = strlen(got);
    unsigned char diff = n_got != n_want;
    for (size_t i = 0; i < n_want; i++) {
        diff |= (unsigned char)(cfg->token[i] ^ (i < n_got ? got[i] : 0));
    }
    return diff == 0;
}

void rid_allow_string(unsigned methods, char *out, size_t n)
{
    static const struct {
        unsigned m;
        const char *name;
    } names[] = {{RID_M_GET, "GET"},
                 {RID_M_HEAD, "HEAD"},
                 {RID_M_POST, "POST"},
                 {RID_M_DELETE, "DELETE"},
                 {RID_M_OPTIONS, "OPTIONS"}};
    size_t k = 0;
    out[0] = '\0';
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (methods & names[i].m) {
            int w = snprintf(out + k, n - k, "%s%s", k ? ", " : "", names[i].name);
            if (w < 0 || (size_t)w >= n - k) {
                break;
            }
            k += (size_t)w;
        }
    }
}
