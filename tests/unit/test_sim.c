/* Time-domain interaction (eqs 5–7): laws the integrator must obey.
 * Static equilibrium, impulse balance, the linear (eq. 8) limit, exactness of the
 * linear propagation, convergence order, event location, determinism of the cached
 * workspace, config validation and the status codes. Tolerances are explained at
 * each assertion. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <complex.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "railimpact/sim.h"
#include "ri_test_util.h"
#include "sim_impl.h"

#define PI 3.141592653589793

static ri_trajectory *traj(ri_joint_type type, double w, double h, double d, double L)
{
    const ri_joint j = ri_test_joint(type, w, h, d, L);
    return ri_test_trajectory(&j, 0.46);
}

/* The paper's Fig. 7 joint: w = 7 mm, h = +1 mm, d = 10 mm, L = 0.5 m. */
static ri_trajectory *fig7(void)
{
    return traj(RI_JOINT_DIPPED, 0.007, 0.001, 0.010, 0.5);
}

/* Most tests run the Fig. 7 joint in one workspace: both are made by the setup and
 * freed by the teardown (also when an assertion fails). Owned by the fixture. */
typedef struct fixture {
    ri_trajectory *t;
    ri_sim *ws;
} fixture;

static int fig7_setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    assert_non_null(fx);
    *state = fx;
    fx->t = fig7();
    assert_int_equal(ri_sim_new(&fx->ws, NULL), RI_OK);
    return 0;
}

static int fig7_teardown(void **state)
{
    fixture *fx = *state;
    ri_sim_free(&fx->ws);
    ri_trajectory_free(&fx->t);
    free(fx);
    return 0;
}

static void config(ri_sim_config *c, double kmh)
{
    ri_sim_config_default(c);
    c->V = kmh / 3.6;
    c->W = 1e5;
}

static int run(ri_sim *ws, const ri_sim_config *c, const ri_trajectory *t, ri_sim_result *res)
{
    ri_error err;
    const int rc = ri_sim_run(ws, c, t, res, &err);
    if (rc < 0) {
        print_error("ri_sim_run: %s\n", err.msg);
    }
    return rc;
}

/* ---------------------------------------------------------------- static */

/* No disturbance (flat, w = 0, h = 0): f = W throughout, x_w = x_r = 0. */
static void static_equilibrium(void **state)
{
    (void)state;
    ri_trajectory *t = traj(RI_JOINT_FLAT, 0.0, 0.0, 0.0, 0.5);
    ri_sim *ws = NULL;
    assert_int_equal(ri_sim_new(&ws, NULL), RI_OK);
    ri_sim_config c;
    config(&c, 100.0);
    c.min_duration = 0.05;
    ri_sim_result res;
    assert_int_equal(run(ws, &c, t, &res), RI_OK);
    assert_true(res.n > 500);
    for (size_t i = 0; i < res.n; i++) {
        assert_true(fabs(res.f[i] - c.W) <= 1e-9 * c.W);
        assert_true(fabs(res.x_w[i]) <= 1e-15 && fabs(res.x_r[i]) <= 1e-15);
    }
    assert_true(fabs(res.peak_f - c.W) <= 1e-9 * c.W && fabs(res.min_f - c.W) <= 1e-9 * c.W);
    assert_int_equal(res.n_loss, 0);
    ri_sim_result_free(&res);
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
}

/* ---------------------------------------------------------------- impulse */

static double trapz_force_excess(const ri_sim_result *res, double W)
{
    double s = 0.0;
    for (size_t i = 0; i + 1 < res->n; i++) {
        s += 0.5 * (res->f[i] + res->f[i + 1] - 2.0 * W) * res->dt;
    }
    return s;
}

/* M dv/dt = W - f and the wheel starts and ends at rest, so the integral of (f - W)
 * over the run vanishes; the wheel ends displaced by the step, x_w -> x_o_end. The
 * impulse of the impact itself is of order W * 10 ms (the loss of contact), i.e.
 * 1e3 N s. Measured |J| / (W T) ~ 6e-6 to 8e-6 (0.14-0.18 N s: the trapezoid rule on
 * the 20 kHz grid across the ~1 ms impact, and the settling residue); the tolerance
 * 3e-5 W T (~0.7 N s, < 1e-3 of the impact impulse) catches any lost or spurious
 * impulse. */
static void impulse_balance(void **state)
{
    const fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws;
    const double kmh[] = {80.0, 160.0};
    for (int i = 0; i < 2; i++) {
        ri_sim_config c;
        config(&c, kmh[i]);
        ri_sim_result res;
        assert_int_equal(run(ws, &c, t, &res), RI_OK);
        const double T = (double)(res.n - 1) * res.dt;
        const double J = trapz_force_excess(&res, c.W);
        print_message(
            "impulse %g km/h: int (f - W) dt = %.4g N s, W T = %.4g N s (ratio %.2e)\n", kmh[i],
            J, c.W * T, J / (c.W * T));
        assert_true(fabs(J) <= 3e-5 * c.W * T);
        double zb, ze, xo_end;
        ri_trajectory_extent(t, &zb, &ze, &xo_end);
        assert_true(fabs(res.x_w[res.n - 1] - xo_end) <= 1e-3 * fabs(xo_end));
        ri_sim_result_free(&res);
    }
}

/* ---------------------------------------------------------------- linear limit */

static double complex dft(const double *x, double offset, const ri_sim_result *res, double om)
{
    double complex s = 0.0;
    for (size_t i = 0; i < res->n; i++) {
        s += (x[i] - offset) * cexp(-I * om * res->t[i]);
    }
    return s * res->dt;
}

/* A 1 um dip (L = 0.1 m, no gap, no step): the response is linear in x_o, so
 * F(w) = -X_o(w) / (alpha_W + alpha_C + alpha_R) (eq. 8) with alpha_W the wheel
 * receptance of eq. (6) as published (the receptance to a downward force; the
 * contact force pushes the wheel up, hence x_w = -alpha_W f), alpha_C = 1/k_H at W
 * and alpha_R = H_r(i w) of eq. (5). Checked by a direct DFT of the records at
 * 10 Hz - 1 kHz wherever |X_o| is within 1/30 of its maximum. Error budget: the
 * non-linearity of eq. (7) (~ (delta - delta0) / (4 delta0) ~ 1e-4 on the force,
 * and more where the linear spectrum is small), and the rectangle-rule DFT of the
 * 200 kHz records (at 20 kHz this alone gave 5 % at 10 Hz, where the impulse
 * nearly cancels). Measured: <= 6.5e-4; tolerance 2e-3. A sign or convention
 * error in any of the three receptances gives O(1) differences. */
static void linear_limit_eq8(void **state)
{
    (void)state;
    ri_trajectory *t = traj(RI_JOINT_DIPPED, 0.0, 0.0, 1e-6, 0.1);
    ri_sim *ws = NULL;
    assert_int_equal(ri_sim_new(&ws, NULL), RI_OK);
    ri_sim_config c;
    config(&c, 108.0);
    c.rtol = 1e-9;        /* absolute scale rtol * delta0 ~ 1e-13 m << the 1 um input */
    c.settle_tol = 1e-9;  /* do not truncate the small response */
    c.min_duration = 0.4; /* ~ 20 decay times of the wheel-on-track mode */
    c.sample_rate = 2e5;  /* see the error budget above */
    ri_sim_result res;
    assert_true(run(ws, &c, t, &res) >= 0);
    const double kH = ri_hertz_stiffness(&c.wheel, c.W);
    const double fr[] = {10, 20, 40, 60, 80, 100, 150, 200, 300, 400, 550, 700, 1000};
    const size_t nf = sizeof fr / sizeof fr[0];
    double complex Xo[16];
    double xmax = 0.0;
    for (size_t i = 0; i < nf; i++) {
        Xo[i] = dft(res.x_o, 0.0, &res, 2.0 * PI * fr[i]);
        xmax = fmax(xmax, cabs(Xo[i]));
    }
    int checked = 0;
    for (size_t i = 0; i < nf; i++) {
        const double om = 2.0 * PI * fr[i];
        if (cabs(Xo[i]) < xmax / 30.0) {
            continue;
        }
        const double complex F = dft(res.f, c.W, &res, om);
        const double complex aW = ri_wheel_receptance(&c.wheel, om);
        const double complex aR = ri_rational_eval(&c.track, I * om);
        const double complex Fl = -Xo[i] / (aW + 1.0 / kH + aR); /* eq. (8) */
        const double rel = cabs(F - Fl) / cabs(Fl);
        print_message(
            "linear %6.0f Hz: |F| %.4e  |F_lin| %.4e  rel.diff %.2e  phase %+.4f rad\n", fr[i],
            cabs(F), cabs(Fl), rel, carg(F / Fl));
        assert_true(rel < 2e-3);
        checked++;
    }
    assert_true(checked >= 6);
    ri_sim_result_free(&res);
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
}

