/* acoustic.c — request "analysis" and "radiation" (issue 3): force spectrum, equivalent
 * roughness (eq. 9), sound power (section 5), equivalent continuous level over the joint
 * spacing, rolling noise, and the joint as a CNOSSOS-EU impact roughness.
 *
 * Design: everything is validated at parse time, like the rest of the request; the
 * radiation models depend on the wheel and the static load only, so one is built per
 * point of that sub-grid and shared (read-only) by every case using it. Per case the
 * worker's spectrum workspace transforms the simulated force over the window, which starts
 * when the wheel enters the disturbed stretch; the radiation model turns the equivalent
 * roughness into band powers. Levels of bands that hold no energy are -inf dB and are
 * written as null; any NaN fails the case. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"
#include "cache.h"

#define PTR_LEN 256

const char *const ri_api_rad_model_names[2] = {"cnossos", "physics"};
const char *const ri_api_wheel_rough_names[3] = {"cast_iron", "composite", "disc"};
const char *const ri_api_rail_rough_names[2] = {"E", "M"};

static int parse_analysis(ri_request *rq, const json_t *a, ri_api_problem *pb)
{
    static const char *const keys[] = {"window_s", "bands_hz", "joint_spacing_m",
                                       "sample_rate_hz"};
    const json_t *v;
    rq->window_s = RI_SPECTRUM_T_DEFAULT;
    rq->bands = ri_band_range_all();
    rq->joint_spacing = 18.0;
    rq->analysis_rate = RI_SPECTRUM_FS_DEFAULT;
    if (!a) {
        return 0;
    }
    if (ri_api_want_object(a, "/analysis", pb) ||
        ri_api_check_keys((json_t *)a, "/analysis", keys, 4, pb)) {
        return -1;
    }
    if ((v = json_object_get(a, "sample_rate_hz")) &&
        (ri_api_get_number(v, "/analysis/sample_rate_hz", &rq->analysis_rate, pb) ||
         ri_api_check_range(rq->analysis_rate, RI_API_MIN_SAMPLE_RATE, RI_API_MAX_SAMPLE_RATE,
                            0, "Hz", "/analysis/sample_rate_hz", pb))) {
        return -1;
    }
    if ((v = json_object_get(a, "window_s")) &&
        (ri_api_get_number(v, "/analysis/window_s", &rq->window_s, pb) ||
         ri_api_check_range(rq->window_s, 0.01, 2.0, 0, "s", "/analysis/window_s", pb))) {
        return -1;
    }
    if ((v = json_object_get(a, "joint_spacing_m")) &&
        (ri_api_get_number(v, "/analysis/joint_spacing_m", &rq->joint_spacing, pb) ||
         ri_api_check_range(rq->joint_spacing, 1.0, 1000.0, 0, "m", "/analysis/joint_spacing_m",
                            pb))) {
        return -1;
    }
    if ((v = json_object_get(a, "bands_hz"))) {
        double *f = NULL;
        size_t n = 0;
        ri_error err = {0};
        if (ri_api_get_number_list(v, "/analysis/bands_hz", 2, 2, &f, &n, pb)) {
            return -1;
        }
        const int rc = ri_band_range_from_hz(f[0], f[1], &rq->bands, &err);
        free(f);
        if (rc != RI_OK) {
            return ri_api_fail(pb, 422, "/analysis/bands_hz",
                               "/analysis/bands_hz must be [lowest, highest] one-third-octave "
                               "band centres within 50-10000 Hz: %s",
                               err.msg);
        }
    }
    return 0;
}

static int parse_track_type(ri_request *rq, const json_t *v, ri_api_problem *pb)
{
    const char *ptr = "/radiation/track_type";
    if (ri_api_want_type(v, json_is_string(v), "a string", ptr, pb)) {
        return -1;
    }
    if (strcmp(json_string_value(v), "auto") == 0) {
        return 0;
    }
    int col = 0;
    ri_error err = {0};
    if (ri_cnossos_column_find(RI_CNOSSOS_G3A, json_string_value(v), &col, &err) != RI_OK) {
        return ri_api_fail(pb, 422, ptr, "%s must be \"auto\" or a CNOSSOS-EU G-3a column: %s",
                           ptr, err.msg);
    }
    rq->track_type = (ri_cnossos_track)col;
    rq->track_type_auto = 0;
    return 0;
}

static int parse_radiation(ri_request *rq, const json_t *r, ri_api_problem *pb)
{
    static const char *const keys[] = {"model", "track_type", "wheel_diameter_mm",
                                       "wheel_roughness", "rail_roughness"};
    const json_t *v;
    int k = 0;
    rq->rad_mode = RI_RADIATION_CNOSSOS;
    rq->track_type_auto = 1;
    rq->track_type = ri_cnossos_track_select(
        RI_CNOSSOS_SLEEPER_MONO_BLOCK,
        ri_cnossos_pad_stiffness(&rq->track, RI_SLEEPER_SPACING_DEFAULT));
    rq->wheel_rough = RI_CNOSSOS_WHEEL_CAST_IRON;
    rq->rail_rough = RI_CNOSSOS_RAIL_E;
    if (!r) {
        return 0;
    }
    if (ri_api_want_object(r, "/radiation", pb) ||
        ri_api_check_keys((json_t *)r, "/radiation", keys, 5, pb)) {
        return -1;
    }
    if ((v = json_object_get(r, "model"))) {
        if (ri_api_get_enum(v, "/radiation/model", ri_api_rad_model_names, 2, &k, pb)) {
            return -1;
        }
        rq->rad_mode = (ri_radiation_mode)k;
    }
    if ((v = json_object_get(r, "track_type")) && parse_track_type(rq, v, pb)) {
        return -1;
    }
    if ((v = json_object_get(r, "wheel_diameter_mm"))) {
        if (ri_api_get_number(v, "/radiation/wheel_diameter_mm", &rq->wheel_diam_mm, pb) ||
            ri_api_check_range(rq->wheel_diam_mm, 300.0, 1500.0, 0, "mm",
                               "/radiation/wheel_diameter_mm", pb)) {
            return -1;
        }
        rq->wheel_diam_given = 1;
    }
    if ((v = json_object_get(r, "wheel_roughness"))) {
        if (ri_api_get_enum(v, "/radiation/wheel_roughness", ri_api_wheel_rough_names, 3, &k,
                            pb)) {
            return -1;
        }
        rq->wheel_rough = (ri_cnossos_wheel_rough)k;
    }
    if ((v = json_object_get(r, "rail_roughness"))) {
        if (ri_api_get_enum(v, "/radiation/rail_roughness", ri_api_rail_rough_names, 2, &k,
                            pb)) {
            return -1;
        }
        rq->rail_rough = (ri_cnossos_rail_rough)k;
    }
    return 0;
}

int ri_api_parse_acoustic(ri_request *rq, const json_t *analysis, const json_t *radiation,
                          ri_api_problem *pb)
{
    rq->acoustic = analysis != NULL || radiation != NULL;
    if (parse_analysis(rq, analysis, pb) || parse_radiation(rq, radiation, pb)) {
        return -1;
    }
    if (!rq->acoustic) {
        return 0;
    }
    /* the simulation runs at the analysis rate; output.sample_rate_hz is the history's */
    const double need = 2.0 * ri_band_upper(rq->bands.hi);
    if (rq->analysis_rate < need) {
        return ri_api_fail(pb, 422, "/analysis/sample_rate_hz",
                           "/analysis/sample_rate_hz must be >= %.0f Hz (twice the upper edge "
                           "of the %g Hz band, the highest in /analysis/bands_hz) (got %g)",
                           need, ri_band_nominal(rq->bands.hi), rq->analysis_rate);
    }
    return 0;
}

