/* railimpact_api/api.h — the JSON contract (v1) shared by the CLI and the server.
 *
 * Flow: ri_api_parse() validates a request body into an immutable ri_request; the
 * request expands into cases (one per speed, or per point of a sweep grid) that
 * ri_api_run_case() computes independently — any thread, one ri_api_worker each —
 * and ri_api_response() assembles {"model": ..., "cases": [...]}. ri_api_predict()
 * does all of it in one call. User units (mm, km/h, kN) live only here.
 *
 * Ownership: functions returning json_t * return a NEW reference (caller decrefs);
 * ri_request and ri_api_worker are released with their _free(&p). */
#ifndef RAILIMPACT_API_H
#define RAILIMPACT_API_H

#include <jansson.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* An RFC 9457 problem: status 400 (malformed JSON), 422 (invalid values), 500, ... */
typedef struct ri_api_problem {
    int status;        /* HTTP status it maps to */
    char title[96];    /* short, fixed per kind: "Invalid request", "Malformed JSON" */
    char detail[512];  /* what is wrong, with the value */
    char pointer[256]; /* JSON path of the field, e.g. "/vehicle/speed_kmh" ("" if none) */
    int line, column;  /* for malformed JSON (1-based), 0 otherwise */
} ri_api_problem;

/* {"type": "about:blank" or a doc URL, "title", "status", "detail", "field", "line", "column"}.
 */
json_t *ri_api_problem_json(const ri_api_problem *pb);

typedef struct ri_request ri_request; /* opaque, immutable after parse; shareable */

/* Parses and validates a request body (need not be NUL-terminated). On success returns 0
 * and *out (caller owns). On failure returns -1, *out = NULL and fills *pb. */
int ri_api_parse(const char *body, size_t len, ri_request **out, ri_api_problem *pb);
/* Same, from an already-parsed JSON object (borrowed). */
int ri_api_parse_json(json_t *root, ri_request **out, ri_api_problem *pb);
void ri_request_free(ri_request **p);

size_t ri_request_case_count(const ri_request *rq);
/* An upper estimate of the bytes of the response (JSON; its CSV tables are smaller), from
 * the request alone: cases × history samples × columns × the longest number, plus the
 * geometry and an allowance per case. Servers refuse a request above their limit before
 * computing it. */
double ri_request_response_bytes(const ri_request *rq);

typedef struct ri_api_worker ri_api_worker; /* per-thread workspace */
ri_api_worker *ri_api_worker_new(void);
void ri_api_worker_free(ri_api_worker **p);

/* Cooperative cancellation: polled during a case; non-zero stops it. May be NULL. */
typedef int (*ri_api_stop_fn)(void *ctx);

/* Computes case i (0-based) into *case_out (new reference). 0 ok, -1 failed (*pb). */
int ri_api_run_case(const ri_request *rq, size_t i, ri_api_worker *wk, ri_api_stop_fn stop,
                    void *stop_ctx, json_t **case_out, ri_api_problem *pb);

/* {"model": ..., "cases": cases}. cases is borrowed (an array of case objects); "model" is
 * rq's own object, shared (reference-counted): read it, never modify it. */
json_t *ri_api_response(const ri_request *rq, json_t *cases);

/* Whole request → response in one call (the CLI uses this). NULL on failure (*pb). */
json_t *ri_api_predict(const char *body, size_t len, ri_api_problem *pb);

/* The choices and limits a client may use, from the tables the parser validates against
 * (served as GET /v1/presets): {"tracks": [{"id", "description", "parameters",
 * "receptance_fit"?}], "wheels": [...], "joint_types": [...], "radiation": {"models",
 * "track_types", "wheel_roughness", "rail_roughness", "wheel_diameters_mm"}, "analysis":
 * {"bands_hz", "defaults"}, "limits": {"max_cases", ..., "fields": {pointer: {"unit",
 * "min", "min_exclusive", "max", "default"?}}}}. New reference; NULL if out of memory. */
json_t *ri_api_presets(void);

/* Process exit status for a failure, shared by the CLI and the tests: 2 for an invalid
 * request (status 400 or 422), 1 for a computation failure (any other status). */
int ri_api_exit_code(const ri_api_problem *pb);

/* The process-wide caches of the API layer (trajectory per joint and wheel radius,
 * radiation model per configuration, track fit per parameter set): hits, misses and
 * entries held, for /metrics. Fills up to cap entries, returns how many. Thread-safe. */
typedef struct ri_api_cache_stat {
    const char *name; /* "trajectory", "radiation", "track_fit" (static) */
    unsigned long hits, misses;
    size_t entries, capacity;
} ri_api_cache_stat;
size_t ri_api_cache_stats(ri_api_cache_stat *out, size_t cap);

/* Computes now what the first request of a process computes once: the receptance fits of
 * the two track presets and their comparison with the full model (together ~2-3 ms).
 * Optional (every request computes what it needs on first use); a server calls it at
 * start so that its first request costs what the others do. Thread-safe, idempotent. */
void ri_api_warm(void);

/* Serialisation used by both CLI and server: compact, keys in insertion order,
 * reals with up to 10 significant digits. Caller frees with free(). */
char *ri_api_dumps(const json_t *v);

#ifdef __cplusplus
}
#endif
#endif
