/* passby.c — pass-by levels of a train: a moving incoherent line source for rolling noise,
 * impulsive point sources at the joint, free field, CNOSSOS-EU directivity (passby.h).
 *
 * Design: per band everything is a constant times a geometric factor, so the bands are
 * A-weighted and summed first (rolling: K_roll Pa^2 m per unit line integral; joint: E_p
 * Pa^2 s per axle). The rolling p^2(t) is then the closed-form line integral over the train
 * at its position; L_Aeq,Tp integrates it by Simpson's rule over [0, T_p] and adds the
 * impulses; L_AF(t) runs the exponential F weighting on the same grid, the impulses entering
 * at their exact times. Assumptions and checks: docs/passby.md. */
#include "railimpact/passby.h"

#include <math.h>
#include <stdlib.h>

#define PASSBY_PI 3.14159265358979323846
#define P0_SQ 4e-10 /* (20 uPa)^2 */
#define FS_DEFAULT 1000.0
#define LEAD_TAU 12.0  /* the F history starts 12 tau ... */
#define LEAD_DIST 40.0 /* ... or 40 slant distances of travel before the front arrives */
#define MAX_STEPS 20000000.0

void ri_passby_config_default(ri_passby_config *c)
{
    *c = (ri_passby_config){.V = 0.0,
                            .distance = RI_PASSBY_DISTANCE_DEFAULT,
                            .height = RI_PASSBY_HEIGHT_DEFAULT,
                            .source_height = RI_PASSBY_SOURCE_HEIGHT_DEFAULT,
                            .length = 0.0,
                            .axle_x = NULL,
                            .n_axles = 0,
                            .fs = FS_DEFAULT,
                            .rho_c = 1.21 * 343.0};
}

double ri_passby_vertical_directivity(double psi, double f_c)
{
    if (!(psi > 0.0)) {
        return 0.0;
    }
    return (40.0 / 3.0) * ((2.0 / 3.0) * sin(2.0 * psi) - sin(psi)) *
           log10((f_c + 600.0) / 200.0);
}

double ri_passby_line_integral(double x, double d)
{
    /* int (0.01 + 0.99 d^2/(d^2+x^2)) / (d^2 + x^2) dx
     *   = (1/d) [0.505 (atan(x/d) + pi/2) + 0.495 x d / (x^2 + d^2)] from -inf */
    return (0.505 * (atan(x / d) + 0.5 * PASSBY_PI) + 0.495 * x * d / (x * x + d * d)) / d;
}

static int check(const ri_passby_config *c, const ri_passby_sources *s, ri_error *err)
{
    if (!(c->V > 0.0) || !isfinite(c->V) || !(c->distance > 0.0) || !isfinite(c->distance) ||
        !(c->length > 0.0) || !isfinite(c->length) || !isfinite(c->height) ||
        !isfinite(c->source_height) || !(c->fs >= 0.0) || !(c->rho_c >= 0.0)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "pass-by: speed, distance and train length must be > 0 and finite "
                            "(V = %g m/s, D = %g m, L = %g m)",
                            c->V, c->distance, c->length);
    }
    if (c->n_axles > 0 && !c->axle_x) {
        return ri_error_set(err, RI_ERR_NULL, "pass-by: axle positions are NULL");
    }
    for (size_t k = 0; k < c->n_axles; k++) {
        if (!(c->axle_x[k] >= 0.0 && c->axle_x[k] <= c->length)) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "pass-by: axle %zu at %g m lies outside the train [0, %g] m", k,
                                c->axle_x[k], c->length);
        }
    }
    if (s->bands.hi >= RI_BANDS_N || s->bands.lo > s->bands.hi) {
        return ri_error_set(err, RI_ERR_INPUT, "pass-by: band range is invalid");
    }
    return RI_OK;
}

/* sum_i 10^((L_i + A_i + D_v,i)/10) over the bands (NaN and -inf contribute nothing). */
static double weighted_sum(const double *L, ri_band_range r, double psi)
{
    double sum = 0.0;
    for (size_t i = r.lo; i <= r.hi; i++) {
        if (isfinite(L[i])) {
            const double dB = L[i] + ri_band_a_weight(i) +
                              ri_passby_vertical_directivity(psi, ri_band_centre(i));
            sum += pow(10.0, dB / 10.0);
        }
    }
    return sum;
}

struct geometry {
    double d, V, L;
};

