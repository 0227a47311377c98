/* test_api.c — the v1 request contract: validation errors name the field (JSON pointer)
 * and the value, the resolved model has every default, units convert at the edge, the
 * sweep grid is ordered as documented, problems serialise as RFC 9457. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "../../api/src/api_internal.h"
#include "railimpact_api/api.h"

#define FIG7_JOINT                                                                             \
    "\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "           \
    "\"dip_depth_mm\": 10, \"dip_length_m\": 0.5}"

/* Parses body; asserts failure with status and pointer; returns the problem. */
static ri_api_problem expect_error(const char *body, int status, const char *pointer)
{
    ri_request *rq = (ri_request *)0x1;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    const int rc = ri_api_parse(body, strlen(body), &rq, &pb);
    print_message("%d %s at \"%s\": %s\n", pb.status, pb.title, pb.pointer, pb.detail);
    assert_int_equal(rc, -1);
    assert_null(rq);
    assert_int_equal(pb.status, status);
    assert_string_equal(pb.pointer, pointer);
    assert_true(strlen(pb.detail) > 0);
    return pb;
}

static ri_request *expect_ok(const char *body)
{
    ri_request *rq = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (ri_api_parse(body, strlen(body), &rq, &pb) != 0) {
        fail_msg("unexpected %d at \"%s\": %s", pb.status, pb.pointer, pb.detail);
    }
    assert_non_null(rq);
    return rq;
}

static void test_missing_speed(void **state)
{
    (void)state;
    ri_api_problem pb = expect_error("{" FIG7_JOINT ", \"vehicle\": {\"static_load_kn\": 100}}",
                                     422, "/vehicle/speed_kmh");
    assert_non_null(strstr(pb.detail, "speed_kmh"));
    expect_error("{" FIG7_JOINT "}", 422, "/vehicle/speed_kmh");
}

static void test_negative_and_large_speed(void **state)
{
    (void)state;
    ri_api_problem pb = expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": -80}}", 422,
                                     "/vehicle/speed_kmh");
    assert_non_null(strstr(pb.detail, "-80")); /* the value is in the message */
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 0}}", 422,
                 "/vehicle/speed_kmh");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 500.5}}", 422,
                 "/vehicle/speed_kmh");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": [20, 30, 40, -1]}}", 422,
                 "/vehicle/speeds_kmh/3");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": []}}", 422,
                 "/vehicle/speeds_kmh");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, \"speeds_kmh\": [80]}}",
                 422, "/vehicle/speeds_kmh");
    /* so slow that the dipped stretch would take more than the time cap */
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": [80, 0.01]}}", 422,
                 "/vehicle/speeds_kmh/1");
}

static void test_malformed_json(void **state)
{
    (void)state;
    /* a NaN literal is not JSON: 400 with the position */
    ri_api_problem pb =
        expect_error("{" FIG7_JOINT ",\n \"vehicle\": {\"speed_kmh\": NaN}}", 400, "");
    assert_int_equal(pb.line, 2);
    assert_true(pb.column > 1);
    assert_string_equal(pb.title, "Malformed JSON");
    pb = expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, \"speed_kmh\": 90}}",
                      400, "");
    assert_non_null(strstr(pb.detail, "duplicate"));
    pb = expect_error("", 400, "");
    assert_int_equal(pb.line, 1);
    expect_error("{\"joint\": ", 400, "");
    expect_error("[1, 2]", 422, "");
}

/* A problem always serialises, even when its text quotes a multi-byte character cut in half
 * (jansson's message for a bad escape before U+01BF ends inside it: the fuzzer found that
 * this gave a 500 instead of a 400; fuzz/regression/invalid_escape_split_utf8.json). */
static void test_problem_text_is_valid_utf8(void **state)
{
    (void)state;
    const char body[] = "{\"\\\xC6\xBF\": 1}";
    ri_api_problem pb = expect_error(body, 400, "");
    json_t *j = ri_api_problem_json(&pb);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "status")), 400);
    assert_true(strlen(json_string_value(json_object_get(j, "detail"))) > 0);
    json_decref(j);
    /* a detail cut inside a 3-byte character by a fixed-size buffer */
    ri_api_problem cut = pb;
    snprintf(cut.detail, sizeof cut.detail, "value \xE2\x82");
    j = ri_api_problem_json(&cut);
    assert_non_null(j);
    assert_string_equal(json_string_value(json_object_get(j, "detail")), "value ??");
    json_decref(j);
}

static void test_joint_errors(void **state)
{
    (void)state;
    expect_error("{\"vehicle\": {\"speed_kmh\": 80}}", 422, "/joint");
    expect_error("{\"joint\": {\"gap_mm\": 7}, \"vehicle\": {\"speed_kmh\": 80}}", 422,
                 "/joint/type");
    expect_error("{\"joint\": {\"type\": \"round\"}, \"vehicle\": {\"speed_kmh\": 80}}", 422,
                 "/joint/type");
    expect_error(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "
        "\"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}}",
        422, "/joint/dip_depth_mm");
    /* a dip deeper than sensible */
    ri_api_problem pb = expect_error(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "
        "\"dip_depth_mm\": 45, \"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}}",
        422, "/joint/dip_depth_mm");
    assert_non_null(strstr(pb.detail, "45"));
    expect_error("{\"joint\": {\"type\": \"flat\", \"gap_mm\": 7, \"height_difference_mm\": 1, "
                 "\"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}}",
                 422, "/joint/dip_length_m");
    expect_error(
        "{\"joint\": {\"type\": \"flat\", \"gap_mm\": -1, \"height_difference_mm\": 1}, "
        "\"vehicle\": {\"speed_kmh\": 80}}",
        422, "/joint/gap_mm");
    expect_error("{\"joint\": {\"type\": \"flat\", \"gap_mm\": 7, \"height_difference_mm\": 1, "
                 "\"profile\": {}}, \"vehicle\": {\"speed_kmh\": 80}}",
                 422, "/joint/profile");
}

#define PROFILE(X, Y)                                                                          \
    "{\"joint\": {\"type\": \"profile\", \"gap_mm\": 7, \"profile\": {\"x_m\": " X             \
    ", \"dip_mm\": " Y "}}, \"vehicle\": {\"speed_kmh\": 80}}"

static void test_profile_errors(void **state)
{
    (void)state;
    expect_error(PROFILE("[-0.5, -0.1, -0.2, 0.1, 0.5]", "[0, 5, 4, 4, 0]"), 422,
                 "/joint/profile/x_m/2");
    expect_error(PROFILE("[-0.5, 0.5]", "[0, 0]"), 422, "/joint/profile/x_m");
    expect_error(PROFILE("[-0.5, -0.1, 0.1, 0.5]", "[0, 5, 4]"), 422, "/joint/profile/dip_mm");
    expect_error(PROFILE("[-0.5, -0.001, 0.1, 0.5]", "[0, 5, 4, 0]"), 422,
                 "/joint/profile/x_m/1"); /* inside the 7 mm gap */
    expect_error(PROFILE("[-0.5, -0.3, -0.1, 0.5]", "[0, 1, 5, 0]"), 422,
                 "/joint/profile/x_m"); /* one point after the gap */
    expect_error(PROFILE("[-0.5, -0.1, 0.1, 0.5]", "[0, 5, 4, 90]"), 422,
                 "/joint/profile/dip_mm/3");
    expect_error(PROFILE("[-0.5, \"a\", 0.1, 0.5]", "[0, 5, 4, 0]"), 422,
                 "/joint/profile/x_m/1");
    expect_error(
        "{\"joint\": {\"type\": \"profile\", \"gap_mm\": 7, \"height_difference_mm\": 1,"
        " \"profile\": {\"x_m\": [-0.5, -0.1, 0.1, 0.5], \"dip_mm\": [0, 5, 4, 0]}}, "
        "\"vehicle\": {\"speed_kmh\": 80}}",
        422, "/joint/height_difference_mm");
}

