/* Pass-by levels (railimpact/passby.h): the line source against its closed form by hand,
 * the joint's increment against the energy formula, the F time weighting of an impulse and
 * of a long train, the CNOSSOS-EU vertical directivity. docs/passby.md. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdlib.h>

#include "railimpact/passby.h"
#include "railimpact/spectrum.h"

#define PI 3.14159265358979323846
#define RHO_C (1.21 * 343.0)

static size_t band_1k(void)
{
    size_t i = 0;
    assert_int_equal(ri_band_index(1000.0, &i, NULL), RI_OK);
    return i;
}

/* Sources: only the 1 kHz band (A-weight 0 dB), rolling W_axle = 100 dB re 1e-12 W, joint
 * energy per axle L_E (or none). */
static ri_passby_sources sources(double L_E)
{
    ri_passby_sources s;
    const size_t i = band_1k();
    s.bands.lo = s.bands.hi = i;
    for (size_t k = 0; k < RI_BANDS_N; k++) {
        s.L_W_roll_axle[k] = NAN;
        s.L_E_joint_axle[k] = NAN;
    }
    s.L_W_roll_axle[i] = 100.0;
    s.L_E_joint_axle[i] = L_E;
    return s;
}

/* A train of n axles every `spacing` m (the first at spacing/2). */
static double *axles(size_t n, double spacing)
{
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    for (size_t k = 0; k < n; k++) {
        x[k] = spacing * ((double)k + 0.5);
    }
    return x;
}

/* Antiderivative of the line integral G(x) (passby.h) by hand:
 * int atan(x/d) dx = x atan(x/d) - (d/2) ln(x^2 + d^2), int x d/(x^2+d^2) dx = (d/2) ln(..). */
static double G_antiderivative(double x, double d)
{
    const double l = log(x * x + d * d);
    return (0.505 * (x * atan(x / d) - 0.5 * d * l + 0.5 * PI * x) + 0.495 * 0.5 * d * l) / d;
}

/* L_Aeq,Tp of the line source alone, by hand: p^2(t) = rho c W' / (4 pi) [G(Vt) - G(Vt - L)],
 * integrated over [0, L/V]: (1/V)[H(L) - 2 H(0) + H(-L)]. */
static double laeq_by_hand(double W_axle, size_t n, double L, double V, double d)
{
    const double K = RHO_C * W_axle * ((double)n / L) / (4.0 * PI);
    const double E =
        K / V *
        (G_antiderivative(L, d) - 2.0 * G_antiderivative(0.0, d) + G_antiderivative(-L, d));
    return 10.0 * log10(E / (L / V) / 4e-10);
}

static ri_passby_config config(double V, double D, double L, const double *x, size_t n)
{
    ri_passby_config c;
    ri_passby_config_default(&c);
    c.V = V;
    c.distance = D;
    c.height = c.source_height; /* psi = 0: no vertical directivity, slant distance D */
    c.length = L;
    c.axle_x = x;
    c.n_axles = n;
    c.rho_c = RHO_C;
    return c;
}

/* Without a joint, L_Aeq,Tp equals the line-source formula by hand within 0.01 dB (for a
 * 50 m and a 400 m train at 7.5 and 30 m); a long train tends to the infinite line
 * 10 lg(rho c W' 0.505 pi / (4 pi d) / p0^2) and its L_AFmax to the same steady level (0.1 dB).
 */
static void rolling_equals_line_formula(void **state)
{
    (void)state;
    const ri_passby_sources s = sources(NAN);
    const double Ls[] = {50.0, 400.0}, Ds[] = {7.5, 30.0};
    for (int a = 0; a < 2; a++) {
        for (int b = 0; b < 2; b++) {
            const size_t n = (size_t)(Ls[a] / 2.5);
            double *x = axles(n, 2.5);
            const ri_passby_config c = config(30.0, Ds[b], Ls[a], x, n);
            ri_passby_result r;
            assert_int_equal(ri_passby(&c, &s, &r, NULL), RI_OK);
            const double hand = laeq_by_hand(1e-2, n, Ls[a], 30.0, Ds[b]);
            print_message("L %g m, D %g m: L_Aeq,Tp %.3f, by hand %.3f, L_AFmax %.3f dB(A)\n",
                          Ls[a], Ds[b], r.LAeq_Tp_rolling, hand, r.LAFmax_rolling);
            assert_true(fabs(r.LAeq_Tp_rolling - hand) < 0.01);
            assert_true(r.LAeq_Tp == r.LAeq_Tp_rolling); /* no joint energy */
            free(x);
        }
    }
    const double L = 4000.0, D = 7.5;
    const size_t n = 1600;
    double *x = axles(n, 2.5);
    const ri_passby_config c = config(50.0, D, L, x, n);
    ri_passby_result r;
    assert_int_equal(ri_passby(&c, &s, &r, NULL), RI_OK);
    const double steady =
        10.0 * log10(RHO_C * 1e-2 * (double)n / L * 0.505 * PI / (4.0 * PI * D) / 4e-10);
    assert_true(fabs(r.LAeq_Tp_rolling - steady) < 0.1);
    assert_true(fabs(r.LAFmax_rolling - steady) < 0.1);
    free(x);
}

