/* engine.h — the job engine interface of railimpactd: a small table of functions
 * (rid_engine_type) behind which a job engine keeps jobs, computes their cases on worker
 * threads, stores results and wakes waiting requests. Two implementations, chosen at
 * start by --queue / RAILIMPACTD_QUEUE:
 *   absent or "memory"        engine_memory.c: one process, jobs in memory (default);
 *   redis://HOST:PORT[/DB]    engine_redis.c: Redis Streams shared by every replica.
 * routes.c and http.c talk to the engine only through the inline wrappers below, so the
 * JSON of every job is the same bytes whichever engine serves it.
 *
 * Objects. An engine embeds `rid_engine` as its first member (as redis' connections embed
 * `connection`); a job handle embeds `rid_job` first. Handles are reference-counted: every
 * function returning one gives the caller a reference, dropped with rid_job_unref(); the
 * engine's job_free is called on the last one. A handle is a local view of a job: with
 * Redis it holds the id and whatever the engine caches, not the job's authority.
 * Results are immutable byte buffers (rid_blob), shared by reference between the engine's
 * store and every response in flight; never copied to answer a GET.
 *
 * Threads. Every function may be called from any thread. Functions called on the HTTP
 * threads (find, view, cancel, wait, unwait, ready, gauges, metrics) never wait for a
 * computation; an engine with a remote store may do one round trip bounded by its own
 * timeout and must then answer "unavailable" rather than block. Waiters are woken from an
 * engine thread (worker, timer, or the store's notification thread). */
#ifndef RID_ENGINE_H
#define RID_ENGINE_H

#include <stdatomic.h>
#include <stddef.h>
#include <time.h>

#include "metrics.h"
#include "railimpact_api/api.h"
#include "railimpact_api/inventory.h"
#include "strbuf.h"

/* ---- job states ---------------------------------------------------------------------- */

typedef enum rid_job_state {
    RID_JOB_QUEUED = 0,
    RID_JOB_RUNNING,
    RID_JOB_DONE,
    RID_JOB_FAILED,
    RID_JOB_CANCELLED
} rid_job_state;

const char *rid_job_state_name(rid_job_state s);
int rid_job_state_final(rid_job_state s);

/* Monotonic clock, s. */
double rid_now(void);

/* ---- immutable shared bytes ------------------------------------------------------------ */

/* Bytes shared by reference (a result, a rendered CSV table): the concatenation of
 * n_parts parts, never written after creation. A result assembled from per-case encodings
 * is one part per case (no copy into one buffer); a Redis reply is one part. release(owner)
 * frees the storage (bytes and parts array) when the last reference goes. */
typedef struct rid_bytes {
    const char *data;
    size_t len;
} rid_bytes;

typedef struct rid_blob {
    atomic_uint refs;
    size_t len; /* total bytes */
    size_t n_parts;
    const rid_bytes *parts;
    rid_bytes one; /* the part of a one-part blob */
    void (*release)(void *owner);
    void *owner;
} rid_blob;

/* One part: takes s (malloc'd, len bytes), also on failure (NULL). */
rid_blob *rid_blob_new(char *s, size_t len);
/* Storage owned elsewhere (a Redis reply, an arena): parts[0..n) stay valid until
 * release(owner), which is called when the last reference goes, also when this fails. */
rid_blob *rid_blob_parts(const rid_bytes *parts, size_t n, void (*release)(void *owner),
                         void *owner);
rid_blob *rid_blob_ref(rid_blob *b);
void rid_blob_unref(rid_blob **b);
/* Copies up to n bytes from offset pos into out; returns the count (0 at the end). */
size_t rid_blob_read(const rid_blob *b, size_t pos, char *out, size_t n);

/* ---- configuration --------------------------------------------------------------------- */

struct rid_job;
struct rid_job_view;

