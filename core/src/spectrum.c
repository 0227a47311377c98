/* spectrum.c — force spectrum of the impact record and the equivalent roughness of eq. (9).
 *
 * Design: the dynamic force f - W over the analysis window is copied into a zero-padded
 * buffer of n_fft samples and transformed once with a cached FFTW r2c plan. With
 * opts.decimate the window is first low-passed and halved in rate by half-band stages
 * (Kaiser-window FIRs, ripple and alias below RI_SPECTRUM_DECIM_RIPPLE / -100 dB up to
 * f_max) as long as f_max stays below a quarter of the rate: the same lines f_k = k df
 * below f_max from a transform 2^stages times shorter (100 kHz record, bands to 10 kHz:
 * 32 768 points instead of 131 072)
 * (fft_cache.c); F(f_k) = dt * X_k approximates the continuous transform of the window
 * on lines f_k = k df, df = 1 / (n_fft dt). n_fft is chosen so that the narrowest band
 * (50 Hz, 11.57 Hz wide) holds at least min_lines lines. Band levels integrate |F|^2
 * (trapezoid on the lines, linear interpolation at the exact band edges) so that the full
 * line range reproduces the time-domain mean square exactly (Parseval).
 * Bands only (opts.keep_lines = 0, decimated: the API) the result is split: the bands up to
 * the 1 kHz band on the same lines from the window decimated further (4096 points at
 * 3.125 kHz for a 100 kHz record), the bands above on lines four times apart (16 384 points
 * at 50 kHz after one cheap stage) by the fourth-order rule (the integral of the piecewise
 * cubic interpolant of the line powers), docs/spectrum.md §2.
 * eq. (9): R_eq = -F (alpha^W + alpha^C + alpha^R) per line, evaluated up to the highest
 * frequency the caller needs (f_max), with the wheel of eq. (6), alpha^C = 1/k_H(W) and the
 * track H_r(i omega) of eq. (5), the models of the time-domain simulation.
 * The workspace owns all arrays; it grows and never shrinks. The total receptance per line
 * (real arithmetic; it costs more than the transform: ~15 000 lines up to 11.2 kHz) is kept
 * for the last RI_SPECTRUM_ALPHA_SLOTS distinct (wheel, track, W, df), reused for equal
 * keys only. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fft_cache.h"
#include "railimpact/spectrum.h"
#include "simd_impl.h"
#include "track_impl.h"

static const double two_pi = 6.28318530717958647692;

#define MAX_STAGES 8        /* half-band stages: rate / 256 at most */
#define STAGE_PAD 256       /* zeros around a stage's input: >= 2M + 1 for M = 2L - 1 <= 127 */
#define MIN_TRANSITION 0.04 /* narrowest transition band of a stage, fraction of its rate */
#define SPLIT_MIN_TRANSITION 0.1                  /* the same for the top bands of a split */
#define STOP_DB (RI_SPECTRUM_DECIM_STOP_DB + 5.0) /* Kaiser design target (margin) */

/* One half-band stage: h[0] = 1/2, h[+-(2k+1)] = c[k] for k < L, other taps zero. */
typedef struct halfband {
    double c[64];
    int L;
} halfband;

/* The total receptance of eq. (9) on the lines 0 ... n - 1 of one model and line grid. */
typedef struct alpha_slot {
    double complex *alpha; /* malloc, cap lines */
    double *alpha2;        /* |alpha|^2, malloc, cap lines */
    size_t cap;
    size_t n; /* valid lines (0: empty) */
    ri_wheel wheel;
    ri_rational track;
    double W, df;
    unsigned long used; /* stamp of the last use (least recently used is replaced) */
} alpha_slot;

/* A transform input: x[0 .. n) is zero except x[0 .. head) and x[n - tail ..). */
typedef struct tinput {
    double *x;
    size_t n, head, tail;
} tinput;

struct ri_spectrum {
    size_t cap_fft;   /* capacity of x (reals) and X (n/2 + 1 complexes) */
    double *stage[3]; /* decimation scratch (malloc), cap_stage doubles each: input,
                       * output, and the input split into its two phases */
    size_t cap_stage;
    /* transform inputs (fftw_malloc, cap_fft each): in[0] that of the bands up to f_max,
     * in[1] that of the low bands of a split (bands only) */
    tinput in[2];
    fftw_complex *X;   /* fftw_malloc; holds F after scaling */
    double complex *R; /* malloc, cap_fft / 2 + 1 */
    double *P, *P_R;   /* |F|^2 and |R|^2 per line, malloc, cap_fft / 2 + 1 */
    /* alpha depends only on the models and the line grid: kept for the next cases with
     * the same wheel, track, W, df and at least as many lines (speed sweeps; inventories,
     * whose train types alternate between a few wheels and loads). */
    alpha_slot slot[RI_SPECTRUM_ALPHA_SLOTS];
    unsigned long stamp;
};

int ri_spectrum_new(ri_spectrum **out, ri_error *err)
{
    if (out == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "ri_spectrum_new: out is NULL");
    }
    *out = calloc(1, sizeof **out);
    if (*out == NULL) {
        return ri_error_set(err, RI_ERR_NOMEM, "ri_spectrum_new: workspace");
    }
    return RI_OK;
}

void ri_spectrum_free(ri_spectrum **p)
{
    if (p == NULL || *p == NULL) {
        return;
    }
    ri_fft_free((*p)->in[0].x);
    ri_fft_free((*p)->in[1].x);
    ri_fft_free((*p)->X);
    for (size_t i = 0; i < 3; i++) {
        free((*p)->stage[i]);
    }
    free((*p)->R);
    free((*p)->P);
    free((*p)->P_R);
    for (size_t i = 0; i < RI_SPECTRUM_ALPHA_SLOTS; i++) {
        free((*p)->slot[i].alpha);
        free((*p)->slot[i].alpha2);
    }
    free(*p);
    *p = NULL;
}

void ri_spectrum_opts_default(ri_spectrum_opts *o)
{
    o->T = RI_SPECTRUM_T_DEFAULT;
    o->t_start = 0.0;
    o->min_lines = RI_SPECTRUM_MIN_LINES_DEFAULT;
    o->f_max = 0.0;
    o->tail_tol = RI_SPECTRUM_TAIL_TOL_DEFAULT;
    o->decimate = 0;
    o->keep_lines = 1;
}

/* ------------------------------------------------------------ line integration */

static double line_power(const double complex *X, size_t k)
{
    double re = creal(X[k]), im = cimag(X[k]);
    return re * re + im * im;
}

/* sum of p_k over a <= k < b: four partial sums s_r of the k - a = r (mod 4) (about four
 * times the speed of one running sum), held as two pairs, added in a fixed order. */
