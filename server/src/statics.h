/* statics.h — GET / and the dashboard files of --static-dir. */
#ifndef RID_STATICS_H
#define RID_STATICS_H

#include "http_internal.h"

int rid_statics_enabled(const rid_http *h);
/* Serves r->url from the static root (/ → index.html), or without --static-dir a small
 * JSON index of the service at /. */
enum MHD_Result rid_statics_serve(rid_req *r);

#endif
