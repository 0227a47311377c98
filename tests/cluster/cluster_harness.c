/* cluster_harness.c — see cluster_harness.h. scripts/cluster.sh is the one process
 * manager (the same script people use); this file runs it with posix_spawn, reads the
 * state directory it writes (env, replica-K.pid, replica-K.exit) and talks to Redis with
 * hiredis for what the HTTP API does not show (pending entries, stream length). */
#include "cluster_harness.h"

#include <errno.h>
#include <fcntl.h>
#include <hiredis/hiredis.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void nap(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

static int on_path(const char *prog)
{
    const char *path = getenv("PATH"); /* NOLINT(concurrency-mt-unsafe): single-threaded */
    char buf[4096], full[4352];
    snprintf(buf, sizeof buf, "%s", path ? path : "/usr/bin:/bin");
    char *save = NULL;
    for (char *d = strtok_r(buf, ":", &save); d; d = strtok_r(NULL, ":", &save)) {
        snprintf(full, sizeof full, "%s/%s", d, prog);
        if (access(full, X_OK) == 0) {
            return 1;
        }
    }
    /* Debian installs redis-server and haproxy in /usr/sbin, not always on a user's PATH */
    snprintf(full, sizeof full, "/usr/sbin/%s", prog);
    return access(full, X_OK) == 0;
}

int cl_available(void)
{
    if (on_path("redis-server") && on_path("haproxy")) {
        return 1;
    }
    printf("SKIP: redis-server or haproxy is not installed (scripts/setup-deps.sh test)\n");
    return 0;
}

/* Runs sh cluster.sh argv... with extra environment; returns its exit status. */
static int run_script(const char *const *args, const char *const *env)
{
    const char *argv[48];
    size_t k = 0;
    argv[k++] = "sh";
    argv[k++] = RI_CLUSTER_SH;
    for (; args && args[k - 2] && k < 46; k++) {
        argv[k] = args[k - 2];
    }
    argv[k] = NULL;
    char *envp[256];
    size_t n = 0;
    for (char **e = environ; *e && n < 200; e++) {
        envp[n++] = *e;
    }
    /* redis-server and haproxy live in /usr/sbin on Debian */
    static char path[4200];
    const char *p = getenv("PATH"); /* NOLINT(concurrency-mt-unsafe): single-threaded */
    snprintf(path, sizeof path, "PATH=%s:/usr/sbin:/sbin", p ? p : "/usr/bin:/bin");
    for (size_t i = 0; i < n; i++) {
        if (strncmp(envp[i], "PATH=", 5) == 0) {
            envp[i] = path;
        }
    }
    for (size_t i = 0; env && env[i] && n < 254; i++) {
        envp[n++] = (char *)env[i];
    }
    envp[n] = NULL;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    pid_t pid;
    int rc = posix_spawn(&pid, "/bin/sh", &fa, NULL, (char *const *)argv, envp);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
        return -1;
    }
    int st = 0;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static long read_num(const char *dir, const char *file)
{
    char path[512], buf[64] = "";
    snprintf(path, sizeof path, "%s/%s", dir, file);
    FILE *f = fopen(path, "r");
    if (!f) {
        return -1;
    }
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *end = NULL;
    long v = strtol(buf, &end, 10);
    return end == buf ? -1 : v;
}

static void set_base(ht_daemon *d, unsigned port)
{
    d->port = port;
    snprintf(d->base, sizeof d->base, "http://127.0.0.1:%u", port);
}

int cl_refresh(cl_cluster *c, unsigned k)
{
    char f[64];
    snprintf(f, sizeof f, "replica-%u.pid", k);
    long pid = read_num(c->dir, f);
    snprintf(f, sizeof f, "replica-%u.port", k);
    long port = read_num(c->dir, f);
    if (pid <= 0 || port <= 0) {
        return -1;
    }
    c->replica[k - 1].pid = (pid_t)pid;
    set_base(&c->replica[k - 1], (unsigned)port);
    return 0;
}

