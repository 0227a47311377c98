/* P1 / P2 forces and the Jenkins et al. (1974) P2 (railimpact/forces.h), and the dip angle of
 * a joint (ri_joint_dip_angle). Each test checks a law, a hand calculation or a documented
 * band (docs/forces.md). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdlib.h>

#include "railimpact/forces.h"
#include "railimpact/joint.h"
#include "railimpact/sim.h"
#include "railimpact/track.h"
#include "ri_test_util.h"

#define PI 3.14159265358979323846

/* Synthetic force with known peaks: static W, a P1 pulse of 250 kN (Gaussian, 0.1 ms) at
 * 1 ms and a P2 bump of 80 kN (Gaussian, 8 ms: its spectrum is 0.2 % at 100 Hz, so the
 * 100 Hz low-pass keeps it) at 30 ms, sampled at 20 kHz from t = -5 ms. P2 = W + 80 kN within
 * 0.5 % at 30 ms within 0.1 ms; P1 = W + 250 kN within 0.1 % at 1 ms within half a sample;
 * the P1 pulse, filtered, does not reach the P2 value. */
static void p1p2_synthetic(void **state)
{
    (void)state;
    const double W = 1e5, dt = 5e-5, t0 = -5e-3;
    const size_t n = 2000;
    double *f = malloc(n * sizeof *f);
    assert_non_null(f);
    for (size_t i = 0; i < n; i++) {
        const double t = t0 + (double)i * dt;
        const double u1 = (t - 1e-3) / 1e-4, u2 = (t - 30e-3) / 8e-3;
        f[i] = W + 250e3 * exp(-u1 * u1) + 80e3 * exp(-u2 * u2);
    }
    ri_p1p2 p;
    assert_int_equal(ri_p1p2_extract(f, n, t0, dt, W, 100.0, &p, NULL), RI_OK);
    print_message("P1 %.1f kN at %.3f ms, P2 %.2f kN at %.3f ms\n", p.P1 / 1e3, p.t1 * 1e3,
                  p.P2 / 1e3, p.t2 * 1e3);
    assert_true(fabs(p.P2 - W - 80e3) < 0.005 * 80e3);
    assert_true(fabs(p.t2 - 30e-3) < 1e-4);
    assert_true(fabs(p.P1 - W - 250e3) < 0.001 * 250e3);
    assert_true(fabs(p.t1 - 1e-3) < 0.5 * dt);
    /* P1 is searched at or before P2 only: a later, higher spike is not P1 */
    f[1500] = W + 400e3; /* t = 70 ms */
    assert_int_equal(ri_p1p2_extract(f, n, t0, dt, W, 100.0, &p, NULL), RI_OK);
    assert_true(fabs(p.P1 - W - 250e3) < 0.001 * 250e3);
    /* a located peak: P1 when it comes at or before t2 (P2, t2 the same), else ignored */
    ri_p1p2 q;
    assert_int_equal(ri_p1p2_extract_peak(f, n, t0, dt, W, 100.0, 1.01e-3, W + 251e3, &q, NULL),
                     RI_OK);
    assert_true(q.P1 == W + 251e3 && q.t1 == 1.01e-3 && q.P2 == p.P2 && q.t2 == p.t2);
    assert_int_equal(ri_p1p2_extract_peak(f, n, t0, dt, W, 100.0, p.t2 + dt, W + 1e6, &q, NULL),
                     RI_OK);
    assert_memory_equal(&q, &p, sizeof q);
    assert_int_equal(ri_p1p2_extract_peak(NULL, n, t0, dt, W, 100.0, 0.0, W, &q, NULL),
                     RI_ERR_NULL);
    free(f);
    assert_int_equal(ri_p1p2_extract(NULL, n, t0, dt, W, 100.0, &p, NULL), RI_ERR_NULL);
    const double g[3] = {W, W, W};
    assert_int_equal(ri_p1p2_extract(g, 3, t0, dt, W, 0.3 / dt, &p, NULL), RI_ERR_INPUT);
    assert_int_equal(ri_p1p2_extract(g, 2, t0, dt, W, 100.0, &p, NULL), RI_ERR_INPUT);
}

