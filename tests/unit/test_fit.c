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

/* H_r(s) = sum_k res_k / (s - p_k) at s on and off the imaginary axis. The
 * tolerance 1e-12 is ~1e4 eps: the sum of four terms of similar size, each with a
 * pole polished to full precision, loses at most a few digits near the resonances. */
static void assert_partial_fractions_match(const ri_rational *h)
{
    double complex p[4], res[4];
    ri_error err;
    assert_int_equal(ri_rational_modes(h, p, res, &err), RI_OK);
    for (double f = 1.0; f < 1e5; f *= 1.13) {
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(published_coefficients_are_stable),
        cmocka_unit_test(partial_fractions_known_roots),
        cmocka_unit_test(unstable_repeated_nonfinite_rejected),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
