/* routes.c — the endpoints. One table maps paths to routes and allowed methods; the
 * generic checks (CORS preflight, bearer token, 404, 405, content type, body size,
 * draining) run in one place before a route's handler. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "callback.h"
#include "csv.h"
#include "http_internal.h"
#include "openapi.h"
#include "presets.h"
#include "statics.h"
#include "strbuf.h"

#define PREDICTIONS "/v1/predictions"
#define MAX_WAIT_S 30.0
#define INLINE_MAX_BODY 16384 /* larger POST /v1/predict bodies are parsed on the pool */

typedef enum MHD_Result (*route_fn)(rid_req *r);

static enum MHD_Result h_submit(rid_req *r);
static enum MHD_Result h_predict(rid_req *r);
static enum MHD_Result h_job(rid_req *r);
static enum MHD_Result h_presets(rid_req *r);
static enum MHD_Result h_openapi(rid_req *r);
static enum MHD_Result h_healthz(rid_req *r);
static enum MHD_Result h_readyz(rid_req *r);
static enum MHD_Result h_metrics(rid_req *r);
static enum MHD_Result h_static(rid_req *r);
static enum MHD_Result h_inv_submit(rid_req *r);
static enum MHD_Result h_inv_job(rid_req *r);
static enum MHD_Result h_inv_table(rid_req *r);
static enum MHD_Result h_inv_joint(rid_req *r);

#define M_READ (RID_M_GET | RID_M_HEAD | RID_M_OPTIONS)

static const struct route_def {
    const char *path;
    rid_route id;
    unsigned methods;
    int needs_token;
    route_fn fn;
} routes[] = {
    {PREDICTIONS, RID_ROUTE_PREDICTIONS, RID_M_POST | RID_M_OPTIONS, 1, h_submit},
    {"/v1/predict", RID_ROUTE_PREDICT, RID_M_POST | RID_M_OPTIONS, 1, h_predict},
    {"/v1/presets", RID_ROUTE_PRESETS, M_READ, 1, h_presets},
    {"/openapi.json", RID_ROUTE_OPENAPI, M_READ, 1, h_openapi},
    {"/healthz", RID_ROUTE_HEALTHZ, M_READ, 0, h_healthz},
    {"/readyz", RID_ROUTE_READYZ, M_READ, 1, h_readyz},
    {"/metrics", RID_ROUTE_METRICS, M_READ, 1, h_metrics},
    {RID_INVENTORIES_PATH, RID_ROUTE_INVENTORIES, RID_M_POST | RID_M_OPTIONS, 1, h_inv_submit},
};
#define N_ROUTES (sizeof routes / sizeof routes[0])

static const struct route_def job_route = {PREDICTIONS "/{id}", RID_ROUTE_PREDICTION,
                                           M_READ | RID_M_DELETE, 1, h_job};
static const struct route_def inv_route = {RID_INVENTORIES_PATH "/{id}", RID_ROUTE_INVENTORY,
                                           M_READ | RID_M_DELETE, 1, h_inv_job};
static const struct route_def inv_table_route = {
    RID_INVENTORIES_PATH "/{id}/{table}", RID_ROUTE_INVENTORY_TABLE, M_READ, 1, h_inv_table};
static const struct route_def inv_joint_route = {RID_INVENTORIES_PATH "/{id}/joints/{joint_id}",
                                                 RID_ROUTE_INVENTORY_JOINT, M_READ, 1,
                                                 h_inv_joint};
static const struct route_def static_route = {"/", RID_ROUTE_STATIC, M_READ, 0, h_static};
static const struct route_def other_route = {"", RID_ROUTE_OTHER, 0, 1, NULL};

static const struct route_def *route_of(const rid_req *r)
{
    if (r->route == RID_ROUTE_PREDICTION) {
        return &job_route;
    }
    if (r->route == RID_ROUTE_STATIC) {
        return &static_route;
    }
    if (r->route == RID_ROUTE_INVENTORY) {
        return &inv_route;
    }
    if (r->route == RID_ROUTE_INVENTORY_TABLE) {
        return &inv_table_route;
    }
    if (r->route == RID_ROUTE_INVENTORY_JOINT) {
        return &inv_joint_route;
    }
    for (size_t i = 0; i < N_ROUTES; i++) {
        if (routes[i].id == r->route) {
            return &routes[i];
        }
    }
    return &other_route;
}

/* The result tables of an inventory, by their path segment (ri_inventory_table order). */
static const char *const inv_tables[] = {"joints", "sections", "lw_railway"};

/* /v1/inventories/{id} or /v1/inventories/{id}/{table}. */
static void classify_inventory(rid_req *r, const char *u)
{
    const char *slash = strchr(u, '/');
    size_t n = slash ? (size_t)(slash - u) : strlen(u);
    if (n == 0 || n >= sizeof r->id) {
        return;
    }
    if (!slash) {
        r->route = RID_ROUTE_INVENTORY;
    }
    for (size_t t = 0; slash && t < sizeof inv_tables / sizeof inv_tables[0]; t++) {
        if (strcmp(slash + 1, inv_tables[t]) == 0) {
            r->route = RID_ROUTE_INVENTORY_TABLE;
            r->table = (int)t;
        }
    }
    const size_t nj = strlen("/joints/");
    if (slash && strncmp(slash, "/joints/", nj) == 0 && slash[nj] &&
        strlen(slash + nj) < sizeof r->joint_id) {
        r->route = RID_ROUTE_INVENTORY_JOINT; /* the joint id may hold any character */
        snprintf(r->joint_id, sizeof r->joint_id, "%s", slash + nj);
    }
    if (r->route != RID_ROUTE_OTHER) {
        snprintf(r->id, sizeof r->id, "%.*s", (int)n, u);
    }
}

