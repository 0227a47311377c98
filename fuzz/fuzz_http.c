/* fuzz_http.c — libFuzzer target for the HTTP layer of railimpactd: the real daemon
 * (rid_http_start + the memory engine and the inventory store, built from server/src) runs
 * in this process on a loopback port; every input is sent as raw bytes on a new connection and
 * what comes back is read until the server closes or stays silent for QUIET_MS. What may come
 * back: nothing (MHD drops what it cannot parse; an incomplete request waits for its deadline)
 * or HTTP/1.x responses. Every HEALTH_EVERY inputs /healthz must answer.
 * The fuzzer sees the coverage of our code (routes, framing checks, deadlines, CSV,
 * statics, problems); libmicrohttpd itself is the system library, not instrumented.
 * Seeds: fuzz/http_corpus/ (one request per endpoint and the framing cases of
 * tests/http/test_http_hardening.c). Leak detection is off for this target: the daemon's
 * own threads allocate concurrently with the fuzzing thread (the HTTP tests check the
 * daemon's leaks under ASan at exit).
 *   clang -fsanitize=fuzzer,address,undefined; see fuzz/CMakeLists.txt, tests/fuzz.cmake. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "config.h"
#include "engine.h"
#include "http.h"
#include "inventories.h"

#define QUIET_MS 100 /* silence after which an answer is taken as complete */

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static rid_config cfg;
static rid_engine *engine;
static rid_inventories *inventories;
static rid_http *http;
static unsigned port;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    /* small limits so that the fuzzer meets them; one worker, short deadlines */
    char *args[] = {"railimpactd",
                    "--listen",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--workers",
                    "1",
                    "--http-threads",
                    "1",
                    "--max-body-bytes",
                    "65536",
                    "--sync-max-cases",
                    "2",
                    "--max-cases",
                    "4",
                    "--job-deadline-s",
                    "2",
                    "--header-timeout-s",
                    "2",
                    "--body-timeout-s",
                    "2",
                    "--connection-timeout-s",
                    "3",
                    "--queue-capacity",
                    "2",
                    "--cors-origin",
                    "http://a.example",
                    NULL};
    signal(SIGPIPE, SIG_IGN);
    if (rid_config_load(&cfg, (int)(sizeof args / sizeof args[0]) - 1, args) != 0) {
        abort();
    }
    rid_engine_config ec = {.queue = cfg.queue,
                            .workers = cfg.workers,
                            .queue_capacity = cfg.queue_capacity,
                            .retain_count = 64,
                            .retain_seconds = 60,
                            .retain_bytes = (size_t)16 << 20,
                            .job_deadline_s = cfg.job_deadline_s};
    char err[256];
    engine = rid_engine_open(&ec, err, sizeof err);
    const rid_inventories_config ic = {
        .runs = 1, .threads = 1, .queue_capacity = 2, .retain_count = 4, .retain_seconds = 60};
    inventories = engine ? rid_inventories_new(&ic, err, sizeof err) : NULL;
    http = inventories
               ? rid_http_start(&cfg, engine, inventories, NULL, &port) /* callbacks refused */
               : NULL;
    if (!http) {
        fprintf(stderr, "fuzz_http: cannot start the daemon: %s\n", engine ? "" : err);
        abort();
    }
    return 0;
}

/* The answer must be empty or start like an HTTP/1.x status line. */
static void check_answer(const char *buf, size_t n)
{
    if (n > 0 && (n < 12 || strncmp(buf, "HTTP/1.", 7) != 0)) {
        abort();
    }
}

static int connect_daemon(void)
{
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0 || connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        abort(); /* the daemon must always accept */
    }
    return fd;
}

/* Reads what arrives until the server closes or stays silent for quiet_ms; returns the
 * byte count (the first sizeof buf - 1 bytes are kept). */
static size_t read_answer(int fd, char *buf, size_t cap, int quiet_ms)
{
    size_t n = 0;
    for (;;) {
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, quiet_ms) <= 0) {
            break;
        }
        char tmp[4096];
        ssize_t k = recv(fd, tmp, sizeof tmp, 0);
        if (k <= 0) {
            break;
        }
        size_t m = (size_t)k < cap - 1 - n ? (size_t)k : cap - 1 - n;
        memcpy(buf + n, tmp, m);
        n += m;
    }
    buf[n] = '\0';
    return n;
}

/* Every HEALTH_EVERY inputs: /healthz must answer within HEALTH_TIMEOUT_MS (a stuck HTTP
 * thread, a leaked connection slot or a dead daemon is a finding). */
#define HEALTH_EVERY 50
#define HEALTH_TIMEOUT_MS 10000

static void check_health(void)
{
    static const char req[] = "GET /healthz HTTP/1.1\r\nHost: f\r\nConnection: close\r\n\r\n";
    int fd = connect_daemon();
    char buf[512];
    if (send(fd, req, sizeof req - 1, MSG_NOSIGNAL) != (ssize_t)(sizeof req - 1) ||
        read_answer(fd, buf, sizeof buf, HEALTH_TIMEOUT_MS) < 12 ||
        strncmp(buf, "HTTP/1.1 200", 12) != 0) {
        fprintf(stderr, "fuzz_http: /healthz did not answer 200 within %d ms\n",
                HEALTH_TIMEOUT_MS);
        abort();
    }
    close(fd);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static unsigned runs;
    int fd = connect_daemon();
    size_t sent = 0;
    while (sent < size) {
        ssize_t k = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
        if (k <= 0) {
            break; /* the server may answer and close before reading everything */
        }
        sent += (size_t)k;
    }
    /* an incomplete request gets no answer until its deadline: stop listening after a
     * short silence and close (a request still computing is then abandoned, which is a
     * path worth fuzzing too) */
    static char buf[1 << 16];
    size_t n = read_answer(fd, buf, sizeof buf, QUIET_MS);
    close(fd);
    check_answer(buf, n);
    if (++runs % HEALTH_EVERY == 0) {
        check_health();
    }
    return 0;
}
