/* sim_impl.h — private pieces of the time-domain interaction (sim.c, sim_step.c).
 *
 * All states are PERTURBATIONS from the static equilibrium under W, and the force
 * enters as g = f - W, so the equilibrium is the zero state exactly:
 *   wheel mass (eq. 6):   M dv/dt = -g,  dx_M/dt = v
 *   spring node (eq. 6):  de/dt = lambda_e e - g / c,  lambda_e = -K / c
 *   track modes (eq. 5):  dq_k/dt = p_k q_k + g,  x_r = Re sum_k resw_k q_k
 *   contact (eq. 7):      delta = delta0 + (x_M + e) - x_r - x_o,  f = C_H psi(delta)
 * Conjugate pole pairs are integrated once (the one with Im p > 0) with the residue
 * doubled (resw = 2 res); real poles keep resw = res. */
#ifndef RAILIMPACT_SIM_IMPL_H
#define RAILIMPACT_SIM_IMPL_H

#include <complex.h>

#include "railimpact/sim.h"

#define RI_SIM_MAX_MODES 4

/* The functions of the per-attempt path (sim.c: plan, trial, step end, acceptance, the
 * controller; sim_step.c: the step's parts and the Newton residual): GCC -O3 kept them out of
 * line, and their calls were ~13 % of a run's instructions (issue 10, session 6: 0.844 ->
 * 0.732 M at 160 km/h, results byte-identical); inlined wherever they are used. */
#if defined(__GNUC__) || defined(__clang__)
#define RI_SIM_HOT static inline __attribute__((always_inline))
#else
#define RI_SIM_HOT static inline
#endif

/* The linear model, independent of the joint. */
typedef struct ri_sim_model {
    double M, K, c, C_H, W;
    double lambda_e; /* -K / c, 1/s */
    int n_modes;     /* integrated modes (one per conjugate pair) */
    double p_re[RI_SIM_MAX_MODES], p_im[RI_SIM_MAX_MODES];
    double r_re[RI_SIM_MAX_MODES], r_im[RI_SIM_MAX_MODES]; /* resw */
    double delta0;     /* static Hertz deflection (W / C_H)^(2/3), m */
    double H0;         /* H_r(0), m/N */
    double omega_max;  /* largest |Im p_k|, rad/s */
    double newton_tol; /* m: accuracy of the implicit end deflection (0: to rounding) */
    double inv_c;      /* 1 / c (the rate of the spring node, per step) */
} ri_sim_model;

/* Exact propagation coefficients for one step size h (force linear over the step):
 *   e1 = Ee e0 - ae g0 - be g1,   q1 = Eq q0 + aq g0 + bq g1,
 *   x1 = x0 + v0 h - m3 g0 - m6 g1,   v1 = v0 - mv (g0 + g1),
 * with a = h (phi1 - phi2), b = h phi2 (divided by c for the spring node),
 * m3 = h^2/(3M), m6 = h^2/(6M), mv = h/(2M); beta = d(delta1)/d(-g1) > 0. */
