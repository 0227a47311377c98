/* bands.c — one-third-octave frequency and wavelength bands, A-weighting, level arithmetic
 * and the energy-conserving band resampling of railimpact/spectrum.h.
 *
 * Band geometry is computed, not tabulated: IEC 61260-1:2014 base-ten bands,
 * f_m = 1000 * 10^(x/10) Hz with edges f_m * 10^(-+1/20). Only the nominal labels
 * (IEC 61260-1 Annex E, identical to the CNOSSOS-EU Appendix G column heads) are a table.
 * A-weighting is the IEC 61672-1:2013 Annex E closed form with
 * f1 = 20.598997, f2 = 107.65265, f3 = 737.86223, f4 = 12194.217 Hz, normalised so that
 * A(1000 Hz) = 0 exactly (the normalisation constant is computed, -1.9997 dB).
 * Resampling spreads each source band's energy uniformly over log-frequency and
 * integrates it over the target band edges, which conserves total energy exactly. */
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
    if (i >= RI_BANDS_N) {
        return NAN;
    }
    return 1000.0 * pow(10.0, (RI_BAND_X_FIRST + (double)i) / 10.0);
}

double ri_band_lower(size_t i)
{
    return ri_band_centre(i) * pow(10.0, -half_band);
}
double ri_band_upper(size_t i)
{
    return ri_band_centre(i) * pow(10.0, half_band);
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
    return ri_a_weighting(ri_band_centre(i));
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
    if (j >= RI_WAVEBANDS_N) {
        return NAN;
    }
    return 1e-3 * pow(10.0, (33.0 - (double)j) / 10.0);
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
        e += pow(10.0, (L[i] + ri_band_a_weight(i)) / 10.0);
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
        double c = log10(ri_band_centre(i));
        s->lo[s->n] = c - half_band;
        s->hi[s->n] = c + half_band;
    }
}

static void wave_set(band_set *s, double V, size_t first, size_t last)
{
    s->n = 0;
    for (size_t j = first; j <= last; j++, s->n++) {
        double c = log10(V / ri_waveband_centre(j));
        s->lo[s->n] = c - half_band;
        s->hi[s->n] = c + half_band;
    }
}

static double overlap(double a0, double a1, double b0, double b1)
{
    double lo = a0 > b0 ? a0 : b0, hi = a1 < b1 ? a1 : b1;
    return hi > lo ? hi - lo : 0.0;
}

/* Covered length of [lo, hi] by the union of the source bands (contiguous grids). */
static double covered(const band_set *s, double lo, double hi)
{
    double c = 0.0;
    for (size_t k = 0; k < s->n; k++) {
        c += overlap(s->lo[k], s->hi[k], lo, hi);
    }
    return c;
}

static int resample(const band_set *src, const double *L_src, const band_set *dst,
                    double *L_dst, ri_error *err)
{
    for (size_t m = 0; m < dst->n; m++) {
        double width = dst->hi[m] - dst->lo[m];
        if (covered(src, dst->lo[m], dst->hi[m]) < width * (1.0 - 1e-9)) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "target band %.4g-%.4g Hz not covered by the source bands",
                                pow(10.0, dst->lo[m]), pow(10.0, dst->hi[m]));
        }
    }
    for (size_t m = 0; m < dst->n; m++) {
        double e = 0.0;
        for (size_t k = 0; k < src->n; k++) {
            double w = overlap(src->lo[k], src->hi[k], dst->lo[m], dst->hi[m]);
            if (w > 0.0) {
                e += pow(10.0, L_src[k] / 10.0) * w / (src->hi[k] - src->lo[k]);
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
