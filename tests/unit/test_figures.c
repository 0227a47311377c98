/* test_figures — every request file of docs/figures/ (one per figure of Wu & Thompson
 * 2003 that the API computes, run by scripts/reproduce-figures.sh and quoted in
 * docs/model.md) must stay a valid v1 request: each *.json is read and validated with
 * ri_api_parse, and must expand into at least one case. The test fails if a file is
 * unreadable or invalid (the problem detail and JSON pointer are printed), or if the
 * directory holds no request at all. Nothing is computed: parsing is the contract. */
#include <dirent.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "railimpact_api/api.h"

#define FIG_DIR RI_TEST_DATA_DIR "/../docs/figures"

/* Reads a whole file into a malloc'd buffer (caller frees); NULL on failure. */
static char *read_all(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        return NULL;
    }
    char *buf = NULL;
    size_t cap = 0, n = 0;
    for (;;) {
        if (n == cap) {
            cap = cap ? 2 * cap : 4096;
            char *nb = realloc(buf, cap);
            if (!nb) {
                free(buf);
                fclose(fp);
                return NULL;
            }
            buf = nb;
        }
        const size_t got = fread(buf + n, 1, cap - n, fp);
        n += got;
        if (got == 0) {
            break;
        }
    }
    const int bad = ferror(fp);
    fclose(fp);
    if (bad) {
        free(buf);
        return NULL;
    }
    *len = n;
    return buf;
}

static int is_request(const char *name)
{
    const size_t n = strlen(name);
    return n > 5 && name[0] != '.' && strcmp(name + n - 5, ".json") == 0;
}

/* Parses one file; returns its case count, 0 if it failed (after printing why). */
static size_t parse_file(const char *path)
{
    size_t len = 0;
    char *body = read_all(path, &len);
    if (!body) {
        print_error("%s: cannot read\n", path);
        return 0;
    }
    ri_request *rq = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    size_t cases = 0;
    if (ri_api_parse(body, len, &rq, &pb) != 0) {
        print_error("%s: %d %s: %s (field \"%s\", line %d)\n", path, pb.status, pb.title,
                    pb.detail, pb.pointer, pb.line);
    } else {
        cases = ri_request_case_count(rq);
        if (cases == 0) {
            print_error("%s: no case\n", path);
        }
    }
    ri_request_free(&rq);
    free(body);
    return cases;
}

static void every_figure_request_parses(void **state)
{
    (void)state;
    DIR *dir = opendir(FIG_DIR);
    if (!dir) {
        fail_msg("cannot open %s", FIG_DIR);
        return;
    }
    int files = 0, bad = 0;
    const struct dirent *e;
    /* readdir is safe on a stream no other thread uses (POSIX; readdir_r is deprecated) */
    while ((e = readdir(dir)) != NULL) { /* NOLINT(concurrency-mt-unsafe) */
        if (!is_request(e->d_name)) {
            continue;
        }
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", FIG_DIR, e->d_name);
        files++;
        if (parse_file(path) == 0) {
            bad++;
        }
    }
    closedir(dir);
    print_message("%d request files in %s, %d invalid\n", files, FIG_DIR, bad);
    assert_true(files > 0);
    assert_int_equal(bad, 0);
}

/* The check itself must be able to fail: an invalid request (the Fig. 7 joint with a
 * speed out of range) is refused. */
static void invalid_request_is_refused(void **state)
{
    (void)state;
    static const char body[] =
        "{\"joint\": {\"type\": \"dipped\", \"gap_mm\": 7, \"height_difference_mm\": 1, "
        "\"dip_depth_mm\": 10, \"dip_length_m\": 0.5}, \"vehicle\": {\"speed_kmh\": 600}}";
    ri_request *rq = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    assert_int_not_equal(ri_api_parse(body, sizeof body - 1, &rq, &pb), 0);
    assert_null(rq);
    assert_int_equal(pb.status, 422);
    assert_string_equal(pb.pointer, "/vehicle/speed_kmh");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_figure_request_parses),
        cmocka_unit_test(invalid_request_is_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
