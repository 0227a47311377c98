/* test_inventory_g10.c — the reals of the inventory's CSV tables (ri_inv_format_g10, issue 8:
 * printf took a third of the table writing) are exactly the text of printf's "%.10g": on
 * random bit patterns (every exponent), on the ranges the tables hold (levels in dB, forces
 * in kN, shares in %, both signs), and on edge values (zero, ties, powers of ten and their
 * neighbours, the exponent form's thresholds, subnormals, extremes, non-finite). */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "../../api/src/inventory_internal.h"
#include "ri_test_util.h"

static int check(double x)
{
    char want[64], got[32];
    snprintf(want, sizeof want, "%.10g", x);
    const size_t n = ri_inv_format_g10(x, got);
    if (n != strlen(got) || strcmp(got, want) != 0) {
        print_error("%.17g: got \"%s\", printf \"%s\"\n", x, got, want);
        return 1;
    }
    return 0;
}

static uint64_t rng = 0x2545F4914F6CDD1DULL;
static uint64_t next_u64(void)
{
    return ri_test_xorshift64(&rng);
}

static void random_doubles(void **state)
{
    (void)state;
    int bad = 0;
    for (int i = 0; i < 200000 && bad < 10; i++) {
        const uint64_t u = next_u64();
        double x;
        memcpy(&x, &u, sizeof x);
        bad += check(x);
        /* table ranges: 1e-7 ... 1e3, both signs, and rounded values (1 to 4 decimals) */
        const double y = ((double)(next_u64() >> 11) / 9007199254740992.0 - 0.5) *
                         pow(10.0, (double)(int)(next_u64() % 11) - 7.0);
        bad += check(y);
        const double dec = pow(10.0, (double)(int)(next_u64() % 4) + 1.0);
        bad += check(round(y * 1e4 * dec) / dec);
    }
    assert_int_equal(bad, 0);
}

static void edge_values(void **state)
{
    (void)state;
    const double v[] = {0.0,           -0.0,
                        DBL_MIN,       DBL_MIN / 4.0,
                        DBL_TRUE_MIN,  DBL_MAX,
                        -DBL_MAX,      1.0,
                        -1.0,          0.1,
                        0.5,           1e-5,
                        1e-4,          9.9999999995e-5,
                        1e9,           1e10,
                        9999999999.5,  99999999995.0,
                        12345678905.0, 1e22,
                        1e23,          1e-300,
                        100.0,         -99.0,
                        1234567890.5,  2.5e-7,
                        -200.0,        NAN,
                        INFINITY,      -INFINITY};
    int bad = 0;
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        bad += check(v[i]);
        bad += check(nextafter(v[i], INFINITY));
        bad += check(nextafter(v[i], -INFINITY));
    }
    for (int e = -320; e <= 308; e++) { /* powers of ten, their neighbours, both signs */
        const double p = pow(10.0, e);
        bad += check(p) + check(-p) + check(nextafter(p, 0.0)) + check(nextafter(p, 1e300));
    }
    assert_int_equal(bad, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_doubles),
        cmocka_unit_test(edge_values),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
