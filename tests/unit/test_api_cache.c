/* test_api_cache.c — the API layer's caches (api/src/cache.c, issue 10): a repeated
 * geometry, radiation configuration or custom track is built once (counted by
 * ri_api_cache_stats), requests share the object, an object evicted while a request holds
 * it stays valid (ASan would report a use after free), and concurrent parses keep the
 * counters consistent. */
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "../../api/src/api_internal.h"
#include "railimpact_api/api.h"

#define JOINT_FMT                                                                              \
    "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": %g, "         \
    "\"dip_depth_mm\": 10, \"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 80}%s}"
#define CUSTOM_TRACK ", \"track\": {\"pad\": {\"stiffness_n_per_m2\": 4.1e8}}"
#define RADIATION ", \"radiation\": {}"

static ri_api_cache_stat stat_of(const char *name)
{
    ri_api_cache_stat st[8];
    const size_t n = ri_api_cache_stats(st, 8);
    for (size_t i = 0; i < n; i++) {
        if (strcmp(st[i].name, name) == 0) {
            return st[i];
        }
    }
    fail_msg("no cache %s", name);
    return st[0];
}

static ri_request *parse(double h_mm, const char *extra)
{
    char body[1024];
    snprintf(body, sizeof body, JOINT_FMT, h_mm, extra);
    ri_request *rq = NULL;
    ri_api_problem pb;
    if (ri_api_parse(body, strlen(body), &rq, &pb) != 0) {
        fail_msg("parse: %s (%s)", pb.detail, pb.pointer);
    }
    return rq;
}

/* The same geometry twice: one build, one hit, the same trajectory object. */
static void trajectory_shared(void **state)
{
    (void)state;
    const ri_api_cache_stat s0 = stat_of("trajectory");
    ri_request *a = parse(1.25, "");
    const ri_api_cache_stat s1 = stat_of("trajectory");
    ri_request *b = parse(1.25, "");
    const ri_api_cache_stat s2 = stat_of("trajectory");
    assert_int_equal(s1.misses, s0.misses + 1);
    assert_int_equal(s2.misses, s1.misses);
    assert_int_equal(s2.hits, s1.hits + 1);
    assert_ptr_equal(a->geoms[0].traj, b->geoms[0].traj);
    ri_request_free(&a);
    ri_request_free(&b);
}

/* A custom track repeated: fitted once (the fit takes ~2 ms), the same coefficients. */
static void custom_track_no_refit(void **state)
{
    (void)state;
    const ri_api_cache_stat s0 = stat_of("track_fit");
    ri_request *a = parse(1.0, CUSTOM_TRACK);
    ri_request *b = parse(1.0, CUSTOM_TRACK);
    const ri_api_cache_stat s1 = stat_of("track_fit");
    assert_int_equal(s1.misses, s0.misses + 1);
    assert_int_equal(s1.hits, s0.hits + 1);
    assert_memory_equal(&a->fit, &b->fit, sizeof a->fit);
    assert_memory_equal(&a->fit_report, &b->fit_report, sizeof a->fit_report);
    ri_request_free(&a);
    ri_request_free(&b);
}

/* The radiation model per configuration: the second request hits. */
static void radiation_shared(void **state)
{
    (void)state;
    ri_request *a = parse(1.0, RADIATION);
    const ri_api_cache_stat s0 = stat_of("radiation");
    ri_request *b = parse(1.0, RADIATION);
    const ri_api_cache_stat s1 = stat_of("radiation");
    assert_int_equal(s1.hits, s0.hits + 1);
    assert_int_equal(s1.misses, s0.misses);
    assert_ptr_equal(a->rad[0], b->rad[0]);
    ri_request_free(&a);
    ri_request_free(&b);
}

/* More distinct geometries than the cache holds, while the first request keeps its
 * trajectory: the cache stays bounded and the evicted trajectory still computes. */
static void eviction_keeps_references(void **state)
{
    (void)state;
    ri_request *first = parse(0.5, ",\"output\": {\"history\": false}");
    const ri_api_cache_stat s0 = stat_of("trajectory");
    for (size_t k = 0; k <= s0.capacity; k++) {
        ri_request *rq = parse(0.6 + 0.01 * (double)k, "");
        ri_request_free(&rq);
    }
    const ri_api_cache_stat s1 = stat_of("trajectory");
    assert_true(s1.entries <= s1.capacity);
    ri_api_worker *wk = ri_api_worker_new();
    json_t *c = NULL;
    ri_api_problem pb;
    assert_int_equal(ri_api_run_case(first, 0, wk, NULL, NULL, &c, &pb), 0);
    assert_true(json_number_value(json_object_get(c, "peak_force_ratio")) > 1.0);
    json_decref(c);
    ri_api_worker_free(&wk);
    ri_request_free(&first);
}

static void *parse_many(void *arg)
{
    (void)arg;
    for (int k = 0; k < 40; k++) {
        ri_request *rq = parse(1.0 + 0.1 * (double)(k % 4), "");
        ri_request_free(&rq);
    }
    return NULL;
}

/* Four threads parsing four geometries: every lookup is counted once. */
static void concurrent_lookups(void **state)
{
    (void)state;
    const ri_api_cache_stat s0 = stat_of("trajectory");
    pthread_t th[4];
    for (int i = 0; i < 4; i++) {
        assert_int_equal(pthread_create(&th[i], NULL, parse_many, NULL), 0);
    }
    for (int i = 0; i < 4; i++) {
        pthread_join(th[i], NULL);
    }
    const ri_api_cache_stat s1 = stat_of("trajectory");
    assert_int_equal((s1.hits + s1.misses) - (s0.hits + s0.misses), 160);
    assert_true(s1.misses - s0.misses <= 16); /* at most each thread builds each once */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(trajectory_shared),  cmocka_unit_test(custom_track_no_refit),
        cmocka_unit_test(radiation_shared),   cmocka_unit_test(eviction_keeps_references),
        cmocka_unit_test(concurrent_lookups),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
