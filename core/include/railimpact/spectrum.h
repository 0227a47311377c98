/* railimpact/spectrum.h — one-third-octave bands, A-weighting, force spectrum,
 * equivalent roughness (eq. 9) and level arithmetic.
 *
 * Bands: the 24 base-ten one-third-octave bands of IEC 61260-1:2014 from 50 Hz to 10 kHz
 * (band numbers x = -13 ... +10 relative to 1 kHz), index i = 0 ... 23:
 *   exact centre  f_m = 1000 * 10^(x/10) Hz,   edges f_m * 10^(-1/20), f_m * 10^(+1/20),
 *   nominal label 50, 63, 80, 100, 125, 160, ... 8000, 10000 Hz (IEC 61260-1 Annex E).
 * A-weighting: IEC 61672-1:2013 closed form, normalised to 0 dB at 1 kHz, evaluated at the
 * exact centre.
 *
 * Spectral levels (definitions in docs/spectrum.md): for a record x(t) over a window of
 * length T, X(f) = int_window x(t) e^{-i 2 pi f (t - t_w)} dt and the band level is
 *   L_i = 10 lg( (2/T) int_{f_lo,i}^{f_hi,i} |X(f)|^2 df / x_ref^2 ),
 * so the bands sum to the mean square of x over T (Parseval). x_ref = 1 N for force,
 * 1 um for roughness. Levels are mean-square-over-T levels (rms over the window). */
#ifndef RAILIMPACT_SPECTRUM_H
#define RAILIMPACT_SPECTRUM_H

#include <complex.h>
#include <stddef.h>

#include "railimpact/status.h"
#include "railimpact/track.h"
#include "railimpact/wheel.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- bands */

#define RI_BANDS_N 24         /* one-third-octave bands 50 Hz ... 10 kHz */
#define RI_BAND_X_FIRST (-13) /* IEC band number of band 0 (50 Hz) */

/* Inclusive range of band indices [lo, hi], 0 <= lo <= hi < RI_BANDS_N. */
typedef struct ri_band_range {
    size_t lo, hi;
} ri_band_range;

/* All 24 bands. */
ri_band_range ri_band_range_all(void);

size_t ri_bands_count(void); /* RI_BANDS_N */

/* For 0 <= i < RI_BANDS_N (NaN otherwise): exact centre, lower and upper edges, nominal
 * label, all Hz, and the A-weighting at the exact centre, dB. */
double ri_band_centre(size_t i);
double ri_band_lower(size_t i);
double ri_band_upper(size_t i);
double ri_band_nominal(size_t i);
double ri_band_a_weight(size_t i);

/* IEC 61672-1 A-weighting A(f), dB (0 dB at 1 kHz), for f > 0 Hz; -inf at f = 0. */
double ri_a_weighting(double f_hz);

/* Band whose exact centre is within 2 % of f_hz (so 50, 63, 10000 or the exact values
 * are accepted). RI_ERR_INPUT if f_hz is not a band of 50 Hz ... 10 kHz. */
int ri_band_index(double f_hz, size_t *i, ri_error *err);

/* Band range from the request field bands_hz: [lo_hz, hi_hz] (e.g. [50, 10000]); both
 * must be band frequencies as for ri_band_index and lo_hz <= hi_hz. */
int ri_band_range_from_hz(double lo_hz, double hi_hz, ri_band_range *r, ri_error *err);

/* ---------------------------------------------------------------- wavelength bands */

/* CNOSSOS-EU wavelength grid (Delegated Directive (EU) 2021/1226, Tables G-1b, G-2, G-4):
 * 35 one-third-octave bands 2000 mm ... 0.8 mm, index j = 0 ... 34,
 * exact centre lambda_j = 10^((33 - j)/10) mm, edges lambda_j * 10^(-+1/20). */
#define RI_WAVEBANDS_N 35

/* For 0 <= j < RI_WAVEBANDS_N (NaN otherwise): exact centre, nominal label, metres. */
double ri_waveband_centre(size_t j);
double ri_waveband_nominal(size_t j);

/* Energy-conserving resampling of band levels between wavelength and frequency bands at
 * speed V (m/s), f = V / lambda. Each source band's energy 10^(L/10) is spread uniformly
 * in log-frequency over the source band; each target band collects the energy of the
 * overlapping parts (docs/spectrum.md). Levels in dB, any common reference.
 *
 * wave -> freq: fills L_f[i] for i in r (other entries untouched) from L_lambda[0..34].
 * freq -> wave: fills L_lambda[j] for j in [j_lo, j_hi] from L_f[i], i in rf.
 * RI_ERR_INPUT if a requested target band is not fully covered by the source bands at
 * this speed (the message gives the speed range that would cover it). */
int ri_wave_to_freq_bands(const double L_lambda[RI_WAVEBANDS_N], double V, ri_band_range r,
                          double L_f[RI_BANDS_N], ri_error *err);