typedef struct rid_engine_config {
    const char *queue;       /* --queue: NULL/"" or "memory", or redis://HOST:PORT[/DB] */
    unsigned workers;        /* case-computing threads of this process */
    unsigned queue_capacity; /* jobs waiting for a worker before submit refuses */
    unsigned retain_count, retain_seconds;
    size_t retain_bytes;
    double retain_min_s;       /* a finished job stays at least this long, or until fetched */
    double job_deadline_s;     /* wall time from the first case's start */
    double claim_idle_s;       /* redis: visibility timeout before XAUTOCLAIM; 0 = derived */
    unsigned max_deliveries;   /* redis: a case picked up more often is failed; 0 = 3 */
    unsigned inventory_retain; /* redis: finished inventories kept (count; age as jobs) */
    const char *inventory_tmp_dir; /* redis: the built inventories' record files (NULL: $TMPDIR
                                    * or /tmp); borrowed, must outlive the engine */
    /* Called once per job that named a callback, by the process and thread that made it
     * final (worker, or the caller of cancel/drain), with no engine lock held: j is
     * borrowed, v has state, progress, problem and callback (no result). The Redis engine
     * calls it again on another replica when the one delivering died (v->callback then has
     * the attempts so far, v->ended_ago_s is set). May be NULL. */
    void (*on_final)(void *ctx, struct rid_job *j, const struct rid_job_view *v);
    void *on_final_ctx;
} rid_engine_config;

/* ---- handles ----------------------------------------------------------------------------- */

typedef struct rid_engine rid_engine;
typedef struct rid_engine_type rid_engine_type;

struct rid_engine {
    const rid_engine_type *type;
};

/* Base of every engine's job handle (first member). */
typedef struct rid_job {
    rid_engine *engine;
    atomic_uint refs;
    char id[33]; /* 32 lower-case hex digits */
} rid_job;

/* Fills the base: one reference, the engine, a fresh random id. 0, or -1 (no entropy). */
int rid_job_base_init(rid_job *j, rid_engine *e);
rid_job *rid_job_ref(rid_job *j);
void rid_job_unref(rid_job **j);
static inline const char *rid_job_id(const rid_job *j)
{
    return j->id;
}

typedef enum rid_submit {
    RID_SUBMIT_OK = 0,
    RID_SUBMIT_FULL,        /* queue at capacity: 503, Retry-After */
    RID_SUBMIT_DRAINING,    /* shutting down: 503, retry elsewhere */
    RID_SUBMIT_UNAVAILABLE, /* the store cannot be reached: 503, Retry-After */
    RID_SUBMIT_NOMEM        /* 500 */
} rid_submit;

/* A job as a request sees it, at one instant. */
typedef struct rid_job_view {
    rid_job_state state;
    size_t done, total;     /* cases computed / cases in the request */
    int cancel_requested;   /* DELETE seen while running */
    rid_blob *result;       /* new reference when DONE (the JSON bytes), else NULL */
    ri_api_problem problem; /* when FAILED or CANCELLED */
    int unavailable;        /* the store could not be read now: answer 503 + Retry-After */
    char *callback;         /* malloc'd JSON of the "callback" member, or NULL (none named) */
    char *doc; /* on_final of an inventory: its status document (malloc'd), else NULL */
    double ended_ago_s; /* on_final of a callback taken over from a dead replica: the job
                         * ended this long ago (0: just now) */
} rid_job_view;

/* An inventory job (issue 8) as a request sees it, from an engine that computes them. */
typedef struct rid_inv_view {
    rid_job_state state;
    ri_inventory_progress prog;
    size_t joints, sections;
    int cancel_requested;
    char *summary; /* malloc'd JSON of its summary when DONE, else NULL */
    ri_api_problem problem;
    char *callback; /* malloc'd "callback" member, or NULL */
    int unavailable;
} rid_inv_view;
void rid_inv_view_release(rid_inv_view *v);

/* A done inventory held for its tables: the network and its result, reference-counted
 * (the engine keeps a few; a table being written holds one). */
typedef struct rid_inv_done {
    atomic_uint refs;
    char id[33];
    ri_inventory *inv;
    ri_inventory_result *result; /* borrows inv */
} rid_inv_done;
/* Takes inv and result (also on failure: NULL). */
rid_inv_done *rid_inv_done_new(const char *id, ri_inventory *inv, ri_inventory_result *result);
rid_inv_done *rid_inv_done_ref(rid_inv_done *d);
void rid_inv_done_unref(rid_inv_done **d);