typedef struct ri_sim_coef {
    double h, m3, m6, mv;
    double Ee, ae, be;
    double Eq_re[RI_SIM_MAX_MODES], Eq_im[RI_SIM_MAX_MODES];
    double aq_re[RI_SIM_MAX_MODES], aq_im[RI_SIM_MAX_MODES];
    double bq_re[RI_SIM_MAX_MODES], bq_im[RI_SIM_MAX_MODES];
    double beta;
    /* The quadratic force term of the third-order scheme (sim.c, RI_SIM_SCHEME_EXP3): a
     * force perturbation g_c(s) = c s (s - h) over the step moves the end state by
     *   x -= cm c,  v -= cv c,  e -= ce c,  q += cq c,
     * cm = -h^4/(12M), cv = -h^3/(6M), ce = h^3 (2 phi3 - phi2)/c (spring node),
     * cq = h^3 (2 phi3 - phi2) (modes); the wheel and rail displacements by -kw c and
     * +kr c. bw = m6 + be and br = Re(resw bq) are the same for the end force g1
     * (beta = bw + br). beta3 = beta + (kw + kr)/h^2: d(delta1)/d(-g1) of that scheme. */
    double cm, cv, ce;
    double cq_re[RI_SIM_MAX_MODES], cq_im[RI_SIM_MAX_MODES];
    double bw, br, kw, kr, beta3;
    /* The cubic force term of the fourth-order scheme (RI_SIM_SCHEME_EXP4): g_4(s) =
     * c4 s^2 (s - h) moves the end state by x -= cm4 c4, v -= cv4 c4, e -= ce4 c4,
     * q += cq4 c4, cm4 = -h^5/(30M), cv4 = -h^4/(12M), ce4 = h^4 (6 phi4 - 2 phi3)/c,
     * cq4 = h^4 (6 phi4 - 2 phi3); the wheel and rail displacements by -kw4 c4, +kr4 c4.
     * The end rate of delta drops by rg g1 + rc cc + r4 c4 (rg includes the direct terms
     * -g/c of dx_w/dt and Re sum resw g of dx_r/dt). With the Hermite data of the step,
     * cc = (g1 - G)/h^2, c4 = (h g1' - 2 g1 + P)/h^3 (G = g0 + h g0', P = 2 g0 + h g0'):
     *   delta1 = a0 - A1 g1 - A2 g1',  a0 = delta_known + kkh2 G - k4h3 P,
     *   rate1  = b0 - B1 g1 - B2 g1',  b0 = rate_known + rch2 G - r4h3 P,
     * with kkh2 = (kw + kr)/h^2, k4h3 = (kw4 + kr4)/h^3, rch2 = rc/h^2, r4h3 = r4/h^3. */
    double cm4, cv4, ce4;
    double cq4_re[RI_SIM_MAX_MODES], cq4_im[RI_SIM_MAX_MODES];
    double kw4, kr4, rg, rc, r4;
    double pg, pc, p4; /* d x_r/dt at the end rises by pg g1 + pc cc + p4 c4 */
    double kkh2, k4h3, rch2, r4h3, A1, A2, B1, B2, inv_h2, inv_h3;
} ri_sim_coef;

typedef struct ri_sim_state {
    double xM, v, e;
    double q_re[RI_SIM_MAX_MODES], q_im[RI_SIM_MAX_MODES];
} ri_sim_state;

/* The trials (steps of arbitrary length) event location took in the last run of ws. */
long ri_sim_locate_trials(const ri_sim *ws);

/* Builds the model (poles/residues via ri_rational_modes). */
int ri_sim_model_init(ri_sim_model *m, const ri_wheel *w, const ri_rational *tr, double W,
                      ri_error *err);

/* phi[k-1] = phi_k(z) = sum_n z^n/(n+k)!, k = 1..4: phi1 = (e^z - 1)/z, phi2 = (e^z - 1 -
 * z)/z^2, phi3 = (e^z - 1 - z - z^2/2)/z^3, phi4 = (phi3 - 1/6)/z, without cancellation. */
void ri_sim_phi(double complex z, double complex phi[4]);

void ri_sim_coef_make(const ri_sim_model *m, double h, ri_sim_coef *c);

/* Wheel displacement x_M + e and rail displacement x_r of a state (rel. to static); here, not
 * in sim_step.c, so that sim.c's per-attempt path inlines them. */
static inline double ri_sim_xw(const ri_sim_state *y)
{
    return y->xM + y->e;
}

static inline double ri_sim_xr(const ri_sim_model *m, const ri_sim_state *y)
{
    double xr = 0.0;
    for (int k = 0; k < m->n_modes; k++) {
        xr += m->r_re[k] * y->q_re[k] - m->r_im[k] * y->q_im[k];
    }
    return xr;
}

/* Their time derivatives for force perturbation g: d(x_M + e)/dt = v + lambda_e e - g / c
 * (eq. 6), d x_r/dt = Re sum resw (p q + g) (eq. 5). */
static inline double ri_sim_dxw(const ri_sim_model *m, const ri_sim_state *y, double g)
{
    return y->v + m->lambda_e * y->e - g * m->inv_c;
}

