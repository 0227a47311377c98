/* Wheel model (eq. 6) and Hertz contact (eq. 7): analytic identities. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <complex.h>
#include <math.h>
#include <string.h>

#include "railimpact/wheel.h"
#include "ri_test_util.h"

/* eq. (6) is a free mass in series with the spring-damper: -1/(M w^2) + 1/(K + i w c). */
static void wheel_receptance_is_mass_plus_spring(void **state)
{
    (void)state;
    ri_wheel w;
    ri_wheel_table1(&w);
    for (int i_f = 0, n_f = ri_test_geom_n(10.0, 1e4, 1.7, 0); i_f < n_f; i_f++) {
        const double f = 10.0 * pow(1.7, i_f);
        const double om = 2.0 * 3.141592653589793 * f;
        const double complex h = ri_wheel_receptance(&w, om);
        const double complex ref = -1.0 / (w.M * om * om) + 1.0 / (w.K + I * om * w.c);
        assert_true(cabs(h - ref) <= 1e-12 * cabs(ref));
    }
}

/* Low frequency: mass line -1/(M w^2); the spring-damper adds K^-1 at most. */
static void wheel_low_frequency_is_mass_line(void **state)
{
    (void)state;
    ri_wheel w;
    ri_wheel_table1(&w);
    const double om = 2.0 * 3.141592653589793 * 1.0;
    const double complex h = ri_wheel_receptance(&w, om);
    assert_true(fabs(creal(h) * w.M * om * om + 1.0) < 1e-5);
}

static void hertz_linearisation(void **state)
{
    (void)state;
    ri_wheel w;
    ri_wheel_table1(&w);
    const double W = 1e5;
    const double d0 = ri_hertz_deflection(&w, W);
    assert_true(fabs(w.C_H * pow(d0, 1.5) - W) < 1e-9 * W);
    const double e = 1e-6 * d0;
    const double kfd = (w.C_H * pow(d0 + e, 1.5) - w.C_H * pow(d0 - e, 1.5)) / (2.0 * e);
    assert_true(fabs(kfd - ri_hertz_stiffness(&w, W)) < 1e-6 * kfd);
}

static void wheel_check_names_quantity(void **state)
{
    (void)state;
    ri_wheel w;
    ri_wheel_table1(&w);
    assert_int_equal(ri_wheel_check(&w, NULL), RI_OK);
    w.c = -1.0;
    ri_error err;
    assert_int_equal(ri_wheel_check(&w, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "damping"));
    w.c = NAN;
    assert_int_equal(ri_wheel_check(&w, &err), RI_ERR_INPUT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(wheel_receptance_is_mass_plus_spring),
        cmocka_unit_test(wheel_low_frequency_is_mass_line),
        cmocka_unit_test(hertz_linearisation),
        cmocka_unit_test(wheel_check_names_quantity),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
