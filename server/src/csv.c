/* csv.c — flattening of result JSON into CSV tables (see csv.h). Numbers are printed
 * with 10 significant digits, as ri_api_dumps does, so CSV and JSON agree. */
#include "csv.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "strbuf.h"

#define MAX_COLS 256
#define PATH_LEN 160

typedef struct cols {
    char name[MAX_COLS][PATH_LEN];
    size_t n;
} cols;

static size_t col_index(cols *c, const char *name)
{
    for (size_t i = 0; i < c->n; i++) {
        if (strcmp(c->name[i], name) == 0) {
            return i;
        }
    }
    if (c->n == MAX_COLS) {
        return MAX_COLS;
    }
    snprintf(c->name[c->n], PATH_LEN, "%s", name);
    return c->n++;
}

static void join(char *out, const char *base, const char *key)
{
    snprintf(out, PATH_LEN, "%s%s%s", base, base[0] ? "." : "", key);
}

static int is_numeric_array(const json_t *a)
{
    size_t i;
    const json_t *v;
    if (!json_is_array(a) || json_array_size(a) == 0) {
        return 0;
    }
    json_array_foreach(a, i, v) if (!json_is_number(v) && !json_is_null(v))
    {
        return 0;
    }
    return 1;
}

static int is_object_array(const json_t *a)
{
    size_t i;
    const json_t *v;
    if (!json_is_array(a) || json_array_size(a) == 0) {
        return 0;
    }
    json_array_foreach(a, i, v) if (!json_is_object(v))
    {
        return 0;
    }
    return 1;
}

static int is_scalar_array(const json_t *a)
{
    size_t i;
    const json_t *v;
    if (!json_is_array(a)) {
        return 0;
    }
    json_array_foreach(a, i, v) if (json_is_array(v) || json_is_object(v))
    {
        return 0;
    }
    return 1;
}

static void put_field(rid_strbuf *b, const char *s)
{
    if (!strpbrk(s, ",\"\n\r")) {
        sb_puts(b, s);
        return;
    }
    sb_puts(b, "\"");
    for (const char *p = s; *p; p++) {
        if (*p == '"') {
            sb_puts(b, "\"");
        }
        sb_append(b, p, 1);
    }
    sb_puts(b, "\"");
}

static void put_scalar(rid_strbuf *b, const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_INTEGER:
        sb_printf(b, "%lld", (long long)json_integer_value(v));
        break;
    case JSON_REAL:
        sb_printf(b, "%.10g", json_real_value(v));
        break;
    case JSON_STRING:
        put_field(b, json_string_value(v));
        break;
    case JSON_TRUE:
        sb_puts(b, "true");
        break;
    case JSON_FALSE:
        sb_puts(b, "false");
        break;
    default:
        break; /* null: empty field */
    }
}

static void put_joined(rid_strbuf *b, const json_t *a)
{
    rid_strbuf t = {0};
    size_t i;
    const json_t *v;
    json_array_foreach(a, i, v)
    {
        if (i) {
            sb_puts(&t, "; ");
        }
        put_scalar(&t, v);
    }
    char *s = sb_take(&t, NULL);
    put_field(b, s ? s : "");
    free(s);
}

/* ---- table discovery ------------------------------------------------------------------ */

/* What walk() reports of one case, by dotted path. */
enum {
    K_SCALAR, /* a scalar, or an array of scalars (a column of "scalars") */
    K_GROUP,  /* an object with numeric arrays (its own long table; the case's own: "bands") */
    K_BAND_PART, /* a *_db object of band-long arrays: its arrays join "bands" */
    K_OBJECTS,   /* an array of objects: one row per element */
    K_RECORD,    /* an object of scalars only: one row per case */
    K_AXIS /* one axis X of an object with axes X_hz of different lengths: table <path>.X */
};
#define BANDS "bands"
#define BAND_SUFFIX "_db"
#define AXIS_SUFFIX "_hz"

typedef void (*visit_fn)(void *ctx, int kind, const char *path, const json_t *v);

/* Objects followed below a case (result documents nest < 6 deep); deeper ones are skipped. */
#define WALK_DEPTH 32

