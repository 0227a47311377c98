/* bands.c — one-third-octave frequency and wavelength bands, A-weighting, level arithmetic
 * and the energy-conserving band resampling of railimpact/spectrum.h.
 *
 * Band geometry is IEC 61260-1:2014 base-ten bands, f_m = 1000 * 10^(x/10) Hz with edges
 * f_m * 10^(-+1/20). The nominal labels (IEC 61260-1 Annex E, identical to the CNOSSOS-EU
 * Appendix G column heads) are a table. So are, for speed (a case reads them a few
 * hundred times), the doubles the formulas give here: centres, edges, their A-weights and
 * the wavelength band centres, printed to 17 digits (exact round trip). test_bands:
 * band_tables_are_the_formulas checks every entry bit for bit against the formula evaluated by
 * libm. A-weighting is the IEC 61672-1:2013 Annex E closed form with f1 = 20.598997, f2 =
 * 107.65265, f3 = 737.86223, f4 = 12194.217 Hz, normalised so that A(1000 Hz) = 0 exactly (the
 * normalisation constant is computed, -1.9997 dB). Resampling spreads each source band's energy
 * uniformly over log-frequency and integrates it over the target band edges, which conserves
 * total energy exactly. */
#include <math.h>

#include "railimpact/spectrum.h"

static const double nominal_hz[RI_BANDS_N] = {50,   63,   80,   100,  125,  160,  200,  250,
                                              315,  400,  500,  630,  800,  1000, 1250, 1600,
                                              2000, 2500, 3150, 4000, 5000, 6300, 8000, 10000};

/* CNOSSOS wavelength labels, mm (Delegated Directive (EU) 2021/1226 Table G-4 heads). */
static const double nominal_mm[RI_WAVEBANDS_N] = {
    2000, 1600, 1250, 1000, 800,  630, 500,  400, 315,  250, 200,  160,
    125,  100,  80,   63,   50,   40,  31.5, 25,  20,   16,  12.5, 10,
    8,    6.3,  5,    4,    3.15, 2.5, 2,    1.6, 1.25, 1,   0.8};

static const double half_band = 0.05; /* log10 of the edge ratio, 1/20 */

/* f_m = 1000 * 10^((RI_BAND_X_FIRST + i)/10) Hz */
static const double centre_hz[RI_BANDS_N] = {
    50.118723362727224, 63.095734448019329,
    79.43282347242814,  100,
    125.89254117941672, 158.48931924611134,
    199.52623149688799, 251.188643150958,
    316.22776601683796, 398.10717055349721,
    501.18723362727224, 630.95734448019323,
    794.32823472428151, 1000,
    1258.9254117941673, 1584.8931924611136,
    1995.2623149688795, 2511.8864315095802,
    3162.2776601683795, 3981.0717055349724,
    5011.8723362727224, 6309.573444801933,
    7943.2823472428154, 10000,
};
/* f_m * 10^(-1/20), Hz */
static const double lower_hz[RI_BANDS_N] = {
    44.668359215096309, 56.234132519034915, 70.79457843841378,  89.125093813374562,
    112.20184543019636, 141.25375446227542, 177.82794100389231, 223.87211385683395,
    281.83829312644542, 354.81338923357544, 446.68359215096308, 562.34132519034904,
    707.94578438413794, 891.25093813374554, 1122.0184543019636, 1412.5375446227545,
    1778.2794100389228, 2238.7211385683399, 2818.3829312644539, 3548.1338923357544,
    4466.8359215096307, 5623.4132519034911, 7079.4578438413801, 8912.5093813374551,
};
/* f_m * 10^(1/20), Hz */
static const double upper_hz[RI_BANDS_N] = {
    56.234132519034901, 70.794578438413794, 89.125093813374534, 112.20184543019633,
    141.25375446227542, 177.82794100389225, 223.87211385683398, 281.83829312644536,
    354.81338923357544, 446.68359215096302, 562.34132519034893, 707.94578438413782,
    891.25093813374542, 1122.0184543019634, 1412.5375446227542, 1778.2794100389228,
    2238.7211385683395, 2818.3829312644539, 3548.1338923357544, 4466.8359215096307,
    5623.4132519034902, 7079.4578438413791, 8912.5093813374551, 11220.184543019634,
};
/* ri_a_weighting(f_m), dB */
static const double a_weight_db[RI_BANDS_N] = {
    -30.228208365288651,  -26.194343715926287,
    -22.503789849843024,  -19.142776944083487,
    -16.098410543782222,  -13.350305345195094,
    -10.870370097691286,  -8.6302932128767402,
    -6.6110085264360396,  -4.8084333570593287,
    -3.2326582905881178,  -1.9004747656593624,
    -0.82385637087807173, 0,
    0.59116392196597811,  0.9806988092727611,
    1.1999418249490104,   1.2706983066978457,
    1.1986982346280772,   0.9698773850707556,
    0.54865187872871135,  -0.12120635945684177,
    -1.1106576171918621,  -2.4917867314574762,
};
/* 1e-3 * 10^((33 - j)/10) m */
static const double waveband_centre_m[RI_WAVEBANDS_N] = {
    1.9952623149688788,     1.584893192461114,
    1.2589254117941675,     1,
    0.79432823472428127,    0.63095734448019303,
    0.50118723362727247,    0.39810717055349731,
    0.31622776601683794,    0.25118864315095796,
    0.19952623149688789,    0.15848931924611143,
    0.12589254117941676,    0.10000000000000001,
    0.079432823472428138,   0.063095734448019331,
    0.050118723362727227,   0.039810717055349734,
    0.031622776601683791,   0.025118864315095794,
    0.019952623149688799,   0.015848931924611134,
    0.012589254117941675,   0.01,
    0.0079432823472428155,  0.0063095734448019337,
    0.005011872336272722,   0.0039810717055349725,
    0.0031622776601683794,  0.0025118864315095803,
    0.0019952623149688794,  0.0015848931924611136,
    0.0012589254117941673,  0.001,
    0.00079432823472428153,
};

