/* presets.c — the choices and limits of the v1 request as a document (GET /v1/presets).
 *
 * Design: built from the same tables the parser validates against (ri_api_fields, the
 * track fields, the enum names of acoustic.c via the CNOSSOS-EU accessors), so what a
 * client is offered is exactly what the parser accepts. */
#include <stdio.h>
#include <string.h>

#include "api_internal.h"

json_t *ri_api_track_params_json(const ri_track_params *p, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    for (size_t g = 0; g < RI_API_N_TRACK_GROUPS; g++) {
        json_t *grp = ri_jb_object(b);
        for (size_t i = 0; i < RI_API_N_TRACK_FIELDS; i++) {
            const ri_track_field *tf = &ri_api_track_fields[i];
            if (strcmp(tf->group, ri_api_track_groups[g]) == 0) {
                ri_jb_num(b, grp, tf->key, *(const double *)((const char *)p + tf->off));
            }
        }
        ri_jb_set(b, o, ri_api_track_groups[g], grp);
    }
    return o;
}

static json_t *track_preset(const char *id, const char *description, int published, ri_jb *b)
{
    ri_track_params p;
    ri_track_params_table1(&p);
    json_t *o = ri_jb_object(b);
    ri_jb_str(b, o, "id", id);
    ri_jb_str(b, o, "description", description);
    ri_jb_set(b, o, "parameters", ri_api_track_params_json(&p, b));
    ri_wheel w;
    ri_wheel_table1(&w);
    ri_rational fit;
    if (ri_api_preset_fit(published ? 0 : 1, &fit) < 0) {
        ri_jb_fail(b, 2, "receptance");
    }
    ri_jb_set(b, o, "receptance", ri_api_receptance_json(&p, &fit, &w, b));
    if (published) {
        ri_rational h;
        ri_rational_wu_thompson_2003(&h);
        json_t *f = ri_jb_object(b);
        ri_jb_set(b, f, "a", ri_jb_array(b, "a", h.a, 4, 1.0, NULL));
        ri_jb_set(b, f, "b", ri_jb_array(b, "b", h.b, 4, 1.0, NULL));
        ri_jb_set(b, o, "receptance_fit", f);
    }
    return o;
}

static json_t *string_list(const char *const *s, size_t n, ri_jb *b)
{
    json_t *a = b->failed ? NULL : json_array();
    for (size_t k = 0; k < n; k++) {
        ri_jb_append(b, a, json_string(s[k]));
    }
    return a;
}

static json_t *wheels(ri_jb *b)
{
    json_t *a = b->failed ? NULL : json_array();
    json_t *o = ri_jb_object(b), *v = ri_jb_object(b);
    ri_jb_str(b, o, "id", "table1");
    ri_jb_str(b, o, "description", "Table 1 wheel (the default); request keys under /vehicle");
    for (int f = RI_F_LOAD; f <= RI_F_CH; f++) {
        ri_jb_num(b, v, ri_api_fields[f].key, ri_api_fields[f].def);
    }
    ri_jb_set(b, o, "vehicle", v);
    return ri_jb_append(b, a, o);
}

static json_t *radiation(ri_jb *b)
{
    static const char *const descriptions[2] = {
        [RI_RADIATION_CNOSSOS] =
            "wheel and track from the CNOSSOS-EU G-3b / G-3a transfer functions",
        [RI_RADIATION_PHYSICS] =
            "track from rail and sleeper radiation physics, wheel from G-3b"};
    json_t *o = ri_jb_object(b);
    json_t *m = b->failed ? NULL : json_array();
    for (size_t k = 0; k < 2; k++) {
        json_t *e = ri_jb_object(b);
        ri_jb_str(b, e, "name", ri_api_rad_model_names[k]);
        ri_jb_str(b, e, "description", descriptions[k]);
        ri_jb_append(b, m, e);
    }
    ri_jb_set(b, o, "models", m);
    json_t *t = b->failed ? NULL : json_array();
    ri_jb_append(b, t, json_string("auto"));
    for (int c = 0; c < ri_cnossos_column_count(RI_CNOSSOS_G3A); c++) {
        ri_jb_append(b, t, json_string(ri_cnossos_column_name(RI_CNOSSOS_G3A, c)));
    }
    ri_jb_set(b, o, "track_types", t);
    ri_jb_set(b, o, "wheel_roughness", string_list(ri_api_wheel_rough_names, 3, b));
    ri_jb_set(b, o, "rail_roughness", string_list(ri_api_rail_rough_names, 2, b));
    double d[RI_CNOSSOS_WHEEL_DIAM_COUNT];
    for (int k = 0; k < RI_CNOSSOS_WHEEL_DIAM_COUNT; k++) {
        d[k] = 1e3 * ri_cnossos_wheel_diam_value((ri_cnossos_wheel_diam)k);
    }
    ri_jb_set(b, o, "wheel_diameters_mm",
              ri_jb_array(b, "wheel_diameters_mm", d, RI_CNOSSOS_WHEEL_DIAM_COUNT, 1.0, NULL));
    return o;
}

