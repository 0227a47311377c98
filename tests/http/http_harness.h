/* http_harness.h — black-box helpers for the railimpactd tests: start the real daemon as a
 * child process on port 0 (the port is read from its stdout), talk to it with libcurl on
 * 127.0.0.1 only, stop it with a signal. Every wait is bounded. */
#ifndef RI_HTTP_HARNESS_H
#define RI_HTTP_HARNESS_H

#include <jansson.h>
#include <stddef.h>
#include <sys/types.h>

typedef struct ht_daemon {
    pid_t pid;
    unsigned port;
    char base[64]; /* http://127.0.0.1:PORT */
} ht_daemon;

/* Starts RID_DAEMON_PATH (or $RI_TEST_DAEMON: run the tests against another build) with "--port
 * 0" and the NULL-terminated extra arguments. 0 on success. */
int ht_start(ht_daemon *d, const char *const *args);
/* Sends sig and waits up to timeout_s for the exit; returns the exit status, or -1 if it
 * did not exit (it is then killed) or died from a signal. */
int ht_stop(ht_daemon *d, int sig, double timeout_s);

/* Runs the daemon (--listen 127.0.0.1 --port 0, then args) expecting it to exit by itself
 * within timeout_s; its stdout and stderr go to out (size n, NUL-terminated). Returns the
 * exit status, -1 if it had to be killed. */
int ht_run_exit(const char *const *args, double timeout_s, char *out, size_t n);

enum { HT_CHUNKED = 1, HT_EXPECT = 2, HT_NO_EXPECT = 4 };

typedef struct ht_resp {
    long status; /* 0 if no response arrived */
    char *body;  /* NUL-terminated, owned */
    size_t len;
    char *headers; /* raw header block, owned */
} ht_resp;

/* One request; headers is a NULL-terminated list of "Name: value" (may be NULL); body may
 * be NULL. Returns 0 when a response was received. */
int ht_request(const ht_daemon *d, const char *method, const char *path,
               const char *const *headers, const char *body, size_t len, unsigned flags,
               ht_resp *out);
void ht_resp_free(ht_resp *r);

/* A TCP connection to the daemon from source address from_ip (e.g. "127.0.0.2"; NULL: the
 * kernel's choice), with timeout_s on each read and write; -1 on failure. */
int ht_connect(const ht_daemon *d, const char *from_ip, double timeout_s);
/* Sends the raw bytes req on a new connection, reads until the server closes it (or
 * timeout_s) and splits the answer into out (headers: the raw block). 0 if an HTTP
 * response arrived. */
int ht_raw(const ht_daemon *d, const char *req, size_t n, double timeout_s, ht_resp *out);

/* Value of response header name (case-insensitive) into out; 0 if found. */
int ht_header(const ht_resp *r, const char *name, char *out, size_t n);
/* Parses the body as JSON (new reference or NULL). */
json_t *ht_json(const ht_resp *r);

/* POST path with Content-Type: application/json. */
int ht_post_json(const ht_daemon *d, const char *path, const char *body, ht_resp *out);

/* POST /v1/predictions body: the job id (malloc'd) if the answer was 202, else NULL. */
char *ht_submit(const ht_daemon *d, const char *body);

/* Monotonic clock, s. */
double ht_now(void);

/* The descriptors d holds on files under dir (an unlinked file reads "dir/name (deleted)"):
 * their count, and the first one's link text into first; -1 if /proc/PID/fd is unreadable. */
int ht_open_under(const ht_daemon *d, const char *dir, char *first, size_t n);

/* The entries of dir other than . and .., and the first one's name into first; -1 if dir
 * cannot be read. */
int ht_dir_entries(const char *dir, char *first, size_t n);

/* Reads a whole file (tests/ data); NULL on failure. */
char *ht_read_file(const char *path, size_t *len);

/* Polls GET /v1/predictions/{id}?wait_s=5 until the job is final (at most tries times);
 * returns the final status document (new reference) or NULL. */
json_t *ht_wait_final(const ht_daemon *d, const char *id, int tries);

#endif
