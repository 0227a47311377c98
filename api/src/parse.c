/* parse.c — request v1 → an immutable, fully validated ri_request.
 *
 * Design: ri_api_parse() validates everything before any computation: JSON syntax
 * (duplicates rejected, 400 with line/column), then every object's keys (unknown keys
 * rejected with their pointer), types, required fields and ranges (422 with the pointer
 * of the offending value). Ranges come from ri_api_fields[] for joint and vehicle scalars
 * and from the core checks (ri_track_params_check, ri_joint_check, ri_wheel_check) for the
 * rest. It then builds everything the cases share: the track's eq. (5) coefficients (once)
 * and one ri_trajectory per distinct geometry, so the request is read-only afterwards and
 * ri_api_run_case() may run on many threads at once. */
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"
#include "cache.h"
#include "railimpact/sim.h"
#include "railimpact/wheel.h"

#define PTR_LEN 256

/* {group, key, sweep key, unit, to SI, lo, hi, lo open, has default, default, geometric} */
/* Joint dimensions and the wheel radius take the core's ranges (railimpact/joint.h). */
const ri_field_def ri_api_fields[RI_F_COUNT] = {
    [RI_F_GAP] = {"joint", "gap_mm", "gap_mm", "mm", 1e-3, 0.0, RI_JOINT_W_MAX * 1e3, 0, 0, 0.0,
                  1},
    [RI_F_H] = {"joint", "height_difference_mm", "height_difference_mm", "mm", 1e-3,
                -RI_JOINT_H_MAX * 1e3, RI_JOINT_H_MAX * 1e3, 0, 0, 0.0, 1},
    [RI_F_D] = {"joint", "dip_depth_mm", "dip_depth_mm", "mm", 1e-3, 0.0, RI_JOINT_D_MAX * 1e3,
                0, 0, 0.0, 1},
    [RI_F_L] = {"joint", "dip_length_m", "dip_length_m", "m", 1.0, RI_JOINT_L_MIN,
                RI_JOINT_L_MAX, 0, 0, 0.0, 1},
    [RI_F_ANGLE] = {"joint", "dip_angle_mrad", "dip_angle_mrad", "mrad", 1e-3, 0.0,
                    RI_API_DIP_ANGLE_MAX_MRAD, 0, 0, 0.0, 1},
    [RI_F_SPEED] = {"vehicle", "speed_kmh", "speeds_kmh", "km/h", 1.0 / 3.6, 0.0, 500.0, 1, 0,
                    0.0, 0},
    [RI_F_LOAD] = {"vehicle", "static_load_kn", "static_load_kn", "kN", 1e3, 0.0, 1000.0, 1, 1,
                   100.0, 0},
    [RI_F_RADIUS] = {"vehicle", "wheel_radius_m", "wheel_radius_m", "m", 1.0, RI_JOINT_R_MIN,
                     RI_JOINT_R_MAX, 0, 1, 0.46, 1},
    [RI_F_MASS] = {"vehicle", "unsprung_mass_kg", "unsprung_mass_kg", "kg", 1.0, 10.0, 1e4, 0,
                   1, 600.0, 0},
    [RI_F_K] = {"vehicle", "wheel_stiffness_n_per_m", "wheel_stiffness_n_per_m", "N/m", 1.0,
                1e6, 1e12, 0, 1, 4.59e9, 0},
    [RI_F_C] = {"vehicle", "wheel_damping_ns_per_m", "wheel_damping_ns_per_m", "N s/m", 1.0,
                0.0, 1e8, 1, 1, 1.66e4, 0},
    [RI_F_CH] = {"vehicle", "hertz_constant_n_per_m1_5", "hertz_constant_n_per_m1_5", "N/m^1.5",
                 1.0, 1e8, 1e13, 0, 1, 9.37e10, 0},
};

/* Eq. (5) track fields, as nested in the request: track.<group>.<key>. */
const ri_track_field ri_api_track_fields[RI_API_N_TRACK_FIELDS] = {
    {"rail", "youngs_modulus_n_per_m2", offsetof(ri_track_params, E)},
    {"rail", "shear_modulus_n_per_m2", offsetof(ri_track_params, G)},
    {"rail", "density_kg_per_m3", offsetof(ri_track_params, rho)},
    {"rail", "loss_factor", offsetof(ri_track_params, eta_r)},
    {"rail", "area_m2", offsetof(ri_track_params, A)},
    {"rail", "area_moment_m4", offsetof(ri_track_params, I_area)},
    {"rail", "shear_coefficient", offsetof(ri_track_params, kappa)},
    {"pad", "stiffness_n_per_m2", offsetof(ri_track_params, k_p)},
    {"pad", "loss_factor", offsetof(ri_track_params, eta_p)},
    {"sleeper", "mass_kg_per_m", offsetof(ri_track_params, m_s)},
    {"ballast", "stiffness_n_per_m2", offsetof(ri_track_params, k_b)},
    {"ballast", "loss_factor", offsetof(ri_track_params, eta_b)},
};
const char *const ri_api_track_groups[RI_API_N_TRACK_GROUPS] = {"rail", "pad", "sleeper",
                                                                "ballast"};

typedef struct pctx {
    ri_request *rq;
    ri_api_problem *pb;
    json_t *speeds; /* vehicle.speeds_kmh (borrowed) until it becomes the last axis */
} pctx;

/* ---------- generic checks ---------- */

const char *ri_api_json_kind(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT:
        return "an object";
    case JSON_ARRAY:
        return "an array";
    case JSON_STRING:
        return "a string";
    case JSON_INTEGER:
    case JSON_REAL:
        return "a number";
    case JSON_TRUE:
    case JSON_FALSE:
        return "a boolean";
    default:
        return "null";
    }
}

int ri_api_want_type(const json_t *v, int ok, const char *what, const char *ptr,
                     ri_api_problem *pb)
{
    if (ok) {
        return 0;
    }
    return ri_api_fail(pb, 422, ptr, "%s must be %s (got %s)", ptr, what, ri_api_json_kind(v));
}

int ri_api_want_object(const json_t *v, const char *ptr, ri_api_problem *pb)
{
    return ri_api_want_type(v, json_is_object(v), "an object", ptr, pb);
}

/* Index of key in list[0..n), or -1. */
static int list_index(const char *key, const char *const *list, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (strcmp(key, list[i]) == 0) {
            return (int)i;
        }
    }
    return -1;
}