/* The zero-phase filter is a 4th-order Butterworth run twice: a long sine of frequency f in
 * the middle of the record comes out with amplitude gain 1 / (1 + (f/f_c)^8) and no shift
 * (at f = f_c / 2: 0.99611; f = f_c: 0.5; f = 2 f_c: 0.00389), within 2e-4 (edges and
 * sampling), on a crest within 10 us. At 10 kHz (f_c = 80 Hz) and 100 kHz with the automatic
 * block length (15 and 64 samples), at 100 kHz also with 32-sample blocks and step by step
 * (block = 1). */
static void lowpass_gain_law(void **state)
{
    (void)state;
    const double f_c = 80.0, W = 1e5;
    const struct {
        double dt;
        size_t block;
    } run[] = {{1e-4, 0}, {1e-5, 0}, {1e-5, 32}, {1e-5, 1}};
    for (size_t c = 0; c < sizeof run / sizeof run[0]; c++) {
        const double dt = run[c].dt;
        const size_t n = (size_t)(4.0 / dt); /* 4 s */
        double *x = malloc(n * sizeof *x);
        assert_non_null(x);
        const double ratio[] = {0.5, 1.0, 2.0};
        for (size_t r = 0; r < 3; r++) {
            const double f = ratio[r] * f_c;
            for (size_t i = 0; i < n; i++) {
                /* a sine that starts and ends with zero slope envelope: Hann-windowed */
                const double t = (double)i * dt, w = sin(PI * (double)i / (double)(n - 1));
                x[i] = W + 1e4 * w * w * cos(2.0 * PI * f * (t - 2.0));
            }
            ri_p1p2 p;
            assert_int_equal(ri_p1p2_extract_at(x, n, 0.0, dt, W, f_c, run[c].block, &p, NULL),
                             RI_OK);
            const double gain = (p.P2 - W) / 1e4, law = 1.0 / (1.0 + pow(ratio[r], 8.0));
            print_message("dt %g s, block %zu, f/f_c = %.1f: gain %.6f, law %.6f, P2 at "
                          "%.7f s\n",
                          dt, run[c].block, ratio[r], gain, law, p.t2);
            assert_true(fabs(gain - law) < 2e-4);
            /* a crest of the cosine (the envelope is flat: which one is not determined) */
            assert_true(fabs(remainder(p.t2 - 2.0, 1.0 / f)) < 1e-5 && fabs(p.t2 - 2.0) < 0.1);
        }
        free(x);
    }
}

/* The equivalent Jenkins track of the published eq. (5) for M_u = 600 kg (Table 1). */
static ri_jenkins_track table1_track(void)
{
    ri_rational h;
    ri_rational_wu_thompson_2003(&h);
    ri_jenkins_track jt;
    assert_int_equal(ri_jenkins_track_of(&h, 600.0, &jt, NULL), RI_OK);
    return jt;
}

/* Simulates the joint of t at kmh with W = 100 kN into r (fs > 0: the force alone at that
 * rate; 0: the default output). Returns the config used. */
static ri_sim_config simulate(ri_sim *ws, const ri_trajectory *t, double kmh, double fs,
                              ri_sim_result *r)
{
    ri_sim_config c;
    ri_sim_config_default(&c);
    c.V = kmh / 3.6;
    c.W = 1e5;
    if (fs > 0.0) {
        c.sample_rate = fs;
        c.output = RI_SIM_OUTPUT_FORCE;
    }
    assert_true(ri_sim_run(ws, &c, t, r, NULL) >= 0);
    return c;
}

/* One extraction against the step-by-step one (block = 1): P2 within P1P2_RTOL of its
 * dynamic part, t2 within 1e-9 s (the same sample: only the parabola's rounding differs),
 * P1 and t1 identical (docs/forces.md). */
#define P1P2_RTOL 1e-9

