/* http_receiver.h — a small HTTP server for the callback tests (libmicrohttpd, 127.0.0.1,
 * a free port): records every request it gets (path, the X-Railimpact-* headers, body) and
 * answers each with the next status of a script (then 200). */
#ifndef RI_HTTP_RECEIVER_H
#define RI_HTTP_RECEIVER_H

#include <stddef.h>

typedef struct ht_hook {
    char method[16];
    char path[256];
    char ctype[128];
    char job[80];        /* X-Railimpact-Job */
    char attempt[16];    /* X-Railimpact-Attempt */
    char signature[160]; /* X-Railimpact-Signature */
    char *body;          /* NUL-terminated, owned by the copy */
    size_t len;
    double t; /* monotonic time it arrived */
} ht_hook;

typedef struct ht_receiver ht_receiver;

/* Answers request k with statuses[k] for k < n, then 200. A 3xx carries Location:
 * /redirected. NULL on failure. */
ht_receiver *ht_receiver_start(const int *statuses, size_t n);
unsigned ht_receiver_port(const ht_receiver *r);
/* Requests recorded so far. */
size_t ht_receiver_count(ht_receiver *r);
/* Waits until at least n requests arrived (at most timeout_s); returns the count. */
size_t ht_receiver_wait(ht_receiver *r, size_t n, double timeout_s);
/* A copy of request i (body malloc'd: ht_hook_free); 0 if it exists. */
int ht_receiver_get(ht_receiver *r, size_t i, ht_hook *out);
void ht_hook_free(ht_hook *h);
void ht_receiver_stop(ht_receiver **r_);

/* "sha256=" + lower-case hex HMAC-SHA256(key, body) into out (at least 72 bytes). */
void ht_hmac_sha256(const char *key, const char *body, size_t len, char *out);

#endif
