/* railimpact/joint.h — joint geometry → rail surface, and the wheel-centre trajectory.
 *
 * Coordinates (SI): z is the position along the rail from the middle of the gap,
 * positive in the direction of travel; vertical quantities are positive DOWNWARDS
 * (as in the paper). The gap occupies |z| < w/2, where the wheel cannot touch.
 * The rail before the gap (z <= -w/2) lies at 0 far from the joint; the rail after
 * it (z >= w/2) lies at -h far from the joint: h > 0 is a step-up, h < 0 a step-down.
 *
 *   dipped:  y(z) = d (1 - |z|/L)^2 for |z| < L (d extrapolated to z = 0), plus -h after.
 *   flat:    gap and height difference only (eq. 4).
 *   profile: measured dip values y_i at z_i on both sides of the gap, interpolated by
 *            monotone piecewise-cubic Hermite (Fritsch–Carlson) on each side separately,
 *            held constant beyond the end points. h is whatever the points say.
 *
 * The trajectory x_o(z) is the lower envelope of the rolling circle of radius r:
 *   x_o(z) = min over supported s of [ y(s) + r - sqrt(r^2 - (s - z)^2) ],
 * which covers tangential contact (eq. 1), pivoting about a corner (eq. 2), the wide
 * gap (eq. 3) and the flat joint (eq. 4), and measured profiles. */
#ifndef RAILIMPACT_JOINT_H
#define RAILIMPACT_JOINT_H

#include <stddef.h>

#include "railimpact/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum ri_joint_type {
    RI_JOINT_DIPPED = 0,
    RI_JOINT_FLAT = 1,
    RI_JOINT_PROFILE = 2
} ri_joint_type;

typedef struct ri_joint {
    ri_joint_type type;
    double w; /* gap width, m (>= 0) */
    double h; /* height difference, m; > 0 step-up (dipped, flat) */
    double d; /* dip depth extrapolated to z = 0, m (dipped) */
    double L; /* dip length on each side, m (dipped) */
    /* profile: n points, z strictly increasing, none inside the gap, at least two on
     * each side. Borrowed: must outlive ri_trajectory_new() only (it copies them). */
    const double *profile_z; /* m */
    const double *profile_y; /* m, positive downwards (a dip) */
    size_t profile_n;
} ri_joint;

/* Physical ranges accepted by ri_joint_check() / ri_trajectory_new() (SI units):
 *   gap width w        0 <= w <= 0.1 m
 *   height difference  |h| <= 0.02 m                      (dipped, flat)
 *   dip depth d        0 <= d <= 0.03 m; deeper is not physically sensible (dipped)
 *   dip length L       0.05 <= L <= 5 m and L > w/2        (dipped)
 *   wheel radius r     0.2 <= r <= 0.8 m                   (ri_trajectory_new)
 *   profile            4 <= n <= 100000 finite points, |y| <= 0.05 m, z strictly
 *                      increasing, none inside the gap (|z| < w/2), >= 2 on each side,
 *                      z_{n-1} - z_0 <= 20 m.
 * For a profile, x_o is measured from the rail level at z -> -inf (profile_y[0]), so
 * x_o(-inf) = 0 and x_o(+inf) = profile_y[n-1] - profile_y[0]; ri_joint_surface()
 * returns the raw interpolated profile_y. */
#define RI_JOINT_W_MAX 0.1
#define RI_JOINT_H_MAX 0.02
#define RI_JOINT_D_MAX 0.03
#define RI_JOINT_L_MIN 0.05
#define RI_JOINT_L_MAX 5.0
#define RI_JOINT_R_MIN 0.2
#define RI_JOINT_R_MAX 0.8
#define RI_JOINT_PROFILE_N_MAX 100000
#define RI_JOINT_PROFILE_Y_MAX 0.05
#define RI_JOINT_PROFILE_SPAN_MAX 20.0

