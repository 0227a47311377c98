/* test_inventory.c — network inventories (issue 8): the smallest inventory as the issue
 * writes it; a 3-section network checked band by band against a hand calculation from the
 * CNOSSOS-EU formulas (joint density, L_W',eq,line with the computed joints, the no-joint
 * variant equal to the rolling-noise emission, the G-4 variant); ranking order; cache hits
 * counted; JSON, CSV and GeoJSON inputs giving the same results; the LW_RAILWAY columns
 * exactly as documented; every kind of bad input named by file, row and field. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "../common/ri_inventory_smallest.h"
#include "../common/ri_netgen.h"
#include "railimpact/radiation.h"
#include "railimpact/spectrum.h"
#include "railimpact_api/api.h"
#include "railimpact_api/inventory.h"

#define JOINT_A                                                                                \
    "{\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, \"dip_depth_mm\": 4, " \
    "\"dip_length_m\": 0.5}"
#define JOINT_B "{\"type\": \"flat\", \"gap_mm\": 10, \"height_difference_mm\": 2}"
#define JOINT_C "{\"type\": \"flat\", \"gap_mm\": 5, \"height_difference_mm\": 0.5}"
#define VEH_IC "{\"static_load_kn\": 75, \"unsprung_mass_kg\": 600, \"wheel_radius_m\": 0.46}"
#define VEH_REG "{\"static_load_kn\": 60, \"unsprung_mass_kg\": 500, \"wheel_radius_m\": 0.46}"

/* The 3-section network: S1 1000 m, 120 km/h, three identical joints A; S2 500 m, 80 km/h,
 * no joint, rail roughness M, no night traffic; S3 2000 m, 160 km/h, joints B and C, two
 * train types (reg at its own 140 km/h). */
static const char *const NETWORK =
    "{\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4, \"vehicle\": " VEH_IC
    "},"
    "             \"reg\": {\"vehicles\": 3, \"axles_per_vehicle\": 4, \"vehicle\": " VEH_REG
    "}},"
    " \"sections\": ["
    "  {\"id\": \"S1\", \"length_m\": 1000, \"speed_kmh\": 120,"
    "   \"geometry\": {\"type\": \"LineString\", \"coordinates\": [[0, 0], [1000, 0]]},"
    "   \"traffic\": [{\"train\": \"ic\", \"day\": 4, \"evening\": 2, \"night\": 1}]},"
    "  {\"id\": \"S2\", \"length_m\": 500, \"speed_kmh\": 80, \"rail_roughness\": \"M\","
    "   \"geometry\": \"LINESTRING (1000 0, 1500 0)\","
    "   \"traffic\": [{\"train\": \"ic\", \"day\": 2, \"evening\": 1, \"night\": 0}]},"
    "  {\"id\": \"S3\", \"length_m\": 2000, \"speed_kmh\": 160,"
    "   \"geometry\": {\"type\": \"LineString\", \"coordinates\": [[1500, 0], [3500, 0]]},"
    "   \"traffic\": [{\"train\": \"ic\", \"day\": 3, \"evening\": 1, \"night\": 0.5},"
    "                 {\"train\": \"reg\", \"day\": 6, \"evening\": 3, \"night\": 1, "
    "\"speed_kmh\": 140}]}],"
    " \"joints\": ["
    "  {\"id\": \"J1\", \"section\": \"S1\", \"chainage_m\": 100, \"coordinates\": [100, 0], "
    "\"joint\": " JOINT_A "},"
    "  {\"id\": \"J2\", \"section\": \"S1\", \"chainage_m\": 400, \"coordinates\": [400, 0], "
    "\"joint\": " JOINT_A "},"
    "  {\"id\": \"J3\", \"section\": \"S1\", \"chainage_m\": 800, \"coordinates\": [800, 0], "
    "\"joint\": " JOINT_A "},"
    "  {\"id\": \"J4\", \"section\": \"S3\", \"chainage_m\": 50, \"coordinates\": [1550, 0], "
    "\"joint\": " JOINT_B "},"
    "  {\"id\": \"J5\", \"section\": \"S3\", \"chainage_m\": 1900, \"coordinates\": [3400, 0], "
    "\"joint\": " JOINT_C "}]}";

/* The same network as CSV files. */
static const char *const JOINTS_CSV =
    "id,section,chainage_m,x,y,type,gap_mm,height_difference_mm,dip_depth_mm,dip_length_m\n"
    "J1,S1,100,100,0,dipped,7,1,4,0.5\n"
    "J2,S1,400,400,0,dipped,7,1,4,0.5\n"
    "J3,S1,800,800,0,dipped,7,1,4,0.5\r\n"
    "J4,S3,50,1550,0,flat,10,2,,\n"
    "\n"
    "J5,S3,1900,3400,0,flat,5,0.5,,\n";
static const char *const SECTIONS_CSV = "id,length_m,speed_kmh,rail_roughness,geometry\n"
                                        "S1,1000,120,,\"LINESTRING (0 0, 1000 0)\"\n"
                                        "S2,500,80,M,\"LINESTRING (1000 0, 1500 0)\"\n"
                                        "S3,2000,160,,\"LINESTRING (1500 0, 3500 0)\"\n";
static const char *const TRAFFIC_CSV =
    "section,train,day,evening,night,speed_kmh,vehicles,axles_per_vehicle,static_load_kn,"
    "unsprung_mass_kg,wheel_radius_m\n"
    "S1,ic,4,2,1,,8,4,75,600,0.46\n"
    "S2,ic,2,1,0,,,,,,\n"
    "S3,ic,3,1,0.5,,8,4,75,600,0.46\n"
    "S3,reg,6,3,1,140,3,4,60,500,0.46\n";

/* The same as GeoJSON (joints with flat properties, sections with their traffic). */
static const char *const JOINTS_GEOJSON =
    "{\"type\": \"FeatureCollection\", \"features\": ["
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"Point\", \"coordinates\": [100, 0]},"
    "  \"properties\": {\"id\": \"J1\", \"section\": \"S1\", \"chainage_m\": 100, \"type\": "
    "\"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, \"dip_depth_mm\": 4, "
    "\"dip_length_m\": 0.5}},"
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"Point\", \"coordinates\": [400, 0]},"
    "  \"properties\": {\"id\": \"J2\", \"section\": \"S1\", \"chainage_m\": 400, "
    "\"joint\": " JOINT_A "}},"
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"Point\", \"coordinates\": [800, 0]},"
    "  \"properties\": {\"id\": \"J3\", \"section\": \"S1\", \"chainage_m\": 800, "
    "\"joint\": " JOINT_A "}},"
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"Point\", \"coordinates\": [1550, 0]},"
    "  \"properties\": {\"id\": \"J4\", \"section\": \"S3\", \"chainage_m\": 50, "
    "\"joint\": " JOINT_B "}},"
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"Point\", \"coordinates\": [3400, 0]},"
    "  \"properties\": {\"id\": \"J5\", \"section\": \"S3\", \"chainage_m\": 1900, "
    "\"joint\": " JOINT_C "}}]}";
