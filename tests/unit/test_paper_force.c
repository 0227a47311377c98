/* The paper's section 4: Fig. 7 (impact at a dipped joint, 80 and 160 km/h) and the
 * trends of Figs 8 and 9 (peak force / static load against speed, 20-200 km/h).
 * Joints: gap w = 7 mm, dips over L = 0.5 m on each side (the paper's "1 m long"
 * dip, symmetric about the joint), W = 100 kN, Table 1 wheel, the published track
 * coefficients of eq. (5), wheel radius 0.46 m (not given in the paper). The
 * tables are printed; docs/time-domain.md quotes them. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "railimpact/sim.h"
#include "ri_test_util.h"

#define N_SPEED 19 /* 20, 30, ..., 200 km/h */
#define W_STATIC 1e5

static double speed_kmh(int i)
{
    return 20.0 + 10.0 * i;
}

static ri_trajectory *traj(ri_joint_type type, double d, double h)
{
    const ri_joint j = ri_test_joint(type, 0.007, h, d, 0.5);
    return ri_test_trajectory(&j, 0.46);
}

static void run(ri_sim *ws, const ri_trajectory *t, double kmh, ri_sim_result *res)
{
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = kmh / 3.6;
    c.W = W_STATIC;
    ri_error err;
    const int rc = ri_sim_run(ws, &c, t, res, &err);
    if (rc != RI_OK) {
        print_error("ri_sim_run at %g km/h: %s\n", kmh, err.msg);
    }
    assert_int_equal(rc, RI_OK);
}

/* ---------------------------------------------------------------- Fig. 7 */

/* Largest force within [t_a, t_b] of the record. */
static double max_force(const ri_sim_result *r, double t_a, double t_b)
{
    double m = 0.0;
    for (size_t i = 0; i < r->n; i++) {
        if (r->t[i] >= t_a && r->t[i] <= t_b && r->f[i] > m) {
            m = r->f[i];
        }
    }
    return m;
}

static double min_force(const ri_sim_result *r, double t_a, double t_b)
{
    double m = INFINITY;
    for (size_t i = 0; i < r->n; i++) {
        if (r->t[i] >= t_a && r->t[i] <= t_b && r->f[i] < m) {
            m = r->f[i];
        }
    }
    return m;
}

/* Fig. 7: w = 7 mm, h = +1 mm, d = 10 mm. "the ratio of the peak force to the static
 * load reaches 4 and 6 for 80 and 160 km/h": the paper gives whole numbers, so the
 * ratios must round to 4 and 6 (+-12.5 % and +-8 %). At 160 km/h contact is lost
 * before the impact (an interval that starts before t = 0, with the wheel over the
 * dip before the gap) and again after it; at 80 km/h the rail only unloads partly
 * before the impact (f > 0) and the first loss follows the impact. After the
 * re-contact "a second but smaller impact occurs": above W, below the peak. */
