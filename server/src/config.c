/* config.c — one table of options drives defaults, the environment (RAILIMPACTD_<NAME>,
 * dashes as underscores, upper case), the command line (--name value or --name=value) and
 * --help, so the three cannot drift. Numbers are parsed with strtoull/strtod and
 * range-checked; a bad value is an error, never silently clamped. */
#include "config.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

typedef enum opt_kind {
    OPT_STR,
    OPT_UINT,
    OPT_SIZE,
    OPT_DOUBLE,
    OPT_ORIGINS,
    OPT_TOKEN,      /* a non-empty string into token */
    OPT_TOKEN_FILE, /* the first line of a file into token */
    OPT_ALLOW, /* URL prefixes into callback_allow (repeatable, or a blank-separated list) */
    OPT_SECRET_FILE /* the first line of a file into a string (never argv in clear) */
} opt_kind;

typedef struct opt_def {
    const char *name;
    opt_kind kind;
    size_t offset; /* into rid_config */
    size_t str_cap;
    double lo, hi;
    const char *help;
} opt_def;

#define OFF(f) offsetof(rid_config, f)
#define STR_OF(kind, f) kind, OFF(f), sizeof(((rid_config *)0)->f)
#define STR(f) STR_OF(OPT_STR, f)

static const opt_def opts[] = {
    {"listen", STR(listen), 0, 0, "address to bind (default 127.0.0.1; 0.0.0.0 for all)"},
    {"port", OPT_UINT, OFF(port), 0, 0, 65535, "TCP port (default 8080; 0 picks a free one)"},
    {"workers", OPT_UINT, OFF(workers), 0, 1, 256, "case-computing threads (default: cores)"},
    {"http-threads", OPT_UINT, OFF(http_threads), 0, 1, 64, "HTTP polling threads (default 2)"},
    {"parse-threads", OPT_UINT, OFF(parse_threads), 0, 1, 64,
     "request-parsing threads, off the HTTP threads (default 2; the embedded engine adds "
     "--workers more, which compute synchronous single cases in idle worker slots)"},
    {"queue-capacity", OPT_UINT, OFF(queue_capacity), 0, 1, 1e6,
     "asynchronous jobs waiting for a worker before 503 (default 256; synchronous requests "
     "are bounded by --max-waiters)"},
    {"max-body-bytes", OPT_SIZE, OFF(max_body_bytes), 0, 64, 1e9,
     "largest request body (default 1048576)"},
    {"max-cases", OPT_SIZE, OFF(max_cases), 0, 1, 1e6,
     "cases per job (default 1000, the API layer caps at 1000 too)"},
    {"sync-max-cases", OPT_SIZE, OFF(sync_max_cases), 0, 1, 1e6,
     "cases accepted by POST /v1/predict (default 8)"},
    {"sync-inline-ms", OPT_DOUBLE, OFF(sync_inline_ms), 0, 0, 1000,
     "> 0: a synchronous single case is parsed and computed on the HTTP thread that received "
     "it for at most this long, then moved to a worker (default 0: on the parse pool)"},
    {"retain-count", OPT_UINT, OFF(retain_count), 0, 0, 1e7,
     "finished jobs kept for GET (default 1000)"},
    {"retain-bytes", OPT_SIZE, OFF(retain_bytes), 0, 0, 1e12,
     "bytes of finished results kept (default 268435456)"},
    {"retain-seconds", OPT_UINT, OFF(retain_seconds), 0, 1, 1e7,
     "seconds a finished job is kept (default 3600)"},
    {"job-deadline-s", OPT_DOUBLE, OFF(job_deadline_s), 0, 0.001, 86400,
     "wall-time budget of a job from its first case (default 120)"},
    {"drain-timeout-s", OPT_DOUBLE, OFF(drain_timeout_s), 0, 0, 3600,
     "on SIGTERM, time given to accepted jobs (default 8)"},
    {"connection-timeout-s", OPT_UINT, OFF(conn_timeout_s), 0, 2, 3600,
     "idle connection timeout (default 30)"},
    {"header-timeout-s", OPT_DOUBLE, OFF(header_timeout_s), 0, 0.1, 3600,
     "time a client has to send a request line and headers (default 10)"},
    {"body-timeout-s", OPT_DOUBLE, OFF(body_timeout_s), 0, 0.1, 3600,
     "time a client has to send a request body (default 60)"},
    {"connection-memory-limit", OPT_SIZE, OFF(conn_memory_limit), 0, 8192, 1 << 20,
     "MHD per-connection memory for headers (default 65536)"},
    {"connection-limit", OPT_UINT, OFF(conn_limit), 0, 4, 60000,
     "concurrent connections (default 4096; lowered to what RLIMIT_NOFILE carries)"},
    {"connection-limit-per-ip", OPT_UINT, OFF(conn_limit_per_ip), 0, 0, 60000,
     "concurrent connections from one client address (default 256; 0: no limit)"},
    {"token", STR_OF(OPT_TOKEN, token), 0, 0,
     "require Authorization: Bearer <token> (default: none); visible in ps, prefer "
     "--token-file"},
    {"token-file", STR_OF(OPT_TOKEN_FILE, token), 0, 0,
     "read the bearer token from the first line of this file"},
    {"cors-origin", OPT_ORIGINS, 0, 0, 0, 0,
     "allowed CORS origin; repeatable or comma list; * for any (default: none)"},
    {"static-dir", STR(static_dir), 0, 0,
     "dashboard files served at / and other non-API paths (default: none)"},
    {"claim-idle-s", OPT_DOUBLE, OFF(claim_idle_s), 0, 0, 3600,
     "redis: seconds a delivered case may stay silent before another replica takes it over "
     "(default: the job deadline, within [5, 60])"},
    {"max-deliveries", OPT_UINT, OFF(max_deliveries), 0, 1, 100,
     "redis: deliveries of a case whose worker died before it is failed (default 3)"},
    {"queue", STR(queue), 0, 0,
     "job engine: memory (default, in this process) or redis://HOST:PORT[/DB]"},
    {"retain-min-seconds", OPT_DOUBLE, OFF(retain_min_s), 0, 0, 86400,
     "a result nobody fetched yet is kept this long whatever the limits (default 60)"},
    {"max-response-bytes", OPT_SIZE, OFF(max_response_bytes), 0, 4096, 1e12,
     "largest response a request may cause, estimated before computing (default "
     "536870912)"},
    {"max-waiters", OPT_UINT, OFF(max_waiters), 0, 1, 1e6,
     "requests waiting for a job at once; beyond, GET ?wait_s answers at once (default "
     "1024)"},
    {"max-inventory-bytes", OPT_SIZE, OFF(max_inventory_bytes), 0, 64, 1e10,
     "largest POST /v1/inventories body, JSON or the uploaded files (default 67108864)"},
    {"inventory-runs", OPT_UINT, OFF(inventory_runs), 0, 1, 64,
     "inventories computed at once, each on --workers threads of its own (default 1)"},
    {"inventory-queue", OPT_UINT, OFF(inventory_queue), 0, 1, 1e5,
     "accepted inventories waiting to be computed before 503 (default 8)"},
    {"inventory-retain-count", OPT_UINT, OFF(inventory_retain), 0, 0, 1e5,
     "finished inventories kept for GET, also bounded by --retain-seconds (default 32)"},
    {"inventory-tmp-dir", STR(inventory_tmp_dir), 0, 0,
     "directory of the inventories' record files and table pages, unlinked when created "
     "(default: $TMPDIR, else /tmp); checked at start"},
    {"callback-allow", OPT_ALLOW, 0, 0, 0, 0,
     "URL prefix a job's completion callback may go to; repeatable (default: none, callbacks "
     "refused)"},
    {"callback-secret-file", STR_OF(OPT_SECRET_FILE, callback_secret), 0, 0,
     "HMAC-SHA256 key of the callbacks' signature, first line of this file (or "
     "RAILIMPACTD_CALLBACK_SECRET)"},
    {"callback-timeout-s", OPT_DOUBLE, OFF(callback_timeout_s), 0, 0.1, 600,
     "time one callback delivery attempt may take (default 10)"},
    {"callback-max-s", OPT_DOUBLE, OFF(callback_max_s), 0, 0, 86400,
     "no callback attempt starts later than this after the job ended (default 300)"},
    {"callback-backoff-s", OPT_DOUBLE, OFF(callback_backoff_s), 0, 0.01, 3600,
     "delay before the first callback retry, doubling at each (default 1, at most 300)"},
    {"callback-drain-s", OPT_DOUBLE, OFF(callback_drain_s), 0, 0, 600,
     "on SIGTERM, time given to pending callbacks for one last attempt (default 2)"},
};
#define N_OPTS (sizeof opts / sizeof opts[0])

