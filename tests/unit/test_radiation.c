/* Radiation stage (section 5): joint corrections (eqs 10, 11), the CNOSSOS and physics
 * track models, rolling noise from CNOSSOS roughness and the impact roughness.
 *
 * Each test checks a limit, a law or a statement of the paper / the directive with the
 * tolerance stated next to it; docs/radiation.md explains where the tolerances come from. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <complex.h>
#include <math.h>
#include <string.h>

#include "radiation_impl.h"
#include "railimpact/radiation.h"
#include "railimpact/spectrum.h"

#define PI 3.14159265358979323846
#define PER_WHEEL 3.010299956639812

/* cmocka's assert_float_equal compares in single precision: compare doubles here. */
#define assert_near(a, b, tol) near_((a), (b), (tol), #a, __LINE__)
static void near_(double a, double b, double tol, const char *what, int line)
{
    if (!(fabs(a - b) <= tol)) {
        fail_msg("line %d: %s = %.12g, expected %.12g (tolerance %g)", line, what, a, b, tol);
    }
}

static size_t band(double f_nominal)
{
    size_t i = 0;
    assert_int_equal(ri_band_index(f_nominal, &i, NULL), RI_OK);
    return i;
}

static ri_radiation_model *model(ri_radiation_mode mode, int joint, double W)
{
    ri_radiation_config c;
    ri_radiation_config_default(&c);
    c.mode = mode;
    c.joint_correction = joint;
    c.W = W;
    ri_radiation_model *m = NULL;
    ri_error err;
    const int rc = ri_radiation_model_new(&c, &m, &err);
    if (rc != RI_OK) {
        fail_msg("ri_radiation_model_new: %s", err.msg);
    }
    return m;
}

static ri_radiation_info info_of(const ri_radiation_model *m)
{
    ri_radiation_info in;
    assert_int_equal(ri_radiation_model_info(m, &in, NULL), RI_OK);
    return in;
}

/* An equivalent roughness falling at -30 lg f (the paper, Fig. 12), 20 dB at 100 Hz. */
static void paper_like_roughness(double L[RI_BANDS_N])
{
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        L[i] = 20.0 - 30.0 * log10(ri_band_centre(i) / 100.0);
    }
}

/* ---------------------------------------------------------------- radiation ratios */

/* 2-D cylinder in translation: sigma -> (pi/2)(ka)^3 for ka << 1 and -> 1 for ka >> 1;
 * baffled piston: (ka)^2/2 for ka << 1, 1 - J1(2ka)/ka -> 1 with |J1| <= 1/sqrt(...) */
static void radiation_ratio_limits(void **state)
{
    (void)state;
    for (double ka = 0.002; ka < 0.05; ka *= 2.0) {
        const double s = ri_rad_sigma_cylinder(ka);
        assert_true(fabs(s / (0.5 * PI * ka * ka * ka) - 1.0) < 0.01);
        const double p = ri_rad_sigma_piston(ka);
        assert_true(fabs(p / (0.5 * ka * ka) - 1.0) < 0.01);
    }
    for (double ka = 30.0; ka < 300.0; ka *= 1.7) {
        assert_true(fabs(ri_rad_sigma_cylinder(ka) - 1.0) < 0.02);
        /* |J1(x)| <= sqrt(2/(pi x)) asymptotically */
        assert_true(fabs(ri_rad_sigma_piston(ka) - 1.0) <= sqrt(2.0 / (PI * 2.0 * ka)) / ka);
    }
    /* the two branches of the cylinder formula meet at ka = 1e-3 */
    assert_true(
        fabs(ri_rad_sigma_cylinder(1.0001e-3) / ri_rad_sigma_cylinder(0.9999e-3) - 1.0) < 1e-3);
    assert_true(ri_rad_sigma_cylinder(0.0) == 0.0 && ri_rad_sigma_piston(-1.0) == 0.0);
}

/* ---------------------------------------------------------------- corrections */

