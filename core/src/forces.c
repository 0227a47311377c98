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

#include "simd_impl.h"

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

/* The vertex of the parabola through x[0], x[1], x[2] when x[1] is their maximum: offset
 * from x[1] in samples and value (unchanged if the three are not concave). */
static void parabola(const double *x, double *offset, double *value)
{
    const double a = x[0], b = x[1], c = x[2];
    const double den = a - 2.0 * b + c;
    *offset = 0.0;
    *value = b;
    if (den < 0.0) {
        *offset = 0.5 * (a - c) / den;
        *value = b - 0.25 * (a - c) * *offset;
    }
}

/* Index of the maximum of x over [0, n) (the first of equal ones) and its parabolic
 * refinement (offset in samples, value). */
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
        parabola(x + m - 1, offset, value);
    }
    return m;
}

/* ------------------------------------------------------------ the block-exact filter
 *
 * The cascade as one state-space system s_(k+1) = A s_k + B u_k, y_k = C s_k + d u_k (both
 * sections in transposed direct form II), run backwards over y as r_(k-1) = A r_k + B y_k,
 * w_k = C r_k + d y_k. Over a block of D samples from k = bD both are linear in the block's
 * inputs: with S_b = s_(bD) and R_b = r_(bD-1),
 *   s_(bD+D-1) = A^(D-1) S_b + sum_(j<D-1) A^(D-2-j) B u_(bD+j)          (forward, P_j)
 *   R_b = A^D R_(b+1) + G S_b + sum_(j<D) Q_j u_(bD+j),                   (backward)
 *   G = sum_(m<D) A^m B C A^m,  Q_j = A^j sum_(k<=D-1-j) h_k A^k B,  h_0 = d, h_k = C A^(k-1)
 * B, and after the record (zeros for ever) R = G_inf s_end, G_inf = sum_(m>=0) A^m B C A^m: the
 * backward pass over the forward filter's zero-input tail in closed form. So the whole
 * zero-phase output is known exactly at one sample per block (w at bD + D - 1) for 8
 * multiply-adds per input sample, and at any sample by stepping one or two blocks from the
 * stored S and R. */

#define BLOCK_MAX 64
#define BLOCK_PER_PERIOD 8.0 /* blocks per period of f_c: D = 1 / (8 f_c dt), at most 64 */

typedef struct lowpass {
    double A[4][4], B[4], C[4], d;
} lowpass;

/* The cascade s1 then s2 in state space. A section y = b0 x + z1, z1' = b1 x - a1 y + z2,
 * z2' = b2 x - a2 y has A = [-a1 1; -a2 0], B = (b1 - a1 b0, b2 - a2 b0), C = (1 0), d = b0. */
static lowpass lowpass_of(const struct biquad *p, const struct biquad *q)
{
    lowpass s = {{{0.0}}, {0.0}, {0.0}, 0.0};
    s.A[0][0] = -p->a1;
    s.A[0][1] = 1.0;
    s.A[1][0] = -p->a2;
    s.A[2][2] = -q->a1;
    s.A[2][3] = 1.0;
    s.A[3][2] = -q->a2;
    s.A[2][0] = q->b1 - q->a1 * q->b0; /* the second section's input is z1 + b0 u */
    s.A[3][0] = q->b2 - q->a2 * q->b0;
    s.B[0] = p->b1 - p->a1 * p->b0;
    s.B[1] = p->b2 - p->a2 * p->b0;
    s.B[2] = s.A[2][0] * p->b0;
    s.B[3] = s.A[3][0] * p->b0;
    s.C[0] = q->b0;
    s.C[2] = 1.0;
    s.d = p->b0 * q->b0;
    return s;
}

static void mat_mul(const double x[4][4], const double y[4][4], double z[4][4])
{
    double t[4][4];
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) {
            t[i][j] =
                x[i][0] * y[0][j] + x[i][1] * y[1][j] + x[i][2] * y[2][j] + x[i][3] * y[3][j];
        }
    }
    memcpy(z, t, sizeof t);
}

