/* radiation_physics.c — per-frequency quantities of the radiation stage (section 5).
 *
 * At one frequency: the joint corrections C1, C2 (eqs 10, 11) from the wheel (eq. 6), the
 * linearised contact and the Appendix A receptances; and the physics track model: contact
 * force from the roughness (eq. 8), the rail's two-wave displacement field (Appendix A),
 * its mean-square velocity integrated along the rail in closed form (both waves and their
 * cross term), a 2.5-D cylinder radiation ratio for the rail (the 2-D ratio at the
 * transverse wavenumber sqrt(k^2 - kappa^2), weighted by the rail's wavenumber spectrum:
 * no far field from the subsonic part, the coincidence region handled exactly), sleeper
 * velocity through pad and ballast (eq. A3) and a baffled-piston radiation ratio for the
 * sleeper. Formulas and validity: docs/radiation.md §3.
 *
 * Bessel functions j0, j1, y0, y1 are the XSI ones of <math.h> (hence _XOPEN_SOURCE). */
#define _XOPEN_SOURCE 700

#include <complex.h>
#include <math.h>
#include <stdlib.h>

#include "radiation_impl.h"

/* |H_1'(x)|^2 with H_1' = H_0 - H_1 / x (either kind). */
static double hankel1_prime_sq(double x)
{
    const double jp = j0(x) - j1(x) / x;
    const double yp = y0(x) - y1(x) / x;
    return jp * jp + yp * yp;
}

double ri_rad_sigma_cylinder(double ka)
{
    if (!(ka > 0.0)) {
        return 0.0;
    }
    if (ka < 1e-3) {
        return 0.5 * RI_RAD_PI * ka * ka * ka; /* small-ka limit, avoids y0/y1 overflow */
    }
    return 2.0 / (RI_RAD_PI * ka * hankel1_prime_sq(ka));
}

double ri_rad_sigma_piston(double ka)
{
    if (!(ka > 0.0)) {
        return 0.0;
    }
    if (ka < 1e-4) {
        return 0.5 * ka * ka; /* 1 - J1(2x)/x = x^2/2 - x^4/6 + ... */
    }
    return 1.0 - j1(2.0 * ka) / ka;
}

static int finite_c(double complex z)
{
    return isfinite(creal(z)) && isfinite(cimag(z));
}

/* Receptances at omega: wheel (eq. 6), rail (semi-infinite jointed, infinite), wavenumbers. */
struct receptances {
    double complex aW, a_semi, a_inf;
    double complex s[2];   /* wavenumbers, s[0] the least attenuated */
    double complex s_w[2]; /* the same roots in the order of a_semi_w, a_inf_w */
    double complex a_semi_w[2], a_inf_w[2]; /* wave amplitudes, m/N (ri_track_waves) */
};

static int receptances_eval(const ri_radiation_config *c, double f_hz, struct receptances *r,
                            ri_error *err)
{
    const double omega = 2.0 * RI_RAD_PI * f_hz;
    r->aW = ri_wheel_receptance(&c->wheel, omega);
    double complex s_inf[2];
    int rc = ri_track_waves(&c->track, RI_TRACK_JOINTED, f_hz, r->s_w, r->a_semi_w, err);
    if (rc == RI_OK) {
        rc = ri_track_waves(&c->track, RI_TRACK_INFINITE, f_hz, s_inf, r->a_inf_w, err);
    }
    if (rc == RI_OK) {
        rc = ri_track_wavenumbers(&c->track, f_hz, r->s, err);
    }
    r->a_semi = r->a_semi_w[0] + r->a_semi_w[1];
    r->a_inf = r->a_inf_w[0] + r->a_inf_w[1];
    if (rc != RI_OK) {
        return rc;
    }
    if (!finite_c(r->aW) || !(fabs(creal(r->s[0])) > 0.0)) {
        return ri_error_set(err, RI_ERR_NUMERIC, "wheel receptance or rail decay at %g Hz",
                            f_hz);
    }
    return RI_OK;
}

