/* Track model of Appendix A: parameters and receptances. */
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

#define PI 3.14159265358979323846

static double complex receptance(const ri_track_params *p, ri_track_kind kind, double f)
{
    double complex a = NAN;
    ri_error err;
    const int rc = ri_track_receptance(p, kind, f, &a, &err);
    if (rc != RI_OK) {
        fail_msg("receptance at %g Hz: %s", f, err.msg);
    }
    assert_true(isfinite(creal(a)) && isfinite(cimag(a)));
    return a;
}

/* Euler–Bernoulli beam on elastic foundation k, beta = (k / (4 EI))^(1/4). */
static double eb_beta(const ri_track_params *p, double k)
{
    return pow(k / (4.0 * p->E * p->I_area), 0.25);
}

static double static_foundation(const ri_track_params *p)
{
    return p->k_p * p->k_b / (p->k_p + p->k_b);
}

static void table1_passes_check(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    assert_int_equal(ri_track_params_check(&p, NULL), RI_OK);
    assert_true(p.E == 2.1e11 && p.G == 0.77e11 && p.k_p == 5.83e8 && p.k_b == 8.33e7);
}

static void check_names_the_quantity(void **state)
{
    (void)state;
    ri_track_params p;
    ri_error err;
    ri_track_params_table1(&p);
    p.k_b = -1.0;
    assert_int_equal(ri_track_params_check(&p, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "k_b"));
    ri_track_params_table1(&p);
    p.I_area = NAN;
    assert_int_equal(ri_track_params_check(&p, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "moment of inertia"));
    ri_track_params_table1(&p);
    p.kappa = 1.5;
    assert_int_equal(ri_track_params_check(&p, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "kappa"));
    ri_track_params_table1(&p);
    p.eta_p = 0.0;
    assert_int_equal(ri_track_params_check(&p, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "eta_p"));
    assert_int_equal(ri_track_params_check(NULL, &err), RI_ERR_NULL);
}

/* (a) G -> 1e6 G removes shear flexibility: the static receptances become those of
 * the Euler–Bernoulli beam on elastic foundation. Semi-infinite free end: 2 beta/k,
 * times the 1/2 of eq. (A17) = beta/k; infinite beam: beta/(2k). The shear
 * correction is O(k/(G A kappa beta^2)) ~ 2e-2 for Table 1, hence ~2e-8 at 1e6 G:
 * tolerance 1e-6. */
static void static_euler_bernoulli_limit(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    p.G *= 1e6;
    const double k = static_foundation(&p), beta = eb_beta(&p, k);
    const double aj = ri_track_static_receptance(&p, RI_TRACK_JOINTED);
    const double ai = ri_track_static_receptance(&p, RI_TRACK_INFINITE);
    assert_true(fabs(aj / (beta / k) - 1.0) < 1e-6);
    assert_true(fabs(ai / (beta / (2.0 * k)) - 1.0) < 1e-6);
    /* (e) the jointed track is twice as compliant as the infinite one statically */
    assert_true(fabs(aj / ai - 2.0) < 2e-6);
    /* with Table 1's G the Timoshenko beam is softer than Euler–Bernoulli, by a few % */
    ri_track_params_table1(&p);
    const double aj1 = ri_track_static_receptance(&p, RI_TRACK_JOINTED);
    assert_true(aj1 > beta / k && aj1 < 1.05 * beta / k);
}

/* (a) At 0.1 Hz with loss factors made negligible (1e-9), the dynamic receptance
 * tends to the static one: the inertia terms are rho A w^2 / k ~ 3e-7 and
 * m_s w^2 / k_b ~ 1.3e-6 of the stiffness, so tolerance 1e-5. */
static void dynamic_tends_to_static(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    p.eta_r = p.eta_p = p.eta_b = 1e-9;
    for (int kind = RI_TRACK_JOINTED; kind <= RI_TRACK_INFINITE; kind++) {
        const double complex a = receptance(&p, (ri_track_kind)kind, 0.1);
        const double a0 = ri_track_static_receptance(&p, (ri_track_kind)kind);
        assert_true(cabs(a - a0) < 1e-5 * a0);
    }
    /* and with the real loss factors the static model is the eta -> 0 limit: the
     * lossy receptance is smaller in magnitude (|k_f| grows with eta_b) */
    ri_track_params_table1(&p);
    assert_true(cabs(receptance(&p, RI_TRACK_JOINTED, 0.1)) <
                ri_track_static_receptance(&p, RI_TRACK_JOINTED));
}

