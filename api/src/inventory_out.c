/* inventory_out.c — the outputs of an inventory run: ranked joints, sections, the
 * NoiseModelling LW_RAILWAY table, the summary, and the output directory.
 *
 * Design: every table is a sequence of flat JSON row objects (keys in column order) built
 * one at a time from the record file and the in-memory section spectra, then rendered as
 * CSV, as GeoJSON features or as a JSON array and written at once: a table is never held
 * whole in memory. The output directory's joints.geojson (the largest file) is written on
 * a second thread while the calling one writes the other files. The column names and units are
 * documented in docs/inventory.md; the LW_RAILWAY layout follows NoiseModelling (ID_SECTION,
 * THE_GEOM, DIR_ID, LWD50 ... LWN10000: commit 638c7df4 of
 * Universite-Gustave-Eiffel/NoiseModelling, 2022, noisemodelling-jdbc utils/MakeLWTable.java),
 * DIR_ID 1 being its rolling-noise source. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "encode.h"
#include "inventory_internal.h"

#define PERIOD_LETTERS "DEN"
#define PATH_LEN 1024
#define WKT_MAX ((size_t)64 * 1024)

static const char *const period_pct_keys[RI_INV_PERIODS] = {
    "share_day_pct", "share_evening_pct", "share_night_pct"};

/* ---------------------------------------------------------------- row building */

static void set_num(json_t *o, const char *key, double v)
{
    json_object_set_new(o, key, isfinite(v) ? json_real(v) : json_null());
}

static void set_level(json_t *o, const char *key, double v)
{
    json_object_set_new(o, key, json_real(isfinite(v) ? v : RI_INV_NO_SOURCE_DB));
}

static json_t *joint_base(const ri_inventory_result *r, size_t k)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_joint *j = &inv->joints[k];
    const ri_inventory_ranking *rk = &inv->ranking;
    const double *m = &r->metric[k * RI_RANK_METRIC_COUNT];
    json_t *o = json_object();
    if (!o) {
        return NULL;
    }
    json_object_set_new(o, "rank", json_integer((json_int_t)r->rank[k]));
    json_object_set_new(o, "joint_id", json_string(j->id));
    json_object_set_new(o, "section_id", json_string(inv->sections[j->section].id));
    set_num(o, "chainage_m", j->chainage_m);
    set_num(o, "x", j->has_xy ? j->xy[0] : NAN);
    set_num(o, "y", j->has_xy ? j->xy[1] : NAN);
    json_object_set_new(o, "rank_metric", json_string(ri_rank_metric_names[rk->metric]));
    set_num(o, "rank_metric_value", m[rk->metric]);
    json_object_set_new(o, "top_n", json_boolean(r->rank[k] <= rk->top_n));
    for (size_t a = 0; a < RI_RANK_METRIC_COUNT; a++) {
        char key[96];
        snprintf(key, sizeof key, "flag_%s", ri_rank_metric_names[a]);
        json_object_set_new(
            o, key,
            json_boolean(!isnan(rk->threshold[a]) && !isnan(m[a]) && m[a] >= rk->threshold[a]));
    }
    set_num(o, "peak_force_ratio_max", m[RI_RANK_PEAK_FORCE_RATIO]);
    set_num(o, "excess_over_rolling_dba_max", m[RI_RANK_EXCESS_DBA]);
    set_num(o, "lden_contribution_dba_per_m", m[RI_RANK_LDEN_DBA]);
    return o;
}

/* prefix + name in key (n bytes; truncated like snprintf), or name itself if no prefix. */
static const char *prefixed_key(char *key, size_t n, const char *prefix, size_t plen,
                                const char *name)
{
    if (plen == 0) {
        return name;
    }
    const size_t nlen = strlen(name);
    const size_t a = plen < n - 1 ? plen : n - 1;
    const size_t b = nlen < n - 1 - a ? nlen : n - 1 - a;
    memcpy(key, prefix, a);
    memcpy(key + a, name, b);
    key[a + b] = '\0';
    return key;
}

