/* wheel.c — the wheel of eq. (6) and the Hertzian contact of eq. (7). */
#include "railimpact/wheel.h"

#include <math.h>
#include <stddef.h>

void ri_wheel_table1(ri_wheel *w)
{
    w->M = 600.0;
    w->K = 4.59e9;
    w->c = 1.66e4;
    w->C_H = 9.37e10;
    w->r = 0.46;
}

static int positive_finite(double x)
{
    return isfinite(x) && x > 0.0;
}

int ri_wheel_check(const ri_wheel *w, ri_error *err)
{
    if (!w) {
        return ri_error_set(err, RI_ERR_NULL, "wheel is NULL");
    }
    const struct {
        const char *name;
        double value;
    } q[] = {{"unsprung mass M", w->M},
             {"wheel stiffness K", w->K},
             {"wheel damping c", w->c},
             {"Hertz constant C_H", w->C_H},
             {"wheel radius r", w->r}};
    for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
        if (!positive_finite(q[i].value)) {
            return ri_error_set(err, RI_ERR_INPUT, "%s must be finite and > 0 (got %g)",
                                q[i].name, q[i].value);
        }
    }
    return RI_OK;
}

/* eq. (6) */
double complex ri_wheel_receptance(const ri_wheel *w, double omega)
{
    const double complex num = w->K - w->M * omega * omega + I * omega * w->c;
    const double complex den = w->M * omega * omega * (w->K + I * omega * w->c);
    return -num / den;
}

double ri_hertz_deflection(const ri_wheel *w, double W)
{
    return pow(W / w->C_H, 2.0 / 3.0);
}

/* d f / d delta of eq. (7) at f = W. */
double ri_hertz_stiffness(const ri_wheel *w, double W)
{
    return 1.5 * pow(w->C_H, 2.0 / 3.0) * cbrt(W);
}