/* Checks a joint; RI_OK or RI_ERR_INPUT with a message naming the quantity. */
int ri_joint_check(const ri_joint *j, ri_error *err);

/* Surface y(z) (m, positive down); returns 0 and sets *y, or 1 if z lies in the gap.
 * RI_ERR_NULL for NULL arguments, RI_ERR_INPUT for a profile without points on both sides.
 * O(log n) for a profile; the joint should have passed ri_joint_check(). */
int ri_joint_surface(const ri_joint *j, double z, double *y);

/* Total dip angle 2 alpha of the joint (rad), the angle between the two rail ends at the
 * gap as Jenkins et al. (1974) use it: dipped 4 d / L (the slope 2 d / L of each side at the
 * gap centre, where d is extrapolated to); flat 0; profile the difference of the
 * interpolated slopes at the two gap edges (dy/dz before minus after; y positive down, so
 * a dip is positive). NaN for a joint that fails ri_joint_check(). */
double ri_joint_dip_angle(const ri_joint *j);

typedef struct ri_trajectory ri_trajectory; /* opaque, immutable once built */

/* Builds the trajectory for wheel radius r (m). *out is owned by the caller and
 * released with ri_trajectory_free(). Read-only afterwards: many threads may evaluate
 * one trajectory at once. */
int ri_trajectory_new(const ri_joint *j, double r, ri_trajectory **out, ri_error *err);
void ri_trajectory_free(ri_trajectory **p);

/* x_o(z) in m (positive down) and, if slope != NULL, dx_o/dz. At a kink the slope is
 * the one on the right. cursor (may be NULL) is a caller-owned hint that makes
 * monotone sweeps O(1); initialise it to 0. */
double ri_trajectory_eval(const ri_trajectory *t, double z, double *slope, size_t *cursor);

/* The cubic piece of x_o holding z, for sampling on a grid without a search per point:
 * x_o = x0 + t (c1 + t (c2 + t c3)), t = (z - z0) inv_h, for z0 <= z < z1 (ri_trajectory_eval's
 * values to rounding). Outside the node table a constant piece (0 or x_o_end, inv_h = 0,
 * z0 = -DBL_MAX before it, z1 = DBL_MAX after it). cursor as for ri_trajectory_eval. */
typedef struct ri_trajectory_piece {
    double z0, z1, inv_h, x0, c1, c2, c3;
} ri_trajectory_piece;

void ri_trajectory_piece_at(const ri_trajectory *t, double z, size_t *cursor,
                            ri_trajectory_piece *p);

/* Where ri_trajectory_eval is constant: it returns exactly 0 (slope 0) for z < z_lo and
 * exactly x_o_end (slope 0) for z >= z_hi (the ends of its node table, just outside
 * [z_begin, z_end] of ri_trajectory_extent). */
void ri_trajectory_table_range(const ri_trajectory *t, double *z_lo, double *z_hi);

/* Positions (m, increasing) where x_o has a slope discontinuity (contact jumps from one
 * point of the surface to another). Borrowed, valid while t lives. */
size_t ri_trajectory_kinks(const ri_trajectory *t, const double **z);

/* The disturbed stretch: x_o departs from its far-field values (0 before, x_o_end after)
 * by more than 1e-12 m only within [z_begin, z_end] (x_o_end = -h for dipped/flat joints,
 * profile_y[n-1] - profile_y[0] for a profile). If x_o is 0 everywhere (w = h = d = 0),
 * z_begin = z_end = 0. Any pointer may be NULL. */
void ri_trajectory_extent(const ri_trajectory *t, double *z_begin, double *z_end,
                          double *x_o_end);

/* The contact point s*(z) on the rail (m) for diagnostics and plots (an exact search,
 * slower than ri_trajectory_eval). At a kink either of the two points may be returned. */
double ri_trajectory_contact(const ri_trajectory *t, double z);

#ifdef __cplusplus
}
#endif
#endif
