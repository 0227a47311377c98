/* callback.h — completion callbacks of railimpactd: when a job that named a callback URL
 * ends, its status document is POSTed there, signed, from one delivery thread, retried with
 * backoff for a bounded time; every attempt is shown in the job's status (callback.c). */
#ifndef RID_CALLBACK_H
#define RID_CALLBACK_H

#include <jansson.h>
#include <pthread.h>
#include <stddef.h>

#include "engine.h"
#include "railimpact_api/api.h"

typedef struct rid_callbacks rid_callbacks;

typedef struct rid_callbacks_config {
    const char *const *allow; /* URL prefixes a callback may go to (borrowed); none = refused */
    size_t n_allow;
    const char *secret; /* HMAC-SHA256 key (borrowed, copied); required when n_allow > 0 */
    double timeout_s;   /* one attempt, connection included */
    double max_s;       /* no attempt starts later than this after the job ended */
    double backoff_s;   /* the first retry's delay; each next one doubles (at most 300 s) */
} rid_callbacks_config;

/* Starts the delivery thread. NULL with a message in err on failure (an allow-list without
 * a secret, no thread, libcurl unusable). */
rid_callbacks *rid_callbacks_new(const rid_callbacks_config *cfg, char *err, size_t err_cap);
/* Shutdown: deliveries queued or waiting for a retry get one last attempt now; whatever is
 * not delivered within grace_s is abandoned (state "failed", its sink told so). Joins the
 * thread; later rid_callbacks_deliver calls are refused. Idempotent. */
void rid_callbacks_stop(rid_callbacks *cbs, double grace_s);
/* Stops (grace 0) if not yet stopped and frees. */
void rid_callbacks_free(rid_callbacks **cbs);

/* The shape of a submission's "callback" member (borrowed), needing no server: an object
 * whose only member is "url", a string. 0 with *url (borrowed from member), or -1 with a 422
 * in pb naming /callback, the unknown member (/callback/<name>) or /callback/url. */
int rid_callback_member_url(const json_t *member, const char **url, ri_api_problem *pb);
/* Validates the "callback" member of a submission (borrowed): an object {"url": string}
 * whose URL is http(s) and under an allowed prefix. 0 and *state = the member as a job's
 * status shows it before the job ends ({"url","state":"pending","attempts":[]}, malloc'd);
 * -1 with a 422 in pb naming /callback or /callback/url. */
int rid_callback_member(const rid_callbacks *cbs, const json_t *member, char **state,
                        ri_api_problem *pb);
/* Same for a bare URL (e.g. a multipart form field); pointer names it in pb. */
int rid_callback_url(const rid_callbacks *cbs, const char *url, const char *pointer,
                     char **state, ri_api_problem *pb);

/* Receives the callback member's JSON (borrowed bytes, len) each time it changes: the
 * delivery began, an attempt ended, it was delivered or given up. Called from the delivery
 * thread (or the caller's, when the delivery is refused). */
typedef void (*rid_callback_sink)(void *ctx, const char *state, size_t len);

/* For sinks: replaces *slot (malloc'd or NULL) with a NUL-terminated copy of the len bytes
 * of state, under mu; the old string is freed. Out of memory: *slot is left as it was. */
void rid_callback_store(pthread_mutex_t *mu, char **slot, const char *state, size_t len);

/* Queues the delivery of body (malloc'd, stolen even on refusal; len bytes) to the URL of
 * state (the string rid_callback_member gave) for job id. Returns at once: 0 queued, -1
 * refused (queue full, stopped, unusable state): the sink has then been told "failed".
 * release(ctx), if not NULL, is called once when the sink will never be called again. */
int rid_callbacks_deliver(rid_callbacks *cbs, const char *state, const char *id, char *body,
                          size_t len, rid_callback_sink sink, void *ctx,
                          void (*release)(void *ctx));

/* The same for a delivery another process began (state: the member as it stored it, with
 * its attempts): the attempts continue from those, the first one now, and none starts
 * later than --callback-max-s after the job's end, ended_ago_s ago. */
int rid_callbacks_resume(rid_callbacks *cbs, const char *state, const char *id, char *body,
                         size_t len, double ended_ago_s, rid_callback_sink sink, void *ctx,
                         void (*release)(void *ctx));

/* rid_engine_config.on_final: j (borrowed) has ended as v says (v->callback set, no
 * result); queues the POST of its status document, attempts recorded with
 * rid_engine_set_callback. Any thread; never waits on the network. */
void rid_callbacks_job_final(void *cbs, rid_job *j, const rid_job_view *v);

#endif
