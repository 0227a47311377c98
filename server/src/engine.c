/* engine.c — what every job engine shares: job states, the clock, immutable shared byte
 * buffers (rid_blob), the reference-counted base of job handles with its random id, and
 * the choice of the engine from --queue. The engines themselves are engine_memory.c
 * (default) and engine_redis.c (built with RID_WITH_REDIS). */
#include "engine.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>

/* The Fig. 7 example of docs/api.md: 80 km/h, no history. */
#define WARM_BODY                                                                              \
    "{\"joint\":{\"type\":\"dipped\",\"gap_mm\":7,\"height_difference_mm\":1,"                 \
    "\"dip_depth_mm\":10,\"dip_length_m\":0.5},\"vehicle\":{\"speed_kmh\":80},"                \
    "\"output\":{\"history\":false}}"

void rid_engine_warm(ri_api_worker *wk)
{
    ri_request *rq = NULL;
    ri_api_problem pb;
    if (!wk || ri_api_parse(WARM_BODY, strlen(WARM_BODY), &rq, &pb) != 0) {
        return;
    }
    json_t *out = NULL;
    if (ri_api_run_case(rq, 0, wk, NULL, NULL, &out, &pb) == 0) {
        free(ri_api_dumps(out));
    }
    json_decref(out);
    ri_request_free(&rq);
}

static const char *const state_names[] = {"queued", "running", "done", "failed", "cancelled"};

const char *rid_job_state_name(rid_job_state s)
{
    return (unsigned)s < 5 ? state_names[s] : "unknown";
}

int rid_job_state_final(rid_job_state s)
{
    return s >= RID_JOB_DONE;
}

double rid_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- views and status documents ----------------------------------------------------- */

void rid_job_view_release(rid_job_view *v)
{
    rid_blob_unref(&v->result);
    free(v->callback);
    v->callback = NULL;
    free(v->doc);
    v->doc = NULL;
}

void rid_inv_view_release(rid_inv_view *v)
{
    free(v->summary);
    free(v->callback);
    v->summary = v->callback = NULL;
}

rid_inv_done *rid_inv_done_new(const char *id, ri_inventory *inv, ri_inventory_result *result)
{
    rid_inv_done *d = inv && result ? calloc(1, sizeof *d) : NULL;
    if (!d) {
        ri_inventory_result_free(&result);
        ri_inventory_free(&inv);
        return NULL;
    }
    atomic_init(&d->refs, 1);
    snprintf(d->id, sizeof d->id, "%s", id);
    d->inv = inv;
    d->result = result;
    return d;
}

rid_inv_done *rid_inv_done_ref(rid_inv_done *d)
{
    if (d) {
        atomic_fetch_add(&d->refs, 1);
    }
    return d;
}

void rid_inv_done_unref(rid_inv_done **d)
{
    if (*d && atomic_fetch_sub(&(*d)->refs, 1) == 1) {
        ri_inventory_result_free(&(*d)->result);
        ri_inventory_free(&(*d)->inv);
        free(*d);
    }
    *d = NULL;
}

char *rid_job_status_doc(const rid_job *j, const rid_job_view *v, unsigned what, size_t *len,
                         int *open)
{
    rid_strbuf b = {0};
    sb_printf(&b, "{\"id\":\"%s\",\"status\":\"%s\",\"progress\":{\"done\":%zu,\"total\":%zu}",
              rid_job_id(j), rid_job_state_name(v->state), v->done, v->total);
    if (v->cancel_requested && !rid_job_state_final(v->state)) {
        sb_puts(&b, ",\"cancel_requested\":true");
    }
    if ((what & RID_DOC_CALLBACK) && v->callback) {
        sb_puts(&b, ",\"callback\":");
        sb_puts(&b, v->callback);
    }
    *open = (what & RID_DOC_RESULT) && v->result;
    if (*open) {
        sb_puts(&b, ",\"result\":");
        return sb_take(&b, len);
    }
    if ((what & RID_DOC_ERROR) &&
        (v->state == RID_JOB_FAILED || v->state == RID_JOB_CANCELLED)) {
        sb_puts(&b, ",\"error\":");
        rid_problem_append(&b, &v->problem);
    }
    sb_puts(&b, "}");
    return sb_take(&b, len);
}

