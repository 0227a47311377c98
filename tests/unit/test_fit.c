/* Rational track model of eq. (5): partial fractions, stability, and the fit. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <complex.h>
#include <math.h>
#include <string.h>

#include "railimpact/track.h"
#include "ri_test_util.h"

/* H_r(s) = sum_k res_k / (s - p_k) at s on and off the imaginary axis. The
 * tolerance 1e-12 is ~1e4 eps: the sum of four terms of similar size, each with a
 * pole polished to full precision, loses at most a few digits near the resonances. */
static void assert_partial_fractions_match(const ri_rational *h)
{
    double complex p[4], res[4];
    ri_error err;
    assert_int_equal(ri_rational_modes(h, p, res, &err), RI_OK);
    for (int i_f = 0, n_f = ri_test_geom_n(1.0, 1e5, 1.13, 0); i_f < n_f; i_f++) {
        const double f = 1.0 * pow(1.13, i_f);
        for (int j = 0; j < 3; j++) {
            const double om = 2.0 * 3.141592653589793 * f;
            const double complex s = (j == 0)   ? I * om
                                     : (j == 1) ? -0.3 * om + I * om
                                                : 0.5 * om;
            double complex sum = 0.0;
            for (int k = 0; k < 4; k++) {
                sum += res[k] / (s - p[k]);
            }
            const double complex ref = ri_rational_eval(h, s);
            assert_true(cabs(sum - ref) <= 1e-12 * cabs(ref));
        }
    }
}

static void published_coefficients_are_stable(void **state)
{
    (void)state;
    ri_rational h;
    ri_rational_wu_thompson_2003(&h);
    double complex p[4], res[4];
    ri_error err;
    assert_int_equal(ri_rational_modes(&h, p, res, &err), RI_OK);
    for (int k = 0; k < 4; k++) {
        assert_true(creal(p[k]) < 0.0);
        /* each pole is a root of the denominator to rounding level */
        const double complex s = p[k];
        const double complex d = (((s + h.a[0]) * s + h.a[1]) * s + h.a[2]) * s + h.a[3];
        assert_true(cabs(d) < 1e-12 * h.a[3]);
    }
    assert_partial_fractions_match(&h);
}

/* Real poles and a well-separated mixture, built from known roots. */
static void partial_fractions_known_roots(void **state)
{
    (void)state;
    /* (s+1)(s+10)(s^2 + 2 s + 101): poles -1, -10, -1 +- 10i (sorted by |p|, Im > 0 first) */
    ri_rational h = {.a = {13.0, 133.0, 1131.0, 1010.0}, .b = {1.0, -2.0, 3.0, 4.0}};
    double complex p[4], res[4];
    assert_int_equal(ri_rational_modes(&h, p, res, NULL), RI_OK);
    const double complex want[4] = {-1.0, -10.0, -1.0 + 10.0 * I, -1.0 - 10.0 * I};
    for (int k = 0; k < 4; k++) {
        assert_true(cabs(p[k] - want[k]) < 1e-13 * cabs(want[k]));
    }
    assert_partial_fractions_match(&h);
}

static void unstable_repeated_nonfinite_rejected(void **state)
{
    (void)state;
    ri_error err;
    double complex p[4], res[4];
    /* (s-1)(s+2)(s+3)(s+4) = s^4 + 8 s^3 + 17 s^2 - 2 s - 24 */
    ri_rational u = {.a = {8.0, 17.0, -2.0, -24.0}, .b = {0, 0, 0, 1}};
    assert_int_equal(ri_rational_modes(&u, p, res, &err), RI_ERR_UNSTABLE);
    assert_non_null(strstr(err.msg, "left half-plane"));
    /* undamped pair: (s^2 + 1)(s + 1)(s + 2) */
    ri_rational m = {.a = {3.0, 3.0, 3.0, 2.0}, .b = {0, 0, 0, 1}};
    assert_int_equal(ri_rational_modes(&m, p, res, &err), RI_ERR_UNSTABLE);
    /* (s+1)^2 (s+2)^2 = s^4 + 6 s^3 + 13 s^2 + 12 s + 4 */
    ri_rational r = {.a = {6.0, 13.0, 12.0, 4.0}, .b = {0, 0, 0, 1}};
    assert_int_equal(ri_rational_modes(&r, p, res, &err), RI_ERR_INPUT);
    ri_rational n;
    ri_rational_wu_thompson_2003(&n);
    n.b[2] = NAN;
    assert_int_equal(ri_rational_modes(&n, p, res, &err), RI_ERR_INPUT);
    assert_int_equal(ri_rational_modes(NULL, p, res, &err), RI_ERR_NULL);
}

