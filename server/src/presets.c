/* presets.c — GET /v1/presets: the named inputs a client can choose from, in the units
 * and key names of the request JSON (docs/api.md): track presets (Table 1 parameters, and
 * the published eq. (5) coefficients), the Table 1 wheel, and the CNOSSOS-EU column names
 * (track types, rail and wheel roughness classes, wheel diameters, contact filters) read
 * from railimpact/radiation.h. Built once, then shared read-only (jansson reference counts
 * are atomic). */
#include "presets.h"

#include <pthread.h>
#include <stddef.h>

#include "railimpact/radiation.h"
#include "railimpact/track.h"
#include "railimpact/wheel.h"
#include "railimpact_api/api.h"

#ifndef RID_HAVE_API_PRESETS
static json_t *track_params_json(const ri_track_params *p)
{
    return json_pack("{s:{s:f,s:f,s:f,s:f,s:f,s:f,s:f},s:{s:f,s:f},s:{s:f},s:{s:f,s:f}}",
                     "rail", "youngs_modulus_n_per_m2", p->E, "shear_modulus_n_per_m2", p->G,
                     "density_kg_per_m3", p->rho, "loss_factor", p->eta_r, "area_m2", p->A,
                     "area_moment_m4", p->I_area, "shear_coefficient", p->kappa, "pad",
                     "stiffness_n_per_m2", p->k_p, "loss_factor", p->eta_p, "sleeper",
                     "mass_kg_per_m", p->m_s, "ballast", "stiffness_n_per_m2", p->k_b,
                     "loss_factor", p->eta_b);
}

static json_t *coeffs(const double *x)
{
    return json_pack("[f,f,f,f]", x[0], x[1], x[2], x[3]);
}

static json_t *tracks_json(void)
{
    ri_track_params p;
    ri_rational h;
    ri_track_params_table1(&p);
    ri_rational_wu_thompson_2003(&h);
    return json_pack(
        "[{s:s,s:s,s:o,s:{s:o,s:o}},{s:s,s:s,s:o}]", "id", "wu-thompson-2003", "description",
        "Table 1 track with the published eq. (5) coefficients (the default)", "parameters",
        track_params_json(&p), "receptance_fit", "a", coeffs(h.a), "b", coeffs(h.b), "id",
        "table1", "description", "Table 1 track, eq. (5) refitted to Appendix A over 50-5000 Hz",
        "parameters", track_params_json(&p));
}

static json_t *wheels_json(void)
{
    ri_wheel w;
    ri_wheel_table1(&w);
    return json_pack("[{s:s,s:s,s:{s:f,s:f,s:f,s:f,s:f}}]", "id", "table1", "description",
                     "Table 1 wheel (the default); request keys under /vehicle", "vehicle",
                     "unsprung_mass_kg", w.M, "wheel_stiffness_n_per_m", w.K,
                     "wheel_damping_ns_per_m", w.c, "hertz_constant_n_per_m1_5", w.C_H,
                     "wheel_radius_m", w.r);
}

static json_t *columns(ri_cnossos_table t)
{
    json_t *a = json_array();
    for (int c = 0; a && c < ri_cnossos_column_count(t); c++) {
        const char *name = ri_cnossos_column_name(t, c);
        if (name && json_array_append_new(a, json_string(name)) != 0) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

static json_t *cnossos_json(void)
{
    return json_pack("{s:s,s:o,s:o,s:o,s:o,s:o}", "source",
                     "CNOSSOS-EU, Directive (EU) 2015/996 Annex II Appendix G, as amended by "
                     "2021/1226",
                     "track_types", columns(RI_CNOSSOS_G3A), "rail_roughness_classes",
                     columns(RI_CNOSSOS_G1B), "wheel_roughness_classes", columns(RI_CNOSSOS_G1A),
                     "wheel_diameters", columns(RI_CNOSSOS_G3B), "contact_filters",
                     columns(RI_CNOSSOS_G2));
}

static json_t *build(void)
{
    return json_pack("{s:o,s:o,s:o}", "tracks", tracks_json(), "wheels", wheels_json(),
                     "cnossos", cnossos_json());
}
#else
static json_t *build(void) { return ri_api_presets(); }
#endif

static json_t *presets;
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void init(void) { presets = build(); }

json_t *rid_presets_json(void)
{
    pthread_once(&once, init);
    return presets ? json_incref(presets) : NULL;
}
