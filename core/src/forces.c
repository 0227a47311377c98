/* forces.c — P1 / P2 extraction and the Jenkins et al. (1974) P2 formula (forces.h).
 *
 * Design: the extraction is a zero-phase low-pass (two second-order Butterworth sections,
 * bilinear transform with pre-warping, run forwards then backwards over the record padded
 * with zeros) and two maximum searches; the Jenkins track is a fixed point on the P2
 * frequency. Reasoning and limits: docs/forces.md. */
#include "railimpact/forces.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>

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

/* Filters x[0..n-1] in place in the direction step (+1 forwards, -1 backwards), zero state. */
static void biquad_run(const struct biquad *s, double *x, size_t n, int step)
{
    double z1 = 0.0, z2 = 0.0;
    for (size_t k = 0; k < n; k++) {
        const size_t i = step > 0 ? k : n - 1 - k;
        const double in = x[i], out = s->b0 * in + z1;
        z1 = s->b1 * in - s->a1 * out + z2;
        z2 = s->b2 * in - s->a2 * out;
        x[i] = out;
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

int ri_p1p2_extract(const double *f, size_t n, double t0, double dt, double W, double f_c,
                    ri_p1p2 *out, ri_error *err)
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
    const size_t pad = (size_t)ceil(PAD_PERIODS / (f_c * dt));
    double *x = calloc(n + pad, sizeof *x);
    if (!x) {
        return ri_error_set(err, RI_ERR_NOMEM, "no memory for the P2 filter");
    }
    for (size_t i = 0; i < n; i++) {
        x[i] = f[i] - W;
    }
    /* 4th-order Butterworth: poles at angles pi/8 and 3 pi/8, Q = 1 / (2 cos angle) */
    const double K = tan(FORCES_PI * f_c * dt);
    const struct biquad s1 = butter_section(K, 1.0 / (2.0 * cos(FORCES_PI / 8.0)));
    const struct biquad s2 = butter_section(K, 1.0 / (2.0 * cos(3.0 * FORCES_PI / 8.0)));
    for (int dir = 1; dir >= -1; dir -= 2) {
        biquad_run(&s1, x, n + pad, dir);
        biquad_run(&s2, x, n + pad, dir);
    }
    double off, val;
    const size_t m2 = max_refined(x, n, &off, &val);
    out->P2 = W + val;
    out->t2 = t0 + ((double)m2 + off) * dt;
    free(x);
    const size_t m1 = max_refined(f, m2 + 1, &off, &val);
    out->P1 = val;
    out->t1 = t0 + ((double)m1 + off) * dt;
    return RI_OK;
}