/* Paper, Fig. 11: "the correction applied to the track is close to 0 dB in the region
 * 100 - 1000 Hz ... the correction applied to the wheel is close to 0 dB at higher
 * frequencies". Measured: |C1 C2| <= 1.0 dB over 100-800 Hz (2.8 dB at 1 kHz);
 * |C1| <= 1.8 dB from 1.25 kHz up and 0.0 dB above 6 kHz. Tolerances 1.2 dB and 2 dB. */
static void corrections_fig11(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_CNOSSOS, 1, 100e3);
    const ri_radiation_info in = info_of(m);
    for (size_t i = band(100); i <= band(800); i++) {
        assert_true(fabs(in.C1C2_db[i]) < 1.2);
    }
    for (size_t i = band(1250); i < RI_BANDS_N; i++) {
        assert_true(fabs(in.C1_db[i]) < 2.0);
    }
    /* where the rail dominates the receptance sum the wheel force correction is large */
    assert_true(in.C1_db[band(500)] < -3.0);
    ri_radiation_model_free(&m);
    assert_null(m);
}

/* Limit: a very soft contact (tiny static load: alpha^C >> alpha^R) decouples the wheel,
 * so C1 -> 1 and C1 C2 -> C2 = alpha_semi / alpha_inf, evaluated here independently with
 * the band-average definition of the header (mean of |.|^2 over log f). */
static void corrections_soft_contact_limit(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_CNOSSOS, 1, 1e-6);
    const ri_radiation_info in = info_of(m);
    ri_track_params p;
    ri_track_params_table1(&p);
    for (size_t i = 0; i < RI_BANDS_N; i += 3) {
        assert_true(fabs(in.C1_db[i]) < 0.05);
        const size_t n = 16;
        double acc = 0.0;
        for (size_t k = 0; k < n; k++) {
            const double f = ri_band_lower(i) * pow(ri_band_upper(i) / ri_band_lower(i),
                                                    ((double)k + 0.5) / (double)n);
            double complex as, ai;
            assert_int_equal(ri_track_receptance(&p, RI_TRACK_JOINTED, f, &as, NULL), RI_OK);
            assert_int_equal(ri_track_receptance(&p, RI_TRACK_INFINITE, f, &ai, NULL), RI_OK);
            acc += pow(cabs(as / ai), 2.0) / (double)n;
        }
        assert_true(fabs(in.C1C2_db[i] - 10.0 * log10(acc)) < 0.05);
    }
    ri_radiation_model_free(&m);
}

/* ---------------------------------------------------------------- CNOSSOS model */

/* Linearity and the per-axle -> per-wheel rule: without the joint correction each band is
 * L_R + L_H - 10 lg 2; with it the corrections add; +10 dB roughness -> +10 dB power; the
 * total is the energetic sum. */
