/* radiation.c — sound power of one wheel and its rail from a roughness spectrum.
 *
 * Design: ri_radiation_model_new evaluates once, per band, everything that depends only
 * on the wheel and track (band averages of |C1|^2, |C1 C2|^2, decay length, radiation
 * ratios and the physics transfer functions, over sub_per_band log-spaced frequencies);
 * the model is then read-only, so one model serves any number of cases and threads.
 * ri_radiation_predict (impact, pinned joint) and ri_rolling_noise (continuous track) share
 * one composition step: band power = roughness level + transfer function (+ correction).
 * Formulas, sources and the decisions taken: docs/radiation.md. */
#include <math.h>
#include <stdlib.h>

#include "radiation_impl.h"

#define PER_WHEEL_DB 3.010299956639812 /* 10 lg 2: CNOSSOS per-axle -> per-wheel */
#define SUB_DEFAULT 16
#define SUB_MAX 1024
#define LOG_HALF_BAND 0.05 /* log10 of the band edge ratio, IEC 61260-1 base ten */

struct ri_radiation_model {
    ri_radiation_config cfg;
    ri_radiation_info info;
    const double *LH_TR;  /* G-3a column, per axle */
    const double *LH_VEH; /* G-3b column, per axle */
};

void ri_radiation_config_default(ri_radiation_config *c)
{
    c->mode = RI_RADIATION_CNOSSOS;
    ri_track_params_table1(&c->track);
    ri_wheel_table1(&c->wheel);
    c->W = 100e3;
    c->sleeper_spacing = RI_SLEEPER_SPACING_DEFAULT;
    c->sleeper = RI_CNOSSOS_SLEEPER_MONO_BLOCK;
    c->track_type = RI_CNOSSOS_TRACK_AUTO;
    c->wheel_diam = RI_CNOSSOS_WHEEL_AUTO;
    c->joint_correction = 1;
    c->sub_per_band = SUB_DEFAULT;
    c->phys.rho0 = 1.21;
    c->phys.c0 = 343.0;
    c->phys.rail_radius = 0.08;
    c->phys.sleeper_length = 2.5;
    c->phys.sleeper_width = 0.25;
}

static int positive_finite(double x)
{
    return isfinite(x) && x > 0.0;
}

static int check_config(const ri_radiation_config *c, ri_error *err)
{
    int rc = ri_track_params_check(&c->track, err);
    if (rc == RI_OK) {
        rc = ri_wheel_check(&c->wheel, err);
    }
    if (rc != RI_OK) {
        return rc;
    }
    const struct {
        const char *name;
        double v;
    } q[] = {
        {"static wheel load W", c->W},           {"sleeper spacing", c->sleeper_spacing},
        {"air density rho0", c->phys.rho0},      {"speed of sound c0", c->phys.c0},
        {"rail radius", c->phys.rail_radius},    {"sleeper length", c->phys.sleeper_length},
        {"sleeper width", c->phys.sleeper_width}};
    for (size_t k = 0; k < sizeof q / sizeof q[0]; k++) {
        if (!positive_finite(q[k].v)) {
            return ri_error_set(err, RI_ERR_INPUT, "%s must be finite and > 0 (got %g)",
                                q[k].name, q[k].v);
        }
    }
    if (c->mode != RI_RADIATION_CNOSSOS && c->mode != RI_RADIATION_PHYSICS) {
        return ri_error_set(err, RI_ERR_INPUT, "radiation mode %d is unknown", (int)c->mode);
    }
    if ((int)c->sleeper < 0 || (int)c->sleeper > RI_CNOSSOS_SLEEPER_DIRECT_FASTENING) {
        return ri_error_set(err, RI_ERR_INPUT, "sleeper type %d is unknown", (int)c->sleeper);
    }
    if ((int)c->track_type < RI_CNOSSOS_TRACK_AUTO ||
        (int)c->track_type >= RI_CNOSSOS_TRACK_COUNT) {
        return ri_error_set(err, RI_ERR_INPUT, "track type %d is unknown", (int)c->track_type);
    }
    if ((int)c->wheel_diam < RI_CNOSSOS_WHEEL_AUTO ||
        (int)c->wheel_diam >= RI_CNOSSOS_WHEEL_DIAM_COUNT) {
        return ri_error_set(err, RI_ERR_INPUT, "wheel diameter class %d is unknown",
                            (int)c->wheel_diam);
    }
    if (c->sub_per_band > SUB_MAX) {
        return ri_error_set(err, RI_ERR_INPUT, "sub_per_band must be <= %d (got %zu)", SUB_MAX,
                            c->sub_per_band);
    }
    return RI_OK;
}

