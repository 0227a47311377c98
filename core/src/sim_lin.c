/* sim_lin.c — the wheel/track system linearised about the static equilibrium (eqs 5–7 with
 * the Hertz law of eq. 7 replaced by its tangent, its square kept as a forcing), for the
 * settling tail of sim.c.
 *
 * Design: past the joint x_o is constant (x_o_end) and, once the force stays within a
 * small band of W, eq. (7) is expanded about the static deflection: g = k_H0 d + kappa d^2
 * + O(d^3), d = delta - delta0, k_H0 = 1.5 W / delta0, kappa = 0.375 W / delta0^2. With the
 * tangent the coupled wheel/contact/track system is linear with constant coefficients: its
 * n = 3 + 2 n_modes real states s = (u = x_M - x_o_end, v, e, Re q_k, Im q_k) evolve as
 * s(t) = V e^{Lambda t} V^-1 s(0). The decomposition is computed once per model
 * (LAPACKE_dgeevx with balancing, V^-1 by LAPACKE_zgesv) and checked (A V = V Lambda and
 * V V^-1 = I to LIN_CHECK relative, every Re lambda < 0); a model that fails the check gets
 * no tail. The square of the linear solution, a sum of exponentials, drives particular
 * solutions of the same system, found through its resolvent in the eigenbasis (first
 * order in kappa). Every quantity the driver needs (d, v, x_r, x_w - x_o_end) is then
 * Re sum_j c_j e^{mu_j t}; a conjugate pair is kept once with its amplitude doubled. */
#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <string.h>

#include "sim_impl.h"

#define LIN_CHECK 1e-9 /* relative residual of the decomposition that is accepted */

/* The state index of u, v, e and of Re q_k, Im q_k. */
enum { S_U = 0, S_V = 1, S_E = 2, S_Q = 3 };

/* The output rows: delta - delta0, v, x_r and x_w - x_o_end as functions of s. */
static void output_rows(const ri_sim_model *m, int n, double rows[RI_SIM_LIN_OUT][RI_SIM_LIN_N])
{
    memset(rows, 0, sizeof(double) * RI_SIM_LIN_OUT * RI_SIM_LIN_N);
    rows[RI_SIM_LIN_D][S_U] = 1.0;
    rows[RI_SIM_LIN_D][S_E] = 1.0;
    rows[RI_SIM_LIN_VEL][S_V] = 1.0;
    rows[RI_SIM_LIN_XW][S_U] = 1.0;
    rows[RI_SIM_LIN_XW][S_E] = 1.0;
    for (int k = 0; k < m->n_modes && S_Q + 2 * k + 1 < n; k++) {
        /* x_r = Re sum resw_k q_k */
        rows[RI_SIM_LIN_XR][S_Q + 2 * k] = m->r_re[k];
        rows[RI_SIM_LIN_XR][S_Q + 2 * k + 1] = -m->r_im[k];
        rows[RI_SIM_LIN_D][S_Q + 2 * k] = -m->r_re[k];
        rows[RI_SIM_LIN_D][S_Q + 2 * k + 1] = m->r_im[k];
    }
}

/* A (row-major n x n): the free wheel and track plus the tangent contact force
 * g = k_H0 (delta - delta0), which enters dv/dt (-g/M), de/dt (-g/c) and dq_k/dt (+g). */
static void system_matrix(const ri_sim_model *m, double kH0, int n, const double *restrict ell,
                          double *restrict A)
{
    memset(A, 0, sizeof(double) * (size_t)n * (size_t)n);
    A[S_U * n + S_V] = 1.0;
    A[S_E * n + S_E] = m->lambda_e;
    for (int k = 0; k < m->n_modes; k++) {
        const int re = S_Q + 2 * k, im = re + 1;
        A[re * n + re] = m->p_re[k];
        A[re * n + im] = -m->p_im[k];
        A[im * n + re] = m->p_im[k];
        A[im * n + im] = m->p_re[k];
    }
    for (int j = 0; j < n; j++) {
        A[S_V * n + j] -= kH0 / m->M * ell[j];
        A[S_E * n + j] -= kH0 / m->c * ell[j];
        for (int k = 0; k < m->n_modes; k++) {
            A[(S_Q + 2 * k) * n + j] += kH0 * ell[j];
        }
    }
}

