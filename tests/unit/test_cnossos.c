/* CNOSSOS-EU Appendix G tables (Directive (EU) 2015/996 as amended by 2021/1226) and the
 * choice of their columns from the Table 1 parameters.
 *
 * Spot values are those printed in the directive (quoted in the comments); the grids are
 * checked against the band definitions of spectrum.h, and the contact filter against the
 * physics it encodes (a larger contact patch filters more). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "cnossos_tables.h" /* private: the grids the generator checked */
#include "railimpact/radiation.h"
#include "railimpact/spectrum.h"
#include "railimpact/track.h"

/* cmocka's assert_float_equal compares in single precision: compare doubles here. */
#define assert_near(a, b, tol) near_((a), (b), (tol), #a, __LINE__)
static void near_(double a, double b, double tol, const char *what, int line)
{
    if (!(fabs(a - b) <= tol)) {
        fail_msg("line %d: %s = %.12g, expected %.12g (tolerance %g)", line, what, a, b, tol);
    }
}

/* Index of the band whose nominal label nominal(i), i < n, is label; fails the test if
 * there is none (what: "band %g Hz" or the like). */
static size_t band_of(double (*nominal)(size_t), size_t n, double label, const char *what)
{
    for (size_t i = 0; i < n; i++) {
        if (fabs(nominal(i) - label) < 1e-6 * label) {
            return i;
        }
    }
    fail_msg("no %s %g", what, label);
    return 0;
}

/* Band index of a nominal frequency label (Hz) or wavelength label (m). */
static size_t fband(double f_nominal)
{
    return band_of(ri_band_nominal, RI_BANDS_N, f_nominal, "band (Hz)");
}

static size_t lband(double lambda_nominal_m)
{
    return band_of(ri_waveband_nominal, RI_WAVEBANDS_N, lambda_nominal_m,
                   "wavelength band (m)");
}

static double value(ri_cnossos_table t, int col, size_t k)
{
    size_t n = 0;
    const double *v = ri_cnossos_column(t, col, &n);
    assert_non_null(v);
    assert_true(k < n);
    return v[k];
}

/* Values printed in the directive (0.1 dB resolution). */
static void spot_values_of_the_directive(void **state)
{
    (void)state;
    /* G-3a (2021/1226), mono-block sleepers, medium pads, 1000 Hz: 104.4 dB */
    assert_near(value(RI_CNOSSOS_G3A, RI_CNOSSOS_TRACK_MONO_MEDIUM, fband(1000)), 104.4, 1e-9);
    /* G-3b, wheel diameter 920 mm, no measure: 2000 Hz 109.6 dB, 1000 Hz 94.9 dB */
    assert_near(value(RI_CNOSSOS_G3B, RI_CNOSSOS_WHEEL_D920, fband(2000)), 109.6, 1e-9);
    assert_near(value(RI_CNOSSOS_G3B, RI_CNOSSOS_WHEEL_D920, fband(1000)), 94.9, 1e-9);
    /* G-4 (2021/1226): 100 mm 10 dB, 10 mm -19 dB */
    assert_near(value(RI_CNOSSOS_G4, 0, lband(0.100)), 10.0, 1e-9);
    assert_near(value(RI_CNOSSOS_G4, 0, lband(0.010)), -19.0, 1e-9);
    /* G-2 (2021/1226), wheel load 50 kN, diameter 920 mm, 10 mm: -17.7 dB */
    assert_near(value(RI_CNOSSOS_G2, RI_CNOSSOS_A3_50KN_920MM, lband(0.010)), -17.7, 1e-9);
    /* G-1b (2021/1226), class E, 10 mm: -8.0 dB */
    assert_near(value(RI_CNOSSOS_G1B, RI_CNOSSOS_RAIL_E, lband(0.010)), -8.0, 1e-9);
    /* G-1a cast iron, 50 mm: 11.1 dB (printed maximum of the tread-braked spectrum) */
    assert_near(value(RI_CNOSSOS_G1A, RI_CNOSSOS_WHEEL_CAST_IRON, lband(0.050)), 11.1, 1e-9);
}

/* Every table has the grid of its kind and finite values; G-1a's bands above its printed
 * 1000 mm repeat the 1000 mm value. */
static void grids_and_extension(void **state)
{
    (void)state;
    for (int t = 0; t < RI_CNOSSOS_TABLE_COUNT; t++) {
        const int nc = ri_cnossos_column_count((ri_cnossos_table)t);
        assert_true(nc >= 1);
        assert_non_null(ri_cnossos_table_name((ri_cnossos_table)t));
        for (int c = 0; c < nc; c++) {
            size_t n = 0;
            const double *v = ri_cnossos_column((ri_cnossos_table)t, c, &n);
            assert_non_null(v);
            const int freq = (t == RI_CNOSSOS_G3A || t == RI_CNOSSOS_G3B);
            assert_int_equal(n, freq ? RI_BANDS_N : RI_WAVEBANDS_N);
            for (size_t k = 0; k < n; k++) {
                assert_true(isfinite(v[k]));
            }
        }
    }
    for (int c = 0; c < RI_CNOSSOS_WHEEL_ROUGH_COUNT; c++) {
        const double v1000 = value(RI_CNOSSOS_G1A, c, lband(1.0));
        assert_near(value(RI_CNOSSOS_G1A, c, lband(2.0)), v1000, 0.0);
        assert_near(value(RI_CNOSSOS_G1A, c, lband(1.25)), v1000, 0.0);
    }
    /* the generator's grids are the band definitions of spectrum.h, in the same order */
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_near(ri_cn_f_nominal[i], ri_band_nominal(i), 1e-9);
    }
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        assert_near(ri_cn_lambda_nominal_mm[j], 1e3 * ri_waveband_nominal(j), 1e-9);
    }
    assert_null(ri_cnossos_column(RI_CNOSSOS_G3A, RI_CNOSSOS_TRACK_COUNT, NULL));
    assert_null(ri_cnossos_column(RI_CNOSSOS_TABLE_COUNT, 0, NULL));
    assert_null(ri_cnossos_column(RI_CNOSSOS_G3B, -1, NULL));
}

