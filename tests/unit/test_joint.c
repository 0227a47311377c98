/* Joint geometry (section 2, Fig. 1): validation ranges and messages, the dipped/flat
 * surface formulae, and the PCHIP profile interpolation (knots reproduced, monotone data
 * give a monotone interpolant, C1 at knots, constant beyond the ends, sides separate). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "railimpact/joint.h"
#include "ri_test_util.h"

static ri_joint dipped(double w, double h, double d, double L)
{
    ri_joint j = {RI_JOINT_DIPPED, w, h, d, L, NULL, NULL, 0};
    return j;
}

/* the call fails with RI_ERR_INPUT and the message names `what` */
static void rejects(const ri_joint *j, const char *what)
{
    ri_error err;
    memset(&err, 0, sizeof err);
    assert_int_equal(ri_joint_check(j, &err), RI_ERR_INPUT);
    assert_int_equal(err.code, RI_ERR_INPUT);
    if (!strstr(err.msg, what)) {
        fail_msg("message \"%s\" does not name \"%s\"", err.msg, what);
    }
}

static void dipped_ranges(void **state)
{
    (void)state;
    ri_joint j = dipped(0.007, 0.002, 0.005, 0.5);
    assert_int_equal(ri_joint_check(&j, NULL), RI_OK);
    j.w = -1e-3;
    rejects(&j, "gap width w");
    j.w = 0.11;
    rejects(&j, "gap width w");
    j.w = NAN;
    rejects(&j, "gap width w");
    j = dipped(0.007, 0.021, 0.005, 0.5);
    rejects(&j, "height difference h");
    j.h = -0.021;
    rejects(&j, "height difference h");
    j = dipped(0.007, 0.002, 0.031, 0.5);
    rejects(&j, "dip depth d");
    rejects(&j, "physically sensible");
    j.d = -1e-4;
    rejects(&j, "dip depth d");
    j = dipped(0.007, 0.002, 0.005, 0.04);
    rejects(&j, "dip length L");
    j.L = 5.1;
    rejects(&j, "dip length L");
    j = dipped(0.1, 0.0, 0.005, 0.05); /* L must exceed w/2 */
    rejects(&j, "dip length L");
    j.L = 0.0501;
    assert_int_equal(ri_joint_check(&j, NULL), RI_OK);
    /* the limits themselves are accepted */
    const ri_joint edge[] = {dipped(0.0, 0.02, 0.03, 5.0), dipped(0.1, -0.02, 0.0, 0.06)};
    for (int i = 0; i < 2; i++) {
        assert_int_equal(ri_joint_check(&edge[i], NULL), RI_OK);
    }
    assert_int_equal(ri_joint_check(NULL, NULL), RI_ERR_NULL);
    j.type = (ri_joint_type)7;
    rejects(&j, "type");
}

static void flat_ignores_dip_fields(void **state)
{
    (void)state;
    const ri_joint j = {RI_JOINT_FLAT, 0.01, 0.002, 99.0, -1.0, NULL, NULL, 0};
    assert_int_equal(ri_joint_check(&j, NULL), RI_OK);
    double y;
    assert_int_equal(ri_joint_surface(&j, -0.2, &y), 0);
    assert_true(y == 0.0);
    assert_int_equal(ri_joint_surface(&j, 0.2, &y), 0);
    assert_true(y == -0.002);
    assert_int_equal(ri_joint_surface(&j, 0.0049, &y), 1); /* in the gap */
    assert_int_equal(ri_joint_surface(&j, 0.005, &y), 0);  /* the corner is rail */
}

