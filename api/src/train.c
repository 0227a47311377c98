/* train.c — the request's "train" and each case's "pass_by" (issue 11): pass-by levels at
 * the EU noise TSI position with and without the joint, and the sound power levels of the
 * train per wheel / per vehicle / per metre in one-third-octave and octave bands.
 *
 * Design: parsing fills the request's train block (SI); per case the acoustic results
 * (rolling noise and the joint's impact, both per wheel) are turned into per-axle sources
 * (two wheels on two rails; a joint in each rail at the same section) and handed to
 * ri_passby (core). Assumptions: docs/passby.md. */
#include <math.h>
#include <stdio.h>

#include "api_internal.h"
#include "railimpact/passby.h"

#define PER_AXLE_DB 3.010299956639812 /* 10 lg 2: two wheels, two rails */
#define LO_HZ 63.0
#define HI_HZ 8000.0

static int get_count(const json_t *t, const char *key, double hi, double *out,
                     ri_api_problem *pb)
{
    char p[96];
    snprintf(p, sizeof p, "/train/%s", key);
    const json_t *v = json_object_get(t, key);
    if (!v) {
        return ri_api_fail(pb, 422, p, "missing required field %s", p);
    }
    if (ri_api_get_number(v, p, out, pb) || ri_api_check_range(*out, 1.0, hi, 0, "", p, pb)) {
        return -1;
    }
    if (*out != floor(*out)) {
        return ri_api_fail(pb, 422, p, "%s must be a whole number (got %g)", p, *out);
    }
    return 0;
}

static int get_optional(const json_t *t, const char *key, double lo, double hi,
                        const char *unit, double *out, ri_api_problem *pb)
{
    char p[96];
    snprintf(p, sizeof p, "/train/%s", key);
    const json_t *v = json_object_get(t, key);
    return v && (ri_api_get_number(v, p, out, pb) ||
                 ri_api_check_range(*out, lo, hi, 1, unit, p, pb))
               ? -1
               : 0;
}

/* Axle positions of one vehicle from "axle_positions_m" or "axle_spacing_m" (centred). */
static int parse_axles(ri_request *rq, const json_t *t, ri_api_problem *pb)
{
    const json_t *pos = json_object_get(t, "axle_positions_m");
    const json_t *sp = json_object_get(t, "axle_spacing_m");
    const size_t n = rq->train_axles;
    if ((pos != NULL) == (sp != NULL)) {
        return ri_api_fail(pb, 422, pos ? "/train/axle_positions_m" : "/train/axle_spacing_m",
                           "give exactly one of /train/axle_positions_m and "
                           "/train/axle_spacing_m");
    }
    if (sp) {
        double s = 0.0;
        if (get_optional(t, "axle_spacing_m", 0.0, 100.0, "m", &s, pb)) {
            return -1;
        }
        if ((double)(n - 1) * s > rq->train_length) {
            return ri_api_fail(pb, 422, "/train/axle_spacing_m",
                               "/train/axle_spacing_m: %zu axles every %g m do not fit in a "
                               "%g m vehicle",
                               n, s, rq->train_length);
        }
        for (size_t k = 0; k < n; k++) {
            rq->train_axle_x[k] =
                0.5 * rq->train_length + s * ((double)k - 0.5 * (double)(n - 1));
        }
        return 0;
    }
    double *x = NULL;
    size_t m = 0;
    if (ri_api_get_number_list(pos, "/train/axle_positions_m", n, n, &x, &m, pb)) {
        return -1;
    }
    for (size_t k = 0; k < m; k++) {
        char p[96];
        snprintf(p, sizeof p, "/train/axle_positions_m/%zu", k);
        if (ri_api_check_range(x[k], 0.0, rq->train_length, 0, "m", p, pb)) {
            free(x);
            return -1;
        }
        rq->train_axle_x[k] = x[k];
    }
    free(x);
    return 0;
}