int ri_api_build_radiation(ri_request *rq, ri_api_problem *pb)
{
    if (!rq->acoustic) {
        return 0;
    }
    rq->n_rad = ri_api_subgrid_count(rq, ri_api_field_wheel);
    rq->rad = calloc(rq->n_rad, sizeof(ri_radiation_model *)); /* an array of pointers */
    rq->rad_ref = calloc(rq->n_rad, sizeof(ri_api_shared *));
    if (!rq->rad || !rq->rad_ref) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    for (size_t g = 0; g < rq->n_rad; g++) {
        double v[RI_F_COUNT];
        ri_radiation_config c;
        ri_error err = {0};
        ri_api_subgrid_values(rq, g, ri_api_field_wheel, v);
        memset(&c, 0, sizeof c); /* its bytes are the cache key (cache.c) */
        ri_radiation_config_default(&c);
        c.mode = rq->rad_mode;
        c.track = rq->track;
        c.wheel = ri_api_wheel_of(v);
        c.W = v[RI_F_LOAD] * ri_api_fields[RI_F_LOAD].to_si;
        c.track_type = rq->track_type;
        c.wheel_diam = rq->wheel_diam_given
                           ? ri_cnossos_wheel_diam_nearest(rq->wheel_diam_mm * 1e-3)
                           : RI_CNOSSOS_WHEEL_AUTO;
        if (ri_api_cached_radiation(&c, &rq->rad_ref[g], &err) < 0) {
            return ri_api_fail(pb, err.code == RI_ERR_NOMEM ? 500 : 422, "/radiation",
                               "/radiation: %s", err.msg);
        }
        rq->rad[g] = ri_api_shared_get(rq->rad_ref[g]);
    }
    return 0;
}

