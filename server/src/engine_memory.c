/* engine_memory.c — the embedded job engine (the default, --queue memory): a bounded FIFO
 * of jobs, worker threads that take cases from the head job (so a sweep's cases spread
 * over all workers), a job table for GET/DELETE with retention limits, and waiters
 * (suspended HTTP requests) woken when a job reaches a final state or their deadline
 * passes. It implements engine.h; nothing survives the process.
 *
 * Design. One mutex (e->mu) guards the queue, the table, every job's mutable fields and
 * the waiter list; nothing slow ever runs under it (cases are computed, responses
 * assembled and serialised, and waiters woken, with the mutex released).
 *  - Queue: jobs with undispatched cases, the synchronous ones (POST /v1/predict, unlisted)
 *    ahead of the asynchronous ones, FIFO within each class: a synchronous request waits
 *    for the cases computing now and for earlier synchronous requests, never behind the
 *    queued cases of asynchronous jobs (qsync: the last synchronous job in the queue). A
 *    worker takes case next_case++ of the head job and pops the job when its last case is
 *    dispatched, so the cases of a sweep run on all workers at once; a synchronous job that
 *    arrives meanwhile goes before the sweep's remaining cases. Capacity counts
 *    asynchronous jobs in the queue; submit never waits.
 *  - Slots: --workers of them, each with its ri_api_worker; a case computes in a slot it
 *    takes under mu. Workers take them, and so does the thread of a synchronous single case
 *    when one is idle and no synchronous job is queued (submit_held/start_held: it is
 *    computed where it was parsed, no hand-off), so at most --workers cases compute at once
 *    either way.
 *  - Each case is encoded to its JSON bytes by the worker that computed it (the json_t
 *    tree is freed at once), so a job never holds the trees of all its cases. A job ends
 *    when `finished` (computed, failed or skipped cases) reaches `total`; the thread that
 *    makes it so finalises it outside the mutex — the result is a multi-part blob
 *    `{"model":…,"cases":[` case0 `,` case1 … `]}` over the per-case bytes, no copy (the
 *    same bytes as ri_api_dumps of ri_api_response) — or records the failure or the
 *    cancellation, then publishes the final state.
 *  - Cancellation and deadlines are cooperative: the stop callback handed to
 *    ri_api_run_case reads the job's cancel flag, the engine's abort flag and the clock.
 *  - Table: chained hash of listed jobs by id. Finished listed jobs sit on a list in
 *    finishing order; the oldest are evicted past the count or bytes limits — except a
 *    done job whose result nobody has fetched yet and that is younger than retain_min_s
 *    (a poller must see its result even when it alone exceeds the bytes limit) — and
 *    every job past the age limit.
 *  - The head of a result (`{"model":…,"cases":[`, the model echo encoded) is kept per
 *    short request body (heads.h): a repeated request copies it instead of encoding it.
 *  - Memory: freeing a large result leaves glibc's heaps holding the pages; when more than
 *    TRIM_BYTES were freed the timer thread calls malloc_trim(0) to give them back.
 *  - Timer thread: once a second (or at the next waiter deadline) wakes the waiters whose
 *    deadline passed, applies the retention limits and trims. A new waiter wakes it only
 *    when due before its next round (a synchronous request's safety net never is), so a
 *    request costs the timer no context switch.
 * References: the table, the queue, every running case and every HTTP request hold one. */
#include "engine.h"

#include <malloc.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "callback.h"
#include "heads.h"
#include "metrics.h"

#define N_BUCKETS 1024
#define TRIM_BYTES ((size_t)4 << 20)

/* Bytes of results freed since the last malloc_trim (any thread frees; the timer trims). */
static atomic_size_t freed_since_trim;

typedef struct mem_job mem_job;
struct mem_job {
    rid_job base;   /* first: id and references */
    ri_request *rq; /* owned until finalised */
    char **enc;     /* enc[i]: case i's JSON bytes (NULL until computed); owned until final */
    size_t *enc_len;
    size_t total, next_case, finished, done_ok;
    rid_job_state state;
    atomic_int cancel;   /* DELETE or shutdown */
    int cancel_shutdown; /* the cancel came from the drain */
    atomic_int halt;     /* a case failed: problem holds the first failure */
    int deadline_hit;
    ri_api_problem problem;
    double t_accept, t_start, deadline, t_final;
    rid_blob *result; /* when DONE */
    int listed, in_queue;
    int held;       /* submitted by mem_submit_held, not yet started */
    int fetched;    /* a request has been given the result */
    char *callback; /* the "callback" member's JSON (callback.c), or NULL */
    char *body;     /* the request's bytes (at most RID_HEADS_MAX_BODY), or NULL */
    size_t body_len;
    mem_job *qnext;         /* queue */
    mem_job *hnext;         /* hash chain */
    mem_job *fprev, *fnext; /* finished list */
};

typedef struct mem_engine {
    rid_engine base; /* first */
    rid_engine_config cfg;
    pthread_mutex_t mu;
    pthread_cond_t work_cv;  /* queue not empty / stopping */
    pthread_cond_t idle_cv;  /* active reached 0 */
    pthread_cond_t timer_cv; /* a waiter due before timer_next / stopping */
    double timer_next;       /* when the timer thread wakes next (it wakes at least 1/s) */
    mem_job *qhead, *qtail;
    mem_job *qsync; /* the last synchronous job of the queue (they come first), or NULL */
    size_t qlen, queued_cases, active, busy;
    size_t qlisted; /* listed (asynchronous) jobs among qlen: what --queue-capacity bounds */
    mem_job *buckets[N_BUCKETS];
    size_t n_listed;
    mem_job *fhead, *ftail; /* finished, oldest first */
    size_t n_finished, finished_bytes;
    rid_waitlist waiters;
    atomic_int draining, abort_all, drain_cut;
    int stop_threads, no_waits;
    pthread_t *threads;
    size_t n_threads;
    ri_api_worker **wk_free; /* idle case workspaces (cfg.workers; NULL: allocation failed) */
    size_t n_wk_free;
    rid_heads *heads; /* results' heads by request body (NULL: not cached) */
    pthread_t timer;
    int timer_started;
} mem_engine;