int ri_api_parse_train(ri_request *rq, const json_t *t, ri_api_problem *pb)
{
    static const char *const keys[] = {
        "vehicles",         "axles_per_vehicle",   "length_m",         "axle_spacing_m",
        "axle_positions_m", "receiver_distance_m", "receiver_height_m"};
    if (!t) {
        return 0;
    }
    double nv = 0.0, na = 0.0;
    rq->train_length = 0.0;
    rq->receiver_distance = RI_PASSBY_DISTANCE_DEFAULT;
    rq->receiver_height = RI_PASSBY_HEIGHT_DEFAULT;
    if (ri_api_want_object(t, "/train", pb) ||
        ri_api_check_keys((json_t *)t, "/train", keys, 7, pb) ||
        get_count(t, "vehicles", RI_API_MAX_VEHICLES, &nv, pb) ||
        get_count(t, "axles_per_vehicle", RI_API_MAX_AXLES, &na, pb)) {
        return -1;
    }
    if (!json_object_get(t, "length_m")) {
        return ri_api_fail(pb, 422, "/train/length_m",
                           "missing required field /train/length_m");
    }
    if (get_optional(t, "length_m", 0.0, 100.0, "m", &rq->train_length, pb) ||
        get_optional(t, "receiver_distance_m", 0.0, 1000.0, "m", &rq->receiver_distance, pb) ||
        get_optional(t, "receiver_height_m", -100.0, 100.0, "m", &rq->receiver_height, pb)) {
        return -1;
    }
    rq->train_vehicles = (size_t)nv;
    rq->train_axles = (size_t)na;
    if (parse_axles(rq, t, pb)) {
        return -1;
    }
    rq->train = 1;
    return 0;
}

void ri_api_train_model(const ri_request *rq, json_t *model, ri_jb *b)
{
    if (!rq->train) {
        return;
    }
    json_t *o = ri_jb_object(b);
    ri_jb_int(b, o, "vehicles", (long long)rq->train_vehicles);
    ri_jb_int(b, o, "axles_per_vehicle", (long long)rq->train_axles);
    ri_jb_num(b, o, "length_m", rq->train_length);
    ri_jb_set(b, o, "axle_positions_m",
              ri_jb_array(b, "axle_positions_m", rq->train_axle_x, rq->train_axles, 1.0, NULL));
    ri_jb_num(b, o, "train_length_m", (double)rq->train_vehicles * rq->train_length);
    ri_jb_num(b, o, "receiver_distance_m", rq->receiver_distance);
    ri_jb_num(b, o, "receiver_height_m", rq->receiver_height);
    ri_jb_num(b, o, "source_height_m", RI_PASSBY_SOURCE_HEIGHT_DEFAULT);
    ri_jb_set(b, model, "train", o);
}

/* {"third_octave": [...63 Hz..8 kHz], "octave": [...]} of per-wheel levels L + offset_db;
 * bands outside r (or not finite) are null, an octave is null unless its three thirds exist. */
static json_t *band_table(const double *L, ri_band_range r, double offset_db, ri_jb *b)
{
    size_t lo = 0, hi = 0;
    ri_band_index(LO_HZ, &lo, NULL);
    ri_band_index(HI_HZ, &hi, NULL);
    double t[RI_BANDS_N], oct[RI_BANDS_N];
    for (size_t i = lo; i <= hi; i++) {
        const int in = i >= r.lo && i <= r.hi && isfinite(L[i]);
        t[i] = in ? L[i] + offset_db : NAN;
    }
    size_t n_oct = 0;
    for (size_t c = lo; c <= hi; c += 3) { /* octave c: the thirds c - 1, c, c + 1 */
        double e = 0.0;
        int ok = 1;
        for (size_t k = c - 1; ok && k <= c + 1; k++) {
            ok = k >= r.lo && k <= r.hi && isfinite(L[k]);
            e += ok ? pow(10.0, (L[k] + offset_db) / 10.0) : 0.0;
        }
        oct[n_oct++] = ok ? 10.0 * log10(e) : NAN;
    }
    json_t *o = ri_jb_object(b);
    unsigned char skip[RI_BANDS_N];
    for (size_t i = lo; i <= hi; i++) {
        skip[i - lo] = (unsigned char)!isfinite(t[i]);
        t[i - lo] = isfinite(t[i]) ? t[i] : 0.0;
    }
    ri_jb_set(b, o, "third_octave", ri_jb_array(b, "third_octave", t, hi - lo + 1, 1.0, skip));
    for (size_t k = 0; k < n_oct; k++) {
        skip[k] = (unsigned char)!isfinite(oct[k]);
        oct[k] = isfinite(oct[k]) ? oct[k] : 0.0;
    }
    ri_jb_set(b, o, "octave", ri_jb_array(b, "octave", oct, n_oct, 1.0, skip));
    return o;
}

