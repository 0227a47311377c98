/* sim.c — time-domain wheel/rail interaction (section 3, eqs 5–7): the driver.
 *
 * Design: in contact, one implicit exponential step of sim_step.c with the force a cubic
 * Hermite over the step (through f and df/dt at both ends: the start's from the state,
 * the end's implicit with the end force; fourth order) carries the solution; the same
 * step with the force quadratic (third order), linearised about it, gives the error
 * estimate (RI_SIM_SCHEME_EXP4: one scalar Hertz solve per attempt), plus x_o's deviation
 * from its cubic at mid-step. The former schemes are kept for comparison: RI_SIM_SCHEME_EXP3
 * (quadratic force, embedded linear-force estimate) and RI_SIM_SCHEME_DOUBLING (one step
 * of h against two of h/2: the error estimate and, by local Richardson extrapolation, a
 * third-order result; three solves per attempt). Step sizes live on a geometric ladder
 * h_max 2^(-k/8) whose coefficients are cached in the workspace (reused across runs with
 * the same wheel, track and h_max; the model's poles too); steps cut short by a kink of
 * x_o or by an event use coefficients computed on the fly. Two regimes: CONTACT
 * (implicit Hertz force, error-controlled, step capped at 1/2.5 of the shortest track
 * period for EXP4, inside its stable range, 1/5 for the others) and FREE (f = 0, exact;
 * checked by the cubic Hermite of delta for a brief re-contact: EXP4 bounds that
 * Hermite's error from the exact free motion and steps by the distance from contact,
 * the others cap the step at 1/20 of the period and by the accuracy of the Hermite
 * output). Loss of contact and re-contact are located on the step length (Newton/secant from
 * the root of the step's cubic Hermite of delta, Illinois as the fallback) and stepped onto
 * exactly. Output samples, peaks and minima come from the cubic
 * Hermite interpolants of x_w, x_r (and delta) on accepted steps, with exact end
 * derivatives (EXP4's free-flight samples from the exact free motion; the default's force
 * samples from the step's own force cubic where x_o is constant). The default ends the run
 * on the solution of the system linearised about the static state with the square of the
 * Hertz law as its forcing (sim_lin.c), once the force has settled so close to W past the
 * joint that what this model leaves out is below 0.1 rtol W: one step, with the settling
 * criterion checked on that solution and the window's start located in time. See
 * docs/time-domain.md. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "sim_impl.h"
#include "track_impl.h"

#define LADDER_PER_OCTAVE 8
#define LADDER_N (LADDER_PER_OCTAVE * 40 + 1)
#define SETTLE_HOLD 0.020   /* s the settling criterion must hold */
#define POLL_EVERY 256      /* steps between should_stop polls */
#define EVENT_TOL_ABS 1e-12 /* s, event location */
#define EVENT_TOL_REL 1e-10 /* relative to the step length */
#define EVENT_TOL_D 2e-2    /* or delta at the located end within this x rtol delta0 of 0 */
#define KINK_MIN_GAP 1e-13  /* s: breakpoints closer than this are merged */
#define CONTACT_DIV 5.0     /* contact step cap: shortest track period / 5 */
#define CONTACT_DIV4 2.5    /* EXP4: T_min / 2.5 (h |p| <= 2.5, far below its unstable 3.9) */
#define FREE_DIV 20.0       /* free-flight step cap: shortest track period / 20 */
#define J_MAX_COUNT 28      /* rung changes -19 .. +8 of the controller */
#define GRAZE 1e-3          /* in-step crossings shallower than GRAZE rtol delta0 are ignored */
#define FREE_MARGIN 0.25    /* EXP4 free flight: Hermite error of delta <= 1/4 of -delta */
#define TWO_PI 6.283185307179586476925286766559

#define RI_SIM_DEFAULT_RTOL 1e-5
#define EMBEDDED_AS_DOUBLED 0.75 /* EXP3 estimate in the measure of step doubling */
#define EMBEDDED4_SCALE 1.0      /* EXP4: the embedded third-order step's local error */
#define REJECT_UNSOLVED 1e3      /* error of an EXP4 attempt whose end force was not found */
#define TAIL_LIN_TOL                                                                           \
    0.1                 /* linear tail: the force its model leaves out <= TAIL_LIN_TOL rtol W */
#define TAIL_QUAD 1     /* the tail's model includes the second-order term of eq. (7) */
#define TAIL_POW 3      /* its left-out force goes as the amplitude^3 (without the term: 2) */
#define TAIL_PRUNE 1e-2 /* modes below this fraction of every output's scale are dropped */
#define TAIL_GRID 0.5   /* settling checked every TAIL_GRID h_max in the tail */
#define TAIL_SETTLE_TOL 1e-7 /* s: the start of the settled window, located in the tail */

/* What the ladder coefficients depend on. */
typedef struct ladder_key {
    double M, K, c, h_max;
    ri_rational track;
} ladder_key;

struct ri_sim {
    ladder_key key;
    int key_valid;
    /* the model of the last run (poles and residues need an eigensolver): reused while the
     * wheel, track and W are the same */
    ri_sim_model model;
    ri_wheel model_wheel;
    ri_rational model_track;
    double model_W;
    int model_valid;
    ri_sim_lin lin; /* the model's linearisation (sim_lin.c), made on the first tail */
    int lin_state;  /* 0: not made yet for this model, 1: usable, -1: not usable */
    /* the rungs, made on first use (ladder_ok[k]) and stored in order of first use: rung k is
     * ladder[ladder_slot[k] - 1] (0: no slot yet), so a case's ~15 rungs share 2-3 pages
     * instead of one page each (13-18 page faults in a process's first case) */
    ri_sim_coef ladder[LADDER_N];
    unsigned char ladder_ok[LADDER_N];
    unsigned short ladder_slot[LADDER_N];
    int ladder_n; /* slots handed out */
    /* output buffers, grown geometrically and kept between runs */
    double *buf[5]; /* t, f, x_w, x_r, x_o */
    size_t cap[5];  /* of each: only the buffers an output writes are grown */
    ri_interval *loss;
    size_t loss_cap;
    long locate_trials; /* the last run's event location trials (ri_sim_locate_trials) */
    double thr[2][J_MAX_COUNT]; /* the controller's thresholds, q = 3 and 4 (controller_init) */
    int thr_ok;
};
/* ri_sim_new zeroes the members before the ladder and from ladder_ok on */
_Static_assert(offsetof(ri_sim, ladder_ok) ==
                   offsetof(ri_sim, ladder) + sizeof(ri_sim_coef) * LADDER_N,
               "ladder_ok follows the ladder");

/* A point at a step end: values and time derivatives (Hermite data). */
typedef struct pt {
    double t, xw, dxw, xr, dxr, xo, dxo;
    double d, dd; /* delta and d(delta)/dt (pt_set_delta), read at every attempt */
} pt;

/* One attempted step. */
typedef struct trial {
    ri_sim_state y;
    double g, d, err;
    double xo, dxo; /* x_o and d x_o/dt at the end (slope on the right) */
    int has_rail;   /* rail: x_r, d x_r/dt of y (EXP4 steps), else computed from y */
    ri_sim_rail rail;
} trial;

/* Cubic Hermite on u in [0, 1]: H(u) = A u^3 + B u^2 + s0 u + y0 (s = slope * h). */
typedef struct cubic {
    double A, B, s0, y0;
} cubic;

/* One user of x_o: its piece at hand and search cursor (the integration and the output
 * sweep each have one). */
typedef struct xo_cache {
    ri_trajectory_piece p;
    size_t cur;
} xo_cache;

typedef struct run {
    ri_sim *ws;
    ri_sim_model m;
    const ri_sim_config *cfg;
    const ri_trajectory *traj;
    double V, h_max, h_free, t_start, t_limit, t_past;
    double z_lo, z_hi, xo_end;       /* x_o is 0 below z_lo and xo_end from z_hi on */
    double dt_out;                   /* 1 / sample_rate */
    xo_cache xo_int, xo_mid, xo_out; /* x_o for the step ends, the mid-steps, the samples */
    /* kinks as times */
    const double *kink_z;
    size_t n_kinks, ik;
    double t_kink; /* s: the time of kink ik */
    /* integration state at time a.t */
    ri_sim_state y;
    double g;
    int contact, k, k_free;
    int exp4;           /* the contact scheme is EXP4 (or EXP4_NONLINEAR) */
    int lean;           /* RI_SIM_SCHEME_EXP4: the linear tail, force samples from the
                         * step's own cubic where x_o is constant */
    int exact_free;     /* EXP4: free flight by margin, exact samples (docs/time-domain.md) */
    double free_margin; /* m: how far the cubic Hermite of delta may be off over this free
                         * step (0: the step's own bound keeps it below rtol delta0) */
    double einf, qinf_re[RI_SIM_MAX_MODES], qinf_im[RI_SIM_MAX_MODES]; /* free-flight limits */
    double Edt_e, Edt_re[RI_SIM_MAX_MODES], Edt_im[RI_SIM_MAX_MODES];  /* e^{lambda dt_out} */
    int restart;      /* the next contact step starts at a kink or an event (doubled) */
    int tail;         /* the linear tail may still start (EXP4, a usable linearisation) */
    double tail_dpre; /* m: |delta - delta0| above which the tail cannot start */
    double tail_gmax; /* N: 1.65 W / delta0 tail_dpre, |g| above which it cannot start */
    double tail_scale[RI_SIM_LIN_OUT]; /* what counts as negligible per output (x TAIL_PRUNE) */
    double tail_thr[3];                /* settling thresholds of |g|, |v|, |x_r| (settled()) */
    double tail_next;                  /* s: the next time the tail start is tried */
    pt a;
    /* output */
    long i0;  /* grid index of the first sample: t_i = (i0 + i) / fs */
    size_t n; /* samples written */
    size_t n_loss;
    double peak_d, peak_t, min_d, min_t;
    double settle_start;
    long attempts, n_steps, n_rej, n_events, n_locate;
    const double *thr; /* controller thresholds (the workspace's) */
    int j_last;        /* the controller's last rung change */
    double inv_tol;    /* 1 / (rtol delta0): the step error's scale */
    int guess_ok;      /* guess_c holds the last contact step's Hermite of delta */
    cubic guess_c;
    double guess_inv_h;
} run;

static const double ladder_base[LADDER_PER_OCTAVE] = {
    1.0,
    0.91700404320467123174354159479414, /* 2^(-1/8) */
    0.84089641525371454303112547623321,
    0.77110541270397041179298686070179,
    0.70710678118654752440084436210485,
    0.64841977732550475428252681797329,
    0.59460355750136053335874998528024,
    0.54525386633262882960005470314520,
};

/* ---------------------------------------------------------------- workspace */

int ri_sim_new(ri_sim **out, ri_error *err)
{
    if (!out) {
        return ri_error_set(err, RI_ERR_NULL, "ri_sim_new: out is NULL");
    }
    /* malloc, and zero all but the ladder: its rungs (198 of the workspace's ~203 KB) are
     * only read once ri_sim_coef_make has filled them (ladder_ok). calloc zeroed them all
     * whenever the heap was not fresh (a daemon's worker, bench_parse --predict): ~40 page
     * faults in a process's first case, 5-23 us each on the team's VM. */
    ri_sim *ws = malloc(sizeof *ws);
    if (!ws) {
        *out = NULL;
        return ri_error_set(err, RI_ERR_NOMEM, "ri_sim_new: out of memory");
    }
    memset(ws, 0, offsetof(ri_sim, ladder));
    memset(ws->ladder_ok, 0, sizeof *ws - offsetof(ri_sim, ladder_ok));
    *out = ws;
    return RI_OK;
}

void ri_sim_free(ri_sim **p)
{
    if (!p || !*p) {
        return;
    }
    for (int i = 0; i < 5; i++) {
        free((*p)->buf[i]);
    }
    free((*p)->loss);
    free(*p);
    *p = NULL;
}

long ri_sim_locate_trials(const ri_sim *ws)
{
    return ws ? ws->locate_trials : 0;
}

