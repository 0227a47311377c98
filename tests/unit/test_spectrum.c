/* Force spectrum and equivalent roughness (railimpact/spectrum.h, section 4 end and
 * eq. 9): Parseval, tones, a half-sine pulse against its analytic Fourier transform, the
 * band integration against the exact integral of the continuous spectrum (padding
 * convergence), the window rule, the eq. (9) round trip through c2r, and thread use. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <complex.h>
#include <fftw3.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "railimpact/joint.h"
#include "railimpact/sim.h"
#include "railimpact/spectrum.h"
#include "ri_test_util.h"

static const double pi = 3.14159265358979323846;
static const double W0 = 1e5; /* static load, N */

/* A record of n samples at rate fs starting at t0 with f = W0 + g(t). */
typedef double (*signal_fn)(double t, const double *p);

static double *make_record(signal_fn g, const double *p, size_t n, double fs, double t0)
{
    double *f = malloc(n * sizeof *f);
    assert_non_null(f);
    for (size_t k = 0; k < n; k++) {
        f[k] = W0 + g(t0 + (double)k / fs, p);
    }
    return f;
}

static double sine(double t, const double *p)
{
    return p[0] * sin(2 * pi * p[1] * t);
}

static double half_sine(double t, const double *p)
{
    return (t >= 0.0 && t <= p[1]) ? p[0] * sin(pi * t / p[1]) : 0.0;
}

/* Blackman-Harris window over [0, T) times a sum of three tones (p: T, f1, f2, f3). */
static double windowed_tones(double t, const double *p)
{
    const double T = p[0];
    if (t < 0.0 || t >= T) {
        return 0.0;
    }
    const double x = 2 * pi * t / T;
    const double w = 0.35875 - 0.48829 * cos(x) + 0.14128 * cos(2 * x) - 0.01168 * cos(3 * x);
    return w * (3e3 * sin(2 * pi * p[1] * t) + 2e3 * sin(2 * pi * p[2] * t) +
                1e3 * sin(2 * pi * p[3] * t));
}

/* Zero-mean smooth pulse, band-limited well inside 11.2 kHz: derivative of a Gaussian
 * (sigma = 0.2 ms: spectrum ~ f exp(-2 pi^2 sigma^2 f^2), 1e-40 of its peak at 11 kHz). */
static double gauss_doublet(double t, const double *p)
{
    const double u = (t - p[1]) / p[2];
    return p[0] * u * exp(-0.5 * u * u);
}

static ri_spectrum_result run(ri_spectrum *ws, const double *f, size_t n, double fs, double t0,
                              double t_start, size_t min_lines, const ri_eq9_model *m,
                              int expect)
{
    ri_force_record rec = {f, n, 1.0 / fs, t0, W0};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.t_start = t_start;
    if (min_lines) {
        o.min_lines = min_lines;
    }
    ri_spectrum_result res;
    ri_error err = {0, ""};
    int rc = ri_spectrum_compute(ws, &rec, &o, m, &res, &err);
    if (rc != expect) {
        print_error("rc %d (%s)\n", rc, err.msg);
    }
    assert_int_equal(rc, expect);
    return res;
}

static double band_ms(const ri_spectrum_result *r, size_t i)
{
    return pow(10, r->L_F[i] / 10);
}

/* Exact (2/T) int_{fa}^{fb} |F|^2 df of the sampled record F(f) = dt sum x_n e^{-i2pi f n dt}
 * through its autocorrelation: |F|^2 = dt^2 (r_0 + 2 sum_l r_l cos(2 pi f l dt)). */
static double exact_band_ms(const double *x, size_t n, double dt, double T, double fa,
                            double fb)
{
    double s = 0.0;
    for (size_t l = 0; l < n; l++) {
        double r = 0.0;
        for (size_t m = 0; m + l < n; m++) {
            r += x[m] * x[m + l];
        }
        if (l == 0) {
            s += r * (fb - fa);
        } else {
            const double ld = (double)l;
            s += 2.0 * r * (sin(2 * pi * fb * ld * dt) - sin(2 * pi * fa * ld * dt)) /
                 (2 * pi * ld * dt);
        }
    }
    return 2.0 / T * dt * dt * s;
}

/* Parseval over all lines (trapezoid 0 ... Nyquist) equals the time-domain mean square,
 * for any signal; a signal band-limited inside 50 Hz-10 kHz puts it all in the 24 bands. */
static void parseval(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = 50000.0, T = 0.125;
    const size_t n = 6250;
    /* an arbitrary (pseudo-random) signal */
    double *f = malloc(n * sizeof *f);
    uint64_t s = 12345;
    double ms = 0.0;
    for (size_t k = 0; k < n; k++) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        double v = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * 2e4;
        f[k] = W0 + v;
        ms += v * v / (double)n;
    }
    ri_spectrum_result r = run(ws, f, n, fs, 0.0, 0.0, 0, NULL, RI_OK);
    assert_true(fabs(r.T - T) < 1e-12);
    assert_true(fabs(r.ms_F / ms - 1.0) < 1e-12);
    double all = ri_lines_mean_square(r.F, r.n_lines, r.df, r.T, 0.0, 0.5 * fs);
    assert_true(fabs(all / ms - 1.0) < 1e-9);
    /* lines against a direct DFT: F(f_k) = dt sum_m x_m e^{-i 2 pi f_k m dt} */
    const size_t lines[] = {0, 1, 66, 1311, 14700, r.n_lines - 1};
    for (size_t q = 0; q < sizeof lines / sizeof lines[0]; q++) {
        double complex d = 0.0;
        for (size_t m = 0; m < n; m++) {
            d += (f[m] - W0) *
                 cexp(-I * 2 * pi * (double)lines[q] * (double)m / (double)r.n_fft);
        }
        d *= 1.0 / fs;
        assert_true(cabs(r.F[lines[q]] - d) < 1e-9 * (cabs(d) + 1e-3 * sqrt(ms) * r.T));
    }
    /* the bands of a contiguous split add up */
    double split = ri_lines_mean_square(r.F, r.n_lines, r.df, r.T, 0.0, 1234.567) +
                   ri_lines_mean_square(r.F, r.n_lines, r.df, r.T, 1234.567, 0.5 * fs);
    assert_true(fabs(split / ms - 1.0) < 1e-9);
    free(f);

    const double p[4] = {T, 200.0, 1000.0, 5000.0};
    f = make_record(windowed_tones, p, n, fs, 0.0);
    r = run(ws, f, n, fs, 0.0, 0.0, 0, NULL, RI_OK);
    double sum = 0.0;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        sum += band_ms(&r, i);
    }
    assert_true(fabs(sum / r.ms_F - 1.0) < 1e-6);
    free(f);
    ri_spectrum_free(&ws);
    assert_null(ws);
}

/* A sin(2 pi f0 t) with 125 cycles in T = 0.125 s: its band holds A^2/2 less the leakage
 * of the rectangular window, about (1/(pi^2 T)) (1/(f0 - f_lo) + 1/(f_hi - f0)) = 1.4 %
 * (-0.06 dB) at 1 kHz: tolerance 0.1 dB. The level of every band agrees with the exact
 * integral of the sampled record's continuous spectrum to 0.01 dB (padding converged). */