/* The per-train fields of record rec into o, each key prefixed by prefix. */
static void train_fields(const ri_inventory_result *r, const ri_inv_record *rec, json_t *o,
                         const char *prefix)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_joint *j = &inv->joints[rec->joint];
    const ri_inv_traffic *t = &inv->sections[j->section].traffic[rec->traffic];
    const ri_inv_train *tr = &inv->trains[t->train];
    const ri_inv_caseval *v = &rec->v;
    const double wheels = 2.0 * tr->axles * tr->vehicles; /* both rails are jointed */
    const double pass = v->lwa_wheel_dba + 10.0 * log10(v->window_s);
    char key[128];
    const size_t plen = strlen(prefix);
#define KEY(name) prefixed_key(key, sizeof key, prefix, plen, name)
    if (!*prefix) {
        json_object_set_new(o, "train", json_string(tr->id));
    }
    set_num(o, KEY("speed_kmh"), t->speed_kmh);
    set_num(o, KEY("peak_force_kn"), v->peak_force_kn);
    set_num(o, KEY("peak_force_ratio"), v->peak_force_ratio);
    set_num(o, KEY("contact_loss_ms"), 1e3 * v->contact_loss_s);
    set_num(o, KEY("window_s"), v->window_s);
    set_num(o, KEY("lwa_wheel_dba"), v->lwa_wheel_dba);
    set_num(o, KEY("lwa_pass_wheel_dba"), pass);
    set_num(o, KEY("lwa_pass_train_dba"), pass + 10.0 * log10(wheels));
    set_num(o, KEY("rolling_noise_dba"), v->rolling_dba);
    set_num(o, KEY("excess_over_rolling_dba"), v->lwa_wheel_dba - v->rolling_dba);
    for (size_t p = 0; p < RI_INV_PERIODS; p++) {
        const double tot = r->lwa[j->section][0][p];
        const double e = ri_inv_case_energy_a(r, rec, p);
        set_num(o, KEY(period_pct_keys[p]),
                isfinite(tot) ? 100.0 * e / pow(10.0, tot / 10.0) : NAN);
    }
    json_object_set_new(o, KEY("status"), json_string(v->not_settled ? "not_settled" : "ok"));
#undef KEY
}

/* ---------------------------------------------------------------- rendering */

typedef struct sink {
    FILE *f;
    ri_inventory_format fmt;
    size_t rows; /* written so far */
    int header;  /* CSV header written */
    int failed;
} sink;

static void csv_text(FILE *f, const char *s)
{
    if (!strpbrk(s, ",\"\r\n")) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"') {
            fputc('"', f);
        }
        fputc(*s, f);
    }
    fputc('"', f);
}

size_t ri_inv_format_g10(double x, char out[32])
{
    if (!isfinite(x)) {
        const int n = snprintf(out, 32, "%.10g", x);
        return n > 0 ? (size_t)n : 0;
    }
    /* jansson's text of x is printf's with ".0" after an integer-looking mantissa and the
     * exponent without "+" and leading zeros: undo both */
    char j[32];
    size_t n = ri_api_format_real(x, j);
    const char *e = memchr(j, 'e', n);
    if (!e) {
        n -= n >= 2 && j[n - 2] == '.' && j[n - 1] == '0' ? 2 : 0;
        memcpy(out, j, n);
        out[n] = '\0';
        return n;
    }
    const size_t m = (size_t)(e - j);
    const int neg = e[1] == '-';
    const char *d = e + 1 + neg;
    const size_t nd = n - (size_t)(d - j);
    memcpy(out, j, m);
    size_t k = m;
    out[k++] = 'e';
    out[k++] = neg ? '-' : '+';
    if (nd < 2) {
        out[k++] = '0';
    }
    memcpy(out + k, d, nd);
    k += nd;
    out[k] = '\0';
    return k;
}

static void csv_cell(FILE *f, const json_t *v)
{
    if (json_is_string(v)) {
        csv_text(f, json_string_value(v));
    } else if (json_is_integer(v)) {
        fprintf(f, "%lld", (long long)json_integer_value(v));
    } else if (json_is_real(v)) {
        char num[32];
        fwrite(num, 1, ri_inv_format_g10(json_real_value(v), num), f);
    } else if (json_is_boolean(v)) {
        fputs(json_is_true(v) ? "true" : "false", f);
    }
}