/* ---------------------------------------------------------------- step pieces */

/* phi1 .. phi4 against their defining formulas in long double, and continuity across
 * the switch between series and closed form (|z| = 1). */
static void phi_functions(void **state)
{
    (void)state;
    const double complex zs[] = {1e-9,           -1e-4,   0.3 + 0.2 * I,  -0.49,
                                 0.51 * I,       -0.5001, -0.999,         1.001 * I,
                                 -3.0 + 2.0 * I, -40.0,   -0.2 + 3.0 * I, 2.0 - 1.0 * I};
    for (size_t i = 0; i < sizeof zs / sizeof zs[0]; i++) {
        double complex ph[4];
        ri_sim_phi(zs[i], ph);
        const long double complex z = zs[i];
        long double complex r[4];
        if (cabsl(z) < 1e-3L) { /* short series in long double */
            r[0] = 1.0L + z / 2.0L + z * z / 6.0L + z * z * z / 24.0L;
            r[1] = 0.5L + z / 6.0L + z * z / 24.0L + z * z * z / 120.0L;
            r[2] = 1.0L / 6.0L + z / 24.0L + z * z / 120.0L + z * z * z / 720.0L;
            r[3] = 1.0L / 24.0L + z / 120.0L + z * z / 720.0L + z * z * z / 5040.0L;
        } else if (cabsl(z) < 2.0L) { /* long double series: 40 terms leave < 1e-30 */
            long double complex u = 1.0L;
            r[0] = r[1] = r[2] = r[3] = 0.0L;
            for (int n = 0; n < 40; n++) { /* u = z^n / (n + 4)! after the update below */
                r[3] += u / 24.0L;
                u *= z / (long double)(n + 5);
            }
            r[2] = 1.0L / 6.0L + z * r[3]; /* phi_k = 1/k! + z phi_{k+1} */
            r[1] = 0.5L + z * r[2];
            r[0] = 1.0L + z * r[1];
        } else {
            r[0] = (cexpl(z) - 1.0L) / z;
            r[1] = (cexpl(z) - 1.0L - z) / (z * z);
            r[2] = (r[1] - 0.5L) / z;
            r[3] = (r[2] - 1.0L / 6.0L) / z;
        }
        const double tol[4] = {1e-14, 1e-13, 1e-13, 1e-13};
        for (int k = 0; k < 4; k++) {
            assert_true(cabs(ph[k] - (double complex)r[k]) <=
                        tol[k] * cabs((double complex)r[k]));
        }
    }
}

/* int_0^h e^{lambda (h - s)} w(s) ds for the hat weights w = 1 - s/h (i0) and s/h (i1),
 * by Simpson's rule on 20000 intervals over the part where e^{lambda (h - s)} > e^-60. */
static void ramp_integrals(double complex lambda, double h, double complex *i0,
                           double complex *i1)
{
    const int n = 20000;
    const double lo = fmax(0.0, h + 60.0 / creal(lambda)), len = h - lo;
    *i0 = *i1 = 0.0;
    for (int i = 0; i <= n; i++) {
        const double s = lo + len * i / n, wgt = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        const double complex e = cexp(lambda * (h - s)) * wgt * len / (3.0 * n);
        *i0 += e * (1.0 - s / h);
        *i1 += e * (s / h);
    }
}

/* The coefficients propagate a force LINEAR in time exactly: the weights of g0 and g1
 * equal the convolution integrals of the mode with the two hat functions. */
static void coefficients_integrate_linear_force(void **state)
{
    (void)state;
    ri_sim_config c;
    config(&c, 100.0);
    ri_sim_model m;
    assert_int_equal(ri_sim_model_init(&m, &c.wheel, &c.track, c.W, NULL), RI_OK);
    const double hs[] = {1e-7, 3e-5, 4e-4, 5e-3};
    for (size_t i = 0; i < 4; i++) {
        ri_sim_coef cf;
        ri_sim_coef_make(&m, hs[i], &cf);
        double complex i0, i1;
        ramp_integrals(m.lambda_e, hs[i], &i0, &i1);
        /* tolerance relative to int e^{lambda u} du = i0 + i1 (the quadrature's scale) */
        double scale = fabs(creal(i0)) + fabs(creal(i1));
        assert_true(fabs(cf.ae * m.c - creal(i0)) <= 1e-10 * scale);
        assert_true(fabs(cf.be * m.c - creal(i1)) <= 1e-10 * scale);
        for (int k = 0; k < m.n_modes; k++) {
            ramp_integrals(m.p_re[k] + I * m.p_im[k], hs[i], &i0, &i1);
            const double complex a = cf.aq_re[k] + I * cf.aq_im[k];
            const double complex b = cf.bq_re[k] + I * cf.bq_im[k];
            scale = cabs(i0) + cabs(i1);
            assert_true(cabs(a - i0) <= 1e-10 * scale);
            assert_true(cabs(b - i1) <= 1e-10 * scale);
        }
        /* the mass: x gets h^2/3M of g0 and h^2/6M of g1, v gets h/2M of each */
        assert_true(fabs(cf.m3 - hs[i] * hs[i] / (3.0 * m.M)) <= 1e-15 * cf.m3);
        assert_true(fabs(cf.m6 - hs[i] * hs[i] / (6.0 * m.M)) <= 1e-15 * cf.m6);
        assert_true(cf.beta > 0.0);
    }
}

/* The propagation is exact for a force linear in time: in free flight (g = -W
 * constant) one step of h equals 64 steps of h/64 to rounding. */
static void exponential_step_is_exact(void **state)
{
    (void)state;
    ri_sim_config c;
    config(&c, 100.0);
    ri_sim_model m;
    assert_int_equal(ri_sim_model_init(&m, &c.wheel, &c.track, c.W, NULL), RI_OK);
    ri_sim_state y0;
    memset(&y0, 0, sizeof y0);
    y0.v = 0.01;
    y0.e = 1e-7;
    y0.q_re[0] = 1e-3;
    y0.q_im[1] = -2e-3;
    const double h = 2e-3;
    ri_sim_coef big, small;
    ri_sim_coef_make(&m, h, &big);
    ri_sim_coef_make(&m, h / 64.0, &small);
    ri_sim_state yb, ys = y0, tmp;
    double g;
    (void)ri_sim_step(&m, &big, &y0, -c.W, 0.0, 0, 0.0, &yb, &g);
    assert_true(g == -c.W);
    for (int i = 0; i < 64; i++) {
        (void)ri_sim_step(&m, &small, &ys, -c.W, 0.0, 0, 0.0, &tmp, &g);
        ys = tmp;
    }
    /* free fall of the mass (M dv/dt = W) and the relaxing spring node, exactly */
    const double x_ex = y0.v * h + c.W * h * h / (2.0 * m.M);
    const double v_ex = y0.v + c.W * h / m.M;
    const double E = exp(m.lambda_e * h);
    const double e_ex = y0.e * E + (c.W / m.c) * (E - 1.0) / m.lambda_e;
    assert_true(fabs(yb.xM - x_ex) <= 1e-14 * fabs(x_ex));
    assert_true(fabs(yb.v - v_ex) <= 1e-14 * fabs(v_ex));
    assert_true(fabs(yb.e - e_ex) <= 1e-13 * fabs(e_ex));
    assert_true(fabs(ys.xM - x_ex) <= 1e-12 * fabs(x_ex));
    assert_true(fabs(ys.e - e_ex) <= 1e-12 * fabs(e_ex));
    for (int k = 0; k < m.n_modes; k++) {
        const double scale = fabs(yb.q_re[k]) + fabs(yb.q_im[k]);
        assert_true(fabs(yb.q_re[k] - ys.q_re[k]) <= 1e-12 * scale);
        assert_true(fabs(yb.q_im[k] - ys.q_im[k]) <= 1e-12 * scale);
    }
}

/* The implicit end force: delta + bC psi(delta) = a is solved to rounding for contact
 * compliances from tiny to huge, both signs, any guess. */