static void cnossos_model_composition(void **state)
{
    (void)state;
    ri_radiation_model *m0 = model(RI_RADIATION_CNOSSOS, 0, 100e3);
    ri_radiation_model *m1 = model(RI_RADIATION_CNOSSOS, 1, 100e3);
    const ri_radiation_info in = info_of(m1);
    const double *tr = ri_cnossos_column(RI_CNOSSOS_G3A, RI_CNOSSOS_TRACK_MONO_MEDIUM, NULL);
    const double *veh = ri_cnossos_column(RI_CNOSSOS_G3B, RI_CNOSSOS_WHEEL_D920, NULL);
    assert_int_equal(in.track_type, RI_CNOSSOS_TRACK_MONO_MEDIUM);
    assert_int_equal(in.wheel_diam, RI_CNOSSOS_WHEEL_D920);
    double L[RI_BANDS_N], L10[RI_BANDS_N];
    paper_like_roughness(L);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        L10[i] = L[i] + 10.0;
    }
    ri_radiation_result a, b, c;
    assert_int_equal(ri_radiation_predict(m0, L, ri_band_range_all(), &a, NULL), RI_OK);
    assert_int_equal(ri_radiation_predict(m1, L, ri_band_range_all(), &b, NULL), RI_OK);
    assert_int_equal(ri_radiation_predict(m1, L10, ri_band_range_all(), &c, NULL), RI_OK);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_near(a.L_track[i], L[i] + tr[i] - PER_WHEEL, 1e-9);
        assert_near(a.L_wheel[i], L[i] + veh[i] - PER_WHEEL, 1e-9);
        assert_near(b.L_track[i] - a.L_track[i], in.C1C2_db[i], 1e-9);
        assert_near(b.L_wheel[i] - a.L_wheel[i], in.C1_db[i], 1e-9);
        assert_near(c.L_total[i] - b.L_total[i], 10.0, 1e-9);
        const double sum =
            10.0 * log10(pow(10.0, b.L_wheel[i] / 10.0) + pow(10.0, b.L_track[i] / 10.0));
        assert_near(b.L_total[i], sum, 1e-9);
        assert_true(isnan(b.L_rail[i]) && isnan(b.L_sleeper[i]));
    }
    assert_near(c.LA_total - b.LA_total, 10.0, 1e-9);
    assert_true(b.LA_total >= fmax(b.LA_wheel, b.LA_track));
    assert_true(isnan(b.LA_rail));
    ri_radiation_model_free(&m0);
    ri_radiation_model_free(&m1);
}

/* ---------------------------------------------------------------- physics model */

/* Rail decay rate of the Table 1 track against the values computed independently from
 * the Appendix A dispersion relation in the team's research notes (5.3 dB/m at 100 Hz,
 * 20 dB/m at 300 Hz in the pad stop band, 1.2 dB/m at 1 kHz, 0.65 dB/m at 2 kHz); band
 * averages, so 10 % tolerance. */
static void decay_rate_table1(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_PHYSICS, 1, 100e3);
    const ri_radiation_info in = info_of(m);
    const struct {
        double f, d;
    } ref[] = {{100, 5.3}, {315, 20.0}, {1000, 1.2}, {2000, 0.65}};
    for (size_t k = 0; k < sizeof ref / sizeof ref[0]; k++) {
        const double d = in.decay[band(ref[k].f)];
        assert_true(fabs(d / ref[k].d - 1.0) < 0.10);
    }
    ri_radiation_model_free(&m);
}

/* Track component of the two models for Table 1 and the same roughness. They share the
 * receptances but not the radiation: CNOSSOS G-3a (mono-block, medium pads, measured /
 * TWINS-derived average track) against rail cylinder + sleeper piston (docs/radiation.md).
 * Measured differences physics - CNOSSOS: band-wise -7.4 ... +6.8 dB over 100-2000 Hz
 * (sleeper region 160-250 Hz high, pad stop band 400-500 Hz low); A-weighted track power
 * +0.9 dB (-30 lg f roughness) and +1.2 dB (rolling roughness, 100 km/h).
 * Tolerances: 8 dB band-wise, 2 dB A-weighted. */
