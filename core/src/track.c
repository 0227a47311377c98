/* track.c — the track of Appendix A: a Timoshenko beam on a continuous
 * spring–mass–spring foundation, and its point receptances.
 *
 * Design: loss factors enter as complex stiffness k(1 + i eta), time convention
 * e^{+i omega t}. For each frequency the dispersion relation of eq. (A8) is a
 * quadratic in s^2, solved in cancellation-free form; of each pair +-s the root with
 * Re(s) < 0 (bounded as z -> +inf) is kept. The closed forms (A11)–(A16) divide by
 * quantities that vanish at the cut-on of the second Timoshenko wave, so instead each
 * wave's shape (U, Phi) is the null vector of the better-conditioned row of (A8), and
 * the 2x2 boundary-condition system is solved by pivoted elimination. The same code
 * gives the jointed track (free end, eqs. (A6), (A7), (A17)) and the infinite track
 * (symmetry: phi(0) = 0, each half carries F/2), and the static limit.
 * Cost: the fit report evaluates the jointed receptance at 1000 frequencies once per
 * process (the first request of a one-shot CLI pays it), so the frequency-independent
 * part is computed once per parameter set, the parameters are checked once per curve, and
 * the kernel's complex moduli, roots and divisions use the textbook formulas (guarded to
 * a range where they are as accurate as the library's), and its complex products skip
 * Annex G's NaN recovery (below: the same bits for finite values). */

/* GCC: complex products without C11 Annex G's NaN recovery (-fcx-limited-range for this file:
 * the kernel's values are finite, a non-finite receptance is an error either way), -0.3 M
 * instructions in the fit report's 1000 receptances; the complex divisions are explicit
 * (track_impl.h). Before the includes, so that every function of the file has the same
 * options (GCC does not inline across a difference). Other compilers keep the checks. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("cx-limited-range")
#endif

#include "railimpact/track.h"

#include <float.h>
#include <math.h>

#include "track_impl.h"

void ri_track_params_table1(ri_track_params *p)
{
    p->E = 2.1e11;
    p->G = 0.77e11;
    p->rho = 7850.0;
    p->eta_r = 0.01;
    p->A = 7.69e-3;
    p->I_area = 30.55e-6;
    p->kappa = 0.4;
    p->k_p = 5.83e8;
    p->eta_p = 0.25;
    p->m_s = 270.0;
    p->k_b = 8.33e7;
    p->eta_b = 1.0;
}

/* Accepted ranges (documented in docs/track-model.md). They are wide on purpose:
 * G up to 1e18 Pa lets callers approach the Euler–Bernoulli (shear-rigid) limit. */
struct param_range {
    const char *name;
    double value, lo, hi;
};

int ri_track_params_check(const ri_track_params *p, ri_error *err)
{
    if (!p) {
        return ri_error_set(err, RI_ERR_NULL, "track parameters are NULL");
    }
    const struct param_range q[] = {
        {"rail Young's modulus E (N/m^2)", p->E, 1e8, 1e13},
        {"rail shear modulus G (N/m^2)", p->G, 1e8, 1e18},
        {"rail density rho (kg/m^3)", p->rho, 100.0, 1e5},
        {"rail loss factor eta_r", p->eta_r, 0.0, 1.0},
        {"rail cross-section area A (m^2)", p->A, 1e-5, 1.0},
        {"rail area moment of inertia I (m^4)", p->I_area, 1e-10, 1e-2},
        {"shear coefficient kappa", p->kappa, 0.0, 1.0},
        {"pad stiffness k_p (N/m^2)", p->k_p, 1e5, 1e12},
        {"pad loss factor eta_p", p->eta_p, 0.0, 10.0},
        {"sleeper mass m_s (kg/m)", p->m_s, 1.0, 1e5},
        {"ballast stiffness k_b (N/m^2)", p->k_b, 1e5, 1e12},
        {"ballast loss factor eta_b", p->eta_b, 0.0, 10.0},
    };
    for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
        /* lo is exclusive, hi inclusive: every quantity must be > 0 */
        if (!isfinite(q[i].value) || !(q[i].value > q[i].lo) || q[i].value > q[i].hi) {
            return ri_error_set(err, RI_ERR_INPUT, "%s must be finite and in (%g, %g] (got %g)",
                                q[i].name, q[i].lo, q[i].hi, q[i].value);
        }
    }
    return RI_OK;
}

