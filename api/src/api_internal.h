/* api_internal.h — private to the JSON layer: the resolved request, the field table and
 * the helpers shared by parse.c, run.c, model.c and problem.c.
 *
 * Every scalar that a request can give or sweep (joint dimensions, vehicle quantities) is
 * one row of ri_api_fields[]: its JSON name, unit factor to SI, documented range and
 * default. Parsing, sweeping, echoing and the case "parameters" all read that table. */
#ifndef RI_API_INTERNAL_H
#define RI_API_INTERNAL_H

#include <jansson.h>
#include <stddef.h>

#include "railimpact/joint.h"
#include "railimpact/radiation.h"
#include "railimpact/sim.h"
#include "railimpact/spectrum.h"
#include "railimpact/track.h"
#include "railimpact_api/api.h"

/* API-level limits (documented in docs/api.md). */
#define RI_API_MAX_CASES 1000
#define RI_API_MAX_PROFILE_POINTS 10000
#define RI_API_MIN_PROFILE_SIDE 2
#define RI_API_MAX_HISTORY_SAMPLES 5000000.0 /* summed over the cases of one request */
/* ri_request_response_bytes: the longest a JSON real with 10 significant digits takes, with
 * its comma ("-1.234567891e-05,"); the history's columns; the geometry's largest grid (4001
 * points and the two gap edges) and columns; an allowance for the rest of a case. */
#define RI_API_NUMBER_BYTES 18.0
#define RI_API_HISTORY_COLUMNS 5.0
#define RI_API_GEOMETRY_NUMBERS (4003.0 * 3.0)
#define RI_API_CASE_BYTES 65536.0
#define RI_API_SETTLE_ALLOWANCE_S 0.5 /* simulated beyond the disturbed stretch */
#define RI_API_MAX_DURATION_S 60.0    /* per case (the core's cap) */
#define RI_API_MIN_SAMPLE_RATE 1000.0 /* Hz, output and analysis rates */
#define RI_API_MAX_SAMPLE_RATE 200000.0
#define RI_API_FIT_F_LO 50.0
#define RI_API_FIT_F_HI 5000.0
#define RI_API_GEOMETRY_MAX_POINTS 4001
#define RI_API_GEOMETRY_STEP_M 0.5e-3
#define RI_API_MAX_VEHICLES 100 /* train.vehicles */
#define RI_API_MAX_AXLES 16     /* train.axles_per_vehicle */
#define RI_API_DIP_ANGLE_MAX_MRAD                                                              \
    500.0 /* total dip angle 2 alpha (the depth limit applies too) */

/* Checked JSON building: the first failure (allocation, non-finite value) is recorded in
 * the builder and every later call is a no-op. */
typedef struct ri_jb {
    int failed;     /* 0 ok, 1 allocation, 2 non-finite value */
    char what[128]; /* the key of the failing value */
} ri_jb;

typedef enum ri_field {
    RI_F_GAP = 0,
    RI_F_H,
    RI_F_D,
    RI_F_L,
    RI_F_ANGLE, /* total dip angle 2 alpha, instead of RI_F_D (dipped) */
    RI_F_SPEED,
    RI_F_LOAD,
    RI_F_RADIUS,
    RI_F_MASS,
    RI_F_K,
    RI_F_C,
    RI_F_CH,
    RI_F_COUNT
} ri_field;

typedef struct ri_field_def {
    const char *group;     /* "joint" or "vehicle" */
    const char *key;       /* JSON name in the group and in a case's "parameters" */
    const char *sweep_key; /* JSON name in "sweep" */
    const char *unit;      /* for messages */
    double to_si;          /* SI value = JSON value * to_si */
    double lo, hi;         /* documented range */
    int lo_open;           /* 1: lo excluded */
    int has_default;
    double def;    /* default, JSON units */
    int geometric; /* changes the trajectory (joint dimensions, wheel radius) */
} ri_field_def;

extern const ri_field_def ri_api_fields[RI_F_COUNT];

/* The twelve track parameters as nested in the request: track.<group>.<key>. */
typedef struct ri_track_field {
    const char *group, *key;
    size_t off; /* offsetof(ri_track_params, ...) */
} ri_track_field;

#define RI_API_N_TRACK_FIELDS 12
#define RI_API_N_TRACK_GROUPS 4
extern const ri_track_field ri_api_track_fields[RI_API_N_TRACK_FIELDS];
extern const char *const ri_api_track_groups[RI_API_N_TRACK_GROUPS];

typedef enum ri_track_source {
    RI_TRACK_SRC_PRESET = 0,
    RI_TRACK_SRC_PARAMETERS,
    RI_TRACK_SRC_USER
} ri_track_source;

typedef enum ri_fit_origin { RI_FIT_PUBLISHED = 0, RI_FIT_FITTED, RI_FIT_USER } ri_fit_origin;

