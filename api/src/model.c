/* model.c — the resolved "model" echo, the response envelope and ri_api_predict().
 *
 * Design: the model object is built once at parse time (ri_api_build_model) from the
 * resolved request, in user units, with every default filled in; each response gets a
 * deep copy, so responses built on different threads share no mutable JSON. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"

#ifndef RI_VERSION
#define RI_VERSION "unknown"
#endif

static int axis_of(const ri_request *rq, ri_field f)
{
    for (size_t k = 0; k < rq->n_axes; k++) {
        if (rq->axes[k].field == f) {
            return (int)k;
        }
    }
    return -1;
}

/* Given (not swept) fields of one group, in table order. */
static void group_scalars(const ri_request *rq, const char *group, json_t *o, ri_jb *b)
{
    for (int f = 0; f < RI_F_COUNT; f++) {
        if (strcmp(ri_api_fields[f].group, group) == 0 && rq->given[f] == 1) {
            ri_jb_num(b, o, ri_api_fields[f].key, rq->base[f]);
        }
    }
}

/* The dip angle (mrad) shared by every geometry of the request, or NaN if they differ. */
static double common_dip_angle_mrad(const ri_request *rq)
{
    const double a = ri_joint_dip_angle(&rq->geoms[0].joint);
    for (size_t g = 1; g < rq->n_geoms; g++) {
        if (ri_joint_dip_angle(&rq->geoms[g].joint) != a) {
            return NAN;
        }
    }
    return a * 1e3;
}

static json_t *joint_json(const ri_request *rq, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    ri_jb_str(b, o, "type", ri_api_joint_type_names[rq->type]);
    group_scalars(rq, "joint", o, b);
    /* the dip the geometry has, in both forms, where no sweep changes it */
    if (rq->type == RI_JOINT_DIPPED && rq->given[RI_F_ANGLE] == 1 && rq->n_geoms > 0 &&
        !rq->given[RI_F_D]) {
        const double d = rq->geoms[0].joint.d;
        int same = 1;
        for (size_t g = 1; g < rq->n_geoms; g++) {
            same = same && rq->geoms[g].joint.d == d;
        }
        if (same) {
            ri_jb_num(b, o, "dip_depth_mm", d * 1e3);
        }
    }
    if (rq->n_geoms > 0 && rq->given[RI_F_ANGLE] != 1) {
        const double a = common_dip_angle_mrad(rq);
        if (!isnan(a)) {
            ri_jb_num(b, o, "dip_angle_mrad", a);
        }
    }
    if (rq->type == RI_JOINT_PROFILE) {
        json_t *p = ri_jb_object(b);
        ri_jb_set(b, p, "x_m",
                  ri_jb_array(b, "x_m", rq->profile_x_m, rq->profile_n, 1.0, NULL));
        ri_jb_set(b, p, "dip_mm",
                  ri_jb_array(b, "dip_mm", rq->profile_dip_mm, rq->profile_n, 1.0, NULL));
        ri_jb_set(b, o, "profile", p);
    }
    return o;
}

static json_t *vehicle_json(const ri_request *rq, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    if (rq->speed_list) {
        const ri_axis *a = &rq->axes[axis_of(rq, RI_F_SPEED)];
        ri_jb_set(b, o, "speeds_kmh", ri_jb_array(b, "speeds_kmh", a->v, a->n, 1.0, NULL));
    }
    group_scalars(rq, "vehicle", o, b);
    return o;
}

static json_t *fit_json(const ri_request *rq, ri_jb *b)
{
    static const char *const origins[] = {"published", "fitted", "user"};
    const ri_fit_report *r = &rq->fit_report;
    const double band[2] = {r->f_lo, r->f_hi};
    json_t *o = ri_jb_object(b);
    ri_jb_set(b, o, "a", ri_jb_array(b, "a", rq->fit.a, 4, 1.0, NULL));
    ri_jb_set(b, o, "b", ri_jb_array(b, "b", rq->fit.b, 4, 1.0, NULL));
    ri_jb_str(b, o, "origin", origins[rq->fit_origin]);
    ri_jb_set(b, o, "band_hz", ri_jb_array(b, "band_hz", band, 2, 1.0, NULL));
    ri_jb_num(b, o, "max_error_db", r->max_err_db);
    ri_jb_num(b, o, "max_error_at_hz", r->f_max_err);
    ri_jb_num(b, o, "rms_error_db", r->rms_err_db);
    ri_jb_num(b, o, "max_phase_error_deg", r->max_phase_err_deg);
    return o;
}

