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
#include <pthread.h>
#include <string.h>

#include "radiation_impl.h"
#include "railimpact/joint.h"
#include "railimpact/radiation.h"
#include "railimpact/sim.h"
#include "railimpact/spectrum.h"
#include "ri_test_util.h"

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
    for (int i_ka = 0, n_ka = ri_test_geom_n(0.002, 0.05, 2.0, 0); i_ka < n_ka; i_ka++) {
        const double ka = 0.002 * pow(2.0, i_ka);
        const double s = ri_rad_sigma_cylinder(ka);
        assert_true(fabs(s / (0.5 * PI * ka * ka * ka) - 1.0) < 0.01);
        const double p = ri_rad_sigma_piston(ka);
        assert_true(fabs(p / (0.5 * ka * ka) - 1.0) < 0.01);
    }
    for (int i_ka = 0, n_ka = ri_test_geom_n(30.0, 300.0, 1.7, 0); i_ka < n_ka; i_ka++) {
        const double ka = 30.0 * pow(1.7, i_ka);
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

/* Track component of the two models for Table 1, continuous track (the track G-3a
 * describes) and the same roughness. They share the receptances but not the radiation:
 * CNOSSOS G-3a (mono-block, medium pads, measured / TWINS-derived average track) against
 * rail cylinder + sleeper piston (docs/radiation.md; the generated table in
 * docs/figures/tables.md). Measured differences physics - CNOSSOS: band-wise -7.2 ... +6.0
 * dB over 100-2000 Hz (sleeper region 160-250 Hz high, pad stop band 400-500 Hz low);
 * A-weighted track power -0.4 dB (-30 lg f roughness) and +0.4 dB (rolling roughness,
 * 100 km/h). Tolerances: 8 dB band-wise, 2 dB A-weighted. */
static void physics_vs_cnossos_track(void **state)
{
    (void)state;
    ri_radiation_model *mc = model(RI_RADIATION_CNOSSOS, 0, 100e3);
    ri_radiation_model *mp = model(RI_RADIATION_PHYSICS, 0, 100e3);
    double L[RI_BANDS_N];
    paper_like_roughness(L);
    ri_radiation_result c, p;
    assert_int_equal(ri_radiation_predict(mc, L, ri_band_range_all(), &c, NULL), RI_OK);
    assert_int_equal(ri_radiation_predict(mp, L, ri_band_range_all(), &p, NULL), RI_OK);
    for (size_t i = band(100); i <= band(2000); i++) {
        assert_true(fabs(p.L_track[i] - c.L_track[i]) < 8.0);
    }
    print_message("physics - CNOSSOS track, -30 lg f roughness: %+.2f dB(A)\n",
                  p.LA_track - c.LA_track);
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
    print_message("physics - CNOSSOS track, rolling 100 km/h: %+.2f dB(A)\n",
                  p.LA_track - c.LA_track);
    assert_true(fabs(p.LA_track - c.LA_track) < 2.0);
    ri_radiation_model_free(&mc);
    ri_radiation_model_free(&mp);
}

/* The pinned joint in the physics model is the semi-infinite rail end: its contact
 * velocity is the infinite one times C1 C2 at every frequency (eqs 10, 11), and its field
 * along the rail is shorter (the free end's near-field wave), so the band powers differ by
 * C1 C2 plus 10 lg of the ratio of the two-wave radiating lengths, up to the within-band
 * variation of the factors (tolerance 0.5 dB, measured 0.15 dB); for the rail also the
 * 2.5-D ratio of each field, equal above 800 Hz (k a > 1), lower for the joint below. The
 * joint's length is shorter than the continuous track's in every band. */
static void physics_joint_is_c1c2(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_PHYSICS, 1, 100e3);
    const ri_radiation_info in = info_of(m);
    double worst = 0.0;
    for (size_t i = band(100); i <= band(2000); i++) {
        const double len = 10.0 * log10(in.rad_length_semi[i] / in.rad_length_inf[i]);
        assert_true(len < 0.0);
        const double dr = in.LH_rail_semi[i] - in.LH_rail_inf[i] - in.C1C2_db[i] - len;
        const double ds = in.LH_sleeper_semi[i] - in.LH_sleeper_inf[i] - in.C1C2_db[i] - len;
        /* the rail's 2.5-D ratio: equal where k a >= 1 (sigma ~ 1), lower for the joint's
         * field below (measured -1.9 dB at 100 Hz) */
        if (ri_band_nominal(i) >= 800.0) {
            worst = fmax(worst, fabs(dr));
        } else {
            assert_true(dr < 0.5 && dr > -3.0);
        }
        worst = fmax(worst, fabs(ds));
    }
    print_message("joint vs C1C2 x length ratio: worst %.3f dB\n", worst);
    assert_true(worst < 0.5);
    ri_radiation_model_free(&m);
}

