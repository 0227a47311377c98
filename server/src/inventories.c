/* inventories.c — the inventory jobs of railimpactd (issue 8): POST /v1/inventories
 * accepts a validated network inventory, a runner thread computes it with the library's
 * ri_inventory_run, GET shows its progress, DELETE cancels it, and the result tables are
 * rendered page by page from the run's record file.
 *
 * Two backends behind the same functions. With the embedded engine (cfg.engine NULL) this
 * module keeps and computes the inventories itself, as below. With an engine that computes
 * inventories (the Redis engine: cfg.engine, its inv_* functions) every function hands the
 * job to that engine (its handles are the engine's rid_job), which stores it in Redis and
 * spreads its chunks of cases over every replica (engine_redis.c, docs/cluster.md); only the
 * status document (rid_inv_status_render, from a rid_inv_view either backend fills) and the
 * rendering of a table page into a temporary file are shared.
 *
 * Design of the embedded backend. One mutex (s->mu) guards the queue, the job list, every job's
 * mutable fields and the waiter list; nothing slow runs under it.
 *  - Runners: --inventory-runs threads take the queue's head job (FIFO, at most
 *    --inventory-queue waiting) and call ri_inventory_run with --workers threads of its
 *    own; an inventory is one long computation whose cases the library spreads over its
 *    pool and whose results it streams to an unlinked record file. HTTP threads never
 *    compute: they read a job's fields under the mutex.
 *  - Progress: the library's progress callback (about 5 times a second) copies its counts
 *    into the job under the mutex; GET shows them.
 *  - Cancellation: the library's stop callback reads the job's cancel flag (DELETE) and
 *    the store's abort flag (shutdown). A queued job is cancelled at once.
 *  - Retention: finished jobs sit on a list in finishing order; the oldest beyond
 *    --inventory-retain-count, and any older than --retain-seconds, are evicted. The
 *    result (its record file and per-joint arrays) and the inventory go with the last
 *    reference: a table being streamed keeps its job alive, nothing else does.
 *  - Waiters: GET ?wait_s= registers a rid_waiter (the shared engine.h waiter list), woken
 *    when the job becomes final or its deadline passes (the timer thread, once a second).
 *  - Handles are rid_job (id, references), so a request holds one in r->job like a
 *    prediction job; the store embeds a rid_engine whose type has only job_free.
 *  - Completion callbacks (callback.c, CALLBACKS.md): the job keeps its "callback" member
 *    (JSON, shown by GET); job_final_hook(), called once per job after it becomes final,
 *    hands the status document (without the member) to rid_callbacks_deliver, whose sink
 *    replaces the member under the mutex as the attempts go.
 * References: the job list, the queue, a running runner and every request hold one. */
#include "inventories.h"

#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct inv_job inv_job;
struct inv_job {
    rid_job base; /* first: id and references */
    ri_inventory *inv;
    ri_inventory_result *result; /* when DONE; borrows inv */
    char *summary;               /* its JSON text when DONE (immutable once set) */
    char *callback;              /* the "callback" member's JSON (callback.c); NULL: none */
    size_t joints, sections;
    ri_inventory_progress prog;
    rid_job_state state;
    atomic_int cancel;
    int cancel_shutdown;
    ri_api_problem problem; /* when FAILED or CANCELLED */
    double t_final;
    int in_queue;
    inv_job *qnext;         /* queue */
    inv_job *next;          /* every listed job */
    inv_job *fprev, *fnext; /* finished, oldest first */
};

struct rid_inventories {
    rid_engine base; /* the handles' engine: only job_free */
    rid_inventories_config cfg;
    rid_engine *engine; /* cfg.engine: the jobs are that engine's (no local runners) */
    pthread_mutex_t mu;
    pthread_cond_t work_cv, idle_cv, timer_cv;
    inv_job *qhead, *qtail;
    size_t qlen, active, running;
    inv_job *jobs;
    size_t n_jobs;
    inv_job *fhead, *ftail;
    size_t n_finished;
    unsigned long n_outcome[3]; /* done, failed, cancelled */
    rid_waitlist waiters;
    atomic_int draining, abort_all, drain_cut;
    int stop_threads, no_waits;
    pthread_t *runners;
    size_t n_runners;
    pthread_t timer;
    int timer_started;
};

