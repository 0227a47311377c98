/* fit.c — the rational track model of eq. (5): evaluation, poles and residues,
 * comparison with the full model of Appendix A, and the fit itself.
 *
 * Poles: eigenvalues (LAPACKE_dgeev) of the companion matrix of the denominator,
 * after scaling s = sigma t so that the scaled coefficients are O(1); each root is
 * then polished by Newton steps on the unscaled polynomial, and conjugate pairs are
 * made exactly conjugate. Residues are N(p)/D'(p).
 *
 * Fit (ri_rational_fit): 300 log-spaced samples of the jointed receptance over the
 * band; vector fitting (Gustavsen & Semlyen) from two complex pole pairs, weights
 * 1/|H|, unstable poles flipped, 10 relocations; poles/residues -> a, b. Then
 * Levenberg–Marquardt on O(1)-scaled coefficients minimising the squared complex log
 * error (log-magnitude and phase) with H_r(0) pinned to the lossless static
 * receptance, and one Lawson reweighting step towards a smaller maximum dB error.
 * Only stable steps are accepted. Workspace: one malloc per fit, freed before return. */
#include "railimpact/track.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>

#include "track_impl.h"

void ri_rational_wu_thompson_2003(ri_rational *h)
{
    const ri_rational pub = {.a = {1.82e3, 1.33e7, 8.50e9, 4.51e12},
                             .b = {3.25e-6, 3.78e-2, 3.28e1, 8.27e4}};
    *h = pub;
}

int ri_rational_equal(const ri_rational *x, const ri_rational *y)
{
    for (size_t i = 0; i < 4; i++) {
        if (x->a[i] != y->a[i] || x->b[i] != y->b[i]) {
            return 0;
        }
    }
    return 1;
}

double complex ri_rational_den(const ri_rational *h, double complex s)
{
    return (((s + h->a[0]) * s + h->a[1]) * s + h->a[2]) * s + h->a[3];
}

double complex ri_rational_num(const ri_rational *h, double complex s)
{
    return ((h->b[0] * s + h->b[1]) * s + h->b[2]) * s + h->b[3];
}

double complex ri_cdiv_lib(double complex a, double complex b)
{
    return a / b;
}

/* eq. (5) */
double complex ri_rational_eval(const ri_rational *h, double complex s)
{
    return ri_rational_num(h, s) / ri_rational_den(h, s);
}

static double complex den_prime(const ri_rational *h, double complex s)
{
    return ((4.0 * s + 3.0 * h->a[0]) * s + 2.0 * h->a[1]) * s + h->a[2];
}

/* Sum of |a_k||s|^(4-k) (with a_0 = 1): the scale against which |D(s)| is small. */
static double den_scale(const ri_rational *h, double complex s)
{
    const double r = cabs(s);
    return (((r + fabs(h->a[0])) * r + fabs(h->a[1])) * r + fabs(h->a[2])) * r + fabs(h->a[3]);
}

static int coefficients_finite(const ri_rational *h)
{
    for (int k = 0; k < 4; k++) {
        if (!isfinite(h->a[k]) || !isfinite(h->b[k])) {
            return 0;
        }
    }
    return 1;
}