/* One sweep axis: a field and its values (JSON units). */
typedef struct ri_axis {
    ri_field field;
    size_t n;
    double *v;      /* owned */
    int from_sweep; /* 0: vehicle.speeds_kmh */
} ri_axis;

/* One distinct trajectory (joint dimensions + wheel radius). */
typedef struct ri_geom {
    ri_joint joint;                 /* SI; profile arrays borrowed from the request */
    double r;                       /* wheel radius, m */
    const ri_trajectory *traj;      /* borrowed from traj_ref */
    struct ri_api_shared *traj_ref; /* owned reference to the cached trajectory (cache.h) */
} ri_geom;

struct ri_request {
    ri_joint_type type;
    int speed_list;          /* vehicle.speeds_kmh given (echo form) */
    double base[RI_F_COUNT]; /* JSON units; valid where given[] or defaulted */
    int given[RI_F_COUNT];   /* 1: in the request (or defaulted), 2: swept */

    double *profile_x_m, *profile_dip_mm; /* JSON units, owned */
    double *profile_z, *profile_y;        /* SI, owned */
    size_t profile_n;

    ri_axis axes[RI_F_COUNT]; /* in nesting order: the last varies fastest */
    size_t n_axes;
    size_t n_cases;

    ri_track_source track_source;
    const char *preset; /* static string or NULL */
    ri_track_params track;
    int track_params_given;
    ri_rational fit;
    ri_fit_origin fit_origin;
    ri_fit_report fit_report;

    int history, geometry;
    double sample_rate;     /* Hz: output.sample_rate_hz, the rate of the returned history */
    double history_samples; /* upper bound, summed over the cases */
    double rtol;

    /* issue 3: "analysis" and "radiation" (acoustic.c); acoustic = either was given */
    int acoustic;
    double window_s;      /* analysis window T, s */
    double analysis_rate; /* Hz: analysis.sample_rate_hz, the simulation rate with it */
    ri_band_range bands;  /* analysis bands */
    double joint_spacing; /* m */
    ri_radiation_mode rad_mode;
    ri_cnossos_track track_type; /* resolved G-3a column */
    int track_type_auto;
    double wheel_diam_mm; /* if wheel_diam_given */
    int wheel_diam_given;
    ri_cnossos_wheel_rough wheel_rough;
    ri_cnossos_rail_rough rail_rough;
    const ri_radiation_model **rad; /* one per wheel/load sub-grid point, borrowed from */
    struct ri_api_shared **rad_ref; /* owned references to the cached models (cache.h) */
    size_t n_rad;

    /* issue 11: "train" (train.c); train = given (it implies the analysis) */
    int train;
    int receptance_out; /* output.receptance (receptance.c; here for the struct's packing) */
    size_t train_vehicles, train_axles;
    double train_length;                       /* m, one vehicle */
    double train_axle_x[RI_API_MAX_AXLES];     /* m from the vehicle's front */
    double receiver_distance, receiver_height; /* m */

    ri_geom *geoms; /* owned, n_geoms */
    size_t n_geoms;

    json_t *model; /* owned; deep-copied into each response */
};

struct ri_api_worker {
    ri_sim *sim;
    ri_spectrum *spec;
};

/* Warnings of one case, in the order they arose. */
#define RI_API_MAX_WARNINGS 4
typedef struct ri_api_warnings {
    char w[RI_API_MAX_WARNINGS][320];
    size_t n;
} ri_api_warnings;