void rid_route_classify(rid_req *r)
{
    const char *u = r->url;
    r->route = RID_ROUTE_OTHER;
    for (size_t i = 0; i < N_ROUTES; i++) {
        if (strcmp(u, routes[i].path) == 0) {
            r->route = routes[i].id;
        }
    }
    size_t n = strlen(PREDICTIONS "/");
    if (r->route == RID_ROUTE_OTHER && strncmp(u, PREDICTIONS "/", n) == 0 && u[n] &&
        strlen(u + n) < sizeof r->id && !strchr(u + n, '/')) {
        r->route = RID_ROUTE_PREDICTION;
        snprintf(r->id, sizeof r->id, "%s", u + n);
    }
    n = strlen(RID_INVENTORIES_PATH "/");
    if (r->route == RID_ROUTE_OTHER && strncmp(u, RID_INVENTORIES_PATH "/", n) == 0) {
        classify_inventory(r, u + n);
    }
    if (r->route == RID_ROUTE_OTHER && strncmp(u, "/v1/", 4) != 0) {
        r->route = RID_ROUTE_STATIC; /* --static-dir, or the dashboard compiled in */
    }
    r->allowed = route_of(r)->methods;
}

static int is_inventory_route(const rid_req *r)
{
    return r->route == RID_ROUTE_INVENTORIES || r->route == RID_ROUTE_INVENTORY ||
           r->route == RID_ROUTE_INVENTORY_TABLE || r->route == RID_ROUTE_INVENTORY_JOINT;
}

static const char *header(const rid_req *r, const char *name)
{
    return MHD_lookup_connection_value(r->c, MHD_HEADER_KIND, name);
}

static int is_json_type(const char *ct)
{
    if (!ct) {
        return 0;
    }
    while (*ct == ' ') {
        ct++;
    }
    size_t n = strlen("application/json");
    return strncasecmp(ct, "application/json", n) == 0 &&
           (ct[n] == '\0' || ct[n] == ';' || ct[n] == ' ');
}

static int wants_csv(const rid_req *r)
{
    const char *a = header(r, MHD_HTTP_HEADER_ACCEPT);
    return a && strstr(a, "text/csv") && !strstr(a, "application/json");
}

/* CORS preflight, or a plain OPTIONS: 204 with Allow (and the CORS grants). */
static enum MHD_Result h_options(rid_req *r)
{
    char allow[64];
    rid_allow_string(r->allowed, allow, sizeof allow);
    const char *origin = header(r, "Origin");
    const char *req_method = header(r, "Access-Control-Request-Method");
    if (origin && req_method && !r->origin[0]) {
        return rid_problem(r, 403, "Forbidden", "",
                           "origin %.200s is not allowed (--cors-origin)", origin);
    }
    if (!r->origin[0] || !req_method) {
        return rid_respond(r, 204, NULL, (char *)"", 0, MHD_RESPMEM_PERSISTENT,
                           MHD_HTTP_HEADER_ALLOW, allow, NULL);
    }
    return rid_respond(r, 204, NULL, (char *)"", 0, MHD_RESPMEM_PERSISTENT,
                       MHD_HTTP_HEADER_ALLOW, allow, "Access-Control-Allow-Methods", allow,
                       "Access-Control-Allow-Headers", "Authorization, Content-Type, Accept",
                       "Access-Control-Max-Age", "600", NULL);
}

/* The checks every request passes, on the first call (body requests) or the final one.
 * Returns 1 and queues the refusal in *ret when the request stops here. */
static int generic_checks(rid_req *r, enum MHD_Result *ret, int with_body)
{
    const struct route_def *rt = route_of(r);
    if (r->method == RID_M_OPTIONS && rt->methods) {
        *ret = h_options(r);
        return 1;
    }
    if (rt->needs_token && !rid_token_ok(r->h->cfg, header(r, MHD_HTTP_HEADER_AUTHORIZATION))) {
        *ret = rid_problem(r, 401, "Unauthorized", "",
                           "a valid Authorization: Bearer <token> header is required");
        return 1;
    }
    if (!rt->methods) {
        *ret = rid_problem(r, 404, "Not Found", "", "no resource at %.200s", r->url);
        return 1;
    }
    if (!(rt->methods & r->method)) {
        *ret = rid_problem(r, 405, "Method Not Allowed", "",
                           "%.200s does not accept this method", rt->path);
        return 1;
    }
    if (r->method != RID_M_POST) {
        return 0;
    }
    const char *ct = header(r, MHD_HTTP_HEADER_CONTENT_TYPE);
    int inventory = r->route == RID_ROUTE_INVENTORIES;
    if (!is_json_type(ct) && !(inventory && rid_inv_upload_is_multipart(ct))) {
        *ret = rid_problem(r, 415, "Unsupported Media Type", "",
                           "the body must be sent as Content-Type: application/json%s",
                           inventory ? " or multipart/form-data" : "");
        return 1;
    }
    const char *cl = header(r, MHD_HTTP_HEADER_CONTENT_LENGTH);
    size_t max = rid_route_max_body(r);
    if ((cl && strtoull(cl, NULL, 10) > max) || r->too_big ||
        (r->upload && rid_inv_upload_too_big(r->upload))) {
        *ret = rid_problem(r, 413, "Content Too Large", "", "the body exceeds %s = %zu bytes",
                           inventory ? "--max-inventory-bytes" : "--max-body-bytes", max);
        return 1;
    }
    if (with_body && rid_engine_draining(r->h->engine)) {
        *ret = rid_respond_503(r, 1);
        return 1;
    }
    return 0;
}

size_t rid_route_max_body(const rid_req *r)
{
    return r->route == RID_ROUTE_INVENTORIES ? r->h->cfg->max_inventory_bytes
                                             : r->h->cfg->max_body_bytes;
}

enum MHD_Result rid_route_precheck(rid_req *r, int *refused)
{
    enum MHD_Result ret = MHD_YES;
    *refused = generic_checks(r, &ret, 1);
    if (!*refused && r->route == RID_ROUTE_INVENTORIES && r->method == RID_M_POST &&
        rid_inv_upload_is_multipart(header(r, MHD_HTTP_HEADER_CONTENT_TYPE))) {
        r->upload = rid_inv_upload_new(r->c, rid_route_max_body(r));
        if (!r->upload) {
            *refused = 1;
            ret = rid_problem(r, 400, "Bad Request", "",
                              "a multipart/form-data body needs a boundary parameter");
        }
    }
    return ret;
}

enum MHD_Result rid_route_dispatch(rid_req *r)
{
    enum MHD_Result ret = MHD_YES;
    if (generic_checks(r, &ret, 0)) {
        return ret;
    }
    return route_of(r)->fn(r);
}

