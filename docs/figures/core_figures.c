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
 *
 * Table 1 throughout, W = 100 kN. Output: markdown tables on stdout. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "railimpact/radiation.h"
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

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "fig06") == 0) {
        return fig06();
    }
    if (argc == 2 && strcmp(argv[1], "fig11") == 0) {
        return fig11();
    }
    fprintf(stderr, "usage: core_figures fig06|fig11\n");
    return 2;
}
