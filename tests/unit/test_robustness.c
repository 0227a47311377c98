/* Robustness property: whatever the validator lets through, the solver ends — with a result
 * that obeys the basic laws, or with a clean problem — and never hangs or crashes.
 *
 * Random requests (fixed seed, so a failure is reproducible) are drawn across the documented
 * ranges of docs/api.md, extremes included: deep short dips, big steps, wide gaps, light and
 * heavy wheels, 1–500 km/h. Each case is run through ri_api_predict, the CLI's path. For a
 * success: the peak force is at least the static load (the run starts in static equilibrium),
 * the minimum force is >= 0 (contact cannot pull), the peak lies in [min, max], every
 * loss-of-contact interval is ordered and disjoint, and the force history is finite. A failure
 * must be a problem with a status and a message (for example a step budget), not a crash. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "railimpact_api/api.h"

static uint64_t rng_state = 0x9e3779b97f4a7c15ULL;

/* Uniform in [0, 1): a 64-bit LCG (Knuth's MMIX constants), top 53 bits. */
static double uniform(void)
{
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

static double between(double lo, double hi)
{
    return lo + (hi - lo) * uniform();
}

/* A value in [lo, hi], with a 1 in 5 chance of being exactly an end of the range. */
static double with_extremes(double lo, double hi)
{
    const double u = uniform();
    if (u < 0.1) {
        return lo;
    }
    if (u < 0.2) {
        return hi;
    }
    return between(lo, hi);
}

static void random_joint(char *buf, size_t n)
{
    const double gap = with_extremes(0.0, 100.0);
    const double h = with_extremes(-20.0, 20.0);
    if (uniform() < 0.3) {
        snprintf(buf, n,
                 "{\"type\": \"flat\", \"gap_mm\": %.6g, \"height_difference_mm\": %.6g}", gap,
                 h);
        return;
    }
    const double L = fmax(with_extremes(0.05, 5.0), gap / 2000.0 + 0.01);
    snprintf(buf, n,
             "{\"type\": \"dipped\", \"gap_mm\": %.6g, \"height_difference_mm\": %.6g, "
             "\"dip_depth_mm\": %.6g, \"dip_length_m\": %.6g}",
             gap, h, with_extremes(0.0, 30.0), L);
}

static void random_request(char *buf, size_t n)
{
    char joint[256];
    random_joint(joint, sizeof joint);
    snprintf(buf, n,
             "{\"joint\": %s, \"vehicle\": {\"speed_kmh\": %.6g, \"static_load_kn\": %.6g, "
             "\"unsprung_mass_kg\": %.6g, \"wheel_radius_m\": %.6g}, "
             "\"output\": {\"history\": true, \"sample_rate_hz\": 5000}}",
             joint, with_extremes(1.0, 500.0), with_extremes(5.0, 250.0),
             with_extremes(200.0, 3000.0), with_extremes(0.2, 0.8));
}

static double num(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    assert_non_null(v);
    return json_number_value(v);
}

static void check_laws(const json_t *c)
{
    const double peak = num(c, "peak_force_kn"), fmin = num(c, "min_force_kn");
    assert_true(num(c, "peak_force_ratio") >= 1.0 - 1e-6);
    assert_true(fmin >= 0.0 && fmin <= peak);
    const json_t *loss = json_object_get(c, "contact_loss");
    double last_end = -INFINITY;
    for (size_t i = 0; i < json_array_size(loss); i++) {
        const json_t *iv = json_array_get(loss, i);
        const double s = num(iv, "start_s"), e = num(iv, "end_s");
        assert_true(s >= last_end && e >= s);
        last_end = e;
    }
    const json_t *f = json_object_get(json_object_get(c, "history"), "force_kn");
    assert_true(json_array_size(f) > 0);
    for (size_t i = 0; i < json_array_size(f); i++) {
        const double fi = json_number_value(json_array_get(f, i));
        assert_true(isfinite(fi) && fi >= 0.0 && fi <= peak * (1.0 + 1e-6));
    }
}

static void random_requests_end_cleanly(void **state)
{
    (void)state;
    char body[1024];
    int ok = 0, refused = 0, failed = 0;
    for (int k = 0; k < 160; k++) {
        random_request(body, sizeof body);
        ri_api_problem pb;
        memset(&pb, 0, sizeof pb);
        json_t *resp = ri_api_predict(body, strlen(body), &pb);
        if (resp) {
            const json_t *cases = json_object_get(resp, "cases");
            assert_int_equal(json_array_size(cases), 1);
            check_laws(json_array_get(cases, 0));
            json_decref(resp);
            ok++;
        } else {
            /* Refused by validation (422) or failed cleanly (e.g. step budget): a problem. */
            assert_true(pb.status >= 400 && pb.status < 600);
            assert_true(strlen(pb.detail) > 0);
            if (pb.status == 422) {
                refused++;
            } else {
                failed++;
            }
            print_message("request %d: %d %s (%s)\n", k, pb.status, pb.detail, body);
        }
    }
    print_message("%d computed, %d refused, %d failed cleanly\n", ok, refused, failed);
    /* The draw stays inside the documented ranges: most requests must be computed. */
    assert_true(ok >= 150);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_requests_end_cleanly),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
