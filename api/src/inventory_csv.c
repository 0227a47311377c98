/* inventory_csv.c — the file inputs of an inventory (CSV or GeoJSON) -> its JSON form.
 *
 * Design: the files are only converted here; all validation of values happens once, on
 * the JSON form, in inventory_parse.c. What this module checks is the files' own shape:
 * a header naming known columns (documented in docs/inventory.md), comma separators and
 * decimal points (a ';' separated file or a decimal comma is refused with its file, row
 * and column), the same number of fields on every row, numbers where numbers belong, one
 * definition per train, and traffic only for sections that exist. Each element keeps its
 * origin (file, row, header) so that later messages still name the file, row and column.
 *
 *   joints.csv    id, section, chainage_m, x, y, type, gap_mm, height_difference_mm,
 *                 dip_depth_mm, dip_length_m, dip_angle_mrad, profile_x_m, profile_dip_mm
 *                 (a profile joint's points: numbers separated by spaces in one cell)
 *   sections.csv  id, length_m, speed_kmh, track, track_type, rail_roughness, geometry (WKT),
 *                 track.<group>.<key> (the twelve track parameters of predict)
 *   traffic.csv   section, train, day, evening, night, speed_kmh, vehicles,
 *                 axles_per_vehicle, wheel_roughness, and predict's vehicle fields */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "inventory_internal.h"

enum { F_JOINTS = 0, F_SECTIONS, F_TRAFFIC, F_COUNT };

typedef enum col_kind {
    COL_STRING = 0,
    COL_NUMBER,
    COL_NUMBERS /* a list in one cell, separated by spaces: "-0.3 -0.1 0.1 0.3" */
} col_kind;

typedef struct col_def {
    const char *name;
    col_kind kind;
    const char *dest; /* JSON member: "joint/gap_mm", "vehicle/static_load_kn", ... */
} col_def;

static const col_def joint_cols[] = {
    {"id", COL_STRING, "id"},
    {"section", COL_STRING, "section"},
    {"chainage_m", COL_NUMBER, "chainage_m"},
    {"x", COL_NUMBER, "x"},
    {"y", COL_NUMBER, "y"},
    {"type", COL_STRING, "joint/type"},
    {"gap_mm", COL_NUMBER, "joint/gap_mm"},
    {"height_difference_mm", COL_NUMBER, "joint/height_difference_mm"},
    {"dip_depth_mm", COL_NUMBER, "joint/dip_depth_mm"},
    {"dip_length_m", COL_NUMBER, "joint/dip_length_m"},
    {"dip_angle_mrad", COL_NUMBER, "joint/dip_angle_mrad"},
    {"profile_x_m", COL_NUMBERS, "joint/profile/x_m"},
    {"profile_dip_mm", COL_NUMBERS, "joint/profile/dip_mm"},
};

static const col_def section_cols[] = {
    {"id", COL_STRING, "id"},
    {"length_m", COL_NUMBER, "length_m"},
    {"speed_kmh", COL_NUMBER, "speed_kmh"},
    {"track", COL_STRING, "track/preset"},
    {"track_type", COL_STRING, "track_type"},
    {"rail_roughness", COL_STRING, "rail_roughness"},
    {"geometry", COL_STRING, "geometry"},
};

static const col_def traffic_cols[] = {
    {"section", COL_STRING, "section"},
    {"train", COL_STRING, "train"},
    {"day", COL_NUMBER, "day"},
    {"evening", COL_NUMBER, "evening"},
    {"night", COL_NUMBER, "night"},
    {"speed_kmh", COL_NUMBER, "speed_kmh"},
    {"vehicles", COL_NUMBER, "t/vehicles"},
    {"axles_per_vehicle", COL_NUMBER, "t/axles_per_vehicle"},
    {"wheel_roughness", COL_STRING, "t/vehicle/wheel_roughness"},
    {"static_load_kn", COL_NUMBER, "t/vehicle/static_load_kn"},
    {"unsprung_mass_kg", COL_NUMBER, "t/vehicle/unsprung_mass_kg"},
    {"wheel_radius_m", COL_NUMBER, "t/vehicle/wheel_radius_m"},
    {"wheel_stiffness_n_per_m", COL_NUMBER, "t/vehicle/wheel_stiffness_n_per_m"},
    {"wheel_damping_ns_per_m", COL_NUMBER, "t/vehicle/wheel_damping_ns_per_m"},
    {"hertz_constant_n_per_m1_5", COL_NUMBER, "t/vehicle/hertz_constant_n_per_m1_5"},
};