static void test_unknown_fields_and_types(void **state)
{
    (void)state;
    ri_api_problem pb = expect_error(
        "{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"colour\": 1}", 422, "/colour");
    assert_non_null(strstr(pb.detail, "colour"));
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed\": 80}}", 422, "/vehicle/speed");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": {\"rail\": "
                 "{\"youngs_modulus\": 2e11}}}",
                 422, "/track/rail/youngs_modulus");
    expect_error("{" FIG7_JOINT
                 ", \"vehicle\": {\"speed_kmh\": 80}, \"output\": {\"a/b~c\": 1}}",
                 422, "/output/a~1b~0c"); /* RFC 6901 escaping */
    pb = expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": \"80\"}}", 422,
                      "/vehicle/speed_kmh");
    assert_non_null(strstr(pb.detail, "a string"));
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"output\": {\"history\": "
                 "\"yes\"}}",
                 422, "/output/history");
    expect_error("{\"joint\": [1], \"vehicle\": {\"speed_kmh\": 80}}", 422, "/joint");
    expect_error("{" FIG7_JOINT ", \"vehicle\": 80}", 422, "/vehicle");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, \"static_load_kn\": null}}",
                 422, "/vehicle/static_load_kn");
}

static void test_ranges(void **state)
{
    (void)state;
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, \"static_load_kn\": 0}}",
                 422, "/vehicle/static_load_kn");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, \"static_load_kn\": 1001}}",
                 422, "/vehicle/static_load_kn");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, \"wheel_radius_m\": 2}}",
                 422, "/vehicle/wheel_radius_m");
    expect_error("{" FIG7_JOINT
                 ", \"vehicle\": {\"speed_kmh\": 80, \"wheel_damping_ns_per_m\": "
                 "0}}",
                 422, "/vehicle/wheel_damping_ns_per_m");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"output\": "
                 "{\"sample_rate_hz\": 999}}",
                 422, "/output/sample_rate_hz");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"output\": "
                 "{\"sample_rate_hz\": 200001}}",
                 422, "/output/sample_rate_hz");
    expect_error("{" FIG7_JOINT
                 ", \"vehicle\": {\"speed_kmh\": 80}, \"solver\": {\"rtol\": 0.1}}",
                 422, "/solver/rtol");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": {\"rail\": "
                 "{\"density_kg_per_m3\": -7850}}}",
                 422, "/track/rail/density_kg_per_m3");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": {\"preset\": "
                 "\"best\"}}",
                 422, "/track/preset");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": {\"preset\": "
                 "\"table1\", \"pad\": {\"loss_factor\": 0.2}}}",
                 422, "/track/pad");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": "
                 "{\"receptance_fit\": {\"a\": [1, 2, 3], \"b\": [1, 2, 3, 4]}}}",
                 422, "/track/receptance_fit/a");
    /* a1 < 0: a pole in the right half-plane */
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": "
                 "{\"receptance_fit\": {\"a\": [-1.82e3, 1.33e7, 8.50e9, 4.51e12], "
                 "\"b\": [3.25e-6, 3.78e-2, 3.28e1, 8.27e4]}}}",
                 422, "/track/receptance_fit");
}

static void test_sweep_errors(void **state)
{
    (void)state;
    /* 11 x 10 x 10 = 1100 cases > 1000 */
    expect_error("{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"dip_length_m\": 0.5}, "
                 "\"sweep\": {\"height_difference_mm\": "
                 "[0,1,2,3,4,5,6,7,8,9,10], \"dip_depth_mm\": [1,2,3,4,5,6,7,8,9,10], "
                 "\"speeds_kmh\": [10,20,30,40,50,60,70,80,90,100]}}",
                 422, "/sweep");
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"sweep\": "
                 "{\"height_difference_mm\": [0, 1]}}",
                 422, "/sweep/height_difference_mm"); /* also given in /joint */
    expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"sweep\": "
                 "{\"speeds_kmh\": [50, 80]}}",
                 422, "/sweep/speeds_kmh");
    expect_error(
        "{\"joint\": {\"type\": \"flat\", \"gap_mm\": 7, \"height_difference_mm\": 1}, "
        "\"vehicle\": {\"speed_kmh\": 80}, \"sweep\": {\"dip_depth_mm\": [5, 10]}}",
        422, "/sweep/dip_depth_mm");
    expect_error(
        "{\"joint\": {\"type\": \"flat\", \"gap_mm\": 7}, \"vehicle\": {\"speed_kmh\": 80},"
        " \"sweep\": {\"height_difference_mm\": [0, 1, 30]}}",
        422, "/sweep/height_difference_mm/2");
    expect_error("{" FIG7_JOINT
                 ", \"vehicle\": {\"speed_kmh\": 80}, \"sweep\": {\"colour\": [1]}}",
                 422, "/sweep/colour");
    /* history of 1000 cases at 200 kHz is over the sample limit */
    char body[4096];
    int k = snprintf(body, sizeof body, "{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": [");
    for (int i = 0; i < 100; i++) {
        k += snprintf(body + k, sizeof body - (size_t)k, "%s%d", i ? "," : "", 20 + i);
    }
    snprintf(body + k, sizeof body - (size_t)k,
             "]}, \"output\": {\"sample_rate_hz\": 200000}, \"sweep\": {\"static_load_kn\": "
             "[50, 100]}}");
    expect_error(body, 422, "/output/history");
}

static json_t *model_of(ri_request *rq)
{
    json_t *cases = json_array();
    json_t *resp = ri_api_response(rq, cases);
    json_decref(cases);
    assert_non_null(resp);
    json_t *m = json_incref(json_object_get(resp, "model"));
    json_decref(resp);
    return m;
}

static double num_at(json_t *o, const char *a, const char *b)
{
    json_t *v = json_object_get(json_object_get(o, a), b);
    if (!json_is_number(v)) {
        fail_msg("no number at %s/%s", a, b);
    }
    return json_number_value(v);
}

static void test_defaults_filled(void **state)
{
    (void)state;
    ri_request *rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}}");
    assert_int_equal(ri_request_case_count(rq), 1);
    json_t *m = model_of(rq);
    json_t *veh = json_object_get(m, "vehicle");
    assert_true(num_at(m, "vehicle", "speed_kmh") == 80.0);
    assert_true(num_at(m, "vehicle", "static_load_kn") == 100.0);
    assert_true(num_at(m, "vehicle", "wheel_radius_m") == 0.46);
    assert_true(num_at(m, "vehicle", "unsprung_mass_kg") == 600.0);
    assert_true(num_at(m, "vehicle", "wheel_stiffness_n_per_m") == 4.59e9);
    assert_true(num_at(m, "vehicle", "wheel_damping_ns_per_m") == 1.66e4);
    assert_true(num_at(m, "vehicle", "hertz_constant_n_per_m1_5") == 9.37e10);
    assert_int_equal(json_object_size(veh), 7);
    assert_true(num_at(m, "joint", "gap_mm") == 7.0);
    assert_true(num_at(m, "joint", "dip_length_m") == 0.5);
    assert_true(json_is_true(json_object_get(json_object_get(m, "output"), "history")));
    assert_true(json_is_false(json_object_get(json_object_get(m, "output"), "geometry")));
    assert_true(num_at(m, "output", "sample_rate_hz") == 20000.0);
    ri_sim_config core_default;
    ri_sim_config_default(&core_default);
    assert_true(num_at(m, "solver", "rtol") == core_default.rtol);

    json_t *tr = json_object_get(m, "track");
    assert_string_equal(json_string_value(json_object_get(tr, "source")), "preset");
    assert_string_equal(json_string_value(json_object_get(tr, "preset")), "wu-thompson-2003");
    json_t *par = json_object_get(tr, "parameters");
    size_t n = 0;
    const char *key;
    json_t *grp;
    json_object_foreach(par, key, grp)
    {
        n += json_object_size(grp);
    }
    assert_int_equal(n, 12); /* all of Table 1's track parameters, with units in the names */
    assert_true(num_at(par, "rail", "youngs_modulus_n_per_m2") == 2.1e11);
    assert_true(num_at(par, "sleeper", "mass_kg_per_m") == 270.0);
    assert_true(num_at(par, "ballast", "loss_factor") == 1.0);
    json_t *fit = json_object_get(tr, "receptance_fit");
    assert_string_equal(json_string_value(json_object_get(fit, "origin")), "published");
    assert_true(json_real_value(json_array_get(json_object_get(fit, "a"), 0)) == 1.82e3);
    assert_true(json_real_value(json_array_get(json_object_get(fit, "b"), 3)) == 8.27e4);
    assert_true(json_real_value(json_array_get(json_object_get(fit, "band_hz"), 1)) == 5000.0);
    assert_true(json_is_number(json_object_get(fit, "max_error_db")));
    json_decref(m);
    ri_request_free(&rq);
    assert_null(rq);
}