/* ---- blobs ------------------------------------------------------------------------------ */

static rid_blob *blob_alloc(size_t n_parts, void (*release)(void *owner), void *owner)
{
    rid_blob *b = calloc(1, sizeof *b);
    if (!b) {
        if (release) {
            release(owner);
        }
        return NULL;
    }
    atomic_init(&b->refs, 1);
    b->n_parts = n_parts;
    b->release = release;
    b->owner = owner;
    return b;
}

rid_blob *rid_blob_parts(const rid_bytes *parts, size_t n, void (*release)(void *owner),
                         void *owner)
{
    rid_blob *b = blob_alloc(n, release, owner);
    if (b) {
        b->parts = parts;
        for (size_t i = 0; i < n; i++) {
            b->len += parts[i].len;
        }
    }
    return b;
}

rid_blob *rid_blob_new(char *s, size_t len)
{
    rid_blob *b = s ? blob_alloc(1, free, s) : NULL;
    if (b) {
        b->one = (rid_bytes){s, len};
        b->parts = &b->one;
        b->len = len;
    }
    return b;
}

size_t rid_blob_read(const rid_blob *b, size_t pos, char *out, size_t n)
{
    size_t got = 0, start = 0;
    for (size_t i = 0; i < b->n_parts && got < n; i++) {
        const rid_bytes *p = &b->parts[i];
        if (pos + got < start + p->len) {
            size_t off = pos + got - start;
            size_t k = p->len - off < n - got ? p->len - off : n - got;
            memcpy(out + got, p->data + off, k);
            got += k;
        }
        start += p->len;
    }
    return got;
}

rid_blob *rid_blob_ref(rid_blob *b)
{
    if (b) {
        atomic_fetch_add(&b->refs, 1);
    }
    return b;
}

void rid_blob_unref(rid_blob **b)
{
    if (*b && atomic_fetch_sub(&(*b)->refs, 1) == 1) {
        if ((*b)->release) {
            (*b)->release((*b)->owner);
        }
        free(*b);
    }
    *b = NULL;
}

/* ---- job handles ------------------------------------------------------------------------ */

/* Random bytes for job ids, drawn from getrandom() RANDOM_BATCH ids at a time per thread:
 * the same kernel CSPRNG, one system call per RANDOM_BATCH jobs instead of one per job. */
#define RANDOM_BATCH 64

static int random_id_bytes(unsigned char out[16])
{
    static _Thread_local unsigned char pool[16 * RANDOM_BATCH];
    static _Thread_local size_t used = sizeof pool;
    if (used == sizeof pool) {
        size_t got = 0;
        while (got < sizeof pool) {
            ssize_t n = getrandom(pool + got, sizeof pool - got, 0);
            if (n < 0 && errno != EINTR) {
                return -1;
            }
            if (n > 0) {
                got += (size_t)n;
            }
        }
        used = 0;
    }
    memcpy(out, pool + used, 16);
    memset(pool + used, 0, 16); /* an id's bytes are not kept once handed out */
    used += 16;
    return 0;
}

static int make_id(char id[33])
{
    static const char hex[] = "0123456789abcdef";
    unsigned char r[16];
    if (random_id_bytes(r) != 0) {
        return -1;
    }
    for (size_t i = 0; i < sizeof r; i++) {
        id[2 * i] = hex[r[i] >> 4];
        id[2 * i + 1] = hex[r[i] & 15];
    }
    id[32] = '\0';
    return 0;
}

int rid_job_base_init(rid_job *j, rid_engine *e)
{
    j->engine = e;
    atomic_init(&j->refs, 1);
    return make_id(j->id);
}

rid_job *rid_job_ref(rid_job *j)
{
    atomic_fetch_add(&j->refs, 1);
    return j;
}