/* ---- job lifetime ---------------------------------------------------------------- */

static void free_cases(mem_job *j)
{
    for (size_t i = 0; j->enc && i < j->total; i++) {
        free(j->enc[i]);
    }
    free(j->enc);
    free(j->enc_len);
    j->enc = NULL;
    j->enc_len = NULL;
}

static void job_free(rid_job *base)
{
    mem_job *j = (mem_job *)base;
    ri_request_free(&j->rq);
    free_cases(j);
    rid_blob_unref(&j->result);
    free(j->callback);
    free(j->body);
    free(j);
}

/* Drops n references of j, which the caller owns. */
static void job_unref_n(mem_job *j, unsigned n)
{
    if (atomic_fetch_sub(&j->base.refs, n) == n) {
        job_free(&j->base);
    }
}

static void job_unref(mem_job **j)
{
    if (*j) {
        job_unref_n(*j, 1);
    }
    *j = NULL;
}

static mem_job *job_ref(mem_job *j)
{
    atomic_fetch_add(&j->base.refs, 1);
    return j;
}

static size_t bucket_of(const char *id)
{
    size_t h = 1469598103934665603ull;
    for (const char *p = id; *p; p++) {
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    }
    return h % N_BUCKETS;
}

/* ---- table and retention (mu held) ------------------------------------------------ */

static void table_insert(mem_engine *e, mem_job *j)
{
    size_t b = bucket_of(j->base.id);
    j->hnext = e->buckets[b];
    e->buckets[b] = job_ref(j);
    e->n_listed++;
}

static void table_remove(mem_engine *e, mem_job *j)
{
    mem_job **pp = &e->buckets[bucket_of(j->base.id)];
    while (*pp && *pp != j) {
        pp = &(*pp)->hnext;
    }
    if (*pp) {
        *pp = j->hnext;
        e->n_listed--;
    }
}

static size_t job_bytes(const mem_job *j)
{
    return j->result ? j->result->len : 0;
}

/* Takes j off the finished list and out of the table; the table's reference passes to
 * the caller, who drops it after unlocking. */
static mem_job *evict(mem_engine *e, mem_job *j)
{
    if (j->fprev) {
        j->fprev->fnext = j->fnext;
    } else {
        e->fhead = j->fnext;
    }
    if (j->fnext) {
        j->fnext->fprev = j->fprev;
    } else {
        e->ftail = j->fprev;
    }
    j->fprev = j->fnext = NULL;
    e->n_finished--;
    e->finished_bytes -= job_bytes(j);
    table_remove(e, j);
    return j;
}

/* A done job nobody has fetched yet stays retain_min_s whatever the count and bytes. */
static int protected_job(const mem_engine *e, const mem_job *j, double now)
{
    return j->result && !j->fetched && now - j->t_final < e->cfg.retain_min_s;
}

/* The next finished job to evict, or NULL: the oldest past the age limit, else, while
 * over the count or bytes limits, the oldest that is not protected. */
static mem_job *next_eviction(const mem_engine *e, double now)
{
    mem_job *j = e->fhead;
    if (!j || now - j->t_final > (double)e->cfg.retain_seconds) {
        return j;
    }
    if (e->n_finished <= e->cfg.retain_count && e->finished_bytes <= e->cfg.retain_bytes) {
        return NULL;
    }
    while (j && protected_job(e, j, now)) {
        j = j->fnext;
    }
    return j;
}

/* Evicts under mu into *out (at most cap jobs); the caller unrefs them unlocked. */
static size_t evict_due(mem_engine *e, mem_job **out, size_t cap)
{
    size_t n = 0;
    double now = rid_now();
    mem_job *j;
    while (n < cap && (j = next_eviction(e, now)) != NULL) {
        out[n++] = evict(e, j);
    }
    return n;
}

/* Gives freed heap pages back to the system once enough result bytes were freed. */
static void trim_if_due(void)
{
    if (atomic_load(&freed_since_trim) >= TRIM_BYTES) {
        atomic_store(&freed_since_trim, 0);
        malloc_trim(0);
    }
}

static void unref_all(mem_job **v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        job_unref(&v[i]);
    }
}

/* ---- queue (mu held) ---------------------------------------------------------------- */

static void queue_remove(mem_engine *e, mem_job *j)
{
    mem_job *prev = NULL, *p = e->qhead;
    while (p && p != j) {
        prev = p;
        p = p->qnext;
    }
    if (!p) {
        return;
    }
    if (prev) {
        prev->qnext = j->qnext;
    } else {
        e->qhead = j->qnext;
    }
    if (e->qtail == j) {
        e->qtail = prev;
    }
    if (e->qsync == j) {
        e->qsync = prev; /* synchronous jobs lead the queue: prev is one, or NULL */
    }
    j->qnext = NULL;
    j->in_queue = 0;
    e->qlen--;
    e->qlisted -= j->listed != 0;
}

/* ---- waiters ----------------------------------------------------------------------- */

