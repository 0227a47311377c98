/* problem.c — RFC 9457 problems, JSON pointers, checked JSON building, serialisation.
 *
 * Design: every error path of the JSON layer goes through ri_api_fail(), which fills a
 * caller-owned ri_api_problem with a fixed title per status; the pointer is built with
 * RFC 6901 escaping. JSON output goes through the ri_jb_* helpers, which check every
 * jansson return and refuse non-finite numbers (jansson would silently drop the key). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "api_internal.h"

static const char *problem_title(int status)
{
    switch (status) {
    case 400:
        return "Malformed JSON";
    case 422:
        return "Invalid request";
    case 503:
        return "Computation cancelled";
    default:
        return "Computation failed";
    }
}

int ri_api_fail(ri_api_problem *pb, int status, const char *pointer, const char *fmt, ...)
{
    if (!pb) {
        return -1;
    }
    memset(pb, 0, sizeof *pb);
    pb->status = status;
    snprintf(pb->title, sizeof pb->title, "%s", problem_title(status));
    snprintf(pb->pointer, sizeof pb->pointer, "%s", pointer ? pointer : "");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(pb->detail, sizeof pb->detail, fmt, ap);
    va_end(ap);
    return -1;
}

/* Length of the valid UTF-8 sequence at s (1-4), or 0 if the bytes there are not one
 * (stray continuation, truncated, overlong, surrogate or beyond U+10FFFF). */
static size_t utf8_seq_len(const unsigned char *s)
{
    const unsigned char c = s[0];
    size_t n;
    unsigned lo = 0x80, hi = 0xBF; /* allowed range of the second byte */
    if (c < 0x80) {
        return 1;
    }
    if (c >= 0xC2 && c <= 0xDF) {
        n = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
        n = 3;
        lo = c == 0xE0 ? 0xA0 : 0x80;
        hi = c == 0xED ? 0x9F : 0xBF;
    } else if (c >= 0xF0 && c <= 0xF4) {
        n = 4;
        lo = c == 0xF0 ? 0x90 : 0x80;
        hi = c == 0xF4 ? 0x8F : 0xBF;
    } else {
        return 0;
    }
    if (s[1] < lo || s[1] > hi) {
        return 0;
    }
    for (size_t k = 2; k < n; k++) {
        if (s[k] < 0x80 || s[k] > 0xBF) {
            return 0;
        }
    }
    return n;
}

/* Copies the NUL-terminated in to out (size n), replacing every byte that does not start a
 * valid UTF-8 sequence by '?'. Problem texts quote user input and parser messages, which
 * may be cut inside a multi-byte character (jansson's error text, our fixed-size buffers);
 * jansson refuses invalid UTF-8, and a problem must always serialise. */
static const char *utf8_clean(const char *in, char *out, size_t n)
{
    const unsigned char *s = (const unsigned char *)in;
    size_t k = 0;
    while (*s && k + 1 < n) {
        size_t len = utf8_seq_len(s);
        if (len == 0 || k + len >= n) {
            out[k++] = '?';
            s++;
            continue;
        }
        memcpy(out + k, s, len);
        k += len;
        s += len;
    }
    out[k] = '\0';
    return out;
}

json_t *ri_api_problem_json(const ri_api_problem *pb)
{
    if (!pb) {
        return NULL;
    }
    json_t *o = json_object();
    ri_jb b = {0};
    if (!o) {
        return NULL;
    }
    char clean[sizeof pb->detail];
    ri_jb_str(&b, o, "type", "about:blank");
    ri_jb_str(&b, o, "title", utf8_clean(pb->title, clean, sizeof clean));
    ri_jb_int(&b, o, "status", pb->status);
    ri_jb_str(&b, o, "detail", utf8_clean(pb->detail, clean, sizeof clean));
    if (pb->pointer[0] || pb->status == 422) {
        ri_jb_str(&b, o, "field", utf8_clean(pb->pointer, clean, sizeof clean));
    }
    if (pb->line > 0) {
        ri_jb_int(&b, o, "line", pb->line);
        ri_jb_int(&b, o, "column", pb->column);
    }
    return ri_jb_finish(&b, o);
}