static void expect_as_full_rate(const double *f, size_t n, double t0, double dt, double W,
                                double f_c, size_t block)
{
    ri_p1p2 full, blk;
    assert_int_equal(ri_p1p2_extract_at(f, n, t0, dt, W, f_c, 1, &full, NULL), RI_OK);
    assert_int_equal(ri_p1p2_extract_at(f, n, t0, dt, W, f_c, block, &blk, NULL), RI_OK);
    if (!(fabs(blk.P2 - full.P2) <= P1P2_RTOL * (full.P2 - W) &&
          fabs(blk.t2 - full.t2) <= 1e-9 && blk.P1 == full.P1 && blk.t1 == full.t1)) {
        print_message("block %zu: P2 %.9f / %.9f kN at %.9f / %.9f ms, P1 %.6f / %.6f kN\n",
                      block, full.P2 * 1e-3, blk.P2 * 1e-3, full.t2 * 1e3, blk.t2 * 1e3,
                      full.P1 * 1e-3, blk.P1 * 1e-3);
        fail();
    }
}

/* The block-exact extraction against the step-by-step one on simulated records of the
 * Fig. 7 joint (loss of contact above ~60 km/h): the 19-speed sweep 20-200 km/h at 100 kHz
 * (the analysis rate) and 80 km/h at the simulator's default 20 kHz, with the automatic
 * block length and blocks of 2, 7 and 64 samples. Measured: 7e-12 of P2 - W at most. */
static void p2_blocks_vs_full_rate(void **state)
{
    (void)state;
    ri_sim *ws = NULL;
    assert_int_equal(ri_sim_new(&ws, NULL), RI_OK);
    const double f_c = RI_P2_CUTOFF_FACTOR * table1_track().f_2;
    const ri_joint j = ri_test_joint(RI_JOINT_DIPPED, 7e-3, 1e-3, 10e-3, 0.5);
    ri_trajectory *t = ri_test_trajectory(&j, 0.46);
    const size_t blocks[] = {0, 2, 7, 64};
    for (int k = 0; k <= 19; k++) {
        ri_sim_result r;
        const ri_sim_config c =
            simulate(ws, t, k < 19 ? 20.0 + 10.0 * k : 80.0, k < 19 ? 1e5 : 0.0, &r);
        for (size_t b = 0; b < sizeof blocks / sizeof blocks[0]; b++) {
            expect_as_full_rate(r.f, r.n, r.t0, r.dt, c.W, f_c, blocks[b]);
        }
        ri_sim_result_free(&r);
    }
    ri_trajectory_free(&t);
    ri_sim_free(&ws);
}

/* Two P2 bumps (Gaussians of 8 ms) 30 ms apart whose heights differ by 1 N: on a grid of
 * one output per 64 samples the lower one's grid samples can be the larger (the grid misses
 * the crest by up to ~100 N), so both lobes must be refined. The higher bump is moved
 * across one grid spacing in 16 steps; every position must give the step-by-step result,
 * and the same for a record that ends (and one that starts) on a rising filtered force. */
static void p2_blocks_two_lobes(void **state)
{
    (void)state;
    const double W = 1e5, dt = 1e-5, f_c = 88.5;
    const size_t n = 12000;
    double *f = malloc(n * sizeof *f);
    assert_non_null(f);
    for (int s = 0; s < 16; s++) {
        const double t_hi = 60e-3 + 0.64e-3 * s / 16.0;
        for (size_t i = 0; i < n; i++) {
            const double t = (double)i * dt, u1 = (t - 30e-3) / 8e-3, u2 = (t - t_hi) / 8e-3;
            f[i] = W + 80e3 * exp(-u1 * u1) + (80e3 + 1.0) * exp(-u2 * u2);
        }
        expect_as_full_rate(f, n, 0.0, dt, W, f_c, 64);
        expect_as_full_rate(f, n, 0.0, dt, W, f_c, 0);
        expect_as_full_rate(f, 7000 + 3 * (size_t)s, 0.0, dt, W, f_c, 64); /* ends rising */
    }
    for (size_t i = 0; i < n; i++) { /* starts on a bump: the largest output is at i = 0 */
        const double u = (double)i * dt / 8e-3;
        f[i] = W + 80e3 * exp(-u * u);
    }
    expect_as_full_rate(f, n, 0.0, dt, W, f_c, 64);
    free(f);
}