static int mem_wait(rid_engine *base, rid_waiter *w, rid_job *job, double timeout_s,
                    rid_wake_fn fn, void *ctx)
{
    mem_engine *e = (mem_engine *)base;
    mem_job *j = (mem_job *)job;
    pthread_mutex_lock(&e->mu);
    if (e->no_waits || rid_job_state_final(j->state)) {
        pthread_mutex_unlock(&e->mu);
        return 1;
    }
    rid_waitlist_add(&e->waiters, w, job, timeout_s, fn, ctx);
    if (w->deadline < e->timer_next) { /* else the timer sees it in time: no wake-up */
        pthread_cond_signal(&e->timer_cv);
    }
    pthread_mutex_unlock(&e->mu);
    return 0;
}

static int mem_unwait(rid_engine *base, rid_waiter *w)
{
    mem_engine *e = (mem_engine *)base;
    pthread_mutex_lock(&e->mu);
    int was = rid_waitlist_remove(&e->waiters, w);
    pthread_mutex_unlock(&e->mu);
    return was;
}

static void mem_release_waiters(rid_engine *base)
{
    mem_engine *e = (mem_engine *)base;
    pthread_mutex_lock(&e->mu);
    e->no_waits = 1;
    rid_waiter *w = rid_waitlist_take(&e->waiters, NULL, 1, 0);
    pthread_mutex_unlock(&e->mu);
    rid_wake_all(w);
}

/* ---- finalisation ------------------------------------------------------------------- */

static rid_job_outcome outcome_of(rid_job_state s)
{
    return s == RID_JOB_DONE ? RID_OUT_DONE
                             : (s == RID_JOB_FAILED ? RID_OUT_FAILED : RID_OUT_CANCELLED);
}

/* The storage behind a result blob: the document's head, the per-case bytes (taken over
 * from the job) and the parts over them. */
typedef struct mem_result {
    char *head; /* {"model":…,"cases":[ */
    char **enc;
    size_t n, bytes;
    rid_bytes parts[]; /* 2 n + 1 */
} mem_result;

static void result_release(void *owner)
{
    mem_result *m = owner;
    free(m->head);
    for (size_t i = 0; i < m->n; i++) {
        free(m->enc[i]);
    }
    free(m->enc);
    atomic_fetch_add(&freed_since_trim, m->bytes);
    free(m);
}

/* The bytes of ri_api_response(rq, []) up to its empty case array, `{"model":…,"cases":[`,
 * so that head + cases joined by "," + "]}" are the bytes of the whole document. */
static char *encode_head(const ri_request *rq, size_t *len)
{
    json_t *none = json_array();
    json_t *shell = none ? ri_api_response(rq, none) : NULL;
    char *s = shell ? ri_api_dumps(shell) : NULL;
    json_decref(shell);
    json_decref(none);
    size_t n = s ? strlen(s) : 0;
    if (n < 3 || strcmp(s + n - 3, "[]}") != 0) {
        free(s);
        return NULL;
    }
    s[n - 2] = '\0'; /* keeps the '[' */
    *len = n - 2;
    return s;
}

/* j's head: the one stored for its request's bytes, else encoded (and stored). */
static char *result_head(mem_engine *e, const mem_job *j, size_t *len)
{
    char *s = j->body ? rid_heads_get(e->heads, j->body, j->body_len, len) : NULL;
    if (!s && (s = encode_head(j->rq, len)) != NULL && j->body) {
        rid_heads_put(e->heads, j->body, j->body_len, s, *len);
    }
    return s;
}

/* The result of a job whose cases are all computed; takes over j->enc. NULL if out of
 * memory. */
static rid_blob *assemble(mem_engine *e, mem_job *j)
{
    size_t n = j->total, head_len = 0;
    mem_result *m = calloc(1, sizeof *m + (2 * n + 1) * sizeof m->parts[0]);
    char *head = m ? result_head(e, j, &head_len) : NULL;
    if (!head) {
        free(m);
        return NULL;
    }
    m->head = head;
    m->enc = j->enc;
    m->n = n;
    j->enc = NULL;
    size_t k = 0;
    m->parts[k++] = (rid_bytes){head, head_len};
    for (size_t i = 0; i < n; i++) {
        if (i > 0) {
            m->parts[k++] = (rid_bytes){",", 1};
        }
        m->parts[k++] = (rid_bytes){m->enc[i], j->enc_len[i]};
    }
    m->parts[k++] = (rid_bytes){"]}", 2};
    rid_blob *b = rid_blob_parts(m->parts, k, result_release, m);
    if (b) {
        m->bytes = b->len;
    }
    return b;
}

/* Builds the result or the failure of a job whose cases have all ended. Runs unlocked:
 * no other thread touches rq or cases once finished == total. */
static rid_job_state build_final(mem_engine *e, mem_job *j, rid_blob **result,
                                 ri_api_problem *pb)
{
    if (atomic_load(&j->cancel)) {
        rid_problem_set(pb, j->cancel_shutdown ? 503 : 409, "Cancelled",
                        j->cancel_shutdown
                            ? "the job was cancelled because the server shut down"
                            : "the job was cancelled by DELETE");
        return RID_JOB_CANCELLED;
    }
    if (atomic_load(&j->halt)) {
        *pb = j->problem;
        return RID_JOB_FAILED;
    }
    *result = assemble(e, j);
    if (!*result) {
        rid_problem_set(pb, 500, "Internal error", "the response could not be assembled");
        return RID_JOB_FAILED;
    }
    return RID_JOB_DONE;
}