/* Roots of D by the scaled companion matrix. Returns RI_OK or RI_ERR_LINALG. */
static int companion_roots(const ri_rational *h, double complex p[4])
{
    double sigma = 0.0;
    for (int k = 0; k < 4; k++) {
        sigma = fmax(sigma, pow(fabs(h->a[k]), 1.0 / (k + 1)));
    }
    if (!(sigma > 0.0)) {
        sigma = 1.0;
    }
    double c[4], sk = 1.0;
    for (int k = 0; k < 4; k++) {
        sk *= sigma;
        c[k] = h->a[k] / sk;
    }
    double m[16] = {-c[0], -c[1], -c[2], -c[3], 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    double wr[4], wi[4], dummy[1];
    if (LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', 4, m, 4, wr, wi, dummy, 1, dummy, 1) != 0) {
        return RI_ERR_LINALG;
    }
    for (int k = 0; k < 4; k++) {
        p[k] = sigma * (wr[k] + I * wi[k]);
    }
    return RI_OK;
}

/* A few Newton steps on D, each kept only if it reduces |D|. */
static double complex newton_polish(const ri_rational *h, double complex z)
{
    for (int it = 0; it < 4; it++) {
        const double complex d = ri_rational_den(h, z);
        const double complex dp = den_prime(h, z);
        if (d == 0.0 || dp == 0.0) {
            break;
        }
        const double complex zn = z - d / dp;
        if (!(cabs(ri_rational_den(h, zn)) < cabs(d))) {
            break;
        }
        z = zn;
    }
    return z;
}

/* Polishes the roots, makes conjugate pairs exact, sorts by |p| (Im > 0 first). */
static void polish_and_sort(const ri_rational *h, double complex p[4])
{
    for (int k = 0; k < 4; k++) {
        if (cimag(p[k]) > 0.0 && k + 1 < 4) {
            p[k] = newton_polish(h, p[k]);
            p[k + 1] = conj(p[k]);
            k++;
        } else {
            p[k] = creal(newton_polish(h, creal(p[k])));
        }
    }
    for (int i = 1; i < 4; i++) {
        const double complex x = p[i];
        int j = i - 1;
        while (j >= 0 &&
               (cabs(p[j]) > cabs(x) || (cabs(p[j]) == cabs(x) && cimag(p[j]) < cimag(x)))) {
            p[j + 1] = p[j];
            j--;
        }
        p[j + 1] = x;
    }
}

/* Repeated (or numerically inseparable) poles: relative separation < 1e-9, or a
 * derivative D'(p) so small that the residue N/D' is meaningless. A computed
 * double root is split by ~sqrt(eps), hence the second test. */
static int poles_repeated(const ri_rational *h, const double complex p[4])
{
    for (int i = 0; i < 4; i++) {
        for (int j = i + 1; j < 4; j++) {
            if (cabs(p[i] - p[j]) < 1e-9 * fmax(cabs(p[i]), cabs(p[j]))) {
                return 1;
            }
        }
        if (cabs(den_prime(h, p[i])) * cabs(p[i]) < 1e-6 * den_scale(h, p[i])) {
            return 1;
        }
    }
    return 0;
}

int ri_rational_modes(const ri_rational *h, double complex p[4], double complex res[4],
                      ri_error *err)
{
    if (!h || !p || !res) {
        return ri_error_set(err, RI_ERR_NULL, "rational model, poles or residues is NULL");
    }
    if (!coefficients_finite(h)) {
        return ri_error_set(err, RI_ERR_INPUT, "rational model coefficients must be finite");
    }
    if (companion_roots(h, p) != RI_OK) {
        return ri_error_set(err, RI_ERR_LINALG, "eigenvalues of the companion matrix failed");
    }
    polish_and_sort(h, p);
    for (int k = 0; k < 4; k++) {
        if (!(creal(p[k]) < 0.0)) {
            return ri_error_set(err, RI_ERR_UNSTABLE,
                                "rational model pole %d = %g%+gi is not in the left half-plane",
                                k, creal(p[k]), cimag(p[k]));
        }
    }
    if (poles_repeated(h, p)) {
        return ri_error_set(err, RI_ERR_INPUT, "rational model has repeated poles");
    }
    for (int k = 0; k < 4; k++) {
        res[k] = ri_rational_num(h, p[k]) / den_prime(h, p[k]);
    }
    return RI_OK;
}

/* ---- comparison with the full model ---------------------------------------- */

#define RI_COMPARE_N RI_RATIONAL_COMPARE_N /* log-spaced frequencies of ri_rational_compare */
#define RI_FIT_N 300                       /* log-spaced frequencies of the fit */
#define RI_FIT_LWORK 4096                  /* dgels workspace (needs >= 8 + 8 * block size) */

static int band_valid(double f_lo, double f_hi)
{
    return isfinite(f_lo) && isfinite(f_hi) && f_lo > 0.0 && f_hi > f_lo;
}

/* The report's running state: rep's dB maximum, rep->rms_err_db holding the sum of squared
 * dB errors until report_end, and the ratio H_fit / H of the widest phase (its angle is
 * taken once, at the end, instead of an atan2 per frequency). */
typedef struct report_acc {
    ri_fit_report *rep;
    double complex widest;
} report_acc;

static void report_start(double f_lo, double f_hi, ri_fit_report *rep, report_acc *acc)
{
    rep->f_lo = f_lo;
    rep->f_hi = f_hi;
    rep->max_err_db = 0.0;
    rep->f_max_err = f_lo;
    rep->max_phase_err_deg = 0.0;
    rep->rms_err_db = 0.0;
    acc->rep = rep;
    acc->widest = 1.0; /* phase 0 */
}

/* 1 if |arg a| > |arg b|: the sign of sin(|arg a| - |arg b|) = x_b |y_a| - |y_b| x_a (both
 * angles are in [0, pi]); the half-plane test first settles the one difference that sign
 * cannot, exactly pi (a = -1, b = 1). A NaN never wins. */
static int wider_phase(double complex a, double complex b)
{
    const double xa = creal(a), ya = fabs(cimag(a)), xb = creal(b), yb = fabs(cimag(b));
    if ((xa < 0.0) != (xb < 0.0)) {
        return xa < 0.0 && !isnan(ya);
    }
    return xb * ya > yb * xa;
}

/* One frequency f of the comparison: the model's value H_fit against the full H. */
static void report_add(report_acc *acc, double f, double complex H_fit, double complex H)
{
    ri_fit_report *rep = acc->rep;
    const double complex ratio = ri_cdiv(H_fit, H);
    const double n2 = ri_norm2(ratio);
    const double db = ri_safe2(n2) ? 10.0 * log10(n2) : 20.0 * log10(cabs(ratio));
    rep->rms_err_db += db * db;
    if (!(fabs(db) <= rep->max_err_db)) {
        rep->max_err_db = fabs(db);
        rep->f_max_err = f;
    }
    if (wider_phase(ratio, acc->widest)) {
        acc->widest = ratio;
    }
}

static void report_end(size_t n, report_acc *acc)
{
    ri_fit_report *rep = acc->rep;
    rep->rms_err_db = sqrt(rep->rms_err_db / (double)n);
    rep->max_phase_err_deg = fabs(carg(acc->widest)) * 180.0 / RI_TRACK_PI;
}

#define RI_COMPARE_BLOCK 50 /* frequencies per block of the streamed comparison */

int ri_rational_compare(const ri_rational *h, const ri_track_params *p, double f_lo,
                        double f_hi, ri_fit_report *rep, ri_error *err)
{
    if (!h || !p || !rep) {
        return ri_error_set(err, RI_ERR_NULL, "rational model, track or report is NULL");
    }
    if (!band_valid(f_lo, f_hi)) {
        return ri_error_set(err, RI_ERR_INPUT, "band [%g, %g] Hz must satisfy 0 < f_lo < f_hi",
                            f_lo, f_hi);
    }
    if (!coefficients_finite(h)) {
        return ri_error_set(err, RI_ERR_INPUT, "rational model coefficients must be finite");
    }
    double f[RI_COMPARE_BLOCK];
    double complex H[RI_COMPARE_BLOCK], H_fit[RI_COMPARE_BLOCK];
    report_acc acc;
    report_start(f_lo, f_hi, rep, &acc);
    for (size_t i0 = 0; i0 < RI_COMPARE_N; i0 += RI_COMPARE_BLOCK) {
        const size_t n =
            RI_COMPARE_N - i0 < RI_COMPARE_BLOCK ? RI_COMPARE_N - i0 : RI_COMPARE_BLOCK;
        const int rc = ri_rational_compare_block(h, p, f_lo, f_hi, i0, n, f, H, H_fit, err);
        if (rc != RI_OK) {
            return rc;
        }
        for (size_t i = 0; i < n; i++) {
            report_add(&acc, f[i], H_fit[i], H[i]);
        }
    }
    report_end(RI_COMPARE_N, &acc);
    if (!isfinite(rep->max_err_db) || !isfinite(rep->max_phase_err_deg)) {
        return ri_error_set(err, RI_ERR_NUMERIC, "rational model is not finite on the band");
    }
    return RI_OK;
}

/* ---- the fit: vector fitting, then Levenberg–Marquardt ---------------------- */

/* Poles in slots: a real pole alone, or a complex pair in two adjacent slots
 * (Im > 0 first). Basis of slot k at s: real 1/(s-a); pair 1/(s-a) + 1/(s-a*) and
 * i/(s-a) - i/(s-a*), so real coefficients give a real-valued model. */
static double complex vf_basis(const double complex a[4], int k, double complex s)
{
    if (cimag(a[k]) > 0.0) {
        return 1.0 / (s - a[k]) + 1.0 / (s - conj(a[k]));
    }
    if (cimag(a[k]) < 0.0) {
        return I / (s - conj(a[k])) - I / (s - a[k]);
    }
    return 1.0 / (s - a[k]);
}

struct fit_data {
    size_t n;
    double complex s[RI_FIT_N], H[RI_FIT_N];
    double wt[RI_FIT_N]; /* 1/|H|: the error is relative, i.e. in dB-like terms */
    double alpha0;       /* static receptance: H_r(0) is pinned to it in the refinement */
    double A[2 * RI_FIT_N * 8], rhs[2 * RI_FIT_N], work[RI_FIT_LWORK]; /* least squares */
    double J[2 * RI_FIT_N * 8], r[2 * RI_FIT_N], rt[2 * RI_FIT_N];     /* refinement */
    double u[RI_FIT_N];                                                /* refinement weights */
};

/* Least squares min |A x - rhs| (rows x cols, column-major, leading dimension rows)
 * with column equilibration, by QR (LAPACKE_dgels_work, workspace in d); the
 * solution overwrites rhs[0..cols-1]. */
static int lsq(struct fit_data *d, int rows, int cols)
{
    double sc[8], *A = d->A, *rhs = d->rhs;
    for (int j = 0; j < cols; j++) {
        double s2 = 0.0, *col = A + (size_t)j * rows;
        for (int i = 0; i < rows; i++) {
            s2 += col[i] * col[i];
        }
        sc[j] = s2 > 0.0 ? 1.0 / sqrt(s2) : 1.0;
        for (int i = 0; i < rows; i++) {
            col[i] *= sc[j];
        }
    }
    if (LAPACKE_dgels_work(LAPACK_COL_MAJOR, 'N', rows, cols, 1, A, rows, rhs, rows, d->work,
                           RI_FIT_LWORK) != 0) {
        return RI_ERR_LINALG;
    }
    for (int j = 0; j < cols; j++) {
        rhs[j] *= sc[j];
    }
    return RI_OK;
}

/* One row pair (Re, Im) of the weighted equation sum_k x_k g_k = y (column-major). */
static void put_rows(struct fit_data *d, size_t i, int cols, const double complex *g,
                     double complex y)
{
    const size_t rows = 2 * d->n;
    for (int k = 0; k < cols; k++) {
        d->A[k * rows + 2 * i] = d->wt[i] * creal(g[k]);
        d->A[k * rows + 2 * i + 1] = d->wt[i] * cimag(g[k]);
    }
    d->rhs[2 * i] = d->wt[i] * creal(y);
    d->rhs[2 * i + 1] = d->wt[i] * cimag(y);
}

/* Pole relocation step of vector fitting: solve sum c_k phi_k - H sum ct_k phi_k = H,
 * new poles = zeros of sigma = eig(A - b ct^T), unstable ones flipped. */
static int vf_relocate(struct fit_data *d, double complex a[4])
{
    for (size_t i = 0; i < d->n; i++) {
        double complex g[8];
        for (int k = 0; k < 4; k++) {
            g[k] = vf_basis(a, k, d->s[i]);
            g[4 + k] = -d->H[i] * g[k];
        }
        put_rows(d, i, 8, g, d->H[i]);
    }
    if (lsq(d, (int)(2 * d->n), 8) != RI_OK) {
        return RI_ERR_LINALG;
    }
    const double *ct = d->rhs + 4;
    double m[16] = {0}, bv[4];
    for (int k = 0; k < 4; k++) {
        if (cimag(a[k]) > 0.0) {
            m[k * 4 + k] = m[(k + 1) * 4 + k + 1] = creal(a[k]);
            m[k * 4 + k + 1] = cimag(a[k]);
            m[(k + 1) * 4 + k] = -cimag(a[k]);
            bv[k] = 2.0;
            bv[k + 1] = 0.0;
            k++;
        } else {
            m[k * 4 + k] = creal(a[k]);
            bv[k] = 1.0;
        }
    }
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) {
            m[i * 4 + j] -= bv[i] * ct[j];
        }
    }
    double wr[4], wi[4], dummy[1];
    if (LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', 4, m, 4, wr, wi, dummy, 1, dummy, 1) != 0) {
        return RI_ERR_LINALG;
    }
    for (int k = 0; k < 4; k++) {
        a[k] = -fabs(wr[k]) + I * wi[k];
        if (!isfinite(wr[k]) || !isfinite(wi[k]) || wr[k] == 0.0) {
            return RI_ERR_FIT;
        }
    }
    return RI_OK;
}