void rid_job_unref(rid_job **j)
{
    if (*j && atomic_fetch_sub(&(*j)->refs, 1) == 1) {
        (*j)->engine->type->job_free(*j);
    }
    *j = NULL;
}

/* ---- choice ------------------------------------------------------------------------------ */

rid_engine *rid_engine_open(const rid_engine_config *cfg, char *err, size_t err_cap)
{
    const char *q = cfg->queue ? cfg->queue : "";
    if (!*q || strcmp(q, "memory") == 0) {
        return rid_engine_memory_new(cfg, err, err_cap);
    }
    if (strncmp(q, "redis://", 8) == 0) {
#ifdef RID_WITH_REDIS
        return rid_engine_redis_new(cfg, err, err_cap);
#else
        snprintf(err, err_cap,
                 "--queue %.200s: the Redis engine is not part of this build "
                 "(use --queue memory, the default)",
                 q);
        return NULL;
#endif
    }
    snprintf(err, err_cap,
             "--queue %.200s: unknown engine (use memory, or redis://HOST:PORT[/DB])", q);
    return NULL;
}

void rid_engine_free(rid_engine **e)
{
    if (*e) {
        (*e)->type->free(*e);
    }
    *e = NULL;
}

/* ---- waiter lists -------------------------------------------------------------------- */

void rid_waitlist_add(rid_waitlist *l, rid_waiter *w, rid_job *j, double timeout_s,
                      rid_wake_fn fn, void *ctx)
{
    w->job = j;
    w->deadline = rid_now() + timeout_s;
    w->fn = fn;
    w->ctx = ctx;
    w->prev = NULL;
    w->next = l->head;
    if (l->head) {
        l->head->prev = w;
    }
    l->head = w;
    w->registered = 1;
    l->n++;
}

int rid_waitlist_remove(rid_waitlist *l, rid_waiter *w)
{
    if (!w->registered) {
        return 0;
    }
    if (w->prev) {
        w->prev->next = w->next;
    } else {
        l->head = w->next;
    }
    if (w->next) {
        w->next->prev = w->prev;
    }
    w->prev = w->next = NULL;
    w->registered = 0;
    l->n--;
    return 1;
}

rid_waiter *rid_waitlist_take(rid_waitlist *l, const char *id, int all, double now)
{
    rid_waiter *out = NULL, *w = l->head;
    while (w) {
        rid_waiter *nx = w->next;
        if (all || (id && strcmp(w->job->id, id) == 0) || (!id && w->deadline <= now)) {
            rid_waitlist_remove(l, w);
            w->next = out;
            out = w;
        }
        w = nx;
    }
    return out;
}

double rid_waitlist_next_deadline(const rid_waitlist *l, double bound)
{
    for (const rid_waiter *w = l->head; w; w = w->next) {
        bound = w->deadline < bound ? w->deadline : bound;
    }
    return bound;
}

void rid_wake_all(rid_waiter *w)
{
    while (w) {
        rid_waiter *nx = w->next; /* read before fn: fn may free w */
        w->next = NULL;
        w->fn(w->ctx);
        w = nx;
    }
}

struct timespec rid_abs_time(double t_mono)
{
    struct timespec ts;
    double s = t_mono < 0 ? 0 : t_mono;
    ts.tv_sec = (time_t)s;
    ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
    if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec++;
        ts.tv_nsec -= 1000000000L;
    }
    return ts;
}

void rid_problem_set(ri_api_problem *pb, int status, const char *title, const char *detail)
{
    memset(pb, 0, sizeof *pb);
    pb->status = status;
    snprintf(pb->title, sizeof pb->title, "%s", title);
    snprintf(pb->detail, sizeof pb->detail, "%s", detail);
}

void rid_problem_append(rid_strbuf *b, const ri_api_problem *pb)
{
    json_t *p = ri_api_problem_json(pb);
    char *s = p ? ri_api_dumps(p) : NULL;
    json_decref(p);
    sb_puts(b, s ? s : "null");
    free(s);
}
