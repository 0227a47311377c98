/* railimpact/radiation.h — sound power of the wheel and the track from the equivalent
 * roughness (section 5, eqs 8–11), the CNOSSOS-EU railway tables, rolling noise from
 * roughness, and the joint as a CNOSSOS-EU impact roughness. Formulas, sources and
 * validity: docs/radiation.md.
 *
 * Bands are those of railimpact/spectrum.h: 24 frequency bands i (50 Hz … 10 kHz) and
 * 35 wavelength bands j (2000 mm … 0.8 mm). Levels: roughness dB re 1 um, sound power
 * dB re 1e-12 W. All sound powers are PER WHEEL (one wheel and its rail, as the paper
 * plots them): the CNOSSOS transfer functions, given per axle, are lowered by 10 lg 2.
 *
 * Ownership: tables are static const (never freed); a ri_radiation_model is created by
 * ri_radiation_model_new, owned by the caller, read-only afterwards (so it may be shared
 * between threads) and released by ri_radiation_model_free; results are plain structs
 * filled into caller storage. Every function is re-entrant. */
#ifndef RAILIMPACT_RADIATION_H
#define RAILIMPACT_RADIATION_H

#include <stddef.h>

#include "railimpact/spectrum.h"
#include "railimpact/status.h"
#include "railimpact/track.h"
#include "railimpact/wheel.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================================ CNOSSOS-EU tables */
/* Directive (EU) 2015/996 Annex II Appendix G as amended by Delegated Directive (EU)
 * 2021/1226; provenance in data/cnossos/PROVENANCE.md. */

typedef enum ri_cnossos_table {
    RI_CNOSSOS_G1A = 0, /* wheel roughness L_r,VEH, 35 wavelength bands */
    RI_CNOSSOS_G1B = 1, /* rail roughness L_r,TR, 35 wavelength bands */
    RI_CNOSSOS_G2 = 2,  /* contact filter A_3, 35 wavelength bands */
    RI_CNOSSOS_G3A = 3, /* track transfer L_H,TR per axle, 24 frequency bands */
    RI_CNOSSOS_G3B = 4, /* vehicle transfer L_H,VEH per axle, 24 frequency bands */
    RI_CNOSSOS_G4 = 5,  /* impact roughness L_R,IMPACT-SINGLE (n_l = 0.01 1/m), 35 bands */
    RI_CNOSSOS_TABLE_COUNT
} ri_cnossos_table;

/* Columns of G-3a (the value AUTO lets ri_radiation_config choose, see below). */
typedef enum ri_cnossos_track {
    RI_CNOSSOS_TRACK_AUTO = -1,
    RI_CNOSSOS_TRACK_MONO_SOFT = 0, /* mono-block sleepers, soft pads */
    RI_CNOSSOS_TRACK_MONO_MEDIUM,
    RI_CNOSSOS_TRACK_MONO_HARD,
    RI_CNOSSOS_TRACK_BI_SOFT, /* bi-block sleepers */
    RI_CNOSSOS_TRACK_BI_MEDIUM,
    RI_CNOSSOS_TRACK_BI_HARD,
    RI_CNOSSOS_TRACK_WOODEN,
    RI_CNOSSOS_TRACK_DIRECT, /* direct fastening on bridges */
    RI_CNOSSOS_TRACK_COUNT
} ri_cnossos_track;

/* Columns of G-3b. */
typedef enum ri_cnossos_wheel_diam {
    RI_CNOSSOS_WHEEL_AUTO = -1,
    RI_CNOSSOS_WHEEL_D920 = 0,
    RI_CNOSSOS_WHEEL_D840,
    RI_CNOSSOS_WHEEL_D680,
    RI_CNOSSOS_WHEEL_D1200,
    RI_CNOSSOS_WHEEL_DIAM_COUNT
} ri_cnossos_wheel_diam;

/* Columns of G-1a. */
typedef enum ri_cnossos_wheel_rough {
    RI_CNOSSOS_WHEEL_CAST_IRON = 0, /* cast-iron tread brakes (c) */
    RI_CNOSSOS_WHEEL_COMPOSITE,     /* composite / sinter tread brakes (k) */
    RI_CNOSSOS_WHEEL_DISC,          /* non-tread (disc) brakes (n) */
    RI_CNOSSOS_WHEEL_ROUGH_COUNT
} ri_cnossos_wheel_rough;