/* Writes row (stolen) to the sink; geometry (borrowed, may be NULL) for GeoJSON. */
static void emit(sink *s, json_t *row, const json_t *geometry)
{
    if (!row) {
        s->failed = 1;
        return;
    }
    const char *key;
    json_t *v;
    if (s->fmt == RI_INV_CSV) {
        size_t k = 0;
        if (!s->header) {
            json_object_foreach(row, key, v)
            {
                fputs(k++ ? "," : "", s->f);
                csv_text(s->f, key);
            }
            fputc('\n', s->f);
            s->header = 1;
            k = 0;
        }
        json_object_foreach(row, key, v)
        {
            fputs(k++ ? "," : "", s->f);
            csv_cell(s->f, v);
        }
        fputc('\n', s->f);
        json_decref(row);
    } else {
        json_t *item = row;
        if (s->fmt == RI_INV_GEOJSON) {
            item = json_pack("{s:s, s:O, s:o}", "type", "Feature", "geometry",
                             geometry ? (json_t *)geometry : json_null(), "properties", row);
        }
        char *text = item ? ri_api_dumps(item) : NULL;
        s->failed |= !text;
        fputs(s->rows ? ",\n" : "", s->f);
        fputs(text ? text : "", s->f);
        free(text);
        if (item != row) {
            json_decref(item);
        } else {
            json_decref(row);
        }
    }
    s->rows++;
}

static void sink_open(sink *s)
{
    if (s->fmt == RI_INV_GEOJSON) {
        fputs("{\"type\":\"FeatureCollection\",\"features\":[\n", s->f);
    } else if (s->fmt == RI_INV_JSON) {
        fputs("[\n", s->f);
    }
}

static void sink_close(sink *s)
{
    if (s->fmt == RI_INV_GEOJSON) {
        fputs("\n]}\n", s->f);
    } else if (s->fmt == RI_INV_JSON) {
        fputs("\n]\n", s->f);
    }
}

/* ---------------------------------------------------------------- tables */

static json_t *point_of(const ri_inv_joint *j)
{
    return j->has_xy
               ? json_pack("{s:s, s:[ff]}", "type", "Point", "coordinates", j->xy[0], j->xy[1])
               : NULL;
}

/* Joint k in the JSON form of the joints table: its columns and "trains": [...], one
 * object of train columns per traffic entry of its section. NULL when a record cannot be
 * read or memory runs out. */
static json_t *joint_json(const ri_inventory_result *r, size_t k)
{
    const ri_inv_joint *j = &r->inv->joints[k];
    const size_t n = r->inv->sections[j->section].n_traffic;
    json_t *item = joint_base(r, k), *list = json_array();
    if (!item || !list || json_object_set(item, "trains", list)) {
        json_decref(item);
        json_decref(list);
        return NULL;
    }
    json_decref(list); /* item holds it */
    for (size_t t = 0; t < n; t++) {
        ri_inv_record rec;
        json_t *o = json_object();
        if (!o || ri_inv_read_record(r, j->case0 + t, &rec) < 0) {
            json_decref(o);
            json_decref(item);
            return NULL;
        }
        train_fields(r, &rec, o, "");
        json_array_append_new(list, o);
    }
    return item;
}

static int joint_item(const ri_inventory_result *r, size_t k, sink *s)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_joint *j = &inv->joints[k];
    const size_t n = inv->sections[j->section].n_traffic;
    if (s->fmt == RI_INV_JSON) { /* the joint with "trains": [...] */
        json_t *item = joint_json(r, k);
        if (!item) {
            return -1;
        }
        emit(s, item, NULL);
        return 0;
    }
    /* CSV: a row per train type; GeoJSON: a feature per joint with the train fields
     * prefixed "<train>_" (flat properties for GIS) */
    json_t *item = s->fmt == RI_INV_GEOJSON ? joint_base(r, k) : NULL;
    for (size_t t = 0; t < n; t++) {
        ri_inv_record rec;
        if (ri_inv_read_record(r, j->case0 + t, &rec) < 0) {
            json_decref(item);
            return -1;
        }
        if (s->fmt == RI_INV_GEOJSON && item) {
            char prefix[RI_INV_MAX_ID + 2];
            const size_t tr = inv->sections[j->section].traffic[t].train;
            snprintf(prefix, sizeof prefix, "%s_", inv->trains[tr].id);
            train_fields(r, &rec, item, prefix);
        } else if (s->fmt == RI_INV_CSV) {
            json_t *row = joint_base(r, k);
            if (row) {
                train_fields(r, &rec, row, "");
            }
            emit(s, row, NULL);
        }
    }
    if (item) {
        json_t *pt = point_of(j);
        emit(s, item, pt);
        json_decref(pt);
    }
    return 0;
}

