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
#include "railimpact/sim.h"
#include "railimpact/track.h"
#include "railimpact_api/api.h"

/* API-level limits (documented in docs/api.md). */
#define RI_API_MAX_CASES 1000
#define RI_API_MAX_PROFILE_POINTS 10000
#define RI_API_MIN_PROFILE_SIDE 2
#define RI_API_MAX_HISTORY_SAMPLES 5000000.0 /* summed over the cases of one request */
#define RI_API_SETTLE_ALLOWANCE_S 0.5        /* simulated beyond the disturbed stretch */
#define RI_API_MAX_DURATION_S 60.0           /* per case (the core's cap) */
#define RI_API_FIT_F_LO 50.0
#define RI_API_FIT_F_HI 5000.0
#define RI_API_GEOMETRY_MAX_POINTS 4001
#define RI_API_GEOMETRY_STEP_M 0.5e-3

typedef enum ri_field {
    RI_F_GAP = 0,
    RI_F_H,
    RI_F_D,
    RI_F_L,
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
    ri_joint joint;      /* SI; profile arrays borrowed from the request */
    double r;            /* wheel radius, m */
    ri_trajectory *traj; /* owned */
} ri_geom;

struct ri_request {
    ri_joint_type type;
    double base[RI_F_COUNT]; /* JSON units; valid where given[] or defaulted */
    int given[RI_F_COUNT];   /* 1: in the request (or defaulted), 2: swept */
    int speed_list;          /* vehicle.speeds_kmh given (echo form) */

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
    double sample_rate; /* Hz */
    double rtol;

    ri_geom *geoms; /* owned, n_geoms */
    size_t n_geoms;

    json_t *model; /* owned; deep-copied into each response */
};

struct ri_api_worker {
    ri_sim *sim;
};

/* The value of every field for case i (JSON units) and its geometry index. */
void ri_api_case_values(const ri_request *rq, size_t i, double v[RI_F_COUNT], size_t *geom);

/* Upper bound of the simulated time of a case (s): the disturbed stretch plus the lead-in
 * at the case's speed, plus RI_API_SETTLE_ALLOWANCE_S. */
double ri_api_case_duration(const ri_request *rq, const double v[RI_F_COUNT], size_t geom,
                            double lead_in);

/* The core configuration of case i (SI units): what ri_api_run_case() passes to ri_sim_run(),
 * without the stop callback. */
void ri_api_case_config(const ri_request *rq, size_t i, ri_sim_config *cfg);

/* Builds the "model" object of a parsed request. NULL on allocation failure. */
json_t *ri_api_build_model(const ri_request *rq);

/* Problem helpers: fill *pb (if non-NULL) and return -1. */
int ri_api_fail(ri_api_problem *pb, int status, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* JSON pointer of base + "/" + key (key escaped per RFC 6901), or base + "/" + index. */
void ri_api_ptr_key(char *out, size_t n, const char *base, const char *key);
void ri_api_ptr_index(char *out, size_t n, const char *base, size_t i);

/* Checked JSON building: the first failure (allocation, non-finite value) is recorded in
 * the builder and every later call is a no-op. */
typedef struct ri_jb {
    int failed;     /* 0 ok, 1 allocation, 2 non-finite value */
    char what[128]; /* the key of the failing value */
} ri_jb;

/* Records a failure (why: 1 allocation, 2 non-finite) unless one is recorded already. */
void ri_jb_fail(ri_jb *b, int why, const char *key);
void ri_jb_num(ri_jb *b, json_t *obj, const char *key, double v);
void ri_jb_int(ri_jb *b, json_t *obj, const char *key, long long v);
void ri_jb_bool(ri_jb *b, json_t *obj, const char *key, int v);
void ri_jb_str(ri_jb *b, json_t *obj, const char *key, const char *s);
/* Steals val (NULL is recorded as an allocation failure). */
void ri_jb_set(ri_jb *b, json_t *obj, const char *key, json_t *val);
/* Array of x[i] * scale; if skip != NULL, entries with skip[i] != 0 become null. */
json_t *ri_jb_array(ri_jb *b, const char *key, const double *x, size_t n, double scale,
                    const unsigned char *skip);
/* New object, recorded as an allocation failure if NULL. */
json_t *ri_jb_object(ri_jb *b);

#endif
