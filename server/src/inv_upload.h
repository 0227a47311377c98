/* inv_upload.h — the body of POST /v1/inventories: the inventory JSON (as `railimpact
 * inventory x.json` takes it), or a multipart/form-data upload of its files (as the CLI's
 * --joints / --sections / --traffic, plus an `options` JSON part and a `callback_url`
 * part), turned into a validated ri_inventory. Design: inv_upload.c. */
#ifndef RID_INV_UPLOAD_H
#define RID_INV_UPLOAD_H

#include <microhttpd.h>
#include <stddef.h>

#include "railimpact_api/inventory.h"

typedef struct rid_inv_upload rid_inv_upload;

/* 1 if ct is multipart/form-data. */
int rid_inv_upload_is_multipart(const char *ct);

/* A multipart upload on connection c (its Content-Type names the boundary), at most
 * max_bytes of part data. NULL if out of memory or the Content-Type has no boundary. */
rid_inv_upload *rid_inv_upload_new(struct MHD_Connection *c, size_t max_bytes);
/* Feeds body bytes as they arrive (the HTTP thread: only splits the parts). */
void rid_inv_upload_feed(rid_inv_upload *u, const char *data, size_t n);
/* 1 once the parts exceed max_bytes (answered 413). */
int rid_inv_upload_too_big(const rid_inv_upload *u);
void rid_inv_upload_free(rid_inv_upload **u);

/* Parses and validates (slow for a large network: a pool thread, never an HTTP thread).
 * u: the multipart upload, or NULL for the JSON body (body, len). On 0, *out is the
 * inventory and *callback_url (malloc'd, or NULL) the completion callback it names; else
 * -1 with *pb (422 naming the file, row and field, 413, or 500). */
int rid_inv_upload_parse(rid_inv_upload *u, const char *body, size_t len, ri_inventory **out,
                         char **callback_url, ri_api_problem *pb);

#endif
