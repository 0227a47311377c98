/* inventories.h — the inventory jobs of railimpactd (POST /v1/inventories, issue 8): a
 * bounded store of network inventories computed by the embedded engine's own runner
 * threads (never an HTTP thread), with progress, cancellation, retention, waiters and the
 * streamed result tables. Design: inventories.c. */
#ifndef RID_INVENTORIES_H
#define RID_INVENTORIES_H

#include <stddef.h>

#include "callback.h"
#include "engine.h"
#include "railimpact_api/inventory.h"
#include "strbuf.h"

#define RID_INVENTORIES_PATH "/v1/inventories"

typedef struct rid_inventories_config {
    unsigned runs;           /* inventories computed at once (--inventory-runs) */
    unsigned threads;        /* threads of one run (--workers) */
    unsigned queue_capacity; /* accepted inventories waiting for a runner (--inventory-queue) */
    unsigned retain_count;   /* finished inventories kept (--inventory-retain-count) */
    unsigned retain_seconds; /* and for at most this long (--retain-seconds) */
    const char *tmp_dir;     /* record files and rendered tables (NULL: $TMPDIR or /tmp) */
    rid_callbacks *callbacks; /* completion callbacks (borrowed; NULL: refused) */
    /* An engine with inventory functions (the Redis engine, borrowed): inventories are its
     * jobs, computed by its workers; NULL: by this store's runners (the embedded engine). */
    rid_engine *engine;
} rid_inventories_config;

typedef struct rid_inventories rid_inventories;

/* Starts the runner and timer threads. NULL on failure (message in err). cfg is copied
 * (tmp_dir borrowed: it must outlive the store). */
rid_inventories *rid_inventories_new(const rid_inventories_config *cfg, char *err,
                                     size_t err_cap);
/* Joins the threads and frees every job (after rid_inventories_drain). */
void rid_inventories_free(rid_inventories **s);

/* A job handle is a rid_job (id, references; rid_job_ref / rid_job_unref work on it).
 * Accepts a validated inventory (stolen, also on refusal). callback (borrowed, may be
 * NULL): the "callback" member rid_callback_url gave, kept with the job, shown by GET and
 * delivered when the job ends. On RID_SUBMIT_OK *out is a new reference. */
rid_submit rid_inventories_submit(rid_inventories *s, ri_inventory *inv, const char *callback,
                                  rid_job **out);
/* A job by id: a new reference, or NULL (unknown, evicted, or not an inventory id). */
rid_job *rid_inventories_find(rid_inventories *s, const char *id);
/* DELETE: a queued job is cancelled now, a running one at its next stop check. Returns
 * the state after the call. */
rid_job_state rid_inventories_cancel(rid_inventories *s, rid_job *j);
rid_job_state rid_inventories_state(rid_inventories *s, rid_job *j);

/* The status document GET /v1/inventories/{id} answers (the bytes a completion callback
 * posts, without "callback"): appended to b. 0, or -1 when the engine's store cannot be
 * read now (nothing appended: answer 503). */
int rid_inventories_status(rid_inventories *s, rid_job *j, rid_strbuf *b);
/* The status document of inventory id as v shows it (both backends; the Redis engine's
 * callbacks): appended to b, with the "callback" member when with_callback. */
void rid_inv_status_render(const char *id, const rid_inv_view *v, int with_callback,
                           rid_strbuf *b);

/* Waiters, as rid_engine_wait / rid_engine_unwait (the same rid_waiter). */
int rid_inventories_wait(rid_inventories *s, rid_waiter *w, rid_job *j, double timeout_s,
                         rid_wake_fn fn, void *ctx);
int rid_inventories_unwait(rid_inventories *s, rid_waiter *w);

/* One page of a result table, rendered into an unlinked temporary file: rows
 * [offset, offset + limit) (limit 0: all) of table t in fmt. On 0, *fd is the file
 * (positioned at 0, the caller closes it), *size its bytes and *total the rows of the
 * whole table. -1 with *pb: 409 while the job is not done, 404 for a GeoJSON LW_RAILWAY
 * table without geometries, 500 on I/O errors. Slow for a large table: never call it on
 * an HTTP thread. */
int rid_inventories_table(rid_inventories *s, rid_job *j, ri_inventory_table t,
                          ri_inventory_format fmt, size_t offset, size_t limit, int *fd,
                          size_t *size, size_t *total, ri_api_problem *pb);
/* HEAD of a table: what rid_inventories_table would refuse, or *total, without rendering
 * anything (with the Redis engine it may fetch the result: a pool thread). */
int rid_inventories_table_rows(rid_inventories *s, rid_job *j, ri_inventory_table t,
                               ri_inventory_format fmt, size_t *total, ri_api_problem *pb);

/* One joint of a done inventory (GET .../joints/{joint_id}): its row of the JSON joints
 * table plus the exact predict request of each of its cases (ri_inventory_joint_cases).
 * *out is a new reference. -1 with *pb: 409 while not done, 404 for an unknown joint. */
int rid_inventories_joint(rid_inventories *s, rid_job *j, const char *joint_id, json_t **out,
                          ri_api_problem *pb);

/* Shutdown, as the engine's: refuse new jobs; give running ones timeout_s, then stop them
 * (cancelled, 503) and wait for the runners. 0 if they all stopped. */
void rid_inventories_set_draining(rid_inventories *s);
int rid_inventories_draining(rid_inventories *s);
int rid_inventories_drain(rid_inventories *s, double timeout_s);
void rid_inventories_cut_drain(rid_inventories *s);
void rid_inventories_release_waiters(rid_inventories *s);

/* Prometheus lines railimpactd_inventories_* for GET /metrics. */
void rid_inventories_metrics(rid_inventories *s, rid_strbuf *b);

#endif
