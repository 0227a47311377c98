/* test_http_inventory.c — /v1/inventories seen from outside (issue 8): the smallest
 * inventory POSTed as JSON goes 202 -> poll -> done with its tables; a multipart upload of
 * the example network's CSV files gives byte-equal tables to its JSON form; pages of every
 * table in every format, concatenated, are the whole table (X-Total-Count, Link rel=next);
 * each kind of bad input is a 422 naming the file, row and field and queues nothing;
 * progress counts (cache hits of identical joints); DELETE cancels a running inventory;
 * 404 / 406 / 409 / 422 of the sub-resources; SIGTERM still drains with an inventory
 * running. Each test runs its own daemon. */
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
#include <time.h>
#include <unistd.h>

#include "../common/ri_inventory_line.h"
#include "../common/ri_inventory_smallest.h"
#include "http_harness.h"
#include "http_receiver.h"

#define INV "/v1/inventories"
#define EXAMPLE RI_EXAMPLES_DIR "/inventory"

static const char smallest[] = RI_INVENTORY_SMALLEST;

/* ---- helpers ---------------------------------------------------------------------------- */

static ht_resp get(const ht_daemon *d, const char *path, const char *accept)
{
    char h[128];
    snprintf(h, sizeof h, "Accept: %s", accept ? accept : "*/*");
    const char *hdrs[] = {h, NULL};
    ht_resp r;
    assert_int_equal(ht_request(d, "GET", path, hdrs, NULL, 0, 0, &r), 0);
    return r;
}

static json_t *get_json(const ht_daemon *d, const char *path, long want)
{
    ht_resp r = get(d, path, "application/json");
    assert_int_equal(r.status, want);
    json_t *j = ht_json(&r);
    ht_resp_free(&r);
    assert_non_null(j);
    return j;
}

/* The id of a 202 answer, checking its Location; NULL (and the answer in *out) otherwise. */
static char *accepted_id(ht_resp *r)
{
    if (r->status != 202) {
        return NULL;
    }
    json_t *j = ht_json(r);
    const char *id = json_string_value(json_object_get(j, "id"));
    char loc[128], want[128];
    assert_non_null(id);
    snprintf(want, sizeof want, INV "/%s", id);
    assert_int_equal(ht_header(r, "Location", loc, sizeof loc), 0);
    assert_string_equal(loc, want);
    char *out = strdup(id);
    json_decref(j);
    return out;
}

static char *post_json_id(const ht_daemon *d, const char *body)
{
    ht_resp r;
    assert_int_equal(ht_post_json(d, INV, body, &r), 0);
    char *id = accepted_id(&r);
    if (!id) {
        fprintf(stderr, "POST %s: %ld %s\n", INV, r.status, r.body);
    }
    ht_resp_free(&r);
    assert_non_null(id);
    return id;
}

/* A multipart/form-data body of n parts: names[k], filenames[k] (NULL: a plain field),
 * data[k]. */
static char *multipart(size_t n, const char *const *names, const char *const *filenames,
                       const char *const *data, size_t *len)
{
    size_t cap = 4096;
    for (size_t k = 0; k < n; k++) {
        cap += strlen(data[k]) + 512;
    }
    char *b = malloc(cap);
    size_t at = 0;
    for (size_t k = 0; k < n; k++) {
        at += (size_t)snprintf(b + at, cap - at,
                               "--RIBOUNDARY7x\r\nContent-Disposition: form-data; name=\"%s\"",
                               names[k]);
        if (filenames[k]) {
            at += (size_t)snprintf(b + at, cap - at,
                                   "; filename=\"%s\"\r\nContent-Type: text/csv", filenames[k]);
        }
        at += (size_t)snprintf(b + at, cap - at, "\r\n\r\n%s\r\n", data[k]);
    }
    at += (size_t)snprintf(b + at, cap - at, "--RIBOUNDARY7x--\r\n");
    *len = at;
    return b;
}

static ht_resp post_multipart(const ht_daemon *d, size_t n, const char *const *names,
                              const char *const *filenames, const char *const *data)
{
    size_t len;
    char *body = multipart(n, names, filenames, data, &len);
    const char *h[] = {"Content-Type: multipart/form-data; boundary=RIBOUNDARY7x", NULL};
    ht_resp r;
    assert_int_equal(ht_request(d, "POST", INV, h, body, len, 0, &r), 0);
    free(body);
    return r;
}

static char *example(const char *name)
{
    char path[512];
    snprintf(path, sizeof path, EXAMPLE "/%s", name);
    char *s = ht_read_file(path, NULL);
    assert_non_null(s);
    return s;
}

/* The example network uploaded as CSV files with its options. */
static char *post_example_multipart(const ht_daemon *d)
{
    char *j = example("joints.csv"), *s = example("sections.csv"), *t = example("traffic.csv");
    char *o = example("options.json");
    const char *names[] = {"joints", "sections", "traffic", "options"};
    const char *files[] = {"joints.csv", "sections.csv", "traffic.csv", NULL};
    const char *data[] = {j, s, t, o};
    ht_resp r = post_multipart(d, 4, names, files, data);
    char *id = accepted_id(&r);
    if (!id) {
        fprintf(stderr, "multipart POST: %ld %s\n", r.status, r.body);
    }
    assert_non_null(id);
    ht_resp_free(&r);
    free(j);
    free(s);
    free(t);
    free(o);
    return id;
}

static const char *status_of(const json_t *j)
{
    const char *s = json_string_value(json_object_get(j, "status"));
    return s ? s : "";
}

static long num_of(const json_t *j, const char *key)
{
    return (long)json_integer_value(json_object_get(j, key));
}

/* Polls GET ?wait_s=5 until the inventory is final; the final document. */
static json_t *wait_final(const ht_daemon *d, const char *id)
{
    char path[160];
    snprintf(path, sizeof path, INV "/%s?wait_s=5", id);
    for (int i = 0; i < 60; i++) {
        json_t *j = get_json(d, path, 200);
        const char *st = status_of(j);
        if (!strcmp(st, "done") || !strcmp(st, "failed") || !strcmp(st, "cancelled")) {
            return j;
        }
        json_decref(j);
    }
    fail_msg("inventory %s did not finish", id);
    return NULL;
}