static void test_units_at_the_edge(void **state)
{
    (void)state;
    ri_request *rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80, "
                               "\"static_load_kn\": 50, \"wheel_radius_m\": 0.45}}");
    ri_sim_config cfg;
    ri_api_case_config(rq, 0, &cfg);
    assert_true(fabs(cfg.V - 22.2222222222) < 1e-9); /* 80 km/h */
    assert_true(cfg.W == 5e4);                       /* 50 kN */
    assert_true(cfg.wheel.r == 0.45 && cfg.wheel.M == 600.0 && cfg.wheel.C_H == 9.37e10);
    ri_sim_config core_default;
    ri_sim_config_default(&core_default);
    assert_true(cfg.sample_rate == 20000.0 && cfg.rtol == core_default.rtol);
    assert_true(cfg.track.a[3] == 4.51e12);
    const ri_joint *j = &rq->geoms[0].joint;
    assert_true(fabs(j->w - 7e-3) < 1e-15 && fabs(j->h - 1e-3) < 1e-15);
    assert_true(fabs(j->d - 10e-3) < 1e-15 && j->L == 0.5);
    assert_true(rq->geoms[0].r == 0.45);
    json_t *m = model_of(rq);
    assert_true(num_at(m, "vehicle", "speed_kmh") == 80.0); /* echoed in km/h */
    assert_true(num_at(m, "vehicle", "static_load_kn") == 50.0);
    json_decref(m);
    ri_request_free(&rq);
}

static void test_sweep_grid_order(void **state)
{
    (void)state;
    ri_request *rq = expect_ok(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"dip_length_m\": 0.5}, "
        "\"vehicle\": {\"speeds_kmh\": [50, 100, 150]}, \"output\": {\"history\": false}, "
        "\"sweep\": {\"height_difference_mm\": [0, 1, 2, 3], \"dip_depth_mm\": [5, 10]}}");
    assert_int_equal(ri_request_case_count(rq), 24);
    assert_int_equal(rq->n_geoms, 8); /* trajectories shared by the three speeds */
    double v[RI_F_COUNT];
    size_t g;
    /* the first sweep key varies slowest, the vehicle's speed list fastest */
    ri_api_case_values(rq, 0, v, &g);
    assert_true(v[RI_F_H] == 0 && v[RI_F_D] == 5 && v[RI_F_SPEED] == 50 && g == 0);
    ri_api_case_values(rq, 1, v, &g);
    assert_true(v[RI_F_H] == 0 && v[RI_F_D] == 5 && v[RI_F_SPEED] == 100 && g == 0);
    ri_api_case_values(rq, 3, v, &g);
    assert_true(v[RI_F_H] == 0 && v[RI_F_D] == 10 && v[RI_F_SPEED] == 50 && g == 1);
    ri_api_case_values(rq, 23, v, &g);
    assert_true(v[RI_F_H] == 3 && v[RI_F_D] == 10 && v[RI_F_SPEED] == 150 && g == 7);
    for (size_t i = 0; i < 24; i++) {
        ri_api_case_values(rq, i, v, &g);
        const ri_joint *j = &rq->geoms[g].joint;
        assert_true(fabs(j->h - v[RI_F_H] * 1e-3) < 1e-15 &&
                    fabs(j->d - v[RI_F_D] * 1e-3) < 1e-15);
    }
    json_t *m = model_of(rq);
    json_t *sw = json_object_get(m, "sweep");
    assert_int_equal(json_object_size(sw), 2);
    assert_null(json_object_get(json_object_get(m, "joint"), "height_difference_mm"));
    assert_int_equal(
        json_array_size(json_object_get(json_object_get(m, "vehicle"), "speeds_kmh")), 3);
    json_decref(m);
    ri_request_free(&rq);
}

static void test_track_sources(void **state)
{
    (void)state;
    ri_request *rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": "
                               "{\"pad\": {\"stiffness_n_per_m2\": 3.5e8}}}");
    assert_int_equal(rq->track_source, RI_TRACK_SRC_PARAMETERS);
    assert_int_equal(rq->fit_origin, RI_FIT_FITTED);
    assert_true(rq->track.k_p == 3.5e8 && rq->track.k_b == 8.33e7); /* rest from Table 1 */
    ri_request_free(&rq);
    rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, \"track\": "
                   "{\"receptance_fit\": {\"a\": [1.82e3, 1.33e7, 8.50e9, 4.51e12], "
                   "\"b\": [3.25e-6, 3.78e-2, 3.28e1, 8.27e4]}}}");
    assert_int_equal(rq->track_source, RI_TRACK_SRC_USER);
    json_t *m = model_of(rq);
    json_t *fit = json_object_get(json_object_get(m, "track"), "receptance_fit");
    assert_string_equal(json_string_value(json_object_get(fit, "origin")), "user");
    ri_request_free(&rq);
    /* the user's copy of the published coefficients has the published error report */
    rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}}");
    json_t *m2 = model_of(rq);
    json_t *fit2 = json_object_get(json_object_get(m2, "track"), "receptance_fit");
    assert_true(json_number_value(json_object_get(fit, "max_error_db")) ==
                json_number_value(json_object_get(fit2, "max_error_db")));
    json_decref(m);
    json_decref(m2);
    ri_request_free(&rq);
}

static void test_problem_json(void **state)
{
    (void)state;
    ri_api_problem pb = expect_error("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": -1}}", 422,
                                     "/vehicle/speed_kmh");
    json_t *j = ri_api_problem_json(&pb);
    assert_string_equal(json_string_value(json_object_get(j, "type")), "about:blank");
    assert_int_equal(json_integer_value(json_object_get(j, "status")), 422);
    assert_string_equal(json_string_value(json_object_get(j, "field")), "/vehicle/speed_kmh");
    assert_null(json_object_get(j, "line"));
    assert_int_equal(ri_api_exit_code(&pb), 2);
    json_decref(j);
    pb = expect_error("{\n\n  x", 400, "");
    j = ri_api_problem_json(&pb);
    assert_int_equal(json_integer_value(json_object_get(j, "line")), 3);
    assert_int_equal(ri_api_exit_code(&pb), 2);
    json_decref(j);
    pb.status = 500;
    assert_int_equal(ri_api_exit_code(&pb), 1);
}