int ri_freq_to_wave_bands(const double L_f[RI_BANDS_N], ri_band_range rf, double V, size_t j_lo,
                          size_t j_hi, double L_lambda[RI_WAVEBANDS_N], ri_error *err);

/* ---------------------------------------------------------------- level arithmetic */

/* Energetic sum 10 lg sum_k 10^(L_k / 10), dB; -inf for n = 0. */
double ri_level_sum(const double *L, size_t n);

/* A-weighted overall level L_A = 10 lg sum_{i in r} 10^((L_i + A_i)/10), L indexed by
 * band (L[RI_BANDS_N]). */
double ri_level_a_weighted(const double L[RI_BANDS_N], ri_band_range r);

/* Equivalent continuous level for joints every d metres passed at speed V (m/s), from the
 * level L_T averaged over the window T (s): L_eq = L_T + 10 lg(T V / d). */
double ri_level_eq_joints(double L_T, double T, double V, double d);

/* Line spectrum -> band levels: (2/T) int_{f_a}^{f_b} |X(f)|^2 df, trapezoidal on the
 * lines X[k] at f = k df (k = 0 ... n-1), with |X|^2 interpolated linearly at f_a and
 * f_b; 0 <= f_a <= f_b <= (n-1) df (clamped). Units of X^2 / s^2 * s, i.e. mean square. */
double ri_lines_mean_square(const double complex *X, size_t n, double df, double T, double f_a,
                            double f_b);

/* L[i] = 10 lg(ri_lines_mean_square(X, band i) / x_ref^2) for all 24 bands (bands
 * above the last line get the part that is covered; -inf if nothing). */
void ri_lines_to_bands(const double complex *X, size_t n, double df, double T, double x_ref,
                       double L[RI_BANDS_N]);

/* ---------------------------------------------------------------- force spectrum */

#define RI_SPECTRUM_T_DEFAULT 0.125       /* s, the paper's window (section 4) */
#define RI_SPECTRUM_TAIL_TOL_DEFAULT 1e-3 /* energy fraction a window may leave out */
#define RI_SPECTRUM_MIN_LINES_DEFAULT 15  /* lines in the 50 Hz band (zero padding) */

/* The contact force record: uniform samples f[k] at t = t0 + k dt. Borrowed. */
typedef struct ri_force_record {
    const double *f; /* N, n samples */
    size_t n;
    double dt; /* s, > 0 */
    double t0; /* s */
    double W;  /* static load, N: the dynamic force is f - W */
} ri_force_record;

typedef struct ri_spectrum_opts {
    double T;         /* window, s (RI_SPECTRUM_T_DEFAULT if 0) */
    double t_start;   /* window start, s, on the record's clock */
    size_t min_lines; /* minimum number of lines in the 50 Hz band (default if 0) */
    double f_max;     /* highest frequency needed, Hz (0: upper edge of the 10 kHz band,
                       * 11.22 kHz). The record's Nyquist frequency must reach it, and
                       * R_eq is evaluated up to it. Use ri_band_upper(range.hi). */
    double tail_tol;  /* window rule: the window is lengthened beyond T only to keep all
                       * but this fraction of the record's dynamic energy (default if 0) */
    int decimate;     /* 1: low-pass and halve the rate by half-band stages while f_max
                       * stays below a quarter of the rate, before the transform (same
                       * line grid, n_fft divided by the factor; the lines and the force
                       * levels above f_max are then NaN-free but not meaningful: L_F above
                       * f_max is NaN). 0: the window is transformed at the record's rate
                       * (lines up to its Nyquist frequency, exact Parseval). */
    int keep_lines;   /* 1: res.F and res.R hold the per-line spectra; 0: only the band
                       * levels (res.F, res.R NULL; the API), split if decimated (see
                       * RI_SPECTRUM_SPLIT_BAND) */
} ri_spectrum_opts;

/* Bands only (opts.keep_lines = 0, opts.decimate = 1; docs/spectrum.md §2): the bands up to
 * the upper edge of band RI_SPECTRUM_SPLIT_BAND (1 kHz) are integrated on the lines of
 * min_lines, from the window decimated further (to that band's edge); those above on lines
 * up to 2^RI_SPECTRUM_SPLIT_COARSEN times farther apart (a shorter transform of the window
 * after the stages with a wide transition band), by the fourth-order rule (the integral of
 * the piecewise cubic interpolant of the line powers instead of the trapezoid). */
#define RI_SPECTRUM_SPLIT_BAND 13
#define RI_SPECTRUM_SPLIT_COARSEN 2

/* Passband flatness of the decimation (opts.decimate): every stage deviates from unit
 * gain by at most this (relative amplitude) below f_max, and attenuates by at least
 * RI_SPECTRUM_DECIM_STOP_DB what would fold back below f_max. */
#define RI_SPECTRUM_DECIM_RIPPLE 1e-5
#define RI_SPECTRUM_DECIM_STOP_DB 100.0