/* max over i, j of |(A V - V Lambda)_ij| relative to sum_k |A_ik| |V_kj| + |lambda_j V_ij|. */
static double eig_residual(int n, const double *A, const double complex *V,
                           const double complex *lam)
{
    double worst = 0.0;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            double complex s = -lam[j] * V[i * n + j];
            double scale = cabs(lam[j] * V[i * n + j]);
            for (int k = 0; k < n; k++) {
                s += A[i * n + k] * V[k * n + j];
                scale += fabs(A[i * n + k]) * cabs(V[k * n + j]);
            }
            worst = scale > 0.0 ? fmax(worst, cabs(s) / scale) : worst;
        }
    }
    return worst;
}

/* max over i, k of |(V W - I)_ik| relative to sum_j |V_ij| |W_jk|. */
static double inverse_residual(int n, const double complex *V, const double complex *W)
{
    double worst = 0.0;
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < n; k++) {
            double complex s = i == k ? -1.0 : 0.0;
            double scale = 0.0;
            for (int j = 0; j < n; j++) {
                s += V[i * n + j] * W[j * n + k];
                scale += cabs(V[i * n + j]) * cabs(W[j * n + k]);
            }
            worst = fmax(worst, cabs(s) / (scale > 0.0 ? scale : 1.0));
        }
    }
    return worst;
}

int ri_sim_lin_make(const ri_sim_model *m, ri_sim_lin *L)
{
    memset(L, 0, sizeof *L);
    const int n = 3 + 2 * m->n_modes;
    double rows[RI_SIM_LIN_OUT][RI_SIM_LIN_N];
    output_rows(m, n, rows);
    L->kH0 = 1.5 * m->W / m->delta0; /* d f / d delta of eq. (7) at f = W */
    double A[RI_SIM_LIN_N * RI_SIM_LIN_N], Ab[RI_SIM_LIN_N * RI_SIM_LIN_N];
    system_matrix(m, L->kH0, n, rows[RI_SIM_LIN_D], A);
    memcpy(Ab, A, sizeof(double) * (size_t)n * (size_t)n);
    double wr[RI_SIM_LIN_N], wi[RI_SIM_LIN_N], vr[RI_SIM_LIN_N * RI_SIM_LIN_N], vl[1];
    double scale[RI_SIM_LIN_N], abnrm, rce[RI_SIM_LIN_N], rcv[RI_SIM_LIN_N];
    lapack_int ilo, ihi;
    if (LAPACKE_dgeevx(LAPACK_ROW_MAJOR, 'B', 'N', 'V', 'N', n, Ab, n, wr, wi, vl, 1, vr, n,
                       &ilo, &ihi, scale, &abnrm, rce, rcv) != 0) {
        return RI_ERR_LINALG;
    }
    /* complex V: a pair (wi > 0 first) has eigenvectors vr_j +- i vr_{j+1} */
    double complex V[RI_SIM_LIN_N * RI_SIM_LIN_N], W[RI_SIM_LIN_N * RI_SIM_LIN_N];
    double complex lam[RI_SIM_LIN_N];
    for (int j = 0; j < n; j++) {
        lam[j] = wr[j] + I * wi[j];
        if (!(wr[j] < 0.0)) {
            return RI_ERR_UNSTABLE; /* the linear solution would not decay */
        }
        const int pair = wi[j] > 0.0 && j + 1 < n, conj = j > 0 && wi[j] < 0.0;
        for (int i = 0; i < n; i++) {
            const double a = vr[i * n + (conj ? j - 1 : j)];
            const double b = pair ? vr[i * n + j + 1] : conj ? -vr[i * n + j] : 0.0;
            V[i * n + j] = a + I * b;
        }
    }
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < n; k++) {
            W[i * n + k] = i == k ? 1.0 : 0.0;
        }
    }
    double complex Vf[RI_SIM_LIN_N * RI_SIM_LIN_N];
    lapack_int ipiv[RI_SIM_LIN_N];
    memcpy(Vf, V, sizeof(double complex) * (size_t)n * (size_t)n);
    if (LAPACKE_zgesv(LAPACK_ROW_MAJOR, n, n, Vf, n, ipiv, W, n) != 0) {
        return RI_ERR_LINALG;
    }
    if (!(eig_residual(n, A, V, lam) <= LIN_CHECK) ||
        !(inverse_residual(n, V, W) <= LIN_CHECK)) {
        return RI_ERR_LINALG;
    }
    /* the kept modes: every real one, one of each pair (Im lambda > 0) */
    double b[RI_SIM_LIN_N] = {0}; /* where the force enters: dv/dt, de/dt, dq_k/dt */
    b[S_V] = -1.0 / m->M;
    b[S_E] = -1.0 / m->c;
    for (int k = 0; k < m->n_modes; k++) {
        b[S_Q + 2 * k] = 1.0;
    }
    for (int j = 0; j < n; j++) {
        if (wi[j] < 0.0) {
            continue;
        }
        const int i = L->n_modes++;
        L->lam[i] = lam[j];
        L->pair[i] = wi[j] > 0.0;
        L->w[i] = 0.0;
        for (int k = 0; k < n; k++) {
            L->vinv[i][k] = W[j * n + k];
            L->w[i] += W[j * n + k] * b[k];
        }
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            double complex c = 0.0;
            for (int k = 0; k < n; k++) {
                c += rows[o][k] * V[k * n + j];
            }
            L->rv[o][i] = c;
            L->rw_re[o][i] = creal(c * L->w[i]);
            L->rw_im[o][i] = cimag(c * L->w[i]);
        }
    }
    L->n = n;
    L->kappa = 0.375 * m->W / (m->delta0 * m->delta0);
    return RI_OK;
}

