/* sim_step.c — the exponential step of the wheel/rail interaction (eqs 5–7).
 *
 * Design: every linear part (wheel mass, wheel spring node, track modes) is propagated
 * exactly for a force that is linear in time over the step, using e^{lambda h},
 * phi1 and phi2 (series for small |z|). Only the end force is unknown; the contact
 * deflection at the step end is affine in it, delta1 = alpha - beta g1, so the step
 * reduces to one monotone scalar equation solved by safeguarded Newton. The inner
 * step uses no pow() and no complex library calls (real arithmetic on re/im pairs). */
#include <float.h>
#include <math.h>
#include <string.h>

#include "sim_impl.h"

static int modes_pair(ri_sim_model *m, const double complex p[4], const double complex r[4])
{
    int n_pos = 0, n_neg = 0;
    for (int k = 0; k < 4; k++) {
        const double tol = 1e-12 * cabs(p[k]);
        n_pos += cimag(p[k]) > tol;
        n_neg += cimag(p[k]) < -tol;
    }
    const int paired = n_pos == n_neg;
    m->n_modes = 0;
    for (int k = 0; k < 4; k++) {
        const double tol = 1e-12 * cabs(p[k]);
        const int is_real = fabs(cimag(p[k])) <= tol;
        if (paired && cimag(p[k]) < -tol) {
            continue; /* the conjugate of a kept pole */
        }
        const double wgt = (paired && !is_real) ? 2.0 : 1.0;
        const int i = m->n_modes++;
        m->p_re[i] = creal(p[k]);
        m->p_im[i] = is_real && paired ? 0.0 : cimag(p[k]);
        m->r_re[i] = wgt * creal(r[k]);
        m->r_im[i] = is_real && paired ? 0.0 : wgt * cimag(r[k]);
        if (fabs(m->p_im[i]) > m->omega_max) {
            m->omega_max = fabs(m->p_im[i]);
        }
    }
    return paired;
}

int ri_sim_model_init(ri_sim_model *m, const ri_wheel *w, const ri_rational *tr, double W,
                      ri_error *err)
{
    memset(m, 0, sizeof *m);
    double complex p[4], r[4];
    const int rc = ri_rational_modes(tr, p, r, err);
    if (rc < 0) {
        return rc;
    }
    m->M = w->M;
    m->K = w->K;
    m->c = w->c;
    m->C_H = w->C_H;
    m->W = W;
    m->lambda_e = -w->K / w->c;
    modes_pair(m, p, r);
    m->delta0 = cbrt((W / w->C_H) * (W / w->C_H)); /* eq. (7) at f = W */
    m->H0 = creal(ri_rational_eval(tr, 0.0));
    if (!(m->H0 > 0.0) || !isfinite(m->H0)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "track: static receptance H_r(0) = b4/a4 must be > 0 (got %g)",
                            m->H0);
    }
    return RI_OK;
}

void ri_sim_phi(double complex z, double complex *phi1, double complex *phi2,
                double complex *phi3)
{
    if (cabs(z) < 0.5) {
        /* phi_k = sum z^n/(n+k)!: phi1 = sum u_n, phi2 = sum u_n/(n+2), phi3 = sum
         * u_n/((n+2)(n+3)), u_n = z^n/(n+1)!; |z| < 0.5: 18 terms leave < 1e-22 */
        double complex u = 1.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (int n = 0; n < 18; n++) {
            s1 += u;
            s2 += u / (double)(n + 2);
            s3 += u / ((double)(n + 2) * (double)(n + 3));
            u *= z / (double)(n + 2);
        }
        *phi1 = s1;
        *phi2 = s2;
        if (phi3) {
            *phi3 = s3;
        }
        return;
    }
    const double complex ez = cexp(z);
    const double complex em1 = (cimag(z) == 0.0) ? expm1(creal(z)) : ez - 1.0;
    *phi1 = em1 / z;
    *phi2 = (em1 - z) / (z * z);
    if (phi3) {
        *phi3 = (*phi2 - 0.5) / z; /* phi_{k+1} = (phi_k - 1/k!)/z */
    }
}

