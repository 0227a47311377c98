/* bench_trajectory.c — build and evaluation cost of ri_trajectory (section 2 joints).
 * CPU time (CLOCK_PROCESS_CPUTIME_ID) so that a loaded machine does not inflate it.
 * Usage: bench_trajectory [repetitions]. Prints one line per joint. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "railimpact/joint.h"

static double cpu_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void bench(const char *name, const ri_joint *j, double r, int reps)
{
    ri_trajectory *t = NULL;
    double t0 = cpu_seconds();
    for (int i = 0; i < reps; i++) {
        ri_trajectory_free(&t);
        if (ri_trajectory_new(j, r, &t, NULL) != RI_OK) {
            printf("%-34s build failed\n", name);
            return;
        }
    }
    const double build = (cpu_seconds() - t0) / reps;
    double zb, ze, xe;
    ri_trajectory_extent(t, &zb, &ze, &xe);
    const int n_eval = 1000000;
    size_t cur = 0;
    double acc = 0.0;
    t0 = cpu_seconds();
    for (int i = 0; i < n_eval; i++) {
        acc += ri_trajectory_eval(t, zb + (ze - zb) * i / (n_eval - 1.0), NULL, &cur);
    }
    const double eval = (cpu_seconds() - t0) / n_eval;
    const double *kz;
    const size_t nk = ri_trajectory_kinks(t, &kz);
    printf("%-34s build %8.1f us   eval %6.1f ns   kinks %zu   (checksum %.3e)\n", name,
           1e6 * build, 1e9 * eval, nk, acc);
    ri_trajectory_free(&t);
}

int main(int argc, char **argv)
{
    const int reps = argc > 1 ? (int)strtol(argv[1], NULL, 10) : 2000;
    const double r = 0.46;
    const ri_joint flat = {RI_JOINT_FLAT, 0.007, 0.002, 0.0, 0.5, NULL, NULL, 0};
    const ri_joint dip5 = {RI_JOINT_DIPPED, 0.007, 0.002, 0.005, 0.5, NULL, NULL, 0};
    const ri_joint dip10 = {RI_JOINT_DIPPED, 0.007, 0.002, 0.010, 0.5, NULL, NULL, 0};
    const ri_joint down10 = {RI_JOINT_DIPPED, 0.007, -0.002, 0.010, 0.5, NULL, NULL, 0};
    const ri_joint wide = {RI_JOINT_DIPPED, 0.05, 0.001, 0.005, 0.5, NULL, NULL, 0};
    const ri_joint long5 = {RI_JOINT_DIPPED, 0.007, 0.002, 0.03, 5.0, NULL, NULL, 0};
    bench("flat w=7mm h=2mm", &flat, r, reps);
    bench("dipped w=7mm h=2mm d=5mm L=0.5m", &dip5, r, reps);
    bench("dipped w=7mm h=2mm d=10mm L=0.5m", &dip10, r, reps);
    bench("dipped w=7mm h=-2mm d=10mm", &down10, r, reps);
    bench("dipped w=50mm h=1mm d=5mm", &wide, r, reps);
    bench("dipped w=7mm h=2mm d=30mm L=5m", &long5, r, reps / 10 + 1);
    /* a measured-like profile: the 10 mm dip sampled every 5 mm */
    enum { NP = 2 * 101 };
    double pz[NP], py[NP];
    const int half = NP / 2;
    for (int k = 0; k < half; k++) {
        const double z = -0.5 + (0.5 - 0.0035) * k / (half - 1.0);
        const double q = 1.0 + z / 0.5;
        pz[k] = z;
        py[k] = 0.010 * q * q;
        pz[NP - 1 - k] = -z;
        py[NP - 1 - k] = -0.002 + 0.010 * q * q;
    }
    const ri_joint prof = {RI_JOINT_PROFILE, 0.007, 0.0, 0.0, 0.0, pz, py, NP};
    bench("profile (10mm dip, 202 points)", &prof, r, reps);
    return 0;
}
