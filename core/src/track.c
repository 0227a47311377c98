/* track.c — the track of Appendix A: a Timoshenko beam on a continuous
 * spring–mass–spring foundation, and its point receptances.
 *
 * Design: the parameters are checked once (ri_track_params_check) against wide
 * physical ranges; the receptance code then works in complex stiffness (loss
 * factors as k(1 + i eta)) and time convention e^{+i omega t}. */
#include "railimpact/track.h"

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
