/* radiation_physics.c — per-frequency quantities of the radiation stage (section 5).
 *
 * At one frequency: the joint corrections C1, C2 (eqs 10, 11) from the wheel (eq. 6), the
 * linearised contact and the Appendix A receptances; and the physics track model: contact
 * force from the roughness (eq. 8), rail velocity at the contact, the rail's effective
 * radiating length 1/beta from the least attenuated wave, a 2-D cylinder radiation ratio for
 * the rail, sleeper velocity through pad and ballast (eq. A3) and a baffled-piston radiation
 * ratio for the sleeper. Formulas and validity: docs/radiation.md §3.
 *
 * Bessel functions j0, j1, y0, y1 are the XSI ones of <math.h> (hence _XOPEN_SOURCE). */
#define _XOPEN_SOURCE 700

#include <complex.h>
#include <math.h>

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
    double complex aW, a_semi, a_inf, s[2];
};

static int receptances_eval(const ri_radiation_config *c, double f_hz, struct receptances *r,
                            ri_error *err)
{
    const double omega = 2.0 * RI_RAD_PI * f_hz;
    r->aW = ri_wheel_receptance(&c->wheel, omega);
    int rc = ri_track_receptance(&c->track, RI_TRACK_JOINTED, f_hz, &r->a_semi, err);
    if (rc == RI_OK) {
        rc = ri_track_receptance(&c->track, RI_TRACK_INFINITE, f_hz, &r->a_inf, err);
    }
    if (rc == RI_OK) {
        rc = ri_track_wavenumbers(&c->track, f_hz, r->s, err);
    }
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
    /* int |v(x)|^2 dx over both sides of the contact = v(0)^2 / beta (one rail end on each
     * side at a joint, each carrying v(0): the same 1/beta) */
    pt->inv_beta = 1.0 / fabs(creal(r.s[0]));

    const ri_radiation_physics *ph = &c->phys;
    const double k = omega / ph->c0;
    const double rc0 = ph->rho0 * ph->c0;
    /* rail: W' = rho0 c0 sigma_1 (pi a) v_rms^2 (2-D cylinder in translation) */
    pt->sigma_rail = ri_rad_sigma_cylinder(k * ph->rail_radius);
    const double rail = rc0 * pt->sigma_rail * RI_RAD_PI * ph->rail_radius * pt->inv_beta;
    /* sleeper (half per rail): area S_s per spacing d, piston of equal area */
    const double S_s = 0.5 * ph->sleeper_length * ph->sleeper_width;
    pt->sigma_sleeper = ri_rad_sigma_piston(k * sqrt(S_s / RI_RAD_PI));
    const double Ts2 = pow(cabs(sleeper_transmission(&c->track, omega)), 2.0);
    const double sleeper =
        rc0 * pt->sigma_sleeper * (S_s / c->sleeper_spacing) * Ts2 * pt->inv_beta;

    pt->W_rail_semi = rail * Y2_semi;
    pt->W_rail_inf = rail * Y2_inf;
    pt->W_sleeper_semi = sleeper * Y2_semi;
    pt->W_sleeper_inf = sleeper * Y2_inf;
    if (!isfinite(pt->C1sq) || !isfinite(pt->C1C2sq) || !isfinite(pt->W_rail_semi) ||
        !isfinite(pt->W_sleeper_semi) || !isfinite(pt->W_rail_inf) ||
        !isfinite(pt->W_sleeper_inf)) {
        return ri_error_set(err, RI_ERR_NUMERIC, "radiation quantities at %g Hz are not finite",
                            f_hz);
    }
    return RI_OK;
}