/* (b) Passivity with e^{+i w t}: the power input -w |F|^2 Im(alpha) / 2 >= 0, so
 * Im(alpha) <= 0; checked for Table 1 and softer/stiffer variants. */
static void passivity(void **state)
{
    (void)state;
    ri_track_params v[4];
    for (int i = 0; i < 4; i++) {
        ri_track_params_table1(&v[i]);
    }
    v[1].k_p = 3e9;
    v[2].k_p = 1e8;
    v[3].m_s = 400.0;
    v[3].k_b = 4e7;
    for (int i = 0; i < 4; i++) {
        for (int kind = RI_TRACK_JOINTED; kind <= RI_TRACK_INFINITE; kind++) {
            for (int i_f = 0, n_f = ri_test_geom_n(10.0, 1e4, 1.02, 1); i_f < n_f; i_f++) {
                const double f = 10.0 * pow(1.02, i_f);
                assert_true(cimag(receptance(&v[i], (ri_track_kind)kind, f)) < 0.0);
            }
        }
    }
}

/* (c) Section 4 / Fig. 6: for Table 1's jointed track a trough of |alpha| "at about
 * 240 Hz" and a peak "at about 550 Hz". On a 4000-point log grid over 150–1000 Hz
 * (step 0.05 %) there is exactly one local minimum and one local maximum; we find
 * them at 260.0 Hz and 549.9 Hz. Bands: 200–290 Hz and 470–640 Hz (the figure is
 * read by eye, so +-20 % / +-15 %). */
static void trough_and_peak_of_table1(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    const int n = 4000;
    const double f_lo = 150.0, f_hi = 1000.0;
    double prev2 = 0, prev1 = 0, f_prev1 = 0, f_min = 0, f_max = 0;
    int n_min = 0, n_max = 0;
    for (int i = 0; i < n; i++) {
        const double f = f_lo * pow(f_hi / f_lo, (double)i / (n - 1));
        const double m = cabs(receptance(&p, RI_TRACK_JOINTED, f));
        if (i >= 2 && prev1 < prev2 && prev1 < m) {
            n_min++;
            f_min = f_prev1;
        }
        if (i >= 2 && prev1 > prev2 && prev1 > m) {
            n_max++;
            f_max = f_prev1;
        }
        prev2 = prev1;
        prev1 = m;
        f_prev1 = f;
    }
    assert_int_equal(n_min, 1);
    assert_int_equal(n_max, 1);
    assert_true(f_min > 200.0 && f_min < 290.0);
    assert_true(f_max > 470.0 && f_max < 640.0);
    assert_true(f_min < f_max);
}

/* Largest relative change between neighbours on an n-point grid over [f0, f1]. */
static double max_adjacent_change(const ri_track_params *p, ri_track_kind kind, double f0,
                                  double f1, int n)
{
    double complex prev = receptance(p, kind, f0);
    double worst = 0.0;
    for (int i = 1; i < n; i++) {
        const double complex a = receptance(p, kind, f0 + (f1 - f0) * i / (n - 1));
        worst = fmax(worst, cabs(a - prev) / cabs(prev));
        prev = a;
    }
    return worst;
}

/* (d) Continuity through the cut-on f_c = sqrt(G A kappa / (rho I)) / (2 pi) = 5.0 kHz
 * where one wavenumber passes through 0: on 4.5–5.5 kHz every value is finite and
 * the largest neighbour-to-neighbour change shrinks in proportion to the step (a
 * jump would not shrink): step / 4 gives 1/4 of the change, within 3.2–4.8. The
 * change itself stays below 1 % per 0.5 Hz. Also finite exactly at f_c. */
