/* bench_fig7.h — what the core benchmarks share: CPU time and the paper's Fig. 7 joint
 * (dipped, w = 7 mm, h = +1 mm, d = 10 mm, L = 0.5 m, wheel radius 0.46 m) with a
 * workspace. Header-only (each bench is one program). */
#ifndef RI_BENCH_FIG7_H
#define RI_BENCH_FIG7_H

#include <stdio.h>
#include <time.h>

#include "railimpact/sim.h"

static inline double bench_cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The Fig. 7 trajectory and a workspace into *t, *ws (both owned by the caller); 0, or -1
 * with the message on stderr. */
static inline int bench_fig7_setup(ri_trajectory **t, ri_sim **ws)
{
    const ri_joint j = {.type = RI_JOINT_DIPPED, .w = 0.007, .h = 0.001, .d = 0.010, .L = 0.5};
    ri_error err;
    *t = NULL;
    *ws = NULL;
    if (ri_trajectory_new(&j, 0.46, t, &err) != RI_OK || ri_sim_new(ws, &err) != RI_OK) {
        fprintf(stderr, "setup: %s\n", err.msg);
        return -1;
    }
    return 0;
}

#endif
