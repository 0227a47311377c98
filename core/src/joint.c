/* joint.c — joint validation and the rail surface y(z) of section 2.
 *
 * The surface is two sides: before the gap (z <= -w/2) and after it (z >= w/2).
 * Dipped: quadratic dips y = d (1 - |z|/L)^2 on each side (Fig. 1), the side after the gap
 * shifted by -h; flat: the same with d = 0 (Fig. 4); profile: measured points interpolated
 * by Fritsch–Carlson monotone PCHIP on each side separately, constant beyond the end
 * points. The trajectory (joint_traj.c) only needs y, y', y'' of one side at a time. */
#include "railimpact/joint.h"

#include <math.h>
#include <stddef.h>

#include "joint_surface.h"

static int in_range(double x, double lo, double hi)
{
    return isfinite(x) && x >= lo && x <= hi;
}

static int check_profile(const ri_joint *j, ri_error *err)
{
    const size_t n = j->profile_n;
    if (!j->profile_z || !j->profile_y) {
        return ri_error_set(err, RI_ERR_NULL, "profile_z and profile_y must not be NULL");
    }
    if (n < 4 || n > RI_JOINT_PROFILE_N_MAX) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "profile_n must be in [4, %d] (at least 2 points on each side of "
                            "the gap; got %zu)",
                            RI_JOINT_PROFILE_N_MAX, n);
    }
    size_t before = 0;
    for (size_t i = 0; i < n; i++) {
        const double z = j->profile_z[i], y = j->profile_y[i];
        if (!isfinite(z) || !in_range(y, -RI_JOINT_PROFILE_Y_MAX, RI_JOINT_PROFILE_Y_MAX)) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "profile point %zu must be finite with |profile_y| <= %g m "
                                "(got z = %g, y = %g)",
                                i, RI_JOINT_PROFILE_Y_MAX, z, y);
        }
        if (i > 0 && !(z > j->profile_z[i - 1])) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "profile_z must be sorted strictly increasing (point %zu: %g "
                                "after %g)",
                                i, z, j->profile_z[i - 1]);
        }
        if (fabs(z) < 0.5 * j->w) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "profile point %zu at z = %g m lies inside the gap "
                                "|z| < w/2 = %g m",
                                i, z, 0.5 * j->w);
        }
        before += z <= 0.0; /* with w = 0 a point at z = 0 ends the rail before the gap */
    }
    const size_t after = n - before;
    if (before < 2 || after < 2) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "profile needs at least 2 points on each side of the gap (before: "
                            "%zu, after: %zu)",
                            before, after);
    }
    const double span = j->profile_z[n - 1] - j->profile_z[0];
    if (span > RI_JOINT_PROFILE_SPAN_MAX) {
        return ri_error_set(err, RI_ERR_INPUT, "profile span %g m exceeds %g m", span,
                            RI_JOINT_PROFILE_SPAN_MAX);
    }
    return RI_OK;
}

int ri_joint_check(const ri_joint *j, ri_error *err)
{
    if (!j) {
        return ri_error_set(err, RI_ERR_NULL, "joint is NULL");
    }
    if (j->type != RI_JOINT_DIPPED && j->type != RI_JOINT_FLAT && j->type != RI_JOINT_PROFILE) {
        return ri_error_set(err, RI_ERR_INPUT, "joint type %d is not dipped, flat or profile",
                            (int)j->type);
    }
    if (!in_range(j->w, 0.0, RI_JOINT_W_MAX)) {
        return ri_error_set(err, RI_ERR_INPUT, "gap width w must be in [0, %g] m (got %g)",
                            RI_JOINT_W_MAX, j->w);
    }
    if (j->type == RI_JOINT_PROFILE) {
        return check_profile(j, err);
    }
    if (!in_range(j->h, -RI_JOINT_H_MAX, RI_JOINT_H_MAX)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "height difference h must be in [-%g, %g] m (got %g)",
                            RI_JOINT_H_MAX, RI_JOINT_H_MAX, j->h);
    }
    if (j->type == RI_JOINT_FLAT) {
        return RI_OK;
    }
    if (!in_range(j->d, 0.0, RI_JOINT_D_MAX)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "dip depth d must be in [0, %g] m (got %g; a dip deeper than "
                            "that is not physically sensible)",
                            RI_JOINT_D_MAX, j->d);
    }
    if (!in_range(j->L, RI_JOINT_L_MIN, RI_JOINT_L_MAX) || !(j->L > 0.5 * j->w)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "dip length L must be in [%g, %g] m and exceed w/2 (got L = %g, "
                            "w = %g)",
                            RI_JOINT_L_MIN, RI_JOINT_L_MAX, j->L, j->w);
    }
    return RI_OK;
}

