/* run.c — one case of a parsed request: configure ri_sim, run it, convert to JSON.
 *
 * Design: a case reads the immutable request only (its values come from the sweep grid,
 * its trajectory from the request's shared table), and writes only into the caller's
 * worker, so cases may run concurrently on different workers. The result is converted to
 * user units (kN, mm, km/h); every number is checked to be finite on the way: a non-finite
 * value fails the case with a problem instead of vanishing from the JSON. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"

ri_api_worker *ri_api_worker_new(void)
{
    ri_api_worker *wk = calloc(1, sizeof *wk);
    if (wk && (ri_sim_new(&wk->sim, NULL) < 0 || ri_spectrum_new(&wk->spec, NULL) < 0)) {
        ri_api_worker_free(&wk);
    }
    return wk;
}

void ri_api_worker_free(ri_api_worker **p)
{
    if (p && *p) {
        ri_sim_free(&(*p)->sim);
        ri_spectrum_free(&(*p)->spec);
        free(*p);
        *p = NULL;
    }
}

void ri_api_case_config(const ri_request *rq, size_t i, ri_sim_config *cfg)
{
    double v[RI_F_COUNT];
    size_t g;
    ri_api_case_values(rq, i, v, &g);
    ri_sim_config_default(cfg);
    cfg->V = v[RI_F_SPEED] * ri_api_fields[RI_F_SPEED].to_si;
    cfg->W = v[RI_F_LOAD] * ri_api_fields[RI_F_LOAD].to_si;
    cfg->wheel = ri_api_wheel_of(v);
    cfg->track = rq->fit;
    /* with the analysis the record is simulated at its rate; the history is then
     * resampled from it (history.c) */
    cfg->sample_rate = rq->acoustic ? rq->analysis_rate : rq->sample_rate;
    cfg->rtol = rq->rtol;
    /* sample only what is returned: the history needs every array; the analysis and P1/P2
     * (forces.c, every case) the force */
    cfg->output = rq->history ? RI_SIM_OUTPUT_ALL : RI_SIM_OUTPUT_FORCE;
    /* the record lives only while the case is converted (ri_api_run_config) on this
     * worker's workspace: it is not copied out */
    cfg->borrow = 1;
    cfg->max_duration = ri_api_case_duration(rq, v, g, cfg->lead_in);
}

/* "parameters": the speed, then every other swept field of this case. */
static json_t *parameters_json(const ri_request *rq, const double v[RI_F_COUNT], ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    ri_jb_num(b, o, ri_api_fields[RI_F_SPEED].key, v[RI_F_SPEED]);
    for (size_t k = 0; k < rq->n_axes; k++) {
        const ri_field f = rq->axes[k].field;
        if (f != RI_F_SPEED) {
            ri_jb_num(b, o, ri_api_fields[f].key, v[f]);
        }
    }
    return o;
}

static json_t *history_json(const ri_api_history *h, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    ri_jb_set(b, o, "time_s", ri_jb_array(b, "time_s", h->t, h->n, 1.0, NULL));
    ri_jb_set(b, o, "force_kn", ri_jb_array(b, "force_kn", h->f, h->n, 1e-3, NULL));
    ri_jb_set(b, o, "wheel_displacement_mm",
              ri_jb_array(b, "wheel_displacement_mm", h->x_w, h->n, 1e3, NULL));
    ri_jb_set(b, o, "rail_displacement_mm",
              ri_jb_array(b, "rail_displacement_mm", h->x_r, h->n, 1e3, NULL));
    ri_jb_set(b, o, "excitation_mm", ri_jb_array(b, "excitation_mm", h->x_o, h->n, 1e3, NULL));
    return o;
}