static void mat_vec(const double x[4][4], const double *v, double *z)
{
    double t[4];
    for (int i = 0; i < 4; i++) {
        t[i] = x[i][0] * v[0] + x[i][1] * v[1] + x[i][2] * v[2] + x[i][3] * v[3];
    }
    memcpy(z, t, sizeof t);
}

static double dot4(const double *x, const double *y)
{
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2] + x[3] * y[3];
}

/* The block filter is also compiled for AVX2 with everything it calls inlined
 * (RI_SIMD_CLONES_FLAT), chosen at load time; the block sums have an explicit AVX2 variant
 * chosen at run time (simd_impl.h). */

/* The block operators of a block length D (<= BLOCK_MAX). */
typedef struct zp_plan {
    lowpass s;
    size_t D;
    double AD[4][4], AD1[4][4], G[4][4], Ginf[4][4];
    pair coef[BLOCK_MAX][4]; /* lanes: P_j (row D - 1: zero), then Q_j */
    double cols[4][4][4];    /* the columns of A, A^(D-1), A^D, G (mat_vec_cols) */
} zp_plan;

enum { COL_A, COL_AD1, COL_AD, COL_G };

/* mat_vec by columns: z = x_0 v_0 + x_1 v_1 + x_2 v_2 + x_3 v_3 for the columns x_j of the
 * matrix (cols[j][i] = its element (i, j)), in four lanes; every lane sums the same products
 * in the same order as mat_vec's row, so the result is bitwise mat_vec's. z may be v. */
static void mat_vec_cols(const double cols[4][4], const double *v, double *z)
{
    const quad_u *c = (const quad_u *)cols;
    const quad t = c[0] * v[0] + c[1] * v[1] + c[2] * v[2] + c[3] * v[3];
    *(quad_u *)z = t;
}

static void set_cols(double cols[4][4], const double x[4][4])
{
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) {
            cols[j][i] = x[i][j];
        }
    }
}

/* G_inf = sum_(m >= 0) A^m G0 A^m from G0 = G (the first D terms) by doubling:
 * X <- X + P X P, P <- P^2 with P = A^D, A^2D, ... until P is below 1e-20. */
static void tail_operator(zp_plan *z)
{
    double P[4][4], X[4][4], T[4][4];
    memcpy(P, z->AD, sizeof P);
    memcpy(X, z->G, sizeof X);
    for (int it = 0; it < 80; it++) {
        double big = 0.0;
        for (int i = 0; i < 16; i++) {
            big = fmax(big, fabs(P[i / 4][i % 4]));
        }
        if (big < 1e-20) {
            break;
        }
        mat_mul(P, X, T);
        mat_mul(T, P, T);
        for (int i = 0; i < 16; i++) {
            X[i / 4][i % 4] += T[i / 4][i % 4];
        }
        mat_mul(P, P, P);
    }
    memcpy(z->Ginf, X, sizeof X);
}

static void plan_blocks(zp_plan *z, const lowpass *s, size_t D)
{
    z->s = *s;
    z->D = D;
    double pw[BLOCK_MAX + 1][4], T[BLOCK_MAX][4], cA[4];
    memcpy(pw[0], s->B, sizeof pw[0]);
    for (size_t m = 1; m <= D; m++) {
        mat_vec(s->A, pw[m - 1], pw[m]); /* A^m B */
    }
    memcpy(cA, s->C, sizeof cA);
    memset(z->G, 0, sizeof z->G);
    for (size_t m = 0; m < D; m++) { /* G: pw[m] (C A^m); T_L: sum_(k<=L) h_k A^k B */
        const double h = m == 0 ? s->d : dot4(s->C, pw[m - 1]);
        double next[4];
        for (int i = 0; i < 4; i++) {
            T[m][i] = (m > 0 ? T[m - 1][i] : 0.0) + h * pw[m][i];
            for (int j = 0; j < 4; j++) {
                z->G[i][j] += pw[m][i] * cA[j];
            }
        }
        for (int j = 0; j < 4; j++) {
            next[j] = cA[0] * s->A[0][j] + cA[1] * s->A[1][j] + cA[2] * s->A[2][j] +
                      cA[3] * s->A[3][j];
        }
        memcpy(cA, next, sizeof cA);
    }
    double Aj[4][4] = {
        {1.0, 0.0, 0.0, 0.0}, {0.0, 1.0, 0.0, 0.0}, {0.0, 0.0, 1.0, 0.0}, {0.0, 0.0, 0.0, 1.0}};
    for (size_t j = 0; j < D; j++) {
        double q[4];
        mat_vec(Aj, T[D - 1 - j], q);
        for (int i = 0; i < 4; i++) {
            z->coef[j][i / 2][i % 2] = j + 1 < D ? pw[D - 2 - j][i] : 0.0;
            z->coef[j][2 + i / 2][i % 2] = q[i];
        }
        if (j + 1 == D) {
            memcpy(z->AD1, Aj, sizeof Aj);
        }
        mat_mul(s->A, Aj, Aj);
    }
    memcpy(z->AD, Aj, sizeof Aj);
    tail_operator(z);
    set_cols(z->cols[COL_A], s->A);
    set_cols(z->cols[COL_AD1], z->AD1);
    set_cols(z->cols[COL_AD], z->AD);
    set_cols(z->cols[COL_G], z->G);
}

