/* inventory_parse.c — the JSON form of an inventory -> a validated ri_inventory.
 *
 * Design: everything is checked before any computation, in the order a reader would fix
 * it: the top-level members, periods and ranking, the trains, the sections with their
 * traffic, the joints (each "joint" object exactly as predict validates it, through
 * ri_api_check_joint), and last every distinct (vehicle, speed, track) class, which is the
 * predict request of the case without its joint: it is parsed once with a null joint, so
 * the vehicle, track, radiation, analysis and solver members get predict's own checks and the
 * class keeps the radiation model its section emission needs. Every message starts with
 * where the value came from (ri_inv_fail): file and JSON pointer, or file, row and column
 * of a CSV, or file, feature and property of a GeoJSON input. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "inventory_internal.h"

#define PTR_LEN 256
#define SMALL_TEXT 64

const char *const ri_inv_period_names[RI_INV_PERIODS] = {"day", "evening", "night"};
const char *const ri_inv_variant_names[RI_INV_VARIANTS] = {"computed_joints",
                                                           "cnossos_no_joints", "cnossos_g4"};
const char *const ri_rank_metric_names[RI_RANK_METRIC_COUNT] = {
    "peak_force_ratio", "excess_over_rolling_dba", "lden_contribution_dba_per_m"};

/* ---------------------------------------------------------------- messages */

/* The list column of a list member or of one of its points: "joint/profile/x_m/3" and
 * "joint/profile/x_m" -> "profile_x_m" (the last two names joined by '_', an index dropped);
 * "" for a field of one name. */
static void list_column(const char *field, char *out, size_t n)
{
    const char *seg[3] = {NULL, NULL, NULL}; /* starts of the last three segments */
    size_t k = 0;
    for (const char *p = field; p; p = strchr(p, '/')) {
        p += *p == '/';
        seg[k % 3] = p;
        k++;
    }
    const size_t last = (k + 2) % 3, before = (k + 1) % 3, third = k % 3;
    const int index =
        k >= 1 && *seg[last] && strspn(seg[last], "0123456789") == strlen(seg[last]);
    const size_t need = index ? 3 : 2;
    out[0] = '\0';
    if (k < need) {
        return;
    }
    const char *group = index ? seg[third] : seg[before],
               *name = index ? seg[before] : seg[last];
    const size_t gl = strcspn(group, "/"), nl = strcspn(name, "/");
    if (gl + nl + 2 <= n) {
        memcpy(out, group, gl);
        out[gl] = '_';
        memcpy(out + gl + 1, name, nl);
        out[gl + 1 + nl] = '\0';
    }
}

/* Index of the column of a CSV origin named like the last segment of field ('/'-separated,
 * or the whole path with '.' for '/', or a list column for a list's point); -1 if none. */
static long csv_column(const ri_inv_origin *org, const char *field)
{
    char dotted[PTR_LEN], list[PTR_LEN];
    snprintf(dotted, sizeof dotted, "%s", field);
    for (char *p = strchr(dotted, '/'); p; p = strchr(p, '/')) {
        *p = '.';
    }
    list_column(field, list, sizeof list);
    const char *last = strrchr(field, '/');
    last = last ? last + 1 : field;
    for (size_t k = 0; k < org->n_header; k++) {
        if (strcmp(org->header[k], dotted) == 0 || strcmp(org->header[k], last) == 0 ||
            (list[0] && strcmp(org->header[k], list) == 0)) {
            return (long)k;
        }
    }
    return -1;
}

static void where_text(const ri_inv_origin *org, const char *ptr, const char *field, char *out,
                       size_t n, int *line, int *column)
{
    const char *file = org && org->file ? org->file : "inventory";
    if (!org || org->src == RI_INV_SRC_JSON) {
        snprintf(out, n, "%s: %s%s%s", file, ptr, *field ? "/" : "", field);
        return;
    }
    const char *last = strrchr(field, '/');
    last = last ? last + 1 : field;
    if (org->row == 0) {
        snprintf(out, n, "%s", file);
        return;
    }
    if (org->src == RI_INV_SRC_GEOJSON) {
        snprintf(out, n, "%s feature %zu%s%s", file, org->row, *field ? ", property " : "",
                 last);
        *line = (int)org->row;
        return;
    }
    const long col = *field ? csv_column(org, field) : -1;
    *line = (int)org->row;
    if (col >= 0) {
        *column = (int)col + 1;
        snprintf(out, n, "%s row %zu, column %s", file, org->row, org->header[col]);
    } else {
        snprintf(out, n, "%s row %zu", file, org->row);
    }
}

int ri_inv_fail(ri_api_problem *pb, const ri_inv_origin *org, const char *ptr,
                const char *field, const char *fmt, ...)
{
    char msg[384], where[192], pointer[PTR_LEN];
    int line = 0, column = 0;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    where_text(org, ptr, field, where, sizeof where, &line, &column);
    snprintf(pointer, sizeof pointer, "%s%s%s", ptr, *field ? "/" : "", field);
    ri_api_fail(pb, 422, pointer, "%s: %s", where, msg);
    if (pb) {
        pb->line = line;
        pb->column = column;
    }
    return -1;
}

/* ---------------------------------------------------------------- canonical text */

static int canon_scalar(const json_t *v, char *out, size_t n)
{
    if (json_is_number(v)) {
        return snprintf(out, n, "%.17g", json_number_value(v));
    }
    char *s = json_dumps(v, JSON_ENCODE_ANY | JSON_COMPACT | JSON_SORT_KEYS);
    const int k = snprintf(out, n, "%s", s ? s : "?");
    free(s);
    return k;
}