/* Averages of the per-frequency quantities over band i (equal weights on n frequencies at
 * the centres of n equal log-width sub-bands, i.e. a mean over log f). */
static int band_average(const ri_radiation_config *c, double alpha_C, size_t i, size_t n,
                        ri_rad_point *avg, ri_error *err)
{
    const double lo = ri_band_lower(i), ratio = ri_band_upper(i) / lo;
    *avg = (ri_rad_point){0};
    for (size_t k = 0; k < n; k++) {
        ri_rad_point p;
        const double f = lo * pow(ratio, ((double)k + 0.5) / (double)n);
        const int rc = ri_rad_point_eval(c, alpha_C, f, &p, err);
        if (rc != RI_OK) {
            return rc;
        }
        avg->C1sq += p.C1sq / (double)n;
        avg->C1C2sq += p.C1C2sq / (double)n;
        avg->inv_beta += p.inv_beta / (double)n;
        avg->L_semi += p.L_semi / (double)n;
        avg->L_inf += p.L_inf / (double)n;
        avg->sigma_rail += p.sigma_rail / (double)n;
        avg->sigma_rail_2d += p.sigma_rail_2d / (double)n;
        avg->sigma_sleeper += p.sigma_sleeper / (double)n;
        avg->W_rail_semi += p.W_rail_semi / (double)n;
        avg->W_sleeper_semi += p.W_sleeper_semi / (double)n;
        avg->W_rail_inf += p.W_rail_inf / (double)n;
        avg->W_sleeper_inf += p.W_sleeper_inf / (double)n;
    }
    return RI_OK;
}

/* dB re 1e-12 W for a roughness of 1 um from a power in W for 1 m: (1e-6)^2 / 1e-12 = 1. */
static double db_of_unit_power(double W_1m)
{
    return 10.0 * log10(W_1m);
}

static int fill_info(ri_radiation_model *m, ri_error *err)
{
    const ri_radiation_config *c = &m->cfg;
    ri_radiation_info *in = &m->info;
    in->pad_stiffness = ri_cnossos_pad_stiffness(&c->track, c->sleeper_spacing);
    in->track_type = c->track_type != RI_CNOSSOS_TRACK_AUTO
                         ? c->track_type
                         : ri_cnossos_track_select(c->sleeper, in->pad_stiffness);
    in->wheel_diam = c->wheel_diam != RI_CNOSSOS_WHEEL_AUTO
                         ? c->wheel_diam
                         : ri_cnossos_wheel_diam_nearest(2.0 * c->wheel.r);
    in->alpha_C = 1.0 / ri_hertz_stiffness(&c->wheel, c->W);
    m->LH_TR = ri_cnossos_column(RI_CNOSSOS_G3A, in->track_type, NULL);
    m->LH_VEH = ri_cnossos_column(RI_CNOSSOS_G3B, in->wheel_diam, NULL);
    const size_t n = c->sub_per_band ? c->sub_per_band : SUB_DEFAULT;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        ri_rad_point a;
        const int rc = band_average(c, in->alpha_C, i, n, &a, err);
        if (rc != RI_OK) {
            return rc;
        }
        in->C1_db[i] = 10.0 * log10(a.C1sq);
        in->C1C2_db[i] = 10.0 * log10(a.C1C2sq);
        in->decay[i] = RI_RAD_DB_PER_NEPER / a.inv_beta;
        in->rad_length_semi[i] = a.L_semi;
        in->rad_length_inf[i] = a.L_inf;
        in->sigma_rail[i] = a.sigma_rail;
        in->sigma_rail_2d[i] = a.sigma_rail_2d;
        in->sigma_sleeper[i] = a.sigma_sleeper;
        in->LH_rail_semi[i] = db_of_unit_power(a.W_rail_semi);
        in->LH_sleeper_semi[i] = db_of_unit_power(a.W_sleeper_semi);
        in->LH_rail_inf[i] = db_of_unit_power(a.W_rail_inf);
        in->LH_sleeper_inf[i] = db_of_unit_power(a.W_sleeper_inf);
    }
    return RI_OK;
}