typedef struct file_def {
    const col_def *cols;
    size_t n_cols;
    const char *required[3];
} file_def;

static const file_def file_defs[F_COUNT] = {
    [F_JOINTS] = {joint_cols,
                  sizeof joint_cols / sizeof joint_cols[0],
                  {"id", "section", "chainage_m"}},
    [F_SECTIONS] = {section_cols,
                    sizeof section_cols / sizeof section_cols[0],
                    {"id", "length_m", "speed_kmh"}},
    [F_TRAFFIC] = {traffic_cols,
                   sizeof traffic_cols / sizeof traffic_cols[0],
                   {"section", "train", NULL}},
};

/* The conversion in progress. */
typedef struct cctx {
    ri_api_problem *pb;
    char **names;                 /* [F_COUNT], owned until handed to ri_inv_build */
    char ***headers;              /* [F_COUNT] */
    size_t *n_headers;            /* [F_COUNT] */
    const col_def **map[F_COUNT]; /* column -> definition (NULL: a track.* column) */
    json_t *root;
    json_t *sections; /* borrowed from root */
    ri_inv_origins orgs;
    ri_inv_origin **traffic_orgs; /* per section, in its traffic order */
    size_t *n_traffic_orgs;
    size_t n_sections_alloc;
} cctx;

/* ---------------------------------------------------------------- CSV reading */

typedef struct csv_reader {
    const char *p, *end;
    size_t line; /* 1-based line of the row being read */
} csv_reader;

typedef struct csv_row {
    char **f;
    size_t n, cap;
} csv_row;

static void row_clear(csv_row *r)
{
    for (size_t k = 0; k < r->n; k++) {
        free(r->f[k]);
    }
    r->n = 0;
}

static void row_free(csv_row *r)
{
    row_clear(r);
    free((void *)r->f);
    r->f = NULL;
    r->cap = 0;
}

static int row_push(csv_row *r, const char *s, size_t len)
{
    if (r->n == r->cap) {
        const size_t nc = r->cap ? 2 * r->cap : 16;
        char **nf = realloc((void *)r->f, nc * sizeof *nf);
        if (!nf) {
            return -1;
        }
        r->f = nf;
        r->cap = nc;
    }
    char *c = malloc(len + 1);
    if (!c) {
        return -1;
    }
    memcpy(c, s, len);
    c[len] = '\0';
    r->f[r->n++] = c;
    return 0;
}

/* One field starting at rd->p into buf (quotes removed). 1 at the end of the row, 0 if a
 * comma follows, -1 for an unterminated quote. */
static int read_field(csv_reader *rd, char *buf, size_t *len)
{
    *len = 0;
    const int quoted = rd->p < rd->end && *rd->p == '"';
    if (quoted) {
        rd->p++;
        for (;;) {
            if (rd->p >= rd->end) {
                return -1;
            }
            if (*rd->p == '"' && rd->p + 1 < rd->end && rd->p[1] == '"') {
                buf[(*len)++] = '"';
                rd->p += 2;
            } else if (*rd->p == '"') {
                rd->p++;
                break;
            } else {
                rd->line += *rd->p == '\n';
                buf[(*len)++] = *rd->p++;
            }
        }
    }
    while (rd->p < rd->end && *rd->p != ',' && *rd->p != '\n' && *rd->p != '\r') {
        buf[(*len)++] = *rd->p++;
    }
    if (rd->p < rd->end && *rd->p == ',') {
        rd->p++;
        return 0;
    }
    if (rd->p < rd->end && *rd->p == '\r') {
        rd->p++;
    }
    if (rd->p < rd->end && *rd->p == '\n') {
        rd->p++;
    }
    return 1;
}

/* The next non-empty row; 0 at the end of the data, 1 with a row, -1 on error. *line
 * receives the row's line. buf has room for the whole input. */
