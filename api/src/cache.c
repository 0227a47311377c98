/* cache.c — bounded, thread-safe caches of what does not change between requests.
 *
 * Design: three process-wide caches (trajectory, radiation model, track fit), each a
 * fixed table of CACHE_SLOTS entries under its own mutex, keyed by the bytes of the
 * inputs the object is a pure function of (structs zeroed before they are filled, so
 * padding never differs). A hit hands out a counted reference to the immutable object;
 * a miss builds it OUTSIDE the lock (two threads missing the same key both build, the
 * second insert finds the first and keeps it), then inserts it, evicting the least
 * recently used entry when the table is full. An evicted object lives on until its last
 * reference is released, so a request never sees its objects freed under it. The fit
 * cache stores values (copied out) instead of references. Hits, misses and entries are
 * counted per cache for /metrics (ri_api_cache_stats). The core stays free of threads:
 * the locks are here. */
#include "cache.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define CACHE_SLOTS 64
#define KEY_MAX 512 /* bytes: the largest key (a radiation config) fits */

struct ri_api_shared {
    void *obj;
    void (*destroy)(void *obj);
    pthread_mutex_t *lock; /* the owning cache's: guards refs */
    long refs;
};

typedef struct slot {
    unsigned char key[KEY_MAX];
    size_t key_len;
    ri_api_shared *s; /* the cache's own reference */
    unsigned long used;
} slot;

typedef struct cache {
    const char *name;
    pthread_mutex_t lock;
    slot e[CACHE_SLOTS];
    size_t n;
    unsigned long tick, hits, misses;
} cache;

static cache caches[3] = {
    {.name = "trajectory", .lock = PTHREAD_MUTEX_INITIALIZER},
    {.name = "radiation", .lock = PTHREAD_MUTEX_INITIALIZER},
    {.name = "track_fit", .lock = PTHREAD_MUTEX_INITIALIZER},
};
enum { C_TRAJ = 0, C_RAD = 1, C_FIT = 2 };

const void *ri_api_shared_get(const ri_api_shared *s)
{
    return s ? s->obj : NULL;
}

/* Drops one reference; called with s->lock held. Returns the object to destroy (after
 * unlocking) when it was the last, else NULL. */
static ri_api_shared *unref_locked(ri_api_shared *s)
{
    return --s->refs == 0 ? s : NULL;
}

static void destroy(ri_api_shared *s)
{
    if (s) {
        s->destroy(s->obj);
        free(s);
    }
}

void ri_api_shared_release(ri_api_shared **p)
{
    if (!p || !*p) {
        return;
    }
    ri_api_shared *s = *p;
    *p = NULL;
    pthread_mutex_lock(s->lock);
    ri_api_shared *dead = unref_locked(s);
    pthread_mutex_unlock(s->lock);
    destroy(dead);
}

/* The slot holding key, or NULL; with the lock held. */
static slot *find_locked(cache *c, const void *key, size_t len)
{
    for (size_t i = 0; i < c->n; i++) {
        if (c->e[i].key_len == len && memcmp(c->e[i].key, key, len) == 0) {
            return &c->e[i];
        }
    }
    return NULL;
}

/* A reference to the object under key, or NULL (a miss); counts the lookup. */
static ri_api_shared *lookup(cache *c, const void *key, size_t len)
{
    ri_api_shared *s = NULL;
    pthread_mutex_lock(&c->lock);
    slot *e = find_locked(c, key, len);
    if (e) {
        e->used = ++c->tick;
        e->s->refs++;
        s = e->s;
        c->hits++;
    } else {
        c->misses++;
    }
    pthread_mutex_unlock(&c->lock);
    return s;
}

/* Inserts the fresh object *s (one reference, the caller's) under key: the cache takes a
 * second. If another thread inserted the key meanwhile, *s is swapped for that object.
 * Returns the reference the caller keeps. */
static ri_api_shared *insert(cache *c, const void *key, size_t len, ri_api_shared *s)
{
    ri_api_shared *dead = NULL;
    pthread_mutex_lock(&c->lock);
    slot *e = find_locked(c, key, len);
    if (e) {
        e->s->refs++;
        dead = unref_locked(s); /* ours was the only reference */
        s = e->s;
    } else {
        if (c->n < CACHE_SLOTS) {
            e = &c->e[c->n++];
        } else {
            e = &c->e[0];
            for (size_t i = 1; i < c->n; i++) {
                e = c->e[i].used < e->used ? &c->e[i] : e;
            }
            dead = unref_locked(e->s); /* evicted: freed when no request holds it */
        }
        memcpy(e->key, key, len);
        e->key_len = len;
        e->s = s;
        s->refs++;
    }
    e->used = ++c->tick;
    pthread_mutex_unlock(&c->lock);
    destroy(dead);
    return s;
}

static ri_api_shared *wrap(cache *c, void *obj, void (*destroy_fn)(void *))
{
    ri_api_shared *s = malloc(sizeof *s);
    if (s) {
        *s = (ri_api_shared){.obj = obj, .destroy = destroy_fn, .lock = &c->lock, .refs = 1};
    }
    return s;
}

/* Lookup, else build (outside the lock) and insert. build returns the object or NULL
 * with err filled (its status code is the return value). */
