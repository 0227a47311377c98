/* heads.c — see heads.h. Design: RID_HEADS_N entries, entry = FNV-1a hash of the body modulo
 * RID_HEADS_N; each holds a copy of its body (the key, compared whole on a hit) and of the
 * head. One mutex; a lookup holds it for a hash comparison, a memcmp of the body and a
 * copy of the head (~1-2 kB). */
#include "heads.h"

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define RID_HEADS_N 16

typedef struct entry {
    uint64_t hash;
    char *body, *head; /* owned; NULL: empty */
    size_t body_len, head_len;
} entry;

struct rid_heads {
    pthread_mutex_t mu;
    entry e[RID_HEADS_N];
};

static uint64_t fnv1a(const char *s, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; i++) {
        h = (h ^ (unsigned char)s[i]) * 1099511628211ull;
    }
    return h;
}

static char *copy(const char *s, size_t n)
{
    char *p = malloc(n + 1);
    if (p) {
        memcpy(p, s, n);
        p[n] = '\0';
    }
    return p;
}

rid_heads *rid_heads_new(void)
{
    rid_heads *h = calloc(1, sizeof *h);
    if (h && pthread_mutex_init(&h->mu, NULL) != 0) {
        free(h);
        h = NULL;
    }
    return h;
}

void rid_heads_free(rid_heads **ph)
{
    rid_heads *h = *ph;
    if (!h) {
        return;
    }
    for (size_t i = 0; i < RID_HEADS_N; i++) {
        free(h->e[i].body);
        free(h->e[i].head);
    }
    pthread_mutex_destroy(&h->mu);
    free(h);
    *ph = NULL;
}

char *rid_heads_get(rid_heads *h, const char *body, size_t len, size_t *head_len)
{
    if (!h || len > RID_HEADS_MAX_BODY) {
        return NULL;
    }
    uint64_t hash = fnv1a(body, len);
    entry *e = &h->e[hash % RID_HEADS_N];
    char *out = NULL;
    pthread_mutex_lock(&h->mu);
    if (e->head && e->hash == hash && e->body_len == len && memcmp(e->body, body, len) == 0) {
        out = copy(e->head, e->head_len);
        *head_len = e->head_len;
    }
    pthread_mutex_unlock(&h->mu);
    return out;
}

void rid_heads_put(rid_heads *h, const char *body, size_t len, const char *head,
                   size_t head_len)
{
    if (!h || len > RID_HEADS_MAX_BODY) {
        return;
    }
    uint64_t hash = fnv1a(body, len);
    char *b = copy(body, len), *hd = copy(head, head_len);
    if (!b || !hd) {
        free(b);
        free(hd);
        return;
    }
    entry *e = &h->e[hash % RID_HEADS_N];
    pthread_mutex_lock(&h->mu);
    char *old_b = e->body, *old_h = e->head;
    *e = (entry){hash, b, hd, len, head_len};
    pthread_mutex_unlock(&h->mu);
    free(old_b);
    free(old_h);
}
