/* http_receiver.c — the callback receiver of the tests (http_receiver.h): an MHD daemon on
 * 127.0.0.1 port 0 with its own polling thread; each request's body is gathered in its
 * connection context and recorded under a mutex when complete. */
#include "http_receiver.h"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_HOOKS 64
#define MAX_BODY (1 << 20)

struct ht_receiver {
    struct MHD_Daemon *d;
    unsigned port;
    int statuses[16];
    size_t n_statuses;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    ht_hook hooks[MAX_HOOKS];
    size_t n;
};

typedef struct upload {
    char *data;
    size_t len;
    int too_big;
} upload;

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void copy_header(struct MHD_Connection *c, const char *name, char *out, size_t n)
{
    const char *v = MHD_lookup_connection_value(c, MHD_HEADER_KIND, name);
    snprintf(out, n, "%s", v ? v : "");
}

/* Records the finished request; returns the status to answer. */
static int record(ht_receiver *r, struct MHD_Connection *c, const char *method, const char *url,
                  upload *u)
{
    pthread_mutex_lock(&r->mu);
    size_t k = r->n;
    int status = k < r->n_statuses ? r->statuses[k] : 200;
    if (k < MAX_HOOKS) {
        ht_hook *h = &r->hooks[k];
        snprintf(h->method, sizeof h->method, "%s", method);
        snprintf(h->path, sizeof h->path, "%s", url);
        copy_header(c, "Content-Type", h->ctype, sizeof h->ctype);
        copy_header(c, "X-Railimpact-Job", h->job, sizeof h->job);
        copy_header(c, "X-Railimpact-Attempt", h->attempt, sizeof h->attempt);
        copy_header(c, "X-Railimpact-Signature", h->signature, sizeof h->signature);
        h->body = u->data ? u->data : calloc(1, 1);
        h->len = u->len;
        h->t = mono();
        u->data = NULL;
        r->n++;
        pthread_cond_broadcast(&r->cv);
    }
    pthread_mutex_unlock(&r->mu);
    return status;
}

static enum MHD_Result handler(void *cls, struct MHD_Connection *c, const char *url,
                               const char *method, const char *version, const char *data,
                               size_t *size, void **con_cls)
{
    ht_receiver *r = cls;
    (void)version;
    upload *u = *con_cls;
    if (!u) {
        *con_cls = calloc(1, sizeof(upload));
        return *con_cls ? MHD_YES : MHD_NO;
    }
    if (*size > 0) {
        char *grown = u->len + *size <= MAX_BODY ? realloc(u->data, u->len + *size + 1) : NULL;
        if (grown) {
            memcpy(grown + u->len, data, *size);
            u->len += *size;
            grown[u->len] = '\0';
            u->data = grown;
        } else {
            u->too_big = 1;
        }
        *size = 0;
        return MHD_YES;
    }
    int status = record(r, c, method, url, u);
    static const char ok[] = "ok";
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(sizeof ok - 1, (void *)ok, MHD_RESPMEM_PERSISTENT);
    if (status >= 300 && status < 400) {
        MHD_add_response_header(resp, "Location", "/redirected");
    }
    enum MHD_Result ret = MHD_queue_response(c, (unsigned)status, resp);
    MHD_destroy_response(resp);
    return ret;
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls,
                      enum MHD_RequestTerminationCode toe)
{
    (void)cls;
    (void)c;
    (void)toe;
    upload *u = *con_cls;
    if (u) {
        free(u->data);
        free(u);
    }
    *con_cls = NULL;
}

ht_receiver *ht_receiver_start(const int *statuses, size_t n)
{
    ht_receiver *r = calloc(1, sizeof *r);
    if (!r || n > 16) {
        free(r);
        return NULL;
    }
    if (n > 0) {
        memcpy(r->statuses, statuses, n * sizeof *statuses);
    }
    r->n_statuses = n;
    pthread_mutex_init(&r->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&r->cv, &ca);
    pthread_condattr_destroy(&ca);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = 0};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    r->d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG, 0, NULL, NULL,
                            handler, r, MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&a,
                            MHD_OPTION_NOTIFY_COMPLETED, completed, r, MHD_OPTION_END);
    const union MHD_DaemonInfo *di =
        r->d ? MHD_get_daemon_info(r->d, MHD_DAEMON_INFO_BIND_PORT) : NULL;
    if (!di || di->port == 0) {
        ht_receiver_stop(&r);
        return NULL;
    }
    r->port = di->port;
    return r;
}

unsigned ht_receiver_port(const ht_receiver *r)
{
    return r->port;
}

size_t ht_receiver_count(ht_receiver *r)
{
    pthread_mutex_lock(&r->mu);
    size_t n = r->n;
    pthread_mutex_unlock(&r->mu);
    return n;
}

size_t ht_receiver_wait(ht_receiver *r, size_t n, double timeout_s)
{
    double end = mono() + timeout_s;
    pthread_mutex_lock(&r->mu);
    while (r->n < n && mono() < end) {
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        ts.tv_nsec += 50L * 1000 * 1000;
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&r->cv, &r->mu, &ts);
    }
    size_t got = r->n;
    pthread_mutex_unlock(&r->mu);
    return got;
}

int ht_receiver_get(ht_receiver *r, size_t i, ht_hook *out)
{
    int rc = -1;
    pthread_mutex_lock(&r->mu);
    if (i < r->n) {
        *out = r->hooks[i];
        out->body = malloc(out->len + 1);
        if (out->body) {
            memcpy(out->body, r->hooks[i].body, out->len + 1);
            rc = 0;
        }
    }
    pthread_mutex_unlock(&r->mu);
    return rc;
}

void ht_hook_free(ht_hook *h)
{
    free(h->body);
    h->body = NULL;
}

void ht_receiver_stop(ht_receiver **r_)
{
    ht_receiver *r = *r_;
    if (!r) {
        return;
    }
    if (r->d) {
        MHD_stop_daemon(r->d);
    }
    for (size_t i = 0; i < r->n; i++) {
        free(r->hooks[i].body);
    }
    pthread_mutex_destroy(&r->mu);
    pthread_cond_destroy(&r->cv);
    free(r);
    *r_ = NULL;
}

void ht_hmac_sha256(const char *key, const char *body, size_t len, char *out)
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    HMAC(EVP_sha256(), key, (int)strlen(key), (const unsigned char *)body, len, md, &n);
    size_t k = (size_t)sprintf(out, "sha256=");
    for (unsigned i = 0; i < n; i++) {
        k += (size_t)sprintf(out + k, "%02x", md[i]);
    }
}