static void pure_tone(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = 50000.0, A = 5e3, T = 0.125;
    const size_t n = 6250;
    const double p[2] = {A, 1000.0};
    double *f = make_record(sine, p, n, fs, 0.0);
    ri_spectrum_result r = run(ws, f, n, fs, 0.0, 0.0, 0, NULL, RI_OK);
    assert_true(fabs(r.ms_F - A * A / 2) < 1e-6 * A * A);
    assert_true(fabs(r.L_F[13] - 10 * log10(A * A / 2)) < 0.1);
    assert_true(r.L_F[13] < 10 * log10(A * A / 2)); /* leakage only removes energy */
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        if (i != 13) {
            assert_true(r.L_F[i] < r.L_F[13] - 20.0);
        }
    }
    double *x = malloc(n * sizeof *x);
    for (size_t k = 0; k < n; k++) {
        x[k] = f[k] - W0;
    }
    for (size_t i = 8; i <= 18; i++) {
        double e = exact_band_ms(x, n, 1 / fs, T, ri_band_lower(i), ri_band_upper(i));
        assert_true(fabs(r.L_F[i] - 10 * log10(e)) < 0.01);
    }
    free(x);
    free(f);
    ri_spectrum_free(&ws);
}

/* A tone on the edge between the 1 kHz and 1.25 kHz bands splits in halves: each band
 * within 0.15 dB of ms/2 (leakage beyond the far edges and the unequal widths), the two
 * bands together within 0.1 dB of the mean square. */
static void tone_between_bands(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = 50000.0, A = 5e3;
    const size_t n = 6250;
    const double p[2] = {A, ri_band_upper(13)};
    double *f = make_record(sine, p, n, fs, 0.0);
    ri_spectrum_result r = run(ws, f, n, fs, 0.0, 0.0, 0, NULL, RI_OK);
    const double half = 10 * log10(r.ms_F / 2);
    assert_true(fabs(r.L_F[13] - half) < 0.15);
    assert_true(fabs(r.L_F[14] - half) < 0.15);
    assert_true(fabs(r.L_F[13] - r.L_F[14]) < 0.1);
    assert_true(fabs(10 * log10(band_ms(&r, 13) + band_ms(&r, 14)) - 10 * log10(r.ms_F)) < 0.1);
    free(f);
    ri_spectrum_free(&ws);
}

/* Half-sine pulse P sin(pi t / tau), 0 <= t <= tau: |F(f)| = (2 P tau / pi) |cos(pi f tau)| /
 * |1 - 4 f^2 tau^2|. Band levels from the record sampled at 100 kHz agree with the analytic
 * band integrals (Simpson, 2000 panels per band) within the sampling error of a signal with
 * kinks: its 1/f^2 tail aliases back as F_s(f) = sum_m F(f + m fs), a relative amplitude
 * error of at most sum_{m != 0} (f/(m fs))^2 = (pi^2/3)(f/fs)^2 (Euler-Maclaurin gives the
 * same). Tolerance: 20 lg(1 + 1.2 (pi^2/3)(f_hi/fs)^2) + 0.005 dB, i.e. 0.007 dB at 50 Hz,
 * 0.025 dB at 1 kHz, 0.50 dB in the 10 kHz band. */
static double half_sine_F2(double fr, double P, double tau)
{
    double d = 1 - 4 * fr * fr * tau * tau;
    double num = cos(pi * fr * tau);
    if (fabs(d) < 1e-9) { /* removable singularity at f = 1/(2 tau): |F| = P tau / 2 */
        return P * P * tau * tau / 4;
    }
    double a = 2 * P * tau / pi * num / d;
    return a * a;
}

static void half_sine_pulse(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = 100000.0, P = 3e5, tau = 2.3e-3, t_on = 0.04;
    const size_t n = 12500; /* 0.125 s */
    const double p[2] = {P, tau};
    double *f = malloc(n * sizeof *f);
    for (size_t k = 0; k < n; k++) {
        f[k] = W0 + half_sine((double)k / fs - t_on, p);
    }
    ri_spectrum_result r = run(ws, f, n, fs, 0.0, 0.0, 0, NULL, RI_OK);
    /* time domain: mean square P^2 tau / (2 T) */
    assert_true(fabs(r.ms_F / (P * P * tau / (2 * 0.125)) - 1.0) < 1e-6);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        const double a = ri_band_lower(i), b = ri_band_upper(i);
        const int m = 2000;
        double s = half_sine_F2(a, P, tau) + half_sine_F2(b, P, tau);
        for (int k = 1; k < m; k++) {
            s += (k % 2 ? 4 : 2) * half_sine_F2(a + (b - a) * k / m, P, tau);
        }
        const double ms = 2.0 / 0.125 * s * (b - a) / (3.0 * m);
        const double q = ri_band_upper(i) / fs;
        const double tol = 20 * log10(1 + 1.2 * pi * pi / 3 * q * q) + 0.005;
        if (fabs(r.L_F[i] - 10 * log10(ms)) >= tol) {
            print_error("band %zu: %.4f vs %.4f dB\n", i, r.L_F[i], 10 * log10(ms));
        }
        assert_true(fabs(r.L_F[i] - 10 * log10(ms)) < tol);
    }
    free(f);
    ri_spectrum_free(&ws);
}

/* Decimation (opts.decimate): a 100 kHz record with content up to 30 kHz (a 0.3 ms
 * half-sine impact plus tones at 9.5, 16 and 29 kHz) gives, with the bands to 10 kHz, two
 * half-band stages (n_fft / 4) and the same lines up to f_max: each within the stated
 * ripple (plus the -100 dB alias floor), every band within 1e-3 dB; bands above f_max are
 * NaN. The designed stages meet RI_SPECTRUM_DECIM_RIPPLE and the stopband by their own
 * frequency response, checked through the line ratio over the passband. */
static double hf_record(double t, const double *p)
{
    (void)p;
    if (t < 0.0) {
        return 0.0;
    }
    const double pulse = t <= 3e-4 ? 2e5 * sin(pi * t / 3e-4) : 0.0;
    const double e = exp(-t / 0.01);
    return pulse + e * (3e3 * sin(2 * pi * 9500 * t) + 5e4 * sin(2 * pi * 16000 * t) +
                        5e4 * sin(2 * pi * 29000 * t));
}

