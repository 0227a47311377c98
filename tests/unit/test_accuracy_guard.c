/* test_accuracy_guard.c — issue 10's accuracy guard: the speed work must not move results.
 *
 * Sources: every request of tests/cases/<name>/request.json that succeeds, and every
 * figure request docs/figures/fig*.json (the ones scripts/reproduce-figures.sh turns into
 * docs/figures/tables.md). Each is run through ri_api_predict and its guarded numbers are
 * collected by JSON pointer:
 *   ratio  every "peak_force_ratio"                     |new - old| <= 1e-5 |old|
 *   level  every number under a key ending in _db/_dba  |new - old| <= 0.01 dB
 *          (an array of levels, a band spectrum, is stored as one array)
 * and compared with tests/accuracy/baseline.json, which this same program wrote from the
 * code before the change (never typed by hand):
 *   build/tests/.../test_accuracy_guard --generate > tests/accuracy/baseline.json
 * The two Fig. 7 peaks are also checked against the values 4.0842882 (80 km/h) and
 * 5.9179234 (160 km/h) within 1e-5 relative. A pointer of the baseline missing from a new
 * response fails the test (a renamed output must regenerate the baseline on purpose). */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "railimpact_api/api.h"
#include "ri_test_util.h"

#define MAX_SOURCES 256
#define RATIO_RTOL 1e-5
#define LEVEL_ATOL_DB 0.01

static int ends_with(const char *s, const char *tail)
{
    const size_t n = strlen(s), m = strlen(tail);
    return n >= m && strcmp(s + n - m, tail) == 0;
}

static int is_level_key(const char *k)
{
    return ends_with(k, "_db") || ends_with(k, "_dba");
}

/* Adds the guarded numbers under v (at pointer ptr) to out (pointer -> number).
 * level: some key above is a level key. */
static void collect(json_t *v, char *ptr, size_t len, int level, json_t *out)
{
    const size_t cap = 512;
    if (json_is_object(v)) {
        const char *k;
        json_t *x;
        json_object_foreach(v, k, x)
        {
            snprintf(ptr + len, cap - len, "/%s", k);
            if (json_is_number(x) && strcmp(k, "peak_force_ratio") == 0) {
                json_object_set_new(out, ptr, json_real(json_number_value(x)));
            } else {
                collect(x, ptr, strlen(ptr), level || is_level_key(k), out);
            }
        }
    } else if (level && json_is_array(v) && json_is_number(json_array_get(v, 0))) {
        json_object_set_new(out, ptr, json_deep_copy(v)); /* a band spectrum */
    } else if (json_is_array(v)) {
        size_t i;
        json_t *x;
        json_array_foreach(v, i, x)
        {
            snprintf(ptr + len, cap - len, "/%zu", i);
            collect(x, ptr, strlen(ptr), level, out);
        }
    } else if (level && json_is_number(v)) {
        json_object_set_new(out, ptr, json_real(json_number_value(v)));
    }
    ptr[len] = '\0';
}

/* The guarded numbers of one request file (new reference), or NULL if the request
 * fails (an invalid-request case: nothing to guard). */