static double power_sum(const double *p, size_t a, size_t b)
{
    pair u = {0.0, 0.0}, v = {0.0, 0.0};
    size_t k = a;
    for (; k + 4 <= b; k += 4) {
        pair x, y;
        memcpy(&x, p + k, sizeof x);
        memcpy(&y, p + k + 2, sizeof y);
        u += x;
        v += y;
    }
    for (; k < b; k++) {
        u[0] += p[k];
    }
    return (u[0] + u[1]) + (v[0] + v[1]);
}

/* p interpolated linearly at f inside line interval k (k df <= f <= (k+1) df). */
static double power_at(const double *p, size_t k, double df, double f)
{
    double u = f / df - (double)k;
    return (1.0 - u) * p[k] + u * p[k + 1];
}

static size_t interval_of(double f, double df, size_t n)
{
    double k = floor(f / df);
    if (k < 0.0) {
        return 0;
    }
    return k >= (double)(n - 2) ? n - 2 : (size_t)k;
}

/* ri_lines_mean_square on the line powers p_k = |X_k|^2. */
static double power_mean_square(const double *p, size_t n, double df, double T, double f_a,
                                double f_b)
{
    const double f_top = (double)(n - 1) * df;
    f_a = f_a < 0.0 ? 0.0 : (f_a > f_top ? f_top : f_a);
    f_b = f_b < 0.0 ? 0.0 : (f_b > f_top ? f_top : f_b);
    if (!(f_b > f_a)) {
        return 0.0;
    }
    size_t ka = interval_of(f_a, df, n), kb = interval_of(f_b, df, n);
    double p_a = power_at(p, ka, df, f_a), p_b = power_at(p, kb, df, f_b);
    double s;
    if (ka == kb) {
        s = 0.5 * (p_a + p_b) * (f_b - f_a);
    } else {
        s = 0.5 * (p_a + p[ka + 1]) * ((double)(ka + 1) * df - f_a);
        /* the whole intervals ka + 1 ... kb - 1: sum of p_k + p_k+1 */
        if (kb > ka + 1) {
            const double inner = p[ka + 1] + p[kb] + 2.0 * power_sum(p, ka + 2, kb);
            s += 0.5 * df * inner;
        }
        s += 0.5 * (p[kb] + p_b) * (f_b - (double)kb * df);
    }
    return 2.0 / T * s;
}

/* int_t0^t1 of the cubic through p[-1], p[0], p[1], p[2] (at t = -1, 0, 1, 2), 0 <= t0 <=
 * t1 <= 1, in units of the line spacing (antiderivatives of the Lagrange basis). */
static double cubic_integral(const double *p, double t0, double t1)
{
    double a[2][4];
    const double t[2] = {t0, t1};
    for (int i = 0; i < 2; i++) {
        const double x = t[i], x2 = x * x, x3 = x2 * x, x4 = x3 * x;
        a[i][0] = -(0.25 * x4 - x3 + x2) / 6.0;
        a[i][1] = (0.25 * x4 - 2.0 * x3 / 3.0 - 0.5 * x2 + 2.0 * x) / 2.0;
        a[i][2] = -(0.25 * x4 - x3 / 3.0 - x2) / 2.0;
        a[i][3] = (0.25 * x4 - 0.5 * x2) / 6.0;
    }
    double s = 0.0;
    for (int j = 0; j < 4; j++) {
        s += (a[1][j] - a[0][j]) * p[j - 1];
    }
    return s;
}

/* (2/T) int_{f_a}^{f_b} of the piecewise cubic interpolant of the line powers (4-point
 * Lagrange on each interval: fourth order in df), 0 < f_a < f_b with lines
 * floor(f_a / df) - 1 ... floor(f_b / df) + 2 below n (else the trapezoid): the whole
 * intervals as the trapezoid plus the telescoped correction (d_(i0-1) + d_i0 - d_(i1-1)
 * - d_i1) / 24, d_k = p_(k+1) - p_k, the partial ones at the band edges in closed form. */
static double power_mean_square_cubic(const double *p, size_t n, double df, double T,
                                      double f_a, double f_b)
{
    const double ua = f_a / df, ub = f_b / df;
    if (!(ua >= 1.0 && ub + 3.0 < (double)n && f_b > f_a)) {
        return power_mean_square(p, n, df, T, f_a, f_b);
    }
    const size_t ka = (size_t)ua, kb = (size_t)ub;
    const double ta = ua - (double)ka, tb = ub - (double)kb;
    if (ka == kb) {
        return 2.0 / T * df * cubic_integral(p + ka, ta, tb);
    }
    double s = cubic_integral(p + ka, ta, 1.0) + cubic_integral(p + kb, 0.0, tb);
    const size_t i0 = ka + 1, i1 = kb; /* the whole intervals i0 ... i1 - 1 */
    if (i1 > i0) {
        s += 0.5 * (p[i0] + p[i1]) + power_sum(p, i0 + 1, i1);
        s += ((p[i0] - p[i0 - 1]) + (p[i0 + 1] - p[i0]) - (p[i1] - p[i1 - 1]) -
              (p[i1 + 1] - p[i1])) /
             24.0;
    }
    return 2.0 / T * df * s;
}

/* L_i = 10 lg(gain ms_i), ms_i = ri_lines_mean_square on the line powers p_k of band i
 * (cubic: power_mean_square_cubic), for the bands b.lo ... b.hi. */
static void power_to_bands(const double *p, size_t n, double df, double T, double gain,
                           int cubic, ri_band_range b, double L[RI_BANDS_N])
{
    const double f_top = n >= 2 ? (double)(n - 1) * df : 0.0;
    for (size_t i = b.lo; i <= b.hi; i++) {
        double f_lo = ri_band_lower(i), f_hi = ri_band_upper(i);
        if (f_hi > f_top * (1.0 + 1e-12)) {
            L[i] = NAN; /* the lines do not cover the band */
            continue;
        }
        double ms = cubic ? power_mean_square_cubic(p, n, df, T, f_lo, f_hi)
                          : power_mean_square(p, n, df, T, f_lo, f_hi);
        L[i] = 10.0 * log10(ms * gain);
    }
}

/* |X_k|^2 for k < n into a new array (NULL: no memory). */
static double *powers_of(const double complex *X, size_t n)
{
    double *p = malloc((n ? n : 1) * sizeof *p);
    for (size_t k = 0; p && k < n; k++) {
        p[k] = line_power(X, k);
    }
    return p;
}

double ri_lines_mean_square(const double complex *X, size_t n, double df, double T, double f_a,
                            double f_b)
{
    if (X == NULL || n < 2 || !(df > 0.0) || !(T > 0.0)) {
        return NAN;
    }
    double *p = powers_of(X, n);
    const double ms = p ? power_mean_square(p, n, df, T, f_a, f_b) : NAN;
    free(p);
    return ms;
}