static void decimation_keeps_lines(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL, *ws2 = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    assert_int_equal(ri_spectrum_new(&ws2, NULL), RI_OK);
    const double fs = 100000.0;
    const size_t n = 20000;
    double *f = make_record(hf_record, NULL, n, fs, -0.01);
    ri_force_record rec = {f, n, 1.0 / fs, -0.01, W0};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.t_start = -0.005;
    ri_spectrum_result full, dec;
    ri_error err = {0, ""};
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &full, &err), RI_OK);
    o.decimate = 1;
    assert_int_equal(ri_spectrum_compute(ws2, &rec, &o, NULL, &dec, &err), RI_OK);
    assert_int_equal(full.n_stages, 0);
    assert_int_equal(dec.n_stages, 2);
    assert_int_equal(dec.n_fft * 4, full.n_fft);
    assert_true(dec.df == full.df && dec.T == full.T && dec.ms_F == full.ms_F);
    double peak = 0.0;
    for (size_t k = 0; k < full.n_lines; k++) {
        peak = fmax(peak, cabs(full.F[k]));
    }
    const size_t k_max = (size_t)floor(ri_band_upper(RI_BANDS_N - 1) / full.df);
    double worst = 0.0;
    for (size_t k = 0; k <= k_max; k++) {
        const double e = cabs(dec.F[k] - full.F[k]);
        worst = fmax(worst, e / (cabs(full.F[k]) + 1e-5 * peak));
        assert_true(e <= RI_SPECTRUM_DECIM_RIPPLE * cabs(full.F[k]) + 1e-5 * peak);
    }
    print_message("decimation: worst line error %.2e (relative, +1e-5 of the peak)\n", worst);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(fabs(dec.L_F[i] - full.L_F[i]) < 1e-3);
    }
    o.f_max = ri_band_upper(13); /* bands to 1 kHz: more stages, NaN above */
    assert_int_equal(ri_spectrum_compute(ws2, &rec, &o, NULL, &dec, &err), RI_OK);
    assert_true(dec.n_stages >= 4);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(i <= 13 ? fabs(dec.L_F[i] - full.L_F[i]) < 1e-3 : isnan(dec.L_F[i]));
    }
    free(f);
    ri_spectrum_free(&ws);
    ri_spectrum_free(&ws2);
}

/* A workspace keeps the transform input between calls and clears only what the previous
 * input wrote: a short window after a long one (same transform length, with and without the
 * decimation, whose output starts before the window) gives exactly the lines of a fresh
 * workspace. Stale samples of the long window would change them. */
static void workspace_reuse_clears_input(void **state)
{
    (void)state;
    const double fs = 100000.0;
    const size_t n = 20000;
    double *f = make_record(hf_record, NULL, n, fs, -0.01);
    const ri_force_record rec = {f, n, 1.0 / fs, -0.01, W0};
    for (int decimate = 0; decimate <= 1; decimate++) {
        ri_spectrum *used = NULL, *fresh = NULL;
        assert_int_equal(ri_spectrum_new(&used, NULL), RI_OK);
        assert_int_equal(ri_spectrum_new(&fresh, NULL), RI_OK);
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.decimate = decimate;
        o.t_start = -0.005;
        o.tail_tol = 1.0; /* the window as asked */
        ri_spectrum_result a, b, c;
        ri_error err = {0, ""};
        assert_true(ri_spectrum_compute(used, &rec, &o, NULL, &a, &err) >= 0);
        o.T = 0.03;
        o.t_start = 0.02;
        assert_true(ri_spectrum_compute(used, &rec, &o, NULL, &b, &err) >= 0);
        assert_true(ri_spectrum_compute(fresh, &rec, &o, NULL, &c, &err) >= 0);
        assert_true(a.n_fft == b.n_fft && b.n_fft == c.n_fft && b.n_win < a.n_win);
        assert_memory_equal(b.F, c.F, c.n_lines * sizeof *c.F);
        ri_spectrum_free(&used);
        ri_spectrum_free(&fresh);
    }
    free(f);
}

/* Padding convergence: the trapezoid band levels approach the exact band integrals of the
 * same sampled record at second order in df; with the default (32 lines in the 50 Hz band)
 * every band is within 0.005 dB. The test signal is an impact-like record: a half-sine
 * followed by a decaying 240 Hz oscillation. */
static double impact_like(double t, const double *p)
{
    (void)p;
    if (t < 0.0) {
        return 0.0;
    }
    double pulse = t <= 2e-3 ? 2e5 * sin(pi * t / 2e-3) : 0.0;
    return pulse - 4e4 * exp(-t / 0.012) * sin(2 * pi * 240 * t);
}

static void padding_convergence(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = 20000.0, T = 0.125; /* a low rate keeps the O(n^2) reference cheap */
    const size_t n = 2500;
    double *f = malloc(n * sizeof *f), *x = malloc(n * sizeof *x);
    for (size_t k = 0; k < n; k++) {
        x[k] = impact_like((double)k / fs - 0.01, NULL);
        f[k] = W0 + x[k];
    }
    double exact[RI_BANDS_N];
    for (size_t i = 0; i < 22; i++) { /* bands below the 10 kHz Nyquist frequency */
        exact[i] =
            10 * log10(exact_band_ms(x, n, 1 / fs, T, ri_band_lower(i), ri_band_upper(i)));
    }
    ri_force_record rec = {f, n, 1 / fs, 0.0, W0};
    double err_prev = 0.0;
    const size_t lines[] = {4, 8, 16, 32};
    for (size_t q = 0; q < 4; q++) {
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.min_lines = lines[q];
        o.f_max = 8000.0;
        ri_spectrum_result r;
        assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &r, NULL), RI_OK);
        double e = 0.0;
        for (size_t i = 0; i < 22; i++) {
            e = fmax(e, fabs(r.L_F[i] - exact[i]));
        }
        print_message("min_lines %2zu: n_fft %zu, df %.3f Hz, max band error %.2e dB\n",
                      lines[q], r.n_fft, r.df, e);
        if (q > 0) {
            assert_true(e < err_prev / 2.5); /* second order: ~1/4 per halving of df */
        }
        err_prev = e;
    }
    assert_true(err_prev < 0.005);
    free(f);
    free(x);
    ri_spectrum_free(&ws);
}

/* Window rule: t_start picks the nearest sample; samples before the record count as W; a
 * shift of the event inside the window leaves the band levels unchanged; a settled tail
 * after T is left out (and reported) while it holds less than tail_tol of the energy; an
 * event that goes on beyond T lengthens the window (RI_WINDOW_EXTENDED) just enough. */
static double two_doublets(double t, const double *p)
{
    return gauss_doublet(t, p) + gauss_doublet(t - p[3], p);
}

static double doublet_and_tail(double t, const double *p)
{
    return gauss_doublet(t, p) + (t > 0.05 ? p[3] * sin(2 * pi * 60 * t) : 0.0);
}