/* Per block b: S_b (4), R_b (4; b = 0 ... n_b), U_b = sum_j Q_j u (4), y and w at the
 * block's last sample. */
typedef struct zp_run {
    const double *f;
    size_t n, n_b;
    double W;
    double (*S)[4], (*R)[4], (*U)[4];
    double *y_g, *w_g;
} zp_run;

static double input_at(const zp_run *r, size_t i)
{
    return i < r->n ? r->f[i] - r->W : 0.0;
}

/* acc[k] += sum_j coef[j][k] x_j over j < n, x_j = u[j] - W: the eight accumulators as four
 * pairs, updated together per sample (one broadcast, four packed multiply-adds; left to
 * itself the compiler vectorises across samples and adds the lanes one by one), the even
 * and the odd samples in separate accumulators (twice the independent chains). */
static void dot8_pairs(const pair (*coef)[4], const double *u, double W, size_t n,
                       double acc[8])
{
    pair a[4], b[4] = {{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}};
    memcpy(a, acc, sizeof a);
    const pair w = {W, W};
    size_t j = 0;
    for (; j + 2 <= n; j += 2) { /* two samples per step: a the even ones, b the odd */
        pair v;
        memcpy(&v, u + j, sizeof v);
        v -= w;
        const pair x = {v[0], v[0]}, y = {v[1], v[1]};
        const pair *c = coef[j], *d = coef[j + 1];
        a[0] += c[0] * x;
        a[1] += c[1] * x;
        a[2] += c[2] * x;
        a[3] += c[3] * x;
        b[0] += d[0] * y;
        b[1] += d[1] * y;
        b[2] += d[2] * y;
        b[3] += d[3] * y;
    }
    for (; j < n; j++) {
        const double v = u[j] - W;
        const pair x = {v, v}, *c = coef[j];
        a[0] += c[0] * x;
        a[1] += c[1] * x;
        a[2] += c[2] * x;
        a[3] += c[3] * x;
    }
    for (int k = 0; k < 4; k++) {
        a[k] += b[k];
    }
    memcpy(acc, a, sizeof a);
}

#if RI_AVX2
/* dot8_pairs with the accumulators as two four-lane AVX2 vectors: every lane computes the
 * same products and sums in the same order (no FMA contraction in ISO C mode), so the
 * results are bitwise those of dot8_pairs. */