/* The cases of joint k: [{"train": {"id", "vehicles", "axles_per_vehicle"}, "request"}]. */
static json_t *joint_cases(const ri_inventory *inv, size_t k)
{
    const ri_inv_joint *j = &inv->joints[k];
    const ri_inv_section *sec = &inv->sections[j->section];
    json_t *a = json_array();
    for (size_t t = 0; a && t < sec->n_traffic; t++) {
        const ri_inv_train *tr = &inv->trains[sec->traffic[t].train];
        json_t *req = ri_inv_case_request(inv, j, t);
        json_t *o =
            req ? json_pack("{s:{s:s, s:f, s:f}, s:o}", "train", "id", tr->id, "vehicles",
                            tr->vehicles, "axles_per_vehicle", tr->axles, "request", req)
                : NULL;
        if (!o || json_array_append_new(a, o)) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

int ri_inventory_joint_cases(const ri_inventory_result *r, const char *joint_id, json_t **out,
                             ri_api_problem *pb)
{
    const ri_inventory *inv = r->inv;
    *out = NULL;
    for (size_t k = 0; k < inv->n_joints; k++) {
        if (strcmp(inv->joints[k].id, joint_id) != 0) {
            continue;
        }
        json_t *item = joint_json(r, k), *cases = joint_cases(inv, k);
        if (!item || !cases) {
            json_decref(item);
            json_decref(cases);
            return ri_api_fail(pb, 500, "", "out of memory or unreadable case records");
        }
        if (json_object_set_new(item, "cases", cases)) {
            json_decref(item);
            return ri_api_fail(pb, 500, "", "out of memory");
        }
        *out = item;
        return 0;
    }
    return ri_api_fail(pb, 404, "", "no joint \"%.*s\" in this inventory", RI_INV_MAX_ID,
                       joint_id);
}

static void band_key(char *key, size_t n, const char *prefix, size_t i)
{
    snprintf(key, n, "%s%g", prefix, ri_band_nominal(i));
}

static void section_rows(const ri_inventory_result *r, size_t si, sink *s)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_section *sec = &inv->sections[si];
    const double n_l = (double)sec->n_joints / sec->length_m;
    if (s->fmt == RI_INV_GEOJSON) {
        json_t *o = json_object();
        json_object_set_new(o, "section_id", json_string(sec->id));
        set_num(o, "length_m", sec->length_m);
        json_object_set_new(o, "joints", json_integer((json_int_t)sec->n_joints));
        set_num(o, "joint_density_per_m", n_l);
        for (size_t v = 0; v < RI_INV_VARIANTS; v++) {
            for (size_t p = 0; p < RI_INV_PERIODS; p++) {
                char key[96];
                snprintf(key, sizeof key, "lwa_dba_per_m_%s_%s", ri_inv_period_names[p],
                         ri_inv_variant_names[v]);
                set_num(o, key, r->lwa[si][v][p]);
            }
        }
        emit(s, o, sec->geometry);
        return;
    }
    for (size_t p = 0; p < RI_INV_PERIODS; p++) {
        for (size_t v = 0; v < RI_INV_VARIANTS; v++) {
            json_t *o = json_object();
            if (!o) {
                s->failed = 1;
                return;
            }
            json_object_set_new(o, "section_id", json_string(sec->id));
            json_object_set_new(o, "period", json_string(ri_inv_period_names[p]));
            json_object_set_new(o, "variant", json_string(ri_inv_variant_names[v]));
            set_num(o, "length_m", sec->length_m);
            json_object_set_new(o, "joints", json_integer((json_int_t)sec->n_joints));
            set_num(o, "joint_density_per_m", v == 0 ? n_l : v == 1 ? 0.0 : 0.01);
            set_num(o, "lwa_dba_per_m", r->lwa[si][v][p]);
            for (size_t i = 0; i < RI_BANDS_N; i++) {
                char key[48];
                snprintf(key, sizeof key, "lw_db_per_m_%ghz", ri_band_nominal(i));
                set_num(o, key, r->lw[si][v][p][i]);
            }
            emit(s, o, NULL);
        }
    }
}

/* "LINESTRING (x y, x y)" of a GeoJSON LineString. */
static void wkt_of(const json_t *g, char *out, size_t n)
{
    size_t len = (size_t)snprintf(out, n, "LINESTRING (");
    size_t k;
    const json_t *p;
    json_array_foreach(json_object_get(g, "coordinates"), k, p)
    {
        if (len < n) {
            len += (size_t)snprintf(out + len, n - len, "%s%.10g %.10g", k ? ", " : "",
                                    json_number_value(json_array_get(p, 0)),
                                    json_number_value(json_array_get(p, 1)));
        }
    }
    if (len < n) {
        snprintf(out + len, n - len, ")");
    }
}

static void lw_railway_row(const ri_inventory_result *r, size_t si, sink *s)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_section *sec = &inv->sections[si];
    json_t *o = json_object();
    if (!o) {
        s->failed = 1;
        return;
    }
    json_object_set_new(o, "ID_SECTION", json_string(sec->id));
    if (s->fmt != RI_INV_GEOJSON && ri_inventory_has_geometry(inv)) {
        char *wkt = malloc(WKT_MAX);
        if (wkt && sec->geometry) {
            wkt_of(sec->geometry, wkt, WKT_MAX);
        }
        json_object_set_new(o, "THE_GEOM", json_string(wkt && sec->geometry ? wkt : ""));
        free(wkt);
    }
    json_object_set_new(o, "DIR_ID", json_integer(1)); /* NoiseModelling: ROLLING */
    for (size_t p = 0; p < RI_INV_PERIODS; p++) {
        char prefix[8];
        snprintf(prefix, sizeof prefix, "LW%c", PERIOD_LETTERS[p]);
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            char key[32];
            band_key(key, sizeof key, prefix, i);
            set_level(o, key, r->lw[si][0][p][i]);
        }
    }
    emit(s, o, sec->geometry);
}