static json_t *track_json(const ri_request *rq, ri_jb *b)
{
    static const char *const sources[] = {"preset", "parameters", "user"};
    json_t *o = ri_jb_object(b);
    ri_jb_str(b, o, "source", sources[rq->track_source]);
    if (rq->preset) {
        ri_jb_str(b, o, "preset", rq->preset);
    }
    ri_jb_set(b, o, "parameters", ri_api_track_params_json(&rq->track, b));
    ri_jb_set(b, o, "receptance_fit", fit_json(rq, b));
    if (rq->receptance_out) {
        int wheel_swept = 0;
        for (int f = RI_F_LOAD; f <= RI_F_CH; f++) {
            wheel_swept = wheel_swept || rq->given[f] == 2;
        }
        const ri_wheel w = ri_api_wheel_of(rq->base);
        ri_jb_set(b, o, "receptance",
                  ri_api_receptance_json(&rq->track, &rq->fit, wheel_swept ? NULL : &w, b));
    }
    return o;
}

static json_t *sweep_json(const ri_request *rq, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    for (size_t k = 0; k < rq->n_axes; k++) {
        const ri_axis *a = &rq->axes[k];
        if (a->from_sweep) {
            const char *key = ri_api_fields[a->field].sweep_key;
            ri_jb_set(b, o, key, ri_jb_array(b, key, a->v, a->n, 1.0, NULL));
        }
    }
    return o;
}

static json_t *output_json(const ri_request *rq, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    ri_jb_bool(b, o, "history", rq->history);
    ri_jb_num(b, o, "sample_rate_hz", rq->sample_rate);
    ri_jb_bool(b, o, "geometry", rq->geometry);
    ri_jb_bool(b, o, "receptance", rq->receptance_out);
    return o;
}

static json_t *solver_json(const ri_request *rq, ri_jb *b)
{
    ri_sim_config def;
    ri_sim_config_default(&def);
    json_t *o = ri_jb_object(b);
    ri_jb_num(b, o, "rtol", rq->rtol);
    ri_jb_num(b, o, "lead_in_m", def.lead_in);
    ri_jb_num(b, o, "settle_tolerance", def.settle_tol);
    ri_jb_num(b, o, "settle_allowance_s", RI_API_SETTLE_ALLOWANCE_S);
    ri_jb_int(b, o, "max_steps", def.max_steps);
    return o;
}

json_t *ri_api_build_model(const ri_request *rq)
{
    ri_jb b = {0};
    json_t *m = ri_jb_object(&b);
    ri_jb_str(&b, m, "version", RI_VERSION);
    ri_jb_str(&b, m, "contract", "v1");
    ri_jb_set(&b, m, "joint", joint_json(rq, &b));
    ri_jb_set(&b, m, "vehicle", vehicle_json(rq, &b));
    ri_jb_set(&b, m, "track", track_json(rq, &b));
    for (size_t k = 0; k < rq->n_axes; k++) {
        if (rq->axes[k].from_sweep) {
            ri_jb_set(&b, m, "sweep", sweep_json(rq, &b));
            break;
        }
    }
    ri_jb_set(&b, m, "output", output_json(rq, &b));
    ri_jb_set(&b, m, "solver", solver_json(rq, &b));
    ri_api_acoustic_model(rq, m, &b);
    ri_api_train_model(rq, m, &b);
    ri_jb_int(&b, m, "case_count", (long long)rq->n_cases);
    return ri_jb_finish(&b, m);
}

json_t *ri_api_response(const ri_request *rq, json_t *cases)
{
    if (!rq || !json_is_array(cases)) {
        return NULL;
    }
    ri_jb b = {0};
    json_t *o = ri_jb_object(&b);
    /* shared, not copied: rq is immutable, and a deep copy was ~70 k instructions per job */
    ri_jb_set(&b, o, "model", json_incref(rq->model));
    ri_jb_set(&b, o, "cases", json_incref(cases));
    return ri_jb_finish(&b, o);
}

int ri_api_exit_code(const ri_api_problem *pb)
{
    return pb && (pb->status == 400 || pb->status == 422) ? 2 : 1;
}

json_t *ri_api_predict(const char *body, size_t len, ri_api_problem *pb)
{
    ri_request *rq = NULL;
    if (ri_api_parse(body, len, &rq, pb) != 0) {
        return NULL;
    }
    ri_api_worker *wk = ri_api_worker_new();
    json_t *cases = json_array();
    json_t *out = NULL;
    int ok = wk && cases;
    if (!ok) {
        ri_api_fail(pb, 500, "", "out of memory");
    }
    for (size_t i = 0; ok && i < rq->n_cases; i++) {
        json_t *c = NULL;
        ok = ri_api_run_case(rq, i, wk, NULL, NULL, &c, pb) == 0;
        if (ok && json_array_append_new(cases, c) != 0) {
            ok = 0;
            ri_api_fail(pb, 500, "", "out of memory");
        }
    }
    if (ok) {
        out = ri_api_response(rq, cases);
        if (!out) {
            ri_api_fail(pb, 500, "", "out of memory");
        }
    }
    json_decref(cases);
    ri_api_worker_free(&wk);
    ri_request_free(&rq);
    return out;
}