/* Hands a job that named a callback to on_final (mu NOT held). */
static void announce(mem_engine *e, mem_job *j, rid_job_state st, const ri_api_problem *pb)
{
    rid_job_view v;
    memset(&v, 0, sizeof v);
    v.state = st;
    v.total = j->total;
    v.problem = *pb;
    pthread_mutex_lock(&e->mu);
    v.done = j->done_ok;
    v.callback = j->callback ? strdup(j->callback) : NULL;
    pthread_mutex_unlock(&e->mu);
    if (v.callback) {
        e->cfg.on_final(e->cfg.on_final_ctx, &j->base, &v);
    }
    rid_job_view_release(&v);
}

/* Called by the thread whose update made finished == total (mu NOT held). Consumes the
 * caller's reference to j. */
static void finalize(mem_engine *e, mem_job *j)
{
    rid_blob *result = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    rid_job_state st = build_final(e, j, &result, &pb);
    ri_request_free(&j->rq);
    free_cases(j);

    mem_job *evicted[16];
    size_t n_ev = 0;
    pthread_mutex_lock(&e->mu);
    j->state = st;
    j->result = result;
    j->problem = pb;
    j->t_final = rid_now();
    double latency = j->t_final - j->t_accept;
    if (j->listed) {
        j->fprev = e->ftail;
        j->fnext = NULL;
        if (e->ftail) {
            e->ftail->fnext = j;
        } else {
            e->fhead = j;
        }
        e->ftail = j;
        e->n_finished++;
        e->finished_bytes += job_bytes(j);
        n_ev = evict_due(e, evicted, 16);
    }
    rid_waiter *w = rid_waitlist_take(&e->waiters, j->base.id, 0, 0);
    if (--e->active == 0) {
        pthread_cond_broadcast(&e->idle_cv);
    }
    pthread_mutex_unlock(&e->mu);

    rid_metrics_job(outcome_of(st), latency);
    rid_wake_all(w);
    if (j->callback && e->cfg.on_final) {
        announce(e, j, st, &pb);
    }
    /* j itself is evicted at once under retention limits of 0: its table reference and the
     * caller's are then dropped together, in one step. */
    unsigned drop = 1;
    for (size_t k = 0; k < n_ev; k++) {
        if (evicted[k] == j) {
            evicted[k] = evicted[--n_ev];
            drop = 2;
            break;
        }
    }
    unref_all(evicted, n_ev);
    job_unref_n(j, drop);
}

/* ---- workers ------------------------------------------------------------------------ */

typedef struct stop_ctx {
    mem_engine *e;
    mem_job *j;
    double until; /* > 0: the case leaves the thread it runs on past this time */
    int moved;    /* it stopped for that (it is then computed again by a worker) */
} stop_ctx;

static int job_should_stop(void *ctx)
{
    stop_ctx *s = ctx;
    if (atomic_load(&s->j->cancel) || atomic_load(&s->j->halt) ||
        atomic_load(&s->e->abort_all)) {
        return 1;
    }
    double now = rid_now();
    if (s->until > 0 && now > s->until) {
        s->moved = 1;
        return 1;
    }
    return now > s->j->deadline;
}

/* First failure of a job (mu held): a stop at shutdown becomes a cancellation, a stop
 * on the clock a deadline failure, anything else the case's own problem. The other cases
 * of the job then stop at their next check (halt). */
static void record_failure(mem_engine *e, mem_job *j, int stopped, const ri_api_problem *pb)
{
    if (stopped && atomic_load(&e->abort_all)) {
        j->cancel_shutdown = 1;
        atomic_store(&j->cancel, 1);
        return;
    }
    atomic_store(&j->halt, 1);
    if (stopped) {
        char d[200];
        snprintf(d, sizeof d,
                 "the job exceeded its wall-time budget of %g s (--job-deadline-s)",
                 e->cfg.job_deadline_s);
        rid_problem_set(&j->problem, 422, "Deadline exceeded", d);
    } else {
        j->problem = *pb;
    }
}

/* ---- compute slots (mu held) ----------------------------------------------------------- *
 * A case runs in one of cfg.workers slots, each with its workspace: on a worker, or on the
 * thread of a synchronous request (mem_start_held) when a slot is idle and nothing waits in
 * the queue. busy counts the slots taken, so at most cfg.workers cases compute at once. */

static ri_api_worker *take_slot(mem_engine *e)
{
    e->busy++;
    return e->n_wk_free ? e->wk_free[--e->n_wk_free] : NULL;
}

/* A slot is free again: a worker held back by busy may take the queue's head. */
static void release_slot(mem_engine *e, ri_api_worker *wk)
{
    e->busy--;
    e->wk_free[e->n_wk_free++] = wk;
    if (e->qhead) {
        pthread_cond_signal(&e->work_cv);
    }
}

/* The job's first case starts (mu held): it is running from now, and its deadline runs. */
static void start_job(mem_engine *e, mem_job *j)
{
    if (j->state == RID_JOB_QUEUED) {
        j->state = RID_JOB_RUNNING;
        j->t_start = rid_now();
        j->deadline = j->t_start + e->cfg.job_deadline_s;
    }
}

static void enqueue_at(mem_engine *e, mem_job *j, int front);

/* What run_one did with its case. */
typedef enum run_end {
    RUN_ENDED,    /* computed, failed or stopped; other cases of the job remain */
    RUN_COMPLETE, /* ... and it was the job's last: the caller finalises the job */
    RUN_MOVED     /* not done by `until`: queued again at the head, for a worker */
} run_end;

/* The case ran past `until`: it goes back to the head of the queue, to be computed again
 * from its start by a worker (mu NOT held; j has one case). */