/* ---- job lifetime ------------------------------------------------------------------ */

static void job_free(rid_job *base)
{
    inv_job *j = (inv_job *)base;
    ri_inventory_result_free(&j->result); /* closes the (unlinked) record file */
    ri_inventory_free(&j->inv);
    free(j->summary);
    free(j->callback);
    free(j);
}

static const rid_engine_type inventory_handles = {.name = "inventories", .job_free = job_free};

static inv_job *job_ref(inv_job *j)
{
    rid_job_ref(&j->base);
    return j;
}

static void job_unref(inv_job **j)
{
    rid_job *b = *j ? &(*j)->base : NULL;
    rid_job_unref(&b);
    *j = NULL;
}

/* ---- list, queue and retention (mu held) -------------------------------------------- */

static void list_remove(rid_inventories *s, inv_job *j)
{
    inv_job **pp = &s->jobs;
    while (*pp && *pp != j) {
        pp = &(*pp)->next;
    }
    if (*pp) {
        *pp = j->next;
        s->n_jobs--;
    }
}

static void queue_remove(rid_inventories *s, inv_job *j)
{
    inv_job **pp = &s->qhead, *prev = NULL;
    while (*pp && *pp != j) {
        prev = *pp;
        pp = &(*pp)->qnext;
    }
    if (!*pp) {
        return;
    }
    *pp = j->qnext;
    if (s->qtail == j) {
        s->qtail = prev;
    }
    j->qnext = NULL;
    j->in_queue = 0;
    s->qlen--;
}

/* Takes j off the finished list and the job list; the list's reference passes to the
 * caller, who drops it unlocked. */
static inv_job *evict(rid_inventories *s, inv_job *j)
{
    if (j->fprev) {
        j->fprev->fnext = j->fnext;
    } else {
        s->fhead = j->fnext;
    }
    if (j->fnext) {
        j->fnext->fprev = j->fprev;
    } else {
        s->ftail = j->fprev;
    }
    j->fprev = j->fnext = NULL;
    s->n_finished--;
    list_remove(s, j);
    return j;
}

static size_t evict_due(rid_inventories *s, inv_job **out, size_t cap)
{
    size_t n = 0;
    const double now = rid_now();
    while (n < cap && s->fhead &&
           (s->n_finished > s->cfg.retain_count ||
            now - s->fhead->t_final > (double)s->cfg.retain_seconds)) {
        out[n++] = evict(s, s->fhead);
    }
    return n;
}

static void unref_all(inv_job **v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        job_unref(&v[i]);
    }
}

/* ---- finalisation -------------------------------------------------------------------- */

static void status_doc(rid_inventories *s, inv_job *j, rid_strbuf *b, int with_callback);

/* The delivery's sink: the job shows the callback's new state (delivery thread). */
static void callback_sink(void *ctx, const char *state, size_t len)
{
    inv_job *j = ctx;
    rid_inventories *s = (rid_inventories *)j->base.engine;
    rid_callback_store(&s->mu, &j->callback, state, len);
}

static void callback_release(void *ctx)
{
    inv_job *j = ctx;
    job_unref(&j);
}

/* j is final: its status document as GET answers it, without "callback", goes to the
 * callback's URL (queued; delivered by callback.c's thread). Runs on the runner (or the
 * cancelling) thread, unlocked. */
static void job_final_hook(rid_inventories *s, inv_job *j)
{
    pthread_mutex_lock(&s->mu);
    char *state = j->callback ? strdup(j->callback) : NULL;
    pthread_mutex_unlock(&s->mu);
    if (!state) {
        return;
    }
    rid_strbuf b = {0};
    status_doc(s, j, &b, 0);
    size_t len = 0;
    char *body = sb_take(&b, &len);
    rid_callbacks_deliver(s->cfg.callbacks, state, rid_job_id(&j->base), body, len,
                          callback_sink, job_ref(j), callback_release);
    free(state);
}