/* list[0..k) joined by ", ", each in double quotes if quote. */
static void join_list(char *out, size_t n, const char *const *list, size_t k, int quote)
{
    size_t used = 0;
    out[0] = '\0';
    for (size_t i = 0; i < k && used < n; i++) {
        used += (size_t)snprintf(out + used, n - used, quote ? "%s\"%s\"" : "%s%s",
                                 i ? ", " : "", list[i]);
    }
}

int ri_api_get_enum(const json_t *v, const char *ptr, const char *const *names, size_t n,
                    int *idx, ri_api_problem *pb)
{
    if (ri_api_want_type(v, json_is_string(v), "a string", ptr, pb)) {
        return -1;
    }
    const int k = list_index(json_string_value(v), names, n);
    if (k >= 0) {
        *idx = k;
        return 0;
    }
    char list[256];
    join_list(list, sizeof list, names, n, 1);
    return ri_api_fail(pb, 422, ptr, "%s must be one of %s (got \"%s\")", ptr, list,
                       json_string_value(v));
}

/* Rejects any key of obj that is not in allowed[0..n). */
int ri_api_check_keys(json_t *obj, const char *ptr, const char *const *allowed, size_t n,
                      ri_api_problem *pb)
{
    const char *key;
    json_t *v;
    json_object_foreach(obj, key, v)
    {
        if (list_index(key, allowed, n) < 0) {
            char p[PTR_LEN], names[400];
            ri_api_ptr_key(p, sizeof p, ptr, key);
            join_list(names, sizeof names, allowed, n, 0);
            return ri_api_fail(pb, 422, p, "unknown field \"%s\" in %s (allowed: %s)", key,
                               ptr[0] ? ptr : "the request", names);
        }
    }
    return 0;
}

int ri_api_get_number(const json_t *v, const char *ptr, double *out, ri_api_problem *pb)
{
    if (ri_api_want_type(v, json_is_number(v), "a number", ptr, pb)) {
        return -1;
    }
    *out = json_number_value(v);
    return 0;
}

int ri_api_get_bool(const json_t *v, const char *ptr, int *out, ri_api_problem *pb)
{
    if (ri_api_want_type(v, json_is_boolean(v), "true or false", ptr, pb)) {
        return -1;
    }
    *out = json_is_true(v);
    return 0;
}

int ri_api_check_range(double x, double lo, double hi, int lo_open, const char *unit,
                       const char *ptr, ri_api_problem *pb)
{
    const int low_ok = lo_open ? x > lo : x >= lo;
    if (isfinite(x) && low_ok && x <= hi) {
        return 0;
    }
    return ri_api_fail(pb, 422, ptr, "%s must be in %c%g, %g]%s%s (got %g)", ptr,
                       lo_open ? '(' : '[', lo, hi, unit[0] ? " " : "", unit, x);
}

static int check_field(ri_field f, double x, const char *ptr, ri_api_problem *pb)
{
    const ri_field_def *d = &ri_api_fields[f];
    return ri_api_check_range(x, d->lo, d->hi, d->lo_open, d->unit, ptr, pb);
}

/* A non-empty array of at most max_n numbers; *out is malloc'ed (caller frees). */
int ri_api_get_number_list(const json_t *v, const char *ptr, size_t min_n, size_t max_n,
                           double **out, size_t *n, ri_api_problem *pb)
{
    if (ri_api_want_type(v, json_is_array(v), "an array of numbers", ptr, pb)) {
        return -1;
    }
    const size_t k = json_array_size(v);
    if (k < min_n || k > max_n) {
        if (min_n == max_n) {
            return ri_api_fail(pb, 422, ptr, "%s must hold exactly %zu numbers (got %zu)", ptr,
                               min_n, k);
        }
        return ri_api_fail(pb, 422, ptr, "%s must hold %zu to %zu numbers (got %zu)", ptr,
                           min_n, max_n, k);
    }
    double *x = malloc(k * sizeof *x);
    if (!x) {
        return ri_api_fail(pb, 500, ptr, "out of memory reading %s", ptr);
    }
    for (size_t i = 0; i < k; i++) {
        char p[PTR_LEN];
        ri_api_ptr_index(p, sizeof p, ptr, i);
        if (ri_api_get_number(json_array_get(v, i), p, &x[i], pb)) {
            free(x);
            return -1;
        }
    }
    *out = x;
    *n = k;
    return 0;
}

/* ---------- joint ---------- */

static int field_applies(ri_joint_type t, ri_field f)
{
    switch (f) {
    case RI_F_GAP:
        return 1;
    case RI_F_H:
        return t != RI_JOINT_PROFILE;
    case RI_F_D:
    case RI_F_L:
    case RI_F_ANGLE:
        return t == RI_JOINT_DIPPED;
    default:
        return 1; /* vehicle fields */
    }
}

const char *const ri_api_joint_type_names[3] = {"dipped", "flat", "profile"};

static int not_applicable(const char *ptr, ri_joint_type t, ri_api_problem *pb)
{
    return ri_api_fail(pb, 422, ptr, "%s does not apply to a %s joint", ptr,
                       ri_api_joint_type_names[t]);
}

