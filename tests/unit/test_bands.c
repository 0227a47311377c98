/* One-third-octave bands (IEC 61260-1), A-weighting (IEC 61672-1), level arithmetic and
 * the energy-conserving wavelength/frequency resampling of railimpact/spectrum.h.
 *
 * Reference values quoted below are those of IEC 61260-1:2014 (base-ten exact centre
 * frequencies and band edges, 4 decimals) and IEC 61672-1:2013 Table 3 (A-weighting,
 * 0.1 dB) as transcribed by python-acoustics (acoustics.weighting.THIRD_OCTAVE_A_WEIGHTING)
 * and phonometry (tests/reference_data.py IEC61672_TABLE3); the closed-form values at the
 * exact frequencies (3 decimals) are from the IEC 61672-1 Annex E formula. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>

#include "railimpact/spectrum.h"

/* nominal, exact, lower, upper (Hz); A Table 3 (dB); A closed form at exact (dB) */
static const double iec[RI_BANDS_N][6] = {
    {50, 50.1187, 44.6684, 56.2341, -30.2, -30.228},
    {63, 63.0957, 56.2341, 70.7946, -26.2, -26.194},
    {80, 79.4328, 70.7946, 89.1251, -22.5, -22.504},
    {100, 100.0000, 89.1251, 112.2018, -19.1, -19.143},
    {125, 125.8925, 112.2018, 141.2538, -16.1, -16.098},
    {160, 158.4893, 141.2538, 177.8279, -13.4, -13.350},
    {200, 199.5262, 177.8279, 223.8721, -10.9, -10.870},
    {250, 251.1886, 223.8721, 281.8383, -8.6, -8.630},
    {315, 316.2278, 281.8383, 354.8134, -6.6, -6.611},
    {400, 398.1072, 354.8134, 446.6836, -4.8, -4.808},
    {500, 501.1872, 446.6836, 562.3413, -3.2, -3.233},
    {630, 630.9573, 562.3413, 707.9458, -1.9, -1.900},
    {800, 794.3282, 707.9458, 891.2509, -0.8, -0.824},
    {1000, 1000.0000, 891.2509, 1122.0185, 0.0, 0.000},
    {1250, 1258.9254, 1122.0185, 1412.5375, 0.6, 0.591},
    {1600, 1584.8932, 1412.5375, 1778.2794, 1.0, 0.981},
    {2000, 1995.2623, 1778.2794, 2238.7211, 1.2, 1.200},
    {2500, 2511.8864, 2238.7211, 2818.3829, 1.3, 1.271},
    {3150, 3162.2777, 2818.3829, 3548.1339, 1.2, 1.199},
    {4000, 3981.0717, 3548.1339, 4466.8359, 1.0, 0.970},
    {5000, 5011.8723, 4466.8359, 5623.4133, 0.5, 0.549},
    {6300, 6309.5734, 5623.4133, 7079.4578, -0.1, -0.121},
    {8000, 7943.2823, 7079.4578, 8912.5094, -1.1, -1.111},
    {10000, 10000.0000, 8912.5094, 11220.1845, -2.5, -2.492},
};

static void bands_match_iec_61260(void **state)
{
    (void)state;
    assert_int_equal(ri_bands_count(), 24);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(ri_band_nominal(i) == iec[i][0]);
        assert_true(fabs(ri_band_centre(i) - iec[i][1]) <= 5.1e-5);
        assert_true(fabs(ri_band_lower(i) - iec[i][2]) <= 5.1e-5);
        assert_true(fabs(ri_band_upper(i) - iec[i][3]) <= 5.1e-5);
        if (i + 1 < RI_BANDS_N) { /* contiguous */
            assert_true(fabs(ri_band_upper(i) / ri_band_lower(i + 1) - 1.0) < 1e-14);
        }
    }
    assert_true(isnan(ri_band_centre(24)) && isnan(ri_band_nominal(99)));
}

