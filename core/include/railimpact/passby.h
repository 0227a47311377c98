/* railimpact/passby.h — the pass-by level of a train at a receiver beside the track (EU noise
 * TSI / ISO 3095 position: 7.5 m from the track centre, 1.2 m above the rail head), with and
 * without a joint at the receiver. Formulas and assumptions: docs/passby.md.
 *
 *   rolling noise  a moving incoherent line source along the train, uniform per metre:
 *                  W' = (number of axles) W_axle / L_train;
 *   the joint      one point source at the joint (at the receiver's foot point), each axle
 *                  radiating its impact sound energy E_axle when it passes (t_k = a_k / V),
 *                  impulsively (its duration << the 125 ms time constant);
 *   propagation    free field, p^2 = rho c W D / (4 pi r^2); CNOSSOS-EU directivity of
 *                  source A: horizontal 10 lg(0.01 + 0.99 sin^2 phi), vertical
 *                  (40/3)[(2/3) sin 2psi - sin psi] lg((f_c + 600)/200) for psi > 0.
 *
 * The line source's geometry is taken in the slant plane through the track and the
 * receiver: slant distance d = sqrt(D^2 + (h_r - h_s)^2), sin phi = d / sqrt(d^2 + x^2), and
 * the elevation psi = atan((h_r - h_s)/D) the same for every element. Time t = 0 when the
 * train's front passes the receiver; T_p = L_train / V. SI inside; levels dB re 20 uPa,
 * A-weighted over the bands given. Re-entrant; results into caller storage. */
#ifndef RAILIMPACT_PASSBY_H
#define RAILIMPACT_PASSBY_H

#include <stddef.h>

#include "railimpact/spectrum.h"
#include "railimpact/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RI_PASSBY_DISTANCE_DEFAULT 7.5       /* m from the track centre */
#define RI_PASSBY_HEIGHT_DEFAULT 1.2         /* m above the rail head */
#define RI_PASSBY_SOURCE_HEIGHT_DEFAULT 0.05 /* m above the rail head: CNOSSOS-EU source A */
#define RI_PASSBY_TAU_F 0.125                /* s: time weighting F (IEC 61672-1) */

typedef struct ri_passby_config {
    double V;             /* train speed, m/s (> 0) */
    double distance;      /* D, m, horizontal from the track centre (> 0) */
    double height;        /* h_r, m above the rail head */
    double source_height; /* h_s, m above the rail head */
    double length;        /* train length L_train, m (> 0) */
    const double *axle_x; /* n_axles positions behind the train's front, m, in [0, length];
                           * borrowed */
    size_t n_axles;
    double fs;    /* time grid of the L_AF history, Hz (default 2000 if 0) */
    double rho_c; /* characteristic impedance of air, Pa s/m (default 1.21 x 343 if 0) */
} ri_passby_config;

void ri_passby_config_default(ri_passby_config *c);

/* Per band i of r: rolling sound power per axle L_W (dB re 1e-12 W; NaN or -inf: none) and
 * the joint's sound energy per axle passage L_E (dB re 1e-12 J; NaN or -inf: none). */
typedef struct ri_passby_sources {
    ri_band_range bands;
    double L_W_roll_axle[RI_BANDS_N];
    double L_E_joint_axle[RI_BANDS_N];
} ri_passby_sources;

typedef struct ri_passby_result {
    double T_p;                             /* s */
    double LAeq_Tp, LAFmax;                 /* dB(A), with the joint */
    double LAeq_Tp_rolling, LAFmax_rolling; /* dB(A), without it */
} ri_passby_result;

/* The pass-by levels. RI_ERR_INPUT (message names the quantity), RI_ERR_NOMEM. */
int ri_passby(const ri_passby_config *c, const ri_passby_sources *s, ri_passby_result *res,
              ri_error *err);

/* The vertical directivity of CNOSSOS-EU source A at elevation psi (rad) and band centre
 * f_c (Hz), dB; 0 for psi <= 0. */
double ri_passby_vertical_directivity(double psi, double f_c);

/* The line-source integral of the horizontal directivity at slant distance d (m) from
 * element x = -inf to x: int (0.01 + 0.99 sin^2 phi) / (d^2 + x^2) dx, 1/m (closed form). */
double ri_passby_line_integral(double x, double d);

#ifdef __cplusplus
}
#endif
#endif