/* The history of case i on its grid (output.sample_rate_hz), from the record. */
static void case_history(const ri_request *rq, size_t g, const ri_sim_config *cfg,
                         const ri_sim_result *res, json_t *o, ri_jb *b)
{
    ri_api_history h;
    if (b->failed) {
        return;
    }
    if (ri_api_history_make(res, cfg, rq->geoms[g].traj, rq->sample_rate, &h) < 0) {
        ri_jb_fail(b, 1, "history");
        return;
    }
    ri_jb_set(b, o, "history", history_json(&h, b));
    ri_api_history_free(&h);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The grid: uniform over the disturbed stretch with a margin, plus the gap edges. */
static size_t geometry_grid(const ri_geom *gm, double **zs)
{
    double zb, ze, xe;
    ri_trajectory_extent(gm->traj, &zb, &ze, &xe);
    const double margin = fmax(0.05, 0.1 * (ze - zb));
    const double a = zb - margin, len = ze - zb + 2.0 * margin;
    size_t n = (size_t)ceil(len / RI_API_GEOMETRY_STEP_M) + 1;
    if (n > RI_API_GEOMETRY_MAX_POINTS) {
        n = RI_API_GEOMETRY_MAX_POINTS;
    }
    double *z = malloc((n + 2) * sizeof *z);
    if (!z) {
        return 0;
    }
    for (size_t i = 0; i < n; i++) {
        z[i] = a + len * (double)i / (double)(n - 1);
    }
    size_t m = n;
    const double half = 0.5 * gm->joint.w;
    if (half > 0.0 && -half > a && half < a + len) {
        z[m++] = -half;
        z[m++] = half;
        qsort(z, m, sizeof *z, cmp_double);
    }
    *zs = z;
    return m;
}

static json_t *geometry_json(const ri_geom *gm, ri_jb *b)
{
    double *z = NULL;
    const size_t n = b->failed ? 0 : geometry_grid(gm, &z);
    double *y = malloc((n ? n : 1) * sizeof *y), *xo = malloc((n ? n : 1) * sizeof *xo);
    unsigned char *gap = calloc(n ? n : 1, 1);
    json_t *o = NULL;
    if (!n || !y || !xo || !gap) {
        ri_jb_fail(b, 1, "geometry");
    } else {
        size_t cursor = 0;
        for (size_t i = 0; i < n; i++) {
            gap[i] = (unsigned char)(ri_joint_surface(&gm->joint, z[i], &y[i]) != 0);
            xo[i] = ri_trajectory_eval(gm->traj, z[i], NULL, &cursor);
        }
        o = ri_jb_object(b);
        ri_jb_set(b, o, "x_m", ri_jb_array(b, "x_m", z, n, 1.0, NULL));
        ri_jb_set(b, o, "rail_surface_mm", ri_jb_array(b, "rail_surface_mm", y, n, 1e3, gap));
        ri_jb_set(b, o, "wheel_centre_mm", ri_jb_array(b, "wheel_centre_mm", xo, n, 1e3, NULL));
    }
    free(z);
    free(y);
    free(xo);
    free(gap);
    return o;
}

static json_t *contact_loss_json(const ri_sim_result *res, ri_jb *b)
{
    json_t *a = b->failed ? NULL : json_array();
    for (size_t k = 0; k < res->n_loss; k++) {
        json_t *iv = ri_jb_object(b);
        ri_jb_num(b, iv, "start_s", res->loss[k].start);
        ri_jb_num(b, iv, "end_s", res->loss[k].end);
        ri_jb_append(b, a, iv);
    }
    return ri_jb_finish(b, a);
}

static json_t *warnings_json(const ri_api_warnings *ws, ri_jb *b)
{
    json_t *a = b->failed ? NULL : json_array();
    for (size_t k = 0; k < ws->n; k++) {
        ri_jb_append(b, a, json_string(ws->w[k]));
    }
    return ri_jb_finish(b, a);
}

static json_t *case_json(const ri_request *rq, size_t i, const ri_sim_result *res, int rc,
                         const ri_sim_config *cfg, const ri_api_acoustic *ac,
                         const ri_api_warnings *ws, ri_jb *b)
{
    double v[RI_F_COUNT];
    size_t g;
    ri_api_case_values(rq, i, v, &g);
    json_t *o = ri_jb_object(b);
    json_t *solver;
    ri_jb_set(b, o, "parameters", parameters_json(rq, v, b));
    ri_jb_num(b, o, "speed_kmh", v[RI_F_SPEED]);
    ri_jb_num(b, o, "peak_force_kn", res->peak_f * 1e-3);
    ri_jb_num(b, o, "peak_force_ratio", res->peak_f / cfg->W);
    ri_jb_num(b, o, "peak_time_s", res->peak_t);
    ri_jb_num(b, o, "min_force_kn", res->min_f * 1e-3);
    ri_jb_num(b, o, "min_time_s", res->min_t);
    ri_api_forces_json(rq, g, cfg, res, o, b);
    ri_jb_set(b, o, "contact_loss", contact_loss_json(res, b));
    ri_jb_num(b, o, "settled_time_s", res->settled_t);
    ri_jb_str(b, o, "status", rc == RI_NOT_SETTLED ? "not_settled" : "ok");
    if (ws->n) {
        ri_jb_set(b, o, "warnings", warnings_json(ws, b));
    }
    solver = ri_jb_object(b);
    ri_jb_int(b, solver, "steps", res->n_steps);
    ri_jb_int(b, solver, "rejected_steps", res->n_rejected);
    ri_jb_int(b, solver, "events", res->n_events);
    ri_jb_set(b, o, "solver", solver);
    if (ac) {
        ri_api_acoustic_json(rq, ac, o, b);
        ri_api_passby_json(rq, ac, cfg->V, o, b);
        ri_api_corrections_json(rq, i, o, b);
    }
    if (rq->history) {
        case_history(rq, g, cfg, res, o, b);
    }
    if (rq->geometry) {
        ri_jb_set(b, o, "geometry", geometry_json(&rq->geoms[g], b));
    }
    return ri_jb_finish(b, o);
}

static int sim_problem(int rc, const ri_error *err, size_t i, double speed, ri_api_problem *pb)
{
    const int status = rc == RI_ERR_CANCELLED ? 503 : rc == RI_ERR_INPUT ? 422 : 500;
    return ri_api_fail(pb, status, "", "case %zu (speed_kmh = %g): %s: %s", i, speed,
                       ri_status_name(rc), err->msg[0] ? err->msg : ri_status_text(rc));
}

int ri_api_run_config(const ri_request *rq, size_t i, ri_api_worker *wk,
                      const ri_sim_config *cfg, json_t **case_out, ri_api_problem *pb)
{
    double v[RI_F_COUNT];
    size_t g;
    ri_sim_result res;
    ri_error err = {0};
    ri_api_warnings ws = {.n = 0};
    ri_api_acoustic ac;
    memset(&res, 0, sizeof res);
    *case_out = NULL;
    ri_api_case_values(rq, i, v, &g);
    const int rc = ri_sim_run(wk->sim, cfg, rq->geoms[g].traj, &res, &err);
    if (rc < 0) {
        return sim_problem(rc, &err, i, v[RI_F_SPEED], pb);
    }
    if (rc == RI_NOT_SETTLED) {
        ri_api_warn(&ws,
                    "the contact force had not settled to within %g of the static load when "
                    "the simulation stopped at t = %.4g s",
                    cfg->settle_tol, res.t_end);
    }
    if (rq->acoustic && ri_api_acoustic_compute(rq, wk, i, cfg, &res, &ac, &ws, pb) < 0) {
        ri_sim_result_free(&res);
        return -1;
    }
    ri_jb b = {0};
    *case_out = case_json(rq, i, &res, rc, cfg, rq->acoustic ? &ac : NULL, &ws, &b);
    ri_sim_result_free(&res);
    if (b.failed == 2) {
        return ri_api_fail(pb, 500, "",
                           "case %zu (speed_kmh = %g): the computation produced a non-finite "
                           "%s",
                           i, v[RI_F_SPEED], b.what);
    }
    if (!*case_out) {
        return ri_api_fail(pb, 500, "", "case %zu: out of memory building the result", i);
    }
    return 0;
}

int ri_api_run_case(const ri_request *rq, size_t i, ri_api_worker *wk, ri_api_stop_fn stop,
                    void *stop_ctx, json_t **case_out, ri_api_problem *pb)
{
    if (case_out) {
        *case_out = NULL;
    }
    if (!rq || !wk || !case_out || i >= rq->n_cases) {
        return ri_api_fail(pb, 500, "", "ri_api_run_case: bad arguments (case %zu of %zu)", i,
                           rq ? rq->n_cases : 0);
    }
    ri_sim_config cfg;
    ri_api_case_config(rq, i, &cfg);
    cfg.should_stop = stop;
    cfg.stop_ctx = stop_ctx;
    return ri_api_run_config(rq, i, wk, &cfg, case_out, pb);
}