__attribute__((target("avx2"))) static void dot8_quads(const pair (*coef)[4], const double *u,
                                                       double W, size_t n, double acc[8])
{
    const quad_u *in = (const quad_u *)acc;
    quad a0 = in[0], a1 = in[1], b0 = {0.0, 0.0, 0.0, 0.0}, b1 = b0;
    const quad w = {W, W, W, W};
    size_t j = 0;
    for (; j + 4 <= n; j += 4) { /* four samples: j, j + 2 into a, j + 1, j + 3 into b */
        const quad v = *(const quad_u *)(u + j) - w;
        const quad x0 = {v[0], v[0], v[0], v[0]}, y0 = {v[1], v[1], v[1], v[1]};
        const quad x1 = {v[2], v[2], v[2], v[2]}, y1 = {v[3], v[3], v[3], v[3]};
        const quad_u *c0 = (const quad_u *)coef[j], *d0 = (const quad_u *)coef[j + 1];
        const quad_u *c1 = (const quad_u *)coef[j + 2], *d1 = (const quad_u *)coef[j + 3];
        a0 += c0[0] * x0;
        a1 += c0[1] * x0;
        b0 += d0[0] * y0;
        b1 += d0[1] * y0;
        a0 += c1[0] * x1;
        a1 += c1[1] * x1;
        b0 += d1[0] * y1;
        b1 += d1[1] * y1;
    }
    for (; j + 2 <= n; j += 2) {
        const double v0 = u[j] - W, v1 = u[j + 1] - W;
        const quad x = {v0, v0, v0, v0}, y = {v1, v1, v1, v1};
        const quad_u *c = (const quad_u *)coef[j], *d = (const quad_u *)coef[j + 1];
        a0 += c[0] * x;
        a1 += c[1] * x;
        b0 += d[0] * y;
        b1 += d[1] * y;
    }
    for (; j < n; j++) {
        const double v = u[j] - W;
        const quad x = {v, v, v, v};
        const quad_u *c = (const quad_u *)coef[j];
        a0 += c[0] * x;
        a1 += c[1] * x;
    }
    quad_u *out = (quad_u *)acc;
    out[0] = a0 + b0;
    out[1] = a1 + b1;
}
#endif

/* dot8_quads where the CPU has AVX2, else dot8_pairs. */
static void dot8(const pair (*coef)[4], const double *u, double W, size_t n, double acc[8])
{
#if RI_AVX2
    if (ri_have_avx2()) {
        dot8_quads(coef, u, W, n, acc);
        return;
    }
#endif
    dot8_pairs(coef, u, W, n, acc);
}

/* The block sums of block b: acc[0..3] = sum_j P_j u, acc[4..7] = sum_j Q_j u (u = 0 after
 * the record). */
static void block_sums(const zp_plan *z, const zp_run *r, size_t b, double acc[8])
{
    const size_t i0 = b * z->D;
    const size_t len = i0 >= r->n ? 0 : (r->n - i0 < z->D ? r->n - i0 : z->D);
    for (int k = 0; k < 8; k++) {
        acc[k] = 0.0;
    }
    dot8(z->coef, r->f + i0, r->W, len, acc);
}

/* The forward pass over the blocks, then the backward one from the closed-form tail. */
static void run_blocks(const zp_plan *z, zp_run *r)
{
    const lowpass *s = &z->s;
    double S[4] = {0.0, 0.0, 0.0, 0.0}; /* the record starts at rest */
    for (size_t b = 0; b < r->n_b; b++) {
        double acc[8], sg[4];
        memcpy(r->S[b], S, sizeof S);
        block_sums(z, r, b, acc);
        mat_vec_cols(z->cols[COL_AD1], S, sg);
        const double ug = input_at(r, b * z->D + z->D - 1);
        for (int i = 0; i < 4; i++) {
            sg[i] += acc[i];
        }
        r->y_g[b] = dot4(s->C, sg) + s->d * ug;
        mat_vec_cols(z->cols[COL_A], sg, S);
        for (int i = 0; i < 4; i++) {
            S[i] += s->B[i] * ug;
            r->U[b][i] = acc[4 + i];
        }
    }
    memcpy(r->S[r->n_b], S, sizeof S);
    double R[4], t[4];
    mat_vec(z->Ginf, S, R);
    for (size_t b = r->n_b; b-- > 0;) {
        memcpy(r->R[b + 1], R, sizeof R);
        r->w_g[b] = dot4(s->C, R) + s->d * r->y_g[b];
        mat_vec_cols(z->cols[COL_AD], R, R);
        mat_vec_cols(z->cols[COL_G], r->S[b], t);
        for (int i = 0; i < 4; i++) {
            R[i] += t[i] + r->U[b][i];
        }
    }
    memcpy(r->R[0], R, sizeof R);
}

