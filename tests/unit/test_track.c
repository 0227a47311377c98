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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(table1_passes_check),
        cmocka_unit_test(check_names_the_quantity),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
