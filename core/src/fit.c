/* fit.c — the rational track model of eq. (5): evaluation, poles and residues,
 * comparison with the full model of Appendix A, and the fit itself.
 *
 * Poles: eigenvalues (LAPACKE_dgeev) of the companion matrix of the denominator,
 * after scaling s = sigma t so that the scaled coefficients are O(1); each root is
 * then polished by Newton steps on the unscaled polynomial, and conjugate pairs are
 * made exactly conjugate. Residues are N(p)/D'(p). */
#include "railimpact/track.h"

#include <lapacke.h>
#include <math.h>

#include "track_impl.h"

void ri_rational_wu_thompson_2003(ri_rational *h)
{
    const ri_rational pub = {.a = {1.82e3, 1.33e7, 8.50e9, 4.51e12},
                             .b = {3.25e-6, 3.78e-2, 3.28e1, 8.27e4}};
    *h = pub;
}

double complex ri_rational_den(const ri_rational *h, double complex s)
{
    return (((s + h->a[0]) * s + h->a[1]) * s + h->a[2]) * s + h->a[3];
}

double complex ri_rational_num(const ri_rational *h, double complex s)
{
    return ((h->b[0] * s + h->b[1]) * s + h->b[2]) * s + h->b[3];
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
