/* encode.c — ri_api_dumps: the response serialiser shared by the CLI and the server.
 *
 * Design: one growable buffer, written in a single walk of the jansson tree, producing
 * exactly the bytes of json_dumps(v, JSON_COMPACT | JSON_REAL_PRECISION(10)) (the contract
 * of api.h: compact, keys in insertion order, reals with up to 10 significant digits), but
 * without printf per number: a history of 23 000 samples is mostly reals, and jansson's
 * snprintf("%.10g") took ~77 % of its encoding (issue 10).
 *
 * Reals (ri_api_format_real): the 10 significant digits of printf's %.10g (correctly
 * rounded, ties to even) are computed as round(|x| / 10^(e-9)) with one correctly rounded
 * operation by an exact power of ten (|e - 9| <= 22), or two below 1e-13 (down to
 * e - 9 = -44): the quotient (< 1e10) is within 2.2e-6 of the exact one, so the rounding
 * decision is exact whenever the fraction is further than 1e-5 from one half. Otherwise
 * (near a tie), for exponents outside that range and subnormals, the number goes through
 * snprintf (zero has its own fast path). The exponent comes from the bits of x, the digits
 * two at a time from a table. jansson's rewriting is then applied: ".0" appended to an
 * integer-looking mantissa, "+" and leading zeros removed from the exponent.
 * tests/unit/test_encode.c compares both paths on random and edge doubles and the whole
 * serialiser with json_dumps on the reference responses. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"
#include "encode.h"

#define MAX_DEPTH 2048 /* deeper trees are refused (jansson refuses cycles, not depth) */

/* ---------------------------------------------------------------- reals */

/* jansson's post-processing of printf's %.10g text s (length n, room for 2 more). */
static size_t jansson_fixup(char *s, size_t n)
{
    if (!memchr(s, '.', n) && !memchr(s, 'e', n)) {
        s[n++] = '.';
        s[n++] = '0';
        s[n] = '\0';
    }
    char *e = memchr(s, 'e', n);
    if (e) {
        char *start = e + 1, *end = e + 2;
        if (*start == '-') {
            start++;
        }
        while (*end == '0') {
            end++;
        }
        if (end != start) {
            memmove(start, end, n - (size_t)(end - s) + 1);
            n -= (size_t)(end - start);
        }
    }
    return n;
}

static size_t format_slow(double x, char out[32])
{
    const int n = snprintf(out, 30, "%.10g", x);
    return n > 0 ? jansson_fixup(out, (size_t)n) : 0;
}

/* 10^k for 0 <= k <= 22: exact doubles (5^22 < 2^53). */
static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* The 10 digits of round(|x| / 10^(e - 9)) into *q, adjusting e so that 1e9 <= q < 1e10.
 * One correctly rounded multiplication or division by an exact power of ten: the quotient
 * (< 1e10) is within 0.5 ulp <= 1.1e-6 of the exact one, so its integer part and the
 * rounding decision are exact unless the fraction is within TIE_GUARD of one half.
 * Returns 0, or -1 when the fast path cannot decide (then snprintf is used). */
#define TIE_GUARD 1e-5
static int ten_digits(double ax, int *e, unsigned long long *q)
{
    for (int attempt = 0; attempt < 4; attempt++) {
        const int k = *e - 9;
        if (k < -44 || k > 22) {
            return -1;
        }
        /* below 1e-13 (k < -22) two correctly rounded multiplications: within 2 ulp, 2.2e-6,
         * still far inside TIE_GUARD */
        const double v = k >= 0     ? ax / pow10_exact[k]
                         : k >= -22 ? ax * pow10_exact[-k]
                                    : ax * 1e22 * pow10_exact[-k - 22];
        if (v < 1e9) {
            (*e)--;
            continue;
        }
        if (v >= 1e10) {
            (*e)++;
            continue;
        }
        const unsigned long long fl = (unsigned long long)v; /* v > 0: truncation = floor */
        const double frac = v - (double)fl;
        if (fabs(frac - 0.5) < TIE_GUARD) {
            return -1; /* too close to a tie to decide here */
        }
        *q = fl + (frac > 0.5 ? 1ULL : 0ULL);
        if (*q == 10000000000ULL) {
            *q = 1000000000ULL;
            (*e)++;
        }
        return 0;
    }
    return -1;
}

/* "00" ... "99" */
static const char digit_pairs[201] = "00010203040506070809101112131415161718192021222324"
                                     "25262728293031323334353637383940414243444546474849"
                                     "50515253545556575859606162636465666768697071727374"
                                     "75767778798081828384858687888990919293949596979899";

