/* metrics.c — fixed arrays of _Atomic counters (route × status slot, outcome, rejection
 * reason, histogram buckets) rendered as Prometheus text. No job id or other unbounded
 * value ever becomes a label. Histogram sum is kept in microseconds as an integer so it
 * can be atomic. */
#include "metrics.h"

#include <stdatomic.h>

#include "railimpact_api/api.h"

static const unsigned status_slots[] = {200, 202, 204, 400, 401, 403, 404, 405,
                                        406, 409, 413, 415, 422, 431, 500, 503};
#define N_SLOTS (sizeof status_slots / sizeof status_slots[0])

static const double buckets[] = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
                                 0.5,   1,      2.5,   5,    10,    30,   60,  120};
#define N_BUCKETS (sizeof buckets / sizeof buckets[0])

static const char *const route_names[RID_ROUTE_COUNT] = {
    "/v1/predictions",
    "/v1/predictions/{id}",
    "/v1/predict",
    "/v1/presets",
    "/openapi.json",
    "/healthz",
    "/readyz",
    "/metrics",
    "/v1/inventories",
    "/v1/inventories/{id}",
    "/v1/inventories/{id}/{table}",
    "/v1/inventories/{id}/joints/{joint_id}",
    "static",
    "other"};
static const char *const outcome_names[RID_OUT_COUNT] = {"done", "failed", "cancelled"};
static const char *const reject_names[RID_REJ_COUNT] = {"queue_full", "draining"};
static const char *const held_names[RID_HELD_COUNT] = {"request_thread", "moved", "queued"};

static struct {
    atomic_ulong requests[RID_ROUTE_COUNT][N_SLOTS + 1]; /* last: other codes */
    atomic_ulong jobs[RID_OUT_COUNT];
    atomic_ulong hist[N_BUCKETS]; /* non-cumulative; cumulated when rendered */
    atomic_ulong hist_count, hist_sum_us;
    atomic_ulong cases;
    atomic_ulong rejects[RID_REJ_COUNT];
    atomic_ulong gone[2]; /* GET ?wait_s, POST /v1/predict */
    atomic_ulong held[RID_HELD_COUNT];
} M;

const char *rid_route_name(rid_route r)
{
    return r < RID_ROUTE_COUNT ? route_names[r] : "other";
}

void rid_metrics_request(rid_route r, unsigned status)
{
    size_t s = N_SLOTS;
    for (size_t i = 0; i < N_SLOTS; i++) {
        if (status_slots[i] == status) {
            s = i;
        }
    }
    if (r >= RID_ROUTE_COUNT) {
        r = RID_ROUTE_OTHER;
    }
    atomic_fetch_add(&M.requests[r][s], 1);
}

void rid_metrics_job(rid_job_outcome o, double seconds)
{
    if (o >= RID_OUT_COUNT) {
        return;
    }
    atomic_fetch_add(&M.jobs[o], 1);
    size_t b = 0;
    while (b < N_BUCKETS && seconds > buckets[b]) {
        b++;
    }
    if (b < N_BUCKETS) {
        atomic_fetch_add(&M.hist[b], 1);
    }
    atomic_fetch_add(&M.hist_count, 1);
    atomic_fetch_add(&M.hist_sum_us, (unsigned long)(seconds > 0 ? seconds * 1e6 : 0));
}

void rid_metrics_cases(unsigned long n)
{
    atomic_fetch_add(&M.cases, n);
}

void rid_metrics_reject(rid_reject why)
{
    if (why < RID_REJ_COUNT) {
        atomic_fetch_add(&M.rejects[why], 1);
    }
}

void rid_metrics_client_gone(int sync)
{
    atomic_fetch_add(&M.gone[sync ? 1 : 0], 1);
}

void rid_metrics_held(rid_held where)
{
    if (where < RID_HELD_COUNT) {
        atomic_fetch_add(&M.held[where], 1);
    }
}