/* Publishes j's final state (mu NOT held); consumes the caller's reference. */
static void finalize(rid_inventories *s, inv_job *j, rid_job_state st,
                     ri_inventory_result *result, char *summary, const ri_api_problem *pb)
{
    inv_job *evicted[16];
    pthread_mutex_lock(&s->mu);
    j->state = st;
    j->result = result;
    j->summary = summary;
    if (pb) {
        j->problem = *pb;
    }
    j->t_final = rid_now();
    j->fprev = s->ftail;
    j->fnext = NULL;
    if (s->ftail) {
        s->ftail->fnext = j;
    } else {
        s->fhead = j;
    }
    s->ftail = j;
    s->n_finished++;
    s->n_outcome[st == RID_JOB_DONE ? 0 : (st == RID_JOB_FAILED ? 1 : 2)]++;
    const size_t n_ev = evict_due(s, evicted, 16);
    rid_waiter *w = rid_waitlist_take(&s->waiters, j->base.id, 0, 0);
    if (--s->active == 0) {
        pthread_cond_broadcast(&s->idle_cv);
    }
    pthread_mutex_unlock(&s->mu);
    rid_wake_all(w);
    job_final_hook(s, j);
    unref_all(evicted, n_ev);
    job_unref(&j);
}

static void cancelled_problem(const inv_job *j, ri_api_problem *pb)
{
    rid_problem_set(pb, j->cancel_shutdown ? 503 : 409, "Cancelled",
                    j->cancel_shutdown
                        ? "the inventory was cancelled because the server shut down"
                        : "the inventory was cancelled by DELETE");
}

/* ---- runners ------------------------------------------------------------------------- */

typedef struct run_ctx {
    rid_inventories *s;
    inv_job *j;
} run_ctx;

static int job_should_stop(void *ctx)
{
    const run_ctx *c = ctx;
    return atomic_load(&c->j->cancel) || atomic_load(&c->s->abort_all);
}

static void job_progress(void *ctx, const ri_inventory_progress *p)
{
    const run_ctx *c = ctx;
    pthread_mutex_lock(&c->s->mu);
    c->j->prog = *p;
    pthread_mutex_unlock(&c->s->mu);
}

static char *summary_text(const ri_inventory_result *r)
{
    json_t *v = ri_inventory_summary(r);
    char *s = v ? ri_api_dumps(v) : NULL;
    json_decref(v);
    return s;
}

/* Computes j (its runner's reference) and finalises it. */
static void run_job(rid_inventories *s, inv_job *j)
{
    run_ctx c = {s, j};
    ri_inventory_run_opts o;
    ri_inventory_run_opts_default(&o);
    o.threads = s->cfg.threads;
    o.tmp_dir = s->cfg.tmp_dir;
    o.stop = job_should_stop;
    o.stop_ctx = &c;
    o.progress = job_progress;
    o.progress_ctx = &c;
    ri_inventory_result *res = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    int rc = ri_inventory_run(j->inv, &o, &res, &pb);
    char *summary = rc == 0 ? summary_text(res) : NULL;
    if (rc == 0 && !summary) {
        ri_inventory_result_free(&res);
        rid_problem_set(&pb, 500, "Internal error", "out of memory (inventory summary)");
        rc = -1;
    }
    if (rc == 0) {
        finalize(s, j, RID_JOB_DONE, res, summary, NULL);
        return;
    }
    pthread_mutex_lock(&s->mu);
    if (atomic_load(&s->abort_all) && !atomic_load(&j->cancel)) {
        j->cancel_shutdown = 1; /* stopped by the shutdown */
        atomic_store(&j->cancel, 1);
    }
    const int cancelled = atomic_load(&j->cancel);
    if (cancelled) {
        cancelled_problem(j, &pb);
    }
    pthread_mutex_unlock(&s->mu);
    finalize(s, j, cancelled ? RID_JOB_CANCELLED : RID_JOB_FAILED, NULL, NULL, &pb);
}

static void *runner_main(void *arg)
{
    rid_inventories *s = arg;
    pthread_mutex_lock(&s->mu);
    for (;;) {
        while (!s->qhead && !s->stop_threads) {
            pthread_cond_wait(&s->work_cv, &s->mu);
        }
        if (!s->qhead) {
            break;
        }
        inv_job *j = s->qhead;
        queue_remove(s, j); /* the queue's reference becomes the runner's */
        j->state = RID_JOB_RUNNING;
        s->running++;
        pthread_mutex_unlock(&s->mu);
        run_job(s, j);
        pthread_mutex_lock(&s->mu);
        s->running--;
    }
    pthread_mutex_unlock(&s->mu);
    return NULL;
}