void ri_sim_result_free(ri_sim_result *res)
{
    if (!res) {
        return;
    }
    if (!res->borrowed) {
        free(res->t ? res->t : res->f); /* the base of the block holding the arrays */
    }
    free(res->loss);
    memset(res, 0, sizeof *res);
}

/* Room for n samples in the buffers the output writes: f (buf[1]) always, the other four
 * when all are sampled. Growing all five for a force-only run made realloc copy four unused
 * arrays into new pages: ~47 page faults in a fresh process's first case, 11-21 us each on
 * the team's VM, and on every repeat of a CLI-style request (a new workspace each). */
static int ws_grow(ri_sim *ws, size_t n, int all)
{
    for (int i = 0; i < 5; i++) {
        if ((i != 1 && !all) || n <= ws->cap[i]) {
            continue;
        }
        size_t cap = ws->cap[i] ? ws->cap[i] : 4096;
        while (cap < n) {
            cap *= 2;
        }
        double *p = realloc(ws->buf[i], cap * sizeof *p);
        if (!p) {
            return RI_ERR_NOMEM;
        }
        ws->buf[i] = p;
        ws->cap[i] = cap;
    }
    return RI_OK;
}

static inline int ws_reserve(ri_sim *ws, size_t n, int all)
{
    /* the usual case, inline (t, x_w, x_r, x_o grow together, only with all) */
    return n <= ws->cap[1] && (!all || n <= ws->cap[0]) ? RI_OK : ws_grow(ws, n, all);
}

static int ws_push_loss(ri_sim *ws, size_t n, double t)
{
    if (n >= ws->loss_cap) {
        const size_t cap = ws->loss_cap ? 2 * ws->loss_cap : 16;
        ri_interval *p = realloc(ws->loss, cap * sizeof *p);
        if (!p) {
            return RI_ERR_NOMEM;
        }
        ws->loss = p;
        ws->loss_cap = cap;
    }
    ws->loss[n].start = t;
    ws->loss[n].end = t;
    return RI_OK;
}

/* ---------------------------------------------------------------- config */

void ri_sim_config_default(ri_sim_config *c)
{
    if (!c) {
        return;
    }
    memset(c, 0, sizeof *c);
    ri_wheel_table1(&c->wheel);
    ri_rational_wu_thompson_2003(&c->track);
    c->sample_rate = 20000.0;
    c->rtol = RI_SIM_DEFAULT_RTOL;
    c->lead_in = 0.1;
    c->min_duration = 0.0;
    c->settle_tol = 1e-4;
    c->max_duration = 5.0;
    c->max_steps = 2000000;
}

static void fill_defaults(ri_sim_config *c)
{
    c->sample_rate = c->sample_rate == 0.0 ? 20000.0 : c->sample_rate;
    c->rtol = c->rtol == 0.0 ? RI_SIM_DEFAULT_RTOL : c->rtol;
    c->lead_in = c->lead_in == 0.0 ? 0.1 : c->lead_in;
    c->settle_tol = c->settle_tol == 0.0 ? 1e-4 : c->settle_tol;
    c->max_duration = c->max_duration == 0.0 ? 5.0 : c->max_duration;
    c->max_steps = c->max_steps == 0 ? 2000000 : c->max_steps;
}

static int in_range(double x, double lo, double hi, int lo_open)
{
    return isfinite(x) && (lo_open ? x > lo : x >= lo) && x <= hi;
}

static int check_config(const ri_sim_config *c, ri_error *err)
{
    const struct {
        const char *name;
        double v, lo, hi;
        int lo_open;
    } q[] = {
        {"V (train speed, m/s)", c->V, 0.0, 150.0, 1},
        {"W (static contact force, N)", c->W, 0.0, 1e6, 1},
        {"sample_rate (Hz)", c->sample_rate, 1e3, 1e6, 0},
        {"rtol", c->rtol, 1e-12, 1e-2, 0},
        {"lead_in (m)", c->lead_in, 0.0, 100.0, 1},
        {"settle_tol", c->settle_tol, 0.0, 0.1, 1},
        {"max_duration (s)", c->max_duration, 0.0, 60.0, 1},
        {"min_duration (s)", c->min_duration, 0.0, c->max_duration, 0},
    };
    for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
        if (!in_range(q[i].v, q[i].lo, q[i].hi, q[i].lo_open)) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "sim config: %s must be in %c%g, %g] (got %g)", q[i].name,
                                q[i].lo_open ? '(' : '[', q[i].lo, q[i].hi, q[i].v);
        }
    }
    if (c->max_steps < 1 || c->max_steps > 1000000000L) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "sim config: max_steps must be in [1, 1e9] (got %ld)",
                            c->max_steps);
    }
    if (c->output != RI_SIM_OUTPUT_ALL && c->output != RI_SIM_OUTPUT_FORCE &&
        c->output != RI_SIM_OUTPUT_NONE) {
        return ri_error_set(err, RI_ERR_INPUT, "sim config: output must be 0, 1 or 2 (got %d)",
                            (int)c->output);
    }
    if (c->scheme != RI_SIM_SCHEME_EXP4 && c->scheme != RI_SIM_SCHEME_DOUBLING &&
        c->scheme != RI_SIM_SCHEME_EXP3 && c->scheme != RI_SIM_SCHEME_EXP4_NONLINEAR) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "sim config: scheme must be 0, 1, 2 or 3 (got %d)", (int)c->scheme);
    }
    if (c->max_duration * c->sample_rate > 2e7) {
        return ri_error_set(err, RI_ERR_INPUT,
                            "sim config: max_duration * sample_rate must be <= 2e7 samples "
                            "(got %g)",
                            c->max_duration * c->sample_rate);
    }
    const int rc = ri_wheel_check(&c->wheel, err);
    if (rc < 0) {
        return rc;
    }
    for (int i = 0; i < 4; i++) {
        if (!isfinite(c->track.a[i]) || !isfinite(c->track.b[i])) {
            return ri_error_set(err, RI_ERR_INPUT,
                                "sim config: track coefficient %c%d is not finite",
                                isfinite(c->track.a[i]) ? 'b' : 'a', i + 1);
        }
    }
    return RI_OK;
}

/* ---------------------------------------------------------------- ladder */

static int ladder_key_equal(const ladder_key *x, const ladder_key *y)
{
    return x->M == y->M && x->K == y->K && x->c == y->c && x->h_max == y->h_max &&
           ri_rational_equal(&x->track, &y->track);
}

static void ladder_prepare(run *r)
{
    ri_sim *ws = r->ws;
    const ladder_key key = {r->m.M, r->m.K, r->m.c, r->h_max, r->cfg->track};
    if (!ws->key_valid || !ladder_key_equal(&key, &ws->key)) {
        memset(ws->ladder_ok, 0, sizeof ws->ladder_ok);
        ws->key = key;
        ws->key_valid = 1;
    }
}

static double ladder_h(const run *r, int k)
{
    return ldexp(r->h_max * ladder_base[k % LADDER_PER_OCTAVE], -(k / LADDER_PER_OCTAVE));
}

static const ri_sim_coef *rung(run *r, int k)
{
    ri_sim *ws = r->ws;
    if (!ws->ladder_slot[k]) {
        ws->ladder_slot[k] = (unsigned short)++ws->ladder_n;
    }
    ri_sim_coef *c = &ws->ladder[ws->ladder_slot[k] - 1];
    if (!ws->ladder_ok[k]) {
        ri_sim_coef_make(&r->m, ladder_h(r, k), c);
        ws->ladder_ok[k] = 1;
    }
    return c;
}

/* Smallest rung with h_k <= h. */
static int rung_for(const run *r, double h)
{
    if (!(h < r->h_max)) {
        return 0;
    }
    const double x = (double)LADDER_PER_OCTAVE * log2(r->h_max / h);
    int k = (int)ceil(x - 1e-9);
    k = k < 0 ? 0 : k;
    while (k + 1 < LADDER_N && ladder_h(r, k) > h) {
        k++;
    }
    return k > LADDER_N - 1 - LADDER_PER_OCTAVE ? LADDER_N - 1 - LADDER_PER_OCTAVE : k;
}

/* ---------------------------------------------------------------- points */

/* x_o(z) (and dx_o/dz if slope) from the cached piece, replaced when z leaves it:
 * ri_trajectory_eval's values to rounding without its search and set-up per call. */
static inline double xo_eval(const ri_trajectory *traj, xo_cache *c, double z, double *slope)
{
    ri_trajectory_piece *p = &c->p;
    if (!(z < p->z1) || z < p->z0) {
        ri_trajectory_piece_at(traj, z, &c->cur, p);
    }
    const double t = (z - p->z0) * p->inv_h;
    if (slope) {
        *slope = (p->c1 + t * (2.0 * p->c2 + 3.0 * t * p->c3)) * p->inv_h;
    }
    return p->x0 + t * (p->c1 + t * (p->c2 + t * p->c3));
}

/* x_o at a sample position z. */
static inline double xo_sample(run *r, double z)
{
    return xo_eval(r->traj, &r->xo_out, z, NULL);
}

/* x_o and its rate at time t for the integration. */
RI_SIM_HOT double xo_at(run *r, double t, double *dxo)
{
    const double z = r->V * t;
    if (z >= r->z_hi || z < r->z_lo) { /* the constant pieces' values, without the lookup */
        *dxo = 0.0;
        return z >= r->z_hi ? r->xo_end : 0.0;
    }
    double slope = 0.0;
    const double xo = xo_eval(r->traj, &r->xo_int, r->V * t, &slope);
    *dxo = r->V * slope;
    return xo;
}

/* p->d, p->dd from its values and rates (after any change of them). */
static void pt_set_delta(const run *r, pt *p)
{
    p->d = r->m.delta0 + p->xw - p->xr - p->xo;
    p->dd = p->dxw - p->dxr - p->dxo;
}

/* Point at time t for state y, force perturbation g, x_o and its rate dxo. */
RI_SIM_HOT void make_point(const run *r, double t, const ri_sim_state *y, double g, double xo,
                           double dxo, pt *p)
{
    p->t = t;
    p->xw = ri_sim_xw(y);
    p->xr = ri_sim_xr(&r->m, y);
    p->dxw = ri_sim_dxw(&r->m, y, g);
    p->dxr = ri_sim_dxr(&r->m, y, g);
    p->xo = xo;
    p->dxo = dxo;
    pt_set_delta(r, p);
}

/* d x_o/dt just left of a kink at t (xo_eval gives the right slope). */
static double left_rate(run *r, double t)
{
    double slope = 0.0;
    const double z = r->V * t;
    (void)xo_eval(r->traj, &r->xo_int, z - 1e-9 * (1.0 + fabs(z)), &slope);
    return r->V * slope;
}

static double pt_delta(const pt *p)
{
    return p->d;
}
static double pt_ddelta(const pt *p)
{
    return p->dd;
}

/* max(a, b) without libm's fmax (a call: NaN semantics); the values here are finite. */
static inline double max2(double a, double b)
{
    return a > b ? a : b;
}

static cubic hermite_cubic(double y0, double s0, double y1, double s1)
{
    const cubic c = {2.0 * y0 + s0 - 2.0 * y1 + s1, -3.0 * y0 - 2.0 * s0 + 3.0 * y1 - s1, s0,
                     y0};
    return c;
}

static double cubic_at(const cubic *c, double u)
{
    return ((c->A * u + c->B) * u + c->s0) * u + c->y0;
}

static double hermite(double y0, double s0, double y1, double s1, double u)
{
    const cubic c = hermite_cubic(y0, s0, y1, s1);
    return cubic_at(&c, u);
}