size_t ri_inventory_row_count(const ri_inventory_result *r, ri_inventory_table t)
{
    return t == RI_INV_JOINTS ? r->inv->n_joints : r->inv->n_sections;
}

int ri_inventory_write(const ri_inventory_result *r, ri_inventory_table t,
                       ri_inventory_format fmt, size_t offset, size_t limit, FILE *f,
                       ri_api_problem *pb)
{
    sink s = {.f = f, .fmt = fmt};
    const size_t n = ri_inventory_row_count(r, t);
    const size_t end = limit && offset + limit < n ? offset + limit : n;
    sink_open(&s);
    for (size_t a = offset; a < end && !s.failed; a++) {
        if (t == RI_INV_JOINTS) {
            s.failed |= joint_item(r, r->order[a], &s) != 0;
        } else if (t == RI_INV_SECTIONS) {
            section_rows(r, a, &s);
        } else {
            lw_railway_row(r, a, &s);
        }
    }
    sink_close(&s);
    if (s.failed || ferror(f)) {
        return ri_api_fail(pb, 500, "", "writing the inventory output failed (%s)",
                           ferror(f) ? "I/O error" : "out of memory or record read error");
    }
    return 0;
}

/* ---------------------------------------------------------------- summary */

/* [{"train", "speed_kmh", "day", "evening", "night"}] of section sec (trains per hour). */
static json_t *summary_traffic(const ri_inventory *inv, const ri_inv_section *sec)
{
    json_t *a = json_array();
    for (size_t t = 0; a && t < sec->n_traffic; t++) {
        const ri_inv_traffic *tf = &sec->traffic[t];
        json_t *o = json_object();
        json_object_set_new(o, "train", json_string(inv->trains[tf->train].id));
        set_num(o, "speed_kmh", tf->speed_kmh);
        for (size_t p = 0; p < RI_INV_PERIODS; p++) {
            set_num(o, ri_inv_period_names[p], tf->per_h[p]);
        }
        json_array_append_new(a, o);
    }
    return a;
}