/* Issue requirement: for Table 1 our fit is at least as close to the full jointed
 * model (max |dB error| over 50–5000 Hz) as the published coefficients. Measured:
 * ours 9.48 dB, published 10.77 dB, both at 5000 Hz, in the dip of the cut-on of the
 * second Timoshenko wave (5.0 kHz); rms 1.32 dB vs 1.60 dB. Below the dip (50–4500 Hz)
 * ours 2.24 dB vs 2.70 dB. The fit's static value H_r(0) = b4/a4 is pinned to the
 * lossless static receptance (1.821e-8 m/N; published 1.834e-8). */
static void table1_fit_beats_published(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    ri_rational ours, pub;
    ri_fit_report r_fit, r_ours, r_pub;
    ri_error err;
    assert_int_equal(ri_rational_fit(&p, 50.0, 5000.0, &ours, &r_fit, &err), RI_OK);
    ri_rational_wu_thompson_2003(&pub);
    assert_int_equal(ri_rational_compare(&ours, &p, 50.0, 5000.0, &r_ours, &err), RI_OK);
    assert_int_equal(ri_rational_compare(&pub, &p, 50.0, 5000.0, &r_pub, &err), RI_OK);
    print_message(
        "Table 1, 50-5000 Hz: ours max %.2f dB at %.0f Hz, rms %.2f dB, phase %.1f deg;"
        " published max %.2f dB at %.0f Hz, rms %.2f dB, phase %.1f deg\n",
        r_ours.max_err_db, r_ours.f_max_err, r_ours.rms_err_db, r_ours.max_phase_err_deg,
        r_pub.max_err_db, r_pub.f_max_err, r_pub.rms_err_db, r_pub.max_phase_err_deg);
    assert_true(r_ours.max_err_db <= r_pub.max_err_db);
    assert_true(r_ours.rms_err_db <= r_pub.rms_err_db);
    /* the report of the fit is the comparison */
    assert_true(r_fit.max_err_db == r_ours.max_err_db && r_fit.f_lo == 50.0 &&
                r_fit.f_hi == 5000.0);
    assert_partial_fractions_match(&ours);
    const double a0 = ri_track_static_receptance(&p, RI_TRACK_JOINTED);
    assert_true(fabs(ours.b[3] / ours.a[3] / a0 - 1.0) < 1e-12);
    /* below the cut-on dip */
    assert_int_equal(ri_rational_compare(&ours, &p, 50.0, 4500.0, &r_ours, &err), RI_OK);
    assert_int_equal(ri_rational_compare(&pub, &p, 50.0, 4500.0, &r_pub, &err), RI_OK);
    assert_true(r_ours.max_err_db <= r_pub.max_err_db);
}

/* Other tracks: stable, and within stated errors. Measured max dB error over
 * 50–5000 Hz (at 5000 Hz, the cut-on dip) / rms / max over 50–4500 Hz:
 * stiff pad k_p 3e9: 9.27 / 1.13 / 2.25; soft pad k_p 1e8: 8.66 / 1.52 / 2.96;
 * heavy sleeper m_s 400: 9.50 / 1.36 / 2.34; soft ballast k_b 3e7: 9.46 / 1.39 / 2.56.
 * Bounds: 10 dB, 2 dB rms, 3.5 dB below the dip; H_r(0) = static receptance. */
