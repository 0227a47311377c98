/* test_http_flood.c — connection exhaustion, on loopback, bounded in count and time:
 * - t_deadlines: a client that keeps sending header bytes (each resets MHD's idle timeout)
 *   is closed at --header-timeout-s, one that trickles its body at --body-timeout-s; a
 *   kept-alive connection idle between requests is not (the idle timeout governs it);
 * - t_flood: with the default limits, 2000 slow connections (partial headers, from 8 loopback
 *   source addresses, 250 each) and 1000 long-poll waiters (4 addresses) open at once,
 *   /healthz must answer within 1 s every time; 300 connections from one more address
 *   meet the per-address limit (256): the surplus is closed at once.
 * Linux routes all of 127.0.0.0/8 to lo, so bind() before connect() gives distinct
 * client addresses without any set-up. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <curl/curl.h>
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "http_harness.h"
#include "http_requests.h"

#define N_SLOW 2000
#define N_WAIT 1000
#define N_ONE_IP 300
#define PER_IP_DEFAULT 256

/* The daemon and the sockets of the running test, released by teardown() whatever
 * happened (a daemon left running would hold ctest's output pipe open). */
static ht_daemon D;
static int fds[N_SLOW + N_WAIT + N_ONE_IP];
static int n_fds;

static int teardown(void **state)
{
    (void)state;
    for (int i = 0; i < n_fds; i++) {
        close(fds[i]);
    }
    n_fds = 0;
    return D.pid > 0 && ht_stop(&D, SIGTERM, 30) != 0 ? -1 : 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* 1 when the server has closed fd (end of stream or reset), 0 while it is open and silent,
 * -1 when data arrived. Does not wait. */
static int peer_state(int fd)
{
    struct pollfd p = {fd, POLLIN, 0};
    if (poll(&p, 1, 0) <= 0) {
        return 0;
    }
    char c;
    ssize_t n = recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
    return n > 0 ? -1 : (n == 0 || errno != EAGAIN) ? 1 : 0;
}

static int send_str(int fd, const char *s)
{
    size_t n = strlen(s);
    return send(fd, s, n, MSG_NOSIGNAL) == (ssize_t)n ? 0 : -1;
}

/* Sends prefix, then one byte every 0.2 s until the server closes the connection (or
 * max_s); returns the seconds from the first byte to the close. */
static double trickle(const ht_daemon *d, const char *prefix, double max_s)
{
    int fd = ht_connect(d, NULL, 2);
    assert_true(fd >= 0);
    double t0 = now_s();
    assert_int_equal(send_str(fd, prefix), 0);
    while (now_s() - t0 < max_s && peer_state(fd) == 0) {
        if (send_str(fd, "x") != 0) {
            break;
        }
        sleep_s(0.2);
    }
    double dt = now_s() - t0;
    close(fd);
    return dt;
}

static void t_deadlines(void **state)
{
    (void)state;
    const char *args[] = {"--header-timeout-s",
                          "1",
                          "--body-timeout-s",
                          "1.5",
                          "--connection-timeout-s",
                          "30",
                          NULL};
    assert_int_equal(ht_start(&D, args), 0);
    double h = trickle(&D, "GET /healthz HTTP/1.1\r\nHost: t\r\nX-Slow: ", 8);
    print_message("  header bytes every 0.2 s: closed after %.2f s (deadline 1 s)\n", h);
    assert_true(h > 0.8 && h < 3);
    double b = trickle(&D,
                       "POST /v1/predictions HTTP/1.1\r\nHost: t\r\nContent-Type: "
                       "application/json\r\nContent-Length: 100000\r\n\r\n{",
                       8);
    print_message("  body bytes every 0.2 s: closed after %.2f s (deadline 1.5 s)\n", b);
    assert_true(b > 1.3 && b < 3.5);

    /* a kept-alive connection, idle longer than the header deadline, still serves */
    int fd = ht_connect(&D, NULL, 5);
    assert_true(fd >= 0);
    const char *req = "GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n";
    char buf[2048];
    assert_int_equal(send_str(fd, req), 0);
    assert_true(recv(fd, buf, sizeof buf, 0) > 0);
    sleep_s(2);
    assert_int_equal(peer_state(fd), 0);
    assert_int_equal(send_str(fd, req), 0);
    ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
    assert_true(n > 12);
    buf[n] = '\0';
    assert_int_equal(strncmp(buf, "HTTP/1.1 200", 12), 0);
    close(fd);
    assert_int_equal(ht_stop(&D, SIGTERM, 30), 0);
}

/* Opens n connections from address ip, each sending msg; fds appended to out[*k]. */
static void open_many(const ht_daemon *d, const char *ip, int n, const char *msg, int *out,
                      int *k, double deadline)
{
    for (int i = 0; i < n; i++) {
        assert_true(now_s() < deadline); /* bounded even if the server stops accepting */
        int fd = ht_connect(d, ip, 5);
        assert_true(fd >= 0);
        if (msg) {
            send_str(fd, msg); /* may fail on a connection the server refused */
        }
        out[(*k)++] = fd;
    }
}

static double healthz_s(const ht_daemon *d, long *status)
{
    char url[96];
    snprintf(url, sizeof url, "%s/healthz", d->base);
    CURL *c = curl_easy_init();
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, 5L);
    curl_easy_setopt(c, CURLOPT_NOBODY, 1L);
    double t0 = now_s();
    curl_easy_perform(c);
    double dt = now_s() - t0;
    *status = 0;
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, status);
    curl_easy_cleanup(c);
    return dt;
}

