/* bench_forces — CPU time of the P1/P2 extraction (core/src/forces.c) on the force record a
 * full prediction hands it: the Fig. 7 joint (dipped, w = 7 mm, h = +1 mm, d = 10 mm,
 * L = 0.5 m, W = 100 kN) simulated at the analysis rate, 100 kHz, force only, at 80 and
 * 160 km/h and over the 19-speed sweep 20-200 km/h; the cut-off is the API's,
 * 2 f_2 = 88.5 Hz of the published track with M_u = 600 kg.
 *
 * Side by side in one run: "old" (ri_p1p2_extract_at with block = 1: the Butterworth pair
 * step by step over the whole record padded with zeros, the method before issue 10 with
 * today's filter code) and "new" (ri_p1p2_extract: the same filter evaluated block-exactly,
 * docs/forces.md). Also printed: the largest change of P2 (N, and relative to P2 - W) and
 * of t2, P1 and t1 between the two. Each variant is
 * repeated until it has used >= 0.2 s of CPU; best of three batches.
 *
 * Usage: bench_forces [min_seconds_per_batch]   (default 0.2) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "bench_fig7.h"
#include "railimpact/forces.h"
#include "railimpact/sim.h"

#define N_SPEEDS 19

typedef struct record {
    ri_sim_result r;
    double W;
} record;

/* Seconds of CPU per extraction over records [0, n) with block length `block`; best of 3. */
static double time_extract(const record *rec, int n, double f_c, size_t block, double min_s)
{
    double best = 1e30;
    for (int batch = 0; batch < 3; batch++) {
        long reps = 0;
        const double t0 = bench_cpu_now();
        double el = 0.0;
        do {
            for (int i = 0; i < n; i++) {
                ri_p1p2 p;
                const ri_sim_result *r = &rec[i].r;
                if (ri_p1p2_extract_at(r->f, r->n, r->t0, r->dt, rec[i].W, f_c, block, &p,
                                       NULL) != RI_OK) {
                    return -1.0;
                }
            }
            reps++;
            el = bench_cpu_now() - t0;
        } while (el < min_s || reps < 5);
        const double per = el / (double)reps / (double)n;
        best = per < best ? per : best;
    }
    return best;
}

/* Largest differences new - old over records [0, n). */
static void compare(const record *rec, int n, double f_c, double d[4])
{
    d[0] = d[1] = d[2] = d[3] = 0.0;
    for (int i = 0; i < n; i++) {
        const ri_sim_result *r = &rec[i].r;
        ri_p1p2 o, w;
        ri_p1p2_extract_at(r->f, r->n, r->t0, r->dt, rec[i].W, f_c, 1, &o, NULL);
        ri_p1p2_extract(r->f, r->n, r->t0, r->dt, rec[i].W, f_c, &w, NULL);
        d[0] = fmax(d[0], fabs(w.P2 - o.P2));
        d[1] = fmax(d[1], fabs(w.P2 - o.P2) / (o.P2 - rec[i].W));
        d[2] = fmax(d[2], fabs(w.t2 - o.t2));
        d[3] = fmax(d[3], fabs(w.P1 - o.P1) + fabs(w.t1 - o.t1));
    }
}

static void row(const char *label, const record *rec, int n, double f_c, double min_s)
{
    const double old_s = time_extract(rec, n, f_c, 1, min_s);
    const double new_s = time_extract(rec, n, f_c, 0, min_s);
    double d[4];
    compare(rec, n, f_c, d);
    printf("%-24s %8zu %9.4f %9.4f %9.3f %10.2e %9.2e %8.1e\n", label, rec[0].r.n, 1e3 * old_s,
           1e3 * new_s, d[0], d[1], 1e6 * d[2], d[3]);
}

int main(int argc, char **argv)
{
    const double min_s = argc > 1 ? strtod(argv[1], NULL) : 0.2;
    ri_trajectory *t = NULL;
    ri_sim *ws = NULL;
    if (bench_fig7_setup(&t, &ws) < 0) {
        return 1;
    }
    ri_error err;
    ri_rational h;
    ri_rational_wu_thompson_2003(&h);
    ri_jenkins_track jt;
    if (ri_jenkins_track_of(&h, 600.0, &jt, &err) != RI_OK) {
        fprintf(stderr, "jenkins: %s\n", err.msg);
        return 1;
    }
    const double f_c = RI_P2_CUTOFF_FACTOR * jt.f_2;
    record rec[N_SPEEDS];
    for (int i = 0; i < N_SPEEDS; i++) {
        ri_sim_config c;
        ri_sim_config_default(&c);
        c.V = (20.0 + 10.0 * i) / 3.6;
        c.W = 1e5;
        c.sample_rate = 1e5;
        c.output = RI_SIM_OUTPUT_FORCE;
        rec[i].W = c.W;
        if (ri_sim_run(ws, &c, t, &rec[i].r, &err) < 0) {
            fprintf(stderr, "sim: %s\n", err.msg);
            return 1;
        }
    }
    printf("bench_forces: P1/P2 extraction, Fig. 7 joint at 100 kHz, f_c = %.1f Hz\n", f_c);
    printf("%-24s %8s %9s %9s %9s %10s %9s %8s\n", "case", "samples", "old ms", "new ms",
           "|dP2| N", "|dP2|/dyn", "|dt2| us", "dP1,t1");
    row("Fig. 7    80 km/h", &rec[6], 1, f_c, min_s);
    row("Fig. 7   160 km/h", &rec[14], 1, f_c, min_s);
    row("sweep 20-200 km/h (19)", rec, N_SPEEDS, f_c, min_s);
    printf("(ms: mean CPU per extraction, best of 3 batches; old: block = 1, step by step;\n"
           " new: ri_p1p2_extract; d: largest |new - old|, dyn = P2 - W; samples: the first "
           "record's)\n");
    for (int i = 0; i < N_SPEEDS; i++) {
        ri_sim_result_free(&rec[i].r);
    }
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
    return 0;
}
