/* sim_step.c — the exponential step of the wheel/rail interaction (eqs 5–7).
 *
 * Design: every linear part (wheel mass, wheel spring node, track modes) is propagated
 * exactly for a force that is a polynomial in time over the step (linear, quadratic or
 * cubic), using e^{lambda h} and phi1 .. phi4 (series for small |z|). Only the end force
 * (and, for the cubic, the end rate) is unknown; the contact deflection and its rate at
 * the step end are affine in them, so the step reduces to one scalar equation in the end
 * deflection solved by safeguarded Newton (monotone for the linear and quadratic forces).
 * The inner step uses no pow() and no complex library calls (real arithmetic on re/im
 * pairs). */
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
    m->inv_c = 1.0 / w->c;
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

/* 1/(n + 5), n = 0..25: the ratios of phi4's series terms. */
static const double inv_n5[26] = {
    1.0 / 5,  1.0 / 6,  1.0 / 7,  1.0 / 8,  1.0 / 9,  1.0 / 10, 1.0 / 11, 1.0 / 12, 1.0 / 13,
    1.0 / 14, 1.0 / 15, 1.0 / 16, 1.0 / 17, 1.0 / 18, 1.0 / 19, 1.0 / 20, 1.0 / 21, 1.0 / 22,
    1.0 / 23, 1.0 / 24, 1.0 / 25, 1.0 / 26, 1.0 / 27, 1.0 / 28, 1.0 / 29, 1.0 / 30};

void ri_sim_phi(double complex z, double complex phi[4])
{
    const double zr = creal(z), zi = cimag(z);
    if (zr * zr + zi * zi < 1.0) {
        /* |z| < 1: phi4 = sum_n z^n/(n+4)! by its series (the terms shrink by more than
         * n + 5 each: at most 26, stopped below 1e-19, phi4 >= 1/72 there), then
         * phi_k = 1/k! + z phi_{k+1} downwards (|z| < 1 shrinks phi4's error; real
         * arithmetic, no division per term) */
        double ur = 1.0 / 24.0, ui = 0.0, sr = 0.0, si = 0.0;
        for (int n = 0; n < 26; n++) {
            sr += ur;
            si += ui;
            const double nr = (ur * zr - ui * zi) * inv_n5[n];
            ui = (ur * zi + ui * zr) * inv_n5[n];
            ur = nr;
            if (fabs(ur) + fabs(ui) < 1e-19) {
                break;
            }
        }
        phi[3] = sr + si * I;
        phi[2] = 1.0 / 6.0 + z * phi[3];
        phi[1] = 0.5 + z * phi[2];
        phi[0] = 1.0 + z * phi[1];
        return;
    }
    const double complex em1 = (cimag(z) == 0.0) ? expm1(creal(z)) : cexp(z) - 1.0;
    phi[0] = em1 / z;
    phi[1] = (em1 - z) / (z * z);
    phi[2] = (phi[1] - 0.5) / z;       /* phi_{k+1} = (phi_k - 1/k!)/z */
    phi[3] = (phi[2] - 1.0 / 6.0) / z; /* |z| >= 1: at most a digit lost per step */
}

/* ri_sim_phi for real z (the spring node) in real arithmetic: the same operations on the
 * real parts, so the same values, without complex divisions (library calls) and products. */
static void phi_real(double z, double phi[4])
{
    if (z * z < 1.0) {
        double u = 1.0 / 24.0, s = 0.0;
        for (int n = 0; n < 26; n++) {
            s += u;
            u = u * z * inv_n5[n];
            if (fabs(u) < 1e-19) {
                break;
            }
        }
        phi[3] = s;
        phi[2] = 1.0 / 6.0 + z * phi[3];
        phi[1] = 0.5 + z * phi[2];
        phi[0] = 1.0 + z * phi[1];
        return;
    }
    const double em1 = expm1(z);
    phi[0] = em1 / z;
    phi[1] = (em1 - z) / (z * z);
    phi[2] = (phi[1] - 0.5) / z;
    phi[3] = (phi[2] - 1.0 / 6.0) / z;
}