static run_end move_to_worker(mem_engine *e, mem_job *j, ri_api_worker *wk, json_t *out)
{
    json_decref(out);
    pthread_mutex_lock(&e->mu);
    release_slot(e, wk);
    j->next_case = 0;
    enqueue_at(e, j, 1);
    pthread_mutex_unlock(&e->mu);
    return RUN_MOVED;
}

/* Computes case i of j in the slot taken with workspace wk (NULL: none could be allocated,
 * the case fails), records the outcome and frees the slot under mu. until > 0 (a single
 * case on its request's thread): past that time the case is stopped and moved to the
 * workers instead. */
static run_end run_one(mem_engine *e, mem_job *j, size_t i, ri_api_worker *wk, double until)
{
    stop_ctx sc = {e, j, until, 0};
    json_t *out = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    int stopped = job_should_stop(&sc);
    int rc = -1;
    if (!wk) {
        rid_problem_set(&pb, 500, "Internal error", "out of memory (worker)");
        stopped = 0;
    } else if (!stopped) {
        rc = ri_api_run_case(j->rq, i, wk, job_should_stop, &sc, &out, &pb);
    }
    if (rc != 0 && sc.moved) {
        return move_to_worker(e, j, wk, out);
    }
    if (rc != 0 && wk) {
        stopped = job_should_stop(&sc);
    }
    char *enc = rc == 0 && out ? ri_api_dumps(out) : NULL; /* the tree goes at once */
    json_decref(out);
    size_t enc_len = enc ? strlen(enc) : 0;
    if (rc == 0 && !enc) {
        rc = -1;
        rid_problem_set(&pb, 500, "Internal error", "out of memory (encoding a case)");
    }

    pthread_mutex_lock(&e->mu);
    if (rc == 0) {
        j->enc[i] = enc;
        j->enc_len[i] = enc_len;
        j->done_ok++;
    } else {
        if (!atomic_load(&j->halt) && !atomic_load(&j->cancel)) {
            record_failure(e, j, stopped, &pb);
        }
    }
    int complete = ++j->finished == j->total;
    release_slot(e, wk);
    pthread_mutex_unlock(&e->mu);
    if (rc == 0) {
        rid_metrics_cases(1);
    }
    return complete ? RUN_COMPLETE : RUN_ENDED;
}

static void *worker_main(void *arg)
{
    mem_engine *e = arg;
    pthread_mutex_lock(&e->mu);
    for (;;) {
        /* busy: a synchronous request may hold a slot on its own thread */
        while ((!e->qhead || e->busy >= e->cfg.workers) && !e->stop_threads) {
            pthread_cond_wait(&e->work_cv, &e->mu);
        }
        if (!e->qhead) {
            break;
        }
        mem_job *j = e->qhead;
        size_t i = j->next_case++;
        e->queued_cases--;
        if (j->next_case == j->total) {
            queue_remove(e, j); /* its last case: the queue's reference becomes ours */
        } else {
            job_ref(j); /* the queue keeps its own */
        }
        start_job(e, j);
        ri_api_worker *wk = take_slot(e);
        pthread_mutex_unlock(&e->mu);
        if (run_one(e, j, i, wk, 0) == RUN_COMPLETE) {
            finalize(e, j); /* consumes our reference */
        } else {
            job_unref(&j);
        }
        pthread_mutex_lock(&e->mu);
    }
    pthread_mutex_unlock(&e->mu);
    return NULL;
}

/* ---- timer --------------------------------------------------------------------------- */

static void *timer_main(void *arg)
{
    mem_engine *e = arg;
    pthread_mutex_lock(&e->mu);
    while (!e->stop_threads) {
        rid_waiter *due = rid_waitlist_take(&e->waiters, NULL, 0, rid_now());
        mem_job *evicted[64];
        size_t n_ev = evict_due(e, evicted, 64);
        pthread_mutex_unlock(&e->mu);
        rid_wake_all(due);
        unref_all(evicted, n_ev);
        trim_if_due();
        pthread_mutex_lock(&e->mu);
        double next = rid_waitlist_next_deadline(&e->waiters, rid_now() + 1.0);
        e->timer_next = next;
        if (!e->stop_threads) {
            struct timespec ts = rid_abs_time(next);
            pthread_cond_timedwait(&e->timer_cv, &e->mu, &ts);
        }
    }
    pthread_mutex_unlock(&e->mu);
    return NULL;
}

/* ---- public API ---------------------------------------------------------------------- */

static int init_sync(mem_engine *e)
{
    pthread_condattr_t ca;
    if (pthread_condattr_init(&ca) != 0) {
        return -1;
    }
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    int rc = pthread_mutex_init(&e->mu, NULL) | pthread_cond_init(&e->work_cv, &ca) |
             pthread_cond_init(&e->idle_cv, &ca) | pthread_cond_init(&e->timer_cv, &ca);
    pthread_condattr_destroy(&ca);
    return rc ? -1 : 0;
}

