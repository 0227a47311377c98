/* heads.h — the heads of result documents (`{"model":…,"cases":[`) by the request body they
 * came from. The head is a function of the body alone (the parse is deterministic and the
 * presets are fixed for the process), so repeated requests reuse its bytes instead of
 * encoding the model echo again. Bounded (a few entries, direct-mapped by a hash of the
 * body), thread-safe. */
#ifndef RID_HEADS_H
#define RID_HEADS_H

#include <stddef.h>

/* Bodies longer than this are not cached (a job of such a body encodes its head once). */
#define RID_HEADS_MAX_BODY 4096

typedef struct rid_heads rid_heads;

rid_heads *rid_heads_new(void);
void rid_heads_free(rid_heads **h);
/* A malloc'd copy of the head stored for the len bytes of body (*head_len set), or NULL. */
char *rid_heads_get(rid_heads *h, const char *body, size_t len, size_t *head_len);
/* Stores head (head_len bytes, copied) for body, replacing what its entry held. */
void rid_heads_put(rid_heads *h, const char *body, size_t len, const char *head,
                   size_t head_len);

#endif