typedef struct walk_frame {
    const json_t *o;
    void *it; /* next member of o */
    int axes; /* o is split by its axes: its child objects are columns, not tables */
    char base[PATH_LEN];
} walk_frame;

static int is_series(const json_t *v)
{
    return is_numeric_array(v) && json_array_size(v) > 1;
}

/* The length of o's first numeric array (0: none), and whether all of them have it. */
static size_t series_len(const json_t *o, int *uniform)
{
    const char *key;
    const json_t *v;
    size_t n = 0;
    *uniform = 1;
    json_object_foreach((json_t *)o, key, v) if (is_series(v))
    {
        if (n && json_array_size(v) != n) {
            *uniform = 0;
        }
        n = n ? n : json_array_size(v);
    }
    return n;
}

static int only_scalars(const json_t *o)
{
    const char *key;
    const json_t *v;
    json_object_foreach((json_t *)o, key, v) if (json_is_array(v) || json_is_object(v))
    {
        return 0;
    }
    return json_object_size(o) > 0;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

/* The numeric arrays of o named X_hz are axes; o is split by them (one table per axis) when
 * it has two or more of different lengths (pass_by.sound_power: third_octave_hz, octave_hz). */
static int split_by_axes(const json_t *o)
{
    const char *key;
    const json_t *v;
    size_t n = 0, first = 0;
    int differ = 0;
    json_object_foreach((json_t *)o, key, v) if (is_series(v) && ends_with(key, AXIS_SUFFIX))
    {
        differ |= n > 0 && json_array_size(v) != first;
        first = n++ ? first : json_array_size(v);
    }
    return n >= 2 && differ;
}

/* Reports the table <base>.X of each axis X_hz of o. */
static void report_axes(const json_t *o, const char *base, visit_fn fn, void *ctx)
{
    const char *key;
    const json_t *v;
    json_object_foreach((json_t *)o, key, v) if (is_series(v) && ends_with(key, AXIS_SUFFIX))
    {
        char p[PATH_LEN];
        int w = snprintf(p, sizeof p, "%s.%.*s", base, (int)(strlen(key) - strlen(AXIS_SUFFIX)),
                         key);
        if (w > 0 && (size_t)w < sizeof p) {
            fn(ctx, K_AXIS, p, o);
        }
    }
}

/* Enters object o at path base (depth > 0 below the case) and reports what it is as a
 * table, before its members: columns then come in document order. */
static void walk_push(walk_frame *f, const json_t *o, const char *base, size_t band_len,
                      visit_fn fn, void *ctx)
{
    f->o = o;
    f->it = json_object_iter((json_t *)o);
    snprintf(f->base, PATH_LEN, "%s", base);
    f->axes = base[0] && split_by_axes(o);
    int uniform;
    size_t n = series_len(o, &uniform);
    if (f->axes) {
        report_axes(o, base, fn, ctx);
    } else if (!base[0]) {
        if (n) {
            fn(ctx, K_GROUP, BANDS, o);
        }
    } else if (n && uniform && n == band_len && ends_with(base, BAND_SUFFIX)) {
        fn(ctx, K_BAND_PART, base, o);
    } else if (n) {
        fn(ctx, K_GROUP, base, o);
    } else if (only_scalars(o)) {
        fn(ctx, K_RECORD, base, o);
    }
}

/* Depth first, members in document order. An explicit stack instead of recursion. */
static void walk(const json_t *root, visit_fn fn, void *ctx)
{
    walk_frame st[WALK_DEPTH];
    size_t top = 0;
    int uniform;
    size_t band_len = series_len(root, &uniform);
    walk_push(&st[0], root, "", band_len, fn, ctx);
    for (;;) {
        walk_frame *f = &st[top];
        if (!f->it) {
            if (top == 0) {
                return;
            }
            top--;
            continue;
        }
        const char *key = json_object_iter_key(f->it);
        const json_t *v = json_object_iter_value(f->it);
        f->it = json_object_iter_next((json_t *)f->o, f->it);
        char p[PATH_LEN];
        join(p, f->base, key);
        if (json_is_object(v)) {
            if (!f->axes && top + 1 < WALK_DEPTH) {
                top++;
                walk_push(&st[top], v, p, band_len, fn, ctx);
            }
        } else if (is_series(v)) {
            /* a column of its object's table */
        } else if (is_object_array(v)) {
            fn(ctx, K_OBJECTS, p, v);
        } else if (!json_is_array(v) || (json_array_size(v) > 0 && is_scalar_array(v))) {
            fn(ctx, K_SCALAR, p, v);
        }
    }
}

static void collect_tables(void *ctx, int kind, const char *path, const json_t *v)
{
    (void)v;
    if (kind != K_SCALAR && kind != K_BAND_PART) {
        col_index(ctx, path);
    }
}

/* ---- scalars table ---------------------------------------------------------------------- */

typedef struct scalar_ctx {
    cols *c;
    const json_t **row; /* NULL when only collecting names */
} scalar_ctx;

static void visit_scalar(void *ctx, int kind, const char *path, const json_t *v)
{
    scalar_ctx *s = ctx;
    if (kind != K_SCALAR) {
        return;
    }
    size_t k = col_index(s->c, path);
    if (s->row && k < MAX_COLS) {
        s->row[k] = v;
    }
}

static void put_header(rid_strbuf *b, const cols *c)
{
    sb_puts(b, "case");
    for (size_t k = 0; k < c->n; k++) {
        sb_puts(b, ",");
        put_field(b, c->name[k]);
    }
    sb_puts(b, "\n");
}

static void render_scalars(rid_strbuf *b, const json_t *cases, cols *c)
{
    const json_t *row[MAX_COLS];
    scalar_ctx s = {c, NULL};
    size_t i;
    const json_t *cs;
    json_array_foreach(cases, i, cs) walk(cs, visit_scalar, &s);
    put_header(b, c);
    s.row = row;
    json_array_foreach(cases, i, cs)
    {
        memset(row, 0, sizeof row);
        walk(cs, visit_scalar, &s);
        sb_printf(b, "%zu", i);
        for (size_t k = 0; k < c->n; k++) {
            sb_puts(b, ",");
            if (json_is_array(row[k])) { /* json_is_array(NULL) is 0 */
                put_joined(b, row[k]);
            } else if (row[k]) {
                put_scalar(b, row[k]);
            }
        }
        sb_puts(b, "\n");
    }
}

/* ---- the other tables (long format) ----------------------------------------------------- */

/* Table `name` in one case: its columns (added to c) and where their cells are. */
typedef struct table_src {
    const char *name;
    cols *c;
    int kind;                    /* K_GROUP (also "bands"), K_OBJECTS, K_RECORD; -1: absent */
    const json_t *obj;           /* K_OBJECTS: the array; K_RECORD: the object */
    const json_t *arr[MAX_COLS]; /* K_GROUP: the array of column k */
} table_src;

static void add_column(table_src *t, const char *prefix, const char *key, const json_t *arr)
{
    char p[PATH_LEN];
    join(p, prefix, key);
    size_t k = col_index(t->c, p);
    if (k < MAX_COLS) {
        t->arr[k] = arr;
    }
}

/* The columns of object o (borrowed): its numeric arrays (series) or its scalars. */
static void add_columns(table_src *t, const char *prefix, const json_t *o, int series)
{
    const char *key;
    const json_t *v;
    json_object_foreach((json_t *)o, key,
                        v) if (series ? is_series(v) : !json_is_array(v) && !json_is_object(v))
    {
        add_column(t, prefix, key, series ? v : NULL);
    }
}

/* Table <path>.X of an object o split by its axes: X_hz, then each child object's array X. */
static void add_axis_columns(table_src *t, const char *path, const json_t *o)
{
    const char *axis = strrchr(path, '.') ? strrchr(path, '.') + 1 : path;
    char hz[PATH_LEN];
    snprintf(hz, sizeof hz, "%s%s", axis, AXIS_SUFFIX);
    add_column(t, "", hz, json_object_get(o, hz));
    const char *key;
    const json_t *v;
    json_object_foreach((json_t *)o, key,
                        v) if (json_is_object(v) && is_series(json_object_get(v, axis)))
    {
        add_column(t, key, axis, json_object_get(v, axis));
    }
}

static void visit_table(void *ctx, int kind, const char *path, const json_t *v)
{
    table_src *t = ctx;
    if (kind == K_BAND_PART && strcmp(t->name, BANDS) == 0) {
        add_columns(t, path, v, 1); /* sound_power_db.wheel, ... */
        return;
    }
    if (kind == K_SCALAR || kind == K_BAND_PART || strcmp(path, t->name) != 0) {
        return;
    }
    t->kind = kind == K_AXIS ? K_GROUP : kind;
    t->obj = v;
    if (kind == K_AXIS) {
        add_axis_columns(t, path, v);
    } else if (kind == K_GROUP) {
        add_columns(t, "", v, 1);
    } else if (kind == K_RECORD) {
        add_columns(t, "", v, 0);
    } else {
        size_t i;
        const json_t *el;
        json_array_foreach(v, i, el) add_columns(t, "", el, 0);
    }
}

static void find_table(table_src *t, const json_t *cs)
{
    const char *name = t->name;
    cols *c = t->c;
    memset(t, 0, sizeof *t);
    t->name = name;
    t->c = c;
    t->kind = -1;
    walk(cs, visit_table, t);
}

static size_t table_rows(const table_src *t)
{
    if (t->kind == K_OBJECTS) {
        return json_array_size(t->obj);
    }
    if (t->kind == K_RECORD) {
        return 1;
    }
    size_t n = 0;
    for (size_t k = 0; k < t->c->n; k++) {
        size_t m = json_array_size(t->arr[k]);
        n = m > n ? m : n;
    }
    return n;
}

static const json_t *table_cell(const table_src *t, size_t k, size_t row)
{
    const char *col = t->c->name[k];
    if (t->kind == K_OBJECTS) {
        return json_object_get(json_array_get(t->obj, row), col);
    }
    if (t->kind == K_RECORD) {
        return json_object_get(t->obj, col);
    }
    return json_array_get(t->arr[k], row);
}

static void render_table(rid_strbuf *b, const json_t *cases, const char *name, cols *c)
{
    table_src *t = calloc(1, sizeof *t);
    size_t i;
    const json_t *cs;
    if (!t) {
        b->failed = 1;
        return;
    }
    t->name = name;
    t->c = c;
    json_array_foreach(cases, i, cs) find_table(t, cs);
    put_header(b, c);
    json_array_foreach(cases, i, cs)
    {
        find_table(t, cs);
        size_t n = t->kind < 0 ? 0 : table_rows(t);
        for (size_t r = 0; r < n; r++) {
            sb_printf(b, "%zu", i);
            for (size_t k = 0; k < c->n; k++) {
                const json_t *v = table_cell(t, k, r);
                sb_puts(b, ",");
                if (v) {
                    put_scalar(b, v);
                }
            }
            sb_puts(b, "\n");
        }
    }
    free(t);
}

char *rid_csv_render(const json_t *doc, const char *name, size_t *len, char *tables,
                     size_t tables_cap)
{
    const json_t *cases = json_object_get(doc, "cases");
    cols *t = calloc(1, sizeof *t), *c = calloc(1, sizeof *c);
    char *out = NULL;
    size_t i;
    const json_t *cs;
    if (tables_cap) {
        tables[0] = '\0';
    }
    if (!t || !c || !json_is_array(cases)) {
        goto done;
    }
    col_index(t, "scalars");
    json_array_foreach(cases, i, cs) walk(cs, collect_tables, t);
    size_t used = 0;
    for (size_t k = 0; k < t->n && tables_cap; k++) {
        int w = snprintf(tables + used, tables_cap - used, "%s%s", k ? "," : "", t->name[k]);
        if (w < 0 || (size_t)w >= tables_cap - used) {
            break;
        }
        used += (size_t)w;
    }
    size_t want = t->n;
    for (size_t k = 0; k < t->n; k++) {
        if (strcmp(t->name[k], name) == 0) {
            want = k;
        }
    }
    if (want == t->n) {
        goto done;
    }
    rid_strbuf b = {0};
    if (want == 0) {
        render_scalars(&b, cases, c);
    } else {
        render_table(&b, cases, name, c);
    }
    out = sb_take(&b, len);
done:
    free(t);
    free(c);
    return out;
}