void ri_sim_coef_make(const ri_sim_model *m, double h, ri_sim_coef *c)
{
    memset(c, 0, sizeof *c);
    c->h = h;
    const double h2 = h * h, h3 = h2 * h;
    c->m3 = h2 / (3.0 * m->M);
    c->m6 = h2 / (6.0 * m->M);
    c->mv = h / (2.0 * m->M);
    c->cm = -h2 * h2 / (12.0 * m->M); /* int_0^h (h - s) s (s - h) ds / M */
    c->cv = -h3 / (6.0 * m->M);       /* int_0^h s (s - h) ds / M */
    double complex p1, p2, p3;
    const double ze = m->lambda_e * h;
    ri_sim_phi(ze, &p1, &p2, &p3);
    c->Ee = exp(ze);
    c->ae = h * creal(p1 - p2) / m->c;
    c->be = h * creal(p2) / m->c;
    c->ce = h3 * creal(2.0 * p3 - p2) / m->c;
    c->bw = c->m6 + c->be;
    c->kw = c->cm + c->ce;
    for (int k = 0; k < m->n_modes; k++) {
        const double complex z = (m->p_re[k] + I * m->p_im[k]) * h;
        ri_sim_phi(z, &p1, &p2, &p3);
        const double complex E = cexp(z), a = h * (p1 - p2), b = h * p2;
        const double complex cq = h3 * (2.0 * p3 - p2);
        c->Eq_re[k] = creal(E);
        c->Eq_im[k] = cimag(E);
        c->aq_re[k] = creal(a);
        c->aq_im[k] = cimag(a);
        c->bq_re[k] = creal(b);
        c->bq_im[k] = cimag(b);
        c->cq_re[k] = creal(cq);
        c->cq_im[k] = cimag(cq);
        c->br += m->r_re[k] * creal(b) - m->r_im[k] * cimag(b);   /* Re(resw b) */
        c->kr += m->r_re[k] * creal(cq) - m->r_im[k] * cimag(cq); /* Re(resw cq) */
    }
    c->beta = c->bw + c->br;
    c->beta3 = c->beta + (c->kw + c->kr) / h2;
}

double ri_sim_xw(const ri_sim_state *y)
{
    return y->xM + y->e;
}

double ri_sim_xr(const ri_sim_model *m, const ri_sim_state *y)
{
    double xr = 0.0;
    for (int k = 0; k < m->n_modes; k++) {
        xr += m->r_re[k] * y->q_re[k] - m->r_im[k] * y->q_im[k];
    }
    return xr;
}

/* d(x_M + e)/dt = v + lambda_e e - g / c (eq. 6) */
double ri_sim_dxw(const ri_sim_model *m, const ri_sim_state *y, double g)
{
    return y->v + m->lambda_e * y->e - g / m->c;
}

/* d x_r/dt = Re sum resw (p q + g) (eq. 5) */
double ri_sim_dxr(const ri_sim_model *m, const ri_sim_state *y, double g)
{
    double d = 0.0;
    for (int k = 0; k < m->n_modes; k++) {
        const double dq_re = m->p_re[k] * y->q_re[k] - m->p_im[k] * y->q_im[k] + g;
        const double dq_im = m->p_re[k] * y->q_im[k] + m->p_im[k] * y->q_re[k];
        d += m->r_re[k] * dq_re - m->r_im[k] * dq_im;
    }
    return d;
}

double ri_sim_hertz_solve(double a, double bC, double guess, double tol)
{
    if (a == 0.0) {
        return 0.0;
    }
    double lo = a > 0.0 ? 0.0 : a, hi = a > 0.0 ? a : 0.0;
    /* G is convex for d > 0 and concave for d < 0: Newton from the far end of the
     * bracket (d = a) converges monotonically; a guess inside is used if given. */
    double d = (guess > lo && guess < hi) ? guess : a;
    for (int it = 0; it < 60; it++) {
        const double s = sqrt(fabs(d));
        const double G = d + bC * d * s - a;
        if (G > 0.0) {
            hi = d;
        } else if (G < 0.0) {
            lo = d;
        } else {
            return d;
        }
        double dn = d - G / (1.0 + 1.5 * bC * s);
        if (!(dn > lo && dn < hi)) {
            dn = 0.5 * (lo + hi);
        }
        const double step = fabs(dn - d);
        d = dn;
        /* in the quadratic phase (step << |d|) the error after a step is below
         * 0.25 step^2 / |d|, since |G''| / 2G' <= 0.25 / |d| */
        const double ad = fabs(d);
        if (step <= 3e-8 * ad || (step <= 1e-3 * ad && 0.25 * step * step <= tol * ad) ||
            hi - lo <= 4.0 * DBL_EPSILON * ad) {
            break;
        }
    }
    return d;
}

