/* receptance.c — the receptance (Fig. 6) and the joint corrections C1, C1 C2 with the
 * contact filter (Fig. 11) as outputs (issue 11): "receptance" of a track (response model
 * with output.receptance, and each GET /v1/presets track), "joint_corrections" and
 * "contact_filter_db" of a case with the analysis.
 *
 * Design: the curves come from the core's ri_rational_compare_curve, on the grid the fit
 * report is computed on, and the report numbers from ri_rational_compare: what is plotted is
 * what the report measures. */
#include <complex.h>
#include <math.h>
#include <stdlib.h>

#include "api_internal.h"
#include "railimpact/wheel.h"

#define RAD_TO_DEG (180.0 / 3.14159265358979323846)
#define N_CURVE RI_RATIONAL_COMPARE_N

/* {"magnitude_m_per_n": [...], "phase_deg": [...]} of H[0..n). */
static json_t *complex_json(const double complex *H, size_t n, int phase, double *buf, ri_jb *b)
{
    json_t *o = ri_jb_object(b);
    for (size_t i = 0; i < n; i++) {
        buf[i] = cabs(H[i]);
    }
    ri_jb_set(b, o, "magnitude_m_per_n",
              ri_jb_array(b, "magnitude_m_per_n", buf, n, 1.0, NULL));
    if (phase) {
        for (size_t i = 0; i < n; i++) {
            buf[i] = carg(H[i]) * RAD_TO_DEG;
        }
        ri_jb_set(b, o, "phase_deg", ri_jb_array(b, "phase_deg", buf, n, 1.0, NULL));
    }
    return o;
}

json_t *ri_api_receptance_json(const ri_track_params *p, const ri_rational *h,
                               const ri_wheel *w, ri_jb *b)
{
    double *fr = malloc((size_t)2 * N_CURVE * sizeof *fr);
    double complex *H = malloc((size_t)3 * N_CURVE * sizeof *H);
    ri_fit_report rep;
    json_t *o = NULL;
    if (!fr || !H || b->failed) {
        ri_jb_fail(b, 1, "receptance");
    } else if (ri_rational_compare_curve(h, p, RI_API_FIT_F_LO, RI_API_FIT_F_HI, fr, H,
                                         H + N_CURVE, NULL) != RI_OK ||
               ri_rational_compare(h, p, RI_API_FIT_F_LO, RI_API_FIT_F_HI, &rep, NULL) !=
                   RI_OK) {
        ri_jb_fail(b, 2, "receptance");
    } else {
        double *tmp = fr + N_CURVE;
        o = ri_jb_object(b);
        ri_jb_set(b, o, "frequency_hz", ri_jb_array(b, "frequency_hz", fr, N_CURVE, 1.0, NULL));
        ri_jb_set(b, o, "full", complex_json(H, N_CURVE, 1, tmp, b));
        ri_jb_set(b, o, "fit", complex_json(H + N_CURVE, N_CURVE, 1, tmp, b));
        double complex *ratio = H + (size_t)2 * N_CURVE;
        for (size_t i = 0; i < N_CURVE; i++) {
            ratio[i] = H[N_CURVE + i] / H[i];
            tmp[i] = 20.0 * log10(cabs(ratio[i]));
        }
        ri_jb_set(b, o, "error_db", ri_jb_array(b, "error_db", tmp, N_CURVE, 1.0, NULL));
        for (size_t i = 0; i < N_CURVE; i++) {
            tmp[i] = carg(ratio[i]) * RAD_TO_DEG;
        }
        ri_jb_set(b, o, "phase_error_deg",
                  ri_jb_array(b, "phase_error_deg", tmp, N_CURVE, 1.0, NULL));
        ri_jb_num(b, o, "max_error_db", rep.max_err_db);
        ri_jb_num(b, o, "max_error_at_hz", rep.f_max_err);
        ri_jb_num(b, o, "rms_error_db", rep.rms_err_db);
        ri_jb_num(b, o, "max_phase_error_deg", rep.max_phase_err_deg);
        if (w) {
            for (size_t i = 0; i < N_CURVE; i++) {
                H[i] = ri_wheel_receptance(w, 2.0 * 3.14159265358979323846 * fr[i]);
            }
            ri_jb_set(b, o, "wheel", complex_json(H, N_CURVE, 0, tmp, b));
        }
    }
    free(fr);
    free(H);
    return o;
}

void ri_api_corrections_json(const ri_request *rq, size_t i, json_t *o, ri_jb *b)
{
    if (!rq->receptance_out || b->failed) {
        return;
    }
    double v[RI_F_COUNT];
    size_t g;
    ri_api_case_values(rq, i, v, &g);
    ri_radiation_info in;
    const ri_radiation_model *m = rq->rad[ri_api_subgrid_index(rq, i, ri_api_field_wheel)];
    if (ri_radiation_model_info(m, &in, NULL) != RI_OK) {
        ri_jb_fail(b, 2, "joint_corrections");
        return;
    }
    const size_t lo = rq->bands.lo, hi = rq->bands.hi;
    json_t *c = ri_jb_object(b);
    ri_jb_set(b, c, "c1_db", ri_jb_levels(b, "c1_db", in.C1_db, lo, hi));
    ri_jb_set(b, c, "c1c2_db", ri_jb_levels(b, "c1c2_db", in.C1C2_db, lo, hi));
    ri_jb_set(b, o, "joint_corrections", c);
    const ri_cnossos_contact col = ri_cnossos_contact_nearest(
        v[RI_F_LOAD] * ri_api_fields[RI_F_LOAD].to_si, 2.0 * v[RI_F_RADIUS]);
    size_t n = 0;
    const double *A3 = ri_cnossos_column(RI_CNOSSOS_G2, (int)col, &n);
    double lam[RI_WAVEBANDS_N];
    for (size_t j = 0; j < n && j < RI_WAVEBANDS_N; j++) {
        lam[j] = ri_waveband_nominal(j) * 1e3;
    }
    json_t *a = ri_jb_object(b);
    ri_jb_str(b, a, "column", ri_cnossos_column_name(RI_CNOSSOS_G2, (int)col));
    ri_jb_set(b, a, "wavelength_mm", ri_jb_array(b, "wavelength_mm", lam, n, 1.0, NULL));
    ri_jb_set(b, a, "level_db", ri_jb_array(b, "level_db", A3, n, 1.0, NULL));
    ri_jb_set(b, o, "contact_filter_db", a);
}