static void physics_vs_cnossos_track(void **state)
{
    (void)state;
    ri_radiation_model *mc = model(RI_RADIATION_CNOSSOS, 1, 100e3);
    ri_radiation_model *mp = model(RI_RADIATION_PHYSICS, 1, 100e3);
    double L[RI_BANDS_N];
    paper_like_roughness(L);
    ri_radiation_result c, p;
    assert_int_equal(ri_radiation_predict(mc, L, ri_band_range_all(), &c, NULL), RI_OK);
    assert_int_equal(ri_radiation_predict(mp, L, ri_band_range_all(), &p, NULL), RI_OK);
    for (size_t i = band(100); i <= band(2000); i++) {
        assert_true(fabs(p.L_track[i] - c.L_track[i]) < 8.0);
    }
    assert_true(fabs(p.LA_track - c.LA_track) < 2.0);
    /* the wheel is the CNOSSOS one in both modes */
    assert_near(p.LA_wheel, c.LA_wheel, 1e-9);
    /* physics: the sleeper dominates the track below 250 Hz, the rail above 630 Hz */
    for (size_t i = band(100); i <= band(250); i++) {
        assert_true(p.L_sleeper[i] > p.L_rail[i]);
    }
    for (size_t i = band(630); i <= band(5000); i++) {
        assert_true(p.L_rail[i] > p.L_sleeper[i]);
    }
    ri_rolling_config rc;
    ri_rolling_config_default(&rc, 100.0 / 3.6);
    assert_int_equal(ri_rolling_noise(mc, &rc, &c, NULL), RI_OK);
    assert_int_equal(ri_rolling_noise(mp, &rc, &p, NULL), RI_OK);
    assert_true(fabs(p.LA_track - c.LA_track) < 2.0);
    ri_radiation_model_free(&mc);
    ri_radiation_model_free(&mp);
}

/* The pinned joint in the physics model is the semi-infinite rail, whose contact velocity
 * is the infinite one times C1 C2 at every frequency (eqs 10, 11), so the band powers differ
 * by C1 C2 up to the within-band variation of the factors (0.5 dB measured bound 0.3). */
static void physics_joint_is_c1c2(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_PHYSICS, 1, 100e3);
    const ri_radiation_info in = info_of(m);
    for (size_t i = band(100); i <= band(2000); i++) {
        assert_true(fabs(in.LH_rail_semi[i] - in.LH_rail_inf[i] - in.C1C2_db[i]) < 0.5);
        assert_true(fabs(in.LH_sleeper_semi[i] - in.LH_sleeper_inf[i] - in.C1C2_db[i]) < 0.5);
    }
    ri_radiation_model_free(&m);
}

/* ---------------------------------------------------------------- rolling noise */

/* Directive worked case (research notes, NoiseModelling reading of CNOSSOS-EU: 4-axle
 * vehicle, 100 km/h, cast-iron wheel, rail E, 50 kN / 920 mm, mono-block medium pads,
 * 920 mm wheel): L_WA,0 = 122.1 dB(A) per vehicle (phonometry's level-interpolation reading:
 * 121.6). Per wheel + 10 lg 8 must fall within [121.6 - 0.3, 122.1 + 0.3]. */
static void rolling_matches_cnossos_worked_case(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_CNOSSOS, 1, 50e3);
    ri_rolling_config rc;
    ri_rolling_config_default(&rc, 100.0 / 3.6);
    ri_radiation_result r;
    assert_int_equal(ri_rolling_noise(m, &rc, &r, NULL), RI_OK);
    assert_int_equal(r.bands.lo, 0);
    assert_int_equal(r.bands.hi, RI_BANDS_N - 1);
    const double per_vehicle = r.LA_total + 10.0 * log10(8.0);
    assert_true(per_vehicle > 121.3 && per_vehicle < 122.4);
    ri_radiation_model_free(&m);
}

/* Paper, Fig. 13: rolling noise "increases at a rate of approximately 30 lg V". Least-
 * squares slope of L_A against lg V over 50-200 km/h; measured 29.5 (CNOSSOS), 31.9
 * (physics). Tolerance: 25 ... 35. */
static void rolling_30lgV(void **state)
{
    (void)state;
    for (int mode = 0; mode < 2; mode++) {
        ri_radiation_model *m = model((ri_radiation_mode)mode, 1, 100e3);
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        int n = 0;
        for (double kmh = 50.0; kmh <= 200.0 + 1e-9; kmh += 10.0, n++) {
            ri_rolling_config rc;
            ri_rolling_config_default(&rc, kmh / 3.6);
            ri_radiation_result r;
            assert_int_equal(ri_rolling_noise(m, &rc, &r, NULL), RI_OK);
            const double x = log10(kmh);
            sx += x;
            sy += r.LA_total;
            sxx += x * x;
            sxy += x * r.LA_total;
        }
        const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
        print_message("rolling noise slope (mode %d): %.1f lg V\n", mode, slope);
        assert_true(slope > 25.0 && slope < 35.0);
        ri_radiation_model_free(&m);
    }
}