static double cmag(double complex z)
{
    return sqrt(creal(z) * creal(z) + cimag(z) * cimag(z));
}

/* G_o(mu) = rho_o (mu I - A)^-1 b = sum over every eigenvalue of rho_o V_i w_i / (mu -
 * lambda_i), for every output o (the response to a force e^{mu t}); rec[i] = 1 / (mu -
 * lambda_i) of the kept modes. Real arithmetic (no library complex division). */
static void response(const ri_sim_lin *L, double complex mu, double complex G[RI_SIM_LIN_OUT],
                     double complex rec[RI_SIM_LIN_N])
{
    double g_re[RI_SIM_LIN_OUT] = {0}, g_im[RI_SIM_LIN_OUT] = {0};
    for (int i = 0; i < L->n_modes; i++) {
        const double dr = creal(mu) - creal(L->lam[i]), di = cimag(mu) - cimag(L->lam[i]);
        const double q1 = 1.0 / (dr * dr + di * di), r1 = dr * q1, i1 = -di * q1;
        double r2 = 0.0, i2 = 0.0; /* 1 / (mu - conj(lambda_i)) */
        if (L->pair[i]) {
            const double dj = cimag(mu) + cimag(L->lam[i]), q2 = 1.0 / (dr * dr + dj * dj);
            r2 = dr * q2;
            i2 = -dj * q2;
        }
        rec[i] = r1 + I * i1;
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            const double a = L->rw_re[o][i], b = L->rw_im[o][i];
            g_re[o] += a * r1 - b * i1 + a * r2 + b * i2;
            g_im[o] += a * i1 + b * r1 + a * i2 - b * r2;
        }
    }
    for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
        G[o] = g_re[o] + I * g_im[o];
    }
}

/* Appends the term c[o] e^{mu t} (Re taken) to a unless it is below eps scale[o] for every
 * output; its magnitudes go into bound[] (and into *bd, the delta part, if not NULL). 0 if
 * a is full. */
static int add_term(ri_sim_lin_amp *a, double complex mu,
                    const double complex c[RI_SIM_LIN_OUT], const double scale[RI_SIM_LIN_OUT],
                    double eps, double *bd)
{
    int needed = 0;
    for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
        const double mag = cmag(c[o]);
        a->bound[o] += mag;
        needed |= mag > eps * scale[o];
    }
    if (bd) {
        *bd += cmag(c[RI_SIM_LIN_D]);
    }
    if (!needed) {
        return 1; /* below eps of every output's scale for all later times */
    }
    if (a->n >= RI_SIM_LIN_TERMS) {
        return 0;
    }
    const int i = a->n++;
    a->lam_re[i] = creal(mu);
    a->lam_im[i] = cimag(mu);
    for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
        a->c_re[o][i] = creal(c[o]);
        a->c_im[o][i] = cimag(c[o]);
    }
    return 1;
}

/* The quadratic part of the Hertz law, kappa delta_h^2 (delta_h the linear solution of the
 * modal coordinates z, amplitudes beta_i of delta), as a force on the linear system: each
 * pair of exponentials beta_m beta_n e^{(lambda_m + lambda_n) t} drives the particular
 * solution kappa beta_m beta_n G(lambda_m + lambda_n) e^{...}, appended to a, and takes
 * kappa beta_m beta_n w_i / (mu - lambda_i) off the modal coordinate z_i (the initial state
 * is shared). Modes with |beta| below QUAD_REL of the largest are left out of the square
 * (*b_left: their bound in delta; the caller counts their products as left out). *bp: the
 * bound of the particular part of delta. 0 if a is full. */