static void defaults(rid_config *c)
{
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    memset(c, 0, sizeof *c);
    snprintf(c->listen, sizeof c->listen, "127.0.0.1");
    c->port = 8080;
    c->workers = ncpu > 0 ? (unsigned)ncpu : 1;
    c->http_threads = 2;
    c->parse_threads = 2;
    c->queue_capacity = 256;
    c->max_deliveries = 3;
    c->max_body_bytes = 1u << 20;
    c->max_cases = 1000;
    c->sync_max_cases = 8;
    c->sync_inline_ms = 0; /* more throughput, but a worse tail on a loaded machine */
    c->retain_count = 1000;
    c->retain_bytes = (size_t)256 << 20;
    c->retain_seconds = 3600;
    c->job_deadline_s = 120;
    c->drain_timeout_s = 8;
    c->conn_timeout_s = 30;
    c->header_timeout_s = 10;
    c->body_timeout_s = 60;
    c->conn_memory_limit = (size_t)64 * 1024;
    c->conn_limit = 4096;
    c->conn_limit_per_ip = 256;
    c->retain_min_s = 60;
    c->max_response_bytes = (size_t)512 << 20;
    c->max_waiters = 1024;
    c->max_inventory_bytes = (size_t)64 << 20;
    c->inventory_runs = 1;
    c->inventory_queue = 8;
    c->inventory_retain = 32;
    c->callback_timeout_s = 10;
    c->callback_max_s = 300;
    c->callback_backoff_s = 1;
    c->callback_drain_s = 2;
}