static const char *const SECTIONS_GEOJSON =
    "{\"type\": \"FeatureCollection\", \"features\": ["
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"LineString\", \"coordinates\": [[0, "
    "0], "
    "[1000, 0]]}, \"properties\": {\"id\": \"S1\", \"length_m\": 1000, \"speed_kmh\": 120, "
    "\"traffic\": [{\"train\": \"ic\", \"day\": 4, \"evening\": 2, \"night\": 1}]}},"
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"LineString\", \"coordinates\": "
    "[[1000, "
    "0], [1500, 0]]}, \"properties\": {\"id\": \"S2\", \"length_m\": 500, \"speed_kmh\": 80, "
    "\"rail_roughness\": \"M\", \"traffic\": [{\"train\": \"ic\", \"day\": 2, \"evening\": 1, "
    "\"night\": 0}]}},"
    " {\"type\": \"Feature\", \"geometry\": {\"type\": \"LineString\", \"coordinates\": "
    "[[1500, "
    "0], [3500, 0]]}, \"properties\": {\"id\": \"S3\", \"length_m\": 2000, \"speed_kmh\": 160, "
    "\"traffic\": [{\"train\": \"ic\", \"day\": 3, \"evening\": 1, \"night\": 0.5}, "
    "{\"train\": "
    "\"reg\", \"day\": 6, \"evening\": 3, \"night\": 1, \"speed_kmh\": 140}]}}]}";
static const char *const TRAINS_OPTIONS =
    "{\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4, \"vehicle\": " VEH_IC
    "}, \"reg\": {\"vehicles\": 3, \"axles_per_vehicle\": 4, \"vehicle\": " VEH_REG "}}}";

/* ---------------------------------------------------------------- helpers */

static ri_inventory *parse_ok(const char *body)
{
    ri_inventory *inv = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (ri_inventory_parse(body, strlen(body), "net.json", &inv, &pb) != 0) {
        fail_msg("parse failed: %d %s", pb.status, pb.detail);
    }
    return inv;
}

static ri_inventory_result *run_ok(const ri_inventory *inv, unsigned threads)
{
    ri_inventory_run_opts o;
    ri_inventory_run_opts_default(&o);
    o.threads = threads;
    ri_inventory_result *r = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (ri_inventory_run(inv, &o, &r, &pb) != 0) {
        fail_msg("run failed: %d %s", pb.status, pb.detail);
    }
    return r;
}

/* Table t of r in format fmt as text (caller frees). Not inlined: GCC 12 at -O2 takes the
 * returned text for a pointer into the local that open_memstream was given (a false
 * -Wdangling-pointer in the callers). */
__attribute__((noinline)) static char *table_text(const ri_inventory_result *r,
                                                  ri_inventory_table t, ri_inventory_format fmt)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    ri_api_problem pb;
    assert_int_equal(ri_inventory_write(r, t, fmt, 0, 0, f, &pb), 0);
    fclose(f);
    return buf;
}

static json_t *table_json(const ri_inventory_result *r, ri_inventory_table t)
{
    char *text = table_text(r, t, RI_INV_JSON);
    json_error_t e;
    json_t *a = json_loads(text, 0, &e);
    free(text);
    assert_true(json_is_array(a));
    return a;
}

static double level_add(double a, double b)
{
    if (a == -INFINITY) {
        return b;
    }
    return b == -INFINITY ? a : 10.0 * log10(pow(10.0, a / 10.0) + pow(10.0, b / 10.0));
}

/* ---------------------------------------------------------------- the smallest inventory */

static void test_smallest_inventory(void **state)
{
    (void)state;
    const char *body = RI_INVENTORY_SMALLEST;
    ri_inventory *inv = parse_ok(body);
    assert_int_equal(ri_inventory_case_count(inv), 1);
    ri_inventory_result *r = run_ok(inv, 1);
    json_t *rows = table_json(r, RI_INV_JOINTS);
    assert_int_equal(json_array_size(rows), 1);
    /* the same numbers as predict for the same joint, vehicle and speed */
    const char *req = "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, "
                      "\"height_difference_mm\": 1, \"dip_depth_mm\": 10, \"dip_length_m\": "
                      "0.5}, \"vehicle\": {\"speed_kmh\": 120, \"static_load_kn\": 75, "
                      "\"unsprung_mass_kg\": 600, \"wheel_radius_m\": 0.46}, \"output\": "
                      "{\"history\": false}, \"analysis\": {}, \"radiation\": {}}";
    ri_api_problem pb;
    json_t *resp = ri_api_predict(req, strlen(req), &pb);
    assert_non_null(resp);
    const json_t *c = json_array_get(json_object_get(resp, "cases"), 0);
    const json_t *row = json_array_get(json_object_get(json_array_get(rows, 0), "trains"), 0);
    assert_string_equal(json_string_value(json_object_get(row, "train")), "ic");
    assert_float_equal(json_real_value(json_object_get(row, "peak_force_kn")),
                       json_number_value(json_object_get(c, "peak_force_kn")), 1e-12);
    assert_float_equal(
        json_real_value(json_object_get(row, "lwa_wheel_dba")),
        json_number_value(json_object_get(json_object_get(c, "sound_power_dba"), "total")),
        1e-12);
    /* one train type: the joint's share is the same in every period */
    const double sd = json_real_value(json_object_get(row, "share_day_pct"));
    assert_true(sd > 0.0 && sd < 100.0);
    assert_float_equal(json_real_value(json_object_get(row, "share_night_pct")), sd, 1e-9);
    /* per pass: window energy, then every wheel of the train (2 x 4 axles x 8 vehicles) */
    const double pass = json_real_value(json_object_get(row, "lwa_pass_wheel_dba"));
    assert_float_equal(pass,
                       json_real_value(json_object_get(row, "lwa_wheel_dba")) +
                           10.0 * log10(json_real_value(json_object_get(row, "window_s"))),
                       1e-9);
    assert_float_equal(json_real_value(json_object_get(row, "lwa_pass_train_dba")),
                       pass + 10.0 * log10(64.0), 1e-9);
    json_decref(resp);
    json_decref(rows);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
}