void ri_track_logspace_part(double f_lo, double f_hi, size_t n, size_t i0, size_t m, double *f)
{
    const double r = log(f_hi / f_lo);
    for (size_t k = 0; k < m; k++) {
        const size_t i = i0 + k;
        f[k] = i == n - 1 ? f_hi : f_lo * exp(r * (double)i / (double)(n - 1));
    }
}

void ri_track_logspace(double f_lo, double f_hi, size_t n, double *f)
{
    ri_track_logspace_part(f_lo, f_hi, n, 0, n, f);
}

/* ---- complex arithmetic of the per-frequency kernel (see track_impl.h) ---------------- */

/* max(a, b) for numbers (fmax is a library call here; a NaN ends as a non-finite result
 * either way, caught where the receptance is checked). */
static double maxd(double a, double b)
{
    return a > b ? a : b;
}

/* |z| */
static double cmod(double complex z)
{
    const double z2 = ri_norm2(z);
    return ri_safe2(z2) ? sqrt(z2) : cabs(z);
}

/* Principal square root (Re >= 0, Im with the sign of Im z), as csqrt: the larger part
 * from sqrt((|z| + |Re z|) / 2), the other from Im z / (2 that), free of cancellation. */
static double complex csqrt_k(double complex z)
{
    const double z2 = ri_norm2(z);
    if (!ri_safe2(z2)) {
        return csqrt(z);
    }
    const double x = creal(z), y = cimag(z);
    const double r = sqrt(z2);
    if (x >= 0.0) {
        const double t = sqrt(0.5 * (r + x));
        return ri_cplx(t, y / (2.0 * t));
    }
    const double t = sqrt(0.5 * (r - x));
    return ri_cplx(fabs(y) / (2.0 * t), copysign(t, y));
}

/* ---- the model ------------------------------------------------------------------------ */

/* The frequency-independent part of (A5) and (A8) for one parameter set. */
struct track_consts {
    double complex EI, GAk; /* E* I and G* A kappa */
    double complex kp, kb;  /* k_p* = k_p(1 + i eta_p), k_b* = k_b(1 + i eta_b) */
    double rhoA, rhoI, m_s;
};

static void track_consts_of(const ri_track_params *p, struct track_consts *tc)
{
    tc->EI = p->E * (1.0 + I * p->eta_r) * p->I_area;
    tc->GAk = p->G * (1.0 + I * p->eta_r) * p->A * p->kappa;
    tc->kp = p->k_p * (1.0 + I * p->eta_p);
    tc->kb = p->k_b * (1.0 + I * p->eta_b);
    tc->rhoA = p->rho * p->A;
    tc->rhoI = p->rho * p->I_area;
    tc->m_s = p->m_s;
}

/* Coefficients of eq. (A8) at one frequency (complex stiffness). */
struct beam {
    double complex EI, GAk; /* bending and shear stiffness, E* I and G* A kappa */
    double complex P;       /* k_f - rho A w^2 */
    double complex Q;       /* G* A kappa - rho I w^2 */
    double rhoIw2;          /* rho I w^2 */
};

/* eq. (A5): k_f = k_p* (k_b* - m_s w^2) / (k_p* + k_b* - m_s w^2). */
static double complex foundation_stiffness(const struct track_consts *tc, double omega)
{
    const double msw2 = tc->m_s * omega * omega;
    return ri_cdiv(tc->kp * (tc->kb - msw2), tc->kp + tc->kb - msw2);
}

static void beam_dynamic(const struct track_consts *tc, double omega, struct beam *b)
{
    const double w2 = omega * omega;
    b->EI = tc->EI;
    b->GAk = tc->GAk;
    b->rhoIw2 = tc->rhoI * w2;
    b->P = foundation_stiffness(tc, omega) - tc->rhoA * w2;
    b->Q = b->GAk - b->rhoIw2;
}