/* The end state with the end force g1 = 0 (what is known at the start) into y1; returns
 * alpha of delta1 = alpha - beta g1. */
static double step_known(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                         double g0, double xo1, ri_sim_state *y1)
{
    y1->xM = y0->xM + y0->v * c->h - c->m3 * g0;
    y1->v = y0->v - c->mv * g0;
    y1->e = c->Ee * y0->e - c->ae * g0;
    double xr = 0.0;
    for (int k = 0; k < m->n_modes; k++) {
        const double qr =
            c->Eq_re[k] * y0->q_re[k] - c->Eq_im[k] * y0->q_im[k] + c->aq_re[k] * g0;
        const double qi =
            c->Eq_re[k] * y0->q_im[k] + c->Eq_im[k] * y0->q_re[k] + c->aq_im[k] * g0;
        y1->q_re[k] = qr;
        y1->q_im[k] = qi;
        xr += m->r_re[k] * qr - m->r_im[k] * qi;
    }
    return m->delta0 + y1->xM + y1->e - xr - xo1;
}

/* Adds the end force g1 and the quadratic term cc to the known part y1. */
static void step_add(const ri_sim_model *m, const ri_sim_coef *c, double g1, double cc,
                     ri_sim_state *y1)
{
    y1->xM -= c->m6 * g1 + c->cm * cc;
    y1->v -= c->mv * g1 + c->cv * cc;
    y1->e -= c->be * g1 + c->ce * cc;
    for (int k = 0; k < m->n_modes; k++) {
        y1->q_re[k] += c->bq_re[k] * g1 + c->cq_re[k] * cc;
        y1->q_im[k] += c->bq_im[k] * g1 + c->cq_im[k] * cc;
    }
}

double ri_sim_step(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                   double g0, double xo1, int contact, double guess, ri_sim_state *y1,
                   double *g1)
{
    const double alpha = step_known(m, c, y0, g0, xo1, y1); /* delta1 = alpha - beta g1 */
    double d, g;
    if (contact) {
        /* f1 = W + g1 = C_H psi(delta1): delta1 + beta C_H psi(delta1) = alpha + beta W */
        d = ri_sim_hertz_solve(alpha + c->beta * m->W, c->beta * m->C_H, guess, m->newton_tol);
        g = m->C_H * d * sqrt(fabs(d)) - m->W; /* eq. (7), sign-extended */
    } else {
        g = -m->W;
        d = alpha + c->beta * m->W;
    }
    step_add(m, c, g, 0.0, y1);
    *g1 = g;
    return d;
}

double ri_sim_step3(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                    double g0, double gdot0, double xo1, double guess, ri_sim_state *y1,
                    double *g1, ri_sim_est *est)
{
    /* g(s) = g0 + gdot0 s + cc s^2 through g1 at s = h is the linear interpolant plus
     * cc s (s - h), cc = (g1 - G) / h^2 with G = g0 + gdot0 h: the end deflection stays
     * affine in g1, delta1 = alpha + (kw + kr) G / h^2 - beta3 g1 */
    const double h2 = c->h * c->h, G = g0 + gdot0 * c->h;
    const double alpha = step_known(m, c, y0, g0, xo1, y1) + (c->kw + c->kr) * G / h2;
    const double d =
        ri_sim_hertz_solve(alpha + c->beta3 * m->W, c->beta3 * m->C_H, guess, m->newton_tol);
    const double g = m->C_H * d * sqrt(fabs(d)) - m->W; /* eq. (7), sign-extended */
    const double cc = (g - G) / h2;
    step_add(m, c, g, cc, y1);
    *g1 = g;
    /* The second-order step solves F2(delta) = delta - alpha2 + beta g(delta) = 0; at this
     * solution F2 = -(kw + kr) cc, so one Newton step gives its deflection, and its end
     * force differs by k_H times that (k_H = dg/d delta = 1.5 C_H |delta|^(1/2)). */
    const double kH = 1.5 * m->C_H * sqrt(fabs(d));
    const double dd = -(c->kw + c->kr) * cc / (1.0 + c->beta * kH); /* delta3 - delta2 */
    const double dg = kH * dd;
    est->d = dd;
    est->xw = -(c->bw * dg + c->kw * cc);
    est->xr = c->br * dg + c->kr * cc;
    return d;
}