static void hertz_solve_residual(void **state)
{
    (void)state;
    const double as[] = {1e-4, 3e-4, -2e-5, 1e-9, -1e-12};
    const double bCs[] = {1e-3, 1.0, 30.0, 1e4, 1e7};
    const double guesses[] = {0.0, 1e-4, -1.0, 5e-5};
    for (size_t i = 0; i < 5; i++) {
        for (size_t j = 0; j < 5; j++) {
            for (size_t k = 0; k < 4; k++) {
                const double a = as[i], bC = bCs[j];
                const double d = ri_sim_hertz_solve(a, bC, guesses[k], 0.0);
                const double G = d + bC * d * sqrt(fabs(d)) - a;
                assert_true(d * a >= 0.0 && fabs(d) <= fabs(a));
                assert_true(fabs(G) <= 1e-14 * fabs(a));
            }
        }
    }
}

/* ---------------------------------------------------------------- convergence */

/* delta, g and dg/dt of a state in contact on a flat rail (x_o = 0). */
static double state_force(const ri_sim_model *m, const ri_sim_state *y, double *g, double *gdot)
{
    const double d = m->delta0 + ri_sim_xw(y) - ri_sim_xr(m, y);
    *g = m->C_H * d * sqrt(d) - m->W;
    *gdot = 1.5 * m->C_H * sqrt(d) * (ri_sim_dxw(m, y, *g) - ri_sim_dxr(m, y, *g));
    return d;
}

/* n fixed steps of T / n from y (the scheme's order: 4 = ri_sim_step4, 3 = ri_sim_step3);
 * returns delta at T, the state there in *end if not NULL. */
static double fixed_steps(const ri_sim_model *m, int order, ri_sim_state y, double T, int n,
                          ri_sim_state *end)
{
    ri_sim_coef c;
    ri_sim_coef_make(m, T / n, &c);
    for (int i = 0; i < n; i++) {
        double g, gdot, g1;
        const double d = state_force(m, &y, &g, &gdot);
        ri_sim_state y1;
        ri_sim_est est;
        ri_sim_rail rail;
        const double d1 = order == 4 ? ri_sim_step4(m, &c, &y, g, gdot, 0.0, 0.0, 0.0, d, &y1,
                                                    &g1, &est, &rail)
                                     : ri_sim_step3(m, &c, &y, g, gdot, 0.0, d, &y1, &g1, &est);
        assert_true(isfinite(d1) && d1 > 0.0);
        if (order == 4) { /* the step's own x_r and rate are those of its end state */
            const double xr = ri_sim_xr(m, &y1), dxr = ri_sim_dxr(m, &y1, g1);
            assert_true(fabs(rail.xr - xr) <= 1e-12 * m->delta0);
            assert_true(fabs(rail.dxr - dxr) <= 1e-9 * (fabs(dxr) + 1e-3));
        }
        y = y1;
    }
    if (end) {
        *end = y;
    }
    double g, gdot;
    return state_force(m, &y, &g, &gdot);
}

/* The contact steps with the step control off: a wheel moving down at 0.05 m/s onto the
 * flat rail at static load, a smooth non-linear contact oscillation (delta within about
 * +-30 % of delta0), started on its slow manifold (the state after 1 ms from v = 0.05 m/s,
 * e = 0, whose 3-us transient of the spring node would otherwise dominate coarse steps)
 * and integrated over 4 ms with n = 16 .. 128 fixed steps (h = 250 .. 31 us, the steps
 * the error control takes); the error of delta at the end against 4096 steps falls by
 * 2^order per halving: observed orders (log2 of the error ratios) asserted within 0.5 of
 * 4 for EXP4 (cubic Hermite force) and of 3 for EXP3 (quadratic force). */
static void fixed_step_order(void **state)
{
    (void)state;
    ri_sim_config c;
    config(&c, 100.0);
    ri_sim_model m;
    assert_int_equal(ri_sim_model_init(&m, &c.wheel, &c.track, c.W, NULL), RI_OK);
    m.newton_tol = 0.0; /* end force to rounding */
    ri_sim_state y0, y;
    memset(&y0, 0, sizeof y0);
    y0.v = 0.05;
    (void)fixed_steps(&m, 4, y0, 1e-3, 4096, &y);
    const double T = 4e-3;
    const int orders[2] = {4, 3};
    for (int k = 0; k < 2; k++) {
        const double ref = fixed_steps(&m, orders[k], y, T, 4096, NULL);
        double e[4];
        for (int i = 0; i < 4; i++) {
            e[i] = fabs(fixed_steps(&m, orders[k], y, T, 16 << i, NULL) - ref) / m.delta0;
        }
        for (int i = 0; i < 3; i++) {
            const double p = log2(e[i] / e[i + 1]);
            print_message("EXP%d fixed steps %d -> %d: error %.3e -> %.3e delta0, order %.2f\n",
                          orders[k], 16 << i, 32 << i, e[i], e[i + 1], p);
            assert_true(fabs(p - orders[k]) <= 0.5);
        }
    }
}

/* The three contact schemes locate the same events and peak at the default rtol (Fig. 7,
 * 160 km/h: two losses of contact): loss starts and ends within 1e-7 s of each other
 * (1/500 of the 20 kHz sample interval), peaks within 1e-6 (relative). */
static void schemes_agree(void **state)
{
    const fixture *fx = *state;
    ri_sim_result res[3];
    const ri_sim_scheme sch[3] = {RI_SIM_SCHEME_EXP4, RI_SIM_SCHEME_EXP3,
                                  RI_SIM_SCHEME_DOUBLING};
    for (int k = 0; k < 3; k++) {
        ri_sim_config c;
        config(&c, 160.0);
        c.scheme = sch[k];
        c.output = RI_SIM_OUTPUT_NONE;
        assert_int_equal(run(fx->ws, &c, fx->t, &res[k]), RI_OK);
        print_message("scheme %d: peak/W %.8f, %ld steps, %zu losses\n", (int)sch[k],
                      res[k].peak_f / c.W, res[k].n_steps + res[k].n_rejected, res[k].n_loss);
    }
    for (int k = 1; k < 3; k++) {
        assert_true(fabs(res[k].peak_f - res[0].peak_f) <= 1e-6 * res[0].peak_f);
        assert_int_equal(res[k].n_loss, res[0].n_loss);
        for (size_t i = 0; i < res[0].n_loss; i++) {
            const double ds = res[k].loss[i].start - res[0].loss[i].start;
            const double de = res[k].loss[i].end - res[0].loss[i].end;
            print_message("  loss %zu vs scheme %d: start %+.2e s, end %+.2e s\n", i,
                          (int)sch[k], ds, de);
            assert_true(fabs(ds) <= 1e-7 && fabs(de) <= 1e-7);
        }
    }
    assert_true(res[0].n_loss == 2);
    for (int k = 0; k < 3; k++) {
        ri_sim_result_free(&res[k]);
    }
}

static double peak_ratio(ri_sim *ws, const ri_trajectory *t, double kmh, double rtol)
{
    ri_sim_config c;
    config(&c, kmh);
    c.rtol = rtol;
    ri_sim_result res;
    assert_true(run(ws, &c, t, &res) >= 0);
    const double p = res.peak_f / c.W;
    ri_sim_result_free(&res);
    return p;
}

/* Fig. 7 cases. (a) At the default rtol, halving it moves the peak by < 1e-4
 * (relative). (b) Against a reference at rtol = 1e-10 the peak error falls by about
 * a decade per decade of rtol: the controller keeps the second-order estimate at
 * rtol (h ~ rtol^(1/3)) and the extrapolated result is third order, so the global
 * error goes as h^3 ~ rtol^1. Accepted observed orders: 0.6-1.6 per decade, over
 * rtol = 1e-3 .. 1e-5. */
static void convergence_order(void **state)
{
    const fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws;
    ri_sim_config c;
    ri_sim_config_default(&c);
    const double kmh[] = {80.0, 160.0};
    for (int i = 0; i < 2; i++) {
        const double p1 = peak_ratio(ws, t, kmh[i], c.rtol);
        const double p2 = peak_ratio(ws, t, kmh[i], 0.5 * c.rtol);
        print_message("%g km/h: peak/W %.9f (rtol %g), %.9f (rtol/2): change %.2e\n", kmh[i],
                      p1, c.rtol, p2, fabs(p1 - p2) / p2);
        assert_true(fabs(p1 - p2) <= 1e-4 * p2);
        const double ref = peak_ratio(ws, t, kmh[i], 1e-10);
        double e[3];
        for (int k = 0; k < 3; k++) {
            const double rtol = 1e-3 * pow(10.0, -k);
            e[k] = fabs(peak_ratio(ws, t, kmh[i], rtol) - ref) / ref;
            print_message("  rtol %.0e: peak error %.3e\n", rtol, e[k]);
        }
        for (int k = 0; k < 2; k++) {
            const double order = log10(e[k] / e[k + 1]);
            print_message("  observed order %.2f\n", order);
            assert_true(order > 0.6 && order < 1.6);
        }
        assert_true(e[2] < 1e-5);
    }
}