/* T = 0.125 s, t_start = 0, min_lines = RI_SPECTRUM_MIN_LINES_DEFAULT, f_max = 0,
 * tail_tol = RI_SPECTRUM_TAIL_TOL_DEFAULT, decimate = 0, keep_lines = 1. */
void ri_spectrum_opts_default(ri_spectrum_opts *o);

/* The linear models of eq. (9), the same as the time-domain ones. Borrowed. */
typedef struct ri_eq9_model {
    const ri_wheel *wheel;    /* alpha^W = ri_wheel_receptance, eq. (6) */
    const ri_rational *track; /* alpha^R = H_r(i omega), eq. (5) */
    double W;                 /* static load for alpha^C = 1 / k_H(W), N */
} ri_eq9_model;

/* Results. Arrays are owned by the workspace: valid until the next compute call on it or
 * ri_spectrum_free. */
typedef struct ri_spectrum_result {
    double T;          /* window used, s (>= requested T; longer when RI_WINDOW_EXTENDED) */
    double t_w;        /* time of the first window sample, s (the phase reference) */
    double dt;         /* s */
    size_t n_win;      /* samples in the window, T = n_win dt */
    size_t n_fft;      /* transform length after zero padding (at the decimated rate) */
    int n_stages;      /* half-band decimation stages (rate / 2^n_stages transformed) */
    size_t n_lines;    /* lines k = 0 ... n_fft/2, f_k = k df */
    double df;         /* Hz, 1 / (n_fft dt 2^n_stages) */
    double ms_F;       /* mean square of f - W over the window, N^2 (time domain) */
    double ms_dropped; /* sum of (f - W)^2 dt after the window / T, N^2 (<= tail_tol of all) */
    double L_F[RI_BANDS_N]; /* force band levels, dB re 1 N */
    double L_R[RI_BANDS_N]; /* equivalent roughness band levels, dB re 1 um (NaN if no model) */
    /* F(f_k), N s, n_lines (borrowed from the workspace; NULL if opts.keep_lines = 0) */
    const double complex *F;
    size_t n_R; /* lines of R and alpha: k = 0 ... n_R - 1 (just above f_max) */
    /* R_eq(f_k), m s, R[0] = 0 (NULL if no model or opts.keep_lines = 0) */
    const double complex *R;
    /* alpha^W + alpha^C + alpha^R at f_k, m/N, alpha[0] = inf (NULL if no model) */
    const double complex *alpha;
    int alpha_reused; /* 1: alpha came from the workspace's receptance cache */
    /* bands only split (opts.keep_lines = 0 and opts.decimate): the bands up to the upper
     * edge of band RI_SPECTRUM_SPLIT_BAND from a transform of n_fft_low points after
     * n_stages_low further stages, on lines df_low apart; n_fft, df, n_R and alpha above
     * are then those of the bands above it. n_fft_low = 0: no split. */
    size_t n_fft_low;
    int n_stages_low;
    double df_low;
} ri_spectrum_result;

/* Distinct (wheel, track, W, line spacing) receptances a workspace keeps (least recently
 * used replaced): an inventory's train types alternate between a few wheels and loads. */
#define RI_SPECTRUM_ALPHA_SLOTS 8

typedef struct ri_spectrum ri_spectrum; /* per-worker workspace; not shared between threads */

int ri_spectrum_new(ri_spectrum **out, ri_error *err);
void ri_spectrum_free(ri_spectrum **p); /* NULLs *p; NULL and *p == NULL allowed */

/* Force spectrum and, if model != NULL, the equivalent roughness of eq. (9).
 * Band levels whose band is not covered by the lines are NaN (L_R above f_max).
 * Window: [t_w, t_w + T) with t_w the sample nearest t_start; samples before t0 or after
 * the record count as f = W (the force has settled). If the record after t_start + T holds
 * more than tail_tol of the record's dynamic energy (sum of (f - W)^2 from t_w on), the
 * window is lengthened just enough to keep all but tail_tol of it and RI_WINDOW_EXTENDED
 * (> 0) is returned; the levels are then averages over the longer T. What is left out
 * is reported as ms_dropped.
 * rec, o and model are borrowed; res is filled (its arrays borrowed from ws). */
int ri_spectrum_compute(ri_spectrum *ws, const ri_force_record *rec, const ri_spectrum_opts *o,
                        const ri_eq9_model *model, ri_spectrum_result *res, ri_error *err);

/* Sampling: the top band's upper edge is 11.22 kHz; records should be sampled at
 * >= RI_SPECTRUM_FS_MIN (2 x 11.22 kHz) and by default at RI_SPECTRUM_FS_DEFAULT. */
#define RI_SPECTRUM_FS_MIN 22440.0
#define RI_SPECTRUM_FS_DEFAULT 100000.0

#ifdef __cplusplus
}
#endif
#endif
