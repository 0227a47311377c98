/* inventory_cache.c — the results of distinct cases, shared by the inventory's workers.
 *
 * Design: a hash table of at most `capacity` entries keyed by the canonical text of the
 * resolved case (class + joint), behind one mutex (a lookup costs microseconds, a case
 * milliseconds). A key being computed is an entry in state PENDING: a second worker
 * asking for it waits on the condition variable instead of computing it again, so the hit
 * count does not depend on the scheduling. When the table is full the oldest READY entry
 * (insertion order, a ring of entry indices) is evicted; pending entries are never evicted.
 * An abandoned key (its computation failed) is removed and wakes the waiters, one of which
 * then computes it. */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "inventory_internal.h"

#define NONE ((size_t)-1)

typedef enum state { FREE = 0, PENDING, READY } state;

typedef struct entry {
    char *key; /* owned */
    size_t hash;
    size_t next; /* in the bucket's chain */
    state st;
    ri_inv_caseval v;
} entry;

struct ri_inv_cache {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    entry *e;
    size_t cap, used;
    size_t *bucket; /* heads, n_bucket = power of two >= 2 cap */
    size_t n_bucket;
    size_t *ring; /* entry indices in insertion order */
    size_t ring_head, ring_n;
    size_t *free_list;
    size_t n_free;
    size_t hits, misses;
};

static size_t key_hash(const char *s)
{
    size_t h = 1469598103934665603ULL;
    for (; *s; s++) {
        h = (h ^ (unsigned char)*s) * 1099511628211ULL;
    }
    return h;
}

ri_inv_cache *ri_inv_cache_new(size_t capacity)
{
    ri_inv_cache *c = calloc(1, sizeof *c);
    if (!c) {
        return NULL;
    }
    c->cap = capacity ? capacity : 1;
    c->n_bucket = 16;
    while (c->n_bucket < 2 * c->cap) {
        c->n_bucket *= 2;
    }
    c->e = calloc(c->cap, sizeof *c->e);
    c->bucket = malloc(c->n_bucket * sizeof *c->bucket);
    c->ring = malloc(c->cap * sizeof *c->ring);
    c->free_list = malloc(c->cap * sizeof *c->free_list);
    if (!c->e || !c->bucket || !c->ring || !c->free_list ||
        pthread_mutex_init(&c->mu, NULL) != 0) {
        free(c->e);
        free(c->bucket);
        free(c->ring);
        free(c->free_list);
        free(c);
        return NULL;
    }
    pthread_cond_init(&c->cv, NULL);
    for (size_t b = 0; b < c->n_bucket; b++) {
        c->bucket[b] = NONE;
    }
    for (size_t k = 0; k < c->cap; k++) {
        c->free_list[k] = c->cap - 1 - k;
    }
    c->n_free = c->cap;
    return c;
}

void ri_inv_cache_free(ri_inv_cache **p)
{
    if (!p || !*p) {
        return;
    }
    ri_inv_cache *c = *p;
    for (size_t k = 0; k < c->cap; k++) {
        free(c->e[k].key);
    }
    pthread_mutex_destroy(&c->mu);
    pthread_cond_destroy(&c->cv);
    free(c->e);
    free(c->bucket);
    free(c->ring);
    free(c->free_list);
    free(c);
    *p = NULL;
}

static size_t find(const ri_inv_cache *c, const char *key, size_t h)
{
    for (size_t i = c->bucket[h & (c->n_bucket - 1)]; i != NONE; i = c->e[i].next) {
        if (c->e[i].hash == h && strcmp(c->e[i].key, key) == 0) {
            return i;
        }
    }
    return NONE;
}

/* Unlinks entry i from its chain; back to the free list now (recycle), or when the ring
 * reaches it (an abandoned entry: each index is in the ring at most once). */
static void remove_entry(ri_inv_cache *c, size_t i, int recycle)
{
    size_t *link = &c->bucket[c->e[i].hash & (c->n_bucket - 1)];
    while (*link != i) {
        link = &c->e[*link].next;
    }
    *link = c->e[i].next;
    free(c->e[i].key);
    c->e[i].key = NULL;
    c->e[i].st = FREE;
    if (recycle) {
        c->free_list[c->n_free++] = i;
    }
    c->used--;
}

/* Evicts the oldest READY entry; 0 if every entry is pending. */
static int evict_one(ri_inv_cache *c)
{
    for (size_t scanned = 0; scanned < c->ring_n; scanned++) {
        const size_t i = c->ring[c->ring_head];
        c->ring_head = (c->ring_head + 1) % c->cap;
        c->ring_n--;
        if (c->e[i].st == READY) {
            remove_entry(c, i, 1);
            return 1;
        }
        if (c->e[i].st == FREE) { /* abandoned earlier */
            c->free_list[c->n_free++] = i;
            return 1;
        }
        if (c->e[i].st == PENDING) { /* keep it: back at the end of the ring */
            c->ring[(c->ring_head + c->ring_n) % c->cap] = i;
            c->ring_n++;
        }
    }
    return 0;
}

/* Inserts key as PENDING; 0, or -1 when there is no room (the caller computes anyway). */
static int insert_pending(ri_inv_cache *c, const char *key, size_t h)
{
    if (c->n_free == 0 && !evict_one(c)) {
        return -1;
    }
    char *k = strdup(key);
    if (!k) {
        return -1;
    }
    const size_t i = c->free_list[--c->n_free];
    const size_t b = h & (c->n_bucket - 1);
    c->e[i] = (entry){.key = k, .hash = h, .next = c->bucket[b], .st = PENDING};
    c->bucket[b] = i;
    c->ring[(c->ring_head + c->ring_n) % c->cap] = i;
    c->ring_n++;
    c->used++;
    return 0;
}

int ri_inv_cache_get(ri_inv_cache *c, const char *key, ri_inv_caseval *v)
{
    const size_t h = key_hash(key);
    pthread_mutex_lock(&c->mu);
    for (;;) {
        const size_t i = find(c, key, h);
        if (i == NONE) {
            break;
        }
        if (c->e[i].st == READY) {
            *v = c->e[i].v;
            c->hits++;
            pthread_mutex_unlock(&c->mu);
            return 1;
        }
        pthread_cond_wait(&c->cv, &c->mu); /* another worker computes it */
    }
    c->misses++;
    (void)insert_pending(c, key, h);
    pthread_mutex_unlock(&c->mu);
    return 0;
}

void ri_inv_cache_put(ri_inv_cache *c, const char *key, const ri_inv_caseval *v)
{
    pthread_mutex_lock(&c->mu);
    const size_t i = find(c, key, key_hash(key));
    if (i != NONE) {
        c->e[i].v = *v;
        c->e[i].st = READY;
    }
    pthread_cond_broadcast(&c->cv);
    pthread_mutex_unlock(&c->mu);
}

void ri_inv_cache_abandon(ri_inv_cache *c, const char *key)
{
    pthread_mutex_lock(&c->mu);
    const size_t i = find(c, key, key_hash(key));
    if (i != NONE && c->e[i].st == PENDING) {
        remove_entry(c, i, 0); /* recycled when evict_one reaches its ring slot */
    }
    pthread_cond_broadcast(&c->cv);
    pthread_mutex_unlock(&c->mu);
}

void ri_inv_cache_stats(ri_inv_cache *c, size_t *hits, size_t *misses)
{
    pthread_mutex_lock(&c->mu);
    *hits = c->hits;
    *misses = c->misses;
    pthread_mutex_unlock(&c->mu);
}
