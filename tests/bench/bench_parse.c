/* bench_parse — CPU time of ri_api_parse (+ ri_request_free) with the API caches of issue 10
 * (api/src/cache.c): the first parse of the process (presets fitted lazily, trajectory
 * built), then the default request repeated (trajectory from the cache), a request with its
 * own track parameters repeated (fitted once), and one with radiation (model cached).
 * The caches have no off switch, so the old figures are the (main before issue 10:
 * 0.21 ms per default parse, 2.5 ms for the first parse of a process, a refit on every
 * custom-track request). Targets: <= 0.05 ms, first parse <= 1 ms extra, no refit.
 * The first parse pays two things once: the track preset's fit and its comparison with
 * the full model (once per process), and the default joint's trajectory (once per joint:
 * "a new joint" shows that part alone). With --warm the process first calls ri_api_warm(),
 * as railimpactd does at start, and its first parse pays only the trajectory: run
 * `bench_parse; bench_parse --warm` for the pair.
 * With --predict it measures what a one-shot CLI process (`railimpact predict`) pays instead:
 * the first ri_api_predict + ri_api_dumps of Fig. 7 at 80 km/h without the history (the
 * request of bench_load and wrk) against the mean of 200
 * more, in CPU and wall ms and minor page faults (a page's first touch costs 11-21 us on the
 * team's VM, so a fresh process's extra is as much faults as instructions); nothing else
 * runs before it.
 * Prints, never asserts. Usage: bench_parse [--warm | --predict] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "../common/ri_bench.h"
#include "railimpact_api/api.h"

/* CPU ms of one parse + free; -1 on a parse error. */
static double parse_once(const char *body)
{
    ri_api_problem pb;
    ri_request *rq = NULL;
    const double t0 = ri_bench_cpu_s();
    const int rc = ri_api_parse(body, strlen(body), &rq, &pb);
    ri_request_free(&rq);
    const double ms = (ri_bench_cpu_s() - t0) * 1e3;
    if (rc != 0) {
        fprintf(stderr, "bench_parse: %s\n", pb.detail);
        return -1.0;
    }
    return ms;
}

/* Mean CPU ms per parse over n repetitions (best of 3 batches). */
static double parse_mean(const char *body, int n)
{
    double best = 1e300;
    for (int b = 0; b < 3; b++) {
        double sum = 0.0;
        for (int i = 0; i < n; i++) {
            const double ms = parse_once(body);
            if (ms < 0.0) {
                return -1.0;
            }
            sum += ms;
        }
        best = sum / n < best ? sum / n : best;
    }
    return best;
}

static double wall_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static long minor_faults(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_minflt;
}

/* One ri_api_predict + ri_api_dumps of body, as the CLI does; -1 on a failure. */
static int predict_once(const char *body)
{
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    json_t *r = ri_api_predict(body, strlen(body), &pb);
    char *out = r ? ri_api_dumps(r) : NULL;
    const int ok = out != NULL;
    free(out);
    json_decref(r);
    if (!ok) {
        fprintf(stderr, "bench_parse: %s\n", pb.detail);
    }
    return ok ? 0 : -1;
}

/* The first request of this process against the mean of n more. */
static int first_request(const char *body, int n)
{
    const double c0 = ri_bench_cpu_s(), w0 = wall_s();
    const long f0 = minor_faults();
    if (predict_once(body)) {
        return 1;
    }
    const double c1 = ri_bench_cpu_s(), w1 = wall_s();
    const long f1 = minor_faults();
    for (int i = 0; i < n; i++) {
        if (predict_once(body)) {
            return 1;
        }
    }
    const double cr = (ri_bench_cpu_s() - c1) / n, wr = (wall_s() - w1) / n;
    const double fr = (double)(minor_faults() - f1) / n;
    printf("bench_parse --predict: ri_api_predict + ri_api_dumps of Fig. 7 at 80 km/h, no "
           "history, as `railimpact predict` (issue 10: first request <= 1 ms extra)\n");
    printf("%-28s %9s %9s %12s\n", "", "CPU ms", "wall ms", "page faults");
    printf("%-28s %9.3f %9.3f %12ld\n", "first request", 1e3 * (c1 - c0), 1e3 * (w1 - w0),
           f1 - f0);
    printf("%-28s %9.3f %9.3f %12.1f\n", "repeated (mean of 200)", 1e3 * cr, 1e3 * wr, fr);
    printf("%-28s %9.3f %9.3f %12.1f\n", "extra of the first", 1e3 * (c1 - c0 - cr),
           1e3 * (w1 - w0 - wr), (double)(f1 - f0) - fr);
    return 0;
}

static void print_caches(void)
{
    ri_api_cache_stat st[8];
    const size_t n = ri_api_cache_stats(st, 8);
    for (size_t i = 0; i < n; i++) {
        printf("  cache %-10s hits %6lu  misses %4lu  entries %2zu / %zu\n", st[i].name,
               st[i].hits, st[i].misses, st[i].entries, st[i].capacity);
    }
}

int main(int argc, char **argv)
{
    const char *dflt = "{" RI_BENCH_FIG7_80 "}";
    const char *other = "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, "
                        "\"height_difference_mm\": 1, \"dip_depth_mm\": 9, "
                        "\"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}}";
    const int warm = argc > 1 && strcmp(argv[1], "--warm") == 0;
    if (argc > 1 && strcmp(argv[1], "--predict") == 0) { /* the HTTP benches' request */
        return first_request("{" RI_BENCH_FIG7_80 ", \"output\": {\"history\": false}}", 200);
    }
    const char *custom =
        "{" RI_BENCH_FIG7_80 ", \"track\": {\"pad\": {\"stiffness_n_per_m2\": 4.1e8}}}";
    const char *rad = "{" RI_BENCH_FIG7_80 ", \"radiation\": {}}";
    printf("bench_parse: ri_api_parse + ri_request_free, CPU ms (issue 10 figures before: "
           "0.21 ms default, 2.5 ms first)\n");
    if (warm) {
        const double t0 = ri_bench_cpu_s();
        ri_api_warm();
        printf("%-44s %9.3f\n", "ri_api_warm() first (as railimpactd at start)",
               (ri_bench_cpu_s() - t0) * 1e3);
    }
    printf("%-44s %9.3f\n", "first parse of the process (default request)", parse_once(dflt));
    printf("%-44s %9.4f\n", "default request, repeated", parse_mean(dflt, 2000));
    printf("%-44s %9.3f\n", "a new joint (its trajectory built)", parse_once(other));
    printf("%-44s %9.3f\n", "custom track, first (fit)", parse_once(custom));
    printf("%-44s %9.4f\n", "custom track, repeated (no refit)", parse_mean(custom, 500));
    printf("%-44s %9.3f\n", "radiation, first (model built)", parse_once(rad));
    printf("%-44s %9.4f\n", "radiation, repeated", parse_mean(rad, 500));
    print_caches();
    return 0;
}