/* ---------------------------------------------------------------- reference */

/* An independent reference: the same equations (eqs 5-7) in absolute coordinates, the
 * track in controllable canonical form straight from a_i, b_i (not via the poles),
 * integrated by classical RK4 with a fixed step of 1e-7 s (|h lambda| <= 0.04 for the
 * stiffest eigenvalue, -(K + k_H)/c). */
typedef struct ref_state {
    double xM, v, e, z[4];
} ref_state;

typedef struct ref_model {
    const ri_sim_config *c;
    const ri_trajectory *t;
    size_t cur;
} ref_model;

static double ref_force(const ref_model *m, const ref_state *s, double t, double *xr)
{
    const ri_rational *tr = &m->c->track;
    *xr = tr->b[3] * s->z[0] + tr->b[2] * s->z[1] + tr->b[1] * s->z[2] + tr->b[0] * s->z[3];
    size_t cur = m->cur;
    const double xo = ri_trajectory_eval(m->t, m->c->V * t, NULL, &cur);
    const double d = s->xM + s->e - *xr - xo;
    return d > 0.0 ? m->c->wheel.C_H * pow(d, 1.5) : 0.0; /* eq. (7) */
}

static void ref_rhs(const ref_model *m, const ref_state *s, double t, ref_state *ds)
{
    const ri_rational *tr = &m->c->track;
    const ri_wheel *w = &m->c->wheel;
    double xr;
    const double f = ref_force(m, s, t, &xr);
    ds->xM = s->v;
    ds->v = (m->c->W - f) / w->M;
    ds->e = -(w->K * s->e + f) / w->c;
    ds->z[0] = s->z[1];
    ds->z[1] = s->z[2];
    ds->z[2] = s->z[3];
    ds->z[3] =
        f - tr->a[3] * s->z[0] - tr->a[2] * s->z[1] - tr->a[1] * s->z[2] - tr->a[0] * s->z[3];
}

static void ref_axpy(const ref_state *y, double h, const ref_state *k, ref_state *out)
{
    const double *py = &y->xM, *pk = &k->xM;
    double *po = &out->xM;
    for (int i = 0; i < 7; i++) {
        po[i] = py[i] + h * pk[i];
    }
}

static void ref_rk4(const ref_model *m, ref_state *y, double t, double h)
{
    ref_state k1, k2, k3, k4, tmp;
    ref_rhs(m, y, t, &k1);
    ref_axpy(y, 0.5 * h, &k1, &tmp);
    ref_rhs(m, &tmp, t + 0.5 * h, &k2);
    ref_axpy(y, 0.5 * h, &k2, &tmp);
    ref_rhs(m, &tmp, t + 0.5 * h, &k3);
    ref_axpy(y, h, &k3, &tmp);
    ref_rhs(m, &tmp, t + h, &k4);
    double *py = &y->xM;
    const double *a = &k1.xM, *b = &k2.xM, *c = &k3.xM, *d = &k4.xM;
    for (int i = 0; i < 7; i++) {
        py[i] += h / 6.0 * (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i]);
    }
}

/* Fig. 7 at 80 and 160 km/h up to 40 ms (the impact, the losses of contact and the
 * second impact): the recorded force matches the reference at every sample to
 * 5e-5 W (measured ~1e-5 W at the default rtol: the step error tolerance plus the
 * Hermite interpolation), the wheel displacement to 1e-3 delta0, and the located peak
 * the reference's largest 1e-7 s sample to 1e-5 (relative). */
static void matches_independent_rk4(void **state)
{
    const fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws;
    const double kmh[] = {80.0, 160.0};
    for (int k = 0; k < 2; k++) {
        ri_sim_config c;
        config(&c, kmh[k]);
        ri_sim_result res;
        assert_int_equal(run(ws, &c, t, &res), RI_OK);
        const double delta0 = ri_hertz_deflection(&c.wheel, c.W);
        const ri_rational *tr = &c.track;
        ref_model m = {&c, t, 0};
        ref_state y = {0};
        y.z[0] = c.W / tr->a[3]; /* static: z1 = W / a4, x_r = W b4 / a4 = H_r(0) W */
        const double xr0 = tr->b[3] * y.z[0];
        y.e = -c.W / c.wheel.K;
        y.xM = delta0 + xr0 - y.e;
        double zb, ze, xe;
        ri_trajectory_extent(t, &zb, &ze, &xe);
        const double t_start = (zb - c.lead_in) / c.V, h = 1e-7;
        double tt = t_start, peak = 0.0, err_f = 0.0, err_w = 0.0;
        /* run up to the first sample, then 500 RK4 steps per 50 us sample */
        const long n0 = (long)floor((res.t0 - t_start) / h);
        for (long i = 0; i < n0; i++) {
            ref_rk4(&m, &y, tt, h);
            tt = t_start + (double)(i + 1) * h;
        }
        ref_rk4(&m, &y, tt, res.t0 - tt);
        tt = res.t0;
        for (size_t i = 0; i < res.n && res.t[i] <= 0.04; i++) {
            if (i > 0) {
                for (int j = 0; j < 500; j++) {
                    ref_rk4(&m, &y, tt, res.dt / 500.0);
                    tt = res.t[i - 1] + (double)(j + 1) * res.dt / 500.0;
                    double xr;
                    peak = fmax(peak, ref_force(&m, &y, tt, &xr));
                }
                tt = res.t[i];
            }
            double xr;
            const double f = ref_force(&m, &y, tt, &xr);
            err_f = fmax(err_f, fabs(f - res.f[i]));
            err_w = fmax(err_w, fabs(y.xM + y.e - delta0 - xr0 - res.x_w[i]));
        }
        print_message("%g km/h vs RK4: max |df| = %.2e W, max |dx_w| = %.2e delta0, peak %.7f "
                      "vs %.7f W\n",
                      kmh[k], err_f / c.W, err_w / delta0, res.peak_f / c.W, peak / c.W);
        assert_true(err_f <= 5e-5 * c.W);
        assert_true(err_w <= 1e-3 * delta0);
        assert_true(fabs(res.peak_f - peak) <= 1e-5 * peak);
        ri_sim_result_free(&res);
    }
}

/* The recorded force of Fig. 7 (80, 160 km/h, the force alone, the whole record) against
 * the same run converged (rtol 1e-9): within 2e-5 W at every sample (measured 5.9e-6 /
 * X
 * trajectory table, where EXP4's samples are its own force cubic (measured 1.2e-6 /
 * 2.3e-6 W). With the end rate of that cubic of the wrong sign the samples are off by
 * 1.1e-2 W. */
static void force_samples_converge(void **state)
{
    const fixture *fx = *state;
    double z_lo, z_hi;
    ri_trajectory_table_range(fx->t, &z_lo, &z_hi);
    const double kmh[] = {80.0, 160.0};
    for (int k = 0; k < 2; k++) {
        ri_sim_config c;
        config(&c, kmh[k]);
        c.output = RI_SIM_OUTPUT_FORCE;
        ri_sim_result res, ref;
        assert_int_equal(run(fx->ws, &c, fx->t, &res), RI_OK);
        c.rtol = 1e-9;
        assert_int_equal(run(fx->ws, &c, fx->t, &ref), RI_OK);
        assert_true(res.t0 == ref.t0 && res.n > 4000 && ref.n > 4000);
        const size_t n = res.n < ref.n ? res.n : ref.n;
        double e_all = 0.0, e_past = 0.0;
        for (size_t i = 0; i < n; i++) {
            const double e = fabs(res.f[i] - ref.f[i]), ti = res.t0 + (double)i * res.dt;
            e_all = fmax(e_all, e);
            e_past = ti * c.V >= z_hi ? fmax(e_past, e) : e_past;
        }
        print_message("%g km/h force samples vs rtol 1e-9: max |df| = %.2e W, past the "
                      "joint %.2e W\n",
                      kmh[k], e_all / c.W, e_past / c.W);
        assert_true(e_all <= 2e-5 * c.W);
        assert_true(e_past <= 1e-5 * c.W);
        ri_sim_result_free(&res);
        ri_sim_result_free(&ref);
    }
}