int ri_radiation_model_new(const ri_radiation_config *c, ri_radiation_model **out,
                           ri_error *err)
{
    if (!c || !out) {
        return ri_error_set(err, RI_ERR_NULL, "radiation config or output is NULL");
    }
    *out = NULL;
    int rc = check_config(c, err);
    if (rc != RI_OK) {
        return rc;
    }
    ri_radiation_model *m = calloc(1, sizeof *m);
    if (!m) {
        return ri_error_set(err, RI_ERR_NOMEM, "radiation model");
    }
    m->cfg = *c;
    rc = fill_info(m, err);
    if (rc != RI_OK) {
        free(m);
        return rc;
    }
    *out = m;
    return RI_OK;
}

void ri_radiation_model_free(ri_radiation_model **m)
{
    if (m && *m) {
        free(*m);
        *m = NULL;
    }
}

int ri_radiation_model_info(const ri_radiation_model *m, ri_radiation_info *info, ri_error *err)
{
    if (!m || !info) {
        return ri_error_set(err, RI_ERR_NULL, "radiation model or info is NULL");
    }
    *info = m->info;
    return RI_OK;
}

/* ---------------------------------------------------------------- composition */

static double level_add(double a, double b)
{
    return 10.0 * log10(pow(10.0, a / 10.0) + pow(10.0, b / 10.0));
}

static int check_range(ri_band_range r, ri_error *err)
{
    if (r.lo > r.hi || r.hi >= RI_BANDS_N) {
        return ri_error_set(err, RI_ERR_INPUT, "band range [%zu, %zu] is not within 0..%d",
                            r.lo, r.hi, RI_BANDS_N - 1);
    }
    return RI_OK;
}

static void result_clear(ri_radiation_result *res, ri_radiation_mode mode, ri_band_range r)
{
    res->mode = mode;
    res->bands = r;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        res->L_R[i] = res->L_wheel[i] = res->L_track[i] = res->L_total[i] = NAN;
        res->L_rail[i] = res->L_sleeper[i] = NAN;
    }
    res->LA_wheel = res->LA_track = res->LA_total = res->LA_rail = res->LA_sleeper = NAN;
}

/* Band powers from the roughness L_R (dB re 1 um) in bands r; joint != 0 for the pinned
 * joint (corrections C1, C1 C2 / semi-infinite rails), 0 for the continuous track. */
static void compose(const ri_radiation_model *m, const double L_R[RI_BANDS_N], ri_band_range r,
                    int joint, ri_radiation_result *res)
{
    const ri_radiation_info *in = &m->info;
    const int phys = m->cfg.mode == RI_RADIATION_PHYSICS;
    result_clear(res, m->cfg.mode, r);
    for (size_t i = r.lo; i <= r.hi; i++) {
        const double L = L_R[i];
        res->L_R[i] = L;
        res->L_wheel[i] = L + m->LH_VEH[i] - PER_WHEEL_DB + (joint ? in->C1_db[i] : 0.0);
        if (phys) {
            res->L_rail[i] = L + (joint ? in->LH_rail_semi[i] : in->LH_rail_inf[i]);
            res->L_sleeper[i] = L + (joint ? in->LH_sleeper_semi[i] : in->LH_sleeper_inf[i]);
            res->L_track[i] = level_add(res->L_rail[i], res->L_sleeper[i]);
        } else {
            res->L_track[i] = L + m->LH_TR[i] - PER_WHEEL_DB + (joint ? in->C1C2_db[i] : 0.0);
        }
        res->L_total[i] = level_add(res->L_wheel[i], res->L_track[i]);
    }
    res->LA_wheel = ri_level_a_weighted(res->L_wheel, r);
    res->LA_track = ri_level_a_weighted(res->L_track, r);
    res->LA_total = ri_level_a_weighted(res->L_total, r);
    if (phys) {
        res->LA_rail = ri_level_a_weighted(res->L_rail, r);
        res->LA_sleeper = ri_level_a_weighted(res->L_sleeper, r);
    }
}