static void *timer_main(void *arg)
{
    rid_inventories *s = arg;
    pthread_mutex_lock(&s->mu);
    while (!s->stop_threads) {
        rid_waiter *due = rid_waitlist_take(&s->waiters, NULL, 0, rid_now());
        inv_job *evicted[16];
        const size_t n_ev = evict_due(s, evicted, 16);
        pthread_mutex_unlock(&s->mu);
        rid_wake_all(due);
        unref_all(evicted, n_ev);
        pthread_mutex_lock(&s->mu);
        const double next = rid_waitlist_next_deadline(&s->waiters, rid_now() + 1.0);
        if (!s->stop_threads) {
            struct timespec ts = rid_abs_time(next);
            pthread_cond_timedwait(&s->timer_cv, &s->mu, &ts);
        }
    }
    pthread_mutex_unlock(&s->mu);
    return NULL;
}

static void view_of(rid_inventories *s, rid_job *job, rid_inv_view *v);

/* ---- jobs ----------------------------------------------------------------------------- */

rid_submit rid_inventories_submit(rid_inventories *s, ri_inventory *inv, const char *callback,
                                  rid_job **out)
{
    *out = NULL;
    if (s->engine) {
        const rid_submit rc = s->engine->type->inv_submit(s->engine, inv, callback, out);
        ri_inventory_free(&inv);
        return rc;
    }
    inv_job *j = calloc(1, sizeof *j);
    if (!j || rid_job_base_init(&j->base, &s->base) != 0 ||
        (callback && !(j->callback = strdup(callback)))) {
        ri_inventory_free(&inv);
        free(j);
        return RID_SUBMIT_NOMEM;
    }
    j->inv = inv;
    j->joints = ri_inventory_joint_count(inv);
    j->sections = ri_inventory_section_count(inv);
    j->prog.cases_total = ri_inventory_case_count(inv);
    j->state = RID_JOB_QUEUED;
    atomic_init(&j->cancel, 0);
    pthread_mutex_lock(&s->mu);
    const int draining = atomic_load(&s->draining);
    if (draining || s->qlen >= s->cfg.queue_capacity) {
        pthread_mutex_unlock(&s->mu);
        job_unref(&j);
        return draining ? RID_SUBMIT_DRAINING : RID_SUBMIT_FULL;
    }
    j->next = s->jobs; /* the list's reference: the one base_init gave */
    s->jobs = j;
    s->n_jobs++;
    job_ref(j); /* the queue's */
    j->in_queue = 1;
    if (s->qtail) {
        s->qtail->qnext = j;
    } else {
        s->qhead = j;
    }
    s->qtail = j;
    s->qlen++;
    s->active++;
    pthread_cond_signal(&s->work_cv);
    pthread_mutex_unlock(&s->mu);
    *out = &job_ref(j)->base;
    return RID_SUBMIT_OK;
}

rid_job *rid_inventories_find(rid_inventories *s, const char *id)
{
    if (s->engine) {
        return s->engine->type->inv_find(s->engine, id);
    }
    inv_job *found = NULL;
    pthread_mutex_lock(&s->mu);
    for (inv_job *j = s->jobs; j && !found; j = j->next) {
        if (strcmp(j->base.id, id) == 0) {
            found = job_ref(j);
        }
    }
    pthread_mutex_unlock(&s->mu);
    return found ? &found->base : NULL;
}

rid_job_state rid_inventories_state(rid_inventories *s, rid_job *job)
{
    if (s->engine) {
        rid_inv_view v;
        view_of(s, job, &v);
        rid_inv_view_release(&v);
        return v.state;
    }
    pthread_mutex_lock(&s->mu);
    const rid_job_state st = ((inv_job *)job)->state;
    pthread_mutex_unlock(&s->mu);
    return st;
}

/* Cancels j (mu held). Returns the queue's reference when j was still queued (the
 * caller then finalises it as cancelled), else NULL. */
static inv_job *cancel_locked(inv_job *j, int shutdown, rid_inventories *s)
{
    if (rid_job_state_final(j->state)) {
        return NULL;
    }
    if (!atomic_load(&j->cancel)) {
        j->cancel_shutdown = shutdown;
        atomic_store(&j->cancel, 1);
    }
    if (!j->in_queue) {
        return NULL; /* its runner stops at the next check and finalises it */
    }
    queue_remove(s, j);
    return j;
}