/* Jenkins' formula on a hand-computed case (the classic British values Mt = 245 kg,
 * Kt = 150 MN/m, Ct = 55.1 kN s/m, with Mu = 500 kg, P0 = 100 kN, 2 alpha = 10 mrad,
 * V = 30 m/s): sqrt(Mu/(Mu+Mt)) = sqrt(500/745) = 0.819232; 1 - Ct pi / (4 sqrt(Kt 745)) =
 * 1 - 173102 / 1337161 = 0.870545; sqrt(Kt Mu) = 273861.3 N s/m; P2 = 100000 + 0.3 x 0.819232
 * x 0.870545 x 273861.3 = 158593.6 N (to 0.1 N). Zero angle gives P0; bad input NaN. */
static void jenkins_hand_case(void **state)
{
    (void)state;
    ri_jenkins_input in = {.P0 = 100e3,
                           .two_alpha = 0.01,
                           .V = 30.0,
                           .M_u = 500.0,
                           .track = {.K_t = 150e6, .M_t = 245.0, .C_t = 55.1e3, .f_2 = 0.0}};
    assert_true(fabs(ri_p2_jenkins(&in) - 158593.6) < 0.1);
    in.two_alpha = 0.0;
    assert_true(ri_p2_jenkins(&in) == 100e3);
    in.two_alpha = -0.01;
    assert_true(isnan(ri_p2_jenkins(&in)));
    in.two_alpha = 0.01;
    in.M_u = 0.0;
    assert_true(isnan(ri_p2_jenkins(&in)));
    assert_true(isnan(ri_p2_jenkins(NULL)));
}

/* An eq. (5) receptance that is exactly one mass-spring-damper, 1 / (M s^2 + C s + K) (the
 * numerator cancels the second denominator factor), gives back K, M and C (1e-9 relative)
 * and f_2 = sqrt(K / (M_u + M)) / 2 pi. */
static void jenkins_track_of_sdof(void **state)
{
    (void)state;
    const double M = 245.0, C = 55.1e3, K = 150e6, p = 3000.0, q = 4e7, M_u = 600.0;
    /* (s^2 + C/M s + K/M)(s^2 + p s + q), numerator (s^2 + p s + q) / M */
    const double c1 = C / M, c0 = K / M;
    ri_rational h = {.a = {c1 + p, c0 + c1 * p + q, c0 * p + c1 * q, c0 * q},
                     .b = {0.0, 1.0 / M, p / M, q / M}};
    ri_jenkins_track t;
    assert_int_equal(ri_jenkins_track_of(&h, M_u, &t, NULL), RI_OK);
    assert_true(fabs(t.K_t / K - 1.0) < 1e-9);
    assert_true(fabs(t.M_t / M - 1.0) < 1e-9);
    assert_true(fabs(t.C_t / C - 1.0) < 1e-9);
    assert_true(fabs(t.f_2 - sqrt(K / (M_u + M)) / (2.0 * PI)) < 1e-9 * t.f_2);
    assert_int_equal(ri_jenkins_track_of(&h, 0.0, &t, NULL), RI_ERR_INPUT);
    h.b[3] = -1.0;
    assert_int_equal(ri_jenkins_track_of(&h, M_u, &t, NULL), RI_ERR_INPUT);
}

/* Dip angle: 4 d / L for a dipped joint, 0 for a flat one, and for a measured profile
 * sampled from the dipped surface (1 mm spacing) the slopes at the gap edges:
 * 4 d / L (1 - w / (2 L)) within 1 %. */
