/* presets.h — the document of GET /v1/presets. */
#ifndef RID_PRESETS_H
#define RID_PRESETS_H

#include <jansson.h>

/* New reference to the API layer's presets document, or NULL on allocation failure. */
json_t *rid_presets_json(void);

#endif