/* Levels may be -inf (no energy) but not NaN or +inf. */
static int check_levels(const double *L, size_t lo, size_t hi, const char *what, ri_error *err)
{
    for (size_t i = lo; i <= hi; i++) {
        if (isnan(L[i]) || L[i] == INFINITY) {
            return ri_error_set(err, RI_ERR_INPUT, "%s level of band %zu is %g", what, i, L[i]);
        }
    }
    return RI_OK;
}

/* The band range r and the equivalent roughness L_req over it (both entry points). */
static int check_roughness(const double L_req[RI_BANDS_N], ri_band_range r, ri_error *err)
{
    const int rc = check_range(r, err);
    return rc != RI_OK ? rc : check_levels(L_req, r.lo, r.hi, "equivalent roughness", err);
}

int ri_radiation_predict(const ri_radiation_model *m, const double L_req[RI_BANDS_N],
                         ri_band_range r, ri_radiation_result *res, ri_error *err)
{
    if (!m || !L_req || !res) {
        return ri_error_set(err, RI_ERR_NULL, "radiation model, roughness or result is NULL");
    }
    const int rc = check_roughness(L_req, r, err);
    if (rc != RI_OK) {
        return rc;
    }
    compose(m, L_req, r, m->cfg.joint_correction != 0, res);
    return RI_OK;
}

/* ---------------------------------------------------------------- rolling noise */

void ri_rolling_config_default(ri_rolling_config *c, double V)
{
    c->V = V;
    c->wheel_rough = RI_CNOSSOS_WHEEL_CAST_IRON;
    c->rail_rough = RI_CNOSSOS_RAIL_E;
    c->contact = RI_CNOSSOS_A3_AUTO;
}

int ri_rolling_roughness(const ri_radiation_model *m, const ri_rolling_config *rc,
                         double L_tot[RI_WAVEBANDS_N], ri_error *err)
{
    if (!m || !rc || !L_tot) {
        return ri_error_set(err, RI_ERR_NULL, "model, rolling config or output is NULL");
    }
    const ri_cnossos_contact ct =
        rc->contact == RI_CNOSSOS_A3_AUTO
            ? ri_cnossos_contact_nearest(m->cfg.W, 2.0 * m->cfg.wheel.r)
            : rc->contact;
    const double *w = ri_cnossos_column(RI_CNOSSOS_G1A, rc->wheel_rough, NULL);
    const double *t = ri_cnossos_column(RI_CNOSSOS_G1B, rc->rail_rough, NULL);
    const double *a3 = ri_cnossos_column(RI_CNOSSOS_G2, ct, NULL);
    if (!w || !t || !a3) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "roughness class (wheel %d, rail %d) or contact "
                            "filter %d is unknown",
                            (int)rc->wheel_rough, (int)rc->rail_rough, (int)ct);
    }
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        L_tot[j] = level_add(w[j], t[j]) + a3[j]; /* eq. (2.3.7) of the directive */
    }
    return RI_OK;
}

/* Whether the band of log10 centre c (half-width LOG_HALF_BAND) lies within [lo, hi]. */
static int inside(double c, double lo, double hi)
{
    const double tol = 1e-9;
    return c - LOG_HALF_BAND >= lo - tol && c + LOG_HALF_BAND <= hi + tol;
}

/* Energetic sum where b may be -inf (no energy); a NaN a (band not covered) takes b. */
static double level_add_or(double a, double b)
{
    if (isnan(a)) {
        return b;
    }
    return b == -INFINITY ? a : level_add(a, b);
}

/* Frequency bands fully inside the wavelength grid at V (r.lo > r.hi if none). */
static ri_band_range rolling_bands(double V)
{
    const double lo = log10(V / ri_waveband_centre(0)) - LOG_HALF_BAND;
    const double hi = log10(V / ri_waveband_centre(RI_WAVEBANDS_N - 1)) + LOG_HALF_BAND;
    ri_band_range r = {RI_BANDS_N, 0};
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        if (inside(log10(ri_band_centre(i)), lo, hi)) {
            r.lo = i < r.lo ? i : r.lo;
            r.hi = i;
        }
    }
    return r;
}