static int read_row(csv_reader *rd, csv_row *r, char *buf, size_t *line)
{
    row_clear(r);
    while (rd->p < rd->end && (*rd->p == '\n' || *rd->p == '\r')) {
        rd->line += *rd->p == '\n';
        rd->p++;
    }
    if (rd->p >= rd->end) {
        return 0;
    }
    *line = rd->line;
    for (;;) {
        size_t len = 0;
        const int st = read_field(rd, buf, &len);
        if (st < 0 || row_push(r, buf, len)) {
            return -1;
        }
        if (st == 1) {
            rd->line++;
            return 1;
        }
    }
}

/* ---------------------------------------------------------------- helpers */

static ri_inv_origin row_origin(const cctx *c, int file, size_t row)
{
    return (ri_inv_origin){RI_INV_SRC_CSV, c->names[file], row,
                           (const char *const *)c->headers[file], c->n_headers[file]};
}

static int oom(cctx *c)
{
    return ri_api_fail(c->pb, 500, "", "out of memory reading the inventory files");
}

/* Sets dest ("a/b/c", created as objects) in obj to v (stolen). */
static int set_path(json_t *obj, const char *dest, json_t *v)
{
    char part[128];
    const char *s = dest;
    for (const char *slash; v && (slash = strchr(s, '/')); s = slash + 1) {
        snprintf(part, sizeof part, "%.*s", (int)(slash - s), s);
        json_t *sub = json_object_get(obj, part);
        if (!sub) {
            sub = json_object();
            if (json_object_set_new(obj, part, sub)) {
                json_decref(v);
                return -1;
            }
        }
        obj = sub;
    }
    return v ? json_object_set_new(obj, s, v) : -1;
}

static int decimal_comma_text(const char *s)
{
    const char *comma = strchr(s, ',');
    if (!comma || comma == s) {
        return 0;
    }
    for (const char *p = s; *p; p++) {
        if (!strchr("+-0123456789,", *p)) {
            return 0;
        }
    }
    return strchr(comma + 1, ',') == NULL && comma[1] != '\0';
}

/* One number of a cell: the text up to *end (NUL or a space for a list). */
static int cell_number(cctx *c, const ri_inv_origin *org, const char *col, const char *text,
                       int list, json_t **out)
{
    if (decimal_comma_text(text)) {
        return ri_inv_fail(c->pb, org, "", col,
                           "\"%s\" has a decimal comma: write numbers with a decimal point",
                           text);
    }
    char *end;
    const double x = strtod(text, &end);
    while (*end == ' ' && !list) {
        end++;
    }
    if (end == text || *end || !isfinite(x)) {
        return ri_inv_fail(c->pb, org, "", col, "\"%s\" is not a number%s", text,
                           list ? " (a list is numbers separated by spaces)" : "");
    }
    *out = json_real(x);
    return *out ? 0 : oom(c);
}

/* A COL_NUMBERS cell: the numbers separated by spaces (or tabs) as an array. */
static int cell_list(cctx *c, const ri_inv_origin *org, const char *col, const char *text,
                     json_t **out)
{
    json_t *a = json_array();
    char item[128];
    for (const char *p = text; a && *p;) {
        const size_t skip = strspn(p, " \t"), n = strcspn(p + skip, " \t");
        json_t *v = NULL;
        p += skip;
        if (n == 0) {
            break;
        }
        snprintf(item, sizeof item, "%.*s", (int)n, p);
        p += n;
        if (cell_number(c, org, col, item, 1, &v) || json_array_append_new(a, v)) {
            json_decref(a);
            return -1;
        }
    }
    *out = a;
    return a ? 0 : oom(c);
}

/* The value of a cell (NULL for an empty one) or -1 with a problem. */
static int cell_value(cctx *c, const ri_inv_origin *org, const char *col, col_kind kind,
                      const char *text, json_t **out)
{
    *out = NULL;
    if (!*text) {
        return 0;
    }
    if (kind == COL_STRING) {
        *out = json_string(text);
        return *out ? 0 : oom(c);
    }
    return kind == COL_NUMBERS ? cell_list(c, org, col, text, out)
                               : cell_number(c, org, col, text, 0, out);
}

