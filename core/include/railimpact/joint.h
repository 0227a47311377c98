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

/* Checks a joint; RI_OK or RI_ERR_INPUT with a message naming the quantity. */
int ri_joint_check(const ri_joint *j, ri_error *err);

/* Surface y(z) (m, positive down); returns 0 and sets *y, or 1 if z lies in the gap. */
int ri_joint_surface(const ri_joint *j, double z, double *y);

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

/* Positions (m, increasing) where x_o has a slope discontinuity (contact jumps from one
 * point of the surface to another). Borrowed, valid while t lives. */
size_t ri_trajectory_kinks(const ri_trajectory *t, const double **z);

/* The disturbed stretch: x_o departs from its far-field values (0 before, x_o_end after)
 * only within [z_begin, z_end]. */
void ri_trajectory_extent(const ri_trajectory *t, double *z_begin, double *z_end,
                          double *x_o_end);

/* The contact point s*(z) on the rail (m) for diagnostics and plots. */
double ri_trajectory_contact(const ri_trajectory *t, double z);

#ifdef __cplusplus
}
#endif
#endif
