/* bench_inventory.c — an inventory end to end (issue 8): a seeded synthetic network
 * (tests/common/ri_netgen.h) written as CSV files, parsed, computed on the thread pool and
 * written as the result directory. Prints the wall time of each phase, the cache hit rate
 * and the peak resident memory of the process.
 *
 *   bench_inventory [JOINTS [THREADS [TRAIN_TYPES [SEED [CATALOGUE]]]]]
 *   (default 100000 2 3 1 0; CATALOGUE K > 0: every joint one of K catalogue joints)
 *
 * A benchmark prints figures; it asserts nothing about time. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "../common/ri_netgen.h"
#include "railimpact_api/inventory.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    const long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
    *len = buf ? fread(buf, 1, (size_t)n, f) : 0;
    fclose(f);
    return buf;
}

static long arg(int argc, char **argv, int k, long def)
{
    return argc > k ? strtol(argv[k], NULL, 10) : def;
}

static void progress(void *ctx, const ri_inventory_progress *p)
{
    (void)ctx;
    fprintf(stderr, "\r  %zu / %zu cases, %zu computed, %zu hits   ", p->cases_done,
            p->cases_total, p->cases_computed, p->cache_hits);
}

static int run(const char *dir, unsigned threads)
{
    char path[3][1100], out[1100];
    static const char *const names[3] = {"joints.csv", "sections.csv", "traffic.csv"};
    char *buf[3] = {NULL, NULL, NULL};
    size_t len[3] = {0, 0, 0};
    for (int k = 0; k < 3; k++) {
        snprintf(path[k], sizeof path[k], "%s/%s", dir, names[k]);
        buf[k] = slurp(path[k], &len[k]);
        if (!buf[k]) {
            fprintf(stderr, "cannot read %s\n", path[k]);
            return 1;
        }
    }
    const double t0 = now_s();
    const ri_inventory_file j = {names[0], buf[0], len[0]}, s = {names[1], buf[1], len[1]},
                            t = {names[2], buf[2], len[2]};
    ri_inventory *inv = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (ri_inventory_parse_files(&j, &s, &t, NULL, &inv, &pb) != 0) {
        fprintf(stderr, "parse: %s\n", pb.detail);
        return 1;
    }
    for (int k = 0; k < 3; k++) {
        free(buf[k]);
    }
    const double t1 = now_s();
    ri_inventory_run_opts o;
    ri_inventory_run_opts_default(&o);
    o.threads = threads;
    o.progress = isatty(STDERR_FILENO) ? progress : NULL;
    ri_inventory_result *r = NULL;
    if (ri_inventory_run(inv, &o, &r, &pb) != 0) {
        fprintf(stderr, "run: %s\n", pb.detail);
        ri_inventory_free(&inv);
        return 1;
    }
    const double t2 = now_s();
    snprintf(out, sizeof out, "%s/out", dir);
    if (ri_inventory_write_dir(r, out, &pb) != 0) {
        fprintf(stderr, "write: %s\n", pb.detail);
        return 1;
    }
    const double t3 = now_s();
    json_t *sum = ri_inventory_summary(r);
    const double cases = (double)json_integer_value(json_object_get(sum, "cases"));
    const double computed = (double)json_integer_value(json_object_get(sum, "cases_computed"));
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("inventory: %zu joints, %.0f cases, %u threads\n", ri_inventory_joint_count(inv),
           cases, threads);
    printf("  parse+validate %.2f s, compute %.2f s, write %.2f s, total %.2f s\n", t1 - t0,
           t2 - t1, t3 - t2, t3 - t0);
    printf("  distinct cases computed %.0f, cache hits %lld, hit rate %.1f %%\n", computed,
           (long long)json_integer_value(json_object_get(sum, "cache_hits")),
           100.0 * json_number_value(json_object_get(sum, "cache_hit_rate")));
    const double cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
                       (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    printf("  %.3f ms wall per computed case per thread, process CPU %.1f s (%.3f ms per "
           "computed case: the figure that does not depend on the machine's load), peak RSS "
           "%.0f MB\n",
           computed > 0 ? 1e3 * (t2 - t1) * threads / computed : 0.0, cpu,
           computed > 0 ? 1e3 * cpu / computed : 0.0, (double)ru.ru_maxrss / 1024.0);
    json_decref(sum);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
    return 0;
}

int main(int argc, char **argv)
{
    const long n = arg(argc, argv, 1, 100000);
    const long threads = arg(argc, argv, 2, 2);
    const long trains = arg(argc, argv, 3, 3);
    const long seed = arg(argc, argv, 4, 1);
    const long catalogue = arg(argc, argv, 5, 0);
    char dir[] = "/tmp/bench_inventory_XXXXXX";
    if (n <= 0 || threads <= 0 || trains < 1 || trains > 3 || catalogue < 0 || !mkdtemp(dir)) {
        fprintf(stderr,
                "usage: bench_inventory [JOINTS [THREADS [TRAIN_TYPES [SEED [CATALOGUE]]]]]\n");
        return 2;
    }
    const ri_netgen_opts go = {(uint64_t)seed, (size_t)n, (int)trains, (size_t)catalogue};
    ri_netgen_stats st;
    const double t0 = now_s();
    if (ri_netgen_write(dir, &go, &st) != 0) {
        fprintf(stderr, "cannot write the network into %s\n", dir);
        return 1;
    }
    printf("generated %zu joints on %zu sections (seed %ld, %s) in %.2f s\n", st.joints,
           st.sections, seed, catalogue ? "catalogue joints" : "measured spreads",
           now_s() - t0);
    const int rc = run(dir, (unsigned)threads);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) { /* NOLINT(cert-env33-c): our own mkdtemp directory */
        fprintf(stderr, "could not remove %s\n", dir);
    }
    return rc;
}