void ri_lines_to_bands(const double complex *X, size_t n, double df, double T, double x_ref,
                       double L[RI_BANDS_N])
{
    double *p = X ? powers_of(X, n) : NULL;
    if (p == NULL) {
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            L[i] = NAN;
        }
        return;
    }
    power_to_bands(p, n, df, T, 1.0 / (x_ref * x_ref), 0, ri_band_range_all(), L);
    free(p);
}

/* ------------------------------------------------------------ window and transform */

typedef struct window {
    long j0;      /* record index of the first window sample (may be < 0 or >= n) */
    size_t n_win; /* samples in the window */
    size_t n_fft; /* at the decimated rate */
    int n_stages;
    halfband hb[MAX_STAGES];
    double f_max;
    /* split (bands only, decimated): the bands up to f_lo (i <= i_lo) from the window
     * decimated by n_lo further stages lo[] on the same lines (n_fft_lo points); those
     * above from n_fft_hi = n_fft / 2^h points of the decimated window (lines 2^h apart) */
    int n_lo;
    halfband lo[MAX_STAGES];
    size_t n_fft_lo, n_fft_hi, i_lo;
    double f_lo;
    double e_dropped; /* sum of (f - W)^2 over the record samples after the window */
    double e_in;      /* the same over the record samples in the requested window */
    int status;       /* RI_OK or RI_WINDOW_EXTENDED */
} window;

static int check_inputs(const ri_force_record *rec, const ri_spectrum_opts *o, ri_error *err)
{
    if (rec == NULL || o == NULL || rec->f == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "spectrum: record, its samples or opts is NULL");
    }
    if (rec->n < 1) {
        return ri_error_set(err, RI_ERR_INPUT, "spectrum: empty force record");
    }
    if (!(isfinite(rec->dt) && rec->dt > 0.0) || !isfinite(rec->t0) || !isfinite(rec->W)) {
        return ri_error_set(err, RI_ERR_INPUT, "spectrum: dt = %g s, t0 = %g s, W = %g N",
                            rec->dt, rec->t0, rec->W);
    }
    if (!(o->T >= 0.0 && isfinite(o->T)) || !isfinite(o->t_start) ||
        !(o->f_max >= 0.0 && isfinite(o->f_max))) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "spectrum: T = %g s, t_start = %g s, f_max = %g Hz", o->T,
                            o->t_start, o->f_max);
    }
    return RI_OK;
}

/* sum of (x_j - c)^2 over 0 <= j < n: four partial sums s_r of the j = r (mod 4), held as
 * two pairs (s0 s1) (s2 s3), added in a fixed order. */
static double sum_sq_pairs(const double *x, size_t n, double c)
{
    pair a = {0.0, 0.0}, b = {0.0, 0.0};
    const pair cc = {c, c};
    size_t j = 0;
    for (; j + 4 <= n; j += 4) {
        pair u, v;
        memcpy(&u, x + j, sizeof u);
        memcpy(&v, x + j + 2, sizeof v);
        u -= cc;
        v -= cc;
        a += u * u;
        b += v * v;
    }
    for (; j < n; j++) {
        a[0] += (x[j] - c) * (x[j] - c);
    }
    return (a[0] + a[1]) + (b[0] + b[1]);
}

#if RI_AVX2
/* sum_sq_pairs with the four partial sums in one AVX2 vector (the same sums in the same
 * order: bitwise its result). */
__attribute__((target("avx2"))) static double sum_sq_quad(const double *x, size_t n, double c)
{
    quad a = {0.0, 0.0, 0.0, 0.0};
    const quad cc = {c, c, c, c};
    size_t j = 0;
    for (; j + 4 <= n; j += 4) {
        const quad u = *(const quad_u *)(x + j) - cc;
        a += u * u;
    }
    for (; j < n; j++) {
        a[0] += (x[j] - c) * (x[j] - c);
    }
    return (a[0] + a[1]) + (a[2] + a[3]);
}
#endif

/* sum_sq_quad where the CPU has AVX2, else sum_sq_pairs. */
static double sum_sq(const double *x, size_t n, double c)
{
#if RI_AVX2
    if (ri_have_avx2()) {
        return sum_sq_quad(x, n, c);
    }
#endif
    return sum_sq_pairs(x, n, c);
}

/* The window rule: at least n_req samples from j0; longer (RI_WINDOW_EXTENDED) only as far
 * as needed to keep all but a fraction tail_tol of the dynamic energy of the record from
 * j0 on. Sets n_win, status and e_dropped (energy sum of the samples left out). -1 if
 * a sample is not finite. */
static int window_length(const ri_force_record *rec, window *w, size_t n_req, double tail_tol)
{
    const long n = (long)rec->n, first = w->j0 > 0 ? w->j0 : 0;
    const long j_end_req = w->j0 + (long)n_req; /* first sample after the requested window */
    /* the record from first on: [first, t_lo) in the window, [t_lo, n) after it */
    const long t_lo = j_end_req < first ? first : (j_end_req > n ? n : j_end_req);
    const double e_in =
        t_lo > first ? sum_sq(rec->f + first, (size_t)(t_lo - first), rec->W) : 0.0;
    const double e_after = t_lo < n ? sum_sq(rec->f + t_lo, (size_t)(n - t_lo), rec->W) : 0.0;
    const double e_total = e_in + e_after;
    if (!isfinite(e_total)) {
        return -1;
    }
    w->n_win = n_req;
    w->status = RI_OK;
    w->e_dropped = e_after;
    w->e_in = e_in;
    if (e_after <= tail_tol * e_total) {
        return 0; /* the whole tail may be left out */
    }
    double tail = 0.0;
    long j = n - 1;
    for (; j >= j_end_req && j >= first; j--) {
        const double v = rec->f[j] - rec->W;
        if (tail + v * v > tail_tol * e_total) {
            break; /* sample j must be in the window */
        }
        tail += v * v;
    }
    w->e_dropped = tail;
    if (j >= j_end_req) {
        w->n_win = (size_t)(j + 1 - w->j0);
        w->status = RI_WINDOW_EXTENDED;
    }
    return 0;
}

/* ------------------------------------------------------------ decimation */

/* Modified Bessel function I0 (power series; x <= 20 here: 60 terms are ample). */
static double bessel_i0(double x)
{
    double term = 1.0, sum = 1.0;
    const double q = 0.25 * x * x;
    for (int k = 1; k < 60 && term > 1e-17 * sum; k++) {
        term *= q / ((double)k * (double)k);
        sum += term;
    }
    return sum;
}