/* omega = 0, no loss, static foundation k_p k_b / (k_p + k_b). */
static void beam_static(const ri_track_params *p, struct beam *b)
{
    b->EI = p->E * p->I_area;
    b->GAk = p->G * p->A * p->kappa;
    b->rhoIw2 = 0.0;
    b->P = p->k_p * p->k_b / (p->k_p + p->k_b);
    b->Q = b->GAk;
}

/* Roots x = s^2 of det(A8) = GAk EI x^2 + (GAk rho I w^2 - P EI) x + P Q = 0,
 * by q = -(b + sqrt(b^2 - 4ac))/2 with the sign making |q| largest, x = q/a, c/q. */
static int dispersion_roots(const struct beam *bm, double complex x[2])
{
    const double complex a = bm->GAk * bm->EI;
    const double complex b = bm->GAk * bm->rhoIw2 - bm->P * bm->EI;
    const double complex c = bm->P * bm->Q;
    double complex d = csqrt_k(b * b - 4.0 * a * c);
    if (creal(conj(b) * d) < 0.0) {
        d = -d;
    }
    const double complex q = -0.5 * (b + d);
    if (q == 0.0) {
        return RI_ERR_NUMERIC;
    }
    x[0] = ri_cdiv(q, a);
    x[1] = ri_cdiv(c, q);
    return RI_OK;
}

/* One wave e^{s z}: shape (U, Phi) and its shear term s U - Phi, scaled to
 * max(|U|, |Phi|) = 1. */
struct wave {
    double complex s, U, Phi, shear;
};

/* The wavenumber of s^2 = x bounded towards +z: Re(s) <= 0. */
static double complex bounded_root(double complex x)
{
    return -csqrt_k(x);
}

static void wave_shape(const struct beam *bm, double complex x, struct wave *w)
{
    const double complex s = bounded_root(x);
    const double complex r1a = bm->P - bm->GAk * x, r1b = bm->GAk * s;
    const double complex r2a = -bm->GAk * s, r2b = bm->Q - bm->EI * x;
    const double m1a = cmod(r1a), m1b = cmod(r1b), m2a = cmod(r2a), m2b = cmod(r2b);
    double m;
    w->s = s;
    if (m1a + m1b >= m2a + m2b) {
        /* row 1 of (A8): (U, Phi) = (GAk s, GAk s^2 - P); s U - Phi = P exactly */
        w->U = r1b;
        w->Phi = -r1a;
        w->shear = bm->P;
        m = maxd(m1b, m1a);
    } else {
        /* row 2 of (A8) (the choice of (A11)): (U, Phi) = (Q - EI s^2, GAk s);
         * s U - Phi = -s (rho I w^2 + EI s^2) since Q - GAk = -rho I w^2 */
        w->U = r2b;
        w->Phi = -r2a;
        w->shear = -s * (bm->rhoIw2 + bm->EI * x);
        m = maxd(m2b, m2a);
    }
    w->U /= m;
    w->Phi /= m;
    w->shear /= m;
}

/* Solves m c = r (2x2) by row equilibration and partial pivoting. */
static int solve2(double complex m[2][2], double complex r[2], double complex c[2])
{
    double mod0[2]; /* |m[i][0]| after equilibration */
    for (int i = 0; i < 2; i++) {
        const double a0 = cmod(m[i][0]), a1 = cmod(m[i][1]);
        const double sc = maxd(a0, a1);
        if (!(sc > 0.0)) {
            return RI_ERR_NUMERIC;
        }
        m[i][0] /= sc;
        m[i][1] /= sc;
        r[i] /= sc;
        mod0[i] = a0 / sc;
    }
    const int p = mod0[1] > mod0[0];
    const int o = 1 - p;
    if (m[p][0] == 0.0) {
        return RI_ERR_NUMERIC;
    }
    const double complex l = ri_cdiv(m[o][0], m[p][0]);
    const double complex lm = l * m[p][1];
    const double complex u11 = m[o][1] - lm;
    if (cmod(u11) <= 16.0 * DBL_EPSILON * maxd(cmod(m[o][1]), cmod(lm))) {
        return RI_ERR_NUMERIC; /* singular to working precision */
    }
    c[1] = ri_cdiv(r[o] - l * r[p], u11);
    c[0] = ri_cdiv(r[p] - m[p][1] * c[1], m[p][0]);
    return RI_OK;
}