/* ---------------------------------------------------------------- linear tail */

/* The Table 1 model at 100 kN (Newton to rounding), its linearisation, and a contact
 * oscillation on the flat rail started by the wheel moving down at v0, on its slow
 * manifold (the state after 1 ms, as in fixed_step_order) into *y. */
static void lin_setup(double v0, ri_sim_model *m, ri_sim_lin *L, ri_sim_state *y)
{
    ri_sim_config c;
    config(&c, 100.0);
    assert_int_equal(ri_sim_model_init(m, &c.wheel, &c.track, c.W, NULL), RI_OK);
    m->newton_tol = 0.0;
    assert_int_equal(ri_sim_lin_make(m, L), RI_OK);
    ri_sim_state y0;
    memset(&y0, 0, sizeof y0);
    y0.v = v0;
    (void)fixed_steps(m, 4, y0, 1e-3, 4096, y);
}

/* The linearised system (sim_lin.c) against the contact steps: a small contact oscillation
 * on the flat rail (the wheel moving down at 5e-7 m/s, |delta - delta0| ~ 1e-6 delta0, so
 * the tangent's relative error is ~1e-7), started on its slow manifold, propagated over
 * 20 ms by 8192 fixed EXP4 steps and by the modal solution: delta, v and x_r agree to
 * 1e-5 of their amplitude (measured < 1e-9). A wrong eigenvector pairing, a missing factor
 * 2 of a pair or a sign in the tangent force would be off by O(1). */
static void linear_model_matches_steps(void **state)
{
    (void)state;
    ri_sim_model m;
    ri_sim_lin L;
    ri_sim_state y, y1;
    lin_setup(5e-7, &m, &L, &y);
    assert_true(L.n == 7 && L.n_modes == 4);
    const double T = 0.02;
    const double d1 = fixed_steps(&m, 4, y, T, 8192, &y1) - m.delta0;
    const double scale[RI_SIM_LIN_OUT] = {1.0, 1.0, 1.0, 1.0};
    ri_sim_lin_amp a;
    assert_true(
        ri_sim_lin_amps(&m, &L, &y, 0.0, scale, 0.0, 0, INFINITY, &a)); /* every mode kept */
    assert_int_equal(a.n, 4);
    double E_re[RI_SIM_LIN_N], E_im[RI_SIM_LIN_N];
    ri_sim_lin_factors(&a, T, E_re, E_im);
    const double got[3] = {ri_sim_lin_out(&a, RI_SIM_LIN_D, E_re, E_im),
                           ri_sim_lin_out(&a, RI_SIM_LIN_VEL, E_re, E_im),
                           ri_sim_lin_out(&a, RI_SIM_LIN_XR, E_re, E_im)};
    const double want[3] = {d1, y1.v, ri_sim_xr(&m, &y1)};
    const int out[3] = {RI_SIM_LIN_D, RI_SIM_LIN_VEL, RI_SIM_LIN_XR};
    for (int k = 0; k < 3; k++) {
        const double e = fabs(got[k] - want[k]) / a.bound[out[k]];
        print_message("linear model, output %d at 20 ms: %.6e vs steps %.6e (error %.1e of "
                      "its amplitude %.3e)\n",
                      out[k], got[k], want[k], e, a.bound[out[k]]);
        assert_true(e <= 1e-5);
        assert_true(fabs(want[k]) > 1e-3 * a.bound[out[k]]); /* not a trivial zero */
    }
}

/* The tail's second-order model against the contact steps: the same start as above but
 * 2e4 times larger (|delta - delta0| up to ~2 % of delta0, the size at which the default's
 * tail starts), over 20 ms: the linear model is off by ~0.4 W x^2 in force (the left-out
 * square of eq. 7), the model with the square (quad) by ~W x^3: its largest force error
 * (k_H0 |d delta|, every 0.25 ms) is below a tenth of the linear one's and below its bound
 * (measured: see the message). A wrong sign or factor of the particular solution, or of
 * the shift of the modal coordinates, makes it as bad as the linear one or worse. */
static void quadratic_model_matches_steps(void **state)
{
    (void)state;
    ri_sim_model m;
    ri_sim_lin L;
    ri_sim_state y, y1;
    lin_setup(1e-2, &m, &L, &y);
    const double scale[RI_SIM_LIN_OUT] = {1e-9 * m.delta0, 1e-9, 1e-9 * m.delta0,
                                          1e-9 * m.delta0};
    ri_sim_lin_amp a[2];
    for (int quad = 0; quad < 2; quad++) {
        assert_true(ri_sim_lin_amps(&m, &L, &y, 0.0, scale, 1e-2, quad, INFINITY, &a[quad]));
    }
    /* every 0.25 ms over 20 ms (128 steps each) */
    double err[2] = {0.0, 0.0};
    for (int i = 1; i <= 80; i++) {
        const double d1 = fixed_steps(&m, 4, y, 2.5e-4, 128, &y1) - m.delta0;
        y = y1;
        for (int quad = 0; quad < 2; quad++) {
            double E_re[RI_SIM_LIN_TERMS], E_im[RI_SIM_LIN_TERMS];
            ri_sim_lin_factors(&a[quad], 2.5e-4 * i, E_re, E_im);
            const double d = ri_sim_lin_out(&a[quad], RI_SIM_LIN_D, E_re, E_im);
            err[quad] = fmax(err[quad], L.kH0 * fabs(d - d1));
        }
    }
    const double resid = a[1].resid, x = a[1].bound[RI_SIM_LIN_D] / m.delta0;
    print_message("x = %.3g: force error over 20 ms, linear %.2e W, with the square %.2e W "
                  "(its bound %.2e W)\n",
                  x, err[0] / m.W, err[1] / m.W, resid / m.W);
    assert_true(x > 0.01 && x < 0.05);
    assert_true(err[1] <= 0.1 * err[0] && err[1] <= resid);
}

/* ri_sim_lin_fail_until (issue 10, session 6: the tail's settling walk starts at it): on the
 * modal solution of a decaying oscillation (lin_setup's kick of 0.1 m/s, 41 ms later, where
 * the 42.5 Hz mode dominates as past a joint) the settling criterion of the default
 * settle_tol (1e-4) fails at every 10 us before the returned time, which is not far before
 * the last failure (measured: 75.5 of 88.8 ms, x = 0.95 %). */
static void settling_fails_before_bound(void **state)
{
    (void)state;
    ri_sim_model m;
    ri_sim_lin L;
    ri_sim_state y0, y;
    lin_setup(1e-1, &m, &L, &y0);
    (void)fixed_steps(&m, 4, y0, 0.04, 8192, &y); /* 40 ms on: the slow mode dominates */
    const double tol = 1e-4 * m.W, d_tol = 1e-5 * m.delta0;
    const double thr[3] = {tol, tol * sqrt(m.H0 / m.M), tol * m.H0};
    const double scale[RI_SIM_LIN_OUT] = {d_tol, thr[1], fmin(d_tol, thr[2]), d_tol};
    ri_sim_lin_amp a;
    assert_true(ri_sim_lin_amps(&m, &L, &y, 0.0, scale, 1e-2, 1, INFINITY, &a));
    const double T = ri_sim_lin_fail_until(&a, thr);
    double last_fail = -1.0;
    for (int i = 0; i <= 30000; i++) {
        const double tau = 1e-5 * i;
        double E_re[RI_SIM_LIN_TERMS], E_im[RI_SIM_LIN_TERMS];
        ri_sim_lin_factors(&a, tau, E_re, E_im);
        const double d = ri_sim_lin_out(&a, RI_SIM_LIN_D, E_re, E_im);
        const int ok = fabs(d * (a.kH0 + a.kappa * d)) <= thr[0] &&
                       fabs(ri_sim_lin_out(&a, RI_SIM_LIN_VEL, E_re, E_im)) <= thr[1] &&
                       fabs(ri_sim_lin_out(&a, RI_SIM_LIN_XR, E_re, E_im)) <= thr[2];
        last_fail = ok ? last_fail : tau;
        if (tau < T) {
            assert_false(ok);
        }
    }
    print_message("x = %.3g: the criterion fails throughout the first %.1f ms (shown), last "
                  "failure at %.1f ms\n",
                  a.bound[RI_SIM_LIN_D] / m.delta0, 1e3 * T, 1e3 * last_fail);
    assert_true(T > 0.02 && T >= 0.6 * last_fail && last_fail < 0.3);
}

