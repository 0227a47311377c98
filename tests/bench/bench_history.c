/* bench_history — encoding one case with its history (Fig. 7 joint, 80 km/h, 20 kHz: the
 * issue's ~250 kB case), old and new side by side in one run: json_dumps with
 * JSON_REAL_PRECISION(10) (the serialiser before issue 10, printf per number) against
 * ri_api_dumps (api/src/encode.c, the same bytes). Also: the CPU the case costs with and
 * without the history (the difference is building the history arrays as JSON values).
 * Target (issue 10): one case's history encoded in <= 1 ms. Prints, never asserts. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../common/ri_bench.h"
#include "railimpact_api/api.h"

/* Case 0 of body as JSON (new reference) and the CPU ms of computing it (best of n). */
static json_t *run_case(const char *body, int n, double *ms)
{
    ri_api_problem pb;
    ri_request *rq = NULL;
    if (ri_api_parse(body, strlen(body), &rq, &pb) != 0) {
        fprintf(stderr, "bench_history: %s\n", pb.detail);
        return NULL;
    }
    ri_api_worker *wk = ri_api_worker_new();
    json_t *c = NULL;
    *ms = 1e300;
    for (int i = 0; i < n; i++) {
        json_decref(c);
        const double t0 = ri_bench_cpu_s();
        if (ri_api_run_case(rq, 0, wk, NULL, NULL, &c, &pb) != 0) {
            fprintf(stderr, "bench_history: %s\n", pb.detail);
            break;
        }
        const double t = (ri_bench_cpu_s() - t0) * 1e3;
        *ms = t < *ms ? t : *ms;
    }
    ri_api_worker_free(&wk);
    ri_request_free(&rq);
    return c;
}

/* Best CPU ms of n serialisations by the old (0) or the new (1) serialiser. */
static double encode_ms(const json_t *c, int which, int n, size_t *bytes)
{
    double best = 1e300;
    for (int i = 0; i < n; i++) {
        const double t0 = ri_bench_cpu_s();
        char *s =
            which ? ri_api_dumps(c) : json_dumps(c, JSON_COMPACT | JSON_REAL_PRECISION(10));
        const double t = (ri_bench_cpu_s() - t0) * 1e3;
        best = t < best ? t : best;
        *bytes = s ? strlen(s) : 0;
        free(s);
    }
    return best;
}

int main(void)
{
    double ms_h = 0.0, ms_n = 0.0;
    json_t *with = run_case("{" RI_BENCH_FIG7_80 "}", 20, &ms_h);
    json_t *without =
        run_case("{" RI_BENCH_FIG7_80 ", \"output\": {\"history\": false}}", 20, &ms_n);
    if (!with || !without) {
        return 1;
    }
    size_t b_old = 0, b_new = 0;
    printf("bench_history: one case with its 20 kHz history (Fig. 7, 80 km/h), CPU ms, best of "
           "20\n");
    for (int rep = 0; rep < 2; rep++) {
        const double t_old = encode_ms(with, 0, 20, &b_old);
        const double t_new = encode_ms(with, 1, 20, &b_new);
        printf("encode: json_dumps (old) %7.3f ms   ri_api_dumps (new) %7.3f ms   %zu / %zu "
               "bytes%s\n",
               t_old, t_new, b_old, b_new, b_old == b_new ? "" : "  (SIZES DIFFER)");
    }
    printf("case with history %.3f ms, without %.3f ms (history arrays as JSON values: %.3f "
           "ms)\n",
           ms_h, ms_n, ms_h - ms_n);
    json_decref(with);
    json_decref(without);
    return 0;
}
