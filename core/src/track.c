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
 * (symmetry: phi(0) = 0, each half carries F/2), and the static limit. */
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

void ri_track_logspace(double f_lo, double f_hi, size_t n, double *f)
{
    const double r = log(f_hi / f_lo);
    for (size_t i = 0; i < n; i++) {
        f[i] = f_lo * exp(r * (double)i / (double)(n - 1));
    }
    f[n - 1] = f_hi;
}

/* Coefficients of eq. (A8) at one frequency (complex stiffness). */
struct beam {
    double complex EI, GAk; /* bending and shear stiffness, E* I and G* A kappa */
    double complex P;       /* k_f - rho A w^2 */
    double complex Q;       /* G* A kappa - rho I w^2 */
    double rhoIw2;          /* rho I w^2 */
};

/* eq. (A5), with k_p* = k_p(1 + i eta_p), k_b* = k_b(1 + i eta_b). */
static double complex foundation_stiffness(const ri_track_params *p, double omega)
{
    const double complex kp = p->k_p * (1.0 + I * p->eta_p);
    const double complex kb = p->k_b * (1.0 + I * p->eta_b);
    const double msw2 = p->m_s * omega * omega;
    return kp * (kb - msw2) / (kp + kb - msw2);
}

static void beam_dynamic(const ri_track_params *p, double omega, struct beam *b)
{
    const double w2 = omega * omega;
    b->EI = p->E * (1.0 + I * p->eta_r) * p->I_area;
    b->GAk = p->G * (1.0 + I * p->eta_r) * p->A * p->kappa;
    b->rhoIw2 = p->rho * p->I_area * w2;
    b->P = foundation_stiffness(p, omega) - p->rho * p->A * w2;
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
    double complex d = csqrt(b * b - 4.0 * a * c);
    if (creal(conj(b) * d) < 0.0) {
        d = -d;
    }
    const double complex q = -0.5 * (b + d);
    if (q == 0.0) {
        return RI_ERR_NUMERIC;
    }
    x[0] = q / a;
    x[1] = c / q;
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
    return -csqrt(x);
}

static void wave_shape(const struct beam *bm, double complex x, struct wave *w)
{
    const double complex s = bounded_root(x);
    const double complex r1a = bm->P - bm->GAk * x, r1b = bm->GAk * s;
    const double complex r2a = -bm->GAk * s, r2b = bm->Q - bm->EI * x;
    w->s = s;
    if (cabs(r1a) + cabs(r1b) >= cabs(r2a) + cabs(r2b)) {
        /* row 1 of (A8): (U, Phi) = (GAk s, GAk s^2 - P); s U - Phi = P exactly */
        w->U = r1b;
        w->Phi = -r1a;
        w->shear = bm->P;
    } else {
        /* row 2 of (A8) (the choice of (A11)): (U, Phi) = (Q - EI s^2, GAk s);
         * s U - Phi = -s (rho I w^2 + EI s^2) since Q - GAk = -rho I w^2 */
        w->U = r2b;
        w->Phi = -r2a;
        w->shear = -s * (bm->rhoIw2 + bm->EI * x);
    }
    const double m = fmax(cabs(w->U), cabs(w->Phi));
    w->U /= m;
    w->Phi /= m;
    w->shear /= m;
}

/* Solves m c = r (2x2) by row equilibration and partial pivoting. */
static int solve2(double complex m[2][2], double complex r[2], double complex c[2])
{
    for (int i = 0; i < 2; i++) {
        const double sc = fmax(cabs(m[i][0]), cabs(m[i][1]));
        if (!(sc > 0.0)) {
            return RI_ERR_NUMERIC;
        }
        m[i][0] /= sc;
        m[i][1] /= sc;
        r[i] /= sc;
    }
    const int p = cabs(m[1][0]) > cabs(m[0][0]);
    const int o = 1 - p;
    if (m[p][0] == 0.0) {
        return RI_ERR_NUMERIC;
    }
    const double complex l = m[o][0] / m[p][0];
    const double complex u11 = m[o][1] - l * m[p][1];
    if (cabs(u11) <= 16.0 * DBL_EPSILON * fmax(cabs(m[o][1]), cabs(l * m[p][1]))) {
        return RI_ERR_NUMERIC; /* singular to working precision */
    }
    c[1] = (r[o] - l * r[p]) / u11;
    c[0] = (r[p] - m[p][1] * c[1]) / m[p][0];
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
    r[1] = -((kind == RI_TRACK_JOINTED) ? F : 0.5 * F) / bm->GAk;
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

/* Parameters, kind and frequency of a point evaluation. */
static int check_point(const ri_track_params *p, ri_track_kind kind, double f_hz, ri_error *err)
{
    const int rc = ri_track_params_check(p, err);
    if (rc != RI_OK) {
        return rc;
    }
    if (!kind_valid(kind)) {
        return ri_error_set(err, RI_ERR_INPUT, "track kind %d is unknown", (int)kind);
    }
    if (!isfinite(f_hz) || !(f_hz > 0.0)) {
        return ri_error_set(err, RI_ERR_INPUT, "frequency must be finite and > 0 (got %g Hz)",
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
    const int rc = check_point(p, kind, f_hz, err);
    if (rc != RI_OK) {
        return rc;
    }
    struct beam bm;
    beam_dynamic(p, 2.0 * RI_TRACK_PI * f_hz, &bm);
    if (beam_receptance(&bm, kind, alpha) != RI_OK) {
        return ri_error_set(err, RI_ERR_NUMERIC, "track receptance at %g Hz is not finite",
                            f_hz);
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
    const int rc = ri_track_params_check(p, err);
    if (rc != RI_OK) {
        return rc;
    }
    if (!isfinite(f_hz) || !(f_hz > 0.0)) {
        return ri_error_set(err, RI_ERR_INPUT, "frequency must be finite and > 0 (got %g Hz)",
                            f_hz);
    }
    struct beam bm;
    beam_dynamic(p, 2.0 * RI_TRACK_PI * f_hz, &bm);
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
    const int rc = check_point(p, kind, f_hz, err);
    if (rc != RI_OK) {
        return rc;
    }
    struct beam bm;
    beam_dynamic(p, 2.0 * RI_TRACK_PI * f_hz, &bm);
    if (beam_waves(&bm, kind, s, a) != RI_OK || !isfinite(creal(a[0] + a[1])) ||
        !isfinite(cimag(a[0] + a[1]))) {
        return ri_error_set(err, RI_ERR_NUMERIC, "track waves at %g Hz are not finite", f_hz);
    }
    return RI_OK;
}

/* Returns NAN for invalid parameters or kind (the signature has no error channel). */
double ri_track_static_receptance(const ri_track_params *p, ri_track_kind kind)
{
    if (ri_track_params_check(p, NULL) != RI_OK || !kind_valid(kind)) {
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