static int parse_profile(pctx *c, const json_t *p, const char *ptr)
{
    ri_request *rq = c->rq;
    static const char *const keys[] = {"x_m", "dip_mm"};
    char px[PTR_LEN], py[PTR_LEN];
    if (ri_api_want_object(p, ptr, c->pb) ||
        ri_api_check_keys((json_t *)p, ptr, keys, 2, c->pb)) {
        return -1;
    }
    ri_api_ptr_key(px, sizeof px, ptr, "x_m");
    ri_api_ptr_key(py, sizeof py, ptr, "dip_mm");
    const json_t *jx = json_object_get(p, "x_m"), *jy = json_object_get(p, "dip_mm");
    if (!jx || !jy) {
        return ri_api_fail(c->pb, 422, jx ? py : px, "missing required field %s", jx ? py : px);
    }
    const size_t min_n = (size_t)2 * RI_API_MIN_PROFILE_SIDE;
    size_t nx = 0, ny = 0;
    if (ri_api_get_number_list(jx, px, min_n, RI_API_MAX_PROFILE_POINTS, &rq->profile_x_m, &nx,
                               c->pb) ||
        ri_api_get_number_list(jy, py, min_n, RI_API_MAX_PROFILE_POINTS, &rq->profile_dip_mm,
                               &ny, c->pb)) {
        return -1;
    }
    rq->profile_n = nx;
    if (ny != nx) {
        return ri_api_fail(c->pb, 422, py, "%s has %zu values but %s has %zu points", py, ny,
                           px, nx);
    }
    for (size_t i = 0; i < nx; i++) {
        char pi[PTR_LEN];
        ri_api_ptr_index(pi, sizeof pi, px, i);
        if (ri_api_check_range(rq->profile_x_m[i], -0.5 * RI_JOINT_PROFILE_SPAN_MAX,
                               0.5 * RI_JOINT_PROFILE_SPAN_MAX, 0, "m", pi, c->pb)) {
            return -1;
        }
        if (i > 0 && !(rq->profile_x_m[i] > rq->profile_x_m[i - 1])) {
            return ri_api_fail(c->pb, 422, pi,
                               "%s must be strictly increasing (x_m[%zu] = %g after %g)", px, i,
                               rq->profile_x_m[i], rq->profile_x_m[i - 1]);
        }
        ri_api_ptr_index(pi, sizeof pi, py, i);
        if (ri_api_check_range(rq->profile_dip_mm[i], -RI_JOINT_PROFILE_Y_MAX * 1e3,
                               RI_JOINT_PROFILE_Y_MAX * 1e3, 0, "mm", pi, c->pb)) {
            return -1;
        }
    }
    /* False positive: the analyzer does not see that ri_api_fail (problem.c) always
     * returns -1, so nx >= min_n > 0 here. */
    /* NOLINTNEXTLINE(clang-analyzer-optin.portability.UnixAPI) */
    rq->profile_z = malloc(nx * sizeof *rq->profile_z);
    rq->profile_y = malloc(nx * sizeof *rq->profile_y);
    if (!rq->profile_z || !rq->profile_y) {
        return ri_api_fail(c->pb, 500, ptr, "out of memory reading %s", ptr);
    }
    for (size_t i = 0; i < nx; i++) {
        rq->profile_z[i] = rq->profile_x_m[i];
        rq->profile_y[i] = rq->profile_dip_mm[i] * 1e-3;
    }
    return 0;
}

/* Points on each side of the gap of width gap_mm: at least two, none inside it. */
static int check_profile_gap(const pctx *c, double gap_mm, const char *gap_ptr)
{
    const ri_request *rq = c->rq;
    const double half = 0.5 * gap_mm * 1e-3;
    size_t left = 0, right = 0;
    for (size_t i = 0; i < rq->profile_n; i++) {
        const double z = rq->profile_z[i];
        if (fabs(z) < half) {
            char p[PTR_LEN];
            snprintf(p, sizeof p, "/joint/profile/x_m/%zu", i);
            return ri_api_fail(c->pb, 422, p,
                               "%s = %g m lies inside the gap (|x| < %g m for %s = %g mm)", p,
                               z, half, gap_ptr, gap_mm);
        }
        left += z < 0.0;
        right += z > 0.0;
    }
    if (left < RI_API_MIN_PROFILE_SIDE || right < RI_API_MIN_PROFILE_SIDE) {
        return ri_api_fail(c->pb, 422, "/joint/profile/x_m",
                           "/joint/profile/x_m needs at least %d points on each side of the "
                           "gap (got %zu before, %zu after)",
                           RI_API_MIN_PROFILE_SIDE, left, right);
    }
    return 0;
}

static int parse_joint_type(pctx *c, const json_t *j)
{
    const json_t *t = json_object_get(j, "type");
    if (!t) {
        return ri_api_fail(c->pb, 422, "/joint/type",
                           "missing required field /joint/type (\"dipped\", \"flat\" or "
                           "\"profile\")");
    }
    int k = 0;
    if (ri_api_get_enum(t, "/joint/type", ri_api_joint_type_names, 3, &k, c->pb)) {
        return -1;
    }
    c->rq->type = (ri_joint_type)k;
    return 0;
}

/* Scalars of one group ("joint" or "vehicle") present in obj. */
static int parse_group_scalars(pctx *c, const json_t *obj, const char *group, const char *ptr)
{
    for (int f = 0; f < RI_F_COUNT; f++) {
        const ri_field_def *d = &ri_api_fields[f];
        const json_t *v = strcmp(d->group, group) == 0 ? json_object_get(obj, d->key) : NULL;
        if (!v) {
            continue;
        }
        char p[PTR_LEN];
        ri_api_ptr_key(p, sizeof p, ptr, d->key);
        if (!field_applies(c->rq->type, (ri_field)f)) {
            return not_applicable(p, c->rq->type, c->pb);
        }
        if (ri_api_get_number(v, p, &c->rq->base[f], c->pb) ||
            check_field((ri_field)f, c->rq->base[f], p, c->pb)) {
            return -1;
        }
        c->rq->given[f] = 1;
    }
    return 0;
}

static int parse_joint(pctx *c, const json_t *j)
{
    static const char *const keys[] = {"type",         "gap_mm",       "height_difference_mm",
                                       "dip_depth_mm", "dip_length_m", "dip_angle_mrad",
                                       "profile"};
    if (!j) {
        return ri_api_fail(c->pb, 422, "/joint", "missing required field /joint");
    }
    if (ri_api_want_object(j, "/joint", c->pb) ||
        ri_api_check_keys((json_t *)j, "/joint", keys, 7, c->pb) || parse_joint_type(c, j) ||
        parse_group_scalars(c, j, "joint", "/joint")) {
        return -1;
    }
    const json_t *p = json_object_get(j, "profile");
    if (c->rq->type == RI_JOINT_PROFILE) {
        if (!p) {
            return ri_api_fail(c->pb, 422, "/joint/profile",
                               "missing required field /joint/profile for a profile joint");
        }
        return parse_profile(c, p, "/joint/profile");
    }
    return p ? not_applicable("/joint/profile", c->rq->type, c->pb) : 0;
}

/* ---------- vehicle, sweep ---------- */