/* ---------------------------------------------------------------- hand calculation */

typedef struct joint_spec {
    const char *joint;
    const char *veh;
    double speed_kmh;
} joint_spec;

/* L_req (dB, 24 bands) and T of a joint by predict itself. */
static double predict_lreq(const char *joint, const char *veh, double speed, double L[24])
{
    char req[1024];
    snprintf(req, sizeof req,
             "{\"joint\": %s, \"vehicle\": %.*s, \"speed_kmh\": %g}, \"output\": {\"history\": "
             "false}, \"analysis\": {}, \"radiation\": {}}",
             joint, (int)strlen(veh) - 1, veh, speed);
    ri_api_problem pb;
    json_t *resp = ri_api_predict(req, strlen(req), &pb);
    if (!resp) {
        fail_msg("predict: %s", pb.detail);
    }
    const json_t *c = json_array_get(json_object_get(resp, "cases"), 0);
    const json_t *a = json_object_get(c, "equivalent_roughness_db");
    assert_int_equal(json_array_size(a), 24);
    for (size_t i = 0; i < 24; i++) {
        L[i] = json_number_value(json_array_get(a, i));
    }
    const double T = json_number_value(json_object_get(c, "analysis_window_s"));
    json_decref(resp);
    return T;
}

typedef struct traffic_spec {
    double veh, axles, load_kn, speed_kmh, per_h[3];
    int rail_m;
    const char *const *joints; /* predict joint objects on the section */
    size_t n_joints;
    const char *veh_json;
} traffic_spec;

/* One traffic entry's L_W',eq,line per band (dB/m), variant 0 computed joints, 1 none,
 * 2 G-4, from the Appendix G tables and the formulas of Annex II 2.3 (per axle transfer
 * functions, + 10 lg N_a per vehicle, + 10 lg(Q/(1000 v)) per metre). */
static void hand_line(const traffic_spec *t, double length_m, int variant, size_t p,
                      double out[24])
{
    const double V = t->speed_kmh / 3.6;
    const double *g1a = ri_cnossos_column(RI_CNOSSOS_G1A, RI_CNOSSOS_WHEEL_CAST_IRON, NULL);
    const double *g1b = ri_cnossos_column(RI_CNOSSOS_G1B, t->rail_m, NULL);
    const double *a3 = ri_cnossos_column(
        RI_CNOSSOS_G2, ri_cnossos_contact_nearest(t->load_kn * 1e3, 0.92), NULL);
    const double *g4 = ri_cnossos_column(RI_CNOSSOS_G4, 0, NULL);
    const double *lh_tr = ri_cnossos_column(RI_CNOSSOS_G3A, RI_CNOSSOS_TRACK_MONO_MEDIUM, NULL);
    const double *lh_veh = ri_cnossos_column(RI_CNOSSOS_G3B, RI_CNOSSOS_WHEEL_D920, NULL);
    double L_lam[35], L_f[24];
    for (size_t j = 0; j < 35; j++) {
        L_lam[j] = 10.0 * log10(pow(10.0, g1a[j] / 10.0) + pow(10.0, g1b[j] / 10.0)) + a3[j];
        if (variant == 2) {
            L_lam[j] = level_add(L_lam[j], g4[j]); /* n_l = 0.01: + 10 lg(0.01/0.01) */
        }
    }
    const ri_band_range all = ri_band_range_all();
    assert_int_equal(ri_wave_to_freq_bands(L_lam, V, all, L_f, NULL), RI_OK);
    double imp[24];
    for (size_t i = 0; i < 24; i++) {
        imp[i] = -INFINITY;
    }
    for (size_t k = 0; variant == 0 && k < t->n_joints; k++) {
        double L[24];
        const double T = predict_lreq(t->joints[k], t->veh_json, t->speed_kmh, L);
        for (size_t i = 0; i < 24; i++) {
            imp[i] = level_add(imp[i], L[i] + 10.0 * log10(T * V / length_m));
        }
    }
    const double Q = t->per_h[p] * t->veh;
    for (size_t i = 0; i < 24; i++) {
        const double LR = level_add(L_f[i], imp[i]);
        const double LW0 = 10.0 * log10(pow(10.0, (LR + lh_tr[i]) / 10.0) +
                                        pow(10.0, (LR + lh_veh[i]) / 10.0)) +
                           10.0 * log10(t->axles);
        out[i] = Q > 0.0 ? LW0 + 10.0 * log10(Q / (1000.0 * t->speed_kmh)) : -INFINITY;
    }
}

static const json_t *section_row(const json_t *rows, const char *id, const char *period,
                                 const char *variant)
{
    size_t k;
    const json_t *r;
    json_array_foreach(rows, k, r)
    {
        if (strcmp(json_string_value(json_object_get(r, "section_id")), id) == 0 &&
            strcmp(json_string_value(json_object_get(r, "period")), period) == 0 &&
            strcmp(json_string_value(json_object_get(r, "variant")), variant) == 0) {
            return r;
        }
    }
    fail_msg("no row %s %s %s", id, period, variant);
    return NULL;
}