static void fig7_impact(void **state)
{
    (void)state;
    ri_trajectory *t = traj(RI_JOINT_DIPPED, 0.010, 0.001);
    ri_sim *ws = NULL;
    assert_int_equal(ri_sim_new(&ws, NULL), RI_OK);
    const double kmh[2] = {80.0, 160.0}, expect[2] = {4.0, 6.0};
    for (int k = 0; k < 2; k++) {
        ri_sim_result r;
        run(ws, t, kmh[k], &r);
        const double ratio = r.peak_f / W_STATIC;
        print_message("Fig. 7, %3.0f km/h: peak/W = %.4f at t = %.3f ms (paper: %.0f); "
                      "%zu loss interval(s):",
                      kmh[k], ratio, 1e3 * r.peak_t, expect[k], r.n_loss);
        for (size_t i = 0; i < r.n_loss; i++) {
            print_message(" [%.3f, %.3f] ms", 1e3 * r.loss[i].start, 1e3 * r.loss[i].end);
        }
        print_message("\n");
        assert_true(fabs(ratio - expect[k]) < 0.5);
        size_t before = 0, after = 0;
        for (size_t i = 0; i < r.n_loss; i++) {
            before += r.loss[i].end <= r.peak_t;
            after += r.loss[i].start > r.peak_t;
        }
        assert_int_equal(before + after, r.n_loss);
        assert_true(after >= 1);
        if (k == 1) {
            assert_int_equal(before, 1);
            assert_true(r.loss[0].start < 0.0);
        } else {
            assert_int_equal(before, 0);
            const double fmin = min_force(&r, r.t[0], r.peak_t - 1e-3);
            print_message("  partial unloading before the impact: min f/W = %.3f\n",
                          fmin / W_STATIC);
            assert_true(fmin > 0.0 && fmin < 0.9 * W_STATIC);
        }
        /* the second impact: after the first loss that follows the peak */
        const ri_interval *L = &r.loss[before];
        const double f2 = max_force(&r, L->end, L->end + 0.02);
        print_message("  second impact: max f/W = %.3f after %.3f ms\n", f2 / W_STATIC,
                      1e3 * L->end);
        assert_true(f2 > W_STATIC && f2 < r.peak_f);
        ri_sim_result_free(&r);
    }
    ri_sim_free(&ws);
    ri_trajectory_free(&t);
}

/* ---------------------------------------------------------------- Figs 8, 9 */

enum { DIP5, DIP10, FLAT, N_FAMILY };
#define N_STEP 7 /* h = 0, +1, +2, +3, -1, -2, -3 mm */

typedef struct sweeps {
    double p[N_FAMILY][N_STEP][N_SPEED]; /* peak / W; NAN where not run (flat, h = 0) */
} sweeps;

static double step_mm(int ih)
{
    return ih <= 3 ? (double)ih : -(double)(ih - 3);
}

static void sweep_one(ri_sim *ws, int fam, int ih, sweeps *s)
{
    const double d = fam == DIP5 ? 0.005 : (fam == DIP10 ? 0.010 : 0.0);
    ri_trajectory *t =
        traj(fam == FLAT ? RI_JOINT_FLAT : RI_JOINT_DIPPED, d, 1e-3 * step_mm(ih));
    for (int iv = 0; iv < N_SPEED; iv++) { /* one trajectory for the whole sweep */
        ri_sim_result r;
        run(ws, t, speed_kmh(iv), &r);
        s->p[fam][ih][iv] = r.peak_f / W_STATIC;
        ri_sim_result_free(&r);
    }
    ri_trajectory_free(&t);
}

static void print_table(const sweeps *s, int fam, const char *title)
{
    print_message("%s: peak / W\n  km/h", title);
    for (int ih = 0; ih < N_STEP; ih++) {
        print_message("  h=%+.0fmm", step_mm(ih));
    }
    print_message("\n");
    for (int iv = 0; iv < N_SPEED; iv++) {
        print_message("  %4.0f", speed_kmh(iv));
        for (int ih = 0; ih < N_STEP; ih++) {
            print_message("  %7.3f", s->p[fam][ih][iv]);
        }
        print_message("\n");
    }
}

static int setup_sweeps(void **state)
{
    sweeps *s = calloc(1, sizeof *s);
    ri_sim *ws = NULL;
    if (!s || ri_sim_new(&ws, NULL) != RI_OK) {
        free(s);
        return -1;
    }
    for (int fam = 0; fam < N_FAMILY; fam++) {
        for (int ih = 0; ih < N_STEP; ih++) {
            sweep_one(ws, fam, ih, s);
        }
    }
    ri_sim_free(&ws);
    print_table(s, DIP5, "Fig. 8 (a, c): 5 mm dip, 7 mm gap");
    print_table(s, DIP10, "Fig. 8 (b, d): 10 mm dip, 7 mm gap");
    print_table(s, FLAT, "Fig. 9: flat joint, 7 mm gap (h = 0 not in the paper)");
    *state = s;
    return 0;
}