static int parse_vehicle(pctx *c, const json_t *v)
{
    const char *keys[RI_F_COUNT + 1];
    size_t n = 0;
    keys[n++] = "speeds_kmh";
    for (int f = 0; f < RI_F_COUNT; f++) {
        if (strcmp(ri_api_fields[f].group, "vehicle") == 0) {
            keys[n++] = ri_api_fields[f].key;
        }
    }
    if (!v) {
        return 0;
    }
    if (ri_api_want_object(v, "/vehicle", c->pb) ||
        ri_api_check_keys((json_t *)v, "/vehicle", keys, n, c->pb)) {
        return -1;
    }
    c->speeds = json_object_get(v, "speeds_kmh");
    if (c->speeds && json_object_get(v, "speed_kmh")) {
        return ri_api_fail(c->pb, 422, "/vehicle/speeds_kmh",
                           "give either /vehicle/speed_kmh or /vehicle/speeds_kmh, not both");
    }
    return parse_group_scalars(c, v, "vehicle", "/vehicle");
}

/* Appends an axis of field f from the number list v at ptr; counts the cases. */
static int add_axis(pctx *c, ri_field f, const json_t *v, const char *ptr, int from_sweep)
{
    ri_request *rq = c->rq;
    ri_axis *a = &rq->axes[rq->n_axes];
    if (ri_api_get_number_list(v, ptr, 1, RI_API_MAX_CASES, &a->v, &a->n, c->pb)) {
        return -1;
    }
    a->field = f;
    a->from_sweep = from_sweep;
    rq->n_axes++;
    for (size_t i = 0; i < a->n; i++) {
        char p[PTR_LEN];
        ri_api_ptr_index(p, sizeof p, ptr, i);
        if (check_field(f, a->v[i], p, c->pb)) {
            return -1;
        }
    }
    const double total = (double)rq->n_cases * (double)a->n;
    if (total > RI_API_MAX_CASES) {
        return ri_api_fail(c->pb, 422, from_sweep ? "/sweep" : ptr,
                           "the request expands to %.0f cases; at most %d per request", total,
                           RI_API_MAX_CASES);
    }
    rq->n_cases = (size_t)total;
    rq->given[f] = 2;
    return 0;
}

static int sweep_field(const char *key)
{
    for (int f = 0; f < RI_F_COUNT; f++) {
        if (strcmp(key, ri_api_fields[f].sweep_key) == 0) {
            return f;
        }
    }
    return -1;
}

static int parse_sweep(pctx *c, const json_t *s)
{
    const char *keys[RI_F_COUNT];
    for (int f = 0; f < RI_F_COUNT; f++) {
        keys[f] = ri_api_fields[f].sweep_key;
    }
    if (!s) {
        return 0;
    }
    if (ri_api_want_object(s, "/sweep", c->pb) ||
        ri_api_check_keys((json_t *)s, "/sweep", keys, RI_F_COUNT, c->pb)) {
        return -1;
    }
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)s, key, v)
    {
        const ri_field f = (ri_field)sweep_field(key);
        const ri_field_def *d = &ri_api_fields[f];
        char p[PTR_LEN];
        ri_api_ptr_key(p, sizeof p, "/sweep", key);
        if (!field_applies(c->rq->type, f)) {
            return not_applicable(p, c->rq->type, c->pb);
        }
        if (c->rq->given[f] || (f == RI_F_SPEED && c->speeds)) {
            return ri_api_fail(c->pb, 422, p, "%s is also given in /%s/%s", p, d->group,
                               f == RI_F_SPEED && c->speeds ? "speeds_kmh" : d->key);
        }
        if (add_axis(c, f, v, p, 1)) {
            return -1;
        }
    }
    return 0;
}

/* Defaults for what is neither given nor swept; missing required fields. */
/* Field f from its default if it applies and was not given; -1 if it is required. */
static int resolve_field(pctx *c, ri_field f)
{
    ri_request *rq = c->rq;
    const ri_field_def *d = &ri_api_fields[f];
    if (rq->given[f] || !field_applies(rq->type, f) || f == RI_F_ANGLE ||
        (f == RI_F_D && rq->given[RI_F_ANGLE])) {
        return 0; /* the angle is the optional alternative of the depth */
    }
    if (d->has_default) {
        rq->base[f] = d->def;
        rq->given[f] = 1;
        return 0;
    }
    char p[PTR_LEN];
    snprintf(p, sizeof p, "/%s/%s", d->group, d->key);
    if (f == RI_F_SPEED) {
        return ri_api_fail(c->pb, 422, p,
                           "missing required field /vehicle/speed_kmh (or "
                           "/vehicle/speeds_kmh, or /sweep/speeds_kmh)");
    }
    return ri_api_fail(c->pb, 422, p, "missing required field %s for a %s joint%s", p,
                       ri_api_joint_type_names[rq->type],
                       f == RI_F_D ? " (or /joint/dip_angle_mrad)" : "");
}

/* A dip given both by its depth and by its angle (joint or sweep). */
static int dip_given_twice(pctx *c)
{
    const ri_request *rq = c->rq;
    if (rq->given[RI_F_D] && rq->given[RI_F_ANGLE]) {
        return ri_api_fail(c->pb, 422,
                           rq->given[RI_F_ANGLE] == 2 ? "/sweep/dip_angle_mrad"
                                                      : "/joint/dip_angle_mrad",
                           "give the dip either by its depth (dip_depth_mm) or by its total "
                           "angle (dip_angle_mrad), not both");
    }
    return 0;
}

static int resolve_required(pctx *c)
{
    ri_request *rq = c->rq;
    if (c->speeds && add_axis(c, RI_F_SPEED, c->speeds, "/vehicle/speeds_kmh", 0)) {
        return -1;
    }
    rq->speed_list = c->speeds != NULL;
    if (dip_given_twice(c)) {
        return -1;
    }
    for (int f = 0; f < RI_F_COUNT; f++) {
        if (resolve_field(c, (ri_field)f)) {
            return -1;
        }
    }
    return 0;
}

/* ---------- track ---------- */

