/* forces.c — P1 / P2 extraction and the Jenkins et al. (1974) P2 formula (forces.h).
 *
 * Design: the extraction is a zero-phase low-pass (two second-order Butterworth sections,
 * bilinear transform with pre-warping, run forwards then backwards over the record padded
 * with zeros) and two maximum searches; the Jenkins track is a fixed point on the P2
 * frequency. Reasoning and limits: docs/forces.md. */
#include "railimpact/forces.h"

#include <complex.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define FORCES_PI 3.14159265358979323846
#define JENKINS_MAX_ITER 200
#define PAD_PERIODS 8.0 /* zero padding after the record, in periods of f_c */

int ri_jenkins_track_of(const ri_rational *h, double M_u, ri_jenkins_track *t, ri_error *err)
{
    if (!h || !t) {
        return ri_error_set(err, RI_ERR_NULL, "rational model or Jenkins track is NULL");
    }
    const double H0 = h->b[3] / h->a[3]; /* eq. (5) at s = 0: b4 / a4 */
    if (!(H0 > 0.0) || !isfinite(H0) || !(M_u > 0.0) || !isfinite(M_u)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "static receptance (%g m/N) and unsprung mass (%g kg) must be > 0",
                            H0, M_u);
    }
    t->K_t = 1.0 / H0;
    t->M_t = 0.0;
    for (int it = 0; it < JENKINS_MAX_ITER; it++) {
        const double w2 = sqrt(t->K_t / (M_u + t->M_t));
        const double complex D = 1.0 / ri_rational_eval(h, I * w2);
        const double M_new = (t->K_t - creal(D)) / (w2 * w2);
        t->C_t = cimag(D) / w2;
        t->f_2 = w2 / (2.0 * FORCES_PI);
        if (!isfinite(M_new) || !(M_u + M_new > 0.0)) {
            break;
        }
        const double change = fabs(M_new - t->M_t);
        t->M_t = M_new;
        if (change <= 1e-12 * (M_u + fabs(M_new))) {
            return RI_OK;
        }
    }
    return ri_error_set(err, RI_ERR_NUMERIC, "the equivalent Jenkins track did not converge");
}

double ri_p2_jenkins(const ri_jenkins_input *in)
{
    if (!in) {
        return NAN;
    }
    const ri_jenkins_track *t = &in->track;
    const double v[] = {in->P0, in->V, in->M_u, t->K_t, in->M_u + t->M_t};
    for (size_t k = 0; k < sizeof v / sizeof v[0]; k++) {
        if (!isfinite(v[k]) || !(v[k] > 0.0)) {
            return NAN;
        }
    }
    if (!(in->two_alpha >= 0.0) || !isfinite(in->two_alpha) || !isfinite(t->C_t)) {
        return NAN;
    }
    const double M = in->M_u + t->M_t;
    const double damping = 1.0 - t->C_t * FORCES_PI / (4.0 * sqrt(t->K_t * M));
    return in->P0 +
           in->two_alpha * in->V * sqrt(in->M_u / M) * damping * sqrt(t->K_t * in->M_u);
}

/* One second-order low-pass section, direct form II transposed. */
struct biquad {
    double b0, b1, b2, a1, a2;
};

static struct biquad butter_section(double K, double Q)
{
    const double norm = 1.0 / (1.0 + K / Q + K * K);
    struct biquad s;
    s.b0 = K * K * norm;
    s.b1 = 2.0 * s.b0;
    s.b2 = s.b0;
    s.a1 = 2.0 * (K * K - 1.0) * norm;
    s.a2 = (1.0 - K / Q + K * K) * norm;
    return s;
}

/* Filters x[0..n-1] in place through s1 then s2 in the direction step (+1 forwards, -1
 * backwards), zero state. Direct form I with the feedback ordered so that the chain from
 * one output to the next is one product and one difference (y_n = (u_n - a2 y_(n-2)) -
 * a1 y_(n-1), u_n the feed-forward part): the recursion, not the arithmetic, sets the
 * speed. */
static void cascade_run(const struct biquad *s1, const struct biquad *s2, double *x, size_t n,
                        int step)
{
    const struct biquad p = *s1, q = *s2; /* locals: the stores to x cannot alias them */
    double x1 = 0.0, x2 = 0.0, m1 = 0.0, m2 = 0.0, y1 = 0.0, y2 = 0.0;
    double *v = step > 0 ? x : x + n - 1;
    const ptrdiff_t d = step > 0 ? 1 : -1;
    for (size_t k = 0; k < n; k++, v += d) {
        const double in = *v;
        const double mid = (p.b0 * in + p.b1 * x1 + p.b2 * x2 - p.a2 * m2) - p.a1 * m1;
        const double out = (q.b0 * mid + q.b1 * m1 + q.b2 * m2 - q.a2 * y2) - q.a1 * y1;
        x2 = x1;
        x1 = in;
        m2 = m1;
        m1 = mid;
        y2 = y1;
        y1 = out;
        *v = out;
    }
}

/* Index of the maximum of x over [0, n) and its parabolic refinement (offset in samples,
 * value). */
static size_t max_refined(const double *x, size_t n, double *offset, double *value)
{
    size_t m = 0;
    for (size_t i = 1; i < n; i++) {
        if (x[i] > x[m]) {
            m = i;
        }
    }
    *offset = 0.0;
    *value = x[m];
    if (m > 0 && m + 1 < n) {
        const double a = x[m - 1], b = x[m], c = x[m + 1];
        const double den = a - 2.0 * b + c;
        if (den < 0.0) {
            *offset = 0.5 * (a - c) / den;
            *value = b - 0.25 * (a - c) * *offset;
        }
    }
    return m;
}

