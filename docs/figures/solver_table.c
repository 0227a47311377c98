/* solver_table.c — the accuracy/cost tables of docs/time-domain.md and docs/spectrum.md
 * (issue 10), printed from the core library; built and run by scripts/solver-table.sh
 * (not part of the product):
 *
 *   solver_table sim       rtol ladder for the contact schemes (RI_SIM_SCHEME_EXP4, the
 *                          default, RI_SIM_SCHEME_EXP4_NONLINEAR, the same without its
 *                          linear settling tail, RI_SIM_SCHEME_EXP3 and
 *                          RI_SIM_SCHEME_DOUBLING, the former ones) on the Fig. 7 cases:
 *                          peak/W, its error against the converged peak (EXP4 at rtol =
 *                          1e-10), accepted + rejected steps and Hertz solves per attempt.
 *   solver_table spectrum  force band levels of the Fig. 7 case at 80 km/h sampled at
 *                          100 kHz, transformed at the record's rate and after the
 *                          half-band decimation (opts.decimate): transform lengths and the
 *                          largest band difference.
 *
 * Fig. 7 joint (w = 7 mm, h = 1 mm, d = 10 mm, L = 0.5 m), r = 0.46 m, W = 100 kN, Table 1
 * wheel, published eq. (5) track. Counts, not times: they are the same on every machine
 * (bench_core and bench_spectrum print the times). Output: markdown on stdout. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "railimpact/sim.h"
#include "railimpact/spectrum.h"

typedef struct outcome {
    double peak; /* peak/W */
    long steps;  /* accepted + rejected */
    int ok;
} outcome;

static outcome run(ri_sim *ws, const ri_trajectory *t, double kmh, double rtol,
                   ri_sim_scheme scheme)
{
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = kmh / 3.6;
    c.W = 1e5;
    c.rtol = rtol;
    c.scheme = scheme;
    c.output = RI_SIM_OUTPUT_NONE;
    ri_sim_result r;
    ri_error err;
    outcome o = {0.0, 0, 0};
    if (ri_sim_run(ws, &c, t, &r, &err) >= 0) {
        o = (outcome){r.peak_f / c.W, r.n_steps + r.n_rejected, 1};
        ri_sim_result_free(&r);
    } else {
        fprintf(stderr, "solver_table: %s\n", err.msg);
    }
    return o;
}

static int sim_table(ri_sim *ws, const ri_trajectory *t)
{
    const double kmh[2] = {80.0, 160.0};
    const double rtol[5] = {1e-3, 1e-4, 1e-5, 1e-6, 1e-7};
    enum { N_SCH = 4 };
    const ri_sim_scheme sch[N_SCH] = {RI_SIM_SCHEME_EXP4, RI_SIM_SCHEME_EXP4_NONLINEAR,
                                      RI_SIM_SCHEME_EXP3, RI_SIM_SCHEME_DOUBLING};
    printf("| case | rtol | EXP4 peak/W | error | steps | EXP4_NONLINEAR steps | EXP3 peak/W | "
           "error | steps | DOUBLING peak/W | error | steps |\n");
    printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int i = 0; i < 2; i++) {
        const outcome ref = run(ws, t, kmh[i], 1e-10, RI_SIM_SCHEME_EXP4);
        if (!ref.ok) {
            return 1;
        }
        for (int k = 0; k < 5; k++) {
            printf("| Fig. 7, %.0f km/h | %.0e%s |", kmh[i], rtol[k],
                   rtol[k] == 1e-5 ? " (default)" : "");
            for (int j = 0; j < N_SCH; j++) {
                const outcome a = run(ws, t, kmh[i], rtol[k], sch[j]);
                if (!a.ok) {
                    return 1;
                }
                if (j == 1) { /* the same peak as EXP4's (the tail starts after it) */
                    printf(" %ld |", a.steps);
                    continue;
                }
                printf(" %.7f | %.1e | %ld |", a.peak, fabs(a.peak - ref.peak) / ref.peak,
                       a.steps);
            }
            printf("\n");
        }
        printf("| Fig. 7, %.0f km/h | converged (EXP4, 1e-10) | %.8f | | %ld | | | | | | | |\n",
               kmh[i], ref.peak, ref.steps);
    }
    printf("\nHertz solves per attempted contact step: EXP4 1 (a scalar Newton on the end "
           "deflection with the end rate eliminated), EXP3 1; both 3 on the first step after "
           "a kink of x_o or an event (step doubling); DOUBLING 3.\n");
    return 0;
}

static int spectrum_table(ri_sim *ws, const ri_trajectory *t)
{
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = 80.0 / 3.6;
    c.W = 1e5;
    c.sample_rate = 1e5;
    c.output = RI_SIM_OUTPUT_FORCE;
    ri_sim_result r;
    ri_error err;
    if (ri_sim_run(ws, &c, t, &r, &err) < 0) {
        fprintf(stderr, "solver_table: %s\n", err.msg);
        return 1;
    }
    double zb, ze, xe;
    ri_trajectory_extent(t, &zb, &ze, &xe);
    const ri_force_record rec = {r.f, r.n, r.dt, r.t0, c.W};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.t_start = (zb - c.lead_in) / c.V;
    ri_spectrum *sp = NULL;
    ri_spectrum_result full, dec;
    double L_full[RI_BANDS_N];
    int rc = ri_spectrum_new(&sp, &err);
    rc = rc < 0 ? rc : ri_spectrum_compute(sp, &rec, &o, NULL, &full, &err);
    if (rc >= 0) {
        memcpy(L_full, full.L_F, sizeof L_full);
        o.decimate = 1;
        rc = ri_spectrum_compute(sp, &rec, &o, NULL, &dec, &err);
    }
    if (rc < 0) {
        fprintf(stderr, "solver_table: %s\n", err.msg);
        ri_spectrum_free(&sp);
        ri_sim_result_free(&r);
        return 1;
    }
    double worst = 0.0;
    size_t at = 0;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        if (fabs(dec.L_F[i] - L_full[i]) > worst) {
            worst = fabs(dec.L_F[i] - L_full[i]);
            at = i;
        }
    }
    printf("| transform | stages | n_fft | df (Hz) | lines |\n|---|---:|---:|---:|---:|\n");
    printf("| at the record's rate (100 kHz) | 0 | %zu | %.4f | %zu |\n", full.n_fft, full.df,
           full.n_lines);
    printf("| decimated (opts.decimate) | %d | %zu | %.4f | %zu |\n", dec.n_stages, dec.n_fft,
           dec.df, dec.n_lines);
    printf("\nLargest force band level difference over the 24 bands: %.1e dB (%.0f Hz band).\n",
           worst, ri_band_nominal(at));
    ri_spectrum_free(&sp);
    ri_sim_result_free(&r);
    return 0;
}

int main(int argc, char **argv)
{
    const ri_joint j = {.type = RI_JOINT_DIPPED, .w = 0.007, .h = 0.001, .d = 0.010, .L = 0.5};
    ri_trajectory *t = NULL;
    ri_sim *ws = NULL;
    ri_error err;
    if (argc != 2 || (strcmp(argv[1], "sim") != 0 && strcmp(argv[1], "spectrum") != 0)) {
        fprintf(stderr, "usage: solver_table sim|spectrum\n");
        return 2;
    }
    if (ri_trajectory_new(&j, 0.46, &t, &err) < 0 || ri_sim_new(&ws, &err) < 0) {
        fprintf(stderr, "solver_table: %s\n", err.msg);
        return 1;
    }
    const int rc = strcmp(argv[1], "sim") == 0 ? sim_table(ws, t) : spectrum_table(ws, t);
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
    return rc;
}