static int parse_track_group(pctx *c, const json_t *g, const char *group)
{
    const char *keys[RI_API_N_TRACK_FIELDS];
    size_t n = 0;
    char ptr[PTR_LEN];
    snprintf(ptr, sizeof ptr, "/track/%s", group);
    for (size_t i = 0; i < RI_API_N_TRACK_FIELDS; i++) {
        if (strcmp(ri_api_track_fields[i].group, group) == 0) {
            keys[n++] = ri_api_track_fields[i].key;
        }
    }
    if (ri_api_want_object(g, ptr, c->pb) ||
        ri_api_check_keys((json_t *)g, ptr, keys, n, c->pb)) {
        return -1;
    }
    for (size_t i = 0; i < RI_API_N_TRACK_FIELDS; i++) {
        const ri_track_field *tf = &ri_api_track_fields[i];
        const json_t *v = strcmp(tf->group, group) == 0 ? json_object_get(g, tf->key) : NULL;
        double x;
        char p[PTR_LEN];
        if (!v) {
            continue;
        }
        ri_api_ptr_key(p, sizeof p, ptr, tf->key);
        if (ri_api_get_number(v, p, &x, c->pb)) {
            return -1;
        }
        /* the core's range for this quantity alone: Table 1 with just this value changed */
        ri_track_params probe;
        ri_error err = {0};
        ri_track_params_table1(&probe);
        *(double *)((char *)&probe + tf->off) = x;
        if (ri_track_params_check(&probe, &err) != RI_OK) {
            return ri_api_fail(c->pb, 422, p, "%s: %s", p, err.msg);
        }
        *(double *)((char *)&c->rq->track + tf->off) = x;
        c->rq->track_params_given = 1;
    }
    return 0;
}

static int parse_fit_coeffs(pctx *c, const json_t *f)
{
    static const char *const keys[] = {"a", "b"};
    ri_rational *h = &c->rq->fit;
    if (ri_api_want_object(f, "/track/receptance_fit", c->pb) ||
        ri_api_check_keys((json_t *)f, "/track/receptance_fit", keys, 2, c->pb)) {
        return -1;
    }
    for (int k = 0; k < 2; k++) {
        char p[PTR_LEN];
        double *x = NULL;
        size_t n = 0;
        const json_t *v = json_object_get(f, keys[k]);
        ri_api_ptr_key(p, sizeof p, "/track/receptance_fit", keys[k]);
        if (!v) {
            return ri_api_fail(c->pb, 422, p, "missing required field %s (4 coefficients)", p);
        }
        if (ri_api_get_number_list(v, p, 4, 4, &x, &n, c->pb)) {
            return -1;
        }
        /* False positive: ri_api_fail (problem.c) always returns -1, so x is set (4 numbers)
         * when ri_api_get_number_list returns 0. */
        /* NOLINTNEXTLINE(clang-analyzer-core.NonNullParamChecker) */
        memcpy(k == 0 ? h->a : h->b, x, 4 * sizeof *x);
        free(x);
    }
    double complex poles[4], res[4];
    ri_error err = {0};
    if (ri_rational_modes(h, poles, res, &err) < 0) {
        return ri_api_fail(c->pb, 422, "/track/receptance_fit",
                           "/track/receptance_fit is not a usable eq. (5) model: %s", err.msg);
    }
    if (!(h->b[3] / h->a[3] > 0.0)) {
        return ri_api_fail(c->pb, 422, "/track/receptance_fit/b/3",
                           "the static receptance b4/a4 must be > 0 (got %g)",
                           h->b[3] / h->a[3]);
    }
    return 0;
}

const char *const ri_api_track_preset_names[2] = {"wu-thompson-2003", "table1"};

static int parse_track_preset(pctx *c, const json_t *t, const json_t *p)
{
    const char *key;
    json_t *v;
    if (ri_api_want_type(p, json_is_string(p), "a string", "/track/preset", c->pb)) {
        return -1;
    }
    json_object_foreach((json_t *)t, key, v)
    {
        if (strcmp(key, "preset") != 0) {
            char ptr[PTR_LEN];
            ri_api_ptr_key(ptr, sizeof ptr, "/track", key);
            return ri_api_fail(c->pb, 422, ptr, "%s cannot be combined with /track/preset",
                               ptr);
        }
    }
    int k = 0;
    if (ri_api_get_enum(p, "/track/preset", ri_api_track_preset_names, 2, &k, c->pb)) {
        return -1;
    }
    c->rq->preset = ri_api_track_preset_names[k];
    c->rq->fit_origin = k == 0 ? RI_FIT_PUBLISHED : RI_FIT_FITTED;
    return 0;
}

/* eq. (5) coefficients for the origin (published, fitted or the user's, already in *fit) and
 * their comparison with the full model over 50–5000 Hz. */
static int compute_fit(ri_fit_origin origin, const ri_track_params *p, ri_rational *fit,
                       ri_fit_report *rep, ri_error *err)
{
    if (origin == RI_FIT_FITTED) {
        return ri_rational_fit(p, RI_API_FIT_F_LO, RI_API_FIT_F_HI, fit, rep, err);
    }
    if (origin == RI_FIT_PUBLISHED) {
        ri_rational_wu_thompson_2003(fit);
    }
    return ri_rational_compare(fit, p, RI_API_FIT_F_LO, RI_API_FIT_F_HI, rep, err);
}

/* The two track presets are fixed models: their fit and its comparison (about 0.4 ms and
 * 2 ms) are computed once per process and shared read-only afterwards. */
typedef struct preset_fit {
    ri_rational fit;
    ri_fit_report rep;
    ri_error err;
    int rc;
} preset_fit;

static preset_fit preset_fits[2]; /* index = preset (0 published, 1 fitted) */
static pthread_once_t preset_fits_once[2] = {PTHREAD_ONCE_INIT, PTHREAD_ONCE_INIT};

/* Each preset is computed on its first use only (the default request needs only the
 * published one). */
static void preset_fit_init(int k)
{
    ri_track_params p;
    ri_track_params_table1(&p);
    preset_fit *pf = &preset_fits[k];
    pf->rc = compute_fit(k == 0 ? RI_FIT_PUBLISHED : RI_FIT_FITTED, &p, &pf->fit, &pf->rep,
                         &pf->err);
}

static void preset_fit_init0(void)
{
    preset_fit_init(0);
}

static void preset_fit_init1(void)
{
    preset_fit_init(1);
}

/* Preset k (0 published, 1 fitted), computed on first use. */
static const preset_fit *preset_of(int k)
{
    pthread_once(&preset_fits_once[k], k == 0 ? preset_fit_init0 : preset_fit_init1);
    return &preset_fits[k];
}

void ri_api_warm(void)
{
    (void)preset_of(0);
    (void)preset_of(1);
}

int ri_api_preset_fit(int k, ri_rational *fit)
{
    const preset_fit *pf = preset_of(k == 0 ? 0 : 1);
    *fit = pf->fit;
    return pf->rc;
}