static int teardown_sweeps(void **state)
{
    free(*state);
    return 0;
}

/* Every sweep is smooth: adjacent speeds (10 km/h apart) never differ by more than
 * a factor 1.5 (the brief's "no order-of-magnitude jump"; measured <= 1.2). */
static void sweeps_are_smooth(void **state)
{
    const sweeps *s = *state;
    double worst = 1.0;
    for (int fam = 0; fam < N_FAMILY; fam++) {
        for (int ih = 0; ih < N_STEP; ih++) {
            for (int iv = 0; iv + 1 < N_SPEED; iv++) {
                const double a = s->p[fam][ih][iv], b = s->p[fam][ih][iv + 1];
                assert_true(a >= 1.0 && b >= 1.0);
                worst = fmax(worst, fmax(a / b, b / a));
            }
        }
    }
    print_message("largest adjacent-speed ratio: %.3f\n", worst);
    assert_true(worst <= 1.5);
}

/* Fig. 8: "In general, the maximum impact force increases as the speed goes up";
 * Fig. 9 (a): the same for the flat step-up joints. Wiggles are allowed: a speed
 * step may lower the peak by at most 5 % (the onset of the loss of contact before
 * the impact flattens the 10 mm curves above ~140 km/h, as the paper notes), and the
 * peak at 200 km/h is at least 1.5 times that at 20 km/h. */
static void peak_rises_with_speed(void **state)
{
    const sweeps *s = *state;
    for (int fam = 0; fam < N_FAMILY; fam++) {
        for (int ih = 0; ih < N_STEP; ih++) {
            if (fam == FLAT && step_mm(ih) <= 0.0) {
                continue; /* step-down: levels off (below); h = 0: not in the paper */
            }
            const double *p = s->p[fam][ih];
            for (int iv = 0; iv + 1 < N_SPEED; iv++) {
                assert_true(p[iv + 1] >= 0.95 * p[iv]);
            }
            assert_true(p[N_SPEED - 1] >= 1.5 * p[0]);
        }
    }
}

/* Fig. 8 (a): "For the rail with a 5 mm dip, the peak force becomes larger and larger
 * as the step-up size increases from 0 to 3 mm" - at every speed. And the step
 * matters much more there than for the 10 mm dip: at 100 km/h and above, the 3 mm
 * step-up raises the peak by > 50 % over h = 0. */
static void dip5_peak_rises_with_step_up(void **state)
{
    const sweeps *s = *state;
    for (int iv = 0; iv < N_SPEED; iv++) {
        for (int ih = 0; ih < 3; ih++) {
            assert_true(s->p[DIP5][ih + 1][iv] > s->p[DIP5][ih][iv]);
        }
        if (speed_kmh(iv) >= 100.0) {
            assert_true(s->p[DIP5][3][iv] > 1.5 * s->p[DIP5][0][iv]);
        }
    }
}

/* Fig. 8 (b, d): "for the 10 mm dipped rail, the peak force shows only very slight
 * changes when the step-up size varies ... very similar for both step-up and
 * step-down joints". Bounds: at every speed, all seven step sizes (0 to +-3 mm)
 * within 20 % of each other and |h| <= 2 mm within 8 %; a step-up and the step-down
 * of the same size within 12 %. Measured: 19.4 % (the 3 mm step-up at 20 km/h is
 * the largest departure), 6.8 %, 9.5 %. */
