/* test_http_csv.c — the CSV tables of a result with `analysis` (docs/server.md, "CSV"):
 * their names (X-Tables), their header rows, their row counts, and cells equal to the JSON
 * answer of the same request. The band quantities are one table "bands" with the band
 * centre in every row (also the sound power per component), the A-weighted totals are the
 * table "sound_power_dba", one row per case; no table is named "case". A pass-by's sound power
 * (two axes: 1/3-octave and octave bands) is one table per axis, its bands as rows. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <curl/curl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "http_harness.h"
#include "http_requests.h"

#define REQ                                                                                    \
    "{" HT_JOINT ",\"vehicle\":{\"speeds_kmh\":[80,160]},\"analysis\":{\"window_s\":0.125,"    \
    "\"bands_hz\":[50,10000],\"joint_spacing_m\":18},\"output\":{\"history\":false}}"
#define N_CASES 2
/* one case with a train: pass_by.sound_power has two axes (22 third-octave, 8 octave bands) */
#define REQ_TRAIN                                                                              \
    "{" HT_JOINT ",\"vehicle\":{\"speed_kmh\":80},\"train\":{\"vehicles\":2,"                  \
    "\"axles_per_vehicle\":4,\"length_m\":26.4,\"axle_spacing_m\":2.5},"                       \
    "\"output\":{\"history\":false}}"

static ht_daemon D;

static int setup(void **state)
{
    (void)state;
    const char *args[] = {"--workers", "2", NULL};
    return ht_start(&D, args);
}

static int teardown(void **state)
{
    (void)state;
    return ht_stop(&D, SIGTERM, 30) == 0 ? 0 : -1;
}

/* POST /v1/predict?table=<table> asking for CSV; the body and X-Tables. */
static void post_csv_of(const char *req, const char *table, ht_resp *r, char *tables, size_t n)
{
    const char *h[] = {"Content-Type: application/json", "Accept: text/csv", NULL};
    char path[128];
    snprintf(path, sizeof path, "/v1/predict?table=%s", table);
    assert_int_equal(ht_request(&D, "POST", path, h, req, strlen(req), 0, r), 0);
    assert_int_equal(r->status, 200);
    assert_int_equal(ht_header(r, "X-Tables", tables, n), 0);
}

static void post_csv(const char *table, ht_resp *r, char *tables, size_t n)
{
    post_csv_of(REQ, table, r, tables, n);
}

/* name is an element of the comma-separated list. */
static int listed(const char *list, const char *name)
{
    size_t n = strlen(name);
    for (const char *p = list; p; p = strchr(p, ',') ? strchr(p, ',') + 1 : NULL) {
        if (strncmp(p, name, n) == 0 && (p[n] == ',' || p[n] == '\0')) {
            return 1;
        }
    }
    return 0;
}

static size_t count_lines(const char *s)
{
    size_t n = 0;
    for (; *s; s++) {
        n += *s == '\n';
    }
    return n;
}

/* Field col (0-based) of line row (0 = header) of csv, into out. */
static void cell(const char *csv, size_t row, size_t col, char *out, size_t n)
{
    const char *p = csv;
    for (size_t i = 0; i < row && p; i++) {
        p = strchr(p, '\n');
        p = p ? p + 1 : NULL;
    }
    for (size_t i = 0; i < col && p; i++) {
        p = strpbrk(p, ",\n");
        p = p && *p == ',' ? p + 1 : NULL;
    }
    if (!p) {
        fail_msg("the CSV has no row %zu column %zu", row, col);
        return;
    }
    size_t len = strcspn(p, ",\n");
    assert_true(len < n);
    memcpy(out, p, len);
    out[len] = '\0';
}

/* The cell equals the JSON number (the CSV prints %.10g, as the JSON does). */
static void assert_cell_is(const char *csv, size_t row, size_t col, const json_t *num)
{
    char got[64], want[64];
    cell(csv, row, col, got, sizeof got);
    assert_true(json_is_number(num));
    snprintf(want, sizeof want, "%.10g", json_number_value(num));
    if (strcmp(got, want) != 0) {
        fail_msg("row %zu column %zu: %s, JSON has %s", row, col, got, want);
    }
}

/* The JSON answer of POST /v1/predict for req (caller owns it). */
static json_t *predict_doc(const char *req)
{
    ht_resp r;
    assert_int_equal(ht_post_json(&D, "/v1/predict", req, &r), 0);
    assert_int_equal(r.status, 200);
    json_t *doc = ht_json(&r);
    ht_resp_free(&r);
    assert_non_null(doc);
    return doc;
}

