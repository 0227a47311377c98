/* conns.c — see conns.h. Every connection MHD accepts gets an entry (its socket context)
 * in one list under one mutex: its socket and an absolute deadline (0: none). A reaper
 * thread wakes every RID_REAP_TICK_S, and for each entry past its deadline calls
 * shutdown(fd, SHUT_RDWR): MHD's poll loop then sees the end of the stream and closes the
 * connection through its normal path (completed and close callbacks). The descriptor is
 * never closed here, and MHD closes it only after the CLOSED notification has removed the
 * entry under the same mutex, so a reaped descriptor can never be a reused one. */
#include "conns.h"

#include <pthread.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <time.h>

#include "engine.h" /* rid_now */

#define RID_REAP_TICK_S 0.1

typedef struct conn {
    struct conn *prev, *next;
    MHD_socket fd;
    double deadline; /* rid_now() seconds; 0: none */
} conn;

struct rid_conns {
    double header_s, body_s, idle_s;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    conn head; /* circular list sentinel */
    int stop;
    unsigned long reaped;
    pthread_t thread;
};

static void reap(rid_conns *cs, double now)
{
    for (conn *e = cs->head.next; e != &cs->head; e = e->next) {
        if (e->deadline > 0 && e->deadline <= now) {
            shutdown(e->fd, SHUT_RDWR);
            e->deadline = 0;
            cs->reaped++;
        }
    }
}

static void *reaper_main(void *p)
{
    rid_conns *cs = p;
    pthread_mutex_lock(&cs->mu);
    while (!cs->stop) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += (long)(RID_REAP_TICK_S * 1e9);
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&cs->cv, &cs->mu, &ts);
        reap(cs, rid_now());
    }
    pthread_mutex_unlock(&cs->mu);
    return NULL;
}

rid_conns *rid_conns_new(double header_s, double body_s, double idle_s)
{
    rid_conns *cs = calloc(1, sizeof *cs);
    if (!cs) {
        return NULL;
    }
    cs->header_s = header_s;
    cs->body_s = body_s;
    cs->idle_s = idle_s;
    cs->head.prev = cs->head.next = &cs->head;
    pthread_mutex_init(&cs->mu, NULL);
    pthread_cond_init(&cs->cv, NULL);
    if (pthread_create(&cs->thread, NULL, reaper_main, cs) != 0) {
        pthread_cond_destroy(&cs->cv);
        pthread_mutex_destroy(&cs->mu);
        free(cs);
        return NULL;
    }
    return cs;
}

void rid_conns_free(rid_conns **pc)
{
    rid_conns *cs = *pc;
    if (!cs) {
        return;
    }
    pthread_mutex_lock(&cs->mu);
    cs->stop = 1;
    pthread_cond_signal(&cs->cv);
    pthread_mutex_unlock(&cs->mu);
    pthread_join(cs->thread, NULL);
    for (conn *e = cs->head.next, *n = NULL; e != &cs->head; e = n) {
        n = e->next; /* none left after MHD_stop_daemon; freed in case */
        free(e);
    }
    pthread_cond_destroy(&cs->cv);
    pthread_mutex_destroy(&cs->mu);
    free(cs);
    *pc = NULL;
}

void rid_conns_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                      enum MHD_ConnectionNotificationCode code)
{
    rid_conns *cs = cls;
    conn *e = *socket_context;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        const union MHD_ConnectionInfo *fd =
            MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
        e = fd ? calloc(1, sizeof *e) : NULL;
        if (!e) {
            return; /* untracked: only MHD's idle timeout applies to it */
        }
        e->fd = fd->connect_fd;
        pthread_mutex_lock(&cs->mu);
        e->deadline = rid_now() + cs->header_s;
        e->next = cs->head.next;
        e->prev = &cs->head;
        e->next->prev = e;
        cs->head.next = e;
        pthread_mutex_unlock(&cs->mu);
        *socket_context = e;
        return;
    }
    if (e) {
        pthread_mutex_lock(&cs->mu);
        e->prev->next = e->next;
        e->next->prev = e->prev;
        pthread_mutex_unlock(&cs->mu);
        free(e);
        *socket_context = NULL;
    }
}

void rid_conns_mark(rid_conns *cs, struct MHD_Connection *c, rid_conn_event ev)
{
    const union MHD_ConnectionInfo *info =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    conn *e = info ? info->socket_context : NULL;
    if (!e) {
        return;
    }
    double now = rid_now();
    pthread_mutex_lock(&cs->mu);
    switch (ev) {
    case RID_CONN_REQUEST_LINE:
        if (e->deadline <= 0 || e->deadline > now + cs->header_s) {
            e->deadline = now + cs->header_s;
        }
        break;
    case RID_CONN_BODY_DUE:
        e->deadline = now + cs->body_s;
        break;
    case RID_CONN_RECEIVED:
        e->deadline = 0;
        break;
    case RID_CONN_DONE:
        e->deadline = now + cs->idle_s + cs->header_s;
        break;
    }
    pthread_mutex_unlock(&cs->mu);
}

unsigned long rid_conns_reaped(rid_conns *cs)
{
    pthread_mutex_lock(&cs->mu);
    unsigned long n = cs->reaped;
    pthread_mutex_unlock(&cs->mu);
    return n;
}