static void test_nonfinite_never_dropped(void **state)
{
    (void)state;
    ri_jb b = {0};
    json_t *o = json_object();
    ri_jb_num(&b, o, "ok", 1.0);
    ri_jb_num(&b, o, "peak_force_kn", NAN);
    ri_jb_num(&b, o, "later", 2.0);
    assert_int_equal(b.failed, 2);
    assert_string_equal(b.what, "peak_force_kn");
    const double x[3] = {1.0, INFINITY, 2.0};
    ri_jb c = {0};
    assert_null(ri_jb_array(&c, "force_kn", x, 3, 1.0, NULL));
    assert_int_equal(c.failed, 2);
    json_decref(o);
}

#define VEH80 ", \"vehicle\": {\"speed_kmh\": 80}"

static void test_acoustic_validation(void **state)
{
    (void)state;
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": 1}", 422, "/analysis");
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"window\": 1}}", 422,
                 "/analysis/window");
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"window_s\": 5}}", 422,
                 "/analysis/window_s");
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"bands_hz\": [50]}}", 422,
                 "/analysis/bands_hz");
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"bands_hz\": [1000, 100]}}", 422,
                 "/analysis/bands_hz");
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"bands_hz\": [60, 10000]}}", 422,
                 "/analysis/bands_hz");
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"joint_spacing_m\": 0}}", 422,
                 "/analysis/joint_spacing_m");
    expect_error("{" FIG7_JOINT VEH80 ", \"radiation\": {\"model\": \"twins\"}}", 422,
                 "/radiation/model");
    expect_error("{" FIG7_JOINT VEH80 ", \"radiation\": {\"track_type\": \"slab\"}}", 422,
                 "/radiation/track_type");
    expect_error("{" FIG7_JOINT VEH80 ", \"radiation\": {\"wheel_roughness\": 3}}", 422,
                 "/radiation/wheel_roughness");
    expect_error("{" FIG7_JOINT VEH80 ", \"radiation\": {\"rail_roughness\": \"B\"}}", 422,
                 "/radiation/rail_roughness");
    expect_error("{" FIG7_JOINT VEH80 ", \"radiation\": {\"wheel_diameter_mm\": 100}}", 422,
                 "/radiation/wheel_diameter_mm");
    expect_error("{" FIG7_JOINT VEH80 ", \"radiation\": {\"colour\": 1}}", 422,
                 "/radiation/colour");
    /* 20 kHz cannot resolve the 10 kHz band; 12.5 kHz is enough up to 5 kHz */
    ri_api_problem pb =
        expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"sample_rate_hz\": 20000}}", 422,
                     "/analysis/sample_rate_hz");
    assert_non_null(strstr(pb.detail, "22440"));
    expect_error("{" FIG7_JOINT VEH80 ", \"analysis\": {\"sample_rate_hz\": 1e6}}", 422,
                 "/analysis/sample_rate_hz");
    ri_request *rq = expect_ok("{" FIG7_JOINT VEH80 ", \"analysis\": {\"bands_hz\": [50, "
                               "5000], \"sample_rate_hz\": 12500}}");
    ri_request_free(&rq);
    /* the history rate is free of the analysis: 20 kHz (or 5 kHz) with the analysis is fine */
    rq = expect_ok("{" FIG7_JOINT VEH80
                   ", \"analysis\": {}, \"output\": {\"sample_rate_hz\": 20000}}");
    assert_true(rq->sample_rate == 20000.0 && rq->analysis_rate == RI_SPECTRUM_FS_DEFAULT);
    ri_request_free(&rq);
    rq = expect_ok("{" FIG7_JOINT VEH80
                   ", \"analysis\": {}, \"output\": {\"sample_rate_hz\": 5000}}");
    ri_request_free(&rq);
}

static void test_acoustic_defaults_and_sharing(void **state)
{
    (void)state;
    ri_request *rq = expect_ok("{" FIG7_JOINT VEH80 ", \"radiation\": {}}");
    assert_true(rq->acoustic);
    /* the simulation runs at the analysis rate, the history keeps its own default */
    assert_true(rq->analysis_rate == RI_SPECTRUM_FS_DEFAULT);
    assert_true(rq->sample_rate == 20000.0);
    ri_sim_config cfg;
    ri_api_case_config(rq, 0, &cfg);
    assert_true(cfg.sample_rate == RI_SPECTRUM_FS_DEFAULT);
    json_t *m = model_of(rq);
    assert_true(num_at(m, "analysis", "sample_rate_hz") == RI_SPECTRUM_FS_DEFAULT);
    assert_true(num_at(m, "output", "sample_rate_hz") == 20000.0);
    assert_true(num_at(m, "analysis", "window_s") == 0.125);
    assert_true(num_at(m, "analysis", "joint_spacing_m") == 18.0);
    json_t *bands = json_object_get(json_object_get(m, "analysis"), "bands_hz");
    assert_true(json_number_value(json_array_get(bands, 0)) == 50.0);
    assert_true(json_number_value(json_array_get(bands, 1)) == 10000.0);
    json_t *rad = json_object_get(m, "radiation");
    assert_string_equal(json_string_value(json_object_get(rad, "model")), "cnossos");
    assert_string_equal(json_string_value(json_object_get(rad, "wheel_roughness")),
                        "cast_iron");
    assert_string_equal(json_string_value(json_object_get(rad, "rail_roughness")), "E");
    assert_true(num_at(m, "radiation", "wheel_diameter_mm") == 920.0); /* 2 x 0.46 m */
    json_decref(m);
    ri_request_free(&rq);
    /* no analysis: the plain default rate, no acoustic members */
    rq = expect_ok("{" FIG7_JOINT VEH80 "}");
    assert_false(rq->acoustic);
    assert_true(rq->sample_rate == 20000.0);
    m = model_of(rq);
    assert_null(json_object_get(m, "analysis"));
    json_decref(m);
    ri_request_free(&rq);
    /* one radiation model per static load, shared by the speeds */
    rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": [50, 100, 150]}, "
                   "\"sweep\": {\"static_load_kn\": [50, 100]}, \"analysis\": {}, "
                   "\"output\": {\"history\": false}}");
    assert_int_equal(ri_request_case_count(rq), 6);
    assert_int_equal(rq->n_rad, 2);
    assert_int_equal(rq->n_geoms, 1);
    assert_int_equal(ri_api_subgrid_index(rq, 2, ri_api_field_wheel), 0);
    assert_int_equal(ri_api_subgrid_index(rq, 3, ri_api_field_wheel), 1);
    ri_request_free(&rq);
}

/* The response to a request that must succeed (new reference). */
static json_t *predict_ok(const char *body)
{
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    json_t *resp = ri_api_predict(body, strlen(body), &pb);
    if (!resp) {
        fail_msg("unexpected %d at \"%s\": %s", pb.status, pb.pointer, pb.detail);
    }
    return resp;
}

/* The single case of a request, computed with ri_api_predict (new reference). */
static json_t *predict_case(const char *body)
{
    json_t *resp = predict_ok(body);
    json_t *c = json_incref(json_array_get(json_object_get(resp, "cases"), 0));
    json_decref(resp);
    assert_non_null(c);
    return c;
}

/* max |a[i] - b[i]| over the common samples of two history channels; their sizes may
 * differ by at most `slack` samples at the end. Also the max |b|. */
static double channel_diff(json_t *ha, json_t *hb, const char *key, size_t slack, double *bmax)
{
    json_t *a = json_object_get(ha, key), *b = json_object_get(hb, key);
    const size_t na = json_array_size(a), nb = json_array_size(b);
    assert_true(na > 1000 && nb > 1000);
    assert_true(na <= nb + slack && nb <= na + slack);
    double d = 0.0;
    *bmax = 0.0;
    for (size_t i = 0; i < (na < nb ? na : nb); i++) {
        const double x = json_number_value(json_array_get(a, i));
        const double y = json_number_value(json_array_get(b, i));
        d = fmax(d, fabs(x - y));
        *bmax = fmax(*bmax, fabs(y));
    }
    return d;
}