static void continuous_through_cut_on(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    const double f_c = sqrt(p.G * p.A * p.kappa / (p.rho * p.I_area)) / (2.0 * PI);
    assert_true(f_c > 4.9e3 && f_c < 5.1e3);
    for (int kind = RI_TRACK_JOINTED; kind <= RI_TRACK_INFINITE; kind++) {
        const double c1 = max_adjacent_change(&p, (ri_track_kind)kind, 4.5e3, 5.5e3, 2001);
        const double c4 = max_adjacent_change(&p, (ri_track_kind)kind, 4.5e3, 5.5e3, 8001);
        assert_true(c1 < 1e-2);
        assert_true(c1 / c4 > 3.2 && c1 / c4 < 4.8);
        (void)receptance(&p, (ri_track_kind)kind, f_c);
    }
    /* Nearly undamped (eta_r = 1e-9), exactly at f_c the cut-on wave is a uniform
     * rotation (s = 0, U = 0) that satisfies phi'(0) = 0 and takes the whole shear
     * force, so u(0) of the free end vanishes: a zero, not a singularity. The
     * closed forms (A13)–(A16) are 0/0 there; the null-vector form must stay finite
     * and give |alpha(f_c)| << |alpha(0.999 f_c)| (measured ratio 5e-4). */
    p.eta_r = 1e-9;
    const double a_c = cabs(receptance(&p, RI_TRACK_JOINTED, f_c));
    assert_true(a_c < 1e-2 * cabs(receptance(&p, RI_TRACK_JOINTED, 0.999 * f_c)));
}

/* (e) Jointed vs infinite: at low frequency the joint's free end doubles the
 * compliance (EB: beta/k vs beta/(2k)); with Timoshenko shear and Table 1 the ratio
 * stays within 1.6–2.0 from 10 Hz to 1 kHz. */
static void jointed_softer_at_low_frequency(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    for (int i_f = 0, n_f = ri_test_geom_n(10.0, 1e3, 1.05, 1); i_f < n_f; i_f++) {
        const double f = 10.0 * pow(1.05, i_f);
        const double r = cabs(receptance(&p, RI_TRACK_JOINTED, f)) /
                         cabs(receptance(&p, RI_TRACK_INFINITE, f));
        assert_true(r > 1.6 && r < 2.0);
    }
}

/* (e) High-frequency asymptote: the foundation and the rotary wave drop out and the
 * point receptance tends to that of the shear wave, alpha -> 1 / (2 i w sqrt(G* A
 * kappa rho A)) (one free end loaded by F, halved by (A17), equals the infinite beam
 * whose two sides each carry F/2). The relative error is O(w^-2): doubling f from
 * 40 kHz to 1.28 MHz divides it by 4 (3.6–4.4), and it is < 1e-3 above 80 kHz. */
static void high_frequency_shear_asymptote(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    const double complex GAk = p.G * (1.0 + I * p.eta_r) * p.A * p.kappa;
    for (int kind = RI_TRACK_JOINTED; kind <= RI_TRACK_INFINITE; kind++) {
        double prev = 0.0;
        for (int i_f = 0, n_f = ri_test_geom_n(4e4, 1.3e6, 2.0, 1); i_f < n_f; i_f++) {
            const double f = 4e4 * pow(2.0, i_f);
            const double w = 2.0 * PI * f;
            const double complex ref = 1.0 / (2.0 * I * w * csqrt(GAk * p.rho * p.A));
            const double e = cabs(receptance(&p, (ri_track_kind)kind, f) / ref - 1.0);
            if (prev > 0.0) {
                assert_true(prev / e > 3.6 && prev / e < 4.4);
            }
            if (f > 8e4) {
                assert_true(e < 1e-3);
            }
            prev = e;
        }
    }
}

/* ri_track_wavenumbers: each s is a root of det(A8) (the quadratic in s^2 residual is
 * rounding-level against its largest term), Re s < 0, least attenuated first; and at
 * high frequency the two waves become the shear wave s = -i w sqrt(rho A / (G* A kappa))
 * and the rotary wave s = -i w sqrt(rho / E*) (relative error O(w^-2) from the
 * foundation and the coupling). */