static void other_tracks_fit(void **state)
{
    (void)state;
    ri_track_params v[4];
    for (int i = 0; i < 4; i++) {
        ri_track_params_table1(&v[i]);
    }
    v[0].k_p = 3e9;
    v[1].k_p = 1e8;
    v[2].m_s = 400.0;
    v[3].k_b = 3e7;
    for (int i = 0; i < 4; i++) {
        ri_rational h;
        ri_fit_report r, r2;
        ri_error err;
        assert_int_equal(ri_rational_fit(&v[i], 50.0, 5000.0, &h, &r, &err), RI_OK);
        assert_int_equal(ri_rational_compare(&h, &v[i], 50.0, 4500.0, &r2, &err), RI_OK);
        print_message("track %d: max %.2f dB at %.0f Hz, rms %.2f dB; 50-4500 Hz max %.2f dB\n",
                      i, r.max_err_db, r.f_max_err, r.rms_err_db, r2.max_err_db);
        double complex p[4], res[4];
        assert_int_equal(ri_rational_modes(&h, p, res, &err), RI_OK);
        assert_true(r.max_err_db < 10.0 && r.rms_err_db < 2.0 && r2.max_err_db < 3.5);
        const double a0 = ri_track_static_receptance(&v[i], RI_TRACK_JOINTED);
        assert_true(fabs(h.b[3] / h.a[3] / a0 - 1.0) < 1e-12);
    }
}

/* Any valid track: 40 tracks drawn log-uniformly (pad 5e7–5e9, ballast 1e7–1e9, sleeper
 * 50–1000 kg/m, loss factors over two decades, rail size x0.5–2) on three bands
 * (50–5000, 20–2000, 100–10000 Hz): every fit succeeds with stable poles and a finite
 * report. (A 300-track sweep gave max errors up to 17 dB, at the cut-on dip or where
 * the stiffest pads put the rail-on-pad resonance above a 4-pole model's reach.) */
static void random_tracks_fit_stably(void **state)
{
    (void)state;
    uint64_t x = 0x9e3779b97f4a7c15u;
    for (int t = 0; t < 40; t++) {
        double u[7];
        for (int k = 0; k < 7; k++) {
            x = x * 6364136223846793005u + 1442695040888963407u;
            u[k] = (double)(x >> 11) / 9007199254740992.0;
        }
        ri_track_params p;
        ri_track_params_table1(&p);
        p.k_p = 5e7 * pow(100.0, u[0]);
        p.k_b = 1e7 * pow(100.0, u[1]);
        p.m_s = 50.0 * pow(20.0, u[2]);
        p.eta_p = 0.01 * pow(100.0, u[3]);
        p.eta_b = 0.05 * pow(40.0, u[4]);
        p.eta_r = 0.001 * pow(50.0, u[5]);
        const double sc = 0.5 * pow(4.0, u[6]);
        p.A *= sc;
        p.I_area *= sc * sc;
        const double band[3][2] = {{50.0, 5000.0}, {20.0, 2000.0}, {100.0, 1e4}};
        ri_rational h;
        ri_fit_report r;
        ri_error err;
        assert_int_equal(ri_rational_fit(&p, band[t % 3][0], band[t % 3][1], &h, &r, &err),
                         RI_OK);
        double complex pl[4], res[4];
        assert_int_equal(ri_rational_modes(&h, pl, res, &err), RI_OK);
        assert_true(isfinite(r.max_err_db) && isfinite(r.rms_err_db));
    }
}

static void fit_and_compare_reject_bad_input(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    ri_rational h;
    ri_fit_report r;
    ri_error err;
    assert_int_equal(ri_rational_fit(&p, 500.0, 50.0, &h, &r, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "band"));
    assert_int_equal(ri_rational_fit(&p, 0.0, 50.0, &h, &r, &err), RI_ERR_INPUT);
    assert_int_equal(ri_rational_fit(NULL, 50.0, 5000.0, &h, &r, &err), RI_ERR_NULL);
    assert_int_equal(ri_rational_fit(&p, 50.0, 5000.0, NULL, &r, &err), RI_ERR_NULL);
    p.m_s = -3.0;
    assert_int_equal(ri_rational_fit(&p, 50.0, 5000.0, &h, NULL, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "m_s"));
    ri_track_params_table1(&p);
    ri_rational_wu_thompson_2003(&h);
    assert_int_equal(ri_rational_compare(&h, &p, 50.0, INFINITY, &r, &err), RI_ERR_INPUT);
    h.a[1] = NAN;
    assert_int_equal(ri_rational_compare(&h, &p, 50.0, 5000.0, &r, &err), RI_ERR_INPUT);
    /* a fit without a report still works */
    assert_int_equal(ri_rational_fit(&p, 50.0, 5000.0, &h, NULL, &err), RI_OK);
}