/* Extrema of the cubic Hermite over [0, 1] (end points included). */
static void hermite_extrema(double y0, double s0, double y1, double s1, double *umax,
                            double *ymax, double *umin, double *ymin)
{
    *umax = y1 > y0 ? 1.0 : 0.0;
    *ymax = max2(y0, y1);
    *umin = y1 < y0 ? 1.0 : 0.0;
    *ymin = y0 < y1 ? y0 : y1;
    const double A = 2.0 * y0 + s0 - 2.0 * y1 + s1;
    const double B = -3.0 * y0 - 2.0 * s0 + 3.0 * y1 - s1;
    /* H'(u) = 3A u^2 + 2B u + s0 */
    double u[2];
    int nu = 0;
    const double qa = 3.0 * A, qb = 2.0 * B, qc = s0;
    if (fabs(qa) <= 1e-14 * (fabs(qb) + fabs(qc))) {
        if (qb != 0.0) {
            u[nu++] = -qc / qb;
        }
    } else {
        const double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            const double sq = sqrt(disc);
            const double qq = -0.5 * (qb + (qb >= 0.0 ? sq : -sq));
            u[nu++] = qq / qa;
            if (qq != 0.0) {
                u[nu++] = qc / qq;
            }
        }
    }
    for (int i = 0; i < nu; i++) {
        if (u[i] > 0.0 && u[i] < 1.0) {
            const double yv = hermite(y0, s0, y1, s1, u[i]);
            if (yv > *ymax) {
                *ymax = yv;
                *umax = u[i];
            }
            if (yv < *ymin) {
                *ymin = yv;
                *umin = u[i];
            }
        }
    }
}

/* ---------------------------------------------------------------- trials */

/* Step doubling with local extrapolation from the current state, step h. */
static void trial_contact(run *r, const ri_sim_coef *cf, const ri_sim_coef *ch, trial *T)
{
    const double h = cf->h, t = r->a.t;
    const double d_a = pt_delta(&r->a), dd_a = pt_ddelta(&r->a);
    double dxo_m;
    const double xo_m = xo_at(r, t + 0.5 * h, &dxo_m);
    const double xo_1 = xo_at(r, t + h, &T->dxo);
    T->xo = xo_1;
    T->has_rail = 0;
    ri_sim_state yf, ym, yh;
    double gf, gm, gh;
    /* half steps first; each Newton starts from the best prediction at hand */
    const double dm =
        ri_sim_step(&r->m, ch, &r->y, r->g, xo_m, 1, d_a + 0.5 * h * dd_a, &ym, &gm);
    const double dh = ri_sim_step(&r->m, ch, &ym, gm, xo_1, 1, 2.0 * dm - d_a, &yh, &gh);
    const double df = ri_sim_step(&r->m, cf, &r->y, r->g, xo_1, 1, dh, &yf, &gf);
    /* local extrapolation: y = yh + (yh - yf) / 3 (the base method is second order) */
    T->y.xM = yh.xM + (yh.xM - yf.xM) / 3.0;
    T->y.v = yh.v + (yh.v - yf.v) / 3.0;
    T->y.e = yh.e + (yh.e - yf.e) / 3.0;
    for (int k = 0; k < r->m.n_modes; k++) {
        T->y.q_re[k] = yh.q_re[k] + (yh.q_re[k] - yf.q_re[k]) / 3.0;
        T->y.q_im[k] = yh.q_im[k] + (yh.q_im[k] - yf.q_im[k]) / 3.0;
    }
    const double xr_h = ri_sim_xr(&r->m, &yh), xr_f = ri_sim_xr(&r->m, &yf);
    const double d = r->m.delta0 + ri_sim_xw(&T->y) - ri_sim_xr(&r->m, &T->y) - xo_1;
    T->d = d;
    T->g = r->m.C_H * d * sqrt(fabs(d)) - r->m.W; /* eq. (7), sign-extended */
    const double e_d = 1.5 * fabs(dh - df);       /* df/f = 1.5 d(delta)/delta */
    const double e_w = fabs(ri_sim_xw(&yh) - ri_sim_xw(&yf));
    const double e_r = fabs(xr_h - xr_f);
    T->err = fmax(e_d, fmax(e_w, e_r)) / (r->cfg->rtol * r->m.delta0);
}

/* The third-order step with its embedded estimate from the current state, step h. */
static void trial_contact3(run *r, const ri_sim_coef *cf, trial *T)
{
    const double h = cf->h;
    const double d_a = pt_delta(&r->a), dd_a = pt_ddelta(&r->a);
    /* df/dt = 1.5 C_H |delta|^(1/2) d(delta)/dt (eq. 7), exact from the state */
    const double gdot = 1.5 * r->m.C_H * sqrt(fabs(d_a)) * dd_a;
    T->xo = xo_at(r, r->a.t + h, &T->dxo);
    T->has_rail = 0;
    ri_sim_est est;
    T->d =
        ri_sim_step3(&r->m, cf, &r->y, r->g, gdot, T->xo, d_a + h * dd_a, &T->y, &T->g, &est);
    const double e_d = 1.5 * fabs(est.d); /* df/f = 1.5 d(delta)/delta */
    /* the same measure as step doubling's, which estimates the error of two half steps:
     * 3/4 of that of one full step for a local error ~ h^3 (1 - 2 (1/2)^3) */
    T->err = EMBEDDED_AS_DOUBLED * fmax(e_d, fmax(fabs(est.xw), fabs(est.xr))) /
             (r->cfg->rtol * r->m.delta0);
}

/* x_o at mid-step minus the cubic Hermite of its end data (x_o is a C^1 piecewise cubic:
 * nonzero where the step spans its nodes); 0 where x_o is constant over the step. */
RI_SIM_HOT double xo_off_cubic(run *r, double h, double xo1, double dxo1)
{
    const double t0 = r->a.t;
    if (!(r->V * t0 < r->z_hi && r->V * (t0 + h) > r->z_lo)) {
        return 0.0;
    }
    /* its own piece: the end and the middle of a step across a node lie in two pieces,
     * and one cache would switch between them at every attempt */
    const double xm = xo_eval(r->traj, &r->xo_mid, r->V * (t0 + 0.5 * h), NULL);
    return xm - (0.5 * (r->a.xo + xo1) + 0.125 * h * (r->a.dxo - dxo1));
}

/* The Newton guess of the end deflection of a contact step h from r->a: the last step's
 * Hermite of delta extrapolated (its error is of the order of a step's local error: Newton
 * then mostly stops after its first step), else the tangent. */
RI_SIM_HOT double end_guess(const run *r, double h, double d_a, double dd_a)
{
    return r->guess_ok ? cubic_at(&r->guess_c, 1.0 + h * r->guess_inv_h) : d_a + h * dd_a;
}

/* The fourth-order step with its embedded estimate from the current state, step h;
 * end_kink: the step ends on a kink of x_o (its own end rate is the left slope). */
RI_SIM_HOT void trial_contact4(run *r, const ri_sim_coef *cf, int end_kink, trial *T)
{
    const double h = cf->h, t1 = r->a.t + h;
    const double d_a = pt_delta(&r->a), dd_a = pt_ddelta(&r->a);
    const double gdot = 1.5 * r->m.C_H * sqrt(fabs(d_a)) * dd_a; /* eq. (7) */
    T->xo = xo_at(r, t1, &T->dxo);
    const double dxo1 = end_kink ? left_rate(r, t1) : T->dxo;
    const double eps_o = xo_off_cubic(r, h, T->xo, dxo1);
    ri_sim_est est;
    T->d = ri_sim_step4(&r->m, cf, &r->y, r->g, gdot, T->xo, dxo1, eps_o,
                        end_guess(r, h, d_a, dd_a), &T->y, &T->g, &est, &T->rail);
    T->has_rail = isfinite(T->d);
    if (!T->has_rail) { /* no end force found: reject, retry shorter */
        T->d = d_a;
        T->y = r->y;
        T->g = r->g;
        T->err = REJECT_UNSOLVED;
        return;
    }
    T->err = EMBEDDED4_SCALE * max2(1.5 * fabs(est.d), max2(fabs(est.xw), fabs(est.xr))) *
             r->inv_tol;
}

/* Free flight (f = 0): exact. */
static void trial_free(run *r, const ri_sim_coef *cf, trial *T)
{
    const double xo_1 = xo_at(r, r->a.t + cf->h, &T->dxo);
    T->xo = xo_1;
    T->has_rail = 0;
    double g1;
    T->d = ri_sim_step(&r->m, cf, &r->y, -r->m.W, xo_1, 0, 0.0, &T->y, &g1);
    T->g = -r->m.W;
    T->err = 0.0;
}

/* Mode k of the exact free motion from the current state r->y, at a time t whose
 * e^{p_k t} is E_re + i E_im: q_k = qinf_k + (q_k(0) - qinf_k) e^{p_k t}. */
RI_SIM_HOT void free_mode_at(const run *r, int k, double E_re, double E_im, double *q_re,
                             double *q_im)
{
    const double dr = r->y.q_re[k] - r->qinf_re[k], di = r->y.q_im[k] - r->qinf_im[k];
    *q_re = r->qinf_re[k] + dr * E_re - di * E_im;
    *q_im = r->qinf_im[k] + dr * E_im + di * E_re;
}

/* A free-flight trial of arbitrary length tau from the exact free motion (g = -W): x_M + v tau
 * + W tau^2 / 2M, e -> einf and q_k -> qinf_k by e^{lambda tau}: the solution of ri_sim_step's
 * free branch (to rounding) without a step's coefficients (phi1 .. phi4 of every mode, ~2 100
 * instructions), which every trial of a located re-contact and every free-flight probe made. */
static void trial_free_exact(run *r, double tau, trial *T)
{
    const ri_sim_model *m = &r->m;
    const ri_sim_state *y0 = &r->y;
    ri_sim_state *y = &T->y;
    T->xo = xo_at(r, r->a.t + tau, &T->dxo);
    T->has_rail = 0;
    const double a = m->W / m->M;
    y->xM = y0->xM + y0->v * tau + 0.5 * a * tau * tau;
    y->v = y0->v + a * tau;
    y->e = r->einf + (y0->e - r->einf) * exp(m->lambda_e * tau);
    for (int k = 0; k < m->n_modes; k++) {
        const double mag = exp(m->p_re[k] * tau), ph = m->p_im[k] * tau;
        free_mode_at(r, k, mag * cos(ph), mag * sin(ph), &y->q_re[k], &y->q_im[k]);
    }
    T->g = -m->W;
    T->err = 0.0;
    T->d = m->delta0 + ri_sim_xw(y) - ri_sim_xr(m, y) - T->xo;
}

/* A trial of arbitrary length tau in the current regime (contact: coefficients on the fly). */
static void trial_any(run *r, double tau, trial *T)
{
    if (!r->contact) {
        trial_free_exact(r, tau, T);
        return;
    }
    ri_sim_coef cf, ch;
    ri_sim_coef_make(&r->m, tau, &cf);
    if (r->exp4 && !r->restart) {
        trial_contact4(r, &cf, 0, T);
    } else if (r->cfg->scheme == RI_SIM_SCHEME_EXP3 && !r->restart) {
        trial_contact3(r, &cf, T);
    } else {
        ri_sim_coef_make(&r->m, 0.5 * tau, &ch);
        trial_contact(r, &cf, &ch, T);
    }
}

/* d(delta)/dt at the end of trial T (x_r's rate from the step's own sums where it has them). */
static double trial_rate(const run *r, const trial *T)
{
    const double dxr = T->has_rail ? T->rail.dxr : ri_sim_dxr(&r->m, &T->y, T->g);
    return ri_sim_dxw(&r->m, &T->y, T->g) - dxr - T->dxo;
}

/* The root in (0, 1) of the cubic Hermite of delta - target over the step r->a -> Tb (length
 * tb; fa = delta at the start, of the other sign than Tb->d - target): safeguarded Newton from
 * the chord's root, as a time in (0, tb). */