ri_band_range ri_band_range_all(void)
{
    ri_band_range r = {0, RI_BANDS_N - 1};
    return r;
}

size_t ri_bands_count(void)
{
    return RI_BANDS_N;
}

double ri_band_centre(size_t i)
{
    return i < RI_BANDS_N ? centre_hz[i] : NAN;
}

double ri_band_lower(size_t i)
{
    return i < RI_BANDS_N ? lower_hz[i] : NAN;
}
double ri_band_upper(size_t i)
{
    return i < RI_BANDS_N ? upper_hz[i] : NAN;
}

double ri_band_nominal(size_t i)
{
    return i < RI_BANDS_N ? nominal_hz[i] : NAN;
}

/* 20 lg of the unnormalised IEC 61672-1 A-weighting magnitude. */
static double a_weighting_raw(double f)
{
    const double f1 = 20.598997, f2 = 107.65265, f3 = 737.86223, f4 = 12194.217;
    double f_2 = f * f;
    double num = f4 * f4 * f_2 * f_2;
    double den = (f_2 + f1 * f1) * sqrt(f_2 + f2 * f2) * sqrt(f_2 + f3 * f3) * (f_2 + f4 * f4);
    return 20.0 * log10(num / den);
}

double ri_a_weighting(double f_hz)
{
    if (!(f_hz >= 0.0)) {
        return NAN;
    }
    if (f_hz == 0.0) {
        return -INFINITY;
    }
    return a_weighting_raw(f_hz) - a_weighting_raw(1000.0);
}

double ri_band_a_weight(size_t i)
{
    return i < RI_BANDS_N ? a_weight_db[i] : NAN;
}

int ri_band_index(double f_hz, size_t *i, ri_error *err)
{
    if (i == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "ri_band_index: i is NULL");
    }
    if (isfinite(f_hz) && f_hz > 0.0) {
        double x = 10.0 * log10(f_hz / 1000.0) - RI_BAND_X_FIRST;
        double k = floor(x + 0.5);
        /* 2 % in frequency = 0.086 in band number */
        if (k >= 0.0 && k < RI_BANDS_N &&
            fabs(f_hz / ri_band_centre((size_t)k) - 1.0) <= 0.02) {
            *i = (size_t)k;
            return RI_OK;
        }
    }
    return ri_error_set(err, RI_ERR_INPUT,
                        "%g Hz is not a one-third-octave band of 50 Hz ... 10 kHz", f_hz);
}

