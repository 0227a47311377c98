/* pool.h — a small bounded task pool: the HTTP threads hand request parsing to it so that
 * no handler computes (a 1000-geometry sweep takes ~1 s to parse). Tasks are intrusive
 * (embedded in the request context) and never wait in the HTTP thread: a full or closed
 * pool refuses at once. */
#ifndef RID_POOL_H
#define RID_POOL_H

typedef struct rid_task {
    struct rid_task *next;
    void (*run)(struct rid_task *t); /* called once, on a pool thread */
} rid_task;

typedef struct rid_pool rid_pool;

/* NULL on failure. */
rid_pool *rid_pool_new(unsigned threads, unsigned capacity);
/* 0 if queued (t->run will be called), -1 if the pool is full or closed. */
int rid_pool_submit(rid_pool *p, rid_task *t);
/* Refuses new tasks, runs the queued ones, joins the threads. Idempotent. */
void rid_pool_close(rid_pool *p);
void rid_pool_free(rid_pool **p); /* closes first */

#endif