/* Kaiser-window half-band low-pass (cut-off at a quarter of the rate) whose transition
 * band is [fp, 1/2 - fp] (fractions of the rate): stopband attenuation and passband ripple
 * 10^(-STOP_DB/20) by Kaiser's design formulas (beta = 0.1102 (A - 8.7), length
 * (A - 8) / (2.285 * 2 pi * width) + 1). Taps are normalised to unit gain at 0 Hz.
 * Returns 0, or -1 if the stage would need more than 64 tap pairs. */
static int halfband_design(double fp, halfband *hb)
{
    const double A = STOP_DB, width = 0.5 - 2.0 * fp;
    const double beta = 0.1102 * (A - 8.7);
    int M = (int)ceil((A - 8.0) / (2.0 * 2.285 * two_pi * width)); /* half-length */
    M += M % 2 == 0; /* odd: the outermost taps are non-zero */
    hb->L = (M + 1) / 2;
    if (hb->L > 64) {
        return -1;
    }
    const double i0b = bessel_i0(beta);
    double sum = 0.0;
    for (int k = 0; k < hb->L; k++) {
        const double n = 2.0 * k + 1.0, r = n / (double)M;
        const double win = bessel_i0(beta * sqrt(fmax(0.0, 1.0 - r * r))) / i0b;
        hb->c[k] = sin(0.25 * two_pi * n) / (0.5 * two_pi * n) * win; /* (1/2) sinc(n/2) */
        sum += 2.0 * hb->c[k];
    }
    for (int k = 0; k < hb->L; k++) {
        hb->c[k] *= 0.5 / sum; /* odd taps sum to 1/2, h[0] = 1/2: unit DC gain */
    }
    return 0;
}

/* A cascade of stages being planned: its input rate, the window's samples and the filters'
 * spread so far at that rate, and the transform length there (the line grid df = fs / n_fft
 * stays). */
typedef struct cascade {
    double fs, n_in, spread;
    size_t n_fft;
} cascade;

/* Stages (into hb) while f_top stays below a quarter of the rate with a transition band of
 * at least min_tr (fraction of the rate), the transform length divides, and the decimated
 * window with the filters' spread still fits in half of it (no wrap-around). Advances c;
 * returns the number of stages. */
static int plan_cascade(cascade *c, double f_top, double min_tr, halfband *hb)
{
    int n = 0;
    while (n < MAX_STAGES && c->n_fft % 2 == 0) {
        const double fp = f_top / c->fs;
        if (0.5 - 2.0 * fp < min_tr || halfband_design(fp, &hb[n]) < 0) {
            break;
        }
        const double n_out = 0.5 * c->n_in;
        const double spread = 0.5 * c->spread + (double)(2 * hb[n].L) + 2.0; /* output rate */
        if (n_out + spread > 0.5 * (double)c->n_fft) {
            break;
        }
        n++;
        c->n_in = n_out;
        c->spread = spread;
        c->n_fft /= 2;
        c->fs *= 0.5;
    }
    return n;
}

/* The split of a bands only result (docs/spectrum.md): the top bands (above f_lo, the upper
 * edge of band RI_SPECTRUM_SPLIT_BAND) from the window decimated by the stages with a
 * transition band of at least SPLIT_MIN_TRANSITION only (a narrower one costs more taps
 * than the transform it halves), on the coarsest grid of at most 2^RI_SPECTRUM_SPLIT_COARSEN
 * times the line spacing that holds it; the low bands on the same lines as without the
 * split, from that window decimated further for f_lo. 0 if there is nothing to gain. */
static int plan_split(window *w, double dt, size_t n_fft)
{
    cascade c = {1.0 / dt, (double)w->n_win, 0.0, n_fft};
    w->f_lo = ri_band_upper(RI_SPECTRUM_SPLIT_BAND);
    w->i_lo = RI_SPECTRUM_SPLIT_BAND;
    if (!(w->f_max > w->f_lo * (1.0 + 1e-12))) {
        return 0;
    }
    const int n_top = plan_cascade(&c, w->f_max, SPLIT_MIN_TRANSITION, w->hb);
    cascade lo = c;
    w->n_lo = plan_cascade(&lo, w->f_lo, MIN_TRANSITION, w->lo);
    w->n_fft_lo = lo.n_fft;
    const double support = c.n_in + 2.0 * c.spread;
    size_t n_hi = c.n_fft;
    for (int h = 0;
         h < RI_SPECTRUM_SPLIT_COARSEN && n_hi % 2 == 0 && support <= 0.5 * (double)n_hi; h++) {
        n_hi /= 2;
    }
    if (n_top == 0 || w->n_lo == 0 || n_hi == c.n_fft) {
        w->n_lo = 0;
        return 0;
    }
    w->n_stages = n_top;
    w->n_fft = c.n_fft;
    w->n_fft_hi = n_hi;
    return 1;
}

/* The stages to f_max (w->n_fft at the record's rate on entry), or the split if asked for
 * and it pays. */
static void plan_stages(window *w, double dt, int split)
{
    const size_t n_fft = w->n_fft;
    if (split && plan_split(w, dt, n_fft)) {
        return;
    }
    cascade c = {1.0 / dt, (double)w->n_win, 0.0, n_fft};
    w->n_stages = plan_cascade(&c, w->f_max, MIN_TRANSITION, w->hb);
    w->n_fft = c.n_fft;
    w->n_fft_hi = w->n_fft;
}

#define STAGE_BLOCK                                                                            \
    256 /* outputs per block of the tap loop (they and their inputs stay in L1) */

/* One stage: in[i] is sample o_in + i (zero outside 0 <= i < n_in: padded with STAGE_PAD
 * zeros on both sides, in points at the first real sample of a buffer with that much
 * room before and after). Writes the outputs y_j = x_{2j}/2 + sum_k c_k (x_{2j-2k-1}
 * + x_{2j+2k+1}) that can be non-zero to out, sets *o_out (index of out[0]); returns
 * their count. Polyphase form: with e_q = x_{2q}, o_q = x_{2q+1} (split into poly, room
 * for n_in + 4 M + 4 doubles), y_j = e_j / 2 + sum_k c_k (o_{j-k-1} + o_{j+k}): for each
 * tap a contiguous multiply-add over a block of outputs, which the compiler vectorises.
 * Every output is summed in the same order (x_{2j}/2, then k = 0, 1, ...) as the direct
 * form, so the results do not depend on the blocking. */