static void window_rule(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = 50000.0;
    const double p[4] = {3e4, 0.03, 5e-5, 0.14}; /* spectrum well above roundoff to 11 kHz */
    double *f = make_record(gauss_doublet, p, 5000, fs, 0.0); /* 0.1 s, zero beyond */
    ri_spectrum_result a = run(ws, f, 5000, fs, 0.0, 0.0, 0, NULL, RI_OK);
    assert_true(a.ms_dropped == 0.0);
    double La[RI_BANDS_N];
    memcpy(La, a.L_F, sizeof La);
    /* window starting 10 ms before the record: same event, 10 ms later in the window */
    ri_spectrum_result b = run(ws, f, 5000, fs, 0.0, -0.01, 0, NULL, RI_OK);
    assert_true(fabs(b.t_w + 0.01) < 1e-12 && fabs(b.T - 0.125) < 1e-12);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(fabs(b.L_F[i] - La[i]) < 1e-6);
    }
    free(f);

    /* a 0.3 s record whose tail after 0.125 s is 60 Hz at 3 N: ~1e-4 of the energy, below
     * tail_tol = 1e-3: the window stays 0.125 s and reports what it left out */
    const double q[4] = {3e4, 0.03, 5e-5, 3.0};
    double *g = make_record(doublet_and_tail, q, 15000, fs, 0.0);
    ri_spectrum_result c = run(ws, g, 15000, fs, 0.0, 0.0, 0, NULL, RI_OK);
    assert_true(fabs(c.T - 0.125) < 1e-12);
    const double tail_ms = 0.5 * 9.0 * (0.3 - 0.125) / 0.125; /* (A^2/2) t_tail / T */
    assert_true(fabs(c.ms_dropped / tail_ms - 1.0) < 0.01);
    assert_true(c.ms_dropped < 1e-3 * (c.ms_F + c.ms_dropped));
    free(g);

    /* a second doublet 0.14 s later (at 0.17 s): the window grows to hold it, no more */
    g = make_record(two_doublets, p, 15000, fs, 0.0);
    ri_spectrum_result d = run(ws, g, 15000, fs, 0.0, 0.0, 0, NULL, RI_WINDOW_EXTENDED);
    assert_true(d.T > 0.17 && d.T < 0.1702); /* second pulse centred at 0.17 s */
    assert_true(d.ms_dropped <= 1e-3 * (d.ms_F + d.ms_dropped));
    assert_true(d.ms_dropped > 0.5e-3 * (d.ms_F + d.ms_dropped)); /* just enough */
    /* a tiny tail_tol keeps the whole record */
    ri_force_record rec = {g, 15000, 1 / fs, 0.0, W0};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.tail_tol = 1e-300;
    ri_spectrum_result e;
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &e, NULL), RI_WINDOW_EXTENDED);
    assert_true(e.ms_dropped <= 1e-300 * e.ms_F && e.T > 0.14);
    /* two equal pulses tau = 0.14 s (7000 samples) apart, whole record kept: F_e(f) = F_a(f) (1
     * + e^{-i 2 pi f tau}) line by line, and the band levels are those of that spectrum over
     * T_e */
    ri_spectrum *ws2 = NULL;
    assert_int_equal(ri_spectrum_new(&ws2, NULL), RI_OK);
    double *f1 = make_record(gauss_doublet, p, 5000, fs, 0.0);
    ri_spectrum_result a2 = run(ws2, f1, 5000, fs, 0.0, 0.0, 0, NULL, RI_OK);
    assert_true(a2.n_fft == e.n_fft);
    double complex *Fe = malloc(a2.n_lines * sizeof *Fe);
    double peak = 0.0, dev = 0.0;
    for (size_t k = 0; k < a2.n_lines; k++) {
        Fe[k] = a2.F[k] * (1.0 + cexp(-I * 2 * pi * k * a2.df * 0.14));
        peak = fmax(peak, cabs(Fe[k]));
        dev = fmax(dev, cabs(e.F[k] - Fe[k]));
    }
    assert_true(dev < 1e-12 * peak);
    double Le[RI_BANDS_N];
    ri_lines_to_bands(Fe, a2.n_lines, a2.df, e.T, 1.0, Le);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(fabs(e.L_F[i] - Le[i]) < 1e-9);
    }
    free(Fe);
    free(f1);
    ri_spectrum_free(&ws2);
    free(g);
    ri_spectrum_free(&ws);
}

static void bad_input(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    double f[100];
    for (size_t k = 0; k < 100; k++) {
        f[k] = W0;
    }
    ri_force_record rec = {f, 100, 1 / 50000.0, 0.0, W0};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    ri_spectrum_result r;
    ri_error err;
    assert_int_equal(ri_spectrum_compute(NULL, &rec, &o, NULL, &r, &err), RI_ERR_NULL);
    assert_int_equal(ri_spectrum_compute(ws, NULL, &o, NULL, &r, &err), RI_ERR_NULL);
    rec.dt = 0.0;
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &r, &err), RI_ERR_INPUT);
    rec.dt = 1 / 20000.0; /* Nyquist 10 kHz < 11.22 kHz */
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &r, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "sample rate"));
    o.f_max = ri_band_upper(21); /* bands up to 6.3 kHz: 20 kHz is enough */
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &r, &err), RI_OK);
    assert_true(isnan(r.L_F[23]) && isfinite(r.L_F[21]) == 0); /* all-W record: -inf */
    f[50] = NAN;
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, NULL, &r, &err), RI_ERR_NUMERIC);
    f[50] = W0;
    ri_wheel w;
    ri_wheel_table1(&w);
    w.M = -1;
    ri_rational h;
    ri_rational_wu_thompson_2003(&h);
    ri_eq9_model m = {&w, &h, W0};
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, &m, &r, &err), RI_ERR_INPUT);
    ri_spectrum_free(&ws);
    ri_spectrum_free(&ws); /* NULL: no-op */
    ri_spectrum_free(NULL);
}

/* The eq. (9) test record: a Gaussian doublet of peak DOUBLET_PEAK at 50 kHz (0.125 s), with
 * the paper's wheel and track in w and h. */
#define DOUBLET_FS 50000.0
#define DOUBLET_N 6250
#define DOUBLET_PEAK 5e4
static double *doublet_record(ri_wheel *w, ri_rational *h)
{
    static const double p[3] = {DOUBLET_PEAK, 0.04, 2e-4};
    ri_wheel_table1(w);
    ri_rational_wu_thompson_2003(h);
    return make_record(gauss_doublet, p, DOUBLET_N, DOUBLET_FS, 0.0);
}

/* opts.keep_lines = 0 (band levels only, the API's choice) against the default on the
 * doublet record at the record's rate: no per-line arrays, the same band levels of F and
 * R_eq to rounding (1e-12 dB; dt^2 goes into the level instead of the lines). Decimated, the
 * bands only result is split (split_bands_* below): no per-line arrays either. */
static void bands_only_as_lines(void **state)
{
    (void)state;
    ri_wheel w;
    ri_rational h;
    double *f = doublet_record(&w, &h);
    const ri_eq9_model m = {&w, &h, W0};
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    for (int dec = 0; dec < 2; dec++) {
        ri_force_record rec = {f, DOUBLET_N, 1.0 / DOUBLET_FS, 0.0, W0};
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.decimate = dec;
        o.f_max = ri_band_upper(20); /* 5 kHz band: decimated at least once */
        ri_spectrum_result a, b;
        assert_true(ri_spectrum_compute(ws, &rec, &o, &m, &a, NULL) >= 0);
        double LF[RI_BANDS_N], LR[RI_BANDS_N];
        memcpy(LF, a.L_F, sizeof LF);
        memcpy(LR, a.L_R, sizeof LR);
        assert_non_null(a.F);
        assert_non_null(a.R);
        o.keep_lines = 0;
        assert_true(ri_spectrum_compute(ws, &rec, &o, &m, &b, NULL) >= 0);
        assert_null(b.F);
        assert_null(b.R);
        if (dec) {
            assert_true(b.n_fft_low > 0 && b.n_stages > 0);
            continue;
        }
        assert_int_equal(b.n_stages, a.n_stages);
        assert_int_equal(b.n_fft_low, 0);
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            assert_true(isnan(LF[i]) == isnan(b.L_F[i]) && isnan(LR[i]) == isnan(b.L_R[i]));
            assert_true(isnan(LF[i]) || fabs(b.L_F[i] - LF[i]) < 1e-12);
            assert_true(isnan(LR[i]) || fabs(b.L_R[i] - LR[i]) < 1e-12);
        }
    }
    ri_spectrum_free(&ws);
    free(f);
}

