/* railimpact/sim.h — time-domain wheel/rail interaction (section 3, eqs 5–7).
 *
 * The wheel (eq. 6: mass M, spring K and damper c to the contact point) and the track
 * (eq. 5, as the sum of its modes) are linear and are integrated exactly for a force
 * that varies as a cubic over a step (the Hermite interpolant of the force and its rate
 * at both ends); the Hertzian force f = C_H delta^(3/2) (eq. 7) and its rate are solved
 * implicitly at each step end. The same step with the force quadratic gives the error
 * estimate (embedded pair of orders 4 and 3); loss of contact, re-contact and the kinks
 * of x_o are located in time and stepped onto exactly. The run starts from static
 * equilibrium under W (the total static contact force) and moves x_o(V t) past the
 * contact.
 *
 * Time t = z / V: t = 0 when the wheel centre is over the middle of the gap.
 * Displacements are reported relative to the initial static equilibrium, positive down. */
#ifndef RAILIMPACT_SIM_H
#define RAILIMPACT_SIM_H

#include <stddef.h>

#include "railimpact/joint.h"
#include "railimpact/status.h"
#include "railimpact/track.h"
#include "railimpact/wheel.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The contact-step scheme (docs/time-domain.md). */
typedef enum ri_sim_scheme {
    /* default: one implicit step with a cubic Hermite force (fourth order) and an embedded
     * third-order estimate; once the force has settled near W past the joint, the exact
     * solution of the linearised system (the settling tail) */
    RI_SIM_SCHEME_EXP4 = 0,
    /* step doubling with local extrapolation (three steps per attempt; the scheme before
     * issue 10, kept to compare) */
    RI_SIM_SCHEME_DOUBLING = 1,
    /* one implicit step with a quadratic force (third order) and an embedded second-order
     * estimate (issue 10, session 2; kept to compare) */
    RI_SIM_SCHEME_EXP3 = 2,
    /* EXP4 with the Hertz law to the end of the run and every force sample from delta:
     * the default without its linear tail and its force-cubic samples (issue 10, session
     * 3's default; kept to compare) */
    RI_SIM_SCHEME_EXP4_NONLINEAR = 3
} ri_sim_scheme;

/* What the run samples on its uniform output grid (docs/time-domain.md). */
typedef enum ri_sim_output {
    RI_SIM_OUTPUT_ALL = 0,   /* default: t, f, x_w, x_r, x_o */
    RI_SIM_OUTPUT_FORCE = 1, /* f only (t, x_w, x_r, x_o are NULL): a force spectrum */
    RI_SIM_OUTPUT_NONE = 2   /* no samples (n = 0): peaks, minima, losses, settling only */
} ri_sim_output;

typedef struct ri_sim_config {
    double V;             /* train speed, m/s (> 0) */
    double W;             /* static contact force, N (> 0) */
    ri_wheel wheel;       /* eq. (6), (7) */
    ri_rational track;    /* eq. (5) */
    double sample_rate;   /* output grid, Hz (default 20000 if 0) */
    double rtol;          /* integrator tolerance (default 1e-5 if 0; docs/time-domain.md) */
    double lead_in;       /* m of travel simulated before the disturbance begins (0.1 if 0) */
    double min_duration;  /* s: simulate at least this long from the start (0: none) */
    double settle_tol;    /* |f - W| / W below which the force counts as settled (1e-4 if 0) */
    double max_duration;  /* s: hard cap on simulated time (default 5 s if 0) */
    long max_steps;       /* step budget (default 2,000,000 if 0) */
    ri_sim_scheme scheme; /* contact steps (default RI_SIM_SCHEME_EXP4 = 0) */
    ri_sim_output output; /* sampled arrays (default RI_SIM_OUTPUT_ALL = 0) */
    int borrow;           /* 1: the result's sampled arrays are the workspace's own buffers
                           * (no copy), valid until the next ri_sim_run on it or ri_sim_free;
                           * 0 (default): the result owns a copy */
    /* Optional cancellation: checked every few hundred steps; non-zero return stops the
     * run with RI_ERR_CANCELLED. Called from the computing thread. */
    int (*should_stop)(void *ctx);
    void *stop_ctx;
} ri_sim_config;

/* Fills the defaults above with V and W left at 0 (the caller must set them), the wheel
 * of Table 1 and the paper's track coefficients. */
void ri_sim_config_default(ri_sim_config *c);

typedef struct ri_interval {
    double start, end; /* s */
} ri_interval;

/* All arrays are owned by the result and released by ri_sim_result_free() (t, f, x_w,
 * x_r and x_o share one allocation whose base is t, or f when only the force is sampled:
 * never free() them one by one), unless the config asked to borrow them (borrowed = 1:
 * they belong to the workspace). Arrays the config's output did not ask for are NULL. */
typedef struct ri_sim_result {
    size_t n;              /* samples on the uniform grid t_i = t0 + i dt */
    double t0, dt;         /* s */
    double *t;             /* s */
    double *f;             /* contact force, N */
    double *x_w;           /* wheel displacement at the contact, m, rel. to static */
    double *x_r;           /* rail displacement at the contact, m, rel. to static */
    double *x_o;           /* excitation x_o(V t), m */
    double peak_f, peak_t; /* maximum contact force (N) and when (s), located between steps */
    double min_f, min_t;   /* minimum contact force (N) and when (s) */
    ri_interval *loss;     /* loss-of-contact intervals, in time order */
    size_t n_loss;
    double settled_t; /* s: start of the final settled window (docs/time-domain.md:
                       * past the joint, |f - W| <= settle_tol W, wheel and rail at rest,
                       * held 20 ms); the end time if RI_NOT_SETTLED */
    long n_steps, n_rejected, n_events; /* accepted, rejected steps; losses + re-contacts */
    double t_end; /* s: where the run stopped (the end of its last step) */
    int borrowed; /* the sampled arrays are the workspace's (ri_sim_config.borrow) */
} ri_sim_result;

typedef struct ri_sim ri_sim; /* per-worker workspace; not shared between threads */

int ri_sim_new(ri_sim **out, ri_error *err);
void ri_sim_free(ri_sim **p);

/* Runs one case. traj is borrowed (read-only; may be shared between threads).
 * On success (>= 0) *res is filled and owned by the caller; on error it is left empty.
 * RI_NOT_SETTLED (informational): max_duration reached first, the result is complete.
 * Errors: RI_ERR_NULL, RI_ERR_INPUT (config, message names the field), RI_ERR_UNSTABLE
 * (track poles), RI_ERR_STEP_BUDGET, RI_ERR_CANCELLED, RI_ERR_NUMERIC, RI_ERR_NOMEM. */
int ri_sim_run(ri_sim *ws, const ri_sim_config *cfg, const ri_trajectory *traj,
               ri_sim_result *res, ri_error *err);

void ri_sim_result_free(ri_sim_result *res);

#ifdef __cplusplus
}
#endif
#endif
