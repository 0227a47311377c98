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

/* ---- complex arithmetic of the per-frequency kernels (track.c, the fit report) ----------
 * The textbook formulas. While |z|^2 is in (RI_TRACK_SAFE_LO2, RI_TRACK_SAFE_HI2) they cannot
 * overflow or underflow, and they are as accurate as the library's scaled cabs / csqrt /
 * complex division (a few ulp), at a fraction of the cost: the fit report evaluates the
 * model at 1000 frequencies per process. Outside that range (not met by accepted
 * parameters, kept for safety) they fall back to the library. */
#define RI_TRACK_SAFE_LO2 1e-300
#define RI_TRACK_SAFE_HI2 1e300

/* |z|^2 is in the safe range */
static inline int ri_safe2(double z2)
{
    return z2 > RI_TRACK_SAFE_LO2 && z2 < RI_TRACK_SAFE_HI2;
}

static inline double ri_norm2(double complex z)
{
    const double x = creal(z), y = cimag(z);
    return x * x + y * y;
}

/* re + i im (glibc's CMPLX is not defined under clang; C11 6.2.5: a complex number is
 * laid out as an array of its two parts) */
static inline double complex ri_cplx(double re, double im)
{
    double complex z;
    double *part = (double *)&z;
    part[0] = re;
    part[1] = im;
    return z;
}

/* a / b by the C library's complex division (scaled, with Annex G's recovery), out of line:
 * track.c is compiled as with -fcx-limited-range (its pragma), under which its own `/` of two
 * complex numbers would be the unscaled textbook formula. */
double complex ri_cdiv_lib(double complex a, double complex b);

/* a / b */
static inline double complex ri_cdiv(double complex a, double complex b)
{
    const double d = ri_norm2(b), a2 = ri_norm2(a);
    if (!ri_safe2(d) || !(a2 == 0.0 || ri_safe2(a2))) {
        return ri_cdiv_lib(a, b);
    }
    const double br = creal(b), bi = cimag(b), ar = creal(a), ai = cimag(a);
    return ri_cplx((ar * br + ai * bi) / d, (ai * br - ar * bi) / d);
}

/* Denominator D(s) = s^4 + a1 s^3 + a2 s^2 + a3 s + a4 and numerator N(s) of eq. (5). */
double complex ri_rational_den(const ri_rational *h, double complex s);
double complex ri_rational_num(const ri_rational *h, double complex s);

/* 1 if every coefficient of x equals (==) that of y, else 0 (cache keys: a member-wise
 * comparison, not memcmp, so that +0/-0 match and no object representation is assumed). */
int ri_rational_equal(const ri_rational *x, const ri_rational *y);

#endif