/* Residues for fixed poles, then the coefficients a, b of eq. (5). */
static int vf_to_rational(struct fit_data *d, const double complex a[4], ri_rational *h)
{
    for (size_t i = 0; i < d->n; i++) {
        double complex g[4];
        for (int k = 0; k < 4; k++) {
            g[k] = vf_basis(a, k, d->s[i]);
        }
        put_rows(d, i, 4, g, d->H[i]);
    }
    if (lsq(d, (int)(2 * d->n), 4) != RI_OK) {
        return RI_ERR_LINALG;
    }
    /* residue of each pole: c1 + i c2 for a pair's upper pole, its conjugate below */
    double complex r[4];
    for (int k = 0; k < 4; k++) {
        if (cimag(a[k]) > 0.0) {
            r[k] = d->rhs[k] + I * d->rhs[k + 1];
            r[k + 1] = conj(r[k]);
            k++;
        } else {
            r[k] = d->rhs[k];
        }
    }
    /* D = prod (s - a_k); N = sum_k r_k prod_{j != k} (s - a_j) */
    double complex D[5] = {1, 0, 0, 0, 0}, N[4] = {0};
    for (int k = 0; k < 4; k++) {
        for (int j = k + 1; j >= 1; j--) {
            D[j] -= a[k] * D[j - 1];
        }
        double complex q[4] = {1, 0, 0, 0};
        int deg = 0;
        for (int j = 0; j < 4; j++) {
            if (j == k) {
                continue;
            }
            deg++;
            for (int m = deg; m >= 1; m--) {
                q[m] -= a[j] * q[m - 1];
            }
        }
        for (int m = 0; m < 4; m++) {
            N[m] += r[k] * q[m];
        }
    }
    for (int k = 0; k < 4; k++) {
        h->a[k] = creal(D[k + 1]);
        h->b[k] = creal(N[k]);
    }
    return RI_OK;
}

