/* track_curve.c — the comparison of ri_rational_compare frequency by frequency, for plots
 * (Fig. 6): the full jointed receptance and eq. (5) on the same log-spaced grid the fit
 * report is computed on (the report streams over the same blocks), so a plot and the
 * report can never disagree. */
#include <complex.h>
#include <math.h>

#include "track_impl.h"

int ri_rational_compare_block(const ri_rational *h, const ri_track_params *p, double f_lo,
                              double f_hi, size_t i0, size_t n, double *f,
                              double complex *H_full, double complex *H_fit, ri_error *err)
{
    ri_track_logspace_part(f_lo, f_hi, RI_RATIONAL_COMPARE_N, i0, n, f);
    const int rc = ri_track_receptance_n(p, RI_TRACK_JOINTED, f, n, H_full, err);
    if (rc != RI_OK) {
        return rc;
    }
    for (size_t i = 0; i < n; i++) {
        const double complex s = 2.0 * RI_TRACK_PI * f[i] * I;
        H_fit[i] = ri_cdiv(ri_rational_num(h, s), ri_rational_den(h, s)); /* eq. (5) */
        if (!isfinite(creal(H_fit[i])) || !isfinite(cimag(H_fit[i]))) {
            return ri_error_set(err, RI_ERR_NUMERIC, "rational model is not finite at %g Hz",
                                f[i]);
        }
    }
    return RI_OK;
}

int ri_rational_compare_curve(const ri_rational *h, const ri_track_params *p, double f_lo,
                              double f_hi, double f[RI_RATIONAL_COMPARE_N],
                              double complex H_full[RI_RATIONAL_COMPARE_N],
                              double complex H_fit[RI_RATIONAL_COMPARE_N], ri_error *err)
{
    if (!h || !p || !f || !H_full || !H_fit) {
        return ri_error_set(err, RI_ERR_NULL, "rational model, track or output is NULL");
    }
    if (!isfinite(f_lo) || !isfinite(f_hi) || !(f_lo > 0.0) || !(f_hi > f_lo)) {
        return ri_error_set(err, RI_ERR_INPUT, "band [%g, %g] Hz must satisfy 0 < f_lo < f_hi",
                            f_lo, f_hi);
    }
    return ri_rational_compare_block(h, p, f_lo, f_hi, 0, RI_RATIONAL_COMPARE_N, f, H_full,
                                     H_fit, err);
}