#define QUAD_REL 0.1
static int quadratic_part(const ri_sim_lin *L, double complex *z, const double scale[],
                          double eps, ri_sim_lin_amp *a, double *bp, double *b_left)
{
    double complex lam[2 * RI_SIM_LIN_N], beta[2 * RI_SIM_LIN_N];
    double big = 0.0;
    for (int i = 0; i < L->n_modes; i++) {
        big = fmax(big, cmag(L->rv[RI_SIM_LIN_D][i] * z[i]));
    }
    int nf = 0; /* the modes of the square, conjugates included */
    for (int i = 0; i < L->n_modes; i++) {
        const double complex bi = L->rv[RI_SIM_LIN_D][i] * z[i];
        if (!(cmag(bi) >= QUAD_REL * big) || big == 0.0) {
            *b_left += (L->pair[i] ? 2.0 : 1.0) * cmag(bi);
            continue;
        }
        lam[nf] = L->lam[i];
        beta[nf++] = bi;
        if (L->pair[i]) {
            lam[nf] = conj(L->lam[i]);
            beta[nf++] = conj(bi);
        }
    }
    double complex dz[RI_SIM_LIN_N] = {0};
    /* a product this small moves delta by less than ~1e-2 eps scale (|G| <~ 10 / k_H0) */
    const double k_min = 1e-3 * eps * scale[RI_SIM_LIN_D] * L->kH0;
    for (int p = 0; p < nf; p++) {
        for (int q = p; q < nf; q++) { /* (p, q) and (q, p) alike */
            const double complex mu = lam[p] + lam[q];
            const double complex k = (p == q ? 1.0 : 2.0) * L->kappa * beta[p] * beta[q];
            if (!(cmag(k) > k_min)) {
                continue;
            }
            double complex G[RI_SIM_LIN_OUT], rec[RI_SIM_LIN_N];
            response(L, mu, G, rec);
            for (int i = 0; i < L->n_modes; i++) {
                dz[i] += k * L->w[i] * rec[i];
            }
            if (cimag(mu) < 0.0) {
                continue; /* the conjugate of a term kept (doubled) below */
            }
            const double wgt = cimag(mu) > 0.0 ? 2.0 : 1.0;
            for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
                G[o] *= wgt * k;
            }
            if (!add_term(a, mu, G, scale, eps, bp)) {
                return 0;
            }
        }
    }
    for (int i = 0; i < L->n_modes; i++) {
        z[i] -= dz[i];
    }
    return 1;
}

/* The bound of delta's homogeneous part (V^-1 s = z) and the slowest decay rate among its
 * terms above eps scale into a->sigma. */
static double homogeneous_bound(const ri_sim_lin *L, const double complex *z, double floor,
                                ri_sim_lin_amp *a)
{
    double bh = 0.0;
    a->sigma = INFINITY;
    for (int j = 0; j < L->n_modes; j++) {
        const double mag = (L->pair[j] ? 2.0 : 1.0) * cmag(L->rv[RI_SIM_LIN_D][j] * z[j]);
        bh += mag;
        if (mag > floor) {
            a->sigma = fmin(a->sigma, -creal(L->lam[j]));
        }
    }
    return bh;
}

