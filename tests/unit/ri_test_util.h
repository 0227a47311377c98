/* ri_test_util.h — small helpers shared by the cmocka unit tests (header only, static
 * inline: each test program is one translation unit).
 *  - sampling grids with an integer counter (cert-flp30-c: a loop whose count depends on
 *    the rounding of an accumulated double is fragile): ri_test_grid_n / ri_test_geom_n;
 *  - ri_test_verbose: opt-in diagnostics from an environment variable;
 *  - ri_test_joint / ri_test_trajectory: a joint, and its trajectory (the test fails with
 *    the library's message if it cannot be built);
 *  - ri_test_read_file: a whole file, NUL-terminated;
 *  - ri_test_xorshift64: a seeded pseudo-random 64-bit sequence (Marsaglia's xorshift). */
#ifndef RI_TEST_UTIL_H
#define RI_TEST_UTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "railimpact/joint.h"

/* Number of points a + i h, i = 0, 1, ..., (h > 0) that are <= b (inclusive != 0) or < b
 * (inclusive == 0). The 1e-9 step fraction absorbs the rounding of (b - a) / h. */
static inline int ri_test_grid_n(double a, double b, double h, int inclusive)
{
    const double q = (b - a) / h;
    if (q < 0.0) {
        return 0;
    }
    return inclusive ? (int)floor(q + 1e-9) + 1 : (int)ceil(q - 1e-9);
}

/* Number of points a r^i, i = 0, 1, ..., (a > 0, r > 1) that are <= b or < b. */
static inline int ri_test_geom_n(double a, double b, double r, int inclusive)
{
    return ri_test_grid_n(0.0, log(b / a), log(r), inclusive);
}

/* 1 when the environment variable name is set (verbose output of a test). The tests are
 * single-threaded where they call it. */
static inline int ri_test_verbose(const char *name)
{
    return getenv(name) != NULL; /* NOLINT(concurrency-mt-unsafe): see above */
}

/* A joint of the given type and dimensions (m, as in ri_joint), without a profile. */
static inline ri_joint ri_test_joint(ri_joint_type type, double w, double h, double d, double L)
{
    const ri_joint j = {type, w, h, d, L, NULL, NULL, 0};
    return j;
}

/* The trajectory of joint j for wheel radius r (m); fails the test with the library's
 * message if it cannot be built. Owned by the caller (ri_trajectory_free). */
static inline ri_trajectory *ri_test_trajectory(const ri_joint *j, double r)
{
    ri_trajectory *t = NULL;
    ri_error err;
    const int rc = ri_trajectory_new(j, r, &t, &err);
    if (rc != RI_OK) {
        print_error("ri_trajectory_new: %s\n", err.msg);
    }
    assert_int_equal(rc, RI_OK);
    assert_non_null(t);
    return t;
}

/* The whole file at path, NUL-terminated, its length in *len; NULL if it cannot be read.
 * Owned by the caller (free). */
static inline char *ri_test_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    const long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) {
        buf[n] = '\0';
        *len = (size_t)n;
    }
    return buf;
}

/* The next value of the xorshift64 sequence of state *s (s != 0). */
static inline uint64_t ri_test_xorshift64(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

#endif