/* Re sum_k resw_k p_k x_k: the modal part of d x_r/dt for modal state x. */
RI_SIM_HOT double rail_rate(const ri_sim_model *m, const double *x_re, const double *x_im)
{
    double r = 0.0;
    for (int k = 0; k < m->n_modes; k++) {
        const double pq_re = m->p_re[k] * x_re[k] - m->p_im[k] * x_im[k];
        const double pq_im = m->p_re[k] * x_im[k] + m->p_im[k] * x_re[k];
        r += m->r_re[k] * pq_re - m->r_im[k] * pq_im;
    }
    return r;
}

/* The rate of delta (d x_w/dt - d x_r/dt) changed by a state increment dv, de, dq. */
static double rate_of(const ri_sim_model *m, double dv, double de, const double *dq_re,
                      const double *dq_im)
{
    return dv + m->lambda_e * de - rail_rate(m, dq_re, dq_im);
}

void ri_sim_coef_make(const ri_sim_model *m, double h, ri_sim_coef *c)
{
    memset(c, 0, sizeof *c);
    c->h = h;
    const double h2 = h * h, h3 = h2 * h, h4 = h2 * h2;
    c->m3 = h2 / (3.0 * m->M);
    c->m6 = h2 / (6.0 * m->M);
    c->mv = h / (2.0 * m->M);
    c->cm = -h4 / (12.0 * m->M);      /* int_0^h (h - s) s (s - h) ds / M */
    c->cv = -h3 / (6.0 * m->M);       /* int_0^h s (s - h) ds / M */
    c->cm4 = -h4 * h / (30.0 * m->M); /* int_0^h (h - s) s^2 (s - h) ds / M */
    c->cv4 = -h4 / (12.0 * m->M);     /* int_0^h s^2 (s - h) ds / M */
    double pe[4];
    const double ze = m->lambda_e * h;
    phi_real(ze, pe);
    c->Ee = exp(ze);
    c->ae = h * (pe[0] - pe[1]) / m->c;
    c->be = h * pe[1] / m->c;
    c->ce = h3 * (2.0 * pe[2] - pe[1]) / m->c;
    c->ce4 = h4 * (6.0 * pe[3] - 2.0 * pe[2]) / m->c;
    double complex ph[4];
    c->bw = c->m6 + c->be;
    c->kw = c->cm + c->ce;
    c->kw4 = c->cm4 + c->ce4;
    double sum_r = 0.0; /* Re sum resw: the direct term of dx_r/dt */
    for (int k = 0; k < m->n_modes; k++) {
        const double complex z = (m->p_re[k] + I * m->p_im[k]) * h;
        ri_sim_phi(z, ph);
        const double complex E = cexp(z), a = h * (ph[0] - ph[1]), b = h * ph[1];
        /* int_0^h e^{p (h - s)} s^n ds = n! h^(n+1) phi_{n+1}(p h) */
        const double complex cq = h3 * (2.0 * ph[2] - ph[1]);
        const double complex cq4 = h4 * (6.0 * ph[3] - 2.0 * ph[2]);
        c->Eq_re[k] = creal(E);
        c->Eq_im[k] = cimag(E);
        c->aq_re[k] = creal(a);
        c->aq_im[k] = cimag(a);
        c->bq_re[k] = creal(b);
        c->bq_im[k] = cimag(b);
        c->cq_re[k] = creal(cq);
        c->cq_im[k] = cimag(cq);
        c->cq4_re[k] = creal(cq4);
        c->cq4_im[k] = cimag(cq4);
        c->br += m->r_re[k] * creal(b) - m->r_im[k] * cimag(b);      /* Re(resw b) */
        c->kr += m->r_re[k] * creal(cq) - m->r_im[k] * cimag(cq);    /* Re(resw cq) */
        c->kr4 += m->r_re[k] * creal(cq4) - m->r_im[k] * cimag(cq4); /* Re(resw cq4) */
        sum_r += m->r_re[k];
    }
    c->beta = c->bw + c->br;
    c->beta3 = c->beta + (c->kw + c->kr) / h2;
    /* rate responses: state increments of a unit g1, cc, c4 (signs as in step_add) */
    c->rg = -rate_of(m, -c->mv, -c->be, c->bq_re, c->bq_im) + 1.0 / m->c + sum_r;
    c->rc = -rate_of(m, -c->cv, -c->ce, c->cq_re, c->cq_im);
    c->r4 = -rate_of(m, -c->cv4, -c->ce4, c->cq4_re, c->cq4_im);
    c->pg = rail_rate(m, c->bq_re, c->bq_im) + sum_r;
    c->pc = rail_rate(m, c->cq_re, c->cq_im);
    c->p4 = rail_rate(m, c->cq4_re, c->cq4_im);
    c->inv_h2 = 1.0 / h2;
    c->inv_h3 = 1.0 / h3;
    c->kkh2 = (c->kw + c->kr) * c->inv_h2;
    c->k4h3 = (c->kw4 + c->kr4) * c->inv_h3;
    c->rch2 = c->rc * c->inv_h2;
    c->r4h3 = c->r4 * c->inv_h3;
    c->A1 = c->beta + c->kkh2 - 2.0 * c->k4h3;
    c->A2 = (c->kw4 + c->kr4) * c->inv_h2;
    c->B1 = c->rg + c->rch2 - 2.0 * c->r4h3;
    c->B2 = c->r4 * c->inv_h2;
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
RI_SIM_HOT double step_known(const ri_sim_model *m, const ri_sim_coef *c,
                             const ri_sim_state *restrict y0, double g0, double xo1,
                             ri_sim_state *restrict y1, double *xr_known)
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
    *xr_known = xr;
    return m->delta0 + y1->xM + y1->e - xr - xo1;
}