static double hermite_root(const run *r, double tb, double fa, const trial *Tb, double target)
{
    const cubic c = hermite_cubic(fa - target, pt_ddelta(&r->a) * tb, Tb->d - target,
                                  trial_rate(r, Tb) * tb);
    double lo = 0.0, hi = 1.0, u = (fa - target) / (fa - Tb->d);
    const int rising = Tb->d > fa;
    for (int it = 0; it < 8; it++) {
        const double v = cubic_at(&c, u), dv = (3.0 * c.A * u + 2.0 * c.B) * u + c.s0;
        if ((v > 0.0) == rising) {
            hi = u;
        } else {
            lo = u;
        }
        double un = dv != 0.0 ? u - v / dv : 0.5 * (lo + hi);
        un = un > lo && un < hi ? un : 0.5 * (lo + hi);
        const double du = fabs(un - u);
        u = un;
        if (du <= 1e-13) {
            break;
        }
    }
    return u * tb;
}

/* Root of tau -> delta_end(tau) in (0, tb]; fa = delta now, Tb = trial at tb with the
 * opposite sign. Newton on the step length, each trial's own end rate the slope, aimed at
 * delta = target, half the window EVENT_TOL_D rtol delta0 on Tb's side (the new regime),
 * started from the root of the step's cubic Hermite of delta (issue 10, session 6: 2-3
 * trials per event against ~6 by Illinois alone); a Newton step that leaves the bracket or
 * does not halve |delta - target| gives way to an Illinois step (modified regula falsi).
 * Until the bracket is shorter than EVENT_TOL_ABS + EVENT_TOL_REL tb or delta at its end on
 * Tb's side is within EVENT_TOL_D rtol delta0 of zero (1e-12 m at the default: a contact
 * step's end deflection jumps through zero at a loss of contact, by ~1e-12 m, so the bracket
 * would only shrink by halving there); returns that end (the new regime) and the trial there
 * in *Tb. */