static int resolve_track_fit(pctx *c)
{
    ri_request *rq = c->rq;
    ri_error err = {0};
    if (ri_track_params_check(&rq->track, &err) != RI_OK) {
        return ri_api_fail(c->pb, 422, "/track", "/track: %s", err.msg);
    }
    int rc;
    if (rq->track_source == RI_TRACK_SRC_PRESET) {
        const preset_fit *pf = preset_of(rq->fit_origin == RI_FIT_PUBLISHED ? 0 : 1);
        rq->fit = pf->fit;
        rq->fit_report = pf->rep;
        err = pf->err;
        rc = pf->rc;
    } else { /* once per distinct parameter set (cache.c) */
        rc = ri_api_cached_fit(compute_fit, rq->fit_origin, &rq->track, &rq->fit,
                               &rq->fit_report, &err);
    }
    if (rc < 0) {
        return ri_api_fail(c->pb, 422, "/track", "/track: %s", err.msg);
    }
    return 0;
}

static int parse_track(pctx *c, const json_t *t)
{
    static const char *const keys[] = {"preset",  "rail",    "pad",
                                       "sleeper", "ballast", "receptance_fit"};
    ri_request *rq = c->rq;
    ri_track_params_table1(&rq->track);
    rq->track_source = RI_TRACK_SRC_PRESET;
    rq->preset = ri_api_track_preset_names[0];
    rq->fit_origin = RI_FIT_PUBLISHED;
    if (t) {
        if (ri_api_want_object(t, "/track", c->pb) ||
            ri_api_check_keys((json_t *)t, "/track", keys, 6, c->pb)) {
            return -1;
        }
        const json_t *p = json_object_get(t, "preset");
        if (p) {
            if (parse_track_preset(c, t, p)) {
                return -1;
            }
        } else if (json_object_size(t) > 0) {
            rq->preset = NULL;
            rq->track_source = RI_TRACK_SRC_PARAMETERS;
            rq->fit_origin = RI_FIT_FITTED;
            for (size_t g = 0; g < RI_API_N_TRACK_GROUPS; g++) {
                const json_t *gv = json_object_get(t, ri_api_track_groups[g]);
                if (gv && parse_track_group(c, gv, ri_api_track_groups[g])) {
                    return -1;
                }
            }
            const json_t *f = json_object_get(t, "receptance_fit");
            if (f) {
                if (parse_fit_coeffs(c, f)) {
                    return -1;
                }
                rq->track_source = RI_TRACK_SRC_USER;
                rq->fit_origin = RI_FIT_USER;
            }
        }
    }
    return resolve_track_fit(c);
}

/* ---------- output, solver ---------- */

static int parse_output(pctx *c, const json_t *o)
{
    static const char *const keys[] = {"history", "sample_rate_hz", "geometry", "receptance"};
    ri_request *rq = c->rq;
    rq->history = 1;
    rq->geometry = 0;
    rq->sample_rate = 20000.0;
    if (!o) {
        return 0;
    }
    if (ri_api_want_object(o, "/output", c->pb) ||
        ri_api_check_keys((json_t *)o, "/output", keys, 4, c->pb)) {
        return -1;
    }
    const json_t *v;
    if ((v = json_object_get(o, "history")) &&
        ri_api_get_bool(v, "/output/history", &rq->history, c->pb)) {
        return -1;
    }
    if ((v = json_object_get(o, "geometry")) &&
        ri_api_get_bool(v, "/output/geometry", &rq->geometry, c->pb)) {
        return -1;
    }
    if ((v = json_object_get(o, "receptance")) &&
        ri_api_get_bool(v, "/output/receptance", &rq->receptance_out, c->pb)) {
        return -1;
    }
    if ((v = json_object_get(o, "sample_rate_hz"))) {
        if (ri_api_get_number(v, "/output/sample_rate_hz", &rq->sample_rate, c->pb) ||
            ri_api_check_range(rq->sample_rate, RI_API_MIN_SAMPLE_RATE, RI_API_MAX_SAMPLE_RATE,
                               0, "Hz", "/output/sample_rate_hz", c->pb)) {
            return -1;
        }
    }
    return 0;
}

static int parse_solver(pctx *c, const json_t *s)
{
    static const char *const keys[] = {"rtol"};
    ri_sim_config dflt;
    ri_sim_config_default(&dflt); /* the core's default tolerance (peak force to ~1e-6) */
    c->rq->rtol = dflt.rtol;
    if (!s) {
        return 0;
    }
    const json_t *v;
    if (ri_api_want_object(s, "/solver", c->pb) ||
        ri_api_check_keys((json_t *)s, "/solver", keys, 1, c->pb)) {
        return -1;
    }
    if ((v = json_object_get(s, "rtol")) &&
        (ri_api_get_number(v, "/solver/rtol", &c->rq->rtol, c->pb) ||
         ri_api_check_range(c->rq->rtol, 1e-10, 1e-3, 0, "", "/solver/rtol", c->pb))) {
        return -1;
    }
    return 0;
}

/* ---------- cases and geometries ---------- */

int ri_api_field_geometric(ri_field f)
{
    return ri_api_fields[f].geometric;
}

int ri_api_field_wheel(ri_field f)
{
    return f >= RI_F_LOAD && f <= RI_F_CH;
}

/* Mixed-radix index of case i over the axes whose field is in the set (last fastest). */
size_t ri_api_subgrid_index(const ri_request *rq, size_t i, ri_field_set in)
{
    size_t g = 0, stride = 1, rest = i;
    for (size_t k = rq->n_axes; k-- > 0;) {
        const ri_axis *a = &rq->axes[k];
        const size_t idx = rest % a->n;
        rest /= a->n;
        if (in(a->field)) {
            g += idx * stride;
            stride *= a->n;
        }
    }
    return g;
}

size_t ri_api_subgrid_count(const ri_request *rq, ri_field_set in)
{
    size_t n = 1;
    for (size_t k = 0; k < rq->n_axes; k++) {
        n *= in(rq->axes[k].field) ? rq->axes[k].n : 1;
    }
    return n;
}

void ri_api_subgrid_values(const ri_request *rq, size_t g, ri_field_set in,
                           double v[RI_F_COUNT])
{
    memcpy(v, rq->base, sizeof rq->base);
    for (size_t k = rq->n_axes; k-- > 0;) {
        const ri_axis *a = &rq->axes[k];
        if (in(a->field)) {
            v[a->field] = a->v[g % a->n];
            g /= a->n;
        }
    }
}