static void test_three_sections_hand_calculation(void **state)
{
    (void)state;
    static const char *const s1_joints[] = {JOINT_A, JOINT_A, JOINT_A};
    static const char *const s3_joints[] = {JOINT_B, JOINT_C};
    static const char *const periods[] = {"day", "evening", "night"};
    static const char *const variants[] = {"computed_joints", "cnossos_no_joints",
                                           "cnossos_g4"};
    const traffic_spec s1[] = {{8, 4, 75, 120, {4, 2, 1}, 0, s1_joints, 3, VEH_IC}};
    const traffic_spec s2[] = {{8, 4, 75, 80, {2, 1, 0}, 1, NULL, 0, VEH_IC}};
    const traffic_spec s3[] = {{8, 4, 75, 160, {3, 1, 0.5}, 0, s3_joints, 2, VEH_IC},
                               {3, 4, 60, 140, {6, 3, 1}, 0, s3_joints, 2, VEH_REG}};
    const struct {
        const char *id;
        double length_m;
        const traffic_spec *t;
        size_t n;
        double density_per_m;
    } secs[] = {
        {"S1", 1000, s1, 1, 0.003}, {"S2", 500, s2, 1, 0.0}, {"S3", 2000, s3, 2, 0.001}};
    ri_inventory *inv = parse_ok(NETWORK);
    ri_inventory_result *r = run_ok(inv, 2);
    json_t *rows = table_json(r, RI_INV_SECTIONS);
    assert_int_equal(json_array_size(rows), 3 * 3 * 3);
    double max_err = 0.0;
    for (size_t s = 0; s < 3; s++) {
        for (size_t p = 0; p < 3; p++) {
            for (size_t v = 0; v < 3; v++) {
                const json_t *row = section_row(rows, secs[s].id, periods[p], variants[v]);
                if (v == 0) {
                    assert_float_equal(
                        json_number_value(json_object_get(row, "joint_density_per_m")),
                        secs[s].density_per_m, 1e-12);
                }
                double sum[24];
                for (size_t i = 0; i < 24; i++) {
                    sum[i] = -INFINITY;
                }
                for (size_t t = 0; t < secs[s].n; t++) {
                    double L[24];
                    hand_line(&secs[s].t[t], secs[s].length_m, (int)v, p, L);
                    for (size_t i = 0; i < 24; i++) {
                        sum[i] = level_add(sum[i], L[i]);
                    }
                }
                for (size_t i = 0; i < 24; i++) {
                    char key[48];
                    snprintf(key, sizeof key, "lw_db_per_m_%ghz", ri_band_nominal(i));
                    const json_t *x = json_object_get(row, key);
                    if (sum[i] == -INFINITY) {
                        assert_true(json_is_null(x));
                        continue;
                    }
                    const double err = fabs(json_number_value(x) - sum[i]);
                    max_err = fmax(max_err, err);
                    if (err > 1e-6) {
                        fail_msg("%s %s %s band %g Hz: %.6f dB, hand %.6f dB", secs[s].id,
                                 periods[p], variants[v], ri_band_nominal(i),
                                 json_number_value(x), sum[i]);
                    }
                }
            }
        }
        /* a section without joints: the computed variant is CNOSSOS rolling noise */
        if (secs[s].density_per_m == 0.0) {
            const json_t *a = section_row(rows, secs[s].id, "day", "computed_joints");
            const json_t *b = section_row(rows, secs[s].id, "day", "cnossos_no_joints");
            assert_float_equal(json_number_value(json_object_get(a, "lwa_dba_per_m")),
                               json_number_value(json_object_get(b, "lwa_dba_per_m")), 1e-12);
        }
    }
    print_message("3-section network: max |L_W',eq,line - hand calculation| = %.2e dB\n",
                  max_err);
    /* the joints raise S1 above its rolling noise */
    assert_true(json_number_value(json_object_get(section_row(rows, "S1", "day", variants[0]),
                                                  "lwa_dba_per_m")) >
                json_number_value(json_object_get(section_row(rows, "S1", "day", variants[1]),
                                                  "lwa_dba_per_m")));
    json_decref(rows);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
}

/* ---------------------------------------------------------------- ranking and cache */

static void check_ranked(const json_t *feats, const char *key)
{
    double prev = INFINITY;
    size_t k;
    const json_t *f;
    json_array_foreach(feats, k, f)
    {
        const json_t *p = json_object_get(f, "properties");
        assert_int_equal(json_integer_value(json_object_get(p, "rank")), (json_int_t)k + 1);
        const double v = json_number_value(json_object_get(p, key));
        assert_true(v <= prev);
        prev = v;
    }
}

static void test_ranking_and_cache(void **state)
{
    (void)state;
    ri_inventory *inv = parse_ok(NETWORK);
    for (int m = 0; m < RI_RANK_METRIC_COUNT; m++) {
        ri_inventory_ranking rk = ri_inventory_get_ranking(inv);
        rk.metric = (ri_rank_metric)m;
        rk.top_n = 2;
        rk.threshold[RI_RANK_PEAK_FORCE_RATIO] = 2.0;
        ri_inventory_set_ranking(inv, &rk);
        ri_inventory_result *r = run_ok(inv, 2);
        char *text = table_text(r, RI_INV_JOINTS, RI_INV_GEOJSON);
        json_t *fc = json_loads(text, 0, NULL);
        free(text);
        const json_t *feats = json_object_get(fc, "features");
        assert_int_equal(json_array_size(feats), 5);
        static const char *const keys[] = {"peak_force_ratio_max",
                                           "excess_over_rolling_dba_max",
                                           "lden_contribution_dba_per_m"};
        check_ranked(feats, keys[m]);
        size_t k;
        const json_t *f;
        json_array_foreach(feats, k, f)
        {
            const json_t *p = json_object_get(f, "properties");
            assert_int_equal(json_is_true(json_object_get(p, "top_n")), k < 2);
            assert_int_equal(json_is_true(json_object_get(p, "flag_peak_force_ratio")),
                             json_number_value(json_object_get(p, "peak_force_ratio_max")) >=
                                 2.0);
            assert_string_equal(
                json_string_value(json_object_get(json_object_get(f, "geometry"), "type")),
                "Point");
        }
        /* 7 cases: J1-J3 (one class) share one result; J4, J5 x 2 trains are distinct */
        json_t *s = ri_inventory_summary(r);
        assert_int_equal(json_integer_value(json_object_get(s, "cases")), 7);
        assert_int_equal(json_integer_value(json_object_get(s, "cases_computed")), 5);
        assert_int_equal(json_integer_value(json_object_get(s, "cache_hits")), 2);
        json_decref(s);
        json_decref(fc);
        ri_inventory_result_free(&r);
    }
    ri_inventory_free(&inv);
}

/* A joint's cases: the object of the JSON joints table plus each case's predict request,
 * which predict answers with the joint's numbers; the summary's section speeds and
 * traffic are the input's. */