/* eq. (9) round trip: feed R_eq to the linear contact, F = -R / (alpha^W + alpha^C +
 * alpha^R) per line, back to the time domain through c2r: the force record returns (to
 * 1e-9 of its peak) and so do its band levels. The pulse is zero-mean and band-limited
 * below f_max, so nothing is lost at line 0 (where R is undefined) or above f_max. */
static void roughness_round_trip(void **state)
{
    (void)state;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double fs = DOUBLET_FS;
    const size_t n = DOUBLET_N;
    ri_wheel w;
    ri_rational h;
    double *f = doublet_record(&w, &h);
    ri_eq9_model m = {&w, &h, W0};
    ri_spectrum_result r = run(ws, f, n, fs, 0.0, 0.0, 0, &m, RI_OK);
    assert_non_null(r.R);
    assert_true(r.n_R < r.n_lines && (r.n_R - 1) * r.df > ri_band_upper(23));
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(isfinite(r.L_R[i]));
    }

    const size_t nl = r.n_lines;
    fftw_complex *Fb = fftw_malloc(nl * sizeof *Fb);
    double *xb = fftw_malloc(r.n_fft * sizeof *xb);
    for (size_t k = 0; k < nl; k++) {
        Fb[k] = (k >= 1 && k < r.n_R) ? -r.R[k] / r.alpha[k] : 0.0;
    }
    fftw_plan plan = fftw_plan_dft_c2r_1d((int)r.n_fft, Fb, xb, FFTW_ESTIMATE);
    double L_back[RI_BANDS_N];
    ri_lines_to_bands(Fb, nl, r.df, r.T, 1.0, L_back);
    fftw_execute(plan);
    double err = 0.0;
    for (size_t k = 0; k < r.n_fft; k++) {
        double x = xb[k] * r.df; /* inverse: x = df sum F e^{+i...} */
        double ref = k < n ? f[k] - W0 : 0.0;
        err = fmax(err, fabs(x - ref));
    }
    assert_true(err < 1e-9 * DOUBLET_PEAK);
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        assert_true(fabs(L_back[i] - r.L_F[i]) < 1e-9);
    }
    fftw_destroy_plan(plan);
    fftw_free(Fb);
    fftw_free(xb);

    /* alpha is the sum of the three receptances; at 50 Hz the wheel mass line dominates */
    const double k_H = ri_hertz_stiffness(&w, W0);
    size_t k = (size_t)(50.0 / r.df);
    double om = 2 * pi * (double)k * r.df;
    double complex ref = ri_wheel_receptance(&w, om) + 1 / k_H + ri_rational_eval(&h, I * om);
    assert_true(cabs(r.alpha[k] - ref) < 1e-12 * cabs(ref));
    assert_true(cabs(r.R[k] + r.F[k] * ref) < 1e-12 * cabs(r.R[k]));
    free(f);
    ri_spectrum_free(&ws);
}

/* The receptance per line, computed in real arithmetic, equals the complex-arithmetic sum
 * ri_wheel_receptance + 1 / k_H + ri_rational_eval (eq. 6, 7, 5) to rounding on every line,
 * for the paper's wheel and track and for a wheel and track far from them. */
static void receptance_real_equals_complex(void **state)
{
    (void)state;
    for (int variant = 0; variant < 2; variant++) {
        ri_spectrum *ws = NULL;
        assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
        ri_wheel w;
        ri_rational h;
        double *f = doublet_record(&w, &h);
        if (variant == 1) { /* light stiff wheel, heavily damped, softer track */
            w.M = 250.0;
            w.K = 2e10;
            w.c = 3e5;
            h.b[0] *= 3.0;
            h.a[1] *= 0.5;
        }
        ri_eq9_model m = {&w, &h, W0};
        ri_spectrum_result r = run(ws, f, DOUBLET_N, DOUBLET_FS, 0.0, 0.0, 0, &m, RI_OK);
        assert_int_equal(r.alpha_reused, 0);
        const double alpha_C = 1.0 / ri_hertz_stiffness(&w, W0);
        double worst = 0.0;
        for (size_t k = 1; k < r.n_R; k++) {
            const double om = 2 * pi * (double)k * r.df;
            const double complex ref =
                ri_wheel_receptance(&w, om) + alpha_C + ri_rational_eval(&h, I * om);
            worst = fmax(worst, cabs(r.alpha[k] - ref) / cabs(ref));
        }
        print_message("receptance, variant %d: max relative difference real / complex %.2e "
                      "over %zu lines\n",
                      variant, worst, r.n_R - 1);
        assert_true(worst < 1e-13);
        assert_true(isinf(creal(r.alpha[0])));
        ri_spectrum_free(&ws);
        free(f);
    }
}

/* The receptance cache: a workspace that has seen other models gives, for every model,
 * bitwise the alpha and L_R of a fresh workspace; it reuses alpha exactly when wheel (M, K,
 * c, C_H), track, W and line spacing are all equal (radius: not a key), and a change of
 * any one of them gives a different alpha. */
static void receptance_cache_keys(void **state)
{
    (void)state;
    const double fs = DOUBLET_FS;
    const size_t n = DOUBLET_N;
    ri_wheel w0;
    ri_rational h0;
    double *f = doublet_record(&w0, &h0);
    ri_spectrum *ws = NULL, *fresh = NULL;
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const ri_eq9_model m0 = {&w0, &h0, W0};
    ri_spectrum_result r0 = run(ws, f, n, fs, 0.0, 0.0, 0, &m0, RI_OK);
    assert_int_equal(r0.alpha_reused, 0);
    const size_t n_R0 = r0.n_R;
    const double k_probe = (double)(n_R0 / 3);
    const double complex alpha0 = r0.alpha[(size_t)k_probe];
    /* one variant per key field (index 13: the line spacing, through min_lines) */
    for (int v = 0; v < 14; v++) {
        ri_wheel w = w0;
        ri_rational h = h0;
        double W = W0;
        size_t min_lines = 0;
        double *fields[] = {&w.M,    &w.K,    &w.c,    &w.C_H,  &W,      &h.a[0], &h.a[1],
                            &h.a[2], &h.a[3], &h.b[0], &h.b[1], &h.b[2], &h.b[3]};
        if (v < 13) {
            *fields[v] *= 1.0 + 1e-9;
        } else {
            min_lines = 2 * RI_SPECTRUM_MIN_LINES_DEFAULT;
        }
        const ri_eq9_model m = {&w, &h, W};
        ri_spectrum_result r = run(ws, f, n, fs, 0.0, 0.0, min_lines, &m, RI_OK);
        assert_int_equal(r.alpha_reused, 0);
        assert_int_equal(ri_spectrum_new(&fresh, NULL), RI_OK);
        ri_spectrum_result rf = run(fresh, f, n, fs, 0.0, 0.0, min_lines, &m, RI_OK);
        assert_int_equal(r.n_R, rf.n_R);
        assert_memory_equal(r.alpha + 1, rf.alpha + 1, (r.n_R - 1) * sizeof *r.alpha);
        assert_memory_equal(r.L_R, rf.L_R, sizeof r.L_R);
        /* the same frequency on the other grid, or the same line on this one */
        const size_t k = v < 13 ? (size_t)k_probe : (size_t)(k_probe * r0.df / r.df + 0.5);
        assert_true(fabs(k * r.df - k_probe * r0.df) < 1e-9 * r0.df);
        assert_true(r.alpha[k] != alpha0 || v == 13);
        if (v == 13) {
            assert_true(r.df != r0.df);
        }
        ri_spectrum_free(&fresh);
        /* m0 again: still cached (used more recently than the oldest variants) */
        ri_spectrum_result again = run(ws, f, n, fs, 0.0, 0.0, 0, &m0, RI_OK);
        assert_int_equal(again.alpha_reused, 1);
        assert_true(again.alpha[(size_t)k_probe] == alpha0);
        assert_memory_equal(again.L_R, r0.L_R, sizeof r0.L_R);
    }
    /* not a key: the radius */
    ri_wheel wr = w0;
    wr.r *= 2.0;
    const ri_eq9_model mr = {&wr, &h0, W0};
    ri_spectrum_result rr = run(ws, f, n, fs, 0.0, 0.0, 0, &mr, RI_OK);
    assert_int_equal(rr.alpha_reused, 1);
    assert_memory_equal(rr.L_R, r0.L_R, sizeof r0.L_R);
    /* fewer lines of the same model (lower f_max) reuse the longer alpha */
    ri_force_record rec = {f, n, 1.0 / fs, 0.0, W0};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.f_max = ri_band_upper(15);
    ri_spectrum_result rs;
    assert_int_equal(ri_spectrum_compute(ws, &rec, &o, &m0, &rs, NULL), RI_OK);
    assert_true(rs.n_R < n_R0);
    assert_int_equal(rs.alpha_reused, 1);
    ri_spectrum_free(&ws);
    free(f);
}