/* ---------------------------------------------------------------- headers */

static int is_track_column(const char *name)
{
    if (strncmp(name, "track.", 6) != 0) {
        return 0;
    }
    for (size_t k = 0; k < RI_API_N_TRACK_FIELDS; k++) {
        char full[128];
        snprintf(full, sizeof full, "track.%s.%s", ri_api_track_fields[k].group,
                 ri_api_track_fields[k].key);
        if (strcmp(full, name) == 0) {
            return 1;
        }
    }
    return 0;
}

static int read_header(cctx *c, int file, const csv_row *h, size_t line)
{
    const file_def *fd = &file_defs[file];
    const ri_inv_origin org = {RI_INV_SRC_CSV, c->names[file], line, NULL, 0};
    if (h->n == 1 && strchr(h->f[0], ';')) {
        return ri_inv_fail(c->pb, &org, "", "",
                           "the header is separated by ';': railimpact reads comma-separated "
                           "files with a decimal point");
    }
    c->headers[file] = calloc(h->n ? h->n : 1, sizeof(char *));
    c->map[file] = calloc(h->n ? h->n : 1, sizeof(col_def *));
    if (!c->headers[file] || !c->map[file]) {
        return oom(c);
    }
    for (size_t k = 0; k < h->n; k++) {
        c->headers[file][k] = strdup(h->f[k]);
        if (!c->headers[file][k]) {
            return oom(c);
        }
        c->n_headers[file] = k + 1;
        size_t d = 0;
        while (d < fd->n_cols && strcmp(fd->cols[d].name, h->f[k]) != 0) {
            d++;
        }
        for (size_t j = 0; j < k; j++) {
            if (strcmp(h->f[j], h->f[k]) == 0) {
                return ri_inv_fail(c->pb, &org, "", "", "column %s appears twice in the header",
                                   h->f[k]);
            }
        }
        if (d < fd->n_cols) {
            c->map[file][k] = &fd->cols[d];
        } else if (!(file == F_SECTIONS && is_track_column(h->f[k]))) {
            char list[768] = "";
            for (size_t a = 0; a < fd->n_cols; a++) {
                strncat(list, fd->cols[a].name, sizeof list - strlen(list) - 3);
                strncat(list, a + 1 < fd->n_cols ? ", " : "", sizeof list - strlen(list) - 1);
            }
            return ri_inv_fail(c->pb, &org, "", "", "unknown column \"%s\" (known: %s%s)",
                               h->f[k], list,
                               file == F_SECTIONS ? ", track.<group>.<key>" : "");
        }
    }
    for (size_t r = 0; r < 3 && fd->required[r]; r++) {
        size_t k = 0;
        while (k < h->n && strcmp(h->f[k], fd->required[r]) != 0) {
            k++;
        }
        if (k == h->n) {
            return ri_inv_fail(c->pb, &org, "", "", "the header has no column %s (required)",
                               fd->required[r]);
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- rows -> elements */

/* The row as a JSON object by the column destinations (t/...: the train definition). */
static int row_object(cctx *c, int file, const csv_row *r, const ri_inv_origin *org,
                      json_t **out)
{
    json_t *o = json_object();
    if (!o) {
        return oom(c);
    }
    for (size_t k = 0; k < r->n; k++) {
        const col_def *d = c->map[file][k];
        json_t *v;
        if (cell_value(c, org, c->headers[file][k], d ? d->kind : COL_NUMBER, r->f[k], &v)) {
            json_decref(o);
            return -1;
        }
        char track_dest[160];
        const char *dest = d ? d->dest : track_dest;
        if (!d) {
            snprintf(track_dest, sizeof track_dest, "%s", c->headers[file][k]);
            for (char *p = strchr(track_dest, '.'); p; p = strchr(p, '.')) {
                *p = '/';
            }
        }
        if (v && set_path(o, dest, v)) {
            json_decref(o);
            return oom(c);
        }
    }
    *out = o;
    return 0;
}

static int joint_row(cctx *c, json_t *o, const ri_inv_origin *org, json_t *joints)
{
    json_t *x = json_object_get(o, "x"), *y = json_object_get(o, "y");
    if ((x == NULL) != (y == NULL)) {
        return ri_inv_fail(c->pb, org, "", x ? "y" : "x", "give both x and y, or neither");
    }
    if (x && json_object_set_new(o, "coordinates", json_pack("[OO]", x, y))) {
        return oom(c);
    }
    json_object_del(o, "x");
    json_object_del(o, "y");
    return json_array_append(joints, o) ? oom(c) : 0;
}

static int section_row(cctx *c, json_t *o, json_t *sections)
{
    return json_array_append(sections, o) ? oom(c) : 0;
}

/* Grows the per-section origin lists of the traffic to n sections. */
static int traffic_orgs_grow(cctx *c, size_t n)
{
    if (n <= c->n_sections_alloc) {
        return 0;
    }
    /* NOLINTNEXTLINE(bugprone-sizeof-expression): an array of pointers */
    ri_inv_origin **a = realloc((void *)c->traffic_orgs, n * sizeof(ri_inv_origin *));
    size_t *b = a ? realloc(c->n_traffic_orgs, n * sizeof *b) : NULL;
    if (a) {
        c->traffic_orgs = a;
    }
    if (!b) {
        return oom(c);
    }
    c->n_traffic_orgs = b;
    for (size_t k = c->n_sections_alloc; k < n; k++) {
        c->traffic_orgs[k] = NULL;
        c->n_traffic_orgs[k] = 0;
    }
    c->n_sections_alloc = n;
    return 0;
}

static long section_index(const cctx *c, const char *id)
{
    size_t k;
    json_t *s;
    json_array_foreach(c->sections, k, s)
    {
        const json_t *v = json_object_get(s, "id");
        if (json_is_string(v) && strcmp(json_string_value(v), id) == 0) {
            return (long)k;
        }
    }
    return -1;
}

static int add_origin(cctx *c, ri_inv_origin **list, size_t n, const ri_inv_origin *org)
{
    ri_inv_origin *a = realloc(*list, (n + 1) * sizeof *a);
    if (!a) {
        return oom(c);
    }
    a[n] = *org;
    *list = a;
    return 0;
}

/* A train definition t (stolen) from a traffic row: the first defines the train, later
 * rows may repeat (not change) any of its fields. */
static int merge_train(cctx *c, const char *id, json_t *t, const ri_inv_origin *org,
                       json_t *trains)
{
    json_t *have = json_object_get(trains, id);
    if (!have) {
        const size_t n = json_object_size(trains);
        return json_object_set_new(trains, id, t) || add_origin(c, &c->orgs.trains, n, org)
                   ? oom(c)
                   : 0;
    }
    static const char *const keys[] = {"vehicles", "axles_per_vehicle"};
    for (size_t k = 0; k < 2; k++) {
        const json_t *a = json_object_get(have, keys[k]), *b = json_object_get(t, keys[k]);
        if (b && !json_equal(a, b)) {
            json_decref(t);
            return ri_inv_fail(c->pb, org, "", keys[k],
                               "train \"%s\" is defined with another %s in an earlier row", id,
                               keys[k]);
        }
    }
    const char *key;
    json_t *v;
    json_t *hv = json_object_get(have, "vehicle");
    json_object_foreach(json_object_get(t, "vehicle"), key, v)
    {
        if (!json_equal(json_object_get(hv, key), v)) {
            json_decref(t);
            return ri_inv_fail(c->pb, org, "", key,
                               "train \"%s\" is defined with another %s in an earlier row", id,
                               key);
        }
    }
    json_decref(t);
    return 0;
}

static int traffic_row(cctx *c, json_t *o, const ri_inv_origin *org, json_t *trains)
{
    const json_t *sec = json_object_get(o, "section"), *train = json_object_get(o, "train");
    if (!sec || !train) {
        return ri_inv_fail(c->pb, org, "", sec ? "train" : "section", "the %s is empty",
                           sec ? "train" : "section");
    }
    const long s = section_index(c, json_string_value(sec));
    if (s < 0) {
        return ri_inv_fail(c->pb, org, "", "section",
                           "traffic for a missing section \"%s\" (not in the sections file)",
                           json_string_value(sec));
    }
    json_t *t = json_object_get(o, "t");
    if (t) {
        json_incref(t);
        json_object_del(o, "t");
        if (merge_train(c, json_string_value(train), t, org, trains)) {
            return -1;
        }
    } else if (!json_object_get(trains, json_string_value(train))) {
        return ri_inv_fail(c->pb, org, "", "train",
                           "train \"%s\" is not defined: give vehicles, axles_per_vehicle and "
                           "the vehicle columns on its first row",
                           json_string_value(train));
    }
    json_object_del(o, "section");
    json_t *s_obj = json_array_get(c->sections, (size_t)s);
    json_t *list = json_object_get(s_obj, "traffic");
    if (!list) {
        list = json_array();
        if (json_object_set_new(s_obj, "traffic", list)) {
            return oom(c);
        }
    }
    if (traffic_orgs_grow(c, json_array_size(c->sections))) {
        return -1;
    }
    ri_inv_origin *a = realloc(c->traffic_orgs[s], (c->n_traffic_orgs[s] + 1) * sizeof *a);
    if (!a) {
        return oom(c);
    }
    c->traffic_orgs[s] = a;
    a[c->n_traffic_orgs[s]++] = *org;
    return json_array_append(list, o) ? oom(c) : 0;
}

static int csv_file(cctx *c, int file, const ri_inventory_file *f)
{
    csv_reader rd = {f->data, f->data + f->len, 1};
    csv_row r = {NULL, 0, 0};
    char *buf = malloc(f->len + 1);
    size_t line = 0, n = 0;
    int st = buf ? read_row(&rd, &r, buf, &line) : oom(c);
    const ri_inv_origin file_org = {RI_INV_SRC_CSV, c->names[file], 0, NULL, 0};
    if (st == 0) {
        st = ri_inv_fail(c->pb, &file_org, "", "", "the file is empty");
    } else if (st > 0) {
        st = read_header(c, file, &r, line);
    }
    json_t *trains = json_object_get(c->root, "trains");
    json_t *joints = json_object_get(c->root, "joints");
    while (st == 0) {
        const int got = read_row(&rd, &r, buf, &line);
        if (got <= 0) {
            st = got < 0 ? ri_inv_fail(c->pb, &file_org, "", "", "unterminated quote") : 0;
            if (got == 0 && n == 0) {
                st = ri_inv_fail(c->pb, &file_org, "", "", "the file has a header but no rows");
            }
            break;
        }
        const ri_inv_origin org = row_origin(c, file, line);
        if (r.n != c->n_headers[file]) {
            st = ri_inv_fail(c->pb, &org, "", "",
                             "the row has %zu fields but the header has %zu%s", r.n,
                             c->n_headers[file],
                             r.n > c->n_headers[file]
                                 ? " (a decimal comma such as 7,5 splits a number in two: "
                                   "write 7.5)"
                                 : "");
            break;
        }
        json_t *o = NULL;
        st = row_object(c, file, &r, &org, &o);
        if (st == 0 && file == F_JOINTS) {
            st = joint_row(c, o, &org, joints) || add_origin(c, &c->orgs.joints, n, &org);
        } else if (st == 0 && file == F_SECTIONS) {
            st = section_row(c, o, c->sections) || add_origin(c, &c->orgs.sections, n, &org);
        } else if (st == 0) {
            st = traffic_row(c, o, &org, trains);
        }
        json_decref(o);
        n++;
    }
    row_free(&r);
    free(buf);
    return st ? -1 : 0;
}

/* ---------------------------------------------------------------- GeoJSON */

static const char *const joint_props[] = {
    "type",           "gap_mm", "height_difference_mm", "dip_depth_mm", "dip_length_m",
    "dip_angle_mrad", "profile"};

static int geojson_joint(cctx *c, json_t *props, const json_t *geom, json_t *out)
{
    json_t *joint = json_object_get(props, "joint");
    if (!joint) {
        joint = json_object();
        for (size_t k = 0; joint && k < sizeof joint_props / sizeof joint_props[0]; k++) {
            json_t *v = json_object_get(props, joint_props[k]);
            if (v) {
                json_object_set(joint, joint_props[k], v);
                json_object_del(props, joint_props[k]);
            }
        }
        if (!joint || json_object_set_new(props, "joint", joint)) {
            return oom(c);
        }
    }
    const json_t *xy = json_object_get(geom, "coordinates");
    if (json_is_array(xy) && json_object_set(props, "coordinates", (json_t *)xy)) {
        return oom(c);
    }
    return json_array_append(out, props) ? oom(c) : 0;
}

static int geojson_file(cctx *c, int file, const ri_inventory_file *f)
{
    json_error_t e;
    const ri_inv_origin file_org = {RI_INV_SRC_GEOJSON, c->names[file], 0, NULL, 0};
    json_t *fc = json_loadb(f->data, f->len, JSON_REJECT_DUPLICATES, &e);
    const json_t *features = json_object_get(fc, "features");
    if (!fc) {
        return ri_inv_fail(c->pb, &file_org, "", "", "line %d, column %d: %s", e.line, e.column,
                           e.text);
    }
    if (!json_is_array(features) || json_array_size(features) == 0) {
        json_decref(fc);
        return ri_inv_fail(c->pb, &file_org, "", "",
                           "a GeoJSON input must be a FeatureCollection with at least one "
                           "feature");
    }
    int st = 0;
    size_t k;
    const json_t *ft;
    json_array_foreach(features, k, ft)
    {
        const ri_inv_origin org = {RI_INV_SRC_GEOJSON, c->names[file], k + 1, NULL, 0};
        json_t *props = json_deep_copy(json_object_get(ft, "properties"));
        const json_t *geom = json_object_get(ft, "geometry");
        if (!json_is_object(props)) {
            st = ri_inv_fail(c->pb, &org, "", "", "the feature has no properties object");
        } else if (file == F_JOINTS) {
            st = geojson_joint(c, props, geom, json_object_get(c->root, "joints")) ||
                 add_origin(c, &c->orgs.joints, k, &org);
        } else if (file == F_SECTIONS) {
            if (json_is_object(geom)) {
                json_object_set(props, "geometry", (json_t *)geom);
            }
            st = section_row(c, props, c->sections) ||
                 add_origin(c, &c->orgs.sections, k, &org) || traffic_orgs_grow(c, k + 1);
            const size_t nt = json_array_size(json_object_get(props, "traffic"));
            for (size_t t = 0; st == 0 && c->traffic_orgs && c->n_traffic_orgs && t < nt; t++) {
                st = add_origin(c, &c->traffic_orgs[k], c->n_traffic_orgs[k], &org);
                c->n_traffic_orgs[k]++;
            }
        } else {
            st = ri_inv_fail(c->pb, &org, "", "",
                             "traffic is read from CSV (or from the sections' \"traffic\" "
                             "property)");
        }
        json_decref(props);
        if (st) {
            break;
        }
    }
    json_decref(fc);
    return st ? -1 : 0;
}

static int read_file(cctx *c, int file, const ri_inventory_file *f)
{
    size_t k = 0;
    while (k < f->len && strchr(" \t\r\n", f->data[k])) {
        k++;
    }
    if (k == f->len) {
        const ri_inv_origin org = {RI_INV_SRC_CSV, c->names[file], 0, NULL, 0};
        return ri_inv_fail(c->pb, &org, "", "", "the file is empty");
    }
    return f->data[k] == '{' ? geojson_file(c, file, f) : csv_file(c, file, f);
}

/* ---------------------------------------------------------------- entry point */

static int flatten_traffic_orgs(cctx *c)
{
    size_t total = 0;
    for (size_t s = 0; s < c->n_sections_alloc; s++) {
        total += c->n_traffic_orgs[s];
    }
    c->orgs.traffic = calloc(total ? total : 1, sizeof *c->orgs.traffic);
    if (!c->orgs.traffic) {
        return oom(c);
    }
    size_t n = 0;
    for (size_t s = 0; s < c->n_sections_alloc; s++) {
        for (size_t t = 0; t < c->n_traffic_orgs[s]; t++) {
            c->orgs.traffic[n++] = c->traffic_orgs[s][t];
        }
    }
    return 0;
}

static int convert(cctx *c, const ri_inventory_file *files[F_COUNT], json_t *options)
{
    static const char *const opt_keys[] = {"trains", "periods", "ranking", "analysis",
                                           "solver"};
    c->root = json_pack("{s:{}, s:[], s:[]}", "trains", "sections", "joints");
    if (!c->root) {
        return oom(c);
    }
    c->sections = json_object_get(c->root, "sections");
    for (size_t k = 0; options && k < sizeof opt_keys / sizeof opt_keys[0]; k++) {
        json_t *v = json_object_get(options, opt_keys[k]);
        if (v && json_object_set_new(c->root, opt_keys[k], json_deep_copy(v))) {
            return oom(c);
        }
    }
    /* trains given with the options come first, from the options */
    const ri_inv_origin opt_org = {RI_INV_SRC_JSON, "inventory options", 0, NULL, 0};
    for (size_t k = 0; k < json_object_size(json_object_get(c->root, "trains")); k++) {
        if (add_origin(c, &c->orgs.trains, k, &opt_org)) {
            return -1;
        }
    }
    /* sections first: joints and traffic refer to them */
    if (read_file(c, F_SECTIONS, files[F_SECTIONS])) {
        return -1;
    }
    if (files[F_TRAFFIC] && files[F_TRAFFIC]->data &&
        read_file(c, F_TRAFFIC, files[F_TRAFFIC])) {
        return -1;
    }
    if (traffic_orgs_grow(c, json_array_size(c->sections)) || flatten_traffic_orgs(c)) {
        return -1;
    }
    return read_file(c, F_JOINTS, files[F_JOINTS]);
}

int ri_inv_from_files(const ri_inventory_file *joints, const ri_inventory_file *sections,
                      const ri_inventory_file *traffic, json_t *options, ri_inventory **out,
                      ri_api_problem *pb)
{
    const ri_inventory_file *files[F_COUNT] = {joints, sections, traffic};
    static const char *const defaults[F_COUNT] = {"joints.csv", "sections.csv", "traffic.csv"};
    cctx c;
    memset(&c, 0, sizeof c);
    c.pb = pb;
    *out = NULL;
    if (!joints || !sections) {
        return ri_api_fail(pb, 422, "", "an inventory from files needs joints and sections");
    }
    c.names = calloc(F_COUNT, sizeof *c.names);
    c.headers = calloc(F_COUNT, sizeof *c.headers);
    c.n_headers = calloc(F_COUNT, sizeof *c.n_headers);
    if (!c.names || !c.headers || !c.n_headers) {
        free((void *)c.names);
        free((void *)c.headers);
        free(c.n_headers);
        return oom(&c);
    }
    int rc = 0;
    for (int k = 0; rc == 0 && k < F_COUNT; k++) {
        const char *name = files[k] && files[k]->name ? files[k]->name : defaults[k];
        c.names[k] = strdup(name);
        rc = c.names[k] ? 0 : oom(&c);
    }
    rc = rc || convert(&c, files, options);
    for (size_t s = 0; s < c.n_sections_alloc; s++) {
        free(c.traffic_orgs[s]);
    }
    free((void *)c.traffic_orgs);
    free(c.n_traffic_orgs);
    for (int k = 0; k < F_COUNT; k++) {
        free((void *)c.map[k]);
    }
    if (rc == 0) {
        /* the origins point into the names and headers, which the inventory now owns */
        rc = ri_inv_build(c.root, c.names, F_COUNT, c.headers, c.n_headers, &c.orgs, out, pb);
        c.root = NULL;
        c.names = NULL;
        c.headers = NULL;
        c.n_headers = NULL;
    }
    free(c.orgs.joints);
    free(c.orgs.sections);
    free(c.orgs.traffic);
    free(c.orgs.trains);
    json_decref(c.root);
    for (int k = 0; c.names && k < F_COUNT; k++) {
        free(c.names[k]);
        for (size_t h = 0; c.headers && c.headers[k] && h < c.n_headers[k]; h++) {
            free(c.headers[k][h]);
        }
        free(c.headers ? (void *)c.headers[k] : NULL);
    }
    free((void *)c.names);
    free((void *)c.headers);
    free(c.n_headers);
    return rc ? -1 : 0;
}
