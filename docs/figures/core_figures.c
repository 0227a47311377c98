/* core_figures.c — the two figures of Wu & Thompson (2003) that the JSON API does not
 * expose, printed from the core library for docs/model.md (built and run by
 * scripts/reproduce-figures.sh; not part of the product):
 *
 *   core_figures fig06   Fig. 6: track receptance at the joint, full model (eq. A17)
 *                        against eq. (5) with the published coefficients and with our fit
 *                        (preset "table1"), and the eq. (6) wheel receptance; the trough
 *                        and peak of each track curve between 150 and 1000 Hz.
 *   core_figures fig11   Fig. 11: the joint corrections C1 (wheel) and C1 C2 (track) of
 *                        eqs (10, 11), band averages as used by the radiation stage.
 *   core_figures radiation
 *                        The physics track model against CNOSSOS-EU G-3a, band by band
 *                        (docs/radiation.md §3): decay, radiating lengths, radiation
 *                        ratios, transfer functions; A-weighted track powers for a
 *                        -30 lg f roughness and for rolling roughness at 100 km/h.
 *   core_figures samplerate
 *                        docs/spectrum.md §3: force band levels simulated at 50, 64, 80,
 *                        100 kHz against a 400 kHz reference (and 100 kHz against 200 kHz,
 *                        the API's highest rate), for two joints.
 *
 * Table 1 throughout, W = 100 kN. Output: markdown tables on stdout. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "railimpact/joint.h"
#include "railimpact/radiation.h"
#include "railimpact/sim.h"
#include "railimpact/spectrum.h"
#include "railimpact/track.h"
#include "railimpact/wheel.h"

#define TWO_PI 6.283185307179586

static double deg(double complex a)
{
    return carg(a) * 360.0 / TWO_PI;
}

/* |alpha| at f: the rational model h if given, else the full jointed model. */
static double mag(const ri_track_params *p, const ri_rational *h, double f)
{
    double complex a = 0.0;
    if (h) {
        a = ri_rational_eval(h, I * TWO_PI * f);
    } else if (ri_track_receptance(p, RI_TRACK_JOINTED, f, &a, NULL) != RI_OK) {
        return NAN;
    }
    return cabs(a);
}

/* The first local minimum (trough) of |alpha| on a 4000-point log grid over 150–1000 Hz
 * and the first local maximum (peak) after it. */
static void extrema(const ri_track_params *p, const ri_rational *h, const char *name)
{
    const int n = 4000;
    double f_ext[2] = {NAN, NAN}, a_ext[2] = {NAN, NAN};
    int found = 0;
    double f1 = 150.0 * pow(1000.0 / 150.0, 1.0 / (n - 1));
    double a0 = mag(p, h, 150.0), a1 = mag(p, h, f1);
    for (int k = 2; k < n && found < 2; k++) {
        const double f2 = 150.0 * pow(1000.0 / 150.0, (double)k / (n - 1));
        const double a2 = mag(p, h, f2);
        const int is_min = a1 < a0 && a1 <= a2, is_max = a1 > a0 && a1 >= a2;
        if ((found == 0 && is_min) || (found == 1 && is_max)) {
            f_ext[found] = f1;
            a_ext[found] = a1;
            found++;
        }
        a0 = a1, f1 = f2, a1 = a2;
    }
    printf("| %s | %.1f Hz (%.3e m/N) | %.1f Hz (%.3e m/N) |\n", name, f_ext[0], a_ext[0],
           f_ext[1], a_ext[1]);
}