/* ---- job bodies --------------------------------------------------------------------- */

/* json_load_callback over the parts of a blob. */
typedef struct blob_cursor {
    const rid_blob *b;
    size_t pos;
} blob_cursor;

static size_t blob_feed(void *buf, size_t n, void *ctx)
{
    blob_cursor *c = ctx;
    size_t k = rid_blob_read(c->b, c->pos, buf, n);
    c->pos += k;
    return k;
}

/* On a pool thread: renders the requested table of r->csv_src, then resumes. */
static void csv_task(rid_task *t)
{
    rid_req *r = (rid_req *)((char *)t - offsetof(rid_req, task));
    const char *table = MHD_lookup_connection_value(r->c, MHD_GET_ARGUMENT_KIND, "table");
    json_error_t jerr;
    blob_cursor cur = {r->csv_src, 0};
    json_t *doc = json_load_callback(blob_feed, &cur, 0, &jerr);
    r->csv_tables[0] = '\0';
    r->csv_out = doc ? rid_csv_render(doc, table ? table : "scalars", &r->csv_len,
                                      r->csv_tables, sizeof r->csv_tables)
                     : NULL;
    json_decref(doc);
    rid_blob_unref(&r->csv_src);
    r->pending = PEND_CSV;
    MHD_resume_connection(r->c);
}

/* Runs fn on the pool with the connection suspended; fn resumes it. A full or closed pool
 * resumes it at once, answered 503 (PEND_BUSY). fn's inputs must be in r already and need
 * no release when it does not run (rid_route_done releases what r holds). */
static enum MHD_Result run_on_pool(rid_req *r, void (*fn)(rid_task *t))
{
    r->task.run = fn;
    MHD_suspend_connection(r->c);
    r->phase = PH_WAITING;
    r->pending = PEND_BUSY;
    if (rid_pool_submit(r->h->parser, &r->task) != 0) {
        MHD_resume_connection(r->c);
    }
    return MHD_YES;
}

/* CSV is rendered on the pool, never on an HTTP thread (a 16 MB result takes seconds to
 * parse and render): suspends, and answers when the table is ready (503 if the pool is
 * full). Consumes the reference to result. */
static enum MHD_Result start_csv(rid_req *r, rid_blob *result)
{
    r->csv_src = result;
    r->task.run = csv_task;
    MHD_suspend_connection(r->c);
    r->phase = PH_WAITING;
    r->pending = PEND_BUSY;
    if (rid_pool_submit(r->h->parser, &r->task) != 0) {
        rid_blob_unref(&r->csv_src);
        MHD_resume_connection(r->c); /* full or closed: answered 503 at once */
    }
    return MHD_YES;
}

static enum MHD_Result send_csv(rid_req *r)
{
    if (!r->csv_out) {
        const char *table = MHD_lookup_connection_value(r->c, MHD_GET_ARGUMENT_KIND, "table");
        return rid_problem(r, 404, "Not Found", "/table",
                           "no CSV table '%.100s'; available: %s", table ? table : "scalars",
                           r->csv_tables);
    }
    char *csv = r->csv_out;
    r->csv_out = NULL; /* MHD frees it */
    return rid_respond(r, 200, "text/csv; charset=utf-8", csv, r->csv_len,
                       MHD_RESPMEM_MUST_FREE, "X-Tables", r->csv_tables, NULL);
}

/* 503 while the engine's store cannot be reached (submit refused, /readyz). */
static enum MHD_Result respond_unavailable(rid_req *r)
{
    char why[200] = "";
    ri_api_problem pb;
    rid_engine_ready(r->h->engine, why, sizeof why);
    rid_problem_fill(&pb, 503, "Service Unavailable", "the job store cannot be reached%s%s",
                     why[0] ? ": " : "", why);
    return rid_problem_retry(r, &pb, "1");
}

/* The status document of j; with_location: a 202 with Location; retry: the answer of a
 * wait refused (--max-waiters), with Retry-After telling the client to poll. */
static enum MHD_Result send_status_h(rid_req *r, rid_job *j, unsigned status, int with_location,
                                     int retry)
{
    rid_job_view v;
    rid_engine_view(r->h->engine, j, &v);
    enum MHD_Result ret;
    if (v.unavailable) {
        ret = respond_unavailable(r);
    } else if (r->csv && v.result && r->method == RID_M_HEAD) {
        ret = rid_respond_head(r, 200, "text/csv; charset=utf-8", NULL); /* nothing rendered */
    } else if (r->csv && v.result) {
        ret = start_csv(r, v.result);
        v.result = NULL; /* consumed */
    } else if (r->csv && !rid_job_state_final(v.state)) {
        ret = rid_problem(r, 409, "Conflict", "",
                          "the job is %s: a CSV result exists only when it is done",
                          rid_job_state_name(v.state));
    } else {
        size_t len;
        int splice = 0;
        unsigned what = RID_DOC_CALLBACK | (with_location ? 0 : RID_DOC_ERROR | RID_DOC_RESULT);
        char *s = rid_job_status_doc(j, &v, what, &len, &splice);
        char loc[80];
        snprintf(loc, sizeof loc, PREDICTIONS "/%s", rid_job_id(j));
        /* one optional header: Location (202) or Retry-After (a refused wait) */
        const char *h1 = with_location ? MHD_HTTP_HEADER_LOCATION
                                       : (retry ? MHD_HTTP_HEADER_RETRY_AFTER : NULL);
        const char *v1 = with_location ? loc : "1";
        if (!s) {
            ret = rid_problem(r, 500, "Internal error", "", "out of memory");
        } else if (splice) {
            ret = rid_respond_spliced(r, status, "application/json", s, len, v.result, "}", h1,
                                      v1, NULL);
            v.result = NULL; /* consumed */
        } else {
            ret = rid_respond(r, status, "application/json", s, len, MHD_RESPMEM_MUST_FREE, h1,
                              v1, NULL);
        }
    }
    rid_job_view_release(&v);
    return ret;
}

static enum MHD_Result send_status(rid_req *r, rid_job *j, unsigned status, int with_location)
{
    return send_status_h(r, j, status, with_location, 0);
}