static void mem_free(rid_engine *base)
{
    mem_engine *e = (mem_engine *)base;
    pthread_mutex_lock(&e->mu);
    e->stop_threads = 1;
    pthread_cond_broadcast(&e->work_cv);
    pthread_cond_broadcast(&e->timer_cv);
    pthread_mutex_unlock(&e->mu);
    for (size_t i = 0; i < e->n_threads; i++) {
        pthread_join(e->threads[i], NULL);
    }
    if (e->timer_started) {
        pthread_join(e->timer, NULL);
    }
    for (mem_job *j = e->qhead; j;) { /* only if drain was skipped */
        mem_job *nx = j->qnext;
        job_unref(&j);
        j = nx;
    }
    for (size_t b = 0; b < N_BUCKETS; b++) {
        for (mem_job *j = e->buckets[b]; j;) {
            mem_job *nx = j->hnext;
            job_unref(&j);
            j = nx;
        }
    }
    for (size_t i = 0; i < e->n_wk_free; i++) {
        ri_api_worker_free(&e->wk_free[i]);
    }
    free(e->wk_free);
    free(e->threads);
    rid_heads_free(&e->heads);
    pthread_mutex_destroy(&e->mu);
    pthread_cond_destroy(&e->work_cv);
    pthread_cond_destroy(&e->idle_cv);
    pthread_cond_destroy(&e->timer_cv);
    free(e);
}

static mem_job *job_new(mem_engine *e, ri_request *rq, int listed)
{
    mem_job *j = calloc(1, sizeof *j);
    if (!j) {
        return NULL;
    }
    j->total = ri_request_case_count(rq);
    j->enc = calloc(j->total ? j->total : 1, sizeof *j->enc);
    j->enc_len = calloc(j->total ? j->total : 1, sizeof *j->enc_len);
    if (!j->enc || !j->enc_len || j->total == 0 || rid_job_base_init(&j->base, &e->base) != 0) {
        free_cases(j);
        free(j);
        return NULL;
    }
    atomic_init(&j->cancel, 0);
    atomic_init(&j->halt, 0);
    j->rq = rq;
    j->listed = listed;
    j->state = RID_JOB_QUEUED;
    j->t_accept = rid_now();
    j->deadline = j->t_accept + 1e9; /* set when the first case starts */
    return j;
}

/* Keeps a copy of a short request body, the key of the job's head (heads.h); without it
 * the head is encoded. */
static void keep_body(mem_job *j, const char *body, size_t len)
{
    if (body && len <= RID_HEADS_MAX_BODY && (j->body = malloc(len ? len : 1)) != NULL) {
        memcpy(j->body, body, len);
        j->body_len = len;
    }
}

/* A new job for rq (stolen), or a refusal (draining, out of memory). */
static rid_submit new_job(mem_engine *e, ri_request *rq, const char *body, size_t len,
                          int listed, const char *callback, mem_job **out)
{
    *out = NULL;
    if (atomic_load(&e->draining)) {
        ri_request_free(&rq);
        rid_metrics_reject(RID_REJ_DRAINING);
        return RID_SUBMIT_DRAINING;
    }
    mem_job *j = job_new(e, rq, listed);
    if (!j) {
        ri_request_free(&rq);
        return RID_SUBMIT_NOMEM;
    }
    if (callback && !(j->callback = strdup(callback))) {
        job_unref(&j);
        return RID_SUBMIT_NOMEM;
    }
    keep_body(j, body, len);
    *out = j;
    return RID_SUBMIT_OK;
}

/* j joins the queue (mu held): an asynchronous job at the tail, a synchronous one after the
 * last synchronous job, ahead of every asynchronous one — or, front = 1 (a synchronous
 * case moved off its request's thread, which came before every queued one), at the head.
 * The queue takes a reference. A job of one case wakes one worker, a sweep all of them
 * (its cases spread). */
static void enqueue_at(mem_engine *e, mem_job *j, int front)
{
    job_ref(j); /* the queue's */
    j->in_queue = 1;
    mem_job *after = front ? NULL : (j->listed ? e->qtail : e->qsync); /* NULL: the head */
    j->qnext = after ? after->qnext : e->qhead;
    if (after) {
        after->qnext = j;
    } else {
        e->qhead = j;
    }
    if (e->qtail == after) {
        e->qtail = j;
    }
    if (!j->listed && (!front || !e->qsync)) {
        e->qsync = j;
    }
    e->qlen++;
    e->qlisted += j->listed != 0;
    e->queued_cases += j->total;
    if (j->total == 1) {
        pthread_cond_signal(&e->work_cv);
    } else {
        pthread_cond_broadcast(&e->work_cv);
    }
}

static void enqueue(mem_engine *e, mem_job *j)
{
    enqueue_at(e, j, 0);
}

static rid_submit mem_submit(rid_engine *base, ri_request *rq, const char *body, size_t len,
                             int listed, const char *callback, rid_job **out)
{
    mem_engine *e = (mem_engine *)base;
    *out = NULL;
    mem_job *j = NULL;
    rid_submit rc = new_job(e, rq, body, len, listed, callback, &j);
    if (rc != RID_SUBMIT_OK) {
        return rc;
    }
    pthread_mutex_lock(&e->mu);
    /* synchronous requests are not counted: each one holds a --max-waiters slot already */
    if ((listed && e->qlisted >= e->cfg.queue_capacity) || atomic_load(&e->draining)) {
        int draining = atomic_load(&e->draining);
        pthread_mutex_unlock(&e->mu);
        job_unref(&j);
        rid_metrics_reject(draining ? RID_REJ_DRAINING : RID_REJ_QUEUE_FULL);
        return draining ? RID_SUBMIT_DRAINING : RID_SUBMIT_FULL;
    }
    if (listed) {
        table_insert(e, j);
    }
    enqueue(e, j);
    e->active++;
    pthread_mutex_unlock(&e->mu);
    *out = &j->base;
    return RID_SUBMIT_OK;
}

/* A synchronous job accepted but not queued: active (a drain waits for it), started by
 * mem_start_held. */