/* Columns of G-1b. */
typedef enum ri_cnossos_rail_rough {
    RI_CNOSSOS_RAIL_E = 0, /* well maintained, EN ISO 3095:2013 limit */
    RI_CNOSSOS_RAIL_M,     /* normally maintained, average network */
    RI_CNOSSOS_RAIL_ROUGH_COUNT
} ri_cnossos_rail_rough;

/* Columns of G-2 (wheel load / wheel diameter). */
typedef enum ri_cnossos_contact {
    RI_CNOSSOS_A3_AUTO = -1,
    RI_CNOSSOS_A3_50KN_360MM = 0,
    RI_CNOSSOS_A3_50KN_680MM,
    RI_CNOSSOS_A3_25KN_920MM,
    RI_CNOSSOS_A3_50KN_920MM,
    RI_CNOSSOS_A3_100KN_920MM,
    RI_CNOSSOS_CONTACT_COUNT
} ri_cnossos_contact;

/* "G-3a" etc.; NULL if t is out of range. */
const char *ri_cnossos_table_name(ri_cnossos_table t);
/* Number of columns of t (G-4: 1); 0 if t is out of range. */
int ri_cnossos_column_count(ri_cnossos_table t);
/* Column name as in the CSV header in data/cnossos ("mono_block_medium_pad"); NULL if out of
 * range. */
const char *ri_cnossos_column_name(ri_cnossos_table t, int col);
/* Column index by name (exact, as ri_cnossos_column_name); RI_ERR_INPUT lists the names. */
int ri_cnossos_column_find(ri_cnossos_table t, const char *name, int *col, ri_error *err);
/* Values of column col of t, dB, static storage; *n (if n != NULL) receives RI_BANDS_N
 * (G-3a, G-3b: index i of spectrum.h) or RI_WAVEBANDS_N (G-1a, G-1b, G-2, G-4: index j).
 * NULL if out of range. G-1a is printed on 1000 … 0.8 mm; its 2000, 1600, 1250 mm bands
 * repeat the 1000 mm value. */
const double *ri_cnossos_column(ri_cnossos_table t, int col, size_t *n);

/* ---- selection of the columns from the physical parameters (docs/radiation.md) */

typedef enum ri_cnossos_sleeper {
    RI_CNOSSOS_SLEEPER_MONO_BLOCK = 0,
    RI_CNOSSOS_SLEEPER_BI_BLOCK,
    RI_CNOSSOS_SLEEPER_WOODEN,
    RI_CNOSSOS_SLEEPER_DIRECT_FASTENING
} ri_cnossos_sleeper;

typedef enum ri_cnossos_pad_class {
    RI_CNOSSOS_PAD_SOFT = 0, /* 150–250 MN/m (below 250 MN/m here) */
    RI_CNOSSOS_PAD_MEDIUM,   /* 250–800 MN/m */
    RI_CNOSSOS_PAD_HARD      /* 800–1000 MN/m (above 800 MN/m here) */
} ri_cnossos_pad_class;

#define RI_SLEEPER_SPACING_DEFAULT 0.6 /* m */

/* Pad dynamic stiffness per rail seat, N/m: k_p (per unit length, N/m^2) x sleeper spacing
 * d (m). Table 1: 5.83e8 x 0.6 = 3.5e8 N/m = 350 MN/m (medium). NaN for bad input. */
double ri_cnossos_pad_stiffness(const ri_track_params *p, double d);
ri_cnossos_pad_class ri_cnossos_pad_class_of(double pad_stiffness_N_per_m);
/* G-3a column: sleeper type x pad class (wooden and direct fastening have no pad class). */
ri_cnossos_track ri_cnossos_track_select(ri_cnossos_sleeper s, double pad_stiffness_N_per_m);
/* G-3b column nearest to the wheel diameter D (m) in |ln D/D_k|; nominal D_k in metres. */
ri_cnossos_wheel_diam ri_cnossos_wheel_diam_nearest(double D);
double ri_cnossos_wheel_diam_value(ri_cnossos_wheel_diam d); /* m; NaN if out of range */
/* G-2 column nearest to (wheel load Q in N, diameter D in m) in the distance
 * sqrt(ln^2(Q/Q_k) + ln^2(D/D_k)). 100 kN/0.92 m -> 100 kN/920 mm; 50 kN/0.92 m -> 50/920. */
ri_cnossos_contact ri_cnossos_contact_nearest(double Q, double D);

/* ================================================================ radiation model */