static void wait_done(const ht_daemon *d, const char *id)
{
    json_t *j = wait_final(d, id);
    if (strcmp(status_of(j), "done") != 0) {
        char *s = json_dumps(j, 0);
        fail_msg("inventory not done: %s", s);
    }
    json_decref(j);
}

static ht_resp table(const ht_daemon *d, const char *id, const char *t, const char *query,
                     const char *accept)
{
    char path[256];
    snprintf(path, sizeof path, INV "/%s/%s%s%s", id, t, query ? "?" : "", query ? query : "");
    return get(d, path, accept);
}

static void assert_problem(const ht_resp *r, long status, const char *needle)
{
    char ct[128] = "";
    ht_header(r, "Content-Type", ct, sizeof ct);
    if (r->status != status || !strstr(ct, "application/problem+json") ||
        (needle && !strstr(r->body, needle))) {
        fail_msg("want %ld problem naming '%s', got %ld %s: %s", status, needle ? needle : "",
                 r->status, ct, r->body);
    }
}

/* ---- the smallest inventory ----------------------------------------------------------------
 */

static void t_smallest(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *id = post_json_id(&d, smallest);
    json_t *j = wait_final(&d, id);
    assert_string_equal(status_of(j), "done");
    assert_int_equal(num_of(j, "cases_total"), 1);
    assert_int_equal(num_of(j, "cases_done"), 1);
    assert_int_equal(num_of(j, "cases_computed"), 1);
    assert_int_equal(num_of(j, "cache_hits"), 0);
    assert_int_equal(num_of(j, "joints"), 1);
    assert_int_equal(num_of(j, "sections"), 1);
    const json_t *sum = json_object_get(j, "summary");
    assert_int_equal(json_integer_value(json_object_get(sum, "cases")), 1);
    const json_t *top = json_array_get(json_object_get(sum, "top"), 0);
    assert_string_equal(json_string_value(json_object_get(top, "joint_id")), "J1");
    char want[160];
    snprintf(want, sizeof want, INV "/%s/lw_railway", id);
    assert_string_equal(
        json_string_value(json_object_get(json_object_get(j, "links"), "lw_railway")), want);
    json_decref(j);

    ht_resp r = table(&d, id, "lw_railway", NULL, "text/csv");
    assert_int_equal(r.status, 200);
    assert_true(strncmp(r.body, "ID_SECTION,DIR_ID,LWD50,LWD63,", 30) == 0);
    assert_non_null(strstr(r.body, "\nS1,1,"));
    char total[32];
    assert_int_equal(ht_header(&r, "X-Total-Count", total, sizeof total), 0);
    assert_string_equal(total, "1");
    ht_resp_free(&r);
    r = table(&d, id, "lw_railway", NULL, "application/geo+json");
    assert_problem(&r, 404, "geometry"); /* no section has one */
    ht_resp_free(&r);
    r = table(&d, id, "joints", NULL, NULL); /* default: JSON */
    assert_int_equal(r.status, 200);
    json_t *rows = ht_json(&r);
    assert_int_equal(json_array_size(rows), 1);
    assert_string_equal(json_string_value(json_object_get(json_array_get(rows, 0), "joint_id")),
                        "J1");
    json_decref(rows);
    ht_resp_free(&r);

    /* one joint with the exact predict request of each case: POST /v1/predict with it
     * gives the joint's peak force */
    r = table(&d, id, "joints/J1", NULL, NULL);
    assert_int_equal(r.status, 200);
    json_t *jd = ht_json(&r);
    ht_resp_free(&r);
    const json_t *c0 = json_array_get(json_object_get(jd, "cases"), 0);
    assert_non_null(json_object_get(c0, "request"));
    char *rq = json_dumps(json_object_get(c0, "request"), JSON_COMPACT);
    double peak = json_number_value(
        json_object_get(json_array_get(json_object_get(jd, "trains"), 0), "peak_force_kn"));
    json_decref(jd);
    assert_int_equal(ht_post_json(&d, "/v1/predict", rq, &r), 0);
    free(rq);
    assert_int_equal(r.status, 200);
    json_t *pr = ht_json(&r);
    ht_resp_free(&r);
    double got = json_number_value(
        json_object_get(json_array_get(json_object_get(pr, "cases"), 0), "peak_force_kn"));
    json_decref(pr);
    assert_true(peak > 0 && got == peak);
    r = table(&d, id, "joints/J9", NULL, NULL);
    assert_problem(&r, 404, "J9");
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- multipart = JSON ---------------------------------------------------------------------
 */

static const char *const tables[] = {"joints", "sections", "lw_railway"};
static const char *const formats[] = {"csv", "json", "geojson"};

static void t_multipart_equals_json(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *inv = example("inventory.json");
    char *a = post_json_id(&d, inv), *b = post_example_multipart(&d);
    free(inv);
    wait_done(&d, a);
    wait_done(&d, b);
    for (size_t t = 0; t < 3; t++) {
        for (size_t f = 0; f < 3; f++) {
            char q[32];
            snprintf(q, sizeof q, "format=%s", formats[f]);
            ht_resp x = table(&d, a, tables[t], q, NULL), y = table(&d, b, tables[t], q, NULL);
            assert_int_equal(x.status, 200);
            assert_int_equal(y.status, 200);
            assert_true(x.len > 100);
            if (x.len != y.len || memcmp(x.body, y.body, x.len) != 0) {
                fail_msg("%s as %s differs between the JSON and the multipart upload",
                         tables[t], formats[f]);
            }
            ht_resp_free(&x);
            ht_resp_free(&y);
        }
    }
    /* the ranking options part applied: top_n 3 */
    char path[160];
    snprintf(path, sizeof path, INV "/%s", b);
    json_t *j = get_json(&d, path, 200);
    assert_int_equal(json_array_size(json_object_get(json_object_get(j, "summary"), "top")), 3);
    json_decref(j);
    free(a);
    free(b);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- pagination ---------------------------------------------------------------------------
 */

/* The rows of a page: CSV lines after the header (*header receives it), JSON array items
 * or GeoJSON features, appended to rows as text / JSON. */
static size_t page_rows(const ht_resp *r, const char *fmt, char **csv_rows, char *header,
                        json_t *rows)
{
    if (!strcmp(fmt, "csv")) {
        const char *nl = strchr(r->body, '\n');
        assert_non_null(nl);
        snprintf(header, 4096, "%.*s", (int)(nl - r->body), r->body);
        size_t old = *csv_rows ? strlen(*csv_rows) : 0, add = strlen(nl + 1);
        *csv_rows = realloc(*csv_rows, old + add + 1);
        memcpy(*csv_rows + old, nl + 1, add + 1);
        size_t n = 0;
        for (const char *p = nl + 1; *p; p++) {
            n += *p == '\n';
        }
        return n;
    }
    json_t *doc = ht_json(r);
    assert_non_null(doc);
    json_t *items = !strcmp(fmt, "geojson") ? json_object_get(doc, "features") : doc;
    assert_true(json_is_array(items));
    size_t n = json_array_size(items);
    json_array_extend(rows, items);
    json_decref(doc);
    return n;
}

static void check_pages(const ht_daemon *d, const char *id, const char *t, const char *fmt)
{
    char q[96], header_all[4096] = "", header_page[4096] = "";
    snprintf(q, sizeof q, "format=%s", fmt);
    ht_resp whole = table(d, id, t, q, NULL);
    assert_int_equal(whole.status, 200);
    char total[32];
    assert_int_equal(ht_header(&whole, "X-Total-Count", total, sizeof total), 0);
    const size_t n_total = strtoul(total, NULL, 10);
    assert_true(n_total >= 3);
    assert_int_not_equal(ht_header(&whole, "Link", q, sizeof q), 0); /* no next: all of it */
    char *all_csv = NULL, *pages_csv = NULL;
    json_t *all = json_array(), *pages = json_array();
    page_rows(&whole, fmt, &all_csv, header_all, all);
    ht_resp_free(&whole);

    char path[256];
    snprintf(path, sizeof path, INV "/%s/%s?offset=0&limit=2&format=%s", id, t, fmt);
    size_t n_pages = 0;
    for (;;) {
        ht_resp r = get(d, path, NULL);
        assert_int_equal(r.status, 200);
        page_rows(&r, fmt, &pages_csv, header_page, pages);
        if (!strcmp(fmt, "csv")) {
            assert_string_equal(header_page, header_all);
        }
        n_pages++;
        char link[256];
        int more = ht_header(&r, "Link", link, sizeof link) == 0;
        ht_resp_free(&r);
        if (!more) {
            break;
        }
        /* <path>; rel="next" */
        char *end = strstr(link, ">; rel=\"next\"");
        assert_true(link[0] == '<' && end);
        snprintf(path, sizeof path, "%.*s", (int)(end - link - 1), link + 1);
    }
    assert_int_equal(n_pages, (n_total + 1) / 2);
    if (!strcmp(fmt, "csv")) {
        assert_string_equal(pages_csv, all_csv);
    } else {
        assert_true(json_equal(all, pages));
        if (!strcmp(t, "joints")) {
            assert_int_equal(json_array_size(all), n_total);
        }
    }
    free(all_csv);
    free(pages_csv);
    json_decref(all);
    json_decref(pages);
}

static void t_pagination(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *inv = example("inventory.json");
    char *id = post_json_id(&d, inv);
    free(inv);
    wait_done(&d, id);
    for (size_t t = 0; t < 3; t++) {
        for (size_t f = 0; f < 3; f++) {
            check_pages(&d, id, tables[t], formats[f]);
        }
    }
    /* Accept chooses the format when ?format= is absent */
    ht_resp r = table(&d, id, "joints", NULL, "text/csv");
    char ct[96];
    assert_int_equal(ht_header(&r, "Content-Type", ct, sizeof ct), 0);
    assert_non_null(strstr(ct, "text/csv"));
    assert_true(strncmp(r.body, "rank,", 5) == 0);
    ht_resp_free(&r);
    r = table(&d, id, "joints", NULL, "application/geo+json");
    assert_int_equal(ht_header(&r, "Content-Type", ct, sizeof ct), 0);
    assert_string_equal(ct, "application/geo+json");
    assert_non_null(strstr(r.body, "\"FeatureCollection\""));
    ht_resp_free(&r);
    r = table(&d, id, "joints", "offset=100&limit=5", NULL); /* past the end: no rows */
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.body, "]"));
    json_t *none = ht_json(&r);
    assert_int_equal(json_array_size(none), 0);
    json_decref(none);
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- bad input ------------------------------------------------------------------------------
 */

typedef struct bad_json {
    const char *body, *needle;
} bad_json;

/* The smallest inventory with one substitution (from -> to). */
static char *smallest_with(const char *from, const char *to)
{
    const char *at = strstr(smallest, from);
    assert_non_null(at);
    size_t n = strlen(smallest) + strlen(to) + 1;
    char *s = malloc(n);
    snprintf(s, n, "%.*s%s%s", (int)(at - smallest), smallest, to, at + strlen(from));
    return s;
}

static void post_expect_422(const ht_daemon *d, const char *body, const char *needle)
{
    ht_resp r;
    assert_int_equal(ht_post_json(d, INV, body, &r), 0);
    assert_problem(&r, 422, needle);
    ht_resp_free(&r);
}

static void multipart_expect(const ht_daemon *d, const char *joints, const char *sections,
                             const char *traffic, long status, const char *needle)
{
    const char *names[] = {"joints", "sections", "traffic"};
    const char *files[] = {"joints.csv", "sections.csv", "traffic.csv"};
    const char *data[] = {joints, sections, traffic};
    ht_resp r = post_multipart(d, traffic ? 3 : 2, names, files, data);
    assert_problem(&r, status, needle);
    ht_resp_free(&r);
}

static void t_bad_input(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    static const struct {
        const char *from, *to, *needle;
    } subs[] = {
        {"\"section\": \"S1\"", "\"section\": \"S9\"", "/joints/0/section"},
        {"\"chainage_m\": 120", "\"chainage_m\": 1200", "/joints/0/chainage_m"},
        {"\"night\": 1", "\"night\": -1", "/sections/0/traffic/0/night"},
        {"\"train\": \"ic\"", "\"train\": \"freight\"", "/sections/0/traffic/0/train"},
        {"\"gap_mm\": 7", "\"gap_mm\": \"7\"", "/joints/0/joint/gap_mm"},
        {"\"joints\": [", "\"joints\": \"x\", \"j\": [", "inventory.json"},
        {"{\"trains\"", "{\"callback\": 3, \"trains\"", "/callback"},
    };
    for (size_t k = 0; k < sizeof subs / sizeof subs[0]; k++) {
        char *b = smallest_with(subs[k].from, subs[k].to);
        post_expect_422(&d, b, subs[k].needle);
        free(b);
    }
    /* a duplicate joint id */
    char *dup = smallest_with(
        "0.5}}]}", "0.5}}, {\"id\": \"J1\", \"section\": \"S1\", \"chainage_m\": 300,"
                   " \"joint\": {\"type\": \"flat\", \"gap_mm\": 7, "
                   "\"height_difference_mm\": 1}}]}");
    post_expect_422(&d, dup, "/joints/1/id");
    free(dup);
    ht_resp r; /* not JSON: 400, as for predictions */
    assert_int_equal(ht_post_json(&d, INV, "{\"trains\": ", &r), 0);
    assert_problem(&r, 400, "inventory.json");
    ht_resp_free(&r);

    /* CSV files: file, row and column named */
    char *j = example("joints.csv"), *s = example("sections.csv"), *t = example("traffic.csv");
    const char *row3 = strstr(j, "J2,S1,400,400,0,dipped,7,1,");
    assert_non_null(row3);
    size_t nb = strlen(j) + 8;
    char *bad = malloc(nb); /* gap_mm of row 3 written "7,5" */
    snprintf(bad, nb, "%.*sJ2,S1,400,400,0,dipped,\"7,5\",%s", (int)(row3 - j), j,
             row3 + strlen("J2,S1,400,400,0,dipped,7,"));
    multipart_expect(&d, bad, s, t, 422, "joints.csv row 3, column gap_mm");
    free(bad);
    multipart_expect(&d,
                     "id,section,chainage_m,type,gap_mm,height_difference_mm\n"
                     "J1,S7,10,flat,7,1\n",
                     s, t, 422, "joints.csv row 2, column section");
    multipart_expect(&d,
                     "id,section,chainage_m,type,gap_mm,height_difference_mm\n"
                     "J1,S1,10,flat,\"7,5\",1\n",
                     s, t, 422, "decimal comma");
    multipart_expect(&d, "", s, t, 422, "joints.csv");
    multipart_expect(
        &d, j, s,
        "section,train,day,evening,night,vehicles,axles_per_vehicle,static_load_kn,"
        "unsprung_mass_kg,wheel_radius_m\nS1,ic,4,2,1,8,4,75,600,0.46\n"
        "S8,ic,1,1,1,8,4,75,600,0.46\n",
        422, "traffic.csv row 3, column section");
    /* the upload itself */
    const char *names[] = {"joints", "sectionz"};
    const char *files[] = {"joints.csv", "sections.csv"};
    const char *data[] = {j, s};
    r = post_multipart(&d, 2, names, files, data);
    assert_problem(&r, 422, "sectionz");
    ht_resp_free(&r);
    r = post_multipart(&d, 1, names, files, data);
    assert_problem(&r, 422, "part \\\"sections\\\" (a file");
    ht_resp_free(&r);
    const char *onames[] = {"joints", "sections", "traffic", "options"};
    const char *ofiles[] = {"joints.csv", "sections.csv", "traffic.csv", "options.json"};
    const char *odata[] = {j, s, t, "{\"ranking\": "};
    r = post_multipart(&d, 4, onames, ofiles, odata);
    assert_problem(&r, 422, "options.json");
    ht_resp_free(&r);
    free(j);
    free(s);
    free(t);
    const char *h[] = {"Content-Type: text/plain", NULL};
    assert_int_equal(ht_request(&d, "POST", INV, h, "x", 1, 0, &r), 0);
    assert_problem(&r, 415, "multipart/form-data");
    ht_resp_free(&r);

    /* nothing was queued or kept */
    r = get(&d, "/metrics", NULL);
    assert_non_null(strstr(r.body, "railimpactd_inventories{state=\"retained\"} 0\n"));
    assert_non_null(
        strstr(r.body, "railimpactd_inventories_finished_total{outcome=\"done\"} 0\n"));
    ht_resp_free(&r);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- progress, cache hits, DELETE -----------------------------------------------------------
 */

/* n joints on one section (ri_inventory_line.h: identical when same, else each with its own
 * dip depth); head (may be NULL) is added as members, e.g. a callback. slow: every case made
 * slow by the request (walking pace, rtol 1e-10), so that a test can stop it mid-run on any
 * machine. */
static char *network_ex(int n, int same, int slow, const char *head)
{
    char extra[512];
    snprintf(extra, sizeof extra, "%s%s", head ? head : "",
             slow ? "\"solver\": {\"rtol\": 1e-10}, " : "");
    return ri_inventory_line(n, same, slow ? 5 : 100, extra);
}

static char *network(int n, int same)
{
    return network_ex(n, same, 0, NULL);
}

/* Polls GET path (10 per second, at most 60 s) until cases_done >= n; that document. */
static json_t *wait_cases_done(const ht_daemon *d, const char *path, long n)
{
    for (int i = 0; i < 600; i++) {
        json_t *j = get_json(d, path, 200);
        if (num_of(j, "cases_done") >= n) {
            return j;
        }
        json_decref(j);
        struct timespec ts = {0, 100L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    fail_msg("%s: fewer than %ld cases done after 60 s", path, n);
    return NULL;
}

static void t_progress_counts(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *body = network(24, 1);
    char *id = post_json_id(&d, body);
    free(body);
    json_t *j = wait_final(&d, id);
    assert_string_equal(status_of(j), "done");
    assert_int_equal(num_of(j, "cases_total"), 24);
    assert_int_equal(num_of(j, "cases_done"), 24);
    /* 24 identical joints: computed once (or by each worker racing for the first one) */
    long computed = num_of(j, "cases_computed"), hits = num_of(j, "cache_hits");
    assert_true(computed == 1);
    assert_int_equal(hits, 23);
    json_decref(j);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

static void t_cancel_running(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *body = network(400, 0);
    char *id = post_json_id(&d, body);
    free(body);
    char path[160], tpath[200];
    snprintf(path, sizeof path, INV "/%s", id);
    snprintf(tpath, sizeof tpath, INV "/%s/joints", id);
    /* progress: wait until some cases are done, the counts grow and stay consistent */
    json_t *j = wait_cases_done(&d, path, 2);
    assert_string_equal(status_of(j), "running");
    assert_int_equal(num_of(j, "cases_total"), 400);
    assert_true(num_of(j, "cases_done") < 400);
    assert_int_equal(num_of(j, "cases_computed") + num_of(j, "cache_hits"),
                     num_of(j, "cases_done"));
    json_decref(j);
    ht_resp r = get(&d, tpath, NULL); /* not done: 409 */
    assert_problem(&r, 409, "running");
    ht_resp_free(&r);
    snprintf(tpath, sizeof tpath, INV "/%s/joints/J1", id);
    r = get(&d, tpath, NULL);
    assert_problem(&r, 409, "running");
    ht_resp_free(&r);
    snprintf(tpath, sizeof tpath, INV "/%s/joints", id);

    double t0 = ht_now();
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 202);
    j = ht_json(&r);
    assert_true(json_is_true(json_object_get(j, "cancel_requested")));
    json_decref(j);
    ht_resp_free(&r);
    j = wait_final(&d, id);
    assert_true(ht_now() - t0 < 20.0); /* stopped, not run to its end */
    assert_string_equal(status_of(j), "cancelled");
    assert_int_equal(json_integer_value(json_object_get(json_object_get(j, "error"), "status")),
                     409);
    assert_true(num_of(j, "cases_done") < 400);
    json_decref(j);
    r = get(&d, tpath, NULL);
    assert_problem(&r, 409, "cancelled");
    ht_resp_free(&r);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200); /* already cancelled */
    ht_resp_free(&r);

    /* a done inventory cannot be cancelled */
    char *small = post_json_id(&d, smallest);
    wait_done(&d, small);
    snprintf(path, sizeof path, INV "/%s", small);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_problem(&r, 409, "done");
    ht_resp_free(&r);
    free(small);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- 404 / 406 / 422 ------------------------------------------------------------------------
 */

static void t_not_found_and_refusals(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--inventory-retain-count", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    static const char *const unknown[] = {INV "/0123456789abcdef0123456789abcdef",
                                          INV "/0123456789abcdef0123456789abcdef/joints",
                                          INV "/nope/sections"};
    for (size_t k = 0; k < 3; k++) {
        ht_resp r = get(&d, unknown[k], NULL);
        assert_problem(&r, 404, NULL);
        ht_resp_free(&r);
    }
    ht_resp r = get(&d, INV "/abc/other", NULL); /* no such sub-resource */
    assert_problem(&r, 404, NULL);
    ht_resp_free(&r);
    char *a = post_json_id(&d, smallest);
    wait_done(&d, a);
    r = table(&d, a, "joints", "format=xml", NULL);
    assert_problem(&r, 422, "format");
    ht_resp_free(&r);
    r = table(&d, a, "joints", NULL, "image/png");
    assert_problem(&r, 406, NULL);
    ht_resp_free(&r);
    r = table(&d, a, "joints", "limit=0", NULL);
    assert_problem(&r, 422, "limit");
    ht_resp_free(&r);
    r = table(&d, a, "joints", "offset=-1", NULL);
    assert_problem(&r, 422, "offset");
    ht_resp_free(&r);
    char path[160];
    snprintf(path, sizeof path, INV "/%s?wait_s=99", a);
    r = get(&d, path, NULL);
    assert_problem(&r, 422, "wait_s");
    ht_resp_free(&r);
    /* retention: a second finished inventory evicts the first (--inventory-retain-count 1) */
    char *b = post_json_id(&d, smallest);
    wait_done(&d, b);
    snprintf(path, sizeof path, INV "/%s", a);
    r = get(&d, path, NULL);
    assert_problem(&r, 404, "expired");
    ht_resp_free(&r);
    r = table(&d, b, "joints", NULL, NULL);
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    free(a);
    free(b);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- limits ---------------------------------------------------------------------------- */

static void t_limits(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {
        "--workers", "1", "--max-inventory-bytes", "12000", "--inventory-queue", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *big = network(100, 0); /* > 12000 bytes */
    ht_resp r;
    assert_true(strlen(big) > 12000);
    assert_int_equal(ht_post_json(&d, INV, big, &r), 0); /* by Content-Length */
    assert_problem(&r, 413, "--max-inventory-bytes");
    ht_resp_free(&r);
    const char *ct[] = {"Content-Type: application/json", NULL};
    assert_int_equal(ht_request(&d, "POST", INV, ct, big, strlen(big), HT_CHUNKED, &r), 0);
    assert_problem(&r, 413, "--max-inventory-bytes"); /* while it arrives */
    ht_resp_free(&r);
    /* a multipart upload whose parts exceed the limit, chunked: the post processor's bound */
    const char *names[] = {"joints", "sections"};
    const char *files[] = {"joints.csv", "sections.csv"};
    const char *data[] = {big, "id,length_m,speed_kmh\nS1,10000,100\n"};
    size_t len;
    char *mp = multipart(2, names, files, data, &len);
    const char *mct[] = {"Content-Type: multipart/form-data; boundary=RIBOUNDARY7x", NULL};
    assert_int_equal(ht_request(&d, "POST", INV, mct, mp, len, HT_CHUNKED, &r), 0);
    assert_problem(&r, 413, "--max-inventory-bytes");
    ht_resp_free(&r);
    free(mp);
    free(big);

    /* --inventory-queue 1: one running, one waiting, the next refused */
    char *body = network(60, 0); /* under 12000 bytes, 60 distinct cases */
    assert_true(strlen(body) < 12000);
    char *running = post_json_id(&d, body), path[160];
    snprintf(path, sizeof path, INV "/%s", running);
    json_decref(wait_cases_done(&d, path, 1)); /* the runner has it: the queue is empty */
    char *queued = post_json_id(&d, body);
    assert_int_equal(ht_post_json(&d, INV, body, &r), 0);
    assert_problem(&r, 503, "--inventory-queue");
    char retry[16];
    assert_int_equal(ht_header(&r, "Retry-After", retry, sizeof retry), 0);
    ht_resp_free(&r);
    free(body);
    /* a queued inventory is cancelled at once */
    snprintf(path, sizeof path, INV "/%s", queued);
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    assert_int_equal(r.status, 200);
    json_t *j = ht_json(&r);
    assert_string_equal(status_of(j), "cancelled");
    assert_int_equal(num_of(j, "cases_done"), 0);
    json_decref(j);
    ht_resp_free(&r);
    wait_done(&d, running);
    free(running);
    free(queued);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* GeoJSON files: sections carrying their traffic (no traffic part), trains in options. */
static void t_geojson_upload(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "2", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    const char *joints =
        "{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\", "
        "\"geometry\": {\"type\": \"Point\", \"coordinates\": [120, 5]}, \"properties\": "
        "{\"id\": \"J1\", \"section\": \"S1\", \"chainage_m\": 120, \"type\": \"dipped\", "
        "\"gap_mm\": 7, \"height_difference_mm\": 1, \"dip_depth_mm\": 10, \"dip_length_m\": "
        "0.5}}]}";
    const char *sections =
        "{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\", "
        "\"geometry\": {\"type\": \"LineString\", \"coordinates\": [[0, 0], [1000, 0]]}, "
        "\"properties\": {\"id\": \"S1\", \"length_m\": 1000, \"speed_kmh\": 120, "
        "\"traffic\": [{\"train\": \"ic\", \"day\": 4, \"evening\": 2, \"night\": 1}]}}]}";
    const char *options =
        "{\"trains\": {\"ic\": {\"vehicles\": 8, \"axles_per_vehicle\": 4, \"vehicle\": "
        "{\"static_load_kn\": 75, \"unsprung_mass_kg\": 600, \"wheel_radius_m\": 0.46}}}}";
    const char *names[] = {"joints", "sections", "options"};
    const char *files[] = {"joints.geojson", "sections.geojson", NULL};
    const char *data[] = {joints, sections, options};
    ht_resp r = post_multipart(&d, 3, names, files, data);
    char *g = accepted_id(&r);
    ht_resp_free(&r);
    assert_non_null(g);
    char *a = post_json_id(&d, smallest); /* the same network as JSON, without geometries */
    wait_done(&d, g);
    wait_done(&d, a);
    /* the numbers agree with the JSON form; only the geometry differs */
    ht_resp x = table(&d, g, "sections", "format=csv", NULL);
    ht_resp y = table(&d, a, "sections", "format=csv", NULL);
    assert_int_equal(x.status, 200);
    assert_string_equal(x.body, y.body);
    ht_resp_free(&x);
    ht_resp_free(&y);
    r = table(&d, g, "lw_railway", NULL, "application/geo+json");
    assert_int_equal(r.status, 200);
    json_t *fc = ht_json(&r);
    ht_resp_free(&r);
    const json_t *geom =
        json_object_get(json_array_get(json_object_get(fc, "features"), 0), "geometry");
    assert_string_equal(json_string_value(json_object_get(geom, "type")), "LineString");
    json_decref(fc);
    r = table(&d, g, "joints", "format=geojson", NULL);
    fc = ht_json(&r);
    ht_resp_free(&r);
    geom = json_object_get(json_array_get(json_object_get(fc, "features"), 0), "geometry");
    assert_true(json_number_value(json_array_get(json_object_get(geom, "coordinates"), 1)) ==
                5.0);
    json_decref(fc);
    free(g);
    free(a);
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

/* ---- shutdown ------------------------------------------------------------------------------
 */

static void t_drain(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--workers", "1", "--drain-timeout-s", "1", NULL};
    assert_int_equal(ht_start(&d, args), 0);
    char *body = network(400, 0);
    char *id = post_json_id(&d, body);
    char *queued = post_json_id(&d, body);
    free(body);
    char path[160];
    snprintf(path, sizeof path, INV "/%s", id);
    json_decref(wait_cases_done(&d, path, 1));
    double t0 = ht_now();
    assert_int_equal(ht_stop(&d, SIGTERM, 30), 0); /* exits 0: the run was stopped */
    assert_true(ht_now() - t0 < 20.0);
    free(id);
    free(queued);
}

/* SIGTERM with a short drain while an inventory made slow by its request runs: the run is
 * stopped within its case, the daemon exits 0 well before the inventory could have ended,
 * and the inventory ends cancelled (503, the shutdown) — what its completion callback
 * reports, with fewer cases done than it has. */
static void t_drain_slow_cancelled(void **state)
{
    (void)state;
    ht_receiver *rx = ht_receiver_start(NULL, 0);
    assert_non_null(rx);
    char allow[96], head[160];
    snprintf(allow, sizeof allow, "http://127.0.0.1:%u/hooks", ht_receiver_port(rx));
    snprintf(head, sizeof head, "\"callback\": {\"url\": \"%s/inv\"}, ", allow);
    /* the tests run one at a time: nothing else reads the environment meanwhile */
    /* NOLINTNEXTLINE(concurrency-mt-unsafe) */
    setenv("RAILIMPACTD_CALLBACK_SECRET", "drain-test-secret", 1);
    const char *args[] = {"--workers",
                          "1",
                          "--drain-timeout-s",
                          "1",
                          "--callback-allow",
                          allow,
                          "--callback-drain-s",
                          "5",
                          NULL};
    ht_daemon d;
    const int started = ht_start(&d, args);
    unsetenv("RAILIMPACTD_CALLBACK_SECRET"); /* NOLINT(concurrency-mt-unsafe) */
    assert_int_equal(started, 0);
    char *body = network_ex(2000, 0, 1, head);
    char *id = post_json_id(&d, body);
    free(body);
    char path[160];
    snprintf(path, sizeof path, INV "/%s", id);
    json_decref(wait_cases_done(&d, path, 1)); /* running, in its cases */
    const double t0 = ht_now();
    assert_int_equal(ht_stop(&d, SIGTERM, 120), 0);
    const double took = ht_now() - t0;
    if (took > 30.0) { /* drain 1 s + HTTP stop 2 s + callbacks: seconds, not minutes */
        fail_msg("the daemon took %.1f s to exit after SIGTERM", took);
    }
    assert_int_equal(ht_receiver_wait(rx, 1, 10), 1);
    ht_hook h;
    assert_int_equal(ht_receiver_get(rx, 0, &h), 0);
    json_t *doc = json_loads(h.body, 0, NULL);
    assert_non_null(doc);
    assert_string_equal(status_of(doc), "cancelled");
    assert_int_equal(
        json_integer_value(json_object_get(json_object_get(doc, "error"), "status")), 503);
    assert_true(num_of(doc, "cases_done") < num_of(doc, "cases_total"));
    assert_int_equal(num_of(doc, "cases_total"), 2000);
    json_decref(doc);
    ht_hook_free(&h);
    ht_receiver_stop(&rx);
    free(id);
}

/* ---- --inventory-tmp-dir and HEAD ------------------------------------------------------ */

/* Waits (at most 20 s) until the daemon holds want files under dir, other than not (may be
 * NULL); the first one's link text into first. */
static void wait_open_under(const ht_daemon *d, const char *dir, int want, const char * not,
                            char *first, size_t n)
{
    int got = -1;
    for (int i = 0; i < 200; i++) {
        got = ht_open_under(d, dir, first, n);
        if (got == want && !(want > 0 && not &&strcmp(first, not ) == 0)) {
            return;
        }
        struct timespec ts = {0, 100L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    fail_msg("the daemon holds %d files under %s (first %s), not %d", got, dir, first, want);
}

/* Nothing but . and .. in dir: every file there is unlinked as it is created. */
static void assert_dir_empty(const char *dir)
{
    char first[256];
    const int n = ht_dir_entries(dir, first, sizeof first);
    if (n != 0) {
        fail_msg("%s holds %d entries (%s)", dir, n, first);
    }
}

/* Checked at start: a path that does not exist, a file, a directory that takes no file
 * (/proc, even for root) are each refused with exit 1 naming the flag. */
static void t_tmp_dir_checked(void **state)
{
    (void)state;
    char file[] = "/tmp/ri-invtmp-file-XXXXXX", out[2048];
    const int fd = mkstemp(file);
    assert_true(fd >= 0);
    close(fd);
    const char *const bad[] = {"/nonexistent/railimpact-tmp", file, "/proc"};
    for (size_t k = 0; k < 3; k++) {
        const char *args[] = {"--inventory-tmp-dir", bad[k], NULL};
        assert_int_equal(ht_run_exit(args, 20, out, sizeof out), 1);
        char want[160];
        snprintf(want, sizeof want, "--inventory-tmp-dir %s", bad[k]);
        if (!strstr(out, want)) {
            fail_msg("no '%s' in: %s", want, out);
        }
    }
    unlink(file);
}

/* The record file of a run and each table page are made in --inventory-tmp-dir, unlinked at
 * once (the directory stays empty), and closed when the inventory goes: cancelled by
 * DELETE, or evicted (--inventory-retain-count 1) by the next one. */
static void t_tmp_dir_files(void **state)
{
    (void)state;
    char dir[] = "/tmp/ri-invtmp-XXXXXX", rec[600], now[600];
    assert_non_null(mkdtemp(dir));
    const char *args[] = {
        "--workers", "1", "--inventory-retain-count", "1", "--inventory-tmp-dir", dir, NULL};
    ht_daemon d;
    assert_int_equal(ht_start(&d, args), 0);
    char *body = network_ex(2000, 0, 1, NULL);
    char *a = post_json_id(&d, body), path[160];
    free(body);
    wait_open_under(&d, dir, 1, NULL, rec, sizeof rec); /* the running one's records */
    assert_non_null(strstr(rec, "/railimpact-inventory-"));
    assert_non_null(strstr(rec, "(deleted)"));
    assert_dir_empty(dir);
    snprintf(path, sizeof path, INV "/%s", a);
    ht_resp r;
    assert_int_equal(ht_request(&d, "DELETE", path, NULL, NULL, 0, 0, &r), 0);
    ht_resp_free(&r);
    json_t *j = wait_final(&d, a);
    assert_string_equal(status_of(j), "cancelled");
    json_decref(j);
    wait_open_under(&d, dir, 0, NULL, now, sizeof now); /* gone with the cancelled run */

    char *b = post_json_id(&d, smallest);
    wait_done(&d, b);
    wait_open_under(&d, dir, 1, NULL, rec, sizeof rec); /* b's, kept while b is retained */
    r = table(&d, b, "joints", "format=csv", NULL);
    assert_int_equal(r.status, 200);
    ht_resp_free(&r);
    wait_open_under(&d, dir, 1, NULL, now, sizeof now); /* the page file is closed */
    assert_string_equal(now, rec);
    char *c = post_json_id(&d, smallest);
    wait_done(&d, c);
    wait_open_under(&d, dir, 1, rec, now, sizeof now); /* c's only: b was evicted */
    assert_dir_empty(dir);
    free(a);
    free(b);
    free(c);
    assert_int_equal(ht_stop(&d, SIGTERM, 20), 0);
    assert_int_equal(rmdir(dir), 0);
}

static ht_resp head(const ht_daemon *d, const char *path)
{
    ht_resp r;
    assert_int_equal(ht_request(d, "HEAD", path, NULL, NULL, 0, 0, &r), 0);
    return r;
}

/* HEAD of a table answers GET's headers (type, X-Total-Count, Link), with no Content-Length
 * and no body, and renders nothing: it still answers once --inventory-tmp-dir is gone,
 * when GET cannot render a page any more. Refusals are GET's (404 lw_railway GeoJSON
 * without geometries, 404 unknown). */
static void t_head_tables(void **state)
{
    (void)state;
    char dir[] = "/tmp/ri-invhead-XXXXXX";
    assert_non_null(mkdtemp(dir));
    const char *args[] = {"--workers", "2", "--inventory-tmp-dir", dir, NULL};
    ht_daemon d;
    assert_int_equal(ht_start(&d, args), 0);
    char *body = network(24, 1);
    char *id = post_json_id(&d, body);
    free(body);
    wait_done(&d, id);
    char path[256], want[64], got[64], cl[32];
    for (size_t f = 0; f < 3; f++) {
        snprintf(path, sizeof path, INV "/%s/joints?limit=10&format=%s", id, formats[f]);
        ht_resp g = get(&d, path, NULL), h = head(&d, path);
        assert_int_equal(g.status, 200);
        assert_int_equal(h.status, 200);
        assert_int_equal(h.len, 0);
        assert_int_equal(ht_header(&g, "Content-Length", cl, sizeof cl), 0);
        assert_int_equal(ht_header(&h, "Content-Length", cl, sizeof cl), -1);
        static const char *const same[] = {"Content-Type", "X-Total-Count", "Link"};
        for (size_t k = 0; k < 3; k++) {
            assert_int_equal(ht_header(&g, same[k], want, sizeof want), 0);
            assert_int_equal(ht_header(&h, same[k], got, sizeof got), 0);
            assert_string_equal(got, want);
        }
        assert_int_equal(ht_header(&h, "X-Total-Count", got, sizeof got), 0);
        assert_string_equal(got, "24");
        ht_resp_free(&g);
        ht_resp_free(&h);
    }
    snprintf(path, sizeof path, INV "/%s/lw_railway?format=geojson", id);
    ht_resp r = head(&d, path);
    assert_int_equal(r.status, 404);
    ht_resp_free(&r);
    r = head(&d, INV "/0123456789abcdef0123456789abcdef/joints");
    assert_int_equal(r.status, 404);
    ht_resp_free(&r);
    assert_int_equal(rmdir(dir), 0); /* empty: the record file is unlinked */
    snprintf(path, sizeof path, INV "/%s/sections?format=csv", id);
    r = get(&d, path, NULL);
    assert_problem(&r, 500, "temporary file");
    ht_resp_free(&r);
    r = head(&d, path);
    assert_int_equal(r.status, 200);
    assert_int_equal(ht_header(&r, "X-Total-Count", got, sizeof got), 0);
    assert_string_equal(got, "1");
    ht_resp_free(&r);
    free(id);
    assert_int_equal(ht_stop(&d, SIGTERM, 20), 0);
}

/* With the Redis engine inventories are jobs in Redis (docs/cluster.md; computed on a real
 * cluster in tests/cluster/test_cluster_inventory.c): while Redis cannot be reached, a
 * submission and the sub-resources answer 503 problem+json with Retry-After, not 404. The
 * engine starts without Redis. */
static void t_redis_engine_unreachable(void **state)
{
    (void)state;
    ht_daemon d;
    const char *args[] = {"--queue", "redis://127.0.0.1:1/0", NULL};
    if (ht_start(&d, args) != 0) {
        skip(); /* a build without the Redis engine refuses --queue redis:// */
    }
    static const char *const paths[] = {INV "/0123456789abcdef0123456789abcdef/joints",
                                        INV "/0123456789abcdef0123456789abcdef"};
    ht_resp r;
    char ra[16];
    assert_int_equal(ht_post_json(&d, INV, smallest, &r), 0);
    assert_problem(&r, 503, "job store");
    assert_int_equal(ht_header(&r, "Retry-After", ra, sizeof ra), 0);
    ht_resp_free(&r);
    for (size_t k = 0; k < 2; k++) {
        r = get(&d, paths[k], NULL);
        assert_problem(&r, 503, "job store");
        assert_int_equal(ht_header(&r, "Retry-After", ra, sizeof ra), 0);
        ht_resp_free(&r);
    }
    assert_int_equal(ht_stop(&d, SIGTERM, 10), 0);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_smallest),
        cmocka_unit_test(t_multipart_equals_json),
        cmocka_unit_test(t_pagination),
        cmocka_unit_test(t_bad_input),
        cmocka_unit_test(t_progress_counts),
        cmocka_unit_test(t_cancel_running),
        cmocka_unit_test(t_not_found_and_refusals),
        cmocka_unit_test(t_limits),
        cmocka_unit_test(t_geojson_upload),
        cmocka_unit_test(t_drain),
        cmocka_unit_test(t_drain_slow_cancelled),
        cmocka_unit_test(t_tmp_dir_checked),
        cmocka_unit_test(t_tmp_dir_files),
        cmocka_unit_test(t_head_tables),
        cmocka_unit_test(t_redis_engine_unreachable),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    curl_global_cleanup();
    return rc;
}