int ri_band_range_from_hz(double lo_hz, double hi_hz, ri_band_range *r, ri_error *err)
{
    size_t lo = 0, hi = 0;
    if (r == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "ri_band_range_from_hz: r is NULL");
    }
    int rc = ri_band_index(lo_hz, &lo, err);
    if (rc < 0) {
        return rc;
    }
    rc = ri_band_index(hi_hz, &hi, err);
    if (rc < 0) {
        return rc;
    }
    if (lo > hi) {
        return ri_error_set(err, RI_ERR_INPUT, "bands_hz: lower band %g Hz above upper %g Hz",
                            lo_hz, hi_hz);
    }
    r->lo = lo;
    r->hi = hi;
    return RI_OK;
}

double ri_waveband_centre(size_t j)
{
    return j < RI_WAVEBANDS_N ? waveband_centre_m[j] : NAN;
}

double ri_waveband_nominal(size_t j)
{
    return j < RI_WAVEBANDS_N ? 1e-3 * nominal_mm[j] : NAN;
}

/* ------------------------------------------------------------ level arithmetic */

double ri_level_sum(const double *L, size_t n)
{
    double e = 0.0;
    for (size_t k = 0; k < n; k++) {
        e += pow(10.0, L[k] / 10.0);
    }
    return 10.0 * log10(e);
}

double ri_level_a_weighted(const double L[RI_BANDS_N], ri_band_range r)
{
    double e = 0.0;
    for (size_t i = r.lo; i <= r.hi && i < RI_BANDS_N; i++) {
        e += pow(10.0, (L[i] + a_weight_db[i]) / 10.0);
    }
    return 10.0 * log10(e);
}

/* The window holds the energy E = 10^(L_T/10) T of one joint; joints pass every d / V
 * seconds, so the long-term mean is E V / d (docs/spectrum.md). */
double ri_level_eq_joints(double L_T, double T, double V, double d)
{
    return L_T + 10.0 * log10(T * V / d);
}

/* ------------------------------------------------------------ resampling */

/* A set of bands in log10 frequency: band k spans [c_k - h, c_k + h]. Centres are
 * monotonic (increasing for frequency bands, decreasing for wavelength bands mapped to
 * frequency); the code works with [lo, hi] per band and no ordering assumption. */
typedef struct band_set {
    double lo[RI_WAVEBANDS_N], hi[RI_WAVEBANDS_N];
    size_t n;
} band_set;

static void freq_set(band_set *s, size_t first, size_t last)
{
    s->n = 0;
    for (size_t i = first; i <= last; i++, s->n++) {
        double c = log10(centre_hz[i]);
        s->lo[s->n] = c - half_band;
        s->hi[s->n] = c + half_band;
    }
}

static void wave_set(band_set *s, double V, size_t first, size_t last)
{
    s->n = 0;
    for (size_t j = first; j <= last; j++, s->n++) {
        double c = log10(V / waveband_centre_m[j]);
        s->lo[s->n] = c - half_band;
        s->hi[s->n] = c + half_band;
    }
}

static double overlap(double a0, double a1, double b0, double b1)
{
    double lo = a0 > b0 ? a0 : b0, hi = a1 < b1 ? a1 : b1;
    return hi > lo ? hi - lo : 0.0;
}

/* The source bands k_lo <= k < k_hi that can overlap [lo, hi]: with increasing band edges
 * (both grids here) the ones between the last band ending at or below lo and the first
 * starting at or above hi, else all. Skipping the others leaves every sum below bitwise
 * as it is (their overlaps are zero). */
static void candidates(const band_set *s, int increasing, double lo, double hi, size_t *k_lo,
                       size_t *k_hi)
{
    *k_lo = 0;
    *k_hi = s->n;
    if (!increasing) {
        return;
    }
    while (*k_lo < s->n && s->hi[*k_lo] <= lo) {
        (*k_lo)++;
    }
    *k_hi = *k_lo;
    while (*k_hi < s->n && s->lo[*k_hi] < hi) {
        (*k_hi)++;
    }
}