/* The history from the analysis run (fine record) against a direct run at the history
 * rate: the same grid, the same numbers to tol_f of the peak force (and tol_f of the
 * largest displacement). */
static void compare_history(const char *with_analysis, const char *direct, size_t slack,
                            double tol_f)
{
    json_t *ca = predict_case(with_analysis), *cb = predict_case(direct);
    json_t *ha = json_object_get(ca, "history"), *hb = json_object_get(cb, "history");
    assert_non_null(json_object_get(ca, "force_level_db")); /* the analysis was made */
    double m, peak;
    assert_true(channel_diff(ha, hb, "time_s", slack, &m) < 1e-15);
    const double df = channel_diff(ha, hb, "force_kn", slack, &peak);
    print_message("history: max |force difference| = %.3g of the peak force (%.6g kN), "
                  "tolerance %.0e\n",
                  df / peak, peak, tol_f);
    assert_true(df <= tol_f * peak);
    const char *disp[] = {"wheel_displacement_mm", "rail_displacement_mm", "excitation_mm"};
    for (size_t k = 0; k < 3; k++) {
        const double dx = channel_diff(ha, hb, disp[k], slack, &m);
        print_message("        max |%s difference| = %.3g of its max (%.4g mm)\n", disp[k],
                      dx / m, m);
        assert_true(dx <= tol_f * m);
    }
    /* the peak is located between steps, whatever the sample rate */
    assert_true(fabs(json_number_value(json_object_get(ca, "peak_force_kn")) -
                     json_number_value(json_object_get(cb, "peak_force_kn"))) <= 1e-9 * peak);
    json_decref(ca);
    json_decref(cb);
}

/* 100 kHz / 20 kHz is an integer: the history is the fine record decimated, which is the
 * direct 20 kHz run's own samples (the core's samples are dense output of one integration
 * whose steps do not depend on the rate) -- equal to rounding. */
static void test_history_decimated_from_analysis_rate(void **state)
{
    (void)state;
    compare_history("{" FIG7_JOINT VEH80 ", \"analysis\": {}}", "{" FIG7_JOINT VEH80 "}", 0,
                    1e-12);
}

/* 100 kHz / 30 kHz is not: cubic interpolation of x_w, x_r, x_o exact, eq. (7) for the
 * force (history.c); it agrees with a direct 30 kHz run to 1e-4 of the peak force. The
 * 160 km/h case of Fig. 7 loses contact, so the loss intervals are exercised too. */
static void test_history_resampled_rate(void **state)
{
    (void)state;
#define OUT30 ", \"output\": {\"sample_rate_hz\": 30000}"
#define VEH160 ", \"vehicle\": {\"speed_kmh\": 160}"
    compare_history("{" FIG7_JOINT VEH80 OUT30 ", \"analysis\": {\"sample_rate_hz\": 100000}}",
                    "{" FIG7_JOINT VEH80 OUT30 "}", 1, 1e-4);
    compare_history("{" FIG7_JOINT VEH160 OUT30 ", \"analysis\": {}}",
                    "{" FIG7_JOINT VEH160 OUT30 "}", 1, 1e-4);
#undef OUT30
#undef VEH160
}

/* A case whose simulated time runs out before the force settles is reported as such:
 * status "not_settled" and a warning, with the results still there. The request cannot
 * ask for a shorter time than the disturbed stretch + 0.5 s, so the run path is called
 * with a cap 5 ms past the joint (the P2 ringing lasts tens of ms). */
static void test_not_settled_reported(void **state)
{
    (void)state;
    ri_request *rq = expect_ok("{" FIG7_JOINT VEH80 ", \"output\": {\"history\": false}}");
    ri_api_worker *wk = ri_api_worker_new();
    ri_sim_config cfg;
    ri_api_problem pb;
    json_t *c = NULL;
    double zb, ze, xe;
    ri_api_case_config(rq, 0, &cfg);
    ri_trajectory_extent(rq->geoms[0].traj, &zb, &ze, &xe);
    cfg.max_duration = (ze - zb + cfg.lead_in) / cfg.V + 0.005;
    assert_int_equal(ri_api_run_config(rq, 0, wk, &cfg, &c, &pb), 0);
    assert_string_equal(json_string_value(json_object_get(c, "status")), "not_settled");
    json_t *w = json_object_get(c, "warnings");
    assert_int_equal(json_array_size(w), 1);
    print_message("warning: %s\n", json_string_value(json_array_get(w, 0)));
    assert_non_null(strstr(json_string_value(json_array_get(w, 0)), "had not settled"));
    assert_true(json_number_value(json_object_get(c, "peak_force_ratio")) > 1.0);
    json_decref(c);
    /* the documented cap: the same case settles, no warning */
    assert_int_equal(ri_api_run_case(rq, 0, wk, NULL, NULL, &c, &pb), 0);
    assert_string_equal(json_string_value(json_object_get(c, "status")), "ok");
    assert_null(json_object_get(c, "warnings"));
    json_decref(c);
    ri_api_worker_free(&wk);
    ri_request_free(&rq);
}

/* Fig. 7 request with one joint or vehicle field set to x. */
static void request_with(char *buf, size_t n, const char *group, const char *key, double x)
{
    const char *joint[] = {"gap_mm", "height_difference_mm", "dip_depth_mm", "dip_length_m"};
    double jv[] = {7, 1, 10, 0.5};
    const int angle = strcmp(key, "dip_angle_mrad") == 0;
    if (angle) { /* the angle replaces the depth; a short dip keeps 500 mrad within 30 mm */
        joint[2] = key;
        jv[3] = 0.05;
    }
    int k = snprintf(buf, n, "{\"joint\": {\"type\": \"dipped\"");
    for (int i = 0; i < 4; i++) {
        const int mine = strcmp(group, "joint") == 0 && strcmp(key, joint[i]) == 0;
        k += snprintf(buf + k, n - (size_t)k, ", \"%s\": %.17g", joint[i], mine ? x : jv[i]);
    }
    if (strcmp(group, "vehicle") == 0 && strcmp(key, "speed_kmh") != 0) {
        snprintf(buf + k, n - (size_t)k,
                 "}, \"vehicle\": {\"speed_kmh\": 80, \"%s\": %.17g}, \"output\": "
                 "{\"history\": false}}",
                 key, x);
    } else {
        snprintf(buf + k, n - (size_t)k,
                 "}, \"vehicle\": {\"speed_kmh\": %.17g}, \"output\": {\"history\": "
                 "false}}",
                 strcmp(key, "speed_kmh") == 0 ? x : 80.0);
    }
}

static int parses(const char *body, ri_api_problem *pb)
{
    ri_request *rq = NULL;
    const int rc = ri_api_parse(body, strlen(body), &rq, pb);
    ri_request_free(&rq);
    return rc == 0;
}

/* The case JSON of a body (history off), without the model. */
static char *cases_dump(const char *body)
{
    json_t *resp = predict_ok(body);
    char *s = json_dumps(json_object_get(resp, "cases"), JSON_COMPACT);
    json_decref(resp);
    assert_non_null(s);
    return s;
}

/* A dipped joint given by its total dip angle 2 alpha and length gives byte-identical cases
 * to the same joint given by the equivalent depth d = 2 alpha L / 4 (here 80 mrad over 0.5 m
 * = the 10 mm of Fig. 7, and a swept angle against a swept depth); the model echoes both
 * forms, each case its dip_angle_mrad. Errors: both forms, the angle on a flat joint, an
 * angle whose depth exceeds 30 mm (pointer at the angle, message quoting the depth). */