static int get_or_build(cache *c, const void *key, size_t len,
                        void *(*build)(const void *arg, ri_error *err), const void *arg,
                        void (*destroy_fn)(void *), ri_api_shared **out, ri_error *err)
{
    *out = lookup(c, key, len);
    if (*out) {
        return RI_OK;
    }
    void *obj = build(arg, err);
    if (!obj) {
        return err->code < 0 ? err->code : RI_ERR_NOMEM;
    }
    ri_api_shared *s = wrap(c, obj, destroy_fn);
    if (!s) {
        destroy_fn(obj);
        return ri_error_set(err, RI_ERR_NOMEM, "cache: out of memory");
    }
    *out = insert(c, key, len, s);
    return RI_OK;
}

/* ---------------------------------------------------------------- trajectory */

typedef struct traj_key {
    int type;
    double w, h, d, L, r;
} traj_key;

typedef struct traj_arg {
    const ri_joint *j;
    double r;
} traj_arg;

static void *build_traj(const void *arg, ri_error *err)
{
    const traj_arg *a = arg;
    ri_trajectory *t = NULL;
    return ri_trajectory_new(a->j, a->r, &t, err) < 0 ? NULL : t;
}

static void free_traj(void *obj)
{
    ri_trajectory *t = obj;
    ri_trajectory_free(&t);
}

int ri_api_cached_trajectory(const ri_joint *j, double r, ri_api_shared **out, ri_error *err)
{
    const traj_arg arg = {j, r};
    if (j->type == RI_JOINT_PROFILE) { /* keyed by its points: not worth caching */
        void *t = build_traj(&arg, err);
        *out = t ? wrap(&caches[C_TRAJ], t, free_traj) : NULL;
        if (t && !*out) {
            free_traj(t);
        }
        return t ? (*out ? RI_OK : ri_error_set(err, RI_ERR_NOMEM, "out of memory"))
                 : err->code;
    }
    traj_key k;
    memset(&k, 0, sizeof k); /* the padding after type is part of the key bytes */
    k.type = (int)j->type;
    k.w = j->w;
    k.h = j->h;
    k.d = j->d;
    k.L = j->L;
    k.r = r;
    return get_or_build(&caches[C_TRAJ], &k, sizeof k, build_traj, &arg, free_traj, out, err);
}

/* ---------------------------------------------------------------- radiation */

static void *build_rad(const void *arg, ri_error *err)
{
    ri_radiation_model *m = NULL;
    return ri_radiation_model_new(arg, &m, err) < 0 ? NULL : m;
}

static void free_rad(void *obj)
{
    ri_radiation_model *m = obj;
    ri_radiation_model_free(&m);
}

int ri_api_cached_radiation(const ri_radiation_config *c, ri_api_shared **out, ri_error *err)
{
    _Static_assert(sizeof *c <= KEY_MAX, "radiation config larger than a cache key");
    return get_or_build(&caches[C_RAD], c, sizeof *c, build_rad, c, free_rad, out, err);
}

/* ---------------------------------------------------------------- track fit */

typedef struct fit_key {
    int origin;
    ri_track_params p;
    ri_rational given; /* the user's coefficients (origin RI_FIT_USER), else zero */
} fit_key;

typedef struct fit_value {
    ri_rational fit;
    ri_fit_report rep;
} fit_value;

typedef struct fit_arg {
    ri_api_fit_fn fn;
    const fit_key *k;
} fit_arg;

static void *build_fit(const void *arg, ri_error *err)
{
    const fit_arg *a = arg;
    fit_value *v = calloc(1, sizeof *v);
    if (!v) {
        ri_error_set(err, RI_ERR_NOMEM, "out of memory");
        return NULL;
    }
    v->fit = a->k->given;
    if (a->fn((ri_fit_origin)a->k->origin, &a->k->p, &v->fit, &v->rep, err) < 0) {
        free(v);
        return NULL;
    }
    return v;
}

int ri_api_cached_fit(ri_api_fit_fn fit, ri_fit_origin origin, const ri_track_params *p,
                      ri_rational *coef, ri_fit_report *rep, ri_error *err)
{
    fit_key k;
    memset(&k, 0, sizeof k);
    k.origin = (int)origin;
    k.p = *p;
    if (origin == RI_FIT_USER) {
        k.given = *coef;
    }
    const fit_arg arg = {fit, &k};
    ri_api_shared *s = NULL;
    const int rc = get_or_build(&caches[C_FIT], &k, sizeof k, build_fit, &arg, free, &s, err);
    if (rc < 0) {
        return rc; /* failures are not cached: the next request reports them again */
    }
    const fit_value *v = ri_api_shared_get(s);
    *coef = v->fit;
    *rep = v->rep;
    ri_api_shared_release(&s);
    return RI_OK;
}

/* ---------------------------------------------------------------- statistics */

size_t ri_api_cache_stats(ri_api_cache_stat *out, size_t cap)
{
    const size_t n = sizeof caches / sizeof caches[0];
    for (size_t i = 0; i < n && i < cap; i++) {
        cache *c = &caches[i];
        pthread_mutex_lock(&c->lock);
        out[i] = (ri_api_cache_stat){c->name, c->hits, c->misses, c->n, CACHE_SLOTS};
        pthread_mutex_unlock(&c->lock);
    }
    return n < cap ? n : cap;
}