typedef enum ri_radiation_mode {
    RI_RADIATION_CNOSSOS = 0, /* track and wheel from the G-3a / G-3b transfer functions */
    RI_RADIATION_PHYSICS = 1  /* track from rail + sleeper physics; wheel from G-3b */
} ri_radiation_mode;

/* Parameters of the physics track model (docs/radiation.md §3). */
typedef struct ri_radiation_physics {
    double rho0;           /* air density, kg/m^3 (1.21) */
    double c0;             /* speed of sound, m/s (343) */
    double rail_radius;    /* radius a of the equivalent 2-D cylinder of the rail, m (0.08) */
    double sleeper_length; /* whole sleeper, m (2.5); half of it radiates per rail */
    double sleeper_width;  /* m (0.25) */
} ri_radiation_physics;

typedef struct ri_radiation_config {
    ri_radiation_mode mode;
    ri_track_params track;      /* Appendix A track (Table 1) */
    ri_wheel wheel;             /* eq. (6) wheel, C_H, r (Table 1, r = 0.46 m) */
    double W;                   /* static wheel load, N (> 0): alpha^C = 1/k_H(W); G-2 choice */
    double sleeper_spacing;     /* d, m (0.6) */
    ri_cnossos_sleeper sleeper; /* for the G-3a column (mono-block) */
    ri_cnossos_track track_type;      /* AUTO: ri_cnossos_track_select(sleeper, k_p d) */
    ri_cnossos_wheel_diam wheel_diam; /* AUTO: ri_cnossos_wheel_diam_nearest(2 r) */
    int joint_correction; /* 1 (default): pinned joint, C1 on the wheel and C1 C2 on the
                           * track (eqs 10, 11); 0: continuous (infinite) track */
    size_t sub_per_band;  /* frequencies per band for the band averages (16 if 0) */
    ri_radiation_physics phys;
} ri_radiation_config;

/* CNOSSOS mode, Table 1 track and wheel, W = 100 kN (the paper's Figs 7–13), d = 0.6 m,
 * mono-block, AUTO columns, joint correction on, 16 sub-frequencies, physics defaults. */
void ri_radiation_config_default(ri_radiation_config *c);

typedef struct ri_radiation_model ri_radiation_model;

/* Checks c and evaluates, per band, the receptance-dependent quantities (a few hundred
 * complex receptance evaluations). *out owned by the caller; c is copied. */
int ri_radiation_model_new(const ri_radiation_config *c, ri_radiation_model **out,
                           ri_error *err);
void ri_radiation_model_free(ri_radiation_model **m); /* NULLs *m; NULL allowed */

/* Per-band quantities held by a model (all arrays indexed by band i). */
typedef struct ri_radiation_info {
    ri_cnossos_track track_type;      /* column used */
    ri_cnossos_wheel_diam wheel_diam; /* column used */
    double pad_stiffness;             /* k_p d, N/m */
    double alpha_C;                   /* 1 / k_H(W), m/N */
    double C1_db[RI_BANDS_N];         /* 10 lg <|C1|^2>, eq. (10), band average */
    double C1C2_db[RI_BANDS_N];       /* 10 lg <|C1 C2|^2>, eqs (10, 11) */
    double decay[RI_BANDS_N];         /* rail decay rate, dB/m: 8.686 / <1/|Re s_0|> */
    /* <int |u|^2 dx / |u(0)|^2>, m, both sides: the two-wave radiating length of the rail
     * (semi: each rail end at the pinned joint; inf: continuous track) */
    double rad_length_semi[RI_BANDS_N], rad_length_inf[RI_BANDS_N];
    double sigma_rail[RI_BANDS_N];    /* <sigma> of the rail, 2.5-D (continuous track) */
    double sigma_rail_2d[RI_BANDS_N]; /* <sigma_1(k a)>: the 2-D ratio, k_x ignored */
    double sigma_sleeper[RI_BANDS_N]; /* <sigma> of the sleeper piston */
    /* physics transfer functions per wheel, dB re 1e-12 W for 0 dB (1 um) roughness,
     * pinned joint (semi-infinite rails) and continuous (infinite) track */
    double LH_rail_semi[RI_BANDS_N], LH_sleeper_semi[RI_BANDS_N];
    double LH_rail_inf[RI_BANDS_N], LH_sleeper_inf[RI_BANDS_N];
} ri_radiation_info;

/* Copies the model's per-band quantities into *info (caller storage). */
int ri_radiation_model_info(const ri_radiation_model *m, ri_radiation_info *info,
                            ri_error *err);