static void head(rid_strbuf *b, const char *name, const char *type, const char *help)
{
    sb_printf(b, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
}

static void render_requests(rid_strbuf *b)
{
    head(b, "railimpactd_http_requests_total", "counter", "HTTP requests by route and status.");
    for (size_t r = 0; r < RID_ROUTE_COUNT; r++) {
        for (size_t s = 0; s <= N_SLOTS; s++) {
            unsigned long v = atomic_load(&M.requests[r][s]);
            if (v == 0) {
                continue;
            }
            if (s < N_SLOTS) {
                sb_printf(b, "railimpactd_http_requests_total{route=\"%s\",code=\"%u\"} %lu\n",
                          route_names[r], status_slots[s], v);
            } else {
                sb_printf(b,
                          "railimpactd_http_requests_total{route=\"%s\",code=\"other\"} %lu\n",
                          route_names[r], v);
            }
        }
    }
}

static void render_jobs(rid_strbuf *b)
{
    head(b, "railimpactd_jobs_total", "counter", "Finished jobs by final state.");
    for (size_t o = 0; o < RID_OUT_COUNT; o++) {
        sb_printf(b, "railimpactd_jobs_total{status=\"%s\"} %lu\n", outcome_names[o],
                  atomic_load(&M.jobs[o]));
    }
    head(b, "railimpactd_jobs_rejected_total", "counter", "Jobs refused at admission (503).");
    for (size_t r = 0; r < RID_REJ_COUNT; r++) {
        sb_printf(b, "railimpactd_jobs_rejected_total{reason=\"%s\"} %lu\n", reject_names[r],
                  atomic_load(&M.rejects[r]));
    }
    head(b, "railimpactd_job_duration_seconds", "histogram",
         "Wall time of finished jobs, from acceptance to final state.");
    unsigned long cum = 0;
    for (size_t i = 0; i < N_BUCKETS; i++) {
        cum += atomic_load(&M.hist[i]);
        sb_printf(b, "railimpactd_job_duration_seconds_bucket{le=\"%g\"} %lu\n", buckets[i],
                  cum);
    }
    unsigned long count = atomic_load(&M.hist_count);
    sb_printf(b, "railimpactd_job_duration_seconds_bucket{le=\"+Inf\"} %lu\n", count);
    sb_printf(b, "railimpactd_job_duration_seconds_sum %.6f\n",
              (double)atomic_load(&M.hist_sum_us) * 1e-6);
    sb_printf(b, "railimpactd_job_duration_seconds_count %lu\n", count);
    head(b, "railimpactd_cases_computed_total", "counter", "Cases computed successfully.");
    sb_printf(b, "railimpactd_cases_computed_total %lu\n", atomic_load(&M.cases));
    head(b, "railimpactd_clients_gone_total", "counter",
         "Waiting requests whose client closed the connection (predict: job cancelled).");
    sb_printf(b, "railimpactd_clients_gone_total{while=\"wait\"} %lu\n",
              atomic_load(&M.gone[0]));
    sb_printf(b, "railimpactd_clients_gone_total{while=\"predict\"} %lu\n",
              atomic_load(&M.gone[1]));
    head(b, "railimpactd_sync_single_cases_total", "counter",
         "Synchronous single cases by where they were computed: request_thread, moved (to a "
         "worker, past --sync-inline-ms), queued (for a worker).");
    for (size_t i = 0; i < RID_HELD_COUNT; i++) {
        sb_printf(b, "railimpactd_sync_single_cases_total{where=\"%s\"} %lu\n", held_names[i],
                  atomic_load(&M.held[i]));
    }
}

static void gauge(rid_strbuf *b, const char *name, const char *help, size_t v)
{
    head(b, name, "gauge", help);
    sb_printf(b, "%s %zu\n", name, v);
}

/* The API layer's caches (trajectory, radiation model, track fit): hits, misses, held. */
static void render_caches(rid_strbuf *b)
{
    ri_api_cache_stat st[8];
    const size_t n = ri_api_cache_stats(st, sizeof st / sizeof st[0]);
    head(b, "railimpactd_cache_hits_total", "counter",
         "Lookups answered from a cache of the API layer.");
    for (size_t i = 0; i < n; i++) {
        sb_printf(b, "railimpactd_cache_hits_total{cache=\"%s\"} %lu\n", st[i].name,
                  st[i].hits);
    }
    head(b, "railimpactd_cache_misses_total", "counter", "Lookups that built the object.");
    for (size_t i = 0; i < n; i++) {
        sb_printf(b, "railimpactd_cache_misses_total{cache=\"%s\"} %lu\n", st[i].name,
                  st[i].misses);
    }
    head(b, "railimpactd_cache_entries", "gauge", "Objects a cache holds (bounded).");
    for (size_t i = 0; i < n; i++) {
        sb_printf(b, "railimpactd_cache_entries{cache=\"%s\"} %zu\n", st[i].name,
                  st[i].entries);
    }
}

void rid_metrics_render(rid_strbuf *b, const rid_gauges *g)
{
    head(b, "railimpactd_build_info", "gauge", "Version of the running daemon.");
    sb_printf(b, "railimpactd_build_info{version=\"%s\"} 1\n", RI_VERSION);
    render_requests(b);
    render_jobs(b);
    gauge(b, "railimpactd_queue_depth", "Jobs waiting for a worker.", g->queue_depth);
    gauge(b, "railimpactd_queue_capacity", "Jobs that may wait before 503.", g->queue_capacity);
    gauge(b, "railimpactd_queued_cases", "Cases not yet started.", g->queued_cases);
    gauge(b, "railimpactd_workers", "Case-computing threads.", g->workers);
    gauge(b, "railimpactd_workers_busy", "Workers computing a case now.", g->workers_busy);
    gauge(b, "railimpactd_jobs_retained", "Jobs held in memory (any state).", g->jobs_retained);
    gauge(b, "railimpactd_retained_result_bytes", "Bytes of results held.", g->retained_bytes);
    gauge(b, "railimpactd_waiting_requests",
          "Requests waiting for a job (wait_s, /v1/predict).", g->waiters);
    gauge(b, "railimpactd_draining", "1 after SIGTERM.", (size_t)(g->draining != 0));
    render_caches(b);
}
