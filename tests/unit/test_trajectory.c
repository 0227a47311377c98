/* Wheel-centre trajectory over a joint (section 2, eqs 1-4, Figs 2-4).
 *
 * References used here are independent of the library's algorithm:
 *  - closed forms per contact stage for dipped and flat joints (tangential contact, eq. 1
 *    in its exact form; pivoting about a corner, eqs 2-4), assembled into the exact
 *    envelope min(before-side, after-side) with the stage transitions solved by bisection;
 *  - a brute-force minimisation of y(s) + r - sqrt(r^2 - (s - z)^2) over a dense s grid
 *    with golden-section refinement, using only ri_joint_surface().
 * Run with RI_TRAJ_VERBOSE=1 to print the measured figures (thresholds, gap effect). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "railimpact/joint.h"
#include "ri_test_util.h"

#define R_WHEEL 0.46 /* Table 1 */
#define TOL 1e-9     /* target accuracy of x_o, m */

static int verbose(void)
{
    return ri_test_verbose("RI_TRAJ_VERBOSE");
}

static ri_joint dipped(double w, double h, double d, double L)
{
    return ri_test_joint(RI_JOINT_DIPPED, w, h, d, L);
}

static ri_joint flat(double w, double h)
{
    return ri_test_joint(RI_JOINT_FLAT, w, h, 0.0, 0.5);
}

static double kern(double u, double r)
{
    return u * u / (r + sqrt((r - u) * (r + u)));
}

static double xo(const ri_trajectory *t, double z)
{
    return ri_trajectory_eval(t, z, NULL, NULL);
}

/* ---------- closed forms for a dipped (or flat, d = 0) joint ---------- */

typedef struct cf {
    double w, h, d, L, r;
} cf;

static cf cf_of(const ri_joint *j, double r)
{
    cf c = {j->w, j->h, j->type == RI_JOINT_DIPPED ? j->d : 0.0, j->L, r};
    return c;
}

/* rail before (side 0) / after (side 1) the gap and its slope */
static double rail(const cf *c, int side, double s, double *slope)
{
    const double a = fabs(s), q = a < c->L ? 1.0 - a / c->L : 0.0;
    *slope = (side ? -2.0 : 2.0) * c->d * q / c->L;
    return (side ? -c->h : 0.0) + c->d * q * q;
}

/* eq. (1), exact: the circle tangent to the rail at s has its centre at
 * z_o = s + r sin(theta), x_o = y(s) + r (1 - cos theta), tan(theta) = y'(s). */
static double tangent_z(const cf *c, int side, double s, double *x)
{
    double yp;
    const double y = rail(c, side, s, &yp), th = atan(yp);
    if (x) {
        *x = y + c->r * (1.0 - cos(th));
    }
    return s + c->r * sin(th);
}

/* eqs (2)-(4): pivoting about the corner of one side */
static double corner_arc(const cf *c, int side, double z)
{
    const double zc = side ? 0.5 * c->w : -0.5 * c->w;
    double yp;
    return rail(c, side, zc, &yp) + kern(z - zc, c->r);
}

/* The envelope of one side: tangential where the tangent point lies on the rail,
 * else the corner arc. stage: 0 tangential, 1 corner. */
