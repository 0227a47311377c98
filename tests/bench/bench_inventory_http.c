/* bench_inventory_http.c — an inventory end to end through the daemon (issue 8): a seeded
 * synthetic network (tests/common/ri_netgen.h) written as CSV files is uploaded as
 * multipart/form-data to a railimpactd started here on loopback, polled until done, and
 * its ranked joints and LW_RAILWAY tables are downloaded whole (CSV). Prints the upload,
 * compute and download times, the end-to-end time, the cache hit rate and the daemon's
 * peak resident memory (VmHWM of /proc/PID/status).
 *
 *   bench_inventory_http DAEMON [JOINTS [TRAIN_TYPES [SEED [CATALOGUE [WORKERS]]]]]
 *   (default 100000 3 1 0 2; the network of bench_inventory with the same arguments)
 *   DAEMON may be the base URL of a running server instead (http://HOST:PORT, e.g. the
 *   HAProxy of scripts/cluster.sh: tests/bench/bench_cluster.sh part 4): then nothing is
 *   started and the server's memory and CPU are not read here.
 *
 * A benchmark prints figures; it asserts nothing about time. */
#include <curl/curl.h>
#include <jansson.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../common/ri_growbuf.h"
#include "../common/ri_netgen.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static long arg(int argc, char **argv, int k, long def)
{
    return argc > k ? strtol(argv[k], NULL, 10) : def;
}

typedef struct body {
    char *p;
    size_t n, cap;
    size_t bytes; /* counted only (a downloaded table) when discard is set */
    int discard;
} body;

static size_t on_data(char *ptr, size_t size, size_t nmemb, void *ud)
{
    body *b = ud;
    size_t n = size * nmemb;
    b->bytes += n;
    return b->discard ? n : ri_growbuf_append(&b->p, &b->n, &b->cap, ptr, n);
}

/* One request; long status or 0. loc receives the Location header of a 202. */
static long request(const char *url, curl_mime *mime, body *out, char *loc, size_t loc_n)
{
    CURL *c = curl_easy_init();
    long status = 0;
    if (!c) {
        return 0;
    }
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, out);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, 3600L);
    if (mime) {
        curl_easy_setopt(c, CURLOPT_MIMEPOST, mime);
    }
    if (curl_easy_perform(c) == CURLE_OK) {
        curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
        struct curl_header *h = NULL;
        if (loc && curl_easy_header(c, "Location", 0, CURLH_HEADER, -1, &h) == CURLHE_OK) {
            snprintf(loc, loc_n, "%s", h->value);
        }
    }
    curl_easy_cleanup(c);
    return status;
}

