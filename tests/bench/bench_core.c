/* bench_core — CPU time of the time-domain interaction (core/src/sim.c).
 *
 * Cases: the two Fig. 7 runs (dipped joint, w = 7 mm, h = +1 mm, d = 10 mm, L = 0.5 m,
 * W = 100 kN, 80 and 160 km/h) and a 19-speed sweep 20-200 km/h over the same joint
 * (one trajectory shared by all speeds, one workspace), at the default rtol. Each
 * case is repeated until it has used >= 0.3 s of CPU (CLOCK_PROCESS_CPUTIME_ID) and
 * the mean per run is printed, with the best of three such batches. Also printed:
 * the self-convergence of the peak force (default rtol against rtol/10). The variants
 * run side by side in one process, each a scheme and what it samples: "old"
 * (RI_SIM_SCHEME_DOUBLING with every array at 20 kHz, the path before issue 10), "s3 ..."
 * (RI_SIM_SCHEME_EXP4_NONLINEAR: issue 10 session 3's default, EXP4 to the end with the
 * force sampled from delta) and "exp4 ..." (RI_SIM_SCHEME_EXP4, the default: with the
 * linear settling tail and force-cubic samples), each with nothing sampled ("none", the
 * time domain alone: issue 10's target <= 0.1 ms per case), the force alone at 20 kHz
 * ("f20k", a request without history) and at 100 kHz ("f100k", the analysis' rate), and
 * every array at 20 kHz ("all", a request with history).
 *
 * Usage: bench_core [min_seconds_per_batch]   (default 0.3) */
#include <stdio.h>
#include <stdlib.h>

#include "bench_fig7.h"
#include "railimpact/sim.h"

/* The variant timed now: contact scheme, sampled output and its rate. */
static ri_sim_scheme scheme;
static ri_sim_output output;
static double rate;

static void config(ri_sim_config *c, double kmh, double rtol)
{
    ri_sim_config_default(c);
    c->scheme = scheme;
    c->output = output;
    c->sample_rate = rate;
    c->V = kmh / 3.6;
    c->W = 1e5;
    if (rtol > 0.0) {
        c->rtol = rtol;
    }
}

/* Runs the case once; returns the peak force (N), or -1 on error. */
static double run_once(ri_sim *ws, const ri_trajectory *t, double kmh, double rtol, long *steps)
{
    ri_sim_config c;
    config(&c, kmh, rtol);
    ri_sim_result r;
    ri_error err;
    const int rc = ri_sim_run(ws, &c, t, &r, &err);
    if (rc < 0) {
        fprintf(stderr, "ri_sim_run %g km/h: %s\n", kmh, err.msg);
        return -1.0;
    }
    const double p = r.peak_f;
    if (steps) {
        *steps = r.n_steps + r.n_rejected;
    }
    ri_sim_result_free(&r);
    return p;
}

/* Seconds of CPU per call of the speed list (best of three batches of >= min_s). */
static double time_cases(ri_sim *ws, const ri_trajectory *t, const double *kmh, int n,
                         double min_s)
{
    double best = 1e30;
    for (int batch = 0; batch < 3; batch++) {
        long reps = 0;
        const double t0 = bench_cpu_now();
        double el = 0.0;
        do {
            for (int i = 0; i < n; i++) {
                if (run_once(ws, t, kmh[i], 0.0, NULL) < 0.0) {
                    return -1.0;
                }
            }
            reps++;
            el = bench_cpu_now() - t0;
        } while (el < min_s || reps < 5);
        const double per = el / (double)reps;
        best = per < best ? per : best;
    }
    return best;
}

