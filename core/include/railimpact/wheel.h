/* railimpact/wheel.h — the wheel of eq. (6) and the Hertzian contact of eq. (7). */
#ifndef RAILIMPACT_WHEEL_H
#define RAILIMPACT_WHEEL_H

#include <complex.h>

#include "railimpact/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ri_wheel {
    double M;   /* unsprung mass, kg */
    double K;   /* modal stiffness, N/m */
    double c;   /* damping, N s/m (> 0) */
    double C_H; /* Hertzian constant, N/m^1.5 */
    double r;   /* wheel radius, m (not in the paper: default 0.46) */
} ri_wheel;

/* Table 1 values and r = 0.46 m. */
void ri_wheel_table1(ri_wheel *w);
int ri_wheel_check(const ri_wheel *w, ri_error *err);

/* eq. (6): H_w(omega) = -(K - M w^2 + i w c) / (M w^2 (K + i w c)), m/N, omega > 0. */
double complex ri_wheel_receptance(const ri_wheel *w, double omega);

/* Static Hertzian deflection (W / C_H)^(2/3), m, and the linearised contact stiffness
 * k_H = 3/2 C_H^(2/3) W^(1/3), N/m, at static load W (N). */
double ri_hertz_deflection(const ri_wheel *w, double W);
double ri_hertz_stiffness(const ri_wheel *w, double W);

#ifdef __cplusplus
}
#endif
#endif