static void t_tables(void **state)
{
    (void)state;
    ht_resp r;
    char tables[512];
    json_t *doc = predict_doc(REQ);
    const json_t *c1 = json_array_get(json_object_get(doc, "cases"), 1);
    const json_t *bands = json_object_get(c1, "bands_hz");
    size_t nb = json_array_size(bands);
    assert_true(nb > 10);

    post_csv("bands", &r, tables, sizeof tables);
    const char *named[] = {"scalars", "bands",           "parameters",
                           "solver",  "sound_power_dba", "cnossos_impact_roughness_db"};
    for (size_t i = 0; i < sizeof named / sizeof named[0]; i++) {
        assert_true(listed(tables, named[i]));
    }
    assert_false(listed(tables, "case"));
    assert_false(listed(tables, "sound_power_db"));
    const char *head = "case,bands_hz,force_level_db,equivalent_roughness_db,"
                       "sound_power_db.wheel,sound_power_db.track,sound_power_db.total\n";
    assert_int_equal(strncmp(r.body, head, strlen(head)), 0);
    assert_int_equal(count_lines(r.body), 1 + N_CASES * nb);
    /* case 1, band 3: the band centre and the total sound power of the JSON */
    size_t row = 1 + nb + 3;
    assert_cell_is(r.body, row, 1, json_array_get(bands, 3));
    assert_cell_is(
        r.body, row, 6,
        json_array_get(json_object_get(json_object_get(c1, "sound_power_db"), "total"), 3));
    ht_resp_free(&r);

    post_csv("sound_power_dba", &r, tables, sizeof tables);
    assert_int_equal(strncmp(r.body, "case,wheel,track,total\n", 23), 0);
    assert_int_equal(count_lines(r.body), 1 + N_CASES);
    assert_cell_is(r.body, 2, 3,
                   json_object_get(json_object_get(c1, "sound_power_dba"), "total"));
    ht_resp_free(&r);

    post_csv("cnossos_impact_roughness_db", &r, tables, sizeof tables);
    assert_int_equal(strncmp(r.body, "case,wavelength_mm,level_db\n", 28), 0);
    ht_resp_free(&r);

    const char *gone[] = {"case", "sound_power_db"};
    for (size_t i = 0; i < 2; i++) {
        const char *h[] = {"Content-Type: application/json", "Accept: text/csv", NULL};
        char path[128];
        snprintf(path, sizeof path, "/v1/predict?table=%s", gone[i]);
        assert_int_equal(ht_request(&D, "POST", path, h, REQ, strlen(REQ), 0, &r), 0);
        assert_int_equal(r.status, 404);
        ht_resp_free(&r);
    }
    json_decref(doc);
}

/* An object with axes X_hz of different lengths is one table per axis, each row a band of
 * that axis with the child objects' values for it (not zipped row by row across axes). */
static void t_axes(void **state)
{
    (void)state;
    ht_resp r;
    char tables[1024];
    json_t *doc = predict_doc(REQ_TRAIN);
    const json_t *sp = json_object_get(
        json_object_get(json_array_get(json_object_get(doc, "cases"), 0), "pass_by"),
        "sound_power");
    const char *axes[] = {"third_octave", "octave"};
    for (size_t a = 0; a < 2; a++) {
        char name[64], hz[32];
        snprintf(name, sizeof name, "pass_by.sound_power.%s", axes[a]);
        snprintf(hz, sizeof hz, "%s_hz", axes[a]);
        const json_t *f = json_object_get(sp, hz);
        size_t nb = json_array_size(f);
        assert_true(nb >= 8);
        post_csv_of(REQ_TRAIN, name, &r, tables, sizeof tables);
        assert_false(listed(tables, "pass_by.sound_power"));
        char head[128];
        snprintf(head, sizeof head, "case,%s,rolling_per_vehicle_db.%s,", hz, axes[a]);
        assert_int_equal(strncmp(r.body, head, strlen(head)), 0);
        assert_int_equal(count_lines(r.body), 1 + nb);
        /* the last band: its centre and the per-vehicle rolling level of the same band */
        assert_cell_is(r.body, nb, 1, json_array_get(f, nb - 1));
        const json_t *lv = json_array_get(
            json_object_get(json_object_get(sp, "rolling_per_vehicle_db"), axes[a]), nb - 1);
        if (json_is_number(lv)) {
            assert_cell_is(r.body, nb, 2, lv);
        }
        ht_resp_free(&r);
    }
    json_decref(doc);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {cmocka_unit_test(t_tables), cmocka_unit_test(t_axes)};
    int rc = cmocka_run_group_tests(tests, setup, teardown);
    curl_global_cleanup();
    return rc;
}