static double locate(run *r, double tb, double fa, trial *Tb)
{
    double a = 0.0, b = tb, fb = Tb->d;
    int side = 0;
    const double tol = EVENT_TOL_ABS + EVENT_TOL_REL * tb;
    const double tol_d = EVENT_TOL_D * r->cfg->rtol * r->m.delta0;
    const double target = Tb->d < 0.0 ? -0.5 * tol_d : 0.5 * tol_d;
    double c = hermite_root(r, tb, fa, Tb, target), f_prev = INFINITY, c_prev = 0.0,
           d_prev = 0.0;
    for (int it = 0; it < 200 && b - a > tol && fabs(Tb->d) > tol_d; it++) {
        if (!(c > a && c < b)) {
            c = b - fb * (b - a) / (fb - fa);
            if (!(c > a && c < b)) {
                c = 0.5 * (a + b);
            }
        }
        trial Tc;
        trial_any(r, c, &Tc);
        r->n_locate++;
        if ((Tc.d < 0.0) == (Tb->d < 0.0) || Tc.d == 0.0) {
            b = c;
            fb = Tc.d;
            *Tb = Tc;
            if (side == -1) {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = Tc.d;
            if (side == 1) {
                fb *= 0.5;
            }
            side = 1;
        }
        /* the slope: the secant of the last two trials once there are two (the end
         * deflection of a contact step near zero moves at about half delta's rate), else
         * the trial's end rate */
        const double f = fabs(Tc.d - target);
        const double slope = it > 0 ? (Tc.d - d_prev) / (c - c_prev) : trial_rate(r, &Tc);
        c_prev = c;
        d_prev = Tc.d;
        c = f < 0.5 * f_prev && slope != 0.0 ? c - (Tc.d - target) / slope : NAN;
        f_prev = f;
    }
    return b;
}

/* ---------------------------------------------------------------- accepting */

/* x_o on the samples of the step a -> b: constant (*xo_const, returns 1) when the step lies
 * where the trajectory table is (before its first node or from its last on), else 0. */
static int xo_constant(const run *r, const pt *a, const pt *b, double *xo_const)
{
    *xo_const = r->V * a->t >= r->z_hi ? r->xo_end : 0.0;
    return r->V * a->t >= r->z_hi || r->V * b->t < r->z_lo;
}

/* Every array on the samples of a free step a -> b (EXP4), from the exact free motion of
 * the state at a (r->y): x_M + v t + W t^2 / 2M, e -> einf and q_k -> qinf_k by
 * e^{lambda t}, the exponentials stepped from sample to sample by e^{lambda dt_out}. */
static void output_free(run *r, const pt *a, const pt *b)
{
    ri_sim *ws = r->ws;
    const ri_sim_model *m = &r->m;
    const double ti0 = (double)(r->i0 + (long)r->n) * r->dt_out;
    if (ti0 > b->t) {
        return;
    }
    const double tau0 = ti0 - a->t;
    double Ee = exp(m->lambda_e * tau0), E_re[RI_SIM_MAX_MODES] = {0},
           E_im[RI_SIM_MAX_MODES] = {0};
    for (int k = 0; k < m->n_modes; k++) {
        const double mag = exp(m->p_re[k] * tau0);
        E_re[k] = mag * cos(m->p_im[k] * tau0);
        E_im[k] = mag * sin(m->p_im[k] * tau0);
    }
    double xo_c;
    const int flat = xo_constant(r, a, b, &xo_c);
    for (;;) {
        const double ti = (double)(r->i0 + (long)r->n) * r->dt_out;
        if (ti > b->t) {
            return;
        }
        const double tau = ti - a->t;
        double xr = 0.0;
        for (int k = 0; k < m->n_modes; k++) {
            double q_re, q_im;
            free_mode_at(r, k, E_re[k], E_im[k], &q_re, &q_im);
            xr += m->r_re[k] * q_re - m->r_im[k] * q_im;
            const double nr = E_re[k] * r->Edt_re[k] - E_im[k] * r->Edt_im[k];
            E_im[k] = E_re[k] * r->Edt_im[k] + E_im[k] * r->Edt_re[k];
            E_re[k] = nr;
        }
        const double e = r->einf + (r->y.e - r->einf) * Ee;
        Ee *= r->Edt_e;
        ws->buf[0][r->n] = ti;
        ws->buf[1][r->n] = 0.0;
        ws->buf[2][r->n] = r->y.xM + r->y.v * tau + 0.5 * m->W / m->M * tau * tau + e;
        ws->buf[3][r->n] = xr;
        ws->buf[4][r->n] = flat ? xo_c : xo_sample(r, r->V * ti);
        r->n++;
    }
}

/* The force perturbation of an EXP4 contact step a -> b (g0 -> g1), by construction the
 * cubic Hermite of g and dg/dt = 1.5 C_H |delta|^(1/2) d(delta)/dt (eq. 7) at its ends,
 * on u in [0, 1]. */
static cubic force_cubic(const run *r, const pt *a, const pt *b, double g0, double g1)
{
    const double h = b->t - a->t, da = pt_delta(a), db = pt_delta(b);
    const double k = 1.5 * r->m.C_H * h;
    return hermite_cubic(g0, k * sqrt(fabs(da)) * pt_ddelta(a), g1,
                         k * sqrt(fabs(db)) * pt_ddelta(b));
}

/* The force alone on the samples of an EXP4 contact step: W + its cubic (no x_w, x_r,
 * x_o: one cubic per sample), clamped at 0 (f >= 0 at a located loss of contact). */
static void output_force_cubic(run *r, const pt *a, const pt *b, const cubic *cg)
{
    double *f = r->ws->buf[1];
    const double W = r->m.W, t_a = a->t, t_b = b->t, dt_out = r->dt_out;
    const double inv_h = t_b > t_a ? 1.0 / (t_b - t_a) : 0.0;
    size_t n = r->n;
    for (;;) {
        const double ti = (double)(r->i0 + (long)n) * dt_out;
        if (ti > t_b) {
            break;
        }
        const double fi = W + cubic_at(cg, inv_h > 0.0 ? (ti - t_a) * inv_h : 1.0);
        f[n++] = fi > 0.0 ? fi : 0.0;
    }
    r->n = n;
}

/* The force alone on the samples of a contact step from the cubic Hermite of delta0 + x_w -
 * x_r (delta_cubic) and the exact x_o (xo_c where it is constant), f = C_H delta^(3/2)
 * (eq. 7); output_step's full output computes f the same way (the same samples). */
static cubic delta_cubic(const run *r, const pt *a, const pt *b)
{
    const double h = b->t - a->t, d0 = r->m.delta0;
    return hermite_cubic(d0 + a->xw - a->xr, (a->dxw - a->dxr) * h, d0 + b->xw - b->xr,
                         (b->dxw - b->dxr) * h);
}

static void output_force_delta(run *r, const pt *a, const pt *b, int flat, double xo_c)
{
    const double h = b->t - a->t, inv_h = h > 0.0 ? 1.0 / h : 0.0;
    const cubic cd = delta_cubic(r, a, b);
    double *f = r->ws->buf[1];
    const double C_H = r->m.C_H, V = r->V, t_a = a->t, t_b = b->t, dt_out = r->dt_out;
    size_t n = r->n;
    for (;;) { /* per piece of x_o: its coefficients in registers over its samples */
        double ti = (double)(r->i0 + (long)n) * dt_out;
        if (ti > t_b) {
            break;
        }
        ri_trajectory_piece p = {-DBL_MAX, DBL_MAX, 0.0, xo_c, 0.0, 0.0, 0.0};
        if (!flat) {
            (void)xo_sample(r, V * ti);
            p = r->xo_out.p;
        }
        for (;;) {
            const double z = V * ti;
            if (!(z < p.z1)) {
                break;
            }
            const double t = (z - p.z0) * p.inv_h;
            const double d = cubic_at(&cd, h > 0.0 ? (ti - t_a) * inv_h : 1.0) -
                             (p.x0 + t * (p.c1 + t * (p.c2 + t * p.c3)));
            f[n++] = d > 0.0 ? C_H * d * sqrt(d) : 0.0; /* eq. (7) */
            ti = (double)(r->i0 + (long)n) * dt_out;
            if (ti > t_b) {
                break;
            }
        }
    }
    r->n = n;
}

/* Samples of the step a -> b. g0, g1: the force perturbation at a and b. Where x_o is
 * constant over a contact step of the default EXP4 (not step-doubled: not after a kink or
 * an event) the force is the step's own cubic (force_cubic); elsewhere f = C_H
 * delta^(3/2) of the Hermites of x_w, x_r and the exact x_o (x_o's nodes inside a step move
 * the force, which the step's cubic does not show: up to 8e-6 W at the dip's end in Fig. 7),
 * as one Hermite of delta0 + x_w - x_r and x_o from its piece. */
static int output_step(run *r, const pt *a, const pt *b, int contact, double g0, double g1)
{
    ri_sim *ws = r->ws;
    const double fs = r->cfg->sample_rate, h = b->t - a->t;
    const int all = r->cfg->output == RI_SIM_OUTPUT_ALL;
    if (r->cfg->output == RI_SIM_OUTPUT_NONE ||
        ws_reserve(ws, r->n + (size_t)(h * fs) + 2, all) <
            0) { /* >= the grid points in (a, b] */
        return r->cfg->output == RI_SIM_OUTPUT_NONE ? RI_OK : RI_ERR_NOMEM;
    }
    double xo_c;
    const int flat = xo_constant(r, a, b, &xo_c);
    const int f_cubic = contact && r->lean && !r->restart && flat;
    /* grid times t_i = (i0 + i) dt_out and u = (t_i - t_a) / h by products: a division per
     * sample would keep the divider busy longer than the rest of the sample */
    const double dt_out = r->dt_out;
    if (!all && !contact) { /* free flight: f = 0, nothing else sampled */
        while ((double)(r->i0 + (long)r->n) * dt_out <= b->t) {
            ws->buf[1][r->n++] = 0.0;
        }
        return RI_OK;
    }
    if (!contact && r->exact_free) {
        output_free(r, a, b);
        return RI_OK;
    }
    const cubic cg = f_cubic ? force_cubic(r, a, b, g0, g1) : (cubic){0.0, 0.0, 0.0, 0.0};
    if (!all) { /* in contact */
        if (f_cubic) {
            output_force_cubic(r, a, b, &cg);
        } else {
            output_force_delta(r, a, b, flat, xo_c);
        }
        return RI_OK;
    }
    const cubic cw = hermite_cubic(a->xw, a->dxw * h, b->xw, b->dxw * h);
    const cubic cr = hermite_cubic(a->xr, a->dxr * h, b->xr, b->dxr * h);
    const cubic cd = delta_cubic(r, a, b);
    const double inv_h = h > 0.0 ? 1.0 / h : 0.0;
    for (;;) {
        const double ti = (double)(r->i0 + (long)r->n) * dt_out;
        if (ti > b->t) {
            return RI_OK;
        }
        const double u = h > 0.0 ? (ti - a->t) * inv_h : 1.0;
        const double xw = cubic_at(&cw, u), xr = cubic_at(&cr, u);
        const double xo = flat ? xo_c : xo_sample(r, r->V * ti);
        if (f_cubic) {
            const double fi = r->m.W + cubic_at(&cg, u);
            ws->buf[1][r->n] = fi > 0.0 ? fi : 0.0;
        } else {
            const double d = cubic_at(&cd, u) - xo;
            ws->buf[1][r->n] = (contact && d > 0.0) ? r->m.C_H * d * sqrt(d) : 0.0; /* eq. 7 */
        }
        if (all) {
            ws->buf[0][r->n] = ti;
            ws->buf[2][r->n] = xw;
            ws->buf[3][r->n] = xr;
            ws->buf[4][r->n] = xo;
        }
        r->n++;
    }
}

/* Extrema of delta over the step a -> b (cubic Hermite). */
typedef struct extrema {
    double umax, dmax, umin, dmin;
} extrema;

RI_SIM_HOT void step_extrema(const run *r, const pt *a, const pt *b, extrema *x)
{
    const double h = b->t - a->t;
    const double y0 = pt_delta(a), y1 = pt_delta(b);
    const double s0 = pt_ddelta(a) * h, s1 = pt_ddelta(b) * h;
    /* H - chord = h10 (s0 - D) + h11 (s1 - D) with |h10|, |h11| <= 4/27: if that bound
     * shows no new extremum and no crossing of zero, the end points suffice */
    const double D = y1 - y0, B = (4.0 / 27.0) * (fabs(s0 - D) + fabs(s1 - D));
    const double ymax = y0 > y1 ? y0 : y1, ymin = y0 < y1 ? y0 : y1;
    const double hi = ymax + B, lo = ymin - B;
    const int needed =
        r->contact ? (hi > r->peak_d || lo < r->min_d || lo < 0.0) : hi + r->free_margin > 0.0;
    if (needed) {
        hermite_extrema(y0, s0, y1, s1, &x->umax, &x->dmax, &x->umin, &x->dmin);
        return;
    }
    x->umax = y1 > y0 ? 1.0 : 0.0;
    x->dmax = ymax;
    x->umin = y1 < y0 ? 1.0 : 0.0;
    x->dmin = ymin;
}

RI_SIM_HOT void track_extrema(run *r, const pt *a, const pt *b, const extrema *x)
{
    const double h = b->t - a->t;
    if (x->dmax > r->peak_d) {
        r->peak_d = x->dmax;
        r->peak_t = a->t + x->umax * h;
    }
    const double dmin = max2(x->dmin, 0.0);
    if (dmin < r->min_d) { /* strict: the first time the minimum is reached */
        r->min_d = dmin;
        r->min_t = a->t + x->umin * h;
    }
}

/* The point at the end of trial T, at t_end; at a kink the x_o slope is the left one. */
RI_SIM_HOT void end_point(run *r, const trial *T, double t_end, int at_kink, pt *b)
{
    const double dxo = at_kink ? left_rate(r, t_end) : T->dxo;
    if (!T->has_rail) {
        make_point(r, t_end, &T->y, T->g, T->xo, dxo, b);
        return;
    }
    b->t = t_end;
    b->xw = ri_sim_xw(&T->y);
    b->dxw = ri_sim_dxw(&r->m, &T->y, T->g);
    b->xr = T->rail.xr;
    b->dxr = T->rail.dxr;
    b->xo = T->xo;
    b->dxo = dxo;
    pt_set_delta(r, b);
}

/* The cubic Hermite of delta over the step r->a -> b, kept to extrapolate the next step's
 * end deflection (the Newton guess of the next contact steps) while ok (a contact step not
 * ending on a kink or an event). */
RI_SIM_HOT void guess_keep(run *r, const pt *b, int ok)
{
    const double h = b->t - r->a.t;
    r->guess_ok = ok && h > 0.0;
    if (r->guess_ok) {
        r->guess_c =
            hermite_cubic(pt_delta(&r->a), pt_ddelta(&r->a) * h, pt_delta(b), pt_ddelta(b) * h);
        r->guess_inv_h = 1.0 / h;
    }
}

/* Makes trial T (ending at point b) the current state. x: the extrema of delta over
 * the step (contact steps) or NULL. */
RI_SIM_HOT int accept(run *r, const trial *T, const pt *b, int at_kink, const extrema *x)
{
    if (x) {
        track_extrema(r, &r->a, b, x);
    }
    const int rc = r->cfg->output == RI_SIM_OUTPUT_NONE
                       ? RI_OK
                       : output_step(r, &r->a, b, x != NULL, r->g, T->g);
    if (rc < 0) {
        return rc;
    }
    guess_keep(r, b, x != NULL && !at_kink);
    r->y = T->y;
    r->g = T->g;
    r->a = *b;
    r->n_steps++;
    r->restart = at_kink;
    if (at_kink) { /* the next step starts with the slope on the right */
        double dxo;
        (void)xo_at(r, b->t, &dxo);
        r->a.dxo = dxo;
        pt_set_delta(r, &r->a);
    }
    return RI_OK;
}

static int start_event(run *r, int to_contact)
{
    r->n_events++;
    const double t = r->a.t;
    if (to_contact) {
        r->ws->loss[r->n_loss - 1].end = t;
        r->contact = 1;
        return RI_OK;
    }
    if (ws_push_loss(r->ws, r->n_loss, t) < 0) {
        return RI_ERR_NOMEM;
    }
    r->n_loss++;
    if (r->min_d > 0.0) {
        r->min_d = 0.0;
        r->min_t = t;
    }
    r->g = -r->m.W;
    r->contact = 0;
    return RI_OK;
}

/* ---------------------------------------------------------------- stepping */

/* The controller h_new = h min(2, max(0.2, 0.9 err^(-1/3))) snapped down to the
 * ladder, as a change of rung: the largest j in [J_MIN, J_MAX] with 2^(j/8) <= the
 * factor, i.e. err <= 0.729 2^(-3j/8) (thresholds tabulated, no cbrt/log2 per step). */
#define J_MAX LADDER_PER_OCTAVE /* factor 2 */
#define J_MIN (-19)             /* 2^(-19/8) = 0.19 <= 0.2 */

static void controller_init(run *r)
{
    r->j_last = J_MAX;
    /* the estimate's local error goes as h^q: q = 4 for EXP4 (the embedded third-order
     * step), 3 for the others (second-order base steps); factor 0.9 err^(-1/q); tabulated
     * once per workspace (28 pow/exp2 calls were ~0.4 % of a run) */
    ri_sim *ws = r->ws;
    if (!ws->thr_ok) {
        for (int i = 0; i < 2; i++) {
            const double q = i ? 4.0 : 3.0;
            for (int j = J_MIN; j <= J_MAX; j++) {
                ws->thr[i][j - J_MIN] = pow(0.9, q) * exp2(-q * j / LADDER_PER_OCTAVE);
            }
        }
        ws->thr_ok = 1;
    }
    r->thr = ws->thr[r->exp4 ? 1 : 0];
}

RI_SIM_HOT int rung_change(run *r, double err)
{
    /* thr falls with j: the largest j > J_MIN with err <= thr, searched from the last
     * answer (the step size changes slowly: one or two comparisons, not a scan from J_MAX) */
    int j = r->j_last;
    if (err <= r->thr[j - J_MIN]) {
        while (j < J_MAX && err <= r->thr[j + 1 - J_MIN]) {
            j++;
        }
    } else {
        while (j > J_MIN && !(err <= r->thr[j - J_MIN])) {
            j--;
        }
    }
    r->j_last = j;
    return j;
}

static int clamp_rung(int k)
{
    return k < 0
               ? 0
               : (k > LADDER_N - 1 - LADDER_PER_OCTAVE ? LADDER_N - 1 - LADDER_PER_OCTAVE : k);
}

/* The time of kink ik (INFINITY past the last). */
static double kink_time(const run *r)
{
    return r->ik < r->n_kinks ? r->kink_z[r->ik] / r->V : INFINITY;
}

RI_SIM_HOT double next_break(run *r, int *is_kink)
{
    while (r->ik < r->n_kinks && r->t_kink <= r->a.t + KINK_MIN_GAP) {
        r->ik++;
        r->t_kink = kink_time(r);
    }
    *is_kink = r->t_kink < r->t_limit;
    return *is_kink ? r->t_kink : r->t_limit;
}

/* The step h (coefficients cf, ch) is cut at a breakpoint if it would pass it. */
typedef struct plan {
    double h, t_brk;
    int cut, is_kink;
    ri_sim_coef fly_f, fly_h;
    const ri_sim_coef *cf, *ch;
} plan;

RI_SIM_HOT void make_plan(run *r, int k, int doubled, plan *p)
{
    p->t_brk = next_break(r, &p->is_kink);
    p->cf = rung(r, k);
    p->ch = doubled ? rung(r, k + LADDER_PER_OCTAVE) : NULL;
    p->h = p->cf->h;
    p->cut = r->a.t + p->h >= p->t_brk;
    if (p->cut) {
        p->h = p->t_brk - r->a.t;
        ri_sim_coef_make(&r->m, p->h, &p->fly_f);
        p->cf = &p->fly_f;
        if (doubled) {
            ri_sim_coef_make(&r->m, 0.5 * p->h, &p->fly_h);
            p->ch = &p->fly_h;
        }
    }
}

/* After a step h that the end points show as not crossing (delta of the same sign
 * at both ends), the Hermite of delta may still cross in between (to_neg: a dip below
 * zero in contact, else a rise above zero in free flight). If so, the trial at the
 * Hermite extremum replaces T; returns its length (h if no probe was needed) and sets
 * *crossed if the probe itself shows the crossing. */
RI_SIM_HOT double probe_inside(run *r, double h, const extrema *x, int to_neg, trial *T,
                               int *crossed)
{
    double u = to_neg ? x->umin : x->umax;
    const double dv = to_neg ? x->dmin : x->dmax;
    /* a crossing deeper than GRAZE rtol delta0 is looked for: shallower ones carry
     * forces below ~1e-9 W, and probing them could make grazing contact chatter; in free
     * flight the Hermite may be off by free_margin, so a maximum that close is probed
     * (mid-step if the Hermite peaks at an end) */
    const double depth = GRAZE * r->cfg->rtol * r->m.delta0;
    const double margin = to_neg ? 0.0 : r->free_margin;
    *crossed = 0;
    if (margin > 0.0 && !(u > 0.0 && u < 1.0) && dv + margin > depth) {
        u = 0.5;
    }
    if (!(u > 0.0 && u < 1.0) || (to_neg ? dv >= -depth : dv + margin <= depth)) {
        return h;
    }
    trial Tm;
    trial_any(r, u * h, &Tm);
    *crossed = to_neg ? Tm.d < 0.0 : Tm.d > 0.0;
    if (*crossed || !to_neg) {
        *T = Tm; /* free flight always stops at the probe: progress, nothing skipped */
        return u * h;
    }
    return h;
}

/* Finishes an accepted trial of length h from the plan: detects and locates a
 * change of regime, accepts the step and switches regime if needed. */
RI_SIM_HOT int finish_step(run *r, const plan *p, trial *T)
{
    const int contact = r->contact;
    const double d_a = pt_delta(&r->a);
    double tau = p->h;
    int event = contact ? T->d < 0.0 : T->d > 0.0;
    pt b;
    extrema x;
    if (!event) {
        end_point(r, T, r->a.t + p->h, p->cut && p->is_kink, &b);
        step_extrema(r, &r->a, &b, &x);
        tau = probe_inside(r, p->h, &x, contact, T, &event);
    }
    if (event) {
        tau = locate(r, tau, d_a, T);
    }
    const int at_kink = tau == p->h && p->cut && p->is_kink;
    if (tau != p->h || event) {
        end_point(r, T, r->a.t + tau, 0, &b);
        step_extrema(r, &r->a, &b, &x);
    } else if (p->cut) {
        b.t = p->t_brk; /* exactly on the breakpoint */
    }
    int rc = accept(r, T, &b, at_kink, contact ? &x : NULL);
    if (rc >= 0 && event) {
        rc = start_event(r, !contact);
        r->restart = 1;
    }
    return rc;
}

/* One attempt in contact. *advanced = 1 if a step was accepted. */
RI_SIM_HOT int attempt_contact(run *r, int *advanced)
{
    /* The embedded estimate assumes the force smooth from the step start; the first
     * step after a kink of x_o or an event (df/dt jumps there) is step-doubled in EXP3 too,
     * where its error estimate is measured rather than modelled. */
    const int doubled = r->cfg->scheme == RI_SIM_SCHEME_DOUBLING || r->restart;
    plan p;
    make_plan(r, r->k, doubled, &p);
    trial T;
    if (doubled) {
        trial_contact(r, p.cf, p.ch, &T);
    } else if (r->exp4) {
        trial_contact4(r, p.cf, p.cut && p.is_kink, &T);
    } else {
        trial_contact3(r, p.cf, &T);
    }
    if (!isfinite(T.err) || !isfinite(T.d) || !isfinite(T.y.v)) {
        return RI_ERR_NUMERIC;
    }
    const int j = rung_change(r, T.err);
    *advanced = T.err <= 1.0;
    if (!*advanced) {
        r->n_rej++;
        if (r->k >= LADDER_N - 1 - LADDER_PER_OCTAVE) {
            return RI_ERR_NUMERIC; /* rejected at the smallest step (~3e-16 s) */
        }
        /* a cut step is off the ladder: snap from its own length */
        r->k = p.cut ? clamp_rung(rung_for(r, p.h) - j) : clamp_rung(r->k - j);
        return RI_OK;
    }
    const int rc = finish_step(r, &p, &T);
    r->k = clamp_rung(r->k - j); /* a cut step keeps the rung it was cut from */
    return rc;
}

/* Free-flight step: the motion is exact, but the output and the re-contact check use
 * the cubic Hermite of x_r, whose error on mode k is ~ h^4 |p_k|^4 |resw_k q_k| / 384;
 * keep it below rtol delta0, and h below T_min / FREE_DIV. */
static int free_rung(run *r)
{
    double s = 0.0;
    for (int k = 0; k < r->m.n_modes; k++) {
        const double p2 = r->m.p_re[k] * r->m.p_re[k] + r->m.p_im[k] * r->m.p_im[k];
        const double r2 = r->m.r_re[k] * r->m.r_re[k] + r->m.r_im[k] * r->m.r_im[k];
        const double q2 = r->y.q_re[k] * r->y.q_re[k] + r->y.q_im[k] * r->y.q_im[k];
        s += p2 * p2 * sqrt(r2 * q2); /* |p|^4 |resw| |q| */
    }
    const double bound = 384.0 * r->cfg->rtol * r->m.delta0, h2 = r->h_free * r->h_free;
    if (s <= 0.0 || s * h2 * h2 <= bound) {
        return r->k_free;
    }
    const int k = rung_for(r, sqrt(sqrt(bound / s)));
    return k > r->k_free ? k : r->k_free;
}

/* A bound on |d^4 delta/dt^4| over a free step from the current state: the free motion
 * is x_M quadratic, e -> einf and q_k -> qinf_k exponentially (|e^{lambda t}| <= 1), so
 * |e''''| <= lambda_e^4 |e - einf|, |x_r''''| <= sum |p_k|^4 |resw_k| |q_k - qinf_k|
 * (x_o: its own check, xo_off_cubic). */
static double free_d4(const run *r)
{
    const double le2 = r->m.lambda_e * r->m.lambda_e;
    double s = le2 * le2 * fabs(r->y.e - r->einf);
    for (int k = 0; k < r->m.n_modes; k++) {
        const double p2 = r->m.p_re[k] * r->m.p_re[k] + r->m.p_im[k] * r->m.p_im[k];
        const double r2 = r->m.r_re[k] * r->m.r_re[k] + r->m.r_im[k] * r->m.r_im[k];
        const double dr = r->y.q_re[k] - r->qinf_re[k], di = r->y.q_im[k] - r->qinf_im[k];
        s += p2 * p2 * sqrt(r2 * (dr * dr + di * di));
    }
    return s;
}

/* EXP4's free-flight rung: the motion is exact and the samples are too (output_free), so
 * the step only has to keep the re-contact check honest: the Hermite of delta is off by
 * at most h^4 free_d4 / 384, held below FREE_MARGIN of the distance -delta from contact
 * (and never below rtol delta0); whatever margin is left is probed (probe_inside). */
static int free_rung_margin(run *r, double *d4)
{
    *d4 = free_d4(r);
    const double tol = fmax(r->cfg->rtol * r->m.delta0, -FREE_MARGIN * pt_delta(&r->a));
    const double h2 = r->h_max * r->h_max;
    if (*d4 <= 0.0 || *d4 * h2 * h2 <= 384.0 * tol) {
        return 0;
    }
    return rung_for(r, sqrt(sqrt(384.0 * tol / *d4)));
}

/* One step in free flight (exact). */
static int attempt_free(run *r)
{
    plan p;
    double d4 = 0.0;
    make_plan(r, r->exact_free ? free_rung_margin(r, &d4) : free_rung(r), 0, &p);
    trial T;
    trial_free(r, p.cf, &T);
    if (!isfinite(T.d) || !isfinite(T.y.v)) {
        return RI_ERR_NUMERIC;
    }
    if (r->exact_free) {
        const double h2 = p.h * p.h;
        const double dxo1 = p.cut && p.is_kink ? left_rate(r, r->a.t + p.h) : T.dxo;
        r->free_margin = h2 * h2 * d4 / 384.0 + 2.0 * fabs(xo_off_cubic(r, p.h, T.xo, dxo1));
    }
    const int rc = finish_step(r, &p, &T);
    r->free_margin = 0.0;
    return rc;
}

/* Settling (docs/time-domain.md): past z_end, in contact, |f - W| <= tol W, wheel mass
 * velocity and rail displacement below the amplitudes that would carry a force of
 * tol W in the wheel-on-track mode, continuously for SETTLE_HOLD. */
RI_SIM_HOT int settled(run *r)
{
    const int ok = r->contact && r->a.t >= r->t_past && fabs(r->g) <= r->tail_thr[0] &&
                   fabs(r->y.v) <= r->tail_thr[1] && fabs(r->a.xr) <= r->tail_thr[2];
    if (!ok) {
        r->settle_start = -1.0;
        return 0;
    }
    if (r->settle_start < 0.0) {
        r->settle_start = r->a.t;
    }
    return r->a.t - r->settle_start >= SETTLE_HOLD &&
           r->a.t >= r->t_start + r->cfg->min_duration;
}

/* ---------------------------------------------------------------- linear tail */

/* The workspace's linearisation of the model (made once per model), or NULL. */
static const ri_sim_lin *lin_model(run *r)
{
    ri_sim *ws = r->ws;
    if (ws->lin_state == 0) {
        ws->lin_state = ri_sim_lin_make(&r->m, &ws->lin) == RI_OK ? 1 : -1;
    }
    return ws->lin_state > 0 ? &ws->lin : NULL;
}

/* The linear tail may start at the current step end (docs/time-domain.md): EXP4, in
 * contact, past the joint (x_o constant, no kink ahead, t >= z_end / V), and the tail's
 * model from here (the linearised system with the second-order term of eq. 7 as its
 * forcing) leaves out less than TAIL_LIN_TOL rtol W of the force for all later times and
 * cannot make a new peak or minimum of delta (|delta - delta0| <= B). Fills *amp. */
RI_SIM_HOT int tail_ready(run *r, ri_sim_lin_amp *amp)
{
    /* |g| <= 1.1 k_H0 |delta - delta0| (|delta - delta0| <= 0.1 delta0) and |delta -
     * delta0| <= B <= tail_dpre if the model is good enough: a cheap test first */
    const double z = r->V * r->a.t;
    if (!r->contact || r->a.t < r->tail_next || z < r->z_hi || r->a.t < r->t_past ||
        (r->n_kinks > 0 && r->kink_z[r->n_kinks - 1] > z) || fabs(r->g) > r->tail_gmax) {
        return 0;
    }
    const ri_sim_lin *L = lin_model(r);
    if (!L) {
        r->tail = 0;
        return 0;
    }
    const double tol = TAIL_LIN_TOL * r->cfg->rtol * r->m.W;
    if (!ri_sim_lin_amps(&r->m, L, &r->y, r->xo_end, r->tail_scale, TAIL_PRUNE, TAIL_QUAD, tol,
                         amp)) {
        return 0;
    }
    if (!(amp->resid <= tol)) {
        /* every term decays at least as fast as the slowest, sigma, the left-out force as
         * its TAIL_POW-th power: below tol after ln(resid / tol) / (TAIL_POW sigma) at the
         * latest if the amplitudes scaled alike (|x| <= 0.1 after ln(10 x) / sigma); try
         * again then */
        const double x = amp->bound[RI_SIM_LIN_D] / r->m.delta0;
        const double wait =
            isfinite(amp->resid) ? log(amp->resid / tol) / TAIL_POW : log(10.0 * x);
        r->tail_next = r->a.t + (isfinite(amp->sigma) ? wait / amp->sigma : 0.0);
        return 0;
    }
    const double B = amp->bound[RI_SIM_LIN_D];
    return r->m.delta0 + B <= r->peak_d && r->m.delta0 - B >= r->min_d;
}

/* The settling criterion (settled()) on the linear solution with factors E (of a time
 * after the tail's start). */
static int tail_ok_E(const run *r, const ri_sim_lin_amp *A, const double *E_re,
                     const double *E_im)
{
    const double d = ri_sim_lin_out(A, RI_SIM_LIN_D, E_re, E_im);
    return fabs(d * (A->kH0 + A->kappa * d)) <= r->tail_thr[0] &&
           fabs(ri_sim_lin_out(A, RI_SIM_LIN_VEL, E_re, E_im)) <= r->tail_thr[1] &&
           fabs(ri_sim_lin_out(A, RI_SIM_LIN_XR, E_re, E_im)) <= r->tail_thr[2];
}

/* The same tau after the tail's start. */
static int tail_ok(const run *r, const ri_sim_lin_amp *A, double tau)
{
    double E_re[RI_SIM_LIN_TERMS], E_im[RI_SIM_LIN_TERMS];
    ri_sim_lin_factors(A, tau, E_re, E_im);
    return tail_ok_E(r, A, E_re, E_im);
}

/* The linear solution walked on a uniform grid tau0 + k dt: the factors E = e^{mu tau}
 * stepped by S = e^{mu dt}; each term is dropped from the time cut[j] on, when it has
 * decayed below TAIL_PRUNE of every output's scale (cut[] depends on the terms alone, not
 * on the grid: the walks of the settling check and of the samples at any rate see the same
 * terms at the same time). Owns a copy of the amplitudes, sorted by cut, longest first. */
typedef struct lin_walk {
    ri_sim_lin_amp A;
    double E_re[RI_SIM_LIN_TERMS], E_im[RI_SIM_LIN_TERMS];
    double S_re[RI_SIM_LIN_TERMS], S_im[RI_SIM_LIN_TERMS];
    double cut[RI_SIM_LIN_TERMS];
    double tau0, dt;
    long k;
} lin_walk;

/* Swaps terms i and j of w. */
static void walk_swap(lin_walk *w, int i, int j)
{
    ri_sim_lin_amp *A = &w->A;
    double *v[4] = {A->lam_re, A->lam_im, w->cut, NULL};
    for (int q = 0; v[q]; q++) {
        const double x = v[q][i];
        v[q][i] = v[q][j];
        v[q][j] = x;
    }
    for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
        const double cr = A->c_re[o][i], ci = A->c_im[o][i];
        A->c_re[o][i] = A->c_re[o][j];
        A->c_im[o][i] = A->c_im[o][j];
        A->c_re[o][j] = cr;
        A->c_im[o][j] = ci;
    }
}