/* Drops what a view holds (the result reference, the callback string). */
void rid_job_view_release(rid_job_view *v);

/* What a status document of a job carries beyond {"id","status","progress"}. */
enum {
    RID_DOC_CALLBACK = 1, /* "callback" (when one was named) */
    RID_DOC_ERROR = 2,    /* "error" of a failed or cancelled job */
    RID_DOC_RESULT = 4    /* "result" of a done job: left open, see below */
};
/* {"id","status","progress":{done,total}[,"cancel_requested"][,"callback"][,"result"|
 * "error"]}: the same bytes whichever engine serves the job. With RID_DOC_RESULT and a
 * result, the document is left open after "result": (*open = 1): the caller sends the
 * result bytes and "}" after it (the result is never copied). NULL if out of memory. */
char *rid_job_status_doc(const rid_job *j, const rid_job_view *v, unsigned what, size_t *len,
                         int *open);

/* A request waiting for a job; embedded in the caller's per-request context. The fields
 * are the engine's while registered. */
typedef void (*rid_wake_fn)(void *ctx);
typedef struct rid_waiter {
    struct rid_waiter *prev, *next;
    rid_job *job; /* borrowed: the caller holds a reference while registered */
    double deadline;
    rid_wake_fn fn;
    void *ctx;
    int registered;
} rid_waiter;

/* The waiters of one engine, for its own use: the engine holds its own lock around every
 * call except rid_wake_all, which runs the callbacks and is called unlocked. */
typedef struct rid_waitlist {
    rid_waiter *head;
    size_t n;
} rid_waitlist;

/* Registers w for job j until timeout_s from now. */
void rid_waitlist_add(rid_waitlist *l, rid_waiter *w, rid_job *j, double timeout_s,
                      rid_wake_fn fn, void *ctx);
/* Unlinks w if registered; returns whether it was. */
int rid_waitlist_remove(rid_waitlist *l, rid_waiter *w);
/* Unlinks the waiters of the job with this id (id non-NULL), or those whose deadline is
 * past now (id NULL), or all of them (all != 0); returns them as a list for rid_wake_all. */
rid_waiter *rid_waitlist_take(rid_waitlist *l, const char *id, int all, double now);
/* The earliest deadline of the list, or bound if that is earlier. */
double rid_waitlist_next_deadline(const rid_waitlist *l, double bound);
/* Calls every waiter's fn(ctx) of a list from rid_waitlist_take (unlocked). */
void rid_wake_all(rid_waiter *w);

/* CLOCK_MONOTONIC seconds as an absolute time for pthread_cond_timedwait. */
struct timespec rid_abs_time(double t_mono);
/* A problem with a status, a fixed title and a detail. */
void rid_problem_set(ri_api_problem *pb, int status, const char *title, const char *detail);
/* Appends pb as its problem+json object (status documents' "error"; "null" if out of
 * memory). */
void rid_problem_append(rid_strbuf *b, const ri_api_problem *pb);