static void finalize_cancelled(rid_inventories *s, inv_job *q)
{
    ri_api_problem pb;
    cancelled_problem(q, &pb);
    finalize(s, q, RID_JOB_CANCELLED, NULL, NULL, &pb);
}

rid_job_state rid_inventories_cancel(rid_inventories *s, rid_job *job)
{
    if (s->engine) {
        return rid_engine_cancel(s->engine, job);
    }
    inv_job *j = (inv_job *)job;
    pthread_mutex_lock(&s->mu);
    inv_job *q = cancel_locked(j, 0, s);
    const rid_job_state st = j->state;
    pthread_mutex_unlock(&s->mu);
    if (q) {
        finalize_cancelled(s, q);
        return RID_JOB_CANCELLED;
    }
    return st;
}

/* ---- status document ------------------------------------------------------------------ */

void rid_inv_status_render(const char *id, const rid_inv_view *v, int with_callback,
                           rid_strbuf *b)
{
    const ri_inventory_progress *p = &v->prog;
    sb_printf(b,
              "{\"id\":\"%s\",\"status\":\"%s\",\"cases_done\":%zu,\"cases_total\":%zu,"
              "\"cache_hits\":%zu,\"cases_computed\":%zu,\"joints\":%zu,\"sections\":%zu",
              id, rid_job_state_name(v->state), p->cases_done, p->cases_total, p->cache_hits,
              p->cases_computed, v->joints, v->sections);
    if (v->cancel_requested && !rid_job_state_final(v->state)) {
        sb_puts(b, ",\"cancel_requested\":true");
    }
    sb_printf(b,
              ",\"links\":{\"self\":\"%s/%s\",\"joints\":\"%s/%s/joints\","
              "\"sections\":\"%s/%s/sections\",\"lw_railway\":\"%s/%s/lw_railway\"}",
              RID_INVENTORIES_PATH, id, RID_INVENTORIES_PATH, id, RID_INVENTORIES_PATH, id,
              RID_INVENTORIES_PATH, id);
    if (v->summary) {
        sb_puts(b, ",\"summary\":");
        sb_puts(b, v->summary);
    }
    if (v->state == RID_JOB_FAILED || v->state == RID_JOB_CANCELLED) {
        sb_puts(b, ",\"error\":");
        rid_problem_append(b, &v->problem);
    }
    if (with_callback && v->callback) {
        sb_puts(b, ",\"callback\":");
        sb_puts(b, v->callback);
    }
    sb_puts(b, "}");
}

/* j's view (the engine's, or the local job's fields copied under the mutex). */
static void view_of(rid_inventories *s, rid_job *job, rid_inv_view *v)
{
    memset(v, 0, sizeof *v);
    if (s->engine) {
        s->engine->type->inv_view(s->engine, job, v);
        return;
    }
    inv_job *j = (inv_job *)job;
    pthread_mutex_lock(&s->mu);
    v->callback = j->callback ? strdup(j->callback) : NULL;
    v->summary = j->summary ? strdup(j->summary) : NULL;
    v->state = j->state;
    v->prog = j->prog;
    v->cancel_requested = atomic_load(&j->cancel);
    v->problem = j->problem;
    v->joints = j->joints;
    v->sections = j->sections;
    pthread_mutex_unlock(&s->mu);
}

int rid_inventories_status(rid_inventories *s, rid_job *job, rid_strbuf *b)
{
    rid_inv_view v;
    view_of(s, job, &v);
    if (!v.unavailable) {
        rid_inv_status_render(rid_job_id(job), &v, 1, b);
    }
    rid_inv_view_release(&v);
    return v.unavailable ? -1 : 0;
}

static void status_doc(rid_inventories *s, inv_job *j, rid_strbuf *b, int with_callback)
{
    rid_inv_view v;
    view_of(s, &j->base, &v);
    rid_inv_status_render(rid_job_id(&j->base), &v, with_callback, b);
    rid_inv_view_release(&v);
}

/* ---- tables ---------------------------------------------------------------------------- */

