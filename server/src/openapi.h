/* openapi.h — the OpenAPI 3.0 document (server/openapi.json), embedded at build time by
 * server/embed.cmake. */
#ifndef RID_OPENAPI_H
#define RID_OPENAPI_H

#include <stddef.h>

extern const char rid_openapi_json[];
extern const size_t rid_openapi_json_len;

#endif
