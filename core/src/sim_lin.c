/* sim_lin.c — the wheel/track system linearised about the static equilibrium (eqs 5–7 with
 * the Hertz law of eq. 7 replaced by its tangent), for the settling tail of sim.c.
 *
 * Design: past the joint x_o is constant (x_o_end) and, once the force stays within a
 * small band of W, the Hertz spring is replaced by its tangent at the static deflection,
 * k_H0 = 1.5 W / delta0 (force error <= 0.4 W (delta - delta0)^2 / delta0^2). The coupled
 * wheel/contact/track system is then linear with constant coefficients: its n = 3 +
 * 2 n_modes real states s = (u = x_M - x_o_end, v, e, Re q_k, Im q_k) evolve as s(t) =
 * V e^{Lambda t} V^-1 s(0). The decomposition is computed once per model (LAPACKE_dgeevx
 * with balancing, V^-1 by LAPACKE_zgesv) and checked (A V = V Lambda and V V^-1 = I to
 * LIN_CHECK relative, every Re lambda < 0); a model that fails the check gets no linear
 * tail. Every quantity the driver needs (delta - delta0, v, x_r, x_w - x_o_end) is
 * Re sum_j a_j e^{lambda_j t} with amplitudes a_j from s(0); a conjugate pair is kept
 * once with its amplitude doubled. */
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
    /* the kept modes: every real one, one of each pair (amplitude doubled) */
    for (int j = 0; j < n; j++) {
        if (wi[j] < 0.0) {
            continue;
        }
        const int i = L->n_modes++;
        const double wgt = wi[j] > 0.0 ? 2.0 : 1.0;
        L->lam_re[i] = wr[j];
        L->lam_im[i] = wi[j];
        for (int k = 0; k < n; k++) {
            L->vinv[i][k] = W[j * n + k];
        }
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            double complex c = 0.0;
            for (int k = 0; k < n; k++) {
                c += rows[o][k] * V[k * n + j];
            }
            L->row_v[o][i] = wgt * c;
        }
    }
    L->n = n;
    return RI_OK;
}

void ri_sim_lin_amps(const ri_sim_model *m, const ri_sim_lin *L, const ri_sim_state *y,
                     double xo, const double scale[RI_SIM_LIN_OUT], double eps,
                     ri_sim_lin_amp *a)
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
    for (int j = 0; j < L->n_modes; j++) {
        double complex z = 0.0; /* the modal coordinate (V^-1 s)_j */
        for (int k = 0; k < L->n; k++) {
            z += L->vinv[j][k] * s[k];
        }
        int needed = 0;
        double complex c[RI_SIM_LIN_OUT];
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            c[o] = L->row_v[o][j] * z;
            const double mag = sqrt(creal(c[o]) * creal(c[o]) + cimag(c[o]) * cimag(c[o]));
            a->bound[o] += mag;
            needed |= mag > eps * scale[o];
        }
        if (!needed) {
            continue; /* below eps of every output's scale for all later times */
        }
        const int i = a->n++;
        a->lam_re[i] = L->lam_re[j];
        a->lam_im[i] = L->lam_im[j];
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            a->c_re[o][i] = creal(c[o]);
            a->c_im[o][i] = cimag(c[o]);
        }
    }
}

void ri_sim_lin_factors(const ri_sim_lin_amp *a, double tau, double *E_re, double *E_im)
{
    for (int j = 0; j < a->n; j++) {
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