/* Appends text to *buf (size *cap, length *len); -1 when out of memory. */
static int append(char **buf, size_t *len, size_t *cap, const char *text)
{
    const size_t k = strlen(text);
    if (*len + k + 1 > *cap) {
        size_t nc = *cap ? *cap : 256;
        while (*len + k + 1 > nc) {
            nc *= 2;
        }
        char *nb = realloc(*buf, nc);
        if (!nb) {
            return -1;
        }
        *buf = nb;
        *cap = nc;
    }
    memcpy(*buf + *len, text, k + 1);
    *len += k;
    return 0;
}

/* An object's members in key order; values through canon_scalar (numbers as %.17g, so 7
 * and 7.0 agree), objects one level further down the same way. */
/* NOLINTNEXTLINE(misc-no-recursion): depth 2 (nested objects recurse once, with nested = 1) */
static int canon_members(const json_t *o, int nested, char **buf, size_t *len, size_t *cap)
{
    const size_t n = json_object_size(o);
    const char **keys = malloc((n ? n : 1) * sizeof *keys);
    size_t k = 0;
    const char *key;
    const json_t *v;
    int rc = keys ? 0 : -1;
    json_object_foreach((json_t *)o, key, v)
    {
        if (keys) {
            keys[k++] = key;
        }
    }
    for (size_t a = 1; keys && a < k; a++) { /* insertion sort: objects are small */
        const char *x = keys[a];
        size_t b = a;
        for (; b > 0 && strcmp(keys[b - 1], x) > 0; b--) {
            keys[b] = keys[b - 1];
        }
        keys[b] = x;
    }
    rc = rc || append(buf, len, cap, "{");
    for (size_t a = 0; rc == 0 && a < k; a++) {
        char text[SMALL_TEXT * 8];
        v = json_object_get(o, keys[a]);
        rc = append(buf, len, cap, keys[a]) || append(buf, len, cap, ":");
        if (rc == 0 && json_is_object(v) && !nested) {
            rc = canon_members(v, 1, buf, len, cap);
        } else if (rc == 0 && canon_scalar(v, text, sizeof text) < (int)sizeof text) {
            rc = append(buf, len, cap, text);
        } else if (rc == 0) {
            char *s = json_dumps(v, JSON_ENCODE_ANY | JSON_COMPACT | JSON_SORT_KEYS);
            rc = !s || append(buf, len, cap, s);
            free(s);
        }
        rc = rc || append(buf, len, cap, ",");
    }
    rc = rc || append(buf, len, cap, "}");
    free(keys);
    return rc;
}

char *ri_inv_canonical(const json_t *v)
{
    char *buf = NULL;
    size_t len = 0, cap = 0;
    if (canon_members(v, 0, &buf, &len, &cap)) {
        free(buf);
        return NULL;
    }
    return buf;
}

/* ---------------------------------------------------------------- string map */

typedef struct strmap {
    const char **keys;
    size_t *vals;
    size_t cap, n;
} strmap;

static size_t str_hash(const char *s)
{
    size_t h = 1469598103934665603ULL;
    for (; *s; s++) {
        h = (h ^ (unsigned char)*s) * 1099511628211ULL;
    }
    return h;
}

static int strmap_init(strmap *m, size_t n)
{
    m->cap = 16;
    while (m->cap < 2 * n + 2) {
        m->cap *= 2;
    }
    m->n = 0;
    m->keys = calloc(m->cap, sizeof *m->keys);
    m->vals = calloc(m->cap, sizeof *m->vals);
    return m->keys && m->vals ? 0 : -1;
}

static void strmap_free(strmap *m)
{
    free((void *)m->keys);
    free(m->vals);
    m->keys = NULL;
    m->vals = NULL;
}

/* Slot of key (found or empty). The map never fills: sized for all keys at init. */
static size_t strmap_slot(const strmap *m, const char *key)
{
    size_t i = str_hash(key) & (m->cap - 1);
    while (m->keys[i] && strcmp(m->keys[i], key) != 0) {
        i = (i + 1) & (m->cap - 1);
    }
    return i;
}

/* 1 and *val if present; otherwise inserts (key borrowed) and returns 0. */
static int strmap_put(strmap *m, const char *key, size_t *val)
{
    const size_t i = strmap_slot(m, key);
    if (m->keys[i]) {
        *val = m->vals[i];
        return 1;
    }
    m->keys[i] = key;
    m->vals[i] = *val;
    m->n++;
    return 0;
}

static int strmap_get(const strmap *m, const char *key, size_t *val)
{
    const size_t i = strmap_slot(m, key);
    if (m->keys[i]) {
        *val = m->vals[i];
        return 1;
    }
    return 0;
}

/* ---------------------------------------------------------------- value checks */

typedef struct bctx {
    ri_inventory *inv;
    ri_api_problem *pb;
    const ri_inv_origins *orgs;
    ri_inv_origin json_org;
    strmap trains, sections, joints, classes;
} bctx;

static const ri_inv_origin *org_or(const bctx *c, const ri_inv_origin *list, size_t i)
{
    return list ? &list[i] : &c->json_org;
}

static int check_keys(const bctx *c, const ri_inv_origin *org, const char *ptr,
                      const json_t *obj, const char *const *keys, size_t n)
{
    const char *key;
    const json_t *v;
    json_object_foreach((json_t *)obj, key, v)
    {
        size_t k = 0;
        while (k < n && strcmp(keys[k], key) != 0) {
            k++;
        }
        if (k == n) {
            char list[512] = "";
            for (size_t a = 0; a < n; a++) {
                strncat(list, keys[a], sizeof list - strlen(list) - 3);
                strncat(list, a + 1 < n ? ", " : "", sizeof list - strlen(list) - 1);
            }
            return ri_inv_fail(c->pb, org, ptr, key, "unknown field \"%s\" (known: %s)", key,
                               list);
        }
    }
    return 0;
}

/* A string that reads like a number with a decimal comma ("7,5"). */
static int decimal_comma(const char *s)
{
    const char *comma = strchr(s, ',');
    if (!comma || comma == s || !comma[1]) {
        return 0;
    }
    char *end;
    (void)strtod(s, &end);
    return end == comma && strspn(comma + 1, "0123456789") == strlen(comma + 1);
}