static json_t *analysis(ri_jb *b)
{
    double f[RI_BANDS_N];
    const double def[2] = {50.0, 10000.0};
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        f[i] = ri_band_nominal(i);
    }
    json_t *o = ri_jb_object(b), *d = ri_jb_object(b);
    ri_jb_set(b, o, "bands_hz", ri_jb_array(b, "bands_hz", f, RI_BANDS_N, 1.0, NULL));
    ri_jb_num(b, d, "window_s", RI_SPECTRUM_T_DEFAULT);
    ri_jb_set(b, d, "bands_hz", ri_jb_array(b, "bands_hz", def, 2, 1.0, NULL));
    ri_jb_num(b, d, "joint_spacing_m", 18.0);
    ri_jb_num(b, d, "sample_rate_hz", RI_SPECTRUM_FS_DEFAULT);
    ri_jb_set(b, o, "defaults", d);
    return o;
}

/* {"/joint/gap_mm": {"unit", "min", "min_exclusive", "max", "default"?}, ...} */
static json_t *limits(ri_jb *b)
{
    json_t *o = ri_jb_object(b), *f = ri_jb_object(b);
    ri_jb_int(b, o, "max_cases", RI_API_MAX_CASES);
    ri_jb_num(b, o, "max_history_samples", RI_API_MAX_HISTORY_SAMPLES);
    ri_jb_int(b, o, "max_profile_points", RI_API_MAX_PROFILE_POINTS);
    for (int k = 0; k < RI_F_COUNT; k++) {
        const ri_field_def *d = &ri_api_fields[k];
        char ptr[96];
        json_t *e = ri_jb_object(b);
        ri_jb_str(b, e, "unit", d->unit);
        ri_jb_num(b, e, "min", d->lo);
        ri_jb_bool(b, e, "min_exclusive", d->lo_open);
        ri_jb_num(b, e, "max", d->hi);
        if (d->has_default) {
            ri_jb_num(b, e, "default", d->def);
        }
        snprintf(ptr, sizeof ptr, "/%s/%s", d->group, d->key);
        ri_jb_set(b, f, ptr, e);
    }
    ri_jb_set(b, o, "fields", f);
    return o;
}

json_t *ri_api_presets(void)
{
    static const char *const descriptions[2] = {
        "Table 1 track with the published eq. (5) coefficients (the default)",
        "Table 1 track, eq. (5) fitted to Appendix A over 50-5000 Hz"};
    ri_jb b = {0};
    json_t *o = ri_jb_object(&b);
    json_t *tracks = b.failed ? NULL : json_array();
    for (int k = 0; k < 2; k++) { /* the first preset has the published coefficients */
        ri_jb_append(&b, tracks,
                     track_preset(ri_api_track_preset_names[k], descriptions[k], k == 0, &b));
    }
    ri_jb_set(&b, o, "tracks", tracks);
    ri_jb_set(&b, o, "wheels", wheels(&b));
    ri_jb_set(&b, o, "joint_types", string_list(ri_api_joint_type_names, 3, &b));
    ri_jb_set(&b, o, "radiation", radiation(&b));
    ri_jb_set(&b, o, "analysis", analysis(&b));
    ri_jb_set(&b, o, "limits", limits(&b));
    return ri_jb_finish(&b, o);
}