/* th[0..6] are free; th[7] = th[3] so that H_r(0) = H0 th[7] / th[3] = H0 = alpha0 */
#define RI_LM_NPAR 7

/* Scaled parameters of the refinement: s = w0 t, H = H0 Nt(t) / Dt(t) with
 * Dt = t^4 + th[0] t^3 + ... + th[3], Nt = th[4] t^3 + ... + th[7]; all O(1). */
struct scaled {
    double w0, H0;
};

static void to_theta(const ri_rational *h, const struct scaled *sc, double th[8])
{
    double wk = 1.0;
    for (int k = 0; k < 4; k++) {
        wk *= sc->w0;
        th[k] = h->a[k] / wk;
        th[4 + k] = h->b[k] / (sc->H0 * wk);
    }
}

static void from_theta(const double th[8], const struct scaled *sc, ri_rational *h)
{
    double wk = 1.0;
    for (int k = 0; k < 4; k++) {
        wk *= sc->w0;
        h->a[k] = th[k] * wk;
        h->b[k] = th[4 + k] * sc->H0 * wk;
    }
}

/* Weighted residuals of log(H_fit / H) (Re: log-magnitude, Im: phase) and, if J is
 * not NULL, their Jacobian (2n x 8, row-major). Returns the cost sum r^2. */