/* The synchronous answer: exactly the bytes the CLI prints for the same request. */
static enum MHD_Result send_sync(rid_req *r)
{
    rid_job_view v;
    rid_engine_view(r->h->engine, r->job, &v);
    enum MHD_Result ret;
    if (v.unavailable) {
        ret = respond_unavailable(r);
    } else if (v.result && r->csv) {
        ret = start_csv(r, v.result);
        v.result = NULL; /* consumed */
    } else if (v.result) {
        ret = rid_respond_blob(r, 200, "application/json", v.result);
        v.result = NULL; /* consumed */
    } else if (rid_job_state_final(v.state)) {
        ret = rid_problem_pb(r, &v.problem);
    } else { /* the wait ended without a result: shutdown or the safety timeout */
        rid_engine_cancel(r->h->engine, r->job);
        ret = rid_engine_draining(r->h->engine)
                  ? rid_respond_503(r, 1)
                  : rid_problem(r, 503, "Service Unavailable", "",
                                "the computation did not finish in time");
    }
    rid_job_view_release(&v);
    return ret;
}

static void wake(void *ctx)
{
    MHD_resume_connection(ctx);
}

static double sync_wait_s(const rid_req *r)
{
    return 2 * r->h->cfg->job_deadline_s +
           60.0; /* a safety net: the job deadline comes first */
}

/* ---- waiting ------------------------------------------------------------------------- *
 * A waiting request holds one of --max-waiters slots (beyond it: GET ?wait_s answers the
 * status at once with Retry-After, POST /v1/predict is 503), its connection gets a
 * timeout longer than its wait (MHD's idle timeout must not drop it while suspended), and
 * its socket is watched: a client that leaves cancels its synchronous job, or ends its
 * wait. */

static int take_wait_slot(rid_req *r)
{
    if (atomic_fetch_add(&r->h->n_waiting, 1) >= r->h->cfg->max_waiters) {
        atomic_fetch_sub(&r->h->n_waiting, 1);
        return 0;
    }
    r->wait_slot = 1;
    return 1;
}

static void set_timeout(rid_req *r, double wait_s)
{
    MHD_set_connection_option(r->c, MHD_CONNECTION_OPTION_TIMEOUT,
                              (unsigned int)(wait_s + 1.0) + r->h->cfg->conn_timeout_s);
}

/* The wait is over (resumed: restore = 1, or the request ended); idempotent. */
static void end_wait(rid_req *r, int restore)
{
    rid_watch_remove(r->h->watch, &r->watched);
    if (r->wait_slot) {
        r->wait_slot = 0;
        atomic_fetch_sub(&r->h->n_waiting, 1);
        if (restore) {
            set_timeout(r, -1.0); /* back to --connection-timeout-s */
        }
    }
}

/* Removes r's waiter from where it waits (see rid_engine_unwait). */
static int req_unwait(rid_req *r)
{
    if (is_inventory_route(r)) {
        return r->h->inventories && rid_inventories_unwait(r->h->inventories, &r->waiter);
    }
    return rid_engine_unwait(r->h->engine, &r->waiter);
}

/* On the watch thread: the client of a suspended request closed its connection. */
static void client_gone(rid_watched *w)
{
    rid_req *r = (rid_req *)((char *)w - offsetof(rid_req, watched));
    rid_metrics_client_gone(r->sync);
    if (r->sync) {
        rid_engine_cancel(r->h->engine, r->job); /* its waiter is then woken */
    } else if (req_unwait(r)) {
        MHD_resume_connection(r->c); /* answered to nobody; the request ends */
    }
}

static void watch_client(rid_req *r)
{
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(r->c, MHD_CONNECTION_INFO_CONNECTION_FD);
    if (ci) {
        rid_watch_add(r->h->watch, &r->watched, ci->connect_fd, client_gone);
    }
}

static enum MHD_Result send_inv_status(rid_req *r, unsigned status, int with_location,
                                       int retry);

/* GET ...?wait_s: suspends the connection, then waits for r->job (suspending before
 * registering: a resume can never precede its suspend). A prediction job waits in the
 * engine, an inventory in the inventory store (the same waiter). */
static enum MHD_Result start_wait(rid_req *r, double timeout_s)
{
    int inv = is_inventory_route(r);
    if (!take_wait_slot(r)) {
        return inv ? send_inv_status(r, 200, 0, 1) : send_status_h(r, r->job, 200, 0, 1);
    }
    set_timeout(r, timeout_s);
    MHD_suspend_connection(r->c);
    r->phase = PH_WAITING;
    r->pending = PEND_STATUS;
    watch_client(r); /* before the waiter: r is certainly alive here */
    if ((inv ? rid_inventories_wait(r->h->inventories, &r->waiter, r->job, timeout_s, wake,
                                    r->c)
             : rid_engine_wait(r->h->engine, &r->waiter, r->job, timeout_s, wake, r->c)) != 0) {
        MHD_resume_connection(r->c); /* already final: the handler runs again at once */
    }
    return MHD_YES;
}

/* ---- inventories (issue 8) ---------------------------------------------------------- *
 * The store is inventories.c, the body inv_upload.c; here only the HTTP side. Parsing the
 * upload and rendering a table page run on the parse pool, never on an HTTP thread. */

static enum MHD_Result send_inv_status(rid_req *r, unsigned status, int with_location,
                                       int retry)
{
    rid_strbuf b = {0};
    if (rid_inventories_status(r->h->inventories, r->job, &b) != 0) {
        return respond_unavailable(r);
    }
    size_t len;
    char *s = sb_take(&b, &len);
    if (!s) {
        return rid_problem(r, 500, "Internal error", "", "out of memory");
    }
    char loc[96];
    snprintf(loc, sizeof loc, RID_INVENTORIES_PATH "/%s", rid_job_id(r->job));
    /* one optional header: Location (202) or Retry-After (a refused wait) */
    const char *h1 =
        with_location ? MHD_HTTP_HEADER_LOCATION : (retry ? MHD_HTTP_HEADER_RETRY_AFTER : NULL);
    return rid_respond(r, status, "application/json", s, len, MHD_RESPMEM_MUST_FREE, h1,
                       with_location ? loc : "1", NULL);
}