int cl_start(cl_cluster *c, unsigned n, const char *const *args, const char *const *env)
{
    memset(c, 0, sizeof *c);
    const char *tmp = getenv("TMPDIR"); /* NOLINT(concurrency-mt-unsafe): single-threaded */
    snprintf(c->dir, sizeof c->dir, "%s/ri-cluster-test.XXXXXX", tmp ? tmp : "/tmp");
    if (!mkdtemp(c->dir) || n == 0 || n > CL_MAX_REPLICAS) {
        return -1;
    }
    c->n = n;
    c->env = env;
    char ns[16];
    snprintf(ns, sizeof ns, "%u", n);
    const char *argv[40] = {"start", "-n", ns, "-d", c->dir, "-b", RID_DAEMON_PATH, "--"};
    size_t k = 8;
    for (size_t i = 0; args && args[i] && k < 39; i++) {
        argv[k++] = args[i];
    }
    argv[k] = NULL;
    if (run_script(argv, env) != 0) {
        return -1;
    }
    long hp = read_num(c->dir, "haproxy.port"), rp = read_num(c->dir, "redis.port");
    if (hp <= 0 || rp <= 0) {
        return -1;
    }
    set_base(&c->proxy, (unsigned)hp);
    c->redis_port = (unsigned)rp;
    for (unsigned i = 1; i <= n; i++) {
        if (cl_refresh(c, i) != 0) {
            return -1;
        }
    }
    return cl_wait_ready(c, 20.0);
}

static void remove_dir(const char *dir)
{
    const char *argv[] = {"rm", "-rf", dir, NULL};
    pid_t pid;
    if (posix_spawn(&pid, "/bin/rm", NULL, NULL, (char *const *)argv, environ) == 0) {
        int st;
        waitpid(pid, &st, 0);
    }
}

void cl_stop(cl_cluster *c)
{
    if (!c->dir[0]) {
        return;
    }
    const char *argv[] = {"stop", "-d", c->dir, NULL};
    run_script(argv, NULL);
    if (!getenv("RI_KEEP_CLUSTER")) { /* NOLINT(concurrency-mt-unsafe): single-threaded */
        remove_dir(c->dir);
    }
    c->dir[0] = '\0';
}

int cl_run(cl_cluster *c, const char *cmd, unsigned k)
{
    char ks[16];
    snprintf(ks, sizeof ks, "%u", k);
    const char *with_k[] = {cmd, ks, "-d", c->dir, NULL};
    const char *without[] = {cmd, "-d", c->dir, NULL};
    int rc = run_script(k ? with_k : without, c->env);
    if (rc == 0 && k) {
        rc = cl_refresh(c, k);
    }
    return rc;
}

int cl_exit_status(const cl_cluster *c, unsigned k, double timeout_s)
{
    char f[64];
    snprintf(f, sizeof f, "replica-%u.exit", k);
    double end = now_s() + timeout_s;
    for (;;) {
        long v = read_num(c->dir, f);
        if (v >= 0) {
            return (int)v;
        }
        if (now_s() > end) {
            return -1;
        }
        nap(0.05);
    }
}

static int status_of(const ht_daemon *d, const char *path)
{
    ht_resp r;
    int st = ht_request(d, "GET", path, NULL, NULL, 0, 0, &r) == 0 ? (int)r.status : 0;
    ht_resp_free(&r);
    return st;
}

int cl_wait_ready(const cl_cluster *c, double timeout_s)
{
    double end = now_s() + timeout_s;
    while (now_s() < end) {
        unsigned ok = 0;
        for (unsigned k = 0; k < c->n; k++) {
            ok += status_of(&c->replica[k], "/readyz") == 200;
        }
        if (ok == c->n && status_of(&c->proxy, "/readyz") == 200) {
            nap(1.2); /* HAProxy's checks (every 0.5 s, rise 1) see every replica up */
            return 0;
        }
        nap(0.1);
    }
    return -1;
}

static redisReply *redis_cmd(const cl_cluster *c, const char *command)
{
    struct timeval tv = {2, 0};
    redisContext *rc = redisConnectWithTimeout("127.0.0.1", (int)c->redis_port, tv);
    if (!rc || rc->err) {
        if (rc) {
            redisFree(rc);
        }
        return NULL;
    }
    redisReply *r = redisCommand(rc, command);
    redisFree(rc);
    return r;
}

long long cl_redis_int(const cl_cluster *c, const char *command)
{
    redisReply *r = redis_cmd(c, command);
    long long v = r && r->type == REDIS_REPLY_INTEGER ? r->integer : -1;
    freeReplyObject(r);
    return v;
}

int cl_redis_str(const cl_cluster *c, const char *command, char *out, size_t n)
{
    redisReply *r = redis_cmd(c, command);
    int ok = r && r->type == REDIS_REPLY_STRING;
    snprintf(out, n, "%s", ok ? r->str : "");
    freeReplyObject(r);
    return ok ? 0 : -1;
}

unsigned cl_replica_of(const cl_cluster *c, pid_t pid)
{
    for (unsigned k = 0; k < c->n; k++) {
        if (c->replica[k].pid == pid) {
            return k + 1;
        }
    }
    return 0;
}