/* Workers with their own workspaces run concurrently (plans are shared, made under the
 * library's lock) and get the same result as a single thread. */
typedef struct job {
    const double *f;
    size_t n;
    double fs;
    size_t min_lines;
    double L[RI_BANDS_N];
    int rc;
} job;

static void *worker(void *arg)
{
    job *j = arg;
    ri_spectrum *ws = NULL;
    j->rc = ri_spectrum_new(&ws, NULL);
    for (int rep = 0; rep < 5 && j->rc == RI_OK; rep++) {
        ri_force_record rec = {j->f, j->n, 1 / j->fs, 0.0, W0};
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.min_lines = j->min_lines;
        ri_spectrum_result r;
        j->rc = ri_spectrum_compute(ws, &rec, &o, NULL, &r, NULL);
        memcpy(j->L, r.L_F, sizeof j->L);
    }
    ri_spectrum_free(&ws);
    return NULL;
}

static void threads_share_plans(void **state)
{
    (void)state;
    const double fs = 50000.0;
    const size_t n = 6250;
    const double p[3] = {3e4, 0.03, 2e-4};
    double *f = make_record(gauss_doublet, p, n, fs, 0.0);
    job jobs[4];
    pthread_t th[4];
    for (int t = 0; t < 4; t++) {
        jobs[t] = (job){f, n, fs, (size_t)(16 + 8 * (t % 2)), {0}, -99};
        assert_int_equal(pthread_create(&th[t], NULL, worker, &jobs[t]), 0);
    }
    for (int t = 0; t < 4; t++) {
        pthread_join(th[t], NULL);
    }
    for (int t = 0; t < 4; t++) {
        assert_int_equal(jobs[t].rc, RI_OK);
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            assert_true(jobs[t].L[i] == jobs[t % 2].L[i]);
        }
    }
    free(f);
}

/* ---------------------------------------------------------------- with the simulator */

typedef struct sim_case {
    ri_sim_result r;
    ri_sim_config c;
    ri_spectrum_result s; /* force and R_eq (arrays borrowed from the workspace) */
} sim_case;

/* Runs the time-domain model for a dipped joint at kmh and takes the spectrum of the whole
 * record from its start (0.1 m of travel before the disturbance). rtol 0 keeps the
 * simulator's default. */
static void sim_and_spectrum(ri_sim *sim, ri_spectrum *ws, double w, double h, double d,
                             double kmh, double rtol, sim_case *out)
{
    ri_joint j = {RI_JOINT_DIPPED, w, h, d, 0.5, NULL, NULL, 0};
    ri_sim_config_default(&out->c);
    if (rtol > 0.0) {
        out->c.rtol = rtol;
    }
    out->c.V = kmh / 3.6;
    out->c.W = W0;
    out->c.sample_rate = RI_SPECTRUM_FS_DEFAULT;
    ri_trajectory *tr = NULL;
    ri_error err = {0, ""};
    assert_int_equal(ri_trajectory_new(&j, out->c.wheel.r, &tr, &err), RI_OK);
    int rc = ri_sim_run(sim, &out->c, tr, &out->r, &err);
    if (rc < 0) {
        print_error("sim: %s\n", err.msg);
    }
    assert_true(rc >= 0);
    ri_trajectory_free(&tr);
    ri_force_record rec = {out->r.f, out->r.n, out->r.dt, out->r.t0, W0};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.t_start = out->r.t0;
    ri_eq9_model m = {&out->c.wheel, &out->c.track, W0};
    rc = ri_spectrum_compute(ws, &rec, &o, &m, &out->s, &err);
    if (rc < 0) {
        print_error("spectrum: %s\n", err.msg);
    }
    assert_int_equal(rc, RI_OK); /* the paper's cases fit in 0.125 s */
}

/* Least-squares slope of L (dB) against lg f over the bands [lo, hi], dB per decade. */
static double slope_per_decade(const double *L, size_t lo, size_t hi)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
    for (size_t i = lo; i <= hi; i++) {
        double x = log10(ri_band_centre(i));
        sx += x, sy += L[i], sxx += x * x, sxy += x * L[i], n += 1;
    }
    return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

/* Linear limit of eq. (9): for a disturbance small enough that the Hertz spring is nearly
 * linear (0.1 mm dip over 0.5 m each side, no gap or step: the dynamic force stays within
 * 2.8-9 % of W), the equivalent roughness is the excitation x_o(Vt) itself. Band levels
 * agree within 0.1 dB in every band where x_o is within 60 dB of its 50 Hz level, 0.25 dB
 * below that, and 0.5 dB in the 10 kHz band at 50 km/h, where x_o is 85 dB below its
 * 50 Hz level and the Hertz nonlinearity's products show. RI_SPECTRUM_VERBOSE=1 prints
 * every band's deviation. */