static void a_weighting_matches_iec_61672(void **state)
{
    (void)state;
    assert_true(fabs(ri_a_weighting(1000.0)) < 1e-12);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        const double A = ri_band_a_weight(i);
        assert_true(fabs(A - iec[i][5]) <= 5.1e-4); /* closed form, 3 decimals */
        assert_true(fabs(A - iec[i][4]) <= 0.05);   /* Table 3 rounds to 0.1 dB */
    }
    /* outside the 24 bands: 25 Hz -44.703 dB (Table 3: -44.7) */
    assert_true(fabs(ri_a_weighting(25.1189) + 44.703) < 1e-3);
    assert_true(isinf(ri_a_weighting(0.0)) && ri_a_weighting(0.0) < 0.0);
    assert_true(isnan(ri_a_weighting(-1.0)));
}

/* bands.c holds the band centres, edges, A-weights and wavelength centres as tables of the
 * doubles its formulas give: every entry must be that double, bit for bit. */
static double a_raw(double f) /* IEC 61672-1 Annex E, unnormalised, dB */
{
    const double f1 = 20.598997, f2 = 107.65265, f3 = 737.86223, f4 = 12194.217;
    const double f_2 = f * f;
    return 20.0 * log10(f4 * f4 * f_2 * f_2 /
                        ((f_2 + f1 * f1) * sqrt(f_2 + f2 * f2) * sqrt(f_2 + f3 * f3) *
                         (f_2 + f4 * f4)));
}

static void band_tables_are_the_formulas(void **state)
{
    (void)state;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        const double f_m = 1000.0 * pow(10.0, (RI_BAND_X_FIRST + (double)i) / 10.0);
        assert_true(ri_band_centre(i) == f_m);
        assert_true(ri_band_lower(i) == f_m * pow(10.0, -0.05));
        assert_true(ri_band_upper(i) == f_m * pow(10.0, 0.05));
        assert_true(ri_band_a_weight(i) == a_raw(f_m) - a_raw(1000.0));
        assert_true(ri_band_a_weight(i) == ri_a_weighting(f_m));
    }
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        assert_true(ri_waveband_centre(j) == 1e-3 * pow(10.0, (33.0 - (double)j) / 10.0));
    }
    assert_true(isnan(ri_band_lower(RI_BANDS_N)) && isnan(ri_band_upper(RI_BANDS_N)));
    assert_true(isnan(ri_band_a_weight(RI_BANDS_N)) &&
                isnan(ri_waveband_centre(RI_WAVEBANDS_N)));
}

static void band_index_accepts_nominal_and_exact(void **state)
{
    (void)state;
    size_t i = 99;
    for (size_t k = 0; k < RI_BANDS_N; k++) {
        assert_int_equal(ri_band_index(iec[k][0], &i, NULL), RI_OK);
        assert_int_equal(i, k);
        assert_int_equal(ri_band_index(iec[k][1], &i, NULL), RI_OK);
        assert_int_equal(i, k);
    }
    ri_error err;
    const double bad[] = {40.0, 55.0, 90.0, 12500.0, 0.0, -50.0, NAN, INFINITY};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        assert_int_equal(ri_band_index(bad[k], &i, &err), RI_ERR_INPUT);
    }
    assert_int_equal(ri_band_index(50.0, NULL, NULL), RI_ERR_NULL);

    ri_band_range r;
    assert_int_equal(ri_band_range_from_hz(50, 10000, &r, NULL), RI_OK);
    assert_true(r.lo == 0 && r.hi == 23);
    ri_band_range all = ri_band_range_all();
    assert_true(all.lo == r.lo && all.hi == r.hi);
    assert_int_equal(ri_band_range_from_hz(100, 5000, &r, NULL), RI_OK);
    assert_true(r.lo == 3 && r.hi == 20);
    assert_int_equal(ri_band_range_from_hz(5000, 100, &r, &err), RI_ERR_INPUT);
    assert_int_equal(ri_band_range_from_hz(50, 12000, &r, &err), RI_ERR_INPUT);
}