/* The 10 digits of q (1e9 <= q < 1e10) into d, two at a time (32-bit arithmetic). */
static void put_digits(char d[10], unsigned long long q)
{
    unsigned hi = (unsigned)(q / 100000ULL), lo = (unsigned)(q % 100000ULL);
    d[0] = (char)('0' + hi / 10000u);
    d[5] = (char)('0' + lo / 10000u);
    hi %= 10000u;
    lo %= 10000u;
    memcpy(d + 1, digit_pairs + 2 * (size_t)(hi / 100u), 2);
    memcpy(d + 3, digit_pairs + 2 * (size_t)(hi % 100u), 2);
    memcpy(d + 6, digit_pairs + 2 * (size_t)(lo / 100u), 2);
    memcpy(d + 8, digit_pairs + 2 * (size_t)(lo % 100u), 2);
}

/* Appends the exponent of %g as jansson leaves it: e-5, e20. */
static size_t put_exponent(char *s, size_t n, int e)
{
    s[n++] = 'e';
    if (e < 0) {
        s[n++] = '-';
        e = -e;
    }
    char tmp[8];
    int m = 0;
    do {
        tmp[m++] = (char)('0' + e % 10);
        e /= 10;
    } while (e > 0);
    while (m > 0) {
        s[n++] = tmp[--m];
    }
    return n;
}

size_t ri_api_format_real(double x, char out[32])
{
    const double ax = fabs(x);
    if (x == 0.0) { /* frequent in histories (no force in the air, x_o before the joint) */
        const size_t n = signbit(x) ? 4 : 3;
        memcpy(out, signbit(x) ? "-0.0" : "0.0", n + 1);
        return n;
    }
    if (!(ax >= DBL_MIN) || !isfinite(x)) {
        return format_slow(x, out);
    }
    uint64_t bits;
    memcpy(&bits, &ax, sizeof bits);
    /* ax = m 2^be, 1/2 <= m < 1 (normal: ax >= DBL_MIN); e = floor((be - 1) lg 2) within
     * 1 (78913 / 2^18 = lg 2 - 8e-7), ten_digits corrects it */
    const int be = (int)((bits >> 52) & 0x7FF) - 1022, t = (be - 1) * 78913;
    int e = t >= 0 ? t / 262144 : -((-t + 262143) / 262144);
    unsigned long long q = 0;
    if (ten_digits(ax, &e, &q) < 0) {
        return format_slow(x, out);
    }
    char d[10];
    put_digits(d, q);
    int nd = 10;
    while (nd > 1 && d[nd - 1] == '0') {
        nd--; /* %g drops trailing zeros */
    }
    size_t n = 0;
    if (x < 0.0) {
        out[n++] = '-';
    }
    if (e < -4 || e >= 10) { /* %g's exponential form */
        out[n++] = d[0];
        if (nd > 1) {
            out[n++] = '.';
            memcpy(out + n, d + 1, (size_t)nd - 1);
            n += (size_t)nd - 1;
        }
        n = put_exponent(out, n, e);
    } else if (e >= 0) { /* d.ddd with e + 1 digits before the point */
        const int before = e + 1;
        for (int i = 0; i < before; i++) {
            out[n++] = '0';
            if (i < nd) {
                out[n - 1] = d[i];
            }
        }
        if (nd > before) {
            out[n++] = '.';
            memcpy(out + n, d + before, (size_t)(nd - before));
            n += (size_t)(nd - before);
        } else {
            out[n++] = '.'; /* jansson: a real keeps ".0" */
            out[n++] = '0';
        }
    } else { /* 0.000ddd */
        out[n++] = '0';
        out[n++] = '.';
        for (int i = 0; i < -e - 1; i++) {
            out[n++] = '0';
        }
        memcpy(out + n, d, (size_t)nd);
        n += (size_t)nd;
    }
    out[n] = '\0';
    return n;
}

/* ---------------------------------------------------------------- buffer */

typedef struct wbuf {
    char *p;
    size_t n, cap;
    int failed;
} wbuf;

static int grow(wbuf *b, size_t more)
{
    if (b->failed) {
        return -1;
    }
    if (b->n + more + 1 <= b->cap) {
        return 0;
    }
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->n + more + 1) {
        cap *= 2;
    }
    char *p = realloc(b->p, cap);
    if (!p) {
        b->failed = 1;
        return -1;
    }
    b->p = p;
    b->cap = cap;
    return 0;
}

static void put(wbuf *b, const char *s, size_t n)
{
    if (b->n + n < b->cap || grow(b, n) == 0) { /* the first test: no call, nearly always */
        memcpy(b->p + b->n, s, n);
        b->n += n;
    }
}

/* A real written straight into the buffer (no copy). */
static void put_real(wbuf *b, double x)
{
    if (b->n + 32 < b->cap || grow(b, 32) == 0) {
        b->n += ri_api_format_real(x, b->p + b->n);
    }
}