static void test_joint_cases(void **state)
{
    (void)state;
    ri_inventory *inv = parse_ok(NETWORK);
    ri_inventory_result *r = run_ok(inv, 2);
    json_t *rows = table_json(r, RI_INV_JOINTS), *j4 = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    assert_int_equal(ri_inventory_joint_cases(r, "J4", &j4, &pb), 0);
    const json_t *cases = json_object_get(j4, "cases");
    const json_t *trains = json_object_get(j4, "trains");
    assert_int_equal(json_array_size(cases), 2);
    static const char *const ids[] = {"ic", "reg"};
    static const double speeds[] = {160.0, 140.0}, vehicles[] = {8.0, 3.0};
    for (size_t t = 0; t < 2; t++) {
        const json_t *c = json_array_get(cases, t), *tr = json_object_get(c, "train");
        assert_string_equal(json_string_value(json_object_get(tr, "id")), ids[t]);
        assert_float_equal(json_number_value(json_object_get(tr, "vehicles")), vehicles[t], 0);
        const json_t *req = json_object_get(c, "request");
        assert_float_equal(
            json_number_value(json_object_get(json_object_get(req, "vehicle"), "speed_kmh")),
            speeds[t], 0);
        assert_string_equal(
            json_string_value(json_object_get(json_object_get(req, "joint"), "type")), "flat");
        char *text = json_dumps(req, 0);
        json_t *resp = ri_api_predict(text, strlen(text), &pb);
        free(text);
        assert_non_null(resp);
        const json_t *pc = json_array_get(json_object_get(resp, "cases"), 0);
        assert_float_equal(
            json_number_value(json_object_get(json_array_get(trains, t), "peak_force_kn")),
            json_number_value(json_object_get(pc, "peak_force_kn")), 1e-12);
        json_decref(resp);
    }
    /* without "cases" it is the joints table's object of J4 */
    json_object_del(j4, "cases");
    size_t k;
    const json_t *row, *found = NULL;
    json_array_foreach(rows, k, row)
    {
        if (strcmp(json_string_value(json_object_get(row, "joint_id")), "J4") == 0) {
            found = row;
        }
    }
    char *a = ri_api_dumps(j4), *b = ri_api_dumps(found); /* the table's 10 digits */
    assert_string_equal(a, b);
    free(a);
    free(b);
    json_t *none = NULL;
    assert_int_equal(ri_inventory_joint_cases(r, "J9", &none, &pb), -1);
    assert_int_equal(pb.status, 404);
    assert_null(none);
    json_t *s = ri_inventory_summary(r);
    const json_t *s3 = json_array_get(json_object_get(s, "section_levels"), 2);
    assert_string_equal(json_string_value(json_object_get(s3, "section_id")), "S3");
    assert_float_equal(json_number_value(json_object_get(s3, "speed_kmh")), 160.0, 0);
    const json_t *reg = json_array_get(json_object_get(s3, "traffic"), 1);
    assert_string_equal(json_string_value(json_object_get(reg, "train")), "reg");
    assert_float_equal(json_number_value(json_object_get(reg, "speed_kmh")), 140.0, 0);
    assert_float_equal(json_number_value(json_object_get(reg, "evening")), 3.0, 0);
    json_decref(s);
    json_decref(j4);
    json_decref(rows);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
}

static void test_cache_bounded(void **state)
{
    (void)state;
    /* capacity 1: the three identical joints still hit (each follows the previous one on
     * one worker), the results are those of the unbounded cache */
    ri_inventory *inv = parse_ok(NETWORK);
    ri_inventory_run_opts o;
    ri_inventory_run_opts_default(&o);
    o.threads = 1;
    o.cache_capacity = 1;
    ri_inventory_result *a = NULL, *b = run_ok(inv, 1);
    ri_api_problem pb;
    assert_int_equal(ri_inventory_run(inv, &o, &a, &pb), 0);
    char *ta = table_text(a, RI_INV_LW_RAILWAY, RI_INV_CSV);
    char *tb = table_text(b, RI_INV_LW_RAILWAY, RI_INV_CSV);
    assert_string_equal(ta, tb);
    json_t *s = ri_inventory_summary(a);
    assert_int_equal(json_integer_value(json_object_get(s, "cache_hits")), 2);
    json_decref(s);
    free(ta);
    free(tb);
    ri_inventory_result_free(&a);
    ri_inventory_result_free(&b);
    ri_inventory_free(&inv);
}

/* ---------------------------------------------------------------- stop, solver */

/* A stop that comes once every case is done (the progress callback's last report, just
 * before the pass over the records): the run still stops, in the emission, with a 503 — a
 * drain must not wait for the pass after the cases, which takes seconds for a large
 * network. Without the stop the same run is done. */
typedef struct stop_after {
    size_t total, done, polls_after;
} stop_after;

static void note_progress(void *ctx, const ri_inventory_progress *p)
{
    stop_after *s = ctx;
    s->total = p->cases_total;
    s->done = p->cases_done;
}

static int stop_when_all_done(void *ctx)
{
    stop_after *s = ctx;
    const int all = s->total > 0 && s->done == s->total;
    s->polls_after += all ? 1u : 0u;
    return all;
}

static void test_stop_after_cases(void **state)
{
    (void)state;
    ri_inventory *inv = parse_ok(NETWORK);
    ri_inventory_run_opts o;
    ri_inventory_run_opts_default(&o);
    stop_after sa = {0, 0, 0};
    o.threads = 1;
    o.progress = note_progress;
    o.progress_ctx = &sa;
    o.stop = stop_when_all_done;
    o.stop_ctx = &sa;
    ri_inventory_result *r = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    assert_int_equal(ri_inventory_run(inv, &o, &r, &pb), -1);
    assert_null(r);
    assert_int_equal(pb.status, 503);
    assert_non_null(strstr(pb.detail, "emission"));
    assert_int_equal(sa.done, 7); /* every case was computed */
    assert_true(sa.polls_after >= 1);
    o.stop = NULL;
    assert_int_equal(ri_inventory_run(inv, &o, &r, &pb), 0);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
}

/* "solver" is predict's member for every case: each case's request carries it, a bad one
 * is refused at its pointer. */
static void test_solver_member(void **state)
{
    (void)state;
    char body[4096];
    snprintf(body, sizeof body, "{\"solver\": {\"rtol\": 1e-7}, %s", RI_INVENTORY_SMALLEST + 1);
    ri_inventory *inv = parse_ok(body);
    ri_inventory_result *r = run_ok(inv, 1);
    json_t *j1 = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    assert_int_equal(ri_inventory_joint_cases(r, "J1", &j1, &pb), 0);
    const json_t *req =
        json_object_get(json_array_get(json_object_get(j1, "cases"), 0), "request");
    assert_float_equal(
        json_number_value(json_object_get(json_object_get(req, "solver"), "rtol")), 1e-7, 0);
    json_decref(j1);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
    snprintf(body, sizeof body, "{\"solver\": {\"rtol\": 1}, %s", RI_INVENTORY_SMALLEST + 1);
    inv = NULL;
    assert_int_equal(ri_inventory_parse(body, strlen(body), "net.json", &inv, &pb), -1);
    assert_int_equal(pb.status, 422);
    assert_string_equal(pb.pointer, "/solver/rtol");
    assert_null(inv);
}