struct rid_engine_type {
    const char *name; /* "memory", "redis" */
    /* Accepts a validated request. rq is stolen (even on refusal); body/len are its JSON
     * bytes (borrowed: an engine that hands cases to other processes stores them).
     * listed: 1 makes the job reachable by find() and subject to retention; 0 for
     * synchronous requests (the embedded engine keys its results' heads by short bodies,
     * heads.h). callback: the "callback" member's JSON (borrowed; NULL: none),
     * kept with the job, shown by view, replaced by set_callback, and the reason on_final
     * is called. On RID_SUBMIT_OK *out is a new reference. */
    rid_submit (*submit)(rid_engine *e, ri_request *rq, const char *body, size_t len,
                         int listed, const char *callback, rid_job **out);
    /* Optional (NULL: the engine's cases always run on its workers). A synchronous job of
     * rq (stolen, even on refusal), accepted but not started: the caller registers what it
     * must (its waiter, the client watch) and then calls start_held once, which computes a
     * single-case job on the calling thread when a worker slot is idle and no synchronous
     * job is queued (returns 1: the job is final), else queues it for the workers (returns 0:
     * wait for it as for any job). At most `workers` cases compute at once either way.
     * budget_s > 0 bounds the time the case may hold the calling thread: a case still
     * computing then is stopped and queued ahead of every other job, to be computed again
     * by a worker (returns 0). 0: no bound. */
    rid_submit (*submit_held)(rid_engine *e, ri_request *rq, const char *body, size_t len,
                              rid_job **out);
    int (*start_held)(rid_engine *e, rid_job *j, double budget_s);
    /* A listed job by id: a new reference, or NULL (unknown, evicted, or id malformed). */
    rid_job *(*find)(rid_engine *e, const char *id);
    /* Called by rid_job_unref on the last reference. */
    void (*job_free)(rid_job *j);
    void (*view)(rid_engine *e, rid_job *j, rid_job_view *v);
    /* Replaces the job's callback JSON (len bytes, borrowed) as its delivery progresses;
     * nothing if the job is gone. Called from the callback delivery thread. */
    void (*set_callback)(rid_engine *e, rid_job *j, const char *json, size_t len);
    /* DELETE: a queued job is cancelled now; a running one stops at its next stop check.
     * Returns the state after the call (final states are left unchanged). */
    rid_job_state (*cancel)(rid_engine *e, rid_job *j);
    /* Registers w: fn(ctx) is called exactly once, from an engine thread, when j is final,
     * timeout_s has passed, or release_waiters runs; w stays valid until then. Returns 0
     * when registered, 1 when not (j already final or shutting down: proceed at once). */
    int (*wait)(rid_engine *e, rid_waiter *w, rid_job *j, double timeout_s, rid_wake_fn fn,
                void *ctx);
    /* Removes w if still registered (fn is then never called): 1; 0 if it was not (fn
     * has been or is being called). */
    int (*unwait)(rid_engine *e, rid_waiter *w);
    /* 1 if submissions can be accepted now (the store is reachable); else 0 and a reason
     * for /readyz in why. Draining is reported separately. */
    int (*ready)(rid_engine *e, char *why, size_t why_cap);
    void (*set_draining)(rid_engine *e); /* refuse new jobs from now on */
    int (*draining)(rid_engine *e);
    /* Shutdown, step 1: refuse new jobs; give the cases in hand timeout_s, then stop or
     * hand back the rest and wait (bounded) for the workers. 0 if every worker became
     * idle, -1 if some case ignored the stop request. */
    int (*drain)(rid_engine *e, double timeout_s);
    void (*cut_drain)(rid_engine *e); /* ends the drain's grace period now */
    /* Shutdown, step 2: wakes every waiter and refuses new waits. */
    void (*release_waiters)(rid_engine *e);
    /* The common gauges of GET /metrics. */
    void (*gauges)(rid_engine *e, rid_gauges *g);
    /* Engine-specific lines of GET /metrics (Prometheus text, railimpactd_<engine>_...). */
    void (*metrics)(rid_engine *e, rid_strbuf *b);
    /* Joins every thread and frees the engine (after drain). */
    void (*free)(rid_engine *e);
    /* Inventories (optional: NULL in an engine that leaves them to inventories.c's own
     * runners). inv_submit: a validated inventory (borrowed) with its callback member
     * (borrowed, may be NULL); inv_find: an inventory job by id (find() never returns one,
     * inv_find never returns a prediction job); inv_view: its state (on an HTTP thread:
     * one round trip at most); inv_result: a done inventory's network and result, built
     * on first use (slow: never on an HTTP thread), a new reference, or NULL with *pb
     * (409 not done, 503 store unreachable, 500). cancel, wait and unwait take these jobs
     * too. */
    rid_submit (*inv_submit)(rid_engine *e, const ri_inventory *inv, const char *callback,
                             rid_job **out);
    rid_job *(*inv_find)(rid_engine *e, const char *id);
    void (*inv_view)(rid_engine *e, rid_job *j, rid_inv_view *v);
    rid_inv_done *(*inv_result)(rid_engine *e, rid_job *j, ri_api_problem *pb);
};