static double lm_residuals(const struct fit_data *d, const double th[8],
                           const struct scaled *sc, const double *u, double *r, double *J)
{
    double cost = 0.0;
    for (size_t i = 0; i < d->n; i++) {
        const double complex t = d->s[i] / sc->w0;
        const double complex Dt = (((t + th[0]) * t + th[1]) * t + th[2]) * t + th[3];
        const double complex Nt = ((th[4] * t + th[5]) * t + th[6]) * t + th[7];
        /* log of the ratio as log|z| + i arg z: glibc's clog is ~10x slower near |z| = 1 */
        const double complex z = sc->H0 * Nt / (Dt * d->H[i]);
        r[2 * i] = u[i] * log(cabs(z));
        r[2 * i + 1] = u[i] * carg(z);
        cost += r[2 * i] * r[2 * i] + r[2 * i + 1] * r[2 * i + 1];
        if (J) {
            /* d log H / d th: -t^(3-k) / Dt for the denominator, t^(3-k) / Nt for the
             * numerator (k = 0..2) */
            const double complex iD = 1.0 / Dt, iN = 1.0 / Nt;
            const double complex tk[3] = {t * t * t, t * t, t};
            double complex g[RI_LM_NPAR];
            for (int k = 0; k < 3; k++) {
                g[k] = -tk[k] * iD;
                g[4 + k] = tk[k] * iN;
            }
            g[3] = -iD + iN; /* th[3] also moves th[7] = th[3] */
            for (int k = 0; k < RI_LM_NPAR; k++) {
                J[(2 * i) * RI_LM_NPAR + k] = u[i] * creal(g[k]);
                J[(2 * i + 1) * RI_LM_NPAR + k] = u[i] * cimag(g[k]);
            }
        }
    }
    return cost;
}

