/* http.h — the libmicrohttpd front end of railimpactd. */
#ifndef RID_HTTP_H
#define RID_HTTP_H

#include "callback.h"
#include "config.h"
#include "engine.h"
#include "inventories.h"

typedef struct rid_http rid_http;

/* Starts the daemon (internal epoll thread pool). cfg, engine, inventories (required: its
 * own runners, or the engine's inventory jobs) and callbacks (NULL: callbacks refused) are
 * borrowed and must outlive the daemon. On success *bound_port is the port actually bound. NULL
 * on failure (message on stderr). */
rid_http *rid_http_start(const rid_config *cfg, rid_engine *engine,
                         rid_inventories *inventories, rid_callbacks *callbacks,
                         unsigned *bound_port);

/* Stops accepting connections, waits up to grace_s for open ones to finish, stops the
 * daemon. Every waiter must have been released first (rid_engine_release_waiters,
 * rid_inventories_release_waiters). */
void rid_http_stop(rid_http **h, double grace_s);

#endif
