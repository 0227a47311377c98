/* radiation_impl.h — internals shared by radiation.c (model, band averages, predictions)
 * and radiation_physics.c (the per-frequency quantities of section 5). Private to core. */
#ifndef RAILIMPACT_RADIATION_IMPL_H
#define RAILIMPACT_RADIATION_IMPL_H

#include <complex.h>
#include <stddef.h>

#include "railimpact/radiation.h"

#define RI_RAD_PI 3.14159265358979323846
#define RI_RAD_DB_PER_NEPER 8.685889638065037 /* 20 lg e */

/* Everything that depends on frequency only, at one frequency, for a roughness of 1 m rms
 * (powers in W; scale by R^2). "semi": pinned joint (two semi-infinite rails, eq. (A17));
 * "inf": continuous track. */
typedef struct ri_rad_point {
    double C1sq;          /* |C1|^2, eq. (10) */
    double C1C2sq;        /* |C1 C2|^2, eqs (10, 11) */
    double inv_beta;      /* 1 / |Re s_0|, m: decay length of the least attenuated wave */
    double L_semi, L_inf; /* int |u(x)|^2 dx / |u(0)|^2 over both sides, m (two waves) */
    double sigma_rail;    /* 2.5-D ratio of the rail, continuous track */
    double sigma_rail_2d; /* 2-D cylinder ratio at k a (the bending wavenumber ignored) */
    double sigma_sleeper;
    double W_rail_semi, W_sleeper_semi;
    double W_rail_inf, W_sleeper_inf;
} ri_rad_point;

/* Evaluates *pt at f_hz for configuration c (already checked) with contact receptance
 * alpha_C (m/N). RI_ERR_NUMERIC if a receptance or wavenumber is not finite. */
int ri_rad_point_eval(const ri_radiation_config *c, double alpha_C, double f_hz,
                      ri_rad_point *pt, ri_error *err);

/* Two-wave field u(z) = sum_j a_j e^{s_j |z|} (Re s_j < 0) on both sides of the contact:
 * int_{-inf}^{inf} |u|^2 dz = 2 sum_jk -a_j conj(a_k) / (s_j + conj s_k), closed form. */
double ri_rad_wave_energy(const double complex s[2], const double complex a[2]);

/* 2.5-D radiation ratio of a cylinder of radius `radius` carrying each of the n_fields <= 2
 * two-wave fields a[f] (same wavenumbers s) at acoustic wavenumber k:
 *   sigma = (1/2pi) int_{|kappa|<k} |U(kappa)|^2 sigma_1(a sqrt(k^2 - kappa^2)) k/sqrt(..)
 *           dkappa / int |u|^2 dz,
 * U the Fourier transform of u; the subsonic part |kappa| > k radiates no power. Gauss-
 * Legendre on sub-intervals around each wave's peak. RI_ERR_INPUT if n_fields > 2. */
int ri_rad_sigma_rail(const double complex s[2], const double complex *const a[],
                      size_t n_fields, double k, double radius, double *sigma);

/* Radiation ratio of a 2-D circular cylinder in rigid-body translation, ka = k a > 0:
 * sigma_1 = 2 / (pi ka |H_1'(ka)|^2) (relative to the mean-square NORMAL velocity). */
double ri_rad_sigma_cylinder(double ka);

/* Radiation ratio of a baffled circular piston, ka = k a > 0: 1 - J_1(2ka)/(ka). */
double ri_rad_sigma_piston(double ka);

#endif