/* y1 = d (1 - |z|/L)^2 before, y2 = -h + d (1 - |z|/L)^2 after, 0 / -h beyond L. */
static void dipped_surface_formula(void **state)
{
    (void)state;
    const double w = 0.007, h = 0.002, d = 0.01, L = 0.5;
    const ri_joint j = dipped(w, h, d, L);
    for (int i_z = 0, n_z = ri_test_grid_n(-0.8, 0.8, 1.3e-3, 1); i_z < n_z; i_z++) {
        const double z = -0.8 + 1.3e-3 * i_z;
        double y;
        const int rc = ri_joint_surface(&j, z, &y);
        if (fabs(z) < 0.5 * w) {
            assert_int_equal(rc, 1);
            continue;
        }
        assert_int_equal(rc, 0);
        const double q = fabs(z) < L ? 1.0 - fabs(z) / L : 0.0;
        assert_true(fabs(y - ((z > 0 ? -h : 0.0) + d * q * q)) < 1e-16);
    }
    /* the dip's depth extrapolates to d at z = 0 and its slope vanishes at |z| = L */
    double y0, y1;
    ri_joint_surface(&j, -0.5 * w, &y0);
    assert_true(fabs(y0 - d * (1 - 0.5 * w / L) * (1 - 0.5 * w / L)) < 1e-16);
    ri_joint_surface(&j, -L + 1e-4, &y1);
    assert_true(y1 < 1e-9 && y1 > 0.0);
}

static void profile_validation_names_problem(void **state)
{
    (void)state;
    double z[] = {-0.3, -0.1, -0.01, 0.01, 0.1, 0.3};
    double y[] = {0.0, 0.001, 0.002, 0.001, 0.0005, 0.0};
    ri_joint j = {RI_JOINT_PROFILE, 0.01, 0.0, 0.0, 0.0, z, y, 6};
    assert_int_equal(ri_joint_check(&j, NULL), RI_OK);
    z[2] = -0.2; /* unsorted */
    rejects(&j, "sorted strictly increasing");
    z[2] = -0.1; /* repeated */
    rejects(&j, "sorted strictly increasing");
    z[2] = -0.004; /* in the gap |z| < 5 mm */
    rejects(&j, "inside the gap");
    z[2] = -0.005; /* on the corner is fine */
    assert_int_equal(ri_joint_check(&j, NULL), RI_OK);
    z[2] = -0.01;
    const double z2[] = {-0.3, 0.01, 0.1, 0.3, 0.4}, y2[] = {0, 0, 0, 0, 0};
    ri_joint few = {RI_JOINT_PROFILE, 0.01, 0.0, 0.0, 0.0, z2, y2, 5};
    rejects(&few, "at least 2 points on each side");
    double v;
    assert_int_equal(ri_joint_surface(&few, -0.3, &v), 0); /* still evaluable */
    few.profile_z = z2 + 1;                                /* nothing before the gap */
    few.profile_n = 4;
    rejects(&few, "at least 2 points on each side");
    assert_int_equal(ri_joint_surface(&few, -0.3, &v), RI_ERR_INPUT);
    assert_int_equal(ri_joint_surface(&few, 0.1, NULL), RI_ERR_NULL);
    few.profile_z = z2;
    few.profile_n = 3;
    rejects(&few, "profile_n");
    y[1] = 0.06;
    rejects(&j, "|profile_y|");
    y[1] = NAN;
    rejects(&j, "finite");
    y[1] = 0.001;
    z[0] = -21.0;
    rejects(&j, "span");
    z[0] = -0.3;
    j.profile_n = RI_JOINT_PROFILE_N_MAX + 1;
    rejects(&j, "profile_n");
    j.profile_n = 6;
    j.profile_z = NULL;
    ri_error err;
    assert_int_equal(ri_joint_check(&j, &err), RI_ERR_NULL);
    assert_non_null(strstr(err.msg, "profile_z"));
}

/* Monotone data on each side: the interpolant passes through the knots, stays within
 * neighbouring values (no overshoot), is C1 at knots, constant beyond the ends and does
 * not mix the two sides. */