static int temp_file(const rid_inventories *s, ri_api_problem *pb)
{
    const char *dir = s->cfg.tmp_dir;
    if (!dir || !*dir) {
        dir = getenv("TMPDIR"); /* NOLINT(concurrency-mt-unsafe): read, never set */
    }
    char path[512];
    snprintf(path, sizeof path, "%s/railimpactd-table-XXXXXX", dir && *dir ? dir : "/tmp");
    const int fd = mkstemp(path);
    if (fd < 0) {
        rid_problem_set(pb, 500, "Internal error", "cannot create a temporary file");
        return -1;
    }
    unlink(path); /* gone with its last descriptor */
    return fd;
}

/* Writes the page into fd (through a FILE on a duplicate descriptor). */
static int write_page(const ri_inventory_result *r, ri_inventory_table t,
                      ri_inventory_format fmt, size_t offset, size_t limit, int fd,
                      ri_api_problem *pb)
{
    const int dfd = dup(fd);
    FILE *f = dfd >= 0 ? fdopen(dfd, "w") : NULL;
    if (!f) {
        if (dfd >= 0) {
            close(dfd);
        }
        rid_problem_set(pb, 500, "Internal error", "cannot open a temporary file");
        return -1;
    }
    int rc = ri_inventory_write(r, t, fmt, offset, limit, f, pb);
    if (fclose(f) != 0 && rc == 0) {
        rid_problem_set(pb, 500, "Internal error", "writing a temporary file failed");
        rc = -1;
    }
    return rc;
}

/* The result of a done job: the local job's (freed only with its last reference, which
 * the caller holds), or the engine's, held by *hold. NULL with a 409 (or the engine's
 * problem) in *pb. */
static const ri_inventory_result *done_result(rid_inventories *s, rid_job *job,
                                              rid_inv_done **hold, ri_api_problem *pb)
{
    *hold = NULL;
    if (s->engine) {
        *hold = s->engine->type->inv_result(s->engine, job, pb);
        return *hold ? (*hold)->result : NULL;
    }
    inv_job *j = (inv_job *)job;
    pthread_mutex_lock(&s->mu);
    const rid_job_state st = j->state;
    const ri_inventory_result *r = j->result;
    pthread_mutex_unlock(&s->mu);
    if (st != RID_JOB_DONE || !r) {
        char d[160];
        snprintf(d, sizeof d, "the inventory is %s: its results exist only when it is done",
                 rid_job_state_name(st));
        rid_problem_set(pb, 409, "Conflict", d);
        return NULL;
    }
    return r;
}

int rid_inventories_joint(rid_inventories *s, rid_job *job, const char *joint_id, json_t **out,
                          ri_api_problem *pb)
{
    rid_inv_done *hold = NULL;
    const ri_inventory_result *r = done_result(s, job, &hold, pb);
    *out = NULL;
    const int rc = r ? ri_inventory_joint_cases(r, joint_id, out, pb) : -1;
    rid_inv_done_unref(&hold);
    return rc;
}

/* GET's refusal of any page of t in fmt (lw_railway as GeoJSON needs a geometry): -1 with
 * the 404 in *pb, else 0. */
static int table_refused(const ri_inventory *inv, ri_inventory_table t, ri_inventory_format fmt,
                         ri_api_problem *pb)
{
    if (t == RI_INV_LW_RAILWAY && fmt == RI_INV_GEOJSON && !ri_inventory_has_geometry(inv)) {
        rid_problem_set(pb, 404, "Not Found",
                        "no section of this inventory has a geometry: lw_railway exists as "
                        "CSV and JSON only");
        return -1;
    }
    return 0;
}

static int table_into(rid_inventories *s, const ri_inventory_result *r, const ri_inventory *inv,
                      ri_inventory_table t, ri_inventory_format fmt, size_t offset,
                      size_t limit, int *fd, size_t *size, size_t *total, ri_api_problem *pb)
{
    if (table_refused(inv, t, fmt, pb) != 0) {
        return -1;
    }
    *total = ri_inventory_row_count(r, t);
    int f = temp_file(s, pb);
    struct stat sb;
    if (f < 0 || write_page(r, t, fmt, offset, limit, f, pb) != 0 || fstat(f, &sb) != 0) {
        if (f >= 0) {
            close(f);
        }
        return -1;
    }
    *fd = f;
    *size = (size_t)sb.st_size;
    return 0;
}