/* Per-wheel band powers, dB re 1e-12 W; entries outside `bands` are NaN. */
typedef struct ri_radiation_result {
    ri_radiation_mode mode;
    ri_band_range bands;    /* bands computed */
    double L_R[RI_BANDS_N]; /* roughness used, dB re 1 um */
    double L_wheel[RI_BANDS_N];
    double L_track[RI_BANDS_N]; /* rail + sleeper in physics mode */
    double L_total[RI_BANDS_N];
    double L_rail[RI_BANDS_N];           /* physics mode only (NaN in CNOSSOS mode) */
    double L_sleeper[RI_BANDS_N];        /* physics mode only */
    double LA_wheel, LA_track, LA_total; /* A-weighted over `bands`, dB(A) re 1e-12 W */
    double LA_rail, LA_sleeper;          /* physics mode only (NaN otherwise) */
} ri_radiation_result;

/* Impact: sound power of one wheel and its rail from the equivalent roughness L_req
 * (dB re 1 um, band i, e.g. ri_spectrum_result.L_R; -inf allowed) over the bands r.
 * The levels are averages over the same window T as L_req. */
int ri_radiation_predict(const ri_radiation_model *m, const double L_req[RI_BANDS_N],
                         ri_band_range r, ri_radiation_result *res, ri_error *err);

/* ================================================================ rolling noise */

typedef struct ri_rolling_config {
    double V;                           /* speed, m/s (> 0) */
    ri_cnossos_wheel_rough wheel_rough; /* cast iron (default) */
    ri_cnossos_rail_rough rail_rough;   /* E (default) */
    ri_cnossos_contact contact;         /* AUTO: ri_cnossos_contact_nearest(W, 2 r) */
} ri_rolling_config;

void ri_rolling_config_default(ri_rolling_config *c, double V);

/* Rolling noise of the same wheel and (continuous, infinite) track from CNOSSOS roughness:
 * L_R,TOT,j = 10 lg(10^(L_r,VEH,j/10) + 10^(L_r,TR,j/10)) + A_3,j on the wavelength bands,
 * resampled to the frequency bands at V (ri_wave_to_freq_bands), then the model's transfer
 * functions without the joint corrections. res->bands = the frequency bands covered at V
 * (all 24 for about 29–360 km/h); res->L_R = L_R,TOT in frequency bands. */
int ri_rolling_noise(const ri_radiation_model *m, const ri_rolling_config *rc,
                     ri_radiation_result *res, ri_error *err);

/* The same with roughness added energetically to L_R,TOT before the transfer functions,
 * as CNOSSOS-EU adds the impact roughness (eq. 2.3.11, after the contact filter A_3):
 * L_add_lambda on the 35 wavelength bands (e.g. table G-4 + 10 lg(n_l / 0.01)), and/or
 * L_add_f on the frequency bands at V (e.g. a computed impact roughness spread along the
 * track, L_req + 10 lg(T V n_l)); either may be NULL; -inf entries add nothing, NaN and
 * +inf are RI_ERR_INPUT. L_add_f only counts in the bands covered at V (res->bands). */
int ri_rolling_noise_with(const ri_radiation_model *m, const ri_rolling_config *rc,
                          const double L_add_lambda[RI_WAVEBANDS_N],
                          const double L_add_f[RI_BANDS_N], ri_radiation_result *res,
                          ri_error *err);

/* Total effective roughness L_R,TOT,j of rc (G-1a, G-1b, G-2) on the 35 wavelength bands. */
int ri_rolling_roughness(const ri_radiation_model *m, const ri_rolling_config *rc,
                         double L_tot[RI_WAVEBANDS_N], ri_error *err);

/* ================================================================ impact roughness */

/* The joint as a CNOSSOS-EU impact roughness for joint density n_l (1/m, = 1/spacing):
 * the window-T equivalent roughness spread over the time 1/(V n_l) between joints,
 *   L_R,IMPACT(f_i) = L_req,i + 10 lg(T V n_l),
 * then resampled from frequency to wavelength bands at V (ri_freq_to_wave_bands).
 * Fills L_imp[j] for the wavelength bands fully covered by the frequency bands r at V,
 * [*j_lo, *j_hi]; the other entries are NaN. Compare with G-4 (n_l = 0.01 1/m). */
int ri_impact_roughness(const double L_req[RI_BANDS_N], ri_band_range r, double T, double V,
                        double n_l, double L_imp[RI_WAVEBANDS_N], size_t *j_lo, size_t *j_hi,
                        ri_error *err);

#ifdef __cplusplus
}
#endif
#endif