/* Sleeper/rail displacement ratio from (A3): u_s / u = k_p* / (k_p* + k_b* - m_s w^2). */
static double complex sleeper_transmission(const ri_track_params *p, double omega)
{
    const double complex kp = p->k_p * (1.0 + I * p->eta_p);
    const double complex kb = p->k_b * (1.0 + I * p->eta_b);
    return kp / (kp + kb - p->m_s * omega * omega);
}

double ri_rad_wave_energy(const double complex s[2], const double complex a[2])
{
    /* int_0^inf a_j conj(a_k) e^{(s_j + conj s_k) z} dz = -a_j conj(a_k) / (s_j + conj s_k)
     * (Re(s_j + conj s_k) < 0); twice for the two sides */
    double e = 0.0;
    for (int j = 0; j < 2; j++) {
        for (int k = 0; k < 2; k++) {
            e += creal(-a[j] * conj(a[k]) / (s[j] + conj(s[k])));
        }
    }
    return 2.0 * e;
}

/* Fourier transform of the symmetric field sum_j a_j e^{s_j |z|} at wavenumber kappa:
 * int e^{s|z|} e^{-i kappa z} dz = -2 s / (s^2 + kappa^2). */
static double spectrum_sq(const double complex s[2], const double complex a[2], double kappa)
{
    double complex V = 0.0;
    for (int j = 0; j < 2; j++) {
        V += a[j] * (-2.0 * s[j]) / (s[j] * s[j] + kappa * kappa);
    }
    return creal(V * conj(V));
}

#define GL_N 8
static const double gl_x[GL_N] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                  -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                  0.7966664774136267,  0.9602898564975363};
static const double gl_w[GL_N] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                  0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                  0.2223810344533745, 0.1012285362903763};

static int cmp_double(const void *x, const void *y)
{
    const double u = *(const double *)x, v = *(const double *)y;
    return (u > v) - (u < v);
}

/* Break points in theta = asin(kappa / k) of [0, pi/2]: around each wave's peak
 * kappa = |Im s| at distances |Re s| 4^m (m = 0 ... 7) and the peak itself. */
#define BP_PER_WAVE 17
static size_t break_points(const double complex s[2], double k, double *th)
{
    size_t n = 0;
    th[n++] = 0.0;
    th[n++] = 0.5 * RI_RAD_PI;
    for (int j = 0; j < 2; j++) {
        const double peak = fabs(cimag(s[j])), width = fabs(creal(s[j]));
        for (int m = -1; m < 8; m++) {
            const double d = (m < 0) ? 0.0 : width * pow(4.0, m);
            for (int sgn = -1; sgn <= 1; sgn += 2) {
                const double kap = peak + sgn * d;
                if (kap > 0.0 && kap < k && !(m < 0 && sgn > 0)) {
                    th[n++] = asin(kap / k);
                }
            }
        }
    }
    qsort(th, n, sizeof th[0], cmp_double);
    return n;
}

int ri_rad_sigma_rail(const double complex s[2], const double complex *const a[],
                      size_t n_fields, double k, double radius, double *sigma)
{
    /* (1/2 pi) int_{-k}^{k} |V|^2 sigma_1(k_r a) k / k_r dkappa with kappa = k sin(theta),
     * k_r = k cos(theta): (k / pi) int_0^{pi/2} |V(k sin theta)|^2 sigma_1(k a cos theta) */
    double th[2 + 2 * BP_PER_WAVE];
    const size_t n = break_points(s, k, th);
    double num[2] = {0.0, 0.0};
    if (n_fields > 2) {
        return RI_ERR_INPUT;
    }
    for (size_t i = 0; i + 1 < n; i++) {
        const double h = 0.5 * (th[i + 1] - th[i]), mid = 0.5 * (th[i + 1] + th[i]);
        if (!(h > 0.0)) {
            continue;
        }
        for (int q = 0; q < GL_N; q++) {
            const double t = mid + h * gl_x[q];
            const double sig = ri_rad_sigma_cylinder(k * radius * cos(t));
            for (size_t f = 0; f < n_fields; f++) {
                num[f] += h * gl_w[q] * sig * spectrum_sq(s, a[f], k * sin(t));
            }
        }
    }
    for (size_t f = 0; f < n_fields; f++) {
        sigma[f] = (k / RI_RAD_PI) * num[f] / ri_rad_wave_energy(s, a[f]);
    }
    return RI_OK;
}