/* The default's linear settling tail against EXP4 to the end (RI_SIM_SCHEME_EXP4_NONLINEAR),
 * Fig. 7 at 80 and 160 km/h with every array: the force samples agree to 3e-6 W (the
 * force the tail's model leaves out is held below 0.1 rtol W; with the default's
 * force-cubic samples against delta's, measured 1.9e-7 / 1.1e-6 W) and the
 * displacements to 1e-4 delta0; the settled window starts within 1 ms (the
 * no-tail run sees it at its step ends, up to a step of 0.73 ms late; the tail locates it
 * to 1e-7 s) and the run ends exactly 20 ms after it; peaks, minima, losses are the
 * same; the tail saves at least 80 steps (157 / 159). */
static void linear_tail_matches_nonlinear(void **state)
{
    const fixture *fx = *state;
    const double kmh[] = {80.0, 160.0};
    for (int k = 0; k < 2; k++) {
        ri_sim_config c;
        config(&c, kmh[k]);
        ri_sim_result lin, full;
        assert_int_equal(run(fx->ws, &c, fx->t, &lin), RI_OK);
        c.scheme = RI_SIM_SCHEME_EXP4_NONLINEAR;
        assert_int_equal(run(fx->ws, &c, fx->t, &full), RI_OK);
        const double delta0 = ri_hertz_deflection(&c.wheel, c.W);
        const size_t n = lin.n < full.n ? lin.n : full.n;
        double e_f = 0.0, e_x = 0.0;
        for (size_t i = 0; i < n; i++) {
            e_f = fmax(e_f, fabs(lin.f[i] - full.f[i]));
            e_x =
                fmax(e_x, fmax(fabs(lin.x_w[i] - full.x_w[i]), fabs(lin.x_r[i] - full.x_r[i])));
        }
        print_message("%g km/h tail vs EXP4 to the end: max |df| = %.2e W, |dx| = %.2e "
                      "delta0, settled %.6f vs %.6f s, end %.6f vs %.6f s, steps %ld vs %ld\n",
                      kmh[k], e_f / c.W, e_x / delta0, lin.settled_t, full.settled_t, lin.t_end,
                      full.t_end, lin.n_steps, full.n_steps);
        assert_true(e_f <= 3e-6 * c.W && e_x <= 1e-4 * delta0);
        assert_true(fabs(lin.settled_t - full.settled_t) <= 1e-3);
        assert_true(fabs(lin.t_end - (lin.settled_t + 0.020)) <= 1e-12);
        assert_true(lin.t_end >= lin.t[lin.n - 1] && lin.t_end - lin.t[lin.n - 1] < lin.dt);
        assert_true(lin.peak_f == full.peak_f && lin.min_f == full.min_f);
        assert_true(lin.n_loss == full.n_loss && lin.n_events == full.n_events);
        assert_true(lin.n_steps + 80 <= full.n_steps);
        ri_sim_result_free(&lin);
        ri_sim_result_free(&full);
    }
}

/* The tail keeps the run's end rules: with min_duration 0.5 s (Fig. 7, 80 km/h) the run
 * ends exactly at t_start + 0.5 s, settled from within 1 ms of the no-tail run's start;
 * with max_duration 0.16 s (the tail starts at ~0.089 s, the force has not settled) both
 * return RI_NOT_SETTLED at the same end time, t_start + 0.16 s; with settle_tol 2.5e-2 (the
 * window opens at 85 ms, before the tail starts at 89 ms) the settled time is that of the
 * no-tail run and the run ends exactly 20 ms after it. */
static void linear_tail_end_rules(void **state)
{
    const fixture *fx = *state;
    ri_sim_config c;
    config(&c, 80.0);
    double zb, ze, xe;
    ri_trajectory_extent(fx->t, &zb, &ze, &xe);
    const double t_start = (zb - c.lead_in) / c.V;
    for (int rule = 0; rule < 3; rule++) {
        ri_sim_result lin, full;
        config(&c, 80.0);
        c.min_duration = rule == 0 ? 0.5 : 0.0;
        c.max_duration = rule == 1 ? 0.16 : 5.0;
        c.settle_tol = rule == 2 ? 2.5e-2 : 1e-4;
        c.output = RI_SIM_OUTPUT_FORCE;
        const int rc = run(fx->ws, &c, fx->t, &lin);
        c.scheme = RI_SIM_SCHEME_EXP4_NONLINEAR;
        const int rc_full = run(fx->ws, &c, fx->t, &full);
        print_message("end rule %d: rc %d / %d, settled %.6f / %.6f s, end %.6f / %.6f s, "
                      "steps %ld / %ld\n",
                      rule, rc, rc_full, lin.settled_t, full.settled_t, lin.t_end, full.t_end,
                      lin.n_steps, full.n_steps);
        assert_int_equal(rc, rule == 1 ? RI_NOT_SETTLED : RI_OK);
        assert_int_equal(rc_full, rc);
        assert_true(lin.n_steps < full.n_steps); /* the tail did run */
        if (rule == 0) {
            assert_true(fabs(lin.t_end - (t_start + 0.5)) <= 1e-12);
            assert_true(fabs(full.t_end - (t_start + 0.5)) <= 1e-3);
        }
        if (rule == 1) {
            assert_true(lin.t_end == full.t_end && fabs(lin.t_end - (t_start + 0.16)) <= 1e-12);
        }
        if (rule == 2) {
            assert_true(lin.settled_t == full.settled_t);
            assert_true(fabs(lin.t_end - (lin.settled_t + 0.020)) <= 1e-12);
        }
        assert_true(fabs(lin.settled_t - full.settled_t) <= 1e-3);
        assert_true(lin.n == full.n || rule != 1);
        ri_sim_result_free(&lin);
        ri_sim_result_free(&full);
    }
}

/* ---------------------------------------------------------------- events */

static double sample_delta(const ri_sim_result *res, double delta0, size_t i)
{
    return delta0 + res->x_w[i] - res->x_r[i] - res->x_o[i];
}

/* Quadratic interpolation of a record through the three samples nearest to t. */
static double interp(const ri_sim_result *res, const double *x, double t)
{
    double u = (t - res->t0) / res->dt;
    size_t i = (size_t)floor(u + 0.5);
    i = i < 1 ? 1 : (i > res->n - 2 ? res->n - 2 : i);
    u -= (double)i;
    return x[i] + 0.5 * u * (x[i + 1] - x[i - 1]) +
           0.5 * u * u * (x[i + 1] - 2.0 * x[i] + x[i - 1]);
}

/* delta at time t: x_w and x_r (smooth) interpolated from the records, x_o exact
 * (its curvature jumps at the nodes of the trajectory, which would spoil the
 * interpolation). */
static double delta_at(const ri_sim_result *res, const ri_trajectory *tr, double V,
                       double delta0, double t)
{
    return delta0 + interp(res, res->x_w, t) - interp(res, res->x_r, t) -
           ri_trajectory_eval(tr, V * t, NULL, NULL);
}

/* Fig. 7 at 160 km/h, 1 MHz output. At every located loss and re-contact delta = 0:
 * x_w, x_r interpolated from the records (x_o exact); the residual, divided by the
 * rate d(delta)/dt there, is the implied error of the event time, asserted below
 * 2e-9 s (1/500 of the sample interval: the interpolation across the event, where
 * delta'' changes like t^(1/2), is the limit; the locator itself stops at 1e-12 s).
 * Intervals are ordered and disjoint; samples inside an interval carry f = 0 and
 * delta <= 0; samples outside carry f > 0 except within one sample of an event. */
