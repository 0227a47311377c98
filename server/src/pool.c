/* pool.c — mutex + condvar FIFO of intrusive tasks, fixed threads, bounded length. */
#include "pool.h"

#include <pthread.h>
#include <stdlib.h>

struct rid_pool {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    rid_task *head, *tail;
    unsigned len, capacity;
    int closed;
    pthread_t *threads;
    unsigned n_threads;
    int joined;
};

static void *pool_main(void *arg)
{
    rid_pool *p = arg;
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (!p->head && !p->closed) {
            pthread_cond_wait(&p->cv, &p->mu);
        }
        rid_task *t = p->head;
        if (!t) {
            break; /* closed and empty */
        }
        p->head = t->next;
        if (!p->head) {
            p->tail = NULL;
        }
        p->len--;
        pthread_mutex_unlock(&p->mu);
        t->next = NULL;
        t->run(t);
        pthread_mutex_lock(&p->mu);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

rid_pool *rid_pool_new(unsigned threads, unsigned capacity)
{
    rid_pool *p = calloc(1, sizeof *p);
    if (!p) {
        return NULL;
    }
    p->threads = calloc(threads, sizeof *p->threads);
    if (!p->threads || pthread_mutex_init(&p->mu, NULL) != 0 ||
        pthread_cond_init(&p->cv, NULL) != 0) {
        free(p->threads);
        free(p);
        return NULL;
    }
    p->capacity = capacity;
    for (; p->n_threads < threads; p->n_threads++) {
        if (pthread_create(&p->threads[p->n_threads], NULL, pool_main, p) != 0) {
            break;
        }
    }
    if (p->n_threads == 0) {
        rid_pool_free(&p);
        return NULL;
    }
    return p;
}

int rid_pool_submit(rid_pool *p, rid_task *t)
{
    int rc = -1;
    pthread_mutex_lock(&p->mu);
    if (!p->closed && p->len < p->capacity) {
        t->next = NULL;
        if (p->tail) {
            p->tail->next = t;
        } else {
            p->head = t;
        }
        p->tail = t;
        p->len++;
        pthread_cond_signal(&p->cv);
        rc = 0;
    }
    pthread_mutex_unlock(&p->mu);
    return rc;
}

void rid_pool_close(rid_pool *p)
{
    pthread_mutex_lock(&p->mu);
    p->closed = 1;
    pthread_cond_broadcast(&p->cv);
    int join = !p->joined;
    p->joined = 1;
    pthread_mutex_unlock(&p->mu);
    for (unsigned i = 0; join && i < p->n_threads; i++) {
        pthread_join(p->threads[i], NULL);
    }
}

void rid_pool_free(rid_pool **pp)
{
    rid_pool *p = *pp;
    if (!p) {
        return;
    }
    rid_pool_close(p);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->cv);
    free(p->threads);
    free(p);
    *pp = NULL;
}