static int rational_stable(const ri_rational *h)
{
    double complex p[4], res[4];
    return ri_rational_modes(h, p, res, NULL) == RI_OK;
}

/* Normal equations of the refinement: JtJ = J^T J, g = -J^T r (2n x 7, row-major J). */
static void normal_equations(const struct fit_data *d, double JtJ[RI_LM_NPAR * RI_LM_NPAR],
                             double g[RI_LM_NPAR])
{
    const int rows = (int)(2 * d->n), np = RI_LM_NPAR;
    for (int j = 0; j < np; j++) {
        g[j] = 0.0;
        for (int i = 0; i < rows; i++) {
            g[j] -= d->J[i * np + j] * d->r[i];
        }
        for (int k = 0; k <= j; k++) {
            double sum = 0.0;
            for (int i = 0; i < rows; i++) {
                sum += d->J[i * np + j] * d->J[i * np + k];
            }
            JtJ[j * np + k] = JtJ[k * np + j] = sum;
        }
    }
}

/* Levenberg–Marquardt on the scaled coefficients with residual weights u, under the
 * constraint H_r(0) = alpha0 (H0 = alpha0, th[7] = th[3]). Steps solve
 * (J^T J + lambda diag(J^T J)) delta = -J^T r by Cholesky (7 x 7: the problem is
 * scaled to O(1) parameters, and the damping keeps the system positive definite);
 * steps that do not lower the cost or that leave a pole in the right half-plane are
 * refused. */
