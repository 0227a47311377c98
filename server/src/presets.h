/* presets.h — the document of GET /v1/presets. */
#ifndef RID_PRESETS_H
#define RID_PRESETS_H

#include <jansson.h>

/* New reference, or NULL on allocation failure. Uses ri_api_presets() when the API layer
 * provides it (RID_HAVE_API_PRESETS), else builds the document from the core headers. */
json_t *rid_presets_json(void);

#endif