/* Completion callbacks (callback.c): a named URL must lie under a --callback-allow prefix;
 * *state is then the job's "callback" member (malloc'd), NULL when none was named. */
static int callback_allowed(rid_req *r, const char *url, char **state)
{
    *state = NULL;
    return !url ||
           rid_callback_url(r->h->callbacks, url, r->upload ? "callback_url" : "/callback/url",
                            state, &r->pb) == 0;
}

/* On a parse thread: the body -> a validated inventory -> the store; then resumes. */
static void inv_parse_task(rid_task *t)
{
    rid_req *r = (rid_req *)((char *)t - offsetof(rid_req, task));
    ri_inventory *inv = NULL;
    char *url = NULL, *cb = NULL;
    memset(&r->pb, 0, sizeof r->pb);
    r->pending = PEND_PROBLEM;
    if (rid_inv_upload_parse(r->upload, r->body, r->len, &inv, &url, &r->pb) == 0 &&
        callback_allowed(r, url, &cb)) {
        r->submit_rc = rid_inventories_submit(r->h->inventories, inv, cb, &r->job);
        inv = NULL; /* stolen */
        r->pending = r->submit_rc == RID_SUBMIT_OK ? PEND_INV_ACCEPTED : PEND_REFUSED;
    }
    ri_inventory_free(&inv);
    free(url);
    free(cb);
    MHD_resume_connection(r->c);
}

static enum MHD_Result h_inv_submit(rid_req *r)
{
    if (!r->upload && rid_inv_upload_is_multipart(header(r, MHD_HTTP_HEADER_CONTENT_TYPE))) {
        return rid_problem(r, 422, "Invalid request", "/",
                           "the upload has no part \"joints\" (a file, required)");
    }
    return run_on_pool(r, inv_parse_task);
}

/* The formats of a table, in ri_inventory_format order: ?format= name, media type. */
static const struct inv_format {
    const char *name, *media, *ctype;
} inv_formats[] = {{"csv", "text/csv", "text/csv; charset=utf-8"},
                   {"geojson", "application/geo+json", "application/geo+json"},
                   {"json", "application/json", "application/json"}};
#define N_INV_FORMATS (sizeof inv_formats / sizeof inv_formats[0])

/* ?format= wins; else the first of the three media types Accept names; else JSON (also
 * for no Accept or * / *). Returns 0, or the status to refuse with (422, 406). */
static unsigned inv_format_of(rid_req *r)
{
    const char *q = MHD_lookup_connection_value(r->c, MHD_GET_ARGUMENT_KIND, "format");
    const char *a = header(r, MHD_HTTP_HEADER_ACCEPT);
    const char *best = NULL;
    r->fmt = RI_INV_JSON;
    for (size_t f = 0; f < N_INV_FORMATS; f++) {
        const char *at = a ? strstr(a, inv_formats[f].media) : NULL;
        if (q && strcmp(q, inv_formats[f].name) == 0) {
            r->fmt = (int)f;
            return 0;
        }
        if (!q && at && (!best || at < best)) {
            best = at;
            r->fmt = (int)f;
        }
    }
    if (q) {
        return 422;
    }
    return best || !a || strstr(a, "*/*") || strstr(a, "application/*") ? 0 : 406;
}

/* ?name= as a count: 0 if absent (*v unchanged) or valid, -1 if not a whole number >= lo. */
static int query_count(const rid_req *r, const char *name, size_t lo, size_t *v)
{
    const char *q = MHD_lookup_connection_value(r->c, MHD_GET_ARGUMENT_KIND, name);
    if (!q) {
        return 0;
    }
    char *end;
    errno = 0;
    unsigned long long x = strtoull(q, &end, 10);
    if (!*q || *q == '-' || *end || errno || x < lo) {
        return -1;
    }
    *v = (size_t)x;
    return 0;
}

/* On a pool thread: renders the requested page into a temporary file, then resumes. HEAD
 * renders nothing: only GET's checks and the row count (out_fd -1). (With the Redis engine
 * either may first fetch the result: not on an HTTP thread.) */
static void inv_table_task(rid_task *t)
{
    rid_req *r = (rid_req *)((char *)t - offsetof(rid_req, task));
    int fd = -1;
    const ri_inventory_table tb = (ri_inventory_table)r->table;
    const ri_inventory_format fmt = (ri_inventory_format)r->fmt;
    r->pending = PEND_INV_TABLE;
    if (r->method == RID_M_HEAD
            ? rid_inventories_table_rows(r->h->inventories, r->job, tb, fmt, &r->out_total,
                                         &r->pb) == 0
            : rid_inventories_table(r->h->inventories, r->job, tb, fmt, r->offset, r->limit,
                                    &fd, &r->out_size, &r->out_total, &r->pb) == 0) {
        r->out_fd = fd;
        r->has_out_fd = 1;
    }
    MHD_resume_connection(r->c);
}

/* The page's headers (GET and HEAD): X-Total-Count, and Link rel=next while rows follow;
 * then the file of a GET (fd >= 0, owned) or nothing (HEAD). */
static enum MHD_Result respond_page(rid_req *r, int fd)
{
    char total[32], link[256];
    snprintf(total, sizeof total, "%zu", r->out_total);
    int more = r->limit && r->offset + r->limit < r->out_total;
    snprintf(link, sizeof link,
             "<" RID_INVENTORIES_PATH "/%s/%s?offset=%zu&limit=%zu&format=%s>; rel=\"next\"",
             rid_job_id(r->job), inv_tables[r->table], r->offset + r->limit, r->limit,
             inv_formats[r->fmt].name);
    const char *ctype = inv_formats[r->fmt].ctype, *lk = more ? link : NULL;
    return fd < 0 ? rid_respond_head(r, 200, ctype, "X-Total-Count", total, "Link", lk, NULL)
                  : rid_respond_fd(r, 200, ctype, fd, r->out_size, "X-Total-Count", total,
                                   "Link", lk, NULL);
}

static enum MHD_Result send_inv_table(rid_req *r)
{
    if (!r->has_out_fd) {
        return rid_problem_pb(r, &r->pb);
    }
    r->has_out_fd = 0; /* the response owns it */
    return respond_page(r, r->out_fd);
}