/* The decimation factor: the largest D with a decimated rate 1 / (D dt) of at least
 * RI_P1P2_RATE_PER_CUTOFF f_c (1: the full rate). */
static size_t decimation_of(double dt, double f_c)
{
    const double d = floor(1.0 / (RI_P1P2_RATE_PER_CUTOFF * f_c * dt));
    return d >= 2.0 ? (size_t)fmin(d, 1e6) : 1;
}

/* y_j = sum_k (D - |k|) x_(jD+k) / D^2, |k| < D, for j = 0 ... n_y - 1 with x_i = f_i - W
 * (x = 0 outside the record), then y_j += a (2 y_j - y_(j-1) - y_(j+1)) with
 * a = (D^2 - 1) / (12 D^2) (y = 0 outside 0 ... n_y - 1). The triangle (two boxes of D,
 * zero phase) has gain 1 - (pi f dt)^2 (D^2 - 1) / 3 + O(f^4): the 3-tap correction
 * cancels the f^2 term. Computed from block sums S0_m = sum_r x_(mD+r),
 * S1_m = sum_r r x_(mD+r) (0 <= r < D): y_j = (S1_(j-1) + D S0_j - S1_j) / D^2; S1 as the
 * sum of the suffix sums sum_(q >= r) x_(mD+q), r = 1 ... D - 1. */
static void decimate(const double *f, size_t n, double W, size_t D, double *y, size_t n_y)
{
    const double inv = 1.0 / ((double)D * (double)D);
    double s1_prev = 0.0;
    for (size_t j = 0; j < n_y; j++) {
        const size_t i0 = j * D;
        const size_t len = i0 >= n ? 0 : (n - i0 < D ? n - i0 : D);
        double acc = 0.0, s1 = 0.0;
        for (size_t r = len; r-- > 1;) {
            acc += f[i0 + r] - W;
            s1 += acc;
        }
        const double s0 = len ? acc + (f[i0] - W) : 0.0;
        y[j] = (s1_prev + (double)D * s0 - s1) * inv;
        s1_prev = s1;
    }
    if (D < 2) {
        return;
    }
    const double a = ((double)D * (double)D - 1.0) * inv / 12.0;
    double prev = 0.0;
    for (size_t j = 0; j < n_y; j++) {
        const double next = j + 1 < n_y ? y[j + 1] : 0.0, cur = y[j];
        y[j] = (1.0 + 2.0 * a) * cur - a * (prev + next);
        prev = cur;
    }
}

int ri_p1p2_extract_at(const double *f, size_t n, double t0, double dt, double W, double f_c,
                       size_t decim, ri_p1p2 *out, ri_error *err)
{
    if (!f || !out) {
        return ri_error_set(err, RI_ERR_NULL, "force record or result is NULL");
    }
    if (n < 3 || !(dt > 0.0) || !isfinite(t0) || !isfinite(W) || !(f_c > 0.0) ||
        !(f_c * dt < 0.25)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "P1/P2 need >= 3 samples, dt > 0 and 0 < f_c < 0.25 / dt (n = %zu, "
                            "dt = %g s, f_c = %g Hz)",
                            n, dt, f_c);
    }
    const size_t D = decim == 0 ? decimation_of(dt, f_c) : decim;
    if (D > 1 && !(f_c * dt * (double)D < 0.25)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "P1/P2: decimation by %zu puts f_c = %g Hz above a quarter of the "
                            "rate",
                            D, f_c);
    }
    const double dt_d = dt * (double)D;
    /* outputs centred in the record (j D <= n - 1), and one more whose triangle still
     * reaches it */
    const size_t n_in = (n - 1) / D + 1, n_y = D > 1 ? n_in + 1 : n_in;
    const size_t pad = (size_t)ceil(PAD_PERIODS / (f_c * dt_d));
    double *x = malloc((n_y + pad) * sizeof *x);
    if (!x) {
        return ri_error_set(err, RI_ERR_NOMEM, "no memory for the P2 filter");
    }
    decimate(f, n, W, D, x, n_y);
    memset(x + n_y, 0, pad * sizeof *x);
    /* 4th-order Butterworth: poles at angles pi/8 and 3 pi/8, Q = 1 / (2 cos angle) */
    const double K = tan(FORCES_PI * f_c * dt_d);
    const struct biquad s1 = butter_section(K, 1.0 / (2.0 * cos(FORCES_PI / 8.0)));
    const struct biquad s2 = butter_section(K, 1.0 / (2.0 * cos(3.0 * FORCES_PI / 8.0)));
    cascade_run(&s1, &s2, x, n_y + pad, 1);
    cascade_run(&s1, &s2, x, n_y + pad, -1);
    double off, val;
    const size_t m2 = max_refined(x, n_in, &off, &val);
    free(x);
    out->P2 = W + val;
    out->t2 = t0 + ((double)m2 + off) * dt_d;
    /* P1: the record up to the sample nearest t2 (m2 itself at the full rate) */
    const double i2 = D > 1 ? floor(((double)m2 + off) * (double)D + 0.5) : (double)m2;
    const size_t n1 = i2 < 0.0 ? 1 : (i2 >= (double)(n - 1) ? n : (size_t)i2 + 1);
    const size_t m1 = max_refined(f, n1, &off, &val);
    out->P1 = val;
    out->t1 = t0 + ((double)m1 + off) * dt;
    return RI_OK;
}

int ri_p1p2_extract(const double *f, size_t n, double t0, double dt, double W, double f_c,
                    ri_p1p2 *out, ri_error *err)
{
    return ri_p1p2_extract_at(f, n, t0, dt, W, f_c, 0, out, err);
}