static int fig06(void)
{
    ri_track_params p;
    ri_track_params_table1(&p);
    ri_wheel w;
    ri_wheel_table1(&w);
    ri_rational pub, fit;
    ri_rational_wu_thompson_2003(&pub);
    ri_fit_report rp, rf;
    ri_error err = {0, ""};
    if (ri_rational_fit(&p, 50.0, 5000.0, &fit, &rf, &err) < 0 ||
        ri_rational_compare(&pub, &p, 50.0, 5000.0, &rp, &err) < 0) {
        fprintf(stderr, "core_figures: %s\n", err.msg);
        return 1;
    }
    printf("Fig. 6: receptance at the contact point (Table 1), magnitude in m/N, phase in "
           "degrees\n\n");
    printf(
        "| f Hz | full jointed | phase | eq. (5) published | phase | eq. (5) fitted | phase "
        "| full infinite | wheel eq. (6) |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int x = -20; x <= 7; x++) {
        const double f = 1000.0 * pow(10.0, x / 10.0);
        double complex aj, ai;
        if (ri_track_receptance(&p, RI_TRACK_JOINTED, f, &aj, &err) < 0 ||
            ri_track_receptance(&p, RI_TRACK_INFINITE, f, &ai, &err) < 0) {
            fprintf(stderr, "core_figures: %s\n", err.msg);
            return 1;
        }
        const double complex s = I * TWO_PI * f;
        const double complex hp = ri_rational_eval(&pub, s), hf = ri_rational_eval(&fit, s);
        const double complex hw = ri_wheel_receptance(&w, TWO_PI * f);
        printf("| %.4g | %.3e | %.1f | %.3e | %.1f | %.3e | %.1f | %.3e | %.3e |\n", f,
               cabs(aj), deg(aj), cabs(hp), deg(hp), cabs(hf), deg(hf), cabs(ai), cabs(hw));
    }
    printf("\n| track curve | trough (150–1000 Hz) | peak above it |\n|---|---|---|\n");
    extrema(&p, NULL, "full jointed model (A17)");
    extrema(&p, &pub, "eq. (5), published coefficients");
    extrema(&p, &fit, "eq. (5), our fit (preset table1)");
    printf("\n| eq. (5) vs full, 50–5000 Hz | max dB error | at Hz | rms dB | max phase deg "
           "|\n|---|---:|---:|---:|---:|\n");
    printf("| published | %.2f | %.0f | %.2f | %.1f |\n", rp.max_err_db, rp.f_max_err,
           rp.rms_err_db, rp.max_phase_err_deg);
    printf("| fitted (table1) | %.2f | %.0f | %.2f | %.1f |\n", rf.max_err_db, rf.f_max_err,
           rf.rms_err_db, rf.max_phase_err_deg);
    return 0;
}

static int fig11(void)
{
    ri_radiation_config c;
    ri_radiation_config_default(&c);
    ri_radiation_model *m = NULL;
    ri_radiation_info in;
    ri_error err = {0, ""};
    if (ri_radiation_model_new(&c, &m, &err) < 0 || ri_radiation_model_info(m, &in, &err) < 0) {
        fprintf(stderr, "core_figures: %s\n", err.msg);
        ri_radiation_model_free(&m);
        return 1;
    }
    printf("Fig. 11: joint corrections, Table 1, W = %.0f kN, band averages of |C|^2 in dB\n\n",
           c.W / 1e3);
    printf("| band Hz | C1 (wheel) dB | C1 C2 (track) dB |\n|---:|---:|---:|\n");
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        printf("| %.0f | %.1f | %.1f |\n", ri_band_nominal(i), in.C1_db[i], in.C1C2_db[i]);
    }
    ri_radiation_model_free(&m);
    return 0;
}

/* Both models of the Table 1 track (continuous, joint corrections on). */
static int radiation_models(ri_radiation_model *m[2], ri_radiation_info *in)
{
    ri_error err = {0, ""};
    for (int k = 0; k < 2; k++) {
        ri_radiation_config c;
        ri_radiation_config_default(&c);
        c.mode = (ri_radiation_mode)k;
        if (ri_radiation_model_new(&c, &m[k], &err) < 0) {
            fprintf(stderr, "core_figures: %s\n", err.msg);
            return 1;
        }
    }
    return ri_radiation_model_info(m[1], in, &err) < 0;
}

/* A-weighted track power of both models for roughness L (or rolling noise at 100 km/h). */
static void radiation_totals(ri_radiation_model *m[2], const double *L, const char *what)
{
    ri_radiation_result r[2];
    for (int k = 0; k < 2; k++) {
        if (L) {
            ri_radiation_predict(m[k], L, ri_band_range_all(), &r[k], NULL);
        } else {
            ri_rolling_config rc;
            ri_rolling_config_default(&rc, 100.0 / 3.6);
            ri_rolling_noise(m[k], &rc, &r[k], NULL);
        }
    }
    printf("| %s | %.1f | %.1f | %.1f | %+.1f |\n", what, r[0].LA_track, r[1].LA_track,
           r[1].LA_rail, r[1].LA_track - r[0].LA_track);
}