/* The contact filter is 0 dB at long wavelengths, never positive, non-increasing as the
 * wavelength shortens, and for the 920 mm wheel filters more under a larger load (larger
 * contact patch). */
static void contact_filter_is_a_low_pass_growing_with_load(void **state)
{
    (void)state;
    for (int c = 0; c < RI_CNOSSOS_CONTACT_COUNT; c++) {
        const double *a = ri_cnossos_column(RI_CNOSSOS_G2, c, NULL);
        assert_near(a[0], 0.0, 0.0);
        for (size_t j = 1; j < RI_WAVEBANDS_N; j++) {
            assert_true(a[j] <= 0.0);
            assert_true(a[j] <= a[j - 1]);
        }
    }
    const double *a25 = ri_cnossos_column(RI_CNOSSOS_G2, RI_CNOSSOS_A3_25KN_920MM, NULL);
    const double *a50 = ri_cnossos_column(RI_CNOSSOS_G2, RI_CNOSSOS_A3_50KN_920MM, NULL);
    const double *a100 = ri_cnossos_column(RI_CNOSSOS_G2, RI_CNOSSOS_A3_100KN_920MM, NULL);
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        assert_true(a50[j] <= a25[j]);
        assert_true(a100[j] <= a50[j]);
    }
}

/* Table 1: k_p = 5.83e8 N/m^2 per unit length x 0.6 m = 350 MN/m: medium pad, mono-block;
 * r = 0.46 m -> 920 mm; 100 kN on 920 mm -> the 100 kN / 920 mm filter. */
static void columns_from_table1(void **state)
{
    (void)state;
    ri_track_params p;
    ri_track_params_table1(&p);
    const double s = ri_cnossos_pad_stiffness(&p, RI_SLEEPER_SPACING_DEFAULT);
    assert_near(s, 3.498e8, 1e4);
    assert_int_equal(ri_cnossos_pad_class_of(s), RI_CNOSSOS_PAD_MEDIUM);
    assert_int_equal(ri_cnossos_track_select(RI_CNOSSOS_SLEEPER_MONO_BLOCK, s),
                     RI_CNOSSOS_TRACK_MONO_MEDIUM);
    assert_int_equal(ri_cnossos_track_select(RI_CNOSSOS_SLEEPER_BI_BLOCK, 900e6),
                     RI_CNOSSOS_TRACK_BI_HARD);
    assert_int_equal(ri_cnossos_track_select(RI_CNOSSOS_SLEEPER_MONO_BLOCK, 200e6),
                     RI_CNOSSOS_TRACK_MONO_SOFT);
    assert_int_equal(ri_cnossos_track_select(RI_CNOSSOS_SLEEPER_WOODEN, s),
                     RI_CNOSSOS_TRACK_WOODEN);
    assert_true(isnan(ri_cnossos_pad_stiffness(&p, -1.0)));

    assert_int_equal(ri_cnossos_wheel_diam_nearest(2 * 0.46), RI_CNOSSOS_WHEEL_D920);
    assert_int_equal(ri_cnossos_wheel_diam_nearest(0.70), RI_CNOSSOS_WHEEL_D680);
    assert_int_equal(ri_cnossos_wheel_diam_nearest(1.10), RI_CNOSSOS_WHEEL_D1200);
    assert_near(ri_cnossos_wheel_diam_value(RI_CNOSSOS_WHEEL_D840), 0.84, 0.0);

    assert_int_equal(ri_cnossos_contact_nearest(100e3, 0.92), RI_CNOSSOS_A3_100KN_920MM);
    assert_int_equal(ri_cnossos_contact_nearest(50e3, 0.92), RI_CNOSSOS_A3_50KN_920MM);
    assert_int_equal(ri_cnossos_contact_nearest(60e3, 0.70), RI_CNOSSOS_A3_50KN_680MM);
    assert_int_equal(ri_cnossos_contact_nearest(30e3, 0.90), RI_CNOSSOS_A3_25KN_920MM);
}

static void names_round_trip(void **state)
{
    (void)state;
    for (int t = 0; t < RI_CNOSSOS_TABLE_COUNT; t++) {
        for (int c = 0; c < ri_cnossos_column_count((ri_cnossos_table)t); c++) {
            const char *nm = ri_cnossos_column_name((ri_cnossos_table)t, c);
            assert_non_null(nm);
            int back = -1;
            assert_int_equal(ri_cnossos_column_find((ri_cnossos_table)t, nm, &back, NULL),
                             RI_OK);
            assert_int_equal(back, c);
        }
    }
    assert_string_equal(ri_cnossos_column_name(RI_CNOSSOS_G3A, RI_CNOSSOS_TRACK_MONO_MEDIUM),
                        "mono_block_medium_pad");
    ri_error err;
    int col;
    assert_int_equal(ri_cnossos_column_find(RI_CNOSSOS_G3B, "wheel_D999mm", &col, &err),
                     RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "wheel_D920mm_no_measure"));
    assert_int_equal(ri_cnossos_column_find(RI_CNOSSOS_G3B, NULL, &col, &err), RI_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(spot_values_of_the_directive),
        cmocka_unit_test(grids_and_extension),
        cmocka_unit_test(contact_filter_is_a_low_pass_growing_with_load),
        cmocka_unit_test(columns_from_table1),
        cmocka_unit_test(names_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
