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

/* Visits the scalars (kind 0), numeric-array groups (kind 1: the object's path) and
 * object arrays (kind 2) of one case. */
typedef void (*visit_fn)(void *ctx, int kind, const char *path, const json_t *v);

/* Objects followed below a case (result documents nest < 6 deep); deeper ones are skipped. */
#define WALK_DEPTH 32

typedef struct walk_frame {
    const json_t *o;
    void *it; /* next member of o */
    char base[PATH_LEN];
    int group; /* o has a numeric-array member */
} walk_frame;

static void walk_push(walk_frame *f, const json_t *o, const char *base)
{
    f->o = o;
    f->it = json_object_iter((json_t *)o);
    snprintf(f->base, PATH_LEN, "%s", base);
    f->group = 0;
}

/* Depth first, members in document order; an object's group is visited after its
 * members (this order is the column order). An explicit stack instead of recursion. */
static void walk(const json_t *root, visit_fn fn, void *ctx)
{
    walk_frame st[WALK_DEPTH];
    size_t top = 0;
    walk_push(&st[0], root, "");
    for (;;) {
        walk_frame *f = &st[top];
        if (!f->it) {
            if (f->group) {
                fn(ctx, 1, f->base[0] ? f->base : "case", f->o);
            }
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
            if (top + 1 < WALK_DEPTH) {
                walk_push(&st[++top], v, p);
            }
        } else if (is_numeric_array(v) && json_array_size(v) > 1) {
            f->group = 1;
        } else if (is_object_array(v)) {
            fn(ctx, 2, p, v);
        } else if (!json_is_array(v) || (json_array_size(v) > 0 && is_scalar_array(v))) {
            fn(ctx, 0, p, v);
        }
    }
}

static void collect_tables(void *ctx, int kind, const char *path, const json_t *v)
{
    (void)v;
    if (kind != 0) {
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
    if (kind != 0) {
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

/* ---- group tables (long format) --------------------------------------------------------- */

typedef struct find_ctx {
    const char *name;
    int kind;
    const json_t *found;
} find_ctx;

static void visit_find(void *ctx, int kind, const char *path, const json_t *v)
{
    find_ctx *f = ctx;
    if (kind != 0 && strcmp(path, f->name) == 0) {
        f->kind = kind;
        f->found = v;
    }
}

/* Columns of a numeric-array group (kind 1) or of an object array's elements (kind 2). */
static void group_columns(const json_t *g, int kind, cols *c)
{
    const char *key;
    const json_t *v;
    size_t i;
    if (kind == 1) {
        json_object_foreach((json_t *)g, key,
                            v) if (is_numeric_array(v) && json_array_size(v) > 1)
        {
            col_index(c, key);
        }
        return;
    }
    const json_t *el;
    json_array_foreach(g, i, el)
        json_object_foreach((json_t *)el, key, v) if (!json_is_array(v) && !json_is_object(v))
    {
        col_index(c, key);
    }
}

static size_t group_rows(const json_t *g, int kind, const cols *c)
{
    if (kind == 2) {
        return json_array_size(g);
    }
    size_t n = 0;
    for (size_t k = 0; k < c->n; k++) {
        size_t m = json_array_size(json_object_get(g, c->name[k]));
        n = m > n ? m : n;
    }
    return n;
}

static const json_t *group_cell(const json_t *g, int kind, const char *col, size_t row)
{
    if (kind == 2) {
        return json_object_get(json_array_get(g, row), col);
    }
    return json_array_get(json_object_get(g, col), row);
}

static void render_group(rid_strbuf *b, const json_t *cases, const char *name, cols *c)
{
    size_t i;
    const json_t *cs;
    json_array_foreach(cases, i, cs)
    {
        find_ctx f = {name, 0, NULL};
        walk(cs, visit_find, &f);
        if (f.found) {
            group_columns(f.found, f.kind, c);
        }
    }
    put_header(b, c);
    json_array_foreach(cases, i, cs)
    {
        find_ctx f = {name, 0, NULL};
        walk(cs, visit_find, &f);
        if (!f.found) {
            continue;
        }
        size_t n = group_rows(f.found, f.kind, c);
        for (size_t r = 0; r < n; r++) {
            sb_printf(b, "%zu", i);
            for (size_t k = 0; k < c->n; k++) {
                const json_t *v = group_cell(f.found, f.kind, c->name[k], r);
                sb_puts(b, ",");
                if (v) {
                    put_scalar(b, v);
                }
            }
            sb_puts(b, "\n");
        }
    }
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
        render_group(&b, cases, name, c);
    }
    out = sb_take(&b, len);
done:
    free(t);
    free(c);
    return out;
}
