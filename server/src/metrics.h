/* metrics.h — process-wide counters for GET /metrics (Prometheus text format 0.0.4).
 * All updates are lock-free atomics, callable from any thread. The single instance is
 * the daemon's only mutable global besides the signal mask (one daemon per process). */
#ifndef RID_METRICS_H
#define RID_METRICS_H

#include <stddef.h>

#include "strbuf.h"

typedef enum rid_route {
    RID_ROUTE_PREDICTIONS = 0, /* /v1/predictions */
    RID_ROUTE_PREDICTION,      /* /v1/predictions/{id} */
    RID_ROUTE_PREDICT,         /* /v1/predict */
    RID_ROUTE_PRESETS,         /* /v1/presets */
    RID_ROUTE_OPENAPI,         /* /openapi.json */
    RID_ROUTE_HEALTHZ,
    RID_ROUTE_READYZ,
    RID_ROUTE_METRICS,
    RID_ROUTE_INVENTORIES,     /* /v1/inventories */
    RID_ROUTE_INVENTORY,       /* /v1/inventories/{id} */
    RID_ROUTE_INVENTORY_TABLE, /* /v1/inventories/{id}/{joints|sections|lw_railway} */
    RID_ROUTE_INVENTORY_JOINT, /* /v1/inventories/{id}/joints/{joint_id} */
    RID_ROUTE_STATIC,          /* / and /static/... */
    RID_ROUTE_OTHER,           /* anything else (404) */
    RID_ROUTE_COUNT
} rid_route;

const char *rid_route_name(rid_route r);

typedef enum rid_job_outcome {
    RID_OUT_DONE = 0,
    RID_OUT_FAILED,
    RID_OUT_CANCELLED,
    RID_OUT_COUNT
} rid_job_outcome;

typedef enum rid_reject { RID_REJ_QUEUE_FULL = 0, RID_REJ_DRAINING, RID_REJ_COUNT } rid_reject;

void rid_metrics_request(rid_route r, unsigned status);
void rid_metrics_job(rid_job_outcome o, double seconds); /* acceptance → final state */
void rid_metrics_cases(unsigned long n);                 /* cases computed successfully */
void rid_metrics_reject(rid_reject why);
/* A client closed its connection while waiting: sync = 1 for POST /v1/predict (its job is
 * cancelled), 0 for GET ?wait_s. */
void rid_metrics_client_gone(int sync);

/* Where a synchronous single case held by the engine (engine.h, start_held) was computed:
 * on its request's own thread, moved from it to a worker after the time budget, or queued
 * for a worker at once (no idle slot, or a synchronous job queued). */
typedef enum rid_held {
    RID_HELD_HERE = 0,
    RID_HELD_MOVED,
    RID_HELD_QUEUED,
    RID_HELD_COUNT
} rid_held;
void rid_metrics_held(rid_held where);

/* Live values sampled by the caller at render time. */
typedef struct rid_gauges {
    size_t queue_depth, queue_capacity, queued_cases;
    size_t workers, workers_busy;
    size_t jobs_retained, retained_bytes, waiters;
    int draining;
} rid_gauges;

void rid_metrics_render(rid_strbuf *b, const rid_gauges *g);

#endif