static double side_env(const cf *c, int side, double z, int *stage)
{
    const double zc = side ? 0.5 * c->w : -0.5 * c->w;
    const double Zc = tangent_z(c, side, zc, NULL);
    if (side ? z < Zc : z > Zc) {
        *stage = 1;
        return corner_arc(c, side, z);
    }
    double lo = side ? zc : z - c->r, hi = side ? z + c->r : zc; /* Z(s) increases with s */
    for (int it = 0; it < 200; it++) {
        const double mid = 0.5 * (lo + hi);
        if (tangent_z(c, side, mid, NULL) < z) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    double x;
    tangent_z(c, side, 0.5 * (lo + hi), &x);
    *stage = 0;
    return x;
}

static double cf_env(const cf *c, double z)
{
    int s0, s1;
    return fmin(side_env(c, 0, z, &s0), side_env(c, 1, z, &s1));
}

/* Where the contact jumps from the side before to the side after; the stages there. */
static double cf_kink(const cf *c, int *stage_before, int *stage_after)
{
    double lo = -0.5 * c->w - 0.2, hi = 0.5 * c->w + 0.2;
    for (int it = 0; it < 200; it++) {
        const double mid = 0.5 * (lo + hi);
        int a, b;
        if (side_env(c, 0, mid, &a) < side_env(c, 1, mid, &b)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    const double zk = 0.5 * (lo + hi);
    side_env(c, 0, zk, stage_before);
    side_env(c, 1, zk, stage_after);
    return zk;
}

static const char *situation(int stage_before, int stage_after)
{
    if (!stage_before && !stage_after) {
        return "(a) tangential on both rails";
    }
    if (stage_before && stage_after) {
        return "(c) both corners";
    }
    return "(b) tangential on one rail, pivot about the other's corner";
}

/* ---------- brute force on the surface ---------- */

static double g_at(const ri_joint *j, double r, double z, double s)
{
    double y;
    return ri_joint_surface(j, s, &y) == 0 ? y + kern(s - z, r) : INFINITY;
}

/* golden section on [lo, hi] */
static double golden(const ri_joint *j, double r, double z, double lo, double hi, double *s)
{
    for (int it = 0; it < 120; it++) {
        const double m1 = hi - 0.6180339887498949 * (hi - lo);
        const double m2 = lo + 0.6180339887498949 * (hi - lo);
        if (g_at(j, r, z, m1) < g_at(j, r, z, m2)) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    *s = 0.5 * (lo + hi);
    return g_at(j, r, z, *s);
}

/* dense scan of [a, b], then golden refinement around the four lowest discrete minima */
static double brute_side(const ri_joint *j, double r, double z, double a, double b,
                         double *s_best)
{
    enum { K = 4 };
    const double step = 5e-5;
    double kv[K], ks[K];
    for (int q = 0; q < K; q++) {
        kv[q] = INFINITY;
        ks[q] = a;
    }
    const int n = (int)ceil((b - a) / step);
    double gm = INFINITY, g0 = INFINITY, s0 = a;
    for (int i = 0; i <= n + 1; i++) {
        const double s = i >= n ? b : a + (b - a) * i / n;
        const double g = i <= n && fabs(s - z) < r ? g_at(j, r, z, s) : INFINITY;
        if (g0 <= gm && g0 <= g && g0 < kv[K - 1]) { /* s0 is a discrete local minimum */
            int q = K - 1;
            while (q > 0 && kv[q - 1] > g0) {
                kv[q] = kv[q - 1];
                ks[q] = ks[q - 1];
                q--;
            }
            kv[q] = g0;
            ks[q] = s0;
        }
        gm = g0;
        g0 = g;
        s0 = s;
    }
    double best = INFINITY;
    for (int q = 0; q < K && isfinite(kv[q]); q++) {
        double s;
        const double v = golden(j, r, z, fmax(a, ks[q] - step), fmin(b, ks[q] + step), &s);
        if (fmin(v, kv[q]) < best) {
            best = fmin(v, kv[q]);
            *s_best = v < kv[q] ? s : ks[q];
        }
    }
    return best;
}

/* min over the supported s within |s - z| <= W */
static double brute(const ri_joint *j, double r, double W, double z, double *s_best)
{
    double sa = 0.0, sb = 0.0;
    const double a = z - W, b = z + W;
    double xa = INFINITY, xb = INFINITY;
    if (a <= -0.5 * j->w) {
        xa = brute_side(j, r, z, a, fmin(b, -0.5 * j->w), &sa);
    }
    if (b >= 0.5 * j->w) {
        xb = brute_side(j, r, z, fmax(a, 0.5 * j->w), b, &sb);
    }
    *s_best = xa <= xb ? sa : sb;
    return fmin(xa, xb);
}

static double window(double dy, double w, double r)
{
    return sqrt(2.0 * r * (dy + kern(0.5 * w, r))) + 2e-3;
}

/* ---------- tests ---------- */

/* (a): for a rail point s with slope y'(s), the exact eq. (1) centre lies on the envelope,
 * the reported contact is s and the slope is tan(theta) = y'(s). */
static void tangential_contact_exact_eq1(void **state)
{
    (void)state;
    const ri_joint j = dipped(0.007, 0.002, 0.010, 0.5);
    const cf c = cf_of(&j, R_WHEEL);
    ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
    const double pts[] = {-0.45, -0.3, -0.2, -0.1, -0.05, 0.05, 0.1, 0.2, 0.3, 0.45};
    for (size_t i = 0; i < sizeof pts / sizeof pts[0]; i++) {
        const int side = pts[i] > 0.0;
        double x, yp, slope;
        const double z = tangent_z(&c, side, pts[i], &x);
        rail(&c, side, pts[i], &yp);
        assert_true(fabs(ri_trajectory_eval(t, z, &slope, NULL) - x) < TOL);
        assert_true(fabs(slope - yp) < 1e-7);
        assert_true(fabs(ri_trajectory_contact(t, z) - pts[i]) < 1e-7);
    }
    ri_trajectory_free(&t);
    assert_null(t);
}

/* Every dipped/flat joint: the library equals the stage-wise closed forms (eqs 1-4)
 * everywhere, and its single kink is where the contact jumps between the rails. */
static void check_against_closed_forms(const ri_joint *j, const char *name)
{
    const cf c = cf_of(j, R_WHEEL);
    ri_trajectory *t = ri_test_trajectory(j, R_WHEEL);
    double err = 0.0;
    for (int i_z = 0, n_z = ri_test_grid_n(-0.6, 0.6, 3.7e-4, 1); i_z < n_z; i_z++) {
        const double z = -0.6 + 3.7e-4 * i_z;
        err = fmax(err, fabs(xo(t, z) - cf_env(&c, z)));
    }
    for (int i_z = 0, n_z = ri_test_grid_n(-0.06, 0.06, 1.3e-5, 1); i_z < n_z; i_z++) {
        const double z = -0.06 + 1.3e-5 * i_z;
        err = fmax(err, fabs(xo(t, z) - cf_env(&c, z)));
    }
    int sb, sa;
    const double zk = cf_kink(&c, &sb, &sa);
    const double *kz;
    const size_t nk = ri_trajectory_kinks(t, &kz);
    if (verbose()) {
        printf("  %-40s max|x_o - closed form| = %.2e m, kink at %+.6f mm: %s\n", name, err,
               1e3 * zk, situation(sb, sa));
    }
    assert_true(err < TOL);
    if (fabs(c.h) > 0.0 || c.d > 0.0 || c.w > 0.0) {
        assert_int_equal(nk, 1);
        assert_true(fabs(kz[0] - zk) < 1e-9);
    }
    ri_trajectory_free(&t);
}

static void closed_forms_all_situations(void **state)
{
    (void)state;
    const struct {
        ri_joint j;
        const char *name;
    } cases[] = {
        {dipped(0.007, 0.002, 0.005, 0.5), "Fig. 3: w 7 mm, h 2 mm, d 5 mm"},
        {dipped(0.007, 0.002, 0.010, 0.5), "Fig. 3: w 7 mm, h 2 mm, d 10 mm"},
        {dipped(0.007, -0.002, 0.005, 0.5), "step-down: w 7 mm, h -2 mm, d 5 mm"},
        {dipped(0.007, 0.001, 0.010, 0.5), "Fig. 7: w 7 mm, h 1 mm, d 10 mm"},
        {dipped(0.007, 0.0, 0.005, 0.5), "w 7 mm, h 0, d 5 mm"},
        {dipped(0.040, 0.0, 0.005, 0.5), "wide: w 40 mm, h 0, d 5 mm"},
        {dipped(0.050, 0.001, 0.005, 0.5), "wide: w 50 mm, h 1 mm, d 5 mm"},
        {dipped(0.0, 0.002, 0.003, 0.3), "no gap: w 0, h 2 mm, d 3 mm"},
        {flat(0.007, 0.002), "flat step-up: w 7 mm, h 2 mm"},
        {flat(0.007, -0.002), "flat step-down: w 7 mm, h -2 mm"},
        {flat(0.060, 0.001), "flat wide (Fig. 4a): w 60 mm, h 1 mm"},
        {flat(0.010, 0.0), "flat gap only: w 10 mm"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        check_against_closed_forms(&cases[i].j, cases[i].name);
    }
}

/* The paper's Fig. 3 cases: which situation they are (closed forms, not naming). The
 * paper calls the 10 mm dip situation (a) and the 5 mm dip (b). With dips of 0.5 m each
 * side and r = 0.46 m both are (b): the wheel leaves the lower rail tangentially and
 * pivots about the corner of the higher rail (26 mm of travel for the 5 mm dip, 10 mm for
 * the 10 mm dip) before tangential contact resumes. The 1 mm step of Fig. 7 is (a). */
static void fig3_situations(void **state)
{
    (void)state;
    const double d[] = {0.005, 0.010};
    for (int i = 0; i < 2; i++) {
        const ri_joint j = dipped(0.007, 0.002, d[i], 0.5);
        const cf c = cf_of(&j, R_WHEEL);
        int sb, sa;
        const double zk = cf_kink(&c, &sb, &sa);
        const double z_tan = tangent_z(&c, 1, 0.5 * c.w, NULL); /* end of the pivot */
        if (verbose()) {
            printf("  Fig. 3, d = %2.0f mm: jump at z = %+.3f mm, %s; pivot stage %.3f mm\n",
                   1e3 * d[i], 1e3 * zk, situation(sb, sa), sa ? 1e3 * (z_tan - zk) : 0.0);
        }
        assert_int_equal(sb, 0);
        assert_int_equal(sa, 1);
        assert_true(z_tan > zk); /* a pivot stage of positive length */
        ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
        if (sa) { /* eq. (2) over the pivot stage, and the contact is the corner */
            for (int k = 1; k < 20; k++) {
                const double z = zk + (z_tan - zk) * k / 20.0;
                assert_true(fabs(xo(t, z) - corner_arc(&c, 1, z)) < TOL);
                assert_true(fabs(ri_trajectory_contact(t, z) - 0.5 * c.w) < 1e-12);
            }
        }
        ri_trajectory_free(&t);
    }
}

/* The step-up above which the jump lands on the corner of the higher rail (situation b)
 * rather than tangentially (a), w = 7 mm: found by bisection on the closed forms, and the
 * library's contact just after its kink agrees on both sides of it. */
static void situation_b_step_threshold(void **state)
{
    (void)state;
    const double d[] = {0.005, 0.010};
    for (int i = 0; i < 2; i++) {
        double lo = 1e-6, hi = 0.01;
        for (int it = 0; it < 60; it++) {
            const double mid = 0.5 * (lo + hi);
            const ri_joint j = dipped(0.007, mid, d[i], 0.5);
            const cf c = cf_of(&j, R_WHEEL);
            int sb, sa;
            cf_kink(&c, &sb, &sa);
            if (sa) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        if (verbose()) {
            printf("  w = 7 mm, d = %2.0f mm: situation (b) for a step-up h > %.4f mm\n",
                   1e3 * d[i], 1e3 * hi);
        }
        for (int side = 0; side < 2; side++) {
            const ri_joint j = dipped(0.007, side ? hi * 1.001 : lo * 0.999, d[i], 0.5);
            ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
            const double *kz;
            assert_int_equal(ri_trajectory_kinks(t, &kz), 1);
            const double s = ri_trajectory_contact(t, kz[0] + 1e-9);
            assert_true(side ? s == 0.5 * j.w : s > 0.5 * j.w + 1e-7);
            ri_trajectory_free(&t);
        }
    }
}

/* eq. (4), flat step-up: x_o = r(1 - cos theta2) - h at z = w/2 - r sin theta2 for
 * phi >= theta2 >= 0, phi = acos(1 - |h|/r); the wheel first touches the corner at
 * z = w/2 - r sin(phi) = w/2 - sqrt(r^2 - (r - h)^2): the kink. */
static void flat_step_up_eq4(void **state)
{
    (void)state;
    const double w = 0.007, h = 0.002, r = R_WHEEL;
    const ri_joint j = flat(w, h);
    ri_trajectory *t = ri_test_trajectory(&j, r);
    const double phi = acos(1.0 - fabs(h) / r);
    for (int k = 0; k <= 40; k++) {
        const double th = phi * k / 40.0, z = 0.5 * w - r * sin(th);
        assert_true(fabs(xo(t, z) - (r * (1.0 - cos(th)) - h)) < TOL);
    }
    const double *kz;
    assert_int_equal(ri_trajectory_kinks(t, &kz), 1);
    assert_true(fabs(kz[0] - (0.5 * w - sqrt(r * r - (r - h) * (r - h)))) < 1e-10);
    assert_true(fabs(kz[0] - (0.5 * w - r * sin(phi))) < 1e-10);
    for (int i_z = 0, n_z = ri_test_grid_n(-0.3, kz[0], 1e-3, 0); i_z < n_z; i_z++) {
        const double z = -0.3 + 1e-3 * i_z;
        assert_true(fabs(xo(t, z)) < 1e-15);
    }
    for (int i_z = 0, n_z = ri_test_grid_n(0.5 * w, 0.3, 1e-3, 0); i_z < n_z; i_z++) {
        const double z = 0.5 * w + 1e-3 * i_z;
        assert_true(fabs(xo(t, z) + h) < 1e-15);
    }
    double zb, ze, xe;
    ri_trajectory_extent(t, &zb, &ze, &xe);
    assert_true(fabs(zb - kz[0]) < 1e-9);
    assert_true(ze < 0.5 * w && ze > 0.5 * w - 3e-6); /* k(u) > 1e-12 for u > 1e-6 */
    assert_true(xe == -h);
    /* slopes at the kink: 0 on the left, -tan(phi) on the right */
    double sl, sr;
    ri_trajectory_eval(t, kz[0] - 1e-9, &sl, NULL);
    ri_trajectory_eval(t, kz[0], &sr, NULL);
    assert_true(fabs(sl) < 1e-6);
    assert_true(fabs(sr + tan(phi)) < 1e-6);
    ri_trajectory_free(&t);
}

/* eq. (4), flat step-down: x_o = r(1 - cos theta2) at z = -w/2 + r sin theta2 for
 * 0 <= theta2 <= phi, pivoting about the corner before the gap, landing at theta2 = phi. */
static void flat_step_down_eq4(void **state)
{
    (void)state;
    const double w = 0.007, h = -0.002, r = R_WHEEL;
    const ri_joint j = flat(w, h);
    ri_trajectory *t = ri_test_trajectory(&j, r);
    const double phi = acos(1.0 - fabs(h) / r);
    for (int k = 0; k < 40; k++) {
        const double th = phi * k / 40.0, z = -0.5 * w + r * sin(th);
        assert_true(fabs(xo(t, z) - r * (1.0 - cos(th))) < TOL);
        assert_true(fabs(ri_trajectory_contact(t, z) + 0.5 * w) < 1e-12);
    }
    const double *kz;
    assert_int_equal(ri_trajectory_kinks(t, &kz), 1);
    assert_true(fabs(kz[0] - (-0.5 * w + r * sin(phi))) < 1e-10);
    assert_true(fabs(xo(t, kz[0] + 1e-3) + h) < 1e-15);
    double zb, ze, xe;
    ri_trajectory_extent(t, &zb, &ze, &xe);
    assert_true(zb > -0.5 * w && zb < -0.5 * w + 3e-6);
    assert_true(fabs(ze - kz[0]) < 1e-9);
    assert_true(xe == -h);
    ri_trajectory_free(&t);
}

/* (c), eq. (3): a wide gap with the wheel on both corners. With h = 0 the symmetric
 * position rests on both corners: x_o(0) = y(w/2) + r - sqrt(r^2 - w^2/4). */
static void wide_gap_eq3(void **state)
{
    (void)state;
    const ri_joint j = dipped(0.040, 0.0, 0.005, 0.5);
    const cf c = cf_of(&j, R_WHEEL);
    ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
    double yp;
    const double yc = rail(&c, 0, -0.02, &yp);
    assert_true(fabs(xo(t, 0.0) - (yc + R_WHEEL - sqrt(R_WHEEL * R_WHEEL - 0.02 * 0.02))) <
                TOL);
    const double *kz;
    assert_int_equal(ri_trajectory_kinks(t, &kz), 1);
    assert_true(fabs(kz[0]) < 1e-12);
    const double z0 = tangent_z(&c, 0, -0.02, NULL), z1 = tangent_z(&c, 1, 0.02, NULL);
    assert_true(z0 < 0.0 && z1 > 0.0); /* the corner stages exist */
    for (int k = 0; k <= 20; k++) {
        const double za = z0 * k / 20.0, zb = z1 * k / 20.0;
        assert_true(fabs(xo(t, za) - corner_arc(&c, 0, za)) < TOL);
        assert_true(fabs(xo(t, zb) - corner_arc(&c, 1, zb)) < TOL);
    }
    ri_trajectory_free(&t);
    /* h = 1 mm, w = 50 mm: the arcs about (-w/2, y1) and (w/2, y2) cross at the kink */
    const ri_joint j2 = dipped(0.050, 0.001, 0.005, 0.5);
    const cf c2 = cf_of(&j2, R_WHEEL);
    t = ri_test_trajectory(&j2, R_WHEEL);
    double lo = -0.025, hi = 0.025;
    for (int it = 0; it < 200; it++) {
        const double mid = 0.5 * (lo + hi);
        if (corner_arc(&c2, 0, mid) < corner_arc(&c2, 1, mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert_int_equal(ri_trajectory_kinks(t, &kz), 1);
    assert_true(fabs(kz[0] - 0.5 * (lo + hi)) < 1e-10);
    assert_true(fabs(ri_trajectory_contact(t, kz[0] - 1e-6) + 0.025) < 1e-12);
    assert_true(fabs(ri_trajectory_contact(t, kz[0] + 1e-6) - 0.025) < 1e-12);
    ri_trajectory_free(&t);
}

/* Situation (c) holds when the wheel at the symmetric position (h = 0) touches the rail
 * before the gap at its corner, not tangentially; then x_o(0) is the two-corner value. */
static int rests_on_corners(double w, double d)
{
    const ri_joint j = dipped(w, 0.0, d, 0.5);
    const cf c = cf_of(&j, R_WHEEL);
    ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
    const int on_corner = ri_trajectory_contact(t, -1e-12) >= -0.5 * w - 1e-15;
    if (on_corner) {
        assert_true(fabs(xo(t, 0.0) - corner_arc(&c, 0, 0.0)) < TOL);
    } else {
        assert_true(xo(t, 0.0) < corner_arc(&c, 0, 0.0));
    }
    ri_trajectory_free(&t);
    return on_corner;
}

/* Section 2: situation (c) needs a gap above about 20 mm for a 5 mm dip and about 35 mm
 * for a 10 mm dip (h = 0; dips 0.5 m each side). Bisection on w with the library; the
 * analytic threshold solves (w/2)/sqrt(r^2 - w^2/4) = y'(-w/2). */
static void situation_c_thresholds(void **state)
{
    (void)state;
    const double d[] = {0.005, 0.010}, paper[] = {0.020, 0.035};
    for (int i = 0; i < 2; i++) {
        double lo = 0.001, hi = 0.099;
        assert_false(rests_on_corners(lo, d[i]));
        assert_true(rests_on_corners(hi, d[i]));
        while (hi - lo > 1e-6) {
            const double mid = 0.5 * (lo + hi);
            if (rests_on_corners(mid, d[i])) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        const double wt = 0.5 * (lo + hi);
        double a = 0.001, b = 0.099; /* analytic */
        for (int it = 0; it < 100; it++) {
            const double m = 0.5 * (a + b), u = 0.5 * m;
            const double slope = 2.0 * d[i] * (1.0 - u / 0.5) / 0.5;
            if (u / sqrt(R_WHEEL * R_WHEEL - u * u) < slope) {
                a = m;
            } else {
                b = m;
            }
        }
        if (verbose()) {
            printf("  situation (c) threshold, d = %2.0f mm: w = %.3f mm (analytic %.3f mm, "
                   "paper ~%.0f mm)\n",
                   1e3 * d[i], 1e3 * wt, 1e3 * 0.5 * (a + b), 1e3 * paper[i]);
        }
        assert_true(fabs(wt - paper[i]) <= 0.003);
        assert_true(fabs(wt - 0.5 * (a + b)) < 2e-6);
    }
}

/* Fig. 3: the gap width matters little below about 20 mm compared with the step size.
 * Removing support can only lift the wheel, so x_o(w = 20 mm) >= x_o(w = 5 mm) everywhere.
 * Widening the gap from w1 to w2 moves the rail end the wheel jumps to by (w2 - w1)/2;
 * shifting one side's envelope by that much changes it by at most its slope times the
 * shift, so the change is of order S (w2 - w1)/2 with S = max|dx_o/dz| (the pivot slope at
 * the jump; an estimate, not a proof: the dip itself is not shifted): about 0.6 mm here.
 * Measured: 0.41 mm (5 mm dip) and 0.18 mm (10 mm dip), i.e. at most about a fifth of the
 * 2 mm that the step itself moves x_o by. Asserted: below the estimate, and < h/4. */
static void fig3_gap_width_matters_little(void **state)
{
    (void)state;
    const double d[] = {0.005, 0.010}, h = 0.002, w1 = 0.005, w2 = 0.020;
    for (int i = 0; i < 2; i++) {
        const ri_joint ja = dipped(w1, h, d[i], 0.5), jb = dipped(w2, h, d[i], 0.5);
        const ri_joint j0 = dipped(0.007, 0.0, d[i], 0.5), j2 = dipped(0.007, h, d[i], 0.5);
        ri_trajectory *ta = ri_test_trajectory(&ja, R_WHEEL),
                      *tb = ri_test_trajectory(&jb, R_WHEEL);
        ri_trajectory *t0 = ri_test_trajectory(&j0, R_WHEEL),
                      *t2 = ri_test_trajectory(&j2, R_WHEEL);
        double gap = 0.0, step = 0.0;
        for (int i_z = 0, n_z = ri_test_grid_n(-0.6, 0.6, 1e-5, 1); i_z < n_z; i_z++) {
            const double z = -0.6 + 1e-5 * i_z;
            const double dg = xo(tb, z) - xo(ta, z);
            assert_true(dg >= -2.0 * TOL);
            gap = fmax(gap, dg);
            step = fmax(step, fabs(xo(t2, z) - xo(t0, z)));
        }
        double S = 0.0;
        for (int i_z = 0, n_z = ri_test_grid_n(-0.1, 0.1, 1e-5, 1); i_z < n_z; i_z++) {
            const double z = -0.1 + 1e-5 * i_z;
            double sl;
            ri_trajectory_eval(tb, z, &sl, NULL);
            S = fmax(S, fabs(sl));
        }
        const double bound = S * 0.5 * (w2 - w1);
        if (verbose()) {
            printf(
                "  Fig. 3, d = %2.0f mm: max x_o(w=20mm) - x_o(w=5mm) = %.4f mm = %.1f %% of "
                "h (bound S (w2 - w1)/2 = %.4f mm); the step h = 2 mm vs 0 moves x_o by up "
                "to %.3f mm\n",
                1e3 * d[i], 1e3 * gap, 100.0 * gap / h, 1e3 * bound, 1e3 * step);
        }
        assert_true(gap <= bound);
        assert_true(gap < 0.25 * h);
        assert_true(step >= h - TOL);
        ri_trajectory_free(&ta);
        ri_trajectory_free(&tb);
        ri_trajectory_free(&t0);
        ri_trajectory_free(&t2);
    }
}

/* A step-down is the mirror image of the step-up: y_down(s) = y_up(-s) + h, hence
 * x_o,down(z) = x_o,up(-z) + h (h of the step-up), and the kinks mirror. */
static void step_down_mirrors_step_up(void **state)
{
    (void)state;
    const ri_joint up[] = {dipped(0.007, 0.002, 0.005, 0.5), dipped(0.007, 0.001, 0.010, 0.5),
                           dipped(0.050, 0.001, 0.005, 0.5), flat(0.007, 0.002)};
    for (size_t i = 0; i < sizeof up / sizeof up[0]; i++) {
        ri_joint dn = up[i];
        dn.h = -up[i].h;
        ri_trajectory *tu = ri_test_trajectory(&up[i], R_WHEEL),
                      *td = ri_test_trajectory(&dn, R_WHEEL);
        for (int i_z = 0, n_z = ri_test_grid_n(-0.6, 0.6, 1.7e-4, 1); i_z < n_z; i_z++) {
            const double z = -0.6 + 1.7e-4 * i_z;
            assert_true(fabs(xo(td, z) - (xo(tu, -z) + up[i].h)) < 2.0 * TOL);
        }
        const double *ku, *kd;
        const size_t nu = ri_trajectory_kinks(tu, &ku), nd = ri_trajectory_kinks(td, &kd);
        assert_int_equal(nu, nd);
        for (size_t k = 0; k < nu; k++) {
            assert_true(fabs(kd[k] + ku[nu - 1 - k]) < 1e-10);
        }
        double zbu, zeu, xeu, zbd, zed, xed;
        ri_trajectory_extent(tu, &zbu, &zeu, &xeu);
        ri_trajectory_extent(td, &zbd, &zed, &xed);
        assert_true(xed == -xeu);
        ri_trajectory_free(&tu);
        ri_trajectory_free(&td);
    }
}

/* w = 0, h = 0, d = 0: the rail is straight and x_o is identically 0 with no kink. */
static void plain_rail_is_zero(void **state)
{
    (void)state;
    const ri_joint js[] = {flat(0.0, 0.0), dipped(0.0, 0.0, 0.0, 0.5)};
    for (int i = 0; i < 2; i++) {
        ri_trajectory *t = ri_test_trajectory(&js[i], R_WHEEL);
        for (int i_z = 0, n_z = ri_test_grid_n(-1.0, 1.0, 1e-3, 1); i_z < n_z; i_z++) {
            const double z = -1.0 + 1e-3 * i_z;
            double s;
            assert_true(fabs(ri_trajectory_eval(t, z, &s, NULL)) < 1e-15);
            assert_true(fabs(s) < 1e-12);
        }
        const double *kz;
        assert_int_equal(ri_trajectory_kinks(t, &kz), 0);
        ri_trajectory_free(&t);
    }
}

/* Envelope properties against a brute-force minimisation: |x_o - brute| <= 1e-9,
 * x_o <= y(z) where the rail is supported (the point below is a candidate),
 * x_o >= min y, the contact is non-decreasing (Monge), slopes = finite differences of the
 * brute-force envelope away from kinks. */
static void envelope_properties(void **state)
{
    (void)state;
    const ri_joint js[] = {dipped(0.007, 0.002, 0.005, 0.5), dipped(0.007, -0.002, 0.010, 0.5),
                           dipped(0.030, 0.0, 0.010, 0.5), flat(0.020, 0.001),
                           dipped(0.007, 0.002, 0.030, 0.2),
                           /* no gap: the two dips meet at s = 0, a corner of both sides */
                           dipped(0.0, 0.0, 0.010, 0.5), dipped(0.0, -0.001, 0.010, 0.5)};
    for (size_t i = 0; i < sizeof js / sizeof js[0]; i++) {
        ri_trajectory *t = ri_test_trajectory(&js[i], R_WHEEL);
        const double W = window(js[i].d + fabs(js[i].h), js[i].w, R_WHEEL);
        const double ymin = fmin(0.0, -js[i].h);
        const double *kz;
        const size_t nk = ri_trajectory_kinks(t, &kz);
        double err = 0.0, serr = 0.0, s_prev = -INFINITY;
        size_t cur = 0;
        for (int i_z = 0, n_z = ri_test_grid_n(-0.25, 0.25, 2.3e-4, 1); i_z < n_z; i_z++) {
            const double z = -0.25 + 2.3e-4 * i_z;
            double s_b, slope, y;
            const double x = ri_trajectory_eval(t, z, &slope, &cur);
            err = fmax(err, fabs(x - brute(&js[i], R_WHEEL, W, z, &s_b)));
            if (ri_joint_surface(&js[i], z, &y) == 0) {
                assert_true(x <= y + 1e-12);
            }
            assert_true(x >= ymin - 1e-12);
            const double s = ri_trajectory_contact(t, z);
            assert_true(s >= s_prev);
            s_prev = s;
            int near_kink = 0;
            for (size_t k = 0; k < nk; k++) {
                near_kink |= fabs(z - kz[k]) < 1e-4;
            }
            if (!near_kink) {
                const double e = 1e-5;
                const double fd = (brute(&js[i], R_WHEEL, W, z + e, &s_b) -
                                   brute(&js[i], R_WHEEL, W, z - e, &s_b)) /
                                  (2.0 * e);
                serr = fmax(serr, fabs(fd - slope));
            }
        }
        if (verbose()) {
            printf("  joint %zu: max|x_o - brute force| = %.2e m, max|slope - FD| = %.2e\n", i,
                   err, serr);
        }
        assert_true(err < TOL);
        assert_true(serr < 1e-6);
        ri_trajectory_free(&t);
    }
}

/* Evaluation: the cursor gives the same numbers as random access; at a kink the slope is
 * the right-hand one; outside the grid the far-field values. */
static void eval_cursor_and_kink_slope(void **state)
{
    (void)state;
    const ri_joint j = dipped(0.007, 0.002, 0.005, 0.5);
    ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
    size_t cur = 0;
    for (int i_z = 0, n_z = ri_test_grid_n(-1.0, 1.0, 7.1e-5, 1); i_z < n_z; i_z++) {
        const double z = -1.0 + 7.1e-5 * i_z;
        double s1, s2;
        const double a = ri_trajectory_eval(t, z, &s1, &cur);
        const double b = ri_trajectory_eval(t, z, &s2, NULL);
        assert_true(a == b && s1 == s2);
    }
    for (int i_z = 0, n_z = ri_test_grid_n(-1.0, 1.0, 3.3e-3, 1); i_z < n_z;
         i_z++) { /* backwards with the cursor too */
        const double z = 1.0 - 3.3e-3 * i_z;
        assert_true(ri_trajectory_eval(t, z, NULL, &cur) == xo(t, z));
    }
    const double *kz;
    assert_int_equal(ri_trajectory_kinks(t, &kz), 1);
    double sk, sr, sl;
    ri_trajectory_eval(t, kz[0], &sk, NULL);
    ri_trajectory_eval(t, kz[0] + 1e-10, &sr, NULL);
    ri_trajectory_eval(t, kz[0] - 1e-10, &sl, NULL);
    assert_true(fabs(sk - sr) < 1e-8);
    assert_true(fabs(sl - sr) > 1e-3);
    assert_true(xo(t, -5.0) == 0.0 && xo(t, 5.0) == -j.h);
    double zb, ze, xe;
    ri_trajectory_extent(t, &zb, &ze, &xe);
    assert_true(zb > -0.5 && zb < -0.5 + 1e-4); /* the dip starts at -L */
    assert_true(ze < 0.5 && ze > 0.5 - 1e-4);
    assert_true(xe == -j.h);
    assert_true(fabs(xo(t, zb - 1e-7)) <= 1e-12 && fabs(xo(t, zb + 1e-5)) > 1e-12);
    /* outside the table range the value and slope are exactly the far-field ones (the
     * simulation's output skips the evaluation there), and the range holds the extent */
    double z_lo, z_hi, sl_lo, sl_hi;
    ri_trajectory_table_range(t, &z_lo, &z_hi);
    assert_true(z_lo <= zb && z_hi >= ze);
    assert_true(ri_trajectory_eval(t, nextafter(z_lo, -1.0), &sl_lo, NULL) == 0.0 &&
                sl_lo == 0.0);
    assert_true(ri_trajectory_eval(t, z_hi, &sl_hi, NULL) == xe && sl_hi == 0.0);
    assert_true(ri_trajectory_eval(t, z_hi + 1.0, NULL, NULL) == xe);
    ri_trajectory_free(&t);
}

/* A profile sampled from a dipped joint reproduces its trajectory. The envelope is
 * 1-Lipschitz in the sup norm of the surface, so the trajectories differ by at most the
 * largest PCHIP interpolation error of the surface; both are checked. */
static void profile_reproduces_dipped(void **state)
{
    (void)state;
    const ri_joint jd = dipped(0.007, 0.002, 0.010, 0.5);
    enum { NS = 101, NP = 2 * NS + 4 };
    double pz[NP], py[NP];
    const cf c = cf_of(&jd, R_WHEEL);
    size_t n = 0;
    double yp;
    pz[n] = -0.8;
    py[n++] = 0.0;
    for (int k = 0; k < NS; k++) { /* -L .. -w/2, 5 mm apart */
        pz[n] = -0.5 + (0.5 - 0.0035) * k / (NS - 1.0);
        py[n] = rail(&c, 0, pz[n], &yp);
        n++;
    }
    for (int k = NS - 1; k >= 0; k--) {
        pz[n] = 0.5 - (0.5 - 0.0035) * k / (NS - 1.0);
        py[n] = rail(&c, 1, pz[n], &yp);
        n++;
    }
    pz[n] = 0.8;
    py[n++] = -0.002;
    const ri_joint jp = {RI_JOINT_PROFILE, 0.007, 0.0, 0.0, 0.0, pz, py, n};
    assert_int_equal(ri_joint_check(&jp, NULL), RI_OK);
    ri_trajectory *td = ri_test_trajectory(&jd, R_WHEEL),
                  *tp = ri_test_trajectory(&jp, R_WHEEL);
    double dy = 0.0, dx = 0.0;
    for (int i_z = 0, n_z = ri_test_grid_n(-0.8, 0.8, 1e-4, 1); i_z < n_z; i_z++) {
        const double z = -0.8 + 1e-4 * i_z;
        double y1, y2;
        if (ri_joint_surface(&jd, z, &y1) == 0) {
            assert_int_equal(ri_joint_surface(&jp, z, &y2), 0);
            dy = fmax(dy, fabs(y1 - y2));
        }
        dx = fmax(dx, fabs(xo(td, z) - xo(tp, z)));
    }
    if (verbose()) {
        printf("  profile (5 mm spacing) vs dipped: max|dy| = %.2e m, max|dx_o| = %.2e m\n", dy,
               dx);
    }
    assert_true(dx <= dy + 2.0 * TOL);
    assert_true(dx < 2e-6);
    const double *k1, *k2;
    assert_int_equal(ri_trajectory_kinks(tp, &k2), 1);
    ri_trajectory_kinks(td, &k1);
    assert_true(fabs(k1[0] - k2[0]) < 1e-4);
    double zb, ze, xe;
    ri_trajectory_extent(tp, &zb, &ze, &xe);
    assert_true(fabs(xe + 0.002) < 1e-15);
    ri_trajectory_free(&td);
    ri_trajectory_free(&tp);
}

/* Profile x_o is measured from the rail level at -infinity (profile_y[0]). */
static void profile_offset_is_far_level(void **state)
{
    (void)state;
    const double pz[] = {-0.3, -0.1, -0.01, 0.01, 0.1, 0.3};
    const double py[] = {0.004, 0.005, 0.007, 0.006, 0.004, 0.003};
    const ri_joint j = {RI_JOINT_PROFILE, 0.01, 0.0, 0.0, 0.0, pz, py, 6};
    ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
    assert_true(xo(t, -2.0) == 0.0);
    assert_true(fabs(xo(t, 2.0) - (0.003 - 0.004)) < 1e-15);
    double y, zb, ze, xe;
    ri_joint_surface(&j, -0.3, &y);
    assert_true(y == 0.004);
    ri_trajectory_extent(t, &zb, &ze, &xe);
    assert_true(fabs(xe + 0.001) < 1e-15);
    assert_true(zb > -0.3 - 1e-9 && zb < -0.3 + 1e-3); /* the rail dips from z = -0.3 */
    assert_true(ze < 0.3 + 1e-9 && ze > 0.3 - 1e-3);
    for (int i_z = 0, n_z = ri_test_grid_n(-0.5, 0.5, 1e-3, 1); i_z < n_z;
         i_z++) { /* x_o <= y(z) - y(-inf) */
        const double z = -0.5 + 1e-3 * i_z;
        if (ri_joint_surface(&j, z, &y) == 0) {
            assert_true(xo(t, z) <= y - 0.004 + 1e-12);
        }
    }
    ri_trajectory_free(&t);
}

/* A bumpy measured-like profile (50 um noise every 2 mm on a 6 mm dip): the wheel bridges
 * the small hollows, so the contact jumps within each rail too (many kinks). The library
 * still matches the brute-force envelope within 1e-9 m and the envelope laws hold. */
static void bumpy_profile_matches_brute_force(void **state)
{
    (void)state;
    enum { NP = 600 };
    static double pz[NP], py[NP];
    uint32_t seed = 12345u;
    size_t n = 0;
    const double w = 0.007, amp = 5e-5;
    for (int side = 0; side < 2; side++) {
        const int half = NP / 2;
        for (int k = 0; k < half; k++) {
            const double z = side ? 0.5 * w + 0.002 * k : -0.5 * w - 0.002 * (half - 1 - k);
            const double q = fabs(z) < 0.5 ? 1.0 - fabs(z) / 0.5 : 0.0;
            seed = seed * 1664525u + 1013904223u; /* LCG: reproducible noise */
            pz[n] = z;
            py[n++] = (side ? -0.001 : 0.0) + 0.006 * q * q + amp * (seed / 4294967296.0 - 0.5);
        }
    }
    const ri_joint j = {RI_JOINT_PROFILE, w, 0.0, 0.0, 0.0, pz, py, n};
    ri_trajectory *t = ri_test_trajectory(&j, R_WHEEL);
    const double *kz;
    const size_t nk = ri_trajectory_kinks(t, &kz);
    double err = 0.0, s_prev = -INFINITY;
    for (int i_z = 0, n_z = ri_test_grid_n(-0.12, 0.12, 2.3e-4, 1); i_z < n_z; i_z++) {
        const double z = -0.12 + 2.3e-4 * i_z;
        double sb, y;
        const double ref = brute(&j, R_WHEEL, 0.1, z, &sb) - py[0];
        const double x = xo(t, z);
        err = fmax(err, fabs(x - ref));
        if (verbose() && fabs(x - ref) > 1e-10) {
            printf("    z %.6f x %.12f brute %.12f s %.6f brute s %.6f\n", z, x, ref,
                   ri_trajectory_contact(t, z), sb);
        }
        if (ri_joint_surface(&j, z, &y) == 0) {
            assert_true(x <= y - py[0] + 1e-12);
        }
        const double s = ri_trajectory_contact(t, z);
        assert_true(s >= s_prev);
        s_prev = s;
    }
    for (size_t k = 1; k < nk; k++) {
        assert_true(kz[k] >= kz[k - 1]);
    }
    if (verbose()) {
        printf("  bumpy profile: %zu kinks, max|x_o - brute force| = %.2e m\n", nk, err);
    }
    assert_true(nk > 20);
    assert_true(err < TOL);
    ri_trajectory_free(&t);
}

/* Random dipped and flat joints over the whole validated range (fixed seed): the
 * library matches the brute-force envelope within 1e-9 m. */
static void random_joints_match_brute_force(void **state)
{
    (void)state;
    uint32_t seed = 2024u;
    double worst = 0.0;
    for (int c = 0; c < 12; c++) {
        double u[6];
        for (int k = 0; k < 6; k++) {
            seed = seed * 1664525u + 1013904223u;
            u[k] = seed / 4294967296.0;
        }
        const double w = c % 4 == 0 ? 0.0 : 0.1 * u[0];
        ri_joint j = c % 3 == 0 ? flat(w, 0.04 * u[1] - 0.02)
                                : dipped(w, 0.04 * u[1] - 0.02, 0.03 * u[2],
                                         fmax(0.05, 0.5 * w + 1e-3) + 2.0 * u[3]);
        const double r = 0.2 + 0.6 * u[4];
        ri_trajectory *t = ri_test_trajectory(&j, r);
        const double W = window(j.d + fabs(j.h), j.w, r);
        double err = 0.0, sb;
        for (int k = 0; k < 40; k++) {
            const double z = -0.12 + 0.24 * (k + u[5]) / 40.0;
            err = fmax(err, fabs(xo(t, z) - brute(&j, r, W, z, &sb)));
        }
        worst = fmax(worst, err);
        ri_trajectory_free(&t);
    }
    if (verbose()) {
        printf("  12 random joints: max|x_o - brute force| = %.2e m\n", worst);
    }
    assert_true(worst < TOL);
}

static void trajectory_rejects_bad_input(void **state)
{
    (void)state;
    ri_trajectory *t = NULL;
    ri_error err;
    const ri_joint j = dipped(0.007, 0.002, 0.005, 0.5);
    assert_int_equal(ri_trajectory_new(&j, 0.1, &t, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "wheel radius"));
    assert_null(t);
    assert_int_equal(ri_trajectory_new(&j, NAN, &t, &err), RI_ERR_INPUT);
    assert_int_equal(ri_trajectory_new(NULL, 0.46, &t, &err), RI_ERR_NULL);
    assert_int_equal(ri_trajectory_new(&j, 0.46, NULL, &err), RI_ERR_NULL);
    const ri_joint bad = dipped(0.007, 0.002, 0.05, 0.5);
    assert_int_equal(ri_trajectory_new(&bad, 0.46, &t, &err), RI_ERR_INPUT);
    assert_non_null(strstr(err.msg, "dip depth"));
    ri_trajectory_free(&t);
    ri_trajectory_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(tangential_contact_exact_eq1),
        cmocka_unit_test(closed_forms_all_situations),
        cmocka_unit_test(fig3_situations),
        cmocka_unit_test(situation_b_step_threshold),
        cmocka_unit_test(flat_step_up_eq4),
        cmocka_unit_test(flat_step_down_eq4),
        cmocka_unit_test(wide_gap_eq3),
        cmocka_unit_test(situation_c_thresholds),
        cmocka_unit_test(fig3_gap_width_matters_little),
        cmocka_unit_test(step_down_mirrors_step_up),
        cmocka_unit_test(plain_rail_is_zero),
        cmocka_unit_test(envelope_properties),
        cmocka_unit_test(eval_cursor_and_kink_slope),
        cmocka_unit_test(profile_reproduces_dipped),
        cmocka_unit_test(profile_offset_is_far_level),
        cmocka_unit_test(bumpy_profile_matches_brute_force),
        cmocka_unit_test(random_joints_match_brute_force),
        cmocka_unit_test(trajectory_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