/* Rail displacement along one rail end (or one half of the infinite rail) for a unit
 * force at the contact, u(z) = a[0] e^{s[0] z} + a[1] e^{s[1] z}, z >= 0. */
static int beam_waves(const struct beam *bm, ri_track_kind kind, double complex s[2],
                      double complex a[2])
{
    double complex x[2];
    if (dispersion_roots(bm, x) != RI_OK) {
        return RI_ERR_NUMERIC;
    }
    struct wave w[2];
    wave_shape(bm, x[0], &w[0]);
    wave_shape(bm, x[1], &w[1]);
    const double F = 1.0;
    double complex m[2][2], r[2], c[2];
    for (int j = 0; j < 2; j++) {
        /* jointed: phi'(0) = 0 (A6); infinite: phi(0) = 0 by symmetry */
        m[0][j] = (kind == RI_TRACK_JOINTED) ? w[j].s * w[j].Phi : w[j].Phi;
        /* u'(0) - phi(0) = -F/(G A kappa) (A7); the infinite half carries F/2 */
        m[1][j] = w[j].shear;
    }
    r[0] = 0.0;
    r[1] = ri_cdiv(-((kind == RI_TRACK_JOINTED) ? F : 0.5 * F), bm->GAk);
    if (solve2(m, r, c) != RI_OK) {
        return RI_ERR_NUMERIC;
    }
    /* eq. (A17): at the joint each of the two rail ends carries F/2, so u = u(F)/2 */
    const double scale = (kind == RI_TRACK_JOINTED) ? 0.5 : 1.0;
    for (int j = 0; j < 2; j++) {
        s[j] = w[j].s;
        a[j] = scale * c[j] * w[j].U / F;
    }
    return RI_OK;
}

/* Point receptance of kind at the coefficients bm, for unit force: u(0) / F. */
static int beam_receptance(const struct beam *bm, ri_track_kind kind, double complex *alpha)
{
    double complex s[2], a[2];
    if (beam_waves(bm, kind, s, a) != RI_OK) {
        return RI_ERR_NUMERIC;
    }
    *alpha = a[0] + a[1];
    return (isfinite(creal(*alpha)) && isfinite(cimag(*alpha))) ? RI_OK : RI_ERR_NUMERIC;
}

static int kind_valid(ri_track_kind kind)
{
    return kind == RI_TRACK_JOINTED || kind == RI_TRACK_INFINITE;
}

static int check_frequency(double f_hz, ri_error *err)
{
    if (!isfinite(f_hz) || !(f_hz > 0.0)) {
        return ri_error_set(err, RI_ERR_INPUT, "frequency must be finite and > 0 (got %g Hz)",
                            f_hz);
    }
    return RI_OK;
}

/* Parameters and kind of an evaluation. */
static int check_model(const ri_track_params *p, ri_track_kind kind, ri_error *err)
{
    const int rc = ri_track_params_check(p, err);
    if (rc != RI_OK) {
        return rc;
    }
    if (!kind_valid(kind)) {
        return ri_error_set(err, RI_ERR_INPUT, "track kind %d is unknown", (int)kind);
    }
    return RI_OK;
}

/* Receptance at one checked frequency of a checked model. */
static int receptance_at(const struct track_consts *tc, ri_track_kind kind, double f_hz,
                         double complex *alpha, ri_error *err)
{
    struct beam bm;
    beam_dynamic(tc, 2.0 * RI_TRACK_PI * f_hz, &bm);
    if (beam_receptance(&bm, kind, alpha) != RI_OK) {
        return ri_error_set(err, RI_ERR_NUMERIC, "track receptance at %g Hz is not finite",
                            f_hz);
    }
    return RI_OK;
}