/* Opens the engine cfg->queue names. NULL on failure with a message in err (e.g. an
 * unknown scheme, or redis:// in a build without the Redis engine). */
rid_engine *rid_engine_open(const rid_engine_config *cfg, char *err, size_t err_cap);
/* Computes and encodes the Fig. 7 example of docs/api.md (80 km/h, no history) once in the
 * workspace wk (NULL: nothing), as the engines do for each of theirs before the daemon
 * listens: the first requests then do not pay what a process pays once, the first touches
 * of a workspace's pages and of the solver's and encoder's code, and the example joint's
 * trajectory (built into the API layer's cache). Counts in no metric of cases. */
void rid_engine_warm(ri_api_worker *wk);
void rid_engine_free(rid_engine **e);

/* ---- the calls routes.c and http.c make ------------------------------------------------ */

static inline rid_submit rid_engine_submit(rid_engine *e, ri_request *rq, const char *body,
                                           size_t len, int listed, const char *callback,
                                           rid_job **out)
{
    return e->type->submit(e, rq, body, len, listed, callback, out);
}
/* A synchronous request's job: held where the engine can run it on the caller's thread
 * (*held = 1: call rid_engine_start_held next), else submitted as usual. */
static inline rid_submit rid_engine_submit_sync(rid_engine *e, ri_request *rq, const char *body,
                                                size_t len, rid_job **out, int *held)
{
    *held = e->type->submit_held != NULL && ri_request_case_count(rq) == 1;
    return *held ? e->type->submit_held(e, rq, body, len, out)
                 : e->type->submit(e, rq, body, len, 0, NULL, out);
}
static inline int rid_engine_start_held(rid_engine *e, rid_job *j, double budget_s)
{
    return e->type->start_held(e, j, budget_s);
}
static inline rid_job *rid_engine_find(rid_engine *e, const char *id)
{
    return e->type->find(e, id);
}
static inline void rid_engine_view(rid_engine *e, rid_job *j, rid_job_view *v)
{
    e->type->view(e, j, v);
}
static inline void rid_engine_set_callback(rid_engine *e, rid_job *j, const char *json,
                                           size_t len)
{
    e->type->set_callback(e, j, json, len);
}
static inline rid_job_state rid_engine_cancel(rid_engine *e, rid_job *j)
{
    return e->type->cancel(e, j);
}
static inline int rid_engine_wait(rid_engine *e, rid_waiter *w, rid_job *j, double timeout_s,
                                  rid_wake_fn fn, void *ctx)
{
    return e->type->wait(e, w, j, timeout_s, fn, ctx);
}
static inline int rid_engine_unwait(rid_engine *e, rid_waiter *w)
{
    return e->type->unwait(e, w);
}
static inline int rid_engine_ready(rid_engine *e, char *why, size_t why_cap)
{
    return e->type->ready(e, why, why_cap);
}
static inline void rid_engine_set_draining(rid_engine *e)
{
    e->type->set_draining(e);
}
static inline int rid_engine_draining(rid_engine *e)
{
    return e->type->draining(e);
}
static inline int rid_engine_drain(rid_engine *e, double timeout_s)
{
    return e->type->drain(e, timeout_s);
}
static inline void rid_engine_cut_drain(rid_engine *e)
{
    e->type->cut_drain(e);
}
static inline void rid_engine_release_waiters(rid_engine *e)
{
    e->type->release_waiters(e);
}
static inline void rid_engine_gauges(rid_engine *e, rid_gauges *g)
{
    e->type->gauges(e, g);
}
static inline void rid_engine_metrics(rid_engine *e, rid_strbuf *b)
{
    if (e->type->metrics) {
        e->type->metrics(e, b);
    }
}

/* ---- implementations ----------------------------------------------------------------------
 */

rid_engine *rid_engine_memory_new(const rid_engine_config *cfg, char *err, size_t err_cap);
#ifdef RID_WITH_REDIS
rid_engine *rid_engine_redis_new(const rid_engine_config *cfg, char *err, size_t err_cap);
#endif

#endif