static void test_dip_angle_input(void **state)
{
    (void)state;
    const char *depth = "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, "
                        "\"height_difference_mm\": 1, \"dip_depth_mm\": 10, \"dip_length_m\": "
                        "0.5}, \"vehicle\": {\"speeds_kmh\": [80, 160]}, \"output\": "
                        "{\"history\": false}}";
    const char *angle =
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, "
        "\"height_difference_mm\": 1, \"dip_angle_mrad\": 80, \"dip_length_m\": "
        "0.5}, \"vehicle\": {\"speeds_kmh\": [80, 160]}, \"output\": "
        "{\"history\": false}}";
    char *a = cases_dump(depth), *b = cases_dump(angle);
    assert_string_equal(a, b);
    free(a);
    free(b);
    a = cases_dump(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": "
        "1, \"dip_length_m\": 0.5}, \"sweep\": {\"dip_depth_mm\": [5, 10]}, "
        "\"vehicle\": {\"speed_kmh\": 80}, \"output\": {\"history\": false}}");
    b = cases_dump(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": "
        "1, \"dip_length_m\": 0.5}, \"sweep\": {\"dip_angle_mrad\": [40, 80]}, "
        "\"vehicle\": {\"speed_kmh\": 80}, \"output\": {\"history\": false}}");
    /* identical apart from the swept parameter's name */
    json_t *ja = json_loads(a, 0, NULL), *jb = json_loads(b, 0, NULL);
    for (size_t k = 0; k < 2; k++) {
        json_t *ca = json_array_get(ja, k), *cb = json_array_get(jb, k);
        assert_true(json_number_value(json_object_get(cb, "dip_angle_mrad")) == 40.0 * (1 + k));
        json_object_del(ca, "parameters");
        json_object_del(cb, "parameters");
        assert_true(json_equal(ca, cb));
    }
    json_decref(ja);
    json_decref(jb);
    free(a);
    free(b);
    for (int k = 0; k < 2; k++) {
        ri_request *rq = expect_ok(k ? angle : depth);
        json_t *m = model_of(rq);
        const json_t *j = json_object_get(m, "joint");
        assert_true(json_number_value(json_object_get(j, "dip_depth_mm")) == 10.0);
        assert_true(json_number_value(json_object_get(j, "dip_angle_mrad")) == 80.0);
        json_decref(m);
        ri_request_free(&rq);
    }
    expect_error(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"dip_depth_mm\": 10, "
        "\"dip_angle_mrad\": 80, \"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}}",
        422, "/joint/dip_angle_mrad");
    expect_error("{\"joint\": {\"type\": \"flat\", \"gap_mm\": 7, \"dip_angle_mrad\": 80}, "
                 "\"vehicle\": {\"speed_kmh\": 80}}",
                 422, "/joint/dip_angle_mrad");
    ri_api_problem pb =
        expect_error("{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, "
                     "\"height_difference_mm\": 1, \"dip_angle_mrad\": 300, "
                     "\"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}}",
                     422, "/joint/dip_angle_mrad");
    assert_non_null(strstr(pb.detail, "37.5 mm"));
}

/* A receptance block equals its fit report: max |error_db| and where, rms, max |phase error|
 * from the arrays are the report's numbers (1e-9 relative, 10 significant digits written),
 * and error_db is 20 lg(|fit| / |full|) point by point. */
static void check_receptance_block(const json_t *r, const json_t *report)
{
    const json_t *f = json_object_get(r, "frequency_hz");
    const json_t *full = json_object_get(json_object_get(r, "full"), "magnitude_m_per_n");
    const json_t *fit = json_object_get(json_object_get(r, "fit"), "magnitude_m_per_n");
    const json_t *e = json_object_get(r, "error_db"),
                 *ph = json_object_get(r, "phase_error_deg");
    const size_t n = json_array_size(f);
    assert_true(n == 1000 && json_array_size(full) == n && json_array_size(e) == n);
    double mx = 0.0, at = 0.0, sum2 = 0.0, mph = 0.0;
    for (size_t i = 0; i < n; i++) {
        const double d = json_number_value(json_array_get(e, i));
        const double ratio = json_number_value(json_array_get(fit, i)) /
                             json_number_value(json_array_get(full, i));
        assert_true(fabs(d - 20.0 * log10(ratio)) < 1e-7);
        if (fabs(d) > mx) {
            mx = fabs(d);
            at = json_number_value(json_array_get(f, i));
        }
        sum2 += d * d;
        mph = fmax(mph, fabs(json_number_value(json_array_get(ph, i))));
    }
    const char *keys[] = {"max_error_db", "max_error_at_hz", "rms_error_db",
                          "max_phase_error_deg"};
    const double mine[] = {mx, at, sqrt(sum2 / (double)n), mph};
    for (int k = 0; k < 4; k++) {
        const double want = json_number_value(json_object_get(report, keys[k]));
        if (!(fabs(mine[k] - want) <= 1e-9 * fabs(want))) {
            fail_msg("%s: arrays give %.12g, report %.12g", keys[k], mine[k], want);
        }
        assert_true(json_number_value(json_object_get(r, keys[k])) == want);
    }
    assert_int_equal(
        json_array_size(json_object_get(json_object_get(r, "wheel"), "magnitude_m_per_n")), n);
}

/* output.receptance: the model's track carries the receptance of Fig. 6 equal to its fit
 * report, for a preset and for a custom (fitted) track; each GET /v1/presets track too; with
 * the analysis each case has C1, C1 C2 on its bands and the contact filter (Fig. 11). */
static void test_receptance_output(void **state)
{
    (void)state;
    const char *bodies[] = {
        "{" FIG7_JOINT VEH80 ", \"output\": {\"history\": false, \"receptance\": true}}",
        "{" FIG7_JOINT VEH80 ", \"track\": {\"pad\": {\"stiffness_n_per_m2\": 3e8}}, "
        "\"analysis\": {\"bands_hz\": [100, 5000]}, \"output\": {\"history\": false, "
        "\"receptance\": true}}"};
    for (int k = 0; k < 2; k++) {
        json_t *resp = predict_ok(bodies[k]);
        const json_t *t = json_object_get(json_object_get(resp, "model"), "track");
        check_receptance_block(json_object_get(t, "receptance"),
                               json_object_get(t, "receptance_fit"));
        const json_t *c = json_array_get(json_object_get(resp, "cases"), 0);
        const json_t *jc = json_object_get(c, "joint_corrections");
        if (k == 1) {
            const size_t nb = json_array_size(json_object_get(c, "bands_hz"));
            assert_int_equal(json_array_size(json_object_get(jc, "c1_db")), nb);
            assert_int_equal(json_array_size(json_object_get(jc, "c1c2_db")), nb);
            const json_t *cf = json_object_get(c, "contact_filter_db");
            assert_string_equal(
                json_string_value(json_object_get(cf, "column")),
                ri_cnossos_column_name(RI_CNOSSOS_G2, RI_CNOSSOS_A3_100KN_920MM));
            assert_int_equal(json_array_size(json_object_get(cf, "level_db")), RI_WAVEBANDS_N);
        } else {
            assert_null(jc);
        }
        json_decref(resp);
    }
    json_t *p = ri_api_presets();
    size_t i;
    json_t *v;
    json_array_foreach(json_object_get(p, "tracks"), i, v)
    {
        ri_rational h;
        assert_int_equal(ri_api_preset_fit((int)i, &h), RI_OK);
        ri_track_params tp;
        ri_track_params_table1(&tp);
        ri_fit_report rep;
        assert_int_equal(ri_rational_compare(&h, &tp, 50.0, 5000.0, &rep, NULL), RI_OK);
        json_t *r = json_object_get(v, "receptance");
        check_receptance_block(r, r);
        assert_true(fabs(json_number_value(json_object_get(r, "max_error_db")) -
                         rep.max_err_db) < 1e-8 * rep.max_err_db);
    }
    json_decref(p);
}