/* Number of profile points before the gap (z <= 0; see check_profile), by bisection. */
static size_t profile_before(const ri_joint *j)
{
    size_t lo = 0, hi = j->profile_n;
    while (lo < hi) {
        const size_t mid = lo + (hi - lo) / 2;
        if (j->profile_z[mid] <= 0.0) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo;
}

void ri_surface_init(ri_surface *s, const ri_joint *j, const double *m)
{
    s->type = j->type;
    s->w = j->w;
    s->h = j->type == RI_JOINT_PROFILE ? 0.0 : j->h;
    s->d = j->type == RI_JOINT_DIPPED ? j->d : 0.0;
    s->L = j->type == RI_JOINT_DIPPED ? j->L : 1.0;
    s->ref = 0.0;
    s->n = s->nl = 0;
    s->z = s->y = s->m = NULL;
    if (j->type == RI_JOINT_PROFILE) {
        s->n = j->profile_n;
        s->nl = profile_before(j);
        s->z = j->profile_z;
        s->y = j->profile_y;
        s->m = m;
        s->ref = j->profile_y[0];
        s->h = j->profile_y[0] - j->profile_y[j->profile_n - 1];
    }
}

static double sgn(double x)
{
    return (x > 0.0) - (x < 0.0);
}

/* Fritsch–Carlson (harmonic-mean form, as in Fritsch & Butland / SciPy's pchip). */
double ri_pchip_slope(const double *x, const double *y, size_t n, size_t k, int outer_lo,
                      int outer_hi)
{
    if ((k == 0 && outer_lo) || (k + 1 == n && outer_hi)) {
        return 0.0;
    }
    if (n == 2) {
        return (y[1] - y[0]) / (x[1] - x[0]);
    }
    if (k == 0 || k + 1 == n) {
        /* shape-preserving 3-point end formula; i0 is the end interval, i1 the next */
        const size_t i0 = k == 0 ? 0 : n - 2, i1 = k == 0 ? 1 : n - 3;
        const double h0 = x[i0 + 1] - x[i0], h1 = x[i1 + 1] - x[i1];
        const double d0 = (y[i0 + 1] - y[i0]) / h0, d1 = (y[i1 + 1] - y[i1]) / h1;
        double m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if (sgn(m) != sgn(d0)) {
            m = 0.0;
        } else if (sgn(d0) != sgn(d1) && fabs(m) > 3.0 * fabs(d0)) {
            m = 3.0 * d0;
        }
        return m;
    }
    const double h0 = x[k] - x[k - 1], h1 = x[k + 1] - x[k];
    const double d0 = (y[k] - y[k - 1]) / h0, d1 = (y[k + 1] - y[k]) / h1;
    if (d0 * d1 <= 0.0) {
        return 0.0;
    }
    const double w1 = 2.0 * h1 + h0, w2 = h1 + 2.0 * h0;
    return (w1 + w2) / (w1 / d0 + w2 / d1);
}

#define RI_KNOT_EPS 1e-12 /* m */

static size_t find_interval(const double *x, size_t n, double s)
{
    size_t lo = 0, hi = n - 1; /* x[lo] <= s < x[hi] */
    while (hi - lo > 1) {
        const size_t mid = lo + (hi - lo) / 2;
        if (x[mid] <= s) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

static void profile_eval(const ri_surface *S, int side, double s, double *y, double *yp,
                         double *ypp)
{
    const size_t off = side == RI_SIDE_BEFORE ? 0 : S->nl;
    const size_t n = side == RI_SIDE_BEFORE ? S->nl : S->n - S->nl;
    const double *x = S->z + off, *v = S->y + off;
    *yp = *ypp = 0.0;
    /* at an end knot the interpolant's one-sided slope applies; RI_KNOT_EPS absorbs the
     * rounding of knots placed at the corners s = +-w/2; n < 2 only if unchecked */
    if (n < 2 || s < x[0] - RI_KNOT_EPS) {
        *y = v[0];
        return;
    }
    if (s > x[n - 1] + RI_KNOT_EPS) {
        *y = v[n - 1];
        return;
    }
    const size_t k = find_interval(x, n, s);
    const int olo = side == RI_SIDE_BEFORE, ohi = side == RI_SIDE_AFTER;
    const double m0 = S->m ? S->m[off + k] : ri_pchip_slope(x, v, n, k, olo, ohi);
    const double m1 = S->m ? S->m[off + k + 1] : ri_pchip_slope(x, v, n, k + 1, olo, ohi);
    const double hk = x[k + 1] - x[k], t = (s - x[k]) / hk;
    const double dy = v[k + 1] - v[k];
    /* cubic Hermite: y = v0 + t (hk m0) + t^2 (3 dy - 2 hk m0 - hk m1) + t^3 (hk (m0+m1) - 2dy)
     */
    const double c1 = hk * m0, c2 = 3.0 * dy - 2.0 * hk * m0 - hk * m1,
                 c3 = hk * (m0 + m1) - 2.0 * dy;
    *y = v[k] + t * (c1 + t * (c2 + t * c3));
    *yp = (c1 + t * (2.0 * c2 + 3.0 * t * c3)) / hk;
    *ypp = (2.0 * c2 + 6.0 * t * c3) / (hk * hk);
}

void ri_surface_eval_profile(const ri_surface *S, int side, double s, double *y, double *yp,
                             double *ypp)
{
    profile_eval(S, side, s, y, yp, ypp);
    *y -= S->ref;
}

void ri_surface_range(const ri_surface *S, double *ymin, double *ymax)
{
    if (S->type != RI_JOINT_PROFILE) {
        *ymin = fmin(0.0, -S->h);
        *ymax = fmax(S->d, S->d - S->h);
        return;
    }
    double lo = S->y[0], hi = S->y[0];
    for (size_t i = 1; i < S->n; i++) {
        lo = fmin(lo, S->y[i]);
        hi = fmax(hi, S->y[i]);
    }
    *ymin = lo - S->ref;
    *ymax = hi - S->ref;
}

int ri_joint_surface(const ri_joint *j, double z, double *y)
{
    if (!j || !y) {
        return RI_ERR_NULL;
    }
    const double a = fabs(z);
    if (a < 0.5 * j->w) {
        return 1;
    }
    if (j->type == RI_JOINT_PROFILE && (!j->profile_z || !j->profile_y || j->profile_n < 2)) {
        return RI_ERR_INPUT; /* too broken to interpolate; ri_joint_check() says why */
    }
    ri_surface S;
    ri_surface_init(&S, j, NULL);
    if (j->type == RI_JOINT_PROFILE && (S.nl == 0 || S.nl == S.n)) {
        return RI_ERR_INPUT;
    }
    double yb, yp, ypp;
    if (z < 0.0 || (z == 0.0 && j->w > 0.0)) {
        ri_surface_eval(&S, RI_SIDE_BEFORE, z, &yb, &yp, &ypp);
    } else if (z > 0.0) {
        ri_surface_eval(&S, RI_SIDE_AFTER, z, &yb, &yp, &ypp);
    } else { /* z = 0 with w = 0: the higher of the two rail ends */
        double ya;
        ri_surface_eval(&S, RI_SIDE_BEFORE, z, &yb, &yp, &ypp);
        ri_surface_eval(&S, RI_SIDE_AFTER, z, &ya, &yp, &ypp);
        yb = fmin(yb, ya);
    }
    *y = yb + S.ref;
    return 0;
}

double ri_joint_dip_angle(const ri_joint *j)
{
    if (!j || ri_joint_check(j, NULL) != RI_OK) {
        return NAN;
    }
    if (j->type == RI_JOINT_DIPPED) {
        return 4.0 * j->d / j->L; /* y = d (1 - |z|/L)^2: slope 2 d / L on each side */
    }
    if (j->type == RI_JOINT_FLAT) {
        return 0.0;
    }
    ri_surface S;
    ri_surface_init(&S, j, NULL);
    double y, yp_before, yp_after, ypp;
    ri_surface_eval(&S, RI_SIDE_BEFORE, -0.5 * j->w, &y, &yp_before, &ypp);
    ri_surface_eval(&S, RI_SIDE_AFTER, 0.5 * j->w, &y, &yp_after, &ypp);
    return yp_before - yp_after; /* y positive down: the dip deepens towards the gap */
}
