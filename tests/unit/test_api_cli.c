/* test_api_cli.c — the CLI prints exactly what the library (and so the server) produces:
 * for each request of tests/cases used here, `railimpact predict FILE` exits with
 * ri_api_exit_code(), its stdout parses as JSON and equals ri_api_dumps(ri_api_predict())
 * plus a newline, and on failure stdout is empty and stderr holds the same problem. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "railimpact_api/api.h"

#ifndef RI_CLI_PATH
#define RI_CLI_PATH RI_BINARY_DIR "/api/railimpact"
#endif

static char *slurp(FILE *f, size_t *len)
{
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    for (size_t k; buf && (k = fread(buf + n, 1, cap - n - 1, f)) > 0;) {
        n += k;
        if (n + 1 == cap) {
            char *nb = realloc(buf, cap *= 2);
            if (!nb) {
                free(buf);
                return NULL;
            }
            buf = nb;
        }
    }
    if (buf) {
        buf[n] = '\0';
        *len = n;
    }
    return buf;
}

static char *read_path(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *s = f ? slurp(f, len) : NULL;
    if (f) {
        fclose(f);
    }
    return s;
}

static void check_case(const char *name)
{
    char req[1024], errpath[] = "/tmp/test_api_cli.XXXXXX", cmd[3072];
    size_t len = 0, out_len = 0, err_len = 0;
    snprintf(req, sizeof req, "%s/cases/%s/request.json", RI_TEST_DATA_DIR, name);
    const int fd = mkstemp(errpath);
    assert_true(fd >= 0);
    close(fd);
    snprintf(cmd, sizeof cmd, "'%s' predict '%s' 2>'%s'", RI_CLI_PATH, req, errpath);
    /* The test runs the installed-style CLI through the shell on purpose (redirection of
     * stderr); the command is built from the build's own paths, quoted. */
    FILE *p = popen(cmd, "r"); /* NOLINT(cert-env33-c) */
    assert_non_null(p);
    char *out = slurp(p, &out_len);
    const int status = pclose(p);
    char *err = read_path(errpath, &err_len);
    unlink(errpath);
    assert_non_null(out);
    assert_non_null(err);
    assert_true(WIFEXITED(status));

    char *body = read_path(req, &len);
    assert_non_null(body);
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    json_t *resp = ri_api_predict(body, len, &pb);
    print_message("[%s] CLI exit %d, stdout %zu bytes, stderr %zu bytes\n", name,
                  WEXITSTATUS(status), out_len, err_len);
    if (resp) {
        assert_int_equal(WEXITSTATUS(status), 0);
        char *lib = ri_api_dumps(resp);
        assert_non_null(lib);
        json_error_t je;
        json_t *parsed = json_loadb(out, out_len, JSON_REJECT_DUPLICATES, &je);
        assert_non_null(parsed); /* stdout parses */
        json_t *relib = json_loads(lib, 0, NULL);
        assert_true(json_equal(parsed, relib)); /* same document (dumped at 10 digits) */
        assert_true(json_is_array(json_object_get(parsed, "cases")));
        json_decref(relib);
        assert_int_equal(out_len, strlen(lib) + 1); /* byte for byte, plus the newline */
        assert_memory_equal(out, lib, strlen(lib));
        assert_int_equal(out[out_len - 1], '\n');
        assert_int_equal(err_len, 0);
        json_decref(parsed);
        free(lib);
    } else {
        assert_int_equal(WEXITSTATUS(status), ri_api_exit_code(&pb));
        assert_int_equal(out_len, 0);
        json_t *lib = ri_api_problem_json(&pb);
        json_t *cli = json_loadb(err, err_len, 0, NULL);
        assert_non_null(cli);
        assert_true(json_equal(cli, lib));
        json_decref(cli);
        json_decref(lib);
    }
    json_decref(resp);
    free(body);
    free(out);
    free(err);
}

static void test_cli_success_matches_library(void **state)
{
    (void)state;
    check_case("fig7_80kmh");
    check_case("flat_step_up");
    check_case("acoustic_physics_model");
}

static void test_cli_errors_match_library(void **state)
{
    (void)state;
    check_case("invalid_missing_speed");
    check_case("invalid_nan_literal");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cli_success_matches_library),
        cmocka_unit_test(test_cli_errors_match_library),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