/* Drops the terms whose cut is before tau (the last ones). */
static void walk_trim(lin_walk *w, double tau)
{
    while (w->A.n > 0 && w->cut[w->A.n - 1] < tau) {
        w->A.n--;
    }
}

static void walk_init(const run *r, const ri_sim_lin_amp *A, double tau0, double dt,
                      lin_walk *w)
{
    w->A = *A;
    for (int j = 0; j < A->n; j++) { /* |c| e^{Re mu tau} <= floor from cut on */
        double ratio = 0.0;
        for (int o = 0; o < RI_SIM_LIN_OUT; o++) {
            const double c = hypot(A->c_re[o][j], A->c_im[o][j]);
            ratio = fmax(ratio, c / (TAIL_PRUNE * r->tail_scale[o]));
        }
        w->cut[j] = ratio > 1.0 ? log(ratio) / -A->lam_re[j] : 0.0;
    }
    for (int i = 1; i < w->A.n; i++) { /* insertion sort, longest cut first */
        for (int j = i; j > 0 && w->cut[j] > w->cut[j - 1]; j--) {
            walk_swap(w, j, j - 1);
        }
    }
    w->tau0 = tau0;
    w->dt = dt;
    w->k = 0;
    walk_trim(w, tau0);
    ri_sim_lin_factors(&w->A, tau0, w->E_re, w->E_im);
    ri_sim_lin_factors(&w->A, dt, w->S_re, w->S_im);
}