int ri_rolling_noise(const ri_radiation_model *m, const ri_rolling_config *rc,
                     ri_radiation_result *res, ri_error *err)
{
    return ri_rolling_noise_with(m, rc, NULL, NULL, res, err);
}

int ri_rolling_noise_with(const ri_radiation_model *m, const ri_rolling_config *rc,
                          const double L_add_lambda[RI_WAVEBANDS_N],
                          const double L_add_f[RI_BANDS_N], ri_radiation_result *res,
                          ri_error *err)
{
    if (!res) {
        return ri_error_set(err, RI_ERR_NULL, "rolling noise result is NULL");
    }
    double L_tot[RI_WAVEBANDS_N];
    int st = ri_rolling_roughness(m, rc, L_tot, err);
    if (st != RI_OK) {
        return st;
    }
    if (!positive_finite(rc->V)) {
        return ri_error_set(err, RI_ERR_INPUT, "speed V must be finite and > 0 (got %g m/s)",
                            rc->V);
    }
    if (L_add_lambda && check_levels(L_add_lambda, 0, RI_WAVEBANDS_N - 1,
                                     "added wavelength-band roughness", err) != RI_OK) {
        return RI_ERR_INPUT;
    }
    if (L_add_f && check_levels(L_add_f, 0, RI_BANDS_N - 1, "added roughness", err) != RI_OK) {
        return RI_ERR_INPUT;
    }
    for (size_t j = 0; L_add_lambda && j < RI_WAVEBANDS_N; j++) {
        L_tot[j] = level_add_or(L_tot[j], L_add_lambda[j]); /* eq. (2.3.11), after A_3 */
    }
    const ri_band_range r = rolling_bands(rc->V);
    if (r.lo > r.hi) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "no frequency band is covered by the roughness "
                            "wavelengths at V = %g m/s",
                            rc->V);
    }
    double L_f[RI_BANDS_N];
    st = ri_wave_to_freq_bands(L_tot, rc->V, r, L_f, err);
    if (st != RI_OK) {
        return st;
    }
    for (size_t i = r.lo; L_add_f && i <= r.hi; i++) {
        L_f[i] = level_add_or(L_f[i], L_add_f[i]);
    }
    compose(m, L_f, r, 0, res);
    return RI_OK;
}

/* ---------------------------------------------------------------- impact roughness */

int ri_impact_roughness(const double L_req[RI_BANDS_N], ri_band_range r, double T, double V,
                        double n_l, double L_imp[RI_WAVEBANDS_N], size_t *j_lo, size_t *j_hi,
                        ri_error *err)
{
    if (!L_req || !L_imp || !j_lo || !j_hi) {
        return ri_error_set(err, RI_ERR_NULL, "impact roughness argument is NULL");
    }
    const int rc = check_roughness(L_req, r, err);
    if (rc != RI_OK) {
        return rc;
    }
    if (!positive_finite(T) || !positive_finite(V) || !positive_finite(n_l)) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "T, V and n_l must be finite and > 0 (got %g s, %g m/s, %g 1/m)", T,
                            V, n_l);
    }
    /* the window's energy spread over the time 1/(V n_l) between joints */
    const double spread = 10.0 * log10(T * V * n_l);
    double L_f[RI_BANDS_N];
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        L_f[i] = (i >= r.lo && i <= r.hi) ? L_req[i] + spread : NAN;
    }
    const double lo = log10(ri_band_centre(r.lo)) - LOG_HALF_BAND;
    const double hi = log10(ri_band_centre(r.hi)) + LOG_HALF_BAND;
    size_t a = RI_WAVEBANDS_N, b = 0;
    for (size_t j = 0; j < RI_WAVEBANDS_N; j++) {
        L_imp[j] = NAN;
        if (inside(log10(V / ri_waveband_centre(j)), lo, hi)) {
            a = j < a ? j : a;
            b = j;
        }
    }
    if (a > b) {
        return ri_error_set(
            err, RI_ERR_INPUT,
            "no wavelength band is covered by the frequency bands at V = %g m/s", V);
    }
    const int rc_bands = ri_freq_to_wave_bands(L_f, r, V, a, b, L_imp, err);
    if (rc_bands != RI_OK) {
        return rc_bands;
    }
    *j_lo = a;
    *j_hi = b;
    return RI_OK;
}