int ri_rad_point_eval(const ri_radiation_config *c, double alpha_C, double f_hz,
                      ri_rad_point *pt, ri_error *err)
{
    struct receptances r;
    const int rc = receptances_eval(c, f_hz, &r, err);
    if (rc != RI_OK) {
        return rc;
    }
    const double omega = 2.0 * RI_RAD_PI * f_hz;
    const double complex sum_semi = r.aW + alpha_C + r.a_semi; /* eq. (8) denominators */
    const double complex sum_inf = r.aW + alpha_C + r.a_inf;
    const double complex C1 = sum_inf / sum_semi; /* eq. (10) */
    const double complex C2 = r.a_semi / r.a_inf; /* eq. (11) */
    pt->C1sq = creal(C1 * conj(C1));
    pt->C1C2sq = creal(C1 * C2 * conj(C1 * C2));

    /* rail velocity at the contact per unit roughness: v = i w alpha^R F, F = -R / sum */
    const double Y2_semi = omega * omega * pow(cabs(r.a_semi / sum_semi), 2.0);
    const double Y2_inf = omega * omega * pow(cabs(r.a_inf / sum_inf), 2.0);
    /* decay rate of the least attenuated wave (reported; not used in the powers) */
    pt->inv_beta = 1.0 / fabs(creal(r.s[0]));
    /* int |v(x)|^2 dx over both sides of the contact (both rail ends at a joint), per unit
     * |v(0)|^2: the closed-form two-wave integral divided by |alpha^R|^2 */
    pt->L_semi = ri_rad_wave_energy(r.s_w, r.a_semi_w) / pow(cabs(r.a_semi), 2.0);
    pt->L_inf = ri_rad_wave_energy(r.s_w, r.a_inf_w) / pow(cabs(r.a_inf), 2.0);

    const ri_radiation_physics *ph = &c->phys;
    const double k = omega / ph->c0;
    const double rc0 = ph->rho0 * ph->c0;
    /* rail: W' = rho0 c0 sigma (pi a) v_rms^2 (cylinder in translation), sigma the 2.5-D
     * ratio of the rail's own wavenumber spectrum (semi and inf fields share the roots) */
    const double complex *fields[2] = {r.a_semi_w, r.a_inf_w};
    double sig[2];
    if (ri_rad_sigma_rail(r.s_w, fields, 2, k, ph->rail_radius, sig) != RI_OK) {
        return ri_error_set(err, RI_ERR_NUMERIC, "rail radiation ratio at %g Hz", f_hz);
    }
    pt->sigma_rail = sig[1];
    pt->sigma_rail_2d = ri_rad_sigma_cylinder(k * ph->rail_radius);
    const double rail = rc0 * RI_RAD_PI * ph->rail_radius;
    /* sleeper (half per rail): area S_s per spacing d, piston of equal area */
    const double S_s = 0.5 * ph->sleeper_length * ph->sleeper_width;
    pt->sigma_sleeper = ri_rad_sigma_piston(k * sqrt(S_s / RI_RAD_PI));
    const double Ts2 = pow(cabs(sleeper_transmission(&c->track, omega)), 2.0);
    const double sleeper = rc0 * pt->sigma_sleeper * (S_s / c->sleeper_spacing) * Ts2;

    pt->W_rail_semi = rail * sig[0] * pt->L_semi * Y2_semi;
    pt->W_rail_inf = rail * sig[1] * pt->L_inf * Y2_inf;
    pt->W_sleeper_semi = sleeper * pt->L_semi * Y2_semi;
    pt->W_sleeper_inf = sleeper * pt->L_inf * Y2_inf;
    if (!isfinite(pt->C1sq) || !isfinite(pt->C1C2sq) || !isfinite(pt->W_rail_semi) ||
        !isfinite(pt->W_sleeper_semi) || !isfinite(pt->W_rail_inf) ||
        !isfinite(pt->W_sleeper_inf)) {
        return ri_error_set(err, RI_ERR_NUMERIC, "radiation quantities at %g Hz are not finite",
                            f_hz);
    }
    return RI_OK;
}
