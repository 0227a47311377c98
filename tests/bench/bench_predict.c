/* bench_predict — CPU time of the full prediction per case: time domain (at the analysis
 * rate), force spectrum, equivalent roughness (eq. 9), sound power (CNOSSOS-EU model with C1,
 * C2), A-weighted and equivalent continuous levels, rolling noise and CNOSSOS impact
 * roughness, and the case's JSON — everything ri_api_run_case does, without history.
 *
 * Cases: the Fig. 7 joint at 80 and 160 km/h, and a 19-speed sweep 20–200 km/h of the same
 * joint (request parsed once: track fit and trajectory shared, as the server does).
 * Target (issue 3): under 2 ms per case on one core. */
#include <jansson.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "railimpact_api/api.h"

#define FIG7_JOINT                                                                             \
    "\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "           \
    "\"dip_depth_mm\": 10, \"dip_length_m\": 0.5}"
#define ACOUSTIC "\"analysis\": {}, \"radiation\": {}, \"output\": {\"history\": false}"

static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Mean CPU ms per case over `reps` runs of every case of the request; best of 3 batches. */
static int bench(const char *label, const char *body, int reps)
{
    ri_api_problem pb;
    ri_request *rq = NULL;
    if (ri_api_parse(body, strlen(body), &rq, &pb) != 0) {
        fprintf(stderr, "%s: %s\n", label, pb.detail);
        return -1;
    }
    ri_api_worker *wk = ri_api_worker_new();
    const size_t n = ri_request_case_count(rq);
    double best = 1e300;
    int rc = 0;
    for (int batch = 0; batch < 3 && rc == 0; batch++) {
        const double t0 = cpu_s();
        for (int r = 0; r < reps && rc == 0; r++) {
            for (size_t i = 0; i < n && rc == 0; i++) {
                json_t *c = NULL;
                rc = ri_api_run_case(rq, i, wk, NULL, NULL, &c, &pb);
                json_decref(c);
            }
        }
        const double ms = (cpu_s() - t0) * 1e3 / (double)((size_t)reps * n);
        best = ms < best ? ms : best;
    }
    if (rc != 0) {
        fprintf(stderr, "%s: %s\n", label, pb.detail);
    } else {
        printf("%-28s %8.3f   %4zu\n", label, best, n);
    }
    ri_api_worker_free(&wk);
    ri_request_free(&rq);
    return rc;
}

int main(void)
{
    printf("bench_predict: full prediction per case (time domain at 100 kHz + spectra + "
           "radiation + JSON), no history\n");
    printf("%-28s %8s   %4s\n", "case", "ms/case", "n");
    int rc = bench("Fig. 7    80 km/h",
                   "{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, " ACOUSTIC "}", 20);
    rc |= bench("Fig. 7   160 km/h",
                "{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 160}, " ACOUSTIC "}", 20);
    rc |=
        bench("sweep 20-200 km/h (19)",
              "{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": [20, 30, 40, 50, 60, 70, 80, 90, "
              "100, 110, 120, 130, 140, 150, 160, 170, 180, 190, 200]}, " ACOUSTIC "}",
              2);
    printf("(ms/case: mean CPU per case, best of 3 batches; target < 2 ms)\n");
    return rc != 0;
}