ri_wheel ri_api_wheel_of(const double v[RI_F_COUNT])
{
    return (ri_wheel){.M = v[RI_F_MASS],
                      .K = v[RI_F_K],
                      .c = v[RI_F_C],
                      .C_H = v[RI_F_CH],
                      .r = v[RI_F_RADIUS]};
}

void ri_api_case_values(const ri_request *rq, size_t i, double v[RI_F_COUNT], size_t *geom)
{
    size_t rest = i;
    memcpy(v, rq->base, sizeof rq->base);
    for (size_t k = rq->n_axes; k-- > 0;) {
        const ri_axis *a = &rq->axes[k];
        v[a->field] = a->v[rest % a->n];
        rest /= a->n;
    }
    if (geom) {
        *geom = ri_api_subgrid_index(rq, i, ri_api_field_geometric);
    }
}

static const char *geom_pointer(const ri_request *rq)
{
    for (size_t k = 0; k < rq->n_axes; k++) {
        if (ri_api_fields[rq->axes[k].field].geometric) {
            return "/sweep";
        }
    }
    return "/joint";
}

/* Dip depth d (m) of a dipped joint with field values v: given, or from the total dip angle
 * 2 alpha = 4 d / L (ri_joint_dip_angle). */
static double dip_depth_m(const ri_request *rq, const double v[RI_F_COUNT])
{
    if (rq->given[RI_F_ANGLE]) {
        return v[RI_F_ANGLE] * ri_api_fields[RI_F_ANGLE].to_si * v[RI_F_L] / 4.0;
    }
    return v[RI_F_D] * ri_api_fields[RI_F_D].to_si;
}

/* The core joint (SI) of the field values v (JSON units); profile arrays borrowed. */
static ri_joint joint_of(const ri_request *rq, const double v[RI_F_COUNT])
{
    return (ri_joint){.type = rq->type,
                      .w = v[RI_F_GAP] * 1e-3,
                      .h = rq->type == RI_JOINT_PROFILE ? 0.0 : v[RI_F_H] * 1e-3,
                      .d = rq->type == RI_JOINT_DIPPED ? dip_depth_m(rq, v) : 0.0,
                      .L = rq->type == RI_JOINT_DIPPED ? v[RI_F_L] : 0.0,
                      .profile_z = rq->profile_z,
                      .profile_y = rq->profile_y,
                      .profile_n = rq->profile_n};
}

static int build_geom(pctx *c, size_t g)
{
    ri_request *rq = c->rq;
    ri_geom *gm = &rq->geoms[g];
    double v[RI_F_COUNT];
    ri_error err = {0};
    ri_api_subgrid_values(rq, g, ri_api_field_geometric, v);
    gm->joint = joint_of(rq, v);
    gm->r = v[RI_F_RADIUS];
    if (rq->type == RI_JOINT_PROFILE &&
        check_profile_gap(c, v[RI_F_GAP],
                          rq->given[RI_F_GAP] == 2 ? "/sweep/gap_mm" : "/joint/gap_mm")) {
        return -1;
    }
    if (rq->type == RI_JOINT_DIPPED && rq->given[RI_F_ANGLE] &&
        gm->joint.d > RI_JOINT_D_MAX * (1.0 + 1e-12)) {
        const char *p = rq->given[RI_F_ANGLE] == 2 || rq->given[RI_F_L] == 2
                            ? "/sweep"
                            : "/joint/dip_angle_mrad";
        return ri_api_fail(c->pb, 422, p,
                           "%s: a dip angle of %g mrad over %g m is a dip depth of %g mm; at "
                           "most %g mm",
                           p, v[RI_F_ANGLE], v[RI_F_L], gm->joint.d * 1e3,
                           RI_JOINT_D_MAX * 1e3);
    }
    if (ri_joint_check(&gm->joint, &err) != RI_OK ||
        ri_api_cached_trajectory(&gm->joint, gm->r, &gm->traj_ref, &err) < 0) {
        const char *p = geom_pointer(rq);
        return ri_api_fail(c->pb, err.code == RI_ERR_NOMEM ? 500 : 422, p, "%s: %s", p,
                           err.msg);
    }
    gm->traj = ri_api_shared_get(gm->traj_ref);
    return 0;
}

double ri_api_case_duration(const ri_request *rq, const double v[RI_F_COUNT], size_t geom,
                            double lead_in)
{
    double zb, ze, xe;
    ri_trajectory_extent(rq->geoms[geom].traj, &zb, &ze, &xe);
    return (ze - zb + lead_in) / (v[RI_F_SPEED] / 3.6) + RI_API_SETTLE_ALLOWANCE_S;
}

/* Where the speed v of a case came from. */
static void speed_pointer(const ri_request *rq, double v, char p[PTR_LEN])
{
    snprintf(p, PTR_LEN, "/vehicle/speed_kmh");
    for (size_t k = 0; k < rq->n_axes; k++) {
        const ri_axis *a = &rq->axes[k];
        for (size_t i = 0; a->field == RI_F_SPEED && i < a->n; i++) {
            if (a->v[i] == v) {
                snprintf(p, PTR_LEN, "%s/%zu",
                         a->from_sweep ? "/sweep/speeds_kmh" : "/vehicle/speeds_kmh", i);
                return;
            }
        }
    }
}

static int build_cases(pctx *c)
{
    ri_request *rq = c->rq;
    rq->n_geoms = ri_api_subgrid_count(rq, ri_api_field_geometric);
    rq->geoms = calloc(rq->n_geoms, sizeof *rq->geoms);
    if (!rq->geoms) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    for (size_t g = 0; g < rq->n_geoms; g++) {
        if (build_geom(c, g)) {
            return -1;
        }
    }
    ri_sim_config def;
    ri_sim_config_default(&def);
    double samples = 0.0;
    for (size_t i = 0; i < rq->n_cases; i++) {
        double v[RI_F_COUNT];
        size_t g;
        ri_error err = {0};
        ri_api_case_values(rq, i, v, &g);
        const ri_wheel w = ri_api_wheel_of(v);
        if (ri_wheel_check(&w, &err) != RI_OK) {
            return ri_api_fail(c->pb, 422, "/vehicle", "/vehicle: %s", err.msg);
        }
        const double dur = ri_api_case_duration(rq, v, g, def.lead_in);
        if (dur > RI_API_MAX_DURATION_S) {
            char p[PTR_LEN];
            speed_pointer(rq, v[RI_F_SPEED], p);
            return ri_api_fail(c->pb, 422, p,
                               "%s = %g km/h is too slow for this joint: the case would need "
                               "%.0f s of simulated time (limit %g s)",
                               p, v[RI_F_SPEED], dur, RI_API_MAX_DURATION_S);
        }
        samples += dur * rq->sample_rate + 1.0;
    }
    rq->history_samples = samples;
    if (rq->history && samples > RI_API_MAX_HISTORY_SAMPLES) {
        return ri_api_fail(c->pb, 422, "/output/history",
                           "the history of these %zu cases could hold up to %.0f samples "
                           "(limit %.0f): set /output/history to false, lower "
                           "/output/sample_rate_hz or send fewer cases",
                           rq->n_cases, samples, RI_API_MAX_HISTORY_SAMPLES);
    }
    return 0;
}