RI_SIMD_CLONES
static size_t halfband_stage(const double *in, long o_in, size_t n_in, const halfband *hb,
                             double *poly, double *out, long *o_out)
{
    const long L = hb->L, M = 2L * hb->L - 1;
    /* j with 2j - M <= o_in + n_in - 1 and 2j + M >= o_in */
    const long j_lo = (long)ceil(0.5 * (double)(o_in - M));
    const long j_hi = (long)floor(0.5 * (double)(o_in + (long)n_in - 1 + M));
    const size_t n_out = (size_t)(j_hi - j_lo + 1), n_q = n_out + 2 * (size_t)L - 1;
    /* phase q holds samples 2 (j_lo - L + q) and 2 (j_lo - L + q) + 1: offsets from in
     * between -(2 M + 1) and n_in - 1 + 2 M, inside the padding */
    const double *x = in + (2 * (j_lo - L) - o_in);
    double *restrict ev = poly, *restrict od = poly + n_q;
    for (size_t q = 0; q < n_q; q++) {
        ev[q] = x[2 * q];
        od[q] = x[2 * q + 1];
    }
    for (size_t b = 0; b < n_out; b += STAGE_BLOCK) {
        const size_t nb = n_out - b < STAGE_BLOCK ? n_out - b : STAGE_BLOCK;
        double *restrict y = out + b;
        const double *e = ev + b + (size_t)L, *o = od + b + (size_t)L;
        for (size_t i = 0; i < nb; i++) {
            y[i] = 0.5 * e[i];
        }
        long k = 0;
        for (; k + 4 <= L;
             k += 4) { /* four taps per pass over y (in the order k, k + 1, ...) */
            const double *c = hb->c + k;
            const double *restrict o0 = o - k - 1, *restrict o1 = o - k - 2;
            const double *restrict o2 = o - k - 3, *restrict o3 = o - k - 4;
            const double *restrict p0 = o + k, *restrict p1 = o + k + 1;
            const double *restrict p2 = o + k + 2, *restrict p3 = o + k + 3;
            for (size_t i = 0; i < nb; i++) {
                double v = y[i] + c[0] * (o0[i] + p0[i]);
                v += c[1] * (o1[i] + p1[i]);
                v += c[2] * (o2[i] + p2[i]);
                y[i] = v + c[3] * (o3[i] + p3[i]);
            }
        }
        if (L - k == 3) { /* the last three taps in one pass (the same order of sums) */
            const double *c = hb->c + k;
            const double *restrict o0 = o - k - 1, *restrict o1 = o - k - 2;
            const double *restrict o2 = o - k - 3;
            const double *restrict p0 = o + k, *restrict p1 = o + k + 1,
                                   *restrict p2 = o + k + 2;
            for (size_t i = 0; i < nb; i++) {
                double v = y[i] + c[0] * (o0[i] + p0[i]);
                v += c[1] * (o1[i] + p1[i]);
                y[i] = v + c[2] * (o2[i] + p2[i]);
            }
            k += 3;
        } else if (L - k == 2) {
            const double *c = hb->c + k;
            const double *restrict o0 = o - k - 1, *restrict o1 = o - k - 2;
            const double *restrict p0 = o + k, *restrict p1 = o + k + 1;
            for (size_t i = 0; i < nb; i++) {
                const double v = y[i] + c[0] * (o0[i] + p0[i]);
                y[i] = v + c[1] * (o1[i] + p1[i]);
            }
            k += 2;
        }
        for (; k < L; k++) {
            const double c = hb->c[k];
            const double *restrict lo = o - k - 1, *restrict hi = o + k;
            for (size_t i = 0; i < nb; i++) {
                y[i] += c * (lo[i] + hi[i]);
            }
        }
    }
    *o_out = j_lo;
    return n_out;
}

static int plan_window(const ri_force_record *rec, const ri_spectrum_opts *o, window *w,
                       ri_error *err)
{
    const double T = o->T > 0.0 ? o->T : RI_SPECTRUM_T_DEFAULT;
    const size_t min_lines = o->min_lines > 0 ? o->min_lines : RI_SPECTRUM_MIN_LINES_DEFAULT;
    w->f_max = o->f_max > 0.0 ? o->f_max : ri_band_upper(RI_BANDS_N - 1);
    if (w->f_max > 0.5 / rec->dt) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "spectrum: sample rate %g Hz too low for bands up to %g Hz (needs "
                            "> %g Hz)",
                            1.0 / rec->dt, w->f_max, 2.0 * w->f_max);
    }
    double j0 = floor((o->t_start - rec->t0) / rec->dt + 0.5);
    double n_req = floor(T / rec->dt + 0.5);
    if (fabs(j0) > 1e12 || n_req > 1e9 || n_req < 1.0) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "spectrum: window of %g s at %g s with dt = %g s", T, o->t_start,
                            rec->dt);
    }
    w->j0 = (long)j0;
    const double tail_tol = o->tail_tol > 0.0 ? o->tail_tol : RI_SPECTRUM_TAIL_TOL_DEFAULT;
    if (window_length(rec, w, (size_t)n_req, tail_tol) < 0) {
        return ri_error_set(err, RI_ERR_NUMERIC, "spectrum: non-finite force sample");
    }
    const double bw0 = ri_band_upper(0) - ri_band_lower(0);
    double n_res = ceil((double)min_lines / (bw0 * rec->dt));
    if (n_res > 1e9) {
        return ri_error_set(err, RI_ERR_INPUT, "spectrum: %zu lines per band at dt = %g s",
                            min_lines, rec->dt);
    }
    size_t need = (size_t)n_res > w->n_win ? (size_t)n_res : w->n_win;
    w->n_fft = ri_fft_good_size(need < 16 ? 16 : need);
    if (w->n_fft == 0) {
        return ri_error_set(err, RI_ERR_INPUT, "spectrum: transform of %zu points", need);
    }
    w->n_fft_hi = w->n_fft;
    if (o->decimate) {
        plan_stages(w, rec->dt, !o->keep_lines);
    }
    return RI_OK;
}

static int reserve(ri_spectrum *ws, size_t n_fft, ri_error *err)
{
    if (n_fft <= ws->cap_fft) {
        return RI_OK;
    }
    for (size_t i = 0; i < 2; i++) {
        ri_fft_free(ws->in[i].x);
        ws->in[i] = (tinput){ri_fft_malloc(sizeof(double) * n_fft), 0, 0, 0};
    }
    ri_fft_free(ws->X);
    ws->X = ri_fft_malloc(sizeof(fftw_complex) * (n_fft / 2 + 1));
    free(ws->R);
    free(ws->P);
    free(ws->P_R);
    ws->R = malloc(sizeof(double complex) * (n_fft / 2 + 1));
    ws->P =
        calloc(n_fft / 2 + 1, sizeof(double)); /* calloc: the analyser cannot follow the fill */
    ws->P_R = calloc(n_fft / 2 + 1, sizeof(double));
    if (ws->in[0].x == NULL || ws->in[1].x == NULL || ws->X == NULL || ws->R == NULL ||
        ws->P == NULL || ws->P_R == NULL) {
        ws->cap_fft = 0;
        return ri_error_set(err, RI_ERR_NOMEM, "spectrum: buffers for %zu points", n_fft);
    }
    ws->cap_fft = n_fft;
    return RI_OK;
}

