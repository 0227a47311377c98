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

/* Starts RID_DAEMON_PATH with "--port 0" and the NULL-terminated extra arguments.
 * 0 on success. */
int ht_start(ht_daemon *d, const char *const *args);
/* Sends sig and waits up to timeout_s for the exit; returns the exit status, or -1 if it
 * did not exit (it is then killed) or died from a signal. */
int ht_stop(ht_daemon *d, int sig, double timeout_s);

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
/* Value of response header name (case-insensitive) into out; 0 if found. */
int ht_header(const ht_resp *r, const char *name, char *out, size_t n);
/* Parses the body as JSON (new reference or NULL). */
json_t *ht_json(const ht_resp *r);

/* POST path with Content-Type: application/json. */
int ht_post_json(const ht_daemon *d, const char *path, const char *body, ht_resp *out);

/* Reads a whole file (tests/ data); NULL on failure. */
char *ht_read_file(const char *path, size_t *len);

/* Polls GET /v1/predictions/{id}?wait_s=5 until the job is final (at most tries times);
 * returns the final status document (new reference) or NULL. */
json_t *ht_wait_final(const ht_daemon *d, const char *id, int tries);

#endif
