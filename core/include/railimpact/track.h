/* railimpact/track.h — track receptances (Appendix A) and the rational model of eq. (5).
 *
 * The track is a Timoshenko beam on a continuous spring–mass–spring foundation
 * (pad k_p, sleeper mass m_s, ballast k_b, all per unit length). Loss factors enter
 * as complex stiffness: E(1 + i eta_r), G(1 + i eta_r), k_p(1 + i eta_p), k_b(1 + i eta_b).
 * Time convention e^{+i omega t}; receptance = displacement / force, m/N. */
#ifndef RAILIMPACT_TRACK_H
#define RAILIMPACT_TRACK_H

#include <complex.h>

#include "railimpact/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ri_track_params {
    double E;      /* Young's modulus of rail, N/m^2 */
    double G;      /* shear modulus, N/m^2 */
    double rho;    /* density, kg/m^3 */
    double eta_r;  /* rail loss factor */
    double A;      /* cross-section area, m^2 */
    double I_area; /* area moment of inertia I of the paper, m^4 (not named I: <complex.h>
                    * defines I as the imaginary unit, which made `double I;` a syntax error) */
    double kappa;  /* shear coefficient */
    double k_p;    /* pad stiffness per unit length, N/m^2 */
    double eta_p;  /* pad loss factor */
    double m_s;    /* sleeper mass per unit length (half sleeper, per rail), kg/m */
    double k_b;    /* ballast stiffness per unit length, N/m^2 */
    double eta_b;  /* ballast loss factor */
} ri_track_params;

/* Table 1 of Wu & Thompson (2003). */
void ri_track_params_table1(ri_track_params *p);
int ri_track_params_check(const ri_track_params *p, ri_error *err);

typedef enum ri_track_kind {
    RI_TRACK_JOINTED = 0, /* two semi-infinite beams pinned at the joint, eq. (A17) incl. 1/2 */
    RI_TRACK_INFINITE = 1 /* infinite beam, force at z = 0 */
} ri_track_kind;

/* Point receptance at frequency f_hz > 0 (m/N). */
int ri_track_receptance(const ri_track_params *p, ri_track_kind kind, double f_hz,
                        double complex *alpha, ri_error *err);

/* Static (0 Hz) point receptance of the same model, m/N (foundation k_p k_b/(k_p+k_b)). */
double ri_track_static_receptance(const ri_track_params *p, ri_track_kind kind);

/* Wavenumbers of the infinite track at f_hz > 0 (added for the radiation module): the two
 * roots s of det(A8) = 0 with Re s <= 0 (waves e^{s z} bounded towards +z), ordered so that
 * s[0] is the least attenuated (|Re s[0]| <= |Re s[1]|), 1/m. A wave's decay rate is
 * 20 lg(e) |Re s| = 8.686 |Re s| dB/m. */
int ri_track_wavenumbers(const ri_track_params *p, double f_hz, double complex s[2],
                         ri_error *err);

/* The waves behind the point receptance of kind at f_hz > 0: along one rail end (jointed:
 * each of the two ends at the joint, carrying F/2) or one half of the infinite rail, the
 * rail displacement per unit contact force is u(z)/F = a[0] e^{s[0] z} + a[1] e^{s[1] z}
 * for z >= 0 away from the contact (m/N; s in 1/m, Re s < 0, unordered). The same on the
 * other side (z -> -z), and a[0] + a[1] equals ri_track_receptance. */
int ri_track_waves(const ri_track_params *p, ri_track_kind kind, double f_hz,
                   double complex s[2], double complex a[2], ri_error *err);

/* Log-spaced frequencies of ri_rational_compare (its report is computed on them). */
#define RI_RATIONAL_COMPARE_N 1000

/* eq. (5): H_r(s) = (b1 s^3 + b2 s^2 + b3 s + b4) / (s^4 + a1 s^3 + a2 s^2 + a3 s + a4). */
typedef struct ri_rational {
    double a[4]; /* a1..a4 */
    double b[4]; /* b1..b4 */
} ri_rational;

/* The paper's published coefficients for Table 1's jointed track. */
void ri_rational_wu_thompson_2003(ri_rational *h);

double complex ri_rational_eval(const ri_rational *h, double complex s);

/* Poles p[k] and residues res[k] of H_r: H_r(s) = sum_k res[k] / (s - p[k]).
 * RI_ERR_UNSTABLE if a pole has Re >= 0; RI_ERR_INPUT if poles are repeated. */
int ri_rational_modes(const ri_rational *h, double complex p[4], double complex res[4],
                      ri_error *err);

typedef struct ri_fit_report {
    double f_lo, f_hi; /* band of the comparison, Hz */
    double max_err_db; /* max over the band of |20 lg |H_fit / H_full|| */
    double f_max_err;  /* frequency of that maximum, Hz */
    double rms_err_db; /* rms of the dB error over log-spaced frequencies */
    double max_phase_err_deg;
} ri_fit_report;

/* Compares h with the full model of kind RI_TRACK_JOINTED over [f_lo, f_hi]. */
int ri_rational_compare(const ri_rational *h, const ri_track_params *p, double f_lo,
                        double f_hi, ri_fit_report *rep, ri_error *err);

/* The comparison behind ri_rational_compare, frequency by frequency: its
 * RI_RATIONAL_COMPARE_N log-spaced frequencies f over [f_lo, f_hi] (Hz), the full jointed
 * receptance H_full (Appendix A, A17) and the model H_fit = h(i 2 pi f), m/N; caller storage.
 * The report of ri_rational_compare is exactly the maximum / rms over these values. */
int ri_rational_compare_curve(const ri_rational *h, const ri_track_params *p, double f_lo,
                              double f_hi, double f[RI_RATIONAL_COMPARE_N],
                              double complex H_full[RI_RATIONAL_COMPARE_N],
                              double complex H_fit[RI_RATIONAL_COMPARE_N], ri_error *err);

/* Fits eq. (5) to the jointed-track receptance over [f_lo, f_hi] (default 50–5000 Hz),
 * with all poles stable. Fills *h and, if rep != NULL, the comparison report. */
int ri_rational_fit(const ri_track_params *p, double f_lo, double f_hi, ri_rational *h,
                    ri_fit_report *rep, ri_error *err);

#ifdef __cplusplus
}
#endif
#endif