/* Starts the daemon on a free loopback port; its pid, or -1. */
static pid_t start_daemon(const char *daemon, const char *workers, unsigned *port)
{
    int fds[2];
    if (pipe(fds) != 0) {
        return -1;
    }
    pid_t pid = fork();
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        dup2(fds[1], STDOUT_FILENO);
        close(fds[0]);
        execl(daemon, daemon, "--listen", "127.0.0.1", "--port", "0", "--workers", workers,
              "--max-inventory-bytes", "1000000000", (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    char line[256];
    size_t n = 0;
    struct pollfd p = {fds[0], POLLIN, 0};
    while (n + 1 < sizeof line && poll(&p, 1, 20000) > 0 && read(fds[0], line + n, 1) == 1 &&
           line[n] != '\n') {
        n++;
    }
    line[n] = '\0';
    close(fds[0]);
    const char *colon = strrchr(line, ':');
    *port = colon ? (unsigned)strtoul(colon + 1, NULL, 10) : 0;
    return *port ? pid : -1;
}

static long vm_hwm_kb(pid_t pid)
{
    char path[64], line[256];
    long kb = -1;
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    while (f && fgets(line, sizeof line, f)) {
        if (strncmp(line, "VmHWM:", 6) == 0) {
            kb = strtol(line + 6, NULL, 10);
        }
    }
    if (f) {
        fclose(f);
    }
    return kb;
}

/* The daemon's CPU time (user + system), s, from /proc/PID/stat; -1 if unreadable. */
static double cpu_s(pid_t pid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    size_t n = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
    if (f) {
        fclose(f);
    }
    buf[n] = '\0';
    const char *p = strrchr(buf, ')'); /* the fields after the command name */
    unsigned long ut = 0, st = 0;
    if (!p ||
        sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) != 2) {
        return -1;
    }
    return (double)(ut + st) / (double)sysconf(_SC_CLK_TCK);
}

static curl_mime *upload(CURL *c, const char *dir)
{
    static const char *const parts[] = {"joints", "sections", "traffic"};
    curl_mime *m = curl_mime_init(c);
    for (int k = 0; m && k < 3; k++) {
        char path[1100], name[64];
        snprintf(path, sizeof path, "%s/%s.csv", dir, parts[k]);
        snprintf(name, sizeof name, "%s.csv", parts[k]);
        curl_mimepart *p = curl_mime_addpart(m);
        curl_mime_name(p, parts[k]);
        curl_mime_filedata(p, path);
        curl_mime_filename(p, name);
    }
    return m;
}

/* Polls the status until final; the final document (new reference) or NULL. */
static json_t *wait_final(const char *base, const char *loc)
{
    char url[640];
    snprintf(url, sizeof url, "%s%s?wait_s=10", base, loc);
    for (;;) {
        body b = {0};
        long st = request(url, NULL, &b, NULL, 0);
        json_t *j = st == 200 ? json_loadb(b.p, b.n, 0, NULL) : NULL;
        free(b.p);
        if (!j) {
            return NULL;
        }
        const char *s = json_string_value(json_object_get(j, "status"));
        fprintf(stderr, "\r  %s: %lld / %lld cases, %lld computed, %lld hits   ", s,
                (long long)json_integer_value(json_object_get(j, "cases_done")),
                (long long)json_integer_value(json_object_get(j, "cases_total")),
                (long long)json_integer_value(json_object_get(j, "cases_computed")),
                (long long)json_integer_value(json_object_get(j, "cache_hits")));
        if (s && (!strcmp(s, "done") || !strcmp(s, "failed") || !strcmp(s, "cancelled"))) {
            fputc('\n', stderr);
            return j;
        }
        json_decref(j);
    }
}

static size_t download(const char *base, const char *loc, const char *table)
{
    char url[640];
    snprintf(url, sizeof url, "%s%s/%s?format=csv", base, loc, table);
    body b = {.discard = 1};
    return request(url, NULL, &b, NULL, 0) == 200 ? b.bytes : 0;
}

static int run(const char *daemon, const char *dir, const char *workers)
{
    unsigned port = 0;
    const int remote = strncmp(daemon, "http://", 7) == 0;
    pid_t pid = remote ? 0 : start_daemon(daemon, workers, &port);
    if (pid < 0) {
        fprintf(stderr, "cannot start %s\n", daemon);
        return 1;
    }
    char base[256], url[320], loc[256] = "";
    if (remote) {
        snprintf(base, sizeof base, "%s", daemon);
    } else {
        snprintf(base, sizeof base, "http://127.0.0.1:%u", port);
    }
    snprintf(url, sizeof url, "%s/v1/inventories", base);
    CURL *c = curl_easy_init();
    curl_mime *m = upload(c, dir);
    body b = {0};
    const double t0 = now_s();
    long st = request(url, m, &b, loc, sizeof loc);
    const double t1 = now_s();
    curl_mime_free(m);
    curl_easy_cleanup(c);
    if (st != 202) {
        fprintf(stderr, "POST: %ld %s\n", st, b.p ? b.p : "");
        if (pid > 0) {
            kill(pid, SIGKILL);
        }
        return 1;
    }
    free(b.p);
    json_t *fin = wait_final(base, loc);
    const double t2 = now_s();
    const size_t joints_bytes = download(base, loc, "joints");
    const size_t lw_bytes = download(base, loc, "lw_railway");
    const double t3 = now_s();
    const long hwm = pid > 0 ? vm_hwm_kb(pid) : 0;
    const double cpu = pid > 0 ? cpu_s(pid) : 0;
    const json_t *sum = json_object_get(fin, "summary");
    printf("%s inventory: %lld joints, %lld cases, %s workers, status %s\n",
           remote ? "server" : "daemon",
           (long long)json_integer_value(json_object_get(fin, "joints")),
           (long long)json_integer_value(json_object_get(fin, "cases_total")),
           remote ? "its" : workers, json_string_value(json_object_get(fin, "status")));
    printf("  upload+parse+validate (POST -> 202) %.2f s, compute (202 -> done) %.2f s, "
           "download joints.csv %.1f MB + lw_railway.csv %.2f MB %.2f s, end to end %.2f s\n",
           t1 - t0, t2 - t1, (double)joints_bytes / 1e6, (double)lw_bytes / 1e6, t3 - t2,
           t3 - t0);
    const double computed = (double)json_integer_value(json_object_get(sum, "cases_computed"));
    if (remote) {
        printf("  distinct cases computed %.0f, cache hits %lld, hit rate %.1f %% (per worker "
               "on a cluster)\n",
               computed, (long long)json_integer_value(json_object_get(sum, "cache_hits")),
               100.0 * json_number_value(json_object_get(sum, "cache_hit_rate")));
    } else {
        printf("  distinct cases computed %.0f, cache hits %lld, hit rate %.1f %%, daemon peak "
               "RSS "
               "(VmHWM) %.0f MB, daemon CPU %.1f s (%.3f ms per computed case: the figure that "
               "does not depend on the machine's load)\n",
               computed, (long long)json_integer_value(json_object_get(sum, "cache_hits")),
               100.0 * json_number_value(json_object_get(sum, "cache_hit_rate")),
               (double)hwm / 1024.0, cpu, computed > 0 ? 1e3 * cpu / computed : 0.0);
    }
    json_decref(fin);
    if (pid > 0) {
        kill(pid, SIGTERM);
        int ws = 0;
        waitpid(pid, &ws, 0);
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_inventory_http DAEMON [JOINTS [TRAIN_TYPES [SEED "
                        "[CATALOGUE [WORKERS]]]]]\n");
        return 2;
    }
    const long n = arg(argc, argv, 2, 100000);
    const long trains = arg(argc, argv, 3, 3);
    const long seed = arg(argc, argv, 4, 1);
    const long catalogue = arg(argc, argv, 5, 0);
    const long workers = arg(argc, argv, 6, 2);
    char dir[] = "/tmp/bench_inventory_http_XXXXXX", w[24];
    if (n <= 0 || trains < 1 || trains > 3 || catalogue < 0 || workers < 1 || !mkdtemp(dir)) {
        fprintf(stderr, "bad arguments\n");
        return 2;
    }
    snprintf(w, sizeof w, "%ld", workers);
    const ri_netgen_opts go = {(uint64_t)seed, (size_t)n, (int)trains, (size_t)catalogue};
    ri_netgen_stats st;
    if (ri_netgen_write(dir, &go, &st) != 0) {
        fprintf(stderr, "cannot write the network into %s\n", dir);
        return 1;
    }
    printf("network: %zu joints, %zu sections, %zu traffic rows (seed %ld, catalogue %ld)\n",
           st.joints, st.sections, st.traffic_rows, seed, catalogue);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const int rc = run(argv[1], dir, w);
    curl_global_cleanup();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return rc | (system(cmd) != 0);
}