/* x[m] = f - W on the window (n_win samples), 0 outside the record; returns the mean
 * square over the window (from the window rule's sum unless the window was lengthened), or
 * NaN if a sample is not finite. */
static double fill_window(double *x, const ri_force_record *rec, const window *w)
{
    /* window samples m_lo <= m < m_hi are in the record */
    const long n_win = (long)w->n_win, n = (long)rec->n;
    const long m_lo = w->j0 < 0 ? (-w->j0 < n_win ? -w->j0 : n_win) : 0;
    const long m_hi = n - w->j0 < n_win ? (n - w->j0 > m_lo ? n - w->j0 : m_lo) : n_win;
    memset(x, 0, (size_t)m_lo * sizeof *x);
    const double *f = rec->f, W = rec->W;
    for (long m = m_lo; m < m_hi; m++) {
        x[m] = f[w->j0 + m] - W;
    }
    memset(x + m_hi, 0, (size_t)(n_win - m_hi) * sizeof *x);
    const double sum2 = w->status == RI_OK ? w->e_in : sum_sq(x, w->n_win, 0.0);
    return isfinite(sum2) ? sum2 / (double)w->n_win : NAN;
}

/* Room the decimation scratch needs: the window plus the widest padding on both sides
 * (also the two phases of a stage input: n_in + 4 M + 4 <= n_win + 512). */
static size_t stage_room(const window *w)
{
    return w->n_win + 2 * (size_t)STAGE_PAD + 8;
}

static int reserve_stages(ri_spectrum *ws, size_t n, ri_error *err)
{
    if (n <= ws->cap_stage) {
        return RI_OK;
    }
    for (int i = 0; i < 3; i++) {
        free(ws->stage[i]);
        ws->stage[i] = calloc(n, sizeof(double));
    }
    if (ws->stage[0] == NULL || ws->stage[1] == NULL || ws->stage[2] == NULL) {
        ws->cap_stage = 0;
        return ri_error_set(err, RI_ERR_NOMEM, "spectrum: decimation buffers");
    }
    ws->cap_stage = n;
    return RI_OK;
}

/* Prepares t for an input of n_fft points that writes x[0 .. head) and x[n_fft - tail ..):
 * zeros the rest where the previous input left values (all of it if its length was
 * different). The transform (out of place, FFTW_ESTIMATE) preserves its input. */
static void clear_input(tinput *t, size_t n_fft, size_t head, size_t tail)
{
    if (t->n != n_fft) {
        memset(t->x, 0, n_fft * sizeof *t->x);
    } else {
        const size_t end = n_fft - tail, old_end = n_fft - t->tail; /* [head, end) zero */
        if (t->head > head) {
            memset(t->x + head, 0, ((t->head < end ? t->head : end) - head) * sizeof *t->x);
        }
        if (old_end < end) {
            const size_t from = old_end > head ? old_end : head;
            memset(t->x + from, 0, (end - from) * sizeof *t->x);
        }
    }
    t->n = n_fft;
    t->head = head;
    t->tail = tail;
}

/* The decimated sequence y[0 .. n) (y[i] is sample o + i) as the transform input t of n_fft
 * points, zero elsewhere: a sample j < 0 (before the window start, the filters' spread) goes
 * to x[n_fft + j] (the transform's periodic time axis, the phase reference stays the window
 * start). The planned stages keep n below n_fft (no wrap-around onto the window). */
static void place(tinput *t, size_t n_fft, const double *y, long o, size_t n)
{
    /* the stages start their output before the window (o < 0) and end it after */
    const size_t tail = o < 0 ? (size_t)(-o) : 0, n_neg = tail < n ? tail : n;
    const size_t head = (long)n + o > 0 ? (size_t)((long)n + o) : 0;
    clear_input(t, n_fft, head, tail);
    memcpy(t->x + n_fft - tail, y, n_neg * sizeof *y);
    if (o > 0) {
        memset(t->x, 0, (size_t)o * sizeof *y);
    }
    memcpy(t->x + (o > 0 ? o : 0), y + n_neg, (n - n_neg) * sizeof *y);
}

/* Runs the stages hb[0 .. n_st) on the n samples at ws->stage[*cur] + STAGE_PAD (the first
 * is sample *o), alternating with the other buffer; *cur, *o and *n then give the output. */
static void run_stages(ri_spectrum *ws, const halfband *hb, int n_st, int *cur, long *o,
                       size_t *n)
{
    const size_t pad = STAGE_PAD;
    for (int s = 0; s < n_st; s++) {
        double *in = ws->stage[*cur] + pad, *out = ws->stage[1 - *cur] + pad;
        memset(in - pad, 0, pad * sizeof *in);
        memset(in + *n, 0, pad * sizeof *in);
        long o_out = 0;
        *n = halfband_stage(in, *o, *n, &hb[s], ws->stage[2], out, &o_out);
        *o = o_out;
        *cur = 1 - *cur;
    }
}

/* The transform inputs: the window (decimated by the planned stages) in in[0], and for a
 * split the window decimated further in in[1]. Returns the mean square of the window at
 * the record's rate. */
static double fill_input(ri_spectrum *ws, const ri_force_record *rec, const window *w)
{
    if (w->n_stages == 0) {
        clear_input(&ws->in[0], w->n_fft, w->n_win, 0);
        return fill_window(ws->in[0].x, rec, w);
    }
    int cur = 0;
    long o = 0;
    size_t n = w->n_win;
    const double ms = fill_window(ws->stage[0] + STAGE_PAD, rec, w);
    run_stages(ws, w->hb, w->n_stages, &cur, &o, &n);
    place(&ws->in[0], w->n_fft_hi, ws->stage[cur] + STAGE_PAD, o, n);
    if (w->n_lo > 0) {
        run_stages(ws, w->lo, w->n_lo, &cur, &o, &n);
        place(&ws->in[1], w->n_fft_lo, ws->stage[cur] + STAGE_PAD, o, n);
    }
    return ms;
}

/* ------------------------------------------------------------ eq. (9) */

static int check_model(const ri_eq9_model *m, ri_error *err)
{
    if (m->wheel == NULL || m->track == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "eq. (9): wheel or track model is NULL");
    }
    int rc = ri_wheel_check(m->wheel, err);
    if (rc < 0) {
        return rc;
    }
    if (!(isfinite(m->W) && m->W > 0.0)) {
        return ri_error_set(err, RI_ERR_INPUT, "eq. (9): static load W = %g N", m->W);
    }
    return RI_OK;
}