static void wavenumbers_are_bounded_roots(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    for (int i_f = 0, n_f = ri_test_geom_n(10.0, 2e4, 1.3, 0); i_f < n_f; i_f++) {
        const double f = 10.0 * pow(1.3, i_f);
        double complex s[2];
        assert_int_equal(ri_track_wavenumbers(&p, f, s, NULL), RI_OK);
        const double w = 2.0 * PI * f;
        const double complex EI = p.E * (1.0 + I * p.eta_r) * p.I_area;
        const double complex GAk = p.G * (1.0 + I * p.eta_r) * p.A * p.kappa;
        const double complex kp = p.k_p * (1.0 + I * p.eta_p), kb = p.k_b * (1.0 + I * p.eta_b);
        const double complex kf = kp * (kb - p.m_s * w * w) / (kp + kb - p.m_s * w * w);
        const double complex P = kf - p.rho * p.A * w * w, Q = GAk - p.rho * p.I_area * w * w;
        for (int j = 0; j < 2; j++) {
            const double complex x = s[j] * s[j];
            const double complex t2 = GAk * EI * x * x,
                                 t1 = (GAk * p.rho * p.I_area * w * w - P * EI) * x;
            const double scale = cabs(t2) + cabs(t1) + cabs(P * Q);
            assert_true(cabs(t2 + t1 + P * Q) < 1e-12 * scale);
            assert_true(creal(s[j]) < 0.0);
        }
        assert_true(fabs(creal(s[0])) <= fabs(creal(s[1])));
    }
    double complex s[2];
    const double w = 2.0 * PI * 1e5;
    assert_int_equal(ri_track_wavenumbers(&p, 1e5, s, NULL), RI_OK);
    const double complex GAk = p.G * (1.0 + I * p.eta_r) * p.A * p.kappa;
    const double complex ks = -I * w * csqrt(p.rho * p.A / GAk);
    const double complex kr = -I * w * csqrt(p.rho / (p.E * (1.0 + I * p.eta_r)));
    /* the rotary wave has the smaller |s|, so for equal loss it is the less attenuated;
     * measured at 100 kHz: 1.5e-3 (rotary) and 2e-4 (shear), shrinking 4x per octave */
    assert_true(cabs(s[0] / kr - 1.0) < 5e-3);
    assert_true(cabs(s[1] / ks - 1.0) < 1e-3);
    assert_int_equal(ri_track_wavenumbers(&p, -1.0, s, NULL), RI_ERR_INPUT);
    assert_int_equal(ri_track_wavenumbers(&p, 100.0, NULL, NULL), RI_ERR_NULL);
}

static void bad_arguments_rejected(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    double complex a;
    ri_error err;
    assert_int_equal(ri_track_receptance(&p, RI_TRACK_JOINTED, 0.0, &a, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "frequency"));
    assert_int_equal(ri_track_receptance(&p, RI_TRACK_JOINTED, NAN, &a, &err), RI_ERR_INPUT);
    assert_int_equal(ri_track_receptance(&p, (ri_track_kind)7, 100.0, &a, &err), RI_ERR_INPUT);
    assert_int_equal(ri_track_receptance(&p, RI_TRACK_JOINTED, 100.0, NULL, &err), RI_ERR_NULL);
    p.rho = 0.0;
    assert_int_equal(ri_track_receptance(&p, RI_TRACK_JOINTED, 100.0, &a, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "rho"));
    assert_true(isnan(ri_track_static_receptance(&p, RI_TRACK_JOINTED)));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(table1_passes_check),
        cmocka_unit_test(check_names_the_quantity),
        cmocka_unit_test(static_euler_bernoulli_limit),
        cmocka_unit_test(dynamic_tends_to_static),
        cmocka_unit_test(passivity),
        cmocka_unit_test(trough_and_peak_of_table1),
        cmocka_unit_test(continuous_through_cut_on),
        cmocka_unit_test(jointed_softer_at_low_frequency),
        cmocka_unit_test(high_frequency_shear_asymptote),
        cmocka_unit_test(wavenumbers_are_bounded_roots),
        cmocka_unit_test(bad_arguments_rejected),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