static int enough_fds(rlim_t want)
{
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0) {
        return 0;
    }
    if (rl.rlim_cur >= want) {
        return 1;
    }
    rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max > want ? want : rl.rlim_max;
    return setrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur >= want;
}

static void t_flood(void **state)
{
    (void)state;
    if (!enough_fds(N_SLOW + N_WAIT + N_ONE_IP + 64)) {
        print_message("  RLIMIT_NOFILE hard limit too low for the flood: not run\n");
        skip();
    }
    /* the default limits; the header deadline is t_deadlines' business, and is lifted here
     * so that opening the flood on a loaded machine cannot outlast it */
    const char *args[] = {"--workers", "1", "--header-timeout-s", "120", NULL};
    assert_int_equal(ht_start(&D, args), 0);
    ht_resp r;
    char *id = ht_submit(&D, HT_SLOW);
    assert_non_null(id);
    char wait[160], del[96];
    snprintf(wait, sizeof wait, "GET /v1/predictions/%s?wait_s=30 HTTP/1.1\r\nHost: t\r\n\r\n",
             id);
    snprintf(del, sizeof del, "/v1/predictions/%s", id);
    free(id);

    int *k = &n_fds;
    char ip[32];
    double t0 = now_s();
    for (int a = 0; a < 8; a++) {
        snprintf(ip, sizeof ip, "127.0.0.%d", 2 + a);
        open_many(&D, ip, N_SLOW / 8, "GET /healthz HTTP/1.1\r\nHost: t\r\nX-Slow: ", fds, k,
                  t0 + 60);
    }
    for (int a = 0; a < 4; a++) {
        snprintf(ip, sizeof ip, "127.0.0.%d", 10 + a);
        open_many(&D, ip, N_WAIT / 4, wait, fds, k, t0 + 60);
    }
    int first_one_ip = *k;
    open_many(&D, "127.0.0.20", N_ONE_IP, "GET /healthz HTTP/1.1\r\nHost: t\r\nX-Slow: ", fds,
              k, t0 + 60);
    print_message("  %d connections opened in %.2f s\n", *k, now_s() - t0);
    sleep_s(1); /* the server accepts them all */

    double worst = 0;
    for (int i = 0; i < 5; i++) {
        long status;
        double dt = healthz_s(&D, &status);
        print_message("  /healthz during the flood: %ld in %.3f s\n", status, dt);
        assert_int_equal(status, 200);
        worst = dt > worst ? dt : worst;
        sleep_s(0.1);
    }
    int slow_open = 0, waiting = 0, answered = 0, one_ip_open = 0;
    for (int i = 0; i < *k; i++) {
        int st = peer_state(fds[i]);
        if (i < N_SLOW) {
            slow_open += st == 0;
        } else if (i < first_one_ip) {
            waiting += st == 0;
            answered += st == -1;
        } else {
            one_ip_open += st == 0;
        }
    }
    print_message("  open: %d/%d slow, %d/%d waiters still waiting (%d answered), %d/%d from "
                  "one address; worst /healthz %.3f s\n",
                  slow_open, N_SLOW, waiting, N_WAIT, answered, one_ip_open, N_ONE_IP, worst);
    assert_true(worst < 1.0);
    assert_int_equal(slow_open, N_SLOW);
    assert_int_equal(waiting + answered, N_WAIT);
    assert_true(one_ip_open <= PER_IP_DEFAULT);
    assert_true(one_ip_open >= PER_IP_DEFAULT - 8); /* the limit, not a failure to connect */
    for (int i = 0; i < *k; i++) {
        close(fds[i]);
    }
    *k = 0;
    ht_request(&D, "DELETE", del, NULL, NULL, 0, 0, &r);
    ht_resp_free(&r);
    assert_int_equal(ht_stop(&D, SIGTERM, 30), 0);
}

int main(void)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    const struct CMUnitTest tests[] = {cmocka_unit_test_teardown(t_deadlines, teardown),
                                       cmocka_unit_test_teardown(t_flood, teardown)};
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    curl_global_cleanup();
    return rc;
}