static json_t *summary_sections(const ri_inventory_result *r)
{
    const ri_inventory *inv = r->inv;
    json_t *a = json_array();
    for (size_t si = 0; a && si < inv->n_sections; si++) {
        const ri_inv_section *sec = &inv->sections[si];
        json_t *o = json_object(), *lv = json_object();
        json_object_set_new(o, "section_id", json_string(sec->id));
        set_num(o, "length_m", sec->length_m);
        json_object_set_new(o, "joints", json_integer((json_int_t)sec->n_joints));
        set_num(o, "joint_density_per_m", (double)sec->n_joints / sec->length_m);
        set_num(o, "speed_kmh", sec->speed_kmh);
        json_object_set_new(o, "traffic", summary_traffic(inv, sec));
        for (size_t v = 0; v < RI_INV_VARIANTS; v++) {
            json_t *pv = json_object();
            for (size_t p = 0; p < RI_INV_PERIODS; p++) {
                set_num(pv, ri_inv_period_names[p], r->lwa[si][v][p]);
            }
            json_object_set_new(lv, ri_inv_variant_names[v], pv);
        }
        json_object_set_new(o, "lwa_dba_per_m", lv);
        json_array_append_new(a, o);
    }
    return a;
}

json_t *ri_inventory_summary(const ri_inventory_result *r)
{
    const ri_inventory *inv = r->inv;
    const ri_inventory_ranking *rk = &inv->ranking;
    const size_t asked = r->hits + r->computed;
    json_t *o = json_object(), *periods = json_object(), *rank = json_object();
    json_t *thr = json_object(), *top = json_array();
    if (!o || !periods || !rank || !thr || !top) {
        json_decref(o);
        json_decref(periods);
        json_decref(rank);
        json_decref(thr);
        json_decref(top);
        return NULL;
    }
    json_object_set_new(o, "inventory", json_string(inv->name));
    json_object_set_new(o, "joints", json_integer((json_int_t)inv->n_joints));
    json_object_set_new(o, "sections", json_integer((json_int_t)inv->n_sections));
    json_object_set_new(o, "train_types", json_integer((json_int_t)inv->n_trains));
    json_object_set_new(o, "cases", json_integer((json_int_t)inv->n_cases));
    json_object_set_new(o, "cases_computed", json_integer((json_int_t)r->computed));
    json_object_set_new(o, "cache_hits", json_integer((json_int_t)r->hits));
    set_num(o, "cache_hit_rate", asked ? (double)r->hits / (double)asked : 0.0);
    json_object_set_new(o, "threads", json_integer(r->threads));
    set_num(o, "elapsed_s", r->elapsed_s);
    for (size_t p = 0; p < RI_INV_PERIODS; p++) {
        json_object_set_new(periods, ri_inv_period_names[p],
                            json_pack("{s:f, s:f}", "start_h", inv->period_start_h[p], "hours",
                                      inv->period_h[p]));
    }
    json_object_set_new(o, "periods", periods);
    json_object_set_new(rank, "metric", json_string(ri_rank_metric_names[rk->metric]));
    json_object_set_new(rank, "top_n", json_integer((json_int_t)rk->top_n));
    for (size_t a = 0; a < RI_RANK_METRIC_COUNT; a++) {
        set_num(thr, ri_rank_metric_names[a], rk->threshold[a]);
    }
    json_object_set_new(rank, "thresholds", thr);
    json_object_set_new(o, "ranking", rank);
    for (size_t a = 0; a < rk->top_n && a < inv->n_joints; a++) {
        const size_t k = r->order[a];
        json_t *e = json_object();
        json_object_set_new(e, "rank", json_integer((json_int_t)a + 1));
        json_object_set_new(e, "joint_id", json_string(inv->joints[k].id));
        json_object_set_new(e, "section_id",
                            json_string(inv->sections[inv->joints[k].section].id));
        set_num(e, ri_rank_metric_names[rk->metric],
                r->metric[k * RI_RANK_METRIC_COUNT + rk->metric]);
        json_array_append_new(top, e);
    }
    json_object_set_new(o, "top", top);
    json_object_set_new(o, "section_levels", summary_sections(r));
    return o;
}