static inline double ri_sim_dxr(const ri_sim_model *m, const ri_sim_state *y, double g)
{
    double d = 0.0;
    for (int k = 0; k < m->n_modes; k++) {
        const double dq_re = m->p_re[k] * y->q_re[k] - m->p_im[k] * y->q_im[k] + g;
        const double dq_im = m->p_re[k] * y->q_im[k] + m->p_im[k] * y->q_re[k];
        d += m->r_re[k] * dq_re - m->r_im[k] * dq_im;
    }
    return d;
}

/* Root of delta + bC psi(delta) = a, psi(d) = d |d|^(1/2) (monotone, C^1): safeguarded
 * Newton in the bracket between 0 and a, started at guess if it lies inside. Stops
 * when the error bound of the quadratic phase is below tol (m), or at rounding
 * (tol = 0: always to ~1e-15 relative). */
double ri_sim_hertz_solve(double a, double bC, double guess, double tol);

/* One step of c->h from y0 (force perturbation g0) onto x_o1 = x_o at the step end.
 * contact != 0: g1 solved implicitly with the sign-extended Hertz law; otherwise
 * g1 = -W (free flight, exact). Writes y1 and *g1, returns delta at the step end. */
double ri_sim_step(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                   double g0, double xo1, int contact, double guess, ri_sim_state *y1,
                   double *g1);

/* Local error estimate of a third-order step: the end values of the second-order step
 * (force linear over the step) minus those of the third-order one, linearised about its
 * solution. */
typedef struct ri_sim_est {
    double d, xw, xr; /* m: contact deflection, wheel and rail displacement */
} ri_sim_est;

/* One third-order step of c->h in contact (sim.c, RI_SIM_SCHEME_EXP3): the force is the
 * quadratic through g0, its rate gdot0 at the start and the implicit g1 at the end
 * (Hermite-Birkhoff interpolation), every linear part propagated exactly for it. Writes
 * y1, *g1 and *est, returns delta at the step end. */
double ri_sim_step3(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                    double g0, double gdot0, double xo1, double guess, ri_sim_state *y1,
                    double *g1, ri_sim_est *est);

/* One fourth-order step of c->h in contact (sim.c, RI_SIM_SCHEME_EXP4): the force is the
 * cubic Hermite interpolant of g0, its rate gdot0 at the start and the implicit end force
 * g1 and end rate g1' = k_H(delta1) d(delta1)/dt, every linear part propagated exactly for
 * it; dxo1 is d x_o/dt at the step end (the left slope at a kink). One scalar equation in
 * delta1 (safeguarded Newton). Writes y1, *g1 and *est (the embedded third-order step of
 * ri_sim_step3 minus this one, linearised; plus, if eps_o != 0, the effect of x_o
 * deviating by eps_o from its cubic Hermite at mid-step, which the force model does not
 * see) and *rail (x_r and its rate at the end, from the step's own sums), returns delta
 * at the step end, or NAN if the end force was not found (the caller rejects the step). */
typedef struct ri_sim_rail {
    double xr, dxr; /* m, m/s: x_r and d x_r/dt of the end state */
} ri_sim_rail;

double ri_sim_step4(const ri_sim_model *m, const ri_sim_coef *c, const ri_sim_state *y0,
                    double g0, double gdot0, double xo1, double dxo1, double eps_o,
                    double guess, ri_sim_state *y1, double *g1, ri_sim_est *est,
                    ri_sim_rail *rail);

/* The system linearised about the static equilibrium past the joint (sim_lin.c): the Hertz
 * law of eq. (7) replaced by its tangent k_H0 = 1.5 W / delta0, x_o constant. Outputs, in
 * this order: delta - delta0, the wheel-mass velocity v, x_r and x_w - x_o. */
#define RI_SIM_LIN_N (3 + 2 * RI_SIM_MAX_MODES)
enum {
    RI_SIM_LIN_D = 0,
    RI_SIM_LIN_VEL = 1,
    RI_SIM_LIN_XR = 2,
    RI_SIM_LIN_XW = 3,
    RI_SIM_LIN_OUT = 4
};