/* Covered length of [lo, hi] by the union of the source bands (contiguous grids). */
static double covered(const band_set *s, int increasing, double lo, double hi)
{
    double c = 0.0;
    size_t a, b;
    candidates(s, increasing, lo, hi, &a, &b);
    for (size_t k = a; k < b; k++) {
        c += overlap(s->lo[k], s->hi[k], lo, hi);
    }
    return c;
}

static int resample(const band_set *src, const double *L_src, const band_set *dst,
                    double *L_dst, ri_error *err)
{
    int increasing = 1;
    for (size_t k = 1; k < src->n; k++) {
        increasing &= src->lo[k] > src->lo[k - 1] && src->hi[k] > src->hi[k - 1];
    }
    for (size_t m = 0; m < dst->n; m++) {
        double width = dst->hi[m] - dst->lo[m];
        if (covered(src, increasing, dst->lo[m], dst->hi[m]) < width * (1.0 - 1e-9)) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "target band %.4g-%.4g Hz not covered by the source bands",
                                pow(10.0, dst->lo[m]), pow(10.0, dst->hi[m]));
        }
    }
    double E_src[RI_WAVEBANDS_N]; /* each source band's energy, once */
    for (size_t k = 0; k < src->n; k++) {
        E_src[k] = pow(10.0, L_src[k] / 10.0);
    }
    for (size_t m = 0; m < dst->n; m++) {
        double e = 0.0;
        size_t a, b;
        candidates(src, increasing, dst->lo[m], dst->hi[m], &a, &b);
        for (size_t k = a; k < b; k++) {
            double w = overlap(src->lo[k], src->hi[k], dst->lo[m], dst->hi[m]);
            if (w > 0.0) {
                e += E_src[k] * w / (src->hi[k] - src->lo[k]);
            }
        }
        L_dst[m] = 10.0 * log10(e);
    }
    return RI_OK;
}

static int check_resample_args(const void *a, const void *b, double V, ri_error *err)
{
    if (a == NULL || b == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "band resampling: NULL level array");
    }
    if (!(isfinite(V) && V > 0.0)) {
        return ri_error_set(err, RI_ERR_INPUT, "band resampling: speed V = %g m/s", V);
    }
    return RI_OK;
}

int ri_wave_to_freq_bands(const double L_lambda[RI_WAVEBANDS_N], double V, ri_band_range r,
                          double L_f[RI_BANDS_N], ri_error *err)
{
    int rc = check_resample_args(L_lambda, L_f, V, err);
    if (rc < 0) {
        return rc;
    }
    if (r.lo > r.hi || r.hi >= RI_BANDS_N) {
        return ri_error_set(err, RI_ERR_INPUT, "band range [%zu, %zu]", r.lo, r.hi);
    }
    band_set src, dst;
    wave_set(&src, V, 0, RI_WAVEBANDS_N - 1);
    freq_set(&dst, r.lo, r.hi);
    ri_error e = {0, ""};
    rc = resample(&src, L_lambda, &dst, L_f + r.lo, &e);
    if (rc < 0) {
        /* full 50 Hz - 10 kHz needs 7.94 <= V <= 100 m/s (28.6 - 360 km/h) */
        ri_error_set(err, rc,
                     "%s at V = %g m/s (the 35 wavelength bands cover 50 Hz-10 kHz "
                     "for 7.94 <= V <= 100 m/s)",
                     e.msg, V);
    }
    return rc;
}

int ri_freq_to_wave_bands(const double L_f[RI_BANDS_N], ri_band_range rf, double V, size_t j_lo,
                          size_t j_hi, double L_lambda[RI_WAVEBANDS_N], ri_error *err)
{
    int rc = check_resample_args(L_f, L_lambda, V, err);
    if (rc < 0) {
        return rc;
    }
    if (rf.lo > rf.hi || rf.hi >= RI_BANDS_N || j_lo > j_hi || j_hi >= RI_WAVEBANDS_N) {
        return ri_error_set(err, RI_ERR_INPUT, "band ranges [%zu, %zu], [%zu, %zu]", rf.lo,
                            rf.hi, j_lo, j_hi);
    }
    band_set src, dst;
    freq_set(&src, rf.lo, rf.hi);
    wave_set(&dst, V, j_lo, j_hi);
    return resample(&src, L_f + rf.lo, &dst, L_lambda + j_lo, err);
}
