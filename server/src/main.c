/* main.c — railimpactd: configuration, signal handling and the shutdown sequence.
 *
 * SIGTERM/SIGINT are blocked before any thread starts (threads inherit the mask) and
 * taken with sigwait() here. Shutdown: flag draining (readyz 503, new jobs 503) while
 * still answering status requests; give accepted jobs --drain-timeout-s, then cancel the
 * rest; release every suspended request; stop accepting, let open connections finish
 * (bounded), stop MHD; give pending completion callbacks one last attempt
 * (--callback-drain-s, callback.c); join the workers, exit 0. A second signal during the drain
 * skips the rest of the drain time. */
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#include <jansson.h>

#include "callback.h"
#include "config.h"
#include "engine.h"
#include "http.h"
#include "inventories.h"
#include "railimpact_api/api.h"

static int block_signals(sigset_t *set)
{
    sigemptyset(set);
    sigaddset(set, SIGTERM);
    sigaddset(set, SIGINT);
    signal(SIGPIPE, SIG_IGN);
    return pthread_sigmask(SIG_BLOCK, set, NULL);
}

static void print_listening(const rid_config *cfg, unsigned port)
{
    int v6 = strchr(cfg->listen, ':') != NULL && cfg->listen[0] != '[';
    printf("listening on %s%s%s:%u\n", v6 ? "[" : "", cfg->listen, v6 ? "]" : "", port);
    fflush(stdout);
}

/* Every connection can hold two descriptors (its socket and a static file being sent),
 * plus a reserve for the listener, epoll and wake-up pipes, threads and logs. Raises the
 * soft RLIMIT_NOFILE as far as that needs (up to the hard limit); when even the hard limit
 * cannot carry --connection-limit, the limit is lowered to what it carries, loudly. */
static int fit_fd_limit(rid_config *cfg)
{
    const rlim_t reserve = 64 + 4 * (rlim_t)cfg->http_threads;
    rlim_t need = 2 * (rlim_t)cfg->conn_limit + reserve;
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0) {
        return 0;
    }
    if (rl.rlim_cur != RLIM_INFINITY && rl.rlim_cur < need) {
        rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max >= need ? need : rl.rlim_max;
        if (setrlimit(RLIMIT_NOFILE, &rl) != 0 && getrlimit(RLIMIT_NOFILE, &rl) != 0) {
            return 0;
        }
    }
    if (rl.rlim_cur != RLIM_INFINITY && rl.rlim_cur < need) {
        if (rl.rlim_cur < reserve + 8) {
            fprintf(stderr, "railimpactd: RLIMIT_NOFILE %lu is too small to run\n",
                    (unsigned long)rl.rlim_cur);
            return -1;
        }
        unsigned fit = (unsigned)((rl.rlim_cur - reserve) / 2);
        fprintf(stderr,
                "railimpactd: RLIMIT_NOFILE %lu carries %u connections, not "
                "--connection-limit %u: using %u (raise the hard limit, ulimit -Hn)\n",
                (unsigned long)rl.rlim_cur, fit, cfg->conn_limit, fit);
        cfg->conn_limit = fit;
    }
    return 0;
}

/* Drains in a helper thread so that a second signal can cut the drain time short. The
 * prediction jobs and the inventories share the drain time. */
typedef struct drain_arg {
    rid_engine *jobs;
    rid_inventories *inv; /* may be NULL */
    double timeout_s;
    int rc;
    atomic_int finished;
} drain_arg;

static void *drain_main(void *p)
{
    drain_arg *a = p;
    double end = rid_now() + a->timeout_s;
    a->rc = rid_engine_drain(a->jobs, a->timeout_s);
    if (a->inv) {
        double left = end - rid_now();
        a->rc |= rid_inventories_drain(a->inv, left > 0 ? left : 0);
    }
    atomic_store(&a->finished, 1);
    return NULL;
}

static void drain(rid_engine *jobs, rid_inventories *inv, double timeout_s, const sigset_t *set)
{
    drain_arg a = {jobs, inv, timeout_s, 0, 0};
    pthread_t t;
    rid_engine_set_draining(jobs);
    if (inv) {
        rid_inventories_set_draining(inv);
    }
    if (pthread_create(&t, NULL, drain_main, &a) != 0) {
        drain_main(&a);
    } else {
        const struct timespec tick = {0, 100L * 1000 * 1000};
        while (!atomic_load(&a.finished)) {
            if (sigtimedwait(set, NULL, &tick) > 0) {
                fprintf(stderr, "railimpactd: second signal, cancelling the remaining jobs\n");
                rid_engine_cut_drain(jobs);
                if (inv) {
                    rid_inventories_cut_drain(inv);
                }
            }
        }
        pthread_join(t, NULL);
    }
    if (a.rc != 0) {
        fprintf(stderr, "railimpactd: some cases ignored the stop request\n");
    }
}