static rid_submit mem_submit_held(rid_engine *base, ri_request *rq, const char *body,
                                  size_t len, rid_job **out)
{
    mem_engine *e = (mem_engine *)base;
    *out = NULL;
    mem_job *j = NULL;
    rid_submit rc = new_job(e, rq, body, len, 0, NULL, &j);
    if (rc != RID_SUBMIT_OK) {
        return rc;
    }
    pthread_mutex_lock(&e->mu);
    if (atomic_load(&e->draining)) {
        pthread_mutex_unlock(&e->mu);
        job_unref(&j);
        rid_metrics_reject(RID_REJ_DRAINING);
        return RID_SUBMIT_DRAINING;
    }
    j->held = 1;
    e->active++;
    pthread_mutex_unlock(&e->mu);
    *out = &j->base;
    return RID_SUBMIT_OK;
}

/* Runs a held job of one case here, in an idle slot while no synchronous job waits in the
 * queue (their order is kept; queued asynchronous cases come after it anyway): no hand-off
 * to a worker and back. Else it joins the queue, after the synchronous jobs. With
 * budget_s > 0, a case not done after budget_s goes to the head of the queue instead. */
static int mem_start_held(rid_engine *base, rid_job *job, double budget_s)
{
    mem_engine *e = (mem_engine *)base;
    mem_job *j = (mem_job *)job;
    pthread_mutex_lock(&e->mu);
    if (!j->held) {
        pthread_mutex_unlock(&e->mu);
        return 0;
    }
    j->held = 0;
    if (j->total != 1 || e->qsync || e->busy >= e->cfg.workers) {
        enqueue(e, j);
        pthread_mutex_unlock(&e->mu);
        rid_metrics_held(RID_HELD_QUEUED);
        return 0;
    }
    j->next_case = 1;
    start_job(e, j);
    ri_api_worker *wk = take_slot(e);
    pthread_mutex_unlock(&e->mu);
    run_end end = run_one(e, j, 0, wk, budget_s > 0 ? rid_now() + budget_s : 0);
    rid_metrics_held(end == RUN_MOVED ? RID_HELD_MOVED : RID_HELD_HERE);
    if (end == RUN_COMPLETE) {
        finalize(e, job_ref(j)); /* consumes the reference taken for it */
    }
    return end != RUN_MOVED;
}

static rid_job *mem_find(rid_engine *base, const char *id)
{
    mem_engine *e = (mem_engine *)base;
    mem_job *found = NULL;
    if (strlen(id) != 32) {
        return NULL;
    }
    pthread_mutex_lock(&e->mu);
    for (mem_job *j = e->buckets[bucket_of(id)]; j; j = j->hnext) {
        if (strcmp(j->base.id, id) == 0) {
            found = job_ref(j);
            break;
        }
    }
    pthread_mutex_unlock(&e->mu);
    return found ? &found->base : NULL;
}

static void mem_view(rid_engine *base, rid_job *job, rid_job_view *v)
{
    mem_engine *e = (mem_engine *)base;
    mem_job *j = (mem_job *)job;
    memset(v, 0, sizeof *v);
    pthread_mutex_lock(&e->mu);
    v->state = j->state;
    v->done = j->done_ok;
    v->total = j->total;
    v->cancel_requested = atomic_load(&j->cancel);
    v->result = rid_blob_ref(j->result);
    v->callback = j->callback ? strdup(j->callback) : NULL;
    if (j->state == RID_JOB_FAILED || j->state == RID_JOB_CANCELLED) {
        v->problem = j->problem;
    }
    mem_job *evicted[16];
    size_t n_ev = 0;
    if (j->result && !j->fetched) { /* it may go now (the caller holds its references) */
        j->fetched = 1;
        n_ev = evict_due(e, evicted, 16);
    }
    pthread_mutex_unlock(&e->mu);
    unref_all(evicted, n_ev);
}

static void mem_set_callback(rid_engine *base, rid_job *job, const char *json, size_t len)
{
    mem_engine *e = (mem_engine *)base;
    mem_job *j = (mem_job *)job;
    rid_callback_store(&e->mu, &j->callback, json, len);
}

/* Cancels j (mu held): drops its undispatched cases. If j was queued, it leaves the queue
 * and the queue's reference passes to the caller in *qref (else *qref = NULL); the caller
 * drops it after unlocking, or, when 1 is returned (the job is now complete), hands it to
 * finalize(). The caller need not hold a reference of its own (the drain does not). */
static int cancel_locked(mem_engine *e, mem_job *j, int shutdown, mem_job **qref)
{
    *qref = NULL;
    if (rid_job_state_final(j->state)) {
        return 0;
    }
    if (!atomic_load(&j->cancel)) {
        atomic_store(&j->cancel, 1);
        j->cancel_shutdown = shutdown;
    }
    if (!j->in_queue) {
        return 0; /* a worker running one of its cases finalises it */
    }
    size_t skipped = j->total - j->next_case;
    queue_remove(e, j);
    e->queued_cases -= skipped;
    j->next_case = j->total;
    j->finished += skipped;
    *qref = j;
    return j->finished == j->total;
}

static rid_job_state mem_cancel(rid_engine *base, rid_job *job)
{
    mem_engine *e = (mem_engine *)base;
    mem_job *j = (mem_job *)job;
    pthread_mutex_lock(&e->mu);
    mem_job *q = NULL;
    int complete = cancel_locked(e, j, 0, &q);
    rid_job_state st = j->state;
    pthread_mutex_unlock(&e->mu);
    if (complete) {
        finalize(e, q); /* consumes the queue's reference */
        return RID_JOB_CANCELLED;
    }
    job_unref(&q);
    return st;
}