#define TRAIN_BODY(TRAIN)                                                                      \
    "{" FIG7_JOINT VEH80 ", \"train\": " TRAIN ", \"output\": {\"history\": false}}"

/* train -> pass_by: the levels with the joint are above those without; the band tables are
 * the per-wheel spectra relabelled (impact per wheel = sound_power_db.total; per vehicle +
 * 10 lg(2 x axles); per metre - 10 lg(vehicle length)); an octave is the energy sum of its
 * three thirds; the model echoes the axle positions (spacing: centred). Errors name the
 * field. */
static void test_train_pass_by(void **state)
{
    (void)state;
    json_t *c = predict_case(TRAIN_BODY("{\"vehicles\": 8, \"axles_per_vehicle\": 4, "
                                        "\"length_m\": 26.4, \"axle_spacing_m\": 2.5}"));
    const json_t *pb = json_object_get(c, "pass_by");
    assert_non_null(pb);
    const double laeq = json_number_value(json_object_get(pb, "laeq_tp_dba"));
    const double laeq0 = json_number_value(json_object_get(pb, "laeq_tp_dba_without_joint"));
    const double lmax = json_number_value(json_object_get(pb, "lafmax_dba"));
    const double lmax0 = json_number_value(json_object_get(pb, "lafmax_dba_without_joint"));
    assert_true(laeq > laeq0 && lmax > lmax0 && lmax0 >= laeq0 - 0.5);
    assert_true(fabs(json_number_value(json_object_get(pb, "pass_by_time_s")) -
                     8 * 26.4 / (80 / 3.6)) < 1e-9);
    const json_t *sp = json_object_get(pb, "sound_power");
    const json_t *tot = json_object_get(json_object_get(c, "sound_power_db"), "total");
    const json_t *w =
        json_object_get(json_object_get(sp, "impact_per_wheel_db"), "third_octave");
    const json_t *veh =
        json_object_get(json_object_get(sp, "impact_per_vehicle_db"), "third_octave");
    const json_t *m =
        json_object_get(json_object_get(sp, "impact_per_metre_db"), "third_octave");
    const json_t *oct = json_object_get(json_object_get(sp, "impact_per_wheel_db"), "octave");
    assert_int_equal(json_array_size(w), 22);
    assert_int_equal(json_array_size(oct), 8);
    const double spread = 10.0 * log10(0.125 * 80 / 3.6 / 18.0); /* T V / spacing */
    for (size_t i = 0; i < 22; i++) {
        const double Lw = json_number_value(json_array_get(w, i));
        assert_true(fabs(Lw - json_number_value(json_array_get(tot, i + 1))) < 1e-8);
        assert_true(fabs(json_number_value(json_array_get(veh, i)) - Lw - 10 * log10(8)) <
                    1e-8);
        assert_true(fabs(json_number_value(json_array_get(m, i)) - Lw - 10 * log10(8) - spread +
                         10 * log10(26.4)) < 1e-7);
    }
    for (size_t k = 0; k < 8; k++) {
        double e = 0.0;
        for (size_t j = 0; j < 3; j++) {
            e += pow(10.0, json_number_value(json_array_get(tot, 3 * k + j)) / 10.0);
        }
        assert_true(fabs(json_number_value(json_array_get(oct, k)) - 10 * log10(e)) < 1e-7);
    }
    json_decref(c);
    ri_request *rq = expect_ok(TRAIN_BODY("{\"vehicles\": 2, \"axles_per_vehicle\": 2, "
                                          "\"length_m\": 20, \"axle_spacing_m\": 14}"));
    json_t *model = model_of(rq);
    const json_t *x = json_object_get(json_object_get(model, "train"), "axle_positions_m");
    assert_true(json_number_value(json_array_get(x, 0)) == 3.0 &&
                json_number_value(json_array_get(x, 1)) == 17.0);
    json_decref(model);
    ri_request_free(&rq);
    expect_error(TRAIN_BODY("{\"axles_per_vehicle\": 4, \"length_m\": 26.4, "
                            "\"axle_spacing_m\": 2.5}"),
                 422, "/train/vehicles");
    expect_error(TRAIN_BODY("{\"vehicles\": 2.5, \"axles_per_vehicle\": 4, \"length_m\": 26.4, "
                            "\"axle_spacing_m\": 2.5}"),
                 422, "/train/vehicles");
    expect_error(TRAIN_BODY("{\"vehicles\": 2, \"axles_per_vehicle\": 4, \"length_m\": 26.4, "
                            "\"axle_spacing_m\": 2.5, \"axle_positions_m\": [1, 2, 3, 4]}"),
                 422, "/train/axle_positions_m");
    expect_error(TRAIN_BODY("{\"vehicles\": 2, \"axles_per_vehicle\": 4, \"length_m\": 26.4, "
                            "\"axle_spacing_m\": 9}"),
                 422, "/train/axle_spacing_m");
    expect_error(TRAIN_BODY("{\"vehicles\": 2, \"axles_per_vehicle\": 2, \"length_m\": 26.4, "
                            "\"axle_positions_m\": [1, 30]}"),
                 422, "/train/axle_positions_m/1");
    expect_error(TRAIN_BODY("{\"vehicles\": 2, \"axles_per_vehicle\": 2, \"length_m\": 26.4, "
                            "\"axle_positions_m\": [1, 3], \"colour\": 1}"),
                 422, "/train/colour");
}

/* GET /v1/presets offers exactly what the parser accepts: every listed choice parses, and
 * every listed range is the parser's (its ends accepted, just outside rejected). */
static void test_presets_match_parser(void **state)
{
    (void)state;
    json_t *p = ri_api_presets();
    assert_non_null(p);
    char body[2048];
    ri_api_problem pb;
    size_t i;
    json_t *v;
    json_array_foreach(json_object_get(p, "tracks"), i, v)
    {
        snprintf(body, sizeof body, "{" FIG7_JOINT VEH80 ", \"track\": {\"preset\": \"%s\"}}",
                 json_string_value(json_object_get(v, "id")));
        assert_true(parses(body, &pb));
    }
    const char *lists[][2] = {{"track_types", "track_type"},
                              {"wheel_roughness", "wheel_roughness"},
                              {"rail_roughness", "rail_roughness"}};
    json_t *rad = json_object_get(p, "radiation");
    for (size_t l = 0; l < 3; l++) {
        json_array_foreach(json_object_get(rad, lists[l][0]), i, v)
        {
            snprintf(body, sizeof body,
                     "{" FIG7_JOINT VEH80 ", \"radiation\": {\"%s\": \"%s\"}}", lists[l][1],
                     json_string_value(v));
            if (!parses(body, &pb)) {
                fail_msg("%s = %s: %s", lists[l][1], json_string_value(v), pb.detail);
            }
        }
    }
    json_array_foreach(json_object_get(rad, "models"), i, v)
    {
        snprintf(body, sizeof body,
                 "{" FIG7_JOINT VEH80 ", \"radiation\": {\"model\": \"%s\"}}",
                 json_string_value(json_object_get(v, "name")));
        assert_true(parses(body, &pb));
    }
    const char *ptr;
    json_object_foreach(json_object_get(json_object_get(p, "limits"), "fields"), ptr, v)
    {
        char group[16], key[64];
        assert_int_equal(sscanf(ptr, "/%15[^/]/%63s", group, key), 2);
        const double lo = json_number_value(json_object_get(v, "min"));
        const double hi = json_number_value(json_object_get(v, "max"));
        const double eps = 1e-6 * (hi - lo);
        request_with(body, sizeof body, group, key, hi);
        if (!parses(body, &pb)) {
            fail_msg("%s at its max %g: %s", ptr, hi, pb.detail);
        }
        request_with(body, sizeof body, group, key, hi + eps);
        assert_false(parses(body, &pb));
        assert_string_equal(pb.pointer, ptr);
        request_with(body, sizeof body, group, key, lo);
        if (json_is_true(json_object_get(v, "min_exclusive"))) {
            assert_false(parses(body, &pb));
            assert_string_equal(pb.pointer, ptr);
        } else if (!parses(body, &pb)) {
            fail_msg("%s at its min %g: %s", ptr, lo, pb.detail);
        }
        request_with(body, sizeof body, group, key, lo - eps);
        assert_false(parses(body, &pb));
        assert_string_equal(pb.pointer, ptr);
    }
    json_decref(p);
}

