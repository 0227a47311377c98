/* http_internal.h — shared by http.c (daemon, dispatch), respond.c (responses, CORS,
 * problems) and routes.c (endpoint handlers). */
#ifndef RID_HTTP_INTERNAL_H
#define RID_HTTP_INTERNAL_H

#include <microhttpd.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <time.h>

#include "callback.h"
#include "config.h"
#include "conns.h"
#include "engine.h"
#include "http.h"
#include "inv_upload.h"
#include "inventories.h"
#include "metrics.h"
#include "pool.h"
#include "watch.h"

enum rid_method {
    RID_M_GET = 1,
    RID_M_HEAD = 2,
    RID_M_POST = 4,
    RID_M_DELETE = 8,
    RID_M_OPTIONS = 16,
    RID_M_OTHER = 32
};

struct rid_http {
    const rid_config *cfg;
    rid_engine *engine;
    rid_inventories *inventories; /* its own runners, or the engine's jobs (Redis) */
    rid_callbacks *callbacks;     /* completion callbacks: the allow-list (callback.c) */
    struct MHD_Daemon *d;
    int v6;
    char static_root[4096]; /* realpath of --static-dir, "" if none */
    rid_pool *parser;       /* ri_api_parse runs here, never on an HTTP thread */
    rid_conns *conns;       /* header and body deadlines */
    pthread_mutex_t log_mu; /* rate limit of MHD's messages (mhd_log) */
    time_t log_second;
    unsigned long log_count, log_dropped;
    rid_watch *watch;      /* notices clients leaving while suspended (routes.c) */
    atomic_uint n_waiting; /* requests holding a waiter slot (--max-waiters) */
};

typedef enum rid_phase { PH_NEW = 0, PH_BODY, PH_WAITING, PH_RESPONDED } rid_phase;

/* What a suspended request answers when it is resumed. */
typedef enum rid_pending {
    PEND_NONE = 0,
    PEND_BUSY,         /* the parse pool was full or closed: 503 */
    PEND_PROBLEM,      /* problem in pb (parse or validation) */
    PEND_REFUSED,      /* submit_rc says why (queue full, draining, memory) */
    PEND_ASYNC,        /* job accepted: 202 */
    PEND_SYNC,         /* POST /v1/predict: the result */
    PEND_STATUS,       /* GET ...?wait_s: the status */
    PEND_CSV,          /* a CSV table rendered on the pool: csv_out or a 404 naming tables */
    PEND_INV_ACCEPTED, /* inventory accepted: 202 */
    PEND_INV_TABLE,    /* an inventory table page rendered on the pool: out_fd, or pb */
    PEND_INV_JOINT     /* one joint of an inventory, built on the pool: inv_doc, or pb */
} rid_pending;

/* Per-request context (*con_cls), freed by the completed callback. */
typedef struct rid_req {
    rid_http *h;
    struct MHD_Connection *c;
    rid_route route;
    unsigned method, allowed; /* RID_M_* of this request / of its route */
    const char *url;          /* borrowed from MHD, valid for the request */
    int nul_in_uri;   /* the raw request target has %00 (MHD's decoded url stops there) */
    char id[40];      /* {id} of /v1/predictions/{id} */
    char origin[256]; /* Access-Control-Allow-Origin to send (rid_origin_grant), or "" */
    rid_phase phase;
    char *body; /* owned */
    size_t len, cap;
    int too_big;
    rid_job *job; /* reference while waiting */
    rid_waiter waiter;
    rid_watched watched; /* while suspended waiting for a job */
    int wait_slot;       /* holds one of --max-waiters */
    rid_task task;       /* parsing on the pool */
    rid_pending pending;
    ri_api_problem pb;
    rid_submit submit_rc;
    int sync;          /* POST /v1/predict */
    int csv;           /* Accept: text/csv */
    rid_blob *csv_src; /* the result a CSV table is rendered from (reference) */
    char *csv_out;     /* the rendered table (owned), NULL if there is no such table */
    size_t csv_len;
    char csv_tables[512];   /* the tables available */
    rid_inv_upload *upload; /* POST /v1/inventories multipart: the parts so far (owned) */
    int table;              /* /v1/inventories/{id}/{table}: ri_inventory_table */
    char joint_id[256];     /* /v1/inventories/{id}/joints/{joint_id} (decoded) */
    json_t *inv_doc;        /* that joint's document (owned) */
    int fmt;                /* and its ri_inventory_format */
    size_t offset, limit;   /* the page (limit 0: the whole table) */
    int out_fd;             /* the rendered page (owned while has_out_fd) */
    int has_out_fd;
    size_t out_size, out_total;
} rid_req;