/* ---------------------------------------------------------------- inputs agree */

static ri_inventory *parse_files_ok(const char *j, const char *s, const char *t,
                                    const char *options)
{
    const ri_inventory_file jf = {"joints", j, strlen(j)}, sf = {"sections", s, strlen(s)};
    const ri_inventory_file tf = {"traffic.csv", t, t ? strlen(t) : 0};
    json_t *opt = options ? json_loads(options, 0, NULL) : NULL;
    ri_inventory *inv = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    const int rc = ri_inventory_parse_files(&jf, &sf, t ? &tf : NULL, opt, &inv, &pb);
    json_decref(opt);
    if (rc != 0) {
        fail_msg("parse_files: %s", pb.detail);
    }
    return inv;
}

static void test_inputs_agree(void **state)
{
    (void)state;
    ri_inventory *invs[3] = {
        parse_ok(NETWORK), parse_files_ok(JOINTS_CSV, SECTIONS_CSV, TRAFFIC_CSV, NULL),
        parse_files_ok(JOINTS_GEOJSON, SECTIONS_GEOJSON, NULL, TRAINS_OPTIONS)};
    char *text[3][3];
    for (int k = 0; k < 3; k++) {
        ri_inventory_result *r = run_ok(invs[k], 2);
        text[k][0] = table_text(r, RI_INV_JOINTS, RI_INV_CSV);
        text[k][1] = table_text(r, RI_INV_SECTIONS, RI_INV_CSV);
        text[k][2] = table_text(r, RI_INV_LW_RAILWAY, RI_INV_GEOJSON);
        ri_inventory_result_free(&r);
        ri_inventory_free(&invs[k]);
    }
    for (int k = 1; k < 3; k++) {
        for (int t = 0; t < 3; t++) {
            assert_string_equal(text[k][t], text[0][t]);
        }
    }
    for (int k = 0; k < 3; k++) {
        for (int t = 0; t < 3; t++) {
            free(text[k][t]);
        }
    }
}

/* ---------------------------------------------------------------- LW_RAILWAY layout */

static void test_lw_railway_columns(void **state)
{
    (void)state;
    static const char *const bands[] = {"50",   "63",   "80",   "100",  "125",  "160",
                                        "200",  "250",  "315",  "400",  "500",  "630",
                                        "800",  "1000", "1250", "1600", "2000", "2500",
                                        "3150", "4000", "5000", "6300", "8000", "10000"};
    char want[2048] = "ID_SECTION,THE_GEOM,DIR_ID";
    for (const char *p = "DEN"; *p; p++) {
        for (size_t i = 0; i < 24; i++) {
            char col[16];
            snprintf(col, sizeof col, ",LW%c%s", *p, bands[i]);
            strcat(want, col);
        }
    }
    strcat(want, "\n");
    ri_inventory *inv = parse_ok(NETWORK);
    ri_inventory_result *r = run_ok(inv, 2);
    char *csv = table_text(r, RI_INV_LW_RAILWAY, RI_INV_CSV);
    assert_memory_equal(csv, want, strlen(want));
    /* one row per section, DIR_ID 1, S2 has no night traffic: -99 (NoiseModelling's fill) */
    assert_non_null(strstr(csv, "\nS2,\"LINESTRING (1000 0, 1500 0)\",1,"));
    const char *s2 = strstr(csv, "\nS2,");
    const char *s3 = strstr(csv, "\nS3,");
    assert_non_null(s2);
    assert_non_null(s3);
    assert_non_null(strstr(s2, ",-99,-99\n"));
    free(csv);
    ri_inventory_result_free(&r);
    ri_inventory_free(&inv);
}

/* ---------------------------------------------------------------- bad input */

typedef struct bad_case {
    const char *what;
    const char *json;          /* a JSON inventory, or NULL for files */
    const char *j, *s, *t;     /* CSV / GeoJSON files */
    const char *detail_has[3]; /* substrings of the detail */
} bad_case;

#define TR "\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4}}"
#define SEC(tr) "\"sections\": [{\"id\": \"S1\", \"length_m\": 100, \"speed_kmh\": 100" tr "}]"
#define TRF ", \"traffic\": [{\"train\": \"ic\", \"day\": 1, \"evening\": 1, \"night\": 1}]"
#define JT(extra)                                                                              \
    "\"joints\": [{\"id\": \"J1\", \"section\": \"S1\", \"chainage_m\": 10, "                  \
    "\"joint\": " JOINT_C "}" extra "]"
#define OKJ "id,section,chainage_m,type,gap_mm,height_difference_mm\nJ1,S1,10,flat,5,1\n"
#define OKS "id,length_m,speed_kmh\nS1,100,100\n"
#define OKT "section,train,day,evening,night,vehicles,axles_per_vehicle\nS1,ic,1,1,1,8,4\n"

/* A profile joint in joints.csv: its points as space-separated lists in two cells. */
#define PROFJ(x, dip)                                                                          \
    "id,section,chainage_m,type,gap_mm,profile_x_m,profile_dip_mm\nJ1,S1,10,profile,5," x      \
    "," dip "\n"

