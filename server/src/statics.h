/* statics.h — GET / and the dashboard files: from --static-dir, or compiled in. */
#ifndef RID_STATICS_H
#define RID_STATICS_H

#include "http_internal.h"

/* Serves r->url (/ → index.html) from the static root, or without --static-dir from the
 * dashboard compiled in; / asked for as JSON only gets a small JSON index of the service. */
enum MHD_Result rid_statics_serve(rid_req *r);

#endif