void ri_api_free_radiation(ri_request *rq)
{
    for (size_t g = 0; rq->rad_ref && g < rq->n_rad; g++) {
        ri_api_shared_release(&rq->rad_ref[g]);
    }
    free(rq->rad);
    free(rq->rad_ref);
    rq->rad = NULL;
    rq->rad_ref = NULL;
}

void ri_api_acoustic_model(const ri_request *rq, json_t *model, ri_jb *b)
{
    if (!rq->acoustic) {
        return;
    }
    const double band[2] = {ri_band_nominal(rq->bands.lo), ri_band_nominal(rq->bands.hi)};
    json_t *a = ri_jb_object(b);
    ri_jb_num(b, a, "window_s", rq->window_s);
    ri_jb_set(b, a, "bands_hz", ri_jb_array(b, "bands_hz", band, 2, 1.0, NULL));
    ri_jb_num(b, a, "joint_spacing_m", rq->joint_spacing);
    ri_jb_num(b, a, "sample_rate_hz", rq->analysis_rate);
    ri_jb_set(b, model, "analysis", a);

    json_t *r = ri_jb_object(b);
    ri_jb_str(b, r, "model", ri_api_rad_model_names[rq->rad_mode]);
    ri_jb_str(b, r, "track_type", ri_cnossos_column_name(RI_CNOSSOS_G3A, (int)rq->track_type));
    if (rq->wheel_diam_given) {
        ri_jb_num(b, r, "wheel_diameter_mm", rq->wheel_diam_mm);
    } else if (rq->given[RI_F_RADIUS] == 1) {
        ri_jb_num(b, r, "wheel_diameter_mm", 2e3 * rq->base[RI_F_RADIUS]);
    }
    ri_jb_str(b, r, "wheel_roughness", ri_api_wheel_rough_names[rq->wheel_rough]);
    ri_jb_str(b, r, "rail_roughness", ri_api_rail_rough_names[rq->rail_rough]);
    ri_jb_num(b, r, "sleeper_spacing_m", RI_SLEEPER_SPACING_DEFAULT);
    ri_jb_bool(b, r, "joint_correction", 1);
    ri_jb_set(b, model, "radiation", r);
}

int ri_api_acoustic_compute(const ri_request *rq, ri_api_worker *wk, size_t i,
                            const ri_sim_config *cfg, const ri_sim_result *res,
                            ri_api_acoustic *ac, ri_api_warnings *ws, ri_api_problem *pb)
{
    size_t g;
    double v[RI_F_COUNT], zb, ze, xe;
    ri_error err = {0};
    ri_api_case_values(rq, i, v, &g);
    ri_trajectory_extent(rq->geoms[g].traj, &zb, &ze, &xe);
    const ri_force_record rec = {res->f, res->n, res->dt, res->t0, cfg->W};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.T = rq->window_s;
    o.t_start = (zb - cfg->lead_in) / cfg->V; /* where the run starts: 0.1 m before the event */
    o.f_max = ri_band_upper(rq->bands.hi);
    o.decimate = 1;   /* only the lines up to f_max are used */
    o.keep_lines = 0; /* and only the band levels */
    const ri_eq9_model m9 = {&cfg->wheel, &cfg->track, cfg->W};
    int rc = ri_spectrum_compute(wk->spec, &rec, &o, &m9, &ac->sp, &err);
    if (rc < 0) {
        return ri_api_fail(pb, 500, "", "case %zu: force spectrum: %s", i, err.msg);
    }
    if (rc == RI_WINDOW_EXTENDED) {
        ri_api_warn(ws,
                    "the impact lasts longer than the %g s analysis window: the window was "
                    "lengthened to %.4g s (levels are averages over it)",
                    rq->window_s, ac->sp.T);
    }
    const ri_radiation_model *m = rq->rad[ri_api_subgrid_index(rq, i, ri_api_field_wheel)];
    if (ri_radiation_predict(m, ac->sp.L_R, rq->bands, &ac->rad, &err) < 0) {
        return ri_api_fail(pb, 500, "", "case %zu: sound power: %s", i, err.msg);
    }
    ri_rolling_config rcfg;
    ri_rolling_config_default(&rcfg, cfg->V);
    rcfg.wheel_rough = rq->wheel_rough;
    rcfg.rail_rough = rq->rail_rough;
    ac->roll_ok = ri_rolling_noise(m, &rcfg, &ac->roll, &err) >= 0;
    if (!ac->roll_ok) {
        ri_api_warn(ws, "rolling_noise_dba is null: %s", err.msg);
    } else if (ac->roll.bands.lo > rq->bands.lo || ac->roll.bands.hi < rq->bands.hi) {
        ri_api_warn(ws,
                    "rolling_noise_dba covers only %g-%g Hz at this speed (the CNOSSOS-EU "
                    "roughness wavelengths)",
                    ri_band_nominal(ac->roll.bands.lo), ri_band_nominal(ac->roll.bands.hi));
    }
    ac->leq = ri_level_eq_joints(ac->rad.LA_total, ac->sp.T, cfg->V, rq->joint_spacing);
    ac->imp_ok =
        ri_impact_roughness(ac->sp.L_R, rq->bands, ac->sp.T, cfg->V, 1.0 / rq->joint_spacing,
                            ac->L_imp, &ac->j_lo, &ac->j_hi, &err) >= 0;
    if (!ac->imp_ok) {
        ri_api_warn(ws, "cnossos_impact_roughness_db is null: %s", err.msg);
    }
    return 0;
}