static void dip_angle_of_joint(void **state)
{
    (void)state;
    const double d = 0.01, L = 0.5, w = 0.007;
    ri_joint j = ri_test_joint(RI_JOINT_DIPPED, w, 0.001, d, L);
    assert_true(fabs(ri_joint_dip_angle(&j) - 4.0 * d / L) < 1e-15);
    ri_joint f = ri_test_joint(RI_JOINT_FLAT, w, 0.001, 0.0, 0.0);
    assert_true(ri_joint_dip_angle(&f) == 0.0);
    enum { N = 1000 };
    double *z = malloc(2 * N * sizeof *z), *y = malloc(2 * N * sizeof *y);
    assert_non_null(z);
    assert_non_null(y);
    for (int i = 0; i < N; i++) {
        const double s = 0.5 * w + 1e-3 * (N - 1 - i); /* from far to the gap edge */
        z[i] = -s;
        z[2 * N - 1 - i] = s;
        y[i] = d * pow(1.0 - s / L > 0 ? 1.0 - s / L : 0.0, 2.0);
        y[2 * N - 1 - i] = y[i];
    }
    ri_joint p = {RI_JOINT_PROFILE, w, 0.0, 0.0, 0.0, z, y, 2 * N};
    const double expect = 4.0 * d / L * (1.0 - w / (2.0 * L));
    print_message("profile dip angle %.4f mrad, expected %.4f\n", ri_joint_dip_angle(&p) * 1e3,
                  expect * 1e3);
    assert_true(fabs(ri_joint_dip_angle(&p) / expect - 1.0) < 0.01);
    j.d = 1.0; /* fails ri_joint_check */
    assert_true(isnan(ri_joint_dip_angle(&j)));
    free(z);
    free(y);
}

/* Our P2 against Jenkins for small dips without loss of contact (Table 1, published eq. (5),
 * no gap, no step, 100 kN): where the dip is at least as long as the distance travelled in
 * one P2 period, L >= V / f_2, Jenkins' ramp assumption holds and the dynamic parts P2 - P0
 * agree within -8 % ... +4 % (measured 0.945 ... 1.023 over d = 0.5 - 5 mm, L = 0.5, 1 m,
 * 40 - 200 km/h; docs/forces.md). Shorter dips end before the P2 peak develops: ours is
 * lower (0.62 at L = 0.5 m, 200 km/h), which the test checks as "below". */
static void p2_vs_jenkins_small_dips(void **state)
{
    (void)state;
    ri_sim *ws = NULL;
    assert_int_equal(ri_sim_new(&ws, NULL), RI_OK);
    const ri_jenkins_track jt = table1_track();
    const double depth[] = {0.5e-3, 2e-3, 5e-3}, len[] = {0.5, 1.0};
    double lo = 1e9, hi = -1e9;
    for (size_t a = 0; a < 3; a++) {
        for (size_t b = 0; b < 2; b++) {
            for (int k = 0; k < 5; k++) {
                const double kmh = 40.0 + 40.0 * k;
                ri_joint j = ri_test_joint(RI_JOINT_DIPPED, 0.0, 0.0, depth[a], len[b]);
                ri_trajectory *t = ri_test_trajectory(&j, 0.46);
                ri_sim_result r;
                const ri_sim_config c = simulate(ws, t, kmh, 0.0, &r);
                ri_p1p2 p;
                assert_int_equal(ri_p1p2_extract(r.f, r.n, r.t0, r.dt, c.W,
                                                 RI_P2_CUTOFF_FACTOR * jt.f_2, &p, NULL),
                                 RI_OK);
                const ri_jenkins_input in = {c.W, ri_joint_dip_angle(&j), c.V, 600.0, jt};
                const double ratio = (p.P2 - c.W) / (ri_p2_jenkins(&in) - c.W);
                if (r.n_loss == 0) {
                    if (len[b] >= c.V / jt.f_2) {
                        lo = fmin(lo, ratio);
                        hi = fmax(hi, ratio);
                    } else {
                        assert_true(ratio < 1.0);
                    }
                }
                ri_sim_result_free(&r);
                ri_trajectory_free(&t);
            }
        }
    }
    print_message("P2 / Jenkins (dynamic parts), long dips: %.3f ... %.3f\n", lo, hi);
    assert_true(lo > 0.92 && hi < 1.04);
    ri_sim_free(&ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(p1p2_synthetic),         cmocka_unit_test(lowpass_gain_law),
        cmocka_unit_test(jenkins_hand_case),      cmocka_unit_test(jenkins_track_of_sdof),
        cmocka_unit_test(dip_angle_of_joint),     cmocka_unit_test(p2_vs_jenkins_small_dips),
        cmocka_unit_test(p2_blocks_vs_full_rate), cmocka_unit_test(p2_blocks_two_lobes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