static void linear_limit_roughness_is_excitation(void **state)
{
    (void)state;
    ri_sim *sim = NULL;
    ri_spectrum *ws = NULL, *wx = NULL;
    assert_int_equal(ri_sim_new(&sim, NULL), RI_OK);
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    assert_int_equal(ri_spectrum_new(&wx, NULL), RI_OK);
    const double speeds[] = {50, 80, 120, 200};
    for (size_t q = 0; q < 4; q++) {
        sim_case k;
        /* The simulator's error control is absolute (rtol x static deflection, ~1 nm at the
         * default rtol), which is the size of this tiny excitation in the top bands: tighten
         * it so that the comparison tests eq. (9), not the integrator's tolerance. */
        sim_and_spectrum(sim, ws, 0.0, 0.0, 1e-4, speeds[q], 1e-8, &k);
        ri_force_record rx = {k.r.x_o, k.r.n, k.r.dt, k.r.t0, 0.0};
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.t_start = k.r.t0;
        ri_spectrum_result sx;
        assert_int_equal(ri_spectrum_compute(wx, &rx, &o, NULL, &sx, NULL), RI_OK);
        double Lx[RI_BANDS_N], worst = 0.0;
        ri_lines_to_bands(sx.F, sx.n_lines, sx.df, sx.T, 1e-6, Lx); /* dB re 1 um */
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            const double dev = k.s.L_R[i] - Lx[i];
            /* 0.1 dB where x_o is within 60 dB of its 50 Hz level; below that the point-sampled
             * records (100 kHz) and the Hertz products leave ~0.1 dB (0.107 dB at 8 kHz,
             * 80 km/h, measured), so 0.25 dB there; the 10 kHz band at 50 km/h as above. */
            const double tol = (q == 0 && i == 23) ? 0.5 : (Lx[i] > Lx[0] - 60.0 ? 0.1 : 0.25);
            if (ri_test_verbose("RI_SPECTRUM_VERBOSE")) {
                print_message("  %g km/h %g Hz: %+.3f dB (x_o %.1f dB)\n", speeds[q],
                              ri_band_nominal(i), dev, Lx[i]);
            }
            worst = fmax(worst, fabs(dev));
            if (!(fabs(dev) < tol)) {
                print_error("%g km/h band %g: L_R %.3f, x_o %.3f dB re 1 um\n", speeds[q],
                            ri_band_nominal(i), k.s.L_R[i], Lx[i]);
            }
            assert_true(fabs(dev) < tol);
        }
        print_message("linear limit %3.0f km/h: max |L_R - L_xo| = %.3f dB\n", speeds[q],
                      worst);
        ri_sim_result_free(&k.r);
    }
    ri_spectrum_free(&wx);
    ri_spectrum_free(&ws);
    ri_sim_free(&sim);
}

/* Figs 10 and 12: w = 7 mm, 1 mm step-up and step-down, 5 and 10 mm dips over 0.5 m each
 * side, 50/80/120/200 km/h, W = 100 kN. Section 4: the force spectrum generally decreases
 * with frequency, has local peaks at about 240 Hz and troughs at about 550 Hz, and
 * increases with speed. Section 5: the equivalent roughness falls at about 30 dB/decade. */
static void fig10_fig12_spectra(void **state)
{
    (void)state;
    ri_sim *sim = NULL;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_sim_new(&sim, NULL), RI_OK);
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double dips[] = {5e-3, 10e-3}, steps[] = {1e-3, -1e-3}, speeds[] = {50, 80, 120, 200};
    double sum_up = 0.0;
    int n_up = 0;
    for (size_t a = 0; a < 2; a++) {
        for (size_t b = 0; b < 2; b++) {
            double prev[RI_BANDS_N], prev_sum = -INFINITY;
            for (size_t q = 0; q < 4; q++) {
                sim_case k;
                sim_and_spectrum(sim, ws, 7e-3, steps[b], dips[a], speeds[q], 0.0, &k);
                const double *LF = k.s.L_F, *LR = k.s.L_R;
                /* falls with frequency */
                const double sF = slope_per_decade(LF, 0, RI_BANDS_N - 1);
                assert_true(sF < -10.0);
                assert_true(LF[23] < LF[0] - 30.0);
                /* local peak near 240 Hz (max of 100-400 Hz in the 200 or 250 Hz band),
                 * local trough near 550 Hz (min of 315-1000 Hz in the 500 or 630 Hz band) */
                size_t pk = 3, tr = 8;
                for (size_t i = 3; i <= 9; i++) {
                    pk = LF[i] > LF[pk] ? i : pk;
                }
                for (size_t i = 8; i <= 13; i++) {
                    tr = LF[i] < LF[tr] ? i : tr;
                }
                assert_true(pk == 6 || pk == 7);
                assert_true(tr == 10 || tr == 11);
                /* rises with speed: the band sum and most bands */
                const double sum = ri_level_sum(LF, RI_BANDS_N);
                int n_rise = 0;
                for (size_t i = 0; i < RI_BANDS_N && q > 0; i++) {
                    n_rise += LF[i] > prev[i];
                }
                if (q > 0) {
                    assert_true(sum > prev_sum);
                    assert_true(n_rise >= 18);
                }
                /* equivalent roughness slope */
                const double sR = slope_per_decade(LR, 0, RI_BANDS_N - 1);
                assert_true(sR > -35.0 && sR < -25.0);
                if (steps[b] > 0) { /* Fig. 12: step-up */
                    sum_up += sR;
                    n_up++;
                }
                print_message(
                    "dip %2.0f mm step %+2.0f mm %3.0f km/h: peak %.2f W, L_F %.1f dB "
                    "(50 Hz %.1f, 10 kHz %.1f), slope F %.1f, R %.1f dB/dec, "
                    "peak %g Hz, trough %g Hz, %d bands up\n",
                    dips[a] * 1e3, steps[b] * 1e3, speeds[q], k.r.peak_f / W0, sum, LF[0],
                    LF[23], sF, sR, ri_band_nominal(pk), ri_band_nominal(tr), n_rise);
                memcpy(prev, LF, sizeof prev);
                prev_sum = sum;
                ri_sim_result_free(&k.r);
            }
        }
    }
    const double mean_up = sum_up / n_up;
    print_message("Fig. 12 (step-up) mean R_eq slope %.1f dB/decade (paper: about -30)\n",
                  mean_up);
    assert_true(fabs(mean_up + 30.0) < 3.0);
    ri_spectrum_free(&ws);
    ri_sim_free(&sim);
}

/* The split of a bands only result (opts.keep_lines = 0, decimated; docs/spectrum.md §7) on
 * simulated Fig. 10 / 12 records (100 kHz, 7 mm gap, 10 mm dip, 1 mm step up and down, 80
 * and 200 km/h): the low bands (to RI_SPECTRUM_SPLIT_BAND) on the same lines as the lines
 * result (df_low = its df), within the decimation's ripple (RI_SPECTRUM_DECIM_RIPPLE in
 * amplitude per stage of either, plus 1e-5 dB of the -100 dB alias floor); the top bands on
 * lines 2^RI_SPECTRUM_SPLIT_COARSEN times apart, by the fourth-order rule, within 1e-3 dB of
 * the lines result and no farther than it (+ 1e-4 dB) from the converged level (the lines
 * result with min_lines 4 x 15: its trapezoid error is 1/16 of the default's). */