int rid_inventories_table(rid_inventories *s, rid_job *job, ri_inventory_table t,
                          ri_inventory_format fmt, size_t offset, size_t limit, int *fd,
                          size_t *size, size_t *total, ri_api_problem *pb)
{
    rid_inv_done *hold = NULL;
    const ri_inventory_result *r = done_result(s, job, &hold, pb);
    *fd = -1;
    const int rc = r ? table_into(s, r, hold ? hold->inv : ((inv_job *)job)->inv, t, fmt,
                                  offset, limit, fd, size, total, pb)
                     : -1;
    rid_inv_done_unref(&hold);
    return rc;
}

int rid_inventories_table_rows(rid_inventories *s, rid_job *job, ri_inventory_table t,
                               ri_inventory_format fmt, size_t *total, ri_api_problem *pb)
{
    rid_inv_done *hold = NULL;
    const ri_inventory_result *r = done_result(s, job, &hold, pb);
    const int rc =
        r && table_refused(hold ? hold->inv : ((inv_job *)job)->inv, t, fmt, pb) == 0 ? 0 : -1;
    *total = rc == 0 ? ri_inventory_row_count(r, t) : 0;
    rid_inv_done_unref(&hold);
    return rc;
}

/* ---- waiters ---------------------------------------------------------------------------- */

int rid_inventories_wait(rid_inventories *s, rid_waiter *w, rid_job *job, double timeout_s,
                         rid_wake_fn fn, void *ctx)
{
    if (s->engine) {
        return rid_engine_wait(s->engine, w, job, timeout_s, fn, ctx);
    }
    pthread_mutex_lock(&s->mu);
    if (s->no_waits || rid_job_state_final(((inv_job *)job)->state)) {
        pthread_mutex_unlock(&s->mu);
        return 1;
    }
    rid_waitlist_add(&s->waiters, w, job, timeout_s, fn, ctx);
    pthread_cond_signal(&s->timer_cv);
    pthread_mutex_unlock(&s->mu);
    return 0;
}

int rid_inventories_unwait(rid_inventories *s, rid_waiter *w)
{
    if (s->engine) {
        return rid_engine_unwait(s->engine, w);
    }
    pthread_mutex_lock(&s->mu);
    const int was = rid_waitlist_remove(&s->waiters, w);
    pthread_mutex_unlock(&s->mu);
    return was;
}

void rid_inventories_release_waiters(rid_inventories *s)
{
    pthread_mutex_lock(&s->mu);
    s->no_waits = 1;
    rid_waiter *w = rid_waitlist_take(&s->waiters, NULL, 1, 0);
    pthread_mutex_unlock(&s->mu);
    rid_wake_all(w);
}

/* ---- shutdown -----------------------------------------------------------------------------
 */

void rid_inventories_set_draining(rid_inventories *s)
{
    atomic_store(&s->draining, 1);
}

int rid_inventories_draining(rid_inventories *s)
{
    return atomic_load(&s->draining);
}

void rid_inventories_cut_drain(rid_inventories *s)
{
    atomic_store(&s->drain_cut, 1);
    pthread_mutex_lock(&s->mu);
    pthread_cond_broadcast(&s->idle_cv);
    pthread_mutex_unlock(&s->mu);
}

static void wait_idle(rid_inventories *s, double deadline, int cuttable)
{
    while (s->active > 0 && rid_now() < deadline && !(cuttable && atomic_load(&s->drain_cut))) {
        struct timespec ts = rid_abs_time(deadline);
        pthread_cond_timedwait(&s->idle_cv, &s->mu, &ts);
    }
}

int rid_inventories_drain(rid_inventories *s, double timeout_s)
{
    atomic_store(&s->draining, 1);
    pthread_mutex_lock(&s->mu);
    wait_idle(s, rid_now() + timeout_s, 1);
    if (s->active > 0) {
        atomic_store(&s->abort_all, 1); /* running jobs stop at their next check */
        inv_job *q;
        while (s->qhead && (q = cancel_locked(s->qhead, 1, s)) != NULL) {
            pthread_mutex_unlock(&s->mu);
            finalize_cancelled(s, q);
            pthread_mutex_lock(&s->mu);
        }
        wait_idle(s, rid_now() + 10.0, 0);
    }
    const int rc = s->active == 0 ? 0 : -1;
    pthread_mutex_unlock(&s->mu);
    return rc;
}