/* Blank-separated URL prefixes (a URL has no blanks) appended to callback_allow. */
static int add_allow(rid_config *c, const char *list)
{
    for (const char *p = list; *p;) {
        p += strspn(p, " \t\r\n");
        size_t n = strcspn(p, " \t\r\n");
        if (n == 0) {
            break;
        }
        if (c->n_callback_allow == RID_MAX_CALLBACK_ALLOW || n >= sizeof c->callback_allow[0]) {
            fprintf(stderr, "railimpactd: too many (max %d) or too long callback prefixes\n",
                    RID_MAX_CALLBACK_ALLOW);
            return -1;
        }
        memcpy(c->callback_allow[c->n_callback_allow], p, n);
        c->callback_allow[c->n_callback_allow++][n] = '\0';
        p += n;
    }
    return 0;
}

static int add_origins(rid_config *c, const char *list)
{
    const char *p = list;
    while (*p) {
        size_t n = strcspn(p, ",");
        const char *s = p;
        while (n > 0 && isspace((unsigned char)*s)) {
            s++;
            n--;
        }
        while (n > 0 && isspace((unsigned char)s[n - 1])) {
            n--;
        }
        if (n == 4 && strncasecmp(s, "null", 4) == 0) {
            fprintf(stderr, "railimpactd: --cors-origin null would grant sandboxed and file: "
                            "pages; list real origins or *\n");
            return -1;
        }
        if (n > 0) {
            if (c->n_origins == RID_MAX_ORIGINS || n >= sizeof c->origins[0]) {
                fprintf(stderr, "railimpactd: too many or too long CORS origins\n");
                return -1;
            }
            memcpy(c->origins[c->n_origins], s, n);
            c->origins[c->n_origins++][n] = '\0';
        }
        p += strcspn(p, ",");
        if (*p == ',') {
            p++;
        }
    }
    return 0;
}

static int set_str(void *dst, const opt_def *o, const char *v, size_t n, const char *src)
{
    if (n >= o->str_cap) {
        fprintf(stderr, "railimpactd: %s %s: value too long\n", src, o->name);
        return -1;
    }
    memcpy(dst, v, n);
    ((char *)dst)[n] = '\0';
    return 0;
}