typedef struct ri_sim_lin {
    int n;        /* real states: u = x_M - x_o, v, e, Re q_k, Im q_k */
    int n_modes;  /* kept eigenvalues (one per conjugate pair, Im >= 0) */
    double kH0;   /* N/m: the tangent of eq. (7) at f = W */
    double kappa; /* N/m^2: its second-order term, 0.375 W / delta0^2 */
    double complex lam[RI_SIM_LIN_N];
    int pair[RI_SIM_LIN_N];                          /* lam[i] stands for a conjugate pair */
    double complex vinv[RI_SIM_LIN_N][RI_SIM_LIN_N]; /* rows of V^-1 */
    double complex rv[RI_SIM_LIN_OUT][RI_SIM_LIN_N]; /* output row . V_i */
    double complex w[RI_SIM_LIN_N];                  /* (V^-1 b)_i, b: the force input */
    double rw_re[RI_SIM_LIN_OUT][RI_SIM_LIN_N], rw_im[RI_SIM_LIN_OUT][RI_SIM_LIN_N]; /* rv w */
} ri_sim_lin;

/* Each output o is Re sum_j (c_re + i c_im)[o][j] e^{lambda_j tau}, tau from the state the
 * amplitudes were taken at; bound[o] = sum_j |c[o][j]| >= |output o| for all tau >= 0
 * (every Re lambda < 0), the terms left out included. The force perturbation is g =
 * d (kH0 + kappa d), d the first output (kappa = 0: the tangent alone); resid bounds the
 * force the model leaves out, for all tau >= 0 (INFINITY if |d| may exceed 0.1 delta0). */
#define RI_SIM_LIN_TERMS 32
typedef struct ri_sim_lin_amp {
    int n;
    double lam_re[RI_SIM_LIN_TERMS], lam_im[RI_SIM_LIN_TERMS];
    double c_re[RI_SIM_LIN_OUT][RI_SIM_LIN_TERMS], c_im[RI_SIM_LIN_OUT][RI_SIM_LIN_TERMS];
    double bound[RI_SIM_LIN_OUT];
    double kH0, kappa, resid;
    double sigma; /* 1/s: the slowest decay rate of delta's homogeneous terms */
} ri_sim_lin_amp;

/* The decomposition of model m; RI_OK, or < 0 if it is not usable (then no linear tail). */
int ri_sim_lin_make(const ri_sim_model *m, ri_sim_lin *L);

/* The amplitudes of state y with x_o = xo; terms below eps scale[o] for every output o
 * are left out (they stay below it: |e^{lambda tau}| <= 1). quad: with the second-order
 * term of the Hertz law as a forcing of the linear system (its particular solution and
 * the modal coordinates it shifts). If a cheap lower bound of resid already exceeds
 * resid_max (or |d| may exceed 0.1 delta0), only resid (that bound, or INFINITY),
 * bound[0] and sigma are set (n = 0). 0 if there are more terms than a holds. */
int ri_sim_lin_amps(const ri_sim_model *m, const ri_sim_lin *L, const ri_sim_state *y,
                    double xo, const double scale[RI_SIM_LIN_OUT], double eps, int quad,
                    double resid_max, ri_sim_lin_amp *a);

/* A time tau >= 0 before which the settling criterion |g| <= thr[0] (g = d (kH0 + kappa d), d
 * the first output), |v| <= thr[1], |x_r| <= thr[2] fails at every instant, 0 if none is
 * shown. The largest oscillating term of (g, v, x_r), each scaled by its threshold (|g| >=
 * |d| (kH0 - kappa B_d)), is a vector e^{Re mu tau} M (cos, sin) whose largest component is
 * at least sigma_min(M) e^{Re mu tau} / sqrt(3); every other term adds at most its amplitude
 * at tau = 0, R0 (all decay): the criterion fails while sigma_min e^{Re mu tau} / sqrt(3) > 1
 * + R0. */
double ri_sim_lin_fail_until(const ri_sim_lin_amp *a, const double thr[3]);

/* E_j = e^{lambda_j tau} of the kept modes. */
void ri_sim_lin_factors(const ri_sim_lin_amp *a, double tau, double *E_re, double *E_im);

/* Output o for the factors E. */
double ri_sim_lin_out(const ri_sim_lin_amp *a, int o, const double *E_re, const double *E_im);

#endif