static void dip10_nearly_independent_of_step(void **state)
{
    const sweeps *s = *state;
    double spread_all = 1.0, spread_2 = 1.0, updown = 0.0;
    for (int iv = 0; iv < N_SPEED; iv++) {
        double lo = INFINITY, hi = 0.0, lo2 = INFINITY, hi2 = 0.0;
        for (int ih = 0; ih < N_STEP; ih++) {
            const double p = s->p[DIP10][ih][iv];
            lo = fmin(lo, p);
            hi = fmax(hi, p);
            if (fabs(step_mm(ih)) <= 2.0) {
                lo2 = fmin(lo2, p);
                hi2 = fmax(hi2, p);
            }
        }
        spread_all = fmax(spread_all, hi / lo);
        spread_2 = fmax(spread_2, hi2 / lo2);
        for (int ih = 1; ih <= 3; ih++) {
            const double up = s->p[DIP10][ih][iv], down = s->p[DIP10][ih + 3][iv];
            updown = fmax(updown, fabs(up - down) / fmin(up, down));
        }
    }
    print_message("10 mm dip: max spread over h: %.3f (all), %.3f (|h| <= 2 mm); max "
                  "up/down difference %.3f\n",
                  spread_all, spread_2, updown);
    assert_true(spread_all <= 1.20);
    assert_true(spread_2 <= 1.08);
    assert_true(updown <= 0.12);
}

/* Fig. 9 (b): for the flat step-down joints the peak "only increases slightly as the
 * speed goes up to 50 km/h. After that the maximum impact forces do not increase
 * further and they are almost the same for the three step-down joint sizes".
 * Bounds: from 60 km/h on, each sweep varies by < 8 % and the three sizes stay
 * within 15 % of each other (measured 4.1 % and 13.1 %). Fig. 9 (a): the step-up joints rise
 * with speed (checked above), "similar to the 5 mm dipped rail joint": within 25 % of the 5 mm
 * dip with the same step, at every speed. */
static void flat_joints(void **state)
{
    const sweeps *s = *state;
    double var = 1.0, across = 1.0, like5 = 0.0;
    for (int ih = 4; ih < N_STEP; ih++) {
        double lo = INFINITY, hi = 0.0;
        for (int iv = 0; iv < N_SPEED; iv++) {
            if (speed_kmh(iv) >= 60.0) {
                lo = fmin(lo, s->p[FLAT][ih][iv]);
                hi = fmax(hi, s->p[FLAT][ih][iv]);
            }
        }
        var = fmax(var, hi / lo);
    }
    for (int iv = 0; iv < N_SPEED; iv++) {
        if (speed_kmh(iv) >= 60.0) {
            double lo = INFINITY, hi = 0.0;
            for (int ih = 4; ih < N_STEP; ih++) {
                lo = fmin(lo, s->p[FLAT][ih][iv]);
                hi = fmax(hi, s->p[FLAT][ih][iv]);
            }
            across = fmax(across, hi / lo);
        }
        for (int ih = 1; ih <= 3; ih++) {
            const double f = s->p[FLAT][ih][iv], d = s->p[DIP5][ih][iv];
            like5 = fmax(like5, fabs(f - d) / d);
        }
    }
    print_message("flat step-down above 50 km/h: variation with speed %.3f, across sizes "
                  "%.3f; flat step-up vs 5 mm dip: %.3f\n",
                  var, across, like5);
    assert_true(var < 1.08);
    assert_true(across < 1.15);
    assert_true(like5 < 0.25);
    for (int ih = 4; ih < N_STEP; ih++) { /* the increase up to 50 km/h is slight */
        assert_true(s->p[FLAT][ih][3] < 1.4 * s->p[FLAT][ih][0]);
    }
}

int main(void)
{
    const struct CMUnitTest fig7[] = {cmocka_unit_test(fig7_impact)};
    const struct CMUnitTest trends[] = {
        cmocka_unit_test(sweeps_are_smooth),
        cmocka_unit_test(peak_rises_with_speed),
        cmocka_unit_test(dip5_peak_rises_with_step_up),
        cmocka_unit_test(dip10_nearly_independent_of_step),
        cmocka_unit_test(flat_joints),
    };
    const int a = cmocka_run_group_tests_name("fig7", fig7, NULL, NULL);
    const int b =
        cmocka_run_group_tests_name("figs 8 and 9", trends, setup_sweeps, teardown_sweeps);
    return a + b;
}