/* The first line of a token or secret file, trailing white space removed. Opened non-blocking
 * (a FIFO must not hang the start) and read only if it is a regular file. */
static int read_token_file(void *dst, const opt_def *o, const char *path, const char *src)
{
    char buf[512];
    ssize_t n = -1;
    struct stat st;
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0 && fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) {
        n = read(fd, buf, sizeof buf - 1);
        if (st.st_mode & (S_IRWXG | S_IRWXO)) {
            fprintf(stderr, "railimpactd: warning: --%s %s is readable by others\n", o->name,
                    path);
        }
    }
    if (fd >= 0) {
        close(fd);
    }
    if (n < 0) {
        fprintf(stderr, "railimpactd: %s %s: cannot read '%s' as a regular file\n", src,
                o->name, path);
        return -1;
    }
    buf[n] = '\0';
    size_t len = strcspn(buf, "\r\n");
    while (len > 0 && isspace((unsigned char)buf[len - 1])) {
        len--;
    }
    if (len == 0) {
        fprintf(stderr, "railimpactd: %s %s: '%s' holds nothing\n", src, o->name, path);
        return -1;
    }
    return set_str(dst, o, buf, len, src);
}

/* --token and --token-file fill one field; each layer (environment, command line) may set
 * it once, and never to "" (that would silently turn authentication off). */
static int set_token(rid_config *c, const opt_def *o, const char *v, const char *src)
{
    unsigned layer = strcmp(src, "option") == 0 ? 2u : 1u;
    if (c->token_layers & layer) {
        fprintf(stderr, "railimpactd: give the token once (--token or --token-file)\n");
        return -1;
    }
    c->token_layers |= layer;
    void *dst = (char *)c + o->offset;
    if (o->kind == OPT_TOKEN_FILE) {
        return read_token_file(dst, o, v, src);
    }
    if (!*v) {
        fprintf(stderr,
                "railimpactd: %s %s: the token is empty; omit the option to run without one\n",
                src, o->name);
        return -1;
    }
    return set_str(dst, o, v, strlen(v), src);
}

static int set_opt(rid_config *c, const opt_def *o, const char *v, const char *src)
{
    char *end = NULL;
    void *dst = (char *)c + o->offset;
    double d = 0;
    errno = 0;
    switch (o->kind) {
    case OPT_STR:
        return set_str(dst, o, v, strlen(v), src);
    case OPT_TOKEN:
    case OPT_TOKEN_FILE:
        return set_token(c, o, v, src);
    case OPT_ORIGINS:
        return add_origins(c, v);
    case OPT_ALLOW:
        return add_allow(c, v);
    case OPT_SECRET_FILE:
        return read_token_file(dst, o, v, src);
    case OPT_DOUBLE:
        d = strtod(v, &end);
        break;
    default:
        if (*v == '-') {
            end = (char *)v; /* strtoull would accept "-1" */
        } else {
            d = (double)strtoull(v, &end, 10);
        }
        break;
    }
    if (end == v || *end != '\0' || errno != 0 || !(d >= o->lo && d <= o->hi)) {
        fprintf(stderr, "railimpactd: %s %s: '%s' is not a number in [%g, %g]\n", src, o->name,
                v, o->lo, o->hi);
        return -1;
    }
    if (o->kind == OPT_DOUBLE) {
        *(double *)dst = d;
    } else if (o->kind == OPT_UINT) {
        *(unsigned *)dst = (unsigned)d;
    } else {
        *(size_t *)dst = (size_t)d;
    }
    return 0;
}

static int load_env(rid_config *c)
{
    for (size_t i = 0; i < N_OPTS; i++) {
        char env[64] = "RAILIMPACTD_";
        size_t k = strlen(env);
        for (const char *p = opts[i].name; *p && k + 1 < sizeof env; p++) {
            int up = *p == '-' ? '_' : toupper((unsigned char)*p);
            env[k++] = (char)up;
        }
        env[k] = '\0';
        /* getenv is safe here: rid_config_load runs in main before any thread starts. */
        const char *v = getenv(env); /* NOLINT(concurrency-mt-unsafe) */
        if (v && *v && set_opt(c, &opts[i], v, "environment") != 0) {
            return -1;
        }
    }
    return 0;
}