/* Cases run concurrently on separate workers give the same bytes as one after the other:
 * the parsed request (track fit, trajectories, radiation models) is shared read-only. */
#define N_THREADS 3
typedef struct par_job {
    const ri_request *rq;
    size_t first;
    char *out[8];
    int rc;
} par_job;

static void *run_every_third(void *arg)
{
    par_job *j = arg;
    ri_api_worker *wk = ri_api_worker_new();
    j->rc = wk ? 0 : -1;
    for (size_t i = j->first; wk && i < ri_request_case_count(j->rq); i += N_THREADS) {
        json_t *c = NULL;
        ri_api_problem pb;
        j->rc |= ri_api_run_case(j->rq, i, wk, NULL, NULL, &c, &pb);
        j->out[i] = c ? ri_api_dumps(c) : NULL;
        json_decref(c);
    }
    ri_api_worker_free(&wk);
    return NULL;
}

static void test_concurrent_cases(void **state)
{
    (void)state;
    ri_request *rq = expect_ok(
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"dip_depth_mm\": 5, "
        "\"dip_length_m\": 0.5}, \"vehicle\": {\"speeds_kmh\": [60, 120]}, \"sweep\": "
        "{\"height_difference_mm\": [0, 1, 2]}, \"analysis\": {}, \"output\": {\"history\": "
        "false}}");
    const size_t n = ri_request_case_count(rq);
    assert_int_equal(n, 6);
    par_job seq = {.rq = rq, .first = 0};
    ri_api_worker *wk = ri_api_worker_new();
    for (size_t i = 0; i < n; i++) {
        json_t *c = NULL;
        ri_api_problem pb;
        assert_int_equal(ri_api_run_case(rq, i, wk, NULL, NULL, &c, &pb), 0);
        seq.out[i] = ri_api_dumps(c);
        json_decref(c);
    }
    ri_api_worker_free(&wk);
    par_job jobs[N_THREADS];
    pthread_t th[N_THREADS];
    for (size_t t = 0; t < N_THREADS; t++) {
        jobs[t] = (par_job){.rq = rq, .first = t};
        assert_int_equal(pthread_create(&th[t], NULL, run_every_third, &jobs[t]), 0);
    }
    for (size_t t = 0; t < N_THREADS; t++) {
        pthread_join(th[t], NULL);
        assert_int_equal(jobs[t].rc, 0);
    }
    for (size_t i = 0; i < n; i++) {
        char *par = jobs[i % N_THREADS].out[i];
        assert_non_null(par);
        assert_string_equal(par, seq.out[i]);
        free(par);
        free(seq.out[i]);
    }
    ri_request_free(&rq);
}

/* Any corruption of a valid request (a byte deleted or replaced) either still parses or
 * gives a 400/422 problem with a detail and a well-formed pointer; never a crash. */
static void test_corrupted_requests(void **state)
{
    (void)state;
    const char *good = "{" FIG7_JOINT ", \"vehicle\": {\"speeds_kmh\": [40, 80], "
                       "\"static_load_kn\": 90}, \"output\": {\"history\": false, "
                       "\"sample_rate_hz\": 20000}, \"track\": {\"pad\": {\"loss_factor\": "
                       "0.3}}}";
    const size_t n = strlen(good);
    const char repl[] = {'\0', '9', '}', '"', '-', 'e'};
    char buf[512];
    size_t ok = 0, bad = 0;
    assert_true(n < sizeof buf);
    for (size_t r = 0; r < sizeof repl; r++) {
        for (size_t k = 0; k < n; k++) {
            size_t len = n;
            memcpy(buf, good, n);
            if (repl[r] == '\0') {
                memmove(buf + k, buf + k + 1, n - k - 1); /* delete byte k */
                len--;
            } else {
                buf[k] = repl[r];
            }
            ri_request *rq = NULL;
            ri_api_problem pb;
            memset(&pb, 0, sizeof pb);
            if (ri_api_parse(buf, len, &rq, &pb) == 0) {
                assert_non_null(rq);
                ok++;
            } else {
                assert_null(rq);
                assert_true(pb.status == 400 || pb.status == 422);
                assert_true(pb.detail[0] != '\0');
                assert_true(pb.pointer[0] == '\0' || pb.pointer[0] == '/');
                assert_true(pb.status != 400 || pb.line >= 1);
                bad++;
            }
            ri_request_free(&rq);
        }
    }
    print_message("%zu corrupted requests parsed, %zu rejected\n", ok, bad);
    assert_true(bad > ok); /* most corruptions must be caught */
}

static int stop_now(void *ctx)
{
    (void)ctx;
    return 1;
}

static void test_run_case_cancel_and_reuse(void **state)
{
    (void)state;
    ri_request *rq = expect_ok("{" FIG7_JOINT ", \"vehicle\": {\"speed_kmh\": 80}, "
                               "\"output\": {\"history\": false}}");
    ri_api_worker *wk = ri_api_worker_new();
    assert_non_null(wk);
    json_t *c = NULL;
    ri_api_problem pb;
    assert_int_equal(ri_api_run_case(rq, 0, wk, stop_now, NULL, &c, &pb), -1);
    assert_null(c);
    assert_int_equal(pb.status, 503);
    /* the same worker computes the case afterwards; out-of-range index is refused */
    assert_int_equal(ri_api_run_case(rq, 0, wk, NULL, NULL, &c, &pb), 0);
    assert_non_null(c);
    assert_true(json_number_value(json_object_get(c, "peak_force_ratio")) > 1.0);
    json_decref(c);
    assert_int_equal(ri_api_run_case(rq, 1, wk, NULL, NULL, &c, &pb), -1);
    ri_api_worker_free(&wk);
    assert_null(wk);
    ri_request_free(&rq);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_missing_speed),
        cmocka_unit_test(test_negative_and_large_speed),
        cmocka_unit_test(test_malformed_json),
        cmocka_unit_test(test_problem_text_is_valid_utf8),
        cmocka_unit_test(test_joint_errors),
        cmocka_unit_test(test_profile_errors),
        cmocka_unit_test(test_unknown_fields_and_types),
        cmocka_unit_test(test_ranges),
        cmocka_unit_test(test_sweep_errors),
        cmocka_unit_test(test_defaults_filled),
        cmocka_unit_test(test_units_at_the_edge),
        cmocka_unit_test(test_sweep_grid_order),
        cmocka_unit_test(test_track_sources),
        cmocka_unit_test(test_problem_json),
        cmocka_unit_test(test_nonfinite_never_dropped),
        cmocka_unit_test(test_acoustic_validation),
        cmocka_unit_test(test_acoustic_defaults_and_sharing),
        cmocka_unit_test(test_history_decimated_from_analysis_rate),
        cmocka_unit_test(test_history_resampled_rate),
        cmocka_unit_test(test_not_settled_reported),
        cmocka_unit_test(test_dip_angle_input),
        cmocka_unit_test(test_receptance_output),
        cmocka_unit_test(test_train_pass_by),
        cmocka_unit_test(test_presets_match_parser),
        cmocka_unit_test(test_concurrent_cases),
        cmocka_unit_test(test_corrupted_requests),
        cmocka_unit_test(test_run_case_cancel_and_reuse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
