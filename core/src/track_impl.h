/* track_impl.h — internals shared by track.c (Appendix A receptances) and fit.c
 * (eq. (5): rational model, its poles/residues and its fit). Private to core. */
#ifndef RAILIMPACT_TRACK_IMPL_H
#define RAILIMPACT_TRACK_IMPL_H

#include <complex.h>
#include <stddef.h>

#include "railimpact/track.h"

#define RI_TRACK_PI 3.14159265358979323846

/* n log-spaced frequencies f[0] = f_lo ... f[n-1] = f_hi (n >= 2). f owned by the caller. */
void ri_track_logspace(double f_lo, double f_hi, size_t n, double *f);
/* Points i0 .. i0 + m - 1 of ri_track_logspace (the same values) into f[0 .. m-1]. */
void ri_track_logspace_part(double f_lo, double f_hi, size_t n, size_t i0, size_t m, double *f);

/* ri_track_receptance at the n frequencies f (alpha owned by the caller), the parameters
 * checked once: the same values as n single calls. */
int ri_track_receptance_n(const ri_track_params *p, ri_track_kind kind, const double *f,
                          size_t n, double complex *alpha, ri_error *err);

/* Points i0 .. i0 + n - 1 of ri_rational_compare_curve's grid (f, H_full, H_fit owned by the
 * caller, n entries each), for a valid band: the report streams over them in blocks. */
int ri_rational_compare_block(const ri_rational *h, const ri_track_params *p, double f_lo,
                              double f_hi, size_t i0, size_t n, double *f,
                              double complex *H_full, double complex *H_fit, ri_error *err);

/* Denominator D(s) = s^4 + a1 s^3 + a2 s^2 + a3 s + a4 and numerator N(s) of eq. (5). */
double complex ri_rational_den(const ri_rational *h, double complex s);
double complex ri_rational_num(const ri_rational *h, double complex s);

/* 1 if every coefficient of x equals (==) that of y, else 0 (cache keys: a member-wise
 * comparison, not memcmp, so that +0/-0 match and no object representation is assumed). */
int ri_rational_equal(const ri_rational *x, const ri_rational *y);

#endif