/* The inventory of a sub-resource request, or NULL once a 404 or 409 is queued in *ret. */
static rid_job *find_done_inventory(rid_req *r, enum MHD_Result *ret)
{
    r->job = rid_inventories_find(r->h->inventories, r->id);
    if (!r->job && !rid_engine_ready(r->h->engine, NULL, 0)) {
        *ret = respond_unavailable(r); /* not known to be absent: the store is away */
        return NULL;
    }
    if (!r->job) {
        *ret = rid_problem(
            r, 404, "Not Found", "",
            "no inventory %.40s (unknown, or expired under the retention limits)", r->id);
        return NULL;
    }
    rid_job_state st = rid_inventories_state(r->h->inventories, r->job);
    if (st != RID_JOB_DONE) {
        *ret = rid_problem(r, 409, "Conflict", "",
                           "the inventory is %s: its results exist only when it is done",
                           rid_job_state_name(st));
        return NULL;
    }
    return r->job;
}

static enum MHD_Result h_inv_table(rid_req *r)
{
    unsigned refuse = inv_format_of(r);
    if (refuse) {
        return refuse == 422 ? rid_problem(r, 422, "Invalid request", "/format",
                                           "format must be json, csv or geojson")
                             : rid_problem(r, 406, "Not Acceptable", "",
                                           "a table is served as application/json, text/csv "
                                           "or application/geo+json");
    }
    if (query_count(r, "offset", 0, &r->offset) || query_count(r, "limit", 1, &r->limit)) {
        return rid_problem(r, 422, "Invalid request", "",
                           "offset must be a whole number >= 0 and limit one >= 1");
    }
    enum MHD_Result ret = MHD_YES;
    return find_done_inventory(r, &ret) ? run_on_pool(r, inv_table_task) : ret;
}

/* On a pool thread: one joint's document, then resumes. */
static void inv_joint_task(rid_task *t)
{
    rid_req *r = (rid_req *)((char *)t - offsetof(rid_req, task));
    r->pending = PEND_INV_JOINT;
    rid_inventories_joint(r->h->inventories, r->job, r->joint_id, &r->inv_doc, &r->pb);
    MHD_resume_connection(r->c);
}

static enum MHD_Result send_inv_joint(rid_req *r)
{
    if (!r->inv_doc) {
        return rid_problem_pb(r, &r->pb);
    }
    json_t *doc = r->inv_doc;
    r->inv_doc = NULL;
    return rid_respond_json(r, 200, doc, NULL);
}

static enum MHD_Result h_inv_joint(rid_req *r)
{
    enum MHD_Result ret = MHD_YES;
    return find_done_inventory(r, &ret) ? run_on_pool(r, inv_joint_task) : ret;
}

enum MHD_Result rid_route_resumed(rid_req *r)
{
    end_wait(r, 1);
    switch (r->pending) {
    case PEND_BUSY:
        return rid_respond_503(r, rid_engine_draining(r->h->engine));
    case PEND_PROBLEM:
        return rid_problem_pb(r, &r->pb);
    case PEND_REFUSED:
        if (r->submit_rc == RID_SUBMIT_NOMEM) {
            return rid_problem(r, 500, "Internal error", "", "out of memory");
        }
        if (r->submit_rc == RID_SUBMIT_UNAVAILABLE) {
            return respond_unavailable(r);
        }
        if (r->submit_rc == RID_SUBMIT_FULL && is_inventory_route(r)) {
            ri_api_problem pb;
            rid_problem_fill(&pb, 503, "Service Unavailable",
                             "%u inventories are already waiting to be computed "
                             "(--inventory-queue); retry later",
                             r->h->cfg->inventory_queue);
            return rid_problem_retry(r, &pb, "5");
        }
        return rid_respond_503(r, r->submit_rc == RID_SUBMIT_DRAINING);
    case PEND_ASYNC:
        return send_status(r, r->job, 202, 1);
    case PEND_SYNC:
        return send_sync(r);
    case PEND_CSV:
        return send_csv(r);
    case PEND_INV_ACCEPTED:
        return send_inv_status(r, 202, 1, 0);
    case PEND_INV_TABLE:
        return send_inv_table(r);
    case PEND_INV_JOINT:
        return send_inv_joint(r);
    default:
        return is_inventory_route(r) ? send_inv_status(r, 200, 0, 0)
                                     : send_status(r, r->job, 200, 0);
    }
}

/* The largest response a request may cause is bounded before anything is computed: the
 * API layer's upper estimate against --max-response-bytes (422 naming /output). */
static int response_too_large(rid_req *r, const ri_request *rq)
{
    double est = ri_request_response_bytes(rq);
    size_t max = r->h->cfg->max_response_bytes;
    if (est <= (double)max) {
        return 0;
    }
    rid_problem_fill(&r->pb, 422, "Response too large",
                     "the response to this request could take up to %.0f bytes (%zu cases, "
                     "estimated from their history samples and outputs), above "
                     "--max-response-bytes = %zu: set /output/history or /output/geometry to "
                     "false, lower /output/sample_rate_hz or send fewer cases",
                     est, ri_request_case_count(rq), max);
    snprintf(r->pb.pointer, sizeof r->pb.pointer, "/output");
    return 1;
}

/* On a parse thread, while the connection is suspended: parse and validate the body,
 * submit the job, then resume the connection (or, for /v1/predict, leave it suspended
 * until the job ends). */
/* The server's own member "callback" (a completion callback, callback.c): validated
 * against --callback-allow and taken out of root, which the API parser then sees without
 * it. 0 (*state: the callback's status member, malloc'd, or NULL when none was named) or
 * -1 with the problem in r->pb. */
static int take_callback(rid_req *r, json_t *root, char **state)
{
    json_t *m = json_is_object(root) ? json_object_get(root, "callback") : NULL;
    *state = NULL;
    if (!m) {
        return 0;
    }
    if (r->sync) {
        rid_problem_fill(&r->pb, 422, "Invalid request",
                         "a callback is for asynchronous jobs: submit to POST /v1/predictions");
        snprintf(r->pb.pointer, sizeof r->pb.pointer, "/callback");
        return -1;
    }
    if (rid_callback_member(r->h->callbacks, m, state, &r->pb) != 0) {
        return -1;
    }
    json_object_del(root, "callback");
    return 0;
}