void ri_api_ptr_key(char *out, size_t n, const char *base, const char *key)
{
    size_t need = strlen(base) + 1 + strlen(key) + 1; /* "/", NUL */
    for (const char *c = key; *c; c++) {
        need += *c == '~' || *c == '/';
    }
    if (need > n) { /* never a cut pointer (it would name another field): the parent's */
        snprintf(out, n, "%s", strlen(base) < n ? base : "");
        return;
    }
    size_t k = (size_t)snprintf(out, n, "%s/", base);
    for (const char *c = key; *c && k + 3 < n; c++) {
        if (*c == '~' || *c == '/') {
            out[k++] = '~';
            out[k++] = *c == '~' ? '0' : '1';
        } else {
            out[k++] = *c;
        }
    }
    if (k < n) {
        out[k] = '\0';
    }
}

void ri_api_ptr_index(char *out, size_t n, const char *base, size_t i)
{
    int w = snprintf(out, n, "%s/%zu", base, i);
    if (w < 0 || (size_t)w >= n) {
        snprintf(out, n, "%s", strlen(base) < n ? base : "");
    }
}

void ri_jb_fail(ri_jb *b, int why, const char *key)
{
    if (!b->failed) {
        b->failed = why;
        snprintf(b->what, sizeof b->what, "%s", key ? key : "");
    }
}

void ri_jb_set(ri_jb *b, json_t *obj, const char *key, json_t *val)
{
    if (b->failed || !obj) {
        json_decref(val);
        return;
    }
    if (!val || json_object_set_new(obj, key, val) != 0) {
        ri_jb_fail(b, 1, key); /* set_new stole val even on failure */
    }
}

void ri_jb_num(ri_jb *b, json_t *obj, const char *key, double v)
{
    if (b->failed) {
        return;
    }
    if (!isfinite(v)) {
        ri_jb_fail(b, 2, key);
        return;
    }
    ri_jb_set(b, obj, key, json_real(v));
}

void ri_jb_int(ri_jb *b, json_t *obj, const char *key, long long v)
{
    if (!b->failed) {
        ri_jb_set(b, obj, key, json_integer((json_int_t)v));
    }
}

void ri_jb_bool(ri_jb *b, json_t *obj, const char *key, int v)
{
    if (!b->failed) {
        ri_jb_set(b, obj, key, json_boolean(v));
    }
}

void ri_jb_str(ri_jb *b, json_t *obj, const char *key, const char *s)
{
    if (!b->failed) {
        ri_jb_set(b, obj, key, json_string(s));
    }
}

void ri_jb_level(ri_jb *b, json_t *obj, const char *key, double v)
{
    if (isinf(v) && v < 0.0) {
        ri_jb_set(b, obj, key, json_null());
    } else {
        ri_jb_num(b, obj, key, v);
    }
}

json_t *ri_jb_levels(ri_jb *b, const char *key, const double *L, size_t lo, size_t hi)
{
    unsigned char zero[64] = {0};
    const size_t n = hi >= lo ? hi - lo + 1 : 0;
    if (n > sizeof zero) {
        ri_jb_fail(b, 1, key);
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        zero[i] = (unsigned char)(isinf(L[lo + i]) && L[lo + i] < 0.0);
    }
    return ri_jb_array(b, key, L + lo, n, 1.0, zero);
}

void ri_api_warn(ri_api_warnings *ws, const char *fmt, ...)
{
    if (ws->n < RI_API_MAX_WARNINGS) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(ws->w[ws->n++], sizeof ws->w[0], fmt, ap);
        va_end(ap);
    }
}

json_t *ri_jb_append(ri_jb *b, json_t *a, json_t *v)
{
    if (b->failed || !a) {
        json_decref(v);
        ri_jb_fail(b, 1, "array");
    } else if (json_array_append_new(a, v) != 0) {
        ri_jb_fail(b, 1, "array");
    }
    return a;
}

json_t *ri_jb_finish(ri_jb *b, json_t *o)
{
    if (b->failed) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *ri_jb_object(ri_jb *b)
{
    json_t *o = b->failed ? NULL : json_object();
    if (!o) {
        ri_jb_fail(b, 1, "object");
    }
    return o;
}

json_t *ri_jb_array(ri_jb *b, const char *key, const double *x, size_t n, double scale,
                    const unsigned char *skip)
{
    if (b->failed) {
        return NULL;
    }
    json_t *a = json_array();
    if (!a) {
        ri_jb_fail(b, 1, key);
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        json_t *v;
        if (skip && skip[i]) {
            v = json_null();
        } else {
            const double y = x[i] * scale;
            if (!isfinite(y)) {
                ri_jb_fail(b, 2, key);
                json_decref(a);
                return NULL;
            }
            v = json_real(y);
        }
        if (json_array_append_new(a, v) != 0) {
            ri_jb_fail(b, 1, key);
            json_decref(a);
            return NULL;
        }
    }
    return a;
}
