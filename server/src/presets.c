/* presets.c — GET /v1/presets: the API layer's ri_api_presets() document (tracks, wheels,
 * joint types, radiation/CNOSSOS-EU choices, limits — from the tables its parser validates
 * against), built once and then shared read-only (jansson reference counts are atomic). */
#include "presets.h"

#include <pthread.h>

#include "railimpact_api/api.h"

static json_t *presets; /* built once; never freed (process lifetime) */
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void init(void)
{
    presets = ri_api_presets();
}

json_t *rid_presets_json(void)
{
    pthread_once(&once, init);
    return presets ? json_incref(presets) : NULL;
}
