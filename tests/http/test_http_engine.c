/* test_http_engine.c — the job engine behind its interface (server/src/engine.h): the
 * engine is chosen at start by --queue / RAILIMPACTD_QUEUE, an unknown or unavailable
 * engine is refused with a message naming the flag and a non-zero exit, and the default
 * ("memory") serves the job API. Each test runs its own daemon on a loopback port. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <curl/curl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "http_harness.h"
#include "http_requests.h"

/* Runs the daemon with one --queue value (or the environment variable when env != 0) on
 * port 0; returns its exit status and its stderr in out. It must exit by itself within
 * 20 s (else it is killed and -1 returned). */
extern char **environ;

static int run_refused(const char *queue, int env, char *out, size_t n)
{
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        dup2(fds[1], STDERR_FILENO);
        close(fds[0]);
        close(fds[1]);
        const char *argv[] = {RID_DAEMON_PATH,        "--listen", "127.0.0.1", "--port", "0",
                              env ? NULL : "--queue", queue,      NULL};
        char var[300];
        snprintf(var, sizeof var, "RAILIMPACTD_QUEUE=%s", queue);
        char *const envp[] = {var, NULL};
        execve(argv[0], (char *const *)argv, env ? envp : environ);
        _exit(127);
    }
    close(fds[1]);
    size_t k = 0;
    for (int i = 0; i < 200 && k + 1 < n; i++) { /* 20 s at most */
        struct pollfd p = {fds[0], POLLIN, 0};
        if (poll(&p, 1, 100) > 0) {
            ssize_t got = read(fds[0], out + k, n - 1 - k);
            if (got <= 0) {
                break;
            }
            k += (size_t)got;
        }
    }
    out[k] = '\0';
    close(fds[0]);
    int st = 0;
    for (int i = 0; i < 200; i++) {
        if (waitpid(pid, &st, WNOHANG) == pid) {
            return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
        }
        const struct timespec ts = {0, 100L * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    return -1;
}

static void t_queue_refused(void **state)
{
    (void)state;
    char err[1024];
    int rc = run_refused("bogus://x", 0, err, sizeof err);
    assert_true(rc > 0); /* refused: exited by itself, non-zero */
    assert_non_null(strstr(err, "--queue bogus://x: unknown engine"));
    rc = run_refused("nonsense", 1, err, sizeof err);
    assert_true(rc > 0);
    assert_non_null(strstr(err, "unknown engine"));
    /* A malformed redis:// is refused: by the Redis engine (port out of range), or, in a
     * build without hiredis, because the engine is not there; never silently ignored. */
    rc = run_refused("redis://127.0.0.1:99999/0", 0, err, sizeof err);
    assert_true(rc > 0);
    assert_true(
        strstr(err, "Redis engine is not part of this build") ||
        strstr(err, "--queue redis://127.0.0.1:99999/0: expected redis://HOST:PORT[/DB]"));
}

/* "memory", spelled out, is the default engine: a job runs to the same bytes. */
static void t_queue_memory(void **state)
{
    (void)state;
    ht_daemon d, e;
    const char *a_def[] = {"--workers", "1", NULL};
    const char *a_mem[] = {"--workers", "1", "--queue", "memory", NULL};
    assert_int_equal(ht_start(&d, a_def), 0);
    assert_int_equal(ht_start(&e, a_mem), 0);
    ht_resp r1, r2;
    assert_int_equal(ht_post_json(&d, "/v1/predict", HT_FIG7, &r1), 0);
    assert_int_equal(ht_post_json(&e, "/v1/predict", HT_FIG7, &r2), 0);
    assert_int_equal(r1.status, 200);
    assert_int_equal(r2.status, 200);
    assert_string_equal(r1.body, r2.body);
    ht_resp_free(&r1);
    ht_resp_free(&r2);
    assert_int_equal(ht_request(&e, "GET", "/readyz", NULL, NULL, 0, 0, &r1), 0);
    assert_int_equal(r1.status, 200);
    ht_resp_free(&r1);
    assert_int_equal(ht_stop(&d, SIGTERM, 60), 0);
    assert_int_equal(ht_stop(&e, SIGTERM, 60), 0);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_queue_refused),
        cmocka_unit_test(t_queue_memory),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    curl_global_cleanup();
    return rc;
}