static const bad_case bad_cases[] = {
    {"empty JSON", "", NULL, NULL, NULL, {"net.json", "empty", NULL}},
    {"unknown section",
     "{" TR ", " SEC(TRF) ", \"joints\": [{\"id\": \"J1\", \"section\": "
                          "\"S9\", \"chainage_m\": 1, \"joint\": " JOINT_C "}]}",
     NULL,
     NULL,
     NULL,
     {"/joints/0/section", "unknown section id \"S9\"", NULL}},
    {"duplicate joint",
     "{" TR ", " SEC(TRF) ", " JT(", {\"id\": \"J1\", \"section\": \"S1\", "
                                  "\"chainage_m\": 20, \"joint\": " JOINT_C "}") "}",
     NULL,
     NULL,
     NULL,
     {"/joints/1/id", "duplicate joint id \"J1\"", NULL}},
    {"outside",
     "{" TR ", " SEC(TRF) ", \"joints\": [{\"id\": \"J1\", \"section\": \"S1\", "
                          "\"chainage_m\": 150, \"joint\": " JOINT_C "}]}",
     NULL,
     NULL,
     NULL,
     {"/joints/0/chainage_m", "outside section \"S1\"", NULL}},
    {"negative count",
     "{" TR ", " SEC(", \"traffic\": [{\"train\": \"ic\", \"day\": -1, "
                     "\"evening\": 1, \"night\": 1}]") ", " JT("") "}",
     NULL,
     NULL,
     NULL,
     {"/sections/0/traffic/0/day", "negative count", NULL}},
    {"decimal comma JSON",
     "{" TR ", " SEC(TRF) ", \"joints\": [{\"id\": \"J1\", \"section\": "
                          "\"S1\", \"chainage_m\": \"10,5\", \"joint\": " JOINT_C "}]}",
     NULL,
     NULL,
     NULL,
     {"/joints/0/chainage_m", "decimal comma", NULL}},
    {"bad joint field",
     "{" TR
     ", " SEC(TRF) ", \"joints\": [{\"id\": \"J1\", \"section\": "
                   "\"S1\", \"chainage_m\": 1, \"joint\": {\"type\": \"flat\", \"gap_mm\": -5, "
                   "\"height_difference_mm\": 1}}]}",
     NULL,
     NULL,
     NULL,
     {"/joints/0/joint/gap_mm", "gap_mm", NULL}},
    {"bad vehicle",
     "{\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4, "
     "\"vehicle\": {\"static_load_kn\": -3}}}, " SEC(TRF) ", " JT("") "}",
     NULL,
     NULL,
     NULL,
     {"/trains/ic/vehicle/static_load_kn", NULL, NULL}},
    {"unknown train",
     "{" TR ", " SEC(", \"traffic\": [{\"train\": \"ice\", \"day\": 1, "
                     "\"evening\": 1, \"night\": 1}]") ", " JT("") "}",
     NULL,
     NULL,
     NULL,
     {"/sections/0/traffic/0/train", "\"ice\"", NULL}},
    {"no joints",
     "{" TR ", " SEC(TRF) ", \"joints\": []}",
     NULL,
     NULL,
     NULL,
     {"/joints", "non-empty", NULL}},
    {"traffic for a missing section",
     NULL,
     OKJ,
     OKS,
     "section,train,day,evening,night,vehicles,axles_per_vehicle\nS1,ic,1,1,1,8,4\nS7,ic,1,1,1,"
     ","
     "\n",
     {"traffic.csv row 3, column section", "missing section \"S7\"", NULL}},
    {"decimal comma quoted",
     NULL,
     "id,section,chainage_m,type,gap_mm,height_difference_mm\nJ1,S1,10,flat,\"5,5\",1\n",
     OKS,
     OKT,
     {"joints row 2, column gap_mm", "decimal comma", NULL}},
    {"decimal comma splits",
     NULL,
     "id,section,chainage_m,type,gap_mm,height_difference_mm\nJ1,S1,10,flat,5,5,1\n",
     OKS,
     OKT,
     {"joints row 2", "7,5", NULL}},
    {"semicolons",
     NULL,
     OKJ,
     "id;length_m;speed_kmh\nS1;100;100\n",
     OKT,
     {"sections row 1", "';'", NULL}},
    {"empty file", NULL, "", OKS, OKT, {"joints", "empty", NULL}},
    {"header only",
     NULL,
     OKJ,
     OKS,
     "section,train,day,evening,night\n",
     {"traffic.csv", "no rows", NULL}},
    {"not a number",
     NULL,
     "id,section,chainage_m,type,gap_mm,height_difference_mm\nJ1,S1,ten,"
     "flat,5,1\n",
     OKS,
     OKT,
     {"joints row 2, column chainage_m", "\"ten\"", NULL}},
    {"unknown column",
     NULL,
     "id,section,chainage_m,type,gap,height_difference_mm\nJ1,S1,1,"
     "flat,5,1\n",
     OKS,
     OKT,
     {"joints row 1", "unknown column \"gap\"", NULL}},
    {"negative count CSV",
     NULL,
     OKJ,
     OKS,
     "section,train,day,evening,night,vehicles,axles_per_vehicle\nS1,ic,1,-2,1,8,4\n",
     {"traffic.csv row 2, column evening", "negative count", NULL}},
    {"duplicate joint CSV",
     NULL,
     OKJ "J1,S1,20,flat,5,1\n",
     OKS,
     OKT,
     {"joints row 3, column id", "duplicate joint id", NULL}},
    {"bad joint CSV",
     NULL,
     "id,section,chainage_m,type,gap_mm,height_difference_mm\nJ1,S1,10,flat,5,90\n",
     OKS,
     OKT,
     {"joints row 2, column height_difference_mm", NULL, NULL}},
    {"train redefined",
     NULL,
     OKJ,
     OKS,
     OKT "S1,ic,1,1,1,9,4\n",
     {"traffic.csv row 3, column vehicles", "another vehicles", NULL}},
    {"profile point out of order",
     NULL,
     PROFJ("-0.3 -0.1 0.1 0.05", "0 1 1 0"),
     OKS,
     OKT,
     {"joints row 2, column profile_x_m", "/joint/profile/x_m/3", NULL}},
    {"profile lists of different lengths",
     NULL,
     PROFJ("-0.3 -0.1 0.1 0.3", "0 1 1"),
     OKS,
     OKT,
     {"joints row 2, column profile_", NULL, NULL}},
    {"profile decimal comma",
     NULL,
     PROFJ("\"-0,3 -0,1 0,1 0,3\"", "0 1 1 0"),
     OKS,
     OKT,
     {"joints row 2, column profile_x_m", "decimal comma", NULL}},
    {"profile not numbers",
     NULL,
     PROFJ("-0.3 -0.1 x 0.3", "0 1 1 0"),
     OKS,
     OKT,
     {"joints row 2, column profile_x_m", "\"x\" is not a number", NULL}},
};

static void test_bad_input(void **state)
{
    (void)state;
    for (size_t k = 0; k < sizeof bad_cases / sizeof bad_cases[0]; k++) {
        const bad_case *b = &bad_cases[k];
        ri_inventory *inv = (ri_inventory *)0x1;
        ri_api_problem pb;
        memset(&pb, 0, sizeof pb);
        int rc;
        if (b->json) {
            rc = ri_inventory_parse(b->json, strlen(b->json), "net.json", &inv, &pb);
        } else {
            const ri_inventory_file j = {"joints", b->j, strlen(b->j)};
            const ri_inventory_file s = {"sections", b->s, strlen(b->s)};
            const ri_inventory_file t = {"traffic.csv", b->t, strlen(b->t)};
            rc = ri_inventory_parse_files(&j, &s, &t, NULL, &inv, &pb);
        }
        print_message("%s: %d %s\n", b->what, pb.status, pb.detail);
        assert_int_equal(rc, -1);
        assert_null(inv);
        assert_int_equal(ri_api_exit_code(&pb), 2);
        for (size_t d = 0; d < 3 && b->detail_has[d]; d++) {
            if (!strstr(pb.detail, b->detail_has[d]) && !strstr(pb.pointer, b->detail_has[d])) {
                fail_msg("%s: \"%s\" not in \"%s\" (pointer %s)", b->what, b->detail_has[d],
                         pb.detail, pb.pointer);
            }
        }
    }
}