static int radiation(void)
{
    ri_radiation_model *m[2] = {NULL, NULL};
    ri_radiation_info in;
    if (radiation_models(m, &in)) {
        ri_radiation_model_free(&m[0]);
        ri_radiation_model_free(&m[1]);
        return 1;
    }
    const double *LH = ri_cnossos_column(RI_CNOSSOS_G3A, in.track_type, NULL);
    const double *LV = ri_cnossos_column(RI_CNOSSOS_G3B, in.wheel_diam, NULL);
    const double per_wheel = 10.0 * log10(2.0);
    printf("Physics track model against CNOSSOS-EU (Table 1, continuous track, 1 um roughness, "
           "per wheel, dB re 1e-12 W; lengths: int |u|^2 dx / |u(0)|^2 over both sides, "
           "two-wave closed form, and the old 1/beta)\n\n");
    printf("| band Hz | C1C2 dB | decay dB/m | 1/beta m | L inf m | L joint m | sigma rail 2-D "
           "| sigma rail 2.5-D | sigma sleeper | L_H,TR-3 (CNOSSOS) | physics rail | physics "
           "sleeper | physics track | physics - CNOSSOS | joint: physics - (CNOSSOS + C1C2) | "
           "L_H,VEH-3 |\n");
    printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
           "\n");
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        const double tr = 10.0 * log10(pow(10.0, in.LH_rail_inf[i] / 10.0) +
                                       pow(10.0, in.LH_sleeper_inf[i] / 10.0));
        const double cn = LH[i] - per_wheel;
        const double tr_joint = 10.0 * log10(pow(10.0, in.LH_rail_semi[i] / 10.0) +
                                             pow(10.0, in.LH_sleeper_semi[i] / 10.0));
        printf("| %.0f | %.1f | %.2f | %.2f | %.2f | %.2f | %.3f | %.3f | %.3f | %.1f | %.1f | "
               "%.1f | %.1f | %+.1f | %+.1f | %.1f |\n",
               ri_band_nominal(i), in.C1C2_db[i], in.decay[i], 8.685889638 / in.decay[i],
               in.rad_length_inf[i], in.rad_length_semi[i], in.sigma_rail_2d[i],
               in.sigma_rail[i], in.sigma_sleeper[i], cn, in.LH_rail_inf[i],
               in.LH_sleeper_inf[i], tr, tr - cn, tr_joint - cn - in.C1C2_db[i],
               LV[i] - per_wheel);
    }
    double L[RI_BANDS_N];
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        L[i] = 40.0 - 30.0 * log10(ri_band_centre(i) / 50.0); /* -30 lg f, like R_eq */
    }
    printf("\nA-weighted track power, dB(A) re 1e-12 W per wheel, joint corrections on\n\n");
    printf("| roughness | CNOSSOS track | physics track | physics rail | physics - CNOSSOS "
           "|\n|---|---:|---:|---:|---:|\n");
    radiation_totals(m, L, "40 - 30 lg(f/50 Hz) dB re 1 um");
    radiation_totals(m, NULL, "rolling, 100 km/h (continuous track)");
    ri_radiation_model_free(&m[0]);
    ri_radiation_model_free(&m[1]);
    return 0;
}

/* Force band levels L_F of the dipped joint (w = 7 mm, L = 0.5 m) simulated at fs. */
static int force_levels(double d, double h, double kmh, double fs, double L_F[RI_BANDS_N])
{
    const ri_joint j = {RI_JOINT_DIPPED, 0.007, h, d, 0.5, NULL, NULL, 0};
    ri_trajectory *t = NULL;
    ri_sim *ws = NULL;
    ri_spectrum *sp = NULL;
    ri_sim_result r = {0};
    int rc = ri_trajectory_new(&j, 0.46, &t, NULL);
    rc = rc < 0 ? rc : ri_sim_new(&ws, NULL);
    rc = rc < 0 ? rc : ri_spectrum_new(&sp, NULL);
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = kmh / 3.6;
    c.W = 1e5;
    c.sample_rate = fs;
    rc = rc < 0 ? rc : ri_sim_run(ws, &c, t, &r, NULL);
    if (rc >= 0) {
        double zb, ze, xe;
        ri_trajectory_extent(t, &zb, &ze, &xe);
        const ri_force_record rec = {r.f, r.n, r.dt, r.t0, c.W};
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.t_start = (zb - c.lead_in) / c.V;
        ri_spectrum_result res;
        rc = ri_spectrum_compute(sp, &rec, &o, NULL, &res, NULL);
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            L_F[i] = res.L_F[i];
        }
    }
    ri_sim_result_free(&r);
    ri_spectrum_free(&sp);
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
    return rc < 0;
}