static void profile_pchip_properties(void **state)
{
    (void)state;
    const double z[] = {-0.6, -0.4, -0.25, -0.1, -0.05, -0.004, 0.004, 0.03, 0.2, 0.21, 0.5};
    const double y[] = {0.0,   0.0005, 0.002, 0.004,  0.0041, 0.006,
                        0.003, 0.0028, 0.001, 0.0009, -0.001};
    const size_t n = sizeof z / sizeof z[0];
    const ri_joint j = {RI_JOINT_PROFILE, 0.006, 0.0, 0.0, 0.0, z, y, n};
    assert_int_equal(ri_joint_check(&j, NULL), RI_OK);
    for (size_t k = 0; k < n; k++) {
        double v;
        assert_int_equal(ri_joint_surface(&j, z[k], &v), 0);
        assert_true(fabs(v - y[k]) < 1e-15);
    }
    for (size_t k = 0; k + 1 < n; k++) {
        if (z[k] < 0.0 && z[k + 1] > 0.0) {
            continue; /* the gap */
        }
        double prev = y[k];
        const double lo = fmin(y[k], y[k + 1]), hi = fmax(y[k], y[k + 1]);
        for (int i = 1; i < 200; i++) {
            double v;
            ri_joint_surface(&j, z[k] + (z[k + 1] - z[k]) * i / 200.0, &v);
            assert_true(v >= lo - 1e-15 && v <= hi + 1e-15);
            assert_true((y[k + 1] - y[k]) * (v - prev) >= -1e-18); /* monotone */
            prev = v;
        }
    }
    for (size_t k = 1; k + 1 < n; k++) { /* C1: one-sided difference quotients agree */
        if ((z[k] < 0.0) != (z[k + 1] < 0.0) || (z[k] < 0.0) != (z[k - 1] < 0.0)) {
            continue;
        }
        const double e = 1e-7;
        double a, b, c;
        ri_joint_surface(&j, z[k] - e, &a);
        ri_joint_surface(&j, z[k], &b);
        ri_joint_surface(&j, z[k] + e, &c);
        assert_true(fabs((b - a) / e - (c - b) / e) < 1e-4);
    }
    double v;
    ri_joint_surface(&j, -3.0, &v);
    assert_true(v == 0.0);
    ri_joint_surface(&j, 3.0, &v);
    assert_true(v == -0.001);
    ri_joint_surface(&j, -0.0035, &v); /* between the last point and the corner: held */
    assert_true(v == 0.006);
    ri_joint_surface(&j, 0.0035, &v);
    assert_true(v == 0.003);
    assert_int_equal(ri_joint_surface(&j, 0.0, &v), 1);
}

/* A profile of linear data (inner ends) and quadratic data: the shape-preserving end
 * formula is exact for quadratics, so a profile sampled from a dip reproduces it to
 * O(h^3) near the gap. */
static void profile_converges_to_dip(void **state)
{
    (void)state;
    const ri_joint jd = dipped(0.007, 0.002, 0.01, 0.5);
    double err[2];
    const int ns[2] = {51, 101};
    for (int q = 0; q < 2; q++) {
        double z[2 * 101], y[2 * 101];
        const int m = ns[q];
        for (int k = 0; k < m; k++) {
            z[k] = -0.5 + (0.5 - 0.0035) * k / (m - 1.0);
            z[2 * m - 1 - k] = -z[k];
            ri_joint_surface(&jd, z[k], &y[k]);
            ri_joint_surface(&jd, -z[k], &y[2 * m - 1 - k]);
        }
        const ri_joint jp = {RI_JOINT_PROFILE, 0.007, 0.0, 0.0, 0.0, z, y, (size_t)(2 * m)};
        err[q] = 0.0;
        for (int i_s = 0, n_s = ri_test_grid_n(-0.45, 0.45, 1e-4, 0); i_s < n_s; i_s++) {
            const double s = -0.45 + 1e-4 * i_s;
            double a, b;
            if (ri_joint_surface(&jd, s, &a) == 0) {
                ri_joint_surface(&jp, s, &b);
                err[q] = fmax(err[q], fabs(a - b));
            }
        }
    }
    /* halving the spacing cuts the error by at least 4 (PCHIP: O(h^2) to O(h^3)) */
    assert_true(err[1] < err[0] / 4.0);
    assert_true(err[1] < 1e-7);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(dipped_ranges),
        cmocka_unit_test(flat_ignores_dip_fields),
        cmocka_unit_test(dipped_surface_formula),
        cmocka_unit_test(profile_validation_names_problem),
        cmocka_unit_test(profile_pchip_properties),
        cmocka_unit_test(profile_converges_to_dip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