/* |u(x)|^2 integrated along one rail end by composite Simpson on [0, X] with X where the
 * least attenuated wave has decayed by 400 dB, from the wave amplitudes of ri_track_waves. */
static double wave_energy_quadrature(const double complex s[2], const double complex a[2])
{
    const double beta = fmin(fabs(creal(s[0])), fabs(creal(s[1])));
    const double X = 46.0 / beta;
    const size_t n = 200000;
    const double h = X / (double)n;
    double sum = 0.0;
    for (size_t i = 0; i <= n; i++) {
        const double x = h * (double)i;
        const double complex u = a[0] * cexp(s[0] * x) + a[1] * cexp(s[1] * x);
        const double w = (i == 0 || i == n) ? 1.0 : ((i % 2) ? 4.0 : 2.0);
        sum += w * creal(u * conj(u));
    }
    return 2.0 * sum * h / 3.0; /* both sides */
}

/* The closed-form two-wave integral of |u(x)|^2 (both waves and their cross term) against
 * numerical quadrature of the same field, for the jointed and the continuous track over
 * 50 Hz - 10 kHz: within 0.01 dB (measured < 1e-6 dB). And the sum of the amplitudes is the
 * point receptance. */
static void two_wave_integral_vs_quadrature(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    double worst = 0.0;
    for (int kind = 0; kind < 2; kind++) {
        for (double f = 50.0; f <= 10000.0; f *= 1.5) {
            double complex s[2], a[2], alpha;
            assert_int_equal(ri_track_waves(&p, (ri_track_kind)kind, f, s, a, NULL), RI_OK);
            assert_int_equal(ri_track_receptance(&p, (ri_track_kind)kind, f, &alpha, NULL),
                             RI_OK);
            assert_true(cabs(a[0] + a[1] - alpha) <= 1e-12 * cabs(alpha));
            const double e = ri_rad_wave_energy(s, a), q = wave_energy_quadrature(s, a);
            worst = fmax(worst, fabs(10.0 * log10(e / q)));
        }
    }
    print_message("two-wave integral vs quadrature: worst %.2e dB\n", worst);
    assert_true(worst < 0.01);
}

/* The 2.5-D rail radiation ratio against a brute-force quadrature (200000 points in
 * kappa over [0, k]) of the same wavenumber integral, for the Table 1 fields from 50 Hz to
 * 10 kHz (within 0.01 dB, measured < 0.002 dB); and its limits: a field whose spectrum lies
 * well inside |kappa| < k radiates with the 2-D ratio sigma_1(ka) (within 1 %), a field
 * entirely subsonic (peak far above k, narrow) radiates almost nothing (< 1e-3 of it). */
