/* history.c — the returned "history" on its own uniform grid, from the simulated record.
 *
 * Design: with the analysis, a case is simulated once at analysis.sample_rate_hz (the
 * spectrum needs the fine record) and the history is produced from that record on the
 * grid t_k = k / fs_history, k integer (t = 0 is a grid point, and the grid starts at the
 * first k / fs_history >= the start of the lead-in, as a direct run at fs_history would).
 * Without the analysis, or when both rates are equal, the record is the history and is
 * borrowed as it is.
 *
 * Accuracy. The core's samples are its dense output of one integration whose steps do not
 * depend on the sample rate; a sample is the same function of t at any rate. So:
 *  - When t_k falls on a sample of the record (fs / fs_history an integer: the default
 *    100 kHz / 20 kHz), the sample is copied: exact decimation, the same numbers as a
 *    direct run at fs_history (t_k = k / fs_history and (R k) / fs are the same double).
 *  - Otherwise x_w and x_r are interpolated by 4-point Lagrange cubics of the record. They
 *    are C2 (the force is continuous), so the error is at most 0.0234 h^4 max|x''''| with
 *    h = 1 / fs (0.042 h^4 in the first and last interval, which lie in the quiet lead-in
 *    and the settled tail); where the force has a kink (gap corners, loss of contact) x'''
 *    jumps and the local error is O(h^3 |jump of x'''|). x_o, which has the kinks, is not
 *    interpolated but evaluated exactly on the trajectory at z = V t, and the force is
 *    recomputed from eq. (7), f = C_H (delta0 + x_w - x_r - x_o)^(3/2), zero inside the
 *    located loss-of-contact intervals, as the core does. test_history_resampled_rate in
 *    tests/unit/test_api.c measures 100 kHz -> 30 kHz against a direct 30 kHz run: the
 *    force agrees to better than 1e-4 of the peak force (docs/api.md gives the figure). */
#include <math.h>
#include <stdlib.h>

#include "api_internal.h"

void ri_api_history_free(ri_api_history *h)
{
    if (h) {
        free(h->buf);
        *h = (ri_api_history){0};
    }
}

static void borrow(const ri_sim_result *res, ri_api_history *h)
{
    *h = (ri_api_history){.n = res->n,
                          .t = res->t,
                          .f = res->f,
                          .x_w = res->x_w,
                          .x_r = res->x_r,
                          .x_o = res->x_o};
}

/* 4-point Lagrange cubic through x[m..m+3] at fractional position s (0..3) from m. */
static double lagrange4(const double *x, size_t m, double s)
{
    const double s1 = s - 1.0, s2 = s - 2.0, s3 = s - 3.0;
    return -x[m] * s1 * s2 * s3 / 6.0 + x[m + 1] * s * s2 * s3 / 2.0 -
           x[m + 2] * s * s1 * s3 / 2.0 + x[m + 3] * s * s1 * s2 / 6.0;
}

/* Is t inside a located loss-of-contact interval? *li walks the sorted intervals. */
static int in_loss(const ri_sim_result *res, double t, size_t *li)
{
    while (*li < res->n_loss && res->loss[*li].end < t) {
        (*li)++;
    }
    return *li < res->n_loss && res->loss[*li].start <= t;
}

typedef struct fine_rec {
    const ri_sim_result *res;
    const ri_trajectory *traj;
    double fs;     /* rate of the record, Hz */
    long i0;       /* the record's first sample is i0 / fs */
    double V;      /* m/s */
    double C_H;    /* N/m^1.5 */
    double delta0; /* static Hertz compression, m */
    size_t cursor, li;
} fine_rec;

/* Sample j of the record, or the interpolation at t (position p in samples). */
static void sample_at(fine_rec *r, double t, double p, double out[5])
{
    const ri_sim_result *res = r->res;
    const double j = floor(p + 0.5);
    if (fabs(p - j) < 1e-9 && j >= 0.0 && j <= (double)(res->n - 1)) {
        const size_t i = (size_t)j; /* on a sample: exact decimation */
        out[1] = res->f[i];
        out[2] = res->x_w[i];
        out[3] = res->x_r[i];
        out[4] = res->x_o[i];
        return;
    }
    double m = floor(p) - 1.0;
    m = fmin(fmax(m, 0.0), (double)(res->n - 4));
    out[2] = lagrange4(res->x_w, (size_t)m, p - m);
    out[3] = lagrange4(res->x_r, (size_t)m, p - m);
    out[4] = ri_trajectory_eval(r->traj, r->V * t, NULL, &r->cursor);
    const double d = r->delta0 + out[2] - out[3] - out[4];
    out[1] = (!in_loss(res, t, &r->li) && d > 0.0) ? r->C_H * d * sqrt(d) : 0.0; /* eq. (7) */
}

int ri_api_history_make(const ri_sim_result *res, const ri_sim_config *cfg,
                        const ri_trajectory *traj, double fs, ri_api_history *h)
{
    *h = (ri_api_history){0};
    if (cfg->sample_rate == fs || res->n < 4) {
        borrow(res, h);
        return 0;
    }
    double zb, ze, xe;
    ri_trajectory_extent(traj, &zb, &ze, &xe);
    const double t_start = (zb - cfg->lead_in) / cfg->V; /* as the core's run starts */
    const double t_last = res->t[res->n - 1];
    const long k0 = (long)ceil(t_start * fs - 1e-9), k1 = (long)floor(t_last * fs + 1e-9);
    const size_t n = k1 >= k0 ? (size_t)(k1 - k0 + 1) : 0;
    h->buf = malloc(5 * (n ? n : 1) * sizeof *h->buf);
    if (!h->buf) {
        return -1;
    }
    const double W_CH = cfg->W / cfg->wheel.C_H;
    fine_rec r = {.res = res,
                  .traj = traj,
                  .fs = cfg->sample_rate,
                  .i0 = lround(res->t0 * cfg->sample_rate),
                  .V = cfg->V,
                  .C_H = cfg->wheel.C_H,
                  .delta0 = cbrt(W_CH * W_CH)}; /* eq. (7) at f = W, as in the core */
    double *ch[5];
    for (size_t c = 0; c < 5; c++) {
        ch[c] = h->buf + c * n;
    }
    for (size_t i = 0; i < n; i++) {
        const long k = k0 + (long)i;
        const double t = (double)k / fs; /* the core's grid formula */
        double s[5];
        sample_at(&r, t, (double)k * r.fs / fs - (double)r.i0, s);
        ch[0][i] = t;
        for (size_t c = 1; c < 5; c++) {
            ch[c][i] = s[c];
        }
    }
    *h = (ri_api_history){.n = n,
                          .t = ch[0],
                          .f = ch[1],
                          .x_w = ch[2],
                          .x_r = ch[3],
                          .x_o = ch[4],
                          .buf = h->buf};
    return 0;
}