/* Parses and validates the body into *rq; a named callback is taken out (*state), and
 * the bytes to store (*len) are then the body without it (malloc'd in *own), else r's own
 * bytes. here = 1 (on an HTTP thread): a body with a "sweep" (which may build a trajectory
 * per geometry) is left for the parse pool, returning 1. */
static int parse_body(rid_req *r, int here, ri_request **rq, char **state, char **own,
                      size_t *len)
{
    json_error_t jerr;
    const char *body = r->body ? r->body : "";
    json_t *root = json_loadb(body, r->len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, &jerr);
    *state = *own = NULL;
    *len = r->len;
    if (here && root && json_object_get(root, "sweep")) {
        json_decref(root);
        return 1;
    }
    if (!root) {
        return ri_api_parse(body, r->len, rq, &r->pb); /* its precise 400 */
    }
    int rc = take_callback(r, root, state);
    if (rc == 0) {
        rc = ri_api_parse_json(root, rq, &r->pb);
    }
    if (rc == 0 && *state) {
        *own = json_dumps(root, JSON_COMPACT | JSON_ENSURE_ASCII);
        *len = *own ? strlen(*own) : 0;
        if (!*own) {
            ri_request_free(rq);
            rid_problem_fill(&r->pb, 500, "Internal error", "out of memory");
            rc = -1;
        }
    }
    json_decref(root);
    return rc;
}

/* Parses and validates the body, checks the limits and submits the job; r->pending says
 * what to answer (PEND_SYNC: wait for r->job, *held: start it first). Returns 1 without
 * doing anything when here = 1 and the body is for the parse pool (see parse_body). */
static int parse_submit(rid_req *r, int here, int *held)
{
    size_t max_cases = r->sync ? r->h->cfg->sync_max_cases : r->h->cfg->max_cases;
    ri_request *rq = NULL;
    char *cb = NULL, *own = NULL;
    size_t len = 0;
    *held = 0;
    memset(&r->pb, 0, sizeof r->pb);
    r->pending = PEND_PROBLEM;
    int rc = parse_body(r, here, &rq, &cb, &own, &len);
    if (rc == 1) {
        return 1;
    }
    if (rc == 0) {
        size_t n = ri_request_case_count(rq);
        if (n > max_cases) {
            ri_request_free(&rq);
            if (r->sync) {
                rid_problem_fill(&r->pb, 422, "Too many cases",
                                 "POST /v1/predict computes at most %zu cases (this request "
                                 "has %zu); use POST /v1/predictions",
                                 max_cases, n);
            } else {
                rid_problem_fill(&r->pb, 422, "Too many cases",
                                 "a job may have at most %zu cases (this request has %zu)",
                                 max_cases, n);
            }
        } else if (response_too_large(r, rq)) {
            ri_request_free(&rq);
        } else {
            r->submit_rc =
                r->sync ? rid_engine_submit_sync(r->h->engine, rq, r->body, len, &r->job, held)
                        : rid_engine_submit(r->h->engine, rq, own ? own : r->body, len, 1, cb,
                                            &r->job);
            r->pending = r->submit_rc != RID_SUBMIT_OK ? PEND_REFUSED
                                                       : (r->sync ? PEND_SYNC : PEND_ASYNC);
        }
    }
    free(cb);
    free(own);
    return 0;
}

/* Waits for r's synchronous job, its connection suspended: 1 if it is resumed when the job
 * ends, 0 if the job is final already. */
static int wait_sync(rid_req *r)
{
    watch_client(r); /* first: once the waiter is registered, r may be gone */
    return rid_engine_wait(r->h->engine, &r->waiter, r->job, sync_wait_s(r), wake, r->c) == 0;
}

static void parse_task(rid_task *t)
{
    rid_req *r = (rid_req *)((char *)t - offsetof(rid_req, task));
    int held = 0;
    parse_submit(r, 0, &held);
    /* a single case is computed here when a worker slot is idle: no hand-off */
    if (r->pending == PEND_SYNC && !(held && rid_engine_start_held(r->h->engine, r->job, 0)) &&
        wait_sync(r)) {
        return; /* resumed when the job ends */
    }
    MHD_resume_connection(r->c);
}

/* POST /v1/predict on the HTTP thread that received it (--sync-inline-ms > 0, an engine
 * that holds synchronous single cases, a body without "sweep" of at most INLINE_MAX_BODY
 * bytes): parsed, computed in an idle worker slot and answered here, with no hand-off to
 * another thread and back. The case holds this thread for at most --sync-inline-ms (its
 * time domain is stopped then and computed again by a worker), the parse for one
 * geometry's trajectory, track fit and radiation model at most (each built once per
 * process, then cached). Anything else waits suspended as from the parse pool. 1 when the
 * body is for the parse pool after all. */
static int predict_here(rid_req *r, enum MHD_Result *ret)
{
    int held = 0;
    if (parse_submit(r, 1, &held) != 0) {
        return 1;
    }
    *ret = MHD_YES;
    if (r->pending == PEND_SYNC &&
        !(held &&
          rid_engine_start_held(r->h->engine, r->job, r->h->cfg->sync_inline_ms * 1e-3))) {
        set_timeout(r, sync_wait_s(r));
        MHD_suspend_connection(r->c);
        r->phase = PH_WAITING;
        if (!wait_sync(r)) {
            MHD_resume_connection(r->c); /* final already: the handler runs again at once */
        }
        return 0;
    }
    end_wait(r, 0); /* its --max-waiters slot; the connection's timeout is unchanged */
    *ret = rid_route_resumed(r);
    return 0;
}

/* POST: the body is parsed on the pool (never on an HTTP thread), except a synchronous
 * request that predict_here takes. */