static void sigma_rail_25d(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    const double c0 = 343.0, a_r = 0.08;
    double worst = 0.0;
    for (double f = 50.0; f <= 10000.0; f *= 1.5) {
        double complex s[2], a[2];
        assert_int_equal(ri_track_waves(&p, RI_TRACK_INFINITE, f, s, a, NULL), RI_OK);
        const double k = 2.0 * PI * f / c0;
        const double complex *fields[1] = {a};
        double sig = 0.0;
        assert_int_equal(ri_rad_sigma_rail(s, fields, 1, k, a_r, &sig), RI_OK);
        const size_t n = 200000;
        const double h = k / (double)n;
        double num = 0.0;
        for (size_t i = 0; i < n; i++) {
            const double kap = h * ((double)i + 0.5), kr = sqrt(k * k - kap * kap);
            double complex V = 0.0;
            for (int j = 0; j < 2; j++) {
                V += a[j] * (-2.0 * s[j]) / (s[j] * s[j] + kap * kap);
            }
            num += h * creal(V * conj(V)) * ri_rad_sigma_cylinder(kr * a_r) * k / kr;
        }
        const double ref = (num / PI) / ri_rad_wave_energy(s, a);
        worst = fmax(worst, fabs(10.0 * log10(sig / ref)));
    }
    print_message("2.5-D sigma vs brute force: worst %.2e dB\n", worst);
    assert_true(worst < 0.01);

    const double k = 40.0;
    const double complex s_in[2] = {-0.05 - 1.0 * I, -0.07 - 0.5 * I};
    const double complex a_in[2] = {1.0, 0.3};
    const double complex *f_in[1] = {a_in};
    double sig = 0.0;
    assert_int_equal(ri_rad_sigma_rail(s_in, f_in, 1, k, a_r, &sig), RI_OK);
    assert_true(fabs(sig / ri_rad_sigma_cylinder(k * a_r) - 1.0) < 0.01);
    const double complex s_sub[2] = {-0.05 - 200.0 * I, -0.07 - 300.0 * I};
    const double complex *f_sub[1] = {a_in};
    assert_int_equal(ri_rad_sigma_rail(s_sub, f_sub, 1, k, a_r, &sig), RI_OK);
    assert_true(sig < 1e-3 * ri_rad_sigma_cylinder(k * a_r));
    assert_int_equal(ri_rad_sigma_rail(s_in, f_in, 3, k, a_r, &sig), RI_ERR_INPUT);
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
        for (int i_kmh = 0, n_kmh = ri_test_grid_n(50.0, 200.0, 10.0, 1); i_kmh < n_kmh;
             i_kmh++, n++) {
            const double kmh = 50.0 + 10.0 * i_kmh;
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

/* ---------------------------------------------------------------- section 5, whole chain */

/* The joints of Figs 13 and 16: 7 mm gap, dip 5 or 10 mm over 0.5 m each side, height
 * difference h (> 0 step-up), 100 kN (and 50 kN for Fig. 15); speeds 50 ... 200 km/h.
 * Chain: trajectory -> time-domain interaction (sim.h) -> force spectrum and equivalent
 * roughness (spectrum.h, eq. 9) -> radiation (CNOSSOS model, pinned-joint corrections).
 * Levels are re-referred to the paper's 0.125 s window: L_0.125 = L_T + 10 lg(T / 0.125)
 * (same energy; the spectrum module lengthens T when the record is longer). */
#define N_SPEEDS 4
static const double speeds_kmh[N_SPEEDS] = {50.0, 80.0, 125.0, 200.0};
enum { J5_0, J5_UP1, J5_UP2, J5_DN1, J10_0, J10_UP1, J10_UP2, J10_DN1, J5_UP1_50KN, N_JOINTS };
static const struct {
    double d, h, W;
    const char *name;
} joints[N_JOINTS] = {
    {0.005, 0.0, 100e3, "5 mm dip, h = 0"},
    {0.005, 0.001, 100e3, "5 mm dip, 1 mm up"},
    {0.005, 0.002, 100e3, "5 mm dip, 2 mm up"},
    {0.005, -0.001, 100e3, "5 mm dip, 1 mm down"},
    {0.010, 0.0, 100e3, "10 mm dip, h = 0"},
    {0.010, 0.001, 100e3, "10 mm dip, 1 mm up"},
    {0.010, 0.002, 100e3, "10 mm dip, 2 mm up"},
    {0.010, -0.001, 100e3, "10 mm dip, 1 mm down"},
    {0.005, 0.001, 50e3, "5 mm dip, 1 mm up, 50 kN"},
};

struct sweep {
    double LA[N_JOINTS][N_SPEEDS]; /* dB(A) per wheel, 0.125 s */
    double rolling[N_SPEEDS];      /* dB(A) per wheel, cast iron + rail E, 100 kN */
    double L_R[RI_BANDS_N], T;     /* Fig. 7 joint (10 mm, 1 mm up) at 80 km/h */
};

static int chain_case(size_t jn, double kmh, ri_sim *sim, ri_spectrum *sp, struct sweep *sw,
                      double *LA)
{
    ri_joint j = {0};
    j.type = RI_JOINT_DIPPED;
    j.w = 0.007;
    j.h = joints[jn].h;
    j.d = joints[jn].d;
    j.L = 0.5;
    const double W = joints[jn].W;
    ri_error err;
    ri_trajectory *traj = NULL;
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = kmh / 3.6;
    c.W = W;
    c.sample_rate = RI_SPECTRUM_FS_DEFAULT;
    ri_sim_result r = {0};
    int rc = ri_trajectory_new(&j, c.wheel.r, &traj, &err);
    if (rc >= 0) {
        rc = ri_sim_run(sim, &c, traj, &r, &err);
    }
    ri_trajectory_free(&traj);
    if (rc < 0) {
        print_error("%s at %g km/h: %s\n", joints[jn].name, kmh, err.msg);
        return rc;
    }
    const ri_force_record rec = {r.f, r.n, r.dt, r.t0, W};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.t_start = r.t0;
    const ri_eq9_model eq9 = {&c.wheel, &c.track, W};
    ri_spectrum_result s;
    rc = ri_spectrum_compute(sp, &rec, &o, &eq9, &s, &err);
    ri_sim_result_free(&r);
    ri_radiation_model *m = NULL;
    ri_radiation_config rcfg;
    ri_radiation_config_default(&rcfg);
    rcfg.W = W;
    if (rc >= 0) {
        rc = ri_radiation_model_new(&rcfg, &m, &err);
    }
    ri_radiation_result res;
    if (rc >= 0) {
        rc = ri_radiation_predict(m, s.L_R, ri_band_range_all(), &res, &err);
    }
    ri_radiation_model_free(&m);
    if (rc < 0) {
        print_error("%s at %g km/h: %s\n", joints[jn].name, kmh, err.msg);
        return rc;
    }
    *LA = res.LA_total + 10.0 * log10(s.T / 0.125);
    if (jn == J10_UP1 && kmh == 80.0) {
        memcpy(sw->L_R, s.L_R, sizeof sw->L_R);
        sw->T = s.T;
    }
    return RI_OK;
}

static int sweep_setup(void **state)
{
    static struct sweep sw;
    ri_sim *sim = NULL;
    ri_spectrum *sp = NULL;
    int rc = ri_sim_new(&sim, NULL);
    if (rc >= 0) {
        rc = ri_spectrum_new(&sp, NULL);
    }
    for (size_t jn = 0; jn < N_JOINTS && rc >= 0; jn++) {
        for (size_t k = 0; k < N_SPEEDS && rc >= 0; k++) {
            rc = chain_case(jn, speeds_kmh[k], sim, sp, &sw, &sw.LA[jn][k]);
        }
    }
    ri_sim_free(&sim);
    ri_spectrum_free(&sp);
    ri_radiation_model *m = NULL;
    ri_radiation_config c;
    ri_radiation_config_default(&c);
    if (rc >= 0) {
        rc = ri_radiation_model_new(&c, &m, NULL);
    }
    for (size_t k = 0; k < N_SPEEDS && rc >= 0; k++) {
        ri_rolling_config q;
        ri_rolling_config_default(&q, speeds_kmh[k] / 3.6);
        ri_radiation_result r;
        rc = ri_rolling_noise(m, &q, &r, NULL);
        sw.rolling[k] = r.LA_total;
    }
    ri_radiation_model_free(&m);
    if (rc < 0) {
        return -1;
    }
    print_message("L_WA per wheel (0.125 s), km/h:        50     80    125    200\n");
    for (size_t jn = 0; jn < N_JOINTS; jn++) {
        print_message("  %-26s %6.1f %6.1f %6.1f %6.1f\n", joints[jn].name, sw.LA[jn][0],
                      sw.LA[jn][1], sw.LA[jn][2], sw.LA[jn][3]);
    }
    print_message("  %-26s %6.1f %6.1f %6.1f %6.1f\n", "rolling (cast iron, E)", sw.rolling[0],
                  sw.rolling[1], sw.rolling[2], sw.rolling[3]);
    *state = &sw;
    return 0;
}

static double slope_lgV(const double *L)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (size_t k = 0; k < N_SPEEDS; k++) {
        const double x = log10(speeds_kmh[k]);
        sx += x;
        sy += L[k];
        sxx += x * x;
        sxy += x * L[k];
    }
    return (N_SPEEDS * sxy - sx * sy) / (N_SPEEDS * sxx - sx * sx);
}

/* "For the lightly dipped rail (5 mm dip) with a step-up joint, the predicted noise level
 * steadily increases at a rate of approximately 20 lg V"; "the rate of increase for a
 * step-down joint is not as high". Measured 18.6 (1 mm up), 20.6 (2 mm up), 12.5 (1 mm
 * down) lg V. Tolerance: 15 ... 25 for step-up; step-down at least 3 lg V lower. */
static void single_joint_20lgV(void **state)
{
    const struct sweep *sw = *state;
    const double up1 = slope_lgV(sw->LA[J5_UP1]), up2 = slope_lgV(sw->LA[J5_UP2]);
    const double dn1 = slope_lgV(sw->LA[J5_DN1]);
    print_message("slopes: 1 mm up %.1f, 2 mm up %.1f, 1 mm down %.1f lg V\n", up1, up2, dn1);
    assert_true(up1 > 15.0 && up1 < 25.0);
    assert_true(up2 > 15.0 && up2 < 25.0);
    assert_true(dn1 < up1 - 3.0);
}

/* "for the lightly dipped rail, the noise radiation increases significantly by up to 8 dB
 * when the step-up size increases from 0 to 2 mm, whereas for the more deeply dipped rail
 * (10 mm) it remains almost unchanged when the step-up size increases from 0 to 1 mm, and
 * increases only by at most 3 dB between 1 mm to 2 mm"; "the results for the 10 mm dip are
 * similar for both step-up and step-down joints". Tolerances: 5 mm: 0 -> 2 mm between 5 and
 * 10 dB (measured 8.2 ... 8.7); 10 mm: |0 -> 1 mm| < 1 dB, 1 -> 2 mm <= 3.5 dB, |up - down|
 * < 1.5 dB. */
static void step_height_effects(void **state)
{
    const struct sweep *sw = *state;
    for (size_t k = 0; k < N_SPEEDS; k++) {
        const double d5 = sw->LA[J5_UP2][k] - sw->LA[J5_0][k];
        assert_true(d5 > 5.0 && d5 < 10.0);
        assert_true(fabs(sw->LA[J10_UP1][k] - sw->LA[J10_0][k]) < 1.0);
        const double d10 = sw->LA[J10_UP2][k] - sw->LA[J10_UP1][k];
        assert_true(d10 > -0.5 && d10 <= 3.5);
        assert_true(fabs(sw->LA[J10_UP1][k] - sw->LA[J10_DN1][k]) < 1.5);
    }
    /* "the increase of the noise radiation versus speed is very limited after about
     * 100 km/h for the more deeply dipped rail": 125 -> 200 km/h adds less than half of
     * the 50 -> 125 km/h rise (same lg V span within 2 %) */
    const double *L = sw->LA[J10_UP1];
    assert_true(L[3] - L[2] < 0.5 * (L[2] - L[0]));
}

/* "the equivalent noise from the dipped rail joints considered is found to be 0 - 10 dB
 * higher than that from rolling noise" (18 m between joints), and it "increases at a rate
 * of 30 lg V". Tolerance: -1 ... 11 dB for all eight 100 kN joints at all speeds; slope of
 * the 5 mm / 1 mm step-up equivalent level 25 ... 35 lg V. */
static void equivalent_level_vs_rolling(void **state)
{
    const struct sweep *sw = *state;
    double Leq[N_SPEEDS];
    double lo = INFINITY, hi = -INFINITY;
    for (size_t jn = 0; jn < J5_UP1_50KN; jn++) {
        for (size_t k = 0; k < N_SPEEDS; k++) {
            const double V = speeds_kmh[k] / 3.6;
            const double e = ri_level_eq_joints(sw->LA[jn][k], 0.125, V, 18.0) - sw->rolling[k];
            lo = fmin(lo, e);
            hi = fmax(hi, e);
            if (jn == J5_UP1) {
                Leq[k] = sw->LA[jn][k] + 10.0 * log10(0.125 * V / 18.0);
            }
        }
    }
    const double s = slope_lgV(Leq);
    print_message("equivalent level - rolling noise: %.1f ... %.1f dB; L_eq slope %.1f lg V\n",
                  lo, hi, s);
    assert_true(lo > -1.0 && hi < 11.0);
    assert_true(s > 25.0 && s < 35.0);
}

/* Fig. 15: "the noise level can be seen to increase slightly at the speeds up to 120 km/h
 * as the wheel load is reduced, and to reduce at high speeds ... by about 5 dB for the
 * lightly dipped rail joint". 50 kN - 100 kN: 0 ... +3 dB at 50 and 80 km/h, -3 ... -8 dB at
 * 200 km/h (measured +0.8, +1.0, -5.2). */
static void wheel_load_effect(void **state)
{
    const struct sweep *sw = *state;
    for (size_t k = 0; k < 2; k++) {
        const double d = sw->LA[J5_UP1_50KN][k] - sw->LA[J5_UP1][k];
        assert_true(d > 0.0 && d < 3.0);
    }
    const double d200 = sw->LA[J5_UP1_50KN][3] - sw->LA[J5_UP1][3];
    assert_true(d200 < -3.0 && d200 > -8.0);
}

/* The Fig. 7 joint as a CNOSSOS impact roughness (80 km/h, n_l = 0.01 1/m) beside G-4:
 * the deep dip gives more long-wavelength roughness than the directive's average joint; in
 * 10 ... 80 mm (the bands that drive 300 Hz - 2 kHz at 80 km/h) they agree within 6 dB. */
static void impact_roughness_vs_g4(void **state)
{
    const struct sweep *sw = *state;
    double imp[RI_WAVEBANDS_N];
    size_t a, b;
    assert_int_equal(ri_impact_roughness(sw->L_R, ri_band_range_all(), sw->T, 80.0 / 3.6, 0.01,
                                         imp, &a, &b, NULL),
                     RI_OK);
    const double *g4 = ri_cnossos_column(RI_CNOSSOS_G4, 0, NULL);
    for (size_t j = a; j <= b; j++) {
        const double lam = ri_waveband_nominal(j);
        print_message("  impact roughness %6.1f mm: ours %6.1f dB, G-4 %6.1f dB\n", lam * 1e3,
                      imp[j], g4[j]);
        if (lam >= 0.0099 && lam <= 0.081) {
            assert_true(fabs(imp[j] - g4[j]) < 6.0);
        }
    }
}

/* ---------------------------------------------------------------- re-entrancy */

/* One model shared read-only by four threads: every thread's results equal the serial
 * ones bit for bit (no hidden mutable state). */
struct worker {
    const ri_radiation_model *m;
    double LA[8];
    int rc;
};

static void *worker_run(void *arg)
{
    struct worker *w = arg;
    double L[RI_BANDS_N];
    paper_like_roughness(L);
    w->rc = RI_OK;
    for (int k = 0; k < 8 && w->rc == RI_OK; k++) {
        ri_radiation_result r;
        ri_rolling_config q;
        ri_rolling_config_default(&q, (50.0 + 20.0 * k) / 3.6);
        w->rc = (k % 2) ? ri_rolling_noise(w->m, &q, &r, NULL)
                        : ri_radiation_predict(w->m, L, ri_band_range_all(), &r, NULL);
        w->LA[k] = r.LA_total;
    }
    return NULL;
}

static void shared_model_threads(void **state)
{
    (void)state;
    ri_radiation_model *m = model(RI_RADIATION_PHYSICS, 1, 100e3);
    struct worker serial = {m, {0}, 0}, w[4];
    worker_run(&serial);
    assert_int_equal(serial.rc, RI_OK);
    pthread_t th[4];
    for (int t = 0; t < 4; t++) {
        w[t] = (struct worker){m, {0}, -1};
        assert_int_equal(pthread_create(&th[t], NULL, worker_run, &w[t]), 0);
    }
    for (int t = 0; t < 4; t++) {
        assert_int_equal(pthread_join(th[t], NULL), 0);
        assert_int_equal(w[t].rc, RI_OK);
        assert_memory_equal(w[t].LA, serial.LA, sizeof serial.LA);
    }
    ri_radiation_model_free(&m);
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
        cmocka_unit_test(two_wave_integral_vs_quadrature),
        cmocka_unit_test(sigma_rail_25d),
        cmocka_unit_test(rolling_matches_cnossos_worked_case),
        cmocka_unit_test(rolling_30lgV),
        cmocka_unit_test(rolling_roughness_sum),
        cmocka_unit_test(rolling_low_speed_bands),
        cmocka_unit_test(impact_roughness_energy),
        cmocka_unit_test(bad_inputs),
        cmocka_unit_test(shared_model_threads),
    };
    const struct CMUnitTest chain[] = {
        cmocka_unit_test(single_joint_20lgV),          cmocka_unit_test(step_height_effects),
        cmocka_unit_test(equivalent_level_vs_rolling), cmocka_unit_test(wheel_load_effect),
        cmocka_unit_test(impact_roughness_vs_g4),
    };
    const int failed = cmocka_run_group_tests(tests, NULL, NULL);
    return failed + cmocka_run_group_tests(chain, sweep_setup, NULL);
}