/* Rolling p^2 (Pa^2) at time t per unit K_roll. */
static double rolling_shape(const struct geometry *g, double t)
{
    const double front = g->V * t;
    return ri_passby_line_integral(front, g->d) - ri_passby_line_integral(front - g->L, g->d);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Maximum of the F-weighted p^2 (Pa^2) of K p_shape(t) plus impulses E_p at t_k (sorted). */
static double f_max(const struct geometry *g, double K, double E_p, const double *t_k, size_t n,
                    double t0, double dt, size_t steps)
{
    const double a = exp(-dt / RI_PASSBY_TAU_F);
    double y = 0.0, peak = 0.0;
    size_t k = 0;
    for (size_t s = 0; s < steps; s++) {
        const double t = t0 + (double)s * dt;
        y = y * a + (1.0 - a) * K * rolling_shape(g, t + 0.5 * dt);
        for (; k < n && t_k[k] < t + dt; k++) {
            y += (E_p / RI_PASSBY_TAU_F) * exp(-(t + dt - t_k[k]) / RI_PASSBY_TAU_F);
        }
        peak = fmax(peak, y);
    }
    return peak;
}

int ri_passby(const ri_passby_config *c, const ri_passby_sources *s, ri_passby_result *res,
              ri_error *err)
{
    if (!c || !s || !res) {
        return ri_error_set(err, RI_ERR_NULL, "pass-by config, sources or result is NULL");
    }
    int rc = check(c, s, err);
    if (rc != RI_OK) {
        return rc;
    }
    const double rho_c = c->rho_c > 0.0 ? c->rho_c : 1.21 * 343.0;
    const double fs = c->fs > 0.0 ? c->fs : FS_DEFAULT;
    const double dh = c->height - c->source_height;
    const struct geometry g = {sqrt(c->distance * c->distance + dh * dh), c->V, c->length};
    const double psi = atan2(dh, c->distance);
    /* rolling: p^2 = rho c W' D / (4 pi) x line integral, W' = n_axles W_axle / L */
    const double K_roll = rho_c * 1e-12 * weighted_sum(s->L_W_roll_axle, s->bands, psi) *
                          ((double)c->n_axles / c->length) / (4.0 * PASSBY_PI);
    /* joint: int p^2 dt = rho c E D / (4 pi d^2) per axle, at the foot point (sin phi = 1) */
    const double E_p = rho_c * 1e-12 * weighted_sum(s->L_E_joint_axle, s->bands, psi) /
                       (4.0 * PASSBY_PI * g.d * g.d);
    res->T_p = c->length / c->V;
    /* Simpson over [0, T_p] with an even number of steps */
    size_t n = 2 * (size_t)ceil(0.5 * res->T_p * fs);
    n = n < 2 ? 2 : n;
    const double dt = res->T_p / (double)n;
    const double lead = fmax(LEAD_TAU * RI_PASSBY_TAU_F, LEAD_DIST * g.d / c->V);
    const size_t n_lead = (size_t)ceil(lead / dt);
    if ((double)(n + 2 * n_lead) > MAX_STEPS) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "pass-by: %.0f time steps (train too long or too slow for %g Hz)",
                            (double)(n + 2 * n_lead), fs);
    }
    double sum = 0.0;
    for (size_t i = 0; i <= n; i++) {
        const double w = (i == 0 || i == n) ? 1.0 : ((i % 2) ? 4.0 : 2.0);
        sum += w * rolling_shape(&g, (double)i * dt);
    }
    const double E_roll = K_roll * sum * dt / 3.0; /* Pa^2 s over T_p */
    const double E_joint = E_p * (double)c->n_axles;
    res->LAeq_Tp_rolling = 10.0 * log10(E_roll / res->T_p / P0_SQ);
    res->LAeq_Tp = 10.0 * log10((E_roll + E_joint) / res->T_p / P0_SQ);
    double *t_k = malloc((c->n_axles ? c->n_axles : 1) * sizeof *t_k);
    if (!t_k) {
        return ri_error_set(err, RI_ERR_NOMEM, "no memory for the pass-by");
    }
    for (size_t k = 0; k < c->n_axles; k++) {
        t_k[k] = c->axle_x[k] / c->V;
    }
    qsort(t_k, c->n_axles, sizeof *t_k, cmp_double);
    const double t0 = -(double)n_lead * dt;
    const size_t steps = n + 2 * n_lead;
    res->LAFmax_rolling = 10.0 * log10(f_max(&g, K_roll, 0.0, t_k, 0, t0, dt, steps) / P0_SQ);
    res->LAFmax = 10.0 * log10(f_max(&g, K_roll, E_p, t_k, c->n_axles, t0, dt, steps) / P0_SQ);
    free(t_k);
    /* -inf (no energy in any band) is a level; NaN is not */
    if (isnan(res->LAeq_Tp) || isnan(res->LAFmax) || isnan(res->LAeq_Tp_rolling) ||
        isnan(res->LAFmax_rolling)) {
        return ri_error_set(err, RI_ERR_NUMERIC, "pass-by levels are not finite");
    }
    return RI_OK;
}