/* The members alpha depends on: M, K, c (eq. 6), C_H (with W, alpha^C); not the radius. */
static int wheel_equal(const ri_wheel *x, const ri_wheel *y)
{
    return x->M == y->M && x->K == y->K && x->c == y->c && x->C_H == y->C_H;
}

/* A slot is valid for the same wheel, track, load and line spacing (member-wise
 * comparisons of the parameters) and at least n_R lines. */
static int slot_matches(const alpha_slot *sl, const ri_eq9_model *m, size_t n_R, double df)
{
    return sl->n >= n_R && sl->df == df && sl->W == m->W && wheel_equal(&sl->wheel, m->wheel) &&
           ri_rational_equal(&sl->track, m->track);
}

/* (nr + i ni) / (dr + i di) in real arithmetic, Smith's scaling (no overflow of |d|^2),
 * one reciprocal. */
static void real_cdiv(double nr, double ni, double dr, double di, double *qr, double *qi)
{
    if (fabs(dr) >= fabs(di)) {
        const double r = di / dr, inv = 1.0 / (dr + di * r);
        *qr = (nr + ni * r) * inv;
        *qi = (ni - nr * r) * inv;
    } else {
        const double r = dr / di, inv = 1.0 / (dr * r + di);
        *qr = (nr * r + ni) * inv;
        *qi = (ni * r - nr) * inv;
    }
}

/* alpha^W + alpha^C + alpha^R at omega > 0 in real arithmetic (the C99 complex division
 * adds a NaN/inf recovery and a scaling by logb per call: ~14 % of an inventory case).
 * eq. (6) rearranged: alpha^W = -(K - M w^2 + i w c) / (M w^2 (K + i w c))
 * = 1 / (K + i w c) - 1 / (M w^2). eq. (5) at s = i w, h = (b1 s^3 + b2 s^2 + b3 s + b4) /
 * (s^4 + a1 s^3 + a2 s^2 + a3 s + a4): numerator (b4 - b2 w^2) + i (b3 w - b1 w^3),
 * denominator (w^4 - a2 w^2 + a4) + i (a3 w - a1 w^3). Equal to ri_wheel_receptance +
 * alpha_C + ri_rational_eval to rounding (test_spectrum: receptance_real_equals_complex). */
static void total_receptance_at(const ri_wheel *wh, const ri_rational *h, double alpha_C,
                                double omega, double complex *alpha)
{
    const double w2 = omega * omega;
    double wr, wi, tr, ti;
    real_cdiv(1.0, 0.0, wh->K, omega * wh->c, &wr, &wi);
    real_cdiv(h->b[3] - h->b[1] * w2, omega * (h->b[2] - h->b[0] * w2),
              (w2 - h->a[1]) * w2 + h->a[3], omega * (h->a[2] - h->a[0] * w2), &tr, &ti);
    double *a = (double *)alpha; /* C11 6.2.5: a complex is double[2] (re, im) */
    a[0] = wr - 1.0 / (wh->M * w2) + alpha_C + tr;
    a[1] = wi + ti;
}

/* The slot for the model and line grid: a matching one (*reused = 1), else the least
 * recently used one filled with alpha^W + alpha^C + alpha^R on lines 0 ... n_R - 1 (line
 * 0: the wheel mass makes it infinite). NULL if out of memory. */
static const alpha_slot *total_receptance(ri_spectrum *ws, const ri_eq9_model *m, size_t n_R,
                                          double df, int *reused)
{
    alpha_slot *sl = &ws->slot[0];
    for (size_t i = 0; i < RI_SPECTRUM_ALPHA_SLOTS; i++) {
        if (slot_matches(&ws->slot[i], m, n_R, df)) {
            ws->slot[i].used = ++ws->stamp;
            *reused = 1;
            return &ws->slot[i];
        }
        sl = ws->slot[i].used < sl->used ? &ws->slot[i] : sl;
    }
    *reused = 0;
    if (n_R > sl->cap) {
        free(sl->alpha);
        free(sl->alpha2);
        sl->alpha = malloc(sizeof(double complex) * n_R);
        sl->alpha2 = malloc(sizeof(double) * n_R);
        sl->cap = sl->alpha != NULL && sl->alpha2 != NULL ? n_R : 0;
        sl->n = 0;
        if (sl->cap == 0) {
            return NULL;
        }
    }
    const double alpha_C = 1.0 / ri_hertz_stiffness(m->wheel, m->W);
    sl->alpha[0] = INFINITY;
    sl->alpha2[0] = INFINITY;
    for (size_t k = 1; k < n_R; k++) {
        total_receptance_at(m->wheel, m->track, alpha_C, two_pi * (double)k * df,
                            &sl->alpha[k]);
        sl->alpha2[k] = line_power(sl->alpha, k);
    }
    sl->wheel = *m->wheel;
    sl->track = *m->track;
    sl->W = m->W;
    sl->df = df;
    sl->n = n_R;
    sl->used = ++ws->stamp;
    return sl;
}

/* eq. (9), R = -F alpha, on lines 1 ... n_R - 1 (line 0: R = 0) in real arithmetic (the C99
 * complex product adds a NaN/inf recovery test per line that finite lines never need). */
static void roughness_lines(ri_spectrum *ws, const double complex *alpha, size_t n_R)
{
    ws->R[0] = 0.0;
    for (size_t k = 1; k < n_R; k++) {
        const double xr = creal(ws->X[k]), xi = cimag(ws->X[k]);
        const double ar = creal(alpha[k]), ai = cimag(alpha[k]);
        double *R = (double *)&ws->R[k]; /* C11 6.2.5: a complex is double[2] (re, im) */
        R[0] = -(xr * ar - xi * ai);
        R[1] = -(xr * ai + xi * ar);
    }
}

/* P_k = |X_k|^2 for k < n, two lines per step. */
static void line_powers(const double complex *X, size_t n, double *P)
{
    const double *x = (const double *)X; /* C11 6.2.5: re, im */
    size_t k = 0;
    for (; k + 2 <= n; k += 2) {
        pair a, b;
        memcpy(&a, x + 2 * k, sizeof a);
        memcpy(&b, x + 2 * k + 2, sizeof b);
        a *= a;
        b *= b;
        const pair lo = {a[0], b[0]}, hi = {a[1], b[1]};
        const pair p = lo + hi;
        memcpy(P + k, &p, sizeof p);
    }
    for (; k < n; k++) {
        P[k] = line_power(X, k);
    }
}