int ri_track_receptance(const ri_track_params *p, ri_track_kind kind, double f_hz,
                        double complex *alpha, ri_error *err)
{
    if (!alpha) {
        return ri_error_set(err, RI_ERR_NULL, "receptance output is NULL");
    }
    int rc = check_model(p, kind, err);
    if (rc == RI_OK) {
        rc = check_frequency(f_hz, err);
    }
    if (rc != RI_OK) {
        return rc;
    }
    struct track_consts tc;
    track_consts_of(p, &tc);
    return receptance_at(&tc, kind, f_hz, alpha, err);
}

int ri_track_receptance_n(const ri_track_params *p, ri_track_kind kind, const double *f,
                          size_t n, double complex *alpha, ri_error *err)
{
    const int rc = check_model(p, kind, err);
    if (rc != RI_OK) {
        return rc;
    }
    struct track_consts tc;
    track_consts_of(p, &tc);
    for (size_t i = 0; i < n; i++) {
        int rc_i = check_frequency(f[i], err);
        if (rc_i == RI_OK) {
            rc_i = receptance_at(&tc, kind, f[i], &alpha[i], err);
        }
        if (rc_i != RI_OK) {
            return rc_i;
        }
    }
    return RI_OK;
}

/* Added for the radiation module (decay rate of the least attenuated wave). */
int ri_track_wavenumbers(const ri_track_params *p, double f_hz, double complex s[2],
                         ri_error *err)
{
    if (!s) {
        return ri_error_set(err, RI_ERR_NULL, "wavenumber output is NULL");
    }
    int rc = ri_track_params_check(p, err);
    if (rc == RI_OK) {
        rc = check_frequency(f_hz, err);
    }
    if (rc != RI_OK) {
        return rc;
    }
    struct track_consts tc;
    track_consts_of(p, &tc);
    struct beam bm;
    beam_dynamic(&tc, 2.0 * RI_TRACK_PI * f_hz, &bm);
    double complex x[2];
    if (dispersion_roots(&bm, x) != RI_OK) {
        return ri_error_set(err, RI_ERR_NUMERIC, "track wavenumbers at %g Hz failed", f_hz);
    }
    const double complex s0 = bounded_root(x[0]), s1 = bounded_root(x[1]);
    const int swap = fabs(creal(s1)) < fabs(creal(s0));
    s[0] = swap ? s1 : s0;
    s[1] = swap ? s0 : s1;
    return RI_OK;
}

int ri_track_waves(const ri_track_params *p, ri_track_kind kind, double f_hz,
                   double complex s[2], double complex a[2], ri_error *err)
{
    if (!s || !a) {
        return ri_error_set(err, RI_ERR_NULL, "wave output is NULL");
    }
    int rc = check_model(p, kind, err);
    if (rc == RI_OK) {
        rc = check_frequency(f_hz, err);
    }
    if (rc != RI_OK) {
        return rc;
    }
    struct track_consts tc;
    track_consts_of(p, &tc);
    struct beam bm;
    beam_dynamic(&tc, 2.0 * RI_TRACK_PI * f_hz, &bm);
    if (beam_waves(&bm, kind, s, a) != RI_OK || !isfinite(creal(a[0] + a[1])) ||
        !isfinite(cimag(a[0] + a[1]))) {
        return ri_error_set(err, RI_ERR_NUMERIC, "track waves at %g Hz are not finite", f_hz);
    }
    return RI_OK;
}

/* Returns NAN for invalid parameters or kind (the signature has no error channel). */
double ri_track_static_receptance(const ri_track_params *p, ri_track_kind kind)
{
    if (check_model(p, kind, NULL) != RI_OK) {
        return NAN;
    }
    struct beam bm;
    beam_static(p, &bm);
    double complex alpha;
    if (beam_receptance(&bm, kind, &alpha) != RI_OK) {
        return NAN;
    }
    return creal(alpha);
}