/* The effective roughness is the energetic sum of wheel and rail plus the contact filter:
 * never below either alone + A3; composite / disc wheels (smoother) give less noise than
 * cast iron; rail M is rougher than E at long wavelengths. */
static void rolling_roughness_sum(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_CNOSSOS, 1, 100e3);
    ri_rolling_config rc;
    ri_rolling_config_default(&rc, 100.0 / 3.6);
    double L[RI_WAVEBANDS_N];
    assert_int_equal(ri_rolling_roughness(m, &rc, L, NULL), RI_OK);
    const double *w = ri_cnossos_column(RI_CNOSSOS_G1A, RI_CNOSSOS_WHEEL_CAST_IRON, NULL);
    const double *t = ri_cnossos_column(RI_CNOSSOS_G1B, RI_CNOSSOS_RAIL_E, NULL);
    const double *a3 = ri_cnossos_column(RI_CNOSSOS_G2, RI_CNOSSOS_A3_100KN_920MM, NULL);
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        assert_true(L[j] >= fmax(w[j], t[j]) + a3[j] - 1e-12);
        assert_true(L[j] <= fmax(w[j], t[j]) + a3[j] + 3.0103);
    }
    ri_radiation_result ci, disc;
    assert_int_equal(ri_rolling_noise(m, &rc, &ci, NULL), RI_OK);
    rc.wheel_rough = RI_CNOSSOS_WHEEL_DISC;
    assert_int_equal(ri_rolling_noise(m, &rc, &disc, NULL), RI_OK);
    assert_true(disc.LA_total < ci.LA_total - 2.0);
    rc.wheel_rough = RI_CNOSSOS_WHEEL_ROUGH_COUNT;
    ri_error err;
    assert_int_equal(ri_rolling_noise(m, &rc, &ci, &err), RI_ERR_INPUT);
    ri_radiation_model_free(&m);
}

/* At a low speed the short wavelengths do not reach 10 kHz: only the covered bands are
 * computed, the others are NaN. 5 m/s: 0.8 mm -> 6.3 kHz, so the top band is 5 kHz. */
static void rolling_low_speed_bands(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_CNOSSOS, 1, 100e3);
    ri_rolling_config rc;
    ri_rolling_config_default(&rc, 5.0);
    ri_radiation_result r;
    assert_int_equal(ri_rolling_noise(m, &rc, &r, NULL), RI_OK);
    assert_int_equal(r.bands.hi, band(5000));
    assert_true(isnan(r.L_total[band(6300)]) && isfinite(r.L_total[band(5000)]));
    rc.V = -1.0;
    assert_int_equal(ri_rolling_noise(m, &rc, &r, NULL), RI_ERR_INPUT);
    ri_radiation_model_free(&m);
}

/* ---------------------------------------------------------------- impact roughness */

/* A roughness flat per frequency band maps onto equal levels per wavelength band (the
 * bands have the same log width), shifted by 10 lg(T V n_l); halving n_l lowers it 3 dB. */
