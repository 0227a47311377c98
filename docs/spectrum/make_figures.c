#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "railimpact/sim.h"
#include "railimpact/spectrum.h"
int main(int argc, char **argv)
{
    double d = atof(argv[1]), h = atof(argv[2]);
    double vs[4] = {50, 80, 120, 200};
    double LF[4][24], LR[4][24];
    ri_spectrum *ws; ri_spectrum_new(&ws, NULL);
    ri_sim *s = NULL; ri_error err; ri_sim_new(&s, &err);
    for (int q = 0; q < 4; q++) {
        ri_joint j = {RI_JOINT_DIPPED, 7e-3, h, d, 0.5, NULL, NULL, 0};
        ri_sim_config c; ri_sim_config_default(&c);
        c.V = vs[q] / 3.6; c.W = 1e5; c.sample_rate = RI_SPECTRUM_FS_DEFAULT;
        ri_trajectory *tr = NULL; ri_trajectory_new(&j, c.wheel.r, &tr, &err);
        ri_sim_result r; ri_sim_run(s, &c, tr, &r, &err);
        ri_force_record rec = {r.f, r.n, r.dt, r.t0, c.W};
        ri_spectrum_opts o; ri_spectrum_opts_default(&o); o.t_start = r.t0;
        ri_eq9_model m = {&c.wheel, &c.track, c.W};
        ri_spectrum_result sr; ri_spectrum_compute(ws, &rec, &o, &m, &sr, &err);
        for (int i = 0; i < 24; i++) { LF[q][i] = sr.L_F[i]; LR[q][i] = sr.L_R[i]; }
    }
    printf("| band (Hz) | L_F 50 | L_F 80 | L_F 120 | L_F 200 | L_R 50 | L_R 80 | L_R 120 | L_R 200 |\n|---|---|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < 24; i++) printf("| %g | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", ri_band_nominal(i), LF[0][i], LF[1][i], LF[2][i], LF[3][i], LR[0][i], LR[1][i], LR[2][i], LR[3][i]);
    FILE *fp = fopen(argv[3], "w");
    for (int i = 0; i < 24; i++) { fprintf(fp, "%g", ri_band_centre(i)); for (int q = 0; q < 4; q++) fprintf(fp, " %.3f", LF[q][i]); for (int q = 0; q < 4; q++) fprintf(fp, " %.3f", LR[q][i]); fprintf(fp, "\n"); }
    fclose(fp);
    return 0;
}