static int samplerate(void)
{
    const struct {
        double d, h, kmh;
        const char *name;
    } cs[] = {{0.005, 0.001, 200.0, "5 mm dip, 1 mm up, 200 km/h"},
              {0.010, -0.001, 50.0, "10 mm dip, 1 mm down, 50 km/h"},
              {0.010, 0.001, 80.0, "Fig. 7: 10 mm dip, 1 mm up, 80 km/h"},
              {0.010, 0.001, 160.0, "Fig. 7: 10 mm dip, 1 mm up, 160 km/h"},
              {0.005, 0.0, 50.0, "5 mm dip, no step, 50 km/h"}};
    const size_t n_cases = sizeof cs / sizeof cs[0];
    double worst[5] = {0, 0, 0, 0, 0}, worst5k[5] = {0, 0, 0, 0, 0};
    const double fs[] = {50e3, 64e3, 80e3, 100e3};
    printf(
        "Force band levels against a 400 kHz reference, dB (the last column: 100 kHz against "
        "200 kHz); 'max' is the largest |difference| over all 24 bands and where\n\n");
    printf("| case | band | 50 kHz | 64 kHz | 80 kHz | 100 kHz | 100 vs 200 kHz |\n"
           "|---|---|---:|---:|---:|---:|---:|\n");
    for (size_t k = 0; k < n_cases; k++) {
        double ref[RI_BANDS_N], ref2[RI_BANDS_N], L[4][RI_BANDS_N];
        int bad = force_levels(cs[k].d, cs[k].h, cs[k].kmh, 400e3, ref);
        bad = bad || force_levels(cs[k].d, cs[k].h, cs[k].kmh, 200e3, ref2);
        for (size_t m = 0; m < 4; m++) {
            bad = bad || force_levels(cs[k].d, cs[k].h, cs[k].kmh, fs[m], L[m]);
        }
        if (bad) {
            fprintf(stderr, "core_figures: samplerate case %zu failed\n", k);
            return 1;
        }
        const size_t show[] = {RI_BANDS_N - 2, RI_BANDS_N - 1};
        for (size_t b = 0; b < 2; b++) {
            const size_t i = show[b];
            printf("| %s | %.0f Hz | %+.3f | %+.3f | %+.3f | %+.3f | %+.3f |\n",
                   b ? "" : cs[k].name, ri_band_nominal(i), L[0][i] - ref[i], L[1][i] - ref[i],
                   L[2][i] - ref[i], L[3][i] - ref[i], L[3][i] - ref2[i]);
        }
        printf("| | max |");
        for (size_t m = 0; m < 5; m++) {
            const double *x = m < 4 ? L[m] : L[3], *y = m < 4 ? ref : ref2;
            size_t at = 0;
            for (size_t i = 1; i < RI_BANDS_N; i++) {
                at = fabs(x[i] - y[i]) > fabs(x[at] - y[at]) ? i : at;
            }
            printf(" %.3f (%.0f Hz) |", fabs(x[at] - y[at]), ri_band_nominal(at));
            worst[m] = fmax(worst[m], fabs(x[at] - y[at]));
            for (size_t i = 0; ri_band_nominal(i) <= 5000.0; i++) {
                worst5k[m] = fmax(worst5k[m], fabs(x[i] - y[i]));
            }
        }
        printf("\n");
    }
    printf("\nLargest |difference| over every band and case: 50 kHz %.3f, 64 kHz %.3f, 80 kHz "
           "%.3f, 100 kHz %.3f dB against 400 kHz; 100 kHz against 200 kHz %.3f dB\n",
           worst[0], worst[1], worst[2], worst[3], worst[4]);
    printf("\nThe same up to the 5 kHz band: 50 kHz %.3f, 64 kHz %.3f, 80 kHz %.3f, 100 kHz "
           "%.3f dB; 100 kHz against 200 kHz %.3f dB\n",
           worst5k[0], worst5k[1], worst5k[2], worst5k[3], worst5k[4]);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "fig06") == 0) {
        return fig06();
    }
    if (argc == 2 && strcmp(argv[1], "fig11") == 0) {
        return fig11();
    }
    if (argc == 2 && strcmp(argv[1], "radiation") == 0) {
        return radiation();
    }
    if (argc == 2 && strcmp(argv[1], "samplerate") == 0) {
        return samplerate();
    }
    fprintf(stderr, "usage: core_figures fig06|fig11|radiation|samplerate\n");
    return 2;
}