static int want_number(const bctx *c, const ri_inv_origin *org, const char *ptr,
                       const json_t *obj, const char *field, int required, double lo, double hi,
                       double *out)
{
    const json_t *v = json_object_get(obj, field);
    if (!v) {
        return required
                   ? ri_inv_fail(c->pb, org, ptr, field, "missing required field %s", field)
                   : 0;
    }
    if (json_is_string(v) && decimal_comma(json_string_value(v))) {
        return ri_inv_fail(c->pb, org, ptr, field,
                           "\"%s\" has a decimal comma: write numbers with a decimal point",
                           json_string_value(v));
    }
    if (!json_is_number(v)) {
        return ri_inv_fail(c->pb, org, ptr, field, "%s must be a number (got %s)", field,
                           ri_api_json_kind(v));
    }
    const double x = json_number_value(v);
    if (!isfinite(x) || x < lo || x > hi) {
        return ri_inv_fail(c->pb, org, ptr, field, "%s must be within [%g, %g] (got %g)", field,
                           lo, hi, x);
    }
    *out = x;
    return 0;
}

static int want_string(const bctx *c, const ri_inv_origin *org, const char *ptr,
                       const json_t *obj, const char *field, int required, const char **out)
{
    const json_t *v = json_object_get(obj, field);
    if (!v) {
        return required
                   ? ri_inv_fail(c->pb, org, ptr, field, "missing required field %s", field)
                   : 0;
    }
    if (!json_is_string(v) || json_string_length(v) == 0 ||
        json_string_length(v) > RI_INV_MAX_ID) {
        return ri_inv_fail(c->pb, org, ptr, field,
                           "%s must be a non-empty string of at most %d bytes (got %s)", field,
                           RI_INV_MAX_ID, ri_api_json_kind(v));
    }
    *out = json_string_value(v);
    return 0;
}

/* An id: a string, or an integer (kept as its decimal text in the JSON form). */
static int want_id(const bctx *c, const ri_inv_origin *org, const char *ptr, json_t *obj,
                   const char *field, const char **out)
{
    json_t *v = json_object_get(obj, field);
    if (json_is_integer(v)) {
        char text[32];
        snprintf(text, sizeof text, "%lld", (long long)json_integer_value(v));
        if (json_object_set_new(obj, field, json_string(text))) {
            return ri_api_fail(c->pb, 500, "", "out of memory");
        }
    }
    return want_string(c, org, ptr, obj, field, 1, out);
}

/* ---------------------------------------------------------------- periods, ranking */

static int parse_periods(bctx *c, const json_t *p)
{
    static const double def[RI_INV_PERIODS] = {7.0, 19.0, 23.0};
    static const char *const keys[] = {"day", "evening", "night"};
    static const char *const bound_keys[] = {"start_h"};
    ri_inventory *inv = c->inv;
    for (size_t k = 0; k < RI_INV_PERIODS; k++) {
        inv->period_start_h[k] = def[k];
    }
    if (p) {
        if (!json_is_object(p)) {
            return ri_inv_fail(c->pb, &c->json_org, "/periods", "",
                               "periods must be an object {\"day\": {\"start_h\": 7}, ...}");
        }
        if (check_keys(c, &c->json_org, "/periods", p, keys, 3)) {
            return -1;
        }
        for (size_t k = 0; k < RI_INV_PERIODS; k++) {
            const json_t *o = json_object_get(p, keys[k]);
            char ptr[PTR_LEN];
            snprintf(ptr, sizeof ptr, "/periods/%s", keys[k]);
            if (o &&
                (!json_is_object(o) || check_keys(c, &c->json_org, ptr, o, bound_keys, 1) ||
                 want_number(c, &c->json_org, ptr, o, "start_h", 1, 0.0, 24.0,
                             &inv->period_start_h[k]))) {
                return c->pb->status ? -1
                                     : ri_inv_fail(c->pb, &c->json_org, ptr, "",
                                                   "must be an object {\"start_h\": hour}");
            }
        }
    }
    double total = 0.0;
    for (size_t k = 0; k < RI_INV_PERIODS; k++) {
        const double a = inv->period_start_h[k], b = inv->period_start_h[(k + 1) % 3];
        inv->period_h[k] = fmod(b - a + 24.0, 24.0);
        total += inv->period_h[k];
    }
    if (fabs(total - 24.0) > 1e-9 || inv->period_h[0] <= 0.0 || inv->period_h[1] <= 0.0 ||
        inv->period_h[2] <= 0.0) {
        return ri_inv_fail(c->pb, &c->json_org, "/periods", "",
                           "day, evening and night must follow each other round the clock "
                           "(start_h %g, %g, %g)",
                           inv->period_start_h[0], inv->period_start_h[1],
                           inv->period_start_h[2]);
    }
    return 0;
}