/* The zero-phase output w at every sample of blocks k0 ... k1 (k1 < n_b) into w (room for
 * 2 D), stepping from S_k0 and R_(k1+1); y is scratch of the same size. */
static void exact_outputs(const zp_plan *z, const zp_run *r, size_t k0, size_t k1, double *y,
                          double *w)
{
    const lowpass *s = &z->s;
    const size_t a = k0 * z->D, m = (k1 + 1 - k0) * z->D;
    double st[4];
    memcpy(st, r->S[k0], sizeof st);
    for (size_t i = 0; i < m; i++) {
        const double u = input_at(r, a + i);
        y[i] = dot4(s->C, st) + s->d * u;
        mat_vec_cols(z->cols[COL_A], st, st);
        for (int c = 0; c < 4; c++) {
            st[c] += s->B[c] * u;
        }
    }
    memcpy(st, r->R[k1 + 1], sizeof st);
    for (size_t i = m; i-- > 0;) {
        w[i] = dot4(s->C, st) + s->d * y[i];
        mat_vec_cols(z->cols[COL_A], st, st);
        for (int c = 0; c < 4; c++) {
            st[c] += s->B[c] * y[i];
        }
    }
}

/* Whether grid point b (sample bD + D - 1, n_v of them in the record) can lie in the lobe
 * that holds the maximum: a local maximum of the grid whose value plus a generous bound
 * on what a smooth signal can rise between grid points (the second difference plus the
 * first) reaches the largest grid value. */
static int candidate(const double *w, size_t n_v, size_t b, double w_max)
{
    const double v = w[b], l = b > 0 ? w[b - 1] : v, r = b + 1 < n_v ? w[b + 1] : v;
    return v >= l && v >= r && v + fabs(2.0 * v - l - r) + fabs(r - l) >= w_max;
}

/* The full-rate maximum of the zero-phase output over [0, n) (first index of the largest
 * value) from the grid and the candidate lobes, refined by the same parabola as
 * max_refined. */
static size_t block_maximum(const zp_plan *z, const zp_run *r, double *scratch, double *offset,
                            double *value)
{
    const size_t D = z->D, n_v = r->n >= D ? (r->n - D) / D + 1 : 0;
    double *y = scratch, *w = scratch + 2 * D;
    double w_max = -INFINITY;
    for (size_t b = 0; b < n_v; b++) {
        w_max = fmax(w_max, r->w_g[b]);
    }
    size_t m = 0;
    double best = -INFINITY;
    for (size_t b = 0; b < r->n_b; b++) {
        if (n_v >= 1 && (b >= n_v || !candidate(r->w_g, n_v, b, w_max))) {
            continue;
        }
        const size_t k1 = b + 1 < r->n_b ? b + 1 : b;
        exact_outputs(z, r, b, k1, y, w);
        for (size_t i = b * D; i < (k1 + 1) * D && i < r->n; i++) {
            if (w[i - b * D] > best || (w[i - b * D] == best && i < m)) {
                best = w[i - b * D];
                m = i;
            }
        }
    }
    *offset = 0.0;
    *value = best;
    if (m > 0 && m + 1 < r->n) {
        const size_t k0 = (m - 1) / D;
        exact_outputs(z, r, k0, (m + 1) / D, y, w);
        parabola(w + (m - 1 - k0 * D), offset, value);
    }
    return m;
}

/* P2 by the block-exact filter with block length D; P2 - W in *value at full-rate sample
 * index (returned) + *offset. -1: no memory. */
RI_SIMD_CLONES_FLAT static long p2_blocks(const double *f, size_t n, double W, const lowpass *s,
                                          size_t D, double *offset, double *value)
{
    zp_plan *z = malloc(sizeof *z);
    zp_run r = {f, n, (n + D - 1) / D, W, NULL, NULL, NULL, NULL, NULL};
    const size_t per = 4 * 3 + 2, n_scr = 4 * D;
    double *mem = malloc((r.n_b * per + 8 + n_scr) * sizeof *mem);
    if (!z || !mem) {
        free(z);
        free(mem);
        return -1;
    }
    r.S = (double(*)[4])mem;
    r.R = r.S + (r.n_b + 1);
    r.U = r.R + (r.n_b + 1);
    r.y_g = (double *)(r.U + r.n_b);
    r.w_g = r.y_g + r.n_b;
    plan_blocks(z, s, D);
    run_blocks(z, &r);
    const size_t m = block_maximum(z, &r, r.w_g + r.n_b, offset, value);
    free(mem);
    free(z);
    return (long)m;
}