/* ---------------------------------------------------------------- the generator */

/* A profile joint (predict's third joint type) from joints.csv — its points in the cells
 * profile_x_m and profile_dip_mm — gives the tables of the same joint in the JSON form. */
static void test_profile_joint_csv(void **state)
{
    (void)state;
    static const char json[] =
        "{" TR ", " SEC(TRF) ", \"joints\": [{\"id\": \"J1\", \"section\": \"S1\", "
                             "\"chainage_m\": 10, \"joint\": {\"type\": \"profile\", "
                             "\"gap_mm\": 5, \"profile\": "
                             "{\"x_m\": [-0.3, -0.1, -0.01, 0.01, 0.1, 0.3], \"dip_mm\": [0, "
                             "0.5, 1.2, 0.9, 0.4, "
                             "0]}}}]}";
    ri_inventory *a = parse_ok(json);
    ri_inventory *b = parse_files_ok(
        PROFJ("-0.3 -0.1 -0.01 0.01 0.1 0.3", "0 0.5 1.2  0.9 0.4 0"), OKS, OKT, NULL);
    ri_inventory_result *ra = run_ok(a, 1), *rb = run_ok(b, 1);
    for (int t = RI_INV_JOINTS; t <= RI_INV_LW_RAILWAY; t++) {
        char *x = table_text(ra, (ri_inventory_table)t, RI_INV_CSV);
        char *y = table_text(rb, (ri_inventory_table)t, RI_INV_CSV);
        assert_string_equal(x, y);
        free(x);
        free(y);
    }
    json_t *rows = table_json(rb, RI_INV_JOINTS);
    const json_t *tr = json_array_get(json_object_get(json_array_get(rows, 0), "trains"), 0);
    assert_true(json_number_value(json_object_get(tr, "peak_force_kn")) > 0);
    json_decref(rows);
    ri_inventory_result_free(&ra);
    ri_inventory_result_free(&rb);
    ri_inventory_free(&a);
    ri_inventory_free(&b);
}

static char *read_text(const char *dir, const char *name, size_t *len)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    char *buf = malloc(1 << 22);
    assert_non_null(buf);
    *len = fread(buf, 1, (1 << 22) - 1, f);
    buf[*len] = '\0';
    fclose(f);
    return buf;
}

static void test_generator(void **state)
{
    (void)state;
    char d1[] = "/tmp/test_inventory_XXXXXX", d2[] = "/tmp/test_inventory_XXXXXX";
    assert_non_null(mkdtemp(d1));
    assert_non_null(mkdtemp(d2));
    const ri_netgen_opts a = {7, 400, 3, 0}, b = {8, 400, 3, 0};
    ri_netgen_stats st;
    assert_int_equal(ri_netgen_write(d1, &a, &st), 0);
    assert_int_equal(st.joints, 400);
    size_t n1, n2;
    char *j1 = read_text(d1, "joints.csv", &n1);
    assert_int_equal(ri_netgen_write(d2, &a, &st), 0); /* same seed: same network */
    char *j2 = read_text(d2, "joints.csv", &n2);
    assert_int_equal(n1, n2);
    assert_memory_equal(j1, j2, n1);
    free(j2);
    assert_int_equal(ri_netgen_write(d2, &b, &st), 0); /* another seed: another one */
    j2 = read_text(d2, "joints.csv", &n2);
    assert_true(n1 != n2 || memcmp(j1, j2, n1) != 0);
    /* every dimension in mm rounded to 0.1 mm, within the stated ranges */
    size_t dipped = 0;
    for (char *line = strchr(j1, '\n') + 1; *line; line = strchr(line, '\n') + 1) {
        char type[16];
        double ch, gap, h, d = 0.0, L = 0.0;
        const int got =
            sscanf(line, "J%*d,S%*d,%lf,%15[a-z],%lf,%lf,%lf,%lf", &ch, type, &gap, &h, &d, &L);
        assert_true(got >= 4);
        assert_true(gap >= 3.0 && gap <= 16.0 && fabs(h) <= 2.5);
        assert_float_equal(gap * 10.0, round(gap * 10.0), 1e-9);
        assert_float_equal(h * 10.0, round(h * 10.0), 1e-9);
        if (strcmp(type, "dipped") == 0) {
            dipped++;
            assert_true(d >= 0.5 && d <= 12.0 && L >= 0.39 && L <= 0.61);
            assert_float_equal(d * 10.0, round(d * 10.0), 1e-9);
        }
    }
    assert_true(dipped > 250 && dipped < 390); /* 80 % dipped */
    free(j1);
    free(j2);
    /* the files are a valid inventory */
    const ri_netgen_opts small = {3, 60, 3, 5};
    assert_int_equal(ri_netgen_write(d1, &small, &st), 0);
    size_t lj, ls, lt;
    char *fj = read_text(d1, "joints.csv", &lj), *fs = read_text(d1, "sections.csv", &ls);
    char *ft = read_text(d1, "traffic.csv", &lt);
    ri_inventory *inv = parse_files_ok(fj, fs, ft, NULL);
    assert_int_equal(ri_inventory_case_count(inv), 180);
    ri_inventory_free(&inv);
    free(fj);
    free(fs);
    free(ft);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' '%s'", d1, d2);
    assert_int_equal(system(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_smallest_inventory),
        cmocka_unit_test(test_three_sections_hand_calculation),
        cmocka_unit_test(test_ranking_and_cache),
        cmocka_unit_test(test_joint_cases),
        cmocka_unit_test(test_cache_bounded),
        cmocka_unit_test(test_stop_after_cases),
        cmocka_unit_test(test_solver_member),
        cmocka_unit_test(test_inputs_agree),
        cmocka_unit_test(test_profile_joint_csv),
        cmocka_unit_test(test_lw_railway_columns),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_generator),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
