/* ri_bench.h — small pieces the benchmarks share (header only, static inline: each
 * benchmark is one translation unit): the process CPU clock and the Fig. 7 joint as a
 * request fragment. */
#ifndef RI_BENCH_H
#define RI_BENCH_H

#include <time.h>

/* The paper's Fig. 7 joint at 80 km/h, as the members of a request body. */
#define RI_BENCH_FIG7_80                                                                       \
    "\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "           \
    "\"dip_depth_mm\": 10, \"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}"

/* CPU seconds used by this process (CLOCK_PROCESS_CPUTIME_ID). */
static inline double ri_bench_cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#endif