static json_t *centres(double step, ri_jb *b)
{
    double f[RI_BANDS_N];
    size_t n = 0, lo = 0, hi = 0;
    ri_band_index(LO_HZ, &lo, NULL);
    ri_band_index(HI_HZ, &hi, NULL);
    for (size_t i = lo; i <= hi; i += (size_t)step) {
        f[n++] = ri_band_nominal(i);
    }
    return ri_jb_array(b, step > 1.0 ? "octave_hz" : "third_octave_hz", f, n, 1.0, NULL);
}

/* Sound power levels of the train's sources (per wheel / per vehicle / per metre). */
static json_t *sound_power_json(const ri_request *rq, const ri_api_acoustic *ac, double V,
                                ri_jb *b)
{
    const double per_vehicle = PER_AXLE_DB + 10.0 * log10((double)rq->train_axles);
    const double per_metre = per_vehicle - 10.0 * log10(rq->train_length);
    const double spread = 10.0 * log10(ac->sp.T * V / rq->joint_spacing);
    const ri_band_range none = {1, 0};
    const ri_band_range roll = ac->roll_ok ? ac->roll.bands : none;
    json_t *o = ri_jb_object(b);
    ri_jb_set(b, o, "third_octave_hz", centres(1.0, b));
    ri_jb_set(b, o, "octave_hz", centres(3.0, b));
    ri_jb_set(b, o, "rolling_per_vehicle_db",
              band_table(ac->roll.L_total, roll, per_vehicle, b));
    ri_jb_set(b, o, "rolling_per_metre_db", band_table(ac->roll.L_total, roll, per_metre, b));
    ri_jb_set(b, o, "impact_per_wheel_db", band_table(ac->rad.L_total, rq->bands, 0.0, b));
    ri_jb_set(b, o, "impact_per_vehicle_db",
              band_table(ac->rad.L_total, rq->bands, per_vehicle, b));
    ri_jb_set(b, o, "impact_per_metre_db",
              band_table(ac->rad.L_total, rq->bands, per_metre + spread, b));
    return o;
}

void ri_api_passby_json(const ri_request *rq, const ri_api_acoustic *ac, double V, json_t *o,
                        ri_jb *b)
{
    if (!rq->train || b->failed) {
        return;
    }
    const size_t n = rq->train_vehicles * rq->train_axles;
    double *x = malloc(n * sizeof *x);
    if (!x) {
        ri_jb_fail(b, 1, "pass_by");
        return;
    }
    for (size_t v = 0; v < rq->train_vehicles; v++) {
        for (size_t k = 0; k < rq->train_axles; k++) {
            x[v * rq->train_axles + k] = (double)v * rq->train_length + rq->train_axle_x[k];
        }
    }
    ri_passby_config c;
    ri_passby_config_default(&c);
    c.V = V;
    c.distance = rq->receiver_distance;
    c.height = rq->receiver_height;
    c.length = (double)rq->train_vehicles * rq->train_length;
    c.axle_x = x;
    c.n_axles = n;
    ri_passby_sources s;
    s.bands = rq->bands;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        const int roll = ac->roll_ok && i >= ac->roll.bands.lo && i <= ac->roll.bands.hi;
        s.L_W_roll_axle[i] = roll ? ac->roll.L_total[i] + PER_AXLE_DB : NAN;
        s.L_E_joint_axle[i] = ac->rad.L_total[i] + 10.0 * log10(ac->sp.T) + PER_AXLE_DB;
    }
    ri_passby_result r;
    const int rc = ri_passby(&c, &s, &r, NULL);
    free(x);
    if (rc != RI_OK) {
        ri_jb_fail(b, rc == RI_ERR_NOMEM ? 1 : 2, "pass_by");
        return;
    }
    json_t *p = ri_jb_object(b);
    ri_jb_num(b, p, "distance_m", c.distance);
    ri_jb_num(b, p, "height_m", c.height);
    ri_jb_num(b, p, "pass_by_time_s", r.T_p);
    ri_jb_num(b, p, "train_length_m", c.length);
    ri_jb_level(b, p, "laeq_tp_dba", r.LAeq_Tp);
    ri_jb_level(b, p, "lafmax_dba", r.LAFmax);
    ri_jb_level(b, p, "laeq_tp_dba_without_joint", r.LAeq_Tp_rolling);
    ri_jb_level(b, p, "lafmax_dba_without_joint", r.LAFmax_rolling);
    ri_jb_set(b, p, "sound_power", sound_power_json(rq, ac, V, b));
    ri_jb_set(b, o, "pass_by", p);
}