/* ---------- entry points ---------- */

static int check_joint(pctx *c, const json_t *joint)
{
    ri_request *rq = c->rq;
    ri_error err = {0};
    if (parse_joint(c, joint) || dip_given_twice(c)) {
        return -1;
    }
    for (int f = 0; f < RI_F_COUNT; f++) {
        if (strcmp(ri_api_fields[f].group, "joint") == 0 && resolve_field(c, (ri_field)f)) {
            return -1;
        }
    }
    const ri_joint j = joint_of(rq, rq->base);
    if (rq->type == RI_JOINT_PROFILE &&
        check_profile_gap(c, rq->base[RI_F_GAP], "/joint/gap_mm")) {
        return -1;
    }
    if (ri_joint_check(&j, &err) != RI_OK) {
        return ri_api_fail(c->pb, 422, "/joint", "/joint: %s", err.msg);
    }
    return 0;
}

int ri_api_check_joint(const json_t *joint, ri_api_problem *pb)
{
    pctx c = {.rq = calloc(1, sizeof(ri_request)), .pb = pb, .speeds = NULL};
    if (!c.rq) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    const int rc = check_joint(&c, joint);
    ri_request_free(&c.rq);
    return rc;
}

void ri_request_free(ri_request **p)
{
    if (!p || !*p) {
        return;
    }
    ri_request *rq = *p;
    for (size_t k = 0; k < rq->n_axes; k++) {
        free(rq->axes[k].v);
    }
    for (size_t g = 0; rq->geoms && g < rq->n_geoms; g++) {
        ri_api_shared_release(&rq->geoms[g].traj_ref);
    }
    free(rq->geoms);
    ri_api_free_radiation(rq);
    free(rq->profile_x_m);
    free(rq->profile_dip_mm);
    free(rq->profile_z);
    free(rq->profile_y);
    json_decref(rq->model);
    free(rq);
    *p = NULL;
}

size_t ri_request_case_count(const ri_request *rq)
{
    return rq ? rq->n_cases : 0;
}

double ri_request_response_bytes(const ri_request *rq)
{
    if (!rq) {
        return 0.0;
    }
    double per_case = RI_API_CASE_BYTES +
                      (rq->geometry ? RI_API_GEOMETRY_NUMBERS * RI_API_NUMBER_BYTES : 0.0);
    double history =
        rq->history ? rq->history_samples * RI_API_HISTORY_COLUMNS * RI_API_NUMBER_BYTES : 0.0;
    return (double)rq->n_cases * per_case + history;
}

static const char *const top_keys[] = {"joint",  "vehicle",  "track",     "output", "sweep",
                                       "solver", "analysis", "radiation", "train"};

static int parse_all(pctx *c, json_t *root)
{
    if (!json_is_object(root)) {
        return ri_api_fail(c->pb, 422, "", "the request must be a JSON object (got %s)",
                           ri_api_json_kind(root));
    }
    const json_t *train = json_object_get(root, "train");
    const json_t *analysis = json_object_get(root, "analysis");
    json_t *implied = train && !analysis ? json_object() : NULL; /* the train implies it */
    if (ri_api_check_keys(root, "", top_keys, 9, c->pb) ||
        parse_joint(c, json_object_get(root, "joint")) ||
        parse_vehicle(c, json_object_get(root, "vehicle")) ||
        parse_sweep(c, json_object_get(root, "sweep")) || resolve_required(c) ||
        parse_track(c, json_object_get(root, "track")) ||
        parse_output(c, json_object_get(root, "output")) ||
        parse_solver(c, json_object_get(root, "solver")) ||
        ri_api_parse_acoustic(c->rq, implied ? implied : analysis,
                              json_object_get(root, "radiation"), c->pb) ||
        ri_api_parse_train(c->rq, train, c->pb) || build_cases(c) ||
        ri_api_build_radiation(c->rq, c->pb)) {
        json_decref(implied);
        return -1;
    }
    json_decref(implied);
    c->rq->model = ri_api_build_model(c->rq);
    if (!c->rq->model) {
        return ri_api_fail(c->pb, 500, "", "out of memory building the model");
    }
    return 0;
}

int ri_api_parse_json(json_t *root, ri_request **out, ri_api_problem *pb)
{
    ri_api_problem local;
    pctx c = {.rq = calloc(1, sizeof(ri_request)), .pb = pb ? pb : &local, .speeds = NULL};
    if (!out) {
        free(c.rq);
        return ri_api_fail(pb, 500, "", "ri_api_parse: out is NULL");
    }
    *out = NULL;
    if (!c.rq) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    c.rq->n_cases = 1;
    if (parse_all(&c, root)) {
        ri_request_free(&c.rq);
        return -1;
    }
    *out = c.rq;
    return 0;
}

int ri_api_parse(const char *body, size_t len, ri_request **out, ri_api_problem *pb)
{
    json_error_t e;
    /* any JSON value: one that is not an object is a 422 of parse_all, not a 400 */
    json_t *root = json_loadb(body ? body : "", body ? len : 0,
                              JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, &e);
    if (out) {
        *out = NULL;
    }
    if (!root) {
        ri_api_fail(pb, 400, "", "%s", e.text);
        if (pb) {
            pb->line = e.line > 0 ? e.line : 1;
            pb->column = e.column > 0 ? e.column : 1;
        }
        return -1;
    }
    const int rc = ri_api_parse_json(root, out, pb);
    json_decref(root);
    return rc;
}