/* The joint's increment Delta = L_Aeq,Tp - L_Aeq,Tp(without) = 10 lg(1 + n E_p / E_roll),
 * E_p = rho c E / (4 pi d^2) per axle, E_roll the line source's energy over T_p: equal to the
 * formula within 0.01 dB, and it falls with the train length (fixed axle spacing: the
 * shorter train's rolling energy inside T_p is smaller per axle) and with distance (point
 * source 1/d^2 against line source ~1/d). */
static void joint_increment_formula(void **state)
{
    (void)state;
    const double L_E = 95.0, V = 30.0;
    const ri_passby_sources s = sources(L_E);
    const double Ls[] = {25.0, 100.0, 400.0}, Ds[] = {7.5, 15.0, 30.0};
    double prev_L = INFINITY;
    for (int a = 0; a < 3; a++) {
        double prev_D = INFINITY;
        for (int b = 0; b < 3; b++) {
            const size_t n = (size_t)(Ls[a] / 2.5);
            double *x = axles(n, 2.5);
            const ri_passby_config c = config(V, Ds[b], Ls[a], x, n);
            ri_passby_result r;
            assert_int_equal(ri_passby(&c, &s, &r, NULL), RI_OK);
            const double E_roll =
                (Ls[a] / V) * 4e-10 * pow(10.0, laeq_by_hand(1e-2, n, Ls[a], V, Ds[b]) / 10.0);
            const double E_p =
                RHO_C * 1e-12 * pow(10.0, L_E / 10.0) / (4.0 * PI * Ds[b] * Ds[b]);
            const double formula = 10.0 * log10(1.0 + (double)n * E_p / E_roll);
            const double inc = r.LAeq_Tp - r.LAeq_Tp_rolling;
            print_message("L %g m, D %g m: increment %.3f dB, formula %.3f; L_AFmax %+.2f dB\n",
                          Ls[a], Ds[b], inc, formula, r.LAFmax - r.LAFmax_rolling);
            assert_true(fabs(inc - formula) < 0.01);
            assert_true(inc < prev_D);
            prev_D = inc;
            if (b == 0) {
                assert_true(inc < prev_L);
                prev_L = inc;
            }
            assert_true(r.LAFmax >= r.LAFmax_rolling);
            free(x);
        }
    }
}

/* One impulse alone (no rolling): the F-weighted maximum is E_p / tau, i.e.
 * L_AFmax = 10 lg(E_p / (0.125 s) / p0^2) within 0.01 dB; and L_Aeq,Tp = 10 lg(E_p / T_p). */
static void single_impulse_f_weighting(void **state)
{
    (void)state;
    ri_passby_sources s = sources(100.0);
    s.L_W_roll_axle[band_1k()] = -INFINITY;
    const double x[1] = {10.0};
    const ri_passby_config c = config(20.0, 7.5, 20.0, x, 1);
    ri_passby_result r;
    assert_int_equal(ri_passby(&c, &s, &r, NULL), RI_OK);
    const double E_p = RHO_C * 1e-12 * 1e10 / (4.0 * PI * 7.5 * 7.5);
    assert_true(fabs(r.LAFmax - 10.0 * log10(E_p / 0.125 / 4e-10)) < 0.01);
    assert_true(fabs(r.LAeq_Tp - 10.0 * log10(E_p / 1.0 / 4e-10)) < 1e-9);
    assert_true(isinf(r.LAeq_Tp_rolling) && r.LAeq_Tp_rolling < 0.0);
}

/* CNOSSOS-EU vertical directivity of source A: 0 for psi <= 0; at 30 deg and 1 kHz
 * (40/3)(2/3 sin 60 - sin 30) lg(1600/200) = (40/3)(0.57735 - 0.5)(0.90309) = 0.9313 dB. Bad
 * input is refused. */
static void directivity_and_inputs(void **state)
{
    (void)state;
    assert_true(ri_passby_vertical_directivity(-0.1, 1000.0) == 0.0);
    assert_true(fabs(ri_passby_vertical_directivity(PI / 6.0, 1000.0) - 0.9313) < 1e-4);
    const ri_passby_sources s = sources(90.0);
    const double x[1] = {30.0};
    ri_passby_config c = config(20.0, 7.5, 20.0, x, 1);
    ri_passby_result r;
    assert_int_equal(ri_passby(&c, &s, &r, NULL), RI_ERR_INPUT); /* axle outside */
    c.length = 40.0;
    c.V = 0.0;
    assert_int_equal(ri_passby(&c, &s, &r, NULL), RI_ERR_INPUT);
    assert_int_equal(ri_passby(NULL, &s, &r, NULL), RI_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rolling_equals_line_formula),
        cmocka_unit_test(joint_increment_formula),
        cmocka_unit_test(single_impulse_f_weighting),
        cmocka_unit_test(directivity_and_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