/* ---------------------------------------------------------------- the output directory */

typedef struct out_file {
    const char *name;
    ri_inventory_table table;
    ri_inventory_format fmt;
    int summary;
    char tmp[PATH_LEN];
} out_file;

static int write_one(const ri_inventory_result *r, const char *dir, out_file *of,
                     ri_api_problem *pb)
{
    snprintf(of->tmp, sizeof of->tmp, "%s/.%s.XXXXXX", dir, of->name);
    const int fd = mkstemp(of->tmp);
    FILE *f = fd >= 0 ? fdopen(fd, "w") : NULL;
    if (!f) {
        if (fd >= 0) {
            close(fd);
            unlink(of->tmp);
        }
        of->tmp[0] = '\0';
        return ri_api_fail(pb, 500, "", "cannot create a file in %s: %s", dir,
                           errno == EACCES ? "permission denied" : "I/O error");
    }
    int rc = 0;
    if (of->summary) {
        json_t *s = ri_inventory_summary(r);
        char *text = s ? ri_api_dumps(s) : NULL;
        rc = text && fputs(text, f) >= 0 && fputc('\n', f) != EOF
                 ? 0
                 : ri_api_fail(pb, 500, "", "writing %s failed", of->name);
        free(text);
        json_decref(s);
    } else {
        rc = ri_inventory_write(r, of->table, of->fmt, 0, 0, f, pb);
    }
    if (fflush(f) != 0 || fsync(fileno(f)) != 0) {
        rc = rc ? rc : ri_api_fail(pb, 500, "", "writing %s failed: I/O error", of->name);
    }
    fclose(f);
    return rc;
}

/* joints.geojson, the largest file, is written by a second thread while the calling one
 * writes the others (the result is only read: records through pread, new JSON per row). */
typedef struct write_job {
    const ri_inventory_result *r;
    const char *dir;
    out_file *of;
    ri_api_problem pb;
    int rc;
} write_job;

static void *write_thread(void *arg)
{
    write_job *w = arg;
    w->rc = write_one(w->r, w->dir, w->of, &w->pb);
    return NULL;
}

int ri_inventory_write_dir(const ri_inventory_result *r, const char *dir, ri_api_problem *pb)
{
    out_file files[] = {
        {"joints.csv", RI_INV_JOINTS, RI_INV_CSV, 0, ""},
        {"sections.csv", RI_INV_SECTIONS, RI_INV_CSV, 0, ""},
        {"lw_railway.csv", RI_INV_LW_RAILWAY, RI_INV_CSV, 0, ""},
        {"joints.geojson", RI_INV_JOINTS, RI_INV_GEOJSON, 0, ""},
        {"summary.json", RI_INV_JOINTS, RI_INV_JSON, 1, ""},
        {"lw_railway.geojson", RI_INV_LW_RAILWAY, RI_INV_GEOJSON, 0, ""},
    };
    const size_t n = ri_inventory_has_geometry(r->inv) ? 6 : 5;
    if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
        return ri_api_fail(pb, 500, "", "cannot create the output directory %s", dir);
    }
    enum { PARALLEL = 3 }; /* files[PARALLEL]: joints.geojson */
    write_job job = {r, dir, &files[PARALLEL], {0}, 0};
    pthread_t tid;
    const int threaded = pthread_create(&tid, NULL, write_thread, &job) == 0;
    int rc = 0;
    for (size_t k = 0; rc == 0 && k < n; k++) {
        if (k != PARALLEL || !threaded) {
            rc = write_one(r, dir, &files[k], pb);
        }
    }
    if (threaded) {
        pthread_join(tid, NULL);
        if (rc == 0 && job.rc != 0) {
            rc = job.rc;
            *pb = job.pb;
        }
    }
    for (size_t k = 0; k < n; k++) {
        char final[PATH_LEN];
        snprintf(final, sizeof final, "%s/%s", dir, files[k].name);
        if (files[k].tmp[0] && (rc || rename(files[k].tmp, final) != 0)) {
            unlink(files[k].tmp);
            rc = rc ? rc : ri_api_fail(pb, 500, "", "cannot rename into %s", final);
        }
    }
    return rc;
}