/* {"wheel": [...], "track": [...], "total": [...] (+ "rail", "sleeper")} or the A-weighted
 * scalars of the same sources. */
static json_t *power_json(const ri_request *rq, const ri_radiation_result *r, int weighted,
                          ri_jb *b)
{
    const char *names[] = {"wheel", "track", "total", "rail", "sleeper"};
    const double *bands[] = {r->L_wheel, r->L_track, r->L_total, r->L_rail, r->L_sleeper};
    const double dba[] = {r->LA_wheel, r->LA_track, r->LA_total, r->LA_rail, r->LA_sleeper};
    const size_t n = rq->rad_mode == RI_RADIATION_PHYSICS ? 5 : 3;
    json_t *o = ri_jb_object(b);
    for (size_t k = 0; k < n; k++) {
        if (weighted) {
            ri_jb_level(b, o, names[k], dba[k]);
        } else {
            ri_jb_set(b, o, names[k],
                      ri_jb_levels(b, names[k], bands[k], rq->bands.lo, rq->bands.hi));
        }
    }
    return o;
}

static json_t *impact_roughness_json(const ri_api_acoustic *ac, ri_jb *b)
{
    if (!ac->imp_ok) {
        return json_null();
    }
    double lam[RI_WAVEBANDS_N];
    for (size_t j = ac->j_lo; j <= ac->j_hi; j++) {
        lam[j] = ri_waveband_nominal(j) * 1e3;
    }
    json_t *o = ri_jb_object(b);
    ri_jb_set(
        b, o, "wavelength_mm",
        ri_jb_array(b, "wavelength_mm", lam + ac->j_lo, ac->j_hi - ac->j_lo + 1, 1.0, NULL));
    ri_jb_set(b, o, "level_db", ri_jb_levels(b, "level_db", ac->L_imp, ac->j_lo, ac->j_hi));
    return o;
}

void ri_api_acoustic_json(const ri_request *rq, const ri_api_acoustic *ac, json_t *o, ri_jb *b)
{
    double f[RI_BANDS_N];
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        f[i] = ri_band_nominal(i);
    }
    const size_t lo = rq->bands.lo, hi = rq->bands.hi;
    ri_jb_num(b, o, "analysis_window_s", ac->sp.T);
    ri_jb_num(b, o, "analysis_window_start_s", ac->sp.t_w);
    ri_jb_set(b, o, "bands_hz", ri_jb_array(b, "bands_hz", f + lo, hi - lo + 1, 1.0, NULL));
    ri_jb_set(b, o, "force_level_db", ri_jb_levels(b, "force_level_db", ac->sp.L_F, lo, hi));
    ri_jb_set(b, o, "equivalent_roughness_db",
              ri_jb_levels(b, "equivalent_roughness_db", ac->sp.L_R, lo, hi));
    ri_jb_set(b, o, "sound_power_db", power_json(rq, &ac->rad, 0, b));
    ri_jb_set(b, o, "sound_power_dba", power_json(rq, &ac->rad, 1, b));
    ri_jb_level(b, o, "equivalent_continuous_dba", ac->leq);
    if (ac->roll_ok) {
        ri_jb_level(b, o, "rolling_noise_dba", ac->roll.LA_total);
    } else {
        ri_jb_set(b, o, "rolling_noise_dba", json_null());
    }
    ri_jb_set(b, o, "cnossos_impact_roughness_db", impact_roughness_json(ac, b));
}
