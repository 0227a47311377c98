/* conns.h — deadlines for the parts of a request a client controls the pace of: its request
 * line and headers (--header-timeout-s) and its body (--body-timeout-s). MHD's own timeout
 * is an idle timeout, reset by every byte, so a client sending one byte every 20 s would
 * hold a connection for ever; these deadlines are absolute. */
#ifndef RID_CONNS_H
#define RID_CONNS_H

#include <microhttpd.h>

typedef struct rid_conns rid_conns;

typedef enum rid_conn_event {
    RID_CONN_REQUEST_LINE, /* a request line arrived: its headers are due by now + header */
    RID_CONN_BODY_DUE,     /* headers complete, a body follows: due by now + body */
    RID_CONN_RECEIVED,     /* the request is complete: no deadline (waits, responses) */
    RID_CONN_DONE          /* response sent: the next request is due by now + idle + header */
} rid_conn_event;

/* Starts the thread that closes (shutdown(2)) connections past their deadline. idle_s is
 * the idle timeout of a kept-alive connection between requests. NULL on failure. */
rid_conns *rid_conns_new(double header_s, double body_s, double idle_s);
/* Stops the thread. Call after MHD_stop_daemon (no more callbacks). */
void rid_conns_free(rid_conns **pc);

/* MHD_OPTION_NOTIFY_CONNECTION callback (cls: the rid_conns): tracks every connection from
 * accept (its first request is due by then + header) to close. */
void rid_conns_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                      enum MHD_ConnectionNotificationCode code);
void rid_conns_mark(rid_conns *cs, struct MHD_Connection *c, rid_conn_event ev);
/* Connections closed for a missed deadline since the start. */
unsigned long rid_conns_reaped(rid_conns *cs);

#endif