static void wavebands_match_cnossos_grid(void **state)
{
    (void)state;
    /* CNOSSOS-EU (2021/1226) grid: exact 10^((33 - j)/10) mm, nominal 2000 ... 0.8 mm */
    assert_true(fabs(ri_waveband_centre(0) - 1.9952623) < 1e-7);
    assert_true(fabs(ri_waveband_centre(13) - 0.1) < 1e-15);
    assert_true(fabs(ri_waveband_centre(34) - 0.7943282e-3) < 1e-10);
    assert_true(fabs(ri_waveband_nominal(0) - 2.0) < 1e-15);
    assert_true(fabs(ri_waveband_nominal(18) - 31.5e-3) < 1e-15);
    assert_true(fabs(ri_waveband_nominal(34) - 0.8e-3) < 1e-15);
    assert_true(isnan(ri_waveband_centre(35)));
}

static void energetic_sums(void **state)
{
    (void)state;
    const double two[] = {60.0, 60.0};
    assert_true(fabs(ri_level_sum(two, 2) - (60.0 + 10.0 * log10(2.0))) < 1e-12);
    const double ten[10] = {0};
    assert_true(fabs(ri_level_sum(ten, 10) - 10.0) < 1e-12);
    assert_true(isinf(ri_level_sum(two, 0)));
    /* A flat 0 dB spectrum: L_A = 10 lg sum 10^(A_i/10); with the Table 3 values the
     * sum over 50 Hz ... 10 kHz is 11.73 dB(A) (to the 0.1 dB rounding of the table). */
    double L[RI_BANDS_N] = {0}, e = 0.0;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        e += pow(10.0, iec[i][4] / 10.0);
    }
    const double LA = ri_level_a_weighted(L, ri_band_range_all());
    assert_true(fabs(LA - 10.0 * log10(e)) < 0.02);
    /* a single band at 1 kHz is unweighted; a sub-range ignores the others */
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        L[i] = i == 13 ? 80.0 : -300.0;
    }
    ri_band_range r = {13, 13};
    assert_true(fabs(ri_level_a_weighted(L, r) - 80.0) < 1e-12);
    L[0] = 200.0;
    ri_band_range r2 = {1, 23};
    assert_true(fabs(ri_level_a_weighted(L, r2) - 80.0) < 1e-9);
}

/* L_eq = L_T + 10 lg(T V / d): joints d = V T apart leave the level unchanged; a single
 * joint level rising at 20 lg V gives an equivalent level rising at 30 lg V (the paper,
 * section 5 and conclusions). */
static void equivalent_level_for_joints(void **state)
{
    (void)state;
    const double T = 0.125, V = 30.0;
    assert_true(fabs(ri_level_eq_joints(90.0, T, V, V * T) - 90.0) < 1e-12);
    assert_true(fabs(ri_level_eq_joints(90.0, T, V, 18.0) - (90.0 + 10 * log10(T * V / 18))) <
                1e-12);
    const double V1 = 50 / 3.6, V2 = 10 * V1;
    const double L1 = ri_level_eq_joints(20 * log10(V1), T, V1, 18.0);
    const double L2 = ri_level_eq_joints(20 * log10(V2), T, V2, 18.0);
    assert_true(fabs((L2 - L1) - 30.0) < 1e-9);
}

/* At V = 10 m/s the wavelength centres map exactly onto the frequency centres
 * (lambda_j -> f = 10^((j + 7)/10) Hz, band j - 10): resampling is the identity. */
static void resampling_aligned_is_identity(void **state)
{
    (void)state;
    double Ll[RI_WAVEBANDS_N], Lf[RI_BANDS_N], Lb[RI_WAVEBANDS_N];
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        Ll[j] = 20.0 * sin(0.7 * (double)j) - (double)j;
    }
    assert_int_equal(ri_wave_to_freq_bands(Ll, 10.0, ri_band_range_all(), Lf, NULL), RI_OK);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(fabs(Lf[i] - Ll[i + 10]) < 1e-9);
    }
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        Lb[j] = NAN;
    }
    assert_int_equal(ri_freq_to_wave_bands(Lf, ri_band_range_all(), 10.0, 10, 33, Lb, NULL),
                     RI_OK);
    for (size_t j = 10; j <= 33; j++) {
        assert_true(fabs(Lb[j] - Ll[j]) < 1e-9);
    }
    assert_true(isnan(Lb[9]) && isnan(Lb[34])); /* outside [j_lo, j_hi]: untouched */
}