static void lm_refine(struct fit_data *d, ri_rational *h)
{
    const struct scaled sc = {.w0 = pow(fabs(h->a[3]), 0.25), .H0 = d->alpha0};
    if (!(sc.w0 > 0.0) || !isfinite(sc.w0) || !(h->a[3] > 0.0)) {
        return;
    }
    const int np = RI_LM_NPAR;
    double th[8], trial[8], JtJ[RI_LM_NPAR * RI_LM_NPAR], g[RI_LM_NPAR];
    to_theta(h, &sc, th);
    th[7] = th[3];
    double cost = lm_residuals(d, th, &sc, d->u, d->r, d->J), lambda = 1e-3;
    normal_equations(d, JtJ, g);
    for (int it = 0; it < 60 && lambda < 1e8; it++) {
        double M[RI_LM_NPAR * RI_LM_NPAR], delta[RI_LM_NPAR];
        for (int k = 0; k < np * np; k++) {
            M[k] = JtJ[k];
        }
        for (int k = 0; k < np; k++) {
            M[k * np + k] *= 1.0 + lambda;
            delta[k] = g[k];
        }
        if (LAPACKE_dposv(LAPACK_ROW_MAJOR, 'L', np, 1, M, np, delta, 1) != 0) {
            lambda *= 4.0;
            continue;
        }
        for (int k = 0; k < np; k++) {
            trial[k] = th[k] + delta[k];
        }
        trial[7] = trial[3];
        ri_rational ht;
        from_theta(trial, &sc, &ht);
        const double ct = lm_residuals(d, trial, &sc, d->u, d->rt, NULL);
        if (isfinite(ct) && ct < cost && rational_stable(&ht)) {
            const double gain = (cost - ct) / cost;
            for (int k = 0; k < 8; k++) {
                th[k] = trial[k];
            }
            cost = lm_residuals(d, th, &sc, d->u, d->r, d->J);
            normal_equations(d, JtJ, g);
            lambda = fmax(lambda / 3.0, 1e-12);
            if (gain < 1e-7) {
                break;
            }
        } else {
            lambda *= 4.0;
        }
    }
    from_theta(th, &sc, h);
}

/* Two complex starting pole pairs at 1/3 and 2/3 of the log band, damping 1 %. */
static void vf_start(double f_lo, double f_hi, double complex a[4])
{
    for (size_t k = 0; k < 2; k++) {
        const double beta = 2.0 * RI_TRACK_PI * f_lo * pow(f_hi / f_lo, (double)(k + 1) / 3.0);
        a[2 * k] = -0.01 * beta + I * beta;
        a[2 * k + 1] = conj(a[2 * k]);
    }
}

#define RI_VF_ITER 10

/* Largest |log|H_fit/H|| on the fit grid (nepers); fills e[i] = |log-magnitude error|. */
static double magnitude_errors(const struct fit_data *d, const ri_rational *h, double *e)
{
    double m = 0.0;
    for (size_t i = 0; i < d->n; i++) {
        e[i] = fabs(log(cabs(ri_rational_eval(h, d->s[i]) / d->H[i])));
        m = fmax(m, e[i]);
    }
    return m;
}

/* One Lawson step towards the minimax magnitude error: the least-squares weight u^2
 * of each frequency becomes proportional to the magnitude error of the least-squares
 * model (floored at 1 % of the maximum), the model is refined again, and the one with
 * the smaller maximum error is kept. Repeated steps oscillate (the error at the
 * cut-on dip near 5 kHz trades against the rest of the band) and raise the rms error
 * two-fold, so one step only. */
