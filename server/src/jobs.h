/* jobs.h — the job engine of railimpactd: a bounded FIFO of jobs, worker threads that
 * take cases from the head job (so a sweep's cases spread over all workers), a job table
 * for GET/DELETE with retention limits, and waiters (suspended HTTP requests) woken when
 * a job reaches a final state or their deadline passes.
 *
 * Threads: every function may be called from any thread; one mutex guards the engine.
 * HTTP threads never block here (no wait on a full queue: submit refuses instead).
 * Ownership: rid_job and rid_blob are reference-counted; functions returning one give the
 * caller a reference, released with rid_job_unref / rid_blob_unref. */
#ifndef RID_JOBS_H
#define RID_JOBS_H

#include <stdatomic.h>
#include <stddef.h>

#include "railimpact_api/api.h"

typedef enum rid_job_state {
    RID_JOB_QUEUED = 0,
    RID_JOB_RUNNING,
    RID_JOB_DONE,
    RID_JOB_FAILED,
    RID_JOB_CANCELLED
} rid_job_state;

const char *rid_job_state_name(rid_job_state s);
int rid_job_state_final(rid_job_state s);

/* Immutable bytes shared between the job table and responses in flight. */
typedef struct rid_blob {
    atomic_uint refs;
    size_t len;
    char *data; /* NUL-terminated, owned (from ri_api_dumps) */
} rid_blob;

void rid_blob_unref(rid_blob **b);

typedef struct rid_jobs_config {
    unsigned workers, queue_capacity;
    unsigned retain_count, retain_seconds;
    size_t retain_bytes;
    double job_deadline_s; /* wall time from the first case's start */
} rid_jobs_config;

typedef struct rid_jobs rid_jobs;
typedef struct rid_job rid_job;

/* Starts the workers and the timer thread. NULL on failure (message on stderr). */
rid_jobs *rid_jobs_new(const rid_jobs_config *cfg);
/* Joins every thread and frees all jobs. Call after rid_jobs_drain(). */
void rid_jobs_free(rid_jobs **e);

typedef enum rid_submit {
    RID_SUBMIT_OK = 0,
    RID_SUBMIT_FULL,     /* queue at capacity: 503 */
    RID_SUBMIT_DRAINING, /* shutting down: 503 */
    RID_SUBMIT_NOMEM
} rid_submit;

/* Queues rq (stolen, even on refusal). listed: 1 puts the job in the table (GET/DELETE by
 * id, retention); 0 for synchronous requests. On RID_SUBMIT_OK *out is a new reference. */
rid_submit rid_jobs_submit(rid_jobs *e, ri_request *rq, int listed, rid_job **out);

/* Looks up a listed job; a new reference or NULL. */
rid_job *rid_jobs_find(rid_jobs *e, const char *id);
void rid_job_unref(rid_jobs *e, rid_job **j);
const char *rid_job_id(const rid_job *j); /* 32 hex digits, valid while referenced */

typedef struct rid_job_view {
    rid_job_state state;
    size_t done, total;     /* cases computed / cases in the request */
    int cancel_requested;   /* DELETE seen while running */
    rid_blob *result;       /* new reference when DONE, else NULL */
    ri_api_problem problem; /* when FAILED or CANCELLED */
} rid_job_view;

void rid_job_view_get(rid_jobs *e, rid_job *j, rid_job_view *v);

/* DELETE: a queued job is cancelled now; a running one stops at its next stop check.
 * Returns the state after the call (final states are left unchanged). */
rid_job_state rid_jobs_cancel(rid_jobs *e, rid_job *j);

/* A request waiting for a job; embedded in the caller's per-request context. */
typedef void (*rid_wake_fn)(void *ctx);
typedef struct rid_waiter {
    struct rid_waiter *prev, *next;
    rid_job *job; /* borrowed: the caller holds a reference while registered */
    double deadline;
    rid_wake_fn fn;
    void *ctx;
    int registered;
} rid_waiter;

/* Registers w: fn(ctx) will be called exactly once, from some engine thread, when j is
 * final, timeout_s has passed, or the engine releases all waiters at shutdown; w must
 * stay valid until then. Returns 0 when registered, 1 when it was not (j already final
 * or shutting down: the caller proceeds at once). */
int rid_jobs_wait(rid_jobs *e, rid_waiter *w, rid_job *j, double timeout_s, rid_wake_fn fn,
                  void *ctx);
/* Removes w if still registered (fn is then never called). */
void rid_jobs_unwait(rid_jobs *e, rid_waiter *w);

/* Shutdown, step 1: refuse new jobs (readyz → 503); give accepted jobs timeout_s to
 * finish, then cancel the rest and wait (bounded) for the workers. 0 if every worker
 * became idle, -1 if some case ignored the stop request. */
int rid_jobs_drain(rid_jobs *e, double timeout_s);
/* Ends the drain's grace period now (second signal). */
void rid_jobs_cut_drain(rid_jobs *e);
/* Shutdown, step 2: wakes every waiter and refuses new waits. */
void rid_jobs_release_waiters(rid_jobs *e);

int rid_jobs_draining(rid_jobs *e);
void rid_jobs_set_draining(rid_jobs *e);

typedef struct rid_gauges rid_gauges;
void rid_jobs_gauges(rid_jobs *e, rid_gauges *g);

/* Monotonic clock, s. */
double rid_now(void);

#endif