static rid_callbacks *start_callbacks(const rid_config *cfg)
{
    const char *allow[RID_MAX_CALLBACK_ALLOW];
    for (size_t i = 0; i < cfg->n_callback_allow; i++) {
        allow[i] = cfg->callback_allow[i];
    }
    rid_callbacks_config cc = {.allow = allow,
                               .n_allow = cfg->n_callback_allow,
                               .secret = cfg->callback_secret,
                               .timeout_s = cfg->callback_timeout_s,
                               .max_s = cfg->callback_max_s,
                               .backoff_s = cfg->callback_backoff_s};
    char err[256];
    rid_callbacks *cbs = rid_callbacks_new(&cc, err, sizeof err);
    if (!cbs) {
        fprintf(stderr, "railimpactd: %s\n", err);
    }
    return cbs;
}

int main(int argc, char **argv)
{
    rid_config cfg;
    int rc = rid_config_load(&cfg, argc, argv);
    if (rc != 0) {
        return rc > 0 ? 0 : 2;
    }
    sigset_t set;
    if (rid_config_check_dirs(&cfg) != 0 || fit_fd_limit(&cfg) != 0 ||
        block_signals(&set) != 0) {
        return 1;
    }
    json_object_seed(0);
    ri_api_warm(); /* the track presets' fits: not on the first request */
    rid_callbacks *cbs = start_callbacks(&cfg);
    if (!cbs) {
        return 2;
    }

    rid_engine_config ec = {.queue = cfg.queue,
                            .workers = cfg.workers,
                            .queue_capacity = cfg.queue_capacity,
                            .retain_count = cfg.retain_count,
                            .retain_seconds = cfg.retain_seconds,
                            .retain_bytes = cfg.retain_bytes,
                            .retain_min_s = cfg.retain_min_s,
                            .job_deadline_s = cfg.job_deadline_s,
                            .claim_idle_s = cfg.claim_idle_s,
                            .max_deliveries = cfg.max_deliveries,
                            .inventory_retain = cfg.inventory_retain,
                            .inventory_tmp_dir =
                                cfg.inventory_tmp_dir[0] ? cfg.inventory_tmp_dir : NULL,
                            .on_final = rid_callbacks_job_final,
                            .on_final_ctx = cbs};
    char err[512];
    rid_engine *jobs = rid_engine_open(&ec, err, sizeof err);
    if (!jobs) {
        fprintf(stderr, "railimpactd: %s\n", err);
        rid_callbacks_free(&cbs);
        return 1;
    }
    /* Inventories: jobs of the engine when it computes them (Redis), else computed by the
     * inventory store's own runners (the embedded engine). */
    const rid_inventories_config ic = {
        .runs = cfg.inventory_runs,
        .threads = cfg.workers,
        .queue_capacity = cfg.inventory_queue,
        .retain_count = cfg.inventory_retain,
        .retain_seconds = cfg.retain_seconds,
        .tmp_dir = cfg.inventory_tmp_dir[0] ? cfg.inventory_tmp_dir : NULL,
        .callbacks = cbs,
        .engine = jobs->type->inv_submit ? jobs : NULL};
    rid_inventories *inv = rid_inventories_new(&ic, err, sizeof err);
    if (!inv) {
        fprintf(stderr, "railimpactd: %s\n", err);
        rid_engine_free(&jobs);
        rid_callbacks_free(&cbs);
        return 1;
    }
    unsigned port = 0;
    rid_http *http = rid_http_start(&cfg, jobs, inv, cbs, &port);
    if (!http) {
        rid_inventories_free(&inv);
        rid_engine_free(&jobs);
        rid_callbacks_free(&cbs);
        return 1;
    }
    print_listening(&cfg, port);
    fprintf(stderr, "railimpactd %s: %s engine, %u workers, queue %u, max body %zu bytes%s\n",
            RI_VERSION, jobs->type->name, cfg.workers, cfg.queue_capacity, cfg.max_body_bytes,
            cfg.token[0] ? ", bearer token required" : "");

    int sig = 0;
    while (sigwait(&set, &sig) != 0) {
    }
    fprintf(stderr, "railimpactd: signal %d, draining (up to %g s)\n", sig,
            cfg.drain_timeout_s);
    drain(jobs, inv, cfg.drain_timeout_s, &set);
    rid_engine_release_waiters(jobs);
    if (inv) {
        rid_inventories_release_waiters(inv);
    }
    rid_http_stop(&http, 2.0);
    rid_callbacks_stop(cbs, cfg.callback_drain_s); /* before the stores: it records there */
    rid_inventories_free(&inv);
    rid_engine_free(&jobs);
    rid_callbacks_free(&cbs);
    fprintf(stderr, "railimpactd: stopped\n");
    return 0;
}