/* RAILIMPACTD_CALLBACK_SECRET: the secret itself (a --callback-secret-file replaces it);
 * never a flag, so that it is not in argv. */
static int env_secret(rid_config *c)
{
    /* getenv is safe here: rid_config_load runs in main before any thread starts. */
    const char *v = getenv("RAILIMPACTD_CALLBACK_SECRET"); /* NOLINT(concurrency-mt-unsafe) */
    if (!v || !*v || c->callback_secret[0]) {
        return 0;
    }
    if (strlen(v) >= sizeof c->callback_secret) {
        fprintf(stderr, "railimpactd: RAILIMPACTD_CALLBACK_SECRET: too long (max %zu bytes)\n",
                sizeof c->callback_secret - 1);
        return -1;
    }
    snprintf(c->callback_secret, sizeof c->callback_secret, "%s", v);
    return 0;
}

static void usage(void)
{
    printf("usage: railimpactd [options]\n"
           "HTTP/JSON service for wheel/rail impact predictions (see docs/server.md).\n"
           "Every option can also be set as RAILIMPACTD_<NAME> (e.g. RAILIMPACTD_PORT=0).\n\n");
    for (size_t i = 0; i < N_OPTS; i++) {
        printf("  --%-24s %s\n", opts[i].name, opts[i].help);
    }
    printf("  --%-24s %s\n", "help", "print this and exit");
}

static const opt_def *find_opt(const char *name, size_t n)
{
    for (size_t i = 0; i < N_OPTS; i++) {
        if (strlen(opts[i].name) == n && strncmp(opts[i].name, name, n) == 0) {
            return &opts[i];
        }
    }
    return NULL;
}

int rid_config_check_dirs(const rid_config *c)
{
    const char *dir = c->inventory_tmp_dir;
    struct stat st;
    if (!dir[0]) {
        return 0; /* $TMPDIR or /tmp, as the library chooses */
    }
    /* strerror is safe here: rid_config_check_dirs runs in main before any thread starts */
    const int found = stat(dir, &st) == 0;
    if (!found || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "railimpactd: --inventory-tmp-dir %s: %s\n", dir,
                found ? "not a directory"
                      : strerror(errno)); /* NOLINT(concurrency-mt-unsafe) */
        return -1;
    }
    char path[sizeof c->inventory_tmp_dir + 32];
    snprintf(path, sizeof path, "%s/railimpactd-check-XXXXXX", dir);
    const int fd = mkstemp(path); /* what the inventories will do; access() ignores root */
    if (fd < 0) {
        fprintf(stderr, "railimpactd: --inventory-tmp-dir %s: cannot create a file there: %s\n",
                dir, strerror(errno)); /* NOLINT(concurrency-mt-unsafe) */
        return -1;
    }
    close(fd);
    unlink(path);
    return 0;
}

int rid_config_load(rid_config *c, int argc, char **argv)
{
    int env_origins = 1, env_allow = 1;
    defaults(c);
    if (load_env(c) != 0 || env_secret(c) != 0) {
        return -1;
    }
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage();
            return 1;
        }
        if (strncmp(a, "--", 2) != 0) {
            fprintf(stderr, "railimpactd: unexpected argument '%s' (try --help)\n", a);
            return -1;
        }
        a += 2;
        const char *eq = strchr(a, '=');
        size_t n = eq ? (size_t)(eq - a) : strlen(a);
        const opt_def *o = find_opt(a, n);
        if (!o) {
            fprintf(stderr, "railimpactd: unknown option '--%.*s' (try --help)\n", (int)n, a);
            return -1;
        }
        const char *v = eq ? eq + 1 : (i + 1 < argc ? argv[++i] : NULL);
        if (!v) {
            fprintf(stderr, "railimpactd: --%s needs a value\n", o->name);
            return -1;
        }
        if (o->kind == OPT_ORIGINS && env_origins) {
            c->n_origins = 0; /* flags replace the environment's list */
            env_origins = 0;
        }
        if (o->kind == OPT_ALLOW && env_allow) {
            c->n_callback_allow = 0; /* likewise */
            env_allow = 0;
        }
        if (set_opt(c, o, v, "option") != 0) {
            return -1;
        }
    }
    return 0;
}