/* Off-grid speed: a flat spectrum stays flat (equal log widths), and the energy of one
 * band is conserved when spread over the overlapping target bands. */
static void resampling_conserves_energy(void **state)
{
    (void)state;
    const double V = 83.0 / 3.6;
    double Ll[RI_WAVEBANDS_N], Lf[RI_BANDS_N];
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        Ll[j] = 7.0;
    }
    assert_int_equal(ri_wave_to_freq_bands(Ll, V, ri_band_range_all(), Lf, NULL), RI_OK);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(fabs(Lf[i] - 7.0) < 1e-9);
    }

    double Lf1[RI_BANDS_N], Lw[RI_WAVEBANDS_N];
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        Lf1[i] = i == 12 ? 0.0 : -400.0; /* all energy (1) in the 800 Hz band */
    }
    /* 800 Hz at 23.06 m/s is 28.8 mm; bands 63 ... 12.5 mm span 326-2059 Hz */
    assert_int_equal(ri_freq_to_wave_bands(Lf1, ri_band_range_all(), V, 15, 22, Lw, NULL),
                     RI_OK);
    double e = 0.0;
    int n_hit = 0;
    for (size_t j = 15; j <= 22; j++) {
        e += pow(10.0, Lw[j] / 10.0);
        n_hit += Lw[j] > -100.0;
    }
    assert_true(fabs(e - 1.0) < 1e-9);
    assert_int_equal(n_hit, 2); /* an off-grid band straddles two target bands */
}

static void resampling_needs_coverage(void **state)
{
    (void)state;
    double Ll[RI_WAVEBANDS_N] = {0}, Lf[RI_BANDS_N];
    ri_error err;
    /* full 50 Hz - 10 kHz needs 7.943 <= V <= 100.0 m/s */
    assert_int_equal(ri_wave_to_freq_bands(Ll, 7.9, ri_band_range_all(), Lf, &err),
                     RI_ERR_INPUT);
    assert_int_equal(ri_wave_to_freq_bands(Ll, 7.95, ri_band_range_all(), Lf, NULL), RI_OK);
    assert_int_equal(ri_wave_to_freq_bands(Ll, 100.0, ri_band_range_all(), Lf, NULL), RI_OK);
    assert_int_equal(ri_wave_to_freq_bands(Ll, 100.1, ri_band_range_all(), Lf, &err),
                     RI_ERR_INPUT);
    ri_band_range low = {0, 10}; /* 50-500 Hz is covered at 5 m/s */
    assert_int_equal(ri_wave_to_freq_bands(Ll, 5.0, low, Lf, NULL), RI_OK);
    assert_int_equal(ri_wave_to_freq_bands(Ll, 0.0, low, Lf, &err), RI_ERR_INPUT);
    assert_int_equal(ri_wave_to_freq_bands(NULL, 10.0, low, Lf, &err), RI_ERR_NULL);
    double Lw[RI_WAVEBANDS_N];
    assert_int_equal(ri_freq_to_wave_bands(Lf, low, 10.0, 0, 34, Lw, &err), RI_ERR_INPUT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(bands_match_iec_61260),
        cmocka_unit_test(a_weighting_matches_iec_61672),
        cmocka_unit_test(band_tables_are_the_formulas),
        cmocka_unit_test(band_index_accepts_nominal_and_exact),
        cmocka_unit_test(wavebands_match_cnossos_grid),
        cmocka_unit_test(energetic_sums),
        cmocka_unit_test(equivalent_level_for_joints),
        cmocka_unit_test(resampling_aligned_is_identity),
        cmocka_unit_test(resampling_conserves_energy),
        cmocka_unit_test(resampling_needs_coverage),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