void ri_api_warn(ri_api_warnings *ws, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* ---- acoustic.c: the analysis / radiation extension (issue 3) */

/* Parses "analysis" and "radiation" (either may be NULL) into rq, including the rate the
 * cases are then simulated at (analysis.sample_rate_hz). Call after the track and output are
 * parsed. */
int ri_api_parse_acoustic(ri_request *rq, const json_t *analysis, const json_t *radiation,
                          ri_api_problem *pb);
/* One radiation model per wheel/load sub-grid point (after the cases are known). */
int ri_api_build_radiation(ri_request *rq, ri_api_problem *pb);
void ri_api_free_radiation(ri_request *rq);
/* "analysis" and "radiation" members of the model (no-op unless rq->acoustic). */
void ri_api_acoustic_model(const ri_request *rq, json_t *model, ri_jb *b);

/* The acoustic results of one case. */
typedef struct ri_api_acoustic {
    ri_spectrum_result sp;
    ri_radiation_result rad;
    ri_radiation_result roll;
    int roll_ok;
    double leq; /* dB(A) */
    double L_imp[RI_WAVEBANDS_N];
    size_t j_lo, j_hi;
    int imp_ok;
} ri_api_acoustic;

/* Computes them from the simulated force of case i; failures are problems (500),
 * partial coverage is a warning. */
int ri_api_acoustic_compute(const ri_request *rq, ri_api_worker *wk, size_t i,
                            const ri_sim_config *cfg, const ri_sim_result *res,
                            ri_api_acoustic *ac, ri_api_warnings *ws, ri_api_problem *pb);
/* Appends the acoustic members of a case. */
void ri_api_acoustic_json(const ri_request *rq, const ri_api_acoustic *ac, json_t *o, ri_jb *b);

/* ---- forces.c: P1, P2, the Jenkins P2 and the dip angle of case with geometry g */
void ri_api_forces_json(const ri_request *rq, size_t g, const ri_sim_config *cfg,
                        const ri_sim_result *res, json_t *o, ri_jb *b);

/* ---- train.c: the "train" member and each case's "pass_by" */
int ri_api_parse_train(ri_request *rq, const json_t *t, ri_api_problem *pb);
void ri_api_train_model(const ri_request *rq, json_t *model, ri_jb *b);
/* Appends "pass_by" to the case o from its acoustic results at speed V (m/s). */
void ri_api_passby_json(const ri_request *rq, const ri_api_acoustic *ac, double V, json_t *o,
                        ri_jb *b);

/* ---- receptance.c: Fig. 6 and Fig. 11 as outputs */
/* "receptance" of track p with eq. (5) h (and the wheel w's receptance unless NULL). */
json_t *ri_api_receptance_json(const ri_track_params *p, const ri_rational *h,
                               const ri_wheel *w, ri_jb *b);
/* "joint_corrections" and "contact_filter_db" of case i (with output.receptance). */
void ri_api_corrections_json(const ri_request *rq, size_t i, json_t *o, ri_jb *b);

/* ---- history.c: the returned history on its own grid */

/* Channels of the history (SI units); borrowed from the simulated record, or from buf. */
typedef struct ri_api_history {
    size_t n;
    const double *t, *f, *x_w, *x_r, *x_o;
    double *buf; /* owned (NULL when the channels are the record's own) */
} ri_api_history;

/* The history of a case on the grid t_k = k / fs from its record res, simulated with cfg
 * on traj (all borrowed; res must outlive *h). Exact decimation where t_k is a sample of
 * res, cubic interpolation otherwise (history.c gives the accuracy). 0, or -1 when out of
 * memory. Release with ri_api_history_free(). */
int ri_api_history_make(const ri_sim_result *res, const ri_sim_config *cfg,
                        const ri_trajectory *traj, double fs, ri_api_history *h);
void ri_api_history_free(ri_api_history *h);

/* Sub-grids: the cases that share what depends only on some fields (a trajectory depends
 * on the geometric fields, a radiation model on the wheel and load) share one index. */
typedef int (*ri_field_set)(ri_field f);
int ri_api_field_geometric(ri_field f);
int ri_api_field_wheel(ri_field f); /* static load and the wheel fields */
size_t ri_api_subgrid_count(const ri_request *rq, ri_field_set in);
size_t ri_api_subgrid_index(const ri_request *rq, size_t i, ri_field_set in);
/* Field values of sub-grid point g (base values elsewhere). */
void ri_api_subgrid_values(const ri_request *rq, size_t g, ri_field_set in,
                           double v[RI_F_COUNT]);

/* The wheel of eqs (6), (7) from field values (JSON units, which are SI for the wheel). */
ri_wheel ri_api_wheel_of(const double v[RI_F_COUNT]);

/* The names a request may use, in the order of their enums (what the parser accepts and
 * GET /v1/presets lists): joint types (ri_joint_type), track presets (the first is the
 * default, with the published coefficients), radiation models (ri_radiation_mode), wheel
 * and rail roughness classes (ri_cnossos_wheel_rough, ri_cnossos_rail_rough). */
extern const char *const ri_api_joint_type_names[3];
extern const char *const ri_api_track_preset_names[2];
extern const char *const ri_api_rad_model_names[2];
extern const char *const ri_api_wheel_rough_names[3];
extern const char *const ri_api_rail_rough_names[2];

/* The eq. (5) model of track preset k (0 published, 1 fitted; computed once). RI_OK or the
 * fit's status. */
int ri_api_preset_fit(int k, ri_rational *fit);

/* The twelve track parameters of p in the request's nested form {"rail": {...}, ...}. */
json_t *ri_api_track_params_json(const ri_track_params *p, ri_jb *b);

/* The value of every field for case i (JSON units) and its geometry index. */
void ri_api_case_values(const ri_request *rq, size_t i, double v[RI_F_COUNT], size_t *geom);

/* Upper bound of the simulated time of a case (s): the disturbed stretch plus the lead-in
 * at the case's speed, plus RI_API_SETTLE_ALLOWANCE_S. */
double ri_api_case_duration(const ri_request *rq, const double v[RI_F_COUNT], size_t geom,
                            double lead_in);

/* The core configuration of case i (SI units): what ri_api_run_case() passes to ri_sim_run(),
 * without the stop callback. */
void ri_api_case_config(const ri_request *rq, size_t i, ri_sim_config *cfg);

/* Runs case i with the configuration cfg (borrowed; normally ri_api_case_config's, which is
 * what ri_api_run_case() does after checking its arguments) into *case_out (new
 * reference). 0, or -1 with *pb. */
int ri_api_run_config(const ri_request *rq, size_t i, ri_api_worker *wk,
                      const ri_sim_config *cfg, json_t **case_out, ri_api_problem *pb);

/* Validates a request's "joint" object alone (borrowed) as ri_api_parse() would, without
 * building its trajectory: 0, or -1 with a 422 problem whose pointer starts "/joint". */
int ri_api_check_joint(const json_t *joint, ri_api_problem *pb);

/* Builds the "model" object of a parsed request. NULL on allocation failure. */
json_t *ri_api_build_model(const ri_request *rq);

/* Validation helpers (parse.c): each returns 0, or -1 with a 422 problem naming ptr. */
const char *ri_api_json_kind(const json_t *v); /* "a string", "an object", ... */
int ri_api_want_type(const json_t *v, int ok, const char *what, const char *ptr,
                     ri_api_problem *pb);
int ri_api_want_object(const json_t *v, const char *ptr, ri_api_problem *pb);
/* Rejects any key of obj not in allowed[0..n), with the pointer of that key. */
int ri_api_check_keys(json_t *obj, const char *ptr, const char *const *allowed, size_t n,
                      ri_api_problem *pb);
int ri_api_get_number(const json_t *v, const char *ptr, double *out, ri_api_problem *pb);
/* A string that must be one of names[0..n); *idx receives its index. */
int ri_api_get_enum(const json_t *v, const char *ptr, const char *const *names, size_t n,
                    int *idx, ri_api_problem *pb);
int ri_api_get_bool(const json_t *v, const char *ptr, int *out, ri_api_problem *pb);
/* x in [lo, hi] (lo excluded if lo_open), finite. */
int ri_api_check_range(double x, double lo, double hi, int lo_open, const char *unit,
                       const char *ptr, ri_api_problem *pb);
/* A list of min_n..max_n numbers; *out malloc'ed (caller frees). */
int ri_api_get_number_list(const json_t *v, const char *ptr, size_t min_n, size_t max_n,
                           double **out, size_t *n, ri_api_problem *pb);

/* Problem helpers: fill *pb (if non-NULL) and return -1. */
int ri_api_fail(ri_api_problem *pb, int status, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* JSON pointer of base + "/" + key (key escaped per RFC 6901), or base + "/" + index.
 * One that does not fit in n is never cut (that would name another field): out is then
 * base, the pointer of the enclosing value. */
void ri_api_ptr_key(char *out, size_t n, const char *base, const char *key);
void ri_api_ptr_index(char *out, size_t n, const char *base, size_t i);

/* Checked JSON building (the ri_jb_* functions below). */

/* Records a failure (why: 1 allocation, 2 non-finite) unless one is recorded already. */
void ri_jb_fail(ri_jb *b, int why, const char *key);
void ri_jb_num(ri_jb *b, json_t *obj, const char *key, double v);
void ri_jb_int(ri_jb *b, json_t *obj, const char *key, long long v);
void ri_jb_bool(ri_jb *b, json_t *obj, const char *key, int v);
void ri_jb_str(ri_jb *b, json_t *obj, const char *key, const char *s);
/* Steals val (NULL is recorded as an allocation failure). */
void ri_jb_set(ri_jb *b, json_t *obj, const char *key, json_t *val);
/* Array of x[i] * scale; if skip != NULL, entries with skip[i] != 0 become null. */
/* Number, or null for -inf (a level of zero energy); NaN still fails. */
void ri_jb_level(ri_jb *b, json_t *obj, const char *key, double v);
/* Levels L[lo..hi] as an array, -inf as null. */
json_t *ri_jb_levels(ri_jb *b, const char *key, const double *L, size_t lo, size_t hi);
json_t *ri_jb_array(ri_jb *b, const char *key, const double *x, size_t n, double scale,
                    const unsigned char *skip);
/* Appends v (stolen) to the array a; records a failure if a is NULL or anything fails.
 * Returns a. */
json_t *ri_jb_append(ri_jb *b, json_t *a, json_t *v);
/* o if nothing failed; otherwise releases o and returns NULL. */
json_t *ri_jb_finish(ri_jb *b, json_t *o);
/* New object, recorded as an allocation failure if NULL. */
json_t *ri_jb_object(ri_jb *b);

#endif
