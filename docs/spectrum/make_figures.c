/* make_figures.c — band tables for docs/spectrum.md: force and equivalent roughness band
 * levels of a dipped joint (w = 7 mm, L = 0.5 m, W = 100 kN) at 50/80/120/200 km/h, from the
 * time-domain simulator and ri_spectrum_compute at RI_SPECTRUM_FS_DEFAULT.
 *
 * usage: make_figures DIP_m STEP_m OUT.dat > OUT.md   (build command in docs/spectrum.md)
 * OUT.dat rows: f_centre L_F(4 speeds) L_R(4 speeds); stdout: a markdown table. */
#include <stdio.h>
#include <stdlib.h>

#include "railimpact/sim.h"
#include "railimpact/spectrum.h"

#define N_SPEEDS 4

static int one_case(ri_sim *s, ri_spectrum *ws, double d, double h, double kmh,
                    double LF[RI_BANDS_N], double LR[RI_BANDS_N])
{
    ri_joint j = {RI_JOINT_DIPPED, 7e-3, h, d, 0.5, NULL, NULL, 0};
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = kmh / 3.6;
    c.W = 1e5;
    c.sample_rate = RI_SPECTRUM_FS_DEFAULT;
    ri_error err = {0, ""};
    ri_trajectory *tr = NULL;
    ri_sim_result r;
    if (ri_trajectory_new(&j, c.wheel.r, &tr, &err) < 0 ||
        ri_sim_run(s, &c, tr, &r, &err) < 0) {
        fprintf(stderr, "make_figures: %s\n", err.msg);
        ri_trajectory_free(&tr);
        return -1;
    }
    ri_force_record rec = {r.f, r.n, r.dt, r.t0, c.W};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.t_start = r.t0;
    ri_eq9_model m = {&c.wheel, &c.track, c.W};
    ri_spectrum_result sr;
    int rc = ri_spectrum_compute(ws, &rec, &o, &m, &sr, &err);
    if (rc < 0)
        fprintf(stderr, "make_figures: %s\n", err.msg);
    for (size_t i = 0; i < RI_BANDS_N && rc >= 0; i++) {
        LF[i] = sr.L_F[i];
        LR[i] = sr.L_R[i];
    }
    ri_sim_result_free(&r);
    ri_trajectory_free(&tr);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: make_figures DIP_m STEP_m OUT.dat\n");
        return 2;
    }
    const double d = atof(argv[1]), h = atof(argv[2]);
    const double speeds[N_SPEEDS] = {50, 80, 120, 200};
    double LF[N_SPEEDS][RI_BANDS_N], LR[N_SPEEDS][RI_BANDS_N];
    ri_spectrum *ws = NULL;
    ri_sim *s = NULL;
    if (ri_spectrum_new(&ws, NULL) < 0 || ri_sim_new(&s, NULL) < 0)
        return 1;
    for (int q = 0; q < N_SPEEDS; q++)
        if (one_case(s, ws, d, h, speeds[q], LF[q], LR[q]) < 0)
            return 1;
    printf("| band (Hz) | L_F 50 | L_F 80 | L_F 120 | L_F 200 | L_R 50 | L_R 80 | L_R 120 | "
           "L_R 200 |\n|---|---|---|---|---|---|---|---|---|\n");
    FILE *fp = fopen(argv[3], "w");
    if (fp == NULL)
        return 1;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        printf("| %g |", ri_band_nominal(i));
        fprintf(fp, "%g", ri_band_centre(i));
        for (int q = 0; q < N_SPEEDS; q++) {
            printf(" %.1f |", LF[q][i]);
            fprintf(fp, " %.3f", LF[q][i]);
        }
        for (int q = 0; q < N_SPEEDS; q++) {
            printf(" %.1f |", LR[q][i]);
            fprintf(fp, " %.3f", LR[q][i]);
        }
        printf("\n");
        fprintf(fp, "\n");
    }
    fclose(fp);
    ri_sim_free(&s);
    ri_spectrum_free(&ws);
    return 0;
}