/* ri_rational_compare streams over the grid in blocks; its report must be the maximum / rms
 * over ri_rational_compare_curve's values (the header's promise: a plot of the curve and the
 * report never disagree) to rounding (the report takes |ratio|^2 and one angle, at the
 * widest phase, instead of |ratio| and an angle per frequency), at the same frequency, and
 * each full value exactly the single-point ri_track_receptance there. */
static void check_report_is_the_curves_summary(const ri_rational *h, const ri_track_params *p)
{
    static double f[RI_RATIONAL_COMPARE_N];
    static double complex H[RI_RATIONAL_COMPARE_N], Hf[RI_RATIONAL_COMPARE_N];
    ri_fit_report r;
    ri_error err;
    assert_int_equal(ri_rational_compare(h, p, 50.0, 5000.0, &r, &err), RI_OK);
    assert_int_equal(ri_rational_compare_curve(h, p, 50.0, 5000.0, f, H, Hf, &err), RI_OK);
    double max_db = 0.0, f_max = f[0], max_ph = 0.0, sum2 = 0.0;
    for (size_t i = 0; i < RI_RATIONAL_COMPARE_N; i++) {
        double complex a;
        assert_int_equal(ri_track_receptance(p, RI_TRACK_JOINTED, f[i], &a, &err), RI_OK);
        assert_true(a == H[i]);
        const double complex ratio = Hf[i] / H[i];
        const double db = 20.0 * log10(cabs(ratio));
        sum2 += db * db;
        if (fabs(db) > max_db) {
            max_db = fabs(db);
            f_max = f[i];
        }
        max_ph = fmax(max_ph, fabs(carg(ratio)) * 180.0 / 3.14159265358979323846);
    }
    assert_true(f[0] == 50.0 && f[RI_RATIONAL_COMPARE_N - 1] == 5000.0);
    assert_true(r.f_lo == 50.0 && r.f_hi == 5000.0);
    const double rel = 1e-13;
    assert_true(fabs(r.max_err_db - max_db) <= rel * max_db && r.f_max_err == f_max);
    assert_true(fabs(r.max_phase_err_deg - max_ph) <= rel * max_ph);
    assert_true(fabs(r.rms_err_db - sqrt(sum2 / RI_RATIONAL_COMPARE_N)) <= rel * r.rms_err_db);
}

/* The published model (phase errors up to 44 degrees), the same with the numerator's sign
 * flipped (phase errors beyond 90 degrees), and the Table 1 fit (smaller errors). */
static void compare_report_is_the_curves_summary(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    ri_rational h, fit;
    ri_rational_wu_thompson_2003(&h);
    check_report_is_the_curves_summary(&h, &p);
    for (int k = 0; k < 4; k++) {
        h.b[k] = -h.b[k];
    }
    check_report_is_the_curves_summary(&h, &p);
    ri_fit_report r;
    assert_int_equal(ri_rational_fit(&p, 50.0, 5000.0, &fit, &r, NULL), RI_OK);
    check_report_is_the_curves_summary(&fit, &p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(published_coefficients_are_stable),
        cmocka_unit_test(partial_fractions_known_roots),
        cmocka_unit_test(unstable_repeated_nonfinite_rejected),
        cmocka_unit_test(table1_fit_beats_published),
        cmocka_unit_test(other_tracks_fit),
        cmocka_unit_test(random_tracks_fit_stably),
        cmocka_unit_test(fit_and_compare_reject_bad_input),
        cmocka_unit_test(compare_report_is_the_curves_summary),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