static enum MHD_Result start_parse(rid_req *r, int sync)
{
    r->sync = sync;
    r->csv = sync && wants_csv(r);
    if (sync && !take_wait_slot(r)) {
        ri_api_problem pb;
        rid_problem_fill(&pb, 503, "Service Unavailable",
                         "%u requests are already waiting for their results (--max-waiters); "
                         "retry later, or submit to POST /v1/predictions and poll",
                         r->h->cfg->max_waiters);
        return rid_problem_retry(r, &pb, "1");
    }
    enum MHD_Result ret;
    if (sync && r->h->cfg->sync_inline_ms > 0 && r->h->engine->type->start_held &&
        r->len <= INLINE_MAX_BODY && predict_here(r, &ret) == 0) {
        return ret;
    }
    if (sync) {
        set_timeout(r, sync_wait_s(r));
    }
    r->task.run = parse_task;
    MHD_suspend_connection(r->c);
    r->phase = PH_WAITING;
    r->pending = PEND_BUSY;
    if (rid_pool_submit(r->h->parser, &r->task) != 0) {
        MHD_resume_connection(r->c); /* full or closed: answered 503 at once */
    }
    return MHD_YES;
}

static enum MHD_Result h_submit(rid_req *r)
{
    return start_parse(r, 0);
}

static enum MHD_Result h_predict(rid_req *r)
{
    return start_parse(r, 1);
}

static int parse_wait(rid_req *r, double *wait_s)
{
    const char *w = MHD_lookup_connection_value(r->c, MHD_GET_ARGUMENT_KIND, "wait_s");
    *wait_s = 0;
    if (!w) {
        return 0;
    }
    char *end;
    errno = 0;
    *wait_s = strtod(w, &end);
    return (end == w || *end || errno || !(*wait_s >= 0 && *wait_s <= MAX_WAIT_S)) ? -1 : 0;
}

static enum MHD_Result send_job(rid_req *r, int inventory, unsigned status)
{
    return inventory ? send_inv_status(r, status, 0, 0) : send_status(r, r->job, status, 0);
}

/* GET (?wait_s=) and DELETE of /v1/predictions/{id} and of /v1/inventories/{id}: one flow,
 * the job found in the engine or in the inventory store. */
static enum MHD_Result job_resource(rid_req *r, int inventory)
{
    const char *what = inventory ? "inventory" : "job";
    double wait_s = 0;
    if (r->method != RID_M_DELETE && parse_wait(r, &wait_s) != 0) {
        return rid_problem(r, 422, "Invalid request", "/wait_s",
                           "wait_s must be a number of seconds in [0, %g]", MAX_WAIT_S);
    }
    r->job = inventory ? rid_inventories_find(r->h->inventories, r->id)
                       : rid_engine_find(r->h->engine, r->id);
    if (!r->job && !rid_engine_ready(r->h->engine, NULL, 0)) {
        return respond_unavailable(r); /* not known to be absent: the store is away */
    }
    if (!r->job) {
        return rid_problem(r, 404, "Not Found", "",
                           "no %s %.40s (unknown, or expired under the retention limits)", what,
                           r->id);
    }
    r->csv = !inventory && wants_csv(r);
    if (r->method == RID_M_DELETE) {
        rid_job_state st = inventory ? rid_inventories_cancel(r->h->inventories, r->job)
                                     : rid_engine_cancel(r->h->engine, r->job);
        if (st == RID_JOB_DONE || st == RID_JOB_FAILED) {
            return rid_problem(r, 409, "Conflict", "", "the %s is already %s", what,
                               rid_job_state_name(st));
        }
        r->csv = 0;
        return send_job(r, inventory, st == RID_JOB_CANCELLED ? 200 : 202);
    }
    if (wait_s > 0) {
        return start_wait(r, wait_s);
    }
    return send_job(r, inventory, 200);
}

static enum MHD_Result h_job(rid_req *r)
{
    return job_resource(r, 0);
}

static enum MHD_Result h_inv_job(rid_req *r)
{
    return job_resource(r, 1);
}

/* ---- small documents --------------------------------------------------------------- */

static enum MHD_Result h_presets(rid_req *r)
{
    return rid_respond_json(r, 200, rid_presets_json(), NULL);
}

static enum MHD_Result h_openapi(rid_req *r)
{
    return rid_respond(r, 200, "application/json", (char *)rid_openapi_json,
                       rid_openapi_json_len, MHD_RESPMEM_PERSISTENT, NULL);
}

static enum MHD_Result h_healthz(rid_req *r)
{
    static const char ok[] = "{\"status\":\"ok\"}";
    return rid_respond(r, 200, "application/json", (char *)ok, sizeof ok - 1,
                       MHD_RESPMEM_PERSISTENT, NULL);
}

static enum MHD_Result h_readyz(rid_req *r)
{
    static const char ok[] = "{\"status\":\"ready\"}";
    if (rid_engine_draining(r->h->engine)) {
        return rid_respond_503(r, 1);
    }
    if (!rid_engine_ready(r->h->engine, NULL, 0)) {
        return respond_unavailable(r);
    }
    return rid_respond(r, 200, "application/json", (char *)ok, sizeof ok - 1,
                       MHD_RESPMEM_PERSISTENT, NULL);
}

static enum MHD_Result h_metrics(rid_req *r)
{
    rid_gauges g;
    rid_strbuf b = {0};
    rid_engine_gauges(r->h->engine, &g);
    rid_metrics_render(&b, &g);
    rid_engine_metrics(r->h->engine, &b);
    if (r->h->inventories) {
        rid_inventories_metrics(r->h->inventories, &b);
    }
    size_t len;
    char *s = sb_take(&b, &len);
    if (!s) {
        return rid_problem(r, 500, "Internal error", "", "out of memory");
    }
    return rid_respond(r, 200, "text/plain; version=0.0.4; charset=utf-8", s, len,
                       MHD_RESPMEM_MUST_FREE, NULL);
}

static enum MHD_Result h_static(rid_req *r)
{
    return rid_statics_serve(r);
}

void rid_route_done(rid_req *r)
{
    if (!r->h) {
        return; /* the request ended before its headers did: nothing started */
    }
    end_wait(r, 0);
    req_unwait(r);
    rid_job_unref(&r->job);
    rid_inv_upload_free(&r->upload);
    json_decref(r->inv_doc);
    r->inv_doc = NULL;
    if (r->has_out_fd && r->out_fd >= 0) {
        close(r->out_fd);
    }
    r->has_out_fd = 0;
    rid_blob_unref(&r->csv_src);
    free(r->csv_out);
    r->csv_out = NULL;
}