static int parse_ranking(bctx *c, const json_t *r)
{
    static const char *const keys[] = {"metric", "top_n", "thresholds"};
    ri_inventory_ranking *rk = &c->inv->ranking;
    rk->metric = RI_RANK_PEAK_FORCE_RATIO;
    rk->top_n = 10;
    for (size_t k = 0; k < RI_RANK_METRIC_COUNT; k++) {
        rk->threshold[k] = NAN;
    }
    if (!r) {
        return 0;
    }
    const char *metric = NULL;
    double top = 10.0;
    if (!json_is_object(r) || check_keys(c, &c->json_org, "/ranking", r, keys, 3) ||
        want_string(c, &c->json_org, "/ranking", r, "metric", 0, &metric) ||
        want_number(c, &c->json_org, "/ranking", r, "top_n", 0, 0.0, 1e9, &top)) {
        return c->pb->status ? -1
                             : ri_inv_fail(c->pb, &c->json_org, "/ranking", "",
                                           "ranking must be an object");
    }
    rk->top_n = (size_t)top;
    if (metric) {
        int k = 0;
        while (k < RI_RANK_METRIC_COUNT && strcmp(ri_rank_metric_names[k], metric) != 0) {
            k++;
        }
        if (k == RI_RANK_METRIC_COUNT) {
            return ri_inv_fail(c->pb, &c->json_org, "/ranking", "metric",
                               "metric must be \"%s\", \"%s\" or \"%s\" (got \"%s\")",
                               ri_rank_metric_names[0], ri_rank_metric_names[1],
                               ri_rank_metric_names[2], metric);
        }
        rk->metric = (ri_rank_metric)k;
    }
    const json_t *t = json_object_get(r, "thresholds");
    if (t && (!json_is_object(t) || check_keys(c, &c->json_org, "/ranking/thresholds", t,
                                               ri_rank_metric_names, RI_RANK_METRIC_COUNT))) {
        return c->pb->status ? -1
                             : ri_inv_fail(c->pb, &c->json_org, "/ranking", "thresholds",
                                           "thresholds must be an object");
    }
    for (size_t k = 0; t && k < RI_RANK_METRIC_COUNT; k++) {
        if (want_number(c, &c->json_org, "/ranking/thresholds", t, ri_rank_metric_names[k], 0,
                        -1e9, 1e9, &rk->threshold[k])) {
            return -1;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- trains */

static int parse_train(bctx *c, size_t i, const char *id, json_t *t)
{
    static const char *const keys[] = {"vehicles", "axles_per_vehicle", "vehicle"};
    ri_inv_train *tr = &c->inv->trains[i];
    const ri_inv_origin *org = org_or(c, c->orgs->trains, i);
    tr->id = id;
    tr->org = *org;
    ri_api_ptr_key(tr->ptr, sizeof tr->ptr, "/trains", id);
    if (!json_is_object(t)) {
        return ri_inv_fail(c->pb, org, tr->ptr, "", "a train must be an object (got %s)",
                           ri_api_json_kind(t));
    }
    if (check_keys(c, org, tr->ptr, t, keys, 3) ||
        want_number(c, org, tr->ptr, t, "vehicles", 1, 1.0, 1000.0, &tr->vehicles) ||
        want_number(c, org, tr->ptr, t, "axles_per_vehicle", 1, 1.0, 100.0, &tr->axles)) {
        return -1;
    }
    json_t *v = json_object_get(t, "vehicle");
    if (v && !json_is_object(v)) {
        return ri_inv_fail(c->pb, org, tr->ptr, "vehicle", "vehicle must be an object (got %s)",
                           ri_api_json_kind(v));
    }
    tr->vehicle = v ? json_copy(v) : json_object();
    if (!tr->vehicle) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    char vptr[PTR_LEN];
    snprintf(vptr, sizeof vptr, "%s/vehicle", tr->ptr);
    if (want_string(c, org, vptr, tr->vehicle, "wheel_roughness", 0, &tr->wheel_rough)) {
        return -1;
    }
    json_object_del(tr->vehicle, "wheel_roughness"); /* a radiation member in predict */
    if (json_object_get(tr->vehicle, "speed_kmh") ||
        json_object_get(tr->vehicle, "speeds_kmh")) {
        return ri_inv_fail(c->pb, org, vptr, "speed_kmh",
                           "a train's speed is its section's speed_kmh or its traffic "
                           "entry's speed_kmh, not a vehicle field");
    }
    return 0;
}

static int parse_trains(bctx *c, json_t *trains)
{
    if (!json_is_object(trains) || json_object_size(trains) == 0) {
        return ri_inv_fail(c->pb, &c->json_org, "/trains", "",
                           "trains must be a non-empty object {\"<train id>\": {...}}");
    }
    ri_inventory *inv = c->inv;
    inv->n_trains = json_object_size(trains);
    inv->trains = calloc(inv->n_trains, sizeof *inv->trains);
    if (!inv->trains || strmap_init(&c->trains, inv->n_trains)) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    size_t i = 0;
    const char *id;
    json_t *t;
    json_object_foreach(trains, id, t)
    {
        size_t idx = i;
        if (parse_train(c, i, id, t)) {
            return -1;
        }
        strmap_put(&c->trains, id, &idx);
        i++;
    }
    return 0;
}

/* ---------------------------------------------------------------- sections */

static int parse_traffic(bctx *c, ri_inv_section *s, size_t t, size_t flat, json_t *e)
{
    static const char *const keys[] = {"train", "day", "evening", "night", "speed_kmh"};
    ri_inv_traffic *tf = &s->traffic[t];
    const ri_inv_origin *org = org_or(c, c->orgs->traffic, flat);
    const char *train = NULL;
    tf->org = *org;
    snprintf(tf->ptr, sizeof tf->ptr, "%s/traffic/%zu", s->ptr, t);
    if (!json_is_object(e)) {
        return ri_inv_fail(c->pb, org, tf->ptr, "", "a traffic entry must be an object");
    }
    if (check_keys(c, org, tf->ptr, e, keys, 5) ||
        want_string(c, org, tf->ptr, e, "train", 1, &train)) {
        return -1;
    }
    if (!strmap_get(&c->trains, train, &tf->train)) {
        return ri_inv_fail(c->pb, org, tf->ptr, "train",
                           "train \"%s\" is not defined in trains", train);
    }
    for (size_t p = 0; p < RI_INV_PERIODS; p++) {
        const json_t *v = json_object_get(e, ri_inv_period_names[p]);
        if (json_is_number(v) && json_number_value(v) < 0.0) {
            return ri_inv_fail(c->pb, org, tf->ptr, ri_inv_period_names[p],
                               "%s is a negative count (%g trains per hour)",
                               ri_inv_period_names[p], json_number_value(v));
        }
        if (want_number(c, org, tf->ptr, e, ri_inv_period_names[p], 1, 0.0, 1e4,
                        &tf->per_h[p])) {
            return -1;
        }
    }
    tf->speed_kmh = s->speed_kmh;
    tf->speed_given = json_object_get(e, "speed_kmh") != NULL;
    return want_number(c, org, tf->ptr, e, "speed_kmh", 0, 1.0, 500.0, &tf->speed_kmh);
}

/* "LINESTRING (x y, x y, ...)" -> GeoJSON coordinates; NULL if it is not one. */
static json_t *wkt_linestring(const char *s)
{
    while (*s == ' ') {
        s++;
    }
    const char *kw = "LINESTRING";
    for (size_t k = 0; kw[k]; k++, s++) {
        if ((*s & ~0x20) != kw[k]) {
            return NULL;
        }
    }
    while (*s == ' ') {
        s++;
    }
    if (*s++ != '(') {
        return NULL;
    }
    json_t *coords = json_array();
    while (coords) {
        char *end;
        const double x = strtod(s, &end);
        if (end == s) {
            break;
        }
        s = end;
        const double y = strtod(s, &end);
        if (end == s || !isfinite(x) || !isfinite(y)) {
            break;
        }
        s = end;
        json_array_append_new(coords, json_pack("[ff]", x, y));
        while (*s == ' ') {
            s++;
        }
        if (*s == ',') {
            s++;
            continue;
        }
        if (*s == ')' && json_array_size(coords) >= 2) {
            return coords;
        }
        break;
    }
    json_decref(coords);
    return NULL;
}

static int positions_ok(const json_t *coords)
{
    size_t k;
    const json_t *p;
    if (!json_is_array(coords) || json_array_size(coords) < 2) {
        return 0;
    }
    json_array_foreach(coords, k, p)
    {
        if (!json_is_array(p) || json_array_size(p) < 2 ||
            !json_is_number(json_array_get(p, 0)) || !json_is_number(json_array_get(p, 1))) {
            return 0;
        }
    }
    return 1;
}

static int parse_geometry(bctx *c, ri_inv_section *s, const json_t *g)
{
    json_t *coords = NULL;
    if (json_is_string(g)) {
        coords = wkt_linestring(json_string_value(g));
    } else if (json_is_object(g) && json_is_string(json_object_get(g, "type")) &&
               strcmp(json_string_value(json_object_get(g, "type")), "LineString") == 0 &&
               positions_ok(json_object_get(g, "coordinates"))) {
        coords = json_array();
        size_t k;
        const json_t *p;
        json_array_foreach(json_object_get(g, "coordinates"), k, p)
        {
            json_array_append_new(coords,
                                  json_pack("[ff]", json_number_value(json_array_get(p, 0)),
                                            json_number_value(json_array_get(p, 1))));
        }
    }
    if (!coords) {
        return ri_inv_fail(c->pb, &s->org, s->ptr, "geometry",
                           "geometry must be a GeoJSON LineString or a WKT \"LINESTRING (x y, "
                           "x y, ...)\" with at least two positions");
    }
    s->geometry = json_pack("{s:s, s:o}", "type", "LineString", "coordinates", coords);
    return s->geometry ? 0 : ri_api_fail(c->pb, 500, "", "out of memory");
}

static int parse_section_fields(bctx *c, ri_inv_section *s, json_t *e)
{
    static const char *const keys[] = {"id",         "length_m",       "speed_kmh", "track",
                                       "track_type", "rail_roughness", "geometry",  "traffic"};
    const ri_inv_origin *org = &s->org;
    if (!json_is_object(e)) {
        return ri_inv_fail(c->pb, org, s->ptr, "", "a section must be an object");
    }
    if (check_keys(c, org, s->ptr, e, keys, 8) || want_id(c, org, s->ptr, e, "id", &s->id) ||
        want_number(c, org, s->ptr, e, "length_m", 1, 1e-3, 1e7, &s->length_m) ||
        want_number(c, org, s->ptr, e, "speed_kmh", 1, 1.0, 500.0, &s->speed_kmh) ||
        want_string(c, org, s->ptr, e, "track_type", 0, &s->track_type) ||
        want_string(c, org, s->ptr, e, "rail_roughness", 0, &s->rail_rough)) {
        return -1;
    }
    json_t *t = json_object_get(e, "track");
    if (json_is_string(t)) {
        s->track = json_pack("{s:O}", "preset", t);
    } else if (json_is_object(t)) {
        s->track = json_incref(t);
    } else if (t) {
        return ri_inv_fail(c->pb, org, s->ptr, "track",
                           "track must be a preset name or an object as predict's track");
    }
    const json_t *g = json_object_get(e, "geometry");
    return g && !json_is_null(g) ? parse_geometry(c, s, g) : 0;
}

static int parse_sections(bctx *c, json_t *sections)
{
    ri_inventory *inv = c->inv;
    if (!json_is_array(sections) || json_array_size(sections) == 0) {
        return ri_inv_fail(c->pb, &c->json_org, "/sections", "",
                           "sections must be a non-empty array");
    }
    inv->n_sections = json_array_size(sections);
    inv->sections = calloc(inv->n_sections, sizeof *inv->sections);
    if (!inv->sections || strmap_init(&c->sections, inv->n_sections)) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    size_t flat = 0;
    for (size_t i = 0; i < inv->n_sections; i++) {
        ri_inv_section *s = &inv->sections[i];
        json_t *e = json_array_get(sections, i);
        s->org = *org_or(c, c->orgs->sections, i);
        snprintf(s->ptr, sizeof s->ptr, "/sections/%zu", i);
        if (parse_section_fields(c, s, e)) {
            return -1;
        }
        size_t first = i;
        if (strmap_put(&c->sections, s->id, &first)) {
            return ri_inv_fail(c->pb, &s->org, s->ptr, "id",
                               "duplicate section id \"%s\" (first at /sections/%zu)", s->id,
                               first);
        }
        json_t *tr = json_object_get(e, "traffic");
        if (tr && !json_is_array(tr)) {
            return ri_inv_fail(c->pb, &s->org, s->ptr, "traffic", "traffic must be an array");
        }
        s->n_traffic = json_array_size(tr);
        s->traffic = calloc(s->n_traffic ? s->n_traffic : 1, sizeof *s->traffic);
        if (!s->traffic) {
            return ri_api_fail(c->pb, 500, "", "out of memory");
        }
        for (size_t t = 0; t < s->n_traffic; t++, flat++) {
            if (parse_traffic(c, s, t, flat, json_array_get(tr, t))) {
                return -1;
            }
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- joints */

static int parse_coordinates(bctx *c, ri_inv_joint *j, const char *ptr, const json_t *xy)
{
    if (!json_is_array(xy) || json_array_size(xy) < 2 || json_array_size(xy) > 3 ||
        !json_is_number(json_array_get(xy, 0)) || !json_is_number(json_array_get(xy, 1))) {
        return ri_inv_fail(
            c->pb, &j->org, ptr, "coordinates",
            "coordinates must be [x, y] (numbers, as in the sections' geometry)");
    }
    j->has_xy = 1;
    j->xy[0] = json_number_value(json_array_get(xy, 0));
    j->xy[1] = json_number_value(json_array_get(xy, 1));
    return 0;
}

static int check_joint_object(bctx *c, ri_inv_joint *j, const char *ptr)
{
    ri_api_problem jp;
    memset(&jp, 0, sizeof jp);
    if (ri_api_check_joint(j->joint, &jp) == 0) {
        return 0;
    }
    if (jp.status != 422) {
        *c->pb = jp;
        return -1;
    }
    /* jp.pointer is "/joint..." in predict's request: the joint's own member here */
    return ri_inv_fail(c->pb, &j->org, ptr, jp.pointer[0] ? jp.pointer + 1 : "joint", "%s",
                       jp.detail);
}

static int parse_joint(bctx *c, size_t k, json_t *e)
{
    static const char *const keys[] = {"id", "section", "chainage_m", "coordinates", "joint"};
    ri_inventory *inv = c->inv;
    ri_inv_joint *j = &inv->joints[k];
    const char *sec = NULL;
    char ptr[PTR_LEN];
    j->org = *org_or(c, c->orgs->joints, k);
    snprintf(ptr, sizeof ptr, "/joints/%zu", k);
    if (!json_is_object(e)) {
        return ri_inv_fail(c->pb, &j->org, ptr, "", "a joint must be an object");
    }
    if (check_keys(c, &j->org, ptr, e, keys, 5) || want_id(c, &j->org, ptr, e, "id", &j->id) ||
        want_id(c, &j->org, ptr, e, "section", &sec)) {
        return -1;
    }
    size_t first = k;
    if (strmap_put(&c->joints, j->id, &first)) {
        return ri_inv_fail(c->pb, &j->org, ptr, "id",
                           "duplicate joint id \"%s\" (first at /joints/%zu)", j->id, first);
    }
    if (!strmap_get(&c->sections, sec, &j->section)) {
        return ri_inv_fail(c->pb, &j->org, ptr, "section", "unknown section id \"%s\"", sec);
    }
    ri_inv_section *s = &inv->sections[j->section];
    if (want_number(c, &j->org, ptr, e, "chainage_m", 1, -1e300, 1e300, &j->chainage_m)) {
        return -1;
    }
    if (j->chainage_m < 0.0 || j->chainage_m > s->length_m) {
        return ri_inv_fail(c->pb, &j->org, ptr, "chainage_m",
                           "chainage_m = %g m lies outside section \"%s\" (0 to %g m)",
                           j->chainage_m, s->id, s->length_m);
    }
    const json_t *xy = json_object_get(e, "coordinates");
    if (xy && !json_is_null(xy) && parse_coordinates(c, j, ptr, xy)) {
        return -1;
    }
    j->joint = json_object_get(e, "joint");
    if (!j->joint) {
        return ri_inv_fail(c->pb, &j->org, ptr, "joint", "missing required field joint");
    }
    if (check_joint_object(c, j, ptr)) {
        return -1;
    }
    j->key = ri_inv_canonical(j->joint);
    if (!j->key) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    j->case0 = inv->n_cases;
    inv->n_cases += s->n_traffic;
    s->n_joints++;
    return 0;
}

static int parse_joints(bctx *c, json_t *joints)
{
    ri_inventory *inv = c->inv;
    if (!json_is_array(joints) || json_array_size(joints) == 0) {
        return ri_inv_fail(c->pb, &c->json_org, "/joints", "",
                           "joints must be a non-empty array (an inventory with no joint "
                           "has nothing to rank)");
    }
    if (json_array_size(joints) > RI_INV_MAX_JOINTS) {
        return ri_inv_fail(c->pb, &c->json_org, "/joints", "",
                           "%zu joints: at most %d in one inventory", json_array_size(joints),
                           RI_INV_MAX_JOINTS);
    }
    inv->n_joints = json_array_size(joints);
    inv->joints = calloc(inv->n_joints, sizeof *inv->joints);
    if (!inv->joints || strmap_init(&c->joints, inv->n_joints)) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    for (size_t k = 0; k < inv->n_joints; k++) {
        if (parse_joint(c, k, json_array_get(joints, k))) {
            return -1;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- classes */

static json_t *class_template(const bctx *c, const ri_inv_section *s, const ri_inv_traffic *t)
{
    const ri_inv_train *tr = &c->inv->trains[t->train];
    json_t *veh = json_copy(tr->vehicle), *rad = json_object();
    json_t *o = json_pack("{s:o, s:{s:b}, s:O}", "vehicle", veh, "output", "history", 0,
                          "analysis", c->inv->analysis ? c->inv->analysis : json_object());
    if (!o || !rad || json_object_set_new(veh, "speed_kmh", json_real(t->speed_kmh))) {
        json_decref(o);
        json_decref(rad);
        return NULL;
    }
    if (!c->inv->analysis) {
        json_decref(json_object_get(o, "analysis")); /* the {} made above */
    }
    if (c->inv->solver) {
        json_object_set(o, "solver", c->inv->solver);
    }
    if (tr->wheel_rough) {
        json_object_set_new(rad, "wheel_roughness", json_string(tr->wheel_rough));
    }
    if (s->rail_rough) {
        json_object_set_new(rad, "rail_roughness", json_string(s->rail_rough));
    }
    if (s->track_type) {
        json_object_set_new(rad, "track_type", json_string(s->track_type));
    }
    json_object_set_new(o, "radiation", rad);
    if (s->track) {
        json_object_set(o, "track", s->track);
    }
    return o;
}

/* A problem of predict's parser for the class of s x t, told at the inventory's field. */
static int class_problem(bctx *c, const ri_inv_section *s, const ri_inv_traffic *t,
                         const ri_api_problem *cp)
{
    const ri_inv_train *tr = &c->inv->trains[t->train];
    const char *p = cp->pointer;
    char field[PTR_LEN];
    if (cp->status != 422) {
        *c->pb = *cp;
        return -1;
    }
    if (strcmp(p, "/vehicle/speed_kmh") == 0) {
        return t->speed_given
                   ? ri_inv_fail(c->pb, &t->org, t->ptr, "speed_kmh", "%s", cp->detail)
                   : ri_inv_fail(c->pb, &s->org, s->ptr, "speed_kmh", "%s", cp->detail);
    }
    if (strncmp(p, "/vehicle", 8) == 0 || strcmp(p, "/radiation/wheel_roughness") == 0) {
        snprintf(field, sizeof field, "vehicle%s",
                 strncmp(p, "/vehicle", 8) == 0 ? p + 8 : "/wheel_roughness");
        return ri_inv_fail(c->pb, &tr->org, tr->ptr, field, "%s", cp->detail);
    }
    if (strncmp(p, "/track", 6) == 0 || strncmp(p, "/radiation/", 11) == 0) {
        snprintf(field, sizeof field, "%s", strncmp(p, "/track", 6) == 0 ? p + 1 : p + 11);
        return ri_inv_fail(c->pb, &s->org, s->ptr, field, "%s", cp->detail);
    }
    return ri_inv_fail(c->pb, &c->json_org, p, "", "%s", cp->detail);
}

static int add_class(bctx *c, const ri_inv_section *s, ri_inv_traffic *t)
{
    ri_inventory *inv = c->inv;
    json_t *tmpl = class_template(c, s, t);
    char *key = tmpl ? ri_inv_canonical(tmpl) : NULL;
    if (!key) {
        json_decref(tmpl);
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    size_t idx = inv->n_ucls;
    if (strmap_put(&c->classes, key, &idx)) {
        t->ucls = idx;
        free(key);
        json_decref(tmpl);
        return 0;
    }
    ri_inv_class *u = &inv->ucls[inv->n_ucls++];
    u->tmpl = tmpl;
    u->key = key;
    u->speed_kmh = t->speed_kmh;
    t->ucls = idx;
    json_t *req = json_copy(tmpl);
    json_t *null_joint = json_pack("{s:s, s:f, s:f}", "type", "flat", "gap_mm", 0.0,
                                   "height_difference_mm", 0.0);
    ri_api_problem cp;
    memset(&cp, 0, sizeof cp);
    int rc = -1;
    if (req && null_joint && json_object_set(req, "joint", null_joint) == 0) {
        rc = ri_api_parse_json(req, &u->rq, &cp);
    } else {
        ri_api_fail(&cp, 500, "", "out of memory");
    }
    json_decref(req);
    json_decref(null_joint);
    return rc ? class_problem(c, s, t, &cp) : 0;
}

static int build_classes(bctx *c)
{
    ri_inventory *inv = c->inv;
    size_t n = 0;
    for (size_t i = 0; i < inv->n_sections; i++) {
        n += inv->sections[i].n_traffic;
    }
    inv->ucls = calloc(n ? n : 1, sizeof *inv->ucls);
    if (!inv->ucls || strmap_init(&c->classes, n)) {
        return ri_api_fail(c->pb, 500, "", "out of memory");
    }
    for (size_t i = 0; i < inv->n_sections; i++) {
        for (size_t t = 0; t < inv->sections[i].n_traffic; t++) {
            if (add_class(c, &inv->sections[i], &inv->sections[i].traffic[t])) {
                return -1;
            }
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- entry points */

static int build_all(bctx *c)
{
    static const char *const keys[] = {"trains",  "sections", "joints", "periods",
                                       "ranking", "analysis", "solver"};
    json_t *root = c->inv->root;
    if (!json_is_object(root)) {
        return ri_inv_fail(c->pb, &c->json_org, "", "",
                           "an inventory must be a JSON object {\"trains\", \"sections\", "
                           "\"joints\"} (got %s)",
                           ri_api_json_kind(root));
    }
    c->inv->analysis = json_object_get(root, "analysis");
    c->inv->solver = json_object_get(root, "solver");
    return check_keys(c, &c->json_org, "", root, keys, 7) ||
                   parse_periods(c, json_object_get(root, "periods")) ||
                   parse_ranking(c, json_object_get(root, "ranking")) ||
                   parse_trains(c, json_object_get(root, "trains")) ||
                   parse_sections(c, json_object_get(root, "sections")) ||
                   parse_joints(c, json_object_get(root, "joints")) || build_classes(c)
               ? -1
               : 0;
}

int ri_inv_build(json_t *root, char **names, size_t n_names, char ***headers, size_t *n_headers,
                 const ri_inv_origins *orgs, ri_inventory **out, ri_api_problem *pb)
{
    static const ri_inv_origins none = {NULL, NULL, NULL, NULL};
    ri_api_problem local;
    bctx c;
    memset(&c, 0, sizeof c);
    c.pb = pb ? pb : &local;
    memset(c.pb, 0, sizeof *c.pb);
    c.orgs = orgs ? orgs : &none;
    c.inv = calloc(1, sizeof *c.inv);
    *out = NULL;
    if (!c.inv) {
        json_decref(root);
        for (size_t k = 0; k < n_names; k++) {
            free(names[k]);
        }
        free((void *)names);
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    c.inv->root = root;
    c.inv->names = names;
    c.inv->n_names = n_names;
    c.inv->headers = headers;
    c.inv->n_headers = n_headers;
    c.inv->name = n_names ? names[0] : "inventory";
    c.json_org =
        (ri_inv_origin){RI_INV_SRC_JSON, orgs ? "inventory options" : c.inv->name, 0, NULL, 0};
    const int rc = build_all(&c);
    strmap_free(&c.trains);
    strmap_free(&c.sections);
    strmap_free(&c.joints);
    strmap_free(&c.classes);
    if (rc) {
        ri_inventory_free(&c.inv);
        return -1;
    }
    *out = c.inv;
    return 0;
}

static char **one_name(const char *name)
{
    char **names = malloc(sizeof *names);
    if (names) {
        names[0] = strdup(name ? name : "inventory.json");
        if (!names[0]) {
            free((void *)names);
            names = NULL;
        }
    }
    return names;
}

int ri_inventory_parse_json(json_t *root, const char *name, ri_inventory **out,
                            ri_api_problem *pb)
{
    if (!out) {
        return ri_api_fail(pb, 500, "", "ri_inventory_parse_json: out is NULL");
    }
    char **names = one_name(name);
    if (!names) {
        *out = NULL;
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    /* the inventory owns a copy: ids given as integers are rewritten as strings */
    json_t *copy = json_deep_copy(root);
    if (!copy && root) {
        free(names[0]);
        free((void *)names);
        *out = NULL;
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    return ri_inv_build(copy, names, 1, NULL, NULL, NULL, out, pb);
}

int ri_inventory_parse(const char *body, size_t len, const char *name, ri_inventory **out,
                       ri_api_problem *pb)
{
    json_error_t e;
    if (out) {
        *out = NULL;
    }
    if (!body || len == 0 || strspn(body, " \t\r\n") == len) {
        return ri_api_fail(pb, 422, "", "%s: the inventory is empty",
                           name ? name : "inventory");
    }
    json_t *root = json_loadb(body, len, JSON_REJECT_DUPLICATES, &e);
    if (!root) {
        ri_api_fail(pb, 400, "", "%s: %s", name ? name : "inventory", e.text);
        if (pb) {
            pb->line = e.line > 0 ? e.line : 1;
            pb->column = e.column > 0 ? e.column : 1;
        }
        return -1;
    }
    const int rc = ri_inventory_parse_json(root, name, out, pb);
    json_decref(root);
    return rc;
}

void ri_inventory_free(ri_inventory **p)
{
    if (!p || !*p) {
        return;
    }
    ri_inventory *inv = *p;
    for (size_t i = 0; inv->trains && i < inv->n_trains; i++) {
        json_decref(inv->trains[i].vehicle);
    }
    for (size_t i = 0; inv->sections && i < inv->n_sections; i++) {
        json_decref(inv->sections[i].track);
        json_decref(inv->sections[i].geometry);
        free(inv->sections[i].traffic);
    }
    for (size_t k = 0; inv->joints && k < inv->n_joints; k++) {
        free(inv->joints[k].key);
    }
    for (size_t u = 0; inv->ucls && u < inv->n_ucls; u++) {
        json_decref(inv->ucls[u].tmpl);
        free(inv->ucls[u].key);
        ri_request_free(&inv->ucls[u].rq);
    }
    for (size_t k = 0; k < inv->n_names; k++) {
        free(inv->names[k]);
        for (size_t h = 0; inv->headers && inv->headers[k] && h < inv->n_headers[k]; h++) {
            free(inv->headers[k][h]);
        }
        free(inv->headers ? (void *)inv->headers[k] : NULL);
    }
    free((void *)inv->names);
    free((void *)inv->headers);
    free(inv->n_headers);
    free(inv->trains);
    free(inv->sections);
    free(inv->joints);
    free(inv->ucls);
    json_decref(inv->root);
    free(inv);
    *p = NULL;
}

size_t ri_inventory_joint_count(const ri_inventory *inv)
{
    return inv ? inv->n_joints : 0;
}

size_t ri_inventory_case_count(const ri_inventory *inv)
{
    return inv ? inv->n_cases : 0;
}

size_t ri_inventory_section_count(const ri_inventory *inv)
{
    return inv ? inv->n_sections : 0;
}

int ri_inventory_has_geometry(const ri_inventory *inv)
{
    for (size_t s = 0; inv && s < inv->n_sections; s++) {
        if (inv->sections[s].geometry) {
            return 1;
        }
    }
    return 0;
}

ri_inventory_ranking ri_inventory_get_ranking(const ri_inventory *inv)
{
    return inv->ranking;
}

void ri_inventory_set_ranking(ri_inventory *inv, const ri_inventory_ranking *r)
{
    inv->ranking = *r;
}

int ri_inventory_parse_files(const ri_inventory_file *joints, const ri_inventory_file *sections,
                             const ri_inventory_file *traffic, json_t *options,
                             ri_inventory **out, ri_api_problem *pb)
{
    return ri_inv_from_files(joints, sections, traffic, options, out, pb);
}

char *ri_inventory_dump(const ri_inventory *inv, size_t *len)
{
    char *s = inv ? json_dumps(inv->root, JSON_COMPACT) : NULL;
    *len = s ? strlen(s) : 0;
    return s;
}

const char *ri_inventory_name(const ri_inventory *inv)
{
    return inv->name ? inv->name : "";
}