void rid_inventories_metrics(rid_inventories *s, rid_strbuf *b)
{
    if (s->engine) {
        return; /* the engine's own lines cover its jobs */
    }
    pthread_mutex_lock(&s->mu);
    const size_t queued = s->qlen, running = s->running, retained = s->n_jobs;
    unsigned long out[3];
    memcpy(out, s->n_outcome, sizeof out);
    pthread_mutex_unlock(&s->mu);
    sb_printf(b,
              "# HELP railimpactd_inventories Inventory jobs by state (queued, running) and "
              "held for GET (retained).\n# TYPE railimpactd_inventories gauge\n"
              "railimpactd_inventories{state=\"queued\"} %zu\n"
              "railimpactd_inventories{state=\"running\"} %zu\n"
              "railimpactd_inventories{state=\"retained\"} %zu\n"
              "# HELP railimpactd_inventories_finished_total Inventory jobs finished, by "
              "outcome.\n# TYPE railimpactd_inventories_finished_total counter\n"
              "railimpactd_inventories_finished_total{outcome=\"done\"} %lu\n"
              "railimpactd_inventories_finished_total{outcome=\"failed\"} %lu\n"
              "railimpactd_inventories_finished_total{outcome=\"cancelled\"} %lu\n",
              queued, running, retained, out[0], out[1], out[2]);
}

/* ---- lifetime ------------------------------------------------------------------------------
 */

static int init_sync(rid_inventories *s)
{
    pthread_condattr_t ca;
    if (pthread_condattr_init(&ca) != 0) {
        return -1;
    }
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    const int rc = pthread_mutex_init(&s->mu, NULL) | pthread_cond_init(&s->work_cv, &ca) |
                   pthread_cond_init(&s->idle_cv, &ca) | pthread_cond_init(&s->timer_cv, &ca);
    pthread_condattr_destroy(&ca);
    return rc ? -1 : 0;
}

void rid_inventories_free(rid_inventories **ps)
{
    rid_inventories *s = *ps;
    if (!s) {
        return;
    }
    pthread_mutex_lock(&s->mu);
    s->stop_threads = 1;
    atomic_store(&s->abort_all, 1);
    pthread_cond_broadcast(&s->work_cv);
    pthread_cond_broadcast(&s->timer_cv);
    pthread_mutex_unlock(&s->mu);
    for (size_t i = 0; i < s->n_runners; i++) {
        pthread_join(s->runners[i], NULL);
    }
    if (s->timer_started) {
        pthread_join(s->timer, NULL);
    }
    for (inv_job *j = s->qhead; j;) { /* only if the drain was skipped */
        inv_job *nx = j->qnext;
        job_unref(&j);
        j = nx;
    }
    for (inv_job *j = s->jobs; j;) {
        inv_job *nx = j->next;
        job_unref(&j);
        j = nx;
    }
    free(s->runners);
    pthread_mutex_destroy(&s->mu);
    pthread_cond_destroy(&s->work_cv);
    pthread_cond_destroy(&s->idle_cv);
    pthread_cond_destroy(&s->timer_cv);
    free(s);
    *ps = NULL;
}

rid_inventories *rid_inventories_new(const rid_inventories_config *cfg, char *err,
                                     size_t err_cap)
{
    rid_inventories *s = calloc(1, sizeof *s);
    if (!s || init_sync(s) != 0) {
        free(s);
        snprintf(err, err_cap, "cannot initialise the inventory store");
        return NULL;
    }
    s->base.type = &inventory_handles;
    s->cfg = *cfg;
    s->engine = cfg->engine;
    if (s->engine) {
        return s; /* the engine computes them: no runners, no timer */
    }
    s->runners = calloc(cfg->runs ? cfg->runs : 1, sizeof *s->runners);
    int ok = s->runners != NULL;
    while (ok && s->n_runners < cfg->runs) {
        ok = pthread_create(&s->runners[s->n_runners], NULL, runner_main, s) == 0;
        s->n_runners += ok ? 1 : 0;
    }
    if (ok && pthread_create(&s->timer, NULL, timer_main, s) == 0) {
        s->timer_started = 1;
        return s;
    }
    snprintf(err, err_cap, "cannot start the inventory threads");
    rid_inventories_free(&s);
    return NULL;
}