static void walk_next(lin_walk *w)
{
    walk_trim(w, w->tau0 + (double)++w->k * w->dt);
    const ri_sim_lin_amp *A = &w->A;
    for (int j = 0; j < A->n; j++) {
        const double re = w->E_re[j] * w->S_re[j] - w->E_im[j] * w->S_im[j];
        w->E_im[j] = w->E_re[j] * w->S_im[j] + w->E_im[j] * w->S_re[j];
        w->E_re[j] = re;
    }
}

static double walk_out(const lin_walk *w, int o)
{
    return ri_sim_lin_out(&w->A, o, w->E_re, w->E_im);
}

/* The start of the settled window in (lo, hi] (not settled at lo, settled at hi), to
 * TAIL_SETTLE_TOL by bisection. */
static double tail_refine(const run *r, const ri_sim_lin_amp *A, double lo, double hi)
{
    const double t0 = r->a.t;
    while (hi - lo > TAIL_SETTLE_TOL) {
        const double mid = 0.5 * (lo + hi);
        if (tail_ok(r, A, mid - t0)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return hi;
}

/* The settling criterion checked on the linear solution every TAIL_GRID h_max from the
 * tail's start (where settled() has just been evaluated), the start of the final window
 * located in time: the run ends exactly SETTLE_HOLD after it (or at t_start +
 * min_duration, or at t_limit: RI_NOT_SETTLED). Sets r->settle_start and *t_end. */
static int tail_settle(run *r, const ri_sim_lin_amp *A, double *t_end)
{
    const double t0 = r->a.t, ds = TAIL_GRID * r->h_max;
    const double t_min_end = r->t_start + r->cfg->min_duration;
    /* the window's start lies in (lo, hi]; exact (lo == hi) once located */
    double lo = r->settle_start, hi = r->settle_start;
    /* the grid points before ri_sim_lin_fail_until fail: the walk starts at the last of them
     * (issue 10, session 6: ~80 % of the walk at 160 km/h) */
    long k0 = 1;
    if (lo < 0.0) {
        const double tf = fmin(ri_sim_lin_fail_until(A, r->tail_thr), r->t_limit - t0);
        k0 = tf > 2.0 * ds ? (long)(tf / ds) : 1;
    }
    double t_prev = t0 + (double)(k0 - 1) * ds;
    lin_walk w; /* the grid t0 + k ds */
    walk_init(r, A, (double)k0 * ds, ds, &w);
    for (long k = k0;; k++) {
        const double t_grid = t0 + (double)k * ds;
        double t = fmin(t_grid, r->t_limit);
        int done = 0;
        if (hi >= 0.0 && lo < hi && t >= lo + SETTLE_HOLD) {
            lo = hi = tail_refine(r, &w.A, lo, hi);
        }
        if (hi >= 0.0 && lo == hi) {
            const double te = fmax(hi + SETTLE_HOLD, t_min_end);
            if (te <= t) {
                t = te;
                done = 1;
            }
        }
        const int ok = t == t_grid ? tail_ok_E(r, &w.A, w.E_re, w.E_im) : tail_ok(r, A, t - t0);
        if (!ok) {
            lo = hi = -1.0;
        } else if (hi < 0.0) {
            lo = t_prev;
            hi = t;
        }
        if ((ok && done) || t >= r->t_limit) {
            if (hi >= 0.0 && lo < hi) {
                hi = tail_refine(r, &w.A, lo, hi);
            }
            r->settle_start = hi;
            *t_end = t;
            return ok && done ? RI_OK : RI_NOT_SETTLED;
        }
        t_prev = t;
        walk_next(&w);
    }
}

/* d/dt of output o of the walk: Re sum c mu E. */
static double walk_rate(const lin_walk *w, int o)
{
    const ri_sim_lin_amp *A = &w->A;
    double s = 0.0;
    for (int j = 0; j < A->n; j++) {
        const double mr = A->lam_re[j] * w->E_re[j] - A->lam_im[j] * w->E_im[j];
        const double mi = A->lam_re[j] * w->E_im[j] + A->lam_im[j] * w->E_re[j];
        s += A->c_re[o][j] * mr - A->c_im[o][j] * mi;
    }
    return s;
}

/* The interval of the tail's sampling grid: the cubic Hermite of an output between exact
 * values and rates is off by <= dt^4 / 384 sum |c| |mu|^4, held below TAIL_PRUNE of the
 * output's scale (a hundredth of rtol delta0 for delta), and dt <= h_max. The grid depends
 * on the terms alone, not on the sample rate. */
static double tail_grid(const run *r, const ri_sim_lin_amp *A)
{
    double dt = r->h_max;
    const int outs[3] = {RI_SIM_LIN_D, RI_SIM_LIN_XW, RI_SIM_LIN_XR};
    for (int k = 0; k < 3; k++) {
        const int o = outs[k];
        double t4 = 0.0;
        for (int j = 0; j < A->n; j++) {
            const double m2 = A->lam_re[j] * A->lam_re[j] + A->lam_im[j] * A->lam_im[j];
            t4 += hypot(A->c_re[o][j], A->c_im[o][j]) * m2 * m2;
        }
        const double lim = 384.0 * TAIL_PRUNE * r->tail_scale[o];
        if (t4 * dt * dt * dt * dt > lim) {
            dt = sqrt(sqrt(lim / t4));
        }
    }
    return dt;
}

/* Hermite data of the force and the displacements at the walk's current point. */
typedef struct tail_pt {
    double f, df, xw, dxw, xr, dxr;
} tail_pt;

static tail_pt tail_point(const lin_walk *w, int all)
{
    const ri_sim_lin_amp *A = &w->A;
    const double d = walk_out(w, RI_SIM_LIN_D), dd = walk_rate(w, RI_SIM_LIN_D);
    tail_pt p = {d * (A->kH0 + A->kappa * d), (A->kH0 + 2.0 * A->kappa * d) * dd, 0, 0, 0, 0};
    if (all) {
        p.xw = walk_out(w, RI_SIM_LIN_XW);
        p.dxw = walk_rate(w, RI_SIM_LIN_XW);
        p.xr = walk_out(w, RI_SIM_LIN_XR);
        p.dxr = walk_rate(w, RI_SIM_LIN_XR);
    }
    return p;
}

/* The force samples in (.., t_stop] of a tail interval from t_a: W + c(u), u = (t_i - t_a)
 * inv_h, the cubic stepped by its forward differences from the first sample (three
 * additions a sample; the sample count from the same test as the other loops, t_i <= t_stop).
 * Over the <= h_max / dt_out samples of an interval the differences' rounding stays near
 * 1e-16 of the force perturbation. */
static void tail_force_samples(run *r, double t_a, double t_stop, double inv_h, const cubic *c)
{
    const long i0 = r->i0;
    const double dt = r->dt_out;
    long n = (long)r->n, last = (long)(t_stop * r->cfg->sample_rate) - i0; /* then exact: */
    while ((double)(i0 + last + 1) * dt <= t_stop) {
        last++;
    }
    while (last >= n && (double)(i0 + last) * dt > t_stop) {
        last--;
    }
    if (last < n) {
        return;
    }
    const double u = ((double)(i0 + n) * dt - t_a) * inv_h, e = dt * inv_h;
    const double A = c->A, B = c->B;
    double p = cubic_at(c, u) + r->m.W;
    double d1 = A * e * (3.0 * u * u + 3.0 * u * e + e * e) + B * e * (2.0 * u + e) + c->s0 * e;
    double d2 = 6.0 * A * e * e * (u + e) + 2.0 * B * e * e;
    const double d3 = 6.0 * A * e * e * e;
    double *f = r->ws->buf[1];
    for (; n <= last; n++) {
        f[n] = p;
        p += d1;
        d1 += d2;
        d2 += d3;
    }
    r->n = (size_t)n;
}

/* The samples in (r->a.t, t_end] from the tail's solution: exact values and rates on the
 * grid of tail_grid (the exponentials stepped by e^{mu dt}), cubic Hermites in between
 * (one cubic per sample for the force); f = W + d (k_H0 + kappa d), x_w = x_o_end + (x_w -
 * x_o), x_r, x_o = x_o_end. */
static int output_tail(run *r, const ri_sim_lin_amp *A, double t_end)
{
    ri_sim *ws = r->ws;
    const double t0 = r->a.t, dt = r->dt_out;
    if (r->cfg->output == RI_SIM_OUTPUT_NONE) {
        return RI_OK;
    }
    const int all = r->cfg->output == RI_SIM_OUTPUT_ALL;
    if (ws_reserve(ws, r->n + (size_t)((t_end - t0) * r->cfg->sample_rate) + 2, all) < 0) {
        return RI_ERR_NOMEM;
    }
    const double H = tail_grid(r, A);
    lin_walk w;
    walk_init(r, A, 0.0, H, &w);
    tail_pt p0 = tail_point(&w, all);
    for (long k = 0; t0 + (double)k * H < t_end; k++) {
        walk_next(&w);
        const tail_pt p1 = tail_point(&w, all);
        const double ta = t0 + (double)k * H, tb = t0 + (double)(k + 1) * H;
        const cubic cf = hermite_cubic(p0.f, p0.df * H, p1.f, p1.df * H);
        const cubic cw = hermite_cubic(p0.xw, p0.dxw * H, p1.xw, p1.dxw * H);
        const cubic cr = hermite_cubic(p0.xr, p0.dxr * H, p1.xr, p1.dxr * H);
        const double inv_h = 1.0 / H, t_stop = tb < t_end ? tb : t_end;
        p0 = p1;
        const size_t n0 = r->n;
        tail_force_samples(r, ta, t_stop, inv_h, &cf); /* f for both outputs: the same */
        for (size_t n = n0; all && n < r->n; n++) {
            const double ti = (double)(r->i0 + (long)n) * dt, u = (ti - ta) * inv_h;
            ws->buf[0][n] = ti;
            ws->buf[2][n] = r->xo_end + cubic_at(&cw, u);
            ws->buf[3][n] = cubic_at(&cr, u);
            ws->buf[4][n] = r->xo_end;
        }
    }
    return RI_OK;
}

/* The rest of the run on the linear solution from the current step end (one step). */
static int linear_tail(run *r, const ri_sim_lin_amp *A)
{
    double t_end = r->a.t;
    const int rc = tail_settle(r, A, &t_end);
    if (output_tail(r, A, t_end) < 0) {
        return RI_ERR_NOMEM;
    }
    r->a.t = t_end;
    r->n_steps++;
    return rc;
}

static void tail_init(run *r)
{
    const ri_sim_config *c = r->cfg;
    r->tail = r->lean && r->ws->lin_state >= 0;
    r->tail_dpre = r->m.delta0 * (TAIL_QUAD ? cbrt(TAIL_LIN_TOL * c->rtol / (0.0625 * 1.1))
                                            : sqrt(TAIL_LIN_TOL * c->rtol / 0.4));
    r->tail_gmax = 1.65 * r->m.W / r->m.delta0 * r->tail_dpre;
    const double tol = c->settle_tol * r->m.W, d = c->rtol * r->m.delta0;
    r->tail_scale[RI_SIM_LIN_D] = d;
    r->tail_scale[RI_SIM_LIN_VEL] = tol * sqrt(r->m.H0 / r->m.M);
    r->tail_scale[RI_SIM_LIN_XR] = fmin(d, tol * r->m.H0);
    r->tail_scale[RI_SIM_LIN_XW] = d;
    r->tail_thr[0] = tol;
    r->tail_thr[1] = tol * sqrt(r->m.H0 / r->m.M);
    r->tail_thr[2] = tol * r->m.H0;
    r->tail_next = -INFINITY;
}

static int integrate(run *r)
{
    for (;;) {
        if (r->attempts >= r->cfg->max_steps) {
            return RI_ERR_STEP_BUDGET;
        }
        r->attempts++;
        if (r->cfg->should_stop && r->attempts % POLL_EVERY == 0 &&
            r->cfg->should_stop(r->cfg->stop_ctx)) {
            return RI_ERR_CANCELLED;
        }
        int advanced = 1;
        const int rc = r->contact ? attempt_contact(r, &advanced) : attempt_free(r);
        if (rc < 0) {
            return rc;
        }
        if (!advanced) {
            continue;
        }
        if (settled(r)) {
            return RI_OK;
        }
        if (r->a.t >= r->t_limit - KINK_MIN_GAP) {
            return RI_NOT_SETTLED;
        }
        ri_sim_lin_amp amp;
        if (r->tail && tail_ready(r, &amp)) {
            return linear_tail(r, &amp);
        }
    }
}

/* ---------------------------------------------------------------- run */

static int wheel_equal(const ri_wheel *a, const ri_wheel *b)
{
    return a->M == b->M && a->K == b->K && a->c == b->c && a->C_H == b->C_H;
}

/* The model of cfg into *m, from the workspace's cache when it matches. */
static int model_prepare(ri_sim *ws, const ri_sim_config *cfg, ri_sim_model *m, ri_error *err)
{
    if (ws->model_valid && ws->model_W == cfg->W &&
        wheel_equal(&ws->model_wheel, &cfg->wheel) &&
        ri_rational_equal(&ws->model_track, &cfg->track)) {
        *m = ws->model;
        return RI_OK;
    }
    ws->model_valid = 0;
    const int rc = ri_sim_model_init(m, &cfg->wheel, &cfg->track, cfg->W, err);
    if (rc < 0) {
        return rc;
    }
    ws->model = *m;
    ws->lin_state = 0;
    ws->model_wheel = cfg->wheel;
    ws->model_track = cfg->track;
    ws->model_W = cfg->W;
    ws->model_valid = 1;
    return RI_OK;
}

/* The free-flight limits (g = -W: e -> W/K, q_k -> W/p_k) and e^{lambda dt_out}. */
static void free_init(run *r)
{
    const ri_sim_model *m = &r->m;
    r->exact_free = r->exp4;
    r->einf = m->W / m->K;
    const double dt = 1.0 / r->cfg->sample_rate;
    r->Edt_e = exp(m->lambda_e * dt);
    for (int k = 0; k < m->n_modes; k++) {
        const double p2 = m->p_re[k] * m->p_re[k] + m->p_im[k] * m->p_im[k];
        r->qinf_re[k] = m->W * m->p_re[k] / p2;
        r->qinf_im[k] = -m->W * m->p_im[k] / p2;
        const double mag = exp(m->p_re[k] * dt);
        r->Edt_re[k] = mag * cos(m->p_im[k] * dt);
        r->Edt_im[k] = mag * sin(m->p_im[k] * dt);
    }
}

static int run_init(run *r, ri_sim *ws, const ri_sim_config *cfg, const ri_trajectory *traj,
                    ri_error *err)
{
    memset(r, 0, sizeof *r);
    r->ws = ws;
    r->cfg = cfg;
    r->traj = traj;
    r->V = cfg->V;
    r->lean = cfg->scheme == RI_SIM_SCHEME_EXP4;
    r->exp4 = r->lean || cfg->scheme == RI_SIM_SCHEME_EXP4_NONLINEAR;
    const int rc = model_prepare(ws, cfg, &r->m, err);
    if (rc < 0) {
        return rc;
    }
    /* Step caps from the shortest track period T (4 ms if no mode oscillates): in
     * contact T / CONTACT_DIV (the error control decides below that), in free flight
     * T / FREE_DIV so that a brief re-contact cannot hide inside a step. */
    const double T_min = r->m.omega_max > 0.0 ? TWO_PI / r->m.omega_max : 4e-3;
    r->h_max = fmin(T_min, 4e-3) / (r->exp4 ? CONTACT_DIV4 : CONTACT_DIV);
    r->h_free = fmin(T_min, 4e-3) / FREE_DIV;
    r->k_free = rung_for(r, r->h_free);
    ladder_prepare(r);
    free_init(r);
    /* the implicit solve is kept 1e4 times below the step error tolerance */
    r->m.newton_tol = 1e-4 * cfg->rtol * r->m.delta0;
    r->inv_tol = 1.0 / (cfg->rtol * r->m.delta0);
    double z_begin, z_end, xo_end;
    ri_trajectory_extent(traj, &z_begin, &z_end, &xo_end);
    ri_trajectory_table_range(traj, &r->z_lo, &r->z_hi);
    r->xo_end = xo_end;
    r->t_start = (z_begin - cfg->lead_in) / r->V;
    r->t_limit = r->t_start + cfg->max_duration;
    r->t_past = z_end / r->V;
    r->n_kinks = ri_trajectory_kinks(traj, &r->kink_z);
    r->t_kink = kink_time(r);
    r->i0 = (long)ceil(r->t_start * cfg->sample_rate - 1e-9);
    r->dt_out = 1.0 / cfg->sample_rate;
    r->contact = 1;
    r->restart = 1;
    r->k = 2 * LADDER_PER_OCTAVE;
    controller_init(r);
    tail_init(r);
    r->settle_start = -1.0;
    double dxo;
    const double xo = xo_at(r, r->t_start, &dxo);
    make_point(r, r->t_start, &r->y, 0.0, xo, dxo, &r->a);
    r->peak_d = r->min_d = pt_delta(&r->a);
    r->peak_t = r->min_t = r->t_start;
    return RI_OK;
}

static int fill_result(run *r, ri_sim_result *res)
{
    ri_sim *ws = r->ws;
    memset(res, 0, sizeof *res);
    if (!r->contact && r->n_loss > 0) {
        ws->loss[r->n_loss - 1].end = r->a.t; /* still in the air at the end */
    }
    res->n = r->n;
    res->t0 = (double)r->i0 / r->cfg->sample_rate;
    res->dt = 1.0 / r->cfg->sample_rate;
    /* one block for the sampled arrays (its base is res->t, or res->f for the force
     * alone): fewer, larger allocations */
    const size_t n = r->n ? r->n : 1;
    const int all = r->cfg->output == RI_SIM_OUTPUT_ALL;
    const int n_arr = all ? 5 : r->cfg->output == RI_SIM_OUTPUT_FORCE ? 1 : 0;
    const int borrow = r->cfg->borrow && n_arr && ws_reserve(ws, n, all) == RI_OK;
    double *block = n_arr && !borrow ? malloc((size_t)n_arr * n * sizeof *block) : NULL;
    res->loss = malloc((r->n_loss ? r->n_loss : 1) * sizeof *res->loss);
    if ((n_arr && !borrow && !block) || !res->loss) {
        free(block);
        free(res->loss);
        res->loss = NULL;
        return RI_ERR_NOMEM;
    }
    double **dst[5] = {&res->f, &res->t, &res->x_w, &res->x_r, &res->x_o};
    const int src[5] = {1, 0, 2, 3, 4}; /* workspace buffer of each */
    res->borrowed = borrow;
    for (int i = 0; i < n_arr; i++) {
        if (borrow) {
            *dst[i] = ws->buf[src[i]];
            continue;
        }
        /* t first in the block when all are sampled (the base ri_sim_result_free frees) */
        *dst[i] = block + (size_t)(all ? src[i] : 0) * n;
        if (r->n) {
            memcpy(*dst[i], ws->buf[src[i]], r->n * sizeof *block);
        }
    }
    if (r->n_loss) {
        memcpy(res->loss, ws->loss, r->n_loss * sizeof *res->loss);
    }
    res->n_loss = r->n_loss;
    const double pd = fmax(r->peak_d, 0.0), md = fmax(r->min_d, 0.0);
    res->peak_f = r->m.C_H * pd * sqrt(pd);
    res->peak_t = r->peak_t;
    res->min_f = r->m.C_H * md * sqrt(md);
    res->min_t = r->min_t;
    res->settled_t = r->settle_start >= 0.0 ? r->settle_start : r->a.t;
    res->n_steps = r->n_steps;
    res->n_rejected = r->n_rej;
    res->n_events = r->n_events;
    ws->locate_trials = r->n_locate;
    res->t_end = r->a.t;
    return RI_OK;
}

int ri_sim_run(ri_sim *ws, const ri_sim_config *cfg_in, const ri_trajectory *traj,
               ri_sim_result *res, ri_error *err)
{
    if (!ws || !cfg_in || !traj || !res) {
        return ri_error_set(err, RI_ERR_NULL, "ri_sim_run: %s is NULL",
                            !ws       ? "workspace"
                            : !cfg_in ? "config"
                            : !traj   ? "trajectory"
                                      : "result");
    }
    memset(res, 0, sizeof *res);
    ri_sim_config cfg = *cfg_in;
    fill_defaults(&cfg);
    int rc = check_config(&cfg, err);
    if (rc < 0) {
        return rc;
    }
    run r;
    rc = run_init(&r, ws, &cfg, traj, err);
    if (rc < 0) {
        return rc;
    }
    rc = integrate(&r);
    if (rc < 0) {
        switch (rc) {
        case RI_ERR_STEP_BUDGET:
            return ri_error_set(err, rc,
                                "sim: step budget max_steps = %ld exhausted at t = %g s",
                                cfg.max_steps, r.a.t);
        case RI_ERR_CANCELLED:
            return ri_error_set(err, rc, "sim: cancelled at t = %g s", r.a.t);
        case RI_ERR_NUMERIC:
            return ri_error_set(
                err, rc, "sim: non-finite state or step size underflow at t = %g s", r.a.t);
        default:
            return ri_error_set(err, rc, "sim: %s", ri_status_text(rc));
        }
    }
    const int rc_fill = fill_result(&r, res);
    if (rc_fill < 0) {
        return ri_error_set(err, rc_fill, "sim: out of memory for the result (%zu samples)",
                            r.n);
    }
    if (rc == RI_NOT_SETTLED && err) {
        ri_error_set(err, rc, "sim: not settled after max_duration = %g s", cfg.max_duration);
    }
    return rc;
}