int main(int argc, char **argv)
{
    const double min_s = argc > 1 ? strtod(argv[1], NULL) : 0.3;
    ri_trajectory *t = NULL;
    ri_sim *ws = NULL;
    if (bench_fig7_setup(&t, &ws) < 0) {
        return 1;
    }
    ri_sim_config c;
    ri_sim_config_default(&c);
    printf("bench_core: Fig. 7 joint, W = 100 kN, default rtol = %g, output %g Hz\n", c.rtol,
           c.sample_rate);
    printf("%-22s %-10s %9s %8s %12s %16s\n", "case", "variant", "ms/case", "steps", "peak/W",
           "|dpeak| rtol/10");
    /* old: the path before issue 10 (step doubling, every array sampled); s3: session 3's
     * default (EXP4 to the end); exp4: the default (linear tail, force-cubic samples) */
    enum { N_VARIANTS = 9 };
    static const struct {
        const char *name;
        ri_sim_scheme scheme;
        ri_sim_output output;
        double rate;
    } var[N_VARIANTS] = {
        {"old all", RI_SIM_SCHEME_DOUBLING, RI_SIM_OUTPUT_ALL, 2e4},
        {"s3 none", RI_SIM_SCHEME_EXP4_NONLINEAR, RI_SIM_OUTPUT_NONE, 2e4},
        {"exp4 none", RI_SIM_SCHEME_EXP4, RI_SIM_OUTPUT_NONE, 2e4},
        {"s3 f20k", RI_SIM_SCHEME_EXP4_NONLINEAR, RI_SIM_OUTPUT_FORCE, 2e4},
        {"exp4 f20k", RI_SIM_SCHEME_EXP4, RI_SIM_OUTPUT_FORCE, 2e4},
        {"s3 f100k", RI_SIM_SCHEME_EXP4_NONLINEAR, RI_SIM_OUTPUT_FORCE, 1e5},
        {"exp4 f100k", RI_SIM_SCHEME_EXP4, RI_SIM_OUTPUT_FORCE, 1e5},
        {"s3 all", RI_SIM_SCHEME_EXP4_NONLINEAR, RI_SIM_OUTPUT_ALL, 2e4},
        {"exp4 all", RI_SIM_SCHEME_EXP4, RI_SIM_OUTPUT_ALL, 2e4},
    };
    const double fig7[2] = {80.0, 160.0};
    for (int i = 0; i < 2; i++) {
        for (int m = 0; m < N_VARIANTS; m++) {
            scheme = var[m].scheme;
            output = var[m].output;
            rate = var[m].rate;
            long steps = 0;
            const double p = run_once(ws, t, fig7[i], 0.0, &steps);
            const double p10 = run_once(ws, t, fig7[i], 0.1 * c.rtol, NULL);
            const double s = time_cases(ws, t, &fig7[i], 1, min_s);
            if (p < 0.0 || p10 < 0.0 || s < 0.0) {
                return 1;
            }
            printf("Fig. 7 %5.0f km/h       %-10s %9.3f %8ld %12.7f %16.2e\n", fig7[i],
                   var[m].name, 1e3 * s, steps, p / 1e5, (p - p10) / p10);
        }
    }
    double sweep[19];
    for (int i = 0; i < 19; i++) {
        sweep[i] = 20.0 + 10.0 * i;
    }
    for (int m = 0; m < N_VARIANTS; m++) {
        scheme = var[m].scheme;
        output = var[m].output;
        rate = var[m].rate;
        double worst = 0.0;
        long steps_total = 0;
        for (int i = 0; i < 19; i++) {
            long steps = 0;
            const double p = run_once(ws, t, sweep[i], 0.0, &steps);
            const double p10 = run_once(ws, t, sweep[i], 0.1 * c.rtol, NULL);
            if (p < 0.0 || p10 < 0.0) {
                return 1;
            }
            const double e = (p - p10) / p10;
            worst = e * e > worst * worst ? e : worst;
            steps_total += steps;
        }
        const double s = time_cases(ws, t, sweep, 19, min_s);
        if (s < 0.0) {
            return 1;
        }
        printf("sweep 20-200 km/h (19)  %-10s %9.3f %8ld %12s %16.2e\n", var[m].name,
               1e3 * s / 19.0, steps_total / 19, "-", worst);
    }
    printf("(ms/case: mean CPU per run, best of 3 batches; steps: accepted + rejected;\n"
           " |dpeak|: relative change of the peak force from rtol to rtol/10, worst of the "
           "sweep)\n");
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
    return 0;
}
