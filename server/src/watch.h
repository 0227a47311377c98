/* watch.h — notices clients that leave while their request is suspended. MHD does not poll
 * a suspended connection, so a client that closes while waiting for its job (POST
 * /v1/predict, GET ?wait_s=) would be noticed only when the answer is sent, and its job
 * would run to the end for nobody. One thread polls the sockets of the suspended requests
 * for a peer close (POLLRDHUP, POLLHUP, POLLERR) and calls gone() for each that closed.
 *
 * Threads: add/remove from any thread; gone() runs on the watch thread with the watch's
 * lock held, so once rid_watch_remove() has returned it is never called again and the
 * entry may be freed. gone() must not call rid_watch_add/remove. */
#ifndef RID_WATCH_H
#define RID_WATCH_H

#include <stdint.h>

typedef struct rid_watched {
    struct rid_watched *prev, *next;
    int fd;
    uint64_t serial; /* tells a still-registered entry from a reused address */
    void (*gone)(struct rid_watched *w);
    int registered;
} rid_watched;

typedef struct rid_watch rid_watch;

/* NULL on failure. */
rid_watch *rid_watch_new(void);
void rid_watch_free(rid_watch **ws);
/* Watches fd until removed or gone. w must stay valid until rid_watch_remove(). */
void rid_watch_add(rid_watch *ws, rid_watched *w, int fd, void (*gone)(rid_watched *w));
/* Idempotent. */
void rid_watch_remove(rid_watch *ws, rid_watched *w);

#endif