int ri_sim_lin_amps(const ri_sim_model *m, const ri_sim_lin *L, const ri_sim_state *y,
                    double xo, const double scale[RI_SIM_LIN_OUT], double eps, int quad,
                    double resid_max, ri_sim_lin_amp *a)
{
    double s[RI_SIM_LIN_N] = {0};
    s[S_U] = y->xM - xo;
    s[S_V] = y->v;
    s[S_E] = y->e;
    for (int k = 0; k < m->n_modes; k++) {
        s[S_Q + 2 * k] = y->q_re[k];
        s[S_Q + 2 * k + 1] = y->q_im[k];
    }
    memset(a, 0, sizeof *a);
    a->kH0 = L->kH0;
    a->kappa = quad ? L->kappa : 0.0;
    double complex z[RI_SIM_LIN_N]; /* the modal coordinates (V^-1 s)_i */
    for (int j = 0; j < L->n_modes; j++) {
        z[j] = 0.0;
        for (int k = 0; k < L->n; k++) {
            z[j] += L->vinv[j][k] * s[k];
        }
    }
    /* cheap first: |x| <= 0.1 needed, and the cubic term of eq. (7) alone (below) must
     * leave out less than resid_max */
    const double x_h = homogeneous_bound(L, z, eps * scale[RI_SIM_LIN_D], a) / m->delta0;
    const double r_min = quad ? 0.0625 * 1.1 * m->W * x_h * x_h * x_h : 0.4 * m->W * x_h * x_h;
    if (!(x_h <= 0.1) || !(r_min <= resid_max)) {
        a->bound[RI_SIM_LIN_D] = x_h * m->delta0;
        a->resid = x_h <= 0.1 ? r_min : INFINITY;
        return 1;
    }
    double bp = 0.0, bh = 0.0, b_left = 0.0;
    if (quad && !quadratic_part(L, z, scale, eps, a, &bp, &b_left)) {
        return 0;
    }
    for (int j = 0; j < L->n_modes; j++) {
        const double wgt = L->pair[j] ? 2.0 : 1.0;
        double complex c[RI_SIM_LIN_OUT];
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            c[o] = wgt * L->rv[o][j] * z[j];
        }
        if (!add_term(a, L->lam[j], c, scale, eps, &bh)) {
            return 0;
        }
    }
    /* the force the tail model leaves out, for |x| = |delta - delta0| / delta0 <= 0.1:
     * linear: W ((1 + x)^1.5 - 1 - 1.5 x) <= 0.4 W x^2; with the square: kappa (2 delta_h
     * delta_p + delta_p^2) from the square of the sum, the products of the modes left out
     * of the square, <= 2 kappa delta_h b_left, and the cubic term of eq. (7), |W x^3 /
     * 16| (1.1 for the rest of the series) */
    const double x = a->bound[RI_SIM_LIN_D] / m->delta0;
    a->resid = !(x <= 0.1) ? INFINITY
               : quad      ? L->kappa * ((2.0 * bh + bp) * bp + 2.0 * bh * b_left) +
                            0.0625 * 1.1 * m->W * x * x * x
                      : 0.4 * m->W * x * x;
    return 1;
}

void ri_sim_lin_factors(const ri_sim_lin_amp *a, double tau, double *E_re, double *E_im)
{
    for (int j = 0; j < a->n; j++) {
        if (a->lam_re[j] * tau < -700.0) { /* below 1e-304: zero, without exp's underflow */
            E_re[j] = E_im[j] = 0.0;
            continue;
        }
        const double mag = exp(a->lam_re[j] * tau), ph = a->lam_im[j] * tau;
        E_re[j] = mag * cos(ph);
        E_im[j] = mag * sin(ph);
    }
}

double ri_sim_lin_out(const ri_sim_lin_amp *a, int o, const double *E_re, const double *E_im)
{
    double s = 0.0;
    for (int j = 0; j < a->n; j++) {
        s += a->c_re[o][j] * E_re[j] - a->c_im[o][j] * E_im[j];
    }
    return s;
}

double ri_sim_lin_fail_until(const ri_sim_lin_amp *A, const double thr[3])
{
    const int outs[3] = {RI_SIM_LIN_D, RI_SIM_LIN_VEL, RI_SIM_LIN_XR};
    const double sc[3] = {(A->kH0 - A->kappa * A->bound[RI_SIM_LIN_D]) / thr[0], 1.0 / thr[1],
                          1.0 / thr[2]};
    int jd = -1; /* the largest term */
    double big = 0.0;
    for (int j = 0; j < A->n; j++) {
        double m = 0.0;
        for (int o = 0; o < 3; o++) {
            m += hypot(A->c_re[outs[o]][j], A->c_im[outs[o]][j]) * sc[o];
        }
        if (m > big) {
            big = m;
            jd = j;
        }
    }
    if (jd < 0 || A->lam_im[jd] == 0.0 || !(sc[0] > 0.0) || !(A->lam_re[jd] < 0.0)) {
        return 0.0;
    }
    double a11 = 0.0, a12 = 0.0, a22 = 0.0, R0 = 0.0; /* M^T M; the rest's bound */
    for (int o = 0; o < 3; o++) {
        const double cr = A->c_re[outs[o]][jd] * sc[o], ci = -A->c_im[outs[o]][jd] * sc[o];
        a11 += cr * cr;
        a12 += cr * ci;
        a22 += ci * ci;
        double rest = 0.0;
        for (int j = 0; j < A->n; j++) {
            rest += j == jd ? 0.0 : hypot(A->c_re[outs[o]][j], A->c_im[outs[o]][j]) * sc[o];
        }
        R0 = fmax(R0, rest);
    }
    const double hd = 0.5 * (a11 - a22);
    const double smin2 = 0.5 * (a11 + a22) - sqrt(hd * hd + a12 * a12);
    const double L0 = smin2 > 0.0 ? sqrt(smin2 / 3.0) : 0.0;
    return L0 > 1.0 + R0 ? log(L0 / (1.0 + R0)) / -A->lam_re[jd] : 0.0;
}