/* Adds the end force g1, the quadratic term cc and the cubic term c4 to the known part y1. */
RI_SIM_HOT void step_add(const ri_sim_model *m, const ri_sim_coef *restrict c, double g1,
                         double cc, double c4, ri_sim_state *restrict y1)
{
    y1->xM -= c->m6 * g1 + c->cm * cc + c->cm4 * c4;
    y1->v -= c->mv * g1 + c->cv * cc + c->cv4 * c4;
    y1->e -= c->be * g1 + c->ce * cc + c->ce4 * c4;
    for (int k = 0; k < m->n_modes; k++) {
        y1->q_re[k] += c->bq_re[k] * g1 + c->cq_re[k] * cc + c->cq4_re[k] * c4;
        y1->q_im[k] += c->bq_im[k] * g1 + c->cq_im[k] * cc + c->cq4_im[k] * c4;
    }
}

double ri_sim_step(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                   double g0, double xo1, int contact, double guess, ri_sim_state *y1,
                   double *g1)
{
    double xr;
    const double alpha = step_known(m, c, y0, g0, xo1, y1, &xr); /* delta1 = alpha - beta g1 */
    double d, g;
    if (contact) {
        /* f1 = W + g1 = C_H psi(delta1): delta1 + beta C_H psi(delta1) = alpha + beta W */
        d = ri_sim_hertz_solve(alpha + c->beta * m->W, c->beta * m->C_H, guess, m->newton_tol);
        g = m->C_H * d * sqrt(fabs(d)) - m->W; /* eq. (7), sign-extended */
    } else {
        g = -m->W;
        d = alpha + c->beta * m->W;
    }
    step_add(m, c, g, 0.0, 0.0, y1);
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
    double xr;
    const double alpha = step_known(m, c, y0, g0, xo1, y1, &xr) + (c->kw + c->kr) * G / h2;
    const double d =
        ri_sim_hertz_solve(alpha + c->beta3 * m->W, c->beta3 * m->C_H, guess, m->newton_tol);
    const double g = m->C_H * d * sqrt(fabs(d)) - m->W; /* eq. (7), sign-extended */
    const double cc = (g - G) / h2;
    step_add(m, c, g, cc, 0.0, y1);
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

/* The residual of the fourth-order step's end condition at deflection d (solve4): R,
 * dR/dd, the end rate q of delta and dq/dd. */
typedef struct res4 {
    double R, dR, q, dq;
} res4;

RI_SIM_HOT res4 residual4(const ri_sim_model *m, const ri_sim_coef *c, double a0, double b0,
                          double d)
{
    const double CH = m->C_H, s = sqrt(fabs(d)), k = 1.5 * CH * s, g = CH * d * s - m->W;
    const double D = 1.0 / (1.0 + c->B2 * k);
    res4 o;
    o.q = (b0 - c->B1 * g) * D;
    o.R = d + c->A1 * g + c->A2 * k * o.q - a0;
    const double kp = s > 0.0 ? (d > 0.0 ? 0.75 : -0.75) * CH / s : 0.0; /* dk/dd */
    o.dq = -(c->B1 * k + o.q * c->B2 * kp) * D;
    o.dR = 1.0 + c->A1 * k + c->A2 * (kp * o.q + k * o.dq);
    return o;
}

/* The root of the fourth-order step's residual (solve4) in a bracket: R(lo) < 0 < R(hi),
 * by Illinois (false position, the residual at an end kept twice in a row halved:
 * superlinear even where R bends sharply, as near d = 0), until the bracket is narrower
 * than newton_tol (or rounding). NAN if that takes too long. */
static double solve4_bracket(const ri_sim_model *m, const ri_sim_coef *c, double a0, double b0,
                             double lo, double R_lo, double hi, double R_hi, double *rate)
{
    int side = 0;
    for (int it = 0; it < 60; it++) {
        double d = lo - R_lo * (hi - lo) / (R_hi - R_lo);
        d = d > lo && d < hi ? d : 0.5 * (lo + hi);
        const res4 r = residual4(m, c, a0, b0, d);
        if (r.R == 0.0 || hi - lo <= fmax(m->newton_tol, 4.0 * DBL_EPSILON * fmax(-lo, hi))) {
            *rate = r.q;
            return d;
        }
        if (r.R < 0.0) {
            lo = d;
            R_lo = r.R;
            R_hi *= side == -1 ? 0.5 : 1.0;
            side = -1;
        } else {
            hi = d;
            R_hi = r.R;
            R_lo *= side == 1 ? 0.5 : 1.0;
            side = 1;
        }
    }
    return NAN;
}

/* The end deflection of the fourth-order step: root of
 *   R(d) = d + A1 g(d) + A2 k(d) q(d) - a0,  q(d) = (b0 - B1 g(d)) / (1 + B2 k(d)),
 * g = C_H psi(d) - W, k = dg/dd = 1.5 C_H |d|^(1/2) (q is the end rate of delta, g1' = k q).
 * Newton from guess; it stops as ri_sim_hertz_solve does (in the quadratic phase the error
 * after a step is ~ step^2 |R''| / (2 R') <= 0.25 step^2 / |d|), else a step that does not
 * reduce |R| is halved. Near d = 0, where k has an infinite slope and those relative tests
 * cannot hold, Newton's steps overshoot and stall: a step that crosses the root without
 * reducing |R| hands over to solve4_bracket on the two points (R rises with d there). *rate
 * = q at the root (linearised over the last step). Returns NAN if it does not converge (the
 * step is then rejected and retried shorter, where the A2 term, ~h^2, is small and R is
 * close to the monotone residual of the third-order step). */
static double solve4(const ri_sim_model *m, const ri_sim_coef *c, double a0, double b0,
                     double guess, double *rate)
{
    double d = guess;
    res4 r = residual4(m, c, a0, b0, d);
    for (int it = 0; it < 30; it++) {
        const double step = -r.R / r.dR, st = fabs(step), ad = fabs(d + step);
        if (st <= 3e-8 * ad || (st <= 1e-3 * ad && 0.25 * st * st <= m->newton_tol * ad) ||
            r.R == 0.0) {
            *rate = r.q + r.dq * step;
            return d + step;
        }
        double lam = 1.0;
        res4 rn = residual4(m, c, a0, b0, d + step);
        if (!(fabs(rn.R) < fabs(r.R)) && (rn.R < 0.0) != (r.R < 0.0)) {
            return r.R < 0.0 ? solve4_bracket(m, c, a0, b0, d, r.R, d + step, rn.R, rate)
                             : solve4_bracket(m, c, a0, b0, d + step, rn.R, d, r.R, rate);
        }
        while (!(fabs(rn.R) < fabs(r.R)) && lam > 1e-3) {
            lam *= 0.5;
            rn = residual4(m, c, a0, b0, d + lam * step);
        }
        d += lam * step;
        r = rn;
    }
    return NAN;
}

/* The end-state change (delta, x_w, x_r) of a cubic force term c4 s^2 (s - h) with the end
 * force re-solved (linearised about the solution, contact stiffness kH) into est. */
RI_SIM_HOT void cubic_response(const ri_sim_coef *c, double c4, double kH, ri_sim_est *est)
{
    const double dd = (c->kw4 + c->kr4) * c4 / (1.0 + c->beta3 * kH);
    const double dg = kH * dd;
    est->d = dd;
    est->xw = -(c->bw + c->kw * c->inv_h2) * dg + c->kw4 * c4;
    est->xr = (c->br + c->kr * c->inv_h2) * dg - c->kr4 * c4;
}

double ri_sim_step4(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                    double g0, double gdot0, double xo1, double dxo1, double eps_o,
                    double guess, ri_sim_state *y1, double *g1, ri_sim_est *est,
                    ri_sim_rail *rail)
{
    const double h = c->h, G = g0 + gdot0 * h, P = 2.0 * g0 + gdot0 * h;
    double xrk;
    const double dk = step_known(m, c, y0, g0, xo1, y1, &xrk);
    const double prk = rail_rate(m, y1->q_re, y1->q_im);
    const double rk = y1->v + m->lambda_e * y1->e - prk - dxo1;
    const double a0 = dk + c->kkh2 * G - c->k4h3 * P;
    const double b0 = rk + c->rch2 * G - c->r4h3 * P;
    double rate = 0.0;
    const double d = solve4(m, c, a0, b0, guess, &rate);
    if (!isfinite(d)) {
        return NAN;
    }
    const double s = sqrt(fabs(d)), kH = 1.5 * m->C_H * s;
    const double g = m->C_H * d * s - m->W; /* eq. (7), sign-extended */
    const double gd = kH * rate;            /* g1' */
    const double cc = (g - G) * c->inv_h2, c4 = (h * gd - 2.0 * g + P) * c->inv_h3;
    step_add(m, c, g, cc, c4, y1);
    *g1 = g;
    rail->xr = xrk + c->br * g + c->kr * cc + c->kr4 * c4;
    rail->dxr = prk + c->pg * g + c->pc * cc + c->p4 * c4;
    /* The third-order step solves F3(delta) = delta - a3 + beta3 g(delta) = 0; at this
     * solution F3 = -(kw4 + kr4) c4, so one Newton step gives its deflection: the end
     * state differs by the response to the cubic term with the end force re-solved */
    cubic_response(c, c4, kH, est);
    if (eps_o != 0.0) {
        /* x_o off its cubic by eps_o at mid-step moves the force there by about
         * kH eps_o / (1 + beta3 kH); modelled as a cubic term of that amplitude */
        ri_sim_est eo;
        cubic_response(c, 8.0 * kH * eps_o / (1.0 + c->beta3 * kH) * c->inv_h3, kH, &eo);
        est->d = fabs(est->d) + fabs(eo.d);
        est->xw = fabs(est->xw) + fabs(eo.xw);
        est->xr = fabs(est->xr) + fabs(eo.xr);
    }
    return d;
}
