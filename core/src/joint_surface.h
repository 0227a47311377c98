/* joint_surface.h — private: the rail surface of a joint as two sides (before/after the
 * gap), shared by joint.c (validation, ri_joint_surface) and joint_traj.c (trajectory). */
#ifndef RI_JOINT_SURFACE_H
#define RI_JOINT_SURFACE_H

#include <math.h>
#include <stddef.h>

#include "railimpact/joint.h"

enum { RI_SIDE_BEFORE = 0, RI_SIDE_AFTER = 1 };

/* One side's vertical profile y(s) (m, positive down) with y' and y''. */
typedef struct ri_surface {
    ri_joint_type type;
    double w, h, d, L;
    double ref;      /* level subtracted from y: the rail level at z -> -inf */
    size_t n, nl;    /* profile: points, of which nl before the gap */
    const double *z; /* profile knots (borrowed from the owner of the surface) */
    const double *y; /* profile values */
    const double *m; /* profile PCHIP slopes at the knots (NULL: computed locally) */
} ri_surface;

/* Fills s from a checked joint. m may be NULL (slopes computed on demand, O(1) each). */
void ri_surface_init(ri_surface *s, const ri_joint *j, const double *m);

/* ri_surface_eval of a profile (joint.c). */
void ri_surface_eval_profile(const ri_surface *S, int side, double s, double *y, double *yp,
                             double *ypp);

/* y(s) - ref, y'(s), y''(s) on one side (the side's formula is used for any s). Inline: the
 * trajectory's construction evaluates the surface ~16 000 times for a dipped joint. */
static inline void ri_surface_eval(const ri_surface *S, int side, double s, double *y,
                                   double *yp, double *ypp)
{
    if (S->type == RI_JOINT_PROFILE) {
        ri_surface_eval_profile(S, side, s, y, yp, ypp);
        return;
    }
    const double base = side == RI_SIDE_BEFORE ? 0.0 : -S->h;
    const double a = fabs(s);
    if (S->d == 0.0 || a >= S->L) {
        *y = base;
        *yp = *ypp = 0.0;
        return;
    }
    const double q = 1.0 - a / S->L;
    *y = base + S->d * q * q;
    /* the side's slope (with w = 0 both corners are s = 0) */
    *yp = (side == RI_SIDE_BEFORE ? 2.0 : -2.0) * S->d * q / S->L;
    *ypp = 2.0 * S->d / (S->L * S->L);
}

/* Fritsch–Carlson PCHIP slope at knot k of the n points (x, y); the end marked outer
 * (outer_lo: k = 0, outer_hi: k = n-1) gets slope 0 so the interpolant joins the
 * constant extension smoothly; an inner end uses the shape-preserving 3-point formula. */
double ri_pchip_slope(const double *x, const double *y, size_t n, size_t k, int outer_lo,
                      int outer_hi);

/* Range of y - ref over both sides (m). */
void ri_surface_range(const ri_surface *S, double *ymin, double *ymax);

#endif
