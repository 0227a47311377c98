/* watch.c — see watch.h. Design: a doubly linked list of entries under one mutex; the
 * thread copies (fd, serial) of every entry into a pollfd array, polls without the lock for
 * WATCH_PERIOD_MS (new entries are picked up on the next round), then, with the lock,
 * finds each entry whose socket reported a close by its serial (the entry may have been
 * removed meanwhile, and its fd reused) and calls gone() after unlinking it. Only a close
 * is polled for (not POLLIN), so pipelined bytes never make it spin. */
#define _GNU_SOURCE /* POLLRDHUP */
#include "watch.h"

#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

#define WATCH_PERIOD_MS 100

struct rid_watch {
    pthread_mutex_t mu;
    rid_watched *head;
    size_t n;
    uint64_t next_serial;
    atomic_int stop;
    pthread_t thread;
};

static void unlink_entry(rid_watch *ws, rid_watched *w)
{
    if (w->prev) {
        w->prev->next = w->next;
    } else {
        ws->head = w->next;
    }
    if (w->next) {
        w->next->prev = w->prev;
    }
    w->prev = w->next = NULL;
    w->registered = 0;
    ws->n--;
}

void rid_watch_add(rid_watch *ws, rid_watched *w, int fd, void (*gone)(rid_watched *w))
{
    pthread_mutex_lock(&ws->mu);
    if (!w->registered) {
        w->fd = fd;
        w->gone = gone;
        w->serial = ++ws->next_serial;
        w->prev = NULL;
        w->next = ws->head;
        if (ws->head) {
            ws->head->prev = w;
        }
        ws->head = w;
        w->registered = 1;
        ws->n++;
    }
    pthread_mutex_unlock(&ws->mu);
}

void rid_watch_remove(rid_watch *ws, rid_watched *w)
{
    pthread_mutex_lock(&ws->mu);
    if (w->registered) {
        unlink_entry(ws, w);
    }
    pthread_mutex_unlock(&ws->mu);
}

/* Snapshot of the entries (mu held); grows the arrays as needed. Returns the count. */
static size_t snapshot(rid_watch *ws, struct pollfd **fds, uint64_t **serials, size_t *cap)
{
    if (ws->n > *cap) {
        size_t cap2 = ws->n * 2;
        struct pollfd *f = realloc(*fds, cap2 * sizeof **fds);
        if (f) {
            *fds = f;
        }
        uint64_t *s = realloc(*serials, cap2 * sizeof **serials);
        if (s) {
            *serials = s;
        }
        if (f && s) {
            *cap = cap2;
        }
    }
    size_t k = 0;
    for (rid_watched *w = ws->head; w && k < *cap; w = w->next, k++) {
        (*fds)[k] = (struct pollfd){w->fd, POLLRDHUP, 0};
        (*serials)[k] = w->serial;
    }
    return k;
}

static void report_gone(rid_watch *ws, uint64_t serial)
{
    for (rid_watched *w = ws->head; w; w = w->next) {
        if (w->serial == serial) {
            unlink_entry(ws, w);
            w->gone(w);
            return;
        }
    }
}

static void *watch_main(void *arg)
{
    rid_watch *ws = arg;
    struct pollfd *fds = NULL;
    uint64_t *serials = NULL;
    size_t cap = 0;
    while (!atomic_load(&ws->stop)) {
        pthread_mutex_lock(&ws->mu);
        size_t n = snapshot(ws, &fds, &serials, &cap);
        pthread_mutex_unlock(&ws->mu);
        int ready = poll(fds, n, WATCH_PERIOD_MS);
        if (ready <= 0) {
            continue;
        }
        pthread_mutex_lock(&ws->mu);
        for (size_t i = 0; i < n; i++) {
            if (fds[i].revents & (POLLRDHUP | POLLHUP | POLLERR)) {
                report_gone(ws, serials[i]);
            }
        }
        pthread_mutex_unlock(&ws->mu);
    }
    free(fds);
    free(serials);
    return NULL;
}

rid_watch *rid_watch_new(void)
{
    rid_watch *ws = calloc(1, sizeof *ws);
    if (!ws || pthread_mutex_init(&ws->mu, NULL) != 0) {
        free(ws);
        return NULL;
    }
    atomic_init(&ws->stop, 0);
    if (pthread_create(&ws->thread, NULL, watch_main, ws) != 0) {
        pthread_mutex_destroy(&ws->mu);
        free(ws);
        return NULL;
    }
    return ws;
}

void rid_watch_free(rid_watch **pws)
{
    rid_watch *ws = *pws;
    if (ws) {
        atomic_store(&ws->stop, 1);
        pthread_join(ws->thread, NULL);
        pthread_mutex_destroy(&ws->mu);
        free(ws);
    }
    *pws = NULL;
}
