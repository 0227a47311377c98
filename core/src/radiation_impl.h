/* radiation_impl.h — internals shared by radiation.c (model, band averages, predictions)
 * and radiation_physics.c (the per-frequency quantities of section 5). Private to core. */
#ifndef RAILIMPACT_RADIATION_IMPL_H
#define RAILIMPACT_RADIATION_IMPL_H

#include "railimpact/radiation.h"

#define RI_RAD_PI 3.14159265358979323846
#define RI_RAD_DB_PER_NEPER 8.685889638065037 /* 20 lg e */

/* Everything that depends on frequency only, at one frequency, for a roughness of 1 m rms
 * (powers in W; scale by R^2). "semi": pinned joint (two semi-infinite rails, eq. (A17));
 * "inf": continuous track. */
typedef struct ri_rad_point {
    double C1sq;     /* |C1|^2, eq. (10) */
    double C1C2sq;   /* |C1 C2|^2, eqs (10, 11) */
    double inv_beta; /* 1 / |Re s_0|, m: the rail's effective radiating length */
    double sigma_rail, sigma_sleeper;
    double W_rail_semi, W_sleeper_semi;
    double W_rail_inf, W_sleeper_inf;
} ri_rad_point;

/* Evaluates *pt at f_hz for configuration c (already checked) with contact receptance
 * alpha_C (m/N). RI_ERR_NUMERIC if a receptance or wavenumber is not finite. */
int ri_rad_point_eval(const ri_radiation_config *c, double alpha_C, double f_hz,
                      ri_rad_point *pt, ri_error *err);

/* Radiation ratio of a 2-D circular cylinder in rigid-body translation, ka = k a > 0:
 * sigma_1 = 2 / (pi ka |H_1'(ka)|^2) (relative to the mean-square NORMAL velocity). */
double ri_rad_sigma_cylinder(double ka);

/* Radiation ratio of a baffled circular piston, ka = k a > 0: 1 - J_1(2ka)/(ka). */
double ri_rad_sigma_piston(double ka);

#endif