static int mem_draining(rid_engine *base)
{
    mem_engine *e = (mem_engine *)base;
    return atomic_load(&e->draining);
}

static void mem_set_draining(rid_engine *base)
{
    mem_engine *e = (mem_engine *)base;
    atomic_store(&e->draining, 1);
}

/* Waits (mu held) until no job is active or the monotonic deadline passes. */
static void wait_idle(mem_engine *e, double deadline, int cuttable)
{
    while (e->active > 0 && rid_now() < deadline && !(cuttable && atomic_load(&e->drain_cut))) {
        struct timespec ts = rid_abs_time(deadline);
        pthread_cond_timedwait(&e->idle_cv, &e->mu, &ts);
    }
}

static void mem_cut_drain(rid_engine *base)
{
    mem_engine *e = (mem_engine *)base;
    atomic_store(&e->drain_cut, 1);
    pthread_mutex_lock(&e->mu);
    pthread_cond_broadcast(&e->idle_cv);
    pthread_mutex_unlock(&e->mu);
}

static int mem_drain(rid_engine *base, double timeout_s)
{
    mem_engine *e = (mem_engine *)base;
    atomic_store(&e->draining, 1);
    pthread_mutex_lock(&e->mu);
    wait_idle(e, rid_now() + timeout_s, 1);
    if (e->active > 0) {
        atomic_store(&e->abort_all, 1);
        for (;;) { /* cancel what is still queued, one job at a time */
            mem_job *j = e->qhead;
            if (!j) {
                break;
            }
            mem_job *q = NULL;
            int complete = cancel_locked(e, j, 1, &q);
            pthread_mutex_unlock(&e->mu);
            if (complete) {
                finalize(e, q); /* consumes the queue's reference */
            } else {
                job_unref(&q); /* a worker running one of its cases finalises it */
            }
            pthread_mutex_lock(&e->mu);
        }
        /* running jobs: mark them cancelled-by-shutdown; their cases stop at the next check */
        for (size_t b = 0; b < N_BUCKETS; b++) {
            for (mem_job *j = e->buckets[b]; j; j = j->hnext) {
                if (!rid_job_state_final(j->state) && !atomic_load(&j->cancel)) {
                    j->cancel_shutdown = 1;
                    atomic_store(&j->cancel, 1);
                }
            }
        }
        wait_idle(e, rid_now() + 10.0, 0);
    }
    int rc = e->active == 0 ? 0 : -1;
    pthread_mutex_unlock(&e->mu);
    return rc;
}

static void mem_gauges(rid_engine *base, rid_gauges *g)
{
    mem_engine *e = (mem_engine *)base;
    pthread_mutex_lock(&e->mu);
    g->queue_depth = e->qlen;
    g->queue_capacity = e->cfg.queue_capacity;
    g->queued_cases = e->queued_cases;
    g->workers = e->n_threads;
    g->workers_busy = e->busy;
    g->jobs_retained = e->n_listed;
    g->retained_bytes = e->finished_bytes;
    g->waiters = e->waiters.n;
    pthread_mutex_unlock(&e->mu);
    g->draining = atomic_load(&e->draining);
}

static int mem_ready(rid_engine *base, char *why, size_t why_cap)
{
    (void)base; /* nothing outside the process to reach */
    if (why_cap > 0) {
        why[0] = '\0';
    }
    return 1;
}

static const rid_engine_type memory_type = {
    .name = "memory",
    .submit = mem_submit,
    .submit_held = mem_submit_held,
    .start_held = mem_start_held,
    .find = mem_find,
    .job_free = job_free,
    .view = mem_view,
    .set_callback = mem_set_callback,
    .cancel = mem_cancel,
    .wait = mem_wait,
    .unwait = mem_unwait,
    .ready = mem_ready,
    .set_draining = mem_set_draining,
    .draining = mem_draining,
    .drain = mem_drain,
    .cut_drain = mem_cut_drain,
    .release_waiters = mem_release_waiters,
    .gauges = mem_gauges,
    .metrics = NULL,
    .free = mem_free,
};

rid_engine *rid_engine_memory_new(const rid_engine_config *cfg, char *err, size_t err_cap)
{
    mem_engine *e = calloc(1, sizeof *e);
    if (!e || init_sync(e) != 0) {
        free(e);
        snprintf(err, err_cap, "cannot initialise the job engine");
        return NULL;
    }
    e->base.type = &memory_type;
    e->cfg = *cfg;
    e->cfg.queue = NULL; /* not needed, and not owned */
    e->threads = calloc(cfg->workers, sizeof *e->threads);
    e->wk_free = calloc(cfg->workers, sizeof(ri_api_worker *));
    e->heads = rid_heads_new(); /* NULL: heads are encoded every time */
    int ok = e->threads != NULL && e->wk_free != NULL;
    while (ok && e->n_wk_free < cfg->workers) { /* NULL when out of memory: cases fail */
        e->wk_free[e->n_wk_free++] = ri_api_worker_new();
    }
    for (size_t i = 0; ok && i < e->n_wk_free; i++) {
        rid_engine_warm(e->wk_free[i]);
    }
    while (ok && e->n_threads < cfg->workers) {
        ok = pthread_create(&e->threads[e->n_threads], NULL, worker_main, e) == 0;
        e->n_threads += ok ? 1 : 0;
    }
    if (ok && pthread_create(&e->timer, NULL, timer_main, e) == 0) {
        e->timer_started = 1;
        return &e->base;
    }
    snprintf(err, err_cap, "cannot start the worker threads");
    mem_free(&e->base);
    return NULL;
}