static json_t *guarded(const char *path)
{
    size_t len = 0;
    char *body = ri_test_read_file(path, &len);
    if (!body) {
        fail_msg("cannot read %s", path);
    }
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    json_t *resp = ri_api_predict(body, len, &pb);
    free(body);
    if (!resp) {
        return NULL;
    }
    json_t *out = json_object();
    char ptr[512] = "";
    collect(resp, ptr, 0, 0, out);
    json_decref(resp);
    return out;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Source names "cases/<name>" and "figures/<figNN>" in sorted order; returns the count. */
static size_t list_dir(const char *dir, const char *prefix, int cases, char **names, size_t n)
{
    DIR *d = opendir(dir);
    if (!d) {
        return n;
    }
    struct dirent *de;
    /* readdir is safe on a stream no other thread uses (POSIX; readdir_r is deprecated) */
    while ((de = readdir(d)) && n < MAX_SOURCES) { /* NOLINT(concurrency-mt-unsafe) */
        const char *nm = de->d_name;
        char p[2048];
        if (nm[0] == '.' || (!cases && (strncmp(nm, "fig", 3) || !ends_with(nm, ".json")))) {
            continue;
        }
        snprintf(p, sizeof p, "%s/%.*s", prefix, (int)(strlen(nm) - (cases ? 0 : 5)), nm);
        names[n++] = strdup(p);
    }
    closedir(d);
    return n;
}

static void source_path(const char *name, char *path, size_t cap)
{
    if (strncmp(name, "cases/", 6) == 0) {
        snprintf(path, cap, "%s/cases/%s/request.json", RI_TEST_DATA_DIR, name + 6);
    } else {
        snprintf(path, cap, "%s/../docs/%s.json", RI_TEST_DATA_DIR, name);
    }
}

static size_t list_sources(char **names)
{
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/cases", RI_TEST_DATA_DIR);
    size_t n = list_dir(dir, "cases", 1, names, 0);
    snprintf(dir, sizeof dir, "%s/../docs/figures", RI_TEST_DATA_DIR);
    n = list_dir(dir, "figures", 0, names, n);
    qsort(names, n, sizeof *names, cmp_str);
    return n;
}

static int generate(void)
{
    char *names[MAX_SOURCES];
    const size_t n = list_sources(names);
    json_t *root = json_object(), *src = json_object();
    json_object_set_new(root, "generated_by",
                        json_string("tests/unit/test_accuracy_guard.c --generate"));
    for (size_t i = 0; i < n; i++) {
        char path[2048];
        source_path(names[i], path, sizeof path);
        json_t *g = guarded(path);
        if (g) {
            json_object_set_new(src, names[i], g);
        }
        free(names[i]);
    }
    json_object_set_new(root, "sources", src);
    char *s = json_dumps(root, JSON_INDENT(0) | JSON_REAL_PRECISION(10) | JSON_SORT_KEYS);
    json_decref(root);
    if (!s) {
        return 1;
    }
    fputs(s, stdout);
    fputc('\n', stdout);
    free(s);
    return 0;
}

/* ---------------------------------------------------------------- the test */

static json_t *baseline;

/* Compares one number; returns 1 (and prints it) if it moved beyond its tolerance. */
static int check_number(const char *src, const char *ptr, double old, json_t *now,
                        double *worst_ratio, double *worst_db)
{
    if (!json_is_number(now)) {
        print_error("%s: %s is missing from the new response\n", src, ptr);
        return 1;
    }
    const double x = json_number_value(now);
    if (ends_with(ptr, "/peak_force_ratio")) {
        const double rel = fabs(x - old) / fabs(old);
        *worst_ratio = fmax(*worst_ratio, rel);
        if (!(rel <= RATIO_RTOL)) {
            print_error("%s %s: %.9g, baseline %.9g (relative change %.2e > %g)\n", src, ptr, x,
                        old, rel, RATIO_RTOL);
            return 1;
        }
        return 0;
    }
    const double d = fabs(x - old);
    *worst_db = fmax(*worst_db, d);
    if (!(d <= LEVEL_ATOL_DB)) {
        print_error("%s %s: %.6f dB, baseline %.6f dB (change %.4f dB > %g)\n", src, ptr, x,
                    old, d, LEVEL_ATOL_DB);
        return 1;
    }
    return 0;
}

static void test_source(void **state)
{
    const char *name = *state;
    json_t *want = json_object_get(json_object_get(baseline, "sources"), name);
    if (!want) {
        print_message("  [%s] not in the baseline (an invalid request): skipped\n", name);
        return;
    }
    char path[2048];
    source_path(name, path, sizeof path);
    json_t *got = guarded(path);
    if (!got) {
        fail_msg("%s: the request failed, the baseline has results", name);
    }
    const char *ptr;
    json_t *old;
    double worst_ratio = 0.0, worst_db = 0.0;
    size_t count = 0, bad = 0;
    json_object_foreach(want, ptr, old)
    {
        json_t *now = json_object_get(got, ptr);
        if (!json_is_array(old)) {
            bad += (size_t)check_number(name, ptr, json_number_value(old), now, &worst_ratio,
                                        &worst_db);
            count++;
            continue;
        }
        if (json_array_size(now) != json_array_size(old)) {
            print_error("%s: %s has %zu bands, the baseline %zu\n", name, ptr,
                        json_array_size(now), json_array_size(old));
            bad++;
            continue;
        }
        for (size_t i = 0; i < json_array_size(old); i++) {
            bad += (size_t)check_number(name, ptr, json_number_value(json_array_get(old, i)),
                                        json_array_get(now, i), &worst_ratio, &worst_db);
        }
        count += json_array_size(old);
    }
    print_message("  [%s] %zu numbers: worst peak-ratio change %.2e, worst level change "
                  "%.5f dB\n",
                  name, count, worst_ratio, worst_db);
    json_decref(got);
    assert_int_equal(bad, 0);
}

/* The Fig. 7 peaks (peak/W at 80 and 160 km/h). */
static void test_fig7_peaks(void **state)
{
    (void)state;
    char path[2048];
    source_path("figures/fig07", path, sizeof path);
    json_t *got = guarded(path);
    assert_non_null(got);
    const char *ptr[2] = {"/cases/0/peak_force_ratio", "/cases/1/peak_force_ratio"};
    const double want[2] = {4.0842882, 5.9179234};
    for (int i = 0; i < 2; i++) {
        const double x = json_number_value(json_object_get(got, ptr[i]));
        print_message("  Fig. 7 peak/W %.8f, issue %.7f (relative %.2e)\n", x, want[i],
                      fabs(x - want[i]) / want[i]);
        assert_true(fabs(x - want[i]) <= RATIO_RTOL * want[i]);
    }
    json_decref(got);
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--generate") == 0) {
        return generate();
    }
    char path[1024];
    snprintf(path, sizeof path, "%s/accuracy/baseline.json", RI_TEST_DATA_DIR);
    json_error_t je;
    baseline = json_load_file(path, 0, &je);
    if (!baseline) {
        fprintf(stderr, "test_accuracy_guard: %s: %s (line %d)\n", path, je.text, je.line);
        return 1;
    }
    char *names[MAX_SOURCES];
    const size_t n = list_sources(names);
    struct CMUnitTest *tests = calloc(n + 1, sizeof *tests);
    for (size_t i = 0; i < n; i++) {
        tests[i] = (struct CMUnitTest){names[i], test_source, NULL, NULL, names[i]};
    }
    tests[n] = (struct CMUnitTest){"fig7_peaks", test_fig7_peaks, NULL, NULL, NULL};
    const int rc = _cmocka_run_group_tests("accuracy_guard", tests, n + 1, NULL, NULL);
    for (size_t i = 0; i < n; i++) {
        free(names[i]);
    }
    free(tests);
    json_decref(baseline);
    return rc;
}
