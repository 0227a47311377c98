/* railimpact/forces.h — what track engineers read off an impact force history: the P1 and
 * P2 forces, and the P2 force of Jenkins et al. (1974) beside them. Formulas, the
 * extraction and its reasoning: docs/forces.md.
 *
 *   P1: the high-frequency contact peak in the first fraction of a millisecond (the rail
 *       mass on the Hertz spring, ~1 kHz and above).
 *   P2: the lower-frequency peak some milliseconds later, the unsprung mass bouncing on
 *       the track stiffness, f_2 = (1/2 pi) sqrt(K_t / (M_u + M_t)) (tens of Hz).
 *
 * Jenkins, Stephenson, Clayton, Morland & Lyon, "The effect of track and vehicle
 * parameters on wheel/rail vertical dynamic forces", Railway Engineering Journal 3 (1974):
 *
 *   P2 = P0 + 2 alpha V sqrt(M_u/(M_u+M_t)) [1 - C_t pi / (4 sqrt(K_t (M_u+M_t)))]
 *        sqrt(K_t M_u)
 *
 * P0 static wheel load (N), 2 alpha total dip angle (rad), V speed (m/s), M_u unsprung mass
 * per wheel (kg), M_t, K_t, C_t the equivalent track mass (kg), stiffness (N/m) and
 * damping (N s/m) per wheel. SI throughout; every function is re-entrant, results go
 * into caller storage. */
#ifndef RAILIMPACT_FORCES_H
#define RAILIMPACT_FORCES_H

#include <stddef.h>

#include "railimpact/status.h"
#include "railimpact/track.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Equivalent single-degree-of-freedom track of Jenkins' formula, from a receptance. */
typedef struct ri_jenkins_track {
    double K_t; /* N/m: static stiffness 1 / H(0) */
    double M_t; /* kg: (K_t - Re D(w_2)) / w_2^2, D = 1 / H the dynamic stiffness */
    double C_t; /* N s/m: Im D(w_2) / w_2 */
    double f_2; /* Hz: w_2 / (2 pi), w_2 = sqrt(K_t / (M_u + M_t)) (the P2 frequency) */
} ri_jenkins_track;

/* The equivalent track of the eq. (5) receptance h for unsprung mass M_u (kg): K_t, M_t, C_t
 * match the dynamic stiffness 1/h(i w) = K_t - M_t w^2 + i w C_t at w = 0 (real part) and at
 * the P2 frequency w_2 it gives with M_u (fixed point, converged to 1e-12). RI_ERR_INPUT for
 * a non-positive static receptance or M_u; RI_ERR_NUMERIC if the fixed point fails (M_t
 * would be <= -M_u). */
int ri_jenkins_track_of(const ri_rational *h, double M_u, ri_jenkins_track *t, ri_error *err);

typedef struct ri_jenkins_input {
    double P0;        /* static wheel load, N */
    double two_alpha; /* total dip angle 2 alpha, rad (>= 0) */
    double V;         /* speed, m/s */
    double M_u;       /* unsprung mass per wheel, kg */
    ri_jenkins_track track;
} ri_jenkins_input;

/* The Jenkins P2 force (N); NaN for non-finite or non-positive input. */
double ri_p2_jenkins(const ri_jenkins_input *in);

typedef struct ri_p1p2 {
    double P1, t1; /* N, s: maximum of the unfiltered force at t <= t2 */
    double P2, t2; /* N, s: maximum of the low-passed force */
} ri_p1p2;

/* P1 and P2 from a uniformly sampled contact force f[i] at t0 + i dt (N, s), static load W:
 * the dynamic force f - W is low-pass filtered without phase shift (a 4th-order Butterworth
 * of cut-off f_c, bilinear transform at the record's rate with the cut-off pre-warped, run
 * forwards and backwards: amplitude gain |H|^2 = 1 / (1 + (f/f_c)^8); f_c in Hz,
 * 0 < f_c < 0.25 / dt); P2 is the maximum of W + the filtered force over the record's
 * samples, P1 the maximum of the unfiltered force at or before the sample of P2 (both
 * refined between samples by a parabola). The record must start at rest (f = W before t0:
 * the forward pass starts from zero state); after its end it is taken as f = W for ever
 * (the backward pass starts from the closed form of the forward filter's zero-input tail).
 * The filter is evaluated block-exactly (ri_p1p2_extract_at with block = 0). RI_ERR_INPUT
 * for bad arguments, RI_ERR_NOMEM. */
int ri_p1p2_extract(const double *f, size_t n, double t0, double dt, double W, double f_c,
                    ri_p1p2 *out, ri_error *err);

/* ri_p1p2_extract for a record whose maximum is known more exactly than its samples give it
 * (the simulator's located peak peak_f at peak_t, ri_sim_result): if peak_t <= t2, P1 and t1
 * are that peak and the record is not scanned for them; otherwise as ri_p1p2_extract. */
int ri_p1p2_extract_peak(const double *f, size_t n, double t0, double dt, double W, double f_c,
                         double peak_t, double peak_f, ri_p1p2 *out, ri_error *err);

/* ri_p1p2_extract with the evaluation chosen. block >= 2: the same filter evaluated block by
 * block, exactly (to rounding) the step-by-step result: its state-space form propagated
 * over blocks of `block` samples by precomputed block operators (8 multiply-adds per input
 * sample), the output known at one sample per block, and stepped sample by sample only
 * through the blocks around the maximum (docs/forces.md). block = 0: a block length of
 * 1 / (8 f_c dt) samples, 2 ... 64. block = 1: the step-by-step filter over the record
 * padded with 8 periods of 1/f_c of zeros (the method before issue 10: the reference).
 * RI_ERR_INPUT also for block > 64. */
int ri_p1p2_extract_at(const double *f, size_t n, double t0, double dt, double W, double f_c,
                       size_t block, ri_p1p2 *out, ri_error *err);

/* The cut-off used for P2 by the API: 2 f_2, which passes the P2 oscillation (gain
 * 1/(1 + 2^-8) = 0.996) and rejects the P1 band (>= 20 f_2 for the tracks of the paper: gain
 * < 1e-5). */
#define RI_P2_CUTOFF_FACTOR 2.0

#ifdef __cplusplus
}
#endif
#endif