static void impact_roughness_energy(void **state)
{
    (void)state;
    double L[RI_BANDS_N], imp[RI_WAVEBANDS_N], imp2[RI_WAVEBANDS_N];
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        L[i] = 7.0;
    }
    const double T = 0.125, V = 80.0 / 3.6, n_l = 1.0 / 18.0;
    size_t a, b, a2, b2;
    assert_int_equal(ri_impact_roughness(L, ri_band_range_all(), T, V, n_l, imp, &a, &b, NULL),
                     RI_OK);
    /* 22.2 m/s: 44.7 Hz ... 11.2 kHz covers 0.5 m ... 2 mm wavelengths */
    assert_true(b > a && b - a >= 20);
    assert_true(isnan(imp[0]) && isnan(imp[RI_WAVEBANDS_N - 1]));
    for (size_t j = a; j <= b; j++) {
        assert_near(imp[j], 7.0 + 10.0 * log10(T * V * n_l), 1e-6);
    }
    assert_int_equal(
        ri_impact_roughness(L, ri_band_range_all(), T, V, n_l / 2, imp2, &a2, &b2, NULL),
        RI_OK);
    assert_near(imp[a + 3] - imp2[a + 3], 10.0 * log10(2.0), 1e-9);
    L[3] = NAN;
    assert_int_equal(ri_impact_roughness(L, ri_band_range_all(), T, V, n_l, imp, &a, &b, NULL),
                     RI_ERR_INPUT);
}

/* ---------------------------------------------------------------- inputs */

static void bad_inputs(void **state)
{
    (void)state;
    ri_radiation_config c;
    ri_radiation_config_default(&c);
    ri_radiation_model *m = NULL;
    ri_error err;
    c.W = 0.0;
    assert_int_equal(ri_radiation_model_new(&c, &m, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "load"));
    assert_null(m);
    ri_radiation_config_default(&c);
    c.mode = (ri_radiation_mode)7;
    assert_int_equal(ri_radiation_model_new(&c, &m, &err), RI_ERR_INPUT);
    ri_radiation_config_default(&c);
    c.track.k_p = -1.0;
    assert_true(ri_radiation_model_new(&c, &m, &err) < 0);
    ri_radiation_config_default(&c);
    c.phys.rail_radius = NAN;
    assert_int_equal(ri_radiation_model_new(&c, &m, &err), RI_ERR_INPUT);
    assert_int_equal(ri_radiation_model_new(NULL, &m, &err), RI_ERR_NULL);

    m = model(RI_RADIATION_CNOSSOS, 1, 100e3);
    double L[RI_BANDS_N];
    paper_like_roughness(L);
    ri_radiation_result r;
    const ri_band_range bad = {5, 30};
    assert_int_equal(ri_radiation_predict(m, L, bad, &r, &err), RI_ERR_INPUT);
    L[4] = INFINITY;
    assert_int_equal(ri_radiation_predict(m, L, ri_band_range_all(), &r, &err), RI_ERR_INPUT);
    /* -inf (no energy in a band) is allowed and stays -inf */
    L[4] = -INFINITY;
    assert_int_equal(ri_radiation_predict(m, L, ri_band_range_all(), &r, &err), RI_OK);
    assert_true(isinf(r.L_total[4]) && r.L_total[4] < 0 && isfinite(r.LA_total));
    /* a sub-range: outside entries NaN, A-weighting over the sub-range only */
    const ri_band_range sub = {band(500), band(2000)};
    assert_int_equal(ri_radiation_predict(m, L, sub, &r, &err), RI_OK);
    assert_true(isnan(r.L_total[band(400)]) && isnan(r.L_total[band(2500)]));
    assert_int_equal(ri_radiation_predict(m, NULL, sub, &r, &err), RI_ERR_NULL);
    ri_radiation_model_free(&m);
    ri_radiation_model_free(&m);
    ri_radiation_model_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(radiation_ratio_limits),
        cmocka_unit_test(corrections_fig11),
        cmocka_unit_test(corrections_soft_contact_limit),
        cmocka_unit_test(cnossos_model_composition),
        cmocka_unit_test(decay_rate_table1),
        cmocka_unit_test(physics_vs_cnossos_track),
        cmocka_unit_test(physics_joint_is_c1c2),
        cmocka_unit_test(rolling_matches_cnossos_worked_case),
        cmocka_unit_test(rolling_30lgV),
        cmocka_unit_test(rolling_roughness_sum),
        cmocka_unit_test(rolling_low_speed_bands),
        cmocka_unit_test(impact_roughness_energy),
        cmocka_unit_test(bad_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