/* respond.c --------------------------------------------------------------------------- */

/* Headers of every response: CORS grant, nosniff, Content-Security-Policy (page = 1: the
 * dashboard's, else the API's), X-Frame-Options, the Keep-Alive hint. */
void rid_common_headers(struct MHD_Response *resp, const rid_req *r, int page);
/* Queues resp (destroyed here), marks the request answered, counts it in the metrics. */
enum MHD_Result rid_queue(rid_req *r, unsigned status, struct MHD_Response *resp);

/* Queues body (owned by MHD afterwards when mode is MUST_FREE) with status; adds CORS,
 * Content-Type and the extra header pairs (NULL-terminated name, value list). */
enum MHD_Result rid_respond(rid_req *r, unsigned status, const char *ctype, char *body,
                            size_t len, enum MHD_ResponseMemoryMode mode, ...);
/* Sends head (malloc'd, owned afterwards; may be NULL), the bytes of b (without copying
 * them; consumes the caller's reference) and tail (static; may be NULL); header pairs
 * follow (NULL-terminated). */
enum MHD_Result rid_respond_spliced(rid_req *r, unsigned status, const char *ctype, char *head,
                                    size_t head_len, rid_blob *b, const char *tail, ...);
/* Sends size bytes of the file fd from its start (fd is owned afterwards, also on
 * failure); header pairs follow (NULL-terminated). */
enum MHD_Result rid_respond_fd(rid_req *r, unsigned status, const char *ctype, int fd,
                               size_t size, ...);
/* The answer to a HEAD whose body is not rendered: the headers only, with no Content-Length
 * (its length is not known without rendering it); header pairs follow (NULL-terminated). */
enum MHD_Result rid_respond_head(rid_req *r, unsigned status, const char *ctype, ...);
/* Sends the bytes of b without copying; consumes the caller's reference. */
enum MHD_Result rid_respond_blob(rid_req *r, unsigned status, const char *ctype, rid_blob *b);
enum MHD_Result rid_respond_json(rid_req *r, unsigned status, json_t *v /* stolen */, ...);
/* application/problem+json; header pairs may follow (NULL-terminated). */
enum MHD_Result rid_problem(rid_req *r, unsigned status, const char *title, const char *pointer,
                            const char *fmt, ...) __attribute__((format(printf, 5, 6)));
enum MHD_Result rid_problem_pb(rid_req *r, const ri_api_problem *pb);
/* Fills *pb without answering (for work done off the HTTP threads). */
void rid_problem_fill(ri_api_problem *pb, unsigned status, const char *title, const char *fmt,
                      ...) __attribute__((format(printf, 4, 5)));
enum MHD_Result rid_respond_503(rid_req *r, int draining);
/* A problem with a Retry-After header (seconds). */
enum MHD_Result rid_problem_retry(rid_req *r, const ri_api_problem *pb,
                                  const char *retry_after);

/* Access-Control-Allow-Origin for a request's Origin: "*" (--cors-origin '*'), the origin
 * itself (listed), or NULL (not allowed). */
const char *rid_origin_grant(const rid_config *cfg, const char *origin);
int rid_token_ok(const rid_config *cfg, const char *authorization);
void rid_allow_string(unsigned methods, char *out, size_t n);

/* routes.c ---------------------------------------------------------------------------- */

enum MHD_Result rid_route_dispatch(rid_req *r); /* final call */
enum MHD_Result rid_route_resumed(rid_req *r);  /* after a wait ended */
/* Early check on the first call of a request with a body: returns a status to refuse it
 * with now (413, 415, 503, 401, 405, 404) or 0 to go on. */
enum MHD_Result rid_route_precheck(rid_req *r, int *refused);
void rid_route_classify(rid_req *r); /* sets route, allowed, id from the URL */
/* The largest body the request's route takes (--max-body-bytes, --max-inventory-bytes). */
size_t rid_route_max_body(const rid_req *r);
/* The request is over (MHD's completed callback): releases what the routes hold (the
 * waiter and its slot, the watch, the job, CSV buffers). */
void rid_route_done(rid_req *r);

#endif
