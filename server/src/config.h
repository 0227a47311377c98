/* config.h — railimpactd settings: defaults, RAILIMPACTD_* environment variables and
 * command-line flags (flags win over the environment). */
#ifndef RID_CONFIG_H
#define RID_CONFIG_H

#include <stddef.h>

#define RID_MAX_ORIGINS 16
#define RID_MAX_CALLBACK_ALLOW 16

typedef struct rid_config {
    char listen[64];            /* IPv4 or IPv6 literal; default 127.0.0.1 */
    unsigned port;              /* 0: pick a free port */
    unsigned workers;           /* case-computing threads; default = number of cores */
    unsigned http_threads;      /* MHD polling threads (thread pool); default 2 */
    unsigned parse_threads;     /* request parsing threads; default 2 */
    unsigned queue_capacity;    /* jobs waiting for a worker; default 64 */
    size_t max_body_bytes;      /* default 1 MiB */
    size_t max_cases;           /* cases per asynchronous job; default 1000 */
    size_t sync_max_cases;      /* cases per POST /v1/predict; default 8 */
    double sync_inline_ms;      /* a sync single case's time on its HTTP thread; 0: never */
    unsigned retain_count;      /* finished jobs kept; default 1000 */
    size_t retain_bytes;        /* bytes of results kept; default 256 MiB */
    unsigned retain_seconds;    /* finished jobs kept this long; default 3600 */
    double job_deadline_s;      /* wall time from acceptance; default 120 */
    double drain_timeout_s;     /* default 8 (under docker stop's 10 s) */
    unsigned conn_timeout_s;    /* idle connection timeout; default 30 */
    double header_timeout_s;    /* request line + headers must arrive in this; 10 */
    double body_timeout_s;      /* a request body must arrive in this; default 60 */
    size_t conn_memory_limit;   /* MHD per-connection pool; default 64 KiB */
    unsigned conn_limit;        /* concurrent connections; default 4096 */
    unsigned conn_limit_per_ip; /* concurrent connections per client address; 256 */
    char token[256];            /* bearer token (--token or --token-file); "" = none */
    unsigned token_layers;      /* 1 environment, 2 command line: set at most once each */
    char origins[RID_MAX_ORIGINS][128]; /* CORS allow-list; "*" allows any */
    size_t n_origins;
    char static_dir[512];        /* "" = none */
    double claim_idle_s;         /* redis: visibility timeout (XAUTOCLAIM); 0 = derived */
    unsigned max_deliveries;     /* redis: deliveries of a case before it is failed */
    char queue[256];             /* job engine: "" or "memory", redis://HOST:PORT[/DB] */
    double retain_min_s;         /* an unfetched result stays this long at least; default 60 */
    size_t max_response_bytes;   /* estimated response size refused above; default 512 MiB */
    unsigned max_waiters;        /* suspended waiting requests; default 1024 */
    unsigned inventory_runs;     /* inventories computed at once; default 1 */
    size_t max_inventory_bytes;  /* POST /v1/inventories body; default 64 MiB */
    unsigned inventory_queue;    /* accepted inventories waiting; default 8 */
    unsigned inventory_retain;   /* finished inventories kept; default 32 */
    char inventory_tmp_dir[512]; /* record files and table pages; "" = $TMPDIR or /tmp */
    char callback_allow[RID_MAX_CALLBACK_ALLOW][512]; /* URL prefixes callbacks may go to */
    size_t n_callback_allow;
    char callback_secret[256]; /* --callback-secret-file / RAILIMPACTD_CALLBACK_SECRET */
    double callback_timeout_s; /* one delivery attempt; default 10 */
    double callback_max_s;     /* no attempt later than this after the job ended; 300 */
    double callback_backoff_s; /* first retry delay, doubling; default 1 */
    double callback_drain_s;   /* on SIGTERM, the last chance of pending deliveries; 2 */
} rid_config;

/* Defaults, then the environment, then argv. Returns 0 to run, 1 when --help was printed,
 * -1 on a bad flag (message on stderr). */
int rid_config_load(rid_config *c, int argc, char **argv);

/* The directories the configuration names exist and take files (--inventory-tmp-dir: a
 * file is created and removed there). 0, or -1 with the reason on stderr. */
int rid_config_check_dirs(const rid_config *c);

#endif