static void lawson_step(struct fit_data *d, ri_rational *h)
{
    double *e = d->rt; /* scratch (n <= 2n) */
    const double err0 = magnitude_errors(d, h, e);
    for (size_t i = 0; i < d->n; i++) {
        d->u[i] = sqrt(fmax(e[i], 1e-2 * err0));
    }
    ri_rational cur = *h;
    lm_refine(d, &cur);
    if (rational_stable(&cur) && magnitude_errors(d, &cur, e) < err0) {
        *h = cur;
    }
}

/* Vector fitting, then least-squares refinement; the result must be stable. */
static int fit_run(struct fit_data *d, double f_lo, double f_hi, ri_rational *h, ri_error *err)
{
    double complex a[4];
    vf_start(f_lo, f_hi, a);
    for (int it = 0; it < RI_VF_ITER; it++) {
        if (vf_relocate(d, a) != RI_OK) {
            return ri_error_set(err, RI_ERR_FIT, "vector fitting failed at iteration %d", it);
        }
    }
    if (vf_to_rational(d, a, h) != RI_OK || !coefficients_finite(h) || !rational_stable(h)) {
        return ri_error_set(err, RI_ERR_FIT, "vector fitting gave no stable model");
    }
    for (size_t i = 0; i < d->n; i++) {
        d->u[i] = 1.0;
    }
    lm_refine(d, h);
    lawson_step(d, h);
    if (!coefficients_finite(h) || !rational_stable(h)) {
        return ri_error_set(err, RI_ERR_FIT, "the refined model is not stable");
    }
    return RI_OK;
}

static int fit_setup(struct fit_data *d, const ri_track_params *p, double f_lo, double f_hi,
                     ri_error *err)
{
    double f[RI_FIT_N];
    d->n = RI_FIT_N;
    ri_track_logspace(f_lo, f_hi, RI_FIT_N, f);
    const int rc = ri_track_receptance_n(p, RI_TRACK_JOINTED, f, RI_FIT_N, d->H, err);
    if (rc != RI_OK) {
        return rc;
    }
    d->alpha0 = ri_track_static_receptance(p, RI_TRACK_JOINTED);
    if (!isfinite(d->alpha0) || !(d->alpha0 > 0.0)) {
        return ri_error_set(err, RI_ERR_NUMERIC,
                            "static receptance of the track is not finite");
    }
    for (size_t i = 0; i < d->n; i++) {
        d->s[i] = 2.0 * RI_TRACK_PI * f[i] * I;
        d->wt[i] = 1.0 / cabs(d->H[i]);
    }
    return RI_OK;
}

int ri_rational_fit(const ri_track_params *p, double f_lo, double f_hi, ri_rational *h,
                    ri_fit_report *rep, ri_error *err)
{
    if (!p || !h) {
        return ri_error_set(err, RI_ERR_NULL, "track or rational model is NULL");
    }
    if (!band_valid(f_lo, f_hi)) {
        return ri_error_set(err, RI_ERR_INPUT, "band [%g, %g] Hz must satisfy 0 < f_lo < f_hi",
                            f_lo, f_hi);
    }
    int rc = ri_track_params_check(p, err);
    if (rc != RI_OK) {
        return rc;
    }
    struct fit_data *d = malloc(sizeof *d);
    if (!d) {
        return ri_error_set(err, RI_ERR_NOMEM, "no memory for the rational fit");
    }
    ri_rational fit;
    rc = fit_setup(d, p, f_lo, f_hi, err);
    if (rc == RI_OK) {
        rc = fit_run(d, f_lo, f_hi, &fit, err);
    }
    free(d);
    if (rc == RI_OK && rep) {
        rc = ri_rational_compare(&fit, p, f_lo, f_hi, rep, err);
    }
    if (rc == RI_OK) {
        *h = fit; /* *h is left untouched on failure */
    }
    return rc;
}