/* P2 at the full rate, step by step over the record padded with PAD_PERIODS periods of
 * zeros (the method before issue 10; the reference of block = 1). -1: no memory. */
static long p2_full_rate(const double *f, size_t n, double W, double f_c, double dt,
                         const struct biquad *s1, const struct biquad *s2, double *offset,
                         double *value)
{
    const size_t pad = (size_t)ceil(PAD_PERIODS / (f_c * dt));
    double *x = malloc((n + pad) * sizeof *x);
    if (!x) {
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        x[i] = f[i] - W;
    }
    memset(x + n, 0, pad * sizeof *x);
    cascade_run(s1, s2, x, n + pad, 1);
    cascade_run(s1, s2, x, n + pad, -1);
    const size_t m = max_refined(x, n, offset, value);
    free(x);
    return (long)m;
}

/* ri_p1p2_extract_at; with peak (t, f) not NULL, P1 is that peak when it lies at or before t2
 * (no scan of the record). */
static int extract(const double *f, size_t n, double t0, double dt, double W, double f_c,
                   size_t block, const double *peak, ri_p1p2 *out, ri_error *err)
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
    if (block > BLOCK_MAX) {
        return ri_error_set(err, RI_ERR_INPUT, "P1/P2: block length %zu above %d", block,
                            BLOCK_MAX);
    }
    /* 4th-order Butterworth: poles at angles pi/8 and 3 pi/8, Q = 1 / (2 cos angle) */
    const double K = tan(FORCES_PI * f_c * dt);
    const struct biquad s1 = butter_section(K, 1.0 / (2.0 * cos(FORCES_PI / 8.0)));
    const struct biquad s2 = butter_section(K, 1.0 / (2.0 * cos(3.0 * FORCES_PI / 8.0)));
    const size_t D =
        block != 0
            ? block
            : (size_t)fmin(fmax(floor(1.0 / (BLOCK_PER_PERIOD * f_c * dt)), 2.0), BLOCK_MAX);
    double off, val;
    long m2;
    if (D == 1) {
        m2 = p2_full_rate(f, n, W, f_c, dt, &s1, &s2, &off, &val);
    } else {
        const lowpass s = lowpass_of(&s1, &s2);
        m2 = p2_blocks(f, n, W, &s, D, &off, &val);
    }
    if (m2 < 0) {
        return ri_error_set(err, RI_ERR_NOMEM, "no memory for the P2 filter");
    }
    out->P2 = W + val;
    out->t2 = t0 + ((double)m2 + off) * dt;
    if (peak != NULL && peak[0] <= out->t2) {
        out->t1 = peak[0];
        out->P1 = peak[1];
        return RI_OK;
    }
    /* P1: the record up to the sample of P2 */
    const size_t m1 = max_refined(f, (size_t)m2 + 1, &off, &val);
    out->P1 = val;
    out->t1 = t0 + ((double)m1 + off) * dt;
    return RI_OK;
}

int ri_p1p2_extract_at(const double *f, size_t n, double t0, double dt, double W, double f_c,
                       size_t block, ri_p1p2 *out, ri_error *err)
{
    return extract(f, n, t0, dt, W, f_c, block, NULL, out, err);
}

int ri_p1p2_extract(const double *f, size_t n, double t0, double dt, double W, double f_c,
                    ri_p1p2 *out, ri_error *err)
{
    return extract(f, n, t0, dt, W, f_c, 0, NULL, out, err);
}

int ri_p1p2_extract_peak(const double *f, size_t n, double t0, double dt, double W, double f_c,
                         double peak_t, double peak_f, ri_p1p2 *out, ri_error *err)
{
    const double peak[2] = {peak_t, peak_f};
    return extract(f, n, t0, dt, W, f_c, 0, peak, out, err);
}