static void events_on_delta_zero(void **state)
{
    const fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws;
    ri_sim_config c;
    config(&c, 160.0);
    c.sample_rate = 1e6;
    c.rtol = 1e-9; /* the records themselves must be accurate to << 1e-6 delta0 */
    ri_sim_result res;
    assert_int_equal(run(ws, &c, t, &res), RI_OK);
    const double delta0 = ri_hertz_deflection(&c.wheel, c.W);
    assert_true(res.n_loss >= 2);
    assert_int_equal(res.n_events, 2 * (long)res.n_loss);
    for (size_t k = 0; k < res.n_loss; k++) {
        const ri_interval *L = &res.loss[k];
        assert_true(L->start < L->end);
        if (k > 0) {
            assert_true(res.loss[k - 1].end < L->start);
        }
        const double te[2] = {L->start, L->end};
        for (int e = 0; e < 2; e++) {
            const double d = delta_at(&res, t, c.V, delta0, te[e]);
            const double rate = (delta_at(&res, t, c.V, delta0, te[e] + 2e-6) -
                                 delta_at(&res, t, c.V, delta0, te[e] - 2e-6)) /
                                4e-6;
            print_message("loss %zu %s at %.9f s: delta/delta0 %.2e, rate %.3g m/s -> %.2e s\n",
                          k, e ? "end" : "start", te[e], d / delta0, rate, fabs(d / rate));
            assert_true(fabs(d) <= 1e-4 * delta0);
            assert_true(fabs(d / rate) <= 2e-9);
        }
    }
    size_t k = 0;
    for (size_t i = 0; i < res.n; i++) {
        const double ti = res.t[i];
        while (k < res.n_loss && res.loss[k].end + res.dt < ti) {
            k++;
        }
        const int near = k < res.n_loss && (fabs(ti - res.loss[k].start) <= res.dt ||
                                            fabs(ti - res.loss[k].end) <= res.dt);
        const int inside = k < res.n_loss && ti > res.loss[k].start && ti < res.loss[k].end;
        if (near) {
            continue;
        }
        if (inside) {
            assert_true(res.f[i] == 0.0 && sample_delta(&res, delta0, i) <= 0.0);
        } else {
            assert_true(res.f[i] > 0.0);
        }
    }
    ri_sim_result_free(&res);
}

/* ---------------------------------------------------------------- workspace */

static int same_result(const ri_sim_result *a, const ri_sim_result *b)
{
    return a->n == b->n && a->peak_f == b->peak_f && a->peak_t == b->peak_t &&
           a->n_loss == b->n_loss && a->n_steps == b->n_steps &&
           memcmp(a->f, b->f, a->n * sizeof *a->f) == 0 &&
           memcmp(a->x_w, b->x_w, a->n * sizeof *a->x_w) == 0;
}

/* The coefficient cache and the buffers are reused across runs: the same case gives
 * bit-identical results before and after other cases, and in a fresh workspace. */
/* Event location (issue 10, session 6): Newton/secant on the step length from the root of
 * the step's cubic Hermite of delta, stopped within 2e-2 rtol delta0 of delta = 0 on the new
 * regime's side. Over the 19-speed Fig. 7 sweep at the default rtol the 42 losses and
 * re-contacts take 111 trials (2.6 per event; Illinois alone from the bracket took 271, 6.5
 * per event); every located event still has |delta| <= 2e-2 rtol delta0 on the new side or
 * a bracket of <= 1e-12 s + 1e-10 of the step (events_on_delta_zero checks the times). */
static void events_located_in_few_trials(void **state)
{
    const fixture *fx = *state;
    ri_sim_config c;
    long events = 0, trials = 0;
    for (int k = 0; k < 19; k++) {
        config(&c, 20.0 + 10.0 * k);
        c.output = RI_SIM_OUTPUT_NONE;
        ri_sim_result res;
        assert_int_equal(run(fx->ws, &c, fx->t, &res), RI_OK);
        events += (long)res.n_events;
        trials += ri_sim_locate_trials(fx->ws);
        ri_sim_result_free(&res);
    }
    print_message("Fig. 7 sweep: %ld events located in %ld trials (%.2f per event)\n", events,
                  trials, (double)trials / (double)events);
    assert_true(events >= 30);
    assert_true(trials <= 3 * events);
}

static void workspace_reuse_is_deterministic(void **state)
{
    fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws, *ws2 = NULL;
    assert_int_equal(ri_sim_new(&ws2, NULL), RI_OK);
    ri_sim_config c160, c40;
    config(&c160, 160.0);
    config(&c40, 40.0);
    c40.W = 5e4;
    c40.rtol = 1e-6;
    ri_sim_result a, b, x, a2;
    assert_int_equal(run(ws, &c160, t, &a), RI_OK);
    assert_int_equal(run(ws, &c40, t, &b), RI_OK);
    c40.wheel.K *= 2.0; /* a different ladder */
    assert_int_equal(run(ws, &c40, t, &x), RI_OK);
    assert_int_equal(run(ws, &c160, t, &a2), RI_OK);
    assert_true(same_result(&a, &a2));
    ri_sim_result_free(&a2);
    assert_int_equal(run(ws2, &c160, t, &a2), RI_OK);
    assert_true(same_result(&a, &a2));
    assert_false(same_result(&a, &b));
    ri_sim_result_free(&a);
    ri_sim_result_free(&a2);
    ri_sim_result_free(&b);
    ri_sim_result_free(&x);
    ri_sim_free(&fx->ws);
    ri_sim_free(&ws2);
    assert_null(fx->ws);
    ri_sim_free(&fx->ws); /* idempotent (and once more in the teardown) */
}

/* The pieces of x_o the integrator and the samples use (ri_trajectory_piece_at) give
 * ri_trajectory_eval's values and slopes: Fig. 7's trajectory on a 1e-5 m sweep from 0.1 m
 * before its node table to 0.1 m past it and 1e-12 m either side of every kink, within 1e-17 m
 * + 4 ulp of x_o (t as a product instead of a quotient: measured 1.7e-18 m) and 1e-12 of the
 * largest slope; each piece holds its z (z0 <= z < z1) and is constant (0, x_o_end) outside
 * the table. A piece of the neighbouring interval would be off by up to its jump at a kink. */
static void trajectory_pieces_match_eval(void **state)
{
    const fixture *fx = *state;
    double z_lo, z_hi, xo_end;
    ri_trajectory_table_range(fx->t, &z_lo, &z_hi);
    ri_trajectory_extent(fx->t, NULL, NULL, &xo_end);
    const double *kz;
    const size_t nk = ri_trajectory_kinks(fx->t, &kz);
    assert_true(nk >= 1);
    double e_x = 0.0, e_s = 0.0, s_max = 0.0;
    size_t cur = 0, n = 0;
    for (int pass = 0; pass < 2; pass++) {
        const size_t m = pass == 0 ? (size_t)((z_hi - z_lo + 0.2) / 1e-5) + 1 : 2 * nk;
        for (size_t i = 0; i < m; i++) {
            const double z = pass == 0 ? z_lo - 0.1 + 1e-5 * (double)i
                                       : kz[i / 2] + (i % 2 ? 1e-12 : -1e-12);
            ri_trajectory_piece p;
            ri_trajectory_piece_at(fx->t, z, &cur, &p);
            assert_true(p.z0 <= z && z < p.z1);
            double slope;
            const double want = ri_trajectory_eval(fx->t, z, &slope, NULL);
            const double t = (z - p.z0) * p.inv_h;
            const double got = p.x0 + t * (p.c1 + t * (p.c2 + t * p.c3));
            const double got_s = (p.c1 + t * (2.0 * p.c2 + 3.0 * t * p.c3)) * p.inv_h;
            e_x = fmax(e_x, fabs(got - want) / (1e-17 + 4.0 * DBL_EPSILON * fabs(want)));
            e_s = fmax(e_s, fabs(got_s - slope));
            s_max = fmax(s_max, fabs(slope));
            if (z < z_lo || z >= z_hi) {
                assert_true(p.inv_h == 0.0 && got == (z < z_lo ? 0.0 : xo_end));
            }
            n++;
        }
    }
    print_message("%zu points: x_o within %.2f of its bound, slope within %.1e of the largest "
                  "%.3e\n",
                  n, e_x, e_s / s_max, s_max);
    assert_true(e_x <= 1.0);
    assert_true(e_s <= 1e-12 * s_max && s_max > 0.01);
}

/* The output setting changes what is sampled, never the integration: with the force
 * alone the force samples are bit-identical to the full output's, with none the peaks,
 * minima, losses, settling and step counts are the same and nothing is sampled. */
static void output_modes_sample_only(void **state)
{
    fixture *fx = *state;
    ri_sim_config c;
    config(&c, 160.0);
    ri_sim_result all, force, none;
    assert_int_equal(run(fx->ws, &c, fx->t, &all), RI_OK);
    c.output = RI_SIM_OUTPUT_FORCE;
    assert_int_equal(run(fx->ws, &c, fx->t, &force), RI_OK);
    c.output = RI_SIM_OUTPUT_NONE;
    assert_int_equal(run(fx->ws, &c, fx->t, &none), RI_OK);
    assert_true(all.n > 1000 && force.n == all.n && none.n == 0);
    assert_true(force.t == NULL && force.x_w == NULL && force.x_r == NULL && force.x_o == NULL);
    assert_true(none.f == NULL && none.t == NULL);
    assert_memory_equal(force.f, all.f, all.n * sizeof *all.f);
    const ri_sim_result *r[2] = {&force, &none};
    for (int k = 0; k < 2; k++) {
        assert_true(r[k]->peak_f == all.peak_f && r[k]->peak_t == all.peak_t);
        assert_true(r[k]->min_f == all.min_f && r[k]->settled_t == all.settled_t);
        assert_true(r[k]->n_steps == all.n_steps && r[k]->n_loss == all.n_loss);
        assert_true(r[k]->t_end == all.t_end && r[k]->t0 == all.t0);
    }
    assert_true(all.t_end >= all.t[all.n - 1] && all.t_end - all.t[all.n - 1] < all.dt);
    ri_sim_result_free(&all);
    ri_sim_result_free(&force);
    ri_sim_result_free(&none);
}