int cl_job_with(const cl_cluster *c, const char *needle, char id[33])
{
    redisReply *keys = redis_cmd(c, "KEYS ri:job:*");
    int rc = -1;
    for (size_t i = 0; rc != 0 && keys && keys->type == REDIS_REPLY_ARRAY && i < keys->elements;
         i++) {
        const char *k = keys->element[i]->str;
        char cmd[128];
        snprintf(cmd, sizeof cmd, "HGET %s body", k);
        redisReply *b = redis_cmd(c, cmd);
        if (b && b->type == REDIS_REPLY_STRING && strstr(b->str, needle) && strlen(k) == 39) {
            memcpy(id, k + 7, 32);
            id[32] = '\0';
            rc = 0;
        }
        freeReplyObject(b);
    }
    freeReplyObject(keys);
    return rc;
}

long long cl_consumers(const cl_cluster *c, pid_t pid)
{
    redisReply *r = redis_cmd(c, "XINFO CONSUMERS ri:cases ri:workers");
    char mark[32];
    snprintf(mark, sizeof mark, "-%ld-", (long)pid);
    long long n = r && r->type == REDIS_REPLY_ARRAY ? 0 : -1;
    /* [[name, NAME, pending, N, idle, MS], ...] */
    for (size_t i = 0; n >= 0 && i < r->elements; i++) {
        const redisReply *e = r->element[i];
        if (e->type == REDIS_REPLY_ARRAY && e->elements >= 2 &&
            e->element[1]->type == REDIS_REPLY_STRING) {
            n += pid <= 0 || strstr(e->element[1]->str, mark) != NULL;
        }
    }
    freeReplyObject(r);
    return n;
}

long long cl_pending_of(const cl_cluster *c, unsigned k)
{
    redisReply *r = redis_cmd(c, "XPENDING ri:cases ri:workers");
    char mark[32];
    snprintf(mark, sizeof mark, "-%ld-", (long)c->replica[k - 1].pid);
    long long n = r ? 0 : -1;
    /* [count, min id, max id, [[consumer, count], ...]] */
    if (r && r->type == REDIS_REPLY_ARRAY && r->elements == 4 &&
        r->element[3]->type == REDIS_REPLY_ARRAY) {
        const redisReply *list = r->element[3];
        for (size_t i = 0; i < list->elements; i++) {
            const redisReply *e = list->element[i];
            if (e->type == REDIS_REPLY_ARRAY && e->elements == 2 &&
                strstr(e->element[0]->str, mark)) {
                n += strtoll(e->element[1]->str, NULL, 10);
            }
        }
    }
    freeReplyObject(r);
    return n;
}

double cl_metric(const cl_cluster *c, unsigned k, const char *name)
{
    ht_resp r;
    double v = -1;
    size_t len = strlen(name);
    if (kill(c->replica[k - 1].pid, 0) != 0 ||
        ht_request(&c->replica[k - 1], "GET", "/metrics", NULL, NULL, 0, 0, &r) != 0) {
        return -1;
    }
    for (const char *p = r.body; p && (p = strstr(p, name)) != NULL; p += len) {
        if ((p == r.body || p[-1] == '\n') && p[len] == ' ') {
            v = strtod(p + len + 1, NULL);
            break;
        }
    }
    ht_resp_free(&r);
    return v;
}

double cl_metric_sum(const cl_cluster *c, const char *name)
{
    return cl_metric_sum_except(c, 0, name);
}

double cl_metric_sum_except(const cl_cluster *c, unsigned skip, const char *name)
{
    double sum = 0;
    for (unsigned k = 1; k <= c->n; k++) {
        double v = k == skip ? 0 : cl_metric(c, k, name);
        sum += v > 0 ? v : 0;
    }
    return sum;
}

int cl_kill9_holding(const cl_cluster *c, unsigned k)
{
    const pid_t victim = c->replica[k - 1].pid;
    int held = 0;
    for (int i = 0; i < 500 && !held; i++) {
        kill(victim, SIGSTOP);
        held = cl_pending_of(c, k) > 0;
        if (!held) {
            kill(victim, SIGCONT);
            nap(0.003);
        }
    }
    kill(victim, SIGKILL);
    return held && cl_exit_status(c, k, 5) == 128 + SIGKILL ? 0 : -1;
}

int cl_wait_stream_empty(const cl_cluster *c, double timeout_s)
{
    const double t0 = now_s();
    while (cl_redis_int(c, "XLEN ri:cases") != 0) {
        if (now_s() - t0 > timeout_s) {
            return -1;
        }
        nap(0.05);
    }
    return 0;
}

double cl_claims_before_kill(const cl_cluster *c, unsigned k)
{
    return cl_wait_stream_empty(c, 60) == 0
               ? cl_metric_sum_except(c, k, "railimpactd_redis_claims_total")
               : -1;
}