/* The roughness part of the result on the bands b: alpha (cached), |R|^2 = |X|^2 |alpha|^2
 * per line (line 0: 0) and its band levels (gain: F^2 / X^2), R itself if keep_lines (X
 * holds F then). RI_ERR_NOMEM if alpha has no room. */
static int roughness(ri_spectrum *ws, const ri_eq9_model *m, size_t n_R, double df, double gain,
                     int keep_lines, int cubic, ri_band_range b, ri_spectrum_result *res,
                     ri_error *err)
{
    const alpha_slot *sl = total_receptance(ws, m, n_R, df, &res->alpha_reused);
    if (sl == NULL) {
        return ri_error_set(err, RI_ERR_NOMEM, "spectrum: receptance of %zu lines", n_R);
    }
    ws->P_R[0] = 0.0;
    for (size_t k = 1; k < n_R; k++) {
        ws->P_R[k] = ws->P[k] * sl->alpha2[k];
    }
    res->alpha = sl->alpha;
    res->n_R = n_R;
    if (keep_lines) {
        roughness_lines(ws, sl->alpha, n_R);
        res->R = ws->R;
    }
    power_to_bands(ws->P_R, n_R, df, res->T, gain * 1e12, cubic, b, res->L_R); /* dB re 1 um */
    return RI_OK;
}

static void clear_result(ri_spectrum_result *res)
{
    *res = (ri_spectrum_result){0};
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        res->L_F[i] = res->L_R[i] = NAN;
    }
}

/* One line grid of the result: the transform of `in` (n_fft points at the rate 1 / dt_x),
 * its lines up to f_top (all lines if not decimated) and the levels of F and R_eq on the
 * bands b. */
typedef struct grid {
    tinput *in;
    size_t n_fft;
    double dt_x, f_top;
    int decimated, cubic; /* cubic: the fourth-order band integral */
    ri_band_range b;
} grid;

/* The grid's bands into res (and res->n_fft, n_lines, df, F, R, alpha, n_R of it). */
static int grid_bands(ri_spectrum *ws, const grid *g, const ri_eq9_model *model, int keep_lines,
                      ri_spectrum_result *res, ri_error *err)
{
    fftw_plan plan = ri_fft_plan(RI_FFT_R2C, g->n_fft);
    if (plan == NULL) {
        return ri_error_set(err, RI_ERR_NOMEM, "spectrum: no FFTW plan for %zu points",
                            g->n_fft);
    }
    fftw_execute_dft_r2c(plan, g->in->x, ws->X);
    const size_t n_lines = g->n_fft / 2 + 1;
    const double df = 1.0 / ((double)g->n_fft * g->dt_x);
    /* lines the bands read: up to f_top (and one more) when decimated, else all */
    const double k_top = ceil(g->f_top / df) + 1.0 + g->cubic;
    const size_t n_R = k_top + 1.0 < (double)n_lines ? (size_t)k_top + 1 : n_lines;
    const size_t n_used = g->decimated ? n_R : n_lines;
    double gain = g->dt_x * g->dt_x; /* |F|^2 = dt_x^2 |X|^2 */
    if (keep_lines) {
        double *x = (double *)ws->X; /* C11 6.2.5: re, im */
        for (size_t i = 0; i < 2 * n_lines; i++) {
            x[i] *= g->dt_x; /* F(f_k) = dt X_k, N s */
        }
        res->F = ws->X;
        gain = 1.0;
    }
    line_powers(ws->X, n_used, ws->P);
    res->n_fft = g->n_fft;
    res->n_lines = n_lines;
    res->df = df;
    power_to_bands(ws->P, n_used, df, res->T, gain, g->cubic, g->b, res->L_F);
    for (size_t i = g->b.lo; i <= g->b.hi && g->decimated; i++) {
        if (ri_band_upper(i) > g->f_top * (1.0 + 1e-12)) {
            res->L_F[i] = NAN; /* above the decimation's passband */
        }
    }
    return model != NULL
               ? roughness(ws, model, n_R, df, gain, keep_lines, g->cubic, g->b, res, err)
               : RI_OK;
}

/* ri_spectrum_compute (static: clang 14 emits no plain symbol for a multiversioned external
 * function). */
RI_SIMD_CLONES_FLAT static int spectrum_compute(ri_spectrum *ws, const ri_force_record *rec,
                                                const ri_spectrum_opts *o,
                                                const ri_eq9_model *model,
                                                ri_spectrum_result *res, ri_error *err)
{
    if (ws == NULL || res == NULL) {
        return ri_error_set(err, RI_ERR_NULL, "spectrum: workspace or result is NULL");
    }
    clear_result(res);
    window w = {0};
    int rc = check_inputs(rec, o, err);
    if (rc >= 0 && model != NULL) {
        rc = check_model(model, err);
    }
    if (rc >= 0) {
        rc = plan_window(rec, o, &w, err);
    }
    if (rc >= 0) {
        rc = reserve(ws, w.n_fft, err);
    }
    if (rc >= 0 && w.n_stages > 0) {
        rc = reserve_stages(ws, stage_room(&w), err);
    }
    if (rc < 0) {
        return rc;
    }
    const double ms = fill_input(ws, rec, &w);
    if (!isfinite(ms)) {
        return ri_error_set(err, RI_ERR_NUMERIC, "spectrum: non-finite force sample");
    }
    const double dt = rec->dt;
    res->T = (double)w.n_win * dt;
    res->t_w = rec->t0 + (double)w.j0 * dt;
    res->dt = dt;
    res->n_win = w.n_win;
    res->n_stages = w.n_stages;
    res->ms_F = ms;
    res->ms_dropped = w.e_dropped / (double)w.n_win;
    const ri_band_range all = ri_band_range_all();
    grid top = {&ws->in[0], w.n_fft_hi, ldexp(dt, w.n_stages), w.f_max, w.n_stages > 0,
                w.n_lo > 0, all};
    if (w.n_lo > 0) {
        const grid low = {&ws->in[1], w.n_fft_lo, ldexp(dt, w.n_stages + w.n_lo), w.f_lo, 1,
                          0,          {0, w.i_lo}};
        rc = grid_bands(ws, &low, model, 0, res, err);
        if (rc < 0) {
            return rc;
        }
        res->n_fft_low = res->n_fft;
        res->n_stages_low = w.n_lo;
        res->df_low = res->df;
        top.b.lo = w.i_lo + 1;
    }
    rc = grid_bands(ws, &top, model, o->keep_lines, res, err);
    return rc < 0 ? rc : w.status;
}

int ri_spectrum_compute(ri_spectrum *ws, const ri_force_record *rec, const ri_spectrum_opts *o,
                        const ri_eq9_model *model, ri_spectrum_result *res, ri_error *err)
{
    return spectrum_compute(ws, rec, o, model, res, err);
}