/* A borrowed result (config borrow = 1) holds the workspace's buffers, not a copy: the same
 * samples as an owned result, arrays at the workspace's addresses (the same for the next
 * borrowed run), left alone by ri_sim_result_free (under ASan a free() of them would be
 * reported when the workspace frees them); the owned result stays valid after the next
 * run. */
static void borrowed_result(void **state)
{
    fixture *fx = *state;
    ri_sim_config c;
    config(&c, 80.0);
    ri_sim_result own, lent, lent2;
    assert_int_equal(run(fx->ws, &c, fx->t, &own), RI_OK);
    c.borrow = 1;
    assert_int_equal(run(fx->ws, &c, fx->t, &lent), RI_OK);
    assert_true(lent.borrowed && !own.borrowed && lent.n == own.n && lent.n > 1000);
    assert_memory_equal(lent.f, own.f, own.n * sizeof *own.f);
    assert_memory_equal(lent.x_r, own.x_r, own.n * sizeof *own.x_r);
    assert_true(lent.f != own.f);
    const double *f = lent.f, *t = lent.t;
    ri_sim_result_free(&lent);
    c.output = RI_SIM_OUTPUT_FORCE;
    assert_int_equal(run(fx->ws, &c, fx->t, &lent2), RI_OK);
    assert_true(lent2.borrowed && lent2.f == f && lent2.t == NULL && f != t);
    assert_memory_equal(lent2.f, own.f, own.n * sizeof *own.f);
    ri_sim_result_free(&lent2);
    ri_sim_result_free(&own);
}

/* ---------------------------------------------------------------- API */

static void expect_input_error(ri_sim *ws, const ri_sim_config *c, const ri_trajectory *t,
                               const char *field)
{
    ri_sim_result res;
    memset(&res, 0xff, sizeof res);
    ri_error err;
    assert_int_equal(ri_sim_run(ws, c, t, &res, &err), RI_ERR_INPUT);
    assert_int_equal(err.code, RI_ERR_INPUT);
    if (!strstr(err.msg, field)) {
        print_error("message '%s' does not name '%s'\n", err.msg, field);
    }
    assert_non_null(strstr(err.msg, field));
    assert_int_equal(res.n, 0);
    assert_null(res.f);
    ri_sim_result_free(&res);
}

static void config_validation(void **state)
{
    const fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws;
    ri_sim_config c;
    ri_sim_config_default(&c);
    assert_true(c.V == 0.0 && c.W == 0.0);
    assert_true(c.sample_rate == 20000.0 && c.lead_in == 0.1 && c.settle_tol == 1e-4);
    assert_true(c.max_duration == 5.0 && c.max_steps == 2000000 && c.wheel.M == 600.0);
    expect_input_error(ws, &c, t, "V");
    config(&c, 160.0);
    c.V = 151.0;
    expect_input_error(ws, &c, t, "V");
    config(&c, 160.0);
    c.W = 2e6;
    expect_input_error(ws, &c, t, "W");
    config(&c, 160.0);
    c.sample_rate = 100.0;
    expect_input_error(ws, &c, t, "sample_rate");
    config(&c, 160.0);
    c.rtol = 0.1;
    expect_input_error(ws, &c, t, "rtol");
    config(&c, 160.0);
    c.wheel.c = -1.0;
    expect_input_error(ws, &c, t, "damping");
    config(&c, 160.0);
    c.min_duration = 10.0;
    expect_input_error(ws, &c, t, "min_duration");
    config(&c, 160.0);
    c.track.a[0] = NAN;
    expect_input_error(ws, &c, t, "a1");
    ri_sim_result res;
    ri_error err;
    assert_int_equal(ri_sim_run(ws, &c, NULL, &res, &err), RI_ERR_NULL);
    assert_int_equal(ri_sim_run(NULL, &c, t, &res, &err), RI_ERR_NULL);
    config(&c, 160.0);
    c.track.a[1] = -1e7; /* a pole in the right half-plane */
    assert_true(ri_sim_run(ws, &c, t, &res, &err) < 0);
    ri_sim_result zero;
    memset(&zero, 0, sizeof zero);
    ri_sim_result_free(&zero);
    ri_sim_result_free(NULL);
}

static int stop_now(void *ctx)
{
    (*(int *)ctx)++;
    return 1;
}

/* Step budget, cancellation, duration cap (informational, with a usable result)
 * and the output grid. */
static void status_codes_and_grid(void **state)
{
    const fixture *fx = *state;
    const ri_trajectory *t = fx->t;
    ri_sim *ws = fx->ws;
    ri_sim_config c;
    ri_sim_result res;
    ri_error err;
    config(&c, 160.0);
    c.max_steps = 50;
    assert_int_equal(ri_sim_run(ws, &c, t, &res, &err), RI_ERR_STEP_BUDGET);
    assert_non_null(strstr(err.msg, "max_steps"));
    config(&c, 160.0);
    int polls = 0;
    c.should_stop = stop_now;
    c.stop_ctx = &polls;
    assert_int_equal(ri_sim_run(ws, &c, t, &res, &err), RI_ERR_CANCELLED);
    assert_int_equal(polls, 1);
    config(&c, 160.0);
    c.max_duration = 0.02;
    assert_int_equal(ri_sim_run(ws, &c, t, &res, &err), RI_NOT_SETTLED);
    double zb, ze, xe;
    ri_trajectory_extent(t, &zb, &ze, &xe);
    const double t_start = (zb - c.lead_in) / c.V;
    assert_true(res.t0 >= t_start && res.t0 - res.dt < t_start);
    assert_true(fabs(res.t0 * 20000.0 - round(res.t0 * 20000.0)) < 1e-6);
    assert_true(res.dt == 1.0 / 20000.0);
    assert_true(res.n >= 399 && res.n <= 401); /* 0.02 s at 20 kHz */
    for (size_t i = 0; i < res.n; i++) {
        assert_true(fabs(res.t[i] - (res.t0 + (double)i * res.dt)) < 1e-12);
    }
    assert_true(res.settled_t >= res.t[res.n - 1]);
    ri_sim_result_free(&res);
}

/* ---------------------------------------------------------------- registry */

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(static_equilibrium),
        cmocka_unit_test_setup_teardown(impulse_balance, fig7_setup, fig7_teardown),
        cmocka_unit_test(linear_limit_eq8),
        cmocka_unit_test(phi_functions),
        cmocka_unit_test(exponential_step_is_exact),
        cmocka_unit_test(coefficients_integrate_linear_force),
        cmocka_unit_test(hertz_solve_residual),
        cmocka_unit_test(fixed_step_order),
        cmocka_unit_test_setup_teardown(convergence_order, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(schemes_agree, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(matches_independent_rk4, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(force_samples_converge, fig7_setup, fig7_teardown),
        cmocka_unit_test(linear_model_matches_steps),
        cmocka_unit_test(quadratic_model_matches_steps),
        cmocka_unit_test(settling_fails_before_bound),
        cmocka_unit_test_setup_teardown(linear_tail_matches_nonlinear, fig7_setup,
                                        fig7_teardown),
        cmocka_unit_test_setup_teardown(linear_tail_end_rules, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(events_on_delta_zero, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(events_located_in_few_trials, fig7_setup,
                                        fig7_teardown),
        cmocka_unit_test_setup_teardown(workspace_reuse_is_deterministic, fig7_setup,
                                        fig7_teardown),
        cmocka_unit_test_setup_teardown(trajectory_pieces_match_eval, fig7_setup,
                                        fig7_teardown),
        cmocka_unit_test_setup_teardown(output_modes_sample_only, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(borrowed_result, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(config_validation, fig7_setup, fig7_teardown),
        cmocka_unit_test_setup_teardown(status_codes_and_grid, fig7_setup, fig7_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