static void split_bands_on_simulated_records(void **state)
{
    (void)state;
    ri_sim *sim = NULL;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_sim_new(&sim, NULL), RI_OK);
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double steps[] = {1e-3, -1e-3}, speeds[] = {80, 200};
    double worst_lo = 0.0, worst_hi = 0.0, gain = 0.0;
    for (size_t q = 0; q < 4; q++) {
        sim_case k;
        sim_and_spectrum(sim, ws, 7e-3, steps[q % 2], 10e-3, speeds[q / 2], 0.0, &k);
        const ri_eq9_model m = {&k.c.wheel, &k.c.track, W0};
        ri_force_record rec = {k.r.f, k.r.n, k.r.dt, k.r.t0, W0};
        ri_spectrum_opts o;
        ri_spectrum_opts_default(&o);
        o.t_start = k.r.t0;
        o.decimate = 1;
        ri_spectrum_result a, b, c;
        double LF[3][RI_BANDS_N], LR[3][RI_BANDS_N];
        ri_spectrum_result *res[3] = {&a, &b, &c};
        for (int v = 0; v < 3; v++) {
            o.keep_lines = v != 1;
            o.min_lines = v == 2 ? 4 * RI_SPECTRUM_MIN_LINES_DEFAULT : 0;
            assert_int_equal(ri_spectrum_compute(ws, &rec, &o, &m, res[v], NULL), RI_OK);
            memcpy(LF[v], res[v]->L_F, sizeof LF[v]);
            memcpy(LR[v], res[v]->L_R, sizeof LR[v]);
        }
        assert_true(a.n_fft_low == 0 && c.n_fft_low == 0 && b.n_fft_low > 0);
        assert_true(b.df_low == a.df && b.df == ldexp(a.df, RI_SPECTRUM_SPLIT_COARSEN));
        const int n_st = a.n_stages + b.n_stages + b.n_stages_low;
        const double tol_lo = 2.0 * n_st * 20.0 * log10(1.0 + RI_SPECTRUM_DECIM_RIPPLE) + 1e-5;
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            for (int x = 0; x < 2; x++) {
                const double *L = x ? LR[0] : LF[0], *S = x ? LR[1] : LF[1];
                const double *C = x ? LR[2] : LF[2];
                const double d = fabs(S[i] - L[i]);
                if (i <= RI_SPECTRUM_SPLIT_BAND) {
                    worst_lo = fmax(worst_lo, d);
                    assert_true(d <= tol_lo);
                    continue;
                }
                worst_hi = fmax(worst_hi, d);
                gain = fmax(gain, fabs(S[i] - C[i]) - fabs(L[i] - C[i]));
                assert_true(d <= 1e-3);
                assert_true(fabs(S[i] - C[i]) <= fabs(L[i] - C[i]) + 1e-4);
            }
        }
        ri_sim_result_free(&k.r);
    }
    print_message("split: low bands within %.1e dB of the lines, top bands %.1e dB (farther "
                  "from converged by at most %.1e dB)\n",
                  worst_lo, worst_hi, gain);
    ri_spectrum_free(&ws);
    ri_sim_free(&sim);
}

/* The split across sample rates and band ranges (Fig. 10 record, 10 mm dip, 1 mm step up,
 * 120 km/h, simulated at 100, 50 and 25 kHz; f_max the upper edge of the 10 kHz, 5 kHz,
 * 1.25 kHz, 1 kHz and 500 Hz bands): where it pays it is planned (a top stage and a low one
 * fit), and every band below f_max is within the split tolerances of the lines result;
 * otherwise (no decimation stage with a wide transition, or no band above 1 kHz) the bands
 * only result is the lines result to rounding (1e-12 dB). */
static void split_bands_rates_and_ranges(void **state)
{
    (void)state;
    ri_sim *sim = NULL;
    ri_spectrum *ws = NULL;
    assert_int_equal(ri_sim_new(&sim, NULL), RI_OK);
    assert_int_equal(ri_spectrum_new(&ws, NULL), RI_OK);
    const double rates[] = {100e3, 50e3, 25e3};
    const size_t tops[] = {23, 20, 14, 13, 10};
    int n_split = 0, n_plain = 0;
    for (size_t q = 0; q < 3; q++) {
        ri_joint j = {RI_JOINT_DIPPED, 7e-3, 1e-3, 10e-3, 0.5, NULL, NULL, 0};
        ri_sim_config c;
        ri_sim_config_default(&c);
        c.V = 120.0 / 3.6;
        c.W = W0;
        c.sample_rate = rates[q];
        ri_trajectory *tr = NULL;
        ri_sim_result r;
        assert_int_equal(ri_trajectory_new(&j, c.wheel.r, &tr, NULL), RI_OK);
        assert_true(ri_sim_run(sim, &c, tr, &r, NULL) >= 0);
        ri_trajectory_free(&tr);
        const ri_eq9_model m = {&c.wheel, &c.track, W0};
        const ri_force_record rec = {r.f, r.n, r.dt, r.t0, W0};
        for (size_t t = 0; t < sizeof tops / sizeof tops[0]; t++) {
            ri_spectrum_opts o;
            ri_spectrum_opts_default(&o);
            o.t_start = r.t0;
            o.decimate = 1;
            o.f_max = ri_band_upper(tops[t]);
            ri_spectrum_result a, b;
            double LF[RI_BANDS_N], LR[RI_BANDS_N];
            assert_int_equal(ri_spectrum_compute(ws, &rec, &o, &m, &a, NULL), RI_OK);
            memcpy(LF, a.L_F, sizeof LF);
            memcpy(LR, a.L_R, sizeof LR);
            o.keep_lines = 0;
            assert_int_equal(ri_spectrum_compute(ws, &rec, &o, &m, &b, NULL), RI_OK);
            const int split = b.n_fft_low > 0;
            n_split += split;
            n_plain += !split;
            /* planned where a wide-transition stage fits below f_max and bands lie above
             * 1 kHz: 100 kHz with every f_max above it, 50 kHz for bands to 5 kHz or less */
            const double fp = o.f_max / rates[q];
            assert_int_equal(split, tops[t] > RI_SPECTRUM_SPLIT_BAND && 0.5 - 2.0 * fp >= 0.1);
            const int n_st = a.n_stages + b.n_stages + b.n_stages_low;
            const double tol_lo =
                split ? 2.0 * n_st * 20.0 * log10(1.0 + RI_SPECTRUM_DECIM_RIPPLE) + 1e-5
                      : 1e-12;
            for (size_t i = 0; i < RI_BANDS_N; i++) {
                assert_true(isnan(LF[i]) == isnan(b.L_F[i]) && isnan(LR[i]) == isnan(b.L_R[i]));
                if (isnan(LF[i])) {
                    continue;
                }
                const double tol = i <= RI_SPECTRUM_SPLIT_BAND || !split ? tol_lo : 1e-3;
                assert_true(fabs(b.L_F[i] - LF[i]) <= tol && fabs(b.L_R[i] - LR[i]) <= tol);
            }
        }
        ri_sim_result_free(&r);
    }
    print_message("split: %d of %d rate/range pairs split\n", n_split, n_split + n_plain);
    assert_true(n_split >= 4 && n_plain >= 4);
    ri_spectrum_free(&ws);
    ri_sim_free(&sim);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(parseval),
        cmocka_unit_test(pure_tone),
        cmocka_unit_test(tone_between_bands),
        cmocka_unit_test(half_sine_pulse),
        cmocka_unit_test(padding_convergence),
        cmocka_unit_test(decimation_keeps_lines),
        cmocka_unit_test(workspace_reuse_clears_input),
        cmocka_unit_test(window_rule),
        cmocka_unit_test(bad_input),
        cmocka_unit_test(roughness_round_trip),
        cmocka_unit_test(bands_only_as_lines),
        cmocka_unit_test(split_bands_on_simulated_records),
        cmocka_unit_test(split_bands_rates_and_ranges),
        cmocka_unit_test(receptance_real_equals_complex),
        cmocka_unit_test(receptance_cache_keys),
        cmocka_unit_test(threads_share_plans),
        cmocka_unit_test(linear_limit_roughness_is_excitation),
        cmocka_unit_test(fig10_fig12_spectra),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