/* Length of the valid UTF-8 sequence at s (as jansson accepts: no overlongs, no
 * surrogates, <= U+10FFFF), or 0 if invalid. */
static size_t utf8_len(const unsigned char *s, size_t left)
{
    const unsigned c = s[0];
    size_t n = c < 0x80 ? 1 : (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : 4;
    if ((c >= 0x80 && c < 0xC2) || c > 0xF4 || n > left) {
        return 0;
    }
    unsigned long cp = n == 1 ? c : n == 2 ? (c & 0x1Fu) : n == 3 ? (c & 0x0Fu) : (c & 0x07u);
    for (size_t i = 1; i < n; i++) {
        if ((s[i] & 0xC0) != 0x80) {
            return 0;
        }
        cp = (cp << 6) | (s[i] & 0x3Fu);
    }
    const int overlong = (n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000);
    return (overlong || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) ? 0 : n;
}

/* A JSON string as jansson writes it without JSON_ENSURE_ASCII / JSON_ESCAPE_SLASH. */
static void put_string(wbuf *b, const char *str, size_t len)
{
    const unsigned char *s = (const unsigned char *)str;
    put(b, "\"", 1);
    size_t run = 0; /* start of the unescaped run */
    for (size_t i = 0; i < len && !b->failed;) {
        const size_t n = utf8_len(s + i, len - i);
        if (n == 0) {
            b->failed = 1; /* jansson's dump fails on invalid UTF-8 too */
            return;
        }
        const unsigned c = s[i];
        if (n == 1 && (c == '"' || c == '\\' || c < 0x20)) {
            put(b, str + run, i - run);
            char esc[8];
            const char *t = c == '"'    ? "\\\""
                            : c == '\\' ? "\\\\"
                            : c == '\b' ? "\\b"
                            : c == '\f' ? "\\f"
                            : c == '\n' ? "\\n"
                            : c == '\r' ? "\\r"
                            : c == '\t' ? "\\t"
                                        : NULL;
            if (!t) {
                snprintf(esc, sizeof esc, "\\u%04X", c);
                t = esc;
            }
            put(b, t, strlen(t));
            run = i + 1;
        }
        i += n;
    }
    put(b, str + run, len - run);
    put(b, "\"", 1);
}

static void put_value(wbuf *b, const json_t *v, int depth);

/* Part of the recursion of put_value, bounded by MAX_DEPTH. */
static void put_object(wbuf *b, const json_t *v, int depth) /* NOLINT(misc-no-recursion) */
{
    const char *k;
    json_t *x;
    int first = 1;
    put(b, "{", 1);
    json_object_foreach((json_t *)v, k, x)
    {
        if (!first) {
            put(b, ",", 1);
        }
        first = 0;
        put_string(b, k, strlen(k));
        put(b, ":", 1);
        put_value(b, x, depth + 1);
    }
    put(b, "}", 1);
}

/* Recursion bounded by MAX_DEPTH (the tree's nesting). */
static void put_value(wbuf *b, const json_t *v, int depth) /* NOLINT(misc-no-recursion) */
{
    char num[40];
    if (b->failed || depth > MAX_DEPTH || !v) {
        b->failed = 1;
        return;
    }
    switch (json_typeof(v)) {
    case JSON_OBJECT:
        put_object(b, v, depth);
        break;
    case JSON_ARRAY:
        put(b, "[", 1);
        for (size_t i = 0, n = json_array_size(v); i < n; i++) {
            if (i) {
                put(b, ",", 1);
            }
            put_value(b, json_array_get(v, i), depth + 1);
        }
        put(b, "]", 1);
        break;
    case JSON_STRING:
        put_string(b, json_string_value(v), json_string_length(v));
        break;
    case JSON_INTEGER:
        put(b, num,
            (size_t)snprintf(num, sizeof num, "%" JSON_INTEGER_FORMAT, json_integer_value(v)));
        break;
    case JSON_REAL:
        put_real(b, json_real_value(v));
        break;
    case JSON_TRUE:
        put(b, "true", 4);
        break;
    case JSON_FALSE:
        put(b, "false", 5);
        break;
    case JSON_NULL:
        put(b, "null", 4);
        break;
    }
}

char *ri_api_dumps(const json_t *v)
{
    if (!v || !(json_is_object(v) || json_is_array(v))) {
        return NULL; /* json_dumps without JSON_ENCODE_ANY: objects and arrays only */
    }
    wbuf b = {0};
    put_value(&b, v, 0);
    if (b.failed || grow(&b, 0) < 0) {
        free(b.p);
        return NULL;
    }
    b.p[b.n] = '\0';
    return b.p;
}
